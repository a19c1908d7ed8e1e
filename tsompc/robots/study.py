"""The fair comparison on real manipulators: TSO-tuned LPV-MPC against CTC, robot by robot.

    row, payload = run_one("ur5-3", "tso", "mpc", 0)          # one tuning run, from its seed alone
    runs = run_robots(out, seeds=10, jobs=2)                   # writes out/robots.csv, robots_payload.csv
    front = run_robot_front("ur5-6", "ctc", 0)                 # NSGA-II: FoD against peak torque and effort
    fronts = run_robot_fronts(out, seeds=3, jobs=2)            # writes out/robots_fronts.csv
    sweep = run_rate_sweep(out, jobs=2)                        # the MPC with rate limits: robots_rate.csv

The protocol of :mod:`tsompc.fair` carried to an n-joint robot (:data:`ROBOT_NAMES`, the committed study's;
any of :data:`~tsompc.names.ALL_ROBOT_NAMES` by name: the UR5s with the safe step and plausible inertias,
the Panda):

* **The same actuator.** Both controllers are bounded by the robot's own per-joint effort limits
  (``robot.u_max``: 500 N m on the paper's arm, 150/150/150/28/28/28 N m on the UR5).
* **The same task and measure.** The paper's step, every joint +1 rad from the robot's start pose
  (:func:`~tsompc.robots.robot_step`), for :data:`DURATION` s; Eq 9's FoD as printed with the
  conventions of the fair study (:data:`tsompc.fair.FAIR_PROTOCOL`: 2 % band, rise to 90 %, the
  settling time of the last sample outside the band, links summed), on the motion from the start.
* **An accurate plant.** :class:`~tsompc.robots.RobotPlant` (Dormand-Prince under a zero-order hold
  at ``Ts = 0.01`` s), not the paper's forward-Euler simulator: what is asked here is whether the
  verdict holds on a robot, not on the paper's artefact. The MPC predicts with the exact ZOH of the
  LPV model and gravity feed-forward (:class:`~tsompc.robots.RobotMPC`, ``Hp = 10``); the CTC has
  gravity compensation (:class:`~tsompc.robots.RobotCTC`).
* **Boxes that do not bind**, the fair study's per joint, in log10 (:func:`robot_box`): the MPC
  searches the paper's structure, one rate weight ``Qd`` shared by the joints (the angle weight is 1,
  fixing the scale the argmin does not see) and one input weight ``R_j`` per joint, ``1 + n`` numbers;
  the CTC one ``kp_j, kd_j`` pair per joint, ``2 n`` numbers. Every design records where it ended in
  its box; the lower ends of the MPC's weights stand for weight 0 (:data:`PHYSICAL_BOUNDS`).
* **The robot's limits.** A design whose step takes a joint beyond its position or velocity limits
  is rejected (FoD inf, :func:`within_limits`): neither controller enforces the velocity limits
  (3.15-3.2 rad/s on the UR5), a real drive would stop the arm, and unbounded, the MPC tuned with
  the torque alone in its box moves the UR5 at over three times them.
* **One graded objective.** The optimizers minimise Eq 9's FoD where it is defined, and
  :data:`PENALTY` plus a grade of how far a design is from settling within the limits where it is not
  (:func:`penalised`), so that an infeasible first population can be ranked; a run whose best design
  is not feasible is not a success and records no design.
* **Equal budgets.** Every optimizer gets the paper's 30 agents x 50 iterations = 1500 evaluations,
  cut by :func:`tsompc.study.capped_best` as in the fair study.

Every tuned design is then measured beyond its objective: ITAE, peak torque as a fraction of each
joint's limit (``u_ratio``, 1 = a joint saturates), energy ``int |u|^2 dt``, peak rate as a fraction
of the joint's velocity limit (``qd_ratio``, which neither controller enforces), the Fourier
trajectory of Eq 12 scaled to the robot (:func:`~tsompc.robots.robot_fourier`; RMS and largest error
after :data:`TRANSIENT` s) and, as the robot's robustness test, a payload at the tool from 0 to the
rated one (:data:`PAYLOAD_FRACTIONS`) with the controller's model kept nominal (``robots_payload.csv``).

**Limit-aware CTC** (issue 22): the ``ctc`` variant ``limited`` (:class:`~tsompc.robots.ctc.LimitedCTC`) is the
scaling CTC tracking Ruckig's reference within 0.97 of the velocity limits and within the acceleration and
jerk limits (:mod:`tsompc.robots.reference`); on the robots named in :data:`~tsompc.names.ALL_ROBOT_NAMES`
beyond :data:`ROBOT_NAMES` the step is :func:`~tsompc.robots.tasks.safe_step` (every link 0.05 m above the
mount; a joint stepping -1 rad is measured as a +1 rad step, mirrored) and the Fourier trajectory
:func:`~tsompc.robots.tasks.safe_fourier`'s. :func:`inertia_shift` reads how the verdict moves between the
UR5's two inertia sets.

Eq 6 bounds the torques only. :func:`run_rate_sweep` asks what the MPC gains by knowing the velocity
limits: the CVXPY MPC with the limits as (softened) state constraints in its QP
(:func:`rate_mpc`), swept over its one rate weight ``Qd`` (:data:`RATE_QD`, 15 designs, ``R = 1e-8``
on every joint) on the robots that have velocity limits, measured as the tuned designs are
(``robots_rate.csv``). At about 4 s per step in CVXPY it is a sweep of 15 designs, not a tuning of
1500: a budget 100 times smaller than the one each tuned controller had.

Run ``r`` of an optimizer, a controller and a robot has the seed
``SeedSequence(root_seed, spawn_key=(i, j, r, 5, k))`` (``i, j`` the indices in
:data:`~tsompc.names.STUDY_OPTIMIZERS` and :data:`~tsompc.names.STUDY_CONTROLLERS`, ``k`` in
:data:`~tsompc.names.ALL_ROBOT_NAMES`, which extends :data:`ROBOT_NAMES` keeping its indices); a front's
NSGA-II seed is ``spawn_key=(6, j, seed, k)``.
"""

from __future__ import annotations

import functools
import json

import numpy as np
import pandas as pd

from .. import __version__
from .._validation import nonnegative_scalar, positive_int
from ..fair import BOUND_MARGIN, FAIR_BOXES, FAIR_PROTOCOL, run_budget
from ..names import ALL_ROBOT_NAMES, ROBOT_NAMES, STUDY_CONTROLLERS, STUDY_OPTIMIZERS
from ..protocol import demerit, measure
from ..study import _choice

__all__ = ["ROBOT_NAMES", "ROBOT_OPTIMIZERS", "DURATION", "TS", "HORIZON", "QP_MAX_ITER", "PAYLOAD_FRACTIONS", "TRANSIENT",
           "TRACK_DURATION", "MAX_JOINTS", "PHYSICAL_BOUNDS", "ROBOTS_FILE", "PAYLOAD_FILE", "ARM_ROBOTS", "KNOWLEDGE", "ARMS_RULE", "arms_grade", "arms_verdict",
           "mechanism_share", "ARMS_FILE", "ARMS_PAYLOAD_FILE",
           "ARMS_PROVENANCE", "FRONTS_FILE",
           "ROBOT_COLUMNS", "ROBOT_VARIANTS", "best_variant_runs", "PAYLOAD_COLUMNS", "FRONT_COLUMNS", "FRONT_OBJECTIVES", "robot_seed", "front_seed",
           "robot_box", "parameter_names", "stop_bounds", "within_limits", "penalised", "PENALTY", "QD_STOP", "QD_STOP_UNLIMITED", "designs", "controller", "step_response", "evaluate", "objective",
           "track", "payload_scan", "run_one", "run_robots", "load_robots", "load_payload", "box_position",
           "bounds_hit", "run_robot_front", "run_robot_fronts", "load_robot_fronts", "model", "summary",
           "chosen_bounds", "controller_effect", "payload_summary", "front_objectives", "RATE_ROBOTS", "RATE_QD",
           "RATE_R", "RATE_MARGIN", "MPC_RATE_MARGIN", "mpc_rate_margin", "rate_prediction_excess", "RATE_FILE", "RATE_COLUMNS", "rate_mpc", "rate_point", "load_rate",
           "run_rate_sweep", "verdict_facts", "best_designs", "INERTIA_PAIRS", "inertia_shift"]

#: Default optimizers of the robot study: TSO and two baselines of :data:`~tsompc.names.STUDY_OPTIMIZERS`.
ROBOT_OPTIMIZERS = ("tso", "cmaes", "random")
#: Length of the tuned step in s; sampling period in s; the MPC's horizon.
DURATION, TS, HORIZON = 3.0, 0.01, 10
#: The QP iteration cap of both MPC variants (the torque-only MPC's default; a solve that needs more fails
#: and rejects its design, as a real-time controller would): the limit-aware engine's own default is
#: 10 (m + n Hp), 3500 on the Panda.
QP_MAX_ITER = 200
#: Payloads of the robustness scan, as fractions of the robot's rated payload.
PAYLOAD_FRACTIONS = (0.0, 0.25, 0.5, 0.75, 1.0)
#: Length of the Fourier tracking run (one period of Eq 12, 4 pi s) and the transient it skips, in s.
TRACK_DURATION, TRANSIENT = 4.0 * np.pi, 2.0
#: The widest robot of the study (columns of the CSV files exist for this many joints).
MAX_JOINTS = 7
#: The width of the tables committed before the Panda (six joints): their readers add the seventh joint's
#: columns as missing values (:func:`_widen`), so those files load with their vouched bytes unchanged.
_COMMITTED_JOINTS = 6
#: Divergence thresholds on the joint rates: this many times the largest velocity limit, or this many
#: rad/s on a robot without velocity limits (:func:`stop_bounds`).
QD_STOP, QD_STOP_UNLIMITED = 1.5, 300.0
#: The tuned objective of a design that does not settle within the limits starts here (:func:`penalised`).
PENALTY = 100.0
#: The measuring conventions of Eq 9 (those of the fair study).
METRICS = FAIR_PROTOCOL
ROBOTS_FILE, PAYLOAD_FILE, ROBOTS_PROVENANCE = "robots.csv", "robots_payload.csv", "robots_provenance.json"
#: Files of a study that names robots beyond :data:`ROBOT_NAMES` (the arms of issue 22: the safe task, the
#: plausible inertias, the Panda), a study of another setting (its boxes cover every robot), kept beside
#: the first one in the same directory.
ARMS_FILE, ARMS_PAYLOAD_FILE, ARMS_PROVENANCE = ("robots_arms.csv", "robots_arms_payload.csv",
                                                 "robots_arms_provenance.json")
