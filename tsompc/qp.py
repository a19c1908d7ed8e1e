"""The compiled QP solvers of the MPC engines: bounds, and bounds with soft linear inequalities.

    x, it = solve_box_qp(H, g, lo, hi)                            # min 1/2 x'Hx + g'x, lo <= x <= hi
    res = solve_soft_qp(H, g, lo, hi, A, b, rho)                  # ... + sum_k rho_k max(0, A_k x - b_k)

Both engines, the two-link arm's (:mod:`tsompc.condensed`) and the n-joint robots'
(:mod:`tsompc.robots.mpc`), call these kernels from their compiled loops: there is one box-QP
solver and one solver with linear inequalities in the package.

Box QP (:func:`box_qp`).  A primal active-set method for bound constraints (Nocedal & Wright,
*Numerical Optimization*, 2nd ed., Algorithm 16.3), exact up to rounding: each iteration solves the
equality-constrained subproblem on the free variables by Cholesky.  It starts from a feasible point
(:func:`start_from`: the previous plan shifted by one sample in a closed loop, else the clipped
unconstrained minimiser) whose working set is every variable at a bound, and keeps the working set
equal to the set of variables at bounds.  Every step therefore has positive length and strictly
lowers the strictly convex objective, so no working set is visited twice: the method terminates
after finitely many iterations at the unique minimiser.  It stops when every multiplier of a bound
has the right sign (``>= -1e-11`` relative); an iteration cap reports status 1 instead of returning
a point that has not been proved optimal.

Soft linear inequalities (:func:`soft_qp`).  The state constraints of an MPC (joint rates and
angles over the horizon, linear in the condensed torques) are softened by an exact (l1) penalty:

.. math::

    \\min_x \\; \\tfrac12 x^\\top H x + g^\\top x + \\sum_k \\rho_k \\max(0, a_k^\\top x - b_k)
    \\quad\\text{s.t.}\\quad lo \\le x \\le hi,

which is the QP with slacks ``s_k >= 0``, ``a_k^T x - b_k <= s_k`` and cost ``rho^T s`` with the
slacks eliminated.  **Exactness.**  The multiplier ``nu_k`` of a softened row lies in
``[0, rho_k]`` at every solution of the soft problem; conversely, if the hard problem
(``A x <= b`` and the box) is feasible and ``rho_k`` exceeds its multiplier ``lambda_k^*`` for every
``k`` (the l1 exact-penalty theorem, Nocedal & Wright Theorem 17.3; here the problem is a strictly
convex QP, so the minimiser is unique), the soft minimiser *is* the hard one, with every slack zero.
Where the hard problem is infeasible (the model is frozen over the horizon, so a state already past
a limit cannot be brought back within it at once), the soft one still has its unique minimiser.
The solver returns the multipliers, and :func:`solve_soft_qp` reports ``saturated``: the rows at
their penalty ``rho_k`` (violated at the solution) -- either the hard problem is infeasible or
``rho`` was too small for it; ``tests/test_qp.py`` checks both directions against DAQP on the hard
problem.

The method is a primal active-set method for the soft problem, in the range space of ``H``: the
bounds are constraints like the rows (``x_i <= hi_i`` with normal ``e_i``, ``-x_i <= -lo_i`` with
``-e_i``).  Each softened row is in one of three states: satisfied (``a_k^T x < b_k``; no term),
*active* (in the working set, ``a_k^T x = b_k``, multiplier to be found) or violated
(``a_k^T x > b_k``; its term ``rho_k a_k`` joins the gradient ``c``).  ``H = U^T U`` is factored once
per problem; every constraint of the working set has its vector ``v = U^-T c_j``, and the Schur
complement ``S = V_W V_W^T`` its Cholesky factor, which gains a column when a constraint joins and
loses one (Givens rotations) when one leaves, so that an iteration costs ``O(n^2)``, not a
refactorisation.  The subproblem's multipliers solve ``S nu = V_W t0 - d_W`` and its minimiser is
``U^-1 (t0 - V_W^T nu)``, ``t0 = U^-T (-c)`` (updated by ``rho_k v_k`` when a row changes between
violated and not).  An iteration steps towards that minimiser until a free variable meets a bound or a
row not in the working set changes sign (a breakpoint of the piecewise-quadratic objective; it joins
the working set) and, at a minimiser of the subproblem, releases the bound whose multiplier is
negative or the row whose multiplier lies outside ``[0, rho_k]`` (below: it becomes satisfied; above:
violated).  A blocking constraint is linearly independent of the working set (the step keeps the
working set's constraints and changes the blocking one), so ``S`` stays positive definite (a new
pivot below ``1e-12`` of its diagonal entry is reported as dependence); every step of positive length
strictly lowers the objective.  The start is the clipped unconstrained minimiser, or a warm start: a
guessed working set (the previous solve's rows and bounds, shifted one sample), grown over a few
rounds by the rows its subproblem's minimiser violates and then by the bounds that minimiser crosses,
whose last minimiser is used when it lies in the box and the working set is independent, else the
clipped guess with bounds only (:func:`soft_start`; growing the rows first took the closed loops of
``benchmarks/robots_step.py`` from 2.7 to 1.5 iterations a solve on the UR5-6 and from 5.2 to 2.2 on
the Panda).
(Until issue 22 the subproblem was solved on the free variables, refactoring ``H_FF`` at every change
of the bounds and rebuilding ``S``; on the Panda's QPs, whose working sets hold some 60 rows, that cost
2.8 times as much per closed-loop step, along the same iterates.)

Statuses: 0 optimal, 1 iteration cap, 2 Hessian not positive definite (the box solver: on the free variables),
3 working set not linearly independent to working precision (a degenerate problem the method did
not resolve; reported, never returned as optimal).
"""

from __future__ import annotations

import numba
import numpy as np

