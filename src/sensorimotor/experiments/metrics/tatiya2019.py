"""The metrics contract of ``tatiya2019`` (:class:`~sensorimotor.experiments.tatiya2019.Tatiya2019Experiment`)."""

from __future__ import annotations

from typing import NotRequired, TypedDict

from sensorimotor.experiments.metrics.common import SpreadJSON


class TransferEntry(TypedDict):
    """One projection (source context -> target context) over the repetitions; accuracies are fractions."""

    #: A context as "behavior-modality", or "concatenated" for the concatenated sources.
    source: str
    target: str
    accuracy_truth: SpreadJSON
    accuracy_projected: SpreadJSON
    #: Truth - projected, per repetition.
    accuracy_delta: SpreadJSON
    #: The projection's training RMSE on its paired features.
    rmse: SpreadJSON


class ConcatenatedRow(TypedDict):
    """One target: the projection from all other behaviours' contexts at once, and the best single source."""

    target: str
    sources: list[str]
    concatenated: TransferEntry
    #: The single source with the smallest mean delta (None: no single source projects to the target).
    best_single: TransferEntry | None
    n_single_sources: int


class PcaPoints(TypedDict):
    """Fig. 5: the source-only categories' real and projected target features in the real ones' 2-D PCA."""

    projection: str
    real: list[list[float]]
    real_labels: list[str]
    projected: list[list[float]]
    projected_labels: list[str]
    explained_variance: list[float]


class Tatiya2019Metrics(TypedDict):
    """What ``tatiya2019`` writes to ``results.json``."""

    #: "projections" or "shared-sweep".
    mode: str
    #: The reported classifier (the first of ``classifiers``).
    classifier: str
    chance: float
    #: Wall time of the transfer units (s).
    unit_seconds: SpreadJSON
    #: Only in mode "projections": every single-source projection (encoder-decoder, reported classifier).
    projections: NotRequired[list[TransferEntry]]
    #: Only in mode "projections": the projections by "method/classifier" ("encoder-decoder@10/svm", ...).
    by_method: NotRequired[dict[str, list[TransferEntry]]]
    #: Only in mode "projections" with concatenated_sources: one row per target.
    concatenated: NotRequired[list[ConcatenatedRow]]
    #: Only in mode "projections" when sweep_projection is among the projections.
    pca: NotRequired[PcaPoints]
    #: Only in mode "shared-sweep": by number of shared categories ("1", "7", ...).
    shared_sweep: NotRequired[dict[str, TransferEntry]]


__all__ = ["ConcatenatedRow", "PcaPoints", "SpreadJSON", "Tatiya2019Metrics", "TransferEntry"]
