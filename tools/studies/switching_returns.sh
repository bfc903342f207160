#!/usr/bin/env bash
# The switching study registered in docs/studies/switching-returns/PLAN.md (#31): does model4's inactive
# path still play regime A when the agent returns to A after a long phase of B? The switching arm of
# tools/studies/switching_steps.sh (phases A, B, A, B, A of PHASE=20000 env steps per environment, B the
# push reversed) on fresh seeds, each run keeping a snapshot at every phase boundary
# (train.snapshot_every_steps = one phase of the run's env steps); every snapshot exported in each path
# (exac export --mode) and each export evaluated greedily on EPISODES=100 unseen episodes in A and in B.
#
# Writes docs/studies/switching-returns/: configs/switching.toml, paths.csv (one row per run and
# boundary) and table.md (tools/studies/switching_returns.py). Runs live in
# runs/studies/switching-returns/ (ignored); rerunning resumes.
# usage: tools/studies/switching_returns.sh   (SEEDS=10 FIRST_SEED=1500 PHASE=20000 EPISODES=100 JOBS=2
#                                             EXAC=build/exac OUT=docs/studies/switching-returns COMMAND=...;
#                                             LAUNCHER=slurm as the others)
set -euo pipefail
cd "$(dirname "$0")/../.."
: "${SEED_SPACING:=4096}" "${FIRST_SEED:=1500}"
export SEED_SPACING FIRST_SEED
source tools/studies/launcher.sh  # LAUNCHER=local|slurm, JOBS, SLURM_ARGS, SEED_SPACING, FIRST_SEED
seeds=${SEEDS:-10} phase=${PHASE:-20000} episodes=${EPISODES:-100}
out=${OUT:-docs/studies/switching-returns}
work=runs/studies/$(basename "$out")
step_phases "$phase"  # envs, steps, a, b, regimes
mkdir -p "$out/configs" "$work"
model4_step_arm "$out/configs" switching
echo "== switching, $seeds seeds x $steps env steps, regimes $regimes (env steps), a snapshot every phase"
"$exac" compare --configs "$out/configs/switching.toml" --env ChallengingCartPole-v1 --seeds "$seeds" \
  --train-steps "$steps" --set train.snapshot_every_steps=$((phase * envs)) --eval-episodes 1000 "${launch[@]}" \
  --out "$work/compare" >"$work/compare.log"

echo "== both paths of every snapshot, in A and in B"
rows=$work/paths.csv
[ -f "$rows" ] || echo "run,boundary,env_steps,active,bi_a,uni_a,bi_b,uni_b" >"$rows"
for run in "$work/compare"/runs/*-seed*/; do
  run=${run%/} name=$(basename "$run")
  for k in 1 2 3 4; do
    snap=$(ls "$run/snapshots" | sort -t- -k2 -n | sed -n "${k}p")
    [ -n "$snap" ] || { echo "switching_returns.sh: $run has no snapshot $k" >&2; exit 1; }
    grep -q "^$name,$k," "$rows" && continue
    n=$(echo "$snap" | tr -dc 0-9)
    # The path the run acted with at the snapshot: the mode of its last episode finished by then.
    active=$(awk -F, -v n="$n" 'NR > 1 && $2 <= n {m = $6} END {print m}' "$run/metrics.csv")
    scores=$(path_scores "$run/snapshots/$snap" "$work" "$episodes" "$a" "$b")
    echo "$name,$k,$n,$active,${scores// /,}" >>"$rows"
  done
done
cp "$rows" "$out/paths.csv"
command=${COMMAND:-bash tools/studies/switching_returns.sh}  # as table.md names it
/usr/bin/python3 tools/studies/switching_returns.py "$out/paths.csv" "$out/table.md" "$command"
echo "written: $out/table.md, $out/paths.csv, $out/configs/"
