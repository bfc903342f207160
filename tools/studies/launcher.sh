# Sourced by the study scripts: how exac compare runs each comparison's runs.
#   LAUNCHER=local (default)  child processes on this machine, JOBS (2) at a time
#   LAUNCHER=slurm            one Slurm array job per comparison, waited for (docs/cluster.md);
#                             SLURM_ARGS="..." passed to sbatch, such as "--partition=cpu --time=01:00:00"
# and the seeds:
#   SEED_SPACING=1 (default)  consecutive training seeds 0, 1, ..., which share environment seeds; the
#                             studies in docs/studies ran so, and these defaults reproduce them
#   SEED_SPACING=4096         exac compare's own default: no two runs share an environment seed
#   FIRST_SEED=F              study seeds F .. F+SEEDS-1 (a confirmatory run takes fresh ones)
#   EXAC=build/exac           the exac binary, built by tools/setup.sh when it is missing
# Sets `exac` and the array `launch`: the exac compare flags.
exac=${EXAC:-build/exac}
[ -x "$exac" ] || bash tools/setup.sh >/dev/null
case ${LAUNCHER:-local} in
  local) launch=(--jobs "${JOBS:-2}") ;;
  slurm) launch=(--launcher slurm --slurm-args "${SLURM_ARGS:-}") ;;
  *) echo "$(basename "$0"): LAUNCHER must be local or slurm, got '$LAUNCHER'" >&2; exit 2 ;;
esac
launch+=(--seed-spacing "${SEED_SPACING:-1}" --first-seed "${FIRST_SEED:-0}")

# copy_compare_outputs FROM TO: what exac compare wrote in FROM that a study keeps in docs: its tables,
# the figures' data and gnuplot scripts, and the figures where gnuplot rendered them (results.json,
# with every training episode of every run, stays in runs/).
copy_compare_outputs() {
  mkdir -p "$2"
  cp "$1"/table.md "$1"/table.csv "$1"/*.dat "$1"/*.gp "$2"/
  cp "$1"/*.png "$2"/ 2>/dev/null || true
}

# keep_output FILE COMMAND...: COMMAND's standard output as FILE, written whole or not at all, and not run
# again where FILE is there (a rerun of a study resumes).
keep_output() {
  local f=$1
  shift
  [ -f "$f" ] && return
  "$@" >"$f.part"
  mv "$f.part" "$f"
}

# path_scores CHECKPOINT TMP EPISODES A B: CHECKPOINT exported in each of model4's paths (into TMP), each
# export's greedy mean on EPISODES unseen episodes (seeds 1000000 + i) under --env.regimes 0:A and 0:B;
# prints "bi_in_A uni_in_A bi_in_B uni_in_B".
path_scores() {
  local ck=$1 tmp=$2 episodes=$3 regime mode scores=()
  for mode in bi uni; do
    "$exac" export --checkpoint "$ck" --mode "$mode" --out "$tmp/$mode.ts.pt" --force >/dev/null
  done
  for regime in "$4" "$5"; do
    for mode in bi uni; do
      scores+=("$("$exac" evaluate --model "$tmp/$mode.ts.pt" --episodes "$episodes" --env.regimes "0:$regime" \
        --json | /usr/bin/python3 -c 'import json, sys; print("%.1f" % json.load(sys.stdin)["mean_reward"])')")
    done
  done
  echo "${scores[@]}"
}

# model4_arm DIR NAME REGIMES [SED_ARGS...]: models/configs/model4.toml with env.regimes = REGIMES
# and the sed expressions applied (the switching studies' arms), written to DIR/NAME.toml.
# fixed_bi and fixed_uni: the sed expressions of model4 fixed in one path (no mode switching).
fixed_bi=(-e 's|^switch_every = .*|switch_every = 0|')
fixed_uni=(-e 's|^mode = .*|mode = "uni"|' -e 's|^switch_every = .*|switch_every = 0|')
model4_arm() {
  local out="$1/$2.toml" regimes=$3
  shift 3
  sed -e "s|^name = \"ChallengingCartPole-v1\".*|&\nregimes = \"$regimes\"|" "$@" models/configs/model4.toml >"$out"
  grep -q "^regimes = " "$out" || { echo "$(basename "$0"): no ChallengingCartPole-v1 env name in model4.toml" >&2; exit 1; }
}

# step_phases PHASE: the step-keyed schedule of the switching studies for model4's 16 environments. Sets
# envs, steps (five phases A, B, A, B, A of PHASE env steps per environment), a and b (B reverses the
# push) and regimes.
step_phases() {
  envs=16 steps=$((5 * $1 * 16)) a="force_mag=10" b="force_mag=-10"
  regimes="$1:$b;$((2 * $1)):$a;$((3 * $1)):$b;$((4 * $1)):$a"
}

# model4_step_arm DIR NAME [SED_ARGS...]: model4_arm with env.regimes = $regimes keyed on each
# environment's env steps (env.regime_clock = "steps"); refuses a config without $envs environments.
model4_step_arm() {
  local dir=$1 name=$2
  shift 2
  model4_arm "$dir" "$name" "$regimes" "$@"
  sed -i 's|^regimes = .*|&\nregime_clock = "steps"  # regimes at these env steps of each environment|' "$dir/$name.toml"
  grep -q '^num_envs = '"$envs"'$' "$dir/$name.toml" || { echo "$(basename "$0"): num_envs is not $envs" >&2; exit 1; }
}

# switching_compare WORK OUT STEPS REGIME_B [SUMMARY_ARGS...]: the switching studies' runs and tables.
# One exac compare of the configs in the array `configs` on ChallengingCartPole-v1 (SEEDS as `seeds`,
# evaluation episodes as `eval`) into WORK/compare, each final model also evaluated on the same episodes
# under --env.regimes REGIME_B (eval_regime_b.json beside its eval.json), exac compare's outputs copied
# into OUT/compare, and the study's table written into OUT by tools/studies/switching_cyclic.py
# SUMMARY_ARGS.
switching_compare() {
  local work=$1 out=$2 steps=$3 regime_b=$4 run
  shift 4
  "$exac" compare --configs "${configs[@]}" --env ChallengingCartPole-v1 --seeds "$seeds" --train-steps "$steps" \
    --shift-window 20 --eval-episodes "$eval" "${launch[@]}" --out "$work/compare" >"$work/compare.log"
  for run in "$work/compare"/runs/*/; do
    keep_output "${run%/}/eval_regime_b.json" "$exac" evaluate --checkpoint "${run%/}/latest.pt" --episodes "$eval" \
      --env.regimes "$regime_b" --json
  done
  copy_compare_outputs "$work/compare" "$out/compare"
  /usr/bin/python3 tools/studies/switching_cyclic.py "$@" "$work/compare" "$out"
}

