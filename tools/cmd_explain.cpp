// exac explain and exac saliency: why a saved agent acts as it does.
#include <fmt/format.h>

#include <chrono>
#include <cmath>
#include <nlohmann/json.hpp>

#include "src/explain/report.hpp"
#include "src/io/config.hpp"
#include "tools/commands.hpp"

namespace exac::tools {
namespace {

void add_record_options(CLI::App& cmd, explain::RecordOptions& r) {
  cmd.add_option("--episodes", r.episodes, "greedy episodes to play and record")->capture_default_str();
  add_seed_option(cmd, r.seed, "episode i is seeded seed + i (unseen in training and evaluation)");
  cmd.add_option("--ig-steps", r.ig_steps, "integrated gradients: steps from the zero baseline")
      ->capture_default_str();
  cmd.add_option("--check-samples", r.check_samples, "sanity checks: evenly spaced recorded steps they run on")
      ->capture_default_str();
  cmd.add_option("--horizon", r.horizon,
                 fmt::format("carried memory: the last K observations saliency reaches through the carried "
                             "state (default {}); a window model's explanation covers its window",
                             explain::RecordOptions::kDefaultHorizon))
      ->check(CLI::Range(int64_t{1}, int64_t{4096}));
  cmd.add_option("--action-value", r.action_value,
                 "continuous actions: the action value (0, 1, ...) whose mean the policy's saliency and the "
                 "deletion check explain (default 0; docs/continuous.md)")
      ->check(CLI::NonNegativeNumber);
}

// exac saliency --checks, as text: the last randomisation stage and the deletion areas.
void print_checks(const explain::Recording& r) {
  const auto& c = r.checks;
  fmt::print("checks on {} steps:\n", c.rows.size());
  if (!c.randomisation.empty()) {
    const auto& last = c.randomisation.back();
    const double rho = std::isnan(last.grad_policy.rho) ? last.ig_policy.rho : last.grad_policy.rho;
    const double rho_value = std::isnan(last.grad_value.rho) ? last.ig_value.rho : last.grad_value.rho;
    fmt::print("  model randomisation (every layer re-drawn): rank correlation with the trained map {:.2f} "
               "(policy), {:.2f} (value); near 0 is what a faithful method gives\n",
               rho, rho_value);
  }
  for (const auto& d : c.deletion)
    fmt::print("  deletion by {:<21} {} at k = 1: {:5.1f}%, area {:.3f}\n", d.ranking + ":",
               r.continuous ? "action moved by over a tenth of its range" : "greedy action changed",
               100.0 * d.flips[0], d.flip_area);
}

}  // namespace

Command add_explain(CLI::App& app) {
  auto* cmd = app.add_subcommand(
      "explain", "Explain a checkpoint: saliency, attention, hidden states, PCA, t-SNE, clusters -> report.html");
  cmd->option_defaults()->multi_option_policy(CLI::MultiOptionPolicy::TakeLast);
  auto o = std::make_shared<explain::ExplainOptions>();
  auto checkpoint = std::make_shared<std::string>();
  cmd->add_option("--checkpoint", *checkpoint, "checkpoint file (latest.pt or best.pt of a run, or weights/...)")
      ->required();
  cmd->add_option("--out", o->out, "output directory (created; its files are replaced)")->required();
  add_record_options(*cmd, o->record);
  cmd->add_flag("!--no-checks", o->record.checks,
                "skip the sanity checks (model randomisation, deletion, agreement between methods)");
  cmd->add_option("--clusters", o->clusters, "k of k-means")->capture_default_str();
  cmd->add_option("--perplexity", o->perplexity, "t-SNE perplexity")->capture_default_str();
  cmd->add_option("--tsne-method", o->tsne_method,
                  fmt::format("exact | barnes_hut | auto (exact up to {} steps)", explain::tsne_exact_max()))
      ->capture_default_str();
  cmd->add_option("--tsne-iterations", o->tsne_iterations, "t-SNE iterations (250 of early exaggeration)")
      ->capture_default_str();
  cmd->add_option("--analysis-seed", o->seed, "seed of k-means++")->capture_default_str();
  cmd->footer(
      "Writes steps.csv (every step: observation, ground-truth state, action, probabilities, value, attention,\n"
      "saliency, hidden units), saliency/pca/hidden_pca/probes/clusters/checks_* as .json, .csv and .md, one PNG\n"
      "per figure beside its data and gnuplot script, explain.json, and report.html (opens offline). Without\n"
      "gnuplot the data and scripts are written and the command says how to render them. The sanity checks\n"
      "(model randomisation, deletion, agreement; docs/explanation_checks.md) run on --check-samples steps.\n"
      "Time grows with --episodes (steps): about 19 s for 10 episodes of a 500-step model4 agent on 2 cores.");
  auto run = [o, checkpoint]() -> int {
    const auto start = std::chrono::steady_clock::now();
    StageProgress bars;
    o->record.progress = [&bars](const std::string& stage, int64_t done, int64_t total, double work) {
      bars.update(stage, done, total, work);
    };
    // Stage lines and bars go to stderr; stdout keeps the readings and the report's path.
    const auto r = explain::explain(*checkpoint, *o, [start, &bars](const std::string& line) {
      bars.end();
      const double s = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
      fmt::print(stderr, "explain: [{:5.1f} s] {}\n", s, line);
      std::fflush(stderr);
    });
    bars.end();
    for (const auto& reading : r.readings) fmt::print("  {}\n", reading);
    if (!r.render_hint.empty()) fmt::print(stderr, "exac: {}\n", r.render_hint);
    fmt::print("report: {} ({} files in {:.1f} s)\n", r.report, r.written.size(), r.seconds);
    return 0;
  };
  return {cmd, run};
}

Command add_saliency(CLI::App& app) {
  auto* cmd = app.add_subcommand("saliency", "Per-variable importance of a checkpoint's decisions (eq. 25)");
  cmd->option_defaults()->multi_option_policy(CLI::MultiOptionPolicy::TakeLast);
  struct Opts {
    std::string checkpoint, method = "grad", target = "policy";
    bool json = false;
    explain::RecordOptions record;
  };
  auto o = std::make_shared<Opts>();
  cmd->add_option("--checkpoint", o->checkpoint, "checkpoint file")->required();
  cmd->add_option("--method", o->method, "grad (|gradient|) | ig (integrated gradients)")
      ->check(CLI::IsMember({"grad", "ig"}))
      ->capture_default_str();
  cmd->add_option("--target", o->target, "policy (the chosen action's log-probability) | value")
      ->check(CLI::IsMember({"policy", "value"}))
      ->capture_default_str();
  add_record_options(*cmd, o->record);
  cmd->add_flag("--json", o->json, "print {\"variables\", \"importance\", \"method\", \"target\", ...}");
  cmd->add_flag("--checks", o->record.checks,
                "also run the sanity checks of the method (model randomisation, deletion against random "
                "inputs); --json then has a \"checks\" object");
  cmd->footer(
      "Importance: |saliency| with respect to the normalised window, summed over window steps, averaged over\n"
      "every recorded step and normalised to sum to 1.");
  auto run = [o]() -> int {
    o->record.gradients = o->method == "grad";
    o->record.integrated = o->method == "ig";
    StageProgress bars;
    o->record.progress = [&bars](const std::string& stage, int64_t done, int64_t total, double work) {
      bars.update(stage, done, total, work);
    };
    const auto r = explain::record(o->checkpoint, o->record);
    bars.end();
    const auto& s = o->method == "grad" ? (o->target == "policy" ? r.grad_policy : r.grad_value)
                                        : (o->target == "policy" ? r.ig_policy : r.ig_value);
    const auto imp = explain::importance(s, r.steps, r.window, r.features);
    if (o->json) {
      nlohmann::json j{{"variables", r.variables},
                       {"importance", imp},
                       {"policy_target", explain::policy_target(r)},
                       {"method", o->method},
                       {"target", o->target},
                       {"episodes", o->record.episodes},
                       {"steps", r.steps},
                       {"checkpoint", o->checkpoint}};
      if (o->record.checks) j["checks"] = explain::checks_json(r);
      if (r.window > 1) j["lag"] = explain::lag_json(r, s);
      fmt::print("{}\n", j.dump());
      return 0;
    }
    fmt::print("{} saliency of {} ({} over {} steps of {} episodes):\n",
               o->method == "grad" ? "gradient" : "integrated-gradients",
               o->target == "policy" ? explain::policy_target(r) : "the value",
               models::model_kind_name(r.model_kind), r.steps, o->record.episodes);
    for (size_t j = 0; j < imp.size(); ++j)
      fmt::print("  {:<24} {:6.1f}%  {}\n", r.variables[j], 100.0 * imp[j],
                 std::string(static_cast<size_t>(std::lround(40.0 * imp[j])), '#'));
    if (r.window > 1) {
      const auto lag = explain::lag_profile(s, r.steps, r.window, r.features);
      fmt::print("looking back: half of the saliency lies {}, 90% {} ({} {})\n",
                 explain::newest_span(lag.median), explain::newest_span(lag.p90),
                 r.state_size > 0 ? "through the carried state, horizon" : "window of", r.window);
    }
    if (o->record.checks) print_checks(r);
    return 0;
  };
  return {cmd, run};
}

}  // namespace exac::tools
