"""The compiled fast path of the rigid-body dynamics of a serial chain of revolute joints.

    dyn = chain_parameters(robot.model)           # (n, 28): joint placements, axes, inertias
    M, C, g = terms(robot, q, qd)                 # as pinocchio's crba, computeCoriolisMatrix, ...
    qdd = accelerations(robot, q, qd, tau)        # as pinocchio.aba

Why.  One Python call of pinocchio's ``crba + computeCoriolisMatrix + computeGeneralizedGravity``
costs about 10 us for the UR5; the MPC needs M, C and g once per agent and sample, and the plant
needs the forward dynamics at every stage of its integrator (7 a step), which from Python would
dominate a closed loop.  These kernels are plain numba functions of the chain's parameters, read
once from the pinocchio model, so that the MPC engine and the plant call them without leaving
compiled code.  Measured on this machine class (2 shared cores, best of 5 over 2000 states):
M, C and g together 0.9 / 1.2 / 2.3 us (two-link / UR5-3 / UR5-6) against 6.1 / 6.7 / 9.7 us for
one Python call each of pinocchio's ``crba + computeCoriolisMatrix + computeGeneralizedGravity``;
the forward dynamics 0.4 / 0.6 / 1.1 us against 3.7 / 4.1 / 5.2 us for ``pinocchio.aba``.
``tests/test_robots.py`` checks them against pinocchio to 1e-10 on random states of every
robot, payloads included (seen: 4e-15 for M, C, g; 4e-11 absolute for accelerations of order 1e4).

Algorithm (world frame, spatial vectors ``[linear; angular]`` at the world origin, as in
Featherstone's *Rigid Body Dynamics Algorithms*).  Forward kinematics gives each joint's motion
subspace ``S_j = [p_j x a_j; a_j]`` (axis ``a_j`` through ``p_j``), the body velocities
``v_j = v_{j-1} + S_j qd_j``, ``Sdot_j = v_j x S_j`` and the bodies' spatial inertias ``I_j``.
With the composite inertias ``IC_m = sum_{l >= m} I_l``:

* ``M_jk = S_j^T IC_m S_k`` with ``m = max(j, k)`` (the composite-rigid-body algorithm);
* ``C_jk = S_j^T (IC_m Sdot_k + BC_m S_k)`` with ``BC_m = sum_{l >= m} B_l`` and
  ``B_l = 1/2 ((v_l x*) I_l - I_l (v_l x) + (I_l v_l) xbar)``, ``(f xbar) w = w x* f``: the
  factorisation for which ``Mdot - 2C`` is skew-symmetric (Echeandia & Wensing, J. Mech.
  Robotics 13 (2021) 040904), the one pinocchio's ``computeCoriolisMatrix`` returns;
* ``g_j = S_j^T IC_j a_0`` with ``a_0 = -gravity``;
* forward dynamics: the bias ``C qd + g`` by the recursive Newton-Euler algorithm
  (``a_j = a_{j-1} + Sdot_j qd_j``, ``f_j = I_j a_j + v_j x* I_j v_j``), then ``M qdd = tau - bias``
  by Cholesky.  (Articulated-body recursion would be O(n) instead of O(n^3); at n <= 7 the
  Cholesky of an n x n matrix is not where the time goes.)

Supported joints: pinocchio's revolute joints about x, y, z or an unaligned axis, each joint the
child of the one before (a serial chain).  Anything else raises ``ValueError`` naming the joint.
"""

from __future__ import annotations

import numba
import numpy as np

from .._validation import finite_array, kernel_rows

__all__ = ["chain_parameters", "terms", "accelerations", "N_PARAMS"]

#: Columns of a row of :func:`chain_parameters`.
N_PARAMS = 28


