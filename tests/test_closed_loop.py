"""Tests of tsompc.closed_loop: the sampled loop, its reference windows, divergence handling,
measurement noise and torque disturbances."""

import numpy as np
import pytest

from tsompc import PAPER_FOURIER, ComputedTorque, CondensedMPC, Plant, TwoLinkArm, fourier, simulate, step
from tsompc.closed_loop import Response
from tsompc.disturbances import MeasurementNoise, StepTorque


class Recorder:
    """Zero-torque controller that records what the loop shows it."""

    def __init__(self, n_agents=1, preview=3):
        self.n_agents, self.preview, self.seen = n_agents, preview, []

    def control(self, x, r, a):
        self.seen.append((x.copy(), r.copy(), a.copy()))
        return np.zeros((self.n_agents, 2))


class JointPD:
    """u = kp (r - q) - kd qd per joint; a negative kp makes it unstable."""

    def __init__(self, kp, kd=1.0):
        self.kp = np.atleast_1d(np.asarray(kp, float))[:, None]
        self.kd = kd
        self.n_agents, self.preview = len(self.kp), 0

    def control(self, x, r, a):
        return self.kp * (r[0, :2] - x[:, :2]) - self.kd * x[:, 2:]


def test_controller_sees_state_and_reference_window():
    ref = fourier(**PAPER_FOURIER)
    rec = Recorder(preview=3)
    resp = simulate(rec, Plant(), ref, duration=0.05)
    assert len(rec.seen) == 5 and resp.x.shape == (1, 6, 4) and resp.u.shape == (1, 5, 2)
    R, Acc = ref.sample(0.01, 9)
    for k, (x, r, a) in enumerate(rec.seen):
        np.testing.assert_array_equal(x, resp.x[:, k])
        np.testing.assert_array_equal(r, R[k:k + 4])
        np.testing.assert_array_equal(a, Acc[k])
    np.testing.assert_array_equal(resp.r, R[:6])
    np.testing.assert_allclose(resp.t, np.arange(6) * 0.01)


def test_zero_torque_from_rest_stays_at_rest():
    resp = simulate(Recorder(), Plant(), step(), duration=0.5)
    np.testing.assert_array_equal(resp.x, 0.0)
    np.testing.assert_array_equal(resp.error, np.ones((1, 51, 2)))
    assert not resp.diverged.any()


def test_unstable_loop_is_stopped_and_reported_not_nan():
    ctrl = JointPD(kp=[5.0, -50.0])           # second loop: positive feedback
    resp = simulate(ctrl, Plant(), step(), duration=10.0)
    assert resp.diverged.tolist() == [False, True]
    k = resp.diverged_at[1]
    assert 0 < k < 1000 and resp.diverged_at[0] == -1
    assert np.all(np.isfinite(resp.x)) and np.all(np.isfinite(resp.u))
    np.testing.assert_array_equal(resp.x[1, k:], resp.x[1, k - 1][None].repeat(1001 - k, 0))
    np.testing.assert_array_equal(resp.u[1, k:], 0.0)
    assert np.abs(resp.x[1, -1]).max() <= 1000.0


def test_non_finite_torque_marks_the_loop_failed_not_diverged():
    class NaNForSecondLoop:
        n_agents, preview = 2, 0

        def control(self, x, r, a):
            return np.array([[0.0, 0.0], [np.nan, 0.0]])

    resp = simulate(NaNForSecondLoop(), Plant(), step(), duration=0.1)
    assert resp.failed.tolist() == [False, True] and resp.failed_at.tolist() == [-1, 1]
    assert resp.diverged.tolist() == [False, False] and resp.diverged_at.tolist() == [-1, -1]
    assert resp.stopped.tolist() == [False, True] and resp.status.tolist() == ["ok", "failed"]
    assert np.all(np.isfinite(resp.u)) and np.all(resp.u[1] == 0.0)


