"""Tests of the command line (tsompc.cli, python -m tsompc): the files it writes, their
provenance, determinism across reruns and joblib backends, and that the results stored
under book/data are reproduced from their seeds."""

import contextlib
import io
import json
import subprocess
import sys
from pathlib import Path

import numpy as np
import pandas as pd
import pytest

from tsompc.cli import git_commit, main
from tsompc.paper import TABLE1_CONTROLLERS
from tsompc.protocol import CTC_PARAMETERS, MPC_PARAMETERS, Protocol, config_id, ctc_objective, mpc_objective
from tsompc.tuning import tune
from tsompc.reproducibility import assert_close, check_rerun, platform_record, recorded_platform

SMALL = ["--trials", "2", "--n-agents", "4", "--n-iter", "2", "--seed", "11"]
BOOK_DATA = Path(__file__).resolve().parents[1] / "book" / "data"


@pytest.fixture(scope="module")
def runs(tmp_path_factory):
    """Two runs with the same seeds: one in this process with a progress bar, one on two loky workers."""
    a, b = tmp_path_factory.mktemp("a"), tmp_path_factory.mktemp("b")
    err = io.StringIO()
    with contextlib.redirect_stderr(err):
        assert main(["reproduce", *SMALL, "--out", str(a)]) == 0
    assert main(["reproduce", *SMALL, "--out", str(b), "--no-progress", "--jobs", "2", "--backend", "loky"]) == 0
    return a, b, err.getvalue()


def test_same_seeds_give_identical_csvs_whatever_the_workers(runs):
    a, b, _ = runs
    files = sorted(p.name for p in a.glob("*.csv"))
    assert files == sorted(p.name for p in b.glob("*.csv"))
    for name in files:
        assert (a / name).read_bytes() == (b / name).read_bytes(), name


def test_the_files_and_their_columns(runs):
    a, _, _ = runs
    t1 = pd.read_csv(a / "table1.csv")
    assert list(t1["controller"]) == list(TABLE1_CONTROLLERS)
    required = {"controller", "fod_mean", "fod_std", *MPC_PARAMETERS, *CTC_PARAMETERS, "ts_link1", "ts_link2",
                "os_link1", "os_link2", "tsompc_version", "config_id", "root_seed"}
    assert required <= set(t1.columns)
    rep = pd.read_csv(a / "table1_replay.csv")
    assert required <= set(rep.columns) and set(rep["point"]) == {"paper optimum", "trial and error"}
    te = rep[rep["point"] == "trial and error"]
    assert te[["Q1", "Q2", "R1", "R2"]].drop_duplicates().values.tolist() == [[0.1, 50.0, 0.0, 0.0]]
    t2 = pd.read_csv(a / "table2.csv")
    assert list(t2.columns[:5]) == ["controller", "IAE", "ITAE", "ISE", "ITSE"]
    for name in ("fig2_convergence", "fig3_step", "fig4_reference", "fig5_tracking", "fig6_7_robustness",
                 "readings", "robustness_summary", "robustness_scan", "tracking_summary", "table1_trials"):
        assert (a / f"{name}.csv").stat().st_size > 0
    conv = pd.read_csv(a / "fig2_convergence.csv")
    assert len(conv) == len(TABLE1_CONTROLLERS) * 2 * 2 and {"seed", "iteration", "best_fod"} <= set(conv.columns)


def test_provenance_records_version_configuration_and_seeds(runs):
    a, b, _ = runs
    pa, pb = (json.loads((d / "provenance.json").read_text()) for d in (a, b))
    protocol = Protocol(trials=2, n_agents=4, n_iter=2, root_seed=11)
    assert pa["config_id"] == config_id(protocol) == pd.read_csv(a / "table1.csv")["config_id"].iloc[0]
    assert pa["protocol"] == protocol.to_dict() and pa["root_seed"] == 11
    trials = pd.read_csv(a / "table1_trials.csv")
    for name, seeds in pa["trial_seeds"].items():
        assert trials.loc[trials["controller"] == name, "seed"].tolist() == seeds
    assert pa["tsompc_version"] and set(pa["git"]) == {"commit", "dirty"}
    here = platform_record()
    assert pa["platform"]["simd"] == here["simd"] and pa["platform"]["cpu"] == here["cpu"]
    assert pa["platform"]["blas"] and recorded_platform(pa) == pa["platform"]
    assert (pa["jobs"], pb["jobs"], pb["backend"]) == (1, 2, "loky")
    assert sorted(pa["files"]) == sorted(p.name for p in a.glob("*.csv"))