def chain_parameters(model) -> np.ndarray:
    """The parameters the kernels take, one row per joint: ``R`` (9, row-major) and ``p`` (3) of the
    joint placement in its parent, the axis (3) in the joint frame, the body mass (1), centre of mass
    (3) and rotational inertia about it (9), all in the joint frame.  ``ValueError`` for a joint that
    is not revolute or a tree that is not a chain."""
    rows = []
    axes = {"JointModelRX": (1.0, 0.0, 0.0), "JointModelRY": (0.0, 1.0, 0.0), "JointModelRZ": (0.0, 0.0, 1.0)}
    for i in range(1, model.njoints):
        joint = model.joints[i]
        kind = joint.shortname()
        if model.parents[i] != i - 1:
            raise ValueError(f"joint {model.names[i]!r} is not the child of the joint before it: "
                             "only serial chains are supported")
        if kind in axes:
            axis = np.array(axes[kind])
        elif kind == "JointModelRevoluteUnaligned":
            axis = np.array(joint.extract().axis, dtype=float)
        else:
            raise ValueError(f"joint {model.names[i]!r} is a {kind}; only revolute joints (RX, RY, RZ, "
                             "RevoluteUnaligned) are supported")
        X = model.jointPlacements[i]
        I = model.inertias[i]
        rows.append(np.concatenate([np.asarray(X.rotation).ravel(), np.asarray(X.translation), axis,
                                    [I.mass], np.asarray(I.lever), np.asarray(I.inertia).ravel()]))
    return np.ascontiguousarray(np.array(rows, dtype=float))


@numba.njit(cache=True)
def workspace(n):
    """Work arrays of the kernels for an ``n``-joint chain."""
    return (np.empty((n, 6)), np.empty((n, 6)), np.empty((n, 6)), np.empty((n, 6, 6)), np.empty((6, 6)),
            np.empty((6, 6)), np.empty((6, 6)), np.empty(6), np.empty(6), np.empty((n, n)))


