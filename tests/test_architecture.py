"""Imports point one way: data -> features -> models -> fusion -> tasks -> experiments -> report -> cli.

``sim`` may depend on ``data`` only. A module may import from its own layer and below.
"""

from __future__ import annotations

import ast
from pathlib import Path

SRC = Path(__file__).resolve().parents[1] / "src" / "sensorimotor"
LAYERS = ["data", "features", "align", "models", "fusion", "tasks", "evaluation", "experiments", "report", "cli"]
# Shared foundations every layer may use.
BASE = {"errors", "progress", "optional", "processes", "__init__"}


def _layer(module: str) -> str | None:
    head = module.split(".")[0]
    return head if head in LAYERS or head == "sim" else None


def _imports(path: Path) -> list[str]:
    tree = ast.parse(path.read_text())
    out = []
    for node in ast.walk(tree):
        if isinstance(node, ast.ImportFrom) and node.module and node.module.startswith("sensorimotor."):
            out.append(node.module.removeprefix("sensorimotor."))
        elif isinstance(node, ast.Import):
            out += [a.name.removeprefix("sensorimotor.") for a in node.names if a.name.startswith("sensorimotor.")]
    return out


def test_layers_import_downward_only() -> None:
    bad = []
    for path in SRC.rglob("*.py"):
        rel = path.relative_to(SRC).with_suffix("")
        own = _layer(".".join(rel.parts))
        if own is None:
            continue
        for mod in _imports(path):
            target = _layer(mod)
            if target is None or mod.split(".")[0] in BASE:
                continue
            if own == "sim":
                ok = target in ("sim", "data")
            elif target == "sim":
                ok = LAYERS.index(own) >= LAYERS.index("tasks") or own == "cli"
            else:
                ok = LAYERS.index(target) <= LAYERS.index(own)
            if not ok:
                bad.append(f"{rel}: imports {mod}")
    assert not bad, "upward imports:\n" + "\n".join(bad)
