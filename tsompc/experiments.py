"""The experiments of §4: tuning (Table 1, Figure 2), set-point tracking (Table 2, Figure 3),
trajectory tracking (Figures 4-5) and robustness (Figures 6-7), under one explicit protocol.

    protocol = Protocol()                                   # §4.1 and the paper's readings
    trials = run_trials(protocol, jobs=2)                   # 6 controllers x 6 trials
    t1 = table1(trials, protocol)                           # Table 1
    designs = t1[["controller", *PARAMETERS]]
    t2 = table2(designs, protocol)                          # Table 2
    resp = fourier_tracking(designs, protocol)              # Figures 4-5
    rob = robustness(designs, protocol)                     # Figures 6-7

Every setting of §4.1, and every choice the paper leaves open, is a field of the frozen
:class:`Protocol`; nothing is hidden in a function body.  Its defaults are the paper's
stated settings and, for the open choices, the *readings* that reproduce the paper's own
numbers best (:mod:`tsompc.readings` evaluates every combination against Table 1):
a forward-Euler plant, the forward-Euler prediction model, the rise time read as the
time to reach 90 %, the settling time as the last sample outside the 2 % band, the FoD
summed over the links.  That is the paper's *simulator*, not the physics:
:meth:`Protocol.accurate_plant` keeps every metric convention and swaps in the accurate
plant (adaptive Dormand-Prince inside each zero-order-hold sample) and the exact
zero-order-hold prediction model.

Candidates are evaluated a population at a time: an objective of
:func:`mpc_objective` or :func:`ctc_objective` takes an (m, 4) array of candidate
parameters and returns their m figures of demerit from one closed-loop simulation of
all m loops.  The equations live elsewhere (Eq 9 in :func:`tsompc.metrics.fod`,
Eq 10 in :func:`tsompc.metrics.error_indices`, the controllers in
:mod:`tsompc.condensed` and :mod:`tsompc.ctc`); this module only wires them together.

Seeds: the trial ``j`` of the controller at position ``i`` of :data:`CONTROLLERS` is
tuned with the integer seed drawn from ``SeedSequence(root_seed, spawn_key=(i, j))``
(:func:`trial_seed`), independent of which other trials run, in what order, or on how
many workers.
"""

from __future__ import annotations

import hashlib
import json
import math
import sys
from dataclasses import asdict, dataclass, field, replace

import numpy as np
import pandas as pd

from . import __version__
from ._validation import positive_int, positive_scalar
from .arm import TwoLinkArm
from .closed_loop import Response, simulate
from .condensed import CondensedMPC
from .ctc import PAPER_TABLE1_CTC, ComputedTorque, table1_gains
from .ctc import READINGS as GAIN_READINGS
from .lpv import DISCRETIZATIONS
from .metrics import ETA, ITSE_READINGS, OVERSHOOT_UNITS, INTEGRATION_RULES, StepMetrics, error_indices, fod, step_metrics
from .metrics import SETTLING_CONVENTIONS
from .mpc import READINGS as WEIGHT_READINGS
from .mpc import paper_weights
from .plant import INTEGRATORS, Plant
from .trajectories import PAPER_FOURIER, Trajectory, fourier, step

__all__ = [
    "Protocol", "CONTROLLERS", "MPC_PARAMETERS", "CTC_PARAMETERS", "PARAMETERS", "SETTLING_CONVENTIONS",
    "FOD_LINKS", "PAPER_TABLE1", "PAPER_TABLE2", "PAPER_TRIAL_AND_ERROR", "TrialResult",
    "trial_seed", "measure", "demerit", "closed_loop", "mpc_objective", "ctc_objective", "tune",
    "run_trials", "trials_frame", "convergence", "table1", "paper_designs", "evaluate", "replay",
    "table2", "step_responses", "fourier_tracking", "tracking_summary", "robustness", "robustness_cases",
    "robustness_summary", "robustness_frame", "robustness_scan",
    "compare_with_paper", "response_frame", "config_id", "reproduce",
]

#: The six controllers of Table 1, in its column order: name -> (controller kind, optimizer).
CONTROLLERS = {
    "GWO-CTC": ("ctc", "gwo"),
    "HHO-CTC": ("ctc", "hho"),
    "MO-CTC": ("ctc", "mo"),
    "SBO-CTC": ("ctc", "sbo"),
    "TSO-CTC": ("ctc", "tso"),
    "TSO-MPC": ("mpc", "tso"),
}
#: The MPC's tuning parameters (§4.1), in the paper's names; ``Protocol.weight_reading``
#: says which of Q1, Q2 weights the angles.
MPC_PARAMETERS = ("Q1", "Q2", "R1", "R2")
#: The CTC's tuning parameters: the proportional gain ``kp`` (1/s^2) and the derivative
#: gain ``kd`` (1/s) of each joint, in the physical meaning of :class:`tsompc.ctc.ComputedTorque`
#: (Table 1 prints them under each other's name, see ``Protocol.gain_reading``).
CTC_PARAMETERS = ("kp1", "kd1", "kp2", "kd2")
#: All parameter columns of the result tables (NaN where a controller has no such parameter).
PARAMETERS = MPC_PARAMETERS + CTC_PARAMETERS
#: How the FoD combines the links (:func:`demerit`).
FOD_LINKS = ("sum", "mean")

#: Table 1's TSO-MPC column, typed from the paper (its CTC columns are
#: :data:`tsompc.ctc.PAPER_TABLE1_CTC`, gains under the printed names).
PAPER_TABLE1_MPC = {"TSO-MPC": {"Q1": 0.1010, "Q2": 50.0, "R1": 0.0, "R2": 0.0, "fod": 0.06455,
                                "fod_std": 0.00332, "settling_time": (0.19, 0.19), "overshoot": (0.0, 0.0)}}
#: Table 1, all six columns, in its order.
PAPER_TABLE1 = {**PAPER_TABLE1_CTC, **PAPER_TABLE1_MPC}
#: The trial-and-error point of §4.1 and the FoD the paper reports for it.
PAPER_TRIAL_AND_ERROR = {"Q1": 0.1, "Q2": 50.0, "R1": 0.0, "R2": 0.0, "fod": 0.06952}
#: Table 2, typed from the paper.
PAPER_TABLE2 = {
    "GWO-CTC": {"IAE": 0.45338, "ITAE": 0.07620, "ISE": 0.28802, "ITSE": 0.00486},
    "HHO-CTC": {"IAE": 0.45337, "ITAE": 0.07666, "ISE": 0.29004, "ITSE": 0.00492},
    "MO-CTC": {"IAE": 0.45337, "ITAE": 0.076198, "ISE": 0.28802, "ITSE": 0.00486},
    "SBO-CTC": {"IAE": 0.50303, "ITAE": 0.09532, "ISE": 0.31247, "ITSE": 0.00700},
    "TSO-CTC": {"IAE": 0.45561, "ITAE": 0.08517, "ISE": 0.29497, "ITSE": 0.00500},
    "TSO-MPC": {"IAE": 0.11608, "ITAE": 0.00561, "ISE": 0.06850, "ITSE": 8.38e-05},
}
_INDICES = ("IAE", "ITAE", "ISE", "ITSE")


