#!/usr/bin/env bash
# The tuned Table 5 study registered in docs/studies/table5-tuned/PLAN.md (#31): model4 against the paper's
# baseline on ChallengingCartPole-v1 at equal budgets of env steps, each arm's training hyperparameters
# first tuned for each budget by tools/tune.py with the same number of trials over the same space
# (tools/studies/configs/table5-tuned/space.toml, the shipped values tried first), on a training seed and
# evaluation episodes that no reported run uses; then the tuned and the shipped configs compared on fresh
# seeds.
#
# Writes docs/studies/table5-tuned/: table.md and table.csv (tools/studies/table5_tuned.py) and per budget
# steps-N/ with the tuned configs (ARM-tuned.toml), each search's trials (tune-ARM.md) and compare/ with
# exac compare's tables and figures. The searches' runs and databases and the comparisons' runs live in
# runs/studies/table5-tuned/ (ignored); rerunning the same command resumes (a search runs only the
# trials it still lacks).
# usage: tools/studies/table5_tuned.sh   (BUDGETS="15000 100000" TRIALS=16 SEEDS=20 FIRST_SEED=1400
#                                         SEED_SPACING=4096 TUNE_SEED=9000000 EVAL=1000 TRAIN_SEEDS=1
#                                         OUT=docs/studies/table5-tuned SUMMARY=table5_tuned JOBS=2
#                                         EXAC=build/exac;
#                                         LAUNCHER=slurm as the others)
set -euo pipefail
cd "$(dirname "$0")/../.."
: "${SEED_SPACING:=4096}" "${FIRST_SEED:=1400}"
export SEED_SPACING FIRST_SEED
source tools/studies/launcher.sh  # LAUNCHER=local|slurm, JOBS, SLURM_ARGS, SEED_SPACING, FIRST_SEED
budgets=${BUDGETS:-15000 100000} trials=${TRIALS:-16} train_seeds=${TRAIN_SEEDS:-1} seeds=${SEEDS:-20}
eval=${EVAL:-1000}
tune_seed=${TUNE_SEED:-9000000} out=${OUT:-docs/studies/table5-tuned}
work=runs/studies/$(basename "$out")
# tune_search (launcher.sh) reads work, out, space, trials and tune_seed.
space=tools/studies/configs/table5-tuned/space.toml

for steps in $budgets; do
  tune_search "$steps" model4 models/configs/model4.toml --train-seeds "$train_seeds"
  tune_search "$steps" baseline models/configs/baseline.toml --train-seeds "$train_seeds"
  echo "== $steps env steps: the tuned and the shipped configs, $seeds seeds"
  table5_compare "$steps" "$work/steps-$steps/model4-tuned.toml" "$work/steps-$steps/baseline-tuned.toml" \
    models/configs/model4.toml models/configs/baseline.toml
done
# shellcheck disable=SC2086  # the budgets are words
/usr/bin/python3 "tools/studies/${SUMMARY:-table5_tuned}.py" "$work" "$out" $budgets
echo "written: $out/table.md, $out/table.csv and per budget the tuned configs, the searches' trials and compare/"
