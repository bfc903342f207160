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

}  // namespace
}  // namespace exac::python

namespace exac::python {
void bind_train(py::module_& m);  // train.cpp
}

PYBIND11_MODULE(_torch, m) {
  using namespace exac;
  using namespace exac::python;
  m.doc() = "exac's agents and training (use exac.load and exac.train, not this module)";
  bind_train(m);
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
                py::arg("observation_names") = i.observation_names, py::arg("action_names") = i.action_names);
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
          "append each row's observation to its stream and run the policy: (probs [B, A], values [B], "
          "single)")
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
