"""Tests of tsompc.qp: the soft-constrained QP solver (exact l1 penalty) against DAQP and CVXPY,
its warm start, its statuses and its input checks (the box solver: tests/test_condensed.py)."""

import numpy as np
import pytest

from tsompc.qp import MAXITER, NOT_PD, OK, solve_box_qp, solve_soft_qp


def _problem(rng, n, m, cond):
    Qm, _ = np.linalg.qr(rng.standard_normal((n, n)))
    H = (Qm * np.logspace(0, np.log10(cond), n)) @ Qm.T
    H = 0.5 * (H + H.T)
    g = rng.standard_normal(n) * rng.uniform(0.1, 10.0)
    A = rng.standard_normal((m, n))
    b = rng.uniform(-0.5, 2.0, m)
    return H, g, -np.ones(n), np.ones(n), A, b


def _daqp_hard(H, g, lo, hi, A, b):
    import daqp

    n, m = g.size, b.size
    x, _, exitflag, info = daqp.solve(H, g, A, np.r_[hi, b], np.r_[lo, np.full(m, -1e30)],
                                      np.zeros(n + m, np.int32), primal_tol=1e-12)
    return x, exitflag, np.asarray(info["lam"])[n:]


def _cvxpy_soft(H, g, lo, hi, A, b, rho):
    import cvxpy as cp

    x = cp.Variable(g.size)
    prob = cp.Problem(cp.Minimize(0.5 * cp.quad_form(x, cp.psd_wrap(H)) + g @ x + rho * cp.sum(cp.pos(A @ x - b))),
                      [lo <= x, x <= hi])
    prob.solve(solver=cp.CLARABEL, tol_gap_abs=1e-12, tol_gap_rel=1e-12, tol_feas=1e-12)
    assert prob.status == cp.OPTIMAL
    return x.value


def test_the_soft_problem_is_the_hard_one_when_the_penalty_exceeds_the_multipliers():
    """The exact-penalty property, against DAQP on the hard problem (A x <= b and the box): where the
    hard problem is feasible and rho exceeds its multipliers, the soft minimiser is the hard one and no
    row is violated; where it is infeasible (DAQP says so), the soft problem is still solved, with
    violated rows reported (oracle: CVXPY/Clarabel on the soft problem)."""
    rng = np.random.default_rng(3)
    rho, seen = 1e4, {"exact": 0, "active rows": 0, "infeasible": 0}
    for _ in range(150):
        n, m = int(rng.integers(2, 25)), int(rng.integers(1, 40))
        H, g, lo, hi, A, b = _problem(rng, n, m, 10.0 ** rng.uniform(0, 4))
        res = solve_soft_qp(H, g, lo, hi, A, b, rho)
        assert res.ok, res
        assert np.all(res.x >= lo) and np.all(res.x <= hi)
        assert np.all(res.lam >= -1e-9) and np.all(res.lam <= rho * (1 + 1e-9))
        ref, exitflag, lam = _daqp_hard(H, g, lo, hi, A, b)
        if exitflag == 1:
            assert np.abs(lam).max() < rho
            np.testing.assert_allclose(res.x, ref, atol=1e-7, rtol=0)
            assert res.saturated.size == 0
            seen["exact"] += 1
            seen["active rows"] += int(np.sum(np.abs(lam) > 0))
        else:
            assert exitflag == -1                      # DAQP: primal infeasible
            assert res.saturated.size > 0              # some row must be violated
            np.testing.assert_allclose(res.x, _cvxpy_soft(H, g, lo, hi, A, b, rho), atol=1e-6, rtol=0)
            seen["infeasible"] += 1
    assert seen["exact"] >= 80 and seen["active rows"] >= 200 and seen["infeasible"] >= 10, seen


def test_below_the_multipliers_the_penalty_is_not_exact():
    """The other direction: with rho below the hard problem's largest multiplier the soft minimiser
    violates that row, and it is the minimiser of the soft problem (CVXPY), not the hard one (DAQP)."""
    rng = np.random.default_rng(8)
    checked = 0
    for _ in range(60):
        H, g, lo, hi, A, b = _problem(rng, 10, 12, 1e2)
        g *= 5.0
        ref, exitflag, lam = _daqp_hard(H, g, lo, hi, A, b)
        if exitflag != 1 or np.abs(lam).max() < 1e-3:
            continue
        rho = 0.5 * np.abs(lam).max()
        res = solve_soft_qp(H, g, lo, hi, A, b, rho)
        assert res.ok and res.saturated.size > 0
        assert np.abs(res.x - ref).max() > 1e-6
        np.testing.assert_allclose(res.x, _cvxpy_soft(H, g, lo, hi, A, b, rho), atol=1e-6, rtol=0)
        checked += 1
        if checked == 10:
            break
    assert checked == 10