_PROVENANCE_OF = {ROBOTS_FILE: ROBOTS_PROVENANCE, PAYLOAD_FILE: ROBOTS_PROVENANCE, ARMS_FILE: ARMS_PROVENANCE,
                  ARMS_PAYLOAD_FILE: ARMS_PROVENANCE}


def _provenance_of(path) -> str:
    from pathlib import Path

    return _PROVENANCE_OF.get(Path(path).name, ROBOTS_PROVENANCE)
FRONTS_FILE, FRONTS_PROVENANCE = "robots_fronts.csv", "robots_fronts_provenance.json"
#: The objectives of a robot's front, all minimised: Eq 9's FoD, the peak torque as a fraction of the
#: joints' limits, the energy of the step.
FRONT_OBJECTIVES = ("fod", "u_ratio", "u_l2")
_ROBOT_KEY, _FRONT_KEY = 5, 6
_PARAMS = ("Qd", *(f"R{j}" for j in range(1, MAX_JOINTS + 1)),
           *(f"k{x}{j}" for j in range(1, MAX_JOINTS + 1) for x in ("p", "d")))
_Y = tuple(f"y{i}" for i in range(1, 2 * MAX_JOINTS + 1))
_POS = tuple(f"pos{i}" for i in range(1, 2 * MAX_JOINTS + 1))
_MEASURES = ("fod", "itae", "u_peak", "u_ratio", "u_l2", "qd_ratio", "ts_max", "overshoot_max")
_TRACK = ("track_rms", "track_max", "track_u_ratio", "track_stopped")
#: Columns of ``robots.csv``: one tuning run per row.
ROBOT_COLUMNS = ("robot", "dof", "controller", "variant", "optimizer", "replicate", "seed", "budget", "value", "success",
                 "nfev", *_MEASURES, *_TRACK, *_PARAMS, *_Y, *_POS, "bound_hit", "bound_params", "value_full",
                 "nfev_full", "tsompc_version")
#: Columns of ``robots_payload.csv``: one tuned design at one payload per row.
PAYLOAD_COLUMNS = ("robot", "controller", "variant", "optimizer", "replicate", "fraction", "payload", "fod", "itae",
                   "u_ratio", "final_error", "settled", "stopped")
#: Columns of ``robots_fronts.csv``: one non-dominated design per row.
FRONT_COLUMNS = ("robot", "dof", "controller", "seed", "point", *FRONT_OBJECTIVES, *_PARAMS, *_Y, "pop_size",
                 "n_gen", "n_evals", "tsompc_version")
_KEY = ["robot", "controller", "variant", "optimizer", "replicate"]
#: The variants of the robot study: the CTC with per-joint clipping and with the direction-preserving
#: scaling of its feedback torque (:class:`~tsompc.robots.RobotCTC`'s ``saturation``), and ``limited``, the
#: scaling CTC tracking the rate-, acceleration- and jerk-limited reference of Ruckig
#: (:class:`~tsompc.robots.ctc.LimitedCTC`: the CTC that knows the velocity limits); the MPC as is.
ROBOT_VARIANTS = {"ctc": ("clip", "scale", "limited"), "mpc": ("hp10",)}
# The MPC that knows the robot's limits (part B of issue 22): the compiled engine with the velocity limits
# (mpc_rate_margin(robot) x qd_max, where the robot has them) and the position limits of the joints that cannot turn
# twice round (range below 4 pi: the Panda's, not the UR5's +-2 pi, which no task reaches) as softened state
# constraints of its QP (tsompc.robots.RobotMPC rate_limits / position_limits); appended last so that the
# seeds of the committed variants do not change.
ROBOT_VARIANTS["mpc"] += ("limits",)


#: The rate limits of the limit-aware MPC as a fraction of the velocity limits, where it differs from
#: :data:`RATE_MARGIN` (0.97, the margin of the CTC's Ruckig reference too): the margin covers the LPV model's
#: one-step error in the rates at the limit (:func:`rate_prediction_excess`, on the designs of
#: ``tests/test_robot_study.py``: below 2 % on the UR5s, 6.3 % on the Panda, whose light wrist joints change
#: their rates by up to 2.7 rad/s within one 10 ms sample on the tuned designs' steps (chapter 19), so that
#: the model frozen at the sample's start is off by the change of the Coriolis and inertia terms within it);
#: on the Panda 0.97 let 17 of 30 random designs
#: of the low-weight corner (log10 Qd in [-4, -1], R_j in [-14, -6]) exceed a limit, 0.93 none.
MPC_RATE_MARGIN = {"panda": 0.93}


def mpc_rate_margin(robot: str) -> float:
    """The fraction of the velocity limits that the limit-aware MPC's QP keeps the predicted rates within."""
    return MPC_RATE_MARGIN.get(_choice("robot", robot, ALL_ROBOT_NAMES), RATE_MARGIN)


def rate_prediction_excess(robot: str, X, near: float = 0.9, resp=None) -> float:
    """How far the plant's joint rates exceed the limit-aware MPC's one-step prediction where the prediction
    comes within ``near`` of a velocity limit, as a fraction of the limit (the largest over the step responses
    of the MPC designs ``X``): the error that the margin of the QP's rate rows must cover.  ``resp``: those
    step responses, if already simulated (:func:`step_response` of ``X`` with the variant ``limits``)."""
    from .mpc import robot_model_matrices

    rb = model(robot)
    n = rb.dof
    resp = step_response(robot, "mpc", X, variant="limits") if resp is None else resp
    x, u = np.asarray(resp.x, float), np.asarray(resp.u, float)
    keep = ~np.asarray(resp.stopped)
    x, u = x[keep], u[keep]
    Ad, Bd, w, _ = robot_model_matrices(rb, x[:, :-1])
    pred = np.einsum("pkab,pkb->pka", Ad, x[:, :-1]) + np.einsum("pkab,pkb->pka", Bd, u) + w
    qp, qa = np.abs(pred[:, :, n:]) / rb.qd_max, np.abs(x[:, 1:, n:]) / rb.qd_max
    close = qp >= near
    return float((qa - qp)[close].max()) if close.any() else 0.0


def _mpc_limits(robot: str, rb, variant) -> dict:
    """The state limits of the MPC variant ``variant`` on the robot ``rb`` (none for ``hp10``)."""
    if variant != "limits":
        return {}
    rates = mpc_rate_margin(robot) * rb.qd_max if np.all(np.isfinite(rb.qd_max)) else None
    finite = np.isfinite(rb.q_min) & np.isfinite(rb.q_max) & (rb.q_max - rb.q_min < 4 * np.pi * (1 - 1e-9))
    pos = (np.where(finite, rb.q_min, -np.inf), np.where(finite, rb.q_max, np.inf)) if finite.any() else None
    return {"rate_limits": rates, "position_limits": pos}


def _robot_variant(kind: str, variant) -> str:
    names = ROBOT_VARIANTS[_choice("controller", kind, STUDY_CONTROLLERS)]
    return names[0] if variant is None else _choice("variant", variant, names)


#: Bounds that stand for weight 0 (as in :data:`tsompc.fair.PHYSICAL_BOUNDS`): the MPC's rate and
#: input weights at their lower ends.
PHYSICAL_BOUNDS = {"mpc": {"Qd", *(f"R{j}" for j in range(1, MAX_JOINTS + 1))}, "ctc": set()}


@functools.lru_cache(maxsize=64)
def model(name: str, payload: float = 0.0):
    """The robot ``name`` of :data:`~tsompc.names.ALL_ROBOT_NAMES` with ``payload`` kg at its tool (built once, cached)."""
    from .model import robot_by_name

    return robot_by_name(_choice("robot", name, ALL_ROBOT_NAMES), float(payload))


def robot_seed(root_seed: int, robot: str, optimizer: str, controller: str, replicate: int, variant=None) -> int:
    """The integer seed of one tuning run: ``SeedSequence(root_seed, spawn_key=(i, j, r, 5, k))``, with the
    variant's index in :data:`ROBOT_VARIANTS` appended when it is not the first."""
    from ..runner import unit_seed

    root = positive_int("root_seed", root_seed, minimum=0)
    k = ALL_ROBOT_NAMES.index(_choice("robot", robot, ALL_ROBOT_NAMES))
    i = STUDY_OPTIMIZERS.index(_choice("optimizer", optimizer, STUDY_OPTIMIZERS))
    j = STUDY_CONTROLLERS.index(_choice("controller", controller, STUDY_CONTROLLERS))
    v = ROBOT_VARIANTS[controller].index(_robot_variant(controller, variant))
    return unit_seed(root, (i, j, positive_int("replicate", replicate, minimum=0), _ROBOT_KEY, k) + ((v,) if v else ()))


