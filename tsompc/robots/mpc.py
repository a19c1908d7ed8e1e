"""LPV-MPC (Eq 2-6) for an n-joint robot with gravity: a CVXPY reference and a compiled engine.

    mpc = RobotMPC(robot, Q, R)                    # Q (2n,) or (P, 2n), R (n,) or (P, n)
    u = mpc.control(x, r)                          # x (P, 2n), r (Hp + 1, 2n) -> u (P, n)
    resp = mpc.simulate(RobotPlant(robot), robot_step(robot))     # the closed loop, compiled
    ref = CvxpyRobotMPC(robot, Q, R)               # the same problem in CVXPY (Clarabel)

The LPV form of Eq 2 for ``n`` joints.  With ``x = [q, qd]`` the dynamics
``M(q) qdd + C(q, qd) qd + g(q) = u`` are ``xdot = A(x) x + B(x) (u - g(q))`` with
``A = [[0, I], [0, -M^-1 C]]`` and ``B = [[0], [M^-1]]``.  At sample ``k`` the controller freezes
``A``, ``B`` and ``g`` at the measured state and discretises exactly (zero-order hold, Eq 3):
``x_{i+1} = A_d x_i + B_d (u_i - g_k)``.  Eq 6 becomes

.. math::

    \\min_U \\sum_{i=1}^{H_p} (x_i - r_i)^\\top Q (x_i - r_i)
        + \\sum_{i=0}^{H_p-1} (u_i - u_c)^\\top R (u_i - u_c)
    \\quad\\text{s.t.}\\quad -u_{max} \\le u_i \\le u_{max}\\ \\text{(per joint)},

with the torque ``u`` itself the decision variable (so the robot's per-joint limits are a plain
box) and ``u_c`` the torque the input weight is centred on.  How gravity enters is the
``gravity`` argument (:data:`GRAVITY_MODES`):

* ``"feedforward"`` (default): ``u_c = g(q_k)``.  This *is* gravity feed-forward with the LPV
  model on the rest: with ``u = g(q_k) + v`` the model is ``x_{i+1} = A_d x_i + B_d v_i``, the
  input weight penalises ``v`` and the box on ``v`` is the robot's box shifted by ``g(q_k)``; a
  set point at rest is an equilibrium of the predicted motion at zero cost for any ``R``.
* ``"affine"``: ``u_c = 0``: gravity an affine term ``-B_d g_k`` of the prediction model, the
  input weight on the whole torque.  With ``R > 0`` the optimum trades holding torque against
  angle error, so the loop settles off its set point.
* ``"ignore"``: the model has no gravity (``g_k = 0``, ``u_c = 0``): the paper's LPV model applied
  as printed to a robot under gravity.

The default was chosen by the experiment of ``benchmarks/robots_step.py``: the step of every
joint by +1 rad on the UR5 under gravity, Q = 50 (angles) / 0.1 (rates), the final angle error
after 3 s.  With R = 0 "feedforward" and "affine" are the same problem (both 2e-15 rad) and
"ignore" stops 0.012 rad short (ur5-3; 0.013 rad ur5-6); with R = 1e-4 the errors are 1e-15,
1.6e-3 and 0.06 rad, with R = 1e-3 5e-6 (still converging), 0.127 and 0.25 rad.  Only the
feed-forward reading settles on the set point for every R, at no extra cost per step.

The engine condenses Eq 6 into a box QP in ``n Hp`` torques, ``H = Gamma^T Q Gamma + R``,
``g = Gamma^T Q (free - r) - R u_c`` with the free response ``free_i = A_d free_{i-1} - B_d g_k``,
and solves it exactly with the package's one box-QP solver (:func:`tsompc.qp.box_qp`, shared with
:mod:`tsompc.condensed`), with per-variable bounds.

State limits (``rate_limits``, ``position_limits``).  The predicted state is affine in the torques,
``x_i = free_i + sum_{j<i} A_d^{i-1-j} B_d u_j``, so a limit ``lo <= x_i[s] <= hi`` on a rate or an
angle over the horizon is a pair of linear rows ``A U <= b`` of the condensed QP.  They are softened
by an exact (l1) penalty (:data:`RATE_PENALTY` per unit violation, as the slacks of
:class:`CvxpyRobotMPC`): where the hard problem is feasible and the penalty exceeds its multipliers
the plan is the hard problem's, and where it is not (a state already past a limit: the model is
frozen and the torques bounded) the QP still has its unique minimiser, counted in ``n_softened``.
:func:`tsompc.qp.soft_qp` solves it, warm-started in a closed loop from the previous plan and its
active limits shifted by one sample; ``tests/test_robots_mpc_limits.py`` checks it against DAQP (the
hard problem, 100 random states per robot, a 7-joint Panda among them: first moves to 1e-6 of the
torque bound, every multiplier far below the penalty) and CVXPY (the soft problem).
``benchmarks/robots_step.py`` measures its cost against CVXPY's.

``M``, ``C`` and ``g`` come from the compiled fast path
(:mod:`tsompc.robots.fast`); ``A_d``, ``B_d`` from the ``phi`` functions of ``Z = -Ts M^-1 C``:
``A_d = [[I, Ts phi_1(Z)], [0, e^Z]]``, ``B_d = [[Ts^2 phi_2(Z)], [Ts phi_1(Z)]] M^-1``.  The
CVXPY reference takes M, C and g from pinocchio and ``A_d``, ``B_d`` from
:func:`tsompc.lpv.discretize` (SciPy's ``expm``), so the two share no code but the problem.

Only the exact zero-order-hold discretisation is offered here (the paper's variants of Eq 3 are
studied on the two-link arm, :mod:`tsompc.condensed`, which stays the engine of the paper's case:
on that arm this general engine gives the same closed loop to 3e-12 but costs about 2.8 times as
much per agent-step, beyond the 1.3x allowed, ``benchmarks/robots_step.py`` and ``benchmarks/mpc_step.py``;
the two engines share the QP solver and the plant's integrator, :func:`tsompc.plant.zoh_dopri`).
"""

from __future__ import annotations

import numba
import numpy as np

from .._validation import finite_array, kernel_rows, positive_int, positive_scalar, sample_time
from ..arm import TORQUE_LIMIT
from ..closed_loop import Response, loop_samples
# the package's one box-QP solver (shared with the two-link engine) and its soft-constrained sibling
from ..qp import DEPENDENT as _DEPENDENT, MAXITER as _MAXITER, NOT_PD as _NOT_PD, OK as _OK, _MAX_ITER
from ..qp import TIGHT_LAMBDA_TOL, box_qp, chol_solve, clip_start, soft_qp, soft_start, soft_workspace
from ..mpc import CLARABEL_OPTIONS, MAX_HORIZON, MAX_WEIGHT, MPCSolverError
from ..trajectories import Trajectory
from .fast import _terms, cholesky_lower, workspace as _dyn_workspace
from .model import Robot
from .plant import RobotPlant, robot_dopri_zoh

__all__ = ["RobotMPC", "CvxpyRobotMPC", "GRAVITY_MODES", "RATE_PENALTY", "state_limits", "robot_condensed_qp", "robot_mpc_design",
           "robot_model_matrices",
           "torque_limits"]

#: How the MPC treats gravity (see the module docstring).
GRAVITY_MODES = ("feedforward", "affine", "ignore")


