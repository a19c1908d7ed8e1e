"""Tests of tsompc.condensed: the compiled model and condensing, the exact box-QP solver,
agreement with the CVXPY reference, the compiled closed loop, failures and bad input."""

import numpy as np
import pytest
from hypothesis import given, settings, strategies as st

from tsompc import PAPER_FOURIER, Plant, TwoLinkArm, discretize, fourier, lpv_matrices, simulate, step
from tsompc.condensed import (CondensedMPC, agreement_cases, compare_engines, condensed_qp, model_matrices,
                              solve_box_qp)
from tsompc.lpv import DISCRETIZATIONS
from tsompc.mpc import CvxpyMPC, MPCSolverError, paper_weights

ARM = TwoLinkArm()
RNG = np.random.default_rng(5)
SETPOINT = np.tile([1.0, 1.0, 0.0, 0.0], (11, 1))
TABLE1_SWAPPED = paper_weights(0.101, 50.0, 0.0, 0.0, reading="swapped")


def dense_qp(arm, x, r, Q, R, method):
    """H and g built the textbook way: Gamma, Phi and the block-diagonal weights."""
    Hp = len(r) - 1
    Ad, Bd = discretize(*lpv_matrices(arm, x), 0.01, method)
    Gam, Phi = np.zeros((4 * Hp, 2 * Hp)), np.zeros((4 * Hp, 4))
    for i in range(1, Hp + 1):
        Phi[4 * i - 4:4 * i] = np.linalg.matrix_power(Ad, i)
        for j in range(i):
            Gam[4 * i - 4:4 * i, 2 * j:2 * j + 2] = np.linalg.matrix_power(Ad, i - 1 - j) @ Bd
    Qb, Rb = np.kron(np.eye(Hp), np.diag(Q)), np.kron(np.eye(Hp), np.diag(R))
    return Gam.T @ Qb @ Gam + Rb, Gam.T @ Qb @ (Phi @ x - r[1:].ravel())


def kkt_violation(H, g, x, u_max):
    """Largest violation of the optimality conditions of the box QP, relative to its scale."""
    grad = H @ x + g
    lo, hi = x <= -u_max, x >= u_max
    free = ~(lo | hi)
    worst = max(np.abs(grad[free]).max(initial=0.0), (-grad[lo]).max(initial=0.0), grad[hi].max(initial=0.0))
    return worst / (np.abs(g).max() + np.abs(H).max() * u_max), np.abs(x).max() <= u_max


# -- model and condensing ------------------------------------------------------------------
@pytest.mark.parametrize("method", DISCRETIZATIONS)
def test_compiled_discretisation_equals_tsompc_lpv(method):
    X = np.c_[RNG.uniform(-np.pi, np.pi, (150, 2)), RNG.uniform(-300, 300, (150, 2))]
    X[:10, 2:] = 0.0                                   # at rest, where A has exact zeros
    for arm in (ARM, ARM.perturbed(0.5, -0.5)):
        Ad, Bd = model_matrices(arm, X, 0.01, method)
        Ad_ref, Bd_ref = discretize(*lpv_matrices(arm, X), 0.01, method)
        for got, ref in ((Ad, Ad_ref), (Bd, Bd_ref)):
            scale = np.abs(ref).max(axis=(1, 2), keepdims=True)
            assert np.abs(got - ref).max() <= 1e-12 * scale.max()
            assert (np.abs(got - ref) / scale).max() < 1e-12


@pytest.mark.parametrize("method", DISCRETIZATIONS)
def test_condensed_qp_equals_the_dense_construction(method):
    for _ in range(10):
        x = np.r_[RNG.uniform(-3, 3, 2), RNG.uniform(-20, 20, 2)]
        r = np.c_[RNG.uniform(-2, 2, (11, 2)), RNG.uniform(-5, 5, (11, 2))]
        Q, R = np.repeat(RNG.uniform(0.1, 50, 2), 2), RNG.uniform(0, 50, 2) * RNG.integers(0, 2)
        H, g = condensed_qp(ARM, x, r, Q, R, discretization=method)
        H_ref, g_ref = dense_qp(ARM, x, r, Q, R, method)
        np.testing.assert_allclose(H, H_ref, rtol=0, atol=1e-12 * np.abs(H_ref).max())
        np.testing.assert_allclose(g, g_ref, rtol=0, atol=1e-12 * np.abs(g_ref).max())
        np.testing.assert_array_equal(H, H.T)
        assert np.linalg.eigvalsh(H).min() > 0


