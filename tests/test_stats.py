"""Tests of tsompc.stats against independent implementations: statsmodels (Holm, the two-way ANOVA of
the ranks) and SciPy (Mann-Whitney U, the U statistic behind A12, quantiles), and hand examples."""

import numpy as np
import pandas as pd
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from scipy import stats

from tsompc.stats import a12, holm, inf_quantile, mann_whitney_p, rank_anova, worst_last, worst_last_pair

multitest = pytest.importorskip("statsmodels.stats.multitest")
smf = pytest.importorskip("statsmodels.formula.api")
sm_anova = pytest.importorskip("statsmodels.stats.anova")

#: FoD-like values with ties and infs (an unsettled design is inf, the worst).
VALUES = [0.06, 0.07, 0.1, 0.1, 0.25, 1.0, np.inf]

# --------------------------------------------------------------------------------------
# statistics
# --------------------------------------------------------------------------------------

def test_holm_hand_example():
    # sorted: 0.005*4 = 0.02, 0.01*3 = 0.03, 0.03*2 = 0.06, 0.04*1 = 0.04 -> raised to 0.06
    np.testing.assert_allclose(holm([0.01, 0.04, 0.03, 0.005]), [0.03, 0.06, 0.06, 0.02])
    np.testing.assert_allclose(holm([0.5, 0.6]), [1.0, 1.0])                  # capped at 1
    np.testing.assert_allclose(holm([0.02]), [0.02])
    assert holm([]).size == 0


@given(st.lists(st.floats(0.0, 1.0), min_size=1, max_size=20))
@settings(max_examples=60, deadline=None)
def test_holm_is_monotone_between_raw_and_bonferroni(p):
    p = np.array(p)
    adj = holm(p)
    assert np.all(adj >= p - 1e-15) and np.all(adj <= np.minimum(1.0, p.size * p) + 1e-15)
    order = np.argsort(p, kind="stable")
    assert np.all(np.diff(adj[order]) >= 0)


@pytest.mark.parametrize("bad", [[0.1, 1.2], [np.nan], [[0.1, 0.2]], [-0.1]])
def test_holm_rejects_non_probabilities(bad):
    with pytest.raises(ValueError, match=r"pvalues must be a 1-D array of numbers in \[0, 1\]"):
        holm(bad)


def test_a12_hand_examples_and_inf():
    assert a12([1.0, 2.0], [2.0, 3.0]) == 0.875            # 3 wins and one tie of 4 pairs
    assert a12([np.inf], [np.inf]) == 0.5
    assert a12([1.0], [np.inf]) == 1.0 and a12([np.inf, np.inf], [7.0]) == 0.0
    with pytest.raises(ValueError, match="samples must be non-empty 1-D arrays"):
        a12([], [1.0])


@given(st.lists(st.sampled_from([0.1, 0.2, 0.3, 1.0, np.inf]), min_size=1, max_size=12),
       st.lists(st.sampled_from([0.1, 0.2, 0.5, 1.0, np.inf]), min_size=1, max_size=12))
@settings(max_examples=60, deadline=None)
def test_a12_is_one_minus_the_normalised_mann_whitney_u(x, y):
    big = 1e9
    u = stats.mannwhitneyu(np.where(np.isinf(x), big, x), np.where(np.isinf(y), big, y)).statistic
    assert a12(x, y) == pytest.approx(1.0 - u / (len(x) * len(y)), abs=1e-12)
    assert a12(x, y) + a12(y, x) == pytest.approx(1.0, abs=1e-12)


def test_inf_quantile():
    v = [3.0, np.inf, 1.0, 2.0]
    assert inf_quantile(v, 0.5) == 2.5 and inf_quantile(v, 0.75) == np.inf and inf_quantile(v, 0.0) == 1.0
    assert inf_quantile([np.inf, np.nan], 0.5) == np.inf
    with pytest.raises(ValueError, match=r"q must be a number in \[0, 1\]"):
        inf_quantile(v, 1.5)
    with pytest.raises(ValueError, match="values must not be empty"):
        inf_quantile([], 0.5)


@given(st.lists(st.floats(-1e6, 1e6), min_size=1, max_size=30), st.floats(0.0, 1.0))
@settings(max_examples=60, deadline=None)
def test_inf_quantile_is_numpys_on_finite_data(v, q):
    assert inf_quantile(v, q) == pytest.approx(float(np.quantile(v, q)), rel=1e-12, abs=1e-9)




# --------------------------------------------------------------------------------------
# oracles
# --------------------------------------------------------------------------------------

@given(st.lists(st.floats(0.0, 1.0), min_size=1, max_size=25))
@settings(max_examples=20, deadline=None)          # statsmodels takes about 40 ms a call
def test_holm_is_statsmodels_holm(p):
    ours = holm(p)
    reject, theirs, _, _ = multitest.multipletests(p, alpha=0.05, method="holm")
    np.testing.assert_allclose(ours, theirs, rtol=1e-12, atol=1e-15)
    assert np.array_equal(ours <= 0.05, reject)


def test_worst_last_puts_inf_and_nan_above_every_finite_value_and_ties_them():
    v = worst_last([2.0, np.inf, -1.0, np.nan])
    assert np.all(np.isfinite(v)) and v[1] == v[3] > 2.0 and v[0] == 2.0 and v[2] == -1.0
    a, b = worst_last_pair([1.0, np.inf], [5.0, np.nan])
    assert a[1] == b[1] > 5.0 and a[0] == 1.0 and b[0] == 5.0


@given(st.lists(st.sampled_from(VALUES), min_size=1, max_size=15),
       st.lists(st.sampled_from(VALUES), min_size=1, max_size=15))
