"""Tests of tsompc.explore: the measured step responses behind the book's sliders."""

import json
from pathlib import Path

import numpy as np
import pytest

from tsompc.paper import PAPER_TABLE1
from tsompc.protocol import KIND_PARAMETERS, Protocol, ctc_objective, mpc_objective
from tsompc.explore import (Exploration, ctc_explorer, default_params, draw_step, explore,
                            mpc_explorer, step_figure)

BOOK = Path(__file__).resolve().parents[1] / "book"


def test_default_params_are_table1_tso_designs():
    assert default_params("mpc") == (0.101, 50.0, 0.0, 0.0)
    # Table 1 prints kp ~ 11, kd ~ 49 for TSO-CTC; the default reading swaps the names
    assert default_params("ctc") == (48.9795, 11.1218, 48.9795, 11.164)
    as_printed = default_params("ctc", Protocol(gain_reading="as-printed"))
    assert as_printed == (11.1218, 48.9795, 11.164, 48.9795)


@pytest.mark.parametrize("kind, objective", [("mpc", mpc_objective), ("ctc", ctc_objective)])
def test_explore_fod_is_the_tuning_objective(kind, objective):
    protocol = Protocol()
    params = default_params(kind)
    r = explore(kind, params, protocol)
    assert isinstance(r, Exploration) and r.params == params
    np.testing.assert_allclose(r.fod, objective(protocol)(np.array([params]))[0], rtol=1e-12)
    assert list(r.metrics.index) == ["joint 1", "joint 2"]
    assert r.response.q.shape == (1, round(protocol.duration / protocol.Ts) + 1, 2)


def test_explore_reproduces_table1_tso_designs():
    mpc, ctc = explore("mpc"), explore("ctc")
    assert mpc.metrics["overshoot (%)"].max() == 0.0          # Table 1: TSO-MPC overshoots 0 %
    assert abs(ctc.fod - PAPER_TABLE1["TSO-CTC"]["fod"]) < 0.005
    assert mpc.fod < ctc.fod


def test_explore_diverging_or_unsettled_design_has_infinite_fod():
    r = explore("ctc", (0.0, 0.0, 0.0, 0.0))                  # no feedback: the arm never moves
    assert r.fod == np.inf and np.isnan(r.metrics["rise time (s)"]).all()


@pytest.mark.parametrize("kind, params, match", [
    ("pid", None, "kind must be one of"),
    ("mpc", (1.0, 2.0, 3.0), r"params must be 4 finite numbers \('Q1'"),
    ("mpc", (1.0, np.nan, 0.0, 0.0), "params must be 4 finite numbers"),
    ("mpc", "abcd", "params must be 4 finite numbers"),
    ("mpc", (0.0, 1.0, 0.0, 0.0), "Q1 must be > 0"),
    ("mpc", (1.0, 1.0, -1.0, 0.0), "R1 must be >= 0"),
    ("ctc", (1.0, -1.0, 1.0, 1.0), "kd1 must be >= 0"),
])
def test_explore_validates(kind, params, match):
    with pytest.raises(ValueError, match=match):
        explore(kind, params)


def test_explore_validates_protocol():
    with pytest.raises(ValueError, match="protocol must be a tsompc.protocol.Protocol"):
        explore("mpc", protocol={"Ts": 0.01})


def test_draw_step_redraws_in_place_and_validates():
    r1, r2 = explore("mpc"), explore("mpc", (0.101, 5.0, 0.0, 0.0))
    fig = draw_step(r1)
    assert draw_step(r2, fig=fig) is fig and len(fig.axes) == 2
    np.testing.assert_array_equal(fig.axes[0].lines[-2].get_ydata(), r2.response.q[0, :, 0])
    assert "Q2 = 5" in fig._suptitle.get_text()
    with pytest.raises(ValueError, match="result must be an Exploration"):
        draw_step("not a result")
    with pytest.raises(ValueError, match="window must be a number > 0"):
        draw_step(r1, window=0.0)


def test_step_figure_returns_figure_and_measured_result():
    fig, result = step_figure("ctc", window=2.0)
    assert fig.axes[0].get_xlim() == (0.0, 2.0)
    assert isinstance(result, Exploration)
    np.testing.assert_allclose(result.fod, explore("ctc").fod, rtol=1e-12)


