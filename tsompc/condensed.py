"""The fast engine: the LPV-MPC of Eq 4-6 as a condensed box-constrained QP, compiled.

    mpc = CondensedMPC(Q, R)                       # same arguments as tsompc.mpc.CvxpyMPC
    u = mpc.control(x, r)                          # x (P, 4), r (Hp + 1, 4) -> u (P, 2)
    resp = mpc.simulate(Plant(), step())           # the whole closed loop compiled
    resp = simulate(mpc, Plant(), step())          # or through tsompc.closed_loop (same result)

Condensing.  With the prediction model ``x_{i+1} = A_d x_i + B_d u_i`` frozen at the
measured state (Eq 3), the predicted states are ``X = Phi x(k) + Gamma U`` with
``Gamma_{ij} = A_d^{i-1-j} B_d`` (``j < i``), so Eq 6 becomes a QP in the inputs alone,

.. math::

    \\min_U \\; \\tfrac12 U^\\top H U + g^\\top U, \\quad
    H = \\Gamma^\\top \\bar Q \\Gamma + \\bar R, \\quad
    g = \\Gamma^\\top \\bar Q (\\Phi x(k) - \\bar r), \\quad -u_{max} \\le U \\le u_{max},

with ``2 Hp`` variables (20 for Hp = 10) and bounds as its only constraints
(:func:`condensed_qp`).  ``H`` is positive definite when both state weights are > 0:
``Gamma`` is block lower triangular with ``B_d`` on its diagonal, and the velocity rows
of ``B_d`` are ``Ts phi_1(Ts M) D^-1``, invertible for the "zoh" and "paper" methods
(for "paper-pinv-Ad" the angle rows are the invertible ones, ``Ts phi_1(-Ts M) D^-1``).
``R = 0`` is therefore allowed.  As ``q_velocity -> 0`` with ``R = 0`` the Hessian of the
"paper" (and "euler") discretisation becomes singular (their ``B_d`` has no angle rows, so
the last move ``u_{Hp-1}`` is weighted by ``q_velocity`` alone: the condition number grows
like ``1 / q_velocity``, though the first move stays well determined), while for "zoh" it
saturates near 3e9 (at Hp = 10); the engine does not regularise, zero weights are rejected,
and a Hessian whose Cholesky pivot falls below ``1e-13`` of its diagonal raises
:class:`~tsompc.mpc.MPCSolverError`.  That also happens at joint rates of several hundred
rad/s, which only a loop already running away reaches: there the frozen model predicts
growth like ``exp(Hp Ts |D^-1 C|)`` and the Hessian overflows (Clarabel then reports the
CVXPY problem infeasible, which :class:`~tsompc.mpc.CvxpyMPC` reports as an overflow).
Population studies pass ``on_failure="nan"`` so that such a candidate is reported as a
failed loop (``Response.failed``) by the closed loop instead of stopping the run.

Discretisation.  ``A = [[0, I], [0, M]]`` with ``M = -D^-1 C`` and ``B = [[0], [D^-1]]``
make every method of :func:`tsompc.lpv.discretize` a function of the 2 x 2 matrix
``Z = Ts M``: ``A_d = [[I, Ts phi_1(Z)], [0, e^Z]]`` and, for "zoh",
``B_d = [[Ts^2 phi_2(Z)], [Ts phi_1(Z)]] D^-1`` (``phi_k`` the functions of exponential
integrators, by Taylor series with scaling and squaring).  The "paper" formula
``pinv(A) (e^{Ts A} - I) B`` reduces to ``[[0], [Ts phi_1(Z)]] D^-1`` and "paper-pinv-Ad"
to ``[[Ts phi_1(-Z)], [I - e^{-Z}]] D^-1``; tests check all four against
:func:`tsompc.lpv.discretize` to 1e-12.  D and C come from
:func:`tsompc.arm.dynamics_terms`, the single home of Eq 11.

Solver.  The primal active-set method for bound constraints of :func:`tsompc.qp.box_qp`
(the package's one box-QP solver, shared with the robots' engine), exact up to rounding,
started from the previous plan shifted by one sample in a closed loop, else from the clipped
unconstrained minimiser; typically 1-3 iterations are used.  An iteration cap (default 200)
raises :class:`~tsompc.mpc.MPCSolverError` instead of returning a move that has not been
proved optimal.
"""

from __future__ import annotations

from typing import Sequence

import numba
import numpy as np

from ._validation import as_batch, finite_array, kernel_rows, positive_int, positive_scalar
from .arm import TwoLinkArm, dynamics_terms
from .closed_loop import Response, loop_samples
from .closed_loop import simulate as _reference_loop
from .lpv import DISCRETIZATIONS
from .mpc import MPCSolverError, as_states, check_window, mpc_design
from .plant import Plant, dopri_zoh, euler_zoh
from .qp import MAXITER as _MAXITER, NOT_PD as _NOT_PD, OK as _OK, _MAX_ITER, box_qp, start_from
from .qp import solve_box_qp as _solve_box_qp
from .trajectories import Trajectory

__all__ = ["CondensedMPC", "model_matrices", "condensed_qp", "solve_box_qp", "agreement_cases", "compare_engines"]



