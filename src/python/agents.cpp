// exac's Python extension for what needs LibTorch, `exac._torch`: trained
// agents (this file: loading a checkpoint or an export and acting, valuing
// and evaluating with it) and training (train.cpp). A module of its own, so
// that `import exac` (the environments, module.cpp) does not load LibTorch;
// exac.load and exac.train import it. The Python side: src/python/exac/agent.py
// and train.py.
//
// Errors: a bad argument (mode, episodes, an environment of another family)
// arrives as ValueError, a bad file as RuntimeError naming it.
#include <pybind11/numpy.h>
#include <pybind11/pybind11.h>
#include <pybind11/stl.h>

#include <cmath>
#include <cstdint>
#include <map>
#include <string>
#include <vector>

#include "src/deploy/agent.hpp"
#include "src/explain/recorder.hpp"
#include "src/explain/report.hpp"
#include "src/rl/evaluation.hpp"

namespace py = pybind11;

namespace exac::python {
namespace {

using FloatArray = py::array_t<float, py::array::c_style>;
using FloatInput = py::array_t<float, py::array::c_style | py::array::forcecast>;

// Observations as a C-contiguous float32 [rows, F] (a single [F] observation is one row); values
// must be finite, as exac act requires.
FloatInput observations(const py::handle& obs, int64_t features, bool& single) {
  const py::array a = py::array::ensure(obs);
  if (!a) throw py::type_error("observations must be an array of numbers");
  const char kind = a.dtype().kind();
  if (kind != 'f' && kind != 'i' && kind != 'u')
    throw py::type_error("observations must be numbers, got dtype " + py::str(a.dtype()).cast<std::string>());
  single = a.ndim() == 1;
  if (!((a.ndim() == 1 && a.shape(0) == features) ||
        (a.ndim() == 2 && a.shape(1) == features && a.shape(0) >= 1)))
    throw py::value_error(
        "observations must have shape (" + std::to_string(features) + ",) or (B, " +
        std::to_string(features) + "), got " +
        py::str(py::tuple(py::cast(std::vector<py::ssize_t>(a.shape(), a.shape() + a.ndim()))))
            .cast<std::string>());
  FloatInput out = FloatInput::ensure(a);  // a copy where the dtype or layout differ
  if (!out) throw py::type_error("observations cannot be read as float32");
  const float* p = out.data();
  for (py::ssize_t i = 0; i < out.size(); ++i)
    if (!std::isfinite(p[i]))
      throw py::value_error("observation value " + std::to_string(i % features) + " of row " +
                            std::to_string(i / features) + " is not finite");
  return out;
}

template <class T>
py::array_t<T> array(const std::vector<T>& v, std::vector<py::ssize_t> shape) {
  py::array_t<T> out(shape);
  std::copy(v.begin(), v.end(), out.mutable_data());
  return out;
}

// exac saliency's recording of a checkpoint, as NumPy: the maps of one method and target over every
// recorded step, the per-variable importance and (a window or horizon of more than one step) the lag profile.
py::dict saliency(const std::string& checkpoint, const std::string& method, const std::string& target,
                  int64_t episodes, uint64_t seed, int64_t horizon) {
  if (method != "grad" && method != "ig")
    throw py::value_error("method must be 'grad' (|gradient|) or 'ig' (integrated gradients), got '" +
                          method + "'");
  if (target != "policy" && target != "value")
    throw py::value_error("target must be 'policy' or 'value', got '" + target + "'");
  explain::RecordOptions o;
  o.gradients = method == "grad";
  o.integrated = method == "ig";
  o.episodes = episodes;
  o.seed = seed;
  o.horizon = horizon;
  explain::Recording r;
  {
    py::gil_scoped_release nogil;
    r = explain::record(checkpoint, o);
  }
  const auto& maps = method == "grad" ? (target == "policy" ? r.grad_policy : r.grad_value)
                                      : (target == "policy" ? r.ig_policy : r.ig_value);
  py::dict d;
  d["variables"] = r.variables;
  d["importance"] = array(explain::importance(maps, r.steps, r.window, r.features), {r.features});
  d["maps"] = array(maps, {r.steps, r.window, r.features});
  d["episode"] = array(r.episode, {r.steps});
  d["step"] = array(r.step, {r.steps});
  d["observations"] = array(r.raw, {r.steps, r.features});
  // Continuous actions: the applied values [N, A] (docs/continuous.md).
  if (r.continuous)
    d["actions"] = array(r.action_values, {r.steps, r.actions});
  else
    d["actions"] = array(r.action, {r.steps});
  d["policy_target"] = explain::policy_target(r);
  d["episode_rewards"] = array(r.episode_rewards, {static_cast<py::ssize_t>(r.episode_rewards.size())});
  if (r.window > 1) {
    const auto lag = explain::lag_profile(maps, r.steps, r.window, r.features);
    d["lag"] = py::dict(py::arg("mass") = array(lag.mass, {r.window}), py::arg("median") = lag.median,
                        py::arg("p90") = lag.p90);
  }
  return d;
}

// exac explain's report of a checkpoint into `out`, with the GIL released; progress gets each stage's line.
py::dict explain_report(const std::string& checkpoint, const std::string& out, int64_t episodes,
                        uint64_t seed, int64_t horizon, int clusters, const py::object& progress) {
  if (!progress.is_none() && !PyCallable_Check(progress.ptr()))
    throw py::type_error("progress must be callable (it is called with one line of text)");
  explain::ExplainOptions o;
  o.out = out;
  o.record.episodes = episodes;
  o.record.seed = seed;
  o.record.horizon = horizon;
  o.clusters = clusters;
  explain::ExplainResult r;
  {
    py::gil_scoped_release nogil;
    r = explain::explain(checkpoint, o, [&progress](const std::string& line) {
      if (progress.is_none()) return;
      py::gil_scoped_acquire gil;
      progress(line);
    });
  }
  return py::dict(py::arg("report") = r.report, py::arg("written") = r.written,
                  py::arg("readings") = r.readings, py::arg("unrendered") = r.unrendered,
                  py::arg("seconds") = r.seconds);
}

}  // namespace
}  // namespace exac::python

