"""Reference trajectories: the unit step of §4.1 and the Fourier series of Eq 12.

    ref = step()                                  # both joints to 1 rad at t = 0
    ref = fourier(**PAPER_FOURIER)                # Eq 12 with the coefficients of §4.3
    R, Acc = ref.sample(Ts=0.01, n=301)           # states [q, qd] and qdd at k Ts

A trajectory is a function of time returning angles, rates and accelerations, so
that a controller can preview it beyond the end of a simulation (the MPC looks
``Hp`` samples ahead) and a computed-torque controller can use its acceleration.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from ._validation import finite_array, positive_int, positive_scalar
from .paper import PAPER_FOURIER

__all__ = ["Trajectory", "step", "fourier", "PAPER_FOURIER"]


@dataclass(frozen=True)
class Trajectory:
    """A joint-space reference ``t -> (q, qd, qdd)``, each of shape ``t.shape + (n,)`` (``n = 2`` for
    the paper's arm).

    Use :func:`step` or :func:`fourier` to build one.
    """

    name: str
    _fn: object = field(repr=False)

    def __call__(self, t):
        """Angles, rates and accelerations at the times ``t`` (s)."""
        t = finite_array("t", t)
        return self._fn(t)

    def sample(self, Ts: float, n: int) -> tuple[np.ndarray, np.ndarray]:
        """The reference at ``t = k Ts``, ``k = 0..n-1``.

        Returns
        -------
        states : ndarray, shape (n, 4)
            ``[q1, q2, qd1, qd2]`` at each sample (``[q, qd]``, 2 x joints wide, for a robot).
        acc : ndarray, shape (n, 2)
            ``[qdd1, qdd2]`` at each sample (one column per joint).
        """
        Ts = positive_scalar("Ts", Ts)
        n = positive_int("n", n)
        q, qd, qdd = self(np.arange(n) * Ts)
        return np.ascontiguousarray(np.concatenate([q, qd], axis=1)), np.ascontiguousarray(qdd)


def step(amplitude=(1.0, 1.0)) -> Trajectory:
    """Set point ``q_ref = amplitude`` for ``t >= 0`` (zero rate and acceleration).

    The default is the unit step of both joints used to tune every controller (§4.1).
    """
    amp = finite_array("amplitude", amplitude, (2,))
    if amp.shape != (2,):
        raise ValueError(f"amplitude must have shape (2,); got {amp.shape}")

    def fn(t):
        q = np.broadcast_to(amp, np.shape(t) + (2,)).copy()
        return q, np.zeros_like(q), np.zeros_like(q)

    return Trajectory(f"step{tuple(amp.tolist())}", fn)


def fourier(a, b, q0, wf: float = 0.5) -> Trajectory:
    """Finite Fourier series of Eq 12 for each joint.

    ``q_i(t) = sum_l a_il cos(wf l t) + b_il sin(wf l t) + q0_i``, ``l = 1..N``;
    rates and accelerations are its exact derivatives.

    Parameters
    ----------
    a, b : array_like, shape (n, N)
        Cosine and sine amplitudes per joint (rad); ``n = 2`` for the paper's arm, any
        ``n >= 1`` for a robot (:func:`tsompc.robots.robot_fourier`).
    q0 : array_like, shape (n,)
        Offsets (rad).
    wf : float, optional
        Fundamental frequency in rad/s (default 0.5, so the period is 4 pi s).
    """
    a = finite_array("a", a)
    b = finite_array("b", b)
    q0 = finite_array("q0", q0)
    wf = positive_scalar("wf", wf)
    if a.ndim != 2 or a.shape[0] < 1 or a.shape[1] < 1 or b.shape != a.shape:
        raise ValueError(f"a and b must both have shape (n, N), one row per joint; got {a.shape} and {b.shape}")
    if q0.shape != (a.shape[0],):
        raise ValueError(f"q0 must have shape ({a.shape[0]},), one offset per joint; got {q0.shape}")
    w = wf * np.arange(1, a.shape[1] + 1)

    def fn(t):
        wt = np.multiply.outer(t, w)                      # (..., N)
        c, s = np.cos(wt), np.sin(wt)
        q = c @ a.T + s @ b.T + q0
        qd = (-s * w) @ a.T + (c * w) @ b.T
        qdd = (-c * w**2) @ a.T + (-s * w**2) @ b.T
        return q, qd, qdd

    return Trajectory("fourier", fn)
