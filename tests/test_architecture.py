"""The package's shape: no import cycle between its packages or top-level modules, and no module too long.

import-linter (``lint-imports``, run by ``.ci/run``) keeps the layers of docs/architecture.md; these tests
add what a layers contract does not say: siblings of one layer never form a cycle either, lazy imports inside
functions included (grimp, import-linter's graph, reads every import statement of a module).
"""

from __future__ import annotations

from pathlib import Path

import grimp
import pytest

PACKAGE = Path(__file__).resolve().parent.parent / "gcsplan"
MAX_MODULE_LINES = 600


def _unit(module: str) -> str:
    """``gcsplan.app.route.x`` -> ``gcsplan.app``: the package or top-level module that holds a module."""
    parts = module.split(".")
    return ".".join(parts[:2])


def _unit_graph() -> dict[str, set[str]]:
    graph = grimp.build_graph("gcsplan", cache_dir=None)
    edges: dict[str, set[str]] = {}
    for importer in graph.modules:
        if importer == "gcsplan":  # the package facade re-exports the public API
            continue
        for imported in graph.find_modules_directly_imported_by(importer):
            a, b = _unit(importer), _unit(imported)
            if a != b and b != "gcsplan":
                edges.setdefault(a, set()).add(b)
    return edges


def _find_cycle(edges: dict[str, set[str]]) -> list[str] | None:
    state: dict[str, int] = {}
    stack: list[str] = []

    def visit(node: str) -> list[str] | None:
        state[node] = 1
        stack.append(node)
        for nxt in sorted(edges.get(node, ())):
            if state.get(nxt) == 1:
                return [*stack[stack.index(nxt):], nxt]
            if nxt not in state:
                found = visit(nxt)
                if found:
                    return found
        stack.pop()
        state[node] = 2
        return None

    for node in sorted(edges):
        if node not in state:
            found = visit(node)
            if found:
                return found
    return None


def test_no_import_cycle_between_packages_or_top_level_modules() -> None:
    edges = _unit_graph()
    assert "gcsplan.app" in edges and "gcsplan.planner" in {b for bs in edges.values() for b in bs}
    cycle = _find_cycle(edges)
    assert cycle is None, "import cycle: " + " -> ".join(cycle or [])


def test_the_cycle_finder_finds_a_cycle() -> None:
    assert _find_cycle({"a": {"b"}, "b": {"c"}, "c": {"a"}}) == ["a", "b", "c", "a"]
    assert _find_cycle({"a": {"b"}, "b": {"c"}}) is None


@pytest.mark.parametrize("path", sorted(PACKAGE.rglob("*.py")), ids=lambda p: str(p.relative_to(PACKAGE)))
def test_no_module_is_over_600_lines(path: Path) -> None:
    n = len(path.read_text(encoding="utf-8").splitlines())
    assert n <= MAX_MODULE_LINES, f"{path.relative_to(PACKAGE.parent)} has {n} lines (at most {MAX_MODULE_LINES})"


def test_the_encoder_knows_nothing_of_flights() -> None:
    graph = grimp.build_graph("gcsplan", cache_dir=None)
    for module in graph.modules:
        if module.startswith("gcsplan.mavlink") or module.startswith("gcsplan.waypoints"):
            imported = graph.find_modules_directly_imported_by(module)
            bad = sorted(m for m in imported if m.startswith(("gcsplan.flight", "gcsplan.asflown")))
            assert not bad, f"{module} imports {bad}"
