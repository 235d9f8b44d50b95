"""Self-organising map quantiser of sinapov2011: vectors -> tokens over the map's nodes.

sinapov2011 trains one planar 6x6 SOM per modality (Euclidean metric, learning rate 0.7,
5 training cycles) on a random fifth of all vectors of the training interactions, then maps
each vector of an interaction to its best-matching unit (BMU), so that the interaction
becomes a token sequence over the 36 nodes. The paper used the GHSOM toolbox's defaults for
a non-growing map; :class:`SOMQuantizer` is an exact online (sequential) Kohonen SOM with a
documented schedule, compiled with numba.

Training schedule (``T = n_epochs * n_train`` updates, ``t = 0 .. T-1``, ``f = t / T``):

- learning rate ``alpha(t) = learning_rate * (1 - f)``: linear to ~0 (the last update
  uses ``learning_rate / T``);
- neighbourhood radius ``sigma(t) = sigma * (sigma_final / sigma) ** f``: exponential from
  ``sigma`` (default ``max(n_rows, n_cols) / 2``) to ``sigma_final`` (default 0.5);
- Gaussian neighbourhood on the grid: ``h_j = exp(-|r_j - r_bmu|^2 / (2 sigma(t)^2))``,
  update ``w_j += alpha(t) h_j (x - w_j)`` for every node, one vector at a time, in a new
  random order each epoch.

Initialisation is seeded: ``init="pca"`` (default) spreads the nodes on the plane of the
training sample's first two principal components, +-1 standard deviation along each (the
longer side of the grid along the first component); ``init="random"`` takes random
training vectors.
"""

from __future__ import annotations

import functools
import itertools
import math
import os
from collections.abc import Iterator, Sequence
from concurrent.futures import ThreadPoolExecutor
from contextlib import contextmanager
from numbers import Integral, Real
from typing import Any, TypeGuard

import numpy as np
from numpy.typing import ArrayLike
from sklearn.base import BaseEstimator, TransformerMixin
from sklearn.utils import check_random_state
from sklearn.utils.validation import check_array, check_is_fitted, validate_data
from threadpoolctl import ThreadpoolController

from sensorimotor.errors import InvalidOptionError
from sensorimotor.features.som_kernels import argmin_with_margin, row_norms, train_online

__all__ = ["SOMQuantizer", "grid_distances"]

#: Allowed values of ``SOMQuantizer(init=...)``.
INITS = ("pca", "random")
#: Identifies the output of :meth:`SOMQuantizer.to_arrays`.
FORMAT_NAME = "sensorimotor.SOMQuantizer"
FORMAT_VERSION = 1
_META_KEYS = (
    "format",
    "format_version",
    "params",
    "n_features_in",
    "n_train_vectors",
    "n_iter",
    "quantization_error",
)
#: Rows per block when mapping vectors: bounds the (rows, n_nodes) score block and keeps the
#: block and its input in cache.
_CHUNK_ROWS = 8192
#: Vectors per tile in the BMU kernel: its (n_nodes, tile) scores stay in L1.
_TILE = 64
# MiniSom's threshold for "grid neighbours" in the topographic error (8-neighbourhood).
_NEIGHBOUR_THRESHOLD = 1.42


def grid_distances(n_rows: int, n_cols: int) -> np.ndarray:
    """Euclidean distances between the nodes of a planar rectangular grid.

    Node ``i`` sits at row ``i // n_cols``, column ``i % n_cols``; unit spacing. This is the
    substitution cost of sinapov2011's Needleman-Wunsch alignment.

    Parameters
    ----------
    n_rows, n_cols : int
        Grid size, each >= 1.

    Returns
    -------
    ndarray of shape (n_rows * n_cols, n_rows * n_cols), float64
        Symmetric, zero diagonal.
    """
    _check_grid_size(n_rows, n_cols)
    grid = _grid_coordinates(n_rows, n_cols).astype(np.float64)
    diff = grid[:, None, :] - grid[None, :, :]
    return np.sqrt((diff**2).sum(axis=-1))


def _check_grid_size(n_rows: object, n_cols: object) -> None:
    for name, value in (("n_rows", n_rows), ("n_cols", n_cols)):
        if not _is_int(value) or value < 1:
            raise ValueError(f"{name} must be an integer >= 1, got {value!r}")


