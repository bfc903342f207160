// Recording, saliency (against finite differences), integrated gradients
// (completeness), the Eigen/LibTorch layout, and the report's files.
#include <gtest/gtest.h>
#include <torch/torch.h>

#include <filesystem>
#include <fstream>
#include <nlohmann/json.hpp>
#include <regex>

#include "src/explain/analysis.hpp"
#include "src/explain/recorder.hpp"
#include "src/explain/report.hpp"
#include "src/io/files.hpp"
#include "src/rl/checkpoint.hpp"
#include "src/rl/evaluation.hpp"
#include "src/rl/trainer.hpp"
#include "tests/test_util.hpp"

namespace exac::explain {
namespace {

const std::string kModel4 = std::string(EXAC_SOURCE_DIR) + "/weights/model4-challenging.pt";
const std::string kBaseline = std::string(EXAC_SOURCE_DIR) + "/weights/baseline-challenging.pt";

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
  const Recording r = record(kBaseline, o);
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
    // The recording's value and probabilities are the model's on this window.
    {
      torch::NoGradGuard ng;
      const auto out = model->forward(x, m);
      EXPECT_NEAR(out.value[0].item<double>(), r.value[i], 1e-3);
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
  }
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
  // Saliency shares sum to 1 per column.
  const auto sal = nlohmann::json::parse(io::read_file(o.out + "/saliency.json"));
  double sum = 0;
  for (double v : sal.at("gradient").at("policy")) sum += v;
  EXPECT_NEAR(sum, 1.0, 1e-9);
}

}  // namespace
}  // namespace exac::explain