@numba.njit(cache=True)
def _kinematics(dyn, q, qd, S, V, Sd, I6):
    """Motion subspaces ``S``, velocities ``V``, ``Sd = V x S`` (n, 6) and world inertias ``I6`` (n, 6, 6)."""
    n = dyn.shape[0]
    R00, R01, R02, R10, R11, R12, R20, R21, R22 = 1.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 1.0
    px, py, pz = 0.0, 0.0, 0.0
    v0, v1, v2, v3, v4, v5 = 0.0, 0.0, 0.0, 0.0, 0.0, 0.0
    for i in range(n):
        d = dyn[i]
        # placement: p += R p_i, R = R R_i
        px, py, pz = (px + R00 * d[9] + R01 * d[10] + R02 * d[11], py + R10 * d[9] + R11 * d[10] + R12 * d[11],
                      pz + R20 * d[9] + R21 * d[10] + R22 * d[11])
        A00 = R00 * d[0] + R01 * d[3] + R02 * d[6]
        A01 = R00 * d[1] + R01 * d[4] + R02 * d[7]
        A02 = R00 * d[2] + R01 * d[5] + R02 * d[8]
        A10 = R10 * d[0] + R11 * d[3] + R12 * d[6]
        A11 = R10 * d[1] + R11 * d[4] + R12 * d[7]
        A12 = R10 * d[2] + R11 * d[5] + R12 * d[8]
        A20 = R20 * d[0] + R21 * d[3] + R22 * d[6]
        A21 = R20 * d[1] + R21 * d[4] + R22 * d[7]
        A22 = R20 * d[2] + R21 * d[5] + R22 * d[8]
        ux, uy, uz = d[12], d[13], d[14]
        ax = A00 * ux + A01 * uy + A02 * uz
        ay = A10 * ux + A11 * uy + A12 * uz
        az = A20 * ux + A21 * uy + A22 * uz
        # joint rotation about u by q (Rodrigues): R = A Rot(u, q)
        c = np.cos(q[i])
        s = np.sin(q[i])
        t = 1.0 - c
        B00, B01, B02 = c + t * ux * ux, t * ux * uy - s * uz, t * ux * uz + s * uy
        B10, B11, B12 = t * ux * uy + s * uz, c + t * uy * uy, t * uy * uz - s * ux
        B20, B21, B22 = t * ux * uz - s * uy, t * uy * uz + s * ux, c + t * uz * uz
        R00 = A00 * B00 + A01 * B10 + A02 * B20
        R01 = A00 * B01 + A01 * B11 + A02 * B21
        R02 = A00 * B02 + A01 * B12 + A02 * B22
        R10 = A10 * B00 + A11 * B10 + A12 * B20
        R11 = A10 * B01 + A11 * B11 + A12 * B21
        R12 = A10 * B02 + A11 * B12 + A12 * B22
        R20 = A20 * B00 + A21 * B10 + A22 * B20
        R21 = A20 * B01 + A21 * B11 + A22 * B21
        R22 = A20 * B02 + A21 * B12 + A22 * B22
        # S = [p x a; a]
        s0 = py * az - pz * ay
        s1 = pz * ax - px * az
        s2 = px * ay - py * ax
        S[i, 0], S[i, 1], S[i, 2], S[i, 3], S[i, 4], S[i, 5] = s0, s1, s2, ax, ay, az
        w = qd[i]
        v0 += s0 * w
        v1 += s1 * w
        v2 += s2 * w
        v3 += ax * w
        v4 += ay * w
        v5 += az * w
        V[i, 0], V[i, 1], V[i, 2], V[i, 3], V[i, 4], V[i, 5] = v0, v1, v2, v3, v4, v5
        # Sd = v x S = [w x s_lin + v_lin x s_ang; w x s_ang]
        Sd[i, 0] = v4 * s2 - v5 * s1 + v1 * az - v2 * ay
        Sd[i, 1] = v5 * s0 - v3 * s2 + v2 * ax - v0 * az
        Sd[i, 2] = v3 * s1 - v4 * s0 + v0 * ay - v1 * ax
        Sd[i, 3] = v4 * az - v5 * ay
        Sd[i, 4] = v5 * ax - v3 * az
        Sd[i, 5] = v3 * ay - v4 * ax
        # spatial inertia at the world origin: [[m E, -m [c]x], [m [c]x, Ic + m (|c|^2 E - c c^T)]]
        m = d[15]
        lx, ly, lz = d[16], d[17], d[18]
        cx = px + R00 * lx + R01 * ly + R02 * lz
        cy = py + R10 * lx + R11 * ly + R12 * lz
        cz = pz + R20 * lx + R21 * ly + R22 * lz
        Ib = d[19:28]
        # Ic = R Ib R^T
        T00 = R00 * Ib[0] + R01 * Ib[3] + R02 * Ib[6]
        T01 = R00 * Ib[1] + R01 * Ib[4] + R02 * Ib[7]
        T02 = R00 * Ib[2] + R01 * Ib[5] + R02 * Ib[8]
        T10 = R10 * Ib[0] + R11 * Ib[3] + R12 * Ib[6]
        T11 = R10 * Ib[1] + R11 * Ib[4] + R12 * Ib[7]
        T12 = R10 * Ib[2] + R11 * Ib[5] + R12 * Ib[8]
        T20 = R20 * Ib[0] + R21 * Ib[3] + R22 * Ib[6]
        T21 = R20 * Ib[1] + R21 * Ib[4] + R22 * Ib[7]
        T22 = R20 * Ib[2] + R21 * Ib[5] + R22 * Ib[8]
        c2 = cx * cx + cy * cy + cz * cz
        J = I6[i]
        for a in range(6):
            for b in range(6):
                J[a, b] = 0.0
        J[0, 0] = m
        J[1, 1] = m
        J[2, 2] = m
        # -m [c]x (top right), m [c]x (bottom left); [c]x = [[0, -cz, cy], [cz, 0, -cx], [-cy, cx, 0]]
        J[0, 4], J[0, 5], J[1, 3], J[1, 5], J[2, 3], J[2, 4] = m * cz, -m * cy, -m * cz, m * cx, m * cy, -m * cx
        J[4, 0], J[5, 0], J[3, 1], J[5, 1], J[3, 2], J[4, 2] = m * cz, -m * cy, -m * cz, m * cx, m * cy, -m * cx
        J[3, 3] = (R00 * T00 + R01 * T01 + R02 * T02) + m * (c2 - cx * cx)
        J[3, 4] = (R10 * T00 + R11 * T01 + R12 * T02) - m * cx * cy
        J[3, 5] = (R20 * T00 + R21 * T01 + R22 * T02) - m * cx * cz
        J[4, 3] = (R00 * T10 + R01 * T11 + R02 * T12) - m * cx * cy
        J[4, 4] = (R10 * T10 + R11 * T11 + R12 * T12) + m * (c2 - cy * cy)
        J[4, 5] = (R20 * T10 + R21 * T11 + R22 * T12) - m * cy * cz
        J[5, 3] = (R00 * T20 + R01 * T21 + R02 * T22) - m * cx * cz
        J[5, 4] = (R10 * T20 + R11 * T21 + R12 * T22) - m * cy * cz
        J[5, 5] = (R20 * T20 + R21 * T21 + R22 * T22) + m * (c2 - cz * cz)


