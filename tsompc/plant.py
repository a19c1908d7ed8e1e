"""The nonlinear plant: the arm of Eq 1 driven through a zero-order hold.

    plant = Plant(TwoLinkArm(), Ts=0.01)
    x_next = plant.step(x, u)           # hold u for Ts, integrate Eq 1

Inside each sample the torque is constant and Eq 1 is integrated by an adaptive
Dormand-Prince 5(4) method with local tolerances ``rtol = atol = 1e-9``.  Measured
against DOP853 at rtol = atol = 1e-13 over one 10 ms sample from random states
(``tests/test_plant.py``): the largest error is below 1e-6 (about 1e-7 typical) with
``|u| <= 500 N m`` and ``|qd| <= 300 rad/s``, below 3e-7 for ``|qd| <= 20 rad/s``, and
below 3e-8 for ``|u| <= 50 N m``, ``|qd| <= 5 rad/s``;
with zero torque the kinetic energy drifts by about 1e-10 (relative) over 10 s.  A
fixed-step RK4 would need hundreds of substeps here: at the torque bound the elbow
accelerates at up to about 1.2e5 rad/s^2 (``D^-1 u`` at rest with ``u = (-500, 500)``).  Each closed loop carries its step size from one
sample to the next, so a loop at rest costs two to three integration steps a sample.

A plant may hold one arm or a list of arms (one per closed loop of a population),
which is how a batch of differently perturbed plants is simulated in one call.
"""

from __future__ import annotations

from typing import Sequence

import numba
import numpy as np
from numba import types
from numba.extending import overload

from ._validation import as_batch, kernel_rows, positive_int, positive_scalar, sample_time
from .arm import TwoLinkArm, accelerations, check_torques

__all__ = ["Plant", "zoh_dopri", "dopri_zoh", "euler_zoh", "INTEGRATORS"]

#: Integrators a :class:`Plant` can use inside a sample.
INTEGRATORS = ("dopri", "euler")


# Dormand-Prince 5(4) tableau (Dormand & Prince, J. Comput. Appl. Math. 6 (1980) 19-26).
_C = np.array([0.0, 1 / 5, 3 / 10, 4 / 5, 8 / 9, 1.0, 1.0])
_A = np.array([
    [0.0, 0.0, 0.0, 0.0, 0.0, 0.0],
    [1 / 5, 0.0, 0.0, 0.0, 0.0, 0.0],
    [3 / 40, 9 / 40, 0.0, 0.0, 0.0, 0.0],
    [44 / 45, -56 / 15, 32 / 9, 0.0, 0.0, 0.0],
    [19372 / 6561, -25360 / 2187, 64448 / 6561, -212 / 729, 0.0, 0.0],
    [9017 / 3168, -355 / 33, 46732 / 5247, 49 / 176, -5103 / 18656, 0.0],
    [35 / 384, 0.0, 500 / 1113, 125 / 192, -2187 / 6784, 11 / 84],
])
_E = np.array([71 / 57600, 0.0, -71 / 16695, 71 / 1920, -17253 / 339200, 22 / 525, -1 / 40])


