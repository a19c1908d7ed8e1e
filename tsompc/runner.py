"""One runner for every long computation: work units, a parallel engine, results that survive.

A study is a set of **work units**, each named by its key (a factorial run is
``(optimizer, controller, replicate)``, a fair run adds the objective, a front is
``(controller, seed)``) and computed from a seed derived from that key alone, so a unit's result
does not depend on which other units ran, where, or in which order.  :func:`run_units` computes
the units that its :class:`Store` does not hold yet:

- **Engine.**  Units go through ``joblib.Parallel`` inside ``joblib.parallel_config``
  (:func:`engine`): ``backend="loky"`` (worker processes on this machine, the default),
  ``"threading"``, or ``"dask"``: a running ``dask.distributed`` scheduler at ``scheduler`` (an
  address such as ``tcp://10.0.0.5:8786``, e.g. one that ``dask-jobqueue`` started on Slurm or
  PBS), or without an address a ``LocalCluster`` of ``jobs`` single-threaded worker processes.
  ``jobs=-1`` takes every core (loky, threading) or every worker of the cluster (dask); ``jobs`` is
  capped at the units to run and, on this machine, at the cores (:func:`effective_jobs`; the session
  records both).  A scheduler that does not answer within :data:`CONNECT_TIMEOUT` s is refused
  (:class:`EngineError`) before any session is recorded; loky's workers end with the run, also when
  it is interrupted, and when its process is killed (each worker watches its parent).
- **Records.**  Each finished unit is written at once to its own file in the store's journal,
  ``DIR/.<stem>.records/`` (a temporary file and a rename, so a record is whole or absent), and
  the CSV files are merged from the journal under a lock (``DIR/.<stem>.lock``, ``fcntl.flock``):
  at the start, every ``merge_every`` seconds and at the end.  A run killed by SIGKILL loses only
  the units under way; its records are merged by the next run.  Two processes on one directory
  (say, different optimizers on two machines sharing a disk) lose nothing: each adds records,
  each merge takes the CSV *and* every record under the lock.  A unit computed twice (both
  processes asked for it) is stored once; by the seed rule both copies are the same.
- **Sessions.**  Every invocation is a session of the provenance file, added when it starts
  (``"status": "running"``) and completed when it ends (``"completed"`` or ``"interrupted"``;
  a session killed by SIGKILL stays ``"running"``, which is what is known of it), read and
  rewritten under the lock, so concurrent sessions are all kept; a unit that raised ends its
  session as ``"failed"`` with the error.  SIGTERM is handled as Ctrl-C.

The merged CSV files are sorted by the store's order, so a study's files are byte-identical
however it was run: serially, on loky workers, on a dask cluster, in one session or many.
"""

from __future__ import annotations

import contextlib
import contextvars
import fcntl
import functools
import hashlib
import json
import os
import re
import signal
import socket
import sys
import tempfile
import time
import uuid
from dataclasses import dataclass, field
from functools import partial
from pathlib import Path
from typing import Callable

import numpy as np
import pandas as pd

from .names import BACKENDS

__all__ = ["BACKENDS", "unit_seed", "resolve_jobs", "effective_jobs", "EngineError", "CONNECT_TIMEOUT", "check_engine",
           "engine", "execute", "Store", "run_units", "prepare_out", "atomic_write", "read_json", "read_csv",
           "installed_distributions", "shutdown_workers", "VOUCHES", "describe_file", "vouches", "unvouched", "write_tables", "guard_out",
           "sweep_litter"]


# ------------------------------------------------------------------------------------------
# The seed rule
def unit_seed(root_seed: int, key) -> int:
    """The one seed rule of every study: ``SeedSequence(root_seed, spawn_key=key).generate_state(1,
    uint32)[0]``, ``key`` a tuple of integers >= 0 that names the unit (positions in the name lists
    of :mod:`tsompc.names`, the replicate, and a tag per study: none for the factorial study and
    the tuning trials, ``(.., 1)`` and ``(.., 2)`` for its mirrored and log boxes, ``(.., 3, k)``
    for the fair study, ``(4, ..)`` for the fronts), so a unit's seed depends on its key alone."""
    if isinstance(root_seed, (bool, np.bool_)) or not isinstance(root_seed, (int, np.integer)) or root_seed < 0:
        raise ValueError(f"root_seed must be an integer >= 0; got {root_seed!r}")
    key = tuple(key)
    if not all(isinstance(k, (int, np.integer)) and not isinstance(k, (bool, np.bool_)) and k >= 0 for k in key):
        raise ValueError(f"a seed key must be a tuple of integers >= 0; got {key!r}")
    return int(np.random.SeedSequence(int(root_seed), spawn_key=tuple(int(k) for k in key))
               .generate_state(1, np.uint32)[0])


# ------------------------------------------------------------------------------------------
# Checks made before any computation
def resolve_jobs(jobs, prefix: str = "") -> int:
    """``jobs`` as joblib takes it: an integer >= 1, or -1 for every core (worker)."""
    if isinstance(jobs, (bool, np.bool_)) or not isinstance(jobs, (int, np.integer)) or not (jobs >= 1 or jobs == -1):
        raise ValueError(f"{prefix}jobs must be an integer >= 1, or -1 for all cores; got {jobs!r}")
    return int(jobs)


