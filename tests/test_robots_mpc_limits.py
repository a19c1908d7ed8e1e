"""The compiled robot MPC with softened state limits (RobotMPC rate_limits / position_limits):
agreement with DAQP (oracle, the hard problem) and CVXPY (reference, the soft problem) on random
states of every robot, exactness of the penalty, the closed loop, and bad input."""

import warnings

import numpy as np
import pytest

from tsompc.mpc import MPCSolverError
from tsompc.robots import CvxpyRobotMPC, RobotMPC, RobotPlant, robot_by_name, robot_step
from tsompc.robots.mpc import RATE_PENALTY, robot_condensed_qp

HP = 10


def panda():
    """A 7-joint arm for the solver test: the Franka Emika Panda of example-robot-data (fingers locked),
    under gravity, at its URDF limits."""
    import pinocchio as pin

    from tsompc.robots.model import Robot, _limits, _set_gravity, example_robot_data_path

    model = pin.buildModelFromUrdf(str(example_robot_data_path("panda_description/urdf/panda.urdf")))
    locked = [model.getJointId(n) for n in ("panda_finger_joint1", "panda_finger_joint2")]
    model = pin.buildReducedModel(model, locked, pin.neutral(model))
    _set_gravity(model, True, (0.0, 0.0, -9.81))
    lo, hi, vmax, umax = _limits(model)
    return Robot("panda-test", model, lo, hi, vmax, umax, np.array([0.0, -0.785, 0.0, -2.356, 0.0, 1.571, 0.785]),
                 True, 0.0, "panda_link8", 3.0)


def _robot(name):
    return panda() if name == "panda" else robot_by_name(name)


def _cases(rob, k, rng):
    """k random problems: states near the start at up to twice the velocity limits (some beyond any
    recovery in one sample: the hard problem infeasible), a shared step target, the study's weight
    structure (angle weight 1, one rate weight in [1e-7, 1], input weights in [1e-8, 1e-2] or zero)."""
    n = rob.dof
    vmax = rob.qd_max if np.all(np.isfinite(rob.qd_max)) else np.full(n, 3.0)
    frac = rng.choice([0.3, 0.9, 1.1, 2.0], k)[:, None]
    x = np.c_[rob.q0 + rng.uniform(-0.5, 0.5, (k, n)), rng.uniform(-1.0, 1.0, (k, n)) * vmax * frac]
    r = np.tile(np.r_[rob.q0 + rng.uniform(-1.5, 1.5, n), np.zeros(n)], (HP + 1, 1))
    Q = np.c_[np.ones((k, n)), np.repeat(10.0 ** rng.uniform(-7, 0, (k, 1)), n, axis=1)]
    R = 10.0 ** rng.uniform(-8, -2, (k, n)) * (rng.random((k, 1)) > 0.25)
    return x, r, Q, R, 0.97 * vmax


