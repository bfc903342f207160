// exac stats: the paper's Table 5 statistics for two evaluation files.
#include <fmt/format.h>

#include <cmath>
#include <nlohmann/json.hpp>

#include "src/io/config.hpp"
#include "src/stats/stats.hpp"
#include "tools/commands.hpp"
#include "tools/stats_output.hpp"

namespace exac::tools {

Command add_stats(CLI::App& app) {
  auto* cmd = app.add_subcommand(
      "stats", "Compare two evaluations (exac evaluate --json) with the paper's Table 5 statistics");
  cmd->option_defaults()->multi_option_policy(CLI::MultiOptionPolicy::TakeLast);
  struct Opts {
    std::string a, b;
    bool json = false;
  };
  auto o = std::make_shared<Opts>();
  // Checked in run(): CLI11's own message would be "A is required".
  cmd->add_option("A", o->a, "first evaluation JSON (e.g. model4)");
  cmd->add_option("B", o->b, "second evaluation JSON (e.g. the baseline)");
  cmd->add_flag("--json", o->json, "print one JSON object");
  cmd->footer(
      "Definitions follow scipy.stats defaults: population std; biased skewness and Fisher (excess) "
      "kurtosis; Welch's t-test, two-sided; Mann-Whitney U of A, two-sided, normal approximation with tie "
      "and continuity correction. Mean difference = mean(A) - mean(B); relative improvement = 100 * "
      "difference / |mean(B)|; variance ratio = var(A) / var(B) with sample variances.");
  auto run = [o]() -> int {
    if (o->a.empty() || o->b.empty())
      throw io::UsageError(std::string("stats needs two evaluation files, got ") + (o->a.empty() ? "none" : "one") +
                           " (exac stats A.json B.json; make them with exac evaluate --json)");
    const auto c = stats::compare(read_rewards(o->a), read_rewards(o->b));
    if (o->json) {
      nlohmann::json j = comparison_json(c);
      j["a"] = summary_json(c.a);
      j["b"] = summary_json(c.b);
      fmt::print("{}\n", j.dump());
      return 0;
    }
    fmt::print("| statistic | A | B |\n| --- | --- | --- |\n");
    fmt::print("| episodes | {} | {} |\n", c.a.n, c.b.n);
    fmt::print("| max reward | {} | {} |\n", num(c.a.max), num(c.b.max));
    fmt::print("| mean reward | {} | {} |\n", num(c.a.mean), num(c.b.mean));
    fmt::print("| std | {} | {} |\n", num(c.a.std), num(c.b.std));
    fmt::print("| skewness | {} | {} |\n", num(c.a.skewness), num(c.b.skewness));
    fmt::print("| kurtosis | {} | {} |\n", num(c.a.kurtosis), num(c.b.kurtosis));
    fmt::print("\n| comparison (A against B) | value |\n| --- | --- |\n");
    fmt::print("| mean difference | {} |\n", num(c.mean_difference));
    fmt::print("| relative improvement (%) | {} |\n", num(c.relative_improvement_pct));
    fmt::print("| variance ratio | {} |\n", num(c.variance_ratio));
    fmt::print("| Welch's t | {} (p = {}) |\n", num(c.welch_t.statistic), num(c.welch_t.p_value));
    fmt::print("| Mann-Whitney U | {} (p = {}) |\n", num(c.mann_whitney.statistic),
               num(c.mann_whitney.p_value));
    return 0;
  };
  return {cmd, run};
}

}  // namespace exac::tools
