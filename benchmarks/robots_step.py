"""Cost of one agent-step of the n-joint LPV-MPC: the compiled engine against the CVXPY reference.

    python benchmarks/robots_step.py            # full run (about 5 min on 2 busy cores, after compilation)
    python benchmarks/robots_step.py --quick    # about 40 s
    python benchmarks/robots_step.py --quick --csv /tmp/robots_step.csv    # also the table with provenance

In one run, for the paper's two-link arm (horizontal, no gravity), the UR5's first three joints and
the full six-joint UR5 (both under gravity, gravity feed-forward), with the step of every joint by
+1 rad from the robot's start as reference, Hp = 10, Ts = 0.01 s and the accurate plant in the loop:

* ``fast_us`` -- one closed-loop step of :class:`tsompc.robots.RobotMPC` (compiled loop, one design);
* ``fast_pop_us`` -- the same per agent-step for a population of 30 designs;
* ``cvxpy_us`` -- one closed-loop step of :class:`tsompc.robots.CvxpyRobotMPC` through
  :func:`tsompc.closed_loop.simulate` (pinocchio model, SciPy ``expm``, CVXPY/Clarabel);
* ``ratio`` = ``cvxpy_us / fast_us``; ``budget_Ts`` whether each fits the real-time budget
  Ts = 10 000 us;
* ``max_rel_diff`` -- the largest relative difference of the first moves of the two engines on
  the states of the CVXPY closed loop.

Then the paper's case on both engines: :class:`tsompc.condensed.CondensedMPC` (specialised,
today's engine of the paper) against :class:`tsompc.robots.RobotMPC` on ``two_link()`` (general),
same design, same closed loop, one design and a population of 30: ``general / specialised``.

Then the MPC that knows the robot's limits (``--limits``, on by default): the study's variant
``limits`` (:func:`tsompc.robots.study._mpc_limits`: the velocity limits x :func:`~tsompc.robots.study.mpc_rate_margin` and the position
limits where they can bind as softened state constraints, :mod:`tsompc.qp`) on the robots of the
study (``--limit-robots``, default the UR5-3 and UR5-6 with plausible inertias and the Panda), the
step of the study, ``Q = (1, Qd = 1e-3)``, ``R = 1e-8``: per closed-loop step the compiled engine
with the limits (``limits_us``) and without (``box_us``), CVXPY with the same limits (``cvxpy_limits_us``, the
reference, :class:`tsompc.robots.CvxpyRobotMPC`), ``limits_ratio = cvxpy_limits_us / limits_us``
(target >= 100 on the UR5-6), active-set iterations per solve, and the largest relative difference
of the first moves on the states of the CVXPY loop (``limits_max_rel_diff``).

Then the gravity experiment that chose the default ``gravity="feedforward"``: the final angle
error after 3 s (2 s with ``--quick``) of the step on the UR5 (3 and 6 joints) for the three
modes and input weights R = 0, 1e-4, 1e-3 (Q = 50 on the angles, 0.1 on the rates).

Both engines are timed over the same closed loop: every step of the run (2 s; the limits, the 3 s
step of the study), so that a ratio compares the same mix of steps (during the move the limit-aware
QP takes several times the iterations it takes at rest; until the fifth session, 2026-12-24, CVXPY was
timed on the first 60 steps only, which flattered the compiled engine's average over all of them).
Each timing, the engine's and CVXPY's alike, is the shortest of the same number of runs (``repeats``:
5, 3 with ``--quick``; until the sixth session, 2026-12-24, CVXPY was timed in one run, and its time varied by
about 15 % between runs); the machine is shared, so read the ratios.  The last line
printed is a JSON object with every number.  ``OPENBLAS_NUM_THREADS=1`` is set before NumPy is
imported (SciPy's ``expm`` on tiny matrices is slower multi-threaded).
"""

from __future__ import annotations

import os

os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")

import argparse  # noqa: E402
import json  # noqa: E402
import time  # noqa: E402
import warnings  # noqa: E402

import numpy as np  # noqa: E402

TS = 0.01


def _best(fn, repeats):
    """The shortest of ``repeats`` timings of ``fn()``: on a shared machine the least disturbed one."""
    return _best_run(fn, repeats)[0]


def _best_run(fn, repeats):
    """``(shortest time, result of the last call)`` of ``repeats`` calls of ``fn()``: both the engine and
    CVXPY are timed so (the best of the same number of runs), and CVXPY's result is compared with the engine's."""
    times, out = [], None
    for _ in range(repeats):
        t0 = time.perf_counter()
        out = fn()
        times.append(time.perf_counter() - t0)
    return float(np.min(times)), out


def _design(n):
    return np.r_[np.full(n, 50.0), np.full(n, 0.101)], np.full(n, 1e-4)


