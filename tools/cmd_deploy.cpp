// exac export and exac act: TorchScript exports and running them.
#include <fmt/format.h>

#include <iostream>

#include "src/deploy/deploy.hpp"
#include "src/io/config.hpp"
#include "src/io/files.hpp"
#include "tools/commands.hpp"

namespace exac::tools {

Command add_export(CLI::App& app) {
  auto* cmd = app.add_subcommand(
      "export", "Export a checkpoint as a TorchScript module that runs without exac (LibTorch or PyTorch)");
  cmd->option_defaults()->multi_option_policy(CLI::MultiOptionPolicy::TakeLast);
  struct Opts {
    std::string checkpoint, out, mode;
    bool force = false;
  };
  auto o = std::make_shared<Opts>();
  cmd->add_option("--checkpoint", o->checkpoint, "checkpoint file (latest.pt or best.pt of a run)")
      ->required();
  cmd->add_option("--out", o->out, "TorchScript file to write (written atomically)")->required();
  cmd->add_option("--mode", o->mode,
                  "model4: the path to export, bi, uni or dual (default: the checkpoint's)");
  cmd->add_flag("--force", o->force,
                "overwrite an existing --out file (never an exac checkpoint or a file of a run directory)");
  cmd->footer(
      "The module takes raw observations (the normaliser is baked in): windows [B, T, F] oldest to newest,\n"
      "newest at T-1, padding at the front, mask [B, T] with 1 for real steps. Methods: forward -> (logits,\n"
      "value), act -> greedy actions, attention -> the actor's (temporal, feature) weights, saliency ->\n"
      "|d log pi(a*|window) / d window|. Attributes: model_kind, mode, window_length, observation_names,\n"
      "exac_version, env_name, env_options, value_scale (forward's value times value_scale is in reward units).\n"
      "Before writing, the export is checked against the native model.");
  auto run = [o]() -> int {
    io::check_output_file(o->out, "--out", o->force);
    const auto r = deploy::export_checkpoint(o->checkpoint, o->out, o->mode);
    fmt::print(
        "exported {}{} (window {}) to {} ({:.0f} KB); matches the native model on {} windows (max "
        "difference {:.1e})\n",
        r.model_kind, r.mode.empty() ? "" : " mode " + r.mode, r.window_length, r.path,
        static_cast<double>(r.bytes) / 1024.0, r.checked_windows, r.max_difference);
    return 0;
  };
  return {cmd, run};
}

Command add_act(CLI::App& app) {
  auto* cmd =
      app.add_subcommand("act", "Read raw observations from stdin, write the model's actions");
  cmd->option_defaults()->multi_option_policy(CLI::MultiOptionPolicy::TakeLast);
  struct Opts {
    std::string model, checkpoint, mode;
    deploy::ActOptions act;
  };
  auto o = std::make_shared<Opts>();
  auto* model = cmd->add_option("--model", o->model, "TorchScript file made by exac export (standard ops, portable)");
  auto* checkpoint = cmd->add_option(
      "--checkpoint", o->checkpoint,
      "or a checkpoint, run by exac's native model (model.gru_backend's fused kernels: the fastest path)");
  model->excludes(checkpoint);
  checkpoint->excludes(model);
  cmd->add_option("--mode", o->mode, "with --checkpoint: model4's path, bi | uni | dual (default: the checkpoint's)")
      ->needs(checkpoint);
  cmd->add_flag(
      "--probs", o->act.probs,
      "also print the policy (the action probabilities; continuous actions: the mean and standard "
      "deviation of each value) and the critic's value (in reward units, as exac evaluate --values)");
  cmd->add_flag("--trained-scale", o->act.trained_scale,
                "print the value as the critic outputs it, in the scale it was trained in (train.normalize_rewards "
                "divides returns by their std; the export's value_scale attribute converts)");
  cmd->add_flag("--json", o->act.json, "print one JSON object per line");
  cmd->footer(
      "Input: one observation per line, numbers separated by commas or spaces, or a JSON array.\n"
      "The window of the last observations (a checkpoint with carried memory: its GRU state) is kept across\n"
      "lines; a blank line or the word reset starts a new episode.\n"
      "Output: exactly one line per input line: the action (with --probs: action,p0,p1,value), an empty "
      "line\n"
      "for an empty one (continuous actions: the action's values a0,a1, the policy's mean clipped to the\n"
      "bounds; with --probs a0,a1,mean0,mean1,std0,std1,value), and for a bad line 'error' (with --json: "
      "{\"error\": ..., \"line\": N}) while "
      "stderr\n"
      "names the line and the problem. The window is unchanged by a bad line; the exit status is then 1.");
  auto run = [o]() -> int {
    if (o->model.empty() && o->checkpoint.empty())
      throw io::UsageError("exac act needs --model FILE (an export) or --checkpoint FILE");
    const int64_t bad = o->model.empty()
                            ? deploy::act_stream_checkpoint(o->checkpoint, o->mode, std::cin, std::cout, std::cerr, o->act)
                            : deploy::act_stream(o->model, std::cin, std::cout, std::cerr, o->act);
    return bad > 0 ? 1 : 0;
  };
  return {cmd, run};
}

}  // namespace exac::tools