@numba.njit(cache=True)
def _crossm(v, X):
    """``X`` (6, 6) <- the motion cross-product matrix ``(v x)``."""
    for a in range(6):
        for b in range(6):
            X[a, b] = 0.0
    # [[ [w]x, [v]x ], [0, [w]x]]
    for o in (0, 3):
        X[o + 0, o + 1], X[o + 0, o + 2] = -v[5], v[4]
        X[o + 1, o + 0], X[o + 1, o + 2] = v[5], -v[3]
        X[o + 2, o + 0], X[o + 2, o + 1] = -v[4], v[3]
    X[0, 4], X[0, 5] = -v[2], v[1]
    X[1, 3], X[1, 5] = v[2], -v[0]
    X[2, 3], X[2, 4] = -v[1], v[0]


@numba.njit(cache=True)
def _terms(dyn, grav, q, qd, M, C, g, ws):
    """``M`` (n, n), ``C`` (n, n) and ``g`` (n,) at ``(q, qd)``; ``ws`` from :func:`workspace`."""
    S, V, Sd, I6, IC, BC, X, y, h, _ = ws
    n = dyn.shape[0]
    _kinematics(dyn, q, qd, S, V, Sd, I6)
    for a in range(6):
        for b in range(6):
            IC[a, b] = 0.0
            BC[a, b] = 0.0
    for m in range(n - 1, -1, -1):
        J = I6[m]
        v = V[m]
        _crossm(v, X)
        # B = 1/2 ((v x*) I - I (v x) + (I v) xbar), with (v x*) = -(v x)^T
        for a in range(6):
            s = 0.0
            for b in range(6):
                s += J[a, b] * v[b]
            h[a] = s
        for a in range(6):
            for b in range(6):
                s = 0.0
                for c in range(6):
                    s -= X[c, a] * J[c, b] + J[a, c] * X[c, b]
                BC[a, b] += 0.5 * s
                IC[a, b] += J[a, b]
        # (h xbar) = [[0, -[F]x], [-[F]x, -[N]x]], h = [F; N]
        F0, F1, F2, N0, N1, N2 = h[0], h[1], h[2], h[3], h[4], h[5]
        BC[0, 4] += 0.5 * F2
        BC[0, 5] -= 0.5 * F1
        BC[1, 3] -= 0.5 * F2
        BC[1, 5] += 0.5 * F0
        BC[2, 3] += 0.5 * F1
        BC[2, 4] -= 0.5 * F0
        BC[3, 1] += 0.5 * F2
        BC[3, 2] -= 0.5 * F1
        BC[4, 0] -= 0.5 * F2
        BC[4, 2] += 0.5 * F0
        BC[5, 0] += 0.5 * F1
        BC[5, 1] -= 0.5 * F0
        BC[3, 4] += 0.5 * N2
        BC[3, 5] -= 0.5 * N1
        BC[4, 3] -= 0.5 * N2
        BC[4, 5] += 0.5 * N0
        BC[5, 3] += 0.5 * N1
        BC[5, 4] -= 0.5 * N0
        Sm = S[m]
        # row m: w = IC^T S_m (IC symmetric), b = BC^T S_m; column m: y = IC Sd_m + BC S_m
        for a in range(6):
            sw = 0.0
            sb = 0.0
            sy = 0.0
            for c in range(6):
                sw += IC[c, a] * Sm[c]
                sb += BC[c, a] * Sm[c]
                sy += IC[a, c] * Sd[m, c] + BC[a, c] * Sm[c]
            X[0, a] = sw
            X[1, a] = sb
            y[a] = sy
        for k in range(m + 1):
            sM = 0.0
            sC = 0.0
            for a in range(6):
                sM += X[0, a] * S[k, a]
                sC += X[0, a] * Sd[k, a] + X[1, a] * S[k, a]
            M[m, k] = sM
            M[k, m] = sM
            C[m, k] = sC
        for j in range(m):
            s = 0.0
            for a in range(6):
                s += S[j, a] * y[a]
            C[j, m] = s
        # g_m = S_m^T IC_m a0, a0 = [-grav; 0]
        g[m] = -(X[0, 0] * grav[0] + X[0, 1] * grav[1] + X[0, 2] * grav[2])


