"""Interactive step responses of the two controllers of §4.1 (the book's sliders).

    result = explore("mpc", (0.101, 50.0, 0.0, 0.0))        # unit step, measured: .response, .metrics, .fod
    fig, result = step_figure("ctc")                          # the static figure, and result.metrics, result.fod
    mpc_explorer()                                            # ipywidgets: sliders Q1, Q2, R1, R2
    ctc_explorer()                                            # ipywidgets: sliders kp1, kd1, kp2, kd2

Every response is the unit step of §4.1 on both joints, simulated and measured under a
:class:`tsompc.protocol.Protocol` (default ``Protocol()``: the paper's simulator, the
readings that reproduce Table 1, a 5 s response), so the FoD shown next to a slider is
the number the optimizers of §4.1 minimise (Eq 9).  Pass ``Protocol().accurate_plant()``
for the accurate plant.  The MPC runs on the compiled engine
(:meth:`tsompc.condensed.CondensedMPC.simulate`), the CTC through
:func:`tsompc.closed_loop.simulate`; a re-simulation and redraw takes tens of
milliseconds (``benchmarks/explore_latency.py``).

The widgets draw the figure into an ``ipywidgets.Image`` (a PNG), so they need no
interactive Matplotlib backend and work in any Jupyter front end with ipywidgets.
"""

from __future__ import annotations

import io
import math
from dataclasses import dataclass

import numpy as np
import pandas as pd

from .closed_loop import Response
from .ctc import table1_gains
from .paper import PAPER_TABLE1
from .protocol import KIND_PARAMETERS, KINDS, Protocol, closed_loop, demerit, measure
from .trajectories import step

__all__ = ["Exploration", "default_params", "explore", "draw_step", "step_figure",
           "mpc_explorer", "ctc_explorer"]

_METRIC_COLUMNS = ("rise time (s)", "settling time (s)", "overshoot (%)", "steady-state error (rad)")


@dataclass(frozen=True)
class Exploration:
    """One measured unit-step response of :func:`explore`.

    Attributes
    ----------
    kind : str
        ``"mpc"`` or ``"ctc"``.
    params : tuple of float
        The four parameters, named by ``KIND_PARAMETERS[kind]``.
    response : Response
        The closed loop (one loop, ``protocol.duration`` seconds).
    metrics : pandas.DataFrame
        Rise time, settling time, overshoot (%) and steady-state error of each joint
        (rows ``"joint 1"``, ``"joint 2"``); nan where a metric does not exist.
    fod : float
        Figure of demerit of Eq 9 under the protocol's conventions; inf for a loop
        that diverged or never settles.
    protocol : Protocol
    """

    kind: str
    params: tuple
    response: Response
    metrics: pd.DataFrame
    fod: float
    protocol: Protocol


#: The widest angle range (rad) the step figure shows; a response beyond it is flagged in the title.
YLIM_MAX = (-2.0, 4.0)


def _check_kind(kind: str) -> str:
    if kind not in KINDS:
        raise ValueError(f"kind must be one of {KINDS}; got {kind!r}")
    return kind


def _check_protocol(protocol) -> Protocol:
    if protocol is None:
        return Protocol()
    if not isinstance(protocol, Protocol):
        raise ValueError(f"protocol must be a tsompc.protocol.Protocol or None; got {type(protocol).__name__}")
    return protocol


def default_params(kind: str, protocol: Protocol | None = None) -> tuple:
    """The paper's TSO-tuned design of ``kind`` (Table 1), in the order of ``KIND_PARAMETERS[kind]``.

    For ``"mpc"`` the TSO-MPC weights ``(Q1, Q2, R1, R2)`` as printed; for ``"ctc"`` the
    TSO-CTC gains ``(kp1, kd1, kp2, kd2)`` mapped from Table 1's printed names by
    ``protocol.gain_reading`` (:func:`tsompc.ctc.table1_gains`).

    Parameters
    ----------
    kind : {"mpc", "ctc"}
    protocol : Protocol, optional
        Default ``Protocol()``.

    Returns
    -------
    tuple of 4 floats

    Examples
    --------
    >>> default_params("mpc")
    (0.101, 50.0, 0.0, 0.0)
    """
    kind = _check_kind(kind)
    protocol = _check_protocol(protocol)
    if kind == "mpc":
        return tuple(float(PAPER_TABLE1["TSO-MPC"][p]) for p in KIND_PARAMETERS["mpc"])
    kp, kd = table1_gains("TSO-CTC", reading=protocol.gain_reading)
    return (float(kp[0]), float(kd[0]), float(kp[1]), float(kd[1]))


