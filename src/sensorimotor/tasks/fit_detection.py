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
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from dataclasses import asdict, dataclass, field
from typing import Any

import numpy as np

from sensorimotor.data.dataset import Dataset
from sensorimotor.errors import InvalidOptionError, SensorimotorError
from sensorimotor.features.correlation import (
    frobenius_distances,
    stream_correlations,
    upper_triangle,
)
from sensorimotor.features.distances import squared_distances

#: Label of a segment wholly after the entry, wholly before it (or of a trial without one),
#: and of a segment that contains the entry.
FIT, NO_FIT, MIXED = 1, 0, -1
#: How a segment that contains the entry is labelled: left out, or by the larger part.
LABEL_RULES = ("exclude", "majority")
#: Detector models (:func:`make_detector`).
DETECTOR_MODELS = ("logistic", "svm", "knn")
#: What a detector sees: the 21 correlations, or the segment's place in an Isomap embedding.
DETECTOR_FEATURES = ("correlation", "isomap")
#: Clustering methods (:func:`cluster_segments`).
CLUSTERING_METHODS = ("kmeans-isomap", "agglomerative")
#: Today's time-series classifiers beside the paper's features (:func:`make_peer_detector`): they
#: see each segment's raw joint torques (``features="raw"``), not its correlation matrix.
PEER_MODELS = ("minirocket", "cnn1d")
#: What the peers see: the segment's torques resampled to a fixed length.
RAW_FEATURES = "raw"
#: Samples each segment's torques are resampled to for the peers: a 10 s segment at 500 Hz
#: (the shape-sorter preset) is 5000 samples, too long for a CNN to train in minutes on 2 cores;
#: 256 bins of ~39 ms keep the contact transients' envelope (25.6 Hz).
RAW_LENGTH = 256


@dataclass(frozen=True)
class Trial:
    """One trial's stream and its facts.

    Attributes
    ----------
    id : str
        Interaction id.
    object : str
        The (block, hole) pair's name.
    block, hole : str
        Shapes.
    stream : ndarray of shape (n_timepoints, n_channels)
        Joint torques.
    rate : float
        Hz.
    entry_time : float or None
        When the block entered its hole, s from the stream's start (None: never).
    """

    id: str
    object: str
    block: str
    hole: str
    stream: np.ndarray
    rate: float
    entry_time: float | None

    @property
    def duration(self) -> float:
        return self.stream.shape[0] / self.rate


def load_trials(dataset: Dataset, *, behavior: str = "explore", modality: str = "torque") -> list[Trial]:
    """The trials of a shape-sorter dataset (or any with ``entry_time`` metadata).

    The block and hole come from the object's ``block``/``hole`` properties (else its
    category and name); the entry time from the interaction's ``entry_time`` metadata.

    Raises
    ------
    SensorimotorError
        If an interaction has no ``entry_time`` metadata (None is allowed: no entry).
    """
    data = dataset.context(behavior, modality, kind="streams")
    rate = float(dataset.modality_specs[modality].rate or 0.0)
    if rate <= 0:
        raise SensorimotorError(f"modality {modality!r} has no sample rate in dataset {dataset.info.name!r}")
    by_id = {r.id: r for r in dataset.records}
    out = []
    assert data.streams is not None
    for iid, obj, stream in zip(data.ids.tolist(), data.objects.tolist(), data.streams, strict=True):
        meta = by_id[iid].metadata
        if "entry_time" not in meta:
            raise SensorimotorError(
                f"interaction {iid!r}: expected metadata 'entry_time' (seconds, or null when the block never entered)"
            )
        entry = meta["entry_time"]
        props = dataset.objects[obj].properties
        block = str(props.get("block", dataset.objects[obj].category))
        hole = str(props.get("hole", obj))
        entry_time = None if entry is None else float(entry)
        out.append(Trial(iid, obj, block, hole, np.asarray(stream, dtype=np.float64), rate, entry_time))
    return out