@numba.njit(cache=True)
def cholesky_lower(L, n):
    """In place: the Cholesky factor of the symmetric ``L[:n, :n]`` in its lower triangle (the upper one
    is left as it was); False if a pivot is not positive (the matrix is not positive definite). The
    robots' engines factor the mass matrix with it (:func:`_accelerations`,
    :func:`tsompc.robots.mpc._discrete_model`)."""
    for k in range(n):
        d = L[k, k]
        for j in range(k):
            d -= L[k, j] * L[k, j]
        if not d > 0.0:
            return False
        d = np.sqrt(d)
        L[k, k] = d
        for i in range(k + 1, n):
            t = L[i, k]
            for j in range(k):
                t -= L[i, j] * L[k, j]
            L[i, k] = t / d
    return True


@numba.njit(cache=True)
def _accelerations(dyn, grav, q, qd, tau, out, ws):
    """``out`` (n,) <- ``M^-1 (tau - C qd - g)``; False if ``M`` is not positive definite."""
    S, V, Sd, I6, IC, F, X, a, f, L = ws
    n = dyn.shape[0]
    _kinematics(dyn, q, qd, S, V, Sd, I6)
    # Newton-Euler bias with a_0 = -gravity
    a[0], a[1], a[2], a[3], a[4], a[5] = -grav[0], -grav[1], -grav[2], 0.0, 0.0, 0.0
    for j in range(n):
        w = qd[j]
        for c in range(6):
            a[c] += Sd[j, c] * w
        J = I6[j]
        v = V[j]
        for c in range(6):
            s = 0.0
            t = 0.0
            for b in range(6):
                s += J[c, b] * a[b]
                t += J[c, b] * v[b]
            X[0, c] = s
            f[c] = t
        # f_j = I a + v x* (I v), (v x*) h = [w x F; w x N + v x F]; stored in Sd[j] (no longer needed)
        F0, F1, F2, N0, N1, N2 = f[0], f[1], f[2], f[3], f[4], f[5]
        Sd[j, 0] = X[0, 0] + v[4] * F2 - v[5] * F1
        Sd[j, 1] = X[0, 1] + v[5] * F0 - v[3] * F2
        Sd[j, 2] = X[0, 2] + v[3] * F1 - v[4] * F0
        Sd[j, 3] = X[0, 3] + v[4] * N2 - v[5] * N1 + v[1] * F2 - v[2] * F1
        Sd[j, 4] = X[0, 4] + v[5] * N0 - v[3] * N2 + v[2] * F0 - v[0] * F2
        Sd[j, 5] = X[0, 5] + v[3] * N1 - v[4] * N0 + v[0] * F1 - v[1] * F0
    for c in range(6):
        for b in range(6):
            IC[c, b] = 0.0
        f[c] = 0.0
    for m in range(n - 1, -1, -1):
        J = I6[m]
        for c in range(6):
            f[c] += Sd[m, c]
            for b in range(6):
                IC[c, b] += J[c, b]
        Sm = S[m]
        s = 0.0
        for c in range(6):
            s += Sm[c] * f[c]
        out[m] = tau[m] - s
        for c in range(6):
            t = 0.0
            for b in range(6):
                t += IC[c, b] * Sm[b]
            a[c] = t
        for k in range(m + 1):
            t = 0.0
            for c in range(6):
                t += a[c] * S[k, c]
            L[m, k] = t
            L[k, m] = t
    # Cholesky L L^T = M in the lower triangle, then two triangular solves
    if not cholesky_lower(L, n):
        return False
    for i in range(n):
        t = out[i]
        for j in range(i):
            t -= L[i, j] * out[j]
        out[i] = t / L[i, i]
    for i in range(n - 1, -1, -1):
        t = out[i]
        for j in range(i + 1, n):
            t -= L[j, i] * out[j]
        out[i] = t / L[i, i]
    return True


