"""The computed-torque controller (CTC) the paper compares the MPC with (§4.1, Table 1).

    ctc = ComputedTorque(TwoLinkArm(), kp=[50, 50], kd=[11, 11])     # one design
    ctc = ComputedTorque(TwoLinkArm(), kp=KP, kd=KD)                 # KP, KD (P, 2): P designs
    resp = simulate(ctc, Plant(), step())                           # sampled at Ts, ZOH

The law is ``u = D(q) (qdd_r + kd (qd_r - qd) + kp (q_r - q)) + C(q, qd) qd`` with the
controller's own model arm, which may differ from the plant's (§4.4).  With a
perfect model and a continuous implementation the tracking error ``e = q_r - q`` of
each joint obeys ``e'' + kd e' + kp e = 0``; sampled at ``Ts`` with the torque held
(the closed loop of :func:`tsompc.closed_loop.simulate`) it does so up to O(Ts).

The paper prints its CTC gains as ``kp ~ 10, kd ~ 40`` (Table 1).  Read as printed,
``s^2 + 40 s + 10`` has a slow root near -0.25 /s and takes 12 to 17 s to settle;
swapped, ``s^2 + 11 s + 50`` has damping ~0.8, i.e. the ~1.9 % overshoot and
0.5 s settling time Table 1 reports.  :func:`table1_gains` makes the reading explicit;
the chapter "Measuring a response" tests both.
"""

from __future__ import annotations

from typing import Mapping

import numba
import numpy as np
from scipy.linalg import expm

from ._validation import bounded_positive, positive_int, positive_scalar
from .arm import TORQUE_LIMIT, TwoLinkArm, dynamics_terms
from .paper import PAPER_TABLE1_CTC

__all__ = ["ComputedTorque", "table1_gains", "error_law", "PAPER_TABLE1_CTC", "GAIN_READINGS", "ERROR_LAWS"]

#: Sampled forms of the error law accepted by :func:`error_law`.
ERROR_LAWS = ("continuous", "zoh", "euler")

#: Readings of Table 1's gain names accepted by :func:`table1_gains`.
GAIN_READINGS = ("as-printed", "swapped")



@numba.njit(cache=True)
def _ctc_batch(p, kp, kd, x, r, a, out):
    """Computed torques of every row of ``x`` (n, 4); gains (n, 2), one reference."""
    for i in range(x.shape[0]):
        q1, q2, w1, w2 = x[i, 0], x[i, 1], x[i, 2], x[i, 3]
        v1 = a[0] + kd[i, 0] * (r[2] - w1) + kp[i, 0] * (r[0] - q1)
        v2 = a[1] + kd[i, 1] * (r[3] - w2) + kp[i, 1] * (r[1] - q2)
        d11, d12, d22, c11, c12, c21 = dynamics_terms(p, q2, w1, w2)
        out[i, 0] = d11 * v1 + d12 * v2 + c11 * w1 + c12 * w2
        out[i, 1] = d12 * v1 + d22 * v2 + c21 * w1


def _gains(name: str, value) -> np.ndarray:
    try:
        g = np.asarray(value, dtype=float)
    except (TypeError, ValueError):
        raise ValueError(f"{name} must be an array of finite numbers >= 0 of shape (2,) or (P, 2); "
                         f"got {value!r}") from None
    if not (g.shape == (2,) or (g.ndim == 2 and g.shape[1] == 2 and g.shape[0] >= 1)):
        raise ValueError(f"{name} has the wrong shape; expected (2,) or (P, 2), got {g.shape}")
    if not np.all(np.isfinite(g)) or np.any(g < 0.0):
        raise ValueError(f"{name} must be finite and >= 0 for every joint; got {g.tolist()}")
    return g


