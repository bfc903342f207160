// Trainer: determinism, exact resume, evaluation, the model interface.
#include "src/rl/trainer.hpp"

#include <gtest/gtest.h>
#include <torch/torch.h>

#include <cmath>

#include "models/actor_critic.hpp"
#include "src/rl/evaluation.hpp"
#include "src/rl/play.hpp"
#include "tests/test_util.hpp"

namespace exac::rl {
namespace {

io::Config small(const std::string& algorithm) {
  io::Config c;
  c.env.name = "ChallengingCartPole-v1";
  c.train.algorithm = algorithm;
  c.train.num_envs = 4;
  c.train.n_steps = 8;
  c.train.episodes = 40;
  c.train.eval_every = 10;
  c.train.eval_episodes = 3;
  c.train.seed = 3;
  c.model.hidden = 16;
  return c;
}

// Saves `part` (a run stopped early) in dir, resumes it from that checkpoint and runs it on to
// `target_episodes`: what every exact-resume test compares with the run made in one go.
std::unique_ptr<Trainer> save_and_resume(Trainer& part, const std::string& dir, int64_t target_episodes) {
  part.save_checkpoint(dir + "/ck.pt");
  auto rest = Trainer::resume(dir + "/ck.pt");
  rest->set_target_episodes(target_episodes);
  rest->run();
  return rest;
}

class ResumeTest : public ::testing::TestWithParam<std::string> {};

TEST_P(ResumeTest, StoppedAndResumedRunEndsBitIdentical) {
  const auto dir = exac::testing::temp_dir("resume_" + GetParam());
  Trainer whole(small(GetParam()));
  whole.run();

  io::Config first = small(GetParam());
  first.train.episodes = 17;
  Trainer part(first);
  part.run();
  auto rest = save_and_resume(part, dir, 40);

  EXPECT_EQ(rest->progress().episodes, whole.progress().episodes);
  EXPECT_EQ(rest->progress().env_steps, whole.progress().env_steps);
  EXPECT_EQ(rest->progress().updates, whole.progress().updates);
  EXPECT_EQ(rest->parameters_crc(), whole.parameters_crc());
}

INSTANTIATE_TEST_SUITE_P(Algorithms, ResumeTest, ::testing::Values("a2c", "episodic"));

TEST(Trainer, StepKeyedRegimeScheduleResumesExactly) {
  // The change comes after the checkpoint, so a resumed run must know how many
  // steps each env has taken (the checkpoint's lifetime_steps) to place it.
  const auto dir = exac::testing::temp_dir("resume_step_regimes");
  auto config = [](int64_t episodes, bool with_regimes) {
    io::Config c = small("a2c");
    c.train.episodes = episodes;
    if (with_regimes) c.env.overrides = {{"regime_clock", "steps"}, {"regimes", "150:force_mag=-10"}};
    return c;
  };
  Trainer whole(config(40, true));
  whole.run();
  Trainer stationary(config(40, false));
  stationary.run();
  EXPECT_NE(whole.parameters_crc(), stationary.parameters_crc());  // the shift happened within the run

  Trainer part(config(17, true));
  part.run();
  ASSERT_LT(part.progress().env_steps, 4 * 150);  // before any env reached step 150
  auto rest = save_and_resume(part, dir, 40);
  EXPECT_EQ(rest->progress().env_steps, whole.progress().env_steps);
  EXPECT_EQ(rest->parameters_crc(), whole.parameters_crc());
}

TEST(Trainer, AnnealsTheLearningRateOverTheStepBudgetAndResumesExactly) {
  // The schedule follows train.max_env_steps; episodes only stop the first part.
  io::Config c = small("a2c");
  c.train.episodes = 100000;
  c.train.max_env_steps = 800;
  c.train.eval_every = 0;
  c.train.lr_anneal = true;
  Trainer whole(c);
  whole.run();
  io::Config constant = c;
  constant.train.lr_anneal = false;
  Trainer flat(constant);
  flat.run();
  EXPECT_EQ(whole.progress().env_steps, flat.progress().env_steps);
  EXPECT_NE(whole.parameters_crc(), flat.parameters_crc());

  const auto dir = exac::testing::temp_dir("resume_anneal");
  io::Config first = c;
  first.train.episodes = 17;
  Trainer part(first);
  part.run();
  ASSERT_LT(part.progress().env_steps, 800);
  auto rest = save_and_resume(part, dir, 100000);
  EXPECT_EQ(rest->progress().env_steps, whole.progress().env_steps);
  EXPECT_EQ(rest->parameters_crc(), whole.parameters_crc());
}

TEST(Trainer, SameSeedSameRunOtherSeedOtherRun) {
  Trainer a(small("a2c")), b(small("a2c"));
  a.run();
  b.run();
  EXPECT_EQ(a.parameters_crc(), b.parameters_crc());
  io::Config other = small("a2c");
  other.train.seed = 4;
  Trainer c(other);
  c.run();
  EXPECT_NE(a.parameters_crc(), c.parameters_crc());
}

TEST(Trainer, StopsAtTheFirstUpdateAfterMaxEnvSteps) {
  io::Config c = small("a2c");
  c.train.episodes = 100000;
  c.train.eval_every = 0;
  c.train.max_env_steps = 100;  // 4 envs x 8 steps = 32 per update: stops after 128
  Trainer t(c);
  EXPECT_EQ(t.run(), Trainer::Outcome::kFinished);
  EXPECT_EQ(t.progress().env_steps, 128);
  io::Config bad = small("a2c");
  bad.train.max_env_steps = -1;
  EXPECT_THROW(bad.validate(), io::UsageError);
}

TEST(Trainer, EpisodicPlaysOneEpisodePerUpdate) {
  io::Config c = small("episodic");
  c.train.episodes = 5;
  Trainer t(c);
  t.run();
  EXPECT_EQ(t.progress().episodes, 5);
  EXPECT_EQ(t.progress().updates, 5);
}

struct Recorder : TrainerSink {
  std::vector<EpisodeRecord> episodes;
  std::vector<EvalRecord> evals;
  int iterations = 0;
  void on_episode(const EpisodeRecord& r) override { episodes.push_back(r); }
  void on_eval(const EvalRecord& r, const Trainer&) override { evals.push_back(r); }
  void on_iteration(const Trainer&) override { ++iterations; }
};

TEST(Trainer, SinksSeeEveryEpisodeAndStopFlagInterrupts) {
  Trainer t(small("a2c"));
  Recorder rec;
  t.add_sink(&rec);
  EXPECT_EQ(t.run(), Trainer::Outcome::kFinished);
  ASSERT_EQ(static_cast<int64_t>(rec.episodes.size()), t.progress().episodes);
  for (size_t k = 0; k < rec.episodes.size(); ++k) {
    EXPECT_EQ(rec.episodes[k].episode, static_cast<int64_t>(k + 1));
    EXPECT_EQ(rec.episodes[k].reward, static_cast<double>(rec.episodes[k].length));
  }
  EXPECT_GE(rec.evals.size(), 3u);
  std::atomic<bool> stop{true};
  Trainer u(small("a2c"));
  EXPECT_EQ(u.run(&stop), Trainer::Outcome::kInterrupted);
  EXPECT_EQ(u.progress().updates, 0);
}

TEST(Evaluation, IsDeterministicAndChecksObservationSpace) {
  const auto dir = exac::testing::temp_dir("evaluate");
  Trainer t(small("a2c"));
  t.run();
  t.save_checkpoint(dir + "/ck.pt");
  EvaluationRequest req;
  req.episodes = 7;
  const auto a = evaluate_checkpoint(dir + "/ck.pt", req);
  const auto b = evaluate_checkpoint(dir + "/ck.pt", req);
  EXPECT_EQ(a.rewards, b.rewards);
  EXPECT_EQ(a.rewards.size(), 7u);
  req.env_name = "CartPole-v1";
  EXPECT_EQ(evaluate_checkpoint(dir + "/ck.pt", req).env_name, "CartPole-v1");
  req.env_overrides["mask_velocity"] = "true";
  EXPECT_THROW(evaluate_checkpoint(dir + "/ck.pt", req), io::UsageError);
}

// Episodes run in chunks that end together: the estimate counts a running
// episode's steps against the time limit, so 250 of 500 steps is half done
// while no episode has finished (it read 0 and then jumped to the end).
TEST(Evaluation, ProgressCountsTheStepsOfRunningEpisodes) {
  EvaluationRequest req;
  req.episodes = 512;
  int64_t finished = -1;
  double work = -1.0;
  req.progress = [&](int64_t f, int64_t, double w) { finished = f, work = w; };
  const auto observe = progress_observer(req);
  std::vector<uint8_t> done(256, 0);
  const torch::Tensor x, m;
  const std::vector<std::unique_ptr<envs::Env>> pool;
  for (int step = 0; step < 250; ++step) {
    observe(StepView{0, 500, done, nullptr, nullptr, x, m, nullptr, nullptr, pool});
    observe(StepView{256, 500, done, nullptr, nullptr, x, m, nullptr, nullptr, pool});
  }
  EXPECT_EQ(finished, 0);
  EXPECT_DOUBLE_EQ(work, 0.5);
  std::fill(done.begin(), done.begin() + 128, uint8_t{1});  // half of the first chunk ends at step 251
  observe(StepView{0, 500, done, nullptr, nullptr, x, m, nullptr, nullptr, pool});
  EXPECT_EQ(finished, 128);
  EXPECT_DOUBLE_EQ(work, (128 + 128 * 251.0 / 500 + 256 * 0.5) / 512);
}

TEST(Evaluation, ValueTracesPairEveryStepWithItsRewardAndChangeNoEpisode) {
  // A time limit of 10 steps: episodes of an untrained model end both ways. 300 episodes are two
  // chunks, played on two threads.
  torch::manual_seed(5);
  models::ModelSpec spec;
  spec.kind = models::ModelKind::kModel1;
  spec.hidden = 8;
  auto m = models::make_model(spec);
  const auto env = envs::resolve_env("CartPole-v1", {{"max_episode_steps", "10"}});
  std::vector<ValueTrace> traces;
  const auto plain = play_episodes(*m, nullptr, env, PlayOptions(300, 21).parallel(2));
  const auto traced = play_episodes(*m, nullptr, env, PlayOptions(300, 21).parallel(2).trace(&traces));
  EXPECT_EQ(plain, traced);
  ASSERT_EQ(traces.size(), 300u);
  int truncated = 0, terminated = 0;
  for (size_t i = 0; i < traces.size(); ++i) {
    const auto& tr = traces[i];
    EXPECT_EQ(tr.values.size(), tr.rewards.size());
    EXPECT_EQ(static_cast<double>(tr.rewards.size()), plain[i]);  // +1 per step
    if (tr.truncated) {
      EXPECT_EQ(tr.rewards.size(), 10u);
      EXPECT_TRUE(std::isfinite(tr.bootstrap));
      EXPECT_NE(tr.bootstrap, 0.0f);
      ++truncated;
    } else {
      EXPECT_EQ(tr.bootstrap, 0.0f);
      ++terminated;
    }
  }
  EXPECT_GT(truncated, 0);
  EXPECT_GT(terminated, 0);
  // The first value of an episode is the model's value of its first window.
  {
    c10::InferenceMode guard;
    m->eval();
    auto e = envs::make_env(env);
    std::vector<float> obs(4);
    e->reset(21, obs.data());
    const auto x = torch::zeros({1, m->window_length(), 4});
    const auto mask = torch::zeros({1, m->window_length()});
    x[0][m->window_length() - 1] = torch::from_blob(obs.data(), {4}).clone();
    mask[0][m->window_length() - 1] = 1.0f;
    EXPECT_NEAR(m->forward(x, mask).value.item<float>(), traces[0].values[0], 1e-5);
  }
}

TEST(Evaluation, FitsTheCriticInRewardUnits) {
  const auto dir = exac::testing::temp_dir("evaluate_values");
  io::Config c = small("a2c");
  c.train.normalize_rewards = true;
  Trainer t(c);
  t.run();
  t.save_checkpoint(dir + "/ck.pt");
  EvaluationRequest req;
  req.episodes = 6;
  EXPECT_FALSE(evaluate_checkpoint(dir + "/ck.pt", req).value.has_value());
  req.values = true;
  const auto r = evaluate_checkpoint(dir + "/ck.pt", req);
  ASSERT_TRUE(r.value.has_value());
  double steps = 0;
  for (double x : r.rewards) steps += x;  // +1 per step
  EXPECT_EQ(static_cast<double>(r.value->steps), steps);
  EXPECT_EQ(r.gamma, c.train.gamma);
  EXPECT_GT(r.value_scale, 1.0);  // returns of tens of steps, scaled to unit variance in training
  EXPECT_TRUE(std::isfinite(r.value->mean_value));
}

TEST(Models, BaselineForwardShapesAndUnknownKind) {
  models::ModelSpec spec;
  auto m = models::make_model(spec);
  const auto out = m->forward(torch::randn({5, 1, 4}), torch::ones({5, 1}));
  EXPECT_EQ(out.logits.sizes(), (std::vector<int64_t>{5, 2}));
  EXPECT_EQ(out.value.sizes(), (std::vector<int64_t>{5}));
  EXPECT_THROW(m->forward(torch::randn({5, 4}), torch::ones({5, 1})), c10::Error);
  EXPECT_THROW(models::parse_model_kind("transformer"), std::invalid_argument);
}

}  // namespace
}  // namespace exac::rl
