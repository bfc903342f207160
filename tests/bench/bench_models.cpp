// Model latency: acting (B = 1, 16) per model and mode, greedy acting
// without the critic, acting with logits and value alone (rollout
// collection), saliency's forward and two backwards, one PPO minibatch
// update, and end-to-end PPO training
// throughput, each on both GRU backends (the last argument: 0 reference,
// 1 fused); and a training step's time stage by stage (training_stages).
// Run: tools/bench.sh
#include <benchmark/benchmark.h>
#include <malloc.h>
#include <torch/torch.h>

#include <cstdlib>

#include "models/actor_critic.hpp"
#include "models/executors/fused_heads.hpp"
#include "models/recurrent.hpp"
#include "src/rl/losses.hpp"
#include "src/rl/play.hpp"
#include "src/rl/rollout.hpp"
#include "src/rl/trainer.hpp"

namespace exac::models {
namespace {

const char* kModes[] = {"", "bi", "uni", "dual"};
const char* kBackends[] = {"reference", "fused"};

std::string label(int64_t mode, int64_t backend) {
  return std::string(kModes[mode]) + (mode > 0 ? " " : "") + kBackends[backend];
}

std::shared_ptr<ActorCriticImpl> build(const std::string& kind, int mode, int64_t backend) {
  mallopt(M_MMAP_THRESHOLD, 32 << 20);
  mallopt(M_TRIM_THRESHOLD, 256 << 20);
  const char* threads = std::getenv("EXAC_BENCH_THREADS");  // intra-op threads (default 1)
  at::set_num_threads(threads ? std::atoi(threads) : 1);
  torch::manual_seed(0);
  ModelSpec spec;
  spec.kind = parse_model_kind(kind);
  spec.window = 8;
  spec.hidden = 64;
  spec.dropout = kind == "model4" ? 0.1 : 0.0;
  spec.gru_backend = models::parse_gru_backend(kBackends[backend]);
  auto m = make_model(spec);
  if (mode > 0) m->set_mode(parse_path_mode(kModes[mode]));
  return m;
}

// args: batch, mode index (model4), backend
void act(benchmark::State& state, const char* kind) {
  auto m = build(kind, static_cast<int>(state.range(1)), state.range(2));
  m->eval();
  const int64_t b = state.range(0);
  const torch::Tensor w = torch::randn({b, 8, 4});
  const torch::Tensor mask = torch::ones({b, 8});
  torch::NoGradGuard no_grad;
  for (auto _ : state) {
    const auto out = m->forward(w, mask);
    benchmark::DoNotOptimize(out.logits.argmax(-1).data_ptr<int64_t>());
  }
  state.SetLabel(label(state.range(1), state.range(2)));
}
BENCHMARK_CAPTURE(act, baseline, "baseline")->Args({1, 0, 0})->Args({16, 0, 0})->Unit(benchmark::kMicrosecond);

// model1 with carried memory: one GRU step from the state per action
// (docs/memory.md), beside act/model1's window of 8. args: batch, backend,
// and 0: forward_step (every output), 1: forward_step_policy_value (what
// collection, greedy play and exac act ask for).
void act_carried(benchmark::State& state) {
  mallopt(M_MMAP_THRESHOLD, 32 << 20);
  at::set_num_threads(1);
  torch::manual_seed(0);
  ModelSpec spec;
  spec.kind = state.range(3) == 0 ? ModelKind::kModel1 : ModelKind::kModel4;
  spec.mode = state.range(3) == 2 ? PathMode::kUni : PathMode::kBi;  // model4's
  spec.hidden = 64;
  spec.memory = Memory::kCarried;
  spec.gru_backend = models::parse_gru_backend(kBackends[state.range(1)]);
  auto m = make_model(spec);
  m->eval();
  const int64_t b = state.range(0);
  const torch::Tensor obs = torch::randn({b, 4});
  torch::Tensor h = torch::zeros({b, 64});
  torch::NoGradGuard no_grad;
  for (auto _ : state) {
    const CarriedStep step = state.range(2) ? m->forward_step_policy_value(obs, h) : m->forward_step(obs, h);
    h = step.state;
    benchmark::DoNotOptimize(step.out.logits.argmax(-1).data_ptr<int64_t>());
  }
  const char* kinds[] = {"model1", "model4 bi", "model4 uni"};
  state.SetLabel(std::string(kinds[state.range(3)]) + " carried " + kBackends[state.range(1)] +
                 (state.range(2) ? " policy-value" : ""));
}
// args: batch, backend, policy-value, model (0 model1, 1 model4 bi, 2 model4 uni)
BENCHMARK(act_carried)->ArgsProduct({{1, 16}, {0, 1}, {0, 1}, {0, 1, 2}})->Unit(benchmark::kMicrosecond);
BENCHMARK_CAPTURE(act, model1, "model1")->ArgsProduct({{1, 16}, {0}, {0, 1}})->Unit(benchmark::kMicrosecond);
BENCHMARK_CAPTURE(act, model3, "model3")->ArgsProduct({{1, 16}, {0}, {0, 1}})->Unit(benchmark::kMicrosecond);
BENCHMARK_CAPTURE(act, model4, "model4")->ArgsProduct({{1, 16, 256}, {1, 2, 3}, {0, 1}})->Unit(benchmark::kMicrosecond);

// Greedy play (exac evaluate, periodic evaluations, mode comparisons): the
// logits alone, without the critic; rollout collection and exac act: the
// logits and the value, without attention weights or hidden states.
// args: batch, mode index, backend
void act_model4(benchmark::State& state, bool with_value) {
  auto m = build("model4", static_cast<int>(state.range(1)), state.range(2));
  m->eval();
  const int64_t b = state.range(0);
  const torch::Tensor w = torch::randn({b, 8, 4});
  const torch::Tensor mask = torch::ones({b, 8});
  torch::NoGradGuard no_grad;
  for (auto _ : state) {
    if (with_value) {
      const auto out = m->forward_policy_value(w, mask);
      benchmark::DoNotOptimize(out.logits.argmax(-1).data_ptr<int64_t>());
      benchmark::DoNotOptimize(out.value.data_ptr<float>());
    } else {
      benchmark::DoNotOptimize(m->forward_logits(w, mask).argmax(-1).data_ptr<int64_t>());
    }
  }
  state.SetLabel(label(state.range(1), state.range(2)));
}
void act_logits(benchmark::State& state) { act_model4(state, false); }
void act_policy_value(benchmark::State& state) { act_model4(state, true); }
BENCHMARK(act_logits)->ArgsProduct({{1, 16, 256}, {1, 2, 3}, {1}})->Unit(benchmark::kMicrosecond);
BENCHMARK(act_policy_value)->ArgsProduct({{1, 16, 256}, {1, 2, 3}, {1}})->Unit(benchmark::kMicrosecond);

// Saliency (exac explain): 512 windows through the forward and two backward
// passes for the window's gradient (policy, then value), as
// src/explain/sanity.cpp's saliency_rows, with the weights frozen as there
// (1) or requiring gradients (0: the full backward, which computes them too).
// args: mode index, frozen; fused backend.
void saliency(benchmark::State& state) {
  auto m = build("model4", static_cast<int>(state.range(0)), 1);
  m->eval();
  for (auto& p : m->parameters()) p.requires_grad_(state.range(1) == 0);
  const torch::Tensor w = torch::randn({512, 8, 4});
  const torch::Tensor mask = torch::ones({512, 8});
  const torch::Tensor a = torch::randint(0, 2, {512, 1}, torch::kInt64);
  for (auto _ : state) {
    const torch::Tensor x = w.clone().requires_grad_(true);
    const auto out = m->forward(x, mask);
    const auto policy = torch::softmax(out.logits, -1).gather(1, a).sum();
    const auto gp = torch::autograd::grad({policy}, {x}, {}, /*retain_graph=*/true)[0];
    const auto gv = torch::autograd::grad({out.value.sum()}, {x})[0];
    benchmark::DoNotOptimize(gp.data_ptr<float>());
    benchmark::DoNotOptimize(gv.data_ptr<float>());
  }
  state.SetLabel(std::string(kModes[state.range(0)]) + (state.range(1) ? " frozen" : " full backward"));
}
BENCHMARK(saliency)->ArgsProduct({{1, 2}, {0, 1}})->Unit(benchmark::kMillisecond);

// Saliency over a horizon (carried memory, exac explain --horizon K): 512
// rows, each K observations from a state, forward and the two backward
// passes as src/explain/sanity.cpp, with the heads at the last step alone
// (forward_sequence_last, 1) or at every step and then sliced (0, the way
// it was done before forward_sequence_last). args: horizon, last-only; fused, frozen.
void saliency_carried(benchmark::State& state) {
  mallopt(M_MMAP_THRESHOLD, 32 << 20);
  at::set_num_threads(1);
  torch::manual_seed(0);
  ModelSpec spec;
  spec.kind = ModelKind::kModel1;
  spec.hidden = 64;
  spec.memory = Memory::kCarried;
  spec.gru_backend = GruBackend::kFused;
  auto m = make_model(spec);
  m->eval();
  for (auto& p : m->parameters()) p.requires_grad_(false);
  const int64_t k = state.range(0), b = 512;
  const torch::Tensor obs = torch::randn({k, b, 4}), starts = torch::zeros({k, b}),
                      h0 = torch::randn({b, 64});
  const torch::Tensor a = torch::randint(0, 2, {b, 1}, torch::kInt64);
  for (auto _ : state) {
    const torch::Tensor x = obs.clone().requires_grad_(true);
    const auto out = state.range(1) ? m->forward_sequence_last(x, starts, h0)
                                    : m->ActorCriticImpl::forward_sequence_last(x, starts, h0);
    const auto policy = torch::log_softmax(out.logits, -1).gather(1, a).sum();
    const auto gp = torch::autograd::grad({policy}, {x}, {}, /*retain_graph=*/true)[0];
    const auto gv = torch::autograd::grad({out.value.sum()}, {x})[0];
    benchmark::DoNotOptimize(gp.data_ptr<float>());
    benchmark::DoNotOptimize(gv.data_ptr<float>());
  }
  state.SetLabel(state.range(1) ? "heads at the last step" : "heads at every step");
}
BENCHMARK(saliency_carried)->ArgsProduct({{32, 64, 128, 256, 415}, {0, 1}})->Unit(benchmark::kMillisecond);

// One PPO minibatch step (forward, backward, clip, Adam) at B = 512.
void update(benchmark::State& state, const char* kind) {
  auto m = build(kind, static_cast<int>(state.range(0)), state.range(1));
  m->train();
  torch::optim::Adam opt(m->parameters(), torch::optim::AdamOptions(1e-3));
  const torch::Tensor w = torch::randn({512, 8, 4});
  const torch::Tensor mask = torch::ones({512, 8});
  const torch::Tensor a = torch::randint(0, 2, {512, 1}, torch::kInt64);
  const torch::Tensor adv = torch::randn({512});
  for (auto _ : state) {
    const auto out = m->forward(w, mask);
    const auto logp = torch::log_softmax(out.logits, -1).gather(1, a).squeeze(1);
    const auto loss = -(logp * adv).mean() + out.value.pow(2).mean();
    opt.zero_grad();
    loss.backward();
    torch::nn::utils::clip_grad_norm_(m->parameters(), 0.5);
    opt.step();
  }
  state.SetLabel(label(state.range(0), state.range(1)));
}
BENCHMARK_CAPTURE(update, model1, "model1")->ArgsProduct({{0}, {0, 1}})->Unit(benchmark::kMillisecond);
BENCHMARK_CAPTURE(update, model3, "model3")->ArgsProduct({{0}, {0, 1}})->Unit(benchmark::kMillisecond);
BENCHMARK_CAPTURE(update, model4, "model4")->ArgsProduct({{1, 2}, {0, 1}})->Unit(benchmark::kMillisecond);

// The Gaussian head against the discrete one (docs/continuous.md): the same
// model with 2 outputs read as 2 action logits or as the means of 2 action
// values. args: kind (0 baseline, 1 model1, 2 model4 bi), head (0 discrete,
// 1 Gaussian). head_act: the collector's step, forward_policy_value at B = 16
// and the action drawn with its log-probability (sample_actions or
// sample_gaussian); head_update: one PPO minibatch (B = 512) through
// loss_terms, backward, clip and Adam.
const char* kHeadKinds[] = {"baseline", "model1", "model4"};

std::shared_ptr<ActorCriticImpl> build_head(int64_t kind, bool gaussian) {
  at::set_num_threads(1);
  torch::manual_seed(0);
  ModelSpec spec;
  spec.kind = parse_model_kind(kHeadKinds[kind]);
  spec.window = 8;
  spec.hidden = 64;
  spec.num_actions = 2;
  spec.continuous = gaussian;
  spec.action_low = {-1.0, -1.0};
  spec.action_high = {1.0, 1.0};
  spec.gru_backend = GruBackend::kFused;
  return make_model(spec);
}

void head_act(benchmark::State& state) {
  const bool gaussian = state.range(1) == 1;
  auto m = build_head(state.range(0), gaussian);
  m->eval();
  const int64_t b = 16;
  const torch::Tensor w = torch::randn({b, 8, 4});
  const torch::Tensor mask = torch::ones({b, 8});
  Rng rng(1);
  std::vector<int> actions(b);
  std::vector<float> values(b * 2), logp(b);
  torch::NoGradGuard no_grad;
  for (auto _ : state) {
    const PolicyValue out = m->forward_policy_value(w, mask);
    const torch::Tensor logits = out.logits.contiguous();
    if (gaussian) {
      const torch::Tensor ls = m->log_std().to(torch::kDouble).contiguous();
      rl::sample_gaussian(logits.data_ptr<float>(), ls.data_ptr<double>(), b, 2, rng, values.data(),
                          logp.data());
    } else {
      const torch::Tensor probs = torch::softmax(logits, -1).contiguous();
      rl::sample_actions(probs.data_ptr<float>(), b, 2, rng, actions.data());
      for (int64_t i = 0; i < b; ++i) logp[i] = std::log(probs.data_ptr<float>()[i * 2 + actions[i]]);
    }
    benchmark::DoNotOptimize(logp.data());
  }
  state.SetLabel(std::string(kHeadKinds[state.range(0)]) + (gaussian ? " gaussian" : " discrete"));
}
BENCHMARK(head_act)->ArgsProduct({{0, 1, 2}, {0, 1}})->Unit(benchmark::kMicrosecond);

void head_update(benchmark::State& state) {
  const bool gaussian = state.range(1) == 1;
  auto m = build_head(state.range(0), gaussian);
  m->train();
  torch::optim::Adam opt(m->parameters(), torch::optim::AdamOptions(1e-3));
  rl::Minibatch batch;
  batch.windows = torch::randn({512, 8, 4});
  batch.masks = torch::ones({512, 8});
  batch.actions = gaussian ? torch::randn({512, 2}) : torch::randint(0, 2, {512, 1}, torch::kInt64);
  batch.advantages = torch::randn({512});
  batch.returns = torch::randn({512});
  batch.logp = torch::full({512}, -1.0f);
  batch.values = torch::zeros({512});
  const rl::LossSettings settings{true, false, 0.2};
  for (auto _ : state) {
    const rl::LossTerms terms = rl::loss_terms(batch.forward(*m, 16), m->log_std(), batch, settings);
    const torch::Tensor loss = rl::weighted_loss(terms, 0.5, 0.0);
    opt.zero_grad();
    loss.backward();
    torch::nn::utils::clip_grad_norm_(m->parameters(), 0.5);
    opt.step();
  }
  state.SetLabel(std::string(kHeadKinds[state.range(0)]) + (gaussian ? " gaussian" : " discrete"));
}
BENCHMARK(head_update)->ArgsProduct({{0, 1, 2}, {0, 1}})->Unit(benchmark::kMillisecond);

// End to end: model4, PPO, 16 envs x 128 steps, 4 epochs x 4 minibatches;
// args: mode (0 bi, 1 uni), update threads, backend.
void train_model4(benchmark::State& state) {
  mallopt(M_MMAP_THRESHOLD, 32 << 20);
  mallopt(M_TRIM_THRESHOLD, 256 << 20);
  int64_t steps = 0;
  for (auto _ : state) {
    io::Config c;
    c.env.name = "ChallengingCartPole-v1";
    c.model.kind = "model4";
    c.model.mode = state.range(0) == 0 ? "bi" : "uni";
    c.model.dropout = 0.1;
    c.train.algorithm = "ppo";
    c.train.num_envs = 16;
    c.train.n_steps = 128;
    c.train.episodes = 150;
    c.train.eval_every = 0;
    c.train.switch_every = 0;
    c.train.update_threads = state.range(1);
    c.model.gru_backend = kBackends[state.range(2)];
    rl::Trainer t(c);
    t.run();
    steps += t.progress().env_steps;
  }
  state.SetItemsProcessed(steps);
  state.SetLabel(std::string(state.range(0) == 0 ? "bi " : "uni ") + kBackends[state.range(2)]);
}
BENCHMARK(train_model4)->ArgsProduct({{0, 1}, {1, 2}, {0, 1}})->Unit(benchmark::kMillisecond)->UseRealTime();

}  // namespace
}  // namespace exac::models

