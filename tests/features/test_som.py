"""SOMQuantizer: training, exact BMU mapping, token sequences, validation, serialisation."""

from __future__ import annotations

import json

import numpy as np
import pytest
from sklearn.exceptions import NotFittedError

from sensorimotor.errors import InvalidOptionError
from sensorimotor.features import som as som_module
from sensorimotor.features.som import SOMQuantizer, grid_distances


def _clusters(n: int = 600, n_features: int = 5, seed: int = 0) -> np.ndarray:
    """Gaussian mixture: 6 clusters of different spreads, offset from the origin."""
    rng = np.random.default_rng(seed)
    centres = rng.normal(0.0, 4.0, size=(6, n_features)) + 3.0
    labels = rng.integers(0, 6, size=n)
    spread = rng.uniform(0.3, 1.0, size=6)[labels, None]
    return centres[labels] + spread * rng.normal(size=(n, n_features))


def _plane(n: int = 1500, seed: int = 0) -> np.ndarray:
    """A smooth 2-D manifold (a gently curved sheet) in 3-D."""
    rng = np.random.default_rng(seed)
    uv = rng.uniform(0.0, 1.0, size=(n, 2))
    return np.column_stack([uv, 0.2 * np.sin(3.0 * uv[:, 0])])


def _exact_bmu(x: np.ndarray, weights: np.ndarray) -> np.ndarray:
    """Reference: float64 argmin of squared distances by explicit differences."""
    d2 = ((np.asarray(x, dtype=np.float64)[:, None, :] - weights[None, :, :]) ** 2).sum(axis=2)
    return d2.argmin(axis=1)


@pytest.fixture(scope="module")
def fitted() -> SOMQuantizer:
    return SOMQuantizer(n_rows=4, n_cols=3, random_state=0).fit(_clusters())


# ---------------------------------------------------------------------------- fit / predict


def test_fit_predict_shapes(fitted: SOMQuantizer) -> None:
    X = _clusters()
    assert fitted.weights_.shape == (12, 5) and fitted.weights_.dtype == np.float64
    assert fitted.grid_.shape == (12, 2)
    # node index = row * n_cols + col
    assert fitted.grid_[5].tolist() == [1, 2]
    assert fitted.grid_[11].tolist() == [3, 2]
    assert fitted.n_features_in_ == 5
    assert fitted.n_iter_ == 5
    tokens = fitted.predict(X)
    assert tokens.shape == (600,) and tokens.dtype == np.int64
    assert tokens.min() >= 0 and tokens.max() < 12
    assert np.isfinite(fitted.quantization_error_) and fitted.quantization_error_ > 0


def test_defaults_follow_the_paper() -> None:
    som = SOMQuantizer()
    params = (som.n_rows, som.n_cols, som.learning_rate, som.n_epochs, som.sample_fraction)
    assert params == (6, 6, 0.7, 5, 0.2)


def test_same_seed_same_weights() -> None:
    X = _clusters()
    a = SOMQuantizer(n_rows=3, n_cols=3, random_state=7).fit(X)
    b = SOMQuantizer(n_rows=3, n_cols=3, random_state=7).fit(X)
    assert np.array_equal(a.weights_, b.weights_)
    c = SOMQuantizer(n_rows=3, n_cols=3, random_state=np.random.RandomState(7)).fit(X)
    assert np.array_equal(a.weights_, c.weights_)


def test_different_seed_differs() -> None:
    X = _clusters()
    a = SOMQuantizer(n_rows=3, n_cols=3, random_state=1).fit(X)
    b = SOMQuantizer(n_rows=3, n_cols=3, random_state=2).fit(X)
    assert not np.allclose(a.weights_, b.weights_)


@pytest.mark.parametrize("init", ["pca", "random"])
def test_both_inits_train(init: str) -> None:
    X = _clusters()
    som = SOMQuantizer(n_rows=3, n_cols=3, init=init, sample_fraction=1.0, random_state=0).fit(X)
    assert som.quantization_error(X) < 0.8 * _untrained_qe(X, init)