def test_unconstrained_mpc_is_finite_horizon_lqr():
    """With the bound out of reach, Eq 6 is a finite-horizon LQR solved by a Riccati recursion."""
    x0 = np.array([0.2, -0.3, 1.0, 0.5])
    for R in ([0.0, 0.0], [0.5, 2.0]):
        Q = np.array([30.0, 30.0, 0.5, 0.5])
        Ad, Bd = discretize(*lpv_matrices(ARM, x0), 0.01)
        P, gains = np.diag(Q), []
        for _ in range(10):
            K = np.linalg.solve(np.diag(R) + Bd.T @ P @ Bd, Bd.T @ P @ Ad)
            gains.append(K)
            P = np.diag(Q) + Ad.T @ P @ (Ad - Bd @ K)
        u_lqr = -gains[-1] @ x0
        u = CondensedMPC(Q, R, u_max=1e9).control(x0, np.zeros((11, 4)))[0]
        np.testing.assert_allclose(u, u_lqr, rtol=1e-9)


# -- the box-QP solver ----------------------------------------------------------------------
@settings(max_examples=60, deadline=None)
@given(st.integers(0, 2**32 - 1), st.integers(1, 24), st.floats(-1.0, 4.0), st.booleans())
def test_box_qp_satisfies_kkt_from_any_start(seed, n, log_scale, start_inside):
    rng = np.random.default_rng(seed)
    A = rng.normal(size=(n, n)) * rng.uniform(0.01, 1.0, n)
    H = A @ A.T + 1e-3 * np.eye(n)
    g = rng.normal(size=n) * 10 ** log_scale
    x0 = rng.uniform(-1, 1, n) if start_inside else rng.choice([-1.0, 1.0], n)
    x, iterations = solve_box_qp(H, g, 1.0, x0=x0)
    viol, feasible = kkt_violation(H, g, x, 1.0)
    assert feasible and viol < 1e-10 and iterations <= 200
    x_cold, _ = solve_box_qp(H, g, 1.0)
    np.testing.assert_allclose(x_cold, x, atol=1e-8)   # the minimiser is unique


def test_box_qp_iteration_cap_and_singular_hessian_raise():
    rng = np.random.default_rng(1)
    A = rng.normal(size=(20, 20))
    H, g = A @ A.T + np.eye(20), 1e4 * rng.normal(size=20)
    x, it = solve_box_qp(H, g, 1.0, x0=np.zeros(20))
    assert it > 2
    with pytest.raises(MPCSolverError, match="hit its iteration cap max_iter = 2"):
        solve_box_qp(H, g, 1.0, x0=np.zeros(20), max_iter=2)
    with pytest.raises(MPCSolverError, match="not positive definite"):
        solve_box_qp(np.diag([1.0, 0.0]), [1.0, 1.0], 1.0)
    with pytest.raises(ValueError, match="H must be"):
        solve_box_qp(np.eye(3), np.ones(2), 1.0)


def test_box_qp_rejects_a_non_symmetric_hessian_but_accepts_round_off():
    H = np.array([[2.0, 1.0], [0.0, 2.0]])
    with pytest.raises(ValueError, match=r"H must be symmetric: max \|H - H\^T\| <= 1e-10 max \|H\|"):
        solve_box_qp(H, [1.0, -1.0], 1.0)
    H_sym = np.array([[2.0, 0.5], [0.5, 2.0]])
    x, _ = solve_box_qp(H_sym + np.array([[0.0, 1e-12], [0.0, 0.0]]), [1.0, -1.0], 1.0)
    np.testing.assert_allclose(x, solve_box_qp(H_sym, [1.0, -1.0], 1.0)[0], atol=1e-10)


