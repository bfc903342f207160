#!/usr/bin/env bash
# The main job: set up, build, and train the default agent (the baseline
# config on ChallengingCartPole-v1) into runs/quickstart. A second run resumes
# an unfinished run, or just reports a finished one.
set -euo pipefail
cd "$(dirname "$0")/.."
bash tools/setup.sh
run=runs/quickstart
if [ -f "$run/summary.json" ] && grep -q '"status": "\(finished\|reached_stop_reward\)"' "$run/summary.json"; then
  echo "already trained: $run (delete it to train again)"
elif [ -f "$run/latest.pt" ]; then
  ./build/exac train --resume "$run"
else
  ./build/exac train --config models/configs/baseline.toml --out "$run"
fi
ckpt="$run/best.pt"
[ -f "$ckpt" ] || ckpt="$run/latest.pt"
./build/exac evaluate --checkpoint "$ckpt" --episodes 100
echo
echo "checkpoint: $ckpt"
echo "metrics:    $run/metrics.csv"
echo "summary:    $run/summary.json"
echo
echo "next: explain it:    ./build/exac explain --checkpoint $ckpt --out $run/explain   (then open $run/explain/report.html)"
echo "      export it:     ./build/exac export --checkpoint $ckpt --out $run/policy.torchscript.pt"