def torque_limits(robot: Robot, u_max=None) -> np.ndarray:
    """Per-joint torque bounds (n,): the robot's effort limits, or ``u_max`` (a number or (n,)) in
    ``(0, TORQUE_LIMIT]`` N m; ``ValueError`` naming ``u_max`` otherwise."""
    n = robot.dof
    if u_max is None:
        return np.ascontiguousarray(robot.u_max, dtype=float)
    u = finite_array("u_max", u_max)
    if u.ndim == 0:
        u = np.full(n, float(u))
    if u.shape != (n,):
        raise ValueError(f"u_max must be a number or one bound per joint, shape ({n},); got shape {u.shape}")
    if np.any(u <= 0) or np.any(u > TORQUE_LIMIT):
        raise ValueError(f"u_max must lie in (0, {TORQUE_LIMIT:g}] N m for every joint; got {u.tolist()}")
    return np.ascontiguousarray(u)


def robot_mpc_design(robot, Q, R, horizon, Ts, u_max, gravity):
    """Validate a design; returns ``(Q (P, 2n), R (P, n), horizon, Ts, u_max (n,), gravity, P)``."""
    if not isinstance(robot, Robot):
        raise ValueError(f"robot must be a tsompc.robots.Robot; got {type(robot).__name__}")
    n = robot.dof
    Q = finite_array("Q", Q, (2 * n,))
    R = finite_array("R", R, (n,))
    for name, w in (("Q", Q), ("R", R)):
        if w.ndim > 2:
            raise ValueError(f"{name} must have shape ({w.shape[-1]},) or (P, {w.shape[-1]}); got {w.shape}")
        if np.any(w > MAX_WEIGHT):
            raise ValueError(f"{name} must be at most MAX_WEIGHT = {MAX_WEIGHT:g} in every entry; got {w.tolist()!r}")
    if np.any(Q <= 0):
        raise ValueError(f"Q (the diagonal of the state weight, 2n = {2 * n} entries) must be > 0 in every entry; "
                         f"got {Q.tolist()!r}")
    if np.any(R < 0):
        raise ValueError(f"R (the diagonal of the input weight, n = {n} entries) must be >= 0; got {R.tolist()!r}")
    sizes = {s for s in (Q.shape[0] if Q.ndim == 2 else 1, R.shape[0] if R.ndim == 2 else 1) if s != 1}
    if len(sizes) > 1:
        raise ValueError(f"Q and R disagree on the number of agents: {sorted(sizes)}")
    P = sizes.pop() if sizes else 1
    Q = kernel_rows(Q.reshape(-1, 2 * n), (P, 2 * n))
    R = kernel_rows(R.reshape(-1, n), (P, n))
    horizon = positive_int("horizon", horizon)
    if horizon > MAX_HORIZON:
        raise ValueError(f"horizon must be an integer in [1, {MAX_HORIZON}] (MAX_HORIZON); got {horizon}")
    Ts = sample_time(Ts)
    if gravity not in GRAVITY_MODES:
        raise ValueError(f"gravity must be one of {GRAVITY_MODES}; got {gravity!r}")
    return Q, R, horizon, Ts, torque_limits(robot, u_max), gravity, P


def _window(robot, x, r, P, horizon):
    n2 = 2 * robot.dof
    x = finite_array("x", x, (n2,))
    if x.ndim == 1:
        x = x[None, :]
    if x.shape != (P, n2):
        raise ValueError(f"x has the wrong shape; expected ({P}, {n2}), got {x.shape}")
    r = finite_array("r", r, (n2,))
    if r.shape != (horizon + 1, n2):
        raise ValueError(f"r has the wrong shape; expected ({horizon + 1}, {n2}) (the reference from k to "
                         f"k + horizon), got {r.shape}")
    return np.ascontiguousarray(x), np.ascontiguousarray(r)


# --------------------------------------------------------------------------------------
# compiled pieces
@numba.njit(cache=True)
def _matmul(A, B, out):
    n, m, p = A.shape[0], A.shape[1], B.shape[1]
    for i in range(n):
        for j in range(p):
            s = 0.0
            for k in range(m):
                s += A[i, k] * B[k, j]
            out[i, j] = s


@numba.njit(cache=True)
def _phi012(Z, P0, P1, P2, W, T):
    """``P0 = e^Z``, ``P1 = phi_1(Z)``, ``P2 = phi_2(Z)`` of an n x n matrix (scaling and squaring, as
    :func:`tsompc.condensed._phi012`)."""
    n = Z.shape[0]
    nrm = 0.0
    for j in range(n):
        s = 0.0
        for i in range(n):
            s += abs(Z[i, j])
        nrm = max(nrm, s)
    sq = 0
    while nrm > 0.25 and sq < 1000:
        nrm *= 0.5
        sq += 1
    sc = 0.5 ** sq
    for i in range(n):
        for j in range(n):
            W[i, j] = Z[i, j] * sc
    K = 10
    c = 1.0
    for j in range(2, K + 3):
        c /= j
    for i in range(n):
        for j in range(n):
            P2[i, j] = c if i == j else 0.0
    for j in range(K - 1, -1, -1):
        c *= j + 3
        _matmul(W, P2, T)
        for a in range(n):
            for b in range(n):
                P2[a, b] = T[a, b] + (c if a == b else 0.0)
    _matmul(W, P2, P1)
    for a in range(n):
        P1[a, a] += 1.0
    _matmul(W, P1, P0)
    for a in range(n):
        P0[a, a] += 1.0
    for _ in range(sq):
        _matmul(P0, P2, T)
        for a in range(n):
            for b in range(n):
                P2[a, b] = 0.25 * (T[a, b] + P1[a, b] + P2[a, b])
        _matmul(P0, P1, T)
        for a in range(n):
            for b in range(n):
                P1[a, b] = 0.5 * (T[a, b] + P1[a, b])
        _matmul(P0, P0, T)
        for a in range(n):
            for b in range(n):
                P0[a, b] = T[a, b]


@numba.njit(cache=True)
def _model_ws(n):
    return (_dyn_workspace(n), np.empty((n, n)), np.empty((n, n)), np.empty((n, n)), np.empty((n, n)),
            np.empty((n, n)), np.empty((n, n)), np.empty((n, n)), np.empty((n, n)), np.empty((n, n)))


@numba.njit(cache=True)
def _discrete_model(dyn, grav, x, Ts, mode, Ad, Bd, w, gk, mws):
    """``Ad`` (2n, 2n), ``Bd`` (2n, n), the affine term ``w = -Bd g_k`` (2n,) and ``g_k`` (n,) of the
    model frozen at ``x`` (``g_k = 0`` for ``mode == 2``, "ignore").  False if M is not PD."""
    dws, M, C, Minv, Z, P0, P1, P2, W, T = mws
    n = dyn.shape[0]
    _terms(dyn, grav, x[:n], x[n:], M, C, gk, dws)
    if mode == 2:
        for i in range(n):
            gk[i] = 0.0
    # Cholesky of M (lower, in W), then Minv column by column
    for i in range(n):
        for j in range(n):
            W[i, j] = M[i, j]
    if not cholesky_lower(W, n):
        return False
    for c in range(n):
        for i in range(n):
            t = 1.0 if i == c else 0.0
            for j in range(i):
                t -= W[i, j] * Minv[j, c]
            Minv[i, c] = t / W[i, i]
        for i in range(n - 1, -1, -1):
            t = Minv[i, c]
            for j in range(i + 1, n):
                t -= W[j, i] * Minv[j, c]
            Minv[i, c] = t / W[i, i]
    _matmul(Minv, C, T)
    for i in range(n):
        for j in range(n):
            Z[i, j] = -Ts * T[i, j]
    _phi012(Z, P0, P1, P2, W, T)
    for i in range(2 * n):
        for j in range(2 * n):
            Ad[i, j] = 0.0
    for i in range(n):
        Ad[i, i] = 1.0
        for j in range(n):
            Ad[i, n + j] = Ts * P1[i, j]
            Ad[n + i, n + j] = P0[i, j]
    _matmul(P2, Minv, T)
    _matmul(P1, Minv, W)
    for i in range(n):
        for j in range(n):
            Bd[i, j] = Ts * Ts * T[i, j]
            Bd[n + i, j] = Ts * W[i, j]
    for i in range(2 * n):
        s = 0.0
        for j in range(n):
            s += Bd[i, j] * gk[j]
        w[i] = -s
    return True


