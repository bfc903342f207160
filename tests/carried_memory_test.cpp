// Carried memory (model.memory = carried, docs/memory.md): one GRU step per
// observation from the state carried through the episode, trained through
// time over rollout segments; its rollouts, minibatches and resume.
#include <gtest/gtest.h>
#include <torch/torch.h>

#include <functional>
#include <vector>

#include "models/actor_critic.hpp"
#include "models/executors/kernels.hpp"
#include "src/io/config.hpp"
#include "src/rl/rollout.hpp"
#include "src/rl/trainer.hpp"

namespace exac {
namespace {

std::shared_ptr<models::ActorCriticImpl> carried(models::ModelKind kind = models::ModelKind::kModel1,
                                                 models::GruBackend backend = models::GruBackend::kReference,
                                                 bool critic_trains_memory = false) {
  torch::manual_seed(3);
  models::ModelSpec s;
  s.kind = kind;
  s.gru_backend = backend;
  s.critic_trains_memory = critic_trains_memory;
  s.observation_size = 3;
  s.num_actions = 4;
  s.hidden = 8;
  s.memory = models::Memory::kCarried;
  if (kind == models::ModelKind::kModel4) s.mode = models::PathMode::kDual;
  auto m = models::make_model(s);
  m->eval();
  return m;
}

// forward_step over a segment one step at a time from h0, the state zeroed
// where starts is 1: each step's output and state, checked against the
// sequence's rows of that step; `also` adds a test's own checks per step.
std::vector<models::CarriedStep> steps_match_sequence(
    models::ActorCriticImpl& m, const torch::Tensor& obs, const torch::Tensor& starts,
    const torch::Tensor& h0, const models::PolicyOutput& seq,
    const std::function<void(int64_t, const models::CarriedStep&, const torch::Tensor&)>& also = {}) {
  const int64_t l = obs.size(0), b = obs.size(1);
  std::vector<models::CarriedStep> steps;
  torch::Tensor h = h0;
  for (int64_t k = 0; k < l; ++k) {
    h = h * (1 - starts[k]).unsqueeze(-1);
    const models::CarriedStep step = m.forward_step(obs[k], h);
    EXPECT_TRUE(torch::allclose(step.out.logits, seq.logits.narrow(0, k * b, b), 1e-5, 1e-6)) << k;
    EXPECT_TRUE(torch::allclose(step.out.value, seq.value.narrow(0, k * b, b), 1e-5, 1e-6)) << k;
    if (also) also(k, step, h);
    steps.push_back(step);
    h = step.state;
  }
  return steps;
}

TEST(CarriedMemory, TheModelsWithAUnidirectionalGruCarry) {
  auto m = carried();
  EXPECT_EQ(m->state_size(), 8);
  EXPECT_EQ(m->window_length(), 1);
  EXPECT_EQ(carried(models::ModelKind::kModel2)->state_size(), 8);
  EXPECT_EQ(carried(models::ModelKind::kModel4)->state_size(), 8);  // its uni path's state
  EXPECT_EQ(carried(models::ModelKind::kModel4)->window_length(), 1);
  for (auto kind : {models::ModelKind::kModel3, models::ModelKind::kBaseline}) {
    models::ModelSpec s;
    s.kind = kind;
    s.memory = models::Memory::kCarried;
    EXPECT_THROW(models::make_model(s), std::invalid_argument) << models::model_kind_name(kind);
  }
  models::ModelSpec window;
  window.kind = models::ModelKind::kModel1;
  EXPECT_EQ(models::make_model(window)->state_size(), 0);
  EXPECT_THROW(models::make_model(window)->forward_step(torch::zeros({1, 4}), torch::zeros({1, 64})),
               c10::Error);
}

// A sequence with episode starts equals the same steps taken one at a time,
// the state zeroed where an episode begins; a window of one observation is
// an episode's first step.
class CarriedBackends : public ::testing::TestWithParam<models::GruBackend> {};
INSTANTIATE_TEST_SUITE_P(Backends, CarriedBackends,
                         ::testing::Values(models::GruBackend::kReference, models::GruBackend::kFused),
                         [](const auto& info) { return std::string(models::gru_backend_name(info.param)); });

TEST_P(CarriedBackends, SequenceEqualsStepByStepWithResets) {
  if (GetParam() == models::GruBackend::kFused && !models::onednn_available()) GTEST_SKIP() << "no oneDNN";
  auto m = carried(models::ModelKind::kModel1, GetParam());
  torch::NoGradGuard no_grad;
  const int64_t l = 7, b = 3;
  const torch::Tensor obs = torch::randn({l, b, 3});
  torch::Tensor starts = torch::zeros({l, b});
  starts[0][0] = 1;
  starts[3][1] = 1;
  starts[5][2] = 1;
  const torch::Tensor h0 = torch::randn({b, 8});
  const models::PolicyOutput seq = m->forward_sequence(obs, starts, h0, l);
  steps_match_sequence(*m, obs, starts, h0, seq,
                       [](int64_t, const models::CarriedStep& step, const torch::Tensor&) {
                         EXPECT_TRUE(torch::allclose(step.state, step.out.hidden.at("uni")));
                       });
  const models::CarriedStep first = m->forward_step(obs[0], torch::zeros({b, 8}));
  const models::PolicyOutput window = m->forward(obs[0].unsqueeze(1), torch::ones({b, 1}));
  EXPECT_TRUE(torch::allclose(first.out.logits, window.logits, 1e-6, 1e-7));
  const auto last = m->forward_sequence_last(obs, starts, h0);
  EXPECT_TRUE(torch::allclose(last.logits, seq.logits.narrow(0, (l - 1) * b, b), 1e-5, 1e-6));
  EXPECT_TRUE(torch::allclose(last.hidden.at("uni"), seq.hidden.at("uni").narrow(0, (l - 1) * b, b)));
  // The state carries what the episode showed: another first observation changes a later step.
  const torch::Tensor other = obs.clone();
  other[1][1] += 1.0;
  const auto seq2 = m->forward_sequence(other, starts, h0, l);
  EXPECT_FALSE(torch::allclose(seq2.logits.narrow(0, 2 * b + 1, 1), seq.logits.narrow(0, 2 * b + 1, 1)));
  EXPECT_TRUE(torch::allclose(seq2.logits.narrow(0, 4 * b + 1, 1), seq.logits.narrow(0, 4 * b + 1, 1)))
      << "the episode start at step 3 of env 1 forgets step 1";
}

// model4 carries its uni path's state in every mode; its bi path reads the
// newest observation from the state before it. In each mode a sequence
// equals its steps, the state returned is the uni GRU's whatever the mode,
// and the bi path reads the past only through that state.
class CarriedModel4 : public ::testing::TestWithParam<std::tuple<models::GruBackend, models::PathMode>> {};
INSTANTIATE_TEST_SUITE_P(BackendsAndModes, CarriedModel4,
                         ::testing::Combine(::testing::Values(models::GruBackend::kReference,
                                                              models::GruBackend::kFused),
                                            ::testing::Values(models::PathMode::kBi, models::PathMode::kUni,
                                                              models::PathMode::kDual)),
                         [](const auto& info) {
                           return std::string(models::gru_backend_name(std::get<0>(info.param))) + "_" +
                                  models::path_mode_name(std::get<1>(info.param));
                         });

TEST_P(CarriedModel4, SequenceEqualsStepByStepInEveryMode) {
  const auto [backend, mode] = GetParam();
  if (backend == models::GruBackend::kFused && !models::onednn_available()) GTEST_SKIP() << "no oneDNN";
  auto m = carried(models::ModelKind::kModel4, backend);
  m->set_mode(mode);
  auto uni = carried(models::ModelKind::kModel4, backend);  // the same parameters (seeded), in uni mode
  uni->set_mode(models::PathMode::kUni);
  torch::NoGradGuard no_grad;
  const int64_t l = 6, b = 3;
  const torch::Tensor obs = torch::randn({l, b, 3});
  torch::Tensor starts = torch::zeros({l, b});
  starts[2][1] = 1;
  const torch::Tensor h0 = torch::randn({b, 8});
  const models::PolicyOutput seq = m->forward_sequence(obs, starts, h0, l);
  const models::PathMode path = mode;  // a lambda captures no structured binding in C++17
  steps_match_sequence(
      *m, obs, starts, h0, seq, [&](int64_t k, const models::CarriedStep& step, const torch::Tensor& h) {
        const models::CarriedStep pv = m->forward_step_policy_value(obs[k], h);
        EXPECT_TRUE(torch::allclose(pv.out.logits, step.out.logits, 1e-5, 1e-6)) << k;
        EXPECT_TRUE(torch::allclose(pv.out.value, step.out.value, 1e-5, 1e-6)) << k;
        EXPECT_TRUE(torch::allclose(step.state, uni->forward_step(obs[k], h).state, 1e-6, 1e-7)) << k;
        EXPECT_EQ(step.out.hidden.count("bi"), path != models::PathMode::kUni ? 1u : 0u);
        EXPECT_EQ(step.out.hidden.count("uni"), path != models::PathMode::kBi ? 1u : 0u);
      });
  // The same through forward_sequence_mode from a model in another mode.
  const auto other = uni->forward_sequence_mode(obs, starts, h0, l, mode);
  EXPECT_TRUE(torch::allclose(other.logits, seq.logits, 1e-5, 1e-6));
  // The last step alone (explain's horizon) is the sequence's last rows.
  const auto last = m->forward_sequence_last(obs, starts, h0);
  EXPECT_TRUE(torch::allclose(last.logits, seq.logits.narrow(0, (l - 1) * b, b), 1e-5, 1e-6));
  EXPECT_TRUE(torch::allclose(last.value, seq.value.narrow(0, (l - 1) * b, b), 1e-5, 1e-6));
  EXPECT_EQ(last.hidden.size(), seq.hidden.size());
  // A window is read from a zero state: its first step is an episode's first step.
  const models::CarriedStep first = m->forward_step(obs[0], torch::zeros({b, 8}));
  const models::PolicyOutput window = m->forward(obs[0].unsqueeze(1), torch::ones({b, 1}));
  EXPECT_TRUE(torch::allclose(first.out.logits, window.logits, 1e-5, 1e-6));
  const models::CarriedStep second = m->forward_step(obs[1], first.state);
  const models::PolicyOutput two = m->forward(obs.narrow(0, 0, 2).transpose(0, 1), torch::ones({b, 2}));
  EXPECT_TRUE(torch::allclose(second.out.logits, two.logits, 1e-5, 1e-6));
}

// The bi path's read of the state before its step is cut where truncated
// BPTT cuts the recurrence: step 4 of a block of 4 starting there reads
// step 3's state detached, so its gradient reaches its own observation only.
TEST_P(CarriedModel4, BiPathGradientsStopWhereBpttCuts) {
  const auto [backend, mode] = GetParam();
  if (backend == models::GruBackend::kFused && !models::onednn_available()) GTEST_SKIP() << "no oneDNN";
  auto m = carried(models::ModelKind::kModel4, backend);
  m->set_mode(mode);
  m->train();
  const int64_t l = 6, b = 2;
  auto reach = [&](int64_t bptt, int64_t k) {
    torch::Tensor obs = torch::randn({l, b, 3}, torch::requires_grad());
    const auto out = m->forward_sequence(obs, torch::zeros({l, b}), torch::zeros({b, 8}), bptt);
    out.logits.narrow(0, k * b, 1).sum().backward();
    std::vector<bool> touched;
    for (int64_t j = 0; j < l; ++j) touched.push_back(obs.grad()[j][0].abs().sum().item<double>() > 0);
    return touched;
  };
  EXPECT_EQ(reach(4, 4), (std::vector<bool>{false, false, false, false, true, false}));
  EXPECT_EQ(reach(4, 5), (std::vector<bool>{false, false, false, false, true, true}));
  EXPECT_EQ(reach(l, 3), (std::vector<bool>{true, true, true, true, false, false}));
}

// Truncated BPTT: the gradient of step k's policy reaches back to the start
// of its bptt block, never further, and never across an episode start.
TEST_P(CarriedBackends, GradientsFlowThroughAtMostBpttSteps) {
  if (GetParam() == models::GruBackend::kFused && !models::onednn_available()) GTEST_SKIP() << "no oneDNN";
  auto m = carried(models::ModelKind::kModel1, GetParam());
  m->train();
  const int64_t l = 6, b = 2;
  auto reach = [&](int64_t bptt, const torch::Tensor& starts, int64_t k) {
    torch::Tensor obs = torch::randn({l, b, 3}, torch::requires_grad());
    const auto out = m->forward_sequence(obs, starts, torch::zeros({b, 8}), bptt);
    out.logits.narrow(0, k * b, 1).sum().backward();
    std::vector<bool> touched;
    for (int64_t j = 0; j < l; ++j) touched.push_back(obs.grad()[j][0].abs().sum().item<double>() > 0);
    return touched;
  };
  const torch::Tensor none = torch::zeros({l, b});
  EXPECT_EQ(reach(l, none, 5), (std::vector<bool>{true, true, true, true, true, true}));
  EXPECT_EQ(reach(2, none, 5), (std::vector<bool>{false, false, false, false, true, true}));
  EXPECT_EQ(reach(4, none, 5), (std::vector<bool>{false, false, false, false, true, true}));
  EXPECT_EQ(reach(4, none, 3), (std::vector<bool>{true, true, true, true, false, false}));
  torch::Tensor reset = torch::zeros({l, b});
  reset[3][0] = 1;
  EXPECT_EQ(reach(l, reset, 5), (std::vector<bool>{false, false, false, true, true, true}));
}

// The critic's loss trains the memory only where critic_trains_memory asks:
// by default its gradient stops at the memory's output (the GRU, and model4's
// paths), on either backend, while the actor's reaches it; the outputs are the
// same either way (docs/memory.md, "Value scale").
class CriticGradient : public ::testing::TestWithParam<std::tuple<models::ModelKind, models::GruBackend>> {};
INSTANTIATE_TEST_SUITE_P(
    ModelsAndBackends, CriticGradient,
    ::testing::Combine(::testing::Values(models::ModelKind::kModel1, models::ModelKind::kModel4),
                       ::testing::Values(models::GruBackend::kReference, models::GruBackend::kFused)),
    [](const auto& info) {
      return std::string(models::model_kind_name(std::get<0>(info.param))) + "_" +
             models::gru_backend_name(std::get<1>(info.param));
    });

TEST_P(CriticGradient, StopsAtTheMemoryUnlessAsked) {
  const auto [kind, backend] = GetParam();
  if (backend == models::GruBackend::kFused && !models::onednn_available()) GTEST_SKIP() << "no oneDNN";
  const int64_t l = 5, b = 2;
  torch::manual_seed(11);
  const torch::Tensor obs = torch::randn({l, b, 3}), starts = torch::zeros({l, b}), h0 = torch::randn({b, 8});
  // The summed |gradient| of the memory's parameters and of the critic head's.
  struct Reach {
    double memory = 0, critic = 0;
    torch::Tensor value;
  };
  auto reach = [&](bool trains, bool of_value) {
    auto m = carried(kind, backend, trains);
    m->train();
    const auto out = m->forward_sequence(obs, starts, h0, l);
    (of_value ? out.value.sum() : out.logits.sum()).backward();
    Reach r;
    r.value = out.value.detach();
    for (const auto& p : m->named_parameters()) {
      if (!p.value().grad().defined()) continue;
      const double g = p.value().grad().abs().sum().item<double>();
      const std::string& name = p.key();
      if (name.rfind("critic.", 0) == 0)
        r.critic += g;
      else if (name.rfind("actor.", 0) != 0)
        r.memory += g;
    }
    return r;
  };
  const Reach stopped = reach(false, true), through = reach(true, true);
  EXPECT_EQ(stopped.memory, 0.0) << "the critic's loss reached the memory";
  EXPECT_GT(stopped.critic, 0.0);
  EXPECT_GT(through.memory, 0.0) << "critic_trains_memory = true: the critic's loss trains the memory";
  EXPECT_DOUBLE_EQ(stopped.critic, through.critic);
  EXPECT_TRUE(torch::equal(stopped.value, through.value));
  EXPECT_GT(reach(false, false).memory, 0.0) << "the actor's loss trains the memory";
}

// A carried rollout stores each env's state at the segment's start and where
// episodes begin; its minibatches are whole env sequences, and a slice of
// envs gives the same outputs as the whole batch's rows of those envs.
TEST(CarriedMemory, RolloutMinibatchesAreWholeEnvSequences) {
  const auto env = envs::resolve_env("RepeatFirst-v0", {});
  auto model = models::make_model([] {
    models::ModelSpec s;
    s.kind = models::ModelKind::kModel1;
    s.num_actions = 4;
    s.hidden = 8;
    s.memory = models::Memory::kCarried;
    return s;
  }());
  rl::RolloutCollector collector(env, 4, 7, static_cast<int>(model->window_length()));
  collector.reset();
  Rng rng(1);
  rl::Rollout rollout;
  int64_t episodes = 0;
  auto count = [&](double, int64_t, int64_t) { ++episodes; };
  collector.collect(*model, torch::kCPU, 30, false, rng, rollout, count);
  ASSERT_EQ(rollout.state_size, 8);
  EXPECT_EQ(rollout.initial_state, std::vector<float>(32, 0.0f));
  for (int i = 0; i < 4; ++i) EXPECT_EQ(rollout.starts[i], 1.0f);  // every env begins an episode
  // The next segment starts where this one left off: a state that is not zero.
  collector.collect(*model, torch::kCPU, 30, false, rng, rollout, count);
  EXPECT_NE(rollout.initial_state, std::vector<float>(32, 0.0f));
  // Episodes of 51 steps: the second segment (steps 30-59) begins one at step 21.
  for (int i = 0; i < 4; ++i) {
    EXPECT_EQ(rollout.starts[21 * 4 + i], 1.0f);
    EXPECT_EQ(rollout.starts[20 * 4 + i], 0.0f);
  }
  EXPECT_EQ(episodes, 4);
  // Recomputing the segment from its initial state gives the values it was collected with.
  rl::compute_advantages(rollout, 0.99, 0.95, false);
  const rl::Minibatch all = rollout.tensors(torch::kCPU);
  ASSERT_TRUE(all.sequences());
  EXPECT_EQ(all.units(), 4);
  torch::NoGradGuard no_grad;
  model->eval();
  const auto whole = all.forward(*model, 30);
  EXPECT_TRUE(torch::allclose(whole.value, all.values, 1e-5, 1e-6));
  const rl::Minibatch two = all.slice(1, 2);
  EXPECT_EQ(two.actions.size(0), 60);
  const auto part = two.forward(*model, 30);
  const auto rows = whole.logits.reshape({30, 4, -1}).narrow(1, 1, 2).reshape({60, -1});
  EXPECT_TRUE(torch::allclose(part.logits, rows, 1e-5, 1e-6));
  const rl::Minibatch picked = all.select(torch::tensor({3, 0}, torch::kLong));
  EXPECT_TRUE(torch::equal(picked.state[0], all.state[3]));
  EXPECT_TRUE(
      torch::equal(picked.actions.reshape({30, 2}).select(1, 0), all.actions.reshape({30, 4}).select(1, 3)));
}

// Bad input: one line naming the field (tests/cli_envs_test.sh trains,
// resumes and evaluates a carried agent).
TEST(CarriedMemory, ConfigChecksNameTheProblem) {
  io::Config c;
  c.model.kind = "model1";
  c.model.memory = "carried";
  c.train.n_steps = 8;
  c.train.bptt = 8;
  c.train.ppo_minibatches = 4;
  EXPECT_NO_THROW(c.validate());
  auto fails = [](io::Config bad, const std::string& text) {
    try {
      bad.validate();
      ADD_FAILURE() << "accepted: " << text;
    } catch (const io::UsageError& e) {
      EXPECT_NE(std::string(e.what()).find(text), std::string::npos) << e.what();
    }
  };
  io::Config bad = c;
  bad.model.memory = "caried";
  fails(bad, "model.memory must be window or carried, got 'caried'");
  bad = c;
  bad.model.kind = "model3";
  fails(bad, "model.memory = carried: model3 has no carried mode");
  bad.model.kind = "baseline";
  fails(bad, "model.memory = carried: baseline has no recurrent state to carry");
  io::Config dual = c;
  dual.model.kind = "model4";
  EXPECT_NO_THROW(dual.validate());
  EXPECT_EQ(io::unused_reason(dual, "model.memory"), "");
  bad = c;
  bad.train.bptt = 0;
  fails(bad, "train.bptt must be in [1, train.n_steps = 8]");
  bad = c;
  bad.train.bptt = 9;
  fails(bad, "train.bptt must be in [1, train.n_steps = 8]");
  bad = c;
  bad.train.algorithm = "ppo";
  bad.train.num_envs = 2;
  fails(bad, "train.ppo_minibatches must be in [1, train.num_envs = 2] with model.memory = carried");
  EXPECT_EQ(io::unused_reason(c, "train.bptt"), "");
  io::Config window = c;
  window.model.memory = "window";
  EXPECT_EQ(io::unused_reason(window, "train.bptt"), "it applies to model.memory = carried");
  EXPECT_EQ(io::unused_reason(c, "model.critic_trains_memory"), "");
  EXPECT_EQ(io::unused_reason(window, "model.critic_trains_memory"), "it applies to model.memory = carried");
}

}  // namespace
}  // namespace exac
