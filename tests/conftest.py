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
