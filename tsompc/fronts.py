"""Trade-offs, not one number: Pareto fronts of the MPC and the CTC at equal torque limits.

    front = run_front("mpc", seed=0)                 # NSGA-II (pymoo) over the fair box
    fronts = run_fronts(out, seeds=10, jobs=2)       # both families, writes out/fronts.csv

A better FoD may only mean a more aggressive controller. For each family, in the fair box and on
the fair protocol of :mod:`tsompc.fair` (both controllers limited to 500 N m), NSGA-II
(``pymoo.algorithms.moo.nsga2.NSGA2``) finds the designs that no other design beats in all four
of, every one minimised on the unit step of §4.1:

* ``fod`` -- Eq 9 as printed (:func:`tsompc.protocol.demerit`);
* ``u_peak`` -- the peak torque, max |u| over both joints (N m);
* ``u_l2`` -- the control energy ``int |u|^2 dt`` over both joints (N^2 m^2 s);
* ``c_min`` -- the smallest inertia scale ``c`` of the plant (both masses scaled by ``c``, the
  controller's model nominal; the chapter "Robustness maps" shows that a mass and a length error
  act through ``c = (1 + e_m)(1 + e_l)^2`` alone) at which the step still settles, found by
  bisection on ``[C_LOW, 1]`` to :data:`C_TOL` (``C_LOW`` when it settles there, so a design that
  tolerates any lighter plant reads ``C_LOW``).

A design whose nominal step does not settle is infeasible (pymoo's constraint ``G > 0``).
:func:`hypervolumes` compares the fronts seed by seed on a common normalisation, :func:`effort_at`
reads off the least effort at which each family reaches a given FoD.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pandas as pd

from . import __version__
from ._validation import positive_int
from .protocol import CTC_PARAMETERS, MPC_PARAMETERS, closed_loop, config_id, demerit
from .fair import FAIR_BOXES, FAIR_PROTOCOL, designs, evaluate
from .study import STUDY_CONTROLLERS, _choice
from .trajectories import step

__all__ = ["OBJECTIVES", "C_LOW", "C_TOL", "FRONTS_FILE", "FRONT_COLUMNS", "HV_REFERENCE", "front_seed",
           "settles_at", "c_min", "front_objectives", "run_front", "run_fronts", "load_fronts", "hypervolumes",
           "effort_at"]

#: The four objectives of a front, all minimised.
OBJECTIVES = ("fod", "u_peak", "u_l2", "c_min")
#: Lower end and tolerance of the bisection for ``c_min``.
C_LOW, C_TOL = 0.05, 0.01
FRONTS_FILE = "fronts.csv"
FRONTS_PROVENANCE = "fronts_provenance.json"
#: Reference point of the hypervolume, after normalising each objective by it (fod 1, 500 N m,
#: 2e4 N^2 m^2 s, c = 1): a design worse than the paper's trial-and-error MPC in any objective adds nothing.
HV_REFERENCE = {"fod": 1.0, "u_peak": 500.0, "u_l2": 2.0e4, "c_min": 1.0}
FRONT_COLUMNS = ("controller", "seed", "point", *OBJECTIVES, *CTC_PARAMETERS, *MPC_PARAMETERS,
                 "y1", "y2", "y3", "y4", "pop_size", "n_gen", "n_evals", "config_id", "tsompc_version")
_FRONT_KEY = 4


def front_seed(root_seed: int, controller: str, seed: int) -> int:
    """NSGA-II's seed for one front: ``SeedSequence(root_seed, spawn_key=(4, j, seed))``."""
    root = positive_int("root_seed", root_seed, minimum=0)
    j = STUDY_CONTROLLERS.index(_choice("controller", controller, STUDY_CONTROLLERS))
    s = positive_int("seed", seed, minimum=0)
    from .runner import unit_seed

    return unit_seed(root, (_FRONT_KEY, j, s))


def settles_at(controller: str, X, c, protocol=FAIR_PROTOCOL) -> np.ndarray:
    """Whether each design of ``X`` (m, 4) settles on the step when the plant's masses are scaled by
    ``c`` (one scale per design), the controller keeping the nominal model."""
    from .arm import TwoLinkArm

    X = np.atleast_2d(np.asarray(X, dtype=float))
    c = np.broadcast_to(np.asarray(c, dtype=float), (len(X),))
    if not np.all(np.isfinite(c) & (c > 0)):
        raise ValueError(f"c must be finite numbers > 0; got {c.tolist()}")
    arms = [TwoLinkArm().perturbed(mass_error=float(ci) - 1.0) for ci in c]
    ctrl = protocol.controller(controller, X)
    resp = closed_loop(ctrl, protocol.plant(arms), step(), protocol.duration)
    return np.isfinite(demerit(resp, protocol))


