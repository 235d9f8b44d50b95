"""higy2016's modality combination strategies over RLS."""

from __future__ import annotations

import numpy as np
import pytest
from sklearn.base import clone

from sensorimotor.errors import InvalidOptionError, SensorimotorError
from sensorimotor.fusion.coupling import one_vs_one_pairs
from sensorimotor.fusion.strategies import (
    SCORE_STRATEGIES,
    STRATEGIES,
    ModalityFusionClassifier,
    ModalityScorer,
    fit_platt,
    loo_class_scores,
    scorer_kind,
    second_layer_features,
)
from sensorimotor.models.rls import RLSClassifier

#: Cheap grids: the tests check the combination, not RLS' parameter search.
FAST = {"n_sigmas": 6, "n_lambdas": 8}
#: Modality m cannot tell CONFUSED[m] apart; every other pair it separates.
CONFUSED = [(0, 1), (2, 3), (0, 2)]


def make_modalities(
    rng: np.random.Generator, n_per_class: int, sep: float = 4.0
) -> tuple[list[np.ndarray], np.ndarray]:
    """Four classes; three 4-D modalities, each confusing a different pair of classes."""
    T = 4
    y = np.repeat(np.arange(T), n_per_class)
    Xs = []
    for a, b in CONFUSED:
        centres = sep * np.eye(T)
        centres[b] = centres[a]
        Xs.append(centres[y] + rng.normal(size=(y.size, T)))
    return Xs, y


@pytest.fixture(scope="module")
def data() -> tuple[list[np.ndarray], np.ndarray, list[np.ndarray], np.ndarray]:
    rng = np.random.default_rng(0)
    Xtr, ytr = make_modalities(rng, 12)
    Xte, yte = make_modalities(rng, 10)
    return Xtr, ytr, Xte, yte


def test_names() -> None:
    assert STRATEGIES == (
        "concatenation",
        "averaging",
        "hierarchical-multiclass",
        "hierarchical-binary",
        "binary-sign",
        "pairwise-coupling",
    )
    assert set(SCORE_STRATEGIES) == set(STRATEGIES) - {"concatenation"}
    assert [scorer_kind(s) for s in STRATEGIES] == [None, "multiclass", "multiclass"] + ["pairwise"] * 3
    with pytest.raises(InvalidOptionError, match="binary-sign"):
        ModalityFusionClassifier("stacking").fit([np.zeros((4, 1))], [0, 0, 1, 1])


def test_fusion_beats_every_single_modality(data: tuple) -> None:
    Xtr, ytr, Xte, yte = data
    singles = [ModalityFusionClassifier("averaging", **FAST).fit([Xtr[m]], ytr).score([Xte[m]], yte) for m in range(3)]
    # Each modality confuses one pair: at best 75% of the rows.
    assert max(singles) <= 0.85
    for strategy in STRATEGIES:
        clf = ModalityFusionClassifier(strategy, **FAST).fit(Xtr, ytr)
        acc = clf.score(Xte, yte)
        assert acc >= max(singles) + 0.1, (strategy, acc, singles)
        if strategy != "averaging":  # averaging trusts uncalibrated score scales (higy2016 Fig. 6)
            assert acc >= 0.95, (strategy, acc)
        scores = clf.decision_function(Xte)
        assert scores.shape == (yte.size, 4)
        assert np.array_equal(clf.predict(Xte), clf.classes_[scores.argmax(axis=1)])


def test_loo_scores_are_leave_one_out_refits() -> None:
    rng = np.random.default_rng(1)
    X = rng.normal(size=(14, 3))
    y = np.repeat([0, 1, 2], [5, 5, 4])
    X[y == 1] += 2.0
    for kernel in ("rbf", "linear"):
        model = RLSClassifier(kernel, **FAST).fit(X, y)
        loo = loo_class_scores(model, X, y)
        n = X.shape[0]
        for i in (0, 6, 13):
            keep = np.arange(n) != i
            # The reduced problem keeps the regulariser n * lambda (GURLS): lambda' = lambda n / (n - 1).
            kw = {"sigmas": [model.sigma_]} if kernel == "rbf" else {}
            refit = RLSClassifier(kernel, lambdas=[model.lambda_ * n / (n - 1)], **kw).fit(X[keep], y[keep])
            assert np.allclose(loo[i], refit.decision_function(X[i : i + 1])[0], atol=1e-8)


