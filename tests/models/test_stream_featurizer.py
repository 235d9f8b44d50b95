"""MiniRocket features of raw streams: series, the featurizer, its saved state, and what it refuses."""

from __future__ import annotations

import io
import json
import sys
from collections.abc import Callable
from fractions import Fraction
from typing import Any

import numpy as np
import pytest
from sklearn.base import clone
from sklearn.exceptions import NotFittedError
from sklearn.linear_model import LogisticRegression
from sklearn.pipeline import make_pipeline
from sklearn.preprocessing import StandardScaler

from sensorimotor.errors import DataFormatError, SensorimotorError
from sensorimotor.features.spectral import binned_log_spectrogram
from sensorimotor.models.stream_featurizer import (
    AUDIO_RATE_THRESHOLD,
    PARAMETER_KEYS,
    STATE_FORMAT,
    MiniRocketFeaturizer,
    stream_panel,
    stream_series,
)
from sensorimotor.models.timeseries import MiniRocketTransformer, to_fixed_length
from sensorimotor.optional import MissingExtraError

AUDIO_RATE = 8000.0
SLOW_RATE = 100.0
#: Cheap settings: 168 PPV features (2 x 84), series of 32 timepoints (and one level per channel).
FAST = {"num_kernels": 168, "length": 32, "n_bands": 8}
N_PPV = 168


@pytest.fixture(scope="module")
def sktime() -> Any:
    return pytest.importorskip("sktime", reason="MiniRocket needs the peers extra (sktime)")


needs_sktime = pytest.mark.usefixtures("sktime")


def _slow(n: int, seed: int = 0) -> tuple[list[np.ndarray], np.ndarray]:
    """Three-channel streams of 40-80 samples: a 2 Hz (class 0) or 6 Hz (class 1) sine of random phase, noisy."""
    rng = np.random.default_rng(seed)
    y = np.arange(n) % 2
    streams = []
    for label in y:
        t = np.arange(int(rng.integers(40, 80)))[:, None] / SLOW_RATE
        wave = np.sin(2 * np.pi * (2.0 if label == 0 else 6.0) * t + rng.uniform(0, 2 * np.pi))
        streams.append(np.hstack([wave, 0.5 * wave, np.zeros_like(wave)]) + 0.4 * rng.normal(size=(t.size, 3)))
    return streams, y


def _audio(n: int, seed: int = 0) -> tuple[list[np.ndarray], np.ndarray]:
    """int16 clips of 0.2-0.3 s at 8 kHz: a 300 Hz (class 0) or 2.5 kHz (class 1) tone in noise."""
    rng = np.random.default_rng(seed)
    y = np.arange(n) % 2
    clips = []
    for label in y:
        t = np.arange(int(rng.integers(1600, 2400)))[:, None] / AUDIO_RATE
        tone = np.sin(2 * np.pi * (300.0 if label == 0 else 2500.0) * t) + 0.5 * rng.normal(size=t.shape)
        clips.append((3000 * tone).astype(np.int16))
    return clips, y


def _one_line(exc: pytest.ExceptionInfo[BaseException]) -> str:
    message = str(exc.value)
    assert "\n" not in message
    return message


# -- streams to series -----------------------------------------------------------------------------
def test_the_audio_threshold_is_the_recognition_experiments() -> None:
    from sensorimotor.tasks.context_models import AUDIO_RATE_THRESHOLD as RECOGNITION_THRESHOLD

    assert AUDIO_RATE_THRESHOLD == RECOGNITION_THRESHOLD


def test_a_slow_stream_is_resampled_to_length() -> None:
    streams, _ = _slow(1)
    s = stream_series(streams[0], SLOW_RATE, length=32)
    assert s.shape == (3, 32) and s.dtype == np.float64
    assert np.array_equal(s, to_fixed_length(streams[:1], 32)[0])
    assert np.array_equal(stream_series(streams[0], None, length=32), s)  # no rate: slow
    assert stream_series(np.arange(5.0), 50.0, length=9).shape == (1, 9)  # 1-D: one channel
    assert np.array_equal(stream_series(np.array([[1.0, 2.0]]), 50.0, length=9), [[1.0] * 9, [2.0] * 9])