def test_a_warm_start_at_the_solution_proves_it_in_one_iteration():
    rng = np.random.default_rng(4)
    for _ in range(20):
        H, g, lo, hi, A, b = _problem(rng, 15, 20, 1e3)
        res = solve_soft_qp(H, g, lo, hi, A, b, 1e4)
        warm = solve_soft_qp(H, g, lo, hi, A, b, 1e4, x0=res.x, active=np.flatnonzero(res.row_state == 1))
        assert warm.ok and warm.iterations == 1
        np.testing.assert_allclose(warm.x, res.x, atol=1e-9, rtol=0)
        # a wrong guess of the working set costs iterations, not the answer
        wrong = solve_soft_qp(H, g, lo, hi, A, b, 1e4, x0=-res.x, active=np.arange(3))
        assert wrong.ok
        np.testing.assert_allclose(wrong.x, res.x, atol=1e-8, rtol=0)


def _kernels(H, g, lo, hi, A, b, rho, guess=None, rows=None, bounds=None):
    """soft_start then soft_qp through the compiled kernels: ``(start code, x, bound states, row states,
    iterations)``; ``rows`` (m,) the guessed active rows, ``bounds`` (n,) the guessed bounds (+-1)."""
    from tsompc import qp

    n, m = g.size, b.size
    ws, AT = qp.soft_workspace(n, m), np.ascontiguousarray(A.T)
    x, lam, rhov = np.empty(n), np.empty(m), np.full(m, float(rho))
    state = np.zeros(n, np.int8) if bounds is None else bounds.astype(np.int8)
    cst = np.zeros(m, np.int8) if rows is None else rows.astype(np.int8)
    has = guess is not None
    code = qp.soft_start(H, g, lo, hi, AT, b, rhov, np.zeros(n) if guess is None else guess, has, x, state, cst, ws,
                         bounds is not None)
    status, it = qp.soft_qp(H, g, lo, hi, AT, b, rhov, x, state, cst, 200, ws, lam)
    assert status == OK
    return code, x, state.copy(), cst.copy(), it


