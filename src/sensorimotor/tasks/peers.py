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
"""

from __future__ import annotations

import warnings
from collections.abc import Callable, Sequence
from typing import Any

import numpy as np

from sensorimotor.data.splits import TrialFoldSplitter
from sensorimotor.models.classifiers import make_classifier
from sensorimotor.optional import missing_extra

#: Peer method names and what they are.
PEERS = {
    "dtw-knn": "k-NN over dynamic time warping distances (tslearn.metrics.cdist_dtw), channel-standardised",
    "svm-summary": "RBF SVM on per-channel mean, std, min, max, first, last and the length",
    "minirocket": "MiniRocket (sktime) on the resampled sequences, standardised, ridge classifier (softmax scores)",
    "cnn1d": "a small 1-D CNN (FCN-style, PyTorch) on the resampled sequences",
}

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