def front_seed(root_seed: int, robot: str, controller: str, seed: int) -> int:
    """NSGA-II's seed for one robot front: ``SeedSequence(root_seed, spawn_key=(6, j, seed, k))``."""
    from ..runner import unit_seed

    root = positive_int("root_seed", root_seed, minimum=0)
    k = ALL_ROBOT_NAMES.index(_choice("robot", robot, ALL_ROBOT_NAMES))
    j = STUDY_CONTROLLERS.index(_choice("controller", controller, STUDY_CONTROLLERS))
    return unit_seed(root, (_FRONT_KEY, j, positive_int("seed", seed, minimum=0), k))


def parameter_names(robot: str, controller: str) -> tuple[str, ...]:
    """The searched parameters: MPC ``Qd, R1..Rn``; CTC ``kp1, kd1, ..., kpn, kdn``."""
    n = model(robot).dof
    if _choice("controller", controller, STUDY_CONTROLLERS) == "mpc":
        return ("Qd", *(f"R{j}" for j in range(1, n + 1)))
    return tuple(f"k{x}{j}" for j in range(1, n + 1) for x in ("p", "d"))


def robot_box(robot: str, controller: str) -> dict:
    """The log10 search box of ``controller`` on ``robot``: the fair study's ranges per joint
    (:data:`tsompc.fair.FAIR_BOXES`: ``Qd`` as ``Q1``, every ``R_j`` as ``R1``, every ``kp_j, kd_j``
    as ``kp1, kd1``). Returns ``{"names", "lower", "upper"}``."""
    names = parameter_names(robot, controller)
    fair = FAIR_BOXES[controller]
    span = dict(zip(fair["names"], zip(fair["lower"], fair["upper"])))
    source = {"Qd": "Q1"} if controller == "mpc" else {}
    ranges = [span[source.get(p, "R1" if p.startswith("R") else p[:2] + "1")] for p in names]
    return {"names": names, "lower": tuple(float(lo) for lo, _ in ranges),
            "upper": tuple(float(hi) for _, hi in ranges)}


def _bounds(robot, controller):
    b = robot_box(robot, controller)
    return np.array(b["lower"]), np.array(b["upper"])


def designs(robot: str, controller: str, Y) -> np.ndarray:
    """The physical designs ``10**Y`` (m, d) of searched points ``Y`` (m, d), clipped to the box."""
    lb, ub = _bounds(robot, controller)
    Y = np.asarray(Y, dtype=float)
    if Y.ndim != 2 or Y.shape[1] != lb.size:
        raise ValueError(f"Y must have shape (m, {lb.size}) for the {controller} of {robot}; got {Y.shape}")
    return 10.0 ** np.clip(Y, lb, ub)


def controller(robot: str, kind: str, X, payload_model: float = 0.0, variant=None):
    """The controllers (one per row of the physical designs ``X``) on ``robot``'s nominal model, at its
    own torque limits: :class:`~tsompc.robots.RobotMPC` with ``Q = (1,..,1, Qd,..,Qd)``,
    ``R = (R1..Rn)``, or :class:`~tsompc.robots.RobotCTC` with ``kp_j, kd_j``."""
    from .ctc import RobotCTC
    from .mpc import RobotMPC

    rb = model(robot, payload_model)
    n = rb.dof
    X = np.atleast_2d(np.asarray(X, dtype=float))
    if X.shape[1] != len(parameter_names(robot, kind)):
        raise ValueError(f"X must have {len(parameter_names(robot, kind))} columns for the {kind} of {robot}; "
                         f"got {X.shape[1]}")
    if kind == "mpc":
        Q = np.hstack([np.ones((len(X), n)), np.repeat(X[:, :1], n, axis=1)])
        return RobotMPC(rb, Q, X[:, 1:], horizon=HORIZON, Ts=TS, on_failure="nan", max_iter=QP_MAX_ITER,
                        **_mpc_limits(robot, rb, _robot_variant(kind, variant)))
    variant = _robot_variant(kind, variant)
    if variant == "limited":
        from .ctc import LimitedCTC

        return LimitedCTC(rb, X[:, 0::2], X[:, 1::2], saturation="scale", Ts=TS)
    return RobotCTC(rb, X[:, 0::2], X[:, 1::2], saturation=variant)


def stop_bounds(robot: str) -> tuple[float, float]:
    """The divergence thresholds ``(q_bound, qd_bound)`` of the study's loops on ``robot``: 100 rad, and
    :data:`QD_STOP` times the largest velocity limit (:data:`QD_STOP_UNLIMITED` rad/s for a robot
    without velocity limits). A loop that passes them is stopped (a design that exceeds a velocity
    limit is rejected in any case, :func:`within_limits`); the thresholds only spare the plant the
    substeps of a runaway."""
    qd = model(robot).qd_max
    return 100.0, float(QD_STOP * qd.max()) if np.all(np.isfinite(qd)) else QD_STOP_UNLIMITED


def _run(robot: str, kind: str, X, reference, duration: float, payload: float = 0.0, variant=None):
    from ..closed_loop import simulate
    from .plant import RobotPlant

    ctrl = controller(robot, kind, X, variant=variant)
    plant = RobotPlant(model(robot, payload), Ts=TS)
    q_bound, qd_bound = stop_bounds(robot)
    if kind == "mpc":
        return ctrl.simulate(plant, reference, duration, q_bound=q_bound, qd_bound=qd_bound)
    return simulate(ctrl, plant, reference, duration, x0=model(robot).x0, q_bound=q_bound, qd_bound=qd_bound)


def step_response(robot: str, kind: str, X, payload: float = 0.0, variant=None):
    """The closed-loop step of :data:`DURATION` s of designs ``X`` (a :class:`~tsompc.closed_loop.Response`),
    on the plant with ``payload`` kg at the tool, the controller's model nominal."""
    from .tasks import robot_step

    payload = nonnegative_scalar("payload", payload)
    return _run(robot, kind, X, robot_step(model(robot)), DURATION, payload, variant)


def within_limits(resp, robot: str) -> np.ndarray:
    """Whether each loop of ``resp`` kept every joint within its position and velocity limits (P,);
    False for a loop that stopped."""
    rb = model(robot)
    n = rb.dof
    x = np.nan_to_num(np.asarray(resp.x, dtype=float), nan=np.inf)
    q, qd = x[:, :, :n], np.abs(x[:, :, n:])
    ok = np.all((q >= rb.q_min) & (q <= rb.q_max) & (qd <= rb.qd_max), axis=(1, 2))
    return ok & ~np.asarray(resp.stopped)


@functools.lru_cache(maxsize=64)
def _step_signs(robot: str) -> tuple:
    """The direction (+1 or -1) of each joint's step on ``robot`` (all +1 on the paper's step)."""
    from .tasks import robot_step

    rb = model(robot)
    return tuple(np.sign(robot_step(rb)(np.zeros(1))[0][0] - rb.q0).tolist())


def _measure(resp, robot: str):
    """Eq 9's step metrics of the motion from the start, each joint's motion taken in its step's direction
    (a joint stepping -1 rad is measured as one stepping +1 rad: the same response mirrored about the start)."""
    import dataclasses

    rb = model(robot)
    sign = np.array(_step_signs(robot))
    if np.all(sign > 0):
        return measure(resp, METRICS, 1.0, start=rb.q0)
    n = rb.dof
    x = np.array(resp.x, dtype=float, copy=True)
    x[:, :, :n] = rb.q0 + sign * (x[:, :, :n] - rb.q0)
    x[:, :, n:] *= sign
    r = np.array(resp.r, dtype=float, copy=True)
    r[:, :n] = rb.q0 + sign * (r[:, :n] - rb.q0)
    r[:, n:] *= sign
    return measure(dataclasses.replace(resp, x=x, r=r), METRICS, 1.0, start=rb.q0)


def _fod(resp, robot: str, metrics=None) -> np.ndarray:
    """Eq 9's FoD of the motion from the start; inf where a joint left its limits (a real drive stops)."""
    m = _measure(resp, robot) if metrics is None else metrics
    return np.where(within_limits(resp, robot), demerit(resp, METRICS, m), np.inf)


def _measures(resp, robot: str) -> pd.DataFrame:
    from ..metrics import error_indices

    rb = model(robot)
    m = _measure(resp, robot)
    alive = ~np.asarray(resp.stopped)
    u = np.nan_to_num(np.asarray(resp.u, dtype=float), nan=np.inf)
    peak = np.abs(u).max(axis=1)                                     # (P, n)
    qd = np.abs(np.nan_to_num(resp.x[:, :, rb.dof:], nan=np.inf)).max(axis=1)
    itae = np.full(alive.size, np.inf)
    if alive.any():
        itae[alive] = error_indices(resp.t, resp.error[alive], axis=1, joint_axis=2, combine="sum",
                                    rule=METRICS.index_rule).itae
    with np.errstate(invalid="ignore"):
        qd_ratio = (qd / rb.qd_max).max(axis=1) if np.all(np.isfinite(rb.qd_max)) else np.full(alive.size, np.nan)
    out = pd.DataFrame({"fod": _fod(resp, robot, m), "itae": itae, "u_peak": peak.max(axis=1),
                        "u_ratio": (peak / rb.u_max).max(axis=1), "u_l2": (u * u).sum(axis=(1, 2)) * TS,
                        "qd_ratio": qd_ratio, "ts_max": np.asarray(m.settling_time).max(axis=1),
                        "overshoot_max": np.asarray(m.overshoot).max(axis=1)})
    for col in ("u_peak", "u_ratio", "u_l2", "qd_ratio", "ts_max", "overshoot_max"):
        out.loc[~alive, col] = np.inf
    return out