def label_segments(bounds: np.ndarray, *, rate: float, entry_time: float | None, rule: str = "exclude") -> np.ndarray:
    """Fit / no-fit labels of a trial's segments.

    Parameters
    ----------
    bounds : ndarray of int, shape (n_segments, 2)
        ``[start, stop)`` samples (:func:`~sensorimotor.features.correlation.segment_bounds`).
    rate : float
        Hz.
    entry_time : float or None
        Seconds; None labels everything :data:`NO_FIT`.
    rule : {"exclude", "majority"}
        A segment containing the entry is :data:`MIXED` (``exclude``) or takes the label
        of its larger part (``majority``; a tie is fit).

    Returns
    -------
    ndarray of int, shape (n_segments,)
    """
    if rule not in LABEL_RULES:
        raise InvalidOptionError("label_rule", rule, LABEL_RULES)
    b = np.asarray(bounds, dtype=np.float64) / float(rate)
    labels = np.full(b.shape[0], NO_FIT, dtype=np.int64)
    if entry_time is None:
        return labels
    e = float(entry_time)
    start, stop = b[:, 0], b[:, 1]
    labels[start >= e] = FIT
    mixed = (start < e) & (stop > e)
    if rule == "exclude":
        labels[mixed] = MIXED
    else:
        labels[mixed & (stop - e >= e - start)] = FIT
    return labels


@dataclass(frozen=True)
class SegmentSet:
    """Every labelled segment of a set of trials.

    Attributes
    ----------
    matrices : ndarray of shape (n, c, c)
        Correlation matrices.
    labels : ndarray of int, shape (n,)
        :data:`FIT` or :data:`NO_FIT`.
    trial : ndarray of int, shape (n,)
        Index of each segment's trial (the CV groups).
    trial_ids, blocks, holes : ndarray of str, shape (n,)
    starts : ndarray of shape (n,)
        Segment start, s from the trial's start.
    n_mixed : int
        Segments containing an entry that were left out (``rule="exclude"``).
    windows : ndarray of shape (n, c, raw_length), or None
        Each segment's torques resampled to a fixed length (:func:`build_segments`'s
        ``raw_length``; None when not asked for): what the peers see.
    """

    matrices: np.ndarray
    labels: np.ndarray
    trial: np.ndarray
    trial_ids: np.ndarray
    blocks: np.ndarray
    holes: np.ndarray
    starts: np.ndarray
    n_mixed: int = 0
    windows: np.ndarray | None = None

    def __len__(self) -> int:
        return int(self.labels.shape[0])

    @property
    def features(self) -> np.ndarray:
        """Upper-triangle correlations, shape (n, c (c - 1) / 2)."""
        return upper_triangle(self.matrices)

    def subset(self, mask: np.ndarray) -> SegmentSet:
        m = np.asarray(mask)
        return SegmentSet(
            self.matrices[m],
            self.labels[m],
            self.trial[m],
            self.trial_ids[m],
            self.blocks[m],
            self.holes[m],
            self.starts[m],
            0,
            None if self.windows is None else self.windows[m],
        )


def resample_segments(stream: np.ndarray, bounds: np.ndarray, length: int = RAW_LENGTH) -> np.ndarray:
    """Each segment of a stream resampled to ``length`` samples.

    A segment at least ``length`` samples long is cut into ``length`` bins of (nearly) equal
    width and each bin's mean kept: point-sampling 5000 samples down to 256 would alias the
    sensor noise and keep or drop an isolated spike by chance. A shorter segment is
    interpolated linearly (:func:`~sensorimotor.models.timeseries.to_fixed_length`).

    Parameters
    ----------
    stream : ndarray of shape (n_timepoints, n_channels)
    bounds : ndarray of int, shape (n_segments, 2)
        ``[start, stop)`` samples, all segments of one length
        (:func:`~sensorimotor.features.correlation.segment_bounds`).
    length : int
        Samples per resampled segment, at least 2.

    Returns
    -------
    ndarray of shape (n_segments, n_channels, length)
    """
    x = np.asarray(stream, dtype=np.float64)
    b = np.asarray(bounds, dtype=np.int64).reshape(-1, 2)
    if int(length) < 2:
        raise SensorimotorError(f"length must be at least 2 samples, got {length}")
    if b.shape[0] == 0:
        return np.empty((0, x.shape[1], int(length)))
    n = int(b[0, 1] - b[0, 0])
    if n < int(length):
        from sensorimotor.models.timeseries import to_fixed_length

        return to_fixed_length([x[s:e] for s, e in b.tolist()], int(length))
    # Bin sums as differences of one running sum: every segment of the trial from one pass.
    csum = np.concatenate([np.zeros((1, x.shape[1])), np.cumsum(x, axis=0)])
    edges = np.round(np.linspace(0, n, int(length) + 1)).astype(np.int64)
    idx = b[:, :1] + edges[None, :]
    means = (csum[idx[:, 1:]] - csum[idx[:, :-1]]) / np.diff(edges)[None, :, None]
    return np.ascontiguousarray(np.swapaxes(means, 1, 2))