def c_min(controller: str, X, protocol=FAIR_PROTOCOL, low: float = C_LOW, tol: float = C_TOL) -> np.ndarray:
    """The smallest inertia scale at which each design still settles (bisection on ``[low, 1]``).

    inf for a design that does not settle on the nominal plant (``c = 1``); ``low`` for one that
    settles at ``low``. Assumes one boundary: the step settles for every ``c`` above it.
    """
    X = np.atleast_2d(np.asarray(X, dtype=float))
    out = np.full(len(X), np.inf)
    ok = settles_at(controller, X, 1.0, protocol)
    at_low = np.zeros(len(X), bool)
    if ok.any():
        at_low[ok] = settles_at(controller, X[ok], low, protocol)
    out[at_low] = low
    todo = ok & ~at_low
    lo, hi = np.full(len(X), low), np.ones(len(X))
    while todo.any() and np.max(hi[todo] - lo[todo]) > tol:
        mid = 0.5 * (lo + hi)
        s = settles_at(controller, X[todo], mid[todo], protocol)
        idx = np.flatnonzero(todo)
        hi[idx[s]] = mid[idx[s]]
        lo[idx[~s]] = mid[idx[~s]]
    out[todo] = hi[todo]
    return out


def front_objectives(controller: str, Y, protocol=FAIR_PROTOCOL) -> pd.DataFrame:
    """The four objectives (and the Eq 9 FoD's feasibility) of searched points ``Y`` (m, d)."""
    X = designs(controller, Y)
    ev = evaluate(controller, X, protocol)
    ev["c_min"] = c_min(controller, X, protocol)
    return ev[list(OBJECTIVES)]


def run_front(controller: str, seed: int, *, pop_size: int = 40, n_gen: int = 40, protocol=FAIR_PROTOCOL) -> pd.DataFrame:
    """One NSGA-II run for ``controller`` from its seed; returns its non-dominated designs."""
    from pymoo.algorithms.moo.nsga2 import NSGA2
    from pymoo.core.problem import Problem
    from pymoo.optimize import minimize

    _choice("controller", controller, STUDY_CONTROLLERS)
    pop_size = positive_int("pop_size", pop_size, minimum=4)
    n_gen = positive_int("n_gen", n_gen)
    box = FAIR_BOXES[controller]
    lb, ub = np.array(box["lower"]), np.array(box["upper"])
    counter = {"n": 0}

    class Front(Problem):
        def __init__(self):
            super().__init__(n_var=lb.size, n_obj=len(OBJECTIVES), n_ieq_constr=1, xl=lb, xu=ub)

        def _evaluate(self, Y, out, *args, **kwargs):
            F = front_objectives(controller, Y, protocol).to_numpy(float)
            counter["n"] += len(Y)
            bad = ~np.all(np.isfinite(F), axis=1)
            F[bad] = 1e9                               # infeasible: the constraint below rules them out
            out["F"] = F
            out["G"] = np.where(bad, 1.0, -1.0)[:, None]

    res = minimize(Front(), NSGA2(pop_size=pop_size), ("n_gen", n_gen),
                   seed=front_seed(protocol.root_seed, controller, seed), verbose=False)
    Y = np.atleast_2d(res.X) if res.X is not None else np.empty((0, lb.size))
    rows = []
    names = list(CTC_PARAMETERS if controller == "ctc" else MPC_PARAMETERS)
    # the objectives NSGA-II already computed for its final front (feasible points only: G < 0)
    feasible = np.atleast_2d(res.G)[:, 0] < 0 if len(Y) else np.zeros(0, bool)
    Y = Y[feasible]
    F = pd.DataFrame(np.atleast_2d(res.F)[feasible] if len(Y) else np.empty((0, len(OBJECTIVES))),
                     columns=list(OBJECTIVES))
    X = designs(controller, Y) if len(Y) else np.empty((0, 4))
    for k in range(len(Y)):
        row = {"controller": controller, "seed": int(seed), "point": k, **F.iloc[k].to_dict(),
               **{c: np.nan for c in (*CTC_PARAMETERS, *MPC_PARAMETERS, "y1", "y2", "y3", "y4")},
               **dict(zip(names, X[k].tolist())), **{f"y{i + 1}": float(v) for i, v in enumerate(Y[k])},
               "pop_size": pop_size, "n_gen": n_gen, "n_evals": counter["n"], "config_id": config_id(protocol),
               "tsompc_version": __version__}
        rows.append(row)
    return pd.DataFrame(rows, columns=list(FRONT_COLUMNS))


