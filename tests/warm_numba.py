"""Compile the package's numba kernels into numba's cache once, before the processes of a test run.

``.ci/run`` runs the tests on two xdist workers and the emulated foreign platform beside them; each
process that meets a cold cache compiles every kernel it calls (the robots' engine alone takes about
a minute of one core). Run first, one process per group in parallel, this fills the cache
(``cache=True`` kernels) so that the test processes load the kernels instead::

    python tests/warm_numba.py paper limits & python tests/warm_numba.py robots & wait

The groups ``paper`` and ``limits`` together take about as long as ``robots``. Each group calls the public paths the tests and chapters call, at the smallest sizes (a two-agent,
one-iteration tuning run of every controller and variant), so that the compiled signatures are the
ones the tests use. Under an exclusive file lock per group (:func:`compiled`), concurrent callers
wait for the first one instead of compiling the same kernels again.
"""

from __future__ import annotations

import fcntl
import hashlib
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]


def paper() -> None:
    """The paper's two-link arm: the condensed MPC and the CTCs on both simulators, the fair variants."""
    from tsompc import fair
    from tsompc.names import FAIR_VARIANTS
    from tsompc.protocol import Protocol, fod_objective

    from tsompc import Plant, TwoLinkArm, simulate, step

    for controller in ("mpc", "ctc"):
        for protocol in (Protocol(), Protocol().accurate_plant()):      # the paper's simulator, the accurate plant
            lb, ub = protocol.bounds(controller)
            fod_objective(protocol, controller)(np.vstack([lb + 0.25 * (ub - lb), lb + 0.75 * (ub - lb)]))
    mpc = Protocol().mpc([[0.1, 50.0, 0.0, 0.0], [0.1, 47.0, 0.0, 0.15]])
    for integrator in ("euler", "dopri"):                 # the controllers' own loop, step by step
        simulate(mpc, Plant(TwoLinkArm(), integrator=integrator), step(), 0.03)
        for variant in FAIR_VARIANTS[controller]:
            fair.run_one("random", controller, "itae", 0, variant=variant, n_agents=2, n_iter=1)


def robots() -> None:
    """The robots' engine without state limits: the box MPC, every CTC variant, the plant."""
    from tsompc.closed_loop import simulate
    from tsompc.qp import solve_box_qp
    from tsompc.robots import RobotCTC, RobotMPC, RobotPlant, fast, robot_model_matrices, robot_step, study, two_link

    rob = two_link(vertical=True)
    plant, ref = RobotPlant(rob), robot_step(rob)
    mpc = RobotMPC(rob, np.ones(4), np.zeros(2))
    mpc.simulate(plant, ref, duration=0.03)
    simulate(mpc, plant, ref, duration=0.02, x0=rob.x0)
    for saturation in ("clip", "scale"):
        simulate(RobotCTC(rob, kp=[10.0, 10.0], kd=[5.0, 5.0], saturation=saturation), plant, ref, duration=0.02,
                 x0=rob.x0)
    robot_model_matrices(rob, rob.x0)
    fast.terms(rob, rob.q0, np.zeros(2))
    fast.accelerations(rob, rob.q0, np.zeros(2), np.zeros(2))
    for kind in ("mpc", "ctc"):                          # every path of the robot study, at the smallest size
        study.run_one("two-link-vertical", "random", kind, 0, n_agents=2, n_iter=1)
    study.run_one("ur5-3-cyl", "random", "ctc", 0, variant="limited", n_agents=2, n_iter=1, measure_design=False)
    solve_box_qp(np.eye(3), np.ones(3), -np.ones(3), np.ones(3))


def limits() -> None:
    """The robots' MPC with state limits: the soft QP (:func:`tsompc.qp.soft_qp`) in the closed loop."""
    from tsompc.qp import solve_soft_qp
    from tsompc.robots import RobotMPC, RobotPlant, robot_step, study, two_link

    rob = two_link(vertical=True)
    RobotMPC(rob, np.ones(4), np.zeros(2), rate_limits=[5.0, 5.0]).simulate(RobotPlant(rob), robot_step(rob),
                                                                             duration=0.03)
    study.run_one("ur5-3-cyl", "random", "mpc", 0, variant="limits", n_agents=2, n_iter=1, measure_design=False)
    solve_soft_qp(np.eye(3), np.ones(3), -np.ones(3), np.ones(3), np.ones((1, 3)), np.zeros(1), 10.0)


GROUPS = {"paper": paper, "robots": robots, "limits": limits}


def _lock(group: str) -> Path:
    key = hashlib.sha1(f"{ROOT}:{group}".encode()).hexdigest()[:12]
    return Path(tempfile.gettempdir()) / f"tsompc-numba-{group}-{key}.lock"


def compiled(group: str) -> None:
    """Run ``group``'s paths under its file lock: the first process compiles and writes numba's cache,
    the others wait for it, then load the kernels in well under a second each."""
    if group not in GROUPS:
        raise ValueError(f"group must be one of {sorted(GROUPS)}; got {group!r}")
    with open(_lock(group), "a") as fh:
        fcntl.flock(fh, fcntl.LOCK_EX)
        try:
            GROUPS[group]()
        finally:
            fcntl.flock(fh, fcntl.LOCK_UN)


if __name__ == "__main__":
    names = sys.argv[1:] or sorted(GROUPS)
    for name in names:
        t0 = time.perf_counter()
        compiled(name)
        print(f"numba kernels of {name!r} compiled or loaded: {time.perf_counter() - t0:.0f} s")