# --------------------------------------------------------------------------------------
# 2 x 2 helpers on tuples (a11, a12, a21, a22)
@numba.njit(cache=True)
def _mm(a, b):
    return (a[0] * b[0] + a[1] * b[2], a[0] * b[1] + a[1] * b[3],
            a[2] * b[0] + a[3] * b[2], a[2] * b[1] + a[3] * b[3])


@numba.njit(cache=True)
def _lin(s, a, t, b):
    """``s a + t b``."""
    return (s * a[0] + t * b[0], s * a[1] + t * b[1], s * a[2] + t * b[2], s * a[3] + t * b[3])


@numba.njit(cache=True)
def _phi012(z):
    """``phi_0(Z) = e^Z``, ``phi_1(Z)``, ``phi_2(Z)`` of a 2 x 2 matrix, ``phi_k(Z) = sum_j Z^j / (j + k)!``.

    Scaling so that ``||Z / 2^s||_1 <= 1/4``, Taylor series of ``phi_2`` to degree 10
    (truncation below 4e-17 of ``phi_2``), then ``s`` doublings
    ``phi_2(2Z) = (phi_0 phi_2 + phi_1 + phi_2) / 4``, ``phi_1(2Z) = (phi_0 phi_1 + phi_1) / 2``,
    ``phi_0(2Z) = phi_0^2``.
    """
    nrm = max(abs(z[0]) + abs(z[2]), abs(z[1]) + abs(z[3]))
    s = 0
    while nrm > 0.25 and s < 1000:
        nrm *= 0.5
        s += 1
    sc = 0.5 ** s
    w = (z[0] * sc, z[1] * sc, z[2] * sc, z[3] * sc)
    K = 10
    c = 1.0
    for j in range(2, K + 3):
        c /= j                                  # c = 1 / (K + 2)!
    p = (c, 0.0, 0.0, c)
    for j in range(K - 1, -1, -1):
        c *= j + 3                              # c = 1 / (j + 2)!
        wp = _mm(w, p)
        p = (wp[0] + c, wp[1], wp[2], wp[3] + c)
    phi2 = p
    t = _mm(w, phi2)
    phi1 = (t[0] + 1.0, t[1], t[2], t[3] + 1.0)
    t = _mm(w, phi1)
    phi0 = (t[0] + 1.0, t[1], t[2], t[3] + 1.0)
    for _ in range(s):
        t = _mm(phi0, phi2)
        phi2 = _lin(0.25, t, 0.25, _lin(1.0, phi1, 1.0, phi2))
        t = _mm(phi0, phi1)
        phi1 = _lin(0.5, t, 0.5, phi1)
        phi0 = _mm(phi0, phi0)
    return phi0, phi1, phi2


@numba.njit(cache=True)
def _discrete_model(p, x, Ts, method, Ad, Bd):
    """``Ad`` (4, 4) and ``Bd`` (4, 2) of Eq 3 for the LPV model (Eq 2) frozen at ``x``.

    ``method`` indexes :data:`tsompc.lpv.DISCRETIZATIONS` (0 zoh, 1 paper,
    2 paper-pinv-Ad, 3 euler).
    """
    d11, d12, d22, c11, c12, c21 = dynamics_terms(p, x[1], x[2], x[3])
    det = d11 * d22 - d12 * d12
    dinv = (d22 / det, -d12 / det, -d12 / det, d11 / det)
    # M = -D^-1 C with C = [[c11, c12], [c21, 0]]
    m = (-(dinv[0] * c11 + dinv[1] * c21), -(dinv[0] * c12),
         -(dinv[2] * c11 + dinv[3] * c21), -(dinv[2] * c12))
    z = (Ts * m[0], Ts * m[1], Ts * m[2], Ts * m[3])
    if method == 3:
        xb = (Ts, 0.0, 0.0, Ts)
        eb = (1.0 + z[0], z[1], z[2], 1.0 + z[3])
        top = (0.0, 0.0, 0.0, 0.0)
        bot = (Ts * dinv[0], Ts * dinv[1], Ts * dinv[2], Ts * dinv[3])
    else:
        phi0, phi1, phi2 = _phi012(z)
        xb = (Ts * phi1[0], Ts * phi1[1], Ts * phi1[2], Ts * phi1[3])
        eb = phi0
        if method == 0:
            top = _mm((Ts * Ts * phi2[0], Ts * Ts * phi2[1], Ts * Ts * phi2[2], Ts * Ts * phi2[3]), dinv)
            bot = _mm(xb, dinv)
        elif method == 1:
            top = (0.0, 0.0, 0.0, 0.0)
            bot = _mm(xb, dinv)
        else:
            de = phi0[0] * phi0[3] - phi0[1] * phi0[2]
            einv = (phi0[3] / de, -phi0[1] / de, -phi0[2] / de, phi0[0] / de)
            top = _mm(_mm(xb, einv), dinv)
            bot = _mm((1.0 - einv[0], -einv[1], -einv[2], 1.0 - einv[3]), dinv)
    for i in range(4):
        for j in range(4):
            Ad[i, j] = 0.0
    Ad[0, 0] = 1.0
    Ad[1, 1] = 1.0
    Ad[0, 2], Ad[0, 3], Ad[1, 2], Ad[1, 3] = xb[0], xb[1], xb[2], xb[3]
    Ad[2, 2], Ad[2, 3], Ad[3, 2], Ad[3, 3] = eb[0], eb[1], eb[2], eb[3]
    Bd[0, 0], Bd[0, 1], Bd[1, 0], Bd[1, 1] = top[0], top[1], top[2], top[3]
    Bd[2, 0], Bd[2, 1], Bd[3, 0], Bd[3, 1] = bot[0], bot[1], bot[2], bot[3]