namespace exac::python {
void bind_train(py::module_& m);         // train.cpp
void bind_external_env(py::module_& m);  // external_env.cpp
}

PYBIND11_MODULE(_torch, m) {
  using namespace exac;
  using namespace exac::python;
  m.doc() = "exac's agents and training (use exac.load and exac.train, not this module)";
  bind_train(m);
  bind_external_env(m);
  m.def("explain", &explain_report, py::arg("checkpoint"), py::arg("out"), py::arg("episodes"),
        py::arg("seed"), py::arg("horizon"), py::arg("clusters"), py::arg("progress"),
        "exac explain's report of a checkpoint; returns report, written, readings, unrendered, seconds");
  m.def("recorded_env", &deploy::Agent::recorded_env_name, py::arg("path"),
        "the environment's name a checkpoint or export records");
  m.def("saliency", &saliency, py::arg("checkpoint"), py::arg("method"), py::arg("target"),
        py::arg("episodes"), py::arg("seed"), py::arg("horizon"),
        "exac saliency's maps of a checkpoint, as a dict of arrays");
  py::class_<deploy::AgentState>(
      m, "AgentState",
      "the recurrent context of a batch of streams: each one's window of recent raw "
      "observations and carried state (copy it with copy.copy)")
      .def_readonly("rows", &deploy::AgentState::rows, "streams (batch rows)")
      .def_property_readonly(
          "window",
          [](const deploy::AgentState& s) {
            return py::array_t<float>(static_cast<py::ssize_t>(s.window.size()), s.window.data());
          },
          "every stream's last window_length raw observations, oldest first, flattened (a copy)")
      .def_property_readonly(
          "carried",
          [](const deploy::AgentState& s) {
            return py::array_t<float>(static_cast<py::ssize_t>(s.carried.size()), s.carried.data());
          },
          "carried memory's state of every stream, flattened (a copy; empty for window memory)")
      .def("__copy__", [](const deploy::AgentState& s) { return s; })
      .def("__deepcopy__", [](const deploy::AgentState& s, const py::dict&) { return s; });

  py::class_<deploy::Agent>(m, "AgentCore", "a loaded checkpoint or export (wrapped by exac.Agent)")
      .def_static("load", &deploy::Agent::load, py::arg("path"), py::arg("mode") = "")
      .def_property_readonly(
          "info",
          [](const deploy::Agent& a) {
            const deploy::AgentInfo& i = a.info();
            return py::dict(
                py::arg("path") = i.path, py::arg("source") = i.source, py::arg("model_kind") = i.model_kind,
                py::arg("memory") = i.memory, py::arg("mode") = i.mode, py::arg("env_id") = i.env.name,
                py::arg("env_options") = i.env.options, py::arg("observation_size") = i.observation_size,
                py::arg("num_actions") = i.num_actions, py::arg("window_length") = i.window_length,
                py::arg("state_size") = i.state_size, py::arg("value_scale") = i.value_scale,
                py::arg("observation_names") = i.observation_names, py::arg("action_names") = i.action_names,
                py::arg("continuous") = i.continuous, py::arg("action_low") = i.action_low,
                py::arg("action_high") = i.action_high, py::arg("log_std") = i.log_std);
          })
      .def("initial_state", &deploy::Agent::initial_state, py::arg("rows"))
      .def(
          "reset_rows",
          [](const deploy::Agent& a, deploy::AgentState& s, const py::handle& starts) {
            const auto b = py::array_t<bool, py::array::c_style | py::array::forcecast>::ensure(starts);
            if (!b || b.ndim() != 1 || b.shape(0) != s.rows)
              throw py::value_error("episode_start must have shape (" + std::to_string(s.rows) + ",)");
            std::vector<uint8_t> v(b.data(), b.data() + s.rows);
            a.reset_rows(s, v.data());
          },
          py::arg("state"), py::arg("starts"))
      .def(
          "step",
          [](deploy::Agent& a, const py::handle& obs, deploy::AgentState& s) {
            bool single = false;
            const FloatInput x = observations(obs, a.info().observation_size, single);
            const int64_t rows = single ? 1 : x.shape(0);
            py::array_t<float> probs({rows, a.info().num_actions});
            py::array_t<float> values(rows);
            {
              py::gil_scoped_release nogil;
              a.step(x.data(), rows, s, probs.mutable_data(), values.mutable_data());
            }
            return py::make_tuple(probs, values, single);
          },
          py::arg("obs"), py::arg("state"),
          "append each row's observation to its stream and run the policy: (probs [B, A] (continuous "
          "actions: the Gaussian's mean), values [B], single)")
      .def(
          "evaluate",
          [](deploy::Agent& a, const std::string& env, const std::map<std::string, std::string>& options,
             int64_t episodes, uint64_t seed, bool sample) {
            rl::EvaluationRequest r;
            r.env_name = env;
            r.env_overrides = options;
            r.episodes = episodes;
            r.seed = seed;
            r.sample = sample;
            rl::EvaluationResult out;
            {
              py::gil_scoped_release nogil;
              out = a.evaluate(r);
            }
            return py::array_t<double>(static_cast<py::ssize_t>(out.rewards.size()), out.rewards.data());
          },
          py::arg("env"), py::arg("options"), py::arg("episodes"), py::arg("seed"), py::arg("sample"));
}
