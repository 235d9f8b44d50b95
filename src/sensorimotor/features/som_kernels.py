"""The compiled kernels of :class:`~sensorimotor.features.som.SOMQuantizer` (numba).

The online Kohonen training loop (one vector at a time, Gaussian neighbourhood, the schedule
of :mod:`sensorimotor.features.som`) and the best-matching-unit search: squared distances
from a tile of vectors to every node by the norm expansion, with a bound on its rounding
error so that rows whose two best nodes are too close to call are redone exactly.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

__all__ = ["argmin_with_margin", "row_norms", "sq_distances_to", "train_online"]


@njit(cache=True, nogil=True)
def sq_distances_to(
    x: np.ndarray, weights_t: np.ndarray, dist: np.ndarray
) -> None:  # pragma: no cover - compiled
    """``dist[j] = sum_k (x[k] - weights_t[k, j])^2``, summed over k in order."""
    n_features, n_nodes = weights_t.shape
    for j in range(n_nodes):
        dist[j] = 0.0
    for k in range(n_features):
        xk = x[k]
        wk = weights_t[k]
        for j in range(n_nodes):
            diff = xk - wk[j]
            dist[j] += diff * diff


# Inlined into the training loop (numba IR): a call per update would cost an indirect jump
# and keep LLVM from optimising across it.
@njit(cache=True, nogil=True, inline="always")
def _neighbourhood_gain(
    best: int,
    n_rows: int,
    n_cols: int,
    alpha: float,
    sigma: float,
    g: np.ndarray,
    gain: np.ndarray,
) -> None:  # pragma: no cover - compiled
    """``gain[j] = alpha * exp(-|grid_j - grid_best|^2 / (2 sigma^2))`` for every node, in place.

    ``g`` (max(n_rows, n_cols),) float64 is scratch space, ``gain`` (n_nodes,) float64 the
    output; node ``j`` sits at row ``j // n_cols``, column ``j % n_cols``.
    """
    coef = -0.5 / (sigma * sigma)
    # The Gaussian is separable on the grid and depends on |row/col offset| only:
    # n_side exps per update instead of n_nodes.
    for m in range(g.shape[0]):
        g[m] = math.exp(coef * m * m)
    b_row = best // n_cols
    b_col = best - b_row * n_cols
    for r in range(n_rows):
        h_r = alpha * g[abs(r - b_row)]
        for c in range(n_cols):
            gain[r * n_cols + c] = h_r * g[abs(c - b_col)]


@njit(cache=True, nogil=True)
def train_online(
    data: np.ndarray,
    order: np.ndarray,
    weights_t: np.ndarray,
    n_rows: int,
    n_cols: int,
    learning_rate: float,
    sigma0: float,
    sigma_final: float,
) -> None:  # pragma: no cover - compiled; exercised through SOMQuantizer.fit
    """Exact online Kohonen updates, in place.

    ``data`` (n_train, n_features) float64, ``order`` (n_epochs, n_train) int64 row order of
    each epoch, ``weights_t`` (n_features, n_nodes) float64. Weights are stored feature-major
    so that the inner loops run over nodes: they vectorise without reassociating any sum
    (no fastmath), so the arithmetic does not depend on the CPU's vector width.
    Each update pass also accumulates the next vector's distances to the updated weights
    (the same operations in the same order as a separate pass, one sweep instead of two).
    """
    n_epochs, n_train = order.shape
    n_features, n_nodes = weights_t.shape
    total = n_epochs * n_train
    log_ratio = math.log(sigma_final / sigma0)
    n_side = max(n_rows, n_cols)
    dist = np.empty(n_nodes, dtype=np.float64)
    gain = np.empty(n_nodes, dtype=np.float64)
    g = np.empty(n_side, dtype=np.float64)
    # The epoch's vectors copied in visiting order, plus the next epoch's first: the copy's
    # loads are independent and overlap, whereas random rows read inside the update loop
    # stall it once per update.
    epoch_data = np.empty((n_train + 1, n_features), dtype=np.float64)
    t = 0
    for epoch in range(n_epochs):
        for step in range(n_train + 1):
            # Row n_train: the next epoch's first vector (any vector after the last epoch).
            src = order[epoch, step] if step < n_train else order[min(epoch + 1, n_epochs - 1), 0]
            for k in range(n_features):  # explicit: twice as fast as a row-slice copy
                epoch_data[step, k] = data[src, k]
        if epoch == 0:
            sq_distances_to(epoch_data[0], weights_t, dist)
        for step in range(n_train):
            x = epoch_data[step]
            best = 0
            best_d = dist[0]
            for j in range(1, n_nodes):
                if dist[j] < best_d:  # strict: ties go to the lowest index
                    best_d = dist[j]
                    best = j
            frac = t / total
            alpha = learning_rate * (1.0 - frac)
            sigma = sigma0 * math.exp(frac * log_ratio)
            _neighbourhood_gain(best, n_rows, n_cols, alpha, sigma, g, gain)
            y = epoch_data[step + 1]
            for j in range(n_nodes):
                dist[j] = 0.0
            # Two features per sweep over the nodes (half the loop overhead and the dist
            # loads/stores); dist still accumulates feature by feature, in order.
            for k in range(0, n_features - 1, 2):
                xa = x[k]
                xb = x[k + 1]
                ya = y[k]
                yb = y[k + 1]
                wa = weights_t[k]
                wb = weights_t[k + 1]
                for j in range(n_nodes):
                    g_j = gain[j]
                    w1 = wa[j] + g_j * (xa - wa[j])
                    w2 = wb[j] + g_j * (xb - wb[j])
                    wa[j] = w1
                    wb[j] = w2
                    d1 = ya - w1
                    d2 = yb - w2
                    dist[j] = (dist[j] + d1 * d1) + d2 * d2
            if n_features % 2:
                k = n_features - 1
                xk = x[k]
                yk = y[k]
                wk = weights_t[k]
                for j in range(n_nodes):
                    w = wk[j] + gain[j] * (xk - wk[j])
                    wk[j] = w
                    diff = yk - w
                    dist[j] += diff * diff
            t += 1


@njit(cache=True, nogil=True, fastmath={"reassoc", "contract", "nsz", "arcp"})
def row_norms(block: np.ndarray, out: np.ndarray) -> None:  # pragma: no cover - compiled
    """Euclidean norm of each row of ``block`` (n, n_features) into ``out`` (>= n,).

    Feeds only the error bound of :func:`argmin_with_margin`, so reassociated (vectorised)
    sums are fine; NaN and inf still propagate (no ``nnan``/``ninf`` flags), which is how
    non-finite input reaches the exact path and its error message.
    """
    n, n_features = block.shape
    zero = block.dtype.type(0.0)
    for i in range(n):
        # Accumulate in the block's precision: float32 sums run twice as wide.
        acc = zero
        for k in range(n_features):
            acc += block[i, k] * block[i, k]
        out[i] = math.sqrt(np.float64(acc))


@njit(cache=True, nogil=True)
def argmin_with_margin(
    cross: np.ndarray,
    offsets: np.ndarray,
    x_norms: np.ndarray,
    coef_xw: float,
    coef_w: float,
    w_max: float,
    bmu: np.ndarray,
    unsure: np.ndarray,
    tile: np.ndarray,
    best: np.ndarray,
    second: np.ndarray,
    arg: np.ndarray,
) -> None:  # pragma: no cover - compiled; exercised through SOMQuantizer.predict
    """Per row ``i``, the argmin over nodes of ``offsets - 2 cross[i]``, and near-ties.

    ``cross`` (n, n_nodes) = x . w' with w' = w - c the centred prototypes, ``offsets``
    (n_nodes,) = |w'|^2 + 2 c.w', both float32 or both float64: a score is the squared
    distance less |x - c|^2, a constant per vector, so it has the same argmin.
    ``x_norms`` (>= n,) float64 norms of the vectors. Scratch: ``tile`` (n_nodes, T) of the
    scores' dtype, ``best``, ``second`` (T,) of that dtype, ``arg`` (T,) int32. Rows go
    through in tiles of T, transposed into ``tile`` so that the inner loop runs over
    vectors with branch-free selects (it vectorises). A vector is unsure when the gap
    between its best two scores is within twice the bound on a score's rounding error,
    ``coef_xw |x| w_max + coef_w``, or when anything is NaN (non-finite input); the caller
    checks and recomputes those rows exactly.
    """
    n, n_nodes = cross.shape
    size = tile.shape[1]
    two = cross.dtype.type(2.0)
    for i0 in range(0, n, size):
        m = min(size, n - i0)
        for ii in range(m):
            for j in range(n_nodes):
                tile[j, ii] = offsets[j] - two * cross[i0 + ii, j]
        for ii in range(size):
            best[ii] = np.inf
            second[ii] = np.inf
            arg[ii] = 0
        for j in range(n_nodes):
            row = tile[j]
            jj = np.int32(j)
            for ii in range(size):
                s = row[ii]
                b = best[ii]
                lower = s < b  # strict: ties go to the lowest index
                second[ii] = min(second[ii], max(s, b))
                best[ii] = s if lower else b
                arg[ii] = jj if lower else arg[ii]
        for ii in range(m):
            i = i0 + ii
            bmu[i] = arg[ii]
            bound = coef_xw * x_norms[i] * w_max + coef_w
            gap = np.float64(second[ii]) - np.float64(best[ii])
            # Written so that NaN counts as unsure.
            unsure[i] = not gap > 2.0 * bound
