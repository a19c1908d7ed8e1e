"""Tests of the fair comparison: the CTC's torque limit, the fair protocol and boxes, the runner,
box positions and bound hits, the Pareto fronts (c_min, hypervolume, effort at a FoD), and rows of
the committed book/data/fair_study.csv and fronts.csv recomputed from their seeds."""

import json
from pathlib import Path

import numpy as np
import pandas as pd
import pytest

from tsompc import ComputedTorque, TwoLinkArm, fair, fronts
from tsompc.experiments import Protocol, closed_loop, config_id, paper_designs
from tsompc.reproducibility import assert_close, check_rerun, recorded_platform, same_platform
from tsompc.trajectories import step

BOOK_DATA = Path(__file__).resolve().parents[1] / "book" / "data"
TINY = {"n_agents": 4, "n_iter": 3}


# --------------------------------------------------------------------------------------
# the same actuator
# --------------------------------------------------------------------------------------

def test_u_max_clips_every_torque_per_joint():
    x = np.array([[0.0, 0.0, 0.0, 0.0], [0.9, 0.95, 0.0, 0.0]])
    r = np.array([[1.0, 1.0, 0.0, 0.0]])
    two = np.full((2, 2), 1e5), np.full((2, 2), 10.0)
    free = ComputedTorque(TwoLinkArm(), kp=two[0], kd=two[1]).control(x, r, np.zeros(2))
    limited = ComputedTorque(TwoLinkArm(), kp=two[0], kd=two[1], u_max=500).control(x, r, np.zeros(2))
    assert np.abs(free).max() > 500 and np.abs(limited).max() == 500
    np.testing.assert_array_equal(limited, np.clip(free, -500, 500))
    small = ComputedTorque(TwoLinkArm(), kp=np.full((2, 2), 50.0), kd=np.full((2, 2), 11.0), u_max=500)
    big = ComputedTorque(TwoLinkArm(), kp=np.full((2, 2), 50.0), kd=np.full((2, 2), 11.0))
    np.testing.assert_array_equal(small.control(x, r, np.zeros(2)), big.control(x, r, np.zeros(2)))
    assert "u_max=500" in repr(small)


@pytest.mark.parametrize("bad", [0, -1.0, np.inf, np.nan, "x"])
def test_u_max_must_be_a_positive_number(bad):
    with pytest.raises(ValueError, match="u_max must be a finite number > 0"):
        ComputedTorque(TwoLinkArm(), kp=[1, 1], kd=[1, 1], u_max=bad)
    with pytest.raises(ValueError, match="ctc_u_max must be a finite number > 0"):
        Protocol(ctc_u_max=bad)


def test_a_limited_ctc_saturates_in_the_closed_loop():
    ctc = Protocol(ctc_u_max=500.0).ctc([[1e4, 200, 1e4, 200]])
    resp = closed_loop(ctc, Protocol().plant(), step(), 1.0)
    assert np.abs(resp.u).max() == 500.0


def test_the_paper_protocol_keeps_its_identity_and_its_unbounded_ctc():
    assert "ctc_u_max" not in Protocol().to_dict() and config_id(Protocol()) == "1233d91d4efa"
    assert fair.FAIR_PROTOCOL.to_dict()["ctc_u_max"] == 500.0 == fair.FAIR_PROTOCOL.u_max
    assert config_id(fair.FAIR_PROTOCOL) != config_id(Protocol())
    assert Protocol().ctc([[50, 11, 50, 11]]).u_max is None


def test_the_replay_of_the_papers_ctc_designs_never_reaches_the_limit():
    """Table 1's CTC designs peak within 13 N m on the step: the limit would change nothing."""
    designs = paper_designs(Protocol())
    X = designs.loc[designs["controller"].str.endswith("CTC"), ["kp1", "kd1", "kp2", "kd2"]].to_numpy(float)
    assert len(X) == 5
    free = closed_loop(Protocol().ctc(X), Protocol().plant(), step(), 5.0)
    limited = closed_loop(Protocol(ctc_u_max=500.0).ctc(X), Protocol().plant(), step(), 5.0)
    assert np.abs(free.u).max() < 13.0
    np.testing.assert_array_equal(free.u, limited.u)


# --------------------------------------------------------------------------------------
# boxes, seeds, the runner
# --------------------------------------------------------------------------------------

