#!/usr/bin/env bash
# Study 1 (issue #13): when does memory help? Velocity-masked tasks, where an
# agent that sees one observation cannot know how fast anything moves:
# CartPole-v1, ChallengingCartPole-v1 and Acrobot-v1, each with
# env.mask_velocity = true. Agents: baseline (the newest observation),
# framestack (an MLP on the flattened window of 8), model1 (GRU), model3
# (BiGRU), model4 (dual path with switching), each with its shipped config
# (models/configs/NAME.toml), on an equal budget of env steps, SEEDS seeds,
# greedy evaluation over EVAL unseen episodes (seeds 1000000 + i, the same
# for every run). Acrobot runs add train.normalize_rewards = true for every
# agent (model4 does not learn Acrobot without it; docs/user-guide.md, "Environments").
#
# Writes docs/studies/memory/: table.md and table.csv (the headline: every
# agent on every task), and per task TASK/ with exac compare's table.md,
# table.csv, results.json, figures, their data and gnuplot scripts. Runs live
# in runs/studies/memory/ (ignored); rerun the same command after an
# interruption and it resumes where it stopped.
# A task may name its own budget, TASK@STEPS (such as challenging@1000000):
# its outputs are then TASK-STEPS/. A task ending in +anneal trains every
# agent with train.lr_anneal = true (the learning rate decays to 0 over the
# budget): TASK-STEPS-anneal/. AGENTS picks the agents (configs in
# models/configs/).
# usage: tools/studies/memory.sh        (LAUNCHER=local|slurm SEEDS=5 STEPS=300000 EVAL=1000 TASKS="cartpole challenging acrobot"
#                                        AGENTS="baseline framestack model1 model3 model4")
set -euo pipefail
cd "$(dirname "$0")/../.."
source tools/studies/launcher.sh  # LAUNCHER=local|slurm, JOBS, SLURM_ARGS, SEED_SPACING, FIRST_SEED
seeds=${SEEDS:-5} steps=${STEPS:-300000} eval=${EVAL:-1000}
tasks=${TASKS:-cartpole challenging acrobot}
configs=()
for m in ${AGENTS:-baseline framestack model1 model3 model4}; do configs+=("models/configs/$m.toml"); done
out=docs/studies/memory
work=runs/studies/memory
mkdir -p "$out" "$work"
names=()
for spec in $tasks; do
  extra=() suffix=""
  case $spec in *+anneal) spec=${spec%+anneal} suffix=-anneal extra=(--set train.lr_anneal=true) ;; esac
  task=${spec%@*} budget=$steps name=$task
  [ "$spec" != "$task" ] && budget=${spec#*@} name=$task-${spec#*@}
  name=$name$suffix
  names+=("$name")
  case $task in
    cartpole) env=CartPole-v1 ;;
    challenging) env=ChallengingCartPole-v1 ;;
    acrobot) env=Acrobot-v1 extra+=(--set train.normalize_rewards=true) ;;
    *) echo "memory.sh: unknown task '$task' (cartpole, challenging, acrobot)" >&2; exit 2 ;;
  esac
  echo "== $name: $env, velocities masked, ${#configs[@]} agents x $seeds seeds x $budget env steps"
  ./build/exac compare --configs "${configs[@]}" --env "$env" --set env.mask_velocity=true "${extra[@]}" \
    --seeds "$seeds" --train-steps "$budget" --eval-episodes "$eval" "${launch[@]}" --out "$work/$name" >"$work/$name.log"
  mkdir -p "$out/$name"
  (cd "$work/$name" && cp table.md table.csv results.json ./*.dat ./*.gp "../../../../$out/$name/" &&
    { cp ./*.png "../../../../$out/$name/" 2>/dev/null || true; })
done
# The headline table covers every task done so far, not only those of this call.
done_tasks=$(cd "$out" && for d in */; do [ -f "$d/results.json" ] && printf '%s ' "${d%/}"; done)
/usr/bin/python3 tools/studies/summarize.py memory "$out" $done_tasks
echo "written: $out/table.md, $out/table.csv and $out/TASK/ for: ${names[*]}"
