"""Torque correlation patterns of stream segments (koonce).

Koonce et al. cut the joint torque stream into 10 s segments overlapping by 50 %, describe
each segment by the 7 x 7 matrix of Pearson correlations between its joints' torques and
compare two segments by the Frobenius norm of the difference of their matrices. These are
pure functions of arrays: the stream of one trial, a stack of segments, a stack of matrices.
"""

from __future__ import annotations

from numbers import Real

import numpy as np
from sklearn.utils import check_scalar

from sensorimotor.errors import SensorimotorError
from sensorimotor.features.distances import squared_distances


def segment_bounds(n_timepoints: int, *, rate: float, length: float = 10.0, overlap: float = 0.5) -> np.ndarray:
    """Start and stop samples of the full segments of a stream.

    Segments of ``length`` seconds start every ``length * (1 - overlap)`` seconds from the
    stream's first sample; a trailing part shorter than ``length`` makes no segment.

    Parameters
    ----------
    n_timepoints : int
        Samples in the stream.
    rate : float
        Sample rate in Hz.
    length : float
        Segment length in seconds (the paper: 10).
    overlap : float
        Fraction of a segment shared with the next, in [0, 1) (the paper: 0.5).

    Returns
    -------
    ndarray of int, shape (n_segments, 2)
        ``[start, stop)`` sample indices; empty (0, 2) when the stream is shorter than a segment.
    """
    try:
        for name, value in (("rate", rate), ("length", length)):
            # Open at both ends: check_scalar lets infinity through otherwise (and NaN always).
            check_scalar(value, name, Real, min_val=0.0, max_val=np.inf, include_boundaries="neither")
            if np.isnan(value):
                raise ValueError(f"{name} == nan, must be > 0.0.")
    except (TypeError, ValueError) as exc:
        raise SensorimotorError(str(exc)) from None
    rate, length = float(rate), float(length)
    if not 0.0 <= float(overlap) < 1.0:
        raise SensorimotorError(f"overlap must be in [0, 1), got {overlap!r}")
    n = round(length * rate)
    hop = max(round(length * (1.0 - float(overlap)) * rate), 1)
    if n < 2:
        raise SensorimotorError(f"a segment of {length} s at {rate} Hz has fewer than 2 samples")
    if int(n_timepoints) < n:
        return np.empty((0, 2), dtype=np.int64)
    starts = np.arange(0, int(n_timepoints) - n + 1, hop, dtype=np.int64)
    return np.stack([starts, starts + n], axis=1)


def correlation_matrices(segments: np.ndarray) -> np.ndarray:
    """Pearson correlation matrix between the channels of each segment.

    A channel that is constant within a segment has no defined correlation: its entries
    are 0 off the diagonal (uncorrelated) and 1 on it, so that every matrix stays finite.

    Parameters
    ----------
    segments : ndarray of shape (n_segments, n_timepoints, n_channels) or (n_timepoints, n_channels)
        Equal-length segments (a 2-D array is one segment).

    Returns
    -------
    ndarray of shape (n_segments, n_channels, n_channels), or (n_channels, n_channels) for one segment
        Symmetric, ones on the diagonal, values in [-1, 1].
    """
    x = np.asarray(segments, dtype=np.float64)
    single = x.ndim == 2
    if single:
        x = x[None]
    if x.ndim != 3 or x.shape[1] < 2 or x.shape[2] < 1:
        raise SensorimotorError(
            f"expected segments of shape (n_segments, n_timepoints >= 2, n_channels), got {np.shape(segments)}"
        )
    if not np.isfinite(x).all():
        raise SensorimotorError("segment values must be finite (no NaN or inf)")
    xc = x - x.mean(axis=1, keepdims=True)
    cov = np.einsum("stc,std->scd", xc, xc)
    var = np.einsum("scc->sc", cov)
    # Relative to the channel's scale: a constant channel's centred values are round-off.
    scale = np.einsum("stc,stc->sc", x, x)
    ok = var > 1e-20 * np.maximum(scale, 1e-300)
    sd = np.sqrt(np.where(ok, var, 1.0))
    corr = cov / (sd[:, :, None] * sd[:, None, :])
    corr = np.where(ok[:, :, None] & ok[:, None, :], corr, 0.0)
    np.clip(corr, -1.0, 1.0, out=corr)
    idx = np.arange(x.shape[2])
    corr[:, idx, idx] = 1.0
    return corr[0] if single else corr


