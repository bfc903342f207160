#!/usr/bin/env bash
# The memory study's "how far back does it look" figure (docs/studies/memory-tasks/PLAN.md, Analysis:
# descriptive, no test): exac saliency (gradients of the chosen action's log-probability) on the final
# model of every carried and window run of the study's three tasks, over EPISODES=10 greedy episodes
# unseen in training and evaluation (seeds 2000000 + i). A carried model is explained over a horizon
# of the whole episode on the card games (RepeatFirst Medium 415 steps, CountRecall Easy 51) and of
# 64 steps on masked CartPole (episodes of up to 500 steps; docs/memory.md, "Explanations through
# memory"); a window model over its window of 8. Needs the study's runs (tools/studies/memory_tasks.sh);
# writes runs/studies/memory-tasks/TASK/lag/ (one saliency JSON per run; rerunning resumes) and
# docs/studies/memory-tasks/lag.md, lag.csv and lag/ (the figure; tools/studies/memory_lag.py).
# usage: tools/studies/memory_lag.sh   (EPISODES=10 EXAC=build/exac)
set -euo pipefail
cd "$(dirname "$0")/../.."
source tools/studies/launcher.sh  # EXAC
episodes=${EPISODES:-10}
work=runs/studies/memory-tasks
out=docs/studies/memory-tasks
for task in repeatfirst-medium countrecall-easy cartpole-masked; do
  case $task in
    repeatfirst-medium) horizon=415 ;;
    countrecall-easy) horizon=51 ;;
    cartpole-masked) horizon=64 ;;
  esac
  [ -d "$work/$task/runs" ] || { echo "memory_lag.sh: $work/$task has no runs (run tools/studies/memory_tasks.sh)" >&2; exit 1; }
  mkdir -p "$work/$task/lag"
  echo "== $task: saliency by lag, horizon $horizon, $episodes episodes per run"
  for run in "$work/$task"/runs/carried-seed*/ "$work/$task"/runs/window-seed*/; do
    run=${run%/}
    f="$work/$task/lag/$(basename "$run").json"
    [ -f "$f" ] && continue
    reach=()
    case $(basename "$run") in carried-*) reach=(--horizon "$horizon") ;; esac  # a window model refuses one
    "$exac" saliency --checkpoint "$run/latest.pt" --episodes "$episodes" "${reach[@]}" --json >"$f.part"
    mv "$f.part" "$f"
  done
done
/usr/bin/python3 tools/studies/memory_lag.py "$work" "$out"
echo "written: $out/lag.md, $out/lag.csv, $out/lag/"
