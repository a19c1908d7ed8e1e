"""Tests of tsompc.reproducibility: the platform record and key, the tolerance rules of the
contract, the committed-distribution rule for chaotic reruns, and the emulated foreign platform."""

import json
import math
import os
import subprocess
import sys

import numpy as np
import pandas as pd
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from tsompc import reproducibility as rp
from tsompc.reproducibility import (ATOL, RECONSTRUCTED, RTOL, assert_close, assert_frame_close, check_rerun,
                                    consistent_with, foreign_features, platform_key, platform_record,
                                    recorded_platform, round_off, same_platform, with_rows)


def _simd(active, baseline=("X86_V2",)):
    dispatch = ["X86_V3", "X86_V4", "AVX512_ICL", "AVX512_SPR"]
    return {"simd": {"baseline": list(baseline), "active": list(active),
                     "not_active": [f for f in dispatch if f not in active]}}


# --------------------------------------------------------------------------------------
# the platform record
# --------------------------------------------------------------------------------------

def test_platform_record_names_machine_simd_blas_and_threads():
    rec = platform_record()
    assert {"machine", "cpu", "cpus", "numpy", "simd", "blas", "numba_cpu", "env"} <= set(rec)
    assert rec["numpy"] == np.__version__ and rec["simd"]["baseline"]
    assert rec["blas"] and all({"internal_api", "version", "architecture", "num_threads"} <= set(b)
                               for b in rec["blas"])
    json.dumps(rec)                                              # it goes into provenance files


def test_the_record_sees_the_simd_features_switched_off_by_the_environment():
    """NumPy reads NPY_DISABLE_CPU_FEATURES at import, so a child process shows the emulation."""
    off = foreign_features()
    if not off:
        pytest.skip("this machine runs only NumPy's baseline: there is no SIMD level to switch off")
    code = "import json; from tsompc.reproducibility import platform_record as p; print(json.dumps(p()))"
    env = {**os.environ, "NPY_DISABLE_CPU_FEATURES": off}
    child = json.loads(subprocess.run([sys.executable, "-c", code], env=env, capture_output=True, text=True,
                                      check=True).stdout)
    assert not set(off.split()) & set(child["simd"]["active"])
    assert child["env"]["NPY_DISABLE_CPU_FEATURES"] == off
    assert not same_platform(child) or not same_platform(platform_record(), child)
    assert platform_key(child) != platform_key(platform_record())


def test_same_platform_compares_the_key_and_never_matches_a_reconstructed_record():
    here = platform_record()
    assert same_platform(here) and same_platform(here, dict(here))
    assert not same_platform(None) and not same_platform({}) and not same_platform(RECONSTRUCTED)
    other = json.loads(json.dumps(here))
    other["simd"]["active"] = [*other["simd"]["active"], "AVX512_FAKE"]
    assert not same_platform(other)
    threads = json.loads(json.dumps(here))
    for b in threads["blas"]:
        b["num_threads"] = 64                              # thread counts do not decide bits here
    assert same_platform(threads)


def test_recorded_platform_of_sessions():
    here = platform_record()
    other = {**here, "numpy": "0.0"}
    assert recorded_platform(None) is None and recorded_platform({}) is None
    assert recorded_platform({"platform": here}) == here
    assert recorded_platform({"sessions": [{"platform": here}, {"platform": here}]}) == here
    assert recorded_platform({"sessions": [{"platform": here}, {"platform": other}]}) is None   # mixed rows
    assert recorded_platform({"platform": here, "sessions": [{"platform": other}]}) is None
    assert recorded_platform({"platform": RECONSTRUCTED, "sessions": [{"platform": here}]}) == RECONSTRUCTED
    # a study resumed on another machine: each row's version names the commit of the session that made it
    resumed = {"sessions": [{"platform": here, "git": {"commit": "7ed42ec54730"}},
                            {"platform": other, "git": {"commit": "d0f0db21ecac"}}]}
    assert recorded_platform(resumed) is None
    assert recorded_platform(resumed, "0.1.1.dev168+gd0f0db21e.dirty") == other
    assert recorded_platform(resumed, "0.1.0") == here                  # no commit named: the first session
    assert recorded_platform(resumed, "0.1.1.dev9+gabcdef012") is None  # no session of that commit


