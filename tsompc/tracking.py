"""Set-point and trajectory tracking (§4.2-4.3): step responses, their measures, the Fourier run.

    protocol, designs = Protocol(), paper_designs()
    responses = step_responses(designs, protocol)        # Figure 3: one Response per design row
    ev = evaluate(designs, protocol)                     # FoD, step metrics and Eq 10 of each design
    resp = fourier_tracking(designs, protocol)           # Figures 4-5: TSO-MPC on Eq 12
    tracking_summary(resp, after=protocol.transient)

A design table has a ``controller`` column and the parameter columns
(:data:`tsompc.protocol.PARAMETER_COLUMNS`); its MPC rows are simulated as one population and
its CTC rows as another (:meth:`tsompc.protocol.Protocol.controller`).
"""

from __future__ import annotations

import numpy as np
import pandas as pd

from .closed_loop import Response
from .metrics import error_indices
from .protocol import KIND_PARAMETERS, Protocol, closed_loop, controller_kind, demerit, design_params, measure
from .trajectories import fourier, step

__all__ = ["step_responses", "select_loops", "evaluate", "response_frame", "reference_frame", "fourier_tracking",
           "tracking_summary"]


def step_responses(designs: pd.DataFrame, protocol: Protocol, arm=None) -> dict[int, Response]:
    """Unit-step responses of the designs (rows of ``designs``), one Response per row.

    The MPC rows are simulated as one population and the CTC rows as another.
    """
    return _responses(designs, protocol, step(), protocol.duration, arm)


def _responses(designs, protocol, reference, duration, arm=None) -> dict[int, Response]:
    if "controller" not in designs:
        raise ValueError("designs must have a 'controller' column and the parameter columns")
    kinds = [controller_kind(c) for c in designs["controller"]]
    out = {}
    for kind in ("mpc", "ctc"):
        rows = [i for i, k in enumerate(kinds) if k == kind]
        if not rows:
            continue
        cols = list(KIND_PARAMETERS[kind])
        missing = [c for c in cols if c not in designs]
        if missing:
            raise ValueError(f"designs lack the parameter columns {missing}")
        X = designs.iloc[rows][cols].to_numpy(float)
        if not np.all(np.isfinite(X)):
            raise ValueError(f"designs hold a non-finite {kind.upper()} parameter")
        ctrl = protocol.controller(kind, X, arm)
        resp = closed_loop(ctrl, protocol.plant(), reference, duration)
        for p, i in enumerate(rows):
            out[i] = select_loops(resp, [p])
    return out


def select_loops(resp: Response, rows) -> Response:
    """The loops ``rows`` of ``resp`` as a Response of their own."""
    return resp.select(rows)


def evaluate(designs: pd.DataFrame, protocol: Protocol, responses: dict[int, Response] | None = None) -> pd.DataFrame:
    """Step metrics, FoD and error indices of each design on the unit step.

    Returns ``designs`` with the columns fod, ts_link1, ts_link2, os_link1, os_link2 (%),
    tr_link1, tr_link2, ess_link1, ess_link2, diverged, failed (a solver failure stopped the loop), IAE,
    ITAE, ISE, ITSE added.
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
                     "diverged": bool(r.diverged[0]), "failed": bool(r.failed[0]),
                     "IAE": float(ix.iae), "ITAE": float(ix.itae), "ISE": float(ix.ise), "ITSE": float(ix.itse)})
    return pd.concat([designs.reset_index(drop=True), pd.DataFrame(rows)], axis=1)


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


def reference_frame(protocol: Protocol) -> pd.DataFrame:
    """The Fourier reference of Eq 12 sampled over ``protocol.trajectory_duration`` (Figure 4):
    t, joint, q_ref, qd_ref, qdd_ref."""
    ref = fourier(**protocol.fourier)
    tref = np.arange(int(round(protocol.trajectory_duration / protocol.Ts)) + 1) * protocol.Ts
    q, qd, qdd = ref(tref)
    return pd.concat([pd.DataFrame({"t": tref, "joint": j + 1, "q_ref": q[:, j], "qd_ref": qd[:, j],
                                    "qdd_ref": qdd[:, j]}) for j in range(2)], ignore_index=True)


def fourier_tracking(designs: pd.DataFrame, protocol: Protocol, arm=None) -> Response:
    """TSO-MPC tracking the Fourier reference of Eq 12 from rest at zero (§4.3, Figures 4-5).

    The MPC previews ``horizon`` samples of the reference; the run lasts
    ``protocol.trajectory_duration``.  ``q_ref(0) = sum a + q0 != 0``: the arm starts
    away from the reference, as in the paper.
    """
    X = design_params(designs, "TSO-MPC")
    resp = closed_loop(protocol.mpc(X, arm), protocol.plant(), fourier(**protocol.fourier), protocol.trajectory_duration)
    return select_loops(resp, [0])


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
