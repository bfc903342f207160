#include "src/deploy/agent.hpp"

#include <torch/torch.h>

#include <algorithm>
#include <fstream>
#include <nlohmann/json.hpp>
#include <stdexcept>
#include <string>

#include "models/model_spec.hpp"
#include "src/deploy/deploy.hpp"
#include "src/deploy/torchscript.hpp"
#include "src/io/config.hpp"
#include "src/io/files.hpp"
#include "src/rl/checkpoint.hpp"
#include "src/rl/play.hpp"

namespace exac::deploy {
namespace {

// One forward of a policy on raw host buffers, without gradients, on one intra-op thread (as exac act).
void run_policy(const rl::PolicyFn& policy, const AgentInfo& info, const float* window, const float* mask,
                const float* states, int64_t rows, float* probs, float* values, float* next) {
  torch::NoGradGuard no_grad;
  const int64_t t = info.window_length, f = info.observation_size, s = info.state_size;
  const torch::Tensor x = torch::from_blob(const_cast<float*>(window), {rows, t, f});
  const torch::Tensor m = torch::from_blob(const_cast<float*>(mask), {rows, t});
  const torch::Tensor h = s > 0 ? torch::from_blob(const_cast<float*>(states), {rows, s}) : torch::Tensor();
  const rl::PolicyStep out = policy(x, m, h);
  const torch::Tensor p = info.continuous ? out.logits.to(torch::kFloat).contiguous()
                                          : torch::softmax(out.logits.to(torch::kFloat), -1).contiguous();
  std::copy(p.data_ptr<float>(), p.data_ptr<float>() + rows * info.num_actions, probs);
  const torch::Tensor v = out.value.to(torch::kFloat).reshape({rows}).contiguous();
  std::copy(v.data_ptr<float>(), v.data_ptr<float>() + rows, values);
  if (s > 0) {
    const torch::Tensor n = out.state.to(torch::kFloat).contiguous();
    std::copy(n.data_ptr<float>(), n.data_ptr<float>() + rows * s, next);
  }
}

// An agent over what it owns (a loaded checkpoint or export) and the policy built on it, which keeps a
// reference to it: the one forward both kinds share.
template <class Owned>
class PolicyAgent : public Agent {
 protected:
  PolicyAgent(Owned owned, AgentInfo info, rl::PolicyFn (*make_policy)(Owned&))
      : Agent(std::move(info)), owned_(std::move(owned)), policy_(make_policy(owned_)) {}

  void forward(const float* window, const float* mask, const float* states, int64_t rows, float* probs,
               float* values, float* next) override {
    run_policy(policy_, info_, window, mask, states, rows, probs, values, next);
  }

  Owned owned_;

