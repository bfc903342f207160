#pragma once
// CartPole-v1 with Gymnasium's exact semantics, plus the eXActor-Critic
// paper's modifications (observation noise, periodic perturbations, non-linear
// drag) and two of exac's own (velocity masking, a regime schedule).
// Reference: gymnasium/envs/classic_control/cartpole.py; equations and order
// of operations in docs/cartpole.md.
#include <array>
#include <cstdint>
#include <string>
#include <vector>

#include "envs/env.hpp"
#include "src/common/rng.hpp"

namespace exac::envs {

// Physical constants of Gymnasium's CartPole-v1.
inline constexpr double kGravity = 9.8;
inline constexpr double kMassCart = 1.0;
inline constexpr double kMassPole = 0.1;
inline constexpr double kHalfLength = 0.5;  // "length" in Gymnasium: half the pole
inline constexpr double kForceMag = 10.0;
inline constexpr double kTau = 0.02;  // seconds between state updates
inline constexpr double kThetaThreshold = 12.0 * 2.0 * 3.14159265358979323846 / 360.0;
inline constexpr double kXThreshold = 2.4;

// What a regime schedule's numbers count, for one env (docs/user-guide.md,
// "Environments"): its resets (0-based episodes), or its own env steps since
// it was created. Either way a change takes effect at a reset, so that no
// episode changes its dynamics midway: under kSteps at the first reset at or
// after that step.
enum class RegimeClock { kEpisodes, kSteps };

// A parameter change that takes effect from a given point on (by the
// schedule's clock). Non-stationarity across episodes.
struct Regime {
  int64_t at = 0;     // episode or env step, by the clock
  std::string param;  // "masspole", "length" or "force_mag"
  double value = 0.0;
};

// Parses "AT:PARAM=VALUE;AT:PARAM=VALUE" (empty string: none), AT an episode
// or a step by the clock (which only names it in messages). Throws
// std::invalid_argument naming the bad entry.
std::vector<Regime> parse_regimes(const std::string& text, RegimeClock clock = RegimeClock::kEpisodes);
std::string format_regimes(const std::vector<Regime>& regimes);
// "episodes" or "steps"; throws std::invalid_argument naming anything else.
RegimeClock parse_regime_clock(const std::string& text);

struct CartPoleOptions {
  double noise_std = 0.0;         // sigma of Gaussian noise added to each observation
  double perturb_pos_amp = 0.0;   // A of P(t) = A sin(2 pi f t) on cart position (m)
  double perturb_vel_amp = 0.0;   // A of P(t) on cart velocity (m/s)
  double perturb_freq_min = 0.1;  // f ~ U[min, max] Hz, drawn per episode
  double perturb_freq_max = 1.0;
  double drag_coef = 0.0;      // C_d of F_d = -C_d v |v| (N s^2 / m^2)
  bool mask_velocity = false;  // observe only (x, theta)
  int64_t max_episode_steps = 500;
  std::vector<Regime> regimes;
  RegimeClock regime_clock = RegimeClock::kEpisodes;
  void validate() const;  // throws std::invalid_argument naming the option
  // From resolved settings (the common options and those of options() below).
  static CartPoleOptions from(const EnvSettings& settings);
};

class CartPole final : public Env {
 public:
  static constexpr const char* kFamily = "CartPole";
  // CartPole's own options, beyond CommonOptions, with Gymnasium's defaults.
  static std::vector<OptionSpec> options();

  explicit CartPole(CartPoleOptions options = {}, uint64_t seed = 0);
  CartPole(const EnvSettings& settings, uint64_t seed) : CartPole(CartPoleOptions::from(settings), seed) {}

  int observation_size() const override { return options_.mask_velocity ? 2 : 4; }
  std::vector<std::string> observation_names() const override;
  std::vector<std::string> action_names() const override { return {"push_left", "push_right"}; }
  std::vector<std::string> state_names() const override {
    return {"cart_position", "cart_velocity", "pole_angle", "pole_angular_velocity"};
  }

  void reset(uint64_t seed, float* observation) override;
  // x, x_dot, theta, theta_dot ~ U(-0.05, 0.05).
  void reset(float* observation) override;
  // physical: x, x_dot, theta, theta_dot.
  void reset_to(const std::vector<double>& physical, float* observation) override;
  // action in {0, 1}.
  StepResult step(int action, float* observation) override;

  int64_t time_limit() const override { return options_.max_episode_steps; }
  std::vector<double> physical_state() const override {
    return {state_.physical.begin(), state_.physical.end()};
  }
  // The state, then masspole, length and force_mag in force (regimes change them).
  std::vector<GroundTruthVariable> ground_truth_variables() const override;
  std::vector<double> ground_truth() const override;
  int64_t regime() const override { return regime_; }
  // "regimes" becomes "0:masspole=M;0:length=L;0:force_mag=F" of the current episode.
  EnvSettings settings_in_force(const EnvSettings& own) const override;
  // extra: [perturbation frequency of this episode (Hz)].
  EnvState state() const override;
  void set_state(const EnvState& state) override;

  // Current (possibly regime-changed) physical parameters.
  double masspole() const { return masspole_; }
  double length() const { return length_; }
  double force_mag() const { return force_mag_; }

 private:
  void begin_episode();
  // The parameters of the schedule at clock value `now` (an episode index or a lifetime step).
  void apply_regimes(int64_t now);
  // The clock value at the reset that starts the next episode.
  int64_t regime_clock_now() const {
    return options_.regime_clock == RegimeClock::kSteps ? state_.lifetime_steps : state_.episodes;
  }
  void observe(float* observation);
  // Bounded perturbation offset at step k of the episode: [position, velocity].
  std::array<double, 2> offset(int64_t k) const;

  struct State {
    std::array<double, 4> physical{};  // x, x_dot, theta, theta_dot (perturbation included)
    int64_t steps = 0;
    int64_t episodes = 0;
    int64_t lifetime_steps = 0;  // env steps since construction (the step clock of regimes)
    double frequency = 0.0;  // perturbation frequency of this episode (Hz)
    bool needs_reset = true;
  };
  CartPoleOptions options_;
  State state_;
  Rng rng_;
  std::array<double, 2> offset_now_{};  // offset(state_.steps), derived: saves a sine per step
  double masspole_ = kMassPole, length_ = kHalfLength, force_mag_ = kForceMag;
  int64_t regime_ = 0;  // distinct regime episodes applied (derived, as the parameters)
  double total_mass_ = kMassPole + kMassCart, polemass_length_ = kMassPole * kHalfLength;
};

}  // namespace exac::envs