# --------------------------------------------------------------------------------------
# well-conditioned results
# --------------------------------------------------------------------------------------

def test_assert_close_is_the_stated_tolerance():
    assert_close(1.0 + 0.9 * RTOL, 1.0)
    assert_close([0.0, np.inf, np.nan], [0.9 * ATOL, np.inf, np.nan])
    with pytest.raises(AssertionError, match="beyond the contract"):
        assert_close(1.0 + 3 * RTOL, 1.0, what="x")
    with pytest.raises(AssertionError):
        assert_close([np.inf], [1e300])                    # a diverged loop stays diverged


def test_assert_frame_close_tolerates_round_off_and_nothing_else():
    a = pd.DataFrame({"name": ["TSO-MPC", "GWO-CTC"], "IAE": [0.1234567890123, 2.0], "n": [3, 4]})
    b = a.copy()
    b["IAE"] = b["IAE"] * (1 + 1.3e-15)                    # what another CPU's kernels give
    assert_frame_close(b, a)
    with pytest.raises(AssertionError):
        assert_frame_close(b.assign(IAE=a["IAE"] * (1 + 1e-6)), a)
    with pytest.raises(AssertionError):
        assert_frame_close(b.assign(name=["TSO-MPC", "HHO-CTC"]), a)
    with pytest.raises(AssertionError):
        assert_frame_close(b.assign(n=[3, 5]), a)


def test_round_off_text_does_not_change_with_the_last_bits():
    assert round_off(2.220446e-16) == round_off(4.440892e-16) == round_off(-1e-13) == "0 (round-off)"
    assert round_off(1e-9, scale=1e6) == "0 (round-off)" and round_off(1e-9) == "1e-09"
    assert round_off(0.123456789) == "0.123" and round_off(math.inf) == "inf"


# --------------------------------------------------------------------------------------
# chaotic results
# --------------------------------------------------------------------------------------

CELL = [0.10, 0.11, 0.12, 0.10, 0.13, 0.105, 0.115, 0.12]


def test_consistent_with_uses_far_out_fences_and_observed_outcomes():
    q1, q3 = np.percentile(CELL, [25, 75])
    margin = 0.05 * np.median(CELL)
    assert consistent_with(0.125, CELL) and consistent_with(q3 + 2.9 * (q3 - q1), CELL, slack=0)
    assert not consistent_with(q3 + 3.1 * (q3 - q1), CELL, slack=0) and not consistent_with(0.0, CELL)
    assert consistent_with(q3 + 3 * (q3 - q1) + 0.9 * margin, CELL)
    assert not consistent_with(q3 + 3 * (q3 - q1) + 1.1 * margin, CELL)
    assert not consistent_with(q1 - 3 * (q3 - q1) - 1.1 * margin, CELL)
    assert not consistent_with(np.inf, CELL) and not consistent_with(np.nan, CELL)
    assert consistent_with(np.inf, [*CELL, np.inf])        # a cell where a run never settled
    many_fail = [0.1, 0.2, np.inf, np.inf, np.inf, np.inf]
    assert consistent_with(np.inf, many_fail) and consistent_with(0.15, many_fail)
    upper_inf = [0.1, 0.11, 0.12, 0.13, np.inf, np.inf]     # Q3 inf: the lower fence from the finite runs
    assert consistent_with(0.3, upper_inf) and not consistent_with(-1.0, upper_inf)


def test_consistent_with_measured_cross_platform_moves():
    """Two reruns seen with AVX2 off: a tight cell's neighbouring optimum, and a heavy tail's outcome."""
    tight = 0.0996 + 0.006 * np.linspace(0, 1, 30)                # 30 CMA-ES CTC runs within 0.0996-0.1056
    assert consistent_with(0.1086, tight) and not consistent_with(0.13, tight)
    heavy = [*np.linspace(0.102, 0.1075, 27), 0.467, 1.589, 2.850]  # three runs stuck far from the rest
    assert consistent_with(0.4897, heavy) and not consistent_with(3.5, heavy) and not consistent_with(np.inf, heavy)


