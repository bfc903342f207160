// Report section "Can these explanations be trusted?": model randomisation,
// deletion curves and agreement between methods (docs/explanation_checks.md).
#include <fmt/format.h>

#include <algorithm>
#include <cmath>
#include <limits>

#include "src/explain/report_parts.hpp"
#include "src/io/figure_scripts.hpp"

namespace exac::explain {
namespace {

// The gnuplot script of checks.png (io::figure_script fills its {{key}} values).
constexpr const char* kChecksFigure = R"(set multiplot layout 1,2
set title 'Deletion: top-k inputs replaced by their mean'
set xlabel 'k (inputs replaced, of {{inputs}})'
set ylabel '{{changed}}'
set yrange [0:1]
set key bottom right
set grid
plot {{deletion}}
set title 'Model randomisation, cascading from the heads down'
set xlabel 'cascade stage (layers in the table)'
set ylabel 'rank correlation with the trained map'
set yrange [-0.2:1]
set xtics 1
plot {{randomisation}}
unset multiplot
)";

using nlohmann::json;

constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();

json number(double v) { return std::isfinite(v) ? json(v) : json(nullptr); }
json number(const RankAgreement& g) { return {{"rho", number(g.rho)}, {"steps", g.steps}}; }

// A table cell: rho, with the steps counted when some were left out.
std::string cell(const RankAgreement& g, size_t samples) {
  if (!std::isfinite(g.rho)) return g.steps == 0 && samples > 0 ? "n/a (constant map)" : "n/a";
  return num(g.rho, 2) + (static_cast<size_t>(g.steps) < samples ? fmt::format(" ({} steps)", g.steps) : "");
}

// Per step, |map| summed over the window for variable j: [N].
std::vector<double> per_variable(const std::vector<float>& map, const Recording& r, int64_t j) {
  std::vector<double> out(r.steps);
  for (int64_t i = 0; i < r.steps; ++i) out[i] = window_sum(map, r, i, j);
  return out;
}

std::vector<double> column(const std::vector<float>& v, const Recording& r, int64_t j) {
  std::vector<double> out(r.steps);
  for (int64_t i = 0; i < r.steps; ++i) out[i] = v[i * r.features + j];
  return out;
}

struct AgreementRow {
  std::string variable;
  // policy then value: gradient~IG, gradient~attention, IG~attention (NaN: not available)
  double v[6] = {kNaN, kNaN, kNaN, kNaN, kNaN, kNaN};
};

std::vector<AgreementRow> agreement(const Recording& r) {
  std::vector<AgreementRow> rows;
  const bool att = !r.actor_feature.empty();
  for (int64_t j = 0; j < r.features; ++j) {
    AgreementRow row{r.variables[j]};
    for (int target = 0; target < 2; ++target) {
      const auto& g = target == 0 ? r.grad_policy : r.grad_value;
      const auto& ig = target == 0 ? r.ig_policy : r.ig_value;
      const auto& a = target == 0 ? r.actor_feature : r.critic_feature;
      std::vector<double> gv, iv, av;
      if (!g.empty()) gv = per_variable(g, r, j);
      if (!ig.empty()) iv = per_variable(ig, r, j);
      if (att) av = column(a, r, j);
      if (!gv.empty() && !iv.empty()) row.v[target * 3] = spearman(gv, iv);
      if (!gv.empty() && att) row.v[target * 3 + 1] = spearman(gv, av);
      if (!iv.empty() && att) row.v[target * 3 + 2] = spearman(iv, av);
    }
    rows.push_back(row);
  }
  return rows;
}

const DeletionCurve* curve(const Recording& r, const std::string& ranking) {
  for (const auto& c : r.checks.deletion)
    if (c.ranking == ranking) return &c;
  return nullptr;
}

double mean_finite(const std::vector<double>& v) {
  double s = 0;
  int n = 0;
  for (double x : v)
    if (std::isfinite(x)) s += x, ++n;
  return n ? s / n : kNaN;
}

std::string randomisation_reading(const Recording& r) {
  const auto& last = r.checks.randomisation.back();
  const double worst = std::max(std::isfinite(last.grad_policy.rho) ? last.grad_policy.rho : -1.0,
                                std::isfinite(last.ig_policy.rho) ? last.ig_policy.rho : -1.0);
  std::string verdict =
      worst < 0.3 ? "so the maps depend on what the agent learnt, as a faithful method's should"
      : worst < 0.6
          ? "only part of the way toward 0: the maps carry some structure of the input itself, whatever the weights"
          : "barely: the maps reflect the input's structure more than what the agent learnt; read them with care";
  const int64_t inputs = r.window * r.features;
  const std::string coarse =
      inputs < 10 ? fmt::format(" (with {} inputs per step a rank correlation is coarse: treat it as a rough "
                                "sign)",
                                inputs)
                  : "";
  return fmt::format(
      "Model randomisation: with every weight re-drawn at random (cascading from the heads down to the "
      "encoder), the rank correlation of the policy's saliency map with the trained one falls to {} for "
      "gradients and {} for integrated gradients, {}{}. ",
      num(last.grad_policy.rho, 2), num(last.ig_policy.rho, 2), verdict, coarse);
}

// What a deletion curve counts, in words: the greedy action changing, or
// (continuous actions) the action moving by more than a tenth of its range.
std::string changed_words(const Recording& r) {
  return r.continuous ? "moves the action by more than a tenth of its range" : "changes the greedy action";
}

std::string deletion_reading(const Recording& r) {
  const DeletionCurve* random = curve(r, "random");
  const DeletionCurve* grad = curve(r, "gradient");
  const DeletionCurve* ig = curve(r, "integrated_gradients");
  const DeletionCurve* best = grad != nullptr ? grad : ig;
  if (random == nullptr || best == nullptr) return "";
  const int64_t k = random->k.empty() ? 0 : random->k.back();
  const std::string spaced = static_cast<int64_t>(random->k.size()) < k
                                 ? fmt::format(" (at {} evenly spaced k)", random->k.size())
                                 : "";
  std::string areas;
  if (grad != nullptr) areas += fmt::format("{} for gradients, ", num(grad->flip_area, 2));
  if (ig != nullptr) areas += fmt::format("{} for integrated gradients, ", num(ig->flip_area, 2));
  const bool better = best->flip_area > random->flip_area + 0.02 || best->drop_area > random->drop_area + 0.02;
  return fmt::format(
      "Deletion: replacing the one input that {} ranks first with {} {} in {} of the "
      "checked steps (one random input: {}); over k = 1..{}{} the area under that curve is {}against {} for "
      "random "
      "inputs, {}. ",
      grad != nullptr ? "the gradient" : "integrated gradients", r.checks.replacement, changed_words(r),
      pct(best->flips[0]), pct(random->flips[0]), k, spaced, areas, num(random->flip_area, 2),
      better ? "so the ranking finds the inputs the decision rests on"
             : "so the ranking does no better than chance at finding what the decision rests on");
}

std::string agreement_reading(const std::vector<AgreementRow>& rows, bool attention) {
  std::vector<double> gi, ga;
  for (const auto& row : rows) gi.push_back(row.v[0]), ga.push_back(row.v[1]);
  std::string s;
  std::vector<std::string> names;
  for (const auto& row : rows) names.push_back(row.variable);
  const std::string methods = agreement_phrase(names, gi);
  if (!methods.empty()) s += "Agreement: " + methods;
  const double a = mean_finite(ga);
  if (attention && std::isfinite(a))
    s += fmt::format("{}the rank correlation of feature attention with gradient saliency is {} on average over "
                     "the variables (attention weights say where the head looks, not what changes the "
                     "decision, so low agreement is common)",
                     s.empty() ? "Agreement: " : "; ", num(a, 2));
  return s.empty() ? s : s + ".";
}

}  // namespace