from ._validation import finite_array, kernel_rows, positive_int, positive_scalar

__all__ = ["box_qp", "start_from", "soft_qp", "solve_box_qp", "solve_soft_qp", "SoftQPResult", "STATUS",
           "OK", "MAXITER", "NOT_PD", "DEPENDENT"]

OK, MAXITER, NOT_PD, DEPENDENT = 0, 1, 2, 3
#: Names of the solver statuses.
STATUS = {OK: "optimal", MAXITER: "iteration cap", NOT_PD: "Hessian not positive definite",
          DEPENDENT: "working set linearly dependent"}
_PIVOT_TOL = 1e-13       # Cholesky pivot relative to its diagonal entry
_LAMBDA_TOL = 1e-11      # multiplier sign test, relative to |g| + |H| max|bound|
# ... of the soft solver and of the robots' box QPs: 1e-11 let a bound with multiplier -6e-7 stand on the UR5-6
# with plausible inertias, whose Hessian has eigenvalues of 1e-8 (R): releasing it moves a torque by 15 N m
# and lowers the cost by 2.6e-5 relative (benchmarks/robots_step.py, tests/test_robots_mpc_limits.py); the
# rounding of the gradient is about 1e-16 x |H| max|bound| x sqrt(n), a hundred times below this.  The
# two-link engine keeps 1e-11 (its committed results are bit-identical with it; its QPs are well conditioned)
TIGHT_LAMBDA_TOL = 1e-14
_SCHUR_TOL = 1e-12       # Schur-complement pivot relative to its diagonal entry
_STEP_TOL = 1e-13        # a row blocks a step only if |a_k^T p| > this x nf x max|a_k| x max|p|
_ZERO_STEP = 1e-13       # a step with max|p| below this x max|bound| is rounding: no line search
_START_ROUNDS = 4        # rounds of the warm start's subproblem (soft_start)
_FEAS_TOL = 1e-10        # a row is violated when A_k x - b_k > this x (1 + |b_k|)
_DRIFT_FACTOR = 1e3      # ... nor if |a_k^T p| <= this x the step's largest change of a working-set row
_MAX_ITER = 200
# states of a softened row
_SATISFIED, _ACTIVE, _VIOLATED = 0, 1, 2


# --------------------------------------------------------------------------------------
# Cholesky of a principal submatrix
@numba.njit(cache=True)
def factor(H, idx, nf, W):
    """Upper Cholesky factor ``U`` (``U^T U = H[idx, idx]``, first ``nf`` entries of ``idx``) in ``W``;
    False if a pivot falls below ``1e-13`` of its diagonal entry (not positive definite).

    Built row by row: row ``i`` takes the updates of the finished rows ``k < i`` in the order of ``k``
    (four at a time, so that each entry is loaded and stored once per four), then is scaled by its pivot;
    every entry sees the same operations in the same order as in the right-looking factorisation, and the
    inner loops run over contiguous memory.  Only the upper triangle of ``H`` is read."""
    for a in range(nf):
        ia = idx[a]
        for b in range(a, nf):
            W[a, b] = H[ia, idx[b]]
    for i in range(nf):
        wi = W[i, i:nf]                       # slices from index 0: the loops vectorize (measured 1.5x)
        L = nf - i
        k = 0
        while k + 4 <= i:
            f0, f1, f2, f3 = W[k, i], W[k + 1, i], W[k + 2, i], W[k + 3, i]
            r0, r1, r2, r3 = W[k, i:nf], W[k + 1, i:nf], W[k + 2, i:nf], W[k + 3, i:nf]
            for j in range(L):
                wi[j] = (((wi[j] - f0 * r0[j]) - f1 * r1[j]) - f2 * r2[j]) - f3 * r3[j]
            k += 4
        while k < i:
            f = W[k, i]
            rk = W[k, i:nf]
            for j in range(L):
                wi[j] -= f * rk[j]
            k += 1
        d = wi[0]
        if not d > _PIVOT_TOL * H[idx[i], idx[i]]:
            return False
        d = np.sqrt(d)
        wi[0] = d
        inv = 1.0 / d
        for j in range(1, L):
            wi[j] *= inv
    return True


@numba.njit(cache=True)
def _forward(U, c, v, start, nr):
    """``v = U^-T c`` on the first ``nr`` entries of the upper factor ``U``, ``c`` zero before ``start``
    (right-looking: the inner loop runs along a row of ``U``); ``v`` may be ``c``."""
    for a in range(start):
        v[a] = 0.0
    for a in range(start, nr):
        v[a] = c[a]
    for k in range(start, nr):
        v[k] /= U[k, k]
        t = v[k]
        uk = U[k, k + 1:nr]                   # slices from index 0: the loop vectorizes
        vk = v[k + 1:nr]
        for j in range(nr - k - 1):
            vk[j] -= uk[j] * t


@numba.njit(cache=True)
def _backward(U, t, x, nr):
    """``x = U^-1 t`` on the first ``nr`` entries; ``x`` may be ``t``."""
    for a in range(nr - 1, -1, -1):
        ua = U[a]
        s = t[a]
        for j in range(a + 1, nr):
            s -= ua[j] * x[j]
        x[a] = s / ua[a]


@numba.njit(cache=True)
def factor_solve(W, nf, rhs, y):
    """``y = (U^T U)^-1 rhs`` with the factor ``U`` of :func:`factor` (first ``nf`` entries)."""
    _forward(W, rhs, y, 0, nf)                # U^T z = rhs
    _backward(W, y, y, nf)                    # U y = z


@numba.njit(cache=True)
def chol_solve(H, idx, nf, rhs, W, y):
    """Solve ``H[idx, idx] y = rhs`` (first ``nf`` entries) by Cholesky; False if not PD."""
    if not factor(H, idx, nf, W):
        return False
    factor_solve(W, nf, rhs, y)
    return True