def test_pairwise_scorer_training_scores_are_out_of_sample(data: tuple) -> None:
    Xtr, ytr, _, _ = data
    sc = ModalityScorer("pairwise", **FAST).fit(Xtr[0], ytr)
    assert sc.pairs_ == one_vs_one_pairs(4) and sc.n_outputs_ == 6
    assert sc.train_scores_.shape == (ytr.size, 6)
    fitted = sc.decision_function(Xtr[0])
    for p, (i, j) in enumerate(sc.pairs_):
        other = (ytr != i) & (ytr != j)
        # rows the pair classifier never saw: its ordinary scores
        assert np.allclose(sc.train_scores_[other, p], fitted[other, p])
        own = ~other
        # its own rows: leave-one-out scores, less confident than the fitted ones
        sign = np.where(ytr[own] == i, 1.0, -1.0)
        assert (sign * sc.train_scores_[own, p]).mean() < (sign * fitted[own, p]).mean()
    assert sc.pair_counts_[0, 1] == 24 and sc.pair_counts_[2, 2] == 0


def test_inner_cv_and_fitted_training_scores(data: tuple) -> None:
    Xtr, ytr, Xte, yte = data
    loo = ModalityScorer("multiclass", **FAST).fit(Xtr[1], ytr)
    cv = ModalityScorer("multiclass", train_scores="cv", n_inner_folds=3, random_state=0, **FAST).fit(Xtr[1], ytr)
    fitted = ModalityScorer("multiclass", train_scores="fitted", **FAST).fit(Xtr[1], ytr)
    assert np.allclose(fitted.train_scores_, fitted.decision_function(Xtr[1]))
    assert cv.train_scores_.shape == loo.train_scores_.shape == (ytr.size, 4)

    def margin(s: np.ndarray) -> float:
        return float(s[np.arange(ytr.size), ytr].mean())

    assert margin(fitted.train_scores_) > margin(loo.train_scores_)
    assert margin(fitted.train_scores_) > margin(cv.train_scores_)
    acc = ModalityFusionClassifier("binary-sign", train_scores="cv", random_state=0, **FAST).fit(Xtr, ytr)
    assert acc.score(Xte, yte) >= 0.9


def test_shared_scorers_and_precomputed_scores_give_the_same_model(data: tuple) -> None:
    Xtr, ytr, Xte, _ = data
    for strategy in SCORE_STRATEGIES:
        plain = ModalityFusionClassifier(strategy, **FAST).fit(Xtr, ytr)
        template = plain.make_scorer()
        scorers = [clone(template).fit(X, ytr) for X in Xtr]
        shared = ModalityFusionClassifier(strategy, **FAST).fit(Xtr, ytr, scorers=scorers)
        assert np.allclose(plain.decision_function(Xte), shared.decision_function(Xte))
        pre = ModalityFusionClassifier(strategy, **FAST).fit_from_scores([s.train_scores_ for s in scorers], ytr)
        test_scores = [s.decision_function(X) for s, X in zip(scorers, Xte, strict=True)]
        assert np.allclose(pre.decision_function_from_scores(test_scores), plain.decision_function(Xte))
        assert np.array_equal(pre.predict_from_scores(test_scores), plain.predict(Xte))
    wrong = [ModalityScorer("multiclass", **FAST).fit(X, ytr) for X in Xtr]
    with pytest.raises(SensorimotorError, match="pairwise scorer"):
        ModalityFusionClassifier("binary-sign", **FAST).fit(Xtr, ytr, scorers=wrong)
    with pytest.raises(SensorimotorError, match="needs the features"):
        ModalityFusionClassifier("concatenation").fit_from_scores([s.train_scores_ for s in wrong], ytr)


def test_second_layer_inputs_and_coupled_probabilities(data: tuple) -> None:
    Xtr, ytr, Xte, _ = data
    a, b = np.array([[0.5, -2.0]]), np.array([[0.0, 3.0, -1.0]])
    assert second_layer_features([a, b], "binary-sign").tolist() == [[1.0, -1.0, 0.0, 1.0, -1.0]]
    assert second_layer_features([a, b], "hierarchical-binary").shape == (1, 5)
    clf = ModalityFusionClassifier("binary-sign", **FAST).fit(Xtr, ytr)
    assert clf.second_ is not None and clf.second_.n_features_in_ == 3 * 6
    pc = ModalityFusionClassifier("pairwise-coupling", **FAST).fit(Xtr, ytr)
    p = pc.decision_function(Xte)
    assert np.allclose(p.sum(axis=1), 1.0) and (p >= 0).all()
    assert pc.platt_.shape == (3, 6, 2)
    # a separating pair classifier gets a steep sigmoid: larger scores, more probable first class
    assert (pc.platt_[1, one_vs_one_pairs(4).index((0, 1)), 0]) < -1.0
    wlw = ModalityFusionClassifier("pairwise-coupling", coupling="wu-lin-weng", **FAST).fit(Xtr, ytr)
    assert np.allclose(wlw.decision_function(Xte).sum(axis=1), 1.0)