def test_designs_map_the_log_box_and_fix_the_mpc_scale():
    np.testing.assert_allclose(fair.designs("ctc", [[3.0, 2.0, 1.0, 0.0]]), [[1e3, 1e2, 1e1, 1.0]])
    np.testing.assert_allclose(fair.designs("mpc", [[-2.0, -5.0, 0.0]]), [[1e-2, 1.0, 1e-5, 1.0]])
    np.testing.assert_allclose(fair.designs("ctc", [[9.0, 2.0, 1.0, 0.0]])[0, 0], 1e6)    # clipped to the box
    with pytest.raises(ValueError, match=r"Y must have shape \(m, 3\) for the mpc"):
        fair.designs("mpc", [[1.0, 2.0, 3.0, 4.0]])


def test_box_position_and_bound_hits():
    pos = fair.box_position("ctc", [[-1.0, 4.0, 2.5, 1.5]])
    np.testing.assert_allclose(pos, [[0.0, 1.0, 0.5, 0.5]])
    assert fair._bounds_hit("ctc", [[-1.0, 4.0, 2.5, 1.5]]) == ["kp1", "kd1"]
    assert fair._bounds_hit("mpc", [[-8 + 0.019 * 10, -6.0, 1.99]]) == ["Q1", "R2"]   # 0.019 and 0.9969
    assert fair._bounds_hit("mpc", [[-8 + 0.021 * 10, -6.0, 1.0]]) == []


def test_box_bound_cells_count_half_or_more():
    rows = [{"objective": "fod", "controller": "ctc", "optimizer": "tso", "success": True,
             "bound_hit": h, "bound_params": "kp1" if h else ""} for h in (True, True, False, False)]
    rows += [{"objective": "fod", "controller": "mpc", "optimizer": "tso", "success": True,
              "bound_hit": h, "bound_params": "R1 R2" if h else ""} for h in (True, False, False, False)]
    cells = fair.box_bound_cells(pd.DataFrame(rows)).set_index("controller")
    assert cells.loc["ctc", "box_bound"] and not cells.loc["mpc", "box_bound"]
    assert cells.loc["ctc", "bounds_hit"] == "kp1 2" and cells.loc["mpc", "hit_a_bound"] == 1


def test_fair_seeds_are_their_own_key():
    s = np.random.SeedSequence(2022, spawn_key=(0, 1, 4, 3, 1)).generate_state(1, np.uint32)[0]
    assert fair.fair_seed(2022, "tso", "mpc", "itae", 4) == int(s)
    every = {fair.fair_seed(2022, o, c, k, r) for o in ("tso", "de") for c in ("ctc", "mpc")
             for k in fair.OBJECTIVES for r in range(5)}
    assert len(every) == 2 * 2 * 2 * 5
    with pytest.raises(ValueError, match="objective must be one of fod, itae"):
        fair.fair_seed(2022, "tso", "mpc", "ise", 0)


def test_a_run_is_reproducible_and_reports_effort_and_its_place_in_the_box():
    a = fair.run_one("random", "mpc", "itae", 1, **TINY)
    b = fair.run_one("random", "mpc", "itae", 1, **TINY)
    assert a == b or all((a[k] == b[k]) or (a[k] != a[k] and b[k] != b[k]) for k in a)
    assert set(a) == set(fair.FAIR_COLUMNS) and a["budget"] == 12 and a["Q2"] == 1.0
    assert a["value"] == a["itae"] and 0 < a["u_peak"] <= 500.0 and a["u_l2"] > 0
    y = np.array([[a["y1"], a["y2"], a["y3"]]])
    np.testing.assert_allclose([a["pos1"], a["pos2"], a["pos3"]], fair.box_position("mpc", y)[0])
    again = fair.evaluate("mpc", [[a["Q1"], a["Q2"], a["R1"], a["R2"]]]).iloc[0]
    assert again["itae"] == a["itae"] and again["fod"] == a["fod"]


def test_run_one_rejects_bad_arguments():
    with pytest.raises(ValueError, match=r"budget must be an integer in \[1, n_agents \* n_iter = 12\]"):
        fair.run_one("tso", "ctc", "fod", 0, budget=13, **TINY)
    with pytest.raises(ValueError, match="controller must be one of ctc, mpc"):
        fair.run_one("tso", "pid", "fod", 0, **TINY)


def test_run_fair_resumes_and_records_its_platform(tmp_path, monkeypatch):
    out = tmp_path / "fair"
    runs = fair.run_fair(out, optimizers=["random"], controllers=["ctc"], objectives=["itae"], seeds=2, **TINY,
                         argv=["test"])
    assert len(runs) == 2 and list(runs.columns) == list(fair.FAIR_COLUMNS)
    record = json.loads((out / "fair_study_provenance.json").read_text())
    assert record["sessions"][0]["platform"]["simd"] and record["budget"] == 12
    def no_rerun(*args, **kwargs):
        raise AssertionError(f"a stored run was recomputed: {args}")

    monkeypatch.setattr(fair, "run_one", no_rerun)
    again = fair.run_fair(out, optimizers=["random"], controllers=["ctc"], objectives=["itae"], seeds=2, **TINY)
    pd.testing.assert_frame_equal(again, runs)
    assert len(json.loads((out / "fair_study_provenance.json").read_text())["sessions"]) == 2


