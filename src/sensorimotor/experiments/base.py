"""What an experiment is: a configuration, units of work, and a summary of their outputs.

An experiment is generic over datasets: it asks for contexts and labels, never for a
particular file. Its work is split into *units* (a fold of a context, a projection, a
repetition) that run independently, each with its own seed derived from the run's seed
and the unit's key, so results do not depend on the order, the backend or the number of
workers. A unit may *need* other units (a tree fitted on every context's order needs the
units that found those orders): the runner runs it once they are done and hands it their
outputs, so every fit behind a table is a unit, scheduled, checkpointed and resumed like
the others, and :meth:`Experiment.summarize` only aggregates.
"""

from __future__ import annotations

from abc import ABC, abstractmethod
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from typing import Any, ClassVar, Generic, TypeVar, cast, get_args, get_origin, is_typeddict

import numpy as np

from sensorimotor.data.dataset import Dataset
from sensorimotor.errors import SensorimotorError
from sensorimotor.experiments.config import ExperimentConfig
from sensorimotor.experiments.requirements import Problem, Requirement, check_requirements
from sensorimotor.registry import Registry


@dataclass(frozen=True)
class Unit:
    """One independent piece of a sweep.

    Attributes
    ----------
    key : str
        Unique within the run, safe as a file name (``fold2-shake-audio``).
    params : mapping
        JSON-serialisable description of the work.
    needs : tuple of str
        Keys of the units whose outputs this one takes (as ``inputs`` of
        :meth:`Experiment.run_unit`); they run first.
    reads : tuple of str or None
        The arrays of those outputs this one reads (None: all): the others are not sent to
        it, nor held for it.
    """

    key: str
    params: Mapping[str, Any] = field(default_factory=dict)
    needs: tuple[str, ...] = ()
    reads: tuple[str, ...] | None = None


@dataclass(frozen=True)
class UnitOutput:
    """What a unit returns: JSON-able values and named arrays (checkpointed as ``.npz``)."""

    values: Mapping[str, Any] = field(default_factory=dict)
    arrays: Mapping[str, np.ndarray] = field(default_factory=dict)


#: An experiment's metrics contract (a TypedDict: :mod:`sensorimotor.experiments.metrics`).
M = TypeVar("M", bound=Mapping[str, object])


@dataclass(frozen=True)
class Summary(Generic[M]):
    """An experiment's result: metrics for ``results.json`` and per-row predictions.

    ``metrics`` follows the experiment's contract (its ``Metrics`` TypedDict), in JSON form;
    ``predictions`` maps column names to equal-length 1-D arrays (written as Parquet).
    """

    metrics: M
    predictions: Mapping[str, np.ndarray] = field(default_factory=dict)


#: An experiment's configuration class.
C = TypeVar("C", bound=ExperimentConfig)


