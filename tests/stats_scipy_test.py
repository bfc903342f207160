#!/usr/bin/env python3
"""exac stats against SciPy on fixed samples (docs/user-guide.md, "Comparing two evaluations").

usage: stats_scipy_test.py EXAC

For pairs of reward samples written as `exac evaluate --json` files, `exac
stats --json` must agree with scipy.stats: the summary moments, Welch's t
and its interval of the mean difference, Mann-Whitney U, the interquartile
mean (trim_mean(x, 0.25)), the probability of improvement (U / (n m)), and
the permutation test of the mean difference
where SciPy enumerates every relabelling (both sides then exact); with
--paired, scipy.stats.ttest_rel, Student's t interval of the mean paired
difference and the permutation test that swaps within pairs (exact, checked
against an enumeration in integers). The
bootstrap intervals use exac's own generator: checked for coverage of the
IQM and for their ordering, not for SciPy's bits.
"""
import json
import math
import subprocess
import sys
import tempfile

import numpy as np
from scipy import stats

exac = sys.argv[1]
rng = np.random.default_rng(20261217)
failures = []


def close(what, got, want, rel=1e-9, abs_=1e-12):
    if got is None or want is None or not math.isclose(got, want, rel_tol=rel, abs_tol=abs_):
        failures.append(f"{what}: exac {got}, scipy {want}")


def mean_difference(x, y, axis=-1):
    return np.mean(x, axis=axis) - np.mean(y, axis=axis)


cases = {
    # name: (a, b); small samples so that SciPy's permutation test is exact (C(n + m, n) <= 100000).
    "normal": (rng.normal(100, 20, 7).round(1), rng.normal(90, 25, 8).round(1)),
    "ties": (np.array([500, 500, 480, 500, 12, 500, 499.0]), np.array([500, 30, 500, 41, 500, 22.0])),
    "skewed": (rng.exponential(50, 9).round(2), rng.exponential(40, 6).round(2)),
}
with tempfile.TemporaryDirectory() as tmp:
    for name, (a, b) in cases.items():
        paths = []
        for side, x in (("a", a), ("b", b)):
            path = f"{tmp}/{name}_{side}.json"
            with open(path, "w") as f:
                json.dump({"rewards": [float(v) for v in x]}, f)
            paths.append(path)
        out = subprocess.run([exac, "stats", *paths, "--json", "--permutations", "100000", "--bootstrap", "4000"],
                             capture_output=True, text=True)
        if out.returncode != 0:
            failures.append(f"{name}: exac stats failed: {out.stderr.strip()}")
            continue
        j = json.loads(out.stdout)
        for side, x in (("a", a), ("b", b)):
            close(f"{name} {side} mean", j[side]["mean"], float(np.mean(x)))
            close(f"{name} {side} std", j[side]["std"], float(np.std(x)))
            close(f"{name} {side} skewness", j[side]["skewness"], float(stats.skew(x)))
            close(f"{name} {side} kurtosis", j[side]["kurtosis"], float(stats.kurtosis(x)))
            iqm = float(stats.trim_mean(x, 0.25))
            close(f"{name} {side} iqm", j[side]["iqm"], iqm)
            low, high = j[side]["iqm_ci95"]
            if not (low <= iqm <= high):
                failures.append(f"{name} {side}: IQM {iqm} outside its bootstrap interval [{low}, {high}]")
        welch = stats.ttest_ind(a, b, equal_var=False)
        close(f"{name} welch t", j["welch_t"]["statistic"], float(welch.statistic))
        close(f"{name} welch p", j["welch_t"]["p_value"], float(welch.pvalue))
        va, vb = np.var(a, ddof=1) / len(a), np.var(b, ddof=1) / len(b)
        dof = (va + vb) ** 2 / (va ** 2 / (len(a) - 1) + vb ** 2 / (len(b) - 1))
        want = stats.t.interval(0.95, dof, np.mean(a) - np.mean(b), np.sqrt(va + vb))
        for k, side in enumerate(("low", "high")):
            # Boost's t quantile at a fractional df agrees with SciPy's to about 1e-9 relative.
            close(f"{name} welch interval {side}", j["mean_difference_welch_ci95"][k], float(want[k]), rel=1e-8)
        u = stats.mannwhitneyu(a, b, method="asymptotic")
        close(f"{name} mann-whitney U", j["mann_whitney_u"]["statistic"], float(u.statistic))
        close(f"{name} mann-whitney p", j["mann_whitney_u"]["p_value"], float(u.pvalue))
        close(f"{name} probability of improvement", j["probability_of_improvement"],
              float(u.statistic) / (len(a) * len(b)))
        perm = stats.permutation_test((a, b), mean_difference, permutation_type="independent",
                                      alternative="two-sided", n_resamples=100000, vectorized=True)
        close(f"{name} permutation difference", j["permutation_test"]["statistic"], float(perm.statistic))
        close(f"{name} permutation p", j["permutation_test"]["p_value"], float(perm.pvalue))

