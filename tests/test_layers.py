"""The layer rules of docs/ARCHITECTURE.md, read from the import statements of every module.

The core (game, strategy, vision, flight, rt) imports no edge or application package, and the game
layer (match) imports no simulation, adapter, display, command, fault or assembly code. Imports
inside functions count too: a late import is still a dependency.
"""

from __future__ import annotations

import ast
from pathlib import Path

import pytest

PACKAGE = Path(__file__).resolve().parents[1] / "swarmplay_rt"

EDGES = ("sim", "adapters", "display", "commands", "faults", "bench", "app")
FORBIDDEN = {
    "game": (*EDGES, "match"),
    "strategy": (*EDGES, "match"),
    "vision": (*EDGES, "match"),
    "flight": (*EDGES, "match"),
    "rt": (*EDGES, "match"),
    "match": EDGES,
}


def imported_modules(source: str, package: str) -> set[str]:
    """Every absolute module name the source of a module in `package` imports (relative imports
    resolved against the package; `from a import b` counts as a and as a.b)."""
    found: set[str] = set()
    for node in ast.walk(ast.parse(source)):
        if isinstance(node, ast.Import):
            found.update(alias.name for alias in node.names)
        elif isinstance(node, ast.ImportFrom):
            if node.level:
                parts = package.split(".")
                base = parts[: len(parts) - node.level + 1]
                module = ".".join([*base, node.module] if node.module else base)
            else:
                module = node.module or ""
            found.add(module)
            found.update(f"{module}.{alias.name}" for alias in node.names)
    return found


def module_imports(path: Path) -> set[str]:
    package = ".".join(path.relative_to(PACKAGE.parent).with_suffix("").parts[:-1])
    return imported_modules(path.read_text(encoding="utf-8"), package)


def layer_of(module: str) -> str | None:
    parts = module.split(".")
    return parts[1] if len(parts) > 1 and parts[0] == "swarmplay_rt" else None


def violations(layer: str) -> list[str]:
    out = []
    for path in sorted((PACKAGE / layer).rglob("*.py")):
        for module in sorted(module_imports(path)):
            if layer_of(module) in FORBIDDEN[layer]:
                out.append(f"{path.relative_to(PACKAGE.parent)} imports {module}")
    return out


@pytest.mark.parametrize("layer", sorted(FORBIDDEN))
def test_layer_imports_only_what_it_may(layer: str) -> None:
    assert (PACKAGE / layer).is_dir()
    assert violations(layer) == []


def test_the_rule_sees_late_and_relative_imports() -> None:
    """The checker itself: an import inside a function and a relative one are both found."""
    source = "def f():\n    from swarmplay_rt.sim import SwarmSim\n\nfrom ..adapters import hardware\n"
    layers = {layer_of(m) for m in imported_modules(source, "swarmplay_rt.match")}
    assert {"sim", "adapters"} <= layers
    assert "swarmplay_rt.game.board" in module_imports(PACKAGE / "match" / "match.py")


MAX_MODULE_LINES = 600  # docs/ARCHITECTURE.md: a module over this does more than one job
# The core, the game, and the edges that have been cut to size (the fault injector, the display).
SIZE_LIMITED = (*sorted(FORBIDDEN), "faults", "display")


@pytest.mark.parametrize("layer", SIZE_LIMITED)
def test_no_module_of_a_size_limited_layer_is_over_600_lines(layer: str) -> None:
    assert (PACKAGE / layer).is_dir()
    long = [
        f"{path.relative_to(PACKAGE.parent)}: {n} lines"
        for path in sorted((PACKAGE / layer).rglob("*.py"))
        if (n := len(path.read_text(encoding="utf-8").splitlines())) > MAX_MODULE_LINES
    ]
    assert long == []
