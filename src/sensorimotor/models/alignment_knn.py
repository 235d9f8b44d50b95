"""k-nearest-neighbour classification of token sequences by global alignment (sinapov2011).

The distance between two sequences is their Needleman-Wunsch alignment cost
(:mod:`sensorimotor.align`); the probability of a class is the share of the ``k`` nearest
training sequences that carry it (the paper's k = 3: two of three neighbours labelled
*plastic ball* give P = 2/3). The predicted class is the most frequent neighbour label,
ties going to the class of the nearest tied neighbour, so a prediction never depends on
the order of the class list.
"""

from __future__ import annotations

from collections.abc import Sequence
from numbers import Integral, Real
from typing import Any, ClassVar

import numpy as np
from sklearn.base import BaseEstimator, ClassifierMixin, _fit_context
from sklearn.utils._param_validation import Interval, StrOptions
from sklearn.utils.validation import check_is_fitted, validate_data

from sensorimotor.align import PRECISIONS, alignment_distances, default_gap, grid_costs

#: Values of ``metric``.
METRICS = ("needleman-wunsch", "precomputed")
#: Values of ``tie_break``.
TIE_BREAKS = ("nearest", "first")


def nearest_codes(distances: np.ndarray, codes: np.ndarray, k: int, *, mask: np.ndarray | None = None) -> np.ndarray:
    """Labels of the ``k`` nearest candidates of each row, nearest first.

    Parameters
    ----------
    distances : ndarray of shape (n_queries, n_candidates)
    codes : ndarray of shape (n_candidates,)
        Integer label code of each candidate.
    k : int
        Neighbours per row; rows with fewer allowed candidates are padded with -1.
    mask : ndarray of bool, shape (n_queries, n_candidates), optional
        Which candidates each row may use (all when omitted).

    Returns
    -------
    ndarray of int64, shape (n_queries, k)
        Candidate codes; ties in distance go to the lower candidate index (a stable sort).
    """
    d = np.asarray(distances, dtype=np.float64)
    if mask is not None:
        d = np.where(mask, d, np.inf)
    k_eff = min(int(k), d.shape[1])
    order = np.argsort(d, axis=1, kind="stable")[:, :k_eff]
    out = np.full((d.shape[0], int(k)), -1, dtype=np.int64)
    picked = np.asarray(codes, dtype=np.int64)[order]
    valid = np.isfinite(np.take_along_axis(d, order, axis=1))
    out[:, :k_eff] = np.where(valid, picked, -1)
    return out


def neighbour_shares(neighbours: np.ndarray, n_classes: int) -> np.ndarray:
    """Class probabilities as the share of the (valid) neighbours with each label.

    Parameters
    ----------
    neighbours : ndarray of int, shape (n_queries, k)
        Neighbour codes from :func:`nearest_codes` (-1 = no neighbour).
    n_classes : int

    Returns
    -------
    ndarray of shape (n_queries, n_classes)
        Rows sum to one; a row without neighbours is uniform.
    """
    nb = np.asarray(neighbours, dtype=np.int64)
    counts = np.zeros((nb.shape[0], n_classes))
    rows = np.repeat(np.arange(nb.shape[0]), nb.shape[1])
    flat = nb.ravel()
    ok = flat >= 0
    np.add.at(counts, (rows[ok], flat[ok]), 1.0)
    total = counts.sum(axis=1, keepdims=True)
    return np.where(total > 0, counts / np.where(total > 0, total, 1.0), 1.0 / n_classes)


