"""The paper's two tasks for an n-joint robot: the step of §4.1 and the Fourier trajectory of Eq 12.

    ref = robot_step(robot)                  # every joint from robot.q0 to q0 + 1 rad
    ref = robot_fourier(robot)               # Eq 12's profiles scaled to the robot's joint ranges
    scale = fourier_scale(robot)             # the per-joint factor that scaling applied

The Fourier trajectory keeps Eq 12's form (:func:`tsompc.trajectories.fourier`, its one home) and
its five harmonics of 0.5 rad/s: joint ``i`` follows the paper's joint ``1 + (i mod 2)`` (the two
printed profiles alternate along the chain), centred on the robot's start ``q0`` with the paper's
offsets, all of it (amplitudes and offsets) multiplied by a per-joint factor

.. math::

    s_i = \\min\\Bigl(1,\\; F_q \\frac{(q_{max,i} - q_{min,i})/2}{e_i},\\; F_{\\dot q} \\frac{\\dot q_{max,i}}{v_i}\\Bigr)

with ``e_i`` and ``v_i`` the largest excursion ``|q_i - q0_i|`` and rate of the unscaled profile
over a period, :data:`RANGE_FRACTION` ``F_q = 0.25`` of the joint's half range and
:data:`RATE_FRACTION` ``F_qd = 0.5`` of its velocity limit.  A joint without limits (the paper's
arm) keeps the paper's trajectory unchanged (``s_i = 1``): on :func:`~tsompc.robots.two_link` the
robot's trajectory *is* Eq 12 of §4.3.  The robot starts at rest at ``q0``, off the reference, as
the arm of §4.3 starts at rest at zero.
"""

from __future__ import annotations

import numpy as np

from .._validation import finite_array
from ..paper import PAPER_FOURIER
from ..trajectories import Trajectory, fourier
from .model import Robot

__all__ = ["robot_step", "robot_fourier", "fourier_scale", "RANGE_FRACTION", "RATE_FRACTION"]

#: Largest excursion of a scaled Fourier joint, as a fraction of its half range.
RANGE_FRACTION = 0.25
#: Largest rate of a scaled Fourier joint, as a fraction of its velocity limit.
RATE_FRACTION = 0.5


def _robot(robot) -> Robot:
    if not isinstance(robot, Robot):
        raise ValueError(f"robot must be a tsompc.robots.Robot; got {type(robot).__name__}")
    return robot


def robot_step(robot: Robot, amplitude=1.0) -> Trajectory:
    """The paper's step for a robot: every joint from its start ``robot.q0`` to ``q0 + amplitude``
    (a number or one per joint, rad) at ``t = 0``, zero rate and acceleration; ``ValueError`` if a
    target lies beyond a joint's position limits."""
    n = _robot(robot).dof
    amp = finite_array("amplitude", amplitude)
    amp = np.full(n, float(amp)) if amp.ndim == 0 else amp
    if amp.shape != (n,):
        raise ValueError(f"amplitude must be a number or one per joint, shape ({n},); got {amp.shape}")
    target = robot.q0 + amp
    bad = (target < robot.q_min) | (target > robot.q_max)
    if bad.any():
        raise ValueError(f"amplitude takes joints {np.flatnonzero(bad).tolist()} beyond their position limits")

    def fn(t):
        z = np.zeros(np.shape(t) + (n,))
        return z + target, z.copy(), z.copy()
    return Trajectory(f"step {robot.name}", fn)


def _profiles(n: int) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Eq 12's coefficients for joint ``i`` = the paper's joint ``i mod 2``: a, b (n, 5), offsets (n,)."""
    rows = np.arange(n) % 2
    return (np.asarray(PAPER_FOURIER["a"], float)[rows], np.asarray(PAPER_FOURIER["b"], float)[rows],
            np.asarray(PAPER_FOURIER["q0"], float)[rows])


def _extremes(a, b, q0, wf):
    """Largest |q - q_start| (from the offsets' origin) and |qd| of the unscaled profiles over a period."""
    t = np.linspace(0.0, 2 * np.pi / wf, 20001)      # extremes to ~1e-7 relative
    q, qd, _ = fourier(a, b, q0, wf)(t)
    return np.abs(q).max(axis=0), np.abs(qd).max(axis=0)


def fourier_scale(robot: Robot) -> np.ndarray:
    """The per-joint factors ``s_i`` (n,) of the module docstring, in (0, 1]."""
    n = _robot(robot).dof
    a, b, q0 = _profiles(n)
    wf = float(PAPER_FOURIER["wf"])
    excursion, rate = _extremes(a, b, q0, wf)
    half_range = (robot.q_max - robot.q_min) / 2.0
    with np.errstate(invalid="ignore", divide="ignore"):
        by_range = np.where(np.isfinite(half_range), RANGE_FRACTION * half_range / excursion, np.inf)
        by_rate = np.where(np.isfinite(robot.qd_max), RATE_FRACTION * robot.qd_max / rate, np.inf)
    return np.minimum(1.0, np.minimum(by_range, by_rate))


def robot_fourier(robot: Robot) -> Trajectory:
    """Eq 12 for ``robot``: the paper's profiles, scaled per joint by :func:`fourier_scale`, about ``q0``."""
    n = _robot(robot).dof
    a, b, q0 = _profiles(n)
    s = fourier_scale(robot)
    ref = fourier(a * s[:, None], b * s[:, None], robot.q0 + q0 * s, float(PAPER_FOURIER["wf"]))
    return Trajectory(f"fourier {robot.name}", ref._fn)
