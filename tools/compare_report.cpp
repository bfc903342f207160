#include "tools/compare_report.hpp"

#include <fmt/format.h>

#include <algorithm>
#include <cmath>
#include <numeric>

#include "src/common/rng.hpp"
#include "src/io/csv.hpp"
#include "src/io/files.hpp"
#include "src/stats/stats.hpp"
#include "tools/stats_output.hpp"
#include "src/io/run_files.hpp"

namespace exac::tools {
namespace {

using nlohmann::json;

// Exact permutation tests up to this many relabellings (10 seeds against 10: C(20, 10) = 184756), else
// this many random ones.
constexpr int64_t kSeedPermutations = 200000;

json config_json(const ConfigResults& d, int64_t bootstrap, Rng& rng) {
  json per_seed = json::array();
  for (size_t k = 0; k < d.rewards.size(); ++k) {
    json shifts = json::array();
    if (!d.shifts.empty())
      for (const auto& sh : d.shifts[k])
        shifts.push_back({{"regime", sh.regime},
                          {"episode", sh.episode},
                          {"reward_before", sh.before},
                          {"reward_after", sh.after},
                          {"episodes_to_recover", json_number(sh.recovery)}});
    per_seed.push_back({{"seed", d.seeds[k]},
                        {"mean", json_number(d.seed_means[k])},
                        {"rewards", d.rewards[k]},
                        {"training_time_s", d.train_time[k]},
                        {"env_steps", d.env_steps[k]},
                        {"convergence_episode", d.convergence[k]},
                        {"training_rewards", d.curves[k]},
                        {"training_env_steps", d.curve_steps[k]},
                        {"regime_shifts", shifts}});
  }
  json summary = summary_json(stats::summarize(d.pooled));
  const std::vector<double>& seed_means = d.seed_means;
  summary["iqm_of_seed_means"] = json_number(stats::iqm(seed_means));
  if (seed_means.size() >= 3) {
    const auto ci = stats::t_mean_ci95(seed_means);
    summary["mean_of_seed_means_ci95"] = {json_number(ci.low), json_number(ci.high)};
    const auto iqm_ci = stats::iqm_bootstrap_ci95({seed_means}, bootstrap, rng);
    summary["iqm_of_seed_means_ci95"] = {json_number(iqm_ci.low), json_number(iqm_ci.high)};
  } else {
    summary["mean_of_seed_means_ci95"] = nullptr;
    summary["iqm_of_seed_means_ci95"] = nullptr;
    summary["mean_of_seed_means_ci95_note"] = fmt::format("needs at least 3 seeds, got {}", seed_means.size());
  }
  summary["env_steps"] = stats::mean(d.env_steps);
  summary["convergence_episode"] = stats::mean(d.convergence);
  summary["training_time_s"] = stats::mean(d.train_time);
  summary["switches_per_100_episodes"] =
      d.switch_freq.empty() ? json(nullptr) : json_number(stats::mean(d.switch_freq));
  summary["per_seed"] = per_seed;
  return summary;
}

// The per-config rows of Table 5 (md and csv).
void config_rows(const CompareSettings& s, const json& configs, Table5& t) {
  t.csv = "metric";
  for (const auto& l : s.labels) t.csv += "," + l;
  t.csv += "\n";
  io::Table md{{"metric"}, {}};
  md.header.insert(md.header.end(), s.labels.begin(), s.labels.end());
  const std::vector<std::pair<const char*, const char*>> rows = {
      {"max reward", "max"},
      {"mean reward", "mean"},
      {"std", "std"},
      {"skewness", "skewness"},
      {"kurtosis", "kurtosis"},
      {"convergence episode (mean over seeds)", "convergence_episode"},
      {"env steps trained (mean over seeds)", "env_steps"},
      {"training time (s, mean over seeds)", "training_time_s"},
      {"mode switches per 100 episodes", "switches_per_100_episodes"}};
  for (const auto& [name, key] : rows) {
    md.rows.push_back({name});
    t.csv += name;
    for (const auto& l : s.labels) {
      const auto& v = configs[l][key];
      const double x = v.is_null() ? NAN : v.get<double>();
      md.rows.back().push_back(num(x));
      t.csv += "," + (std::isfinite(x) ? fmt::format("{}", x) : std::string());
    }
    t.csv += "\n";
  }
  // Across seeds, the seed as the unit: the mean of seed means with Student's t interval, and their
  // interquartile mean with a bootstrap interval (each a point and its interval, "n/a" below 3 seeds).
  std::string note;
  const auto interval_row = [&](const std::string& name, const char* point, const char* key) {
    md.rows.push_back({name});
    std::string lo_csv = std::string(key) + "_lo", hi_csv = std::string(key) + "_hi";
    for (const auto& label : s.labels) {
      const auto& c = configs[label];
      const double x = c[point].is_null() ? NAN : c[point].get<double>();
      const auto& ci = c[key];
      if (ci.is_null()) {
        md.rows.back().push_back(num(x) + " (interval n/a)");
        note = c["mean_of_seed_means_ci95_note"].get<std::string>();
        lo_csv += ",";
        hi_csv += ",";
        continue;
      }
      const double lo = ci[0].is_null() ? NAN : ci[0].get<double>(), up = ci[1].is_null() ? NAN : ci[1].get<double>();
      md.rows.back().push_back(fmt::format("{} [{}, {}]", num(x), num(lo), num(up)));
      lo_csv += fmt::format(",{}", lo);
      hi_csv += fmt::format(",{}", up);
    }
    t.csv += lo_csv + "\n" + hi_csv + "\n";
  };
  interval_row("mean of seed means, 95% CI across seeds", "mean", "mean_of_seed_means_ci95");
  interval_row("IQM of seed means, 95% bootstrap CI across seeds", "iqm_of_seed_means",
               "iqm_of_seed_means_ci95");
  t.md += md.md() + "\n";
  if (!note.empty())
    t.md +=
        "The interval across seeds is n/a: it " + note + " (an interval of 1 or 2 seeds says nothing).\n\n";
}

// Per seed, every config: what pooled numbers hide.
void seed_rows(const CompareSettings& s, const std::map<std::string, ConfigResults>& data, Table5& t) {
  io::Table md{{"config", "seed", "mean evaluation reward", "min", "training time (s)", "env steps",
                "convergence episode"},
               {}};
  for (const auto& label : s.labels) {
    const auto& d = data.at(label);
    for (size_t k = 0; k < d.rewards.size(); ++k)
      md.rows.push_back({label, std::to_string(d.seeds[k]), num(d.seed_means[k]),
                         num(*std::min_element(d.rewards[k].begin(), d.rewards[k].end())),
                         num(d.train_time[k], 3), num(d.env_steps[k], 8), num(d.convergence[k], 6)});
  }
  t.md += "## Per seed\n\n" + md.md() + "\n";
}

// Adaptation to regime shifts, when the runs had a schedule.
void shift_rows(const CompareSettings& s, const std::map<std::string, ConfigResults>& data, Table5& t) {
  int64_t regimes = 0;
  for (const auto& [label, d] : data)
    for (const auto& seed : d.shifts)
      for (const auto& sh : seed) regimes = std::max(regimes, sh.regime);
  if (regimes == 0) return;
  const int64_t w = s.shift_window;
  t.md += fmt::format(
      "## Regime shifts\n\nPer shift k (training episodes of regime k follow those of k - 1): the mean "
      "training reward of the last {0} episodes before it and of the first {0} after it, and the episodes "
      "of the new regime until the mean of the last {0} comes within 5% of the level before ({0} at the "
      "earliest); means over seeds, with how many seeds recovered.\n\n",
      w);
  io::Table md{{"config", "shift", "reward before", "reward after", "episodes to recover", "seeds recovered"}, {}};
  for (const auto& label : s.labels) {
    const auto& d = data.at(label);
    for (int64_t k = 1; k <= regimes; ++k) {
      std::vector<double> before, after, recovery;
      int64_t seeds = 0;
      for (const auto& seed : d.shifts)
        for (const auto& sh : seed)
          if (sh.regime == k) {
            ++seeds;
            before.push_back(sh.before);
            after.push_back(sh.after);
            if (std::isfinite(sh.recovery)) recovery.push_back(sh.recovery);
          }
      if (seeds == 0) continue;
      md.rows.push_back({label, std::to_string(k), num(stats::mean(before)), num(stats::mean(after)),
                         num(stats::mean(recovery)), fmt::format("{} of {}", recovery.size(), seeds)});
    }
  }
  t.md += md.md() + "\n";
}

// The first config against config c: tests across seeds (the seed as the unit), pooled episode-level
// tests, and per-seed tests. rng draws the bootstrap of the paired differences (as before the tests
// across seeds were added, so that earlier tables recompute); seeds_rng everything added since.
void pair_rows(const CompareSettings& s, const ConfigResults& a, const ConfigResults& b,
               const std::string& lb, Rng& rng, Rng& seeds_rng, Table5& t) {
  const std::string& la = s.labels[0];
  const auto pooled = stats::compare(a.pooled, b.pooled);
  std::vector<double> diffs;
  std::vector<stats::Comparison> seeds;
  json per_seed = json::array();
  for (size_t k = 0; k < a.rewards.size(); ++k) {
    seeds.push_back(stats::compare(a.rewards[k], b.rewards[k]));
    diffs.push_back(seeds.back().mean_difference);
    json row = comparison_json(seeds.back());
    row["seed"] = a.seeds[k];
    per_seed.push_back(row);
  }
  // The seed is the unit of an algorithm's sample: tests over the seeds' mean rewards. Seed k of
  // both configs trained on the same environment seeds and is evaluated on the same episodes, so
  // the seeds also pair: the paired tests take the per-seed differences.
  const std::vector<double>&means_a = a.seed_means, &means_b = b.seed_means;
  const stats::TestResult over_seeds = stats::welch_t_test(means_a, means_b);
  const stats::TestResult permutation =
      stats::permutation_test(means_a, means_b, kSeedPermutations, seeds_rng);
  const stats::TestResult paired_t = stats::paired_t_test(means_a, means_b);
  const stats::TestResult paired_permutation =
      stats::paired_permutation_test(means_a, means_b, kSeedPermutations, seeds_rng);
  const double improvement = stats::probability_of_improvement(means_a, means_b);
  // An interval across 1 or 2 seeds says nothing: n/a below 3.
  const bool enough = diffs.size() >= 3;
  const auto ci = enough ? stats::bootstrap_mean_ci95(diffs, s.bootstrap, rng) : stats::Interval{NAN, NAN};
  const auto t_ci = enough ? stats::t_mean_ci95(diffs) : stats::Interval{NAN, NAN};
  // Welch's interval goes with Welch's p across seed means (the study summarizers' primary test).
  const auto welch_ci = enough ? stats::welch_difference_ci95(means_a, means_b) : stats::Interval{NAN, NAN};
  const auto improvement_ci =
      enough ? stats::probability_of_improvement_ci95(means_a, means_b, s.bootstrap, seeds_rng)
             : stats::Interval{NAN, NAN};
  const auto interval_json = [enough](const stats::Interval& i) {
    return enough ? json{json_number(i.low), json_number(i.high)} : json(nullptr);
  };
  json pair = comparison_json(pooled);
  pair["a"] = la;
  pair["b"] = lb;
  pair["mean_difference_ci95_over_seeds"] = interval_json(ci);
  pair["mean_difference_t_ci95_over_seeds"] = interval_json(t_ci);
  pair["mean_difference_welch_ci95_over_seeds"] = interval_json(welch_ci);
  if (!enough) pair["mean_difference_ci95_note"] = fmt::format("needs at least 3 seeds, got {}", diffs.size());
  pair["welch_t_over_seeds"] = test_json(over_seeds);
  pair["permutation_test_over_seeds"] = test_json(permutation);
  pair["paired_t_over_seeds"] = test_json(paired_t);
  pair["paired_permutation_over_seeds"] = test_json(paired_permutation);
  pair["probability_of_improvement_over_seeds"] = json_number(improvement);
  pair["probability_of_improvement_over_seeds_ci95"] = interval_json(improvement_ci);
  pair["per_seed"] = per_seed;
  t.results["comparisons"].push_back(pair);
  const auto interval_cell = [&](const stats::Interval& i) {
    return enough ? fmt::format("[{}, {}]", num(i.low), num(i.high))
                  : fmt::format("n/a (needs at least 3 seeds, got {})", diffs.size());
  };
  const auto test_cell = [](const stats::TestResult& r) {
    return fmt::format("{} (p = {})", num(r.statistic), num(r.p_value));
  };
  const io::Table seeds_level{
      {"across seeds (one value per seed)", "value"},
      {{"mean difference of seed means", num(stats::mean(diffs))},
       {"95% CI of the mean paired difference (Student's t)", interval_cell(t_ci)},
       {"95% CI of the difference of seed means (Welch's t)", interval_cell(welch_ci)},
       {"95% bootstrap CI of the mean difference across seeds", interval_cell(ci)},
       {"probability of improvement P(" + la + " seed > " + lb + " seed)",
        num(improvement) + (enough ? " " + interval_cell(improvement_ci) : "")},
       {"Welch's t across seed means (one value per seed)", test_cell(over_seeds)},
       {"permutation test of the seed means", fmt::format("p = {}", num(permutation.p_value))},
       {"paired t-test (seed k against seed k)", test_cell(paired_t)},
       {"paired permutation test (swaps within seeds)",
        fmt::format("p = {}", num(paired_permutation.p_value))}}};
  const io::Table pooled_md{
      {"pooled over seeds (one value per episode)", "value"},
      {{"mean difference", num(pooled.mean_difference)},
       {"relative improvement (%)", num(pooled.relative_improvement_pct)},
       {"variance ratio", num(pooled.variance_ratio)},
       {"Welch's t", test_cell(pooled.welch_t)},
       {"Mann-Whitney U", fmt::format("{} (p = {})", num(pooled.mann_whitney.statistic, 8),
                                      num(pooled.mann_whitney.p_value))}}};
  io::Table seeds_md{{"seed", "mean difference", "Welch's p", "Mann-Whitney p"}, {}};
  for (size_t k = 0; k < seeds.size(); ++k)
    seeds_md.rows.push_back({std::to_string(a.seeds[k]), num(seeds[k].mean_difference),
                             num(seeds[k].welch_t.p_value), num(seeds[k].mann_whitney.p_value)});
  t.md += fmt::format("## {} against {}\n\n", la, lb) + seeds_level.md() + "\n" + pooled_md.md() + "\n" +
          seeds_md.md() + "\n";
  const std::vector<std::pair<const char*, double>> csv = {
      {"mean_difference", pooled.mean_difference},
      {"relative_improvement_pct", pooled.relative_improvement_pct},
      {"variance_ratio", pooled.variance_ratio},
      {"welch_t", pooled.welch_t.statistic},
      {"welch_p", pooled.welch_t.p_value},
      {"mann_whitney_u", pooled.mann_whitney.statistic},
      {"mann_whitney_p", pooled.mann_whitney.p_value},
      {"welch_over_seeds_t", over_seeds.statistic},
      {"welch_over_seeds_p", over_seeds.p_value},
      {"mean_difference_ci95_lo", ci.low},
      {"mean_difference_ci95_hi", ci.high},
      {"mean_difference_t_ci95_lo", t_ci.low},
      {"mean_difference_t_ci95_hi", t_ci.high},
      {"mean_difference_welch_ci95_lo", welch_ci.low},
      {"mean_difference_welch_ci95_hi", welch_ci.high},
      {"permutation_over_seeds_p", permutation.p_value},
      {"paired_t_over_seeds_t", paired_t.statistic},
      {"paired_t_over_seeds_p", paired_t.p_value},
      {"paired_permutation_over_seeds_p", paired_permutation.p_value},
      {"probability_of_improvement_over_seeds", improvement},
      {"probability_of_improvement_ci95_lo", improvement_ci.low},
      {"probability_of_improvement_ci95_hi", improvement_ci.high}};
  for (const auto& [name, v] : csv) t.csv += fmt::format("{}_vs_{}_{},{}\n", la, lb, name, v);
}

// Holm's correction over the comparisons of this table (first config against each other), for each
// test on its own: results.json gains p_value_holm beside each p_value; the table, a section.
void holm_rows(Table5& t) {
  auto& comparisons = t.results["comparisons"];
  if (comparisons.size() < 2) return;
  const std::vector<std::pair<const char*, const char*>> tests = {
      {"welch_t_over_seeds", "Welch's p across seed means"},
      {"permutation_test_over_seeds", "permutation p across seed means"},
      {"paired_t_over_seeds", "paired t p across seeds"},
      {"paired_permutation_over_seeds", "paired permutation p across seeds"},
      {"welch_t", "Welch's p (episodes)"},
      {"mann_whitney_u", "Mann-Whitney p (episodes)"}};
  io::Table md{{"comparison"}, {}};
  for (const auto& [test, title] : tests) {
    std::vector<double> p;
    for (const auto& c : comparisons)
      p.push_back(c[test]["p_value"].is_null() ? NAN : c[test]["p_value"].get<double>());
    const auto adjusted = stats::holm_adjust(p);
    for (size_t k = 0; k < comparisons.size(); ++k)
      comparisons[k][test]["p_value_holm"] = json_number(adjusted[k]);
    md.header.push_back(title);
    md.header.push_back("Holm");
  }
  for (const auto& c : comparisons) {
    md.rows.push_back({c["a"].get<std::string>() + " against " + c["b"].get<std::string>()});
    for (const auto& [test, title] : tests)
      for (const char* key : {"p_value", "p_value_holm"})
        md.rows.back().push_back(c[test][key].is_null() ? std::string("n/a")
                                                        : num(c[test][key].get<double>()));
  }
  t.md += fmt::format("## Corrected for {} comparisons (Holm, per test)\n\n", comparisons.size()) + md.md() +
          "\n";
}

// The share of runs (seeds) whose mean evaluation reward is above tau, per config, on 101 thresholds
// from the lowest to the highest run score, with pointwise 95% bootstrap bands from 3 seeds on
// (results.json "performance_profile"; compare_outputs.cpp draws it).
void performance_profiles(const CompareSettings& s, const std::map<std::string, ConfigResults>& data,
                          Table5& t) {
  constexpr int kTaus = 101;
  double lo = INFINITY, hi = -INFINITY;
  for (const auto& label : s.labels)
    for (double v : data.at(label).seed_means) {
      lo = std::min(lo, v);
      hi = std::max(hi, v);
    }
  std::vector<double> taus;
  for (int k = 0; k < kTaus; ++k) taus.push_back(lo + (hi - lo) * k / (kTaus - 1));
  json out = {{"taus", taus}, {"configs", json::object()}};
  Rng rng(20211206);  // its own stream: the profile's bands do not move the tests' draws
  for (const auto& label : s.labels) {
    const std::vector<double>& scores = data.at(label).seed_means;
    json c = {{"share_above", stats::performance_profile(scores, taus)}};
    if (scores.size() >= 3) {
      json low = json::array(), high = json::array();
      for (const auto& i : stats::performance_profile_ci95(scores, taus, s.bootstrap, rng)) {
        low.push_back(i.low);
        high.push_back(i.high);
      }
      c["ci95_low"] = low;
      c["ci95_high"] = high;
    }
    out["configs"][label] = c;
  }
  t.results["performance_profile"] = out;
}

}  // namespace

std::vector<ShiftResult> regime_shifts(const std::vector<double>& rewards, const std::vector<double>& regimes,
                                       int64_t window) {
  std::map<int64_t, std::vector<int64_t>> of;  // regime -> its episodes (indices), in training order
  for (size_t i = 0; i < rewards.size(); ++i) of[static_cast<int64_t>(regimes[i])].push_back(static_cast<int64_t>(i));
  std::vector<ShiftResult> out;
  const size_t w = static_cast<size_t>(window);
  for (const auto& [k, episodes] : of) {
    const auto prev = of.find(k - 1);
    if (k == 0 || prev == of.end() || episodes.size() < w) continue;
    // The last W episodes of regime k - 1 that ended before regime k began.
    std::vector<double> pre;
    for (int64_t i : prev->second)
      if (i < episodes.front()) pre.push_back(rewards[i]);
    if (pre.size() < w) continue;
    ShiftResult r;
    r.regime = k;
    r.episode = episodes.front() + 1;
    r.before = stats::mean(std::vector<double>(pre.end() - static_cast<std::ptrdiff_t>(w), pre.end()));
    double sum = 0;
    r.recovery = NAN;
    const double level = r.before - 0.05 * std::abs(r.before);
    for (size_t j = 0; j < episodes.size(); ++j) {
      sum += rewards[episodes[j]];
      if (j >= w) sum -= rewards[episodes[j - w]];
      if (j + 1 == w) r.after = sum / static_cast<double>(w);
      if (j + 1 >= w && sum / static_cast<double>(w) >= level) {
        r.recovery = static_cast<double>(j + 1);
        break;
      }
    }
    out.push_back(r);
  }
  return out;
}

std::map<std::string, ConfigResults> read_compare_results(const std::vector<CompareRun>& runs,
                                                          const CompareSettings& settings) {
  std::map<std::string, ConfigResults> data;
  for (const auto& r : runs) {
    auto& d = data[r.label];
    d.seeds.push_back(r.seed);
    d.rewards.push_back(read_rewards(r.dir + "/" + io::run_files::kCompareEval));
    d.seed_means.push_back(stats::mean(d.rewards.back()));
    d.pooled.insert(d.pooled.end(), d.rewards.back().begin(), d.rewards.back().end());
    const auto s = json::parse(io::read_file(r.dir + "/" + io::run_files::kSummary));
    d.train_time.push_back(s.at("wall_s").get<double>());
    d.env_steps.push_back(s.at("env_steps").get<double>());
    if (s.contains("switches_per_100_episodes")) d.switch_freq.push_back(s["switches_per_100_episodes"]);
    // Training stops at the first update after the budget (train_episodes
    // episodes, or train_steps env steps); curves and convergence use exactly
    // the episodes within it.
    const std::string metrics = r.dir + "/" + io::run_files::kMetrics;
    const std::string text = io::read_file(metrics);
    const std::string header = text.substr(0, text.find('\n'));
    const bool with_regime = header.find(",regime") != std::string::npos;
    auto cols = io::read_csv_columns(metrics, with_regime ? std::vector<std::string>{"reward", "env_steps", "regime"}
                                                          : std::vector<std::string>{"reward", "env_steps"});
    size_t keep = cols[0].size();
    if (settings.train_steps > 0) {
      keep = 0;
      while (keep < cols[1].size() && cols[1][keep] <= static_cast<double>(settings.train_steps)) ++keep;
    } else {
      keep = std::min<size_t>(keep, static_cast<size_t>(settings.train_episodes));
    }
    for (auto& c : cols) c.resize(keep);
    d.convergence.push_back(static_cast<double>(stats::convergence_episode(cols[0])));
    d.curves.push_back(cols[0]);
    d.curve_steps.push_back(cols[1]);
    if (with_regime) d.shifts.push_back(regime_shifts(cols[0], cols[2], settings.shift_window));
  }
  return data;
}

Table5 table5(const CompareSettings& s, const std::map<std::string, ConfigResults>& data) {
  Table5 t;
  t.results = {
      {"env", s.env},
      {"seeds", s.seeds},
      {"training_seeds", s.training_seeds},
      {"seed_spacing", s.seed_spacing},
      {"train_episodes", s.train_episodes},
      {"eval_episodes", s.eval_episodes},
      {"eval_seed", s.eval_seed},
      {"train_steps", s.train_steps > 0 ? json(s.train_steps) : json(nullptr)},
      {"shift_window", s.shift_window},
      {"convergence_definition",
       "first episode after which the 20-episode moving average of training reward stays within 5% of "
       "its final value"},
      {"configs", json::object()},
      {"comparisons", json::array()}};
  Rng iqm_rng(31);  // each statistic added since the first tables draws from its own generator
  for (const auto& label : s.labels)
    t.results["configs"][label] = config_json(data.at(label), s.bootstrap, iqm_rng);
  const std::string budget = s.train_steps > 0 ? fmt::format("{} training env steps (an equal budget; episodes "
                                                             "differ in length)",
                                                             s.train_steps)
                                               : fmt::format("{} training episodes", s.train_episodes);
  std::vector<std::string> seeds;
  for (int64_t seed : s.training_seeds) seeds.push_back(std::to_string(seed));
  const std::string layout =
      s.seed_spacing > 1
          ? fmt::format(
                "; env i of the run with training seed s is seeded s + i, so runs share no environment "
                "seed while train.num_envs <= {}",
                s.seed_spacing)
          : std::string(
                "; consecutive training seeds share environment seeds (env i of seed s is seeded s + i)");
  const std::string others =
      fmt::format("{}", fmt::join(std::vector<std::string>(s.labels.begin() + 1, s.labels.end()), ", "));
  t.md = fmt::format(
      "# {}{} on {}\n\n{} seeds (training seeds {}{}) x {} evaluation episodes each (greedy, seeds "
      "{}..{}, unseen in training), after {}.\n\n",
      s.labels[0], others.empty() ? "" : " against " + others, s.env, s.seeds, fmt::join(seeds, ", "), layout,
      s.eval_episodes, s.eval_seed, s.eval_seed + s.eval_episodes - 1, budget);
  config_rows(s, t.results["configs"], t);
  seed_rows(s, data, t);
  shift_rows(s, data, t);
  Rng rng(12345), seeds_rng(2021);
  for (size_t c = 1; c < s.labels.size(); ++c)
    pair_rows(s, data.at(s.labels[0]), data.at(s.labels[c]), s.labels[c], rng, seeds_rng, t);
  holm_rows(t);
  performance_profiles(s, data, t);
  t.md +=
      "Statistics follow scipy.stats defaults (docs/user-guide.md, \"Comparing two evaluations\"): "
      "population "
      "std, biased skewness and excess kurtosis, Welch's two-sided t-test, Mann-Whitney U of the first "
      "config, "
      "two-sided, normal approximation with tie and continuity correction. Convergence episode: the first "
      "episode after which the 20-episode moving average of training reward stays within 5% of its final "
      "value. Across seeds, each run counts once, by its mean evaluation reward (the seed, not the episode, "
      "is "
      "the unit of an algorithm's sample): the interquartile mean (IQM, scipy.stats.trim_mean(x, 0.25)) with "
      "a 95% percentile bootstrap over seeds and the probability of improvement P(X > Y) + P(X = Y) / 2 with "
      "the seeds of each config resampled independently (Agarwal et al. 2021, as rliable); Welch's t and a "
      "permutation test of the seed means (exact up to 200000 relabellings); and, since seed k of every "
      "config trains on the same environment seeds and is evaluated on the same episodes, the paired "
      "differences: Student's t interval and a percentile bootstrap of their mean, the paired t-test "
      "(scipy.stats.ttest_rel) and the permutation test that swaps within pairs. The episode-level tests "
      "treat every evaluation episode as independent and overstate the evidence. With two or more "
      "comparisons, p-values are also given Holm-corrected, each test over the comparisons. "
      "performance_profile.png: the share of seeds above each score (docs/studies/README.md says which "
      "analysis each study registered).\n";
  return t;
}

}  // namespace exac::tools
