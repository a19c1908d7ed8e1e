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
    assert t.loc[-50.0, 0.0] == "never settled"                    # c = 0.5, in the book's words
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


# --- the book's style and tables ---------------------------------------------------------------------------

from tsompc.plotting import (BODY_FONT_PX, BOOK_STYLE, COLUMN_PX, FIGURE_DPI, FIGURE_WIDTH, FONT_PT,  # noqa: E402
                             MAX_PANELS_PER_ROW, book_figsize, rendered_font_px, show_table, use_book_style)


def test_rendered_font_px_follows_the_scaling_rule():
    assert rendered_font_px(12, 6.5) == pytest.approx(12 * 100 / 72)              # unscaled: 16.7 px
    assert rendered_font_px(10, 11) == pytest.approx(10 / 72 * 672 / 11)          # scaled to the column: 8.5 px
    assert rendered_font_px(10, 11, dpi=200) == pytest.approx(rendered_font_px(10, 11))   # dpi does not help
    with pytest.raises(ValueError, match="width_in must be a finite number > 0"):
        rendered_font_px(12, 0)


def test_the_book_style_keeps_figures_in_the_column_and_fonts_at_body_size():
    assert FIGURE_WIDTH * FIGURE_DPI <= COLUMN_PX
    fonts = {k: v for k, v in BOOK_STYLE.items() if k.endswith(("size", "fontsize")) and k != "figure.figsize"}
    assert fonts and all(v >= FONT_PT for v in fonts.values())
    assert rendered_font_px(FONT_PT, FIGURE_WIDTH) >= BODY_FONT_PX
    assert BODY_FONT_PX * 72 / FIGURE_DPI <= FONT_PT
    assert book_figsize(2, 3) == (FIGURE_WIDTH, 7.8)
    with pytest.raises(ValueError, match=f"ncols must be at most {MAX_PANELS_PER_ROW}"):
        book_figsize(3)


def test_a_book_figure_saved_tight_fits_the_column(tmp_path):
    import matplotlib as mpl
    from PIL import Image

    with mpl.rc_context():
        use_book_style()
        assert mpl.rcParams["font.size"] == FONT_PT and mpl.rcParams["figure.dpi"] == FIGURE_DPI
        fig, axes = plt.subplots(2, 2, figsize=book_figsize(2, 2), sharex=True)
        for ax in axes.flat:
            ax.plot([0, 1, 2], [0, 1000, 2000], label="TSO-MPC")
            ax.set_xlabel("time (s)")
            ax.set_ylabel("angle (deg)")
            ax.set_title("joint 1")
        axes[0, 0].legend()
        out = tmp_path / "fig.png"
        fig.savefig(out, bbox_inches="tight")                 # the inline backend's way
        texts = [t for t in fig.findobj(mpl.text.Text) if t.get_text()]
        plt.close(fig)
    width = Image.open(out).size[0]
    assert width <= COLUMN_PX
    assert min(t.get_fontsize() for t in texts) * FIGURE_DPI / 72 >= BODY_FONT_PX


def test_show_table_formats_names_and_hides_the_index():
    frame = pd.DataFrame({"fod": [0.0123, 1.2e-5, np.inf, np.nan], "runs": [1, 20000, 1257, 4],
                          "reason": ["the loop stopped on a QP failure at the first sample", "b", "c", "d"]},
                         index=pd.Index(["TSO", "GWO", "HHO", "SBO"], name="optimizer"))
    frame.columns.name = "quantity"                              # would make pandas' second header row
    t = show_table(frame, formats={"fod": "{:.3f}"}, names={"fod": "FoD", "optimizer": "Optimizer"}, index=True)
    assert t.text.columns.tolist() == ["Optimizer", "FoD", "runs", "reason"]
    assert t.text["FoD"].tolist() == ["0.012", "0.000", "∞", "–"]
    assert t.text["runs"].tolist() == ["1", "20\u2009000", "1257", "4"]     # four digits stay whole
    html = t._repr_html_()
    assert html.count("<tr>") == 5 and "index_name" not in html and "row_heading" not in html   # one header row
    assert 'class="dataframe tsompc-table"' in html and "tsompc-wrap" in html and "tsompc-num" in html
    assert html == show_table(frame, formats={"fod": "{:.3f}"}, names={"fod": "FoD", "optimizer": "Optimizer"},
                              index=True)._repr_html_()          # deterministic ids: nbval-stable
    assert repr(t).splitlines()[0].split() == ["Optimizer", "FoD", "runs", "reason"]
    default = show_table(frame[["fod"]])
    assert default.text["fod"].tolist() == ["0.0123", "1.200×10⁻⁵", "∞", "–"] and "e-05" not in default._repr_html_()
    with pytest.raises(ValueError, match="names names columns not in the table"):
        show_table(frame, names={"nope": "x"})
    with pytest.raises(ValueError, match="frame must be a pandas DataFrame"):
        show_table([1, 2])


