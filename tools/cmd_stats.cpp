// exac stats: the paper's Table 5 statistics for two evaluation files.
#include <fmt/format.h>

#include <cmath>
#include <nlohmann/json.hpp>
#include <optional>

#include "src/common/rng.hpp"
#include "src/io/config.hpp"
#include "src/io/files.hpp"
#include "src/stats/stats.hpp"
#include "tools/commands.hpp"
#include "tools/stats_output.hpp"

namespace exac::tools {

namespace {

struct PairedResult {
  double mean_difference = 0;
  stats::Interval ci;
  stats::TestResult t, permutation;
};

// A and B as pairs; throws io::UsageError when their episodes are not paired.
PairedResult paired_result(const std::string& path_a, const std::vector<double>& a, const std::string& path_b,
                           const std::vector<double>& b, int64_t permutations, Rng& rng) {
  if (a.size() != b.size())
    throw io::UsageError(fmt::format("--paired needs as many episodes in A as in B, got {} ({}) and {} ({})",
                                     a.size(), path_a, b.size(), path_b));
  // exac evaluate --json records the first episode's seed: pairs share it.
  const auto seed_of = [](const std::string& path) {
    const auto j = nlohmann::json::parse(io::read_file(path));
    return j.contains("seed") && j["seed"].is_number_unsigned() ? j["seed"].get<uint64_t>() : uint64_t{0};
  };
  const uint64_t sa = seed_of(path_a), sb = seed_of(path_b);
  if (sa != sb)
    throw io::UsageError(
        fmt::format("--paired needs both evaluations played from the same seed, got {} ({}) "
                    "and {} ({})",
                    sa, path_a, sb, path_b));
  std::vector<double> d(a.size());
  for (size_t i = 0; i < a.size(); ++i) d[i] = a[i] - b[i];
  return {stats::mean(d), stats::t_mean_ci95(d), stats::paired_t_test(a, b),
          stats::paired_permutation_test(a, b, permutations, rng)};
}

nlohmann::json paired_json(const PairedResult& p) {
  return {{"mean_difference", json_number(p.mean_difference)},
          {"mean_difference_ci95", {json_number(p.ci.low), json_number(p.ci.high)}},
          {"t_test", test_json(p.t)},
          {"permutation_test", test_json(p.permutation)}};
}

}  // namespace

Command add_stats(CLI::App& app) {
  auto* cmd = app.add_subcommand(
      "stats", "Compare two evaluations (exac evaluate --json) with the paper's Table 5 statistics");
  cmd->option_defaults()->multi_option_policy(CLI::MultiOptionPolicy::TakeLast);
  struct Opts {
    std::string a, b;
    bool json = false, paired = false;
    int64_t bootstrap = 10000, permutations = 10000;
    uint64_t seed = 0;
  };
  auto o = std::make_shared<Opts>();
  // Checked in run(): CLI11's own message would be "A is required".
  cmd->add_option("A", o->a, "first evaluation JSON (e.g. model4)");
  cmd->add_option("B", o->b, "second evaluation JSON (e.g. the baseline)");
  cmd->add_flag("--json", o->json, "print one JSON object");
  cmd->add_flag("--paired", o->paired,
                "also test A and B as pairs: episode i of each was played from the same seed (both "
                "evaluated with the same --seed and episode count), as a paired t-test and a permutation "
                "test that swaps within pairs");
  cmd->add_option("--bootstrap", o->bootstrap, "bootstrap resamples of the interquartile means' 95% intervals")
      ->capture_default_str()
      ->check(CLI::Range(int64_t{1}, int64_t{10000000}));
  cmd->add_option("--permutations", o->permutations,
                  "random relabellings of the permutation test (every one when there are at most this many)")
      ->capture_default_str()
      ->check(CLI::Range(int64_t{1}, int64_t{10000000}));
  add_seed_option(*cmd, o->seed, "seed of the bootstrap and of the permutations");
  cmd->footer(
      "Definitions follow scipy.stats defaults: population std; biased skewness and Fisher (excess) "
      "kurtosis; Welch's t-test, two-sided, and its 95% interval of the mean difference (with the "
      "Welch-Satterthwaite df, as R's t.test(A, B) reports it); Mann-Whitney U of A, two-sided, normal "
      "approximation with tie and continuity correction. Mean difference = mean(A) - mean(B); relative "
      "improvement = 100 * difference / |mean(B)|; variance ratio = var(A) / var(B) with sample variances. "
      "Interquartile mean (IQM): scipy.stats.trim_mean(x, 0.25), with a 95% percentile bootstrap interval; "
      "probability of improvement: P(A > B) + P(A = B) / 2 over all pairs of episodes (Agarwal et al. "
      "2021, as rliable); permutation test: scipy.stats.permutation_test of the mean difference, two-sided. "
      "--paired: scipy.stats.ttest_rel(A, B), Student's t interval of the mean of the differences A[i] - "
      "B[i], and scipy.stats.permutation_test(..., permutation_type=\"samples\").");
  auto run = [o]() -> int {
    if (o->a.empty() || o->b.empty())
      throw io::UsageError(std::string("stats needs two evaluation files, got ") + (o->a.empty() ? "none" : "one") +
                           " (exac stats A.json B.json; make them with exac evaluate --json)");
    const std::vector<double> a = read_rewards(o->a), b = read_rewards(o->b);
    const auto c = stats::compare(a, b);
    const stats::Interval welch_ci = stats::welch_difference_ci95(a, b);
    Rng rng(o->seed);
    const stats::Interval iqm_a = stats::iqm_bootstrap_ci95({a}, o->bootstrap, rng);
    const stats::Interval iqm_b = stats::iqm_bootstrap_ci95({b}, o->bootstrap, rng);
    const double improvement = stats::probability_of_improvement(a, b);
    const stats::TestResult permutation = stats::permutation_test(a, b, o->permutations, rng);
    std::optional<PairedResult> paired;
    if (o->paired) paired = paired_result(o->a, a, o->b, b, o->permutations, rng);
    if (o->json) {
      nlohmann::json j = comparison_json(c);
      j["mean_difference_welch_ci95"] = {json_number(welch_ci.low), json_number(welch_ci.high)};
      j["a"] = summary_json(c.a);
      j["b"] = summary_json(c.b);
      j["a"]["iqm"] = json_number(stats::iqm(a));
      j["a"]["iqm_ci95"] = {json_number(iqm_a.low), json_number(iqm_a.high)};
      j["b"]["iqm"] = json_number(stats::iqm(b));
      j["b"]["iqm_ci95"] = {json_number(iqm_b.low), json_number(iqm_b.high)};
      j["probability_of_improvement"] = json_number(improvement);
      j["permutation_test"] = test_json(permutation);
      if (paired) j["paired"] = paired_json(*paired);
      j["resampling"] = {{"bootstrap", o->bootstrap}, {"permutations", o->permutations}, {"seed", o->seed}};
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
    fmt::print("| interquartile mean, 95% bootstrap CI | {} [{}, {}] | {} [{}, {}] |\n", num(stats::iqm(a)),
               num(iqm_a.low), num(iqm_a.high), num(stats::iqm(b)), num(iqm_b.low), num(iqm_b.high));
    fmt::print("\n| comparison (A against B) | value |\n| --- | --- |\n");
    fmt::print("| mean difference | {} |\n", num(c.mean_difference));
    fmt::print("| mean difference, 95% Welch CI | [{}, {}] |\n", num(welch_ci.low), num(welch_ci.high));
    fmt::print("| relative improvement (%) | {} |\n", num(c.relative_improvement_pct));
    fmt::print("| variance ratio | {} |\n", num(c.variance_ratio));
    fmt::print("| Welch's t | {} (p = {}) |\n", num(c.welch_t.statistic), num(c.welch_t.p_value));
    fmt::print("| Mann-Whitney U | {} (p = {}) |\n", num(c.mann_whitney.statistic),
               num(c.mann_whitney.p_value));
    fmt::print("| probability of improvement P(A > B) | {} |\n", num(improvement));
    fmt::print("| permutation test of the mean difference | p = {} |\n", num(permutation.p_value));
    if (paired) {
      fmt::print("| paired: mean of the differences A[i] - B[i], 95% t CI | {} [{}, {}] |\n",
                 num(paired->mean_difference), num(paired->ci.low), num(paired->ci.high));
      fmt::print("| paired t-test | {} (p = {}) |\n", num(paired->t.statistic), num(paired->t.p_value));
      fmt::print("| paired permutation test (swaps within pairs) | p = {} |\n",
                 num(paired->permutation.p_value));
    }
    return 0;
  };
  return {cmd, run};
}

}  // namespace exac::tools