@numba.njit(cache=True)
def _free_step(Ad, w, xf, xn):
    """One step of the free response, ``xf <- Ad xf + w`` in place (``xn`` scratch): the prediction without inputs
    that both the condensed gradient (:func:`_condense`) and the limit rows (:func:`_limit_rows`) walk along."""
    nx = xf.shape[0]
    for a in range(nx):
        s = w[a]
        for c in range(nx):
            s += Ad[a, c] * xf[c]
        xn[a] = s
    for a in range(nx):
        xf[a] = xn[a]


@numba.njit(cache=True)
def _condense(Ad, Bd, w, x, r, q, rw, uc, G, QR, P, H, g, xf, xn, mirror):
    """``H`` (N, N) and ``g`` (N,) of the condensed QP, ``N = n Hp``; see the module docstring.

    ``G_m = A_d^m B_d``.  ``QR`` (2, nx, N) holds ``GR = [G_{Hp-1} ... G_0]`` (blocks reversed) and ``Q GR``,
    whose contiguous rows make the products ``G_i^T Q G_j`` (rows of ``P``, (2, N), two at a time) and the
    gradient's ``G_m^T e_i`` vector loops; each entry is its sum over the state in the state's order.  The
    block ``(j, l)``, ``j <= l``, of ``H`` is ``sum_{T <= Hp-1-l} G_{T+l-j}^T Q G_T``, the block below and to
    its right plus one product (the sum in the order of ``T``); only the upper triangle is summed, and mirrored
    if ``mirror`` (the box solver reads whole rows of ``H``; the soft one, :func:`tsompc.qp.soft_qp`, its upper
    triangle only)."""
    Hp = G.shape[0]
    nx, nu = Bd.shape
    N = Hp * nu
    QGs = QR[0]
    GR = QR[1]
    P0 = P[0]
    P1 = P[1]
    for a in range(nx):
        for b in range(nu):
            G[0, a, b] = Bd[a, b]
    n = nx // 2                                       # A_d = [[I, Ts phi_1], [0, e^Z]]: the sums skip its zeros
    for m in range(1, Hp):                            # (exactly: adding a zero product to a sum changes no bit)
        Gp = G[m - 1]
        Gm = G[m]
        for a in range(nx):
            Ada = Ad[a, n:]
            for b in range(nu):
                s = 0.0 + Gp[a, b] if a < n else 0.0
                for c in range(n):
                    s += Ada[c] * Gp[n + c, b]
                Gm[a, b] = s
    for c in range(nx):                               # GR[c] = [G_{Hp-1} ... G_0][c], blocks reversed, and
        qc = q[c]                                     # QGs[c] = q_c GR[c]
        Qc = QGs[c]
        Rc = GR[c]
        for m in range(Hp):
            o = (Hp - 1 - m) * nu
            for b in range(nu):
                v = G[m, c, b]
                Rc[o + b] = v
                Qc[o + b] = qc * v
    # H row block j = Hp-1-i, two rows at a time: P_a[(Hp-1-T) nu + b - j nu] = (G_i^T Q G_T)[a, b] for T <= i
    # (the loops run over slices from index 0: measured 3x faster than over the offset range)
    for i in range(Hp):
        j = Hp - 1 - i
        lo = j * nu
        L = N - lo
        P0 = P[0, :L]
        P1 = P[1, :L]
        for a in range(0, nu, 2):
            two = a + 1 < nu
            for k in range(L):
                P0[k] = 0.0
                P1[k] = 0.0
            for c in range(nx):
                Qc = QGs[c, lo:]
                e0 = G[i, c, a]
                e1 = G[i, c, a + 1] if two else 0.0
                for k in range(L):
                    t = Qc[k]
                    P0[k] += e0 * t
                    P1[k] += e1 * t
            for e in range(2 if two else 1):
                Pr = P0 if e == 0 else P1
                Hr = H[lo + a + e, lo:]
                if j < Hp - 1:
                    Hn = H[lo + a + e + nu, lo + nu:]
                    for k in range(L - nu):
                        Hr[k] = Hn[k] + Pr[k]
                for k in range(L - nu, L):
                    Hr[k] = Pr[k]
    for a in range(N if mirror else 0):               # the soft solver reads the upper triangle only
        for b in range(a + 1, N):
            H[b, a] = H[a, b]
    for j in range(Hp):
        for a in range(nu):
            H[j * nu + a, j * nu + a] += rw[a]
    for k in range(Hp * nu):
        g[k] = 0.0
    for a in range(nx):
        xf[a] = x[a]
    for i in range(1, Hp + 1):                        # g[j nu + b] += (G_{i-1-j}^T e_i)[b], e_i = Q (free_i - r_i)
        _free_step(Ad, w, xf, xn)
        for a in range(nx):
            xn[a] = q[a] * (xf[a] - r[i, a])
        L = i * nu
        off = (Hp - i) * nu
        t = P0[:L]
        for k in range(L):
            t[k] = 0.0
        for a in range(nx):
            ea = xn[a]
            row = GR[a, off:off + L]
            for k in range(L):
                t[k] += row[k] * ea
        gl = g[:L]
        for k in range(L):
            gl[k] += t[k]
    for j in range(Hp):
        for a in range(nu):
            g[j * nu + a] -= rw[a] * uc[a]


@numba.njit(cache=True)
def _workspace(n, Hp):
    nx = 2 * n
    N = n * Hp
    return (_model_ws(n), np.empty((nx, nx)), np.empty((nx, n)), np.empty(nx), np.empty(n), np.empty((Hp, nx, n)),
            np.empty((2, nx, N)), np.empty((2, N)), np.empty((N, N)), np.empty(N), np.empty(nx), np.empty(nx),
            np.empty(N), np.empty(N, np.int8), np.empty(N, np.int64), np.empty(N), np.empty((N, N)), np.empty(N),
            np.empty(N), np.empty(N, np.int64), np.empty(N), np.empty(N))