def _grid_coordinates(n_rows: int, n_cols: int) -> np.ndarray:
    """(n_nodes, 2) int64 row/column of each node, node index = row * n_cols + col."""
    rows, cols = np.divmod(np.arange(n_rows * n_cols, dtype=np.int64), n_cols)
    return np.stack([rows, cols], axis=1)


# --------------------------------------------------------------------------- estimator


def _check_meta_header(meta: dict[str, Any]) -> None:
    """Refuse :meth:`SOMQuantizer.to_arrays` metadata with a missing key or another format."""
    for key in _META_KEYS:
        if key not in meta:
            raise ValueError(f"meta is missing key {key!r}")
    if meta["format"] != FORMAT_NAME:
        raise ValueError(f"meta key 'format': expected {FORMAT_NAME!r}, got {meta['format']!r}")
    if meta["format_version"] != FORMAT_VERSION:
        raise ValueError(
            f"meta key 'format_version': expected {FORMAT_VERSION}, "
            f"got {meta['format_version']!r}"
        )


def _checked_model_arrays(
    arrays: dict[str, np.ndarray], n_rows: int, n_cols: int, n_features: int
) -> np.ndarray:
    """The stored weights, after checking the keys, shapes and values of :meth:`SOMQuantizer.to_arrays` arrays.

    Returns
    -------
    ndarray of shape (n_rows * n_cols, n_features)
        ``arrays["weights"]``, finite floating point.
    """
    n_nodes = n_rows * n_cols
    expected = {"weights": (n_nodes, n_features), "grid": (n_nodes, 2)}
    for key, shape in expected.items():
        if key not in arrays:
            raise ValueError(f"arrays is missing key {key!r} (expected shape {shape})")
        if np.shape(arrays[key]) != shape:
            raise ValueError(
                f"arrays key {key!r}: expected shape {shape} (n_rows * n_cols = {n_nodes}, "
                f"n_features_in = {n_features}), got {np.shape(arrays[key])}"
            )
    extra = sorted(set(arrays) - set(expected))
    if extra:
        raise ValueError(f"arrays has unexpected keys {extra}; expected {sorted(expected)}")
    weights = np.asarray(arrays["weights"])
    if not np.issubdtype(weights.dtype, np.floating) or not np.isfinite(weights).all():
        raise ValueError("arrays key 'weights': expected finite floating-point values")
    grid = np.asarray(arrays["grid"])
    if not np.array_equal(grid, _grid_coordinates(n_rows, n_cols)):
        raise ValueError(
            f"arrays key 'grid': expected the row/column of each node of a "
            f"{n_rows}x{n_cols} grid (node = row * n_cols + col)"
        )
    return weights


