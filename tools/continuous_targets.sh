#!/usr/bin/env bash
# The continuous-action targets (docs/continuous.md): each config trained on
# seeds 0-4 by tools/check_learning.sh (greedy mean of best.pt on 100 unseen
# episodes, training time), and how many of the 5 seeds pass.
#   pendulum-baseline                Pendulum-v1 >= -200 on 4 of 5 seeds, <= 60 s each
#   pendulum-model1                  Pendulum-v1 >= -200 (recurrent), <= 120 s each
#   pendulum-novel-model1            Pendulum-v1 without angular velocity >= -250, <= 300 s each
#   mountaincar-continuous-baseline  MountainCarContinuous-v0 >= 90 on 4 of 5 seeds
# usage: tools/continuous_targets.sh [CONFIG...]   (default: all four)
set -uo pipefail
cd "$(dirname "$0")/.."
configs=("$@")
[ ${#configs[@]} -gt 0 ] || configs=(pendulum-baseline mountaincar-continuous-baseline pendulum-model1 pendulum-novel-model1)
status=0
for config in "${configs[@]}"; do
  passed=0
  for seed in 0 1 2 3 4; do
    if bash tools/check_learning.sh "$seed" "$config"; then passed=$((passed + 1)); fi
  done
  echo "$config: $passed of 5 seeds pass"
  [ "$passed" -ge 4 ] || status=1
done
exit $status
