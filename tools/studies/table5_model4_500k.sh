#!/usr/bin/env bash
# Table 5 at 500 000 env steps with both arms tuned alike, registered in
# docs/studies/table5-model4-500k/PLAN.md (#31): model4 tuned for 500 000 env steps by study 12's search
# (tools/studies/table5_a2c.sh: the tuned Table 5 space, TRIALS trials of TRAIN_SEEDS training runs on the
# same tuning seeds, scored by the final greedy mean), against study 12's tuned A2C baseline and model4 as
# shipped, on fresh seeds.
#
# Writes docs/studies/table5-model4-500k/: table.md and table.csv (tools/studies/table5_model4_500k.py)
# and steps-500000/ with both tuned configs (model4-tuned.toml, and baseline-tuned.toml, study 12's,
# unchanged), the search's trials (tune-model4.md) and compare/ with exac compare's tables and figures.
# The search's runs and database and the comparison's runs live in runs/studies/table5-model4-500k/
# (ignored); rerunning the same command resumes.
# usage: tools/studies/table5_model4_500k.sh   (TRIALS=16 TRAIN_SEEDS=3 SEEDS=20 FIRST_SEED=2200
#                                               SEED_SPACING=4096 TUNE_SEED=9000000 EVAL=1000
#                                               OUT=docs/studies/table5-model4-500k JOBS=2 EXAC=build/exac;
#                                               LAUNCHER=slurm as the others)
set -euo pipefail
cd "$(dirname "$0")/../.."
: "${SEED_SPACING:=4096}" "${FIRST_SEED:=2200}"
export SEED_SPACING FIRST_SEED
source tools/studies/launcher.sh  # LAUNCHER=local|slurm, JOBS, SLURM_ARGS, SEED_SPACING, FIRST_SEED
# 500 000 env steps only: study 12's choice, the other arm, was tuned for that budget.
steps=500000 trials=${TRIALS:-16} train_seeds=${TRAIN_SEEDS:-3} seeds=${SEEDS:-20} eval=${EVAL:-1000}
tune_seed=${TUNE_SEED:-9000000} out=${OUT:-docs/studies/table5-model4-500k}
work=runs/studies/$(basename "$out")
# tune_search (launcher.sh) reads work, out, space, trials and tune_seed; the shipped values come first.
space=tools/studies/configs/table5-tuned/space.toml
study12=docs/studies/table5-a2c-500k/steps-500000/baseline-tuned.toml

tune_search "$steps" model4 models/configs/model4.toml --train-seeds "$train_seeds"
cp "$study12" "$work/steps-$steps/baseline-tuned.toml"
echo "== $steps env steps: the tuned model4, study 12's tuned baseline and model4 as shipped, $seeds seeds"
table5_compare "$steps" "$work/steps-$steps/model4-tuned.toml" "$work/steps-$steps/baseline-tuned.toml" \
  models/configs/model4.toml
cp "$study12" "$out/steps-$steps/baseline-tuned.toml"
/usr/bin/python3 tools/studies/table5_model4_500k.py "$work" "$out" "$steps"
echo "written: $out/table.md, $out/table.csv and steps-$steps/ (the tuned configs, the search's trials, compare/)"
