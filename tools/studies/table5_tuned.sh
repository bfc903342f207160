#!/usr/bin/env bash
# The tuned Table 5 study registered in docs/studies/table5-tuned/PLAN.md (#31): model4 against the paper's
# baseline on ChallengingCartPole-v1 at equal budgets of env steps, each arm's training hyperparameters
# first tuned for each budget by tools/tune.py with the same number of trials over the same space
# (tools/studies/configs/table5-tuned/space.toml, the shipped values tried first), on a training seed and
# evaluation episodes that no reported run uses; then the tuned and the shipped configs compared on fresh
# seeds.
#
# Writes docs/studies/table5-tuned/: table.md and table.csv (tools/studies/table5_tuned.py) and per budget
# steps-N/ with the tuned configs (ARM-tuned.toml), each search's trials (tune-ARM.md) and compare/ with
# exac compare's tables and figures. The searches' runs and databases and the comparisons' runs live in
# runs/studies/table5-tuned/ (ignored); rerunning the same command resumes (a search runs only the
# trials it still lacks).
# usage: tools/studies/table5_tuned.sh   (BUDGETS="15000 100000" TRIALS=16 SEEDS=20 FIRST_SEED=1400
#                                         SEED_SPACING=4096 TUNE_SEED=9000000 EVAL=1000
#                                         OUT=docs/studies/table5-tuned JOBS=2 EXAC=build/exac;
#                                         LAUNCHER=slurm as the others)
set -euo pipefail
cd "$(dirname "$0")/../.."
: "${SEED_SPACING:=4096}" "${FIRST_SEED:=1400}"
export SEED_SPACING FIRST_SEED
source tools/studies/launcher.sh  # LAUNCHER=local|slurm, JOBS, SLURM_ARGS, SEED_SPACING, FIRST_SEED
budgets=${BUDGETS:-15000 100000} trials=${TRIALS:-16} seeds=${SEEDS:-20} eval=${EVAL:-1000}
tune_seed=${TUNE_SEED:-9000000} out=${OUT:-docs/studies/table5-tuned}
work=runs/studies/$(basename "$out")
space=tools/studies/configs/table5-tuned/space.toml

# search STEPS ARM CONFIG: TRIALS trials of tools/tune.py over CONFIG (TPE seeded 0, no pruning), the first
# the shipped values (configs/table5-tuned/enqueue-ARM.json), each trained for STEPS env steps with no
# early stop and no periodic evaluation, so that its final model is scored (as exac compare scores a run)
# on 100 greedy episodes seeded 3 000 000 + i. Writes
# WORK/steps-STEPS/ARM-tuned.toml and copies it and the trial table into OUT/steps-STEPS.
search() {
  local steps=$1 arm=$2 config=$3 tune=$work/steps-$1/tune have
  mkdir -p "$tune" "$out/steps-$steps"
  have=$(/usr/bin/python3 -c "import optuna, os, sys
optuna.logging.set_verbosity(optuna.logging.ERROR)
db = sys.argv[1]
print(len(optuna.load_study(study_name=sys.argv[2], storage='sqlite:///' + db).trials) if os.path.exists(db) else 0)" \
    "$tune/$arm.db" "$arm")
  echo "== $steps env steps: tuning $arm, $have of $trials trials done"
  if [ "$have" -lt "$trials" ]; then
    /usr/bin/python3 tools/tune.py --config "$config" --space "$space" --study "$arm" --out "$tune" \
      --n-trials $((trials - have)) --no-prune --seed 0 --train-seed "$tune_seed" --eval-episodes 100 \
      --eval-seed 3000000 --set train.max_env_steps="$steps" --set train.episodes=1000000 \
      --set train.stop_reward=0 --set train.eval_every=0 --enqueue "${space%/*}/enqueue-$arm.json" --exac "$exac" \
      --best-config "$work/steps-$steps/$arm-tuned.toml" --quiet >"$tune/$arm.log"
  fi
  cp "$work/steps-$steps/$arm-tuned.toml" "$out/steps-$steps/$arm-tuned.toml"
  cp "$tune/$arm/trials.md" "$out/steps-$steps/tune-$arm.md"
}

for steps in $budgets; do
  search "$steps" model4 models/configs/model4.toml
  search "$steps" baseline models/configs/baseline.toml
  echo "== $steps env steps: the tuned and the shipped configs, $seeds seeds"
  "$exac" compare --configs "$work/steps-$steps/model4-tuned.toml" "$work/steps-$steps/baseline-tuned.toml" \
    models/configs/model4.toml models/configs/baseline.toml --env ChallengingCartPole-v1 --seeds "$seeds" \
    --train-steps "$steps" --eval-episodes "$eval" "${launch[@]}" --out "$work/steps-$steps/compare" \
    >"$work/steps-$steps/compare.log"
  copy_compare_outputs "$work/steps-$steps/compare" "$out/steps-$steps/compare"
done
# shellcheck disable=SC2086  # the budgets are words
/usr/bin/python3 tools/studies/table5_tuned.py "$work" "$out" $budgets
echo "written: $out/table.md, $out/table.csv and per budget the tuned configs, the searches' trials and compare/"