def test_sample_fraction_respected() -> None:
    X = _clusters(n=1000)

    def drawn(**kw: float) -> int:
        return SOMQuantizer(n_rows=2, n_cols=2, random_state=0, **kw).fit(X).n_train_vectors_

    assert drawn() == 200
    assert drawn(sample_fraction=0.37) == 370
    assert drawn(sample_fraction=1.0) == 1000
    assert drawn(sample_fraction=1e-6) == 1  # at least one vector, however small the fraction


def test_sample_fraction_trains_on_a_subset() -> None:
    # Half the vectors sit in a far cluster: a map trained on a 1% sample of 2000 vectors
    # sees about 10 of them; its training error is on the sample, so it differs from the
    # error on all vectors, while with the full data the two agree.
    rng = np.random.default_rng(0)
    X = np.vstack([rng.normal(size=(1000, 2)), rng.normal(size=(1000, 2)) + 50.0])
    full = SOMQuantizer(n_rows=2, n_cols=2, sample_fraction=1.0, random_state=0).fit(X)
    assert full.quantization_error_ == pytest.approx(full.quantization_error(X))
    part = SOMQuantizer(n_rows=2, n_cols=2, sample_fraction=0.01, random_state=0).fit(X)
    assert part.n_train_vectors_ == 20
    assert part.quantization_error_ != pytest.approx(part.quantization_error(X), rel=1e-6)


def _untrained_qe(X: np.ndarray, init: str = "pca") -> float:
    # A learning rate of 1e-12 leaves the initial map in place.
    som = SOMQuantizer(
        n_rows=3, n_cols=3, init=init, learning_rate=1e-12, sample_fraction=1.0, random_state=0
    )
    return som.fit(X).quantization_error(X)


def test_quantization_error_decreases_against_untrained_map() -> None:
    X = _clusters()
    trained = SOMQuantizer(n_rows=3, n_cols=3, sample_fraction=1.0, random_state=0).fit(X)
    assert trained.quantization_error(X) < 0.6 * _untrained_qe(X)
    assert trained.quantization_error_ == pytest.approx(trained.quantization_error(X))


def test_topographic_error_low_on_smooth_manifold() -> None:
    X = _plane()
    som = SOMQuantizer(n_rows=5, n_cols=5, sample_fraction=1.0, random_state=0).fit(X)
    te = som.topographic_error(X)
    assert 0.0 <= te < 0.05
    noisy = np.random.default_rng(1).normal(size=(500, 8))
    te_noise = SOMQuantizer(n_rows=3, n_cols=3, random_state=0).fit(noisy).topographic_error(noisy)
    assert 0.0 <= te_noise <= 1.0


def test_topographic_error_counts_non_neighbours() -> None:
    # A 1x3 map with prototypes at 0, 1, 2 on a line: a vector at 0.9 has BMUs 1 then 0
    # (neighbours); with prototypes reordered 0, 2, 1, its BMUs are nodes 2 and 0,
    # two grid steps apart.
    som = _from_weights(np.array([[0.0], [1.0], [2.0]]), n_rows=1, n_cols=3)
    assert som.topographic_error(np.array([[0.9]])) == 0.0
    shuffled = _from_weights(np.array([[0.0], [2.0], [1.0]]), n_rows=1, n_cols=3)
    assert shuffled.topographic_error(np.array([[0.9]])) == 1.0


def test_topographic_error_needs_two_nodes() -> None:
    som = SOMQuantizer(n_rows=1, n_cols=1, random_state=0).fit(_clusters())
    with pytest.raises(ValueError, match="at least 2 nodes"):
        som.topographic_error(_clusters())


# ---------------------------------------------------------------------------- exact BMUs


def _from_weights(weights: np.ndarray, *, n_rows: int, n_cols: int) -> SOMQuantizer:
    template = SOMQuantizer(n_rows=n_rows, n_cols=n_cols)
    arrays = {"weights": weights, "grid": som_module._grid_coordinates(n_rows, n_cols)}
    meta = {
        "format": som_module.FORMAT_NAME,
        "format_version": som_module.FORMAT_VERSION,
        "params": template.get_params(),
        "n_features_in": weights.shape[1],
        "n_train_vectors": 1,
        "n_iter": 1,
        "quantization_error": 0.0,
    }
    return SOMQuantizer.from_arrays(arrays, meta)


