"""The protocol of §4 and what every experiment is built from: designs, controllers, measures, objectives.

    protocol = Protocol()                          # §4.1 and the paper's readings
    f = mpc_objective(protocol)                    # FoD of a population of (Q1, Q2, R1, R2)
    ctrl = protocol.controller("ctc", X)           # the controller of designs X (m, 4)
    ctrl = design_controller(paper_designs(), "TSO-MPC", protocol)   # a named design row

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

**Designs.**  A design is a controller kind (:data:`KINDS`: ``"mpc"`` or ``"ctc"``) and four
parameters (:data:`KIND_PARAMETERS`); a table of designs has a ``controller`` column (a name
ending in ``-MPC`` or ``-CTC``, :func:`controller_kind`) and the :data:`PARAMETER_COLUMNS`
(NaN where a kind has no such parameter, :func:`parameter_row`).  The one factory from
parameters to a controller is :meth:`Protocol.controller` (:meth:`Protocol.mpc`,
:meth:`Protocol.ctc`); from a named row of a design table, :func:`design_params` and
:func:`design_controller`.

**Objectives.**  Candidates are evaluated a population at a time: an objective of
:func:`fod_objective` (:func:`mpc_objective`, :func:`ctc_objective`) takes an (m, 4) array
of candidate parameters and returns their m figures of demerit from one closed-loop
simulation of all m loops.  The equations live elsewhere (Eq 9 in
:func:`tsompc.metrics.fod`, Eq 10 in :func:`tsompc.metrics.error_indices`, the controllers
in :mod:`tsompc.condensed` and :mod:`tsompc.ctc`); this module only wires them together.

**Seeds.**  The trial ``j`` of the controller at position ``i`` of
:data:`tsompc.paper.TABLE1_CONTROLLERS` is tuned with the integer seed drawn from
``SeedSequence(root_seed, spawn_key=(i, j))`` (:func:`trial_seed`), independent of which
other trials run, in what order, or on how many workers.
"""

from __future__ import annotations

import hashlib
import json
import math
from dataclasses import asdict, dataclass, field, replace

import numpy as np
import pandas as pd

from . import __version__
from ._validation import check_samples, finite_array, positive_int, positive_scalar, sample_time
from .arm import TwoLinkArm
from .closed_loop import Response, simulate
from .condensed import CondensedMPC
from .ctc import GAIN_READINGS, SATURATIONS, ComputedTorque, table1_gains
from .lpv import DISCRETIZATIONS
from .metrics import ETA, ITSE_READINGS, OVERSHOOT_UNITS, INTEGRATION_RULES, StepMetrics, fod, step_metrics
from .metrics import SETTLING_CONVENTIONS
from .mpc import WEIGHT_READINGS, paper_weights
from .paper import PAPER_FOURIER, PAPER_TABLE1_MPC, PAPER_TRIAL_AND_ERROR, TABLE1_CONTROLLERS
from .plant import INTEGRATORS, Plant
from .trajectories import Trajectory, fourier, step

__all__ = [
    "Protocol", "KINDS", "MPC_PARAMETERS", "CTC_PARAMETERS", "KIND_PARAMETERS", "PARAMETER_COLUMNS",
    "SETTLING_CONVENTIONS", "FOD_LINKS", "config_id", "stamp", "trial_seed", "measure", "demerit", "closed_loop",
    "fod_objective", "mpc_objective", "ctc_objective", "controller_kind", "parameter_row", "design_params",
    "design_controller", "paper_designs",
]

#: The two kinds of controller: the LPV-MPC and the computed-torque controller.
KINDS = ("mpc", "ctc")

