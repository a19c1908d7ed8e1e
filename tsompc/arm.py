"""The two-link planar arm of §2.1 (Eq 1 and Eq 11).

    arm = TwoLinkArm()                 # l1=0.8, l2=0.4, m1=0.1, m2=0.1 (the paper's values)
    D = arm.inertia(q)                 # Eq 11, D(q)
    C = arm.coriolis(q, qd)            # Eq 11, C(q, qd)
    xdot = arm.forward_dynamics(x, u)  # Eq 1 solved for the accelerations

The arm moves in a horizontal plane, so there is no gravity term; its links are
massless rods carrying point masses ``m1`` and ``m2`` at their ends, which is the
model Eq 11 writes down.  Every method accepts a single configuration or a stack
(leading batch axes), so that a population of closed loops is advanced at once.

The formulas live once, in the compiled scalar kernel :func:`dynamics_terms`; the
array methods, the plant simulator (:mod:`tsompc.plant`) and the fast MPC engine
all call it, so there is a single home for Eq 11.
"""

from __future__ import annotations

from dataclasses import dataclass

import numba
import numpy as np

from ._validation import finite_array, scalar_in

__all__ = ["TwoLinkArm", "dynamics_terms", "accelerations", "LENGTH_RANGE", "MASS_RANGE", "TORQUE_LIMIT"]

#: Allowed link lengths in m.  With lengths and masses inside these ranges the determinant of
#: D(q), ``m2 l1^2 l2^2 (m1 + m2 sin^2 q2)``, computed by :func:`dynamics_terms` as
#: ``d11 d22 - d12^2`` keeps at least three correct digits (worst case: the longest l2 and
#: the heaviest m2 on the shortest l1 and the lightest m1, with q2 = 0), so Eq 1 never
#: divides by a cancelled zero; outside them (1e-200, 1e200) it gives ZeroDivisionError or
#: NaN.  The paper's arm (0.8 m, 0.4 m) and every perturbation of §4.4 lie well inside.
LENGTH_RANGE = (1e-2, 1e2)
#: Allowed point masses in kg (see :data:`LENGTH_RANGE`).
MASS_RANGE = (1e-3, 1e2)
#: Largest joint torque in N m that Eq 1 is evaluated for (and largest torque bound
#: ``u_max`` of a controller): two million times the paper's 500 N m bound, so that a bound
#: of 1e9 can still stand for "unconstrained".  Within it the accelerations of every arm of
#: :data:`LENGTH_RANGE` x :data:`MASS_RANGE` stay below about 1e27 rad/s^2 (finite; a sample
#: that runs away is still returned as NaN by the plant's ``max_substeps`` guard); torques
#: like 1e300 make them overflow to inf.
TORQUE_LIMIT = 1e9


def check_torques(name: str, u) -> np.ndarray:
    """``u`` as a finite float array with ``|u| <= TORQUE_LIMIT``, or ``ValueError`` naming ``name``."""
    u = finite_array(name, u, (2,))
    if u.size and np.abs(u).max() > TORQUE_LIMIT:
        raise ValueError(f"{name} must lie in [-{TORQUE_LIMIT:g}, {TORQUE_LIMIT:g}] N m (TORQUE_LIMIT); "
                         f"got a torque of {np.abs(u).max():g}")
    return u


@numba.njit(cache=True, fastmath=False)
def dynamics_terms(p, q2, qd1, qd2):
    """Entries of D(q) and C(q, qd) of Eq 11 for one configuration.

    Parameters
    ----------
    p : ndarray, shape (4,)
        ``(l1, l2, m1, m2)``.
    q2, qd1, qd2 : float
        Elbow angle and the two joint rates (D and C do not depend on q1).

    Returns
    -------
    d11, d12, d22, c11, c12, c21 : float
        ``D = [[d11, d12], [d12, d22]]`` and ``C = [[c11, c12], [c21, 0]]``.
    """
    l1, l2, m1, m2 = p[0], p[1], p[2], p[3]
    h = m2 * l1 * l2
    c = np.cos(q2)
    s = np.sin(q2)
    d11 = (m1 + m2) * l1 * l1 + m2 * l2 * l2 + 2.0 * h * c
    d12 = m2 * l2 * l2 + h * c
    d22 = m2 * l2 * l2
    c11 = -h * qd2 * s
    c12 = -h * (qd1 + qd2) * s
    c21 = h * qd1 * s
    return d11, d12, d22, c11, c12, c21


