"""Fit detection in insertion (koonce): segments, Isomap, a fit detector and a streaming detector.

Koonce et al. cut each trial's joint torque stream into 10 s segments overlapping by 50 %,
label them fit / no fit (after / before the block entered its hole), describe each by its
7 x 7 torque correlation matrix and embed the Frobenius distances between the matrices with
Isomap (Figs. 6-7). They stop there; this module goes on:

- a supervised **fit detector** on the correlation features (or on an Isomap embedding
  fitted on the training segments only, test segments placed by Isomap's out-of-sample
  map), evaluated with trial-held-out cross-validation (:func:`cross_validate_detector`);
- an unsupervised **clustering** of the segments scored against the labels
  (:func:`cluster_segments`; the paper's first future step);
- a **streaming detector** that slides a window along a live stream and flags the fit
  (:func:`stream_scores`, :func:`detect_alarms`, :func:`evaluate_streaming`): the delay
  between the true entry and the flag, and false alarms per minute of non-fit exploration;
- **generalisation to a new shape**: train on two block shapes, test on the third
  (:func:`held_out_shape`).

Everything takes a seed and gives the same result for the same seed.

The trials and segments are in ``_fit_segments``, Isomap and the detector in ``_fit_detector``,
the streaming detector in ``_fit_streaming``; every name is imported from here.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from sensorimotor.errors import InvalidOptionError
from sensorimotor.features.correlation import frobenius_distances
from sensorimotor.tasks._fit_detector import (
    DETECTOR_FEATURES,
    DETECTOR_MODELS,
    PEER_MODELS,
    RAW_FEATURES,
    BlockScores,
    DetectorResult,
    DetectorResultJSON,
    IsomapFeatures,
    cross_validate_detector,
    detector_scores,
    held_out_shape,
    isomap_embedding,
    make_detector,
    make_peer_detector,
    residual_variance,
    trial_folds,
)
from sensorimotor.tasks._fit_detector import decision_threshold as decision_threshold
from sensorimotor.tasks._fit_segments import (
    FIT,
    LABEL_RULES,
    MIXED,
    NO_FIT,
    RAW_LENGTH,
    SegmentSet,
    Trial,
    build_segments,
    label_segments,
    load_trials,
    make_synthetic_trials,
    resample_segments,
    trial_fold_indices,
)
from sensorimotor.tasks._fit_streaming import (
    StreamingResult,
    StreamingResultJSON,
    detect_alarms,
    evaluate_streaming,
    score_alarms,
    stream_scores,
)

#: Clustering methods (:func:`cluster_segments`).
CLUSTERING_METHODS = ("kmeans-isomap", "agglomerative")


# -- clustering ----------------------------------------------------------------------------------
def cluster_segments(
    segs: SegmentSet,
    *,
    method: str = "kmeans-isomap",
    n_clusters: int = 2,
    seed: int = 0,
    distances: np.ndarray | None = None,
    embedding: np.ndarray | None = None,
) -> dict[str, Any]:
    """Cluster the segments without their labels and score the clusters against them.

    ``kmeans-isomap``: k-means on a 3-D Isomap embedding (``embedding``, else computed);
    ``agglomerative``: average-linkage clustering of the Frobenius distances.

    Returns
    -------
    dict
        ``ari`` (adjusted Rand index), ``nmi``, ``purity`` (share of segments whose cluster's
        majority label is theirs), ``fit_cluster_share`` (share of the fit segments in the
        cluster where fits are densest), ``fit_cluster_precision`` (share of fits in that
        cluster) and ``cluster_sizes``.
    """
    from sklearn.cluster import AgglomerativeClustering, KMeans
    from sklearn.metrics import adjusted_rand_score, normalized_mutual_info_score

    if method not in CLUSTERING_METHODS:
        raise InvalidOptionError("method", method, CLUSTERING_METHODS)
    d = frobenius_distances(segs.matrices) if distances is None else np.asarray(distances)
    if method == "kmeans-isomap":
        emb = isomap_embedding(d, n_components=3)[0] if embedding is None else np.asarray(embedding)[:, :3]
        assign = KMeans(n_clusters=n_clusters, n_init=10, random_state=seed).fit_predict(emb)
    else:
        assign = AgglomerativeClustering(n_clusters=n_clusters, metric="precomputed", linkage="average").fit_predict(d)
    y = segs.labels
    sizes = [int((assign == c).sum()) for c in range(n_clusters)]
    majority = sum(int(np.bincount(y[assign == c], minlength=2).max()) for c in range(n_clusters) if sizes[c])
    fit_share = [float(np.mean(y[assign == c] == FIT)) if sizes[c] else 0.0 for c in range(n_clusters)]
    best = int(np.argmax(fit_share))
    n_fit = max(int((y == FIT).sum()), 1)
    return {
        "method": method,
        "n_clusters": n_clusters,
        "ari": float(adjusted_rand_score(y, assign)),
        "nmi": float(normalized_mutual_info_score(y, assign)),
        "purity": majority / len(y),
        "fit_cluster_share": float(((assign == best) & (y == FIT)).sum() / n_fit),
        "fit_cluster_precision": fit_share[best],
        "cluster_sizes": sizes,
    }



__all__ = [
    "CLUSTERING_METHODS",
    "DETECTOR_FEATURES",
    "DETECTOR_MODELS",
    "FIT",
    "LABEL_RULES",
    "MIXED",
    "NO_FIT",
    "PEER_MODELS",
    "RAW_FEATURES",
    "RAW_LENGTH",
    "BlockScores",
    "DetectorResult",
    "DetectorResultJSON",
    "IsomapFeatures",
    "SegmentSet",
    "StreamingResult",
    "StreamingResultJSON",
    "Trial",
    "build_segments",
    "cluster_segments",
    "cross_validate_detector",
    "detect_alarms",
    "detector_scores",
    "evaluate_streaming",
    "held_out_shape",
    "isomap_embedding",
    "label_segments",
    "load_trials",
    "make_detector",
    "make_peer_detector",
    "make_synthetic_trials",
    "resample_segments",
    "residual_variance",
    "score_alarms",
    "stream_scores",
    "trial_fold_indices",
    "trial_folds",
]