def test_audio_is_a_log_spectrogram_with_bands_as_channels() -> None:
    clips, _ = _audio(1)
    s = stream_series(clips[0], AUDIO_RATE, length=32, n_bands=8)
    assert s.shape == (8, 32) and np.isfinite(s).all()
    grid = binned_log_spectrogram(clips[0], rate=AUDIO_RATE, n_time_bins=32, n_freq_bins=8)
    assert np.array_equal(s, grid.reshape(32, 8).T)
    # integer PCM is scaled by its full range; stereo is averaged
    assert np.allclose(stream_series(clips[0] / 32768.0, AUDIO_RATE, length=32, n_bands=8), s)
    assert stream_series(np.hstack([clips[0], clips[0]]), AUDIO_RATE, length=32, n_bands=8).shape == (8, 32)
    # a clip far shorter than one STFT window, or than `length` frames, still gives the full series
    assert stream_series(clips[0][:10], AUDIO_RATE, length=32, n_bands=8).shape == (8, 32)


def test_stream_panel_stacks_streams_of_any_length() -> None:
    streams, _ = _slow(4)
    panel = stream_panel(streams, SLOW_RATE, length=16)
    assert panel.shape == (4, 3, 16)
    assert np.array_equal(panel[2], stream_series(streams[2], SLOW_RATE, length=16))
    assert stream_panel(np.zeros((2, 20, 3)), SLOW_RATE, length=16).shape == (2, 3, 16)
    clips, _ = _audio(2)
    assert stream_panel([clips[0], np.hstack([clips[1]] * 2)], AUDIO_RATE, length=16, n_bands=4).shape == (2, 4, 16)


def test_a_fractional_rate_is_a_rate() -> None:
    # Any Real is a rate: a Fraction was a TypeError from np.isfinite.
    samples = np.zeros((20, 1))
    assert np.array_equal(stream_series(samples, Fraction(SLOW_RATE)), stream_series(samples, SLOW_RATE))


@pytest.mark.parametrize(
    ("samples", "rate", "kw", "where"),
    [
        (np.array([[0.0], [np.nan]]), SLOW_RATE, {}, "samples"),
        (np.array([[0.0], [np.inf]]), AUDIO_RATE, {}, "samples"),
        (np.zeros((0, 2)), SLOW_RATE, {}, "samples"),
        (np.zeros((4, 0)), SLOW_RATE, {}, "samples"),
        (np.zeros((4, 2, 2)), SLOW_RATE, {}, "samples"),
        (np.array([["a"], ["b"]]), SLOW_RATE, {}, "samples"),
        (np.zeros((4, 1), dtype=complex), SLOW_RATE, {}, "samples"),
        (np.zeros((4, 1)), -1.0, {}, "parameter rate"),
        (np.zeros((4, 1)), float("nan"), {}, "parameter rate"),
        (np.zeros((4, 1)), True, {}, "parameter rate"),
        (np.zeros((4, 1)), Fraction(-1, 2), {}, "parameter rate"),
        (np.zeros((4, 1)), SLOW_RATE, {"length": 8}, "parameter length"),
        (np.zeros((4, 1)), AUDIO_RATE, {"n_bands": 0}, "parameter n_bands"),
    ],
)
def test_bad_streams_and_parameters_are_one_line_errors(
    samples: Any, rate: Any, kw: dict[str, Any], where: str
) -> None:
    with pytest.raises(DataFormatError) as info:
        stream_series(samples, rate, **kw)
    assert _one_line(info).startswith(where)


@pytest.mark.parametrize(
    ("streams", "where"),
    [
        ([], "streams"),
        (np.zeros((20, 3)), "streams"),  # one stream, not a list of them
        ([np.zeros((20, 3)), np.zeros((20, 2))], "stream 1"),
        ([np.zeros((20, 3)), np.full((20, 3), np.nan)], "stream 1"),
    ],
)
def test_stream_panel_names_the_stream_it_refuses(streams: Any, where: str) -> None:
    with pytest.raises(DataFormatError) as info:
        stream_panel(streams, SLOW_RATE, length=16)
    assert _one_line(info).startswith(where)


