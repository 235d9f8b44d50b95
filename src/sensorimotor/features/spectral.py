"""Spectral features of audio-rate streams."""

from __future__ import annotations

import numpy as np
from scipy.signal import stft

from sensorimotor.errors import SensorimotorError
from sensorimotor.features.spectrogram import mono_float


def binned_log_spectrogram(
    samples: np.ndarray, *, rate: float, n_time_bins: int = 10, n_freq_bins: int = 10, window_s: float = 0.0266
) -> np.ndarray:
    """Log power spectrogram averaged into a coarse time x frequency grid.

    The public CY101 audio features are of this kind (10 temporal x 10 frequency bins):
    a fixed-length summary of how the sound's spectrum evolves, for streams of any length.

    Parameters
    ----------
    samples : ndarray of shape (n_samples,) or (n_samples, n_channels)
        Audio; channels are averaged. Integer PCM is scaled by its full range.
    rate : float
        Sample rate in Hz.
    n_time_bins, n_freq_bins : int
        Grid size. Frequency bins are equal in log frequency between 50 Hz and the Nyquist
        frequency, as pitch is perceived.
    window_s : float
        STFT window length in seconds (sinapov2011: 26.6 ms), half-overlapping.

    Returns
    -------
    ndarray of shape (n_time_bins * n_freq_bins,)
        ``out.reshape(n_time_bins, n_freq_bins)[t, f]``: mean log10 power (+1e-10) in the cell.
    """
    x = mono_float(samples)
    if rate <= 0 or n_time_bins < 1 or n_freq_bins < 1:
        raise SensorimotorError("rate, n_time_bins and n_freq_bins must be positive")
    nperseg = max(16, round(window_s * rate))
    if x.size < nperseg:
        x = np.pad(x, (0, nperseg - x.size))
    freqs, _, z = stft(x, fs=rate, nperseg=nperseg, noverlap=nperseg // 2, boundary=None, padded=False)
    power = np.log10(np.abs(z) ** 2 + 1e-10)  # (n_freqs, n_frames)
    f_edges = np.geomspace(50.0, rate / 2, n_freq_bins + 1)
    f_index = np.clip(np.searchsorted(f_edges, freqs, side="right") - 1, 0, n_freq_bins - 1)
    t_edges = np.linspace(0, power.shape[1], n_time_bins + 1)
    out = np.empty((n_time_bins, n_freq_bins))
    for f in range(n_freq_bins):
        rows = power[f_index == f] if np.any(f_index == f) else power[[int(np.argmin(np.abs(freqs - f_edges[f])))]]
        band = rows.mean(axis=0)
        for t in range(n_time_bins):
            a = int(np.floor(t_edges[t]))
            b = max(a + 1, int(np.floor(t_edges[t + 1])))
            out[t, f] = band[a:b].mean() if a < band.size else band[-1]
    return out.ravel()
