"""Tests of tsompc.nmpc: the CasADi model against Eq 11's home, the NLP against the LPV-MPC
where the two must agree, the status policy, the warm start and the closed-loop protocol."""

import casadi as ca
import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from tsompc import CondensedMPC, MPCSolverError, Plant, TwoLinkArm, simulate, step
from tsompc.protocol import Protocol
from tsompc.nmpc import (SOLVERS, NonlinearMPC, TimedController, casadi_dynamics, compare, nmpc_for,
                         one_sample_errors)

Q = np.array([50.0, 50.0, 0.101, 0.101])      # Table 1's TSO-MPC optimum (Q2 weights the angles)
R0 = np.zeros(2)
_x, _u = ca.SX.sym("x", 4), ca.SX.sym("u", 2)


def _window(q_ref, n=11):
    r = np.zeros((n, 4))
    r[:, :2] = q_ref
    return r


@pytest.fixture(scope="module")
def ipopt_rk4():
    return NonlinearMPC(Q, R0)


# -- the model ---------------------------------------------------------------------------------
@settings(max_examples=60, deadline=None)
@given(st.lists(st.floats(-10, 10), min_size=2, max_size=2), st.lists(st.floats(-50, 50), min_size=2, max_size=2),
       st.lists(st.floats(-500, 500), min_size=2, max_size=2),
       st.lists(st.floats(0.2, 2.0), min_size=4, max_size=4))
def test_casadi_dynamics_matches_arm_accelerations(q, qd, u, p):
    arm = TwoLinkArm(*p)
    f = ca.Function("f", [_x, _u], [casadi_dynamics(arm, _x, _u)])
    x = np.r_[q, qd]
    got = np.asarray(f(x, u)).ravel()
    want = arm.forward_dynamics(x, u)
    np.testing.assert_allclose(got, want, rtol=1e-12, atol=1e-12 * (1.0 + np.abs(want).max()))


def test_casadi_dynamics_rejects_bad_input():
    with pytest.raises(ValueError, match="arm must be a TwoLinkArm"):
        casadi_dynamics("arm", _x, _u)
    with pytest.raises(ValueError, match="x must have 4 entries and u 2"):
        casadi_dynamics(TwoLinkArm(), ca.SX.sym("x", 3), _u)


def test_euler_model_is_the_euler_plant():
    rng = np.random.default_rng(1)
    mpc = NonlinearMPC(Q, R0, model="euler")
    plant = Plant(TwoLinkArm(), integrator="euler")
    x = np.r_[rng.uniform(-2, 2, 2), rng.uniform(-5, 5, 2)]
    U = rng.uniform(-100, 100, (5, 2))
    pred = mpc.predict(x, U)
    ref = [x]
    for u in U:
        ref.append(plant.step(ref[-1], u).ravel())
    np.testing.assert_allclose(pred, np.array(ref), rtol=1e-12, atol=1e-12)


def test_rk4_model_converges_to_the_accurate_plant():
    rng = np.random.default_rng(2)
    plant = Plant(TwoLinkArm())
    x = np.r_[rng.uniform(-2, 2, 2), rng.uniform(-5, 5, 2)]
    u = rng.uniform(-50, 50, 2)
    exact = plant.step(x, u).ravel()
    errs = [np.abs(NonlinearMPC(Q, R0, substeps=n, solver="sqp").predict(x, [u])[1] - exact).max() for n in (1, 2, 4)]
    assert errs[2] < 1e-4
    assert errs[0] / errs[1] > 8 and errs[1] / errs[2] > 8       # fourth order: 16 per halving


