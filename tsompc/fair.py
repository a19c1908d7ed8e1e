"""A fair comparison of the MPC and the CTC: the same actuator, search boxes that do not bind.

    runs = run_fair(out, optimizers=("tso", "cmaes"), seeds=2)      # writes out/fair_study.csv
    row = run_one("tso", "mpc", "fod", 0)                           # one run, from its seed alone

The paper's comparison gives the MPC a torque bound of 500 N m and the CTC none, and boxes the
CTC's gains at 50 (a choice of this book: the paper gives no box), where its optima sit. Here both
controllers get the same actuator (:data:`FAIR_PROTOCOL`: ``u_max = ctc_u_max = 500`` N m on the
paper's simulator) and are searched on log10 scales over boxes wide enough that no optimum binds
(:data:`FAIR_BOXES`):

* CTC ``(kp1, kd1, kp2, kd2)``: ``log10 kp`` in ``[-1, 6]``, ``log10 kd`` in ``[-1, 4]``; the
  torque limit, not the box, bounds the loop's aggressiveness.
* MPC ``(Q1, Q2, R1, R2)`` with ``Q2 = 1``: the MPC's argmin does not change when ``Q`` and ``R``
  are scaled together (the chapter "The FoD landscape"), so one weight fixes the scale and the
  optimizer searches the three ratios, ``log10 Q1`` in ``[-8, 2]`` and ``log10 R1, log10 R2`` in
  ``[-14, 2]``. (Searching all four would leave a ray of equal designs along which a run can drift
  into a bound by chance.)

Every tuned design records where it ended in its box, in the coordinates the optimizer searched
(:func:`box_position`); a run *hits a bound* when a coordinate ends within :data:`BOUND_MARGIN`
(2 %) of the box's width of a bound, and a cell is *box-bound* when half its runs or more hit a
bound that is a choice of the box rather than a physical limit (:data:`PHYSICAL_BOUNDS`: the lower
ends of the MPC's weights, which stand for weight 0; :func:`box_bound_cells`).

Two objectives (:data:`OBJECTIVES`): ``"fod"``, Eq 9 as printed (:func:`tsompc.protocol.demerit`),
and ``"itae"``, the ITAE of Eq 10 summed over both joints over the whole 5 s step, a standard
objective without Eq 9's ``ts - tr`` term (which is negative for a response that jumps into the
settling band in one sample; :func:`negative_fod_designs`). Whatever the objective tuned, every row
reports the tuned design's Eq 9 FoD (``fod``), its ITAE (``itae``) and its effort on the step: peak
torque ``u_peak`` (N m) and ``u_l2 = int |u|^2 dt`` (N^2 m^2 s), both joints.

Run ``r`` of an optimizer, a controller and an objective has the seed
``SeedSequence(root_seed, spawn_key=(i, j, r, 3, k))`` (``i, j`` as in :func:`tsompc.study.run_seed`,
``k`` the objective's index), independent of every other study's. Runs are cut at the study's
equal budget of 1500 evaluations (:func:`tsompc.study.capped_best`).
"""

from __future__ import annotations

import json
import sys
import time
from pathlib import Path

import numpy as np
import pandas as pd

from . import __version__
from ._validation import positive_int
from .protocol import CTC_PARAMETERS, MPC_PARAMETERS, Protocol, closed_loop, config_id, demerit
from .metrics import error_indices
from .names import FAIR_OBJECTIVES
from .stats import inf_quantile
from .study import STUDY_CONTROLLERS, STUDY_OPTIMIZERS, _choice, recorded_run
from .trajectories import step

__all__ = ["FAIR_PROTOCOL", "FAIR_BOXES", "PHYSICAL_BOUNDS", "bounds_hit", "OBJECTIVES", "BOUND_MARGIN", "FAIR_FILE", "FAIR_COLUMNS", "fair_seed",
           "designs", "objective", "evaluate", "run_one", "run_fair", "box_position", "box_bound_cells",
           "negative_fod_designs", "load_fair", "summary", "controller_effect", "run_budget"]

