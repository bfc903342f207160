#!/usr/bin/env bash
# Wall time of `exac explain` over 10 episodes of the shipped model4 checkpoint
# (5000 steps: recording, gradient and integrated-gradient saliency, PCA,
# Barnes-Hut t-SNE, k-means, 7 figures, report), median of 3 runs per GRU
# backend, the backends alternating (docs/gru_kernels.md).
# usage: tools/bench_explain.sh [CHECKPOINT]   (BACKENDS="fused reference")
set -euo pipefail
cd "$(dirname "$0")/.."
bash tools/setup.sh >/dev/null
ck=${1:-weights/model4-challenging.pt}
backends=${BACKENDS:-fused reference}
declare -A times
for i in 1 2 3; do
  for b in $backends; do
    rm -rf runs/bench_explain
    start=$EPOCHREALTIME
    EXAC_GRU_BACKEND=$b ./build/exac explain --checkpoint "$ck" --episodes 10 --out runs/bench_explain >/dev/null
    end=$EPOCHREALTIME
    times[$b]+="$(awk "BEGIN { print $end - $start }") "
  done
done
rm -rf runs/bench_explain
for b in $backends; do
  printf '%s\n' ${times[$b]} | sort -n | sed -n 2p |
    xargs printf "exac explain, 10 episodes of %s, gru_backend %s: median %.1f s of 3\n" "$ck" "$b"
done
