"""The robots' engine benchmark (benchmarks/robots_step.py) compares like with like: CVXPY is timed over the
same closed-loop steps as the compiled engine (during the move the limit-aware QP iterates some ten times as
often as at rest, so a ratio of an average over all steps to one over the first steps would flatter it), and
both as the best of the same number of runs."""

import importlib.util
from pathlib import Path

import numpy as np
import pytest

from tsompc import tables

ROOT = Path(__file__).resolve().parents[1]


def _benchmark():
    spec = importlib.util.spec_from_file_location("robots_step", ROOT / "benchmarks" / "robots_step.py")
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    return mod


def test_the_committed_ratios_compare_the_same_steps():
    bench = tables.load(ROOT / "book" / "data" / "robots_step.csv")
    timed = bench[bench["table"].isin(["limits", "engines"])]
    assert len(timed) == 6
    steps = np.rint(timed["duration"].to_numpy(float) / 0.01)
    np.testing.assert_array_equal(timed["cvxpy_steps"].to_numpy(float), steps)
    lim = timed[timed["table"] == "limits"]
    np.testing.assert_allclose(lim["limits_ratio"], lim["cvxpy_limits_us"] / lim["limits_us"], rtol=1e-5)   # the CSV keeps 6 digits


@pytest.mark.parametrize("part", ["limits", "engines"])
def test_the_benchmark_times_cvxpy_over_the_engines_steps(part):
    mod = _benchmark()
    rows = mod.limits(("ur5-3-cyl",), 0.05, 1) if part == "limits" else mod.engines(("ur5-3",), 0.05, 1, P=2)
    assert rows[0]["cvxpy_steps"] == 5 and rows[0]["duration"] == 0.05 and rows[0]["repeats"] == 1


def test_the_committed_ratios_take_the_best_of_as_many_runs_for_both():
    """The engine's time is the best of several runs; CVXPY's must be too (one run of CVXPY against the best of
    five of the engine would flatter the engine by CVXPY's spread between runs, about 15 %)."""
    bench = tables.load(ROOT / "book" / "data" / "robots_step.csv")
    timed = bench[bench["table"].isin(["limits", "engines"])]
    assert (timed["repeats"].to_numpy(float) >= 3).all()
