#include "src/rl/run_directory.hpp"

#include <fmt/format.h>

#include <filesystem>
#include <nlohmann/json.hpp>
#include <sstream>

#include "src/io/files.hpp"
#include "src/version.hpp"
#include "src/io/run_files.hpp"

namespace exac::rl {
namespace fs = std::filesystem;
namespace {

constexpr const char* kMetricsHeader = "episode,env_steps,reward,length,wall_s";
constexpr const char* kUpdatesHeader =
    "update,env_steps,policy_loss,value_loss,entropy,grad_norm,explained_variance,approx_kl,clipfrac";
constexpr const char* kEvalsHeader = "episode,env_steps,mean_reward,std_reward,best";
constexpr const char* kSwitchesHeader = "episode,current,other,current_mean,other_mean,switched";

// Keeps the header and the first `rows` data rows (a run resumed from a
// checkpoint continues exactly where the checkpoint was taken).
void cut_csv(const std::string& path, const char* header, int64_t rows) {
  std::string kept = std::string(header) + "\n";
  if (fs::exists(path)) {
    std::istringstream in(io::read_file(path));
    std::string line;
    std::getline(in, line);
    for (int64_t k = 0; k < rows && std::getline(in, line); ++k) kept += line + "\n";
  }
  io::write_file_atomic(path, kept);
}

// Whether the CSV file's header ends with `suffix` (a resumed run keeps the
// columns it began with: one header for every row).
bool header_ends_with(const std::string& path, const std::string& suffix) {
  std::istringstream in(io::read_file(path));
  std::string header;
  std::getline(in, header);
  return header.size() >= suffix.size() &&
         header.compare(header.size() - suffix.size(), suffix.size(), suffix) == 0;
}

std::ofstream open_append(const std::string& path) {
  std::ofstream out(path, std::ios::app);
  if (!out) throw std::runtime_error("cannot write '" + path + "'");
  return out;
}

}  // namespace

void RunDirectory::check_fresh(const std::string& dir) {
  std::error_code ec;
  if (!fs::exists(dir, ec)) return;
  if (!fs::is_directory(dir, ec))
    throw io::UsageError("--out '" + dir + "' exists and is not a directory");
  if (fs::exists(dir + "/" + io::run_files::kConfig, ec) || fs::exists(dir + "/" + io::run_files::kLatest, ec)) return;
  for (const auto& entry : fs::directory_iterator(dir, ec))
    if (entry.path().filename() != ".exac.lock")
      throw io::UsageError("--out '" + dir + "' is not empty and holds no exac run (it has '" +
                           entry.path().filename().string() + "'); choose a new or empty directory");
}

RunDirectory::RunDirectory(std::string dir, const Trainer& trainer, bool resuming)
    : dir_(std::move(dir)), every_s_(trainer.config().train.checkpoint_every_s) {
  std::error_code ec;
  if (!resuming) {
    if (fs::exists(path(io::run_files::kConfig)) || fs::exists(path(io::run_files::kLatest)))
      throw io::UsageError("run directory '" + dir_ + "' already holds a run; continue it with --resume " +
                           dir_ + " or choose another --out");
    fs::create_directories(dir_, ec);
    if (ec) throw std::runtime_error("cannot create run directory '" + dir_ + "': " + ec.message());
  }
  // Temporary files of a process that died while writing (write_file_atomic's
  // NAME.tmp.PID): the caller holds the directory's lock, so none is live.
  if (resuming)
    for (const std::string& d : {dir_, path(io::run_files::kSnapshots)})
      for (const auto& entry : fs::directory_iterator(d, ec))
        if (entry.path().filename().string().find(".tmp.") != std::string::npos) fs::remove(entry.path(), ec);
  // A resumed run may have a new target (--episodes): config.toml says it.
  io::write_file_atomic(path(io::run_files::kConfig), io::to_toml(trainer.config()));
  const Progress p = trainer.progress();
  with_mode_ = models::has_path_modes(trainer.model_spec().kind);
  // A regime schedule: each episode's regime index, for studies of adaptation.
  const auto env = trainer.config().env.resolve();
  const auto regimes = env.options.find("regimes");
  with_regime_ = regimes != env.options.end() && !regimes->second.empty();
  // A run begun before metrics.csv had a regime column keeps its own columns
  // when resumed (one header for every row).
  if (with_regime_ && resuming && fs::exists(path(io::run_files::kMetrics)))
    with_regime_ = header_ends_with(path(io::run_files::kMetrics), ",regime");
  if (resuming && fs::exists(path(io::run_files::kUpdates)))
    updates_kl_ = header_ends_with(path(io::run_files::kUpdates), ",clipfrac");
  const std::string metrics_header =
      std::string(kMetricsHeader) + (with_mode_ ? ",mode" : "") + (with_regime_ ? ",regime" : "");
  cut_csv(path(io::run_files::kMetrics), metrics_header.c_str(), resuming ? p.episodes : 0);
  if (with_mode_) {
    cut_csv(path(io::run_files::kSwitches), kSwitchesHeader, resuming ? p.comparisons : 0);
    switches_ = open_append(path(io::run_files::kSwitches));
  }
  const std::string updates_header =
      updates_kl_ ? kUpdatesHeader
                  : std::string(kUpdatesHeader).substr(0, std::string(kUpdatesHeader).rfind(",approx_kl"));
  cut_csv(path(io::run_files::kUpdates), updates_header.c_str(), resuming ? p.updates : 0);
  cut_csv(path(io::run_files::kEvals), kEvalsHeader, resuming ? p.evals : 0);
  metrics_ = open_append(path(io::run_files::kMetrics));
  updates_ = open_append(path(io::run_files::kUpdates));
  evals_ = open_append(path(io::run_files::kEvals));
  if (trainer.config().train.tensorboard) tensorboard_ = std::make_unique<TensorBoardSink>(dir_, p, resuming);
  last_checkpoint_ = std::chrono::steady_clock::now();
  checkpointed_ = p.episodes;
  // Snapshots: a resumed run goes on from the next multiple it has not passed (those before are on disk).
  snapshot_every_ = trainer.config().train.snapshot_every_steps;
  if (snapshot_every_ > 0) {
    next_snapshot_ = (p.env_steps / snapshot_every_ + 1) * snapshot_every_;
    fs::create_directories(path(io::run_files::kSnapshots), ec);
    if (ec)
      throw std::runtime_error("cannot create '" + path(io::run_files::kSnapshots) + "': " + ec.message());
  }
  // A fresh run is resumable from its first moment: a run stopped by an
  // error (a user's environment that raised) resumes from the last latest.pt.
  if (!resuming) checkpoint(trainer);
}

void RunDirectory::on_episode(const EpisodeRecord& r) {
  metrics_ << fmt::format("{},{},{},{},{:.3f}", r.episode, r.env_steps, r.reward, r.length, r.wall_s)
           << (with_mode_ ? std::string(",") + models::path_mode_name(r.mode) : "")
           << (with_regime_ ? fmt::format(",{}\n", r.regime) : "\n");
  if (tensorboard_) tensorboard_->on_episode(r);
}

void RunDirectory::on_update(const UpdateRecord& r) {
  updates_ << fmt::format("{},{},{:.6g},{:.6g},{:.6g},{:.6g},{:.6g}", r.update, r.env_steps, r.policy_loss,
                          r.value_loss, r.entropy, r.grad_norm, r.explained_variance)
           << (updates_kl_ ? fmt::format(",{:.6g},{:.6g}\n", r.approx_kl, r.clipfrac) : "\n");
  if (tensorboard_) tensorboard_->on_update(r);
}

void RunDirectory::on_eval(const EvalRecord& r, const Trainer& trainer) {
  evals_ << fmt::format("{},{},{},{:.6g},{}\n", r.episode, r.env_steps, r.mean_reward, r.std_reward,
                        r.improved ? 1 : 0);
  if (r.improved) trainer.save_checkpoint(path(io::run_files::kBest));
  if (tensorboard_) tensorboard_->on_eval(r, trainer);
}

void RunDirectory::on_switch(const SwitchRecord& r) {
  switches_ << fmt::format("{},{},{},{},{},{}\n", r.episode, models::path_mode_name(r.current),
                           models::path_mode_name(r.other), r.current_mean, r.other_mean,
                           r.switched ? 1 : 0);
  if (tensorboard_) tensorboard_->on_switch(r);
}

void RunDirectory::checkpoint(const Trainer& trainer) {
  metrics_.flush();
  updates_.flush();
  evals_.flush();
  if (with_mode_) switches_.flush();
  if (!metrics_ || !updates_ || !evals_ || (with_mode_ && !switches_))
    throw std::runtime_error("cannot write the CSV files in '" + dir_ + "'");
  if (tensorboard_) tensorboard_->flush();  // every event up to the checkpoint is on disk with it
  trainer.save_checkpoint(path(io::run_files::kLatest));
  last_checkpoint_ = std::chrono::steady_clock::now();
  checkpointed_ = trainer.progress().episodes;
}

// One snapshot per update that reaches a multiple of snapshot_every_ (an update that passes several
// keeps one), written as latest.pt is (atomically), so a killed run leaves no half-written file.
void RunDirectory::snapshot_if_due(const Trainer& trainer) {
  if (snapshot_every_ == 0) return;  // the default: nothing to compute at each update
  const int64_t steps = trainer.progress().env_steps;
  if (steps < next_snapshot_) return;
  trainer.save_checkpoint(fmt::format("{}/steps-{}.pt", path(io::run_files::kSnapshots), steps));
  next_snapshot_ = (steps / snapshot_every_ + 1) * snapshot_every_;
}

void RunDirectory::on_iteration(const Trainer& trainer) {
  snapshot_if_due(trainer);
  const double since =
      std::chrono::duration<double>(std::chrono::steady_clock::now() - last_checkpoint_).count();
  if (since >= every_s_) checkpoint(trainer);
  if (tensorboard_) tensorboard_->on_iteration(trainer);
}

void RunDirectory::finish(const Trainer& trainer, Trainer::Outcome outcome) {
  checkpoint(trainer);
  const Progress p = trainer.progress();
  const auto& c = trainer.config();
  nlohmann::json s;
  s["exac_version"] = kVersion;
  s["status"] = outcome == Trainer::Outcome::kInterrupted         ? "interrupted"
                : outcome == Trainer::Outcome::kReachedStopReward ? "reached_stop_reward"
                                                                  : "finished";
  s["env"] = c.env.name;
  s["model"] = c.model.kind;
  s["algorithm"] = c.train.algorithm;
  s["seed"] = c.train.seed;
  s["episodes"] = p.episodes;
  s["target_episodes"] = p.target_episodes;
  s["env_steps"] = p.env_steps;
  s["updates"] = p.updates;
  s["wall_s"] = p.wall_s;
  s["env_steps_per_s"] = p.wall_s > 0 ? p.env_steps / p.wall_s : 0.0;
  s["recent_mean_reward"] = p.recent_mean;
  s["evaluations"] = p.evals;
  if (p.evals > 0) {
    s["best_eval_mean_reward"] = p.best_eval;
    s["last_eval_mean_reward"] = p.last_eval;
  }
  if (with_mode_) {
    s["mode"] = models::path_mode_name(p.mode);
    s["mode_comparisons"] = p.comparisons;
    s["mode_switches"] = p.switches;
    s["switches_per_100_episodes"] = p.episodes > 0 ? 100.0 * p.switches / p.episodes : 0.0;
  }
  s["parameters_crc32"] = fmt::format("{:08x}", trainer.parameters_crc());
  s["files"] = {{"config", path(io::run_files::kConfig)},
                {"metrics", path(io::run_files::kMetrics)},
                {"updates", path(io::run_files::kUpdates)},
                {"evals", path(io::run_files::kEvals)},
                {"latest", path(io::run_files::kLatest)}};
  if (fs::exists(path(io::run_files::kBest))) s["files"]["best"] = path(io::run_files::kBest);
  if (with_mode_) s["files"]["switches"] = path(io::run_files::kSwitches);
  io::write_file_atomic(path(io::run_files::kSummary), s.dump(2) + "\n");
}

}  // namespace exac::rl