def _pair(name: str, value, lo: float, hi: float, strict: bool) -> tuple[float, float]:
    try:
        a, b = (float(v) for v in value)
    except (TypeError, ValueError):
        raise ValueError(f"{name} must be two numbers (lo, hi); got {value!r}") from None
    if not (lo <= a < b <= hi) or (strict and a <= lo):
        raise ValueError(f"{name} must be two numbers with {lo} {'<' if strict else '<='} lo < hi <= {hi}; "
                         f"got {value!r}")
    return a, b


def _bounds(name: str, value, lowest: float) -> tuple[tuple[float, ...], tuple[float, ...]]:
    try:
        lo, hi = (tuple(float(v) for v in side) for side in value)
    except (TypeError, ValueError):
        raise ValueError(f"{name} must be (lower, upper), each 4 numbers; got {value!r}") from None
    if len(lo) != 4 or len(hi) != 4:
        raise ValueError(f"{name} must be (lower, upper), each 4 numbers; got {value!r}")
    if not all(math.isfinite(v) for v in lo + hi) or not all(lowest <= a < b for a, b in zip(lo, hi)):
        raise ValueError(f"{name} must be finite with {lowest} <= lower < upper in every coordinate; got {value!r}")
    return lo, hi


@dataclass(frozen=True)
class Protocol:
    """Every setting of the experiments of §4, the paper's stated ones and its open readings.

    The defaults are §4.1's settings and, where the paper is silent or ambiguous, the
    reading that reproduces its Table 1 best (``tsompc.readings.evaluate_readings``, the
    chapter "Tuning the controllers").  The defaults therefore describe the paper's
    simulator; :meth:`accurate_plant` is the same protocol on an accurate plant.

    Parameters
    ----------
    Ts : float
        Sampling period in s (0.01, §4.1).
    horizon : int
        Prediction horizon ``Hp`` of the MPC (10, §4.1).
    u_max : float
        Torque bound ``|u| <= u_max`` in N m (500, §4.1).
    duration : float
        Length of the unit-step responses that are tuned and measured, in s (5.0); the
        steady-state error of Eq 9 is read at its end.  The paper does not state it.
        Every design of Table 1 settles within 0.7 s, so its replays give the same
        numbers for any duration of 2 s or more; but a design that has not settled by the
        end has an undefined FoD (inf), and with 2 s that is 96 % of the CTC search box
        (300 random designs, chapter "Tuning the controllers"): a first population of 30
        is then entirely inf in about one trial in three (P = 0.33), and an optimizer that
        ranks by the values alone (GWO) never leaves it.  With 5 s a third of the box
        settles and such a start has probability ~1.5e-6.
    trajectory_duration : float
        Length of the Fourier-tracking runs of §4.3-4.4 in s (``4 pi``, one period of Eq 12).
    transient : float
        The Fourier runs start from rest away from the reference; their tracking errors
        are summarised after this time, in s (2.0, shorter than ``trajectory_duration``).
    integrator : {"euler", "dopri"}
        The plant (:class:`tsompc.plant.Plant`): ``"euler"`` (default, one forward-Euler
        step per sample: the simulator that reproduces Table 1's overshoots) or
        ``"dopri"`` (accurate adaptive integration under a zero-order hold).
    discretization : {"euler", "zoh", "paper", "paper-pinv-Ad"}
        Eq 3 in the MPC's prediction model (:func:`tsompc.lpv.discretize`); default
        ``"euler"``, the reading under which Table 1's MPC settling times are reproduced
        on the Euler plant (the MPC then predicts that plant exactly over one sample).
    weight_reading : {"swapped", "as-printed"}
        Which of the paper's ``Q1, Q2`` weights the angles (:func:`tsompc.mpc.paper_weights`);
        "swapped" (Q2 the angles): as printed, Table 1's optimum does not move the arm.
    gain_reading : {"swapped", "as-printed"}
        How Table 1's printed gain names map to ``kp, kd`` (:func:`tsompc.ctc.table1_gains`);
        "swapped": as printed, no CTC of Table 1 rises within 2 s.
    settling_band : float
        Relative half-width of the settling band (0.02).
    rise_limits : (float, float)
        Rise limits as fractions of the set point; default (0.0, 0.9): the rise time is
        the time to reach 90 % (with (0.1, 0.9) the replayed FoDs of Table 1 are too large
        by 0.078 on average, 0.08 to 0.10 for the CTCs; chapter "Tuning the controllers").
    settling_convention : {"last-outside", "first-inside"}
        Which sample dates the settling: the last one outside the band (default; Table 1's
        times are one sample before ``step_info``'s) or the first one after it
        (``control.step_info``).
    overshoot_unit : {"fraction", "percent"}
        Unit of the overshoot inside Eq 9 ("fraction": with % every FoD of Table 1
        would exceed 1.3).
    eta : float
        Exponential factor of Eq 9 (0.6932).
    fod_links : {"sum", "mean"}
        How the FoD combines the two links: "sum" (Eq 9 as printed, default) or "mean".
    index_rule : {"trapezoid", "rectangle", "simpson"}
        Quadrature of the error indices of Eq 10 (:func:`tsompc.metrics.error_indices`).
    index_combine : {"sum", "mean"}
        How Table 2's single number per controller combines the joints ("sum").
    itse : {"(t*e)^2", "t*e^2"}
        Reading of the ITSE of Eq 10 (:func:`tsompc.metrics.error_indices`); default
        ``"(t*e)^2"``, ``int (t e)^2 dt``: the reading that reproduces Table 2's ITSE
        (the tuned TSO-MPC 8.34e-5 against the paper's 8.38e-5; ``int t e^2 dt`` as
        printed in Eq 10 gives about 20 times the paper's values, chapter "Set-point tracking").
    n_agents, n_iter, trials : int
        Search agents (30), iterations (50) and independent trials (6) of every
        optimizer (§4.1).
    std_ddof : int
        Delta degrees of freedom of the standard deviation of the trials' FoD (1, the
        sample standard deviation, as MATLAB's ``std``).
    mpc_bounds : (lower, upper)
        Search box of ``(Q1, Q2, R1, R2)``: ``0.1 <= Q1, Q2 <= 50``, ``0 <= R1, R2 <= 50`` (§4.1).
    ctc_bounds : (lower, upper)
        Search box of ``(kp1, kd1, kp2, kd2)``; the paper gives none.  Default
        ``[0.1, 50]`` for every gain, the MPC's box for its state weights.  The reported
        optima are consistent with an upper bound of 50 but do not pin it: the largest
        printed proportional gain is 49.88, and only two of five per link lie between
        48.4 and 49.9 (chapter "Tuning the controllers").  Gains must be positive for the
        error law ``e'' + kd e' + kp e = 0`` to converge.
    root_seed : int
        Root of every trial's seed (:func:`trial_seed`); default 2022.
    fourier : dict
        Coefficients of Eq 12 for §4.3 (:data:`tsompc.trajectories.PAPER_FOURIER`).
    robustness_error : float
        Relative error of the plant's link lengths and masses in §4.4 (0.5: +-50 %).
    ctc_u_max : float or None
        Torque limit of the CTC in N m (:class:`~tsompc.ctc.ComputedTorque`'s ``u_max``);
        default None, unbounded as in the paper (whose CTC designs stay within 13 N m on the
        step). The fair comparison (:mod:`tsompc.fair`) sets it to ``u_max``, the MPC's bound.
        Left out of :meth:`to_dict` (and so of :func:`config_id`) when None, so that the
        paper's protocol keeps its identity.
    """

    Ts: float = 0.01
    horizon: int = 10
    u_max: float = 500.0
    duration: float = 5.0
    trajectory_duration: float = 4.0 * math.pi
    transient: float = 2.0
    integrator: str = "euler"
    discretization: str = "euler"
    weight_reading: str = "swapped"
    gain_reading: str = "swapped"
    settling_band: float = 0.02
    rise_limits: tuple = (0.0, 0.9)
    settling_convention: str = "last-outside"
    overshoot_unit: str = "fraction"
    eta: float = ETA
    fod_links: str = "sum"
    index_rule: str = "trapezoid"
    index_combine: str = "sum"
    itse: str = "(t*e)^2"
    n_agents: int = 30
    n_iter: int = 50
    trials: int = 6
    std_ddof: int = 1
    mpc_bounds: tuple = ((0.1, 0.1, 0.0, 0.0), (50.0, 50.0, 50.0, 50.0))
    ctc_bounds: tuple = ((0.1, 0.1, 0.1, 0.1), (50.0, 50.0, 50.0, 50.0))
    root_seed: int = 2022
    fourier: dict = field(default_factory=lambda: {k: (np.asarray(v).tolist() if k != "wf" else v)
                                                   for k, v in PAPER_FOURIER.items()}, hash=False)
    robustness_error: float = 0.5
    ctc_u_max: float | None = None

    def __post_init__(self):
        s = object.__setattr__
        if self.ctc_u_max is not None:
            s(self, "ctc_u_max", positive_scalar("ctc_u_max", self.ctc_u_max))
        for name in ("Ts", "u_max", "duration", "trajectory_duration", "eta"):
            s(self, name, positive_scalar(name, getattr(self, name)))
        s(self, "transient", positive_scalar("transient", self.transient))
        if self.transient >= self.trajectory_duration:
            raise ValueError(f"transient must be shorter than trajectory_duration = {self.trajectory_duration}; "
                             f"got {self.transient}")
        for name, minimum in (("horizon", 1), ("n_agents", 2), ("n_iter", 1), ("trials", 1)):
            s(self, name, positive_int(name, getattr(self, name), minimum=minimum))
        if self.root_seed is None or isinstance(self.root_seed, bool) or not isinstance(self.root_seed, (int, np.integer)) \
                or self.root_seed < 0:
            raise ValueError(f"root_seed must be an integer >= 0; got {self.root_seed!r}")
        s(self, "root_seed", int(self.root_seed))
        if self.std_ddof not in (0, 1):
            raise ValueError(f"std_ddof must be 0 or 1; got {self.std_ddof!r}")
        choices = {"integrator": INTEGRATORS, "discretization": DISCRETIZATIONS,
                   "weight_reading": WEIGHT_READINGS, "gain_reading": GAIN_READINGS,
                   "settling_convention": SETTLING_CONVENTIONS, "overshoot_unit": OVERSHOOT_UNITS,
                   "fod_links": FOD_LINKS, "index_rule": INTEGRATION_RULES, "index_combine": ("sum", "mean"),
                   "itse": ITSE_READINGS}
        for name, allowed in choices.items():
            if getattr(self, name) not in allowed:
                raise ValueError(f"{name} must be one of {allowed}; got {getattr(self, name)!r}")
        band = positive_scalar("settling_band", self.settling_band)
        if band >= 1.0:
            raise ValueError(f"settling_band must be a number in (0, 1); got {self.settling_band!r}")
        s(self, "settling_band", band)
        s(self, "rise_limits", _pair("rise_limits", self.rise_limits, 0.0, 1.0, strict=False))
        s(self, "mpc_bounds", _bounds("mpc_bounds", self.mpc_bounds, 0.0))
        if min(self.mpc_bounds[0][:2]) <= 0.0:
            raise ValueError(f"mpc_bounds must keep Q1, Q2 > 0 (the MPC's state weights); got {self.mpc_bounds!r}")
        s(self, "ctc_bounds", _bounds("ctc_bounds", self.ctc_bounds, 0.0))
        err = positive_scalar("robustness_error", self.robustness_error)
        if err >= 1.0:
            raise ValueError(f"robustness_error must be a number in (0, 1); got {self.robustness_error!r}")
        s(self, "robustness_error", err)
        if not isinstance(self.fourier, dict) or set(self.fourier) != {"a", "b", "q0", "wf"}:
            raise ValueError(f"fourier must be a dict with the keys a, b, q0, wf; got {self.fourier!r}")
        fourier(**self.fourier)                       # validates the coefficients
        s(self, "fourier", {k: (np.asarray(v, dtype=float).tolist() if k != "wf" else float(v))
                            for k, v in self.fourier.items()})

    # -- variants -------------------------------------------------------------------------
    def replace(self, **changes) -> "Protocol":
        """A copy with some fields changed (validated again)."""
        return replace(self, **changes)

    def accurate_plant(self) -> "Protocol":
        """The same protocol on the physically accurate simulator.

        The plant integrates Eq 1 accurately inside each zero-order-hold sample
        (``integrator="dopri"``) and the MPC predicts with the exact zero-order-hold
        discretisation of Eq 2 (``discretization="zoh"``); the metric conventions are
        kept, so that only the physics changes.
        """
        return self.replace(integrator="dopri", discretization="zoh")

    def to_dict(self) -> dict:
        """The fields as JSON-compatible values."""
        out = asdict(self)
        out["rise_limits"] = list(self.rise_limits)
        out["mpc_bounds"] = [list(b) for b in self.mpc_bounds]
        out["ctc_bounds"] = [list(b) for b in self.ctc_bounds]
        if out["ctc_u_max"] is None:
            del out["ctc_u_max"]
        return out

    # -- factories --------------------------------------------------------------------------
    def plant(self, arm=None) -> Plant:
        """The plant of this protocol: one arm (default nominal) or one arm per loop."""
        return Plant(TwoLinkArm() if arm is None else arm, Ts=self.Ts, integrator=self.integrator)

    def mpc(self, params, arm=None) -> CondensedMPC:
        """The LPV-MPC for the paper's parameters ``params`` (m, 4) = ``(Q1, Q2, R1, R2)``.

        A failed solve gives a NaN torque, reported as a diverged loop (``on_failure="nan"``).
        """
        P = _params("params", params)
        Q, R = paper_weights(P[:, 0], P[:, 1], P[:, 2], P[:, 3], reading=self.weight_reading)
        return CondensedMPC(Q, R, arm=TwoLinkArm() if arm is None else arm, horizon=self.horizon, Ts=self.Ts,
                            u_max=self.u_max, discretization=self.discretization, on_failure="nan")

    def ctc(self, params, arm=None) -> ComputedTorque:
        """The computed-torque controller for ``params`` (m, 4) = ``(kp1, kd1, kp2, kd2)``."""
        P = _params("params", params)
        return ComputedTorque(TwoLinkArm() if arm is None else arm, kp=P[:, [0, 2]], kd=P[:, [1, 3]],
                              u_max=self.ctc_u_max)

    def bounds(self, kind: str) -> tuple[np.ndarray, np.ndarray]:
        """Search box ``(lb, ub)`` of the ``"mpc"`` or ``"ctc"`` parameters."""
        b = {"mpc": self.mpc_bounds, "ctc": self.ctc_bounds}.get(kind)
        if b is None:
            raise ValueError(f"kind must be 'mpc' or 'ctc'; got {kind!r}")
        return np.array(b[0]), np.array(b[1])


