"""The peers of sinapov2011's pipeline: an SVM on summary features, trial-fold probabilities."""

from __future__ import annotations

import numpy as np

from sensorimotor.tasks.peers import svm_fold_probabilities


def _blobs(n_trials: int, seed: int = 0) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    rng = np.random.default_rng(seed)
    codes = np.repeat(np.arange(4), n_trials)
    trials = np.tile(np.arange(1, n_trials + 1), 4)
    X = codes[:, None] * 3.0 + rng.normal(size=(codes.size, 5))
    return X, codes, trials


def test_three_trials_leave_one_row_per_class_and_still_give_probabilities() -> None:
    # Outer folds train on 2 trials; their inner leave-one-trial-out trains on 1 row per class,
    # which no calibration fold can hold: the SVM then votes.
    X, codes, trials = _blobs(3)
    proba, folds, rel = svm_fold_probabilities(X, codes, trials, n_folds=None, n_classes=4)
    assert proba.shape == (12, 4) and np.allclose(proba.sum(1), 1.0)
    assert set(folds.tolist()) == {0, 1, 2} and np.all(np.isfinite(rel))
    assert np.mean(np.argmax(proba, 1) == codes) == 1.0


def test_enough_rows_per_class_give_calibrated_probabilities() -> None:
    X, codes, trials = _blobs(6)
    proba, _, _ = svm_fold_probabilities(X, codes, trials, n_folds=3, n_classes=4)
    assert np.allclose(proba.sum(1), 1.0) and not np.all(np.isin(proba, (0.0, 1.0)))
