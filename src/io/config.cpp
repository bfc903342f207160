#include "src/io/config.hpp"

#include "src/io/files.hpp"
#include "src/io/suggest.hpp"
#include "src/io/toml_text.hpp"

#include <fmt/format.h>
#include <toml++/toml.h>

#include <cerrno>
#include <charconv>
#include <cmath>
#include <cstdlib>
#include <algorithm>
#include <nlohmann/json.hpp>
#include <sstream>
#include <variant>

namespace exac::io {
namespace {

using FieldPtr = std::variant<int64_t*, double*, bool*, std::string*>;

struct Field {
  const char* key;
  const char* help;
  FieldPtr ptr;
};

std::vector<Field> fields(Config& c) {
  auto& m = c.model;
  auto& t = c.train;
  return {
      {"env.name", "environment name (see `exac envs`)", &c.env.name},
      {"model.kind",
       "baseline (MLP) | framestack (MLP on the flattened window) | model1 (GRU) | model2 (tuned GRU) | "
       "model3 "
       "(BiGRU) | model4 (Dual-Path)",
       &m.kind},
      {"model.hidden", "hidden units per layer (recurrent models: GRU units per direction)", &m.hidden},
      {"model.layers", "hidden layers of the actor and of the critic", &m.layers},
      {"model.activation", "baseline and framestack: tanh | relu (the hidden layers' nonlinearity)",
       &m.activation},
      {"model.window", "recurrent models and framestack: observations per window (newest last)", &m.window},
      {"model.dropout", "recurrent models: dropout on the attention context", &m.dropout},
      {"model.mode", "model4: initial path, bi | uni, or dual (both paths fused, no switching)", &m.mode},
      {"model.gru_backend",
       "recurrent models: fused (exac's kernels, the default where built with oneDNN) | reference "
       "(LibTorch's GRU); onednn and torch, their former names, are read as these; checkpoints load in "
       "either (docs/gru_kernels.md)",
       &m.gru_backend},
      {"model.memory",
       "model1, model2 and model4: window (re-read the last model.window observations at every step, the "
       "paper's) | carried (one GRU step per observation from the state carried through the episode; "
       "model4's "
       "bi path reads the newest observation from that state; docs/memory.md)",
       &m.memory},
      {"model.critic_trains_memory",
       "model.memory = carried: whether the critic's loss trains the memory too (false: its gradient stops "
       "at the memory's output and the GRU learns from the actor's loss alone, as sb3-contrib's "
       "RecurrentPPO; docs/memory.md, \"Value scale\")",
       &m.critic_trains_memory},
      {"model.log_std_init",
       "continuous actions: the initial log standard deviation of each action value, a parameter the "
       "policy learns for all states alike (CleanRL's and Stable-Baselines3's default, 0; "
       "docs/continuous.md)",
       &m.log_std_init},
      {"train.algorithm", "episodic (paper: Monte-Carlo returns, one env) | a2c | ppo (GAE over a VectorEnv)",
       &t.algorithm},
      {"train.episodes", "stop at the first update after this many finished episodes", &t.episodes},
      {"train.max_env_steps",
       "also stop at the first update after this many environment steps, over all envs (0 = no limit; "
       "an equal budget for models whose episodes differ in length)",
       &t.max_env_steps},
      {"train.seed", "seed: env i gets seed + i; LibTorch and action sampling derive from it", &t.seed},
      {"train.num_envs", "a2c and ppo: parallel environments (episodic: always 1)", &t.num_envs},
      {"train.n_steps", "a2c and ppo: steps per environment per update", &t.n_steps},
      {"train.gamma", "discount factor (eq. 21)", &t.gamma},
      {"train.gae_lambda", "a2c and ppo: GAE lambda (1 = n-step Monte-Carlo; episodic: always 1)",
       &t.gae_lambda},
      {"train.lr", "Adam learning rate", &t.lr},
      {"train.lr_anneal",
       "decay the learning rate linearly from train.lr to 0 over the run's budget: train.max_env_steps "
       "where set, else train.episodes (CleanRL's anneal_lr; a resumed run with a new --episodes follows "
       "the new budget)",
       &t.lr_anneal},
      {"train.entropy_coef", "entropy bonus weight", &t.entropy_coef},
      {"train.value_coef", "critic loss weight (eq. 24)", &t.value_coef},
      {"train.max_grad_norm", "global gradient-norm clip (0 = off)", &t.max_grad_norm},
      {"train.normalize_advantages", "z-score advantages in each update", &t.normalize_advantages},
      {"train.normalize_rewards",
       "scale training rewards by the running std of the discounted return (as "
       "Stable-Baselines3's VecNormalize; evaluations report raw rewards)",
       &t.normalize_rewards},
      {"train.ppo_epochs", "ppo: passes over each rollout", &t.ppo_epochs},
      {"train.ppo_minibatches", "ppo: minibatches per pass", &t.ppo_minibatches},
      {"train.clip_eps", "ppo: ratio clip; also clips the inactive path's importance weights", &t.clip_eps},
      {"train.clip_value", "ppo: clip value updates to +-clip_eps around the rollout's values",
       &t.clip_value},
      {"train.bptt",
       "model.memory = carried, a2c and ppo: backpropagation through time over at most this many steps "
       "(truncated within each rollout segment of train.n_steps)",
       &t.bptt},
      {"train.amp", "mixed precision: bf16 autocast on CPU, fp16 with dynamic loss scaling on CUDA", &t.amp},
      {"train.switch_every", "model4: compare its two modes every this many episodes (0 = never)",
       &t.switch_every},
      {"train.switch_episodes", "model4: greedy episodes per mode in each comparison (same seeds)",
       &t.switch_episodes},
      {"train.switch_threshold", "model4: switch when the other mode's mean is this fraction higher",
       &t.switch_threshold},
      {"train.eval_every", "greedy evaluation every this many episodes (0 = never)", &t.eval_every},
      {"train.eval_episodes", "episodes per periodic evaluation", &t.eval_episodes},
      {"train.stop_reward",
       "stop once an evaluation mean reaches this (0 = off; negative for -1-per-step tasks, e.g. -100)",
       &t.stop_reward},
      {"train.threads", "LibTorch intra-op threads", &t.threads},
      {"train.update_threads", "threads that split each minibatch, one model replica each (data parallel)",
       &t.update_threads},
      {"train.device", "cpu | cuda", &t.device},
      {"train.checkpoint_every_s", "write latest.pt at most this often, in seconds (and at the end)",
       &t.checkpoint_every_s},
      {"train.snapshot_every_steps",
       "also keep the checkpoint of the first update at or after each multiple of this many env steps, as "
       "snapshots/steps-N.pt in the run directory, N the run's env steps then (0 = off)",
       &t.snapshot_every_steps},
      {"train.tensorboard", "also write TensorBoard scalars (events.out.tfevents.*) into the run directory",
       &t.tensorboard},
  };
}


std::string to_text(const FieldPtr& p) {
  return std::visit(
      [](auto* v) -> std::string {
        using T = std::decay_t<decltype(*v)>;
        if constexpr (std::is_same_v<T, int64_t>)
          return std::to_string(*v);
        else if constexpr (std::is_same_v<T, double>)
          return double_text(*v);
        else if constexpr (std::is_same_v<T, bool>)
          return *v ? "true" : "false";
        else
          return *v;
      },
      p);
}

FieldType type_of(const FieldPtr& p) {
  switch (p.index()) {
    case 0:
      return FieldType::kInt;
    case 1:
      return FieldType::kDouble;
    case 2:
      return FieldType::kBool;
    default:
      return FieldType::kString;
  }
}

void parse_into(const FieldPtr& p, const std::string& key, const std::string& text) {
  std::visit(
      [&](auto* v) {
        using T = std::decay_t<decltype(*v)>;
        errno = 0;
        char* end = nullptr;
        if constexpr (std::is_same_v<T, int64_t>) {
          const long long x = std::strtoll(text.c_str(), &end, 10);
          if (text.empty() || *end != '\0' || errno == ERANGE)
            throw UsageError(key + ": expected an integer, got '" + text + "'");
          *v = x;
        } else if constexpr (std::is_same_v<T, double>) {
          const double x = std::strtod(text.c_str(), &end);
          if (text.empty() || *end != '\0' || errno == ERANGE || !std::isfinite(x))
            throw UsageError(key + ": expected a number, got '" + text + "'");
          *v = x;
        } else if constexpr (std::is_same_v<T, bool>) {
          if (text == "true" || text == "1")
            *v = true;
          else if (text == "false" || text == "0")
            *v = false;
          else
            throw UsageError(key + ": expected true or false, got '" + text + "'");
        } else {
          *v = text;
        }
      },
      p);
}

bool is_env_option(const std::string& key) {
  if (key.rfind("env.", 0) != 0) return false;
  const std::string name = key.substr(4);
  for (const auto& o : envs::all_options())
    if (o.key == name) return true;
  return false;
}

}  // namespace

std::string double_text(double v) {
  // Shortest text that reads back as the same double.
  char buf[64];
  const auto res = std::to_chars(buf, buf + sizeof(buf), v);
  std::string s(buf, res.ptr);
  // TOML needs a '.' or exponent to read the value back as a float.
  if (s.find_first_of(".eEn") == std::string::npos) s += ".0";
  return s;
}

std::vector<FieldInfo> config_fields() {
  Config defaults;
  std::vector<FieldInfo> out;
  for (const auto& f : fields(defaults)) out.push_back({f.key, type_of(f.ptr), f.help, to_text(f.ptr)});
  for (const auto& o : envs::all_options()) {
    FieldType t = o.type == envs::OptionType::kDouble ? FieldType::kDouble
                  : o.type == envs::OptionType::kInt  ? FieldType::kInt
                  : o.type == envs::OptionType::kBool ? FieldType::kBool
                                                      : FieldType::kString;
    std::vector<std::string> having;
    for (const auto& spec : envs::env_specs())
      for (const auto& own : spec.options)
        if (own.key == o.key) having.push_back(spec.name);
    std::string where = having.size() == envs::env_specs().size() ? "" : " of";
    for (size_t k = 0; k < having.size() && !where.empty(); ++k) where += (k ? ", " : " ") + having[k];
    out.push_back({"env." + o.key, t, o.help + " (default: per environment" + where + ")", ""});
  }
  return out;
}

void set_field(Config& config, const std::string& key, const std::string& text) {
  if (is_env_option(key)) {
    config.env.overrides[key.substr(4)] = text;
    return;
  }
  for (const auto& f : fields(config)) {
    if (key == f.key) {
      parse_into(f.ptr, key, text);
      // The edge where a backend's former name becomes its name (validate() checks it).
      if (key == "model.gru_backend") config.model.gru_backend = canonical_gru_backend(config.model.gru_backend);
      return;
    }
  }
  std::vector<std::string> keys;
  for (const auto& f : config_fields()) keys.push_back(f.key);
  throw UsageError("unknown config key '" + key + "'" + did_you_mean(key, keys));
}

std::string get_field(const Config& config, const std::string& key) {
  if (is_env_option(key)) return envs::option_value(config.env.resolve(), key.substr(4));
  Config copy = config;
  for (const auto& f : fields(copy))
    if (key == f.key) return to_text(f.ptr);
  throw UsageError("unknown config key '" + key + "'");
}

Config load_config_file(const std::string& path, Config base) {
  std::string text;
  try {
    text = read_file(path);  // names the path and why: missing, a directory, a device
  } catch (const std::runtime_error& e) {
    throw UsageError(std::string("config file: ") + e.what());
  }
  return parse_config_text(text, path, std::move(base));
}

Config parse_config_text(const std::string& text, const std::string& path, Config base) {
  toml::table table;
  try {
    table = toml::parse(ascii_toml(text, path), path);  // never raw non-ASCII (src/io/toml_text.hpp)
  } catch (const toml::parse_error& e) {
    const auto& where = e.source().begin;
    throw UsageError("config file '" + path + "' line " + std::to_string(where.line) + ", column " +
                     std::to_string(where.column) + ": " + std::string(e.description()));
  }
  for (const auto& [section, node] : table) {
    const std::string sec(section.str());
    if (sec != "env" && sec != "model" && sec != "train")
      throw UsageError("config file '" + path + "': unknown section or key '" + sec +
                       "' (expected [env], [model], [train])");
    const auto* sub = node.as_table();
    if (!sub) throw UsageError("config file '" + path + "': '" + sec + "' must be a table");
    for (const auto& [name, value] : *sub) {
      const std::string key = sec + "." + std::string(name.str());
      std::string text;
      if (auto s = value.value_exact<std::string>())
        text = *s;
      else if (auto i = value.value_exact<int64_t>())
        text = std::to_string(*i);
      else if (auto d = value.value_exact<double>())
        text = double_text(*d);
      else if (auto b = value.value_exact<bool>())
        text = *b ? "true" : "false";
      else
        throw UsageError("config file '" + path + "': " + key + " must be a string, number or boolean");
      try {
        set_field(base, key, text);
      } catch (const UsageError& e) {
        throw UsageError("config file '" + path + "': " + e.what());
      }
    }
  }
  return base;
}

namespace {
std::string toml_value(FieldType type, const std::string& text) {
  if (type != FieldType::kString) return text;
  nlohmann::json j = text;  // JSON string escaping is valid TOML basic-string escaping
  return j.dump();
}

// The config's keys with their values: every [model] and [train] key, and
// of the env options those the chosen environment has.
std::vector<std::pair<FieldInfo, std::string>> resolved_fields(const Config& config) {
  const envs::EnvSettings env = config.env.resolve();
  std::vector<std::pair<FieldInfo, std::string>> out;
  for (const auto& f : config_fields()) {
    if (is_env_option(f.key)) {
      const auto it = env.options.find(f.key.substr(4));
      if (it != env.options.end()) out.emplace_back(f, it->second);
    } else {
      out.emplace_back(f, get_field(config, f.key));
    }
  }
  return out;
}
}  // namespace

std::string to_toml(const Config& config) {
  std::ostringstream out;
  const auto fields = resolved_fields(config);
  out << "# exac resolved configuration: every key, as the run used it.\n";
  for (const std::string sec : {"env", "model", "train"}) {
    out << (sec == "env" ? "" : "\n") << '[' << sec << "]\n";
    for (const auto& [f, value] : fields) {
      if (f.key.compare(0, sec.size() + 1, sec + ".") != 0) continue;
      out << "# " << f.help << '\n' << f.key.substr(sec.size() + 1) << " = " << toml_value(f.type, value) << '\n';
    }
  }
  return out.str();
}

std::string to_json(const Config& config) {
  nlohmann::json j = nlohmann::json::object();
  for (const auto& [f, value] : resolved_fields(config)) {
    const std::string sec = f.key.substr(0, f.key.find('.'));
    const std::string name = f.key.substr(f.key.find('.') + 1);
    j[sec][name] = value;
  }
  return j.dump();
}

Config from_json(const std::string& json_text) {
  Config c;
  const auto j = nlohmann::json::parse(json_text);
  for (const auto& [sec, obj] : j.items())
    for (const auto& [name, value] : obj.items()) set_field(c, sec + "." + name, value.get<std::string>());
  return c;
}

}  // namespace exac::io
