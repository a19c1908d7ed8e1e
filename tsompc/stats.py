"""Statistics of samples of figures of demerit, where inf (an unsettled design) is the worst value.

    holm(p)                       # Holm's step-down adjusted p-values
    a12(x, y)                     # Vargha-Delaney: P(x beats y), ties count half
    mann_whitney_p(x, y)          # two-sided Mann-Whitney U p-value
    inf_quantile(v, 0.5)          # a quantile with inf as the largest value
    rank_anova(v, a, b)           # two-way decomposition of the ranks (Scheirer-Ray-Hare)

Every rank statistic treats inf (and NaN) as the worst value, tied among themselves
(:func:`worst_last` replaces them by one finite value above every finite one), and a
quantile is inf wherever its interpolation touches an inf.  ``tests/test_stats.py`` checks
each function against SciPy or statsmodels.  The study's analyses built on them live in
:mod:`tsompc.study`.
"""

from __future__ import annotations

import numpy as np
import pandas as pd
from scipy import stats

__all__ = ["holm", "worst_last", "worst_last_pair", "a12", "mann_whitney_p", "inf_quantile", "rank_anova"]


def holm(pvalues) -> np.ndarray:
    """Holm's step-down adjusted p-values (Holm 1979), in the input order.

    With the m p-values sorted ascending, ``p_(i)`` becomes ``max_{j <= i} min(1, (m - j + 1) p_(j))``;
    rejecting where the adjusted value is ``<= alpha`` controls the family-wise error at ``alpha``.
    NaN is not allowed.
    """
    p = np.asarray(pvalues, dtype=float)
    if p.ndim != 1 or not np.all((p >= 0) & (p <= 1)):
        raise ValueError(f"pvalues must be a 1-D array of numbers in [0, 1]; got {pvalues!r}")
    m = p.size
    order = np.argsort(p, kind="stable")
    adjusted = np.minimum(1.0, np.maximum.accumulate((m - np.arange(m)) * p[order]))
    out = np.empty(m)
    out[order] = adjusted
    return out


def worst_last(values) -> np.ndarray:
    """FoD values with NaN and inf replaced by one finite value above every finite one (the worst)."""
    v = np.asarray(values, dtype=float)
    if v.ndim != 1 or v.size == 0:
        raise ValueError("samples must be non-empty 1-D arrays")
    finite = np.isfinite(v)
    top = np.max(v[finite]) if finite.any() else 0.0
    return np.where(finite, v, abs(top) * 2.0 + 1.0)


def worst_last_pair(x, y) -> tuple[np.ndarray, np.ndarray]:
    """Two samples with their NaN and inf replaced by one common value above every finite one."""
    x, y = np.asarray(x, dtype=float), np.asarray(y, dtype=float)
    if x.ndim != 1 or y.ndim != 1 or x.size == 0 or y.size == 0:
        raise ValueError("samples must be non-empty 1-D arrays")
    both = worst_last(np.concatenate([x, y]))
    return both[:x.size], both[x.size:]


def a12(x, y) -> float:
    """Vargha-Delaney effect size for minimisation: ``P(X < Y) + P(X = Y) / 2``.

    The probability that a run from ``x`` has a smaller (better) FoD than one from ``y``;
    0.5 is no effect, 0.56 / 0.64 / 0.71 (or their mirror images) are Vargha and Delaney's
    (2000) small / medium / large.  inf (and NaN) is the worst value, tied with itself.
    """
    a, b = worst_last_pair(x, y)
    less = (a[:, None] < b[None, :]).sum()
    ties = (a[:, None] == b[None, :]).sum()
    return float((less + 0.5 * ties) / (a.size * b.size))


def inf_quantile(values, q) -> float:
    """The ``q`` quantile (linear interpolation) with inf as the largest value.

    inf wherever the interpolation touches an inf; NaN counts as inf.
    """
    v = np.sort(np.where(np.isfinite(np.asarray(values, dtype=float)), values, np.inf))
    if v.size == 0:
        raise ValueError("values must not be empty")
    if not 0.0 <= q <= 1.0:
        raise ValueError(f"q must be a number in [0, 1]; got {q!r}")
    h = (v.size - 1) * q
    lo, hi = int(np.floor(h)), int(np.ceil(h))
    if not (np.isfinite(v[lo]) and np.isfinite(v[hi])):
        return float("inf")
    return float(v[lo] + (h - lo) * (v[hi] - v[lo]))


