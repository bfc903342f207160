#!/usr/bin/env bash
# The critic-memory check on the other card games, registered in docs/studies/memory-critic-cards/PLAN.md
# (#29, #31): tools/studies/memory_critic.sh on CountRecall Easy and RepeatFirst Medium, the same fresh
# study seeds for both, then one table with Holm over the two tasks (tools/studies/memory_critic.py).
# Writes docs/studies/memory-critic-cards/: table.md, table.csv and per task TASK/ (configs/, compare/).
# Runs live in runs/studies/memory-critic-cards/TASK/ (ignored); rerunning resumes.
# usage: tools/studies/memory_critic_cards.sh   (SEEDS=10 FIRST_SEED=1950 OUT=docs/studies/memory-critic-cards
#                                               and the rest as memory_critic.sh)
set -euo pipefail
cd "$(dirname "$0")/../.."
out=${OUT:-docs/studies/memory-critic-cards}
pairs=()
for task in countrecall-easy repeatfirst-medium; do
  FIRST_SEED=${FIRST_SEED:-1950} TASK=$task OUT=$out/$task NO_TABLE=1 bash tools/studies/memory_critic.sh
  pairs+=("$task=runs/studies/${out#docs/studies/}/$task/compare/results.json")  # memory_critic.sh's work
done
/usr/bin/python3 tools/studies/memory_critic.py "$out" "bash tools/studies/memory_critic_cards.sh" "${pairs[@]}"
echo "written: $out/table.md, $out/table.csv and per task $out/TASK/"
