"""The statistics of a report: mean and standard error over seeds, Welch's t-test, the
Mann-Whitney U test, Holm's adjustment over a family of comparisons, Spearman's rho and the
within-run mode split. Plain functions of numbers."""

from __future__ import annotations

import math
import warnings
from dataclasses import dataclass

import numpy as np

def finite(values) -> np.ndarray:
    return np.asarray([x for x in values if not math.isnan(x)], float)


def mean_se(values) -> tuple[float, float]:
    """Mean and standard error (sample std / sqrt(n)) of the finite values; s.e. NaN below 2."""
    v = finite(values)
    if len(v) == 0:
        return math.nan, math.nan
    return float(v.mean()), float(v.std(ddof=1) / math.sqrt(len(v))) if len(v) > 1 else math.nan


def welch(a, b) -> tuple[float, float, float]:
    """Welch's t-test of mean(a) against mean(b), unequal variances: t, the Welch-Satterthwaite
    degrees of freedom and the two-sided p. NaN where it is undefined: fewer than 2 finite
    values on a side, or no spread on either side."""
    a, b = finite(a), finite(b)
    if len(a) < 2 or len(b) < 2 or (a.var() == 0 and b.var() == 0):
        return math.nan, math.nan, math.nan
    from scipy import stats

    with warnings.catch_warnings():
        warnings.simplefilter("ignore", RuntimeWarning)
        res = stats.ttest_ind(a, b, equal_var=False)
    # Welch-Satterthwaite, written out (SciPy's result carries it only from 1.11 on):
    # dof = (va + vb)^2 / (va^2 / (na - 1) + vb^2 / (nb - 1)), v = s^2 / n per side.
    va, vb = a.var(ddof=1) / len(a), b.var(ddof=1) / len(b)
    dof = (va + vb) ** 2 / (va ** 2 / (len(a) - 1) + vb ** 2 / (len(b) - 1))
    return float(res.statistic), float(dof), float(res.pvalue)


def welch_above(a, b) -> float:
    """Welch's one-sided p that mean(a) is above mean(b) (NaN where the test is undefined)."""
    t, _, p_two = welch(a, b)
    if math.isnan(t):
        return math.nan
    return p_two / 2 if t > 0 else 1 - p_two / 2


def mann_whitney(a, b) -> tuple[float, float]:
    """The Mann-Whitney U test of a against b, two-sided: U (the pairs (a_i, b_j) with a_i > b_j,
    ties counting one half) and p, exact where one side has at most 8 values and none are tied,
    else the normal approximation with tie and continuity corrections (SciPy's ``auto``). It
    compares ranks, so it does not lean on the normal approximation that bimodal outcomes (a seed
    learns or it does not) fit badly. NaN where it is undefined: fewer than 2 finite values on a
    side (as Welch's), or every value the same."""
    a, b = finite(a), finite(b)
    if len(a) < 2 or len(b) < 2 or np.ptp(np.concatenate([a, b])) == 0:
        return math.nan, math.nan
    from scipy import stats

    res = stats.mannwhitneyu(a, b, alternative="two-sided", method="auto")
    return float(res.statistic), float(res.pvalue)


def holm(p_values) -> list[float]:
    """Holm's step-down adjustment of one family of p-values: with the m defined ones sorted,
    p_(1) <= ... <= p_(m), the adjusted p_(i) = max over j <= i of min(1, (m - j + 1) p_(j)). It
    bounds the chance of any false rejection in the family at the level, whatever the tests'
    dependence. NaN (no test) stays NaN and is not counted in m."""
    p = np.asarray(p_values, float)
    out = np.full(len(p), math.nan)
    order = sorted(np.flatnonzero(~np.isnan(p)), key=lambda k: p[k])
    running = 0.0
    for i, k in enumerate(order):
        running = max(running, min(1.0, (len(order) - i) * p[k]))  # the max keeps the order of the p's
        out[k] = running
    return out.tolist()


@dataclass
class Comparison:
    """One planned comparison of two groups of seeds: Welch's t-test (t, dof, p) and the
    Mann-Whitney U test (u, p_mw), and each p Holm-adjusted within its table's family of
    comparisons (``adjust``). NaN where a test is undefined."""
    t: float = math.nan
    dof: float = math.nan
    p: float = math.nan
    u: float = math.nan
    p_mw: float = math.nan
    p_holm: float = math.nan
    p_mw_holm: float = math.nan

    def row(self) -> dict[str, float]:
        """The CSV columns: Welch's first (as before the rank test), then the rank test, then Holm."""
        return {"t": self.t, "dof": self.dof, "p": self.p, **self.added()}

    def added(self) -> dict[str, float]:
        return {"U": self.u, "p_mw": self.p_mw, "p_holm": self.p_holm, "p_mw_holm": self.p_mw_holm}


def compare(a, b) -> Comparison:
    return Comparison(*welch(a, b), *mann_whitney(a, b))


def adjust(family: list[Comparison]) -> None:
    """Holm's adjustment of each test's p over one family (every comparison a table reports)."""
    for c, p in zip(family, holm([c.p for c in family])):
        c.p_holm = p
    for c, p in zip(family, holm([c.p_mw for c in family])):
        c.p_mw_holm = p


def within_run_split(shares: dict[str, float], failure_modes: set[str]) -> float:
    """How evenly one policy splits between the successful modes: the smaller's share of the
    successful episodes (0 = always the same answer, 0.5 = half and half; NaN if none succeeded).
    Averaging shares over seeds cannot tell this apart from seeds that each commit to a
    different answer."""
    ok = [v for k, v in shares.items() if k not in failure_modes and not math.isnan(v)]
    total = sum(ok)
    return min(ok) / total if len(ok) >= 2 and total > 0 else math.nan


def spearman(x, y) -> tuple[float, float]:
    """Spearman's rho and its two-sided p over the pairs where both are finite; NaN below 3 pairs
    or without spread."""
    x, y = np.asarray(x, float), np.asarray(y, float)
    keep = ~np.isnan(x) & ~np.isnan(y)
    if keep.sum() < 3 or np.ptp(x[keep]) == 0 or np.ptp(y[keep]) == 0:
        return math.nan, math.nan
    from scipy import stats

    res = stats.spearmanr(x[keep], y[keep])
    return float(res.statistic), float(res.pvalue)
