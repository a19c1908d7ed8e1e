"""tsompc.robots.tasks and tsompc.robots.study: the paper's tasks on n-joint robots, the robot study's
protocol, seeds, objective, files and command (the committed results: tests/test_robot_results.py)."""

import json

import numpy as np
import pandas as pd
import pytest

pytest.importorskip("pinocchio")
pytestmark = pytest.mark.usefixtures("robots_compiled")   # one numba compile per test run (conftest)

from tsompc import PAPER_FOURIER, fourier  # noqa: E402
from tsompc.closed_loop import Response  # noqa: E402
from tsompc.fair import FAIR_BOXES, fair_seed  # noqa: E402
from tsompc.names import ROBOT_NAMES, STUDY_CONTROLLERS, STUDY_OPTIMIZERS  # noqa: E402
from tsompc.robots import fourier_scale, robot_fourier, robot_step, two_link, ur5  # noqa: E402
from tsompc.robots import study as S  # noqa: E402
from tsompc.robots import tasks  # noqa: E402
from tsompc.runner import unit_seed  # noqa: E402


def test_the_robot_fourier_trajectory_of_the_papers_arm_is_eq12():
    t = np.linspace(0.0, 4 * np.pi, 301)
    for got, want in zip(robot_fourier(two_link())(t), fourier(**PAPER_FOURIER)(t)):
        assert np.array_equal(got, want)
    assert np.array_equal(fourier_scale(two_link(vertical=True)), [1.0, 1.0])


def test_the_scaled_fourier_trajectory_keeps_its_fractions_of_the_ur5_limits():
    rob = ur5(6)
    s = fourier_scale(rob)
    assert np.all((s > 0) & (s < 1))
    t = np.linspace(0.0, 4 * np.pi, 8001)
    q, qd, _ = robot_fourier(rob)(t)
    half = (rob.q_max - rob.q_min) / 2
    exc = np.abs(q - rob.q0).max(axis=0) / half
    rate = np.abs(qd).max(axis=0) / rob.qd_max
    assert np.all(exc <= tasks.RANGE_FRACTION * (1 + 1e-6)) and np.all(rate <= tasks.RATE_FRACTION * (1 + 1e-6))
    # every joint is held by one of the two rules, within the sampling of the extremes
    assert np.all(np.maximum(exc / tasks.RANGE_FRACTION, rate / tasks.RATE_FRACTION) > 1 - 1e-4)
    assert np.all((q > rob.q_min) & (q < rob.q_max))
    # joints alternate the paper's two profiles
    a = np.asarray(PAPER_FOURIER["a"])
    ref = fourier(a[[0, 1, 0]] * s[:3, None], np.asarray(PAPER_FOURIER["b"])[[0, 1, 0]] * s[:3, None],
                  rob.q0[:3] + np.asarray(PAPER_FOURIER["q0"])[[0, 1, 0]] * s[:3], 0.5)
    assert np.allclose(ref(t)[0], q[:, :3], rtol=0, atol=1e-15)


def test_eq12_for_n_joints_has_exact_derivatives():
    rng = np.random.default_rng(3)
    a, b = rng.normal(size=(3, 4)), rng.normal(size=(3, 4))
    ref = fourier(a, b, [0.1, -0.2, 0.3], 0.5)
    t, h = np.linspace(0, 10, 7), 1e-6
    q, qd, qdd = ref(t)
    assert q.shape == (7, 3)
    assert np.allclose((ref(t + h)[0] - ref(t - h)[0]) / (2 * h), qd, atol=1e-7)
    assert np.allclose((ref(t + h)[1] - ref(t - h)[1]) / (2 * h), qdd, atol=1e-7)


def test_robot_step_refuses_a_target_beyond_the_limits():
    with pytest.raises(ValueError, match=r"beyond their position limits"):
        robot_step(ur5(3), amplitude=[0.0, 0.0, 2.0])           # elbow from pi/2 to pi/2 + 2 > pi
    with pytest.raises(ValueError, match="robot must be a tsompc.robots.Robot"):
        robot_step("ur5-3")


