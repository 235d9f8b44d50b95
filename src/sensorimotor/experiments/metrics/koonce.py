"""The metrics contract of ``koonce`` (:class:`~sensorimotor.experiments.koonce.KoonceExperiment`)."""

from __future__ import annotations

from typing import NotRequired, TypedDict

from sensorimotor.experiments.metrics.common import ShapeCheck
from sensorimotor.tasks.fit_detection import BlockScores, DetectorResultJSON, StreamingResultJSON


class PairCounts(TypedDict):
    """Trials and entries of one (block, hole) pair."""

    block: str
    hole: str
    trials: int
    entries: int


class EntryTimes(TypedDict):
    """When the block entered the hole, over the trials with an entry (s)."""

    median: float
    min: float
    max: float


class TrialSeconds(TypedDict):
    """The trials' durations (s)."""

    mean: float
    total: float


class Separation(TypedDict):
    """How well the 3-D embedding separates fit from no-fit segments."""

    silhouette: float
    centroid_distance: float
    fit_knn_purity: float
    fit_share: float
    axis_auc: list[float]


class FitNoFit(TypedDict):
    """A value for the fit segments and one for the others."""

    fit: float
    no_fit: float


class MeanMatrices(TypedDict):
    """The mean correlation matrix of the fit segments and of the others."""

    fit: list[list[float]]
    no_fit: list[list[float]]


class Clustering(TypedDict):
    """One unsupervised clustering of the segments against the fit labels."""

    method: str
    n_clusters: int
    cluster_sizes: list[int]
    ari: float
    nmi: float
    purity: float
    fit_cluster_precision: float
    fit_cluster_share: float


class StreamTrace(TypedDict):
    """One streamed trial's scores over time, for the report's figure."""

    trial: str
    entry_time: float | None
    times: list[float]
    scores: list[float]


class DetectorSeconds(TypedDict):
    """A detector's wall time: the folds' fits and scores, and the whole unit."""

    cv_seconds: float
    unit_seconds: float


class KoonceMetrics(TypedDict):
    """What ``koonce`` writes to ``results.json``."""

    n_trials: int
    n_trials_with_entry: int
    entries_by_pair: dict[str, PairCounts]
    mismatched_entries: int
    entry_time_s: EntryTimes
    trial_seconds: TrialSeconds
    n_segments: int
    n_fit: int
    n_no_fit: int
    n_mixed_dropped: int
    #: Residual variance by embedding dimension ("1", "2", ...).
    residual_variance: dict[str, float]
    embedding_separation: Separation
    mean_correlation: FitNoFit
    mean_matrices: MeanMatrices
    #: Every detector by "features/model".
    detector: dict[str, DetectorResultJSON]
    detector_headline: str
    detector_auc: float
    detector_accuracy: float
    detector_balanced_accuracy: float
    detector_by_block: dict[str, BlockScores]
    clustering: list[Clustering]
    #: The streaming detector by window (s, as "10") and threshold.
    streaming: dict[str, list[StreamingResultJSON]]
    streaming_delay_s: float
    streaming_detection_rate: float
    false_alarms_per_min: float
    #: The detector trained without one block shape, scored on it.
    held_out_shape: dict[str, BlockScores]
    held_out_shape_auc: dict[str, float]
    unit_seconds: dict[str, float]
    shape_checks: list[ShapeCheck]
    stream_traces: list[StreamTrace]
    #: Only with peers (``--set peers=...``).
    detector_seconds: NotRequired[dict[str, DetectorSeconds]]
    peers: NotRequired[dict[str, DetectorResultJSON]]


__all__ = [
    "BlockScores",
    "Clustering",
    "DetectorResultJSON",
    "DetectorSeconds",
    "EntryTimes",
    "FitNoFit",
    "KoonceMetrics",
    "MeanMatrices",
    "PairCounts",
    "Separation",
    "StreamTrace",
    "StreamingResultJSON",
    "TrialSeconds",
]
