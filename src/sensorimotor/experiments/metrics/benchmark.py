"""The metrics contract of ``benchmark`` (:class:`~sensorimotor.experiments.benchmark.BenchmarkExperiment`)."""

from __future__ import annotations

from typing import Literal, NotRequired, TypeAlias, TypedDict

from sensorimotor.experiments.metrics.common import SpreadJSON


class MethodRan(TypedDict):
    """A method that ran on the dataset: its scores over the outer folds and its wall time."""

    status: Literal["ran"]
    summary: str
    #: "features" or "streams" (``BenchmarkMethod.reads``).
    reads: str
    fusion: str
    #: The contexts it read, as "behaviour/modality".
    contexts: list[str]
    folds: list[int]
    accuracy: SpreadJSON
    ece: SpreadJSON
    seconds: float
    seconds_prepare: float
    seconds_per_fold: SpreadJSON
    #: Only for a method that calibrates its fused probabilities (``default``).
    ece_calibrated: NotRequired[SpreadJSON]
    #: With ``ece_calibrated``; null for a fold whose details hold no temperature (NaN).
    temperature: NotRequired[SpreadJSON]
    #: Only for a method that chooses or fixes hyperparameters per context (the classifiers):
    #: context -> parameter -> the value of each fold (C a float, k an int).
    selected: NotRequired[dict[str, dict[str, list[float]]]]
    #: Only where some context lacked a fold or had non-finite features ("behaviour/modality").
    contexts_skipped: NotRequired[list[str]]


class MethodNotRun(TypedDict):
    """A method that cannot run on the dataset, with the reason."""

    status: Literal["inapplicable"]
    summary: str
    reason: str


#: One method's metrics: ``status`` tells which.
MethodMetrics: TypeAlias = MethodRan | MethodNotRun


class BenchmarkMetrics(TypedDict):
    """What ``benchmark`` writes to ``results.json``."""

    #: "object" or "category".
    target: str
    dataset: str
    n_objects: int
    n_classes: int
    chance: float
    n_folds: int
    #: The selected contexts, as "behaviour/modality".
    contexts: list[str]
    hyperparameter_selection: bool
    #: Every requested method by name, in the order requested.
    methods: dict[str, MethodMetrics]


__all__ = ["BenchmarkMetrics", "MethodMetrics", "MethodNotRun", "MethodRan", "SpreadJSON"]
