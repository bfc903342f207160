#!/usr/bin/env bash
# Builds and runs the benchmarks (medians of 5 repetitions).
set -euo pipefail
cd "$(dirname "$0")/.."
bash tools/setup.sh -DEXAC_BUILD_BENCHMARKS=ON
for b in bench_envs bench_train bench_models bench_deploy; do
  ./build/tests/bench/$b --benchmark_repetitions=5 --benchmark_report_aggregates_only=true \
    --benchmark_min_time=0.5 "$@"
done