#: The paper's simulator and protocol with the CTC given the MPC's actuator: |u| <= 500 N m per joint.
FAIR_PROTOCOL = Protocol(ctc_u_max=500.0)
#: Search boxes in the coordinates the optimizer searches (log10 of each searched parameter).
FAIR_BOXES = {
    "ctc": {"names": ("kp1", "kd1", "kp2", "kd2"), "lower": (-1.0, -1.0, -1.0, -1.0), "upper": (6.0, 4.0, 6.0, 4.0)},
    "mpc": {"names": ("Q1", "R1", "R2"), "lower": (-8.0, -14.0, -14.0), "upper": (2.0, 2.0, 2.0)},
}
#: Bounds that stand for a physical limit rather than a choice: the lower ends of the MPC's weights
#: stand for weight 0 (a weight of Eq 4 cannot be negative): no weight on the torque (R1, R2 -> 0, the
#: torque limit alone bounding it) or on the joint rates (Q1 -> 0, only the angles weighted). The
#: objectives do not change as these weights go further down (the chapter "A fair comparison" sweeps
#: them), so a run that ends there has found the weight-0 limit, not a corner of a chosen box.
PHYSICAL_BOUNDS = {("mpc", "Q1", "lower"): "Q1 -> 0: joint rates not weighted",
                   ("mpc", "R1", "lower"): "R1 -> 0: torque not weighted",
                   ("mpc", "R2", "lower"): "R2 -> 0: torque not weighted"}
#: The objectives a fair run can minimise.
OBJECTIVES = FAIR_OBJECTIVES
#: A coordinate within this fraction of its box's width of a bound "hits" the bound.
BOUND_MARGIN = 0.02
#: File of the committed fair study (in ``book/data``) and its provenance.
FAIR_FILE = "fair_study.csv"
FAIR_PROVENANCE = "fair_study_provenance.json"
#: Columns of a row of the fair study.
FAIR_COLUMNS = ("optimizer", "controller", "objective", "replicate", "seed", "budget", "value", "success",
                "nfev", "fod", "itae", "u_peak", "u_l2", *CTC_PARAMETERS, *MPC_PARAMETERS,
                "y1", "y2", "y3", "y4", "pos1", "pos2", "pos3", "pos4", "bound_hit", "bound_params",
                "value_full", "nfev_full", "config_id", "tsompc_version")
_KEY = ["optimizer", "controller", "objective", "replicate"]
_FAIR_KEY = 3


def fair_seed(root_seed: int, optimizer: str, controller: str, objective: str, replicate: int) -> int:
    """The integer seed of one fair run: ``SeedSequence(root_seed, spawn_key=(i, j, r, 3, k))``."""
    root = positive_int("root_seed", root_seed, minimum=0)
    i = STUDY_OPTIMIZERS.index(_choice("optimizer", optimizer, STUDY_OPTIMIZERS))
    j = STUDY_CONTROLLERS.index(_choice("controller", controller, STUDY_CONTROLLERS))
    k = OBJECTIVES.index(_choice("objective", objective, OBJECTIVES))
    r = positive_int("replicate", replicate, minimum=0)
    from .runner import unit_seed

    return unit_seed(root, (i, j, r, _FAIR_KEY, k))


def run_budget(protocol: Protocol, n_agents=None, n_iter=None, budget=None) -> tuple[int, int, int]:
    """``(n_agents, n_iter, budget)`` of a run: the protocol's 30 agents and 50 iterations unless given,
    the budget ``n_agents * n_iter`` unless given; ValueError naming the argument and its range."""
    n_agents = protocol.n_agents if n_agents is None else positive_int("n_agents", n_agents, minimum=2)
    n_iter = protocol.n_iter if n_iter is None else positive_int("n_iter", n_iter)
    budget = n_agents * n_iter if budget is None else positive_int("budget", budget)
    if budget > n_agents * n_iter:
        raise ValueError(f"budget must be an integer in [1, n_agents * n_iter = {n_agents * n_iter}]; got {budget}")
    return n_agents, n_iter, budget