# tune_search STEPS ARM CONFIG [TUNE_ARGS...]: the tuned Table 5 studies' search. $trials trials of
# tools/tune.py over CONFIG and the space $space (TPE seeded 0, no pruning), the first the shipped values
# (${space%/*}/enqueue-E.json, E = $enqueue where set, else ARM), each trained from training seed $tune_seed
# for STEPS env steps with no early stop and no periodic evaluation, so that its final model is scored (as
# exac compare scores a run) on 100 greedy episodes seeded 3 000 000 + i; TUNE_ARGS go to tune.py as they
# are (--train-seeds K, --objective auc). Writes $work/steps-STEPS/ARM-tuned.toml and copies it and the
# trial table into $out/steps-STEPS. A rerun runs only the trials the search still lacks.
tune_search() {
  local steps=$1 arm=$2 config=$3 tune=$work/steps-$1/tune have first=${enqueue:-$2}
  shift 3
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
      --set train.stop_reward=0 --set train.eval_every=0 --enqueue "${space%/*}/enqueue-$first.json" --exac "$exac" \
      --best-config "$work/steps-$steps/$arm-tuned.toml" --quiet "$@" >"$tune/$arm.log"
  fi
  cp "$work/steps-$steps/$arm-tuned.toml" "$out/steps-$steps/$arm-tuned.toml"
  cp "$tune/$arm/trials.md" "$out/steps-$steps/tune-$arm.md"
}

# table5_compare STEPS CONFIG...: the tuned Table 5 studies' comparison. One exac compare of the CONFIGs
# (the first against each other) on ChallengingCartPole-v1 for STEPS env steps ($seeds seeds, $eval
# evaluation episodes) into $work/steps-STEPS/compare, its tables and figures copied into
# $out/steps-STEPS/compare. A rerun resumes the finished runs.
table5_compare() {
  local steps=$1 dir=$work/steps-$1
  shift
  "$exac" compare --configs "$@" --env ChallengingCartPole-v1 --seeds "$seeds" --train-steps "$steps" \
    --eval-episodes "$eval" "${launch[@]}" --out "$dir/compare" >"$dir/compare.log"
  copy_compare_outputs "$dir/compare" "$out/steps-$steps/compare"
}