def vote(neighbours: np.ndarray, n_classes: int) -> np.ndarray:
    """Majority label of each row's neighbours; ties go to the nearest tied neighbour's label.

    Returns
    -------
    ndarray of int64, shape (n_queries,)
        Class codes (0 for a row without neighbours).
    """
    nb = np.asarray(neighbours, dtype=np.int64)
    shares = neighbour_shares(nb, n_classes)
    best = shares.max(axis=1, keepdims=True)
    # Scan neighbours nearest first and keep the first whose class has the top share.
    safe = np.where(nb >= 0, nb, 0)
    is_top = (np.take_along_axis(shares, safe, axis=1) == best) & (nb >= 0)
    first = np.argmax(is_top, axis=1)
    out = safe[np.arange(nb.shape[0]), first]
    return np.where(is_top.any(axis=1), out, 0)


def _as_sequences(X: Any, name: str) -> list[np.ndarray]:
    """Token sequences from a list of 1-D integer arrays or a 2-D integer array (one per row)."""
    if isinstance(X, np.ndarray) and X.ndim == 2:
        items: Sequence[Any] = list(X)
    elif isinstance(X, np.ndarray) and X.ndim == 1 and X.dtype != object:
        raise ValueError(f"{name}: expected a list of token sequences or a 2-D array of tokens, got a 1-D array")
    else:
        items = list(X)
    out = []
    for i, s in enumerate(items):
        a = np.asarray(s)
        if a.ndim != 1:
            raise ValueError(f"{name}[{i}]: expected a 1-D token sequence, got shape {a.shape}")
        integral = np.issubdtype(a.dtype, np.floating) and np.all(np.isfinite(a)) and np.all(a == np.round(a))
        if a.size and not np.issubdtype(a.dtype, np.integer) and not integral:
            raise ValueError(f"{name}[{i}]: expected integer tokens, got dtype {a.dtype}")
        out.append(a.astype(np.int64))
    if not out:
        raise ValueError(f"{name}: expected at least one sequence, got none")
    return out


