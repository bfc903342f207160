#!/usr/bin/env bash
# The paper's protocol for Table 5: model4 against the baseline on
# ChallengingCartPole-v1, 300 training episodes, 1000 greedy evaluation
# episodes per run, 3 seeds (pass another count as $1), both cores; the
# consecutive training seeds 0, 1, 2 that docs/user-guide.md's table used.
# Writes runs/table5/ (table.md, table.csv, results.json, figures).
set -euo pipefail
cd "$(dirname "$0")/.."
seeds=${1:-3}
bash tools/setup.sh >/dev/null
./build/exac compare --configs models/configs/model4.toml models/configs/baseline.toml \
  --env ChallengingCartPole-v1 --seeds "$seeds" --seed-spacing 1 --train-episodes 300 --eval-episodes 1000 --jobs 2 \
  --out runs/table5
