"""Tests of tsompc.mpc: the paper's weights, the CVXPY reference of Eq 4-6, its DPP compilation,
status checks and input validation."""

import warnings

import cvxpy as cp
import numpy as np
import pytest

from tsompc import Plant, TwoLinkArm, lpv_matrices, discretize, simulate, step
from tsompc.mpc import CLARABEL_OPTIONS, WEIGHT_READINGS, CvxpyMPC, MPCNumericalError, MPCSolverError, paper_weights

SETPOINT = np.tile([1.0, 1.0, 0.0, 0.0], (11, 1))
RNG = np.random.default_rng(3)
STATES = np.c_[RNG.uniform(-np.pi, np.pi, (6, 2)), RNG.uniform(-20, 20, (6, 2))]


def test_paper_weights_readings():
    Q, R = paper_weights(0.101, 50.0, 0.0, 2.0, reading="as-printed")
    np.testing.assert_array_equal(Q, [0.101, 0.101, 50.0, 50.0])
    np.testing.assert_array_equal(R, [0.0, 2.0])
    Q, R = paper_weights(0.101, 50.0, 0.0, 2.0, reading="swapped")
    np.testing.assert_array_equal(Q, [50.0, 50.0, 0.101, 0.101])
    np.testing.assert_array_equal(R, [0.0, 2.0])
    Q, R = paper_weights([1.0, 2.0], 3.0, [0.0, 1.0], 0.5, reading="swapped")
    np.testing.assert_array_equal(Q, [[3, 3, 1, 1], [3, 3, 2, 2]])
    np.testing.assert_array_equal(R, [[0, 0.5], [1, 0.5]])
    assert WEIGHT_READINGS == ("as-printed", "swapped")


def test_paper_weights_bad_input():
    with pytest.raises(ValueError, match="reading must be one of"):
        paper_weights(1, 1, 0, 0, reading="transposed")
    with pytest.raises(TypeError):
        paper_weights(1, 1, 0, 0)                       # the reading has no default
    with pytest.raises(ValueError, match="R1 must be >= 0"):
        paper_weights(1, 1, -1e-3, 0, reading="as-printed")
    with pytest.raises(ValueError, match="Q2 must be finite"):
        paper_weights(1, np.nan, 0, 0, reading="as-printed")
    with pytest.raises(ValueError, match="Q1 must be a number or a 1-D array"):
        paper_weights(np.ones((2, 2)), 1, 0, 0, reading="as-printed")


def test_problem_is_eq6_written_out():
    mpc = CvxpyMPC([2.0, 3.0, 0.5, 0.7], [0.1, 0.2])
    assert mpc.problem.is_dpp() and mpc.problem.is_qp()
    assert {p.name() for p in mpc.problem.parameters()} == {"Ad", "Bd", "x0", "r", "sqrt_Q", "sqrt_R"}
    assert mpc.n_agents == 1 and mpc.preview == 10
    # the optimal cost equals Eq 6 evaluated on the returned plan with the model of tsompc.lpv
    x = STATES[0]
    r = np.c_[RNG.uniform(-1, 1, (11, 2)), RNG.uniform(-3, 3, (11, 2))]
    U = mpc.plan(x, r)[0]
    Ad, Bd = discretize(*lpv_matrices(TwoLinkArm(), x), 0.01)
    xi, J = x.copy(), 0.0
    for i in range(10):
        J += U[i] @ np.diag([0.1, 0.2]) @ U[i]
        xi = Ad @ xi + Bd @ U[i]
        J += (xi - r[i + 1]) @ np.diag([2.0, 3.0, 0.5, 0.7]) @ (xi - r[i + 1])
    np.testing.assert_allclose(mpc.problem.value, J, rtol=1e-9)
    assert np.all(np.abs(U) <= 500.0)