def test_fit_platt_recovers_a_sigmoid() -> None:
    rng = np.random.default_rng(2)
    s = rng.normal(scale=2.0, size=4000)
    positive = rng.uniform(size=s.size) < 1 / (1 + np.exp(-1.5 * s + 0.5))
    a, b = fit_platt(s, positive)
    assert a == pytest.approx(-1.5, abs=0.15) and b == pytest.approx(0.5, abs=0.15)
    with pytest.raises(SensorimotorError, match="length"):
        fit_platt(s, positive[:-1])


def test_two_classes_and_checks() -> None:
    rng = np.random.default_rng(3)
    y = np.repeat(np.array(["cup", "box"]), 8)
    Xs = [rng.normal(size=(16, 2)) + (y == "cup")[:, None] * 3.0, rng.normal(size=(16, 3))]
    for strategy in STRATEGIES:
        clf = ModalityFusionClassifier(strategy, **FAST).fit(Xs, y)
        assert clf.decision_function(Xs).shape == (16, 2)
        assert clf.score(Xs, y) >= 0.9
        assert set(clf.predict(Xs)) <= {"cup", "box"}
    with pytest.raises(SensorimotorError, match="same rows"):
        ModalityFusionClassifier().fit([Xs[0], Xs[1][:-1]], y)
    with pytest.raises(SensorimotorError, match="modalities"):
        clf.predict(Xs[:1])
    with pytest.raises(SensorimotorError, match="list"):
        ModalityFusionClassifier().fit(Xs[0], y)
    with pytest.raises(SensorimotorError, match="at least 2 rows"):
        ModalityScorer().fit(Xs[0][:9], [*y[:8].tolist(), "lid"])
    with pytest.raises(InvalidOptionError, match="loo"):
        ModalityScorer(train_scores="oob").fit(Xs[0], y)


def test_batched_rbf_pairs_equal_one_fit_per_pair() -> None:
    # Unequal classes: pairs of 3 sizes, so several batches; scores as the per-pair loop gives them.
    rng = np.random.default_rng(5)
    sizes = {"a": 5, "b": 7, "c": 7, "d": 9}
    y = np.concatenate([[k] * n for k, n in sizes.items()])
    X = rng.normal(size=(y.size, 3)) + np.searchsorted(sorted(sizes), y)[:, None] * 0.7
    sc = ModalityScorer("pairwise", **FAST).fit(X, y)
    assert sc.batches_ is not None and len(sc.batches_) == 3
    query = rng.normal(size=(5, 3))
    got = sc.decision_function(query)
    codes = np.searchsorted(sc.classes_, y)
    for p, (i, j) in enumerate(sc.pairs_):
        rows = (codes == i) | (codes == j)
        ref = RLSClassifier("rbf", **FAST).fit(X[rows], codes[rows])
        assert sc.models_[p].lambda_ == pytest.approx(ref.lambda_, rel=1e-10)
        assert np.allclose(got[:, p], -ref.decision_function(query), atol=1e-9)
        assert np.allclose(sc.train_scores_[~rows, p], -ref.decision_function(X[~rows]), atol=1e-9)
        loo = loo_class_scores(ref, X[rows], (codes[rows] == j).astype(np.int64))
        assert np.allclose(sc.train_scores_[rows, p], 0.5 * (loo[:, 0] - loo[:, 1]), atol=1e-9)


def test_scores_follow_the_fitted_strategy_after_set_params(data: tuple) -> None:
    Xtr, ytr, Xte, _ = data
    for strategy, other in [("averaging", "hierarchical-multiclass"), ("pairwise-coupling", "binary-sign")]:
        clf = ModalityFusionClassifier(strategy, **FAST).fit(Xtr, ytr)
        before = clf.decision_function(Xte)
        clf.set_params(strategy=other)
        assert clf.strategy_ == strategy and np.array_equal(clf.decision_function(Xte), before), strategy
