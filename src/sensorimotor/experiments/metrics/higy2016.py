"""The metrics contract of ``higy2016`` (:class:`~sensorimotor.experiments.higy2016.Higy2016Experiment`).

Accuracies are fractions in [0, 1], each a spread over the repetitions. A context is named
``modality/feature`` (``ft/snapshot``), a procedure by its behaviour, and ``"all"`` is every
procedure's contexts fused together (only with two or more procedures).
"""

from __future__ import annotations

from typing import TypedDict

from sensorimotor.experiments.metrics.common import ShapeCheck, SpreadJSON


class PairRow(TypedDict):
    """Figs. 4-5: one object pair, its best context accuracy (mean over repetitions) and who reaches it."""

    #: The two objects (always two, a JSON list).
    pair: list[str]
    best_accuracy: float
    best_modalities: list[str]
    #: Every context of the studied procedure by name.
    accuracy_by_modality: dict[str, float]


class PairSummary(TypedDict):
    """Figs. 4-5's three metrics, as the experiment computes them together."""

    pair_table: list[PairRow]
    #: Per context, the share of pairs for which it reaches the best accuracy.
    pair_best_share: dict[str, float]
    pair_best_mean: float


class SessionCurves(TypedDict):
    """Figs. 8-9: accuracy by sessions summed, per curve and k (``"1"``, ``"2"``, ...)."""

    #: Each context of the studied procedure (Fig. 8).
    modality: dict[str, dict[str, SpreadJSON]]
    #: ``procedure_strategy`` over each procedure, and ``"all"`` (Fig. 9).
    procedure: dict[str, dict[str, SpreadJSON]]


class Higy2016Metrics(TypedDict):
    """What ``higy2016`` writes to ``results.json``."""

    n_objects: int
    chance: float
    #: The procedure studied alone (Figs. 3-6, 8).
    procedure: str
    #: Every procedure combined, the studied one first.
    procedures: list[str]
    #: Each procedure's context names, in their order.
    contexts: dict[str, list[str]]
    n_sessions: int
    n_sessions_dropped: int
    n_train: int
    n_test: int
    #: Fig. 3: each context of the studied procedure alone.
    accuracy_by_modality: dict[str, SpreadJSON]
    #: Each context of every procedure alone, by procedure then context.
    accuracy_by_context: dict[str, dict[str, SpreadJSON]]
    best_single: str
    pair_table: list[PairRow]
    pair_best_share: dict[str, float]
    pair_best_mean: float
    #: Fig. 6 for the studied procedure: ``"best-single"`` then every strategy.
    accuracy_by_strategy: dict[str, SpreadJSON]
    #: Fig. 6 by procedure (and ``"all"``) then strategy; procedures without strategies left out.
    accuracy_by_strategy_by_procedure: dict[str, dict[str, SpreadJSON]]
    #: Fig. 7: ``procedure_strategy`` over each procedure's contexts, and ``"all"``.
    accuracy_by_procedure: dict[str, SpreadJSON]
    #: Fig. 7 by procedure then feature (``"snapshot"``, ``"fourier"``, ``"both"``); empty with one feature kind.
    accuracy_by_procedure_feature: dict[str, dict[str, SpreadJSON]]
    accuracy_by_n_sessions: SessionCurves
    #: The first-layer units' wall time (s).
    unit_seconds: SpreadJSON
    shape_checks: list[ShapeCheck]


__all__ = ["Higy2016Metrics", "PairRow", "PairSummary", "SessionCurves", "ShapeCheck", "SpreadJSON"]