@pytest.mark.parametrize("name", ["two-link", "ur5-3", "ur5-6", "panda"])
def test_the_engine_with_rate_limits_agrees_with_daqp_and_cvxpy_on_100_states(name):
    """Where the hard problem (rates within the limits over the horizon, torques in the box) is feasible,
    DAQP's minimiser and multipliers: the engine's first moves agree to 1e-6 of the torque bound, its
    cost to 1e-9, and every multiplier lies below the penalty (so the soft problem is the hard one).
    Where DAQP finds it infeasible, the engine reports the plan as softened and agrees with CVXPY's
    soft problem (CvxpyRobotMPC, the same slacks and penalty)."""
    import daqp

    rob = _robot(name)
    n = rob.dof
    rng = np.random.default_rng(7)
    x, r, Q, R, lim = _cases(rob, 100, rng)
    eng = RobotMPC(rob, Q, R, rate_limits=lim, on_failure="raise")
    plans = eng.plan(x, r)
    infeasible, feasible, active = [], 0, 0
    for p in range(len(x)):
        one = RobotMPC(rob, Q[p], R[p], rate_limits=lim)
        d = robot_condensed_qp(one, x[p], r)
        N, m = d["g"].size, d["b"].size
        H = 0.5 * (d["H"] + d["H"].T)
        ref, _, exitflag, info = daqp.solve(H, d["g"], d["A"], np.r_[d["hi"], d["b"]],
                                            np.r_[d["lo"], np.full(m, -1e30)], np.zeros(N + m, np.int32),
                                            primal_tol=1e-10)
        u = plans[p].ravel()
        scale = np.abs(d["hi"]).max()
        if exitflag == 1:
            lam = np.abs(np.asarray(info["lam"])[N:])
            assert lam.max() < 0.5 * RATE_PENALTY                 # the exact penalty (condensed units)
            assert np.abs(u[:n] - ref[:n]).max() <= 1e-6 * scale

            def cost(v):
                return 0.5 * v @ H @ v + d["g"] @ v

            assert cost(u) <= cost(ref) + 1e-9 * max(1.0, abs(cost(ref)))
            assert (d["A"] @ u - d["b"]).max() <= 1e-7
            feasible += 1
            active += int(np.sum(lam > 0))
        else:
            assert exitflag == -1
            infeasible.append(p)
    assert feasible >= 50 and active >= 100
    if infeasible:
        idx = np.array(infeasible)
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            uc = CvxpyRobotMPC(rob, Q[idx], R[idx], rate_limits=lim).plan(x[idx], r)[:, 0]
        assert np.abs(plans[idx, 0] - uc).max() <= 1e-6 * np.abs(rob.u_max).max()
        soft = RobotMPC(rob, Q[idx], R[idx], rate_limits=lim)
        soft.plan(x[idx], r)
        assert soft.n_softened == idx.size
    if name in ("ur5-6", "panda"):
        assert len(infeasible) >= 5


@pytest.mark.parametrize("limits", [True, False], ids=["rate limits", "box only"])
def test_the_plans_along_a_closed_loop_on_an_ill_conditioned_arm_are_daqps(limits):
    # the UR5-6 with plausible inertias and R = 1e-8: the QP's smallest eigenvalues are about 1e-8, so a
    # bound kept with a multiplier of -6e-7 (inside a sign tolerance of 1e-11 relative) moved a first
    # torque by 15 N m (with the rate limits) and by 4 N m (box only); on every other state of the
    # study's step (the plans cold, as at a loop's start) the engine's plan must have DAQP's cost and
    # first move
    import daqp

    rob = robot_by_name("ur5-6-cyl")
    n = rob.dof
    Q, R = np.r_[np.ones(n), np.full(n, 1e-3)], np.full(n, 1e-8)
    kw = {"rate_limits": 0.97 * rob.qd_max} if limits else {}
    mpc = RobotMPC(rob, Q, R, **kw)
    ref = robot_step(rob)
    resp = mpc.simulate(RobotPlant(rob), ref, duration=0.5)
    windows = ref.sample(mpc.Ts, 50 + HP + 1)[0]
    one = RobotMPC(rob, Q, R, **kw)
    for k in range(0, 50, 2):
        x, w = resp.x[0, k], windows[k:k + HP + 1]
        qp = robot_condensed_qp(one, x, w)
        H, g, A, b = qp["H"], qp["g"], qp["A"], qp["b"]
        N, m = g.size, b.size
        ref_x, _, exitflag, _ = daqp.solve(H, g, np.ascontiguousarray(A), np.r_[qp["hi"], b],
                                           np.r_[qp["lo"], np.full(m, -1e30)], np.zeros(N + m, np.int32),
                                           primal_tol=1e-12)
        assert exitflag == 1, k
        u = one.plan(x, w)[0].reshape(-1)
        cost = lambda U: 0.5 * U @ H @ U + g @ U + qp["rho"] @ np.maximum(A @ U - b, 0.0)
        assert cost(u) <= cost(ref_x) + 1e-7 * abs(cost(ref_x)), k
        np.testing.assert_allclose(u[:n], ref_x[:n], atol=1e-4 * rob.u_max.max(), rtol=0, err_msg=str(k))


