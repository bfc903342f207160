// Returns, GAE and z-scores against worked examples.
#include <gtest/gtest.h>

#include <cmath>
#include <stdexcept>

#include "src/rl/returns.hpp"

namespace exac::rl {
namespace {

TEST(Returns, DiscountedMonteCarlo) {
  // gamma 0.5: R2 = 1, R1 = 1 + 0.5, R0 = 1 + 0.5 * 1.5.
  EXPECT_EQ(discounted_returns({1, 1, 1}, 0.5), (std::vector<float>{1.75f, 1.5f, 1.0f}));
  // Truncated: bootstrap V(s_T) = 4 -> R2 = 1 + 0.5 * 4 = 3, R1 = 2.5, R0 = 2.25.
  EXPECT_EQ(discounted_returns({1, 1, 1}, 0.5, 4.0), (std::vector<float>{2.25f, 2.5f, 3.0f}));
}

TEST(Returns, GaeWorkedExampleWithTerminationAndTruncation) {
  // One env, 4 steps, gamma 0.9, lambda 0.5.
  // t=0: normal, t=1: terminated, t=2: normal, t=3: truncated (final value 2).
  const float r[4] = {1, 1, 1, 1};
  const float v[4] = {0.5f, 0.2f, 0.4f, 0.3f};
  const float nv[4] = {0.2f, 99.0f /* ignored: terminated */, 0.3f, 2.0f};
  const uint8_t term[4] = {0, 1, 0, 0};
  const uint8_t end[4] = {0, 1, 0, 1};
  float adv[4], ret[4];
  gae(4, 1, 0.9, 0.5, r, v, nv, term, end, adv, ret);
  // By hand: d3 = 1 + 0.9*2 - 0.3 = 2.5, A3 = 2.5
  //          d2 = 1 + 0.9*0.3 - 0.4 = 0.87, A2 = 0.87 + 0.45*2.5 = 1.995
  //          d1 = 1 - 0.2 = 0.8, A1 = 0.8 (episode ended)
  //          d0 = 1 + 0.9*0.2 - 0.5 = 0.68, A0 = 0.68 + 0.45*0.8 = 1.04
  EXPECT_NEAR(adv[3], 2.5, 1e-6);
  EXPECT_NEAR(adv[2], 1.995, 1e-6);
  EXPECT_NEAR(adv[1], 0.8, 1e-6);
  EXPECT_NEAR(adv[0], 1.04, 1e-6);
  for (int k = 0; k < 4; ++k) EXPECT_NEAR(ret[k], adv[k] + v[k], 1e-6);
}

TEST(Returns, GaeWithLambdaOneIsMonteCarloMinusValue) {
  // eq. 22: A_t = R_t - V(s_t) over a whole terminated episode.
  const std::vector<float> r = {1, 0, 2, 1};
  const float v[4] = {0.1f, 0.7f, -0.3f, 0.2f};
  float nv[4] = {v[1], v[2], v[3], 0.0f};
  const uint8_t term[4] = {0, 0, 0, 1};
  float adv[4], ret[4];
  gae(4, 1, 0.95, 1.0, r.data(), v, nv, term, term, adv, ret);
  const auto mc = discounted_returns(r, 0.95);
  for (int k = 0; k < 4; ++k) {
    EXPECT_NEAR(ret[k], mc[k], 1e-5);
    EXPECT_NEAR(adv[k], mc[k] - v[k], 1e-5);
  }
}

TEST(Returns, GaeIsTimeMajorAcrossEnvs) {
  // Two envs interleaved: env 1's values must not leak into env 0.
  const float r[4] = {1, 10, 1, 10};
  const float v[4] = {0, 0, 0, 0};
  const float nv[4] = {0, 0, 0, 0};
  const uint8_t none[4] = {0, 0, 0, 0};
  float adv[4], ret[4];
  gae(2, 2, 1.0, 1.0, r, v, nv, none, none, adv, ret);
  EXPECT_FLOAT_EQ(adv[0], 2.0f);   // env 0, t 0: 1 + 1
  EXPECT_FLOAT_EQ(adv[1], 20.0f);  // env 1, t 0: 10 + 10
}

TEST(Returns, MonteCarloFitAgainstAWorkedExample) {
  // gamma 0.5, tolerance 0.25: a truncated episode's step counts 2 or more steps before its end.
  // A terminates after rewards 1, 1 (returns 1.5, 1; every step counts). B is truncated after
  // rewards 2, 2, 2; nothing is bootstrapped (its 100 is ignored): returns 3.5, 3 at its first
  // two steps, the third is too near the end. C, truncated after one step, has no step counted.
  const ValueTrace a{{1.5f, 1.0f}, {1, 1}, false, 0.0f};
  const ValueTrace b{{3.0f, 3.0f, 9.0f}, {2, 2, 2}, true, 100.0f};
  const ValueTrace c{{5.0f}, {1}, true, 5.0f};
  const MonteCarloFit f = monte_carlo_fit({a, b, c}, 0.5, 1.0, 0.25);
  EXPECT_EQ(f.horizon, 2);
  EXPECT_EQ(f.steps, 4);
  EXPECT_EQ(f.episodes, 2);
  EXPECT_EQ(f.terminated_episodes, 1);
  EXPECT_NEAR(f.mean_return, 2.25, 1e-9);  // returns 1.5, 1, 3.5, 3 against values 1.5, 1, 3, 3
  EXPECT_NEAR(f.mean_value, 2.125, 1e-9);
  EXPECT_NEAR(f.r_squared, 1.0 - 0.25 / 4.25, 1e-9);  // sum (R - V)^2 0.25, sum (R - mean R)^2 4.25
  EXPECT_NEAR(f.explained_variance, 1.0 - 0.1875 / 4.25, 1e-9);  // the errors' spread about their mean 0.125
  EXPECT_NEAR(f.rmse, 0.25, 1e-9);
  EXPECT_NEAR(f.constant_rmse, std::sqrt(4.25 / 4), 1e-9);
  EXPECT_NEAR(f.mean_abs_error, 0.125, 1e-9);
  EXPECT_NEAR(f.constant_mean_abs_error, 1.0, 1e-9);

  // Values scaled back before the fit, as value_fit does.
  const ValueTrace a2{{0.75f, 0.5f}, {1, 1}, false, 0.0f};
  EXPECT_NEAR(monte_carlo_fit({a2}, 0.5, 2.0, 0.25).r_squared, 1.0, 1e-9);

  // The constant predictor scores 0; a critic off by a constant explains the variance but loses to it.
  const ValueTrace mean_critic{{1.25f, 1.25f}, {1, 1}, false, 0.0f};
  EXPECT_NEAR(monte_carlo_fit({mean_critic}, 0.5, 1.0, 0.25).r_squared, 0.0, 1e-9);
  const ValueTrace biased{{2.5f, 2.0f}, {1, 1}, false, 0.0f};
  const MonteCarloFit off = monte_carlo_fit({biased}, 0.5, 1.0, 0.25);
  EXPECT_NEAR(off.explained_variance, 1.0, 1e-9);
  EXPECT_NEAR(off.r_squared, 1.0 - 2.0 / 0.125, 1e-9);  // errors 1, 1 against deviations 0.25, 0.25

  // With gamma 0.99 and the default 1%, a 500-step truncated episode counts its first 42 steps.
  const ValueTrace long_one{std::vector<float>(500, 50.0f), std::vector<float>(500, 1.0f), true, 99.0f};
  const MonteCarloFit cartpole = monte_carlo_fit({long_one}, 0.99);
  EXPECT_EQ(cartpole.horizon, 459);  // 0.99^459 <= 0.01 < 0.99^458
  EXPECT_EQ(cartpole.steps, 42);
  EXPECT_EQ(cartpole.terminated_episodes, 0);

  // Nothing counts: NaN, not a number made of nothing. Undiscounted, no truncated step counts.
  EXPECT_TRUE(std::isnan(monte_carlo_fit({c}, 0.5, 1.0, 0.25).r_squared));
  EXPECT_EQ(monte_carlo_fit({b}, 1.0).steps, 0);
  EXPECT_EQ(monte_carlo_fit({a, b}, 1.0).steps, 2);
  // Returns all the same leave nothing to explain.
  const ValueTrace flat{{3.0f, 2.0f}, {0, 0}, false, 0.0f};
  EXPECT_TRUE(std::isnan(monte_carlo_fit({flat}, 0.5).r_squared));
  EXPECT_NEAR(monte_carlo_fit({flat}, 0.5).rmse, std::sqrt(6.5), 1e-9);

  EXPECT_THROW(monte_carlo_fit({a}, 0.0), std::invalid_argument);
  EXPECT_THROW(monte_carlo_fit({a}, 0.5, 1.0, 1.0), std::invalid_argument);
  EXPECT_THROW(monte_carlo_fit({ValueTrace{{1.0f}, {1, 1}, false, 0.0f}}, 0.5), std::invalid_argument);
}

TEST(Returns, ValueFitAgainstAWorkedExample) {
  // Episode A terminates after rewards 1, 1: returns 1.5, 1 (gamma 0.5).
  // Episode B is truncated after reward 2 with V(final) = 2: return 2 + 0.5 * 2 = 3.
  ValueTrace a{{1.5f, 1.0f}, {1, 1}, false, 0.0f};
  ValueTrace b{{2.0f}, {2}, true, 2.0f};
  const ValueFit exact = value_fit({a, b}, 0.5);
  EXPECT_EQ(exact.steps, 3);
  EXPECT_NEAR(exact.mean_return, 5.5 / 3, 1e-6);
  EXPECT_NEAR(exact.mean_abs_error, 1.0 / 3, 1e-6);  // only B is off, by 1
  EXPECT_NEAR(exact.explained_variance, 1.0 - (2.0 / 9) / (13.0 / 18), 1e-6);  // Var[R - V] 2/9, Var[R] 13/18

  // A critic that learnt scaled returns (values halved) fits exactly once scaled back.
  ValueTrace a2{{0.75f, 0.5f}, {1, 1}, false, 0.0f};
  ValueTrace b2{{1.5f}, {2}, true, 1.0f};  // R = 2 + 0.5 * (2 * 1.0) = 3
  const ValueFit scaled = value_fit({a2, b2}, 0.5, 2.0);
  EXPECT_NEAR(scaled.explained_variance, 1.0, 1e-6);
  EXPECT_NEAR(scaled.correlation, 1.0, 1e-6);
  EXPECT_NEAR(scaled.mean_abs_error, 0.0, 1e-6);
  EXPECT_NEAR(scaled.mean_value, scaled.mean_return, 1e-6);

  // A constant critic explains nothing and correlates with nothing.
  ValueTrace c{{1.0f, 1.0f}, {1, 1}, false, 0.0f};
  const ValueFit flat = value_fit({c, ValueTrace{{1.0f}, {2}, true, 2.0f}}, 0.5);
  EXPECT_NEAR(flat.explained_variance, 0.0, 1e-6);
  EXPECT_EQ(flat.correlation, 0.0);

  // Returns that are all the same leave nothing to explain: NaN, not a ratio of rounding noise.
  ValueTrace same{{3.0f, 2.9f}, {1.5f, 1.5f}, true, 3.0f};  // R = 1.5 + 0.5 * 3 = 3 at both steps
  const ValueFit constant = value_fit({same}, 0.5);
  EXPECT_TRUE(std::isnan(constant.explained_variance));
  EXPECT_NEAR(constant.mean_abs_error, 0.05, 1e-6);

  // Values and rewards that do not pair up are a programming error.
  EXPECT_THROW(value_fit({ValueTrace{{1.0f}, {1, 1}, false, 0.0f}}, 0.5), std::invalid_argument);
  EXPECT_EQ(value_fit({}, 0.5).steps, 0);
}

TEST(Returns, ZScore) {
  float x[4] = {1, 2, 3, 4};
  zscore(x, 4);
  const double sd = std::sqrt(1.25);
  EXPECT_NEAR(x[0], -1.5 / sd, 1e-6);
  EXPECT_NEAR(x[3], 1.5 / sd, 1e-6);
  float c[3] = {5, 5, 5};
  zscore(c, 3);
  for (float v : c) EXPECT_EQ(v, 0.0f);
  float one[1] = {7};
  zscore(one, 1);
  EXPECT_EQ(one[0], 0.0f);
}

}  // namespace
}  // namespace exac::rl
