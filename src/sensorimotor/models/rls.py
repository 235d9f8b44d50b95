"""Regularised least squares classification with automatic parameter selection (higy2016, GURLS).

The classifier of higy2016 is GURLS' RLS: with one-vs-all coding (+1 for the row's class,
-1 elsewhere, one column per class) it solves ``(K + n * lambda * I) c = Y`` and predicts
the class of the largest score ``K_test c``. The regularisation ``lambda`` (and for the RBF
kernel its width ``sigma``) is chosen by leave-one-out on the training set, which costs one
eigendecomposition ``K = Q diag(L) Q^T`` per kernel, for every ``lambda`` at once:

* ``c(lambda) = Q diag(1 / (L + n lambda)) Q^T Y``;
* the leave-one-out residual of row ``i`` is ``c_i / G_ii`` with
  ``G_ii = sum_k Q_ik^2 / (L_k + n lambda)`` (the diagonal of ``(K + n lambda I)^-1``); the
  regulariser of the reduced problem stays ``n lambda``, with the full ``n``, as in GURLS.

Choices, following methods.md section 3 and GURLS' ``paramsel_loocvdual`` /
``paramsel_siglam``:

* Lambda grid: ``n_lambdas`` values, geometric from ``max(min(1e-8 * L_1, L_r), 200 sqrt(eps))``
  to ``L_1``, divided by ``n`` (``L_1`` the largest eigenvalue of ``K``, ``L_r`` the smallest
  positive one, ``r`` the numerical rank). GURLS' code uses an absolute ``1e-8`` where the
  spec has ``1e-8 * L_1``; both almost always leave the floor ``200 sqrt(eps)``.
* RBF kernel ``exp(-|x - x'|^2 / sigma^2)`` (GURLS' parametrisation, no factor 2);
  ``n_sigmas`` widths, geometric from the square root of the 1st percentile of the pairwise
  squared distances (GURLS' order statistic: sorted value number ``floor(0.01 N)`` of the
  ``N = n (n - 1) / 2`` distinct pairs) to the square root of the largest.
* Selection: the largest leave-one-out mean per-class recall (GURLS' "macroavg"), the LOO
  prediction of a row being the argmax of ``Y_i - c_i / G_ii``; classes whose scores differ by
  less than the rounding of the sums behind them are tied, and a tie of ``m`` classes earns
  ``1/m`` (:func:`prediction_credit`), so the choice does not hang on the last bits of a BLAS
  build. Ties between (lambda, sigma) go to the larger
  ``lambda`` (the more regularised model), then to the larger ``sigma`` (the smoother
  kernel). GURLS picks one lambda per class and averages them; this module picks one pair
  for all classes, as the spec asks.
* No intercept and no standardisation: GURLS uses the features as given.
* Linear kernel with more rows than features: the thin SVD ``X = U S V^T`` gives the
  spectrum of ``K = X X^T`` (``L = S^2`` on ``U``, 0 on the complement), so the same formulas
  run in ``O(n d^2)`` instead of ``O(n^3)``; results equal the kernel form.
* Many small RBF problems of one size (higy2016's one-vs-one pairs) are fitted together by
  :func:`fit_rbf_batch`: the same arithmetic on stacked arrays, the same choices.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from numbers import Integral
from typing import Any

import numpy as np
from sklearn.base import BaseEstimator, ClassifierMixin
from sklearn.utils import check_scalar
from sklearn.utils.multiclass import check_classification_targets
from sklearn.utils.validation import check_is_fitted, validate_data

from sensorimotor.features.distances import squared_distances
from sensorimotor.models.saved import check_float_arrays, check_keys, check_meta, finish_meta

#: Values of ``kernel``.
KERNELS = ("linear", "rbf")
#: ``meta["format"]`` written by :meth:`RLSClassifier.to_arrays`.
ARRAYS_FORMAT = "sensorimotor.RLSClassifier/1"
#: Relative floor of the smallest lambda guess (times the largest eigenvalue).
SMALL_NUMBER = 1e-8
#: Absolute floor of the smallest lambda guess, GURLS' legacy ``200 * sqrt(eps)``.
LAMBDA_FLOOR = 200.0 * float(np.sqrt(np.finfo(np.float64).eps))
#: Share of the pairwise squared distances below the smallest sigma's square.
SIGMA_PERCENTILE = 0.01
_U = float(np.finfo(np.float64).eps) / 2.0
#: Multiple of ``n u |K|`` taken as the eigensolver's backward error (:func:`loo_tie_tolerance`).
TIE_SAFETY = 8.0
# LOO scores are means of a few ratios; rounding them before comparing keeps a 1-ulp
# difference in summation order from overriding the tie rule.
_SCORE_DECIMALS = 12


@dataclass(frozen=True)
class KernelSpectrum:
    """Eigendecomposition of an (n, n) kernel matrix, possibly thin.

    Attributes
    ----------
    vectors : ndarray of shape (n, m)
        Orthonormal eigenvectors ``Q``, by decreasing eigenvalue.
    values : ndarray of shape (m,)
        Eigenvalues ``L >= 0``, decreasing.
    rank : int
        Numerical rank: eigenvalues above ``L_1 * n * eps``.
    thin : bool
        True when ``m < n`` and the orthogonal complement of ``vectors`` has eigenvalue 0
        (the SVD of a tall ``X`` for the linear kernel).
    """

    vectors: np.ndarray
    values: np.ndarray
    rank: int
    thin: bool

    @property
    def n_samples(self) -> int:
        return int(self.vectors.shape[0])


def _rank(values: np.ndarray, n: int) -> int:
    top = float(values[0]) if values.size else 0.0
    return int(np.count_nonzero(values > top * n * np.finfo(np.float64).eps)) if top > 0 else 0


def kernel_spectrum(K: np.ndarray) -> KernelSpectrum:
    """Eigendecomposition of a symmetric kernel matrix (``numpy.linalg.eigh``).

    Parameters
    ----------
    K : ndarray of shape (n, n)
        Symmetric positive semi-definite; it is symmetrised and tiny negative eigenvalues
        (rounding) are clipped to 0.

    Returns
    -------
    KernelSpectrum
        Full (``m = n``), eigenvalues decreasing.
    """
    K = np.asarray(K, dtype=np.float64)
    if K.ndim != 2 or K.shape[0] != K.shape[1]:
        raise ValueError(f"K: expected a square (n, n) matrix, got shape {K.shape}")
    L, Q = np.linalg.eigh(0.5 * (K + K.T))
    L, Q = np.clip(L[::-1], 0.0, None), Q[:, ::-1]
    return KernelSpectrum(vectors=np.ascontiguousarray(Q), values=L, rank=_rank(L, K.shape[0]), thin=False)


def linear_spectrum(X: np.ndarray) -> KernelSpectrum:
    """Spectrum of the linear kernel ``X X^T`` from the thin SVD of ``X``.

    Parameters
    ----------
    X : ndarray of shape (n, d)

    Returns
    -------
    KernelSpectrum
        ``m = min(n, d)`` columns; ``thin`` when ``d < n``.
    """
    X = np.asarray(X, dtype=np.float64)
    U, s, _ = np.linalg.svd(X, full_matrices=False)
    L = s**2
    return KernelSpectrum(vectors=U, values=L, rank=_rank(L, X.shape[0]), thin=U.shape[1] < X.shape[0])


def lambda_grid(eigenvalues: np.ndarray, n_samples: int, *, n_lambdas: int = 20, rank: int | None = None) -> np.ndarray:
    """GURLS' lambda guesses: geometric between the spectrum's ends, divided by ``n``.

    Parameters
    ----------
    eigenvalues : ndarray of shape (m,)
        Eigenvalues of the kernel matrix (any order; negative ones count as 0).
    n_samples : int
        ``n``, the size of the kernel matrix.
    n_lambdas : int
    rank : int or None
        ``r``: ``L_r`` is the r-th largest eigenvalue; None: the number of eigenvalues above
        ``L_1 * n * eps``.

    Returns
    -------
    ndarray of shape (n_lambdas,)
        Increasing, from ``max(min(1e-8 L_1, L_r), 200 sqrt(eps)) / n`` to
        ``max(L_1, that floor) / n``.
    """
    n_lambdas = int(check_scalar(n_lambdas, "n_lambdas", Integral, min_val=1))
    L = np.sort(np.clip(np.asarray(eigenvalues, dtype=np.float64).ravel(), 0.0, None))[::-1]
    if L.size == 0:
        raise ValueError("eigenvalues: expected at least one value")
    r = _rank(L, int(n_samples)) if rank is None else int(rank)
    lmax = float(L[0])
    l_r = float(L[r - 1]) if r >= 1 else 0.0
    lmin = max(min(lmax * SMALL_NUMBER, l_r), LAMBDA_FLOOR)
    lmax = max(lmax, lmin)  # a zero kernel: a constant grid at the floor
    powers = np.linspace(0.0, 1.0, n_lambdas)
    return lmin * (lmax / lmin) ** powers / int(n_samples)


def rbf_kernel(A: np.ndarray, B: np.ndarray | None = None, *, sigma: float) -> np.ndarray:
    """GURLS' Gaussian kernel ``exp(-|a - b|^2 / sigma^2)``.

    Parameters
    ----------
    A : ndarray of shape (n_a, d)
    B : ndarray of shape (n_b, d) or None
    sigma : float
        Width, > 0.

    Returns
    -------
    ndarray of shape (n_a, n_b)
    """
    return np.exp(-squared_distances(A, B) / float(sigma) ** 2)


def sigma_grid(sq_distances: np.ndarray, *, n_sigmas: int = 26) -> np.ndarray:
    """GURLS' sigma guesses from the training rows' pairwise squared distances.

    Parameters
    ----------
    sq_distances : ndarray of shape (n, n)
        Squared distances between the training rows (:func:`squared_distances`).
    n_sigmas : int

    Returns
    -------
    ndarray of shape (n_sigmas,)
        Increasing, geometric from ``sqrt(D_(k))`` (``D_(k)`` the sorted distinct-pair value
        number ``k = floor(0.01 N)``, 0-based, ``N`` pairs) to ``sqrt(max D)``. A zero lower
        end is replaced by the smallest positive distance; without any, all widths are 1.
    """
    n_sigmas = int(check_scalar(n_sigmas, "n_sigmas", Integral, min_val=1))
    D = np.asarray(sq_distances, dtype=np.float64)
    if D.ndim != 2 or D.shape[0] != D.shape[1]:
        raise ValueError(f"sq_distances: expected a square (n, n) matrix, got shape {D.shape}")
    pairs = np.sort(D[np.triu_indices(D.shape[0], k=1)])
    positive = pairs[pairs > 0]
    if positive.size == 0:
        return np.ones(n_sigmas)
    low = float(pairs[int(SIGMA_PERCENTILE * pairs.size)])
    if low <= 0:
        low = float(positive[0])
    smin, smax = np.sqrt(low), np.sqrt(float(pairs[-1]))
    return smin * (smax / smin) ** np.linspace(0.0, 1.0, n_sigmas)


def one_vs_all(codes: np.ndarray, n_classes: int) -> np.ndarray:
    """GURLS' one-vs-all coding: +1 in the row's class column, -1 elsewhere.

    Parameters
    ----------
    codes : ndarray of int, shape (n,)
        Class index of each row, in ``[0, n_classes)``.
    n_classes : int

    Returns
    -------
    ndarray of shape (n, n_classes)
    """
    codes = np.asarray(codes, dtype=np.int64)
    Y = -np.ones((codes.shape[0], int(n_classes)))
    Y[np.arange(codes.shape[0]), codes] = 1.0
    return Y


def prediction_credit(scores: np.ndarray, codes: np.ndarray, tolerance: Any = 0.0) -> np.ndarray:
    """Credit of each row's argmax prediction: 1 for the true class, 0 for another, 1/m for a tie of m.

    Classes whose scores are within ``tolerance`` of the row's largest are tied, and a tie is
    credited as breaking it at random would be on average. For leave-one-out scores,
    :func:`loo_tie_tolerance` gives the rounding of the computation behind them: a difference
    below it is an artefact of the arithmetic (a BLAS build, a batched or a single fit, the
    order of the rows), not of the data.

    Parameters
    ----------
    scores : ndarray of shape (..., n, n_outputs)
    codes : ndarray of int, broadcastable to shape (..., n)
        True class index of each row.
    tolerance : float or ndarray broadcastable to shape (..., n, 1)

    Returns
    -------
    ndarray of shape (..., n)
    """
    S = np.asarray(scores, dtype=np.float64)
    codes = np.broadcast_to(np.asarray(codes, dtype=np.int64), S.shape[:-1])
    tied = S.max(axis=-1, keepdims=True) - np.asarray(tolerance, dtype=np.float64) <= S
    own = np.take_along_axis(tied, codes[..., None], axis=-1)[..., 0]
    return own / tied.sum(axis=-1)


def loo_tie_tolerance(residuals: np.ndarray, top_eigenvalue: Any, mu: Any) -> np.ndarray:
    """How far apart two leave-one-out scores ``Y_ik - R_ik`` can be from rounding alone.

    The residuals come from an eigendecomposition of ``K``, whose backward error is a small
    multiple (:data:`TIE_SAFETY`) of ``n u |K|`` (``u = 2^-53``, ``n`` rows), amplified by
    ``|(K + mu I)^-1| <= 1 / mu`` (``mu = n lambda``) against the size of the terms,
    ``max(|Y|, |R|) = max(1, |R_i|)``.

    Parameters
    ----------
    residuals : ndarray of shape (..., n_lambdas, n, n_outputs)
    top_eigenvalue : float or ndarray broadcastable to shape (..., 1)
        ``L_1``, the largest eigenvalue of the kernel.
    mu : ndarray of shape (..., n_lambdas)
        ``n lambda`` of each regularisation.

    Returns
    -------
    ndarray of shape (..., n_lambdas, n, 1)
    """
    R = np.asarray(residuals, dtype=np.float64)
    amplification = 1.0 + np.asarray(top_eigenvalue, dtype=np.float64) / np.asarray(mu, dtype=np.float64)
    size = np.maximum(1.0, np.abs(R).max(axis=-1, keepdims=True))
    return TIE_SAFETY * R.shape[-2] * _U * amplification[..., None, None] * size


def macro_recall(
    codes: np.ndarray, scores: np.ndarray, n_classes: int | None = None, tolerance: Any = 0.0
) -> np.ndarray:
    """Mean per-class recall of argmax predictions (GURLS' "macroavg"), ties as :func:`prediction_credit`.

    Parameters
    ----------
    codes : ndarray of int, shape (n,)
        True class index of each row.
    scores : ndarray of shape (..., n, n_outputs)
        Scores per row and class; the prediction is the argmax over the last axis.
    n_classes : int or None
        Classes to average over (those with at least one row count); None: ``n_outputs``.
    tolerance : float or ndarray
        Ties of scores, as :func:`prediction_credit` takes them.

    Returns
    -------
    ndarray of shape (...)
        Macro recall of each leading index (a 0-d array for 2-D ``scores``).
    """
    codes = np.asarray(codes, dtype=np.int64)
    S = np.asarray(scores, dtype=np.float64)
    k = S.shape[-1] if n_classes is None else int(n_classes)
    support = np.bincount(codes, minlength=k).astype(np.float64)
    present = support > 0
    onehot = np.zeros((codes.shape[0], k))
    onehot[np.arange(codes.shape[0]), codes] = 1.0
    recall = (prediction_credit(S, codes, tolerance) @ onehot)[..., present] / support[present]
    return recall.mean(axis=-1)


def _check_lambdas(lambdas: Any) -> np.ndarray:
    lam = np.asarray(lambdas, dtype=np.float64)
    if lam.ndim == 0:
        lam = lam[None]
    if lam.ndim != 1 or lam.size == 0 or not np.all(np.isfinite(lam)) or np.any(lam <= 0):
        raise ValueError(f"lambdas must be a non-empty 1-D sequence of finite values > 0, got {lambdas!r}")
    return lam


def _spectral_path(
    spec: KernelSpectrum, Y: np.ndarray, lambdas: np.ndarray, *, loo: bool
) -> tuple[np.ndarray, np.ndarray | None]:
    """Coefficients (n_lambdas, n, T) and, with ``loo``, LOO residuals of the same shape."""
    Q, L = spec.vectors, spec.values
    n, T = Y.shape
    mu = n * lambdas  # (n_l,)
    inv = 1.0 / (L[None, :] + mu[:, None])  # (n_l, m)
    QtY = Q.T @ Y  # (m, T)
    Z = (inv.T[:, :, None] * QtY[:, None, :]).reshape(Q.shape[1], -1)
    C = (Q @ Z).reshape(n, lambdas.size, T).transpose(1, 0, 2)
    if spec.thin:
        # The complement of Q has eigenvalue 0: there (K + mu I)^-1 is 1 / mu.
        C = C + (Y - Q @ QtY)[None] / mu[:, None, None]
    if not loo:
        return C, None
    Q2 = Q * Q
    G = Q2 @ inv.T  # (n, n_l): diagonal of (K + mu I)^-1
    if spec.thin:
        G = G + np.clip(1.0 - Q2.sum(axis=1), 0.0, None)[:, None] / mu[None, :]
    return C, C / G.T[:, :, None]


def _as_targets(Y: np.ndarray, n: int) -> np.ndarray:
    Y = np.asarray(Y, dtype=np.float64)
    if Y.ndim == 1:
        Y = Y[:, None]
    if Y.ndim != 2 or Y.shape[0] != n:
        raise ValueError(f"Y: expected shape ({n},) or ({n}, n_outputs), got {Y.shape}")
    return Y


def loo_residuals(K: np.ndarray, Y: np.ndarray, lambdas: Sequence[float] | np.ndarray) -> np.ndarray:
    """Leave-one-out residuals ``c_i / G_ii`` for every lambda, from one eigendecomposition.

    Row ``i``'s residual equals ``Y_i - K[i, -i] c_-i`` where ``c_-i`` solves
    ``(K[-i, -i] + n lambda I) c = Y[-i]`` (the regulariser keeps the full ``n``).

    Parameters
    ----------
    K : ndarray of shape (n, n)
    Y : ndarray of shape (n,) or (n, n_outputs)
    lambdas : sequence of float, length n_lambdas

    Returns
    -------
    ndarray of shape (n_lambdas, n, n_outputs)
        The LOO prediction of row ``i`` is ``Y_i`` minus its residual.
    """
    spec = kernel_spectrum(K)
    _, R = _spectral_path(spec, _as_targets(Y, spec.n_samples), _check_lambdas(lambdas), loo=True)
    assert R is not None
    return R


def _json_floats(values: Any) -> list[float] | None:
    return None if values is None else [float(v) for v in np.asarray(values, dtype=np.float64).ravel()]


class RLSClassifier(ClassifierMixin, BaseEstimator):
    """GURLS' regularised least squares classifier with leave-one-out parameter selection.

    Parameters
    ----------
    kernel : {"linear", "rbf"}, default "linear"
        ``K = X X^T`` or ``exp(-|x - x'|^2 / sigma^2)``.
    lambdas : sequence of float or None, default None
        Candidate regularisations (the ``lambda`` of ``K + n lambda I``, used as given);
        None: GURLS' grid from each kernel's spectrum (:func:`lambda_grid`).
    n_lambdas : int, default 20
        Size of the automatic grid.
    sigmas : sequence of float or None, default None
        Candidate RBF widths; None: GURLS' grid from the pairwise distances
        (:func:`sigma_grid`). Unused with the linear kernel.
    n_sigmas : int, default 26
        Size of the automatic width grid.

    Attributes
    ----------
    classes_ : ndarray of shape (n_classes,)
    n_features_in_ : int
    kernel_ : str
        The kernel as fitted (what the scores follow, whatever ``kernel`` is set to later).
    lambda_ : float
        Selected regularisation.
    sigma_ : float or None
        Selected width (None for the linear kernel).
    sigmas_ : ndarray of shape (n_sigmas,) or None
        Widths searched (None for the linear kernel).
    lambdas_ : ndarray of shape (n_sigmas or 1, n_lambdas)
        Regularisations searched, per width (each kernel has its own automatic grid).
    loo_scores_ : ndarray of shape (n_sigmas or 1, n_lambdas)
        Leave-one-out mean per-class recall of each candidate.
    dual_coef_ : ndarray of shape (n_train, n_classes)
        ``c`` of the selected model: scores are ``K(X, X_fit_) @ dual_coef_``.
    X_fit_ : ndarray of shape (n_train, n_features_in_)
        Training rows.
    """

    def __init__(
        self,
        kernel: str = "linear",
        *,
        lambdas: Sequence[float] | None = None,
        n_lambdas: int = 20,
        sigmas: Sequence[float] | None = None,
        n_sigmas: int = 26,
    ) -> None:
        self.kernel = kernel
        self.lambdas = lambdas
        self.n_lambdas = n_lambdas
        self.sigmas = sigmas
        self.n_sigmas = n_sigmas

    def _check_params(self) -> tuple[np.ndarray | None, np.ndarray | None]:
        if self.kernel not in KERNELS:
            raise ValueError(f"kernel={self.kernel!r}: expected one of {', '.join(KERNELS)}")
        check_scalar(self.n_lambdas, "n_lambdas", Integral, min_val=1)
        check_scalar(self.n_sigmas, "n_sigmas", Integral, min_val=1)
        lam = None if self.lambdas is None else _check_lambdas(self.lambdas)
        sig = None
        if self.kernel == "rbf" and self.sigmas is not None:
            sig = np.asarray(self.sigmas, dtype=np.float64)
            if sig.ndim == 0:
                sig = sig[None]
            if sig.ndim != 1 or sig.size == 0 or not np.all(np.isfinite(sig)) or np.any(sig <= 0):
                raise ValueError(f"sigmas must be a non-empty 1-D sequence of finite values > 0, got {self.sigmas!r}")
        return lam, sig

    def fit(self, X: Any, y: Any) -> RLSClassifier:
        """Select (lambda, sigma) by leave-one-out macro recall and keep that model.

        Parameters
        ----------
        X : array-like of shape (n, n_features)
        y : array-like of shape (n,)
            At least two classes.

        Returns
        -------
        self
        """
        lam_given, sig_given = self._check_params()
        X, y = validate_data(self, X, y, dtype=np.float64)
        check_classification_targets(y)
        classes, codes = np.unique(y, return_inverse=True)
        if classes.size < 2:
            raise ValueError(f"RLSClassifier needs at least 2 classes in y, got 1 class ({classes[0]!r})")
        n, T = X.shape[0], classes.size
        Y = one_vs_all(codes, T)

        if self.kernel == "linear":
            sigmas: np.ndarray | None = None
            spectra = iter([linear_spectrum(X) if n > X.shape[1] else kernel_spectrum(X @ X.T)])
            n_kernels = 1
        else:
            D = squared_distances(X)
            sigmas = sigma_grid(D, n_sigmas=self.n_sigmas) if sig_given is None else sig_given
            spectra = (kernel_spectrum(np.exp(-D / s**2)) for s in sigmas)
            n_kernels = sigmas.size

        n_l = int(self.n_lambdas) if lam_given is None else lam_given.size
        grids = np.empty((n_kernels, n_l))
        scores = np.empty((n_kernels, n_l))
        best: tuple[float, float, int] | None = None  # (rounded score, lambda, kernel index)
        best_coef = np.empty(0)
        for j, spec in enumerate(spectra):
            grid = lambda_grid(spec.values, n, n_lambdas=n_l, rank=spec.rank) if lam_given is None else lam_given
            C, R = _spectral_path(spec, Y, grid, loo=True)
            assert R is not None
            tol = loo_tie_tolerance(R, spec.values[0] if spec.values.size else 0.0, n * grid)
            grids[j], scores[j] = grid, macro_recall(codes, Y[None] - R, T, tol)
            rounded = np.round(scores[j], _SCORE_DECIMALS)
            # The lexicographic maximum of (score, lambda, sigma): within this kernel, then across.
            top = np.flatnonzero(rounded == rounded.max())
            k = int(top[np.argmax(grid[top])])
            cand = (float(rounded[k]), float(grid[k]), j)
            sig_ok = sigmas is None or best is None or sigmas[j] >= sigmas[best[2]]
            if best is None or cand[:2] > best[:2] or (cand[:2] == best[:2] and sig_ok):
                best, best_coef = cand, C[k]
        assert best is not None

        return self._set_fitted(
            classes=classes,
            X_fit=np.array(X, dtype=np.float64, copy=True),
            dual_coef=best_coef,
            lambda_=best[1],
            sigmas=sigmas,
            sigma=None if sigmas is None else float(sigmas[best[2]]),
            lambdas=grids,
            loo_scores=scores,
        )

    def _set_fitted(
        self,
        *,
        classes: np.ndarray,
        X_fit: np.ndarray,
        dual_coef: np.ndarray,
        lambda_: float,
        sigmas: np.ndarray | None,
        sigma: float | None,
        lambdas: np.ndarray,
        loo_scores: np.ndarray,
    ) -> RLSClassifier:
        """The one place the fitted state is set (:meth:`fit`, :meth:`from_arrays`, :func:`fit_rbf_batch`)."""
        self.n_features_in_ = int(X_fit.shape[1])
        self.classes_ = classes
        self.X_fit_ = np.asarray(X_fit, dtype=np.float64)
        self.dual_coef_ = np.ascontiguousarray(dual_coef, dtype=np.float64)
        self.lambda_ = float(lambda_)
        self.sigmas_ = sigmas
        self.sigma_ = sigma
        self.lambdas_ = lambdas
        self.loo_scores_ = loo_scores
        # The kernel as fitted: scores follow it even if set_params changes kernel afterwards.
        self.kernel_ = self.kernel
        # Linear scores X_test (X_fit^T c): O(d T) per row instead of O(n d).
        self._primal = self.X_fit_.T @ self.dual_coef_ if self.kernel_ == "linear" else None
        return self

    def _scores(self, X: Any) -> np.ndarray:
        check_is_fitted(self, "dual_coef_")
        X = validate_data(self, X, reset=False, dtype=np.float64)
        if self._primal is not None:
            return X @ self._primal
        assert self.sigma_ is not None  # an RBF fit (kernel_) always sets sigma_
        return rbf_kernel(X, self.X_fit_, sigma=self.sigma_) @ self.dual_coef_

    def decision_function(self, X: Any) -> np.ndarray:
        """One-vs-all scores ``K(X, X_fit_) @ dual_coef_``.

        Parameters
        ----------
        X : array-like of shape (n_queries, n_features)

        Returns
        -------
        ndarray of shape (n_queries, n_classes), or (n_queries,) for two classes
            With two classes, half the difference of the two columns: positive means
            ``classes_[1]``.
        """
        S = self._scores(X)
        if S.shape[1] == 2:
            return 0.5 * (S[:, 1] - S[:, 0])
        return S

    def predict(self, X: Any) -> np.ndarray:
        """The class of the largest score (ties: the first in ``classes_``), shape (n_queries,)."""
        check_is_fitted(self, "dual_coef_")
        return self.classes_[np.argmax(self._scores(X), axis=1)]

    def to_arrays(self) -> tuple[dict[str, np.ndarray], dict[str, Any]]:
        """The fitted model as named arrays and JSON-ready metadata (no pickle).

        Returns
        -------
        arrays : dict of str to ndarray
            ``dual_coef`` (n_train, n_classes), ``X_fit`` (n_train, n_features),
            ``lambdas`` and ``loo_scores`` (n_sigmas or 1, n_lambdas), with RBF ``sigmas``
            (n_sigmas,), and ``classes`` (n_classes,) unless the labels are Python objects.
        meta : dict
            Format tag, hyperparameters, fitted scalars and (object labels) ``classes`` as
            a list of str (``json.dumps``-able).
        """
        check_is_fitted(self, "dual_coef_")
        arrays = {
            "dual_coef": np.asarray(self.dual_coef_),
            "X_fit": np.asarray(self.X_fit_),
            "lambdas": np.asarray(self.lambdas_),
            "loo_scores": np.asarray(self.loo_scores_),
        }
        if self.sigmas_ is not None:
            arrays["sigmas"] = np.asarray(self.sigmas_)
        params = self.get_params()
        params["lambdas"] = _json_floats(params["lambdas"])
        params["sigmas"] = _json_floats(params["sigmas"])
        params["n_lambdas"], params["n_sigmas"] = int(params["n_lambdas"]), int(params["n_sigmas"])
        meta: dict[str, Any] = {
            "format": ARRAYS_FORMAT,
            "params": params,
            "n_features_in": int(self.n_features_in_),
            "lambda": float(self.lambda_),
            "sigma": self.sigma_,
        }
        if self.classes_.dtype.kind in "biufUS":
            arrays["classes"] = np.asarray(self.classes_)
        elif all(isinstance(c, str) for c in self.classes_):
            meta["classes"] = [str(c) for c in self.classes_]
        else:
            raise ValueError(f"classes_ of dtype {self.classes_.dtype} are neither numbers nor strings: cannot save")
        return arrays, finish_meta(meta, self)

    @classmethod
    def from_arrays(cls, arrays: dict[str, np.ndarray], meta: dict[str, Any]) -> RLSClassifier:
        """Rebuild a fitted model from :meth:`to_arrays` output.

        Raises
        ------
        ValueError
            Naming the key that is missing, unexpected or of the wrong shape.
        """
        check_meta(meta, ARRAYS_FORMAT, ("params", "n_features_in", "lambda", "sigma"))
        try:
            model = cls(**meta["params"])
            model._check_params()
        except TypeError as exc:
            raise ValueError(f"meta['params'] is not a set of RLSClassifier parameters: {exc}") from exc
        rbf = model.kernel == "rbf"
        expected = {"dual_coef", "X_fit", "lambdas", "loo_scores"} | ({"sigmas"} if rbf else set())
        if "classes" not in meta:
            expected.add("classes")
        check_keys(arrays, expected)
        classes = np.asarray(meta["classes"], dtype=object) if "classes" in meta else np.asarray(arrays["classes"])
        d = int(meta["n_features_in"])
        X_fit = np.asarray(arrays["X_fit"], dtype=np.float64)
        n = X_fit.shape[0] if X_fit.ndim == 2 else -1
        n_k = np.atleast_1d(np.asarray(arrays["sigmas"])).shape[0] if rbf else 1
        n_l = np.atleast_1d(np.asarray(arrays["lambdas"])).shape[-1]
        shapes: dict[str, tuple[int, ...]] = {
            "X_fit": (n, d),
            "dual_coef": (n, classes.shape[0]),
            "lambdas": (n_k, n_l),
            "loo_scores": (n_k, n_l),
        }
        if rbf:
            shapes["sigmas"] = (n_k,)
        check_float_arrays(arrays, shapes)
        if classes.ndim != 1 or classes.shape[0] < 2:
            raise ValueError(f"classes: expected at least 2 labels, got shape {classes.shape}")
        if rbf and (meta["sigma"] is None or not float(meta["sigma"]) > 0):
            raise ValueError(f"meta['sigma'] must be > 0 for the rbf kernel, got {meta['sigma']!r}")
        if "feature_names_in" in meta:
            model.feature_names_in_ = np.asarray(meta["feature_names_in"], dtype=object)
        return model._set_fitted(
            classes=classes,
            X_fit=X_fit,
            dual_coef=np.asarray(arrays["dual_coef"], dtype=np.float64),
            lambda_=float(meta["lambda"]),
            sigmas=np.asarray(arrays["sigmas"], dtype=np.float64) if rbf else None,
            sigma=float(meta["sigma"]) if rbf else None,
            lambdas=np.asarray(arrays["lambdas"], dtype=np.float64),
            loo_scores=np.asarray(arrays["loo_scores"], dtype=np.float64),
        )


@dataclass(frozen=True)
class RLSBatch:
    """Many RBF :class:`RLSClassifier` fits of equal size, done together (:func:`fit_rbf_batch`).

    Attributes
    ----------
    X_fit : ndarray of shape (P, n, d)
        Training rows of each problem.
    classes : ndarray of shape (P, T)
        Labels of each problem's classes (its ``classes_``).
    dual_coef : ndarray of shape (P, n, T)
        Selected coefficients.
    sigma, lambda_ : ndarray of shape (P,)
        Selected width and regularisation.
    sigmas : ndarray of shape (P, n_sigmas)
    lambdas, loo_scores : ndarray of shape (P, n_sigmas, n_lambdas)
        The grids searched and their leave-one-out macro recall.
    loo_residuals : ndarray of shape (P, n, T)
        Leave-one-out residuals at the selected parameters (:func:`loo_residuals`).
    """

    X_fit: np.ndarray
    classes: np.ndarray
    dual_coef: np.ndarray
    sigma: np.ndarray
    lambda_: np.ndarray
    sigmas: np.ndarray
    lambdas: np.ndarray
    loo_scores: np.ndarray
    loo_residuals: np.ndarray

    def scores(self, X: np.ndarray) -> np.ndarray:
        """One-vs-all scores of the same rows under every problem's model.

        Parameters
        ----------
        X : ndarray of shape (m, d)

        Returns
        -------
        ndarray of shape (P, m, T)
            ``scores[p]`` is ``RLSClassifier._scores`` of problem ``p``'s model.
        """
        X = np.asarray(X, dtype=np.float64)
        sq_q = (X * X).sum(axis=1)
        sq_f = (self.X_fit * self.X_fit).sum(axis=2)
        D = sq_q[None, :, None] + sq_f[:, None, :] - 2.0 * np.matmul(X[None], self.X_fit.transpose(0, 2, 1))
        np.clip(D, 0.0, None, out=D)
        K = np.exp(-D / (self.sigma**2)[:, None, None])
        return np.matmul(K, self.dual_coef)

    def models(self, kernel_params: Mapping[str, Any]) -> list[RLSClassifier]:
        """The problems as fitted :class:`RLSClassifier` objects (``kernel_params``: its ``__init__`` keywords)."""
        out = []
        for p in range(self.X_fit.shape[0]):
            model = RLSClassifier(**{**kernel_params, "kernel": "rbf"})
            out.append(
                model._set_fitted(
                    classes=self.classes[p],
                    X_fit=self.X_fit[p],
                    dual_coef=self.dual_coef[p],
                    lambda_=float(self.lambda_[p]),
                    sigmas=self.sigmas[p],
                    sigma=float(self.sigma[p]),
                    lambdas=self.lambdas[p],
                    loo_scores=self.loo_scores[p],
                )
            )
        return out


def fit_rbf_batch(
    X: np.ndarray, codes: np.ndarray, classes: np.ndarray, *, n_lambdas: int = 20, n_sigmas: int = 26
) -> RLSBatch:
    """Fit ``P`` RBF RLS problems of the same size at once, choosing as :meth:`RLSClassifier.fit` does.

    The one-vs-one first layer of higy2016's hierarchical strategies is hundreds to thousands
    of small problems (one per object pair); stacking them turns a Python loop of ``P x
    n_sigmas`` eigendecompositions into ``n_sigmas`` batched ones with the same arithmetic,
    so every problem gets the lambda and sigma its own ``RLSClassifier().fit`` would choose
    (a test checks this) at a fraction of the overhead.

    Parameters
    ----------
    X : ndarray of shape (P, n, d)
        Each problem's training rows (already validated: finite floats).
    codes : ndarray of int, shape (P, n)
        Each row's class index in ``[0, T)``; every problem has every class.
    classes : ndarray of shape (P, T)
        The labels those indices stand for.
    n_lambdas, n_sigmas : int
        The automatic grids' sizes (GURLS': 20 and 26).

    Returns
    -------
    RLSBatch
    """
    X = np.asarray(X, dtype=np.float64)
    codes = np.asarray(codes, dtype=np.int64)
    n_l = int(check_scalar(n_lambdas, "n_lambdas", Integral, min_val=1))
    n_s = int(check_scalar(n_sigmas, "n_sigmas", Integral, min_val=1))
    if X.ndim != 3 or codes.shape != X.shape[:2]:
        raise ValueError(f"X: expected (P, n, d) and codes (P, n), got {X.shape} and {codes.shape}")
    P, n, _ = X.shape
    T = int(np.asarray(classes).shape[1])
    D = squared_distances(X)  # (P, n, n)
    # sigma_grid() per problem.
    iu = np.triu_indices(n, k=1)
    pairs = np.sort(D[:, iu[0], iu[1]], axis=1)
    positive = np.where(pairs > 0, pairs, np.inf).min(axis=1) if pairs.shape[1] else np.full(P, np.inf)
    low = pairs[:, int(SIGMA_PERCENTILE * pairs.shape[1])] if pairs.shape[1] else np.zeros(P)
    low = np.where(low > 0, low, positive)
    has = np.isfinite(low)
    smin = np.sqrt(np.where(has, low, 1.0))
    smax = np.sqrt(np.where(has, pairs[:, -1] if pairs.shape[1] else 1.0, 1.0))
    sigmas = smin[:, None] * (smax / smin)[:, None] ** np.linspace(0.0, 1.0, n_s)[None, :]
    sigmas[~has] = 1.0

    Y = -np.ones((P, n, T))
    np.put_along_axis(Y, codes[:, :, None], 1.0, axis=2)
    onehot = (Y > 0).astype(np.float64)
    support = onehot.sum(axis=1)  # (P, T)
    present = support > 0
    powers = np.linspace(0.0, 1.0, n_l)
    eps_n = n * np.finfo(np.float64).eps
    grids = np.empty((P, n_s, n_l))
    scores = np.empty((P, n_s, n_l))
    best_score = np.full(P, -np.inf)
    best_lam = np.full(P, -np.inf)
    best_j = np.zeros(P, dtype=np.int64)
    best_coef = np.empty((P, n, T))
    best_res = np.empty((P, n, T))
    rows = np.arange(P)
    for j in range(n_s):
        K = np.exp(-D / (sigmas[:, j] ** 2)[:, None, None])
        L, Q = np.linalg.eigh(0.5 * (K + K.transpose(0, 2, 1)))
        L, Q = np.clip(L[:, ::-1], 0.0, None), Q[:, :, ::-1]
        # lambda_grid() per problem, with _rank()'s rank.
        top = L[:, 0]
        rank = np.where(top > 0, np.count_nonzero((top * eps_n)[:, None] < L, axis=1), 0)
        l_r = np.where(rank >= 1, L[rows, np.maximum(rank - 1, 0)], 0.0)
        lmin = np.maximum(np.minimum(top * SMALL_NUMBER, l_r), LAMBDA_FLOOR)
        lmax = np.maximum(top, lmin)
        grid = lmin[:, None] * (lmax / lmin)[:, None] ** powers[None, :] / n  # (P, n_l)
        # _spectral_path(loo=True) per problem.
        inv = 1.0 / (L[:, None, :] + (n * grid)[:, :, None])  # (P, n_l, n)
        QtY = np.matmul(Q.transpose(0, 2, 1), Y)  # (P, n, T)
        C = np.matmul(Q[:, None], inv[:, :, :, None] * QtY[:, None, :, :])  # (P, n_l, n, T)
        G = np.matmul(Q * Q, inv.transpose(0, 2, 1)).transpose(0, 2, 1)  # (P, n_l, n): diag of (K + mu I)^-1
        R = C / G[:, :, :, None]
        tol = loo_tie_tolerance(R, top[:, None], n * grid)
        hit = prediction_credit(Y[:, None] - R, codes[:, None, :], tol)  # (P, n_l, n)
        recall = np.matmul(hit, onehot) / np.where(present, support, 1.0)[:, None, :]
        score = np.where(present[:, None, :], recall, 0.0).sum(axis=2) / present.sum(axis=1)[:, None]
        grids[:, j], scores[:, j] = grid, score
        # RLSClassifier.fit's choice: the lexicographic maximum of (score, lambda, sigma).
        rounded = np.round(score, _SCORE_DECIMALS)
        k = np.argmax(np.where(rounded == rounded.max(axis=1, keepdims=True), grid, -np.inf), axis=1)
        c_score, c_lam = rounded[rows, k], grid[rows, k]
        better = (c_score > best_score) | ((c_score == best_score) & (c_lam > best_lam))
        tie = (c_score == best_score) & (c_lam == best_lam) & (sigmas[:, j] >= sigmas[rows, best_j])
        take = better | tie | (j == 0)
        best_score, best_lam = np.where(take, c_score, best_score), np.where(take, c_lam, best_lam)
        best_j = np.where(take, j, best_j)
        best_coef[take] = C[rows[take], k[take]]
        best_res[take] = R[rows[take], k[take]]
    return RLSBatch(
        X_fit=X,
        classes=np.asarray(classes),
        dual_coef=best_coef,
        sigma=sigmas[rows, best_j],
        lambda_=best_lam,
        sigmas=sigmas,
        lambdas=grids,
        loo_scores=scores,
        loo_residuals=best_res,
    )
