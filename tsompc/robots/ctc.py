"""Computed-torque control of an n-joint robot with gravity compensation and per-joint torque limits.

    ctc = RobotCTC(robot, kp=[50] * n, kd=[11] * n)          # one design, or kp, kd (P, n)
    resp = simulate(ctc, RobotPlant(robot), robot_step(robot), x0=robot.x0)

``u = clip(M(q) (qdd_r + kd (qd_r - qd) + kp (q_r - q)) + C(q, qd) qd + g(q), -u_max, u_max)``
per joint, with M, C and g of the controller's model robot from the compiled fast path
(:mod:`tsompc.robots.fast`) and ``u_max`` the robot's effort limits (the MPC's box).  The
law of :class:`tsompc.ctc.ComputedTorque` with the gravity term added, and its two saturations
(``saturation="clip"`` per joint, or ``"scale"``: the feedback torque ``M v_fb`` scaled by the
largest factor in [0, 1] for which ``M qdd_r + C qd + g + alpha M v_fb`` fits the limits, gravity
and the other terms that are not feedback kept outside the scaled part; :func:`tsompc.ctc.scaled_torque`).

:class:`LimitedCTC` is the CTC that knows the robot's rate limits: the same law, with the ``scale``
saturation, tracking not the task's reference itself but a reference generated online from it by Ruckig
within the velocity, acceleration and jerk limits (:class:`tsompc.robots.reference.OnlineReference`):
for the step, the time-optimal rate-limited move from the start to the target.
"""

from __future__ import annotations

import numba
import numpy as np

from .._validation import kernel_rows
from ..ctc import SATURATIONS, feedback_scale
from .fast import _terms, workspace
from .model import Robot
from .mpc import torque_limits

__all__ = ["RobotCTC", "LimitedCTC"]


@numba.njit(cache=True)
def _ctc_batch(dyn, grav, kp, kd, x, r, a, umax, use_gravity, scale, out):
    """Computed torques of every row of ``x``: per-joint clipping, or with ``scale`` the direction-preserving
    saturation ``clip(u0 + alpha M v_fb)``, ``u0 = M a + C qd (+ g)`` (:func:`tsompc.ctc.feedback_scale`)."""
    n = dyn.shape[0]
    ws = workspace(n)
    M = np.empty((n, n))
    C = np.empty((n, n))
    g = np.empty(n)
    v = np.empty(n)
    u0 = np.empty(n)
    w = np.empty(n)
    for i in range(x.shape[0]):
        _terms(dyn, grav, x[i, :n], x[i, n:], M, C, g, ws)
        for j in range(n):
            f = kd[i, j] * (r[n + j] - x[i, n + j]) + kp[i, j] * (r[j] - x[i, j])
            v[j] = f if scale else a[j] + f
        for j in range(n):
            s = g[j] if use_gravity else 0.0
            t = 0.0
            for k in range(n):
                if scale:
                    s += M[j, k] * a[k] + C[j, k] * x[i, n + k]
                    t += M[j, k] * v[k]
                else:
                    s += M[j, k] * v[k] + C[j, k] * x[i, n + k]
            u0[j] = s
            w[j] = t
        alpha = feedback_scale(u0, w, umax) if scale else 0.0
        for j in range(n):
            s = u0[j] + alpha * w[j]
            out[i, j] = min(umax[j], max(-umax[j], s)) if np.isfinite(s) else s


def _gains(name, value, n):
    try:
        g = np.asarray(value, dtype=float)
    except (TypeError, ValueError):
        raise ValueError(f"{name} must be an array of finite numbers >= 0 of shape ({n},) or (P, {n}); "
                         f"got {value!r}") from None
    if not (g.shape == (n,) or (g.ndim == 2 and g.shape[1] == n and g.shape[0] >= 1)):
        raise ValueError(f"{name} has the wrong shape; expected ({n},) or (P, {n}), got {g.shape}")
    if not np.all(np.isfinite(g)) or np.any(g < 0.0):
        raise ValueError(f"{name} must be finite and >= 0 for every joint; got {g.tolist()}")
    return g


