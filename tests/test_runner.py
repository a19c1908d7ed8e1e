"""The experiment spine (tsompc.runner): engines, per-unit records, concurrent writers, interrupts."""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pandas as pd
import pytest

from tsompc import runner
from tsompc.cli import main
from tsompc.fair import FAIR_FILE, fair_store, load_fair

BOOK_DATA = Path(__file__).resolve().parents[1] / "book" / "data"
ROOT = Path(__file__).resolve().parents[1]
SMALL = ["--seeds", "1", "--controllers", "ctc", "--n-agents", "4", "--n-iter", "2", "--no-progress"]


def _study(out, *extra):
    return main(["study", "--out", str(out), "--optimizers", "tso", "random", *SMALL, *extra])


def _cli(*args) -> subprocess.Popen:
    env = {**os.environ, "OPENBLAS_NUM_THREADS": "1", "OMP_NUM_THREADS": "1", "PYTHONPATH": str(ROOT)}
    return subprocess.Popen([sys.executable, "-m", "tsompc", *map(str, args)], env=env, stdout=subprocess.PIPE,
                            stderr=subprocess.PIPE, text=True)


# --------------------------------------------------------------------------------------
# engines
def test_the_rows_are_the_same_serially_on_loky_and_on_a_dask_local_cluster(tmp_path):
    """The issue's example: a dask LocalCluster gives the rows of loky and of a serial run, byte for byte."""
    outs = {name: tmp_path / name for name in ("serial", "loky", "dask")}
    assert _study(outs["serial"]) == 0
    assert _study(outs["loky"], "--backend", "loky", "--jobs", "2") == 0
    assert _study(outs["dask"], "--backend", "dask", "--jobs", "2") == 0     # two worker processes
    for name in ("loky", "dask"):
        for file in ("study.csv", "study_convergence.csv"):
            assert (outs[name] / file).read_bytes() == (outs["serial"] / file).read_bytes(), (name, file)
    session = json.loads((outs["dask"] / "study_provenance.json").read_text())["sessions"][0]
    assert session["engine"] == {"backend": "dask", "jobs": 2, "jobs_requested": 2, "scheduler": None}
    assert session["status"] == "completed" and session["units_done"] == 2


def test_a_running_dask_scheduler_is_used_at_its_address(tmp_path):
    from distributed import LocalCluster

    with LocalCluster(n_workers=1, threads_per_worker=1, processes=True, dashboard_address=None) as cluster:
        assert _study(tmp_path / "d", "--backend", "dask", "--scheduler", cluster.scheduler_address) == 0
    assert _study(tmp_path / "s") == 0
    assert (tmp_path / "d" / "study.csv").read_bytes() == (tmp_path / "s" / "study.csv").read_bytes()


def test_execute_yields_every_key_once_on_every_backend():
    for backend, jobs in (("loky", 1), ("loky", 2), ("threading", -1)):
        got = sorted(runner.execute(divmod, [(7, 2), (9, 4), (5, 5)], jobs=jobs, backend=backend))
        assert got == [((5, 5), (1, 0)), ((7, 2), (3, 1)), ((9, 4), (2, 1))]
    assert list(runner.execute(divmod, [], jobs=2)) == []


@pytest.mark.parametrize("kwargs, match", [
    ({"backend": "bogus"}, "backend must be one of loky, threading, dask; got 'bogus'"),
    ({"jobs": 0}, r"jobs must be an integer >= 1, or -1 for all cores; got 0"),
    ({"jobs": True}, r"jobs must be an integer"),
    ({"jobs": 1.5}, r"jobs must be an integer"),
    ({"scheduler": "tcp://h:1"}, "needs backend dask"),
    ({"backend": "dask", "scheduler": " "}, "scheduler must be a dask scheduler address"),
])
def test_a_bad_engine_is_refused_before_anything_runs(kwargs, match):
    with pytest.raises(ValueError, match=match):
        runner.check_engine(**kwargs)
    with pytest.raises(ValueError, match=match):
        list(runner.execute(divmod, [(1, 1)], **kwargs))


def _pid(*key):
    return os.getpid()


