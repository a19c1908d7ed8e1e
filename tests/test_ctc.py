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


# --------------------------------------------------------------------------------------
# the family at a torque limit: per-joint clip, direction-preserving scale, 2-DOF prefilter
# --------------------------------------------------------------------------------------

from hypothesis import given, settings, strategies as st  # noqa: E402

from tsompc.arm import dynamics_terms  # noqa: E402
from tsompc.ctc import Prefilter, scaled_torque  # noqa: E402


def _split(arm, x, r, a, kp, kd):
    """``u0 = D a + C qd`` and the feedback torque ``w = D v_fb`` of each row, in NumPy."""
    u0, w = np.empty((len(x), 2)), np.empty((len(x), 2))
    for i, (q1, q2, w1, w2) in enumerate(x):
        d11, d12, d22, c11, c12, c21 = dynamics_terms(arm.params, q2, w1, w2)
        D, C = np.array([[d11, d12], [d12, d22]]), np.array([[c11, c12], [c21, 0.0]])
        f = kd[i] * (r[i, 2:] - x[i, 2:]) + kp[i] * (r[i, :2] - x[i, :2])
        u0[i], w[i] = D @ a[i] + C @ x[i, 2:], D @ f
    return u0, w


states = st.lists(st.floats(-2.0, 2.0), min_size=4, max_size=4)


@settings(max_examples=60, deadline=None)
@given(x=states, ref=st.lists(st.floats(-2.0, 2.0), min_size=2, max_size=2),
       gains=st.lists(st.floats(0.0, 1e5), min_size=4, max_size=4), u_max=st.floats(0.1, 500.0))
def test_scaled_saturation_holds_the_limits_and_keeps_the_direction(x, ref, gains, u_max):
    x = np.array([x])
    r = np.array([[ref[0], ref[1], 0.0, 0.0]])
    kp, kd = np.array([gains[:2]]), np.array([gains[2:]])
    ctc = ComputedTorque(ARM, kp=kp, kd=kd, u_max=u_max, saturation="scale")
    u = ctc.control(x, r, np.zeros(2))
    assert np.all(np.abs(u) <= u_max * (1 + 1e-12))                      # the limits hold
    u0, w = _split(ARM, x, r, np.zeros((1, 2)), kp, kd)
    np.testing.assert_allclose(u, scaled_torque(u0, w, u_max), rtol=1e-9, atol=1e-9 * u_max)   # the oracle
    free = ComputedTorque(ARM, kp=kp, kd=kd).control(x, r, np.zeros(2))
    if np.all(np.abs(free) <= u_max):                                   # nothing saturates: scale = clip = free
        np.testing.assert_allclose(u, free, rtol=1e-12, atol=1e-12 * u_max)
        clip = ComputedTorque(ARM, kp=kp, kd=kd, u_max=u_max).control(x, r, np.zeros(2))
        np.testing.assert_allclose(u, clip, rtol=1e-12, atol=1e-12 * u_max)
    elif np.all(np.abs(u0) < u_max) and np.linalg.norm(w) > 1e-9:       # saturates: parallel to the free command
        d = (u - u0)[0]
        cross = d[0] * w[0, 1] - d[1] * w[0, 0]
        assert abs(cross) <= 1e-9 * np.linalg.norm(d) * np.linalg.norm(w[0]) + 1e-12
        assert d @ w[0] >= 0.0 and np.max(np.abs(u)) == pytest.approx(u_max, rel=1e-12)


def test_clip_bends_the_direction_and_scale_does_not():
    x, r = np.zeros((1, 4)), np.array([[1.0, 0.2, 0.0, 0.0]])
    kp, kd = np.full((1, 2), 1e4), np.full((1, 2), 100.0)
    free = ComputedTorque(ARM, kp=kp, kd=kd).control(x, r, np.zeros(2))[0]
    clip = ComputedTorque(ARM, kp=kp, kd=kd, u_max=5.0).control(x, r, np.zeros(2))[0]
    scale = ComputedTorque(ARM, kp=kp, kd=kd, u_max=5.0, saturation="scale").control(x, r, np.zeros(2))[0]
    angle = lambda a, b: np.degrees(np.arccos(a @ b / np.linalg.norm(a) / np.linalg.norm(b)))
    assert angle(scale, free) < 1e-6 and angle(clip, free) > 5.0        # clip: both at 5 N m, 45 degrees
    np.testing.assert_allclose(clip, [5.0, 5.0])