@numba.njit(cache=True)
def _terms_batch(dyn, grav, x, M, C, g):
    n = dyn.shape[0]
    ws = workspace(n)
    for i in range(x.shape[0]):
        _terms(dyn, grav, x[i, :n], x[i, n:], M[i], C[i], g[i], ws)


@numba.njit(cache=True)
def _accel_batch(dyn, grav, x, u, out):
    n = dyn.shape[0]
    ws = workspace(n)
    ok = True
    for i in range(x.shape[0]):
        ok &= _accelerations(dyn, grav, x[i, :n], x[i, n:], u[i], out[i], ws)
    return ok


def _stack(robot, **arrays):
    n = robot.dof
    checked = [finite_array(k, v, (n,)) for k, v in arrays.items()]
    lead = np.broadcast_shapes(*(a.shape[:-1] for a in checked))
    flat = [kernel_rows(a, lead + (n,)).reshape(-1, n) for a in checked]
    return lead, flat


def terms(robot, q, qd) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """``M (..., n, n), C (..., n, n), g (..., n)`` at the states ``(q, qd)`` (..., n), compiled."""
    n = robot.dof
    lead, (q, qd) = _stack(robot, q=q, qd=qd)
    x = np.ascontiguousarray(np.concatenate([q, qd], axis=1))
    M, C, g = np.empty((x.shape[0], n, n)), np.empty((x.shape[0], n, n)), np.empty((x.shape[0], n))
    _terms_batch(robot.dyn, robot.grav, x, M, C, g)
    return M.reshape(lead + (n, n)), C.reshape(lead + (n, n)), g.reshape(lead + (n,))


def accelerations(robot, q, qd, tau) -> np.ndarray:
    """Forward dynamics ``M^-1 (tau - C qd - g)`` at ``(q, qd)`` with torques ``tau`` (..., n), compiled."""
    n = robot.dof
    lead, (q, qd, tau) = _stack(robot, q=q, qd=qd, tau=tau)
    x = np.ascontiguousarray(np.concatenate([q, qd], axis=1))
    out = np.empty_like(q)
    _accel_batch(robot.dyn, robot.grav, x, tau, out)
    return out.reshape(lead + (n,))
