"""Command line: ``python -m tsompc {reproduce,study,fronts,robots,validate} ...`` (``--help`` for examples).

``reproduce`` runs every experiment of the paper's §4 (:func:`tsompc.reproduce.reproduce`) and writes
tidy CSV files into ``--out`` (default ``results``), one per table or figure, and ``provenance.json``:
the version and git commit, the full :class:`~tsompc.protocol.Protocol`, its ``config_id``, the root
seed and every trial's seed, the command line, the engine, the wall time, the platform, every
installed distribution and the SHA-256 of each file (:func:`provenance`, :func:`write_results`).
``--out`` is checked before anything is computed; every file is written atomically and the
provenance last.  The same options give identical CSV files whatever ``--jobs`` and ``--backend``.

``study`` runs the factorial study (:mod:`tsompc.study`; ``--orientation mirrored|log`` its mirrored
and log10 boxes) or, with ``--space fair``, the fair comparison (:mod:`tsompc.fair`); ``fronts`` the
trade-off fronts (:mod:`tsompc.fronts`); ``robots`` the fair comparison on n-joint robots and, with
``--fronts``, their fronts (:mod:`tsompc.robots.study`); ``validate`` the optimizers' benchmark validation
(:mod:`tsompc.optim.validation`).  The studies run through :mod:`tsompc.runner`: resumable, every
finished run recorded at once and merged into the CSV files, several processes allowed on one
``--out``, one provenance session per invocation (also an interrupted one: exit status 130).

Every long command takes ``--jobs N`` (-1: all cores or workers), ``--backend loky|threading|dask``
and ``--scheduler ADDRESS`` (a running dask scheduler).  Bad options exit with status 2 and one line
naming the option, before anything runs.  ``--version`` prints the version from git and the commit.
"""

from __future__ import annotations

import argparse
import json
import platform
import re
import sys
import time
from pathlib import Path

from ._version import git_commit

__all__ = ["main", "entry", "write_results", "provenance", "git_commit"]


def provenance(protocol, tables: dict, *, argv=None, jobs=1, backend="loky", elapsed=None, git=None,
               scheduler=None) -> dict:
    """The provenance record written next to the CSV files (see the module docstring).

    ``git`` is the :func:`git_commit` record taken before the run (default: taken now);
    taken after writing the results, it would count them as uncommitted changes.
    :func:`write_results` adds each file's SHA-256.
    """
    from . import __version__
    from .paper import TABLE1_CONTROLLERS as CONTROLLERS
    from .protocol import config_id, trial_seed
    from .reproducibility import platform_record
    from .runner import installed_distributions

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
        "scheduler": scheduler,
        "elapsed_s": None if elapsed is None else round(float(elapsed), 3),
        "python": platform.python_version(),
        "platform": platform_record(),
        "versions": installed_distributions(),
        "files": sorted(f"{k}.csv" for k in tables),
        "units": {"ts_*": "s", "os_*": "% of the step", "t": "s", "q, q_ref, error": "rad", "u": "N m",
                  "kp": "1/s^2 (proportional gain, physical meaning)", "kd": "1/s (derivative gain)",
                  "Q1, Q2, R1, R2": f"the paper's MPC weights, reading {protocol.weight_reading!r}"},
    }


def write_results(tables: dict, out: Path, record: dict | None = None) -> list[Path]:
    """Write each table as ``out/<name>.csv`` (floats at full precision) and, last, ``record`` as
    ``out/provenance.json`` vouching for each file's rows, SHA-256 and column kinds; return the paths
    (:func:`tsompc.runner.write_tables`: the old provenance deleted first, every file atomic, so a run
    stopped while writing leaves no record claiming files it did not finish)."""
    from .runner import atomic_write, prepare_out, write_tables

    out = prepare_out(out)
    files = {f"{name}.csv": df for name, df in tables.items()}
    if record is None:
        for name, df in files.items():
            atomic_write(out / name, df.to_csv(index=False, lineterminator="\n"))
        return [out / name for name in files]
    return write_tables(out, files, record, "provenance.json")


DESCRIPTION = """\
The long computations of the book tsompc (a reproduction of Li et al., Math. Biosci. Eng. 19(9), 2022,
doi:10.3934/mbe.2022436). Each command writes tidy CSV files and a provenance record into a directory;
the study commands are resumable and safe for several processes on one directory."""

