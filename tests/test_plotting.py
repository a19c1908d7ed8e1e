"""Tests of tsompc.plotting: the status table and the heatmaps of the robustness surfaces."""

import matplotlib

matplotlib.use("Agg")

import matplotlib.pyplot as plt
import numpy as np
import pandas as pd
import pytest

from tsompc.plotting import STATUS_SHADES, status_table, surface_heatmaps
from tsompc.robustness import error_grid


def _surface():
    """A synthetic frame shaped like tsompc.robustness.surfaces on a 3 x 4 grid (no simulation)."""
    g = error_grid([-0.5, 0.0, 0.5], [-0.2, 0.0, 0.2, 0.4])
    frames = []
    for name in ("TSO-MPC", "TSO-CTC"):
        f = g.copy()
        f["controller"] = name
        f["fod"] = 0.1 + 0.01 * np.arange(len(f))
        f["step_status"] = np.where(f["inertia_scale"] < 0.4, "diverged",
                                    np.where(f["inertia_scale"] < 0.6, "unsettled", "settled"))
        f.loc[f["step_status"] == "diverged", "fod"] = np.inf
        frames.append(f)
    return pd.concat(frames, ignore_index=True)


def test_status_table_names_the_cells_without_a_value():
    surf = _surface()
    t = status_table(surf, "TSO-MPC", "fod", digits=2)
    assert t.shape == (3, 4) and t.index.tolist() == [-50.0, 0.0, 50.0] and t.columns.tolist() == [-20.0, 0.0, 20.0, 40.0]
    assert t.loc[-50.0, -20.0] == "diverged"                       # c = 0.32
    assert t.loc[-50.0, 0.0] == "unsettled"                        # c = 0.5
    assert t.loc[0.0, 0.0] == "0.15" and t.loc[50.0, 40.0] == "0.21"
    assert all(len(v) == 4 for v in t.to_numpy().ravel() if v[0].isdigit())   # the same number of digits
    assert status_table(surf, "TSO-MPC", "fod", step=2).shape == (2, 2)
    with pytest.raises(ValueError, match="step must be an integer >= 1"):
        status_table(surf, "TSO-MPC", "fod", step=0)
    with pytest.raises(ValueError, match="frame holds no row for controller 'X-MPC'"):
        status_table(surf, "X-MPC", "fod")


def test_surface_heatmaps_draws_one_panel_per_controller(tmp_path):
    surf = _surface()
    fig = surface_heatmaps(surf, "fod", "FoD", log=True)
    assert len(fig.axes) == 4                                      # two panels and two colour bars
    ax = fig.axes[0]
    assert ax.get_title() == "TSO-MPC" and ax.get_xlabel() == "length error (%)"
    assert ax.get_ylabel() == "mass error (%)"
    values, shade = ax.images[0].get_array(), ax.images[1].get_array()
    assert values.shape == (3, 4) and shade.shape == (3, 4)
    assert values.mask[0, 0] and not values.mask[1, 1]             # diverged hidden, nominal shown
    assert shade[0, 0] == STATUS_SHADES["diverged"] and shade.mask[1, 1]
    np.testing.assert_allclose(values[1, 1], np.log10(0.15))
    np.testing.assert_allclose(ax.images[0].get_extent(), [-30, 50, -75, 75])
    out = tmp_path / "fod.png"
    fig.savefig(out, dpi=50)
    assert out.stat().st_size > 1000
    plt.close(fig)
    one = surface_heatmaps(surf, "fod", "FoD", controllers=["TSO-CTC"], levels=())
    assert len(one.axes) == 2 and one.axes[0].get_title() == "TSO-CTC"
    plt.close(one)
    with pytest.raises(ValueError, match="column and status must be columns of frame; got 'nope'"):
        surface_heatmaps(surf, "nope", "x")
    with pytest.raises(ValueError, match="controllers must be a non-empty sequence of names"):
        surface_heatmaps(surf, "fod", "FoD", controllers="TSO-MPC")