namespace exac::models {
namespace {
// The encoder alone: forward + backward of the window BiGRU / GRU at B = 512.
void encoder(benchmark::State& state) {
  at::set_num_threads(1);
  torch::manual_seed(0);
  WindowGRU gru(4, 64, state.range(0) == 1, parse_gru_backend(kBackends[state.range(1)]));
  const torch::Tensor w = torch::randn({512, 8, 4});
  const torch::Tensor mask = torch::ones({512, 8});
  for (auto _ : state) {
    gru->zero_grad();
    gru->forward(w, mask).sum().backward();
  }
  state.SetLabel(std::string(state.range(0) == 1 ? "bi " : "uni ") + kBackends[state.range(1)]);
}
BENCHMARK(encoder)->ArgsProduct({{1, 0}, {0, 1}})->Unit(benchmark::kMillisecond);
}  // namespace
}  // namespace exac::models

namespace exac::models {
namespace {
// The encoder alone without gradients (acting): args batch, bidirectional, backend.
void encoder_inference(benchmark::State& state) {
  at::set_num_threads(1);
  torch::manual_seed(0);
  WindowGRU gru(4, 64, state.range(1) == 1, parse_gru_backend(kBackends[state.range(2)]));
  const int64_t b = state.range(0);
  const torch::Tensor w = torch::randn({b, 8, 4});
  const torch::Tensor mask = torch::ones({b, 8});
  c10::InferenceMode inference;
  for (auto _ : state) benchmark::DoNotOptimize(gru->forward(w, mask).data_ptr<float>());
  state.SetLabel(std::string(state.range(1) == 1 ? "bi " : "uni ") + kBackends[state.range(2)]);
}
BENCHMARK(encoder_inference)->ArgsProduct({{1, 16}, {1, 0}, {0, 1}})->Unit(benchmark::kMicrosecond);
}  // namespace
}  // namespace exac::models