@numba.njit(cache=True)
def _condense(Ad, Bd, x, r, q, rw, G, QG, H, g):
    """Fill ``H`` (n, n) and ``g`` (n,) of the condensed QP, ``n = 2 Hp``.

    ``G[m] = Ad^m Bd``; block ``(j, l)`` of ``H`` is ``sum_{t=0}^{Hp-1-l} G_{t+l-j}^T Q G_t``
    (``l >= j``) plus ``R`` on the diagonal; ``g_j = sum_{i>j} G_{i-1-j}^T Q (Ad^i x - r_i)``.
    """
    Hp = G.shape[0]
    for a in range(4):
        for b in range(2):
            G[0, a, b] = Bd[a, b]
    for m in range(1, Hp):
        for a in range(4):
            for b in range(2):
                s = 0.0
                for c in range(4):
                    s += Ad[a, c] * G[m - 1, c, b]
                G[m, a, b] = s
    for m in range(Hp):
        for a in range(4):
            QG[m, a, 0] = q[a] * G[m, a, 0]
            QG[m, a, 1] = q[a] * G[m, a, 1]
    for d in range(Hp):
        s00 = 0.0
        s01 = 0.0
        s10 = 0.0
        s11 = 0.0
        for T in range(Hp - d):
            for a in range(4):
                s00 += G[T + d, a, 0] * QG[T, a, 0]
                s01 += G[T + d, a, 0] * QG[T, a, 1]
                s10 += G[T + d, a, 1] * QG[T, a, 0]
                s11 += G[T + d, a, 1] * QG[T, a, 1]
            if d == 0:
                s10 = s01
            j = Hp - 1 - d - T
            l = j + d
            H[2 * j, 2 * l] = s00
            H[2 * j, 2 * l + 1] = s01
            H[2 * j + 1, 2 * l] = s10
            H[2 * j + 1, 2 * l + 1] = s11
            H[2 * l, 2 * j] = s00
            H[2 * l + 1, 2 * j] = s01
            H[2 * l, 2 * j + 1] = s10
            H[2 * l + 1, 2 * j + 1] = s11
    for j in range(Hp):
        H[2 * j, 2 * j] += rw[0]
        H[2 * j + 1, 2 * j + 1] += rw[1]
    for k in range(2 * Hp):
        g[k] = 0.0
    xf0, xf1, xf2, xf3 = x[0], x[1], x[2], x[3]
    for i in range(1, Hp + 1):
        n0 = Ad[0, 0] * xf0 + Ad[0, 1] * xf1 + Ad[0, 2] * xf2 + Ad[0, 3] * xf3
        n1 = Ad[1, 0] * xf0 + Ad[1, 1] * xf1 + Ad[1, 2] * xf2 + Ad[1, 3] * xf3
        n2 = Ad[2, 0] * xf0 + Ad[2, 1] * xf1 + Ad[2, 2] * xf2 + Ad[2, 3] * xf3
        n3 = Ad[3, 0] * xf0 + Ad[3, 1] * xf1 + Ad[3, 2] * xf2 + Ad[3, 3] * xf3
        xf0, xf1, xf2, xf3 = n0, n1, n2, n3
        e0 = q[0] * (xf0 - r[i, 0])
        e1 = q[1] * (xf1 - r[i, 1])
        e2 = q[2] * (xf2 - r[i, 2])
        e3 = q[3] * (xf3 - r[i, 3])
        for j in range(i):
            m = i - 1 - j
            g[2 * j] += G[m, 0, 0] * e0 + G[m, 1, 0] * e1 + G[m, 2, 0] * e2 + G[m, 3, 0] * e3
            g[2 * j + 1] += G[m, 0, 1] * e0 + G[m, 1, 1] * e1 + G[m, 2, 1] * e2 + G[m, 3, 1] * e3


@numba.njit(cache=True)
def _solve_agent(p, x, r, q, rw, Ts, method, lo, hi, max_iter, warm, has_warm, plan, ws_A, ws_B, ws_G,
                 ws_QG, ws_H, ws_g, ws_x, ws_s, ws_idx, ws_rhs, ws_L, ws_y, ws_guess, ws_bidx, shift):
    """One MPC solve: model, condensing, QP. Writes the plan (n,); returns (status, iterations).

    ``Ts`` is the prediction step; a warm start is the previous plan shifted by ``shift`` entries
    (2: one move, when the prediction step is the sample; 0 for a coarser grid)."""
    n = ws_g.shape[0]
    _discrete_model(p, x, Ts, method, ws_A, ws_B)
    _condense(ws_A, ws_B, x, r, q, rw, ws_G, ws_QG, ws_H, ws_g)
    if has_warm:
        for i in range(n - shift):
            ws_guess[i] = warm[i + shift]
        for i in range(n - shift, n):
            ws_guess[i] = warm[i]
    start = start_from(ws_H, ws_g, lo, hi, ws_guess, has_warm, ws_x, ws_s, ws_idx, ws_rhs, ws_L, ws_y)
    if start == 0:
        return _NOT_PD, 0
    if start == 2:
        status, it = _OK, 1
    else:
        status, it = box_qp(ws_H, ws_g, lo, hi, ws_x, ws_s, max_iter, ws_idx, ws_rhs, ws_L, ws_y, ws_bidx)
    for i in range(n):
        plan[i] = ws_x[i]
    return status, it


