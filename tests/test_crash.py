"""Crash consistency, by fault injection: a command killed at any durable step, then run again, ends with
exactly the tables of an uninterrupted run and a provenance that vouches for them and says what happened.

A durable step is a call of ``os.replace`` (every atomic write's rename), ``os.fsync`` (every write's
flush to disk), ``os.unlink`` or ``os.rmdir`` (a record, a marker, a journal deleted).  The command runs in
a forked child whose k-th durable step ends the process at once (``os._exit``: no ``finally``, no
handler, as SIGKILL), for every k of an uninterrupted run in turn; the parent then runs the command again
and compares.  A second writer is tested the same way: the first process stops at a durable step while
it holds the store's lock, a second one starts the same study, and the first goes on.
"""

from __future__ import annotations

import contextlib
import json
import os
import sys
from pathlib import Path

import pytest

from tsompc import tables
from tsompc.cli import main
from tsompc.runner import VOUCHES, describe_file

pytestmark = pytest.mark.skipif(not hasattr(os, "fork"), reason="fault injection forks the process")

DURABLE = ("replace", "fsync", "unlink", "rmdir")
KILLED = 99                                          # the exit status of a child killed at its step

COMMANDS = {
    "study": ["study", "--optimizers", "tso", "random", "--seeds", "1", "--controllers", "ctc", "--n-agents", "4",
              "--n-iter", "2", "--no-progress"],
    "robots": ["robots", "--robots", "two-link-vertical", "--controllers", "ctc", "--optimizers", "random",
               "--seeds", "1", "--n-agents", "4", "--n-iter", "2", "--no-progress"],
    "reproduce": ["reproduce", "--trials", "1", "--n-agents", "4", "--n-iter", "2", "--seed", "11", "--no-progress"],
    "validate": ["validate", "--seeds", "1", "--cmaes-seeds", "1", "--shifted-seeds", "1", "--dim", "2",
                 "--n-agents", "5", "--n-iter", "2", "--history-every", "1", "--no-progress"],
}


@contextlib.contextmanager
def _durable_steps(on_step):
    """Within: every durable step first calls ``on_step()``."""
    originals = {name: getattr(os, name) for name in DURABLE}

    def wrapped(original):
        def step(*args, **kwargs):
            on_step()
            return original(*args, **kwargs)
        return step

    for name, original in originals.items():
        setattr(os, name, wrapped(original))
    try:
        yield
    finally:
        for name, original in originals.items():
            setattr(os, name, original)


def _quiet_main(argv) -> int:
    with open(os.devnull, "w") as null, contextlib.redirect_stderr(null), contextlib.redirect_stdout(null):
        return main(argv)


def _child(argv, at: int, block: int | None = None) -> int:
    """Fork a child that runs ``argv`` and is killed at its ``at``-th durable step (or, with ``block`` a pipe's
    read end, waits there for one byte and goes on); return its pid."""
    pid = os.fork()
    if pid:
        return pid
    try:                                                   # the child: never returns into pytest
        count = [0]

        def on_step():
            count[0] += 1
            if count[0] == at:
                if block is None:
                    os._exit(KILLED)
                os.read(block, 1)

        with _durable_steps(on_step):
            rc = _quiet_main(argv)
        os._exit(rc)
    except BaseException:
        os._exit(3)


def _wait(pid) -> int:
    _, status = os.waitpid(pid, 0)
    return os.waitstatus_to_exitcode(status)


def _tables(out: Path) -> dict:
    return {p.name: p.read_bytes() for p in sorted(out.glob("*.csv"))}


def _check_vouched(out: Path, reference: dict):
    """Every registered table loads through its checked reader; each provenance vouches for its files as
    they are; no journal, marker or temporary file is left."""
    assert _tables(out) == reference
    for name in reference:
        if name in tables.TABLES:
            tables.load(out / name)
            spec = tables.TABLES[name]
            if spec.provenance is not None:
                assert tables.provenance(out / name)[VOUCHES][name] == describe_file(out / name)
    assert not [p.name for p in out.iterdir() if p.name.startswith(".") and not p.name.endswith(".lock")]


@pytest.fixture
def cached_reproduce(monkeypatch):
    """``reproduce`` computes once per test and returns the same tables after: the durable steps, all in
    the writing of the results, are those of the real command (the figures' sampled responses cut to 40
    rows: the same files and steps, fewer bytes to write)."""
    import tsompc.reproduce as rep

    original, cache = rep.reproduce, {}

    def cached(*args, **kwargs):
        if "tables" not in cache:
            cache["tables"] = {k: v.head(40) if k.startswith("fig") else v for k, v in original(*args, **kwargs).items()}
        return {k: v.copy() for k, v in cache["tables"].items()}

    monkeypatch.setattr(rep, "reproduce", cached)


def _sessions(out: Path, command: str) -> list:
    if command in ("study", "robots"):
        record = json.loads(next(out.glob("*_provenance.json")).read_text())
        return [s["status"] for s in record["sessions"]]
    return []


@pytest.mark.parametrize("command", list(COMMANDS))
def test_a_command_killed_at_any_durable_step_ends_as_an_uninterrupted_run(tmp_path, command, request):
    if command == "reproduce":
        request.getfixturevalue("cached_reproduce")
    argv = COMMANDS[command]
    reference_dir = tmp_path / "reference"
    steps = [0]
    with _durable_steps(lambda: steps.__setitem__(0, steps[0] + 1)):
        assert _quiet_main([argv[0], "--out", str(reference_dir), *argv[1:]]) == 0
    reference = _tables(reference_dir)
    assert steps[0] >= 8 and reference
    for k in range(1, steps[0] + 1):
        out = tmp_path / f"killed-at-{k}"
        run = [argv[0], "--out", str(out), *argv[1:]]
        assert _wait(_child(run, k)) == KILLED, f"{command}: the child did not reach durable step {k}"
        assert _quiet_main(run) == 0, f"{command}: the run after a kill at step {k} failed"
        _check_vouched(out, reference)
        sessions = _sessions(out, command)
        if sessions:     # the killed session, if recorded, stays "running" (or "completed" when killed after it)
            assert sessions[-1] == "completed" and set(sessions[:-1]) <= {"running", "completed"}, (k, sessions)


@pytest.mark.parametrize("command", ["study", "robots"])
def test_a_second_writer_arriving_mid_merge_loses_nothing(tmp_path, command):
    argv = COMMANDS[command]
    reference_dir = tmp_path / "reference"
    assert _quiet_main([argv[0], "--out", str(reference_dir), *argv[1:]]) == 0
    reference = _tables(reference_dir)
    for k in (3, 6, 9, 12):                      # steps inside the first merges and the last
        out = tmp_path / f"second-at-{k}"
        run = [argv[0], "--out", str(out), *argv[1:]]
        r, w = os.pipe()
        first = _child(run, k, block=r)
        import time

        time.sleep(0.3)                          # the first holds the lock at step k (or has finished)
        second = _child(run, 0)                  # a full run; waits for the lock
        time.sleep(0.3)
        os.write(w, b"x")
        assert _wait(first) == 0 and _wait(second) == 0, k
        os.close(r), os.close(w)
        _check_vouched(out, reference)
        assert _sessions(out, command) == ["completed", "completed"]


if __name__ == "__main__":                       # pragma: no cover
    sys.exit(pytest.main([__file__, "-q"]))