# -- agreement with the CVXPY reference -----------------------------------------------------
def test_first_moves_agree_with_cvxpy_on_240_random_problems():
    df = compare_engines(agreement_cases(240, seed=0, n_references=8))
    assert len(df) == 240
    # the case set covers what it must: R = 0, saturated and unconstrained, +-50 % model errors
    assert df.R_zero.sum() >= 50 and df.saturated.sum() >= 30 and (~df.saturated).sum() >= 100
    assert ((df.length_error.abs() == 0.5) & (df.mass_error.abs() == 0.5)).sum() >= 30
    assert df.rel_diff.max() < 1e-9, df.nlargest(3, "rel_diff")


@pytest.mark.parametrize("method", ["paper", "paper-pinv-Ad", "euler"])
def test_first_moves_agree_for_every_discretisation(method):
    df = compare_engines(agreement_cases(40, seed=1, n_references=2), discretization=method)
    assert df.rel_diff.max() < 1e-9, df.nlargest(3, "rel_diff")


@pytest.mark.parametrize("reference", [step(), fourier(**PAPER_FOURIER)], ids=["step", "fourier"])
def test_closed_loop_responses_agree_with_cvxpy(reference):
    Q = np.r_[TABLE1_SWAPPED[0][None], [[0.5, 0.5, 20.0, 20.0]]]
    R = np.array([[0.0, 0.0], [0.01, 0.02]])
    arms = [ARM.perturbed(mass_error=0.5), ARM.perturbed(length_error=-0.5)]
    ref = simulate(CvxpyMPC(Q, R, arm=arms), Plant(), reference, duration=0.6)
    fast = CondensedMPC(Q, R, arm=arms).simulate(Plant(), reference, duration=0.6)
    np.testing.assert_allclose(fast.x, ref.x, rtol=0, atol=1e-7)
    np.testing.assert_allclose(fast.u, ref.u, rtol=0, atol=1e-6 * 500)
    assert np.abs(fast.u).max() > 10.0                  # the loop does move the arm


# -- the closed loop ------------------------------------------------------------------------
def test_compiled_loop_is_identical_to_the_protocol_loop():
    Q, R = paper_weights([0.1, 50, 5.0], [50, 0.1, 5.0], [0, 0, 1e-3], [0, 1.0, 1e-3], reading="swapped")
    plant_arms = [ARM, ARM.perturbed(0.5, 0.5), ARM.perturbed(-0.5, -0.5)]
    for reference, warm, integrator in ((step((2.0, -1.0)), True, "dopri"), (fourier(**PAPER_FOURIER), True, "dopri"),
                                        (step(), False, "dopri"), (step(), True, "euler")):
        a = simulate(CondensedMPC(Q, R, warm_start=warm), Plant(plant_arms, integrator=integrator), reference,
                     duration=0.5, qd_bound=30.0)
        plant = Plant(plant_arms, integrator=integrator)
        b = CondensedMPC(Q, R, warm_start=warm).simulate(plant, reference, duration=0.5, qd_bound=30.0)
        for field in ("t", "x", "u", "r", "diverged", "diverged_at"):
            np.testing.assert_array_equal(getattr(a, field), getattr(b, field), err_msg=field)
        assert plant.n_substeps > 0


def test_noise_and_disturbance_run_through_the_reference_loop():
    from tsompc.disturbances import MeasurementNoise, StepTorque

    Q, R = paper_weights(0.101, 50.0, 1e-3, 1e-3, reading="swapped")
    for noise, load in ((MeasurementNoise(1e-3, seed=3), None), (None, StepTorque([5.0, -5.0], at=0.2)),
                        (MeasurementNoise(1e-3, seed=3), StepTorque(2.0))):
        a = simulate(CondensedMPC(Q, R), Plant(), step(), duration=0.4, noise=noise, disturbance=load)
        b = CondensedMPC(Q, R).simulate(Plant(), step(), duration=0.4, noise=noise, disturbance=load)
        for field in ("x", "u", "diverged", "diverged_at"):
            np.testing.assert_array_equal(getattr(a, field), getattr(b, field), err_msg=field)
    clean = CondensedMPC(Q, R).simulate(Plant(), step(), duration=0.4)
    assert np.abs(a.x - clean.x).max() > 1e-6            # the noisy, loaded run differs from the clean one


