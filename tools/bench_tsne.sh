#!/usr/bin/env bash
# t-SNE of 5000 points: exac (Barnes-Hut, 2 threads) against scikit-learn's
# Barnes-Hut t-SNE on the same data (same perplexity 30, PCA initialisation,
# 1000 iterations, learning rate "auto"), medians of 3 runs.
# Data: 10 Gaussian clusters in 16 dimensions, or FILE.csv (one point per row).
# scikit-learn comes from Debian's python3-sklearn (not installed by setup.sh).
# usage: tools/bench_tsne.sh [FILE.csv]
set -euo pipefail
cd "$(dirname "$0")/.."
bash tools/setup.sh -DEXAC_BUILD_BENCHMARKS=ON >/dev/null
mkdir -p runs/bench_tsne
data=${1:-runs/bench_tsne/clusters5000.csv}
if [ $# -eq 0 ]; then
  /usr/bin/python3 -c "
import numpy as np
rng = np.random.default_rng(0)
centres = rng.normal(0, 4, (10, 16))
x = np.concatenate([c + rng.normal(0, 1, (500, 16)) for c in centres])
np.savetxt('$data', x, delimiter=',', fmt='%.6f')"
fi
for i in 1 2 3; do ./build/tests/bench/bench_tsne "$data" 2; done | /usr/bin/python3 -c "
import json, statistics, sys
r = [json.loads(l) for l in sys.stdin]
print(f\"exac:         {statistics.median(x['seconds'] for x in r):6.2f} s, KL {statistics.median(x['kl'] for x in r):.4f} (n {r[0]['n']}, {r[0]['method']}, 2 threads)\")"
/usr/bin/python3 - "$data" <<'PY'
import statistics, sys, time
import numpy as np
try:
    from sklearn.manifold import TSNE
except ImportError:
    sys.exit("scikit-learn is not installed: apt-get install python3-sklearn")
x = np.loadtxt(sys.argv[1], delimiter=",")
runs = []
for seed in range(3):
    t0 = time.perf_counter()
    t = TSNE(perplexity=30, init="pca", learning_rate="auto", method="barnes_hut", angle=0.5,
             random_state=seed, n_jobs=2).fit(x)
    runs.append((time.perf_counter() - t0, t.kl_divergence_))
print(f"scikit-learn: {statistics.median(r[0] for r in runs):6.2f} s, KL {statistics.median(r[1] for r in runs):.4f}")
PY
