"""Tests of tsompc.trajectories: the unit step and the Fourier series of Eq 12."""

import numpy as np
import pytest

from tsompc import PAPER_FOURIER, fourier, step


def test_step_is_constant_with_zero_derivatives():
    R, Acc = step().sample(0.01, 5)
    np.testing.assert_array_equal(R, [[1, 1, 0, 0]] * 5)
    np.testing.assert_array_equal(Acc, 0.0)
    np.testing.assert_array_equal(step((0.5, -0.2)).sample(0.01, 1)[0], [[0.5, -0.2, 0, 0]])


def test_fourier_matches_eq12_and_its_derivatives():
    ref = fourier(**PAPER_FOURIER)
    t = np.linspace(0, 4 * np.pi, 2001)
    q, qd, qdd = ref(t)
    a, b = np.array(PAPER_FOURIER["a"]), np.array(PAPER_FOURIER["b"])
    l = np.arange(1, 6)
    q1 = sum(a[0, i] * np.cos(0.5 * l[i] * t) + b[0, i] * np.sin(0.5 * l[i] * t) for i in range(5)) + 0.168
    np.testing.assert_allclose(q[:, 0], q1, atol=1e-14)
    # derivatives against central differences, and periodicity 4 pi (wf = 0.5)
    h = 1e-5
    np.testing.assert_allclose(qd, (ref(t + h)[0] - ref(t - h)[0]) / (2 * h), atol=1e-8)
    np.testing.assert_allclose(qdd, (ref(t + h)[1] - ref(t - h)[1]) / (2 * h), atol=1e-8)
    np.testing.assert_allclose(ref(t + 4 * np.pi)[0], q, atol=1e-12)
    # at t = 0 the reference is q0 + sum(a): not the zero initial state of §4.3
    np.testing.assert_allclose(q[0], np.array(PAPER_FOURIER["q0"]) + a.sum(axis=1), atol=1e-14)


def test_sample_shapes():
    R, Acc = fourier(**PAPER_FOURIER).sample(0.01, 11)
    assert R.shape == (11, 4) and Acc.shape == (11, 2)
    assert R.flags.c_contiguous


@pytest.mark.parametrize("kwargs, match", [
    (dict(a=np.zeros((2, 3)), b=np.zeros((2, 2)), q0=[0, 0]), "a and b must both have shape"),
    (dict(a=np.zeros((3, 2)), b=np.zeros((3, 2)), q0=[0, 0]), "q0 must have shape \\(3,\\)"),
    (dict(a=np.zeros((2, 0)), b=np.zeros((2, 0)), q0=[0, 0]), "a and b must both have shape"),
    (dict(a=np.zeros((2, 2)), b=np.zeros((2, 2)), q0=[0, 0, 0]), "q0 must have shape"),
    (dict(a=np.zeros((2, 2)), b=np.zeros((2, 2)), q0=[0, 0], wf=0.0), "wf must be a finite number > 0"),
    (dict(a=np.full((2, 2), np.nan), b=np.zeros((2, 2)), q0=[0, 0]), "a must be finite"),
])
def test_fourier_bad_input(kwargs, match):
    with pytest.raises(ValueError, match=match):
        fourier(**kwargs)


def test_step_and_sample_bad_input():
    with pytest.raises(ValueError, match="amplitude has the wrong shape"):
        step((1.0, 1.0, 1.0))
    with pytest.raises(ValueError, match="n must be an integer >= 1"):
        step().sample(0.01, 0)
    with pytest.raises(ValueError, match="Ts must be a finite number > 0"):
        step().sample(np.nan, 3)