namespace exac::models {
namespace {
// Where a model4 `bi` training step's time goes (forward and backward of one
// replica's half minibatch, B = 256, one thread), stage by stage:
// 0 oneDNN's BiGRU, 1 + LayerNorm, 2 + LibTorch's projection and both
// attention heads with autograd (the torch backend's ops), 3 + exac's heads
// with their own backward and the projection folded in (the fused backend's).
void training_stages(benchmark::State& state) {
  mallopt(M_MMAP_THRESHOLD, 32 << 20);
  mallopt(M_TRIM_THRESHOLD, 256 << 20);
  at::set_num_threads(1);
  torch::manual_seed(0);
  const int64_t b = 256, t = 8, h = 64, f = 4;
  WindowGRU gru(f, h, true, GruBackend::kFused);
  torch::nn::LayerNorm norm(torch::nn::LayerNormOptions({2 * h}));
  torch::nn::Linear project(2 * h, h);
  AttentionHead actor(h, f, 2, 0.1), critic(h, f, 1, 0.1);
  const at::Generator generator = at::detail::createCPUGenerator(0);
  actor->set_generator(generator);
  critic->set_generator(generator);
  const torch::Tensor w = torch::randn({b, t, f});
  const torch::Tensor mask = torch::ones({b, t});
  const torch::Tensor newest = w.select(1, t - 1);
  const int64_t stage = state.range(0);
  for (auto _ : state) {
    torch::Tensor s = gru->forward(w, mask);
    if (stage >= 1) s = norm(s);
    torch::Tensor loss;
    if (stage == 2) {
      const torch::Tensor p = project(s);
      loss = actor->forward(p, mask, newest).out.sum() + critic->forward(p, mask, newest).out.sum();
    } else if (stage == 3) {
      const std::vector<HeadTrainPart> parts{{s, &project, 1.0}};
      loss = head_training(*actor, parts, mask, newest).out.sum() +
             head_training(*critic, parts, mask, newest).out.sum();
    } else {
      loss = s.sum();
    }
    loss.backward();
  }
  const char* names[] = {"BiGRU", "+ LayerNorm", "+ LibTorch heads", "+ exac heads"};
  state.SetLabel(names[stage]);
}
BENCHMARK(training_stages)->DenseRange(0, 3)->Unit(benchmark::kMillisecond);
}  // namespace
}  // namespace exac::models
