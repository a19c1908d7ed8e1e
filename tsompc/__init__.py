"""tsompc: LPV-MPC of a two-link arm tuned by Transient Search Optimization.

A reproduction of Li, Gu, Huang, Wang and Li, "Optimal design of model predictive
controller based on transient search optimization applied to robotic manipulators",
Math. Biosci. Eng. 19(9) (2022) 9371-9387.

Modules, in the paper's order: :mod:`~tsompc.arm` (Eq 1, 11), :mod:`~tsompc.lpv`
(Eq 2, 3), :mod:`~tsompc.plant` (the sampled nonlinear plant),
:mod:`~tsompc.trajectories` (the step and Eq 12), :mod:`~tsompc.closed_loop`,
:mod:`~tsompc.mpc` (the LPV-MPC of Eq 4-6 in CVXPY), :mod:`~tsompc.condensed` (the
same problem condensed and compiled), :mod:`~tsompc.metrics` (Eq 9, 10),
:mod:`~tsompc.ctc` (computed-torque control), :mod:`~tsompc.optim` (TSO and the other
optimizers of §3.1).  The experiments of §4: :mod:`~tsompc.paper` (the paper's printed
numbers), :mod:`~tsompc.protocol` (the protocol, designs -> controllers, measures and
objectives), :mod:`~tsompc.tuning` (§4.1, Tables 1-2), :mod:`~tsompc.tracking` (§4.2-4.3),
:mod:`~tsompc.robustness` (§4.4 and beyond), :mod:`~tsompc.readings` (which reading of the
paper reproduces its tables) and :mod:`~tsompc.reproduce` (all of §4 in one call).

Beyond the paper: :mod:`~tsompc.study` (the factorial study of optimizers and controllers) with
:mod:`~tsompc.stats` (its rank statistics), :mod:`~tsompc.fair` and :mod:`~tsompc.fronts` (the
comparison at equal torque limits and its Pareto fronts), :mod:`~tsompc.disturbances`
(measurement noise, load torques), :mod:`~tsompc.nmpc` (nonlinear MPC with CasADi),
:mod:`~tsompc.explore` (the interactive step responses), :mod:`~tsompc.plotting`;
:mod:`~tsompc.reproducibility` states what recomputes how closely on which platform;
:mod:`~tsompc.cli` is ``python -m tsompc``.  The book's own tooling (re-executing the
notebooks) is apart, in :mod:`tsompc._book`.
"""

from .arm import TwoLinkArm
from .closed_loop import Response, simulate
from .condensed import CondensedMPC
from .ctc import ComputedTorque
from .lpv import discretize, lpv_matrices
from .metrics import error_indices, fod, step_metrics
from .mpc import CvxpyMPC, MPCSolverError, paper_weights
from .plant import Plant
from .trajectories import PAPER_FOURIER, Trajectory, fourier, step

__version__ = "0.1.0"

__all__ = [
    "TwoLinkArm", "Plant", "Response", "simulate", "discretize", "lpv_matrices",
    "Trajectory", "step", "fourier", "PAPER_FOURIER", "ComputedTorque", "step_metrics", "fod",
    "error_indices", "CvxpyMPC", "CondensedMPC", "MPCSolverError", "paper_weights", "__version__",
]