@numba.njit(cache=True)
def _solve_agent(dyn, grav, x, r, q, rw, Ts, mode, umax, max_iter, warm, has_warm, plan, ws):
    """One MPC solve: model, condensing, QP; writes the plan (n Hp,) and returns (status, iterations)."""
    mws, Ad, Bd, w, gk, G, QR, P, H, g, xf, xn, xs, st, idx, rhs, L, y, guess, bidx, lo, hi = ws
    n = dyn.shape[0]
    N = g.shape[0]
    if not _discrete_model(dyn, grav, x, Ts, mode, Ad, Bd, w, gk, mws):
        return _NOT_PD, 0
    uc = gk if mode == 0 else np.zeros(n)
    _condense(Ad, Bd, w, x, r, q, rw, uc, G, QR, P, H, g, xf, xn, True)
    for i in range(N):
        hi[i] = umax[i % n]
        lo[i] = -hi[i]
    if has_warm:
        for i in range(N - n):
            xs[i] = warm[i + n]
        for i in range(N - n, N):
            xs[i] = warm[i]
        clip_start(xs, lo, hi, st)
        status, it = box_qp(H, g, lo, hi, xs, st, max_iter, idx, rhs, L, y, bidx, TIGHT_LAMBDA_TOL)
    else:
        for i in range(N):
            idx[i] = i
            rhs[i] = -g[i]
        if not chol_solve(H, idx, N, rhs, L, y):
            return _NOT_PD, 0
        for i in range(N):
            xs[i] = y[i]
        if clip_start(xs, lo, hi, st):
            status, it = box_qp(H, g, lo, hi, xs, st, max_iter, idx, rhs, L, y, bidx, TIGHT_LAMBDA_TOL)
        else:
            status, it = _OK, 1
    for i in range(N):
        plan[i] = xs[i]
    return status, it


@numba.njit(cache=True)
def _limit_rows(Ad, w, G, x, cidx, clo, chi, AT, b, xf, xn):
    """The softened state limits as rows ``A U <= b`` of the condensed torques ``U``, ``A`` by columns
    (``AT`` = ``A^T``, (N, m): the layout of :func:`tsompc.qp.soft_qp`).

    Row ``2 ((i - 1) nc + c)`` is the upper limit ``x_i[cidx[c]] <= chi[c]`` of the prediction
    ``x_i = free_i + sum_{j<i} G_{i-1-j} u_j`` (``i = 1..Hp``), the next row the lower limit."""
    Hp, nx, n = G.shape
    nc = cidx.shape[0]
    for a in range(nx):
        xf[a] = x[a]
    for i in range(1, Hp + 1):
        _free_step(Ad, w, xf, xn)
        for c in range(nc):
            sidx = cidx[c]
            up = 2 * ((i - 1) * nc + c)
            b[up] = chi[c] - xf[sidx]
            b[up + 1] = xf[sidx] - clo[c]
    m = 2 * nc * Hp
    step = 2 * nc                                     # the rows of one sample
    for v in range(n):                                # the column of u_0[v]: G_{i-1}[cidx, v] at sample i
        col = AT[v]
        for i in range(1, Hp + 1):
            Gm = G[i - 1]
            for c in range(nc):
                up = 2 * ((i - 1) * nc + c)
                coef = Gm[cidx[c], v]
                col[up] = coef
                col[up + 1] = -coef
    for j in range(1, Hp):                            # the column of u_j[v] is that of u_{j-1}[v] one sample on
        for v in range(n):
            src = AT[(j - 1) * n + v, :m - step]
            col = AT[j * n + v]
            for up in range(step):                    # sample 1 ... j: u_j does not reach them
                col[up] = 0.0
            dst = col[step:m]
            for k in range(m - step):
                dst[k] = src[k]


@numba.njit(cache=True)
def _cworkspace(n, Hp, m):
    N = n * Hp
    return (np.empty((N, m)), np.empty(m), np.empty(m), np.zeros(m, np.int8), np.empty(m), soft_workspace(N, m))


@numba.njit(cache=True)
def _solve_agent_soft(dyn, grav, x, r, q, rw, Ts, mode, umax, max_iter, warm, has_warm, plan, ws, cidx, clo, chi,
                      penalty, cprev, cws):
    """One MPC solve with the softened state limits: model, condensing, limit rows, :func:`tsompc.qp.soft_qp`.

    Writes the plan (n Hp,) and the working set to ``cprev`` (m + n Hp,): the rows' states, then the torques'
    bound states (read first as the previous solve's, for the warm start: both one sample on); returns
    (status, iterations, rows violated at the solution)."""
    mws, Ad, Bd, w, gk, G, QR, P, H, g, xf, xn, xs, st, idx, rhs, L, y, guess, bidx, lo, hi = ws
    AT, b, rho, cst, lam, sws = cws
    n = dyn.shape[0]
    N = g.shape[0]
    m = b.shape[0]
    nc = cidx.shape[0]
    if not _discrete_model(dyn, grav, x, Ts, mode, Ad, Bd, w, gk, mws):
        return _NOT_PD, 0, 0
    uc = gk if mode == 0 else np.zeros(n)
    _condense(Ad, Bd, w, x, r, q, rw, uc, G, QR, P, H, g, xf, xn, False)
    _limit_rows(Ad, w, G, x, cidx, clo, chi, AT, b, xf, xn)
    for i in range(N):
        hi[i] = umax[i % n]
        lo[i] = -hi[i]
    for k in range(m):
        rho[k] = penalty
    if has_warm:
        for i in range(N - n):
            guess[i] = warm[i + n]
        for i in range(N - n, N):
            guess[i] = warm[i]
        rows = 2 * nc
        for k in range(m - rows):                     # the previous working set, one sample on
            cst[k] = 1 if cprev[k + rows] == 1 else 0
        for k in range(m - rows, m):
            cst[k] = 1 if cprev[k] == 1 else 0
        for i in range(N - n):                        # and its bounds (the last sample's kept, as its torques)
            st[i] = cprev[m + i + n]
        for i in range(N - n, N):
            st[i] = cprev[m + i]
    else:
        # a cold start from the torques the input weight is centred on (gravity feed-forward: the plan
        # that holds the arm), where the rates stay near the state's, rather than from the unconstrained
        # minimiser, which violates most limits at once (measured: a quarter of the iterations)
        for i in range(N):
            guess[i] = uc[i % n]
        for k in range(m):
            cst[k] = 0
    start = soft_start(H, g, lo, hi, AT, b, rho, guess, True, xs, st, cst, sws, has_warm)
    if start == 0:
        return _NOT_PD, 0, 0
    status, it = soft_qp(H, g, lo, hi, AT, b, rho, xs, st, cst, max_iter, sws, lam)
    violated = 0
    for k in range(m):
        cprev[k] = cst[k]
        if cst[k] == 2:
            violated += 1
    for i in range(N):
        cprev[m + i] = st[i]
    for i in range(N):
        plan[i] = xs[i]
    return status, it, violated


@numba.njit(cache=True)
def _qp_data(dyn, grav, x, r, q, rw, Ts, mode, umax, cidx, clo, chi, H, g, lo, hi, AT, b):
    """The condensed QP of one agent: ``H, g``, the torque box ``lo, hi`` and the limit rows ``A, b``
    (``AT`` = ``A^T``)."""
    n = dyn.shape[0]
    Hp = r.shape[0] - 1
    mws, Ad, Bd, w, gk, G, QR, P, Hw, gw, xf, xn = _workspace(n, Hp)[:12]
    if not _discrete_model(dyn, grav, x, Ts, mode, Ad, Bd, w, gk, mws):
        return False
    uc = gk if mode == 0 else np.zeros(n)
    _condense(Ad, Bd, w, x, r, q, rw, uc, G, QR, P, H, g, xf, xn, True)
    _limit_rows(Ad, w, G, x, cidx, clo, chi, AT, b, xf, xn)
    for i in range(n * Hp):
        hi[i] = umax[i % n]
        lo[i] = -hi[i]
    return True


