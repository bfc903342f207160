#!/usr/bin/env bash
# exac's PPO training against a plain PyTorch-Python version of the same loop
# (tests/bench/python_ppo.py), side by side: whole processes, alternating,
# RUNS runs each, STEPS env steps per run, medians of wall time, CPU time and
# env steps per second (this machine's speed drifts between hours, so only
# figures from one run of this script compare).
# usage: tools/bench_python.sh [model4|model1 ...]   (default: model4 model1)
#   RUNS=5 STEPS=51200 BACKENDS="fused reference"
#   OLD_EXAC=/path/to/exac: also another build of exac (default backend) in
#   the same alternation, e.g. the commit before a change (its row: exac-old)
set -euo pipefail
cd "$(dirname "$0")/.."
runs=${RUNS:-5}
steps=${STEPS:-51200}
backends=${BACKENDS:-fused reference}
old_exac=${OLD_EXAC:-}
[ -z "$old_exac" ] || [ -x "$old_exac" ] || { echo "bench_python: OLD_EXAC=$old_exac is not an executable" >&2; exit 2; }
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

# The training loop's own rate (without the process start: loading LibTorch
# or importing torch): exac's summary.json, the Python loop's JSON line.
loop_rate() {  # name file key: file is one JSON object, or ends in a JSON line
  /usr/bin/python3 - "$2" "$3" >>"$tmp/$1.loop" <<'PY'
import json, sys
text = open(sys.argv[1]).read()
try:
    record = json.loads(text)
except ValueError:
    record = json.loads(text.strip().splitlines()[-1])
print(record[sys.argv[2]])
PY
}

median() { sort -n | awk '{a[NR]=$1} END {print (NR % 2) ? a[(NR+1)/2] : (a[NR/2] + a[NR/2+1]) / 2}'; }

# One exac run: the shipped config, without evaluations and mode comparisons
# (the Python loop has neither), for exactly STEPS env steps.
exac_run() {  # name model exac [env assignments...]
  local name=$1 model=$2 bin=$3
  shift 3
  rm -rf "$tmp/run"
  timed "$name" env "$@" "$bin" train --config "models/configs/$model.toml" --out "$tmp/run" \
    --train.eval_every 0 --train.switch_every 0 --train.max_env_steps "$steps" --train.stop_reward 0
  loop_rate "$name" "$tmp/run/summary.json" env_steps_per_s
}

for model in "${models[@]}"; do
  for ((r = 1; r <= runs; r++)); do
    for backend in $backends; do
      exac_run "$model-exac-$backend" "$model" ./build/exac EXAC_GRU_BACKEND="$backend"
    done
    [ -z "$old_exac" ] || exac_run "$model-exac-old" "$model" "$old_exac"
    timed "$model-python" /usr/bin/python3 tests/bench/python_ppo.py --model "$model" --steps "$steps"
    loop_rate "$model-python" "$tmp/out" steps_per_s
  done
done

echo "| model | loop | wall s (median of $runs) | CPU s | env steps/s | vs Python (wall) | in-loop env steps/s |"
echo "| --- | --- | --- | --- | --- | --- | --- |"
for model in "${models[@]}"; do
  py_wall=$(cut -d' ' -f1 "$tmp/$model-python" | median)
  for loop in $(for b in $backends; do echo "exac-$b"; done) ${old_exac:+exac-old} python; do
    wall=$(cut -d' ' -f1 "$tmp/$model-$loop" | median)
    cpu=$(cut -d' ' -f2 "$tmp/$model-$loop" | median)
    rate=$(median <"$tmp/$model-$loop.loop")
    printf '| %s | %s | %.2f | %.2f | %.0f | %.2fx | %.0f |\n' "$model" "$loop" "$wall" "$cpu" \
      "$(echo "$steps / $wall" | bc -l)" "$(echo "$py_wall / $wall" | bc -l)" "$rate"
  done
done
