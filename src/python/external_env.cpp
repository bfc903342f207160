// The bridge to a user's own environment (docs/python.md, "Your own
// environment"): any object with Gymnasium's reset(seed=...) and step(action)
// and spaces (a 1-D Box observation, a Discrete action) behind exac's Env
// interface, registered at run time under a name (envs::register_external_env),
// so that the trainer, evaluation and explain make and step it as they do a
// native environment. Each call into the object takes the GIL for its own
// length; everything between runs without it.
//
// What crosses back: the object's own exceptions as they are (message and
// traceback), wrong results (the old four-value step, an observation of
// another size, a non-finite value) as TypeError or ValueError naming the
// environment and the call. A checkpoint keeps each environment as its
// pickle, so that a resumed run continues its episodes exactly; an object
// that cannot be pickled trains, but its runs cannot be resumed, and the
// first checkpoint says so once as a warning.
#include <pybind11/numpy.h>
#include <pybind11/pybind11.h>
#include <pybind11/stl.h>

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <limits>
#include <memory>
#include <string>
#include <vector>

#include "envs/registry.hpp"

namespace py = pybind11;

namespace exac::python {
namespace {

// What every environment of one entry shares, learnt from the first one the factory made.
struct Entry {
  std::string name;
  py::object factory;
  int features = 0, actions = 0;  // actions: Discrete's n, or a Box's values
  int64_t action_start = 0;  // Discrete(n, start): exac's action a is start + a
  // A 1-D Box action space (docs/continuous.md): its bounds, and the dtype step() is given.
  bool continuous = false;
  std::vector<double> low, high;
  py::object action_dtype;
  int64_t time_limit = 0;    // env.spec.max_episode_steps, or 0: not known
  std::vector<std::string> observation_names, action_names;
  bool warned_unpicklable = false;

