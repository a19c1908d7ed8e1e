"""Tests of tsompc.ctc: the computed-torque law, its error dynamics with a perfect
model, populations of designs, divergence, and the readings of Table 1's gains."""

import math

import numpy as np
import pytest

from tsompc import Plant, TwoLinkArm, simulate, step
from tsompc.ctc import PAPER_TABLE1_CTC, ComputedTorque, error_law, table1_gains
from tsompc.metrics import fod, step_metrics

ARM = TwoLinkArm()
KP, KD = 50.0, 11.0          # the swapped reading of Table 1: damping 0.78, wn 7.07 rad/s


def closed_form_error(t, kp, kd):
    """e'' + kd e' + kp e = 0, e(0) = 1, e'(0) = 0, underdamped."""
    wn = math.sqrt(kp)
    z = kd / (2.0 * wn)
    r = math.sqrt(1.0 - z * z)
    return np.exp(-z * wn * t) * (np.cos(wn * r * t) + z / r * np.sin(wn * r * t))


# --------------------------------------------------------------------------------------
# the law
# --------------------------------------------------------------------------------------

@pytest.mark.parametrize("model", [ARM, ARM.perturbed(0.3, -0.4)])
def test_torque_is_the_computed_torque_law(model):
    rng = np.random.default_rng(3)
    P = 7
    kp, kd = rng.uniform(0.0, 80.0, (P, 2)), rng.uniform(0.0, 30.0, (P, 2))
    x = rng.uniform(-3.0, 3.0, (P, 4))
    r = rng.uniform(-2.0, 2.0, (1, 4))
    a = rng.uniform(-5.0, 5.0, 2)
    u = ComputedTorque(model, kp, kd).control(x, r, a)
    q, qd = x[:, :2], x[:, 2:]
    v = a + kd * (r[0, 2:] - qd) + kp * (r[0, :2] - q)
    D, C = model.inertia(q), model.coriolis(q, qd)
    expected = np.einsum("pij,pj->pi", D, v) + np.einsum("pij,pj->pi", C, qd)
    np.testing.assert_allclose(u, expected, rtol=1e-13, atol=1e-12)


def test_single_design_and_shared_gains():
    one = ComputedTorque(ARM, [KP, KP], [KD, KD])
    assert one.n_agents == 1 and one.kp.shape == (1, 2) and one.preview == 0
    pop = ComputedTorque(ARM, np.array([[10.0, 20.0], [30.0, 40.0]]), [5.0, 6.0])
    assert pop.n_agents == 2 and pop.kd.tolist() == [[5.0, 6.0], [5.0, 6.0]]
    assert pop.natural_frequency[1, 1] == pytest.approx(math.sqrt(40.0))
    assert pop.damping[0, 0] == pytest.approx(5.0 / (2.0 * math.sqrt(10.0)))
    assert ComputedTorque(ARM, [0.0, 1.0], [1.0, 1.0]).damping[0, 0] == np.inf
    s = pop.error_poles                                  # roots of s^2 + kd s + kp
    assert s.shape == (2, 2, 2)
    np.testing.assert_allclose(s**2 + pop.kd[..., None] * s + pop.kp[..., None], 0.0, atol=1e-12)
    assert np.all(s.real < 0.0)
    with pytest.raises(ValueError):
        one.kp[0, 0] = 1.0                      # read-only


# --------------------------------------------------------------------------------------
# perfect model: the error obeys e'' + kd e' + kp e = 0 up to O(Ts)
# --------------------------------------------------------------------------------------

def _discrepancy(amplitude, Ts):
    ctc = ComputedTorque(ARM, [KP, KP], [KD, KD])
    resp = simulate(ctc, Plant(ARM, Ts=Ts), step(amplitude), duration=2.0)
    e = resp.error[0] / np.asarray(amplitude)           # per unit step
    return np.abs(e - closed_form_error(resp.t, KP, KD)[:, None]).max(axis=0)


def _tolerance(Ts, amplitude):
    """Bound on |e_sampled - e_continuous| derived from Ts.

    With the torque held over [t_k, t_k + Ts) and a perfect model, qdd(t_k) = v_k
    exactly, so the sampled error obeys e'' + kd e' + kp e = w(t) with
    w = (v(t) - v_k) + (qdd(t_k) - qdd(t)).  Hence |Delta| <= sup|g| ||w||_1 with g the
    impulse response of 1/(s^2 + kd s + kp), and ||w||_1 <= Ts (TV(v) + TV(qdd)).
    Both total variations are those of e'' of the continuous solution to first order
    in Ts (times the largest step, for the coupling between the joints); a factor
    1.25 covers that approximation.
    """
    t = np.linspace(0.0, 2.0, 200001)
    wn = math.sqrt(KP)
    z = KD / (2.0 * wn)
    wd = wn * math.sqrt(1.0 - z * z)
    g_sup = np.abs(np.exp(-z * wn * t) * np.sin(wd * t) / wd).max()
    e = closed_form_error(t, KP, KD)
    e2 = np.gradient(np.gradient(e, t), t)
    tv = np.abs(np.diff(e2)).sum()
    return 1.25 * Ts * g_sup * 2.0 * tv * np.abs(amplitude).max() / np.abs(amplitude)


