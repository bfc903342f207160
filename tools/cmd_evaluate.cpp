// exac evaluate: play N episodes of a checkpoint.
#include <fmt/format.h>

#include <nlohmann/json.hpp>

#include "src/deploy/deploy.hpp"
#include "src/io/config.hpp"
#include "src/rl/evaluation.hpp"
#include "src/stats/stats.hpp"
#include "tools/commands.hpp"

namespace exac::tools {

Command add_evaluate(CLI::App& app) {
  auto* cmd = app.add_subcommand("evaluate", "Evaluate a checkpoint or an exported model over N episodes");
  cmd->option_defaults()->multi_option_policy(CLI::MultiOptionPolicy::TakeLast);  // the last one wins
  struct Opts {
    std::string checkpoint, model;
    bool json = false;
    rl::EvaluationRequest request;
  };
  auto o = std::make_shared<Opts>();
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
  cmd->add_flag("--json", o->json, "print one JSON object");
  add_env_option_flags(*cmd, o->request.env_overrides);
  cmd->footer("Environment options apply on top of the checkpoint's environment (or of --env's defaults).");

  auto run = [o]() -> int {
    if (o->checkpoint.empty() && o->model.empty())
      throw io::UsageError("evaluate needs --checkpoint FILE or --model FILE");
    ProgressLine line("evaluating");
    o->request.progress = [&line](int64_t done, int64_t total) { line.update(done, total); };
    const rl::EvaluationResult r = o->model.empty() ? rl::evaluate_checkpoint(o->checkpoint, o->request)
                                                    : deploy::evaluate_export(o->model, o->request);
    const auto& x = r.rewards;
    const stats::Summary sum = stats::summarize(x);  // population std, as numpy
    const double mean = sum.mean, sd = sum.std, lo = sum.min, hi = sum.max;
    if (o->json) {
      nlohmann::json j = {
          {"env", r.env_name},
          {"episodes", x.size()},
          {"mean_reward", mean},
          {"std_reward", sd},
          {"min_reward", lo},
          {"max_reward", hi},
          {"rewards", x},
          {"greedy", !o->request.sample},
          {"seed", o->request.seed},
          {o->model.empty() ? "checkpoint" : "model", o->model.empty() ? o->checkpoint : o->model}};
      fmt::print("{}\n", j.dump());
    } else {
      fmt::print("{} over {} episodes ({}): mean reward {:.2f} +- {:.2f} (min {:.0f}, max {:.0f})\n",
                 r.env_name, x.size(), o->request.sample ? "sampled" : "greedy", mean, sd, lo, hi);
    }
    return 0;
  };
  return {cmd, run};
}

}  // namespace exac::tools