def test_boxes_are_the_fair_ranges_per_joint():
    mpc, ctc = S.robot_box("ur5-6", "mpc"), S.robot_box("ur5-6", "ctc")
    assert mpc["names"] == ("Qd", "R1", "R2", "R3", "R4", "R5", "R6")
    assert ctc["names"] == tuple(f"k{x}{j}" for j in range(1, 7) for x in "pd")
    f = FAIR_BOXES
    assert mpc["lower"][0] == f["mpc"]["lower"][0] and mpc["upper"][1:] == (f["mpc"]["upper"][1],) * 6
    assert ctc["lower"] == (-1.0,) * 12 and ctc["upper"] == (f["ctc"]["upper"][0], f["ctc"]["upper"][1]) * 6
    assert S.robot_box("two-link", "mpc")["names"] == ("Qd", "R1", "R2")


def test_designs_build_the_papers_structure_for_n_joints():
    y = np.array([[-1.0, -3.0, -4.0, -5.0]])
    X = S.designs("ur5-3", "mpc", y)
    mpc = S.controller("ur5-3", "mpc", X)
    assert np.allclose(mpc.Q, [[1, 1, 1, 0.1, 0.1, 0.1]]) and np.allclose(mpc.R, [[1e-3, 1e-4, 1e-5]])
    assert np.array_equal(mpc.u_max, ur5(3).u_max) and mpc.horizon == S.HORIZON and mpc.Ts == S.TS
    ctc = S.controller("ur5-3", "ctc", S.designs("ur5-3", "ctc", np.log10([[10, 2, 20, 3, 30, 4]])))
    assert np.allclose(ctc.kp, [[10, 20, 30]]) and np.allclose(ctc.kd, [[2, 3, 4]])
    assert np.array_equal(S.designs("ur5-3", "mpc", [[5.0, -20.0, 0.0, 0.0]]), [[100.0, 1e-14, 1.0, 1.0]])
    with pytest.raises(ValueError, match=r"Y must have shape \(m, 4\)"):
        S.designs("ur5-3", "mpc", [[0.0, 0.0]])
    with pytest.raises(ValueError, match="robot must be one of"):
        S.designs("ur10", "mpc", y)


def test_seeds_are_their_own_key():
    seen = set()
    for k, rob in enumerate(ROBOT_NAMES):
        for c in STUDY_CONTROLLERS:
            seed = S.robot_seed(2022, rob, "tso", c, 0)
            assert seed == unit_seed(2022, (0, STUDY_CONTROLLERS.index(c), 0, 5, k))
            seen.add(seed)
            seen.add(S.front_seed(2022, rob, c, 0))
    seen.add(fair_seed(2022, "tso", "mpc", "fod", 0))
    assert len(seen) == 4 * 2 * 2 + 1
    with pytest.raises(ValueError, match="optimizer must be one of"):
        S.robot_seed(2022, "ur5-3", "pso", "mpc", 0)


def _response(q, qd, target, stopped=False):
    """A synthetic one-loop response of the three-joint UR5 at rest targets."""
    K = len(q) - 1
    x = np.concatenate([q, qd], axis=1)[None]
    r = np.tile(np.concatenate([target, np.zeros(3)]), (K + 1, 1))
    return Response(t=np.arange(K + 1) * S.TS, x=x, u=np.zeros((1, K, 3)), r=r, diverged=np.array([stopped]),
                    diverged_at=np.array([K if stopped else -1]))


