"""sinapov2011's torque filters and audio spectrogram."""

from __future__ import annotations

import numpy as np
import pytest

from sensorimotor.errors import SensorimotorError
from sensorimotor.features import compute_spectrogram, moving_average, remove_spikes


def test_spikes_are_replaced_by_the_window_median() -> None:
    rng = np.random.default_rng(0)
    x = np.sin(np.linspace(0, 6, 500))[:, None] + 0.01 * rng.normal(size=(500, 2))
    spiky = x.copy()
    spiky[[50, 200, 420], 0] += 5.0
    clean = remove_spikes(spiky)
    assert clean.shape == x.shape
    assert np.abs(clean[[50, 200, 420], 0] - x[[50, 200, 420], 0]).max() < 0.1
    # Ordinary samples are left alone (almost all of them).
    assert np.mean(clean == spiky) > 0.95
    np.testing.assert_array_equal(remove_spikes(x[:, 0]), remove_spikes(x)[:, 0])


def test_moving_average() -> None:
    x = np.zeros(50)
    x[25] = 10.0
    y = moving_average(x, width=10)
    assert y.shape == x.shape and y.max() == pytest.approx(1.0) and y.sum() == pytest.approx(10.0)
    with pytest.raises(SensorimotorError):
        moving_average(x, width=0)
    with pytest.raises(SensorimotorError):
        remove_spikes(x, width=1)


def test_spectrogram_shape_and_band() -> None:
    rate = 44100
    t = np.arange(rate) / rate
    low = compute_spectrogram(np.sin(2 * np.pi * 500 * t), rate=rate)
    high = compute_spectrogram(np.sin(2 * np.pi * 15000 * t), rate=rate)
    # 1 s with a 26.6 ms window and a 10 ms hop: 98 frames of 33 bins.
    assert low.shape == (98, 33)
    assert low.mean(axis=0).argmax() < high.mean(axis=0).argmax()
    assert low.min() >= 0.0 and low.max() == pytest.approx(1.0)
    assert compute_spectrogram((t[:100] * 1000).astype(np.int16), rate=rate).shape == (1, 33)
    with pytest.raises(SensorimotorError):
        compute_spectrogram(np.array([]), rate=rate)


@pytest.mark.parametrize("width", [2, 3, 10, 11])
def test_remove_spikes_matches_a_plain_numpy_window_median(width: int) -> None:
    from numpy.lib.stride_tricks import sliding_window_view

    rng = np.random.default_rng(width)
    x = rng.normal(size=(300, 4))
    x[::37] += 20.0
    left = (width - 1) // 2
    windows = sliding_window_view(np.pad(x, ((left, width - 1 - left), (0, 0)), mode="edge"), width, axis=0)
    median, std = np.median(windows, axis=-1), windows.std(axis=-1)
    expected = np.where(np.abs(x - median) > 3.0 * std, median, x)
    assert np.allclose(remove_spikes(x, width=width), expected)