def test_progress_bar_goes_to_stderr(runs):
    err = runs[2]
    assert "tuning" in err and "12/12" in err and "wrote 14 files" in err


@pytest.mark.parametrize("args, match", [
    (["--trials", "0"], "trials must be an integer >= 1"),
    (["--n-agents", "1"], "--n-agents must be an integer >= 2"),
    (["--jobs", "0"], "--jobs must be an integer >= 1, or -1 for all cores"),
    (["--scheduler", "tcp://127.0.0.1:1"], "--scheduler (a dask scheduler address) needs --backend dask"),
    (["--seed", "-1"], "--seed must be an integer >= 0"),
])
def test_bad_arguments_exit_with_status_2(args, match, tmp_path, capsys):
    assert main(["reproduce", *args, "--out", str(tmp_path)]) == 2
    assert match in capsys.readouterr().err
    assert not list(tmp_path.glob("*.csv"))


def test_python_dash_m_entry_point():
    out = subprocess.run([sys.executable, "-m", "tsompc", "reproduce", "--help"], capture_output=True, text=True,
                         timeout=60)
    assert out.returncode == 0 and "--trials" in out.stdout and "--backend" in out.stdout
    bad = subprocess.run([sys.executable, "-m", "tsompc"], capture_output=True, text=True, timeout=60)
    assert bad.returncode == 2


def test_git_commit_outside_a_checkout(tmp_path):
    assert git_commit(tmp_path) == {"commit": None, "dirty": None}


@pytest.mark.parametrize("status, dirty", [("?? tsompc/new_module.py\n", True), (" M tsompc/cli.py\n", True),
                                           ("", False)])
def test_git_commit_counts_untracked_files_as_dirty(monkeypatch, status, dirty):
    """An untracked module makes the tree dirty: ``git status`` must list untracked files."""
    calls = []

    def fake_run(cmd, **kwargs):
        calls.append(cmd)
        out = "abc123\n" if "rev-parse" in cmd else status
        return subprocess.CompletedProcess(cmd, 0, stdout=out, stderr="")

    monkeypatch.setattr("tsompc._version.subprocess.run", fake_run)
    assert git_commit() == {"commit": "abc123", "dirty": dirty}
    status_cmd = next(c for c in calls if "status" in c)
    assert "--untracked-files=no" not in status_cmd and "--porcelain" in status_cmd


# --------------------------------------------------------------------------------------
# the results the book loads
# --------------------------------------------------------------------------------------

def test_book_data_is_the_default_protocol():
    record = json.loads((BOOK_DATA / "provenance.json").read_text())
    assert record["protocol"] == Protocol().to_dict() and record["config_id"] == config_id(Protocol())
    for name in ("table1", "table1_trials", "table2", "table1_replay"):
        df = pd.read_csv(BOOK_DATA / f"{name}.csv")
        assert (df["config_id"].iloc[0] if name != "table1_replay"
                else df.loc[df["simulator"] == "paper", "config_id"].iloc[0]) == config_id(Protocol())


@pytest.mark.recompute
@pytest.mark.parametrize("controller", ["TSO-MPC", "HHO-CTC"])
def test_book_data_trials_are_reproduced_from_their_seeds(controller):
    """The best trial of each of two controllers, re-run from its stored seed, by the contract:
    bit for bit on the platform of provenance.json, within the controller's six trials elsewhere;
    the stored design's FoD, replayed here, within the well-conditioned tolerance everywhere."""
    protocol = Protocol()
    record = json.loads((BOOK_DATA / "provenance.json").read_text())
    platform = recorded_platform(record)
    trials = pd.read_csv(BOOK_DATA / "table1_trials.csv")
    conv = pd.read_csv(BOOK_DATA / "fig2_convergence.csv")
    g = trials[trials["controller"] == controller]
    row = g.loc[g["fod"].idxmin()]
    kind, optimizer = TABLE1_CONTROLLERS[controller]
    assert int(row["seed"]) == record["trial_seeds"][controller][int(row["trial"])]
    res = tune(kind, optimizer, protocol, int(row["seed"]))
    names = list(MPC_PARAMETERS if kind == "mpc" else CTC_PARAMETERS)
    rule = check_rerun(res.f, row["fod"], g["fod"], platform, what=f"{controller} trial {row['trial']}")
    if rule == "exact":
        np.testing.assert_array_equal(res.x, row[names].to_numpy(float))
        assert res.n_evals == row["n_evals"]
        hist = conv[(conv["controller"] == controller) & (conv["trial"] == row["trial"])]["best_fod"].to_numpy()
        np.testing.assert_array_equal(res.history, hist)
    f = mpc_objective(protocol) if kind == "mpc" else ctc_objective(protocol)
    assert_close(f(row[names].to_numpy(float)[None])[0], row["fod"], what="the stored design's FoD")


