#include "src/explain/report.hpp"

#include <fmt/format.h>
#include <unistd.h>

#include <algorithm>
#include <chrono>
#include <filesystem>
#include <future>
#include <numeric>

#include "src/explain/report_parts.hpp"
#include "src/io/config.hpp"
#include "src/io/figures.hpp"
#include "src/io/files.hpp"
#include "src/version.hpp"

namespace exac::explain {
namespace {

using nlohmann::json;

void validate(const ExplainOptions& o) {
  if (o.out.empty()) throw io::UsageError("--out DIR is required");
  if (o.clusters < 1) throw io::UsageError("--clusters must be >= 1, got " + std::to_string(o.clusters));
  if (!(o.perplexity > 0)) throw io::UsageError("--perplexity must be > 0");
  if (o.tsne_method != "auto" && o.tsne_method != "exact" && o.tsne_method != "barnes_hut")
    throw io::UsageError("--tsne-method must be auto, exact or barnes_hut, got '" + o.tsne_method + "'");
  if (o.tsne_iterations < 250)
    throw io::UsageError("--tsne-iterations must be >= 250, got " + std::to_string(o.tsne_iterations));
  validate(o.record);  // before any progress line
}

// --out must be new, empty, or an earlier explain output (replaced whole at
// the end): never a folder of other files, which stale figures would mix with.
void check_out_dir(const std::string& out) {
  namespace fs = std::filesystem;
  std::error_code ec;
  if (!fs::exists(out, ec)) return;
  if (!fs::is_directory(out, ec)) throw io::UsageError("--out '" + out + "' exists and is not a directory");
  if (fs::is_empty(out, ec)) return;
  bool earlier = false;
  try {
    const json j = json::parse(io::read_file(out + "/explain.json"));
    earlier = j.contains("readings") && j.contains("exac_version") && j.contains("files");
  } catch (const std::exception&) {
  }
  if (!earlier)
    throw io::UsageError("--out '" + out +
                         "' is not empty and holds no earlier exac explain output; choose a new or "
                         "empty directory");
}

// The opening sentence: which agent played which episodes.
std::string episodes_reading(const std::string& checkpoint, const Recording& r) {
  const auto& rw = r.episode_rewards;
  return fmt::format(
      "The {} agent ({}{}) played {} greedy episodes of {} on unseen seeds: mean reward {:.4g} (min {:.4g}, "
      "max {:.4g}), {} steps recorded.",
      models::model_kind_name(r.model_kind),
      models::has_path_modes(r.model_kind) ? fmt::format("mode {}, ", models::path_mode_name(r.mode)) : "",
      checkpoint, rw.size(), r.env_name, std::accumulate(rw.begin(), rw.end(), 0.0) / rw.size(),
      *std::min_element(rw.begin(), rw.end()), *std::max_element(rw.begin(), rw.end()), r.steps);
}

ExplainResult write_report(const std::string& checkpoint, const ExplainOptions& o, const Recording& r,
                           const std::string& stage, std::chrono::steady_clock::time_point start,
                           std::future<Tsne>& tsne_job, const std::function<void(const std::string&)>& progress);
ExplainResult explain_into(const std::string& checkpoint, const ExplainOptions& o, const std::string& stage,
                           const std::string& target, std::chrono::steady_clock::time_point start,
                           const std::function<void(const std::string&)>& progress);

std::string tsne_name(const ExplainOptions& o, int64_t steps) {
  TsneOptions t;
  t.method = o.tsne_method;
  return tsne_method(steps, t) == "barnes_hut" ? "Barnes-Hut" : "exact";
}

}  // namespace

int tsne_exact_max() { return TsneOptions{}.exact_max; }

ExplainResult explain(const std::string& checkpoint, const ExplainOptions& o,
                      const std::function<void(const std::string&)>& progress) {
  const auto start = std::chrono::steady_clock::now();
  validate(o);
  check_out_dir(o.out);
  // Everything is written into a staging folder beside --out, which then
  // replaces --out whole: an earlier report never keeps stale files. It is
  // made before any work, so that an --out that cannot be written is named
  // at once (its parent missing, not a directory, not writable).
  std::string target = o.out;
  while (target.size() > 1 && target.back() == '/') target.pop_back();
  const std::string stage = target + ".partial." + std::to_string(::getpid());
  std::error_code ec;
  std::filesystem::remove_all(stage, ec);
  std::filesystem::create_directories(stage, ec);
  if (ec) throw std::runtime_error("cannot write --out '" + o.out + "': " + ec.message());
  try {
    return explain_into(checkpoint, o, stage, target, start, progress);
  } catch (...) {
    std::filesystem::remove_all(stage, ec);
    throw;
  }
}

namespace {
ExplainResult explain_into(const std::string& checkpoint, const ExplainOptions& o, const std::string& stage,
                           const std::string& target, std::chrono::steady_clock::time_point start,
                           const std::function<void(const std::string&)>& progress) {
  RecordOptions ro = o.record;
  // The first stage line waits for the first played step, so that a
  // checkpoint that does not load fails with its one error line alone.
  ro.progress = [&, announced = false](const std::string& what, int64_t done, int64_t total, double work) mutable {
    if (!announced)
      progress(fmt::format("recording {} greedy episodes of {} (seeds {}-{}) with saliency", o.record.episodes,
                           checkpoint, o.record.seed, o.record.seed + o.record.episodes - 1));
    announced = true;
    if (o.record.progress) o.record.progress(what, done, total, work);
  };
  // The t-SNE of the states needs only the played steps: it runs beside the
  // saliency and the checks, which need the model (docs/gru_kernels.md,
  // "exac explain's time").
  std::future<Tsne> tsne_job;
  ro.played = [&](const Recording& played) {
    if (played.steps < std::max<int64_t>(10, o.clusters)) return;  // refused below
    progress(fmt::format("t-SNE of {} states ({}), beside the saliency", played.steps, tsne_name(o, played.steps)));
    tsne_job = std::async(std::launch::async, [states = matrix(played.raw, played.steps, played.features), &o] {
      return states_tsne(states, o);
    });
  };
  const Recording r = record(checkpoint, ro);
  if (r.steps < o.clusters)
    throw io::UsageError(fmt::format("--clusters {} needs at least {} recorded steps, {} were recorded; lower "
                                     "--clusters or play more --episodes",
                                     o.clusters, o.clusters, r.steps));
  if (r.steps < 10)
    throw io::UsageError(fmt::format("only {} steps were recorded (at least 10 are needed); play more --episodes",
                                     r.steps));
  ExplainResult result = write_report(checkpoint, o, r, stage, start, tsne_job, progress);
  io::replace_directory(stage, target);
  return result;
}

ExplainResult write_report(const std::string& checkpoint, const ExplainOptions& o, const Recording& r,
                           const std::string& stage, std::chrono::steady_clock::time_point start,
                           std::future<Tsne>& tsne_job, const std::function<void(const std::string&)>& progress) {
  Output out(stage);

  progress("writing steps.csv");
  out.write("steps.csv", steps_csv(r));
  Section episodes{"episodes", "", episodes_reading(checkpoint, r), {}, "", {}};
  progress("saliency tables and figures");
  Section saliency = saliency_section(r, o, out);
  progress("attention");
  Section attention = attention_section(r, out);
  progress("PCA of states and of hidden states");
  const StatesPca states{matrix(r.raw, r.steps, r.features),
                         pca(matrix(r.raw, r.steps, r.features), 0, true)};
  Section pca_states = pca_section(r, states, out);
  Section hidden = hidden_section(r, states, out);
  Tsne tsne;
  if (tsne_job.valid()) {
    progress("t-SNE: waiting for it");
    tsne = tsne_job.get();
  } else {
    progress(fmt::format("t-SNE of {} states ({})", r.steps, tsne_name(o, r.steps)));
    tsne = states_tsne(states.states, o);
  }
  progress("k-means clusters");
  Section clusters = clusters_section(r, states, o, tsne, out);
  Section learning = learning_section(checkpoint, out);
  progress("sanity checks of the explanations");
  Section checks = checks_section(r, out);
  // Page order; readings and explain.json list them in the same order.
  const std::vector<Section> sections = {episodes,   learning, saliency, attention,
                                         pca_states, hidden,   clusters, checks};

  std::vector<std::string> scripts;
  for (const auto& s : sections)
    for (const auto& fig : s.figures) scripts.push_back(fig.name + ".gp");
  progress(fmt::format("rendering {} figures", scripts.size()));
  ExplainResult result;
  result.unrendered = io::render_figures(stage, scripts);
  if (!result.unrendered.empty()) result.render_hint = io::render_hint(o.out, result.unrendered);
  for (const auto& script : scripts)
    if (std::find(result.unrendered.begin(), result.unrendered.end(), script) == result.unrendered.end())
      out.written.push_back(script.substr(0, script.size() - 3) + ".png");

  out.write("report.html", report_page({checkpoint, models::model_kind_name(r.model_kind),
                                        models::path_mode_name(r.mode), r.env_name},
                                       sections, result.unrendered));
  json readings = json::object();
  for (const auto& s : sections)
    if (!s.key.empty()) {
      result.readings.push_back(s.reading);
      readings[s.key] = s.reading;
    }
  result.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  const auto& rw = r.episode_rewards;
  const json summary = {{"checkpoint", checkpoint},
                        {"model", models::model_kind_name(r.model_kind)},
                        {"mode", models::path_mode_name(r.mode)},
                        {"env", r.env_name},
                        {"episodes", rw.size()},
                        {"steps", r.steps},
                        {"value_scale", r.value_scale},
                        {"mean_reward", std::accumulate(rw.begin(), rw.end(), 0.0) / rw.size()},
                        {"episode_seed", o.record.seed},
                        {"seconds", result.seconds},
                        {"files", out.written},
                        {"unrendered", result.unrendered},
                        {"readings", readings},
                        {"checks", checks_json(r)},
                        {"exac_version", kVersion}};
  out.write("explain.json", summary.dump(1) + "\n");
  result.written = out.written;
  result.report = o.out + "/report.html";
  return result;
}
}  // namespace

}  // namespace exac::explain
