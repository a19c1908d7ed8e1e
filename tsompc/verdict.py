"""The book's verdict on the paper, computed from the stored results.

    from tsompc.verdict import claims_table, facts, beyond
    claims_table()          # claim | paper | ours | verdict | confidence | chapter, one row per claim
    facts()["n_match"]      # 28: Table 1 numbers reproduced by the chosen reading
    beyond()                # one sentence per "beyond the paper" question

Every number comes from ``book/data`` (the CSV files written by ``python -m tsompc reproduce``,
``study``, ``fronts`` and ``benchmarks/nmpc_step.py``, see ``book/data/README.md``) or from a small
computation of the package (Eq 3's input matrix at rest, a short torque-weight sweep, the
forward-Euler error law of the computed-torque loop); the only typed numbers are the paper's, in
:mod:`tsompc.paper`.  The front page of the book (``book/index.ipynb``) shows these tables and
``tests/test_verdict.py`` recomputes them.

The verdict scale is that of replication reports: *reproduced*, *partly reproduced*, *not
reproduced*, *contradicted* (our evidence says the opposite under the paper's own conditions), and
*not testable as printed* (the claim as printed cannot be decided by our measurement). The
confidence of a verdict follows one rule from recorded attributes of its evidence (:class:`Evidence`,
:func:`grade`, :data:`GRADING_RULE`): *weak* when a reading was chosen to fit the same numbers it is
scored on and another reading could turn the verdict, or fewer than three numbers are compared (the paper's, or ours where it shows only a figure); otherwise *strong* when two or more independent
lines agree and no open reading or convention of the paper could turn the verdict; *moderate* else.
Equations and errata are not graded as results (the errata page holds them).
"""

from __future__ import annotations


from functools import lru_cache
from pathlib import Path
from typing import NamedTuple

import numpy as np
import pandas as pd

from .paper import PAPER_TABLE1, PAPER_TABLE2, PAPER_TRIAL_AND_ERROR
from .prose import at_least, bound, fod, listing, minus as _minus, number, of_total, span, sci  # noqa: F401  (sci: the prose format the chapters import from here)
from .readings import OS_TOLERANCE, READING_NAMES

__all__ = ["DATA", "TORQUE_SWEEP", "VERDICTS", "CONFIDENCES", "GRADING_RULE", "Evidence", "grade", "criteria",
           "euler_error_law_overshoot", "facts", "small_r", "sci", "claims_table", "beyond", "arms_sentence", "ARM_WORDS"]

#: The stored results the verdict is computed from.
DATA = Path(__file__).resolve().parent.parent / "book" / "data"
#: The verdict scale and the confidence scale.
VERDICTS = ("reproduced", "partly reproduced", "not reproduced", "contradicted", "not testable as printed")
CONFIDENCES = ("strong", "moderate", "weak")
#: The grading rule, in words (the front page quotes it; :func:`grade` applies it).
GRADING_RULE = ("weak: a reading of the paper was chosen to fit the same numbers it is scored on and another "
                "reading could turn the verdict, or fewer than three numbers are compared (a number is one of the paper's or, where the paper shows only a "
                "figure, one of ours that the verdict rests on: a joint's error, a run); strong: otherwise, when "
                "two or more independent lines of evidence (a closed form, the paper's simulator, the accurate "
                "plant) agree and no open reading or convention of the paper could turn the verdict; moderate: "
                "otherwise, that is with one line of evidence, or with an open reading or convention that could "
                "turn the verdict. A claim the book cannot test as printed gets no grade.")


class Evidence(NamedTuple):
    """What a verdict rests on: ``lines`` independent lines of evidence (a closed form, a simulator, the
    other simulator, ...), ``values`` the numbers compared, ``selection`` whether a reading was chosen by
    the numbers it is scored on, ``sensitive`` whether an open reading or convention of the paper could
    turn the verdict, ``reason`` one clause for the reader."""
    lines: int
    values: int
    selection: bool
    sensitive: bool
    reason: str


def criteria(evidence: Evidence, verdict: str) -> str:
    """Why :func:`grade` gives its grade, in the words of :data:`GRADING_RULE`: the criterion that decides it
    (a reading chosen on the numbers; how many numbers are compared; how many lines of evidence; an open
    reading that could turn the verdict), for the claims table's reason."""
    e = evidence
    if verdict == "not testable as printed":
        return "not graded"
    if e.selection and e.sensitive:
        return "a reading chosen on these numbers"
    if e.values < 3:
        return f"only {e.values} numbers compared"
    lines = "one line of evidence" if e.lines < 2 else f"{e.lines} lines of evidence agree"
    if e.lines >= 2 and not e.sensitive:
        return f"{e.values} numbers, {lines}, no open reading turns it"
    return f"{e.values} numbers, {lines}" + (", but an open convention could turn it" if e.lines >= 2 else "")


