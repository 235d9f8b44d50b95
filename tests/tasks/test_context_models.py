"""Per-context folds and item fusion."""

from __future__ import annotations

import numpy as np
import pytest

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
    from sensorimotor.tasks.context_models import _InnerOutputs, _most_accurate

    ds, data = _data()
    classes = np.array(sorted(ds.object_names), dtype=object)
    res = run_context_fold(data, target="object", fold=0, classes=classes, classifier="knn",
                           classifier_params={"k": "auto"}, seed=0)  # fmt: skip
    assert res.selected["k"] <= 18  # 9 objects x 2 trials in the smallest inner training fold
    good = np.array([[0.9, 0.1], [0.6, 0.4], [0.6, 0.4]])  # two of three right
    sure = np.array([[1.0, 0.0], [1.0, 0.0], [1.0, 0.0]])  # the same two, the wrong one certain
    wrong = good[:, ::-1]
    truth = np.array([0, 1, 0])  # the codes of y in classes ("a", "b")

    def outputs(p: np.ndarray) -> _InnerOutputs:
        return _InnerOutputs(p.argmax(axis=1), p[np.arange(3), truth], p)

    assert _most_accurate([outputs(wrong), outputs(good)], truth) == 1
    assert _most_accurate([outputs(sure), outputs(good)], truth) == 1  # a tie in accuracy: the lower log-loss
    assert _most_accurate([outputs(good), outputs(good)], truth) == 0  # then the first


@pytest.mark.parametrize(("classifier", "params"), [("logreg", {"C": "auto"}), ("knn", {"k": 3})])
def test_kept_rows_hold_the_same_outputs_and_change_no_choice(classifier: str, params: dict) -> None:
    # keep bounds which training rows' out-of-fold outputs are returned: they are those rows'
    # outputs of the full run, and the selection, reliability and test outputs are unchanged.
    ds, data = _data()
    classes = np.array(sorted(ds.object_names), dtype=object)
    kwargs = dict(target="object", fold=2, classes=classes, classifier=classifier, classifier_params=params, seed=0)
    full = run_context_fold(data, **kwargs)
    keep = np.arange(data.X.shape[0]) % 3 == 1
    part = run_context_fold(data, keep=keep, **kwargs)
    assert part.selected == full.selected and part.reliability == full.reliability
    np.testing.assert_array_equal(part.proba, full.proba)
    np.testing.assert_array_equal(part.train_rows, full.train_rows[keep[full.train_rows]])
    assert 0 < part.train_rows.size < full.train_rows.size
    np.testing.assert_array_equal(part.oof_proba, full.oof_proba[keep[full.train_rows]])
    none = run_context_fold(data, keep=np.zeros_like(keep), **kwargs)
    assert none.oof_proba.shape == (0, classes.shape[0]) and none.reliability == full.reliability


def test_stream_features_hold_one_stream_at_a_time(tmp_path, monkeypatch) -> None:
    # A stored context of streams is featurised as each stream is read: the streams read
    # before it are no longer held (a list of the context's streams would keep them all).
    import gc
    import weakref

    from sensorimotor.data.store import open_dataset, save_dataset
    from sensorimotor.tasks import context_models

    ds = open_dataset(save_dataset(make_synthetic_dataset(behaviors=("lift",), n_trials=3, seed=4), tmp_path / "ds"))
    alive: list[weakref.ref[np.ndarray]] = []
    held: list[int] = []
    featurise = context_models.stream_features

    def counted(samples: np.ndarray, rate: float | None, *, n_bins: int = 10) -> np.ndarray:
        gc.collect()
        alive.append(weakref.ref(samples))
        held.append(sum(r() is not None for r in alive))
        return featurise(samples, rate, n_bins=n_bins)

    monkeypatch.setattr(context_models, "stream_features", counted)
    data = context_features(ds, "lift", "torque", n_bins=5)
    assert len(held) == len(data) > 3 and max(held) == 1
    monkeypatch.undo()
    np.testing.assert_array_equal(data.X, context_features(ds, "lift", "torque", n_bins=5).X)


def _walked_counts(splitter, data, codes, n_classes):  # type: ignore[no-untyped-def]
    """What fold_counts counts, by walking every outer and inner fold's index arrays."""
    from sensorimotor.errors import SensorimotorError
    from sensorimotor.tasks.context_models import select_rows

    outer, inner, tested = [], [], []
    for train, _ in splitter.split_context(data):
        outer.append(np.bincount(codes[train], minlength=n_classes))
        try:
            folds = list(splitter.split_context(select_rows(data, train)))
        except SensorimotorError:
            folds = []
        parts = [np.bincount(codes[train][a], minlength=n_classes) for a, _ in folds]
        inner.append(np.array(parts).reshape(-1, n_classes))
        tested.append(np.array([b.size > 0 for _, b in folds], dtype=bool))
    return np.array(outer), inner, tested



@pytest.mark.parametrize(
    ("target", "max_folds", "layout"),
    [
        ("object", None, (2, 3, 5)),
        ("object", 3, (3, 2, 7)),
        ("object", 2, (2, 2, 2)),  # each training part has one trial: no inner folds
        ("category", None, (3, 3, 2)),
        ("category", 2, (2, 5, 2)),
        ("category", 4, (3, 3, 2)),  # more folds than objects: folds that test on nothing
    ],
)
def test_fold_counts_are_what_a_walk_over_the_folds_counts(target: str, max_folds: int | None, layout) -> None:
    from sensorimotor.tasks.context_models import ProtocolSplitter, class_codes, fold_counts, select_rows

    n_cat, per_cat, n_trials = layout
    ds = make_synthetic_dataset(n_categories=n_cat, objects_per_category=per_cat, behaviors=("lift",),
                                n_trials=n_trials, seed=7)  # fmt: skip
    rng = np.random.default_rng(0)
    data = ds.context("lift", "audio", kind="labels")
    keep = rng.permutation(len(data))[:-2]  # uneven classes, and groups first seen out of their order
    data = select_rows(data, keep)
    splitter = ProtocolSplitter(target, max_folds)
    codes = class_codes(data, target)
    got = fold_counts(splitter, data, codes)
    outer, inner, tested = _walked_counts(splitter, data, codes, int(codes.max()) + 1)
    np.testing.assert_array_equal(got.outer, outer)
    assert len(got.inner) == len(inner) == len(outer)
    for a, b, ta, tb in zip(got.inner, inner, got.inner_tested, tested, strict=True):
        np.testing.assert_array_equal(a, b)
        np.testing.assert_array_equal(ta, tb)