def evaluate(robot: str, kind: str, X, payload: float = 0.0, variant=None) -> pd.DataFrame:
    """The step's measures of physical designs ``X`` (m, d): ``fod`` (Eq 9; inf for a design whose step
    leaves a joint's position or velocity limits, :func:`within_limits`), ``itae``, ``u_peak`` (N m),
    ``u_ratio`` (largest peak torque / limit over the joints), ``u_l2`` (N^2 m^2 s), ``qd_ratio``
    (largest peak rate / velocity limit; NaN for a robot without them), ``ts_max`` (s) and
    ``overshoot_max`` (% of the step) over the joints. inf for a loop that diverged or whose solver failed
    (``fod`` also for one that does not settle)."""
    return _measures(step_response(robot, kind, X, payload, variant), robot)


def penalised(resp, robot: str) -> np.ndarray:
    """The tuned objective of every loop of a step response (P,): Eq 9's FoD where it is finite (the
    step settles within the joints' limits), else :data:`PENALTY` plus how far the loop is from that:
    the largest rate over its velocity limit minus 1 (when above), the largest excursion beyond a
    position limit (rad), the summed final angle error (rad), and 1 for a loop that was stopped.

    The grade lets every optimizer climb out of an infeasible start (with inf alone, a population
    entirely infeasible cannot be ranked: on the UR5 a CTC is feasible in under 1 % of its box).
    """
    rb = model(robot)
    n = rb.dof
    fod = _fod(resp, robot)
    x = np.asarray(resp.x, dtype=float)
    q, qd = x[:, :, :n], np.abs(x[:, :, n:])
    with np.errstate(invalid="ignore", divide="ignore"):
        over_rate = np.where(np.isfinite(rb.qd_max), qd / rb.qd_max, 0.0).max(axis=(1, 2)) - 1.0
    over_q = np.maximum(q - rb.q_max, rb.q_min - q).max(axis=(1, 2))
    final = np.abs(resp.error[:, -1, :]).sum(axis=1)
    grade = (PENALTY + np.maximum(over_rate, 0.0) + np.maximum(over_q, 0.0) + final
             + np.asarray(resp.stopped, dtype=float))
    return np.where(np.isfinite(fod), fod, np.nan_to_num(grade, nan=np.inf, posinf=np.inf))


def objective(robot: str, kind: str, variant=None):
    """The population-vectorised objective ``f(Y (m, d)) -> (m,)`` the optimizers minimise:
    :func:`penalised` on the step (Eq 9's FoD for a design that settles within the limits)."""
    _choice("controller", kind, STUDY_CONTROLLERS)

    def f(Y):
        return penalised(step_response(robot, kind, designs(robot, kind, Y), variant=variant), robot)

    return f


def track(robot: str, kind: str, x, variant=None) -> dict:
    """One design ``x`` (d,) on the robot's Fourier trajectory (:func:`~tsompc.robots.robot_fourier`) for
    :data:`TRACK_DURATION` s from rest at ``q0``: RMS and largest angle error (rad, all joints) after
    :data:`TRANSIENT` s, the largest peak torque / limit, and whether the loop stopped (inf errors)."""
    from .tasks import robot_fourier

    resp = _run(robot, kind, np.asarray(x, float)[None], robot_fourier(model(robot)), TRACK_DURATION, variant=variant)
    stopped = bool(resp.stopped[0])
    if stopped:
        return {"track_rms": np.inf, "track_max": np.inf, "track_u_ratio": np.inf, "track_stopped": True}
    e = resp.error[0][resp.t >= TRANSIENT]
    return {"track_rms": float(np.sqrt(np.mean(e * e))), "track_max": float(np.abs(e).max()),
            "track_u_ratio": float((np.abs(resp.u[0]).max(axis=0) / model(robot).u_max).max()),
            "track_stopped": False}


def payload_scan(robot: str, kind: str, x, variant=None) -> pd.DataFrame:
    """One design ``x`` (d,) on the step with ``fraction x rated`` kg at the tool for every fraction of
    :data:`PAYLOAD_FRACTIONS`, the controller's model without payload: fod, itae, u_ratio, the largest
    final angle error over the joints (rad; neither controller integrates, so an unmodelled load leaves
    an offset), settled, stopped."""
    rated = model(robot).rated_payload
    rows = []
    for fr in PAYLOAD_FRACTIONS:
        resp = step_response(robot, kind, np.asarray(x, float)[None], fr * rated, variant)
        m = _measures(resp, robot).iloc[0]
        rows.append({"fraction": fr, "payload": fr * rated, "fod": m["fod"], "itae": m["itae"],
                     "u_ratio": m["u_ratio"], "final_error": float(np.abs(resp.error[0, -1]).max()),
                     "settled": bool(np.isfinite(m["fod"])), "stopped": bool(resp.stopped[0])})
    return pd.DataFrame(rows)


def box_position(robot: str, kind: str, y) -> np.ndarray:
    """Where searched points ``y`` (m, d) sit in their box: 0 at the lower bound, 1 at the upper."""
    lb, ub = _bounds(robot, kind)
    return (np.atleast_2d(np.asarray(y, dtype=float)) - lb) / (ub - lb)


def bounds_hit(robot: str, kind: str, positions) -> list[list[tuple[str, str, bool]]]:
    """Per row of box ``positions``: the ``(parameter, "lower" | "upper", physical)`` ends it lies within
    :data:`tsompc.fair.BOUND_MARGIN` (2 %) of the box's width of; ``physical`` for a weight-0 end."""
    names = parameter_names(robot, kind)
    P = np.atleast_2d(np.asarray(positions, dtype=float))[:, :len(names)]
    return [[(n, "lower" if p <= BOUND_MARGIN else "upper", bool(p <= BOUND_MARGIN and n in PHYSICAL_BOUNDS[kind]))
             for n, p in zip(names, row) if p <= BOUND_MARGIN or p >= 1.0 - BOUND_MARGIN] for row in P]


def _empty_row() -> dict:
    return {c: np.nan for c in (*_MEASURES, *_TRACK, *_PARAMS, *_Y, *_POS)}


def run_one(robot: str, optimizer: str, kind: str, replicate: int, *, variant=None, n_agents: int | None = None,
            n_iter: int | None = None, budget: int | None = None, root_seed: int | None = None,
            measure_design: bool = True) -> tuple[dict, pd.DataFrame]:
    """One tuning run of ``kind`` on ``robot`` by ``optimizer`` from its own seed, cut at ``budget``.

    Returns the row of :data:`ROBOT_COLUMNS` and the tuned design's payload scan (rows of
    :data:`PAYLOAD_COLUMNS`; empty when no design settled). ``measure_design=False`` skips the
    measures beyond the tuning (the step's, the tracking and the payload scan; a test's shortcut).
    """
    from ..optim import make_optimizer
    from ..study import recorded_run

    _choice("robot", robot, ALL_ROBOT_NAMES)
    _choice("optimizer", optimizer, STUDY_OPTIMIZERS)
    _choice("controller", kind, STUDY_CONTROLLERS)
    variant = _robot_variant(kind, variant)
    n_agents, n_iter, budget = run_budget(FAIR_PROTOCOL, n_agents, n_iter, budget)
    seed = robot_seed(FAIR_PROTOCOL.root_seed if root_seed is None else root_seed, robot, optimizer, kind, replicate,
                      variant)
    lb, ub = _bounds(robot, kind)
    opt = make_optimizer(optimizer, lb, ub, n_agents=n_agents, n_iter=n_iter, seed=seed)
    res, Y, v, i, best = recorded_run(opt, objective(robot, kind, variant), budget, optimizer)
    row = {"robot": robot, "dof": model(robot).dof, "controller": kind, "variant": variant, "optimizer": optimizer,
           "replicate": int(replicate), "seed": seed, "budget": budget, "value": best,
           "success": bool(best < PENALTY), "nfev": int(min(budget, v.size)), **_empty_row(),
           "bound_hit": False, "bound_params": "", "value_full": float(res.f), "nfev_full": int(res.n_evals),
           "tsompc_version": __version__}
    scan = pd.DataFrame(columns=list(PAYLOAD_COLUMNS))
    if i < 0 or not best < PENALTY:
        return row, scan
    y = Y[i]
    x = designs(robot, kind, y[None])[0]
    row.update(dict(zip(parameter_names(robot, kind), x.tolist())))
    row.update({f"y{k + 1}": float(val) for k, val in enumerate(y)})
    row.update({f"pos{k + 1}": float(val) for k, val in enumerate(box_position(robot, kind, y)[0])})
    hits = bounds_hit(robot, kind, box_position(robot, kind, y))[0]
    row.update({"bound_hit": bool(hits), "bound_params": " ".join(f"{n}:{side}" for n, side, _ in hits)})
    if measure_design:
        row.update(evaluate(robot, kind, x[None], variant=variant).iloc[0].to_dict())
        row.update(track(robot, kind, x, variant))
        scan = payload_scan(robot, kind, x, variant).assign(robot=robot, controller=kind, variant=variant,
                                                            optimizer=optimizer,
                                                   replicate=int(replicate))[list(PAYLOAD_COLUMNS)]
    return row, scan


