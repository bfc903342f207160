// The pieces the trainer is made of: losses against hand-worked examples,
// the loss scale, the collector's bootstrap rule, data-parallel gradients.
#include <gtest/gtest.h>
#include <torch/torch.h>

#include <atomic>
#include <cmath>
#include <stdexcept>
#include <thread>

#include "envs/registry.hpp"
#include "models/actor_critic.hpp"
#include "src/common/parallel.hpp"
#include "src/io/config.hpp"
#include "src/rl/amp.hpp"
#include "src/rl/data_parallel.hpp"
#include "src/rl/learner.hpp"
#include "src/rl/losses.hpp"
#include "src/rl/rollout.hpp"
#include "src/rl/training_state.hpp"

namespace exac::rl {
namespace {

torch::Tensor t(std::vector<float> v) { return torch::tensor(v); }
double scalar(const torch::Tensor& x) { return x.item<double>(); }

TEST(Learner, SetsTheLearningRateOfEveryParameterGroup) {
  io::Config c;
  c.train.lr = 3e-3;
  models::ModelSpec spec;
  Learner learner(c, spec, torch::kCPU);
  auto lr_of = [&](size_t g) {
    return static_cast<torch::optim::AdamOptions&>(learner.optimizer().param_groups().at(g).options()).lr();
  };
  ASSERT_FALSE(learner.optimizer().param_groups().empty());
  EXPECT_EQ(lr_of(0), 3e-3);
  learner.set_learning_rate(1e-4);
  for (size_t g = 0; g < learner.optimizer().param_groups().size(); ++g) EXPECT_EQ(lr_of(g), 1e-4);
}

TEST(Losses, EntropyOfTwoDistributions) {
  // H(0.5, 0.5) = ln 2; H(0.9, 0.1) = -(0.9 ln 0.9 + 0.1 ln 0.1) = 0.325083
  const torch::Tensor logp = torch::log(torch::tensor({{0.5f, 0.5f}, {0.9f, 0.1f}}));
  EXPECT_NEAR(scalar(entropy(logp)), (std::log(2.0) + 0.3250830) / 2, 1e-6);
}

TEST(Losses, PolicyGradientIsMinusMeanLogProbTimesAdvantage) {
  // eq. 23: -mean([ln 0.5 * 1, ln 0.25 * -2]) = -(−0.693147 + 2.772589) / 2
  EXPECT_NEAR(scalar(policy_gradient_loss(torch::log(t({0.5f, 0.25f})), t({1, -2}))), -1.0397208, 1e-6);
}

TEST(Losses, ClippedSurrogateClipsTheRatioOnTheSideThatWouldGain) {
  const torch::Tensor old_logp = torch::log(t({0.5f, 0.5f}));
  const torch::Tensor logp_a = torch::log(t({0.75f, 0.25f}));  // ratios 1.5 and 0.5
  // A = +1: min(1.5, 1.2) = 1.2 and min(0.5, 0.8) = 0.5 -> -(1.2 + 0.5) / 2
  EXPECT_NEAR(scalar(clipped_surrogate_loss(logp_a, old_logp, t({1, 1}), 0.2)), -0.85, 1e-6);
  // A = -1: min(-1.5, -1.2) = -1.5 and min(-0.5, -0.8) = -0.8 -> (1.5 + 0.8) / 2
  EXPECT_NEAR(scalar(clipped_surrogate_loss(logp_a, old_logp, t({-1, -1}), 0.2)), 1.15, 1e-6);
  // Inside the clip range it is the importance-weighted policy gradient.
  EXPECT_NEAR(scalar(clipped_surrogate_loss(torch::log(t({0.55f})), torch::log(t({0.5f})), t({2}), 0.2)),
              -2.2, 1e-6);
}

TEST(Losses, ValueLossAndItsClippedForm) {
  // eq. 24: ((2 - 1)^2 + (0 - 2)^2) / 2
  EXPECT_NEAR(scalar(value_loss(t({1, 2}), t({2, 0}))), 2.5, 1e-6);
  // V_clip = [1.2, 0.8]; max([1, 0.25], [3.24, 0.64]) -> (3.24 + 0.64) / 2
  EXPECT_NEAR(scalar(clipped_value_loss(t({2, 0.5f}), t({1, 1}), t({3, 0}), 0.2)), 1.94, 1e-5);
}

TEST(Losses, LossTermsPickTheFormsTheSettingsName) {
  models::PolicyOutput out;
  out.logits = torch::log(torch::tensor({{0.75f, 0.25f}, {0.5f, 0.5f}}));
  out.value = t({2, 0.5f});
  Minibatch b;
  b.actions = torch::tensor({0, 1}, torch::kInt64).unsqueeze(1);
  b.logp = torch::log(t({0.5f, 0.5f}));
  b.advantages = t({1, 1});
  b.returns = t({3, 0});
  b.values = t({1, 1});
  const LossTerms plain = loss_terms(out, {}, b, {false, true, 0.2});
  EXPECT_NEAR(scalar(plain.policy), -(std::log(0.75) + std::log(0.5)) / 2, 1e-6);
  EXPECT_NEAR(scalar(plain.value), (1 + 0.25) / 2.0, 1e-6);  // clip_value only with the clipped surrogate
  const LossTerms clipped = loss_terms(out, {}, b, {true, true, 0.2});
  EXPECT_NEAR(scalar(clipped.policy), -(1.2 + 1.0) / 2, 1e-6);  // ratios 1.5 (clipped) and 1
  EXPECT_NEAR(scalar(clipped.value), 1.94, 1e-5);
  EXPECT_NEAR(scalar(weighted_loss(clipped, 0.5, 0.1)),
              scalar(clipped.policy) + 0.5 * scalar(clipped.value) - 0.1 * scalar(clipped.entropy), 1e-6);
}

TEST(Losses, GaussianLogProbabilityAndEntropyByHand) {
  // log N(1 | 0, 1) = -1/2 - log(2 pi) / 2; log N(1 | 0, 2^2) = -(1/2)^2 / 2 - log 2 - log(2 pi) / 2.
  const double c = 0.5 * std::log(2.0 * M_PI);
  const torch::Tensor mean = torch::tensor({{0.0f, 0.0f}, {1.0f, -1.0f}});
  const torch::Tensor log_std = torch::tensor({0.0f, static_cast<float>(std::log(2.0))});
  const torch::Tensor actions = torch::tensor({{1.0f, 1.0f}, {1.0f, 3.0f}});
  const torch::Tensor lp = gaussian_log_prob(mean, log_std, actions);
  ASSERT_EQ(lp.sizes(), (std::vector<int64_t>{2}));
  EXPECT_NEAR(lp[0].item<double>(), (-0.5 - c) + (-0.125 - std::log(2.0) - c), 1e-6);
  EXPECT_NEAR(lp[1].item<double>(), (0.0 - c) + (-2.0 - std::log(2.0) - c), 1e-6);  // z = 0 and (3 + 1) / 2
  // sum over values of log sigma + (1 + log 2 pi) / 2
  EXPECT_NEAR(scalar(gaussian_entropy(log_std)), std::log(2.0) + 2 * (0.5 + c), 1e-6);
}

TEST(Losses, LossTermsOfAGaussianPolicy) {
  // With log_std defined the policy is N(out.logits, exp(log_std)^2) and
  // actions are the values sampled; the ratio and entropy follow from it.
  models::PolicyOutput out;
  out.logits = torch::tensor({{0.5f}, {-1.0f}});
  out.value = t({0, 0});
  const torch::Tensor log_std = torch::tensor({-0.5f}, torch::requires_grad());
  Minibatch b;
  b.actions = torch::tensor({{1.0f}, {-1.0f}});
  b.logp = gaussian_log_prob(out.logits, log_std.detach(), b.actions);  // taken by this very policy
  b.advantages = t({1, -1});
  b.returns = t({0, 0});
  b.values = t({0, 0});
  const LossTerms terms = loss_terms(out, log_std, b, {true, false, 0.2});
  EXPECT_NEAR(scalar(terms.policy), -(1.0 - 1.0) / 2, 1e-6);  // ratio 1 for both
  EXPECT_NEAR(scalar(terms.approx_kl), 0.0, 1e-7);
  EXPECT_NEAR(scalar(terms.entropy), -0.5 + 0.5 * (1 + std::log(2.0 * M_PI)), 1e-6);
  // The entropy term's gradient reaches log_std: d entropy / d log_std = 1.
  terms.entropy.backward();
  EXPECT_NEAR(log_std.grad()[0].item<double>(), 1.0, 1e-6);
}

TEST(LossScaler, HalvesAndSkipsOnInfAndDoublesAfterItsInterval) {
  LossScaler s(true);
  torch::Tensor p = torch::zeros({2}, torch::requires_grad());
  p.mutable_grad() = torch::full({2}, 4.0 * s.scale());
  EXPECT_TRUE(s.unscale({p}));
  EXPECT_FLOAT_EQ(p.grad()[0].item<float>(), 4.0f);
  EXPECT_EQ(s.scale(), LossScaler::kInitialScale);

  p.mutable_grad() = torch::tensor({1.0f, std::numeric_limits<float>::infinity()});
  EXPECT_FALSE(s.unscale({p}));
  EXPECT_EQ(s.scale(), LossScaler::kInitialScale / 2);
  EXPECT_EQ(s.good_steps(), 0);

  for (int64_t k = 1; k < LossScaler::kGrowthInterval; ++k) {
    p.mutable_grad() = torch::ones({2});
    ASSERT_TRUE(s.unscale({p}));
    ASSERT_EQ(s.scale(), LossScaler::kInitialScale / 2);
  }
  p.mutable_grad() = torch::ones({2});
  EXPECT_TRUE(s.unscale({p}));
  EXPECT_EQ(s.scale(), LossScaler::kInitialScale);  // doubled after kGrowthInterval good steps

  LossScaler floor(true);
  floor.set_state(1.0, 0);
  p.mutable_grad() = torch::full({2}, std::nan(""));
  EXPECT_FALSE(floor.unscale({p}));
  EXPECT_EQ(floor.scale(), 1.0);  // never below 1
  EXPECT_FALSE(LossScaler(false).enabled());
}

TEST(EverySchedule, FiresOncePerPeriodAndSkipsWhatWasJumped) {
  EverySchedule e(20);
  EXPECT_FALSE(e.due(19));
  EXPECT_TRUE(e.due(20));
  EXPECT_FALSE(e.due(21));
  EXPECT_TRUE(e.due(65));  // 40 and 60 were passed in one iteration: one firing
  EXPECT_EQ(e.next, 80);
  EverySchedule never(0);
  EXPECT_FALSE(never.due(1000));
}

// A baseline whose critic is the constant c: V(s) = c for every state.
std::shared_ptr<models::ActorCriticImpl> constant_critic(float c) {
  models::ModelSpec spec;
  spec.kind = models::ModelKind::kBaseline;
  spec.hidden = 8;
  auto model = models::make_model(spec);
  torch::NoGradGuard no_grad;
  for (auto& p : model->named_parameters()) {
    if (p.key().rfind("critic", 0) != 0) continue;
    p.value().zero_();
  }
  // The critic's last bias is the only one whose zeroing leaves an output of 0.
  auto params = model->named_parameters();
  std::string last_bias;
  for (const auto& p : params)
    if (p.key().rfind("critic", 0) == 0 && p.key().find("bias") != std::string::npos) last_bias = p.key();
  params[last_bias].fill_(c);
  return model;
}

TEST(RolloutCollector, BootstrapsOnTruncationAndNeverOnTermination) {
  torch::manual_seed(0);
  const float c = 7.5f;
  auto model = constant_critic(c);
  const envs::EnvSettings env = envs::resolve_env("CartPole-v1", {{"max_episode_steps", "30"}});
  RolloutCollector collector(env, /*num_envs=*/3, /*seed=*/11, /*window=*/1);
  collector.reset();
  Rng rng(5);
  Rollout r;
  int episodes = 0;
  collector.collect(*model, torch::Device(torch::kCPU), 200, false, rng, r,
                    [&](double, int64_t, int64_t) { ++episodes; });
  ASSERT_EQ(r.steps, 200);
  int terminations = 0, truncations = 0;
  for (int64_t k = 0; k < r.rows(); ++k) {
    EXPECT_FLOAT_EQ(r.values[k], c);
    if (r.terminated[k]) {
      ++terminations;
      EXPECT_EQ(r.next_values[k], 0.0f) << "row " << k;  // no bootstrap past a termination
    } else if (r.ended[k]) {
      ++truncations;
      EXPECT_FLOAT_EQ(r.next_values[k], c) << "row " << k;  // V(final observation)
    } else {
      EXPECT_FLOAT_EQ(r.next_values[k], c) << "row " << k;  // V(s_{t+1})
    }
  }
  EXPECT_GT(terminations, 0);
  EXPECT_GT(truncations, 0);
  EXPECT_EQ(episodes, terminations + truncations);
  EXPECT_EQ(collector.env_steps(), 600);
}

TEST(WorkerThreads, RunEveryTaskOnceAndEachTaskOnTheSameThreadEveryTime) {
  WorkerThreads pool;
  std::vector<std::thread::id> first(3), again(3);
  std::vector<int> runs(3, 0);
  pool.run(3, [&](int64_t k) {
    first[k] = std::this_thread::get_id();
    ++runs[k];
  });
  pool.run(2, [&](int64_t k) { ++runs[k]; });  // fewer tasks than workers: the third stays idle
  pool.run(3, [&](int64_t k) {
    again[k] = std::this_thread::get_id();
    ++runs[k];
  });
  EXPECT_EQ(runs, (std::vector<int>{3, 3, 2}));
  EXPECT_EQ(first[0], std::this_thread::get_id());  // task 0 on the caller
  EXPECT_NE(first[1], first[2]);
  EXPECT_NE(first[1], first[0]);
  EXPECT_EQ(first, again);
}

TEST(WorkerThreads, RethrowTheLowestFailingTaskAfterAllFinished) {
  WorkerThreads pool;
  std::vector<int> done(4, 0);
  try {
    pool.run(4, [&](int64_t k) {
      done[k] = 1;
      if (k >= 2) throw std::runtime_error("task " + std::to_string(k));
    });
    FAIL() << "no exception";
  } catch (const std::runtime_error& e) {
    EXPECT_STREQ(e.what(), "task 2");
  }
  EXPECT_EQ(done, (std::vector<int>{1, 1, 1, 1}));
  std::atomic<int> after{0};
  pool.run(4, [&](int64_t) { ++after; });  // still usable
  EXPECT_EQ(after, 4);
}

TEST(Replicas, TwoSlicesGiveTheGradientOfTheWholeMinibatch) {
  torch::manual_seed(1);
  models::ModelSpec spec;
  spec.kind = models::ModelKind::kModel1;
  spec.hidden = 8;
  spec.window = 4;
  auto model = models::make_model(spec);
  auto reference = models::copy_model(*model);
  Replicas replicas;
  replicas.build(*model, 1, 3, torch::Device(torch::kCPU));
  const int64_t rows = 10;
  const torch::Tensor x = torch::randn({rows, 4, 4});
  const torch::Tensor m = torch::ones({rows, 4});
  auto loss_of = [&](models::ActorCriticImpl& net, int64_t from, int64_t to) {
    const auto out = net.forward(x.narrow(0, from, to - from), m.narrow(0, from, to - from));
    return (out.logits.pow(2).sum(-1) + out.value).sum() / static_cast<double>(rows);
  };
  replicas.run(*model, 2, rows, 1, [&](int64_t, models::ActorCriticImpl& net, int64_t from, int64_t to) {
    loss_of(net, from, to).backward();
  });
  loss_of(*reference, 0, rows).backward();
  const auto mine = model->parameters(), want = reference->parameters();
  ASSERT_EQ(mine.size(), want.size());
  for (size_t j = 0; j < mine.size(); ++j)
    EXPECT_TRUE(torch::allclose(mine[j].grad(), want[j].grad(), 1e-5, 1e-6)) << "parameter " << j;
  replicas.sync_from(*model);
  EXPECT_FALSE(replicas[0].parameters()[0].grad().defined());
}

}  // namespace
}  // namespace exac::rl
