#!/usr/bin/env bash
# exac's PPO training against a plain PyTorch-Python version of the same loop
# (tests/bench/python_ppo.py), side by side: whole processes, alternating,
# RUNS runs each, STEPS env steps per run, medians of wall time, CPU time and
# env steps per second (this machine's speed drifts between hours, so only
# figures from one run of this script compare).
# usage: tools/bench_python.sh [model4|model1 ...]   (default: model4 model1)
#   RUNS=5 STEPS=51200 BACKENDS="onednn torch"
set -euo pipefail
cd "$(dirname "$0")/.."
runs=${RUNS:-5}
steps=${STEPS:-51200}
backends=${BACKENDS:-onednn torch}
models=("$@")
[ ${#models[@]} -gt 0 ] || models=(model4 model1)
[ -x build/exac ] || bash tools/setup.sh
tmp=$(mktemp -d)
trap 'rm -rf "$tmp"' EXIT

# One timed run; appends "wall cpu" to $tmp/$1.
timed() {
  local name=$1
  shift
  local start end
  start=$(date +%s.%N)
  /usr/bin/time -f "%U %S" -o "$tmp/time" "$@" >"$tmp/out" 2>&1 || {
    echo "bench_python: '$*' failed:" >&2
    tail -5 "$tmp/out" >&2
    exit 1
  }
  end=$(date +%s.%N)
  read -r user sys <"$tmp/time"
  echo "$(echo "$end - $start" | bc -l) $(echo "$user + $sys" | bc -l)" >>"$tmp/$name"
}

median() { sort -n | awk '{a[NR]=$1} END {print (NR % 2) ? a[(NR+1)/2] : (a[NR/2] + a[NR/2+1]) / 2}'; }

for model in "${models[@]}"; do
  for ((r = 1; r <= runs; r++)); do
    for backend in $backends; do
      rm -rf "$tmp/run"
      # The shipped config, without evaluations and mode comparisons (the
      # Python loop has neither), for exactly STEPS env steps.
      timed "$model-exac-$backend" env EXAC_GRU_BACKEND="$backend" ./build/exac train \
        --config "models/configs/$model.toml" --out "$tmp/run" \
        --train.eval_every 0 --train.switch_every 0 --train.max_env_steps "$steps" --train.stop_reward 0
    done
    timed "$model-python" /usr/bin/python3 tests/bench/python_ppo.py --model "$model" --steps "$steps"
  done
done

echo "| model | loop | wall s (median of $runs) | CPU s | env steps/s | vs Python (wall) |"
echo "| --- | --- | --- | --- | --- | --- |"
for model in "${models[@]}"; do
  py_wall=$(cut -d' ' -f1 "$tmp/$model-python" | median)
  for loop in $(for b in $backends; do echo "exac-$b"; done) python; do
    wall=$(cut -d' ' -f1 "$tmp/$model-$loop" | median)
    cpu=$(cut -d' ' -f2 "$tmp/$model-$loop" | median)
    printf '| %s | %s | %.2f | %.2f | %.0f | %.2fx |\n' "$model" "$loop" "$wall" "$cpu" \
      "$(echo "$steps / $wall" | bc -l)" "$(echo "$py_wall / $wall" | bc -l)"
  done
done
