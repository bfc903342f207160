#include "src/rl/open_run.hpp"

#include <filesystem>
#include <stdexcept>

#include "src/io/config.hpp"
#include "src/io/run_files.hpp"
#include "src/rl/run_directory.hpp"

namespace exac::rl {
namespace {

void resume_run(const RunRequest& r, OpenRun& run) {
  const RunArgNames& n = r.names;
  if (!r.out.empty()) throw io::UsageError("give either " + n.out + " or " + n.resume + ", not both");
  if (!r.configs.empty()) throw io::UsageError(n.resume + " uses the run's saved config; drop " + n.config);
  for (const auto& [key, v] : r.overrides)
    if (key != "train.episodes")
      throw io::UsageError(n.resume + " uses the run's saved config; only " + n.episodes +
                           " may be given, not " + key);
  run.dir = r.resume;
  run.lock = std::make_unique<io::DirectoryLock>(run.dir);  // before reading latest.pt
  const std::string latest = run.dir + "/" + io::run_files::kLatest;
  if (!std::filesystem::exists(latest))
    throw std::runtime_error("run directory '" + run.dir + "' has no latest.pt to resume from");
  run.trainer = Trainer::resume(latest);
  if (const auto it = r.overrides.find("train.episodes"); it != r.overrides.end()) {
    io::Config probe;
    io::set_field(probe, "train.episodes", it->second);
    run.trainer->set_target_episodes(probe.train.episodes);
  }
  if (r.before_directory) r.before_directory();
}

void fresh_run(const RunRequest& r, OpenRun& run) {
  const RunArgNames& n = r.names;
  if (r.out.empty())
    throw io::UsageError(n.out + " (the run directory to create) is required, or " + n.resume);
  run.dir = r.out;
  RunDirectory::check_fresh(run.dir);
  if (r.configs.size() > 1)
    throw io::UsageError(n.config + " was given " + std::to_string(r.configs.size()) +
                         " times; give one file (later flags override its keys)");
  io::Config config = r.configs.empty() ? io::Config{} : io::load_config_file(r.configs[0]);
  for (const auto& [key, v] : r.overrides) io::set_field(config, key, v);
  config.validate();
  for (const auto& [key, v] : r.overrides)
    if (std::string why = io::unused_reason(config, key); !why.empty()) run.unused.emplace_back(key, why);
  run.trainer = std::make_unique<Trainer>(config);
  if (r.before_directory) r.before_directory();
  run.lock = std::make_unique<io::DirectoryLock>(run.dir);
}

}  // namespace

OpenRun open_run(const RunRequest& request) {
  OpenRun run;
  run.resuming = !request.resume.empty();
  if (run.resuming)
    resume_run(request, run);
  else
    fresh_run(request, run);
  return run;
}

}  // namespace exac::rl