def test_an_unreachable_scheduler_is_one_line_and_exit_2_within_seconds_and_records_no_session(tmp_path):
    """Issue 25: it waited 31-33 s, printed a 67-line traceback, exited 1 and recorded a failed session."""
    from tsompc.cli import _parser

    assert runner.CONNECT_TIMEOUT <= 5
    out = tmp_path / "d"
    t0 = time.monotonic()
    p = _cli("study", "--out", out, "--optimizers", "tso", *SMALL, "--backend", "dask", "--scheduler",
             "tcp://127.0.0.1:1")
    _, err = p.communicate(timeout=60)
    elapsed = time.monotonic() - t0
    assert p.returncode == 2, err
    assert elapsed < 10, elapsed
    lines = err.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("error: --scheduler 'tcp://127.0.0.1:1'"), err
    assert f"within {runner.CONNECT_TIMEOUT:g} s" in lines[0]
    assert not (out / "study_provenance.json").exists() and not list(out.glob("*.csv"))
    sub = _parser()._subparsers._group_actions[0].choices["study"]
    assert f"does not answer within {runner.CONNECT_TIMEOUT:g} s" in " ".join(sub.format_help().split())


def test_jobs_are_capped_at_the_units_and_the_cores(tmp_path, monkeypatch):
    """--jobs 10 on 3 units on 2 cores starts at most 2 workers, and the session records 2."""
    monkeypatch.setattr(runner, "_cores", lambda: 2)
    assert runner.effective_jobs(10, 3) == 2 and runner.effective_jobs(-1, 3) == 2
    assert runner.effective_jobs(10, 1) == 1 and runner.effective_jobs(2, 0) == 1
    assert runner.effective_jobs(10, 3, "threading") == 2 and runner.effective_jobs(10, 3, "dask") == 2
    assert runner.effective_jobs(10, 3, "dask", "tcp://h:1") == 3 and runner.effective_jobs(-1, 3, "dask", "tcp://h:1") == -1
    pids = {pid for _, pid in runner.execute(_pid, [(i,) for i in range(3)], jobs=10, backend="loky")}
    assert 1 <= len(pids) <= 2 and os.getpid() not in pids
    out = tmp_path / "s"
    assert main(["study", "--out", str(out), "--optimizers", "tso", "random", "gwo", *SMALL, "--jobs", "10"]) == 0
    session = json.loads((out / "study_provenance.json").read_text())["sessions"][0]
    assert session["engine"] == {"backend": "loky", "jobs": 2, "jobs_requested": 10, "scheduler": None}
    assert session["status"] == "completed" and session["units_done"] == 3


def _cmdline(proc) -> str:
    import psutil

    try:
        return " ".join(proc.cmdline())
    except psutil.Error:                          # ended, or a zombie
        return ""


def _loky_children(proc=None) -> list:
    import psutil

    return [c for c in (proc or psutil.Process()).children(recursive=True) if "popen_loky" in _cmdline(c)]


def test_loky_workers_end_with_the_run_on_every_exit_path(tmp_path):
    """A command's workers end when it does; a run that raised or was interrupted kills its workers at once;
    a run of the API (or an in-process cli.main) that ended normally keeps them for the next (they are idle,
    and end with the process)."""
    import psutil

    before = {c.pid for c in _loky_children()}
    assert sorted(k for k, _ in runner.execute(divmod, [(7, 2), (9, 4), (5, 5)], jobs=2)) == [(5, 5), (7, 2), (9, 4)]
    kept = [c for c in _loky_children() if c.pid not in before]
    from tsompc.cli import entry                          # the command line's entry point (python -m tsompc)

    assert entry(["study", "--out", str(tmp_path / "s"), "--optimizers", "tso", "random", *SMALL, "--jobs", "2"]) == 0
    psutil.wait_procs(kept, timeout=10)
    left = [c for c in _loky_children() if c.pid not in before]
    assert not left, [_cmdline(c) for c in left]

    def interrupted():
        for _ in runner.execute(time.sleep, [(0.1,), (5.0,), (5.0,)], jobs=2):
            raise KeyboardInterrupt                                     # Ctrl-C in the parent

    for exc, run in ((ZeroDivisionError, lambda: list(runner.execute(divmod, [(7, 0), (9, 0), (5, 0)], jobs=2))),
                     (KeyboardInterrupt, interrupted)):
        with pytest.raises(exc):
            run()
        psutil.wait_procs([c for c in _loky_children() if c.pid not in before], timeout=10)
        left = [c for c in _loky_children() if c.pid not in before]
        assert not left, (exc, [_cmdline(c) for c in left])