@numba.njit(cache=True)
def _solve_batch(dyn, grav, x, r, Q, R, Ts, mode, umax, max_iter, warm, has_warm, plans, status, iters, limits,
                 cstates, violated):
    """Every agent's solve; ``limits`` is None (the box QP; numba prunes the other branch, so that the
    limited solver is compiled only where it is used) or ``(cidx, clo, chi, penalty)``."""
    n = dyn.shape[0]
    Hp = r.shape[0] - 1
    ws = _workspace(n, Hp)
    if limits is None:
        for k in range(x.shape[0]):
            s, it = _solve_agent(dyn, grav, x[k], r, Q[k], R[k], Ts, mode, umax, max_iter, warm[k], has_warm[k],
                                 plans[k], ws)
            status[k] = s
            iters[k] = it
            violated[k] = 0
    else:
        cidx, clo, chi, penalty = limits
        cws = _cworkspace(n, Hp, 2 * cidx.shape[0] * Hp)
        for k in range(x.shape[0]):
            s, it, v = _solve_agent_soft(dyn, grav, x[k], r, Q[k], R[k], Ts, mode, umax, max_iter, warm[k],
                                         has_warm[k], plans[k], ws, cidx, clo, chi, penalty, cstates[k], cws)
            status[k] = s
            iters[k] = it
            violated[k] = v


@numba.njit(cache=True)
def _model_batch(dyn, grav, x, Ts, mode, Ad, Bd, w, gk):
    mws = _model_ws(dyn.shape[0])
    ok = True
    for k in range(x.shape[0]):
        ok &= _discrete_model(dyn, grav, x[k], Ts, mode, Ad[k], Bd[k], w[k], gk[k], mws)
    return ok


@numba.njit(cache=True)
def _simulate(dyn, grav, pdyn, pgrav, Rref, x0, Q, R, Ts, mode, umax, max_iter, use_warm, nan_on_failure, rtol,
              atol, max_substeps, K, bounds, X, U, diverged_at, failed_at, status_out, limits, violated):
    """The closed loop of :func:`tsompc.closed_loop.simulate` with this engine and a RobotPlant, compiled
    (as :func:`tsompc.condensed._simulate`); with state limits (``limits = (cidx, clo, chi, penalty)``,
    else None, the branch numba prunes) each solve is :func:`_solve_agent_soft`'s, and ``violated``
    (P,) counts the samples whose plan violates a limit."""
    P = x0.shape[0]
    n = dyn.shape[0]
    nx = 2 * n
    Hp = Rref.shape[0] - K - 1
    N = n * Hp
    ws = _workspace(n, Hp)
    if limits is None:
        m = 0
    else:
        m = 2 * limits[0].shape[0] * Hp
    cws = _cworkspace(n, Hp, m)
    cstates = np.zeros((P, m + N), np.int8)         # each agent's working set: rows, then bounds
    x = x0.copy()
    nxt = np.empty_like(x)
    u = np.empty((P, n))
    plans = np.zeros((P, N))
    alive = np.ones(P, dtype=np.bool_)
    warm = np.zeros(P, dtype=np.bool_)
    bad_u = np.zeros(P, dtype=np.bool_)
    hstep = np.full(P, Ts)
    substeps = 0
    total_it = 0
    for p in range(P):
        X[p, 0] = x[p]
        status_out[p] = 0
        diverged_at[p] = -1
        failed_at[p] = -1
        violated[p] = 0
    for k in range(K):
        r = Rref[k:k + Hp + 1]
        for p in range(P):
            if not alive[p]:
                # a stopped loop (diverged or failed) keeps its last state and a zero torque: no solve
                continue
            if limits is None:
                s, it = _solve_agent(dyn, grav, x[p], r, Q[p], R[p], Ts, mode, umax, max_iter, plans[p], warm[p],
                                     plans[p], ws)
            else:
                s, it, v = _solve_agent_soft(dyn, grav, x[p], r, Q[p], R[p], Ts, mode, umax, max_iter, plans[p],
                                             warm[p], plans[p], ws, limits[0], limits[1], limits[2], limits[3],
                                             cstates[p], cws)
                if s == _OK and v > 0:
                    violated[p] += 1
            total_it += it
            warm[p] = use_warm and s == _OK
            if s != _OK:
                if status_out[p] == 0:
                    status_out[p] = s
                if not nan_on_failure:
                    return substeps, total_it
                for j in range(n):
                    u[p, j] = np.nan
            else:
                for j in range(n):
                    u[p, j] = plans[p, j]
        for p in range(P):
            fin = True
            for j in range(n):
                fin = fin and np.isfinite(u[p, j])
            bad_u[p] = alive[p] and not fin
            if not alive[p] or bad_u[p]:
                for j in range(n):
                    u[p, j] = 0.0
        substeps += robot_dopri_zoh(pdyn, pgrav, x, u, Ts, rtol, atol, max_substeps, hstep, nxt)
        for p in range(P):
            if alive[p]:
                if bad_u[p]:
                    failed_at[p] = k + 1
                    alive[p] = False
                else:
                    ok = True
                    for j in range(nx):
                        if not (np.isfinite(nxt[p, j]) and abs(nxt[p, j]) <= bounds[j]):
                            ok = False
                    if not ok:
                        diverged_at[p] = k + 1
                        alive[p] = False
            if alive[p]:
                for j in range(nx):
                    x[p, j] = nxt[p, j]
            for j in range(n):
                U[p, k, j] = u[p, j]
            for j in range(nx):
                X[p, k + 1, j] = x[p, j]
    return substeps, total_it


def _raise_status(status, max_iter):
    bad = np.flatnonzero(status != _OK)
    if bad.size == 0:
        return
    p = int(bad[0])
    if status[p] == _MAXITER:
        raise MPCSolverError(f"the active-set QP solver of agent {p} hit its iteration cap max_iter = {max_iter} "
                             "without proving optimality; no move is returned")
    if status[p] == _DEPENDENT:
        raise MPCSolverError(f"the working set of the QP of agent {p} (bounds and active state limits) became "
                             "linearly dependent to working precision; no move is returned")
    raise MPCSolverError(f"the condensed Hessian of agent {p} is not positive definite to working precision")


# --------------------------------------------------------------------------------------
#: Weight of the exact (l1) penalty on the violation of a softened state limit, per unit (rad/s or rad),
#: in the units of Eq 6's cost: far above the limits' multipliers of the study's designs (checked by
#: ``tests/test_qp.py`` and ``tests/test_robots_mpc_limits.py``), so that the soft problem is the hard
#: one whenever that is feasible.
RATE_PENALTY = 1e4


def _per_joint(name, value, n, allow_inf=False):
    v = np.asarray(value, dtype=float) if value is not None else None
    if v is None or v.ndim > 1 or (v.ndim == 1 and v.shape != (n,)) or np.any(np.isnan(v)) or (
            not allow_inf and not np.all(np.isfinite(v))):
        raise ValueError(f"{name} must be a number or one {'finite ' if not allow_inf else ''}value per joint, "
                         f"shape ({n},); got {value!r:.80}")
    return np.full(n, float(v)) if v.ndim == 0 else v.copy()