def _box(controller: str) -> tuple[np.ndarray, np.ndarray]:
    b = FAIR_BOXES[_choice("controller", controller, STUDY_CONTROLLERS)]
    return np.array(b["lower"]), np.array(b["upper"])


def designs(controller: str, Y) -> np.ndarray:
    """The physical designs (m, 4) for the optimizer's points ``Y`` (m, d) in the log10 box.

    CTC: ``(kp1, kd1, kp2, kd2) = 10**Y``. MPC: ``(Q1, Q2, R1, R2) = (10**y1, 1, 10**y2, 10**y3)``.
    """
    lb, ub = _box(controller)
    Y = np.asarray(Y, dtype=float)
    if Y.ndim != 2 or Y.shape[1] != lb.size:
        raise ValueError(f"Y must have shape (m, {lb.size}) for the {controller}; got {Y.shape}")
    X = 10.0 ** np.clip(Y, lb, ub)
    if controller == "ctc":
        return X
    return np.column_stack([X[:, 0], np.ones(len(X)), X[:, 1], X[:, 2]])


def _step(controller: str, X, protocol: Protocol):
    X = np.atleast_2d(np.asarray(X, dtype=float))
    ctrl = protocol.controller(_choice("controller", controller, STUDY_CONTROLLERS), X)
    return closed_loop(ctrl, protocol.plant(), step(), protocol.duration)


def _itae(resp, protocol: Protocol) -> np.ndarray:
    alive = ~np.asarray(resp.stopped)
    itae = np.full(alive.size, np.inf)
    if alive.any():
        itae[alive] = error_indices(resp.t, resp.error[alive], axis=1, joint_axis=2, combine="sum",
                                    rule=protocol.index_rule).itae
    return itae


def evaluate(controller: str, X, protocol: Protocol = FAIR_PROTOCOL) -> pd.DataFrame:
    """Eq 9's FoD, the ITAE and the step's effort of physical designs ``X`` (m, 4) on the unit step.

    Columns ``fod``, ``itae`` (both inf for a diverged loop; ``fod`` inf also for one that never
    settles), ``u_peak`` (max |u| over both joints, N m), ``u_l2`` (``int |u|^2 dt``, both joints).
    """
    resp = _step(controller, X, protocol)
    alive = ~np.asarray(resp.stopped)
    u = np.nan_to_num(np.asarray(resp.u, dtype=float), nan=np.inf)
    u_peak = np.abs(u).max(axis=(1, 2))
    u_l2 = (u * u).sum(axis=(1, 2)) * protocol.Ts           # torque held over each sample
    u_peak[~alive], u_l2[~alive] = np.inf, np.inf
    return pd.DataFrame({"fod": demerit(resp, protocol), "itae": _itae(resp, protocol), "u_peak": u_peak,
                         "u_l2": u_l2})


def objective(controller: str, name: str, protocol: Protocol = FAIR_PROTOCOL):
    """The population-vectorised objective ``f(Y (m, d)) -> (m,)`` an optimizer minimises: the one
    column of :func:`evaluate` it needs, computed alone (the tuning loop's hot path)."""
    measure = {"fod": demerit, "itae": _itae}[_choice("objective", name, OBJECTIVES)]

    def f(Y):
        return measure(_step(controller, designs(controller, Y), protocol), protocol)

    return f


def box_position(controller: str, y) -> np.ndarray:
    """Where searched points ``y`` (m, d) sit in their box: 0 at the lower bound, 1 at the upper."""
    lb, ub = _box(controller)
    return (np.atleast_2d(np.asarray(y, dtype=float)) - lb) / (ub - lb)


