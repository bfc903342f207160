#!/usr/bin/env bash
# Issue #29's targets: the carried GRU on POPGym's tasks against the MMER of POPGym's GRU, the window
# agents on the two tasks that need memory past the window, and carried against window model1 on
# CartPole-v1 with velocities masked at 100 000 env steps. Every arm is a config of
# tools/studies/configs/memory-tasks/ (model1's shipped PPO hyperparameters for all; docs/memory.md).
# POPGym's previous-action feature stays off (docs/memory_tasks.md), where POPGym's own baselines
# ran with it on (popgym/baselines/ppo.py wraps every env in PreviousAction and Antialias).
#
# Each task is one exac compare (SEEDS seeds, study seeds FIRST_SEED.. with training seed 4096 k, so
# that no two runs share an environment seed), greedy evaluation of each final model on EVAL unseen
# episodes (seeds 1000000 + i). Writes docs/studies/memory-targets/: table.md and table.csv (the
# targets, MMER beside the greedy evaluation, per seed) and per task TASK/ with exac compare's
# tables and figures. Runs and each task's results.json live in runs/studies/memory-targets/
# (ignored); rerunning the same command resumes.
# cartpole-masked-scaled is exploratory: chosen after cartpole-masked's carried arm failed, it
# repeats it with train.normalize_rewards = true for both arms (docs/memory.md, "Value scale").
# repeatfirst-medium-whole is exploratory too: tried after repeatfirst-medium's carried runs failed
# on 4 of 5 seeds, it trains through whole episodes (train.n_steps = train.bptt = 512 > 415 steps).
# Both exploratory tasks ran under the former rule (the critic training the carried memory,
# model.critic_trains_memory = true); rerun now, they run today's default (docs/memory.md).
# The masked-CartPole tasks run one job at a time so that its training times are not shared.
# usage: tools/studies/memory_targets.sh   (SEEDS=5 FIRST_SEED=100 EVAL=100 STEPS=2000000 JOBS=2
#                                           TASKS="..." EXAC=build/exac; LAUNCHER=slurm as the others)
set -euo pipefail
cd "$(dirname "$0")/../.."
: "${SEED_SPACING:=4096}" "${FIRST_SEED:=100}"
export SEED_SPACING FIRST_SEED
source tools/studies/launcher.sh  # LAUNCHER=local|slurm, JOBS, SLURM_ARGS, SEED_SPACING, FIRST_SEED
seeds=${SEEDS:-5} steps=${STEPS:-2000000} eval=${EVAL:-100}
arms=tools/studies/configs/memory-tasks
out=docs/studies/memory-targets
work=runs/studies/memory-targets
all_tasks="cartpole-masked repeatfirst-easy repeatfirst-medium repeatprevious-easy countrecall-easy positiononly-easy
noisypositiononly-medium cartpole-masked-scaled
repeatfirst-medium-whole"
tasks=${TASKS:-$all_tasks}
mkdir -p "$out" "$work"
for name in $tasks; do
  budget=$steps agents="carried" jobs=("${launch[@]}")
  case $name in
    repeatfirst-easy) env=RepeatFirst-v0 opts=(--set env.difficulty=easy) ;;
    repeatfirst-medium) env=RepeatFirst-v0 opts=(--set env.difficulty=medium) agents="carried window model3 framestack" ;;
    repeatprevious-easy) env=RepeatPrevious-v0 opts=(--set env.difficulty=easy) ;;
    countrecall-easy) env=CountRecall-v0 opts=(--set env.difficulty=easy) agents="carried window model3 framestack" ;;
    positiononly-easy) env=PositionOnlyCartPole-v0 opts=(--set env.difficulty=easy) ;;
    noisypositiononly-medium) env=NoisyPositionOnlyCartPole-v0 opts=(--set env.difficulty=medium) ;;
    cartpole-masked)
      env=CartPole-v1 opts=(--set env.mask_velocity=true) budget=100000 agents="carried window"
      jobs=("${launch[@]}")
      [ "${LAUNCHER:-local}" = local ] && jobs+=(--jobs 1)
      ;;
    cartpole-masked-scaled)  # exploratory, tried after cartpole-masked: both arms with reward scaling
      env=CartPole-v1 opts=(--set env.mask_velocity=true --set train.normalize_rewards=true) budget=100000
      agents="carried window" jobs=("${launch[@]}")
      [ "${LAUNCHER:-local}" = local ] && jobs+=(--jobs 1)
      ;;
    repeatfirst-medium-whole)  # exploratory, tried after repeatfirst-medium: segments hold whole episodes
      env=RepeatFirst-v0 opts=(--set env.difficulty=medium --set train.n_steps=512 --set train.bptt=512) ;;
    *) echo "memory_targets.sh: unknown task '$name' (one of: $(echo $all_tasks))" >&2; exit 2 ;;
  esac
  configs=()
  for a in $agents; do configs+=("$arms/$a.toml"); done
  echo "== $name: $env ${opts[*]}, $agents x $seeds seeds x $budget env steps"
  "$exac" compare --configs "${configs[@]}" --env "$env" "${opts[@]}" --seeds "$seeds" --train-steps "$budget" \
    --eval-episodes "$eval" "${jobs[@]}" --out "$work/$name" >"$work/$name.log"
  copy_compare_outputs "$work/$name" "$out/$name"
done
done_tasks=$(for t in $all_tasks; do if [ -f "$work/$t/results.json" ]; then printf '%s ' "$t"; fi; done)
/usr/bin/python3 tools/studies/memory_targets.py "$work" "$out" $done_tasks
echo "written: $out/table.md and $out/TASK/ for: $tasks"
