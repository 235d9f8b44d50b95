"""Per-context folds and item fusion."""

from __future__ import annotations

import numpy as np

from sensorimotor.data.synthetic import make_synthetic_dataset
from sensorimotor.tasks.context_models import context_features, fuse_items, run_context_fold


def _data():
    ds = make_synthetic_dataset(n_categories=3, objects_per_category=3, behaviors=("lift",), n_trials=4, seed=3)
    return ds, ds.context("lift", "audio")


def test_context_fold_shapes_and_reliability() -> None:
    ds, data = _data()
    classes = np.array(sorted(ds.object_names), dtype=object)
    res = run_context_fold(
        data, target="object", fold=1, classes=classes, classifier="logreg", classifier_params={"C": 1.0}, seed=0
    )
    assert set(data.trials[res.test_rows]) == {2}
    assert res.proba.shape == (9, 9) and res.oof_proba.shape == (27, 9)
    assert 0.0 <= res.reliability <= 1.0
    np.testing.assert_allclose(res.proba.sum(axis=1), 1)


def test_reliability_ignores_test_rows() -> None:
    ds, data = _data()
    classes = np.array(sorted(ds.object_names), dtype=object)
    kwargs = dict(target="object", fold=0, classes=classes, classifier="logreg", classifier_params={"C": 1.0}, seed=0)
    a = run_context_fold(data, **kwargs)
    X = data.X.copy()
    X[a.test_rows] = 1e3  # scramble the test rows
    from dataclasses import replace

    b = run_context_fold(replace(data, X=X), **kwargs)
    assert a.reliability == b.reliability
    np.testing.assert_array_equal(a.oof_proba, b.oof_proba)


def test_fuse_items_with_missing_contexts() -> None:
    classes = np.array(["a", "b"])
    p1 = np.array([[0.9, 0.1], [0.4, 0.6]])
    p2 = np.array([[0.2, 0.8]])
    items, fused = fuse_items(
        [([("o", 1), ("o", 2)], p1, 1.0), ([("o", 2)], p2, float("nan"))], rule="weighted", classes=classes
    )
    assert items == [("o", 1), ("o", 2)]
    np.testing.assert_allclose(fused[0], [0.9, 0.1])  # only context 1 saw trial 1
    np.testing.assert_allclose(fused[1], [0.3, 0.7])


def test_streams_become_bin_features() -> None:
    ds = make_synthetic_dataset(features=False, n_channels=2, n_timepoints=30)
    data = context_features(ds, "lift", "torque", n_bins=5)
    assert data.X.shape == (len(data), 10)


def test_auto_hyperparameters_are_chosen_inside_the_training_rows() -> None:
    from sensorimotor.models.classifiers import SELECTION_GRIDS

    ds, data = _data()
    classes = np.array(sorted(ds.object_names), dtype=object)
    kwargs = dict(target="object", fold=0, classes=classes, classifier="logreg", seed=0)
    auto = run_context_fold(data, classifier_params={"C": "auto"}, **kwargs)
    assert set(auto.selected) == {"C"} and auto.selected["C"] in SELECTION_GRIDS["logreg"]["C"]
    # The chosen value refitted as a fixed one gives the same test predictions; a fixed value selects nothing.
    fixed = run_context_fold(data, classifier_params={"C": auto.selected["C"]}, **kwargs)
    assert fixed.selected == {}
    np.testing.assert_allclose(fixed.proba, auto.proba)
    # The choice uses the training rows only: scrambling the test rows changes nothing.
    from dataclasses import replace

    X = data.X.copy()
    X[auto.test_rows] = -1e3
    again = run_context_fold(replace(data, X=X), classifier_params={"C": "auto"}, **kwargs)
    assert again.selected == auto.selected and again.reliability == auto.reliability


def test_auto_k_never_exceeds_an_inner_fold_and_the_best_is_chosen() -> None:
    from sensorimotor.tasks.context_models import _most_accurate

    ds, data = _data()
    classes = np.array(sorted(ds.object_names), dtype=object)
    res = run_context_fold(data, target="object", fold=0, classes=classes, classifier="knn",
                           classifier_params={"k": "auto"}, seed=0)  # fmt: skip
    assert res.selected["k"] <= 18  # 9 objects x 2 trials in the smallest inner training fold
    y = np.array(["a", "b", "a"], dtype=object)
    good = np.array([[0.9, 0.1], [0.6, 0.4], [0.6, 0.4]])  # two of three right
    sure = np.array([[1.0, 0.0], [1.0, 0.0], [1.0, 0.0]])  # the same two, the wrong one certain
    wrong = good[:, ::-1]
    classes = np.array(["a", "b"], dtype=object)
    assert _most_accurate([wrong, good], y, classes) == 1
    assert _most_accurate([sure, good], y, classes) == 1  # a tie in accuracy: the lower log-loss
    assert _most_accurate([good, good], y, classes) == 0  # then the first