def _check_params(kind: str, params, protocol: Protocol) -> tuple:
    names = KIND_PARAMETERS[kind]
    try:
        p = np.asarray(params, dtype=float)
    except (TypeError, ValueError):
        raise ValueError(f"params must be 4 finite numbers {names}; got {params!r}") from None
    if p.shape != (4,) or not np.all(np.isfinite(p)):
        raise ValueError(f"params must be 4 finite numbers {names}; got {params!r}")
    lowest = (1e-12, 1e-12, 0.0, 0.0) if kind == "mpc" else (0.0,) * 4
    for name, value, lo in zip(names, p, lowest):
        if value < lo:
            allowed = "> 0" if lo > 0 else ">= 0"
            raise ValueError(f"{name} must be {allowed}; got {value}")
    return tuple(float(v) for v in p)


def explore(kind: str, params=None, protocol: Protocol | None = None) -> Exploration:
    """Simulate and measure the unit-step response of one design.

    The loop, the plant, the reading of the parameters and the metric conventions are
    those of ``protocol`` (:meth:`~tsompc.protocol.Protocol.mpc`,
    :meth:`~tsompc.protocol.Protocol.ctc`, :func:`tsompc.protocol.measure` and
    :func:`tsompc.protocol.demerit`, the FoD of Eq 9).

    Parameters
    ----------
    kind : {"mpc", "ctc"}
    params : array_like of 4 floats, optional
        ``(Q1, Q2, R1, R2)`` (Q > 0, R >= 0) or ``(kp1, kd1, kp2, kd2)`` (>= 0);
        default :func:`default_params`.
    protocol : Protocol, optional
        Default ``Protocol()`` (the paper's simulator).

    Returns
    -------
    Exploration

    Raises
    ------
    ValueError
        If ``kind`` is unknown, ``protocol`` is not a Protocol, or ``params`` is not four
        finite numbers in the allowed ranges.

    Examples
    --------
    >>> r = explore("mpc")
    >>> round(r.fod, 4), float(r.metrics.loc["joint 1", "overshoot (%)"])
    (0.07, 0.0)
    """
    kind = _check_kind(kind)
    protocol = _check_protocol(protocol)
    params = default_params(kind, protocol) if params is None else _check_params(kind, params, protocol)
    controller = protocol.controller(kind, params)
    resp = closed_loop(controller, protocol.plant(), step(), protocol.duration)
    m = measure(resp, protocol)
    metrics = pd.DataFrame(
        np.column_stack([m.rise_time[0], m.settling_time[0], m.overshoot[0], m.steady_state_error[0]]),
        index=["joint 1", "joint 2"], columns=list(_METRIC_COLUMNS))
    fod_value = float(demerit(resp, protocol, m)[0])
    return Exploration(kind=kind, params=params, response=resp, metrics=metrics, fod=fod_value, protocol=protocol)


def _title(result: Exploration) -> str:
    names = KIND_PARAMETERS[result.kind]
    values = ", ".join(f"{n} = {v:.4g}" for n, v in zip(names, result.params))
    fod_text = "inf" if not math.isfinite(result.fod) else f"{result.fod:.4f}"
    label = "LPV-MPC" if result.kind == "mpc" else "CTC"
    return f"{label}: {values};  FoD = {fod_text}"


