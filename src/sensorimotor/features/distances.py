"""Pairwise squared Euclidean distances: fast where that is safe, exact where it is not.

The expansion ``|a|^2 + |b|^2 - 2 a.b`` turns an all-pairs distance matrix into one matrix
product, but it cancels: for two rows that are close compared with their norms the rounding
error of the three terms is larger than the distance itself, so a row's distance to a copy of
itself comes out as ``1e-8`` instead of 0, and whether it does depends on the BLAS build.

:func:`squared_distances` computes the expansion and then recomputes, as a direct sum of
squared differences, every entry whose rounding bound is not small against its value. The
bound is the standard one for dot products (Higham, *Accuracy and Stability of Numerical
Algorithms*, 2002, eq. 3.5): each of ``|a|^2``, ``|b|^2`` and ``a.b`` is off by at most
``gamma_d`` times ``|a|^2``, ``|b|^2`` and ``|a| |b|``, with ``gamma_d = d u / (1 - d u)`` and
``u = 2^-53``, so the expansion is off by at most ``2 gamma_(d+2) (|a|^2 + |b|^2)``. Entries where
that bound exceeds ``sqrt(u)`` times the computed value are recomputed directly. Every entry is
then within a relative ``sqrt(u)`` (1.5e-8) of the exact distance, a duplicate row is at distance
exactly 0, and only the near-duplicates pay for the direct sum.
"""

from __future__ import annotations

import numpy as np

from sensorimotor.errors import SensorimotorError

_U = float(np.finfo(np.float64).eps) / 2.0
#: Relative accuracy every entry keeps: the expansion's value is kept only where its rounding
#: bound is below this fraction of it.
RELATIVE_ACCURACY = float(np.sqrt(_U))
#: Entries recomputed at a time: bounds the memory of the direct sums (this many rows of d).
_CHUNK_VALUES = 1 << 22


def _gamma(k: int) -> float:
    return k * _U / (1.0 - k * _U)


def squared_distances(a: np.ndarray, b: np.ndarray | None = None) -> np.ndarray:
    """Squared Euclidean distances between the rows of ``a`` and ``b``, batched over leading axes.

    Parameters
    ----------
    a : ndarray of shape (..., n, d)
    b : ndarray of shape (..., m, d), optional
        Defaults to ``a``: then the result is exactly symmetric with an exactly zero diagonal.

    Returns
    -------
    ndarray of shape (..., n, m)
        Non-negative; each entry within a relative :data:`RELATIVE_ACCURACY` of the exact value,
        and exactly 0 for equal rows.
    """
    x = np.asarray(a, dtype=np.float64)
    same = b is None
    y = x if same else np.asarray(b, dtype=np.float64)
    if x.ndim < 2 or y.ndim != x.ndim or x.shape[-1] != y.shape[-1] or x.shape[:-2] != y.shape[:-2]:
        raise SensorimotorError(
            f"squared distances need rows of one length, (..., n, d) and (..., m, d); got {x.shape} and {y.shape}"
        )
    d = x.shape[-1]
    nx = np.einsum("...ij,...ij->...i", x, x)
    ny = nx if same else np.einsum("...ij,...ij->...i", y, y)
    scale = nx[..., :, None] + ny[..., None, :]
    D = scale - 2.0 * np.matmul(x, np.swapaxes(y, -1, -2))
    # Where the expansion's rounding bound is not below RELATIVE_ACCURACY of its value.
    suspect = np.nonzero(2.0 * _gamma(d + 2) * scale >= RELATIVE_ACCURACY * D)
    if suspect[0].size:
        batch, rows, cols = suspect[:-2], suspect[-2], suspect[-1]
        step = max(1, _CHUNK_VALUES // max(d, 1))
        for s in range(0, rows.size, step):
            part = slice(s, s + step)
            lead = tuple(i[part] for i in batch)
            diff = x[(*lead, rows[part])] - y[(*lead, cols[part])]
            D[(*lead, rows[part], cols[part])] = np.einsum("ij,ij->i", diff, diff)
    np.maximum(D, 0.0, out=D)
    if same:
        D = 0.5 * (D + np.swapaxes(D, -1, -2))
    return D


__all__ = ["RELATIVE_ACCURACY", "squared_distances"]