def grade(evidence: Evidence, verdict: str) -> str:
    """The confidence of ``verdict`` by :data:`GRADING_RULE` (``"none"`` for a claim not testable as printed)."""
    if verdict == "not testable as printed":
        return "none"
    if (evidence.selection and evidence.sensitive) or evidence.values < 3:
        return "weak"
    if evidence.lines >= 2 and not evidence.sensitive:
        return "strong"
    return "moderate"
_CTCS = [c for c in PAPER_TABLE1 if c.endswith("CTC")]
_INDICES = ("IAE", "ITAE", "ISE", "ITSE")
#: The common torque weights R1 = R2 of the conclusions chapter's sweep (besides R = 0); the verdict evaluates its
#: points 3-6, which hold the sweep's best (``tests/test_verdict.py`` checks this on the whole sweep).
TORQUE_SWEEP = np.geomspace(1e-3, 50, 30)


def euler_error_law_overshoot(kp: float, kd: float, Ts: float = 0.01, duration: float = 5.0) -> float:
    """Overshoot (%) of a unit step under the error law e'' + kd e' + kp e = 0, forward Euler at Ts.

    A computed-torque controller with an exact model leaves each joint this linear error law; a
    forward-Euler plant samples it as x[k+1] = x[k] + Ts v[k], v[k+1] = v[k] - Ts (kp x[k] + kd v[k]),
    with x = q - 1 starting at -1.  This is a closed form of the loop, independent of the arm's
    simulator, the MPC and every measurement reading but the overshoot's.
    """
    A = np.array([[1.0, Ts], [-Ts * kp, 1.0 - Ts * kd]])
    x, peak = np.array([-1.0, 0.0]), -np.inf
    for _ in range(int(round(duration / Ts))):
        x = A @ x
        peak = max(peak, x[0])
    return 100.0 * max(peak, 0.0)


def _read(data: Path, name: str) -> pd.DataFrame:
    from . import tables

    return tables.load(Path(data) / name)


