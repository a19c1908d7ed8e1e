"""Every table the book stores, read through one checked reader.

Each CSV file of ``book/data`` (and of any ``--out`` directory) is registered here with the columns
that name a row (its key), the provenance record that vouches for it and what it is.  :func:`load`
reads a file by its name through :func:`tsompc.runner.read_csv`, which refuses, with the file and the
line, a truncated file, a line with fewer fields than its header, a key stored twice, and, where the
provenance vouches for the file (its rows, SHA-256 and column kinds, written last by the command that
wrote the file), a row lost or added, a changed byte, or a value of the wrong kind (``fod = "abc"``).
The study tables keep their own loaders (:func:`tsompc.study.load_runs`, :func:`tsompc.fair.load_fair`,
...), which add their dtypes and go through the same reader; :func:`load` dispatches to them.

    from tsompc import tables
    table1 = tables.load("book/data/table1.csv")
    tables.vouch("book/data")          # add the vouches to provenance records written before them

Chapters read every table and provenance record through this module or those loaders, never with a
bare ``pandas.read_csv`` or ``json.loads``.
"""

from __future__ import annotations

import json
import sys
from dataclasses import dataclass
from pathlib import Path

import pandas as pd

from .runner import VOUCHES, atomic_write, read_csv, read_json, vouches

__all__ = ["Table", "TABLES", "load", "provenance", "vouch"]


@dataclass(frozen=True)
class Table:
    """A stored table: its ``key`` columns, the ``provenance`` file that vouches for it (``None``: no
    provenance, e.g. a benchmark's file), what it is, and a loader ``"module:function"`` of its own."""

    key: tuple
    provenance: str | None
    what: str
    loader: str | None = None
    require_provenance: bool = False
    complete: tuple | None = None          # columns with no missing value (default: the key)


_REPRODUCE = "provenance.json"
_STUDY = ("optimizer", "controller", "replicate")
_ROBOT = ("robot", "controller", "variant", "optimizer", "replicate")

#: Every stored table by file name.
TABLES: dict[str, Table] = {
    # python -m tsompc reproduce (provenance written last; a file without it is refused)
    "table1.csv": Table(("controller",), _REPRODUCE, "Table 1", require_provenance=True),
    "table1_trials.csv": Table(("controller", "trial"), _REPRODUCE, "tuning trials", require_provenance=True),
    "table1_replay.csv": Table(("controller", "point", "simulator"), _REPRODUCE, "Table 1 replay",
                               require_provenance=True),
    "table2.csv": Table(("controller",), _REPRODUCE, "Table 2", require_provenance=True),
    "readings.csv": Table(("integrator", "discretization", "rise_limits", "settling_convention", "fod_links",
                           "settling_band"), _REPRODUCE, "readings", require_provenance=True),
    "robustness_scan.csv": Table(("parameter", "where", "error"), _REPRODUCE, "robustness scan",
                                 require_provenance=True),
    "robustness_summary.csv": Table(("parameter", "error", "joint"), _REPRODUCE, "robustness summary",
                                    require_provenance=True),
    "tracking_summary.csv": Table(("joint",), _REPRODUCE, "tracking summary", require_provenance=True),
    "fig2_convergence.csv": Table(("controller", "trial", "iteration"), _REPRODUCE, "Figure 2 convergence",
                                  require_provenance=True),
    # the studies (a Store each: journal, merges, provenance with sessions)
    "study.csv": Table(_STUDY, "study_provenance.json", "study", "tsompc.study:load_runs"),
    "study_mirrored.csv": Table(_STUDY, "study_mirrored_provenance.json", "study", "tsompc.study:load_runs"),
    "study_log.csv": Table(_STUDY, "study_log_provenance.json", "study", "tsompc.study:load_runs"),
    "study_convergence.csv": Table((*_STUDY, "n_evals"), "study_provenance.json", "study convergence"),
    "study_mirrored_convergence.csv": Table((*_STUDY, "n_evals"), "study_mirrored_provenance.json",
                                            "study convergence"),
    "study_log_convergence.csv": Table((*_STUDY, "n_evals"), "study_log_provenance.json", "study convergence"),
    "fair_study.csv": Table(("u_max", "optimizer", "controller", "variant", "objective", "replicate"),
                            "fair_study_provenance.json", "fair study", "tsompc.fair:load_fair"),
    "fronts.csv": Table(("u_max", "controller", "variant", "seed", "point"), "fronts_provenance.json", "fronts",
                        "tsompc.fronts:load_fronts"),
    "robots.csv": Table(_ROBOT, "robots_provenance.json", "robot study", "tsompc.robots.study:load_robots"),
    "robots_payload.csv": Table((*_ROBOT, "fraction", "payload"), "robots_provenance.json", "robot payload scan",
                                "tsompc.robots.study:load_payload"),
    "robots_arms.csv": Table(_ROBOT, "robots_arms_provenance.json", "arms study (issue 22)",
                             "tsompc.robots.study:load_robots"),
    "robots_arms_payload.csv": Table((*_ROBOT, "fraction", "payload"), "robots_arms_provenance.json",
                                     "arms payload scan", "tsompc.robots.study:load_payload"),
    "robots_fronts.csv": Table(("robot", "controller", "seed", "point"), "robots_fronts_provenance.json",
                               "robot fronts", "tsompc.robots.study:load_robot_fronts"),
    "robots_rate.csv": Table(("robot", "point"), "robots_rate_provenance.json", "rate-aware sweep",
                             "tsompc.robots.study:load_rate"),
    "anytime.csv": Table(("protocol", "optimizer", "controller", "replicate"), "anytime_provenance.json",
                         "anytime study", "tsompc.anytime:load_anytime"),
    "anytime_curves.csv": Table(("protocol", "optimizer", "controller", "replicate", "n_evals"),
                                "anytime_provenance.json", "anytime curves", "tsompc.anytime:load_curves"),
    # python -m tsompc validate (provenance written last)
    "optim_validation.csv": Table(("experiment", "optimizer", "function", "seed", "shift_seed", "sequential"),
                                  "optim_validation_provenance.json", "optimizer validation",
                                  require_provenance=True, complete=("experiment", "optimizer", "function", "seed")),
    "optim_validation_history.csv": Table(("experiment", "optimizer", "function", "seed", "iteration"),
                                          "optim_validation_provenance.json", "optimizer validation history",
                                          require_provenance=True),
    # measurements without a provenance record (their rows carry the machine and the date)
    "nmpc_step.csv": Table(("plant", "task", "controller"), None, "NMPC benchmark"),
    "robots_step.csv": Table(("table", "robot", "case"), None, "robots' MPC engine benchmark",
                             complete=("table", "robot")),
    "execution_times.csv": Table(("notebook",), None, "execution times"),
    "tuner_cost.csv": Table(("protocol", "controller", "optimizer"), "tuner_cost_provenance.json", "tuner cost benchmark",
                            require_provenance=True),
}