class ComputedTorque:
    """Computed-torque controller for one design or a population of designs.

    ``u = D(q) (qdd_r + kd (qd_r - qd) + kp (q_r - q)) + C(q, qd) qd`` (Eq 1 inverted,
    with D and C of Eq 11 evaluated on ``model_arm``).  Conforms to the closed-loop
    protocol of :mod:`tsompc.closed_loop` (``preview = 0``): the loop samples it at
    ``Ts`` and holds the torque over the sample.

    Parameters
    ----------
    model_arm : TwoLinkArm
        The arm model the controller inverts (the plant may differ, §4.4).
    kp, kd : array_like, shape (2,) or (P, 2)
        Proportional (1/s^2) and derivative (1/s) gains per joint, for one design or
        for ``P`` designs (a (2,) gain is shared by all designs).  Finite and >= 0:
        a negative gain puts a root of ``s^2 + kd s + kp`` in the right half-plane for
        any ``Ts``, never a design; zero lies on the stability boundary, where an
        optimizer's search box may end, so it is accepted (the loop then never
        settles and its FoD is inf) rather than stopping a tuning run.
    u_max : float, optional
        Torque limit in N m: every torque is clipped to ``[-u_max, u_max]`` per joint, the
        actuator of the MPC (500 N m, §4.1), in ``(0, TORQUE_LIMIT]`` (1e9 N m). Default None:
        unbounded, as the paper's CTC (its tuned designs stay within 13 N m on the step,
        chapter "Tuning the controllers").

    Attributes
    ----------
    kp, kd : ndarray, shape (P, 2)
    n_agents : int
        ``P`` (1 for a single design).
    preview : int
        0: the law needs the reference at the current sample only.

    Raises
    ------
    ValueError
        If ``model_arm`` is not a TwoLinkArm, or a gain is negative, non-finite or of
        the wrong shape, or ``kp`` and ``kd`` hold different numbers of designs, or
        ``u_max`` is not a finite number in ``(0, 1e9]`` N m.

    Examples
    --------
    >>> ctc = ComputedTorque(TwoLinkArm(), kp=[50.0, 50.0], kd=[11.0, 11.0])
    >>> ctc.control(np.zeros((1, 4)), np.array([[1.0, 1.0, 0.0, 0.0]]), np.zeros(2)).round(2)
    array([[12.8,  3.2]])
    """

    preview = 0

    def __init__(self, model_arm: TwoLinkArm, kp, kd, u_max: float | None = None):
        if not isinstance(model_arm, TwoLinkArm):
            raise ValueError(f"model_arm must be a TwoLinkArm; got {type(model_arm).__name__}")
        self.u_max = None if u_max is None else bounded_positive("u_max", u_max, TORQUE_LIMIT, "N m")
        kp = _gains("kp", kp)
        kd = _gains("kd", kd)
        try:
            shape = np.broadcast_shapes(kp.shape, kd.shape)
        except ValueError:
            raise ValueError(f"kp and kd must hold the same number of designs; got shapes {kp.shape} "
                             f"and {kd.shape}") from None
        shape = (1, 2) if shape == (2,) else shape
        self.model_arm = model_arm
        self.kp = np.ascontiguousarray(np.broadcast_to(kp, shape))
        self.kd = np.ascontiguousarray(np.broadcast_to(kd, shape))
        self.kp.flags.writeable = False
        self.kd.flags.writeable = False
        self.n_agents = shape[0]
        self._p = model_arm.params

    @property
    def natural_frequency(self) -> np.ndarray:
        """``sqrt(kp)`` in rad/s of each joint's error law ``e'' + kd e' + kp e = 0``, (P, 2)."""
        return np.sqrt(self.kp)

    @property
    def damping(self) -> np.ndarray:
        """Damping ratio ``kd / (2 sqrt(kp))`` of each joint's error law, (P, 2); inf if kp = 0."""
        with np.errstate(divide="ignore"):
            return self.kd / (2.0 * np.sqrt(self.kp))

    @property
    def error_poles(self) -> np.ndarray:
        """Roots of ``s^2 + kd s + kp`` per joint, shape (P, 2, 2) complex, slowest last."""
        disc = np.sqrt((self.kd * self.kd - 4.0 * self.kp).astype(complex))
        return np.stack([(-self.kd - disc) / 2.0, (-self.kd + disc) / 2.0], axis=-1)

    def control(self, x, r, a) -> np.ndarray:
        """Torques for the measured states.

        Parameters
        ----------
        x : array_like, shape (P, 4)
            States ``[q1, q2, qd1, qd2]`` of the ``P`` closed loops.
        r : array_like, shape (preview + 1, 4)
            Reference states from the current sample on (only ``r[0]`` is used).
        a : array_like, shape (2,)
            Reference acceleration at the current sample.

        Returns
        -------
        ndarray, shape (P, 2)
        """
        x = np.ascontiguousarray(x, dtype=float)
        if x.shape != (self.n_agents, 4):
            raise ValueError(f"x has the wrong shape; expected {(self.n_agents, 4)}, got {x.shape}")
        r = np.asarray(r, dtype=float)
        r0 = np.ascontiguousarray(r[0] if r.ndim == 2 else r)
        a = np.ascontiguousarray(a, dtype=float)
        if r0.shape != (4,) or a.shape != (2,):
            raise ValueError(f"r must have shape (n, 4) and a shape (2,); got {r.shape} and {a.shape}")
        out = np.empty((self.n_agents, 2))
        _ctc_batch(self._p, self.kp, self.kd, x, r0, a, out)
        if self.u_max is not None:
            np.clip(out, -self.u_max, self.u_max, out=out)     # NaN (a diverged state) stays NaN
        return out

    def __repr__(self) -> str:
        limit = "" if self.u_max is None else f", u_max={self.u_max:g}"
        return f"ComputedTorque(n_agents={self.n_agents}, model_arm={self.model_arm!r}{limit})"


