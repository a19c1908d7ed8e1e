"""Test configuration: hypothesis runs derandomized in CI, so a CI run is repeatable; the cells of
every chapter that recomputes committed results (notebook metadata ``{"tsompc": {"recomputes": true}}``)
carry the ``recompute`` marker, so that ``pytest -m recompute tests book`` runs every check of the
reproducibility contract, as ``.ci/run`` does under an emulated foreign platform."""

import functools
import json
import os

import pytest
from hypothesis import settings

settings.register_profile("ci", derandomize=True, print_blob=True)
settings.register_profile("dev", print_blob=True)
settings.load_profile("ci" if os.environ.get("CI") else "dev")


@functools.cache
def _recomputes(path) -> bool:
    with open(path, encoding="utf-8") as fh:
        return bool(json.load(fh).get("metadata", {}).get("tsompc", {}).get("recomputes"))


def pytest_collection_modifyitems(config, items):
    for item in items:
        path = getattr(item, "path", None)
        if path is not None and path.suffix == ".ipynb" and _recomputes(path):
            item.add_marker(pytest.mark.recompute)


@pytest.fixture(scope="session")
def robots_compiled():
    """Compile the numba engines of :mod:`tsompc.robots` once for all the processes of a test run.

    ``pytest`` runs on several xdist workers, and ``.ci/run`` runs the recomputations beside them: each
    process that meets a cold numba cache compiles the robots' engine (about 30 s of one core). Under an
    exclusive file lock the first process compiles and writes the cache (``cache=True``); the others
    wait, then load it in well under a second."""
    import fcntl
    import hashlib
    import tempfile
    from pathlib import Path

    import numpy as np

    pytest.importorskip("pinocchio")
    root = Path(__file__).resolve().parents[1]
    lock = Path(tempfile.gettempdir()) / f"tsompc-numba-{hashlib.sha1(str(root).encode()).hexdigest()[:12]}.lock"
    with open(lock, "a") as fh:
        fcntl.flock(fh, fcntl.LOCK_EX)
        try:
            from tsompc.closed_loop import simulate
            from tsompc.robots import RobotCTC, RobotMPC, RobotPlant, robot_model_matrices, robot_step, two_link

            rob = two_link(vertical=True)
            plant, ref = RobotPlant(rob), robot_step(rob)
            mpc = RobotMPC(rob, np.ones(4), np.zeros(2))
            mpc.simulate(plant, ref, duration=0.03)
            simulate(mpc, plant, ref, duration=0.02, x0=rob.x0)
            simulate(RobotCTC(rob, kp=[10.0, 10.0], kd=[5.0, 5.0]), plant, ref, duration=0.02, x0=rob.x0)
            simulate(RobotCTC(rob, kp=[10.0, 10.0], kd=[5.0, 5.0], saturation="scale"), plant, ref, duration=0.02,
                     x0=rob.x0)
            robot_model_matrices(rob, rob.x0)
            from tsompc.robots import fast
            from tsompc.robots import study

            fast.terms(rob, rob.q0, np.zeros(2))
            fast.accelerations(rob, rob.q0, np.zeros(2), np.zeros(2))
            for kind in ("mpc", "ctc"):                  # every path of the robot study, at the smallest size
                study.run_one("two-link-vertical", "random", kind, 0, n_agents=2, n_iter=1)
        finally:
            fcntl.flock(fh, fcntl.LOCK_UN)
