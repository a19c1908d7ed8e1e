"""Command line: ``python -m tsompc reproduce [--trials N] [--jobs J] [--out DIR] ...``.

``reproduce`` runs every experiment of the paper's §4 (:func:`tsompc.experiments.reproduce`)
and writes tidy CSV files into ``DIR`` (default ``results``), one per table or figure,
plus ``provenance.json``: the package version, the git commit (if the package runs
from a git checkout), the full :class:`~tsompc.experiments.Protocol`, its ``config_id``,
the root seed and every trial's seed, the command line, the joblib backend and the
wall time.  The summary tables also carry the columns ``tsompc_version``, ``config_id``
and ``root_seed``.  The same options give byte-identical CSV files on every run,
whatever ``--jobs`` and ``--backend`` are.

A progress bar of the tuning trials goes to stderr (``--no-progress`` turns it off).

``study`` runs the factorial study of :mod:`tsompc.study` (every optimizer x both
controllers x ``--seeds`` replicates at one evaluation budget) and writes
``DIR/study.csv`` (one row per run), ``DIR/study_convergence.csv`` and
``DIR/study_provenance.json``.  It is resumable: runs already in ``DIR/study.csv`` are
skipped, and both CSV files are rewritten atomically after every finished run::

    python -m tsompc study --out book/data --seeds 30 --jobs 2

``--orientation mirrored`` runs the same study with every search box mirrored (the optimizer
proposes ``y``, the design ``lb + ub - y`` is simulated; see :mod:`tsompc.study`) into
``DIR/study_mirrored.csv``, ``DIR/study_mirrored_convergence.csv`` and
``DIR/study_mirrored_provenance.json``, next to the plain files and as resumable::

    python -m tsompc study --out book/data --seeds 30 --jobs 2 --orientation mirrored

``--orientation log`` searches log10 of every parameter (R1, R2 from ``tsompc.study.R_MIN`` = 1e-6,
the paper's bound 0 having no logarithm) into ``DIR/study_log*.csv`` and ``DIR/study_log_provenance.json``.

``--budget`` must not exceed the schedule ``n_agents x n_iter``.  The provenance record is
written after every invocation, also an interrupted one (Ctrl-C), and states what the files
hold: its ``optimizers``, ``controllers`` and ``seeds`` are those of the stored runs, not of
the last command line, which is kept in the session's ``command``.

``validate`` runs the benchmark validation of the optimizers that the chapter "Transient search
optimization" reads (:func:`tsompc.optim.validation.run_validation`: the 8 optimizers x 5 functions
from ``--seeds`` seeds, CMA-ES from 3; the shifted-minimum runs; the authors' sequential loops of
HHO and MO) and writes ``DIR/optim_validation.csv`` (one row per run),
``DIR/optim_validation_history.csv`` (best-so-far values of the unshifted runs every 5th iteration)
and ``DIR/optim_validation_provenance.json``, each atomically::

    python -m tsompc validate --out book/data --jobs 2
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import subprocess
import sys
import time
from pathlib import Path

__all__ = ["main", "write_results", "provenance", "git_commit"]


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


def provenance(protocol, tables: dict, *, argv=None, jobs=1, backend="loky", elapsed=None, git=None) -> dict:
    """The provenance record written next to the CSV files (see the module docstring).

    ``git`` is the :func:`git_commit` record taken before the run (default: taken now);
    taken after writing the results, it would count them as uncommitted changes.
    """
    import numba
    import numpy as np
    import pandas as pd
    import scipy

    from . import __version__
    from .paper import TABLE1_CONTROLLERS as CONTROLLERS
    from .protocol import config_id, trial_seed
    from .reproducibility import platform_record

    return {
        "tsompc_version": __version__,
        "git": git_commit() if git is None else git,
        "config_id": config_id(protocol),
        "protocol": protocol.to_dict(),
        "root_seed": protocol.root_seed,
        "seed_rule": "SeedSequence(root_seed, spawn_key=(controller index in CONTROLLERS, trial))"
                     ".generate_state(1, uint32)[0]",
        "trial_seeds": {name: [trial_seed(protocol.root_seed, name, j) for j in range(protocol.trials)]
                        for name in CONTROLLERS},
        "command": list(sys.argv if argv is None else argv),
        "jobs": jobs,
        "backend": backend,
        "elapsed_s": None if elapsed is None else round(float(elapsed), 3),
        "python": platform.python_version(),
        "platform": platform_record(),
        "versions": {"numpy": np.__version__, "scipy": scipy.__version__, "numba": numba.__version__,
                     "pandas": pd.__version__},
        "files": sorted(f"{k}.csv" for k in tables),
        "units": {"ts_*": "s", "os_*": "% of the step", "t": "s", "q, q_ref, error": "rad", "u": "N m",
                  "kp": "1/s^2 (proportional gain, physical meaning)", "kd": "1/s (derivative gain)",
                  "Q1, Q2, R1, R2": f"the paper's MPC weights, reading {protocol.weight_reading!r}"},
    }


def write_results(tables: dict, out: Path) -> list[Path]:
    """Write each table as ``out/<name>.csv`` (floats at full precision); return the paths."""
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    paths = []
    for name, df in tables.items():
        path = out / f"{name}.csv"
        df.to_csv(path, index=False, lineterminator="\n")
        paths.append(path)
    return paths


def _parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(prog="python -m tsompc", description=__doc__.split("\n\n")[0])
    sub = parser.add_subparsers(dest="command", required=True)
    rep = sub.add_parser("reproduce", help="run the experiments of §4 and write CSV results",
                         description="Run Tables 1-2 and Figures 2-7 of the paper's §4 and write tidy CSVs.")
    rep.add_argument("--trials", type=int, default=None, help="independent trials per controller (default 6)")
    rep.add_argument("--jobs", type=int, default=1, help="parallel workers for the trials, -1 for all cores "
                                                         "(default 1)")
    rep.add_argument("--backend", default="loky", help="joblib backend: loky (default), threading, "
                                                       "multiprocessing, or a registered one (dask, ray)")
    rep.add_argument("--out", type=Path, default=Path("results"), help="output directory (default ./results)")
    rep.add_argument("--n-agents", type=int, default=None, help="search agents (default 30)")
    rep.add_argument("--n-iter", type=int, default=None, help="iterations (default 50)")
    rep.add_argument("--seed", type=int, default=None, help="root seed of every trial's seed (default 2022)")
    rep.add_argument("--simulator", choices=("paper", "accurate"), default="paper",
                     help="tune on the paper's simulator (default: Euler plant and model) or on the accurate "
                          "plant (Dormand-Prince, exact ZOH model)")
    rep.add_argument("--no-progress", action="store_true", help="no progress bar")

    from .study import ORIENTATIONS, STUDY_CONTROLLERS, STUDY_OPTIMIZERS

    st = sub.add_parser("study", help="the factorial study: every optimizer x both controllers, many seeds",
                        description="Tune every controller with every optimizer from --seeds seeds at one "
                                    "evaluation budget; resumable (runs already in DIR/study.csv are skipped).")
    st.add_argument("--out", type=Path, required=True, help="output directory (study.csv, study_convergence.csv, "
                                                            "study_provenance.json)")
    st.add_argument("--seeds", type=int, default=30, help="replicates per optimizer and controller (default 30)")
    st.add_argument("--jobs", type=int, default=1, help="parallel loky workers (default 1)")
    st.add_argument("--optimizers", nargs="+", default=list(STUDY_OPTIMIZERS), choices=STUDY_OPTIMIZERS,
                    metavar="NAME", help=f"subset of {' '.join(STUDY_OPTIMIZERS)} (default all)")
    st.add_argument("--controllers", nargs="+", default=list(STUDY_CONTROLLERS), choices=STUDY_CONTROLLERS,
                    metavar="NAME", help="subset of ctc mpc (default both)")
    st.add_argument("--budget", type=int, default=None, help="objective evaluations per run, at most "
                                                             "n_agents x n_iter (default n_agents x n_iter = 1500)")
    st.add_argument("--n-agents", type=int, default=None, help="search agents (default 30)")
    st.add_argument("--n-iter", type=int, default=None, help="iterations of each optimizer's schedule (default 50)")
    st.add_argument("--seed", type=int, default=None, help="root seed (default 2022)")
    st.add_argument("--orientation", choices=ORIENTATIONS, default="plain",
                    help="the search box as the optimizers see it: plain (default), mirrored (the design "
                         "lb + ub - y is simulated for the optimizer's y; files study_mirrored*.csv/json) or log "
                         "(the optimizer searches log10 of every parameter; files study_log*.csv/json)")
    st.add_argument("--space", choices=("paper", "fair"), default="paper",
                    help="paper (default): the paper's protocol, the CTC unbounded, boxes by --orientation; fair: "
                         "both controllers limited to 500 N m, log10 boxes that do not bind (tsompc.fair), "
                         "both --objectives; files fair_study.csv/_provenance.json")
    st.add_argument("--objectives", nargs="+", default=["fod", "itae"], choices=("fod", "itae"), metavar="NAME",
                    help="with --space fair: fod (Eq 9 as printed) and/or itae (Eq 10, 5 s step) (default both)")
    st.add_argument("--no-progress", action="store_true", help="no progress bar")

    fr = sub.add_parser("fronts", help="Pareto fronts of FoD, peak torque, energy and c_min for both controllers",
                        description="NSGA-II (pymoo) fronts of both controllers at equal torque limits in the fair "
                                    "box (tsompc.fronts); resumable (fronts already in DIR/fronts.csv are kept).")
    fr.add_argument("--out", type=Path, required=True, help="output directory (fronts.csv, fronts_provenance.json)")
    fr.add_argument("--seeds", type=int, default=10, help="NSGA-II runs per controller (default 10)")
    fr.add_argument("--pop-size", type=int, default=100, help="population (default 100)")
    fr.add_argument("--n-gen", type=int, default=100, help="generations (default 100)")
    fr.add_argument("--jobs", type=int, default=1, help="parallel loky workers (default 1)")
    fr.add_argument("--controllers", nargs="+", default=list(STUDY_CONTROLLERS), choices=STUDY_CONTROLLERS,
                    metavar="NAME", help="subset of ctc mpc (default both)")

    va = sub.add_parser("validate", help="the optimizers' benchmark validation read by the chapter 03_tso",
                        description="Run the benchmark validation of the optimizers (every optimizer x five "
                                    "benchmark functions, the shifted-minimum runs, the authors' sequential loops) "
                                    "and write optim_validation.csv, optim_validation_history.csv and "
                                    "optim_validation_provenance.json to DIR.")
    va.add_argument("--out", type=Path, required=True, help="output directory")
    va.add_argument("--jobs", type=int, default=1, help="parallel loky workers (default 1); the results do not "
                                                        "depend on it")
    va.add_argument("--seeds", type=int, default=10, help="seeds 0..N-1 per optimizer and function (default 10)")
    va.add_argument("--cmaes-seeds", type=int, default=3, help="CMA-ES, the slowest, runs seeds "
                                                               "0..min(N, --seeds)-1 (default 3)")
    va.add_argument("--shifted-seeds", type=int, default=5, help="seeds of the shifted-minimum runs, "
                                                                 "0..min(N, --seeds)-1 (default 5)")
    va.add_argument("--shift-seed", type=int, default=2022, help="seed of the shift of the minima (default 2022)")
    va.add_argument("--dim", type=int, default=30, help="dimension d (default 30)")
    va.add_argument("--n-agents", type=int, default=30, help="agents (default 30)")
    va.add_argument("--n-iter", type=int, default=500, help="iterations (default 500)")
    va.add_argument("--history-every", type=int, default=5, help="store the best value so far at iteration 1 "
                                                                 "and every N-th (default 5)")
    va.add_argument("--no-progress", action="store_true", help="no progress bar")
    return parser


def main(argv=None) -> int:
    """Entry point of ``python -m tsompc`` and of the ``tsompc`` script; returns the exit status."""
    args = _parser().parse_args(argv)
    if args.command == "study":
        return _study(args, argv)
    if args.command == "fronts":
        return _fronts(args, argv)
    if args.command == "validate":
        return _validate(args, argv)
    from .protocol import Protocol
    from .reproduce import reproduce

    changes = {k: v for k, v in (("trials", args.trials), ("n_agents", args.n_agents), ("n_iter", args.n_iter),
                                 ("root_seed", args.seed)) if v is not None}
    try:
        protocol = Protocol(**changes)
        if args.simulator == "accurate":
            protocol = protocol.accurate_plant()
        if args.jobs == 0 or args.jobs < -1:
            raise ValueError(f"--jobs must be >= 1, or -1 for all cores; got {args.jobs}")
    except ValueError as exc:
        print(f"error: {exc}", file=sys.stderr)
        return 2
    checkout = git_commit()                      # before the results are written
    t0 = time.perf_counter()
    tables = reproduce(protocol, jobs=args.jobs, backend=args.backend, progress=not args.no_progress)
    elapsed = time.perf_counter() - t0
    paths = write_results(tables, args.out)
    record = provenance(protocol, tables, argv=["python", "-m", "tsompc", *(sys.argv[1:] if argv is None else argv)],
                        jobs=args.jobs, backend=args.backend, elapsed=elapsed, git=checkout)
    (Path(args.out) / "provenance.json").write_text(json.dumps(record, indent=2, sort_keys=True) + "\n")
    print(f"wrote {len(paths) + 1} files to {args.out} in {elapsed:.1f} s", file=sys.stderr)
    return 0


def _fronts(args, argv) -> int:
    from .fronts import run_fronts

    t0 = time.perf_counter()
    try:
        frame = run_fronts(args.out, controllers=args.controllers, seeds=args.seeds, pop_size=args.pop_size,
                           n_gen=args.n_gen, jobs=args.jobs,
                           argv=["python", "-m", "tsompc", *(sys.argv[1:] if argv is None else argv)])
    except ValueError as exc:
        print(f"error: {exc}", file=sys.stderr)
        return 2
    print(f"fronts: {len(frame)} points in {args.out} ({time.perf_counter() - t0:.1f} s)", file=sys.stderr)
    return 0


def _fair(args, argv) -> int:
    from .fair import FAIR_PROTOCOL, run_fair

    try:
        if args.orientation != "plain":
            raise ValueError("--orientation does not apply to --space fair (its boxes are log10 boxes)")
        if args.seeds < 1 or args.jobs < 1:
            raise ValueError(f"--seeds and --jobs must be integers >= 1; got {args.seeds} and {args.jobs}")
        protocol = FAIR_PROTOCOL if args.seed is None else FAIR_PROTOCOL.replace(root_seed=args.seed)
        t0 = time.perf_counter()
        runs = run_fair(args.out, optimizers=args.optimizers, controllers=args.controllers, objectives=args.objectives,
                        seeds=args.seeds, protocol=protocol, n_agents=args.n_agents, n_iter=args.n_iter,
                        budget=args.budget, jobs=args.jobs, progress=not args.no_progress,
                        argv=["python", "-m", "tsompc", *(sys.argv[1:] if argv is None else argv)])
    except ValueError as exc:
        print(f"error: {exc}", file=sys.stderr)
        return 2
    print(f"fair study: {len(runs)} runs in {args.out} ({time.perf_counter() - t0:.1f} s)", file=sys.stderr)
    return 0


def _study(args, argv) -> int:
    if args.space == "fair":
        return _fair(args, argv)
    from .protocol import Protocol
    from .study import (STUDY_CONTROLLERS, STUDY_OPTIMIZERS, load_runs, provenance_record, read_provenance,
                        run_study, study_files)

    changes = {k: v for k, v in (("n_agents", args.n_agents), ("n_iter", args.n_iter), ("root_seed", args.seed))
               if v is not None}
    try:
        protocol = Protocol(**changes)
        if args.seeds < 1:
            raise ValueError(f"--seeds must be an integer >= 1; got {args.seeds}")
        if args.jobs < 1:
            raise ValueError(f"--jobs must be an integer >= 1; got {args.jobs}")
        if args.budget is not None and args.budget < 1:
            raise ValueError(f"--budget must be an integer >= 1; got {args.budget}")
        schedule = protocol.n_agents * protocol.n_iter
        if args.budget is not None and args.budget > schedule:
            raise ValueError(f"--budget must be at most n_agents x n_iter = {schedule}; got {args.budget}")
        previous = read_provenance(args.out, args.orientation)
    except ValueError as exc:
        print(f"error: {exc}", file=sys.stderr)
        return 2
    checkout = git_commit()
    names = study_files(args.orientation)
    t0 = time.perf_counter()
    interrupted = None
    try:
        runs, _ = run_study(protocol, optimizers=args.optimizers, controllers=args.controllers, seeds=args.seeds,
                            budget=args.budget, jobs=args.jobs, out=args.out, progress=not args.no_progress,
                            orientation=args.orientation)
    except ValueError as exc:
        print(f"error: {exc}", file=sys.stderr)
        return 2
    except BaseException as exc:                 # Ctrl-C, a killed worker: record what the files hold
        interrupted = exc
        path = Path(args.out) / names["runs"]
        if not path.exists():
            raise
        runs = load_runs(path)
    elapsed = time.perf_counter() - t0
    budget = int(runs["budget"].iloc[0]) if len(runs) else protocol.n_agents * protocol.n_iter
    command = ["python", "-m", "tsompc", *(sys.argv[1:] if argv is None else argv)]
    held = (set(runs["optimizer"]), set(runs["controller"]))
    record = provenance_record(protocol, budget=budget, seeds=int(runs["replicate"].max()) + 1 if len(runs) else 0,
                               optimizers=[o for o in STUDY_OPTIMIZERS if o in held[0]],
                               controllers=[c for c in STUDY_CONTROLLERS if c in held[1]], argv=command,
                               jobs=args.jobs, elapsed=elapsed, git=checkout, previous=previous, n_runs=len(runs),
                               orientation=args.orientation, completed=interrupted is None)
    (Path(args.out) / names["provenance"]).write_text(json.dumps(record, indent=2, sort_keys=True) + "\n")
    if interrupted is not None:
        print(f"interrupted: {len(runs)} runs in {args.out / names['runs']}, provenance written", file=sys.stderr)
        raise interrupted
    print(f"{len(runs)} runs in {args.out / names['runs']} ({elapsed:.1f} s)", file=sys.stderr)
    return 0


def _atomic_write(path: Path, write) -> None:
    """Write ``path`` through ``write(temporary_path)`` and ``os.replace`` (never a half-written file)."""
    import tempfile

    path = Path(path)
    fd, tmp = tempfile.mkstemp(dir=path.parent, prefix=f".{path.name}.", suffix=".tmp")
    os.close(fd)
    try:
        write(Path(tmp))
        umask = os.umask(0)
        os.umask(umask)
        os.chmod(tmp, 0o666 & ~umask)            # mkstemp makes 0600; give the file the usual mode
        os.replace(tmp, path)
    except BaseException:
        Path(tmp).unlink(missing_ok=True)
        raise


def _validate(args, argv) -> int:
    """``python -m tsompc validate``: run :func:`tsompc.optim.validation.run_validation`, write its files."""
    import cma
    import joblib
    import numpy as np
    import pandas as pd
    import scipy

    from . import __version__
    from .optim import OPTIMIZERS
    from .optim.validation import (EXPERIMENTS, VALIDATION_FILES, history_iterations, run_validation,
                                   validation_plan)
    from .reproducibility import platform_record

    options = {"--seeds": (args.seeds, 1), "--cmaes-seeds": (args.cmaes_seeds, 1),
               "--shifted-seeds": (args.shifted_seeds, 1), "--shift-seed": (args.shift_seed, 0),
               "--jobs": (args.jobs, 1), "--dim": (args.dim, 2),
               "--n-agents": (args.n_agents, max(c.min_agents for c in OPTIMIZERS.values())),
               "--n-iter": (args.n_iter, 1), "--history-every": (args.history_every, 1)}
    try:
        for name, (value, minimum) in options.items():
            if value < minimum:
                why = {"--dim": " (CMA-ES needs d >= 2)", "--n-agents": " (DE needs 5 agents)"}.get(name, "")
                raise ValueError(f"{name} must be an integer >= {minimum}{why}; got {value}")
        if args.out.exists() and not args.out.is_dir():
            raise ValueError(f"--out must be a directory; {args.out} is a file")
        plan = validation_plan(args.seeds, args.cmaes_seeds, args.shifted_seeds, args.shift_seed)
    except ValueError as exc:
        print(f"error: {exc}", file=sys.stderr)
        return 2
    checkout = git_commit()                      # before the results are written
    t0 = time.perf_counter()
    runs, history = run_validation(args.seeds, args.cmaes_seeds, args.shifted_seeds, args.shift_seed, d=args.dim,
                                   n_agents=args.n_agents, n_iter=args.n_iter, n_jobs=args.jobs,
                                   history_every=args.history_every, progress=not args.no_progress)
    elapsed = time.perf_counter() - t0
    seeds_of = {experiment: {name: sorted(int(s) for s in plan.loc[(plan["experiment"] == experiment)
                                                                   & (plan["optimizer"] == name), "seed"].unique())
                             for name in opts}
                for experiment, (_, opts, _) in EXPERIMENTS.items()}
    record = {
        "what": "benchmark validation of tsompc.optim read by the chapter 03_tso (tsompc.optim.validation."
                "run_validation)",
        "tsompc_version": __version__,
        "git": checkout,
        "command": ["python", "-m", "tsompc", *(sys.argv[1:] if argv is None else argv)],
        "jobs": args.jobs,
        "elapsed_s": round(elapsed, 3),
        "finished_utc": time.strftime("%Y-%m-%dT%H:%M:%SZ", time.gmtime()),
        "python": platform.python_version(),
        "platform": platform_record(),
        "versions": {"numpy": np.__version__, "scipy": scipy.__version__, "pandas": pd.__version__,
                     "cma": cma.__version__, "joblib": joblib.__version__},
        "protocol": {"d": args.dim, "n_agents": args.n_agents, "n_iter": args.n_iter},
        "experiments": {name: {"description": text, "optimizers": list(opts), "functions": list(fns),
                               "seeds": seeds_of[name], "runs": int((runs["experiment"] == name).sum())}
                        for name, (text, opts, fns) in EXPERIMENTS.items()},
        "shift_seed": args.shift_seed,
        "seed_rule": "each run's optimizer draws from numpy.random.default_rng(seed) (make_optimizer(name, lb, ub, "
                     "n_agents, n_iter, seed=seed)); origin: seeds 0..seeds-1, CMA-ES 0..min(cmaes_seeds, seeds)-1; "
                     "shifted: seeds 0..min(shifted_seeds, seeds)-1 with every minimum moved by "
                     "BENCHMARKS[function].random_shift(d, shift_seed) = default_rng(shift_seed).uniform(-bound/2, "
                     "bound/2, d); sequential: seeds 0..seeds-1 with sequential=True",
        "seeds": {"seeds": args.seeds, "cmaes_seeds": args.cmaes_seeds, "shifted_seeds": args.shifted_seeds},
        "history": {"experiments": ["origin"], "every": args.history_every,
                    "iterations": "1, every `every`-th and the last (1-based); f_best is the best value after "
                                  "that iteration, n_evals the evaluations made by then",
                    "points_per_run": int(history_iterations(args.n_iter, args.history_every).size)},
        "files": [VALIDATION_FILES["runs"], VALIDATION_FILES["history"]],
        "n_runs": len(runs),
        "float_format": "CSV floats are written with Python's repr: float(text) gives the same bits "
                        "(so does pandas.read_csv)",
    }
    out = args.out
    out.mkdir(parents=True, exist_ok=True)
    _atomic_write(out / VALIDATION_FILES["runs"], lambda p: runs.to_csv(p, index=False, lineterminator="\n"))
    _atomic_write(out / VALIDATION_FILES["history"], lambda p: history.to_csv(p, index=False, lineterminator="\n"))
    _atomic_write(out / VALIDATION_FILES["provenance"],
                  lambda p: p.write_text(json.dumps(record, indent=2, sort_keys=True) + "\n"))
    print(f"{len(runs)} runs in {out / VALIDATION_FILES['runs']} ({elapsed:.1f} s)", file=sys.stderr)
    return 0