 private:
  rl::PolicyFn policy_;
};

class CheckpointAgent final : public PolicyAgent<rl::LoadedCheckpoint> {
 public:
  CheckpointAgent(rl::LoadedCheckpoint ck, AgentInfo info)
      : PolicyAgent(std::move(ck), std::move(info), &checkpoint_policy) {}
  rl::EvaluationResult evaluate(const rl::EvaluationRequest& request) override {
    return rl::evaluate_checkpoint(owned_, request);  // in the mode it was loaded in
  }
};

class ExportAgent final : public PolicyAgent<LoadedExport> {
 public:
  ExportAgent(LoadedExport e, AgentInfo info) : PolicyAgent(std::move(e), std::move(info), &export_policy) {}
  rl::EvaluationResult evaluate(const rl::EvaluationRequest& request) override {
    return evaluate_export(info_.path, request);
  }
};

// A continuous policy's bounds and log standard deviations, from a checkpoint's model or an export.
void set_continuous(AgentInfo& info, const std::vector<double>& low, const std::vector<double>& high,
                    const torch::Tensor& log_std) {
  info.continuous = true;
  info.action_low = low;
  info.action_high = high;
  const torch::Tensor ls = log_std.detach().to(torch::kDouble).contiguous();
  info.log_std.assign(ls.data_ptr<double>(), ls.data_ptr<double>() + ls.numel());
}

bool is_checkpoint(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  if (!in) throw std::runtime_error(path + ": cannot open (no such file, or not readable)");
  char magic[8] = {};
  in.read(magic, sizeof(magic));
  return in.gcount() == 8 && std::string(magic, 8) == "EXACCKPT";
}

}  // namespace

std::string Agent::recorded_env_name(const std::string& path) {
  if (is_checkpoint(path)) {
    const io::CheckpointBlob blob = io::decode_checkpoint(io::read_file(path), path);
    try {
      return nlohmann::json::parse(blob.header).at("config").at("env").at("name").get<std::string>();
    } catch (const nlohmann::json::exception& e) {
      throw std::runtime_error("checkpoint '" + path + "': invalid header: " + e.what());
    }
  }
  return load_export_env_name(path);
}

std::unique_ptr<Agent> Agent::load(const std::string& path, const std::string& mode) {
  AgentInfo info;
  info.path = path;
  if (is_checkpoint(path)) {
    rl::LoadedCheckpoint ck = rl::load_checkpoint(path);
    if (!mode.empty()) {
      try {
        ck.model->set_mode(resolve_mode(*ck.model, mode));
      } catch (const std::invalid_argument& e) {
        throw io::UsageError(std::string("mode: ") + e.what());
      }
    }
    ck.model->eval();
    const models::ModelSpec& spec = ck.model->spec();
    info.source = "checkpoint";
    info.model_kind = models::model_kind_name(spec.kind);
    info.memory = ck.model->state_size() > 0 ? "carried" : "window";
    info.mode = models::path_mode_name(ck.model->mode());
    info.env = ck.env;
    info.observation_size = spec.observation_size;
    info.num_actions = spec.num_actions;
    info.window_length = ck.model->window_length();
    info.state_size = ck.model->state_size();
    info.value_scale = rl::critic_value_scale(ck.header);
    info.observation_names = envs::observation_names(ck.env);
    info.action_names = envs::action_names(ck.env);
    if (spec.continuous) set_continuous(info, spec.action_low, spec.action_high, ck.model->log_std());
    return std::make_unique<CheckpointAgent>(std::move(ck), std::move(info));
  }
  if (!mode.empty()) throw io::UsageError("mode: an export plays the mode it was exported in; give no mode");
  LoadedExport e = load_export(path);
  info.source = "export";
  info.model_kind = e.model_kind;
  info.memory = e.state_size > 0 ? "carried" : "window";
  info.mode = e.mode;
  info.env = e.env;
  info.observation_size = e.observation_size;
  info.num_actions = e.num_actions;
  info.window_length = e.window_length;
  info.state_size = e.state_size;
  info.value_scale = e.value_scale;
  info.observation_names = e.observation_names;
  info.action_names = envs::action_names(e.env);
  if (e.continuous) set_continuous(info, e.action_low, e.action_high, e.log_std);
  return std::make_unique<ExportAgent>(std::move(e), std::move(info));
}

AgentState Agent::initial_state(int64_t rows) const {
  if (rows < 1) throw std::invalid_argument("a state needs at least one row, got " + std::to_string(rows));
  AgentState s;
  s.rows = rows;
  s.window.assign(static_cast<size_t>(rows * info_.window_length * info_.observation_size), 0.0f);
  s.mask.assign(static_cast<size_t>(rows * info_.window_length), 0.0f);
  s.carried.assign(static_cast<size_t>(rows * info_.state_size), 0.0f);
  return s;
}

namespace {

void check_state(const AgentState& s, const AgentInfo& info, int64_t rows) {
  const auto want = [&](size_t have, int64_t per_row, const char* what) {
    if (have != static_cast<size_t>(rows * per_row))
      throw std::invalid_argument(std::string("the state's ") + what + " holds " + std::to_string(have) +
                                  " values, " + std::to_string(rows) + " streams of this agent need " +
                                  std::to_string(rows * per_row));
  };
  if (s.rows != rows)
    throw std::invalid_argument("the state is for " + std::to_string(s.rows) +
                                " streams, the observations for " + std::to_string(rows));
  want(s.window.size(), info.window_length * info.observation_size, "window");
  want(s.mask.size(), info.window_length, "mask");
  want(s.carried.size(), info.state_size, "carried state");
}

}  // namespace

void Agent::reset_rows(AgentState& s, const uint8_t* starts) const {
  check_state(s, info_, s.rows);
  const int64_t t = info_.window_length, f = info_.observation_size, h = info_.state_size;
  for (int64_t i = 0; i < s.rows; ++i) {
    if (!starts[i]) continue;
    std::fill_n(s.window.begin() + i * t * f, t * f, 0.0f);
    std::fill_n(s.mask.begin() + i * t, t, 0.0f);
    std::fill_n(s.carried.begin() + i * h, h, 0.0f);
  }
}

void Agent::step(const float* obs, int64_t rows, AgentState& s, float* probs, float* values) {
  check_state(s, info_, rows);
  const int64_t t = info_.window_length, f = info_.observation_size;
  for (int64_t i = 0; i < rows; ++i) {  // the oldest step falls out, the newest goes last
    float* w = s.window.data() + i * t * f;
    float* m = s.mask.data() + i * t;
    std::copy(w + f, w + t * f, w);
    std::copy(obs + i * f, obs + (i + 1) * f, w + (t - 1) * f);
    std::copy(m + 1, m + t, m);
    m[t - 1] = 1.0f;
  }
  std::vector<float> next(s.carried.size());
  forward(s.window.data(), s.mask.data(), s.carried.data(), rows, probs, values, next.data());
  for (int64_t i = 0; i < rows; ++i) values[i] = static_cast<float>(values[i] * info_.value_scale);
  s.carried.swap(next);
}

}  // namespace exac::deploy
