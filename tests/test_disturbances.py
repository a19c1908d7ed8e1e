"""Tests of tsompc.disturbances: measurement noise and step torques."""

import numpy as np
import pytest

from tsompc.disturbances import DifferencedNoise, MeasurementNoise, StepTorque


def test_noise_is_seeded_and_restarts_on_reset():
    noise = MeasurementNoise([1e-3, 2e-3, 0.1, 0.2], seed=3)
    a = np.stack([noise.sample(k, 2) for k in range(5)])
    noise.reset()
    b = np.stack([noise.sample(k, 2) for k in range(5)])
    np.testing.assert_array_equal(a, b)
    np.testing.assert_array_equal(a, noise.realization(5, n_loops=2))
    assert not np.array_equal(a, MeasurementNoise([1e-3, 2e-3, 0.1, 0.2], seed=4).realization(5, 2))
    std = np.random.default_rng(3).standard_normal((5, 2, 4)) * [1e-3, 2e-3, 0.1, 0.2]
    np.testing.assert_array_equal(a, std)


def test_noise_statistics():
    sigma = np.array([1e-3, 1e-3, 5e-2, 5e-2])
    n = MeasurementNoise(sigma, seed=0).realization(4000, n_loops=5).reshape(-1, 4)
    np.testing.assert_allclose(n.std(axis=0), sigma, rtol=0.02)
    assert np.all(np.abs(n.mean(axis=0)) < 4 * sigma / np.sqrt(n.shape[0]))
    corr = np.corrcoef(n.T)
    assert np.abs(corr - np.eye(4)).max() < 0.02


def test_per_loop_sigma_and_exact_zero():
    S = np.array([[0.0] * 4, [1e-2] * 4, [2e-2] * 4])
    n = MeasurementNoise(S, seed=1).realization(10, n_loops=3)
    np.testing.assert_array_equal(n[:, 0], 0.0)
    np.testing.assert_array_equal(MeasurementNoise(2 * S, seed=1).realization(10, n_loops=3), 2 * n)
    assert np.abs(np.corrcoef(n[:, 1, 0], n[:, 2, 0])[0, 1]) < 0.9
    assert MeasurementNoise(0.5, seed=1).sigma.tolist() == [[0.5] * 4]
    with pytest.raises(ValueError, match="sigma holds 3 rows but the loop has 2 closed loops"):
        MeasurementNoise(S, seed=1).sample(0, 2)


def test_noise_arguments_are_checked():
    with pytest.raises(ValueError, match="sigma must be >= 0 for every component"):
        MeasurementNoise([-1.0, 0, 0, 0], seed=0)
    with pytest.raises(ValueError, match=r"sigma must be a scalar, \(4,\) or \(P, 4\)"):
        MeasurementNoise([1.0, 2.0], seed=0)
    with pytest.raises(ValueError, match="sigma must be finite"):
        MeasurementNoise(np.nan, seed=0)
    with pytest.raises(ValueError, match="seed must be an integer >= 0 or a numpy SeedSequence"):
        MeasurementNoise(1.0, seed=None)
    with pytest.raises(ValueError, match="seed must be an integer >= 0"):
        MeasurementNoise(1.0, seed=-2)
    with pytest.raises(ValueError, match="n_samples must be an integer >= 1"):
        MeasurementNoise(1.0, seed=0).realization(0)
    assert "seed=5" in repr(MeasurementNoise(1.0, seed=5))
    MeasurementNoise(1.0, seed=np.random.SeedSequence(5)).sample(0, 1)


def test_step_torque_switches_at_the_sample_of_its_onset():
    load = StepTorque([0.5, -0.25], at=1.0)
    Ts = 0.01
    on = [bool(np.any(load.torque(k, k * Ts, 1))) for k in range(98, 103)]
    assert on == [False, False, True, True, True]
    np.testing.assert_array_equal(load.torque(100, 1.0, 3), [[0.5, -0.25]] * 3)
    np.testing.assert_array_equal(StepTorque(2.0).torque(0, 0.0, 1), [[2.0, 2.0]])
    per_loop = StepTorque([[1.0, 0.0], [0.0, 2.0]], at=0.0)
    np.testing.assert_array_equal(per_loop.torque(0, 0.0, 2), [[1.0, 0.0], [0.0, 2.0]])
    with pytest.raises(ValueError, match="amplitude holds 2 rows but the loop has 3 closed loops"):
        per_loop.torque(0, 0.0, 3)
    assert "at=1.0" in repr(load)


