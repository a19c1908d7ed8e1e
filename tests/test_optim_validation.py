"""Tests of tsompc.optim.validation: the reference-level rules and the exact random-search level; the
``validate`` subcommand, the frames of its files, and committed rows of book/data/optim_validation.csv
recomputed from their seeds."""

import csv
import math
from pathlib import Path

import numpy as np
import pandas as pd
import pytest

from tsompc.cli import main
from tsompc.optim import rastrigin, sphere
from tsompc.optim.validation import (
    EXPERIMENTS, HISTORY_COLUMNS, KNOWN_MISSES, PUBLISHED, RUN_COLUMNS, RUN_KEYS, VALIDATION_FILES, Runs,
    check_levels, check_rerun_row, convergence_bands, history_iterations, load_validation, published_bound,
    random_search_best, rerun, rerun_row, run_benchmarks, run_validation, summary_table, validation_plan)
from tsompc.reproducibility import check_rerun, platform_record, recorded_platform, same_platform, with_rows

BOOK_DATA = Path(__file__).resolve().parents[1] / "book" / "data"


def test_published_bound_rules():
    # consistent std: mean + 3 std sqrt(1/10 + 1/30)
    assert published_bound(26.81258, 69.90499, 10, "rosenbrock") == pytest.approx(
        26.81258 + 3 * 69.90499 * math.sqrt(1 / 10 + 1 / 30))
    # a std no non-negative sample of 30 with that mean can have (GWO's F9): 100 x mean
    assert published_bound(0.310521, 47.35612, 10, "rastrigin") == pytest.approx(31.0521)
    # a zero reference falls back to the round-off floor
    assert published_bound(0.0, 0.0, 10, "griewank") == 1e-8
    assert published_bound(8.88e-16, 4.01e-31, 10, "ackley") == 1e-14
    assert set(PUBLISHED) == {(o, f) for o in ("gwo", "hho")
                              for f in ("sphere", "rosenbrock", "rastrigin", "ackley", "griewank")}


@pytest.mark.parametrize("name, f, bound", [("sphere", sphere, 100.0), ("rastrigin", rastrigin, 5.12)])
def test_exact_random_search_level_agrees_with_monte_carlo(name, f, bound):
    d, N, reps = 4, 40, 4000
    mean, sd = random_search_best(name, d, N)
    rng = np.random.default_rng(0)
    mins = f(rng.uniform(-bound, bound, (reps * N, d))).reshape(reps, N).min(axis=1)
    assert mean == pytest.approx(mins.mean(), abs=4 * mins.std() / math.sqrt(reps))
    assert sd == pytest.approx(mins.std(), rel=0.08)


def test_random_search_level_rejects_non_separable_functions():
    with pytest.raises(ValueError, match="only the separable sphere and rastrigin"):
        random_search_best("ackley", 3, 10)


def test_small_run_tables_and_checks():
    runs = run_benchmarks(["tso", "random", "hho"], ["sphere", "rastrigin"], seeds=range(2), d=3,
                          n_agents=6, n_iter=8, seeds_for={"hho": [0]})
    assert isinstance(runs, Runs) and len(runs.finals) == 2 * 2 + 2 * 2 + 2
    assert runs.history[("tso", "sphere")].shape == (2, 8)
    table = summary_table(runs)
    assert list(table.columns) == ["sphere", "rastrigin", "evaluations", "seeds"]
    assert table.loc["tso", "evaluations"] == 48 and table.loc["hho", "seeds"] == 1
    checks = check_levels(runs)
    kinds = dict(zip(zip(checks.optimizer, checks.function), checks.kind))
    assert kinds[("tso", "sphere")] == "derived" and kinds[("hho", "rastrigin")] == "published"
    assert kinds[("random", "sphere")] == "random-exact"
    row = checks.set_index(["optimizer", "function"]).loc[("random", "sphere")]
    assert row.lower < row.reference < row.upper
    assert checks.passed.dtype == bool


def test_check_levels_flags_a_miss():
    finals = pd.DataFrame(dict(optimizer=["gwo"] * 2, function=["sphere"] * 2, seed=[0, 1], f=[1.0, 2.0],
                               n_evals=[10, 10], nit=[5, 5]))
    checks = check_levels(Runs(finals))
    assert checks.passed.tolist() == [False] and checks.ours.tolist() == [1.5]


def test_convergence_bands_are_ordered_quartiles():
    runs = run_benchmarks(["tso", "hho"], ["sphere"], seeds=range(3), d=2, n_agents=5, n_iter=6)
    b = convergence_bands(runs, "hho", "sphere")
    assert all(len(v) == 6 for v in b.values())
    assert np.all(b["q25"] <= b["median"]) and np.all(b["median"] <= b["q75"]) and np.all(b["q25"] >= 1e-150)
    assert np.all(np.diff(b["nfev"]) >= 5)