def test_loky_workers_do_not_outlive_a_parent_killed_by_sigkill(tmp_path):
    """SIGKILL of the study's process once its 2 loky workers compute (each run takes ~30 s): they end
    within seconds (each watches its parent), not when their run is done."""
    import psutil

    args = ["study", "--out", tmp_path / "k", "--seeds", "2", "--optimizers", "tso", "--controllers", "ctc",
            "--n-agents", "30", "--n-iter", "100", "--no-progress", "--jobs", "2"]
    p = _cli(*args)
    parent = psutil.Process(p.pid)
    deadline, workers = time.monotonic() + 120, []
    while time.monotonic() < deadline:
        assert p.poll() is None, p.communicate()
        workers = _loky_children(parent)
        if len(workers) >= 2 and (tmp_path / "k" / "study_provenance.json").exists():
            break
        time.sleep(0.1)
    assert len(workers) >= 2
    time.sleep(1.0)                                                      # the workers are computing
    everyone = parent.children(recursive=True)
    p.send_signal(signal.SIGKILL)
    p.wait(timeout=30)
    t0 = time.monotonic()
    _, alive = psutil.wait_procs(everyone, timeout=15)
    alive = [c for c in alive if c.is_running() and c.status() != psutil.STATUS_ZOMBIE]
    assert not alive, [(c.pid, _cmdline(c)) for c in alive]
    assert time.monotonic() - t0 < 15


def test_jobs_minus_one_is_accepted_by_every_long_command(tmp_path):
    assert _study(tmp_path / "a", "--jobs", "-1") == 0
    assert len(pd.read_csv(tmp_path / "a" / "study.csv")) == 2


# --------------------------------------------------------------------------------------
# the store: records, merges, concurrent writers
def test_merging_records_into_a_csv_gives_the_committed_file_byte_for_byte(tmp_path):
    """The fair study's committed CSV, split into a stored part and one record per run in shuffled
    order, merges back into the same bytes (the format and order of the store are the CSV's)."""
    committed = (BOOK_DATA / FAIR_FILE).read_bytes()
    runs = load_fair(BOOK_DATA / FAIR_FILE)
    store = fair_store(tmp_path)
    part = runs.sample(frac=0.95, random_state=1)
    (tmp_path / FAIR_FILE).write_text(part.to_csv(index=False, lineterminator="\n"))
    rest = runs.drop(part.index).sample(frac=1.0, random_state=2)
    for i in range(len(rest)):
        row = rest.iloc[[i]]
        store.put(tuple(row[list(store.key)].iloc[0]), {"runs": row})
    store.put(tuple(rest.iloc[0][list(store.key)]), {"runs": rest.iloc[[0]]})   # a unit computed twice
    assert len(list(store.journal.glob("*.json"))) == len(rest) + 1
    merged = store.merge()["runs"]
    assert (tmp_path / FAIR_FILE).read_bytes() == committed
    assert len(merged) == len(runs) and not store.journal.exists()
    assert store.done() == set(map(tuple, runs[list(store.key)].to_numpy(dtype=object).tolist()))


def test_a_damaged_record_or_provenance_is_reported_with_its_file(tmp_path):
    store = fair_store(tmp_path)
    store.journal.mkdir()
    (store.journal / "x.json").write_text('{"key": [')
    with pytest.raises(ValueError, match=r"x\.json: a damaged record"):
        store.merge()
    (store.journal / "x.json").unlink()
    (tmp_path / store.provenance).write_text("{not json")
    with pytest.raises(ValueError, match=r"fair_study_provenance\.json: not a readable JSON file"):
        store.read_provenance()


def test_a_truncated_csv_is_reported_with_its_file_and_line(tmp_path):
    assert _study(tmp_path) == 0
    path = tmp_path / "study.csv"
    text = path.read_text()
    path.write_text(text[: text.rindex(",", 0, len(text) - 40)])           # cut inside the last row
    with pytest.raises(ValueError, match=r"study\.csv: line 3, the last, has no line end"):
        from tsompc.study import load_runs
        load_runs(path)
    assert _study(tmp_path) == 2