# --------------------------------------------------------------------------------------
# the factorial study subcommand
# --------------------------------------------------------------------------------------

STUDY_SMALL = ["--seeds", "2", "--n-agents", "4", "--n-iter", "2", "--seed", "3", "--optimizers", "tso", "gwo",
               "--controllers", "ctc"]


def test_study_writes_resumes_and_stamps_provenance(tmp_path):
    out = tmp_path / "s"
    err = io.StringIO()
    with contextlib.redirect_stderr(err):
        assert main(["study", "--out", str(out), *STUDY_SMALL]) == 0
    assert "study" in err.getvalue() and "4/4" in err.getvalue() and "4 runs in" in err.getvalue()
    runs = pd.read_csv(out / "study.csv")
    assert {"optimizer", "controller", "seed", "fod", "replicate", "budget"} <= set(runs.columns)
    assert len(runs) == 4 and set(runs["budget"]) == {8}
    assert len(pd.read_csv(out / "study_convergence.csv")) == 4 * 2
    first = (out / "study.csv").read_bytes()
    # resume with one more seed: only the two new runs are made, the old rows are kept byte for byte
    assert main(["study", "--out", str(out), *STUDY_SMALL[2:], "--seeds", "3", "--no-progress"]) == 0
    runs3 = pd.read_csv(out / "study.csv")
    assert len(runs3) == 6
    pd.testing.assert_frame_equal(runs3[runs3["replicate"] < 2].reset_index(drop=True), runs)
    record = json.loads((out / "study_provenance.json").read_text())
    protocol = Protocol(n_agents=4, n_iter=2, root_seed=3)
    assert record["config_id"] == config_id(protocol) and record["protocol"] == protocol.to_dict()
    assert record["budget"] == 8 and record["seeds"] == 3 and record["optimizers"] == ["tso", "gwo"]
    assert [s["runs_total_after"] for s in record["sessions"]] == [4, 6]
    assert all(s["platform"]["simd"] == platform_record()["simd"] for s in record["sessions"])
    assert recorded_platform(record)["cpu"] == platform_record()["cpu"]
    assert record["sessions"][0]["command"][:4] == ["python", "-m", "tsompc", "study"]
    assert set(record["sessions"][1]["git"]) == {"commit", "dirty"} and "numpy" in record["versions"]
    assert first.splitlines()[0] == (out / "study.csv").read_bytes().splitlines()[0]


@pytest.mark.parametrize("args, match", [
    (["--seeds", "0"], "--seeds must be an integer >= 1"),
    (["--jobs", "0"], "--jobs must be an integer >= 1, or -1 for all cores"),
    (["--jobs", "-2"], "--jobs must be an integer >= 1, or -1 for all cores"),
    (["--optimizers", "tso", "tso"], "optimizers must be distinct names"),
    (["--budget", "0"], "--budget must be an integer >= 1"),
    (["--budget", "1501"], "--budget must be at most n_agents x n_iter = 1500; got 1501"),
    (["--n-agents", "4", "--n-iter", "2", "--budget", "9"], "--budget must be at most n_agents x n_iter = 8; got 9"),
    (["--n-agents", "1"], "--n-agents must be an integer >= 2"),
])
def test_study_bad_arguments_exit_with_status_2(args, match, tmp_path, capsys):
    assert main(["study", "--out", str(tmp_path), *args]) == 2
    assert match in capsys.readouterr().err
    assert not list(tmp_path.glob("*.csv"))


def test_study_refuses_an_unknown_optimizer(tmp_path, capsys):
    with pytest.raises(SystemExit) as exc:
        main(["study", "--out", str(tmp_path), "--optimizers", "pso"])
    assert exc.value.code == 2 and "invalid choice: 'pso'" in capsys.readouterr().err


def test_study_refuses_to_mix_budgets_in_one_directory(tmp_path, capsys):
    assert main(["study", "--out", str(tmp_path), *STUDY_SMALL, "--seeds", "1", "--no-progress"]) == 0
    assert main(["study", "--out", str(tmp_path), *STUDY_SMALL, "--seeds", "1", "--budget", "5",
                 "--no-progress"]) == 2
    assert "holds runs of another protocol or budget" in capsys.readouterr().err