# --------------------------------------------------------------------------------------
# bounds only
@numba.njit(cache=True)
def clip_start(x, lo, hi, state):
    """Clip ``x`` into ``[lo, hi]`` and set ``state`` (-1 / +1 at the lower / upper bound, 0 inside);
    True if a component was at or beyond a bound."""
    clipped = False
    for i in range(x.shape[0]):
        if x[i] >= hi[i]:
            x[i] = hi[i]
            state[i] = 1
            clipped = True
        elif x[i] <= lo[i]:
            x[i] = lo[i]
            state[i] = -1
            clipped = True
        else:
            state[i] = 0
    return clipped


@numba.njit(cache=True)
def start_from(H, g, lo, hi, guess, has_guess, x, state, idx, rhs, L, y):
    """Feasible start of :func:`box_qp`: the clipped ``guess`` or, without one, the clipped
    unconstrained minimiser.  Returns 0 if ``H`` is not positive definite, 2 if the unconstrained
    minimiser is feasible (it is then the solution: no bound is active), else 1."""
    n = g.shape[0]
    if has_guess:
        for i in range(n):
            x[i] = guess[i]
    else:
        for i in range(n):
            idx[i] = i
            rhs[i] = -g[i]
        if not chol_solve(H, idx, n, rhs, L, y):
            return 0
        for i in range(n):
            x[i] = y[i]
    clipped = clip_start(x, lo, hi, state)
    return 1 if (has_guess or clipped) else 2


@numba.njit(cache=True)
def box_qp(H, g, lo, hi, x, state, max_iter, idx, rhs, L, y, bidx, lam_rel=_LAMBDA_TOL):
    """Primal active-set method for ``min 1/2 x'Hx + g'x`` s.t. ``lo <= x <= hi`` (module docstring).

    On entry ``x`` is feasible and ``state[i]`` is -1 / +1 where ``x[i]`` is at its lower / upper
    bound and 0 elsewhere; on exit ``x`` is the minimiser.  ``idx``, ``bidx`` (int), ``rhs``, ``y``
    (n,) and ``L`` (n, n) are work arrays; ``lam_rel`` the multiplier sign test's tolerance relative to
    ``|g| + |H| max|bound|`` (default 1e-11, the two-link engine's; the robots' engine passes
    :data:`TIGHT_LAMBDA_TOL`).  Returns ``(status, iterations)``.
    """
    n = g.shape[0]
    hmax = 0.0
    gmax = 0.0
    bmax = 0.0
    for i in range(n):
        hmax = max(hmax, abs(H[i, i]))
        gmax = max(gmax, abs(g[i]))
        bmax = max(bmax, abs(lo[i]), abs(hi[i]))
    lam_tol = lam_rel * (gmax + hmax * bmax)
    for it in range(max_iter):
        nf = 0
        nb = 0
        for i in range(n):
            if state[i] == 0:
                idx[nf] = i
                nf += 1
            else:
                bidx[nb] = i
                nb += 1
        if nf > 0:
            for a in range(nf):
                i = idx[a]
                s = g[i]
                for b in range(nb):
                    s += H[i, bidx[b]] * x[bidx[b]]
                rhs[a] = -s
            if not chol_solve(H, idx, nf, rhs, L, y):
                return NOT_PD, it + 1
            alpha = 1.0
            block = -1
            side = 0
            for a in range(nf):
                i = idx[a]
                p = y[a] - x[i]
                if p > 0.0:
                    t = (hi[i] - x[i]) / p
                elif p < 0.0:
                    t = (lo[i] - x[i]) / p
                else:
                    continue
                if t < alpha:
                    alpha = t
                    block = a
                    side = 1 if p > 0.0 else -1
            if block >= 0:
                # partial step to the first bound met; it (and any tie) joins the working set
                for a in range(nf):
                    i = idx[a]
                    x[i] += alpha * (y[a] - x[i])
                    if x[i] >= hi[i]:
                        x[i] = hi[i]
                        state[i] = 1
                    elif x[i] <= lo[i]:
                        x[i] = lo[i]
                        state[i] = -1
                i = idx[block]
                x[i] = hi[i] if side > 0 else lo[i]
                state[i] = side
                continue
            for a in range(nf):
                x[idx[a]] = min(hi[idx[a]], max(lo[idx[a]], y[a]))
        worst = -lam_tol
        release = -1
        for b in range(nb):
            i = bidx[b]
            s = g[i]
            for j in range(n):
                s += H[i, j] * x[j]
            lam = s if state[i] < 0 else -s
            if lam < worst:
                worst = lam
                release = i
        if release < 0:
            return OK, it + 1
        state[release] = 0
    return MAXITER, max_iter


# --------------------------------------------------------------------------------------
# bounds and soft linear inequalities
@numba.njit(cache=True)
def soft_workspace(n, m):
    """Work arrays of :func:`soft_qp` for ``n`` variables and ``m`` softened rows."""
    return (np.empty((n, n)), np.zeros(2, np.int64), np.empty(n, np.int64), np.empty((n, n)), np.empty((n, n)),
            np.empty((m, n)), np.zeros(m, np.bool_), np.zeros(m, np.bool_), np.empty(n), np.empty(n), np.empty(n),
            np.empty(n), np.empty(n), np.empty(n), np.empty(m), np.empty(n), np.empty(n), np.empty(n), np.empty(m),
            np.empty(m), np.empty(n, np.int64), np.empty((n, n)))