@numba.njit(cache=True, fastmath=False)
def accelerations(p, x1, x2, x3, x4, u1, u2):
    """Joint accelerations ``qdd = D(q)^-1 (u - C(q, qd) qd)`` (Eq 1) for one state."""
    d11, d12, d22, c11, c12, c21 = dynamics_terms(p, x2, x3, x4)
    b1 = u1 - (c11 * x3 + c12 * x4)
    b2 = u2 - c21 * x3
    det = d11 * d22 - d12 * d12
    return (d22 * b1 - d12 * b2) / det, (d11 * b2 - d12 * b1) / det


@numba.njit(cache=True)
def _terms_batch(p, x, out_d, out_c):
    for i in range(x.shape[0]):
        d11, d12, d22, c11, c12, c21 = dynamics_terms(p, x[i, 1], x[i, 2], x[i, 3])
        out_d[i, 0, 0] = d11
        out_d[i, 0, 1] = d12
        out_d[i, 1, 0] = d12
        out_d[i, 1, 1] = d22
        out_c[i, 0, 0] = c11
        out_c[i, 0, 1] = c12
        out_c[i, 1, 0] = c21
        out_c[i, 1, 1] = 0.0


@numba.njit(cache=True)
def _accel_batch(p, x, u, out):
    for i in range(x.shape[0]):
        a1, a2 = accelerations(p, x[i, 0], x[i, 1], x[i, 2], x[i, 3], u[i, 0], u[i, 1])
        out[i, 0] = a1
        out[i, 1] = a2


