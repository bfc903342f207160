#!/usr/bin/env bash
# Wall time of `exac explain` over 10 episodes of the shipped model4 checkpoint
# (5000 steps: recording, gradient and integrated-gradient saliency, PCA,
# Barnes-Hut t-SNE, k-means, 7 figures, report), median of 3 runs.
# usage: tools/bench_explain.sh [CHECKPOINT]
set -euo pipefail
cd "$(dirname "$0")/.."
bash tools/setup.sh >/dev/null
ck=${1:-weights/model4-challenging.pt}
times=()
for i in 1 2 3; do
  rm -rf runs/bench_explain
  start=$EPOCHREALTIME
  ./build/exac explain --checkpoint "$ck" --episodes 10 --out runs/bench_explain >/dev/null
  end=$EPOCHREALTIME
  times+=("$(awk "BEGIN { print $end - $start }")")
done
printf '%s\n' "${times[@]}" | sort -n | sed -n 2p | xargs printf "exac explain, 10 episodes of %s: median %.1f s of 3\n" "$ck"
