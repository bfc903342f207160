"""What the study summarizers share (tools/studies/*.py): Holm's correction, Student's t interval
of a mean, Welch's comparison of two (from their samples or from their t intervals), one arm of exac
compare's results as a table row, and how a number or a p-value is printed. Imported from the
scripts' own folder."""
import csv
import math
import statistics

from scipy import stats


def is_missing(x):
    return x is None or (isinstance(x, float) and math.isnan(x))


def holm(p):
    """Holm's step-down adjusted p-values, in the order given; a missing p (None or NaN) stays NaN."""
    present = [i for i in range(len(p)) if not is_missing(p[i])]
    order = sorted(present, key=lambda i: p[i])
    out, running = [math.nan] * len(p), 0.0
    for rank, i in enumerate(order):
        running = max(running, min(1.0, (len(order) - rank) * p[i]))
        out[i] = running
    return out


def t_interval(xs, min_n=2):
    """The mean and its 95% Student's t interval; NaN bounds below min_n values."""
    m = statistics.fmean(xs)
    if len(xs) < min_n:
        return m, math.nan, math.nan
    half = stats.t.ppf(0.975, len(xs) - 1) * statistics.stdev(xs) / math.sqrt(len(xs))
    return m, m - half, m + half


def welch(x, y):
    """mean(x) − mean(y), its 95% Welch interval and Welch's two-sided p (NaN where neither varies)."""
    vx, vy = statistics.variance(x) / len(x), statistics.variance(y) / len(y)
    d = statistics.fmean(x) - statistics.fmean(y)
    if vx + vy == 0:
        return d, d, d, math.nan
    dof = (vx + vy) ** 2 / (vx ** 2 / (len(x) - 1) + vy ** 2 / (len(y) - 1))
    half = stats.t.ppf(0.975, dof) * math.sqrt(vx + vy)
    return d, d - half, d + half, float(stats.ttest_ind(x, y, equal_var=False).pvalue)


def welch_from_t_intervals(a, b):
    """Welch's 95% interval of mean_a − mean_b from each arm's (mean, lo, hi, n): its 95% Student's t interval
    across n seed means gives its standard error, (hi − lo) / 2 / t(0.975, n − 1). For the tables of runs
    that a checkout lacks; equal to welch() of the seed means but for rounding."""
    (ma, lo_a, hi_a, na), (mb, lo_b, hi_b, nb) = a, b
    va, vb = (((hi - lo) / 2 / stats.t.ppf(0.975, n - 1)) ** 2 for lo, hi, n in ((lo_a, hi_a, na), (lo_b, hi_b, nb)))
    d = ma - mb
    if va + vb == 0:
        return d, d
    dof = (va + vb) ** 2 / (va ** 2 / (na - 1) + vb ** 2 / (nb - 1))
    half = stats.t.ppf(0.975, dof) * math.sqrt(va + vb)
    return d - half, d + half


# One arm of an exac compare results.json per row: the Table 5 summarizers' first table and CSV block.
ARM_COLUMNS = ["env_steps", "arm", "seeds", "mean", "mean_lo", "mean_hi", "iqm", "iqm_lo", "iqm_hi", "training_s",
               "seed_means"]
ARM_TABLE = ["| env steps | arm | seeds | mean of seed means [95% CI] | IQM [95% CI] | training s (mean) | per seed |",
             "| --- | --- | --- | --- | --- | --- | --- |"]


def arm_row(steps, arm, c):
    """The row of ARM_COLUMNS for results["configs"][arm] = c: seed means, t and IQM intervals, time."""
    xs = [s["mean"] for s in c["per_seed"]]
    m, lo, hi = t_interval(xs)
    iqm_lo, iqm_hi = c["iqm_of_seed_means_ci95"] or (math.nan, math.nan)  # none below 3 seeds
    return [steps, arm, len(xs), m, lo, hi, c["iqm_of_seed_means"], iqm_lo, iqm_hi, c["training_time_s"],
            " ".join(f"{x:.1f}" for x in xs)]


def arm_row_md(r):
    """An arm_row as a line of ARM_TABLE."""
    return (f"| {r[0]} | {r[1]} | {r[2]} | {num(r[3])} [{num(r[4])}, {num(r[5])}] | "
            f"{num(r[6])} [{num(r[7])}, {num(r[8])}] | {num(r[9], 2)} | {r[10]} |")


def write_tables(out, md, blocks):
    """OUT/table.md from the lines md, and OUT/table.csv from blocks of (header, rows), a blank row between."""
    out.mkdir(parents=True, exist_ok=True)
    (out / "table.md").write_text("\n".join(md) + "\n")
    with open(out / "table.csv", "w", newline="") as f:
        w = csv.writer(f)
        for i, (header, rows) in enumerate(blocks):
            if i:
                w.writerow([])
            w.writerow(header)
            w.writerows(rows)


def num(x, digits=1):
    return "n/a" if is_missing(x) else f"{x:.{digits}f}"


def pval(p):
    return "n/a" if is_missing(p) else f"{p:.3g}"
