"""Tests of tsompc._book.notebooks: execution times file, environment and toc helpers, in-place execution."""

from __future__ import annotations

import csv
import datetime as dt
from importlib.metadata import version

import nbformat
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from nbformat.v4 import new_code_cell, new_markdown_cell, new_notebook

from tsompc._book.notebooks import (
    TIMES_COLUMNS,
    TIMES_FILE,
    execute_notebooks,
    machine_record,
    main,
    pinned_versions,
    read_execution_times,
    toc_files,
    update_execution_times,
)

MACHINE = {"executed_utc": "2026-01-02T03:04:05Z", "python": "3.11.7", "platform": "Linux-x", "cpu": "cpu",
           "cpus": "2"}


def _rows(path):
    with open(path, newline="", encoding="utf-8") as f:
        return list(csv.reader(f))


# --- the execution-times file -------------------------------------------------------------------

def test_update_creates_the_file_sorted_with_file_names_only(tmp_path):
    path = tmp_path / "data" / "times.csv"
    rows = update_execution_times(path, {"/some/book/02_b.ipynb": 3.14159, "01_a.ipynb": 12}, MACHINE)
    assert [r["notebook"] for r in rows] == ["01_a.ipynb", "02_b.ipynb"]
    assert _rows(path) == [list(TIMES_COLUMNS),
                           ["01_a.ipynb", "12.0", *MACHINE.values()],
                           ["02_b.ipynb", "3.1", *MACHINE.values()]]


def test_update_of_a_subset_replaces_those_rows_only(tmp_path):
    path = tmp_path / "times.csv"
    update_execution_times(path, {"01_a.ipynb": 1.0, "02_b.ipynb": 2.0, "03_c.ipynb": 3.0}, MACHINE)
    before = _rows(path)
    later = dict(MACHINE, executed_utc="2026-02-01T00:00:00Z", cpus="8")
    update_execution_times(path, {"02_b.ipynb": 20.0, "00_new.ipynb": 0.04}, later)
    after = _rows(path)
    assert after[0] == before[0]
    assert [r[0] for r in after[1:]] == ["00_new.ipynb", "01_a.ipynb", "02_b.ipynb", "03_c.ipynb"]
    assert after[2] == before[1] and after[4] == before[3]             # untouched rows, byte for byte
    assert after[3] == ["02_b.ipynb", "20.0", *later.values()]
    assert after[1][1] == "0.0"
    assert not list(tmp_path.glob(".*.tmp"))                             # the temporary file is gone


def test_update_with_keep_drops_rows_of_other_notebooks(tmp_path):
    path = tmp_path / "times.csv"
    update_execution_times(path, {"a.ipynb": 1.0, "gone.ipynb": 2.0}, MACHINE)
    rows = update_execution_times(path, {"b.ipynb": 3.0}, MACHINE, keep={"a.ipynb", "b.ipynb"})
    assert [r["notebook"] for r in rows] == ["a.ipynb", "b.ipynb"]
    assert [r[0] for r in _rows(path)] == ["notebook", "a.ipynb", "b.ipynb"]


@settings(max_examples=30, deadline=None)
@given(st.lists(st.dictionaries(st.sampled_from(["a.ipynb", "b.ipynb", "c.ipynb", "d.ipynb"]),
                                st.floats(0, 1e4, allow_nan=False), min_size=1), min_size=1, max_size=5))
def test_one_row_per_notebook_holding_its_last_time(tmp_path_factory, updates):
    path = tmp_path_factory.mktemp("times") / "times.csv"
    expected = {}
    for update in updates:
        update_execution_times(path, update, MACHINE)
        expected.update(update)
    rows = read_execution_times(path)
    assert [r["notebook"] for r in rows] == sorted(expected)
    assert all(r["seconds"] == f"{expected[r['notebook']]:.1f}" for r in rows)


@pytest.mark.parametrize("seconds", [-1.0, float("nan"), float("inf")])
def test_update_rejects_bad_times(tmp_path, seconds):
    with pytest.raises(ValueError, match=r"times\['a.ipynb'\] must be a finite number of seconds >= 0"):
        update_execution_times(tmp_path / "t.csv", {"a.ipynb": seconds}, MACHINE)
    assert not (tmp_path / "t.csv").exists()


def test_read_missing_file_is_empty_and_wrong_columns_raise(tmp_path):
    assert read_execution_times(tmp_path / "none.csv") == []
    bad = tmp_path / "bad.csv"
    bad.write_text("notebook,seconds\na.ipynb,1.0\n", encoding="utf-8")
    with pytest.raises(ValueError, match="must be an execution-times file with the columns .*missing cpu, cpus"):
        read_execution_times(bad)


def test_machine_record_columns_and_utc_date():
    when = dt.datetime(2026, 12, 12, 21, 30, 5, tzinfo=dt.timezone(dt.timedelta(hours=1)))
    record = machine_record(when)
    assert list(record) == list(TIMES_COLUMNS[2:])
    assert record["executed_utc"] == "2026-12-12T20:30:05Z"
    assert record["cpus"].isdigit() and record["python"].count(".") == 2


