// exac's Python extension, `exac._exac`: the native environments (envs/) at
// C++ speed, stepped in batches with NumPy arrays and the GIL released while
// C++ works, as EnvPool does. The Gymnasium-facing classes (spaces, info
// dicts, make) are Python, in src/python/exac/__init__.py; this file is the
// fast core they wrap. docs/python.md is the user's guide.
//
// Errors: the core's std::invalid_argument (a bad option, an action out of
// range) arrives as ValueError, std::logic_error (a step before reset or past
// an episode's end) as RuntimeError; shapes and dtypes are checked here and
// raise ValueError or TypeError naming what was wrong.
#include <pybind11/numpy.h>
#include <pybind11/pybind11.h>
#include <pybind11/stl.h>

#include <cmath>
#include <cstdint>
#include <map>
#include <memory>
#include <optional>
#include <stdexcept>
#include <string>
#include <vector>

#include "envs/env.hpp"
#include "envs/registry.hpp"
#include "src/common/rng.hpp"
#include "src/version.hpp"

namespace py = pybind11;

namespace exac::python {
namespace {

using FloatArray = py::array_t<float, py::array::c_style>;

envs::EnvSettings settings_for(const std::string& id, const std::map<std::string, std::string>& options) {
  if (options.count("normalize"))
    throw std::invalid_argument(
        "normalize is applied by exac's agents, not by the environment; for a normalised observation wrap "
        "the environment (gymnasium.wrappers.NormalizeObservation)");
  return envs::resolve_env(id, options);
}

// Integer actions of shape [n] from any integer NumPy array (or a list); floats are refused, as
// Gymnasium's Discrete and MultiDiscrete spaces do not contain them.
std::vector<int> integer_actions(const py::handle& actions, int64_t n, int64_t num_actions) {
  const py::array a = py::array::ensure(actions);
  if (!a) throw py::type_error("actions must be an array of integers");
  const char kind = a.dtype().kind();
  if (kind != 'i' && kind != 'u')
    throw py::type_error("actions must be integers (Discrete), got dtype " +
                         py::str(a.dtype()).cast<std::string>());
  if (a.ndim() != 1 || a.shape(0) != n)
    throw py::value_error(
        "actions must have shape (" + std::to_string(n) + ",), got " +
        py::str(py::tuple(py::cast(std::vector<py::ssize_t>(a.shape(), a.shape() + a.ndim()))))
            .cast<std::string>());
  const auto as64 = py::array_t<int64_t, py::array::c_style | py::array::forcecast>::ensure(a);
  std::vector<int> out(static_cast<size_t>(n));
  const int64_t* p = as64.data();
  for (int64_t i = 0; i < n; ++i) {
    if (p[i] < 0 || p[i] >= num_actions)
      throw py::value_error("action " + std::to_string(p[i]) + " of env " + std::to_string(i) +
                            " is out of range: the actions are 0 to " + std::to_string(num_actions - 1));
    out[static_cast<size_t>(i)] = static_cast<int>(p[i]);
  }
  return out;
}

// Continuous actions of shape [rows, size] ([size] for one env: single) as doubles: any real
// array; values must be finite (outside the bounds is the environment's to clip, as Gymnasium's do).
std::vector<double> real_actions(const py::handle& actions, int64_t rows, int64_t size, bool single) {
  const py::array a = py::array::ensure(actions);
  if (!a) throw py::type_error("actions must be an array of numbers");
  const char kind = a.dtype().kind();
  if (kind != 'f' && kind != 'i' && kind != 'u')
    throw py::type_error("actions must be numbers (Box), got dtype " +
                         py::str(a.dtype()).cast<std::string>());
  const bool fits = single ? (a.ndim() == 1 && a.shape(0) == size)
                           : (a.ndim() == 2 && a.shape(0) == rows && a.shape(1) == size);
  if (!fits)
    throw py::value_error(
        "actions must have shape " +
        (single ? "(" + std::to_string(size) + ",)"
                : "(" + std::to_string(rows) + ", " + std::to_string(size) + ")") +
        ", got " +
        py::str(py::tuple(py::cast(std::vector<py::ssize_t>(a.shape(), a.shape() + a.ndim()))))
            .cast<std::string>());
  const auto d = py::array_t<double, py::array::c_style | py::array::forcecast>::ensure(a);
  std::vector<double> out(d.data(), d.data() + d.size());
  for (size_t i = 0; i < out.size(); ++i)
    if (!std::isfinite(out[i]))
      throw py::value_error("action value " + std::to_string(i % size) +
                            (single ? "" : " of env " + std::to_string(i / size)) + " is not finite");
  return out;
}

// One environment: Gymnasium's Env methods on an exac env.
class SingleEnv {
 public:
  SingleEnv(const std::string& id, uint64_t seed, const std::map<std::string, std::string>& options)
      : settings_(settings_for(id, options)), env_(envs::make_env(settings_, seed)), seed_(seed) {}

