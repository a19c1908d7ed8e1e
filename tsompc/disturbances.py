"""Measurement noise and torque disturbances for the closed loop of :mod:`tsompc.closed_loop`.

    noise = MeasurementNoise(sigma=[1e-3, 1e-3, 1e-2, 1e-2], seed=7)    # on the measured state
    load = StepTorque(amplitude=[0.5, 0.2], at=1.0)                       # a load from t = 1 s on
    resp = simulate(controller, plant, step(), duration=5.0, noise=noise, disturbance=load)

Two places where the real loop differs from the nominal one of §4, each an object that
:func:`tsompc.closed_loop.simulate` asks once per sample ``k`` (time ``t = k Ts``):

* **measurement noise** -- the controller sees ``x(k) + n(k)`` instead of the true state
  ``x(k)``; ``n(k)`` is white Gaussian, drawn from a seeded :class:`numpy.random.Generator`
  that :meth:`MeasurementNoise.reset` recreates at the start of every simulation, so that
  the same seed gives the same noise in every run (and every controller compared on it
  sees the same realisation).  The plant, the recorded response and the divergence test
  use the true state.
* **torque disturbance** -- the plant receives ``u(k) + d(k)`` held over the sample, where
  ``u(k)`` is the controller's torque (the one recorded in ``Response.u``, within the
  controller's own bounds) and ``d(k)`` an external load torque (:class:`StepTorque`:
  a step at ``at`` seconds, a constant bias with ``at = 0``).

Both accept per-loop values, shape (P, 4) or (P, 2), so that a population of closed
loops can carry different noise levels or loads and still run as one batch.  A
disturbance model is any object with ``reset()`` and ``torque(k, t, n_loops) -> (n_loops, 2)``;
a noise model any object with ``reset()`` and ``sample(k, n_loops) -> (n_loops, 4)``.
"""

from __future__ import annotations

import numpy as np

from ._validation import finite_array, nonnegative_scalar, positive_int

__all__ = ["MeasurementNoise", "StepTorque"]


def _per_loop(name: str, value, width: int, what: str) -> np.ndarray:
    """A finite array of shape (width,) or (P, width) (a scalar is repeated), as (1 or P, width)."""
    arr = finite_array(name, value)
    if arr.ndim == 0:
        arr = np.full(width, float(arr))
    if arr.ndim == 1 and arr.shape[0] == width:
        arr = arr[None, :]
    if arr.ndim != 2 or arr.shape[1] != width or arr.shape[0] < 1:
        raise ValueError(f"{name} must be a scalar, ({width},) or (P, {width}) {what}; got shape {np.shape(value)}")
    return np.ascontiguousarray(arr, dtype=float)


def _rows(name: str, arr: np.ndarray, n_loops: int) -> np.ndarray:
    if arr.shape[0] not in (1, n_loops):
        raise ValueError(f"{name} holds {arr.shape[0]} rows but the loop has {n_loops} closed loops")
    return arr


class MeasurementNoise:
    """White Gaussian noise on the measured state ``[q1, q2, qd1, qd2]``.

    Parameters
    ----------
    sigma : float or array_like, shape (4,) or (P, 4)
        Standard deviations, >= 0, in rad for the angles and rad/s for the rates: one
        for every component, one per component, or one row per closed loop.
    seed : int or numpy.random.SeedSequence
        Seed of the generator (``numpy.random.default_rng(seed)``), recreated by
        :meth:`reset`; required, so that every noisy result is reproducible.

    Notes
    -----
    At each sample one standard-normal array of shape (P, 4) is drawn and scaled by
    ``sigma``: the underlying normals depend on the seed and on the number of loops P,
    not on ``sigma``.  A loop with ``sigma = 0`` receives exactly zero noise, each loop of a
    population its own independent noise, and two populations of the same size and seed
    proportional realisations (so that a noise level can be scaled without redrawing).

    Examples
    --------
    >>> noise = MeasurementNoise(1e-3, seed=1)
    >>> noise.realization(3, n_loops=2).shape
    (3, 2, 4)
    """

    def __init__(self, sigma, seed):
        self.sigma = _per_loop("sigma", sigma, 4, "of standard deviations")
        if np.any(self.sigma < 0.0):
            raise ValueError(f"sigma must be >= 0 for every component; got {self.sigma.tolist()}")
        if isinstance(seed, (bool, np.bool_)) or not isinstance(seed, (int, np.integer, np.random.SeedSequence)):
            raise ValueError(f"seed must be an integer >= 0 or a numpy SeedSequence; got {seed!r}")
        if isinstance(seed, (int, np.integer)):
            positive_int("seed", seed, minimum=0)
        self.seed = seed
        self.reset()

    def reset(self) -> None:
        """Restart the noise sequence from ``seed`` (the closed loop calls this first)."""
        self._rng = np.random.default_rng(self.seed)

    def sample(self, k: int, n_loops: int) -> np.ndarray:
        """Noise ``n(k)`` of the next sample, shape (n_loops, 4); ``k`` is the sample index."""
        sigma = _rows("sigma", self.sigma, n_loops)
        return sigma * self._rng.standard_normal((n_loops, 4))

    def realization(self, n_samples: int, n_loops: int = 1) -> np.ndarray:
        """The noise a fresh simulation of ``n_samples`` samples adds, shape (n_samples, n_loops, 4).

        Resets the generator before and after, so that it does not disturb a later run.
        """
        n_samples = positive_int("n_samples", n_samples)
        n_loops = positive_int("n_loops", n_loops)
        self.reset()
        out = np.stack([self.sample(k, n_loops) for k in range(n_samples)])
        self.reset()
        return out

    def __repr__(self) -> str:
        return f"MeasurementNoise(sigma={self.sigma.tolist()}, seed={self.seed!r})"


class StepTorque:
    """An external torque ``d(t) = amplitude`` for ``t >= at`` (0 before), added to the plant's input.

    A step load applied at ``at`` seconds, or a constant bias with ``at = 0``.

    Parameters
    ----------
    amplitude : float or array_like, shape (2,) or (P, 2)
        Torque in N m on each joint (the same on both for a scalar), or one row per loop.
    at : float, optional
        Switching time in s, >= 0 (default 0: a constant bias).  Sample ``k`` carries the
        load when ``k Ts >= at`` (to a relative 1e-9, so that ``at = 1.0`` switches at k = 100 for Ts = 0.01).

    Examples
    --------
    >>> load = StepTorque([0.5, 0.0], at=0.02)
    >>> [float(load.torque(k, 0.01 * k, 1)[0, 0]) for k in range(4)]
    [0.0, 0.0, 0.5, 0.5]
    """

    def __init__(self, amplitude, at: float = 0.0):
        self.amplitude = _per_loop("amplitude", amplitude, 2, "of torques in N m")
        self.at = nonnegative_scalar("at", at)

    def reset(self) -> None:
        """Nothing to forget (the protocol of a disturbance model)."""

    def torque(self, k: int, t: float, n_loops: int) -> np.ndarray:
        """Torque ``d(k)`` held over sample ``k`` starting at time ``t``, shape (n_loops, 2)."""
        amp = _rows("amplitude", self.amplitude, n_loops)
        on = t >= self.at - 1e-9 * max(abs(t), 1e-2)
        return np.broadcast_to(amp if on else 0.0 * amp, (n_loops, 2))

    def __repr__(self) -> str:
        return f"StepTorque(amplitude={self.amplitude.tolist()}, at={self.at!r})"
