#!/usr/bin/env bash
# The short-phase switching study registered in docs/studies/switching-returns-short/PLAN.md (#31):
# tools/studies/switching_returns.sh with phases of PHASE=1000 env steps per environment, shorter than the
# switching-steps study's runs took to relearn a regime, on its own fresh seeds. Writes
# docs/studies/switching-returns-short/; runs live in runs/studies/switching-returns-short/ (ignored).
# usage: tools/studies/switching_returns_short.sh   (SEEDS=20 FIRST_SEED=1700 PHASE=1000 and the rest as
#                                                   switching_returns.sh)
set -euo pipefail
cd "$(dirname "$0")/../.."
SEEDS=${SEEDS:-20} FIRST_SEED=${FIRST_SEED:-1700} PHASE=${PHASE:-1000} \
  OUT=${OUT:-docs/studies/switching-returns-short} COMMAND="bash tools/studies/switching_returns_short.sh" \
  exec bash tools/studies/switching_returns.sh
