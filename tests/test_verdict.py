"""The front page's verdict (tsompc.verdict), recomputed from book/data: it fails if a number drifts."""

import numpy as np
import pandas as pd
import pytest

from tsompc import verdict
from tsompc.paper import PAPER_TABLE1
from tsompc.protocol import Protocol, mpc_objective


@pytest.fixture(scope="module")
def facts():
    return verdict.facts()


def test_readings_and_table1(facts):
    assert (facts["n_readings"], facts["n_numbers"], facts["n_match"], facts["n_match_second"]) == (128, 30, 28, 27)
    assert facts["n_match_accurate"] == 2
    # the MPC's prediction model is decided by its two settling times only
    assert facts["mpc_ts_by_discretization"] == {"euler": 2, "paper": 1, "zoh": 0, "paper-pinv-Ad": 0}
    assert facts["te_worse_readings"] == 0
    assert facts["fod_optimum"] == facts["fod_trial_and_error"]
    assert round(facts["fod_optimum"] / facts["fod_step"]) == 14


def test_euler_error_law_reproduces_the_ctc_overshoots(facts):
    # the closed form and the package's simulator agree with each other and with Table 1
    assert facts["n_os_ctc_error_law"] == 10 and facts["os_dev_error_law"] < 1e-4
    assert facts["os_dev_paper_sim"] < 1e-4 and facts["os_dev_accurate"] > 0.3
    kp, kd = 49.5653, 11.2297          # GWO-CTC link 1, physical names (Table 1 prints them swapped)
    assert abs(verdict.euler_error_law_overshoot(kp, kd) - PAPER_TABLE1["GWO-CTC"]["overshoot"][0]) < 1e-4


def test_the_rest(facts):
    assert facts["mpc_failed"] == 1 and facts["mpc_trials"] == 6
    assert facts["t2_mpc_lowest"] and max(abs(v) for v in facts["t2_mpc_rel"].values()) < 0.01
    assert facts["tracking_max"] < 1e-3
    assert facts["plus_settle"] and facts["minus_settle"] == 0
    assert facts["bd_paper_angle_rows_zero"] and facts["bd_zoh_angle_rows"] > 1e-3
    assert facts["factorial_paper_box_better"] == ["tso"] and facts["factorial_log_box"]["mpc_better"] == 8
    fair = facts["fair"]
    assert all(c["mpc_better"] == 8 for c in fair["plain"].values())          # against the plain CTC at 500 N m
    assert fair["few_sample"] == [500.0, 100.0] and round(fair["samples"][500.0]) == 4
    assert 0.9 < fair["energy_vs_scale"]["itae"] < 1.2 < 2 < fair["energy_vs_clip"]["itae"]
    assert fair["fronts"][500.0]["answer"] == "depends on the reference" and facts["nmpc_ratio"] > 20


def test_torque_weight_sample_holds_the_sweeps_best(facts):
    p = PAPER_TABLE1["TSO-MPC"]
    R = np.r_[0.0, verdict.TORQUE_SWEEP]
    J = mpc_objective(Protocol())(np.column_stack([np.full_like(R, p["Q1"]), np.full_like(R, p["Q2"]), R, R]))
    assert R[np.argmin(J)] == facts["R_best"] and J.min() == facts["fod_R_best"]
    assert facts["fod_R0"] - facts["fod_R_best"] >= facts["fod_step"]


