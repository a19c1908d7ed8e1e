"""Measurement noise and torque disturbances for the closed loop of :mod:`tsompc.closed_loop`.

    noise = MeasurementNoise(sigma=[1e-3, 1e-3, 1e-2, 1e-2], seed=7)    # on the measured state
    diff = DifferencedNoise(sigma=1e-3, Ts=0.01, seed=7)                 # rates differenced from the angles
    load = StepTorque(amplitude=[0.5, 0.2], at=1.0)                       # a load from t = 1 s on
    resp = simulate(controller, plant, step(), duration=5.0, noise=noise, disturbance=load)

Two places where the real loop differs from the nominal one of §4, each an object that
:func:`tsompc.closed_loop.simulate` asks once per sample ``k`` (time ``t = k Ts``):

* **measurement noise** -- the controller sees ``x(k) + n(k)`` instead of the true state
  ``x(k)``; ``n(k)`` is white Gaussian, drawn from a seeded :class:`numpy.random.Generator`
  that :meth:`MeasurementNoise.reset` recreates at the start of every simulation, so that
  the same seed gives the same noise in every run (and every controller compared on it
  sees the same realisation).  The plant, the recorded response and the divergence test
  use the true state.  :class:`DifferencedNoise` is the noise of an encoder whose rates
  are differenced from the noisy angles: white noise ``n(k)`` on the angles and
  ``(n(k) - n(k-1)) / Ts`` on the rates, correlated with the angle noise and without power
  at zero frequency.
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

from ._validation import finite_array, nonnegative_scalar, positive_int, positive_scalar

__all__ = ["DifferencedNoise", "MeasurementNoise", "StepTorque"]


def _per_loop(name: str, value, width: int, what: str) -> np.ndarray:
    """A finite array of shape (width,) or (P, width) (a scalar is repeated), as (1 or P, width)."""
    try:
        arr = np.asarray(value, dtype=float)
    except (TypeError, ValueError):
        raise ValueError(f"{name} must be a scalar, ({width},) or (P, {width}) {what}; got {value!r}") from None
    arr = finite_array(name, arr)
    if arr.ndim == 0:
        arr = np.full(width, float(arr))
    if arr.ndim == 1 and arr.shape[0] == width:
        arr = arr[None, :]
    if arr.ndim != 2 or arr.shape[1] != width or arr.shape[0] < 1:
        raise ValueError(f"{name} must be a scalar, ({width},) or (P, {width}) {what}; got shape {np.shape(value)}")
    return np.ascontiguousarray(arr, dtype=float)


def _seed(seed):
    if isinstance(seed, (bool, np.bool_)) or not isinstance(seed, (int, np.integer, np.random.SeedSequence)):
        raise ValueError(f"seed must be an integer >= 0 or a numpy SeedSequence; got {seed!r}")
    if isinstance(seed, (int, np.integer)):
        positive_int("seed", seed, minimum=0)
    return seed


def _rows(name: str, arr: np.ndarray, n_loops: int) -> np.ndarray:
    if arr.shape[0] not in (1, n_loops):
        raise ValueError(f"{name} holds {arr.shape[0]} rows but the loop has {n_loops} closed loops")
    return arr


class _Noise:
    """What every measurement-noise model shares: its realization from ``reset`` and ``sample``."""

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


class MeasurementNoise(_Noise):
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
        self.seed = _seed(seed)
        self.reset()

    def reset(self) -> None:
        """Restart the noise sequence from ``seed`` (the closed loop calls this first)."""
        self._rng = np.random.default_rng(self.seed)

    def sample(self, k: int, n_loops: int) -> np.ndarray:
        """Noise ``n(k)`` of the next sample, shape (n_loops, 4); ``k`` is the sample index."""
        sigma = _rows("sigma", self.sigma, n_loops)
        return sigma * self._rng.standard_normal((n_loops, 4))

    def __repr__(self) -> str:
        return f"MeasurementNoise(sigma={self.sigma.tolist()}, seed={self.seed!r})"


class DifferencedNoise(_Noise):
    """Angle noise and the rate noise of differencing the noisy angles.

    An encoder measures the angles with white Gaussian noise ``n(k)``; the rates are the
    backward differences of the measured angles, so the controller sees
    ``[q + n(k), qd + (n(k) - n(k-1)) / Ts]`` (the true rate plus the differenced noise; the
    truncation error of the difference itself is left out).  The rate noise has the
    variance ``2 sigma^2 / Ts^2`` but is correlated with the angle noise (covariance
    ``sigma^2 / Ts``) and with its own neighbours (correlation -1/2 at one sample), and has
    no power at zero frequency: its running sum telescopes to ``(n(k) - n(-1)) / Ts``.

    Parameters
    ----------
    sigma : float or array_like, shape (2,) or (P, 2)
        Standard deviations of the angle noise, >= 0 (rad): one for both joints, one per
        joint, or one row per closed loop.
    Ts : float
        Sample time of the differencing, > 0 (s); that of the plant (``Plant.Ts``).
    seed : int or numpy.random.SeedSequence
        Seed of the generator, recreated by :meth:`reset`; required.

    Notes
    -----
    Stateful: :meth:`sample` must be called for ``k = 0, 1, 2, ...`` in turn after
    :meth:`reset` (the closed loop does), with the same number of loops.  The first call
    draws ``n(-1)`` as well, so that the rate noise is stationary from ``k = 0`` on.  As for
    :class:`MeasurementNoise`, the underlying normals depend on the seed and on the number
    of loops only, so a loop with ``sigma = 0`` sees no noise and realisations scale with
    ``sigma``.

    Examples
    --------
    >>> noise = DifferencedNoise(1e-3, Ts=0.01, seed=1)
    >>> n = noise.realization(3, n_loops=1)
    >>> n.shape
    (3, 1, 4)
    >>> bool(np.allclose(n[2, 0, 2:], (n[2, 0, :2] - n[1, 0, :2]) / 0.01))
    True
    """

    def __init__(self, sigma, Ts, seed):
        self.sigma = _per_loop("sigma", sigma, 2, "of standard deviations")
        if np.any(self.sigma < 0.0):
            raise ValueError(f"sigma must be >= 0 for every joint; got {self.sigma.tolist()}")
        self.Ts = positive_scalar("Ts", Ts)
        self.seed = _seed(seed)
        self.reset()

    def reset(self) -> None:
        """Restart from ``seed`` and forget the previous angle noise (the closed loop calls this first)."""
        self._rng = np.random.default_rng(self.seed)
        self._previous = None
        self._next_k = 0

    def sample(self, k: int, n_loops: int) -> np.ndarray:
        """Noise of sample ``k``, shape (n_loops, 4): ``n(k)`` on the angles, ``(n(k) - n(k-1)) / Ts`` on the rates.

        Raises
        ------
        ValueError
            If ``k`` is not the next sample since :meth:`reset` or ``n_loops`` changed.
        """
        if k != self._next_k:
            raise ValueError(f"k must be the next sample since reset(), {self._next_k}; got {k!r}")
        sigma = _rows("sigma", self.sigma, n_loops)
        if self._previous is None:
            self._previous = sigma * self._rng.standard_normal((n_loops, 2))
        elif self._previous.shape[0] != n_loops:
            raise ValueError(f"n_loops must stay {self._previous.shape[0]} until reset(); got {n_loops}")
        n = sigma * self._rng.standard_normal((n_loops, 2))
        out = np.concatenate([n, (n - self._previous) / self.Ts], axis=1)
        self._previous = n
        self._next_k += 1
        return out

    def __repr__(self) -> str:
        return f"DifferencedNoise(sigma={self.sigma.tolist()}, Ts={self.Ts!r}, seed={self.seed!r})"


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
