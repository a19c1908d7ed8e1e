"""Small argument checks used at the public boundary of every module.

Each helper names the offending parameter and states the allowed range, so that
bad input fails loudly instead of propagating a NaN or a silently wrong answer.
They raise ``ValueError`` (never ``assert``, which vanishes under ``python -O``).
"""

from __future__ import annotations

import numpy as np

__all__ = ["kernel_rows", "positive_scalar", "nonnegative_scalar", "scalar_in", "finite_array", "as_batch",
           "positive_int", "check_samples", "sample_time", "bounded_positive", "flag", "one_of", "MAX_SAMPLES", "TS_RANGE"]

#: Allowed sampling periods in s: from 1 us (below it the MPC's input matrix ``B_d ~ Ts`` and
#: its Hessian underflow to singular) to 10 s (far slower than the arm's dynamics).
TS_RANGE = (1e-6, 10.0)

#: Largest number of samples times closed loops one simulation may hold (10**7): its state
#: and torque records take 48 bytes each, about 480 MB at the limit.
MAX_SAMPLES = 10 ** 7


def _real(name: str, value, message: str) -> float:
    """``value`` as a float; a bool, a string or anything ``float`` refuses raises ``message``."""
    if isinstance(value, (bool, np.bool_, str, bytes)):
        raise ValueError(message)
    try:
        return float(value)
    except (TypeError, ValueError):
        raise ValueError(message) from None


def positive_scalar(name: str, value) -> float:
    """Return ``value`` as a float, or raise if it is not a finite number > 0 (a bool is not one)."""
    v = _real(name, value, f"{name} must be a finite number > 0; got {value!r}")
    if not np.isfinite(v) or v <= 0.0:
        raise ValueError(f"{name} must be a finite number > 0; got {value!r}")
    return v


def nonnegative_scalar(name: str, value) -> float:
    """Return ``value`` as a float, or raise if it is not a finite number >= 0 (a bool is not one)."""
    v = _real(name, value, f"{name} must be a finite number >= 0; got {value!r}")
    if not np.isfinite(v) or v < 0.0:
        raise ValueError(f"{name} must be a finite number >= 0; got {value!r}")
    return v


def scalar_in(name: str, value, low: float, high: float, unit: str = "", *, low_open: bool = False) -> float:
    """Return ``value`` as a float, or raise if it is not a finite number in ``[low, high]``.

    ``(low, high]`` with ``low_open``.  The message names ``name``, the interval and its
    ``unit``, e.g. ``l1 must be a finite number in [0.01, 100] m; got 1e-200``.
    """
    interval = (f"{'(' if low_open else '['}{low:g}, {high:g}{')' if high == np.inf else ']'}"
                + (f" {unit}" if unit else ""))
    message = f"{name} must be a finite number in {interval}; got {value!r}"
    v = _real(name, value, message)
    if not np.isfinite(v) or v > high or v < low or (low_open and v == low):
        raise ValueError(message)
    return v


def sample_time(value, name: str = "Ts") -> float:
    """Return the sampling period ``value`` in s, or raise if it is not in :data:`TS_RANGE`.

    A value that is not a finite number > 0 gets :func:`positive_scalar`'s message.
    """
    positive_scalar(name, value)
    return scalar_in(name, value, TS_RANGE[0], TS_RANGE[1], "s")


def bounded_positive(name: str, value, high: float, unit: str = "") -> float:
    """Return ``value`` as a float in ``(0, high]``, or raise naming ``name`` and the interval.

    A value that is not a finite number > 0 gets :func:`positive_scalar`'s message.
    """
    positive_scalar(name, value)
    return scalar_in(name, value, 0.0, high, unit, low_open=True)


