"""Tests of tsompc.robustness: error surfaces, noise and load studies."""

import numpy as np
import pytest

from tsompc import TwoLinkArm, simulate, step
from tsompc.disturbances import DifferencedNoise, MeasurementNoise
from tsompc.protocol import Protocol, paper_designs
from tsompc.robustness import (
    DEFAULT_ERRORS,
    closed_loop,
    design_controller,
    disturbance_study,
    error_grid,
    inertia_scale,
    noise_study,
    robustness_cells,
    robustness_scan,
    surface_matrix,
    surfaces,
)

SHORT = Protocol(duration=1.5, trajectory_duration=3.0, transient=1.0)
DESIGNS = paper_designs(SHORT, trial_and_error=False)


def test_inertia_scale_is_the_factor_of_d_and_c():
    assert inertia_scale(-0.5, 0.0) == 0.5 and inertia_scale(0.0, -0.5) == 0.25
    np.testing.assert_allclose(inertia_scale([0.0, 1.0], [1.0, 0.0]), [4.0, 2.0])
    arm = TwoLinkArm().perturbed(mass_error=0.3, length_error=-0.2)
    c = inertia_scale(0.3, -0.2)
    q, qd = np.array([0.4, -1.1]), np.array([2.0, -3.0])
    np.testing.assert_allclose(arm.inertia(q), c * TwoLinkArm().inertia(q), rtol=1e-14)
    np.testing.assert_allclose(arm.coriolis(q, qd), c * TwoLinkArm().coriolis(q, qd), rtol=1e-14)
    with pytest.raises(ValueError, match=r"mass_error must be finite numbers > -1; got -1.0"):
        inertia_scale(-1.0, 0.0)
    with pytest.raises(ValueError, match=r"length_error must be finite numbers > -1; got \[0.0, -2.0\]"):
        inertia_scale(0.0, [0.0, -2.0])


def test_error_grid_is_mass_major():
    g = error_grid([-0.5, 0.5], [0.0, 0.1, 0.2])
    assert g["mass_error"].tolist() == [-0.5] * 3 + [0.5] * 3 and g["length_error"].tolist() == [0.0, 0.1, 0.2] * 2
    np.testing.assert_allclose(g["inertia_scale"], inertia_scale(g["mass_error"], g["length_error"]))
    assert len(DEFAULT_ERRORS) == 17 and DEFAULT_ERRORS[6] == 0.0 and -0.5 in DEFAULT_ERRORS
    with pytest.raises(ValueError, match="mass_errors must be a non-empty 1-D array of numbers > -1"):
        error_grid([-1.5], [0.0])


def test_cells_depend_on_the_inertia_scale_only_and_are_never_nan():
    # c = 1.44, 1.44, .25, 2, 1, and the nominal plant and a pure length error with c = 2
    cells = np.array([[0.44, 0.0], [0.0, 0.2], [0.0, -0.5], [1.0, 0.0], [-0.75, 1.0], [0.0, 0.0],
                      [0.0, np.sqrt(2.0) - 1.0]])
    df = robustness_cells(DESIGNS, SHORT, cells)
    assert not df.isna().any().any() and len(df) == 14
    for name, g in df.groupby("controller"):
        g = g.reset_index(drop=True)
        for a, b in ((0, 1), (4, 5), (3, 6)):
            assert g.loc[a, "step_status"] == g.loc[b, "step_status"], (name, a, b)
            for col in ("fod", "ts_link1", "os_link2", "rms_link1", "max_link2"):
                assert g.loc[a, col] == pytest.approx(g.loc[b, col], rel=1e-9, abs=1e-12), (name, a, b, col)
        assert g.loc[0, "fod"] != g.loc[5, "fod"]
    mpc = df[df["controller"] == "TSO-MPC"].reset_index(drop=True)
    # the arm runs away at once; the step loop stops on a failed QP solve, the Fourier loop diverges
    assert mpc.loc[2, "step_status"] == "failed" and mpc.loc[2, "fourier_status"] == "diverged"
    assert np.isinf(mpc.loc[2, ["fod", "ts_link1", "os_link1", "ess_link2", "rms_link1"]].astype(float)).all()
    assert mpc.loc[0, "step_status"] == "settled" and np.isfinite(mpc.loc[0, "fod"])
    with pytest.raises(ValueError, match=r"cells must be a non-empty \(n, 2\) array"):
        robustness_cells(DESIGNS, SHORT, [0.1, 0.2])
    with pytest.raises(ValueError, match=r"controllers must be a non-empty sequence of names such as \['TSO-MPC'\]; got \[\]"):
        robustness_cells(DESIGNS, SHORT, cells, controllers=[])
    with pytest.raises(ValueError, match="controllers must be a non-empty sequence of names .* got 'TSO-MPC'"):
        robustness_cells(DESIGNS, SHORT, cells, controllers="TSO-MPC")
    with pytest.raises(ValueError, match="controllers must be a non-empty sequence of names .* got \\[1\\]"):
        robustness_cells(DESIGNS, SHORT, cells, controllers=[1])
    with pytest.raises(ValueError, match="controller names end in '-MPC' or '-CTC'; got 'MPC'"):
        robustness_cells(DESIGNS, SHORT, cells, controllers=["MPC"])


