"""Tests of tsompc.readings: the replays of the paper's parameters under every reading, their
scores against Table 1, and that the Protocol's defaults are the best-scoring reading."""

import numpy as np
import pandas as pd
import pytest

from tsompc.protocol import Protocol
from tsompc.readings import (itse_readings, OS_TOLERANCE, READING_SPACE, READING_NAMES, best_reading, evaluate_readings,
                             one_at_a_time, reading_values, score_readings)

N_COMBINATIONS = int(np.prod([len(v) for v in READING_SPACE.values()]))


@pytest.fixture(scope="module")
def values():
    return reading_values()


@pytest.fixture(scope="module")
def summary(values):
    return score_readings(values)


def test_every_combination_and_number_is_there(values, summary):
    assert len(summary) == N_COMBINATIONS == 128
    # 30 numbers of Table 1 plus the trial-and-error FoD per reading
    assert len(values) == N_COMBINATIONS * 31
    assert values["scored"].sum() == N_COMBINATIONS * 30
    assert set(values["quantity"]) == {"ts", "os", "fod"}
    assert summary["n_numbers"].eq(30).all()
    assert list(summary["rank"]) == list(range(1, 129))


def test_ranking_is_by_matches_then_penalty(summary):
    n = summary["n_match"].to_numpy()
    assert np.all(n[1:] <= n[:-1])
    for _, g in summary.groupby("n_match"):
        assert np.all(np.diff(g["penalty"].to_numpy()) >= 0)
    assert (summary["n_ts"] + summary["n_os"] + summary["n_fod"] == summary["n_match"]).all()


def test_matches_follow_the_tolerances(values):
    s = values[values["scored"]]
    err = (s["ours"] - s["paper"]).abs()
    np.testing.assert_array_equal(s["match"], err < s["tolerance"])
    assert not s.loc[~np.isfinite(s["ours"]), "match"].any()          # inf / nan never match
    assert (s.loc[s["quantity"] == "os", "tolerance"] == OS_TOLERANCE).all()


def test_the_protocol_default_is_the_best_reading(summary):
    best = best_reading(summary)
    p = Protocol()
    assert best == {k: getattr(p, k) for k in READING_NAMES}
    top = summary.iloc[0]
    assert top["n_match"] == 28 and top["n_ts"] == 11 and top["n_os"] == 12 and top["n_fod"] == 5
    assert summary.iloc[1]["n_match"] < 28                              # a unique winner


def test_the_accurate_plant_reproduces_far_fewer_numbers(summary):
    p = Protocol()
    acc = summary[(summary["integrator"] == "dopri") & (summary["discretization"] == "zoh")]
    same_metrics = acc[(acc["settling_convention"] == p.settling_convention) & (acc["fod_links"] == p.fod_links)
                       & (acc["settling_band"] == p.settling_band)
                       & (acc["rise_limits"].map(tuple) == p.rise_limits)]
    assert len(same_metrics) == 1 and same_metrics["n_match"].iloc[0] <= 10
    assert acc["n_os"].max() <= 2                                      # only the MPC's zero overshoots


def test_no_reading_makes_the_trial_and_error_point_worse(summary):
    """The paper: 0.06952 at Q1 = 0.1 against 0.06455 at Q1 = 0.101. Here never higher."""
    finite = summary[np.isfinite(summary["fod_tso_mpc"])]
    assert (finite["fod_trial_and_error"] <= finite["fod_tso_mpc"] + 1e-6).all()
    two = finite[finite["settling_band"] == 0.02]
    np.testing.assert_allclose(two["fod_trial_and_error"], two["fod_tso_mpc"], atol=1e-6)


def test_a_reduced_space():
    s = evaluate_readings(Protocol(duration=2.0), {"rise_limits": [(0.1, 0.9), (0.0, 0.9)]})
    assert len(s) == 2 and list(s.columns[:2]) == ["rise_limits", "rank"]
    assert best_reading(s) == {"rise_limits": (0.0, 0.9)}


@pytest.mark.parametrize("space, match", [
    ({}, "space must be a non-empty dict"),
    ({"eta": [0.5]}, "space holds unknown readings"),
    ({"integrator": []}, "must list at least one value"),
])
def test_bad_spaces(space, match):
    with pytest.raises(ValueError, match=match):
        reading_values(space=space)


def test_score_and_best_need_readings():
    with pytest.raises(ValueError, match="at least one reading column"):
        score_readings(pd.DataFrame({"quantity": ["ts"]}))
    with pytest.raises(ValueError, match="summary is empty"):
        best_reading(pd.DataFrame())


def test_one_at_a_time_changes_one_reading(summary):
    oat = one_at_a_time(summary)
    assert len(oat) == sum(len(v) for v in READING_SPACE.values())
    assert oat.groupby("reading")["base"].sum().eq(1).all()
    best = summary.iloc[0]["n_match"]
    assert (oat.loc[oat["base"], "n_match"] == best).all() and (oat.loc[~oat["base"], "n_match"] < best).all()
    with pytest.raises(ValueError, match="base must give a value for each of"):
        one_at_a_time(summary, {"integrator": "euler"})


def test_the_squared_time_reading_reproduces_table2_itse():
    """Table 2's ITSE: int (t e)^2 dt gives the paper's GWO-, TSO-CTC and TSO-MPC within 16 %,
    int t e^2 dt (Eq 10 as printed) at least 6 times Table 2 on every design."""
    df = itse_readings()
    assert set(df["itse"]) == {"t*e^2", "(t*e)^2"} and len(df) == 12
    ratio = df.set_index(["itse", "controller"])["ratio"]
    assert (ratio["t*e^2"] > 6).all()
    assert (abs(ratio["(t*e)^2"][["GWO-CTC", "TSO-CTC", "TSO-MPC"]] - 1) < 0.16).all()
    assert (abs(ratio["(t*e)^2"] - 1) < abs(ratio["t*e^2"] - 1)).all()


def test_itse_readings_rejects_unknown_controllers():
    d = pd.DataFrame({"controller": ["PID"]})
    with pytest.raises(ValueError, match="without a Table 2 column"):
        itse_readings(d)
