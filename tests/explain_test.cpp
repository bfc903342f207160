// Recording, saliency (against finite differences), integrated gradients
// (completeness), the Eigen/LibTorch layout, and the report's files.
#include <gtest/gtest.h>
#include <torch/torch.h>

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <nlohmann/json.hpp>
#include <numeric>
#include <regex>
#include <sstream>
#include <tuple>

#include "src/explain/analysis.hpp"
#include "src/explain/recorder.hpp"
#include "src/explain/report.hpp"
#include "src/explain/report_parts.hpp"
#include "src/explain/sanity.hpp"
#include "src/io/config.hpp"
#include "src/io/files.hpp"
#include "src/rl/checkpoint.hpp"
#include "src/rl/evaluation.hpp"
#include "src/rl/trainer.hpp"
#include "tests/test_util.hpp"

namespace exac::explain {
namespace {

const std::string kModel4 = std::string(EXAC_SOURCE_DIR) + "/weights/model4-challenging.pt";
const std::string kBaseline = std::string(EXAC_SOURCE_DIR) + "/weights/baseline-challenging.pt";

// A reading's words follow from the numbers it cites: the case of a report
// that said "rank the steps alike ... at mean Spearman -0.048" above a table
// giving -0.66 for its leading variable.
TEST(Readings, AgreementSaysWhatTheNumbersSay) {
  const std::vector<std::string> vars = {"cart_position", "cart_velocity", "pole_angle", "pole_angular_velocity"};
  const double nan = std::nan("");
  const std::string mixed = agreement_phrase(vars, {0.35, 0.12, -0.66, nan});
  EXPECT_EQ(mixed, "gradients and integrated gradients rank the steps alike for some variables and not for others "
                   "(Spearman from -0.66 (pole_angle) to 0.35 (cart_position), mean -0.063; policy)");
  EXPECT_EQ(mixed.find("alike for every"), std::string::npos);
  EXPECT_NE(agreement_phrase(vars, {0.8, 0.95, 0.7, 0.99}).find("alike for every variable"), std::string::npos);
  EXPECT_NE(agreement_phrase(vars, {0.1, -0.2, 0.29, 0.0}).find("differently for every variable"),
            std::string::npos);
  EXPECT_EQ(agreement_phrase(vars, {nan, nan, nan, nan}), "");
  EXPECT_EQ(agreement_phrase(vars, {nan, 0.9, nan, nan}),
            "gradients and integrated gradients rank the steps alike for every variable (Spearman 0.9 for "
            "cart_velocity; policy)");
}

TEST(Readings, FlatFeatureAttentionFavoursNothing) {
  const std::vector<std::string> vars = {"a", "b", "c"};
  EXPECT_EQ(feature_attention_phrase(vars, {1.0, 0.999, 0.998}),
            "its feature attention is flat (every variable's mean weight is 1.00 to 1.00), so it singles out no "
            "variable");
  EXPECT_EQ(feature_attention_phrase(vars, {0.2, 0.7, 0.1}),
            "its feature attention favours b (mean weight 0.70, against 0.10 for c)");
}

TEST(Layout, EigenRowsAreLibTorchRows) {
  const torch::Tensor t = torch::arange(12, torch::kFloat).reshape({3, 4}).contiguous();
  const Matrix m = from_rows(t.data_ptr<float>(), 3, 4);
  for (int i = 0; i < 3; ++i)
    for (int j = 0; j < 4; ++j) EXPECT_EQ(m(i, j), t[i][j].item<float>());
}

// The window the model saw at recorded step i, rebuilt from the normalised observations.
std::pair<torch::Tensor, torch::Tensor> window_at(const Recording& r, int64_t i) {
  const int64_t t = r.window, f = r.features;
  torch::Tensor x = torch::zeros({1, t, f}), m = torch::zeros({1, t});
  for (int64_t k = 0; k < t; ++k) {
    const int64_t j = i - (t - 1 - k);  // position k holds step s - (T - 1 - k)
    if (j < 0 || r.episode[j] != r.episode[i]) continue;
    for (int64_t v = 0; v < f; ++v) x[0][k][v] = r.normalized[j * f + v];
    m[0][k] = 1;
  }
  return {x, m};
}

TEST(Recorder, RecordsWhatEvaluationPlays) {
  RecordOptions o;
  o.episodes = 3;
  o.integrated = false;
  int played_calls = 0;
  std::vector<float> played_raw;
  o.played = [&](const Recording& p) {  // once, after play, before the saliency
    ++played_calls;
    played_raw = p.raw;
    EXPECT_TRUE(p.grad_policy.empty());
  };
  const Recording r = record(kBaseline, o);
  EXPECT_EQ(played_calls, 1);
  EXPECT_EQ(played_raw, r.raw);
  rl::EvaluationRequest req;
  req.episodes = 3;
  req.seed = o.seed;
  EXPECT_EQ(r.episode_rewards, rl::evaluate_checkpoint(kBaseline, req).rewards);
  int64_t total = 0;
  for (double v : r.episode_rewards) total += static_cast<int64_t>(v);
  EXPECT_EQ(r.steps, total);  // reward 1 per step
  EXPECT_EQ(r.variables.size(), 4u);
  EXPECT_EQ(r.step[0], 0);
  EXPECT_EQ(r.episode.back(), 2);
  EXPECT_TRUE(r.actor_temporal.empty());  // the baseline has no attention
  EXPECT_TRUE(r.hidden.empty());
  EXPECT_EQ(static_cast<int64_t>(r.grad_policy.size()), r.steps * r.window * r.features);
  EXPECT_TRUE(r.ig_policy.empty());
  RecordOptions none;
  none.episodes = 0;
  EXPECT_THROW(record(kBaseline, none), std::invalid_argument);
}

TEST(Saliency, MatchesFiniteDifferencesAndIntegratedGradientsAreComplete) {
  RecordOptions o;
  o.episodes = 1;
  const Recording r = record(kModel4, o);
  ASSERT_EQ(r.window, 8);
  ASSERT_EQ(r.hidden.count("bi"), 1u);
  EXPECT_EQ(static_cast<int64_t>(r.hidden.at("bi").size()), r.steps * r.hidden_size.at("bi"));
  // Central differences in float (the heads compute in float): step 5e-3.
  rl::LoadedCheckpoint ck = rl::load_checkpoint(kModel4);
  auto model = ck.model;
  model->eval();
  const int64_t t = r.window, f = r.features;
  for (int64_t i : {int64_t{0}, int64_t{3}, int64_t{200}}) {
    auto [x, m] = window_at(r, i);
    const int64_t a = r.action[i];
    auto logp = [&](const torch::Tensor& w) {
      torch::NoGradGuard ng;
      return torch::log_softmax(model->forward(w, m).logits.to(torch::kDouble), -1)[0][a].item<double>();
    };
    // The recording's value (in reward units: the shipped model4 scales
    // rewards) and probabilities are the model's on this window.
    EXPECT_NEAR(r.value_scale, rl::critic_value_scale(ck.header), 1e-12);
    EXPECT_GT(r.value_scale, 1.0);
    {
      torch::NoGradGuard ng;
      const auto out = model->forward(x, m);
      EXPECT_NEAR(out.value[0].item<double>() * r.value_scale, r.value[i], 1e-3 * r.value_scale);
      EXPECT_NEAR(torch::softmax(out.logits, -1)[0][a].item<double>(), r.probs[i * r.actions + a], 1e-5);
    }
    for (int64_t k = 0; k < t; ++k)
      for (int64_t v = 0; v < f; ++v) {
        const double h = 5e-3;
        torch::Tensor up = x.clone(), down = x.clone();
        up[0][k][v] += h;
        down[0][k][v] -= h;
        const double fd = std::abs((logp(up) - logp(down)) / (2 * h));
        const double got = r.grad_policy[(i * t + k) * f + v];
        if (m[0][k].item<float>() == 0) {
          EXPECT_EQ(got, 0.0f) << "padding has no saliency";
          continue;
        }
        EXPECT_NEAR(got, fd, 1e-3 + 2e-2 * fd) << "step " << i << " window " << k << " variable " << v;
      }
    // Completeness: integrated gradients sum to f(x) - f(zero window).
    double sum = 0;
    for (int64_t k = 0; k < t * f; ++k) sum += r.ig_policy[i * t * f + k];
    EXPECT_NEAR(sum, logp(x) - logp(torch::zeros_like(x)), 2e-2 * std::max(1.0, std::abs(logp(x))));
    // ... and the value's, in reward units, to V(x) - V(zero window) times the scale.
    auto value = [&](const torch::Tensor& w) {
      torch::NoGradGuard ng;
      return model->forward(w, m).value[0].item<double>() * r.value_scale;
    };
    double vsum = 0;
    for (int64_t k = 0; k < t * f; ++k) vsum += r.ig_value[i * t * f + k];
    const double vdiff = value(x) - value(torch::zeros_like(x));
    EXPECT_NEAR(vsum, vdiff, 2e-2 * std::max(1.0, std::abs(vdiff)));
  }
}

// A small model1 (8 units) after a short PPO run of `episodes` on `env`, with `memory`, saved as
// NAME.pt in a temporary folder of its own.
std::string short_model1_run(const std::string& env, const std::string& memory, int64_t episodes,
                             const std::string& name) {
  io::Config c;
  c.env.name = env;
  c.model.kind = "model1";
  c.model.memory = memory;
  c.model.hidden = 8;
  c.train.algorithm = "ppo";
  c.train.num_envs = 2;
  c.train.n_steps = 16;
  c.train.ppo_minibatches = 2;
  c.train.episodes = episodes;
  c.train.stop_reward = 0;
  if (memory == "window") c.model.window = 3;
  c.validate();
  rl::Trainer trainer(c);
  trainer.run(nullptr);
  const std::string p = exac::testing::temp_dir("explain_" + name) + "/" + name + ".pt";
  trainer.save_checkpoint(p);
  return p;
}

// A carried model1 checkpoint (model.memory = carried) after a short run on CartPole.
const std::string& carried_checkpoint() {
  static const std::string path = short_model1_run("CartPole-v1", "carried", 4, "carried");
  return path;
}

// Saliency through memory: the horizon window from the state before it
// replays what play computed, and its gradients are right, reach past any
// window of 8, and are zero before the episode's start.
TEST(Saliency, ThroughTheCarriedStateOverTheHorizon) {
  RecordOptions o;
  o.episodes = 3;
  o.horizon = 12;
  const Recording r = record(carried_checkpoint(), o);
  ASSERT_EQ(r.window, 12);
  ASSERT_EQ(r.state_size, 8);
  ASSERT_EQ(static_cast<int64_t>(r.initial.size()), r.steps * 8);
  EXPECT_TRUE(r.actor_temporal.empty());  // one step's attention says nothing: not recorded
  ASSERT_EQ(r.hidden.count("uni"), 1u);
  rl::LoadedCheckpoint ck = rl::load_checkpoint(carried_checkpoint());
  auto model = ck.model;
  model->eval();
  const int64_t t = r.window, f = r.features, tf = t * f;
  auto row = [&](int64_t i) {
    return std::make_tuple(torch::from_blob(const_cast<float*>(r.windows.data()) + i * tf, {1, t, f}).clone(),
                           torch::from_blob(const_cast<float*>(r.masks.data()) + i * t, {1, t}).clone(),
                           torch::from_blob(const_cast<float*>(r.initial.data()) + i * 8, {1, 8}).clone());
  };
  int64_t deep = -1;  // a row whose window starts after its episode's start
  for (int64_t i = 0; i < r.steps; ++i) {
    auto [x, m, h0] = row(i);
    {
      torch::NoGradGuard ng;
      const auto out = window_forward(*model, x, m, h0);
      for (int64_t a = 0; a < r.actions; ++a)
        EXPECT_NEAR(torch::softmax(out.logits, -1)[0][a].item<double>(), r.probs[i * r.actions + a], 1e-5)
            << "row " << i << " (step " << r.step[i] << ")";
    }
    for (int64_t k = 0; k < tf; ++k) {
      if (m[0][k / f].item<float>() == 0) {
        EXPECT_EQ(r.grad_policy[i * tf + k], 0.0f) << "before the start";
      }
    }
    if (r.step[i] >= t + 2 && deep < 0) deep = i;
    if (r.step[i] < t) {
      EXPECT_EQ(h0.abs().sum().item<float>(), 0.f) << "the window holds the start";
    }
  }
  ASSERT_GE(deep, 0) << "no episode outlasted the horizon";
  auto [x, m, h0] = row(deep);
  EXPECT_GT(h0.abs().sum().item<float>(), 0.f);
  const int64_t a = r.action[deep];
  auto logp = [&, m = m, h0 = h0](const torch::Tensor& w) {
    torch::NoGradGuard ng;
    return torch::log_softmax(window_forward(*model, w, m, h0).logits.to(torch::kDouble), -1)[0][a]
        .item<double>();
  };
  // The oldest position (lag 11, past a window of 8) reaches the action, as central differences say.
  double oldest = 0;
  for (int64_t v = 0; v < f; ++v) {
    const double h = 5e-3;
    torch::Tensor up = x.clone(), down = x.clone();
    up[0][0][v] += h;
    down[0][0][v] -= h;
    const double fd = std::abs((logp(up) - logp(down)) / (2 * h));
    const double got = r.grad_policy[deep * tf + v];
    EXPECT_NEAR(got, fd, 1e-4 + 2e-2 * fd) << "variable " << v;
    oldest += got;
  }
  EXPECT_GT(oldest, 0.0);
  // Completeness from the zero horizon window, the same state before it.
  double sum = 0;
  for (int64_t k = 0; k < tf; ++k) sum += r.ig_policy[deep * tf + k];
  EXPECT_NEAR(sum, logp(x) - logp(torch::zeros_like(x)), 2e-2 * std::max(1.0, std::abs(logp(x))));
  // The lag profile: shares by lag from the newest observation.
  const auto lag = lag_profile(r.grad_policy, r.steps, t, f);
  ASSERT_EQ(static_cast<int64_t>(lag.mass.size()), t);
  EXPECT_NEAR(std::accumulate(lag.mass.begin(), lag.mass.end(), 0.0), 1.0, 1e-9);
  EXPECT_GT(lag.mass[t - 1], 0.0);
  EXPECT_LE(lag.median, lag.p90);
  // A window model's explanation covers its own window: a horizon for it is a usage error.
  RecordOptions window_model;
  window_model.episodes = 1;
  window_model.horizon = 5;
  EXPECT_THROW(record(kModel4, window_model), io::UsageError);
}

TEST(Saliency, LagProfileOfAKnownMap) {
  // Two steps, window 4, one variable: |saliency| by position (0 oldest).
  const std::vector<float> s = {0, 0, 1, 1, 0, -2, 0, 0};
  const auto lag = lag_profile(s, 2, 4, 1);
  // By lag (0 newest): 1, 1, 2, 0 of 4.
  EXPECT_EQ(lag.mass, (std::vector<double>{0.25, 0.25, 0.5, 0.0}));
  EXPECT_EQ(lag.median, 1);
  EXPECT_EQ(lag.p90, 2);
  EXPECT_EQ(lag_profile(std::vector<float>(8, 0.f), 2, 4, 1).median, 0);
}

TEST(Report, WritesEveryFileItReferences) {
  const std::string dir = testing::temp_dir("explain_report");
  ExplainOptions o;
  o.record.episodes = 2;
  o.record.ig_steps = 8;
  o.tsne_iterations = 300;
  o.out = dir + "/out";
  std::vector<std::string> stages;
  const ExplainResult r = explain(kModel4, o, [&](const std::string& s) { stages.push_back(s); });
  EXPECT_GE(stages.size(), 5u);
  for (const auto& f : r.written) EXPECT_TRUE(std::filesystem::exists(o.out + "/" + f)) << f;
  for (const char* f : {"steps.csv", "saliency.json", "saliency.csv", "saliency.md", "pca.json", "pca.md",
                        "hidden_pca.json", "clusters.json", "clusters.csv", "report.html", "explain.json"})
    EXPECT_TRUE(std::filesystem::exists(o.out + "/" + f)) << f;
  const std::string html = io::read_file(o.out + "/report.html");
  const std::regex ref("(src|href)='([^']+)'");
  int refs = 0;
  for (auto it = std::sregex_iterator(html.begin(), html.end(), ref); it != std::sregex_iterator();
       ++it, ++refs)
    EXPECT_TRUE(std::filesystem::exists(o.out + "/" + (*it)[2].str())) << (*it)[2].str();
  EXPECT_GE(refs, 8);
  EXPECT_NE(html.find("of the policy's saliency"), std::string::npos);
  EXPECT_NE(html.find("Can these explanations be trusted?"), std::string::npos);
  for (const char* f : {"checks_randomisation.json", "checks_deletion.md", "checks_agreement.csv", "probes.json"})
    EXPECT_TRUE(std::filesystem::exists(o.out + "/" + f)) << f;
  // steps.csv: a header and one row per step, every row as wide as the header.
  std::ifstream csv(o.out + "/steps.csv");
  std::string header, line;
  std::getline(csv, header);
  EXPECT_EQ(header.rfind("episode,step,obs_cart_position,", 0), 0u);
  EXPECT_NE(header.find(",hidden_bi_63"), std::string::npos);
  const auto commas = std::count(header.begin(), header.end(), ',');
  int64_t rows = 0;
  while (std::getline(csv, line)) {
    ++rows;
    ASSERT_EQ(std::count(line.begin(), line.end(), ','), commas) << "row " << rows;
  }
  const auto summary = nlohmann::json::parse(io::read_file(o.out + "/explain.json"));
  EXPECT_EQ(rows, summary.at("steps").get<int64_t>());
  EXPECT_NE(header.find(",state_cart_velocity,"), std::string::npos);
  EXPECT_NE(header.find(",state_masspole,"), std::string::npos);
  const auto& checks = summary.at("checks");
  EXPECT_EQ(checks.at("samples").get<int64_t>(), std::min<int64_t>(256, rows));
  EXPECT_EQ(checks.at("deletion").at("curves").at("random").at("flips").size(), 32u);  // T * F
  EXPECT_EQ(checks.at("randomisation").at("stages").size(), 7u);
  // Saliency shares sum to 1 per column.
  const auto sal = nlohmann::json::parse(io::read_file(o.out + "/saliency.json"));
  double sum = 0;
  for (double v : sal.at("gradient").at("policy")) sum += v;
  EXPECT_NEAR(sum, 1.0, 1e-9);
}

// Ground truth: the recorded state is the environment's, replayed with the recorded actions.
TEST(Recorder, StateColumnsAreTheEnvironmentsState) {
  RecordOptions o;
  o.episodes = 2;
  o.gradients = o.integrated = false;
  const Recording r = record(kBaseline, o);
  const rl::LoadedCheckpoint ck = rl::load_checkpoint(kBaseline);
  const auto env = envs::make_env(ck.env);
  const size_t g = r.truth_variables.size();
  ASSERT_EQ(g, 7u);  // 4 physical, masspole, length, force_mag
  EXPECT_EQ(r.truth_variables[1].name, "cart_velocity");
  EXPECT_TRUE(r.truth_variables[1].observed);
  EXPECT_FALSE(r.truth_variables[4].observed);
  ASSERT_EQ(r.truth.size(), g * r.steps);
  std::vector<float> obs(env->observation_size());
  env->reset(o.seed, obs.data());
  int64_t i = 0;
  for (; i < r.steps && r.episode[i] == 0; ++i) {
    const auto truth = env->ground_truth();
    for (size_t v = 0; v < g; ++v) ASSERT_EQ(r.truth[i * g + v], truth[v]) << "step " << i << " variable " << v;
    for (int64_t j = 0; j < r.features; ++j) ASSERT_EQ(r.raw[i * r.features + j], obs[j]);
    env->step(r.action[i], obs.data());
  }
  EXPECT_EQ(i, static_cast<int64_t>(r.episode_rewards[0]));
  // steps.csv carries them exactly (17 significant digits round-trip).
  std::istringstream csv(steps_csv(r));
  std::string header, line;
  std::getline(csv, header);
  std::vector<std::string> names;
  for (std::istringstream h(header); std::getline(h, line, ',');) names.push_back(line);
  const auto first = std::find(names.begin(), names.end(), "state_cart_position") - names.begin();
  ASSERT_LT(first, static_cast<int64_t>(names.size()));
  EXPECT_EQ(names[first + 6], "state_force_mag");
  for (int64_t row = 0; row < 3; ++row) {
    std::getline(csv, line);
    std::vector<std::string> cells;
    for (std::istringstream c(line); std::getline(c, header, ',');) cells.push_back(header);
    for (size_t v = 0; v < g; ++v) EXPECT_EQ(std::stod(cells[first + v]), r.truth[row * g + v]);
  }
  // A masked environment says which variables the agent does not see.
  envs::EnvSettings masked = ck.env;
  masked.options["mask_velocity"] = "true";
  const auto vars = envs::make_env(masked)->ground_truth_variables();
  EXPECT_FALSE(vars[1].observed);
  EXPECT_TRUE(vars[2].observed);
  EXPECT_FALSE(vars[3].observed);
}

models::ModelSpec mlp_spec(int64_t features) {
  models::ModelSpec spec;
  spec.kind = models::ModelKind::kBaseline;
  spec.observation_size = features;
  spec.num_actions = 2;
  return spec;
}

CheckInputs random_inputs(int64_t rows, int64_t t, int64_t f, uint64_t seed) {
  torch::manual_seed(seed);
  return {torch::randn({rows, t, f}), torch::ones({rows, t}), torch::randint(0, 2, {rows}, torch::kLong), {}};
}

SaliencyMaps maps_of(models::ActorCriticImpl& model, const CheckInputs& in, const RecordOptions& o) {
  SaliencyMaps m;
  const size_t n = in.windows.numel();
  if (o.gradients) m.grad_policy.assign(n, 0.f), m.grad_value.assign(n, 0.f);
  if (o.integrated) m.ig_policy.assign(n, 0.f), m.ig_value.assign(n, 0.f);
  saliency_rows(model, in, 0, in.windows.size(0), o, m);
  return m;
}

// A policy that reads exactly one input: deleting the top-1 input by gradient
// already does everything deleting all of them does.
TEST(SanityChecks, DeletionOfAModelThatReadsOneInputDropsAtKOne) {
  torch::manual_seed(3);
  auto model = models::make_model(mlp_spec(4));
  model->eval();
  {
    torch::NoGradGuard no_grad;
    auto params = model->named_parameters();
    torch::Tensor w = *params.find("actor.0.weight");
    for (int64_t j : {0, 1, 3}) w.select(1, j).zero_();  // only input 2 reaches the actor
    params.find("actor.4.weight")->mul_(300.0);          // decisive logits
  }
  CheckInputs in = random_inputs(400, 1, 4, 11);
  in.chosen = std::get<1>(model->forward(in.windows, in.masks).logits.max(-1));
  RecordOptions o;
  o.integrated = false;
  const SaliencyMaps m = maps_of(*model, in, o);
  const auto curves = deletion_curves(*model, in, {{"gradient", &m.grad_policy}}, {0.f, 0.f, 0.f, 0.f}, 5);
  ASSERT_EQ(curves.size(), 2u);
  const auto& grad = curves[0];
  const auto& random = curves[1];
  ASSERT_EQ(grad.ranking, "gradient");
  ASSERT_EQ(random.ranking, "random");
  ASSERT_EQ(grad.flips.size(), 4u);
  EXPECT_GT(grad.flips[0], 0.2);
  EXPECT_GT(grad.drop[0], 0.1);
  for (size_t k = 1; k < 4; ++k) {
    EXPECT_DOUBLE_EQ(grad.flips[k], grad.flips[0]);
    EXPECT_NEAR(grad.drop[k], grad.drop[0], 1e-6);
  }
  EXPECT_LT(random.flips[0], 0.6 * grad.flips[0]);  // a random input is the read one a quarter of the time
  EXPECT_DOUBLE_EQ(random.flips[3], grad.flips[3]);  // all replaced: the same windows
  EXPECT_GT(grad.flip_area, random.flip_area);
}

// Continuous actions (docs/continuous.md): a Gaussian policy's saliency is
// that of the mean, and deletion measures how far the applied action moves.
TEST(SanityChecks, AGaussianPolicyThatReadsOneInputMovesAtKOne) {
  torch::manual_seed(3);
  models::ModelSpec spec = mlp_spec(4);
  spec.num_actions = 1;
  spec.continuous = true;
  spec.action_low = {-2.0};
  spec.action_high = {2.0};
  auto model = models::make_model(spec);
  model->eval();
  {
    torch::NoGradGuard no_grad;
    auto params = model->named_parameters();
    torch::Tensor w = *params.find("actor.0.weight");
    for (int64_t j : {0, 1, 3}) w.select(1, j).zero_();  // only input 2 reaches the mean
    params.find("actor.4.weight")->mul_(300.0);          // means that span the bounds
  }
  CheckInputs in = random_inputs(400, 1, 4, 11);
  in.value_index = 0;
  in.low = -2.0;
  in.high = 2.0;
  RecordOptions o;
  o.integrated = false;
  const SaliencyMaps m = maps_of(*model, in, o);
  // The policy's map is |d mean / d input|: zero on every input but the one read.
  torch::Tensor x = in.windows.clone().requires_grad_(true);
  const torch::Tensor want = torch::autograd::grad({model->forward(x, in.masks).logits.sum()}, {x})[0].abs();
  const torch::Tensor got = torch::from_blob(const_cast<float*>(m.grad_policy.data()), want.sizes());
  EXPECT_TRUE(torch::allclose(got, want, 1e-5, 1e-7));
  EXPECT_EQ(got.select(2, 0).abs().sum().item<double>(), 0.0);
  const auto curves = deletion_curves(*model, in, {{"gradient", &m.grad_policy}}, {0.f, 0.f, 0.f, 0.f}, 5);
  const auto& grad = curves[0];
  const auto& random = curves[1];
  EXPECT_GT(grad.flips[0], 0.2);  // the read input replaced: the action moves past a tenth of its range
  EXPECT_GT(grad.drop[0], 0.05);
  EXPECT_LE(grad.drop[0], 1.0);  // a share of the range
  for (size_t k = 1; k < 4; ++k) EXPECT_NEAR(grad.drop[k], grad.drop[0], 1e-6);
  EXPECT_LT(random.flips[0], 0.6 * grad.flips[0]);
  EXPECT_GT(grad.drop_area, random.drop_area);
}

TEST(Recorder, RecordsAGaussianPolicysValuesAndMeans) {
  const std::string path = short_model1_run("Pendulum-v1", "window", 2, "gaussian");  // window 3
  RecordOptions o;
  o.episodes = 2;
  o.checks = true;
  o.check_samples = 32;
  const Recording r = record(path, o);
  ASSERT_TRUE(r.continuous);
  EXPECT_TRUE(r.action.empty() && r.probs.empty());
  ASSERT_EQ(static_cast<int64_t>(r.action_values.size()), r.steps);
  ASSERT_EQ(r.steps, 400);  // two episodes of 200 steps
  for (int64_t i = 0; i < r.steps; ++i)
    EXPECT_FLOAT_EQ(r.action_values[i], std::clamp(r.mean[i], -2.0f, 2.0f));
  rl::EvaluationRequest req;
  req.episodes = 2;
  req.seed = o.seed;
  EXPECT_EQ(r.episode_rewards, rl::evaluate_checkpoint(path, req).rewards);
  EXPECT_EQ(policy_target(r), "the policy's mean torque");
  EXPECT_EQ(r.checks.deletion.size(), 3u);
  for (const auto& d : r.checks.deletion)
    for (double v : d.drop) EXPECT_TRUE(v >= 0 && v <= 1) << d.ranking;
  RecordOptions bad = o;
  bad.action_value = 1;
  EXPECT_THROW(record(path, bad), io::UsageError);
}

TEST(SanityChecks, RandomisationKeepsAnIdenticalModelAndLosesARandomisedOne) {
  torch::manual_seed(4);
  // 100 inputs: a random MLP's map is nearly the same on every row, so the
  // mean over rows is one correlation of two 100-entry maps (sd about 0.1 when unrelated).
  auto model = models::make_model(mlp_spec(100));
  model->eval();
  const CheckInputs in = random_inputs(128, 1, 100, 12);
  RecordOptions o;
  o.ig_steps = 8;
  const SaliencyMaps trained = maps_of(*model, in, o);
  const auto stages = cascade(*model);
  ASSERT_EQ(stages.size(), 3u);  // the MLPs' three linear layers, output first
  EXPECT_EQ(stages[0].label, "actor.4, critic.4");
  EXPECT_EQ(stages[2].label, "actor.0, critic.0");
  const auto same = randomisation_check(*model, in, trained, {CascadeStage{"nothing", {}}}, o, 1);
  EXPECT_NEAR(same[0].grad_policy.rho, 1.0, 1e-9);
  EXPECT_NEAR(same[0].ig_value.rho, 1.0, 1e-9);
  EXPECT_EQ(same[0].grad_policy.steps, 128);
  const auto cascaded = randomisation_check(*model, in, trained, stages, o, 1);
  ASSERT_EQ(cascaded.size(), 3u);
  EXPECT_LT(std::abs(cascaded.back().grad_policy.rho), 0.3);
  EXPECT_LT(std::abs(cascaded.back().grad_value.rho), 0.3);
  // The same cascade whatever the threads: each layer's draw depends only on the seed and its name.
  RecordOptions one = o;
  one.threads = 1;
  EXPECT_EQ(randomisation_check(*model, in, trained, stages, one, 1).back().grad_policy.rho,
            cascaded.back().grad_policy.rho);
  // The cascade of model4 runs from the heads' output layers down to both paths' GRUs.
  const auto m4 = cascade(*rl::load_checkpoint(kModel4).model);
  EXPECT_EQ(m4.front().label, "actor.out, critic.out");
  EXPECT_EQ(m4.back().label, "bi_gru, uni_gru");
}

}  // namespace
}  // namespace exac::explain