def _population(n, P, seed=0):
    rng = np.random.default_rng(seed)
    qa, qv = rng.uniform(0.1, 50.0, (2, P))
    Q = np.c_[np.repeat(qa[:, None], n, 1), np.repeat(qv[:, None], n, 1)]
    R = rng.uniform(0.0, 1e-2, (P, n))
    R[: P // 3] = 0.0
    return Q, R


def engines(names, duration, repeats, P=30):
    from tsompc.closed_loop import simulate
    from tsompc.robots import CvxpyRobotMPC, RobotMPC, RobotPlant, robot_by_name, robot_step

    rows = []
    for name in names:
        rob = robot_by_name(name)
        n, plant, ref = rob.dof, RobotPlant(rob), robot_step(rob)
        Q, R = _design(n)
        fast = RobotMPC(rob, Q, R)
        fast.simulate(plant, ref, duration=0.05)                              # compile
        K = int(round(duration / TS))
        t_fast = _best(lambda: fast.simulate(plant, ref, duration=duration), repeats) / K
        Qp, Rp = _population(n, P)
        pop = RobotMPC(rob, Qp, Rp, on_failure="nan")
        t_pop = _best(lambda: pop.simulate(plant, ref, duration=duration), max(1, repeats // 2)) / (K * P)
        cvx = CvxpyRobotMPC(rob, Q, R)
        simulate(cvx, plant, ref, duration=2 * TS, x0=rob.x0)                 # compile the problem
        # the same closed-loop steps as the compiled engine's, the best of as many runs
        t_cvx, resp = _best_run(lambda: simulate(cvx, plant, ref, duration=duration, x0=rob.x0), repeats)
        t_cvx /= K
        X = resp.x[0, :-1]
        uf = np.array([RobotMPC(rob, Q, R).plan(x, ref.sample(TS, fast.horizon + 1 + k)[0][k:])[0, 0]
                       for k, x in enumerate(X)])
        uc = resp.u[0]
        rel = float((np.abs(uf - uc).max(axis=1) / np.maximum(np.abs(uc).max(axis=1), 1e-6)).max())
        rows.append({"robot": name, "dof": n, "fast_us": t_fast * 1e6, "fast_pop_us": t_pop * 1e6,
                     "cvxpy_us": t_cvx * 1e6, "ratio": t_cvx / t_fast, "fast_in_Ts": t_fast < TS,
                     "cvxpy_in_Ts": t_cvx < TS, "max_rel_diff": rel, "cvxpy_steps": K, "duration": duration,
                     "repeats": repeats})
    return rows


def paper_case(duration, repeats, P=30):
    from tsompc.condensed import CondensedMPC
    from tsompc.plant import Plant
    from tsompc.robots import RobotMPC, RobotPlant, robot_step, two_link
    from tsompc.trajectories import step

    rob = two_link()
    Q, R = _design(2)
    Qp, Rp = _population(2, P)
    out = {}
    for label, (q, r) in (("single", (Q, R)), ("population", (Qp, Rp))):
        old, new = CondensedMPC(q, r, on_failure="nan"), RobotMPC(rob, q, r, on_failure="nan")
        args_old, args_new = (Plant(), step()), (RobotPlant(rob), robot_step(rob))
        old.simulate(*args_old, duration=0.05)
        new.simulate(*args_new, duration=0.05)
        # interleave the two so that both see the same load on a shared machine
        t_old, t_new = [], []
        for _ in range(repeats):
            t_old.append(_best(lambda: old.simulate(*args_old, duration=duration), 1))
            t_new.append(_best(lambda: new.simulate(*args_new, duration=duration), 1))
        steps = int(round(duration / TS)) * old.n_agents
        a, b = np.min(t_old) / steps, np.min(t_new) / steps
        diff = float(np.abs(old.simulate(*args_old, duration=duration).x
                            - new.simulate(*args_new, duration=duration).x).max())
        out[label] = {"specialised_us": a * 1e6, "general_us": b * 1e6, "general_over_specialised": b / a,
                      "max_state_diff": diff}
    return out


#: The robots of issue 22's study (the safe step; the UR5 with plausible inertias, the Panda).
LIMIT_ROBOTS = ("ur5-3-cyl", "ur5-6-cyl", "panda")


def limits(names, duration, repeats):
    """The compiled engine with the study's state limits against CVXPY with the same, per closed-loop step."""
    from tsompc.closed_loop import simulate
    from tsompc.robots import CvxpyRobotMPC, RobotMPC, RobotPlant, robot_by_name, robot_step
    from tsompc.robots.study import _mpc_limits

    rows = []
    for name in names:
        rob = robot_by_name(name)
        n, plant, ref = rob.dof, RobotPlant(rob), robot_step(rob)
        Q, R = np.r_[np.ones(n), np.full(n, 1e-3)], np.full(n, 1e-8)
        lim = _mpc_limits(name, rob, "limits")
        K = int(round(duration / TS))
        eng, box = RobotMPC(rob, Q, R, **lim), RobotMPC(rob, Q, R)
        eng.simulate(plant, ref, duration=0.05)
        box.simulate(plant, ref, duration=0.05)
        t_lim, t_box = [], []
        for _ in range(repeats):                      # interleaved: both see the same load
            t_lim.append(_best(lambda: eng.simulate(plant, ref, duration=duration), 1))
            t_box.append(_best(lambda: box.simulate(plant, ref, duration=duration), 1))
        eng.n_iterations = eng.n_solves = eng.n_softened = 0
        resp = eng.simulate(plant, ref, duration=duration)
        its, softened = eng.n_iterations / eng.n_solves, eng.n_softened
        cvx = CvxpyRobotMPC(rob, Q, R, **lim)
        simulate(cvx, plant, ref, duration=2 * TS, x0=rob.x0)                 # compile the problem
        # the same closed-loop steps as the compiled engine's, the best of as many runs
        t_cvx, rc = _best_run(lambda: simulate(cvx, plant, ref, duration=duration, x0=rob.x0), repeats)
        t_cvx /= K
        windows = ref.sample(TS, K + eng.horizon + 1)[0]
        one = RobotMPC(rob, Q, R, **lim)
        uf = np.array([one.plan(x, windows[k:k + eng.horizon + 1])[0, 0] for k, x in enumerate(rc.x[0, :-1])])
        uc = rc.u[0]
        rel = float((np.abs(uf - uc).max(axis=1) / np.maximum(np.abs(uc).max(axis=1), 1e-6)).max())
        a, b = min(t_lim) / K, min(t_box) / K
        rows.append({"robot": name, "dof": n, "limit_rows": eng.n_limit_rows, "limits_us": a * 1e6, "box_us": b * 1e6,
                     "limits_over_box": a / b, "cvxpy_limits_us": t_cvx * 1e6, "limits_ratio": t_cvx / a,
                     "iterations_per_solve": its, "softened_solves": int(softened),
                     "peak_rate_ratio": float((np.abs(resp.x[0, :, n:]) / rob.qd_max).max()),
                     "limits_max_rel_diff": rel, "cvxpy_steps": K, "duration": duration, "repeats": repeats})
    return rows


def provenance(argv) -> dict:
    """Date, machine (with its load) and versions stamped on the CSV, as benchmarks/nmpc_step.py does."""
    import datetime
    import platform

    import cvxpy

    import tsompc

    return {"date_utc": datetime.datetime.now(datetime.timezone.utc).strftime("%Y-%m-%dT%H:%M:%SZ"),
            "machine": f"{platform.machine()} {os.cpu_count()} cpu, load {os.getloadavg()[0]:.2f}",
            "python": platform.python_version(), "numpy": np.__version__, "cvxpy": cvxpy.__version__,
            "tsompc": tsompc.__version__, "openblas_threads": os.environ.get("OPENBLAS_NUM_THREADS", ""),
            "command": "python benchmarks/robots_step.py " + " ".join(argv or [])}


def gravity_experiment(duration):
    from tsompc.robots import GRAVITY_MODES, RobotMPC, RobotPlant, robot_by_name, robot_step

    rows = []
    for name in ("ur5-3", "ur5-6"):
        rob = robot_by_name(name)
        n, plant = rob.dof, RobotPlant(rob)
        for Rv in (0.0, 1e-4, 1e-3):
            for mode in GRAVITY_MODES:
                resp = RobotMPC(rob, np.r_[np.full(n, 50.0), np.full(n, 0.1)], np.full(n, Rv),
                                gravity=mode).simulate(plant, robot_step(rob), duration=duration)
                e = np.abs(resp.error[0])
                rows.append({"robot": name, "R": Rv, "gravity": mode, "final_error_rad": float(e[-1].max()),
                             "error_at_1s_rad": float(e[int(round(1.0 / TS))].max()),
                             "peak_torque_ratio": float((np.abs(resp.u[0]) / rob.u_max).max())})
    return rows


def main(argv=None):
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0],
                                     formatter_class=argparse.RawDescriptionHelpFormatter,
                                     epilog="Prints tables, then one JSON line with every number.")
    parser.add_argument("--quick", action="store_true", help="shorter runs, fewer repetitions (about 40 s)")
    parser.add_argument("--no-gravity-experiment", action="store_true", help="skip the gravity experiment")
    parser.add_argument("--no-limits", action="store_true", help="skip the engine with state limits")
    parser.add_argument("--only-limits", action="store_true", help="run the engine with state limits only")
    parser.add_argument("--csv", default=None, help="also write the per-robot tables (with provenance) to this CSV")
    parser.add_argument("--limit-robots", nargs="+", default=list(LIMIT_ROBOTS), metavar="NAME",
                        help=f"the robots of the limits benchmark (default {' '.join(LIMIT_ROBOTS)}: the study's)")
    args = parser.parse_args(argv)
    warnings.filterwarnings("ignore")
    duration, repeats = (0.5, 3) if args.quick else (2.0, 5)
    names = ("two-link", "ur5-3", "ur5-6")
    out = {"OPENBLAS_NUM_THREADS": os.environ.get("OPENBLAS_NUM_THREADS"), "Ts_us": TS * 1e6, "horizon": 10,
           "quick": args.quick}
    if not args.no_limits:
        out["limits"] = limits(tuple(args.limit_robots), 3.0 if not args.quick else 1.0, repeats)
        print("The MPC with the limits in its QP (compiled) against CVXPY with the same limits, per step")
        for r in out["limits"]:
            print(f"  {r['robot']:9s} {r['limit_rows']:4d} rows: limits {r['limits_us']:8.1f} us, box only "
                  f"{r['box_us']:7.1f} us ({r['limits_over_box']:.1f}x), CVXPY {r['cvxpy_limits_us']:8.0f} us: ratio "
                  f"{r['limits_ratio']:5.0f} (target 100); {r['iterations_per_solve']:.2f} iterations a solve, "
                  f"{r['softened_solves']} softened, peak rate / limit {r['peak_rate_ratio']:.4f}, max rel diff "
                  f"{r['limits_max_rel_diff']:.1e}")
    if args.only_limits:
        return _finish(out, args, argv)
    out["engines"] = engines(names, duration, repeats)
    print(f"Per agent-step cost, Hp = 10, real-time budget Ts = {TS * 1e6:.0f} us")
    print(f"{'robot':10s} {'dof':>3s} {'fast us':>9s} {'pop30 us':>9s} {'cvxpy us':>10s} {'ratio':>7s} "
          f"{'fast<Ts':>7s} {'cvxpy<Ts':>8s} {'max rel diff':>12s}")
    for r in out["engines"]:
        print(f"{r['robot']:10s} {r['dof']:3d} {r['fast_us']:9.1f} {r['fast_pop_us']:9.1f} {r['cvxpy_us']:10.0f} "
              f"{r['ratio']:7.0f} {str(r['fast_in_Ts']):>7s} {str(r['cvxpy_in_Ts']):>8s} {r['max_rel_diff']:12.2e}")
    out["paper_case"] = paper_case(duration, repeats)
    print("\nThe paper's two-link arm: general engine (RobotMPC) against the specialised one (CondensedMPC)")
    for label, r in out["paper_case"].items():
        print(f"  {label:10s} specialised {r['specialised_us']:7.2f} us, general {r['general_us']:7.2f} us per "
              f"agent-step: ratio {r['general_over_specialised']:.2f} (limit 1.3); max state diff "
              f"{r['max_state_diff']:.1e}")
    if not args.no_gravity_experiment:
        out["gravity"] = gravity_experiment(2.0 if args.quick else 3.0)
        print("\nGravity experiment: final |q_r - q| (rad, max over joints) after the step")
        print(f"{'robot':7s} {'R':>7s} {'feedforward':>12s} {'affine':>12s} {'ignore':>12s}")
        rows = out["gravity"]
        for name in ("ur5-3", "ur5-6"):
            for Rv in (0.0, 1e-4, 1e-3):
                e = {r["gravity"]: r["final_error_rad"] for r in rows if r["robot"] == name and r["R"] == Rv}
                print(f"{name:7s} {Rv:7.0e} {e['feedforward']:12.2e} {e['affine']:12.2e} {e['ignore']:12.2e}")
    return _finish(out, args, argv)


def _finish(out, args, argv):
    out["provenance"] = provenance(argv)
    if args.csv:
        import pandas as pd

        frames = [pd.DataFrame(out[k]).assign(table=k) for k in ("limits", "engines") if k in out]
        if "paper_case" in out:
            frames.append(pd.DataFrame([{"robot": "two-link", "case": c, **v} for c, v in out["paper_case"].items()])
                          .assign(table="paper_case"))
        df = pd.concat(frames, ignore_index=True)
        for k, v in out["provenance"].items():
            df[k] = v
        df.to_csv(args.csv, index=False, float_format="%.6g")
    print(json.dumps(out))
    return out


if __name__ == "__main__":
    import sys

    main(sys.argv[1:])