@numba.njit(cache=True)
def _workspace(Hp):
    n = 2 * Hp
    return (np.empty((4, 4)), np.empty((4, 2)), np.empty((Hp, 4, 2)), np.empty((Hp, 4, 2)),
            np.empty((n, n)), np.empty(n), np.empty(n), np.empty(n, np.int8), np.empty(n, np.int64),
            np.empty(n), np.empty((n, n)), np.empty(n), np.empty(n), np.empty(n, np.int64))


@numba.njit(cache=True)
def _solve_batch(params, x, r, Q, R, Ts, method, umax, max_iter, warm, has_warm, plans, status, iters, shift):
    """Solve the MPC problem of every agent; ``warm``/``plans`` (P, n), ``has_warm`` (P,)."""
    P = x.shape[0]
    Hp = r.shape[0] - 1
    A, B, G, QG, H, g, xs, st, idx, rhs, L, y, guess, bidx = _workspace(Hp)
    lo, hi = np.full(2 * Hp, -umax), np.full(2 * Hp, umax)
    shared = params.shape[0] == 1
    for k in range(P):
        pk = params[0] if shared else params[k]
        s, it = _solve_agent(pk, x[k], r, Q[k], R[k], Ts, method, lo, hi, max_iter, warm[k], has_warm[k],
                             plans[k], A, B, G, QG, H, g, xs, st, idx, rhs, L, y, guess, bidx, shift)
        status[k] = s
        iters[k] = it


@numba.njit(cache=True)
def _simulate(mparams, pparams, Rref, x0, Q, R, Ts, method, umax, max_iter, use_warm, nan_on_failure, rtol,
              atol, max_substeps, euler, K, bounds, X, U, diverged_at, failed_at, status_out, m):
    """The closed loop of :func:`tsompc.closed_loop.simulate`, compiled (same divergence rules); the
    prediction grid is every ``m``-th sample (``Rref`` holds ``K + m Hp + 1`` samples).

    Returns ``(accepted plant substeps, total QP iterations)``; ``status_out`` (P,) receives
    the first failing solver status of each agent (0 if none); a loop whose solve fails is
    stopped and its sample recorded in ``failed_at``, one that leaves the bounds in
    ``diverged_at`` (both -1 if never).  With ``nan_on_failure``
    False the loop stops at the first failure and the caller raises.
    """
    P = x0.shape[0]
    Hp = (Rref.shape[0] - K - 1) // m
    n = 2 * Hp
    Tp = m * Ts
    shift = 2 if m == 1 else 0
    A, B, G, QG, H, g, xs, st, idx, rhs, L, y, guess, bidx = _workspace(Hp)
    lo, hi = np.full(n, -umax), np.full(n, umax)
    x = x0.copy()
    nxt = np.empty_like(x)
    u = np.empty((P, 2))
    plans = np.zeros((P, n))
    alive = np.ones(P, dtype=np.bool_)
    warm = np.zeros(P, dtype=np.bool_)          # as CondensedMPC.control: warm start after a success
    bad_u = np.zeros(P, dtype=np.bool_)
    hstep = np.full(P, Ts)
    mshared = mparams.shape[0] == 1
    substeps = 0
    total_it = 0
    for p in range(P):
        X[p, 0] = x[p]
        status_out[p] = 0
        diverged_at[p] = -1
        failed_at[p] = -1
    for k in range(K):
        r = Rref[k:k + m * Hp + 1:m]
        for p in range(P):
            pk = mparams[0] if mshared else mparams[p]
            s, it = _solve_agent(pk, x[p], r, Q[p], R[p], Tp, method, lo, hi, max_iter, plans[p], warm[p],
                                 plans[p], A, B, G, QG, H, g, xs, st, idx, rhs, L, y, guess, bidx, shift)
            total_it += it
            warm[p] = use_warm and s == _OK
            if s != _OK:
                if status_out[p] == 0:
                    status_out[p] = s
                if not nan_on_failure:
                    return substeps, total_it
                u[p, 0] = np.nan
                u[p, 1] = np.nan
            else:
                u[p, 0] = plans[p, 0]
                u[p, 1] = plans[p, 1]
        for p in range(P):
            bad_u[p] = alive[p] and not (np.isfinite(u[p, 0]) and np.isfinite(u[p, 1]))
            if not alive[p] or bad_u[p]:
                u[p, 0] = 0.0
                u[p, 1] = 0.0
        if euler:
            euler_zoh(pparams, x, u, nxt)
            for p in range(P):
                for j in range(4):
                    nxt[p, j] = x[p, j] + Ts * nxt[p, j]
            substeps += P
        else:
            substeps += dopri_zoh(pparams, x, u, Ts, rtol, atol, max_substeps, hstep, nxt)
        for p in range(P):
            if alive[p]:
                if bad_u[p]:
                    failed_at[p] = k + 1
                    alive[p] = False
                else:
                    ok = True
                    for j in range(4):
                        if not (np.isfinite(nxt[p, j]) and abs(nxt[p, j]) <= bounds[j]):
                            ok = False
                    if not ok:
                        diverged_at[p] = k + 1
                        alive[p] = False
            if alive[p]:
                for j in range(4):
                    x[p, j] = nxt[p, j]
            U[p, k, 0] = u[p, 0]
            U[p, k, 1] = u[p, 1]
            for j in range(4):
                X[p, k + 1, j] = x[p, j]
    return substeps, total_it


