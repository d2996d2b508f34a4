"""Layering: every import of the package goes down the layer table of docs/architecture.md, and none forms a circle.

The table is data: :func:`layer_table` parses the "Layers" table of docs/architecture.md, so the
document and this test cannot disagree. The graph has one node per module of ``swarmforage`` (a
package's ``__init__`` is the package) and an edge ``a -> b`` for every ``import`` /
``from ... import`` of ``b`` anywhere in ``a``: at the top level, under ``if``/``try``, in a class
and inside a function (a late binding is still a dependency). Only imports under
``if TYPE_CHECKING:`` are left out, since they never run. Importing ``p.m`` is an edge to ``p.m``
(Python also runs ``p/__init__`` first; the package façades import lazily for that reason).

Rules: an edge may point to the same layer or a lower one, never higher, unless it is in
:data:`ALLOWED` (each entry with its reason; every entry must still exist); and the graph —
counting every edge, allowed or not — holds no cycle other than the ones the allowed edges close.
The checker itself is tested by mutation: an upward import planted inside a function of a
copy of the package, and a synthetic graph with a cycle, must both be caught.
"""

from __future__ import annotations

import ast
import re
import shutil
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
SRC = ROOT / "src"
DOC = ROOT / "docs" / "architecture.md"

#: Edges allowed against the table, as (importer, imported) -> why. Empty is the goal.
ALLOWED: dict[tuple[str, str], str] = {
    # A Recording shows itself in a notebook as the interactive player: Jupyter looks up
    # ``_repr_html_`` on the object, so the record (layer 6) reaches its view (viz.player, which
    # loads recordings) inside that method only, as pandas' DataFrame does for its HTML.
    ("swarmforage.recording", "swarmforage.viz.player"): "notebook display of a Recording",
}


# --------------------------------------------------------------------------- the table
def layer_table(doc: Path = DOC) -> dict[str, int]:
    """``{entry: layer}`` from the rows ``| N | `a`, `b/*` … | owns |`` of the doc's "Layers" section.

    An entry is a module path relative to the package: ``config``, ``viz/server``; ``cli/*``
    means the package ``cli`` and every module under it; ``swarmforage`` is the top package.
    """
    text = doc.read_text()
    section = text.split("\n## Layers", 1)[1].split("\n## ", 1)[0]
    table: dict[str, int] = {}
    for line in section.splitlines():
        m = re.match(r"^\|\s*(\d+)\s*\|([^|]*)\|", line)
        if m:
            for entry in re.findall(r"`([^`]+)`", m.group(2)):
                assert entry not in table, f"{entry} is listed twice in the layer table"
                table[entry] = int(m.group(1))
    assert table, f"no layer table found in {doc}"
    return table


def layer_of(module: str, table: dict[str, int]) -> int:
    """The layer of ``module`` (dotted): its own entry, else the nearest enclosing ``pkg/*``."""
    rel = module.removeprefix("swarmforage.").replace(".", "/") if module != "swarmforage" else "swarmforage"
    if rel in table:
        return table[rel]
    parts = rel.split("/")
    for k in range(len(parts), 0, -1):
        star = "/".join(parts[:k]) + "/*"
        if star in table:
            return table[star]
    raise AssertionError(f"{module} is in no row of the layer table of docs/architecture.md")


def entry_matches(entry: str, modules) -> bool:
    if entry.endswith("/*"):
        base = "swarmforage." + entry[:-2].replace("/", ".")
        return any(m == base or m.startswith(base + ".") for m in modules)
    return ("swarmforage" if entry == "swarmforage" else "swarmforage." + entry.replace("/", ".")) in modules


# --------------------------------------------------------------------------- the graph
def module_name(path: Path, src: Path) -> str:
    parts = list(path.relative_to(src).with_suffix("").parts)
    if parts[-1] == "__init__":
        parts = parts[:-1]
    return ".".join(parts)


def _type_checking_only(node: ast.AST) -> bool:
    test = getattr(node, "test", None)
    return isinstance(node, ast.If) and (
        (isinstance(test, ast.Name) and test.id == "TYPE_CHECKING")
        or (isinstance(test, ast.Attribute) and test.attr == "TYPE_CHECKING"))


def imports_of(path: Path, src: Path, modules) -> list[tuple[str, int]]:
    """Every ``(imported swarmforage module, line)`` of the file: at any depth, not under ``if TYPE_CHECKING``."""
    name = module_name(path, src)
    package = name if path.name == "__init__.py" else name.rpartition(".")[0]
    found: list[tuple[str, int]] = []
    stack: list[ast.AST] = [ast.parse(path.read_text())]
    while stack:
        node = stack.pop()
        if _type_checking_only(node):
            stack.extend(node.orelse)  # type: ignore[attr-defined]
            continue
        if isinstance(node, ast.Import):
            found += [(a.name, node.lineno) for a in node.names]
        elif isinstance(node, ast.ImportFrom):
            if node.level:
                base = package.split(".")
                base = base[:len(base) - (node.level - 1)]
                mod = ".".join(base + ([node.module] if node.module else []))
            else:
                mod = node.module or ""
            subs = [f"{mod}.{a.name}" for a in node.names if f"{mod}.{a.name}" in modules]
            found += [(m, node.lineno) for m in (subs or [mod])]  # `from . import rng` imports the submodule
        stack.extend(ast.iter_child_nodes(node))
    out = []
    for mod, line in found:
        if mod != "swarmforage" and not mod.startswith("swarmforage."):
            continue
        while mod not in modules:  # `import swarmforage.x.f` where f is not a module: x
            mod = mod.rpartition(".")[0]
        if mod != name:
            out.append((mod, line))
    return out