def test_single_parameter_cells_equal_the_one_dimensional_scan():
    errors = [-0.5, -0.2, 0.0, 0.5]
    scan = robustness_scan(DESIGNS, SHORT, errors=errors)
    cells = np.array([[0.0, e] for e in errors] + [[e, 0.0] for e in errors])
    df = robustness_cells(DESIGNS, SHORT, cells, controllers=["TSO-MPC"])
    assert (df["step_status"] == "diverged").tolist() == scan["diverged"].tolist()
    assert (df["step_status"] == "failed").tolist() == scan["failed"].tolist() and scan["failed"].any()
    np.testing.assert_array_equal(df["fod"], scan["fod"])
    live = ~(scan["diverged"] | scan["failed"]).to_numpy()
    for col in ("ts_link1", "ts_link2", "os_link1", "os_link2", "ess_link1", "ess_link2"):
        np.testing.assert_array_equal(df[col].to_numpy()[live], scan[col].fillna(np.inf).to_numpy()[live], err_msg=col)


def test_surfaces_and_matrix():
    s = surfaces(DESIGNS, SHORT, [-0.2, 0.2], [0.0, 0.3, 0.6], controllers=["TSO-CTC"])
    m = surface_matrix(s, "TSO-CTC", "fod")
    assert m.shape == (2, 3) and m.index.tolist() == [-20.0, 20.0] and m.columns.tolist() == [0.0, 30.0, 60.0]
    assert m.loc[20.0, 30.0] == s.loc[4, "fod"]
    with pytest.raises(ValueError, match="column must be a column of frame"):
        surface_matrix(s, "TSO-CTC", "nope")
    with pytest.raises(ValueError, match="frame holds no row for controller 'TSO-MPC'"):
        surface_matrix(s, "TSO-MPC", "fod")


def test_design_controller_checks_the_designs():
    assert design_controller(DESIGNS, "TSO-MPC", SHORT, 3).n_agents == 3
    with pytest.raises(ValueError, match="controller names end in '-MPC' or '-CTC'"):
        design_controller(DESIGNS, "TSO", SHORT)
    with pytest.raises(ValueError, match="designs hold no row for 'XX-MPC'"):
        design_controller(DESIGNS, "XX-MPC", SHORT)
    with pytest.raises(ValueError, match=r"designs lack the parameter columns \['kp1'"):
        design_controller(DESIGNS.drop(columns="kp1"), "TSO-CTC", SHORT)
    bad = DESIGNS.copy()
    bad.loc[bad["controller"] == "TSO-CTC", "kd1"] = np.nan
    with pytest.raises(ValueError, match="the TSO-CTC row of designs holds a non-finite parameter"):
        design_controller(bad, "TSO-CTC", SHORT)


def test_noise_study_zero_level_is_the_nominal_loop():
    p = SHORT.replace(duration=3.0)
    df = noise_study(DESIGNS, p, [0.0, 1e-3], replicates=2, rate_ratio=10.0, window=1.0)
    assert len(df) == 8 and not df.isna().any().any()
    nominal = robustness_cells(DESIGNS, p, [[0.0, 0.0]])
    for name in ("TSO-MPC", "TSO-CTC"):
        g = df[df["controller"] == name]
        assert (g.loc[g["sigma"] == 0, "fod"] == nominal.loc[nominal["controller"] == name, "fod"].item()).all()
        assert (g.loc[g["sigma"] > 0, "rms_link1"] > g.loc[g["sigma"] == 0, "rms_link1"].max()).all()
    assert df["sigma_rate"].max() == pytest.approx(1e-2)
    fo = noise_study(DESIGNS, SHORT, [1e-3], replicates=1, reference="fourier", controllers=["TSO-CTC"])
    assert fo["status"].tolist() == ["tracking"] and np.isinf(fo["fod"]).all()
    with pytest.raises(ValueError, match="sigmas must be a non-empty 1-D array of numbers >= 0"):
        noise_study(DESIGNS, SHORT, [-1.0])
    with pytest.raises(ValueError, match="reference must be 'step' or 'fourier'"):
        noise_study(DESIGNS, SHORT, [0.0], reference="ramp")
    with pytest.raises(ValueError, match="window must be at most the run's duration 1.5"):
        noise_study(DESIGNS, SHORT, [0.0], window=2.0)
    with pytest.raises(ValueError, match="rate_ratio must be a finite number >= 0"):
        noise_study(DESIGNS, SHORT, [0.0], rate_ratio=-1.0)
    with pytest.raises(ValueError, match="window must be at least one sample Ts = 0.01 s; got 0.005"):
        noise_study(DESIGNS, SHORT, [0.0], window=0.005)
    with pytest.raises(ValueError, match="rates must be 'white' or 'differenced'; got 'tacho'"):
        noise_study(DESIGNS, SHORT, [0.0], rates="tacho")
    with pytest.raises(ValueError, match="rate_ratio must be 0 with rates='differenced'"):
        noise_study(DESIGNS, SHORT, [0.0], rates="differenced", rate_ratio=1.0)
    with pytest.raises(ValueError, match="controllers must be a non-empty sequence of names"):
        noise_study(DESIGNS, SHORT, [0.0], controllers="TSO-CTC")