def test_divergence_rule_matches_the_protocol_loop():
    Q, R = paper_weights(0.101, 50.0, 0.0, 0.0, reading="swapped")
    a = simulate(CondensedMPC(Q, R), Plant(), step(), duration=0.5, qd_bound=10.0)
    b = CondensedMPC(Q, R).simulate(Plant(), step(), duration=0.5, qd_bound=10.0)
    assert a.diverged.tolist() == [True] and a.diverged_at.tolist() == [1]
    assert a.failed.tolist() == b.failed.tolist() == [False]
    for field in ("x", "u", "diverged", "diverged_at"):
        np.testing.assert_array_equal(getattr(a, field), getattr(b, field), err_msg=field)


def test_bound_holds_on_every_step():
    P = 12
    rng = np.random.default_rng(2)
    Q, R = paper_weights(rng.uniform(0.1, 50, P), rng.uniform(0.1, 50, P), np.zeros(P), np.zeros(P),
                         reading="swapped")
    for arm in (ARM, ARM.perturbed(0.5, 0.5)):          # the heavier model saturates again and again
        resp = CondensedMPC(Q, R, arm=arm, on_failure="nan").simulate(Plant(), step(), duration=1.0,
                                                                       x0=[0.0, 0.0, 60.0, -60.0])
        assert np.abs(resp.u).max() <= 500.0
        assert (np.abs(resp.u) == 500.0).sum() >= P    # the bound is reached, so the test can fail


def test_population_equals_one_at_a_time_and_warm_equals_cold():
    cases = agreement_cases(8, seed=4, n_references=1)[0]
    pop = CondensedMPC(cases["Q"], cases["R"], arm=cases["arms"])
    plans = pop.plan(cases["x"], cases["r"])
    for p in range(8):
        one = CondensedMPC(cases["Q"][p], cases["R"][p], arm=cases["arms"][p])
        np.testing.assert_array_equal(one.plan(cases["x"][p], cases["r"])[0], plans[p])
    warm = CondensedMPC(cases["Q"], cases["R"], arm=cases["arms"])
    warm.control(cases["x"][::-1], cases["r"])        # leaves unrelated plans as warm starts
    np.testing.assert_allclose(warm.control(cases["x"], cases["r"]), plans[:, 0], rtol=0, atol=1e-9)


def test_iteration_cap_raises_or_marks_the_loop_failed():
    Q, R = TABLE1_SWAPPED
    x = np.array([0.0, 0.0, -100.0, 40.0])             # needs several active-set iterations
    one = CondensedMPC(Q, R)
    one.control(x, SETPOINT)
    assert one.n_iterations > 1
    with pytest.raises(MPCSolverError, match="iteration cap max_iter = 1"):
        CondensedMPC(Q, R, max_iter=1).control(x, SETPOINT)
    u = CondensedMPC(Q, R, max_iter=1, on_failure="nan").control(x, SETPOINT)
    assert np.isnan(u).all()
    with pytest.raises(MPCSolverError, match="iteration cap"):
        CondensedMPC(Q, R, max_iter=1).simulate(Plant(), step(), duration=0.1, x0=x)
    a = CondensedMPC(Q, R, max_iter=1, on_failure="nan").simulate(Plant(), step(), duration=0.1, x0=x)
    b = simulate(CondensedMPC(Q, R, max_iter=1, on_failure="nan"), Plant(), step(), duration=0.1, x0=x)
    assert a.failed.tolist() == b.failed.tolist() == [True]
    assert a.failed_at.tolist() == b.failed_at.tolist() == [1]
    assert a.diverged.tolist() == b.diverged.tolist() == [False] and a.diverged_at.tolist() == [-1]
    np.testing.assert_array_equal(a.x, b.x)
    np.testing.assert_array_equal(a.u, b.u)