  // The first reset without a seed uses the seed given at construction (the env was seeded with it).
  FloatArray reset(std::optional<uint64_t> seed) {
    FloatArray obs(env_->observation_size());
    if (seed)
      env_->reset(*seed, obs.mutable_data());
    else
      env_->reset(obs.mutable_data());
    return obs;
  }

  py::tuple step(int64_t action) {
    if (action < INT32_MIN || action > INT32_MAX)
      throw py::value_error("action " + std::to_string(action) + " is out of range");
    FloatArray obs(env_->observation_size());
    const envs::StepResult r = env_->step(static_cast<int>(action), obs.mutable_data());
    return py::make_tuple(obs, r.reward, r.terminated, r.truncated);
  }

  py::tuple step_continuous(const py::handle& action) {
    const std::vector<double> a = real_actions(action, 1, env_->num_actions(), true);
    FloatArray obs(env_->observation_size());
    const envs::StepResult r = env_->step(a.data(), obs.mutable_data());
    return py::make_tuple(obs, r.reward, r.terminated, r.truncated);
  }

  const envs::Env& env(int64_t = 0) const { return *env_; }
  const envs::EnvSettings& settings() const { return settings_; }
  uint64_t seed() const { return seed_; }

 private:
  envs::EnvSettings settings_;
  std::unique_ptr<envs::Env> env_;
  uint64_t seed_;
};

enum class Autoreset { kNextStep, kSameStep };

// N environments stepped together. Env i is seeded seed + i (a reset with a
// seed reseeds env i with seed + i). Autoreset as Gymnasium 1.x:
//  - next_step (its default): the step that ends an episode returns that
//    episode's last observation with terminated or truncated set; the next
//    step() ignores that env's action, resets it and returns its first
//    observation with reward 0 and both flags false.
//  - same_step: the step that ends an episode resets the env at once and
//    returns the next episode's first observation; the last one is in
//    final_observations (valid where ended).
class BatchEnv {
 public:
  BatchEnv(const std::string& id, int64_t num_envs, uint64_t seed,
           const std::map<std::string, std::string>& options, const std::string& autoreset)
      : settings_(settings_for(id, options)), seed_(seed) {
    if (num_envs < 1) throw std::invalid_argument("num_envs must be >= 1, got " + std::to_string(num_envs));
    if (autoreset == "next_step")
      mode_ = Autoreset::kNextStep;
    else if (autoreset == "same_step")
      mode_ = Autoreset::kSameStep;
    else
      throw std::invalid_argument("autoreset_mode must be 'next_step' or 'same_step', got '" + autoreset +
                                  "'");
    for (int64_t i = 0; i < num_envs; ++i)
      envs_.push_back(envs::make_env(settings_, seed + static_cast<uint64_t>(i)));
    features_ = envs_.front()->observation_size();
    pending_.assign(static_cast<size_t>(num_envs), 0);
    final_.assign(static_cast<size_t>(num_envs * features_), 0.0f);
  }

  int64_t num_envs() const { return static_cast<int64_t>(envs_.size()); }
  int64_t features() const { return features_; }
  const envs::Env& env(int64_t i) const { return *envs_.at(static_cast<size_t>(i)); }
  const envs::EnvSettings& settings() const { return settings_; }
  uint64_t seed() const { return seed_; }
  std::string autoreset_mode() const { return mode_ == Autoreset::kNextStep ? "next_step" : "same_step"; }

  FloatArray reset(std::optional<uint64_t> seed) {
    FloatArray obs({num_envs(), features_});
    float* o = obs.mutable_data();
    {
      py::gil_scoped_release nogil;
      for (int64_t i = 0; i < num_envs(); ++i) {
        float* row = o + i * features_;
        if (seed)
          envs_[i]->reset(*seed + static_cast<uint64_t>(i), row);
        else
          envs_[i]->reset(row);
        pending_[i] = 0;
      }
    }
    started_ = true;
    return obs;
  }