def test_a_limit_out_of_reach_changes_nothing_and_the_defaults_are_the_box_qp():
    rob = robot_by_name("ur5-3")
    rng = np.random.default_rng(1)
    x, r, Q, R, lim = _cases(rob, 20, rng)
    x[:, rob.dof:] *= 0.2
    box = RobotMPC(rob, Q, R)
    assert box.n_limit_rows == 0 and box.max_iter == 200
    far = RobotMPC(rob, Q, R, rate_limits=1e6, position_limits=(rob.q0 - 1e6, rob.q0 + 1e6))
    assert far.n_limit_rows == 4 * rob.dof * HP
    np.testing.assert_allclose(far.plan(x, r), box.plan(x, r), atol=1e-9 * rob.u_max.max(), rtol=0)
    assert far.n_softened == 0


def test_the_closed_loop_keeps_the_rates_within_the_limits_and_equals_cvxpys():
    rob = robot_by_name("ur5-3")
    n = rob.dof
    Q, R, lim = np.r_[np.ones(n), np.full(n, 1e-3)], np.full(n, 1e-8), 0.97 * rob.qd_max
    plant, ref = RobotPlant(rob), robot_step(rob)
    free = RobotMPC(rob, Q, R).simulate(plant, ref, duration=1.0)
    assert (np.abs(free.x[0, :, n:]) / rob.qd_max).max() > 1.5          # without the limits: far beyond
    mpc = RobotMPC(rob, Q, R, rate_limits=lim)
    resp = mpc.simulate(plant, ref, duration=1.0)
    assert not resp.stopped[0]
    assert (np.abs(resp.x[0, :, n:]) / rob.qd_max).max() < 0.99
    assert np.all(np.abs(resp.u[0]) <= rob.u_max * (1 + 1e-12))
    # the compiled loop is the protocol loop with the Python controller, and CVXPY's for 15 samples
    from tsompc.closed_loop import simulate

    short = mpc.simulate(plant, ref, duration=0.15)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        cvx = simulate(CvxpyRobotMPC(rob, Q, R, rate_limits=lim), RobotPlant(rob), ref, duration=0.15, x0=rob.x0)
    py = simulate(RobotMPC(rob, Q, R, rate_limits=lim), RobotPlant(rob), ref, duration=0.15, x0=rob.x0)
    np.testing.assert_array_equal(py.x, short.x)
    assert np.abs(cvx.x - short.x).max() < 1e-7


def test_position_limits_bind_and_agree_with_cvxpy():
    rob = robot_by_name("ur5-3")
    n = rob.dof
    Q, R = np.r_[np.ones(n), np.full(n, 1e-2)], np.full(n, 1e-6)
    qmin, qmax = rob.q0 - 0.3, rob.q0 + 0.05
    x = np.r_[rob.q0, np.full(n, 1.5)]                         # moving up, towards the upper limit
    r = np.tile(np.r_[rob.q0 + 1.0, np.zeros(n)], (HP + 1, 1))   # a target beyond it
    eng = RobotMPC(rob, Q, R, position_limits=(qmin, qmax))
    u = eng.plan(x, r)[0]
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        uc = CvxpyRobotMPC(rob, Q, R, position_limits=(qmin, qmax)).plan(x, r)[0]
    assert np.abs(u[0] - uc[0]).max() <= 1e-6 * rob.u_max.max()
    unlimited = RobotMPC(rob, Q, R).plan(x, r)[0]
    assert np.abs(u[0] - unlimited[0]).max() > 1.0                    # the limits bind
    Ad, Bd, w, _ = eng.model(x[None])
    xi = x.copy()
    for i in range(HP):                                              # the predicted angles keep the limit
        xi = Ad[0] @ xi + Bd[0] @ u[i] + w[0]
        assert np.all(xi[:n] <= qmax + 1e-7)