# The working set of the soft solver is a list of constraint codes: j < n the upper bound x_j <= hi_j,
# n <= j < 2n the lower bound -x_{j-n} <= -lo_{j-n}, j >= 2n the row a_{j-2n} x <= b_{j-2n}.  Each has its
# vector v = U^-T c (c its normal, U^T U = H), and the Schur complement S = V_W V_W^T of the working set
# its upper Cholesky factor R, updated as constraints join (one column) and leave (Givens rotations).
# V_W is kept in both layouts (Vw by rows for the subproblem's update of t0 - V_W^T nu, VwT by columns for the
# products V_W v).  The solver takes A by columns (AT, (n, m); kst the first nonzero row of each column) for
# A p and A x: a column layout lets the rows' sums advance together in one vector loop, each in the order a
# row-by-row sum takes, and the robots' engine writes its limit rows so.
@numba.njit(cache=True)
def _row_vector(U, AT, k, Vr, vvalid):
    """``U^-T a_k`` (``a_k`` the column ``AT[:, k]``), cached in ``Vr[k]`` for the current factor."""
    if not vvalid[k]:
        _forward(U, AT[:, k], Vr[k], 0, AT.shape[0])
        vvalid[k] = True
    return Vr[k]


@numba.njit(cache=True)
def _append(ws, code, v):
    """Add the constraint ``code`` with vector ``v`` to the working set; False (nothing added) if it
    depends on the working set to working precision (the new pivot of R below 1e-12 of ``v.v``)."""
    U, cnt, wl, Vw, Rs, Vr, vvalid, cin, t0, nu, rhs, tmp, xn, z, res, col, c, step, Ap, amax, kst, VwT = ws
    n = v.shape[0]
    s = cnt[0]
    vv = 0.0
    for a in range(n):
        vv += v[a] * v[a]
    if s >= n or not vv > 0.0:
        return False
    for q in range(s):
        z[q] = 0.0
    for a in range(n):                                # z = V_W v, column by column (each sum in the order of a)
        va = v[a]
        if va != 0.0:                                 # a bound's vector is zero before its index
            for q in range(s):
                z[q] += VwT[a, q] * va
    _forward(Rs, z, z, 0, s)                          # R^T z = V_W v
    d = vv
    for q in range(s):
        d -= z[q] * z[q]
    if not d > _SCHUR_TOL * vv:
        return False
    for q in range(s):
        Rs[q, s] = z[q]
    Rs[s, s] = np.sqrt(d)
    for a in range(n):
        Vw[s, a] = v[a]
        VwT[a, s] = v[a]
    wl[s] = code
    cnt[0] = s + 1
    return True


@numba.njit(cache=True)
def _remove(ws, q):
    """Take the ``q``-th constraint out of the working set: its column leaves R, and Givens rotations
    restore the triangle."""
    U, cnt, wl, Vw, Rs, Vr, vvalid, cin, t0, nu, rhs, tmp, xn, z, res, col, c, step, Ap, amax, kst, VwT = ws
    s = cnt[0]
    n = Vw.shape[1]
    for j in range(q, s - 1):
        for i in range(j + 2):
            Rs[i, j] = Rs[i, j + 1]
        wl[j] = wl[j + 1]
        for a in range(n):
            Vw[j, a] = Vw[j + 1, a]
    for a in range(n):
        for j in range(q, s - 1):
            VwT[a, j] = VwT[a, j + 1]
    for j in range(q, s - 1):                         # zero the subdiagonal R[j + 1, j]
        a = Rs[j, j]
        b = Rs[j + 1, j]
        r = np.hypot(a, b)
        cs = a / r
        sn = b / r
        Rs[j, j] = r
        Rs[j + 1, j] = 0.0
        for l in range(j + 1, s - 1):
            u = Rs[j, l]
            w = Rs[j + 1, l]
            Rs[j, l] = cs * u + sn * w
            Rs[j + 1, l] = -sn * u + cs * w
    cnt[0] = s - 1


@numba.njit(cache=True)
def _constraint_vector(ws, AT, code, n, out):
    """``U^-T c`` of the constraint ``code`` into ``out``."""
    U, cnt, wl, Vw, Rs, Vr, vvalid, cin, t0, nu, rhs, tmp, xn, z, res, col, c, step, Ap, amax, kst, VwT = ws
    if code >= 2 * n:
        v = _row_vector(U, AT, code - 2 * n, Vr, vvalid)
        for a in range(n):
            out[a] = v[a]
        return
    i = code if code < n else code - n
    for a in range(n):
        col[a] = 0.0
    col[i] = 1.0 if code < n else -1.0
    _forward(U, col, out, i, n)


@numba.njit(cache=True)
def _rhs_of(code, n, lo, hi, b):
    if code < n:
        return hi[code]
    if code < 2 * n:
        return -lo[code - n]
    return b[code - 2 * n]


@numba.njit(cache=True)
def _subproblem(ws, lo, hi, b, state, n):
    """Minimiser ``xn`` of the working set's subproblem and the working set's multipliers ``nu``:
    ``S nu = V_W t0 - d_W``, ``xn = U^-1 (t0 - V_W^T nu)``; the bounds of the working set exactly."""
    U, cnt, wl, Vw, Rs, Vr, vvalid, cin, t0, nu, rhs, tmp, xn, z, res, col, c, step, Ap, amax, kst, VwT = ws
    s = cnt[0]
    for q in range(s):
        z[q] = 0.0
    for a in range(n):                                # V_W t0, column by column (each sum in the order of a)
        ta = t0[a]
        for q in range(s):
            z[q] += VwT[a, q] * ta
    for q in range(s):
        z[q] = z[q] - _rhs_of(wl[q], n, lo, hi, b)
    factor_solve(Rs, s, z, nu)                        # R^T R nu = V_W t0 - d_W
    for a in range(n):
        tmp[a] = t0[a]
    for q in range(s):
        t = nu[q]
        vq = Vw[q]
        for a in range(n):
            tmp[a] -= t * vq[a]
    _backward(U, tmp, xn, n)
    for i in range(n):
        if state[i] > 0:
            xn[i] = hi[i]
        elif state[i] < 0:
            xn[i] = lo[i]


