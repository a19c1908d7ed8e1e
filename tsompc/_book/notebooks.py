"""Re-execute the book's notebooks in place: ``python -m tsompc._book.notebooks [NAME ...]``.

Every notebook under ``book/`` (or only those whose file name contains one of the
given substrings) is run top to bottom in a fresh kernel of the current Python and
saved with its outputs, which is the state strict nbval (``pytest``) checks and the
book renders. Prints the wall time of each notebook.

Each notebook's wall time is recorded, with the date and the machine, in
``book/data/execution_times.csv`` (one row per notebook; a run over a subset
replaces those rows only, see :func:`update_execution_times`).  The page that
renders that file (a notebook whose metadata holds
``{"tsompc": {"renders_execution_times": true}}``, the chapter "Reproduce this book")
is executed after the others, and again whenever another notebook was executed, so
that its committed outputs always show the committed file.  Such a page should
not display its own row (that row is written after the page has run), nor anything
that can change without a notebook being executed (chapter titles, the toc).  Rows
of notebooks that no longer exist are dropped whenever the file is written.
"""

from __future__ import annotations

import csv
import datetime as _dt
import os
import platform
import sys
import time
from pathlib import Path

from .._validation import positive_int

__all__ = [
    "TIMES_COLUMNS",
    "TIMES_FILE",
    "execute_notebooks",
    "machine_record",
    "main",
    "pinned_versions",
    "read_execution_times",
    "toc_files",
    "update_execution_times",
]

TIMES_FILE = Path("data", "execution_times.csv")
"""Where the wall times go, relative to the book directory."""

TIMES_COLUMNS = ("notebook", "seconds", "executed_utc", "python", "platform", "cpu", "cpus")
"""The columns of the execution-times file, in order."""


def _cpu_model() -> str:
    try:
        with open("/proc/cpuinfo", encoding="utf-8") as f:
            for line in f:
                if line.startswith("model name"):
                    return line.split(":", 1)[1].strip()
    except OSError:
        pass
    return platform.processor() or platform.machine()


def machine_record(now: _dt.datetime | None = None) -> dict:
    """The date and machine columns of an execution-times row.

    Parameters
    ----------
    now : datetime, optional
        The execution date (default: now, UTC).

    Returns
    -------
    dict
        ``executed_utc`` (ISO 8601 to the second, UTC), ``python`` (version),
        ``platform`` (:func:`platform.platform`), ``cpu`` (model name) and ``cpus``
        (:func:`os.cpu_count`).
    """
    now = _dt.datetime.now(_dt.UTC) if now is None else now
    return {
        "executed_utc": now.astimezone(_dt.UTC).strftime("%Y-%m-%dT%H:%M:%SZ"),
        "python": platform.python_version(),
        "platform": platform.platform(),
        "cpu": _cpu_model(),
        "cpus": str(os.cpu_count() or ""),
    }


def read_execution_times(path) -> list[dict]:
    """The rows of an execution-times file as dicts of strings (empty list if it does not exist)."""
    path = Path(path)
    if not path.exists():
        return []
    with open(path, newline="", encoding="utf-8") as f:
        reader = csv.DictReader(f)
        missing = set(TIMES_COLUMNS) - set(reader.fieldnames or ())
        if missing:
            raise ValueError(f"path {path} must be an execution-times file with the columns "
                             f"{', '.join(TIMES_COLUMNS)}; missing {', '.join(sorted(missing))}")
        return [{k: row[k] for k in TIMES_COLUMNS} for row in reader]


def update_execution_times(path, times: dict, machine: dict | None = None, keep=None) -> list[dict]:
    """Record wall times in the CSV file ``path``: one row per notebook, sorted by name.

    The rows of the notebooks in ``times`` are replaced (or added); every other row
    is kept as it is (or, with ``keep``, only if its notebook is in ``keep``).  The
    file is written to a temporary name and renamed, so a reader never sees half a
    file.

    Parameters
    ----------
    path : path-like
        The CSV file (created with its folder if missing), columns :data:`TIMES_COLUMNS`.
    times : dict
        ``{notebook file name or path: wall time in seconds}``; only the file name is stored.
    machine : dict, optional
        The date and machine columns (default: :func:`machine_record` now).
    keep : collection of str, optional
        The notebook file names whose old rows are kept (default: all); rows of
        notebooks that no longer exist are dropped this way.

    Returns
    -------
    list of dict
        All rows now in the file.
    """
    path = Path(path)
    machine = machine_record() if machine is None else machine
    rows = {row["notebook"]: row for row in read_execution_times(path)
            if keep is None or row["notebook"] in keep}
    for name, seconds in times.items():
        seconds = float(seconds)
        if not seconds >= 0.0 or seconds == float("inf"):
            raise ValueError(f"times[{name!r}] must be a finite number of seconds >= 0; got {seconds!r}")
        row = {"notebook": Path(name).name, "seconds": f"{seconds:.1f}"}
        row.update({k: str(machine.get(k, "")) for k in TIMES_COLUMNS[2:]})
        rows[row["notebook"]] = row
    ordered = [rows[k] for k in sorted(rows)]
    path.parent.mkdir(parents=True, exist_ok=True)
    tmp = path.with_name(f".{path.name}.{os.getpid()}.tmp")
    with open(tmp, "w", newline="", encoding="utf-8") as f:
        writer = csv.DictWriter(f, fieldnames=TIMES_COLUMNS, lineterminator="\n")
        writer.writeheader()
        writer.writerows(ordered)
    os.replace(tmp, path)
    return ordered


