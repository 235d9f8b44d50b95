"""Fit detection's detector: Isomap, the detector models and their trial-held-out cross-validation.

Part of :mod:`sensorimotor.tasks.fit_detection` (which re-exports every public name).
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from typing import Any, TypedDict

import numpy as np

from sensorimotor.errors import InvalidOptionError, SensorimotorError
from sensorimotor.features.correlation import frobenius_distances
from sensorimotor.features.distances import squared_distances
from sensorimotor.tasks._fit_segments import FIT, NO_FIT, SegmentSet

#: Detector models (:func:`make_detector`).
DETECTOR_MODELS = ("logistic", "svm", "knn")
#: What a detector sees: the 21 correlations, or the segment's place in an Isomap embedding.
DETECTOR_FEATURES = ("correlation", "isomap")
#: Today's time-series classifiers beside the paper's features (:func:`make_peer_detector`): they
#: see each segment's raw joint torques (``features="raw"``), not its correlation matrix.
PEER_MODELS = ("minirocket", "cnn1d")
#: What the peers see: the segment's torques resampled to a fixed length.
RAW_FEATURES = "raw"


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


class BlockScores(TypedDict):
    """A detector's scores on some segments (one block shape's, or all)."""

    auc: float
    accuracy: float
    balanced_accuracy: float
    n_fit: int
    n_no_fit: int


class DetectorResultJSON(TypedDict):
    """:class:`DetectorResult` as JSON (``to_json``)."""

    model: str
    features: str
    auc: float
    accuracy: float
    balanced_accuracy: float
    fold_auc: list[float]
    by_block: dict[str, BlockScores]
    n_fit: int
    n_no_fit: int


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
    by_block: dict[str, BlockScores] = field(default_factory=dict)
    n_fit: int = 0
    n_no_fit: int = 0

    def to_json(self) -> DetectorResultJSON:
        return {
            "model": self.model,
            "features": self.features,
            "auc": self.auc,
            "accuracy": self.accuracy,
            "balanced_accuracy": self.balanced_accuracy,
            "fold_auc": list(self.fold_auc),
            "by_block": {b: BlockScores(**v) for b, v in self.by_block.items()},
            "n_fit": self.n_fit,
            "n_no_fit": self.n_no_fit,
        }

    @classmethod
    def from_json(cls, obj: Mapping[str, Any]) -> DetectorResult:
        d = dict(obj)
        d["fold_auc"] = tuple(float(v) for v in d["fold_auc"])
        return cls(**d)


def _auc(y: np.ndarray, s: np.ndarray) -> float:
    from sklearn.metrics import roc_auc_score

    return float(roc_auc_score(y, s)) if len(np.unique(y)) == 2 else math.nan


def _scores_summary(y: np.ndarray, s: np.ndarray, threshold: float) -> BlockScores:
    pred = (s > threshold).astype(np.int64)
    recalls = [float(np.mean(pred[y == c] == c)) for c in (FIT, NO_FIT) if np.any(y == c)]
    return {
        "auc": _auc(y, s),
        "accuracy": float(np.mean(pred == y)),
        "n_fit": int((y == FIT).sum()),
        "n_no_fit": int((y == NO_FIT).sum()),
        "balanced_accuracy": float(np.mean(recalls)) if recalls else math.nan,
    }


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
    by_block: dict[str, BlockScores] = {}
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
        n_fit=pooled["n_fit"],
        n_no_fit=pooled["n_no_fit"],
    )
    return result, scores


def held_out_shape(segs: SegmentSet, *, model: str = "logistic", seed: int = 0) -> dict[str, BlockScores]:
    """Train on the segments of every block shape but one, test on that one's; for each shape.

    Returns
    -------
    dict
        Held-out block shape -> {"auc", "accuracy", "balanced_accuracy", "n_fit", "n_no_fit"}.
    """
    X, y = segs.features, segs.labels
    out: dict[str, BlockScores] = {}
    for b in sorted(set(segs.blocks.tolist())):
        test = segs.blocks == b
        if len(np.unique(y[~test])) < 2:
            raise SensorimotorError(f"the shapes other than {b!r} have no fit segment to train on")
        clf = make_detector(model, seed=seed).fit(X[~test], y[~test])
        out[str(b)] = _scores_summary(y[test], detector_scores(clf, X[test]), decision_threshold(clf))
    return out

