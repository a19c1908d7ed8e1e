"""The version of this code: from git when the package runs from a checkout, else from the install.

``pip install -e .`` (or a wheel) writes the version that setuptools-scm derives from git into the
package metadata; an editable install keeps that value while the checkout moves on, so in a git
checkout :func:`version` asks setuptools-scm again: ``0.1.1.dev74+gb30b6fb4d`` is 74 commits after
the last tag (none yet: 0.1.0 is the fallback base) at commit ``b30b6fb4d``, and ``.dirty`` marks a
tree with uncommitted changes to tracked files, so every result row's ``tsompc_version``
names the code that made it.  Outside a checkout (an installed wheel) the metadata is the answer.
"""

from __future__ import annotations

import functools
import subprocess
from pathlib import Path

#: The base version when git knows no tag (setuptools-scm's ``fallback_version`` in pyproject.toml).
FALLBACK = "0.1.0"


def _local(version) -> str:
    """setuptools-scm local scheme: ``+g<node>`` and ``.dirty`` for uncommitted changes."""
    if version.exact and not version.dirty:
        return ""
    node = f"+{version.node[:10]}" if version.node else "+unknown"
    return node + (".dirty" if version.dirty else "")


@functools.cache
def version() -> str:
    """This code's version string (PEP 440), computed once per process."""
    root = Path(__file__).resolve().parent.parent
    if (root / ".git").exists() and (root / "pyproject.toml").exists():
        try:
            from setuptools_scm import get_version

            return get_version(root=str(root), version_scheme="guess-next-dev", local_scheme=_local,
                               fallback_version=FALLBACK)
        except Exception:                          # no setuptools-scm, no git binary, a shallow clone
            pass
    try:
        from importlib.metadata import PackageNotFoundError, version as installed
        return installed("tsompc")
    except PackageNotFoundError:
        return FALLBACK + "+unknown"


def git_commit(path: Path | None = None) -> dict:
    """``{"commit": sha or None, "dirty": bool or None}`` of the git checkout holding ``path``.

    Read-only (``git rev-parse`` and ``git status --porcelain``, untracked files
    included: a tree with an untracked module is dirty); None when git or a checkout
    is not available.
    """
    where = Path(__file__).resolve().parent if path is None else Path(path)
    try:
        sha = subprocess.run(["git", "-C", str(where), "rev-parse", "HEAD"], capture_output=True, text=True,
                             timeout=10, check=True).stdout.strip()
        status = subprocess.run(["git", "-C", str(where), "status", "--porcelain", "--untracked-files=normal"],
                                capture_output=True, text=True, timeout=10, check=True).stdout
    except (OSError, subprocess.SubprocessError):
        return {"commit": None, "dirty": None}
    return {"commit": sha or None, "dirty": bool(status.strip())}