def graph(src: Path = SRC) -> dict[str, dict[str, int]]:
    """``{module: {imported module: first line}}`` over every module of ``src/swarmforage``."""
    paths = {module_name(p, src): p for p in (src / "swarmforage").rglob("*.py")}
    g: dict[str, dict[str, int]] = {}
    for name, path in paths.items():
        edges: dict[str, int] = {}
        for mod, line in imports_of(path, src, paths):
            edges.setdefault(mod, line)
        g[name] = edges
    return g


def upward_imports(g, table, allowed=ALLOWED) -> list[str]:
    """Each edge that points to a higher layer and is not allowed, as ``a (L) -> b (L') line N``."""
    bad = []
    for a, deps in sorted(g.items()):
        la = layer_of(a, table)
        for b, line in sorted(deps.items()):
            lb = layer_of(b, table)
            if lb > la and (a, b) not in allowed:
                bad.append(f"{a} (layer {la}) -> {b} (layer {lb}), line {line}")
    return bad


def find_cycle(g) -> list[str] | None:
    """A cycle ``[a, b, …, a]`` of the graph (``{node: iterable of nodes}``), or ``None``."""
    state: dict[str, int] = {}
    path: list[str] = []

    def visit(v):
        state[v] = 1
        path.append(v)
        for w in sorted(g.get(v, ())):
            if state.get(w) == 1:
                return path[path.index(w):] + [w]
            if w not in state:
                found = visit(w)
                if found:
                    return found
        state[v] = 2
        path.pop()
        return None

    for v in sorted(g):
        if v not in state:
            found = visit(v)
            if found:
                return found
    return None


def without(g, edges) -> dict[str, set[str]]:
    return {a: {b for b in deps if (a, b) not in edges} for a, deps in g.items()}


# --------------------------------------------------------------------------- the checks
def test_every_module_has_one_layer_and_every_row_names_modules():
    g, table = graph(), layer_table()
    assert len(g) > 40
    for module in g:
        layer_of(module, table)  # raises for a module in no row
    stale = [entry for entry in table if not entry_matches(entry, g)]
    assert not stale, f"rows of the layer table name no module: {stale}"


def test_every_import_goes_down_the_table():
    bad = upward_imports(graph(), layer_table())
    assert not bad, "imports against docs/architecture.md's layer table:\n" + "\n".join(bad)


def test_every_allowed_edge_still_exists():
    g = graph()
    stale = [edge for edge in ALLOWED if edge[1] not in g.get(edge[0], {})]
    assert not stale, f"remove these from ALLOWED, they are gone: {stale}"


def test_no_import_circle_counting_imports_inside_functions():
    g = graph()
    cycle = find_cycle(without(g, ALLOWED))
    assert cycle is None, " -> ".join(cycle)


def test_the_cycle_finder_finds_one():
    assert find_cycle({"a": {"b"}, "b": {"c"}, "c": {"a"}}) == ["a", "b", "c", "a"]
    assert find_cycle({"a": {"b"}, "b": {"c"}, "c": set()}) is None


def test_the_checker_fails_on_a_planted_upward_import(tmp_path):
    """Mutation: an import of the simulation inside a function of config (layer 1 -> 7), in a copy of the package."""
    shutil.copytree(SRC / "swarmforage", tmp_path / "swarmforage")
    config = tmp_path / "swarmforage" / "config.py"
    config.write_text(config.read_text() + "\n\ndef _planted():\n    from .simulation import simulate\n\n    return simulate\n")
    g, table = graph(tmp_path), layer_table()
    assert g["swarmforage.config"]["swarmforage.simulation"] > 0
    bad = upward_imports(g, table)
    assert any(b.startswith("swarmforage.config (layer 1) -> swarmforage.simulation (layer 7)") for b in bad), bad
    cycle = find_cycle(without(g, ALLOWED))  # simulation imports config: the planted edge closes a circle
    assert cycle is not None and "swarmforage.config" in cycle and "swarmforage.simulation" in cycle
    # and one under `if TYPE_CHECKING:` is not an edge (it never runs)
    config.write_text(config.read_text().replace("def _planted():\n    from .simulation import simulate",
                                                 "def _planted():\n    if TYPE_CHECKING:\n        from .simulation import simulate"))
    assert "swarmforage.simulation" not in graph(tmp_path)["swarmforage.config"]


def test_a_module_missing_from_the_table_fails(tmp_path):
    doc = tmp_path / "architecture.md"
    doc.write_text(DOC.read_text().replace("`batch`, ", ""))
    with pytest.raises(AssertionError, match="swarmforage.batch is in no row"):
        layer_of("swarmforage.batch", layer_table(doc))


def test_config_does_not_load_numba():
    code = "import sys, swarmforage.config, swarmforage.modes, swarmforage.core.errors; print('numba' in sys.modules)"
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert out.stdout.strip() == "False"