  ~Entry() {
    if (Py_IsInitialized()) {
      py::gil_scoped_acquire gil;
      factory = py::object();
      action_dtype = py::object();
    } else {
      factory.release();  // the interpreter is gone: nothing to release into
      action_dtype.release();
    }
  }
};

std::string type_name(const py::handle& h) {
  return py::str(py::type::of(h).attr("__name__")).cast<std::string>();
}

py::object attribute_or_none(const py::handle& h, const char* name) {
  return py::hasattr(h, name) ? py::object(h.attr(name)) : py::object(py::none());
}

// The environment's own names (its attribute `attribute`, a list of `count`), or exac's where it
// has none: prefix + first, prefix + first + 1, ... (x0, x1, ...; the actions 0, 1, ...).
std::vector<std::string> names(const std::string& name, const py::object& env, const char* attribute,
                               int count, const char* what, const std::string& prefix, int64_t first) {
  std::vector<std::string> out;
  const py::object given = attribute_or_none(env, attribute);
  if (given.is_none()) {
    for (int i = 0; i < count; ++i) out.push_back(prefix + std::to_string(first + i));
    return out;
  }
  out = given.cast<std::vector<std::string>>();
  if (static_cast<int>(out.size()) != count)
    throw py::value_error(name + ": " + attribute + " has " + std::to_string(out.size()) + " names for " +
                          std::to_string(count) + " " + what);
  return out;
}

// The sizes and names an environment's spaces give; throws TypeError naming what does not fit.
Entry describe(const std::string& name, const py::object& env) {
  Entry e;
  e.name = name;
  for (const char* method : {"reset", "step"})
    if (!py::hasattr(env, method) || !PyCallable_Check(env.attr(method).ptr()))
      throw py::type_error(name + ": the factory returned a " + type_name(env) + ", which has no " + method +
                           "() method (Gymnasium's Env API: reset(seed=...) and step(action))");
  const py::object obs_space = attribute_or_none(env, "observation_space");
  const py::object shape =
      obs_space.is_none() ? py::object(py::none()) : attribute_or_none(obs_space, "shape");
  if (shape.is_none())
    throw py::type_error(name +
                         ": the environment has no observation_space with a shape (a gymnasium.spaces.Box)");
  const auto dims = shape.cast<std::vector<int64_t>>();
  if (dims.size() != 1 || dims[0] < 1)
    throw py::type_error(name +
                         ": exac's agents read a 1-D Box observation, the observation_space has shape " +
                         py::str(shape).cast<std::string>());
  e.features = static_cast<int>(dims[0]);
  const py::object act_space = attribute_or_none(env, "action_space");
  const py::object n = act_space.is_none() ? py::object(py::none()) : attribute_or_none(act_space, "n");
  const py::object act_shape =
      act_space.is_none() ? py::object(py::none()) : attribute_or_none(act_space, "shape");
  const bool box =
      n.is_none() && !act_shape.is_none() && py::hasattr(act_space, "low") && py::hasattr(act_space, "high");
  const auto space_text = [&] {
    return act_space.is_none() ? std::string("missing") : py::repr(act_space).cast<std::string>();
  };
  if (box) {
    const auto adims = act_shape.cast<std::vector<int64_t>>();
    if (adims.size() != 1 || adims[0] < 1)
      throw py::type_error(
          name + ": exac's agents act in a Discrete or a 1-D Box action space; the action_space is " +
          space_text());
    e.continuous = true;
    e.actions = static_cast<int>(adims[0]);
    const py::module_ np = py::module_::import("numpy");
    auto bounds = [&](const char* which) {
      const auto v = np.attr("broadcast_to")(np.attr("asarray")(act_space.attr(which), "float64"), act_shape)
                         .attr("tolist")()
                         .cast<std::vector<double>>();
      for (double x : v)
        if (std::isnan(x)) throw py::value_error(name + ": the action_space's " + which + " holds NaN");
      return v;
    };
    e.low = bounds("low");
    e.high = bounds("high");
    for (int k = 0; k < e.actions; ++k)
      if (!(e.low[k] <= e.high[k]))
        throw py::value_error(name + ": the action_space's low exceeds its high at value " +
                              std::to_string(k));
    const py::object dtype = attribute_or_none(act_space, "dtype");
    e.action_dtype = dtype.is_none() ? py::object(np.attr("float32")) : dtype;
  } else {
    if (n.is_none())
      throw py::type_error(
          name + ": exac's agents act in a Discrete or a 1-D Box action space; the action_space is " +
          space_text());
    e.actions = py::int_(n).cast<int>();
    if (e.actions < 1)
      throw py::value_error(name + ": the action_space has n = " + std::to_string(e.actions));
    const py::object start = attribute_or_none(act_space, "start");
    e.action_start = start.is_none() ? 0 : py::int_(start).cast<int64_t>();
  }
  const py::object spec = attribute_or_none(env, "spec");
  const py::object limit =
      spec.is_none() ? py::object(py::none()) : attribute_or_none(spec, "max_episode_steps");
  e.time_limit = limit.is_none() ? 0 : py::int_(limit).cast<int64_t>();
  e.observation_names = names(name, env, "observation_names", e.features, "observed values", "x", 0);
  e.action_names = e.continuous ? names(name, env, "action_names", e.actions, "action values", "a", 0)
                                : names(name, env, "action_names", e.actions, "actions", "", e.action_start);
  return e;
}

void close_quietly(const py::object& env) {
  // As a destructor must: an error in close() is reported as unraisable (Python's rule for __del__).
  if (!py::hasattr(env, "close")) return;
  try {
    env.attr("close")();
  } catch (py::error_already_set& e) {
    e.discard_as_unraisable(py::str("close() of an environment exac made"));
  }
}

class PythonEnv : public envs::Env {
 public:
  PythonEnv(std::shared_ptr<Entry> entry, uint64_t seed) : entry_(std::move(entry)), seed_(seed) {
    py::gil_scoped_acquire gil;
    // A local first: should a check below throw, it is released while the GIL is still held
    // (members are destroyed after the body's locals, the GIL guard among them).
    py::object env = entry_->factory();
    const Entry made = describe(entry_->name, env);
    if (made.features != entry_->features || made.actions != entry_->actions ||
        made.continuous != entry_->continuous)
      throw py::value_error(entry_->name + ": the factory made an environment with " +
                            std::to_string(made.features) + " observed values and " +
                            std::to_string(made.actions) + (made.continuous ? " action values" : " actions") +
                            "; its first had " + std::to_string(entry_->features) + " and " +
                            std::to_string(entry_->actions) +
                            (entry_->continuous ? " action values" : " actions"));
    env_ = std::move(env);
    last_.assign(entry_->features, 0.0);
  }
  ~PythonEnv() override {
    if (!Py_IsInitialized()) {
      env_.release();
      return;
    }
    py::gil_scoped_acquire gil;
    close_quietly(env_);
    env_ = py::object();
  }

  int observation_size() const override { return entry_->features; }
  std::vector<std::string> observation_names() const override { return entry_->observation_names; }
  std::vector<std::string> action_names() const override { return entry_->action_names; }
  std::vector<std::string> state_names() const override { return entry_->observation_names; }

  void reset(uint64_t seed, float* observation) override { reset_with(&seed, observation); }
  // The first reset seeds the environment with the seed it was made with, as a native one's constructor does.
  void reset(float* observation) override { reset_with(book_.episodes == 0 ? &seed_ : nullptr, observation); }
  void reset_to(const std::vector<double>& /*physical*/, float* /*observation*/) override {
    throw std::invalid_argument(entry_->name + ": a Python environment cannot be reset to a given state");
  }

