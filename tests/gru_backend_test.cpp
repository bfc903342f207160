// The fused backend's GRU (exac's inference kernel, the hand GRU on oneDNN's sgemm) against LibTorch's, the reference: outputs, input
// gradients and every parameter gradient, uni and bi, padded windows, at the
// batch sizes exac runs (1 acting, 16 collecting, 256 training minibatches);
// whole models; checkpoints across backends (docs/gru_kernels.md).
#include <gtest/gtest.h>
#include <torch/torch.h>

#include <cstdlib>
#include <map>

#include "models/actor_critic.hpp"
#include "models/executors/fused_gru.hpp"
#include "models/executors/packed_gru.hpp"
#include "models/recurrent.hpp"
#include "src/io/config.hpp"
#include "src/rl/checkpoint.hpp"
#include "src/rl/play.hpp"
#include "src/rl/trainer.hpp"
#include "tests/test_util.hpp"

namespace exac {
namespace {

// max |a - b| relative to the largest magnitude in b (the scale of the tensor).
double relative_error(const torch::Tensor& a, const torch::Tensor& b) {
  // The floor: a gradient that is zero in exact arithmetic (a softmax score
  // bias) is rounding noise in both, compared absolutely to 1e-7.
  const double scale = std::max(b.abs().max().item<double>(), 1e-2);
  return (a - b).abs().max().item<double>() / scale;
}

// Right-aligned windows: row i has a random number of real steps (some full).
torch::Tensor random_mask(int64_t b, int64_t t) {
  torch::Tensor mask = torch::ones({b, t});
  const torch::Tensor lengths = torch::randint(1, t + 1, {b}, torch::kLong);
  for (int64_t i = 0; i < b; ++i) {
    const int64_t len = i % 3 == 0 ? t : lengths[i].item<int64_t>();
    mask.index_put_({i, torch::indexing::Slice(0, t - len)}, 0);
  }
  return mask;
}

// Gives `to` the parameters of `from` (same architecture, another backend).
void copy_parameters(const torch::nn::Module& from, torch::nn::Module& to) {
  torch::NoGradGuard no_grad;
  const auto src = from.named_parameters();
  for (auto& p : to.named_parameters()) p.value().copy_(src[p.key()]);
}

// The model on the reference backend and the same parameters on the fused one.
std::pair<std::shared_ptr<models::ActorCriticImpl>, std::shared_ptr<models::ActorCriticImpl>> both_backends(
    models::ModelSpec s, uint64_t seed) {
  torch::manual_seed(seed);
  s.gru_backend = models::GruBackend::kReference;
  auto ref = models::make_model(s);
  s.gru_backend = models::GruBackend::kFused;
  auto fused = models::make_model(s);
  copy_parameters(*ref, *fused);
  return {ref, fused};
}

struct GruCase {
  int64_t batch;
  bool bidirectional;
  int64_t hidden = 16;  // 5 and 24: not whole blocks of the kernels' 16, 8 or 4 units (gates with padding)
};
void PrintTo(const GruCase& c, std::ostream* os) {
  *os << "B" << c.batch << (c.bidirectional ? " bi" : " uni") << " h" << c.hidden;
}

class GruBackends : public ::testing::TestWithParam<GruCase> {};

TEST_P(GruBackends, OneDnnMatchesLibTorchInOutputsAndEveryGradient) {
  if (!models::onednn_available()) GTEST_SKIP() << "built without oneDNN";
  const auto [b, bi, h] = GetParam();
  const int64_t t = 8, f = 4;
  torch::manual_seed(3);
  models::WindowGRU ref(f, h, bi, models::GruBackend::kReference), fused(f, h, bi, models::GruBackend::kFused);
  copy_parameters(*ref, *fused);
  const torch::Tensor mask = random_mask(b, t);
  const torch::Tensor x0 = torch::randn({b, t, f}) * mask.unsqueeze(-1);
  const torch::Tensor weight = torch::randn({b, t, bi ? 2 * h : h}) * mask.unsqueeze(-1);  // loss weights, real steps only
  auto run = [&](models::WindowGRU& gru) {
    gru->zero_grad();
    torch::Tensor x = x0.clone().requires_grad_(true);
    const torch::Tensor y = gru->forward(x, mask);
    (y * weight).sum().backward();
    return std::make_pair(y * mask.unsqueeze(-1), x.grad());
  };
  const auto [y_ref, dx_ref] = run(ref);
  const auto [y_fused, dx_fused] = run(fused);
  EXPECT_LT(relative_error(y_fused, y_ref), 1e-5);
  EXPECT_LT(relative_error(dx_fused, dx_ref), 1e-5);
  auto ref_params = ref->named_parameters();
  for (const auto& p : fused->named_parameters()) {
    ASSERT_TRUE(p.value().grad().defined()) << p.key();
    EXPECT_LT(relative_error(p.value().grad(), ref_params[p.key()].grad()), 1e-5) << p.key();
  }
  // With every weight frozen (saliency) the window's gradient alone is computed, by hand: the same
  // outputs and gradient, and a second backward through the same graph (policy, then value) too.
  fused->zero_grad();
  for (auto& p : fused->parameters()) p.requires_grad_(false);
  {
    torch::Tensor x = x0.clone().requires_grad_(true);
    const torch::Tensor y = fused->forward(x, mask);
    EXPECT_LT(relative_error(y * mask.unsqueeze(-1), y_ref), 1e-5);
    const auto first = torch::autograd::grad({(y * weight).sum()}, {x}, {}, /*retain_graph=*/true)[0];
    const auto second = torch::autograd::grad({(y * weight * 2).sum()}, {x})[0];
    EXPECT_LT(relative_error(first, dx_ref), 1e-5);
    EXPECT_LT(relative_error(second, dx_ref * 2), 1e-5);
    for (const auto& p : fused->parameters())
      EXPECT_TRUE(!p.grad().defined() || p.grad().abs().sum().item<double>() == 0) << "a frozen weight got a gradient";
  }
  // Without gradients (acting, evaluation) the inference kernel gives the same outputs.
  torch::NoGradGuard no_grad;
  EXPECT_LT(relative_error(fused->forward(x0, mask) * mask.unsqueeze(-1), y_ref), 1e-5);
}

INSTANTIATE_TEST_SUITE_P(Shapes, GruBackends,
                         ::testing::Values(GruCase{1, false}, GruCase{1, true}, GruCase{16, false},
                                           GruCase{16, true}, GruCase{256, false}, GruCase{256, true},
                                           GruCase{9, false, 5}, GruCase{9, true, 5}, GruCase{9, false, 24},
                                           GruCase{9, true, 24}),
                         [](const auto& info) {
                           return "B" + std::to_string(info.param.batch) + (info.param.bidirectional ? "bi" : "uni") +
                                  (info.param.hidden == 16 ? "" : "h" + std::to_string(info.param.hidden));
                         });

// With gradients the fused backend also runs the heads' own backward
// (head_training in models/executors/fused_heads.hpp, the projection folded into the
// attention): every parameter gradient, the window's gradient (saliency),
// the outputs and the attention weights against LibTorch's ops, with
// dropout drawing the same masks from equal generators, for every model and
// mode, padded windows, at B = 1, 16 and 256.
TEST(GruBackends, WholeModelsAgreeInEveryParameterGradient) {
  if (!models::onednn_available()) GTEST_SKIP() << "built without oneDNN";
  const std::vector<std::pair<std::string, std::string>> cases{
      {"model1", "uni"}, {"model3", "bi"}, {"model4", "bi"}, {"model4", "uni"}, {"model4", "dual"}};
  for (const auto& [kind, mode] : cases)
    for (const int64_t batch : {1, 16, 256}) {
      const std::string what = kind + " " + mode + " B" + std::to_string(batch);
      models::ModelSpec s;
      s.kind = models::parse_model_kind(kind);
      s.hidden = 16;
      s.window = 6;
      s.mode = models::parse_path_mode(mode);
      s.dropout = 0.1;
      const auto [ref, fused] = both_backends(s, 4);
      const torch::Tensor mask = random_mask(batch, 6);
      const torch::Tensor w = torch::randn({batch, 6, 4}) * mask.unsqueeze(-1);
      auto loss = [&](models::ActorCriticImpl& m) {
        m.train();
        m.set_generator(at::detail::createCPUGenerator(11));
        m.zero_grad();
        const torch::Tensor x = w.clone().requires_grad_();
        auto out = m.forward(x, mask);
        (torch::log_softmax(out.logits, -1).select(1, 0).sum() + out.value.pow(2).sum()).backward();
        return std::make_pair(out, x.grad());
      };
      const auto [a, a_grad] = loss(*ref);
      const auto [b, b_grad] = loss(*fused);
      EXPECT_LT(relative_error(b.logits, a.logits), 1e-5) << what;
      EXPECT_LT(relative_error(b.value, a.value), 1e-5) << what;
      EXPECT_LT(relative_error(b_grad, a_grad), 1e-5) << what << " window gradient";
      for (const auto& [head, ra, fa] : {std::make_tuple("actor", a.actor_attention, b.actor_attention),
                                         std::make_tuple("critic", a.critic_attention, b.critic_attention)}) {
        EXPECT_LT(relative_error(fa.temporal, ra.temporal), 1e-5) << what << " " << head;
        EXPECT_LT(relative_error(fa.feature, ra.feature), 1e-5) << what << " " << head;
      }
      for (const auto& [name, h] : a.hidden) EXPECT_LT(relative_error(b.hidden.at(name), h), 1e-5) << what;
      auto ref_params = ref->named_parameters();
      int64_t compared = 0;
      for (const auto& p : fused->named_parameters()) {
        const torch::Tensor& g = p.value().grad();
        const torch::Tensor& r = ref_params[p.key()].grad();
        EXPECT_EQ(g.defined(), r.defined()) << what << " " << p.key();
        if (!g.defined() || !r.defined()) continue;  // the path that did not run
        ++compared;
        if (p.key().find("score.bias") != std::string::npos) {
          // Softmax is shift-invariant: this gradient is zero but for rounding, in both.
          EXPECT_LT(g.abs().max().item<double>(), 1e-5) << what << " " << p.key();
          continue;
        }
        EXPECT_LT(relative_error(g, r), 1e-5) << what << " " << p.key();
      }
      EXPECT_GT(compared, 10) << what;
    }
}

// Carried memory (docs/memory.md): a segment from a state, with episode
// starts inside and truncated BPTT, by the hand GRU (fused_carried_gru) and
// by LibTorch step by step; the gradients of the observations, of the state
// and of every parameter; and acting one step at a time without gradients.
TEST(GruBackends, CarriedSegmentsAgreeInOutputsAndEveryGradient) {
  if (!models::onednn_available()) GTEST_SKIP() << "built without oneDNN";
  // 5: a part block, the kernels' padded units. 256: the widest of tools/tune.py's default space, whose
  // heads' products pack blocks past Eigen's 128 KB stack limit onto the heap (docs/gru_kernels.md).
  for (const int64_t hidden : {16, 5, 256})
    for (const int64_t batch : {1, 16, 130}) {  // 130: two blocks of the hand GRU's rows
      const std::string what = "h" + std::to_string(hidden) + " B" + std::to_string(batch);
      models::ModelSpec s;
      s.kind = models::ModelKind::kModel1;
      s.hidden = hidden;
      s.memory = models::Memory::kCarried;
      s.dropout = 0.1;
      const auto [ref, fused] = both_backends(s, 5);
      const int64_t l = 9, bptt = 4;
      const torch::Tensor obs = torch::randn({l, batch, 4});
      const torch::Tensor starts = (torch::rand({l, batch}) < 0.15).to(torch::kFloat);
      const torch::Tensor h0 = torch::randn({batch, hidden});
      const torch::Tensor weights = torch::randn({l * batch, 2});
      auto run = [&](models::ActorCriticImpl& m) {
        m.train();
        m.set_generator(at::detail::createCPUGenerator(12));
        m.zero_grad();
        const torch::Tensor x = obs.clone().requires_grad_(), h = h0.clone().requires_grad_();
        auto out = m.forward_sequence(x, starts, h, bptt);
        ((torch::log_softmax(out.logits, -1) * weights).sum() + out.value.pow(2).sum()).backward();
        return std::make_tuple(out, x.grad(), h.grad());
      };
      const auto [a, a_obs, a_h0] = run(*ref);
      const auto [b, b_obs, b_h0] = run(*fused);
      EXPECT_LT(relative_error(b.logits, a.logits), 1e-5) << what;
      EXPECT_LT(relative_error(b.value, a.value), 1e-5) << what;
      EXPECT_LT(relative_error(b.hidden.at("uni"), a.hidden.at("uni")), 1e-5) << what;
      EXPECT_LT(relative_error(b_obs, a_obs), 1e-5) << what << " observations' gradient";
      EXPECT_LT(relative_error(b_h0, a_h0), 1e-5) << what << " state's gradient";
      auto ref_params = ref->named_parameters();
      for (const auto& p : fused->named_parameters()) {
        const torch::Tensor& g = p.value().grad();
        const torch::Tensor& r = ref_params[p.key()].grad();
        ASSERT_TRUE(g.defined() && r.defined()) << what << " " << p.key();
        if (p.key().find("score") != std::string::npos)
          continue;  // one step: softmax of one score, no gradient
        EXPECT_LT(relative_error(g, r), 1e-5) << what << " " << p.key();
      }
      // Acting: one step at a time from the state, no gradients.
      ref->eval();
      fused->eval();
      torch::NoGradGuard no_grad;
      torch::Tensor hr = h0, hf = h0;
      for (int64_t k = 0; k < 3; ++k) {
        const auto sr = ref->forward_step(obs[k], hr), sf = fused->forward_step(obs[k], hf);
        EXPECT_LT(relative_error(sf.out.logits, sr.out.logits), 1e-5) << what << " step " << k;
        EXPECT_LT(relative_error(sf.out.value, sr.out.value), 1e-5) << what << " step " << k;
        EXPECT_LT(relative_error(sf.state, sr.state), 1e-5) << what << " step " << k;
        // What collection and play ask for: the same logits, value and state, bit for bit.
        for (auto* m : {ref.get(), fused.get()}) {
          const auto full = m == ref.get() ? sr : sf;
          const auto lean = m->forward_step_policy_value(obs[k], m == ref.get() ? hr : hf);
          EXPECT_TRUE(torch::equal(lean.out.logits, full.out.logits)) << what << " step " << k;
          EXPECT_TRUE(torch::equal(lean.out.value, full.out.value)) << what << " step " << k;
          EXPECT_TRUE(torch::equal(lean.state, full.state)) << what << " step " << k;
        }
        hr = sr.state;
        hf = sf.state;
      }
      const auto qr = ref->forward_sequence(obs, starts, h0, bptt),
                 qf = fused->forward_sequence(obs, starts, h0, bptt);
      EXPECT_LT(relative_error(qf.logits, qr.logits), 1e-5) << what << " inference segment";
    }
}

TEST(GruBackends, FusedInferenceMatchesLibTorchInEveryOutput) {
  // Without gradients in eval mode the fused backend runs its inference executor
  // (exac's inference GRU, then LayerNorm, projection and heads in Eigen).
  if (!models::onednn_available()) GTEST_SKIP() << "built without oneDNN";
  for (const auto& [kind, mode] : std::vector<std::pair<std::string, std::string>>{
           {"model1", "uni"}, {"model3", "bi"}, {"model4", "bi"}, {"model4", "uni"}, {"model4", "dual"}})
    for (const int64_t hidden : {32, 256})  // 256: as in CarriedSegmentsAgreeInOutputsAndEveryGradient
      for (const int64_t batch : {1, 16, 64}) {
        models::ModelSpec s;
        s.kind = models::parse_model_kind(kind);
        s.hidden = hidden;
        s.window = 8;
        s.dropout = 0.1;
        torch::manual_seed(6);
        auto ref = models::make_model(s);
        s.gru_backend = models::GruBackend::kFused;
        {
          // Away from the initialisation (zero biases), the same for both.
          torch::NoGradGuard no_grad;
          for (auto& p : ref->parameters()) p.add_(0.1 * torch::randn_like(p));
        }
        auto fused = models::make_model(s);
        copy_parameters(*ref, *fused);
        ref->eval();
        fused->eval();
        const torch::Tensor mask = random_mask(batch, 8);
        const torch::Tensor w = torch::randn({batch, 8, 4}) * mask.unsqueeze(-1);
        c10::InferenceMode inference;
        const auto a = ref->forward_mode(w, mask, models::parse_path_mode(mode));
        const auto b = fused->forward_mode(w, mask, models::parse_path_mode(mode));
        const std::string what =
            kind + " " + mode + " h" + std::to_string(hidden) + " B" + std::to_string(batch);
        EXPECT_LT(relative_error(b.logits, a.logits), 1e-5) << what;
        EXPECT_LT(relative_error(b.value, a.value), 1e-5) << what;
        EXPECT_LT(relative_error(b.actor_attention.temporal, a.actor_attention.temporal), 1e-5) << what;
        EXPECT_LT(relative_error(b.actor_attention.feature, a.actor_attention.feature), 1e-5) << what;
        EXPECT_LT(relative_error(b.critic_attention.temporal, a.critic_attention.temporal), 1e-5) << what;
        EXPECT_LT(relative_error(b.critic_attention.feature, a.critic_attention.feature), 1e-5) << what;
        ASSERT_EQ(a.hidden.size(), b.hidden.size()) << what;
        for (const auto& [name, h] : a.hidden)
          EXPECT_LT(relative_error(b.hidden.at(name), h), 1e-5) << what << " " << name;
        // The logits alone (greedy evaluation skips the critic) are the logits, bit for bit, on either
        // backend.
        fused->set_mode(models::parse_path_mode(mode));
        ref->set_mode(models::parse_path_mode(mode));
        EXPECT_TRUE(torch::equal(fused->forward_logits(w, mask), b.logits)) << what;
        EXPECT_TRUE(torch::equal(ref->forward_logits(w, mask), a.logits)) << what;
        // So are the logits and value alone (rollout collection skips the attention weights and hidden
        // states).
        using Pair = std::pair<models::ActorCriticImpl*, const models::PolicyOutput*>;
        for (const auto& [model, full] : {Pair{fused.get(), &b}, Pair{ref.get(), &a}}) {
          const auto pv = model->forward_policy_value(w, mask);
          EXPECT_TRUE(torch::equal(pv.logits, full->logits)) << what;
          EXPECT_TRUE(torch::equal(pv.value, full->value)) << what;
        }
      }
}

// The inference kernel (models/executors/packed_gru.hpp) for hidden sizes that are
// not whole blocks of 16 units, every row tile (8, 4, 2, 1 rows) and input
// sizes other than CartPole's, against LibTorch's GRU; and every row's bits
// independent of the rows beside it and of the thread count.
TEST(GruBackends, InferenceKernelMatchesLibTorchForAnyShape) {
  if (!models::onednn_available()) GTEST_SKIP() << "built without oneDNN";
  const int64_t t = 6;
  for (const int64_t h : {5, 16, 24, 72})
    for (const int64_t f : {1, 7})
      for (const bool bi : {false, true}) {
        torch::manual_seed(h * 10 + f);
        models::WindowGRU ref(f, h, bi, models::GruBackend::kReference), fused(f, h, bi, models::GruBackend::kFused);
        copy_parameters(*ref, *fused);
        torch::NoGradGuard no_grad;
        for (const int64_t b : {1, 3, 15, 37}) {
          const std::string what = "h " + std::to_string(h) + " f " + std::to_string(f) + (bi ? " bi" : " uni") +
                                   " B" + std::to_string(b);
          const torch::Tensor mask = random_mask(b, t);
          const torch::Tensor x = torch::randn({b, t, f}) * mask.unsqueeze(-1);
          const torch::Tensor y = fused->forward(x, mask);
          EXPECT_LT(relative_error(y * mask.unsqueeze(-1), ref->forward(x, mask) * mask.unsqueeze(-1)), 1e-5) << what;
          for (const int64_t i : {int64_t{0}, b - 1})
            EXPECT_TRUE(torch::equal(fused->forward(x.slice(0, i, i + 1), mask.slice(0, i, i + 1)), y.slice(0, i, i + 1)))
                << what << ": row " << i << " alone";
        }
      }
  // Rows split over two threads (at least 64 each) give the bits of one thread.
  models::WindowGRU gru(4, 64, true, models::GruBackend::kFused);
  torch::NoGradGuard no_grad;
  const torch::Tensor mask = random_mask(300, 8);
  const torch::Tensor x = torch::randn({300, 8, 4});
  const int threads = at::get_num_threads();
  at::set_num_threads(1);
  const torch::Tensor one = gru->forward(x, mask);
  at::set_num_threads(2);
  const torch::Tensor two = gru->forward(x, mask);
  at::set_num_threads(threads);
  EXPECT_TRUE(torch::equal(one, two));
}

// Every kernel this processor runs (avx512, avx2, sse2; packed_gru.cpp picks
// the best) against LibTorch's GRU; avx512 and avx2 give the same bits.
TEST(GruBackends, EveryInferenceKernelMatchesLibTorch) {
  const int64_t t = 5, f = 3;
  for (const int64_t h : {5, 24, 64})
    for (const int64_t b : {1, 7, 16}) {
      torch::manual_seed(h + b);
      torch::nn::GRU gru(torch::nn::GRUOptions(f, h).batch_first(true));
      torch::NoGradGuard no_grad;
      const torch::Tensor x = torch::randn({b, t, f});
      const torch::Tensor want = std::get<0>(gru->forward(x)).transpose(0, 1).contiguous();  // [T, B, H]
      const torch::Tensor src = x.transpose(0, 1).contiguous();
      const auto w = gru->all_weights();
      std::map<std::string, torch::Tensor> got;
      for (const auto& name : models::packed_kernels()) {
        const models::PackedGru packed(w[0].data_ptr<float>(), w[1].data_ptr<float>(), w[2].data_ptr<float>(),
                                       w[3].data_ptr<float>(), f, h, name);
        ASSERT_EQ(std::string(packed.kernels()), name);
        torch::Tensor dst = torch::empty({t, b, h});
        packed.run(src.data_ptr<float>(), t, b, 0, b, dst.data_ptr<float>());
        EXPECT_LT(relative_error(dst, want), 1e-5) << name << " h " << h << " B" << b;
        got[name] = dst;
      }
      if (got.count("avx512") && got.count("avx2")) {
        EXPECT_TRUE(torch::equal(got["avx512"], got["avx2"])) << h << " " << b;
      }
    }
  EXPECT_EQ(models::packed_kernels().back(), "sse2");
  EXPECT_THROW(models::PackedWeight(nullptr, 0, 0, "neon"), std::invalid_argument);
}

TEST(PackedWeight, MultiplyAddIsTheProductForAnyShape) {
  for (const auto& kernels : models::packed_kernels())
    for (const int64_t n : {1, 16, 37, 100})
      for (const int64_t k : {1, 5, 64})
        for (const int64_t rows : {1, 4, 9}) {
          torch::manual_seed(n + k + rows);
          const torch::Tensor w = torch::randn({n, k});
          const models::PackedWeight packed(w.data_ptr<float>(), n, k, kernels);
          ASSERT_LT(packed.padded(), n + 16);  // whole panels of at most 16 columns
          ASSERT_GE(packed.padded(), n);
          const int64_t lda = k + 3, ldo = packed.padded() + 16;  // strides wider than the rows
          const torch::Tensor a = torch::randn({rows, lda});
          torch::Tensor out = torch::randn({rows, ldo});
          const torch::Tensor before = out.clone();
          packed.multiply_add(a.data_ptr<float>(), lda, rows, out.data_ptr<float>(), ldo);
          const std::string what =
              kernels + ": " + std::to_string(rows) + " x " + std::to_string(k) + " by " + std::to_string(n);
          const torch::Tensor want = before.slice(1, 0, n) + a.slice(1, 0, k).matmul(w.t());
          EXPECT_LT(relative_error(out.slice(1, 0, n), want), 1e-5) << what;
          // The padding columns add zero; beyond padded() nothing is touched.
          EXPECT_TRUE(torch::equal(out.slice(1, n, packed.padded()), before.slice(1, n, packed.padded()))) << what;
          EXPECT_TRUE(torch::equal(out.slice(1, packed.padded()), before.slice(1, packed.padded()))) << what;
        }
}

TEST(GruBackends, GreedyEpisodesOnTwoThreadsAreTheEpisodesOnOne) {
  // 600 episodes are 3 chunks of at most 256; on two threads the chunks run
  // concurrently through one model (the fused path, its weight cache).
  for (const auto backend : {models::GruBackend::kReference, models::GruBackend::kFused}) {
    if (backend == models::GruBackend::kFused && !models::onednn_available()) continue;
    models::ModelSpec s;
    s.kind = models::ModelKind::kModel4;
    s.hidden = 16;
    s.gru_backend = backend;
    torch::manual_seed(7);
    auto m = models::make_model(s);
    const auto env = envs::resolve_env("CartPole-v1", {});
    const auto one = rl::play_episodes(*m, nullptr, env, rl::PlayOptions(600, 11));
    const auto two = rl::play_episodes(*m, nullptr, env, rl::PlayOptions(600, 11).parallel(2));
    EXPECT_EQ(one, two) << models::gru_backend_name(backend);
  }
}

TEST(GruBackends, RefusesAnUnknownBackend) {
  EXPECT_THROW(models::parse_gru_backend("cudnn"), std::invalid_argument);
  EXPECT_THROW(models::parse_gru_backend("onednn"), std::invalid_argument);  // former names: read at the edges only
  io::Config c;
  c.model.gru_backend = "fast";
  EXPECT_THROW(c.validate(), io::UsageError);
}

TEST(GruBackends, ACheckpointTrainedWithOneLoadsInTheOther) {
  if (!models::onednn_available()) GTEST_SKIP() << "built without oneDNN";
  const auto dir = exac::testing::temp_dir("gru_backends");
  io::Config c;
  c.model.kind = "model4";
  c.model.hidden = 16;
  c.train.algorithm = "ppo";
  c.train.num_envs = 4;
  c.train.n_steps = 16;
  c.train.episodes = 6;
  c.train.eval_every = 0;
  c.train.switch_every = 0;
  c.model.gru_backend = "onednn";  // the former name of fused, still accepted
  rl::Trainer t(c);
  t.run();
  t.save_checkpoint(dir + "/ck.pt");
  auto fused = rl::load_checkpoint(dir + "/ck.pt");
  EXPECT_EQ(fused.model->spec().gru_backend, models::GruBackend::kFused);
  EXPECT_EQ(fused.config.model.gru_backend, "fused");
  setenv("EXAC_GRU_BACKEND", "torch", 1);  // the former name of reference
  auto ref = rl::load_checkpoint(dir + "/ck.pt");
  unsetenv("EXAC_GRU_BACKEND");
  EXPECT_EQ(ref.model->spec().gru_backend, models::GruBackend::kReference);
  torch::manual_seed(5);
  const torch::Tensor mask = random_mask(8, c.model.window);
  const torch::Tensor w = torch::randn({8, c.model.window, 4}) * mask.unsqueeze(-1);
  torch::NoGradGuard no_grad;
  for (const std::string mode : {"bi", "uni"}) {
    const auto a = ref.model->forward_mode(w, mask, models::parse_path_mode(mode));
    const auto b = fused.model->forward_mode(w, mask, models::parse_path_mode(mode));
    EXPECT_LT(relative_error(b.logits, a.logits), 1e-5) << mode;
    EXPECT_LT(relative_error(b.value, a.value), 1e-5) << mode;
  }
  setenv("EXAC_GRU_BACKEND", "fast", 1);
  EXPECT_THROW(io::gru_backend_override(), io::UsageError);
  unsetenv("EXAC_GRU_BACKEND");
}

}  // namespace
}  // namespace exac