def test_compiled_once_no_recompilation(monkeypatch):
    calls = []
    original = cp.Problem._construct_chain

    def counting(self, *args, **kwargs):
        calls.append(1)
        return original(self, *args, **kwargs)

    monkeypatch.setattr(cp.Problem, "_construct_chain", counting)
    Q, R = paper_weights([0.1, 50.0, 3.0], [50.0, 0.1, 3.0], [0.0, 1.0, 50.0], [0.0, 0.0, 1e-3], reading="swapped")
    mpc = CvxpyMPC(Q, R)
    times = []
    solve = mpc.problem.solve

    def recording(*args, **kwargs):
        out = solve(*args, **kwargs)
        times.append(mpc.problem.compilation_time)   # CVXPY's own account of each compilation
        return out

    mpc.problem.solve = recording
    mpc.control(np.zeros((3, 4)), SETPOINT)          # at rest: A_d has exact zeros
    prog = mpc.problem._cache.param_prog
    with warnings.catch_warnings():
        warnings.simplefilter("error")               # a DPP or recompilation warning fails the test
        for x in STATES:                             # in motion: A_d dense, other sparsity
            mpc.control(np.tile(x, (3, 1)), SETPOINT)
    assert len(calls) == 1                           # one solving chain for all 21 solves
    assert mpc.problem._cache.param_prog is prog     # the cached parameter map was reused
    assert mpc.n_solves == len(times) == 21
    assert times[0] > 5 * np.median(times[1:]), times   # later solves only apply parameters


def test_clarabel_is_the_solver_with_tight_tolerances():
    mpc = CvxpyMPC([1, 1, 1, 1], [0, 0])
    mpc.control(STATES[1], SETPOINT)
    assert mpc.problem.solver_stats.solver_name == cp.CLARABEL
    assert CLARABEL_OPTIONS["tol_gap_rel"] <= 1e-10 and CLARABEL_OPTIONS["tol_feas"] <= 1e-10


def test_non_optimal_status_raises():
    mpc = CvxpyMPC([50, 50, 0.1, 0.1], [0, 0], solver_options={"max_iter": 1})
    with pytest.raises(MPCSolverError, match="not solved to optimality: solver status 'user_limit'"):
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")          # CVXPY warns about the inaccurate solution
            mpc.control(np.zeros(4), SETPOINT)


def test_solver_failure_raises(monkeypatch):
    mpc = CvxpyMPC([1, 1, 1, 1], [0, 0])

    def broken(*args, **kwargs):
        raise cp.error.SolverError("simulated failure")

    monkeypatch.setattr(mpc.problem, "solve", broken)
    with pytest.raises(MPCSolverError, match="CVXPY/Clarabel failed on agent 0: simulated failure"):
        mpc.control(np.zeros(4), SETPOINT)


def test_bound_holds_and_is_active_in_a_step_response():
    Q, R = paper_weights(0.101, 50.0, 0.0, 0.0, reading="swapped")
    resp = simulate(CvxpyMPC(Q, R), Plant(), step((2.0, 2.0)), duration=0.3)
    assert np.abs(resp.u).max() <= 500.0
    assert np.isclose(resp.u[0, 0, 0], 500.0)        # the bound is active at the first move
    assert not resp.diverged.any()


def test_population_with_own_model_arms_equals_single_designs():
    arms = [TwoLinkArm().perturbed(0.5, -0.5), TwoLinkArm().perturbed(-0.5, 0.5)]
    Q = np.array([[10, 10, 1, 1], [0.2, 0.2, 40, 40.0]])
    R = np.array([[0.0, 0.0], [1.0, 2.0]])
    pop = CvxpyMPC(Q, R, arm=arms).control(STATES[:2], SETPOINT)
    for p in range(2):
        one = CvxpyMPC(Q[p], R[p], arm=arms[p]).control(STATES[p], SETPOINT)
        np.testing.assert_allclose(pop[p], one[0], rtol=1e-9, atol=1e-9)
    assert not np.allclose(pop[0], CvxpyMPC(Q[0], R[0]).control(STATES[0], SETPOINT)[0])


