"""EncoderDecoderRegressor and the batched trainer fit_many, on tiny seeded nets."""

from __future__ import annotations

import json

import numpy as np
import pytest
from sklearn.exceptions import NotFittedError
from sklearn.utils._param_validation import InvalidParameterError

torch = pytest.importorskip("torch", reason="the torch extra is not installed")

from sensorimotor.models.encoder_decoder import EncoderDecoderRegressor, fit_many  # noqa: E402

TINY = {"hidden": (16, 8), "code_size": 4, "learning_rate": 1e-2, "n_epochs": 30}


def _linear_data(n: int = 60, d_in: int = 7, d_out: int = 5, seed: int = 0) -> tuple[np.ndarray, np.ndarray]:
    rng = np.random.default_rng(seed)
    X = rng.normal(size=(n, d_in))
    return X, X @ rng.normal(size=(d_in, d_out)) * 0.5 + 1.0


def _rel(a: np.ndarray, b: np.ndarray) -> float:
    return float(np.abs(a - b).max() / np.abs(a).max())


#: A task trained in a batch sums in another order than alone, so the two end apart by however
#: much training amplifies float32 rounding. That amplification is measured, not assumed: the
#: batched result may be this many times further from the single one than the single training
#: ends from itself when its inputs move by one float32 ulp.
ROUNDING_FACTOR = 4.0


def _one_ulp(a: np.ndarray) -> np.ndarray:
    a32 = np.asarray(a, dtype=np.float32)
    return np.nextafter(a32, np.float32(np.inf)).astype(np.float64)


def _rounding_spread(params: dict, x: np.ndarray, y: np.ndarray, seed: int, **fit_kw: object) -> float:
    """How far one training's predictions move when its X or its Y moves by one float32 ulp."""
    ref = EncoderDecoderRegressor(**params, random_state=seed).fit(x, y, **fit_kw).predict(x)
    moved = [
        EncoderDecoderRegressor(**params, random_state=seed).fit(xp, yp, **fit_kw).predict(x)
        for xp, yp in ((_one_ulp(x), y), (x, _one_ulp(y)))
    ]
    return max([_rel(ref, m) for m in moved] + [float(np.finfo(np.float32).eps)])


def test_shapes_and_fitted_attributes() -> None:
    X, Y = _linear_data()
    m = EncoderDecoderRegressor(**TINY, random_state=0).fit(X, Y)
    assert m.predict(X).shape == (60, 5)
    assert m.transform(X[:3]).shape == (3, 5)
    assert m.n_features_in_ == 7 and m.n_outputs_ == 5 and m.n_epochs_ == 30
    assert m.loss_curve_.shape == (30,)
    assert [w.shape for w in m.coefs_] == [(7, 16), (16, 8), (8, 4), (4, 8), (8, 16), (16, 5)]
    assert [b.shape for b in m.intercepts_] == [(16,), (8,), (4,), (8,), (16,), (5,)]
    assert all(w.dtype == np.float32 for w in m.coefs_)
    m1 = EncoderDecoderRegressor(**TINY, random_state=0).fit(X, Y[:, 0])
    assert m1.predict(X).shape == (60,) and m1.transform(X).shape == (60, 1)


def test_paper_defaults() -> None:
    m = EncoderDecoderRegressor()
    assert (tuple(m.hidden), m.code_size, m.activation) == ((1000, 500, 250), 125, "elu")
    assert (m.learning_rate, m.n_epochs, m.batch_size, m.early_stopping) == (1e-4, 1000, None, False)


def test_same_seed_identical_weights_other_seed_differs() -> None:
    X, Y = _linear_data()
    a = EncoderDecoderRegressor(**TINY, random_state=3).fit(X, Y)
    b = EncoderDecoderRegressor(**TINY, random_state=3).fit(X, Y)
    c = EncoderDecoderRegressor(**TINY, random_state=4).fit(X, Y)
    assert all(np.array_equal(u, v) for u, v in zip(a.coefs_, b.coefs_, strict=True))
    assert not np.array_equal(a.coefs_[0], c.coefs_[0])
    mb = {**TINY, "batch_size": 16}
    d = EncoderDecoderRegressor(**mb, random_state=3).fit(X, Y)
    e = EncoderDecoderRegressor(**mb, random_state=3).fit(X, Y)
    assert np.array_equal(d.predict(X), e.predict(X))


def test_init_is_glorot_uniform_with_zero_bias() -> None:
    X, Y = _linear_data()
    m = EncoderDecoderRegressor(hidden=(200,), code_size=150, n_epochs=1, learning_rate=1e-12, random_state=0)
    m.fit(X, Y)
    w = m.coefs_[1]  # 200 -> 150
    limit = np.sqrt(6 / 350)
    assert np.abs(w).max() <= limit and np.abs(w).max() > 0.95 * limit
    assert np.allclose(m.intercepts_[1], 0.0, atol=1e-9)