def draw_step(result: Exploration, window: float = 1.0, fig=None):
    """Draw the joint angles of an :func:`explore` result against the unit step.

    One panel per joint: the response, the set point and the ±band of the protocol's
    settling criterion, and the settling time as a dotted line where it exists.

    Parameters
    ----------
    result : Exploration
    window : float, optional
        Time shown, in s (> 0, default 1.0).
    fig : matplotlib.figure.Figure, optional
        A figure made by an earlier call, redrawn in place (the widgets do this);
        default a new figure.

    Returns
    -------
    matplotlib.figure.Figure
    """
    if not isinstance(result, Exploration):
        raise ValueError(f"result must be an Exploration from tsompc.explore.explore; got {type(result).__name__}")
    if not (isinstance(window, (int, float)) and math.isfinite(window) and window > 0):
        raise ValueError(f"window must be a number > 0 (seconds); got {window!r}")
    import matplotlib.pyplot as plt

    resp, band = result.response, result.protocol.settling_band
    color = "C0" if result.kind == "mpc" else "C1"
    artists = getattr(fig, "_tsompc_step", None) if fig is not None else None
    if artists is None:                      # build once; later calls only move the artists
        if fig is None:
            fig, _ = plt.subplots(1, 2, figsize=(9, 3.2), sharey=True)
            plt.close(fig)                   # shown by the caller (display or Image), never twice
        artists = {"lines": [], "settle": []}
        for j, ax in enumerate(fig.axes[:2]):
            ax.axhspan(1 - band, 1 + band, color="0.85", lw=0)
            ax.axhline(1.0, color="k", lw=0.8)
            artists["lines"].append(ax.plot([], [], lw=1.8)[0])
            artists["settle"].append(ax.axvline(0.0, color="0.4", ls=":", lw=1))
            ax.set_xlabel("t (s)")
            ax.set_title(f"joint {j + 1}", fontsize=10)
            ax.grid(alpha=0.3)
        fig.axes[0].set_ylabel("q (rad)")
        artists["title"] = fig.suptitle("", fontsize=10)
        fig.subplots_adjust(left=0.08, right=0.98, bottom=0.16, top=0.82, wspace=0.08)
        fig._tsompc_step = artists
    shown = resp.q[0, resp.t <= window]
    lo, hi = float(np.min(shown, initial=0.0)), float(np.max(shown, initial=1.0))
    ylim = (max(min(-0.05, lo - 0.05), YLIM_MAX[0]), min(max(1.3, hi + 0.05), YLIM_MAX[1]))
    clipped = lo < YLIM_MAX[0] or hi > YLIM_MAX[1]
    for j, ax in enumerate(fig.axes[:2]):
        line = artists["lines"][j]
        line.set_data(resp.t, resp.q[0, :, j])
        line.set_color(color)
        ts = float(result.metrics["settling time (s)"].iloc[j])
        artists["settle"][j].set_xdata([ts, ts] if math.isfinite(ts) else [np.nan, np.nan])
        ax.set_xlim(0, window)
        ax.set_ylim(*ylim)
    artists["title"].set_text(_title(result) + ("  [response leaves the plot]" if clipped else ""))
    return fig


def step_figure(kind: str, params=None, protocol: Protocol | None = None, window: float = 1.0):
    """The static counterpart of the explorers: the figure of one design and its measurements.

    Parameters
    ----------
    kind, params, protocol
        As for :func:`explore`.
    window : float, optional
        Time shown, in s (default 1.0).

    Returns
    -------
    fig : matplotlib.figure.Figure
        As drawn by :func:`draw_step`.
    result : Exploration
        The response, its ``metrics`` table and its ``fod``.
    """
    result = explore(kind, params, protocol)
    return draw_step(result, window), result


def _summary_html(result: Exploration) -> str:
    """The widget's table: the metrics as the chapters print them (``result.metrics.round(4)``, so a
    steady-state error of 1e-13 reads 0, as in the static table), and the FoD to four decimals."""
    fod_text = "inf (diverged or never settles)" if not math.isfinite(result.fod) else f"{round(result.fod, 4)}"
    table = result.metrics.round(4).to_html()
    return f"{table}<p>FoD (Eq 9, both joints): <b>{fod_text}</b></p>"