# --------------------------------------------------------------------------------------
def _method_index(discretization: str) -> int:
    return DISCRETIZATIONS.index(discretization)


def _raise_status(status, iters, max_iter, agents):
    """Raise MPCSolverError describing the first failing agent."""
    bad = np.flatnonzero(status != _OK)
    if bad.size == 0:
        return
    p = int(bad[0])
    where = f"agent {agents[p] if agents is not None else p}"
    if status[p] == _MAXITER:
        raise MPCSolverError(f"the active-set QP solver of {where} hit its iteration cap max_iter = {max_iter} "
                             "without proving optimality; no move is returned")
    raise MPCSolverError(f"the condensed Hessian of {where} is not positive definite to working precision "
                         "(a state weight too small for R = 0, or a model with a singular input matrix)")


class CondensedMPC:
    """LPV-MPC of Eq 4-6, condensed and solved exactly by a compiled active-set method.

    Solves the same problem as :class:`tsompc.mpc.CvxpyMPC` (same arguments and the same
    closed-loop protocol) for a whole population in one call.

    Parameters
    ----------
    Q, R, arm, horizon, Ts, u_max, discretization
        As for :class:`tsompc.mpc.CvxpyMPC`: ``Q`` (4,) or (P, 4) diagonal of the state
        weight (entries > 0), ``R`` (2,) or (P, 2) diagonal of the input weight (>= 0),
        the controller's model arm(s), ``Hp`` (default 10), ``Ts`` (0.01 s), the torque
        bound (500 N m) and the method of Eq 3 (default ``"zoh"``).
    max_iter : int, optional
        Iteration cap of the active-set solver per QP (default 200); reaching it raises.
    warm_start : bool, optional
        In :meth:`control`, start each QP from the previous plan shifted by one sample
        (default True; the minimiser is unique, so only the iteration count changes).
    on_failure : {"raise", "nan"}, optional
        What a failed solve does: raise :class:`~tsompc.mpc.MPCSolverError` (default), or
        return NaN torques for that agent, which :func:`tsompc.closed_loop.simulate`
        reports as a failed loop, ``Response.failed`` (for optimizers that must survive
        any candidate).
    prediction_step : int, optional
        ``m``: the prediction model steps ``m Ts`` (Eq 3 discretised at ``m Ts``, each move held over
        ``m`` samples, the reference read every ``m``-th sample), so that ``horizon`` moves plan
        ``m Ts Hp`` seconds ahead at the cost of ``Hp``; the first move is applied for one sample and
        the problem solved again at every sample (uniform move blocking). Default 1: Eq 4-6 as
        printed. An integer in ``[1, 1000]``; warm starts keep the previous plan unshifted when ``m > 1``.

    Attributes
    ----------
    n_agents, preview : int
        Population size and ``m * horizon`` (closed-loop protocol).
    n_solves, n_iterations : int
        QPs solved and active-set iterations used so far.
    """

    def __init__(self, Q, R, arm: TwoLinkArm | Sequence[TwoLinkArm] = TwoLinkArm(), horizon: int = 10,
                 Ts: float = 0.01, u_max: float = 500.0, discretization: str = "zoh",
                 max_iter: int = _MAX_ITER, warm_start: bool = True, on_failure: str = "raise",
                 prediction_step: int = 1):
        (self.Q, self.R, self.arms, self.horizon, self.Ts, self.u_max, self.discretization,
         self.n_agents) = mpc_design(Q, R, arm, horizon, Ts, u_max, discretization)
        self.prediction_step = positive_int("prediction_step", prediction_step)
        if self.prediction_step > 1000:
            raise ValueError(f"prediction_step must be an integer in [1, 1000]; got {prediction_step!r}")
        self.preview = self.horizon * self.prediction_step
        self._Tp = self.Ts * self.prediction_step
        self._shift = 2 if self.prediction_step == 1 else 0
        self.max_iter = positive_int("max_iter", max_iter)
        if on_failure not in ("raise", "nan"):
            raise ValueError(f"on_failure must be 'raise' or 'nan'; got {on_failure!r}")
        self.on_failure = on_failure
        self.warm_start = bool(warm_start)
        self._method = _method_index(self.discretization)
        self._params = np.ascontiguousarray(np.array([a.params for a in self.arms]))
        self.n_solves = 0
        self.n_iterations = 0
        self.reset()

    def reset(self) -> None:
        """Forget the plans kept for warm starts (the closed loop calls this first)."""
        n = 2 * self.horizon
        self._plans = np.zeros((self.n_agents, n))
        self._has_warm = np.zeros(self.n_agents, dtype=np.bool_)

    def _solve(self, x, r, warm, has_warm):
        plans = np.empty((self.n_agents, 2 * self.horizon))
        status = np.empty(self.n_agents, np.int64)
        iters = np.empty(self.n_agents, np.int64)
        r = np.ascontiguousarray(r[::self.prediction_step])
        _solve_batch(self._params, x, r, self.Q, self.R, self._Tp, self._method, self.u_max, self.max_iter,
                     warm, has_warm, plans, status, iters, self._shift)
        self.n_solves += self.n_agents
        self.n_iterations += int(iters.sum())
        failed = status != _OK
        if failed.any():
            if self.on_failure == "raise":
                _raise_status(status, iters, self.max_iter, None)
            plans[failed] = np.nan
        return plans

    def plan(self, x, r) -> np.ndarray:
        """Optimal input sequences ``U`` of Eq 6, shape (P, horizon, 2), solved from a cold start.

        Parameters and errors as :meth:`tsompc.mpc.CvxpyMPC.plan`.
        """
        x, r = check_window(x, r, self.n_agents, self.preview)
        plans = self._solve(x, r, self._plans, np.zeros(self.n_agents, dtype=np.bool_))
        return plans.reshape(self.n_agents, self.horizon, 2)

    def control(self, x, r, a=None) -> np.ndarray:
        """First moves ``u(k)`` (P, 2) (closed-loop protocol; ``a`` is unused)."""
        x, r = check_window(x, r, self.n_agents, self.preview)
        plans = self._solve(x, r, self._plans, self._has_warm if self.warm_start else
                            np.zeros(self.n_agents, dtype=np.bool_))
        ok = np.all(np.isfinite(plans), axis=1)
        self._plans[ok] = plans[ok]
        self._has_warm = ok
        return plans[:, :2].copy()

    def model(self, x) -> tuple[np.ndarray, np.ndarray]:
        """Prediction model ``Ad, Bd`` (P, 4, 4), (P, 4, 2) of each agent at its state ``x`` (compiled)."""
        x = as_states(x, self.n_agents)
        params = np.broadcast_to(self._params, (self.n_agents, 4))
        Ad, Bd = np.empty((self.n_agents, 4, 4)), np.empty((self.n_agents, 4, 2))
        for p in range(self.n_agents):
            _discrete_model(params[p], x[p], self._Tp, self._method, Ad[p], Bd[p])
        return Ad, Bd

    def simulate(self, plant: Plant, reference: Trajectory, duration: float = 2.0, x0=None,
                 q_bound: float = 100.0, qd_bound: float = 1000.0, noise=None, disturbance=None) -> Response:
        """The closed loop of :func:`tsompc.closed_loop.simulate`, compiled end to end.

        Same arguments, same divergence rules and the same result as
        ``simulate(self, plant, reference, ...)`` with a fresh plant (tests check that
        they are identical), without Python in the loop.
        ``plant.n_substeps`` is advanced as by the Python loop.
        With measurement ``noise`` or a torque ``disturbance``
        (:mod:`tsompc.disturbances`) the run goes through the reference loop
        :func:`tsompc.closed_loop.simulate` instead, which the compiled loop does not
        duplicate.

        Raises
        ------
        MPCSolverError
            If a solve fails and ``on_failure="raise"``; with ``"nan"`` the agent is
            reported as failed (``Response.failed``) instead.
        """
        if noise is not None or disturbance is not None:
            return _reference_loop(self, plant, reference, duration, x0, q_bound=q_bound, qd_bound=qd_bound,
                            noise=noise, disturbance=disturbance)
        duration = positive_scalar("duration", duration)
        bounds = np.array([positive_scalar("q_bound", q_bound)] * 2 + [positive_scalar("qd_bound", qd_bound)] * 2)
        P = self.n_agents
        if not isinstance(plant, Plant):
            raise ValueError(f"plant must be a tsompc.plant.Plant; got {type(plant).__name__}")
        if not isinstance(reference, Trajectory):
            raise ValueError(f"reference must be a tsompc.trajectories.Trajectory (e.g. step()); "
                             f"got {type(reference).__name__}")
        if plant.n_plants not in (1, P):
            raise ValueError(f"plant holds {plant.n_plants} arms but the controller drives {P} loops")
        if abs(plant.Ts - self.Ts) > 1e-15 * self.Ts:
            raise ValueError(f"plant.Ts = {plant.Ts} differs from the controller's Ts = {self.Ts}")
        Ts = self.Ts
        K = loop_samples(duration, Ts, P, self.preview)
        Rref, _ = reference.sample(Ts, K + self.preview + 1)
        x = np.zeros((P, 4)) if x0 is None else as_batch("x0", x0, 4)
        x = kernel_rows(x, (P, 4))
        pparams = np.ascontiguousarray(np.array([a.params for a in plant.arms]))
        X = np.empty((P, K + 1, 4))
        U = np.zeros((P, K, 2))
        diverged_at = np.full(P, -1)
        failed_at = np.full(P, -1)
        status = np.zeros(P, np.int64)
        substeps, iters = _simulate(self._params, pparams, Rref, x, self.Q, self.R, Ts, self._method, self.u_max,
                                    self.max_iter, self.warm_start, self.on_failure == "nan", plant.rtol, plant.atol,
                                    plant.max_substeps, plant.integrator == "euler", K, bounds, X, U, diverged_at,
                                    failed_at, status, self.prediction_step)
        plant.n_substeps += int(substeps)
        self.n_iterations += int(iters)
        if self.on_failure == "raise" and np.any(status != _OK):
            _raise_status(status, None, self.max_iter, None)
        self.n_solves += P * K
        t = np.arange(K + 1) * Ts
        return Response(t=t, x=X, u=U, r=Rref[:K + 1].copy(), diverged=diverged_at >= 0, diverged_at=diverged_at,
                        failed=failed_at >= 0, failed_at=failed_at)


