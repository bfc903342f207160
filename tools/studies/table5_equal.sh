#!/usr/bin/env bash
# The Table 5 rerun registered in docs/studies/table5-equal/PLAN.md (#31): model4 against the paper's
# baseline on ChallengingCartPole-v1 at equal env-step budgets, the baseline both as shipped (A2C) and
# controlled (tools/studies/configs/table5/baseline-ppo.toml: model4's PPO hyperparameters), fresh
# seeds that share no environment seed; then the critic of every 500 000-step run graded on
# Monte-Carlo returns (exac evaluate --values at a 5000-step limit).
#
# Writes docs/studies/table5-equal/: README-ready table.md and table.csv (tools/studies/table5_equal.py)
# and per budget steps-N/ with exac compare's tables and figures, critic.csv with every run's fit.
# Runs, results.json and each run's critic.json live in runs/studies/table5-equal/ (ignored);
# rerunning the same command resumes.
# usage: tools/studies/table5_equal.sh   (BUDGETS="15000@20 500000@10": steps@seeds; EVAL=1000
#                                         FIRST_SEED=300 SEED_SPACING=4096 JOBS=2 EXAC=build/exac;
#                                         LAUNCHER=slurm as the others)
set -euo pipefail
cd "$(dirname "$0")/../.."
: "${SEED_SPACING:=4096}" "${FIRST_SEED:=300}"
export SEED_SPACING FIRST_SEED
source tools/studies/launcher.sh  # LAUNCHER=local|slurm, JOBS, SLURM_ARGS, SEED_SPACING, FIRST_SEED
eval=${EVAL:-1000}
out=docs/studies/table5-equal
work=runs/studies/table5-equal
configs=(models/configs/model4.toml models/configs/baseline.toml tools/studies/configs/table5/baseline-ppo.toml)
critic_steps=500000
mkdir -p "$out" "$work"
parts=()
for spec in ${BUDGETS:-15000@20 500000@10}; do
  steps=${spec%@*} seeds=${spec#*@} part=steps-${spec%@*}
  parts+=("$part")
  echo "== $part: model4 against baseline and baseline-ppo, $seeds seeds x $steps env steps"
  "$exac" compare --configs "${configs[@]}" --env ChallengingCartPole-v1 --seeds "$seeds" --train-steps "$steps" \
    --eval-episodes "$eval" "${launch[@]}" --out "$work/$part" >"$work/$part.log"
  copy_compare_outputs "$work/$part" "$out/$part"
  if [ "$steps" = "$critic_steps" ]; then
    echo "== $part: the critics on Monte-Carlo returns"
    for run in "$work/$part"/runs/*-seed*/; do
      keep_output "${run%/}/critic.json" "$exac" evaluate --checkpoint "${run%/}/latest.pt" --values --episodes 20 \
        --seed 2000000 --env.max_episode_steps 5000 --json
    done
  fi
done
/usr/bin/python3 tools/studies/table5_equal.py "$work" "$out" "${parts[@]}"
echo "written: $out/table.md, $out/table.csv and $out/ for: ${parts[*]}"
