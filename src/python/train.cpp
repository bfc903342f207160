// exac.train's native half: a training run into a run directory, as `exac
// train` makes one (the same files, checkpoints and resumption), with the GIL
// released while the trainer works. Between iterations a sink takes the GIL
// briefly: it calls the user's progress callback (at most every
// progress_every seconds) and checks Python's signals, so that Ctrl-C stops
// the run at a resumable point, writes latest.pt and then raises
// KeyboardInterrupt, as the command line exits on SIGINT. An exception in the
// callback stops the run the same way and is raised after the checkpoint.
#include <pybind11/pybind11.h>
#include <pybind11/stl.h>

#include <atomic>
#include <chrono>
#include <filesystem>
#include <map>
#include <memory>
#include <optional>
#include <string>

#include "src/io/config.hpp"
#include "src/io/files.hpp"
#include "src/io/run_files.hpp"
#include "src/rl/run_directory.hpp"
#include "src/rl/trainer.hpp"

namespace py = pybind11;

namespace exac::python {
namespace {

py::dict progress_dict(const rl::Progress& p) {
  py::dict d;
  d["episodes"] = p.episodes;
  d["target_episodes"] = p.target_episodes;
  d["env_steps"] = p.env_steps;
  d["updates"] = p.updates;
  d["wall_s"] = p.wall_s;
  d["recent_mean_reward"] = p.recent_mean;
  d["evals"] = p.evals;
  d["best_eval"] = p.evals > 0 ? py::object(py::float_(p.best_eval)) : py::object(py::none());
  d["last_eval"] = p.evals > 0 ? py::object(py::float_(p.last_eval)) : py::object(py::none());
  if (p.comparisons > 0 || p.switches > 0) {
    d["mode"] = models::path_mode_name(p.mode);
    d["switches"] = p.switches;
  }
  return d;
}

// Between iterations: Python's signals and the progress callback, with the GIL held only here.
class PythonSink : public rl::TrainerSink {
 public:
  PythonSink(py::object progress, double every_s, std::atomic<bool>& stop)
      : progress_(std::move(progress)), every_s_(every_s), stop_(stop) {}

  void on_iteration(const rl::Trainer& trainer) override {
    if (stop_) return;
    const auto now = std::chrono::steady_clock::now();
    const bool call = !progress_.is_none() && now - last_ >= std::chrono::duration<double>(every_s_);
    py::gil_scoped_acquire gil;
    if (PyErr_CheckSignals() != 0) {  // Ctrl-C: KeyboardInterrupt is pending
      error_.emplace();
      stop_ = true;
      return;
    }
    if (!call) return;
    last_ = now;
    try {
      progress_(progress_dict(trainer.progress()));
    } catch (py::error_already_set& e) {
      error_.emplace(std::move(e));
      stop_ = true;
    }
  }

  // The Python exception to raise once the run has stopped cleanly (none: the run was not stopped by Python).
  std::optional<py::error_already_set>& error() { return error_; }

 private:
  py::object progress_;
  double every_s_;
  std::atomic<bool>& stop_;
  std::chrono::steady_clock::time_point last_{};
  std::optional<py::error_already_set> error_;
};

py::dict train(const std::string& config_path, const std::string& out,
               const std::map<std::string, std::string>& overrides, const std::string& resume,
               const py::object& progress, double progress_every_s) {
  if (!progress.is_none() && !PyCallable_Check(progress.ptr()))
    throw py::type_error("progress must be callable (it is called with a dict), got " +
                         py::str(py::type::of(progress).attr("__name__")).cast<std::string>());
  if (!(progress_every_s >= 0)) throw py::value_error("progress_every must be >= 0 seconds");
  std::unique_ptr<rl::Trainer> trainer;
  std::unique_ptr<io::DirectoryLock> lock;
  std::string dir;
  const bool resuming = !resume.empty();
  if (resuming) {
    if (!out.empty()) throw io::UsageError("give either out or resume, not both");
    if (!config_path.empty()) throw io::UsageError("resume uses the run's saved config; give no config");
    for (const auto& [key, value] : overrides)
      if (key != "train.episodes")
        throw io::UsageError(
            "resume uses the run's saved config; only train.episodes may be overridden, not " + key);
    dir = resume;
    const std::string latest = dir + "/" + io::run_files::kLatest;
    if (!std::filesystem::exists(latest))
      throw std::runtime_error("run directory '" + dir + "' has no latest.pt to resume from");
    lock = std::make_unique<io::DirectoryLock>(dir);
    trainer = rl::Trainer::resume(latest);
    if (overrides.count("train.episodes")) {
      io::Config probe;
      io::set_field(probe, "train.episodes", overrides.at("train.episodes"));
      trainer->set_target_episodes(probe.train.episodes);
    }
  } else {
    if (out.empty()) throw io::UsageError("out (the run directory to create) is required, or resume");
    io::Config config = config_path.empty() ? io::Config{} : io::load_config_file(config_path);
    for (const auto& [key, value] : overrides) io::set_field(config, key, value);
    config.validate();
    py::module_ warnings = py::module_::import("warnings");
    for (const auto& [key, value] : overrides) {
      const std::string why = io::unused_reason(config, key);
      if (!why.empty()) warnings.attr("warn")(key + " has no effect: " + why);
    }
    dir = out;
    rl::RunDirectory::check_fresh(dir);
    trainer = std::make_unique<rl::Trainer>(config);
    lock = std::make_unique<io::DirectoryLock>(dir);
  }
  rl::RunDirectory run_dir(dir, *trainer, resuming);
  std::atomic<bool> stop{false};
  PythonSink sink(progress, progress_every_s, stop);
  trainer->add_sink(&run_dir);
  trainer->add_sink(&sink);
  rl::Trainer::Outcome outcome;
  {
    py::gil_scoped_release nogil;
    outcome = trainer->run(&stop);
    run_dir.finish(*trainer, outcome);
  }
  if (auto& e = sink.error()) {
    if (e->matches(PyExc_KeyboardInterrupt)) {  // Ctrl-C: say where the run stopped and how to go on
      const std::string what =
          "training interrupted at episode " + std::to_string(trainer->progress().episodes) + "; " +
          run_dir.path(io::run_files::kLatest) +
          " written; continue with exac.train(resume=" + py::repr(py::str(dir)).cast<std::string>() + ")";
      e.reset();
      PyErr_SetString(PyExc_KeyboardInterrupt, what.c_str());
      throw py::error_already_set();
    }
    e->restore();  // the progress callback's own exception, after the checkpoint
    e.reset();
    throw py::error_already_set();
  }
  py::dict result = progress_dict(trainer->progress());
  result["outcome"] =
      outcome == rl::Trainer::Outcome::kReachedStopReward ? "reached_stop_reward" : "finished";
  result["dir"] = dir;
  result["checkpoint"] = run_dir.path(io::run_files::kLatest);
  const std::string best = run_dir.path(io::run_files::kBest);
  result["best"] = std::filesystem::exists(best) ? py::object(py::str(best)) : py::object(py::none());
  return result;
}

}  // namespace

void bind_train(py::module_& m) {
  m.def("train", &train, py::arg("config"), py::arg("out"), py::arg("overrides"), py::arg("resume"),
        py::arg("progress"), py::arg("progress_every"),
        "train into a run directory (the GIL released); returns the run's summary as a dict");
}

}  // namespace exac::python