@numba.njit(cache=True)
def zoh_dopri(model, x, u, Ts, rtol, atol, max_substeps, hstep, out):
    """Advance each row of ``x`` (m, nx) by one sample ``Ts`` with the torque row of ``u`` held: the
    package's one integrator, for the two-link arm (:func:`dopri_zoh`) and the n-joint robots
    (:func:`tsompc.robots.plant.robot_dopri_zoh`).

    Adaptive Dormand-Prince 5(4) with local error control ``|err_i| <= atol + rtol |x_i|``
    (first-same-as-last, the step carried over between rows is not shared).  ``model`` is a tuple of
    arrays whose type selects the dynamics (:func:`state_derivative`).  A row that needs more than
    ``max_substeps`` steps, or turns non-finite, is returned as NaN so that the closed loop reports
    it as diverged instead of hanging.  ``hstep`` (m,) holds each row's first trial step and
    receives the last step size proposed, so that consecutive samples of a closed loop start from a
    good step.  Returns the total number of accepted steps.
    """
    n = x.shape[0]
    nx = x.shape[1]
    K = np.empty((7, nx))
    z = np.empty(nx)
    y = np.empty(nx)
    total = 0
    for i in range(n):
        ui = u[i]
        for j in range(nx):
            y[j] = x[i, j]
        t = 0.0
        h = min(hstep[i], Ts)
        if not h > 0.0:
            h = Ts
        steps = 0
        hlast = h
        state_derivative(model, i, y, ui, K[0])
        ok = True
        while t < Ts:
            if steps >= max_substeps or not np.isfinite(h):
                ok = False
                break
            if t + h > Ts:
                h = Ts - t
            for s in range(1, 7):
                for j in range(nx):
                    acc = y[j]
                    for m in range(s):
                        acc += h * _A[s, m] * K[m, j]
                    z[j] = acc
                state_derivative(model, i, z, ui, K[s])
            # z now holds the 5th-order solution (row 6 of the tableau is b)
            err = 0.0
            for j in range(nx):
                e = 0.0
                for m in range(7):
                    e += _E[m] * K[m, j]
                sc = atol + rtol * max(abs(y[j]), abs(z[j]))
                r = abs(h * e) / sc
                if r > err:
                    err = r
            if not np.isfinite(err):
                ok = False
                break
            if err <= 1.0:
                t += h
                steps += 1
                for j in range(nx):
                    y[j] = z[j]
                    K[0, j] = K[6, j]
                fac = 5.0 if err == 0.0 else min(5.0, 0.9 * err ** -0.2)
                if t < Ts:
                    hlast = h * fac
            else:
                fac = max(0.2, 0.9 * err ** -0.2)
            h = h * fac
        total += steps
        hstep[i] = hlast
        for j in range(nx):
            out[i, j] = y[j] if ok else np.nan
    return total


def state_derivative(model, i, z, u, out):
    """``out`` <- the state derivative of row ``i`` of ``model`` at the state ``z`` with the torques
    ``u`` held; compiled code only.  Implementations are chosen by the type of ``model`` (numba
    ``overload``): ``(params,)`` the two-link arm of Eq 1 (here), ``(dyn, grav, ws, acc)`` an n-joint
    robot (:mod:`tsompc.robots.plant`).  (Passing the derivative as a compiled function instead
    makes numba 0.68 refuse to cache the integrator's callers.)"""
    raise TypeError("state_derivative is compiled code: call it from a numba function")


@overload(state_derivative, jit_options={"cache": True})
def _arm_state_derivative(model, i, z, u, out):
    if not (isinstance(model, types.BaseTuple) and len(model) == 1):
        return None

    def impl(model, i, z, u, out):
        params = model[0]
        p = params[0] if params.shape[0] == 1 else params[i]
        a1, a2 = accelerations(p, z[0], z[1], z[2], z[3], u[0], u[1])
        out[0] = z[2]
        out[1] = z[3]
        out[2] = a1
        out[3] = a2

    return impl


@numba.njit(cache=True)
def dopri_zoh(params, x, u, Ts, rtol, atol, max_substeps, hstep, out):
    """:func:`zoh_dopri` for the two-link arm of Eq 1: rows of ``x`` (n, 4), torques ``u`` (n, 2).

    ``params`` is (1, 4) (one arm for all rows) or (n, 4) (one per row).  Returns the total number
    of accepted steps.
    """
    return zoh_dopri((params,), x, u, Ts, rtol, atol, max_substeps, hstep, out)


@numba.njit(cache=True)
def euler_zoh(params, x, u, out):
    """One explicit (forward) Euler step of length ``Ts`` per sample: ``x + Ts f(x, u)``.

    Not accurate (its angle update ignores the torque held over the sample); kept
    because it is the simulator whose results the paper's Table 1 matches (the chapter "Tuning the controllers").
    ``out`` receives ``f(x, u)``; the caller scales and adds.
    """
    shared = params.shape[0] == 1
    for i in range(x.shape[0]):
        p = params[0] if shared else params[i]
        a1, a2 = accelerations(p, x[i, 0], x[i, 1], x[i, 2], x[i, 3], u[i, 0], u[i, 1])
        out[i, 0] = x[i, 2]
        out[i, 1] = x[i, 3]
        out[i, 2] = a1
        out[i, 3] = a2