#: The MPC's tuning parameters (§4.1), in the paper's names; ``Protocol.weight_reading``
#: says which of Q1, Q2 weights the angles.
MPC_PARAMETERS = ("Q1", "Q2", "R1", "R2")
#: The CTC's tuning parameters: the proportional gain ``kp`` (1/s^2) and the derivative
#: gain ``kd`` (1/s) of each joint, in the physical meaning of :class:`tsompc.ctc.ComputedTorque`
#: (Table 1 prints them under each other's name, see ``Protocol.gain_reading``).
CTC_PARAMETERS = ("kp1", "kd1", "kp2", "kd2")
#: All parameter columns of the result tables (NaN where a controller has no such parameter).
#: The parameter names of each kind, in the order of :meth:`Protocol.controller`'s ``params``.
KIND_PARAMETERS = {"mpc": MPC_PARAMETERS, "ctc": CTC_PARAMETERS}
#: All parameter columns of a design table and of the result tables (NaN where a controller has
#: no such parameter).
PARAMETER_COLUMNS = MPC_PARAMETERS + CTC_PARAMETERS
#: How the FoD combines the links (:func:`demerit`).
FOD_LINKS = ("sum", "mean")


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
    ctc_saturation : {"clip", "scale"}
        How the CTC meets ``ctc_u_max`` (:data:`tsompc.ctc.SATURATIONS`): "clip" per joint (default,
        left out of :meth:`to_dict` as the paper's), or "scale", the direction-preserving scaling of
        the feedback torque.
    prediction_step : int
        The MPC's prediction step in samples (:class:`~tsompc.condensed.CondensedMPC`'s
        ``prediction_step``): 1 (default, §4.1, left out of :meth:`to_dict`), or ``m > 1`` so that the
        ``horizon`` moves plan ``m Ts horizon`` seconds ahead.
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
    ctc_saturation: str = "clip"
    prediction_step: int = 1

    def __post_init__(self):
        s = object.__setattr__
        if self.ctc_u_max is not None:
            s(self, "ctc_u_max", positive_scalar("ctc_u_max", self.ctc_u_max))
        for name in ("Ts", "u_max", "duration", "trajectory_duration", "eta"):
            s(self, name, positive_scalar(name, getattr(self, name)))
        s(self, "Ts", sample_time(self.Ts))
        for name in ("duration", "trajectory_duration"):          # refused now, not at the first simulation
            value = getattr(self, name)
            if value < self.Ts:
                raise ValueError(f"{name} must be at least one sample, Ts = {self.Ts:g} s; got {value!r}")
            check_samples(math.ceil(value / self.Ts), what=f"{name} / Ts")
        s(self, "transient", positive_scalar("transient", self.transient))
        if self.transient >= self.trajectory_duration:
            raise ValueError(f"transient must be shorter than trajectory_duration = {self.trajectory_duration}; "
                             f"got {self.transient}")
        for name, minimum in (("horizon", 1), ("n_agents", 2), ("n_iter", 1), ("trials", 1), ("prediction_step", 1)):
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
                   "itse": ITSE_READINGS, "ctc_saturation": SATURATIONS}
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
        for name, default in (("ctc_saturation", "clip"), ("prediction_step", 1)):
            if out[name] == default:
                del out[name]
        return out

    # -- factories --------------------------------------------------------------------------
    def plant(self, arm=None) -> Plant:
        """The plant of this protocol: one arm (default nominal) or one arm per loop."""
        return Plant(TwoLinkArm() if arm is None else arm, Ts=self.Ts, integrator=self.integrator)

    def mpc(self, params, arm=None) -> CondensedMPC:
        """The LPV-MPC for the paper's parameters ``params`` (m, 4) = ``(Q1, Q2, R1, R2)``.

        A failed solve gives a NaN torque: the loop stops, reported as failed, not diverged
        (``on_failure="nan"``, :attr:`tsompc.closed_loop.Response.failed`).
        """
        P = _params("params", params)
        Q, R = paper_weights(P[:, 0], P[:, 1], P[:, 2], P[:, 3], reading=self.weight_reading)
        return CondensedMPC(Q, R, arm=TwoLinkArm() if arm is None else arm, horizon=self.horizon, Ts=self.Ts,
                            u_max=self.u_max, discretization=self.discretization, on_failure="nan",
                            prediction_step=self.prediction_step)

    def ctc(self, params, arm=None, bandwidth=None) -> ComputedTorque:
        """The computed-torque controller for ``params`` (m, 4) = ``(kp1, kd1, kp2, kd2)``, at
        ``ctc_u_max`` with ``ctc_saturation``; ``bandwidth`` (m,) rad/s adds the reference prefilter
        of a two-degree-of-freedom CTC (:class:`~tsompc.ctc.Prefilter`)."""
        P = _params("params", params)
        return ComputedTorque(TwoLinkArm() if arm is None else arm, kp=P[:, [0, 2]], kd=P[:, [1, 3]],
                              u_max=self.ctc_u_max, saturation=self.ctc_saturation, bandwidth=bandwidth,
                              Ts=self.Ts)

    def controller(self, kind: str, params, arm=None):
        """The controller of ``kind`` (``"mpc"`` or ``"ctc"``) for ``params`` (m, 4): :meth:`mpc` or :meth:`ctc`.

        The one factory from a design's parameters to its controller; ``params`` are in the order
        of :data:`KIND_PARAMETERS` ``[kind]``.
        """
        if kind == "mpc":
            return self.mpc(params, arm)
        if kind == "ctc":
            return self.ctc(params, arm)
        raise ValueError(f"kind must be 'mpc' or 'ctc'; got {kind!r}")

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

    ``i`` is the controller's position in :data:`TABLE1_CONTROLLERS`, so a seed does not depend
    on which other trials are run.
    """
    if controller not in TABLE1_CONTROLLERS:
        raise ValueError(f"controller must be one of {tuple(TABLE1_CONTROLLERS)}; got {controller!r}")
    trial = positive_int("trial", trial, minimum=0)
    i = list(TABLE1_CONTROLLERS).index(controller)
    from .runner import unit_seed

    return unit_seed(int(root_seed), (i, trial))


# ------------------------------------------------------------------------------------------
# Measuring responses under the protocol's conventions
def measure(resp: Response, protocol: Protocol, reference=1.0, start=0.0) -> StepMetrics:
    """Step metrics of every loop and joint of ``resp`` (shape (P, n)) under ``protocol``.

    :func:`tsompc.metrics.step_metrics` with the protocol's band, rise limits and
    settling convention, of the motion ``q - start`` (a robot's step starts at its pose ``q0``).
    """
    return step_metrics(resp.t, resp.q - np.asarray(start, dtype=float), reference, axis=1,
                        settling_band=protocol.settling_band,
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
# Objectives
def fod_objective(protocol: Protocol, kind: str):
    """The FoD of designs of ``kind`` as a population-vectorised function ``f(X (m, 4)) -> (m,)``.

    ``X`` holds the parameters of :data:`KIND_PARAMETERS` ``[kind]`` per row; all m closed loops
    are simulated together on the unit step of both joints for ``protocol.duration`` seconds.
    """
    if kind not in KINDS:
        raise ValueError(f"kind must be 'mpc' or 'ctc'; got {kind!r}")
    return mpc_objective(protocol) if kind == "mpc" else ctc_objective(protocol)


def _the_protocol(protocol) -> "Protocol":
    if not isinstance(protocol, Protocol):
        raise TypeError(f"protocol must be a tsompc.protocol.Protocol; got {type(protocol).__name__} {protocol!r:.60}")
    return protocol


def _designs(X, names) -> np.ndarray:
    """``X`` as a finite (m, 4) array of designs (a (4,) row is one design), or ValueError naming X."""
    arr = finite_array("X", X)
    if arr.ndim == 1:
        arr = arr[None, :]
    if arr.ndim != 2 or arr.shape[1] != len(names) or arr.shape[0] == 0:
        raise ValueError(f"X must hold one design per row, shape (m, {len(names)}) with columns "
                         f"{', '.join(names)}; got shape {np.shape(X)}")
    return arr


def mpc_objective(protocol: Protocol):
    """The FoD of MPC designs as a population-vectorised function ``f(X (m, 4)) -> (m,)``.

    ``X`` holds ``(Q1, Q2, R1, R2)`` per row; all m closed loops are simulated together on
    the unit step of both joints for ``protocol.duration`` seconds.
    """
    protocol = _the_protocol(protocol)
    plant, ref = protocol.plant(), step()

    def f(X):
        return demerit(closed_loop(protocol.mpc(_designs(X, MPC_PARAMETERS)), plant, ref, protocol.duration), protocol)

    return f


def ctc_objective(protocol: Protocol):
    """The FoD of CTC designs as a population-vectorised function ``f(X (m, 4)) -> (m,)``.

    ``X`` holds ``(kp1, kd1, kp2, kd2)`` per row (see :data:`CTC_PARAMETERS`).
    """
    protocol = _the_protocol(protocol)
    plant, ref = protocol.plant(), step()

    def f(X):
        return demerit(closed_loop(protocol.ctc(_designs(X, CTC_PARAMETERS)), plant, ref, protocol.duration), protocol)

    return f


# ------------------------------------------------------------------------------------------
# Designs
def controller_kind(controller: str) -> str:
    """The kind (``"mpc"`` or ``"ctc"``) of a design named like Table 1's columns (``"TSO-MPC"``, ``"GWO-CTC"``)."""
    if isinstance(controller, str) and controller.endswith("-MPC"):
        return "mpc"
    if isinstance(controller, str) and controller.endswith("-CTC"):
        return "ctc"
    raise ValueError(f"controller names end in '-MPC' or '-CTC'; got {controller!r}")


def parameter_row(controller: str, x) -> dict:
    """The :data:`PARAMETER_COLUMNS` of a design named ``controller`` with parameters ``x`` (NaN for the other kind's)."""
    names = MPC_PARAMETERS if controller_kind(controller) == "mpc" else CTC_PARAMETERS
    row = {p: np.nan for p in PARAMETER_COLUMNS}
    row.update(zip(names, (float(v) for v in x)))
    return row


def stamp(df: pd.DataFrame, protocol: Protocol) -> pd.DataFrame:
    """``df`` with the columns tsompc_version, config_id and root_seed of ``protocol``."""
    df = df.copy()
    df["tsompc_version"] = __version__
    df["config_id"] = config_id(protocol)
    df["root_seed"] = protocol.root_seed
    return df


def design_params(designs: pd.DataFrame, name: str, n_loops: int = 1) -> np.ndarray:
    """The parameters of the first row of ``designs`` named ``name``, repeated for ``n_loops`` loops.

    Parameters
    ----------
    designs : pandas.DataFrame
        A ``controller`` column and the parameter columns (:func:`paper_designs`).
    name : str
        E.g. ``"TSO-MPC"`` (:data:`MPC_PARAMETERS`) or ``"TSO-CTC"`` (:data:`CTC_PARAMETERS`).
    n_loops : int, optional
        How many copies of the design (default 1).

    Returns
    -------
    ndarray, shape (n_loops, 4)
        In the order of :data:`KIND_PARAMETERS` of the name's kind.
    """
    kind = controller_kind(name)
    n_loops = positive_int("n_loops", n_loops)
    if "controller" not in designs:
        raise ValueError("designs must have a 'controller' column and the parameter columns")
    rows = designs[designs["controller"] == name]
    if rows.empty:
        raise ValueError(f"designs hold no row for {name!r}; they hold {sorted(set(designs['controller']))}")
    cols = list(KIND_PARAMETERS[kind])
    missing = [c for c in cols if c not in designs]
    if missing:
        raise ValueError(f"designs lack the parameter columns {missing}")
    x = rows.iloc[[0]][cols].to_numpy(float)
    if not np.all(np.isfinite(x)):
        raise ValueError(f"the {name} row of designs holds a non-finite parameter")
    return np.repeat(x, n_loops, axis=0)


def design_controller(designs: pd.DataFrame, name: str, protocol: Protocol, n_loops: int = 1):
    """The controller of the first row of ``designs`` named ``name``, driving ``n_loops`` identical loops.

    :meth:`Protocol.controller` of :func:`design_params`: an MPC (:meth:`Protocol.mpc`) for a
    name ending in ``-MPC``, a CTC (:meth:`Protocol.ctc`) for ``-CTC``; both keep the nominal
    model arm.
    """
    return protocol.controller(controller_kind(name), design_params(designs, name, n_loops))


def paper_designs(protocol: Protocol | None = None, trial_and_error: bool = True) -> pd.DataFrame:
    """The paper's reported optimal parameters of each controller (and the trial-and-error point).

    CTC gains are mapped from Table 1's printed names by ``protocol.gain_reading``.
    Columns: controller, point (``"paper optimum"`` or ``"trial and error"``), the parameters.
    """
    protocol = Protocol() if protocol is None else protocol
    rows = []
    for name in TABLE1_CONTROLLERS:
        if controller_kind(name) == "ctc":
            kp, kd = table1_gains(name, reading=protocol.gain_reading)
            x = (kp[0], kd[0], kp[1], kd[1])
        else:
            x = tuple(PAPER_TABLE1_MPC[name][p] for p in MPC_PARAMETERS)
        rows.append({"controller": name, "point": "paper optimum", **parameter_row(name, x)})
    if trial_and_error:
        x = tuple(PAPER_TRIAL_AND_ERROR[p] for p in MPC_PARAMETERS)
        rows.append({"controller": "TSO-MPC", "point": "trial and error", **parameter_row("TSO-MPC", x)})
    return pd.DataFrame(rows)
