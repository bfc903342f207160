#!/usr/bin/env bash
# Two builds side by side on one machine, alternating, so that the machine's
# drift (25% or more between hours) falls on both alike: bench_train and the
# training benchmarks of bench_models, ROUNDS rounds of A then B (then B then
# A, in turn), and the median of each benchmark over the rounds.
# usage: [BENCHES="bench_envs"] tools/bench_ab.sh BUILD_A BUILD_B [ROUNDS] [FILTER]
#   e.g. tools/bench_ab.sh /path/to/old/build build 5
#   BENCHES: the benchmark binaries to alternate (default: bench_train bench_models)
set -euo pipefail
a=$1 b=$2 rounds=${3:-5} filter=${4:-train}
out=$(mktemp -d)
benches=${BENCHES:-bench_train bench_models}
run() {  # build tag round
  for bench in $benches; do
    "$1/tests/bench/$bench" --benchmark_filter="$filter" --benchmark_min_time=0.5 --benchmark_format=json \
      >"$out/$2-$bench-$3.json" 2>/dev/null
  done
}
for r in $(seq "$rounds"); do
  if [ $((r % 2)) -eq 1 ]; then run "$a" A "$r"; run "$b" B "$r"; else run "$b" B "$r"; run "$a" A "$r"; fi
  echo "round $r of $rounds done" >&2
done
/usr/bin/python3 - "$out" <<'PY'
import glob, json, statistics, sys
out = sys.argv[1]
times = {}
for f in glob.glob(f"{out}/*.json"):
    tag = f.split("/")[-1].split("-")[0]
    for b in json.load(open(f))["benchmarks"]:
        times.setdefault(b["name"], {}).setdefault(tag, []).append((b["real_time"], b["time_unit"]))
print(f"| benchmark | A (median) | B (median) | B / A |")
print("| --- | --- | --- | --- |")
for name in sorted(times):
    t = times[name]
    med = {k: statistics.median(x for x, _ in v) for k, v in t.items()}
    unit = next(iter(t.values()))[0][1]
    cell = lambda k: f"{med[k]:.2f} {unit}" if k in med else "-"  # a benchmark one build lacks
    ratio = f"{med['B'] / med['A']:.3f}" if len(med) == 2 else "-"
    print(f"| {name} | {cell('A')} | {cell('B')} | {ratio} |")
PY
rm -rf "$out"
