#!/usr/bin/env bash
# exac explain with exact t-SNE against Barnes-Hut, for recordings of 1, 2
# and 3 episodes of the shipped model4 (500 steps each): the threshold of
# --tsne-method auto (TsneOptions::exact_max). Whole commands, alternating
# the two methods within each round, medians of ROUNDS rounds.
# usage: tools/bench_tsne_method.sh   (ROUNDS=3 EPISODES="1 2 3" EXAC=build/exac)
set -euo pipefail
cd "$(dirname "$0")/.."
exac=${EXAC:-build/exac}
rounds=${ROUNDS:-3}
out=$(mktemp -d)
trap 'rm -rf "$out"' EXIT
declare -A times
for n in ${EPISODES:-1 2 3}; do
  for r in $(seq "$rounds"); do
    # Alternate which method goes first, so that neither always runs on the warmer cache.
    if [ $((r % 2)) -eq 1 ]; then order="exact barnes_hut"; else order="barnes_hut exact"; fi
    for m in $order; do
      s=$(date +%s.%N)
      "$exac" explain --checkpoint weights/model4-challenging.pt --episodes "$n" --tsne-method "$m" \
        --out "$out/$m" >/dev/null 2>&1
      times[$n.$m]+="$(echo "$(date +%s.%N) - $s" | bc) "
    done
  done
done
median() { tr ' ' '\n' | grep -v '^$' | sort -g | awk '{a[NR]=$1} END {print (NR % 2) ? a[(NR+1)/2] : (a[NR/2]+a[NR/2+1])/2}'; }
echo "episodes (steps) | exact, median s | barnes_hut, median s | rounds: $rounds"
for n in ${EPISODES:-1 2 3}; do
  printf '%s (%s) | %.2f | %.2f\n' "$n" "$((n * 500))" "$(echo "${times[$n.exact]}" | median)" \
    "$(echo "${times[$n.barnes_hut]}" | median)"
done