  envs::ActionSpace action_space() const override {
    if (!entry_->continuous) return {false, entry_->actions, {}, {}};
    return {true, entry_->actions, entry_->low, entry_->high};
  }

  envs::StepResult step(int action, float* observation) override {
    if (entry_->continuous)
      throw std::logic_error(entry_->name + ": a Box action space is stepped with action values");
    envs::check_step(entry_->name.c_str(), book_, action, entry_->actions);
    py::gil_scoped_acquire gil;
    return finish_step(env_.attr("step")(py::int_(entry_->action_start + action)), observation);
  }

  // A Box action: the values as a NumPy array of the action space's dtype (clipped to its
  // bounds by exac's agents already, as Stable-Baselines3 clips).
  envs::StepResult step(const double* action, float* observation) override {
    if (!entry_->continuous)
      throw std::logic_error(entry_->name + ": a Discrete action space is stepped with an action index");
    envs::check_step(entry_->name.c_str(), book_, action, entry_->actions);
    py::gil_scoped_acquire gil;
    py::array_t<double> values(entry_->actions);
    std::copy(action, action + entry_->actions, values.mutable_data());
    return finish_step(env_.attr("step")(values.attr("astype")(entry_->action_dtype)), observation);
  }

  // The second half of either step: the result tuple checked and read.
  envs::StepResult finish_step(const py::object& out, float* observation) {
    const py::tuple t = result_tuple(out, "step", 5);
    envs::StepResult r;
    r.reward = number(t[1], "step", "reward");
    r.terminated = truth(t[2]);
    r.truncated = truth(t[3]);
    read_observation(t[0], "step", observation);
    ++book_.steps;
    if (r.terminated || r.truncated) book_.needs_reset = true;
    return r;
  }

  int64_t time_limit() const override { return entry_->time_limit; }
  std::vector<double> physical_state() const override { return last_; }
  // The ground truth of a Python environment is what it shows: its observation.
  std::vector<envs::GroundTruthVariable> ground_truth_variables() const override {
    std::vector<envs::GroundTruthVariable> v;
    for (const auto& n : entry_->observation_names) v.push_back({n, true});
    return v;
  }

  envs::EnvState state() const override {
    envs::EnvState st = book_;
    st.physical = last_;
    py::gil_scoped_acquire gil;
    try {
      const py::bytes b = py::module_::import("pickle").attr("dumps")(env_);
      st.blob = b.cast<std::string>();
      st.extra = {1.0};
    } catch (py::error_already_set& e) {
      st.extra = {0.0};  // not saved: resuming refuses, naming why
      if (!entry_->warned_unpicklable) {
        entry_->warned_unpicklable = true;
        const std::string why = e.what();
        py::module_::import("warnings")
            .attr("warn")(entry_->name + " cannot be pickled (" + why.substr(0, why.find('\n')) +
                          "): exac trains on it, but its checkpoints cannot be resumed");
      }
    }
    return st;
  }
  void set_state(const envs::EnvState& st) override {
    if (st.extra.size() != 1 || st.physical.size() != last_.size())
      throw std::invalid_argument(entry_->name + ": the saved state is not a Python environment's");
    if (st.extra[0] != 1.0 || st.blob.empty())
      throw std::runtime_error(
          entry_->name +
          " could not be pickled when this checkpoint was written, so its episodes cannot "
          "continue: a run on it cannot be resumed (make the environment picklable)");
    {
      py::gil_scoped_acquire gil;
      py::object restored = py::module_::import("pickle").attr("loads")(py::bytes(st.blob));
      close_quietly(env_);
      env_ = std::move(restored);
    }
    book_ = st;
    book_.blob.clear();
    last_ = st.physical;
  }

 private:
  void reset_with(const uint64_t* seed, float* observation) {
    py::gil_scoped_acquire gil;
    py::dict kwargs;
    kwargs["seed"] = seed != nullptr ? py::object(py::int_(*seed)) : py::object(py::none());
    const py::object out = env_.attr("reset")(**kwargs);
    const py::tuple t = result_tuple(out, "reset", 2);
    read_observation(t[0], "reset", observation);
    envs::start_episode(book_);
  }