# --- environment and toc ------------------------------------------------------------------------

def test_pinned_versions_compares_pins_with_installed(tmp_path):
    req = tmp_path / "environment.txt"
    req.write_text(f"# a comment\n\npytest=={version('pytest')}  # tests\nnumpy==0.0.1\n"
                   "not-a-real-package-xyz==1.0\nscipy>=1.0\n-e .\n", encoding="utf-8")
    rows = pinned_versions(req)
    assert [r["package"] for r in rows] == ["pytest", "numpy", "not-a-real-package-xyz"]
    assert rows[0] == {"package": "pytest", "pinned": version("pytest"), "installed": version("pytest"),
                       "matches": True}
    assert rows[1]["installed"] == version("numpy") and rows[1]["matches"] is False
    assert rows[2]["installed"] is None and rows[2]["matches"] is False
    with pytest.raises(ValueError, match="requirements must be an existing pip requirements file"):
        pinned_versions(tmp_path / "missing.txt")


def test_toc_files_in_reading_order(tmp_path):
    toc = tmp_path / "_toc.yml"
    toc.write_text("format: jb-book\nroot: book/index\nparts:\n- caption: One\n  chapters:\n  - file: book/01_a\n"
                   "    sections:\n    - file: book/01_b\n  - file: book/02_c\n- caption: Two\n  chapters:\n"
                   "  - file: book/references\n", encoding="utf-8")
    assert toc_files(toc) == ["book/index", "book/01_a", "book/01_b", "book/02_c", "book/references"]
    with pytest.raises(ValueError, match="toc must be an existing _toc.yml file"):
        toc_files(tmp_path / "nope.yml")


# --- executing notebooks in place ---------------------------------------------------------------

@pytest.fixture
def book(tmp_path):
    """A tiny book: a chapter, and a page that renders the execution-times file."""
    book = tmp_path / "book"
    book.mkdir()
    nbformat.write(new_notebook(cells=[new_markdown_cell("# A"), new_code_cell("print(6 * 7)")]),
                   book / "01_a.ipynb")
    page = new_notebook(cells=[new_code_cell(
        "import csv\n"
        "rows = list(csv.DictReader(open('data/execution_times.csv')))\n"
        "print(sorted(r['notebook'] for r in rows))")])
    page.metadata["tsompc"] = {"renders_execution_times": True}
    nbformat.write(page, book / "02_times.ipynb")
    return book


def _outputs(path):
    nb = nbformat.read(path, as_version=4)
    return [o.get("text", "") for cell in nb.cells if cell.cell_type == "code" for o in cell.outputs]


def test_execute_records_times_and_reruns_the_page_that_renders_them(book):
    times = execute_notebooks(["01_a"], book=book)
    assert list(times) == [str(book / "01_a.ipynb"), str(book / "02_times.ipynb")]   # the page last
    assert _outputs(book / "01_a.ipynb") == ["42\n"]
    assert _outputs(book / "02_times.ipynb") == ["['01_a.ipynb']\n"]             # it saw the new row
    nb = nbformat.read(book / "01_a.ipynb", as_version=4)
    assert all("execution" not in cell.metadata for cell in nb.cells)
    rows = read_execution_times(book / TIMES_FILE)
    assert [r["notebook"] for r in rows] == ["01_a.ipynb", "02_times.ipynb"]
    assert float(rows[0]["seconds"]) == pytest.approx(times[str(book / "01_a.ipynb")], abs=0.05)

    first = rows[0]
    update_execution_times(book / TIMES_FILE, {"00_deleted.ipynb": 1.0})
    execute_notebooks(["02_times"], book=book)                                 # the page alone
    rows = read_execution_times(book / TIMES_FILE)
    assert rows[0] == first                                                     # and the deleted one dropped
    assert _outputs(book / "02_times.ipynb") == ["['01_a.ipynb', '02_times.ipynb']\n"]     # pruned before it ran
    assert [r["notebook"] for r in rows] == ["01_a.ipynb", "02_times.ipynb"]


def test_execute_without_recording_leaves_no_file(book):
    times = execute_notebooks(["01_a"], book=book, record=False)
    assert list(times) == [str(book / "01_a.ipynb")]
    assert not (book / TIMES_FILE).exists()


def test_execute_rejects_bad_arguments(book):
    with pytest.raises(ValueError, match="names must match at least one notebook"):
        execute_notebooks(["zz_none"], book=book)
    with pytest.raises(ValueError, match="timeout must be an integer >= 1"):
        execute_notebooks(["01_a"], book=book, timeout=0)


def test_main_help_and_bad_names(capsys):
    assert main(["--help"]) == 0
    assert "usage: python -m tsompc._book.notebooks [NAME ...]" in capsys.readouterr().out
    assert main(["--bogus"]) == 2
    bad = capsys.readouterr()
    assert "usage:" in bad.err and not bad.out                                 # a wrong option goes to stderr
    assert main(["zz_no_such_notebook"]) == 2
    assert "error: names must match at least one notebook" in capsys.readouterr().err