# -- the featurizer --------------------------------------------------------------------------------
@needs_sktime
@pytest.mark.parametrize(("make", "rate", "channels"), [(_slow, SLOW_RATE, 3), (_audio, AUDIO_RATE, 8)])
def test_features_of_slow_and_audio_streams(make: Callable[..., Any], rate: float, channels: int) -> None:
    streams, _ = make(6)
    f = MiniRocketFeaturizer(rate=rate, **FAST).fit(streams)
    F = f.transform(streams)
    assert F.shape == (6, N_PPV + channels) and F.dtype == np.float64 and f.n_features_out_ == N_PPV + channels
    assert f.n_channels_ == channels and f.n_timepoints_ == 32
    assert ((F[:, :N_PPV] >= 0) & (F[:, :N_PPV] <= 1)).all()  # proportions of positive values
    assert np.array_equal(f.fit_transform(streams), F)
    # the same computation as the project's MiniRocketTransformer (checked against the authors' code),
    # then each series channel's mean
    panel = stream_panel(streams, rate, length=32, n_bands=8)
    reference = MiniRocketTransformer(num_kernels=N_PPV, random_state=0).fit(panel)
    assert np.array_equal(reference.transform(panel), F[:, :N_PPV])
    assert np.allclose(F[:, N_PPV:], panel.mean(axis=2))
    assert np.array_equal(MiniRocketFeaturizer(rate=rate, **FAST).fit_panel(panel).transform_panel(panel), F)


@needs_sktime
def test_level_bins_are_time_major_channel_means_and_zero_leaves_only_minirocket() -> None:
    streams, _ = _slow(5)
    panel = stream_panel(streams, SLOW_RATE, length=32)
    F = MiniRocketFeaturizer(rate=SLOW_RATE, level_bins=4, **FAST).fit(streams).transform(streams)
    levels = F[:, N_PPV:].reshape(5, 4, 3)
    assert np.allclose(levels[:, 1, 2], panel[:, 2, 8:16].mean(axis=1))
    pure = MiniRocketFeaturizer(rate=SLOW_RATE, level_bins=0, **FAST).fit(streams).transform(streams)
    assert np.array_equal(pure, F[:, :N_PPV])


@needs_sktime
def test_the_levels_carry_the_offsets_that_minirocket_half_ignores() -> None:
    # MiniRocket's kernels sum to zero: the features that skip the padded ends cannot see a
    # constant offset of a channel, which is why the levels are there.
    streams, _ = _slow(6)
    f = MiniRocketFeaturizer(rate=SLOW_RATE, **FAST).fit(streams)
    offset = np.array([4.0, -2.0, 8.0])
    F, G = f.transform(streams), f.transform([s + offset for s in streams])
    assert np.mean(F[:, :N_PPV] == G[:, :N_PPV]) >= 0.45
    assert np.allclose(G[:, N_PPV:] - F[:, N_PPV:], offset)


@needs_sktime
def test_a_seed_fixes_the_features_and_another_seed_changes_them() -> None:
    streams, _ = _slow(8)
    state = np.random.get_state()
    a = MiniRocketFeaturizer(rate=SLOW_RATE, random_state=3, **FAST).fit(streams)
    assert np.array_equal(state[1], np.random.get_state()[1])  # NumPy's global RNG is left alone
    b = MiniRocketFeaturizer(rate=SLOW_RATE, random_state=3, **FAST).fit(streams)
    c = MiniRocketFeaturizer(rate=SLOW_RATE, random_state=4, **FAST).fit(streams)
    assert all(np.array_equal(p, q) for p, q in zip(a.parameters_, b.parameters_, strict=True))
    assert np.array_equal(a.transform(streams), b.transform(streams))
    assert not np.array_equal(a.transform(streams), c.transform(streams))
    # threads change nothing
    two = MiniRocketFeaturizer(rate=SLOW_RATE, random_state=3, n_jobs=2, **FAST).fit(streams)
    assert np.array_equal(two.transform(streams), a.transform(streams))