# -- validation ---------------------------------------------------------------------------------
@pytest.mark.parametrize("kwargs, match", [
    ({"Q": np.tile(Q, (2, 1))}, r"one closed loop \(n_agents = 1\); got weights for 2 designs"),
    ({"model": "trapezoid"}, "model must be one of"),
    ({"solver": "snopt"}, "solver must be one of"),
    ({"model": "euler", "substeps": 2}, "substeps must be 1 for model='euler'"),
    ({"substeps": 0}, "substeps must be an integer >= 1"),
    ({"on_failure": "ignore"}, "on_failure must be 'raise' or 'nan'"),
    ({"arm": [TwoLinkArm()]}, "arm must be a TwoLinkArm"),
    ({"tol": 0.0}, "tol must be a finite number > 0"),
    ({"max_iter": 0}, "max_iter must be an integer >= 1"),
    ({"Q": np.zeros(4)}, r"Q \(the diagonal of the state weight\) must be > 0"),
    ({"R": -np.ones(2)}, r"R \(the diagonal of the input weight\) must be >= 0"),
    ({"horizon": 0}, "horizon must be an integer >= 1"),
    ({"u_max": -1.0}, "u_max must be a finite number > 0"),
    ({"warm_start": "dual"}, r"warm_start must be True, False or 'primal'; got 'dual'"),
    ({"warm_start": 1}, r"warm_start must be True, False or 'primal'; got 1"),
    ({"solver_options": ["ipopt.tol"]}, r"solver_options must be a dict with str keys .*got \['ipopt.tol'\]"),
    ({"solver_options": {1: 2}}, r"solver_options must be a dict with str keys"),
    ({"solver_options": {"ipopt.bogus": 1}}, r"solver_options were rejected by casadi.nlpsol \('ipopt'\): .*bogus"),
    ({"solver_options": {"ipopt.max_iter": "x"}}, r"solver_options were rejected by casadi.nlpsol .*type mismatch"),
])
def test_constructor_validates(kwargs, match):
    args = {"Q": Q, "R": R0, **kwargs}
    with pytest.raises(ValueError, match=match):
        NonlinearMPC(args.pop("Q"), args.pop("R"), **args)


def test_control_validates_shapes(ipopt_rk4):
    with pytest.raises(ValueError, match="x has the wrong shape"):
        ipopt_rk4.control(np.zeros((2, 4)), _window(1.0))
    with pytest.raises(ValueError, match=r"r has the wrong shape; expected \(11, 4\)"):
        ipopt_rk4.control(np.zeros((1, 4)), _window(1.0, n=5))
    with pytest.raises(ValueError, match="U has the wrong shape"):
        ipopt_rk4.predict(np.zeros(4), np.zeros(2))
    with pytest.raises(ValueError, match=r"x has the wrong shape; expected \(4,\)"):
        ipopt_rk4.predict(np.zeros(3), np.zeros((1, 2)))
    with pytest.raises(ValueError, match="U must be finite"):
        ipopt_rk4.predict(np.zeros(4), [[np.nan, 0.0]])


def test_protocol_attributes_and_factory():
    mpc = NonlinearMPC(Q, R0, horizon=7, solver="sqp")
    assert (mpc.n_agents, mpc.preview) == (1, 7)
    euler = nmpc_for(Protocol(), [0.101, 50.0, 0.0, 0.0], solver="sqp")
    exact = nmpc_for(Protocol().accurate_plant(), [0.101, 50.0, 0.0, 0.0], solver="sqp")
    assert (euler.model, exact.model) == ("euler", "rk4")
    np.testing.assert_array_equal(euler.Q, Q)
    assert (euler.horizon, euler.Ts, euler.u_max) == (10, 0.01, 500.0)
    with pytest.raises(ValueError, match=r"params must be the four numbers \(Q1, Q2, R1, R2\); got shape"):
        nmpc_for(Protocol(), [1.0, 2.0])
    with pytest.raises(ValueError, match=r"params must be the four numbers \(Q1, Q2, R1, R2\); got \['a'"):
        nmpc_for(Protocol(), ["a", 50.0, 0.0, 0.0])
    np.testing.assert_array_equal(NonlinearMPC(Q, R0, solver="sqp").arm.params, TwoLinkArm().params)  # arm=None


# -- agreement with the LPV-MPC -----------------------------------------------------------------
@pytest.mark.parametrize("discretization, model", [("euler", "euler"), ("zoh", "rk4")])
def test_first_moves_agree_with_lpv_mpc_on_small_steps(discretization, model):
    """At rest the LPV model is the exact linearisation, and RK4 integrates the double
    integrator with held torque exactly: the plans differ only at second order in the step."""
    lpv = CondensedMPC(Q, R0, discretization=discretization)
    nmpc = NonlinearMPC(Q, R0, model=model, tol=1e-10)
    diffs = []
    for amp in (1e-2, 1e-3):
        a = lpv.plan(np.zeros((1, 4)), _window(amp))[0]
        U, _ = nmpc.plan(np.zeros(4), _window(amp))
        diffs.append(np.abs(a - U).max() / np.abs(a).max())
    assert diffs[1] < 1e-6
    assert diffs[0] / diffs[1] > 50                       # shrinks like the amplitude squared


