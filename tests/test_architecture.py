"""Imports point one way, along the layers.

    data -> features -> align -> models -> fusion -> evaluation -> tasks -> experiments -> report -> cli

``sim`` may depend on ``data`` only, and only ``tasks`` and the layers above it (and ``cli``) may
import ``sim``. A module may import from its own layer and below, and every layer may import the
shared foundations (``errors``, ``progress``, ``optional``, ``processes``, ``registry``,
``seeding``, ``wording``).

Every import anywhere in a file counts: ``import sensorimotor.x.y``, ``from sensorimotor import x``,
``from sensorimotor.x import y``, relative imports (``from .. import x``, ``from ..x import y``), and
imports inside functions or ``if TYPE_CHECKING:`` blocks (the whole syntax tree is walked), plus
``importlib.import_module("sensorimotor.x")`` with a literal name.
"""

from __future__ import annotations

import ast
from collections.abc import Iterator
from pathlib import Path

import pytest

SRC = Path(__file__).resolve().parents[1] / "src" / "sensorimotor"
PACKAGE = "sensorimotor"
LAYERS = ["data", "features", "align", "models", "fusion", "evaluation", "tasks", "experiments", "report", "cli"]
# Shared foundations every layer may use.
BASE = {"errors", "progress", "optional", "processes", "registry", "seeding", "wording", "__init__"}

#: Known upward imports in files this test does not fix, each with the reason it is tolerated for
#: now: ``(importing module, imported module) -> reason``. Keep it empty; an entry is a debt that
#: stays visible here until the import is moved.
ALLOWED: dict[tuple[str, str], str] = {}


def _layer(module: str) -> str | None:
    head = module.split(".")[0]
    return head if head in LAYERS or head == "sim" else None


def _allowed(own: str, target: str) -> bool:
    """Whether a module of layer ``own`` may import one of layer ``target``."""
    if own == "sim":
        return target in ("sim", "data")
    if target == "sim":
        return LAYERS.index(own) >= LAYERS.index("tasks") or own == "cli"
    return LAYERS.index(target) <= LAYERS.index(own)


def _absolute(name: str) -> str | None:
    """``sensorimotor.x.y`` -> ``x.y``; ``sensorimotor`` alone -> ``__init__``; anything else -> None."""
    if name == PACKAGE:
        return "__init__"
    if name.startswith(PACKAGE + "."):
        return name.removeprefix(PACKAGE + ".")
    return None


def _from_targets(node: ast.ImportFrom, package: tuple[str, ...]) -> list[str]:
    """The modules (relative to ``sensorimotor``) that one ``from ... import ...`` statement reaches.

    ``package`` is the importing module's package, e.g. ``("data", "importers")``; ``()`` for a
    module directly under ``sensorimotor``.
    """
    if node.level == 0:
        base = _absolute(node.module or "")
        if base is None:
            return []
        if base != "__init__":
            return [base]
        # `from sensorimotor import x`: x is a subpackage or module, or a name of __init__ (which is
        # not a layer, e.g. __version__, and so is ignored like BASE).
        return [a.name for a in node.names]
    if node.level - 1 > len(package):  # beyond the top of the package: not an import of ours
        return []
    base_parts = package[: len(package) - (node.level - 1)]
    if node.module:
        return [".".join((*base_parts, *node.module.split(".")))]
    return [".".join((*base_parts, a.name)) for a in node.names]


def _import_module_target(node: ast.Call) -> str | None:
    """The module of ``importlib.import_module("sensorimotor.x")`` (or ``import_module(...)``) with a literal name."""
    func = node.func
    name = func.attr if isinstance(func, ast.Attribute) else func.id if isinstance(func, ast.Name) else ""
    if name != "import_module" or not node.args:
        return None
    arg = node.args[0]
    if isinstance(arg, ast.Constant) and isinstance(arg.value, str):
        return _absolute(arg.value)
    return None


def imported_modules(source: str, module: str) -> Iterator[str]:
    """Every ``sensorimotor`` module that ``source`` imports, relative to the package.

    Parameters
    ----------
    source : str
        Python source of one module.
    module : str
        Its dotted name relative to ``sensorimotor`` (``data.integrity``; ``data.__init__`` for a
        package's ``__init__.py``), which relative imports are resolved against.
    """
    package = tuple(module.split("."))[:-1]
    for node in ast.walk(ast.parse(source)):
        if isinstance(node, ast.Import):
            for alias in node.names:
                target = _absolute(alias.name)
                if target is not None:
                    yield target
        elif isinstance(node, ast.ImportFrom):
            yield from _from_targets(node, package)
        elif isinstance(node, ast.Call):
            target = _import_module_target(node)
            if target is not None:
                yield target


