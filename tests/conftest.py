"""Test configuration: hypothesis runs derandomized in CI, so a CI run is repeatable; the cells of
every chapter that recomputes committed results (notebook metadata ``{"tsompc": {"recomputes": true}}``)
carry the ``recompute`` marker, so that ``pytest -m recompute tests book`` runs every check of the
reproducibility contract (``.ci/run`` runs its tests, ``-m recompute tests``, under an emulated foreign
platform)."""

import functools
import json
import os
import sys
from pathlib import Path

import pytest
from hypothesis import settings

settings.register_profile("ci", derandomize=True, print_blob=True)
settings.register_profile("dev", print_blob=True)
settings.load_profile("ci" if os.environ.get("CI") else "dev")


@functools.cache
def _recomputes(path) -> bool:
    with open(path, encoding="utf-8") as fh:
        return bool(json.load(fh).get("metadata", {}).get("tsompc", {}).get("recomputes"))


#: The test files that run longest (a minute or so each on one core: browsers, JupyterLab, killed and
#: resumed subprocesses), longest first. xdist (``--dist loadfile``) hands files to its workers in the
#: order collected; these go first, then the chapters, then the many short files, so that no worker is
#: left with a long file while the other has finished (a scheduling hint only: the order of the tests
#: within a file, and every result, stay as they are).
LONG_FILES = ("test_browser.py", "test_crash.py", "test_jupyterlab.py", "test_runner.py", "test_study.py",
              "test_qp.py", "test_robot_results.py", "test_cli.py")


def _schedule(item) -> tuple:
    name = item.path.name
    if name in LONG_FILES:
        return (0, LONG_FILES.index(name))
    return (1, 0) if item.path.suffix == ".ipynb" else (2, 0)


def pytest_collection_modifyitems(config, items):
    for item in items:
        path = getattr(item, "path", None)
        if path is not None and path.suffix == ".ipynb" and _recomputes(path):
            item.add_marker(pytest.mark.recompute)
    if all(getattr(item, "path", None) is not None for item in items):
        items.sort(key=_schedule)                     # stable: each file's tests keep their order


@pytest.fixture(scope="session")
def robots_compiled():
    """Compile the numba engines of :mod:`tsompc.robots` once for all the processes of a test run.

    ``pytest`` runs on several xdist workers, and ``.ci/run`` runs the recomputations beside them: each
    process that meets a cold numba cache compiles the robots' engine (minutes of one core). Under an
    exclusive file lock the first process compiles and writes the cache (``cache=True``); the others
    wait, then load it in well under a second (``tests/warm_numba.py``, which ``.ci/run`` runs before
    the tests)."""
    pytest.importorskip("pinocchio")
    sys.path.insert(0, str(Path(__file__).resolve().parent))
    try:
        from warm_numba import compiled
    finally:
        sys.path.pop(0)
    compiled("robots")
    compiled("limits")