def build_segments(
    trials: Sequence[Trial],
    *,
    length: float = 10.0,
    overlap: float = 0.5,
    rule: str = "exclude",
    raw_length: int | None = None,
) -> SegmentSet:
    """Cut every trial into segments, compute their correlation matrices and label them.

    Parameters
    ----------
    trials : sequence of Trial
    length, overlap : float
        Segment length (s) and overlap fraction.
    rule : {"exclude", "majority"}
        See :func:`label_segments`.
    raw_length : int, optional
        Also keep each segment's torques resampled to this many samples
        (:func:`resample_segments`; ``SegmentSet.windows``), for the peers.

    Returns
    -------
    SegmentSet
    """
    mats, labels, tidx, starts, windows = [], [], [], [], []
    n_mixed = 0
    for i, t in enumerate(trials):
        bounds, m = stream_correlations(t.stream, rate=t.rate, length=length, overlap=overlap)
        lab = label_segments(bounds, rate=t.rate, entry_time=t.entry_time, rule=rule)
        keep = lab != MIXED
        n_mixed += int((~keep).sum())
        mats.append(m[keep])
        labels.append(lab[keep])
        tidx.append(np.full(int(keep.sum()), i, dtype=np.int64))
        starts.append(bounds[keep, 0] / t.rate)
        if raw_length is not None:
            windows.append(resample_segments(t.stream, bounds[keep], raw_length))
    if not trials or not sum(len(x) for x in labels):
        raise SensorimotorError(f"no segment of {length} s in {len(trials)} trial(s)")
    trial = np.concatenate(tidx)
    c = trials[0].stream.shape[1]
    return SegmentSet(
        matrices=np.concatenate(mats).reshape(-1, c, c),
        labels=np.concatenate(labels),
        trial=trial,
        trial_ids=np.array([trials[i].id for i in trial], dtype=object),
        blocks=np.array([trials[i].block for i in trial], dtype=object),
        holes=np.array([trials[i].hole for i in trial], dtype=object),
        starts=np.concatenate(starts),
        n_mixed=n_mixed,
        windows=np.concatenate(windows) if windows else None,
    )


# -- Isomap ---------------------------------------------------------------------------------
def isomap_embedding(
    distances: np.ndarray, *, n_components: int = 10, n_neighbors: int = 10
) -> tuple[np.ndarray, np.ndarray]:
    """Isomap of a precomputed distance matrix.

    Parameters
    ----------
    distances : ndarray of shape (n, n)
        Symmetric, zero diagonal (:func:`~sensorimotor.features.correlation.frobenius_distances`).
    n_components : int
        Largest embedding dimension; the first ``d`` coordinates are the ``d``-dimensional
        embedding (Isomap's coordinates are the leading eigenvectors, so they nest).
    n_neighbors : int
        Neighbours of the graph whose shortest paths are the geodesic distances.

    Returns
    -------
    embedding : ndarray of shape (n, n_components)
    geodesic : ndarray of shape (n, n)
    """
    from sklearn.manifold import Isomap

    d = np.asarray(distances, dtype=np.float64)
    if d.ndim != 2 or d.shape[0] != d.shape[1]:
        raise SensorimotorError(f"expected a square distance matrix, got shape {d.shape}")
    if not 1 <= n_components < d.shape[0] or not 1 <= n_neighbors < d.shape[0]:
        raise SensorimotorError(
            f"n_components={n_components} and n_neighbors={n_neighbors} must be between 1 and {d.shape[0] - 1}"
        )
    iso = Isomap(n_neighbors=n_neighbors, n_components=n_components, metric="precomputed", eigen_solver="dense")
    emb = iso.fit_transform(d)
    return _oriented(emb), np.asarray(iso.dist_matrix_)


def _oriented(embedding: np.ndarray) -> np.ndarray:
    """Each coordinate's sign fixed (largest absolute value positive): eigenvectors' signs are arbitrary."""
    e = np.array(embedding, dtype=np.float64)
    idx = np.argmax(np.abs(e), axis=0)
    signs = np.sign(e[idx, np.arange(e.shape[1])])
    signs[signs == 0] = 1.0
    return e * signs


def residual_variance(geodesic: np.ndarray, embedding: np.ndarray, dims: Sequence[int]) -> dict[int, float]:
    """Isomap's residual variance ``R_d = 1 - r^2`` for each embedding dimension ``d``.

    ``r`` is the Pearson correlation between all entries of the geodesic distance matrix
    and of the Euclidean distance matrix of the first ``d`` coordinates (Tenenbaum et al. 2000).

    Returns
    -------
    dict of int to float
    """
    g = np.asarray(geodesic, dtype=np.float64).ravel()
    emb = np.asarray(embedding, dtype=np.float64)
    out = {}
    for d in dims:
        if not 1 <= int(d) <= emb.shape[1]:
            raise SensorimotorError(f"dimension {d} outside 1..{emb.shape[1]}")
        x = emb[:, : int(d)]
        e = np.sqrt(squared_distances(x)).ravel()
        r = np.corrcoef(g, e)[0, 1]
        out[int(d)] = float(1.0 - r * r)
    return out