EXAMPLES = """\
examples:
  python -m tsompc reproduce --out results --jobs 2
  python -m tsompc study --out book/data --seeds 30 --jobs 2
  python -m tsompc study --out D --seeds 1 --optimizers tso random --controllers ctc \\
      --n-agents 4 --n-iter 2 --backend dask                      # on a dask LocalCluster
  python -m tsompc study --out D --backend dask --scheduler tcp://10.0.0.5:8786   # a running cluster
  python -m tsompc study --out book/data --space fair --jobs -1
  python -m tsompc study --out book/data --space anytime --jobs 2
  python -m tsompc fronts --out book/data --seeds 10 --jobs 2
  python -m tsompc robots --out book/data --seeds 10 --jobs 2
  python -m tsompc robots --out book/data --fronts --seeds 3 --jobs 2
  python -m tsompc robots --out book/data --rate-sweep --jobs 2
  python -m tsompc validate --out book/data --jobs 2

Run "python -m tsompc COMMAND --help" for a command's options."""


class _Version(argparse.Action):
    """``--version``: the version from git and the commit, computed only when asked."""

    def __init__(self, option_strings, dest=argparse.SUPPRESS, default=argparse.SUPPRESS, help=None):
        super().__init__(option_strings, dest=dest, default=default, nargs=0, help=help)

    def __call__(self, parser, namespace, values, option_string=None):
        from ._version import version

        git = git_commit()
        where = "not a git checkout" if git["commit"] is None else \
            f"commit {git['commit']}{', uncommitted changes' if git['dirty'] else ''}"
        print(f"tsompc {version()} ({where})")
        parser.exit()


class _Parser(argparse.ArgumentParser):
    """An ``ArgumentParser`` whose errors are one line on stderr (no usage block) and exit status 2."""

    def error(self, message):
        text = " ".join(message.split())
        self.exit(2, f"error: {text} ({self.prog} --help for the options)\n")


def _directory(text: str) -> Path:
    """``--out``: a directory path; an empty one (which would mean the current directory) is refused."""
    if not text.strip():
        raise argparse.ArgumentTypeError(f"must be a directory path; got {text!r}")
    return Path(text)


#: Names the API gives its parameters where they differ from the option's ``dest``.
_ALIASES = {"root_seed": "seed", "variant": "variants", "robot": "robots", "optimizer": "optimizers",
            "controller": "controllers", "objective": "objectives", "n_jobs": "jobs", "d": "dim",
            "backend": "backend", "scheduler": "scheduler"}


def _with_option(parser: argparse.ArgumentParser, argv, text: str) -> str:
    """``text`` (a ValueError's message) with a leading API parameter name put as its option,
    e.g. ``n_iter must be ...`` as ``--n-iter must be ...``."""
    match = re.match(r"(\w+)(?=\s)", text)
    if not match:
        return text
    sub = parser._subparsers._group_actions[0].choices.get(next((a for a in (argv or sys.argv[1:])
                                                                  if not a.startswith("-")), ""), parser)
    dest = _ALIASES.get(match.group(1), match.group(1))
    for action in sub._actions:
        if action.dest == dest and action.option_strings:
            return action.option_strings[-1] + text[match.end():]
    return text


def _engine_options(p: argparse.ArgumentParser, what: str) -> None:
    from .names import BACKENDS

    CONNECT_TIMEOUT = 3                        # tsompc.runner.CONNECT_TIMEOUT (not imported: --help loads no numpy)

    g = p.add_argument_group("engine (tsompc.runner)")
    g.add_argument("--jobs", type=int, default=1, help=f"parallel workers for the {what}, -1 for all cores or all "
                                                      "workers of the dask cluster (default 1: in this process); at "
                                                      "most one per run to make and, on this machine, per core")
    g.add_argument("--backend", choices=BACKENDS, default="loky",
                   help="joblib backend: loky (worker processes, default), threading, or dask (a LocalCluster of "
                        "--jobs workers, or the scheduler at --scheduler)")
    g.add_argument("--scheduler", default=None, metavar="ADDRESS",
                   help="address of a running dask scheduler (e.g. tcp://host:8786, as dask-jobqueue starts on "
                        f"Slurm/PBS); needs --backend dask; refused (exit 2) if it does not answer within "
                        f"{CONNECT_TIMEOUT:g} s")


