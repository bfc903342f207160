#!/usr/bin/env bash
# The target check registered in docs/studies/memory-critic/PLAN.md (#29, #31): carried model1 on POPGym's
# RepeatPrevious Easy with its critic training the memory (model.critic_trains_memory = true, the rule
# of the memory-targets study's first run) against the default (false), on fresh seeds, for #29's target
# of POPGym's GRU MMER of 1.00. Arms: tools/studies/configs/memory-tasks/carried.toml and the same with
# critic_trains_memory = true (generated). Each arm SEEDS runs of STEPS env steps, greedy evaluation of
# each final model on EVAL unseen episodes (seeds 1000000 + i).
#
# Writes docs/studies/memory-critic/: table.md and table.csv (tools/studies/memory_critic.py),
# configs/ (the generated arm) and compare/ (exac compare's tables and figures). Runs and results.json
# live in runs/studies/memory-critic/ (ignored); rerunning resumes.
# TASK=countrecall-easy or repeatfirst-medium runs that card game instead (tools/studies/memory_critic_cards.sh);
# ARMS="carried window" compares other arms of tools/studies/configs/memory-tasks/ the same way, the first
# against the second (tools/studies/repeatfirst_seeds.sh), with NO_TABLE=1 for exac compare's tables alone.
# usage: tools/studies/memory_critic.sh   (TASK=repeatprevious-easy ARMS="carried-critic carried" SEEDS=10
#                                         FIRST_SEED=1900 STEPS=2000000 EVAL=100 JOBS=2
#                                         OUT=docs/studies/memory-critic EXAC=build/exac;
#                                         LAUNCHER=slurm as the others)
set -euo pipefail
cd "$(dirname "$0")/../.."
: "${SEED_SPACING:=4096}" "${FIRST_SEED:=1900}"
export SEED_SPACING FIRST_SEED
source tools/studies/launcher.sh  # LAUNCHER=local|slurm, JOBS, SLURM_ARGS, SEED_SPACING, FIRST_SEED
seeds=${SEEDS:-10} steps=${STEPS:-2000000} eval=${EVAL:-100}
out=${OUT:-docs/studies/memory-critic} task=${TASK:-repeatprevious-easy}
work=runs/studies/${out#docs/studies/}
case $task in
  repeatprevious-easy) env=RepeatPrevious-v0 difficulty=easy ;;
  countrecall-easy) env=CountRecall-v0 difficulty=easy ;;
  repeatfirst-medium) env=RepeatFirst-v0 difficulty=medium ;;
  *) echo "memory_critic.sh: TASK must be repeatprevious-easy, countrecall-easy or repeatfirst-medium, got '$task'" >&2
    exit 2 ;;
esac
arms=tools/studies/configs/memory-tasks
read -ra names <<<"${ARMS:-carried-critic carried}"
mkdir -p "$work"
configs=()
for name in "${names[@]}"; do
  if [ "$name" = carried-critic ]; then  # generated: carried.toml with the critic training the memory
    mkdir -p "$out/configs"
    sed -e 's|^critic_trains_memory = false|critic_trains_memory = true|' "$arms/carried.toml" \
      >"$out/configs/carried-critic.toml"
    grep -q '^critic_trains_memory = true' "$out/configs/carried-critic.toml" ||
      { echo "memory_critic.sh: no critic_trains_memory = false in carried.toml" >&2; exit 1; }
    configs+=("$out/configs/carried-critic.toml")
  elif [ -f "$arms/$name.toml" ]; then
    configs+=("$arms/$name.toml")
  else
    echo "memory_critic.sh: ARMS: no arm '$name' (carried-critic or one of $arms/*.toml)" >&2
    exit 2
  fi
done
echo "== $env $difficulty: ${names[*]}, $seeds seeds x $steps env steps"
"$exac" compare --configs "${configs[@]}" --env "$env" \
  --set env.difficulty="$difficulty" --seeds "$seeds" --train-steps "$steps" --eval-episodes "$eval" "${launch[@]}" \
  --out "$work/compare" >"$work/compare.log"
copy_compare_outputs "$work/compare" "$out/compare"
[ -n "${NO_TABLE:-}" ] || /usr/bin/python3 tools/studies/memory_critic.py "$out" \
  "bash tools/studies/memory_critic.sh" "$task=$work/compare/results.json"
echo "written: $out/compare/${NO_TABLE:+ (no table: NO_TABLE is set)}"