def test_a_step_beyond_a_velocity_limit_is_rejected_and_graded():
    rob = S.model("ur5-3")
    target = rob.q0 + 1.0
    K = 300
    s = np.clip(np.arange(K + 1) / 40.0, 0, 1)[:, None]
    q = rob.q0 + s * 1.0
    qd = np.gradient(q, S.TS, axis=0)
    slow = _response(q, qd, target)
    assert S.within_limits(slow, "ur5-3")[0] and np.isfinite(S.penalised(slow, "ur5-3")[0])
    assert S.penalised(slow, "ur5-3")[0] == S._fod(slow, "ur5-3")[0] < S.PENALTY
    fast = _response(q, qd * 0 + np.where(np.arange(K + 1)[:, None] == 10, 4.0, 0.0), target)
    assert not S.within_limits(fast, "ur5-3")[0]
    assert S._fod(fast, "ur5-3")[0] == np.inf
    assert S.penalised(fast, "ur5-3")[0] == pytest.approx(S.PENALTY + 4.0 / 3.15 - 1.0)
    short = _response(rob.q0 + s * 0.5, np.zeros_like(q), target, stopped=True)
    assert S.penalised(short, "ur5-3")[0] == pytest.approx(S.PENALTY + 3 * 0.5 + 1.0)


def test_a_run_is_reproducible_and_measures_its_design():
    row, scan = S.run_one("two-link-vertical", "random", "mpc", 1, n_agents=6, n_iter=2)
    again, scan2 = S.run_one("two-link-vertical", "random", "mpc", 1, n_agents=6, n_iter=2)
    assert row.keys() == set(S.ROBOT_COLUMNS) and row == again or all(
        row[k] == again[k] or (pd.isna(row[k]) and pd.isna(again[k])) for k in row)
    pd.testing.assert_frame_equal(scan, scan2)
    assert row["success"] and row["nfev"] == 12 and row["dof"] == 2
    assert row["fod"] == row["value"] and np.isnan(row["kp1"]) and np.isnan(row["R3"])
    assert list(scan["fraction"]) == list(S.PAYLOAD_FRACTIONS)
    assert scan["payload"].iloc[-1] == S.model("two-link-vertical").rated_payload
    assert scan["fod"].iloc[0] == row["fod"]
    assert 0 < row["u_ratio"] <= 1 + 1e-12 and np.isfinite(row["track_rms"])
    x = np.array([row[p] for p in S.parameter_names("two-link-vertical", "mpc")])
    assert S.evaluate("two-link-vertical", "mpc", x[None])["fod"].iloc[0] == row["fod"]


def test_run_one_rejects_bad_arguments():
    with pytest.raises(ValueError, match=r"budget must be an integer in \[1, n_agents \* n_iter = 8\]"):
        S.run_one("ur5-3", "tso", "mpc", 0, n_agents=4, n_iter=2, budget=9)
    with pytest.raises(ValueError, match="controller must be one of"):
        S.run_one("ur5-3", "tso", "pid", 0)
    with pytest.raises(ValueError, match="payload must be"):
        S.step_response("ur5-3", "mpc", np.ones((1, 4)), payload=-1.0)


def test_run_robots_resumes_and_records_its_setting(tmp_path, monkeypatch):
    kw = dict(robots=["two-link-vertical"], optimizers=["random"], controllers=["mpc"], seeds=1, n_agents=4,
              n_iter=2)
    runs = S.run_robots(tmp_path, **kw)
    assert len(runs) == 1 and (tmp_path / S.ROBOTS_FILE).exists()
    payload = S.load_payload(tmp_path / S.PAYLOAD_FILE)
    assert len(payload) == len(S.PAYLOAD_FRACTIONS)
    record = json.loads((tmp_path / "robots_provenance.json").read_text())
    assert record["budget"] == 8 and record["sessions"][0]["status"] == "completed"
    assert record["boxes"]["ur5-6"]["mpc"]["names"] == list(S.robot_box("ur5-6", "mpc")["names"])

    def boom(*args, **kwargs):
        raise AssertionError(f"a stored run was recomputed: {args}")

    monkeypatch.setattr(S, "run_one", boom)
    again = S.run_robots(tmp_path, **kw)
    pd.testing.assert_frame_equal(again.reset_index(drop=True), S.load_robots(tmp_path / S.ROBOTS_FILE))
    with pytest.raises(ValueError, match="another setting"):
        S.run_robots(tmp_path, **{**kw, "n_iter": 3})
    with pytest.raises(ValueError, match="robots must be distinct names"):
        S.run_robots(tmp_path, **{**kw, "robots": ["ur5-3", "ur5-3"]})


