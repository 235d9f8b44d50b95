"""Fit detection: labels, segments, Isomap's residual variance, the detectors, clustering and streaming."""

from __future__ import annotations

import numpy as np
import pytest

from sensorimotor.errors import InvalidOptionError, SensorimotorError
from sensorimotor.features.correlation import frobenius_distances
from sensorimotor.tasks.fit_detection import (
    FIT,
    MIXED,
    NO_FIT,
    DetectorResult,
    StreamingResult,
    build_segments,
    cluster_segments,
    cross_validate_detector,
    detect_alarms,
    evaluate_streaming,
    held_out_shape,
    isomap_embedding,
    label_segments,
    make_synthetic_trials,
    resample_segments,
    residual_variance,
    score_alarms,
    trial_fold_indices,
    trial_folds,
)

# A separated fit cluster leaves the k-NN graph in pieces, which Isomap bridges (and says so).
pytestmark = [
    pytest.mark.filterwarnings("ignore:The number of connected components"),
    pytest.mark.filterwarnings("ignore::scipy.sparse.SparseEfficiencyWarning"),
]


@pytest.fixture(scope="module")
def trials() -> list:
    # 3 shapes x 3 holes x 2 trials at 50 Hz, 40 s each; the 6 matched trials enter in the first half.
    return make_synthetic_trials(2, rate=50.0, duration=40.0, seed=0)


def test_label_segments_rules() -> None:
    bounds = np.array([[0, 100], [50, 150], [100, 200]])
    assert label_segments(bounds, rate=10.0, entry_time=None).tolist() == [NO_FIT] * 3
    assert label_segments(bounds, rate=10.0, entry_time=10.0).tolist() == [NO_FIT, MIXED, FIT]
    assert label_segments(bounds, rate=10.0, entry_time=10.0, rule="majority").tolist() == [NO_FIT, FIT, FIT]
    assert label_segments(bounds, rate=10.0, entry_time=11.0, rule="majority").tolist() == [NO_FIT, NO_FIT, FIT]
    with pytest.raises(InvalidOptionError):
        label_segments(bounds, rate=10.0, entry_time=1.0, rule="any")


def test_build_segments(trials: list) -> None:
    segs = build_segments(trials, length=10.0, overlap=0.5)
    # 40 s: 7 segments per trial, minus the one or two containing an entry in matched trials.
    assert len(segs) + segs.n_mixed == 7 * len(trials)
    assert segs.features.shape == (len(segs), 21)
    assert set(np.unique(segs.labels)) == {FIT, NO_FIT}
    assert np.all(segs.blocks[segs.labels == FIT] == segs.holes[segs.labels == FIT])
    loose = build_segments(trials, rule="majority")
    assert loose.n_mixed == 0 and len(loose) == 7 * len(trials)


def test_residual_variance_falls_and_is_zero_for_a_flat_cloud() -> None:
    rng = np.random.default_rng(0)
    plane = np.column_stack([rng.uniform(0, 4, 150), rng.uniform(0, 2, 150), np.zeros(150)])
    d = np.sqrt(((plane[:, None] - plane[None]) ** 2).sum(-1))
    emb, geo = isomap_embedding(d, n_components=4, n_neighbors=12)
    rv = residual_variance(geo, emb, [1, 2, 3, 4])
    assert rv[1] > 0.02 and rv[2] < 0.01 and rv[3] <= rv[2] + 1e-6
    with pytest.raises(SensorimotorError):
        residual_variance(geo, emb, [5])
    with pytest.raises(SensorimotorError):
        isomap_embedding(d[:3, :3], n_components=4)


