#!/usr/bin/env bash
# Whole exac commands timed side by side for two builds, alternating, RUNS
# rounds, medians of wall time: `exac evaluate` of 1000 episodes and
# `exac explain` of 10 episodes of the shipped model4 checkpoint.
# usage: [CK=CHECKPOINT] tools/bench_commands_ab.sh OLD_EXAC NEW_EXAC [RUNS]
#   (build OLD_EXAC from another commit: git worktree add /tmp/old COMMIT &&
#    cmake -S /tmp/old -B /tmp/old/build -G Ninja -DCMAKE_BUILD_TYPE=Release -DEXAC_BUILD_TESTS=OFF &&
#    cmake --build /tmp/old/build --target exac)
set -euo pipefail
cd "$(dirname "$0")/.."
[ $# -ge 2 ] || { echo "usage: tools/bench_commands_ab.sh OLD_EXAC NEW_EXAC [RUNS]" >&2; exit 2; }
old=$1 new=$2 runs=${3:-3}
for b in "$old" "$new"; do [ -x "$b" ] || { echo "bench_commands_ab: no executable at $b" >&2; exit 2; }; done
tmp=$(mktemp -d)
trap 'rm -rf "$tmp"' EXIT
# CK: the checkpoint (default the shipped model4); an OLD_EXAC from before a
# config key existed cannot read newer checkpoints: give it one it can.
ck=${CK:-weights/model4-challenging.pt}
median() { sort -n | awk '{a[NR]=$1} END {print (NR % 2) ? a[(NR+1)/2] : (a[NR/2] + a[NR/2+1]) / 2}'; }
run() {  # name binary command...
  local name=$1 bin=$2
  shift 2
  rm -rf "$tmp/out"
  local start=$EPOCHREALTIME
  "$bin" "$@" >"$tmp/stdout" 2>"$tmp/stderr" || { echo "bench_commands_ab: $bin $* failed:" >&2; tail -3 "$tmp/stderr" >&2; exit 1; }
  awk "BEGIN { print $EPOCHREALTIME - $start }" >>"$tmp/$name"
}
for ((r = 1; r <= runs; r++)); do
  for side in old new; do
    bin=$old
    [ $side = new ] && bin=$new
    run "evaluate-$side" "$bin" evaluate --checkpoint $ck --episodes 1000 --json
    cp "$tmp/stdout" "$tmp/evaluate-$side.json"
    run "explain-$side" "$bin" explain --checkpoint $ck --episodes 10 --out "$tmp/out"
  done
done
same=$(/usr/bin/python3 -c "import json,sys; a,b=(json.load(open(sys.argv[k]))['rewards'] for k in (1,2)); print('the same rewards' if a==b else 'DIFFERENT rewards')" "$tmp/evaluate-old.json" "$tmp/evaluate-new.json")
echo "| command | old (s) | new (s) | old / new |"
echo "| --- | --- | --- | --- |"
for c in evaluate explain; do
  o=$(median <"$tmp/$c-old") n=$(median <"$tmp/$c-new")
  printf '| %s | %.2f | %.2f | %.2fx |\n' "$c" "$o" "$n" "$(echo "$o / $n" | bc -l)"
done
echo "evaluate: $same (1000 episodes)"