@pytest.mark.parametrize("committed, fence, match", [
    ([0.1, 0.2, 0.3], 3.0, "at least 4 runs"),
    ([[0.1, 0.2], [0.3, 0.4]], 3.0, "at least 4 runs"),
    (CELL, -1.0, "fence must be a finite number >= 0"),
    (CELL, math.inf, "fence must be a finite number >= 0"),
])
def test_consistent_with_rejects_bad_input(committed, fence, match):
    with pytest.raises(ValueError, match=match):
        consistent_with(0.1, committed, fence)
    with pytest.raises(ValueError, match="slack must be a finite number >= 0"):
        consistent_with(0.1, CELL, slack=-0.1)


@given(st.lists(st.floats(0.01, 10.0), min_size=4, max_size=40))
@settings(max_examples=80, deadline=None)
def test_every_committed_run_is_consistent_with_its_own_cell(cell):
    assert all(consistent_with(v, cell) for v in cell)


def test_check_rerun_is_exact_on_the_recorded_platform_and_distributional_elsewhere():
    here = platform_record()
    assert check_rerun(0.11, 0.11, CELL, here) == "exact"
    with pytest.raises(AssertionError, match="bit-identity"):
        check_rerun(0.11 + 1e-17, 0.11, CELL, here)
    assert check_rerun(0.1086, 0.1024, CELL, RECONSTRUCTED) == "distribution"
    assert check_rerun(0.1086, 0.1024, CELL, None) == "distribution"
    with pytest.raises(AssertionError, match="outside the committed distribution"):
        check_rerun(0.5, 0.1024, CELL, RECONSTRUCTED, what="cmaes-ctc-13")


def test_with_rows_replaces_only_the_recomputed_rows():
    runs = pd.DataFrame({"optimizer": ["tso", "tso", "gwo"], "replicate": [0, 1, 0], "fod": [0.1, 0.2, 0.3],
                         "seed": [7, 8, 9]})
    mixed = with_rows(runs, [{"optimizer": "tso", "replicate": 1, "fod": 0.25, "extra": 1}],
                      ["optimizer", "replicate"])
    assert list(mixed.columns) == list(runs.columns) and mixed["fod"].tolist() == [0.1, 0.25, 0.3]
    assert mixed["seed"].tolist() == [7, 8, 9] and runs["fod"].tolist() == [0.1, 0.2, 0.3]
    with pytest.raises(ValueError, match="not in the committed frame"):
        with_rows(runs, [{"optimizer": "hho", "replicate": 0, "fod": 1.0}], ["optimizer", "replicate"])
    with pytest.raises(ValueError, match="must be columns of both frames"):
        with_rows(runs, [{"optimizer": "tso", "fod": 1.0}], ["optimizer", "replicate"])


# --------------------------------------------------------------------------------------
# the emulated foreign platform
# --------------------------------------------------------------------------------------

@pytest.mark.parametrize("active, expected", [
    (["X86_V3", "X86_V4", "AVX512_ICL"], "X86_V4 AVX512_ICL"),
    (["X86_V3", "X86_V4", "AVX512_ICL", "AVX512_SPR"], "X86_V4 AVX512_ICL AVX512_SPR"),
    (["X86_V3"], "X86_V3"),
    ([], ""),
])
def test_foreign_features_switch_off_the_highest_x86_level(active, expected):
    assert foreign_features(_simd(active)) == expected


def test_foreign_features_on_arm_switch_off_every_dispatch_target():
    arm = {"simd": {"baseline": ["NEON", "NEON_FP16", "NEON_VFPV4", "ASIMD"], "active": ["ASIMDHP", "ASIMDDP"],
                    "not_active": ["SVE"]}}
    assert foreign_features(arm) == "ASIMDHP ASIMDDP"


def test_command_line_prints_the_record_and_the_features(capsys):
    assert rp.main([]) == 0
    assert json.loads(capsys.readouterr().out)["simd"] == platform_record()["simd"]
    assert rp.main(["--foreign-features"]) == 0
    assert capsys.readouterr().out.strip() == foreign_features()
    assert rp.main(["--key"]) == 0
    assert json.loads(capsys.readouterr().out) == json.loads(json.dumps(platform_key(platform_record())))
    assert rp.CLASSES.keys() == {"bit-identical", "well-conditioned", "chaotic"}


