"""Order grounding: kNN counts, series distances, series sampling, recognition and insertion."""

from __future__ import annotations

import itertools

import numpy as np
import pytest

from sensorimotor.errors import InvalidOptionError, SensorimotorError
from sensorimotor.tasks.ordering import (
    count_increasing_series,
    discover_order,
    insert_object,
    insert_objects,
    insertion_candidates,
    is_negative_series,
    knn_count_similarity,
    make_order_classifier,
    recognition_accuracy,
    sample_series,
    series_distances,
    spearman_by_context,
)


def test_knn_counts_only_other_objects_trials() -> None:
    # objects a, b on a line near each other, c far away; two trials each
    X = np.array([[0.0], [0.1], [1.0], [1.1], [10.0], [10.1]])
    objects = ["a", "a", "b", "b", "c", "c"]
    R = knn_count_similarity(X, objects, ["a", "b", "c", "d"], k=2)
    assert R.shape == (4, 4) and np.all(np.diag(R) == 0)
    # every trial of a finds both trials of b and vice versa; c's trials find b's (the nearest other object)
    assert R[0].tolist() == [0, 4, 0, 0] and R[1].tolist() == [4, 0, 0, 0] and R[2].tolist() == [0, 4, 0, 0]
    assert R[3].sum() == 0  # d has no trials
    with pytest.raises(SensorimotorError, match="not in object_names"):
        knn_count_similarity(X, objects, ["a", "b"], k=2)


def brute_distance(series: list[int], positions: np.ndarray) -> float:
    """The paper's d(S_n, S_n^c) written out pair by pair."""
    L = len(series)
    own = {o: i for i, o in enumerate(series)}
    present = [o for o in series if positions[o] >= 0]
    distinct = sorted({int(positions[o]) for o in present})
    rank = {o: distinct.index(int(positions[o])) for o in present}
    total = 0.0
    for i, j in itertools.product(series, series):
        h_c = (rank[i] - rank[j]) / len(distinct) if i in rank and j in rank else 0.0
        total += abs((own[i] - own[j]) / L - h_c)
    return total


def test_series_distance_matches_the_definition() -> None:
    rng = np.random.default_rng(0)
    positions = np.stack([rng.integers(0, 4, 9), np.arange(9), np.arange(9)[::-1], rng.integers(-1, 3, 9)])
    series = np.stack([rng.choice(9, 5, replace=False) for _ in range(20)])
    D = series_distances(series, positions)
    assert D.shape == (20, 4)
    for n, c in itertools.product(range(20), range(4)):
        assert D[n, c] == pytest.approx(brute_distance(series[n].tolist(), positions[c]))
    # an increasing series is at distance 0 from an order that agrees with it
    up = np.array([[1, 3, 4, 6, 8]])
    assert series_distances(up, positions[1:2])[0, 0] == 0.0
    assert series_distances(up, positions[2:3])[0, 0] > 0.0


def test_series_sampling_follows_the_threshold() -> None:
    values = np.array([1.0, 2.0, 3.5, 4.0, 6.0, 7.5, np.nan, 9.0])
    # brute force count of increasing 3-series with steps > 1.2
    ok = [
        s
        for s in itertools.permutations(range(8), 3)
        if all(values[b] - values[a] > 1.2 for a, b in itertools.pairwise(s))
    ]
    assert count_increasing_series(values, 3, 1.2) == len(ok)
    rng = np.random.default_rng(3)
    series, y, distinct = sample_series(values, n_positive=10, n_negative=10, length=3, threshold=1.2, rng=rng)
    assert series.shape == (20, 3) and y.tolist() == [1] * 10 + [0] * 10
    for s, label in zip(series, y, strict=True):
        v = values[s]
        assert np.all(np.isfinite(v)) and len(set(s.tolist())) == 3
        assert np.all(np.diff(v) > 1.2) if label else is_negative_series(v)
    assert distinct and len({tuple(s) for s in series.tolist()}) == 20
    # exclusion and too-high thresholds
    again, _, _ = sample_series(
        values,
        n_positive=5,
        n_negative=0,
        length=3,
        threshold=1.2,
        rng=rng,
        exclude={tuple(s) for s in series[:10].tolist()},
    )
    assert not {tuple(s) for s in again.tolist()} & {tuple(s) for s in series[:10].tolist()}
    with pytest.raises(SensorimotorError, match="lower the threshold"):
        sample_series(values, n_positive=1, n_negative=0, length=5, threshold=3.0, rng=rng)
    # uniform over the positive series: each of the few 4-series at threshold 1.2 appears
    few = [
        s
        for s in itertools.permutations(range(8), 4)
        if all(values[b] - values[a] > 1.2 for a, b in itertools.pairwise(s))
    ]
    got, _, _ = sample_series(values, n_positive=200, n_negative=0, length=4, threshold=1.2, rng=rng, max_tries=1)
    assert {tuple(s) for s in got.tolist()} == set(few)


def test_recognition_and_insertion_on_an_informative_context() -> None:
    # one context orders the objects by the property, one is random: trees find the first
    rng = np.random.default_rng(1)
    values = np.arange(20, dtype=float)
    positions = np.stack([np.arange(20) // 2, rng.permutation(20)])
    series, y, _ = sample_series(values, n_positive=40, n_negative=40, length=5, threshold=1.5, rng=rng)
    X = series_distances(series, positions)
    clfs = {n: make_order_classifier(n) for n in ("knn", "svm", "tree")}
    acc = recognition_accuracy(X, y, clfs, n_folds=5, random_state=0)
    assert set(acc) == {"knn", "svm", "tree"}
    assert acc["tree"] >= 0.9 and acc["svm"] >= 0.9
    tree = make_order_classifier("tree").fit(X, y)
    assert tree.feature_importances_[0] > tree.feature_importances_[1]
    # insertion into increasing series: the right slot (or a neighbour) most of the time
    full, _, _ = sample_series(values, n_positive=30, n_negative=0, length=5, threshold=1.5, rng=rng)
    removed = rng.integers(0, 5, 30)
    rest = np.stack([np.delete(s, p) for s, p in zip(full, removed, strict=True)])
    slots, probs = insert_objects(rest, full[np.arange(30), removed], positions, [tree], rng)
    assert probs.shape == (30, 1, 5) and np.all((probs >= 0) & (probs <= 1))
    assert np.mean(np.abs(slots - removed) <= 1) >= 0.8
    slot, p1 = insert_object(rest[0], int(full[0, removed[0]]), positions, [tree], rng)
    assert 0 <= slot <= 4 and p1.shape == (1, 5)
    assert insertion_candidates(np.array([5, 6]), 9).tolist() == [[9, 5, 6], [5, 9, 6], [5, 6, 9]]


def test_discovery_and_spearman() -> None:
    idx = np.arange(12)
    R = np.exp(-np.abs(idx[:, None] - idx[None, :]) / 2.0)
    present = idx != 5
    for method in ("structural", "spectral"):
        pos, _ = discover_order(R, method=method, present=present)
        assert pos[5] == -1 and np.all(pos[present] >= 0)
        rho = spearman_by_context(pos[None, :], idx.astype(float))[0]
        assert abs(rho) > 0.99
    assert np.isnan(spearman_by_context(np.zeros((1, 12), dtype=np.int64), idx.astype(float))[0])
    with pytest.raises(InvalidOptionError, match="method"):
        discover_order(R, method="tree")
    with pytest.raises(InvalidOptionError, match="classifier"):
        make_order_classifier("forest")