def test_detector_separates_fits_and_is_seeded(trials: list) -> None:
    segs = build_segments(trials)
    res, scores = cross_validate_detector(segs, model="logistic", n_folds=3, seed=1)
    assert res.auc > 0.95 and res.accuracy > 0.9 and len(res.fold_auc) == 3
    assert set(res.by_block) == {"circle", "cross", "hexagon"} and res.n_fit == int((segs.labels == FIT).sum())
    _, scores2 = cross_validate_detector(segs, model="logistic", n_folds=3, seed=1)
    np.testing.assert_array_equal(scores, scores2)
    assert DetectorResult.from_json(res.to_json()) == res
    iso, _ = cross_validate_detector(segs, model="knn", features="isomap", n_folds=3, seed=1, n_components=3)
    assert 0.0 <= iso.auc <= 1.0
    # Shuffled labels leave nothing to learn.
    rng = np.random.default_rng(5)
    shuffled = segs.subset(np.ones(len(segs), dtype=bool))
    object.__setattr__(shuffled, "labels", rng.permutation(segs.labels))
    chance, _ = cross_validate_detector(shuffled, model="logistic", n_folds=3, seed=1)
    assert chance.auc < 0.75
    with pytest.raises(InvalidOptionError):
        cross_validate_detector(segs, features="spectrum")


def test_folds_keep_trials_whole(trials: list) -> None:
    segs = build_segments(trials)
    fold = trial_folds(segs, 3, seed=0)
    for t in np.unique(segs.trial):
        assert len(np.unique(fold[segs.trial == t])) == 1
    folds = trial_fold_indices(trials, 3, seed=0)
    assert sorted(np.concatenate(folds).tolist()) == list(range(len(trials)))
    with pytest.raises(SensorimotorError):
        trial_fold_indices(trials, 7, seed=0)


def test_held_out_shape_and_clustering(trials: list) -> None:
    segs = build_segments(trials)
    held = held_out_shape(segs)
    assert set(held) == {"circle", "cross", "hexagon"} and all(v["auc"] > 0.9 for v in held.values())
    d = frobenius_distances(segs.matrices)
    for method in ("kmeans-isomap", "agglomerative"):
        c = cluster_segments(segs, method=method, distances=d, seed=0)
        assert sum(c["cluster_sizes"]) == len(segs) and -1.0 <= c["ari"] <= 1.0 and 0.0 <= c["purity"] <= 1.0
    with pytest.raises(InvalidOptionError):
        cluster_segments(segs, method="dbscan")


def test_alarms_and_their_scoring() -> None:
    times = np.arange(1.0, 11.0)
    scores = np.array([0.1, 0.9, 0.9, 0.9, 0.2, 0.9, 0.9, 0.9, 0.9, 0.1])
    alarms = detect_alarms(times, scores, threshold=0.5, consecutive=3)
    assert alarms.tolist() == [4.0, 8.0]
    assert detect_alarms(times, scores, threshold=0.5, consecutive=1).tolist() == [2.0, 6.0]
    assert score_alarms(times, alarms, 5.0) == (3.0, 1, 4.0, True)
    assert score_alarms(times, alarms, None) == (None, 2, 9.0, False)
    assert score_alarms(times, np.array([]), 12.0) == (None, 0, 9.0, False)
    with pytest.raises(SensorimotorError):
        detect_alarms(times, scores, threshold=0.5, consecutive=0)


def test_streaming_detects_entries_after_they_happen(trials: list) -> None:
    folds = trial_fold_indices(trials, 3, seed=0)
    every = np.arange(len(trials))
    results, traces = evaluate_streaming(
        trials, [np.setdiff1d(every, f) for f in folds], folds, window=10.0, hop=1.0, thresholds=(0.5, 0.99)
    )
    low, high = results
    assert low.n_entries == 6 and low.n_detected >= 5 and all(d >= 0 for d in low.delays)
    assert high.false_alarms <= low.false_alarms and high.non_fit_minutes == low.non_fit_minutes > 0
    assert low.median_delay < 12.0 and low.false_alarms_per_min < 1.0
    assert len(traces["trial"]) == len(trials) and StreamingResult.from_json(low.to_json()) == low


def test_resample_segments_by_bin_means_or_interpolation() -> None:
    stream = np.column_stack([np.arange(16.0), -np.arange(16.0)])
    bounds = np.array([[0, 8], [4, 12]])
    # 8 samples into 4 bins of 2: each bin's mean.
    out = resample_segments(stream, bounds, 4)
    assert out.shape == (2, 2, 4)
    np.testing.assert_allclose(out[0, 0], [0.5, 2.5, 4.5, 6.5])
    np.testing.assert_allclose(out[1, 1], [-4.5, -6.5, -8.5, -10.5])
    # Shorter than the length: linear interpolation, end samples kept.
    up = resample_segments(stream, np.array([[2, 5]]), 5)
    np.testing.assert_allclose(up[0, 0], [2.0, 2.5, 3.0, 3.5, 4.0])
    assert resample_segments(stream, np.empty((0, 2), dtype=np.int64), 4).shape == (0, 2, 4)
    with pytest.raises(SensorimotorError, match="at least 2"):
        resample_segments(stream, bounds, 1)


