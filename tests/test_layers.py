"""The package's layers import one way: config <- solver <- physics, control <- rollout <- optim
<- viz, perf <- the command-line modules (docs/design.md, "Layers"). Every import of every module,
function-level ones included, is read from the source; nothing is imported or compiled."""

from __future__ import annotations

import ast
from pathlib import Path

PACKAGE = Path(__file__).resolve().parents[1] / "snake_mjx"
# rank of each layer; a module may import its own layer and lower ranks, and never a layer of
# the same rank beside its own
RANK = {"config": 0, "solver": 1, "physics": 2, "control": 2, "rollout": 3, "optim": 4,
        "viz": 5, "perf": 5, "analysis": 5, "cli": 6}
TOP = {"search", "evaluate", "sweep", "render", "bench", "cli"}  # command-line modules


def layer_of(module: str) -> str | None:
    """'snake_mjx.physics.sim' -> 'physics'; a command-line module -> 'cli'; the package -> None."""
    parts = module.split(".")
    if parts[0] != "snake_mjx" or len(parts) == 1:
        return None
    return "cli" if parts[1] in TOP else parts[1]


def imports(path: Path) -> list[str]:
    out = []
    for node in ast.walk(ast.parse(path.read_text())):
        if isinstance(node, ast.Import):
            out += [a.name for a in node.names]
        elif isinstance(node, ast.ImportFrom) and node.module and node.level == 0:
            out.append(node.module)
            out += [f"{node.module}.{a.name}" for a in node.names if node.module == "snake_mjx"]
    return [m for m in out if m.startswith("snake_mjx")]


def test_every_module_is_in_a_layer():
    top = {p.stem for p in PACKAGE.glob("*.py")} - {"__init__"}
    assert top == TOP, "a new top-level module: give it a layer folder, or make it a command line"
    assert {p.name for p in PACKAGE.iterdir() if p.is_dir() and p.name != "__pycache__"} <= set(RANK)


def test_imports_point_one_way():
    wrong = []
    for path in sorted(PACKAGE.rglob("*.py")):
        rel = path.relative_to(PACKAGE.parent).with_suffix("")
        own = layer_of(".".join(rel.parts))
        if own is None:
            continue
        for module in imports(path):
            other = layer_of(module)
            if other is None or other == own:
                continue
            if RANK[other] >= RANK[own]:
                wrong.append(f"{rel}: imports {module} ({other} is not below {own})")
    assert not wrong, "\n".join(wrong)
