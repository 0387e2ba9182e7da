"""The engine package's import graph, from the AST: every import counts, the ones inside
functions and under ``TYPE_CHECKING`` too, and no cycle is allowed among its modules."""

from __future__ import annotations

import ast
from pathlib import Path

import lockctl.engine

PACKAGE = "lockctl.engine"
ROOT = Path(lockctl.engine.__file__).parent


def module_name(path: Path) -> str:
    return PACKAGE if path.name == "__init__.py" else f"{PACKAGE}.{path.stem}"


def imported(tree: ast.AST, here: str) -> set[str]:
    """Every module ``here`` imports, wherever the import statement sits."""
    out: set[str] = set()
    for node in ast.walk(tree):
        if isinstance(node, ast.Import):
            out.update(a.name for a in node.names)
        elif isinstance(node, ast.ImportFrom):
            base = node.module or ""
            if node.level:  # relative: resolve against this module's package
                parts = here.split(".")
                pkg = parts if here == PACKAGE else parts[:-1]
                base = ".".join(pkg[: len(pkg) - node.level + 1] + ([base] if base else []))
            out.add(base)
            out.update(f"{base}.{a.name}" for a in node.names)  # `from pkg import module`
    return out


def engine_graph() -> dict[str, set[str]]:
    files = sorted(ROOT.glob("*.py"))
    names = {module_name(p) for p in files}
    graph: dict[str, set[str]] = {}
    for p in files:
        here = module_name(p)
        graph[here] = {m for m in imported(ast.parse(p.read_text()), here) if m in names} - {here}
    return graph


def find_cycle(graph: dict[str, set[str]]) -> list[str] | None:
    """A cycle as [a, b, ..., a], or None (depth-first, three colours)."""
    state: dict[str, int] = {}
    stack: list[str] = []

    def visit(node: str) -> list[str] | None:
        state[node] = 1
        stack.append(node)
        for nxt in sorted(graph.get(node, ())):
            if state.get(nxt) == 1:
                return stack[stack.index(nxt) :] + [nxt]
            if nxt not in state and (found := visit(nxt)):
                return found
        stack.pop()
        state[node] = 2
        return None

    for node in sorted(graph):
        if node not in state and (found := visit(node)):
            return found
    return None


def test_the_cycle_finder_finds_a_lazy_import_cycle() -> None:
    src = "def f():\n    from lockctl.engine.b import x\n"
    lazy = imported(ast.parse(src), "lockctl.engine.a") & {"lockctl.engine.b"}
    graph = {"lockctl.engine.a": lazy, "lockctl.engine.b": {"lockctl.engine.a"}}
    assert find_cycle(graph) == ["lockctl.engine.a", "lockctl.engine.b", "lockctl.engine.a"]
    assert find_cycle({"a": {"b"}, "b": set()}) is None


def test_no_import_cycle_among_the_engine_modules() -> None:
    graph = engine_graph()
    assert {"lockctl.engine.engine", "lockctl.engine.live", "lockctl.engine.watchdog"} <= set(graph)
    assert graph["lockctl.engine.engine"]  # the graph is really read
    assert find_cycle(graph) is None, find_cycle(graph)


def test_only_the_package_front_imports_the_engine_class() -> None:
    """A collaborator that imported the Engine (or the package front) would be the mixin
    back-reference again: only ``__init__`` may."""
    graph = engine_graph()
    for mod, deps in graph.items():
        if mod != PACKAGE:
            assert PACKAGE not in deps and (
                mod == "lockctl.engine.engine" or "lockctl.engine.engine" not in deps
            ), mod
            # the Engine's runtime half (its base class) is the Engine's alone as well
            assert mod == "lockctl.engine.engine" or "lockctl.engine.runtime" not in deps, mod