# --------------------------------------------------------------------------------------
# Functions exposing the compiled pieces (for tests and the book)
def model_matrices(arm: TwoLinkArm, x, Ts: float = 0.01, discretization: str = "zoh"):
    """``Ad, Bd`` of Eq 3 at the states ``x`` (..., 4), computed by the engine's compiled kernel.

    The engine's counterpart of ``discretize(*lpv_matrices(arm, x), Ts, discretization)``
    (:mod:`tsompc.lpv`), which it equals to rounding.
    """
    _, _, arms, _, Ts, _, discretization, _ = mpc_design(np.ones(4), np.zeros(2), arm, 1, Ts, 1.0,
                                                         discretization)
    if len(arms) != 1:
        raise ValueError("model_matrices takes one arm")
    x = finite_array("x", x, (4,))
    lead = x.shape[:-1]
    xf = np.ascontiguousarray(x.reshape(-1, 4))
    Ad, Bd = np.empty((xf.shape[0], 4, 4)), np.empty((xf.shape[0], 4, 2))
    for i in range(xf.shape[0]):
        _discrete_model(arms[0].params, xf[i], Ts, _method_index(discretization), Ad[i], Bd[i])
    return Ad.reshape(lead + (4, 4)), Bd.reshape(lead + (4, 2))


