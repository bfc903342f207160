#!/usr/bin/env bash
# The tests: set up, build, run the whole suite with ctest.
set -euo pipefail
cd "$(dirname "$0")/.."
bash tools/setup.sh -DEXAC_BUILD_TESTS=ON
ctest --test-dir build --output-on-failure -j 2