def test_two_studies_at_once_on_one_directory_keep_every_row_and_both_sessions(tmp_path):
    """The issue's case: two processes with different optimizers write to one --out at the same time."""
    args = ["study", "--out", tmp_path, "--seeds", "3", "--controllers", "ctc", "--n-agents", "6", "--n-iter", "3",
            "--no-progress"]
    a = _cli(*args, "--optimizers", "tso", "gwo")
    b = _cli(*args, "--optimizers", "random", "sbo")
    for p in (a, b):
        _, err = p.communicate(timeout=300)
        assert p.returncode == 0, err
    runs = pd.read_csv(tmp_path / "study.csv")
    assert runs.groupby("optimizer").size().to_dict() == {"gwo": 3, "random": 3, "sbo": 3, "tso": 3}
    curves = pd.read_csv(tmp_path / "study_convergence.csv")
    assert set(map(tuple, curves[["optimizer", "replicate"]].drop_duplicates().to_numpy().tolist())) == \
        set(map(tuple, runs[["optimizer", "replicate"]].to_numpy().tolist()))
    record = json.loads((tmp_path / "study_provenance.json").read_text())
    assert sorted(s["units_done"] for s in record["sessions"]) == [6, 6]
    assert {s["status"] for s in record["sessions"]} == {"completed"}
    assert record["optimizers"] == ["tso", "gwo", "sbo", "random"] and not (tmp_path / ".study.records").exists()
    alone = tmp_path / "alone"
    assert main(["study", "--out", str(alone), *[str(x) for x in args[3:]],
                 "--optimizers", "tso", "gwo", "random", "sbo"]) == 0
    assert (alone / "study.csv").read_bytes() == (tmp_path / "study.csv").read_bytes()


@pytest.mark.parametrize("sig", [signal.SIGINT, signal.SIGKILL])
def test_a_killed_study_resumes_and_loses_only_the_runs_under_way(tmp_path, sig):
    """SIGINT: the session is closed as interrupted (exit 130); SIGKILL: it stays "running". Either
    way the records of the finished runs are kept and the next run completes the same files."""
    args = ["study", "--out", tmp_path / "k", "--seeds", "4", "--optimizers", "tso", "--controllers", "ctc",
            "--n-agents", "30", "--n-iter", "8", "--no-progress"]
    p = _cli(*args)
    journal, csv = tmp_path / "k" / ".study.records", tmp_path / "k" / "study.csv"
    deadline = time.monotonic() + 120
    while not (journal.is_dir() and any(journal.glob("*.json"))) and time.monotonic() < deadline:
        assert p.poll() is None, p.communicate()
        time.sleep(0.05)
    p.send_signal(sig)
    _, err = p.communicate(timeout=60)
    assert p.returncode == (130 if sig == signal.SIGINT else -signal.SIGKILL), err
    record = json.loads((tmp_path / "k" / "study_provenance.json").read_text())
    assert record["sessions"][0]["status"] == ("interrupted" if sig == signal.SIGINT else "running")
    if sig == signal.SIGINT:
        assert csv.exists() and len(pd.read_csv(csv)) >= 1          # merged on the way out
    assert main([str(a) for a in args]) == 0
    assert main(["study", "--out", str(tmp_path / "whole"), *[str(a) for a in args[3:]]]) == 0
    assert csv.read_bytes() == (tmp_path / "whole" / "study.csv").read_bytes()
    sessions = json.loads((tmp_path / "k" / "study_provenance.json").read_text())["sessions"]
    assert len(sessions) == 2 and sessions[1]["status"] == "completed" and sessions[1]["units_done"] < 4


def test_a_failing_unit_ends_its_session_as_failed_not_interrupted(tmp_path, monkeypatch, capsys):
    import tsompc.study as study

    def broken(*args, **kwargs):
        raise ValueError("a unit that cannot run")

    monkeypatch.setattr(study, "run_one", broken)
    assert _study(tmp_path) == 2
    assert "a unit that cannot run" in capsys.readouterr().err
    session = json.loads((tmp_path / "study_provenance.json").read_text())["sessions"][0]
    assert session["status"] == "failed" and "a unit that cannot run" in session["error"]