def lowest_median(samples, order) -> tuple[str, dict]:
    """The key of ``samples`` (key -> values, inf the worst) with the lowest :func:`inf_quantile` median,
    ties to the first in ``order``; and every key's median.  The one rule by which the fair study, the
    authority sweep and the robot study pick a family's best variant."""
    medians = {k: inf_quantile(v, 0.5) for k, v in samples.items()}
    return lowest(medians, order), medians


def lowest(medians, order) -> str:
    """The key of ``medians`` (key -> median) with the lowest value, ties to the first in ``order``."""
    if not medians:
        raise ValueError("medians must not be empty")
    rank = list(order)
    return min(medians, key=lambda k: (medians[k], rank.index(k)))


def mann_whitney_p(x, y) -> float:
    """Two-sided Mann-Whitney U p-value (asymptotic, tie-corrected) of two samples, inf the worst value.

    1.0 when every value of both samples is the same (no evidence of a difference).
    """
    a, b = worst_last_pair(x, y)
    if np.all(np.concatenate([a, b]) == a[0]):
        return 1.0                                   # identical samples: no evidence of a difference
    return float(stats.mannwhitneyu(a, b, alternative="two-sided", method="asymptotic").pvalue)


def rank_anova(values, first, second, names=("first", "second")) -> pd.DataFrame:
    """Two-way decomposition of the pooled ranks of ``values`` by two crossed factors, and their interaction.

    The balanced two-way ANOVA sums of squares of the ranks (inf the worst, ties averaged),
    the design of the Scheirer-Ray-Hare test.

    Parameters
    ----------
    values : array_like, shape (n,)
    first, second : array_like, shape (n,)
        The level of each factor of each value.
    names : (str, str), optional
        The factors' names, used for the ``source`` column and in messages.

    Returns
    -------
    pandas.DataFrame
        Rows ``names[0]``, ``names[1]``, ``"interaction"``, ``"residual"``; columns source, ss,
        share (of the total sum of squares, an eta squared), df, H (``ss / MS_total``,
        approximately chi-square with df under no effect) and p.  Needs the same number of
        values in every cell.
    """
    r = stats.rankdata(worst_last(np.asarray(values, dtype=float)))
    d = pd.DataFrame({"c": np.asarray(first), "o": np.asarray(second), "r": r})
    cells = d.groupby(["c", "o"])["r"]
    n = cells.size()
    a, b = d["c"].nunique(), d["o"].nunique()
    if n.nunique() != 1 or len(n) != a * b:
        raise ValueError(f"rank_anova needs a balanced design: the same number of runs for every "
                         f"{names[0]} and {names[1]}")
    k = int(n.iloc[0])
    grand = r.mean()
    mc = d.groupby("c")["r"].mean()
    mo = d.groupby("o")["r"].mean()
    mcell = cells.mean()
    ss_c = b * k * float(((mc - grand) ** 2).sum())
    ss_o = a * k * float(((mo - grand) ** 2).sum())
    inter = [mcell[(ci, oi)] - mc[ci] - mo[oi] + grand for ci, oi in mcell.index]
    ss_i = k * float(np.sum(np.square(inter)))
    ss_t = float(((r - grand) ** 2).sum())
    ms_t = ss_t / (r.size - 1)
    rows = []
    for src, ss, df in ((names[0], ss_c, a - 1), (names[1], ss_o, b - 1),
                        ("interaction", ss_i, (a - 1) * (b - 1)), ("residual", ss_t - ss_c - ss_o - ss_i, np.nan)):
        H = ss / ms_t if src != "residual" else np.nan
        p = float(stats.chi2.sf(H, df)) if src != "residual" and df > 0 else np.nan
        rows.append({"source": src, "ss": ss, "share": ss / ss_t, "df": df, "H": H, "p": p})
    return pd.DataFrame(rows)
