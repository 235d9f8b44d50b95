"""Cross-validation splitters in scikit-learn's style, for the papers' protocols.

Each splitter takes the usual ``split(X, y, groups)`` arguments; the labels it needs are
passed by keyword (``trials=``, ``objects=``, ``categories=``) or, for convenience, all at
once from a :class:`~sensorimotor.data.dataset.ContextData` with :meth:`split_context`.
Every random choice takes ``random_state``; without shuffling the folds are the papers'
deterministic ones.
"""

from __future__ import annotations

from collections.abc import Iterator, Sequence
from dataclasses import dataclass

import numpy as np
from sklearn.utils import check_random_state

from sensorimotor.data.dataset import ContextData
from sensorimotor.errors import SensorimotorError

Split = tuple[np.ndarray, np.ndarray]


def _labels(values: Sequence[object] | np.ndarray | None, name: str, n: int | None) -> np.ndarray:
    if values is None:
        raise SensorimotorError(f"this splitter needs {name}= labels")
    arr = np.asarray(values)
    if arr.ndim != 1:
        raise SensorimotorError(f"{name} must be 1-D, got shape {arr.shape}")
    if n is not None and arr.shape[0] != n:
        raise SensorimotorError(f"{name} has {arr.shape[0]} labels for {n} samples")
    return arr


def _n_samples(X: object) -> int | None:
    if X is None:
        return None
    return len(X)  # type: ignore[arg-type]


def _first_appearance(values: np.ndarray) -> list[object]:
    return list(dict.fromkeys(values.tolist()))


class _Splitter:
    """Shared plumbing: the sklearn CV-splitter duck type."""

    def get_n_splits(self, X: object = None, y: object = None, groups: object = None, **labels: object) -> int:
        raise NotImplementedError

    def split(self, X: object = None, y: object = None, groups: object = None, **labels: object) -> Iterator[Split]:
        raise NotImplementedError

    def __repr__(self) -> str:
        params = ", ".join(f"{k}={v!r}" for k, v in vars(self).items())
        return f"{type(self).__name__}({params})"


class TrialFoldSplitter(_Splitter):
    """Fold k tests on trial k of every object (sinapov2011's Table I protocol).

    Parameters
    ----------
    n_splits : int or None
        Number of folds. ``None``: one fold per distinct trial. With fewer folds than
        trials, the i-th trial (in sorted order, or shuffled) goes to fold ``i % n_splits``
        (sinapov2011 Fig. 12: 10 trials in 5 folds of 2).
    shuffle : bool
        Shuffle which trials share a fold.
    random_state : int, Generator or None
        Seed for the shuffle.
    """

    def __init__(self, n_splits: int | None = None, *, shuffle: bool = False, random_state: int | None = None) -> None:
        self.n_splits = n_splits
        self.shuffle = shuffle
        self.random_state = random_state

    def fold_labels(self, trials: np.ndarray) -> tuple[np.ndarray, int]:
        """Each row's fold, shape (n_rows,), and the number of folds, as :meth:`split` deals them.

        Fold ``k`` of :meth:`split` tests on the rows labelled ``k`` and trains on the others.
        """
        distinct, inverse = np.unique(trials, return_inverse=True)  # sorted, as sorted(set(trials))
        n = distinct.shape[0]
        position = np.arange(n)
        if self.shuffle:
            # Distinct trial perm[i] takes place i: the same draw as shuffling the sorted list.
            perm = check_random_state(self.random_state).permutation(n)
            position[perm] = np.arange(n)
        k = self.n_splits or n
        if k < 2 or k > n:
            raise SensorimotorError(f"n_splits={k} needs 2..{n} folds for {n} distinct trials")
        return (position % k)[inverse.reshape(-1)], k

    def get_n_splits(self, X: object = None, y: object = None, groups: object = None, **labels: object) -> int:
        if self.n_splits is not None:
            return self.n_splits
        trials = _labels(labels.get("trials", groups), "trials", None)  # type: ignore[arg-type]
        return len(set(trials.tolist()))

    def split(self, X: object = None, y: object = None, groups: object = None, **labels: object) -> Iterator[Split]:
        """Yield (train, test) index arrays; trials come from ``trials=`` or ``groups``."""
        trials = _labels(labels.get("trials", groups), "trials", _n_samples(X))  # type: ignore[arg-type]
        folds, n_folds = self.fold_labels(trials)
        for k in range(n_folds):
            yield np.flatnonzero(folds != k), np.flatnonzero(folds == k)

    def split_context(self, data: ContextData) -> Iterator[Split]:
        return self.split(data.ids, trials=data.trials)


