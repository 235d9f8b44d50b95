"""The metrics contract of ``sinapov2011`` (:class:`~sensorimotor.experiments.sinapov2011.Sinapov2011Experiment`).

Accuracies are fractions in [0, 1]. A condition is a set of modalities fused, named by the
label of its one modality (``audio``, ``proprioception``) or ``"combined"`` (every modality,
only with two or more); a context is ``behaviour/modality``; a behaviour set is its
behaviours joined by ``+``. Table I's ``average`` row, ``accuracy_by_n_objects``,
``accuracy_by_n_objects_mean`` and Fig. 12's ``by_condition`` hold every condition of the run;
a behaviour's row (Table I's, a peer's) lacks a condition whose modalities it has no streams of.
"""

from __future__ import annotations

from typing import NotRequired, TypedDict

from sensorimotor.experiments._sinapov2011_fusion import DisagreementFit, DisagreementPoint
from sensorimotor.experiments.metrics.common import SpreadJSON


class ModalityUnit(TypedDict):
    """One modality unit's SOM quality, sequence length and wall times (s)."""

    quantization_error: float
    topographic_error: float
    gap: float
    seconds_load: float
    seconds_som: float
    seconds_align: float
    #: Alignment cells per second (10^9); null when the alignments took no measurable time.
    gcups: float
    mean_length: float


class ConditionImprovement(TypedDict):
    """Fig. 12 for one condition: accuracy of one execution, and the improvement of two (fractions)."""

    #: Each behaviour's accuracy alone under the pair protocol.
    single: dict[str, float]
    #: Over the behaviours, those without a pair of items left out.
    same: SpreadJSON
    #: Over the pairs of behaviours, those without a pair of items left out.
    different: SpreadJSON
    #: The same behaviour twice, by behaviour (null where it had no pair).
    same_by_behavior: dict[str, float]
    #: Two different behaviours, by pair (``"lift+drop"``; null where it had none).
    different_by_pair: dict[str, float]


class SameVsDifferent(TypedDict):
    """Fig. 12: every key, or none where the pair protocol did not run (fewer than 4 trials per context)."""

    by_condition: NotRequired[dict[str, ConditionImprovement]]
    #: The condition shown first: ``"combined"``, else the first one.
    condition: NotRequired[str]
    #: ``by_condition[condition]``'s ``same`` and ``different``.
    same: NotRequired[SpreadJSON]
    different: NotRequired[SpreadJSON]


class Online(TypedDict):
    """The online recogniser: accuracies after k = 1..n behaviours, averaged over the Table I folds."""

    k: list[int]
    #: The next behaviour chosen by expected entropy reduction.
    active: list[float]
    #: The expectation over every order.
    random: list[float]
    #: The best order on the training folds.
    best_fixed: list[float]
    #: Each fold's best fixed order (behaviour names).
    best_fixed_orders: list[list[str]]
    #: How many test items each behaviour was chosen first for, summed over the folds.
    active_first: dict[str, int]


class Sinapov2011Metrics(TypedDict):
    """What ``sinapov2011`` writes to ``results.json``."""

    n_objects: int
    chance: float
    n_folds: int
    #: Each modality's label (its condition's name).
    modalities: dict[str, str]
    #: Table I: behaviour -> condition -> accuracy over the folds (a spread), and the row
    #: ``"average"``: condition -> mean over the behaviours of their means (a float).
    table1: dict[str, dict[str, SpreadJSON | float]]
    #: Every context's reliability weight over the folds.
    reliability_by_context: dict[str, SpreadJSON]
    #: Fig. 11: over the behaviour sets of each size (``"1"``, ``"2"``, ...).
    accuracy_by_n_behaviors: dict[str, SpreadJSON]
    #: Fig. 11: each behaviour set, every modality fused.
    accuracy_by_behavior_set: dict[str, float]
    #: Fig. 9: condition -> behaviour -> number of objects (``"2"``, ...) -> over the subsets.
    accuracy_by_n_objects: dict[str, dict[str, dict[str, SpreadJSON]]]
    #: Fig. 10: condition -> number of objects -> over the subsets, of the mean over behaviours.
    accuracy_by_n_objects_mean: dict[str, dict[str, SpreadJSON]]
    ri_same_vs_different: SameVsDifferent
    disagreement_points: list[DisagreementPoint]
    disagreement_fit: DisagreementFit
    #: ``disagreement_fit``'s r; null without a fit.
    disagreement_fit_r: float
    active_vs_random_by_k: Online
    #: By modality.
    modality_units: dict[str, ModalityUnit]
    #: Method (``"ours"`` and each peer) -> behaviour -> condition -> accuracy over the folds;
    #: empty without peers.
    peers: dict[str, dict[str, dict[str, SpreadJSON]]]
    #: Only with peers (``--set peers=...``): each method's wall time (s, null from a
    #: checkpoint made before the timings were kept).
    peer_seconds: NotRequired[dict[str, float]]


__all__ = [
    "ConditionImprovement",
    "DisagreementFit",
    "DisagreementPoint",
    "ModalityUnit",
    "Online",
    "SameVsDifferent",
    "Sinapov2011Metrics",
    "SpreadJSON",
]
