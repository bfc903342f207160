#!/usr/bin/env bash
# Both paths of every final model of a switching study, in both regimes (exploratory, after the
# switching-steps study's results: docs/studies/switching-steps/README.md). The study's argument needs
# the inactive path to keep the regime the agent has left; this measures it where the runs end, after
# a long phase of A that followed one of B: each run's latest.pt exported in `bi` and in `uni` (exac
# export --mode), each export evaluated greedily on EPISODES=100 unseen episodes in regime A and in
# regime B (the push reversed). Writes OUT (a markdown table, one row per run) from the runs in WORK.
# usage: tools/studies/switching_paths.sh [WORK] [OUT]
#        (defaults runs/studies/switching-steps/compare and docs/studies/switching-steps/paths.md;
#        EPISODES=100 EXAC=build/exac)
set -euo pipefail
cd "$(dirname "$0")/../.."
work=${1:-runs/studies/switching-steps/compare}
out=${2:-docs/studies/switching-steps/paths.md}
episodes=${EPISODES:-100}
[ -d "$work/runs" ] || { echo "switching_paths.sh: no runs in $work (run its study first)" >&2; exit 2; }
source tools/studies/launcher.sh  # exac (EXAC), path_scores
tmp=$(mktemp -d)
trap 'rm -rf "$tmp" "$out.part"' EXIT  # a failed run leaves nothing half-written
{
  echo "# Both paths of each final model, in both regimes"
  echo
  echo "Written by \`bash tools/studies/switching_paths.sh $work $out\` (exploratory: chosen after the"
  echo "study's results). Each run's latest.pt (the end of its last phase, A, which followed B) exported in"
  echo "each path and evaluated greedily on $episodes unseen episodes (seeds 1000000 + i) in regime A and in"
  echo "regime B (\`--env.regimes 0:force_mag=-10\`). Active: the path the run acted with at its end."
  echo
  echo "| run | active | bi in A | uni in A | bi in B | uni in B |"
  echo "| --- | --- | --- | --- | --- | --- |"
  for run in "$work"/runs/*/; do
    run=${run%/}
    name=$(basename "$run")
    active=$(tail -1 "$run/metrics.csv" | awk -F, '{print $6}')
    scores=$(path_scores "$run/latest.pt" "$tmp" "$episodes" force_mag=10 force_mag=-10)
    echo "| $name | $active | ${scores// / | } |"
  done
} >"$out.part"
mv "$out.part" "$out"
echo "written: $out"