json checks_json(const Recording& r) {
  if (r.checks.empty()) return nullptr;
  json rand = json::array();
  for (const auto& st : r.checks.randomisation)
    rand.push_back({{"randomised", st.randomised},
                    {"gradient", {{"policy", number(st.grad_policy)}, {"value", number(st.grad_value)}}},
                    {"integrated_gradients", {{"policy", number(st.ig_policy)}, {"value", number(st.ig_value)}}}});
  json del = json::object();
  for (const auto& c : r.checks.deletion)
    del[c.ranking] = r.continuous ? json{{"k", c.k},
                                         {"moved", c.flips},
                                         {"action_change", c.drop},
                                         {"moved_area", c.flip_area},
                                         {"change_area", c.drop_area}}
                                  : json{{"k", c.k},
                                         {"flips", c.flips},
                                         {"probability_drop", c.drop},
                                         {"flip_area", c.flip_area},
                                         {"drop_area", c.drop_area}};
  json agree = json::array();
  for (const auto& row : agreement(r))
    agree.push_back({{"variable", row.variable},
                     {"policy",
                      {{"gradient_vs_integrated_gradients", number(row.v[0])},
                       {"gradient_vs_attention", number(row.v[1])},
                       {"integrated_gradients_vs_attention", number(row.v[2])}}},
                     {"value",
                      {{"gradient_vs_integrated_gradients", number(row.v[3])},
                       {"gradient_vs_attention", number(row.v[4])},
                       {"integrated_gradients_vs_attention", number(row.v[5])}}}});
  return {
      {"samples", r.checks.rows.size()},
      {"sample_rows", r.checks.rows},
      {"randomisation",
       {{"method",
         "cascading re-initialisation from the heads down; mean Spearman correlation of |trained map| and "
         "|randomised map| per step over its real window entries"},
        {"stages", rand}}},
      {"deletion",
       {{"method",
         r.continuous
             ? "top-k real window entries by |saliency of " + policy_target(r) +
                   "| (or k random ones) set to the replacement; share of steps whose applied action (the "
                   "mean clipped to the bounds) moves by more than a tenth of its range (moved), and its "
                   "mean "
                   "|change| as a share of the range (action_change), k = 1..T*F"
             : "top-k real window entries by |saliency of the chosen action's log-probability| (or k random "
               "ones) set to the replacement; share of steps whose greedy action changes and mean drop of "
               "the "
               "chosen action's probability, k = 1..T*F"},
        {"replacement", r.checks.replacement},
        {"curves", del}}},
      {"agreement",
       {{"method",
         "Spearman correlation over recorded steps of each variable's importance (|saliency| summed "
         "over the window; attention: the head's feature weight)"},
        {"variables", agree}}}};
}