def test_build_segments_keeps_the_raw_windows_of_the_same_segments(trials: list) -> None:
    plain = build_segments(trials)
    raw = build_segments(trials, raw_length=50)
    assert plain.windows is None and raw.windows is not None and raw.windows.shape == (len(plain), 7, 50)
    np.testing.assert_array_equal(raw.labels, plain.labels)
    np.testing.assert_array_equal(raw.matrices, plain.matrices)
    # Trial 2 (circle in the cross hole) never enters: its first segment is its first 10 s, 500
    # samples into 50 bins of 10.
    assert trials[2].entry_time is None
    first = trials[2].stream[:500].reshape(50, 10, 7).mean(axis=1).T
    np.testing.assert_allclose(raw.windows[np.flatnonzero(raw.trial == 2)[0]], first)
    assert raw.subset(raw.labels == FIT).windows.shape[0] == int((raw.labels == FIT).sum())


def _peer_cv(segs, model: str, seed: int = 1):  # type: ignore[no-untyped-def]
    from threadpoolctl import threadpool_limits

    # One thread, as every experiment unit runs: two torch threads on a shared 2-core machine crawl.
    with threadpool_limits(1):
        return cross_validate_detector(
            segs, model=model, features="raw", n_folds=3, seed=seed, peer_options={"num_kernels": 84, "epochs": 3}
        )


def test_minirocket_detector_learns_and_is_seeded(trials: list) -> None:
    pytest.importorskip("sktime")
    segs = build_segments(trials, raw_length=64)
    res, scores = _peer_cv(segs, "minirocket")
    assert (res.model, res.features) == ("minirocket", "raw")
    assert res.auc > 0.95 and res.accuracy > 0.9 and set(res.by_block) == {"circle", "cross", "hexagon"}
    assert np.all((scores >= 0) & (scores <= 1))
    np.testing.assert_array_equal(_peer_cv(segs, "minirocket")[1], scores)


@pytest.mark.parametrize("model", ["minirocket", "cnn1d"])
def test_peers_are_scored_on_the_detectors_folds(model: str) -> None:
    pytest.importorskip("sktime" if model == "minirocket" else "torch")
    from sklearn.metrics import roc_auc_score

    # A weak coupling: per-fold AUCs differ, so other folds would give other fold AUCs.
    segs = build_segments(make_synthetic_trials(2, rate=50.0, duration=40.0, coupling=0.5, seed=0), raw_length=32)
    res, scores = _peer_cv(segs, model)
    y = segs.labels

    def per_fold(fold: np.ndarray) -> list[float]:
        return [float(roc_auc_score(y[fold == k], scores[fold == k])) for k in range(3)]

    assert per_fold(trial_folds(segs, 3, seed=1)) == pytest.approx(res.fold_auc)
    assert per_fold(trial_folds(segs, 3, seed=2)) != pytest.approx(res.fold_auc)
    logistic, _ = cross_validate_detector(segs, model="logistic", n_folds=3, seed=1)
    assert (res.n_fit, res.n_no_fit) == (logistic.n_fit, logistic.n_no_fit)
    np.testing.assert_array_equal(_peer_cv(segs, model)[1], scores)


def test_peer_options_that_disagree(trials: list) -> None:
    segs = build_segments(trials)
    with pytest.raises(SensorimotorError, match="raw_length"):
        cross_validate_detector(segs, model="minirocket", features="raw")
    raw = build_segments(trials, raw_length=16)
    with pytest.raises(InvalidOptionError, match="minirocket"):
        cross_validate_detector(raw, model="logistic", features="raw")
    with pytest.raises(InvalidOptionError, match="logistic"):
        cross_validate_detector(raw, model="cnn1d", features="correlation")
