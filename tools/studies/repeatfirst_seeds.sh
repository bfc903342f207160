#!/usr/bin/env bash
# RepeatFirst Medium with 20 seeds per arm, registered in docs/studies/repeatfirst-seeds/PLAN.md (#29, #31):
# the memory study's primary comparison on that task (carried against window model1, the arms of
# tools/studies/configs/memory-tasks/ unchanged), which 10 seeds did not show, rerun on fresh seeds with
# twice as many: tools/studies/memory_critic.sh with those arms. Each arm SEEDS runs of STEPS env steps,
# greedy evaluation of each final model on EVAL unseen episodes (seeds 1000000 + i); exac compare's own
# tables hold the analysis.
#
# Writes docs/studies/repeatfirst-seeds/compare/ (exac compare's tables and figures). Runs and
# results.json live in runs/studies/repeatfirst-seeds/ (ignored); rerunning resumes.
# usage: tools/studies/repeatfirst_seeds.sh   (SEEDS=20 FIRST_SEED=2100 STEPS=2000000 EVAL=100 JOBS=2
#                                             OUT=docs/studies/repeatfirst-seeds EXAC=build/exac;
#                                             LAUNCHER=slurm as the others)
set -euo pipefail
cd "$(dirname "$0")/../.."
TASK=repeatfirst-medium ARMS="carried window" SEEDS=${SEEDS:-20} FIRST_SEED=${FIRST_SEED:-2100} \
  OUT=${OUT:-docs/studies/repeatfirst-seeds} NO_TABLE=1 exec bash tools/studies/memory_critic.sh