#: Seconds :func:`engine` waits for the dask scheduler at ``scheduler`` to answer before it gives up.
CONNECT_TIMEOUT = 3.0


class EngineError(ValueError):
    """The engine could not be started (e.g. no dask scheduler answers at ``scheduler``).

    Its message starts with the parameter's name, so that the command line can put ``--`` before it."""

    def __init__(self, parameter: str, text: str):
        super().__init__(f"{parameter} {text}")
        self.parameter, self.text = parameter, text


def _cores() -> int:
    """The cores of this machine (``os.cpu_count()``, 1 when unknown)."""
    return max(os.cpu_count() or 1, 1)


def effective_jobs(jobs, units: int, backend: str = "loky", scheduler: str | None = None) -> int:
    """The workers an engine starts for ``units`` units: ``jobs`` (-1: every core) capped at the units
    and, on this machine (loky, threading, a dask ``LocalCluster``), at the cores; at least 1.

    With a running dask scheduler the cluster's workers are used as they are: ``jobs`` is returned capped
    at the units only (``-1`` stays ``-1``, every worker)."""
    jobs = resolve_jobs(jobs)
    units = max(int(units), 1)
    if backend == "dask" and scheduler is not None:
        return jobs if jobs == -1 else min(jobs, units)
    cores = _cores()
    return max(1, min(cores if jobs == -1 else jobs, cores, units))


def check_engine(backend: str = "loky", jobs=1, scheduler: str | None = None, *, prefix: str = "") -> int:
    """Refuse bad ``jobs``, an unknown backend, a scheduler without dask, or dask not installed;
    return ``jobs``.  ``prefix`` ("--" on the command line) goes before the parameters' names."""
    jobs = resolve_jobs(jobs, prefix)
    if backend not in BACKENDS:
        raise ValueError(f"{prefix}backend must be one of {', '.join(BACKENDS)}; got {backend!r}")
    if scheduler is not None and backend != "dask":
        raise ValueError(f"{prefix}scheduler (a dask scheduler address) needs {prefix}backend dask; got {backend!r}")
    if scheduler is not None and (not isinstance(scheduler, str) or not scheduler.strip()):
        raise ValueError(f"{prefix}scheduler must be a dask scheduler address such as tcp://host:8786; "
                         f"got {scheduler!r}")
    if scheduler is not None:
        _probe(scheduler)
    if backend == "dask":
        try:
            import distributed  # noqa: F401
        except ImportError:
            raise ValueError("backend 'dask' needs dask.distributed: pip install 'tsompc[dask]'") from None
    return jobs


def _probe(scheduler: str, timeout: float = CONNECT_TIMEOUT) -> None:
    """Refuse at once a ``tcp://host:port`` scheduler address where nothing listens (a TCP connect within
    ``timeout`` s, before dask is even imported); other schemes are left to :func:`_connect`."""
    match = re.fullmatch(r"(?:tcp://)?\[?([^\]/]+?)\]?:(\d+)/?", scheduler.strip())
    if match is None:
        return
    try:
        socket.create_connection((match[1], int(match[2])), timeout=timeout).close()
    except OSError as exc:
        raise EngineError("scheduler", f"{scheduler!r}: no dask scheduler answered within {timeout:g} s "
                                       f"({exc.strerror or type(exc).__name__}); start one there (dask scheduler) "
                                       "or give another address") from None


def shutdown_workers() -> None:
    """End this process's loky workers, if any (``python -m tsompc`` calls it on every way out)."""
    _shutdown_loky()


def _shutdown_loky(kill_workers: bool = False) -> None:
    """Shut joblib's reusable loky executor down (its workers end), if one exists; never make one."""
    try:
        from joblib.externals.loky import reusable_executor
    except ImportError:                           # pragma: no cover - joblib always vendors loky
        return
    executor = reusable_executor._executor
    if executor is not None:
        with contextlib.suppress(Exception):
            executor.shutdown(wait=True, kill_workers=kill_workers)


def _connect(scheduler: str, timeout: float = CONNECT_TIMEOUT):
    """A ``distributed.Client`` of the scheduler at ``scheduler``, or :class:`EngineError` within about
    ``timeout`` seconds when none answers there (refused, unreachable, not a dask scheduler)."""
    from distributed import Client

    try:
        return Client(scheduler, timeout=f"{timeout:g}s")
    except (OSError, TimeoutError, ValueError, TypeError) as exc:
        why = str(exc).strip().splitlines()[0] if str(exc).strip() else type(exc).__name__
        if len(why) > 160:
            why = why[:157] + "..."
        raise EngineError("scheduler", f"{scheduler!r}: no dask scheduler answered within {timeout:g} s ({why}); "
                                       "start one there (dask scheduler) or give another address") from None