class RobotCTC:
    """Computed-torque controller of an n-joint robot, for one design or a population.

    Parameters
    ----------
    robot : Robot
        The model the controller inverts (the plant may differ).
    kp, kd : array_like, shape (n,) or (P, n)
        Gains per joint (1/s^2 and 1/s), finite and >= 0.
    u_max : float or array_like (n,), optional
        Per-joint torque bound in N m (default the robot's effort limits).
    gravity_compensation : bool, optional
        Add ``g(q)`` (default True; False gives the law of :mod:`tsompc.ctc`, blind to gravity).
    saturation : {"clip", "scale"}, optional
        Per-joint clipping (default) or the direction-preserving scaling of the feedback torque
        (:data:`tsompc.ctc.SATURATIONS`).
    """

    preview = 0

    def __init__(self, robot: Robot, kp, kd, u_max=None, gravity_compensation: bool = True, saturation: str = "clip"):
        if not isinstance(robot, Robot):
            raise ValueError(f"robot must be a tsompc.robots.Robot; got {type(robot).__name__}")
        if saturation not in SATURATIONS:
            raise ValueError(f"saturation must be one of {SATURATIONS}; got {saturation!r}")
        self.saturation = saturation
        n = robot.dof
        kp, kd = _gains("kp", kp, n), _gains("kd", kd, n)
        try:
            shape = np.broadcast_shapes(kp.shape, kd.shape)
        except ValueError:
            raise ValueError(f"kp and kd must hold the same number of designs; got shapes {kp.shape} and "
                             f"{kd.shape}") from None
        shape = (1, n) if shape == (n,) else shape
        self.robot = robot
        self.n_joints = n
        self.kp = kernel_rows(kp, shape)
        self.kd = kernel_rows(kd, shape)
        self.n_agents = shape[0]
        self.u_max = torque_limits(robot, u_max)
        self.gravity_compensation = bool(gravity_compensation)

    def control(self, x, r, a) -> np.ndarray:
        """Torques (P, n) for the states ``x`` (P, 2n), the reference ``r`` ((k,) 2n, only ``r[0]`` used)
        and its acceleration ``a`` (n,)."""
        n = self.n_joints
        x = np.ascontiguousarray(x, dtype=float)
        if x.shape != (self.n_agents, 2 * n):
            raise ValueError(f"x has the wrong shape; expected {(self.n_agents, 2 * n)}, got {x.shape}")
        r = np.asarray(r, dtype=float)
        r0 = np.ascontiguousarray(r[0] if r.ndim == 2 else r)
        a = np.ascontiguousarray(a, dtype=float)
        if r0.shape != (2 * n,) or a.shape != (n,):
            raise ValueError(f"r must have shape (k, {2 * n}) and a shape ({n},); got {r.shape} and {a.shape}")
        out = np.empty((self.n_agents, n))
        _ctc_batch(self.robot.dyn, self.robot.grav, self.kp, self.kd, x, r0, a, self.u_max, self.gravity_compensation,
                   self.saturation == "scale", out)
        return out

    def __repr__(self) -> str:
        return (f"RobotCTC(n_agents={self.n_agents}, robot={self.robot.name!r}, u_max={self.u_max.tolist()}, "
                f"saturation={self.saturation!r})")


class LimitedCTC(RobotCTC):
    """:class:`RobotCTC` (``saturation="scale"`` by default) tracking the task's reference through the
    rate-, acceleration- and jerk-limited generator :class:`~tsompc.robots.reference.OnlineReference`.

    Every sample the generator's state (``q_r, qd_r, qdd_r``) is the reference of the computed torque, and
    the generator moves one ``Ts`` toward the task's reference of that sample.  It starts, at the first
    sample after :meth:`reset` (which :func:`tsompc.closed_loop.simulate` calls), from the measured state of
    the loops at rest (they must all start at one configuration); ``limits`` default to
    :func:`tsompc.robots.reference.reference_limits`.
    """

    def __init__(self, robot: Robot, kp, kd, u_max=None, gravity_compensation: bool = True,
                 saturation: str = "scale", Ts: float = 0.01, limits=None):
        from .reference import OnlineReference

        super().__init__(robot, kp, kd, u_max, gravity_compensation, saturation)
        self.Ts = float(Ts)
        self.generator = OnlineReference(robot, self.Ts, limits)
        self._started = False

    def reset(self) -> None:
        """Forget the generator's state: the next :meth:`control` starts it from the measured state."""
        self._started = False

    def control(self, x, r, a) -> np.ndarray:
        """Torques (P, n) for the states ``x`` (P, 2n) toward the task's reference ``r`` ((k,) 2n, ``r[0]``)
        and acceleration ``a`` (n,), through the generator."""
        n = self.n_joints
        x = np.asarray(x, dtype=float)
        if x.shape != (self.n_agents, 2 * n):
            raise ValueError(f"x has the wrong shape; expected {(self.n_agents, 2 * n)}, got {x.shape}")
        r = np.asarray(r, dtype=float)
        r0 = r[0] if r.ndim == 2 else r
        if r0.shape != (2 * n,):
            raise ValueError(f"r must have shape (k, {2 * n}); got {r.shape}")
        if not self._started:
            if not np.allclose(x, x[:1], rtol=0.0, atol=1e-12):
                raise ValueError("the loops of a LimitedCTC population must start at one state")
            self.generator.reset(x[0, :n], x[0, n:])
            self._started = True
        q, qd, qdd = self.generator.step(r0[:n], r0[n:], a)
        return super().control(x, np.concatenate([q, qd]), qdd)

    def __repr__(self) -> str:
        return (f"LimitedCTC(n_agents={self.n_agents}, robot={self.robot.name!r}, u_max={self.u_max.tolist()}, "
                f"saturation={self.saturation!r})")
