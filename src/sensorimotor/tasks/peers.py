"""What a user might pick instead of SOM sequences + alignment k-NN, under the same folds.

- DTW k-NN: dynamic time warping distances between the (channel-standardised) vector
  sequences, computed by tslearn, then the same k-NN and inner cross-validation as ours.
- SVM on summary features: per channel mean, standard deviation, minimum, maximum, first
  and last value, plus the sequence length; standardised, RBF SVM with calibrated
  probabilities; reliabilities by leave-one-trial-out inside the training folds.
- MiniRocket and a 1-D CNN (``sensorimotor.models.timeseries``), today's time-series
  classifiers, on the sequences resampled to one length.

:func:`fold_probabilities` runs any classifier (a factory) on the trial folds, with its
reliabilities from inner trial folds; a transformer that uses no labels can be fitted once
per outer fold and feed the outer and the inner classifiers.

:data:`PEERS` holds each peer as a :class:`PeerSpec`: its extra, how it is fitted on one
context's trial folds (:attr:`PeerSpec.fit`: neighbours or probabilities, as arrays) and how
those arrays become the context's scores, weighted like ours (:attr:`PeerSpec.score`). An
experiment runs a peer by name through them, never by a chain of names.
"""

from __future__ import annotations

import importlib
import warnings
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np

from sensorimotor.evaluation.splits import TrialFoldSplitter
from sensorimotor.models.classifiers import make_classifier
from sensorimotor.optional import missing_extra, require
from sensorimotor.registry import Registry
from sensorimotor.seeding import derive_seed
from sensorimotor.tasks.sequence_knn import (
    ContextScores,
    FoldNeighbours,
    context_scores,
    fold_neighbours,
    reliabilities,
)

#: Training codes of a fold -> an unfitted classifier (``fit``, ``predict_proba``, ``classes_``).
ClassifierFactory = Callable[[np.ndarray], Any]
#: -> an unfitted transformer that uses no labels (``fit(X)``, ``transform(X)``).
TransformerFactory = Callable[[], Any]


def summary_features(vectors: np.ndarray) -> np.ndarray:
    """Fixed-length summary of a sequence of vectors.

    Parameters
    ----------
    vectors : ndarray of shape (n_timepoints, n_channels)

    Returns
    -------
    ndarray of shape (6 * n_channels + 1,)
        Mean, std, min, max, first and last value of each channel, then the length.
    """
    v = np.asarray(vectors, dtype=np.float64)
    return np.concatenate([v.mean(0), v.std(0), v.min(0), v.max(0), v[0], v[-1], [float(v.shape[0])]])


def dtw_distances(sequences: Sequence[np.ndarray]) -> np.ndarray:
    """All-pairs DTW distances (tslearn) after standardising each channel over all sequences.

    Parameters
    ----------
    sequences : sequence of ndarray of shape (n_timepoints_i, n_channels)

    Returns
    -------
    ndarray of shape (n, n)
    """
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")  # tslearn warns at import when h5py is missing
        try:
            from tslearn.metrics import cdist_dtw
            from tslearn.utils import to_time_series_dataset
        except ImportError as exc:
            raise missing_extra("peers", exc) from None
    pooled = np.concatenate([np.asarray(s, dtype=np.float64) for s in sequences])
    mu, sd = pooled.mean(0), pooled.std(0)
    sd = np.where(sd > 0, sd, 1.0)
    X = to_time_series_dataset([(np.asarray(s, dtype=np.float64) - mu) / sd for s in sequences])
    return np.asarray(cdist_dtw(X), dtype=np.float64)


class _OneHotVotes:
    """A classifier whose probabilities are one-hot votes (an SVM too small to calibrate)."""

    def __init__(self, model: Any) -> None:
        self.model = model

    def fit(self, X: np.ndarray, y: np.ndarray) -> _OneHotVotes:
        self.model.fit(X, y)
        self.classes_ = self.model.classes_
        return self

    def predict_proba(self, X: np.ndarray) -> np.ndarray:
        votes = self.model.predict(X)
        out = np.zeros((votes.shape[0], self.classes_.size))
        out[np.arange(votes.shape[0]), np.searchsorted(self.classes_, votes)] = 1.0
        return out


