#pragma once
// One function per subcommand; each registers its options on `app` and
// returns the action to run after parsing (its exit code).
#include <CLI/CLI.hpp>
#include <atomic>
#include <functional>
#include <map>
#include <string>

namespace exac::tools {

struct Command {
  CLI::App* app;
  std::function<int()> run;  // after parsing; returns the exit code
};

Command add_train(CLI::App& app);
Command add_evaluate(CLI::App& app);
Command add_rollout(CLI::App& app);
Command add_envs(CLI::App& app);
Command add_stats(CLI::App& app);
Command add_compare(CLI::App& app);
Command add_export(CLI::App& app);
Command add_act(CLI::App& app);
Command add_explain(CLI::App& app);
Command add_saliency(CLI::App& app);

// Installs SIGINT/SIGTERM handlers that set the returned flag.
const std::atomic<bool>& install_stop_handlers();
int stop_signal();  // the signal that set the flag (0: none)

// Adds --env.KEY for every environment option; given values land in `out`.
void add_env_option_flags(CLI::App& cmd, std::map<std::string, std::string>& out);

}  // namespace exac::tools