def _params(name: str, value) -> np.ndarray:
    p = np.asarray(value, dtype=float)
    if p.ndim == 1:
        p = p[None, :]
    if p.ndim != 2 or p.shape[1] != 4:
        raise ValueError(f"{name} has the wrong shape; expected (4,) or (m, 4), got {np.shape(value)}")
    return np.ascontiguousarray(p)


def config_id(protocol: Protocol) -> str:
    """A short hash (12 hex digits) of the protocol's fields, stamped on result tables."""
    text = json.dumps(protocol.to_dict(), sort_keys=True)
    return hashlib.sha256(text.encode()).hexdigest()[:12]


def trial_seed(root_seed: int, controller: str, trial: int) -> int:
    """The integer seed of ``trial`` of ``controller``: ``SeedSequence(root_seed, spawn_key=(i, trial))``.

    ``i`` is the controller's position in :data:`CONTROLLERS`, so a seed does not depend
    on which other trials are run.
    """
    if controller not in CONTROLLERS:
        raise ValueError(f"controller must be one of {tuple(CONTROLLERS)}; got {controller!r}")
    trial = positive_int("trial", trial, minimum=0)
    i = list(CONTROLLERS).index(controller)
    ss = np.random.SeedSequence(int(root_seed), spawn_key=(i, trial))
    return int(ss.generate_state(1, np.uint32)[0])


