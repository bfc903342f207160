#!/usr/bin/env bash
# "It must actually learn": trains the baseline with its default config
# (models/configs/baseline.toml) on CartPole-v1 and ChallengingCartPole-v1 and
# evaluates best.pt greedily over 100 episodes (seeds 1000000..1000099, never
# seen in training or in the periodic evaluations that chose best.pt).
# Passes when both reach a mean of at least 475 within 60 s of training.
# usage: tools/check_learning.sh [SEED]
set -euo pipefail
cd "$(dirname "$0")/.."
seed=${1:-0}
bash tools/setup.sh >/dev/null
status=0
for env in CartPole-v1 ChallengingCartPole-v1; do
  run=runs/check_learning/$env-seed$seed
  rm -rf "$run" && mkdir -p runs/check_learning
  ./build/exac train --config models/configs/baseline.toml --env "$env" --seed "$seed" --out "$run" >"$run.log" 2>&1 \
    || { echo "$env: training failed, see $run.log"; status=1; continue; }
  ./build/exac evaluate --checkpoint "$run/best.pt" --episodes 100 --json >"$run/eval100.json"
  /usr/bin/python3 - "$run" "$env" <<'PY' || status=1
import json, sys
run, env = sys.argv[1], sys.argv[2]
s = json.load(open(f"{run}/summary.json"))
e = json.load(open(f"{run}/eval100.json"))
ok = e["mean_reward"] >= 475 and s["wall_s"] <= 60
print(f"{env}: eval mean {e['mean_reward']:.2f} +- {e['std_reward']:.2f} over 100 episodes; "
      f"trained {s['wall_s']:.1f} s, {s['env_steps']} env steps, {s['episodes']} episodes "
      f"({s['env_steps_per_s']:.0f} steps/s) -> {'PASS' if ok else 'FAIL'}")
sys.exit(0 if ok else 1)
PY
done
exit $status