def _parser() -> argparse.ArgumentParser:
    from .names import (ALL_ROBOT_NAMES, FAIR_OBJECTIVES, FAIR_VARIANTS, ORIENTATIONS, ROBOT_NAMES, STUDY_CONTROLLERS,
                        STUDY_OPTIMIZERS)

    formatter = argparse.RawDescriptionHelpFormatter
    parser = _Parser(prog="python -m tsompc", description=DESCRIPTION, epilog=EXAMPLES, formatter_class=formatter)
    parser.add_argument("--version", action=_Version, help="print the version (from git) and the commit, and exit")
    sub = parser.add_subparsers(dest="command", required=True, metavar="COMMAND")
    rep = sub.add_parser("reproduce", help="run the experiments of the paper's section 4 and write CSV results",
                         formatter_class=formatter,
                         description="Run Tables 1-2 and Figures 2-7 of the paper's section 4 (tuning trials, "
                                     "step responses, tracking, robustness) and write one tidy CSV per table or "
                                     "figure and provenance.json into --out. The same options give identical "
                                     "files whatever --jobs and --backend are.",
                         epilog="example:\n  python -m tsompc reproduce --out results --jobs 2")
    rep.add_argument("--trials", type=int, default=None, help="independent trials per controller (default 6)")
    rep.add_argument("--out", type=_directory, default=Path("results"), help="output directory (default ./results)")
    rep.add_argument("--n-agents", type=int, default=None, help="search agents (default 30)")
    rep.add_argument("--n-iter", type=int, default=None, help="iterations (default 50)")
    rep.add_argument("--seed", type=int, default=None, help="root seed of every trial's seed (default 2022)")
    rep.add_argument("--simulator", choices=("paper", "accurate"), default="paper",
                     help="tune on the paper's simulator (default: Euler plant and model) or on the accurate "
                          "plant (Dormand-Prince, exact ZOH model)")
    rep.add_argument("--no-progress", action="store_true", help="no progress bar")
    rep.add_argument("--force", action="store_true", help="overwrite the results of another configuration in --out "
                                                          "(refused by default, before anything is computed)")
    _engine_options(rep, "trials")

    st = sub.add_parser("study", help="the factorial study: every optimizer x both controllers, many seeds",
                        formatter_class=formatter,
                        description="Tune every controller with every optimizer from --seeds seeds at one "
                                    "evaluation budget. Resumable: runs already stored in --out are kept. Several "
                                    "processes (say, different --optimizers on machines sharing a disk) may write "
                                    "to one --out at once: every finished run is recorded at once and merged.",
                        epilog="examples:\n  python -m tsompc study --out book/data --seeds 30 --jobs 2\n"
                               "  python -m tsompc study --out book/data --seeds 30 --jobs 2 --orientation mirrored\n"
                               "  python -m tsompc study --out book/data --space fair --jobs -1\n"
                               "  python -m tsompc study --out book/data --space anytime --jobs 2")
    st.add_argument("--out", type=_directory, required=True, help="output directory (study.csv, study_convergence.csv, "
                                                            "study_provenance.json)")
    st.add_argument("--seeds", type=int, default=None, help="replicates per optimizer and controller (default 30; "
                                                            "15 with --space anytime)")
    st.add_argument("--optimizers", nargs="+", default=None, choices=STUDY_OPTIMIZERS,
                    metavar="NAME", help=f"distinct names among {' '.join(STUDY_OPTIMIZERS)}: the paper's five, "
                                         "three baselines and two Bayesian optimizers, Optuna's TPE (tpe) and a "
                                         "Gaussian process with expected improvement (gpbo) (default the first "
                                         "eight; with --space anytime tso cmaes de random tpe gpbo)")
    st.add_argument("--controllers", nargs="+", default=list(STUDY_CONTROLLERS), choices=STUDY_CONTROLLERS,
                    metavar="NAME", help="ctc, mpc or both (default both)")
    st.add_argument("--budget", type=int, default=None, help="objective evaluations per run, at most "
                                                             "n_agents x n_iter (default n_agents x n_iter = 1500)")
    st.add_argument("--n-agents", type=int, default=None, help="search agents (default 30)")
    st.add_argument("--n-iter", type=int, default=None, help="iterations of each optimizer's schedule (default 50)")
    st.add_argument("--seed", type=int, default=None, help="root seed (default 2022)")
    st.add_argument("--orientation", choices=ORIENTATIONS, default="plain",
                    help="the search box as the optimizers see it: plain (default), mirrored (the design "
                         "lb + ub - y is simulated for the optimizer's y; files study_mirrored*) or log "
                         "(the optimizer searches log10 of every parameter; files study_log*)")
    st.add_argument("--space", choices=("paper", "fair", "anytime"), default="paper",
                    help="paper (default): the paper's protocol, the CTC unbounded, boxes by --orientation; fair: "
                         "both controllers limited to 500 N m, log10 boxes that do not bind (tsompc.fair), "
                         "both --objectives; files fair_study.csv and fair_study_provenance.json; anytime: the "
                         "tuners' best objective after 25 to 1500 simulations under --protocols (tsompc.anytime; "
                         "default optimizers tso cmaes de random and the Bayesian optimizers tpe gpbo, 15 seeds); "
                         "files anytime.csv, anytime_curves.csv, anytime_provenance.json")
    st.add_argument("--protocols", nargs="+", default=None, choices=("paper", "fair"), metavar="NAME",
                    help="with --space anytime: paper (the paper's protocol, Eq 9) and/or fair (50 N m, the ITAE) "
                         "(default both)")
    st.add_argument("--objectives", nargs="+", default=None, choices=FAIR_OBJECTIVES,
                    metavar="NAME", help="with --space fair: fod (Eq 9 as printed) and/or itae (Eq 10, 5 s step) "
                                         "(default both)")
    st.add_argument("--u-max", nargs="+", type=float, default=None, metavar="N_M",
                    help="with --space fair: the common torque limits in N m, each in (0, 500] (default 500; several "
                         "give the authority sweep)")
    st.add_argument("--variants", nargs="+", default=None, choices=[v for c in ("ctc", "mpc") for v in FAIR_VARIANTS[c]],
                    metavar="NAME", help="with --space fair: the controller variants (default all: ctc clip, scale, "
                                         "2dof; mpc hp10, covering)")
    st.add_argument("--no-progress", action="store_true", help="no progress bar")
    _engine_options(st, "runs")

    fr = sub.add_parser("fronts", help="Pareto fronts of FoD, peak torque, energy and c_min for both controllers",
                        formatter_class=formatter,
                        description="NSGA-II (pymoo) fronts of both controllers at equal torque limits in the fair "
                                    "box (tsompc.fronts). Resumable: fronts already stored in --out are kept.",
                        epilog="examples:\n  python -m tsompc fronts --out book/data --seeds 10 --jobs 2\n"
                               "  python -m tsompc fronts --out book/data --u-max 10 --variants clip scale 2dof hp10 "
                               "covering --seeds 5 --jobs 2")
    fr.add_argument("--out", type=_directory, required=True, help="output directory (fronts.csv, fronts_provenance.json)")
    fr.add_argument("--seeds", type=int, default=10, help="NSGA-II runs per controller (default 10)")
    fr.add_argument("--pop-size", type=int, default=100, help="population (default 100)")
    fr.add_argument("--n-gen", type=int, default=100, help="generations (default 100)")
    fr.add_argument("--controllers", nargs="+", default=list(STUDY_CONTROLLERS), choices=STUDY_CONTROLLERS,
                    metavar="NAME", help="ctc, mpc or both (default both)")
    fr.add_argument("--variants", nargs="+", default=None, choices=[v for c in ("ctc", "mpc") for v in FAIR_VARIANTS[c]],
                    metavar="NAME", help="the controller variants (default each family's first: ctc clip, mpc hp10)")
    fr.add_argument("--u-max", nargs="+", type=float, default=[500.0], metavar="N_M",
                    help="the common torque limits in N m, each in (0, 500] (default 500)")
    _engine_options(fr, "fronts")

    ro = sub.add_parser("robots", help="MPC against CTC on n-joint robots (two-link, UR5, Franka Panda) at their own limits",
                        formatter_class=formatter,
                        description="Tune the LPV-MPC and the CTC of every robot under the fair protocol carried to "
                                    "n joints (tsompc.robots.study: the robot's torque and velocity limits, log10 "
                                    "boxes per joint, Eq 9's FoD of the +1 rad step, on the robots beyond the default four "
                                    "the step that keeps every link above the mount) and measure each tuned design's "
                                    "effort, Fourier tracking and payload robustness; files robots.csv, "
                                    "robots_payload.csv, robots_provenance.json (robots_arms.csv, "
                                    "robots_arms_payload.csv, robots_arms_provenance.json, beside them, when a robot "
                                    "beyond the default four is named: the arms study). With --fronts: NSGA-II fronts of "
                                    "FoD, peak torque and energy (robots_fronts.csv). Resumable. Robots beyond the "
                                    "default four: ur5-3-erd, ur5-6-erd (the UR5 with a step that keeps every link "
                                    "0.05 m above its mount), ur5-3-cyl, ur5-6-cyl (the same with plausible "
                                    "solid-cylinder inertias) and panda (Franka Emika Panda, 7 joints, at Franka's "
                                    "published limits).",
                        epilog="examples:\n  python -m tsompc robots --out book/data --seeds 10 --jobs 2\n"
                               "  python -m tsompc robots --out runs/limits --robots ur5-3-cyl ur5-6-cyl panda "
                               "--variants limited hp10 --seeds 10 --jobs 2\n"
                               "  python -m tsompc robots --out book/data --fronts --seeds 3 --jobs 2\n"
                               "  python -m tsompc robots --out book/data --rate-sweep --jobs 2")
    ro.add_argument("--out", type=_directory, required=True, help="output directory")
    ro.add_argument("--robots", nargs="+", default=None, choices=ALL_ROBOT_NAMES, metavar="NAME",
                    help=f"distinct names among {' '.join(ALL_ROBOT_NAMES)} (default the committed study's "
                         f"{' '.join(ROBOT_NAMES)}; panda is the Franka Emika Panda)")
    ro.add_argument("--optimizers", nargs="+", default=None, choices=STUDY_OPTIMIZERS,
                    metavar="NAME", help="distinct names among the study's optimizers (default tso cmaes random)")
    ro.add_argument("--controllers", nargs="+", default=None, choices=STUDY_CONTROLLERS,
                    metavar="NAME", help="ctc, mpc or both (default both)")
    ro.add_argument("--variants", nargs="+", default=None, choices=("clip", "scale", "limited", "hp10", "limits"),
                    metavar="NAME",
                    help="the tuning study's variants (default clip and hp10): the CTC with per-joint clipping "
                         "(clip) or the direction-preserving scaling of its feedback torque (scale), or the "
                         "limit-aware CTC: scaling, tracking Ruckig's reference within the velocity, acceleration "
                         "and jerk limits (limited); the torque-limited MPC (hp10), or the limit-aware MPC with "
                         "the velocity limits and the binding position limits in its QP, softened by an exact "
                         "penalty (limits)")
    ro.add_argument("--seeds", type=int, default=None, help="replicates per cell (default 10), or NSGA-II runs per "
                                                            "robot and controller with --fronts (default 3)")
    ro.add_argument("--budget", type=int, default=None, help="evaluations per run, at most n_agents x n_iter "
                                                             "(default 1500)")
    ro.add_argument("--n-agents", type=int, default=None, help="search agents (default 30)")
    ro.add_argument("--n-iter", type=int, default=None, help="iterations (default 50)")
    ro.add_argument("--fronts", action="store_true", help="run the NSGA-II fronts instead of the tuning study")
    ro.add_argument("--rate-sweep", action="store_true",
                    help="instead: the sweep of the CVXPY MPC with the velocity limits in its QP (robots_rate.csv; "
                         "robots ur5-3 ur5-6 unless --robots names some of them)")
    ro.add_argument("--pop-size", type=int, default=None, help="with --fronts: population (default 40)")
    ro.add_argument("--n-gen", type=int, default=None, help="with --fronts: generations (default 25)")
    ro.add_argument("--no-progress", action="store_true", help="no progress bar")
    _engine_options(ro, "runs")

    va = sub.add_parser("validate", help="the optimizers' benchmark validation read by the chapter 'Transient search optimization' (03_tso)",
                        formatter_class=formatter,
                        description="Run the benchmark validation of the optimizers (every optimizer x five "
                                    "benchmark functions, the shifted-minimum runs, the authors' sequential loops) "
                                    "and write optim_validation.csv, optim_validation_history.csv and "
                                    "optim_validation_provenance.json to --out. The results do not depend on --jobs.",
                        epilog="example:\n  python -m tsompc validate --out book/data --jobs 2")
    va.add_argument("--out", type=_directory, required=True, help="output directory")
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
    va.add_argument("--force", action="store_true", help="overwrite the validation of other options in --out "
                                                         "(refused by default, before anything is computed)")
    _engine_options(va, "runs")
    return parser