@needs_sktime
def test_fit_uses_only_its_rows_and_new_rows_transform_alone() -> None:
    streams, _ = _slow(12)
    train, new = streams[:8], streams[8:]
    f = MiniRocketFeaturizer(rate=SLOW_RATE, **FAST).fit(train)
    assert f.transform(new).shape == (4, N_PPV + 3)
    # each row's features depend on that row only
    both = f.transform(train + new)
    assert np.array_equal(both[:8], f.transform(train)) and np.array_equal(both[8:], f.transform(new))
    assert np.array_equal(f.transform(new[1:2])[0], both[9])
    # the biases come from the fit rows: other rows give others, the same rows the same
    other = MiniRocketFeaturizer(rate=SLOW_RATE, **FAST).fit(new)
    assert not np.array_equal(other.parameters_[4], f.parameters_[4])
    again = MiniRocketFeaturizer(rate=SLOW_RATE, **FAST).fit([s.copy() for s in train])
    assert np.array_equal(again.parameters_[4], f.parameters_[4])


@needs_sktime
@pytest.mark.parametrize(("make", "rate"), [(_slow, SLOW_RATE), (_audio, AUDIO_RATE)])
def test_features_separate_two_classes(make: Callable[..., Any], rate: float) -> None:
    streams, y = make(40, seed=1)
    f = MiniRocketFeaturizer(rate=rate, **FAST).fit(streams[:20])
    clf = make_pipeline(StandardScaler(), LogisticRegression(max_iter=2000)).fit(f.transform(streams[:20]), y[:20])
    assert np.mean(clf.predict(f.transform(streams[20:])) == y[20:]) >= 0.75  # chance: 0.5


@needs_sktime
def test_clone_and_get_params_follow_scikit_learn() -> None:
    f = MiniRocketFeaturizer(rate=AUDIO_RATE, random_state=7, **FAST)
    assert f.get_params() == {**FAST, "rate": AUDIO_RATE, "level_bins": 1, "random_state": 7, "n_jobs": 1}
    streams, _ = _audio(4)
    f.fit(streams)
    g = clone(f)
    assert g.get_params() == f.get_params() and not hasattr(g, "parameters_")
    assert np.array_equal(g.fit(streams).transform(streams), f.transform(streams))
    assert clone(f).set_params(num_kernels=84).fit(streams).transform(streams).shape == (4, 84 + 8)
    assert MiniRocketFeaturizer().num_kernels == 2_016  # 84 x 24: exactly that many features


@needs_sktime
def test_streams_unlike_the_fit_ones_are_refused() -> None:
    streams, _ = _slow(4)
    with pytest.raises(NotFittedError):
        MiniRocketFeaturizer(rate=SLOW_RATE, **FAST).transform(streams)
    f = MiniRocketFeaturizer(rate=SLOW_RATE, **FAST).fit(streams)
    with pytest.raises(DataFormatError, match="3 channel") as info:
        f.transform([s[:, :2] for s in streams])
    _one_line(info)
    with pytest.raises(DataFormatError, match="as in fit"):
        f.transform_panel(np.zeros((2, 3, 16)))
    with pytest.raises(DataFormatError, match="float32"):  # finite in float64, infinite in float32
        f.transform([np.full((10, 3), 1e39)])
    with pytest.raises(DataFormatError, match="since fit"):
        clone(f).set_params(level_bins=2).fit(streams).set_params(level_bins=3).transform(streams)