def test_runaway_state_fails_loudly_not_silently():
    """At joint rates of hundreds of rad/s (a loop already running away) the frozen LPV model
    predicts growth like exp(Hp Ts |D^-1 C|): the Hessian overflows and no move is returned."""
    x = np.array([0.0, 1.0, 0.0, -640.0])
    r = np.tile([3.0, -3.0, 0.0, 0.0], (11, 1))
    with pytest.raises(MPCSolverError, match="not positive definite"):
        CondensedMPC([16.0, 16.0, 0.8, 0.8], [0, 0]).control(x, r)
    assert np.isnan(CondensedMPC([16.0, 16.0, 0.8, 0.8], [0, 0], on_failure="nan").control(x, r)).all()
    with pytest.raises(MPCSolverError, match=r"broke down numerically \(overflow\)"):
        CvxpyMPC([16.0, 16.0, 0.8, 0.8], [0, 0]).control(x, r)   # the reference fails there too


def test_the_compiled_loop_refuses_too_many_samples_before_allocating():
    with pytest.raises(ValueError, match="duration / Ts gives 100000001 samples"):
        CondensedMPC([1.0] * 4, [0, 0]).simulate(Plant(), step(), duration=1e6)


# -- bad input ------------------------------------------------------------------------------
@pytest.mark.parametrize("kwargs, message", [
    (dict(Q=[1, 1, -1, 1], R=[0, 0]), "Q .*must be > 0"),
    (dict(Q=[1, 1, 1, 0], R=[0, 0]), "Q .*must be > 0"),
    (dict(Q=[1, 1, 1, 1], R=[-1, 0]), "R .*must be >= 0"),
    (dict(Q=[1, 1, 1, 1], R=[0, 0], horizon=0), "horizon must be an integer >= 1"),
    (dict(Q=[1, 1, 1, 1], R=[0, 0], max_iter=0), "max_iter must be an integer >= 1"),
    (dict(Q=[1, 1, 1, 1], R=[0, 0], on_failure="ignore"), "on_failure must be 'raise' or 'nan'"),
    (dict(Q=[1, 1, 1, 1], R=[0, 0], discretization="bilinear"), "discretization must be one of"),
])
def test_bad_design(kwargs, message):
    with pytest.raises(ValueError, match=message):
        CondensedMPC(**kwargs)


def test_bad_state_reference_and_plant():
    mpc = CondensedMPC([1, 1, 1, 1], [0, 0])
    with pytest.raises(ValueError, match="x must be finite"):
        mpc.control([np.inf, 0, 0, 0], SETPOINT)
    bad = SETPOINT.copy()
    bad[3, 2] = np.nan
    with pytest.raises(ValueError, match="r must be finite"):
        mpc.control(np.zeros(4), bad)
    with pytest.raises(ValueError, match=r"r has the wrong shape"):
        mpc.control(np.zeros(4), SETPOINT[:, :2])
    with pytest.raises(ValueError, match="plant holds 2 arms but the controller drives 1 loops"):
        mpc.simulate(Plant([ARM, ARM]), step())
    with pytest.raises(ValueError, match="plant.Ts = 0.02 differs"):
        mpc.simulate(Plant(Ts=0.02), step())
    with pytest.raises(ValueError, match="duration must be at least one sample"):
        mpc.simulate(Plant(), step(), duration=0.001)
    with pytest.raises(ValueError, match="x0 must be finite"):
        mpc.simulate(Plant(), step(), x0=[0, 0, np.nan, 0])
    with pytest.raises(ValueError, match="r must hold at least 2 rows"):
        condensed_qp(ARM, np.zeros(4), SETPOINT[:1], [1, 1, 1, 1], [0, 0])


