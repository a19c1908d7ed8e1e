"""Cost of one control step: LPV-MPC (CVXPY), LPV-MPC (condensed) and nonlinear MPC, in one run.

    python benchmarks/nmpc_step.py                    # both plants, both tasks, 3 repetitions (under a minute)
    python benchmarks/nmpc_step.py --quick            # 1 s runs, accurate plant only, once (about 10 s)
    python benchmarks/nmpc_step.py --csv book/data/nmpc_step.csv

Every controller drives the same closed loop (:func:`tsompc.closed_loop.simulate`, Table 1's
TSO-MPC design, horizon 10, ``|u| <= 500 N m``) on the unit step of §4.1 and on the Fourier
trajectory of Eq 12, wrapped in :class:`tsompc.nmpc.TimedController`, which records the wall
time of every ``control`` call (model, discretisation or NLP set-up, solve, and the Python
around it; the plant is not included).  Reported per controller: the number of calls, the
median and the 95th percentile in µs, and the ratio of the median to that of the condensed
LPV-MPC measured in the same run (smallest median over ``--repeats`` repetitions, see :func:`run`);
``solver_median_us``, the median time spent inside the numerical solver alone (Clarabel's own
``solve_time`` from CVXPY's ``solver_stats`` for the CVXPY LPV-MPC, the ``nlpsol`` call for the
NMPC; the compiled LPV-MPC has no separate layer, so its whole call is counted), and
``mean_iterations`` per call (Clarabel's interior-point iterations, the compiled LPV-MPC's
active-set iterations, the NLP solver's iterations).

* ``LPV-MPC (CVXPY)`` -- :class:`tsompc.mpc.CvxpyMPC` (Clarabel at 1e-12 tolerances);
* ``LPV-MPC (condensed)`` -- :class:`tsompc.condensed.CondensedMPC`, one design;
* ``NMPC (ipopt | fatrop | sqp)`` -- :class:`tsompc.nmpc.NonlinearMPC` with the protocol's model
  (RK4 on the accurate plant, forward Euler on the paper's Euler plant, where the SQP method
  is skipped because it fails there, see :mod:`tsompc.nmpc`).

On the accurate plant the LPV-MPC uses the exact zero-order-hold model, on the Euler plant the
forward-Euler one (``Protocol`` and ``Protocol.accurate_plant``).  The NMPC's solver statistics
are recorded: ``retried`` counts failed warm starts that were solved again from the cold start,
``unsolved`` the problems left unsolved (the NMPC's count, for the LPV-MPCs the calls that
returned a NaN torque, see :class:`tsompc.nmpc.TimedController`; the loop is then stopped as diverged, and
``diverged`` says so; the closed loop keeps calling the controller on the frozen state, and those
calls are timed too).  The last line printed is a JSON object with the numbers; ``--csv`` also
writes them with their provenance (date, machine with its load average, versions, command).
Absolute timings depend on the machine and its load (recorded with the run); compare the
ratios within one run.

BLAS threads: as in ``benchmarks/mpc_step.py``, ``OPENBLAS_NUM_THREADS=1`` is set before NumPy is
imported unless it is already set (multi-threaded BLAS on tiny matrices is slow on a busy machine).
"""

from __future__ import annotations

import os

os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")

import argparse  # noqa: E402
import datetime  # noqa: E402
import json  # noqa: E402
import platform  # noqa: E402
import sys  # noqa: E402

import numpy as np  # noqa: E402
import pandas as pd  # noqa: E402

import tsompc  # noqa: E402
from tsompc.closed_loop import simulate  # noqa: E402
from tsompc.paper import PAPER_TABLE1_MPC  # noqa: E402
from tsompc.protocol import Protocol  # noqa: E402
from tsompc.mpc import CvxpyMPC, paper_weights  # noqa: E402
from tsompc.nmpc import TimedController, nmpc_for  # noqa: E402
from tsompc.trajectories import fourier, step  # noqa: E402

__all__ = ["run", "main", "PARAMS"]

#: Table 1's TSO-MPC optimum (Q1, Q2, R1, R2).
PARAMS = tuple(PAPER_TABLE1_MPC["TSO-MPC"][k] for k in ("Q1", "Q2", "R1", "R2"))


class _Recorder:
    """Outside a :class:`TimedController`: per call, the solver time and iterations of the wrapped controller."""

    def __init__(self, timed: TimedController):
        self.timed, self.ctrl = timed, timed.controller
        self.n_agents, self.preview = timed.n_agents, timed.preview
        self.solver_s, self.iterations = [], []

    def reset(self):
        self.timed.reset()
        self.solver_s, self.iterations = [], []

    def control(self, x, r, a=None):
        before = getattr(self.ctrl, "n_iterations", 0)
        u = self.timed.control(x, r, a)
        if isinstance(self.ctrl, CvxpyMPC):
            st = self.ctrl.problem.solver_stats
            self.solver_s.append(st.solve_time)
            self.iterations.append(st.num_iters)
        elif hasattr(self.ctrl, "n_iterations"):                     # compiled LPV-MPC: all of it is solver
            self.solver_s.append(self.timed.times[-1])
            self.iterations.append(self.ctrl.n_iterations - before)
        return u


def _controllers(protocol: Protocol, solvers):
    Q, R = paper_weights(*PARAMS, reading=protocol.weight_reading)
    out = {"LPV-MPC (CVXPY)": CvxpyMPC(Q, R, horizon=protocol.horizon, Ts=protocol.Ts, u_max=protocol.u_max,
                                       discretization=protocol.discretization),
           "LPV-MPC (condensed)": protocol.mpc(PARAMS)}
    for s in solvers:
        if s == "sqp" and protocol.integrator == "euler":
            continue
        out[f"NMPC ({s})"] = nmpc_for(protocol, PARAMS, solver=s, on_failure="nan")
    return out