# ------------------------------------------------------------------------------------------
# the study through the runner: resumable, atomic, on any joblib/dask engine
def _wide_only() -> set:
    """The columns of joints beyond :data:`_COMMITTED_JOINTS` (absent from the tables committed before them)."""
    extra = range(_COMMITTED_JOINTS + 1, MAX_JOINTS + 1)
    return ({f"R{j}" for j in extra} | {f"k{x}{j}" for j in extra for x in ("p", "d")}
            | {f"{c}{i}" for c in ("y", "pos") for i in range(2 * _COMMITTED_JOINTS + 1, 2 * MAX_JOINTS + 1)})


def _narrow(columns) -> tuple:
    """``columns`` without those of :func:`_wide_only`: what every robot table, old or new, must have."""
    wide = _wide_only()
    return tuple(c for c in columns if c not in wide)


def _widen(df: pd.DataFrame, columns) -> pd.DataFrame:
    """``df`` with the columns of :func:`_wide_only` it lacks added as missing values."""
    missing = [c for c in columns if c not in df.columns]
    return df.assign(**{c: np.nan for c in missing}) if missing else df


def load_robots(path) -> pd.DataFrame:
    """A ``robots.csv`` (or ``robots_arms.csv``) with its dtypes; ValueError naming the file if it is
    unreadable, lacks a column or has an incomplete row."""
    from ..runner import read_csv

    df = read_csv(path, _narrow(ROBOT_COLUMNS), complete=(*_KEY, "seed", "budget", "tsompc_version"),
                  what="robot-study", key=_KEY, provenance=_provenance_of(path),
                  dtype={"bound_params": str, "variant": str}, keep_default_na=True)
    df = _widen(df, ROBOT_COLUMNS)
    df["bound_params"] = df["bound_params"].fillna("")
    for c in ("bound_hit", "success"):
        df[c] = df[c].astype(bool)
    df["track_stopped"] = df["track_stopped"].map({True: True, False: False, "True": True, "False": False})
    return df[list(ROBOT_COLUMNS)]


def load_payload(path) -> pd.DataFrame:
    """A ``robots_payload.csv`` (or ``robots_arms_payload.csv``); ValueError naming the file when it is bad."""
    from ..runner import read_csv

    df = read_csv(path, PAYLOAD_COLUMNS, complete=(*_KEY, "fraction", "payload"), what="robot payload scan",
                  key=(*_KEY, "fraction", "payload"), provenance=_provenance_of(path), dtype={"variant": str})
    for c in ("settled", "stopped"):
        df[c] = df[c].astype(bool)
    return df[list(PAYLOAD_COLUMNS)]


def _order(runs: pd.DataFrame, extra=()) -> pd.DataFrame:
    vorder = {v: i for c in STUDY_CONTROLLERS for i, v in enumerate(ROBOT_VARIANTS[c])}
    runs = runs.assign(_r=runs["robot"].map(ALL_ROBOT_NAMES.index), _c=runs["controller"].map(STUDY_CONTROLLERS.index),
                       _v=runs["variant"].map(vorder), _p=runs["optimizer"].map(STUDY_OPTIMIZERS.index))
    return runs.sort_values(["_r", "_c", "_v", "_p", "replicate", *extra]).drop(columns=["_r", "_c", "_v", "_p"])


def robots_store(out, arms: bool = False):
    """The :class:`~tsompc.runner.Store` of a robot study in ``out`` (robots.csv, robots_payload.csv), or with
    ``arms`` of the study of robots beyond :data:`ROBOT_NAMES` (robots_arms.csv, robots_arms_payload.csv)."""
    from ..runner import Store

    runs_file, payload_file, record = ((ARMS_FILE, ARMS_PAYLOAD_FILE, ARMS_PROVENANCE) if arms else
                                       (ROBOTS_FILE, PAYLOAD_FILE, ROBOTS_PROVENANCE))
    return Store(out, tables={"runs": runs_file, "payload": payload_file},
                 columns={"runs": ROBOT_COLUMNS, "payload": PAYLOAD_COLUMNS}, key=tuple(_KEY),
                 read=lambda name, path: load_robots(path) if name == "runs" else load_payload(path),
                 order=lambda name, df: _order(df, () if name == "runs" else ("fraction",)),
                 provenance=record)


def _split(result) -> dict:
    row, scan = result
    return {"runs": pd.DataFrame([row], columns=list(ROBOT_COLUMNS)), "payload": scan}


def _unit(robot, kind, variant, optimizer, replicate, **kw):
    return run_one(robot, optimizer, kind, replicate, variant=variant, **kw)


def _setting(n_agents, n_iter, budget, robots) -> dict:
    return json.loads(json.dumps({
        "n_agents": n_agents, "n_iter": n_iter, "budget": budget, "duration": DURATION, "Ts": TS,
        "horizon": HORIZON, "payload_fractions": list(PAYLOAD_FRACTIONS), "track_duration": TRACK_DURATION,
        "transient": TRANSIENT, "boxes": {r: {c: robot_box(r, c) for c in STUDY_CONTROLLERS} for r in robots}}))


def run_robots(out, *, robots=ROBOT_NAMES, optimizers=ROBOT_OPTIMIZERS, controllers=STUDY_CONTROLLERS,
               variants=None, seeds: int = 10, n_agents: int | None = None, n_iter: int | None = None, budget: int | None = None,
               jobs: int = 1, progress: bool = False, argv=None, backend: str = "loky",
               scheduler: str | None = None) -> pd.DataFrame:
    """Run (or finish) the robot study into ``out``: every missing (robot, controller, optimizer, seed).

    Resumable and safe under concurrent writers (:mod:`tsompc.runner`); the costly units (most joints)
    start first. ``out/robots_provenance.json`` records the setting, the seed rule, versions, platform
    and one session per invocation.
    """
    from ..runner import check_engine, installed_distributions, run_units
    from ..study import _distinct, _session

    robots = _distinct("robots", robots, ALL_ROBOT_NAMES)
    optimizers = _distinct("optimizers", optimizers, STUDY_OPTIMIZERS)
    controllers = _distinct("controllers", controllers, STUDY_CONTROLLERS)
    every = [v for c in controllers for v in ROBOT_VARIANTS[c]]
    variants = _distinct("variants", [ROBOT_VARIANTS[c][0] for c in controllers] if variants is None else variants, every)
    if "limited" in variants:
        blind = [r for r in robots if r.startswith("two-link")]        # the paper's arm states no velocity limits
        if blind:
            raise ValueError(f"variants includes limited, which tracks a reference within the velocity limits; "
                             f"{blind} have none (run it on the UR5s or the Panda)")
    seeds = positive_int("seeds", seeds)
    jobs = check_engine(backend, jobs, scheduler)
    n_agents, n_iter, budget = run_budget(FAIR_PROTOCOL, n_agents, n_iter, budget)
    arms = not set(robots) <= set(ROBOT_NAMES)
    store = robots_store(out, arms)
    setting = _setting(n_agents, n_iter, budget, ALL_ROBOT_NAMES if arms else ROBOT_NAMES)
    previous = store.read_provenance()
    if previous and {k: previous.get(k) for k in setting} != setting:
        raise ValueError(f"{store.out} holds a robot study of another setting; use another --out")

    def describe(previous, frames):
        return {**setting, "tsompc_version": __version__, "root_seed": FAIR_PROTOCOL.root_seed,
                "metrics": {k: FAIR_PROTOCOL.to_dict()[k] for k in ("settling_band", "rise_limits",
                                                                     "settling_convention", "overshoot_unit",
                                                                     "eta", "fod_links", "index_rule")},
                "plant": "tsompc.robots.RobotPlant (Dormand-Prince, ZOH, rtol = atol = 1e-9)",
                "mpc": "tsompc.robots.RobotMPC, exact ZOH, gravity feed-forward, Q = (1 x n, Qd x n), R = (R1..Rn)",
                "ctc": "tsompc.robots.RobotCTC with gravity compensation; variant clip: per-joint clipping, scale: "
                       "the direction-preserving scaling of the feedback torque" + (
                           "; limited: tsompc.robots.ctc.LimitedCTC, scaling, tracking Ruckig's reference within "
                           "0.97 qd_max, qdd_max (the UR5's from its torques along the step) and qddd_max"
                           if "limited" in variants else ""), "torque_limits": "robot.u_max",
                "seed_rule": "SeedSequence(root_seed, spawn_key=(index in STUDY_OPTIMIZERS, index in "
                             "STUDY_CONTROLLERS, replicate, 5, index in ROBOT_NAMES) + (v,) if the variant's index v in "
                             "ROBOT_VARIANTS[controller] > 0).generate_state(1, uint32)[0]",
                "versions": installed_distributions(), "files": list(store.tables.values())}

    order = sorted(robots, key=lambda r: -model(r).dof)
    keys = [(r, c, v, o, s) for r in order for c in controllers for v in ROBOT_VARIANTS[c] if v in variants
            for o in optimizers for s in range(seeds)]
    fn = functools.partial(_unit, n_agents=n_agents, n_iter=n_iter, budget=budget)
    frames = run_units(store, fn, keys, split=_split, describe=describe, session=_session(argv), jobs=jobs,
                       backend=backend, scheduler=scheduler, progress=progress, desc="robot study")
    return frames["runs"]


# ------------------------------------------------------------------------------------------
# fronts: FoD against peak torque and effort (NSGA-II, pymoo)
def front_objectives(robot: str, kind: str, Y) -> pd.DataFrame:
    """The front's objectives (:data:`FRONT_OBJECTIVES`) of searched points ``Y`` (m, d)."""
    return evaluate(robot, kind, designs(robot, kind, Y))[list(FRONT_OBJECTIVES)]