@pytest.mark.parametrize("kwargs, match", [
    ({"optimizers": ["tso", "tso"]}, "optimizers must be distinct"),
    ({"objectives": ["ise"]}, "objective must be one of fod, itae"),
    ({"seeds": 0}, "seeds must be an integer >= 1"),
])
def test_run_fair_rejects_bad_arguments(tmp_path, kwargs, match):
    with pytest.raises(ValueError, match=match):
        fair.run_fair(tmp_path, **{"optimizers": ["random"], "controllers": ["ctc"], **kwargs})


def test_run_fair_refuses_another_setting_and_a_file(tmp_path):
    fair.run_fair(tmp_path, optimizers=["random"], controllers=["ctc"], objectives=["fod"], seeds=1, **TINY)
    with pytest.raises(ValueError, match="fair study of another setting"):
        fair.run_fair(tmp_path, optimizers=["random"], controllers=["ctc"], objectives=["fod"], seeds=1,
                      n_agents=4, n_iter=4)
    (tmp_path / "f").write_text("x")
    with pytest.raises(ValueError, match="out must be a directory"):
        fair.run_fair(tmp_path / "f")


def test_load_fair_names_a_bad_file(tmp_path):
    (tmp_path / "x.csv").write_text("a,b\n1,2\n")
    with pytest.raises(ValueError, match="x.csv: not a fair-study CSV; missing columns"):
        fair.load_fair(tmp_path / "x.csv")


# --------------------------------------------------------------------------------------
# the fronts
# --------------------------------------------------------------------------------------

def test_c_min_bisects_the_settling_boundary():
    X = [[50.0, 11.0, 50.0, 11.0], [1e4, 1e3, 1e4, 1e3]]          # a Table 1 CTC; one that never settles
    c = fronts.c_min("ctc", X)
    assert np.isinf(c[1]) and fronts.C_LOW < c[0] < 0.2
    assert fronts.settles_at("ctc", X[:1], c[0])[0] and not fronts.settles_at("ctc", X[:1], c[0] - fronts.C_TOL)[0]
    mpc = fronts.c_min("mpc", [[0.1, 50.0, 1e-3, 1e-3]])            # the corner design: fails below c ~ 0.55
    assert 0.5 < mpc[0] < 0.6
    with pytest.raises(ValueError, match="c must be finite numbers > 0"):
        fronts.settles_at("ctc", X, 0.0)


def test_a_tiny_front_is_non_dominated_and_reproducible():
    a = fronts.run_front("mpc", 0, pop_size=8, n_gen=2)
    b = fronts.run_front("mpc", 0, pop_size=8, n_gen=2)
    pd.testing.assert_frame_equal(a, b)
    F = a[list(fronts.OBJECTIVES)].to_numpy(float)
    assert len(F) >= 1 and np.all(np.isfinite(F))
    for i in range(len(F)):
        assert not any(np.all(F[j] <= F[i]) and np.any(F[j] < F[i]) for j in range(len(F)) if j != i)
    assert (a["Q2"] == 1.0).all() and (a["u_peak"] <= 500.0).all()


def test_hypervolume_and_effort_on_a_hand_example():
    ref = fronts.HV_REFERENCE
    pts = pd.DataFrame({"controller": ["ctc", "ctc", "mpc"], "seed": [0, 0, 0],
                        "fod": [0.5 * ref["fod"], 0.25 * ref["fod"], 2.0 * ref["fod"]],
                        "u_peak": [0.5 * ref["u_peak"], ref["u_peak"] * 0.75, 0.1 * ref["u_peak"]],
                        "u_l2": [0.5 * ref["u_l2"]] * 3, "c_min": [0.5] * 3})
    hv = fronts.hypervolumes(pts).set_index("controller")["hypervolume"]
    # two boxes in (fod, u_peak) of 0.5 x 0.5 and 0.75 x 0.25 overlapping in 0.5 x 0.25, times 0.5 x 0.5
    assert hv["ctc"] == pytest.approx((0.25 + 0.1875 - 0.125) * 0.25) and hv["mpc"] == 0.0
    eff = fronts.effort_at(pts, [0.3, 0.1]).set_index(["controller", "fod_at_most"])
    assert eff.loc[("ctc", 0.3), "u_peak"] == 375.0 and np.isnan(eff.loc[("ctc", 0.1), "u_peak"])
