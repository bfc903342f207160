#!/usr/bin/env bash
# Study 2 (issue #13): does model4's mode switching help under
# non-stationarity? ChallengingCartPole-v1, with and without velocity
# masking, with a regime schedule that changes the dynamics twice during
# training (per environment: from its episode 25 a heavier, longer pole;
# from episode 50 a short pole and a weaker push). model4 with switching (the
# shipped config: compare every 20 episodes on 5 seeds, switch at +5%)
# against model4 fixed in bi, fixed in uni, and dual (both paths fused), and
# three switching variants: threshold 0, 20 comparison episodes, comparing
# every 5 episodes. Equal env-step budget, SEEDS seeds, greedy evaluation
# over EVAL unseen episodes. Mode comparisons play the regime in force
# (envs::Env::settings_in_force). exac compare's evaluation plays fresh
# environments, which start in regime 0 (the original dynamics: what the
# agent kept); each run is also evaluated on the same episodes in the last
# regime (eval_final_regime.json beside its eval.json), which is what the
# agent should have adapted to.
#
# Writes docs/studies/switching/: table.md and table.csv (headline),
# configs/ (the variants, generated from models/configs/model4.toml), and per
# task TASK/ with exac compare's outputs (its "Regime shifts" table: reward
# before and after each shift and episodes to recover). Runs live in
# runs/studies/switching/ (ignored); rerun after an interruption and it resumes.
# usage: tools/studies/switching.sh      (LAUNCHER=local|slurm SEEDS=5 STEPS=300000 EVAL=1000 TASKS="plain masked")
set -euo pipefail
cd "$(dirname "$0")/../.."
source tools/studies/launcher.sh  # LAUNCHER=local|slurm, JOBS, SLURM_ARGS, SEED_SPACING, FIRST_SEED
seeds=${SEEDS:-5} steps=${STEPS:-300000} eval=${EVAL:-1000}
tasks=${TASKS:-plain masked}
out=docs/studies/switching
work=runs/studies/switching
regimes="25:masspole=0.3;25:length=1;50:length=0.25;50:force_mag=7"
final="0:masspole=0.3;0:length=0.25;0:force_mag=7"  # the last regime, from a fresh environment's first episode
mkdir -p "$out/configs" "$work"
# name: sed expressions applied to model4.toml
variant() { model4_arm "$out/configs" "$1" "$regimes" "${@:2}"; }
variant switching
variant fixed-bi "${fixed_bi[@]}"
variant fixed-uni "${fixed_uni[@]}"
variant dual -e 's|^mode = .*|mode = "dual"|' -e 's|^switch_every = .*|switch_every = 0|'
variant threshold0 -e 's|^switch_threshold = .*|switch_threshold = 0.0|'
variant episodes20 -e 's|^switch_episodes = .*|switch_episodes = 20|'
variant every5 -e 's|^switch_every = .*|switch_every = 5|'
configs=()
for v in switching fixed-bi fixed-uni dual threshold0 episodes20 every5; do configs+=("$out/configs/$v.toml"); done
for task in $tasks; do
  extra=()
  case $task in
    plain) ;;
    masked) extra=(--set env.mask_velocity=true) ;;
    *) echo "switching.sh: unknown task '$task' (plain, masked)" >&2; exit 2 ;;
  esac
  echo "== $task: ${#configs[@]} model4 variants x $seeds seeds x $steps env steps, regimes $regimes"
  ./build/exac compare --configs "${configs[@]}" --env ChallengingCartPole-v1 "${extra[@]}" --seeds "$seeds" \
    --train-steps "$steps" --eval-episodes "$eval" "${launch[@]}" --out "$work/$task" >"$work/$task.log"
  for run in "$work/$task"/runs/*/; do
    [ -f "$run/eval_final_regime.json" ] && continue
    ./build/exac evaluate --checkpoint "$run/latest.pt" --episodes "$eval" --env.regimes "$final" --json \
      >"$run/eval_final_regime.json.part" && mv "$run/eval_final_regime.json.part" "$run/eval_final_regime.json"
  done
  /usr/bin/python3 -c '
import json, pathlib, sys
work = pathlib.Path(sys.argv[1])
json.dump({r.name: json.load(open(r / "eval_final_regime.json"))["mean_reward"] for r in sorted((work / "runs").iterdir()) if r.is_dir()},
          open(work / "final_regime.json", "w"), indent=1)' "$work/$task"
  mkdir -p "$out/$task"
  (cd "$work/$task" && cp table.md table.csv results.json final_regime.json ./*.dat ./*.gp "../../../../$out/$task/" &&
    { cp ./*.png "../../../../$out/$task/" 2>/dev/null || true; })
done
/usr/bin/python3 tools/studies/summarize.py switching "$out" $tasks
echo "written: $out/table.md, $out/table.csv and $out/TASK/ for: $tasks"