def run_robot_front(robot: str, kind: str, seed: int, *, pop_size: int = 40, n_gen: int = 25) -> pd.DataFrame:
    """One NSGA-II run for ``kind`` on ``robot`` in its box; the non-dominated designs whose step settles
    within the limits (the constraint, its violation graded as :func:`penalised` grades the objective).
    A run that finds no feasible design returns one row with ``point = -1`` and infinite objectives, so
    that the study's store knows the run was made."""
    from pymoo.algorithms.moo.nsga2 import NSGA2
    from pymoo.core.problem import Problem
    from pymoo.optimize import minimize

    _choice("controller", kind, STUDY_CONTROLLERS)
    pop_size = positive_int("pop_size", pop_size, minimum=4)
    n_gen = positive_int("n_gen", n_gen)
    lb, ub = _bounds(robot, kind)
    counter = {"n": 0}

    class Front(Problem):
        def __init__(self):
            super().__init__(n_var=lb.size, n_obj=len(FRONT_OBJECTIVES), n_ieq_constr=1, xl=lb, xu=ub)

        def _evaluate(self, Y, out, *args, **kwargs):
            resp = step_response(robot, kind, designs(robot, kind, Y))
            F = _measures(resp, robot)[list(FRONT_OBJECTIVES)].to_numpy(float, copy=True)
            counter["n"] += len(Y)
            bad = ~np.all(np.isfinite(F), axis=1)
            F[bad] = 1e9                          # infeasible: the constraint rules them out
            out["F"] = F
            # the constraint's violation is the objective's grade (penalised): pymoo ranks infeasible
            # designs by it, so that the search can reach the feasible corner of the CTC's box
            grade = penalised(resp, robot) - PENALTY
            out["G"] = np.where(bad, np.maximum(np.nan_to_num(grade, posinf=1e6), 0.0) + 1e-6, -1.0)[:, None]

    res = minimize(Front(), NSGA2(pop_size=pop_size), ("n_gen", n_gen),
                   seed=front_seed(FAIR_PROTOCOL.root_seed, robot, kind, seed), verbose=False)
    rows = []
    if res.X is not None:
        Y, F = np.atleast_2d(res.X), np.atleast_2d(res.F)
        ok = np.atleast_2d(res.G)[:, 0] < 0
        Y, F = Y[ok], F[ok]
        X = designs(robot, kind, Y) if len(Y) else np.empty((0, lb.size))
        for k in range(len(Y)):
            rows.append({"robot": robot, "dof": model(robot).dof, "controller": kind, "seed": int(seed), "point": k,
                         **dict(zip(FRONT_OBJECTIVES, F[k].tolist())), **{c: np.nan for c in (*_PARAMS, *_Y)},
                         **dict(zip(parameter_names(robot, kind), X[k].tolist())),
                         **{f"y{i + 1}": float(v) for i, v in enumerate(Y[k])}, "pop_size": pop_size,
                         "n_gen": n_gen, "n_evals": counter["n"], "tsompc_version": __version__})
    if not rows:
        rows.append({"robot": robot, "dof": model(robot).dof, "controller": kind, "seed": int(seed), "point": -1,
                     **{k: np.inf for k in FRONT_OBJECTIVES}, **{c: np.nan for c in (*_PARAMS, *_Y)},
                     "pop_size": pop_size, "n_gen": n_gen, "n_evals": counter["n"], "tsompc_version": __version__})
    return pd.DataFrame(rows, columns=list(FRONT_COLUMNS))


def load_robot_fronts(path) -> pd.DataFrame:
    """A ``robots_fronts.csv``; ValueError naming the file when it is bad."""
    from ..runner import read_csv

    df = read_csv(path, _narrow(FRONT_COLUMNS), complete=("robot", "controller", "seed", "point", "pop_size", "n_gen"),
                  what="robot fronts", key=("robot", "controller", "seed", "point"), provenance=FRONTS_PROVENANCE)
    return _widen(df, FRONT_COLUMNS)[list(FRONT_COLUMNS)]


def fronts_store(out):
    from ..runner import Store

    return Store(out, tables={"fronts": FRONTS_FILE}, columns={"fronts": FRONT_COLUMNS},
                 key=("robot", "controller", "seed"), read=lambda name, path: load_robot_fronts(path),
                 order=lambda name, df: df.assign(_r=df["robot"].map(ALL_ROBOT_NAMES.index)).sort_values(
                     ["_r", "controller", "seed", "point"]).drop(columns="_r"),
                 provenance=FRONTS_PROVENANCE)


def _front_unit(robot, kind, seed, **kw):
    return run_robot_front(robot, kind, seed, **kw)


def run_robot_fronts(out, *, robots=ROBOT_NAMES, controllers=STUDY_CONTROLLERS, seeds: int = 3,
                     pop_size: int = 40, n_gen: int = 25, jobs: int = 1, progress: bool = False, argv=None,
                     backend: str = "loky", scheduler: str | None = None) -> pd.DataFrame:
    """Every missing front (robot, controller, seed) into ``out/robots_fronts.csv``; resumable."""
    from ..runner import check_engine, installed_distributions, run_units
    from ..study import _distinct, _session

    robots = _distinct("robots", robots, ALL_ROBOT_NAMES)
    controllers = _distinct("controllers", controllers, STUDY_CONTROLLERS)
    seeds = positive_int("seeds", seeds)
    pop_size = positive_int("pop_size", pop_size, minimum=4)
    n_gen = positive_int("n_gen", n_gen)
    jobs = check_engine(backend, jobs, scheduler)
    store = fronts_store(out)
    setting = {"pop_size": pop_size, "n_gen": n_gen, "duration": DURATION, "Ts": TS, "horizon": HORIZON}
    previous = store.read_provenance()
    if previous and {k: previous.get(k) for k in setting} != setting:
        raise ValueError(f"{store.out} holds robot fronts of another setting; use another --out")

    def describe(previous, frames):
        return {**setting, "tsompc_version": __version__, "objectives": list(FRONT_OBJECTIVES),
                "algorithm": "pymoo NSGA2(pop_size), termination ('n_gen', n_gen), constraint: the step settles",
                "seed_rule": "SeedSequence(root_seed, spawn_key=(6, index in STUDY_CONTROLLERS, seed, index in "
                             "ROBOT_NAMES)).generate_state(1, uint32)[0]", "root_seed": FAIR_PROTOCOL.root_seed,
                "versions": installed_distributions(), "files": [FRONTS_FILE]}

    order = sorted(robots, key=lambda r: -model(r).dof)
    keys = [(r, c, s) for r in order for c in controllers for s in range(seeds)]
    fn = functools.partial(_front_unit, pop_size=pop_size, n_gen=n_gen)
    frames = run_units(store, fn, keys, split=lambda df: {"fronts": df}, describe=describe, session=_session(argv),
                       jobs=jobs, backend=backend, scheduler=scheduler, progress=progress, desc="robot fronts")
    return frames["fronts"]


# ------------------------------------------------------------------------------------------
# reading the study: per-cell summaries, the controller's effect per robot, the payload scan
def _fod_or_inf(runs: pd.DataFrame) -> pd.Series:
    """Eq 9's FoD of each run's tuned design, inf for a run that found no feasible design."""
    return runs["fod"].where(runs["success"], np.inf).fillna(np.inf)


def summary(runs: pd.DataFrame) -> pd.DataFrame:
    """Per (robot, controller, optimizer): runs, feasible runs, the median and best FoD (inf counts as
    the worst), and the medians over the feasible runs of the effort (``u_ratio``, ``u_l2``), the peak
    rate / limit, the slowest joint's settling time, the Fourier RMS error, and how many runs end at a
    bound of their box that is a choice (not weight 0)."""
    from ..stats import inf_quantile

    rows = []
    for (r, c, v, o), g in _order(runs).groupby(["robot", "controller", "variant", "optimizer"], sort=False):
        fod = _fod_or_inf(g).to_numpy(float)
        ok = g[g["success"]]
        rows.append({"robot": r, "controller": c, "variant": v, "optimizer": o, "runs": len(g), "feasible": len(ok),
                     "median fod": inf_quantile(fod, 0.5), "best fod": float(fod.min()),
                     **{f"median {k}": float(ok[k].median()) if len(ok) else np.nan
                        for k in ("u_ratio", "u_l2", "qd_ratio", "ts_max", "track_rms")},
                     "at a chosen bound": int(sum(bool(chosen_bounds(r, c, s)) for s in ok["bound_params"]))})
    return pd.DataFrame(rows)


def chosen_bounds(robot: str, kind: str, bound_params: str) -> list[str]:
    """The bounds in a row's ``bound_params`` (``"name:side ..."``) that are a choice of the box, not
    weight 0 (:data:`PHYSICAL_BOUNDS`)."""
    out = []
    for item in str(bound_params or "").split():
        name, side = item.split(":")
        if not (side == "lower" and name in PHYSICAL_BOUNDS[kind]):
            out.append(item)
    return out


def best_variant_runs(runs: pd.DataFrame) -> pd.DataFrame:
    """The runs of each (robot, controller, optimizer)'s best variant: the lowest median FoD (a run without
    a feasible design counts as inf; ties to the first of :data:`ROBOT_VARIANTS`)."""
    from ..stats import lowest_median

    keep = []
    for (r, c, o), g in runs.groupby(["robot", "controller", "optimizer"], sort=False):
        best, _ = lowest_median({v: _fod_or_inf(g[g["variant"] == v]).to_numpy(float) for v in ROBOT_VARIANTS[c]
                                 if (g["variant"] == v).any()}, ROBOT_VARIANTS[c])
        keep.append(g[g["variant"] == best])
    return pd.concat(keep) if keep else runs.iloc[:0]