def _bounds_hit(controller: str, y) -> list[str]:
    return [n for n, _ in bounds_hit(controller, box_position(controller, y))[0]]


def run_one(optimizer: str, controller: str, objective_name: str, replicate: int, *,
            protocol: Protocol = FAIR_PROTOCOL, n_agents: int | None = None, n_iter: int | None = None,
            budget: int | None = None, root_seed: int | None = None) -> dict:
    """One fair tuning run from its own seed, cut at ``budget`` evaluations (default 1500).

    ``n_agents`` and ``n_iter`` default to the protocol's 30 and 50. Returns one row of
    :data:`FAIR_COLUMNS`.
    """
    from .optim import make_optimizer

    _choice("optimizer", optimizer, STUDY_OPTIMIZERS)
    _choice("controller", controller, STUDY_CONTROLLERS)
    _choice("objective", objective_name, OBJECTIVES)
    n_agents, n_iter, budget = run_budget(protocol, n_agents, n_iter, budget)
    root = protocol.root_seed if root_seed is None else root_seed
    seed = fair_seed(root, optimizer, controller, objective_name, replicate)
    lb, ub = _box(controller)
    opt = make_optimizer(optimizer, lb, ub, n_agents=n_agents, n_iter=n_iter, seed=seed)
    res, Y, v, i, best = recorded_run(opt, objective(controller, objective_name, protocol), budget, optimizer)
    row = {"optimizer": optimizer, "controller": controller, "objective": objective_name, "replicate": int(replicate),
           "seed": seed, "budget": budget, "value": best, "success": bool(np.isfinite(best)),
           "nfev": int(min(budget, v.size)), "value_full": float(res.f), "nfev_full": int(res.n_evals),
           "config_id": config_id(protocol), "tsompc_version": __version__}
    names = list(CTC_PARAMETERS if controller == "ctc" else MPC_PARAMETERS)
    empty = {c: np.nan for c in (*CTC_PARAMETERS, *MPC_PARAMETERS, "y1", "y2", "y3", "y4",
                                 "pos1", "pos2", "pos3", "pos4", "fod", "itae", "u_peak", "u_l2")}
    row.update(empty)
    if i < 0:
        row.update({"bound_hit": False, "bound_params": ""})
        return row
    y = Y[i]
    x = designs(controller, y[None])[0]
    row.update(dict(zip(names, x.tolist())))
    row.update({f"y{k + 1}": float(val) for k, val in enumerate(y)})
    row.update({f"pos{k + 1}": float(val) for k, val in enumerate(box_position(controller, y)[0])})
    row.update(evaluate(controller, x[None], protocol).iloc[0].to_dict())
    hit = _bounds_hit(controller, y[None])
    row.update({"bound_hit": bool(hit), "bound_params": " ".join(hit)})
    return row


def bounds_hit(controller: str, positions) -> list[list[tuple[str, str]]]:
    """For each row of box ``positions`` (m, d), the ``(parameter, "lower" | "upper")`` ends it lies
    within :data:`BOUND_MARGIN` of."""
    names = FAIR_BOXES[_choice("controller", controller, STUDY_CONTROLLERS)]["names"]
    P = np.atleast_2d(np.asarray(positions, dtype=float))[:, :len(names)]
    return [[(n, "lower" if p <= BOUND_MARGIN else "upper") for n, p in zip(names, row)
             if p <= BOUND_MARGIN or p >= 1.0 - BOUND_MARGIN] for row in P]