# --------------------------------------------------------------------------------------
# reproduce: checked first, written atomically
def test_reproduce_refuses_a_file_or_unwritable_out_before_computing(tmp_path, capsys):
    (tmp_path / "f").write_text("x")
    t0 = time.perf_counter()
    assert main(["reproduce", "--out", str(tmp_path / "f"), "--no-progress"]) == 2
    assert main(["reproduce", "--out", str(tmp_path / "f" / "sub"), "--no-progress"]) == 2
    assert time.perf_counter() - t0 < 30              # nothing was computed (the full run takes minutes)
    err = capsys.readouterr().err
    assert "--out must be a directory" in err and "is not a writable directory" in err


def test_an_interrupted_write_leaves_no_provenance_vouching_for_the_files(tmp_path, monkeypatch):
    from tsompc.cli import write_results

    tables = {"a": pd.DataFrame({"x": [1.0, 2.0]}), "b": pd.DataFrame({"y": [3]})}
    write_results(tables, tmp_path, {"what": "first"})
    record = json.loads((tmp_path / "provenance.json").read_text())
    import hashlib
    assert record["vouches"]["a.csv"]["sha256"] == hashlib.sha256((tmp_path / "a.csv").read_bytes()).hexdigest()
    assert record["vouches"]["a.csv"]["rows"] == 2 and record["vouches"]["b.csv"]["dtypes"] == {"y": "int"}
    original, calls = runner.atomic_write, []

    def dies_on_the_second(path, data):
        calls.append(path)
        if len(calls) == 2:
            raise KeyboardInterrupt
        original(path, data)

    monkeypatch.setattr(runner, "atomic_write", dies_on_the_second)
    with pytest.raises(KeyboardInterrupt):
        write_results({"a": pd.DataFrame({"x": [5.0]}), "b": pd.DataFrame({"y": [6]})}, tmp_path, {"what": "second"})
    assert not (tmp_path / "provenance.json").exists()
    assert pd.read_csv(tmp_path / "a.csv")["x"].tolist() == [5.0]          # whole, never half-written
    assert pd.read_csv(tmp_path / "b.csv")["y"].tolist() == [3]
    assert not list(tmp_path.glob(".*.tmp"))


# --------------------------------------------------------------------------------------
# packaging
def test_version_names_the_commit():
    p = subprocess.run([sys.executable, "-m", "tsompc", "--version"], capture_output=True, text=True, timeout=60,
                       cwd=ROOT, env={**os.environ, "PYTHONPATH": str(ROOT)})
    assert p.returncode == 0, p.stderr
    head = subprocess.run(["git", "-C", str(ROOT), "rev-parse", "HEAD"], capture_output=True, text=True).stdout.strip()
    import tsompc
    assert p.stdout.startswith(f"tsompc {tsompc.__version__} (commit {head}")
    assert f"+g{head[:9]}" in tsompc.__version__


def test_help_is_plain_text_with_examples_and_imports_no_numerical_stack():
    code = ("import sys, contextlib, io\n"
            "from tsompc.cli import main\n"
            "buf = io.StringIO()\n"
            "with contextlib.redirect_stdout(buf):\n"
            "    for args in (['--help'], ['study', '--help'], ['reproduce', '--help']):\n"
            "        try:\n"
            "            main(args)\n"
            "        except SystemExit:\n"
            "            pass\n"
            "print(buf.getvalue())\n"
            "print('LOADED', sorted(m for m in ('numpy', 'numba', 'cvxpy', 'pandas', 'scipy') if m in sys.modules))\n")
    p = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=60,
                       env={**os.environ, "PYTHONPATH": str(ROOT)})
    assert p.returncode == 0, p.stderr
    assert p.stdout.strip().endswith("LOADED []")
    assert "``" not in p.stdout and ":func:" not in p.stdout and ":mod:" not in p.stdout
    assert p.stdout.count("examples:") >= 2 and "--backend dask" in p.stdout and "--scheduler" in p.stdout


def test_provenance_lists_every_installed_distribution():
    found = runner.installed_distributions()
    assert {"numpy", "pandas", "cvxpy", "joblib", "dask", "distributed", "tsompc"} <= {k.lower() for k in found}
    import numpy as np
    assert found.get("numpy") == np.__version__


