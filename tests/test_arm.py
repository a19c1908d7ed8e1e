"""Tests of tsompc.arm: Eq 11 against an independent Lagrangian derivation, and its structure."""

import numpy as np
import pytest
import sympy as sp
from hypothesis import given, settings, strategies as st

from tsompc import TwoLinkArm

angles = st.floats(-10.0, 10.0)
rates = st.floats(-50.0, 50.0)
positive = st.floats(0.05, 5.0)
arms = st.builds(TwoLinkArm, positive, positive, positive, positive)


@pytest.fixture(scope="module")
def lagrangian_model():
    """D(q) and C(q, qd) from the Lagrangian of two point masses on massless links.

    C is built from the Christoffel symbols of the first kind, the factorisation
    for which D' - 2C is skew-symmetric.
    """
    q1, q2, qd1, qd2, l1, l2, m1, m2 = sp.symbols("q1 q2 qd1 qd2 l1 l2 m1 m2", real=True)
    q, qd = [q1, q2], [qd1, qd2]
    p1 = sp.Matrix([l1 * sp.cos(q1), l1 * sp.sin(q1)])
    p2 = p1 + sp.Matrix([l2 * sp.cos(q1 + q2), l2 * sp.sin(q1 + q2)])
    v1 = p1.jacobian(q) * sp.Matrix(qd)
    v2 = p2.jacobian(q) * sp.Matrix(qd)
    T = sp.Rational(1, 2) * (m1 * v1.dot(v1) + m2 * v2.dot(v2))
    D = sp.simplify(sp.hessian(T, qd))
    C = sp.zeros(2, 2)
    for k in range(2):
        for j in range(2):
            C[k, j] = sp.simplify(sum(
                sp.Rational(1, 2) * (sp.diff(D[k, j], q[i]) + sp.diff(D[k, i], q[j]) - sp.diff(D[i, j], q[k])) * qd[i]
                for i in range(2)))
    args = (q1, q2, qd1, qd2, l1, l2, m1, m2)
    return sp.lambdify(args, D, "numpy"), sp.lambdify(args, C, "numpy"), sp.lambdify(args, T, "numpy")


@settings(max_examples=60, deadline=None)
@given(arms, angles, angles, rates, rates)
def test_matches_lagrangian_derivation(lagrangian_model, arm, q1, q2, qd1, qd2):
    Dfun, Cfun, Tfun = lagrangian_model
    args = (q1, q2, qd1, qd2, arm.l1, arm.l2, arm.m1, arm.m2)
    scale = arm.m2 * arm.l2**2 + (arm.m1 + arm.m2) * arm.l1**2
    np.testing.assert_allclose(arm.inertia([q1, q2]), Dfun(*args), rtol=0, atol=1e-12 * scale)
    np.testing.assert_allclose(arm.coriolis([q1, q2], [qd1, qd2]), np.array(Cfun(*args), dtype=float),
                               rtol=0, atol=1e-12 * scale * (1 + abs(qd1) + abs(qd2)))
    np.testing.assert_allclose(arm.kinetic_energy([q1, q2, qd1, qd2]), Tfun(*args), rtol=1e-10, atol=1e-12)


@settings(max_examples=200, deadline=None)
@given(arms, angles, angles)
def test_inertia_symmetric_positive_definite(arm, q1, q2):
    D = arm.inertia([q1, q2])
    assert D[0, 1] == D[1, 0]
    # det D = m2 l1^2 l2^2 (m1 + m2 sin^2 q2) > 0: compare with the closed form, then the eigenvalues
    det = arm.m2 * arm.l1**2 * arm.l2**2 * (arm.m1 + arm.m2 * np.sin(q2) ** 2)
    np.testing.assert_allclose(np.linalg.det(D), det, rtol=1e-9)
    assert np.all(np.linalg.eigvalsh(D) > 0)


@settings(max_examples=200, deadline=None)
@given(arms, angles, angles, rates, rates)
def test_Ddot_minus_2C_is_skew_symmetric(arm, q1, q2, qd1, qd2):
    # D depends on q2 only, through cos q2: dD/dt = -m2 l1 l2 sin(q2) qd2 [[2, 1], [1, 0]]
    Ddot = -arm.m2 * arm.l1 * arm.l2 * np.sin(q2) * qd2 * np.array([[2.0, 1.0], [1.0, 0.0]])
    N = Ddot - 2 * arm.coriolis([q1, q2], [qd1, qd2])
    scale = arm.m2 * arm.l1 * arm.l2 * (1 + abs(qd1) + abs(qd2))
    np.testing.assert_allclose(N + N.T, 0.0, atol=1e-13 * scale)
    # N itself is not zero: its off-diagonal term is m2 l1 l2 sin(q2) (2 qd1 + qd2)
    np.testing.assert_allclose(N[0, 1], arm.m2 * arm.l1 * arm.l2 * np.sin(q2) * (2 * qd1 + qd2), rtol=1e-12,
                               atol=1e-13 * scale)


