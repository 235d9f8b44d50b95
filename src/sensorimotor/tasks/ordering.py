"""Learning to order objects (sinapov2016): similarity, grounding features, recognition, insertion.

The pieces, each usable on its own:

* :func:`knn_count_similarity`: the per-context object similarity ``R^c`` (kNN counts);
* :func:`discover_order`: an order of the objects from ``R^c`` (chain form or spectral
  seriation, :mod:`sensorimotor.models.structural_form`), as cluster *positions*;
* :func:`series_distances`: the grounding feature of a series, one distance per context's
  order (the paper's ``d(S_n, S_n^c)``);
* :func:`sample_series`, :func:`count_increasing_series`: labelled example series for a
  concept and a threshold;
* :func:`make_order_classifier`, :func:`recognition_accuracy`: the three classifiers and
  the cross-validated order recognition;
* :func:`insert_object`: object insertion by the recognisers' maximum probability.

A *series* is a 1-D int array of object indices (its order is the series). An *order* of
a context is an int array ``positions`` over all objects: the position of each object's
cluster on the path (0 = first), ``-1`` for an object the context has no data for.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from typing import Any

import numpy as np
from scipy.stats import spearmanr
from sklearn.base import ClassifierMixin, clone
from sklearn.model_selection import StratifiedKFold
from sklearn.neighbors import KNeighborsClassifier
from sklearn.pipeline import make_pipeline
from sklearn.preprocessing import MinMaxScaler
from sklearn.svm import SVC
from sklearn.tree import DecisionTreeClassifier

from sensorimotor.errors import InvalidOptionError, SensorimotorError
from sensorimotor.features.distances import squared_distances
from sensorimotor.models.structural_form import ChainFormOrder, SpectralSeriation

#: Order discovery methods of :func:`discover_order`.
DISCOVERY_METHODS = ("structural", "spectral")
#: Classifiers of :func:`make_order_classifier`.
ORDER_CLASSIFIERS = ("knn", "svm", "tree")


# -- similarity -------------------------------------------------------------------------------
def knn_count_similarity(
    X: np.ndarray, objects: Sequence[Any], object_names: Sequence[Any], *, k: int = 25
) -> np.ndarray:
    """The kNN-count similarity of one context.

    For every trial of object i, each of its ``k`` nearest trials (Euclidean) among the
    *other* objects' trials adds 1 to ``R[i, object of that trial]``.

    Parameters
    ----------
    X : ndarray of shape (n_trials, n_features)
        One feature vector per trial.
    objects : sequence of length n_trials
        The object of every trial.
    object_names : sequence of length n_objects
        The objects, in the order of R's rows and columns; objects without trials get zero
        rows and columns.
    k : int
        Neighbours per trial (the paper's 25); fewer when fewer other trials exist.

    Returns
    -------
    ndarray of shape (n_objects, n_objects)
        Counts; asymmetric in general, zero diagonal, row i sums to ``k`` times object i's
        trials.
    """
    X = np.asarray(X, dtype=np.float64)
    if X.ndim != 2 or X.shape[0] != len(objects):
        raise SensorimotorError(f"knn_count_similarity: X has shape {X.shape} for {len(objects)} trial objects")
    if int(k) < 1:
        raise SensorimotorError(f"knn_count_similarity: k={k}, expected an integer >= 1")
    code = {o: i for i, o in enumerate(object_names)}
    try:
        owner = np.array([code[o] for o in objects], dtype=np.int64)
    except KeyError as exc:
        raise SensorimotorError(f"knn_count_similarity: trial object {exc.args[0]!r} is not in object_names") from None
    D = squared_distances(X)
    D[owner[:, None] == owner[None, :]] = np.inf  # only other objects' trials count
    n_obj = len(object_names)
    R = np.zeros((n_obj, n_obj))
    allowed = np.isfinite(D).sum(axis=1)
    kk = min(int(k), int(allowed.max()) if allowed.size else 0)
    if kk == 0:
        return R
    nearest = np.argsort(D, axis=1, kind="stable")[:, :kk]
    valid = np.take_along_axis(np.isfinite(D), nearest, axis=1)
    rows = np.repeat(owner, kk)[valid.ravel()]
    cols = owner[nearest.ravel()][valid.ravel()]
    np.add.at(R, (rows, cols), 1.0)
    return R


# -- discovery -------------------------------------------------------------------------------
def discover_order(
    similarity: np.ndarray,
    *,
    method: str = "structural",
    present: np.ndarray | None = None,
    params: Mapping[str, Any] | None = None,
    random_state: int = 0,
) -> tuple[np.ndarray, Any]:
    """An order of the objects from their similarity matrix.

    Parameters
    ----------
    similarity : ndarray of shape (n_objects, n_objects)
    method : {"structural", "spectral"}
        Kemp-Tenenbaum chain form (:class:`ChainFormOrder`) or spectral seriation.
    present : ndarray of bool, shape (n_objects,), optional
        Objects with data; the others get position -1 (default: all).
    params : mapping, optional
        Keyword arguments of the estimator.
    random_state : int
        Seed of the chain-form search.

    Returns
    -------
    positions : ndarray of int, shape (n_objects,)
        Cluster position of every object on the path, -1 where absent.
    estimator : the fitted estimator
    """
    R = np.asarray(similarity, dtype=np.float64)
    keep = np.ones(R.shape[0], dtype=bool) if present is None else np.asarray(present, dtype=bool)
    if method == "structural":
        est: Any = ChainFormOrder(**dict(params or {}), random_state=int(random_state))
    elif method == "spectral":
        est = SpectralSeriation(**dict(params or {}))
    else:
        raise InvalidOptionError("method", method, DISCOVERY_METHODS)
    idx = np.flatnonzero(keep)
    positions = np.full(R.shape[0], -1, dtype=np.int64)
    if idx.size:
        est.fit(R[np.ix_(idx, idx)])
        positions[idx] = est.labels_
    return positions, est


# -- grounding --------------------------------------------------------------------------------
def _dense_ranks(values: np.ndarray, valid: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Dense rank of each valid entry along the last axis, and the number of distinct values.

    ``rank_i = sum_j [v_j < v_i] / multiplicity_j`` over valid j: exact small integers.
    """
    v = values.astype(np.float64)
    eq = (v[..., :, None] == v[..., None, :]) & valid[..., :, None] & valid[..., None, :]
    mult = eq.sum(axis=-1)
    inv = np.where(valid, 1.0 / np.maximum(mult, 1), 0.0)
    less = (v[..., None, :] < v[..., :, None]) & valid[..., None, :]
    rank = np.einsum("...ij,...j->...i", less.astype(np.float64), inv)
    return np.rint(rank), np.rint(inv.sum(axis=-1))


def series_distances(series: np.ndarray, positions: np.ndarray) -> np.ndarray:
    """The grounding features: each series' distance to every context's order.

    ``d(S_n, S_n^c) = sum_ij | h_Sn(i, j) / len(S_n) - h_Snc(i, j) / len(S_n^c) |`` where
    ``S_n^c`` arranges the series' objects by context c's order, ``h`` is the signed
    difference of positions (0 within a cluster) and ``len`` the number of distinct
    positions. An object absent from a context is tied with every other object there
    (``h = 0``), i.e. that context says nothing about its place.

    Parameters
    ----------
    series : ndarray of int, shape (n_series, length)
        Object indices, in series order (all series of one length).
    positions : ndarray of int, shape (n_contexts, n_objects)
        Every context's order (-1: absent).

    Returns
    -------
    ndarray of shape (n_series, n_contexts)
    """
    ser = np.asarray(series, dtype=np.int64)
    pos = np.asarray(positions, dtype=np.int64)
    if ser.ndim != 2 or pos.ndim != 2:
        raise SensorimotorError(f"series_distances: expected 2-D series and positions, got {ser.shape}, {pos.shape}")
    L = ser.shape[1]
    h_own = (np.arange(L)[:, None] - np.arange(L)[None, :]) / float(L)  # the series is a total order
    p = pos[:, ser]  # (C, n, L)
    valid = p >= 0
    rank, length = _dense_ranks(p, valid)
    h = (rank[..., :, None] - rank[..., None, :]) / np.maximum(length, 1.0)[..., None, None]
    h = np.where(valid[..., :, None] & valid[..., None, :], h, 0.0)
    return np.abs(h_own[None, None] - h).sum(axis=(-1, -2)).T


def spearman_by_context(positions: np.ndarray, values: np.ndarray) -> np.ndarray:
    """Spearman's rho between every context's positions and a property.

    Parameters
    ----------
    positions : ndarray of int, shape (n_contexts, n_objects)
    values : ndarray of shape (n_objects,)
        The property (NaN: unknown).

    Returns
    -------
    ndarray of shape (n_contexts,)
        Signed rho over the objects present in the context with a known value (ties in
        position are ties); NaN when undefined (a single cluster).
    """
    vals = np.asarray(values, dtype=np.float64)
    out = np.full(positions.shape[0], np.nan)
    for c, p in enumerate(np.asarray(positions)):
        ok = (p >= 0) & np.isfinite(vals)
        if ok.sum() >= 3 and np.unique(p[ok]).size > 1 and np.unique(vals[ok]).size > 1:
            out[c] = float(spearmanr(p[ok], vals[ok])[0])
    return out


# -- example series ------------------------------------------------------------------------
def _chain_counts(values: np.ndarray, length: int, threshold: float) -> np.ndarray:
    """counts[r, i]: increasing chains of r + 1 objects starting at object i (steps > threshold)."""
    v = np.asarray(values, dtype=np.float64)
    ok = np.isfinite(v)
    step = (v[None, :] - v[:, None] > threshold) & ok[:, None] & ok[None, :]
    counts = np.zeros((length, v.size))
    counts[0] = ok.astype(np.float64)
    for r in range(1, length):
        counts[r] = step.astype(np.float64) @ counts[r - 1]
    return counts


def count_increasing_series(values: np.ndarray, length: int, threshold: float) -> float:
    """How many series of ``length`` objects increase by more than ``threshold`` at every step."""
    if length < 1:
        return 0.0
    return float(_chain_counts(values, length, threshold)[length - 1].sum())


def _sample_positive(values: np.ndarray, length: int, threshold: float, rng: np.random.Generator) -> np.ndarray:
    """One increasing series, uniform over all of them (sampled along the chain counts)."""
    v = np.asarray(values, dtype=np.float64)
    counts = _chain_counts(v, length, threshold)
    first = counts[length - 1]
    out = np.empty(length, dtype=np.int64)
    out[0] = rng.choice(v.size, p=first / first.sum())
    for r in range(1, length):
        nxt = counts[length - 1 - r] * ((v - v[out[r - 1]]) > threshold) * np.isfinite(v)
        out[r] = rng.choice(v.size, p=nxt / nxt.sum())
    return out


def is_negative_series(values: np.ndarray) -> bool:
    """A negative example: the property goes both up and down along the series."""
    d = np.diff(np.asarray(values, dtype=np.float64))
    return bool((d > 0).any() and (d < 0).any())


def sample_series(
    values: np.ndarray,
    *,
    n_positive: int,
    n_negative: int,
    length: int,
    threshold: float,
    rng: np.random.Generator,
    exclude: set[tuple[int, ...]] | None = None,
    max_tries: int = 100,
) -> tuple[np.ndarray, np.ndarray, bool]:
    """Labelled example series for one concept.

    A positive series increases by more than ``threshold`` from each object to the next
    (uniform over all such series); a negative one changes direction (uniform over random
    arrangements of distinct objects). Within the call, and against ``exclude``, series are
    distinct while enough exist.

    Parameters
    ----------
    values : ndarray of shape (n_objects,)
        The concept's property (NaN: unknown, never used).
    n_positive, n_negative, length : int
    threshold : float
        In the property's unit.
    rng : numpy.random.Generator
    exclude : set of tuple of int, optional
        Series not to draw (e.g. the training series of an insertion test).
    max_tries : int
        Draws per series before a duplicate is accepted.

    Returns
    -------
    series : ndarray of int, shape (n_positive + n_negative, length)
        Positives first.
    labels : ndarray of int, shape (n_positive + n_negative,)
        1 positive, 0 negative.
    distinct : bool
        False when duplicates had to be accepted (too few positive series exist).
    """
    v = np.asarray(values, dtype=np.float64)
    known = np.flatnonzero(np.isfinite(v))
    if n_positive and count_increasing_series(v, length, threshold) < 1:
        raise SensorimotorError(
            f"no series of {length} objects increases by more than {threshold} at every step; lower the threshold"
        )
    if n_negative and (known.size < length or np.unique(v[known]).size < 2 or length < 3):
        raise SensorimotorError(f"cannot draw negative series of length {length} from {known.size} objects")
    seen = set(exclude or ())
    distinct = True
    rows: list[np.ndarray] = []

    def draw(make: Any) -> None:
        nonlocal distinct
        for _ in range(max_tries):
            s = make()
            if tuple(s.tolist()) not in seen:
                break
        else:
            distinct = False
        seen.add(tuple(s.tolist()))
        rows.append(s)

    def negative() -> np.ndarray:
        while True:
            s = rng.choice(known, size=length, replace=False)
            if is_negative_series(v[s]):
                return s.astype(np.int64)

    for _ in range(n_positive):
        draw(lambda: _sample_positive(v, length, threshold, rng))
    for _ in range(n_negative):
        draw(negative)
    series = np.stack(rows) if rows else np.empty((0, length), dtype=np.int64)
    labels = np.r_[np.ones(n_positive, dtype=np.int64), np.zeros(n_negative, dtype=np.int64)]
    return series, labels, distinct


# -- recognition -----------------------------------------------------------------------------
def make_order_classifier(name: str, *, knn_k: int = 1, random_state: int = 0) -> ClassifierMixin:
    """One of the paper's classifiers (WEKA's defaults where the paper names WEKA).

    ``knn``: IBk, k nearest neighbours on min-max scaled features; ``svm``: SMO with a
    quadratic polynomial kernel ``(x.y)^2`` on min-max scaled features, C = 1; ``tree``: an
    entropy decision tree with at least 2 series per leaf (C4.5 / J48 in the paper).
    """
    if name == "knn":
        return make_pipeline(MinMaxScaler(), KNeighborsClassifier(n_neighbors=int(knn_k)))
    if name == "svm":
        return make_pipeline(MinMaxScaler(), SVC(kernel="poly", degree=2, gamma=1.0, coef0=0.0, C=1.0))
    if name == "tree":
        return DecisionTreeClassifier(criterion="entropy", min_samples_leaf=2, random_state=int(random_state))
    raise InvalidOptionError("classifier", name, ORDER_CLASSIFIERS)


def recognition_accuracy(
    X: np.ndarray,
    y: np.ndarray,
    classifiers: Mapping[str, ClassifierMixin],
    *,
    n_folds: int = 5,
    random_state: int = 0,
) -> dict[str, float]:
    """Stratified k-fold accuracy of each classifier on the series features ``X``.

    Parameters
    ----------
    X : ndarray of shape (n_series, n_contexts)
    y : ndarray of int, shape (n_series,)
    classifiers : mapping of name to unfitted classifier
    n_folds : int
    random_state : int
        Seed of the fold assignment.

    Returns
    -------
    dict
        Name -> share of series classified correctly over all folds.
    """
    folds = StratifiedKFold(n_splits=int(n_folds), shuffle=True, random_state=int(random_state))
    hits = {name: 0 for name in classifiers}
    for train, test in folds.split(X, y):
        for name, clf in classifiers.items():
            model = clone(clf).fit(X[train], y[train])
            hits[name] += int((model.predict(X[test]) == y[test]).sum())
    return {name: h / len(y) for name, h in hits.items()}


# -- insertion -------------------------------------------------------------------------------
def insertion_candidates(series: np.ndarray, obj: int) -> np.ndarray:
    """Every series made by inserting ``obj`` into ``series`` (slot 0 = first).

    Returns
    -------
    ndarray of int, shape (len(series) + 1, len(series) + 1)
    """
    s = np.asarray(series, dtype=np.int64)
    return np.stack([np.insert(s, p, obj) for p in range(s.size + 1)])


def insert_objects(
    series: np.ndarray,
    objects: np.ndarray,
    positions: np.ndarray,
    models: Sequence[ClassifierMixin],
    rng: np.random.Generator,
) -> tuple[np.ndarray, np.ndarray]:
    """Where to insert each object: the slot whose series some recogniser finds most likely ordered.

    ``S* = argmax_{S'} max_l P_l(+1 | x')`` over the recognisers ``models`` (fitted, with
    ``predict_proba``; class 1 = ordered); exact ties between slots are broken at random.

    Parameters
    ----------
    series : ndarray of int, shape (n_tasks, length)
        The series to insert into.
    objects : ndarray of int, shape (n_tasks,)
        The object to insert into each.
    positions : ndarray of int, shape (n_contexts, n_objects)
    models : sequence of fitted classifiers
    rng : numpy.random.Generator
        Breaks ties.

    Returns
    -------
    slots : ndarray of int, shape (n_tasks,)
        Chosen slot (0 = before the first object).
    probabilities : ndarray of shape (n_tasks, len(models), length + 1)
        Each recogniser's P(ordered) for each slot.
    """
    ser = np.asarray(series, dtype=np.int64)
    objs = np.asarray(objects, dtype=np.int64)
    T, L = ser.shape
    cand = np.concatenate([insertion_candidates(ser[t], int(objs[t])) for t in range(T)]) if T else ser
    X = series_distances(cand, positions)
    probs = np.stack([_positive_proba(m, X).reshape(T, L + 1) for m in models], axis=1)
    best = probs.max(axis=1)
    slots = np.empty(T, dtype=np.int64)
    for t in range(T):
        top = np.flatnonzero(best[t] >= best[t].max() - 1e-12)
        slots[t] = int(rng.choice(top))
    return slots, probs


def insert_object(
    series: np.ndarray,
    obj: int,
    positions: np.ndarray,
    models: Sequence[ClassifierMixin],
    rng: np.random.Generator,
) -> tuple[int, np.ndarray]:
    """:func:`insert_objects` for one series: the chosen slot and the (n_models, length + 1) probabilities."""
    slots, probs = insert_objects(np.asarray(series)[None, :], np.array([obj]), positions, models, rng)
    return int(slots[0]), probs[0]


def _positive_proba(model: ClassifierMixin, X: np.ndarray) -> np.ndarray:
    proba = model.predict_proba(X)
    classes = list(model.classes_)
    return proba[:, classes.index(1)] if 1 in classes else np.zeros(X.shape[0])


__all__ = [
    "DISCOVERY_METHODS",
    "ORDER_CLASSIFIERS",
    "count_increasing_series",
    "discover_order",
    "insert_object",
    "insert_objects",
    "insertion_candidates",
    "is_negative_series",
    "knn_count_similarity",
    "make_order_classifier",
    "recognition_accuracy",
    "sample_series",
    "series_distances",
    "spearman_by_context",
]