def stream_correlations(
    stream: np.ndarray, *, rate: float, length: float = 10.0, overlap: float = 0.5
) -> tuple[np.ndarray, np.ndarray]:
    """Cut one stream into segments and give each segment's correlation matrix.

    Parameters
    ----------
    stream : ndarray of shape (n_timepoints, n_channels)
    rate, length, overlap
        As in :func:`segment_bounds`.

    Returns
    -------
    bounds : ndarray of int, shape (n_segments, 2)
    matrices : ndarray of shape (n_segments, n_channels, n_channels)
    """
    x = np.asarray(stream, dtype=np.float64)
    if x.ndim != 2:
        raise SensorimotorError(f"expected a stream of shape (n_timepoints, n_channels), got {np.shape(stream)}")
    bounds = segment_bounds(x.shape[0], rate=rate, length=length, overlap=overlap)
    if bounds.shape[0] == 0:
        return bounds, np.empty((0, x.shape[1], x.shape[1]))
    n = int(bounds[0, 1] - bounds[0, 0])
    # Overlapping segments as a strided view: no copy of the stream per segment.
    windows = np.lib.stride_tricks.sliding_window_view(x, n, axis=0)[bounds[:, 0]]  # (s, c, n)
    return bounds, correlation_matrices(np.swapaxes(windows, 1, 2))


def upper_triangle(matrices: np.ndarray) -> np.ndarray:
    """The entries above the diagonal of each (symmetric) matrix, row by row.

    Parameters
    ----------
    matrices : ndarray of shape (n, c, c) or (c, c)

    Returns
    -------
    ndarray of shape (n, c (c - 1) / 2), or (c (c - 1) / 2,) for one matrix
        For 7 joints, 21 features per segment.
    """
    m = np.asarray(matrices, dtype=np.float64)
    if m.ndim < 2 or m.shape[-1] != m.shape[-2]:
        raise SensorimotorError(f"expected square matrices (n, c, c), got shape {np.shape(matrices)}")
    i, j = np.triu_indices(m.shape[-1], k=1)
    return m[..., i, j]


def frobenius_distances(a: np.ndarray, b: np.ndarray | None = None) -> np.ndarray:
    """Frobenius norm of the difference of every pair of matrices.

    ``d_AB = sqrt(sum_ij (M_ij^(A) - M_ij^(B))^2)`` (the paper's distance between segments).

    Parameters
    ----------
    a : ndarray of shape (n, c, c)
    b : ndarray of shape (m, c, c), optional
        Defaults to ``a`` (the symmetric all-pairs matrix, zero diagonal).

    Returns
    -------
    ndarray of shape (n, m)
    """
    x = np.asarray(a, dtype=np.float64)
    if x.ndim != 3:
        raise SensorimotorError(f"expected matrices of shape (n, c, c), got {np.shape(a)}")
    fa = x.reshape(x.shape[0], -1)
    if b is None:
        return np.sqrt(squared_distances(fa, None))
    fb = np.asarray(b, dtype=np.float64).reshape(np.shape(b)[0], -1)
    if fb.shape[1] != fa.shape[1]:
        raise SensorimotorError(f"matrices of different sizes: {np.shape(a)[1:]} and {np.shape(b)[1:]}")
    return np.sqrt(squared_distances(fa, fb))


__all__ = [
    "correlation_matrices",
    "frobenius_distances",
    "segment_bounds",
    "stream_correlations",
    "upper_triangle",
]