def test_one_seed_rule_for_every_study():
    import numpy as np

    from tsompc.fair import fair_seed
    from tsompc.fronts import front_seed
    from tsompc.study import run_seed

    def rule(root, key):
        return int(np.random.SeedSequence(root, spawn_key=key).generate_state(1, np.uint32)[0])

    assert run_seed(2022, "hho", "mpc", 7) == runner.unit_seed(2022, (2, 1, 7)) == rule(2022, (2, 1, 7))
    assert run_seed(2022, "hho", "mpc", 7, "log") == rule(2022, (2, 1, 7, 2))
    assert fair_seed(2022, "de", "ctc", "itae", 3) == rule(2022, (6, 0, 3, 3, 1))
    assert front_seed(2022, "mpc", 4) == rule(2022, (4, 1, 4))
    from tsompc.protocol import trial_seed
    assert trial_seed(2022, "MO-CTC", 3) == rule(2022, (2, 3))
    for bad in ((-1, (1,)), (1, (1, -2)), (1, (True,)), (1.5, (1,))):
        with pytest.raises(ValueError, match="root_seed must be|a seed key must be"):
            runner.unit_seed(*bad)


def test_reproduce_and_validate_refuse_another_runs_out_before_computing(tmp_path, capsys):
    """One guard for every output directory: the provenance of another configuration in --out is refused
    in one line before anything is computed, unless --force; the same configuration is redone."""
    (tmp_path / "provenance.json").write_text(json.dumps({"config_id": "0123456789ab"}))
    t0 = time.perf_counter()
    assert main(["reproduce", "--out", str(tmp_path), "--trials", "1", "--n-agents", "4", "--n-iter", "2",
                 "--no-progress"]) == 2
    (tmp_path / "optim_validation_provenance.json").write_text(json.dumps({"protocol": {"d": 5}}))
    assert main(["validate", "--out", str(tmp_path), "--seeds", "1", "--dim", "2", "--n-agents", "5",
                 "--n-iter", "2", "--no-progress"]) == 2
    assert time.perf_counter() - t0 < 5                      # refused before computing
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 2 and all("holds the results of another run" in e and "--force" in e for e in err)
    assert "config_id 0123456789ab" in err[0] and "protocol {'d': 5}" in err[1]
    assert main(["validate", "--out", str(tmp_path), "--seeds", "1", "--cmaes-seeds", "1", "--shifted-seeds", "1",
                 "--dim", "2", "--n-agents", "5", "--n-iter", "2", "--no-progress", "--force"]) == 0
    assert main(["validate", "--out", str(tmp_path), "--seeds", "1", "--cmaes-seeds", "1", "--shifted-seeds", "1",
                 "--dim", "2", "--n-agents", "5", "--n-iter", "2", "--no-progress"]) == 0        # the same: redone


def _history_store(out):
    def read(name, path):
        return runner.read_csv(path, ["unit", "flag", "count", "x"], complete=["unit"], key=["unit"],
                               provenance="h_provenance.json")

    return runner.Store(out, tables={"runs": "h.csv"}, columns={"runs": ["unit", "flag", "count", "x"]},
                        key=("unit",), read=read, order=lambda name, df: df.sort_values("unit"),
                        provenance="h_provenance.json")


def _unit(u):
    """A unit's row: the flag is missing for units 0 and 1 (e.g. a tracking run that was not made), a bool
    for the others; the count missing for unit 2."""
    return {"runs": pd.DataFrame([{"unit": u, "flag": None if u < 2 else bool(u % 2), "count": None if u == 2 else u,
                                   "x": 0.1 * u}])}


def test_the_bytes_of_a_table_do_not_depend_on_the_sessions_history(tmp_path):
    """One session, a session killed after the first units and resumed, and a study extended unit by unit
    write the same bytes (a column that one session read back empty, float NaN, no longer turns another
    session's True/False into 1.0/0.0)."""
    def run(out, batches):
        store = _history_store(out)
        for batch in batches:
            for u in batch:
                store.put((u,), _unit(u))
            store.merge()
        return (out / "h.csv").read_bytes()

    one = run(tmp_path / "one", [range(5)])
    resumed = run(tmp_path / "resumed", [range(2), range(2, 5)])
    extended = run(tmp_path / "extended", [[u] for u in range(5)])
    reverse = run(tmp_path / "reverse", [[4, 3], [2, 1, 0]])
    assert one == resumed == extended == reverse
    assert one.splitlines()[1:4] == [b"0,,0.0,0.0", b"1,,1.0,0.1", b"2,False,,0.2"]    # bools stay True/False
