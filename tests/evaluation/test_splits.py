"""Splitters: trial folds, object folds within categories, category draws."""

from __future__ import annotations

import numpy as np
import pytest
from sklearn.model_selection import cross_val_score
from sklearn.neighbors import KNeighborsClassifier

from sensorimotor.data.synthetic import make_synthetic_dataset
from sensorimotor.errors import SensorimotorError
from sensorimotor.evaluation.splits import CategorySplitter, ObjectFoldSplitter, TrialFoldSplitter


@pytest.fixture
def ctx():
    ds = make_synthetic_dataset(n_categories=4, objects_per_category=5, behaviors=("lift",), n_trials=5)
    return ds.context("lift", "audio")


def test_trial_fold_holds_trial_k_of_every_object(ctx) -> None:
    folds = list(TrialFoldSplitter().split_context(ctx))
    assert len(folds) == 5
    for k, (train, test) in enumerate(folds):
        assert set(ctx.trials[test]) == {k + 1}
        assert sorted(ctx.objects[test]) == sorted(set(ctx.objects))
        assert np.intersect1d(train, test).size == 0
        assert train.size + test.size == len(ctx)


def test_trial_fold_groups_trials(ctx) -> None:
    folds = list(TrialFoldSplitter(n_splits=2).split(ctx.ids, groups=ctx.trials))
    assert [sorted(set(ctx.trials[t])) for _, t in folds] == [[1, 3, 5], [2, 4]]
    a = [t.tolist() for _, t in TrialFoldSplitter(n_splits=2, shuffle=True, random_state=3).split_context(ctx)]
    b = [t.tolist() for _, t in TrialFoldSplitter(n_splits=2, shuffle=True, random_state=3).split_context(ctx)]
    assert a == b
    with pytest.raises(SensorimotorError, match="folds"):
        list(TrialFoldSplitter(n_splits=9).split_context(ctx))


def test_object_fold_holds_object_k_of_every_category(ctx) -> None:
    splitter = ObjectFoldSplitter()
    assert splitter.get_n_splits(objects=ctx.objects, categories=ctx.categories) == 5
    for k, (train, test) in enumerate(splitter.split_context(ctx)):
        objs = set(ctx.objects[test])
        assert objs == {f"c{c}_o{k}" for c in range(4)}
        assert len(test) == 4 * 5
        assert not objs & set(ctx.objects[train])


def test_object_fold_shuffle_is_seeded(ctx) -> None:
    def tests(seed: int) -> list[list[int]]:
        return [t.tolist() for _, t in ObjectFoldSplitter(shuffle=True, random_state=seed).split_context(ctx)]

    assert tests(1) == tests(1)
    assert tests(1) != tests(2)
    for _, test in ObjectFoldSplitter(shuffle=True, random_state=1).split_context(ctx):
        assert sorted(set(ctx.categories[test])) == ["c0", "c1", "c2", "c3"]


def test_object_fold_rejects_object_in_two_categories() -> None:
    with pytest.raises(SensorimotorError, match="categories"):
        list(ObjectFoldSplitter().split(objects=["a", "a", "b"], categories=["x", "y", "x"]))


def test_category_split(ctx) -> None:
    splitter = CategorySplitter(n_held_out=1, n_repeats=6, random_state=0)
    draws = splitter.draws(ctx.categories)
    assert len(draws) == 6 and all(len(d.held_out) == 1 and len(d.shared) == 3 for d in draws)
    assert draws == CategorySplitter(n_held_out=1, n_repeats=6, random_state=0).draws(ctx.categories)
    for (shared, held), d in zip(splitter.split_context(ctx), draws, strict=True):
        assert set(ctx.categories[held]) == set(d.held_out)
        assert set(ctx.categories[shared]) == set(d.shared)
    with pytest.raises(SensorimotorError):
        CategorySplitter(n_held_out=4).draws(ctx.categories)


def test_works_with_scikit_learn(ctx) -> None:
    y = ctx.labels("category")
    scores = cross_val_score(KNeighborsClassifier(3), ctx.X, y, cv=list(ObjectFoldSplitter().split_context(ctx)))
    assert scores.shape == (5,)
    scores = cross_val_score(KNeighborsClassifier(3), ctx.X, ctx.objects, groups=ctx.trials, cv=TrialFoldSplitter())
    assert scores.mean() > 0.2  # objects differ by offsets: well above chance (0.05)


@pytest.mark.realdata
def test_object_fold_on_cy101(shared_data) -> None:
    from sensorimotor.data.importers import load_source

    ds = load_source("cy101-bins", shared_data / "cy101-tatiya-bins")
    for b, m in ds.contexts():
        c = ds.context(b, m)
        folds = list(ObjectFoldSplitter().split_context(c))
        assert len(folds) == 5
        assert all(len(test) == 100 and len(train) == 400 for train, test in folds)
        for _, test in folds:
            assert sorted(set(c.categories[test])) == sorted(set(c.categories))