def pinned_versions(requirements) -> list[dict]:
    """The ``name==version`` pins of a pip requirements file, with the installed versions.

    Comments, blank lines and lines that are not exact pins (``-e .``, ranges) are skipped.

    Parameters
    ----------
    requirements : path-like
        A pip requirements file such as ``environment.txt``.

    Returns
    -------
    list of dict
        One ``{"package", "pinned", "installed", "matches"}`` per pin, in file order;
        ``installed`` is None when the distribution is not installed.
    """
    from importlib.metadata import PackageNotFoundError, version

    path = Path(requirements)
    if not path.is_file():
        raise ValueError(f"requirements must be an existing pip requirements file; got {str(path)!r}")
    rows = []
    for line in path.read_text(encoding="utf-8").splitlines():
        line = line.split("#", 1)[0].strip()
        if "==" not in line or line.startswith("-"):
            continue
        name, pinned = (part.strip() for part in line.split("==", 1))
        name = name.split("[", 1)[0].split(";", 1)[0].strip()
        pinned = pinned.split(";", 1)[0].strip()
        try:
            installed = version(name)
        except PackageNotFoundError:
            installed = None
        rows.append({"package": name, "pinned": pinned, "installed": installed, "matches": installed == pinned})
    return rows


def toc_files(toc) -> list[str]:
    """Every ``file:`` entry of a Jupyter Book ``_toc.yml`` (the root first), in reading order.

    Parameters
    ----------
    toc : path-like
        The table of contents.

    Returns
    -------
    list of str
        The document paths as written in the toc (relative to it, without suffix).
    """
    import yaml

    path = Path(toc)
    if not path.is_file():
        raise ValueError(f"toc must be an existing _toc.yml file; got {str(path)!r}")
    data = yaml.safe_load(path.read_text(encoding="utf-8")) or {}
    files = [data["root"]] if "root" in data else []

    def walk(node):
        if isinstance(node, dict):
            if "file" in node:
                files.append(str(node["file"]))
            for value in node.values():
                walk(value)
        elif isinstance(node, list):
            for item in node:
                walk(item)

    walk({k: v for k, v in data.items() if k != "root"})
    return files


def _renders_times(nb) -> bool:
    return bool(nb.metadata.get("tsompc", {}).get("renders_execution_times", False))


def execute_notebooks(names: list[str] | None = None, book: Path | None = None, timeout: int = 1200,
                      record: bool = True) -> dict:
    """Execute the selected notebooks in place; return ``{path: seconds}``.

    Parameters
    ----------
    names : list of str, optional
        Execute the notebooks whose file name contains one of these substrings
        (default: every notebook of ``book``).
    book : path-like, optional
        The book directory (default: ``book/`` of the repository).
    timeout : int
        Per-cell timeout in seconds.
    record : bool
        Record the wall times in ``book/data/execution_times.csv``
        (:func:`update_execution_times`), and re-execute the page that renders
        that file when another notebook was executed (see the module docstring).

    Returns
    -------
    dict
        ``{notebook path: wall time in seconds}`` of every notebook executed.
    """
    import nbformat

    book = Path(book) if book is not None else Path(__file__).resolve().parents[2] / "book"
    timeout = positive_int("timeout", timeout)
    every = sorted(book.glob("*.ipynb"))
    paths = [p for p in every if not names or any(n in p.name for n in names)]
    if not paths:
        raise ValueError(f"names must match at least one notebook in {book}; got {names!r}")
    notebooks = {p: nbformat.read(p, as_version=4) for p in every}
    pages = [p for p in every if _renders_times(notebooks[p])]
    first = [p for p in paths if p not in pages]
    # the pages that render the times go last, and also whenever the times change
    last = [p for p in pages if p in paths or (record and first)]
    names_now = {p.name for p in every}
    if record and (book / TIMES_FILE).exists():    # drop rows of deleted notebooks before any page renders them
        update_execution_times(book / TIMES_FILE, {}, keep=names_now)
    times = {}
    for path in first + last:
        times[str(path)] = _execute_one(path, nbformat.read(path, as_version=4), timeout)
        if record:
            update_execution_times(book / TIMES_FILE, {path.name: times[str(path)]}, keep=names_now)
    return times


def _execute_one(path: Path, nb, timeout: int) -> float:
    import nbformat
    from nbclient import NotebookClient

    t0 = time.perf_counter()
    # store_widget_state=False: widget state in the notebook would make the HTML load a widget manager from a CDN
    NotebookClient(nb, timeout=int(timeout), kernel_name="python3", record_timing=False, store_widget_state=False,
                   resources={"metadata": {"path": str(path.parent)}}).execute()
    seconds = time.perf_counter() - t0
    for cell in nb.cells:                    # keep diffs to what the cells show
        cell.metadata.pop("execution", None)
    nbformat.write(nb, path)
    print(f"{path.name}: executed in {seconds:.1f} s", flush=True)
    return seconds


def main(argv: list[str] | None = None) -> int:
    """Entry point of ``python -m tsompc._book.notebooks [NAME ...]``; returns the exit status."""
    argv = sys.argv[1:] if argv is None else list(argv)
    if any(a.startswith("-") for a in argv):
        ok = set(argv) <= {"-h", "--help"}
        print(__doc__.split("\n\n")[0] + "\n\nusage: python -m tsompc._book.notebooks [NAME ...]",
              file=sys.stdout if ok else sys.stderr)
        return 0 if ok else 2
    try:
        execute_notebooks(argv or None)
    except ValueError as exc:
        print(f"error: {exc}", file=sys.stderr)
        return 2
    return 0


if __name__ == "__main__":
    sys.exit(main())
