"""Which reading of the paper reproduces its own numbers: every combination, scored on Table 1.

    summary = evaluate_readings()            # one row per reading, best first
    best_reading(summary)                    # the fields a Protocol needs to be that reading
    values = reading_values()                # every number of every reading, paper vs ours
    itse_readings()                          # Table 2's ITSE under both readings of Eq 10

The paper leaves six things open that change Table 1's numbers: how the arm was
simulated (``integrator``), Eq 3 in the MPC (``discretization``), the rise limits inside
the FoD (10-90 % or the time to 90 %), which sample dates the settling
(``settling_convention``), whether the FoD sums or averages the links, and the width of
the settling band.  :func:`reading_values` replays the paper's *reported* parameters
(:func:`tsompc.protocol.paper_designs`) under every combination of
:data:`READING_SPACE` and sets each of Table 1's 30 numbers (the settling time and
overshoot of both links and the FoD of all six controllers) against the paper's.
A number is *matched* when

* a settling time lies within half a sample (``Ts / 2``) of the paper's, i.e. on the
  same sample,
* an overshoot within :data:`OS_TOLERANCE` percentage points of the paper's (Table 1
  prints five to six significant digits), or
* an FoD within the paper's own standard deviation over its six trials (the paper's FoD
  is a mean over trials; the reported parameters are one of them).

:func:`score_readings` counts the matches of each reading and ranks them, ties broken
by the summed errors, each in its own unit (samples, points, standard deviations).
The replays are deterministic simulations: nothing is fitted.
"""

from __future__ import annotations

import itertools

import numpy as np
import pandas as pd

from .paper import PAPER_TABLE1, PAPER_TABLE2, PAPER_TRIAL_AND_ERROR
from .protocol import FOD_LINKS, SETTLING_CONVENTIONS, Protocol, paper_designs
from .tracking import evaluate, step_responses
from .lpv import DISCRETIZATIONS
from .metrics import ITSE_READINGS
from .plant import INTEGRATORS

__all__ = ["READING_SPACE", "READING_NAMES", "OS_TOLERANCE", "reading_values", "score_readings",
           "evaluate_readings", "best_reading", "one_at_a_time", "itse_readings"]

#: The open readings and the values tested for each.
READING_SPACE = {
    "integrator": INTEGRATORS,
    "discretization": DISCRETIZATIONS,
    "rise_limits": ((0.1, 0.9), (0.0, 0.9)),
    "settling_convention": SETTLING_CONVENTIONS,
    "fod_links": FOD_LINKS,
    "settling_band": (0.02, 0.05),
}
#: Names of the readings (fields of :class:`tsompc.protocol.Protocol`).
READING_NAMES = tuple(READING_SPACE)
#: An overshoot matches Table 1 within this many percentage points.
OS_TOLERANCE = 0.01


def _space(space):
    space = READING_SPACE if space is None else space
    if not isinstance(space, dict) or not space:
        raise ValueError(f"space must be a non-empty dict of reading -> values; got {space!r}")
    unknown = [k for k in space if k not in READING_SPACE]
    if unknown:
        raise ValueError(f"space holds unknown readings {unknown}; allowed: {READING_NAMES}")
    for k, v in space.items():
        if len(tuple(v)) == 0:
            raise ValueError(f"space[{k!r}] must list at least one value")
    return {k: tuple(v) for k, v in space.items()}


