"""Performance measures of §3.2: step metrics, the figure of demerit (Eq 9) and the
error indices (Eq 10).

    m = step_metrics(resp.t, resp.q, reference=1.0, axis=1)   # (P, 2) per loop and joint
    J = fod(m, diverged=resp.diverged)                        # Eq 9, (P,), inf if diverged
    ix = error_indices(resp.t, resp.error, axis=1, joint_axis=2)   # Eq 10, (P,), joints summed

The step metrics follow :func:`control.step_info` (python-control 0.10) sample for
sample, with the steady-state value chosen explicitly (``final_value``):

* rise time -- ``t[k90] - t[k10]`` where ``k10`` and ``k90`` are the first samples at
  which ``sign(yf) (y - r yf) >= 0`` for ``r`` = 0.1 and 0.9 (``rise_limits``);
* settling time -- ``t[k]`` for the first sample ``k`` after the last one with
  ``|y / yf - 1| >= settling_band`` (0.02), measured from the time origin of ``t``
  (``t[0]`` if nothing is outside the band);
* overshoot -- ``100 (max(sign(yf) y) - |yf|) / |yf|`` in %, 0 if negative (as in
  ``step_info``, the comparison is on ``|max(sign(yf) y)|``);
* steady-state error -- ``|reference - y[-1]|`` at the last sample.

Metrics that do not exist are ``nan``: a rise time if the response never reaches
the upper rise limit (where ``step_info`` raises ``IndexError``), a settling time if
the last sample is outside the band (as ``step_info``).  The FoD of such a response,
and of a loop that :func:`tsompc.closed_loop.simulate` reports as diverged, is
``inf``: never NaN, and worse than any finite design, so that an optimizer ranks it
last.

The measures are vectorised over leading axes and compiled, because the tuning loop
measures a population of closed loops about 10^5 times per study.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numba
import numpy as np

from ._validation import finite_array, positive_scalar
from .paper import ETA

__all__ = [
    "StepMetrics", "ErrorIndices", "step_metrics", "fod", "error_indices",
    "ETA", "OVERSHOOT_UNITS", "INTEGRATION_RULES", "JOINT_COMBINATIONS", "FINAL_VALUES", "SETTLING_CONVENTIONS", "ITSE_READINGS",
]

#: Units in which the overshoot may enter the FoD (:func:`fod`).
OVERSHOOT_UNITS = ("fraction", "percent")
#: Quadrature rules of :func:`error_indices`.
INTEGRATION_RULES = ("trapezoid", "rectangle", "simpson")
#: How :func:`error_indices` combines the joints.
JOINT_COMBINATIONS = ("sum", "mean", None)
#: Readings of the ITSE of Eq 10 (:func:`error_indices`): ``int t e^2 dt`` as printed, or
#: ``int (t e)^2 dt`` (the reading that reproduces Table 2, chapter "Set-point tracking").
ITSE_READINGS = ("t*e^2", "(t*e)^2")
#: Which sample dates the settling in :func:`step_metrics`: the first one inside the band
#: for good (``control.step_info``), or the last one outside it (one sample earlier).
SETTLING_CONVENTIONS = ("first-inside", "last-outside")
#: Named choices of the steady-state value of :func:`step_metrics`.
FINAL_VALUES = ("reference", "last")


@dataclass(frozen=True)
class StepMetrics:
    """Step-response metrics of :func:`step_metrics`, one entry per signal.

    Every field has the shape of ``y`` without its time axis.

    Attributes
    ----------
    overshoot : ndarray
        Maximum overshoot in % of the steady-state value (``step_info``'s
        ``Overshoot``); 0 if the response never exceeds it.
    rise_time : ndarray
        Time from the lower to the upper rise limit in s; nan if never risen.
    settling_time : ndarray
        Time from the origin of ``t`` after which the response stays inside the
        settling band in s; nan if the last sample is outside it.
    steady_state_error : ndarray
        ``|reference - y[-1]|``, in the unit of ``y``.
    final_value : ndarray
        Steady-state value ``yf`` the rise limits, band and overshoot refer to.
    """

    overshoot: np.ndarray
    rise_time: np.ndarray
    settling_time: np.ndarray
    steady_state_error: np.ndarray
    final_value: np.ndarray


@dataclass(frozen=True)
class ErrorIndices:
    """The four error indices of Eq 10 returned by :func:`error_indices`.

    Attributes
    ----------
    iae, itae, ise, itse : ndarray
        Integrals of ``|e|``, ``t |e|``, ``e^2`` and ``t e^2`` (or ``(t e)^2``, see the
        ``itse`` reading of :func:`error_indices`); shape of ``e`` without
        its time axis (and without its joint axis when the joints are combined).
    """

    iae: np.ndarray
    itae: np.ndarray
    ise: np.ndarray
    itse: np.ndarray


@numba.njit(cache=True)
def _step_kernel(t, y, yf, lo, hi, band, out):
    """Overshoot (%), rise time and settling time of every signal ``y[a, :, b]``.

    ``y`` is (A, K, B) with time in the middle (any strides: a view of the caller's
    array, not a copy), ``yf`` is (A, B) and ``out`` (A, B, 3).  The comparisons are
    written exactly as in ``control.step_info`` so that the selected samples, hence
    the times, are identical.  Returns False if ``y`` holds a non-finite value.
    """
    A, K, B = y.shape
    for a in range(A):
        for b in range(B):
            f = yf[a, b]
            s = 1.0 if f > 0.0 else -1.0
            peak = -np.inf
            for k in range(K):
                v = y[a, k, b]
                if not np.isfinite(v):
                    return False
                if s * v > peak:
                    peak = s * v
            out[a, b, 0] = np.nan
            out[a, b, 1] = np.nan
            out[a, b, 2] = np.nan
            if not np.isfinite(f) or f == 0.0:
                continue
            # overshoot
            dy = abs(peak) - abs(f)
            out[a, b, 0] = abs(100.0 * dy / f) if dy > 0.0 else 0.0
            # rise time: first samples at or beyond the lower and upper limits
            k_lo = -1
            for k in range(K):
                if s * (y[a, k, b] - lo * f) >= 0.0:
                    k_lo = k
                    break
            k_hi = -1
            if k_lo >= 0:
                for k in range(k_lo, K):
                    if s * (y[a, k, b] - hi * f) >= 0.0:
                        k_hi = k
                        break
            if k_hi >= 0:
                out[a, b, 1] = t[k_hi] - t[k_lo]
            # settling time: first sample after the last one outside the band
            settled = 0
            for k in range(K - 1, -1, -1):
                if abs(y[a, k, b] / f - 1.0) >= band:
                    settled = k + 1
                    break
            if settled < K:
                out[a, b, 2] = t[settled]
    return True


def _time_vector(t, K: int) -> np.ndarray:
    t = np.ascontiguousarray(t, dtype=float)
    if t.ndim != 1:
        raise ValueError(f"t must be one-dimensional; got shape {t.shape}")
    if t.shape[0] != K:
        raise ValueError(f"t has {t.shape[0]} samples but the signal has {K} along its time axis")
    if K < 2:
        raise ValueError(f"t must have at least 2 samples; got {K}")
    # increasing steps and finite ends imply finite samples (nan and inf fail the test)
    if not (math.isfinite(t[0]) and math.isfinite(t[-1]) and np.all(t[1:] > t[:-1])):
        raise ValueError("t must be finite and strictly increasing")
    return t


def _axis(name: str, axis, ndim: int) -> int:
    if isinstance(axis, (bool, np.bool_)) or not isinstance(axis, (int, np.integer)):
        raise ValueError(f"{name} must be an integer in [-{ndim}, {ndim - 1}]; got {axis!r}")
    if not -ndim <= axis < ndim:
        raise ValueError(f"{name} must be an integer in [-{ndim}, {ndim - 1}]; got {axis}")
    return int(axis) % ndim


def step_metrics(t, y, reference=1.0, *, final_value="reference", settling_band: float = 0.02,
                 rise_limits=(0.1, 0.9), axis: int = -1,
                 settling_convention: str = "first-inside") -> StepMetrics:
    """Overshoot, rise time, settling time and steady-state error of sampled step responses.

    The definitions are those of :func:`control.step_info` (module docstring) with
    the steady-state value given explicitly; the measures of Eq 9 (§3.2).

    Parameters
    ----------
    t : array_like, shape (K,)
        Strictly increasing sample times in s; the settling time is measured from
        ``t = 0`` of this clock (for :func:`~tsompc.closed_loop.simulate`, the step).
    y : array_like
        Finite responses with time along ``axis`` (e.g. ``Response.q`` of shape
        (P, K, 2) with ``axis=1``).
    reference : float or array_like, optional
        Set point, broadcastable to ``y`` without its time axis (default 1.0, the unit
        step of §4.1). The steady-state error is ``|reference - y[-1]|``.
    final_value : {"reference", "last"} or array_like, optional
        Steady-state value ``yf`` the rise limits, settling band and overshoot refer
        to: the set point (default; the paper's reading, a response that stalls
        short of the set point then has no settling time), the last sample (what
        ``step_info`` does for data when no final value is given), or explicit values
        broadcastable like ``reference``.
    settling_band : float, optional
        Relative half-width of the settling band, in (0, 1) (default 0.02, i.e. 2 %).
    rise_limits : (float, float), optional
        Lower and upper rise limits as fractions of ``yf``, ``0 <= lo < hi <= 1``
        (default (0.1, 0.9)).
    axis : int, optional
        Time axis of ``y`` (default -1).
    settling_convention : {"first-inside", "last-outside"}, optional
        ``"first-inside"`` (default, as ``control.step_info``): the settling time is the
        first sample after the last one outside the band. ``"last-outside"``: that last
        sample outside the band itself, one sample earlier (a response never outside the
        band keeps ``t[0]``); the convention that reproduces the paper's Table 1.

    Returns
    -------
    StepMetrics
        Fields of the shape of ``y`` without its time axis; undefined metrics are nan
        (see the module docstring); a zero steady-state value (possible with
        ``final_value="last"``) gives nan for the three time-domain metrics.

    Raises
    ------
    ValueError
        On a non-finite ``y``, a bad time vector, a zero set point used as final
        value, or a band, limit or axis out of range.

    Examples
    --------
    >>> t = np.arange(0, 5, 0.01)
    >>> m = step_metrics(t, 1 - np.exp(-t))
    >>> float(m.overshoot), round(float(m.rise_time), 2), round(float(m.settling_time), 2)
    (0.0, 2.2, 3.92)
    """
    y = np.asarray(y, dtype=float)          # finiteness is checked in the compiled pass
    if y.ndim == 0:
        raise ValueError("y must have a time axis; got a scalar")
    ax = _axis("axis", axis, y.ndim)
    t = _time_vector(t, y.shape[ax])
    if settling_convention not in SETTLING_CONVENTIONS:
        raise ValueError(f"settling_convention must be one of {SETTLING_CONVENTIONS}; got {settling_convention!r}")
    band = positive_scalar("settling_band", settling_band)
    if band >= 1.0:
        raise ValueError(f"settling_band must be a number in (0, 1); got {settling_band!r}")
    try:
        lo, hi = (float(v) for v in rise_limits)
    except (TypeError, ValueError):
        lo = hi = np.nan
    if not 0.0 <= lo < hi <= 1.0:
        raise ValueError(f"rise_limits must be two numbers with 0 <= lo < hi <= 1; got {rise_limits!r}")

    lead = y.shape[:ax] + y.shape[ax + 1:]
    last = y[(slice(None),) * ax + (-1,)]
    ref = _signal_values("reference", reference, lead)
    if isinstance(final_value, str):
        if final_value == "reference":
            if np.any(ref == 0.0):
                raise ValueError("reference must be nonzero when final_value='reference' "
                                 "(the band and limits are relative to it)")
            yf = ref
        elif final_value == "last":
            yf = last
        else:
            raise ValueError(f"final_value must be one of {FINAL_VALUES} or an array; got {final_value!r}")
    else:
        yf = _signal_values("final_value", final_value, lead)
        if np.any(yf == 0.0):
            raise ValueError("final_value must be nonzero (the band and limits are relative to it)")

    A, B = math.prod(y.shape[:ax]), math.prod(y.shape[ax + 1:])
    y3 = y.reshape(A, y.shape[ax], B)       # a view whenever the strides allow it
    yf = np.array(np.broadcast_to(yf, lead) if np.shape(yf) != lead else yf, dtype=float)
    out = np.empty((A, B, 3))
    if not _step_kernel(t, y3, yf.reshape(A, B), lo, hi, band, out):
        raise ValueError("y must be finite (no NaN or inf)")
    out = out.reshape(lead + (3,))
    if settling_convention == "last-outside":
        ts = out[..., 2]
        k = np.searchsorted(t, np.where(np.isnan(ts), t[0], ts))     # ts is a sample time: exact
        out[..., 2] = np.where(np.isnan(ts), np.nan, t[np.maximum(k - 1, 0)])
    return StepMetrics(
        overshoot=out[..., 0],
        rise_time=out[..., 1],
        settling_time=out[..., 2],
        steady_state_error=np.asarray(np.abs(ref - last)),
        final_value=yf,
    )


def _signal_values(name: str, value, lead: tuple) -> np.ndarray:
    """A finite per-signal value (scalar or array broadcastable to ``lead``)."""
    if isinstance(value, (int, float, np.floating, np.integer)) and not isinstance(value, (bool, np.bool_)):
        v = float(value)
        if not math.isfinite(v):
            raise ValueError(f"{name} must be finite; got {value!r}")
        return np.full(lead, v)
    v = finite_array(name, value)
    if v.shape == lead:
        return v
    try:
        return np.broadcast_to(v, lead)
    except ValueError:
        raise ValueError(f"{name} of shape {v.shape} does not broadcast to the signals' shape {lead}") from None


def fod(metrics: StepMetrics, *, eta: float = ETA, overshoot_unit: str = "fraction",
        joint_axis: int | None = -1, diverged=None) -> np.ndarray:
    """Figure of demerit of Eq 9.

    ``FoD = sum_i (1 - e^-eta)(M_os^i + e_ss^i) + e^-eta (t_st^i - t_r^i)``, the sum
    over the links ``i`` (along ``joint_axis``).

    Parameters
    ----------
    metrics : StepMetrics
        From :func:`step_metrics` (overshoot in %); the joints along ``joint_axis``.
    eta : float, optional
        Exponential weight factor, finite and > 0 (default 0.6932, the paper's value,
        for which the weights are 0.50003 and 0.49997).
    overshoot_unit : {"fraction", "percent"}, optional
        Unit of ``M_os`` inside the FoD: "fraction" (default, ``overshoot / 100``;
        the only reading consistent with the paper's Table 1, see the chapter
        "Measuring a response") or "percent" (the number as Table 1 prints it).
    joint_axis : int or None, optional
        Axis of the metrics that indexes the links, summed over (default -1);
        None returns the per-link terms.
    diverged : array_like of bool, optional
        Loops reported diverged by :func:`~tsompc.closed_loop.simulate`
        (``Response.diverged``), broadcastable to the result; their FoD is inf.

    Returns
    -------
    ndarray
        The FoD (the metrics' shape without ``joint_axis``). It is ``inf`` for a
        diverged loop and wherever a metric is undefined (never risen or never
        settled), never nan.

    Examples
    --------
    >>> m = StepMetrics(np.array([2.0, 1.0]), np.array([0.2, 0.2]), np.array([0.5, 0.6]),
    ...                 np.array([0.0, 0.0]), np.array([1.0, 1.0]))
    >>> round(float(fod(m)), 5)
    0.36498
    """
    if not isinstance(metrics, StepMetrics):
        raise ValueError(f"metrics must be a StepMetrics (from step_metrics); got {type(metrics).__name__}")
    eta = positive_scalar("eta", eta)
    if overshoot_unit == "fraction":
        scale = 0.01
    elif overshoot_unit == "percent":
        scale = 1.0
    else:
        raise ValueError(f"overshoot_unit must be one of {OVERSHOOT_UNITS}; got {overshoot_unit!r}")
    w = math.exp(-eta)
    terms = ((1.0 - w) * (scale * np.asarray(metrics.overshoot, dtype=float)
                          + np.asarray(metrics.steady_state_error, dtype=float))
             + w * (np.asarray(metrics.settling_time, dtype=float) - np.asarray(metrics.rise_time, dtype=float)))
    if joint_axis is None:
        total = terms
    else:
        if terms.ndim == 0:
            raise ValueError("joint_axis must be None for the metrics of a single signal")
        total = terms.sum(axis=_axis("joint_axis", joint_axis, terms.ndim))
    total = np.array(total, dtype=float)
    total[np.isnan(total)] = np.inf
    if diverged is not None:
        d = np.asarray(diverged)
        if d.dtype != bool:
            raise ValueError(f"diverged must be an array of bool; got dtype {d.dtype}")
        if d.shape == total.shape:
            total[d] = np.inf
        else:
            try:
                total = np.where(d, np.inf, total)
            except ValueError:
                raise ValueError(f"diverged of shape {d.shape} does not broadcast to the FoD's shape "
                                 f"{total.shape}") from None
    return total


def error_indices(t, e, *, axis: int = -1, joint_axis: int | None = None, combine: str | None = "sum",
                  rule: str = "trapezoid", window=None, itse: str = "t*e^2") -> ErrorIndices:
    """IAE, ITAE, ISE and ITSE of Eq 10 on sampled errors.

    ``IAE = int |e| dt``, ``ITAE = int t |e| dt``, ``ISE = int e^2 dt`` and
    ``ITSE = int t e^2 dt``; the paper's ``int_0^inf`` is taken over the sampled
    record (or ``window``), with ``t`` the time since the step, not since the start
    of the window.

    Parameters
    ----------
    t : array_like, shape (K,)
        Strictly increasing sample times in s.
    e : array_like
        Finite errors (e.g. ``Response.error`` of shape (P, K, 2)) with time along
        ``axis``.
    axis : int, optional
        Time axis of ``e`` (default -1).
    joint_axis : int or None, optional
        Axis of ``e`` that indexes the joints (2 for ``Response.error`` with
        ``axis=1``); the joints' indices are then combined by ``combine``. None
        (default): every signal gets its own indices.
    combine : {"sum", "mean", None}, optional
        How the joints' indices combine into one number (default "sum", the natural
        reading of the single number per controller in Table 2); None keeps them.
    rule : {"trapezoid", "rectangle", "simpson"}, optional
        Quadrature over the samples: the trapezoidal rule (default; exact for
        piecewise-linear errors), left rectangles ``sum_k f_k (t_{k+1} - t_k)``, or
        composite Simpson (:func:`scipy.integrate.simpson`).
    window : (float, float) or None, optional
        Only the samples with ``t0 <= t <= t1`` (at least two) are integrated;
        None (default) takes the whole record.
    itse : {"t*e^2", "(t*e)^2"}, optional
        Reading of the ITSE: ``int t e^2 dt`` (default, Eq 10 as printed) or
        ``int (t e)^2 dt = int t^2 e^2 dt`` (the reading that reproduces the paper's
        Table 2).

    Returns
    -------
    ErrorIndices

    Raises
    ------
    ValueError
        On a non-finite ``e``, a bad time vector or window, or an unknown rule or
        combination or ITSE reading.

    Examples
    --------
    >>> t = np.linspace(0.0, 10.0, 10001)
    >>> ix = error_indices(t, np.exp(-t / 0.5))
    >>> [round(float(v), 4) for v in (ix.iae, ix.itae, ix.ise, ix.itse)]
    [0.5, 0.25, 0.25, 0.0625]
    >>> round(float(error_indices(t, np.exp(-t / 0.5), itse="(t*e)^2").itse), 5)
    0.03125
    """
    e = finite_array("e", e)
    if e.ndim == 0:
        raise ValueError("e must have a time axis; got a scalar")
    ax = _axis("axis", axis, e.ndim)
    t = _time_vector(t, e.shape[ax])
    if rule not in INTEGRATION_RULES:
        raise ValueError(f"rule must be one of {INTEGRATION_RULES}; got {rule!r}")
    if combine not in JOINT_COMBINATIONS:
        raise ValueError(f"combine must be one of {JOINT_COMBINATIONS}; got {combine!r}")
    if itse not in ITSE_READINGS:
        raise ValueError(f"itse must be one of {ITSE_READINGS}; got {itse!r}")
    tp = 1 if itse == "t*e^2" else 2          # power of t in the ITSE's weight
    jax = None
    if joint_axis is not None and combine is not None:
        jax = _axis("joint_axis", joint_axis, e.ndim)
        if jax == ax:
            raise ValueError(f"joint_axis must differ from the time axis {axis}; got {joint_axis}")
        jax = jax if jax < ax else jax - 1
    if window is not None:
        w = finite_array("window", window)
        if w.shape != (2,) or not w[0] < w[1]:
            raise ValueError(f"window must be two numbers t0 < t1; got {window!r}")
        keep = (t >= w[0]) & (t <= w[1])
        if keep.sum() < 2:
            raise ValueError(f"window {tuple(w.tolist())} holds fewer than 2 samples of t")
        t = t[keep]
        e = np.compress(keep, e, axis=ax)

    et = np.moveaxis(e, ax, -1)
    a, sq = np.abs(et), et * et
    if rule == "simpson":
        from scipy.integrate import simpson
        vals = [simpson(f, x=t, axis=-1) for f in (a, t * a, sq, t ** tp * sq)]
    else:
        # trapezoid and rectangles are fixed quadrature weights: int f dt ~= f @ w
        dt = np.diff(t)
        if rule == "trapezoid":
            w = np.zeros_like(t)
            w[:-1] += dt / 2.0
            w[1:] += dt / 2.0
        else:
            w = np.append(dt, 0.0)
        weights = np.stack([w, t * w, t ** tp * w], axis=-1)   # (K, 3): plain and time-weighted
        ia, is_ = a @ weights[:, :2], sq @ weights[:, ::2]
        vals = [ia[..., 0], ia[..., 1], is_[..., 0], is_[..., 1]]
    if jax is not None:
        red = np.sum if combine == "sum" else np.mean
        vals = [red(v, axis=jax) for v in vals]
    return ErrorIndices(*(np.asarray(v, dtype=float) for v in vals))