# ------------------------------------------------------------------------------------------
# Measuring responses under the protocol's conventions
def measure(resp: Response, protocol: Protocol, reference=1.0) -> StepMetrics:
    """Step metrics of every loop and joint of ``resp`` (shape (P, 2)) under ``protocol``.

    :func:`tsompc.metrics.step_metrics` with the protocol's band, rise limits and
    settling convention.
    """
    return step_metrics(resp.t, resp.q, reference, axis=1, settling_band=protocol.settling_band,
                        rise_limits=protocol.rise_limits, settling_convention=protocol.settling_convention)


def demerit(resp: Response, protocol: Protocol, metrics: StepMetrics | None = None) -> np.ndarray:
    """The FoD (Eq 9, :func:`tsompc.metrics.fod`) of every loop of a unit-step response, (P,).

    Links summed (Eq 9) or averaged (``protocol.fod_links``); inf for a diverged loop or
    an undefined metric.
    """
    m = measure(resp, protocol) if metrics is None else metrics
    terms = fod(m, eta=protocol.eta, overshoot_unit=protocol.overshoot_unit, joint_axis=None,
                diverged=np.asarray(resp.stopped)[:, None])
    return terms.sum(axis=-1) if protocol.fod_links == "sum" else terms.mean(axis=-1)


def closed_loop(controller, plant: Plant, reference: Trajectory, duration: float, x0=None, noise=None,
                disturbance=None) -> Response:
    """Simulate a closed loop: an MPC through its compiled loop, anything else through Python.

    :meth:`tsompc.condensed.CondensedMPC.simulate` gives the result of
    :func:`tsompc.closed_loop.simulate` for both integrators of :class:`~tsompc.plant.Plant`
    (``tests/test_experiments.py`` checks it on the Euler plant, which it did not always
    honour) and hands runs with measurement ``noise`` or a ``disturbance``
    (:mod:`tsompc.disturbances`) to the reference loop itself; every other controller goes
    through :func:`tsompc.closed_loop.simulate`.
    """
    if isinstance(controller, CondensedMPC):
        return controller.simulate(plant, reference, duration=duration, x0=x0, noise=noise, disturbance=disturbance)
    return simulate(controller, plant, reference, duration=duration, x0=x0, noise=noise, disturbance=disturbance)


# ------------------------------------------------------------------------------------------
# Objectives and tuning
def mpc_objective(protocol: Protocol):
    """The FoD of MPC designs as a population-vectorised function ``f(X (m, 4)) -> (m,)``.

    ``X`` holds ``(Q1, Q2, R1, R2)`` per row; all m closed loops are simulated together on
    the unit step of both joints for ``protocol.duration`` seconds.
    """
    plant, ref = protocol.plant(), step()

    def f(X):
        return demerit(closed_loop(protocol.mpc(X), plant, ref, protocol.duration), protocol)

    return f


def ctc_objective(protocol: Protocol):
    """The FoD of CTC designs as a population-vectorised function ``f(X (m, 4)) -> (m,)``.

    ``X`` holds ``(kp1, kd1, kp2, kd2)`` per row (see :data:`CTC_PARAMETERS`).
    """
    plant, ref = protocol.plant(), step()

    def f(X):
        return demerit(closed_loop(protocol.ctc(X), plant, ref, protocol.duration), protocol)

    return f


