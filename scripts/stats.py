"""Small statistics shared by the summarizing scripts (no SciPy on the machines we run on)."""
import math
import statistics

# Two-sided 95% Student-t quantiles t_{0.975, df} for df = 1..30.
_T975 = [12.706, 4.303, 3.182, 2.776, 2.571, 2.447, 2.365, 2.306, 2.262, 2.228, 2.201, 2.179,
         2.160, 2.145, 2.131, 2.120, 2.110, 2.101, 2.093, 2.086, 2.080, 2.074, 2.069, 2.064,
         2.060, 2.056, 2.052, 2.048, 2.045, 2.042]


def t975(df):
    """t_{0.975, df} with df rounded down to the nearest tabled value (1..30, 60, 120, infinity),
    so never smaller than the exact quantile (conservative)."""
    df = max(1, int(df))
    if df <= len(_T975):
        return _T975[df - 1]
    return _T975[-1] if df < 60 else 2.000 if df < 120 else 1.980


def mean_ci95(values):
    """Mean and half-width of the 95% Student-t interval (nan for one value)."""
    m = statistics.mean(values)
    if len(values) < 2:
        return m, float("nan")
    return m, t975(len(values) - 1) * statistics.stdev(values) / math.sqrt(len(values))