def _command(argv) -> list[str]:
    return ["python", "-m", "tsompc", *(sys.argv[1:] if argv is None else argv)]


def entry(argv=None) -> int:
    """``python -m tsompc`` and the ``tsompc`` script: :func:`main`, then the command's loky workers end
    with it, on every way out (an in-process :func:`main`, as in a test or a notebook, keeps them for its
    next run; they end with that process)."""
    try:
        return main(argv)
    finally:
        if "tsompc.runner" in sys.modules:
            sys.modules["tsompc.runner"].shutdown_workers()


def main(argv=None) -> int:
    """The command line, in process; returns the exit status (:func:`entry` is the script's entry point).

    Bad options give exit status 2 and one line naming the option, before anything is computed;
    an interrupted study (Ctrl-C, SIGTERM) keeps every finished run and gives 130.
    """
    parser = _parser()
    args = parser.parse_args(argv)
    run = {"reproduce": _reproduce, "study": _study, "fronts": _fronts, "robots": _robots,
           "validate": _validate}[args.command]
    try:
        from .runner import check_engine

        check_engine(args.backend, args.jobs, args.scheduler, prefix="--")
        return run(args, argv)
    except ValueError as exc:
        from .runner import EngineError

        text = f"--{exc}" if isinstance(exc, EngineError) else _with_option(parser, argv, str(exc))
        print(f"error: {' '.join(text.split())}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        out = getattr(args, "out", None)
        print(f"interrupted: every finished run is kept in {out}; the same command resumes", file=sys.stderr)
        return 130


def _reproduce(args, argv) -> int:
    from .protocol import Protocol, config_id
    from .reproduce import reproduce
    from .runner import guard_out, prepare_out

    changes = {k: v for k, v in (("trials", args.trials), ("n_agents", args.n_agents), ("n_iter", args.n_iter),
                                 ("root_seed", args.seed)) if v is not None}
    protocol = Protocol(**changes)
    if args.simulator == "accurate":
        protocol = protocol.accurate_plant()
    out = prepare_out(args.out)                   # refused now, not after the computation
    cid = config_id(protocol)
    guard_out(out, "provenance.json", lambda p: None if p.get("config_id") == cid else
              f"config_id {p.get('config_id')}, this run {cid}", force=args.force)
    checkout = git_commit()                      # before the results are written
    t0 = time.perf_counter()
    tables = reproduce(protocol, jobs=args.jobs, backend=args.backend, scheduler=args.scheduler,
                       progress=not args.no_progress)
    elapsed = time.perf_counter() - t0
    record = provenance(protocol, tables, argv=_command(argv), jobs=args.jobs, backend=args.backend,
                        elapsed=elapsed, git=checkout, scheduler=args.scheduler)
    paths = write_results(tables, out, record)
    print(f"wrote {len(paths)} files to {out} in {elapsed:.1f} s", file=sys.stderr)
    return 0


def _fronts(args, argv) -> int:
    from .fronts import run_fronts

    t0 = time.perf_counter()
    frame = run_fronts(args.out, controllers=args.controllers, variants=args.variants, u_max=args.u_max,
                       seeds=args.seeds, pop_size=args.pop_size,
                       n_gen=args.n_gen, jobs=args.jobs, backend=args.backend, scheduler=args.scheduler,
                       argv=_command(argv))
    print(f"fronts: {len(frame)} points in {args.out} ({time.perf_counter() - t0:.1f} s)", file=sys.stderr)
    return 0


def _robots(args, argv) -> int:
    from .names import ROBOT_NAMES, STUDY_CONTROLLERS
    from .robots.study import RATE_ROBOTS, run_rate_sweep, run_robot_fronts, run_robots

    t0 = time.perf_counter()
    engine = dict(jobs=args.jobs, backend=args.backend, scheduler=args.scheduler, argv=_command(argv),
                  progress=not args.no_progress)
    if args.fronts and args.rate_sweep:
        raise ValueError("--rate-sweep and --fronts are two different runs; give one")
    given = {"--seeds": args.seeds, "--budget": args.budget, "--n-agents": args.n_agents, "--n-iter": args.n_iter,
             "--optimizers": args.optimizers, "--variants": args.variants, "--controllers": args.controllers,
             "--pop-size": args.pop_size, "--n-gen": args.n_gen}
    if args.rate_sweep:
        extra = [name for name, value in given.items() if value is not None]
        if extra:
            raise ValueError(f"{extra[0]} does not apply to --rate-sweep (it takes --robots ur5-3 and/or ur5-6 and "
                             "the engine options only)")
        frame = run_rate_sweep(args.out, robots=args.robots or list(RATE_ROBOTS), **engine)
        print(f"rate-aware sweep: {len(frame)} designs in {args.out} ({time.perf_counter() - t0:.1f} s)",
              file=sys.stderr)
        return 0
    common = dict(robots=args.robots or list(ROBOT_NAMES), controllers=args.controllers or list(STUDY_CONTROLLERS),
                  **engine)
    if args.fronts:
        extra = [name for name in ("--budget", "--n-agents", "--n-iter", "--optimizers", "--variants")
                 if given[name] is not None]
        if extra:
            raise ValueError(f"{extra[0]} does not apply to --fronts (NSGA-II fronts of every controller: use "
                             "--pop-size, --n-gen, --seeds)")
        frame = run_robot_fronts(args.out, seeds=3 if args.seeds is None else args.seeds,
                                 pop_size=40 if args.pop_size is None else args.pop_size,
                                 n_gen=25 if args.n_gen is None else args.n_gen, **common)
        print(f"robot fronts: {len(frame)} points in {args.out} ({time.perf_counter() - t0:.1f} s)", file=sys.stderr)
        return 0
    extra = [name for name in ("--pop-size", "--n-gen") if given[name] is not None]
    if extra:
        raise ValueError(f"{extra[0]} applies only to --fronts (the tuning study takes --n-agents, --n-iter, --budget)")
    frame = run_robots(args.out, optimizers=args.optimizers or ["tso", "cmaes", "random"], seeds=10 if args.seeds is None else args.seeds,
                       variants=args.variants, n_agents=args.n_agents, n_iter=args.n_iter, budget=args.budget, **common)
    print(f"robot study: {len(frame)} runs in {args.out} ({time.perf_counter() - t0:.1f} s)", file=sys.stderr)
    return 0


def _fair(args, argv) -> int:
    from .fair import run_fair

    if args.orientation != "plain":
        raise ValueError("--orientation does not apply to --space fair (its boxes are log10 boxes)")
    t0 = time.perf_counter()
    from .names import FAIR_OBJECTIVES

    runs = run_fair(args.out, optimizers=args.optimizers, controllers=args.controllers,
                    objectives=args.objectives or list(FAIR_OBJECTIVES), seeds=args.seeds,
                    u_max=[500.0] if args.u_max is None else args.u_max, variants=args.variants, root_seed=args.seed,
                    n_agents=args.n_agents, n_iter=args.n_iter,
                    budget=args.budget, jobs=args.jobs, backend=args.backend, scheduler=args.scheduler,
                    progress=not args.no_progress, argv=_command(argv))
    print(f"fair study: {len(runs)} runs in {args.out} ({time.perf_counter() - t0:.1f} s)", file=sys.stderr)
    return 0


def _anytime(args, argv) -> int:
    from .anytime import ANYTIME_OPTIMIZERS, PROTOCOLS, run_anytime

    for name, value in (("--objectives", args.objectives), ("--u-max", args.u_max), ("--variants", args.variants),
                        ("--budget", args.budget), ("--n-agents", args.n_agents), ("--n-iter", args.n_iter),
                        ("--seed", args.seed)):
        if value is not None:
            raise ValueError(f"{name} does not apply to --space anytime (its protocols, budgets and seeds are fixed: "
                             "tsompc.anytime)")
    if args.orientation != "plain":
        raise ValueError("--orientation does not apply to --space anytime (the paper's plain box, the fair log10 boxes)")
    optimizers = list(ANYTIME_OPTIMIZERS) if args.optimizers is None else args.optimizers
    bad = [o for o in optimizers if o not in ANYTIME_OPTIMIZERS]
    if bad:
        raise ValueError(f"--optimizers must be names among {' '.join(ANYTIME_OPTIMIZERS)} with --space anytime; "
                         f"got {bad[0]}")
    seeds = 15 if args.seeds is None else args.seeds
    if seeds < 1:
        raise ValueError(f"--seeds must be an integer >= 1; got {seeds}")
    t0 = time.perf_counter()
    runs, _ = run_anytime(args.out, protocols=args.protocols or list(PROTOCOLS), optimizers=optimizers,
                          controllers=args.controllers, seeds=seeds, jobs=args.jobs, backend=args.backend,
                          scheduler=args.scheduler, progress=not args.no_progress, argv=_command(argv))
    print(f"anytime study: {len(runs)} runs in {args.out} ({time.perf_counter() - t0:.1f} s)", file=sys.stderr)
    return 0


def _study(args, argv) -> int:
    if args.space == "anytime":
        return _anytime(args, argv)
    if args.protocols is not None:
        raise ValueError("--protocols applies only to --space anytime")
    from .names import FACTORIAL_OPTIMIZERS

    args.seeds = 30 if args.seeds is None else args.seeds
    args.optimizers = list(FACTORIAL_OPTIMIZERS) if args.optimizers is None else args.optimizers
    if args.space == "fair":
        return _fair(args, argv)
    for name, value in (("--objectives", args.objectives), ("--u-max", args.u_max), ("--variants", args.variants)):
        if value is not None:
            raise ValueError(f"{name} applies only to --space fair (the paper's study tunes Eq 9's FoD of the "
                             "paper's controllers, the CTC unbounded)")
    from .protocol import Protocol
    from .study import run_study, study_files

    changes = {k: v for k, v in (("n_agents", args.n_agents), ("n_iter", args.n_iter), ("root_seed", args.seed))
               if v is not None}
    protocol = Protocol(**changes)
    if args.seeds < 1:
        raise ValueError(f"--seeds must be an integer >= 1; got {args.seeds}")
    if args.budget is not None and args.budget < 1:
        raise ValueError(f"--budget must be an integer >= 1; got {args.budget}")
    schedule = protocol.n_agents * protocol.n_iter
    if args.budget is not None and args.budget > schedule:
        raise ValueError(f"--budget must be at most n_agents x n_iter = {schedule}; got {args.budget}")
    t0 = time.perf_counter()
    runs, _ = run_study(protocol, optimizers=args.optimizers, controllers=args.controllers, seeds=args.seeds,
                        budget=args.budget, jobs=args.jobs, backend=args.backend, scheduler=args.scheduler,
                        out=args.out, progress=not args.no_progress, orientation=args.orientation,
                        argv=_command(argv))
    print(f"{len(runs)} runs in {args.out / study_files(args.orientation)['runs']} "
          f"({time.perf_counter() - t0:.1f} s)", file=sys.stderr)
    return 0


def _validate(args, argv) -> int:
    """``python -m tsompc validate``: run :func:`tsompc.optim.validation.run_validation`, write its files."""
    from . import __version__
    from .optim import OPTIMIZERS
    from .optim.validation import (EXPERIMENTS, VALIDATION_FILES, history_iterations, run_validation,
                                   validation_plan)
    from .reproducibility import platform_record
    from .runner import guard_out, installed_distributions, prepare_out, write_tables

    options = {"--seeds": (args.seeds, 1), "--cmaes-seeds": (args.cmaes_seeds, 1),
               "--shifted-seeds": (args.shifted_seeds, 1), "--shift-seed": (args.shift_seed, 0),
               "--dim": (args.dim, 2),
               "--n-agents": (args.n_agents, max(c.min_agents for c in OPTIMIZERS.values())),
               "--n-iter": (args.n_iter, 1), "--history-every": (args.history_every, 1)}
    for name, (value, minimum) in options.items():
        if value < minimum:
            why = {"--dim": " (CMA-ES needs d >= 2)", "--n-agents": " (DE needs 5 agents)"}.get(name, "")
            raise ValueError(f"{name} must be an integer >= {minimum}{why}; got {value}")
    plan = validation_plan(args.seeds, args.cmaes_seeds, args.shifted_seeds, args.shift_seed)
    out = prepare_out(args.out)                   # refused now, not after the computation
    options_of = {"protocol": {"d": args.dim, "n_agents": args.n_agents, "n_iter": args.n_iter},
                  "seeds": {"seeds": args.seeds, "cmaes_seeds": args.cmaes_seeds, "shifted_seeds": args.shifted_seeds},
                  "shift_seed": args.shift_seed}

    def same(previous):
        differ = [k for k, v in options_of.items() if previous.get(k) != v]
        return ", ".join(f"{k} {previous.get(k)} against {options_of[k]}" for k in differ) or None

    guard_out(out, VALIDATION_FILES["provenance"], same, force=args.force)
    checkout = git_commit()                      # before the results are written
    t0 = time.perf_counter()
    runs, history = run_validation(args.seeds, args.cmaes_seeds, args.shifted_seeds, args.shift_seed, d=args.dim,
                                   n_agents=args.n_agents, n_iter=args.n_iter, n_jobs=args.jobs,
                                   backend=args.backend, scheduler=args.scheduler,
                                   history_every=args.history_every, progress=not args.no_progress)
    elapsed = time.perf_counter() - t0
    seeds_of = {experiment: {name: sorted(int(s) for s in plan.loc[(plan["experiment"] == experiment)
                                                                   & (plan["optimizer"] == name), "seed"].unique())
                             for name in opts}
                for experiment, (_, opts, _) in EXPERIMENTS.items()}
    record = {
        "what": "benchmark validation of tsompc.optim read by the chapter 'Transient search optimization' (03_tso) (tsompc.optim.validation."
                "run_validation)",
        "tsompc_version": __version__,
        "git": checkout,
        "command": ["python", "-m", "tsompc", *(sys.argv[1:] if argv is None else argv)],
        "jobs": args.jobs,
        "elapsed_s": round(elapsed, 3),
        "finished_utc": time.strftime("%Y-%m-%dT%H:%M:%SZ", time.gmtime()),
        "python": platform.python_version(),
        "platform": platform_record(),
        "engine": {"backend": args.backend, "jobs": args.jobs, "scheduler": args.scheduler},
        "versions": installed_distributions(),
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
    write_tables(out, {VALIDATION_FILES["runs"]: runs, VALIDATION_FILES["history"]: history}, record,
                 VALIDATION_FILES["provenance"])
    print(f"{len(runs)} runs in {out / VALIDATION_FILES['runs']} ({elapsed:.1f} s)", file=sys.stderr)
    return 0