@contextlib.contextmanager
def engine(backend: str = "loky", jobs=1, scheduler: str | None = None):
    """A context in which ``joblib.Parallel()`` runs on ``backend``; yields a description of it.

    ``"dask"``: a ``distributed.Client`` of the scheduler at ``scheduler`` (which must answer within
    :data:`CONNECT_TIMEOUT` s, else :class:`EngineError`), or of a new ``LocalCluster`` of ``jobs``
    (all cores for -1) single-threaded worker processes, closed on exit.  ``"loky"``: joblib's reusable
    executor, kept for the next run of this process when the context ends normally (starting workers costs
    seconds), its workers killed when it ends by an exception or an interrupt; :func:`shutdown_workers`
    ends them (the command line does on every way out), and each worker ends by itself when its parent dies.
    """
    from joblib import parallel_config

    jobs = check_engine(backend, jobs, scheduler)
    if backend != "dask":
        interrupted = False
        try:
            with parallel_config(backend=backend, n_jobs=jobs):
                yield {"backend": backend, "jobs": jobs}
        except BaseException:
            interrupted = True
            raise
        finally:
            if backend == "loky" and interrupted:      # no worker goes on computing for a run that ended
                _shutdown_loky(kill_workers=True)
        return
    cluster = None
    if scheduler is None:
        from distributed import Client, LocalCluster

        cluster = LocalCluster(n_workers=_cores() if jobs == -1 else jobs, threads_per_worker=1,
                               processes=True, dashboard_address=None)
        client = Client(cluster)
    else:
        client = _connect(scheduler)
    try:
        with parallel_config(backend="dask", n_jobs=-1):
            yield {"backend": "dask", "jobs": jobs, "scheduler": scheduler or "LocalCluster",
                   "workers": len(client.scheduler_info().get("workers", {}))}
    finally:
        client.close()
        if cluster is not None:
            cluster.close()


_WATCHED: list = []


def _watch_parent(parent: int, every: float = 0.5) -> None:
    """In a loky worker: a daemon thread that ends this process once ``parent`` (the process that started
    the study) is gone, e.g. killed by SIGKILL, instead of computing on for minutes (loky itself only
    notices when the worker next talks to its parent)."""
    if _WATCHED or os.getpid() == parent:
        return
    import threading

    def watch():
        while True:
            if os.getppid() != parent:
                os._exit(1)
            time.sleep(every)

    _WATCHED.append(parent)
    threading.Thread(target=watch, name="tsompc-parent-watch", daemon=True).start()


def _keyed(fn, key, parent=None):
    if parent is not None:
        _watch_parent(parent)
    return key, fn(*key)


def _serial(backend: str, jobs: int, n_keys: int) -> bool:
    return backend != "dask" and (jobs == 1 or n_keys == 1)


def execute(fn: Callable, keys, *, jobs=1, backend: str = "loky", scheduler: str | None = None, _open=False):
    """Yield ``(key, fn(*key))`` for every key, in the order they finish.

    One key, or ``jobs == 1`` on loky or threading, runs here in this process (no workers);
    otherwise through :func:`engine` with ``jobs`` capped by :func:`effective_jobs` (``_open``: the
    caller holds the engine open already).  loky workers end when this process does.
    """
    keys = [tuple(k) for k in keys]
    jobs = check_engine(backend, jobs, scheduler)
    if not keys:
        return
    jobs = effective_jobs(jobs, len(keys), backend, scheduler)
    if _serial(backend, jobs, len(keys)):
        for key in keys:
            yield key, fn(*key)
        return
    from joblib import Parallel, delayed

    parent = os.getpid() if backend == "loky" else None
    with contextlib.nullcontext() if _open else engine(backend, jobs, scheduler):
        yield from Parallel(return_as="generator_unordered")(delayed(_keyed)(fn, key, parent) for key in keys)


# ------------------------------------------------------------------------------------------
# Files
def _litter_prefix(name: str) -> str:
    """The prefix of this process's temporary files in a results directory: ``.NAME~HOST~PID~``, so that
    the next run on the host can tell the litter of a killed process from a live writer's."""
    return f".{name}~{socket.gethostname()}~{os.getpid()}~"


def _alive(pid: int) -> bool:
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    except PermissionError:
        return True
    return True


def sweep_litter(out) -> list[Path]:
    """Delete the temporary files that killed processes of this host left in ``out`` and its stores'
    journals (a write probe, a half-written file before its rename); a live process's are kept.  Returns
    the files deleted."""
    host, gone = socket.gethostname(), []
    out = Path(out)
    for path in [*out.glob(".*~*~*~*"), *out.glob(".*.records/.*~*~*~*")]:       # and in the stores' journals
        parts = path.name.split("~")
        if len(parts) == 4 and parts[1] == host and parts[2].isdigit() and not _alive(int(parts[2])):
            with contextlib.suppress(FileNotFoundError):
                path.unlink()
                gone.append(path)
    return gone