def test_mpc_explorer_slider_moves_resimulate():
    box = mpc_explorer()
    assert set(box.sliders) == set(KIND_PARAMETERS["mpc"])
    assert box.zero_r.value and box.sliders["R1"].disabled       # Table 1's optimum has R = 0
    png, fod = box.children[2].value, box.result.fod
    assert png[:4] == b"\x89PNG"
    box.sliders["Q2"].value = 5.0
    assert box.result.params[1] == pytest.approx(5.0) and box.result.fod != fod
    assert box.children[2].value != png and "FoD" in box.children[3].value
    box.zero_r.value = False                                      # R from the sliders now
    assert not box.sliders["R1"].disabled and box.result.params[2] > 0


def test_ctc_explorer_sliders_are_log_scaled_over_search_box():
    box = ctc_explorer(params=(20.0, 8.0, 20.0, 8.0))
    lb, ub = Protocol().bounds("ctc")
    for (name, s), lo, hi in zip(box.sliders.items(), lb, ub):
        assert s.base == 10 and 10 ** s.max == pytest.approx(hi) and 10 ** s.min == pytest.approx(max(lo, 1e-2))
    assert box.zero_r is None and box.result.params == pytest.approx((20.0, 8.0, 20.0, 8.0), rel=1e-2)
    before = box.result.fod
    box.sliders["kd1"].value = 4.0
    assert box.result.fod != before


@pytest.mark.parametrize("kwargs, match", [
    ({"window": -1.0}, "window must be a number > 0"),
    ({"dpi": 5}, r"dpi must be an integer in \[20, 300\]"),
    ({"params": (1.0, 2.0)}, "params must be 4 finite numbers"),
])
def test_explorer_validates(kwargs, match):
    with pytest.raises(ValueError, match=match):
        mpc_explorer(**kwargs)


@pytest.mark.parametrize("name", ["02_mpc.ipynb", "04_measures.ipynb"])
def test_explorer_notebooks_embed_no_widget_state(name):
    # Embedded widget state makes the HTML load the widget manager from a CDN (closed network).
    nb = json.loads((BOOK / name).read_text())
    assert "widgets" not in nb["metadata"]
    sources = ["".join(c["source"]) for c in nb["cells"] if c["cell_type"] == "code"]
    assert any("_explorer(" in s for s in sources)


def test_explorer_png_has_figure_size_and_follows_the_design():
    import io

    from PIL import Image

    box = mpc_explorer(dpi=50)
    first = box.children[2].value
    assert Image.open(io.BytesIO(first)).size == (450, 160)         # 9 x 3.2 in at 50 dpi
    box.sliders["Q2"].value = 1.0
    second = box.children[2].value
    box.sliders["Q2"].value = 50.0                                   # back: the same picture again
    assert second != first and box.children[2].value != second
    a = np.asarray(Image.open(io.BytesIO(first)))
    b = np.asarray(Image.open(io.BytesIO(box.children[2].value)))
    assert np.abs(a.astype(int) - b.astype(int)).max() <= 1        # the background is restored, not overdrawn


def test_step_figure_axes_follow_large_overshoot_and_flag_responses_off_the_plot():
    from tsompc.explore import YLIM_MAX

    fig, res = step_figure("ctc", params=(50.0, 0.5, 50.0, 0.5))          # lightly damped: large overshoot
    peak = float(res.response.q[0, res.response.t <= 1.0].max())
    assert peak > 1.3
    assert fig.axes[0].get_ylim()[1] >= peak and "leaves the plot" not in fig._suptitle.get_text()
    import dataclasses

    wild = dataclasses.replace(res.response, x=res.response.x * 5.0)     # a response beyond the widest range
    fig = draw_step(dataclasses.replace(res, response=wild))
    lo, hi = fig.axes[0].get_ylim()
    assert hi == YLIM_MAX[1] and lo >= YLIM_MAX[0] and "leaves the plot" in fig._suptitle.get_text()


def _png_pixels(png: bytes):
    import io

    from PIL import Image

    return np.asarray(Image.open(io.BytesIO(png)).convert("RGB")).astype(int)