def load_fronts(path) -> pd.DataFrame:
    """A fronts CSV; ValueError naming the file if it is unreadable, lacks a column or has an incomplete row."""
    from .runner import read_csv

    return read_csv(path, FRONT_COLUMNS, complete=("controller", "seed", "point", "pop_size", "n_gen"),
                    what="fronts")[list(FRONT_COLUMNS)]


def fronts_store(out):
    """The :class:`~tsompc.runner.Store` of the fronts in ``out`` (``fronts.csv``, its journal)."""
    from .runner import Store

    return Store(out, tables={"fronts": FRONTS_FILE}, columns={"fronts": FRONT_COLUMNS}, key=("controller", "seed"),
                 read=lambda name, path: load_fronts(path),
                 order=lambda name, df: df.sort_values(["controller", "seed", "point"]), provenance=FRONTS_PROVENANCE)


def _front_tables(front: pd.DataFrame) -> dict:
    return {"fronts": front}


def run_fronts(out, *, controllers=STUDY_CONTROLLERS, seeds: int = 10, pop_size: int = 40, n_gen: int = 40,
               jobs: int = 1, protocol=FAIR_PROTOCOL, argv=None, backend: str = "loky",
               scheduler: str | None = None) -> pd.DataFrame:
    """Every missing front (controller, seed) into ``out/fronts.csv``; resumable, safe under concurrent
    writers (:mod:`tsompc.runner`: one record per finished front, merged into the CSV)."""
    import functools

    from .runner import check_engine, installed_distributions, run_units
    from .study import _distinct, _session

    controllers = _distinct("controllers", controllers, STUDY_CONTROLLERS)
    seeds = positive_int("seeds", seeds)
    pop_size = positive_int("pop_size", pop_size, minimum=4)
    n_gen = positive_int("n_gen", n_gen)
    jobs = check_engine(backend, jobs, scheduler)
    store = fronts_store(out)
    done = store.merge()["fronts"]
    if len(done) and (set(done["pop_size"]) != {pop_size} or set(done["n_gen"]) != {n_gen}):
        raise ValueError(f"{store.out / FRONTS_FILE} holds fronts of another pop_size/n_gen; use another --out")

    def describe(previous, frames):
        return {"tsompc_version": __version__, "config_id": config_id(protocol), "protocol": protocol.to_dict(),
                "boxes": FAIR_BOXES, "objectives": list(OBJECTIVES), "c_bisection": [C_LOW, C_TOL],
                "algorithm": "pymoo NSGA2(pop_size), termination ('n_gen', n_gen), constraint: nominal step settles",
                "pop_size": pop_size, "n_gen": n_gen,
                "seed_rule": "SeedSequence(root_seed, spawn_key=(4, index in STUDY_CONTROLLERS, seed))"
                             ".generate_state(1, uint32)[0]",
                "versions": installed_distributions(), "files": [FRONTS_FILE]}

    keys = [(c, s) for c in controllers for s in range(seeds)]
    fn = functools.partial(run_front, pop_size=pop_size, n_gen=n_gen, protocol=protocol)
    frames = run_units(store, fn, keys, split=_front_tables, describe=describe, session=_session(argv), jobs=jobs,
                       backend=backend, scheduler=scheduler, desc="fronts")
    return frames["fronts"]


def hypervolumes(fronts: pd.DataFrame) -> pd.DataFrame:
    """The hypervolume of every (controller, seed) front, objectives divided by :data:`HV_REFERENCE`,
    reference point (1, 1, 1, 1) (pymoo's ``HV``)."""
    from pymoo.indicators.hv import HV

    ref = np.array([HV_REFERENCE[k] for k in OBJECTIVES])
    hv = HV(ref_point=np.ones(len(OBJECTIVES)))
    rows = []
    for (c, s), g in fronts.groupby(["controller", "seed"]):
        F = g[list(OBJECTIVES)].to_numpy(float) / ref
        F = F[np.all(F < 1.0, axis=1)]
        rows.append({"controller": c, "seed": int(s), "points": len(g), "hypervolume": float(hv(F)) if len(F) else 0.0})
    return pd.DataFrame(rows)


def effort_at(fronts: pd.DataFrame, fod_levels) -> pd.DataFrame:
    """The least peak torque and energy, and the smallest c_min, at which each family's pooled front
    reaches ``fod <= level``, for every level (NaN where no point reaches it)."""
    rows = []
    for c, g in fronts.groupby("controller"):
        for level in fod_levels:
            ok = g[g["fod"] <= level]
            rows.append({"controller": c, "fod_at_most": float(level), "points": len(ok),
                         "u_peak": ok["u_peak"].min() if len(ok) else np.nan,
                         "u_l2": ok["u_l2"].min() if len(ok) else np.nan,
                         "c_min": ok["c_min"].min() if len(ok) else np.nan})
    return pd.DataFrame(rows)