@pytest.mark.parametrize("dtype", [np.float64, np.float32])
def test_predict_equals_exact_float64_argmin(fitted: SOMQuantizer, dtype: type) -> None:
    X = _clusters(n=5000, seed=3).astype(dtype)
    assert np.array_equal(fitted.predict(X), _exact_bmu(X, fitted.weights_))


@pytest.mark.parametrize("offset", [1e3, 1e6])
def test_predict_exact_far_from_origin_in_float32(offset: float) -> None:
    # Large offsets make |x|^2 - 2 x.w + |w|^2 cancel badly; centring and the exact
    # fallback must still give the float64 argmin.
    rng = np.random.default_rng(0)
    X = (offset + rng.normal(size=(3000, 6))).astype(np.float32)
    som = SOMQuantizer(n_rows=3, n_cols=3, random_state=0).fit(X)
    assert np.array_equal(som.predict(X), _exact_bmu(X, som.weights_))


def test_predict_huge_finite_float32_values(fitted: SOMQuantizer) -> None:
    # Squares of 1e30 overflow float32: such rows take the exact float64 path, no error.
    X = _clusters(n=50, seed=8).astype(np.float32)
    X[3] = 1e30
    X[4, 0] = -3e38
    assert np.array_equal(fitted.predict(X), _exact_bmu(X, fitted.weights_))


def test_predict_near_ties_and_exact_ties() -> None:
    weights = np.array([[0.0, 0.0], [1.0, 0.0], [0.0, 1.0], [1.0, 0.0]])  # nodes 1 and 3 coincide
    som = _from_weights(weights, n_rows=2, n_cols=2)
    rng = np.random.default_rng(0)
    # Points on the bisector of nodes 0 and 1 (x = 0.5) plus tiny jitter, and points on node 1/3.
    ties = np.column_stack([0.5 + rng.normal(0, 1e-9, 500), rng.uniform(-2, -0.1, 500)])
    on_dupes = np.column_stack([1.0 + rng.normal(0, 1e-3, 200), rng.normal(0, 1e-3, 200)])
    X = np.vstack([ties, on_dupes])
    for data in (X, X.astype(np.float32)):
        tokens = som.predict(data)
        assert np.array_equal(tokens, _exact_bmu(data, weights))
    assert 3 not in som.predict(on_dupes)  # ties go to the lowest index


def test_predict_over_several_blocks_and_threads(
    monkeypatch: pytest.MonkeyPatch, fitted: SOMQuantizer
) -> None:
    monkeypatch.setattr(som_module, "_CHUNK_ROWS", 64)
    X = _clusters(n=1000, seed=5)
    expected = _exact_bmu(X, fitted.weights_)
    assert np.array_equal(fitted.predict(X), expected)
    threaded = SOMQuantizer.from_arrays(*fitted.to_arrays()).set_params(n_jobs=3)
    assert np.array_equal(threaded.predict(X), expected)
    assert np.array_equal(threaded.set_params(n_jobs=-1).predict(X), expected)
    X[900, 2] = np.nan
    with pytest.raises(ValueError, match="X row 900 contains NaN"):
        threaded.predict(X)


def test_predict_accepts_non_contiguous_and_readonly(fitted: SOMQuantizer) -> None:
    X = np.asfortranarray(_clusters(n=300, seed=4))
    X.setflags(write=False)
    assert np.array_equal(fitted.predict(X), _exact_bmu(X, fitted.weights_))
    wide = np.repeat(_clusters(n=300, seed=4), 2, axis=1)[:, ::2]  # strided columns
    assert np.array_equal(fitted.predict(wide), _exact_bmu(wide, fitted.weights_))


def test_quantization_error_is_mean_distance_to_bmu(fitted: SOMQuantizer) -> None:
    X = _clusters(n=400, seed=6)
    nearest = fitted.weights_[_exact_bmu(X, fitted.weights_)]
    assert fitted.quantization_error(X) == pytest.approx(np.linalg.norm(X - nearest, axis=1).mean())


# ---------------------------------------------------------------------------- sequences