@dataclass(frozen=True)
class TwoLinkArm:
    """Two-link planar arm in a horizontal plane (Eq 1 with D and C of Eq 11).

    Parameters
    ----------
    l1, l2 : float, optional
        Link lengths in m (defaults 0.8 and 0.4, §4).
    m1, m2 : float, optional
        Point masses at the link ends in kg (defaults 0.1 and 0.1, §4).

    Raises
    ------
    ValueError
        If a parameter is not a finite number (a bool is not one) inside its range, lengths
        in :data:`LENGTH_RANGE` ``[0.01, 100]`` m and masses in :data:`MASS_RANGE`
        ``[0.001, 100]`` kg (ranges inside which D(q) is inverted accurately); the message
        names the parameter and the range.

    Examples
    --------
    >>> arm = TwoLinkArm()
    >>> arm.inertia([0.0, 0.0]).round(4).tolist()
    [[0.208, 0.048], [0.048, 0.016]]
    """

    l1: float = 0.8
    l2: float = 0.4
    m1: float = 0.1
    m2: float = 0.1

    def __post_init__(self):
        for name in ("l1", "l2", "m1", "m2"):
            (low, high), unit = (LENGTH_RANGE, "m") if name[0] == "l" else (MASS_RANGE, "kg")
            object.__setattr__(self, name, scalar_in(name, getattr(self, name), low, high, unit))

    @property
    def params(self) -> np.ndarray:
        """``np.array([l1, l2, m1, m2])``, the layout the compiled kernels take."""
        return np.array([self.l1, self.l2, self.m1, self.m2])

    def perturbed(self, length_error: float = 0.0, mass_error: float = 0.0) -> "TwoLinkArm":
        """The same arm with both lengths scaled by ``1 + length_error`` and both masses by
        ``1 + mass_error`` (the ±50 % errors of §4.4 are ``±0.5``).

        Parameters
        ----------
        length_error, mass_error : float, optional
            Relative errors, finite numbers > -1 (default 0).

        Raises
        ------
        ValueError
            If an error is not a finite number > -1, or the perturbed arm leaves
            :data:`LENGTH_RANGE` or :data:`MASS_RANGE`; the message names the error.
        """
        kl = 1.0 + scalar_in("length_error", length_error, -1.0, np.inf, low_open=True)
        km = 1.0 + scalar_in("mass_error", mass_error, -1.0, np.inf, low_open=True)
        values = {"l1": self.l1 * kl, "l2": self.l2 * kl, "m1": self.m1 * km, "m2": self.m2 * km}
        for name, v in values.items():
            (low, high), unit = (LENGTH_RANGE, "m") if name[0] == "l" else (MASS_RANGE, "kg")
            if not low <= v <= high:
                error = "length_error" if name[0] == "l" else "mass_error"
                raise ValueError(f"{error} = {length_error if name[0] == 'l' else mass_error!r} makes {name} = {v:g} "
                                 f"{unit}, outside its range [{low:g}, {high:g}] {unit}")
        return TwoLinkArm(**values)

    # -- Eq 11 ---------------------------------------------------------------------------
    def _terms(self, q, qd):
        q = finite_array("q", q, (2,))
        qd = finite_array("qd", np.zeros_like(q) if qd is None else qd, (2,))
        q, qd = np.broadcast_arrays(q, qd)
        lead = q.shape[:-1]
        x = np.ascontiguousarray(np.concatenate([q, qd], axis=-1).reshape(-1, 4))
        d = np.empty((x.shape[0], 2, 2))
        c = np.empty((x.shape[0], 2, 2))
        _terms_batch(self.params, x, d, c)
        return d.reshape(lead + (2, 2)), c.reshape(lead + (2, 2))

    def inertia(self, q) -> np.ndarray:
        """Inertia matrix D(q) of Eq 11, shape ``q.shape[:-1] + (2, 2)``."""
        return self._terms(q, None)[0]

    def coriolis(self, q, qd) -> np.ndarray:
        """Centrifugal and Coriolis matrix C(q, qd) of Eq 11, shape ``q.shape[:-1] + (2, 2)``."""
        return self._terms(q, qd)[1]

    def forward_dynamics(self, x, u) -> np.ndarray:
        """State derivative ``[qd, D^-1 (u - C qd)]`` of Eq 1 for ``x = [q, qd]``.

        Parameters
        ----------
        x : array_like, shape (..., 4)
        u : array_like, shape (..., 2)
            Joint torques in N m, ``|u| <= TORQUE_LIMIT`` (1e9).

        Raises
        ------
        ValueError
            On a wrong shape, a non-finite entry or a torque beyond :data:`TORQUE_LIMIT`.
        """
        x = finite_array("x", x, (4,))
        u = check_torques("u", u)
        lead = np.broadcast_shapes(x.shape[:-1], u.shape[:-1])
        x = np.broadcast_to(x, lead + (4,))
        u = np.broadcast_to(u, lead + (2,))
        xf = np.ascontiguousarray(x.reshape(-1, 4))
        uf = np.ascontiguousarray(u.reshape(-1, 2))
        acc = np.empty((xf.shape[0], 2))
        _accel_batch(self.params, xf, uf, acc)
        return np.concatenate([xf[:, 2:], acc], axis=1).reshape(lead + (4,))

    def kinetic_energy(self, x) -> np.ndarray:
        """Kinetic energy ``0.5 qd^T D(q) qd`` (conserved when u = 0: no gravity, no friction)."""
        x = finite_array("x", x, (4,))
        d = self.inertia(x[..., :2])
        qd = x[..., 2:]
        return 0.5 * np.einsum("...i,...ij,...j->...", qd, d, qd)

    def joint_positions(self, q) -> np.ndarray:
        """Base, elbow and tip positions in the plane, shape ``q.shape[:-1] + (3, 2)``."""
        q = finite_array("q", q, (2,))
        q1, q12 = q[..., 0], q[..., 0] + q[..., 1]
        elbow = np.stack([self.l1 * np.cos(q1), self.l1 * np.sin(q1)], axis=-1)
        tip = elbow + np.stack([self.l2 * np.cos(q12), self.l2 * np.sin(q12)], axis=-1)
        return np.stack([np.zeros_like(elbow), elbow, tip], axis=-2)