def condensed_qp(arm: TwoLinkArm, x, r, Q, R, Ts: float = 0.01, discretization: str = "zoh"):
    """Hessian ``H`` (n, n) and gradient ``g`` (n,) of the condensed QP for one agent.

    ``Hp = len(r) - 1``; the QP is ``min 1/2 U^T H U + g^T U`` (Eq 6 divided by 2, up to
    a constant) with ``U = [u_0, ..., u_{Hp-1}]`` stacked.
    """
    Qd, Rd, arms, _, Ts, _, discretization, P = mpc_design(Q, R, arm, 1, Ts, 1.0, discretization)
    if P != 1:
        raise ValueError("condensed_qp takes one design (Q (4,), R (2,), one arm)")
    r = np.asarray(r, dtype=float)
    x, r = check_window(x, r, 1, max(r.shape[0] - 1, 0) if r.ndim == 2 else 0)
    Hp = r.shape[0] - 1
    if Hp < 1:
        raise ValueError(f"r must hold at least 2 rows (horizon >= 1); got {r.shape}")
    A, B, G, QG, H, g = _workspace(Hp)[:6]
    _discrete_model(arms[0].params, x[0], Ts, _method_index(discretization), A, B)
    _condense(A, B, x[0], r, Qd[0], Rd[0], G, QG, H, g)
    return H, g


def solve_box_qp(H, g, u_max: float, x0=None, max_iter: int = _MAX_ITER):
    """Minimise ``1/2 x^T H x + g^T x`` subject to ``-u_max <= x <= u_max`` (the engine's solver,
    :func:`tsompc.qp.box_qp`).

    Parameters
    ----------
    H : array_like, shape (n, n)
        Symmetric positive definite; symmetric to a relative tolerance
        ``max |H - H^T| <= 1e-10 max |H|`` (only its upper triangle is used).
    g : array_like, shape (n,)
    u_max : float
    x0 : array_like, shape (n,), optional
        Starting guess (clipped into the box); default: the clipped unconstrained minimiser.
    max_iter : int, optional

    Returns
    -------
    x : ndarray, shape (n,)
    iterations : int

    Raises
    ------
    ValueError
        If the shapes disagree, an input is not finite, or ``H`` is not symmetric.
    MPCSolverError
        At the iteration cap, or if ``H`` is not positive definite.
    """
    u_max = positive_scalar("u_max", u_max)
    x, it, status = _solve_box_qp(H, g, -u_max, u_max, x0, max_iter)
    _raise_status(np.array([status]), None, max_iter, None)
    return x, it


