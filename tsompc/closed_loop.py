"""Sampled closed loops: a controller and the nonlinear plant, one population at a time.

    resp = simulate(controller, plant, step(), duration=2.0)
    resp.q[0]          # joint angles of the first closed loop, shape (K + 1, 2)
    resp.diverged      # which closed loops were stopped as diverged
    resp.failed        # which were stopped because their controller returned no move
    resp[[0, 2]]       # the Response of loops 0 and 2 alone
    resp.to_frame()    # one tidy row per loop and sample

At every sample ``k`` the controller sees the measured state ``x(k)`` of each closed
loop and the reference from ``k`` to ``k + controller.preview``; the torque it
returns is held for one sample while the plant integrates Eq 1.

A controller is any object with

* ``n_agents`` -- how many closed loops it drives (1 for a single design, or the
  size of a population of candidate weights),
* ``preview`` -- how many samples of reference ahead it needs (0 for CTC, Hp for MPC),
* ``control(x, r, a) -> u`` -- ``x`` (n_agents, 4) states, ``r`` (preview + 1, 4)
  reference states from ``k`` on, ``a`` (2,) reference acceleration at ``k``; returns
  (n_agents, 2) torques.

A closed loop whose state leaves ``|q| <= q_bound`` or ``|qd| <= qd_bound`` or turns
non-finite is *diverged*: it is frozen at its last finite state, its torque is set to
zero from then on, and it is reported in ``Response.diverged`` / ``diverged_at``.
Optimizers propose such candidates and plant errors can cause them; they never
crash a run or leave a NaN behind.

A closed loop whose controller returns a non-finite torque has *failed*: the controller
found no move (a solver failure of an MPC built with ``on_failure="nan"``).  It is stopped
the same way (frozen, zero torque from then on) but reported in ``Response.failed`` /
``failed_at``, not as diverged; ``Response.stopped`` is either of the two.

Two optional imperfections enter the loop (:mod:`tsompc.disturbances`): measurement
``noise`` (the controller sees ``x(k) + n(k)``; the plant, the recorded response and the
divergence test keep the true state) and a torque ``disturbance`` (the plant receives
``u(k) + d(k)``; ``Response.u`` records the controller's ``u(k)``).  Both default to None,
which leaves the loop exactly as without them.

This loop is the reference definition. :meth:`tsompc.condensed.CondensedMPC.simulate` is a
compiled copy of it for the MPC alone (no Python per sample); ``tests/test_condensed.py``
holds the two bit-identical, divergence handling included, on both plant integrators.
The compiled copy has neither noise nor disturbances: such runs go through this loop
(:func:`tsompc.robustness.closed_loop` chooses).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ._validation import as_batch, check_samples, kernel_rows, positive_scalar
from .plant import Plant
from .trajectories import Trajectory

__all__ = ["Response", "simulate"]


@dataclass(frozen=True)
class Response:
    """Sampled closed-loop response of a population of ``P`` closed loops.

    Attributes
    ----------
    t : ndarray, shape (K + 1,)
        Sample times ``k Ts`` in s.
    x : ndarray, shape (P, K + 1, 2 n)
        States ``[q, qd]`` (``[q1, q2, qd1, qd2]`` for the paper's arm, ``n = 2``; ``n`` joints for a
        :class:`tsompc.robots.RobotPlant`); a diverged loop keeps its last finite state.
    u : ndarray, shape (P, K, n)
        Torques held over each sample (zero after divergence).
    r : ndarray, shape (K + 1, 2 n)
        Reference states at the sample times.
    diverged : ndarray of bool, shape (P,)
        Loops stopped because their state left the bounds or turned non-finite.
    diverged_at : ndarray of int, shape (P,)
        First sample at which the loop was found diverged, -1 if it never was.
    failed : ndarray of bool, shape (P,), optional
        Loops stopped because their controller returned a non-finite torque (a solver
        failure under ``on_failure="nan"``); never also ``diverged``.  Default: none.
    failed_at : ndarray of int, shape (P,), optional
        The sample after the one whose move failed (the loop is frozen from there on, as
        a diverged loop from ``diverged_at``), -1 if it never failed.  Default: all -1.

    Raises
    ------
    ValueError
        If the status arrays do not hold one entry per loop, ``failed_at`` disagrees
        with ``failed``, or a loop is marked both diverged and failed.
    """

    t: np.ndarray
    x: np.ndarray
    u: np.ndarray
    r: np.ndarray
    diverged: np.ndarray
    diverged_at: np.ndarray
    failed: np.ndarray | None = None
    failed_at: np.ndarray | None = None

    def __post_init__(self):
        P = np.shape(self.x)[0]
        diverged = np.asarray(self.diverged, dtype=bool)
        failed = np.zeros(P, dtype=bool) if self.failed is None else np.asarray(self.failed, dtype=bool)
        failed_at = np.full(P, -1) if self.failed_at is None else np.asarray(self.failed_at)
        for name, v in (("diverged", diverged), ("diverged_at", np.asarray(self.diverged_at)),
                        ("failed", failed), ("failed_at", failed_at)):
            if v.shape != (P,):
                raise ValueError(f"Response.{name} must hold one entry per loop, shape ({P},); got {v.shape}")
        if not np.array_equal(failed, failed_at >= 0):
            raise ValueError("Response.failed_at must be >= 0 exactly where Response.failed is True")
        if np.any(diverged & failed):
            raise ValueError("a loop of a Response cannot be both diverged and failed; got both for loops "
                             f"{np.flatnonzero(diverged & failed).tolist()}")
        object.__setattr__(self, "diverged", diverged)
        object.__setattr__(self, "failed", failed)
        object.__setattr__(self, "failed_at", failed_at)

    @property
    def n_joints(self) -> int:
        """Number of joints ``n``: the state holds ``2 n`` entries (2 for the paper's arm)."""
        return self.x.shape[-1] // 2

    @property
    def q(self) -> np.ndarray:
        """Joint angles, shape (P, K + 1, n)."""
        return self.x[..., :self.n_joints]

    @property
    def qd(self) -> np.ndarray:
        """Joint rates, shape (P, K + 1, n)."""
        return self.x[..., self.n_joints:]

    @property
    def error(self) -> np.ndarray:
        """Angle tracking error ``r - q``, shape (P, K + 1, n)."""
        return self.r[None, :, :self.n_joints] - self.q

    @property
    def stopped(self) -> np.ndarray:
        """Loops stopped for either reason, ``diverged | failed``, shape (P,)."""
        return self.diverged | self.failed

    @property
    def status(self) -> np.ndarray:
        """Each loop's status, ``"ok"``, ``"diverged"`` or ``"failed"``, shape (P,)."""
        return np.where(self.failed, "failed", np.where(self.diverged, "diverged", "ok"))

    def __len__(self) -> int:
        return self.x.shape[0]

    def select(self, loops) -> "Response":
        """The Response of the loops ``loops`` alone (same times and reference).

        Parameters
        ----------
        loops : int, slice, sequence of int or array of bool, shape (P,)
            Which loops; an int keeps the loop axis (a Response of one loop).

        Returns
        -------
        Response
            With ``x``, ``u`` and the four status arrays indexed by ``loops``.

        Raises
        ------
        IndexError
            If an index is out of range or a boolean mask does not have one entry per loop.
        TypeError
            If ``loops`` is not one of the kinds above.

        Examples
        --------
        >>> from tsompc import ComputedTorque, TwoLinkArm, step
        >>> ctc = ComputedTorque(TwoLinkArm(), kp=[[50, 50], [20, 20]], kd=[[11, 11], [9, 9]])
        >>> resp = simulate(ctc, Plant(), step(), duration=0.5)
        >>> len(resp), len(resp[1]), resp[[1]].x.shape
        (2, 1, (1, 51, 4))
        """
        P = len(self)
        if isinstance(loops, (bool, np.bool_)):
            raise TypeError(f"loops must be an int, a slice, a sequence of int or a boolean mask; got {loops!r}")
        if isinstance(loops, (int, np.integer)):
            if not -P <= loops < P:
                raise IndexError(f"loop {loops} is out of range for a Response of {P} loops")
            idx = np.array([int(loops) % P])
        elif isinstance(loops, slice):
            idx = np.arange(P)[loops]
        else:
            try:
                idx = np.asarray(loops)
            except Exception:                                   # pragma: no cover - exotic inputs
                idx = None
            if idx is None or idx.ndim != 1 or not (idx.dtype == bool or np.issubdtype(idx.dtype, np.integer)
                                                      or idx.size == 0):
                raise TypeError("loops must be an int, a slice, a sequence of int or a boolean mask; "
                                f"got {loops!r}")
            if idx.dtype == bool:
                if idx.shape != (P,):
                    raise IndexError(f"a boolean mask of loops must have shape ({P},); got {idx.shape}")
                idx = np.flatnonzero(idx)
            idx = idx.astype(int)
            if idx.size and (idx.min() < -P or idx.max() >= P):
                raise IndexError(f"loops {idx.tolist()} are out of range for a Response of {P} loops")
        return Response(t=self.t, x=self.x[idx], u=self.u[idx], r=self.r, diverged=self.diverged[idx],
                        diverged_at=self.diverged_at[idx], failed=self.failed[idx], failed_at=self.failed_at[idx])

    __getitem__ = select

    def to_frame(self):
        """One tidy row per loop and sample: a :class:`pandas.DataFrame`.

        Returns
        -------
        pandas.DataFrame
            ``P (K + 1)`` rows with the columns ``loop``, ``k``, ``t`` (s), ``q1``, ``q2``
            (rad), ``qd1``, ``qd2`` (rad/s), ``u1``, ``u2`` (N m, the torque held from
            ``t`` on; NaN on the last sample, which holds none), ``r_q1``, ``r_q2``,
            ``r_qd1``, ``r_qd2`` (the reference states) and the loop's ``status``
            (``"ok"``, ``"diverged"`` or ``"failed"``, see :attr:`status`) with ``stopped_at``
            (``diverged_at`` or ``failed_at``, -1 if it ran to the end).  With ``n`` joints the
            state, torque and reference columns run ``q1 .. qn``, ``qd1 .. qdn``, ``u1 .. un``.

        Examples
        --------
        >>> from tsompc import ComputedTorque, TwoLinkArm, step
        >>> resp = simulate(ComputedTorque(TwoLinkArm(), kp=[50, 50], kd=[11, 11]), Plant(), step(), 0.1)
        >>> df = resp.to_frame()
        >>> df.shape, df["status"].unique().tolist()
        ((11, 15), ['ok'])
        """
        import pandas as pd

        P, K1 = self.x.shape[:2]
        n = self.n_joints
        u = np.full((P, K1, n), np.nan)
        u[:, :K1 - 1] = self.u
        stopped_at = np.where(self.failed, self.failed_at, self.diverged_at)
        cols = {"loop": np.repeat(np.arange(P), K1), "k": np.tile(np.arange(K1), P),
                "t": np.tile(self.t, P)}
        states = [f"q{i + 1}" for i in range(n)] + [f"qd{i + 1}" for i in range(n)]
        for j, name in enumerate(states):
            cols[name] = self.x[:, :, j].ravel()
        for j in range(n):
            cols[f"u{j + 1}"] = u[:, :, j].ravel()
        for j, name in enumerate(states):
            cols["r_" + name] = np.tile(self.r[:, j], P)
        cols["status"] = np.repeat(self.status, K1)
        cols["stopped_at"] = np.repeat(stopped_at, K1)
        return pd.DataFrame(cols)


def simulate(controller, plant: Plant, reference: Trajectory, duration: float = 2.0, x0=None,
             q_bound: float = 100.0, qd_bound: float = 1000.0, noise=None, disturbance=None) -> Response:
    """Simulate ``controller`` on ``plant`` following ``reference`` for ``duration`` seconds.

    Parameters
    ----------
    controller : object
        See the module docstring for the three attributes it needs.
    plant : Plant or tsompc.robots.RobotPlant
        (A RobotPlant of ``n`` joints makes the states ``2 n`` wide and the torques ``n``; the
        controller, ``x0``, noise and disturbance follow.)
        One arm for all loops, or one per loop (its ``n_plants`` must be 1 or
        ``controller.n_agents``).
    reference : Trajectory
    duration : float, optional
        Simulated time in s (default 2.0); ``K = round(duration / Ts)`` samples.
    x0 : array_like, shape (4,) or (P, 4), optional
        Initial state (default: at rest at zero, as in §4).
    q_bound, qd_bound : float, optional
        Divergence thresholds on ``|q|`` (rad) and ``|qd|`` (rad/s).
    noise : MeasurementNoise or DifferencedNoise, optional
        Noise on the state the controller measures (default None: none), or any object
        with ``reset()`` and ``sample(k, P) -> (P, 4)``; reset before the first sample.
    disturbance : StepTorque, optional
        External torque added to the plant's input (default None: none), or any object
        with ``reset()`` and ``torque(k, t, P) -> (P, 2)``; reset before the first sample.

    Returns
    -------
    Response
        True states; ``u`` the controller's torques (without the disturbance).

    Raises
    ------
    TypeError
        If ``controller`` lacks ``n_agents``, ``preview`` or a callable ``control`` (the
        message names the argument and what is missing).
    ValueError
        On a plant that is not a :class:`~tsompc.plant.Plant`, a sample-time or population
        mismatch, a bad duration, bound or ``x0``, a run of more than
        :data:`~tsompc._validation.MAX_SAMPLES` (1e7) samples x loops (checked before
        anything is allocated), a noise or disturbance object without the methods above or
        returning the wrong shape or non-finite values, or a controller returning torques
        of the wrong shape.

    Examples
    --------
    >>> from tsompc import ComputedTorque, TwoLinkArm, step
    >>> from tsompc.disturbances import StepTorque
    >>> ctc = ComputedTorque(TwoLinkArm(), kp=[50, 50], kd=[11, 11])
    >>> resp = simulate(ctc, Plant(), step(), duration=3.0, disturbance=StepTorque(0.5, at=1.0))
    >>> bool(abs(resp.error[0, -1, 0]) > 1e-3)          # a load the CTC leaves an offset to
    True
    """
    nj = plant_joints(plant)
    nx = 2 * nj
    P, H = check_controller(controller)
    Ts_c = getattr(controller, "Ts", None)
    if Ts_c is not None and abs(float(Ts_c) - plant.Ts) > 1e-12 * plant.Ts:
        raise ValueError(f"the controller samples at Ts = {Ts_c} but the plant at Ts = {plant.Ts}; they must agree")
    duration = positive_scalar("duration", duration)
    q_bound = positive_scalar("q_bound", q_bound)
    qd_bound = positive_scalar("qd_bound", qd_bound)
    if plant.n_plants not in (1, P):
        raise ValueError(f"plant holds {plant.n_plants} arms but the controller drives {P} loops")
    Ts = plant.Ts
    K = loop_samples(duration, Ts, P, H)
    R, Acc = reference.sample(Ts, K + H + 1)
    x = np.zeros((P, nx)) if x0 is None else as_batch("x0", x0, nx)
    x = kernel_rows(x, (P, nx))

    X = np.empty((P, K + 1, nx))
    U = np.zeros((P, K, nj))
    X[:, 0] = x
    diverged_at = np.full(P, -1)
    failed_at = np.full(P, -1)
    alive = np.ones(P, dtype=bool)
    nxt = np.empty_like(x)
    bounds = np.array([q_bound] * nj + [qd_bound] * nj)
    _check_model("noise", noise, ("reset", "sample"))
    _check_model("disturbance", disturbance, ("reset", "torque"))
    plant.reset()
    if hasattr(controller, "reset"):
        controller.reset()
    if noise is not None:
        noise.reset()
    if disturbance is not None:
        disturbance.reset()
    for k in range(K):
        y = x if noise is None else x + _checked("noise", noise.sample(k, P), P, nx)
        u = np.asarray(controller.control(y, R[k:k + H + 1], Acc[k]), dtype=float)
        if u.shape != (P, nj):
            raise ValueError(f"controller returned torques of shape {u.shape}; expected {(P, nj)}")
        bad_u = ~np.all(np.isfinite(u), axis=1) & alive
        u = np.where(alive[:, None] & ~bad_u[:, None], u, 0.0)
        if disturbance is None:
            plant.step_into(x, np.ascontiguousarray(u), nxt)
        else:
            d = _checked("disturbance", disturbance.torque(k, k * Ts, P), P, nj)
            plant.step_into(x, np.ascontiguousarray(u + d), nxt)
        left = alive & ~bad_u & ~np.all(np.isfinite(nxt) & (np.abs(nxt) <= bounds), axis=1)
        if bad_u.any() or left.any():
            failed_at[bad_u] = k + 1
            diverged_at[left] = k + 1
            alive &= ~(bad_u | left)
        x = np.where(alive[:, None], nxt, x)
        U[:, k] = u
        X[:, k + 1] = x
    t = np.arange(K + 1) * Ts
    return Response(t=t, x=X, u=U, r=R[:K + 1].copy(), diverged=diverged_at >= 0, diverged_at=diverged_at,
                    failed=failed_at >= 0, failed_at=failed_at)


def plant_joints(plant) -> int:
    """Number of joints of a closed-loop plant: 2 for a :class:`~tsompc.plant.Plant`, ``plant.n_joints`` for a
    :class:`tsompc.robots.RobotPlant`; ``ValueError`` for anything else."""
    if isinstance(plant, Plant):
        return 2
    if type(plant).__name__ == "RobotPlant" and isinstance(getattr(plant, "n_joints", None), int):
        return plant.n_joints
    raise ValueError(f"plant must be a tsompc.plant.Plant or a tsompc.robots.RobotPlant; got {type(plant).__name__}")


def check_controller(controller) -> tuple[int, int]:
    """``(n_agents, preview)`` of a closed-loop controller, or ``TypeError`` naming what it lacks."""
    missing = [a for a in ("n_agents", "preview") if not hasattr(controller, a)]
    if not callable(getattr(controller, "control", None)):
        missing.append("control(x, r, a)")
    if missing:
        raise TypeError(f"controller must have n_agents, preview and a control(x, r, a) method (see "
                        f"tsompc.closed_loop); got {type(controller).__name__} without {', '.join(missing)}")
    P, H = controller.n_agents, controller.preview
    for name, v, low in (("n_agents", P, 1), ("preview", H, 0)):
        if isinstance(v, (bool, np.bool_)) or not isinstance(v, (int, np.integer)) or v < low:
            raise TypeError(f"controller.{name} must be an integer >= {low}; got {v!r}")
    return int(P), int(H)


def loop_samples(duration: float, Ts: float, n_loops: int, preview: int) -> int:
    """``K = round(duration / Ts)`` (>= 1), refused before any allocation if the run would hold
    more than :data:`~tsompc._validation.MAX_SAMPLES` samples x loops."""
    K = int(round(duration / Ts))
    if K < 1:
        raise ValueError(f"duration must be at least one sample Ts = {Ts}; got {duration}")
    check_samples(K + 1, n_loops)
    check_samples(K + preview + 1, 1, "duration / Ts + the controller's preview")
    return K


def _check_model(name: str, model, methods: tuple[str, ...]) -> None:
    if model is not None and not all(callable(getattr(model, m, None)) for m in methods):
        raise ValueError(f"{name} must be None or an object with the methods {', '.join(methods)} "
                         f"(see tsompc.disturbances); got {type(model).__name__}")


def _checked(name: str, value, P: int, width: int) -> np.ndarray:
    v = np.asarray(value, dtype=float)
    if v.shape != (P, width):
        raise ValueError(f"{name} returned an array of shape {v.shape}; expected {(P, width)}")
    if not np.all(np.isfinite(v)):
        raise ValueError(f"{name} returned a non-finite value")
    return v