@lru_cache(maxsize=4)
def _facts(data: str) -> dict:
    from .lpv import discretize, lpv_matrices
    from .arm import TwoLinkArm
    from .protocol import Protocol, mpc_objective
    from .study import controller_effect, load_runs
    from . import fair, fronts

    data = Path(data)
    f: dict = {}
    protocol = Protocol()
    # -- the readings: 128 combinations replayed on the paper's parameters, scored on Table 1's 30 numbers
    readings = _read(data, "readings.csv").sort_values("rank")
    best = readings.iloc[0]
    f["n_readings"] = len(readings)
    f["n_numbers"] = int(best["n_numbers"])
    f["n_match"] = int(best["n_match"])
    f["n_match_second"] = int(readings["n_match"].iloc[1])
    for k in ("n_ts", "n_os", "n_fod"):
        f[k] = int(best[k])
    others = [c for c in READING_NAMES if c not in ("integrator", "discretization")]
    same = np.logical_and.reduce([readings[c].astype(str) == str(best[c]) for c in others])
    acc = readings[same & (readings["integrator"] == "dopri") & (readings["discretization"] == "zoh")].iloc[0]
    f["n_match_accurate"] = int(acc["n_match"])
    euler_plant = readings[same & (readings["integrator"] == best["integrator"])].set_index("discretization")
    f["n_ts_by_discretization"] = euler_plant["n_ts"].astype(int).to_dict()
    f["n_match_by_discretization"] = euler_plant["n_match"].astype(int).to_dict()
    f["te_worse_readings"] = int((readings["fod_trial_and_error"] > readings["fod_tso_mpc"] + 1e-12).sum())
    # -- the paper's parameters replayed on both simulators
    replay = _read(data, "table1_replay.csv")
    opt = replay[replay["point"] == "paper optimum"].set_index(["simulator", "controller"])
    os_dev, ts_ok = {}, {}
    for sim in ("paper", "accurate"):
        os_dev[sim] = max(abs(opt.loc[(sim, c), f"os_link{j}"] - PAPER_TABLE1[c]["overshoot"][j - 1])
                          for c in _CTCS for j in (1, 2))
        ts_ok[sim] = sum(abs(opt.loc[(sim, c), f"ts_link{j}"] - PAPER_TABLE1[c]["settling_time"][j - 1])
                         < 0.5 * protocol.Ts for c in _CTCS for j in (1, 2))
    law = [abs(euler_error_law_overshoot(opt.loc[("paper", c), f"kp{j}"], opt.loc[("paper", c), f"kd{j}"],
                                         protocol.Ts, protocol.duration) - PAPER_TABLE1[c]["overshoot"][j - 1])
           for c in _CTCS for j in (1, 2)]
    f["os_dev_paper_sim"], f["os_dev_accurate"], f["os_dev_error_law"] = os_dev["paper"], os_dev["accurate"], max(law)
    f["n_os_ctc_error_law"] = int(sum(d < OS_TOLERANCE for d in law))
    f["ctc_ts_match"] = ts_ok["paper"]
    # the MPC's two settling times, by the prediction model (discretization touches only the MPC)
    f["mpc_ts_by_discretization"] = {k: v - f["ctc_ts_match"] for k, v in f["n_ts_by_discretization"].items()}
    mpc = replay[replay["controller"] == "TSO-MPC"].set_index(["simulator", "point"])
    f["fod_optimum"] = float(mpc.loc[("paper", "paper optimum"), "fod"])
    f["fod_trial_and_error"] = float(mpc.loc[("paper", "trial and error"), "fod"])
    f["fod_step"] = float(np.exp(-protocol.eta) * protocol.Ts)
    # the printed designs on both simulators (the conclusions chapter, section 3, replays the same designs and checks this number)
    f["ess_max"] = float(replay[["ess_link1", "ess_link2"]].to_numpy().max())
    # -- Table 1 re-tuned (six trials per controller)
    t1 = _read(data, "table1.csv").set_index("controller")
    f["mpc_fod_best"] = float(t1.loc["TSO-MPC", "fod_best"])
    f["mpc_failed"], f["mpc_trials"] = int(t1.loc["TSO-MPC", "n_failed"]), int(t1.loc["TSO-MPC", "n_trials"])
    ctc = t1.loc[_CTCS]
    f["ctc_fod_mean"] = (float(ctc["fod_mean"].min()), float(ctc["fod_mean"].max()))
    f["ctc_fod_best_min"] = float(ctc["fod_best"].min())
    f["paper_ctc_fod"] = (min(PAPER_TABLE1[c]["fod"] for c in _CTCS), max(PAPER_TABLE1[c]["fod"] for c in _CTCS))
    f["mpc_ts_max"] = float(t1.loc["TSO-MPC", ["ts_link1", "ts_link2"]].max())
    f["ctc_ts_min"] = float(ctc[["ts_link1", "ts_link2"]].max(axis=1).min())
    f["mpc_os_max"] = float(t1.loc["TSO-MPC", ["os_link1", "os_link2"]].max())
    f["ctc_os_min"] = float(ctc[["os_link1", "os_link2"]].max(axis=1).min())
    f["ordering_readings"] = ordering_readings()
    # -- Table 2
    t2 = _read(data, "table2.csv").set_index("controller")
    f["t2_mpc_lowest"] = all(t2[k].idxmin() == "TSO-MPC" for k in _INDICES)
    f["t2_mpc_rel"] = {k: float(t2.loc["TSO-MPC", k] / PAPER_TABLE2["TSO-MPC"][k] - 1) for k in _INDICES}
    # whether TSO-MPC's ITSE is the lowest under both readings of Eq 10's ITSE (printed designs)
    from .readings import itse_readings

    itse = itse_readings()
    f["t2_itse_lowest_both"] = bool(all(g.set_index("controller")["ours"].idxmin() == "TSO-MPC"
                                        for _, g in itse.groupby("itse")))
    # -- tracking and robustness
    tracking = _read(data, "tracking_summary.csv")
    f["tracking_max"] = float(tracking["max_abs_error"].max())
    f["tracking_n"] = len(tracking)                       # the errors measured (designs, simulators, joints)
    rob = _read(data, "robustness_summary.csv")
    plus, minus = rob[rob["error"] > 0], rob[rob["error"] < 0]
    f["plus_settle"] = bool(np.isfinite(plus["step_fod"]).all())
    f["plus_ess"] = float(plus["step_ess"].max())
    f["minus_settle"] = int(np.isfinite(minus.groupby("parameter")["step_fod"].first()).sum())
    f["minus_fourier_max"] = float(minus["fourier_max_abs_error"].max())
    f["minus_fourier_stopped"] = int((minus.groupby("parameter")[["fourier_diverged", "fourier_failed"]].any()
                                      .any(axis=1)).sum())          # of the 2 parameters' Eq 12 runs
    # -- Eq 3's printed B_d at rest, against the exact zero-order hold
    A0, B0 = lpv_matrices(TwoLinkArm(), np.zeros(4))
    Bp, Bz = discretize(A0, B0, protocol.Ts, "paper")[1], discretize(A0, B0, protocol.Ts, "zoh")[1]
    f["bd_paper_angle_rows_zero"] = bool(np.all(Bp[:2] == 0.0))
    f["bd_zoh_angle_rows"] = float(np.abs(Bz[:2]).max())
    # -- §5's torque weight: R = 0 against the points of the conclusions chapter's sweep around its best one
    f.update(small_r())
    # -- beyond the paper: the factorial study (paper's box and log scale), the fair study, the fronts, NMPC
    for key, name in (("paper_box", "study.csv"), ("log_box", "study_log.csv")):
        table, counts = controller_effect(load_runs(data / name))
        f[f"factorial_{key}"] = dict(counts)
        f[f"factorial_{key}_better"] = table.loc[(table["a12_mpc_beats_ctc"] > 0.5) & table["significant"],
                                                 "optimizer"].tolist()
    from . import authority

    every = fair.load_fair(data / "fair_study.csv")
    f["fair"] = authority.answer_facts(every, fronts.load_fronts(data / "fronts.csv"))
    f["fair_sentence"] = authority.answer_sentence(f["fair"])
    from .robots import study as robot_study

    f["robots"] = robot_study.verdict_facts(robot_study.load_robots(data / robot_study.ROBOTS_FILE),
                                            robot_study.load_rate(data / robot_study.RATE_FILE))
    arms = robot_study.arms_verdict(robot_study.load_robots(data / robot_study.ARMS_FILE))
    f["arms"] = {"verdict": arms, "share": robot_study.mechanism_share(arms)}
    nmpc = _read(data, "nmpc_step.csv")
    ipopt = nmpc[(nmpc["plant"] == "accurate") & (nmpc["task"] == "step") & (nmpc["controller"] == "NMPC (ipopt)")]
    f["nmpc_ratio"] = float(ipopt["ratio_to_condensed"].iloc[0])
    return f


