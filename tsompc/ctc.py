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

The family a control engineer builds at a torque limit (``saturation``, ``bandwidth``): per-joint
clipping (``"clip"``, the plain CTC), the direction-preserving scaling of the feedback torque
(``"scale"``, :func:`scaled_torque`), and the two-degree-of-freedom CTC, a critically damped
reference prefilter (:class:`Prefilter`) whose rate and acceleration are fed forward, with either
saturation.
"""

from __future__ import annotations

from typing import Mapping

import numba
import numpy as np
from scipy.linalg import expm

from ._validation import bounded_positive, positive_int, positive_scalar
from .arm import TORQUE_LIMIT, TwoLinkArm, dynamics_terms
from .paper import PAPER_TABLE1_CTC

__all__ = ["ComputedTorque", "Prefilter", "scaled_torque", "feedback_scale", "table1_gains", "error_law",
           "PAPER_TABLE1_CTC", "GAIN_READINGS", "ERROR_LAWS", "SATURATIONS", "BANDWIDTH_LIMIT"]

#: Sampled forms of the error law accepted by :func:`error_law`.
ERROR_LAWS = ("continuous", "zoh", "euler")

#: Readings of Table 1's gain names accepted by :func:`table1_gains`.
GAIN_READINGS = ("as-printed", "swapped")

#: How a torque-limited CTC saturates: ``"clip"`` each joint's torque on its own (bends the commanded
#: acceleration's direction), ``"scale"`` the feedback part by one factor so that the torque fits the
#: limits, keeping the direction (:func:`scaled_torque`), then clip what is left.
SATURATIONS = ("clip", "scale")

#: Largest prefilter bandwidth in rad/s accepted by :class:`Prefilter` (far above 1 / Ts).
BANDWIDTH_LIMIT = 1e6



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


@numba.njit(cache=True)
def feedback_scale(u0, w, umax):
    """The largest ``alpha`` in [0, 1] with ``|u0_j + alpha w_j| <= umax_j`` for every joint (0 when
    ``u0`` alone leaves the box in the direction ``w`` pushes; NaN in, NaN out)."""
    alpha = 1.0
    for j in range(u0.shape[0]):
        if not (np.isfinite(u0[j]) and np.isfinite(w[j])):
            return np.nan
        if w[j] > 0.0:
            lim = (umax[j] - u0[j]) / w[j]
        elif w[j] < 0.0:
            lim = (-umax[j] - u0[j]) / w[j]
        else:
            continue
        if lim < alpha:
            alpha = lim
    return max(alpha, 0.0)


@numba.njit(cache=True)
def _ctc_scaled_batch(p, kp, kd, x, r, a, umax, out):
    """Direction-preserving saturation: per row of ``x`` (n, 4), reference ``r`` (n, 4) and its
    acceleration ``a`` (n, 2), ``u = clip(u0 + alpha D v_fb)`` with ``u0 = D a + C qd`` and ``alpha``
    of :func:`feedback_scale`."""
    u0 = np.empty(2)
    w = np.empty(2)
    for i in range(x.shape[0]):
        q1, q2, w1, w2 = x[i, 0], x[i, 1], x[i, 2], x[i, 3]
        f1 = kd[i, 0] * (r[i, 2] - w1) + kp[i, 0] * (r[i, 0] - q1)
        f2 = kd[i, 1] * (r[i, 3] - w2) + kp[i, 1] * (r[i, 1] - q2)
        d11, d12, d22, c11, c12, c21 = dynamics_terms(p, q2, w1, w2)
        u0[0] = d11 * a[i, 0] + d12 * a[i, 1] + c11 * w1 + c12 * w2
        u0[1] = d12 * a[i, 0] + d22 * a[i, 1] + c21 * w1
        w[0] = d11 * f1 + d12 * f2
        w[1] = d12 * f1 + d22 * f2
        alpha = feedback_scale(u0, w, umax)
        for j in range(2):
            s = u0[j] + alpha * w[j]
            out[i, j] = min(umax[j], max(-umax[j], s)) if np.isfinite(s) else s


def scaled_torque(u0, w, u_max) -> np.ndarray:
    """The direction-preserving saturation of a computed torque, in NumPy (the compiled kernels'
    definition and their test oracle).

    ``u0`` (P, n) the terms that are not feedback (``D a_r + C qd``, and ``g`` for a robot), ``w``
    (P, n) the feedback torque ``D v_fb``, ``u_max`` (n,) or scalar: returns
    ``clip(u0 + alpha w, -u_max, u_max)`` with ``alpha`` the largest number in [0, 1] for which
    ``u0 + alpha w`` fits the limits (0 when ``u0`` alone does not fit in the direction ``w`` pushes).
    Where ``u0`` fits, the result is ``u0 + alpha w``: the commanded acceleration keeps the direction of
    the feedback's, and the decoupling of computed torque survives the saturation.
    """
    u0, w = np.atleast_2d(np.asarray(u0, dtype=float)), np.atleast_2d(np.asarray(w, dtype=float))
    umax = np.broadcast_to(np.asarray(u_max, dtype=float), u0.shape[1:])
    with np.errstate(divide="ignore", invalid="ignore", over="ignore"):
        lim = np.where(w > 0, (umax - u0) / w, np.where(w < 0, (-umax - u0) / w, np.inf))
    alpha = np.clip(np.minimum(lim.min(axis=1), 1.0), 0.0, None)
    return np.clip(u0 + alpha[:, None] * w, -umax, umax)


class Prefilter:
    """The reference prefilter of a two-degree-of-freedom CTC: a critically damped second-order filter
    ``y'' = w^2 (q_r - y) - 2 w y'`` of the reference position per joint, one bandwidth ``w`` (rad/s)
    per design, discretised exactly with ``q_r`` held over each sample (exact for a step).

    ``reset()`` forgets the state; the first ``output(x, q_r)`` starts the filter at the measured
    joint positions and rates; each call returns ``(y, y', a)`` at the current sample (P, n each)
    and advances the filter by one sample. ``a = (y'(k + 1) - y'(k)) / Ts`` is the filter's mean
    acceleration over the sample, the one a torque held over the sample (ZOH) can produce: it tends
    to the instantaneous ``y''`` as ``w Ts -> 0``, and a filter much faster than the sample passes
    the step within one sample with no acceleration to feed forward (the CTC tracks the step itself
    from the next sample on), where the instantaneous ``y'' = w^2 e`` would demand an unbounded torque.
    """

    def __init__(self, bandwidth, n_agents: int, n_joints: int, Ts: float):
        w = np.asarray(bandwidth, dtype=float)
        if w.ndim > 1 or (w.ndim == 1 and w.size not in (1, n_agents)) or not np.all(np.isfinite(w)) \
                or np.any(w <= 0.0) or np.any(w > BANDWIDTH_LIMIT):
            raise ValueError(f"bandwidth must be a number or {n_agents} numbers in (0, {BANDWIDTH_LIMIT:g}] rad/s; "
                             f"got {np.asarray(bandwidth).tolist()!r}")
        self.bandwidth = np.ascontiguousarray(np.broadcast_to(w.reshape(-1), (n_agents,)))[:, None]
        self.bandwidth.flags.writeable = False
        self.Ts = positive_scalar("Ts", Ts)
        self.n_joints = n_joints
        self.reset()

    def reset(self) -> None:
        self._y = None
        self._yd = None

    def output(self, x, target):
        n = self.n_joints
        if self._y is None:
            self._y, self._yd = x[:, :n].copy(), x[:, n:].copy()
        w, h = self.bandwidth, self.Ts
        e, ed = self._y - target, self._yd
        y, yd = self._y, self._yd
        c, decay = ed + w * e, np.exp(-w * h)
        self._y = target + (e + c * h) * decay
        self._yd = (ed - w * c * h) * decay
        return y, yd, (self._yd - yd) / h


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
        Torque limit in N m per joint, the actuator of the MPC (500 N m, §4.1), in
        ``(0, TORQUE_LIMIT]`` (1e9 N m). Default None: unbounded, as the paper's CTC (its tuned designs
        stay within 13 N m on the step, chapter "Tuning the controllers").
    saturation : {"clip", "scale"}, optional
        How the limit is met (:data:`SATURATIONS`). ``"clip"`` (default): every joint's torque clipped
        on its own, which bends the commanded acceleration's direction. ``"scale"``: the
        feedback torque ``D v_fb`` (``v_fb = kd (qd_r - qd) + kp (q_r - q)``) is scaled by the largest
        factor in [0, 1] for which ``D a_r + C qd + alpha D v_fb`` fits the limits, the terms that are
        not feedback kept, then what is left clipped (:func:`scaled_torque`): the standard remedy that
        keeps the decoupling computed torque exists for. The two agree wherever nothing saturates.
    bandwidth : float or array_like (P,), optional
        A two-degree-of-freedom CTC: the law tracks the output ``y`` of a critically damped
        second-order prefilter of the reference position (:class:`Prefilter`, bandwidth in rad/s per
        design, in ``(0, 1e6]``), with the filter's rate and acceleration fed forward in place of the
        reference's. Default None: no prefilter (the law tracks the reference itself).
    Ts : float, optional
        Sample time of the prefilter in s (default 0.01, §4.1); with a prefilter the closed loop
        checks it against the plant's.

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
        ``u_max`` is not a finite number in ``(0, 1e9]`` N m, or ``saturation`` is not one of
        :data:`SATURATIONS`, or ``bandwidth`` is not one or ``P`` numbers in ``(0, 1e6]``.

    Examples
    --------
    >>> ctc = ComputedTorque(TwoLinkArm(), kp=[50.0, 50.0], kd=[11.0, 11.0])
    >>> ctc.control(np.zeros((1, 4)), np.array([[1.0, 1.0, 0.0, 0.0]]), np.zeros(2)).round(2)
    array([[12.8,  3.2]])
    >>> strong = ComputedTorque(TwoLinkArm(), kp=[1e4, 1e4], kd=[200.0, 200.0], u_max=5.0, saturation="scale")
    >>> strong.control(np.zeros((1, 4)), np.array([[1.0, 0.5, 0.0, 0.0]]), np.zeros(2)).round(3)
    array([[5.   , 1.207]])
    """

    preview = 0

    def __init__(self, model_arm: TwoLinkArm, kp, kd, u_max: float | None = None, saturation: str = "clip",
                 bandwidth=None, Ts: float = 0.01):
        if not isinstance(model_arm, TwoLinkArm):
            raise ValueError(f"model_arm must be a TwoLinkArm; got {type(model_arm).__name__}")
        self.u_max = None if u_max is None else bounded_positive("u_max", u_max, TORQUE_LIMIT, "N m")
        if saturation not in SATURATIONS:
            raise ValueError(f"saturation must be one of {SATURATIONS}; got {saturation!r}")
        self.saturation = saturation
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
        self.prefilter = None if bandwidth is None else Prefilter(bandwidth, self.n_agents, 2, Ts)
        #: The prefilter's sample time (None without one: the law itself is static)
        self.Ts = None if self.prefilter is None else self.prefilter.Ts
        # the limits the scaled kernel keeps to: the actuator's for "scale", none for "clip" (clipped after it)
        self._limits = np.full(2, np.inf if self.u_max is None or saturation == "clip" else self.u_max)

    def reset(self) -> None:
        """Forget the prefilter's state (the closed loop calls this first); nothing else is kept."""
        if self.prefilter is not None:
            self.prefilter.reset()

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
        if self.prefilter is None and self.saturation == "clip":
            _ctc_batch(self._p, self.kp, self.kd, x, r0, a, out)
            if self.u_max is not None:
                np.clip(out, -self.u_max, self.u_max, out=out)     # NaN (a diverged state) stays NaN
            return out
        P = self.n_agents
        if self.prefilter is None:
            ref, acc = np.broadcast_to(r0, (P, 4)), np.broadcast_to(a, (P, 2))
        else:
            y, yd, acc = self.prefilter.output(x, r0[:2])
            ref = np.concatenate([y, yd], axis=1)
        _ctc_scaled_batch(self._p, self.kp, self.kd, x, np.ascontiguousarray(ref), np.ascontiguousarray(acc),
                          self._limits, out)
        if self.saturation == "clip" and self.u_max is not None:
            np.clip(out, -self.u_max, self.u_max, out=out)
        return out

    def __repr__(self) -> str:
        limit = "" if self.u_max is None else f", u_max={self.u_max:g}, saturation={self.saturation!r}"
        pre = "" if self.prefilter is None else ", prefilter"
        return f"ComputedTorque(n_agents={self.n_agents}, model_arm={self.model_arm!r}{limit}{pre})"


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
