// exac: train, evaluate and explain actor-critic agents.
#include <malloc.h>

#include <CLI/CLI.hpp>
#include <algorithm>
#include <csignal>
#include <cerrno>
#include <cstdio>
#include <cstring>
#include <iostream>
#include <exception>
#include <string>
#include <vector>

#include "models/executors/kernels.hpp"
#include "models/executors/packed_gru.hpp"  // packed_kernels()
#include "src/io/config.hpp"
#include "src/io/suggest.hpp"
#include "src/version.hpp"
#include "tools/commands.hpp"

namespace {

// The command's exit code, or 1 with one line where its output did not
// reach standard output (a full disk, a closed pipe): buffered output is
// written at exit, where no write would otherwise be checked. A standard
// output closed by the caller (>&-) with nothing written is not an error.
int close_stdout(int rc) {
  errno = 0;
  std::cout.flush();
  int error = 0;
  if (std::fflush(stdout) != 0 || std::ferror(stdout) || std::cout.fail()) error = errno != 0 ? errno : EIO;
  if (std::fclose(stdout) != 0 && error == 0 && errno != EBADF) error = errno;
  if (error == 0) return rc;
  std::fprintf(stderr, "exac: cannot write standard output: %s\n", std::strerror(error));
  return rc != 0 ? rc : 1;
}

// What this build computes with (tools/crc_table.py reads the kernels).
std::string version_text() {
  const bool fused = exac::models::onednn_available();
  return std::string("exac ") + exac::kVersion + " (GRU backends: reference" + (fused ? ", fused" : "") +
         "; model kernels: " + exac::models::kernels_target() +
         (fused ? "; inference GRU: " + exac::models::packed_kernels().front() : std::string()) + ")";
}

// The first word must be a command: name the word and the nearest command,
// where CLI11 alone would say only that a subcommand is required. Returns
// exit code 2 after the message, or 0 when the word is fine.
// Hidden commands (an empty group) are accepted but never listed or suggested.
int check_first_word(int argc, char** argv, const std::vector<std::string>& names,
                     const std::vector<std::string>& hidden) {
  if (argc < 2) {
    std::string list;
    for (const auto& n : names) list += (list.empty() ? "" : ", ") + n;
    std::fprintf(stderr, "exac: no command given; commands: %s (see exac --help)\n", list.c_str());
    return 2;
  }
  const std::string first = argv[1];
  const bool is_command = std::find(names.begin(), names.end(), first) != names.end() ||
                          std::find(hidden.begin(), hidden.end(), first) != hidden.end();
  if (is_command || first == "--help" || first == "-h" || first == "--version") return 0;
  if (first.rfind('-', 0) == 0)
    std::fprintf(stderr, "exac: unknown option '%s' before the command (see exac --help)\n", first.c_str());
  else
    std::fprintf(stderr, "exac: unknown command '%s'%s (see exac --help)\n", first.c_str(),
                 exac::io::did_you_mean(first, names).c_str());
  return 2;
}

// CLI11's parse with exac's messages: -1 when the command line is fine,
// else the exit code (help and version included).
int parse(CLI::App& app, int argc, char** argv) {
  try {
    app.parse(argc, argv);
    return -1;
  } catch (const CLI::CallForHelp& e) {
    return app.exit(e);
  } catch (const CLI::CallForAllHelp& e) {
    return app.exit(e);
  } catch (const CLI::CallForVersion& e) {
    return app.exit(e);
  } catch (const CLI::ExtrasError& e) {
    // A mistyped option: name it and the nearest one the command has, where
    // CLI11 alone lists the unexpected words in reverse order.
    for (const auto* sub : app.get_subcommands())
      for (const auto& word : sub->remaining())
        if (word.rfind("--", 0) == 0) {
          std::fprintf(stderr, "exac: %s\n", exac::tools::unknown_option_message(*sub, word).c_str());
          return 2;
        }
    std::fprintf(stderr, "exac: %s (see exac --help)\n", e.what());
    return 2;
  } catch (const CLI::ParseError& e) {
    std::fprintf(stderr, "exac: %s (see exac --help)\n", e.what());
    return 2;
  }
}

// Runs the parsed command; errors become one line on stderr and the exit
// code: 2 bad input, 1 a failure, 3 an exac bug.
int run(const std::vector<exac::tools::Command>& commands) {
  try {
    (void)exac::io::gru_backend_override();  // a bad EXAC_GRU_BACKEND fails before any work
    (void)exac::tools::plain_progress_interval();  // and so does a bad EXAC_PROGRESS_SECONDS
    for (const auto& c : commands)
      if (c.app->parsed()) return close_stdout(c.run());
    return 2;
  } catch (const exac::io::UsageError& e) {
    std::fprintf(stderr, "exac: %s\n", e.what());
    return 2;
  } catch (const std::invalid_argument& e) {
    std::fprintf(stderr, "exac: %s\n", e.what());
    return 2;
  } catch (const std::logic_error& e) {
    // An exac bug: the whole message, for the report.
    std::fprintf(stderr, "exac: %s\n", e.what());
    return 3;
  } catch (const std::exception& e) {
    // LibTorch's messages run over many lines (and may start with one): the first non-empty one.
    std::string msg = e.what();
    msg.erase(0, msg.find_first_not_of(" \n\r\t"));
    std::fprintf(stderr, "exac: error: %s\n", msg.substr(0, msg.find('\n')).c_str());
    return 1;
  }
}

}  // namespace

int main(int argc, char** argv) {
  // Before any other thread exists, so that every thread inherits the blocked stop signals.
  exac::tools::start_stop_signal_thread();
  // glibc's default mmap threshold makes batch timings swing 2-6x (docs/platform.md).
  mallopt(M_MMAP_THRESHOLD, 32 << 20);
  mallopt(M_TRIM_THRESHOLD, 256 << 20);
  // A write past a file-size limit (ulimit -f) then fails with EFBIG, which
  // the atomic writer reports in one line, instead of killing exac by
  // SIGXFSZ with a temporary file left behind (tools/faults/failing_writes.sh).
  std::signal(SIGXFSZ, SIG_IGN);

  CLI::App app{"exac: explainable actor-critic reinforcement learning on LibTorch", "exac"};
  app.set_version_flag("--version", version_text());
  app.require_subcommand(1);
  app.get_formatter()->column_width(34);
  const std::vector<exac::tools::Command> commands = {
      exac::tools::add_train(app),    exac::tools::add_evaluate(app),    exac::tools::add_rollout(app),
      exac::tools::add_envs(app),     exac::tools::add_stats(app),       exac::tools::add_compare(app),
      exac::tools::add_export(app),   exac::tools::add_act(app),         exac::tools::add_explain(app),
      exac::tools::add_saliency(app), exac::tools::add_compare_task(app)};
  std::vector<std::string> names, hidden;
  for (const auto& c : commands) (c.app->get_group().empty() ? hidden : names).push_back(c.app->get_name());
  if (const int rc = check_first_word(argc, argv, names, hidden); rc != 0) return rc;
  if (const int rc = parse(app, argc, argv); rc >= 0) return rc;
  return run(commands);
}