class Plant:
    """The arm of Eq 1 sampled at ``Ts`` with a zero-order hold on the torques.

    Parameters
    ----------
    arm : TwoLinkArm or sequence of TwoLinkArm
        One arm for every closed loop, or one arm per closed loop of a population.
    Ts : float, optional
        Sampling period in s (default 0.01, §4.1), in :data:`tsompc._validation.TS_RANGE`
        ``[1e-6, 10]`` s.
    rtol, atol : float, optional
        Local error tolerances of the Dormand-Prince integrator inside a sample
        (defaults 1e-9 and 1e-9).
    max_substeps : int, optional
        Integration steps allowed inside one sample before the state is declared
        non-finite (default 100000): a guard against a runaway closed loop.
    integrator : {"dopri", "euler"}, optional
        ``"dopri"`` (default): the accurate adaptive integration above. ``"euler"``:
        one forward-Euler step per sample, ``x(k+1) = x(k) + Ts f(x(k), u(k))``, the
        crude simulator that the paper's Table 1 turns out to match (the chapter "Tuning the controllers"); use it
        only to test that reading.
    """

    def __init__(self, arm: TwoLinkArm | Sequence[TwoLinkArm] = TwoLinkArm(), Ts: float = 0.01,
                 rtol: float = 1e-9, atol: float = 1e-9, max_substeps: int = 100_000,
                 integrator: str = "dopri"):
        try:
            arms = [arm] if isinstance(arm, TwoLinkArm) else list(arm)
        except TypeError:                          # None, a number: not a sequence of arms
            arms = []
        if not arms or not all(isinstance(a, TwoLinkArm) for a in arms):
            raise ValueError(f"arm must be a TwoLinkArm or a non-empty sequence of TwoLinkArm; got {arm!r:.80}")
        self.arms = arms
        self.Ts = sample_time(Ts)
        self.rtol = positive_scalar("rtol", rtol)
        self.atol = positive_scalar("atol", atol)
        self.max_substeps = positive_int("max_substeps", max_substeps)
        if integrator not in INTEGRATORS:
            raise ValueError(f"integrator must be one of {INTEGRATORS}; got {integrator!r}")
        self.integrator = integrator
        self._params = np.ascontiguousarray(np.array([a.params for a in arms]))
        self.n_substeps = 0  #: accepted integration steps so far (a cost counter)
        self._h = np.empty(0)

    def reset(self) -> None:
        """Forget the step sizes carried between samples (``simulate`` calls this first)."""
        self._h = np.empty(0)

    @property
    def n_plants(self) -> int:
        """Number of distinct arms (1, or the population size)."""
        return len(self.arms)

    def step(self, x, u) -> np.ndarray:
        """State one sample later, ``x`` (n, 4) or (4,), ``u`` (n, 2) or (2,).

        With one arm per closed loop, ``n`` must equal the number of arms.  Torques must lie
        in ``[-TORQUE_LIMIT, TORQUE_LIMIT]`` (:data:`tsompc.arm.TORQUE_LIMIT`, 1e9 N m).
        """
        single = np.ndim(x) == 1
        xb = as_batch("x", x, 4)
        ub = as_batch("u", check_torques("u", u), 2)
        if ub.shape[0] != xb.shape[0]:
            if ub.shape[0] != 1:
                raise ValueError(f"u must hold one torque row or one per state; got {ub.shape[0]} rows "
                                 f"for {xb.shape[0]} states")
            ub = kernel_rows(ub, xb.shape[:1] + (2,))
        if self._params.shape[0] not in (1, xb.shape[0]):
            raise ValueError(f"this plant holds {self._params.shape[0]} arms; got {xb.shape[0]} states")
        out = np.empty_like(xb)
        if self.integrator == "euler":
            self._euler(xb, ub, out)
        else:
            self.n_substeps += dopri_zoh(self._params, xb, ub, self.Ts, self.rtol, self.atol,
                                         self.max_substeps, np.full(xb.shape[0], self.Ts), out)
        return out[0] if single else out

    def _euler(self, x, u, out):
        euler_zoh(self._params, x, u, out)
        out *= self.Ts
        out += x
        self.n_substeps += x.shape[0]

    def step_into(self, x: np.ndarray, u: np.ndarray, out: np.ndarray) -> None:
        """Unchecked fast path of :meth:`step` on C-contiguous (n, 4) and (n, 2) float arrays."""
        if self._params.shape[0] not in (1, x.shape[0]):
            raise ValueError(f"this plant holds {self._params.shape[0]} arms; got {x.shape[0]} states")
        if self.integrator == "euler":
            self._euler(x, u, out)
            return
        if self._h.shape[0] != x.shape[0]:
            self._h = np.full(x.shape[0], self.Ts)
        self.n_substeps += dopri_zoh(self._params, x, u, self.Ts, self.rtol, self.atol,
                                     self.max_substeps, self._h, out)
