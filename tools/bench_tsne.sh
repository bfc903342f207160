#!/usr/bin/env bash
# t-SNE of 5000 points: exac (Barnes-Hut, 2 threads) against scikit-learn's
# Barnes-Hut t-SNE on the same data (same perplexity 30, PCA initialisation,
# 1000 iterations, learning rate "auto"), alternating, medians of 3 runs each.
# Data: 10 Gaussian clusters in 16 dimensions, or FILE.csv (one point per row).
# scikit-learn comes from Debian's python3-sklearn (not installed by setup.sh).
# usage: tools/bench_tsne.sh [FILE.csv]
set -euo pipefail
cd "$(dirname "$0")/.."
/usr/bin/python3 -c "import sklearn" 2>/dev/null ||
  { echo "bench_tsne: scikit-learn is not installed: apt-get install python3-sklearn" >&2; exit 2; }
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
sklearn_run() {  # seed -> one JSON line like bench_tsne's
  /usr/bin/python3 - "$data" "$1" <<'PY'
import json, sys, time
import numpy as np
from sklearn.manifold import TSNE
x = np.loadtxt(sys.argv[1], delimiter=",")
t0 = time.perf_counter()
t = TSNE(perplexity=30, init="pca", learning_rate="auto", method="barnes_hut", angle=0.5,
         random_state=int(sys.argv[2]), n_jobs=2).fit(x)
print(json.dumps({"who": "scikit-learn", "seconds": time.perf_counter() - t0, "kl": float(t.kl_divergence_)}))
PY
}
for i in 0 1 2; do
  ./build/tests/bench/bench_tsne "$data" 2 | sed 's/^{/{"who": "exac", /'
  sklearn_run "$i"
done | /usr/bin/python3 -c "
import json, statistics, sys
r = [json.loads(l) for l in sys.stdin]
for who in ('exac', 'scikit-learn'):
    s = [x for x in r if x['who'] == who]
    print(f\"{who + ':':13} {statistics.median(x['seconds'] for x in s):6.2f} s, KL {statistics.median(x['kl'] for x in s):.4f}\")"