@numba.njit(cache=True)
def _sync(ws, AT, rho, cstate, n):
    """Keep ``t0 = U^-T (-c)``, ``c = g + sum_{violated} rho_k a_k``, in step with the rows' states."""
    U, cnt, wl, Vw, Rs, Vr, vvalid, cin, t0, nu, rhs, tmp, xn, z, res, col, c, step, Ap, amax, kst, VwT = ws
    for k in range(cstate.shape[0]):
        viol = cstate[k] == _VIOLATED
        if viol != cin[k]:
            v = _row_vector(U, AT, k, Vr, vvalid)
            r = rho[k] if viol else -rho[k]
            for a in range(n):
                t0[a] -= r * v[a]
            cin[k] = viol


@numba.njit(cache=True)
def _new_problem(ws, H, g, AT, m):
    """Factor ``H = U^T U`` (False if not positive definite) and set ``t0 = U^-T (-g)``, no row in ``c``."""
    U, cnt, wl, Vw, Rs, Vr, vvalid, cin, t0, nu, rhs, tmp, xn, z, res, col, c, step, Ap, amax, kst, VwT = ws
    n = g.shape[0]
    for a in range(n):
        wl[a] = a
    if not factor(H, wl, n, U):
        cnt[1] = 0
        return False
    cnt[1] = 1
    for k in range(m):
        vvalid[k] = False
        cin[k] = False
        amax[k] = -1.0                               # max |A_k|, computed where it is needed (_row_scale)
    for a in range(n):                               # the zero top of each column of A (kst), eight at a time
        at = AT[a]
        k = 0
        while k + 8 <= m and (abs(at[k]) + abs(at[k + 1]) + abs(at[k + 2]) + abs(at[k + 3]) + abs(at[k + 4])
                              + abs(at[k + 5]) + abs(at[k + 6]) + abs(at[k + 7])) == 0.0:
            k += 8
        while k < m and at[k] == 0.0:
            k += 1
        kst[a] = k
    for a in range(n):
        c[a] = -g[a]
    _forward(U, c, t0, 0, n)
    cnt[0] = 0
    return True


@numba.njit(cache=True)
def _build(ws, AT, b, x, state, cstate, n):
    """The working set of ``state`` (bounds) and the active rows of ``cstate``; a row that depends on
    the rest leaves it (classified at ``x`` by its sign)."""
    U, cnt, wl, Vw, Rs, Vr, vvalid, cin, t0, nu, rhs, tmp, xn, z, res, col, c, step, Ap, amax, kst, VwT = ws
    cnt[0] = 0
    for i in range(n):
        if state[i] != 0:
            code = i if state[i] > 0 else n + i
            _constraint_vector(ws, AT, code, n, rhs)
            if not _append(ws, code, rhs):
                state[i] = 0                         # x stays at the bound, now a free variable
    dropped = False
    for k in range(cstate.shape[0]):
        if cstate[k] == _ACTIVE:
            v = _row_vector(U, AT, k, Vr, vvalid)
            if not _append(ws, 2 * n + k, v):
                cstate[k] = _SATISFIED
                dropped = True
    return dropped


@numba.njit(cache=True)
def _states(b, cstate, res):
    """The state of every row not in the working set from its residual ``res_k = A_k x - b_k``: violated
    beyond rounding (``res_k > 1e-10 (1 + |b_k|)``), else satisfied (a row at its limit to rounding blocks
    the next step that would violate it)."""
    for k in range(b.shape[0]):
        if cstate[k] != _ACTIVE:
            cstate[k] = _VIOLATED if res[k] > _FEAS_TOL * (1.0 + abs(b[k])) else _SATISFIED


@numba.njit(cache=True)
def _add_times(ws, AT, v, out):
    """``out += A v`` from the columns ``AT`` of ``A``, column by column: every
    row's sum runs in the order of the columns, as a row-by-row product adds it, but the rows advance
    together (a vector loop, not one chain of additions per row); the rows that are zero at the top of a
    column (``kst``) and the columns where ``v`` is zero add nothing and are skipped."""
    U, cnt, wl, Vw, Rs, Vr, vvalid, cin, t0, nu, rhs, tmp, xn, z, res, col, c, step, Ap, amax, kst, VwT = ws
    m = out.shape[0]
    for i in range(v.shape[0]):
        vi = v[i]
        if vi != 0.0:
            k0 = kst[i]
            col = AT[i, k0:m]                 # slices from index 0: the loop vectorizes
            o = out[k0:m]
            for k in range(m - k0):
                o[k] += col[k] * vi


@numba.njit(cache=True)
def _row_scale(AT, amax, k):
    """``max |A_k|``, cached in ``amax[k]`` (negative: not yet computed for this problem)."""
    if amax[k] < 0.0:
        t = 0.0
        for a in range(AT.shape[0]):
            t = max(t, abs(AT[a, k]))
        amax[k] = t
    return amax[k]


@numba.njit(cache=True)
def _classify(ws, AT, b, x, cstate, res):
    """Residuals ``res = A x - b``, and the rows' states from them (:func:`_states`)."""
    for k in range(b.shape[0]):
        res[k] = -b[k]
    _add_times(ws, AT, x, res)
    _states(b, cstate, res)


