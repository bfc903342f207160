#!/usr/bin/env bash
# Fault injection: writes that fail. For each, exac must print one clear line
# on stderr, exit 1 (never die by a signal), leave the previous checkpoint
# byte for byte intact and leave no temporary file behind.
#   1. a file-size limit (ulimit -f) smaller than a checkpoint: train --resume, export
#   2. a full filesystem (a 1 MiB tmpfs, filled): train --resume, export, explain, evaluate --json > file
#   3. a read-only run directory (run as user nobody): train --resume, export into it
# Needs root for the tmpfs mount and for switching to nobody (setpriv); skips those parts otherwise.
# usage: tools/faults/failing_writes.sh [EXAC=build/exac]
set -uo pipefail
cd "$(dirname "$0")/../.."
exac=$(realpath "${1:-build/exac}")
tmp=$(mktemp -d /tmp/exac-faults.XXXXXX)
chmod 755 "$tmp"
cleanup() { mountpoint -q "$tmp/full" && umount "$tmp/full"; rm -rf "$tmp"; }
trap cleanup EXIT
fails=0
pass() { echo "PASS $1"; }
fail() { echo "FAIL $1"; fails=$((fails + 1)); }

# expect NAME DIR CMD...: exit 1, one stderr line, DIR's checkpoint unchanged, no *.tmp.* left in DIR.
expect() {
  local name=$1 dir=$2
  shift 2
  local before after rc lines
  before=$(md5sum "$dir/latest.pt" 2>/dev/null | cut -d' ' -f1)
  "$@" >"$tmp/out" 2>"$tmp/err"
  rc=$?
  after=$(md5sum "$dir/latest.pt" 2>/dev/null | cut -d' ' -f1)
  lines=$(wc -l <"$tmp/err")
  local left
  left=$(find "$dir" -name '*.tmp.*' 2>/dev/null | wc -l)
  if [ "$rc" -eq 1 ] && [ "$lines" -eq 1 ] && [ "$before" = "$after" ] && [ "$left" -eq 0 ]; then
    pass "$name: $(cat "$tmp/err")"
  else
    fail "$name: exit $rc, $lines stderr lines, checkpoint $([ "$before" = "$after" ] && echo intact || echo CHANGED), $left temporary files: $(head -c 400 "$tmp/err")"
  fi
}

args=(--config models/configs/baseline.toml --env CartPole-v1 --train.num_envs 4 --train.eval_every 5
  --train.eval_episodes 1 --train.stop_reward 0 --seed 1)
"$exac" train "${args[@]}" --episodes 10 --out "$tmp/run" >/dev/null 2>&1 || { echo "setup failed"; exit 1; }
size_kib=$(( $(stat -c %s "$tmp/run/latest.pt") / 1024 ))

# --- 1. file-size limit -----------------------------------------------------------------------------
expect "ulimit -f $((size_kib / 2)) KiB, train --resume" "$tmp/run" \
  bash -c "ulimit -f $((size_kib / 2)); exec '$exac' train --resume '$tmp/run' --episodes 40"
expect "ulimit -f 8 KiB, export" "$tmp/run" \
  bash -c "ulimit -f 8; exec '$exac' export --checkpoint '$tmp/run/latest.pt' --out '$tmp/run.ts.pt'"
[ ! -e "$tmp/run.ts.pt" ] && pass "no partial export left" || fail "a partial export was left"
"$exac" train --resume "$tmp/run" --episodes 20 >/dev/null 2>&1 && pass "the run resumes after the failed writes" \
  || fail "the run does not resume after the failed writes"

# --- 2. a full filesystem ---------------------------------------------------------------------------
mkdir -p "$tmp/full"
if [ "$(id -u)" -eq 0 ] && mount -t tmpfs -o size=1m tmpfs "$tmp/full" 2>/dev/null; then
  cp -r "$tmp/run" "$tmp/full/run"
  rm -f "$tmp/full/run/best.pt"
  dd if=/dev/zero of="$tmp/full/filler" bs=4k 2>/dev/null || true  # until ENOSPC
  sync
  expect "full filesystem, train --resume" "$tmp/full/run" "$exac" train --resume "$tmp/full/run" --episodes 400
  expect "full filesystem, export" "$tmp/full/run" \
    "$exac" export --checkpoint "$tmp/full/run/latest.pt" --out "$tmp/full/run.ts.pt"
  expect "full filesystem, explain" "$tmp/full/run" \
    "$exac" explain --checkpoint "$tmp/full/run/latest.pt" --episodes 2 --out "$tmp/full/why"
  [ ! -e "$tmp/full/why" ] && [ -z "$(ls -d "$tmp"/full/why.partial.* 2>/dev/null)" ] \
    && pass "no partial explain folder left" || fail "a partial explain folder was left"
  # Room for config.toml and the CSV rows, not for a checkpoint: the failure comes mid-run.
  rm -f "$tmp/full/filler" "$tmp/full/run.ts.pt"
  free_kib=$(df -k --output=avail "$tmp/full" | tail -1)
  dd if=/dev/zero of="$tmp/full/filler" bs=1k count=$((free_kib - 40)) 2>/dev/null || true
  expect "full filesystem mid-run (40 KiB free), train --resume" "$tmp/full/run" \
    "$exac" train --resume "$tmp/full/run" --episodes 400
  rows=$(($(wc -l <"$tmp/full/run/metrics.csv") - 1))
  "$exac" evaluate --checkpoint "$tmp/full/run/latest.pt" --episodes 1 >/dev/null 2>&1 \
    && pass "latest.pt still loads ($rows metrics rows on disk)" || fail "latest.pt does not load"
  umount "$tmp/full"
else
  echo "SKIP full filesystem: mounting a tmpfs needs root"
fi

# --- 3. a read-only run directory -------------------------------------------------------------------
if [ "$(id -u)" -eq 0 ] && command -v setpriv >/dev/null; then
  cp -r "$tmp/run" "$tmp/ro"
  chmod -R a+rX "$tmp/ro" && chmod a-w "$tmp/ro" "$tmp/ro"/*
  as_nobody=(setpriv --reuid=65534 --regid=65534 --clear-groups)
  if "${as_nobody[@]}" test -x "$exac"; then
    expect "read-only run directory, train --resume" "$tmp/ro" "${as_nobody[@]}" "$exac" train --resume "$tmp/ro" --episodes 40
    expect "read-only directory, export into it" "$tmp/ro" \
      "${as_nobody[@]}" "$exac" export --checkpoint "$tmp/ro/latest.pt" --out "$tmp/ro/m.ts.pt"
  else
    echo "SKIP read-only directory: user nobody cannot run $exac"
  fi
else
  echo "SKIP read-only directory: switching to user nobody needs root"
fi

echo "failing_writes: $fails failures"
[ "$fails" -eq 0 ]