def test_claims_table(facts):
    table = verdict.claims_table()
    assert list(table.columns) == ["claim", "paper", "ours", "verdict", "confidence", "chapter"]
    assert table["verdict"].value_counts().to_dict() == {
        "reproduced": 7, "contradicted": 1, "not testable as printed": 1, "partly reproduced": 2}
    assert table["confidence"].str.contains(": ").all()
    text = " ".join(table["ours"])
    assert "28 of 30" in text and "1 of 6" in text
    assert not table["claim"].str.startswith("Eq ").any()                    # equations are not graded as results
    assert set(verdict.beyond()) == {"factorial", "chapter-fair", "chapter-robots", "chapter-nmpc"}
    # the front page's table reads in a minute: short cells, no e-notation
    assert not table[["paper", "ours"]].apply(lambda c: c.str.contains(r"\de[-+]\d")).any().any()
    assert (table["ours"].str.len() <= 90).all() and (table["confidence"].str.len() <= 130).all()
    fair = verdict.beyond()["chapter-fair"]
    assert "depends on the actuator's authority" in fair and "few-sample regime" in fair
    # the best-cell rule named, the 500 N m margin and the lead below it stated, the energy under both objectives
    assert "best-cell rule" in fair and "1.3 % below the CTC's at 500 N m" in fair
    assert "10 to 21 % above it at every lower limit" in fair and "neither significantly" not in fair
    assert "1.05 times" in fair and "tuned for the ITAE" in fair and "1.83 times when both are tuned for Eq 9" in fair
    assert "neither dominates" not in fair and "TSO and CMA-ES tuning each from 10 seeds on the paper's simulator" in fair
    # the fronts' verdict per objective set: with robustness the CTC's at 3 of 4 references at 500 N m, a tie at 10
    assert ("at 500 N m the CTC's at 3 of 4 reference points (no significant difference at the other), and without "
            "robustness the MPC's at every reference point; at 10 N m a tie at every reference point") in fair
    robots = verdict.beyond()["chapter-robots"]
    assert "models of real manipulators" in robots and "with all 3 optimizers in the vertical plane" in robots
    # the horizontal plane's deciding CTC cell has a negative median FoD, flagged as Eq 9's artefact
    assert "is negative, an artefact of Eq 9" in robots and "−0.00771" in robots
    # the arms at equal knowledge of the limits, each with its winner and grade; the first study's UR5 verdict,
    # superseded, is not on the front page
    assert "With both controllers knowing the limits that bind" in robots and "on a log scale" in robots
    both = verdict.facts()["arms"]["verdict"].query("knows == 'both'")
    assert list(both["robot"]) == ["ur5-3-cyl", "ur5-6-cyl", "panda"]
    for _, v in both.iterrows():
        assert f"on {verdict.ARM_WORDS[v['robot']]} the {v['winner']} wins ({v['grade']}; median FoD" in robots
    assert "the best-tuned CTC beats" not in robots and "swept over 15" not in robots and "UR5-3" not in robots


def test_every_grade_follows_the_rule():
    """The rule applied to every combination of the evidence's attributes, and every row of the table graded by
    it: a chosen reading that another reading could overturn, or fewer than three numbers, is weak; two lines
    without an open reading strong (a chosen reading included, when every reading gives the verdict)."""
    E = verdict.Evidence
    for lines in (1, 2, 3):
        for values in (0, 2, 3, 30):
            for selection in (False, True):
                for sensitive in (False, True):
                    g = verdict.grade(E(lines, values, selection, sensitive, "x"), "reproduced")
                    expected = ("weak" if (selection and sensitive) or values < 3 else
                                "strong" if lines >= 2 and not sensitive else "moderate")
                    assert g == expected
                    assert verdict.grade(E(lines, values, selection, sensitive, "x"), "not testable as printed") == "none"
    table = verdict.claims_table()
    grades = table["confidence"].str.split(":").str[0]
    assert grades.isin((*verdict.CONFIDENCES, "none")).all()
    # every row's reason opens with the rule's own criterion, in the rule's words
    words = {"weak": ("a reading chosen on these numbers", "only "), "strong": ("lines of evidence agree, no open reading",),
             "moderate": ("one line of evidence", "but an open convention could turn it"), "none": ("not graded",)}
    for grade_, reason in zip(grades, table["confidence"].str.split(": ", n=1).str[1]):
        assert any(w in reason.split("; ")[0] for w in words[grade_]), (grade_, reason)
    for w in ("fewer than three numbers", "one line of evidence", "a figure", "a run", "lines of evidence"):
        assert w in verdict.GRADING_RULE, w
    for e, v in ((E(1, 2, False, False, ""), "weak"), (E(1, 4, False, True, ""), "moderate"),
                 (E(2, 4, False, False, ""), "strong"), (E(2, 4, False, True, ""), "moderate")):
        assert verdict.grade(e, "reproduced") == v and verdict.criteria(e, "reproduced")
    assert ((grades == "none") == (table["verdict"] == "not testable as printed")).all()
    by_claim = dict(zip(table["claim"], grades))
    assert by_claim["§4.1, Table 1 as a whole"] == "weak"                    # a reading chosen on these numbers
    # the ordering is scored on numbers the reading was chosen on, but holds under every reading whose MPC settles
    ordering = table.set_index("claim").loc["§4.1, §5: TSO-MPC settles faster, overshoots less than every CTC"]
    assert ordering["confidence"].startswith("strong") and "chosen on them; all 96 readings that settle agree" in ordering["confidence"]
    assert "CTC torque unbounded, gains ≤ 50" in ordering["ours"]
    # above the best torque weight every larger one is worse: §5's trend holds there, not down to R = 0
    small_r = table.set_index("claim").loc["§5: the smaller the torque weight R, the better"]
    assert small_r["verdict"] == "partly reproduced" and "worse with every larger R" in small_r["ours"]
    # the overshoots match to 10⁻⁴, but only on the Euler plant, a reading chosen on Table 1
    assert by_claim["§4.1, Table 1: the CTC overshoots of the printed gains"] == "weak"
    # a claim shown only in a figure is graded on the numbers of ours it rests on: two joints' errors, weak;
    # the §4.4 rows rest on four runs each
    assert by_claim["§4.3, Figures 4-5: TSO-MPC tracks the trajectory of Eq 12"] == "weak"
    assert by_claim["§4.4: +50 % mass or length errors leave an ignorable steady-state error"] == "moderate"


