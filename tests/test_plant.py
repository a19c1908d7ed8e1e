"""Tests of tsompc.plant: accuracy of the zero-order-hold integration, batching, guards."""

import numpy as np
import pytest
from hypothesis import given, settings, strategies as st
from scipy.integrate import solve_ivp

from tsompc import Plant, TwoLinkArm

ARM = TwoLinkArm()


def reference_step(arm, x, u, Ts=0.01):
    """One held-torque sample integrated by SciPy's DOP853 at tight tolerances."""
    sol = solve_ivp(lambda t, z: arm.forward_dynamics(z, u), (0.0, Ts), x, method="DOP853",
                    rtol=1e-13, atol=1e-13)
    return sol.y[:, -1]


@pytest.mark.parametrize("umax, vmax, tol", [(500.0, 300.0, 1e-6), (500.0, 20.0, 3e-7), (50.0, 5.0, 3e-8)])
def test_one_sample_matches_dop853(umax, vmax, tol):
    rng = np.random.default_rng(7)
    plant = Plant(ARM)
    worst = 0.0
    for _ in range(60):
        x = np.r_[rng.uniform(-np.pi, np.pi, 2), rng.uniform(-vmax, vmax, 2)]
        u = rng.uniform(-umax, umax, 2)
        worst = max(worst, np.max(np.abs(plant.step(x, u) - reference_step(ARM, x, u))))
    assert worst < tol, f"largest one-sample error {worst:.2e} exceeds {tol:.0e}"


@settings(max_examples=15, deadline=None)
@given(st.lists(st.floats(-3.0, 3.0), min_size=4, max_size=4))
def test_kinetic_energy_conserved_without_torque(x0):
    x = np.array(x0)
    e0 = ARM.kinetic_energy(x)
    plant = Plant(ARM)
    xs = x[None, :].copy()
    out = np.empty_like(xs)
    for _ in range(1000):                           # 10 s
        plant.step_into(xs, np.zeros((1, 2)), out)
        xs, out = out, xs
    drift = abs(ARM.kinetic_energy(xs[0]) - e0)
    assert drift <= 1e-8 * max(e0, 1e-3), f"energy drift {drift:.2e} over 10 s (E0 = {e0:.3e})"


def test_batch_equals_one_at_a_time_and_per_arm_parameters():
    rng = np.random.default_rng(3)
    X = np.c_[rng.uniform(-1, 1, (5, 2)), rng.uniform(-5, 5, (5, 2))]
    U = rng.uniform(-100, 100, (5, 2))
    arms = [ARM.perturbed(length_error=e, mass_error=-e) for e in np.linspace(-0.5, 0.5, 5)]
    batch = Plant(arms).step(X, U)
    for i, arm in enumerate(arms):
        np.testing.assert_allclose(batch[i], Plant(arm).step(X[i], U[i]), rtol=0, atol=1e-12)
    # a different arm gives a different answer (the per-row parameters are really used)
    assert np.max(np.abs(batch[0] - Plant(ARM).step(X[0], U[0]))) > 1e-6


def test_runaway_integration_is_reported_as_nan_not_a_hang():
    plant = Plant(ARM, max_substeps=3)
    out = plant.step([0.0, 0.0, 0.0, 0.0], [500.0, -500.0])
    assert np.all(np.isnan(out))


def test_step_size_memory_is_reset():
    plant = Plant(ARM)
    x = np.array([[0.1, 0.2, 0.0, 0.0]])
    out1, out2 = np.empty_like(x), np.empty_like(x)
    plant.step_into(x, np.ones((1, 2)), out1)
    plant.reset()
    plant.step_into(x, np.ones((1, 2)), out2)
    np.testing.assert_array_equal(out1, out2)


@pytest.mark.parametrize("kwargs, match", [
    ({"Ts": 0.0}, "Ts must be a finite number > 0"),
    ({"Ts": True}, "Ts must be a finite number > 0; got True"),
    ({"Ts": 1e-200}, r"Ts must be a finite number in \[1e-06, 10\] s; got 1e-200"),
    ({"Ts": 1e3}, r"Ts must be a finite number in \[1e-06, 10\] s; got 1000"),
    ({"rtol": -1.0}, "rtol must be a finite number > 0"),
    ({"max_substeps": 0}, "max_substeps must be an integer >= 1"),
    ({"arm": []}, "arm must be a TwoLinkArm"),
])
def test_bad_parameters(kwargs, match):
    with pytest.raises(ValueError, match=match):
        Plant(**kwargs)


def test_bad_states_and_shapes():
    plant = Plant([ARM, ARM])
    with pytest.raises(ValueError, match="x must be finite"):
        plant.step([np.nan, 0, 0, 0], [0, 0])
    with pytest.raises(ValueError, match="holds 2 arms; got 3 states"):
        plant.step(np.zeros((3, 4)), np.zeros((3, 2)))
    with pytest.raises(ValueError, match="u has the wrong shape"):
        Plant(ARM).step(np.zeros(4), np.zeros(3))


def test_euler_integrator_is_one_forward_euler_step():
    x = np.array([0.2, -0.4, 1.5, -2.0])
    u = np.array([3.0, -1.0])
    euler = Plant(ARM, integrator="euler")
    np.testing.assert_allclose(euler.step(x, u), x + 0.01 * ARM.forward_dynamics(x, u), rtol=1e-14)
    out = np.empty((1, 4))
    euler.step_into(x[None], u[None], out)
    np.testing.assert_allclose(out[0], euler.step(x, u), rtol=1e-15)
    # it is first order: far from the accurate sample at the torque bound
    big = np.array([500.0, -500.0])
    assert np.abs(euler.step(x, big) - Plant(ARM).step(x, big)).max() > 0.1
    with pytest.raises(ValueError, match="integrator must be one of"):
        Plant(ARM, integrator="rk4")


def test_mismatched_torque_rows_are_named():
    with pytest.raises(ValueError, match="u must hold one torque row or one per state; got 2 rows for 3 states"):
        Plant(ARM).step(np.zeros((3, 4)), np.zeros((2, 2)))


@pytest.mark.parametrize("u", [[1e300, 0.0], [0.0, -2e9], [[0.0, 0.0], [1e10, 0.0]]])
def test_torques_beyond_the_limit_are_refused_not_integrated_to_nan(u):
    x = np.zeros((np.shape(u)[0], 4)) if np.ndim(u) == 2 else np.zeros(4)
    with pytest.raises(ValueError, match=r"u must lie in \[-1e\+09, 1e\+09\] N m \(TORQUE_LIMIT\)"):
        Plant().step(x, u)
    assert np.all(np.isfinite(Plant().step(np.zeros(4), [1e6, -1e6])))   # a large torque inside it integrates
