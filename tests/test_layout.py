"""The package's layout: no import cycles, the paper's numbers import nothing, the book's tooling apart."""

import ast
from pathlib import Path

PACKAGE = Path(__file__).resolve().parents[1] / "tsompc"
#: The one import inside a function that closes a cycle: the CVXPY reference (mpc) diagnoses an
#: overflow with the compiled engine's condensed Hessian, and the engine (condensed) is built on the
#: reference's checks of a design.  Nothing else may.
KNOWN_LAZY_CYCLES = {("tsompc.condensed", "tsompc.mpc")}


def _modules():
    out = {}
    for f in PACKAGE.rglob("*.py"):
        name = ".".join(f.relative_to(PACKAGE.parent).with_suffix("").parts).removesuffix(".__init__")
        out[name] = f
    return out


def _imports(name, path, mods, top_level):
    package = name if path.name == "__init__.py" else name.rsplit(".", 1)[0]
    tree = ast.parse(path.read_text())
    nodes = tree.body if top_level else list(ast.walk(tree))
    found = set()
    for n in nodes:
        if isinstance(n, ast.ImportFrom):
            if n.level:
                parts = package.split(".")
                base = parts[:len(parts) - n.level + 1]
                module = ".".join(base + ([n.module] if n.module else []))
            else:
                module = n.module or ""
            for a in n.names:
                sub = f"{module}.{a.name}"
                found.add(sub if sub in mods else module)
        elif isinstance(n, ast.Import):
            found.update(a.name for a in n.names)
    return {m for m in found if m in mods and m != name}


def _cycles(top_level):
    mods = _modules()
    graph = {m: _imports(m, f, mods, top_level) for m, f in mods.items()}
    cycles = set()

    def walk(start, node, path):
        for nxt in graph[node]:
            if nxt == start:
                cycles.add(tuple(path))
            elif nxt not in path and nxt > start:
                walk(start, nxt, path + [nxt])

    for m in graph:
        walk(m, m, [m])
    return cycles, graph


def test_no_import_cycle_at_module_level():
    cycles, _ = _cycles(top_level=True)
    assert not cycles


def test_imports_inside_functions_close_only_the_known_cycle():
    cycles, _ = _cycles(top_level=False)
    assert cycles == KNOWN_LAZY_CYCLES


def test_the_paper_imports_nothing_and_the_science_does_not_import_the_book_tooling():
    _, graph = _cycles(top_level=False)
    assert graph["tsompc.paper"] == set()
    users = {m for m, deps in graph.items() if any(d.startswith("tsompc._book") for d in deps)}
    assert {u for u in users if not u.startswith("tsompc._book")} == set()
    assert "tsompc.experiments" not in graph