def prepare_out(out) -> Path:
    """``out`` as a writable directory (made if missing), checked before any computation; the litter of
    killed runs in it is swept (:func:`sweep_litter`)."""
    out = Path(out)
    if out.exists() and not out.is_dir():
        raise ValueError(f"--out must be a directory; {out} is a file")
    try:
        out.mkdir(parents=True, exist_ok=True)
        fd, probe = tempfile.mkstemp(dir=out, prefix=_litter_prefix("write-probe"))
        os.close(fd)
        os.unlink(probe)
    except OSError as exc:
        raise ValueError(f"--out {out} is not a writable directory ({exc.strerror or exc})") from None
    sweep_litter(out)
    return out


def atomic_write(path, data: str | bytes) -> None:
    """Write ``path`` through a temporary file in its directory, fsync and a rename.

    A reader, a concurrent writer or an interrupted one never sees a partial file; the file gets
    the usual mode (0666 less the umask; mkstemp makes 0600).
    """
    path = Path(path)
    fd, tmp = tempfile.mkstemp(dir=path.parent, prefix=_litter_prefix(path.name), suffix=".tmp")
    try:
        with os.fdopen(fd, "wb") as fh:
            fh.write(data.encode() if isinstance(data, str) else data)
            fh.flush()
            os.fsync(fh.fileno())
        umask = os.umask(0)
        os.umask(umask)
        os.chmod(tmp, 0o666 & ~umask)
        os.replace(tmp, path)
    except BaseException:
        Path(tmp).unlink(missing_ok=True)
        raise


def read_json(path) -> dict:
    """A JSON file's object; ValueError naming the file when it is unreadable or not a JSON object."""
    path = Path(path)
    try:
        value = json.loads(path.read_text())
    except (OSError, UnicodeDecodeError, json.JSONDecodeError) as exc:
        raise ValueError(f"{path}: not a readable JSON file ({exc}); move it away or repair it") from None
    if not isinstance(value, dict):
        raise ValueError(f"{path}: expected a JSON object, got {type(value).__name__}")
    return value


#: The key of a provenance record under which it vouches for its files: ``{file name: {"rows": n,
#: "sha256": hex digest of the bytes, "dtypes": {column: "float" | "int" | "bool" | "str"}}}``.
VOUCHES = "vouches"

_TRUST_DISK = contextvars.ContextVar("tsompc_trust_disk", default=False)


@contextlib.contextmanager
def unvouched():
    """Within: the checked readers skip the comparison with the provenance's vouches (rows, SHA-256,
    dtypes) and keep every other check.  Only :class:`Store` uses it, to read its own tables after a
    merge that was stopped half-way (some tables already new, the provenance still old), which it then
    completes."""
    token = _TRUST_DISK.set(True)
    try:
        yield
    finally:
        _TRUST_DISK.reset(token)


def _kind(column: pd.Series) -> str:
    """The declared kind of a parsed CSV column: float, int, bool (True/False, missing allowed) or str."""
    if pd.api.types.is_bool_dtype(column):
        return "bool"
    if pd.api.types.is_integer_dtype(column):
        return "int"
    if pd.api.types.is_float_dtype(column):
        return "float"
    values = column.dropna()
    if len(values) and values.map(lambda v: isinstance(v, (bool, np.bool_))).all():
        return "bool"
    return "str"


def describe_file(path) -> dict:
    """What a provenance vouches for of the CSV file ``path``: its rows, SHA-256 and column kinds."""
    import io

    data = Path(path).read_bytes()
    frame = pd.read_csv(io.BytesIO(data))
    return {"rows": len(frame), "sha256": hashlib.sha256(data).hexdigest(),
            "dtypes": {str(c): _kind(frame[c]) for c in frame.columns}}


def vouches(out, files) -> dict:
    """``{file: describe_file(out / file)}`` for the files of ``files`` that exist."""
    out = Path(out)
    return {f: describe_file(out / f) for f in files if (out / f).exists()}


def _vouched_entry(path: Path, provenance) -> tuple[dict | None, Path | None]:
    if provenance is None or _TRUST_DISK.get():
        return None, None
    prov = Path(provenance)
    prov = prov if prov.is_absolute() or prov.parent != Path(".") else path.parent / prov
    if not prov.exists():
        return None, prov
    return read_json(prov).get(VOUCHES, {}).get(path.name), prov


def _bad_kind(column: pd.Series, kind: str) -> np.ndarray:
    """Positions of the values of ``column`` that are not of ``kind`` (missing values pass)."""
    present = column.notna().to_numpy()
    if kind in ("float", "int"):
        if pd.api.types.is_numeric_dtype(column) and not pd.api.types.is_bool_dtype(column):
            bad = np.zeros(len(column), bool)
        else:
            bad = present & pd.to_numeric(column, errors="coerce").isna().to_numpy()
        if kind == "int" and not bad.any():
            numbers = pd.to_numeric(column, errors="coerce").to_numpy(float)
            bad = present & (numbers != np.round(numbers))
        return bad
    if kind == "bool":
        return present & ~column.map(lambda v: isinstance(v, (bool, np.bool_))).to_numpy()
    return np.zeros(len(column), bool)