def test_parallel_runs_equal_serial_runs():
    kw = dict(optimizers=["gwo", "de"], functions=["sphere"], seeds=range(2), d=3, n_agents=6, n_iter=5)
    serial, parallel = run_benchmarks(**kw), run_benchmarks(**kw, n_jobs=2)
    pd.testing.assert_frame_equal(serial.finals, parallel.finals)
    np.testing.assert_array_equal(serial.history[("de", "sphere")], parallel.history[("de", "sphere")])


# --------------------------------------------------------------------------------------
# the stored validation runs (python -m tsompc validate) and their round trip
# --------------------------------------------------------------------------------------

TINY = ["--seeds", "4", "--cmaes-seeds", "2", "--shifted-seeds", "3", "--dim", "3", "--n-agents", "6",
        "--n-iter", "6", "--history-every", "4", "--no-progress"]


def test_runs_round_trip_through_frames(tmp_path):
    runs = run_benchmarks(["tso", "hho", "mo"], ["sphere", "rastrigin"], seeds=range(3), d=3, n_agents=6, n_iter=7,
                          seeds_for={"mo": [0, 2]})
    back = Runs.from_frame(runs.to_frame(), runs.history_frame())
    pd.testing.assert_frame_equal(back.finals, runs.finals)
    assert (back.d, back.n_agents, back.n_iter, back.iterations) == (3, 6, 7, None)
    assert back.history.keys() == runs.history.keys()
    for k in runs.history:
        np.testing.assert_array_equal(back.history[k], runs.history[k])
        np.testing.assert_array_equal(back.history_nfev[k], runs.history_nfev[k])
    # a sampled history keeps its iterations; the tables and bands work on it
    sampled = Runs.from_frame(runs.to_frame(), runs.history_frame(every=3))
    np.testing.assert_array_equal(sampled.iterations, [1, 3, 6, 7])
    np.testing.assert_array_equal(sampled.history[("hho", "sphere")], runs.history[("hho", "sphere")][:, [0, 2, 5, 6]])
    assert len(convergence_bands(sampled, "tso", "sphere")["median"]) == 4
    pd.testing.assert_frame_equal(summary_table(sampled), summary_table(runs))
    pd.testing.assert_frame_equal(check_levels(sampled), check_levels(runs))
    # a CSV round trip keeps every bit
    frame = runs.to_frame()
    path = tmp_path / "runs.csv"
    frame.to_csv(path, index=False)
    pd.testing.assert_frame_equal(pd.read_csv(path), frame, check_exact=True)


def test_from_frame_rejects_mixed_or_incomplete_frames():
    runs = run_benchmarks(["tso"], ["sphere"], seeds=range(2), d=2, n_agents=4, n_iter=3)
    frame = runs.to_frame()
    with pytest.raises(ValueError, match="lacks the columns"):
        Runs.from_frame(frame.drop(columns="f"))
    with pytest.raises(ValueError, match="several experiment"):
        Runs.from_frame(frame.assign(experiment=["origin", "shifted"]))
    with pytest.raises(ValueError, match="more than once"):
        Runs.from_frame(pd.concat([frame, frame]))
    with pytest.raises(ValueError, match="mixes several n_iter"):
        Runs.from_frame(frame.assign(n_iter=[3, 4]))
    history = runs.history_frame()
    with pytest.raises(ValueError, match="seed 1: missing"):
        Runs.from_frame(frame, history[history["seed"] == 0])


def test_validation_plan_follows_the_chapter():
    plan = validation_plan()
    counts = plan.groupby(["experiment", "optimizer"]).size()
    assert counts[("origin", "tso")] == 50 and counts[("origin", "cmaes")] == 15
    assert counts[("shifted", "tso")] == 10 and "cmaes" not in plan[plan.experiment == "shifted"].optimizer.values
    assert set(plan[plan.experiment == "sequential"].optimizer) == {"hho", "mo"} and counts[("sequential", "mo")] == 10
    assert (plan[plan.experiment == "shifted"].shift_seed == 2022).all() and plan.sequential.sum() == 20
    assert len(plan) == 455 and set(plan.experiment) == set(EXPERIMENTS)
    # fewer seeds than CMA-ES's or the shifted runs' share: the smaller count
    small = validation_plan(seeds=2)
    assert small.groupby(["experiment", "optimizer"]).size().max() == 2 * 5
    for bad, match in ((dict(seeds=0), "seeds"), (dict(cmaes_seeds=0), "cmaes_seeds"),
                       (dict(shifted_seeds=-1), "shifted_seeds"), (dict(shift_seed=-1), "shift_seed")):
        with pytest.raises(ValueError, match=match):
            validation_plan(**bad)


