"""The peers of sinapov2011's pipeline: an SVM on summary features, trial-fold probabilities of any classifier."""

from __future__ import annotations

from typing import ClassVar

import numpy as np
import pytest
from sklearn.naive_bayes import GaussianNB

from sensorimotor.tasks.peers import fold_probabilities, svm_fold_probabilities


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


class _CountingTransformer:
    """Centres the rows it is fitted on (no labels); records what it was fitted on."""

    fitted_on: ClassVar[list[int]] = []

    def fit(self, X: np.ndarray) -> _CountingTransformer:
        self.mean_ = X.mean(axis=0)
        _CountingTransformer.fitted_on.append(X.shape[0])
        return self

    def transform(self, X: np.ndarray) -> np.ndarray:
        return X - self.mean_


def test_fold_probabilities_takes_any_classifier_and_inner_trial_folds() -> None:
    X, codes, trials = _blobs(6)
    made: list[np.ndarray] = []

    def make(train_codes: np.ndarray) -> GaussianNB:
        made.append(train_codes)
        return GaussianNB()

    proba, folds, rel = fold_probabilities(X, codes, trials, make_classifier=make, n_folds=None, n_classes=4)
    assert np.all(np.isfinite(rel))
    assert proba.shape == (24, 4) and np.allclose(proba.sum(1), 1.0) and np.mean(np.argmax(proba, 1) == codes) == 1
    assert len(made) == 6 * (1 + 5)  # each outer fold, then leave-one-trial-out over its 5 training trials
    made.clear()
    _, folds2, rel2 = fold_probabilities(
        X, codes, trials, make_classifier=make, n_folds=None, n_classes=4, inner_folds=2
    )
    assert len(made) == 6 * (1 + 2) and np.array_equal(folds, folds2) and np.all(np.isfinite(rel2))


def test_a_transformer_is_fitted_once_per_outer_fold_on_its_training_rows() -> None:
    X, codes, trials = _blobs(4)
    _CountingTransformer.fitted_on = []
    proba, _, rel = fold_probabilities(
        X,
        codes,
        trials,
        make_classifier=lambda _c: GaussianNB(),
        make_transformer=_CountingTransformer,
        n_folds=None,
        n_classes=4,
    )
    assert _CountingTransformer.fitted_on == [12, 12, 12, 12]  # 3 of 4 trials x 4 objects, once per fold
    assert np.allclose(proba.sum(1), 1.0) and np.all(np.isfinite(rel))


def test_one_class_in_a_fold_gives_that_class_without_a_classifier() -> None:
    X, codes, trials = _blobs(3)
    keep = codes == 2
    proba, _, _ = fold_probabilities(
        X[keep],
        codes[keep],
        trials[keep],
        make_classifier=lambda _c: pytest.fail("no classifier for one class"),
        n_folds=None,
        n_classes=4,
    )
    assert np.array_equal(proba, np.tile([0.0, 0.0, 1.0, 0.0], (3, 1)))