def read_csv(path, columns, complete=(), what: str = "results", key=None, provenance=None,
             require_provenance: bool = False, **kwargs) -> pd.DataFrame:
    """A CSV table of ``columns``, checked before anything reads it; ValueError naming the file and line.

    Checked: the file parses and ends with a line end (a truncated file does not); every line has as
    many fields as the header (a line cut inside its trailing columns does not); every column of
    ``columns`` is present; no ``complete`` column has a missing value; no two rows share the ``key``
    columns.  When the provenance record ``provenance`` (a path, or a file name beside ``path``) vouches
    for the file (:data:`VOUCHES`): its row count and SHA-256 are the recorded ones, and every value
    parses as its column's recorded kind (``fod = "abc"`` in a float column is refused at its line).
    ``require_provenance``: a file without its provenance is refused (the files of a command that writes
    its provenance last, :func:`write_tables`, and was stopped before it).
    """
    import csv
    import io

    path = Path(path)
    try:
        data = path.read_bytes()
        text = data.decode()
    except (OSError, UnicodeDecodeError) as exc:
        raise ValueError(f"{path}: not a readable {what} CSV ({exc})") from None
    if text and not text.endswith("\n"):
        raise ValueError(f"{path}: line {text.count(chr(10)) + 1}, the last, has no line end: a truncated {what} CSV")
    reader = csv.reader(io.StringIO(text))
    header, lines = next(reader, None), []
    if header is None:
        raise ValueError(f"{path}: not a readable {what} CSV (an empty file)")
    for record in reader:
        if len(record) != len(header):
            raise ValueError(f"{path}: line {reader.line_num} has {len(record)} of the {len(header)} fields of its "
                             f"header: a truncated or hand-edited {what} CSV")
        lines.append(reader.line_num)
    try:
        df = pd.read_csv(io.StringIO(text), **kwargs)
    except (pd.errors.ParserError, pd.errors.EmptyDataError, ValueError) as exc:
        raise ValueError(f"{path}: not a readable {what} CSV ({exc})") from None
    lines = np.asarray(lines if len(lines) == len(df) else np.arange(len(df)) + 2)
    missing = [c for c in columns if c not in df.columns]
    if missing:
        raise ValueError(f"{path}: not a {what} CSV; it lacks the columns {missing}")
    bad = df[list(complete)].isna().any(axis=1).to_numpy() if len(complete) else np.zeros(len(df), bool)
    if bad.any():
        line = int(lines[np.flatnonzero(bad)[0]])
        raise ValueError(f"{path}: line {line} is incomplete (missing {', '.join(complete)}): a truncated or "
                         "hand-edited file")
    entry, prov = _vouched_entry(path, provenance)
    if require_provenance and prov is not None and not prov.exists():
        raise ValueError(f"{path}: no provenance ({prov.name}) vouches for it: the run that wrote it was stopped "
                         "before it finished; run the command again")
    if entry is not None:
        for c, kind in entry.get("dtypes", {}).items():
            if c not in df.columns:
                raise ValueError(f"{path}: lacks the column {c!r} that its provenance {prov.name} vouches for")
            wrong = _bad_kind(df[c], kind)
            if wrong.any():
                i = int(np.flatnonzero(wrong)[0])
                raise ValueError(f"{path}: line {int(lines[i])}: {c} = {df[c].iloc[i]!r} is not a {kind} value "
                                 f"(its provenance {prov.name} records the column as {kind})")
    if key is not None and len(df):
        key = list(key)
        dup = df.duplicated(key, keep="first").to_numpy()
        if dup.any():
            group = df.groupby(key, dropna=False, sort=False).ngroup().to_numpy()     # missing values compare equal
            second = int(np.flatnonzero(dup)[0])
            first = int(np.flatnonzero(group == group[second])[0])
            raise ValueError(f"{path}: line {int(lines[second])} repeats the key "
                             f"{dict(zip(key, df[key].iloc[second].tolist()))} of line {int(lines[first])}: a row "
                             "stored twice")
    if entry is not None:
        if len(df) != entry["rows"]:
            raise ValueError(f"{path}: {len(df)} rows, but its provenance {prov.name} vouches for {entry['rows']}: "
                             "rows were lost or added after it was written")
        if hashlib.sha256(data).hexdigest() != entry["sha256"]:
            raise ValueError(f"{path}: its SHA-256 differs from the one its provenance {prov.name} vouches for: "
                             "the file was changed after it was written; rerun the command that wrote it")
    return df


def write_tables(out, tables: dict, record: dict, provenance: str) -> list[Path]:
    """Write ``tables`` (``{file name: DataFrame}``) into ``out`` and, last, the provenance ``record`` that
    vouches for them (:data:`VOUCHES`); return the paths.

    The old provenance is deleted first and the new one written after every table (each file by an atomic
    rename), so a run stopped at any step leaves no provenance vouching for files it did not write; the
    checked readers then refuse the tables (``require_provenance``) until the command is run again, which
    writes the same bytes.
    """
    out = Path(out)
    (out / provenance).unlink(missing_ok=True)
    paths = []
    for name, frame in tables.items():
        atomic_write(out / name, frame.to_csv(index=False, lineterminator="\n"))
        paths.append(out / name)
    record = {**record, VOUCHES: vouches(out, tables)}
    atomic_write(out / provenance, json.dumps(record, indent=2, sort_keys=True, default=_plain) + "\n")
    return [*paths, out / provenance]


