"""Unsupervised order discovery from a similarity matrix (sinapov2016).

Two estimators that turn an object-by-object similarity matrix into an ordered list of
clusters (objects in the same cluster are tied):

* :class:`ChainFormOrder`: Kemp & Tenenbaum's (2008) structural-form model restricted to
  the *chain* form, as methods.md section 4 describes it. Clusters sit on a path; every
  object is a leaf attached to its cluster. With edge weights ``1/length`` the graph's
  precision is ``J = Laplacian + diag(1/sigma^2 on object nodes)`` and the objects'
  covariance is ``Sigma = (J^-1)`` restricted to the objects. The similarity matrix ``S``
  stands in for the sample covariance of ``m`` virtual features::

      log p(S | structure, lengths) = m [-1/2 log|Sigma| - n/2 log 2 pi - 1/2 tr(S Sigma^-1)]

  Edge lengths and ``1/sigma`` have exponential priors (mean ``prior_mean``); each cluster
  past the first costs ``cluster_cost`` nats. The search starts from one cluster and
  repeatedly splits the cluster whose best split (seed pairs, then the other members placed
  greedily) most improves the posterior, inserting the new cluster next to it on the path;
  then it moves single objects between clusters while that helps. It stops when a split
  gains ``tol`` nats or less. Edge lengths are optimised by L-BFGS on log lengths. Beyond
  the methods page, the search also reverses blocks of clusters (2-opt on the path) when that
  helps: without it a greedy split can leave the chain folded, a local optimum that
  single-object moves cannot leave.

* :class:`SpectralSeriation`: the baseline, objects sorted by the Fiedler vector of
  ``L = D - S``.

Why the likelihood is cheap: with every leaf edge the same length (one shared leaf weight
``w``), the objects' precision is a Schur complement whose log-determinant and trace need
only two tridiagonal K x K matrices and the cluster block sums ``M = E^T S E`` of ``S``
(``E``: the n x K membership matrix), so scoring a structure costs O(K^2) after O(n + K)
to update ``M`` when one object changes cluster. Splits and moves are scored with the
current lengths (numba kernels); only the most promising splits get an L-BFGS fit.
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass
from typing import Any

import numba
import numpy as np
from scipy.optimize import minimize
from sklearn.base import BaseEstimator, ClusterMixin
from sklearn.utils import check_array
from sklearn.utils.validation import check_is_fitted, validate_data

from sensorimotor.errors import DataFormatError, SensorimotorError

_LOG_2PI = math.log(2.0 * math.pi)
#: Bounds of the optimised log edge lengths (and log 1/sigma): keeps J well conditioned.
_LOG_BOUNDS = (math.log(1e-4), math.log(1e4))


# -- preparing the similarity matrix -------------------------------------------------------
def similarity_to_covariance(similarity: np.ndarray, *, psd: bool = True) -> np.ndarray:
    """The covariance-like matrix the chain model is fitted to.

    ``S = (R + R^T) / 2`` with the diagonal set to the largest off-diagonal value, shifted
    and scaled to ``[0, 1]``, and (when ``psd``) projected onto the positive semidefinite
    cone by clipping negative eigenvalues, as methods.md section 4 prescribes.

    Parameters
    ----------
    similarity : ndarray of shape (n, n)
        Any non-negative-ish similarity, possibly asymmetric (a kNN-count matrix).
    psd : bool
        Clip negative eigenvalues.

    Returns
    -------
    ndarray of shape (n, n)
        Symmetric, entries in [0, 1] before the projection, unit diagonal.
    """
    R = np.asarray(similarity, dtype=np.float64)
    if R.ndim != 2 or R.shape[0] != R.shape[1]:
        raise SensorimotorError(f"similarity matrix: expected a square 2-D array, got shape {R.shape}")
    if not np.all(np.isfinite(R)):
        raise SensorimotorError("similarity matrix: expected finite values, found NaN or infinity")
    n = R.shape[0]
    S = (R + R.T) / 2.0
    if n == 1:
        return np.ones((1, 1))
    off = ~np.eye(n, dtype=bool)
    S[np.diag_indices(n)] = S[off].max()
    lo, hi = float(S.min()), float(S.max())
    S = (S - lo) / (hi - lo) if hi > lo else np.ones_like(S)
    if psd:
        vals, vecs = np.linalg.eigh(S)
        if vals.min() < -1e-12 * max(1.0, abs(vals.max())):
            S = (vecs * np.clip(vals, 0.0, None)) @ vecs.T
            S = (S + S.T) / 2.0
    return S


# -- tridiagonal algebra (numba) ----------------------------------------------------------
@numba.njit(cache=True)
def _tridiag_pivots(d: np.ndarray, a: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """LDL^T pivots and multipliers of the tridiagonal matrix with diagonal d, off-diagonal -a."""
    K = d.shape[0]
    D = np.empty(K)
    lm = np.empty(max(K - 1, 0))
    D[0] = d[0]
    for i in range(1, K):
        lm[i - 1] = -a[i - 1] / D[i - 1]
        D[i] = d[i] + lm[i - 1] * a[i - 1]
    return D, lm


@numba.njit(cache=True)
def _tridiag_inverse(D: np.ndarray, lm: np.ndarray) -> np.ndarray:
    """Full inverse from the LDL^T factors (O(K^2))."""
    K = D.shape[0]
    C = np.zeros((K, K))
    y = np.empty(K)
    for j in range(K):
        for i in range(K):
            y[i] = 0.0
        y[j] = 1.0
        for i in range(j + 1, K):
            y[i] = -lm[i - 1] * y[i - 1]
        for i in range(K):
            y[i] /= D[i]
        C[K - 1, j] = y[K - 1]
        for i in range(K - 2, -1, -1):
            C[i, j] = y[i] - lm[i] * C[i + 1, j]
    return C


@numba.njit(cache=True)
def _objective(
    sizes: np.ndarray,
    M: np.ndarray,
    trS: float,
    a: np.ndarray,
    w: float,
    s: float,
    m: float,
    want_grad: bool,
) -> tuple[float, np.ndarray, float, float]:
    """F = log|P| - tr(S P) of the chain (P: the objects' precision) and its gradient.

    Returns ``(F, dF/da, dF/dw, dF/ds)``; F is -inf when a matrix is not positive definite.
    ``m`` is unused here (kept for a uniform signature).
    """
    K = sizes.shape[0]
    n = 0.0
    for k in range(K):
        n += sizes[k]
    ratio = w * s / (w + s)
    dJ = w * sizes.copy()
    dT = ratio * sizes.copy()
    for e in range(K - 1):
        dJ[e] += a[e]
        dJ[e + 1] += a[e]
        dT[e] += a[e]
        dT[e + 1] += a[e]
    DJ, lJ = _tridiag_pivots(dJ, a)
    DT, lT = _tridiag_pivots(dT, a)
    ga = np.zeros(max(K - 1, 0))
    logdet = 0.0
    for k in range(K):
        if DJ[k] <= 0.0 or DT[k] <= 0.0:
            return -np.inf, ga, 0.0, 0.0
        logdet += math.log(DT[k]) - math.log(DJ[k])
    C = _tridiag_inverse(DJ, lJ)
    trCM = 0.0
    for i in range(K):
        for j in range(K):
            trCM += C[i, j] * M[i, j]
    F = n * math.log(w + s) + logdet - ((w + s) * trS - w * w * trCM)
    if not want_grad:
        return F, ga, 0.0, 0.0
    Tinv = _tridiag_inverse(DT, lT)
    Q = C @ M @ C
    for e in range(K - 1):
        p, q = e, e + 1
        bT = Tinv[p, p] + Tinv[q, q] - 2.0 * Tinv[p, q]
        bC = C[p, p] + C[q, q] - 2.0 * C[p, q]
        bQ = Q[p, p] + Q[q, q] - 2.0 * Q[p, q]
        ga[e] = bT - bC - w * w * bQ
    sT = 0.0
    sC = 0.0
    sQ = 0.0
    for k in range(K):
        sT += sizes[k] * Tinv[k, k]
        sC += sizes[k] * C[k, k]
        sQ += sizes[k] * Q[k, k]
    gw = n / (w + s) + (s / (w + s)) ** 2 * sT - sC - trS + 2.0 * w * trCM - w * w * sQ
    gs = n / (w + s) + (w / (w + s)) ** 2 * sT - trS
    return F, ga, gw, gs


@numba.njit(cache=True)
def _log_posterior_fixed(
    sizes: np.ndarray,
    M: np.ndarray,
    trS: float,
    a: np.ndarray,
    w: float,
    s: float,
    m: float,
    mu: float,
    cost: float,
) -> float:
    """Log posterior of a structure at fixed lengths (priors included)."""
    F, _, _, _ = _objective(sizes, M, trS, a, w, s, m, False)
    if not np.isfinite(F):
        return -np.inf
    n = 0.0
    for k in range(sizes.shape[0]):
        n += sizes[k]
    out = 0.5 * m * (F - n * _LOG_2PI)
    logmu = math.log(mu)
    for e in range(a.shape[0]):
        out += -logmu - 1.0 / (a[e] * mu)
    out += -logmu - 1.0 / (w * mu) - logmu - math.sqrt(s) / mu
    return out - cost * (sizes.shape[0] - 1)


@numba.njit(cache=True)
def _cluster_sums(S: np.ndarray, labels: np.ndarray, i: int, K: int) -> np.ndarray:
    """g[c] = sum of S[i, j] over the objects j of cluster c."""
    g = np.zeros(K)
    for j in range(S.shape[0]):
        g[labels[j]] += S[i, j]
    return g


@numba.njit(cache=True)
def _apply_move(M: np.ndarray, g: np.ndarray, sii: float, p: int, q: int) -> None:
    """Update the block sums in place for one object moving from cluster p to q."""
    K = M.shape[0]
    for c in range(K):
        M[q, c] += g[c]
        M[p, c] -= g[c]
    for c in range(K):
        M[c, q] += g[c]
        M[c, p] -= g[c]
    M[q, q] += sii
    M[p, p] += sii
    M[p, q] -= sii
    M[q, p] -= sii


@numba.njit(cache=True)
def _greedy_split(
    S: np.ndarray,
    labels: np.ndarray,
    M: np.ndarray,
    sizes: np.ndarray,
    trS: float,
    a: np.ndarray,
    w: float,
    s: float,
    m: float,
    mu: float,
    cost: float,
    k: int,
    seed_a: int,
    seed_b: int,
    order: np.ndarray,
    new_length: float,
    n_passes: int,
) -> tuple[float, np.ndarray]:
    """Split cluster k into A (stays at k, seeded with ``seed_a``) and B (a new cluster right
    after it, seeded with ``seed_b``). The other members (``order``) first join the seed they
    are more similar to, then switch sides one at a time, greedily, while that raises the
    score at the current lengths. Returns the score and the new labels."""
    n = S.shape[0]
    K = sizes.shape[0]
    new = labels.copy()
    for i in range(n):
        if new[i] > k:
            new[i] += 1
    # block sums and sizes with an empty cluster inserted at k + 1
    M2 = np.zeros((K + 1, K + 1))
    idx = np.empty(K, dtype=np.int64)
    for c in range(K):
        idx[c] = c if c <= k else c + 1
    for c in range(K):
        for d in range(K):
            M2[idx[c], idx[d]] = M[c, d]
    sizes2 = np.zeros(K + 1)
    for c in range(K):
        sizes2[idx[c]] = sizes[c]
    a2 = np.empty(K)
    for e in range(K - 1):
        a2[e if e < k else e + 1] = a[e]
    a2[k] = 1.0 / new_length
    # start: every member goes to the seed it is more similar to (seed_a stays in A)
    for t in range(order.shape[0] + 1):
        i = seed_b if t == order.shape[0] else order[t]
        if i != seed_b and S[i, seed_b] <= S[i, seed_a]:
            continue
        g = _cluster_sums(S, new, i, K + 1)
        _apply_move(M2, g, S[i, i], k, k + 1)
        new[i] = k + 1
        sizes2[k] -= 1.0
        sizes2[k + 1] += 1.0
    score = _log_posterior_fixed(sizes2, M2, trS, a2, w, s, m, mu, cost)
    # then greedy passes: each member switches side when that scores higher
    trial = np.empty_like(M2)
    for _ in range(n_passes):
        changed = 0
        for t in range(order.shape[0]):
            i = order[t]
            p = new[i]
            q = k + 1 if p == k else k
            if sizes2[p] <= 1.0:
                continue
            g = _cluster_sums(S, new, i, K + 1)
            trial[:, :] = M2
            _apply_move(trial, g, S[i, i], p, q)
            sizes2[p] -= 1.0
            sizes2[q] += 1.0
            cand = _log_posterior_fixed(sizes2, trial, trS, a2, w, s, m, mu, cost)
            if cand > score:
                score = cand
                M2[:, :] = trial
                new[i] = q
                changed += 1
            else:
                sizes2[p] += 1.0
                sizes2[q] -= 1.0
        if changed == 0:
            break
    return score, new


@numba.njit(cache=True)
def _move_sweep(
    S: np.ndarray,
    labels: np.ndarray,
    M: np.ndarray,
    sizes: np.ndarray,
    trS: float,
    a: np.ndarray,
    w: float,
    s: float,
    m: float,
    mu: float,
    cost: float,
    order: np.ndarray,
    neighbours: np.ndarray,
    score: float,
    min_gain: float,
) -> tuple[float, int]:
    """One pass over the objects in ``order``: move each to the cluster that most improves the
    score at the current lengths (never emptying a cluster). The clusters tried for object i
    are those of its most similar objects (``neighbours[i]``) and the two beside its own.
    Updates labels/M/sizes in place; returns the new score and the number of moves."""
    K = sizes.shape[0]
    moves = 0
    trial = np.empty_like(M)
    best_M = np.empty_like(M)
    tried = np.full(K, -1, dtype=np.int64)
    for t in range(order.shape[0]):
        i = order[t]
        p = labels[i]
        if sizes[p] <= 1.0:
            continue
        g = _cluster_sums(S, labels, i, K)
        best = score
        best_q = -1
        n_nb = neighbours.shape[1]
        for r in range(n_nb + 2):
            q = labels[neighbours[i, r]] if r < n_nb else (p - 1 if r == n_nb else p + 1)
            if q < 0 or q >= K or q == p or tried[q] == t:
                continue
            tried[q] = t
            trial[:, :] = M
            _apply_move(trial, g, S[i, i], p, q)
            sizes[p] -= 1.0
            sizes[q] += 1.0
            cand = _log_posterior_fixed(sizes, trial, trS, a, w, s, m, mu, cost)
            sizes[p] += 1.0
            sizes[q] -= 1.0
            if cand > best + min_gain:
                best = cand
                best_q = q
                best_M[:, :] = trial
        if best_q >= 0:
            M[:, :] = best_M
            sizes[p] -= 1.0
            sizes[best_q] += 1.0
            labels[i] = best_q
            score = best
            moves += 1
    return score, moves


# Inlined (numba IR) into the reversal search, which calls it for every candidate block.
@numba.njit(cache=True, inline="always")
def _reverse_block(
    i: int,
    j: int,
    sizes: np.ndarray,
    M: np.ndarray,
    a: np.ndarray,
    perm: np.ndarray,
    s2: np.ndarray,
    M2: np.ndarray,
    a2: np.ndarray,
) -> None:
    """Write into ``s2``/``M2``/``a2`` the sizes, block matrix and lengths with clusters i..j reversed.

    ``perm`` (K,) int64 is scratch space: it receives the cluster order, ``perm[c]`` being the
    old position of the cluster now at ``c``. ``a`` holds the K - 1 path edge lengths; the edges
    inside the block (i..j-1) are reversed with it.
    """
    K = sizes.shape[0]
    for c in range(K):
        perm[c] = i + j - c if i <= c <= j else c
    for c in range(K):
        s2[c] = sizes[perm[c]]
        for d in range(K):
            M2[c, d] = M[perm[c], perm[d]]
    for e in range(K - 1):
        a2[e] = a[i + j - 1 - e] if i <= e < j else a[e]


@numba.njit(cache=True)
def _reversal_pass(
    labels: np.ndarray,
    M: np.ndarray,
    sizes: np.ndarray,
    trS: float,
    a: np.ndarray,
    w: float,
    s: float,
    m: float,
    mu: float,
    cost: float,
    score: float,
    anchor: int,
    min_gain: float,
) -> tuple[float, bool]:
    """Reverse the block of clusters i..j that most raises the score at the current lengths (a
    2-opt move on the path: it undoes a fold that single-object moves cannot). With
    ``anchor >= 0`` only blocks with an end at cluster ``anchor`` or ``anchor + 1`` are tried.
    Updates labels/M/sizes/a in place; returns the score and whether a block was reversed."""
    K = sizes.shape[0]
    best = score
    bi, bj = -1, -1
    perm = np.empty(K, dtype=np.int64)
    M2 = np.empty_like(M)
    s2 = np.empty_like(sizes)
    a2 = np.empty_like(a)
    for i in range(K - 1):
        for j in range(i + 1, K):
            if anchor >= 0 and not (i == anchor or i == anchor + 1 or j == anchor or j == anchor + 1):
                continue
            _reverse_block(i, j, sizes, M, a, perm, s2, M2, a2)
            cand = _log_posterior_fixed(s2, M2, trS, a2, w, s, m, mu, cost)
            if cand > best + min_gain:
                best, bi, bj = cand, i, j
    if bi < 0:
        return score, False
    _reverse_block(bi, bj, sizes, M, a, perm, s2, M2, a2)
    sizes[:] = s2
    M[:, :] = M2
    a[:] = a2
    for t in range(labels.shape[0]):
        if bi <= labels[t] <= bj:
            labels[t] = bi + bj - labels[t]
    return best, True


# -- the structure and its lengths ----------------------------------------------------------
@dataclass(frozen=True)
class _Fit:
    """A chain with optimised lengths."""

    labels: np.ndarray  # cluster position of every object
    lengths: np.ndarray  # path edge lengths, shape (K - 1,)
    leaf_length: float
    inv_sigma: float
    score: float
    split_at: int = -1  # the cluster a split created this chain from (its new neighbour is split_at + 1)


def _block_sums(S: np.ndarray, labels: np.ndarray, K: int) -> np.ndarray:
    E = np.zeros((S.shape[0], K))
    E[np.arange(S.shape[0]), labels] = 1.0
    return E.T @ S @ E


class _Problem:
    """The data and hyperparameters of one search, and the L-BFGS fit of the lengths."""

    def __init__(self, S: np.ndarray, m: float, mu: float, cost: float, n_neighbours: int) -> None:
        self.S = np.ascontiguousarray(S, dtype=np.float64)
        self.n = S.shape[0]
        # the objects most similar to each one: where a single-object move may take it
        ranked = np.argsort(-(self.S - 2.0 * np.eye(self.n)), axis=1, kind="stable")
        self.neighbours = np.ascontiguousarray(ranked[:, : max(0, min(n_neighbours, self.n - 1))], dtype=np.int64)
        self.trS = float(np.trace(S))
        self.m, self.mu, self.cost = float(m), float(mu), float(cost)

    def posterior(self, labels: np.ndarray, lengths: np.ndarray, leaf: float, inv_sigma: float) -> float:
        K = int(labels.max()) + 1
        sizes = np.bincount(labels, minlength=K).astype(np.float64)
        return float(
            _log_posterior_fixed(
                sizes,
                _block_sums(self.S, labels, K),
                self.trS,
                1.0 / np.asarray(lengths, dtype=np.float64),
                1.0 / leaf,
                inv_sigma**2,
                self.m,
                self.mu,
                self.cost,
            )
        )

    def optimise(self, labels: np.ndarray, lengths: np.ndarray, leaf: float, inv_sigma: float) -> _Fit:
        """MAP lengths by L-BFGS on log lengths, started from the given ones (never worse than them)."""
        K = int(labels.max()) + 1
        sizes = np.bincount(labels, minlength=K).astype(np.float64)
        M = _block_sums(self.S, labels, K)
        m, mu, trS, n = self.m, self.mu, self.trS, float(self.n)
        const = -0.5 * m * n * _LOG_2PI - (K + 1) * math.log(mu) - self.cost * (K - 1)

        def negative(x: np.ndarray) -> tuple[float, np.ndarray]:
            ln = np.exp(x[: K - 1])
            leaf_ = math.exp(x[K - 1])
            u = math.exp(x[K])
            a, w, s = 1.0 / ln, 1.0 / leaf_, u * u
            F, ga, gw, gs = _objective(sizes, M, trS, a, w, s, m, True)
            if not np.isfinite(F):
                return 1e300, np.zeros_like(x)
            val = 0.5 * m * F - ln.sum() / mu - leaf_ / mu - u / mu + const
            grad = np.empty_like(x)
            grad[: K - 1] = 0.5 * m * ga * (-a) - ln / mu
            grad[K - 1] = 0.5 * m * gw * (-w) - leaf_ / mu
            grad[K] = 0.5 * m * gs * (2.0 * s) - u / mu
            return -val, -grad

        x0 = np.concatenate([np.log(lengths), [math.log(leaf), math.log(inv_sigma)]])
        x0 = np.clip(x0, *_LOG_BOUNDS)
        start = -negative(x0)[0]
        res = minimize(negative, x0, jac=True, method="L-BFGS-B", bounds=[_LOG_BOUNDS] * len(x0))
        x = res.x if np.isfinite(res.fun) and -res.fun >= start else x0
        score = max(-float(res.fun), start) if np.isfinite(res.fun) else start
        return _Fit(labels.copy(), np.exp(x[: K - 1]), float(math.exp(x[K - 1])), float(math.exp(x[K])), score)


def _canonical_orientation(positions: np.ndarray) -> np.ndarray:
    """Reverse a path when that puts the lower-numbered objects first (a reproducible choice)."""
    K = int(positions.max()) + 1
    rev = K - 1 - positions
    for p, r in zip(positions.tolist(), rev.tolist(), strict=True):
        if p != r:
            return positions if p < r else rev
    return positions


def _clusters_from_positions(positions: np.ndarray) -> list[np.ndarray]:
    K = int(positions.max()) + 1 if positions.size else 0
    return [np.flatnonzero(positions == k) for k in range(K)]


def _check_square(X: Any, name: str, estimator: BaseEstimator | None = None) -> np.ndarray:
    """A finite, non-empty square float matrix; errors are ValueErrors (scikit-learn's messages
    for sparse, complex, empty and non-finite input)."""
    if estimator is not None:
        S = validate_data(estimator, X, dtype=np.float64, ensure_min_samples=1, ensure_min_features=1)
    else:
        S = check_array(X, dtype=np.float64)
    if S.shape[0] != S.shape[1]:
        raise DataFormatError(None, name, f"expected a square similarity matrix (n, n), got shape {S.shape}")
    return np.asarray(S, dtype=np.float64)


class ChainFormOrder(ClusterMixin, BaseEstimator):
    """Kemp & Tenenbaum's chain form fitted to a similarity matrix by greedy search.

    Parameters
    ----------
    n_features : float
        ``m``, the number of virtual features the similarity matrix stands for (1000).
    prior_mean : float
        Mean of the exponential priors on edge lengths and on ``1/sigma`` (0.4).
    cluster_cost : float
        Log prior cost of each cluster past the first (3, i.e. a factor e^-3).
    tol : float
        Stop when the best split gains this many nats or less (0.01).
    n_seed_pairs : int
        Random ordered seed pairs tried per split, besides the least similar pair in both
        orders.
    n_optimise : int
        Candidate splits (the best per cluster, ranked at the current lengths) whose
        lengths are optimised before one is accepted.
    max_clusters : int or None
        Upper bound on the number of clusters (None: the number of objects).
    max_move_sweeps : int
        Passes of single-object moves after each split.
    n_move_candidates : int
        A move may take an object to the cluster of any of its this many most similar
        objects, or to a cluster beside its own (trying every cluster costs O(n K^3) per pass).
    max_reversal_passes : int
        Block reversals (2-opt on the path) tried after each split (blocks ending at the split)
        and once over every block at the end; each pass reverses the best block.
    random_state : int
        Seed of the seed pairs and of the order in which members are placed and moved.

    Attributes
    ----------
    labels_ : ndarray of int, shape (n,)
        Position on the path of each object's cluster (0 = first).
    clusters_ : list of ndarray of int
        Object indices of each cluster, in path order.
    n_clusters_ : int
    score_ : float
        Log posterior of the final structure (nats, up to a constant).
    score_history_ : ndarray of shape (n_steps,)
        The score at the start, after every accepted split (with its moves and reversals) and
        after the final reversal pass when that gained more than ``tol``; it never decreases.
    edge_lengths_ : ndarray of shape (n_clusters_ - 1,)
        Lengths of the path edges between consecutive clusters.
    leaf_length_ : float
        Length shared by every object-to-cluster edge.
    sigma_ : float
    covariance_ : ndarray of shape (n, n)
        The similarity matrix after :func:`similarity_to_covariance`.
    fit_seconds_ : float
    """

    def __init__(
        self,
        *,
        n_features: float = 1000.0,
        prior_mean: float = 0.4,
        cluster_cost: float = 3.0,
        tol: float = 0.01,
        n_seed_pairs: int = 4,
        n_optimise: int = 3,
        max_clusters: int | None = None,
        max_move_sweeps: int = 5,
        n_move_candidates: int = 5,
        max_reversal_passes: int = 5,
        random_state: int = 0,
    ) -> None:
        self.n_features = n_features
        self.prior_mean = prior_mean
        self.cluster_cost = cluster_cost
        self.tol = tol
        self.n_seed_pairs = n_seed_pairs
        self.n_optimise = n_optimise
        self.max_clusters = max_clusters
        self.max_move_sweeps = max_move_sweeps
        self.n_move_candidates = n_move_candidates
        self.max_reversal_passes = max_reversal_passes
        self.random_state = random_state

    def __sklearn_tags__(self) -> Any:
        tags = super().__sklearn_tags__()
        tags.input_tags.pairwise = True
        return tags

    def _check_params(self) -> None:
        for name in ("n_features", "prior_mean"):
            if not float(getattr(self, name)) > 0:
                raise SensorimotorError(f"ChainFormOrder: {name}={getattr(self, name)!r}, expected a number > 0")
        if float(self.cluster_cost) < 0 or float(self.tol) < 0:
            raise SensorimotorError("ChainFormOrder: cluster_cost and tol must be >= 0")
        if int(self.n_seed_pairs) < 0 or int(self.n_optimise) < 1 or int(self.max_move_sweeps) < 0:
            raise SensorimotorError("ChainFormOrder: expected n_seed_pairs >= 0, n_optimise >= 1, max_move_sweeps >= 0")
        if self.max_clusters is not None and int(self.max_clusters) < 1:
            raise SensorimotorError(f"ChainFormOrder: max_clusters={self.max_clusters!r}, expected None or >= 1")

    def fit(self, X: Any, y: Any = None) -> ChainFormOrder:
        """Search the chain that best explains the similarity matrix ``X``.

        Parameters
        ----------
        X : array-like of shape (n, n)
            Similarities between objects (possibly asymmetric, e.g. kNN counts); they are
            prepared with :func:`similarity_to_covariance`.
        y : ignored

        Returns
        -------
        self
        """
        t0 = time.perf_counter()
        self._check_params()
        S = similarity_to_covariance(_check_square(X, "ChainFormOrder.fit", self))
        n = S.shape[0]
        rng = np.random.default_rng(self.random_state)
        prob = _Problem(
            S, float(self.n_features), float(self.prior_mean), float(self.cluster_cost), int(self.n_move_candidates)
        )
        mu = float(self.prior_mean)
        max_k = n if self.max_clusters is None else min(n, int(self.max_clusters))
        fit = prob.optimise(np.zeros(n, dtype=np.int64), np.empty(0), mu, mu)
        history = [fit.score]
        while int(fit.labels.max()) + 1 < max_k:
            cand = self._best_split(prob, fit, rng)
            if cand is None or cand.score - fit.score <= float(self.tol):
                break
            fit = self._move_objects(prob, self._reverse_blocks(prob, cand, cand.split_at), rng)
            history.append(fit.score)
        # a last full 2-opt pass over the path, then moves again
        final = self._move_objects(prob, self._reverse_blocks(prob, fit, -1), rng)
        if final.score > fit.score + float(self.tol):
            fit = final
            history.append(fit.score)
        positions = _canonical_orientation(fit.labels)
        flipped = not np.array_equal(positions, fit.labels)
        lengths = fit.lengths[::-1].copy() if flipped else fit.lengths
        self.covariance_ = S
        self.labels_ = positions
        self.clusters_ = _clusters_from_positions(positions)
        self.n_clusters_ = len(self.clusters_)
        self.score_ = float(fit.score)
        self.score_history_ = np.asarray(history, dtype=np.float64)
        self.edge_lengths_ = np.asarray(lengths, dtype=np.float64)
        self.leaf_length_ = fit.leaf_length
        self.sigma_ = 1.0 / fit.inv_sigma
        self.fit_seconds_ = time.perf_counter() - t0
        return self

    def _best_split(self, prob: _Problem, fit: _Fit, rng: np.random.Generator) -> _Fit | None:
        S, labels = prob.S, fit.labels
        K = int(labels.max()) + 1
        sizes = np.bincount(labels, minlength=K).astype(np.float64)
        M = _block_sums(S, labels, K)
        a, w, s = 1.0 / fit.lengths, 1.0 / fit.leaf_length, fit.inv_sigma**2
        new_length = float(fit.lengths.mean()) if fit.lengths.size else fit.leaf_length
        per_cluster: list[tuple[float, np.ndarray, int]] = []
        for k in range(K):
            members = np.flatnonzero(labels == k)
            if members.size < 2:
                continue
            sub = S[np.ix_(members, members)]
            far = np.unravel_index(np.argmin(sub + np.eye(members.size) * 1e300), sub.shape)
            pairs = [(members[far[0]], members[far[1]]), (members[far[1]], members[far[0]])]
            for _ in range(int(self.n_seed_pairs)):
                i, j = rng.choice(members.size, size=2, replace=False)
                pairs.append((members[i], members[j]))
            best: tuple[float, np.ndarray] | None = None
            for seed_a, seed_b in pairs:
                rest = members[(members != seed_a) & (members != seed_b)]
                order = rng.permutation(rest).astype(np.int64)
                score, new = _greedy_split(
                    S, labels, M, sizes, prob.trS, a, w, s, prob.m, prob.mu, prob.cost, k, int(seed_a), int(seed_b),
                    order, new_length, 3,
                )  # fmt: skip
                if best is None or score > best[0]:
                    best = (float(score), new)
            if best is not None:
                per_cluster.append((best[0], best[1], k))
        if not per_cluster:
            return None
        per_cluster.sort(key=lambda t: -t[0])
        out: _Fit | None = None
        for _, new, k_split in per_cluster[: int(self.n_optimise)]:
            # the new edge joins cluster k_split and the new cluster k_split + 1
            lengths = np.insert(fit.lengths, k_split, new_length)
            cand = prob.optimise(new, lengths, fit.leaf_length, fit.inv_sigma)
            if out is None or cand.score > out.score:
                out = _Fit(cand.labels, cand.lengths, cand.leaf_length, cand.inv_sigma, cand.score, k_split)
        return out

    def _reverse_blocks(self, prob: _Problem, fit: _Fit, anchor: int) -> _Fit:
        """Reverse blocks of clusters while that helps (``anchor``: see :func:`_reversal_pass`)."""
        labels = fit.labels.copy()
        K = int(labels.max()) + 1
        if K < 3:
            return fit
        sizes = np.bincount(labels, minlength=K).astype(np.float64)
        M = _block_sums(prob.S, labels, K)
        a = 1.0 / fit.lengths
        w, s = 1.0 / fit.leaf_length, fit.inv_sigma**2
        score, changed = fit.score, False
        for _ in range(int(self.max_reversal_passes)):
            score, did = _reversal_pass(
                labels, M, sizes, prob.trS, a, w, s, prob.m, prob.mu, prob.cost, score, int(anchor), 1e-9
            )
            changed |= did
            if not did:
                break
        if not changed:
            return fit
        out = prob.optimise(labels, 1.0 / a, fit.leaf_length, fit.inv_sigma)
        return out if out.score >= fit.score else fit

    def _move_objects(self, prob: _Problem, fit: _Fit, rng: np.random.Generator) -> _Fit:
        labels = fit.labels.copy()
        K = int(labels.max()) + 1
        sizes = np.bincount(labels, minlength=K).astype(np.float64)
        M = _block_sums(prob.S, labels, K)
        a, w, s = 1.0 / fit.lengths, 1.0 / fit.leaf_length, fit.inv_sigma**2
        score = fit.score
        moved = 0
        for _ in range(int(self.max_move_sweeps)):
            order = rng.permutation(prob.n).astype(np.int64)
            score, n_moves = _move_sweep(
                prob.S, labels, M, sizes, prob.trS, a, w, s, prob.m, prob.mu, prob.cost, order, prob.neighbours,
                score, 1e-9,
            )  # fmt: skip
            moved += n_moves
            if n_moves == 0:
                break
        if moved == 0:
            return fit
        out = prob.optimise(labels, fit.lengths, fit.leaf_length, fit.inv_sigma)
        return out if out.score >= fit.score else fit


class SpectralSeriation(ClusterMixin, BaseEstimator):
    """Objects ordered by the Fiedler vector of the similarity graph's Laplacian ``L = D - S``.

    Parameters
    ----------
    decimals : int
        Fiedler values equal to this many decimals (relative to their spread) form one
        cluster, so exact ties (identical objects) share a position.

    Attributes
    ----------
    labels_ : ndarray of int, shape (n,)
        Position of each object's cluster (0 = first).
    clusters_ : list of ndarray of int
    n_clusters_ : int
    fiedler_ : ndarray of shape (n,)
        The Fiedler vector (sign chosen by the same rule as :class:`ChainFormOrder`).
    """

    def __init__(self, *, decimals: int = 9) -> None:
        self.decimals = decimals

    def __sklearn_tags__(self) -> Any:
        tags = super().__sklearn_tags__()
        tags.input_tags.pairwise = True
        return tags

    def fit(self, X: Any, y: Any = None) -> SpectralSeriation:
        """Order the objects of the similarity matrix ``X`` (symmetrised, diagonal ignored).

        Parameters
        ----------
        X : array-like of shape (n, n)
        y : ignored

        Returns
        -------
        self
        """
        R = _check_square(X, "SpectralSeriation.fit", self)
        n = R.shape[0]
        S = (R + R.T) / 2.0
        np.fill_diagonal(S, 0.0)
        if n < 2:
            f = np.zeros(n)
        else:
            L = np.diag(S.sum(axis=1)) - S
            _, vecs = np.linalg.eigh(L)
            f = vecs[:, 1]
        spread = float(np.ptp(f)) if n else 0.0
        key = np.round((f - f.min()) / spread, int(self.decimals)) if spread > 0 else np.zeros(n)
        _, positions = np.unique(key, return_inverse=True)
        positions = positions.astype(np.int64).ravel()
        oriented = _canonical_orientation(positions) if n else positions
        if n and not np.array_equal(oriented, positions):
            f = -f
        self.labels_ = oriented
        self.clusters_ = _clusters_from_positions(oriented)
        self.n_clusters_ = len(self.clusters_)
        self.fiedler_ = f
        return self


def check_fitted_order(estimator: BaseEstimator) -> list[np.ndarray]:
    """The fitted clusters of an order estimator, in path order."""
    check_is_fitted(estimator, "clusters_")
    return list(estimator.clusters_)


__all__ = ["ChainFormOrder", "SpectralSeriation", "check_fitted_order", "similarity_to_covariance"]
