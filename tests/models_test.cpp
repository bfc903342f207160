// Models 1-4, observation windows and mode switching.
#include <gtest/gtest.h>
#include <torch/torch.h>

#include <mutex>
#include <nlohmann/json.hpp>

#include "models/actor_critic.hpp"
#include "models/executors/fused_gru.hpp"
#include "models/recurrent.hpp"
#include "src/io/files.hpp"
#include "src/rl/checkpoint.hpp"
#include "src/rl/mode_switcher.hpp"
#include "src/rl/trainer.hpp"
#include "src/rl/window.hpp"
#include "tests/test_util.hpp"

namespace exac {
namespace {

using models::ModelSpec;

TEST(ObservationWindow, KeepsTheLastStepsNewestLastWithFrontPadding) {
  rl::ObservationWindow w(2, 3, 2);
  const float a[2] = {1, 2}, b[2] = {3, 4}, c[2] = {5, 6}, d[2] = {7, 8};
  w.push(0, a);
  EXPECT_EQ(std::vector<float>(w.data(), w.data() + 6), (std::vector<float>{0, 0, 0, 0, 1, 2}));
  EXPECT_EQ(std::vector<float>(w.mask(), w.mask() + 3), (std::vector<float>{0, 0, 1}));
  w.push(0, b);
  w.push(0, c);
  w.push(0, d);
  EXPECT_EQ(std::vector<float>(w.data(), w.data() + 6), (std::vector<float>{3, 4, 5, 6, 7, 8}));
  EXPECT_EQ(std::vector<float>(w.mask(), w.mask() + 3), (std::vector<float>{1, 1, 1}));
  EXPECT_EQ(w.data()[6 + 5], 0.0f);  // env 1 untouched
  float pw[6], pm[3];
  w.peek(0, a, pw, pm);
  EXPECT_EQ(std::vector<float>(pw, pw + 6), (std::vector<float>{5, 6, 7, 8, 1, 2}));
  EXPECT_EQ(w.data()[4], 7.0f);  // peek does not change the window
  w.reset(0);
  EXPECT_EQ(std::vector<float>(w.mask(), w.mask() + 3), (std::vector<float>{0, 0, 0}));
}

struct Case {
  std::string kind, mode, backend = "reference";
};
void PrintTo(const Case& c, std::ostream* os) {
  *os << c.kind << (c.mode.empty() ? "" : " " + c.mode) << " " << c.backend;
}
// Every recurrent case on both GRU backends.
std::vector<Case> all_cases() {
  std::vector<Case> cases{{"baseline", ""}, {"framestack", ""}};
  for (const std::string backend : {"reference", "fused"}) {
    if (backend == "fused" && !models::onednn_available()) continue;
    for (const auto& [kind, mode] : std::vector<std::pair<std::string, std::string>>{
             {"model1", ""}, {"model2", ""}, {"model3", ""}, {"model4", "bi"}, {"model4", "uni"}, {"model4", "dual"}})
      cases.push_back({kind, mode, backend});
  }
  return cases;
}

std::shared_ptr<models::ActorCriticImpl> make(const Case& c, int64_t window = 6) {
  torch::manual_seed(1);
  ModelSpec s;
  s.gru_backend = models::parse_gru_backend(c.backend);
  s.kind = models::parse_model_kind(c.kind);
  s.window = window;
  s.hidden = 16;
  auto m = models::make_model(s);
  if (!c.mode.empty()) m->set_mode(models::parse_path_mode(c.mode));
  m->eval();
  return m;
}

class EveryModel : public ::testing::TestWithParam<Case> {};

TEST_P(EveryModel, OutputShapes) {
  auto m = make(GetParam());
  const int64_t t = m->window_length();
  const auto out = m->forward(torch::randn({5, t, 4}), torch::ones({5, t}));
  EXPECT_EQ(out.logits.sizes(), (std::vector<int64_t>{5, 2}));
  EXPECT_EQ(out.value.sizes(), (std::vector<int64_t>{5}));
  if (GetParam().kind == "baseline" || GetParam().kind == "framestack") return;
  for (const auto* a : {&out.actor_attention, &out.critic_attention}) {
    EXPECT_EQ(a->temporal.sizes(), (std::vector<int64_t>{5, t}));
    EXPECT_EQ(a->feature.sizes(), (std::vector<int64_t>{5, 4}));
    EXPECT_TRUE(torch::allclose(a->temporal.sum(1), torch::ones({5})));
    EXPECT_TRUE(torch::allclose(a->feature.sum(1), torch::ones({5})));
  }
  EXPECT_EQ(out.hidden.size(), GetParam().mode == "dual" ? 2u : 1u);
  for (const auto& [name, h] : out.hidden) EXPECT_EQ(h.size(0), 5) << name;
}

TEST_P(EveryModel, PaddedStepsNeverInfluenceAnOutput) {
  auto m = make(GetParam());
  const int64_t t = m->window_length();
  torch::Tensor w = torch::randn({3, t, 4});
  torch::Tensor mask = torch::ones({3, t});
  // Row 0: 2 real steps; row 1: 1 real step; row 2: full.
  mask.index_put_({0, torch::indexing::Slice(0, t - 2)}, 0);
  mask.index_put_({1, torch::indexing::Slice(0, t - 1)}, 0);
  w = w * mask.unsqueeze(-1);  // zero padding, as the window holds it
  const auto a = m->forward(w, mask);
  const torch::Tensor noise = torch::randn({3, t, 4}) * 100 * (1 - mask).unsqueeze(-1);
  const auto b = m->forward(w + noise, mask);
  EXPECT_TRUE(torch::allclose(a.logits, b.logits, 1e-5, 1e-5));
  EXPECT_TRUE(torch::allclose(a.value, b.value, 1e-5, 1e-5));
  if (GetParam().kind == "baseline" || GetParam().kind == "framestack") return;
  EXPECT_TRUE(torch::allclose(a.actor_attention.temporal, b.actor_attention.temporal));
  EXPECT_EQ(a.actor_attention.temporal.index({0, torch::indexing::Slice(0, t - 2)}).abs().sum().item<float>(),
            0);
  EXPECT_EQ(
      a.critic_attention.temporal.index({1, torch::indexing::Slice(0, t - 1)}).abs().sum().item<float>(), 0);
  // A padded row equals the same real steps in a shorter window: front padding
  // is equivalent to the episode having just started.
  if (GetParam().kind != "model1" && GetParam().kind != "model3") return;
  auto shorter = make(GetParam(), 2);
  const auto c = shorter->forward(w.index({torch::indexing::Slice(0, 1), torch::indexing::Slice(t - 2)}),
                                  torch::ones({1, 2}));
  EXPECT_TRUE(torch::allclose(a.logits[0], c.logits[0], 1e-5, 1e-5));
}

INSTANTIATE_TEST_SUITE_P(Models, EveryModel, ::testing::ValuesIn(all_cases()),
                         [](const auto& info) {
                           const auto& p = info.param;
                           const bool mlp = p.kind == "baseline" || p.kind == "framestack";
                           return p.kind + p.mode + (mlp ? "" : "_" + p.backend);
                         });

TEST(WindowGRU, BackwardDirectionSeesTheWindowReversed) {
  torch::manual_seed(2);
  models::WindowGRU gru(4, 8, /*bidirectional=*/true);
  const torch::Tensor mask = torch::ones({2, 5});
  const torch::Tensor x = torch::randn({2, 5, 4});
  const torch::Tensor y = gru->forward(x, mask);
  ASSERT_EQ(y.sizes(), (std::vector<int64_t>{2, 5, 16}));
  using torch::indexing::Slice;
  // Changing the oldest step changes every forward state but no backward state after it.
  torch::Tensor x0 = x.clone();
  x0.index_put_({Slice(), 0}, torch::randn({2, 4}));
  const torch::Tensor y0 = gru->forward(x0, mask);
  EXPECT_FALSE(torch::allclose(y.index({Slice(), 4, Slice(0, 8)}), y0.index({Slice(), 4, Slice(0, 8)})));
  EXPECT_TRUE(torch::equal(y.index({Slice(), Slice(1), Slice(8)}), y0.index({Slice(), Slice(1), Slice(8)})));
  // Changing the newest step changes every backward state but no earlier forward state.
  torch::Tensor x4 = x.clone();
  x4.index_put_({Slice(), 4}, torch::randn({2, 4}));
  const torch::Tensor y4 = gru->forward(x4, mask);
  EXPECT_TRUE(torch::equal(y.index({Slice(), Slice(0, 4), Slice(0, 8)}),
                           y4.index({Slice(), Slice(0, 4), Slice(0, 8)})));
  EXPECT_FALSE(torch::allclose(y.index({Slice(), 0, Slice(8)}), y4.index({Slice(), 0, Slice(8)})));
  // The backward state at the newest step is one GRU step from zero on x_{T-1} alone.
  const auto one = gru->forward(x.index({Slice(), Slice(4)}), torch::ones({2, 1}));
  EXPECT_TRUE(
      torch::allclose(y.index({Slice(), 4, Slice(8)}), one.index({Slice(), 0, Slice(8)}), 1e-6, 1e-6));
}

TEST(Model4, SelectiveActivationRunsOnlyTheActivePath) {
  auto m = std::dynamic_pointer_cast<models::RecurrentActorCriticImpl>(make({"model4", "bi"}));
  ASSERT_TRUE(m);
  const auto w = torch::randn({2, 6, 4});
  const auto mask = torch::ones({2, 6});
  m->forward(w, mask);
  EXPECT_EQ(m->path_encoder(models::PathMode::kBi).calls(), 1);
  EXPECT_EQ(m->path_encoder(models::PathMode::kUni).calls(), 0);
  m->set_mode(models::PathMode::kUni);
  m->forward(w, mask);
  EXPECT_EQ(m->path_encoder(models::PathMode::kBi).calls(), 1);
  EXPECT_EQ(m->path_encoder(models::PathMode::kUni).calls(), 1);
  EXPECT_THROW(m->set_mode(models::PathMode::kNone), std::invalid_argument);
  EXPECT_THROW(make({"model1", ""})->set_mode(models::PathMode::kBi), std::invalid_argument);
  EXPECT_EQ(m->switchable_modes(), (std::vector<models::PathMode>{models::PathMode::kBi, models::PathMode::kUni}));
}

TEST(ModelSpec, NamesParseBackToTheirValues) {
  for (const auto& name : models::model_kinds())
    EXPECT_EQ(models::model_kind_name(models::parse_model_kind(name)), name);
  for (const char* name : {"bi", "uni", "dual"})
    EXPECT_EQ(models::path_mode_name(models::parse_path_mode(name)), std::string(name));
  for (const char* name : {"fused", "reference"})
    EXPECT_EQ(models::gru_backend_name(models::parse_gru_backend(name)), std::string(name));
  EXPECT_THROW(models::parse_model_kind("cnn"), std::invalid_argument);
  EXPECT_THROW(models::parse_path_mode("tri"), std::invalid_argument);
  EXPECT_THROW(models::parse_path_mode(""), std::invalid_argument);
  EXPECT_EQ(models::path_mode_name(models::PathMode::kNone), std::string());
}

TEST(ModeSwitcher, SwitchesAtFivePercentAndNotBelow) {
  EXPECT_FALSE(rl::ModeSwitcher::should_switch(100.0, 104.9, 0.05));
  EXPECT_TRUE(rl::ModeSwitcher::should_switch(100.0, 105.1, 0.05));
  EXPECT_FALSE(rl::ModeSwitcher::should_switch(100.0, 90.0, 0.05));
  // Negative rewards (-1 per step): 5% more is 5% of |current| above it.
  EXPECT_TRUE(rl::ModeSwitcher::should_switch(-200.0, -189.0, 0.05));
  EXPECT_FALSE(rl::ModeSwitcher::should_switch(-200.0, -191.0, 0.05));
  EXPECT_FALSE(rl::ModeSwitcher::should_switch(-200.0, -205.0, 0.05));  // worse: (1.05) * -200 = -210 would pass it
  for (double other : {104.9, 105.1}) {
    std::mutex mu;
    std::vector<std::tuple<models::PathMode, uint64_t, int64_t>> calls;
    const rl::ModeSwitcher sw(0.05, 5, 777);
    const auto rec = sw.compare(40, models::PathMode::kBi, models::PathMode::kUni,
                                [&](models::PathMode mode, uint64_t seed, int64_t n) {
      std::lock_guard<std::mutex> lock(mu);
      calls.emplace_back(mode, seed, n);
      return mode == models::PathMode::kBi ? 100.0 : other;
    });
    EXPECT_EQ(rec.switched, other > 105.0);
    EXPECT_EQ(rec.current_mean, 100.0);
    EXPECT_EQ(rec.other_mean, other);
    ASSERT_EQ(calls.size(), 2u);
    // Both modes are evaluated on identical seeds.
    EXPECT_EQ(std::get<1>(calls[0]), std::get<1>(calls[1]));
    EXPECT_EQ(std::get<2>(calls[0]), 5);
    EXPECT_EQ(std::get<2>(calls[1]), 5);
  }
}

io::Config tiny(const std::string& kind, const std::string& algorithm) {
  io::Config c;
  c.env.name = "ChallengingCartPole-v1";
  c.model.kind = kind;
  c.model.hidden = 16;
  c.model.window = 4;
  c.model.dropout = kind == "model4" ? 0.1 : 0.0;
  c.train.algorithm = algorithm;
  c.train.num_envs = 4;
  c.train.n_steps = 16;
  c.train.ppo_epochs = 2;
  c.train.ppo_minibatches = 2;
  c.train.episodes = 24;
  c.train.eval_every = 12;
  c.train.eval_episodes = 2;
  c.train.switch_every = 8;
  c.train.switch_episodes = 2;
  c.train.seed = 5;
  return c;
}

class TrainEveryModel : public ::testing::TestWithParam<std::string> {};

TEST_P(TrainEveryModel, ShortPpoRunIsDeterministicAndFinite) {
  rl::Trainer a(tiny(GetParam(), "ppo")), b(tiny(GetParam(), "ppo"));
  a.run();
  b.run();
  EXPECT_GE(a.progress().episodes, 24);
  EXPECT_EQ(a.parameters_crc(), b.parameters_crc());
  if (GetParam() == "model4") {
    EXPECT_GE(a.progress().comparisons, 2);
  }
}
INSTANTIATE_TEST_SUITE_P(Models, TrainEveryModel,
                         ::testing::Values("baseline", "framestack", "model1", "model2", "model3", "model4"));

TEST(Model4, ResumedRunWithSwitchingEndsBitIdentical) {
  const auto dir = exac::testing::temp_dir("model4_resume");
  io::Config whole_cfg = tiny("model4", "ppo");
  whole_cfg.train.episodes = 40;
  whole_cfg.train.update_threads = 2;  // replicas and their dropout generators are resumed too
  rl::Trainer whole(whole_cfg);
  whole.run();
  io::Config first = whole_cfg;
  first.train.episodes = 15;
  rl::Trainer part(first);
  part.run();
  part.save_checkpoint(dir + "/ck.pt");
  auto rest = rl::Trainer::resume(dir + "/ck.pt");
  rest->set_target_episodes(40);
  rest->run();
  EXPECT_EQ(rest->progress().comparisons, whole.progress().comparisons);
  EXPECT_EQ(rest->progress().switches, whole.progress().switches);
  EXPECT_EQ(rest->progress().mode, whole.progress().mode);
  EXPECT_EQ(rest->parameters_crc(), whole.parameters_crc());
}

struct UpdateLog : rl::TrainerSink {
  std::vector<rl::UpdateRecord> updates;
  void on_update(const rl::UpdateRecord& r) override { updates.push_back(r); }
};

TEST(Training, DataParallelUpdateMatchesOneThread) {
  // One epoch of one minibatch: the same parameters see the same batch, once
  // whole and once split over two replicas. Losses and the summed gradient's
  // norm agree up to float summation order. (Parameters after Adam cannot be
  // compared: its first steps are about lr * sign(g), even for g ~ 1e-9.)
  io::Config one = tiny("model3", "ppo");
  one.train.n_steps = 64;  // one rollout finishes an episode: exactly one update
  one.train.episodes = 1;
  one.train.ppo_epochs = 1;
  one.train.ppo_minibatches = 1;
  io::Config two = one;
  two.train.update_threads = 2;
  rl::Trainer a(one), b(two);
  UpdateLog la, lb;
  a.add_sink(&la);
  b.add_sink(&lb);
  a.run();
  b.run();
  ASSERT_EQ(la.updates.size(), 1u);
  ASSERT_EQ(lb.updates.size(), 1u);
  const auto &ua = la.updates[0], &ub = lb.updates[0];
  EXPECT_NEAR(ua.policy_loss, ub.policy_loss, 1e-6);
  EXPECT_NEAR(ua.value_loss, ub.value_loss, 1e-5 * std::abs(ua.value_loss));
  EXPECT_NEAR(ua.entropy, ub.entropy, 1e-6);
  EXPECT_NEAR(ua.grad_norm, ub.grad_norm, 1e-5 * ua.grad_norm);
  EXPECT_GT(ua.grad_norm, 0.0);
}

TEST(Model4, CheckpointKeepsTheMode) {
  const auto dir = exac::testing::temp_dir("model4_mode");
  io::Config c = tiny("model4", "a2c");
  c.train.episodes = 4;
  c.train.switch_every = 0;
  rl::Trainer t(c);
  t.run();
  t.save_checkpoint(dir + "/ck.pt");
  EXPECT_EQ(rl::load_checkpoint(dir + "/ck.pt").model->mode(), models::PathMode::kBi);
  // The mode in the file wins over the config's initial mode.
  auto blob = io::decode_checkpoint(io::read_file(dir + "/ck.pt"), "ck");
  auto header = nlohmann::json::parse(blob.header);
  header["model"]["mode"] = "uni";
  blob.header = header.dump();
  io::write_file_atomic(dir + "/uni.pt", io::encode_checkpoint(blob));
  EXPECT_EQ(rl::load_checkpoint(dir + "/uni.pt").model->mode(), models::PathMode::kUni);
  EXPECT_EQ(rl::Trainer::resume(dir + "/uni.pt")->progress().mode, models::PathMode::kUni);
}

TEST(Training, BfloatAutocastOnCpuRuns) {
  io::Config c = tiny("model4", "ppo");
  c.train.amp = true;
  c.train.episodes = 8;
  rl::Trainer t(c);
  t.run();
  EXPECT_GE(t.progress().updates, 1);
  const auto ck_dir = exac::testing::temp_dir("amp");
  t.save_checkpoint(ck_dir + "/ck.pt");
  for (const auto& p : rl::load_checkpoint(ck_dir + "/ck.pt").model->parameters())
    EXPECT_TRUE(torch::isfinite(p).all().item<bool>());
}

}  // namespace
}  // namespace exac
