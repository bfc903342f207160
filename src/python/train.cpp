// exac.train's native half: a training run into a run directory, as `exac
// train` makes one (the same files, checkpoints and resumption), with the GIL
// released while the trainer works. Between iterations a sink takes the GIL
// briefly: it calls the user's progress callback (at most every
// progress_every seconds) and checks Python's signals, so that Ctrl-C stops
// the run at a resumable point, writes latest.pt and then raises
// KeyboardInterrupt, as the command line exits on SIGINT. An exception in the
// callback stops the run the same way and is raised after the checkpoint.
#include <pthread.h>
#include <pybind11/pybind11.h>
#include <pybind11/stl.h>

#include <atomic>
#include <chrono>
#include <csignal>
#include <exception>
#include <filesystem>
#include <map>
#include <memory>
#include <optional>
#include <string>
#include <thread>

#include "src/common/stop_signals.hpp"
#include "src/io/config.hpp"
#include "src/io/files.hpp"
#include "src/io/run_files.hpp"
#include "src/rl/open_run.hpp"
#include "src/rl/run_directory.hpp"
#include "src/rl/trainer.hpp"

namespace py = pybind11;

namespace exac::python {
namespace {

// While a run trains, SIGINT and SIGTERM are blocked in this thread and so in
// every thread the run starts (the update's workers, OpenMP's), and a thread
// of their own takes them with sigwait and hands each to Python as if it had
// arrived (PyErr_SetInterruptEx), or, where Python leaves the signal at its
// default action, ends the process by it as before. A signal handler that ran
// on a thread inside LibTorch's or oneDNN's kernels corrupted the heap now and
// then (docs/reliability.md, "Stop signals"); tools/signals.hpp does the same
// for the exac program.
class StopSignals {
 public:
  StopSignals() : set_(stop_signal_set()) {
    pthread_sigmask(SIG_BLOCK, &set_, &old_);
    thread_ = std::thread([this] {
      const timespec tick{0, 50'000'000};
      while (!done_.load()) {
        const int sig = sigtimedwait(&set_, nullptr, &tick);
        if (sig < 0) continue;
        struct sigaction now {};
        sigaction(sig, nullptr, &now);
        if (now.sa_handler != SIG_DFL) {
          PyErr_SetInterruptEx(sig);  // Python's handler runs at the sink's next PyErr_CheckSignals
          continue;
        }
        end_by_default_action(sig);
      }
    });
  }
  ~StopSignals() {
    done_.store(true);
    thread_.join();
    pthread_sigmask(SIG_SETMASK, &old_, nullptr);  // one that came after the thread stopped arrives now
  }
  StopSignals(const StopSignals&) = delete;
  StopSignals& operator=(const StopSignals&) = delete;

 private:
  const sigset_t set_;
  sigset_t old_{};
  std::atomic<bool> done_{false};
  std::thread thread_;
};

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
  PythonSink(py::object progress, double every_s, py::object interrupted, std::atomic<bool>& stop)
      : progress_(std::move(progress)),
        every_s_(every_s),
        interrupted_(std::move(interrupted)),
        stop_(stop) {}

  void on_iteration(const rl::Trainer& trainer) override {
    if (stop_) return;
    const auto now = std::chrono::steady_clock::now();
    const bool call = !progress_.is_none() && now - last_ >= std::chrono::duration<double>(every_s_);
    py::gil_scoped_acquire gil;
    // Ctrl-C: KeyboardInterrupt is pending, or exac.train's own SIGINT handler has noted it.
    if (PyErr_CheckSignals() != 0 || (!interrupted_.is_none() && interrupted_().cast<bool>())) {
      if (!PyErr_Occurred()) PyErr_SetNone(PyExc_KeyboardInterrupt);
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
  py::object interrupted_;  // None, or a callable that says whether Ctrl-C was pressed
  std::atomic<bool>& stop_;
  std::chrono::steady_clock::time_point last_{};
  std::optional<py::error_already_set> error_;
};

// Raises the error that stopped a run, with a note (PEP 678) saying where the run can go on from.
[[noreturn]] void raise_with_resume_note(std::exception_ptr failed, const rl::Trainer& trainer,
                                         const rl::RunDirectory& run_dir, const std::string& dir) {
  std::optional<py::error_already_set> error;
  try {
    std::rethrow_exception(failed);
  } catch (py::error_already_set& e) {
    error.emplace(std::move(e));
  } catch (py::builtin_exception& e) {  // the bridge's TypeError and ValueError
    e.set_error();
    error.emplace();
  } catch (...) {
    throw;  // exac's own errors, translated as everywhere
  }
  const py::object value = error->value();
  if (py::hasattr(value, "add_note"))
    value.attr("add_note")(
        "exac: training stopped at episode " + std::to_string(trainer.progress().episodes) + "; " +
        run_dir.path(io::run_files::kLatest) + " holds episode " +
        std::to_string(run_dir.checkpointed_episodes()) +
        ": continue with exac.train(resume=" + py::repr(py::str(dir)).cast<std::string>() + ")");
  throw std::move(*error);
}

py::dict train(const std::string& config_path, const std::string& out,
               const std::map<std::string, std::string>& overrides, const std::string& resume,
               const py::object& progress, double progress_every_s, const py::object& interrupted) {
  if (!progress.is_none() && !PyCallable_Check(progress.ptr()))
    throw py::type_error("progress must be callable (it is called with a dict), got " +
                         py::str(py::type::of(progress).attr("__name__")).cast<std::string>());
  if (!(progress_every_s >= 0)) throw py::value_error("progress_every must be >= 0 seconds");
  // Before the trainer exists, so that the threads it starts inherit the blocked signals.
  const StopSignals signals;
  rl::RunRequest request;
  if (!config_path.empty()) request.configs.push_back(config_path);
  request.out = out;
  request.resume = resume;
  request.overrides = overrides;
  request.names = {"out", "resume", "config", "train.episodes"};
  rl::OpenRun run = rl::open_run(request);
  py::module_ warnings = py::module_::import("warnings");
  for (const auto& [key, why] : run.unused) warnings.attr("warn")(key + " has no effect: " + why);
  auto& trainer = run.trainer;
  const std::string& dir = run.dir;
  const bool resuming = run.resuming;
  rl::RunDirectory run_dir(dir, *trainer, resuming);
  std::atomic<bool> stop{false};
  PythonSink sink(progress, progress_every_s, interrupted, stop);
  trainer->add_sink(&run_dir);
  trainer->add_sink(&sink);
  rl::Trainer::Outcome outcome;
  std::exception_ptr failed;  // an error inside the run (a Python environment's): raised with where to resume
  {
    py::gil_scoped_release nogil;
    try {
      outcome = trainer->run(&stop);
      run_dir.finish(*trainer, outcome);
    } catch (...) {
      failed = std::current_exception();
    }
  }
  if (failed) raise_with_resume_note(failed, *trainer, run_dir, dir);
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
  result["parameters_crc"] = trainer->parameters_crc();
  result["checkpoint"] = run_dir.path(io::run_files::kLatest);
  const std::string best = run_dir.path(io::run_files::kBest);
  result["best"] = std::filesystem::exists(best) ? py::object(py::str(best)) : py::object(py::none());
  return result;
}

}  // namespace

void bind_train(py::module_& m) {
  m.def("train", &train, py::arg("config"), py::arg("out"), py::arg("overrides"), py::arg("resume"),
        py::arg("progress"), py::arg("progress_every"), py::arg("interrupted"),
        "train into a run directory (the GIL released); returns the run's summary as a dict");
}

}  // namespace exac::python
