"""Every experiment of §4 in one call: the tables of ``python -m tsompc reproduce``.

    tables = reproduce(Protocol(), jobs=2)       # file stem -> DataFrame

The experiments themselves live by concern: tuning and Tables 1-2 in :mod:`tsompc.tuning`,
the step responses and the Fourier run in :mod:`tsompc.tracking`, §4.4 in
:mod:`tsompc.robustness`, and the readings of Table 1 in :mod:`tsompc.readings`.
"""

from __future__ import annotations

import pandas as pd

from .protocol import PARAMETER_COLUMNS, Protocol, stamp
from .readings import evaluate_readings
from .robustness import robustness, robustness_frame, robustness_scan, robustness_summary
from .tracking import fourier_tracking, reference_frame, response_frame, step_responses, tracking_summary
from .tuning import convergence, replay, run_trials, table1, table2, trials_frame

__all__ = ["reproduce", "recomputations", "conditioned_tables"]


def reproduce(protocol: Protocol | None = None, *, jobs: int = 1, backend: str = "loky",
              scheduler: str | None = None, progress: bool = False) -> dict[str, pd.DataFrame]:
    """Run every experiment of §4 and return the result tables by file stem.

    Keys: ``table1``, ``table1_trials``, ``table1_replay`` (the paper's parameters and the
    trial-and-error point on the protocol's simulator and on the accurate plant, column
    ``simulator``), ``table2``, ``readings``, ``fig2_convergence``, ``fig3_step``,
    ``fig4_reference``, ``fig5_tracking``, ``fig6_7_robustness``, ``robustness_summary``,
    ``robustness_scan``, ``tracking_summary``.  Figures 3-7 use the best tuned parameters of Table 1.
    """
    protocol = Protocol() if protocol is None else protocol
    trials = run_trials(protocol, jobs=jobs, backend=backend, scheduler=scheduler, progress=progress)
    t1 = table1(trials, protocol)
    designs = t1[["controller", *PARAMETER_COLUMNS]]
    accurate = protocol.accurate_plant()
    rep = pd.concat([replay(protocol).assign(simulator="paper"), replay(accurate).assign(simulator="accurate")],
                    ignore_index=True)
    responses = step_responses(designs, protocol)
    fig3 = pd.concat([response_frame(responses[i], controller=c) for i, c in enumerate(designs["controller"])],
                     ignore_index=True)
    fig4 = reference_frame(protocol)
    tracking = fourier_tracking(designs, protocol)
    rob = robustness(designs, protocol)
    return {
        "table1": t1,
        "table1_trials": trials_frame(trials, protocol),
        "table1_replay": rep,
        "table2": table2(designs, protocol),
        "readings": stamp(evaluate_readings(protocol), protocol),
        "fig2_convergence": convergence(trials),
        "fig3_step": fig3,
        "fig4_reference": fig4,
        "fig5_tracking": response_frame(tracking, controller="TSO-MPC"),
        "tracking_summary": stamp(tracking_summary(tracking, after=protocol.transient), protocol),
        "fig6_7_robustness": robustness_frame(rob, protocol),
        "robustness_scan": stamp(pd.concat([robustness_scan(designs, protocol, where=w) for w in ("plant", "model")],
                                            ignore_index=True), protocol),
        "robustness_summary": stamp(robustness_summary(rob, protocol), protocol),
    }


def recomputations(protocol: Protocol | None = None) -> dict:
    """The stored tables that are simulations of the stored designs, each as ``(compute, stopped)``:
    ``compute(designs) -> DataFrame`` recomputes the file's table from Table 1's designs, ``stopped`` the
    values of loops that diverged or stopped (:func:`tsompc.robustness.stopped_values`) or None."""
    from .robustness import stopped_values

    protocol = Protocol() if protocol is None else protocol
    return {
        "table2.csv": (lambda d: table2(d, protocol), None),
        "tracking_summary.csv": (lambda d: tracking_summary(fourier_tracking(d, protocol), after=protocol.transient),
                                 None),
        "robustness_summary.csv": (lambda d: robustness_summary(robustness(d, protocol), protocol), stopped_values),
        "robustness_scan.csv": (lambda d: pd.concat([robustness_scan(d, protocol, where=w) for w in ("plant", "model")],
                                                    ignore_index=True), stopped_values),
    }


def conditioned_tables(data, protocol: Protocol | None = None) -> dict:
    """``{file: Conditioning}`` of every table of :func:`recomputations`, recomputed from the designs of
    ``data/table1.csv`` and with those designs moved by a few ulps (:func:`tsompc.reproducibility.conditioning`):
    the class of each value, measured."""
    from pathlib import Path

    from . import tables
    from .reproducibility import conditioning

    designs = tables.load(Path(data) / "table1.csv")[["controller", *PARAMETER_COLUMNS]]
    return {name: conditioning(compute, designs, PARAMETER_COLUMNS, stopped=stopped)
            for name, (compute, stopped) in recomputations(protocol).items()}
