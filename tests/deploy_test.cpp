// TorchScript exports: equality with the native model for every model and
// mode, metadata, errors on files that are not exports. With
// EXAC_EXPORT_FIXTURES set, also writes each export with its inputs and the
// native outputs as JSON, for the Python test (tests/export_test.py).
#include <gtest/gtest.h>
#include <torch/torch.h>

#include <algorithm>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <nlohmann/json.hpp>
#include <sstream>

#include "envs/registry.hpp"
#include "src/deploy/torchscript.hpp"
#include "src/io/files.hpp"
#include "tests/test_util.hpp"

namespace exac {
namespace {

struct Case {
  std::string kind, mode;
  bool normalize;
};
void PrintTo(const Case& c, std::ostream* os) { *os << c.kind << ' ' << c.mode << (c.normalize ? " norm" : ""); }

std::string name(const Case& c) { return c.kind + c.mode + (c.normalize ? "_norm" : ""); }

struct Built {
  std::shared_ptr<models::ActorCriticImpl> model;
  envs::RunningNormalizer normalizer{4};
  envs::EnvSettings env;
  torch::jit::Module module;  // saved and read back, as a user gets it
};

Built build(const Case& c) {
  torch::manual_seed(3);
  models::ModelSpec spec;
  spec.kind = models::parse_model_kind(c.kind);
  spec.hidden = 16;
  spec.window = 5;
  spec.dropout = 0.1;  // must be off in the export
  Built b;
  b.model = models::make_model(spec);
  if (!c.mode.empty()) b.model->set_mode(models::parse_path_mode(c.mode));
  b.model->eval();
  b.env = envs::resolve_env("ChallengingCartPole-v1", {});
  b.normalizer.set_statistics({0.1, -0.2, 0.01, 0.3}, {0.5, 2.0, 0.01, 4.0}, 100.0);
  torch::jit::Module m = deploy::build_module(*b.model, c.normalize ? &b.normalizer : nullptr, b.env, b.model->mode());
  std::stringstream bytes;
  m.save(bytes);
  b.module = torch::jit::load(bytes);
  return b;
}

// Raw windows with rows of 0..T-1 padded front steps (zero, as ObservationWindow pads).
std::pair<torch::Tensor, torch::Tensor> inputs(int64_t b, int64_t t) {
  torch::manual_seed(4);
  torch::Tensor x = torch::randn({b, t, 4}) * torch::tensor({1.0f, 2.0f, 0.1f, 2.0f});
  torch::Tensor mask = torch::ones({b, t});
  for (int64_t i = 0; i < b; ++i)
    if (i % t) mask.index_put_({i, torch::indexing::Slice(0, i % t)}, 0.0);
  return {x * mask.unsqueeze(-1), mask};
}

torch::Tensor normalized(const Built& b, const Case& c, const torch::Tensor& raw) {
  torch::Tensor x = raw.contiguous().clone();
  if (c.normalize)
    b.normalizer.normalize(x.data_ptr<float>(), x.data_ptr<float>(), static_cast<int>(x.size(0) * x.size(1)));
  return x;
}

// The gradient the export's saliency must equal, by the native model: d log pi(a*) / d raw.
torch::Tensor native_saliency(const Built& b, const Case& c, const torch::Tensor& raw, const torch::Tensor& mask) {
  torch::Tensor x = normalized(b, c, raw).requires_grad_(true);
  const auto out = b.model->forward(x, mask);
  const torch::Tensor target = torch::log_softmax(out.logits, -1).gather(1, out.logits.argmax(-1, true)).sum();
  torch::Tensor g = torch::autograd::grad({target}, {x})[0];
  if (c.normalize) {
    // Chain rule through z = (x - mean) / sqrt(var + eps) (no clipping at these values).
    std::vector<float> inv;
    for (int j = 0; j < 4; ++j)
      inv.push_back(static_cast<float>(1.0 / std::sqrt(b.normalizer.var()[j] + b.normalizer.epsilon())));
    g = g * torch::tensor(inv);
  }
  return g.abs();
}

std::vector<float> flat(const torch::Tensor& t) {
  const torch::Tensor c = t.detach().to(torch::kFloat).contiguous();
  return std::vector<float>(c.data_ptr<float>(), c.data_ptr<float>() + c.numel());
}

class EveryExport : public ::testing::TestWithParam<Case> {};

TEST_P(EveryExport, EqualsTheNativeModel) {
  const Case& c = GetParam();
  Built b = build(c);
  const auto [raw, mask] = inputs(7, 5);
  torch::NoGradGuard no_grad;
  const auto native = b.model->forward(normalized(b, c, raw), mask);
  const auto out = b.module.forward({raw, mask}).toTuple();
  const torch::Tensor logits = out->elements()[0].toTensor(), value = out->elements()[1].toTensor();
  EXPECT_LE((logits - native.logits).abs().max().item<double>(), 1e-6);
  EXPECT_LE((value - native.value).abs().max().item<double>(), 1e-6);
  EXPECT_TRUE(torch::equal(b.module.get_method("act")({raw, mask}).toTensor(), native.logits.argmax(-1)));
  if (c.kind != "baseline" && c.kind != "framestack") {
    const auto att = b.module.get_method("attention")({raw, mask}).toTuple();
    EXPECT_LE((att->elements()[0].toTensor() - native.actor_attention.temporal).abs().max().item<double>(), 1e-6);
    EXPECT_LE((att->elements()[1].toTensor() - native.actor_attention.feature).abs().max().item<double>(), 1e-6);
  } else {
    EXPECT_THROW(b.module.get_method("attention")({raw, mask}), std::exception);
  }
}

TEST_P(EveryExport, SaliencyIsTheGradientOfTheChosenActionsLogProbability) {
  const Case& c = GetParam();
  Built b = build(c);
  const auto [raw, mask] = inputs(6, 5);
  const torch::Tensor want = native_saliency(b, c, raw, mask);
  torch::NoGradGuard no_grad;  // the method enables gradients itself
  const torch::Tensor got = b.module.get_method("saliency")({raw, mask}).toTensor();
  ASSERT_EQ(got.sizes(), raw.sizes());
  EXPECT_TRUE(torch::allclose(got, want, 1e-5, 1e-7)) << (got - want).abs().max().item<double>();
  // Padded steps get no gradient; the model without memory looks at the newest step only.
  EXPECT_EQ((got * (1 - mask).unsqueeze(-1)).abs().sum().item<double>(), 0.0);
  if (c.kind == "baseline") {
    EXPECT_EQ(got.index({torch::indexing::Slice(), torch::indexing::Slice(0, 4)}).abs().sum().item<double>(), 0);
  }
  EXPECT_TRUE(torch::GradMode::is_enabled() == false);  // restored
}

TEST_P(EveryExport, CarriesItsMetadataAndWritesFixtures) {
  const Case& c = GetParam();
  Built b = build(c);
  const std::string dir = testing::temp_dir("deploy_" + name(c));
  const std::string path = dir + "/model.pt";
  b.module.save(path);
  const deploy::LoadedExport e = deploy::load_export(path);
  EXPECT_EQ(e.model_kind, c.kind);
  EXPECT_EQ(e.mode, models::path_mode_name(b.model->mode()));
  EXPECT_EQ(e.window_length, b.model->window_length());
  EXPECT_EQ(e.observation_size, 4);
  EXPECT_EQ(e.num_actions, 2);
  EXPECT_EQ(e.observation_names, envs::observation_names(b.env));
  EXPECT_EQ(e.env.name, "ChallengingCartPole-v1");
  EXPECT_EQ(e.env.options, b.env.options);

  const char* fixtures = std::getenv("EXAC_EXPORT_FIXTURES");
  if (fixtures == nullptr) return;
  // For tests/export_test.py: the export, the inputs and exac's own outputs.
  const std::filesystem::path out = std::filesystem::path(fixtures) / name(c);
  std::filesystem::create_directories(out);
  b.module.save((out / "model.pt").string());
  const auto [raw, mask] = inputs(7, b.model->window_length());
  const torch::Tensor sal = native_saliency(b, c, raw, mask);
  torch::NoGradGuard no_grad;
  const auto native = b.model->forward(normalized(b, c, raw), mask);
  nlohmann::json j = {{"kind", c.kind},
                      {"mode", models::path_mode_name(b.model->mode())},
                      {"window_shape", raw.sizes().vec()},
                      {"window", flat(raw)},
                      {"mask", flat(mask)},
                      {"logits", flat(native.logits)},
                      {"value", flat(native.value)},
                      {"saliency", flat(sal)}};
  if (c.kind != "baseline" && c.kind != "framestack") {
    j["temporal"] = flat(native.actor_attention.temporal);
    j["feature"] = flat(native.actor_attention.feature);
  }
  io::write_file_atomic((out / "expected.json").string(), j.dump());
}

std::vector<Case> cases() {
  std::vector<Case> out;
  for (bool norm : {false, true})
    for (const auto& [kind, mode] : std::vector<std::pair<std::string, std::string>>{{"baseline", ""},
                                                                                      {"framestack", ""},
                                                                                      {"model1", ""},
                                                                                      {"model2", ""},
                                                                                      {"model3", ""},
                                                                                      {"model4", "bi"},
                                                                                      {"model4", "uni"},
                                                                                      {"model4", "dual"}})
      out.push_back({kind, mode, norm});
  return out;
}

INSTANTIATE_TEST_SUITE_P(Models, EveryExport, ::testing::ValuesIn(cases()),
                         [](const auto& info) { return name(info.param); });

// Continuous actions (docs/continuous.md): the export's first output is the
// Gaussian's mean, act clips it to the bounds, distribution adds log_std,
// saliency(index) is that of one mean value; a carried export the same per step.
class ContinuousExport : public ::testing::TestWithParam<std::string> {};

TEST_P(ContinuousExport, GivesTheMeanItsClippedActionAndTheLogStd) {
  const std::string suffix = "-carried";
  const bool carried = GetParam().size() > suffix.size() &&
                       GetParam().compare(GetParam().size() - suffix.size(), suffix.size(), suffix) == 0;
  torch::manual_seed(5);
  models::ModelSpec spec;
  spec.kind =
      models::parse_model_kind(GetParam().substr(0, GetParam().size() - (carried ? suffix.size() : 0)));
  spec.memory = carried ? models::Memory::kCarried : models::Memory::kWindow;
  spec.observation_size = 3;
  spec.num_actions = 2;  // two values, to tell them apart: bounds [-2, 2] and [-0.5, 1]
  spec.continuous = true;
  spec.action_low = {-2.0, -0.5};
  spec.action_high = {2.0, 1.0};
  spec.log_std_init = -0.7;
  spec.hidden = 16;
  spec.window = 4;
  auto model = models::make_model(spec);
  {
    torch::NoGradGuard no_grad;  // means well past the bounds, so that clipping shows
    for (auto& p : model->named_parameters())
      if (p.key().rfind("actor.out.", 0) == 0 || p.key().rfind("actor.4.", 0) == 0) p.value().mul_(1000.0);
  }
  model->eval();
  const envs::EnvSettings env = envs::resolve_env("Pendulum-v1", {});
  std::stringstream bytes;
  deploy::build_module(*model, nullptr, env, model->mode()).save(bytes);
  torch::jit::Module m = torch::jit::load(bytes);
  EXPECT_TRUE(m.attr("continuous").toBool());
  const std::string dir = testing::temp_dir("deploy_continuous_" + GetParam());
  m.save(dir + "/model.pt");
  const deploy::LoadedExport e = deploy::load_export(dir + "/model.pt");
  EXPECT_TRUE(e.continuous);
  EXPECT_EQ(e.action_low, spec.action_low);
  EXPECT_EQ(e.action_high, spec.action_high);
  EXPECT_TRUE(torch::equal(e.log_std, model->log_std().detach()));

  torch::manual_seed(6);
  const torch::Tensor raw = torch::randn({9, carried ? 1 : 4, 3}) * 3;
  const torch::Tensor mask = torch::ones({9, raw.size(1)});
  torch::NoGradGuard no_grad;
  torch::Tensor mean, forward_mean, acted;
  if (carried) {
    const torch::Tensor obs = raw.select(1, 0), state = m.run_method("initial_state", 9).toTensor();
    mean = model->forward_step(obs, state).out.logits;
    forward_mean = m.forward({obs, state}).toTuple()->elements()[0].toTensor();
    acted = m.get_method("act")({obs, state}).toTuple()->elements()[0].toTensor();
    const auto dist = m.get_method("distribution")({obs, state}).toTuple()->elements();
    EXPECT_TRUE(torch::equal(dist[0].toTensor(), forward_mean));
    EXPECT_TRUE(torch::equal(dist[1].toTensor(), model->log_std().expand_as(mean)));
  } else {
    mean = model->forward(raw, mask).logits;
    forward_mean = m.forward({raw, mask}).toTuple()->elements()[0].toTensor();
    const auto dist = m.get_method("distribution")({raw, mask}).toTuple()->elements();
    EXPECT_TRUE(torch::equal(dist[1].toTensor(), model->log_std().expand_as(mean)));
    acted = m.get_method("act")({raw, mask}).toTensor();
    // The saliency of value 1 of the mean, by the native model.
    torch::AutoGradMode grad(true);
    torch::Tensor x = raw.clone().requires_grad_(true);
    const torch::Tensor want =
        torch::autograd::grad({model->forward(x, mask).logits.select(1, 1).sum()}, {x})[0].abs();
    torch::Tensor sal = m.get_method("saliency")({raw, mask, 1}).toTensor();
    EXPECT_TRUE(torch::allclose(sal, want, 1e-5, 1e-7)) << (sal - want).abs().max().item<double>();
    EXPECT_THROW(m.get_method("saliency")({raw, mask, 2}), std::exception);
  }
  EXPECT_LE((forward_mean - mean).abs().max().item<double>(), 1e-5);
  const torch::Tensor clipped =
      torch::max(torch::min(mean.to(torch::kDouble), torch::tensor({2.0, 1.0}, torch::kDouble)),
                 torch::tensor({-2.0, -0.5}, torch::kDouble));
  EXPECT_TRUE(torch::allclose(acted, clipped, 1e-5, 1e-6));
  EXPECT_GT((acted.to(torch::kFloat) != mean).sum().item<int64_t>(), 0)
      << "no mean was clipped: the test proves little";

  const char* fixtures = std::getenv("EXAC_EXPORT_FIXTURES");
  if (fixtures == nullptr || carried) return;
  // For tests/export_test.py: PyTorch must give the same means, log_std and clipped actions.
  const std::filesystem::path out = std::filesystem::path(fixtures) / ("continuous_" + GetParam());
  std::filesystem::create_directories(out);
  m.save((out / "model.pt").string());
  nlohmann::json j = {{"kind", GetParam()},
                      {"continuous", true},
                      {"window_shape", raw.sizes().vec()},
                      {"window", flat(raw)},
                      {"mask", flat(mask)},
                      {"mean", flat(mean)},
                      {"log_std", flat(model->log_std())},
                      {"action", flat(clipped)}};
  io::write_file_atomic((out / "expected.json").string(), j.dump());
}

INSTANTIATE_TEST_SUITE_P(Models, ContinuousExport,
                         ::testing::Values("baseline", "framestack", "model1", "model3", "model4",
                                           "model1-carried", "model4-carried"),
                         [](const auto& info) {
                           std::string n = info.param;
                           std::replace(n.begin(), n.end(), '-', '_');
                           return n;
                         });

TEST(Export, OneModeOfModel4CarriesOnlyThatPath) {
  Built b = build({"model4", "bi", false});
  torch::jit::Module uni = deploy::build_module(*b.model, nullptr, b.env, models::PathMode::kUni);
  for (const auto& p : uni.named_parameters()) EXPECT_EQ(p.name.rfind("bi_", 0), std::string::npos) << p.name;
  EXPECT_EQ(uni.attr("mode").toStringRef(), "uni");
  EXPECT_THROW(deploy::resolve_mode(*b.model, "sideways"), std::invalid_argument);
  EXPECT_EQ(deploy::resolve_mode(*b.model, ""), models::PathMode::kBi);
  Built m1 = build({"model1", "", false});
  EXPECT_THROW(deploy::resolve_mode(*m1.model, "bi"), std::invalid_argument);
}

TEST(Export, FilesThatAreNotExportsGetOneClearError) {
  const std::string dir = testing::temp_dir("deploy_errors");
  auto message = [](const std::string& path) {
    try {
      deploy::load_export(path);
    } catch (const std::runtime_error& e) {
      return std::string(e.what());
    }
    return std::string("no error");
  };
  EXPECT_NE(message(dir + "/missing.pt").find("cannot open"), std::string::npos);
  io::write_file_atomic(dir + "/text.pt", "hello");
  EXPECT_NE(message(dir + "/text.pt").find("not a valid TorchScript export: too short"), std::string::npos);
  io::write_file_atomic(dir + "/ckpt.pt", "EXACCKPT and the rest");
  EXPECT_NE(message(dir + "/ckpt.pt").find("is an exac checkpoint"), std::string::npos);
  // TorchScript, but not ours.
  torch::jit::Module other("other.Module");
  other.define("def forward(self, x: Tensor, m: Tensor) -> Tensor:\n    return x\n");
  other.save(dir + "/other.pt");
  EXPECT_NE(message(dir + "/other.pt").find("not an exac export"), std::string::npos);
  // A truncated export.
  Built b = build({"model1", "", false});
  std::stringstream bytes;
  b.module.save(bytes);
  std::string data = bytes.str();
  data.resize(data.size() / 2);
  io::write_file_atomic(dir + "/cut.pt", data);
  EXPECT_NE(message(dir + "/cut.pt").find("no zip directory"), std::string::npos);
  // A pickle length past its entry (tools/fuzz.sh found one that made LibTorch allocate
  // 4.3 GB on its way to an error) is refused by exac's byte checks: the kept crasher
  // tests/fuzz/crashes/export/oom-* is replayed by the ctest fuzz_replay_export.
  // Flipped bytes in the weights (stored uncompressed): the zip entry's CRC-32 catches them before
  // LibTorch reads them (and the export's own tensor checksum would after).
  {
    std::stringstream saved;
    b.module.save(saved);
    std::string flipped = saved.str();
    // The first float of the actor's output weights, found by value.
    const torch::Tensor w = b.module.attr("actor_out_weight").toTensor().contiguous();
    const std::string needle(static_cast<const char*>(w.data_ptr()), 16);
    const size_t at = flipped.find(needle);
    ASSERT_NE(at, std::string::npos);
    flipped[at + 1] ^= 0x40;
    io::write_file_atomic(dir + "/flipped.pt", flipped);
    EXPECT_NE(message(dir + "/flipped.pt").find("do not match their CRC-32"), std::string::npos)
        << message(dir + "/flipped.pt");
  }
}

}  // namespace
}  // namespace exac