def reading_values(protocol: Protocol | None = None, space: dict | None = None) -> pd.DataFrame:
    """Table 1's numbers from the replayed paper parameters under every reading of ``space``.

    Parameters
    ----------
    protocol : Protocol, optional
        The fixed settings (and the weight and gain readings); the fields named in
        ``space`` are overridden.  Default ``Protocol()``.
    space : dict, optional
        Reading -> values to combine (default :data:`READING_SPACE`, 128 combinations).

    Returns
    -------
    pandas.DataFrame
        Tidy, one row per reading and number: the reading columns, controller, point
        (``"paper optimum"`` or ``"trial and error"``), quantity (``"ts"``, ``"os"``,
        ``"fod"``), link (1, 2, or 0 for the FoD), paper, ours, tolerance, match, and
        scored (False for the trial-and-error FoD, which is not part of Table 1).
    """
    protocol = Protocol() if protocol is None else protocol
    space = _space(space)
    sim_keys = [k for k in ("integrator", "discretization") if k in space]
    metric_keys = [k for k in space if k not in sim_keys]
    rows = []
    for sim in itertools.product(*(space[k] for k in sim_keys)):
        base = protocol.replace(**dict(zip(sim_keys, sim)))
        designs = paper_designs(base)
        responses = step_responses(designs, base)
        for met in itertools.product(*(space[k] for k in metric_keys)):
            p = base.replace(**dict(zip(metric_keys, met)))
            ev = evaluate(designs, p, responses)
            reading = {k: getattr(p, k) for k in space}
            for _, r in ev.iterrows():
                name = r["controller"]
                if r["point"] == "trial and error":
                    rows.append({**reading, "controller": name, "point": r["point"], "quantity": "fod", "link": 0,
                                 "paper": PAPER_TRIAL_AND_ERROR["fod"], "ours": r["fod"], "tolerance": np.nan,
                                 "scored": False})
                    continue
                paper = PAPER_TABLE1[name]
                for j in (1, 2):
                    rows.append({**reading, "controller": name, "point": r["point"], "quantity": "ts", "link": j,
                                 "paper": paper["settling_time"][j - 1], "ours": r[f"ts_link{j}"],
                                 "tolerance": 0.5 * p.Ts, "scored": True})
                    rows.append({**reading, "controller": name, "point": r["point"], "quantity": "os", "link": j,
                                 "paper": paper["overshoot"][j - 1], "ours": r[f"os_link{j}"],
                                 "tolerance": OS_TOLERANCE, "scored": True})
                rows.append({**reading, "controller": name, "point": r["point"], "quantity": "fod", "link": 0,
                             "paper": paper["fod"], "ours": r["fod"], "tolerance": paper["fod_std"], "scored": True})
    df = pd.DataFrame(rows)
    err = (df["ours"] - df["paper"]).abs()
    df["match"] = df["scored"] & (err < df["tolerance"])    # nan and inf never match
    return df


def score_readings(values: pd.DataFrame) -> pd.DataFrame:
    """Rank the readings of :func:`reading_values`: one row per reading, best first.

    Columns: the reading columns, ``rank``, ``n_match`` (of ``n_numbers``), ``n_ts``,
    ``n_os``, ``n_fod`` (matches per quantity), ``ts_mae`` (s), ``os_mae`` (points),
    ``fod_mae`` (mean absolute FoD error; inf if a replay diverged or a metric is
    undefined), ``penalty`` (the tie-break: summed errors in samples, points and standard
    deviations, each error capped at 1e3), ``fod_tso_mpc`` and ``fod_trial_and_error``
    (our FoD of the paper's MPC optimum and of the trial-and-error point).
    """
    keys = [k for k in READING_NAMES if k in values.columns]
    if not keys:
        raise ValueError("values must hold at least one reading column (from reading_values)")
    values = values.assign(rise_limits=values["rise_limits"].map(tuple)) if "rise_limits" in keys else values
    out = []
    for reading, g in values.groupby(keys, sort=False):
        reading = reading if isinstance(reading, tuple) else (reading,)
        s = g[g["scored"]]
        err = (s["ours"] - s["paper"]).abs().fillna(np.inf)
        row = dict(zip(keys, reading))
        row.update({"n_match": int(s["match"].sum()), "n_numbers": len(s)})
        for q in ("ts", "os", "fod"):
            row[f"n_{q}"] = int(s.loc[s["quantity"] == q, "match"].sum())
        for q in ("ts", "os", "fod"):
            row[f"{q}_mae"] = float(err[s["quantity"] == q].mean())
        unit = np.where(s["quantity"] == "ts", 2.0 * s["tolerance"],            # one sample
                        np.where(s["quantity"] == "os", 1.0, s["tolerance"]))   # a point; one std
        row["penalty"] = float(np.minimum(err / unit, 1e3).sum())
        mpc = g[(g["controller"] == "TSO-MPC") & (g["quantity"] == "fod")]
        row["fod_tso_mpc"] = float(mpc.loc[mpc["point"] == "paper optimum", "ours"].iloc[0])
        te = mpc.loc[mpc["point"] == "trial and error", "ours"]
        row["fod_trial_and_error"] = float(te.iloc[0]) if len(te) else np.nan
        out.append(row)
    df = pd.DataFrame(out).sort_values(["n_match", "penalty"], ascending=[False, True], kind="stable")
    df.insert(len(keys), "rank", np.arange(1, len(df) + 1))
    return df.reset_index(drop=True)