def test_transform_list_of_sequences(fitted: SOMQuantizer) -> None:
    rng = np.random.default_rng(2)
    seqs = [rng.normal(size=(n, 5)) + 3.0 for n in (17, 1, 0, 40)]
    tokens = fitted.transform(seqs)
    assert isinstance(tokens, list) and [t.shape for t in tokens] == [(17,), (1,), (0,), (40,)]
    for seq, tok in zip(seqs, tokens, strict=True):
        assert tok.dtype == np.int64
        if len(seq):
            assert np.array_equal(tok, fitted.predict(seq))
    assert [t.tolist() for t in fitted.transform(tuple(seqs))] == [t.tolist() for t in tokens]
    # A single 2-D array gives its token array, as predict does.
    assert np.array_equal(fitted.transform(seqs[0]), fitted.predict(seqs[0]))


def test_fit_on_sequences_pools_their_vectors() -> None:
    X = _clusters()
    seqs = [X[:100], X[100:350], X[350:]]
    a = SOMQuantizer(n_rows=3, n_cols=3, random_state=0).fit(seqs)
    b = SOMQuantizer(n_rows=3, n_cols=3, random_state=0).fit(X)
    assert np.array_equal(a.weights_, b.weights_)
    assert a.quantization_error(seqs) == pytest.approx(b.quantization_error(X))


def test_fit_transform_on_sequences(fitted: SOMQuantizer) -> None:
    X = _clusters()
    seqs = [X[:10], X[10:]]
    tokens = SOMQuantizer(n_rows=3, n_cols=3, random_state=0).fit_transform(seqs)
    assert [t.shape for t in tokens] == [(10,), (590,)]


def test_transform_names_the_sequence_with_nan(fitted: SOMQuantizer) -> None:
    seqs = [np.ones((4, 5)), np.ones((6, 5))]
    seqs[1][2, 3] = np.inf
    with pytest.raises(ValueError, match=r"X\[1\] row 2 contains NaN or infinity"):
        fitted.transform(seqs)


# ---------------------------------------------------------------------------- validation


def test_not_fitted_errors() -> None:
    som = SOMQuantizer()
    X = _clusters(n=10)
    for method in (som.predict, som.transform, som.quantization_error, som.topographic_error):
        with pytest.raises(NotFittedError):
            method(X)
    with pytest.raises(NotFittedError):
        som.to_arrays()


@pytest.mark.parametrize(
    ("params", "match"),
    [
        ({"n_rows": 0}, "n_rows must be an integer >= 1"),
        ({"n_cols": 2.5}, "n_cols must be an integer >= 1"),
        ({"n_rows": True}, "n_rows must be an integer >= 1"),
        ({"learning_rate": 0.0}, r"learning_rate must be a number in \(0, 1\]"),
        ({"learning_rate": 1.5}, r"learning_rate must be a number in \(0, 1\]"),
        ({"n_epochs": 0}, "n_epochs must be an integer >= 1"),
        ({"sample_fraction": 0.0}, r"sample_fraction must be a number in \(0, 1\]"),
        ({"sample_fraction": 1.2}, r"sample_fraction must be a number in \(0, 1\]"),
        ({"sample_fraction": "all"}, r"sample_fraction must be a number in \(0, 1\]"),
        ({"sigma": -1.0}, "sigma must be None or a finite number > 0"),
        ({"sigma": float("inf")}, "sigma must be None or a finite number > 0"),
        (
            {"sigma": 1.0, "sigma_final": 2.0},
            r"sigma_final must be a number in \(0, sigma\] = \(0, 1\]",
        ),
        ({"sigma_final": 0.0}, "sigma_final must be a number in"),
        ({"n_jobs": 0}, "n_jobs must be None or a non-zero integer"),
    ],
)
def test_bad_hyperparameters(params: dict[str, object], match: str) -> None:
    with pytest.raises(ValueError, match=match):
        SOMQuantizer(**params).fit(_clusters(n=20))  # type: ignore[arg-type]


def test_bad_init_lists_the_choices() -> None:
    with pytest.raises(InvalidOptionError, match="init='kmeans' is not one of: 'pca', 'random'"):
        SOMQuantizer(init="kmeans").fit(_clusters(n=20))