def state_limits(robot: Robot, rate_limits=None, position_limits=None, penalty=None):
    """Validate the softened state limits of :class:`RobotMPC` / :class:`CvxpyRobotMPC`.

    Returns ``(rate_limits (n,) or None, (q_min, q_max) or None, penalty, (cidx, clo, chi, rho))``:
    the limited components of the state (angles ``0..n-1``, rates ``n..2n-1``), their limits and the
    penalty of the condensed QP (half of ``penalty``: the condensed cost is Eq 6 divided by 2)."""
    n = robot.dof
    cidx, clo, chi = [], [], []
    rates = None
    if rate_limits is not None:
        v = np.asarray(rate_limits, dtype=float) if not isinstance(rate_limits, (str, bytes)) else np.array(np.nan)
        if v.ndim > 1 or (v.ndim == 1 and v.shape != (n,)) or not np.all(np.isfinite(v)) or np.any(v <= 0):
            raise ValueError(f"rate_limits must be a number or one bound per joint > 0 (rad/s, finite), shape "
                             f"({n},); got {rate_limits!r:.80}")
        rates = np.full(n, float(v)) if v.ndim == 0 else v.copy()
    pos = None
    if position_limits is not None and position_limits is not False:
        if position_limits is True:
            lo, hi = np.asarray(robot.q_min, float), np.asarray(robot.q_max, float)
        else:
            try:
                lo, hi = position_limits
            except (TypeError, ValueError):
                raise ValueError("position_limits must be None, True (the robot's limits) or a pair (q_min, q_max) "
                                 f"of arrays ({n},); got {position_limits!r:.80}") from None
            lo = _per_joint("position_limits[0] (q_min)", lo, n, allow_inf=True)
            hi = _per_joint("position_limits[1] (q_max)", hi, n, allow_inf=True)
        if np.any(lo >= hi):
            raise ValueError(f"position_limits must have q_min < q_max for every joint; got {lo.tolist()}, "
                             f"{hi.tolist()}")
        pos = (np.array(lo, float), np.array(hi, float))
        for j in range(n):
            if np.isfinite(lo[j]) and np.isfinite(hi[j]):
                cidx.append(j), clo.append(lo[j]), chi.append(hi[j])
            elif np.isfinite(lo[j]) or np.isfinite(hi[j]):
                raise ValueError(f"position_limits of joint {j + 1} must be both finite or both infinite; got "
                                 f"({lo[j]}, {hi[j]})")
    if rates is not None:
        for j in range(n):
            cidx.append(n + j), clo.append(-rates[j]), chi.append(rates[j])
    penalty = RATE_PENALTY if penalty is None else positive_scalar("penalty", penalty)
    return rates, pos, penalty, (np.array(cidx, np.int64), np.array(clo, float), np.array(chi, float),
                                 0.5 * penalty)