def test_noise_study_differenced_rates():
    df = noise_study(DESIGNS, SHORT, [0.0, 1e-3], rates="differenced", replicates=2, window=SHORT.Ts,
                     controllers=["TSO-CTC"])
    assert len(df) == 4 and not df.isna().any().any()
    np.testing.assert_allclose(df["sigma_rate"], np.sqrt(2.0) * df["sigma"] / SHORT.Ts)
    white = noise_study(DESIGNS, SHORT, [0.0, 1e-3], rate_ratio=np.sqrt(2.0) / SHORT.Ts, replicates=2, window=1.0,
                        controllers=["TSO-CTC"])
    np.testing.assert_array_equal(df.loc[df["sigma"] == 0, "fod"], white.loc[white["sigma"] == 0, "fod"])
    assert not np.array_equal(df.loc[df["sigma"] > 0, "fod"], white.loc[white["sigma"] > 0, "fod"])
    # the same run by hand, through the reference loop with the noise model
    ctrl = design_controller(DESIGNS, "TSO-CTC", SHORT, 4)
    resp = simulate(ctrl, SHORT.plant(), step(), SHORT.duration,
                    noise=DifferencedNoise(np.repeat([0.0, 1e-3], 2)[:, None] * [1.0, 1.0], Ts=SHORT.Ts, seed=0))
    u_last = np.sqrt((resp.u[:, -1:] ** 2).mean(axis=1))
    np.testing.assert_array_equal(df[["u_rms_link1", "u_rms_link2"]].to_numpy(), u_last)


def test_disturbance_study_offsets():
    p = SHORT.replace(duration=4.0)
    df = disturbance_study(DESIGNS, p, [0.0, 0.01, 0.05], at=0.5, window=0.5)
    assert not df.isna().any().any()
    assert (df.loc[df["load_link1"] == 0, ["peak_dev_link1", "offset_link2"]] == 0.0).all().all()
    # the CTC's offset at rest: D(q) kp e + d = 0 at the settled angles q = q_r - e
    ctc = df[(df["controller"] == "TSO-CTC") & (df["load_link1"] == 0.01)].iloc[0]
    kp = DESIGNS.loc[DESIGNS["controller"] == "TSO-CTC", ["kp1", "kp2"]].to_numpy(float)[0]
    offset = np.array([ctc["offset_link1"], ctc["offset_link2"]])
    e = -np.linalg.solve(TwoLinkArm().inertia(1.0 - offset), [0.01, 0.01]) / kp
    np.testing.assert_allclose(offset, e, rtol=1e-6)
    mpc = df[(df["controller"] == "TSO-MPC") & (df["load_link1"] == 0.01)].iloc[0]
    assert abs(mpc["offset_link2"]) < abs(ctc["offset_link2"])
    with pytest.raises(ValueError, match=r"amplitudes must be \(n,\) or \(n, 2\) torques"):
        disturbance_study(DESIGNS, p, np.zeros((2, 3)))
    with pytest.raises(ValueError, match="at must be before the end of the run, 4.0 s"):
        disturbance_study(DESIGNS, p, [0.1], at=4.0)
    with pytest.raises(ValueError, match="window must be at least one sample Ts = 0.01 s; got 0.001"):
        disturbance_study(DESIGNS, p, [0.1], window=0.001)
    with pytest.raises(ValueError, match="controllers must be a non-empty sequence of names"):
        disturbance_study(DESIGNS, p, [0.1], controllers=[])


def test_closed_loop_routes_noisy_mpc_runs_through_the_reference_loop():
    ctrl = design_controller(DESIGNS, "TSO-MPC", SHORT, 2)
    quiet = closed_loop(ctrl, SHORT.plant(), step(), 0.3)
    for noise in (MeasurementNoise(1e-3, seed=0), DifferencedNoise(1e-3, Ts=SHORT.Ts, seed=0)):
        a = closed_loop(ctrl, SHORT.plant(), step(), 0.3, noise=noise)
        b = simulate(ctrl, SHORT.plant(), step(), 0.3, noise=noise)
        np.testing.assert_array_equal(a.x, b.x)
        np.testing.assert_array_equal(a.u, b.u)
        assert np.abs(a.x - quiet.x).max() > 1e-6 and np.abs(a.u - quiet.u).max() > 1e-3
    silent = closed_loop(ctrl, SHORT.plant(), step(), 0.3, noise=MeasurementNoise(0.0, seed=0))
    np.testing.assert_array_equal(silent.x, quiet.x)
