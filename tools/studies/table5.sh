#!/usr/bin/env bash
# Study 3 (issue #13): the paper's Table 5 at convergence. model4 against the
# baseline on ChallengingCartPole-v1 (shipped configs), over SEEDS seeds,
# greedy evaluation over EVAL unseen episodes (seeds 1000000 + i): once with
# the paper's protocol (300 training episodes, where neither curve has
# settled: docs/table5) and once with an equal budget of STEPS env steps at
# which both curves are flat; both beside the paper's 28.409 and 11.167.
#
# Writes docs/studies/table5/: table.md and table.csv (both protocols and the
# paper side by side), and episodes300/ and converged/ with exac compare's
# table.md, table.csv, results.json, figures, data and gnuplot scripts. Runs
# live in runs/studies/table5/ (ignored); rerun after an interruption and it
# resumes.
# STEPS may list several budgets ("500000 2000000"): the first is converged/,
# each further one converged-STEPS/, and the table shows them all. A budget
# ending in +anneal (500000+anneal) trains both agents with
# train.lr_anneal = true: converged-STEPS-anneal/.
# usage: tools/studies/table5.sh        (LAUNCHER=local|slurm SEEDS=5 STEPS=500000 EVAL=1000)
set -euo pipefail
cd "$(dirname "$0")/../.."
source tools/studies/launcher.sh  # LAUNCHER=local|slurm, JOBS, SLURM_ARGS, SEED_SPACING, FIRST_SEED
seeds=${SEEDS:-5} steps=${STEPS:-500000} eval=${EVAL:-1000}
out=docs/studies/table5
work=runs/studies/table5
mkdir -p "$out" "$work"
configs=(models/configs/model4.toml models/configs/baseline.toml)
parts=(episodes300)
first=1
for n in $steps; do
  case $n in
    *+anneal) parts+=("converged-${n%+anneal}-anneal@${n%+anneal}") ;;
    *) if [ $first = 1 ]; then parts+=("converged@$n"); first=0; else parts+=("converged-$n@$n"); fi ;;
  esac
done
for spec in "${parts[@]}"; do
  part=${spec%@*} budget=(--train-episodes 300)
  [ "$spec" != "$part" ] && budget=(--train-steps "${spec#*@}")
  case $part in *-anneal) budget+=(--set train.lr_anneal=true) ;; esac
  echo "== $part: model4 against baseline, $seeds seeds, ${budget[*]}"
  ./build/exac compare --configs "${configs[@]}" --env ChallengingCartPole-v1 --seeds "$seeds" "${budget[@]}" \
    --eval-episodes "$eval" "${launch[@]}" --out "$work/$part" >"$work/$part.log"
  mkdir -p "$out/$part"
  (cd "$work/$part" && cp table.md table.csv results.json ./*.dat ./*.gp "../../../../$out/$part/" &&
    { cp ./*.png "../../../../$out/$part/" 2>/dev/null || true; })
done
/usr/bin/python3 tools/studies/summarize.py table5 "$out"
echo "written: $out/table.md, $out/table.csv and $out/ for: ${parts[*]%@*}"