# -- the detector ---------------------------------------------------------------------------------
def make_detector(model: str, *, seed: int = 0) -> Any:
    """An unfitted scikit-learn classifier of segments' features.

    ``logistic``: standardised features, L2 logistic regression; ``svm``: standardised
    features, RBF SVM (``decision_function`` scores); ``knn``: 7 nearest neighbours
    (Euclidean: on the 21 correlations it orders neighbours as the Frobenius distance does).
    """
    from sklearn.linear_model import LogisticRegression
    from sklearn.neighbors import KNeighborsClassifier
    from sklearn.pipeline import make_pipeline
    from sklearn.preprocessing import StandardScaler
    from sklearn.svm import SVC

    if model == "logistic":
        return make_pipeline(StandardScaler(), LogisticRegression(C=1.0, max_iter=2000))
    if model == "svm":
        return make_pipeline(StandardScaler(), SVC(C=1.0, gamma="scale", random_state=seed))
    if model == "knn":
        return KNeighborsClassifier(n_neighbors=7)
    raise InvalidOptionError("model", model, DETECTOR_MODELS)


def make_peer_detector(model: str, *, seed: int = 0, num_kernels: int = 10_000, epochs: int = 60) -> Any:
    """An unfitted peer: a time-series classifier of segments' raw torques.

    It takes X of shape (n, n_channels, n_timepoints) (``SegmentSet.windows``) and scores by
    ``predict_proba`` (P(fit), threshold 0.5 as for the logistic detector).

    Parameters
    ----------
    model : {"minirocket", "cnn1d"}
        ``minirocket``: the MiniRocket transform, standardised, and a ridge classifier
        (:class:`~sensorimotor.models.timeseries.MiniRocketClassifier`); ``cnn1d``: a small
        1-D CNN (:class:`~sensorimotor.models.timeseries.CNN1DClassifier`; the ``torch`` extra).
    seed : int
        The model's random state.
    num_kernels : int
        MiniRocket's kernels (features).
    epochs : int
        The CNN's training epochs.
    """
    if model == "minirocket":
        from sensorimotor.models.timeseries import MiniRocketClassifier

        return MiniRocketClassifier(num_kernels=int(num_kernels), random_state=seed)
    if model == "cnn1d":
        from sensorimotor.models.timeseries import CNN1DClassifier

        return CNN1DClassifier(epochs=int(epochs), random_state=seed)
    raise InvalidOptionError("model", model, PEER_MODELS)


def detector_scores(model: Any, X: np.ndarray) -> np.ndarray:
    """Fit scores (higher: more likely a fit) of a fitted detector: P(fit) or the decision value."""
    if hasattr(model, "predict_proba") and not _is_svm(model):
        proba = model.predict_proba(X)
        classes = list(model.classes_)
        return proba[:, classes.index(FIT)] if FIT in classes else np.zeros(X.shape[0])
    return np.asarray(model.decision_function(X), dtype=np.float64)


def _is_svm(model: Any) -> bool:
    from sklearn.svm import SVC

    last = model.steps[-1][1] if hasattr(model, "steps") else model
    return isinstance(last, SVC)


def decision_threshold(model: Any) -> float:
    """Score above which a detector says fit: 0.5 for probabilities, 0 for an SVM's decision value."""
    return 0.0 if _is_svm(model) else 0.5


class IsomapFeatures:
    """Out-of-sample Isomap coordinates of segments from their correlation matrices.

    ``fit`` embeds the training segments' Frobenius distances; ``transform`` places new
    segments by their distances to the training ones (Isomap's out-of-sample map), so a
    test segment never shapes the embedding it is placed in.
    """

    def __init__(self, n_components: int = 3, n_neighbors: int = 10) -> None:
        self.n_components = n_components
        self.n_neighbors = n_neighbors

    def fit(self, matrices: np.ndarray) -> IsomapFeatures:
        from sklearn.manifold import Isomap

        self.train_ = np.asarray(matrices, dtype=np.float64)
        self.isomap_ = Isomap(
            n_neighbors=self.n_neighbors, n_components=self.n_components, metric="precomputed", eigen_solver="dense"
        ).fit(frobenius_distances(self.train_))
        return self

    def transform(self, matrices: np.ndarray) -> np.ndarray:
        return np.asarray(self.isomap_.transform(frobenius_distances(np.asarray(matrices), self.train_)))