def test_show_table_wraps_long_text_with_spaces_only():
    """The default wrap: text columns longer than WRAP_AFTER with a space (never a name at its hyphen)."""
    from tsompc.plotting import WRAP_AFTER
    frame = pd.DataFrame({"name": ["CMA-ES-with-a-long-hyphenated-name", "TSO"],
                          "value": ["1.77×10⁻¹⁰⁰ ± 5.6×10⁻¹⁰⁰", "0 ± 0"], "short": ["a b", "c"]})
    html = show_table(frame)._repr_html_()
    wrapped = [c for c in frame.columns if f'class="data row0 col{list(frame.columns).index(c)} tsompc-wrap"' in html]
    assert len(frame["name"][0]) > WRAP_AFTER and wrapped == ["value"]
    assert "tsompc-wrap" not in show_table(frame, wrap=[])._repr_html_()


def test_show_table_transposed():
    """transpose: the first column's values head the columns, each cell keeps its own column's format."""
    frame = pd.DataFrame({"controller": ["LPV-MPC", "NMPC"], "fod": [0.0712345, 0.07], "unsolved": [0, 3]})
    t = show_table(frame, formats={"fod": "{:.4f}"}, names={"fod": "FoD"}, transpose="quantity")
    assert t.text.columns.tolist() == ["quantity", "LPV-MPC", "NMPC"]
    assert t.text.to_dict("list") == {"quantity": ["FoD", "unsolved"], "LPV-MPC": ["0.0712", "0"], "NMPC": ["0.0700", "3"]}
    assert "tsompc-num" in t._repr_html_()
    with pytest.raises(ValueError, match="transpose needs distinct values in the first column 'controller'"):
        show_table(pd.DataFrame({"controller": ["a", "a"], "x": [1, 2]}), transpose="quantity")
    with pytest.raises(ValueError, match="transpose must be a non-empty header text"):
        show_table(frame, transpose="")


def test_show_matrix_typesets_numbers_without_reprs():
    from tsompc.plotting import show_matrix

    m = show_matrix("D(0)", [[0.208, 0.048], [0.048, -0.016]], "kg m^2")
    assert repr(m) == "D(0) =\n  [ 0.208   0.048]\n  [ 0.048  −0.016]  kg m^2"
    assert m._repr_latex_() == (r"$$D(0) = \begin{bmatrix} 0.208 & 0.048 \\ 0.048 & -0.016 \end{bmatrix}"
                                r"\ \mathrm{kg\,m^2}$$")
    small = show_matrix("x", [0.0, 1.5e-7])
    assert repr(small) == "x =\n  [         0  1.500×10⁻⁷]" and r"1.500\times 10^{-7}" in small._repr_latex_()
    with pytest.raises(ValueError, match="values must be a vector or a matrix"):
        show_matrix("T", np.zeros((2, 2, 2)))


def test_show_table_writes_negative_numbers_with_a_minus_sign():
    frame = pd.DataFrame({"x": [-0.5177, 0.25, -3.0], "label": ["-a", "b", "c"], "n": [-2, 1, 0]})
    t = show_table(frame, formats={"x": "{:+.4f}"})
    assert t.text["x"].tolist() == ["−0.5177", "+0.2500", "−3.0000"]
    assert t.text["label"].tolist() == ["-a", "b", "c"] and t.text["n"].tolist() == ["−2", "1", "0"]