#: The CTC variants of the robot study, for prose.
VARIANT_WORDS = {"clip": "plain CTC", "scale": "scaled CTC"}


def robots_sentence(rob: dict) -> str:
    """The robot chapter's answer in one sentence, from :func:`tsompc.robots.study.verdict_facts`.

    Each clause is there only for the robots ``rob`` holds (the paper's arm in either plane, the UR5 with 3 or
    6 joints), and counts read as counts ("none of the 3 optimizers", "all 3 optimizers")."""
    two = [r for r in ("two-link", "two-link-vertical") if r in rob]
    ur5 = [r for r in ("ur5-3", "ur5-6") if r in rob]
    if not two and not ur5:
        raise ValueError(f"rob must hold the paper's arm or a UR5; got {sorted(rob)}")
    plane = {"two-link": "in the horizontal plane", "two-link-vertical": "in the vertical plane"}
    names = {"tso": "TSO", "cmaes": "CMA-ES", "random": "random search"}
    clauses = []
    if two:
        bits = []
        for r in two:
            bit = (f"with {of_total(rob[r]['counts']['mpc_better'], rob[r]['counts']['n'], 'optimizer')} {plane[r]} "
                   + ("(against each optimizer's better CTC, clipped or with its feedback scaled)"
                      if "scale" in rob[r].get("ctc_variants", ()) else "(against the plain CTC)"))
            c = rob[r]["ctc"]
            if c["median_fod"] < 0:
                bit += (f", where the best CTC cell's median FoD, {_minus(_g3(c['median_fod']))} "
                        f"({names.get(c['optimizer'], c['optimizer'])}-tuned "
                        f"{VARIANT_WORDS.get(c.get('variant'), 'CTC')}), is negative, an artefact of Eq 9 "
                        "({ref}`fair-negative-fod`)")
            bits.append(bit)
        clauses.append(f"on the paper's arm the MPC tunes better {'; '.join(bits)}")
    if ur5:
        always = sorted(set.intersection(*(set(rob[r]["ctc_always_feasible"]) for r in ur5)))
        pairs = "; ".join(f"{r.split('-')[1]} joints: {_g3(rob[r]['ctc']['median_fod'])} ({names.get(rob[r]['ctc']['optimizer'])}-CTC) "
                          f"against {_g3(rob[r]['mpc']['median_fod'])} ({names.get(rob[r]['mpc']['optimizer'])}-MPC)"
                          for r in ur5)
        wins = [rob[r]["ctc"]["median_fod"] < rob[r]["mpc"]["median_fod"] for r in ur5]
        verdict = ("the best-tuned CTC beats the best-tuned MPC" if all(wins) else
                   "the best-tuned MPC beats the best-tuned CTC" if not any(wins) else "the verdict is mixed")
        joints = listing(r.split("-")[1] for r in ur5)
        text = (f"on the UR5, a six-joint industrial arm (its wrist locked: 3 joints; whole: 6), whose velocity limits "
                f"bind and Eq 6 does not know, {verdict} (median FoD, {pairs})"
                if joints == "3 and 6" else
                f"on the UR5, a six-joint industrial arm ({joints} joints), whose velocity limits bind and Eq 6 does "
                f"not know, {verdict} (median FoD {pairs})")
        text += (f", though only {listing(names.get(o, o) for o in always)} tunes that CTC to a feasible design "
                 f"in every run" if always else ", though no optimizer tunes that CTC to a feasible design in every run")
        swept = [r for r in ur5 if "rate_best" in rob[r]]
        if swept:
            rate = "; ".join(f"{r.split('-')[1]} joints: {_g3(rob[r]['rate_best'])} against {_g3(rob[r]['ctc_best_run'])}"
                            for r in swept)
            energy = [rob[r]["rate_best_u_l2"] / rob[r]["ctc"]["median_u_l2"] for r in swept]
            clauses.append(text)
            text = ("with the velocity limits in its QP and its one rate weight swept over 15 values (not tuned), "
                    "the MPC "
                     + ("beats every tuned CTC run" if all(rob[r]["rate_best"] < rob[r]["ctc_best_run"] for r in swept)
                        else "does not beat every tuned CTC run")
                     + f" (best FoD {rate}), at {span(min(energy), max(energy), lambda e: f'{e:.1f}')} times the best "
                     "CTC cell's median energy, with a limit in its QP that the CTC has no counterpart for")
        clauses.append(text)
    out = " ".join(f"{c[0].upper()}{c[1:]}." for c in clauses)       # one sentence per robot and per finding
    return ("Does it carry over to models of real manipulators (pinocchio models at their own torque limits"
            + (" and the UR5's velocity limits" if ur5 else "") + f", accurate plant)? {out}")


