"""Temporal binning: a stream summarised as the mean of each channel in equal time bins.

This is how the public CY101 haptic features were made (10 bins x 7 joint torques); it
turns streams of any length into fixed-length vectors.
"""

from __future__ import annotations

from itertools import pairwise

import numpy as np

from sensorimotor.errors import SensorimotorError


def temporal_bin_means(stream: np.ndarray, *, n_bins: int = 10) -> np.ndarray:
    """Mean of each channel in ``n_bins`` equal time bins, flattened time-major.

    Parameters
    ----------
    stream : ndarray of shape (n_timepoints, n_channels)
    n_bins : int
        Number of bins; a stream shorter than ``n_bins`` repeats its samples (nearest
        neighbour) so that every bin has one.

    Returns
    -------
    ndarray of shape (n_bins * n_channels,)
        ``out.reshape(n_bins, n_channels)[t, c]`` is channel c's mean in bin t.
    """
    x = np.asarray(stream, dtype=np.float64)
    if x.ndim == 1:
        x = x[:, None]
    if x.ndim != 2 or x.shape[0] == 0:
        raise SensorimotorError(f"expected a non-empty stream (n_timepoints, n_channels), got shape {x.shape}")
    if n_bins < 1:
        raise SensorimotorError(f"n_bins must be >= 1, got {n_bins}")
    if x.shape[0] < n_bins:
        x = x[np.floor(np.linspace(0, x.shape[0], n_bins, endpoint=False)).astype(int)]
    edges = np.linspace(0, x.shape[0], n_bins + 1).round().astype(int)
    return np.stack([x[a:b].mean(axis=0) for a, b in pairwise(edges)]).ravel()
