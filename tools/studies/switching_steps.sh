#!/usr/bin/env bash
# The switching study registered in docs/studies/switching-steps/PLAN.md (#31): model4 converged on
# ChallengingCartPole-v1, then regime shifts that repeat and return (A, B, A, B, A; B reverses the push),
# placed by each environment's own env steps (env.regime_clock = "steps": phases of PHASE=20000 steps
# per environment, 320 000 of the run's at its 16 environments), switching against model4 fixed in bi
# and in uni. The sequel of tools/studies/switching_cyclic.sh, whose phases, placed by episodes, gave
# regime B too few env steps to relearn it.
#
# One exac compare (SEEDS=10 seeds, study seeds FIRST_SEED=1200.. with training seed 4096 k), each final
# model evaluated greedily on EVAL=1000 unseen episodes in regime A (a fresh environment) and on the same
# episodes in regime B (eval_regime_b.json beside its eval.json). Writes docs/studies/switching-steps/:
# configs/ (the arms, from models/configs/model4.toml), compare/ (exac compare's tables and figures) and
# the study's table (tools/studies/switching_cyclic.py --unit steps). Runs live in
# runs/studies/switching-steps/ (ignored); rerunning resumes.
# usage: tools/studies/switching_steps.sh   (SEEDS=10 FIRST_SEED=1200 PHASE=20000 EVAL=1000 JOBS=2
#                                           EXAC=build/exac OUT=docs/studies/switching-steps; LAUNCHER=slurm
#                                           as the others)
set -euo pipefail
cd "$(dirname "$0")/../.."
: "${SEED_SPACING:=4096}" "${FIRST_SEED:=1200}"
export SEED_SPACING FIRST_SEED
source tools/studies/launcher.sh  # LAUNCHER=local|slurm, JOBS, SLURM_ARGS, SEED_SPACING, FIRST_SEED
seeds=${SEEDS:-10} phase=${PHASE:-20000} eval=${EVAL:-1000}
out=${OUT:-docs/studies/switching-steps}
work=runs/studies/$(basename "$out")
step_phases "$phase"  # envs, steps, a, b, regimes
mkdir -p "$out/configs" "$work"
model4_step_arm "$out/configs" switching
model4_step_arm "$out/configs" fixed-bi "${fixed_bi[@]}"
model4_step_arm "$out/configs" fixed-uni "${fixed_uni[@]}"
configs=("$out/configs/switching.toml" "$out/configs/fixed-bi.toml" "$out/configs/fixed-uni.toml")
echo "== switching against fixed-bi and fixed-uni, $seeds seeds x $steps env steps, regimes $regimes (env steps)"
switching_compare "$work" "$out" "$steps" "0:$b" --unit steps
echo "written: $out/table.md, $out/table.csv, $out/configs/"
