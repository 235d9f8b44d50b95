"""The log-normalised DFT spectrogram of sinapov2011's audio features."""

from __future__ import annotations

from itertools import pairwise

import numpy as np
from numpy.lib.stride_tricks import sliding_window_view

from sensorimotor.errors import SensorimotorError


def mono_float(samples: np.ndarray) -> np.ndarray:
    """Audio as one float64 channel: integer PCM scaled by its full range, channels averaged.

    Parameters
    ----------
    samples : ndarray of shape (n_samples,) or (n_samples, n_channels)

    Returns
    -------
    ndarray of shape (n_samples,)
    """
    x = np.asarray(samples)
    if np.issubdtype(x.dtype, np.integer):
        x = x.astype(np.float64) / float(np.iinfo(x.dtype).max + 1)
    x = np.asarray(x, dtype=np.float64)
    if x.ndim == 2:
        x = x.mean(axis=1)
    if x.ndim != 1 or x.size == 0:
        raise SensorimotorError(f"expected a non-empty audio stream, got shape {np.shape(samples)}")
    return x


def compute_spectrogram(
    samples: np.ndarray,
    *,
    rate: float,
    n_bins: int = 33,
    window_s: float = 0.0266,
    hop_s: float = 0.010,
) -> np.ndarray:
    """Log-normalised DFT spectrogram: one ``n_bins`` column per hop.

    Each frame of ``window_s`` seconds (Hamming window) is transformed; its power spectrum
    is averaged into ``n_bins`` equal-width bands from 0 Hz to the Nyquist frequency (the
    paper's 2^5 + 1 = 33 bins), then ``log(1 + power / mean power)`` and scaled so the
    whole spectrogram lies in [0, 1].

    Parameters
    ----------
    samples : ndarray of shape (n_samples,) or (n_samples, n_channels)
        Audio; channels are averaged; integer PCM is scaled by its full range.
    rate : float
        Sample rate in Hz.
    n_bins : int
        Frequency bins per column.
    window_s, hop_s : float
        Frame length and hop in seconds (sinapov2011: 26.6 ms and 10 ms).

    Returns
    -------
    ndarray of shape (n_frames, n_bins)
        Row t is the column vector of frame t (a sequence of ``n_bins``-D vectors, the input
        of the auditory SOM). A clip shorter than one window gives one frame.
    """
    x = mono_float(samples)
    if rate <= 0 or n_bins < 1 or window_s <= 0 or hop_s <= 0:
        raise SensorimotorError("rate, n_bins, window_s and hop_s must be positive")
    win = max(2, round(window_s * rate))
    hop = max(1, round(hop_s * rate))
    if x.size < win:
        x = np.pad(x, (0, win - x.size))
    frames = sliding_window_view(x, win)[::hop] * np.hamming(win)
    power = np.abs(np.fft.rfft(frames, axis=1)) ** 2  # (n_frames, win // 2 + 1)
    edges = np.linspace(0, power.shape[1], n_bins + 1).round().astype(int)
    edges[1:] = np.maximum(edges[1:], edges[:-1] + 1)
    edges = np.minimum(edges, power.shape[1])
    banded = np.stack(
        [power[:, a:b].mean(axis=1) if b > a else power[:, -1] for a, b in pairwise(edges.tolist())],
        axis=1,
    )
    logp = np.log1p(banded / max(float(banded.mean()), 1e-30))
    top = float(logp.max())
    return logp / top if top > 0 else logp