def ordering_readings() -> dict:
    """Under how many of the 128 readings of :data:`tsompc.readings.READING_SPACE` the paper's printed TSO-MPC
    settles sooner and overshoots less, on both links, than every printed CTC (``holds``), of the readings
    under which its loop settles at all (``settles``; the literal pseudo-inverse of Eq 3 makes it diverge),
    and of all (``total``): whether the §4.1 ordering depends on a reading the paper leaves open."""
    from .readings import reading_values

    values = reading_values()
    values = values[values["point"] == "paper optimum"]
    holds = settles = total = 0
    for _, g in values.groupby(list(READING_NAMES), sort=False):
        total += 1
        mpc = g["controller"] == "TSO-MPC"
        ts, os_ = g["quantity"] == "ts", g["quantity"] == "os"
        mpc_ts = g.loc[mpc & ts, "ours"].to_numpy(float)
        if not np.isfinite(mpc_ts).all():
            continue
        settles += 1
        holds += bool(mpc_ts.max() < g.loc[~mpc & ts, "ours"].min()
                      and g.loc[mpc & os_, "ours"].max() < g.loc[~mpc & os_, "ours"].min())
    return {"holds": holds, "settles": settles, "total": total}


def small_r() -> dict:
    """§5's torque weight on the paper's simulator: FoD at R = 0 (``fod_R0``) and at the best R
    (``R_best``, ``fod_R_best``) of the conclusions chapter's sweep (R = 0 and ``TORQUE_SWEEP``, R1 = R2 = R, at
    Table 1's Q1, Q2), and whether every larger R of the sweep, up to ``R_max``, gives a higher FoD
    (``rising_above_best``): the home's numbers, for any page."""
    from .protocol import Protocol, mpc_objective

    p = PAPER_TABLE1["TSO-MPC"]
    R = np.r_[0.0, TORQUE_SWEEP]
    J = mpc_objective(Protocol())(np.column_stack([np.full_like(R, p["Q1"]), np.full_like(R, p["Q2"]), R, R]))
    best = int(np.argmin(J))
    # above the best R, larger is worse: every larger R of the sweep has a higher FoD (inf: never settles)
    rising = bool(np.all(J[best + 1:] > J[best]))
    return {"fod_R0": float(J[0]), "fod_R_best": float(J[best]), "R_best": float(R[best]), "rising_above_best": rising,
            "R_max": float(R[-1]), "n_R": len(R)}


def facts(data=DATA) -> dict:
    """Every number the verdict quotes, computed from ``data`` (cached per directory; a copy)."""
    return dict(_facts(str(Path(data).resolve())))


