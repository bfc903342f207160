#!/usr/bin/env bash
# Soak: model4 training for at least 1 M env steps, then `exac act` over 1 M
# lines, each with resident memory (VmRSS) and open file descriptors sampled
# every 2 s from /proc. After a warm-up (the first quarter of the samples)
# memory must not grow: the least-squares slope times the run's length must
# stay under 8 MiB, and the descriptor count must end where it started.
# Writes runs/soak/{train,act}_samples.csv and prints one line per phase.
# usage: tools/faults/soak.sh [STEPS=1000000] [LINES=1000000] [EXAC=build/exac]
set -euo pipefail
cd "$(dirname "$0")/../.."
steps=${1:-1000000}
lines=${2:-1000000}
exac=${3:-build/exac}
out=runs/soak
rm -rf "$out" && mkdir -p "$out"

sample() {  # pid csv: one row per 2 s until the process ends
  local pid=$1 csv=$2 t0
  t0=$(date +%s.%N)
  echo "t_s,rss_kib,fds" >"$csv"
  while kill -0 "$pid" 2>/dev/null; do
    local rss fds
    rss=$(awk '/^VmRSS:/ {print $2}' "/proc/$pid/status" 2>/dev/null || true)
    fds=$(ls "/proc/$pid/fd" 2>/dev/null | wc -l || true)
    [ -n "$rss" ] && echo "$(awk "BEGIN {print $(date +%s.%N) - $t0}"),$rss,$fds" >>"$csv"
    sleep 2
  done
}

verdict() {  # phase csv
  /usr/bin/python3 - "$1" "$2" <<'PY'
import csv, sys
phase, path = sys.argv[1], sys.argv[2]
rows = [(float(r["t_s"]), float(r["rss_kib"]), int(r["fds"])) for r in csv.DictReader(open(path))]
if len(rows) < 8:
    sys.exit(f"{phase}: only {len(rows)} samples")
warm = rows[len(rows) // 4:]
n = len(warm)
mt = sum(t for t, _, _ in warm) / n
mr = sum(r for _, r, _ in warm) / n
slope = sum((t - mt) * (r - mr) for t, r, _ in warm) / sum((t - mt) ** 2 for t, _, _ in warm)  # KiB/s
span = warm[-1][0] - warm[0][0]
growth = slope * span / 1024  # MiB over the measured span
fd_start, fd_end = warm[0][2], warm[-1][2]
ok = growth < 8 and fd_end <= fd_start
print(f"{phase}: {len(rows)} samples over {rows[-1][0]:.0f} s; RSS after warm-up {warm[0][1] / 1024:.1f} -> "
      f"{warm[-1][1] / 1024:.1f} MiB (max {max(r for _, r, _ in rows) / 1024:.1f}), slope {slope * 60:.1f} KiB/min "
      f"= {growth:+.2f} MiB over {span:.0f} s; fds {fd_start} -> {fd_end} -> {'PASS' if ok else 'FAIL'}")
sys.exit(0 if ok else 1)
PY
}

status=0
# --- training: model4, mode switching and periodic evaluations on, checkpoints every 10 s ---------------
"$exac" train --config models/configs/model4.toml --env CartPole-v1 --train.stop_reward 0 --episodes 100000000 \
  --train.checkpoint_every_s 10 --out "$out/train" >"$out/train.log" 2>&1 &
pid=$!
sample "$pid" "$out/train_samples.csv" &
sampler=$!
while kill -0 "$pid" 2>/dev/null; do
  done_steps=$(tail -n 1 "$out/train/metrics.csv" 2>/dev/null | cut -d, -f2 || true)  # none before the first episode
  [[ "$done_steps" =~ ^[0-9]+$ ]] && [ "$done_steps" -ge "$steps" ] && break
  sleep 2
done
kill -TERM "$pid" 2>/dev/null || true
wait "$pid" || true
wait "$sampler" || true
echo "train: $(tail -n 1 "$out/train/metrics.csv" | cut -d, -f2) env steps ($(grep -c . "$out/train/metrics.csv") episodes)"
verdict train "$out/train_samples.csv" || status=1

# --- act: 1 M observation lines through the shipped model4 export, an episode break every 500 ----------
/usr/bin/python3 -c "
import math, sys
w = sys.stdout.write
for i in range($lines):
    if i % 500 == 499:
        w('\n')
        continue
    t = i * 0.02
    w(f'{0.1 * math.sin(t):.4f},{0.05 * math.cos(t):.4f},{0.02 * math.sin(3 * t):.4f},{0.1 * math.cos(2 * t):.4f}\n')
" >"$out/act_input.txt"
"$exac" act --model weights/model4-challenging.torchscript.pt <"$out/act_input.txt" >"$out/act_output.txt" \
  2>"$out/act.err" &
pid=$!
sample "$pid" "$out/act_samples.csv"
wait "$pid" || status=1
in_lines=$(wc -l <"$out/act_input.txt")
out_lines=$(wc -l <"$out/act_output.txt")
echo "act: $in_lines lines in, $out_lines lines out, $(grep -c . "$out/act.err" || true) stderr lines"
[ "$in_lines" -eq "$out_lines" ] || status=1
verdict act "$out/act_samples.csv" || status=1
rm -f "$out/act_input.txt" "$out/act_output.txt"
exit $status