def tune(controller: str, optimizer: str, protocol: Protocol, seed: int):
    """One tuning run: minimise the FoD of ``controller`` ("mpc" or "ctc") with ``optimizer``.

    Parameters
    ----------
    controller : {"mpc", "ctc"}
    optimizer : str
        A name of :data:`tsompc.optim.OPTIMIZERS` (``tso``, ``gwo``, ``hho``, ``mo``, ``sbo``, ...).
    protocol : Protocol
        Budget (``n_agents``, ``n_iter``), search box and every reading.
    seed : int
        Seed of the optimizer's generator.

    Returns
    -------
    scipy.optimize.OptimizeResult
        From :func:`tsompc.optim.minimize`: ``x`` (the 4 parameters), ``f`` (its FoD),
        ``history`` (best FoD after each iteration), ``history_nfev``, ``n_evals``, ...
    """
    from .optim import minimize

    if controller not in ("mpc", "ctc"):
        raise ValueError(f"controller must be 'mpc' or 'ctc'; got {controller!r}")
    f = mpc_objective(protocol) if controller == "mpc" else ctc_objective(protocol)
    lb, ub = protocol.bounds(controller)
    return minimize(optimizer, f, lb, ub, n_agents=protocol.n_agents, n_iter=protocol.n_iter, seed=seed)


@dataclass(frozen=True)
class TrialResult:
    """One tuning trial of one controller of Table 1.

    Attributes
    ----------
    controller : str
        A key of :data:`CONTROLLERS`, e.g. ``"TSO-MPC"``.
    trial : int
    seed : int
        The optimizer's seed (:func:`trial_seed`).
    x : ndarray, shape (4,)
        Best parameters (:data:`MPC_PARAMETERS` or :data:`CTC_PARAMETERS`).
    fod : float
        Their FoD.
    history : ndarray
        Best FoD after each iteration (Figure 2).
    history_nfev : ndarray of int
        Objective evaluations made by the end of each iteration.
    n_evals : int
        Evaluations in total.
    """

    controller: str
    trial: int
    seed: int
    x: np.ndarray
    fod: float
    history: np.ndarray
    history_nfev: np.ndarray
    n_evals: int


def _run_trial(protocol: Protocol, controller: str, trial: int) -> TrialResult:
    kind, optimizer = CONTROLLERS[controller]
    seed = trial_seed(protocol.root_seed, controller, trial)
    res = tune(kind, optimizer, protocol, seed)
    return TrialResult(controller, trial, seed, np.asarray(res.x, dtype=float), float(res.f),
                       np.asarray(res.history, dtype=float), np.asarray(res.history_nfev, dtype=int),
                       int(res.n_evals))


def run_trials(protocol: Protocol, controllers=None, *, jobs: int = 1, backend: str = "loky",
               scheduler: str | None = None, progress: bool = False) -> list[TrialResult]:
    """Tune every controller ``protocol.trials`` times, trials in parallel through joblib.

    Parameters
    ----------
    protocol : Protocol
    controllers : sequence of str, optional
        Keys of :data:`CONTROLLERS` (default all six).
    jobs, backend, scheduler : optional
        The engine of :mod:`tsompc.runner`: ``jobs`` workers (default 1: in this process; -1 all
        cores), ``backend`` loky (default), threading or dask, ``scheduler`` a dask scheduler's
        address (default: a LocalCluster); the result does not depend on them.
    progress : bool, optional
        Show a tqdm bar of completed trials on stderr (default False).

    Returns
    -------
    list of TrialResult
        Sorted by controller (in :data:`CONTROLLERS` order) and trial, whatever order the
        workers finished in.
    """
    from tqdm.auto import tqdm

    names = list(CONTROLLERS) if controllers is None else list(controllers)
    for name in names:
        if name not in CONTROLLERS:
            raise ValueError(f"controllers must be names of {tuple(CONTROLLERS)}; got {name!r}")
    from functools import partial

    from .runner import check_engine, execute

    jobs = check_engine(backend, jobs, scheduler)
    # the MPC trials cost several times a CTC trial: start them first, to balance the workers
    tasks = sorted(((name, j) for name in names for j in range(protocol.trials)),
                   key=lambda t: CONTROLLERS[t[0]][0] != "mpc")
    results = []
    with tqdm(total=len(tasks), desc="tuning", unit="trial", file=sys.stderr, disable=not progress) as bar:
        for _, r in execute(partial(_run_trial, protocol), tasks, jobs=jobs, backend=backend, scheduler=scheduler):
            results.append(r)
            bar.update()
    order = {name: i for i, name in enumerate(CONTROLLERS)}
    return sorted(results, key=lambda r: (order[r.controller], r.trial))


# ------------------------------------------------------------------------------------------
# Tables
def _kind(controller: str) -> str:
    if controller.endswith("-MPC"):
        return "mpc"
    if controller.endswith("-CTC"):
        return "ctc"
    raise ValueError(f"controller names end in '-MPC' or '-CTC'; got {controller!r}")


def _param_row(controller: str, x) -> dict:
    names = MPC_PARAMETERS if _kind(controller) == "mpc" else CTC_PARAMETERS
    row = {p: np.nan for p in PARAMETERS}
    row.update(zip(names, (float(v) for v in x)))
    return row


def _stamp(df: pd.DataFrame, protocol: Protocol) -> pd.DataFrame:
    df = df.copy()
    df["tsompc_version"] = __version__
    df["config_id"] = config_id(protocol)
    df["root_seed"] = protocol.root_seed
    return df


def trials_frame(trials: list[TrialResult], protocol: Protocol | None = None) -> pd.DataFrame:
    """One row per trial: controller, trial, seed, fod, n_evals and the best parameters."""
    rows = [{"controller": r.controller, "trial": r.trial, "seed": r.seed, "fod": r.fod, "n_evals": r.n_evals,
             **_param_row(r.controller, r.x)} for r in trials]
    df = pd.DataFrame(rows, columns=["controller", "trial", "seed", "fod", "n_evals", *PARAMETERS])
    return df if protocol is None else _stamp(df, protocol)


def convergence(trials: list[TrialResult]) -> pd.DataFrame:
    """The convergence histories (Figure 2), tidy: controller, trial, seed, iteration, n_evals, best_fod."""
    rows = []
    for r in trials:
        for i, (f, n) in enumerate(zip(r.history, r.history_nfev), start=1):
            rows.append((r.controller, r.trial, r.seed, i, int(n), float(f)))
    return pd.DataFrame(rows, columns=["controller", "trial", "seed", "iteration", "n_evals", "best_fod"])