def box_bound_cells(runs: pd.DataFrame) -> pd.DataFrame:
    """Per (objective, controller, optimizer) cell: runs, settled runs, runs that end at a bound of
    their box (from the stored positions), those at a bound of :data:`PHYSICAL_BOUNDS` only, and
    ``box_bound``: half the runs or more end at a bound that is not physical (then no winner may be
    named from the cell), with the ends hit and how often."""
    rows = []
    for (obj, c, o), g in runs.groupby(["objective", "controller", "optimizer"], sort=False):
        ok = g[g["success"]]
        hits = bounds_hit(c, ok[["pos1", "pos2", "pos3", "pos4"]].to_numpy(float)) if len(ok) else []
        chosen = [[h for h in row if (c, *h) not in PHYSICAL_BOUNDS] for row in hits]
        ends = pd.Series([f"{n} {side}" for row in hits for n, side in row], dtype=str).value_counts().to_dict()
        n_any, n_chosen = sum(bool(r) for r in hits), sum(bool(r) for r in chosen)
        rows.append({"objective": obj, "controller": c, "optimizer": o, "runs": len(g), "settled": len(ok),
                     "hit_a_bound": n_any, "hit_only_physical": n_any - n_chosen, "hit_a_chosen_bound": n_chosen,
                     "box_bound": bool(n_chosen >= len(g) / 2),
                     "bounds_hit": ", ".join(f"{k} {v}" for k, v in ends.items())})
    return pd.DataFrame(rows)


def negative_fod_designs(runs: pd.DataFrame) -> pd.DataFrame:
    """The tuned designs whose Eq 9 FoD is below 0: a response that settles before it rises."""
    return runs[np.isfinite(runs["fod"]) & (runs["fod"] < 0)]


def summary(runs: pd.DataFrame) -> pd.DataFrame:
    """Per (objective, controller, optimizer): runs, settled runs, and the medians of the objective
    tuned (``value``), of Eq 9's FoD, the ITAE, the peak torque and the energy of the tuned designs
    (inf counts as the worst value)."""
    rows = []
    for (k, c, o), g in runs.groupby(["objective", "controller", "optimizer"], sort=False):
        rows.append({"objective": k, "controller": c, "optimizer": o, "runs": len(g), "settled": int(g["success"].sum()),
                     **{f"median {col}": inf_quantile(g[col].fillna(np.inf).to_numpy(float), 0.5)
                        for col in ("value", "fod", "itae", "u_peak", "u_l2")}})
    return pd.DataFrame(rows)


def controller_effect(runs: pd.DataFrame, objective_name: str) -> tuple[pd.DataFrame, dict]:
    """:func:`tsompc.study.controller_effect` on the objective a cell tuned (``value``): per optimizer
    the probability that an MPC run beats a CTC run (A12), Mann-Whitney with Holm, and the counts."""
    from .study import controller_effect as effect

    g = runs[runs["objective"] == _choice("objective", objective_name, OBJECTIVES)]
    return effect(g.assign(fod=g["value"].fillna(np.inf)))


# ------------------------------------------------------------------------------------------
# the study: every cell, resumable, atomic# ------------------------------------------------------------------------------------------
# the study: every cell, resumable, atomic
# ------------------------------------------------------------------------------------------

def load_fair(path) -> pd.DataFrame:
    """A fair-study CSV with its dtypes (``bound_params`` as text, empty when none); ValueError naming
    the file if it is unreadable, lacks a column or has an incomplete (truncated) row."""
    from .runner import read_csv

    df = read_csv(path, FAIR_COLUMNS, complete=(*_KEY, "seed", "budget", "tsompc_version"), what="fair-study",
                  dtype={"bound_params": str}, keep_default_na=True)
    df["bound_params"] = df["bound_params"].fillna("")
    df["bound_hit"] = df["bound_hit"].astype(bool)
    df["success"] = df["success"].astype(bool)
    return df[list(FAIR_COLUMNS)]


def _order(name: str, runs: pd.DataFrame) -> pd.DataFrame:
    order = {k: i for i, k in enumerate(OBJECTIVES)}
    runs = runs.assign(_o=runs["objective"].map(order), _c=runs["controller"].map(STUDY_CONTROLLERS.index),
                       _p=runs["optimizer"].map(STUDY_OPTIMIZERS.index))
    return runs.sort_values(["_o", "_c", "_p", "replicate"]).drop(columns=["_o", "_c", "_p"])[list(FAIR_COLUMNS)]


