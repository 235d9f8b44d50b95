"""The time-series peers: resampling, MiniRocket (against the authors' code) and the 1-D CNN."""

from __future__ import annotations

import importlib.util
from pathlib import Path

import numpy as np
import pytest
from sklearn.utils._param_validation import InvalidParameterError

from sensorimotor.errors import DataFormatError
from sensorimotor.models.timeseries import (
    CNN1DClassifier,
    MiniRocketClassifier,
    MiniRocketTransformer,
    RidgeSoftmaxClassifier,
    to_fixed_length,
)

needs_sktime = pytest.mark.skipif(importlib.util.find_spec("sktime") is None, reason="the peers extra (sktime)")
needs_torch = pytest.mark.skipif(importlib.util.find_spec("torch") is None, reason="the torch extra")
REFERENCE = Path(__file__).parents[1] / "data" / "minirocket" / "reference.npz"


def _waves(n: int, length: int = 60, seed: int = 0) -> tuple[np.ndarray, np.ndarray]:
    """Sine (class 0) against square waves (class 1) of random phase, noisy, plus a noise channel."""
    rng = np.random.default_rng(seed)
    y = np.arange(n) % 2
    t = np.linspace(0.0, 4.0 * np.pi, length)[None, :] + rng.uniform(0.0, 2.0 * np.pi, (n, 1))
    wave = np.where(y[:, None] == 0, np.sin(t), np.sign(np.sin(t)))
    X = np.stack([wave + 0.3 * rng.normal(size=wave.shape), rng.normal(size=wave.shape)], axis=1)
    return X, y


# -- to_fixed_length -------------------------------------------------------------------------------
def test_to_fixed_length_interpolates_keeps_the_ends_and_repeats_one_sample() -> None:
    a = np.array([[0.0, 10.0], [1.0, 20.0], [2.0, 30.0]])
    out = to_fixed_length([a, np.array([[5.0, 6.0]])], 5)
    assert out.shape == (2, 2, 5)
    assert np.allclose(out[0, 0], [0.0, 0.5, 1.0, 1.5, 2.0]) and np.allclose(out[0, 1], [10, 15, 20, 25, 30])
    assert np.allclose(out[1], [[5.0] * 5, [6.0] * 5])
    assert np.allclose(to_fixed_length([a], 2)[0], a[[0, -1]].T)  # shortening keeps first and last


@pytest.mark.parametrize(
    ("sequences", "length"),
    [
        ([np.zeros((3, 2)), np.zeros((4, 3))], 5),  # channels differ
        ([np.zeros(3)], 5),  # not 2-D
        ([np.zeros((0, 2))], 5),  # empty
        ([np.array([[np.nan]])], 5),
        ([], 5),
        ([np.zeros((3, 2))], 0),
    ],
)
def test_to_fixed_length_rejects_bad_input_in_one_line(sequences: list[np.ndarray], length: int) -> None:
    with pytest.raises(DataFormatError) as info:
        to_fixed_length(sequences, length)
    assert "\n" not in str(info.value)


# -- MiniRocket ------------------------------------------------------------------------------------
@needs_sktime
def test_minirocket_transform_equals_the_authors_code() -> None:
    # reference.npz: angus924/minirocket's minirocket_multivariate.py on the same inputs and seed
    # (tests/data/minirocket/make_fixtures.py).
    ref = np.load(REFERENCE)
    t = MiniRocketTransformer(num_kernels=int(ref["num_features"]), random_state=int(ref["seed"])).fit(ref["X"])
    names = ("num_channels_per_combination", "channel_indices", "dilations", "num_features_per_dilation", "biases")
    for name, got in zip(names, t.minirocket_.parameters, strict=True):
        assert np.array_equal(got, ref[name]), name
    assert np.array_equal(t.transform(ref["X"]), ref["features"].astype(np.float64))


@needs_sktime
def test_minirocket_learns_sines_from_squares_and_a_seed_fixes_it() -> None:
    X, y = _waves(80)
    state = np.random.get_state()
    a = MiniRocketClassifier(num_kernels=840, random_state=3).fit(X[:40], y[:40])
    assert np.array_equal(state[1], np.random.get_state()[1])  # NumPy's global RNG is left alone
    b = MiniRocketClassifier(num_kernels=840, random_state=3).fit(X[:40], y[:40])
    proba = a.predict_proba(X[40:])
    assert proba.shape == (40, 2) and np.allclose(proba.sum(1), 1.0)
    assert np.array_equal(proba, b.predict_proba(X[40:]))
    assert np.mean(a.predict(X[40:]) == y[40:]) >= 0.9
    # two classes: the logistic of the one ridge score
    assert np.allclose(proba[:, 1], 1.0 / (1.0 + np.exp(-a.decision_function(X[40:]))))
    c = MiniRocketClassifier(num_kernels=840, random_state=4).fit(X[:40], y[:40])
    assert not np.array_equal(c.transform_.transform(X[:5]), a.transform_.transform(X[:5]))


