"""Every stored table is read through a checked reader that refuses damage with the file and the line."""

from __future__ import annotations

import csv
import io
import shutil
from pathlib import Path

import pytest

from tsompc import tables
from tsompc.runner import VOUCHES

DATA = Path(__file__).resolve().parents[1] / "book" / "data"
FILES = sorted(p.name for p in DATA.glob("*.csv"))


def test_every_stored_table_is_registered_and_vouched_for():
    assert set(FILES) == set(tables.TABLES), "a committed table without a checked reader, or a reader of none"
    for name in FILES:
        spec = tables.TABLES[name]
        if spec.provenance is not None:
            entry = tables.provenance(DATA / name)[VOUCHES][name]
            assert entry["rows"] == len(tables.load(DATA / name))


def _copy(tmp_path, name) -> Path:
    shutil.copy(DATA / name, tmp_path / name)
    spec = tables.TABLES[name]
    if spec.provenance is not None:
        shutil.copy(DATA / spec.provenance, tmp_path / spec.provenance)
    return tmp_path / name


def _refused(path, text, match):
    path.write_text(text)
    with pytest.raises(ValueError, match=match) as info:
        tables.load(path)
    assert str(path) in str(info.value)
    return str(info.value)


@pytest.mark.parametrize("name", FILES)
def test_a_damaged_table_is_refused_with_its_file_and_line(tmp_path, name):
    path = _copy(tmp_path, name)
    text = path.read_text()
    lines = text.splitlines(keepends=True)
    n = len(lines)                                   # the last line's number
    tables.load(path)
    # the last row cut inside its trailing columns, the line itself whole
    cut = lines[-1].rstrip("\n").rsplit(",", 2)[0] + "\n"
    _refused(path, "".join(lines[:-1]) + cut, rf"line {n} has \d+ of the \d+ fields")
    # cut anywhere inside the last line: no line end
    _refused(path, text[:-7], rf"line {n}, the last, has no line end")
    # a row stored twice
    _refused(path, text + lines[-1], rf"line {n + 1} repeats the key .* of line {n}")
    spec = tables.TABLES[name]
    if spec.provenance is None:
        return
    # a row lost (the provenance vouches for every row)
    _refused(path, "".join(lines[:-1]), r"rows, but its provenance .* vouches for")
    # a value of the wrong kind at line 2
    kinds = tables.provenance(path)[VOUCHES][name]["dtypes"]
    header = next(csv.reader([lines[0]]))
    column = next(c for c in header if kinds[c] == "float" and c not in spec.key)
    row = next(csv.reader([lines[1]]))
    row[header.index(column)] = "abc"
    out = io.StringIO()
    csv.writer(out, lineterminator="\n").writerow(row)
    _refused(path, lines[0] + out.getvalue() + "".join(lines[2:]),
             rf"line 2: {column} = 'abc' is not a float value")
    # one digit changed: the same rows and kinds, other bytes
    i = next(i for i, ch in enumerate(lines[-1]) if ch in "12345678")
    changed = lines[-1][:i] + str(int(lines[-1][i]) + 1) + lines[-1][i + 1:]
    _refused(path, "".join(lines[:-1]) + changed, "its SHA-256 differs from the one its provenance")


def test_a_table_of_an_interrupted_reproduce_is_refused_without_its_provenance(tmp_path):
    path = _copy(tmp_path, "table1.csv")
    (tmp_path / "provenance.json").unlink()
    with pytest.raises(ValueError, match=r"table1\.csv: no provenance \(provenance\.json\) vouches for it"):
        tables.load(path)


def test_unknown_tables_and_missing_provenance_are_named(tmp_path):
    with pytest.raises(ValueError, match="must name a stored table"):
        tables.load(tmp_path / "other.csv")
    with pytest.raises(ValueError, match="no provenance record is kept"):
        tables.provenance(DATA / "nmpc_step.csv")
    with pytest.raises(ValueError, match=r"robots_provenance\.json: not a readable JSON file"):
        tables.provenance(tmp_path / "robots.csv")


def test_vouch_adds_the_vouches_of_older_records_and_refuses_damage(tmp_path):
    path = _copy(tmp_path, "table2.csv")
    record = tables.provenance(path)
    old = {k: v for k, v in record.items() if k != VOUCHES}
    import json

    (tmp_path / "provenance.json").write_text(json.dumps(old))
    assert tables.vouch(tmp_path) == [tmp_path / "provenance.json"]
    assert tables.provenance(path)[VOUCHES] == {"table2.csv": record[VOUCHES]["table2.csv"]}
    assert tables.vouch(tmp_path) == []
    (tmp_path / "provenance.json").write_text(json.dumps(old))
    path.write_text(path.read_text() + path.read_text().splitlines(keepends=True)[-1])
    with pytest.raises(ValueError, match="repeats the key"):
        tables.vouch(tmp_path)


def test_chapters_and_modules_read_stored_results_only_through_the_checked_readers():
    """No chapter reads a table with a bare pandas.read_csv or a provenance with json.loads, and no module
    but the reader itself (tsompc.runner) and the registry (tsompc.tables) calls pandas.read_csv."""
    import json as _json
    import re

    root = Path(__file__).resolve().parents[1]
    bare = re.compile(r"pd\.read_csv\(|json\.loads?\(.*read_text\(|read_text\(\).*json")
    found = []
    for nb in sorted((root / "book").glob("*.ipynb")):
        for i, cell in enumerate(_json.loads(nb.read_text())["cells"]):
            if cell["cell_type"] == "code" and bare.search("".join(cell["source"])):
                found.append(f"{nb.name} cell {i}")
    for module in sorted((root / "tsompc").rglob("*.py")):
        if module.name not in ("runner.py", "tables.py") and "pd.read_csv(" in module.read_text():
            found.append(str(module.relative_to(root)))
    assert not found, f"bare readers of stored results: {found}"