def controller_effect(runs: pd.DataFrame, robot: str) -> tuple[pd.DataFrame, dict]:
    """:func:`tsompc.study.controller_effect` on one robot's runs: per optimizer the medians and success
    rates, A12 = P(an MPC run's FoD beats a CTC run's; a run without a feasible design counts as inf),
    Mann-Whitney with Holm over the optimizers, and the counts (mpc_better, mpc_worse, undecided). Where
    the runs hold several variants of a family, each optimizer's best is compared (:func:`best_variant_runs`);
    ``variant_ctc`` and ``variant_mpc`` name them."""
    from ..study import controller_effect as effect

    g = runs[runs["robot"] == _choice("robot", robot, ALL_ROBOT_NAMES)]
    if g.empty:
        raise ValueError(f"runs hold no run of {robot}")
    g = best_variant_runs(g)
    table, counts = effect(g.assign(fod=_fod_or_inf(g)))
    chosen = g.groupby(["optimizer", "controller"])["variant"].first()
    return table.assign(variant_ctc=[chosen[(o, "ctc")] for o in table["optimizer"]],
                        variant_mpc=[chosen[(o, "mpc")] for o in table["optimizer"]]), counts


def payload_summary(payload: pd.DataFrame) -> pd.DataFrame:
    """Per (robot, controller, payload fraction), over the tuned designs of every optimizer: designs,
    how many settle (2 % band within the step), the median FoD (inf the worst) and the median largest
    final angle error (rad)."""
    from ..stats import inf_quantile

    rows = []
    for (r, c, f), g in _order(payload, ("fraction",)).groupby(["robot", "controller", "fraction"], sort=False):
        rows.append({"robot": r, "controller": c, "fraction": float(f), "payload": float(g["payload"].iloc[0]),
                     "designs": len(g), "settled": int(g["settled"].sum()),
                     "median fod": inf_quantile(g["fod"].fillna(np.inf).to_numpy(float), 0.5),
                     "median final error": float(g["final_error"].median())})
    return pd.DataFrame(rows)


# ------------------------------------------------------------------------------------------
# the MPC that knows the velocity limits (CVXPY reference, a one-parameter sweep)
#: Robots of the rate-aware sweep: those with velocity limits.
RATE_ROBOTS = ("ur5-3", "ur5-6")
#: The rate weights of the sweep (``Q = (1 x n, Qd x n)``) and the input weight of every joint: small, but
#: not the box's weight-0 end (at R = 1e-14 and 1e-10 Clarabel returns "optimal_inaccurate" at some Qd on
#: the UR5, the QP in the torques then being nearly singular; at 1e-8 every point solves).
RATE_QD = tuple(float(10.0 ** e) for e in np.arange(-7.0, 0.01, 0.5))
RATE_R = 1e-8
#: The rate limits in the MPC's QP, as a fraction of the robot's velocity limits (a margin for the
#: prediction's error: the model is frozen over the horizon).
RATE_MARGIN = 0.97
RATE_FILE, RATE_PROVENANCE = "robots_rate.csv", "robots_rate_provenance.json"
#: Columns of ``robots_rate.csv``: one rate-aware MPC design per row.
RATE_COLUMNS = ("robot", "dof", "point", "Qd", "R", "margin", *_MEASURES, "within_limits", "failed", "n_solves",
                "tsompc_version")


def rate_mpc(robot: str, Qd: float, R: float = RATE_R, margin: float = RATE_MARGIN):
    """The CVXPY MPC of the study's structure (``Q = (1 x n, Qd x n)``, ``R`` on every joint, Hp = 10,
    gravity feed-forward, the robot's torque limits) with the rate limits ``margin x qd_max`` in its
    QP (:class:`~tsompc.robots.CvxpyRobotMPC` ``rate_limits``)."""
    from .mpc import CvxpyRobotMPC

    rb = model(_choice("robot", robot, RATE_ROBOTS))
    n = rb.dof
    margin = float(margin)
    if not 0.0 < margin <= 1.0:
        raise ValueError(f"margin must lie in (0, 1]; got {margin}")
    return CvxpyRobotMPC(rb, np.r_[np.ones(n), np.full(n, float(Qd))], np.full(n, float(R)), horizon=HORIZON,
                         Ts=TS, rate_limits=margin * rb.qd_max)


def rate_point(robot: str, point: int) -> dict:
    """Point ``point`` of :data:`RATE_QD` on ``robot``: the step of :func:`rate_mpc` measured as the
    study measures (:func:`evaluate`'s columns), whether it kept the limits, and the QPs solved; a QP
    that Clarabel does not solve to optimality stops the run, and the row says ``failed``."""
    from ..closed_loop import simulate
    from .plant import RobotPlant
    from .tasks import robot_step

    point = positive_int("point", point, minimum=0)
    if point >= len(RATE_QD):
        raise ValueError(f"point must be an integer in [0, {len(RATE_QD) - 1}]; got {point}")
    from ..mpc import MPCSolverError

    rb = model(_choice("robot", robot, RATE_ROBOTS))
    mpc = rate_mpc(robot, RATE_QD[point])
    q_bound, qd_bound = stop_bounds(robot)
    row = {"robot": robot, "dof": rb.dof, "point": point, "Qd": RATE_QD[point], "R": RATE_R, "margin": RATE_MARGIN}
    try:
        resp = simulate(mpc, RobotPlant(rb, Ts=TS), robot_step(rb), DURATION, x0=rb.x0, q_bound=q_bound,
                        qd_bound=qd_bound)
    except MPCSolverError:                      # a failed solve is reported as one, not as a result
        return {**row, **{k: np.inf for k in _MEASURES}, "qd_ratio": np.nan, "within_limits": False, "failed": True,
                "n_solves": int(mpc.n_solves), "tsompc_version": __version__}
    return {**row, **_measures(resp, robot).iloc[0].to_dict(), "within_limits": bool(within_limits(resp, robot)[0]),
            "failed": False, "n_solves": int(mpc.n_solves), "tsompc_version": __version__}


def load_rate(path) -> pd.DataFrame:
    """A ``robots_rate.csv``; ValueError naming the file when it is bad."""
    from ..runner import read_csv

    df = read_csv(path, RATE_COLUMNS, complete=("robot", "point", "Qd", "tsompc_version"), what="rate-aware sweep",
                  key=("robot", "point"), provenance=RATE_PROVENANCE)
    for c in ("within_limits", "failed"):
        df[c] = df[c].astype(bool)
    return df[list(RATE_COLUMNS)]


def run_rate_sweep(out, *, robots=RATE_ROBOTS, jobs: int = 1, progress: bool = False, argv=None,
                   backend: str = "loky", scheduler: str | None = None) -> pd.DataFrame:
    """Every missing point of the rate-aware sweep into ``out/robots_rate.csv``; resumable."""
    from ..runner import Store, check_engine, installed_distributions, run_units
    from ..study import _distinct, _session

    robots = _distinct("robots", robots, RATE_ROBOTS)
    jobs = check_engine(backend, jobs, scheduler)
    store = Store(out, tables={"rate": RATE_FILE}, columns={"rate": RATE_COLUMNS}, key=("robot", "point"),
                  read=lambda name, path: load_rate(path),
                  order=lambda name, df: df.sort_values(["dof", "point"]), provenance=RATE_PROVENANCE)

    def describe(previous, frames):
        return {"tsompc_version": __version__, "Qd": list(RATE_QD), "R": RATE_R, "margin": RATE_MARGIN,
                "duration": DURATION, "Ts": TS, "horizon": HORIZON,
                "mpc": "tsompc.robots.CvxpyRobotMPC(rate_limits = margin x qd_max), Clarabel",
                "versions": installed_distributions(), "files": [RATE_FILE]}

    keys = [(r, k) for r in robots for k in range(len(RATE_QD))]
    frames = run_units(store, rate_point, keys, split=lambda row: {"rate": pd.DataFrame([row], columns=list(RATE_COLUMNS))},
                       describe=describe, session=_session(argv), jobs=jobs, backend=backend, scheduler=scheduler,
                       progress=progress, desc="rate-aware sweep")
    return frames["rate"]


def best_designs(runs: pd.DataFrame) -> pd.DataFrame:
    """The best tuned design of each (robot, controller), indexed by them: the feasible run with the lowest
    FoD, ties (many MPC runs of the paper's arm end at FoD 0) broken by the order of the optimizers and the
    replicates. The sort is stable and the tie-break explicit: NumPy's sorts, vectorised differently on
    different CPUs, may order equal keys differently."""
    ok = runs[runs["success"]]
    key = ok.assign(_p=ok["optimizer"].map(STUDY_OPTIMIZERS.index))
    key = key.sort_values(["fod", "_p", "replicate"], kind="stable")
    best = key.drop(columns="_p").groupby(["robot", "controller"], sort=False).head(1)
    best = best.assign(_r=best["robot"].map(ALL_ROBOT_NAMES.index)).sort_values(["_r", "controller"], kind="stable")
    return best.drop(columns="_r").set_index(["robot", "controller"])