def _spec(path: Path) -> Table:
    try:
        return TABLES[path.name]
    except KeyError:
        raise ValueError(f"path {path} must name a stored table, one of {', '.join(sorted(TABLES))}") from None


def load(path) -> pd.DataFrame:
    """The table stored at ``path`` (its file name says which, :data:`TABLES`), checked; ValueError naming
    the file and the line when it is damaged, or the file when its provenance does not vouch for it."""
    path = Path(path)
    spec = _spec(path)
    if spec.loader is not None:
        import importlib

        module, function = spec.loader.split(":")
        return getattr(importlib.import_module(module), function)(path)
    complete = spec.key if spec.complete is None else spec.complete
    return read_csv(path, spec.key, complete=complete, what=spec.what, key=spec.key, provenance=spec.provenance,
                    require_provenance=spec.require_provenance)


def provenance(path) -> dict:
    """The provenance record of the table at ``path`` (a JSON object; ValueError naming the file when it
    is missing, unreadable or not an object), or of the provenance file ``path`` itself."""
    path = Path(path)
    if path.suffix == ".json":
        return read_json(path)
    spec = _spec(path)
    if spec.provenance is None:
        raise ValueError(f"{path}: no provenance record is kept for the {spec.what}")
    return read_json(path.parent / spec.provenance)


def vouch(directory) -> list[Path]:
    """Add to every provenance record in ``directory`` the vouches (rows, SHA-256, column kinds) of the
    tables it stands for, where it has none (records written before vouches existed); return the records
    changed.  Each table is first read through its checked loader, so a damaged one is refused, not vouched."""
    directory = Path(directory)
    by_record: dict[str, list[str]] = {}
    for name, spec in TABLES.items():
        if spec.provenance is not None and (directory / name).exists():
            by_record.setdefault(spec.provenance, []).append(name)
    changed = []
    for record_name, files in sorted(by_record.items()):
        path = directory / record_name
        if not path.exists():
            continue
        record = read_json(path)
        missing = [f for f in files if f not in record.get(VOUCHES, {})]
        if not missing:
            continue
        for f in missing:
            load(directory / f)
        record[VOUCHES] = {**record.get(VOUCHES, {}), **vouches(directory, missing)}
        atomic_write(path, json.dumps(record, indent=2, sort_keys=True) + "\n")
        changed.append(path)
    return changed


def main(argv=None) -> int:
    """``python -m tsompc.tables vouch DIR``: :func:`vouch`; ``python -m tsompc.tables check DIR``: load every
    stored table of DIR through its checked reader."""
    argv = sys.argv[1:] if argv is None else list(argv)
    if len(argv) != 2 or argv[0] not in ("vouch", "check"):
        print("usage: python -m tsompc.tables {vouch,check} DIR", file=sys.stderr)
        return 2
    directory = Path(argv[1])
    try:
        if argv[0] == "vouch":
            for path in vouch(directory):
                print(f"vouched: {path}")
        else:
            for name in sorted(TABLES):
                if (directory / name).exists():
                    print(f"{name}: {len(load(directory / name))} rows, checked")
    except ValueError as exc:
        print(f"error: {exc}", file=sys.stderr)
        return 1
    return 0


if __name__ == "__main__":
    sys.exit(main())
