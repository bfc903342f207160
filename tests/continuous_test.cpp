// Continuous actions (docs/continuous.md): the collector's Gaussian
// sampling and clipping, exact resumption, learning, checkpoints.
#include <gtest/gtest.h>
#include <torch/torch.h>

#include <cmath>

#include "envs/registry.hpp"
#include "models/actor_critic.hpp"
#include "src/rl/checkpoint.hpp"
#include "src/rl/evaluation.hpp"
#include "src/rl/losses.hpp"
#include "src/rl/rollout.hpp"
#include "src/rl/trainer.hpp"
#include "tests/test_util.hpp"

namespace exac::rl {
namespace {

io::Config small(const std::string& env, const std::string& kind) {
  io::Config c;
  c.env.name = env;
  c.model.kind = kind;
  c.model.hidden = 16;
  c.train.algorithm = "ppo";
  c.train.num_envs = 4;
  c.train.n_steps = 32;
  c.train.ppo_minibatches = 4;
  c.train.episodes = 12;
  c.train.eval_every = 4;
  c.train.eval_episodes = 2;
  c.train.stop_reward = 0;
  c.train.seed = 7;
  return c;
}

TEST(Continuous, TheCollectorSamplesTheGaussianAndStepsItsClippedValues) {
  // A wide policy (std e^1.5 = 4.5) on MountainCarContinuous, whose reward
  // charges the action as given (0.1 a^2, unclipped in the env): the rewards
  // recorded are those of the clipped values, and each log-probability is
  // that of the unclipped sample under the policy that drew it.
  io::Config c = small("MountainCarContinuous-v0", "baseline");
  c.model.log_std_init = 1.5;
  const envs::EnvSettings env = c.env.resolve();
  const models::ModelSpec spec = model_spec(c, env);
  ASSERT_TRUE(spec.continuous);
  ASSERT_EQ(spec.action_low, std::vector<double>{-1.0});
  torch::manual_seed(1);
  auto model = models::make_model(spec);
  RolloutCollector collector(env, 2, 11, 1);
  collector.reset();
  Rng rng(3);
  Rollout r;
  collector.collect(*model, torch::kCPU, 40, false, rng, r, [](double, int64_t, int64_t) {});
  ASSERT_EQ(r.action_size, 1);
  const Minibatch all = r.tensors(torch::kCPU);
  ASSERT_EQ(all.actions.sizes(), (std::vector<int64_t>{80, 1}));
  EXPECT_EQ(all.actions.dtype(), torch::kFloat);
  EXPECT_GT((all.actions.abs() > 1).sum().item<int64_t>(), 20)
      << "few samples past the bounds: the test proves little";
  torch::NoGradGuard no_grad;
  const torch::Tensor want =
      gaussian_log_prob(model->forward(all.windows, all.masks).logits, model->log_std(), all.actions);
  EXPECT_LE((want - all.logp).abs().max().item<double>(), 1e-4);

  // Env 0 replayed with the clipped values gives the rewards recorded.
  auto replay = envs::make_env(env);
  std::vector<float> obs(2);
  replay->reset(11, obs.data());
  for (int64_t t = 0; t < r.steps; ++t) {
    const double a = std::clamp(static_cast<double>(r.action_values[t * 2]), -1.0, 1.0);
    const auto step = replay->step(&a, obs.data());
    ASSERT_FLOAT_EQ(r.rewards[t * 2], static_cast<float>(step.reward)) << "step " << t;
  }
}

class ContinuousResume : public ::testing::TestWithParam<std::string> {};

TEST_P(ContinuousResume, StoppedAndResumedRunEndsBitIdentical) {
  // Pendulum's episodes are 200 steps: 12 episodes of 4 envs are 19 updates of PPO.
  const auto dir = exac::testing::temp_dir("continuous_resume_" + GetParam());
  io::Config c = small("Pendulum-v1", GetParam());
  if (GetParam() == "model1") c.model.memory = "carried";
  c.train.bptt = 8;
  Trainer whole(c);
  whole.run();
  io::Config first = c;
  first.train.episodes = 5;
  Trainer part(first);
  part.run();
  part.save_checkpoint(dir + "/ck.pt");
  auto rest = Trainer::resume(dir + "/ck.pt");
  rest->set_target_episodes(12);
  rest->run();
  EXPECT_EQ(rest->progress().env_steps, whole.progress().env_steps);
  EXPECT_EQ(rest->parameters_crc(), whole.parameters_crc());

  // The checkpoint records the action space, and the model loads as a Gaussian policy.
  const LoadedCheckpoint ck = load_checkpoint(dir + "/ck.pt");
  EXPECT_EQ(ck.header.at("model").at("action_space"),
            nlohmann::json::parse(R"({"continuous": true, "n": 1, "low": [-2.0], "high": [2.0]})"));
  EXPECT_TRUE(ck.model->spec().continuous);
  EXPECT_EQ(ck.model->log_std().numel(), 1);
}

INSTANTIATE_TEST_SUITE_P(Models, ContinuousResume, ::testing::Values("baseline", "model1"));

TEST(Continuous, PpoLeavesMountainCarsStandstill) {
  // The trap of MountainCarContinuous is the return of about 0 of not
  // moving. A Gaussian of std 1 (log_std_init 0) over actions clipped to
  // [-1, 1] reaches the flag within the first episodes, and PPO keeps it.
  io::Config c = small("MountainCarContinuous-v0", "baseline");
  c.env.overrides["normalize"] = "true";
  c.model.hidden = 64;
  c.train.num_envs = 8;
  c.train.n_steps = 256;
  c.train.ppo_epochs = 10;
  c.train.ppo_minibatches = 32;
  c.train.lr = 3e-4;
  c.train.normalize_rewards = true;
  c.train.max_env_steps = 16384;
  c.train.episodes = 1000;
  c.train.eval_every = 0;
  c.train.seed = 0;
  const auto dir = exac::testing::temp_dir("continuous_mcc");
  Trainer trainer(c);
  trainer.run();
  trainer.save_checkpoint(dir + "/ck.pt");
  EvaluationRequest request;
  request.episodes = 10;
  const EvaluationResult result = evaluate_checkpoint(dir + "/ck.pt", request);
  double mean = 0;
  for (double v : result.rewards) mean += v / 10;
  EXPECT_GT(mean, 80.0);
}

}  // namespace
}  // namespace exac::rl
