#!/usr/bin/env bash
# #29's missed targets with the carried arm tuned per task, registered in
# docs/studies/memory-targets-tuned/PLAN.md: on each task one search of tools/tune.py (tune_search in
# launcher.sh: TPE seeded 0, TRIALS trials, the shipped values first) over the space of
# tools/studies/configs/memory-tuned/, from the memory-tasks arms (tools/studies/configs/memory-tasks/);
# its choice then trained on fresh seeds, each final model evaluated greedily on EVAL unseen episodes
# (seeds 1000000 + i). POPGym's tasks: the carried arm alone, searched with one run of TUNE_STEPS env
# steps per trial, then trained for STEPS on SEEDS seeds. Masked CartPole-v1 at 100 000 env steps: the
# carried and the window arm, each tuned by the same search at that budget (three tuning runs per
# trial), 2 x SEEDS seeds, one run at a time (its training times are a target too).
#
# Writes docs/studies/memory-targets-tuned/: table.md and table.csv (tools/studies/memory_targets_tuned.py)
# and per task TASK/steps-N/ with the tuned configs (ARM-tuned.toml) and the searches' trials (tune-ARM.md)
# of the search at N env steps, and TASK/compare/ with exac compare's tables and figures. Runs, databases
# and results.json live in runs/studies/memory-targets-tuned/ (ignored); rerunning the same command resumes.
# Two tasks are exploratory, tried after seeing the registered runs, with the tuned config of the task they
# extend (no search of their own): noisypositiononly-medium-prevaction turns POPGym's previous-action
# feature on (env.previous_action = true, as POPGym's own baselines ran); repeatfirst-medium-anneal decays
# the learning rate to 0 over the run (train.lr_anneal = true), after every registered run solved the task
# during training and most lost it by the end.
# usage: tools/studies/memory_targets_tuned.sh   (TRIALS=16 SEEDS=10 FIRST_SEED=2300 SEED_SPACING=4096
#                                                 TUNE_SEED=10000000 EVAL=100 STEPS=2000000
#                                                 TUNE_STEPS=500000 MASKED_STEPS=100000 TASKS="..." JOBS=2
#                                                 OUT=docs/studies/memory-targets-tuned EXAC=build/exac;
#                                                 LAUNCHER=slurm as the others)
set -euo pipefail
cd "$(dirname "$0")/../.."
: "${SEED_SPACING:=4096}" "${FIRST_SEED:=2300}"
export SEED_SPACING FIRST_SEED
source tools/studies/launcher.sh  # LAUNCHER=local|slurm, JOBS, SLURM_ARGS, SEED_SPACING, FIRST_SEED
trials=${TRIALS:-16} seeds=${SEEDS:-10} eval=${EVAL:-100} tune_seed=${TUNE_SEED:-10000000}
steps=${STEPS:-2000000} tune_steps=${TUNE_STEPS:-500000} masked_steps=${MASKED_STEPS:-100000}
root_out=${OUT:-docs/studies/memory-targets-tuned}
root_work=runs/studies/$(basename "$root_out")
spaces=tools/studies/configs/memory-tuned
shipped=tools/studies/configs/memory-tasks
all_tasks="cartpole-masked noisypositiononly-medium repeatfirst-medium noisypositiononly-medium-prevaction
repeatfirst-medium-anneal"
for name in ${TASKS:-$all_tasks}; do
  budget=$steps search=$tune_steps train_seeds=1 task_seeds=$seeds tuned="carried" jobs=("${launch[@]}")
  case $name in
    noisypositiononly-medium) env=NoisyPositionOnlyCartPole-v0 opts=(--set env.difficulty=medium) ;;
    repeatfirst-medium) env=RepeatFirst-v0 opts=(--set env.difficulty=medium) ;;
    noisypositiononly-medium-prevaction)  # exploratory: the previous action observed
      env=NoisyPositionOnlyCartPole-v0 opts=(--set env.difficulty=medium --set env.previous_action=true) tuned="" ;;
    repeatfirst-medium-anneal)  # exploratory: the learning rate annealed
      env=RepeatFirst-v0 opts=(--set env.difficulty=medium --set train.lr_anneal=true) tuned="" ;;
    cartpole-masked)
      env=CartPole-v1 opts=(--set env.mask_velocity=true) budget=$masked_steps search=$masked_steps train_seeds=3
      task_seeds=$((2 * seeds)) tuned="carried window"
      [ "${LAUNCHER:-local}" = local ] && jobs+=(--jobs 1)
      ;;
    *) echo "memory_targets_tuned.sh: unknown task '$name' (one of: $all_tasks)" >&2; exit 2 ;;
  esac
  # tune_search (launcher.sh) reads work, out, space, trials and tune_seed.
  work=$root_work/$name out=$root_out/$name
  mkdir -p "$work"
  configs=()
  # An exploratory task trains the choice of the registered task it extends (its name up to the last '-').
  [ -n "$tuned" ] || configs=("$root_work/${name%-*}/steps-$search/carried-tuned.toml")
  for arm in $tuned; do
    space=$spaces/space-$arm.toml
    tune_search "$search" "$arm" "$shipped/$arm.toml" --train-seeds "$train_seeds" --set env.name="$env" "${opts[@]}"
    configs+=("$work/steps-$search/$arm-tuned.toml")
  done
  echo "== $name: $env ${opts[*]}, ${tuned:-no} search, $task_seeds seeds x $budget env steps"
  "$exac" compare --configs "${configs[@]}" --env "$env" "${opts[@]}" --seeds "$task_seeds" --train-steps "$budget" \
    --eval-episodes "$eval" "${jobs[@]}" --out "$work/compare" >"$work/compare.log"
  copy_compare_outputs "$work/compare" "$out/compare"
done
done_tasks=$(for t in $all_tasks; do if [ -f "$root_work/$t/compare/results.json" ]; then printf '%s ' "$t"; fi; done)
# shellcheck disable=SC2086
/usr/bin/python3 tools/studies/memory_targets_tuned.py "$root_work" "$root_out" $done_tasks
echo "written: $root_out/table.md and $root_out/TASK/ for: ${TASKS:-$all_tasks}"