def test_validate_writes_the_chapters_files(tmp_path, capsys):
    assert main(["validate", "--out", str(tmp_path / "v"), "--jobs", "2", *TINY]) == 0
    out = tmp_path / "v"
    assert sorted(p.name for p in out.iterdir()) == sorted(VALIDATION_FILES.values())   # no temporary file left
    runs, history, record = load_validation(out)
    assert list(runs.columns) == list(RUN_COLUMNS) and list(history.columns) == list(HISTORY_COLUMNS)
    plan = validation_plan(4, 2, 3)
    pd.testing.assert_frame_equal(runs[list(plan.columns)], plan, check_dtype=False)
    assert (runs[["d", "n_agents", "n_iter"]] == [3, 6, 6]).all(axis=None) and (runs.nit == 6).all()
    # the history: the origin runs at iterations 1, 4, 6, ending at each run's final value
    assert set(history.experiment) == {"origin"}
    assert len(history) == (runs.experiment == "origin").sum() * 3
    assert sorted(history.iteration.unique()) == [1, 4, 6] == list(history_iterations(6, 4))
    last = history[history.iteration == 6].merge(runs, on=list(RUN_KEYS))
    assert (last.f_best == last.f).all() and (last.n_evals_x == last.n_evals_y).all()
    # provenance: command, commit, versions, elapsed, seed rules, platform
    assert record["command"][:4] == ["python", "-m", "tsompc", "validate"] and record["jobs"] == 2
    assert set(record["git"]) == {"commit", "dirty"} and record["elapsed_s"] > 0
    assert {"numpy", "scipy", "pandas", "cma"} <= set(record["versions"])
    assert record["platform"]["simd"]["active"] is not None and "blas" in record["platform"]
    assert same_platform(recorded_platform(record))
    assert record["experiments"]["origin"]["seeds"]["cmaes"] == [0, 1] and record["shift_seed"] == 2022
    assert record["protocol"] == {"d": 3, "n_agents": 6, "n_iter": 6} and "default_rng(seed)" in record["seed_rule"]
    assert record["n_runs"] == len(runs) and record["files"] == [VALIDATION_FILES["runs"], VALIDATION_FILES["history"]]
    # the same runs in one process, and every row recomputed from its seed alone
    serial, serial_history = run_validation(4, 2, 3, d=3, n_agents=6, n_iter=6, history_every=4)
    pd.testing.assert_frame_equal(runs, serial, check_dtype=False, check_exact=True)
    pd.testing.assert_frame_equal(history, serial_history, check_dtype=False, check_exact=True)
    for _, row in runs.iloc[::7].iterrows():
        res = rerun(row)
        assert check_rerun_row(res, tuple(row[list(RUN_KEYS)]), runs, history, record) == "exact"


@pytest.mark.parametrize("args, name", [
    (["--seeds", "0"], "--seeds"), (["--cmaes-seeds", "0"], "--cmaes-seeds"), (["--shifted-seeds", "0"],
                                                                               "--shifted-seeds"),
    (["--shift-seed", "-1"], "--shift-seed"), (["--jobs", "0"], "--jobs"), (["--dim", "1"], "--dim"),
    (["--n-agents", "4"], "--n-agents"), (["--n-iter", "0"], "--n-iter"), (["--history-every", "0"], "--history-every"),
])
def test_validate_rejects_bad_arguments_before_running(tmp_path, capsys, args, name):
    assert main(["validate", "--out", str(tmp_path / "v"), *args]) == 2
    err = capsys.readouterr().err
    assert err.startswith(f"error: {name} must be an integer >= ") and not (tmp_path / "v").exists()


def test_validate_rejects_a_file_as_out(tmp_path, capsys):
    (tmp_path / "f").write_text("")
    assert main(["validate", "--out", str(tmp_path / "f")]) == 2
    assert "--out must be a directory" in capsys.readouterr().err


