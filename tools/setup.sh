#!/usr/bin/env bash
# Installs what is missing (Debian 12 packages), then configures and builds
# exac in build/ (Release, Ninja, ccache). Idempotent and incremental.
# usage: tools/setup.sh [extra cmake -D options...]
set -euo pipefail
cd "$(dirname "$0")/.."

packages=(
  g++ cmake ninja-build ccache python3
  libtorch-dev libopenblas0-openmp  # without OpenBLAS LibTorch uses the reference BLAS (~5x slower)
  libdnnl-dev     # oneDNN: the fused GRU kernels (model.gru_backend = fused, docs/gru_kernels.md)
  libeigen3-dev libcli11-dev libfmt-dev nlohmann-json3-dev libtomlplusplus-dev libboost-math-dev
  libgtest-dev libbenchmark-dev
  gnuplot-nox
  python3-torch   # the tests load exports with torch.jit.load (PyTorch 1.13, the same as LibTorch)
  python3-optuna  # tools/tune.py
  python3-psycopg2 postgresql  # tune.py's shared storage on PostgreSQL (tests/slurm_test.sh starts a server)
  slurm-wlm munge  # exac compare / tune.py --launcher slurm, tested on a one-node cluster (tools/slurm_local.sh)
  protobuf-compiler python3-protobuf  # tests/tensorboard_test.py decodes the TensorBoard event files
  python3-scipy   # tests/stats_scipy_test.py: exac stats against scipy.stats
  pybind11-dev python3-dev python3-numpy python3-pytest  # the Python module (docs/python.md) and its tests
  chromium        # tests/browser: report.html in a real browser (headless)
)
command -v node >/dev/null 2>&1 || packages+=(nodejs npm)  # tests/browser drives Chromium with playwright-core
missing=()
for p in "${packages[@]}"; do
  dpkg-query -W -f='${Status}' "$p" 2>/dev/null | grep -q "install ok installed" || missing+=("$p")
done
if [ ${#missing[@]} -gt 0 ]; then
  echo "setup: installing ${missing[*]}"
  sudo=()
  if [ "$(id -u)" -ne 0 ]; then
    command -v sudo >/dev/null || { echo "setup: missing packages (${missing[*]}); run as root or install sudo" >&2; exit 1; }
    sudo=(sudo)
  fi
  export DEBIAN_FRONTEND=noninteractive
  "${sudo[@]}" apt-get update -qq
  "${sudo[@]}" apt-get install -y -qq "${missing[@]}" >/dev/null
fi

# playwright-core (no browser download: it drives Debian's chromium), pinned by tests/browser/package-lock.json.
if [ ! -d tests/browser/node_modules/playwright-core ]; then
  (cd tests/browser && npm ci --no-audit --no-fund --loglevel=error) ||
    echo "setup: npm could not install playwright-core; the browser test will be skipped" >&2
fi

# EXAC_SETUP_PACKAGES_ONLY=1: stop here (tools/sanitize.sh builds its own folder).
[ "${EXAC_SETUP_PACKAGES_ONLY:-0}" = 1 ] && exit 0

if [ ! -f build/build.ninja ]; then
  cmake -S . -B build -G Ninja -DCMAKE_BUILD_TYPE=Release "$@"
elif [ $# -gt 0 ]; then
  cmake -S . -B build "$@"
fi
# Each LibTorch translation unit needs 1.1-1.6 GB: two jobs fit 2 cores and any machine with 4 GB.
cmake --build build -j "$(nproc)"

# `import exac` from any directory: build/python on Python's path through a .pth file in the user's
# site-packages, as `pip install -e` does (docs/python.md; `cmake --install build` installs a copy instead).
if [ -f build/python/exac/__init__.py ]; then
  site=$(/usr/bin/python3 -m site --user-site)
  mkdir -p "$site"
  echo "$PWD/build/python" >"$site/exac-build.pth.tmp.$$" && mv "$site/exac-build.pth.tmp.$$" "$site/exac-build.pth"
fi