class _Renderer:
    """PNGs of :func:`draw_step` figures for the widgets, redrawing only what a slider changes.

    The axes, ticks, band and set point depend on the design only through the axis limits
    :func:`draw_step` chooses (the y-range follows the response), so they are rendered
    into a background that is kept while the limits stay the same and rendered again
    whenever they change; each update restores it and draws the two responses, the
    settling lines and the title on top (Agg blitting).  The PNG therefore shows what a
    fresh :func:`draw_step` of the same design shows (``tests/test_explore.py`` compares
    them).
    """

    def __init__(self, window: float, dpi: int):
        from matplotlib.backends.backend_agg import FigureCanvasAgg
        from matplotlib.figure import Figure

        self.fig = Figure(figsize=(9, 3.2), dpi=dpi)
        FigureCanvasAgg(self.fig)
        self.fig.subplots(1, 2, sharey=True)
        self.window = window
        self.background = None
        self.limits = None                   # the axis limits the background was rendered with

    def png(self, result: Exploration) -> bytes:
        from PIL import Image

        fig, canvas = self.fig, self.fig.canvas
        draw_step(result, self.window, fig)
        a = fig._tsompc_step
        moving = [*a["lines"], *a["settle"], a["title"]]
        limits = tuple((ax.get_xlim(), ax.get_ylim()) for ax in fig.axes[:2])
        if self.background is None or limits != self.limits:
            for artist in moving:
                artist.set_visible(False)
            canvas.draw()
            self.background = canvas.copy_from_bbox(fig.bbox)
            self.limits = limits
            for artist in moving:
                artist.set_visible(True)
        canvas.restore_region(self.background)
        renderer = canvas.get_renderer()
        for artist in moving:
            artist.draw(renderer)
        buf = io.BytesIO()
        Image.fromarray(np.asarray(canvas.buffer_rgba())).save(buf, format="png", compress_level=1)
        return buf.getvalue()


def _log_slider(widgets, name: str, value: float, lo: float, hi: float):
    return widgets.FloatLogSlider(value=value, base=10, min=math.log10(lo), max=math.log10(hi), step=0.01,
                                  description=name, readout_format=".4g", continuous_update=False,
                                  layout=widgets.Layout(width="24em"))


_EXPLORER = None


def _explorer_class():
    """``ipywidgets.VBox`` with a one-line repr (the default repr holds the PNG bytes)."""
    global _EXPLORER
    if _EXPLORER is None:
        import ipywidgets as widgets

        class Explorer(widgets.VBox):
            label = ""

            def __repr__(self) -> str:
                return f"Explorer({self.label})"

        _EXPLORER = Explorer
    return _EXPLORER