def test_loss_decreases_and_learns_a_linear_map() -> None:
    X, Y = _linear_data(n=300)
    m = EncoderDecoderRegressor(hidden=(32,), code_size=16, learning_rate=1e-2, n_epochs=300, random_state=0)
    m.fit(X[:200], Y[:200])
    assert m.loss_curve_[-1] < 0.2 * m.loss_curve_[0]
    assert m.score(X[200:], Y[200:]) > 0.95
    # the first recorded loss is the RMSE of the initial net (the authors' cost_log)
    assert np.all(np.diff(m.loss_curve_[:10]) < 0)


def test_n_threads_restored() -> None:
    X, Y = _linear_data()
    before = torch.get_num_threads()
    det = torch.are_deterministic_algorithms_enabled()
    EncoderDecoderRegressor(**TINY, n_threads=1, random_state=0).fit(X, Y)
    assert torch.get_num_threads() == before
    assert torch.are_deterministic_algorithms_enabled() == det


@pytest.mark.parametrize("batch_size", [None, 16])
def test_batched_equals_unbatched_with_different_dims(batch_size: int | None) -> None:
    X, Y = _linear_data(d_in=7, d_out=5)
    X_list = [X, X[:, :4], X, X[:, 2:]]
    Y_list = [Y, Y[:, :2], Y[:, 0], Y]
    seeds = [1, 2, 3, 4]
    params = {**TINY, "n_epochs": 40, "batch_size": batch_size}
    models = fit_many(X_list, Y_list, seeds=seeds, **params)
    for x, y, seed, batched in zip(X_list, Y_list, seeds, models, strict=True):
        alone = EncoderDecoderRegressor(**params, random_state=seed).fit(x, y)
        assert batched.n_features_in_ == x.shape[1]
        assert batched.predict(x).shape == alone.predict(x).shape
        assert _rel(alone.predict(x), batched.predict(x)) <= ROUNDING_FACTOR * _rounding_spread(params, x, y, seed)
        assert np.allclose(alone.loss_curve_, batched.loss_curve_, rtol=1e-3)
        assert [w.shape for w in alone.coefs_] == [w.shape for w in batched.coefs_]


def test_padding_never_changes_a_task() -> None:
    # a narrow task batched with a wide one trains as it would alone
    X, Y = _linear_data(d_in=7, d_out=5)
    wide = np.hstack([X, X])
    narrow, wide_model = fit_many([X[:, :2], wide], [Y[:, :1], np.hstack([Y, Y])], seeds=[5, 6], **TINY)
    alone = EncoderDecoderRegressor(**TINY, random_state=5).fit(X[:, :2], Y[:, :1])
    spread = _rounding_spread(TINY, X[:, :2], Y[:, :1], 5)
    assert _rel(alone.predict(X[:, :2]), narrow.predict(X[:, :2])) <= ROUNDING_FACTOR * spread
    assert wide_model.n_outputs_ == 10


def test_early_stopping_stops_earlier_and_restores_best() -> None:
    rng = np.random.default_rng(1)
    X = rng.normal(size=(60, 6))
    Y = rng.normal(size=(60, 3))  # pure noise: the validation RMSE soon gets worse
    groups = np.repeat(np.arange(12), 5)
    params = {"hidden": (64,), "code_size": 32, "learning_rate": 1e-2, "n_epochs": 500}
    m = EncoderDecoderRegressor(**params, early_stopping=True, patience=15, random_state=0).fit(X, Y, groups=groups)
    assert m.n_epochs_ < 500
    assert m.validation_curve_ is not None and m.validation_curve_.shape == (m.n_epochs_,)
    assert m.n_epochs_ - m.best_epoch_ >= 15
    best = int(np.argmin(m.validation_curve_))
    assert m.best_epoch_ == best + 1
    # the kept weights give the best validation RMSE, not the last epoch's
    full = EncoderDecoderRegressor(**params, random_state=0).fit(X, Y)
    assert not np.allclose(full.predict(X), m.predict(X))


def test_early_stopping_validation_split_is_grouped() -> None:
    from sensorimotor.models.encoder_decoder_training import validation_split

    groups = np.repeat(np.arange(10), 5)
    val = validation_split(50, 0.2, groups, seed=0)
    assert val.sum() == 10
    for g in range(10):
        assert len(set(val[groups == g])) == 1  # a group is all in or all out