def test_study_orientation_mirrored_writes_its_own_resumable_files(tmp_path):
    out = tmp_path / "s"
    small = [*STUDY_SMALL[:8], "--optimizers", "tso", "--controllers", "ctc"]
    assert main(["study", "--out", str(out), *small, "--no-progress"]) == 0
    plain = (out / "study.csv").read_bytes()
    err = io.StringIO()
    with contextlib.redirect_stderr(err):
        assert main(["study", "--out", str(out), *small, "--orientation", "mirrored"]) == 0
    assert "study (mirrored)" in err.getvalue() and "2/2" in err.getvalue()
    assert "2 runs in" in err.getvalue() and "study_mirrored.csv" in err.getvalue()
    assert (out / "study.csv").read_bytes() == plain                  # the plain study is left alone
    runs = pd.read_csv(out / "study_mirrored.csv")
    assert list(runs.columns[-1:]) == ["orientation"] and set(runs["orientation"]) == {"mirrored"}
    from tsompc.study import run_seed

    assert list(runs["seed"]) == [run_seed(3, "tso", "ctc", r, "mirrored") for r in range(2)]
    assert main(["study", "--out", str(out), *small, "--seeds", "3", "--orientation", "mirrored",
                 "--no-progress"]) == 0
    runs3 = pd.read_csv(out / "study_mirrored.csv")
    pd.testing.assert_frame_equal(runs3.iloc[:2], runs)
    record = json.loads((out / "study_mirrored_provenance.json").read_text())
    assert record["orientation"] == "mirrored" and "lb + ub - y" in record["orientation_rule"]
    assert "replicate, 1)" in record["seed_rule"] and record["files"] == ["study_mirrored.csv",
                                                                          "study_mirrored_convergence.csv"]
    assert [s["runs_total_after"] for s in record["sessions"]] == [2, 3]
    assert "orientation" not in json.loads((out / "study_provenance.json").read_text())


def test_study_refuses_an_unknown_orientation(tmp_path, capsys):
    with pytest.raises(SystemExit) as exc:
        main(["study", "--out", str(tmp_path), "--orientation", "flipped"])
    assert exc.value.code == 2 and "invalid choice: 'flipped'" in capsys.readouterr().err
    assert not list(tmp_path.glob("*.csv"))


def test_study_orientation_log_writes_its_own_files(tmp_path):
    out = tmp_path / "s"
    small = [*STUDY_SMALL[:8], "--optimizers", "tso", "--controllers", "ctc", "--no-progress"]
    assert main(["study", "--out", str(out), *small, "--orientation", "log"]) == 0
    runs = pd.read_csv(out / "study_log.csv")
    assert set(runs["orientation"]) == {"log"} and not (out / "study.csv").exists()
    from tsompc.study import run_seed

    assert list(runs["seed"]) == [run_seed(3, "tso", "ctc", r, "log") for r in range(2)]
    record = json.loads((out / "study_log_provenance.json").read_text())
    assert record["orientation"] == "log" and "10**y" in record["orientation_rule"]
    assert "1e-06" in record["orientation_rule"]
    assert "replicate, 2)" in record["seed_rule"] and record["files"] == ["study_log.csv", "study_log_convergence.csv"]


def test_an_interrupted_study_records_what_its_files_hold(tmp_path, monkeypatch, capsys):
    """Ctrl-C during the second run: the first is kept, the session is recorded as interrupted, the
    command exits 130; the next session resumes and the record describes the files, not the last call."""
    import tsompc.study as study

    original, calls = study.run_one, []

    def interrupted(*args, **kwargs):
        calls.append(args)
        if len(calls) == 2:
            raise KeyboardInterrupt
        return original(*args, **kwargs)

    out = tmp_path / "s"
    monkeypatch.setattr(study, "run_one", interrupted)
    assert main(["study", "--out", str(out), *STUDY_SMALL, "--no-progress"]) == 130
    assert "the same command resumes" in capsys.readouterr().err
    record = json.loads((out / "study_provenance.json").read_text())
    assert (record["optimizers"], record["controllers"], record["seeds"]) == (["tso"], ["ctc"], 1)
    assert [(s["runs_total_after"], s["status"]) for s in record["sessions"]] == [(1, "interrupted")]
    monkeypatch.setattr(study, "run_one", original)
    assert main(["study", "--out", str(out), *STUDY_SMALL[:8], "--optimizers", "gwo", "--controllers", "ctc",
                 "--no-progress"]) == 0
    record = json.loads((out / "study_provenance.json").read_text())
    assert (record["optimizers"], record["seeds"]) == (["tso", "gwo"], 2)      # the file's, not the last call's
    assert [(s["runs_total_after"], s["completed"]) for s in record["sessions"]] == [(1, False), (3, True)]
