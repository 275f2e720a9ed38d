"""The package's import graph, read from the source with ast: the layers of docs/design.md
hold, and the imports made when a module is loaded form no cycle."""

from __future__ import annotations

import ast
import graphlib
from pathlib import Path

import pytest

SRC = Path(__file__).resolve().parents[1] / "src"

#: The layers of docs/design.md, bottom up: a module may import only from its own layer or
#: the ones below.
LAYERS: dict[str, int] = {
    **dict.fromkeys(
        ["errors", "_types", "_borrowed", "_jit", "_validation", "_names", "_docstrings", "_io"], 1
    ),
    "_lifeline": 1,
    "models": 2,
    "references": 3,
    "fuzzy": 3,
    "controllers": 4,
    "disturbances": 4,
    "simulation": 5,
    "metrics": 6,
    "plotting": 6,
    "experiments": 7,
    "cli": 8,
}


def _module_name(path: Path) -> tuple[str, list[str]]:
    """Dotted name of a source file and the package its relative imports start from."""
    parts = list(path.relative_to(SRC).with_suffix("").parts)
    if parts[-1] == "__init__":
        parts = parts[:-1]
        return ".".join(parts), parts
    return ".".join(parts), parts[:-1]


def _imports() -> list[tuple[str, str, bool]]:
    """(importing module, imported module, made at load time) for every import of the
    package's own modules; ``from package import submodule`` counts as the submodule."""
    files = sorted((SRC / "armcontrol").rglob("*.py"))
    modules = {_module_name(p)[0] for p in files}
    found = []
    for path in files:
        module, package = _module_name(path)
        tree = ast.parse(path.read_text(encoding="utf-8"))
        top = {id(n) for n in tree.body}
        for node in ast.walk(tree):
            if isinstance(node, ast.Import):
                targets = [a.name for a in node.names]
            elif isinstance(node, ast.ImportFrom):
                base = package[: len(package) - node.level + 1] if node.level else []
                target = ".".join(base + ([node.module] if node.module else []))
                targets = [
                    f"{target}.{a.name}" if f"{target}.{a.name}" in modules else target
                    for a in node.names
                ]
            else:
                continue
            for t in targets:
                if t.startswith("armcontrol") and t != module:
                    found.append((module, t, id(node) in top))
    return found


def _layer(module: str) -> int | None:
    parts = module.split(".")
    return LAYERS.get(parts[1]) if len(parts) > 1 else None


IMPORTS = _imports()


def test_every_module_is_in_a_layer() -> None:
    modules = {m for m, _, _ in IMPORTS} | {t for _, t, _ in IMPORTS}
    assert len(modules) >= 50  # the walk finds the package (it is not vacuous)
    loose = sorted(m for m in modules if m != "armcontrol" and _layer(m) is None)
    assert not loose, f"modules in no layer of docs/design.md: {loose}"


@pytest.mark.parametrize("at_load", [True, False], ids=["at-load", "any"])
def test_no_module_imports_from_a_layer_above_it(at_load: bool) -> None:
    # `SimulationResult.plot()` imports `plotting` when it is called: the one import of a
    # higher layer, which docs/design.md names
    allowed = {("armcontrol.simulation.result", "armcontrol.plotting")}
    up = [
        f"{m} (layer {_layer(m)}) imports {t} (layer {_layer(t)})"
        for m, t, top in IMPORTS
        if (top or not at_load)
        and m != "armcontrol"
        and t != "armcontrol"
        and _layer(t) > _layer(m)  # type: ignore[operator]
        and (at_load or (m, t) not in allowed)
    ]
    assert not up, up


def test_the_imports_made_at_load_time_have_no_cycle() -> None:
    graph: dict[str, set[str]] = {}
    for m, t, top in IMPORTS:
        graph.setdefault(m, set())
        if top:
            graph[m].add(t)
    assert sum(len(v) for v in graph.values()) >= 100
    graphlib.TopologicalSorter(graph).prepare()  # raises CycleError on a cycle
