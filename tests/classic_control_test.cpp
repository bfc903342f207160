// Acrobot-v1 and MountainCar-v0: hand-computed steps, Gymnasium's edge cases
// (the wrap at +-pi, velocity bounds, the left wall, the goal), invariants,
// and the Env interface contract every environment shares. Whole random
// trajectories against a numpy transcription of Gymnasium: tools/gym_reference.py.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <stdexcept>

#include "envs/acrobot.hpp"
#include "envs/continuous_control.hpp"
#include "envs/mountain_car.hpp"
#include "envs/registry.hpp"
#include "envs/vector_env.hpp"

namespace exac::envs {
namespace {

constexpr double kPi = 3.14159265358979323846;

// --- MountainCar-v0 ---------------------------------------------------------

TEST(MountainCar, StepMatchesHandComputation) {
  // From (-0.5, 0) pushing right: v = 0 + (1 * 0.001 + cos(-1.5) * -0.0025), x = -0.5 + v.
  MountainCar env;
  float obs[2];
  env.reset_to({-0.5, 0.0}, obs);
  EXPECT_FLOAT_EQ(obs[0], -0.5f);
  EXPECT_FLOAT_EQ(obs[1], 0.0f);
  const auto r = env.step(2, obs);
  const double v = 0.001 + std::cos(-1.5) * -0.0025;  // 0.001 - 0.0025 * 0.0707372 = 0.000823157
  EXPECT_NEAR(v, 0.000823156996, 1e-12);
  EXPECT_DOUBLE_EQ(env.physical_state()[1], v);
  EXPECT_DOUBLE_EQ(env.physical_state()[0], -0.5 + v);
  EXPECT_EQ(obs[0], static_cast<float>(-0.5 + v));
  EXPECT_EQ(r.reward, -1.0);
  EXPECT_FALSE(r.terminated);
  // No push: gravity alone, cos(3x) * -0.0025.
  env.reset_to({-0.2, 0.01}, obs);
  env.step(1, obs);
  EXPECT_DOUBLE_EQ(env.physical_state()[1], 0.01 + (0 * 0.001 + std::cos(-0.6000000000000001) * -0.0025));
}

TEST(MountainCar, VelocityIsClippedAndTheLeftWallStopsTheCar) {
  MountainCar env;
  float obs[2];
  env.reset_to({-0.8, 0.0699}, obs);  // cos(-2.4) < 0: gravity helps too
  env.step(2, obs);
  EXPECT_EQ(env.physical_state()[1], 0.07);  // clipped to max_speed
  EXPECT_EQ(env.physical_state()[0], -0.8 + 0.07);
  env.reset_to({-1.19, -0.05}, obs);
  env.step(0, obs);
  EXPECT_EQ(env.physical_state()[0], -1.2);  // clipped to min_position
  EXPECT_EQ(env.physical_state()[1], 0.0);   // and the velocity dropped to 0
  // At the wall with a positive velocity nothing is zeroed.
  env.reset_to({-1.2, 0.0}, obs);
  env.step(2, obs);
  EXPECT_GT(env.physical_state()[1], 0.0);
}

TEST(MountainCar, TerminatesAtTheGoalWithNonNegativeVelocity) {
  MountainCar env;
  float obs[2];
  env.reset_to({0.49, 0.02}, obs);
  const auto r = env.step(2, obs);
  EXPECT_TRUE(r.terminated);
  EXPECT_EQ(r.reward, -1.0);         // -1 on the terminating step too
  env.reset_to({0.52, -0.01}, obs);  // past the goal but rolling back: not done
  EXPECT_FALSE(env.step(0, obs).terminated);
  env.reset_to({0.59, 0.05}, obs);  // clipped at 0.6, still the goal
  EXPECT_TRUE(env.step(2, obs).terminated);
  EXPECT_EQ(env.physical_state()[0], 0.6);
}

TEST(MountainCar, TruncatesAt200AndResetsInRange) {
  MountainCar env;
  float obs[2];
  for (uint64_t seed = 0; seed < 200; ++seed) {
    env.reset(seed, obs);
    EXPECT_GE(obs[0], -0.6f);
    EXPECT_LE(obs[0], -0.4f);
    EXPECT_EQ(obs[1], 0.0f);
  }
  env.reset(3, obs);
  StepResult r;
  int steps = 0;
  do {
    r = env.step(1, obs);  // no push never reaches the goal
    ++steps;
  } while (!r.terminated && !r.truncated);
  EXPECT_EQ(steps, 200);
  EXPECT_TRUE(r.truncated);
  EXPECT_FALSE(r.terminated);
  EXPECT_THROW(env.step(1, obs), std::logic_error);
  EXPECT_THROW(env.reset_to({0.0}, obs), std::invalid_argument);
}

TEST(MountainCar, MaskedObservesOnlyThePosition) {
  const auto s = resolve_env("MountainCar-v0", {{"mask_velocity", "true"}});
  EXPECT_EQ(observation_size(s), 1);
  EXPECT_EQ(observation_names(s), std::vector<std::string>{"position"});
  const auto env = make_env(s, 0);
  float obs[1];
  env->reset_to({-0.5, 0.03}, obs);
  env->step(2, obs);
  EXPECT_EQ(obs[0], static_cast<float>(env->physical_state()[0]));
}

// --- Acrobot-v1 -------------------------------------------------------------

TEST(Acrobot, ObservationIsCosSinAndVelocities) {
  Acrobot env;
  float obs[6];
  env.reset_to({0.3, -1.2, 0.5, -2.0}, obs);
  EXPECT_EQ(obs[0], static_cast<float>(std::cos(0.3)));
  EXPECT_EQ(obs[1], static_cast<float>(std::sin(0.3)));
  EXPECT_EQ(obs[2], static_cast<float>(std::cos(-1.2)));
  EXPECT_EQ(obs[3], static_cast<float>(std::sin(-1.2)));
  EXPECT_EQ(obs[4], 0.5f);
  EXPECT_EQ(obs[5], -2.0f);
}

TEST(Acrobot, HangingAtRestStaysAtRestWithoutTorque) {
  // cos(-pi/2) is 6e-17, not 0: the rest state moves by rounding only.
  Acrobot env;
  float obs[6];
  env.reset_to({0, 0, 0, 0}, obs);
  for (int k = 0; k < 50; ++k) env.step(1, obs);
  for (double v : env.physical_state()) EXPECT_NEAR(v, 0.0, 1e-12);
}

TEST(Acrobot, TorqueAcceleratesTheJointsInOppositeDirections) {
  // From rest, d1 = 0.25 + 2.25 + 2 = 4.5, d2 = 0.25 + 0.5 + 1 = 1.75, phi = 0, so
  // ddtheta2 = a / (1.25 - 1.75^2 / 4.5) = a / 0.56944, ddtheta1 = -d2 ddtheta2 / d1.
  // Over one step of 0.2 s the velocities move by about dt times these (to
  // within 10%: the coupling terms grow with the velocities during the step).
  Acrobot env;
  float obs[6];
  env.reset_to({0, 0, 0, 0}, obs);
  env.step(2, obs);  // torque +1
  const auto s = env.physical_state();
  const double dd2 = 1.0 / (1.25 - 1.75 * 1.75 / 4.5), dd1 = -1.75 * dd2 / 4.5;
  EXPECT_NEAR(s[3], 0.2 * dd2, 0.1 * std::abs(0.2 * dd2));
  EXPECT_NEAR(s[2], 0.2 * dd1, 0.1 * std::abs(0.2 * dd1));
  EXPECT_GT(s[3], 0.0);
  EXPECT_LT(s[2], 0.0);
  EXPECT_NEAR(s[1], 0.5 * 0.04 * dd2, 0.1 * 0.02 * dd2);  // x = a t^2 / 2, to first order
}

TEST(Acrobot, AnglesWrapIntoMinusPiPi) {
  Acrobot env;
  float obs[6];
  env.reset_to({kPi - 0.01, -kPi + 0.01, 1.0, -1.0}, obs);
  env.step(1, obs);
  const auto s = env.physical_state();
  EXPECT_LT(s[0], 0.0);  // passed +pi, came back at -pi
  EXPECT_GE(s[0], -kPi);
  EXPECT_GT(s[1], 0.0);  // passed -pi, came back at +pi
  EXPECT_LE(s[1], kPi);
  EXPECT_EQ(obs[1], static_cast<float>(std::sin(s[0])));
}

TEST(Acrobot, VelocitiesAreBounded) {
  Acrobot env;
  float obs[6];
  env.reset_to({0.0, 0.0, 4 * kPi, 9 * kPi}, obs);
  env.step(2, obs);
  const auto s = env.physical_state();
  EXPECT_LE(std::abs(s[2]), 4 * kPi);
  EXPECT_LE(std::abs(s[3]), 9 * kPi);
  env.reset_to({0.0, 0.0, 30.0, -60.0}, obs);  // beyond the bounds: clipped after one step
  env.step(1, obs);
  EXPECT_EQ(std::abs(env.physical_state()[2]) <= 4 * kPi, true);
  EXPECT_EQ(env.physical_state()[3], -9 * kPi);
}

TEST(Acrobot, TerminatesAboveTheLineWithRewardZero) {
  Acrobot env;
  float obs[6];
  env.reset_to({kPi, 0.0, 0.0, 0.0}, obs);  // upright: -cos(pi) - cos(pi) = 2 > 1
  const auto r = env.step(1, obs);
  EXPECT_TRUE(r.terminated);
  EXPECT_EQ(r.reward, 0.0);
  env.reset_to({0.0, 0.0, 0.0, 0.0}, obs);
  const auto r2 = env.step(1, obs);
  EXPECT_FALSE(r2.terminated);
  EXPECT_EQ(r2.reward, -1.0);
}

TEST(Acrobot, ResetIsUniformInRangeRoundedToFloat32AndTruncatesAt500) {
  Acrobot env;
  float obs[6];
  for (uint64_t seed = 0; seed < 100; ++seed) {
    env.reset(seed, obs);
    for (double v : env.physical_state()) {
      EXPECT_LE(std::abs(v), 0.1);
      EXPECT_EQ(v, static_cast<double>(static_cast<float>(v)));
    }
  }
  env.reset(1, obs);
  int steps = 0;
  StepResult r;
  do {
    r = env.step(1, obs);  // no torque never swings up
    ++steps;
  } while (!r.terminated && !r.truncated);
  EXPECT_EQ(steps, 500);
  EXPECT_TRUE(r.truncated);
  EXPECT_THROW(env.step(3, obs), std::logic_error);  // ended: the episode check comes first
  env.reset(2, obs);
  EXPECT_THROW(env.step(3, obs), std::invalid_argument);
  EXPECT_THROW(env.step(-1, obs), std::invalid_argument);
}

TEST(Acrobot, MaskedObservesTheFourAngleFeatures) {
  const auto s = resolve_env("Acrobot-v1", {{"mask_velocity", "true"}});
  EXPECT_EQ(observation_names(s),
            (std::vector<std::string>{"cos_theta1", "sin_theta1", "cos_theta2", "sin_theta2"}));
}

// --- Pendulum-v1 --------------------------------------------------------------

TEST(Pendulum, StepMatchesHandComputationAndClipsTheTorque) {
  // From (theta, theta_dot) = (1, 0.5) with u = 1: theta_dot' = 0.5 + (15 sin 1 + 3) 0.05, clipped to 8.
  Pendulum env;
  float obs[3];
  env.reset_to({1.0, 0.5}, obs);
  EXPECT_EQ(obs[0], static_cast<float>(std::cos(1.0)));
  EXPECT_EQ(obs[2], 0.5f);
  const double u = 1.0;
  auto r = env.step(&u, obs);
  const double thdot = 0.5 + (3 * 10.0 / (2 * 1.0) * std::sin(1.0) + 3.0 / (1.0 * 1.0) * u) * 0.05;
  EXPECT_DOUBLE_EQ(env.physical_state()[1], thdot);
  EXPECT_DOUBLE_EQ(env.physical_state()[0], 1.0 + thdot * 0.05);
  EXPECT_DOUBLE_EQ(r.reward, -(1.0 + 0.1 * 0.25 + 0.001));
  EXPECT_FALSE(r.terminated);
  // A torque past the bound acts, and costs, as the bound itself.
  Pendulum a, b;
  float oa[3], ob[3];
  a.reset_to({0.3, -0.2}, oa);
  b.reset_to({0.3, -0.2}, ob);
  const double big = 7.0, bound = 2.0;
  EXPECT_EQ(a.step(&big, oa).reward, b.step(&bound, ob).reward);
  EXPECT_EQ(a.physical_state(), b.physical_state());
  // The cost reads the angle normalised into [-pi, pi): 2 pi + 0.1 costs as 0.1.
  Pendulum c;
  c.reset_to({2 * kPi + 0.1, 0.0}, obs);
  const double zero = 0.0;
  EXPECT_NEAR(c.step(&zero, obs).reward, -(0.1 * 0.1), 1e-12);
  // The speed is clipped to +-8.
  c.reset_to({kPi / 2, 7.9}, obs);
  c.step(&bound, obs);
  EXPECT_EQ(c.physical_state()[1], 8.0);
}

TEST(Pendulum, NeverTerminatesAndTruncatesAt200) {
  Pendulum env;
  float obs[3];
  env.reset(4, obs);
  int steps = 0;
  StepResult r;
  do {
    const double u = steps % 2 ? 2.0 : -2.0;
    r = env.step(&u, obs);
    ++steps;
    EXPECT_FALSE(r.terminated);
  } while (!r.truncated);
  EXPECT_EQ(steps, 200);
  EXPECT_THROW(env.step(0, obs), std::logic_error);  // an index is no torque
  env.reset(obs);
  const double bad = std::nan("");
  EXPECT_THROW(env.step(&bad, obs), std::invalid_argument);
  const auto space = env.action_space();
  EXPECT_TRUE(space.continuous);
  EXPECT_EQ(space.low, std::vector<double>{-2.0});
  EXPECT_EQ(space.high, std::vector<double>{2.0});
}

// --- MountainCarContinuous-v0 ---------------------------------------------------

TEST(MountainCarContinuous, ChargesTheActionAsGivenAndKeepsAFloat32State) {
  MountainCarContinuous a, b;
  float oa[2], ob[2];
  a.reset_to({-0.5, 0.0}, oa);
  b.reset_to({-0.5, 0.0}, ob);
  const double two = 2.0, one = 1.0;
  const auto ra = a.step(&two, oa), rb = b.step(&one, ob);
  EXPECT_EQ(a.physical_state(), b.physical_state());  // the force is clipped to 1
  EXPECT_DOUBLE_EQ(ra.reward, -0.4);                  // but the cost is of the action given
  EXPECT_DOUBLE_EQ(rb.reward, -0.1);
  const double v = 1.0 * 0.0015 - 0.0025 * std::cos(3 * -0.5);
  EXPECT_EQ(b.physical_state()[1], static_cast<double>(static_cast<float>(v)));
  EXPECT_EQ(b.physical_state()[0], static_cast<double>(static_cast<float>(-0.5 + v)));
}

TEST(MountainCarContinuous, TheGoalPays100AndTheWallStops) {
  MountainCarContinuous env;
  float obs[2];
  env.reset_to({0.449, 0.05}, obs);
  const double push = 0.5;
  const auto r = env.step(&push, obs);
  EXPECT_TRUE(r.terminated);
  EXPECT_DOUBLE_EQ(r.reward, 100.0 - 0.025);
  env.reset_to({-1.19, -0.05}, obs);
  const double back = -1.0;
  env.step(&back, obs);
  EXPECT_EQ(env.physical_state()[0], static_cast<double>(static_cast<float>(-1.2)));
  EXPECT_EQ(env.physical_state()[1], 0.0);
  env.reset(3, obs);
  int steps = 0;
  StepResult s;
  const double none = 0.0;
  do {
    s = env.step(&none, obs);
    ++steps;
  } while (!s.terminated && !s.truncated);
  EXPECT_EQ(steps, 999);
  EXPECT_TRUE(s.truncated);
}

// --- The interface, for every registered environment -------------------------

// Action k of a test sequence: k mod the action count, or for continuous actions a value that
// steps past the bounds now and then (-2.5, -1.5, ..., 2.5 in each dimension).
StepResult step_k(Env& env, int k, float* obs) {
  if (!env.continuous_actions()) return env.step(k % env.num_actions(), obs);
  const std::vector<double> a(env.num_actions(), -2.5 + k % 6);
  return env.step(a.data(), obs);
}

bool has_option(const EnvSpec& spec, const std::string& key) {
  return std::any_of(spec.options.begin(), spec.options.end(),
                     [&](const OptionSpec& o) { return o.key == key; });
}

TEST(EveryEnv, DescribesItselfAndContinuesExactlyFromASavedState) {
  for (const auto& spec : env_specs())
    for (const char* previous_action : {"false", "true"}) {
      SCOPED_TRACE(spec.name + " previous_action=" + previous_action);
      const auto settings = resolve_env(spec.name, {{"previous_action", previous_action}});
      const auto a = make_env(settings, 9), b = make_env(settings, 1234);
      const int f = a->observation_size();
      EXPECT_EQ(static_cast<int>(a->observation_names().size()), f);
      EXPECT_GE(a->num_actions(), a->continuous_actions() ? 1 : 2);
      EXPECT_GT(a->time_limit(), 0);
      EXPECT_EQ(a->state_names().size(), a->physical_state().size());
      std::vector<float> oa(f), ob(f);
      a->reset(oa.data());
      EXPECT_EQ(a->ground_truth_variables().size(), a->ground_truth().size());
      for (int k = 0; k < 7; ++k) step_k(*a, k, oa.data());
      b->set_state(a->state());
      EXPECT_EQ(b->physical_state(), a->physical_state());
      for (int k = 0; k < 40; ++k) {
        const auto ra = step_k(*a, k, oa.data());
        const auto rb = step_k(*b, k, ob.data());
        ASSERT_EQ(oa, ob);
        ASSERT_EQ(ra.reward, rb.reward);
        if (ra.terminated || ra.truncated) break;
      }
      // Every option reads back as the value it was given.
      for (const auto& o : spec.options) EXPECT_EQ(option_value(settings, o.key), settings.options.at(o.key));
    }
}

// Ground truth (exac explain) of the physics tasks: the physical state first,
// then parameters; masking makes exactly the velocities unobserved. (The
// memory tasks' ground truth: tests/memory_tasks_test.cpp.)
TEST(EveryEnv, NamesItsGroundTruthAndWhatTheAgentObserves) {
  for (const auto& spec : env_specs()) {
    if (!has_option(spec, "mask_velocity")) continue;
    SCOPED_TRACE(spec.name);
    const auto plain = make_env(resolve_env(spec.name, {}), 3);
    const auto masked = make_env(resolve_env(spec.name, {{"mask_velocity", "true"}}), 3);
    const auto vars = plain->ground_truth_variables(), hidden = masked->ground_truth_variables();
    ASSERT_EQ(vars.size(), hidden.size());
    const auto names = plain->state_names();
    ASSERT_GE(vars.size(), names.size());
    std::vector<float> obs(plain->observation_size());
    plain->reset(obs.data());
    step_k(*plain, 0, obs.data());
    const auto truth = plain->ground_truth(), physical = plain->physical_state();
    ASSERT_EQ(truth.size(), vars.size());
    int unobserved = 0;
    for (size_t i = 0; i < names.size(); ++i) {
      EXPECT_EQ(vars[i].name, names[i]);
      EXPECT_TRUE(vars[i].observed);
      EXPECT_EQ(truth[i], physical[i]);
      const bool velocity =
          names[i].find("_dot") != std::string::npos || names[i].find("velocity") != std::string::npos;
      EXPECT_EQ(hidden[i].observed, !velocity) << names[i];
      unobserved += velocity;
    }
    // Masking hides as many observations as it makes state variables unobserved.
    EXPECT_EQ(plain->observation_size() - masked->observation_size(), unobserved);
    for (size_t i = names.size(); i < vars.size(); ++i) EXPECT_FALSE(vars[i].observed) << vars[i].name;
  }
  // CartPole's parameters are those in force: a regime changes them from its episode on.
  const auto cp = make_env(resolve_env("CartPole-v1", {{"regimes", "1:length=0.8"}}), 0);
  std::vector<float> obs(4);
  cp->reset(obs.data());
  EXPECT_EQ(cp->ground_truth()[5], 0.5);
  cp->reset(obs.data());
  EXPECT_EQ(cp->ground_truth_variables()[5].name, "length");
  EXPECT_EQ(cp->ground_truth()[5], 0.8);
  // A fresh environment of the settings in force starts in that regime.
  const auto own = resolve_env("CartPole-v1", {{"regimes", "1:length=0.8;3:masspole=0.2"}});
  const auto trained = make_env(own, 0);
  trained->reset(obs.data());  // episode 0: the defaults
  const auto first = make_env(trained->settings_in_force(own), 0);
  first->reset(obs.data());
  EXPECT_EQ(first->ground_truth()[5], 0.5);
  trained->reset(obs.data());  // episode 1: length 0.8 in force
  const auto fresh = make_env(trained->settings_in_force(own), 0);
  fresh->reset(obs.data());
  EXPECT_EQ(fresh->ground_truth()[4], 0.1);
  EXPECT_EQ(fresh->ground_truth()[5], 0.8);
  EXPECT_EQ(
      make_env(resolve_env("Acrobot-v1", {}), 0)->settings_in_force(resolve_env("Acrobot-v1", {})).options,
      resolve_env("Acrobot-v1", {}).options);
}

TEST(EveryEnv, NoiseOptionAddsNoiseOnEveryEnvironment) {
  for (const char* name : {"Acrobot-v1", "MountainCar-v0", "Pendulum-v1", "MountainCarContinuous-v0"}) {
    SCOPED_TRACE(name);
    const auto clean = make_env(resolve_env(name, {}), 5);
    const auto noisy = make_env(resolve_env(name, {{"noise_std", "0.1"}}), 5);
    std::vector<float> oc(clean->observation_size()), on(oc.size());
    clean->reset(5, oc.data());
    noisy->reset(5, on.data());
    EXPECT_EQ(clean->physical_state(), noisy->physical_state());  // noise is on the observation only
    EXPECT_NE(oc, on);
  }
}

TEST(Registry, OptionsBelongToTheirEnvironment) {
  EXPECT_THROW(resolve_env("Acrobot-v1", {{"drag_coef", "0.1"}}), std::invalid_argument);
  try {
    resolve_env("MountainCar-v0", {{"regimes", "1:length=2"}});
    FAIL();
  } catch (const std::invalid_argument& e) {
    EXPECT_NE(std::string(e.what()).find("for MountainCar-v0"), std::string::npos);
  }
  EXPECT_EQ(resolve_env("MountainCar-v0", {}).integer("max_episode_steps"), 200);
  EXPECT_EQ(resolve_env("Acrobot-v1", {}).integer("max_episode_steps"), 500);
  EXPECT_EQ(find_env("Acrobot-v1").reward_threshold, -100.0);
  EXPECT_EQ(find_env("ChallengingCartPole-v1").family, find_env("CartPole-v1").family);
  EXPECT_NE(find_env("Acrobot-v1").family, find_env("MountainCar-v0").family);
  EXPECT_EQ(resolve_env("Acrobot-v1", {{"noise_std", "1e-2"}}).options.at("noise_std"), "0.01");
}

TEST(VectorEnv, StepsAnyEnvironmentWithAutoreset) {
  const auto s = resolve_env("MountainCar-v0", {{"max_episode_steps", "5"}});
  VectorEnv venv(s, 2, 40);
  EXPECT_EQ(venv.num_actions(), 3);
  venv.reset();
  MountainCar ref(CommonOptions::from(s), 0);
  float obs[2];
  ref.reset(41, obs);
  const int actions[2] = {2, 2};
  for (int k = 0; k < 5; ++k) {
    venv.step(actions);
    ref.step(2, obs);
  }
  EXPECT_TRUE(venv.truncated(1));
  EXPECT_EQ(venv.final_observation(1)[0], obs[0]);
  ref.reset(obs);
  EXPECT_EQ(venv.observations()[2], obs[0]);
}

}  // namespace
}  // namespace exac::envs