class AlignmentKNNClassifier(ClassifierMixin, BaseEstimator):
    """k-NN over token sequences with Needleman-Wunsch distances and neighbour-share probabilities.

    Parameters
    ----------
    n_neighbors : int
        k (the paper: 3).
    costs : ndarray of shape (n_tokens, n_tokens) or None
        Substitution costs; None: Euclidean distances between the nodes of a 6x6 grid
        (the paper's choice for SOM tokens).
    gap : float or None
        Linear gap cost; None: the mean off-diagonal substitution cost.
    metric : {"needleman-wunsch", "precomputed"}
        With "precomputed", ``X`` is a distance matrix: (n, n) in ``fit``,
        (n_queries, n_train) in ``predict``.
    precision : {"auto", "int16", "int32", "float64"}
        Alignment kernel (see :func:`sensorimotor.align.alignment_distances`).
    n_threads : int or None
        Threads of the alignment kernel.
    tie_break : {"nearest", "first"}
        How ``predict`` resolves equal neighbour shares: the class of the nearest tied
        neighbour (default), or the first class in ``classes_`` (``argmax`` of
        ``predict_proba``, scikit-learn's convention and WEKA's).

    Attributes
    ----------
    classes_ : ndarray of shape (n_classes,)
    sequences_ : list of ndarray
        Training token sequences (not with "precomputed").
    y_codes_ : ndarray of shape (n_train,)
        Class index of each training sequence.
    """

    _parameter_constraints: ClassVar[dict[str, list[Any]]] = {
        "n_neighbors": [Interval(Integral, 1, None, closed="left")],
        # The costs' shape and values are the alignment's to check (sensorimotor.align).
        "costs": ["array-like", None],
        "gap": [Real, None],
        "metric": [StrOptions(set(METRICS))],
        "precision": [StrOptions(set(PRECISIONS))],
        # The upper bound (NUMBA_NUM_THREADS) is the alignment's to check.
        "n_threads": [Interval(Integral, 1, None, closed="left"), None],
        "tie_break": [StrOptions(set(TIE_BREAKS))],
    }

    def __init__(
        self,
        n_neighbors: int = 3,
        *,
        costs: np.ndarray | None = None,
        gap: float | None = None,
        metric: str = "needleman-wunsch",
        precision: str = "auto",
        n_threads: int | None = None,
        tie_break: str = "nearest",
    ) -> None:
        self.n_neighbors = n_neighbors
        self.costs = costs
        self.gap = gap
        self.metric = metric
        self.precision = precision
        self.n_threads = n_threads
        self.tie_break = tie_break

    def __sklearn_tags__(self) -> Any:
        tags = super().__sklearn_tags__()
        tags.input_tags.pairwise = self.metric == "precomputed"
        return tags

    def _costs(self) -> tuple[np.ndarray, float]:
        costs = grid_costs(6, 6) if self.costs is None else np.asarray(self.costs, dtype=np.float64)
        gap = default_gap(costs) if self.gap is None else float(self.gap)
        return costs, gap

    @_fit_context(prefer_skip_nested_validation=True)
    def fit(self, X: Any, y: Any) -> AlignmentKNNClassifier:
        """Store the training sequences (or check the precomputed matrix) and labels.

        Parameters
        ----------
        X : list of ndarray of shape (n_i,) or ndarray of shape (n, n)
            Token sequences, or with ``metric="precomputed"`` training distances.
        y : array-like of shape (n,)
        """
        if self.metric == "precomputed":
            X, y = validate_data(self, X, y)
            if X.shape[0] != X.shape[1]:
                raise ValueError(f"precomputed X: expected a square (n, n) distance matrix, got shape {X.shape}")
            self.n_train_ = X.shape[0]
        else:
            seqs = _as_sequences(X, "X")
            y = np.asarray(y)
            if y.ndim != 1 or y.shape[0] != len(seqs):
                raise ValueError(f"y: expected {len(seqs)} labels (one per sequence), got shape {y.shape}")
            costs, _ = self._costs()
            for i, s in enumerate(seqs):
                if s.size and (s.min() < 0 or s.max() >= costs.shape[0]):
                    raise ValueError(f"X[{i}]: expected tokens in [0, {costs.shape[0]}), found {s.min()}..{s.max()}")
            self.sequences_ = seqs
            self.n_train_ = len(seqs)
        from sklearn.utils.multiclass import check_classification_targets

        check_classification_targets(y)
        self.classes_, self.y_codes_ = np.unique(y, return_inverse=True)
        return self

    def distances(self, X: Any) -> np.ndarray:
        """Distances from each query to each training sequence, shape (n_queries, n_train)."""
        check_is_fitted(self, "y_codes_")
        if self.metric == "precomputed":
            D = validate_data(self, X, reset=False)
            if D.shape[1] != self.n_train_:
                raise ValueError(
                    f"precomputed X: expected {self.n_train_} columns (one per training row), got {D.shape[1]}"
                )
            return np.asarray(D, dtype=np.float64)
        costs, gap = self._costs()
        return alignment_distances(
            _as_sequences(X, "X"),
            self.sequences_,
            costs=costs,
            gap=gap,
            precision=self.precision,
            n_threads=self.n_threads,
        )

    def kneighbors_codes(self, X: Any) -> np.ndarray:
        """Class codes of the ``n_neighbors`` nearest training sequences, shape (n_queries, k)."""
        return nearest_codes(self.distances(X), self.y_codes_, int(self.n_neighbors))

    def predict_proba(self, X: Any) -> np.ndarray:
        """Neighbour shares, shape (n_queries, n_classes), columns in ``classes_`` order."""
        check_is_fitted(self, "y_codes_")
        return neighbour_shares(self.kneighbors_codes(X), len(self.classes_))

    def predict(self, X: Any) -> np.ndarray:
        """Majority neighbour label (ties: see ``tie_break``), shape (n_queries,)."""
        check_is_fitted(self, "y_codes_")
        nb = self.kneighbors_codes(X)
        if self.tie_break == "first":
            return self.classes_[np.argmax(neighbour_shares(nb, len(self.classes_)), axis=1)]
        return self.classes_[vote(nb, len(self.classes_))]