def paper_designs(protocol: Protocol | None = None, trial_and_error: bool = True) -> pd.DataFrame:
    """The paper's reported optimal parameters of each controller (and the trial-and-error point).

    CTC gains are mapped from Table 1's printed names by ``protocol.gain_reading``.
    Columns: controller, point (``"paper optimum"`` or ``"trial and error"``), the parameters.
    """
    protocol = Protocol() if protocol is None else protocol
    rows = []
    for name in CONTROLLERS:
        if _kind(name) == "ctc":
            kp, kd = table1_gains(name, reading=protocol.gain_reading)
            x = (kp[0], kd[0], kp[1], kd[1])
        else:
            x = tuple(PAPER_TABLE1_MPC[name][p] for p in MPC_PARAMETERS)
        rows.append({"controller": name, "point": "paper optimum", **_param_row(name, x)})
    if trial_and_error:
        x = tuple(PAPER_TRIAL_AND_ERROR[p] for p in MPC_PARAMETERS)
        rows.append({"controller": "TSO-MPC", "point": "trial and error", **_param_row("TSO-MPC", x)})
    return pd.DataFrame(rows)


def step_responses(designs: pd.DataFrame, protocol: Protocol, arm=None) -> dict[int, Response]:
    """Unit-step responses of the designs (rows of ``designs``), one Response per row.

    The MPC rows are simulated as one population and the CTC rows as another.
    """
    return _responses(designs, protocol, step(), protocol.duration, arm)


def _responses(designs, protocol, reference, duration, arm=None) -> dict[int, Response]:
    if "controller" not in designs:
        raise ValueError("designs must have a 'controller' column and the parameter columns")
    kinds = [_kind(c) for c in designs["controller"]]
    out = {}
    for kind in ("mpc", "ctc"):
        rows = [i for i, k in enumerate(kinds) if k == kind]
        if not rows:
            continue
        cols = list(MPC_PARAMETERS if kind == "mpc" else CTC_PARAMETERS)
        missing = [c for c in cols if c not in designs]
        if missing:
            raise ValueError(f"designs lack the parameter columns {missing}")
        X = designs.iloc[rows][cols].to_numpy(float)
        if not np.all(np.isfinite(X)):
            raise ValueError(f"designs hold a non-finite {kind.upper()} parameter")
        ctrl = protocol.mpc(X, arm) if kind == "mpc" else protocol.ctc(X, arm)
        resp = closed_loop(ctrl, protocol.plant(), reference, duration)
        for p, i in enumerate(rows):
            out[i] = _select(resp, [p])
    return out


def _select(resp: Response, rows) -> Response:
    return resp.select(rows)


def evaluate(designs: pd.DataFrame, protocol: Protocol, responses: dict[int, Response] | None = None) -> pd.DataFrame:
    """Step metrics, FoD and error indices of each design on the unit step.

    Returns ``designs`` with the columns fod, ts_link1, ts_link2, os_link1, os_link2 (%),
    tr_link1, tr_link2, ess_link1, ess_link2, diverged, IAE, ITAE, ISE, ITSE added.
    """
    responses = step_responses(designs, protocol) if responses is None else responses
    rows = []
    for i in range(len(designs)):
        r = responses[i]
        m = measure(r, protocol)
        ix = error_indices(r.t, r.error[0], axis=0, joint_axis=1, combine=protocol.index_combine,
                           rule=protocol.index_rule, itse=protocol.itse)
        rows.append({"fod": float(demerit(r, protocol, m)[0]),
                     "ts_link1": m.settling_time[0, 0], "ts_link2": m.settling_time[0, 1],
                     "os_link1": m.overshoot[0, 0], "os_link2": m.overshoot[0, 1],
                     "tr_link1": m.rise_time[0, 0], "tr_link2": m.rise_time[0, 1],
                     "ess_link1": m.steady_state_error[0, 0], "ess_link2": m.steady_state_error[0, 1],
                     "diverged": bool(r.diverged[0]),
                     "IAE": float(ix.iae), "ITAE": float(ix.itae), "ISE": float(ix.ise), "ITSE": float(ix.itse)})
    return pd.concat([designs.reset_index(drop=True), pd.DataFrame(rows)], axis=1)


def table1(trials: list[TrialResult], protocol: Protocol) -> pd.DataFrame:
    """Table 1: per controller the FoD's mean and standard deviation over the trials, the best
    trial's parameters, and their settling times (s) and overshoots (%) per link.

    A trial that never found a design with a finite FoD makes ``fod_mean`` inf and
    ``fod_std`` NaN; ``n_failed`` counts such trials.

    Columns: controller, fod_mean, fod_std, fod_best, best_trial, n_trials, n_failed, the parameters
    (:data:`PARAMETERS`), ts_link1, ts_link2, os_link1, os_link2, and the stamps
    tsompc_version, config_id, root_seed.
    """
    df = trials_frame(trials)
    rows = []
    for name in [c for c in CONTROLLERS if c in set(df["controller"])]:
        g = df[df["controller"] == name]
        best = g.loc[g["fod"].idxmin()] if np.isfinite(g["fod"]).any() else g.iloc[0]
        values = g["fod"].to_numpy(float)
        finite = np.all(np.isfinite(values)) and values.size > protocol.std_ddof
        std = float(np.std(values, ddof=protocol.std_ddof)) if finite else np.nan
        rows.append({"controller": name, "fod_mean": float(g["fod"].mean()), "fod_std": std,
                     "fod_best": float(best["fod"]), "best_trial": int(best["trial"]), "n_trials": len(g),
                     "n_failed": int((~np.isfinite(values)).sum()),
                     **{p: best[p] for p in PARAMETERS}})
    out = pd.DataFrame(rows)
    ev = evaluate(out[["controller", *PARAMETERS]], protocol)
    for c in ("ts_link1", "ts_link2", "os_link1", "os_link2"):
        out[c] = ev[c]
    return _stamp(out, protocol)


def replay(protocol: Protocol, designs: pd.DataFrame | None = None) -> pd.DataFrame:
    """The paper's reported parameters (and the trial-and-error point) simulated here.

    Columns: controller, point, the parameters, fod, ts/os/tr/ess per link, diverged,
    IAE, ITAE, ISE, ITSE, and the stamps.  ``fod_mean`` repeats ``fod`` (one run) and
    ``fod_std`` is NaN, so that the table has Table 1's columns.
    """
    designs = paper_designs(protocol) if designs is None else designs
    ev = evaluate(designs, protocol)
    ev.insert(2, "fod_mean", ev["fod"])
    ev.insert(3, "fod_std", np.nan)
    return _stamp(ev, protocol)