def test_scaled_torque_when_the_non_feedback_terms_alone_leave_the_box():
    u = scaled_torque([[7.0, 0.0]], [[1.0, 1.0]], 5.0)                   # u0 outside, w pushes further: alpha 0
    np.testing.assert_array_equal(u, [[5.0, 0.0]])
    u = scaled_torque([[7.0, 0.0]], [[-4.0, 1.0]], 5.0)                  # w brings it back in: alpha 1
    np.testing.assert_allclose(u, [[3.0, 1.0]])
    u = scaled_torque([[0.0, 4.0]], [[2.0, 2.0]], 5.0)                   # joint 2 binds: alpha 1/2, then nothing to clip
    np.testing.assert_allclose(u, [[1.0, 5.0]])


def test_the_scaled_ctc_holds_the_limits_in_a_closed_loop_and_nan_stays_nan():
    ctc = ComputedTorque(ARM, kp=[[1e4, 1e4], [50, 50]], kd=[[200, 200], [11, 11]], u_max=2.0, saturation="scale")
    resp = simulate(ctc, Plant(), step(), 2.0)
    assert np.abs(resp.u).max() <= 2.0 and np.abs(resp.u[0]).max() == pytest.approx(2.0)
    u = ctc.control(np.array([[np.nan, 0, 0, 0], [0, 0, 0, 0]]), np.array([[1.0, 1.0, 0, 0]]), np.zeros(2))
    assert np.isnan(u[0]).all() and np.isfinite(u[1]).all()


def test_the_prefilter_is_the_exact_critically_damped_step_response():
    w, Ts, n = np.array([3.0, 30.0]), 0.01, 200
    f = Prefilter(w, 2, 2, Ts)
    x = np.zeros((2, 4))
    ys, yds, ydds = [], [], []
    for _ in range(n):
        y, yd, ydd = f.output(x, np.array([1.0, -0.5]))
        ys.append(y.copy()), yds.append(yd.copy()), ydds.append(ydd.copy())
    t = np.arange(n)[:, None] * Ts
    for j, target in enumerate((1.0, -0.5)):
        exact = target * (1 - (1 + w * t) * np.exp(-w * t))
        np.testing.assert_allclose(np.array(ys)[:, :, j], exact, atol=1e-12)
        np.testing.assert_allclose(np.array(yds)[:, :, j], target * w * w * t * np.exp(-w * t), atol=1e-10)
        mean = (target * w * w * (t + Ts) * np.exp(-w * (t + Ts)) - np.array(yds)[:, :, j]) / Ts   # over the sample
        np.testing.assert_allclose(np.array(ydds)[:, :, j], mean, atol=1e-8)
    f.reset()
    y, yd, _ = f.output(np.array([[0.3, 0.1, 2.0, 0.0]] * 2), np.zeros(2))   # starts at the measured state
    np.testing.assert_array_equal(y, [[0.3, 0.1]] * 2)
    np.testing.assert_array_equal(yd, [[2.0, 0.0]] * 2)


def test_a_two_dof_ctc_tracks_its_filter_and_a_fast_filter_is_the_one_dof_ctc():
    slow = ComputedTorque(ARM, kp=[400, 400], kd=[40, 40], bandwidth=5.0)
    resp = simulate(slow, Plant(integrator="dopri"), step(), 3.0)
    t = resp.t
    target = 1 - (1 + 5.0 * t) * np.exp(-5.0 * t)
    assert np.abs(resp.q[0, :, 0] - target).max() < 0.01                 # follows the filtered step
    m = step_metrics(resp.t, resp.q, axis=1)
    assert np.all(m.overshoot < 0.005)
    fast = ComputedTorque(ARM, kp=[50, 50], kd=[11, 11], bandwidth=1e6, saturation="scale", u_max=500)
    one = ComputedTorque(ARM, kp=[50, 50], kd=[11, 11])
    a, b = simulate(fast, Plant(), step(), 1.0), simulate(one, Plant(), step(), 1.0)
    np.testing.assert_array_equal(a.u[:, 0], 0.0)                       # the filter passes the step within one
    np.testing.assert_allclose(a.x[:, 1:], b.x[:, :-1], atol=1e-9)      # sample: the 1-DOF CTC, one sample late
    assert slow.Ts == 0.01 and one.Ts is None
    with pytest.raises(ValueError, match="plant"):
        simulate(ComputedTorque(ARM, kp=[50, 50], kd=[11, 11], bandwidth=5.0, Ts=0.02), Plant(), step(), 0.1)


@pytest.mark.parametrize("kwargs, match", [({"saturation": "cut"}, "saturation must be one of"),
                                           ({"bandwidth": 0.0}, r"bandwidth must be .* \(0, 1e\+06\]"),
                                           ({"bandwidth": [1.0, 2.0, 3.0]}, "bandwidth must be"),
                                           ({"bandwidth": np.nan}, "bandwidth must be")])
def test_bad_family_arguments_are_named(kwargs, match):
    with pytest.raises(ValueError, match=match):
        ComputedTorque(ARM, kp=[[50, 50], [20, 20]], kd=[[11, 11], [9, 9]], u_max=5.0, **kwargs)