def run(quick: bool = False, duration: float | None = None, repeats: int | None = None,
        solvers=("ipopt", "fatrop", "sqp"), plants=("accurate", "euler"), verbose: bool = True) -> pd.DataFrame:
    """Run the benchmark; one row per plant, task and controller (see the module docstring).

    Parameters
    ----------
    quick : bool, optional
        1 s closed loops on the accurate plant only, one repetition.
    duration : float, optional
        Length of every closed loop in s (default 2.0, or 1.0 with ``quick``).
    repeats : int, optional
        Repetitions of every closed loop (default 3, or 1 with ``quick``), the controllers taking
        turns; the reported median and 95th percentile are the smallest over the repetitions,
        which discounts interference from other work on the machine.  The closed loops are
        deterministic, so the solver statistics are the same in every repetition.
    solvers : sequence of str, optional
        NMPC solvers to measure.
    plants : sequence of {"accurate", "euler"}, optional
    verbose : bool, optional
        Print a line per measurement.
    """
    say = print if verbose else (lambda *a, **k: None)
    duration = duration or (1.0 if quick else 2.0)
    repeats = repeats or (1 if quick else 3)
    if quick:
        plants = ("accurate",)
    rows = []
    for plant_name in plants:
        protocol = Protocol().accurate_plant() if plant_name == "accurate" else Protocol()
        controllers = _controllers(protocol, solvers)
        for task, ref in (("step", step()), ("fourier", fourier(**protocol.fourier))):
            found = {}
            for _ in range(repeats):
                for name, ctrl in controllers.items():
                    rec = _Recorder(TimedController(ctrl))
                    resp = simulate(rec, protocol.plant(), ref, duration)
                    stats = getattr(ctrl, "stats", None)
                    t = np.asarray(rec.timed.times) * 1e6
                    if stats:                                       # NMPC: its nlpsol calls, retries included
                        solver_s = [sum(s["wall_s"] for s in stats[i:j]) for i, j in _per_plan(stats)]
                        iterations = [s["iterations"] for s in stats]
                    else:
                        solver_s, iterations = rec.solver_s, rec.iterations
                    row = {"plant": plant_name, "task": task, "controller": name, "calls": t.size,
                           "repeats": repeats, "median_us": float(np.median(t)), "p95_us": float(np.percentile(t, 95)),
                           "solver_median_us": float(np.median(solver_s)) * 1e6,
                           "mean_iterations": float(np.mean(iterations)),
                           "retried": sum(bool(s.get("retried")) for s in stats) if stats else 0,
                           "unsolved": getattr(ctrl, "n_failures", rec.timed.n_nonfinite), "diverged": bool(resp.diverged[0])}
                    if name in found:
                        row["median_us"] = min(row["median_us"], found[name]["median_us"])
                        row["p95_us"] = min(row["p95_us"], found[name]["p95_us"])
                        row["solver_median_us"] = min(row["solver_median_us"], found[name]["solver_median_us"])
                    found[name] = row
            base = found["LPV-MPC (condensed)"]["median_us"]
            for name, row in found.items():
                row["ratio_to_condensed"] = row["median_us"] / base
                rows.append(row)
                say(f"{plant_name:8s} {task:7s} {name:22s} median {row['median_us']:10.1f} us   "
                    f"p95 {row['p95_us']:10.1f} us   retried {row['retried']}  unsolved {row['unsolved']}")
    return pd.DataFrame(rows)


def _per_plan(stats):
    """Index ranges of the NMPC's solver calls per control call (a retried call and its retry together)."""
    out, i = [], 0
    while i < len(stats):
        j = i + 1 + int(bool(stats[i].get("retried")))
        out.append((i, j))
        i = j
    return out


def provenance(argv) -> dict:
    """Date, machine and versions stamped on the CSV."""
    import casadi
    import cvxpy

    return {"date_utc": datetime.datetime.now(datetime.timezone.utc).strftime("%Y-%m-%dT%H:%M:%SZ"),
            "machine": f"{platform.machine()} {os.cpu_count()} cpu, load {os.getloadavg()[0]:.2f}",
            "python": platform.python_version(), "numpy": np.__version__, "casadi": casadi.__version__,
            "cvxpy": cvxpy.__version__, "tsompc": tsompc.__version__,
            "openblas_threads": os.environ.get("OPENBLAS_NUM_THREADS", ""),
            "command": "python benchmarks/nmpc_step.py " + " ".join(argv)}


def main(argv=None) -> dict:
    """Command-line entry point; returns the numbers printed as JSON."""
    argv = sys.argv[1:] if argv is None else argv
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--quick", action="store_true", help="1 s runs on the accurate plant only")
    ap.add_argument("--duration", type=float, default=None, help="closed-loop length in s (default 2)")
    ap.add_argument("--repeats", type=int, default=None, help="repetitions of every closed loop (default 3)")
    ap.add_argument("--csv", default=None, help="also write the table (with provenance) to this CSV file")
    args = ap.parse_args(argv)
    df = run(quick=args.quick, duration=args.duration, repeats=args.repeats)
    prov = provenance(argv)
    if args.csv:
        out = df.copy()
        for k, v in prov.items():
            out[k] = v
        out.to_csv(args.csv, index=False, float_format="%.6g")
    rows = [{k: (None if isinstance(v, float) and v != v else v) for k, v in r.items()}
            for r in df.round(3).to_dict(orient="records")]                 # NaN is not JSON
    result = {"rows": rows, "provenance": prov}
    print(json.dumps(result))
    return result


if __name__ == "__main__":
    main()