def table2(designs: pd.DataFrame, protocol: Protocol) -> pd.DataFrame:
    """Table 2: IAE, ITAE, ISE and ITSE (Eq 10) of each design's unit-step response.

    Integrated over ``protocol.duration`` by ``protocol.index_rule`` and combined over the
    joints by ``protocol.index_combine``.  Columns: controller, IAE, ITAE, ISE, ITSE, stamps.
    """
    ev = evaluate(designs[["controller", *PARAMETERS]], protocol)
    return _stamp(ev[["controller", *_INDICES]], protocol)


def compare_with_paper(ours: pd.DataFrame, paper: str = "table1") -> pd.DataFrame:
    """Paper versus ours, one row per number: controller, quantity, paper, ours, difference.

    ``paper="table1"`` compares fod_mean, fod_std (when present), ts and os per link with
    Table 1 (for a replay table, whose fod_std is NaN, only the FoD mean); ``"table2"``
    compares the four indices with Table 2.
    """
    rows = []
    for _, r in ours.iterrows():
        name = r["controller"]
        if paper == "table1":
            p = PAPER_TABLE1[name]
            pairs = [("FoD mean", p["fod"], r["fod_mean"])]
            if "fod_std" in r and np.isfinite(r["fod_std"]):
                pairs.append(("FoD std", p["fod_std"], r["fod_std"]))
            pairs += [("ts link 1 (s)", p["settling_time"][0], r["ts_link1"]),
                      ("ts link 2 (s)", p["settling_time"][1], r["ts_link2"]),
                      ("os link 1 (%)", p["overshoot"][0], r["os_link1"]),
                      ("os link 2 (%)", p["overshoot"][1], r["os_link2"])]
        elif paper == "table2":
            pairs = [(k, PAPER_TABLE2[name][k], r[k]) for k in _INDICES]
        else:
            raise ValueError(f"paper must be 'table1' or 'table2'; got {paper!r}")
        for q, a, b in pairs:
            rows.append({"controller": name, "quantity": q, "paper": float(a), "ours": float(b),
                         "difference": float(b) - float(a)})
    return pd.DataFrame(rows)


# ------------------------------------------------------------------------------------------
# Figures 3-7
def response_frame(resp: Response, **labels) -> pd.DataFrame:
    """A single-loop response as a tidy frame: the labels, t, joint, q, q_ref, error, u."""
    if resp.x.shape[0] != 1:
        raise ValueError(f"response_frame takes a single loop; got {resp.x.shape[0]}")
    K1 = resp.t.size
    u = np.vstack([resp.u[0], resp.u[0, -1:]])          # torques held: repeat the last for the last sample
    frames = []
    for j in range(2):
        frames.append(pd.DataFrame({**{k: v for k, v in labels.items()}, "t": resp.t, "joint": j + 1,
                                    "q": resp.q[0, :, j], "q_ref": resp.r[:, j], "error": resp.error[0, :, j],
                                    "u": u[:K1, j]}))
    return pd.concat(frames, ignore_index=True)


def _mpc_row(designs: pd.DataFrame, controller: str = "TSO-MPC") -> pd.DataFrame:
    d = designs[designs["controller"] == controller]
    if d.empty:
        raise ValueError(f"designs hold no row for {controller!r}")
    return d.iloc[[0]][["controller", *PARAMETERS]].reset_index(drop=True)


def fourier_tracking(designs: pd.DataFrame, protocol: Protocol, arm=None) -> Response:
    """TSO-MPC tracking the Fourier reference of Eq 12 from rest at zero (§4.3, Figures 4-5).

    The MPC previews ``horizon`` samples of the reference; the run lasts
    ``protocol.trajectory_duration``.  ``q_ref(0) = sum a + q0 != 0``: the arm starts
    away from the reference, as in the paper.
    """
    row = _mpc_row(designs)
    return _responses(row, protocol, fourier(**protocol.fourier), protocol.trajectory_duration, arm)[0]


def tracking_summary(resp: Response, after: float = 2.0) -> pd.DataFrame:
    """Per joint: largest and RMS tracking error after ``after`` s, final error, IAE over the run."""
    keep = resp.t >= after
    if not keep.any():
        raise ValueError(f"after must be at most the last sample time {resp.t[-1]}; got {after}")
    e = resp.error[0]
    ix = error_indices(resp.t, e, axis=0, joint_axis=1, combine=None)
    return pd.DataFrame({"joint": [1, 2], "max_abs_error": np.abs(e[keep]).max(axis=0),
                         "rms_error": np.sqrt((e[keep] ** 2).mean(axis=0)), "final_error": e[-1],
                         "IAE": ix.iae})


def robustness(designs: pd.DataFrame, protocol: Protocol) -> dict[tuple[str, str], Response]:
    """§4.4: the nominal TSO-MPC on plants with link-length or link-mass errors (Figures 6-7).

    For each parameter (``"length"``, ``"mass"``) and reference (``"step"``,
    ``"fourier"``) one population of three loops: the nominal plant, and the plant with
    that parameter scaled by ``1 + e`` and ``1 - e`` (``e = protocol.robustness_error``)
    while the controller keeps the nominal model.

    Returns
    -------
    dict
        ``(parameter, reference) -> Response`` of three loops, in the order of
        :func:`robustness_cases`.
    """
    row = _mpc_row(designs)
    X = row[list(MPC_PARAMETERS)].to_numpy(float)
    out = {}
    for parameter in ("length", "mass"):
        arms = [TwoLinkArm().perturbed(**{f"{parameter}_error": e}) for e in robustness_cases(protocol)]
        plant = Plant(arms, Ts=protocol.Ts, integrator=protocol.integrator)
        ctrl = protocol.mpc(np.repeat(X, len(arms), axis=0))
        for ref_name, ref, dur in (("step", step(), protocol.duration),
                                   ("fourier", fourier(**protocol.fourier), protocol.trajectory_duration)):
            out[(parameter, ref_name)] = closed_loop(ctrl, plant, ref, dur)
    return out


def robustness_cases(protocol: Protocol) -> tuple[float, float, float]:
    """The relative plant errors of §4.4: ``(0, +e, -e)``."""
    e = protocol.robustness_error
    return (0.0, e, -e)