  py::tuple result_tuple(const py::object& out, const char* call, size_t size) const {
    const std::string where = entry_->name + ": " + call + "()";
    if (!py::isinstance<py::tuple>(out))
      throw py::type_error(where + " returned a " + type_name(out) + "; Gymnasium's API returns a tuple (" +
                           (size == 5 ? "obs, reward, terminated, truncated, info" : "obs, info") + ")");
    py::tuple t = py::reinterpret_borrow<py::tuple>(out);
    if (t.size() == size) return t;
    if (size == 5 && t.size() == 4)
      throw py::type_error(
          where +
          " returned 4 values (obs, reward, done, info: the old Gym API); exac needs Gymnasium's "
          "5: obs, reward, terminated, truncated, info");
    throw py::type_error(where + " returned " + std::to_string(t.size()) +
                         " values; Gymnasium's API returns " + std::to_string(size) + " (" +
                         (size == 5 ? "obs, reward, terminated, truncated, info" : "obs, info") + ")");
  }

  double number(const py::handle& h, const char* call, const char* what) const {
    const double v = PyFloat_AsDouble(h.ptr());
    if (v == -1.0 && PyErr_Occurred()) {
      PyErr_Clear();
      throw py::type_error(entry_->name + ": " + call + "() returned a " + what + " that is not a number (" +
                           type_name(h) + ")");
    }
    if (!std::isfinite(v))
      throw py::value_error(entry_->name + ": " + call + "() returned a " + what + " that is not finite (" +
                            std::to_string(v) + ")");
    return v;
  }

  static bool truth(const py::handle& h) {
    const int t = PyObject_IsTrue(h.ptr());
    if (t < 0) throw py::error_already_set();
    return t != 0;
  }

  void read_observation(const py::handle& obs, const char* call, float* out) {
    const std::string where = entry_->name + ": " + call + "()";
    const py::array a = py::array::ensure(obs);
    if (!a)
      throw py::type_error(where + " returned an observation that is not an array of numbers (" +
                           type_name(obs) + ")");
    const char kind = a.dtype().kind();
    if (kind != 'f' && kind != 'i' && kind != 'u' && kind != 'b')
      throw py::type_error(where + " returned an observation of dtype " +
                           py::str(a.dtype()).cast<std::string>() + "; exac reads numbers");
    if (a.ndim() != 1 || a.shape(0) != entry_->features)
      throw py::value_error(
          where + " returned an observation of shape " +
          py::str(py::tuple(py::cast(std::vector<py::ssize_t>(a.shape(), a.shape() + a.ndim()))))
              .cast<std::string>() +
          "; the observation_space has (" + std::to_string(entry_->features) + ",)");
    // float64 first: a float64 observation rounds to float32 once, as a native environment's does.
    const auto d = py::array_t<double, py::array::c_style | py::array::forcecast>::ensure(a);
    const double* p = d.data();
    for (int i = 0; i < entry_->features; ++i) {
      if (!std::isfinite(p[i]))
        throw py::value_error(where + " returned an observation whose value " + std::to_string(i) + " (" +
                              entry_->observation_names[i] + ") is not finite");
      last_[i] = p[i];
      out[i] = static_cast<float>(p[i]);
    }
  }

  std::shared_ptr<Entry> entry_;
  py::object env_;
  uint64_t seed_;
  envs::EnvState book_;
  std::vector<double> last_;  // the last observation, as the environment gave it
};

// Registers `factory` under `name` (replacing an earlier entry of the name); returns what it learnt.
py::dict register_env(const std::string& name, const py::object& factory) {
  if (!PyCallable_Check(factory.ptr()))
    throw py::type_error("env must be callable (a factory that returns a Gymnasium environment), got a " +
                         type_name(factory));
  py::object probe = factory();
  auto entry = std::make_shared<Entry>(describe(name, probe));
  close_quietly(probe);
  entry->factory = factory;
  envs::register_external_env(name, "a Python environment made by " + name.substr(name.find(':') + 1),
                              [entry](const envs::EnvSettings& /*settings*/, uint64_t seed) {
                                return std::unique_ptr<envs::Env>(std::make_unique<PythonEnv>(entry, seed));
                              });
  return py::dict(py::arg("name") = name, py::arg("observation_size") = entry->features,
                  py::arg("num_actions") = entry->actions, py::arg("time_limit") = entry->time_limit,
                  py::arg("observation_names") = entry->observation_names,
                  py::arg("action_names") = entry->action_names, py::arg("continuous") = entry->continuous,
                  py::arg("action_low") = entry->low, py::arg("action_high") = entry->high);
}

}  // namespace

void bind_external_env(py::module_& m) {
  m.def("register_env", &register_env, py::arg("name"), py::arg("factory"),
        "make `name` an environment exac's trainer, evaluation and explain can make: factory() returns an "
        "object with Gymnasium's Env API");
  m.def("has_env", &envs::has_external_env, py::arg("name"),
        "whether `name` is a registered Python environment");
}

}  // namespace exac::python