class Experiment(ABC, Generic[C, M]):
    """Base class of every registered experiment.

    An experiment names its configuration (a frozen
    :class:`~sensorimotor.experiments.config.ExperimentConfig`) and its metrics contract (a
    :class:`~typing.TypedDict`, :mod:`sensorimotor.experiments.metrics`) as its type
    arguments, ``class NameExperiment(Experiment[NameConfig, NameMetrics])``, which set
    :attr:`Config` and :attr:`Metrics`; every method below receives an instance of the
    configuration, checked, and :meth:`summarize` returns metrics of the contract, checked
    by the runner before it writes ``results.json``. Its units, their work and the summary
    are the three methods to write.
    """

    #: Registry name, used on the command line.
    name: ClassVar[str]
    #: One line for ``sensorimotor experiments``.
    summary: ClassVar[str]
    #: The paper the experiment reproduces, if any.
    paper: ClassVar[str] = ""
    #: The configuration's dataclass: its fields, their defaults, help and checks (required:
    #: :func:`register` refuses an experiment without one). Set from the type argument
    #: (``Experiment[NameConfig]``); a class may also assign it, but only that same class. It is
    #: typed as the base class because a ``ClassVar`` cannot hold a type variable:
    #: :meth:`make_config` is what returns ``C``.
    Config: ClassVar[type[ExperimentConfig]]
    #: The metrics contract (a TypedDict), set from the second type argument.
    Metrics: ClassVar[Any]

    def __init_subclass__(cls, **kwargs: Any) -> None:
        super().__init_subclass__(**kwargs)
        arguments = _type_arguments(cls)
        if arguments is None:
            return
        config, metrics = arguments
        declared = cls.__dict__.get("Config")
        if declared is None:
            cls.Config = config
        elif declared is not config:
            raise TypeError(f"{cls.__name__}: Config = {declared!r}, but it is an Experiment[{config.__name__}, ...]")
        cls.Metrics = metrics

    def default_config(self, *, quick: bool) -> dict[str, Any]:
        """The options' defaults; ``quick`` reduces the size (never the method) for smoke tests."""
        return self.Config.defaults(quick=quick)

    def make_config(self, values: Mapping[str, Any], *, quick: bool = False, seed: int = 0) -> C:
        """The checked configuration: defaults updated by ``values`` (``--set``), with ``seed`` and ``quick``.

        An unknown key, a wrong type or a value out of range is a one-line error here, before any work.
        ``values`` may be a stored configuration (carrying ``seed`` and ``quick``).
        """
        # C: __init_subclass__ made Config the type argument.
        return cast(C, self.Config.from_mapping(values, quick=quick, seed=seed))

    @staticmethod
    def config_dict(config: ExperimentConfig) -> dict[str, Any]:
        """A configuration as JSON-able values (what ``run.json`` and ``results.json`` record)."""
        return config.to_dict()

    def requirements(self) -> Sequence[Requirement]:
        """What the experiment needs of a dataset (:mod:`sensorimotor.experiments.requirements`).

        Each requirement reads the dataset's index and the configuration; the runner checks
        them all before any work and names every unmet one in one line, and ``sensorimotor
        data info`` lists them for the default configuration. Declare here every condition
        on the data (names that exist, streams or feature vectors, enough objects, categories
        or trials); keep :meth:`check_config` for what the configuration alone decides.
        """
        return ()

    def data_problems(self, dataset: Dataset, config: C) -> list[Problem]:
        """The unmet :meth:`requirements` of ``config`` on ``dataset``, in declaration order."""
        return check_requirements(self.requirements(), dataset, config)

    def check_config(self, dataset: Dataset, config: C) -> None:
        """Raise a :class:`SensorimotorError` if ``config`` cannot run, whatever the data.

        The values' types and ranges are already checked (:meth:`make_config`); this checks
        what remains of the configuration: options that must agree with each other, an extra
        or a device that must be there. The runner calls it before it checks the
        :meth:`requirements`; ``sensorimotor data info`` does not call it.
        """

    @abstractmethod
    def units(self, dataset: Dataset, config: C) -> list[Unit]:
        """The units of work, in a fixed order; a unit's :attr:`Unit.needs` come before it."""

    @abstractmethod
    def run_unit(
        self, dataset: Dataset, config: C, unit: Unit, seed: int, inputs: Mapping[str, UnitOutput]
    ) -> UnitOutput:
        """Do one unit's work; ``inputs`` holds the outputs of ``unit.needs``. Must depend only on its arguments."""

    @abstractmethod
    def summarize(self, dataset: Dataset, config: C, outputs: Mapping[str, UnitOutput]) -> Summary[M]:
        """Combine every unit's output (keyed by unit key) into metrics and predictions; no fitting here.

        The metrics follow :attr:`Metrics` in JSON form (a spread as ``Spread.to_json()``).
        """

    def reference(self, config: C) -> dict[str, Any]:
        """The paper's (or a baseline's) reported numbers to show beside ours."""
        return {}

    def deviations(self, config: C) -> list[str]:
        """Departures from the paper that apply to this configuration."""
        return []


def _type_arguments(cls: type) -> tuple[type[ExperimentConfig], Any] | None:
    """The configuration class and metrics contract ``cls`` names as ``Experiment[C, M]`` among its own bases.

    ``None`` when it names none (a subclass of an experiment inherits them).
    """
    for base in getattr(cls, "__orig_bases__", ()):
        if get_origin(base) is Experiment:
            config, metrics = get_args(base)
            if not (isinstance(config, type) and issubclass(config, ExperimentConfig)):
                raise TypeError(f"{cls.__name__}: Experiment[{config!r}, ...] names no ExperimentConfig subclass")
            if not is_typeddict(metrics):
                raise TypeError(f"{cls.__name__}: Experiment[..., {metrics!r}] names no TypedDict of metrics")
            return config, metrics
    return None


#: An experiment class.
E = TypeVar("E", bound=type[Experiment[Any, Any]])

EXPERIMENTS: Registry[type[Experiment[Any, Any]]] = Registry("experiment", "experiment")


def register(cls: E) -> E:
    """Class decorator: add an experiment to :data:`EXPERIMENTS`.

    Raises
    ------
    SensorimotorError
        If the name is taken by another class, or the class declares no ``Config`` (a
        subclass of :class:`~sensorimotor.experiments.config.ExperimentConfig`) or no
        ``Metrics`` (a TypedDict).
    """
    config = getattr(cls, "Config", None)
    if not (isinstance(config, type) and issubclass(config, ExperimentConfig)):
        raise SensorimotorError(f"experiment {cls.name!r} declares no Config (an ExperimentConfig dataclass)")
    metrics = getattr(cls, "Metrics", None)
    if not is_typeddict(metrics):
        raise SensorimotorError(f"experiment {cls.name!r} declares no Metrics (a TypedDict of its metrics)")
    EXPERIMENTS.add(cls.name, cls, again_ok=True)
    return cls


def get_experiment(name: str) -> Experiment[Any, Any]:
    """A fresh instance of the experiment registered as ``name``."""
    from sensorimotor import experiments  # noqa: F401 - registers the built-in experiments

    return EXPERIMENTS.lookup(name)()
