"""MiniRocket features of stream contexts: the panel, and one fold's featurizer fitted on its training rows."""

from __future__ import annotations

from dataclasses import replace
from typing import Any

import numpy as np
import pytest

from sensorimotor.data.synthetic import make_synthetic_dataset
from sensorimotor.errors import InvalidOptionError
from sensorimotor.tasks.context_models import (
    MINIROCKET_SERIES,
    context_features,
    fold_features,
    fold_rows,
    protocol_splitter,
    run_context_fold,
    stream_row,
)

# 84 kernels (MiniRocket's fewest) keep the classifiers fast; the path is the same (tests/conftest.py).
pytestmark = pytest.mark.usefixtures("few_minirocket_kernels")


def test_a_stream_context_holds_its_panel_and_a_feature_context_its_features() -> None:
    ds = make_synthetic_dataset(features=True, n_channels=2, n_timepoints=30, seed=2)
    panel = context_features(ds, "lift", "torque", features="minirocket")
    assert panel.X is not None and panel.X.shape == (len(panel), 2, MINIROCKET_SERIES["length"])
    stream = ds.context("lift", "torque", kind="streams").streams[0]  # type: ignore[index]
    np.testing.assert_array_equal(stream_row(stream, 500.0, features="minirocket"), panel.X[0])
    own = context_features(ds, "lift", "audio", features="minirocket")
    assert own.X is not None and own.X.ndim == 2
    assert fold_features(own, rate=None, train_rows=np.arange(3), seed=0) == (own, None)
    with pytest.raises(InvalidOptionError, match="'binned', 'minirocket'"):
        context_features(ds, "lift", "torque", features="rocket")
    with pytest.raises(InvalidOptionError):
        stream_row(stream, 500.0, features="rocket")


def test_the_featurizer_of_a_fold_sees_only_its_training_rows(sktime: Any) -> None:
    ds = make_synthetic_dataset(features=False, n_categories=2, objects_per_category=2, n_trials=3, seed=1)
    data = context_features(ds, "lift", "torque", features="minirocket")
    splitter = protocol_splitter("object")
    train, test = fold_rows(data, splitter, 0)
    classes = np.array(sorted(ds.object_names), dtype=object)
    kwargs: dict[str, Any] = dict(target="object", fold=0, classes=classes, classifier="logreg",
                                  classifier_params={"C": "auto"}, seed=0, splitter=splitter)  # fmt: skip

    def fold(panel_data: Any) -> Any:
        featured, featurizer = fold_features(panel_data, rate=500.0, train_rows=train, seed=7)
        assert featurizer is not None and featured.X.shape == (len(data), featurizer.n_features_out_)
        return run_context_fold(featured, **kwargs), featured

    first, featured = fold(data)
    assert first.proba.shape == (test.size, classes.size) and np.isfinite(first.reliability)
    # The test rows' streams scrambled: the training part (its features, the inner folds'
    # outputs, the reliability, the chosen C) is as it was; only the test predictions change.
    X = data.X.copy()  # type: ignore[union-attr]
    X[test] = np.random.default_rng(0).normal(scale=50.0, size=X[test].shape)
    again, refeatured = fold(replace(data, X=X))
    np.testing.assert_array_equal(refeatured.X[train], featured.X[train])
    np.testing.assert_array_equal(again.oof_proba, first.oof_proba)
    assert again.reliability == first.reliability and again.selected == first.selected
    assert not np.array_equal(again.proba, first.proba)
    # The seed is the unit's: another gives other kernels.
    other, _ = fold_features(data, rate=500.0, train_rows=train, seed=8)
    assert not np.array_equal(other.X, featured.X)


def test_a_panel_is_refused_where_features_are_expected(sktime: Any) -> None:
    ds = make_synthetic_dataset(features=False, seed=1)
    data = context_features(ds, "lift", "torque", features="minirocket")
    classes = np.array(sorted(ds.object_names), dtype=object)
    with pytest.raises(Exception, match="fold_features"):
        run_context_fold(data, target="object", fold=0, classes=classes, classifier="logreg",
                         classifier_params={"C": 1.0}, seed=0)  # fmt: skip
