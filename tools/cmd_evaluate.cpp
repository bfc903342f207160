// exac evaluate: play N episodes of a checkpoint.
#include <fmt/format.h>

#include <nlohmann/json.hpp>

#include "src/rl/trainer.hpp"
#include "src/stats/stats.hpp"
#include "tools/commands.hpp"

namespace exac::tools {

Command add_evaluate(CLI::App& app) {
  auto* cmd = app.add_subcommand("evaluate", "Evaluate a checkpoint over N episodes");
  cmd->option_defaults()->multi_option_policy(CLI::MultiOptionPolicy::TakeLast);  // the last one wins
  struct Opts {
    std::string checkpoint;
    bool json = false;
    rl::EvaluationRequest request;
  };
  auto o = std::make_shared<Opts>();
  cmd->add_option("--checkpoint", o->checkpoint, "checkpoint file (latest.pt or best.pt of a run)")
      ->required();
  cmd->add_option("--episodes", o->request.episodes, "episodes to play")->capture_default_str();
  cmd->add_option("--env", o->request.env_name,
                  "evaluate on another environment with the same observation space (default: the "
                  "checkpoint's own)");
  cmd->add_option("--seed", o->request.seed, "episode i is seeded seed + i")->capture_default_str();
  cmd->add_flag("--sample", o->request.sample, "sample actions from the policy instead of the greedy argmax");
  cmd->add_flag("--json", o->json, "print one JSON object");
  add_env_option_flags(*cmd, o->request.env_overrides);
  cmd->footer("Environment options apply on top of the checkpoint's environment (or of --env's defaults).");

  auto run = [o]() -> int {
    const rl::EvaluationResult r = rl::evaluate_checkpoint(o->checkpoint, o->request);
    const auto& x = r.rewards;
    const stats::Summary sum = stats::summarize(x);  // population std, as numpy
    const double mean = sum.mean, sd = sum.std, lo = sum.min, hi = sum.max;
    if (o->json) {
      nlohmann::json j = {{"env", r.env_name},
                          {"episodes", x.size()},
                          {"mean_reward", mean},
                          {"std_reward", sd},
                          {"min_reward", lo},
                          {"max_reward", hi},
                          {"rewards", x},
                          {"greedy", !o->request.sample},
                          {"seed", o->request.seed},
                          {"checkpoint", o->checkpoint}};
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