@numba.njit(cache=True)
def soft_qp(H, g, lo, hi, AT, b, rho, x, state, cstate, max_iter, ws, lam):
    """The primal active-set method of the module docstring for the soft problem.

    On entry ``x`` lies in the box with ``state`` its bound states (:func:`clip_start`), and
    ``cstate`` (m,) marks the rows of the working set (1; they must hold with equality at ``x``, or
    be none); the other rows are classified at ``x``.  On exit ``x`` is the minimiser, ``cstate`` the
    rows' states (0 satisfied, 1 active, 2 violated) and ``lam`` (m,) their multipliers (``rho_k``
    for a violated row, 0 for a satisfied one).  ``ws`` must hold :func:`soft_start`'s factor of this
    ``H`` and its working set (that of ``state`` and ``cstate``); ``AT`` is ``A`` by columns, (n, m).
    Returns ``(status, iterations)``.
    """
    U, cnt, wl, Vw, Rs, Vr, vvalid, cin, t0, nu, rhs, tmp, xn, z, res, col, c, step, Ap, amax, kst, VwT = ws
    n = g.shape[0]
    m = b.shape[0]
    hmax = 0.0
    gmax = 0.0
    bmax = 0.0
    for i in range(n):
        hmax = max(hmax, abs(H[i, i]))
        gmax = max(gmax, abs(g[i]))
        bmax = max(bmax, abs(lo[i]), abs(hi[i]))
    lam_tol = TIGHT_LAMBDA_TOL * (gmax + hmax * bmax)
    for k in range(m):
        lam[k] = 0.0
    if cnt[1] != 1:
        return NOT_PD, 0                             # soft_start did not factor H
    _classify(ws, AT, b, x, cstate, res)
    _sync(ws, AT, rho, cstate, n)
    for it in range(max_iter):
        _subproblem(ws, lo, hi, b, state, n)
        s = cnt[0]
        # step towards the subproblem's minimiser xn, blocked by a bound or a row changing sign
        alpha = 1.0
        block = -1
        kind = 0
        pmax = 0.0
        nf = 0
        for i in range(n):
            if state[i] == 0:
                pmax = max(pmax, abs(xn[i] - x[i]))
                nf += 1
        moving = pmax > _ZERO_STEP * bmax
        for i in range(n if moving else 0):
            if state[i] != 0:
                continue
            p = xn[i] - x[i]
            if p > 0.0:
                t = (hi[i] - x[i]) / p
            elif p < 0.0:
                t = (lo[i] - x[i]) / p
            else:
                continue
            if t < alpha:
                alpha = t
                block = i
                kind = 1 if p > 0.0 else -1
        # the step's change of every row, A p (p = xn - x, zero on the bounds of the working set); that of the working
        # set's rows is zero but for rounding, and a row whose change is not well above it does not block (it
        # lies, to working precision, in the span of the working set)
        for i in range(n):
            step[i] = xn[i] - x[i] if state[i] == 0 else 0.0
        if moving:
            for k in range(m):
                Ap[k] = 0.0
            _add_times(ws, AT, step, Ap)
        drift = 0.0
        for q in range(s if moving else 0):
            if wl[q] >= 2 * n:
                drift = max(drift, abs(Ap[wl[q] - 2 * n]))
        for k in range(m if moving else 0):
            if cstate[k] == _ACTIVE:
                continue
            t = Ap[k]
            if cstate[k] == _SATISFIED and t > 0.0:
                r = -res[k] / t
            elif cstate[k] == _VIOLATED and t < 0.0:
                r = -res[k] / t
            else:
                continue
            # (the row's scale only for a row that would block: max |A_k| is computed on demand)
            if (r < alpha and abs(t) > _DRIFT_FACTOR * drift
                    and abs(t) > _STEP_TOL * nf * _row_scale(AT, amax, k) * pmax):
                alpha = max(r, 0.0)
                block = k
                kind = 2
        if block >= 0 and alpha < 1.0:
            # only the blocking bound or row joins the working set (a tie joining too could make it
            # dependent); a variable that reaches its bound by rounding is kept there, and blocks the
            # next step if that step leaves the box.  The residuals move with the step (A x changes by
            # alpha A p; recomputed at every full step)
            for i in range(n):
                if state[i] == 0:
                    x[i] = min(hi[i], max(lo[i], x[i] + alpha * step[i]))
            for k in range(m):
                res[k] += alpha * Ap[k]
            if kind == 2:
                v = _row_vector(U, AT, block, Vr, vvalid)
                cstate[block] = _ACTIVE
                if not _append(ws, 2 * n + block, v):
                    cstate[block] = _SATISFIED           # depends on the working set: classified below
            else:
                x[block] = hi[block] if kind > 0 else lo[block]
                state[block] = kind
                code = block if kind > 0 else n + block
                _constraint_vector(ws, AT, code, n, rhs)
                if not _append(ws, code, rhs):
                    return DEPENDENT, it + 1
            _states(b, cstate, res)
            _sync(ws, AT, rho, cstate, n)
            continue
        for i in range(n):
            if state[i] == 0:
                x[i] = min(hi[i], max(lo[i], xn[i]))
        _classify(ws, AT, b, x, cstate, res)
        _sync(ws, AT, rho, cstate, n)
        # multipliers of the working set (a bound's is its row's: c = +-e_i), scaled by max|c|
        worst = -lam_tol
        release = -1
        for k in range(m):
            lam[k] = rho[k] if cstate[k] == _VIOLATED else 0.0
        for q in range(s):
            code = wl[q]
            if code < 2 * n:
                if nu[q] < worst:
                    worst = nu[q]
                    release = q
                continue
            k = code - 2 * n
            lam[k] = nu[q]
            ak = _row_scale(AT, amax, k)
            if nu[q] * ak < worst:
                worst = nu[q] * ak
                release = q
            elif (rho[k] - nu[q]) * ak < worst:
                worst = (rho[k] - nu[q]) * ak
                release = q
        if release < 0:
            return OK, it + 1
        code = wl[release]
        _remove(ws, release)
        if code < n:
            state[code] = 0
        elif code < 2 * n:
            state[code - n] = 0
        else:
            k = code - 2 * n
            cstate[k] = _SATISFIED if nu[release] < 0.0 else _VIOLATED
            _sync(ws, AT, rho, cstate, n)
    return MAXITER, max_iter