def _fold_features(
    segs: SegmentSet, train: np.ndarray, test: np.ndarray, features: str, *, n_components: int, n_neighbors: int
) -> tuple[np.ndarray, np.ndarray]:
    if features == "correlation":
        X = segs.features
        return X[train], X[test]
    if features == "isomap":
        iso = IsomapFeatures(n_components, n_neighbors).fit(segs.matrices[train])
        return iso.transform(segs.matrices[train]), iso.transform(segs.matrices[test])
    if features == RAW_FEATURES and segs.windows is not None:
        return segs.windows[train], segs.windows[test]
    raise InvalidOptionError("features", features, DETECTOR_FEATURES)


def _check_detector(segs: SegmentSet, model: str, features: str) -> None:
    """A detector's model and features agree: the peers see the raw torques, the others the correlations."""
    if features == RAW_FEATURES:
        if model not in PEER_MODELS:
            raise InvalidOptionError("model", model, PEER_MODELS)
        if segs.windows is None:
            raise SensorimotorError(
                "features='raw' needs the segments' resampled torques: build_segments(..., raw_length=N)"
            )
    elif features not in DETECTOR_FEATURES:
        raise InvalidOptionError("features", features, (*DETECTOR_FEATURES, RAW_FEATURES))
    elif model not in DETECTOR_MODELS:
        raise InvalidOptionError("model", model, DETECTOR_MODELS)


def trial_folds(segs: SegmentSet, n_folds: int, *, seed: int) -> np.ndarray:
    """Fold of every segment: whole trials per fold, fits spread over the folds (stratified by trial).

    Returns
    -------
    ndarray of int, shape (n_segments,)
    """
    from sklearn.model_selection import StratifiedGroupKFold

    n_trials = len(np.unique(segs.trial))
    if n_folds < 2 or n_folds > n_trials:
        raise SensorimotorError(f"n_folds={n_folds}: expected between 2 and the {n_trials} trials")
    fold = np.empty(len(segs), dtype=np.int64)
    cv = StratifiedGroupKFold(n_splits=n_folds, shuffle=True, random_state=seed)
    for k, (_, test) in enumerate(cv.split(segs.features, segs.labels, groups=segs.trial)):
        fold[test] = k
    return fold


@dataclass(frozen=True)
class DetectorResult:
    """Trial-held-out CV of a fit detector.

    Attributes
    ----------
    model, features : str
    auc : float
        ROC AUC of the pooled out-of-fold scores.
    accuracy, balanced_accuracy : float
        At the model's threshold (:func:`decision_threshold`).
    fold_auc : tuple of float
        Per fold (NaN for a fold without both labels).
    by_block : dict
        Block shape -> {"auc", "accuracy", "n_fit", "n_no_fit"} over that block's segments.
    n_fit, n_no_fit : int
    """

    model: str
    features: str
    auc: float
    accuracy: float
    balanced_accuracy: float
    fold_auc: tuple[float, ...]
    by_block: dict[str, dict[str, float]] = field(default_factory=dict)
    n_fit: int = 0
    n_no_fit: int = 0

    def to_json(self) -> dict[str, Any]:
        return asdict(self)

    @classmethod
    def from_json(cls, obj: Mapping[str, Any]) -> DetectorResult:
        d = dict(obj)
        d["fold_auc"] = tuple(float(v) for v in d["fold_auc"])
        return cls(**d)


def _auc(y: np.ndarray, s: np.ndarray) -> float:
    from sklearn.metrics import roc_auc_score

    return float(roc_auc_score(y, s)) if len(np.unique(y)) == 2 else math.nan


def _scores_summary(y: np.ndarray, s: np.ndarray, threshold: float) -> dict[str, float]:
    pred = (s > threshold).astype(np.int64)
    out = {"auc": _auc(y, s), "accuracy": float(np.mean(pred == y)), "n_fit": int((y == FIT).sum())}
    out["n_no_fit"] = int((y == NO_FIT).sum())
    recalls = [float(np.mean(pred[y == c] == c)) for c in (FIT, NO_FIT) if np.any(y == c)]
    out["balanced_accuracy"] = float(np.mean(recalls)) if recalls else math.nan
    return out