@pytest.mark.parametrize("name, most", [("ur5-6-cyl", 2.0), ("panda", 3.0)])
def test_the_warm_start_follows_the_working_set_along_the_step(name, most):
    """On the benchmark's step (benchmarks/robots_step.py: the study's step, Q = (1, 1e-3), R = 1e-8) the warm
    start (the previous working set shifted, grown by the rows its minimiser violates) keeps the limit-aware QP
    within ``most`` active-set iterations a solve on average (measured 1.50 on the UR5-6 and 2.24 on the Panda;
    with the shifted working set alone 2.73 and 5.21), and the rows' working sets and the torques' bounds are
    what the loop carries from one sample to the next."""
    from tsompc.robots.study import _mpc_limits

    rob = robot_by_name(name)
    n = rob.dof
    eng = RobotMPC(rob, np.r_[np.ones(n), np.full(n, 1e-3)], np.full(n, 1e-8), **_mpc_limits(name, rob, "limits"))
    resp = eng.simulate(RobotPlant(rob), robot_step(rob), duration=3.0)
    assert np.isfinite(resp.x).all() and eng.n_solves == 300
    assert eng.n_iterations / eng.n_solves <= most
    assert eng._cstates.shape == (1, eng.n_limit_rows + n * HP)


def test_an_iteration_cap_is_reported_not_returned():
    rob = robot_by_name("ur5-6")
    rng = np.random.default_rng(2)
    x, r, Q, R, lim = _cases(rob, 3, rng)
    with pytest.raises(MPCSolverError, match="iteration cap max_iter = 2"):
        RobotMPC(rob, Q, R, rate_limits=lim, max_iter=2).plan(x, r)
    plans = RobotMPC(rob, Q, R, rate_limits=lim, max_iter=2, on_failure="nan").plan(x, r)
    assert np.isnan(plans).any()


def test_a_stopped_loop_is_not_solved_again_and_keeps_its_state():
    # a loop whose solve fails stops (failed_at) and holds its state; it costs no further solves: the
    # iterations spent are at most max_iter for each sample up to its failure, not for every sample
    rob = robot_by_name("ur5-3")
    plant, ref = RobotPlant(rob), robot_step(rob)
    Q = np.array([[1.0] * 3 + [1e-4] * 3, [1.0] * 3 + [1e-4] * 3])
    R = np.array([[1e-8] * 3, [1e-8] * 3])
    mpc = RobotMPC(rob, Q, R, rate_limits=0.97 * rob.qd_max, max_iter=1, on_failure="nan")
    resp = mpc.simulate(plant, ref, duration=0.5)
    assert resp.failed.all()
    K = resp.u.shape[1]
    assert K == 50 and np.all(resp.failed_at < K)
    assert mpc.n_iterations <= int(np.sum(resp.failed_at)) * mpc.max_iter
    for p, k in enumerate(resp.failed_at):
        assert np.all(resp.x[p, k:] == resp.x[p, k]) and np.all(resp.u[p, k - 1:] == 0.0)


@pytest.mark.parametrize("kwargs,message", [
    ({"rate_limits": -1.0}, "rate_limits must be a number or one bound per joint > 0"),
    ({"rate_limits": [1.0, 2.0]}, r"rate_limits must be .* shape \(3,\)"),
    ({"rate_limits": np.inf}, "rate_limits must be a number or one bound per joint > 0"),
    ({"position_limits": 3.0}, "position_limits must be None, True"),
    ({"position_limits": ([0.0, 0.0, 0.0], [-1.0, 1.0, 1.0])}, "q_min < q_max"),
    ({"position_limits": ([0.0, 0.0, -np.inf], [1.0, 1.0, 1.0])}, "both finite or both infinite"),
    ({"penalty": 0.0}, "penalty must be"),
])
def test_bad_limits_name_the_parameter(kwargs, message):
    rob = robot_by_name("ur5-3")
    for cls in (RobotMPC, CvxpyRobotMPC):
        with pytest.raises(ValueError, match=message):
            cls(rob, np.ones(6), np.zeros(3), **kwargs)