def svm_factory(*, C: float = 1.0, seed: int = 0) -> ClassifierFactory:
    """The svm-summary peer's classifier for a fold's training codes.

    Calibration needs a few rows per class: fewer calibration folds on tiny sets, and with
    one row of some class (one training trial) the SVM's votes, as no calibration fold could
    hold that class.
    """

    def make(train_codes: np.ndarray) -> Any:
        per_class = np.bincount(train_codes)
        fewest = int(per_class[per_class > 0].min())
        if fewest < 2:
            return _OneHotVotes(make_classifier("svm", C=C, calibration_folds=None))
        return make_classifier("svm", C=C, calibration_folds=min(5, fewest), random_state=seed)

    return make


def _inner_groups(trials: np.ndarray, inner_folds: int | None) -> list[np.ndarray]:
    """Masks over a fold's training rows: each one inner test set (by trial).

    ``inner_folds`` None: one per trial (leave-one-trial-out); k: the trials in sorted order
    dealt into k folds (fewer when there are fewer trials). A mask that holds every row is
    left out: nothing would remain to train on.
    """
    distinct = np.unique(trials)
    if inner_folds is None:
        masks = [trials == t for t in distinct]
    else:
        k = min(int(inner_folds), distinct.size)
        fold_of = {t: i % k for i, t in enumerate(distinct.tolist())}
        group = np.array([fold_of[t] for t in trials.tolist()], dtype=np.int64)
        masks = [group == g for g in range(k)]
    return [m for m in masks if not m.all()]