def test_a_study_of_the_arms_beyond_the_first_four_has_its_own_files_beside_the_first(tmp_path):
    from tsompc import tables

    kw = dict(optimizers=["random"], controllers=["ctc"], seeds=1, n_agents=4, n_iter=2)
    S.run_robots(tmp_path, robots=["two-link-vertical"], **kw)
    arms = S.run_robots(tmp_path, robots=["ur5-3-cyl"], variants=["limited"], **kw)
    assert list(arms["robot"]) == ["ur5-3-cyl"] and list(arms["variant"]) == ["limited"]
    first = tables.load(tmp_path / S.ROBOTS_FILE)
    assert list(first["robot"]) == ["two-link-vertical"]             # untouched by the second study
    pd.testing.assert_frame_equal(tables.load(tmp_path / S.ARMS_FILE), arms.reset_index(drop=True))
    # the payload scan of the design found (none, if the 8 designs of this run found no feasible one)
    assert len(tables.load(tmp_path / S.ARMS_PAYLOAD_FILE)) == len(S.PAYLOAD_FRACTIONS) * int(arms["success"].sum())
    record = tables.provenance(tmp_path / S.ARMS_FILE)
    assert set(record["vouches"]) == {S.ARMS_FILE, S.ARMS_PAYLOAD_FILE} and "panda" in record["boxes"]
    assert record["files"] == [S.ARMS_FILE, S.ARMS_PAYLOAD_FILE]
    # a damaged arms file is refused with its name
    path = tmp_path / S.ARMS_FILE
    path.write_text(path.read_text().replace("ur5-3-cyl", "ur5-3-cyX", 1))
    with pytest.raises(ValueError, match="robots_arms.csv"):
        tables.load(path)


def test_a_tiny_robot_front_is_non_dominated_and_reproducible():
    front = S.run_robot_front("two-link-vertical", "mpc", 0, pop_size=8, n_gen=2)
    again = S.run_robot_front("two-link-vertical", "mpc", 0, pop_size=8, n_gen=2)
    pd.testing.assert_frame_equal(front, again)
    assert len(front) >= 1 and list(front.columns) == list(S.FRONT_COLUMNS)
    F = front[list(S.FRONT_OBJECTIVES)].to_numpy(float)
    for i in range(len(F)):
        assert not np.any(np.all(F <= F[i], axis=1) & np.any(F < F[i], axis=1))
    y = front[["y1", "y2", "y3"]].to_numpy(float)
    assert np.allclose(S.front_objectives("two-link-vertical", "mpc", y).to_numpy(float), F, rtol=1e-9, atol=0)


def test_the_command_runs_a_tiny_study_and_refuses_bad_options(tmp_path, capsys):
    from tsompc.cli import main

    base = ["robots", "--out", str(tmp_path), "--robots", "two-link-vertical", "--controllers", "ctc",
            "--optimizers", "random", "--seeds", "1", "--no-progress"]
    assert main([*base, "--n-agents", "4", "--n-iter", "2"]) == 0
    assert len(S.load_robots(tmp_path / S.ROBOTS_FILE)) == 1
    assert main([*base, "--fronts", "--budget", "5"]) == 2
    assert "--budget does not apply to --fronts" in capsys.readouterr().err
    assert STUDY_OPTIMIZERS.index("tso") == 0


