#!/usr/bin/env bash
# The A2C-at-500k study registered in docs/studies/table5-a2c-500k/PLAN.md (#31): the paper's A2C baseline
# on ChallengingCartPole-v1 with a schedule long enough to converge (500 000 env steps), its training
# hyperparameters tuned for that budget by tools/tune.py (the tuned Table 5 study's space and search, each
# trial scored over TRAIN_SEEDS training runs), against the shipped baseline, the baseline as tuned for
# 100 000 steps (docs/studies/table5-tuned) and model4 as shipped, on fresh seeds.
#
# Writes docs/studies/table5-a2c-500k/: table.md and table.csv (tools/studies/table5_a2c.py) and
# steps-500000/ with the tuned config (baseline-tuned.toml), the search's trials (tune-baseline.md) and
# compare/ with exac compare's tables and figures. The search's runs and database and the comparison's
# runs live in runs/studies/table5-a2c-500k/ (ignored); rerunning the same command resumes.
# usage: tools/studies/table5_a2c.sh   (STEPS=500000 TRIALS=16 TRAIN_SEEDS=3 SEEDS=20 FIRST_SEED=1600
#                                       SEED_SPACING=4096 TUNE_SEED=9000000 EVAL=1000
#                                       OUT=docs/studies/table5-a2c-500k JOBS=2 EXAC=build/exac;
#                                       LAUNCHER=slurm as the others)
set -euo pipefail
cd "$(dirname "$0")/../.."
: "${SEED_SPACING:=4096}" "${FIRST_SEED:=1600}"
export SEED_SPACING FIRST_SEED
source tools/studies/launcher.sh  # LAUNCHER=local|slurm, JOBS, SLURM_ARGS, SEED_SPACING, FIRST_SEED
steps=${STEPS:-500000} trials=${TRIALS:-16} train_seeds=${TRAIN_SEEDS:-3} seeds=${SEEDS:-20} eval=${EVAL:-1000}
tune_seed=${TUNE_SEED:-9000000} out=${OUT:-docs/studies/table5-a2c-500k}
work=runs/studies/$(basename "$out")
# tune_search (launcher.sh) reads work, out, space, trials and tune_seed.
space=tools/studies/configs/table5-tuned/space.toml

tune_search "$steps" baseline models/configs/baseline.toml --train-seeds "$train_seeds"
# The tuned Table 5 study's choice for 100 000 steps, under its own arm name.
cp docs/studies/table5-tuned/steps-100000/baseline-tuned.toml "$work/steps-$steps/baseline-tuned100k.toml"
echo "== $steps env steps: the tuned, the 100k-tuned and the shipped configs, $seeds seeds"
# model4 first: exac compare compares the first config with each other one.
table5_compare "$steps" models/configs/model4.toml "$work/steps-$steps/baseline-tuned.toml" \
  "$work/steps-$steps/baseline-tuned100k.toml" models/configs/baseline.toml
cp "$work/steps-$steps/baseline-tuned100k.toml" "$out/steps-$steps/baseline-tuned100k.toml"
/usr/bin/python3 tools/studies/table5_a2c.py "$work" "$out" "$steps"
echo "written: $out/table.md, $out/table.csv and steps-$steps/ (the tuned config, the search's trials, compare/)"