def fold_probabilities(
    X: np.ndarray,
    codes: np.ndarray,
    trials: np.ndarray,
    *,
    make_classifier: ClassifierFactory,
    n_folds: int | None,
    n_classes: int,
    inner_folds: int | None = None,
    make_transformer: TransformerFactory | None = None,
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Trial-fold probabilities of any classifier, and reliabilities from inner trial folds.

    Parameters
    ----------
    X : ndarray of shape (n, ...)
        One row per interaction: feature vectors (n, d) or series (n, n_channels, n_timepoints).
    codes : ndarray of int, shape (n,)
        Object code of each row (``0 .. n_classes - 1``).
    trials : ndarray of shape (n,)
        Trial of each row: fold k tests on trial k (:class:`TrialFoldSplitter`).
    make_classifier : callable
        A fold's training codes -> an unfitted classifier.
    n_folds : int or None
        Outer folds (None: one per trial).
    n_classes : int
    inner_folds : int or None
        Inner folds of the training rows, by trial, for the reliabilities (None:
        leave-one-trial-out).
    make_transformer : callable or None
        An unfitted transformer that uses no labels; one is fitted on each outer fold's
        training rows and transforms every row, for the outer and the inner classifiers.

    Returns
    -------
    proba : ndarray of shape (n, n_classes)
        Each row's probabilities from the fold in which it is a test row.
    folds : ndarray of int64, shape (n,)
    reliability : ndarray of shape (n_folds,)
        Inner-CV accuracy on each fold's training rows (NaN where no inner fold could train).
    """
    n = X.shape[0]
    split = list(TrialFoldSplitter(n_folds).split(np.arange(n), trials=trials))
    proba = np.zeros((n, n_classes))
    folds = np.full(n, -1, dtype=np.int64)
    rel = np.full(len(split), np.nan)

    def fit_predict(Z: np.ndarray, train: np.ndarray, test: np.ndarray) -> np.ndarray:
        out = np.zeros((test.size, n_classes))
        labels = np.unique(codes[train])
        if labels.size == 1:
            out[:, labels[0]] = 1.0
            return out
        model = make_classifier(codes[train])
        model.fit(Z[train], codes[train])
        out[:, model.classes_] = model.predict_proba(Z[test])
        return out

    for f, (train, test) in enumerate(split):
        Z = X if make_transformer is None else make_transformer().fit(X[train]).transform(X)
        folds[test] = f
        proba[test] = fit_predict(Z, train, test)
        inner_pred = np.full(train.size, -1)
        for itest in _inner_groups(trials[train], inner_folds):
            inner_pred[itest] = np.argmax(fit_predict(Z, train[~itest], train[itest]), axis=1)
        ok = inner_pred >= 0
        if ok.any():
            rel[f] = float(np.mean(inner_pred[ok] == codes[train][ok]))
    return proba, folds, rel


def svm_fold_probabilities(
    X: np.ndarray,
    codes: np.ndarray,
    trials: np.ndarray,
    *,
    n_folds: int | None,
    n_classes: int,
    C: float = 1.0,
    seed: int = 0,
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Trial-fold SVM probabilities and inner leave-one-trial-out reliabilities.

    :func:`fold_probabilities` with :func:`svm_factory`.

    Returns
    -------
    proba : ndarray of shape (n, n_classes)
        Each row's probabilities from the fold in which it is a test row.
    folds : ndarray of int64, shape (n,)
    reliability : ndarray of shape (n_folds,)
        Inner-CV accuracy on each fold's training rows.
    """
    return fold_probabilities(
        X, codes, trials, make_classifier=svm_factory(C=C, seed=seed), n_folds=n_folds, n_classes=n_classes
    )


# -- the peers as a registry ---------------------------------------------------------------
@dataclass(frozen=True)
class PeerSettings:
    """What the peers read of an experiment's configuration (the defaults: sinapov2011's)."""

    # Outer trial folds (None: one per trial), the same as the method the peers stand beside.
    n_folds: int | None = None
    # Neighbours of the DTW k-NN.
    k: int = 3
    # Samples each vector sequence is resampled to for minirocket and cnn1d (None: the median length).
    length: int | None = 128
    # MiniRocket's features (84 per dilation).
    minirocket_kernels: int = 10_000
    # Training epochs of each 1-D CNN.
    cnn_epochs: int = 60
    # Inner trial folds of the CNN's reliabilities (None: leave-one-trial-out).
    cnn_inner_folds: int | None = 2


#: One context's vector sequences, object codes and trials, the settings, the number of
#: classes, the unit's seed and the context's name -> the peer's arrays on the trial folds.
PeerFit = Callable[[Sequence[np.ndarray], np.ndarray, np.ndarray, PeerSettings, int, int, str], dict[str, np.ndarray]]
#: The peer's arrays of one context, its codes and trials, the items every context shares
#: ((object code, trial) -> item), the item of each of its rows, the number of classes -> its scores.
PeerScore = Callable[
    [Mapping[str, np.ndarray], np.ndarray, np.ndarray, Mapping[tuple[int, object], int], np.ndarray, int],
    ContextScores,
]


@dataclass(frozen=True)
class PeerSpec:
    """A peer: its name, what it is, the extra it needs, how it is fitted and how it scores.

    Attributes
    ----------
    name : str
    description : str
    check : callable
        Raises :class:`~sensorimotor.optional.MissingExtraError` when the peer's extra is not
        installed (called before any work).
    fit : callable
        :data:`PeerFit`: the arrays (named ``folds``, ``test``, ``inner`` for neighbours,
        ``proba``, ``folds``, ``rel`` for probabilities) a checkpoint keeps.
    score : callable
        :data:`PeerScore`: the context's reliability-weighted scores from those arrays.
    arrays : tuple of str
        The names of the arrays :attr:`fit` returns and :attr:`score` reads.
    resampled : bool
        Whether the peer works on the sequences resampled to :attr:`PeerSettings.length`.
    deviation : callable or None
        The settings -> how the peer was run, in a sentence for the results' deviations.
    """

    name: str
    description: str
    check: Callable[[], None]
    fit: PeerFit
    score: PeerScore
    arrays: tuple[str, ...]
    resampled: bool = False
    deviation: Callable[[PeerSettings], str] | None = None


#: The arrays of a peer that finds neighbours, and of one that gives probabilities.
NEIGHBOUR_ARRAYS = ("folds", "test", "inner")
PROBABILITY_ARRAYS = ("proba", "folds", "rel")

#: The peers by name (``--set peers``); an unknown name is an error listing them.
PEERS: Registry[PeerSpec] = Registry("peer", "peer")


def register_peer(spec: PeerSpec) -> PeerSpec:
    """Add ``spec`` to :data:`PEERS` (a name taken is an error)."""
    return PEERS.add(spec.name, spec)


def _neighbour_scores(
    arrays: Mapping[str, np.ndarray],
    codes: np.ndarray,
    trials: np.ndarray,
    items: Mapping[tuple[int, object], int],
    rows: np.ndarray,
    n_classes: int,
) -> ContextScores:
    """A neighbour peer's scores: the k-NN shares weighted by its inner accuracies, as ours."""
    nb = FoldNeighbours(arrays["folds"], arrays["test"], arrays["inner"])
    w = reliabilities(nb, codes, n_classes)
    return context_scores(items, codes, trials, nb.test, nb.folds, w, n_classes)


def _probability_scores(
    arrays: Mapping[str, np.ndarray],
    codes: np.ndarray,
    trials: np.ndarray,
    items: Mapping[tuple[int, object], int],
    rows: np.ndarray,
    n_classes: int,
) -> ContextScores:
    """A probability peer's scores: each row's probabilities weighted by its fold's reliability (1 where NaN)."""
    proba, pf, rel = arrays["proba"], arrays["folds"], arrays["rel"]
    n_items = len(items)
    full = np.zeros((n_items, n_classes))
    full[rows] = proba
    weight = np.zeros(n_items)
    wf = rel[pf]
    weight[rows] = np.where(np.isfinite(wf), wf, 1.0)
    present = np.zeros(n_items, dtype=bool)
    present[rows] = True
    return ContextScores(full, np.full(n_items, -1, dtype=np.int64), weight, present)


def _probability_arrays(proba: np.ndarray, folds: np.ndarray, rel: np.ndarray) -> dict[str, np.ndarray]:
    return {"proba": proba, "folds": folds, "rel": rel}


def _fit_dtw_knn(
    vecs: Sequence[np.ndarray],
    codes: np.ndarray,
    trials: np.ndarray,
    settings: PeerSettings,
    n_classes: int,
    seed: int,
    context: str,
) -> dict[str, np.ndarray]:
    nb = fold_neighbours(dtw_distances(vecs), codes, trials, n_folds=settings.n_folds, k=settings.k)
    return {"folds": nb.folds, "test": nb.test, "inner": nb.inner}


def _fit_svm_summary(
    vecs: Sequence[np.ndarray],
    codes: np.ndarray,
    trials: np.ndarray,
    settings: PeerSettings,
    n_classes: int,
    seed: int,
    context: str,
) -> dict[str, np.ndarray]:
    X = np.stack([summary_features(v) for v in vecs])
    return _probability_arrays(
        *svm_fold_probabilities(X, codes, trials, n_folds=settings.n_folds, n_classes=n_classes, seed=seed)
    )


def _resampled_fold_probabilities(
    vecs: Sequence[np.ndarray], codes: np.ndarray, trials: np.ndarray, settings: PeerSettings, n_classes: int,
    **fold_options: Any,
) -> dict[str, np.ndarray]:
    """``fold_probabilities`` on the sequences at :attr:`PeerSettings.length` samples (the median length where None)."""
    from sensorimotor.models.timeseries import to_fixed_length  # here: sktime and torch load only for these peers

    X = to_fixed_length(vecs, settings.length)
    return _probability_arrays(
        *fold_probabilities(X, codes, trials, n_folds=settings.n_folds, n_classes=n_classes, **fold_options)
    )


def _fit_minirocket(
    vecs: Sequence[np.ndarray],
    codes: np.ndarray,
    trials: np.ndarray,
    settings: PeerSettings,
    n_classes: int,
    seed: int,
    context: str,
) -> dict[str, np.ndarray]:
    from sensorimotor.models.timeseries import MiniRocketTransformer, RidgeSoftmaxClassifier

    peer_seed = derive_seed(seed, "minirocket", context)  # one per context: the unit's seed is shared by its contexts
    kernels = settings.minirocket_kernels
    # The transform uses no labels: one per outer fold (fitted on its training rows) feeds the
    # outer ridge and the inner leave-one-trial-out ones, instead of one per inner fold.
    return _resampled_fold_probabilities(
        vecs, codes, trials, settings, n_classes,
        make_classifier=lambda _codes: RidgeSoftmaxClassifier(),
        make_transformer=lambda: MiniRocketTransformer(num_kernels=kernels, random_state=peer_seed),
    )  # fmt: skip


def _fit_cnn1d(
    vecs: Sequence[np.ndarray],
    codes: np.ndarray,
    trials: np.ndarray,
    settings: PeerSettings,
    n_classes: int,
    seed: int,
    context: str,
) -> dict[str, np.ndarray]:
    from sensorimotor.models.timeseries import CNN1DClassifier

    peer_seed = derive_seed(seed, "cnn1d", context)  # one per context: the unit's seed is shared by its contexts
    epochs = settings.cnn_epochs
    return _resampled_fold_probabilities(
        vecs, codes, trials, settings, n_classes,
        make_classifier=lambda _codes: CNN1DClassifier(epochs=epochs, random_state=peer_seed),
        inner_folds=settings.cnn_inner_folds,
    )  # fmt: skip


def _minirocket_deviation(settings: PeerSettings) -> str:
    return (
        "minirocket peer: the transform (it uses no labels) is fitted once per Table I fold on its training "
        "rows and feeds that fold's ridge classifier and its inner leave-one-trial-out ones; probabilities are "
        "the softmax of the ridge scores."
    )


def _cnn1d_deviation(settings: PeerSettings) -> str:
    inner = (
        "leave-one-trial-out" if settings.cnn_inner_folds is None else f"{settings.cnn_inner_folds} inner trial folds"
    )
    return (
        f"cnn1d peer: {settings.cnn_epochs} epochs per network; reliabilities from {inner} inside each "
        "training fold (cheaper than the other peers' leave-one-trial-out: a network per inner fold)."
    )


def _needs_nothing() -> None:
    """svm-summary needs scikit-learn only, a core dependency."""


def _needs_sktime_rocket() -> None:
    try:
        importlib.import_module("sktime.transformations.rocket")
    except ImportError as exc:
        raise missing_extra("peers", exc) from None


def _needs_torch() -> None:
    require("torch")


def _needs_tslearn() -> None:
    require("peers")


register_peer(
    PeerSpec(
        "dtw-knn",
        "k-NN over dynamic time warping distances (tslearn.metrics.cdist_dtw), channel-standardised",
        _needs_tslearn,
        _fit_dtw_knn,
        _neighbour_scores,
        NEIGHBOUR_ARRAYS,
    )
)
register_peer(
    PeerSpec(
        "svm-summary",
        "RBF SVM on per-channel mean, std, min, max, first, last and the length",
        _needs_nothing,
        _fit_svm_summary,
        _probability_scores,
        PROBABILITY_ARRAYS,
    )
)
register_peer(
    PeerSpec(
        "minirocket",
        "MiniRocket (sktime) on the resampled sequences, standardised, ridge classifier (softmax scores)",
        _needs_sktime_rocket,
        _fit_minirocket,
        _probability_scores,
        PROBABILITY_ARRAYS,
        resampled=True,
        deviation=_minirocket_deviation,
    )
)
register_peer(
    PeerSpec(
        "cnn1d",
        "a small 1-D CNN (FCN-style, PyTorch) on the resampled sequences",
        _needs_torch,
        _fit_cnn1d,
        _probability_scores,
        PROBABILITY_ARRAYS,
        resampled=True,
        deviation=_cnn1d_deviation,
    )
)


__all__ = [
    "NEIGHBOUR_ARRAYS",
    "PEERS",
    "PROBABILITY_ARRAYS",
    "PeerSettings",
    "PeerSpec",
    "dtw_distances",
    "fold_probabilities",
    "register_peer",
    "summary_features",
    "svm_factory",
    "svm_fold_probabilities",
]