def test_euler_model_with_zero_input_weight_reproduces_lpv_first_move_anywhere():
    """With R = 0, unsaturated inputs and the Euler model, both problems choose the same state
    sequence (any rates are reachable), and the first move is the same function of x(k)."""
    rng = np.random.default_rng(3)
    lpv = CondensedMPC(Q, R0, discretization="euler")
    nmpc = NonlinearMPC(Q, R0, model="euler", tol=1e-12)
    for _ in range(3):
        x = np.r_[rng.uniform(-1, 1, 2), rng.uniform(-2, 2, 2)]
        r = _window(x[:2] + rng.uniform(-0.05, 0.05, 2))
        a = lpv.plan(x[None], r)[0]
        assert np.abs(a).max() < 400                      # bounds inactive in the LPV plan
        U, _ = nmpc.plan(x, r)
        np.testing.assert_allclose(U[0], a[0], rtol=1e-7, atol=1e-7 * np.abs(a[0]).max())


# -- closed loop, statuses, warm start ----------------------------------------------------------
@pytest.mark.parametrize("solver", SOLVERS)
def test_closed_loop_every_solve_succeeds_within_bounds(solver, capfd):
    mpc = NonlinearMPC(Q, R0, solver=solver)
    resp = simulate(mpc, Plant(TwoLinkArm()), step(), duration=0.25)
    assert len(mpc.stats) == 25 and all(s["success"] for s in mpc.stats) and mpc.n_failures == 0
    assert all(s["warm"] for s in mpc.stats[1:]) and not mpc.stats[0]["warm"]
    assert np.abs(resp.u).max() <= 500.0 and not resp.diverged[0]
    assert np.abs(resp.q[0, -1] - 1.0).max() < 0.01       # LPV-MPC settles within 0.19 s too
    out, _ = capfd.readouterr()
    assert out == ""                                       # no IPOPT banner, no iteration log


def test_solvers_agree():
    x, r = np.array([0.1, -0.2, 1.0, -2.0]), _window(0.5)
    plans = [NonlinearMPC(Q, R0, solver=s, tol=1e-10).plan(x, r)[0] for s in SOLVERS]
    for p in plans[1:]:
        np.testing.assert_allclose(p, plans[0], rtol=1e-6, atol=1e-6 * np.abs(plans[0]).max())


def test_failed_solve_raises_and_is_never_applied():
    mpc = NonlinearMPC(Q, R0, max_iter=1)
    with pytest.raises(MPCSolverError, match=r"plan 1 \(since reset\) was not solved: ipopt status "
                                             r"'Maximum_Iterations_Exceeded"):
        simulate(mpc, Plant(TwoLinkArm()), step(), duration=0.05)
    assert mpc.n_failures == 1 and not mpc.stats[0]["success"]


def test_sqp_with_euler_model_fails_cleanly():
    mpc = NonlinearMPC(Q, R0, model="euler", solver="sqp")
    with pytest.raises(MPCSolverError, match=r"sqp status .* no move is applied"):
        mpc.plan(np.zeros(4), _window(1.0))


def test_failed_warm_start_is_retried_cold():
    mpc = NonlinearMPC(Q, R0, solver="sqp")
    r = _window(1.0)
    mpc.plan(np.zeros(4), r)
    mpc._w = np.full_like(mpc._w, 1e6)                   # a warm start the SQP method cannot recover from
    U, _ = mpc.plan(np.zeros(4), r, warm=True)
    assert mpc.stats[-2]["warm"] and mpc.stats[-2].get("retried") and not mpc.stats[-2]["success"]
    assert mpc.stats[-1]["success"] and not mpc.stats[-1]["warm"] and mpc.n_failures == 0
    np.testing.assert_allclose(U, mpc.plan(np.zeros(4), r)[0], rtol=1e-6, atol=1e-6)


def test_failed_solve_as_nan_is_reported_as_a_failure_not_divergence():
    mpc = NonlinearMPC(Q, R0, max_iter=1, solver="sqp", on_failure="nan")
    resp = simulate(mpc, Plant(TwoLinkArm()), step(), duration=0.05)
    assert resp.failed[0] and resp.failed_at[0] == 1 and not resp.diverged[0]
    assert np.all(resp.u[0] == 0.0) and not mpc.stats[0]["success"]
    assert mpc.n_failures == len(mpc.stats) == 5           # the frozen loop keeps asking


@pytest.mark.parametrize("solver, saving", [("sqp", 0.9), ("ipopt", 0.6)])
def test_warm_start_saves_iterations_and_reset_makes_runs_repeatable(solver, saving):
    runs = {}
    for warm in (True, False):
        mpc = NonlinearMPC(Q, R0, solver=solver, warm_start=warm)
        first = simulate(mpc, Plant(TwoLinkArm()), step(), duration=0.2)
        iters = sum(s["iterations"] for s in mpc.stats)
        second = simulate(mpc, Plant(TwoLinkArm()), step(), duration=0.2)
        np.testing.assert_array_equal(first.u, second.u)
        runs[warm] = (iters, first)
    assert runs[True][0] < saving * runs[False][0]         # IPOPT: thanks to the multipliers and IPOPT_WARM_OPTIONS
    np.testing.assert_allclose(runs[True][1].u, runs[False][1].u, rtol=1e-5, atol=1e-4)