def guard_out(out, provenance: str, same: Callable[[dict], str | None], force: bool = False) -> None:
    """Refuse, before any computation, to write over another run's results in ``out``.

    ``same(previous record) -> None`` when the provenance ``out/provenance`` is of the run about to start
    (the same configuration: it is redone, to the same bytes), else the difference in words; ``force``
    overwrites anyway.  A damaged provenance is refused with its name.
    """
    path = Path(out) / provenance
    if force or not path.exists():
        return
    why = same(read_json(path))
    if why:
        raise ValueError(f"--out {out} holds the results of another run ({path.name}: {why}); use another --out, "
                         "or --force to overwrite them")


def installed_distributions() -> dict:
    """``{name: version}`` of every distribution installed in this environment (provenance); read once per
    process (half a second for a thousand distributions), a fresh dict each call."""
    return dict(_distributions())


@functools.lru_cache(maxsize=1)
def _distributions() -> tuple:
    from importlib.metadata import distributions

    found = {}
    for dist in distributions():
        name = dist.metadata["Name"]
        if name:
            found.setdefault(name, dist.version)
    return tuple(sorted(found.items(), key=lambda kv: kv[0].lower()))


def _plain(value):
    if isinstance(value, np.generic):
        return value.item()
    raise TypeError(f"cannot store {type(value).__name__} in a record")