@needs_sktime
def test_minirocket_takes_one_channel_as_2d_and_short_series() -> None:
    X, y = _waves(30, length=5)
    m = MiniRocketClassifier(num_kernels=84).fit(X[:, 0], y)
    assert m.n_channels_ == 1 and m.n_timepoints_ == 5
    assert m.predict_proba(X[:4, 0]).shape == (4, 2)


def test_ridge_softmax_is_the_softmax_of_the_scores_with_three_classes() -> None:
    rng = np.random.default_rng(1)
    y = np.repeat(np.arange(3), 10)
    X = np.eye(4)[y] * 3.0 + 0.3 * rng.normal(size=(30, 4))
    m = RidgeSoftmaxClassifier().fit(X, y)
    s = m.decision_function(X)
    e = np.exp(s - s.max(1, keepdims=True))
    assert s.shape == (30, 3) and np.allclose(m.predict_proba(X), e / e.sum(1, keepdims=True))
    assert np.mean(m.predict(X) == y) == 1.0


# -- the CNN ---------------------------------------------------------------------------------------
@needs_torch
def test_cnn_learns_sines_from_squares_and_a_seed_fixes_it() -> None:
    import torch

    X, y = _waves(80, length=40)
    before = torch.random.get_rng_state()
    kw = {"channels": 8, "kernel_size": 5, "epochs": 25, "batch_size": 16, "learning_rate": 1e-2}
    a = CNN1DClassifier(**kw, random_state=1).fit(X[:40], y[:40])
    assert torch.equal(before, torch.random.get_rng_state())  # the caller's torch RNG is left alone
    b = CNN1DClassifier(**kw, random_state=1).fit(X[:40], y[:40])
    proba = a.predict_proba(X[40:])
    assert proba.shape == (40, 2) and np.allclose(proba.sum(1), 1.0)
    assert np.array_equal(proba, b.predict_proba(X[40:]))
    assert np.mean(a.predict(X[40:]) == y[40:]) >= 0.9
    assert a.loss_curve_.shape == (25,) and a.loss_curve_[-1] < a.loss_curve_[0]
    c = CNN1DClassifier(**kw, random_state=2).fit(X[:40], y[:40])
    assert not np.array_equal(c.predict_proba(X[40:]), proba)


@needs_torch
def test_cnn_rows_predict_alone_as_in_a_batch_and_labels_keep_their_names() -> None:
    X, y = _waves(20, length=12)
    names = np.array(["sine", "square"])[y]
    m = CNN1DClassifier(channels=4, kernel_size=3, epochs=2, random_state=0).fit(X, names)
    assert list(m.classes_) == ["sine", "square"]
    assert np.allclose(m.predict_proba(X[:1]), m.predict_proba(X)[:1], atol=1e-6)


# -- errors ----------------------------------------------------------------------------------------
@pytest.mark.parametrize(
    "make",
    [
        lambda: MiniRocketClassifier(num_kernels=84),
        lambda: CNN1DClassifier(channels=2, kernel_size=3, epochs=1),
    ],
)
def test_series_of_another_shape_than_in_fit_are_one_of_our_errors(make) -> None:  # type: ignore[no-untyped-def]
    X, y = _waves(12, length=10)
    name = "sktime" if isinstance(make(), MiniRocketClassifier) else "torch"
    if importlib.util.find_spec(name) is None:
        pytest.skip(f"{name} is not installed")
    m = make().fit(X, y)
    with pytest.raises(DataFormatError, match="timepoints"):
        m.predict(X[:, :, :8])
    with pytest.raises(DataFormatError, match="expected shape"):
        m.predict(X[:, :, :, None])


@pytest.mark.parametrize(
    "estimator",
    [
        MiniRocketClassifier(num_kernels=0),
        MiniRocketClassifier(alphas=(-1.0,)),
        MiniRocketClassifier(random_state=-1),
        CNN1DClassifier(epochs=0),
        CNN1DClassifier(learning_rate=float("nan")),
        CNN1DClassifier(weight_decay=-1.0),
    ],
)
def test_bad_hyperparameters_are_one_line_errors_before_any_work(estimator) -> None:  # type: ignore[no-untyped-def]
    X, y = _waves(6, length=10)
    with pytest.raises(InvalidParameterError) as info:
        estimator.fit(X, y)
    assert "\n" not in str(info.value) and "parameter" in str(info.value)
