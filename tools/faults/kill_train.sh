#!/usr/bin/env bash
# Fault injection: SIGKILL `exac train` at N random moments (checkpoints are
# written every 0.2 s, so many kills land while one is being written). After
# each kill: latest.pt must load (exac evaluate), --resume must continue, and
# the resumed run's final parameters must equal an uninterrupted run's.
# usage: tools/faults/kill_train.sh [N=20] [EXAC=build/exac]
set -euo pipefail
cd "$(dirname "$0")/../.."
n=${1:-20}
exac=${2:-build/exac}
tmp=$(mktemp -d)
trap 'rm -rf "$tmp"' EXIT
args=(--config models/configs/baseline.toml --env CartPole-v1 --train.num_envs 8 --train.eval_every 0
  --train.stop_reward 0 --train.checkpoint_every_s 0.2 --episodes 3000 --seed 7)
"$exac" train "${args[@]}" --out "$tmp/whole" >/dev/null
want=$(/usr/bin/python3 -c "import json; print(json.load(open('$tmp/whole/summary.json'))['parameters_crc32'])")
fails=0
for k in $(seq "$n"); do
  run="$tmp/run$k"
  "$exac" train "${args[@]}" --out "$run" >/dev/null 2>&1 &
  pid=$!
  sleep "$(/usr/bin/python3 -c "import random; print(round(random.uniform(0.3, 2.5), 3))")"
  kill -KILL "$pid" 2>/dev/null || true
  wait "$pid" 2>/dev/null || true
  if [ ! -e "$run/latest.pt" ]; then
    echo "kill $k: before the first checkpoint (nothing to resume; left: $(ls -A "$run" 2>/dev/null | paste -sd' ' || true))"
    continue
  fi
  leftovers=$(ls "$run" | grep -c '\.tmp\.' || true)
  if ! "$exac" evaluate --checkpoint "$run/latest.pt" --episodes 2 >/dev/null 2>"$tmp/err"; then
    echo "kill $k: FAIL latest.pt does not load: $(cat "$tmp/err")"; fails=$((fails + 1)); continue
  fi
  if ! "$exac" train --resume "$run" >/dev/null 2>"$tmp/err"; then
    echo "kill $k: FAIL resume: $(cat "$tmp/err")"; fails=$((fails + 1)); continue
  fi
  got=$(/usr/bin/python3 -c "import json; print(json.load(open('$run/summary.json'))['parameters_crc32'])")
  left_after=$(ls "$run" | grep -c '\.tmp\.' || true)
  if [ "$got" != "$want" ]; then
    echo "kill $k: FAIL resumed parameters $got, uninterrupted $want"; fails=$((fails + 1))
  else
    echo "kill $k: ok (loads, resumes, parameters equal; the kill left $leftovers temporary file(s), $left_after after resume)"
  fi
  rm -rf "$run"
done
echo "kill_train: $((n - fails)) passed, $fails failed"
[ "$fails" -eq 0 ]
