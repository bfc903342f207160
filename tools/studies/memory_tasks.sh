#!/usr/bin/env bash
# The memory study registered in docs/studies/memory-tasks/PLAN.md (#31): does carrying the GRU state
# through the episode pay where the reward depends on observations older than the 8-step window, and
# does it cost anything where a few steps suffice? Arms (tools/studies/configs/memory-tasks/, model1's
# shipped PPO hyperparameters for all): carried, window, model3, framestack; the window-length
# ablation (model1 window with window 1, 2, 4, 16, 32) on RepeatFirst Medium and masked CartPole.
# The Pendulum part (the plan's amendment of 2026-12-18 18:45): the same four arms with
# pendulum-novel-model1.toml's PPO hyperparameters (tools/studies/configs/memory-pendulum/) on
# Pendulum-v1 with the velocity masked, 250 000 env steps, study seeds FIRST_SEED + 700 ... The
# Pendulum critic follow-up (the plan's amendment of 2026-12-25): carried with the critic training the
# GRU against carried and window, the same settings, study seeds FIRST_SEED + 720 ...
#
# Each task is one exac compare (SEEDS=10 seeds, study seeds FIRST_SEED=0.. with training seed 4096 k,
# so that no two runs share an environment seed), greedy evaluation of each final model on EVAL=100
# unseen episodes (seeds 1000000 + i). Writes docs/studies/memory-tasks/TASK/ (exac compare's tables
# and figures). Runs and results.json live in runs/studies/memory-tasks/ (ignored); rerunning resumes.
# The study's table is written apart, from those results.json and, for a task whose runs the checkout
# lacks, from the table written before: /usr/bin/python3 tools/studies/memory_tasks.py
# runs/studies/memory-tasks docs/studies/memory-tasks, after any part.
# usage: tools/studies/memory_tasks.sh   (TASKS="repeatfirst-medium countrecall-easy cartpole-masked
#                                         cartpole-masked-100k pendulum-novel pendulum-critic" SEEDS=10 FIRST_SEED=0 EVAL=100 JOBS=2
#                                         ABLATION=1 EXAC=build/exac; LAUNCHER=slurm as the others)
# ABLATION=0 runs the main arms alone; a later run with ABLATION=1 adds the ablation's runs and
# resumes the rest, so the plan can be run in parts.
set -euo pipefail
cd "$(dirname "$0")/../.."
: "${SEED_SPACING:=4096}" "${FIRST_SEED:=0}"
export SEED_SPACING FIRST_SEED
study_first=$FIRST_SEED
seeds=${SEEDS:-10} eval=${EVAL:-100}
arms=tools/studies/configs/memory-tasks
out=docs/studies/memory-tasks
work=runs/studies/memory-tasks
all_tasks="repeatfirst-medium countrecall-easy cartpole-masked cartpole-masked-100k pendulum-novel pendulum-critic"
tasks=${TASKS:-$all_tasks}
mkdir -p "$out" "$work/configs"
# The ablation's arms: model1 window with another window length, generated from window.toml.
ablation=()
for w in 1 2 4 16 32; do
  sed -e "s|^window = 8 *$|window = $w|" "$arms/window.toml" >"$work/configs/window-$w.toml"
  grep -q "^window = $w\$" "$work/configs/window-$w.toml" || { echo "memory_tasks.sh: no window in window.toml" >&2; exit 1; }
  ablation+=("$work/configs/window-$w.toml")
done
extra=()
[ "${ABLATION:-1}" = 1 ] && extra=("${ablation[@]}")
main=("$arms/carried.toml" "$arms/window.toml" "$arms/model3.toml" "$arms/framestack.toml")
pendulum_arms() { printf 'tools/studies/configs/memory-pendulum/%s.toml\n' "$@"; }
mapfile -t pendulum < <(pendulum_arms carried window model3 framestack)
mapfile -t critic < <(pendulum_arms carried-critic carried window)
for name in $tasks; do
  budget=2000000 configs=("${main[@]}") FIRST_SEED=$study_first
  case $name in
    repeatfirst-medium) env=RepeatFirst-v0 opts=(--set env.difficulty=medium) configs+=("${extra[@]}") ;;
    countrecall-easy) env=CountRecall-v0 opts=(--set env.difficulty=easy) ;;
    cartpole-masked) env=CartPole-v1 opts=(--set env.mask_velocity=true) configs+=("${extra[@]}") ;;
    cartpole-masked-100k) env=CartPole-v1 opts=(--set env.mask_velocity=true) budget=100000
      configs=("$arms/carried.toml" "$arms/window.toml") ;;
    pendulum-novel) env=Pendulum-v1 opts=(--set env.mask_velocity=true) budget=250000
      FIRST_SEED=$((study_first + 700)) configs=("${pendulum[@]}") ;;
    pendulum-critic) env=Pendulum-v1 opts=(--set env.mask_velocity=true) budget=250000
      FIRST_SEED=$((study_first + 720)) configs=("${critic[@]}") ;;
    *) echo "memory_tasks.sh: unknown task '$name' (one of: $all_tasks)" >&2; exit 2 ;;
  esac
  source tools/studies/launcher.sh  # LAUNCHER=local|slurm, JOBS, SLURM_ARGS, SEED_SPACING, FIRST_SEED
  echo "== $name: $env ${opts[*]}, ${#configs[@]} arms x $seeds seeds x $budget env steps"
  "$exac" compare --configs "${configs[@]}" --env "$env" "${opts[@]}" --seeds "$seeds" --train-steps "$budget" \
    --eval-episodes "$eval" "${launch[@]}" --out "$work/$name" >"$work/$name.log"
  copy_compare_outputs "$work/$name" "$out/$name"
done
echo "written: $out/TASK/ for: $tasks"
