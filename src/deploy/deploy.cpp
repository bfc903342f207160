#include "src/deploy/deploy.hpp"

#include "src/deploy/act_input.hpp"

#include <fmt/format.h>
#include <torch/torch.h>

#include <algorithm>
#include <cmath>
#include <cstdlib>
#include <filesystem>
#include <functional>
#include <istream>
#include <nlohmann/json.hpp>
#include <ostream>
#include <sstream>

#include "src/deploy/torchscript.hpp"
#include "src/io/config.hpp"
#include "src/io/files.hpp"
#include "src/rl/checkpoint.hpp"
#include "src/rl/evaluation.hpp"
#include "src/rl/play.hpp"
#include "src/rl/window.hpp"

namespace exac::deploy {
namespace {

namespace fs = std::filesystem;

// Random raw windows around the normaliser's statistics, some of them padded.
std::pair<torch::Tensor, torch::Tensor> check_inputs(const rl::LoadedCheckpoint& ck, int64_t b, int64_t t) {
  const int64_t f = ck.model->spec().observation_size;
  auto gen = at::detail::createCPUGenerator(12345);
  torch::Tensor x = torch::randn({b, t, f}, gen, torch::TensorOptions().dtype(torch::kFloat));
  if (ck.env.normalize) {
    std::vector<float> mean, sd;
    for (int64_t j = 0; j < f; ++j) {
      mean.push_back(static_cast<float>(ck.normalizer.mean()[j]));
      sd.push_back(static_cast<float>(std::sqrt(ck.normalizer.var()[j] + ck.normalizer.epsilon())));
    }
    x = x * torch::tensor(sd) + torch::tensor(mean);
  }
  torch::Tensor mask = torch::ones({b, t});
  for (int64_t i = 0; i < b; ++i) {
    const int64_t pad = i % t;  // row i has i % T padded steps at the front
    if (pad > 0) {
      mask.index_put_({i, torch::indexing::Slice(0, pad)}, 0.0);
      x.index_put_({i, torch::indexing::Slice(0, pad)}, 0.0);
    }
  }
  return {x, mask};
}

// What the native pipeline computes on raw windows: normalise, then forward.
std::pair<torch::Tensor, torch::Tensor> native_outputs(rl::LoadedCheckpoint& ck, const torch::Tensor& raw,
                                                       const torch::Tensor& mask, models::PathMode mode) {
  torch::Tensor x = raw.contiguous().clone();
  if (ck.env.normalize) {
    const int rows = static_cast<int>(x.size(0) * x.size(1));
    ck.normalizer.normalize(x.data_ptr<float>(), x.data_ptr<float>(), rows);
  }
  ck.model->eval();
  torch::NoGradGuard no_grad;
  const auto out = ck.model->forward_mode(x, mask, mode);
  return {out.logits, out.value};
}

// Carried memory: the largest difference between the export and the native
// pipeline over kSteps steps of b rows from zero states (each side carrying
// its own state), in logits, values and states.
double carried_difference(rl::LoadedCheckpoint& ck, torch::jit::Module& reloaded, int64_t b, double& scale) {
  constexpr int64_t kSteps = 8;
  const auto [raw, mask] = check_inputs(ck, b, kSteps);  // steps along the window's axis, unpadded below
  ck.model->eval();
  torch::NoGradGuard no_grad;
  torch::Tensor native_state = torch::zeros({b, ck.model->state_size()});
  torch::Tensor export_state = reloaded.run_method("initial_state", b).toTensor();
  double diff = 0.0;
  scale = 1.0;
  for (int64_t k = 0; k < kSteps; ++k) {
    torch::Tensor obs = raw.select(1, k).contiguous().clone();
    const torch::Tensor raw_obs = obs.clone();
    if (ck.env.normalize)
      ck.normalizer.normalize(obs.data_ptr<float>(), obs.data_ptr<float>(), static_cast<int>(b));
    const models::CarriedStep native = ck.model->forward_step(obs, native_state);
    const auto out = reloaded.forward({raw_obs, export_state}).toTuple();
    const torch::Tensor logits = out->elements()[0].toTensor(), value = out->elements()[1].toTensor();
    export_state = out->elements()[2].toTensor();
    diff = std::max({diff, (logits - native.out.logits).abs().max().item<double>(),
                     (value - native.out.value).abs().max().item<double>(),
                     (export_state - native.state).abs().max().item<double>()});
    scale = std::max(
        {scale, native.out.logits.abs().max().item<double>(), native.out.value.abs().max().item<double>()});
    native_state = native.state;
  }
  return diff;
}

}  // namespace

ExportResult export_checkpoint(const std::string& checkpoint, const std::string& out,
                               const std::string& mode_flag) {
  if (out.empty()) throw io::UsageError("--out must name a file");
  std::error_code ec;
  if (fs::exists(out, ec) && fs::equivalent(out, checkpoint, ec))
    throw io::UsageError("--out '" + out + "' is the checkpoint itself; choose another file");
  rl::LoadedCheckpoint ck = rl::load_checkpoint(checkpoint);
  torch::jit::Module module;
  models::PathMode mode = models::PathMode::kNone;
  try {
    mode = resolve_mode(*ck.model, mode_flag);
    module = build_module(*ck.model, ck.env.normalize ? &ck.normalizer : nullptr, ck.env, mode,
                          rl::critic_value_scale(ck.header));
  } catch (const std::invalid_argument& e) {
    throw io::UsageError(e.what());
  }
  std::ostringstream bytes;
  module.save(bytes);
  const std::string data = bytes.str();

  // Self-check: the export, read back from the bytes about to be written,
  // must reproduce the native pipeline on windows with and without padding.
  std::istringstream back(data);
  torch::jit::Module reloaded = torch::jit::load(back);
  const int64_t b = 64, t = ck.model->window_length();
  double diff = 0.0, scale = 1.0;
  if (ck.model->state_size() > 0) {
    if (mode != ck.model->mode()) ck.model->set_mode(mode);  // the step that the export takes
    diff = carried_difference(ck, reloaded, b, scale);
  } else {
    const auto [raw, mask] = check_inputs(ck, b, t);
    const auto [logits, value] = native_outputs(ck, raw, mask, mode);
    torch::NoGradGuard no_grad;
    const auto result = reloaded.forward({raw, mask}).toTuple();
    diff = std::max((result->elements()[0].toTensor() - logits).abs().max().item<double>(),
                    (result->elements()[1].toTensor() - value).abs().max().item<double>());
    scale = std::max({1.0, logits.abs().max().item<double>(), value.abs().max().item<double>()});
  }
  // The export computes with LibTorch's standard ops, the native model with
  // model.gru_backend's kernels: equal up to float rounding, not bit for bit
  // (docs/gru_kernels.md). The tolerance is relative to the outputs' size.
  const double tolerance = kExportTolerance * scale;
  if (!(diff <= tolerance))
    throw std::runtime_error(fmt::format(
        "export check failed: the TorchScript module differs from the native model by {} (tolerance {}; "
        "not written)",
        diff, tolerance));
  io::write_file_atomic(out, data);
  ExportResult r;
  r.path = out;
  r.model_kind = reloaded.attr("model_kind").toStringRef();
  r.mode = reloaded.attr("mode").toStringRef();
  r.window_length = t;
  r.bytes = data.size();
  r.max_difference = diff;
  r.checked_windows = b;
  return r;
}

rl::PolicyFn export_policy(LoadedExport& e) {
  return [&e](const torch::Tensor& x, const torch::Tensor& m, const torch::Tensor& state) {
    const bool carried = e.state_size > 0;
    const auto out =
        (carried ? e.module.forward({x.select(1, x.size(1) - 1), state}) : e.module.forward({x, m}))
            .toTuple();
    return rl::PolicyStep{out->elements()[0].toTensor(), out->elements()[1].toTensor(),
                          carried ? out->elements()[2].toTensor() : torch::Tensor(), e.log_std};
  };
}

rl::PolicyFn checkpoint_policy(rl::LoadedCheckpoint& ck) {
  // The native pipeline: the checkpoint's normaliser (frozen), then its model as play runs it.
  rl::PolicyFn model = rl::model_policy(*ck.model, /*values=*/true);
  if (!ck.env.normalize) return model;
  auto scratch = std::make_shared<std::vector<float>>();
  return [&ck, model, scratch](const torch::Tensor& x, const torch::Tensor& m, const torch::Tensor& state) {
    const torch::Tensor raw = x.contiguous();
    scratch->resize(static_cast<size_t>(raw.numel()));
    ck.normalizer.normalize(raw.data_ptr<float>(), scratch->data(),
                            static_cast<int>(raw.size(0) * raw.size(1)));
    const torch::Tensor input =
        torch::from_blob(scratch->data(), raw.sizes()) * m.unsqueeze(-1);  // padding stays 0
    return model(input, m, state);
  };
}

rl::EvaluationResult evaluate_export(const std::string& model_path, const rl::EvaluationRequest& request) {
  LoadedExport e = load_export(model_path);
  const envs::EnvSettings env = rl::evaluation_env(e.env, request, e.observation_size, e.num_actions);
  at::set_num_threads(1);
  torch::NoGradGuard no_grad;
  const auto rewards = rl::play_episodes(export_policy(e), e.window_length, e.num_actions, nullptr, env,
                                         rl::evaluation_play(request), e.state_size);
  if (request.progress) request.progress(request.episodes, request.episodes, 1.0);
  rl::EvaluationResult result;
  result.env_name = env.name;
  result.rewards = rewards;
  return result;
}

namespace {

// policy: one forward on a raw window [1, T, F], its mask and (carried
// memory) the stream's state [1, S]. value_scale: reward units per unit of
// the policy's value; state_size: carried memory's state, kept from line to
// line (0: none). space: the policy's actions (continuous: the mean, clipped
// to the bounds, is the action).
int64_t act_loop(const rl::PolicyFn& policy, int64_t window_length, int64_t observation_size,
                 const envs::ActionSpace& space, int64_t state_size, double value_scale, std::istream& in,
                 std::ostream& out, std::ostream& err, const ActOptions& options) {
  at::set_num_threads(1);
  torch::NoGradGuard no_grad;
  const int t = static_cast<int>(window_length), f = static_cast<int>(observation_size);
  rl::ObservationWindow window(1, t, f);
  const auto zero = [state_size] { return state_size > 0 ? torch::zeros({1, state_size}) : torch::Tensor(); };
  torch::Tensor state = zero();
  std::string line, error;
  std::vector<float> obs;
  int64_t number = 0, bad = 0;
  const auto row = [](const torch::Tensor& x) {
    const torch::Tensor d = x.reshape({-1}).to(torch::kDouble).contiguous();
    return std::vector<double>(d.data_ptr<double>(), d.data_ptr<double>() + d.numel());
  };
  const auto text = [](const std::vector<double>& v) {
    std::string s;
    for (size_t i = 0; i < v.size(); ++i) s += fmt::format("{}{:.6g}", i > 0 ? "," : "", v[i]);
    return s;
  };
  while (std::getline(in, line)) {
    ++number;
    line = trim(line);
    // One output line per input line, so that outputs stay aligned with inputs.
    if (line.empty() || line == "reset") {
      window.reset_all();  // a new episode: an empty window, a zero state
      state = zero();
      out << '\n' << std::flush;
      continue;
    }
    if (!parse_observation(line, f, obs, error)) {
      err << "exac act: line " << number << ": " << error << " (skipped)\n" << std::flush;
      // error holds only printable ASCII (parse_observation), so dump() cannot meet invalid UTF-8.
      out << (options.json ? nlohmann::json{{"error", error}, {"line", number}}.dump() : std::string("error"))
          << '\n'
          << std::flush;
      ++bad;
      continue;
    }
    window.push_all(obs.data());
    const torch::Tensor x = torch::from_blob(const_cast<float*>(window.data()), {1, t, f});
    const torch::Tensor m = torch::from_blob(const_cast<float*>(window.mask()), {1, t});
    const rl::PolicyStep step = policy(x, m, state);
    state = step.state;
    nlohmann::json j;
    std::string plain;
    std::vector<double> policy_values;  // --probs: the probabilities, or the mean and standard deviations
    if (space.continuous) {
      const std::vector<double> mean = row(step.logits);
      std::vector<double> action(mean.size());
      for (size_t k = 0; k < mean.size(); ++k) action[k] = std::clamp(mean[k], space.low[k], space.high[k]);
      j["action"] = action;
      plain = text(action);
      if (options.probs) {
        std::vector<double> sd = row(step.log_std.exp());
        j["mean"] = mean;
        j["std"] = sd;
        policy_values = mean;
        policy_values.insert(policy_values.end(), sd.begin(), sd.end());
      }
    } else {
      const int64_t action = step.logits.argmax(-1).item<int64_t>();
      j["action"] = action;
      plain = std::to_string(action);
      if (options.probs) {
        policy_values = row(torch::softmax(step.logits, -1));
        j["probs"] = policy_values;
      }
    }
    if (!options.probs && !options.json) {
      out << plain << '\n' << std::flush;
      continue;
    }
    if (options.json) {
      if (options.probs) j["value"] = step.value.item<double>() * (options.trained_scale ? 1.0 : value_scale);
      out << j.dump() << '\n' << std::flush;
    } else {
      const double value = step.value.item<double>() * (options.trained_scale ? 1.0 : value_scale);
      out << plain << ',' << text(policy_values) << fmt::format(",{:.6g}", value) << '\n' << std::flush;
    }
  }
  return bad;
}

}  // namespace

int64_t act_stream(const std::string& model_path, std::istream& in, std::ostream& out, std::ostream& err,
                   const ActOptions& options) {
  LoadedExport e = load_export(model_path);
  if (!e.has_value_scale && !options.trained_scale && (options.probs || options.json))
    err << "exac act: note: " << model_path
        << " records no value_scale (an export older than the attribute): values are in the trained scale\n";
  const envs::ActionSpace space{e.continuous, static_cast<int>(e.num_actions), e.action_low, e.action_high};
  return act_loop(export_policy(e), e.window_length, e.observation_size, space, e.state_size, e.value_scale,
                  in, out, err, options);
}

int64_t act_stream_checkpoint(const std::string& checkpoint, const std::string& mode, std::istream& in,
                              std::ostream& out, std::ostream& err, const ActOptions& options) {
  rl::LoadedCheckpoint ck = rl::load_checkpoint(checkpoint);
  if (!mode.empty()) {
    try {
      ck.model->set_mode(resolve_mode(*ck.model, mode));
    } catch (const std::invalid_argument& e) {
      const std::string what = e.what();
      throw io::UsageError(what.rfind("--mode", 0) == 0 ? what : "--mode: " + what);
    }
  }
  ck.model->eval();
  const int64_t f = ck.model->spec().observation_size;
  const models::ModelSpec& spec = ck.model->spec();
  const envs::ActionSpace space{spec.continuous, static_cast<int>(spec.num_actions), spec.action_low,
                                spec.action_high};
  return act_loop(checkpoint_policy(ck), ck.model->window_length(), f, space, ck.model->state_size(),
                  rl::critic_value_scale(ck.header), in, out, err, options);
}

}  // namespace exac::deploy
