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
# usage: tools/studies/table5.sh        (SEEDS=5 STEPS=500000 EVAL=1000)
set -euo pipefail
cd "$(dirname "$0")/../.."
seeds=${SEEDS:-5} steps=${STEPS:-500000} eval=${EVAL:-1000}
[ -x build/exac ] || bash tools/setup.sh >/dev/null
out=docs/studies/table5
work=runs/studies/table5
mkdir -p "$out" "$work"
configs=(models/configs/model4.toml models/configs/baseline.toml)
for part in episodes300 converged; do
  budget=(--train-episodes 300)
  [ $part = converged ] && budget=(--train-steps "$steps")
  echo "== $part: model4 against baseline, $seeds seeds, ${budget[*]}"
  ./build/exac compare --configs "${configs[@]}" --env ChallengingCartPole-v1 --seeds "$seeds" "${budget[@]}" \
    --eval-episodes "$eval" --jobs 2 --out "$work/$part" >"$work/$part.log"
  mkdir -p "$out/$part"
  (cd "$work/$part" && cp table.md table.csv results.json ./*.dat ./*.gp "../../../../$out/$part/" &&
    { cp ./*.png "../../../../$out/$part/" 2>/dev/null || true; })
done
/usr/bin/python3 tools/studies/summarize.py table5 "$out"
echo "written: $out/table.md, $out/table.csv, $out/episodes300/, $out/converged/"