@settings(max_examples=80, deadline=None)
def test_mann_whitney_p_is_scipys_with_inf_the_worst(x, y):
    a, b = (np.where(np.isinf(v), 1e9, v) for v in (np.array(x), np.array(y)))
    both = np.concatenate([a, b])
    expected = 1.0 if np.all(both == both[0]) else \
        stats.mannwhitneyu(a, b, alternative="two-sided", method="asymptotic", use_continuity=True).pvalue
    assert mann_whitney_p(x, y) == pytest.approx(expected, rel=1e-12, abs=1e-15)
    assert mann_whitney_p(x, y) == pytest.approx(mann_whitney_p(y, x), rel=1e-12, abs=1e-15)


def test_mann_whitney_p_of_separated_samples_is_small_and_of_equal_ones_is_one():
    assert mann_whitney_p([0.1] * 10, [np.inf] * 10) < 1e-4
    assert mann_whitney_p([np.inf] * 3, [np.inf] * 4) == 1.0


@given(st.lists(st.sampled_from(VALUES), min_size=1, max_size=15),
       st.lists(st.sampled_from(VALUES), min_size=1, max_size=15))
@settings(max_examples=80, deadline=None)
def test_a12_is_scipys_u_statistic_normalised(x, y):
    """A12(x, y) = P(X < Y) + P(X = Y) / 2 = U_y / (n m), U_y SciPy's U of ``y`` against ``x``
    (the pairs where y is the larger, ties counted half)."""
    a, b = (np.where(np.isinf(v), 1e9, v) for v in (np.array(x), np.array(y)))
    u_y = stats.mannwhitneyu(b, a).statistic
    assert a12(x, y) == pytest.approx(u_y / (len(x) * len(y)), abs=1e-12)


def _ranks_frame(values, first, second):
    r = stats.rankdata(np.where(np.isfinite(values), values, 1e9))
    return pd.DataFrame({"r": r, "A": first, "B": second})


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_rank_anova_is_the_ols_two_way_anova_of_the_ranks(seed):
    """In a balanced design the sums of squares of the ranks are those of statsmodels' OLS ANOVA
    (any type: balanced), H = SS / MS_total and p its chi-square tail (Scheirer-Ray-Hare)."""
    rng = np.random.default_rng(seed)
    levels_a, levels_b, k = ["ctc", "mpc"], ["tso", "gwo", "de", "random"], 6
    first = np.repeat(levels_a, len(levels_b) * k)
    second = np.tile(np.repeat(levels_b, k), len(levels_a))
    values = rng.lognormal(size=first.size) + (first == "mpc") * 0.7 + (second == "de") * 0.4
    values[rng.random(first.size) < 0.15] = np.inf                    # unsettled runs, the worst, tied
    values[:3] = values[3]                                            # finite ties
    ours = rank_anova(values, first, second, names=("controller", "optimizer")).set_index("source")
    d = _ranks_frame(values, first, second)
    table = sm_anova.anova_lm(smf.ols("r ~ C(A) * C(B)", data=d).fit(), typ=2)
    theirs = {"controller": table.loc["C(A)", "sum_sq"], "optimizer": table.loc["C(B)", "sum_sq"],
              "interaction": table.loc["C(A):C(B)", "sum_sq"], "residual": table.loc["Residual", "sum_sq"]}
    dfs = {"controller": table.loc["C(A)", "df"], "optimizer": table.loc["C(B)", "df"],
           "interaction": table.loc["C(A):C(B)", "df"]}
    total = float(((d["r"] - d["r"].mean()) ** 2).sum())
    for source, ss in theirs.items():
        assert ours.loc[source, "ss"] == pytest.approx(ss, rel=1e-10, abs=1e-9)
        assert ours.loc[source, "share"] == pytest.approx(ss / total, rel=1e-10, abs=1e-12)
    for source, df in dfs.items():
        assert ours.loc[source, "df"] == df
        H = theirs[source] / (total / (len(d) - 1))
        assert ours.loc[source, "H"] == pytest.approx(H, rel=1e-10)
        assert ours.loc[source, "p"] == pytest.approx(stats.chi2.sf(H, df), rel=1e-9, abs=1e-300)


def test_rank_anova_of_one_factor_is_kruskal_wallis_without_ties():
    """With no ties, H of a factor whose other factor has one level is the Kruskal-Wallis statistic."""
    rng = np.random.default_rng(7)
    values = rng.normal(size=30)
    second = np.repeat(["a", "b", "c"], 10)
    out = rank_anova(values, np.array(["x"] * 30), second).set_index("source")
    kw = stats.kruskal(*(values[second == g] for g in ("a", "b", "c")))
    assert out.loc["second", "H"] == pytest.approx(kw.statistic, rel=1e-12)
    assert out.loc["second", "p"] == pytest.approx(kw.pvalue, rel=1e-10)


def test_rank_anova_needs_a_balanced_design():
    with pytest.raises(ValueError, match="rank_anova needs a balanced design: the same number of runs for every "
                                         "first and second"):
        rank_anova([1.0, 2.0, 3.0], ["a", "a", "b"], ["x", "x", "x"])


def test_lowest_median_picks_one_way_for_every_study():
    """The variant picker of the fair, authority and robot studies: lowest median, inf worst, ties to the order."""
    from tsompc.stats import lowest, lowest_median
    best, med = lowest_median({"clip": [3.0, 1.0, 2.0], "scale": [np.inf, 0.5, np.inf]}, ("clip", "scale"))
    assert best == "clip" and med == {"clip": 2.0, "scale": np.inf}
    assert lowest({"scale": 1.0, "clip": 1.0}, ("clip", "scale")) == "clip"
    assert lowest({"scale": 1.0, "clip": 1.0}, ("scale", "clip")) == "scale"
    with pytest.raises(ValueError, match="medians must not be empty"):
        lowest({}, ("clip",))