  // (observations [N, F] float32, rewards [N] float64, terminated [N] bool, truncated [N] bool,
  //  final_observations [N, F] float32 or None: same_step only, valid where an episode ended)
  py::tuple step(const py::handle& actions) {
    if (!started_) throw std::logic_error("step() before reset(): call reset() first");
    // Checked before any env steps, so that a bad action leaves every env as it was.
    const int64_t size = envs_.front()->num_actions();
    const bool continuous = envs_.front()->continuous_actions();
    const std::vector<int> a = continuous ? std::vector<int>() : integer_actions(actions, num_envs(), size);
    const std::vector<double> values =
        continuous ? real_actions(actions, num_envs(), size, false) : std::vector<double>();
    const int64_t n = num_envs();
    FloatArray obs({n, features_});
    py::array_t<double> rewards(n);
    py::array_t<bool> terminated(n), truncated(n);
    float* o = obs.mutable_data();
    double* r = rewards.mutable_data();
    bool* te = terminated.mutable_data();
    bool* tr = truncated.mutable_data();
    {
      py::gil_scoped_release nogil;
      for (int64_t i = 0; i < n; ++i) {
        float* row = o + i * features_;
        if (pending_[i]) {  // next_step: this step resets the env and ignores its action
          envs_[i]->reset(row);
          pending_[i] = 0;
          r[i] = 0.0;
          te[i] = tr[i] = false;
          continue;
        }
        const envs::StepResult s = continuous ? envs_[i]->step(values.data() + i * size, row)
                                              : envs_[i]->step(a[static_cast<size_t>(i)], row);
        r[i] = s.reward;
        te[i] = s.terminated;
        tr[i] = s.truncated;
        if (s.terminated || s.truncated) {
          if (mode_ == Autoreset::kNextStep) {
            pending_[i] = 1;
          } else {
            std::copy(row, row + features_, final_.data() + i * features_);
            envs_[i]->reset(row);
          }
        }
      }
    }
    py::object finals = py::none();
    if (mode_ == Autoreset::kSameStep) {
      FloatArray f({n, features_});
      std::copy(final_.begin(), final_.end(), f.mutable_data());
      finals = f;
    }
    return py::make_tuple(obs, rewards, terminated, truncated, finals);
  }

 private:
  envs::EnvSettings settings_;
  std::vector<std::unique_ptr<envs::Env>> envs_;
  uint64_t seed_;
  int64_t features_ = 0;
  Autoreset mode_ = Autoreset::kNextStep;
  std::vector<uint8_t> pending_;  // next_step: the env's episode ended on the last step
  std::vector<float> final_;
  bool started_ = false;
};

// What every environment class exposes about its env (Python reads these to build the spaces).
template <class C>
void describe(py::class_<C>& c) {
  c.def_property_readonly(
       "id", [](const C& e) { return e.settings().name; }, "the registered name")
      .def_property_readonly(
          "options", [](const C& e) { return e.settings().options; },
          "every option of the environment as text, defaults included")
      .def_property_readonly(
          "observation_names", [](const C& e) { return e.env(0).observation_names(); },
          "one per observed value")
      .def_property_readonly(
          "action_names", [](const C& e) { return e.env(0).action_names(); },
          "one per discrete action, or per value of a continuous one")
      .def_property_readonly(
          "action_space",
          [](const C& e) {
            const envs::ActionSpace a = e.env(0).action_space();
            return py::dict(py::arg("continuous") = a.continuous, py::arg("n") = a.n, py::arg("low") = a.low,
                            py::arg("high") = a.high);
          },
          "continuous (a Box) or not (Discrete), n, and a Box's bounds")
      .def_property_readonly(
          "state_names", [](const C& e) { return e.env(0).state_names(); }, "the physical state's variables")
      .def_property_readonly(
          "time_limit", [](const C& e) { return e.env(0).time_limit(); },
          "the most steps an episode can take")
      .def_property_readonly("seed", &C::seed, "the seed given at construction");
}

}  // namespace
}  // namespace exac::python