def test_ipopt_primal_warm_start_saves_little():
    """IPOPT from the shifted primal solution alone needs about as many iterations as from the cold start."""
    iters = {}
    for warm in (True, "primal", False):
        mpc = NonlinearMPC(Q, R0, warm_start=warm)
        simulate(mpc, Plant(TwoLinkArm()), step(), duration=0.2)
        assert [s["warm"] for s in mpc.stats] == [False] + [bool(warm)] * 19
        iters[warm] = np.mean([s["iterations"] for s in mpc.stats[1:]])
    assert iters[True] < 0.6 * iters["primal"] and iters["primal"] > 0.8 * iters[False]


# -- helpers ------------------------------------------------------------------------------------
def test_timed_controller_and_one_sample_errors():
    mpc = NonlinearMPC(Q, R0, solver="sqp")
    timed = TimedController(mpc)
    with pytest.raises(ValueError, match="no control call was timed yet"):
        timed.summary()
    with pytest.raises(ValueError, match="controller must have the attribute 'n_agents'"):
        TimedController(object())
    resp = simulate(timed, Plant(TwoLinkArm()), step(), duration=0.1)
    assert timed.summary()["calls"] == 10 and len(mpc.stats) == 10
    e_nl = one_sample_errors(resp, NonlinearMPC(Q, R0, substeps=4, solver="sqp"))
    e_lpv = one_sample_errors(resp, CondensedMPC(Q, R0))
    assert e_nl.shape == (10,) and e_nl.max() < 1e-3 < e_lpv.max()
    with pytest.raises(ValueError, match="model must be a NonlinearMPC or a one-agent LPV-MPC"):
        one_sample_errors(resp, object())
    with pytest.raises(ValueError, match=r"loop must be an integer with 0 <= loop < 1 .*got 1"):
        one_sample_errors(resp, mpc, loop=1)
    with pytest.raises(ValueError, match=r"loop must be an integer with 0 <= loop < 1 .*got -1"):
        one_sample_errors(resp, mpc, loop=-1)
    with pytest.raises(ValueError, match="resp must be a tsompc.closed_loop.Response; got dict"):
        one_sample_errors({"x": resp.x}, mpc)


def test_timed_controller_counts_nonfinite_torques():
    timed = TimedController(NonlinearMPC(Q, R0, max_iter=1, solver="sqp", on_failure="nan"))
    resp = simulate(timed, Plant(TwoLinkArm()), step(), duration=0.05)
    assert resp.failed[0] and timed.n_nonfinite == 5 == timed.controller.n_failures
    timed.reset()
    assert timed.n_nonfinite == 0 and timed.times == []


def test_compare_reports_both_controllers():
    protocol = Protocol(duration=0.3, trajectory_duration=0.3, transient=0.2)
    c = compare(protocol, solver="fatrop")
    assert list(c.step["controller"]) == ["LPV-MPC", "NMPC"] and (c.step["unsolved"] == 0).all()
    assert list(c.tracking["controller"]) == ["LPV-MPC", "LPV-MPC", "NMPC", "NMPC"]
    assert set(c.cost["task"]) == {"step", "fourier"} and (c.cost["calls"] == 30).all()
    # Euler plant, R = 0: the two controllers coincide (see the test above)
    np.testing.assert_allclose(c.responses[("NMPC", "step")].u, c.responses[("LPV-MPC", "step")].u,
                               rtol=1e-5, atol=1e-3)
    with pytest.raises(ValueError, match="tasks must be a non-empty subset"):
        compare(protocol, tasks=("ramp",))
    with pytest.raises(ValueError, match=r"params must be the four numbers"):
        compare(protocol, params=["a", 1, 2, 3])


def test_compare_counts_unsolved_problems_of_both_controllers():
    """A failing NMPC is reported (not raised) as unsolved and failed, not diverged; the LPV-MPC's count is
    measured too."""
    protocol = Protocol(duration=0.05, trajectory_duration=0.05, transient=0.01)
    c = compare(protocol, tasks=("step",), solver="sqp", max_iter=1)
    s = c.step.set_index("controller")
    assert s.loc["NMPC", "unsolved"] == 5 and s.loc["NMPC", "failed"] and not s.loc["NMPC", "diverged"]
    assert s.loc["LPV-MPC", "unsolved"] == 0 and not s.loc["LPV-MPC", "diverged"]
    assert not s.loc["LPV-MPC", "failed"]
