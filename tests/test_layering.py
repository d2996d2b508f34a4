"""Layering: the package's module-level imports form no cycle, and the light modules load no numba.

The graph has one node per module of ``swarmforage`` (a package's ``__init__`` is the package);
an edge ``a -> b`` for every ``import``/``from ... import`` of ``b`` at the top level of ``a``
(imports inside functions are deliberate late bindings — e.g. ``config`` finding registered
controllers — and are not edges). docs/architecture.md draws the layers.
"""

from __future__ import annotations

import ast
import subprocess
import sys
from pathlib import Path

SRC = Path(__file__).resolve().parents[1] / "src"
PKG = SRC / "swarmforage"


def module_name(path: Path) -> str:
    parts = list(path.relative_to(SRC).with_suffix("").parts)
    if parts[-1] == "__init__":
        parts = parts[:-1]
    return ".".join(parts)


def top_level_imports(path: Path, modules=frozenset()) -> set[str]:
    tree = ast.parse(path.read_text())
    name = module_name(path)
    package = name if path.name == "__init__.py" else name.rpartition(".")[0]
    out = set()
    for node in tree.body:  # module level only (including under `if`/`try` at the top)
        stack = [node]
        while stack:
            n = stack.pop()
            if isinstance(n, ast.Import):
                out.update(a.name for a in n.names)
            elif isinstance(n, ast.ImportFrom):
                if n.level:
                    base = package.split(".")
                    base = base[:len(base) - (n.level - 1)]
                    mod = ".".join(base + ([n.module] if n.module else []))
                else:
                    mod = n.module or ""
                subs = {f"{mod}.{a.name}" for a in n.names} & set(modules)
                if subs:  # `from . import rng` imports the submodule (the package is already loading)
                    out.update(subs)
                else:
                    out.add(mod)
            elif isinstance(n, (ast.If, ast.Try)):
                stack.extend(ast.iter_child_nodes(n))
    return {m for m in out if m == "swarmforage" or m.startswith("swarmforage.")}


def graph() -> dict[str, set[str]]:
    modules = {module_name(p): p for p in PKG.rglob("*.py")}
    g = {}
    for name, path in modules.items():
        g[name] = {m for m in top_level_imports(path, modules) if m in modules and m != name}
    return g


def find_cycle(g: dict[str, set[str]]) -> list[str] | None:
    state: dict[str, int] = {}
    path: list[str] = []

    def visit(v):
        state[v] = 1
        path.append(v)
        for w in sorted(g[v]):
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


def test_the_module_graph_has_no_cycle():
    g = graph()
    assert len(g) > 40
    assert find_cycle(g) is None, " -> ".join(find_cycle(g))


def test_the_cycle_finder_finds_one():
    assert find_cycle({"a": {"b"}, "b": {"c"}, "c": {"a"}}) == ["a", "b", "c", "a"]


def test_bottom_and_engine_layers_import_only_downward():
    g = graph()
    for name, deps in g.items():
        if name.startswith("swarmforage.core"):
            assert all(d.startswith("swarmforage.core") for d in deps), (name, deps)
        if name.startswith("swarmforage.engine"):
            assert not any(d.startswith(("swarmforage.controllers", "swarmforage.simulation",
                                         "swarmforage.experiments", "swarmforage.planning")) for d in deps), (name, deps)
        if name.startswith("swarmforage.models"):
            assert not any(d.startswith(("swarmforage.engine", "swarmforage.controllers")) for d in deps), (name, deps)


def test_config_does_not_load_numba():
    code = "import sys, swarmforage.config, swarmforage.modes, swarmforage.core.errors; print('numba' in sys.modules)"
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert out.stdout.strip() == "False"