def _pct(x: float) -> str:
    return f"{100 * x:+.1f} %"


def _g3(x: float) -> str:
    return number(x, 3, zeros=True)


def claims_table(data=DATA) -> pd.DataFrame:
    """The paper's claims, the paper's value, ours, the verdict, the confidence with its reason, the chapter.

    ``ours`` and the reason of ``confidence`` are one short clause each (the chapter holds the detail);
    ``chapter`` is the MyST label of the section that holds the evidence.
    """
    f = facts(data)
    os_paper = [v for c in _CTCS for v in PAPER_TABLE1[c]["overshoot"]]
    ts_paper = {c: max(PAPER_TABLE1[c]["settling_time"]) for c in PAPER_TABLE1}
    os_worst = {c: max(PAPER_TABLE1[c]["overshoot"]) for c in PAPER_TABLE1}
    minus = ("contradicted" if f["minus_settle"] == 0 else "partly reproduced")
    n_designs = len(PAPER_TABLE1)
    E = Evidence
    steps_r = (f["fod_R0"] - f["fod_R_best"]) / f["fod_step"]
    rows = [
        ("§4.1, Table 1: the CTC overshoots of the printed gains",
         f"{min(os_paper):.2f} to {max(os_paper):.2f} %",
         f"all ten within {sci(f['os_dev_error_law'], 0)} percentage points, from the Euler error law alone",
         "reproduced", E(2, len(os_paper), True, True, "the Euler plant"),
         "measures-overshoot-fod"),
        ("§4.1, Table 1 as a whole",
         f"{f['n_numbers']} numbers",
         f"{f['n_match']} of {f['n_numbers']} on the paper's simulator; only {f['n_match_accurate']} of "
         f"{f['n_numbers']} on the accurate plant",
         "reproduced", E(1, f["n_numbers"], True, True, f"the best of {f['n_readings']}"),
         "tuning-readings"),
        ("§4.1: TSO's optimum beats the trial-and-error weights",
         f"FoD {PAPER_TABLE1['TSO-MPC']['fod']} against {PAPER_TRIAL_AND_ERROR['fod']}",
         f"both {fod(f['fod_optimum'])} (the paper's weights, its simulator): the FoD does not tell them apart",
         "not testable as printed", E(1, 2, False, True, "the paper's times appear to be interpolated, ours are sampled"),
         "errata-sampled-optimum"),
        ("§4.1, Table 1 re-tuned: TSO-MPC has the lowest FoD",
         f"{PAPER_TABLE1['TSO-MPC']['fod']} against {f['paper_ctc_fod'][0]:.3f} to {f['paper_ctc_fod'][1]:.3f}",
         f"best {fod(f['mpc_fod_best'])} against {fod(f['ctc_fod_best_min'])} (our tuning); "
         f"{f['mpc_failed']} of {f['mpc_trials']} TSO-MPC trials never settles",
         "partly reproduced", E(1, f["mpc_trials"], True, True, "re-tuned under the reading chosen on Table 1"), "tuning-table1"),
        ("§4.1, §5: TSO-MPC settles faster, overshoots less than every CTC",
         f"worst link: {ts_paper['TSO-MPC']:.2f} s, {os_worst['TSO-MPC']:.1f} % against ≥ "
         f"{at_least(min(ts_paper[c] for c in _CTCS), 2)} s, ≥ {at_least(min(os_worst[c] for c in _CTCS), 1)} %",
         f"{f['mpc_ts_max']:.2f} s, {f['mpc_os_max']:.1f} % against ≥ {at_least(f['ctc_ts_min'], 2)} s, "
         f"≥ {at_least(f['ctc_os_min'], 1)} % (our tuning; CTC torque unbounded, gains ≤ 50)", "reproduced",
         E(2, 2 * n_designs, True, f["ordering_readings"]["holds"] < f["ordering_readings"]["settles"],
           "chosen on them; " + ("all " if f["ordering_readings"]["holds"] == f["ordering_readings"]["settles"] else
                                 f"{f['ordering_readings']['holds']} of the ")
           + f"{f['ordering_readings']['settles']} readings that settle agree"),
         "conclusions-settling"),
        ("§4.2, Table 2: TSO-MPC has the lowest IAE, ITAE, ISE, ITSE",
         ", ".join(f"{k} {_g3(PAPER_TABLE2['TSO-MPC'][k])}" for k in _INDICES),
         ("lowest on all four" if f["t2_mpc_lowest"] else "not lowest on all four")
         + f", within {100 * max(abs(v) for v in f['t2_mpc_rel'].values()):.1f} % of the paper",
         "reproduced" if f["t2_mpc_lowest"] else "not reproduced",
         E(1, len(_INDICES) * len(PAPER_TABLE2), not f["t2_itse_lowest_both"], not f["t2_itse_lowest_both"],
           "the paper's simulator; lowest under both ITSE readings" if f["t2_itse_lowest_both"] else
           "the ITSE read as the integral of (t e)²"), "setpoint-table2"),
        ("§4.3, Figures 4-5: TSO-MPC tracks the trajectory of Eq 12", "figures only",
         f"largest error {number(f['tracking_max'], 2)} rad after 2 s (our tuned TSO-MPC, the paper's simulator)",
         "reproduced",
         E(1, f["tracking_n"], False, False, "figures only; ours: each joint's error"), "trajectory-figure5"),
        ("§4.4: +50 % mass or length errors leave an ignorable steady-state error", "Figures 6-7",
         ("both settle, no steady-state error" if f["plus_settle"] and f["plus_ess"] == 0 else
          f"largest steady-state error {sci(f['plus_ess'])} rad" if f["plus_settle"] else "not all settle"),
         "reproduced" if f["plus_settle"] else "not reproduced",
         E(1, 4, False, True, "figures only; ours: 4 runs"), "robustness-verdict"),
        ("§4.4: −50 % mass or length errors leave an ignorable steady-state error", "Figures 6-7",
         f"{'neither settles' if f['minus_settle'] == 0 else str(f['minus_settle']) + ' of 2 settle'} on the step; "
         + ("both trajectory runs diverge" if f["minus_fourier_stopped"] == 2 else
            f"{f['minus_fourier_stopped']} of the 2 trajectory runs diverge"), minus,
         E(1, 4, False, True, "figures only; ours: 4 runs"), "robustness-verdict"),
        ("§5: the smaller the torque weight R, the better", "R = 0 at the optimum",
         f"R = {f['R_best']:.2g} gives FoD {fod(f['fod_R_best'])}, R = 0 {fod(f['fod_R0'])} (Table 1's Q)"
         + (f"; worse with every larger R to {f['R_max']:g}" if f["rising_above_best"] else ""),
         "partly reproduced" if f["rising_above_best"] else "contradicted",
         E(2, f["n_R"], False, True, f"sampled times; a gap of {steps_r:.0f} FoD steps"),
         "conclusions-small-r"),
        ("§5: every algorithm reaches a small steady-state error", "stated",
         f"at most {sci(f['ess_max'])} rad", "reproduced",
         E(2, 2 * n_designs, False, False, "every printed design, both simulators"), "conclusions-ess"),
    ]
    rows = [(claim, paper, ours, v, f"{grade(e, v)}: {criteria(e, v)}; {e.reason}", where)
            for claim, paper, ours, v, e, where in rows]
    table = pd.DataFrame(rows, columns=["claim", "paper", "ours", "verdict", "confidence", "chapter"])
    assert table["verdict"].isin(VERDICTS).all()
    assert table["confidence"].str.split(":").str[0].isin((*CONFIDENCES, "none")).all()
    return table