def cross_validate_detector(
    segs: SegmentSet,
    *,
    model: str = "logistic",
    features: str = "correlation",
    n_folds: int = 5,
    seed: int = 0,
    n_components: int = 3,
    n_neighbors: int = 10,
    peer_options: Mapping[str, int] | None = None,
) -> tuple[DetectorResult, np.ndarray]:
    """Trial-held-out cross-validation of a fit detector.

    Parameters
    ----------
    segs : SegmentSet
    model : {"logistic", "svm", "knn", "minirocket", "cnn1d"}
        The last two (:data:`PEER_MODELS`) only with ``features="raw"``.
    features : {"correlation", "isomap", "raw"}
        With ``isomap``, each fold embeds its training segments (``n_components``
        dimensions, ``n_neighbors``) and places the test segments out of sample; ``raw``:
        the segments' resampled torques (``segs.windows``), for a peer.
    n_folds : int
    seed : int
        Seeds the folds and the model. The folds depend on the segments' labels and trials
        only, so every detector of the same segments and seed has the same folds.
    peer_options : mapping, optional
        A peer's ``num_kernels`` and ``epochs`` (:func:`make_peer_detector`).

    Returns
    -------
    result : DetectorResult
    scores : ndarray of shape (n_segments,)
        Out-of-fold fit scores.
    """
    _check_detector(segs, model, features)
    fold = trial_folds(segs, n_folds, seed=seed)
    scores = np.empty(len(segs))
    y = segs.labels
    threshold = 0.5
    fold_auc = []
    for k in range(n_folds):
        train, test = np.flatnonzero(fold != k), np.flatnonzero(fold == k)
        Xtr, Xte = _fold_features(segs, train, test, features, n_components=n_components, n_neighbors=n_neighbors)
        if features == RAW_FEATURES:
            clf = make_peer_detector(model, seed=seed, **dict(peer_options or {})).fit(Xtr, y[train])
        else:
            clf = make_detector(model, seed=seed).fit(Xtr, y[train])
        threshold = decision_threshold(clf)
        scores[test] = detector_scores(clf, Xte)
        fold_auc.append(_auc(y[test], scores[test]))
    pooled = _scores_summary(y, scores, threshold)
    by_block = {}
    for b in sorted(set(segs.blocks.tolist())):
        m = segs.blocks == b
        by_block[str(b)] = _scores_summary(y[m], scores[m], threshold)
    result = DetectorResult(
        model=model,
        features=features,
        auc=pooled["auc"],
        accuracy=pooled["accuracy"],
        balanced_accuracy=pooled["balanced_accuracy"],
        fold_auc=tuple(fold_auc),
        by_block=by_block,
        # Counts (Python ints from _scores_summary; its dict[str, float] type only widens them): int() is a no-op.
        n_fit=int(pooled["n_fit"]),
        n_no_fit=int(pooled["n_no_fit"]),
    )
    return result, scores


def held_out_shape(segs: SegmentSet, *, model: str = "logistic", seed: int = 0) -> dict[str, dict[str, float]]:
    """Train on the segments of every block shape but one, test on that one's; for each shape.

    Returns
    -------
    dict
        Held-out block shape -> {"auc", "accuracy", "balanced_accuracy", "n_fit", "n_no_fit"}.
    """
    X, y = segs.features, segs.labels
    out = {}
    for b in sorted(set(segs.blocks.tolist())):
        test = segs.blocks == b
        if len(np.unique(y[~test])) < 2:
            raise SensorimotorError(f"the shapes other than {b!r} have no fit segment to train on")
        clf = make_detector(model, seed=seed).fit(X[~test], y[~test])
        out[str(b)] = _scores_summary(y[test], detector_scores(clf, X[test]), decision_threshold(clf))
    return out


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


# -- streaming -----------------------------------------------------------------------------------
def stream_scores(
    stream: np.ndarray, model: Any, *, rate: float, window: float = 10.0, hop: float = 0.5
) -> tuple[np.ndarray, np.ndarray]:
    """Fit scores of a sliding window along a stream, as a live detector computes them.

    Parameters
    ----------
    stream : ndarray of shape (n_timepoints, n_channels)
    model : fitted detector on the correlation features of ``window``-second segments
    rate : float
        Hz.
    window, hop : float
        Window length and step, s.

    Returns
    -------
    times : ndarray of shape (n_windows,)
        When each score is available: its window's end, s from the stream's start.
    scores : ndarray of shape (n_windows,)
    """
    overlap = 1.0 - hop / window
    if not 0.0 <= overlap < 1.0:
        raise SensorimotorError(f"hop={hop} must be in (0, window={window}]")
    bounds, mats = stream_correlations(stream, rate=rate, length=window, overlap=overlap)
    if bounds.shape[0] == 0:
        return np.empty(0), np.empty(0)
    return bounds[:, 1] / rate, detector_scores(model, upper_triangle(mats))