class ObjectFoldSplitter(_Splitter):
    """Fold k tests on object k of every category (category recognition, tatiya2019).

    Objects of a category are taken in order of first appearance (a dataset's object
    order; for CY101, Tatiya's ids), or shuffled with ``random_state``.

    Parameters
    ----------
    n_splits : int or None
        Number of folds. ``None``: the largest number of objects in a category. With
        fewer folds, object i of a category goes to fold ``i % n_splits``.
    shuffle : bool
        Shuffle the objects within each category before assigning folds.
    random_state : int, Generator or None
        Seed for the shuffle.
    """

    def __init__(self, n_splits: int | None = None, *, shuffle: bool = False, random_state: int | None = None) -> None:
        self.n_splits = n_splits
        self.shuffle = shuffle
        self.random_state = random_state

    def _fold_of_object(self, objects: np.ndarray, categories: np.ndarray) -> dict[object, int]:
        category_of: dict[object, object] = {}
        by_cat: dict[object, list[object]] = {}
        for o, c in zip(objects.tolist(), categories.tolist(), strict=True):
            known = category_of.setdefault(o, c)
            if known != c:
                raise SensorimotorError(f"object {o!r} appears in categories {known!r} and {c!r}")
            members = by_cat.setdefault(c, [])
            if o not in members:
                members.append(o)
        rng = check_random_state(self.random_state) if self.shuffle else None
        k = self.n_splits or max(len(m) for m in by_cat.values())
        if k < 2:
            raise SensorimotorError(f"n_splits={k}: need at least 2 objects in some category")
        fold: dict[object, int] = {}
        for members in by_cat.values():
            order = [members[i] for i in rng.permutation(len(members))] if rng is not None else members
            for i, o in enumerate(order):
                fold[o] = i % k
        return fold

    def get_n_splits(self, X: object = None, y: object = None, groups: object = None, **labels: object) -> int:
        if self.n_splits is not None:
            return self.n_splits
        objects = _labels(labels.get("objects", groups), "objects", None)  # type: ignore[arg-type]
        categories = _labels(labels.get("categories", y), "categories", None)  # type: ignore[arg-type]
        return max(self._fold_of_object(objects, categories).values()) + 1

    def split(self, X: object = None, y: object = None, groups: object = None, **labels: object) -> Iterator[Split]:
        """Yield (train, test) indices; ``objects=`` (or ``groups``) and ``categories=`` (or ``y``)."""
        n = _n_samples(X)
        objects = _labels(labels.get("objects", groups), "objects", n)  # type: ignore[arg-type]
        categories = _labels(labels.get("categories", y), "categories", n)  # type: ignore[arg-type]
        folds, n_folds = self.fold_labels(objects, categories)
        for k in range(n_folds):
            yield np.flatnonzero(folds != k), np.flatnonzero(folds == k)

    def fold_labels(self, objects: np.ndarray, categories: np.ndarray) -> tuple[np.ndarray, int]:
        """Each row's fold, shape (n_rows,), and the number of folds, as :meth:`split` deals them.

        Fold ``k`` of :meth:`split` tests on the rows labelled ``k`` (none, when ``n_splits``
        exceeds every category's objects) and trains on the others.
        """
        fold = self._fold_of_object(objects, categories)
        distinct, inverse = np.unique(objects, return_inverse=True)
        lookup = np.array([fold[o] for o in distinct.tolist()], dtype=np.int64)
        return lookup[inverse.reshape(-1)], self.n_splits or max(fold.values()) + 1

    def split_context(self, data: ContextData) -> Iterator[Split]:
        return self.split(data.ids, objects=data.objects, categories=data.categories)


@dataclass(frozen=True)
class CategoryDraw:
    """One draw of a category split: categories seen by both sides, and held-out ones."""

    shared: tuple[str, ...]
    held_out: tuple[str, ...]


class CategorySplitter(_Splitter):
    """Shared vs held-out categories, drawn at random per repetition (tatiya2019).

    ``split`` yields (rows of shared categories, rows of held-out categories).

    Parameters
    ----------
    n_held_out : int
        Categories held out per draw (tatiya2019: 5 of 20).
    n_repeats : int
        Number of draws.
    random_state : int, Generator or None
        Seed of the draws.
    """

    def __init__(self, n_held_out: int = 5, *, n_repeats: int = 10, random_state: int | None = 0) -> None:
        self.n_held_out = n_held_out
        self.n_repeats = n_repeats
        self.random_state = random_state

    def draws(self, categories: Sequence[object] | np.ndarray) -> list[CategoryDraw]:
        """The category draws for these labels (distinct values in first-appearance order)."""
        distinct = _first_appearance(np.asarray(categories))
        if not 0 < self.n_held_out < len(distinct):
            raise SensorimotorError(f"n_held_out={self.n_held_out} must be between 1 and {len(distinct) - 1}")
        rng = check_random_state(self.random_state)
        out = []
        for _ in range(self.n_repeats):
            held = set(rng.choice(len(distinct), self.n_held_out, replace=False).tolist())
            out.append(
                CategoryDraw(
                    shared=tuple(str(c) for i, c in enumerate(distinct) if i not in held),
                    held_out=tuple(str(c) for i, c in enumerate(distinct) if i in held),
                )
            )
        return out

    def get_n_splits(self, X: object = None, y: object = None, groups: object = None, **labels: object) -> int:
        return self.n_repeats

    def split(self, X: object = None, y: object = None, groups: object = None, **labels: object) -> Iterator[Split]:
        """Yield (shared rows, held-out rows); categories from ``categories=`` or ``y``."""
        categories = _labels(labels.get("categories", y), "categories", _n_samples(X))  # type: ignore[arg-type]
        as_str = np.array([str(c) for c in categories.tolist()])
        for draw in self.draws(categories):
            held = np.isin(as_str, draw.held_out)
            yield np.flatnonzero(~held), np.flatnonzero(held)

    def split_context(self, data: ContextData) -> Iterator[Split]:
        return self.split(data.ids, categories=data.categories)
