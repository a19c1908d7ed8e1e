"""The nonlinear plant of an n-joint robot: its rigid-body dynamics driven through a zero-order hold.

    plant = RobotPlant(ur5(3), Ts=0.01)          # or a list of robots, one per closed loop
    x_next = plant.step(x, u)                    # hold u for Ts, integrate M qdd + C qd + g = u

The integration within a sample is that of :class:`tsompc.plant.Plant`: adaptive
Dormand-Prince 5(4), local tolerances ``rtol = atol = 1e-9``, the step size carried from one
sample to the next, a row that needs more than ``max_substeps`` steps or turns non-finite
returned as NaN.  The accelerations come from the compiled forward dynamics of
:mod:`tsompc.robots.fast` (checked against ``pinocchio.aba``).  The plant has the closed-loop
interface of :class:`~tsompc.plant.Plant` (``Ts``, ``n_plants``, ``reset``, ``step``,
``step_into``, ``n_substeps``) plus ``n_joints``, so that :func:`tsompc.closed_loop.simulate`
drives it.
"""

from __future__ import annotations

from typing import Sequence

import numba
import numpy as np
from numba import types
from numba.extending import overload

from .._validation import as_batch, kernel_rows, positive_int, positive_scalar, sample_time
from ..plant import state_derivative, zoh_dopri
from .fast import _accelerations, workspace
from .model import Robot

__all__ = ["RobotPlant", "robot_dopri_zoh", "chain_arrays"]


def chain_arrays(robots: Sequence[Robot]) -> tuple[np.ndarray, np.ndarray]:
    """``dyn`` (len, n, 28) and ``grav`` (len, 3) of robots with the same number of joints."""
    n = {r.dof for r in robots}
    if len(n) != 1:
        raise ValueError(f"the robots must have the same number of joints; got {sorted(n)}")
    return (np.ascontiguousarray(np.array([r.dyn for r in robots])),
            np.ascontiguousarray(np.array([r.grav for r in robots])))


@overload(state_derivative, jit_options={"cache": True})
def _robot_state_derivative(model, i, z, u, out):
    if not (isinstance(model, types.BaseTuple) and len(model) == 4):
        return None

    def impl(model, i, z, u, out):
        dyn, grav, ws, acc = model
        d = dyn[0] if dyn.shape[0] == 1 else dyn[i]
        gv = grav[0] if grav.shape[0] == 1 else grav[i]
        n = d.shape[0]
        ok = _accelerations(d, gv, z[:n], z[n:], u, acc, ws)
        for j in range(n):
            out[j] = z[n + j]
            out[n + j] = acc[j] if ok else np.nan

    return impl


@numba.njit(cache=True)
def robot_dopri_zoh(dyn, grav, x, u, Ts, rtol, atol, max_substeps, hstep, out):
    """Advance each row of ``x`` (m, 2n) by one sample with the torque row of ``u`` (m, n) held: the
    integrator of :func:`tsompc.plant.zoh_dopri` (the two-link arm's) with the compiled forward
    dynamics of :mod:`tsompc.robots.fast`.  ``dyn`` (1 or m, n, 28) and ``grav`` (1 or m, 3) hold one
    robot for all rows or one per row.  Returns the number of accepted steps.
    """
    n = x.shape[1] // 2
    return zoh_dopri((dyn, grav, workspace(n), np.empty(n)), x, u, Ts, rtol, atol, max_substeps,
                     hstep, out)


class RobotPlant:
    """An n-joint robot sampled at ``Ts`` with a zero-order hold on the torques.

    Parameters
    ----------
    robot : Robot or sequence of Robot
        One robot for every closed loop, or one per closed loop (same number of joints; e.g. the
        same robot with different payloads).
    Ts, rtol, atol, max_substeps
        As for :class:`tsompc.plant.Plant` (defaults 0.01 s, 1e-9, 1e-9, 100000).

    The torques are not clipped here: a controller's limits are its own (the closed-loop tests
    check that they hold).
    """

    integrator = "dopri"

    def __init__(self, robot: Robot | Sequence[Robot], Ts: float = 0.01, rtol: float = 1e-9, atol: float = 1e-9,
                 max_substeps: int = 100_000):
        robots = [robot] if isinstance(robot, Robot) else list(robot) if isinstance(robot, Sequence) else []
        if not robots or not all(isinstance(r, Robot) for r in robots):
            raise ValueError("robot must be a tsompc.robots.Robot or a non-empty sequence of them")
        self.robots = robots
        self._dyn, self._grav = chain_arrays(robots)
        self.n_joints = robots[0].dof
        self.Ts = sample_time(Ts)
        self.rtol = positive_scalar("rtol", rtol)
        self.atol = positive_scalar("atol", atol)
        self.max_substeps = positive_int("max_substeps", max_substeps)
        self.n_substeps = 0
        self._h = np.empty(0)

    @property
    def n_plants(self) -> int:
        """Number of distinct robots (1, or the population size)."""
        return len(self.robots)

    def reset(self) -> None:
        """Forget the step sizes carried between samples."""
        self._h = np.empty(0)

    def step(self, x, u) -> np.ndarray:
        """State one sample later; ``x`` (m, 2n) or (2n,), ``u`` (m, n) or (n,), finite."""
        n = self.n_joints
        single = np.ndim(x) == 1
        xb = as_batch("x", x, 2 * n)
        ub = as_batch("u", u, n)
        if ub.shape[0] != xb.shape[0]:
            if ub.shape[0] != 1:
                raise ValueError(f"u must hold one torque row or one per state; got {ub.shape[0]} rows "
                                 f"for {xb.shape[0]} states")
            ub = kernel_rows(ub, (xb.shape[0], n))
        out = np.empty_like(xb)
        self._check_rows(xb.shape[0])
        self.n_substeps += robot_dopri_zoh(self._dyn, self._grav, xb, ub, self.Ts, self.rtol, self.atol,
                                           self.max_substeps, np.full(xb.shape[0], self.Ts), out)
        return out[0] if single else out

    def _check_rows(self, m):
        if self._dyn.shape[0] not in (1, m):
            raise ValueError(f"this plant holds {self._dyn.shape[0]} robots; got {m} states")

    def step_into(self, x: np.ndarray, u: np.ndarray, out: np.ndarray) -> None:
        """Unchecked fast path of :meth:`step` on C-contiguous (m, 2n) and (m, n) float arrays."""
        self._check_rows(x.shape[0])
        if self._h.shape[0] != x.shape[0]:
            self._h = np.full(x.shape[0], self.Ts)
        self.n_substeps += robot_dopri_zoh(self._dyn, self._grav, x, u, self.Ts, self.rtol, self.atol,
                                           self.max_substeps, self._h, out)