def table1_gains(printed: str | Mapping[str, float], *, reading: str) -> tuple[np.ndarray, np.ndarray]:
    """``(kp, kd)`` per joint from the gain names of the paper's Table 1.

    Parameters
    ----------
    printed : str or mapping
        A CTC column of Table 1 (a key of :data:`PAPER_TABLE1_CTC`, e.g.
        ``"TSO-CTC"``) or a mapping with the printed names ``kp1, kd1, kp2, kd2``.
    reading : {"as-printed", "swapped"}
        "as-printed": ``kp = (kp1, kp2)``, ``kd = (kd1, kd2)``; "swapped":
        ``kp = (kd1, kd2)``, ``kd = (kp1, kp2)`` (the names exchanged). No default:
        the reading is a claim about the paper and must be stated.

    Returns
    -------
    kp, kd : ndarray, shape (2,)

    Examples
    --------
    >>> kp, kd = table1_gains("GWO-CTC", reading="swapped")
    >>> kp.tolist(), kd.tolist()
    ([49.5653, 48.3801], [11.2297, 11.0395])
    """
    if isinstance(printed, str):
        if printed not in PAPER_TABLE1_CTC:
            raise ValueError(f"printed must be one of {tuple(PAPER_TABLE1_CTC)} or a mapping; got {printed!r}")
        printed = PAPER_TABLE1_CTC[printed]
    if not isinstance(printed, Mapping):
        raise ValueError(f"printed must be a column name of Table 1 or a mapping; got {type(printed).__name__}")
    missing = [k for k in ("kp1", "kd1", "kp2", "kd2") if k not in printed]
    if missing:
        raise ValueError(f"printed must hold the gains kp1, kd1, kp2, kd2; missing {missing}")
    a = np.array([printed["kp1"], printed["kp2"]], dtype=float)
    b = np.array([printed["kd1"], printed["kd2"]], dtype=float)
    if reading == "as-printed":
        return a, b
    if reading == "swapped":
        return b, a
    raise ValueError(f"reading must be one of {GAIN_READINGS}; got {reading!r}")