def test_forward_dynamics_solves_eq1():
    arm = TwoLinkArm()
    rng = np.random.default_rng(0)
    X = rng.normal(size=(50, 4))
    U = rng.normal(size=(50, 2)) * 10
    xdot = arm.forward_dynamics(X, U)
    np.testing.assert_array_equal(xdot[:, :2], X[:, 2:])
    lhs = np.einsum("nij,nj->ni", arm.inertia(X[:, :2]), xdot[:, 2:]) + \
        np.einsum("nij,nj->ni", arm.coriolis(X[:, :2], X[:, 2:]), X[:, 2:])
    np.testing.assert_allclose(lhs, U, rtol=1e-10, atol=1e-10)
    # broadcasting one torque over many states, and leading batch axes
    assert arm.forward_dynamics(X.reshape(5, 10, 4), [1.0, 2.0]).shape == (5, 10, 4)


def test_paper_values_and_perturbation():
    arm = TwoLinkArm()
    assert (arm.l1, arm.l2, arm.m1, arm.m2) == (0.8, 0.4, 0.1, 0.1)
    np.testing.assert_allclose(arm.inertia([0.0, 0.0]), [[0.208, 0.048], [0.048, 0.016]], atol=1e-15)
    long_heavy = arm.perturbed(length_error=0.5, mass_error=0.5)
    np.testing.assert_allclose(long_heavy.params, [1.2, 0.6, 0.15, 0.15])
    with pytest.raises(ValueError, match=r"length_error must be a finite number in \(-1, inf\)"):
        arm.perturbed(length_error=-1.0)


@pytest.mark.parametrize("name", ["length_error", "mass_error"])
@pytest.mark.parametrize("value", ["x", None, np.nan, np.inf, True, -1.5])
def test_bad_perturbations_name_the_error(name, value):
    with pytest.raises(ValueError, match=rf"{name} must be a finite number in \(-1, inf\); got"):
        TwoLinkArm().perturbed(**{name: value})


def test_a_perturbation_out_of_the_physical_range_names_the_error_and_the_parameter():
    with pytest.raises(ValueError, match=r"mass_error = -0.999 makes m1 = 0.0001 kg, outside its range \[0.001, 100\]"):
        TwoLinkArm().perturbed(mass_error=-0.999)
    with pytest.raises(ValueError, match=r"length_error = 1000.0 makes l1 = 800.8 m, outside its range \[0.01, 100\] m"):
        TwoLinkArm().perturbed(length_error=1000.0)


def test_joint_positions():
    arm = TwoLinkArm()
    pts = arm.joint_positions([np.pi / 2, -np.pi / 2])
    np.testing.assert_allclose(pts, [[0, 0], [0, 0.8], [0.4, 0.8]], atol=1e-12)


@pytest.mark.parametrize("name", ["l1", "l2", "m1", "m2"])
@pytest.mark.parametrize("value", [0.0, -1.0, np.nan, np.inf, "a", True, np.True_, 1e-200, 1e200, None])
def test_bad_parameters_name_the_parameter_and_its_range(name, value):
    rng = r"\[0.01, 100\] m" if name[0] == "l" else r"\[0.001, 100\] kg"
    with pytest.raises(ValueError, match=rf"{name} must be a finite number in {rng}; got"):
        TwoLinkArm(**{name: value})


@pytest.mark.parametrize("params", [(0.01, 100.0, 0.001, 100.0), (100.0, 0.01, 100.0, 0.001), (0.01, 0.01, 0.001, 0.001),
                                    (100.0, 100.0, 100.0, 100.0)])
def test_the_range_ends_give_finite_accurate_dynamics(params):
    """At the corners of LENGTH_RANGE x MASS_RANGE Eq 1 stays finite and D^-1 accurate (no cancelled zero)."""
    arm = TwoLinkArm(*params)
    for q2 in (0.0, 1e-3, 1.0):
        x = np.array([0.0, q2, 0.5, -0.5])
        u = np.array([3.0, -2.0])
        qdd = arm.forward_dynamics(x, u)[2:]
        D, C = arm.inertia(x[:2]), arm.coriolis(x[:2], x[2:])
        assert np.all(np.isfinite(qdd))
        np.testing.assert_allclose(D @ qdd + C @ x[2:], u, rtol=1e-3, atol=1e-9 * np.abs(D).max() * np.abs(qdd).max())


def test_bad_states():
    arm = TwoLinkArm()
    with pytest.raises(ValueError, match="q has the wrong shape"):
        arm.inertia([0.0, 0.0, 0.0])
    with pytest.raises(ValueError, match="qd must be finite"):
        arm.coriolis([0.0, 0.0], [np.nan, 0.0])
    with pytest.raises(ValueError, match="u has the wrong shape"):
        arm.forward_dynamics(np.zeros(4), np.zeros(4))


def test_forward_dynamics_refuses_torques_beyond_the_limit():
    with pytest.raises(ValueError, match=r"u must lie in \[-1e\+09, 1e\+09\] N m"):
        TwoLinkArm().forward_dynamics(np.zeros(4), [1e300, 1e300])
    assert np.all(np.isfinite(TwoLinkArm().forward_dynamics(np.zeros(4), [1e9, 1e9])))
