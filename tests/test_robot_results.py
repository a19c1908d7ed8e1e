"""The committed robot study (book/data/robots*.csv): complete, within the robots' limits, its rows
recomputed from their seeds and its stored designs replayed; the fronts non-dominated and replayed."""

import json
from pathlib import Path

import numpy as np
import pytest

pytest.importorskip("pinocchio")
pytestmark = pytest.mark.usefixtures("robots_compiled")   # one numba compile per test run (conftest)

from tsompc.names import ROBOT_NAMES, STUDY_CONTROLLERS  # noqa: E402
from tsompc.reproducibility import assert_close, check_rerun, recorded_platform  # noqa: E402
from tsompc.robots import study as S  # noqa: E402

BOOK_DATA = Path(__file__).resolve().parents[1] / "book" / "data"
OPTIMIZERS = ("tso", "cmaes", "random")
SEEDS = 10


def _runs(plain=True):
    """The committed runs (by default the study's plain CTC and MPC; ``plain=False`` adds the scaled CTC of the
    paper's arm) and the provenance."""
    runs = S.load_robots(BOOK_DATA / S.ROBOTS_FILE)
    if plain:
        runs = runs[runs["variant"].isin(["clip", "hp10"])]
    return runs, json.loads((BOOK_DATA / "robots_provenance.json").read_text())


def _params(robot, kind, row):
    return np.array([row[p] for p in S.parameter_names(robot, kind)], float)


def test_the_robot_study_is_complete_and_records_its_setting():
    runs, record = _runs()
    assert len(runs) == len(ROBOT_NAMES) * 2 * len(OPTIMIZERS) * SEEDS
    assert runs.groupby(["robot", "controller", "optimizer"]).size().eq(SEEDS).all()
    assert set(runs["optimizer"]) == set(OPTIMIZERS) and set(runs["budget"]) == {1500}
    assert record["budget"] == 1500 and record["n_agents"] == 30
    assert all(recorded_platform(record, v) for v in set(_runs(plain=False)[0]["tsompc_version"]))
    assert record["duration"] == S.DURATION and record["Ts"] == S.TS and record["horizon"] == S.HORIZON
    assert record["boxes"] == json.loads(json.dumps({r: {c: S.robot_box(r, c) for c in STUDY_CONTROLLERS}
                                                     for r in ROBOT_NAMES}))
    assert all(s["status"] == "completed" for s in record["sessions"][-1:])
    every, _ = _runs(plain=False)
    scaled = every[every["variant"] == "scale"]
    assert set(scaled["robot"]) == {"two-link"} and scaled.groupby("optimizer").size().eq(SEEDS).all()
    assert set(scaled["optimizer"]) == set(OPTIMIZERS) and len(every) == len(runs) + len(scaled)
    assert all(s == S.robot_seed(2022, r, o, c, k, v) for r, o, c, v, k, s in
               every[["robot", "optimizer", "controller", "variant", "replicate", "seed"]].itertuples(index=False))
    assert (runs["dof"] == runs["robot"].map(lambda r: S.model(r).dof)).all()
    # a run succeeds exactly when its best design settles within the limits, and then it has a design
    ok = runs["success"]
    assert (ok == (runs["value"] < S.PENALTY)).all() and (runs.loc[ok, "fod"] == runs.loc[ok, "value"]).all()
    assert runs.loc[~ok, "fod"].isna().all()


def test_every_tuned_design_respects_its_robots_limits():
    runs, _ = _runs(plain=False)
    ok = runs[runs["success"]]
    assert (ok["u_ratio"] <= 1.0 + 1e-12).all()
    limited = ok[ok["robot"].str.startswith("ur5")]
    assert (limited["qd_ratio"] <= 1.0).all() and limited["qd_ratio"].notna().all()
    assert ok.loc[~ok["robot"].str.startswith("ur5"), "qd_ratio"].isna().all()


def test_the_payload_scan_holds_every_feasible_design_at_every_fraction():
    runs, _ = _runs(plain=False)
    payload = S.load_payload(BOOK_DATA / S.PAYLOAD_FILE)
    ok = runs[runs["success"]]
    assert len(payload) == len(ok) * len(S.PAYLOAD_FRACTIONS)
    nominal = payload[payload["fraction"] == 0.0].merge(ok, on=["robot", "controller", "variant", "optimizer", "replicate"])
    assert np.array_equal(nominal["fod_x"].to_numpy(), nominal["fod_y"].to_numpy())
    top = payload[payload["fraction"] == 1.0]
    assert np.allclose(top["payload"], top["robot"].map(lambda r: S.model(r).rated_payload))
    assert (payload["settled"] == np.isfinite(payload["fod"])).all()