def verdict_facts(runs: pd.DataFrame, rate: pd.DataFrame | None = None) -> dict:
    """The numbers of the robot verdict, per robot: the counts of :func:`controller_effect`, the best cell
    (lowest median FoD) of each family with its median FoD and median energy, and, with ``rate``, the best
    FoD of the rate-aware sweep that keeps the limits (and that design's energy) against the best FoD of any
    tuned CTC run."""
    summ = summary(runs).set_index(["robot", "controller", "variant", "optimizer"])
    out = {}
    for r in _ordered_robots(runs):
        table, counts = controller_effect(runs, r)
        entry = {"counts": dict(counts), "ctc_best_variants": sorted(set(table["variant_ctc"])),
                 "ctc_variants": sorted(set(runs.loc[(runs["robot"] == r) & (runs["controller"] == "ctc"), "variant"]))}
        for c in STUDY_CONTROLLERS:
            g = summ.loc[(r, c)]
            v, o = g["median fod"].idxmin()
            entry[c] = {"optimizer": o, "variant": v, "median_fod": float(g.loc[(v, o), "median fod"]),
                        "median_u_l2": float(g.loc[(v, o), "median u_l2"]),
                        "median_track_rms": float(g.loc[(v, o), "median track_rms"])}
        ctc_runs = runs[(runs["robot"] == r) & (runs["controller"] == "ctc")]
        entry["ctc_always_feasible"] = [o for o in STUDY_OPTIMIZERS if o in set(ctc_runs["optimizer"])
                                        and ctc_runs.loc[ctc_runs["optimizer"] == o, "success"].all()]
        feasible = ctc_runs[ctc_runs["success"]]
        entry["ctc_best_run"] = float(feasible["fod"].min()) if len(feasible) else np.inf
        if rate is not None and r in set(rate["robot"]):
            g = rate[(rate["robot"] == r) & rate["within_limits"] & ~rate["failed"]].sort_values(["fod", "point"],
                                                                                                 kind="stable")
            entry["rate_best"] = float(g["fod"].iloc[0]) if len(g) else np.inf
            entry["rate_best_u_l2"] = float(g["u_l2"].iloc[0]) if len(g) else np.nan
        out[r] = entry
    return out


def _ordered_robots(runs) -> list:
    return [r for r in ALL_ROBOT_NAMES if r in set(runs["robot"])]



#: The arms run with both inertia sets (same kinematics, same safe tasks): example-robot-data's, the plausible one.
INERTIA_PAIRS = (("ur5-3-erd", "ur5-3-cyl"), ("ur5-6-erd", "ur5-6-cyl"))


def inertia_shift(runs: pd.DataFrame) -> pd.DataFrame:
    """How much the verdict moves between example-robot-data's UR5 inertias and the plausible ones: per pair of
    :data:`INERTIA_PAIRS` both in ``runs`` and per (controller, variant, optimizer) cell run on both, the
    median FoD (a run without a feasible design counts as inf) and the median energy of the feasible runs on
    each, and the ratio of the medians (plausible over the file's)."""
    from ..stats import inf_quantile

    rows = []
    for erd, cyl in INERTIA_PAIRS:
        a, b = runs[runs["robot"] == erd], runs[runs["robot"] == cyl]
        if a.empty or b.empty:
            continue
        for (c, v, o), ga in a.groupby(["controller", "variant", "optimizer"], sort=False):
            gb = b[(b["controller"] == c) & (b["variant"] == v) & (b["optimizer"] == o)]
            if gb.empty:
                continue
            fa, fb = (inf_quantile(_fod_or_inf(g).to_numpy(float), 0.5) for g in (ga, gb))
            ea, eb = (float(g.loc[g["success"], "u_l2"].median()) if g["success"].any() else np.nan for g in (ga, gb))
            with np.errstate(invalid="ignore", divide="ignore"):
                ratio = fb / fa if np.isfinite(fa) and np.isfinite(fb) and fa > 0 else np.nan
            rows.append({"arm": cyl.rsplit("-", 1)[0], "controller": c, "variant": v, "optimizer": o,
                         "median fod file": fa, "median fod plausible": fb, "fod ratio": ratio,
                         "median u_l2 file": ea, "median u_l2 plausible": eb})
    return pd.DataFrame(rows)


# ------------------------------------------------------------------------------------------
# the arms of issue 22: the verdict at equal knowledge of the limits
#: The arms of the verdict: the UR5 (wrist locked and whole) with plausible inertias, and the Panda, each on
#: the task that keeps every link above its mount.
ARM_ROBOTS = ("ur5-3-cyl", "ur5-6-cyl", "panda")
#: Who knows the limits that bind, and the variant of each family that stands for it (MPC, CTC): neither
#: (the torque-only MPC of Eq 6 against the clipped CTC), the MPC alone (its QP holds the velocity and
#: position limits; the CTC clipped), both (the CTC tracks Ruckig's reference within the limits).
KNOWLEDGE = {"neither": ("hp10", "clip"), "mpc": ("limits", "clip"), "both": ("limits", "limited")}
#: The rule that grades a robot's verdict (:func:`arms_grade` applies it).
ARMS_RULE = ("the winner is the family whose best cell (its optimizer of lowest median FoD) has the lower median FoD; "
             "its grade is strong when every one of the three optimizers' Mann-Whitney tests (Holm-corrected over the "
             "three, 0.05) finds the winner significantly better, moderate when two of them do, weak otherwise (the "
             "winner then rests on the best cells, or on one optimizer)")


def arms_grade(winner: str, better: int, worse: int) -> str:
    """The grade of :data:`ARMS_RULE` for a verdict naming ``winner`` ("MPC" or "CTC") with ``better``
    optimizers significantly in the MPC's favour and ``worse`` in the CTC's."""
    if winner not in ("MPC", "CTC"):
        raise ValueError(f"winner must be MPC or CTC; got {winner!r}")
    agree = better if winner == "MPC" else worse
    return "strong" if agree == 3 else "moderate" if agree >= 2 else "weak"


def arms_verdict(runs: pd.DataFrame, robots=ARM_ROBOTS) -> pd.DataFrame:
    """Per arm of ``robots`` (default :data:`ARM_ROBOTS`) in ``runs`` and per setting of :data:`KNOWLEDGE` whose two variants it
    holds: each family's best cell (the optimizer of lowest median FoD, a run without a feasible design
    counting as inf; ties to the first of the study's optimizers) with its median FoD, feasible runs, and the
    medians over its feasible runs of the energy ``u_l2``, the peak torque and the peak rate over the limits;
    the margin (the CTC's median FoD over the MPC's), the counts of :func:`controller_effect` over the
    optimizers, the winner by the best cells and its grade (:data:`ARMS_RULE`)."""
    rows = []
    for r in [a for a in robots if a in set(runs["robot"])]:
        for knows, (vm, vc) in KNOWLEDGE.items():
            g = runs[(runs["robot"] == r) & (((runs["controller"] == "mpc") & (runs["variant"] == vm))
                                             | ((runs["controller"] == "ctc") & (runs["variant"] == vc)))]
            if set(g["controller"]) != {"mpc", "ctc"}:
                continue
            summ = summary(g).set_index(["controller", "optimizer"])
            row = {"robot": r, "knows": knows, "mpc_variant": vm, "ctc_variant": vc}
            for c in ("mpc", "ctc"):
                s = summ.loc[c]
                order = [o for o in STUDY_OPTIMIZERS if o in s.index]
                o = min(order, key=lambda k: (s.loc[k, "median fod"], order.index(k)))
                row.update({f"{c}_optimizer": o, f"{c}_fod": float(s.loc[o, "median fod"]),
                            f"{c}_feasible": int(s.loc[o, "feasible"]), f"{c}_runs": int(s.loc[o, "runs"]),
                            f"{c}_u_l2": float(s.loc[o, "median u_l2"]), f"{c}_u_ratio": float(s.loc[o, "median u_ratio"]),
                            f"{c}_qd_ratio": float(s.loc[o, "median qd_ratio"])})
            _, counts = controller_effect(g, r)
            winner = "MPC" if row["mpc_fod"] < row["ctc_fod"] else "CTC"
            with np.errstate(invalid="ignore", divide="ignore"):
                margin = row["ctc_fod"] / row["mpc_fod"]
            row.update({"margin": float(margin), "mpc_better": int(counts["mpc_better"]),
                        "mpc_worse": int(counts["mpc_worse"]), "undecided": int(counts["undecided"]),
                        "winner": winner, "grade": arms_grade(winner, counts["mpc_better"], counts["mpc_worse"]),
                        "energy_ratio": row["mpc_u_l2"] / row["ctc_u_l2"]})
            rows.append(row)
    return pd.DataFrame(rows)


def mechanism_share(verdict: pd.DataFrame) -> pd.DataFrame:
    """Per arm of ``verdict`` (:func:`arms_verdict`) with both settings: the margin of the MPC that alone knows
    the limits (``margin_mpc``, CTC over MPC median FoD), the margin when both know them (``margin_both``), and
    the share of the first, on a log scale, that was the CTC's missing mechanism:
    ``1 - log(margin_both) / log(margin_mpc)`` (1: all of it; above 1: the CTC wins once it knows them; NaN where
    the MPC alone did not win, ``margin_mpc <= 1``)."""
    rows = []
    for r, g in verdict.groupby("robot", sort=False):
        g = g.set_index("knows")
        if not {"mpc", "both"} <= set(g.index):
            continue
        m1, m2 = float(g.loc["mpc", "margin"]), float(g.loc["both", "margin"])
        share = 1.0 - np.log(m2) / np.log(m1) if np.isfinite(m1) and m1 > 1 and np.isfinite(m2) else np.nan
        rows.append({"robot": r, "margin_mpc": m1, "margin_both": m2, "share": share})
    return pd.DataFrame(rows)