class SOMQuantizer(TransformerMixin, BaseEstimator):
    """Self-organising map that turns vectors into tokens (best-matching-unit indices).

    A planar rectangular ``n_rows x n_cols`` map with a Euclidean metric, trained by exact
    online Kohonen updates on a random ``sample_fraction`` of the vectors (sinapov2011: a
    6x6 map, learning rate 0.7, 5 cycles, 1/5 of the vectors). The schedule is in the module
    docstring.

    Parameters
    ----------
    n_rows, n_cols : int, default=6
        Grid size; node ``i`` is at row ``i // n_cols``, column ``i % n_cols``.
    learning_rate : float, default=0.7
        Initial learning rate in (0, 1]; decays linearly to ~0 over training.
    n_epochs : int, default=5
        Passes over the training sample, each in a new random order.
    sigma : float or None, default=None
        Initial Gaussian neighbourhood radius in grid units; None means
        ``max(n_rows, n_cols) / 2``.
    sigma_final : float, default=0.5
        Radius at the end of training (exponential decay from ``sigma``); must be > 0 and
        <= the initial radius.
    sample_fraction : float, default=0.2
        Share of the vectors, in (0, 1], drawn at random (without replacement) to train on.
    init : {"pca", "random"}, default="pca"
        Initial weights: the plane of the first two principal components, or random
        training vectors.
    random_state : int, RandomState instance or None, default=None
        Seeds the sample, the initialisation and the order of each epoch.
    n_jobs : int or None, default=None
        Threads for mapping vectors to units (predict, transform, the errors): None means
        1, -1 all CPUs. Training is sequential by nature and always uses one thread.
        Results do not depend on it.

    Attributes
    ----------
    weights_ : ndarray of shape (n_nodes, n_features), float64
        Node prototypes, ``n_nodes = n_rows * n_cols``.
    grid_ : ndarray of shape (n_nodes, 2), int64
        Row and column of each node.
    n_features_in_ : int
    feature_names_in_ : ndarray of shape (n_features,)
        Only when fitted on a DataFrame with string column names.
    n_train_vectors_ : int
        Vectors drawn to train on: ``max(1, round(sample_fraction * n_vectors))``.
    n_iter_ : int
        Epochs run.
    quantization_error_ : float
        Mean Euclidean distance from each training vector to its BMU.

    Examples
    --------
    >>> rng = np.random.default_rng(0)
    >>> som = SOMQuantizer(n_rows=3, n_cols=3, random_state=0).fit(rng.normal(size=(500, 4)))
    >>> tokens = som.transform([rng.normal(size=(20, 4)), rng.normal(size=(7, 4))])
    >>> [t.shape for t in tokens]
    [(20,), (7,)]
    """

    def __init__(
        self,
        *,
        n_rows: int = 6,
        n_cols: int = 6,
        learning_rate: float = 0.7,
        n_epochs: int = 5,
        sigma: float | None = None,
        sigma_final: float = 0.5,
        sample_fraction: float = 0.2,
        init: str = "pca",
        random_state: int | np.random.RandomState | None = None,
        n_jobs: int | None = None,
    ) -> None:
        self.n_rows = n_rows
        self.n_cols = n_cols
        self.learning_rate = learning_rate
        self.n_epochs = n_epochs
        self.sigma = sigma
        self.sigma_final = sigma_final
        self.sample_fraction = sample_fraction
        self.init = init
        self.random_state = random_state
        self.n_jobs = n_jobs

    def __sklearn_tags__(self) -> Any:
        tags = super().__sklearn_tags__()
        # transform returns integer tokens, whatever the input dtype.
        tags.transformer_tags.preserves_dtype = []
        return tags

    # ------------------------------------------------------------------ fitting

    def fit(self, X: np.ndarray | Sequence[np.ndarray], y: object = None) -> SOMQuantizer:
        """Train the map.

        Parameters
        ----------
        X : array-like of shape (n_vectors, n_features), or a list/tuple of arrays of shape
            (n_timepoints_i, n_features)
            Vectors, or sequences whose vectors are pooled.
        y : ignored

        Returns
        -------
        self
        """
        sigma0 = self._check_params()
        data, _ = self._validate_input(X, reset=True, allow_sequences=True)
        rng = check_random_state(self.random_state)
        n_vectors = data.shape[0]
        n_train = max(1, round(self.sample_fraction * n_vectors))
        if n_train < n_vectors:
            rows = np.sort(rng.choice(n_vectors, size=n_train, replace=False))
            sample = np.ascontiguousarray(data[rows], dtype=np.float64)
        else:
            sample = np.ascontiguousarray(data, dtype=np.float64)
        with _one_blas_thread():
            weights = self._initial_weights(sample, rng)
        order = np.empty((self.n_epochs, n_train), dtype=np.int64)
        for epoch in range(self.n_epochs):
            order[epoch] = rng.permutation(n_train)
        weights_t = np.ascontiguousarray(weights.T)
        train_online(
            sample,
            order,
            weights_t,
            int(self.n_rows),
            int(self.n_cols),
            float(self.learning_rate),
            float(sigma0),
            float(self.sigma_final),
        )
        self.weights_ = np.ascontiguousarray(weights_t.T)
        self.grid_ = _grid_coordinates(self.n_rows, self.n_cols)
        self.n_train_vectors_ = int(n_train)
        self.n_iter_ = int(self.n_epochs)
        self.quantization_error_ = self._quantization_error(sample)
        return self

    def _check_params(self) -> float:
        """Validate the hyperparameters; return the initial radius."""
        _check_grid_size(self.n_rows, self.n_cols)
        if not _is_int(self.n_epochs) or self.n_epochs < 1:
            raise ValueError(f"n_epochs must be an integer >= 1, got {self.n_epochs!r}")
        if not _is_real(self.learning_rate) or not 0.0 < self.learning_rate <= 1.0:
            raise ValueError(
                f"learning_rate must be a number in (0, 1], got {self.learning_rate!r}"
            )
        if not _is_real(self.sample_fraction) or not 0.0 < self.sample_fraction <= 1.0:
            raise ValueError(
                f"sample_fraction must be a number in (0, 1], got {self.sample_fraction!r}"
            )
        if self.sigma is None:
            sigma0 = max(self.n_rows, self.n_cols) / 2.0
        elif _is_real(self.sigma) and math.isfinite(self.sigma) and self.sigma > 0:
            sigma0 = float(self.sigma)
        else:
            raise ValueError(f"sigma must be None or a finite number > 0, got {self.sigma!r}")
        if not _is_real(self.sigma_final) or not 0.0 < self.sigma_final <= sigma0:
            raise ValueError(
                f"sigma_final must be a number in (0, sigma] = (0, {sigma0:g}] "
                f"(the radius only shrinks), got {self.sigma_final!r}"
            )
        if self.init not in INITS:
            raise InvalidOptionError("init", self.init, INITS)
        _resolve_n_jobs(self.n_jobs)
        return sigma0

    def _initial_weights(self, sample: np.ndarray, rng: np.random.RandomState) -> np.ndarray:
        """(n_nodes, n_features) float64 starting prototypes from the training sample."""
        n_nodes = self.n_rows * self.n_cols
        n_train, n_features = sample.shape
        if self.init == "random":
            rows = rng.choice(n_train, size=n_nodes, replace=n_train < n_nodes)
            return sample[rows].copy()
        mean = sample.mean(axis=0)
        centred = sample - mean
        cov = centred.T @ centred / max(n_train - 1, 1)
        eigvals, eigvecs = np.linalg.eigh(cov)
        # An eigenvector's sign is arbitrary (LAPACK builds differ): make its largest
        # component positive so that the map's orientation is reproducible.
        largest = np.abs(eigvecs).argmax(axis=0)
        eigvecs = eigvecs * np.sign(eigvecs[largest, np.arange(n_features)])
        top = np.argsort(eigvals)[::-1]
        # Scale each direction by its standard deviation; a missing second component
        # (one feature) is a zero direction, so the grid collapses onto a line.
        axes = np.zeros((2, n_features))
        for i in range(min(2, n_features)):
            axes[i] = eigvecs[:, top[i]] * math.sqrt(max(eigvals[top[i]], 0.0))
        major, minor = (axes[0], axes[1]) if self.n_rows >= self.n_cols else (axes[1], axes[0])
        row_pos = np.linspace(-1.0, 1.0, self.n_rows) if self.n_rows > 1 else np.zeros(1)
        col_pos = np.linspace(-1.0, 1.0, self.n_cols) if self.n_cols > 1 else np.zeros(1)
        grid = _grid_coordinates(self.n_rows, self.n_cols)
        return mean + row_pos[grid[:, 0], None] * major + col_pos[grid[:, 1], None] * minor

    # ------------------------------------------------------------------ mapping

    def predict(self, X: np.ndarray) -> np.ndarray:
        """Best-matching unit of each vector.

        Scores (squared distances less a per-vector constant) come from one matrix product
        per block of vectors, in float32 for float32 input (float64 otherwise), against
        prototypes centred on their mean; vectors whose best two scores lie within a bound
        on the rounding error are recomputed exactly in float64. The result therefore equals
        the exact float64 argmin of the Euclidean distances, ties going to the lowest index.

        Parameters
        ----------
        X : array-like of shape (n_vectors, n_features)

        Returns
        -------
        ndarray of shape (n_vectors,), int64
            Node indices in ``[0, n_nodes)``.
        """
        check_is_fitted(self)
        if _looks_like_sequences(X):
            raise ValueError(
                "predict takes one 2-D array (n_vectors, n_features); "
                "use transform for a list of sequences"
            )
        # Finiteness is checked block by block inside _bmu, saving a pass over the data.
        data, _ = self._validate_input(X, reset=False, allow_sequences=False, check_finite=False)
        return self._bmu(data)

    def transform(self, X: np.ndarray | Sequence[np.ndarray]) -> np.ndarray | list[np.ndarray]:
        """Token sequences: each vector replaced by its best-matching unit.

        Parameters
        ----------
        X : array-like of shape (n_vectors, n_features), or a list/tuple of arrays of shape
            (n_timepoints_i, n_features)

        Returns
        -------
        ndarray of shape (n_vectors,), int64, or list of ndarrays of shape (n_timepoints_i,)
            One token array for a 2-D input, one per sequence for a list.
        """
        check_is_fitted(self)
        data, lengths = self._validate_input(
            X, reset=False, allow_sequences=True, check_finite=False
        )
        tokens = self._bmu(data, lengths)
        if lengths is None:
            return tokens
        return list(np.split(tokens, np.cumsum(lengths)[:-1]))

    def quantization_error(self, X: np.ndarray | Sequence[np.ndarray]) -> float:
        """Mean Euclidean distance from each vector to its best-matching unit.

        Parameters
        ----------
        X : array-like of shape (n_vectors, n_features), or a list of sequences (pooled)

        Returns
        -------
        float
        """
        check_is_fitted(self)
        data, _ = self._validate_input(X, reset=False, allow_sequences=True)
        return self._quantization_error(data)

    def topographic_error(self, X: np.ndarray | Sequence[np.ndarray]) -> float:
        """Share of vectors whose best and second-best units are not grid neighbours.

        Neighbours are the 8-neighbourhood (grid distance <= 1.42, as MiniSom), computed
        from exact float64 distances.

        Parameters
        ----------
        X : array-like of shape (n_vectors, n_features), or a list of sequences (pooled)

        Returns
        -------
        float in [0, 1]
        """
        check_is_fitted(self)
        if self.weights_.shape[0] < 2:
            raise ValueError(
                "the topographic error needs a map with at least 2 nodes, this one has 1"
            )
        data, _ = self._validate_input(X, reset=False, allow_sequences=True)
        errors = 0
        for start in range(0, data.shape[0], _CHUNK_ROWS):
            d2 = self._exact_sq_distances(data[start : start + _CHUNK_ROWS])
            top2 = np.argsort(d2, axis=1, kind="stable")[:, :2]
            gap = self.grid_[top2[:, 0]] - self.grid_[top2[:, 1]]
            errors += int((np.sqrt((gap**2).sum(axis=1)) > _NEIGHBOUR_THRESHOLD).sum())
        return errors / data.shape[0]

    def node_distances(self) -> np.ndarray:
        """Euclidean distances between the nodes on the grid (sinapov2011's NW cost).

        Returns
        -------
        ndarray of shape (n_nodes, n_nodes), float64
        """
        return grid_distances(self.n_rows, self.n_cols)

    def _bmu(self, data: np.ndarray, lengths: list[int] | None = None) -> np.ndarray:
        """(n_vectors,) int64 BMUs of ``data`` (n_vectors, n_features), NaN/inf checked here.

        Scores ``|w'|^2 + 2 c.w' - 2 x.w'`` (the squared distance less a per-vector
        constant; ``w' = w - c``, ``c`` the prototypes' mean) come from one BLAS product per
        block in the input's precision (float32 input stays float32); blocks bound the
        memory at ``_CHUNK_ROWS * n_nodes`` scores. ``n_jobs`` threads take contiguous
        ranges of blocks, BLAS held to one thread (its own threads spin-wait badly on a
        busy machine, and they would compete with ours). ``lengths`` (of the sequences
        pooled in ``data``) only serve the error message.
        """
        weights = self.weights_
        n_vectors, n_features = data.shape
        dtype: type[np.floating[Any]] = np.float32 if data.dtype == np.float32 else np.float64
        centre = weights.mean(axis=0)
        w_centred = weights - centre
        w_max = float(np.sqrt((w_centred**2).sum(axis=1).max()))
        c_norm = float(np.sqrt((centre**2).sum()))
        # Far from the origin relative to the map's spread, float32 scores would leave most
        # vectors within the error bound (and on the slow exact path): use float64 instead.
        if dtype == np.float32 and c_norm > 64.0 * w_max:
            dtype = np.float64
        u = float(np.finfo(dtype).eps) / 2.0
        w_cast_t = np.ascontiguousarray(w_centred.T, dtype=dtype)
        offsets = (w_centred**2).sum(axis=1) + 2.0 * (w_centred * centre).sum(axis=1)
        offsets = offsets.astype(dtype)
        # Rounding error of one score, in units of u: the dot product (n_features) and the
        # rounding of w' (1), doubled by the 2 x.w', plus the final subtraction (2 of
        # |x||w'|, 4 kept as slack); the offset and the subtraction add about 3 of
        # |w'|^2 + 2 |c||w'|.
        coef_xw = (2.0 * n_features + 8.0) * u
        coef_w = 3.0 * u * (w_max * w_max + 2.0 * c_norm * w_max)
        out = np.empty(n_vectors, dtype=np.int64)

        def run(first: int, last: int) -> None:
            size = min(last - first, _CHUNK_ROWS)
            x_norms = np.empty(size, dtype=np.float64)
            unsure = np.empty(size, dtype=np.bool_)
            tile = np.empty((len(weights), _TILE), dtype=dtype)
            best = np.empty(_TILE, dtype=dtype)
            second = np.empty(_TILE, dtype=dtype)
            arg = np.empty(_TILE, dtype=np.int32)
            for start in range(first, last, _CHUNK_ROWS):
                stop = min(start + _CHUNK_ROWS, last)
                block = np.asarray(data[start:stop], dtype=dtype)
                # (rows, n_nodes): BLAS is fastest with the long dimension first. Non-finite
                # or huge input yields NaN/inf scores: such rows are flagged and handled below.
                with np.errstate(invalid="ignore", over="ignore"):
                    cross = block @ w_cast_t
                row_norms(block, x_norms)
                flags = unsure[: stop - start]
                argmin_with_margin(
                    cross, offsets, x_norms, coef_xw, coef_w, w_max,
                    out[start:stop], flags, tile, best, second, arg,
                )
                redo = np.flatnonzero(flags)
                if redo.size:
                    rows = np.asarray(data[start + redo], dtype=np.float64)
                    finite = np.isfinite(rows).all(axis=1)
                    if not finite.all():
                        where = _locate(start + int(redo[~finite][0]), lengths)
                        raise ValueError(f"{where} contains NaN or infinity")
                    out[start + redo] = self._exact_sq_distances(rows).argmin(axis=1)

        n_blocks = -(-n_vectors // _CHUNK_ROWS)
        n_threads = min(_resolve_n_jobs(self.n_jobs), n_blocks)
        with _one_blas_thread():
            if n_threads <= 1:
                run(0, n_vectors)
            else:
                # Contiguous ranges of whole blocks, one per thread.
                bounds = [
                    min(n_vectors, (n_blocks * i // n_threads) * _CHUNK_ROWS)
                    for i in range(n_threads + 1)
                ]
                with ThreadPoolExecutor(max_workers=n_threads) as pool:
                    futures = [pool.submit(run, a, b) for a, b in itertools.pairwise(bounds)]
                    for future in futures:
                        future.result()
        return out

    def _exact_sq_distances(self, block: np.ndarray) -> np.ndarray:
        """(n, n_nodes) float64 squared distances by explicit differences (no cancellation)."""
        diff = np.asarray(block, dtype=np.float64)[:, None, :] - self.weights_[None, :, :]
        return (diff**2).sum(axis=2)

    def _quantization_error(self, data: np.ndarray, lengths: list[int] | None = None) -> float:
        bmu = self._bmu(data, lengths)
        total = 0.0
        for start in range(0, data.shape[0], _CHUNK_ROWS):
            block = np.asarray(data[start : start + _CHUNK_ROWS], dtype=np.float64)
            nearest = self.weights_[bmu[start : start + _CHUNK_ROWS]]
            total += float(np.sqrt(((block - nearest) ** 2).sum(axis=1)).sum())
        return total / data.shape[0]

    # ------------------------------------------------------------------ validation

    def _validate_input(
        self, X: object, *, reset: bool, allow_sequences: bool, check_finite: bool = True
    ) -> tuple[np.ndarray, list[int] | None]:
        """Pooled (n_vectors, n_features) float array, and the sequence lengths (or None).

        ``check_finite=False`` leaves the NaN/inf check to the caller (:meth:`_bmu`).
        """
        if isinstance(X, list | tuple) and len(X) == 0:
            raise ValueError("X is empty: expected at least one vector or sequence")
        if allow_sequences and _looks_like_sequences(X):
            return self._validate_sequences(
                X,  # type: ignore[arg-type]
                reset=reset,
                check_finite=check_finite,
            )
        if isinstance(X, np.ndarray) and X.ndim == 3:
            raise ValueError(
                f"X must be a 2-D array (n_vectors, n_features) or a list of 2-D sequences "
                f"(n_timepoints, n_features); got a 3-D array of shape {X.shape}: pass list(X)"
            )
        data = validate_data(
            self, X, reset=reset, dtype=[np.float64, np.float32], ensure_all_finite=check_finite
        )
        return data, None

    def _validate_sequences(
        self, X: Sequence[ArrayLike], *, reset: bool, check_finite: bool
    ) -> tuple[np.ndarray, list[int]]:
        arrays = []
        n_features = None
        for i, seq in enumerate(X):
            if np.ndim(seq) != 2:
                raise ValueError(
                    f"X[{i}] must be a 2-D array (n_timepoints, n_features), "
                    f"got shape {np.shape(seq)}"
                )
            arr = check_array(
                seq,
                dtype=[np.float64, np.float32],
                ensure_all_finite=check_finite,
                ensure_min_samples=0,
                ensure_min_features=0,  # checked below, with a message about sequences
                input_name=f"X[{i}]",
            )
            if n_features is None:
                n_features = arr.shape[1]
            elif arr.shape[1] != n_features:
                raise ValueError(f"X[{i}] has {arr.shape[1]} features, but X[0] has {n_features}")
            arrays.append(arr)
        assert n_features is not None  # _looks_like_sequences guarantees one sequence
        if n_features == 0:
            raise ValueError("the sequences have 0 features; at least 1 is required")
        if reset:
            self.n_features_in_ = n_features
            if hasattr(self, "feature_names_in_"):
                del self.feature_names_in_
        elif n_features != self.n_features_in_:
            raise ValueError(
                f"X has {n_features} features, but {type(self).__name__} is expecting "
                f"{self.n_features_in_} features as input."
            )
        lengths = [a.shape[0] for a in arrays]
        if reset and sum(lengths) == 0:
            raise ValueError(
                f"all {len(arrays)} sequences are empty; at least 1 vector is required to fit"
            )
        return np.concatenate(arrays, axis=0), lengths

    # ------------------------------------------------------------------ serialisation

    def to_arrays(self) -> tuple[dict[str, np.ndarray], dict[str, Any]]:
        """The fitted model as named arrays plus JSON-able metadata (no pickle).

        ``random_state`` is kept only when it is an int or None (a RandomState instance is
        stored as None: predicting needs no seed).

        Returns
        -------
        arrays : dict
            ``"weights"``: (n_nodes, n_features) float64; ``"grid"``: (n_nodes, 2) int64.
        meta : dict
            ``format``, ``format_version``, ``params`` (hyperparameters),
            ``n_features_in``, ``n_train_vectors``, ``n_iter``, ``quantization_error`` and,
            when fitted on named columns, ``feature_names_in``.
        """
        check_is_fitted(self)
        params = self.get_params()
        rs = params["random_state"]
        params["random_state"] = int(rs) if isinstance(rs, Integral) else None
        meta: dict[str, Any] = {
            "format": FORMAT_NAME,
            "format_version": FORMAT_VERSION,
            "params": params,
            "n_features_in": int(self.n_features_in_),
            "n_train_vectors": int(self.n_train_vectors_),
            "n_iter": int(self.n_iter_),
            "quantization_error": float(self.quantization_error_),
        }
        if hasattr(self, "feature_names_in_"):
            meta["feature_names_in"] = [str(n) for n in self.feature_names_in_]
        arrays = {"weights": self.weights_.copy(), "grid": self.grid_.copy()}
        return arrays, meta

    @classmethod
    def _from_params(cls, params: object) -> SOMQuantizer:
        """An unfitted model with the stored hyperparameters, checked as ``fit`` checks them."""
        if not isinstance(params, dict):
            raise ValueError(f"meta key 'params': expected a dict, got {type(params).__name__}")
        unknown = sorted(set(params) - set(cls().get_params()))
        if unknown:
            raise ValueError(f"meta key 'params': unknown hyperparameters {unknown}")
        model = cls(**params)
        model._check_params()
        return model

    @classmethod
    def from_arrays(cls, arrays: dict[str, np.ndarray], meta: dict[str, Any]) -> SOMQuantizer:
        """Rebuild a fitted model from :meth:`to_arrays` output.

        Parameters
        ----------
        arrays : dict
            ``"weights"`` (n_nodes, n_features) and ``"grid"`` (n_nodes, 2).
        meta : dict

        Returns
        -------
        SOMQuantizer

        Raises
        ------
        ValueError
            Naming the missing or bad key and what was expected.
        """
        _check_meta_header(meta)
        model = cls._from_params(meta["params"])
        n_features = meta["n_features_in"]
        if not _is_int(n_features) or n_features < 1:
            raise ValueError(
                f"meta key 'n_features_in': expected an integer >= 1, got {n_features!r}"
            )
        weights = _checked_model_arrays(arrays, model.n_rows, model.n_cols, n_features)
        model.weights_ = np.ascontiguousarray(weights, dtype=np.float64)
        model.grid_ = _grid_coordinates(model.n_rows, model.n_cols)
        model.n_features_in_ = int(n_features)
        if "feature_names_in" in meta:
            names = np.asarray(meta["feature_names_in"], dtype=object)
            if names.shape != (n_features,):
                raise ValueError(
                    f"meta key 'feature_names_in': expected {n_features} names, "
                    f"got shape {names.shape}"
                )
            model.feature_names_in_ = names
        model.n_train_vectors_ = int(meta["n_train_vectors"])
        model.n_iter_ = int(meta["n_iter"])
        model.quantization_error_ = float(meta["quantization_error"])
        return model


@functools.cache
def _threadpool_controller() -> ThreadpoolController:
    return ThreadpoolController()


@contextmanager
def _one_blas_thread() -> Iterator[None]:
    """Hold BLAS to one thread: our products are small, and BLAS's own threads spin-wait."""
    with _threadpool_controller().limit(limits=1, user_api="blas"):
        yield


def _resolve_n_jobs(n_jobs: int | None) -> int:
    """Threads for ``n_jobs``: None -> 1, -1 -> all usable CPUs, -2 -> all but one, ..."""
    if n_jobs is None:
        return 1
    if not _is_int(n_jobs) or n_jobs == 0:
        raise ValueError(f"n_jobs must be None or a non-zero integer, got {n_jobs!r}")
    if n_jobs > 0:
        return int(n_jobs)
    # The CPUs this process may run on (fewer than os.cpu_count() under a CPU mask).
    has_affinity = hasattr(os, "sched_getaffinity")
    n_cpus = len(os.sched_getaffinity(0)) if has_affinity else os.cpu_count() or 1
    return max(1, n_cpus + 1 + int(n_jobs))


def _locate(row: int, lengths: list[int] | None) -> str:
    """Name pooled row ``row`` for a message: "X row 5", or "X[2] row 3" for sequences."""
    if lengths is None:
        return f"X row {row}"
    seq = int(np.searchsorted(np.cumsum(lengths), row, side="right"))
    return f"X[{seq}] row {row - sum(lengths[:seq])}"


def _is_int(value: object) -> TypeGuard[int]:
    # An int or another Integral (a NumPy integer): these compare and index as an int does.
    return isinstance(value, Integral) and not isinstance(value, bool)


def _is_real(value: object) -> bool:
    return isinstance(value, Real) and not isinstance(value, bool)


def _looks_like_sequences(X: object) -> bool:
    """A non-empty list/tuple whose first element is 2-D (a list of rows is a 2-D array)."""
    return isinstance(X, list | tuple) and len(X) > 0 and np.ndim(X[0]) == 2