def check_samples(n_samples: int, n_loops: int = 1, what: str = "duration / Ts") -> None:
    """Raise ``ValueError`` before allocating more than :data:`MAX_SAMPLES` samples x loops.

    ``what`` names the arguments that set ``n_samples`` (e.g. ``"duration / Ts"``).
    """
    total = int(n_samples) * max(int(n_loops), 1)
    if total > MAX_SAMPLES:
        raise ValueError(f"{what} gives {int(n_samples)} samples for {int(n_loops)} closed loop(s), "
                         f"{total} in all; at most {MAX_SAMPLES} samples x loops are allowed in one run "
                         "(shorten the duration, sample more slowly or split the population)")


def flag(name: str, value) -> bool:
    """Return ``value`` as a bool, or raise if it is not ``True`` or ``False`` (a string such as
    ``"no"``, or the number 1, is not one: ``bool("no")`` would be True)."""
    if not isinstance(value, (bool, np.bool_)):
        raise ValueError(f"{name} must be True or False; got {value!r}")
    return bool(value)


def one_of(name: str, value, allowed) -> object:
    """Return ``value``, or raise if it is not one of ``allowed`` (the message lists them)."""
    allowed = tuple(allowed)
    try:
        ok = any(type(value) is type(a) and value == a for a in allowed) or \
            (isinstance(value, (int, np.integer)) and not isinstance(value, (bool, np.bool_))
             and any(isinstance(a, int) and not isinstance(a, bool) and value == a for a in allowed))
    except (TypeError, ValueError):
        ok = False
    if not ok:
        raise ValueError(f"{name} must be one of {', '.join(map(repr, allowed))}; got {value!r}")
    return value


def _short(value, width: int = 60) -> str:
    text = repr(value)
    return text if len(text) <= width else text[:width - 3] + "..."


def positive_int(name: str, value, minimum: int = 1) -> int:
    """Return ``value`` as an int, or raise if it is not an integer >= ``minimum``."""
    if isinstance(value, (bool, np.bool_)) or not isinstance(value, (int, np.integer)):
        raise ValueError(f"{name} must be an integer >= {minimum}; got {value!r}")
    if value < minimum:
        raise ValueError(f"{name} must be an integer >= {minimum}; got {value!r}")
    return int(value)


def finite_array(name: str, value, shape_tail: tuple[int, ...] | None = None) -> np.ndarray:
    """Return ``value`` as a float array whose trailing shape is ``shape_tail``.

    Raises ``ValueError`` naming ``name`` when the shape is wrong or an entry is
    NaN or infinite.
    """
    if value is None or isinstance(value, (str, bytes)):
        raise ValueError(f"{name} must be a number or an array of numbers; got {_short(value)}")
    try:
        arr = np.asarray(value, dtype=float)
    except (TypeError, ValueError):
        raise ValueError(f"{name} must be a number or an array of numbers; got {_short(value)}") from None
    if shape_tail is not None:
        k = len(shape_tail)
        if arr.ndim < k or arr.shape[arr.ndim - k:] != tuple(shape_tail):
            raise ValueError(
                f"{name} has the wrong shape; expected (..., {', '.join(map(str, shape_tail))}), "
                f"got {arr.shape}"
            )
    if not np.all(np.isfinite(arr)):
        raise ValueError(f"{name} must be finite (no NaN or inf)")
    return arr


def as_batch(name: str, value, width: int) -> np.ndarray:
    """Return ``value`` as a C-contiguous (n, width) float array (a 1-D input becomes one row)."""
    arr = finite_array(name, value)
    if arr.ndim == 1:
        arr = arr[None, :]
    if arr.ndim != 2 or arr.shape[1] != width:
        raise ValueError(f"{name} has the wrong shape; expected ({width},) or (n, {width}), got {np.shape(value)}")
    return np.ascontiguousarray(arr)


def kernel_rows(value, shape) -> np.ndarray:
    """``value`` broadcast to ``shape`` as a new writeable C-contiguous float array, for the compiled
    kernels. Not ``np.ascontiguousarray(np.broadcast_to(...))``: that returns the read-only broadcast
    view itself when no copy is needed (one agent), and numba compiles a kernel once more for every
    read-only flag it meets (every engine twice, before this helper)."""
    return np.array(np.broadcast_to(value, shape), dtype=float, order="C")