def test_a_late_failure_freezes_the_loop_and_a_runaway_is_diverged_not_failed():
    class FailsAtSample3:
        n_agents, preview = 3, 0

        def __init__(self):
            self.k = 0

        def reset(self):
            self.k = 0

        def control(self, x, r, a):
            u = np.array([[0.0, 0.0], [1.0, -1.0], [400.0, -400.0]])   # loop 2 runs away
            if self.k >= 3:
                u[1] = np.inf
            self.k += 1
            return u

    resp = simulate(FailsAtSample3(), Plant(), step(), duration=2.0, qd_bound=50.0)
    assert resp.failed.tolist() == [False, True, False] and resp.failed_at[1] == 4
    assert resp.diverged.tolist() == [False, False, True] and resp.failed_at[2] == -1
    assert 0 < resp.diverged_at[2] < 200 and resp.diverged_at[1] == -1
    np.testing.assert_array_equal(resp.x[1, 4:], np.broadcast_to(resp.x[1, 3], resp.x[1, 4:].shape))
    assert np.abs(resp.x[1, 3]).max() > 0                # it had moved before the failure


def _two_loop_response():
    class Two:
        n_agents, preview = 2, 0

        def control(self, x, r, a):
            return np.array([[0.0, 0.0], [np.nan, np.nan]]) if x[1, 2] > 0.5 else np.array([[0.0, 0.0], [5.0, 0.0]])

    return simulate(Two(), Plant(), step(), duration=0.2)


def test_select_and_getitem_return_the_chosen_loops():
    resp = _two_loop_response()
    assert resp.failed.tolist() == [False, True]
    for sel in (resp.select([1]), resp[1], resp[np.array([False, True])], resp[1:]):
        assert len(sel) == 1 and sel.failed.tolist() == [True]
        np.testing.assert_array_equal(sel.x[0], resp.x[1])
        np.testing.assert_array_equal(sel.u[0], resp.u[1])
        assert sel.failed_at.tolist() == resp.failed_at[1:].tolist()
        np.testing.assert_array_equal(sel.t, resp.t)
    swapped = resp[[1, 0]]
    assert swapped.failed.tolist() == [True, False] and swapped.diverged.tolist() == [False, False]
    with pytest.raises(IndexError, match="out of range"):
        resp[2]
    with pytest.raises(IndexError, match="boolean mask of loops must have shape"):
        resp[np.array([True])]
    with pytest.raises(TypeError, match="loops must be an int"):
        resp["q"]
    with pytest.raises(TypeError, match="loops must be an int"):
        resp[True]


def test_to_frame_is_tidy_and_carries_the_status():
    resp = _two_loop_response()
    df = resp.to_frame()
    P, K1 = resp.x.shape[:2]
    assert len(df) == P * K1
    assert list(df.columns) == ["loop", "k", "t", "q1", "q2", "qd1", "qd2", "u1", "u2",
                                "r_q1", "r_q2", "r_qd1", "r_qd2", "status", "stopped_at"]
    one = df[df["loop"] == 1]
    np.testing.assert_allclose(one[["q1", "q2", "qd1", "qd2"]].to_numpy(), resp.x[1], rtol=0, atol=0)
    np.testing.assert_allclose(one[["u1", "u2"]].to_numpy()[:-1], resp.u[1], rtol=0, atol=0)
    assert np.isnan(one[["u1", "u2"]].to_numpy()[-1]).all()
    np.testing.assert_allclose(one["t"].to_numpy(), resp.t, rtol=0, atol=1e-15)
    np.testing.assert_allclose(one[["r_q1", "r_q2", "r_qd1", "r_qd2"]].to_numpy(), resp.r, rtol=0, atol=0)
    assert set(one["status"]) == {"failed"} and set(one["stopped_at"]) == {int(resp.failed_at[1])}
    assert set(df[df["loop"] == 0]["status"]) == {"ok"} and set(df[df["loop"] == 0]["stopped_at"]) == {-1}