def _explorer(kind: str, params, protocol: Protocol | None, window: float, dpi: int):
    import ipywidgets as widgets

    protocol = _check_protocol(protocol)
    params = default_params(kind, protocol) if params is None else _check_params(kind, params, protocol)
    if not (isinstance(window, (int, float)) and math.isfinite(window) and window > 0):
        raise ValueError(f"window must be a number > 0 (seconds); got {window!r}")
    if not (isinstance(dpi, int) and 20 <= dpi <= 300):
        raise ValueError(f"dpi must be an integer in [20, 300]; got {dpi!r}")
    lb, ub = protocol.bounds(kind)
    names = KIND_PARAMETERS[kind]
    sliders, zero = [], None
    if kind == "mpc":
        # Q: the search box [lb, ub]; R: the box is [0, 50], a log scale cannot reach 0, so
        # the sliders span [1e-4, ub] and a check box sets R1 = R2 = 0 (Table 1's optimum).
        for i, name in enumerate(names):
            lo = lb[i] if i < 2 else 1e-4
            v = params[i] if params[i] > 0 else (1e-2 if i >= 2 else lo)
            sliders.append(_log_slider(widgets, name, min(max(v, lo), ub[i]), lo, ub[i]))
        zero = widgets.Checkbox(value=params[2] == 0.0 and params[3] == 0.0, description="R1 = R2 = 0")
        if not zero.value:
            sliders[2].value, sliders[3].value = max(params[2], 1e-4), max(params[3], 1e-4)
    else:
        for i, name in enumerate(names):
            lo = max(lb[i], 1e-2)
            sliders.append(_log_slider(widgets, name, min(max(params[i], lo), ub[i]), lo, ub[i]))
    image = widgets.Image(format="png")
    table = widgets.HTML()
    renderer = _Renderer(window, dpi)

    # The design shown: the initial params exactly (a log slider rounds them) until a slider moves.
    state = list(params)

    def current() -> tuple:
        p = list(state)
        if zero is not None:
            p[2:] = [0.0, 0.0] if zero.value else [sliders[2].value, sliders[3].value]
        return tuple(p)

    def update(change=None) -> Exploration:
        if change is not None and change.get("owner") in sliders:
            state[sliders.index(change["owner"])] = float(change["new"])
        if zero is not None:
            sliders[2].disabled = sliders[3].disabled = zero.value
        result = explore(kind, current(), protocol)
        image.value = renderer.png(result)
        table.value = _summary_html(result)
        box.result = result
        return result

    for s in sliders:
        s.observe(update, names="value")
    if zero is not None:
        zero.observe(update, names="value")
    if kind == "mpc":
        angle = "Q2" if protocol.weight_reading == "swapped" else "Q1"
        note = (f"Unit step of both joints under the reproduction protocol ({protocol.integrator} plant); "
                f"{angle} weights the angles (weight reading '{protocol.weight_reading}'). "
                "Log-scaled sliders over the search box of §4.1.")
        controls = widgets.VBox([widgets.HBox(sliders[:2]), widgets.HBox([*sliders[2:], zero])])
    else:
        note = (f"Unit step of both joints under the reproduction protocol ({protocol.integrator} plant); "
                "error law e'' + kd e' + kp e = 0 per joint. Log-scaled sliders over the CTC search box.")
        controls = widgets.VBox([widgets.HBox(sliders[:2]), widgets.HBox(sliders[2:])])
    box = _explorer_class()([widgets.HTML(f"<small>{note}</small>"), controls, image, table])
    box.label = f"{kind}, sliders " + ", ".join(names)
    box.sliders = dict(zip(names, sliders))
    box.zero_r = zero
    box.update = update
    box.figure = renderer.fig                # the figure behind the PNG (its axes, limits and lines)
    update()
    return box


def mpc_explorer(params=None, protocol: Protocol | None = None, window: float = 1.0, dpi: int = 80):
    """Sliders for the LPV-MPC weights ``Q1, Q2, R1, R2`` that re-simulate and redraw the unit step.

    Each change re-runs :func:`explore` (the compiled MPC on ``protocol``'s plant, 5 s by
    default) and redraws the joint angles and the metrics table with the FoD of Eq 9.
    The sliders are log-scaled over the search box of §4.1 (``protocol.bounds("mpc")``;
    for R from 1e-4, with a check box for R1 = R2 = 0) and update on release.

    Parameters
    ----------
    params : array_like of 4 floats, optional
        Initial ``(Q1, Q2, R1, R2)``; default Table 1's TSO-MPC.
    protocol : Protocol, optional
        Default ``Protocol()`` (the paper's simulator).
    window : float, optional
        Time shown, in s (default 1.0).
    dpi : int, optional
        Resolution of the drawn PNG, in [20, 300] (default 80).

    Returns
    -------
    ipywidgets.VBox
        With extra attributes ``sliders`` (name -> slider), ``zero_r`` (the check box),
        ``update()`` (re-simulate and redraw now; returns the :class:`Exploration`),
        ``result`` (the last :class:`Exploration`) and ``figure`` (the Matplotlib figure
        the PNG is rendered from, as :func:`draw_step` draws ``result``).
    """
    return _explorer("mpc", params, protocol, window, dpi)


def ctc_explorer(params=None, protocol: Protocol | None = None, window: float = 1.0, dpi: int = 80):
    """Sliders for the computed-torque gains ``kp1, kd1, kp2, kd2`` that re-simulate and redraw the unit step.

    As :func:`mpc_explorer`, for the CTC (:meth:`tsompc.protocol.Protocol.ctc`): the
    sliders are log-scaled over ``protocol.bounds("ctc")`` and the default is Table 1's
    TSO-CTC under ``protocol.gain_reading``.

    Returns
    -------
    ipywidgets.VBox
        With the attributes ``sliders``, ``update()``, ``result`` and ``figure`` (``zero_r`` is None).
    """
    return _explorer("ctc", params, protocol, window, dpi)