PYBIND11_MODULE(_exac, m) {
  using namespace exac;
  using namespace exac::python;
  m.doc() = "exac's native core (use the exac package, not this module)";
  m.attr("__version__") = kVersion;

  m.def(
      "env_specs",
      [] {
        py::list out;
        for (const auto& s : envs::env_specs()) {
          py::list options;
          for (const auto& o : s.options)
            if (o.key != "normalize") options.append(py::make_tuple(o.key, o.default_value, o.help));
          out.append(py::dict(py::arg("id") = s.name, py::arg("summary") = s.summary,
                              py::arg("family") = s.family,
                              py::arg("reward_threshold") = std::isnan(s.reward_threshold)
                                                                ? py::object(py::none())
                                                                : py::object(py::float_(s.reward_threshold)),
                              py::arg("options") = options));
        }
        return out;
      },
      "every registered environment: id, summary, family, reward_threshold, options (key, default, help)");

  py::class_<SingleEnv> single(m, "SingleEnv", "one native environment (wrapped by exac.Env)");
  single
      .def(py::init<const std::string&, uint64_t, const std::map<std::string, std::string>&>(), py::arg("id"),
           py::arg("seed"), py::arg("options"))
      .def("reset", &SingleEnv::reset, py::arg("seed") = py::none(),
           "reset; with a seed, reseed the env's generator first. Returns the observation")
      .def("step", &SingleEnv::step, py::arg("action"),
           "returns (observation, reward, terminated, truncated)")
      .def("step_continuous", &SingleEnv::step_continuous, py::arg("action"),
           "a continuous action (float [n]); returns (observation, reward, terminated, truncated)")
      .def("physical_state", [](const SingleEnv& e) { return e.env().physical_state(); })
      .def("ground_truth", [](const SingleEnv& e) { return e.env().ground_truth(); })
      .def_property_readonly("observation_size",
                             [](const SingleEnv& e) { return e.env().observation_size(); });
  describe(single);

  py::class_<BatchEnv> batch(m, "BatchEnv",
                             "N native environments stepped together (wrapped by exac.VectorEnv)");
  batch
      .def(py::init<const std::string&, int64_t, uint64_t, const std::map<std::string, std::string>&,
                    const std::string&>(),
           py::arg("id"), py::arg("num_envs"), py::arg("seed"), py::arg("options"), py::arg("autoreset_mode"))
      .def("reset", &BatchEnv::reset, py::arg("seed") = py::none(),
           "reset every env; with a seed S, env i is reseeded S + i. Returns observations [N, F]")
      .def("step", &BatchEnv::step, py::arg("actions"),
           "returns (observations, rewards, terminated, truncated, final_observations or None)")
      .def_property_readonly("num_envs", &BatchEnv::num_envs)
      .def_property_readonly("observation_size", &BatchEnv::features)
      .def_property_readonly("autoreset_mode", &BatchEnv::autoreset_mode);
  describe(batch);

  py::class_<Rng>(m, "Rng",
                  "exac's random generator (xoshiro256** seeded by splitmix64), the one every exac env draws "
                  "from: a Python environment can draw its resets exactly as the native one does")
      .def(py::init<uint64_t>(), py::arg("seed") = 0)
      .def("seed", &Rng::seed_with, py::arg("seed"), "reseed, as an env's reset(seed=...) does")
      .def("next_u64", &Rng::next_u64, "the next 64 random bits")
      .def("uniform", py::overload_cast<>(&Rng::uniform), "uniform in [0, 1), 53 random bits")
      .def("uniform", py::overload_cast<double, double>(&Rng::uniform), py::arg("low"), py::arg("high"),
           "low + (high - low) * uniform()")
      .def("normal", &Rng::normal, "a standard normal (Marsaglia's polar method)")
      .def(
          "below",
          [](Rng& r, uint64_t n) {
            if (n == 0) throw py::value_error("below(n) needs n >= 1");
            return r.below(n);
          },
          py::arg("n"), "a uniform integer in [0, n), unbiased")
      // Picklable, so that an environment drawing from it is too (exac's checkpoints keep a Python
      // environment as its pickle): the state is the four words and the spare normal.
      .def(py::pickle(
          [](const Rng& r) {
            const Rng::State& s = r.state();
            return py::make_tuple(s.s[0], s.s[1], s.s[2], s.s[3], s.has_spare, s.spare);
          },
          [](const py::tuple& t) {
            if (t.size() != 6)
              throw py::value_error("an exac.Rng state has 6 values, got " + std::to_string(t.size()));
            Rng::State s;
            for (size_t i = 0; i < 4; ++i) s.s[i] = t[i].cast<uint64_t>();
            s.has_spare = t[4].cast<bool>();
            s.spare = t[5].cast<double>();
            Rng r;
            r.set_state(s);
            return r;
          }))
      .def("__copy__", [](const Rng& r) { return r; })
      .def("__deepcopy__", [](const Rng& r, const py::dict&) { return r; });
}