class RobotMPC:
    """LPV-MPC of Eq 4-6 for an n-joint robot, condensed and solved by a compiled active-set method.

    Parameters
    ----------
    robot : Robot
        The controller's model of the robot (the plant may differ, e.g. by its payload).
    Q : array_like, shape (2n,) or (P, 2n)
        Diagonal of the state weight (angles then rates), entries in ``(0, MAX_WEIGHT]``.
    R : array_like, shape (n,) or (P, n)
        Diagonal of the input weight, entries in ``[0, MAX_WEIGHT]``.
    horizon : int, optional
        ``Hp`` (default 10).
    Ts : float, optional
        Sampling period in s (default 0.01).
    u_max : float or array_like (n,), optional
        Per-joint torque bounds in N m (default: the robot's effort limits, ``robot.u_max``).
    gravity : {"feedforward", "affine", "ignore"}, optional
        How gravity enters (module docstring; default "feedforward").
    max_iter, warm_start, on_failure
        As for :class:`tsompc.condensed.CondensedMPC` (``max_iter`` default 200 without state limits,
        ``10 (m + n Hp)`` with ``m`` softened rows).
    rate_limits : float or array_like (n,), optional
        The joint-rate limits ``|qd_i| <= rate_limits`` (rad/s, > 0) on the predicted rates,
        ``i = 1..Hp``, as softened state constraints of the QP (:func:`tsompc.qp.soft_qp`); default
        None: none (Eq 6 as printed, the box QP).
    position_limits : None, True or (q_min, q_max), optional
        Joint-angle limits on the predicted angles, softened the same way: True for the robot's own
        (``robot.q_min, robot.q_max``; joints without a finite limit are left out), or two arrays (n,)
        (rad; ``inf`` leaves a joint out).  Default None: none.
    penalty : float, optional
        The exact penalty per unit violation of a softened limit, in the units of Eq 6's cost (as
        :class:`CvxpyRobotMPC`'s; default :data:`RATE_PENALTY`).  Above the multipliers of the hard
        limits it makes the soft problem equal the hard one whenever that is feasible
        (:mod:`tsompc.qp`); a plan that still violates a limit is counted in ``n_softened``.

    Attributes
    ----------
    n_solves, n_iterations : int
        QPs solved and active-set iterations used so far.
    n_softened : int
        Solves whose optimal plan violates a softened limit (the hard problem infeasible at that state,
        or the penalty below its multipliers).
    """

    def __init__(self, robot: Robot, Q, R, horizon: int = 10, Ts: float = 0.01, u_max=None,
                 gravity: str = "feedforward", max_iter: int | None = None, warm_start: bool = True,
                 on_failure: str = "raise", rate_limits=None, position_limits=None, penalty: float | None = None):
        (self.Q, self.R, self.horizon, self.Ts, self.u_max, self.gravity,
         self.n_agents) = robot_mpc_design(robot, Q, R, horizon, Ts, u_max, gravity)
        self.rate_limits, self.position_limits, self.penalty, self._limits = state_limits(
            robot, rate_limits, position_limits, penalty)
        self.robot = robot
        self.n_joints = robot.dof
        self.preview = self.horizon
        # a cold start with limits adds (or frees) one row or bound an iteration: allow each of them several
        self.max_iter = positive_int("max_iter", _MAX_ITER if not self._limits[0].size else
                                     max(_MAX_ITER, 10 * (2 * self._limits[0].size + robot.dof) * self.horizon)
                                     ) if max_iter is None else positive_int("max_iter", max_iter)
        if on_failure not in ("raise", "nan"):
            raise ValueError(f"on_failure must be 'raise' or 'nan'; got {on_failure!r}")
        self.on_failure = on_failure
        self.warm_start = bool(warm_start)
        self._mode = GRAVITY_MODES.index(gravity)
        self._dyn, self._grav = robot.dyn, robot.grav
        self.n_solves = 0
        self.n_iterations = 0
        self.n_softened = 0
        self.reset()

    @property
    def _compiled_limits(self):
        """What the compiled kernels take: None without limits (the box QP), else (cidx, clo, chi, rho)."""
        return self._limits if self._limits[0].size else None

    @property
    def n_limit_rows(self) -> int:
        """Softened rows of the QP: two per limited state component and predicted sample."""
        return 2 * self._limits[0].size * self.horizon

    def reset(self) -> None:
        """Forget the plans (and active limits) kept for warm starts."""
        self._plans = np.zeros((self.n_agents, self.n_joints * self.horizon))
        self._has_warm = np.zeros(self.n_agents, dtype=np.bool_)
        # each agent's last working set (the rows' states, then the torques' bounds), for the warm start
        self._cstates = np.zeros((self.n_agents, self.n_limit_rows + self.n_joints * self.horizon), np.int8)

    def _solve(self, x, r, has_warm):
        P = self.n_agents
        plans = np.empty((P, self.n_joints * self.horizon))
        status = np.empty(P, np.int64)
        iters = np.empty(P, np.int64)
        violated = np.zeros(P, np.int64)
        cstates = self._cstates.copy()
        _solve_batch(self._dyn, self._grav, x, r, self.Q, self.R, self.Ts, self._mode, self.u_max, self.max_iter,
                     self._plans, has_warm, plans, status, iters, self._compiled_limits, cstates, violated)
        self._last_cstates = cstates
        self.n_solves += P
        self.n_iterations += int(iters.sum())
        self.n_softened += int(np.sum((violated > 0) & (status == _OK)))
        failed = status != _OK
        if failed.any():
            if self.on_failure == "raise":
                _raise_status(status, self.max_iter)
            plans[failed] = np.nan
        return plans

    def plan(self, x, r) -> np.ndarray:
        """Optimal torque sequences (P, horizon, n) from a cold start; ``x`` (P, 2n), ``r`` (Hp + 1, 2n)."""
        x, r = _window(self.robot, x, r, self.n_agents, self.horizon)
        plans = self._solve(x, r, np.zeros(self.n_agents, dtype=np.bool_))
        return plans.reshape(self.n_agents, self.horizon, self.n_joints)

    def control(self, x, r, a=None) -> np.ndarray:
        """First moves ``u(k)`` (P, n) (closed-loop protocol; ``a`` is unused)."""
        x, r = _window(self.robot, x, r, self.n_agents, self.horizon)
        plans = self._solve(x, r, self._has_warm if self.warm_start else np.zeros(self.n_agents, dtype=np.bool_))
        ok = np.all(np.isfinite(plans), axis=1)
        self._plans[ok] = plans[ok]
        self._cstates[ok] = self._last_cstates[ok]
        self._has_warm = ok
        return plans[:, :self.n_joints].copy()

    def model(self, x):
        """``Ad`` (P, 2n, 2n), ``Bd`` (P, 2n, n), ``w`` (P, 2n) and ``g_k`` (P, n) at the states ``x``."""
        return robot_model_matrices(self.robot, x, self.Ts, self.gravity)

    def simulate(self, plant: RobotPlant, reference: Trajectory, duration: float = 2.0, x0=None,
                 q_bound: float = 100.0, qd_bound: float = 1000.0) -> Response:
        """The closed loop of :func:`tsompc.closed_loop.simulate` compiled end to end (same result).

        ``x0`` defaults to the robot's start state ``[q0, 0]`` (not zero, unlike the two-link loop).
        """
        duration = positive_scalar("duration", duration)
        n = self.n_joints
        bounds = np.array([positive_scalar("q_bound", q_bound)] * n + [positive_scalar("qd_bound", qd_bound)] * n)
        P = self.n_agents
        if not isinstance(plant, RobotPlant):
            raise ValueError(f"plant must be a tsompc.robots.RobotPlant; got {type(plant).__name__}")
        if plant.n_joints != n:
            raise ValueError(f"plant has {plant.n_joints} joints but the controller's robot {n}")
        if plant.n_plants not in (1, P):
            raise ValueError(f"plant holds {plant.n_plants} robots but the controller drives {P} loops")
        if abs(plant.Ts - self.Ts) > 1e-15 * self.Ts:
            raise ValueError(f"plant.Ts = {plant.Ts} differs from the controller's Ts = {self.Ts}")
        K = loop_samples(duration, self.Ts, P, self.horizon)
        Rref, _ = reference.sample(self.Ts, K + self.horizon + 1)
        if Rref.shape[1] != 2 * n:
            raise ValueError(f"reference has {Rref.shape[1]} state columns; expected {2 * n}")
        x = self.robot.x0 if x0 is None else x0
        x = kernel_rows(finite_array("x0", x, (2 * n,)), (P, 2 * n))
        X = np.empty((P, K + 1, 2 * n))
        U = np.zeros((P, K, n))
        diverged_at = np.full(P, -1)
        failed_at = np.full(P, -1)
        status = np.zeros(P, np.int64)
        violated = np.zeros(P, np.int64)
        substeps, iters = _simulate(self._dyn, self._grav, plant._dyn, plant._grav, Rref, x, self.Q, self.R, self.Ts,
                                    self._mode, self.u_max, self.max_iter, self.warm_start,
                                    self.on_failure == "nan", plant.rtol, plant.atol, plant.max_substeps, K, bounds,
                                    X, U, diverged_at, failed_at, status, self._compiled_limits, violated)
        plant.n_substeps += int(substeps)
        self.n_iterations += int(iters)
        self.n_softened += int(violated.sum())
        if self.on_failure == "raise" and np.any(status != _OK):
            _raise_status(status, self.max_iter)
        self.n_solves += P * K
        t = np.arange(K + 1) * self.Ts
        return Response(t=t, x=X, u=U, r=Rref[:K + 1].copy(), diverged=diverged_at >= 0, diverged_at=diverged_at,
                        failed=failed_at >= 0, failed_at=failed_at)


def robot_condensed_qp(mpc: "RobotMPC", x, r) -> dict:
    """The condensed QP that ``mpc`` (one agent) solves at the state ``x`` (2n,) with the reference
    window ``r`` (Hp + 1, 2n): ``H, g`` (the cost ``1/2 U^T H U + g^T U``, Eq 6 divided by 2 up to a
    constant), the torque box ``lo, hi``, the softened limit rows ``A U <= b`` and their penalty ``rho``
    (m,), for checking the engine against an independent solver."""
    if not isinstance(mpc, RobotMPC) or mpc.n_agents != 1:
        raise ValueError("mpc must be a RobotMPC of one agent")
    x, r = _window(mpc.robot, x, r, 1, mpc.horizon)
    N, m = mpc.n_joints * mpc.horizon, mpc.n_limit_rows
    H, g, lo, hi, AT, b = np.empty((N, N)), np.empty(N), np.empty(N), np.empty(N), np.empty((N, m)), np.empty(m)
    cidx, clo, chi, rho = mpc._limits
    if not _qp_data(mpc._dyn, mpc._grav, x[0], r, mpc.Q[0], mpc.R[0], mpc.Ts, mpc._mode, mpc.u_max, cidx, clo, chi,
                    H, g, lo, hi, AT, b):
        raise MPCSolverError("the robot's mass matrix is not positive definite at x")
    return {"H": H, "g": g, "lo": lo, "hi": hi, "A": np.ascontiguousarray(AT.T), "b": b, "rho": np.full(m, rho)}


def robot_model_matrices(robot: Robot, x, Ts: float = 0.01, gravity: str = "feedforward"):
    """The engine's compiled prediction model at the states ``x`` (..., 2n): ``Ad, Bd, w, g_k``."""
    robot_mpc_design(robot, np.ones(2 * robot.dof), np.zeros(robot.dof), 1, Ts, None, gravity)
    n = robot.dof
    x = finite_array("x", x, (2 * n,))
    lead = x.shape[:-1]
    xf = np.ascontiguousarray(x.reshape(-1, 2 * n))
    m = xf.shape[0]
    Ad, Bd, w, gk = np.empty((m, 2 * n, 2 * n)), np.empty((m, 2 * n, n)), np.empty((m, 2 * n)), np.empty((m, n))
    _model_batch(robot.dyn, robot.grav, xf, float(Ts), GRAVITY_MODES.index(gravity), Ad, Bd, w, gk)
    return (Ad.reshape(lead + (2 * n, 2 * n)), Bd.reshape(lead + (2 * n, n)), w.reshape(lead + (2 * n,)),
            gk.reshape(lead + (n,)))


