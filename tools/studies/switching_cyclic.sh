#!/usr/bin/env bash
# The switching study registered in docs/studies/switching-cyclic/PLAN.md (#31): model4 converged on
# ChallengingCartPole-v1, then regime shifts that repeat and return (A, B, A, B, A per environment:
# episodes 0, 50, 100, 150, 200; B reverses the push), switching against model4 fixed in bi and in uni.
#
# One exac compare (SEEDS=10 seeds, study seeds FIRST_SEED=600.. with training seed 4096 k, so that no
# two runs share an environment seed), each final model evaluated greedily on EVAL=1000 unseen
# episodes in regime A (a fresh environment) and on the same episodes in regime B
# (eval_regime_b.json beside its eval.json). Writes docs/studies/switching-cyclic/: configs/ (the
# arms, generated from models/configs/model4.toml), compare/ (exac compare's tables and figures), and the
# study's table (tools/studies/switching_cyclic.py). Runs live in runs/studies/switching-cyclic/
# (ignored); rerunning resumes.
# usage: tools/studies/switching_cyclic.sh   (SEEDS=10 FIRST_SEED=600 STEPS=2000000 EVAL=1000 JOBS=2
#                                             EXAC=build/exac; LAUNCHER=slurm as the others)
set -euo pipefail
cd "$(dirname "$0")/../.."
: "${SEED_SPACING:=4096}" "${FIRST_SEED:=600}"
export SEED_SPACING FIRST_SEED
source tools/studies/launcher.sh  # LAUNCHER=local|slurm, JOBS, SLURM_ARGS, SEED_SPACING, FIRST_SEED
seeds=${SEEDS:-10} steps=${STEPS:-2000000} eval=${EVAL:-1000}
out=docs/studies/switching-cyclic
work=runs/studies/switching-cyclic
a="force_mag=10" b="force_mag=-10"  # B: the push reversed
shift_at() { local e=$1 params=$2; echo "$params" | tr ';' '\n' | sed "s|^|$e:|" | paste -sd';'; }
regimes="$(shift_at 50 "$b");$(shift_at 100 "$a");$(shift_at 150 "$b");$(shift_at 200 "$a")"
regime_b=$(shift_at 0 "$b")  # regime B from a fresh environment's first episode
mkdir -p "$out/configs" "$work"
model4_arm "$out/configs" switching "$regimes"
model4_arm "$out/configs" fixed-bi "$regimes" "${fixed_bi[@]}"
model4_arm "$out/configs" fixed-uni "$regimes" "${fixed_uni[@]}"
configs=("$out/configs/switching.toml" "$out/configs/fixed-bi.toml" "$out/configs/fixed-uni.toml")
echo "== switching against fixed-bi and fixed-uni, $seeds seeds x $steps env steps, regimes $regimes"
switching_compare "$work" "$out" "$steps" "$regime_b"
echo "written: $out/table.md, $out/table.csv, $out/configs/"
