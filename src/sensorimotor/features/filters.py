"""Torque stream filters of sinapov2011: spike removal and a moving average."""

from __future__ import annotations

import numpy as np
from numba import njit
from scipy.ndimage import uniform_filter1d

from sensorimotor.errors import SensorimotorError


def _as_2d(stream: np.ndarray) -> tuple[np.ndarray, bool]:
    x = np.asarray(stream, dtype=np.float64)
    if x.ndim == 1:
        return x[:, None], True
    if x.ndim != 2:
        raise SensorimotorError(f"expected a stream (n_timepoints, n_channels), got shape {x.shape}")
    return x, False


def remove_spikes(stream: np.ndarray, *, width: int = 10, n_std: float = 3.0) -> np.ndarray:
    """Replace values far from their window's median by that median.

    sinapov2011: a filter of width 10 checks each value against the median of its window
    and replaces it with the median when it lies more than 3 standard deviations away.

    Parameters
    ----------
    stream : ndarray of shape (n_timepoints,) or (n_timepoints, n_channels)
    width : int
        Window length in samples (centred; edges are padded with the edge values).
    n_std : float
        Threshold in standard deviations of the window.

    Returns
    -------
    ndarray of the same shape
    """
    if width < 2:
        raise SensorimotorError(f"width must be >= 2, got {width}")
    x, flat = _as_2d(stream)
    if x.shape[0] == 0:
        return x[:, 0] if flat else x
    left = (width - 1) // 2
    padded = np.ascontiguousarray(
        np.pad(np.asarray(x, dtype=np.float64), ((left, width - 1 - left), (0, 0)), mode="edge")
    )
    # Compiled: a window median per sample is the slowest step of loading 2,500 torque streams.
    out = _spike_kernel(padded, int(width), float(n_std))
    return out[:, 0] if flat else out


@njit(cache=True, nogil=True)
def _spike_kernel(padded: np.ndarray, width: int, n_std: float) -> np.ndarray:  # pragma: no cover - compiled
    n = padded.shape[0] - width + 1
    out = np.empty((n, padded.shape[1]))
    buf = np.empty(width)
    half = width // 2
    for c in range(padded.shape[1]):
        for t in range(n):
            total = 0.0
            for i in range(width):
                v = padded[t + i, c]
                total += v
                # Insertion sort: a window of ~10 values sorts faster this way than with sort().
                j = i
                while j > 0 and buf[j - 1] > v:
                    buf[j] = buf[j - 1]
                    j -= 1
                buf[j] = v
            mean = total / width
            var = 0.0
            for i in range(width):
                var += (buf[i] - mean) ** 2
            std = np.sqrt(var / width)
            median = buf[half] if width % 2 else 0.5 * (buf[half - 1] + buf[half])
            x = padded[t + (width - 1) // 2, c]
            out[t, c] = median if abs(x - median) > n_std * std else x
    return out


def moving_average(stream: np.ndarray, *, width: int = 10) -> np.ndarray:
    """Centred moving average of ``width`` samples per channel (edges use the edge values).

    Parameters
    ----------
    stream : ndarray of shape (n_timepoints,) or (n_timepoints, n_channels)
    width : int

    Returns
    -------
    ndarray of the same shape
    """
    if width < 1:
        raise SensorimotorError(f"width must be >= 1, got {width}")
    x, flat = _as_2d(stream)
    if x.shape[0] == 0:
        return x[:, 0] if flat else x
    out = uniform_filter1d(x, size=width, axis=0, mode="nearest")
    return out[:, 0] if flat else out