def fair_store(out):
    """The :class:`~tsompc.runner.Store` of a fair study in ``out`` (``fair_study.csv``, its journal)."""
    from .runner import Store

    return Store(out, tables={"runs": FAIR_FILE}, columns={"runs": FAIR_COLUMNS}, key=tuple(_KEY),
                 read=lambda name, path: load_fair(path), order=_order, provenance=FAIR_PROVENANCE)


def _fair_tables(row: dict) -> dict:
    return {"runs": pd.DataFrame([row], columns=list(FAIR_COLUMNS))}


def run_fair(out, *, optimizers=STUDY_OPTIMIZERS, controllers=STUDY_CONTROLLERS, objectives=OBJECTIVES,
             seeds: int = 30, protocol: Protocol = FAIR_PROTOCOL, n_agents: int | None = None,
             n_iter: int | None = None, budget: int | None = None, jobs: int = 1, progress: bool = False,
             argv=None, backend: str = "loky", scheduler: str | None = None) -> pd.DataFrame:
    """Run (or finish) the fair study into ``out``: every missing run of the design, in parallel.

    Resumable and safe under concurrent writers (:mod:`tsompc.runner`): runs already stored in
    ``out`` are kept and not recomputed; every finished run is recorded at once and merged into
    ``out/fair_study.csv``, so an interrupted study loses at most the runs under way.
    ``out/fair_study_provenance.json`` records the protocol, boxes, seed rule, versions and platform,
    with one session per invocation.  ``jobs`` (-1 all cores), ``backend`` (loky, threading, dask)
    and ``scheduler`` (a dask scheduler address) choose the engine.
    """
    import functools

    from .runner import check_engine, installed_distributions, run_units
    from .study import _distinct, _session

    optimizers = _distinct("optimizers", optimizers, STUDY_OPTIMIZERS)
    controllers = _distinct("controllers", controllers, STUDY_CONTROLLERS)
    objectives = _distinct("objectives", objectives, OBJECTIVES)
    seeds = positive_int("seeds", seeds)
    jobs = check_engine(backend, jobs, scheduler)
    n_agents, n_iter, budget = run_budget(protocol, n_agents, n_iter, budget)
    store = fair_store(out)
    previous = store.read_provenance()
    setting = json.loads(json.dumps({"config_id": config_id(protocol), "n_agents": n_agents, "n_iter": n_iter,
                                     "budget": budget, "boxes": FAIR_BOXES}))
    if previous and {k: previous.get(k) for k in setting} != setting:
        raise ValueError(f"{store.out} holds a fair study of another setting ({ {k: previous.get(k) for k in setting} }); "
                         "use another --out")

    def describe(previous, frames):
        return {**setting, "tsompc_version": __version__, "protocol": protocol.to_dict(),
                "root_seed": protocol.root_seed, "objectives": list(OBJECTIVES),
                "seed_rule": "SeedSequence(root_seed, spawn_key=(index in STUDY_OPTIMIZERS, index in "
                             "STUDY_CONTROLLERS, replicate, 3, index in OBJECTIVES)).generate_state(1, uint32)[0]",
                "bound_rule": f"a run hits a bound when a searched coordinate ends within {BOUND_MARGIN:.0%} of "
                              "its box's width of a bound; a cell is box-bound when half its runs or more do",
                "versions": installed_distributions(), "files": [FAIR_FILE]}

    keys = [(o, c, k, r) for k in objectives for c in controllers for o in optimizers for r in range(seeds)]
    fn = functools.partial(run_one, protocol=protocol, n_agents=n_agents, n_iter=n_iter, budget=budget)
    frames = run_units(store, fn, keys, split=_fair_tables, describe=describe, session=_session(argv), jobs=jobs,
                       backend=backend, scheduler=scheduler, progress=progress, desc="fair study")
    return frames["runs"]
