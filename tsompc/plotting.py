"""Tables and figures of the robustness surfaces of :mod:`tsompc.robustness` (chapter 14).

    surf = surfaces(designs, protocol)
    status_table(surf, "TSO-MPC", "fod", step=2)           # the FoD, cells without one named by their status
    fig = surface_heatmaps(surf, "fod", "FoD")             # one heatmap per controller

Both read a frame of :func:`tsompc.robustness.surfaces` through
:func:`tsompc.robustness.surface_matrix` (rows mass error, columns length error, in %).
A cell whose ``status`` column is not ``ok`` has no value to show: the table names its
status, the heatmap shades it grey (light: unsettled, dark: diverged).
"""

from __future__ import annotations

import matplotlib.pyplot as plt
import numpy as np
import pandas as pd

from ._validation import positive_int
from .robustness import ROBUSTNESS_CONTROLLERS, _controllers, inertia_scale, surface_matrix

__all__ = ["STATUS_SHADES", "status_table", "surface_heatmaps"]

#: Grey level (0 black, 1 white) of the cells of each status without a value in :func:`surface_heatmaps`.
STATUS_SHADES = {"unsettled": 0.75, "diverged": 0.35, "failed": 0.55}


def status_table(frame: pd.DataFrame, controller: str, column: str, status: str = "step_status",
                 ok: str = "settled", digits: int = 3, step: int = 1) -> pd.DataFrame:
    """One column of a surface as a table of strings, each cell without a value named by its status.

    Parameters
    ----------
    frame : pandas.DataFrame
        A frame of :func:`tsompc.robustness.surfaces` (or :func:`~tsompc.robustness.robustness_cells` on a grid).
    controller, column : str
        Which controller's rows and which column to show.
    status : str, optional
        The status column deciding which cells have a value (default "step_status").
    ok : str, optional
        The status of a cell with a value (default "settled").
    digits : int, optional
        Decimals of every value, all printed with the same number (default 3).
    step : int, optional
        Show every ``step``-th mass and length error only (default 1: all), for a narrower table.

    Returns
    -------
    pandas.DataFrame
        Rows mass error, columns length error (%), strings.
    """
    digits = positive_int("digits", digits, minimum=0)
    step = positive_int("step", step)
    values = surface_matrix(frame, controller, column)
    states = surface_matrix(frame, controller, status)
    text = values.apply(lambda col: col.map(lambda v: f"{v:.{digits}f}"))
    out = text.where(states == ok, states)
    return out.iloc[::step, ::step]


def surface_heatmaps(frame: pd.DataFrame, column: str, label: str, status: str = "step_status", ok: str = "settled",
                     log: bool = False, controllers=ROBUSTNESS_CONTROLLERS, levels=(0.55, 1.0, 2.0, 4.0)):
    """Heatmaps of one column over mass error x length error, one panel per controller.

    Cells whose ``status`` is not ``ok`` are shaded grey (:data:`STATUS_SHADES`); dashed white
    lines are curves of constant :func:`~tsompc.robustness.inertia_scale` at ``levels``.

    Parameters
    ----------
    frame : pandas.DataFrame
        A frame of :func:`tsompc.robustness.surfaces` on an evenly spaced grid.
    column, label : str
        The column to draw and its colour-bar label.
    status, ok : str, optional
        As for :func:`status_table`.
    log : bool, optional
        Draw ``log10`` of the values (floored at 1e-16; default False).
    controllers : sequence of str, optional
        One panel each (default :data:`~tsompc.robustness.ROBUSTNESS_CONTROLLERS`).
    levels : sequence of float, optional
        Inertia scales of the dashed curves (default 0.55, 1, 2, 4).

    Returns
    -------
    matplotlib.figure.Figure
    """
    controllers = _controllers(controllers)
    if column not in frame or status not in frame:
        raise ValueError(f"column and status must be columns of frame; got {column!r} and {status!r}")
    fig, axes = plt.subplots(1, len(controllers), figsize=(5.5 * len(controllers), 4.3), sharey=True, squeeze=False)
    axes = axes[0]
    for ax, controller in zip(axes, controllers):
        matrix = surface_matrix(frame, controller, column)
        values = matrix.to_numpy(float)
        states = surface_matrix(frame, controller, status).to_numpy()
        me, le = matrix.index.to_numpy(float), matrix.columns.to_numpy(float)
        dm = (me[1] - me[0]) / 2 if me.size > 1 else 5.0
        dl = (le[1] - le[0]) / 2 if le.size > 1 else 5.0
        extent = [le[0] - dl, le[-1] + dl, me[0] - dm, me[-1] + dm]
        if log:
            values = np.log10(np.maximum(values, 1e-16))
        shown = np.ma.masked_where(states != ok, values)
        im = ax.imshow(shown, origin="lower", extent=extent, cmap="viridis", aspect="auto")
        shade = np.ma.masked_where(states == ok, np.vectorize(lambda s: STATUS_SHADES.get(s, 0.0))(states))
        ax.imshow(shade, origin="lower", extent=extent, cmap="gray", vmin=0, vmax=1, aspect="auto")
        if levels:
            L, M = np.meshgrid(np.linspace(le[0], le[-1], 161), np.linspace(me[0], me[-1], 161))
            cs = ax.contour(L, M, inertia_scale(M / 100, L / 100), levels=sorted(levels),
                            colors="w", linestyles="--", linewidths=0.8)
            ax.clabel(cs, fmt="c=%g", fontsize=7)
        ax.set_title(controller)
        ax.set_xlabel("length error (%)")
        fig.colorbar(im, ax=ax, label=("log10 " if log else "") + label)
    axes[0].set_ylabel("mass error (%)")
    fig.tight_layout()
    return fig