@pytest.mark.parametrize("amplitude", [(1.0, 1.0), (1.0, -1.0), (0.5, 1.5)])
def test_perfect_model_error_follows_the_continuous_law(amplitude):
    Ts = 0.01
    d = _discrepancy(amplitude, Ts)
    tol = _tolerance(Ts, np.asarray(amplitude))
    assert np.all(d <= tol), (d, tol)
    assert np.all(d > 1e-4)          # the sampled loop is not the continuous one: O(Ts), not zero


def test_perfect_model_discrepancy_is_first_order_in_Ts():
    d1 = _discrepancy((1.0, 1.0), 0.01)
    d2 = _discrepancy((1.0, 1.0), 0.005)
    assert np.all((d1 / d2 > 1.8) & (d1 / d2 < 2.2)), d1 / d2


def test_forward_euler_arm_gives_exactly_the_euler_law():
    """The chapter's claim: simulating the arm by forward Euler at Ts, a perfect-model
    CTC cancels D and C exactly at every sample, so the error is error_law(..., 'euler')."""
    Ts, n = 0.01, 201
    kp, kd = np.array([49.5653, 48.3801]), np.array([11.2297, 11.0395])
    ctc = ComputedTorque(ARM, kp, kd)
    ref = np.array([[1.0, 1.0, 0.0, 0.0]])
    x = np.zeros((1, 4))
    q = [x[0, :2].copy()]
    for _ in range(n - 1):
        u = ctc.control(x, ref, np.zeros(2))
        x = x + Ts * ARM.forward_dynamics(x, u)
        q.append(x[0, :2].copy())
    e = 1.0 - np.array(q)
    np.testing.assert_allclose(e.T, error_law(kp, kd, Ts, n, method="euler"), rtol=0, atol=1e-10)


@pytest.mark.parametrize("kp, kd", [(50.0, 11.0), (25.0, 10.0), (10.0, 40.0), (0.0, 5.0)])
def test_error_law_continuous_is_the_exact_solution(kp, kd):
    Ts, n = 0.01, 300
    t = np.arange(n) * Ts
    got = error_law(kp, kd, Ts, n)
    disc = kd * kd - 4.0 * kp
    if disc < 0:
        exact = closed_form_error(t, kp, kd)
    elif disc == 0:
        s = -kd / 2.0
        exact = (1.0 - s * t) * np.exp(s * t)
    else:
        s1, s2 = (-kd + math.sqrt(disc)) / 2.0, (-kd - math.sqrt(disc)) / 2.0
        exact = (s2 * np.exp(s1 * t) - s1 * np.exp(s2 * t)) / (s2 - s1)
    np.testing.assert_allclose(got, exact, rtol=0, atol=1e-11)


def test_error_law_shapes_and_discretisations():
    kp = np.array([[49.5653, 48.3801], [26.5169, 49.8765]])
    kd = np.array([[11.2297, 11.0395], [8.1915, 11.9300]])
    for method in ("continuous", "zoh", "euler"):
        e = error_law(kp, kd, 0.01, 50, method=method)
        assert e.shape == (2, 2, 50) and np.all(e[..., 0] == 1.0)
    # one sample of each discretisation from e = 1, e' = 0
    h = 0.01
    assert error_law(KP, KD, h, 2, method="zoh")[1] == pytest.approx(1.0 - KP * h * h / 2)
    assert error_law(KP, KD, h, 2, method="euler")[1] == 1.0
    with pytest.raises(ValueError, match="method must be one of"):
        error_law(KP, KD, h, 2, method="rk4")
    with pytest.raises(ValueError, match="kd must be finite and >= 0"):
        error_law(KP, -1.0, h, 2)
    with pytest.raises(ValueError, match="Ts must be a finite number > 0"):
        error_law(KP, KD, 0.0, 2)
    with pytest.raises(ValueError, match="n must be an integer >= 1"):
        error_law(KP, KD, h, 0)
    with pytest.raises(ValueError, match="e0 and ed0 must be finite"):
        error_law(KP, KD, h, 2, e0=np.nan)


# --------------------------------------------------------------------------------------
# populations and divergence in the closed loop
# --------------------------------------------------------------------------------------

def test_batched_equals_one_at_a_time():
    rng = np.random.default_rng(11)
    kp, kd = rng.uniform(5.0, 80.0, (5, 2)), rng.uniform(2.0, 30.0, (5, 2))
    plant = Plant(ARM.perturbed(0.2, 0.3))              # the controller's model is not the plant
    pop = simulate(ComputedTorque(ARM, kp, kd), plant, step((1.0, -0.5)), duration=1.0)
    for p in range(5):
        one = simulate(ComputedTorque(ARM, kp[p], kd[p]), plant, step((1.0, -0.5)), duration=1.0)
        np.testing.assert_array_equal(pop.x[p], one.x[0])
        np.testing.assert_array_equal(pop.u[p], one.u[0])


