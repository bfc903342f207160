#include "src/rl/checkpoint.hpp"

#include <torch/torch.h>

#include <sstream>

#include "src/io/files.hpp"

namespace exac::rl {
namespace {
std::string first_line(const std::string& s) { return s.substr(0, s.find('\n')); }

std::string shape_text(const std::vector<int64_t>& shape) {
  std::string s = "[";
  for (size_t i = 0; i < shape.size(); ++i) s += (i ? ", " : "") + std::to_string(shape[i]);
  return s + "]";
}
}  // namespace

models::ModelSpec model_spec(const io::Config& config, const envs::EnvSettings& env) {
  models::ModelSpec s;
  s.kind = io::model_kind_of(config.model);
  s.observation_size = envs::observation_size(env);
  const envs::ActionSpace space = envs::action_space(env);
  s.num_actions = space.n;
  s.continuous = space.continuous;
  s.action_low = space.low;
  s.action_high = space.high;
  s.log_std_init = config.model.log_std_init;
  s.hidden = config.model.hidden;
  s.layers = config.model.layers;
  s.activation = config.model.activation;
  s.window = config.model.window;
  s.dropout = config.model.dropout;
  s.mode = io::path_mode_of(config.model);
  s.memory = io::memory_of(config.model);
  s.critic_trains_memory = config.model.critic_trains_memory;
  const std::string forced = io::gru_backend_override();
  const std::string backend = forced.empty() ? config.model.gru_backend : forced;
  s.gru_backend = models::parse_gru_backend(io::canonical_gru_backend(backend));
  return s;
}

nlohmann::json describe_parameters(const models::ActorCriticImpl& model) {
  nlohmann::json out = nlohmann::json::array();
  for (const auto& p : model.named_parameters())
    out.push_back({{"name", p.key()}, {"shape", p.value().sizes().vec()}});
  return out;
}

nlohmann::json action_space_to_json(const models::ModelSpec& spec) {
  nlohmann::json j = {{"continuous", spec.continuous}, {"n", spec.num_actions}};
  if (spec.continuous) {
    j["low"] = spec.action_low;
    j["high"] = spec.action_high;
  }
  return j;
}

nlohmann::json normalizer_to_json(const envs::RunningNormalizer& norm) {
  return {{"mean", norm.mean()},
          {"var", norm.var()},
          {"count", norm.count()},
          {"clip", norm.clip()},
          {"epsilon", norm.epsilon()}};
}

envs::RunningNormalizer normalizer_from_json(const nlohmann::json& j) {
  const auto mean = j.at("mean").get<std::vector<double>>();
  envs::RunningNormalizer norm(static_cast<int>(mean.size()), j.at("clip").get<double>(),
                               j.at("epsilon").get<double>());
  norm.set_statistics(mean, j.at("var").get<std::vector<double>>(), j.at("count").get<double>());
  return norm;
}

LoadedCheckpoint load_checkpoint(const std::string& path) {
  LoadedCheckpoint ck;
  ck.path = path;
  const io::CheckpointBlob blob = io::decode_checkpoint(io::read_file(path), path);
  auto fail = [&](const std::string& what) {
    throw std::runtime_error("checkpoint '" + path + "': " + what);
  };
  try {
    ck.header = nlohmann::json::parse(blob.header);
    ck.config = io::from_json(ck.header.at("config").dump());
    // The backend computes, it is not part of the model: a checkpoint trained
    // with the fused kernels loads where exac was built without them (docs/gru_kernels.md).
    if (io::default_gru_backend() != "fused") ck.config.model.gru_backend = "reference";
    // Carried memory saved before model.critic_trains_memory existed trained
    // with the critic's gradient in the memory: it resumes as it began
    // (docs/memory.md, "Value scale").
    if (!ck.header.at("config").at("model").contains("critic_trains_memory") &&
        io::memory_of(ck.config.model) == models::Memory::kCarried)
      ck.config.model.critic_trains_memory = true;
    ck.config.validate();
    ck.env = ck.config.env.resolve();
    ck.normalizer = normalizer_from_json(ck.header.at("normalizer"));
  } catch (const std::exception& e) {
    fail(std::string("invalid header: ") + first_line(e.what()));
  }
  try {
    ck.model = models::make_model(model_spec(ck.config, ck.env));
  } catch (const std::exception& e) {
    fail(std::string("cannot build its model: ") + first_line(e.what()));
  }
  // Checkpoints before continuous actions record no action space: discrete.
  const nlohmann::json& model_entry = ck.header.at("model");
  if (model_entry.contains("action_space") &&
      model_entry.at("action_space") != action_space_to_json(ck.model->spec()))
    fail("its model acts in " + model_entry.at("action_space").dump() + ", but its environment " +
         ck.env.name + " takes " + action_space_to_json(ck.model->spec()).dump());
  // Architecture check: torch::load would accept another architecture silently.
  const auto saved = ck.header.at("model").at("parameters");
  const auto built = describe_parameters(*ck.model);
  for (const auto& b : built) {
    const auto it =
        std::find_if(saved.begin(), saved.end(), [&](const auto& s) { return s.at("name") == b.at("name"); });
    if (it == saved.end())
      fail("architecture mismatch: parameter '" + b.at("name").get<std::string>() +
           "' of the configured model is missing from the file");
    const auto want = b.at("shape").get<std::vector<int64_t>>();
    const auto got = it->at("shape").get<std::vector<int64_t>>();
    if (want != got)
      fail("architecture mismatch: parameter '" + b.at("name").get<std::string>() + "' is " +
           shape_text(got) + " in the file but " + shape_text(want) + " in the configured model");
  }
  if (saved.size() != built.size())
    fail("architecture mismatch: the file holds " + std::to_string(saved.size()) +
         " parameters, the configured model " + std::to_string(built.size()));
  try {
    std::istringstream in(blob.payload);
    ck.archive.load_from(in);
    torch::serialize::InputArchive model_archive;
    ck.archive.read("model", model_archive);
    ck.model->load(model_archive);
  } catch (const c10::Error& e) {
    fail("cannot load the weights: " + first_line(e.what_without_backtrace()));
  }
  try {
    const std::string mode = ck.header.at("model").value("mode", std::string());
    if (!mode.empty()) ck.model->set_mode(models::parse_path_mode(mode));
  } catch (const std::exception& e) {
    fail(std::string("invalid model mode: ") + first_line(e.what()));
  }
  for (const auto& p : ck.model->named_parameters()) {
    const auto want =
        std::find_if(built.begin(), built.end(), [&](const auto& b) { return b.at("name") == p.key(); });
    if (want == built.end() || p.value().sizes().vec() != want->at("shape").get<std::vector<int64_t>>())
      fail("architecture mismatch after loading parameter '" + p.key() + "'");
  }
  return ck;
}

}  // namespace exac::rl
