// exac evaluate: play N episodes of a checkpoint.
#include <fmt/format.h>

#include <nlohmann/json.hpp>

#include <cmath>
#include <string>

#include "src/deploy/deploy.hpp"
#include "src/io/config.hpp"
#include "src/rl/evaluation.hpp"
#include "src/stats/stats.hpp"
#include "tools/commands.hpp"
#include "tools/stats_output.hpp"

namespace exac::tools {

namespace {

struct EvaluateOpts {
  std::string checkpoint, model;
  bool json = false;
  rl::EvaluationRequest request;
};

nlohmann::json monte_carlo_json(const rl::MonteCarloFit& m) {
  return {{"tolerance", m.tolerance},
          {"horizon", m.horizon},
          {"steps", m.steps},
          {"episodes", m.episodes},
          {"terminated_episodes", m.terminated_episodes},
          {"mean_value", json_number(m.mean_value)},
          {"mean_return", json_number(m.mean_return)},
          {"std_return", json_number(m.std_return)},
          {"r_squared", json_number(m.r_squared)},
          {"explained_variance", json_number(m.explained_variance)},
          {"correlation", json_number(m.correlation)},
          {"rmse", json_number(m.rmse)},
          {"constant_rmse", json_number(m.constant_rmse)},
          {"mean_abs_error", json_number(m.mean_abs_error)},
          {"constant_mean_abs_error", json_number(m.constant_mean_abs_error)}};
}

// The Monte-Carlo line of --values: which steps count, then the critic against the constant predictor.
std::string monte_carlo_text(const rl::MonteCarloFit& m, double gamma) {
  const std::string which =
      gamma < 1.0 ? fmt::format("of the truncated, the steps at least {} before the end", m.horizon)
                  : std::string("no truncated one, gamma being 1");
  if (m.steps == 0 && gamma < 1.0)
    return fmt::format(
        "critic on Monte-Carlo returns: no step counts (no episode terminated, and none was truncated {} or "
        "more steps in; a longer --env.max_episode_steps gives it some)",
        m.horizon);
  if (m.steps == 0)
    return "critic on Monte-Carlo returns: no step counts (no episode terminated; with gamma 1 a truncated "
           "episode never counts)";
  const std::string fit =
      std::isfinite(m.r_squared)
          ? fmt::format(
                "R^2 {:.3f} against the constant predictor (RMSE {:.3g} against {:.3g}), explained "
                "variance {:.3f}, correlation {:.3f}",
                m.r_squared, m.rmse, m.constant_rmse, m.explained_variance, m.correlation)
          : std::string("R^2 n/a (every return is the same)");
  return fmt::format(
      "critic on Monte-Carlo returns (nothing bootstrapped) over {} steps of {} episodes "
      "({} terminated; {}): {}; return {:.2f} +- {:.2f}, value {:.2f}",
      m.steps, m.episodes, m.terminated_episodes, which, fit, m.mean_return, m.std_return, m.mean_value);
}

// exac evaluate's work once its flags are parsed (o.request gets the progress line).
int run_evaluate(EvaluateOpts& o) {
  if (o.checkpoint.empty() && o.model.empty())
    throw io::UsageError("evaluate needs --checkpoint FILE or --model FILE");
  if (o.request.values && !o.model.empty())
    throw io::UsageError(
        "--values needs --checkpoint: an export does not keep the reward scale its critic learnt in");
  ProgressLine line("evaluating");
  o.request.progress = [&line](int64_t done, int64_t total, double work) { line.update(done, total, work); };
  const rl::EvaluationResult r = o.model.empty() ? rl::evaluate_checkpoint(o.checkpoint, o.request)
                                                  : deploy::evaluate_export(o.model, o.request);
  const auto& x = r.rewards;
  const stats::Summary sum = stats::summarize(x);  // population std, as numpy
  const double mean = sum.mean, sd = sum.std, lo = sum.min, hi = sum.max;
  if (o.json) {
    nlohmann::json j = {
        {"env", r.env_name},
        {"episodes", x.size()},
        {"mean_reward", mean},
        {"std_reward", sd},
        {"min_reward", lo},
        {"max_reward", hi},
        {"rewards", x},
        {"greedy", !o.request.sample},
        {"seed", o.request.seed},
        {o.model.empty() ? "checkpoint" : "model", o.model.empty() ? o.checkpoint : o.model}};
    if (r.value) {
      const auto& v = *r.value;
      j["value"] = {{"steps", v.steps},
                    {"gamma", r.gamma},
                    {"value_scale", r.value_scale},
                    {"mean_value", v.mean_value},
                    {"mean_return", v.mean_return},
                    {"std_value", v.std_value},
                    {"std_return", v.std_return},
                    {"explained_variance", json_number(v.explained_variance)},
                    {"correlation", json_number(v.correlation)},
                    {"mean_abs_error", v.mean_abs_error}};
      if (r.monte_carlo) j["value"]["monte_carlo"] = monte_carlo_json(*r.monte_carlo);
    }
    fmt::print("{}\n", j.dump());
  } else {
    fmt::print("{} over {} episodes ({}): mean reward {:.2f} +- {:.2f} (min {:.4g}, max {:.4g})\n",
               r.env_name, x.size(), o.request.sample ? "sampled" : "greedy", mean, sd, lo, hi);
    if (r.value) {
      const auto& v = *r.value;
      const std::string fit = std::isfinite(v.explained_variance)
                                  ? fmt::format("explained variance {:.3f}, correlation {:.3f}",
                                                v.explained_variance, v.correlation)
                                  : std::string("explained variance n/a (every return is the same)");
      fmt::print(
          "critic over {} steps: {}; value {:.2f} +- {:.2f} against discounted return {:.2f} +- {:.2f} "
          "(gamma {}), mean |error| {:.2f}\n",
          v.steps, fit, v.mean_value, v.std_value, v.mean_return, v.std_return, r.gamma, v.mean_abs_error);
      if (r.monte_carlo) fmt::print("{}\n", monte_carlo_text(*r.monte_carlo, r.gamma));
    }
  }
  return 0;
}

}  // namespace

Command add_evaluate(CLI::App& app) {
  auto* cmd = app.add_subcommand("evaluate", "Evaluate a checkpoint or an exported model over N episodes");
  cmd->option_defaults()->multi_option_policy(CLI::MultiOptionPolicy::TakeLast);  // the last one wins
  auto o = std::make_shared<EvaluateOpts>();
  auto* checkpoint =
      cmd->add_option("--checkpoint", o->checkpoint, "checkpoint file (latest.pt or best.pt of a run)");
  cmd->add_option("--model", o->model, "a TorchScript export (exac export) instead of a checkpoint")
      ->excludes(checkpoint);
  cmd->add_option("--episodes", o->request.episodes, "episodes to play")->capture_default_str();
  cmd->add_option("--env", o->request.env_name,
                  "evaluate on another environment with the same observation space (default: the "
                  "checkpoint's own)");
  add_seed_option(*cmd, o->request.seed, "episode i is seeded seed + i");
  cmd->add_flag("--sample", o->request.sample, "sample actions from the policy instead of the greedy argmax");
  cmd->add_flag("--values", o->request.values,
                "also report how well the critic's values track the discounted returns of these episodes "
                "(explained variance), and the Monte-Carlo returns alone against the constant predictor "
                "(R^2; --checkpoint only)");
  cmd->add_flag("--json", o->json, "print one JSON object");
  add_env_option_flags(*cmd, o->request.env_overrides);
  cmd->footer("Environment options apply on top of the checkpoint's environment (or of --env's defaults).");

  return {cmd, [o]() { return run_evaluate(*o); }};
}

}  // namespace exac::tools