def test_wrong_n_features_at_predict(fitted: SOMQuantizer) -> None:
    message = "X has 4 features, but SOMQuantizer is expecting 5 features"
    with pytest.raises(ValueError, match=message):
        fitted.predict(np.ones((3, 4)))
    with pytest.raises(ValueError, match=message):
        fitted.transform([np.ones((3, 4))])


@pytest.mark.parametrize("bad", [np.nan, np.inf, -np.inf])
def test_non_finite_input(fitted: SOMQuantizer, bad: float) -> None:
    X = _clusters(n=50)
    X[7, 1] = bad
    with pytest.raises(ValueError, match=r"NaN|infinity"):
        SOMQuantizer(n_rows=2, n_cols=2).fit(X)
    with pytest.raises(ValueError, match="X row 7 contains NaN or infinity"):
        fitted.predict(X)
    with pytest.raises(ValueError, match="X row 7 contains NaN or infinity"):
        fitted.predict(X.astype(np.float32))
    with pytest.raises(ValueError, match=r"NaN|infinity"):
        fitted.quantization_error(X)
    with pytest.raises(ValueError, match=r"X\[1\] contains NaN|X\[1\] contains infinity"):
        SOMQuantizer(n_rows=2, n_cols=2).fit([X[:5], X[5:]])


def test_empty_input() -> None:
    som = SOMQuantizer(n_rows=2, n_cols=2)
    with pytest.raises(ValueError, match="0 sample"):
        som.fit(np.empty((0, 3)))
    with pytest.raises(ValueError, match="X is empty"):
        som.fit([])
    with pytest.raises(ValueError, match="all 2 sequences are empty"):
        som.fit([np.empty((0, 3)), np.empty((0, 3))])
    with pytest.raises(ValueError, match="0 features"):
        som.fit([np.empty((4, 0))])


def test_bad_shapes(fitted: SOMQuantizer) -> None:
    with pytest.raises(ValueError, match="Expected 2D array, got 1D array"):
        fitted.predict(np.ones(5))
    with pytest.raises(ValueError, match=r"got a 3-D array of shape \(2, 3, 5\): pass list\(X\)"):
        fitted.transform(np.ones((2, 3, 5)))
    message = r"X\[1\] must be a 2-D array \(n_timepoints, n_features\), got shape \(5,\)"
    with pytest.raises(ValueError, match=message):
        fitted.transform([np.ones((2, 5)), np.ones(5)])
    with pytest.raises(ValueError, match=r"X\[1\] has 4 features, but X\[0\] has 5"):
        fitted.transform([np.ones((2, 5)), np.ones((2, 4))])
    with pytest.raises(ValueError, match="use transform for a list of sequences"):
        fitted.predict([np.ones((2, 5))])
    with pytest.raises(ValueError, match=r"could not convert|must be real number"):
        fitted.predict(np.array([["a"] * 5]))


def test_list_of_rows_is_one_array(fitted: SOMQuantizer) -> None:
    rows = _clusters(n=4).tolist()
    assert fitted.predict(rows).shape == (4,)
    assert isinstance(fitted.transform(rows), np.ndarray)


# ---------------------------------------------------------------------------- grid


def test_grid_distances() -> None:
    d = grid_distances(3, 4)
    assert d.shape == (12, 12)
    assert np.allclose(d, d.T) and np.all(np.diag(d) == 0)
    assert d[0, 1] == 1.0 and d[0, 4] == 1.0  # right and down neighbours
    assert d[0, 5] == pytest.approx(np.sqrt(2.0))
    assert d[0, 11] == pytest.approx(np.hypot(2.0, 3.0))  # corner to corner
    assert np.array_equal(SOMQuantizer(n_rows=3, n_cols=4).node_distances(), d)
    assert grid_distances(1, 1).tolist() == [[0.0]]
    with pytest.raises(ValueError, match="n_cols must be an integer >= 1"):
        grid_distances(2, 0)


# ---------------------------------------------------------------------------- serialisation