# --paired: episode i of A and B played from the same seed. n <= 16, so that SciPy's permutation test of
# the swaps within pairs is exact (2^n <= 100000) and exac's too.
paired_cases = {
    "paired_normal": (lambda x: (x + rng.normal(3, 4, 12)).round(1))(rng.normal(100, 20, 12)),
    "paired_ties": np.array([500, 500, 480, 500, 12, 500, 499.0, 20]),
    "paired_skewed": rng.exponential(50, 16).round(2),
}
with tempfile.TemporaryDirectory() as tmp:
    for name, a in paired_cases.items():
        b = (a - rng.normal(2, 10, len(a))).round(1)
        if name == "paired_ties":
            b = np.array([500, 480, 480, 500, 30, 500, 499.0, 20])
        paths = []
        for side, x in (("a", a), ("b", b)):
            path = f"{tmp}/{name}_{side}.json"
            with open(path, "w") as f:
                json.dump({"seed": 1000000, "rewards": [float(v) for v in x]}, f)
            paths.append(path)
        out = subprocess.run([exac, "stats", *paths, "--json", "--paired", "--permutations", "100000"],
                             capture_output=True, text=True)
        if out.returncode != 0:
            failures.append(f"{name}: exac stats --paired failed: {out.stderr.strip()}")
            continue
        j = json.loads(out.stdout)["paired"]
        rel = stats.ttest_rel(a, b)
        close(f"{name} paired t", j["t_test"]["statistic"], float(rel.statistic))
        close(f"{name} paired t p", j["t_test"]["p_value"], float(rel.pvalue))
        d = a - b
        low, high = stats.t.interval(0.95, len(d) - 1, loc=np.mean(d), scale=stats.sem(d))
        close(f"{name} paired mean difference", j["mean_difference"], float(np.mean(d)))
        close(f"{name} paired interval low", j["mean_difference_ci95"][0], float(low))
        close(f"{name} paired interval high", j["mean_difference_ci95"][1], float(high))
        perm = stats.permutation_test((a, b), mean_difference, permutation_type="samples",
                                      alternative="two-sided", n_resamples=100000, vectorized=True)
        close(f"{name} paired permutation difference", j["permutation_test"]["statistic"], float(perm.statistic))
        # The reference is the exact p of the 2^n swaps on integers (the rewards have at most 2 decimals):
        # SciPy counts ties within 1e-14 of its own float sums, which misses some of decimal rewards.
        di = np.rint(d * 100).astype(np.int64)
        signs = 1 - 2 * ((np.arange(2 ** len(di))[:, None] >> np.arange(len(di))) & 1)
        null, observed = signs @ di, di.sum()
        exact = min(1.0, 2 * min(np.mean(null >= observed), np.mean(null <= observed)))
        close(f"{name} paired permutation p (exact)", j["permutation_test"]["p_value"], float(exact))
        if abs(perm.pvalue - exact) > 0.01:
            failures.append(f"{name}: scipy's paired permutation p {perm.pvalue} far from the exact {exact}")

for f in failures:
    print("FAIL:", f)
print(f"stats_scipy_test.py: {len(cases)} pairs and {len(paired_cases)} paired samples checked, "
      f"{len(failures)} failures")
sys.exit(1 if failures else 0)
