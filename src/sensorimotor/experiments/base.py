"""What an experiment is: a configuration, units of work, and a summary of their outputs.

An experiment is generic over datasets: it asks for contexts and labels, never for a
particular file. Its work is split into *units* (a fold of a context, a projection, a
repetition) that run independently, each with its own seed derived from the run's seed
and the unit's key, so results do not depend on the order, the backend or the number of
workers.
"""

from __future__ import annotations

import hashlib
from abc import ABC, abstractmethod
from collections.abc import Mapping
from dataclasses import dataclass, field
from typing import Any, ClassVar

import numpy as np

from sensorimotor.data.dataset import Dataset
from sensorimotor.errors import InvalidOptionError, SensorimotorError
from sensorimotor.experiments.options import Check, check_options


@dataclass(frozen=True)
class Unit:
    """One independent piece of a sweep.

    Attributes
    ----------
    key : str
        Unique within the run, safe as a file name (``fold2-shake-audio``).
    params : mapping
        JSON-serialisable description of the work.
    """

    key: str
    params: Mapping[str, Any] = field(default_factory=dict)


@dataclass(frozen=True)
class UnitOutput:
    """What a unit returns: JSON-able values and named arrays (checkpointed as ``.npz``)."""

    values: Mapping[str, Any] = field(default_factory=dict)
    arrays: Mapping[str, np.ndarray] = field(default_factory=dict)


@dataclass(frozen=True)
class Summary:
    """An experiment's result: metrics for ``results.json`` and per-row predictions.

    ``predictions`` maps column names to equal-length 1-D arrays (written as Parquet).
    """

    metrics: Mapping[str, Any]
    predictions: Mapping[str, np.ndarray] = field(default_factory=dict)


def unit_seed(seed: int, key: str) -> int:
    """A 32-bit seed for one unit, from the run's seed and the unit's key (stable across runs)."""
    digest = hashlib.sha256(f"{int(seed)}/{key}".encode()).digest()
    return int.from_bytes(digest[:4], "little")


class Experiment(ABC):
    """Base class of every registered experiment."""

    #: Registry name, used on the command line.
    name: ClassVar[str]
    #: One line for ``sensorimotor experiments``.
    summary: ClassVar[str]
    #: The paper the experiment reproduces, if any.
    paper: ClassVar[str] = ""
    #: A check of the type and range of each configuration value (experiments.options), by key:
    #: ``check_config`` runs them before anything else, so a bad ``--set`` fails before any work.
    options: ClassVar[Mapping[str, Check]] = {}

    @abstractmethod
    def default_config(self, *, quick: bool) -> dict[str, Any]:
        """The configuration; ``quick`` reduces its size (never its method) for smoke tests."""

    def check_config(self, dataset: Dataset, config: Mapping[str, Any]) -> None:
        """Raise a :class:`SensorimotorError` if ``config`` cannot run on ``dataset``.

        This checks the values against :attr:`options`; an experiment that checks more calls it first.
        """
        check_options(config, self.options)

    @abstractmethod
    def units(self, dataset: Dataset, config: Mapping[str, Any]) -> list[Unit]:
        """The units of work, in a fixed order."""

    @abstractmethod
    def run_unit(self, dataset: Dataset, config: Mapping[str, Any], unit: Unit, seed: int) -> UnitOutput:
        """Do one unit's work. Must depend only on its arguments."""

    @abstractmethod
    def summarize(self, dataset: Dataset, config: Mapping[str, Any], outputs: Mapping[str, UnitOutput]) -> Summary:
        """Combine every unit's output (keyed by unit key) into metrics and predictions."""

    def reference(self, config: Mapping[str, Any]) -> dict[str, Any]:
        """The paper's (or a baseline's) reported numbers to show beside ours."""
        return {}

    def deviations(self, config: Mapping[str, Any]) -> list[str]:
        """Departures from the paper that apply to this configuration."""
        return []


EXPERIMENTS: dict[str, type[Experiment]] = {}


def register(cls: type[Experiment]) -> type[Experiment]:
    """Class decorator: add an experiment to :data:`EXPERIMENTS`."""
    if cls.name in EXPERIMENTS and EXPERIMENTS[cls.name] is not cls:
        raise SensorimotorError(f"experiment {cls.name!r} is registered twice")
    EXPERIMENTS[cls.name] = cls
    return cls


def get_experiment(name: str) -> Experiment:
    """A fresh instance of the experiment registered as ``name``."""
    from sensorimotor import experiments  # noqa: F401 - registers the built-in experiments

    try:
        return EXPERIMENTS[name]()
    except KeyError:
        raise InvalidOptionError("experiment", name, sorted(EXPERIMENTS)) from None


def merge_config(base: Mapping[str, Any], overrides: Mapping[str, Any]) -> dict[str, Any]:
    """``base`` updated with ``overrides``; an unknown key is an error listing the known ones."""
    out = dict(base)
    for k, v in overrides.items():
        if k not in base:
            raise InvalidOptionError("option", k, sorted(base))
        out[k] = v
    return out