@numba.njit(cache=True)
def soft_start(H, g, lo, hi, AT, b, rho, guess, has_guess, x, state, cstate, ws, guess_bounds=False):
    """Start of :func:`soft_qp`; factors ``H`` into ``ws`` (both read only the upper triangle of ``H``).

    Without a guess: the clipped unconstrained minimiser, no row in the working set.  With one: ``cstate``
    holds the guessed working set's rows (1) and ``guess`` a point; the guessed bounds are the variables the
    clipped guess puts on a bound or, with ``guess_bounds``, those of ``state`` on entry (+1 upper, -1 lower:
    a closed loop's previous working set, whose rows leave variables on a bound that are not in it).  The
    subproblem on the guessed bounds and rows is solved; the rows its minimiser violates join the working set
    and it is solved again; where none does, the variables its minimiser takes out of the box are fixed at the
    bound they cross and it is solved again (at most 4 rounds in all).  A minimiser in the box is the start
    (with the rows it still violates, if the rounds are spent or none of them can join: soft_qp takes their
    penalty terms from there); else (a dependent working set, the rounds spent outside the box, or no row
    guessed) the start is the clipped guess with bounds only.  Returns 0 if ``H`` is not positive definite, 2
    if the start is the last subproblem's minimiser with every row outside its working set satisfied (the
    working set kept in ``ws``), else 1.  ``AT`` is ``A`` by columns, (n, m)."""
    U, cnt, wl, Vw, Rs, Vr, vvalid, cin, t0, nu, rhs, tmp, xn, z, res, col, c, step, Ap, amax, kst, VwT = ws
    n = g.shape[0]
    m = b.shape[0]
    if not _new_problem(ws, H, g, AT, m):
        return 0
    if not has_guess:
        _backward(U, t0, x, n)
        clip_start(x, lo, hi, state)
        for k in range(m):
            cstate[k] = _SATISFIED
        _build(ws, AT, b, x, state, cstate, n)
        return 1
    for i in range(n):
        x[i] = guess[i]
    if guess_bounds:
        # the guessed bounds are those of ``state`` (a closed loop's previous working set, shifted); a variable
        # not among them is free, even where the clipped guess puts it on a bound
        for i in range(n):
            if state[i] > 0:
                x[i] = hi[i]
            elif state[i] < 0:
                x[i] = lo[i]
            else:
                x[i] = min(hi[i], max(lo[i], x[i]))
    else:
        clip_start(x, lo, hi, state)
    nguess = 0
    for k in range(m):
        if cstate[k] == _ACTIVE:
            nguess += 1
        else:
            cstate[k] = _SATISFIED
    # the guessed working set; a row that depends on the rest, or a bound that cannot join, ends the guess
    ok = nguess > 0 and not _build(ws, AT, b, x, state, cstate, n)
    for rnd in range(_START_ROUNDS if ok else 0):
        _subproblem(ws, lo, hi, b, state, n)
        # the subproblem was solved with the rows outside the working set satisfied: rows its minimiser
        # violates join the working set first (a closed loop's shifted working set lacks the rows that come to
        # bind within the horizon; without them the minimiser leaves the box, and given their penalty terms
        # soft_qp took up to 105 iterations back, measured on the UR5-6), and the subproblem is solved again
        _classify(ws, AT, b, xn, cstate, res)
        joined = 0
        violated = 0
        for k in range(m):
            if cstate[k] == _VIOLATED:
                violated += 1
                if rnd + 1 < _START_ROUNDS:
                    v = _row_vector(U, AT, k, Vr, vvalid)
                    if _append(ws, 2 * n + k, v):
                        cstate[k] = _ACTIVE
                        joined += 1
        outside = 0
        for i in range(n):
            if state[i] == 0 and not (xn[i] > lo[i] and xn[i] < hi[i]):
                outside += 1
        if joined == 0 and outside == 0:
            # the start is xn (the bounds of the working set are exactly on them), classified above; where a row
            # is still violated (none could join, or the rounds are spent), soft_qp solves the problem from this
            # point with its penalty term
            for i in range(n):
                if state[i] == 0:
                    x[i] = xn[i]
            return 1 if violated > 0 else 2
        for k in range(m):                            # the others are satisfied again, as the subproblem has them
            if cstate[k] == _VIOLATED:
                cstate[k] = _SATISFIED
        if joined > 0:
            continue
        # the variables the subproblem's minimiser takes out of the box join the working set at the
        # bound they cross, and the subproblem is solved again
        for i in range(n):
            if state[i] != 0:
                continue
            if not xn[i] < hi[i]:
                x[i] = hi[i]
                state[i] = 1
                code = i
            elif not xn[i] > lo[i]:
                x[i] = lo[i]
                state[i] = -1
                code = n + i
            else:
                continue
            _constraint_vector(ws, AT, code, n, rhs)
            if not _append(ws, code, rhs):
                ok = False
                break
        if not ok:
            break
    # no guess of rows, or none that worked: the clipped guess with its bounds
    for k in range(m):
        if cstate[k] == _ACTIVE:
            cstate[k] = _SATISFIED
    for i in range(n):
        x[i] = guess[i]
    clip_start(x, lo, hi, state)
    _build(ws, AT, b, x, state, cstate, n)
    return 1


# --------------------------------------------------------------------------------------
# Python entry points (for tests and the book)
#: Relative tolerance of the symmetry check of ``H``.
_SYMMETRY_RTOL = 1e-10


