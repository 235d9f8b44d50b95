"""What a user might pick instead of SOM sequences + alignment k-NN, under the same folds.

- DTW k-NN: dynamic time warping distances between the (channel-standardised) vector
  sequences, computed by tslearn, then the same k-NN and inner cross-validation as ours.
- SVM on summary features: per channel mean, standard deviation, minimum, maximum, first
  and last value, plus the sequence length; standardised, RBF SVM with calibrated
  probabilities; reliabilities by leave-one-trial-out inside the training folds.
"""

from __future__ import annotations

import warnings
from collections.abc import Sequence

import numpy as np

from sensorimotor.data.splits import TrialFoldSplitter
from sensorimotor.models.classifiers import make_classifier
from sensorimotor.optional import missing_extra

#: Peer method names and what they are.
PEERS = {
    "dtw-knn": "k-NN over dynamic time warping distances (tslearn.metrics.cdist_dtw), channel-standardised",
    "svm-summary": "RBF SVM on per-channel mean, std, min, max, first, last and the length",
}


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

    Returns
    -------
    proba : ndarray of shape (n, n_classes)
        Each row's probabilities from the fold in which it is a test row.
    folds : ndarray of int64, shape (n,)
    reliability : ndarray of shape (n_folds,)
        Inner-CV accuracy on each fold's training rows.
    """
    n = X.shape[0]
    split = list(TrialFoldSplitter(n_folds).split(np.arange(n), trials=trials))
    proba = np.zeros((n, n_classes))
    folds = np.full(n, -1, dtype=np.int64)
    rel = np.full(len(split), np.nan)

    def fit_predict(train: np.ndarray, test: np.ndarray) -> np.ndarray:
        out = np.zeros((test.size, n_classes))
        labels = np.unique(codes[train])
        if labels.size == 1:
            out[:, labels[0]] = 1.0
            return out
        # Calibration needs a few rows per class; fall back to fewer folds on tiny sets, and
        # with one row of some class (one training trial) to the SVM's votes: no calibration
        # fold could hold that class.
        per_class = np.bincount(codes[train])
        fewest = int(per_class[per_class > 0].min())
        if fewest < 2:
            votes = make_classifier("svm", C=C, calibration_folds=None).fit(X[train], codes[train]).predict(X[test])
            out[np.arange(test.size), votes] = 1.0
            return out
        model = make_classifier("svm", C=C, calibration_folds=min(5, fewest), random_state=seed)
        model.fit(X[train], codes[train])
        out[:, model.classes_] = model.predict_proba(X[test])
        return out

    for f, (train, test) in enumerate(split):
        folds[test] = f
        proba[test] = fit_predict(train, test)
        inner_pred = np.full(train.size, -1)
        for t in np.unique(trials[train]):
            itest = trials[train] == t
            if itest.all():
                continue
            inner_pred[itest] = np.argmax(fit_predict(train[~itest], train[itest]), axis=1)
        ok = inner_pred >= 0
        if ok.any():
            rel[f] = float(np.mean(inner_pred[ok] == codes[train][ok]))
    return proba, folds, rel