#: The arms of the issue-22 study, for prose.
ARM_WORDS = {"ur5-3-cyl": "the UR5 with its wrist locked (3 joints)", "ur5-6-cyl": "the whole UR5 (6 joints)",
             "panda": "the Franka Panda (7 joints)"}
_TUNER = {"tso": "TSO", "cmaes": "CMA-ES", "random": "random search"}


def arms_sentence(verdict: pd.DataFrame, share: pd.DataFrame) -> str:
    """The robot chapter's verdict on the arms at equal knowledge of the limits, one clause per arm, from
    :func:`tsompc.robots.study.arms_verdict` and :func:`~tsompc.robots.study.mechanism_share`: the winner by the
    best cells with its grade, both medians with their tuners, the energy ratio, and the share of the margin of the
    MPC that alone knew the limits that was the CTC's missing mechanism."""
    both = verdict[verdict["knows"] == "both"].set_index("robot")
    if both.empty:
        raise ValueError("verdict must hold a robot compared with both controllers knowing the limits")
    sh = share.set_index("robot") if len(share) else share
    clauses = []
    for r, v in both.iterrows():
        w = v["winner"].lower()
        lose = "ctc" if w == "mpc" else "mpc"
        med = lambda c: (_g3(v[f"{c}_fod"]) if np.isfinite(v[f"{c}_fod"]) else "no feasible design in the median run")
        text = (f"on {ARM_WORDS.get(r, r)} the {w.upper()} wins ({v['grade']}; median FoD {med(w)} "
                f"({_TUNER[v[f'{w}_optimizer']]}-tuned) against {med(lose)} ({_TUNER[v[f'{lose}_optimizer']]}-tuned), "
                f"the MPC at {v['energy_ratio']:.2f} times the CTC's energy")
        if r in getattr(sh, "index", ()) and np.isfinite(sh.loc[r, "share"]):
            m, q = sh.loc[r, "margin_mpc"], sh.loc[r, "share"]
            b = sh.loc[r, "margin_both"]
            text += (f"; of the {m:.1f}-fold margin of the MPC that alone knew the limits, "
                     + (f"none remains once the CTC knows them (the CTC then wins {1 / b:.2f}-fold): all of it, and "
                        "more, was the CTC's missing mechanism" if q > 1 else
                        f"{b:.2f}-fold remains once the CTC knows them: {100 * q:.0f} % of it, on a log scale, was the "
                        "CTC's missing mechanism"))
        elif r in getattr(sh, "index", ()):
            text += "; the MPC did not win even when it alone knew the limits"
        clauses.append(text + ")")
    return ("With both controllers knowing the limits that bind (the MPC the velocity limits, and the position limits "
            "a task can reach, in its QP; the CTC through a reference within the velocity, acceleration and jerk "
            "limits), at each arm's own limits, on a step that keeps every link 0.05 m above the mount, each family "
            "tuned by TSO, CMA-ES and random search from 10 seeds, the winner by the best cells' median FoD: "
            + "; ".join(clauses) + ".")