def detect_alarms(times: np.ndarray, scores: np.ndarray, *, threshold: float, consecutive: int = 3) -> np.ndarray:
    """Times the detector raises an alarm: ``consecutive`` scores in a row above ``threshold``.

    An alarm is raised at the last of those scores; the next alarm needs the score to fall
    to the threshold or below first (one alarm per excursion).

    Returns
    -------
    ndarray of shape (n_alarms,)
    """
    if consecutive < 1:
        raise SensorimotorError(f"consecutive must be >= 1, got {consecutive}")
    above = np.asarray(scores) > threshold
    out = []
    run = 0
    for t, a in zip(np.asarray(times).tolist(), above.tolist(), strict=True):
        run = run + 1 if a else 0
        if run == consecutive:
            out.append(t)
    return np.asarray(out, dtype=np.float64)


@dataclass(frozen=True)
class StreamingResult:
    """The streaming detector over held-out trials.

    Attributes
    ----------
    window, hop : float
        s.
    threshold : float
    consecutive : int
    delays : tuple of float
        Per trial with an entry that was detected: first alarm at or after the entry minus
        the entry, s.
    n_entries : int
        Trials with an entry (and at least one scored window after it).
    n_detected : int
    false_alarms : int
        Alarms before the entry, or in trials without one.
    non_fit_minutes : float
        Minutes of scored non-fit exploration (from the first scored window to the entry,
        or the trial's end).
    """

    window: float
    hop: float
    threshold: float
    consecutive: int
    delays: tuple[float, ...]
    n_entries: int
    n_detected: int
    false_alarms: int
    non_fit_minutes: float

    @property
    def median_delay(self) -> float:
        return float(np.median(self.delays)) if self.delays else math.nan

    @property
    def false_alarms_per_min(self) -> float:
        return self.false_alarms / self.non_fit_minutes if self.non_fit_minutes > 0 else math.nan

    @property
    def detection_rate(self) -> float:
        return self.n_detected / self.n_entries if self.n_entries else math.nan

    def to_json(self) -> dict[str, Any]:
        out = asdict(self)
        out.update(
            median_delay=self.median_delay,
            false_alarms_per_min=self.false_alarms_per_min,
            detection_rate=self.detection_rate,
        )
        return out

    @classmethod
    def from_json(cls, obj: Mapping[str, Any]) -> StreamingResult:
        d = {k: v for k, v in obj.items() if k not in ("median_delay", "false_alarms_per_min", "detection_rate")}
        d["delays"] = tuple(float(v) for v in d["delays"])
        return cls(**d)


def score_alarms(
    times: np.ndarray, alarms: np.ndarray, entry_time: float | None
) -> tuple[float | None, int, float, bool]:
    """(delay, false alarms, non-fit seconds, has a scored post-entry window) of one trial's alarms."""
    if times.size == 0:
        return None, 0, 0.0, False
    t0, t_end = float(times[0]), float(times[-1])
    if entry_time is None:
        return None, int(alarms.size), max(t_end - t0, 0.0), False
    e = float(entry_time)
    false = int((alarms < e).sum())
    after = alarms[alarms >= e]
    delay = float(after[0] - e) if after.size else None
    return delay, false, max(min(e, t_end) - t0, 0.0), bool(t_end >= e)


