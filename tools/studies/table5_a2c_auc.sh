#!/usr/bin/env bash
# The A2C-at-500k search scored by how soon it learns, registered in docs/studies/table5-a2c-auc/PLAN.md
# (#31): study 12's search of the paper's A2C baseline (tools/studies/table5_a2c.sh: 500 000 env steps,
# the tuned Table 5 space, TRIALS trials of TRAIN_SEEDS training runs) with every trial scored by
# tools/tune.py --objective auc (the runs' mean training return, episodes weighted by length) instead of
# the final greedy mean; its choice against study 12's choice and the shipped baseline, on fresh seeds.
#
# Writes docs/studies/table5-a2c-auc/: table.md and table.csv (tools/studies/table5_a2c_auc.py) and
# steps-500000/ with both tuned configs (baseline-auc-tuned.toml, and baseline-tuned.toml, study 12's,
# unchanged), the search's trials (tune-baseline-auc.md) and compare/ with exac compare's tables and
# figures. The search's runs and database and the comparison's runs live in runs/studies/table5-a2c-auc/
# (ignored); rerunning the same command resumes.
# usage: tools/studies/table5_a2c_auc.sh   (STEPS=500000 TRIALS=16 TRAIN_SEEDS=3 SEEDS=20 FIRST_SEED=2000
#                                           SEED_SPACING=4096 TUNE_SEED=9000000 EVAL=1000
#                                           OUT=docs/studies/table5-a2c-auc JOBS=2 EXAC=build/exac;
#                                           LAUNCHER=slurm as the others)
set -euo pipefail
cd "$(dirname "$0")/../.."
: "${SEED_SPACING:=4096}" "${FIRST_SEED:=2000}"
export SEED_SPACING FIRST_SEED
source tools/studies/launcher.sh  # LAUNCHER=local|slurm, JOBS, SLURM_ARGS, SEED_SPACING, FIRST_SEED
steps=${STEPS:-500000} trials=${TRIALS:-16} train_seeds=${TRAIN_SEEDS:-3} seeds=${SEEDS:-20} eval=${EVAL:-1000}
tune_seed=${TUNE_SEED:-9000000} out=${OUT:-docs/studies/table5-a2c-auc}
work=runs/studies/$(basename "$out")
# tune_search (launcher.sh) reads work, out, space, trials, tune_seed and enqueue (the shipped values first).
space=tools/studies/configs/table5-tuned/space.toml enqueue=baseline
study12=docs/studies/table5-a2c-500k/steps-500000/baseline-tuned.toml
[ "$steps" = 500000 ] || {
  echo "table5_a2c_auc.sh: study 12's choice is for 500000 env steps, not $steps" >&2
  exit 2
}

tune_search "$steps" baseline-auc models/configs/baseline.toml --train-seeds "$train_seeds" --objective auc
cp "$study12" "$work/steps-$steps/baseline-tuned.toml"
echo "== $steps env steps: the auc-tuned, the final-tuned (study 12's) and the shipped configs, $seeds seeds"
# The auc choice first: exac compare compares the first config with each other one.
table5_compare "$steps" "$work/steps-$steps/baseline-auc-tuned.toml" "$work/steps-$steps/baseline-tuned.toml" \
  models/configs/baseline.toml
cp "$study12" "$out/steps-$steps/baseline-tuned.toml"
/usr/bin/python3 tools/studies/table5_a2c_auc.py "$work" "$out" "$steps"
echo "written: $out/table.md, $out/table.csv and steps-$steps/ (the tuned configs, the search's trials, compare/)"