def fair_summary(fair: dict) -> str:
    """The fair chapter's answer in two clauses for the front page, from :func:`tsompc.authority.answer_facts`
    (the chapter itself states it in full, :func:`tsompc.authority.answer_sentence`)."""
    from .authority import FEW_SAMPLES, SWEEP_OPTIMIZERS, SWEEP_SEEDS, _best_cells_itae as best_cells_itae
    from .names import OPTIMIZER_NAMES

    tuners = listing(OPTIMIZER_NAMES[o] for o in SWEEP_OPTIMIZERS)
    text = (f"It depends on the actuator's authority. By the fair comparison's best-cell rule (each family in its "
            f"best-tuned cell: the optimizer and variant of lowest median time-weighted absolute error, ITAE; "
            f"{tuners} tuning each from {SWEEP_SEEDS} seeds on the paper's simulator), "
            f"{best_cells_itae(fair)}; at 500 N m, the "
            f"few-sample regime (a step of fewer than {FEW_SAMPLES} samples), the MPC spends {fair['energy_vs_scale']['itae']:.2f} times the energy of the CTC that "
            f"scales its torque to the limit when both are tuned for the ITAE"
            + (f", {fair['energy_vs_scale']['fod']:.2f} times when both are tuned for Eq 9"
               if "fod" in fair["energy_vs_scale"] else ""))
    if "fronts" in fair:
        from .fronts import verdict_words

        text += ("; on the trade-off fronts of FoD, peak torque, energy and robustness the hypervolume's verdict is "
                 + "; ".join(f"at {u:g} N m {verdict_words(v, 'with c_min')}, and without robustness "
                             f"{verdict_words(v, 'without c_min')}"
                             for u, v in sorted(fair["fronts"].items(), reverse=True)))
    return text + "."


def beyond(data=DATA) -> dict:
    """One quotable sentence per "beyond the paper" question, keyed by the chapter's MyST label."""
    f = facts(data)
    pb, lb = f["factorial_paper_box"], f["factorial_log_box"]
    return {
        "factorial": (
            f"Is it the optimizer or the controller, under the paper's unequal conditions? In the paper's search "
            f"box the MPC is significantly better than the CTC with {pb['mpc_better']} of {pb['n']} optimizers "
            f"({', '.join(o.upper() for o in f['factorial_paper_box_better'])}) and worse with {pb['mpc_worse']}; "
            f"searched on a log scale it is better with {lb['mpc_better']} of {lb['n']}: the box, not TSO, decides."),
        "chapter-fair": "Is the MPC better at the same actuator, in boxes that bind neither? " + fair_summary(f["fair"]),
        "chapter-robots": robots_sentence({r: v for r, v in f["robots"].items() if r.startswith("two-link")})
        + " " + arms_sentence(f["arms"]["verdict"], f["arms"]["share"]),
        "chapter-nmpc": (
            f"What would the nonlinear MPC that §1 calls too costly cost? IPOPT takes {f['nmpc_ratio']:.0f} times "
            f"the compiled LPV-MPC's time per step (accurate plant, unit step, one benchmark run)."),
    }