def test_the_warm_start_grows_a_guess_by_the_rows_its_minimiser_violates():
    """A closed loop's shifted working set lacks the rows that come to bind within the horizon: the warm start
    adds the rows the guessed subproblem's minimiser violates and solves it again, so that a guess missing
    some of the solution's rows mostly starts from the grown set's minimiser (start code 2: without the growth every
    such start would have violated rows, code 1; measured 37 of 40), and always ends at the solution."""
    rng = np.random.default_rng(21)
    tried = grown = 0
    for _ in range(40):
        H, g, lo, hi, A, b = _problem(rng, 12, 16, 1e2)
        lo, hi = 10 * lo, 10 * hi                    # a box that does not bind, so that rows decide the start
        code, x, state, rows, _ = _kernels(H, g, lo, hi, A, b, 1e4)
        active = np.flatnonzero(rows == 1)
        if active.size < 3 or np.any(state != 0) or np.any(rows == 2):
            continue
        tried += 1
        guess = (rows == 1).astype(np.int8)
        guess[active[: active.size // 2]] = 0        # half the solution's rows left out of the guess
        code2, x2, _, rows2, _ = _kernels(H, g, lo, hi, A, b, 1e4, guess=x, rows=guess)
        grown += code2 == 2
        np.testing.assert_array_equal(rows2 == 1, rows == 1)
        np.testing.assert_allclose(x2, x, atol=1e-9, rtol=0)
    assert tried >= 30 and grown >= 0.8 * tried


def test_the_warm_start_takes_the_guessed_bounds_not_every_variable_on_a_bound():
    """With ``guess_bounds`` the bounds of the start are the guessed ones (a closed loop's previous working set):
    a guess point that puts free variables on a bound does not add them to the working set."""
    rng = np.random.default_rng(22)
    tried = 0
    for _ in range(40):
        H, g, lo, hi, A, b = _problem(rng, 12, 8, 1e2)
        code, x, state, rows, _ = _kernels(H, g, lo, hi, A, b, 1e4)
        free = np.flatnonzero(state == 0)
        if not np.any(rows == 1) or np.any(rows == 2) or free.size < 2:
            continue
        tried += 1
        point = x.copy()
        point[free[:2]] = hi[free[:2]]               # free variables of the solution put on a bound by the guess
        code2, x2, state2, _, it2 = _kernels(H, g, lo, hi, A, b, 1e4, guess=point, rows=(rows == 1), bounds=state)
        assert code2 == 2 and it2 == 1
        np.testing.assert_array_equal(state2, state)
        np.testing.assert_allclose(x2, x, atol=1e-9, rtol=0)
    assert tried >= 10


def test_statuses_are_reported_as_what_they_are():
    rng = np.random.default_rng(5)
    H, g, lo, hi, A, b = _problem(rng, 20, 30, 1e3)
    g *= 20.0
    full = solve_soft_qp(H, g, lo, hi, A, b, 1e4)
    assert full.ok and full.iterations > 2
    capped = solve_soft_qp(H, g, lo, hi, A, b, 1e4, max_iter=1)
    assert capped.status == MAXITER and not capped.ok and "iteration cap" in repr(capped)
    singular = solve_soft_qp(np.diag([1.0, 0.0]), [1.0, 1.0], -1.0, 1.0, [[1.0, 1.0]], [0.5], 10.0)
    assert singular.status == NOT_PD
    x, it, status = solve_box_qp(H, g, lo, hi, max_iter=1)
    assert status in (OK, MAXITER)
    x, it, status = solve_box_qp(np.diag([1.0, 0.0]), [1.0, 1.0], -1.0, 1.0)
    assert status == NOT_PD


@pytest.mark.parametrize("kwargs,message", [
    ({"rho": 0.0}, "rho must be > 0"),
    ({"rho": -1.0}, "rho must be > 0"),
    ({"b": [1.0, 2.0]}, r"b must have shape \(1,\)"),
    ({"A": [[1.0, 1.0, 1.0]]}, r"A must have shape \(m, 2\)"),
    ({"lo": 2.0}, "lo must lie below hi"),
    ({"H": [[1.0, 0.5], [0.0, 1.0]]}, "H must be symmetric"),
    ({"g": [np.nan, 1.0]}, "g must be finite"),
    ({"max_iter": 0}, "max_iter"),
])
def test_bad_input_names_the_parameter(kwargs, message):
    args = {"H": np.eye(2), "g": [1.0, -1.0], "lo": -1.0, "hi": 1.0, "A": [[1.0, 1.0]], "b": [0.5], "rho": 10.0}
    args.update(kwargs)
    with pytest.raises(ValueError, match=message):
        solve_soft_qp(**args)



def _right_looking(H, idx, nf):
    """The textbook right-looking upper Cholesky in plain Python: the order of operations ``factor`` keeps."""
    W = np.zeros((nf, nf))
    for a in range(nf):
        for b in range(a, nf):
            W[a, b] = H[idx[a], idx[b]]
    for k in range(nf):
        W[k, k] = np.sqrt(W[k, k])
        inv = 1.0 / W[k, k]
        for j in range(k + 1, nf):
            W[k, j] *= inv
        for i in range(k + 1, nf):
            for j in range(i, nf):
                W[i, j] -= W[k, i] * W[k, j]
    return W


@pytest.mark.parametrize("nf", [1, 3, 4, 5, 9, 31])
def test_the_factor_is_the_right_looking_cholesky_to_the_last_bit(nf):
    """The compiled factor takes the rows' updates four at a time, row by row: every entry must see the
    textbook order of operations (so that the engines' closed loops, and the committed studies, are unchanged)."""
    from tsompc.qp import factor

    rng = np.random.default_rng(nf)
    M = rng.normal(size=(40, 40))
    H = M @ M.T + 1e-3 * np.eye(40)
    idx = rng.permutation(40)[:nf].astype(np.int64)
    W = np.full((40, 40), np.nan)
    assert factor(H, idx, nf, W)
    U = np.triu(W[:nf, :nf])
    np.testing.assert_array_equal(U, _right_looking(H, idx, nf))
    np.testing.assert_allclose(U.T @ U, H[np.ix_(idx, idx)], rtol=1e-10, atol=1e-10 * np.abs(H).max())
    H[idx[-1], idx[-1]] = -1.0                       # not positive definite: reported
    assert not factor(H, idx, nf, W)