def test_response_defaults_and_consistency_checks():
    t, x, u, r = np.arange(3) * 0.01, np.zeros((2, 3, 4)), np.zeros((2, 2, 2)), np.zeros((3, 4))
    resp = Response(t=t, x=x, u=u, r=r, diverged=np.array([False, True]), diverged_at=np.array([-1, 1]))
    assert resp.failed.tolist() == [False, False] and resp.failed_at.tolist() == [-1, -1]
    with pytest.raises(ValueError, match="cannot be both diverged and failed"):
        Response(t=t, x=x, u=u, r=r, diverged=np.array([False, True]), diverged_at=np.array([-1, 1]),
                 failed=np.array([False, True]), failed_at=np.array([-1, 1]))
    with pytest.raises(ValueError, match="failed_at must be >= 0 exactly where"):
        Response(t=t, x=x, u=u, r=r, diverged=np.zeros(2, bool), diverged_at=np.array([-1, -1]),
                 failed=np.array([False, True]))
    with pytest.raises(ValueError, match=r"Response.failed must hold one entry per loop, shape \(2,\)"):
        Response(t=t, x=x, u=u, r=r, diverged=np.zeros(2, bool), diverged_at=np.array([-1, -1]),
                 failed=np.zeros(3, bool), failed_at=np.full(3, -1))


def test_one_plant_per_loop():
    arms = [TwoLinkArm(), TwoLinkArm().perturbed(mass_error=0.5)]
    resp = simulate(JointPD(kp=[2.0, 2.0]), Plant(arms), step(), duration=0.3)
    assert not np.allclose(resp.x[0], resp.x[1])
    with pytest.raises(ValueError, match="plant holds 2 arms but the controller drives 3 loops"):
        simulate(JointPD(kp=[1.0, 2.0, 3.0]), Plant(arms), step())


def test_bad_arguments():
    with pytest.raises(ValueError, match="duration must be a finite number > 0"):
        simulate(Recorder(), Plant(), step(), duration=-1.0)
    with pytest.raises(ValueError, match="duration must be at least one sample"):
        simulate(Recorder(), Plant(), step(), duration=0.001)
    with pytest.raises(ValueError, match="x0 must be finite"):
        simulate(Recorder(), Plant(), step(), x0=[np.nan, 0, 0, 0])


@pytest.mark.parametrize("bad, match", [
    (object(), "controller must have n_agents, preview and a control"),
    (type("NoControl", (), {"n_agents": 1, "preview": 0})(), "NoControl without control"),
    (type("BoolAgents", (), {"n_agents": True, "preview": 0, "control": lambda self, x, r, a: x[:, :2]})(),
     "controller.n_agents must be an integer >= 1; got True"),
    (type("NegPreview", (), {"n_agents": 1, "preview": -1, "control": lambda self, x, r, a: x[:, :2]})(),
     "controller.preview must be an integer >= 0; got -1"),
])
def test_a_non_controller_is_a_type_error_naming_the_argument(bad, match):
    with pytest.raises(TypeError, match=match):
        simulate(bad, Plant(), step())


@pytest.mark.parametrize("P, duration", [(1, 1e9), (200, 600.0)])
def test_too_many_samples_are_refused_before_allocating(P, duration):
    """1e9 s at 10 ms would be 1e11 samples (3 TB of states); 200 loops over 600 s is 1.2e7 samples x loops."""
    import time

    ctrl = JointPD(kp=[1.0] * P)
    t0 = time.perf_counter()
    with pytest.raises(ValueError, match=r"duration / Ts gives .* at most 10000000 samples x loops"):
        simulate(ctrl, Plant(), step(), duration=duration)
    assert time.perf_counter() - t0 < 1.0
    simulate(JointPD(kp=[1.0] * 2), Plant(), step(), duration=0.05)      # a small run still goes

    class WrongShape(Recorder):
        def control(self, x, r, a):
            return np.zeros(2)

    with pytest.raises(ValueError, match="controller returned torques of shape"):
        simulate(WrongShape(), Plant(), step())