@needs_sktime
@pytest.mark.parametrize(
    ("params", "name"),
    [
        ({"num_kernels": 0}, "num_kernels"),
        ({"length": 8}, "length"),
        ({"n_bands": 0}, "n_bands"),
        ({"level_bins": -1}, "level_bins"),
        ({"level_bins": 33}, "level_bins"),  # more bins than timepoints
        ({"rate": -1.0}, "rate"),
        ({"random_state": -1}, "random_state"),
        ({"random_state": "seven"}, "random_state"),
        ({"n_jobs": 0}, "n_jobs"),
    ],
)
def test_bad_hyperparameters_are_one_line_errors_before_any_work(params: dict[str, Any], name: str) -> None:
    with pytest.raises(DataFormatError) as info:
        MiniRocketFeaturizer(**{**FAST, **params}).fit([np.full((5, 1), np.nan)])  # the stream is never read
    assert _one_line(info).startswith(f"parameter {name}")


@needs_sktime
def test_a_missing_or_changed_sktime_is_a_one_line_error(monkeypatch: pytest.MonkeyPatch) -> None:
    streams, _ = _slow(4)
    f = MiniRocketFeaturizer(rate=SLOW_RATE, **FAST).fit(streams)
    with monkeypatch.context() as m:
        m.setitem(sys.modules, "sktime.transformations.rocket._minirocket_multi_numba", None)
        with pytest.raises(SensorimotorError, match="no longer provides") as info:
            f.transform(streams)
        _one_line(info)
    with monkeypatch.context() as m:
        m.setitem(sys.modules, "sktime", None)
        with pytest.raises(MissingExtraError, match=r"sensorimotor\[peers\]"):
            f.transform(streams)


# -- the saved state -------------------------------------------------------------------------------
@pytest.fixture(scope="module")
def fitted(sktime: Any) -> tuple[MiniRocketFeaturizer, list[np.ndarray]]:
    streams, _ = _slow(10)
    return MiniRocketFeaturizer(rate=SLOW_RATE, random_state=5, **FAST).fit(streams[:6]), streams


def test_the_state_rebuilds_a_bit_identical_featurizer(fitted: tuple[MiniRocketFeaturizer, list[np.ndarray]]) -> None:
    f, streams = fitted
    meta, arrays = f.to_state()
    assert meta["format"] == STATE_FORMAT and set(arrays) == set(PARAMETER_KEYS)
    g = MiniRocketFeaturizer.from_state(meta, arrays)
    assert g.get_params() == f.get_params() and g.n_features_out_ == f.n_features_out_ == N_PPV + 3
    assert np.array_equal(g.transform(streams), f.transform(streams))
    # through the files a saved model is made of: JSON and a plain .npz
    buf = io.BytesIO()
    np.savez(buf, **arrays)
    buf.seek(0)
    with np.load(buf, allow_pickle=False) as z:
        loaded = {k: z[k] for k in z.files}
    h = MiniRocketFeaturizer.from_state(json.loads(json.dumps(meta)), loaded)
    assert np.array_equal(h.transform(streams), f.transform(streams))
    # the state is a copy: changing it changes nothing fitted
    arrays["biases"][:] = 0
    assert np.array_equal(h.transform(streams), f.transform(streams))


def _with(d: dict[str, Any], key: str, value: Any) -> dict[str, Any]:
    """``d`` with ``key`` set to ``value`` (removed where ``value`` is ``_GONE``)."""
    out = dict(d)
    if value is _GONE:
        del out[key]
    else:
        out[key] = value
    return out


_GONE = object()