def evaluate_streaming(
    trials: Sequence[Trial],
    train_trials: Sequence[Sequence[int] | np.ndarray],
    test_trials: Sequence[Sequence[int] | np.ndarray],
    *,
    model: str = "logistic",
    window: float = 10.0,
    hop: float = 0.5,
    overlap: float = 0.5,
    rule: str = "exclude",
    thresholds: Sequence[float] = (0.5,),
    consecutive: int = 3,
    seed: int = 0,
) -> tuple[list[StreamingResult], dict[str, list[Any]]]:
    """Train a detector per fold on the training trials' segments and stream the test trials.

    Parameters
    ----------
    trials : sequence of Trial
    train_trials, test_trials : sequences of index sequences
        Per fold, the trials to train on and to stream.
    model : str
        Detector model (:func:`make_detector`).
    window, hop : float
        The sliding window, s; the detector is trained on ``window``-second segments
        (``overlap``, ``rule``) of the training trials.
    thresholds : sequence of float
        Alarm thresholds to evaluate (one result each; the same scores).
    consecutive : int
        Scores in a row above the threshold that raise an alarm.
    seed : int

    Returns
    -------
    results : list of StreamingResult
        One per threshold.
    traces : dict
        Per streamed trial: ``trial`` (id), ``entry_time``, ``times`` and ``scores`` lists.
    """
    per_threshold: dict[float, dict[str, Any]] = {
        float(th): {"delays": [], "n_entries": 0, "n_detected": 0, "false": 0, "seconds": 0.0} for th in thresholds
    }
    traces: dict[str, list[Any]] = {"trial": [], "entry_time": [], "times": [], "scores": []}
    for train, test in zip(train_trials, test_trials, strict=True):
        segs = build_segments([trials[i] for i in train], length=window, overlap=overlap, rule=rule)
        if len(np.unique(segs.labels)) < 2:
            raise SensorimotorError("a streaming fold's training trials have no fit (or no non-fit) segment")
        clf = make_detector(model, seed=seed).fit(segs.features, segs.labels)
        for i in test:
            t = trials[i]
            times, scores = stream_scores(t.stream, clf, rate=t.rate, window=window, hop=hop)
            traces["trial"].append(t.id)
            traces["entry_time"].append(t.entry_time)
            traces["times"].append(times.tolist())
            traces["scores"].append(scores.tolist())
            for th, acc in per_threshold.items():
                alarms = detect_alarms(times, scores, threshold=th, consecutive=consecutive)
                delay, false, seconds, scored_after = score_alarms(times, alarms, t.entry_time)
                acc["false"] += false
                acc["seconds"] += seconds
                if scored_after:
                    acc["n_entries"] += 1
                    if delay is not None:
                        acc["n_detected"] += 1
                        acc["delays"].append(delay)
    results = [
        StreamingResult(
            window=float(window),
            hop=float(hop),
            threshold=th,
            consecutive=int(consecutive),
            delays=tuple(acc["delays"]),
            n_entries=int(acc["n_entries"]),
            n_detected=int(acc["n_detected"]),
            false_alarms=int(acc["false"]),
            non_fit_minutes=float(acc["seconds"] / 60.0),
        )
        for th, acc in per_threshold.items()
    ]
    return results, traces


def trial_fold_indices(trials: Sequence[Trial], n_folds: int, *, seed: int) -> list[np.ndarray]:
    """Trial indices of each fold, stratified by whether the trial has an entry.

    Returns
    -------
    list of ndarray of int
        ``n_folds`` disjoint sets covering every trial.
    """
    from sklearn.model_selection import StratifiedKFold

    has = np.array([t.entry_time is not None for t in trials], dtype=np.int64)
    if n_folds < 2 or np.bincount(has, minlength=2).min() < n_folds:
        raise SensorimotorError(
            f"n_folds={n_folds}: needs at least that many trials with and without an entry "
            f"({int(has.sum())} with, {int((1 - has).sum())} without)"
        )
    cv = StratifiedKFold(n_splits=n_folds, shuffle=True, random_state=seed)
    return [test for _, test in cv.split(np.zeros(len(trials)), has)]


def make_synthetic_trials(
    n_per_pair: int = 2,
    *,
    shapes: Sequence[str] = ("circle", "cross", "hexagon"),
    rate: float = 50.0,
    duration: float = 40.0,
    n_channels: int = 7,
    coupling: float = 1.5,
    seed: int = 0,
) -> list[Trial]:
    """Tiny seeded stand-ins for shape-sorter trials, for tests and examples.

    Every (block, hole) pair of ``shapes`` gets ``n_per_pair`` trials of white-noise torques;
    in a matched pair the block enters at a random time in the first half, after which a
    shared random signal (times ``coupling``, one sign per channel for all trials) is added to every channel,
    so the fit segments' channels are correlated as the paper's are.

    Returns
    -------
    list of Trial
    """
    rng = np.random.default_rng(seed)
    n = round(duration * rate)
    # One sign pattern for every trial: the fit's correlation pattern is the same in all of them.
    signs = rng.choice([-1.0, 1.0], size=n_channels)
    out = []
    for b in shapes:
        for h in shapes:
            for k in range(n_per_pair):
                x = rng.standard_normal((n, n_channels))
                entry = None
                if b == h:
                    entry = float(rng.uniform(0.1, 0.5) * duration)
                    i0 = round(entry * rate)
                    x[i0:] += coupling * rng.standard_normal((n - i0, 1)) * signs[None, :]
                out.append(Trial(f"{b}-in-{h}/explore/{k + 1}", f"{b}-in-{h}", b, h, x, float(rate), entry))
    return out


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
    "DetectorResult",
    "IsomapFeatures",
    "SegmentSet",
    "StreamingResult",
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