def test_check_rerun_row_applies_the_contract():
    runs, history, record = load_validation(BOOK_DATA)
    key = ("origin", "tso", "sphere", 0)
    row = dict(zip(RUN_KEYS, key)) | runs.set_index(list(RUN_KEYS)).loc[key].to_dict()
    res = rerun(row)
    foreign = {"platform": {"machine": "elsewhere", "numpy": "0", "simd": {"active": []}, "blas": []}}
    assert check_rerun_row(res, key, runs, history, foreign) == "distribution"
    # elsewhere: a value beyond the fences of its cell fails; so does a history that is not a best-so-far record
    far = type(res)(res, f=1e6, history=np.r_[res.history[:-1], 1e6])
    with pytest.raises(AssertionError, match="outside the committed distribution"):
        check_rerun_row(far, key, runs, history, foreign)
    broken = type(res)(res, history=res.history[::-1])
    with pytest.raises(AssertionError, match="not a best-so-far record"):
        check_rerun_row(broken, key, runs, history, foreign)
    short = type(res)(res, nit=res.nit - 1)
    with pytest.raises(AssertionError, match="iterations"):
        check_rerun_row(short, key, runs, history, foreign)
    with pytest.raises(ValueError, match="not in the stored runs"):
        check_rerun_row(res, ("origin", "tso", "sphere", 99), runs, history, record)
    # on the recorded platform: bit for bit, the history included (stored values made here, so on any machine)
    here = {"platform": platform_record()}
    mine = with_rows(runs, [rerun_row(row, res)], RUN_KEYS)
    at = (history.optimizer == "tso") & (history.function == "sphere") & (history.seed == 0)
    its = history.loc[at, "iteration"].to_numpy()
    hist_mine = history.copy()
    hist_mine.loc[at, "f_best"], hist_mine.loc[at, "n_evals"] = res.history[its - 1], res.history_nfev[its - 1]
    assert check_rerun_row(res, key, mine, hist_mine, here) == "exact"
    nudged = type(res)(res, history=res.history.copy())
    nudged.history[0] = np.nextafter(nudged.history[0], np.inf)
    with pytest.raises(AssertionError, match="history differs"):
        check_rerun_row(nudged, key, mine, hist_mine, here)
    with pytest.raises(AssertionError, match="differs from the stored"):
        check_rerun_row(type(res)(res, n_evals=res.n_evals + 1), key, mine, hist_mine, here)


def test_book_validation_files_read_back_bit_for_bit():
    runs, history, record = load_validation(BOOK_DATA)
    with open(BOOK_DATA / VALIDATION_FILES["runs"], newline="") as fh:
        np.testing.assert_array_equal(np.array([float(r["f"]) for r in csv.DictReader(fh)]), runs["f"].to_numpy())
    with open(BOOK_DATA / VALIDATION_FILES["history"], newline="") as fh:
        np.testing.assert_array_equal(np.array([float(r["f_best"]) for r in csv.DictReader(fh)]),
                                      history["f_best"].to_numpy())
    assert list(runs.columns) == list(RUN_COLUMNS) and len(runs) == record["n_runs"] == 455
    assert record["command"][3:] == ["validate", "--out", "book/data", "--jobs", "2", "--no-progress"]
    assert isinstance(record["platform"], dict) and "simd" in record["platform"]
    plan = validation_plan(**record["seeds"], shift_seed=record["shift_seed"])
    pd.testing.assert_frame_equal(runs[list(plan.columns)], plan, check_dtype=False)


@pytest.mark.recompute
@pytest.mark.parametrize("key", [("origin", "hho", "rastrigin", 3), ("origin", "gwo", "rosenbrock", 5),
                                 ("shifted", "de", "rastrigin", 1), ("sequential", "mo", "sphere", 2)])
def test_book_validation_rows_are_reproduced_from_their_seeds(key):
    """A committed row of optim_validation.csv recomputed from its seed alone, by the contract: identical
    (value, evaluations, stored history) on the platform of its provenance, within its cell elsewhere."""
    runs, history, record = load_validation(BOOK_DATA)
    row = dict(zip(RUN_KEYS, key)) | runs.set_index(list(RUN_KEYS)).loc[key].to_dict()
    res = rerun(row)
    platform = recorded_platform(record)
    rule = check_rerun_row(res, key, runs, history, record)
    assert rule == ("exact" if same_platform(platform) else "distribution")
    cell = runs[(runs.experiment == key[0]) & (runs.optimizer == key[1]) & (runs.function == key[2])]
    assert check_rerun(res.f, row["f"], cell["f"], platform) == rule
    # the chapter's level verdicts hold with the recomputed row in place
    mixed = with_rows(runs, [rerun_row(row, res)], RUN_KEYS)
    checks = check_levels(Runs.from_frame(mixed[mixed.experiment == "origin"]))
    assert set(zip(checks.optimizer[~checks.passed], checks.function[~checks.passed])) == KNOWN_MISSES


def test_a_damaged_validation_file_is_reported_with_its_name(tmp_path):
    import shutil

    from tsompc.optim.validation import VALIDATION_FILES, load_validation

    data = Path(__file__).resolve().parents[1] / "book" / "data"
    for name in VALIDATION_FILES.values():
        shutil.copy(data / name, tmp_path / name)
    load_validation(tmp_path)
    path = tmp_path / VALIDATION_FILES["runs"]
    text = path.read_text()
    path.write_text(text[: text.rindex(",", 0, len(text) - 30)])
    with pytest.raises(ValueError, match=r"optim_validation\.csv: line \d+, the last, has no line end"):
        load_validation(tmp_path)
    shutil.copy(data / VALIDATION_FILES["runs"], path)
    (tmp_path / VALIDATION_FILES["provenance"]).write_text("")
    with pytest.raises(ValueError, match=r"optim_validation_provenance\.json: not a readable JSON file"):
        load_validation(tmp_path)