def test_the_rate_aware_mpc_keeps_its_predicted_rates_within_the_limits():
    from tsompc.robots import CvxpyRobotMPC

    rob = S.model("ur5-3")
    lim = S.RATE_MARGIN * rob.qd_max
    mpc = S.rate_mpc("ur5-3", 1e-4)
    assert np.array_equal(mpc.rate_limits, lim) and mpc.horizon == S.HORIZON
    x = np.r_[rob.q0, 0.9 * rob.qd_max]                     # already moving fast, towards the target
    r = np.tile(np.r_[rob.q0 + 1.0, np.zeros(3)], (S.HORIZON + 1, 1))
    U = mpc.plan(x[None], r)[0]
    Ad, Bd, w, _ = mpc.model(x[None])
    free = CvxpyRobotMPC(rob, mpc.Q, mpc.R, horizon=S.HORIZON, Ts=S.TS).plan(x[None], r)[0]
    for plan, bounded in ((U, True), (free, False)):
        xi, peak = x.copy(), 0.0
        for i in range(S.HORIZON):
            xi = Ad[0] @ xi + Bd[0] @ plan[i] + w[0]
            peak = max(peak, float(np.max(np.abs(xi[3:]) / lim)))
        assert (peak <= 1 + 1e-6) if bounded else (peak > 1.2)
    with pytest.raises(ValueError, match="robot must be one of ur5-3, ur5-6"):
        S.rate_mpc("two-link", 1e-3)
    with pytest.raises(ValueError, match=r"margin must lie in \(0, 1\]"):
        S.rate_mpc("ur5-3", 1e-3, margin=1.5)
    with pytest.raises(ValueError, match="rate_limits must be a number or one bound per joint > 0"):
        CvxpyRobotMPC(rob, mpc.Q, mpc.R, rate_limits=[1.0, -1.0, 1.0])
    with pytest.raises(ValueError, match=r"point must be an integer in \[0, 14\]"):
        S.rate_point("ur5-3", 15)


def test_the_robot_study_gives_the_same_files_on_another_engine(tmp_path):
    """Two units serially and on two threads: byte-identical robots.csv and robots_payload.csv."""
    kw = dict(robots=["two-link-vertical"], optimizers=["random", "tso"], controllers=["mpc"], seeds=1, n_agents=4,
              n_iter=2)
    S.run_robots(tmp_path / "serial", **kw)
    S.run_robots(tmp_path / "threads", jobs=2, backend="threading", **kw)
    for name in (S.ROBOTS_FILE, S.PAYLOAD_FILE):
        assert (tmp_path / "serial" / name).read_bytes() == (tmp_path / "threads" / name).read_bytes(), name


def test_the_limit_aware_mpcs_rate_margin_covers_its_one_step_error_on_each_robot():
    # the margin of the QP's rate rows must cover the plant's excess over the one-step prediction at the
    # limit: 0.97 does on the UR5s, not on the Panda (measured: 6.3 %), whose margin is therefore 0.93
    excess = {}
    for robot in ("ur5-3-cyl", "ur5-6-cyl", "panda"):
        n = S.model(robot).dof
        X = np.array([[1e-3, *[1e-10] * n], [1e-2, *[1e-8] * n], [1e-3, *[1e-14] * n]])
        excess[robot] = S.rate_prediction_excess(robot, X)
        margin = S.mpc_rate_margin(robot)
        assert 0 < excess[robot] < 1 - margin, (robot, excess[robot], margin)
        resp = S.step_response(robot, "mpc", X, variant="limits")
        assert np.all(S.within_limits(resp, robot)), robot
        ctrl = S.controller(robot, "mpc", X[:1], variant="limits")
        np.testing.assert_allclose(ctrl.rate_limits, margin * S.model(robot).qd_max, rtol=1e-15)
    assert S.mpc_rate_margin("ur5-6-cyl") == S.RATE_MARGIN == 0.97
    assert excess["panda"] > 1 - S.RATE_MARGIN > max(excess["ur5-3-cyl"], excess["ur5-6-cyl"])
    assert S.mpc_rate_margin("panda") == 0.93
    with pytest.raises(ValueError, match="robot must be one of"):
        S.mpc_rate_margin("ur10")


def test_the_lowest_lowered_frame_leaves_out_the_frames_that_turn_in_place():
    rb = S.model("ur5-3-cyl")
    path = tasks.step_path(rb, tasks.safe_step(rb))
    name, z = tasks.lowest_link(rb, path)
    lowered, zl = tasks.lowest_link(rb, path, lowered=True)
    assert name == "shoulder_pan_joint" and lowered != name and zl > z >= tasks.MOUNT_CLEARANCE
    heights = tasks.link_heights(rb, path)
    assert zl == heights.min(axis=0)[np.ptp(heights, axis=0) > 1e-9].min()