Section checks_section(const Recording& r, Output& out) {
  if (r.checks.empty()) return {};
  Section sec{"checks", "Can these explanations be trusted?", "", {}, "", {"checks", "#table"}};
  // Randomisation table and data.
  Table rt{{"stage", "re-initialised (with the stages above)", "policy, gradient", "value, gradient",
            "policy, integrated gradients", "value, integrated gradients"},
           {}};
  std::string rd = "# stage policy_gradient policy_integrated_gradients (rank correlation with the trained map)\n";
  for (size_t k = 0; k < r.checks.randomisation.size(); ++k) {
    const auto& st = r.checks.randomisation[k];
    const size_t n = r.checks.rows.size();
    rt.rows.push_back({std::to_string(k + 1), st.randomised, cell(st.grad_policy, n), cell(st.grad_value, n),
                       cell(st.ig_policy, n), cell(st.ig_value, n)});
    rd += fmt::format("{} {} {}\n", k + 1, num(st.grad_policy.rho, 6), num(st.ig_policy.rho, 6));
  }
  // Deletion table and data.
  Table dt{r.continuous
               ? std::vector<std::string>{"ranking", "action moved at k = 1", "action change at k = 1",
                                          "area (action moved)", "area (action change)"}
               : std::vector<std::string>{"ranking", "action changed at k = 1", "probability drop at k = 1",
                                          "area (action changed)", "area (probability drop)"},
           {}};
  std::string dd = "# k";
  for (const auto& c : r.checks.deletion) dd += " " + c.ranking + "_flips";
  dd += "\n";
  const int64_t inputs = r.checks.deletion.empty() ? 0 : static_cast<int64_t>(r.checks.deletion[0].flips.size());
  for (int64_t k = 0; k < inputs; ++k) {
    dd += std::to_string(r.checks.deletion[0].k[k]);
    for (const auto& c : r.checks.deletion) dd += fmt::format(" {}", c.flips[k]);
    dd += "\n";
  }
  std::string lines;
  for (size_t c = 0; c < r.checks.deletion.size(); ++c) {
    const auto& cv = r.checks.deletion[c];
    dt.rows.push_back({cv.ranking, pct(cv.flips[0]), num(cv.drop[0], 3), num(cv.flip_area, 3), num(cv.drop_area, 3)});
    lines += fmt::format("{}'checks_deletion.dat' using 1:{} with linespoints pt 7 ps 0.4 title '{}'", c ? ", " : "",
                         c + 2, cv.ranking);
  }
  // Agreement table.
  const auto rows = agreement(r);
  Table at{{"variable", "policy: gradient ~ integrated gradients", "policy: gradient ~ attention",
            "policy: integrated gradients ~ attention", "value: gradient ~ integrated gradients",
            "value: gradient ~ attention", "value: integrated gradients ~ attention"},
           {}};
  for (const auto& row : rows) {
    std::vector<std::string> cells = {row.variable};
    for (double v : row.v) cells.push_back(std::isfinite(v) ? num(v, 2) : "n/a");
    at.rows.push_back(cells);
  }
  const json j = checks_json(r);
  out.tables("checks_randomisation", rt, j["randomisation"]);
  out.tables("checks_deletion", dt, j["deletion"]);
  out.tables("checks_agreement", at, j["agreement"]);
  out.write("checks_deletion.dat", dd);
  out.write("checks_randomisation.dat", rd);
  out.write("checks.gp",
            io::figure_script(
                kChecksFigure, "checks", 1100, 450,
                {{"inputs", std::to_string(inputs)},
                 {"changed", r.continuous ? "share of steps whose action moves by over 10% of its range"
                                          : "share of steps whose greedy action changes"},
                 {"deletion", lines},
                 {"randomisation",
                  "'checks_randomisation.dat' using 1:2 with linespoints pt 7 title 'policy, "
                  "gradient', '' using 1:3 with linespoints pt 5 title 'policy, integrated "
                  "gradients'"}}));
  sec.figures.push_back(
      {"checks",
       "Sanity checks of the saliency maps",
       fmt::format(
           "Left: the share of {} checked steps in which replacing the k inputs ranked highest by "
           "each method (or k random ones) {}. Right: how much the saliency map of "
           "a model with its layers re-drawn at random, from the heads down, still resembles the trained "
           "model's (Adebayo et al. 2018).",
           r.checks.rows.size(), changed_words(r)),
       {"checks_deletion.dat", "checks_randomisation.dat"}});
  sec.reading = randomisation_reading(r) + deletion_reading(r) + agreement_reading(rows, !r.actor_feature.empty());
  sec.table_html = "<p>Model randomisation, stage by stage (rank correlation with the trained map; 1: unchanged, "
                   "0: unrelated):</p>\n" +
                   rt.html() + "<p>Deletion of the top-k inputs, against k random ones:</p>\n" + dt.html() +
                   "<p>Agreement between methods per variable (Spearman over the recorded steps):</p>\n" + at.html();
  return sec;
}

}  // namespace exac::explain