# --------------------------------------------------------------------------------------


class CvxpyRobotMPC:
    """The problem of :class:`RobotMPC` as one parameterised (DPP) CVXPY problem, solved by Clarabel:
    the reference definition.  Same arguments (no ``max_iter``/``warm_start``/``on_failure``) plus
    ``solver_options`` (overriding :data:`tsompc.mpc.CLARABEL_OPTIONS`).  The model comes from
    pinocchio (:func:`tsompc.robots.mass_matrix`, ...) and :func:`tsompc.lpv.discretize`.

    ``rate_limits`` (a number or one per joint, rad/s; default None: none, as Eq 6) adds the state
    constraints ``|qd_i| <= rate_limits`` on the predicted rates, ``i = 1..Hp``, and
    ``position_limits`` (None, True or ``(q_min, q_max)``, as :class:`RobotMPC`'s) the angle limits,
    each softened by a slack at the exact penalty ``penalty`` (default :data:`RATE_PENALTY`): the
    reference of the compiled engine's limits.
    """

    def __init__(self, robot: Robot, Q, R, horizon: int = 10, Ts: float = 0.01, u_max=None,
                 gravity: str = "feedforward", solver_options: dict | None = None, rate_limits=None,
                 position_limits=None, penalty: float | None = None):
        (self.Q, self.R, self.horizon, self.Ts, self.u_max, self.gravity,
         self.n_agents) = robot_mpc_design(robot, Q, R, horizon, Ts, u_max, gravity)
        self.robot = robot
        self.n_joints = robot.dof
        self.preview = self.horizon
        self.rate_limits, self.position_limits, self.penalty, self._limits = state_limits(
            robot, rate_limits, position_limits, penalty)
        self.solver_options = {**CLARABEL_OPTIONS, **(solver_options or {})}
        self.n_solves = 0
        self.problem = self._build()

    def _build(self):
        import cvxpy as cp

        n, Hp = self.n_joints, self.horizon
        nx = 2 * n
        prm = {"Ad": cp.Parameter((nx, nx), name="Ad"), "Bd": cp.Parameter((nx, n), name="Bd"),
               "w": cp.Parameter((nx, 1), name="w"), "uc": cp.Parameter((n, 1), name="uc"),
               "x0": cp.Parameter(nx, name="x0"), "r": cp.Parameter((nx, Hp), name="r"),
               "sqrt_Q": cp.Parameter(nx, nonneg=True, name="sqrt_Q"),
               "sqrt_R": cp.Parameter(n, nonneg=True, name="sqrt_R")}
        X = cp.Variable((nx, Hp + 1), name="X")
        U = cp.Variable((n, Hp), name="U")
        E = cp.Variable((nx, Hp), name="E")
        V = cp.Variable((n, Hp), name="V")                      # V = U - u_c
        ones = np.ones((1, Hp))
        umax = self.u_max.reshape(n, 1) @ ones
        cost = cp.sum_squares(cp.diag(prm["sqrt_Q"]) @ E) + cp.sum_squares(cp.diag(prm["sqrt_R"]) @ V)
        constraints = [X[:, 0] == prm["x0"],
                       X[:, 1:] == prm["Ad"] @ X[:, :-1] + prm["Bd"] @ U + prm["w"] @ ones,
                       E == X[:, 1:] - prm["r"], V == U - prm["uc"] @ ones,
                       -umax <= U, U <= umax]
        cidx, clo, chi, _ = self._limits
        if cidx.size:
            # the limits over the horizon, softened by slacks at an exact (l1) penalty so that a state
            # already beyond a limit (the model is frozen over the horizon) leaves the QP feasible
            nc = cidx.size
            S = cp.Variable((nc, Hp), nonneg=True, name="S")
            contiguous = bool(np.all(np.diff(cidx) == 1))
            Xc = X[int(cidx[0]):int(cidx[-1]) + 1, 1:] if contiguous else X[cidx.tolist(), 1:]
            constraints += [Xc <= chi.reshape(nc, 1) @ ones + S, clo.reshape(nc, 1) @ ones - S <= Xc]
            cost = cost + self.penalty * cp.sum(S)
        self._params, self._U = prm, U
        return cp.Problem(cp.Minimize(cost), constraints)

    def reset(self) -> None:
        """Nothing to forget (each sample is solved from scratch)."""

    def model(self, x):
        """``Ad, Bd, w, g_k`` of each agent frozen at its state, from pinocchio and SciPy."""
        from ..lpv import discretize
        from .model import coriolis_matrix, gravity_vector, mass_matrix

        n = self.n_joints
        x = finite_array("x", x, (2 * n,)).reshape(-1, 2 * n)
        M = mass_matrix(self.robot, x[:, :n])
        C = coriolis_matrix(self.robot, x[:, :n], x[:, n:])
        g = gravity_vector(self.robot, x[:, :n]) if self.gravity != "ignore" else np.zeros((len(x), n))
        Minv = np.linalg.inv(M)
        A = np.zeros((len(x), 2 * n, 2 * n))
        A[:, :n, n:] = np.eye(n)
        A[:, n:, n:] = -Minv @ C
        B = np.zeros((len(x), 2 * n, n))
        B[:, n:] = Minv
        Ad, Bd = discretize(A, B, self.Ts, "zoh")
        w = -np.einsum("pij,pj->pi", Bd, g)
        return Ad, Bd, w, g

    def plan(self, x, r) -> np.ndarray:
        """Optimal torque sequences (P, horizon, n); raises MPCSolverError unless Clarabel reports optimal."""
        import cvxpy as cp

        x, r = _window(self.robot, x, r, self.n_agents, self.horizon)
        Ad, Bd, w, g = self.model(x)
        prm = self._params
        prm["r"].value = r[1:].T
        out = np.empty((self.n_agents, self.horizon, self.n_joints))
        for p in range(self.n_agents):
            prm["Ad"].value, prm["Bd"].value, prm["x0"].value = Ad[p], Bd[p], x[p]
            prm["w"].value = w[p][:, None]
            prm["uc"].value = (g[p] if self.gravity == "feedforward" else np.zeros(self.n_joints))[:, None]
            prm["sqrt_Q"].value, prm["sqrt_R"].value = np.sqrt(self.Q[p]), np.sqrt(self.R[p])
            try:
                self.problem.solve(solver=cp.CLARABEL, enforce_dpp=True, **self.solver_options)
            except cp.error.SolverError as exc:
                raise MPCSolverError(f"CVXPY/Clarabel failed on agent {p}: {exc}") from exc
            self.n_solves += 1
            if self.problem.status != cp.OPTIMAL:
                raise MPCSolverError(f"the MPC problem of agent {p} was not solved to optimality: solver status "
                                     f"{self.problem.status!r}")
            out[p] = np.clip(self._U.value.T, -self.u_max, self.u_max)
        return out

    def control(self, x, r, a=None) -> np.ndarray:
        """First moves ``u(k)`` (P, n) of :meth:`plan` (closed-loop protocol)."""
        return self.plan(x, r)[:, 0, :].copy()