def test_fit_many_early_stopping_each_task_on_its_own() -> None:
    rng = np.random.default_rng(2)
    X = rng.normal(size=(60, 6))
    Y_noise = rng.normal(size=(60, 3))
    Y_signal = X[:, :3] * 2.0
    groups = np.repeat(np.arange(12), 5)
    params = {
        "hidden": (32,),
        "code_size": 16,
        "learning_rate": 1e-2,
        "n_epochs": 300,
        "early_stopping": True,
        "patience": 10,
    }
    models = fit_many([X, X, X], [Y_noise, Y_signal, Y_noise], seeds=[0, 1, 2], groups=groups, **params)
    for y, seed, batched in zip([Y_noise, Y_signal, Y_noise], [0, 1, 2], models, strict=True):
        alone = EncoderDecoderRegressor(**params, random_state=seed).fit(X, y, groups=groups)
        assert batched.n_epochs_ == alone.n_epochs_
        assert batched.best_epoch_ == alone.best_epoch_
        spread = _rounding_spread(params, X, y, seed, groups=groups)
        assert _rel(alone.predict(X), batched.predict(X)) <= ROUNDING_FACTOR * spread
    assert len({m.n_epochs_ for m in models}) > 1


def test_arrays_round_trip_through_json() -> None:
    X, Y = _linear_data()
    m = EncoderDecoderRegressor(**TINY, early_stopping=True, patience=5, random_state=0).fit(X, Y)
    arrays, meta = m.to_arrays()
    meta2 = json.loads(json.dumps(meta))
    back = EncoderDecoderRegressor.from_arrays({k: v.copy() for k, v in arrays.items()}, meta2)
    assert np.array_equal(back.predict(X), m.predict(X))
    assert back.get_params() == {**m.get_params(), "hidden": list(m.hidden), "checkpoints": list(m.checkpoints)}
    assert back.n_epochs_ == m.n_epochs_ and back.best_epoch_ == m.best_epoch_
    assert np.array_equal(back.loss_curve_, m.loss_curve_)


def test_from_arrays_names_the_bad_key() -> None:
    X, Y = _linear_data()
    arrays, meta = EncoderDecoderRegressor(**TINY, random_state=0).fit(X, Y).to_arrays()
    bad = dict(arrays)
    bad["coef_2"] = np.zeros((3, 3), dtype=np.float32)
    with pytest.raises(ValueError, match="coef_2"):
        EncoderDecoderRegressor.from_arrays(bad, meta)
    missing = {k: v for k, v in arrays.items() if k != "intercept_5"}
    with pytest.raises(ValueError, match="intercept_5"):
        EncoderDecoderRegressor.from_arrays(missing, meta)
    with pytest.raises(ValueError, match="surplus"):
        EncoderDecoderRegressor.from_arrays({**arrays, "surplus": np.zeros(1)}, meta)
    with pytest.raises(ValueError, match="n_outputs"):
        EncoderDecoderRegressor.from_arrays(arrays, {k: v for k, v in meta.items() if k != "n_outputs"})
    with pytest.raises(ValueError, match="format"):
        EncoderDecoderRegressor.from_arrays(arrays, {**meta, "format": "other"})
    nan = dict(arrays)
    nan["coef_0"] = np.full_like(arrays["coef_0"], np.nan)
    with pytest.raises(ValueError, match="coef_0"):
        EncoderDecoderRegressor.from_arrays(nan, meta)


def test_not_fitted() -> None:
    with pytest.raises(NotFittedError):
        EncoderDecoderRegressor().predict(np.zeros((2, 3)))
    with pytest.raises(NotFittedError):
        EncoderDecoderRegressor().to_arrays()


@pytest.mark.parametrize(
    ("param", "value", "match"),
    [
        ("activation", "gelu", "elu"),
        ("device", "tpu", "cuda"),
        ("learning_rate", 0.0, "learning_rate"),
        ("learning_rate", float("nan"), "learning_rate"),
        ("n_epochs", 0, "n_epochs"),
        ("n_epochs", 2.5, "n_epochs"),
        ("hidden", 10, "hidden"),
        ("hidden", (10, 0), "hidden"),
        ("code_size", -1, "code_size"),
        ("batch_size", 0, "batch_size"),
        ("patience", 0, "patience"),
        ("tol", -0.1, "tol"),
        ("validation_fraction", 1.0, "validation_fraction"),
        ("n_threads", 0, "n_threads"),
        ("early_stopping", "yes", "early_stopping"),
        ("checkpoints", (10, 31), "n_epochs"),
        ("checkpoints", (0,), "checkpoints"),
        ("checkpoints", 10, "checkpoints"),
        ("precision", "float16", "precision"),
    ],
)
def test_bad_hyperparameters(param: str, value: object, match: str) -> None:
    X, Y = _linear_data()
    # scikit-learn's error (a ValueError) for every bad value, entries and combinations included.
    with pytest.raises(InvalidParameterError, match=match):
        EncoderDecoderRegressor(**{**TINY, param: value}).fit(X, Y)


