"""Binned log spectrograms."""

from __future__ import annotations

import numpy as np
import pytest

from sensorimotor.errors import SensorimotorError
from sensorimotor.features import binned_log_spectrogram


def test_tone_lands_in_its_band() -> None:
    rate = 8000
    t = np.arange(rate) / rate
    low = binned_log_spectrogram(np.sin(2 * np.pi * 100 * t), rate=rate, n_time_bins=4, n_freq_bins=8)
    high = binned_log_spectrogram(np.sin(2 * np.pi * 3000 * t), rate=rate, n_time_bins=4, n_freq_bins=8)
    assert low.shape == high.shape == (32,)
    assert low.reshape(4, 8).mean(axis=0).argmax() < high.reshape(4, 8).mean(axis=0).argmax()


def test_int16_is_scaled_and_short_clips_work() -> None:
    x = (np.random.default_rng(0).normal(size=200) * 1000).astype(np.int16)
    out = binned_log_spectrogram(x[:, None], rate=44100)
    assert out.shape == (100,) and np.isfinite(out).all()
    louder = binned_log_spectrogram((x.astype(np.int32) * 4).astype(np.int16)[:, None], rate=44100)
    assert louder.mean() > out.mean()


def test_errors() -> None:
    with pytest.raises(SensorimotorError):
        binned_log_spectrogram(np.array([]), rate=8000)
    with pytest.raises(SensorimotorError):
        binned_log_spectrogram(np.ones(100), rate=0)
