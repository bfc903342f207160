#!/usr/bin/env bash
# RepeatFirst Medium with 20 seeds per arm, registered in docs/studies/repeatfirst-seeds/PLAN.md (#29, #31):
# the memory study's primary comparison on that task (carried against window model1, the arms of
# tools/studies/configs/memory-tasks/ unchanged), which 10 seeds did not show, rerun on fresh seeds with
# twice as many. Each arm SEEDS runs of STEPS env steps, greedy evaluation of each final model on EVAL
# unseen episodes (seeds 1000000 + i); exac compare's own tables hold the analysis.
#
# Writes docs/studies/repeatfirst-seeds/compare/ (exac compare's tables and figures). Runs and
# results.json live in runs/studies/repeatfirst-seeds/ (ignored); rerunning resumes.
# usage: tools/studies/repeatfirst_seeds.sh   (SEEDS=20 FIRST_SEED=2100 STEPS=2000000 EVAL=100 JOBS=2
#                                             OUT=docs/studies/repeatfirst-seeds EXAC=build/exac;
#                                             LAUNCHER=slurm as the others)
set -euo pipefail
cd "$(dirname "$0")/../.."
: "${SEED_SPACING:=4096}" "${FIRST_SEED:=2100}"
export SEED_SPACING FIRST_SEED
source tools/studies/launcher.sh  # LAUNCHER=local|slurm, JOBS, SLURM_ARGS, SEED_SPACING, FIRST_SEED
seeds=${SEEDS:-20} steps=${STEPS:-2000000} eval=${EVAL:-100}
out=${OUT:-docs/studies/repeatfirst-seeds}
work=runs/studies/$(basename "$out")
arms=tools/studies/configs/memory-tasks
mkdir -p "$work"
echo "== RepeatFirst-v0 medium: carried and window, $seeds seeds x $steps env steps"
"$exac" compare --configs "$arms/carried.toml" "$arms/window.toml" --env RepeatFirst-v0 \
  --set env.difficulty=medium --seeds "$seeds" --train-steps "$steps" --eval-episodes "$eval" "${launch[@]}" \
  --out "$work/compare" >"$work/compare.log"
copy_compare_outputs "$work/compare" "$out/compare"
echo "written: $out/compare/"