def test_sci():
    assert verdict.sci(6.62e-05, 0) == "7×10⁻⁵" and verdict.sci(5.33e-4) == "5.3×10⁻⁴" and verdict.sci(0.0) == "0"


def test_steady_state_error_is_the_printed_designs_on_both_simulators(facts):
    replay = pd.read_csv(verdict.DATA / "table1_replay.csv")
    assert facts["ess_max"] == replay[["ess_link1", "ess_link2"]].to_numpy().max() < 1e-8


def _robot(mpc_better, n=3, ctc=0.2, mpc=0.5, rate=None):
    r = {"counts": {"mpc_better": mpc_better, "n": n}, "ctc_variants": ("clip",), "ctc_always_feasible": ["tso"],
         "ctc": {"median_fod": ctc, "optimizer": "tso", "median_u_l2": 10.0},
         "mpc": {"median_fod": mpc, "optimizer": "cmaes"}}
    if rate is not None:
        r.update(rate_best=rate, ctc_best_run=0.1, rate_best_u_l2=15.0)
    return r


def test_robots_sentence_reads_in_its_degenerate_cases():
    """Counts of 0 and all, one robot of a kind, the MPC winning everywhere, no rate sweep: no empty clause."""
    only_arm = verdict.robots_sentence({"two-link": _robot(0)})
    assert "none of the 3 optimizers in the horizontal plane" in only_arm
    assert "UR5" not in only_arm and "()" not in only_arm and " ;" not in only_arm and only_arm.endswith(").")
    every = verdict.robots_sentence({"two-link": _robot(3), "ur5-6": _robot(1, ctc=0.9, mpc=0.3)})
    assert "with all 3 optimizers" in every and "On the UR5, a six-joint industrial arm (6 joints)" in every
    assert "the best-tuned MPC beats the best-tuned CTC" in every and "sweep" not in every
    mixed = verdict.robots_sentence({"ur5-3": _robot(1, rate=0.05), "ur5-6": _robot(1, ctc=0.9, mpc=0.3, rate=0.05)})
    assert "the verdict is mixed" in mixed and "at 1.5 times" in mixed and "1.5 to 1.5" not in mixed
    assert mixed.startswith("Does it carry over") and "(its wrist locked: 3 joints; whole: 6)" in mixed
    assert "negative" not in mixed                        # no negative FoD, no flag
    flagged = verdict.robots_sentence({"two-link": _robot(2, ctc=-0.0077)})
    assert "−0.0077" in flagged and "an artefact of Eq 9" in flagged
    with pytest.raises(ValueError, match="rob must hold"):
        verdict.robots_sentence({})


def test_the_grades_that_a_reading_could_touch_are_computed_from_it():
    """§4.1's ordering holds under every reading whose MPC settles (the 32 others are the diverging literal
    pseudo-inverse of Eq 3); Table 2's MPC is lowest under both ITSE readings, so neither grade rests on a
    reading chosen on its numbers; §5's R verdict is about two samples of FoD, so the sampled-time
    convention could touch it (moderate, not strong)."""
    f = verdict.facts()
    assert f["ordering_readings"] == {"holds": 96, "settles": 96, "total": 128}
    assert f["t2_itse_lowest_both"]
    grades = verdict.claims_table().set_index("claim")["confidence"].str.split(":").str[0]
    assert grades["§4.1, §5: TSO-MPC settles faster, overshoots less than every CTC"] == "strong"
    assert grades["§4.2, Table 2: TSO-MPC has the lowest IAE, ITAE, ISE, ITSE"] == "moderate"
    assert grades["§5: the smaller the torque weight R, the better"] == "moderate"