def test_bad_data() -> None:
    X, Y = _linear_data()
    m = EncoderDecoderRegressor(**TINY)
    with pytest.raises(ValueError, match="inconsistent numbers of samples"):
        m.fit(X, Y[:-1])
    Xn = X.copy()
    Xn[3, 2] = np.nan
    with pytest.raises(ValueError, match="NaN"):
        m.fit(Xn, Y)
    Yi = Y.copy()
    Yi[0, 0] = np.inf
    with pytest.raises(ValueError, match="infinity"):
        m.fit(X, Yi)
    with pytest.raises(ValueError, match="groups"):
        EncoderDecoderRegressor(**TINY, early_stopping=True).fit(X, Y, groups=np.zeros(5))
    with pytest.raises(ValueError, match="2 distinct groups"):
        EncoderDecoderRegressor(**TINY, early_stopping=True).fit(X, Y, groups=np.zeros(60))
    fitted = EncoderDecoderRegressor(**TINY, random_state=0).fit(X, Y)
    with pytest.raises(ValueError, match="features"):
        fitted.predict(X[:, :3])


def test_fit_many_validation() -> None:
    X, Y = _linear_data()
    with pytest.raises(ValueError, match="same n"):
        fit_many([X, X[:50]], [Y, Y[:50]], seeds=[0, 1], **TINY)
    with pytest.raises(ValueError, match="same length"):
        fit_many([X, X], [Y], seeds=[0, 1], **TINY)
    with pytest.raises(ValueError, match="at least one"):
        fit_many([], [], seeds=[], **TINY)
    Xn = X.copy()
    Xn[0, 0] = np.nan
    with pytest.raises(ValueError, match="task 1"):
        fit_many([X, Xn], [Y, Y], seeds=[0, 1], **TINY)
    with pytest.raises(InvalidParameterError, match="activation"):
        fit_many([X], [Y], seeds=[0], **{**TINY, "activation": "swish"})


def test_checkpoints_are_the_shorter_fits() -> None:
    X, Y = _linear_data()
    m = EncoderDecoderRegressor(**TINY, checkpoints=(10, 30), random_state=3).fit(X, Y)
    assert m.checkpoint_epochs_ == (10, 30)
    short = EncoderDecoderRegressor(**{**TINY, "n_epochs": 10}, random_state=3).fit(X, Y)
    at10 = m.at_epoch(10)
    assert at10.n_epochs == 10 and at10.n_epochs_ == 10
    assert np.array_equal(at10.predict(X), short.predict(X))
    assert np.array_equal(at10.loss_curve_, short.loss_curve_)
    assert np.array_equal(m.at_epoch(30).predict(X), m.predict(X))
    assert not np.array_equal(at10.predict(X), m.predict(X))
    with pytest.raises(ValueError, match="no checkpoint at epoch 20"):
        m.at_epoch(20)
    with pytest.raises(InvalidParameterError, match="early_stopping"):
        EncoderDecoderRegressor(**TINY, checkpoints=(10,), early_stopping=True).fit(X, Y)


def test_fit_many_checkpoints_match_each_task_alone() -> None:
    X, Y = _linear_data()
    models = fit_many([X, X[:, :4]], [Y, Y[:, :2]], seeds=[1, 2], checkpoints=(12,), **TINY)
    alone = EncoderDecoderRegressor(**{**TINY, "n_epochs": 12}, random_state=2).fit(X[:, :4], Y[:, :2])
    spread = _rounding_spread({**TINY, "n_epochs": 12}, X[:, :4], Y[:, :2], 2)
    assert _rel(alone.predict(X[:, :4]), models[1].at_epoch(12).predict(X[:, :4])) <= ROUNDING_FACTOR * spread


def test_bfloat16_products_train_like_float32() -> None:
    X, Y = _linear_data()
    f32 = EncoderDecoderRegressor(**TINY, random_state=5).fit(X, Y)
    bf16 = EncoderDecoderRegressor(**TINY, random_state=5, precision="bfloat16").fit(X, Y)
    # same start, different arithmetic: the curves differ a little, and both learn
    assert f32.loss_curve_[0] == pytest.approx(bf16.loss_curve_[0], rel=1e-2)
    assert not np.array_equal(f32.loss_curve_, bf16.loss_curve_)
    assert bf16.loss_curve_[-1] < 0.5 * bf16.loss_curve_[0]
    assert bf16.loss_curve_[-1] == pytest.approx(f32.loss_curve_[-1], rel=0.1)
    assert bf16.coefs_[0].dtype == np.float32
