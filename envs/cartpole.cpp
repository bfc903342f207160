#include "envs/cartpole.hpp"

#include <algorithm>
#include <cerrno>
#include <charconv>
#include <cmath>
#include <cstdint>
#include <cstdlib>
#include <limits>
#include <sstream>
#include <stdexcept>

namespace exac::envs {
namespace {
constexpr double kTwoPi = 2.0 * 3.14159265358979323846;

void require(bool ok, const std::string& message) {
  if (!ok) throw std::invalid_argument(message);
}
}  // namespace

std::vector<Regime> parse_regimes(const std::string& text, RegimeClock clock) {
  const bool by_steps = clock == RegimeClock::kSteps;
  const std::string unit = by_steps ? "step" : "episode";
  std::vector<Regime> out;
  std::stringstream entries(text);
  std::string entry;
  while (std::getline(entries, entry, ';')) {
    if (entry.find_first_not_of(" \t") == std::string::npos) continue;
    const auto colon = entry.find(':');
    const auto eq = entry.find('=');
    require(colon != std::string::npos && eq != std::string::npos && colon < eq,
            "regime '" + entry + "': expected " + (by_steps ? "STEP" : "EPISODE") + ":PARAM=VALUE");
    Regime r;
    std::string at = entry.substr(0, colon);
    r.param = entry.substr(colon + 1, eq - colon - 1);
    std::string val = entry.substr(eq + 1);
    char* end = nullptr;
    errno = 0;
    r.at = std::strtoll(at.c_str(), &end, 10);
    require(!at.empty() && *end == '\0' && r.at >= 0 && errno != ERANGE,
            "regime '" + entry + "': " + unit + " must be an integer in [0, " +
                std::to_string(std::numeric_limits<int64_t>::max()) + "]");
    r.value = std::strtod(val.c_str(), &end);
    require(r.param == "masspole" || r.param == "length" || r.param == "force_mag",
            "regime '" + entry + "': parameter must be masspole, length or force_mag");
    // A negative force_mag reverses the push (the actions swap their effect): a shift that a
    // converged policy cannot absorb, where no positive value we tried unsettles it
    // (docs/studies/switching-cyclic/PLAN.md). Masses and lengths stay positive.
    const bool reversible = r.param == "force_mag";
    require(
        !val.empty() && *end == '\0' && std::isfinite(r.value) && (reversible ? r.value != 0 : r.value > 0),
        "regime '" + entry + "': value must be " +
            (reversible ? "a non-zero number (negative reverses the push)" : "a positive number"));
    for (const auto& earlier : out) {
      if (earlier.at != r.at || earlier.param != r.param) continue;
      const std::string was = format_regimes({earlier});
      require(false, "regime '" + entry + "': " + r.param + " is already set at " + unit + " " +
                         std::to_string(r.at) + " (to " + was.substr(was.find('=') + 1) +
                         "); give each parameter one value per " + unit);
    }
    out.push_back(r);
  }
  return out;
}

std::string format_regimes(const std::vector<Regime>& regimes) {
  std::string out;
  for (size_t i = 0; i < regimes.size(); ++i) {
    char buf[64];
    const auto res = std::to_chars(buf, buf + sizeof(buf), regimes[i].value);
    out += (i ? ";" : "") + std::to_string(regimes[i].at) + ":" + regimes[i].param + "=" +
           std::string(buf, res.ptr);
  }
  return out;
}

RegimeClock parse_regime_clock(const std::string& text) {
  if (text == "episodes") return RegimeClock::kEpisodes;
  if (text == "steps") return RegimeClock::kSteps;
  throw std::invalid_argument("regime_clock must be 'episodes' or 'steps', got '" + text + "'");
}

void CartPoleOptions::validate() const {
  auto finite_nonneg = [](double v, const char* name) {
    require(std::isfinite(v) && v >= 0,
            std::string(name) + " must be a finite number >= 0, got " + std::to_string(v));
  };
  finite_nonneg(noise_std, "noise_std");
  finite_nonneg(perturb_pos_amp, "perturb_pos_amp");
  finite_nonneg(perturb_vel_amp, "perturb_vel_amp");
  finite_nonneg(perturb_freq_min, "perturb_freq_min");
  finite_nonneg(perturb_freq_max, "perturb_freq_max");
  finite_nonneg(drag_coef, "drag_coef");
  require(perturb_freq_min <= perturb_freq_max, "perturb_freq_min must be <= perturb_freq_max, got " +
                                                    std::to_string(perturb_freq_min) + " > " +
                                                    std::to_string(perturb_freq_max));
  require(max_episode_steps > 0, "max_episode_steps must be > 0, got " + std::to_string(max_episode_steps));
}

CartPoleOptions CartPoleOptions::from(const EnvSettings& settings) {
  const CommonOptions common = CommonOptions::from(settings);
  CartPoleOptions o;
  o.noise_std = common.noise_std;
  o.mask_velocity = common.mask_velocity;
  o.max_episode_steps = common.max_episode_steps;
  o.perturb_pos_amp = settings.number("perturb_pos_amp");
  o.perturb_vel_amp = settings.number("perturb_vel_amp");
  o.perturb_freq_min = settings.number("perturb_freq_min");
  o.perturb_freq_max = settings.number("perturb_freq_max");
  o.drag_coef = settings.number("drag_coef");
  o.regime_clock = parse_regime_clock(settings.text("regime_clock"));
  try {
    o.regimes = parse_regimes(settings.text("regimes"), o.regime_clock);
  } catch (const std::invalid_argument& e) {
    throw std::invalid_argument(std::string("regimes: ") + e.what());
  }
  return o;
}

std::vector<OptionSpec> CartPole::options() {
  using T = OptionType;
  return {
      {"perturb_pos_amp", T::kDouble, "amplitude A (m) of P(t) = A sin(2 pi f t) on cart position", "0"},
      {"perturb_vel_amp", T::kDouble, "amplitude A (m/s) of P(t) on cart velocity", "0"},
      {"perturb_freq_min", T::kDouble, "lower bound (Hz) of f ~ U[min, max], per episode", "0.1"},
      {"perturb_freq_max", T::kDouble, "upper bound (Hz) of f ~ U[min, max], per episode", "1"},
      {"drag_coef", T::kDouble, "C_d of the drag force F_d = -C_d v |v| added to F", "0"},
      {"regimes", T::kString,
       "parameter schedule 'AT:PARAM=VALUE;...' (PARAM: masspole, length, force_mag; "
       "a negative force_mag reverses the push; AT by regime_clock)",
       ""},
      {"regime_clock", T::kString,
       "what AT in regimes counts: 'episodes' (this env's resets from 0) or 'steps' (this env's "
       "own env steps; a change starts at the first reset at or after it)",
       "episodes"},
  };
}

CartPole::CartPole(CartPoleOptions options, uint64_t seed) : options_(std::move(options)), rng_(seed) {
  options_.validate();
}

std::array<double, 2> CartPole::offset(int64_t k) const {
  if (options_.perturb_pos_amp == 0.0 && options_.perturb_vel_amp == 0.0) return {0.0, 0.0};
  const double s = std::sin(kTwoPi * state_.frequency * static_cast<double>(k) * kTau);
  return {options_.perturb_pos_amp * s, options_.perturb_vel_amp * s};
}

void CartPole::apply_regimes(int64_t now) {
  masspole_ = kMassPole;
  length_ = kHalfLength;
  force_mag_ = kForceMag;
  std::vector<int64_t> applied;
  for (const auto& r : options_.regimes) {
    if (r.at > now) continue;
    if (std::find(applied.begin(), applied.end(), r.at) == applied.end()) applied.push_back(r.at);
    if (r.param == "masspole") masspole_ = r.value;
    if (r.param == "length") length_ = r.value;
    if (r.param == "force_mag") force_mag_ = r.value;
  }
  regime_ = static_cast<int64_t>(applied.size());
  total_mass_ = masspole_ + kMassCart;
  polemass_length_ = masspole_ * length_;
}

void CartPole::begin_episode() {
  apply_regimes(regime_clock_now());
  state_.steps = 0;
  state_.needs_reset = false;
  // Drawn on every reset (even with perturbations off) so that switching an
  // option does not shift the rest of the random stream.
  state_.frequency = rng_.uniform(options_.perturb_freq_min, options_.perturb_freq_max);
  offset_now_ = offset(0);
  ++state_.episodes;
}

void CartPole::reset(uint64_t seed, float* observation) {
  rng_.seed_with(seed);
  reset(observation);
}

void CartPole::reset(float* observation) {
  for (auto& v : state_.physical) v = rng_.uniform(-0.05, 0.05);
  begin_episode();
  observe(observation);
}

void CartPole::reset_to(const std::vector<double>& physical, float* observation) {
  check_initial_state(physical, state_.physical.size());
  std::copy(physical.begin(), physical.end(), state_.physical.begin());
  begin_episode();
  observe(observation);
}

StepResult CartPole::step(int action, float* observation) {
  if (state_.needs_reset || action < 0 || action > 1)  // the checks out of line only when they fail
    check_step("CartPole", state_.needs_reset, state_.episodes, action, 2);

  auto& [x, x_dot, theta, theta_dot] = state_.physical;
  double force = action == 1 ? force_mag_ : -force_mag_;
  force += -options_.drag_coef * x_dot * std::abs(x_dot);  // non-linear drag joins F

  const double costheta = std::cos(theta);
  const double sintheta = std::sin(theta);
  const double temp = (force + polemass_length_ * (theta_dot * theta_dot) * sintheta) / total_mass_;
  const double thetaacc = (kGravity * sintheta - costheta * temp) /
                          (length_ * (4.0 / 3.0 - masspole_ * (costheta * costheta) / total_mass_));
  const double xacc = temp - polemass_length_ * thetaacc * costheta / total_mass_;
  x = x + kTau * x_dot;  // Euler, as Gymnasium's default kinematics_integrator
  x_dot = x_dot + kTau * xacc;
  theta = theta + kTau * theta_dot;
  theta_dot = theta_dot + kTau * thetaacc;

  // Periodic perturbation as a bounded offset: the offset of the previous
  // step is taken out and the current one put in, so the injected terms
  // telescope and the state never carries more than one offset, |P(t)| <= A.
  const auto prev = offset_now_;
  ++state_.steps;
  ++state_.lifetime_steps;
  const auto cur = offset(state_.steps);
  offset_now_ = cur;
  x += cur[0] - prev[0];
  x_dot += cur[1] - prev[1];

  StepResult r;
  r.reward = 1.0;
  r.terminated = x < -kXThreshold || x > kXThreshold || theta < -kThetaThreshold || theta > kThetaThreshold;
  r.truncated = state_.steps >= options_.max_episode_steps;
  state_.needs_reset = r.terminated || r.truncated;
  observe(observation);
  return r;
}

std::vector<GroundTruthVariable> CartPole::ground_truth_variables() const {
  auto v = state_variables(state_names(), {false, true, false, true}, options_.mask_velocity);
  for (const char* p : {"masspole", "length", "force_mag"}) v.push_back({p, false});
  return v;
}

std::vector<double> CartPole::ground_truth() const {
  return {state_.physical[0], state_.physical[1], state_.physical[2], state_.physical[3],
          masspole_,          length_,            force_mag_};
}

EnvSettings CartPole::settings_in_force(const EnvSettings& own) const {
  EnvSettings now = own;
  if (!options_.regimes.empty())
    now.options["regimes"] =
        format_regimes({{0, "masspole", masspole_}, {0, "length", length_}, {0, "force_mag", force_mag_}});
  return now;
}

std::vector<std::string> CartPole::observation_names() const {
  if (options_.mask_velocity) return {"cart_position", "pole_angle"};
  return {"cart_position", "cart_velocity", "pole_angle", "pole_angular_velocity"};
}

void CartPole::observe(float* observation) {
  const auto& s = state_.physical;
  const double sigma = options_.noise_std;
  auto noisy = [&](double v) { return static_cast<float>(sigma > 0.0 ? v + sigma * rng_.normal() : v); };
  if (options_.mask_velocity) {
    observation[0] = noisy(s[0]);
    observation[1] = noisy(s[2]);
  } else {
    for (int i = 0; i < 4; ++i) observation[i] = noisy(s[i]);
  }
}

EnvState CartPole::state() const {
  EnvState st;
  st.physical.assign(state_.physical.begin(), state_.physical.end());
  st.extra = {state_.frequency};
  st.steps = state_.steps;
  st.episodes = state_.episodes;
  st.lifetime_steps = state_.lifetime_steps;
  st.needs_reset = state_.needs_reset;
  st.rng = rng_.state();
  return st;
}

void CartPole::set_state(const EnvState& state) {
  if (state.physical.size() != state_.physical.size() || state.extra.size() != 1)
    throw std::invalid_argument("CartPole: saved state must have 4 physical values and 1 extra, got " +
                                std::to_string(state.physical.size()) + " and " +
                                std::to_string(state.extra.size()));
  std::copy(state.physical.begin(), state.physical.end(), state_.physical.begin());
  state_.frequency = state.extra[0];
  state_.steps = state.steps;
  state_.episodes = state.episodes;
  state_.lifetime_steps = state.lifetime_steps;
  state_.needs_reset = state.needs_reset;
  rng_.set_state(state.rng);
  offset_now_ = offset(state_.steps);
  // Parameters of the episode in progress: regimes are applied at the reset
  // that started it, when the episode count was one lower and the lifetime
  // step count lower by the episode's steps.
  const bool by_steps = options_.regime_clock == RegimeClock::kSteps;
  if (state_.episodes == 0)
    apply_regimes(0);
  else
    apply_regimes(by_steps ? state_.lifetime_steps - state_.steps : state_.episodes - 1);
}

}  // namespace exac::envs