def _check_qp(H, g, lo, hi):
    H = np.ascontiguousarray(finite_array("H", H))
    g = np.ascontiguousarray(finite_array("g", g))
    n = g.shape[0] if g.ndim == 1 else -1
    if g.ndim != 1 or H.shape != (n, n):
        raise ValueError(f"H must be (n, n) and g (n,); got {H.shape} and {g.shape}")
    asym = float(np.max(np.abs(H - H.T))) if n else 0.0
    scale = float(np.max(np.abs(H))) if n else 0.0
    if asym > _SYMMETRY_RTOL * scale:
        raise ValueError(f"H must be symmetric: max |H - H^T| <= {_SYMMETRY_RTOL:g} max |H|; "
                         f"got max |H - H^T| = {asym:.3g} with max |H| = {scale:.3g}")
    lo = kernel_rows(finite_array("lo", lo), (n,))
    hi = kernel_rows(finite_array("hi", hi), (n,))
    if np.any(lo >= hi):
        raise ValueError(f"lo must lie below hi in every entry; got lo = {lo.tolist()}, hi = {hi.tolist()}")
    return H, g, lo, hi


def solve_box_qp(H, g, lo, hi, x0=None, max_iter: int = _MAX_ITER):
    """``argmin 1/2 x^T H x + g^T x`` subject to ``lo <= x <= hi`` (:func:`box_qp`).

    ``lo``, ``hi`` are numbers or (n,) with ``lo < hi``; ``x0`` a starting guess (clipped into the
    box; default the clipped unconstrained minimiser).  Returns ``(x, iterations, status)`` with the
    status of :data:`STATUS` (the caller decides what a failure means).
    """
    H, g, lo, hi = _check_qp(H, g, lo, hi)
    max_iter = positive_int("max_iter", max_iter)
    n = g.size
    guess = np.zeros(n) if x0 is None else np.ascontiguousarray(finite_array("x0", x0, (n,)))
    x, state, idx = np.empty(n), np.empty(n, np.int8), np.empty(n, np.int64)
    rhs, y, L = np.empty(n), np.empty(n), np.empty((n, n))
    start = start_from(H, g, lo, hi, guess, x0 is not None, x, state, idx, rhs, L, y)
    if start == 0:
        return x, 0, NOT_PD
    if start == 2:
        return x, 1, OK
    status, it = box_qp(H, g, lo, hi, x, state, max_iter, idx, rhs, L, y, np.empty(n, np.int64))
    return x, it, status


class SoftQPResult:
    """What :func:`solve_soft_qp` returns: ``x``, the multipliers ``lam`` of the softened rows (in
    ``[0, rho]``), their states (``row_state``: 0 satisfied, 1 active, 2 violated), ``status``
    (:data:`STATUS`), ``iterations``, ``saturated`` (rows violated at the solution: slack > 0) and
    ``objective`` (penalty included)."""

    def __init__(self, x, lam, row_state, status, iterations, objective):
        self.x, self.lam, self.row_state = x, lam, row_state
        self.status, self.iterations, self.objective = int(status), int(iterations), float(objective)

    @property
    def ok(self) -> bool:
        return self.status == OK

    @property
    def saturated(self) -> np.ndarray:
        return np.flatnonzero(self.row_state == _VIOLATED)

    def __repr__(self):
        return (f"SoftQPResult(status={STATUS[self.status]!r}, iterations={self.iterations}, "
                f"objective={self.objective:.6g}, saturated rows={self.saturated.size})")


def solve_soft_qp(H, g, lo, hi, A, b, rho, x0=None, active=None, max_iter: int = _MAX_ITER) -> SoftQPResult:
    """``argmin 1/2 x^T H x + g^T x + sum_k rho_k max(0, A_k x - b_k)`` subject to ``lo <= x <= hi``.

    Parameters
    ----------
    H, g, lo, hi
        As for :func:`solve_box_qp` (``H`` symmetric positive definite).
    A : array_like, shape (m, n)
    b : array_like, shape (m,)
    rho : float or array_like (m,)
        Penalty per unit violation of each row, > 0; above the multipliers of the hard problem
        ``A x <= b`` it makes the soft problem exact (module docstring).
    x0, active : optional
        Warm start: a point and the rows (indices or a boolean mask) guessed active.
    max_iter : int, optional

    Returns
    -------
    SoftQPResult
    """
    H, g, lo, hi = _check_qp(H, g, lo, hi)
    n = g.size
    A = np.ascontiguousarray(finite_array("A", A))
    if A.ndim != 2 or A.shape[1] != n:
        raise ValueError(f"A must have shape (m, {n}); got {A.shape}")
    m = A.shape[0]
    AT = np.ascontiguousarray(A.T)                   # the compiled solver takes A by columns
    b = np.ascontiguousarray(finite_array("b", b))
    if b.shape != (m,):
        raise ValueError(f"b must have shape ({m},); got {b.shape}")
    rho = kernel_rows(finite_array("rho", rho), (m,))
    if np.any(rho <= 0):
        raise ValueError(f"rho must be > 0 for every row; got min {rho.min() if m else 0.0}")
    max_iter = positive_int("max_iter", max_iter)
    x, state, cstate, lam = np.empty(n), np.empty(n, np.int8), np.zeros(m, np.int8), np.zeros(m)
    has_guess = x0 is not None
    guess = np.zeros(n) if x0 is None else np.ascontiguousarray(finite_array("x0", x0, (n,)))
    if active is not None:
        act = np.zeros(m, bool)
        act[np.asarray(active)] = True
        cstate[act] = _ACTIVE
        has_guess = True
        if x0 is None:
            guess = np.clip(np.zeros(n), lo, hi)
    ws = soft_workspace(n, m)
    start = soft_start(H, g, lo, hi, AT, b, rho, guess, has_guess, x, state, cstate, ws)
    if start == 0:
        return SoftQPResult(x, lam, cstate, NOT_PD, 0, np.nan)
    status, it = soft_qp(H, g, lo, hi, AT, b, rho, x, state, cstate, max_iter, ws, lam)
    obj = 0.5 * x @ H @ x + g @ x + float(rho @ np.maximum(A @ x - b, 0.0))
    return SoftQPResult(x, lam, cstate, status, it, obj)
