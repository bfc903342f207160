#!/usr/bin/env bash
# The tuned Table 5 study with three training runs per trial, registered in
# docs/studies/table5-tuned-3runs/PLAN.md (#31): tools/studies/table5_tuned.sh with every trial scored over
# TRAIN_SEEDS=3 training runs (tools/tune.py --train-seeds), on its own fresh seeds. Writes
# docs/studies/table5-tuned-3runs/ (tools/studies/table5_tuned_3runs.py); runs live in
# runs/studies/table5-tuned-3runs/ (ignored); rerunning resumes.
# usage: tools/studies/table5_tuned_3runs.sh   (TRAIN_SEEDS=3 FIRST_SEED=1800 and the rest as table5_tuned.sh)
set -euo pipefail
cd "$(dirname "$0")/../.."
TRAIN_SEEDS=${TRAIN_SEEDS:-3} FIRST_SEED=${FIRST_SEED:-1800} OUT=${OUT:-docs/studies/table5-tuned-3runs} \
  SUMMARY=table5_tuned_3runs exec bash tools/studies/table5_tuned.sh
