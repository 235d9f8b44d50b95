"""The metrics contract of ``recognition`` (:class:`~sensorimotor.experiments.recognition.RecognitionExperiment`).

Accuracies are fractions in [0, 1], each a spread over the protocol's folds. A context is
named ``behaviour/modality`` (``lift/audio``), a fusion group by its behaviour (every
modality of it fused), and a fusion rule as
:data:`~sensorimotor.experiments.recognition.RULES` names it (``stacked``, ``weighted``, ...).
"""

from __future__ import annotations

from typing import TypedDict

from sensorimotor.experiments.metrics.common import SpreadJSON
from sensorimotor.fusion.calibration import ReliabilityRecord


class RuleAccuracy(TypedDict):
    """One fusion rule's accuracy: each behaviour's modalities fused, and every context fused."""

    #: By behaviour.
    by_behavior: dict[str, SpreadJSON]
    all_behaviors: SpreadJSON


class RuleCalibration(TypedDict):
    """How well one fusion rule's all-behaviours posterior is calibrated, over every test item."""

    #: The expected calibration error of the calibrated posterior (NaN, so null, without items).
    ece: float
    mean_confidence: float
    bins: ReliabilityRecord
    #: The same three of the posterior as fused (before its temperature).
    uncalibrated_ece: float
    uncalibrated_mean_confidence: float
    uncalibrated_bins: ReliabilityRecord
    accuracy: float
    #: The folds' temperatures of the rule's all-behaviours group (1 where none was fitted).
    temperature: SpreadJSON


class RecognitionMetrics(TypedDict):
    """What ``recognition`` writes to ``results.json``."""

    #: ``"object"`` or ``"category"``.
    target: str
    chance: float
    n_classes: int
    n_folds: int
    #: By context, its own model's accuracy.
    accuracy_by_context: dict[str, SpreadJSON]
    #: By context, its reliability (inner-CV accuracy, the fusion weight; NaN, so null, without inner folds).
    reliability_by_context: dict[str, SpreadJSON]
    #: By behaviour, the reported rule's (``fusion``) fusion of its modalities.
    accuracy_by_behavior: dict[str, SpreadJSON]
    accuracy_all_behaviors: SpreadJSON
    #: Every fusion rule by name.
    accuracy_by_rule: dict[str, RuleAccuracy]
    #: ``"temperature"`` or ``"none"``.
    calibration: str
    ece_all_behaviors: float
    #: Every fusion rule by name.
    calibration_by_rule: dict[str, RuleCalibration]
    #: The hyperparameters chosen inside the training folds, by context, fold (``"fold0"``) and name
    #: (``C``, or knn's ``k``, an int); empty when none was ``"auto"``.
    selected_params: dict[str, dict[str, dict[str, float]]]


__all__ = ["RecognitionMetrics", "ReliabilityRecord", "RuleAccuracy", "RuleCalibration", "SpreadJSON"]
