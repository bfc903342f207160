// Environments: physics against hand-computed steps, Gymnasium's contract,
// the paper's modifications, VectorEnv and the normaliser.
#include <gtest/gtest.h>

#include <cmath>
#include <numeric>
#include <stdexcept>

#include "envs/cartpole.hpp"
#include "envs/registry.hpp"
#include "src/common/rng.hpp"
#include "envs/vector_env.hpp"

namespace exac::envs {
namespace {

constexpr double kPi = 3.14159265358979323846;

TEST(CartPole, FirstStepFromRestMatchesHandComputation) {
  // From (0, 0, 0, 0) with action 1 (F = +10), by hand (docs/cartpole.md equations):
  // temp = 10 / 1.1 = 9.09090909; thetaacc = -temp / (0.5 (4/3 - 0.1/1.1)) = -14.6341463;
  // xacc = temp - 0.05 thetaacc / 1.1 = 9.75609756.
  CartPole env;
  float obs[4];
  env.reset_to({0, 0, 0, 0}, obs);
  const auto r = env.step(1, obs);
  const auto& s = env.physical_state();
  EXPECT_DOUBLE_EQ(s[0], 0.0);
  EXPECT_NEAR(s[1], 0.02 * 9.75609756097561, 1e-12);
  EXPECT_DOUBLE_EQ(s[2], 0.0);
  EXPECT_NEAR(s[3], 0.02 * -14.634146341463415, 1e-12);
  EXPECT_FLOAT_EQ(obs[1], static_cast<float>(s[1]));
  EXPECT_EQ(r.reward, 1.0);
  EXPECT_FALSE(r.terminated);
  EXPECT_FALSE(r.truncated);
}

TEST(CartPole, TiltedStepMatchesNaiveReference) {
  // An independent transcription of Gymnasium's step, in its order of operations.
  const double x = 0.1, xd = -0.3, th = 0.05, thd = 0.4;
  const double f = -10.0, m = 1.1, pml = 0.05;
  const double temp = (f + pml * thd * thd * std::sin(th)) / m;
  const double ta = (9.8 * std::sin(th) - std::cos(th) * temp) /
                    (0.5 * (4.0 / 3.0 - 0.1 * std::cos(th) * std::cos(th) / m));
  const double xa = temp - pml * ta * std::cos(th) / m;
  CartPole env;
  float obs[4];
  env.reset_to({x, xd, th, thd}, obs);
  env.step(0, obs);
  const auto& s = env.physical_state();
  EXPECT_DOUBLE_EQ(s[0], x + 0.02 * xd);
  EXPECT_DOUBLE_EQ(s[1], xd + 0.02 * xa);
  EXPECT_DOUBLE_EQ(s[2], th + 0.02 * thd);
  EXPECT_DOUBLE_EQ(s[3], thd + 0.02 * ta);
}

TEST(CartPole, TerminatesPastThresholds) {
  CartPole env;
  float obs[4];
  env.reset_to({2.39, 1.0, 0.0, 0.0}, obs);  // x = 2.39 + 0.02 > 2.4
  auto r = env.step(1, obs);
  EXPECT_TRUE(r.terminated);
  EXPECT_FALSE(r.truncated);
  EXPECT_EQ(r.reward, 1.0);  // the terminal step is rewarded too
  env.reset_to({0.0, 0.0, 12 * 2 * kPi / 360 - 0.001, 1.0}, obs);
  r = env.step(1, obs);
  EXPECT_TRUE(r.terminated);
}

TEST(CartPole, TruncatesAtMaxStepsWithoutTerminating) {
  CartPoleOptions o;
  o.max_episode_steps = 3;
  CartPole env(o, 0);
  float obs[4];
  env.reset(7, obs);
  EXPECT_FALSE(env.step(0, obs).truncated);
  EXPECT_FALSE(env.step(1, obs).truncated);
  const auto r = env.step(0, obs);
  EXPECT_TRUE(r.truncated);
  EXPECT_FALSE(r.terminated);
}

TEST(CartPole, StepBeforeResetOrAfterEndThrows) {
  CartPole env;
  float obs[4];
  EXPECT_THROW(env.step(0, obs), std::logic_error);
  env.reset_to({2.39, 1.0, 0.0, 0.0}, obs);
  env.step(1, obs);
  EXPECT_THROW(env.step(1, obs), std::logic_error);
  env.reset(0, obs);
  EXPECT_THROW(env.step(2, obs), std::invalid_argument);
}

TEST(CartPole, ResetIsUniformInRangeAndSeeded) {
  CartPole a, b;
  float oa[4], ob[4];
  for (uint64_t seed = 0; seed < 200; ++seed) {
    a.reset(seed, oa);
    for (float v : oa) {
      EXPECT_GE(v, -0.05f);
      EXPECT_LE(v, 0.05f);
    }
  }
  a.reset(42, oa);
  b.reset(42, ob);
  for (int k = 0; k < 100; ++k) {
    const int act = k % 3 == 0;
    const auto ra = a.step(act, oa);
    const auto rb = b.step(act, ob);
    for (int i = 0; i < 4; ++i) EXPECT_EQ(oa[i], ob[i]);
    if (ra.terminated || ra.truncated) break;
    (void)rb;
  }
  b.reset(43, ob);
  a.reset(42, oa);
  EXPECT_NE(oa[0], ob[0]);
}

TEST(ChallengingCartPole, RegistryDefaultsAreThePapers) {
  const auto s = resolve_env("ChallengingCartPole-v1", {});
  EXPECT_DOUBLE_EQ(s.number("noise_std"), 0.01);
  EXPECT_DOUBLE_EQ(s.number("perturb_pos_amp"), 0.1);
  EXPECT_DOUBLE_EQ(s.number("perturb_vel_amp"), 0.05);
  EXPECT_DOUBLE_EQ(s.number("perturb_freq_min"), 0.1);
  EXPECT_DOUBLE_EQ(s.number("perturb_freq_max"), 1.0);
  EXPECT_DOUBLE_EQ(s.number("drag_coef"), 0.01);
  EXPECT_TRUE(s.normalize);
  const auto plain = resolve_env("CartPole-v1", {});
  EXPECT_EQ(plain.number("noise_std"), 0.0);
  EXPECT_FALSE(plain.normalize);
  EXPECT_THROW(resolve_env("Pendulum-v0", {}), std::invalid_argument);  // an id Gymnasium retired
  EXPECT_THROW(resolve_env("CartPole-v1", {{"noise_std", "-0.1"}}), std::invalid_argument);
  EXPECT_THROW(resolve_env("CartPole-v1", {{"nosie_std", "0.1"}}), std::invalid_argument);
  EXPECT_THROW(resolve_env("CartPole-v1", {{"noise_std", "abc"}}), std::invalid_argument);
}

TEST(ChallengingCartPole, ObservationNoiseHasTheConfiguredSigma) {
  CartPoleOptions o;
  o.noise_std = 0.01;
  CartPole env(o, 3);
  float obs[4];
  double sum = 0, sum2 = 0;
  int n = 0;
  for (int ep = 0; ep < 200; ++ep) {
    env.reset(obs);
    for (int k = 0; k < 4; ++k) {
      const double e = obs[k] - env.physical_state()[k];
      sum += e;
      sum2 += e * e;
      ++n;
    }
  }
  const double mean = sum / n;
  const double sd = std::sqrt(sum2 / n - mean * mean);
  EXPECT_NEAR(mean, 0.0, 0.002);
  EXPECT_NEAR(sd, 0.01, 0.0008);
}

TEST(ChallengingCartPole, PerturbationIsABoundedOffsetThatDoesNotAccumulate) {
  CartPoleOptions on;
  on.perturb_pos_amp = 0.1;
  on.perturb_vel_amp = 0.05;
  CartPole pert(on, 5), clean(CartPoleOptions{}, 5);
  float obs[4];
  pert.reset_to({0, 0, 0, 0}, obs);
  clean.reset_to({0, 0, 0, 0}, obs);
  const double f = pert.state().extra[0];
  EXPECT_GE(f, 0.1);
  EXPECT_LE(f, 1.0);
  pert.step(1, obs);
  clean.step(1, obs);
  const double s1 = std::sin(2 * kPi * f * 0.02);
  EXPECT_NEAR(pert.physical_state()[0] - clean.physical_state()[0], 0.1 * s1, 1e-12);
  EXPECT_NEAR(pert.physical_state()[1] - clean.physical_state()[1], 0.05 * s1, 1e-12);
  // Step 2: the offset of step 1 is taken out again, so only P(2) plus the
  // dynamics' response to the step-1 state remains; the position difference
  // stays of the order of A instead of growing.
  CartPoleOptions still = on;
  still.perturb_vel_amp = 0.0;
  CartPole pos_only(still, 5), base(CartPoleOptions{}, 5);
  pos_only.reset_to({0, 0, 0, 0}, obs);
  base.reset_to({0, 0, 0, 0}, obs);
  const double g = pos_only.state().extra[0];
  for (int k = 1; k <= 20; ++k) {
    pos_only.step(k % 2, obs);
    base.step(k % 2, obs);
    const double expected = 0.1 * std::sin(2 * kPi * g * k * 0.02);
    // Position offsets do not feed the dynamics (x appears in no force term).
    EXPECT_NEAR(pos_only.physical_state()[0] - base.physical_state()[0], expected, 1e-9);
  }
}

TEST(ChallengingCartPole, FrequencyIsDrawnPerEpisodeFromTheRange) {
  CartPoleOptions o;
  o.perturb_pos_amp = 0.1;
  CartPole env(o, 11);
  float obs[4];
  double sum = 0, lo = 10, hi = -10;
  const int n = 2000;
  for (int ep = 0; ep < n; ++ep) {
    env.reset(obs);
    const double f = env.state().extra[0];
    sum += f;
    lo = std::min(lo, f);
    hi = std::max(hi, f);
  }
  EXPECT_GE(lo, 0.1);
  EXPECT_LT(hi, 1.0);
  EXPECT_NEAR(sum / n, 0.55, 0.02);
  EXPECT_LT(lo, 0.12);
  EXPECT_GT(hi, 0.98);
}

TEST(ChallengingCartPole, DragOpposesVelocityWithQuadraticMagnitude) {
  // With theta = theta_dot = 0: xacc = (F / M) (1 + m_p / (M (4/3 - m_p / M))).
  const double gain = (1.0 + 0.1 / (1.1 * (4.0 / 3.0 - 0.1 / 1.1))) / 1.1;
  for (double v : {2.0, -1.5}) {
    CartPoleOptions o;
    o.drag_coef = 0.01;
    CartPole drag(o, 0), none(CartPoleOptions{}, 0);
    float obs[4];
    drag.reset_to({0, v, 0, 0}, obs);
    none.reset_to({0, v, 0, 0}, obs);
    drag.step(1, obs);
    none.step(1, obs);
    const double dv = drag.physical_state()[1] - none.physical_state()[1];
    EXPECT_NEAR(dv, 0.02 * gain * (-0.01 * v * std::abs(v)), 1e-12);
    EXPECT_LT(dv * v, 0.0);
  }
}

TEST(ChallengingCartPole, VelocityMaskingObservesPositionAndAngle) {
  CartPoleOptions o;
  o.mask_velocity = true;
  CartPole env(o, 0);
  EXPECT_EQ(env.observation_size(), 2);
  float obs[2];
  env.reset_to({0.3, 1.0, -0.02, 0.5}, obs);
  EXPECT_FLOAT_EQ(obs[0], 0.3f);
  EXPECT_FLOAT_EQ(obs[1], -0.02f);
}

TEST(ChallengingCartPole, NegativeForceMagReversesThePush) {
  CartPoleOptions reversed;
  reversed.regimes = parse_regimes("1:force_mag=-10");
  CartPole plain, env(reversed, 0);
  float a[4], b[4];
  plain.reset_to({0.0, 0.0, 0.0, 0.0}, a);
  env.reset_to({0.0, 0.0, 0.0, 0.0}, b);  // episode 0: the push as shipped
  plain.step(1, a);
  env.step(1, b);
  EXPECT_GT(a[1], 0.0f);  // action 1 pushes right
  EXPECT_FLOAT_EQ(b[1], a[1]);
  env.reset_to({0.0, 0.0, 0.0, 0.0}, b);  // episode 1: reversed
  env.step(1, b);
  EXPECT_FLOAT_EQ(b[1], -a[1]);
  EXPECT_DOUBLE_EQ(env.force_mag(), -10.0);
}

TEST(ChallengingCartPole, RegimeScheduleChangesParametersAcrossEpisodes) {
  CartPoleOptions o;
  o.regimes = parse_regimes("2:masspole=0.5;3:length=1.0");
  CartPole env(o, 0);
  float obs[4];
  env.reset(obs);  // episode 0
  EXPECT_DOUBLE_EQ(env.masspole(), 0.1);
  env.reset(obs);  // episode 1
  EXPECT_DOUBLE_EQ(env.masspole(), 0.1);
  env.reset(obs);  // episode 2
  EXPECT_DOUBLE_EQ(env.masspole(), 0.5);
  EXPECT_DOUBLE_EQ(env.length(), 0.5);
  env.reset(obs);  // episode 3
  EXPECT_DOUBLE_EQ(env.length(), 1.0);
  EXPECT_EQ(format_regimes(o.regimes), "2:masspole=0.5;3:length=1");
  EXPECT_THROW(parse_regimes("x:masspole=1"), std::invalid_argument);
  EXPECT_THROW(parse_regimes("3:gravity=1"), std::invalid_argument);
  EXPECT_THROW(parse_regimes("3:length=-1"), std::invalid_argument);
  EXPECT_THROW(parse_regimes("3:masspole=-0.1"), std::invalid_argument);
  EXPECT_THROW(parse_regimes("3:force_mag=0"), std::invalid_argument);
  EXPECT_EQ(parse_regimes("3:force_mag=-10")[0].value, -10.0);  // the push reversed
}

TEST(ChallengingCartPole, StepClockStartsARegimeAtTheFirstResetAtOrAfterItsStep) {
  CartPoleOptions o;
  o.regime_clock = RegimeClock::kSteps;
  o.regimes = parse_regimes("5:force_mag=-10;9:length=1.0", o.regime_clock);
  CartPole env(o, 0);
  float obs[4];
  env.reset_to({0.0, 0.0, 0.0, 0.0}, obs);
  for (int k = 0; k < 3; ++k) env.step(k % 2, obs);
  env.reset_to({0.0, 0.0, 0.0, 0.0}, obs);  // lifetime step 3: before 5
  EXPECT_DOUBLE_EQ(env.force_mag(), 10.0);
  EXPECT_EQ(env.regime(), 0);
  for (int k = 0; k < 3; ++k) env.step(k % 2, obs);
  EXPECT_DOUBLE_EQ(env.force_mag(), 10.0);  // step 6 is past 5, but no episode changes midway
  env.reset_to({0.0, 0.0, 0.0, 0.0}, obs);
  EXPECT_DOUBLE_EQ(env.force_mag(), -10.0);
  EXPECT_DOUBLE_EQ(env.length(), 0.5);
  EXPECT_EQ(env.regime(), 1);

  // A saved state mid-episode keeps both the episode's parameters and the clock.
  for (int k = 0; k < 2; ++k) env.step(k % 2, obs);  // lifetime step 8
  CartPole copy(o, 1);
  copy.set_state(env.state());
  EXPECT_DOUBLE_EQ(copy.force_mag(), -10.0);
  env.step(0, obs);  // step 9
  copy.step(0, obs);
  env.reset_to({0.0, 0.0, 0.0, 0.0}, obs);
  copy.reset_to({0.0, 0.0, 0.0, 0.0}, obs);
  EXPECT_DOUBLE_EQ(env.length(), 1.0);
  EXPECT_DOUBLE_EQ(copy.length(), 1.0);
  EXPECT_EQ(copy.regime(), 2);

  // The same schedule by the episode clock changes nothing in 3 resets.
  CartPoleOptions by_episode = o;
  by_episode.regime_clock = RegimeClock::kEpisodes;
  CartPole episodes(by_episode, 0);
  for (int e = 0; e < 3; ++e) episodes.reset(obs);
  EXPECT_DOUBLE_EQ(episodes.force_mag(), 10.0);
}

TEST(ChallengingCartPole, RegimeClockIsNamedInSettingsAndMessages) {
  const auto steps = resolve_env("CartPole-v1", {{"regime_clock", "steps"}, {"regimes", "100:length=1"}});
  EXPECT_EQ(CartPoleOptions::from(steps).regime_clock, RegimeClock::kSteps);
  EXPECT_EQ(CartPoleOptions::from(resolve_env("CartPole-v1", {})).regime_clock, RegimeClock::kEpisodes);
  try {
    CartPoleOptions::from(resolve_env("CartPole-v1", {{"regime_clock", "step"}}));
    ADD_FAILURE() << "regime_clock 'step' was accepted";
  } catch (const std::invalid_argument& e) {
    EXPECT_NE(std::string(e.what()).find("regime_clock must be 'episodes' or 'steps', got 'step'"),
              std::string::npos)
        << e.what();
  }
  for (const auto& [text, message] : std::vector<std::pair<std::string, std::string>>{
           {"x", "expected STEP:PARAM=VALUE"}, {"x:length=1", "step must be an integer"}}) {
    try {
      parse_regimes(text, RegimeClock::kSteps);
      ADD_FAILURE() << "'" << text << "' was accepted";
    } catch (const std::invalid_argument& e) {
      EXPECT_NE(std::string(e.what()).find(message), std::string::npos) << e.what();
    }
  }
}

TEST(CartPole, SavedStateContinuesExactly) {
  const auto s = resolve_env("ChallengingCartPole-v1", {});
  CartPole a(s, 9);
  float oa[4], ob[4];
  a.reset(oa);
  for (int k = 0; k < 10; ++k) a.step(k % 2, oa);
  CartPole b(s, 123);
  b.set_state(a.state());
  for (int k = 0; k < 30; ++k) {
    const auto ra = a.step(k % 2, oa);
    b.step(k % 2, ob);
    for (int i = 0; i < 4; ++i) ASSERT_EQ(oa[i], ob[i]);
    if (ra.terminated || ra.truncated) break;
  }
}

TEST(VectorEnv, AutoresetKeepsFinalObservationAndFlags) {
  const auto s = resolve_env("CartPole-v1", {});
  VectorEnv venv(s, 3, 100);
  venv.reset();
  CartPole ref(s, 0);
  float obs[4];
  ref.reset(101, obs);  // env 1 is seeded 100 + 1
  for (int i = 0; i < 4; ++i) EXPECT_EQ(venv.observations()[4 + i], obs[i]);
  const int actions[3] = {1, 1, 1};
  bool ended = false;
  for (int k = 0; k < 500 && !ended; ++k) {
    venv.step(actions);
    const auto r = ref.step(1, obs);
    if (r.terminated || r.truncated) {
      ended = true;
      EXPECT_TRUE(venv.ended(1));
      EXPECT_EQ(venv.terminated(1), r.terminated);
      for (int i = 0; i < 4; ++i) EXPECT_EQ(venv.final_observation(1)[i], obs[i]);
      // The returned observation is the first of the next episode.
      ref.reset(obs);
      for (int i = 0; i < 4; ++i) EXPECT_EQ(venv.observations()[4 + i], obs[i]);
    } else {
      EXPECT_FALSE(venv.ended(1));
      for (int i = 0; i < 4; ++i) EXPECT_EQ(venv.observations()[4 + i], obs[i]);
    }
  }
  EXPECT_TRUE(ended);
}

TEST(RunningNormalizer, MatchesBatchStatisticsAndFreezes) {
  RunningNormalizer norm(2);
  std::vector<float> data;
  Rng rng(1);
  for (int k = 0; k < 3000; ++k) {
    data.push_back(static_cast<float>(3.0 + 2.0 * rng.normal()));
    data.push_back(static_cast<float>(-1.0 + 0.5 * rng.normal()));
  }
  for (int k = 0; k < 3000; k += 100) norm.update(data.data() + 2 * k, 100);
  double m0 = 0, v0 = 0;
  for (int k = 0; k < 3000; ++k) m0 += data[2 * k];
  m0 /= 3000;
  for (int k = 0; k < 3000; ++k) v0 += (data[2 * k] - m0) * (data[2 * k] - m0);
  v0 /= 3000;
  EXPECT_NEAR(norm.mean()[0], m0, 1e-6);
  EXPECT_NEAR(norm.var()[0], v0, 1e-4);
  EXPECT_NEAR(norm.var()[1], 0.25, 0.02);
  const float x[2] = {static_cast<float>(m0), 100.0f};
  float z[2];
  norm.normalize(x, z, 1);
  EXPECT_NEAR(z[0], 0.0, 1e-5);
  EXPECT_FLOAT_EQ(z[1], 10.0f);  // clipped
  norm.set_frozen(true);
  const auto before = norm.mean();
  norm.update(data.data(), 100);
  EXPECT_EQ(norm.mean(), before);
}

TEST(Rng, StateRoundTripsAndNormalsAreStandard) {
  Rng a(5);
  for (int k = 0; k < 7; ++k) a.normal();
  Rng b(0);
  b.set_state(a.state());
  for (int k = 0; k < 10; ++k) EXPECT_EQ(a.normal(), b.normal());
  double s = 0, s2 = 0;
  for (int k = 0; k < 100000; ++k) {
    const double z = a.normal();
    s += z;
    s2 += z * z;
  }
  EXPECT_NEAR(s / 1e5, 0.0, 0.01);
  EXPECT_NEAR(s2 / 1e5, 1.0, 0.02);
}

}  // namespace
}  // namespace exac::envs