def error_law(kp, kd, Ts: float, n: int, *, method: str = "continuous", e0=1.0, ed0=0.0) -> np.ndarray:
    """Tracking error of a perfect-model CTC: ``e'' + kd e' + kp e = 0`` sampled at ``k Ts``.

    For a constant set point, ``e = q_r - q`` of each joint obeys this linear
    second-order law when the model is exact; how it is sampled depends on the
    implementation of the loop:

    * ``"continuous"`` -- the exact solution of the continuous law at ``t = k Ts``
      (a continuous-time controller), via the matrix exponential of
      ``[[0, 1], [-kp, -kd]] Ts``;
    * ``"zoh"`` -- the law with ``v = kp e + kd e'`` held over each sample while the
      joint integrates it exactly (``e' -= Ts v``, ``e += Ts e' - Ts^2 v / 2``): the
      sampled CTC on the exact plant if D and C did not change within a sample;
    * ``"euler"`` -- the same loop with the plant integrated by one forward-Euler step
      per sample (``e += Ts e'``, ``e' -= Ts v``): what a perfect-model CTC gives when
      the arm is simulated by forward Euler at ``Ts``, because the cancellation of D
      and C is then exact at every sample.

    Parameters
    ----------
    kp, kd : array_like
        Gains (broadcast together, any shape), finite and >= 0.
    Ts : float
        Sampling period in s, > 0.
    n : int
        Number of samples (``k = 0 .. n-1``), >= 1.
    method : {"continuous", "zoh", "euler"}, optional
    e0, ed0 : array_like, optional
        Initial error and error rate (defaults 1 and 0: a unit step from rest).

    Returns
    -------
    ndarray, shape ``broadcast(kp, kd, e0, ed0).shape + (n,)``
        The error at ``t = k Ts`` (time on the last axis); ``1 - e`` is the unit-step
        response of the joint.

    Examples
    --------
    >>> error_law(50.0, 11.0, 0.01, 3, method="euler").round(4).tolist()
    [1.0, 1.0, 0.995]
    """
    kp = np.asarray(kp, dtype=float)
    kd = np.asarray(kd, dtype=float)
    for name, g in (("kp", kp), ("kd", kd)):
        if not np.all(np.isfinite(g)) or np.any(g < 0.0):
            raise ValueError(f"{name} must be finite and >= 0; got {g.tolist()}")
    h = positive_scalar("Ts", Ts)
    n = positive_int("n", n)
    if method not in ERROR_LAWS:
        raise ValueError(f"method must be one of {ERROR_LAWS}; got {method!r}")
    e0 = np.asarray(e0, dtype=float)
    ed0 = np.asarray(ed0, dtype=float)
    if not (np.all(np.isfinite(e0)) and np.all(np.isfinite(ed0))):
        raise ValueError("e0 and ed0 must be finite")
    shape = np.broadcast_shapes(kp.shape, kd.shape, e0.shape, ed0.shape)
    kp, kd = np.broadcast_to(kp, shape), np.broadcast_to(kd, shape)
    phi = np.empty(shape + (2, 2))
    if method == "continuous":
        a = np.zeros(shape + (2, 2))
        a[..., 0, 1] = 1.0
        a[..., 1, 0] = -kp
        a[..., 1, 1] = -kd
        phi = expm(a * h)
    elif method == "zoh":
        phi[..., 0, 0] = 1.0 - kp * h * h / 2.0
        phi[..., 0, 1] = h - kd * h * h / 2.0
        phi[..., 1, 0] = -kp * h
        phi[..., 1, 1] = 1.0 - kd * h
    else:
        phi[..., 0, 0] = 1.0
        phi[..., 0, 1] = h
        phi[..., 1, 0] = -kp * h
        phi[..., 1, 1] = 1.0 - kd * h
    z = np.stack(np.broadcast_arrays(e0, ed0, np.empty(shape))[:2], axis=-1)
    out = np.empty(shape + (n,))
    for k in range(n):
        out[..., k] = z[..., 0]
        z = np.einsum("...ij,...j->...i", phi, z)
    return out
