"""Paper protocols as registered experiments, and the runner that executes them.

Every module of this package other than the framework (:data:`FRAMEWORK`) is an experiment
and is imported here, found by its name, which registers it (``@register``); a new
experiment module needs no list to be added to.
"""

import importlib
import pkgutil

from sensorimotor.experiments.base import EXPERIMENTS, Experiment, Unit, UnitOutput, get_experiment, register

#: The modules of the package that are not experiments.
FRAMEWORK = frozenset({"base", "benchmark_suite", "config", "metrics", "options", "requirements", "runner"})
#: The experiment modules, each registering its experiment as it is imported.
EXPERIMENT_MODULES = tuple(
    importlib.import_module(f"{__name__}.{m.name}")
    for m in sorted(pkgutil.iter_modules(__path__), key=lambda m: m.name)
    if m.name not in FRAMEWORK and not m.name.startswith("_")
)

__all__ = ["EXPERIMENTS", "EXPERIMENT_MODULES", "Experiment", "Unit", "UnitOutput", "get_experiment", "register"]
