"""What the study summarizers share (tools/studies/*.py): Holm's correction, Student's t interval
of a mean, and how a number or a p-value is printed. Imported from the scripts' own folder."""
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


def num(x, digits=1):
    return "n/a" if is_missing(x) else f"{x:.{digits}f}"


def pval(p):
    return "n/a" if is_missing(p) else f"{p:.3g}"