def robustness_scan(designs: pd.DataFrame, protocol: Protocol, errors=None, where: str = "plant") -> pd.DataFrame:
    """Unit-step FoD, settling, overshoot and divergence of TSO-MPC against a range of errors.

    Parameters
    ----------
    designs : DataFrame
        Holds a ``"TSO-MPC"`` row with the parameters (the first is used).
    protocol : Protocol
    errors : array_like, optional
        Relative errors of the lengths or masses, each in (-1, 1) (default -0.5 to 0.5
        in steps of 0.05).
    where : {"plant", "model"}, optional
        Which side carries the error: the plant, with the controller keeping the nominal
        model (default, §4.4 as this book reads it), or the controller's model, with the
        nominal plant.

    Returns
    -------
    pandas.DataFrame
        One row per parameter (``"length"``, ``"mass"``) and error: where, diverged,
        fod, ts_link1/2, os_link1/2 (%), ess_link1/2.
    """
    if where not in ("plant", "model"):
        raise ValueError(f"where must be 'plant' or 'model'; got {where!r}")
    errors = np.round(np.linspace(-0.5, 0.5, 21), 12) if errors is None else np.asarray(errors, dtype=float)
    if errors.ndim != 1 or errors.size == 0 or not np.all((errors > -1.0) & (errors < 1.0)):
        raise ValueError(f"errors must be a non-empty 1-D array of numbers in (-1, 1); got {errors!r}")
    X = _mpc_row(designs)[list(MPC_PARAMETERS)].to_numpy(float)
    rows = []
    for parameter in ("length", "mass"):
        arms = [TwoLinkArm().perturbed(**{f"{parameter}_error": float(e)}) for e in errors]
        if where == "plant":
            ctrl, plant = protocol.mpc(np.repeat(X, errors.size, axis=0)), protocol.plant(arms)
        else:
            ctrl, plant = protocol.mpc(np.repeat(X, errors.size, axis=0), arm=arms), protocol.plant()
        resp = closed_loop(ctrl, plant, step(), protocol.duration)
        m = measure(resp, protocol)
        J = demerit(resp, protocol, m)
        for i, e in enumerate(errors):
            rows.append({"parameter": parameter, "where": where, "error": float(e), "diverged": bool(resp.diverged[i]),
                         "fod": J[i], "ts_link1": m.settling_time[i, 0], "ts_link2": m.settling_time[i, 1],
                         "os_link1": m.overshoot[i, 0], "os_link2": m.overshoot[i, 1],
                         "ess_link1": m.steady_state_error[i, 0], "ess_link2": m.steady_state_error[i, 1]})
    return pd.DataFrame(rows)


def robustness_summary(rob: dict, protocol: Protocol) -> pd.DataFrame:
    """Per parameter, error and joint: step settling time, overshoot, steady-state error and
    FoD, and the Fourier run's largest error after ``protocol.transient`` and final error."""
    rows = []
    for parameter in ("length", "mass"):
        st, fo = rob[(parameter, "step")], rob[(parameter, "fourier")]
        m = measure(st, protocol)
        J = demerit(st, protocol, m)
        for p, e in enumerate(robustness_cases(protocol)):
            tr = tracking_summary(_select(fo, [p]), after=protocol.transient)
            for j in range(2):
                rows.append({"parameter": parameter, "error": e, "joint": j + 1,
                             "step_ts": m.settling_time[p, j], "step_os": m.overshoot[p, j],
                             "step_ess": m.steady_state_error[p, j], "step_fod": J[p],
                             "step_diverged": bool(st.diverged[p]),
                             "fourier_max_abs_error": tr["max_abs_error"][j], "fourier_final_error": tr["final_error"][j],
                             "fourier_diverged": bool(fo.diverged[p])})
    return pd.DataFrame(rows)


def robustness_frame(rob: dict, protocol: Protocol) -> pd.DataFrame:
    """The responses of :func:`robustness` as one tidy frame (figure, parameter, error, reference, ...)."""
    frames = []
    for (parameter, ref_name), resp in rob.items():
        for p, e in enumerate(robustness_cases(protocol)):
            frames.append(response_frame(_select(resp, [p]), figure=6 if parameter == "length" else 7,
                                         parameter=parameter, error=e, reference=ref_name))
    return pd.concat(frames, ignore_index=True)


# ------------------------------------------------------------------------------------------
# Everything of §4 in one call
def reproduce(protocol: Protocol | None = None, *, jobs: int = 1, backend: str = "loky",
              scheduler: str | None = None, progress: bool = False) -> dict[str, pd.DataFrame]:
    """Run every experiment of §4 and return the result tables by file stem.

    Keys: ``table1``, ``table1_trials``, ``table1_replay`` (the paper's parameters and the
    trial-and-error point on the protocol's simulator and on the accurate plant, column
    ``simulator``), ``table2``, ``readings``, ``fig2_convergence``, ``fig3_step``,
    ``fig4_reference``, ``fig5_tracking``, ``fig6_7_robustness``, ``robustness_summary``,
    ``robustness_scan``, ``tracking_summary``.  Figures 3-7 use the best tuned parameters of Table 1.
    """
    from .readings import evaluate_readings

    protocol = Protocol() if protocol is None else protocol
    trials = run_trials(protocol, jobs=jobs, backend=backend, scheduler=scheduler, progress=progress)
    t1 = table1(trials, protocol)
    designs = t1[["controller", *PARAMETERS]]
    accurate = protocol.accurate_plant()
    rep = pd.concat([replay(protocol).assign(simulator="paper"), replay(accurate).assign(simulator="accurate")],
                    ignore_index=True)
    responses = step_responses(designs, protocol)
    fig3 = pd.concat([response_frame(responses[i], controller=c) for i, c in enumerate(designs["controller"])],
                     ignore_index=True)
    ref = fourier(**protocol.fourier)
    tref = np.arange(int(round(protocol.trajectory_duration / protocol.Ts)) + 1) * protocol.Ts
    q, qd, qdd = ref(tref)
    fig4 = pd.concat([pd.DataFrame({"t": tref, "joint": j + 1, "q_ref": q[:, j], "qd_ref": qd[:, j],
                                    "qdd_ref": qdd[:, j]}) for j in range(2)], ignore_index=True)
    tracking = fourier_tracking(designs, protocol)
    rob = robustness(designs, protocol)
    return {
        "table1": t1,
        "table1_trials": trials_frame(trials, protocol),
        "table1_replay": rep,
        "table2": table2(designs, protocol),
        "readings": _stamp(evaluate_readings(protocol), protocol),
        "fig2_convergence": convergence(trials),
        "fig3_step": fig3,
        "fig4_reference": fig4,
        "fig5_tracking": response_frame(tracking, controller="TSO-MPC"),
        "tracking_summary": _stamp(tracking_summary(tracking, after=protocol.transient), protocol),
        "fig6_7_robustness": robustness_frame(rob, protocol),
        "robustness_scan": _stamp(pd.concat([robustness_scan(designs, protocol, where=w) for w in ("plant", "model")],
                                            ignore_index=True), protocol),
        "robustness_summary": _stamp(robustness_summary(rob, protocol), protocol),
    }