def test_to_arrays_round_trip(fitted: SOMQuantizer) -> None:
    arrays, meta = fitted.to_arrays()
    assert set(arrays) == {"weights", "grid"}
    assert arrays["weights"].shape == (12, 5) and arrays["grid"].shape == (12, 2)
    restored_meta = json.loads(json.dumps(meta))  # JSON-able
    restored = SOMQuantizer.from_arrays({k: v.copy() for k, v in arrays.items()}, restored_meta)
    X = _clusters(n=500, seed=9)
    assert np.array_equal(restored.predict(X), fitted.predict(X))
    assert np.array_equal(restored.weights_, fitted.weights_)
    assert restored.get_params() == fitted.get_params()
    assert restored.quantization_error_ == fitted.quantization_error_
    assert restored.n_train_vectors_ == fitted.n_train_vectors_


def test_to_arrays_keeps_only_json_seeds() -> None:
    som = SOMQuantizer(n_rows=2, n_cols=2, random_state=np.random.RandomState(0))
    som.fit(_clusters(n=50))
    _, meta = som.to_arrays()
    assert meta["params"]["random_state"] is None
    json.dumps(meta)


def _bad(arrays: dict[str, np.ndarray], meta: dict[str, object], match: str) -> None:
    with pytest.raises(ValueError, match=match):
        SOMQuantizer.from_arrays(arrays, meta)  # type: ignore[arg-type]


def test_from_arrays_rejects_mismatches(fitted: SOMQuantizer) -> None:
    arrays, meta = fitted.to_arrays()
    weights, grid = arrays["weights"], arrays["grid"]
    weights_shape = r"arrays key 'weights': expected shape \(12, 5\)"
    _bad({"grid": grid}, meta, r"arrays is missing key 'weights' \(expected shape \(12, 5\)\)")
    _bad({**arrays, "weights": weights[:, :4]}, meta, weights_shape)
    _bad({**arrays, "weights": weights[:9]}, meta, weights_shape)
    _bad({**arrays, "grid": grid[:, :1]}, meta, r"arrays key 'grid': expected shape \(12, 2\)")
    _bad({**arrays, "grid": grid[::-1]}, meta, "arrays key 'grid': expected the row/column")
    _bad({**arrays, "extra": np.zeros(2)}, meta, "unexpected keys")
    nan_weights = weights.copy()
    nan_weights[0, 0] = np.nan
    _bad({**arrays, "weights": nan_weights}, meta, "finite")
    _bad(arrays, {**meta, "n_features_in": 4}, r"arrays key 'weights': expected shape \(12, 4\)")
    _bad(arrays, {**meta, "format": "other"}, "meta key 'format'")
    _bad(arrays, {**meta, "format_version": 99}, "meta key 'format_version'")
    _bad(arrays, {**meta, "params": {**meta["params"], "n_rows": 3}}, r"expected shape \(9, 5\)")
    _bad(arrays, {**meta, "params": {**meta["params"], "colour": 1}}, "unknown hyperparameters")
    _bad(arrays, {**meta, "params": {**meta["params"], "n_rows": 0}}, "n_rows must be")
    _bad(arrays, {k: v for k, v in meta.items() if k != "n_iter"}, "meta is missing key 'n_iter'")


# ---------------------------------------------------------------------------- against MiniSom


def test_quantization_error_comparable_to_minisom() -> None:
    minisom = pytest.importorskip("minisom")
    X = _clusters(n=1500, seed=11)
    n_epochs = 5
    # Like for like: MiniSom's linear decays take sigma to 1, so ours stops at 1 too.
    ours = SOMQuantizer(sample_fraction=1.0, sigma_final=1.0, n_epochs=n_epochs, random_state=0)
    ours.fit(X)
    peer = minisom.MiniSom(
        6, 6, X.shape[1], sigma=3.0, learning_rate=0.7, random_seed=0,
        decay_function="linear_decay_to_zero", sigma_decay_function="linear_decay_to_one",
    )
    peer.pca_weights_init(X)
    peer.train_random(X, n_epochs * len(X))
    qe_peer = float(peer.quantization_error(X))
    assert ours.quantization_error(X) <= 1.05 * qe_peer
    # The default schedule (radius down to 0.5) does at least as well.
    default = SOMQuantizer(sample_fraction=1.0, n_epochs=n_epochs, random_state=0).fit(X)
    assert default.quantization_error(X) <= 1.05 * qe_peer