def test_step_torque_arguments_are_checked():
    with pytest.raises(ValueError, match="at must be a finite number >= 0"):
        StepTorque(1.0, at=-1.0)
    with pytest.raises(ValueError, match=r"amplitude must be a scalar, \(2,\) or \(P, 2\)"):
        StepTorque([1.0, 2.0, 3.0])
    with pytest.raises(ValueError, match="amplitude must be finite"):
        StepTorque([np.inf, 0.0])
    with pytest.raises(ValueError, match=r"amplitude must be a scalar, \(2,\) or \(P, 2\) of torques in N m; got 'a'"):
        StepTorque("a")
    with pytest.raises(ValueError, match=r"amplitude must be a scalar, \(2,\) or \(P, 2\) .* got \['a', 1.0\]"):
        StepTorque(["a", 1.0])
    with pytest.raises(ValueError, match="at must be a finite number >= 0; got 'x'"):
        StepTorque(1.0, at="x")
    with pytest.raises(ValueError, match=r"sigma must be a scalar, \(4,\) or \(P, 4\) .* got 'big'"):
        MeasurementNoise("big", seed=0)


def test_differenced_noise_is_the_difference_of_the_angle_noise():
    Ts = 0.01
    noise = DifferencedNoise([1e-3, 2e-3], Ts=Ts, seed=4)
    n = noise.realization(6, n_loops=3)
    z = np.random.default_rng(4).standard_normal((7, 3, 2)) * [1e-3, 2e-3]      # n(-1), n(0), ..., n(5)
    np.testing.assert_array_equal(n[:, :, :2], z[1:])
    np.testing.assert_allclose(n[:, :, 2:], (z[1:] - z[:-1]) / Ts, rtol=1e-12)
    noise.reset()
    np.testing.assert_array_equal(np.stack([noise.sample(k, 3) for k in range(6)]), n)
    assert not np.array_equal(DifferencedNoise([1e-3, 2e-3], Ts=Ts, seed=5).realization(6, 3), n)
    np.testing.assert_array_equal(DifferencedNoise([2e-3, 4e-3], Ts=Ts, seed=4).realization(6, 3), 2 * n)


def test_differenced_noise_statistics():
    sigma, Ts = 1e-3, 0.01
    n = DifferencedNoise(sigma, Ts=Ts, seed=0).realization(4000, n_loops=5)
    flat = n.reshape(-1, 4)
    np.testing.assert_allclose(flat.std(axis=0), [sigma, sigma, np.sqrt(2) * sigma / Ts, np.sqrt(2) * sigma / Ts],
                               rtol=0.02)
    corr = np.corrcoef(flat.T)
    np.testing.assert_allclose([corr[0, 2], corr[1, 3]], 1 / np.sqrt(2), atol=0.02)
    assert abs(corr[0, 1]) < 0.02 and abs(corr[2, 3]) < 0.02
    lag1 = np.mean([np.corrcoef(n[1:, p, 2], n[:-1, p, 2])[0, 1] for p in range(5)])
    assert abs(lag1 + 0.5) < 0.03                                   # white noise would give 0
    # no power at zero frequency: the summed rate noise stays bounded instead of growing like sqrt(K)
    assert np.abs(n[:, :, 2:].sum(axis=0) * Ts).max() < 10 * sigma


def test_differenced_noise_per_loop_zero_and_state_checks():
    S = np.array([[0.0, 0.0], [1e-2, 1e-2]])
    noise = DifferencedNoise(S, Ts=0.01, seed=1)
    np.testing.assert_array_equal(noise.realization(5, n_loops=2)[:, 0], 0.0)
    noise.reset()
    noise.sample(0, 2)
    with pytest.raises(ValueError, match="k must be the next sample since reset\\(\\), 1; got 3"):
        noise.sample(3, 2)
    with pytest.raises(ValueError, match="sigma holds 2 rows but the loop has 3 closed loops"):
        noise.sample(1, 3)
    one = DifferencedNoise(1e-3, Ts=0.01, seed=1)
    one.sample(0, 2)
    with pytest.raises(ValueError, match="n_loops must stay 2 until reset\\(\\); got 3"):
        one.sample(1, 3)
    one.reset()
    assert one.sample(0, 3).shape == (3, 4)
    with pytest.raises(ValueError, match="sigma must be >= 0 for every joint"):
        DifferencedNoise([-1.0, 0.0], Ts=0.01, seed=0)
    with pytest.raises(ValueError, match=r"sigma must be a scalar, \(2,\) or \(P, 2\)"):
        DifferencedNoise([1.0, 2.0, 3.0, 4.0], Ts=0.01, seed=0)
    with pytest.raises(ValueError, match="Ts must be a finite number > 0; got 0"):
        DifferencedNoise(1e-3, Ts=0, seed=0)
    with pytest.raises(ValueError, match="seed must be an integer >= 0 or a numpy SeedSequence"):
        DifferencedNoise(1e-3, Ts=0.01, seed=1.5)
    assert "Ts=0.01" in repr(one) and "seed=1" in repr(one)