# --------------------------------------------------------------------------------------
# Agreement with the CVXPY reference
def agreement_cases(n_cases: int = 200, seed: int = 0, horizon: int = 10, n_references: int = 10,
                    u_max: float = 500.0) -> list[dict]:
    """Random MPC problems for comparing the engines, in ``n_references`` groups sharing a reference.

    Each case has a random state (``|q| <= pi``, ``|qd| <= 20`` rad/s), state weights drawn
    log-uniformly in the paper's box ``[0.1, 50]``, input weights zero in a third of the
    cases and otherwise log-uniform in ``[1e-6, 50]``, and a model arm with length and mass
    errors in ``[-50 %, +50 %]`` (a quarter of them exactly at a corner ``(+-0.5, +-0.5)``).
    A third of the states lie close to the reference (small, unconstrained moves); a third
    are far from it (1 to pi rad and 20 to 100 rad/s away) with ``R <= 1e-3``, so that
    moves reach the ``u_max`` bound; the rest are drawn at random.  Even groups preview a
    set point, odd groups a moving reference (angles and rates of a random sinusoid).

    Returns
    -------
    list of dict
        One dict per group with ``x`` (m, 4), ``r`` (horizon + 1, 4), ``Q`` (m, 4), ``R`` (m, 2),
        ``arms`` (list of m TwoLinkArm), ``length_error`` and ``mass_error`` (m,).
    """
    n_cases = positive_int("n_cases", n_cases)
    n_references = positive_int("n_references", n_references)
    horizon = positive_int("horizon", horizon)
    rng = np.random.default_rng(seed)
    sizes = np.full(n_references, n_cases // n_references)
    sizes[: n_cases % n_references] += 1
    t = np.arange(horizon + 1) * 0.01
    groups = []
    for gi, m in enumerate(sizes):
        if m == 0:
            continue
        if gi % 2 == 0:
            q = np.broadcast_to(rng.uniform(-np.pi, np.pi, 2), (horizon + 1, 2))
            r = np.c_[q, np.zeros((horizon + 1, 2))]
        else:
            amp, w = rng.uniform(0.2, 1.5, 2), rng.uniform(0.5, 6.0, 2)
            ph, off = rng.uniform(0, 2 * np.pi, 2), rng.uniform(-1.0, 1.0, 2)
            arg = np.outer(t, w) + ph
            r = np.c_[off + amp * np.sin(arg), amp * w * np.cos(arg)]
        kind = rng.integers(0, 3, m)                     # 0 near, 1 far with small R, 2 random
        x = np.c_[rng.uniform(-np.pi, np.pi, (m, 2)), rng.uniform(-20.0, 20.0, (m, 2))]
        near, far = kind == 0, kind == 1
        x[near] = r[0] + np.c_[rng.normal(0, 0.01, (near.sum(), 2)), rng.normal(0, 0.05, (near.sum(), 2))]
        sign = rng.choice([-1.0, 1.0], (far.sum(), 4))
        x[far] = r[0] + sign * np.c_[rng.uniform(1.0, np.pi, (far.sum(), 2)), rng.uniform(20.0, 100.0, (far.sum(), 2))]
        qa, qv = np.exp(rng.uniform(np.log(0.1), np.log(50.0), (2, m)))
        R = np.exp(rng.uniform(np.log(1e-6), np.log(50.0), (m, 2)))
        R[kind == 1] = np.minimum(R[kind == 1], 1e-3)
        R[rng.random(m) < 1 / 3] = 0.0
        err = rng.uniform(-0.5, 0.5, (m, 2))
        corner = rng.random(m) < 0.25
        err[corner] = rng.choice([-0.5, 0.5], (corner.sum(), 2))
        arms = [TwoLinkArm().perturbed(length_error=e[0], mass_error=e[1]) for e in err]
        groups.append({"x": x, "r": r, "Q": np.c_[qa, qa, qv, qv], "R": R, "arms": arms,
                       "length_error": err[:, 0], "mass_error": err[:, 1]})
    return groups


def compare_engines(cases: list[dict], discretization: str = "zoh", u_max: float = 500.0, horizon: int = 10):
    """First moves of :class:`tsompc.mpc.CvxpyMPC` and :class:`CondensedMPC` on the same problems.

    Parameters
    ----------
    cases : list of dict
        Groups as returned by :func:`agreement_cases`.
    discretization, u_max, horizon
        As for the controllers.

    Returns
    -------
    pandas.DataFrame
        One row per case: ``u1_cvxpy, u2_cvxpy, u1_fast, u2_fast``, ``rel_diff`` (largest
        difference of the first moves over the larger CVXPY component, floor 1e-6 N m),
        ``saturated`` (a first-move component at the bound), ``active_bounds`` (how many of
        the ``2 Hp`` planned moves are at a bound), ``R_zero``,
        ``length_error``, ``mass_error``, ``iterations`` (active-set iterations, cold start).
    """
    import pandas as pd

    from .mpc import CvxpyMPC

    rows = []
    for grp in cases:
        kw = dict(arm=grp["arms"], horizon=horizon, u_max=u_max, discretization=discretization)
        ref = CvxpyMPC(grp["Q"], grp["R"], **kw)
        fast = CondensedMPC(grp["Q"], grp["R"], **kw)
        uc = ref.plan(grp["x"], grp["r"])[:, 0]
        plan = fast.plan(grp["x"], grp["r"])
        its = []
        uf = np.empty_like(uc)
        for p in range(len(grp["x"])):         # one at a time, to count each agent's iterations
            one = CondensedMPC(grp["Q"][p], grp["R"][p], arm=grp["arms"][p], horizon=horizon, u_max=u_max,
                               discretization=discretization)
            uf[p] = one.plan(grp["x"][p], grp["r"])[0, 0]
            its.append(one.n_iterations)
        if not np.array_equal(uf, plan[:, 0]):
            raise AssertionError("the batched fast engine differs from one-at-a-time solves")
        diff = np.abs(uf - uc).max(axis=1) / np.maximum(np.abs(uc).max(axis=1), 1e-6)
        rows.append(pd.DataFrame({
            "u1_cvxpy": uc[:, 0], "u2_cvxpy": uc[:, 1], "u1_fast": uf[:, 0], "u2_fast": uf[:, 1],
            "rel_diff": diff, "saturated": np.any(np.abs(uf) >= u_max * (1 - 1e-12), axis=1),
            "active_bounds": np.sum(np.abs(plan) >= u_max * (1 - 1e-12), axis=(1, 2)),
            "R_zero": np.all(grp["R"] == 0, axis=1), "length_error": grp["length_error"],
            "mass_error": grp["mass_error"], "iterations": its}))
    return pd.concat(rows, ignore_index=True)