def evaluate_readings(protocol: Protocol | None = None, space: dict | None = None) -> pd.DataFrame:
    """``score_readings(reading_values(protocol, space))``: the ranked readings."""
    return score_readings(reading_values(protocol, space))


def best_reading(summary: pd.DataFrame) -> dict:
    """The reading fields of the best-ranked row of :func:`score_readings`, as Protocol keywords."""
    if summary.empty:
        raise ValueError("summary is empty")
    top = summary.iloc[0]
    out = {}
    for k in (k for k in READING_NAMES if k in summary.columns):
        v = top[k]
        out[k] = tuple(float(x) for x in v) if k == "rise_limits" else float(v) if k == "settling_band" else str(v)
    return out


def one_at_a_time(summary: pd.DataFrame, base: dict | None = None) -> pd.DataFrame:
    """The experiment that decides each reading: change one reading of ``base``, keep the others.

    Parameters
    ----------
    summary : DataFrame
        From :func:`score_readings` over a full product of readings.
    base : dict, optional
        The reading to start from (default :func:`best_reading` of ``summary``).

    Returns
    -------
    pandas.DataFrame
        One row per reading and value: reading, value, base (True for ``base``'s value),
        n_match, n_ts, n_os, n_fod, ts_mae, os_mae, fod_mae, fod_tso_mpc.
    """
    base = best_reading(summary) if base is None else dict(base)
    keys = [k for k in READING_NAMES if k in summary.columns]
    if set(base) != set(keys):
        raise ValueError(f"base must give a value for each of {keys}; got {sorted(base)}")
    norm = summary.assign(rise_limits=summary["rise_limits"].map(tuple)) if "rise_limits" in keys else summary
    rows = []
    for k in keys:
        for v in dict.fromkeys(norm[k]):
            want = {**base, k: v}
            sel = np.logical_and.reduce([norm[c] == want[c] if c != "rise_limits" else
                                         norm[c].map(lambda x, w=want[c]: tuple(x) == tuple(w)) for c in keys])
            r = norm[sel].iloc[0]
            rows.append({"reading": k, "value": str(v), "base": bool(v == base[k] if k != "rise_limits"
                                                                     else tuple(v) == tuple(base[k])),
                         **{c: r[c] for c in ("n_match", "n_ts", "n_os", "n_fod", "ts_mae", "os_mae", "fod_mae",
                                              "fod_tso_mpc")}})
    return pd.DataFrame(rows)


def itse_readings(designs: pd.DataFrame | None = None, protocol: Protocol | None = None) -> pd.DataFrame:
    """Table 2's ITSE against ours under each reading of :data:`tsompc.metrics.ITSE_READINGS`.

    Eq 10 prints ``ITSE = int t e^2 dt``; the other reading is ``int (t e)^2 dt``.  The
    designs are simulated once on the protocol's simulator and their unit-step errors
    integrated under both readings (the other index settings of ``protocol`` kept).

    Parameters
    ----------
    designs : DataFrame, optional
        Rows with ``controller`` (a column of Table 2) and the parameters (default the
        paper's reported parameters, :func:`tsompc.protocol.paper_designs`).
    protocol : Protocol, optional
        Default ``Protocol()``.

    Returns
    -------
    pandas.DataFrame
        One row per reading and design: itse, controller, paper (Table 2's ITSE), ours,
        ratio (ours / paper).
    """
    protocol = Protocol() if protocol is None else protocol
    designs = paper_designs(protocol, trial_and_error=False) if designs is None else designs
    unknown = sorted(set(designs["controller"]) - set(PAPER_TABLE2))
    if unknown:
        raise ValueError(f"designs hold controllers without a Table 2 column: {unknown}; "
                         f"allowed: {sorted(PAPER_TABLE2)}")
    responses = step_responses(designs, protocol)
    rows = []
    for reading in ITSE_READINGS:
        ev = evaluate(designs, protocol.replace(itse=reading), responses)
        for name, ours in zip(ev["controller"], ev["ITSE"]):
            paper = PAPER_TABLE2[name]["ITSE"]
            rows.append({"itse": reading, "controller": name, "paper": paper, "ours": float(ours),
                         "ratio": float(ours) / paper})
    return pd.DataFrame(rows)
