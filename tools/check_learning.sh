#!/usr/bin/env bash
# "It must actually learn": trains each model with its default config and
# evaluates best.pt greedily over 100 episodes (seeds 1000000..1000099, never
# seen in training or in the periodic evaluations that chose best.pt).
#   baseline  CartPole-v1, ChallengingCartPole-v1   mean >= 475 within 60 s of training
#   model4    ChallengingCartPole-v1                 mean >= 475 within 120 s
#   model1    CartPole-v1                            mean >= 475 within 120 s
#   model3    CartPole-v1                            mean >= 475 within 120 s
#   acrobot-baseline      Acrobot-v1                 mean >= -100 within 300 s (Gymnasium's threshold)
#   acrobot-model4        Acrobot-v1                 mean >= -100 within 300 s
#   mountaincar-baseline  MountainCar-v0             mean >= -130 within 600 s
#   pendulum-baseline     Pendulum-v1                mean >= -200 within 60 s (continuous actions)
#   pendulum-model1       Pendulum-v1                mean >= -200 within 120 s
#   pendulum-novel-model1 Pendulum-v1, no velocity   mean >= -250 within 300 s
#   mountaincar-continuous-baseline  MountainCarContinuous-v0  mean >= 90 within 300 s
# (tools/continuous_targets.sh runs the continuous ones over 5 seeds.)
# usage: tools/check_learning.sh [SEED] [MODEL...]   (default: seed 0, every model)
set -euo pipefail
cd "$(dirname "$0")/.."
seed=${1:-0}
shift || true
models=("$@")
[ ${#models[@]} -gt 0 ] || models=(baseline model4 model1 model3 acrobot-baseline acrobot-model4 mountaincar-baseline)
bash tools/setup.sh >/dev/null
mkdir -p runs/check_learning
status=0
check() {  # config env limit_s [target mean]
  local config=$1 env=$2 limit=$3 target=${4:-475} name
  name=$(basename "$config" .toml)
  local run=runs/check_learning/$name-$env-seed$seed
  rm -rf "$run"
  ./build/exac train --config "$config" --env "$env" --seed "$seed" --out "$run" >"$run.log" 2>&1 \
    || { echo "$name on $env: training failed, see $run.log"; status=1; return; }
  ./build/exac evaluate --checkpoint "$run/best.pt" --episodes 100 --json >"$run/eval100.json"
  /usr/bin/python3 - "$run" "$name" "$env" "$limit" "$target" <<'PY' || status=1
import json, sys
run, name, env, limit, target = sys.argv[1], sys.argv[2], sys.argv[3], float(sys.argv[4]), float(sys.argv[5])
s = json.load(open(f"{run}/summary.json"))
e = json.load(open(f"{run}/eval100.json"))
ok = e["mean_reward"] >= target and s["wall_s"] <= limit
modes = f"; {s['mode_switches']} mode switches in {s['mode_comparisons']} comparisons, ends in {s['mode']}" if "mode" in s else ""
print(f"{name} on {env}: eval mean {e['mean_reward']:.2f} +- {e['std_reward']:.2f} over 100 episodes; "
      f"(target {target:g}); trained {s['wall_s']:.1f} s (limit {limit:.0f}), {s['env_steps']} env steps, {s['episodes']} episodes"
      f"{modes} -> {'PASS' if ok else 'FAIL'}")
sys.exit(0 if ok else 1)
PY
}
for m in "${models[@]}"; do
  case $m in
    baseline) check models/configs/baseline.toml CartPole-v1 60
              check models/configs/baseline.toml ChallengingCartPole-v1 60 ;;
    model4) check models/configs/model4.toml ChallengingCartPole-v1 120 ;;
    model1|model2|model3) check "models/configs/$m.toml" CartPole-v1 120 ;;
    acrobot-baseline|acrobot-model4) check "models/configs/$m.toml" Acrobot-v1 300 -100 ;;
    mountaincar-baseline) check "models/configs/$m.toml" MountainCar-v0 600 -130 ;;
    pendulum-baseline|pendulum-model1) check "models/configs/$m.toml" Pendulum-v1 "$([ "$m" = pendulum-baseline ] && echo 60 || echo 120)" -200 ;;
    pendulum-novel-model1) check "models/configs/$m.toml" Pendulum-v1 300 -250 ;;
    mountaincar-continuous-baseline) check "models/configs/$m.toml" MountainCarContinuous-v0 300 90 ;;
    *) echo "unknown model '$m' (baseline, model1, model2, model3, model4, acrobot-baseline, acrobot-model4," \
         "mountaincar-baseline, pendulum-baseline, pendulum-model1, pendulum-novel-model1," \
         "mountaincar-continuous-baseline)" >&2; exit 2 ;;
  esac
done
exit $status