def test_divergent_gains_are_reported_diverged():
    kp = np.array([[KP, KP], [1e4, 1e4]])
    kd = np.array([[KD, KD], [300.0, 300.0]])        # kd Ts = 3: the sampled loop is unstable
    resp = simulate(ComputedTorque(ARM, kp, kd), Plant(ARM), step(), duration=2.0)
    assert resp.diverged.tolist() == [False, True] and resp.diverged_at[1] > 0
    assert np.all(np.isfinite(resp.x)) and np.all(np.isfinite(resp.u))
    good = simulate(ComputedTorque(ARM, kp[0], kd[0]), Plant(ARM), step(), duration=2.0)
    np.testing.assert_array_equal(resp.x[0], good.x[0])
    J = fod(step_metrics(resp.t, resp.q, 1.0, axis=1), diverged=resp.diverged)
    assert np.isfinite(J[0]) and J[1] == np.inf


def test_zero_gain_is_accepted_and_never_rises():
    resp = simulate(ComputedTorque(ARM, [0.0, 0.0], [5.0, 5.0]), Plant(ARM), step(), duration=1.0)
    assert not resp.diverged[0] and np.all(resp.q == 0.0)
    assert fod(step_metrics(resp.t, resp.q, 1.0, axis=1))[0] == np.inf


# --------------------------------------------------------------------------------------
# validation and Table 1
# --------------------------------------------------------------------------------------

@pytest.mark.parametrize("kp, kd, match", [
    ([-1.0, 1.0], [1.0, 1.0], "kp must be finite and >= 0"),
    ([1.0, 1.0], [1.0, np.nan], "kd must be finite and >= 0"),
    ([1.0, np.inf], [1.0, 1.0], "kp must be finite and >= 0"),
    ([1.0, 1.0, 1.0], [1.0, 1.0], r"kp has the wrong shape; expected \(2,\) or \(P, 2\)"),
    ([1.0, 1.0], np.ones((3, 3)), "kd has the wrong shape"),
    ([1.0, 1.0], np.ones((0, 2)), "kd has the wrong shape"),
    (np.ones((3, 2)), np.ones((4, 2)), "kp and kd must hold the same number of designs"),
    ("fast", [1.0, 1.0], "kp must be an array of finite numbers"),
])
def test_bad_gains_are_rejected(kp, kd, match):
    with pytest.raises(ValueError, match=match):
        ComputedTorque(ARM, kp, kd)


def test_bad_model_and_bad_state_are_rejected():
    with pytest.raises(ValueError, match="model_arm must be a TwoLinkArm"):
        ComputedTorque((0.8, 0.4, 0.1, 0.1), [1.0, 1.0], [1.0, 1.0])
    ctc = ComputedTorque(ARM, np.ones((3, 2)), np.ones((3, 2)))
    with pytest.raises(ValueError, match=r"x has the wrong shape; expected \(3, 4\)"):
        ctc.control(np.zeros((2, 4)), np.zeros((1, 4)), np.zeros(2))
    with pytest.raises(ValueError, match="r must have shape"):
        ctc.control(np.zeros((3, 4)), np.zeros((1, 2)), np.zeros(2))


def test_table1_readings():
    kp, kd = table1_gains("GWO-CTC", reading="as-printed")
    assert kp.tolist() == [11.2297, 11.0395] and kd.tolist() == [49.5653, 48.3801]
    kp, kd = table1_gains("GWO-CTC", reading="swapped")
    assert kp.tolist() == [49.5653, 48.3801] and kd.tolist() == [11.2297, 11.0395]
    kp, kd = table1_gains({"kp1": 1.0, "kd1": 2.0, "kp2": 3.0, "kd2": 4.0}, reading="swapped")
    assert kp.tolist() == [2.0, 4.0] and kd.tolist() == [1.0, 3.0]
    # the swapped reading gives the ~0.8 damping behind Table 1's ~1.9 % overshoot
    for name in PAPER_TABLE1_CTC:
        z = ComputedTorque(ARM, *table1_gains(name, reading="swapped")).damping
        assert np.all((z > 0.75) & (z < 0.9))
        z = ComputedTorque(ARM, *table1_gains(name, reading="as-printed")).damping
        assert np.all(z > 2.3)


@pytest.mark.parametrize("printed, reading, match", [
    ("GWO-CTC", "transposed", "reading must be one of"),
    ("PSO-CTC", "swapped", "printed must be one of"),
    ({"kp1": 1.0, "kd1": 2.0}, "swapped", r"missing \['kp2', 'kd2'\]"),
    (42, "swapped", "printed must be a column name of Table 1 or a mapping"),
])
def test_table1_gains_rejects_bad_input(printed, reading, match):
    with pytest.raises(ValueError, match=match):
        table1_gains(printed, reading=reading)


def test_table1_gains_needs_an_explicit_reading():
    with pytest.raises(TypeError):
        table1_gains("GWO-CTC")


@pytest.mark.parametrize("bad", [1e300, 2e9])
def test_u_max_beyond_the_torque_limit_is_refused(bad):
    with pytest.raises(ValueError, match=r"u_max must be a finite number in \(0, 1e\+09\] N m"):
        ComputedTorque(TwoLinkArm(), kp=[1, 1], kd=[1, 1], u_max=bad)