def test_sample_time_and_plant_type_are_checked():
    class Sampled(Recorder):
        Ts = 0.02

    with pytest.raises(ValueError, match="controller samples at Ts = 0.02 but the plant at Ts = 0.01"):
        simulate(Sampled(), Plant(), step())
    with pytest.raises(ValueError, match="plant must be a tsompc.plant.Plant"):
        simulate(Recorder(), TwoLinkArm(), step())


# -- measurement noise and torque disturbances ---------------------------------------------


def _controllers():
    return [JointPD(kp=[2.0, 5.0]), ComputedTorque(TwoLinkArm(), kp=[[50, 50], [20, 30]], kd=[[11, 11], [8, 9]]),
            CondensedMPC(np.tile([0.1, 50.0, 0.1, 0.1], (2, 1)), np.zeros((2, 2)))]


@pytest.mark.parametrize("index", [0, 1, 2])
def test_zero_noise_and_zero_load_leave_the_loop_bit_identical(index):
    plant = Plant([TwoLinkArm(), TwoLinkArm().perturbed(mass_error=0.3)], integrator="euler")
    base = simulate(_controllers()[index], plant, step(), duration=0.4)
    quiet = simulate(_controllers()[index], plant, step(), duration=0.4, noise=MeasurementNoise(0.0, seed=1),
                     disturbance=StepTorque(0.0, at=0.1))
    for name in ("x", "u", "r", "diverged", "diverged_at", "failed", "failed_at"):
        np.testing.assert_array_equal(getattr(quiet, name), getattr(base, name), err_msg=name)


def test_controller_sees_the_noisy_state_and_the_plant_the_true_one():
    noise = MeasurementNoise([1e-3, 2e-3, 1e-2, 2e-2], seed=9)
    rec = Recorder(n_agents=2, preview=0)
    resp = simulate(rec, Plant(), step(), duration=0.05, x0=[0.1, 0.2, 0.0, 0.0], noise=noise)
    n = noise.realization(5, n_loops=2)
    for k, (x, _, _) in enumerate(rec.seen):
        np.testing.assert_array_equal(x, resp.x[:, k] + n[k])
    np.testing.assert_array_equal(resp.x, np.broadcast_to([0.1, 0.2, 0.0, 0.0], (2, 6, 4)))   # zero torque: at rest
    again = Recorder(n_agents=2, preview=0)
    simulate(again, Plant(), step(), duration=0.05, x0=[0.1, 0.2, 0.0, 0.0], noise=noise)
    np.testing.assert_array_equal(np.stack([s[0] for s in again.seen]), np.stack([s[0] for s in rec.seen]))


def test_load_torque_drives_the_plant_and_is_not_recorded_as_control():
    load = StepTorque([0.2, -0.1], at=0.02)
    plant = Plant()
    resp = simulate(Recorder(preview=0), plant, step(), duration=0.05, disturbance=load)
    np.testing.assert_array_equal(resp.u, 0.0)
    x = np.zeros(4)
    for k in range(5):
        x = plant.step(x, [0.2, -0.1] if k >= 2 else [0.0, 0.0])
        np.testing.assert_array_equal(resp.x[0, k + 1], x)


def test_noise_and_disturbance_objects_are_checked():
    class NoSample:
        def reset(self):
            pass

    class WrongShape(NoSample):
        def sample(self, k, n):
            return np.zeros(4)

    class NaNLoad(NoSample):
        def torque(self, k, t, n):
            return np.full((n, 2), np.nan)

    with pytest.raises(ValueError, match="noise must be None or an object with the methods reset, sample"):
        simulate(Recorder(), Plant(), step(), noise=NoSample())
    with pytest.raises(ValueError, match="disturbance must be None or an object with the methods reset, torque"):
        simulate(Recorder(), Plant(), step(), disturbance=MeasurementNoise(1.0, seed=0))
    with pytest.raises(ValueError, match=r"noise returned an array of shape \(4,\); expected \(1, 4\)"):
        simulate(Recorder(), Plant(), step(), noise=WrongShape())
    with pytest.raises(ValueError, match="disturbance returned a non-finite value"):
        simulate(Recorder(), Plant(), step(), disturbance=NaNLoad())