def _fresh_pixels(result, dpi: int):
    """A fresh :func:`draw_step` of ``result`` rendered in full at ``dpi`` (no cached background)."""
    from matplotlib.backends.backend_agg import FigureCanvasAgg

    fig = draw_step(result)
    fig.set_dpi(dpi)
    FigureCanvasAgg(fig).draw()
    return fig, np.asarray(fig.canvas.buffer_rgba())[..., :3].astype(int)


def _assert_explorer_shows_fresh_draw_step(box, dpi: int = 80):
    """The explorer's PNG is the picture of a fresh draw_step of its design: the same axis limits,
    the same plotted data, and the same pixels up to the blitting order (the curves are drawn
    after the spines; a few pixels where they cross)."""
    result = box.result
    fresh = explore(result.kind, result.params)
    fig, pixels = _fresh_pixels(fresh, dpi)
    for ax_box, ax_fresh, j in zip(box.figure.axes, fig.axes, range(2)):
        assert ax_box.get_xlim() == ax_fresh.get_xlim() and ax_box.get_ylim() == ax_fresh.get_ylim()
        np.testing.assert_allclose(ax_box.lines[-2].get_ydata(), fresh.response.q[0, :, j], rtol=1e-9, atol=1e-12)
    shown = _png_pixels(box.children[2].value)
    assert shown.shape == pixels.shape
    off = np.abs(shown - pixels).max(axis=2) > 64
    # a stale background (ticks, band and set point of other limits) differs in about 1 % of the pixels
    assert off.mean() < 1e-3, f"{result.kind} {result.params}: {off.mean():.2%} of the pixels differ from draw_step"


@pytest.mark.parametrize("kind, moves", [
    # from Table 1's TSO-CTC: a lightly damped design (overshoot ~100 %), the least damped of the
    # sliders, a slow one (no rise in 5 s), and back to the default limits
    ("ctc", [{"kp1": 50.0, "kd1": 0.5, "kp2": 50.0, "kd2": 0.5}, {"kd1": 0.1, "kd2": 0.1},
             {"kp1": 0.1, "kd1": 0.1, "kp2": 0.1, "kd2": 0.1}, {"kp1": 48.98, "kd1": 11.12, "kp2": 48.98, "kd2": 11.16}]),
    # from Table 1's TSO-MPC: heavy input weights make the response dip below 0 first, then crawl
    ("mpc", [{"zero_r": False, "R1": 50.0, "R2": 50.0}, {"zero_r": True}, {"Q2": 1.0}]),
])
def test_explorer_image_matches_a_fresh_draw_step_when_the_y_range_changes(kind, moves):
    box = ctc_explorer() if kind == "ctc" else mpc_explorer()
    _assert_explorer_shows_fresh_draw_step(box)
    limits = {box.figure.axes[0].get_ylim()}
    for move in moves:
        for name, value in move.items():
            if name == "zero_r":
                box.zero_r.value = value
            else:
                box.sliders[name].value = value
        _assert_explorer_shows_fresh_draw_step(box)
        limits.add(box.figure.axes[0].get_ylim())
    assert len(limits) >= 2                                           # the moves did change the y-range


@pytest.mark.parametrize("params", [(100.0, 0.01, 100.0, 0.01),         # outside the sliders: peaks near 2.6
                                    (1000.0, 0.01, 1000.0, 0.01)])      # diverges, leaves the widest range
def test_explorer_image_matches_draw_step_for_designs_beyond_the_sliders(params):
    box = ctc_explorer(params=params)
    assert box.result.params == params
    _assert_explorer_shows_fresh_draw_step(box)
    if params[0] > 100:
        assert "leaves the plot" in box.figure._suptitle.get_text()
    box.sliders["kd1"].value = 10.0                                  # joint 1 damped, joint 2 as before
    assert box.result.params == (params[0], pytest.approx(10.0), params[2], params[3])
    _assert_explorer_shows_fresh_draw_step(box)


def test_explorer_table_rounds_as_the_static_table():
    box = mpc_explorer()
    html = box.children[3].value
    assert "e-1" not in html and "e-0" not in html                   # no 9.359e-13 for a zero error
    assert html.startswith(box.result.metrics.round(4).to_html())
    assert f"<b>{round(box.result.fod, 4)}</b>" in html