def test_frames_compare_without_their_code_label():
    from tsompc.reproducibility import assert_frame_close

    a = pd.DataFrame({"fod": [0.5, 1.0], "tsompc_version": ["0.1.0", "0.1.0"]})
    assert_frame_close(a.assign(tsompc_version="0.1.1.dev80+gabc"), a)          # a label, not a result
    with pytest.raises(AssertionError):
        assert_frame_close(a.assign(fod=[0.5, 1.1]), a)
    with pytest.raises(AssertionError):
        assert_frame_close(a.drop(columns="tsompc_version"), a)                  # present in both or neither


# --------------------------------------------------------------------------------------
# the class of a value by its measured sensitivity
def test_nudge_moves_each_float_by_its_ulps_and_keeps_its_sign():
    from tsompc.reproducibility import nudge

    frame = pd.DataFrame({"x": [1.0, -2.0, 0.0, np.nan], "name": list("abcd")})
    up, down = nudge(frame, ["x"], 3), nudge(frame, ["x"], -1)
    assert up["x"].iloc[0] == 1.0 + 3 * np.spacing(1.0) and up["x"].iloc[1] < -2.0 and up["x"].iloc[2] > 0
    assert down["x"].iloc[0] < 1.0 and down["x"].iloc[1] > -2.0 and down["x"].iloc[2] == 0.0
    assert np.isnan(up["x"].iloc[3]) and list(up["name"]) == list("abcd") and frame["x"].iloc[0] == 1.0
    with pytest.raises(ValueError, match="ulps must be a non-zero integer"):
        nudge(frame, ["x"], 0)


def test_conditioning_classes_values_by_how_far_they_move():
    from tsompc.reproducibility import conditioning

    def compute(d):
        x = d["x"].to_numpy(float)
        chaos = x.copy()
        for _ in range(200):                                   # the logistic map at r = 3.9: chaotic
            chaos = 3.9 * chaos * (1.0 - chaos)
        return pd.DataFrame({"smooth": 2.0 * x, "chaos": chaos, "stopped": x + 1.0, "label": ["a"] * len(x)})

    inputs = pd.DataFrame({"x": [0.2, 0.3]})
    cond = conditioning(compute, inputs, ["x"], stopped=lambda t: {"stopped": np.array([True, False])})
    assert (cond.classes["smooth"] == "well-conditioned").all() and (cond.classes["chaos"] == "chaotic").all()
    assert list(cond.classes["stopped"]) == ["chaotic", "well-conditioned"] and (cond.classes["label"] == "exact").all()
    assert cond.counts() == {"chaotic": 3, "exact": 2, "well-conditioned": 3} and len(cond.ensemble) == 4


def test_each_value_is_checked_by_the_rule_of_its_class():
    from tsompc.reproducibility import assert_frame_by_class, conditioning

    def compute(d):
        x = d["x"].to_numpy(float)
        return pd.DataFrame({"smooth": x, "wild": 1.0 / (x - 0.5) * 1e-6 + x})

    inputs = pd.DataFrame({"x": np.linspace(0.1, 0.9, 5)})
    cond = conditioning(compute, inputs, ["x"], stopped=lambda t: {"wild": np.ones(len(t), bool)})
    ref = cond.reference
    foreign = {"machine": "elsewhere", "simd": {"active": []}}
    assert assert_frame_by_class(ref, ref.copy(), cond, foreign) == {"chaotic": 5, "well-conditioned": 5}
    near = ref.assign(wild=ref["wild"] * (1 + 1e-7))              # chaotic: inside its support elsewhere
    assert_frame_by_class(near, ref, cond, foreign)
    with pytest.raises(AssertionError, match="bit-identical there"):   # but exact on the recorded platform
        assert_frame_by_class(near, ref, cond, platform_record())
    with pytest.raises(AssertionError, match="outside the support"):
        assert_frame_by_class(ref.assign(wild=ref["wild"] + 10.0), ref, cond, foreign)
    with pytest.raises(AssertionError, match="smooth.*differs beyond the contract"):
        assert_frame_by_class(ref.assign(smooth=ref["smooth"] * (1 + 1e-6)), ref, cond, foreign)