def test_the_front_pages_fair_summary_reads_in_its_degenerate_cases():
    """One limit compared, no fronts, fronts with two different verdicts: no empty clause, no "1 to 1"."""
    base = {"best_levels": {"itae": {500.0: {"answer": "MPC", "ratio": 0.987}}}, "samples": {500.0: 4.0},
            "energy_vs_scale": {"itae": 1.05}}
    text = verdict.fair_summary(base)
    assert "the MPC's median ITAE is 1.3 % below the CTC's at 500 N m (significant), where the fastest step takes 4 samples;" in text
    assert "fronts" not in text and "lower limit" not in text and "Eq 9" not in text
    assert text.endswith("when both are tuned for the ITAE.")
    def front(mpc=(), ctc=()):
        return {"n_references": 2, "wins": {k: [(o, r) for o in ("with c_min", "without c_min") for r in refs]
                                            for k, refs in (("mpc", mpc), ("ctc", ctc))}}

    fronts = dict(base, fronts={10.0: front(ctc=(1, 2)), 500.0: front(mpc=(1,))})
    assert verdict.fair_summary(fronts).endswith(
        "the hypervolume's verdict is at 500 N m the MPC's at 1 of 2 reference points (no significant difference at "
        "the other), and without robustness the MPC's at 1 of 2 reference points (no significant difference at the "
        "other); at 10 N m the CTC's at every reference point, and without robustness the CTC's at every reference point.")


def test_a_lower_bound_is_rounded_down():
    from tsompc.prose import at_least as _floor

    assert _floor(1.69, 1) == "1.6" and _floor(1.7884, 1) == "1.7" and _floor(0.52, 2) == "0.52"
    assert _floor(0.3, 1) == "0.3"                        # 0.3 * 10 is 3.0000000000000004: not 2.9


def _arms_row(robot, knows, mpc, ctc, better=3, worse=0, energy=1.5):
    winner = "MPC" if mpc < ctc else "CTC"
    from tsompc.robots.study import arms_grade

    return {"robot": robot, "knows": knows, "mpc_fod": mpc, "ctc_fod": ctc, "mpc_optimizer": "tso",
            "ctc_optimizer": "cmaes", "winner": winner, "grade": arms_grade(winner, better, worse),
            "energy_ratio": energy, "margin": ctc / mpc}


def test_the_arms_sentence_names_winner_grade_tuners_energy_and_the_missing_mechanism():
    from tsompc.robots.study import mechanism_share

    v = pd.DataFrame([_arms_row("ur5-3-cyl", "mpc", 0.1, 0.4), _arms_row("ur5-3-cyl", "both", 0.1, 0.2),
                      _arms_row("panda", "mpc", 0.3, 0.2, better=0, worse=3),
                      _arms_row("panda", "both", 0.3, 0.25, better=0, worse=2, energy=0.8),
                      _arms_row("ur5-6-cyl", "mpc", 0.1, 0.3), _arms_row("ur5-6-cyl", "both", 0.2, 0.1, 0, 1)])
    share = mechanism_share(v)
    assert share.set_index("robot").loc["ur5-3-cyl", "share"] == pytest.approx(0.5)        # log 2 / log 4
    assert np.isnan(share.set_index("robot").loc["panda", "share"])                         # the MPC alone lost
    text = verdict.arms_sentence(v, share)
    assert "on the UR5 with its wrist locked (3 joints) the MPC wins (strong; median FoD 0.100 (TSO-tuned) against " \
           "0.200 (CMA-ES-tuned), the MPC at 1.50 times the CTC's energy; of the 4.0-fold margin" in text
    assert "2.00-fold remains once the CTC knows them: 50 % of it, on a log scale, was the CTC's missing mechanism" in text
    assert "on the Franka Panda (7 joints) the CTC wins (moderate;" in text and "0.80 times" in text
    assert "the MPC did not win even when it alone knew the limits" in text
    assert "the whole UR5 (6 joints) the CTC wins (weak;" in text and "(the CTC then wins 2.00-fold): all of it, and more" in text
    with pytest.raises(ValueError, match="both controllers"):
        verdict.arms_sentence(v[v["knows"] == "mpc"], share)


def test_the_arms_grade_follows_its_rule():
    from tsompc.robots.study import ARMS_RULE, arms_grade

    assert [arms_grade("MPC", b, 0) for b in (3, 2, 1, 0)] == ["strong", "moderate", "weak", "weak"]
    assert arms_grade("CTC", 3, 0) == "weak" and arms_grade("CTC", 0, 3) == "strong"
    assert "lower median FoD" in ARMS_RULE and "moderate when two of them do" in ARMS_RULE
    with pytest.raises(ValueError, match="winner must be MPC or CTC"):
        arms_grade("tie", 0, 0)