# one MPC and one CTC run on the robots whose velocity limits bind (chapter 19 recomputes a third, TSO-CTC on the
# three-joint UR5); the tuning is recomputed, its design's measures replayed once (not measured twice). The CTC
# run and the chapter's also go to CI's emulated foreign platform; the MPC run, whose tuning costs 10 s here and
# several times that beside the other tests, does not.
ROBOT_SAMPLE = [pytest.param("ur5-3", "tso", "mpc", "hp10", 0),
                pytest.param("ur5-6", "tso", "ctc", "clip", 1, marks=pytest.mark.recompute)]


def test_the_scaled_ctcs_of_the_papers_arm_replay():
    """The scaled CTC's stored designs (their tuning is chaotic and costs 30 s a run; chapter 19 and the runs above
    recompute tunings) replay their step's measures within the contract's tolerance, with the scaled saturation:
    with per-joint clipping the same gains give other numbers."""
    runs, _ = _runs(plain=False)
    scaled = runs[(runs["variant"] == "scale") & runs["success"]]
    best = scaled.sort_values(["fod", "optimizer", "replicate"], kind="stable").groupby("optimizer").head(1)
    for _, row in best.iterrows():
        x = _params("two-link", "ctc", row)
        ev = S.evaluate("two-link", "ctc", x[None], variant="scale").iloc[0]
        for col in ("fod", "itae", "u_ratio", "u_l2"):
            assert_close(ev[col], row[col], what=f"{row['optimizer']} {col}")
    clipped = S.evaluate("two-link", "ctc", _params("two-link", "ctc", best.iloc[0])[None]).iloc[0]
    assert clipped["u_l2"] != best.iloc[0]["u_l2"]


@pytest.mark.parametrize("robot, optimizer, kind, variant, replicate", ROBOT_SAMPLE)
def test_book_robot_rows_are_reproduced_from_their_seeds(robot, optimizer, kind, variant, replicate):
    """By the contract: the tuned value identical on the recorded platform (then the whole row), within
    its cell elsewhere; the stored design's measures and payload scan replayed within tolerance."""
    runs, record = _runs(plain=False)
    key = ["robot", "optimizer", "controller", "variant", "replicate"]
    stored = runs.set_index(key).loc[(robot, optimizer, kind, variant, replicate)]
    row, _ = S.run_one(robot, optimizer, kind, replicate, variant=variant, measure_design=False)
    assert row["seed"] == stored["seed"] and row["budget"] == stored["budget"]
    cell = runs[(runs["robot"] == robot) & (runs["optimizer"] == optimizer) & (runs["controller"] == kind)
                & (runs["variant"] == variant)]
    rule = check_rerun(row["value"], stored["value"], cell["value"], recorded_platform(record, stored["tsompc_version"]),
                       what=f"{robot}-{optimizer}-{kind}-{replicate}")
    names = S.parameter_names(robot, kind)
    if rule == "exact":
        for col in ("nfev", "value_full", *names, *(f"y{i}" for i in range(1, len(names) + 1))):
            assert row[col] == stored[col] or (np.isnan(row[col]) and np.isnan(stored[col])), col
    replay = S.evaluate(robot, kind, _params(robot, kind, stored)[None], variant=variant).iloc[0]
    for col in ("fod", "itae", "u_ratio", "u_l2", "qd_ratio", "ts_max"):
        assert_close(replay[col], stored[col], what=col)
    assert replay["fod"] == stored["value"] or rule != "exact"
    payload = S.load_payload(BOOK_DATA / S.PAYLOAD_FILE).set_index(key).loc[(robot, optimizer, kind, variant, replicate)]
    again = S.payload_scan(robot, kind, _params(robot, kind, stored), variant)
    for col in ("fod", "final_error"):
        assert_close(again[col].to_numpy(), payload[col].to_numpy(), what=f"payload {col}")


def test_stored_designs_of_every_robot_replay():
    """One feasible design per robot and controller (the best) replays its step and Fourier measures."""
    runs, _ = _runs()
    best = S.best_designs(runs).reset_index()
    assert len(best) == len(ROBOT_NAMES) * 2
    assert best.equals(S.best_designs(runs.sample(frac=1.0, random_state=1)).reset_index())   # order-free
    for _, row in best.iterrows():
        x = _params(row["robot"], row["controller"], row)
        ev = S.evaluate(row["robot"], row["controller"], x[None]).iloc[0]
        assert_close(ev["fod"], row["fod"], what=f"{row['robot']} {row['controller']} fod")
        assert_close(ev["u_l2"], row["u_l2"], what=f"{row['robot']} {row['controller']} u_l2")
        tr = S.track(row["robot"], row["controller"], x)
        assert_close(tr["track_rms"], row["track_rms"], what=f"{row['robot']} {row['controller']} track_rms")


