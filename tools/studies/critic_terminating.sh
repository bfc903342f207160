#!/usr/bin/env bash
# The critic study registered in docs/studies/critic-terminating/PLAN.md (#31, item 7): every run's critic
# graded on Monte-Carlo returns of episodes that terminate, against the constant predictor, per seed.
# Two parts, each one exac compare at an equal env-step budget with fresh seeds that share no
# environment seed, then `exac evaluate --values` of every final model at a 5000-step limit, on
# sampled actions (the policy whose values the critic learnt) and on greedy ones:
#   acrobot   Acrobot-v1 (an episode ends at the goal), acrobot-model4 and acrobot-baseline as shipped;
#   cartpole  ChallengingCartPole-v1 after 15 000 env steps, before the agents are solved, so that their
#             episodes end: model4, baseline and baseline-ppo (tools/studies/configs/table5/).
#
# Writes docs/studies/critic-terminating/: table.md and critic.csv (tools/studies/critic_terminating.py)
# and per part compare-PART/ with exac compare's tables and figures. Runs, results.json and each run's
# critic.json and critic_greedy.json live in runs/studies/critic-terminating/ (ignored); rerunning the
# same command resumes.
# usage: tools/studies/critic_terminating.sh   (SEEDS=20 FIRST_SEED=1300 SEED_SPACING=4096 EVAL=1000
#                                               CRITIC_EPISODES=50 OUT=docs/studies/critic-terminating
#                                               JOBS=2 EXAC=build/exac; LAUNCHER=slurm as the others)
set -euo pipefail
cd "$(dirname "$0")/../.."
: "${SEED_SPACING:=4096}" "${FIRST_SEED:=1300}"
export SEED_SPACING FIRST_SEED
source tools/studies/launcher.sh  # LAUNCHER=local|slurm, JOBS, SLURM_ARGS, SEED_SPACING, FIRST_SEED
seeds=${SEEDS:-20} eval=${EVAL:-1000} episodes=${CRITIC_EPISODES:-50}
out=${OUT:-docs/studies/critic-terminating}
work=runs/studies/$(basename "$out")
mkdir -p "$out" "$work"

# part NAME STEPS ENV CONFIG...: one exac compare, then every final model's critic on Monte-Carlo returns.
part() {
  local name=$1 steps=$2 env=$3 run f
  shift 3
  echo "== $name: $* ($seeds seeds x $steps env steps on $env)"
  "$exac" compare --configs "$@" --env "$env" --seeds "$seeds" --train-steps "$steps" --eval-episodes "$eval" \
    "${launch[@]}" --out "$work/$name" >"$work/$name.log"
  copy_compare_outputs "$work/$name" "$out/compare-$name"
  echo "== $name: the critics on Monte-Carlo returns"
  for run in "$work/$name"/runs/*-seed*/; do
    run=${run%/} fit=(--values --episodes "$episodes" --seed 2000000 --env.max_episode_steps 5000 --json)
    # On sampled actions, the policy whose values the critic learnt (primary); on greedy ones (descriptive).
    keep_output "$run/critic.json" "$exac" evaluate --checkpoint "$run/latest.pt" "${fit[@]}" --sample
    keep_output "$run/critic_greedy.json" "$exac" evaluate --checkpoint "$run/latest.pt" "${fit[@]}"
  done
}

part acrobot 200000 Acrobot-v1 models/configs/acrobot-model4.toml models/configs/acrobot-baseline.toml
part cartpole 15000 ChallengingCartPole-v1 models/configs/model4.toml models/configs/baseline.toml \
  tools/studies/configs/table5/baseline-ppo.toml
/usr/bin/python3 tools/studies/critic_terminating.py "$work" "$out" acrobot cartpole
echo "written: $out/table.md, $out/critic.csv, $out/compare-acrobot/ and $out/compare-cartpole/"