# ------------------------------------------------------------------------------------------
@dataclass
class Store:
    """A study's results in ``out``: CSV tables merged from a journal of per-unit records.

    Parameters
    ----------
    out : path
        The directory (made and checked writable by :func:`prepare_out`).
    tables : dict
        ``{name: file name}``; the first is the primary table, one row per unit at least.
    columns : dict
        ``{name: column names}`` of each table.
    key : tuple of str
        The columns naming a unit; every table has them.
    read : callable
        ``read(name, path) -> DataFrame``: a stored table, checked (names the file when bad).
    order : callable
        ``order(name, frame) -> frame``: the canonical order of a table's rows.
    provenance : str
        The provenance file's name.
    """

    out: Path
    tables: dict
    columns: dict
    key: tuple
    read: Callable
    order: Callable
    provenance: str
    stem: str = field(init=False)

    def __post_init__(self):
        self.out = prepare_out(self.out)
        self.key = tuple(self.key)
        self.stem = Path(next(iter(self.tables.values()))).stem

    # -- paths
    @property
    def journal(self) -> Path:
        return self.out / f".{self.stem}.records"

    @contextlib.contextmanager
    def lock(self):
        """The store's exclusive lock (``fcntl.flock``, also between machines on an NFS mount that
        supports locks); every merge and provenance update holds it."""
        with open(self.out / f".{self.stem}.lock", "a") as fh:
            fcntl.flock(fh, fcntl.LOCK_EX)
            try:
                yield
            finally:
                fcntl.flock(fh, fcntl.LOCK_UN)

    # -- records
    def put(self, key, tables: dict) -> Path:
        """Write one unit's rows (``{name: DataFrame}``) as one record, atomically."""
        self.journal.mkdir(exist_ok=True)
        body = {"key": list(key),
                "tables": {name: {"columns": [str(c) for c in df.columns],
                                  "data": df.to_numpy(dtype=object).tolist()} for name, df in tables.items()}}
        text = json.dumps(body, default=_plain, allow_nan=True)
        digest = hashlib.sha1(json.dumps(list(key), default=_plain).encode()).hexdigest()[:16]
        path = self.journal / f"{digest}-{uuid.uuid4().hex[:12]}.json"
        atomic_write(path, text)
        return path

    def _records(self) -> list[tuple[Path, dict]]:
        if not self.journal.is_dir():
            return []
        found = []
        for path in sorted(self.journal.glob("*.json")):
            try:
                found.append((path, json.loads(path.read_text())))
            except (OSError, json.JSONDecodeError) as exc:
                raise ValueError(f"{path}: a damaged record ({exc}); delete it to recompute its unit") from None
        return found

    @property
    def marker(self) -> Path:
        """Present while a merge writes the tables: a merge stopped in between is completed by the next."""
        return self.out / f".{self.stem}.merging"

    def load(self) -> dict:
        """Every table as stored in the CSV files (empty frames where a file is missing), checked by ``read``
        (against the provenance's vouches, unless a merge was stopped half-way: :meth:`merge` completes it)."""
        frames = {}
        with unvouched() if self.marker.exists() else contextlib.nullcontext():
            for name, file in self.tables.items():
                path = self.out / file
                frames[name] = (self.read(name, path) if path.exists()
                                else pd.DataFrame(columns=list(self.columns[name])))
        return frames

    def _keys(self, frame) -> set:
        if frame.empty:
            return set()
        return set(map(tuple, frame[list(self.key)].to_numpy(dtype=object).tolist()))

    def _rows_of(self, frame, keys: set) -> pd.DataFrame:
        rows = frame[list(self.key)].to_numpy(dtype=object).tolist()
        return frame[np.array([tuple(r) in keys for r in rows], dtype=bool)]

    def _merge_locked(self, update: Callable | None = None) -> dict:
        """The merge, under the lock (see :meth:`merge`); ``update(previous, frames)``, when given, is the
        provenance record to write (else the previous one with fresh vouches)."""
        stopped = self.marker.exists()               # a merge stopped half-way: tables of two generations
        frames = self.load()
        records = self._records()
        primary = next(iter(self.tables))
        have = self._keys(frames[primary])
        added = {name: [] for name in self.tables}
        fresh = set()
        for _, body in records:
            key = tuple(body["key"])
            if key in have or key in fresh:
                continue                          # stored already, or a second copy of a unit
            fresh.add(key)
            for name, t in body["tables"].items():
                added[name].append(pd.DataFrame(t["data"], columns=t["columns"]))
        if fresh or stopped:
            merged = {}
            for name in self.tables:
                stored = frames[name]
                if name != primary and not stored.empty:     # rebuilt, not appended: rows of units not in the
                    stored = self._rows_of(stored, have)     # primary table (a stopped merge's) are dropped,
                parts = [f for f in [stored] if not f.empty] + added[name]   # and come again from the journal
                if not parts:
                    continue
                # a column read empty is float NaN; as object it leaves the kinds of the others' values (a bool
                # column stays True/False, not 1.0/0.0), so the bytes do not depend on the sessions' history
                parts = [f.astype({c: object for c in f.columns if f[c].isna().all()}) for f in parts]
                frame = pd.concat(parts, ignore_index=True) if len(parts) > 1 else parts[0]
                merged[name] = self.order(name, _canonical(frame).reset_index(drop=True)).reset_index(drop=True)
            frames = self._commit_locked(merged, update)
        elif update is not None:
            self._vouch_locked(frames, update)
        for path, _ in records:                   # every record is now in the CSV files
            path.unlink(missing_ok=True)
        with contextlib.suppress(OSError):        # not empty: a concurrent writer's new record
            self.journal.rmdir()
        return frames

    def _commit_locked(self, tables: dict, update: Callable | None = None) -> dict:
        """Under the lock: write ``tables`` (``{name: frame}``, in the store's order) as the store's CSV files
        and vouch for them; return the tables as stored.  A marker first, the secondary tables before the
        primary one, each by an atomic rename, the provenance last, then the marker is removed."""
        atomic_write(self.marker, json.dumps({"pid": os.getpid(), "tables": sorted(tables)}) + "\n")
        for name in reversed(list(self.tables)):             # the primary table last
            if name in tables:
                atomic_write(self.out / self.tables[name], tables[name].to_csv(index=False, lineterminator="\n"))
        with unvouched():
            frames = self.load()
        self._vouch_locked(frames, update)
        return frames

    def _vouch_locked(self, frames: dict, update: Callable | None = None) -> None:
        path = self.out / self.provenance
        previous = read_json(path) if path.exists() else None
        record = update(previous, frames) if update is not None else dict(previous or {})
        record[VOUCHES] = vouches(self.out, self.tables.values())
        atomic_write(path, json.dumps(record, indent=2, sort_keys=True, default=_plain) + "\n")    # last
        self.marker.unlink(missing_ok=True)

    def merge(self) -> dict:
        """Merge every record into the CSV files, under the lock; return the merged tables.

        Crash-consistent: a marker file is written first; each table is then rebuilt (its stored rows of
        units already in the primary table, plus every new unit's rows from the journal: never appended
        twice), secondary tables before the primary one, each by an atomic rename; the provenance, with the
        rows, SHA-256 and column kinds of every table (:data:`VOUCHES`), is written last; then the marker
        and the records are deleted.  A merge stopped at any step leaves the marker and the records, and
        the next merge redoes it from them to the same bytes.
        """
        with self.lock():
            return self._merge_locked()

    def done(self) -> set:
        """Keys of the units stored (in the CSV files or the journal)."""
        with self.lock():
            frames = self._merge_locked()
        return self._keys(frames[next(iter(self.tables))])

    # -- provenance
    def read_provenance(self) -> dict | None:
        path = self.out / self.provenance
        return read_json(path) if path.exists() else None

    def update_provenance(self, update: Callable[[dict | None, dict], dict]) -> dict:
        """Under the lock: merge, then ``update(previous record or None, merged tables)`` is written, with
        the tables' vouches (:data:`VOUCHES`)."""
        with self.lock():
            self._merge_locked(update)
            return read_json(self.out / self.provenance)


def _number(v) -> bool:
    return isinstance(v, (int, float, np.integer, np.floating)) and not isinstance(v, (bool, np.bool_))


