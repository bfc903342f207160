#include "src/rl/training_state.hpp"

#include <torch/torch.h>

#include <nlohmann/json.hpp>
#include <sstream>

#include "src/io/files.hpp"
#include "src/version.hpp"

namespace exac::rl {
namespace {

std::string hex_text(const std::string& bytes) {
  static const char* kDigits = "0123456789abcdef";
  std::string out;
  out.reserve(bytes.size() * 2);
  for (const unsigned char c : bytes) {
    out.push_back(kDigits[c >> 4]);
    out.push_back(kDigits[c & 15]);
  }
  return out;
}

std::string hex_bytes(const std::string& text) {
  const auto digit = [](char c) {
    if (c >= '0' && c <= '9') return c - '0';
    if (c >= 'a' && c <= 'f') return c - 'a' + 10;
    throw std::invalid_argument("an environment's saved state is not hexadecimal");
  };
  if (text.size() % 2 != 0) throw std::invalid_argument("an environment's saved state has an odd length");
  std::string out(text.size() / 2, '\0');
  for (size_t i = 0; i < out.size(); ++i)
    out[i] = static_cast<char>(digit(text[2 * i]) * 16 + digit(text[2 * i + 1]));
  return out;
}

nlohmann::json rng_to_json(const Rng::State& s) {
  return {
      {"s", std::vector<uint64_t>(s.s.begin(), s.s.end())}, {"has_spare", s.has_spare}, {"spare", s.spare}};
}

Rng::State rng_from_json(const nlohmann::json& j) {
  Rng::State s;
  const auto words = j.at("s").get<std::vector<uint64_t>>();
  if (words.size() != 4) throw std::invalid_argument("rng state must have 4 words");
  std::copy(words.begin(), words.end(), s.s.begin());
  s.has_spare = j.at("has_spare").get<bool>();
  s.spare = j.at("spare").get<double>();
  return s;
}

nlohmann::json counters_to_json(const TrainerCounters& c, const Progress& p, const LossScaler& scaler) {
  return {{"episodes", p.episodes},
          {"env_steps", p.env_steps},
          {"updates", p.updates},
          {"evals", p.evals},
          {"target_episodes", p.target_episodes},
          {"wall_s", p.wall_s},
          {"best_eval", p.best_eval},
          {"last_eval", p.last_eval},
          {"next_eval", c.evaluation.next},
          {"next_switch", c.switching.next},
          {"switches", p.switches},
          {"comparisons", p.comparisons},
          {"loss_scale", scaler.scale()},
          {"good_steps", scaler.good_steps()}};
}

nlohmann::json collector_to_json(const RolloutCollector::State& s) {
  nlohmann::json envs_json = nlohmann::json::array();
  for (const auto& e : s.envs) {
    envs_json.push_back({{"physical", e.physical},
                         {"extra", e.extra},
                         {"steps", e.steps},
                         {"episodes", e.episodes},
                         {"needs_reset", e.needs_reset},
                         {"rng", rng_to_json(e.rng)}});
    if (e.lifetime_steps != 0) envs_json.back()["lifetime_steps"] = e.lifetime_steps;  // a step clock's count
    if (!e.blob.empty()) envs_json.back()["blob"] = hex_text(e.blob);  // JSON strings must be UTF-8
  }
  nlohmann::json j = {{"window", {{"data", s.window_data}, {"mask", s.window_mask}}},
                      {"envs", envs_json},
                      {"observations", std::vector<double>(s.observations.begin(), s.observations.end())},
                      {"episode_returns", s.episode_returns},
                      {"episode_lengths", s.episode_lengths}};
  if (s.reward_scaling)
    j["reward_scaling"] = {{"return_stats", normalizer_to_json(s.return_stats)},
                           {"discounted_returns", s.discounted_returns}};
  if (!s.carried.empty())  // floats as JSON doubles: exact both ways
    j["carried"] = {{"state", s.carried}, {"fresh", s.fresh}};
  return j;
}

// The collector's state from the header (its normaliser comes from the checkpoint).
RolloutCollector::State collector_from_json(const nlohmann::json& h, const LoadedCheckpoint& ck) {
  RolloutCollector::State s;
  s.env_steps = h.at("counters").at("env_steps");
  s.normalizer = ck.normalizer;
  s.window_data = h.at("window").at("data").get<std::vector<float>>();
  s.window_mask = h.at("window").at("mask").get<std::vector<float>>();
  for (const auto& e : h.at("envs")) {
    envs::EnvState st;
    st.physical = e.at("physical").get<std::vector<double>>();
    // Checkpoints of exac 0.x before the generic env state kept CartPole's one extra value by name.
    st.extra = e.contains("extra") ? e.at("extra").get<std::vector<double>>()
                                   : std::vector<double>{e.at("frequency").get<double>()};
    st.steps = e.at("steps");
    st.episodes = e.at("episodes");
    st.needs_reset = e.at("needs_reset");
    // Absent before step-keyed regime schedules; such checkpoints cannot hold one.
    st.lifetime_steps = e.value("lifetime_steps", int64_t{0});
    st.rng = rng_from_json(e.at("rng"));
    if (e.contains("blob")) st.blob = hex_bytes(e.at("blob").get<std::string>());
    s.envs.push_back(st);
  }
  const auto obs = h.at("observations").get<std::vector<double>>();
  s.observations.assign(obs.begin(), obs.end());
  s.episode_returns = h.at("episode_returns").get<std::vector<double>>();
  s.episode_lengths = h.at("episode_lengths").get<std::vector<int64_t>>();
  if (h.contains("reward_scaling")) {
    s.reward_scaling = true;
    s.return_stats = normalizer_from_json(h.at("reward_scaling").at("return_stats"));
    s.discounted_returns = h.at("reward_scaling").at("discounted_returns").get<std::vector<double>>();
  }
  if (h.contains("carried")) {
    s.carried = h.at("carried").at("state").get<std::vector<float>>();
    s.fresh = h.at("carried").at("fresh").get<std::vector<uint8_t>>();
  }
  return s;
}

void counters_from_json(const nlohmann::json& h, TrainerCounters& t, LossScaler& scaler) {
  const auto& c = h.at("counters");
  auto& p = t.progress;
  p.episodes = c.at("episodes");
  p.updates = c.at("updates");
  p.evals = c.at("evals");
  p.target_episodes = c.at("target_episodes");
  p.best_eval = c.at("best_eval");
  p.last_eval = c.at("last_eval");
  p.switches = c.at("switches");
  p.comparisons = c.at("comparisons");
  t.evaluation.next = c.at("next_eval");
  t.switching.next = c.at("next_switch");
  t.wall_offset = c.at("wall_s");
  scaler.set_state(c.at("loss_scale"), c.at("good_steps"));
  const auto recent = h.at("recent_rewards").get<std::vector<double>>();
  t.recent.assign(recent.begin(), recent.end());
}

}  // namespace

void save_training_state(const std::string& path, const TrainingParts& parts) {
  const Learner& learner = parts.learner;
  const RolloutCollector::State collector = parts.collector.state();  // one copy: windows and env states
  nlohmann::json h = collector_to_json(collector);
  h["exac_version"] = kVersion;
  h["config"] = nlohmann::json::parse(io::to_json(parts.config));
  h["model"] = {{"kind", parts.config.model.kind},
                {"mode", models::path_mode_name(learner.model().mode())},
                {"action_space", action_space_to_json(learner.model().spec())},
                {"parameters", describe_parameters(learner.model())}};
  h["normalizer"] = normalizer_to_json(collector.normalizer);
  h["counters"] = counters_to_json(parts.counters, parts.progress, learner.loss_scaler());
  h["recent_rewards"] = std::vector<double>(parts.counters.recent.begin(), parts.counters.recent.end());
  h["sampling_rng"] = rng_to_json(parts.rng.state());

  torch::serialize::OutputArchive archive, model_archive, optimizer_archive;
  learner.model().save(model_archive);
  learner.optimizer().save(optimizer_archive);
  archive.write("model", model_archive);
  archive.write("optimizer", optimizer_archive);
  archive.write("torch_rng", at::detail::getDefaultCPUGenerator().get_state());
  archive.write("dropout_rng", learner.dropout_generator().get_state());
  const auto& gens = learner.replicas().generators();
  for (size_t k = 0; k < gens.size(); ++k)
    archive.write("dropout_rng_" + std::to_string(k + 1), gens[k].get_state());
  std::ostringstream payload;
  archive.save_to(payload);
  io::write_file_atomic(path, io::encode_checkpoint({h.dump(), payload.str()}));
}

void restore_training_state(LoadedCheckpoint& ck, Learner& learner, RolloutCollector& collector,
                            TrainerCounters& counters, Rng& rng) {
  auto fail = [&](const std::string& what) {
    throw std::runtime_error("checkpoint '" + ck.path + "': " + what);
  };
  // The order matters for an exact resume: replicas are copied (which draws
  // from the global generator) after that generator is restored.
  try {
    learner.adopt(ck.model);
    torch::serialize::InputArchive optimizer_archive;
    ck.archive.read("optimizer", optimizer_archive);
    learner.optimizer().load(optimizer_archive);
    torch::Tensor rng_state;
    ck.archive.read("torch_rng", rng_state);
    at::Generator gen = at::detail::getDefaultCPUGenerator();
    gen.set_state(rng_state);
    torch::Tensor dropout_state;
    ck.archive.read("dropout_rng", dropout_state);
    learner.dropout_generator().set_state(dropout_state);
    learner.model().set_generator(learner.dropout_generator());
    learner.rebuild_replicas();  // from the loaded weights and mode
    auto& gens = learner.replicas().generators();
    for (size_t k = 0; k < gens.size(); ++k) {
      torch::Tensor state;
      ck.archive.read("dropout_rng_" + std::to_string(k + 1), state);
      gens[k].set_state(state);
    }
  } catch (const c10::Error& e) {
    fail(std::string("cannot restore the optimizer: ") + e.what_without_backtrace());
  }
  try {
    const auto& h = ck.header;
    counters_from_json(h, counters, learner.loss_scaler());
    rng.set_state(rng_from_json(h.at("sampling_rng")));
    collector.set_state(collector_from_json(h, ck));
  } catch (const nlohmann::json::exception& e) {
    fail(std::string("invalid training state: ") + e.what());
  } catch (const std::invalid_argument& e) {
    fail(std::string("invalid training state: ") + e.what());
  }
}

}  // namespace exac::rl