#: Damages to a state: what is changed (meta or arrays, key, new value as a function of the
#: old one) and the name the error must give.
_META_DAMAGE = [
    ("format", lambda v: "something.else", "meta.format"),
    ("version", lambda v: 2, "meta.version"),
    ("length", lambda v: _GONE, "meta.length"),
    ("length", lambda v: "32", "meta.length"),
    ("length", lambda v: True, "meta.length"),
    ("length", lambda v: 8, "meta.length"),
    ("rate", lambda v: -5.0, "meta.rate"),
    ("rate", lambda v: float("nan"), "meta.rate"),
    ("rate", lambda v: "fast", "meta.rate"),
    ("rate", lambda v: AUDIO_RATE, "meta.n_channels"),  # audio has n_bands channels, not 3
    ("random_state", lambda v: -1, "meta.random_state"),
    ("n_jobs", lambda v: 0, "meta.n_jobs"),
    ("num_kernels", lambda v: 0, "meta.num_kernels"),
    ("n_channels", lambda v: 0, "meta.n_channels"),
    ("n_features", lambda v: 252, "meta.n_features"),
    ("n_features", lambda v: N_PPV, "meta.n_features"),  # the levels are missing
    ("level_bins", lambda v: _GONE, "meta.level_bins"),
    ("level_bins", lambda v: 33, "meta.level_bins"),
    ("n_features", lambda v: 1.5, "meta.n_features"),
]
_ARRAY_DAMAGE = [
    ("biases", lambda a: _GONE, "arrays.biases"),
    ("extra", lambda a: np.zeros(3), "arrays.extra"),
    ("biases", lambda a: a.astype(np.float64), "arrays.biases"),
    ("biases", lambda a: np.where(np.arange(a.size) == 0, np.float32(np.nan), a).astype(np.float32), "arrays.biases"),
    ("biases", lambda a: a[:-1], "arrays.biases"),
    ("biases", lambda a: a.reshape(2, -1), "arrays.biases"),
    ("biases", lambda a: a.astype(str), "arrays.biases"),
    ("channel_indices", lambda a: np.full_like(a, 3), "arrays.channel_indices"),
    ("channel_indices", lambda a: np.full_like(a, -1), "arrays.channel_indices"),
    ("channel_indices", lambda a: a.astype(np.float32), "arrays.channel_indices"),
    ("channel_indices", lambda a: a[:-1], "arrays.channel_indices"),
    ("dilations", lambda a: a * 100, "arrays.dilations"),
    ("dilations", lambda a: a[::-1].copy(), "arrays.dilations"),
    ("dilations", lambda a: a[:1], "arrays.num_features_per_dilation"),  # sizes no longer agree
    ("num_features_per_dilation", lambda a: a + 1, "arrays.num_features_per_dilation"),
    ("num_features_per_dilation", lambda a: np.zeros_like(a), "arrays.num_features_per_dilation"),
    ("num_channels_per_combination", lambda a: np.full_like(a, 4), "arrays.num_channels_per_combination"),
    ("num_channels_per_combination", lambda a: np.zeros_like(a), "arrays.num_channels_per_combination"),
]


@pytest.mark.parametrize(("key", "damage", "name"), _META_DAMAGE)
def test_a_damaged_meta_is_refused_naming_the_key(
    fitted: tuple[MiniRocketFeaturizer, list[np.ndarray]], key: str, damage: Callable[[Any], Any], name: str
) -> None:
    meta, arrays = fitted[0].to_state()
    with pytest.raises(DataFormatError) as info:
        MiniRocketFeaturizer.from_state(_with(meta, key, damage(meta[key])), arrays, file="model.json", where="ctx")
    assert _one_line(info).startswith(f"model.json: ctx.{name}: ")


@pytest.mark.parametrize(("key", "damage", "name"), _ARRAY_DAMAGE)
def test_damaged_arrays_are_refused_naming_the_key(
    fitted: tuple[MiniRocketFeaturizer, list[np.ndarray]], key: str, damage: Callable[[Any], Any], name: str
) -> None:
    meta, arrays = fitted[0].to_state()
    assert arrays["dilations"].size >= 2  # the ordering damage needs two dilations
    with pytest.raises(DataFormatError) as info:
        MiniRocketFeaturizer.from_state(meta, _with(arrays, key, damage(arrays.get(key))))
    assert _one_line(info).startswith(f"{name}: ")


def test_a_state_that_is_not_mappings_is_refused(fitted: tuple[MiniRocketFeaturizer, list[np.ndarray]]) -> None:
    meta, arrays = fitted[0].to_state()
    with pytest.raises(DataFormatError, match=r"^meta: a JSON object"):
        MiniRocketFeaturizer.from_state([meta], arrays)  # type: ignore[arg-type]
    with pytest.raises(DataFormatError, match=r"^arrays: a mapping"):
        MiniRocketFeaturizer.from_state(meta, list(arrays.values()))  # type: ignore[arg-type]