def _canonical(frame: pd.DataFrame) -> pd.DataFrame:
    """``frame`` with each column in the dtype its CSV text is read back as, whatever the history of the
    rows: numbers with a missing value (or any float) as float (``3.0``), whole numbers as int, so that a
    table's bytes are the same however many sessions wrote it (a CSV round trip leaves it unchanged)."""
    out = frame.copy()
    for c in out.columns:
        col = out[c]
        if col.dtype != object:
            continue
        values = col.dropna()
        if len(values) and values.map(_number).all():
            whole = not col.isna().any() and values.map(lambda v: isinstance(v, (int, np.integer))).all()
            out[c] = col.astype("int64" if whole else float)
    return out


def _sessions_with(previous: dict | None, session: dict) -> list:
    sessions = [s for s in (previous or {}).get("sessions", []) if s.get("id") != session["id"]]
    return sessions + [session]


def _raise_interrupt(signum, frame):
    raise KeyboardInterrupt(f"signal {signum}")


def run_units(store: Store, fn: Callable, keys, *, split: Callable, describe: Callable, session: dict,
              jobs=1, backend: str = "loky", scheduler: str | None = None, progress: bool = False,
              desc: str = "runs", merge_every: float = 60.0) -> dict:
    """Compute every unit of ``keys`` that ``store`` does not hold; return the merged tables.

    Parameters
    ----------
    store : Store
    fn : callable
        ``fn(*key)`` computes one unit (a module-level function or a ``functools.partial`` of one,
        so that workers can receive it).
    keys : iterable of tuple
        The study's units, in the order to start them (e.g. the costly ones first).
    split : callable
        ``split(result) -> {table name: DataFrame}``: a unit's rows for each table.
    describe : callable
        ``describe(previous record or None, tables) -> dict``: the provenance record's fields that
        describe the study and what the files hold; the sessions are added here.
    session : dict
        This invocation's fields (command, git, platform ...); ``id``, ``status``, ``engine``,
        ``elapsed_s``, ``units_done`` and ``finished_utc`` are added.
    jobs, backend, scheduler
        The engine (:func:`engine`), checked before anything runs.
    merge_every : float
        Seconds between merges of the journal into the CSV files while the study runs.
    """
    jobs = check_engine(backend, jobs, scheduler)
    keys = [tuple(k) for k in keys]
    if len(set(keys)) != len(keys):
        raise ValueError("the units of a study must be distinct; a name was given twice")
    stored = store.done()
    todo = [k for k in keys if k not in stored]
    effective = effective_jobs(jobs, len(todo), backend, scheduler)
    session = {**session, "id": uuid.uuid4().hex, "host": socket.gethostname(), "pid": os.getpid(),
               "jobs": jobs, "engine": {"backend": backend, "jobs": effective, "jobs_requested": jobs,
                                        "scheduler": scheduler},
               "status": "running", "completed": False,
               "started_utc": time.strftime("%Y-%m-%dT%H:%M:%SZ", time.gmtime())}

    def record(previous, frames, **fields):
        session.update(fields, runs_total_after=len(frames[next(iter(store.tables))]))
        sessions = _sessions_with(previous, dict(session))
        return {**describe(previous, frames), "sessions": sessions,
                "elapsed_s_total": round(sum(s.get("elapsed_s") or 0.0 for s in sessions), 3)}

    handler = None
    if hasattr(signal, "SIGTERM") and _in_main_thread():
        handler = signal.signal(signal.SIGTERM, _raise_interrupt)
    try:
        with contextlib.ExitStack() as stack:
            # the engine first: a scheduler that does not answer is refused before a session is recorded
            parallel = bool(todo) and not _serial(backend, effective, len(todo))
            if parallel:
                stack.enter_context(engine(backend, effective, scheduler))
            store.update_provenance(record)
            t0 = last = time.perf_counter()
            done, status, error = 0, "interrupted", None
            try:
                from tqdm.auto import tqdm

                with tqdm(total=len(todo), desc=desc, unit="run", file=sys.stderr, disable=not progress) as bar, \
                        contextlib.closing(execute(fn, todo, jobs=effective, backend=backend, scheduler=scheduler,
                                                   _open=parallel)) as results:
                    for key, result in results:
                        store.put(key, split(result))
                        done += 1
                        bar.update()
                        if time.perf_counter() - last > merge_every:
                            store.merge()
                            last = time.perf_counter()
                status = "completed"
            except KeyboardInterrupt:
                raise
            except BaseException as exc:          # a unit raised: recorded as a failure, not an interrupt
                status, error = "failed", f"{type(exc).__name__}: {exc}"
                raise
            finally:
                elapsed = round(time.perf_counter() - t0, 3)
                store.update_provenance(partial(record, status=status, completed=status == "completed",
                                                elapsed_s=elapsed, units_done=done,
                                                **({"error": error} if error else {}),
                                                finished_utc=time.strftime("%Y-%m-%dT%H:%M:%SZ", time.gmtime())))
    finally:
        if handler is not None:
            signal.signal(signal.SIGTERM, handler)
    return store.load()


def _in_main_thread() -> bool:
    import threading

    return threading.current_thread() is threading.main_thread()