def upward_imports(source: str, module: str) -> list[str]:
    """The imports of ``source`` (module ``module``, see :func:`imported_modules`) that break the layering."""
    own = _layer(module)
    if own is None:
        return []
    bad = []
    for target_module in imported_modules(source, module):
        target = _layer(target_module)
        if target is None or target_module.split(".")[0] in BASE:
            continue
        if not _allowed(own, target):
            bad.append(target_module)
    return bad


def _module_name(path: Path) -> str:
    return ".".join(path.relative_to(SRC).with_suffix("").parts)


def test_layers_import_downward_only() -> None:
    bad, tolerated = [], set()
    for path in sorted(SRC.rglob("*.py")):
        module = _module_name(path)
        for target in upward_imports(path.read_text(), module):
            if (module, target) in ALLOWED:
                tolerated.add((module, target))
            else:
                bad.append(f"{module}: imports {target}")
    assert not bad, "upward imports:\n" + "\n".join(bad)
    # An allow-list entry whose import is gone must go too, so the list never hides a new one.
    stale = sorted(set(ALLOWED) - tolerated)
    assert not stale, f"ALLOWED entries no longer needed: {stale}"


# -- the checker itself ---------------------------------------------------------------------------

VIOLATIONS = {
    "absolute dotted import": ("data.x", "import sensorimotor.report.html\n", ["report.html"]),
    "absolute import with alias": ("data.x", "import sensorimotor.models as m\n", ["models"]),
    "from the package": ("data.x", "from sensorimotor import report\n", ["report"]),
    "from a subpackage": ("features.x", "from sensorimotor.tasks.context_models import f\n", ["tasks.context_models"]),
    "relative, package only": ("data.x", "from .. import report\n", ["report"]),
    "relative, module": ("data.x", "from ..report import z\n", ["report"]),
    "relative from a subpackage": ("data.importers.x", "from ...models import y\n", ["models"]),
    "relative inside __init__": ("data.__init__", "from ..features import spectral\n", ["features"]),
    "inside a function": ("models.x", "def f():\n    from sensorimotor.fusion import w\n    return w\n", ["fusion"]),
    "under TYPE_CHECKING": (
        "data.x",
        "from typing import TYPE_CHECKING\nif TYPE_CHECKING:\n    from sensorimotor.report import Page\n",
        ["report"],
    ),
    "inside a class method": (
        "features.x",
        "class A:\n    def m(self):\n        import sensorimotor.experiments\n",
        ["experiments"],
    ),
    "import_module with a literal": (
        "data.x",
        "import importlib\nimportlib.import_module('sensorimotor.cli')\n",
        ["cli"],
    ),
    "sim reaching past data": ("sim.world", "from sensorimotor.features import spectral\n", ["features"]),
    "data reaching sim": ("data.x", "from ..sim import world\n", ["sim"]),
}


@pytest.mark.parametrize("module, source, expected", list(VIOLATIONS.values()), ids=list(VIOLATIONS))
def test_checker_finds_each_kind_of_upward_import(module: str, source: str, expected: list[str]) -> None:
    assert upward_imports(source, module) == expected


ALLOWED_SOURCES = {
    "same layer, relative": ("data.importers.x", "from . import _text\nfrom .._text import y\n"),
    "downward, relative": ("models.x", "from ..features import som\nfrom ..data.store import f\n"),
    "downward, absolute": ("tasks.x", "import sensorimotor.models.rls\nfrom sensorimotor import data\n"),
    "shared foundations": ("data.x", "from sensorimotor import errors\nfrom ..progress import bar\n"),
    "names of the package itself": ("data.x", "import sensorimotor\nfrom sensorimotor import __version__\n"),
    "other packages": ("data.x", "import numpy\nfrom report import x\nfrom os import path\n"),
    "sim on data": ("sim.world", "from ..data import records\n"),
    "tasks on sim": ("tasks.x", "from sensorimotor.sim import world\n"),
    "cli on everything": ("cli", "from sensorimotor import report, sim, experiments\n"),
    "a dynamic name": ("data.x", "import importlib\nimportlib.import_module(name)\n"),
}


@pytest.mark.parametrize("module, source", list(ALLOWED_SOURCES.values()), ids=list(ALLOWED_SOURCES))
def test_checker_accepts_downward_and_outside_imports(module: str, source: str) -> None:
    assert upward_imports(source, module) == []


def test_checker_resolves_relative_imports_against_the_package() -> None:
    src = "from . import a\nfrom .. import b\nfrom ..c.d import e\nfrom .f import g\n"
    expected = ["data.importers.a", "data.b", "data.c.d", "data.importers.f"]
    assert list(imported_modules(src, "data.importers.x")) == expected
    # In a package's __init__, `.` is that package.
    assert list(imported_modules("from . import a\n", "data.__init__")) == ["data.a"]
    # Too many dots lead out of the package: not one of ours.
    assert list(imported_modules("from .... import a\n", "data.x")) == []
