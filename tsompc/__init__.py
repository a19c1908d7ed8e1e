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
:mod:`~tsompc.runner` runs every long computation (engines, records, sessions, the seed rule)
and :mod:`~tsompc.cli` is ``python -m tsompc``.  The book's own tooling (re-executing the
notebooks) is apart, in :mod:`tsompc._book`.
"""

import importlib

# Names are imported on first use (PEP 562), so that ``python -m tsompc --help`` and ``--version``
# do not pay for numba, CVXPY and SciPy.
_HOMES = {
    "TwoLinkArm": "arm", "Response": "closed_loop", "simulate": "closed_loop", "CondensedMPC": "condensed",
    "ComputedTorque": "ctc", "discretize": "lpv", "lpv_matrices": "lpv", "error_indices": "metrics",
    "fod": "metrics", "step_metrics": "metrics", "CvxpyMPC": "mpc", "MPCSolverError": "mpc",
    "paper_weights": "mpc", "Plant": "plant", "PAPER_FOURIER": "paper", "Trajectory": "trajectories",
    "fourier": "trajectories", "step": "trajectories",
}

__all__ = [
    "TwoLinkArm", "Plant", "Response", "simulate", "discretize", "lpv_matrices",
    "Trajectory", "step", "fourier", "PAPER_FOURIER", "ComputedTorque", "step_metrics", "fod",
    "error_indices", "CvxpyMPC", "CondensedMPC", "MPCSolverError", "paper_weights", "__version__",
]


def __getattr__(name: str):
    if name == "__version__":
        from ._version import version

        value = version()
    elif name in _HOMES:
        value = getattr(importlib.import_module(f".{_HOMES[name]}", __name__), name)
    else:
        raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
    globals()[name] = value
    return value


def __dir__():
    return sorted(set(globals()) | set(__all__))