def test_the_robot_fronts_are_complete_non_dominated_and_replay():
    fronts = S.load_robot_fronts(BOOK_DATA / S.FRONTS_FILE)
    record = json.loads((BOOK_DATA / "robots_fronts_provenance.json").read_text())
    assert recorded_platform(record)
    assert fronts.groupby(["robot", "controller"])["seed"].nunique().to_dict() == {
        (r, c): 3 for r in ROBOT_NAMES for c in STUDY_CONTROLLERS}
    empty = fronts[fronts["point"] == -1]
    assert np.isinf(empty[list(S.FRONT_OBJECTIVES)].to_numpy(float)).all()
    assert not empty.duplicated(["robot", "controller", "seed"]).any()
    fronts = fronts[fronts["point"] >= 0]
    assert set(fronts.groupby(["robot", "controller"]).groups) >= {(r, "mpc") for r in ROBOT_NAMES}
    for (r, c, s), g in fronts.groupby(["robot", "controller", "seed"]):
        F = g[list(S.FRONT_OBJECTIVES)].to_numpy(float)
        assert np.all(np.isfinite(F)) and np.all(F[:, 1] <= 1.0 + 1e-12)
        for i in range(len(F)):
            assert not np.any(np.all(F <= F[i], axis=1) & np.any(F < F[i], axis=1)), (r, c, s, i)
    sample = fronts.groupby(["robot", "controller"]).head(1)
    for _, row in sample.iterrows():
        d = len(S.parameter_names(row["robot"], row["controller"]))
        y = row[[f"y{i}" for i in range(1, d + 1)]].to_numpy(float)[None]
        again = S.front_objectives(row["robot"], row["controller"], y).iloc[0]
        for col in S.FRONT_OBJECTIVES:
            assert_close(again[col], row[col], what=f"front {row['robot']} {row['controller']} {col}")


# -- the arms study (issue 22): the safe task, plausible UR5 inertias, the Panda; both families at both levels
ARMS = ("ur5-3-cyl", "ur5-6-cyl", "panda")
ARM_CELLS = (("mpc", "hp10"), ("mpc", "limits"), ("ctc", "clip"), ("ctc", "limited"))
FILE_INERTIAS = ("ur5-3-erd", "ur5-6-erd")            # the same cells, for how much the inertias move the verdict
DESIGN = sorted([(r, c, v, o) for r in ARMS + FILE_INERTIAS for c, v in ARM_CELLS for o in OPTIMIZERS])


def _arms():
    return S.load_robots(BOOK_DATA / S.ARMS_FILE), json.loads((BOOK_DATA / S.ARMS_PROVENANCE).read_text())


def test_the_arms_study_is_complete_within_its_limits_and_records_its_setting():
    runs, record = _arms()
    cells = runs.groupby(["robot", "controller", "variant", "optimizer"]).size()
    assert sorted(cells.index) == DESIGN and cells.eq(SEEDS).all()
    assert record["budget"] == 1500 and record["n_agents"] == 30 and set(runs["budget"]) == {1500}
    assert record["boxes"] == json.loads(json.dumps({r: {c: S.robot_box(r, c) for c in STUDY_CONTROLLERS}
                                                     for r in S.ALL_ROBOT_NAMES}))
    assert all(recorded_platform(record, v) for v in set(runs["tsompc_version"]))
    assert all(s == S.robot_seed(2022, r, o, c, k, v) for r, o, c, v, k, s in
               runs[["robot", "optimizer", "controller", "variant", "replicate", "seed"]].itertuples(index=False))
    ok = runs["success"]
    assert (ok == (runs["value"] < S.PENALTY)).all() and (runs.loc[ok, "fod"] == runs.loc[ok, "value"]).all()
    good = runs[ok]
    assert (good["u_ratio"] <= 1.0 + 1e-12).all() and (good["qd_ratio"] <= 1.0).all()
    payload = S.load_payload(BOOK_DATA / S.ARMS_PAYLOAD_FILE)
    assert len(payload) == len(good) * len(S.PAYLOAD_FRACTIONS)


@pytest.mark.recompute
def test_the_best_design_of_every_arm_and_cell_replays():
    """Each (arm, family, variant)'s best stored design replays its step's measures within the contract's
    tolerance (chapter 19 recomputes a tuning from its seed)."""
    runs, _ = _arms()
    ok = runs[runs["success"]]
    best = ok.sort_values(["fod", "optimizer", "replicate"], kind="stable").groupby(["robot", "controller", "variant"]).head(1)
    assert len(best) == len(ARMS + FILE_INERTIAS) * len(ARM_CELLS)
    for _, row in best.iterrows():
        r, c, v = row["robot"], row["controller"], row["variant"]
        ev = S.evaluate(r, c, _params(r, c, row)[None], variant=v).iloc[0]
        for col in ("fod", "u_l2", "qd_ratio"):
            assert_close(ev[col], row[col], what=f"{r} {c} {v} {col}")