def test_the_box_qp_solver_agrees_with_daqp():
    """Oracle: DAQP (an independent dual active-set QP solver) on random strictly convex box QPs, well
    and badly conditioned, with none, some or all bounds active, and on condensed MPC problems."""
    import daqp

    rng = np.random.default_rng(11)
    cases = []
    for n, cond, spread in ((2, 1e1, 0.1), (8, 1e3, 1.0), (20, 1e6, 10.0), (20, 1e2, 100.0), (40, 1e4, 3.0)):
        for _ in range(15):
            Qm, _ = np.linalg.qr(rng.standard_normal((n, n)))
            H = (Qm * np.logspace(0, np.log10(cond), n)) @ Qm.T
            cases.append((0.5 * (H + H.T), spread * rng.standard_normal(n), 1.0))
    arm = TwoLinkArm()
    for x, r in ((np.array([0.3, -0.2, 1.0, -2.0]), np.array([1.0, 1.0, 0.0, 0.0])),
                 (np.zeros(4), np.array([2.0, -1.5, 0.0, 0.0]))):
        H, g = condensed_qp(arm, x, np.tile(r, (11, 1)), [0.1, 0.1, 50.0, 50.0], [1e-4, 1e-4])
        cases.append((0.5 * (H + H.T), g, 500.0))
    active_seen = 0
    for H, g, u_max in cases:
        n = g.size
        x, _ = solve_box_qp(H, g, u_max)
        ref, _, exitflag, _ = daqp.solve(H, g, np.zeros((0, n)), np.full(n, u_max), np.full(n, -u_max),
                                         np.zeros(n, dtype=np.int32), primal_tol=1e-12)
        assert exitflag == 1
        def cost(v):
            return 0.5 * v @ H @ v + g @ v
        # the same minimiser: equal costs to round-off, points within the problem's conditioning
        assert cost(x) <= cost(ref) + 1e-9 * max(1.0, abs(cost(ref)))
        np.testing.assert_allclose(x, ref, atol=1e-6 * u_max, rtol=0)
        active_seen += int(np.any(np.isclose(np.abs(x), u_max)))
    assert active_seen >= len(cases) // 2


# --------------------------------------------------------------------------------------
# the prediction step: a horizon of Hp moves held m samples each
# --------------------------------------------------------------------------------------

@pytest.mark.parametrize("m", [2, 5])
def test_a_prediction_step_is_the_mpc_of_the_coarser_sample_on_the_subsampled_reference(m):
    Q, R = np.array([1.0, 1.0, 1e-2, 1e-2]), np.array([1e-4, 1e-4])
    fine = CondensedMPC(Q, R, u_max=5.0, prediction_step=m)
    coarse = CondensedMPC(Q, R, u_max=5.0, Ts=0.01 * m)
    r, _ = fourier(**PAPER_FOURIER).sample(0.01, 10 * m + 1)
    x = np.array([[0.1, -0.2, 0.3, 0.1]])
    np.testing.assert_array_equal(fine.plan(x, r), coarse.plan(x, r[::m]))
    assert fine.preview == 10 * m
    Ad, _ = fine.model(x)
    np.testing.assert_array_equal(Ad, coarse.model(x)[0])


@pytest.mark.parametrize("integrator", ["euler", "dopri"])
def test_the_compiled_loop_with_a_prediction_step_is_the_reference_loop(integrator):
    Q = np.array([[1.0, 1.0, 1e-2, 1e-2], [1.0, 1.0, 1e-3, 1e-3]])
    mpc = CondensedMPC(Q, np.full((2, 2), 1e-6), u_max=2.0, discretization="euler", on_failure="nan", prediction_step=3)
    a = mpc.simulate(Plant(integrator=integrator), step(), 1.0)
    b = simulate(mpc, Plant(integrator=integrator), step(), 1.0)
    np.testing.assert_array_equal(a.x, b.x)
    np.testing.assert_array_equal(a.u, b.u)
    assert np.abs(a.u).max() <= 2.0


@pytest.mark.parametrize("bad", [0, 1001, 2.5, "2"])
def test_a_bad_prediction_step_is_named(bad):
    with pytest.raises(ValueError, match="prediction_step"):
        CondensedMPC(np.ones(4), np.zeros(2), prediction_step=bad)