@pytest.mark.parametrize("kwargs, message", [
    (dict(Q=[1, 1, -1, 1], R=[0, 0]), "Q .*must be > 0"),
    (dict(Q=[1, 1, 0, 1], R=[0, 0]), "Q .*must be > 0"),
    (dict(Q=[1, 1, 1, 1], R=[0, -1]), "R .*must be >= 0"),
    (dict(Q=[1, 1, 1], R=[0, 0]), "Q has the wrong shape"),
    (dict(Q=[1, 1, 1, np.inf], R=[0, 0]), "Q must be finite"),
    (dict(Q=np.ones((2, 4)), R=np.ones((3, 2))), "disagree on the number of agents"),
    (dict(Q=[1, 1, 1, 1], R=[0, 0], horizon=0), "horizon must be an integer >= 1"),
    (dict(Q=[1, 1, 1, 1], R=[0, 0], horizon=2.5), "horizon must be an integer >= 1"),
    (dict(Q=[1, 1, 1, 1], R=[0, 0], Ts=0.0), "Ts must be a finite number > 0"),
    (dict(Q=[1, 1, 1, 1], R=[0, 0], u_max=-5), "u_max must be a finite number > 0"),
    (dict(Q=[1, 1, 1, 1], R=[0, 0], u_max=1e300), r"u_max must be a finite number in \(0, 1e\+09\] N m; got 1e\+300"),
    (dict(Q=[1, 1, 1, 1], R=[0, 0], u_max=True), "u_max must be a finite number > 0; got True"),
    (dict(Q=[1, 1, 1, 1], R=[0, 0], Ts=1e-200), r"Ts must be a finite number in \[1e-06, 10\] s"),
    (dict(Q=[1, 1, 1, 1], R=[0, 0], horizon=10 ** 6), r"horizon must be an integer in \[1, 1000\]"),
    (dict(Q=[1e300, 1, 1, 1], R=[0, 0]), "Q must be at most MAX_WEIGHT = 1e\\+12"),
    (dict(Q=[1, 1, 1, 1], R=[0, 1e13]), "R must be at most MAX_WEIGHT = 1e\\+12"),
    (dict(Q=[1, 1, 1, 1], R=[0, 0], discretization="tustin"), "discretization must be one of"),
    (dict(Q=[1, 1, 1, 1], R=[0, 0], arm="arm"), "arm must be a TwoLinkArm"),
])
def test_bad_design(kwargs, message):
    with pytest.raises(ValueError, match=message):
        CvxpyMPC(**kwargs)


def test_bad_state_and_reference():
    mpc = CvxpyMPC([1, 1, 1, 1], [0, 0])
    with pytest.raises(ValueError, match="x must be finite"):
        mpc.control([0, np.nan, 0, 0], SETPOINT)
    with pytest.raises(ValueError, match="r must be finite"):
        mpc.control(np.zeros(4), np.where(np.eye(11, 4) > 0, np.inf, SETPOINT))
    with pytest.raises(ValueError, match=r"r has the wrong shape; expected \(11, 4\)"):
        mpc.control(np.zeros(4), SETPOINT[:5])
    with pytest.raises(ValueError, match=r"x has the wrong shape; expected \(1, 4\)"):
        mpc.control(np.zeros((2, 4)), SETPOINT)


def test_an_overflowing_problem_is_a_numerical_error_naming_the_weights_not_infeasible():
    """At joint rates of hundreds of rad/s the frozen model grows by orders of magnitude over the
    horizon; Clarabel then calls the (always feasible) problem infeasible."""
    x = np.array([0.0, 1.0, 0.0, -640.0])
    r = np.tile([3.0, -3.0, 0.0, 0.0], (11, 1))
    mpc = CvxpyMPC([16.0, 16.0, 0.8, 0.8], [0, 0])
    with pytest.raises(MPCNumericalError, match=r"broke down numerically \(overflow\), it is not infeasible") as info:
        mpc.control(x, r)
    msg = str(info.value)
    assert "Q = [16.0, 16.0, 0.8, 0.8], R = [0.0, 0.0]" in msg and "status 'infeasible'" in msg
    h_max = float(msg.split("max|H| = ")[1].split()[0])
    assert h_max > 1e12                                     # the Hessian scale it names is the real one
    assert isinstance(info.value, MPCSolverError)           # callers catching solver errors still do
