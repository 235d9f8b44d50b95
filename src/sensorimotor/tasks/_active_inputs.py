"""What active exploration is fed from a dataset: training outputs, a query's classes, costs.

Part of :mod:`sensorimotor.tasks.active` (which re-exports every public name): the contexts'
out-of-fold outputs turned into each behaviour's log-likelihoods, the classes a query asks
for (with the splitter its evaluation uses), and each behaviour's cost.
"""

from __future__ import annotations

import math
import os
from collections.abc import Iterable, Mapping, Sequence
from pathlib import Path

import numpy as np

from sensorimotor.data.dataset import ContextData, Dataset, InteractionRecord
from sensorimotor.data.importers._text import iter_csv_rows, parse_float
from sensorimotor.data.records import Quantity
from sensorimotor.errors import DataFormatError, InvalidOptionError, SensorimotorError
from sensorimotor.evaluation.splits import ObjectFoldSplitter, TrialFoldSplitter

#: Floor of a probability before its logarithm (a model's zero is not certainty).
PROBABILITY_FLOOR = 1e-6


# -- training data for the policies -------------------------------------------------------
def relabelled(data: ContextData, labels: Mapping[str, str]) -> ContextData:
    """The context with the query's class in place of each row's category (rows without one dropped)."""
    keep = np.array([o in labels for o in data.objects], dtype=bool)
    rows = np.flatnonzero(keep)
    return ContextData(
        data.behavior,
        data.modality,
        data.ids[rows],
        data.objects[rows],
        np.array([labels[o] for o in data.objects[rows]], dtype=object),
        data.trials[rows],
        X=None if data.X is None else data.X[rows],
    )


def filled(data: ContextData) -> ContextData:
    """The context with each missing feature (NaN) set to its column's mean over the rows that have it."""
    if data.X is None or np.isfinite(data.X).all():
        return data
    X = np.where(np.isfinite(data.X), data.X, np.nan)
    with np.errstate(all="ignore"):
        fill = np.nan_to_num(np.nanmean(X, axis=0), nan=0.0)
    X = np.where(np.isnan(X), fill[None, :], X)
    return ContextData(data.behavior, data.modality, data.ids, data.objects, data.categories, data.trials, X=X)


def weighted_loglik(proba: np.ndarray, reliability: float) -> np.ndarray:
    """A context's contribution to the belief: its log-probabilities (floored) times its reliability (NaN: 1)."""
    w = float(reliability) if np.isfinite(reliability) else 1.0
    return w * np.log(np.clip(proba, PROBABILITY_FLOOR, 1.0))


#: One context's outputs: (behaviour, reliability, objects, trials, probabilities of shape (n, n_classes)).
ContextOutputs = tuple[str, float, Sequence[str] | np.ndarray, Sequence[int] | np.ndarray, np.ndarray]


def behavior_logliks(
    parts: Iterable[ContextOutputs], behaviors: Sequence[str]
) -> dict[str, dict[tuple[str, int], np.ndarray]]:
    """Per behaviour, each item's weighted log-probabilities summed over the behaviour's modalities.

    Rows whose probabilities are not finite (an inner fold that could not be fitted) are skipped.
    """
    out: dict[str, dict[tuple[str, int], np.ndarray]] = {b: {} for b in behaviors}
    for b, reliability, objects, trials, proba in parts:
        for obj, trial, p in zip(objects, trials, proba, strict=True):
            if not np.isfinite(p).all():
                continue
            key = (str(obj), int(trial))
            out[b][key] = out[b].get(key, 0.0) + weighted_loglik(p, reliability)
    return out


def common_items(per_behavior: Mapping[str, Mapping[tuple[str, int], np.ndarray]]) -> list[tuple[str, int]]:
    """The items every behaviour saw, in a fixed (object, trial) order."""
    sets = [set(v) for v in per_behavior.values()]
    return sorted(set.intersection(*sets)) if sets else []


def stacked(values: Mapping[tuple[str, int], np.ndarray], items: Sequence[tuple[str, int]]) -> np.ndarray:
    """``values`` of ``items``, shape (n_items, n_classes)."""
    return np.stack([values[i] for i in items])


def log_class_prior(codes: np.ndarray, n_classes: int) -> np.ndarray:
    """Log of the training classes' frequencies, each count plus one."""
    frequency = np.bincount(codes, minlength=n_classes) + 1.0
    return np.log(frequency / frequency.sum())


# -- queries and costs ---------------------------------------------------------------------
#: Names of the classes of a numeric property bucketed into 2, 3, 4 or 5 (else ``q1``, ...).
BUCKET_NAMES = {
    2: ("low", "high"),
    3: ("low", "medium", "high"),
    4: ("low", "medium-low", "medium-high", "high"),
    5: ("lowest", "low", "medium", "high", "highest"),
}


def _bucketed(values: Mapping[str, float], n: int, name: str) -> dict[str, str]:
    """Each object's quantile bucket of ``values`` (ties share a bucket; edges from all objects)."""
    names = BUCKET_NAMES.get(n) or tuple(f"q{i + 1}" for i in range(n))
    v = np.array(list(values.values()), dtype=np.float64)
    edges = np.quantile(v, np.linspace(0, 1, n + 1)[1:-1])
    codes = np.searchsorted(edges, v, side="right")
    return {o: f"{name}:{names[int(c)]}" for o, c in zip(values, codes, strict=True)}


def query_labels(dataset: Dataset, query: str, *, buckets: int = 3) -> dict[str, str]:
    """The answer to ``query`` for every object of the dataset.

    Parameters
    ----------
    dataset : Dataset
    query : str
        ``"object"``, ``"category"``, ``"property:NAME"`` (a string property's value, or a
        numeric property bucketed by quantiles into ``buckets`` classes: ``weight:low`` ...)
        or ``"word:WORD"`` (whether the object's word labels hold WORD: ``yes`` / ``no``).
    buckets : int
        Classes of a numeric property.

    Returns
    -------
    dict of str to str
        Object name -> class; objects without the property are left out.
    """
    objects = dataset.objects
    if query == "object":
        return {o: o for o in objects}
    if query == "category":
        return {o: info.category for o, info in objects.items()}
    kind, _, name = query.partition(":")
    if kind == "word" and name:
        return {
            o: "yes" if any(isinstance(v, tuple) and name in v for v in info.properties.values()) else "no"
            for o, info in objects.items()
        }
    if kind != "property" or not name:
        raise InvalidOptionError("query", query, ("object", "category", "property:NAME", "word:WORD"))
    values = {o: info.properties[name] for o, info in objects.items() if name in info.properties}
    if not values:
        known = sorted({p for info in objects.values() for p in info.properties})
        raise SensorimotorError(f"no object has the property {name!r} (the objects' properties: {known or 'none'})")
    if all(isinstance(v, Quantity) for v in values.values()):
        return _bucketed({o: v.value for o, v in values.items()}, buckets, name)  # type: ignore[union-attr]
    return {o: " ".join(v) if isinstance(v, tuple) else str(v) for o, v in values.items()}


def query_splitter(
    labels: Mapping[str, str], query: str, *, n_folds: int = 5
) -> TrialFoldSplitter | ObjectFoldSplitter:
    """The folds of a query: a fold per trial for the object, else object folds within each answer.

    A property's answer may hold dozens of objects: a fold per object would be as many folds,
    so at most ``n_folds``.
    """
    if query == "object":
        return TrialFoldSplitter()
    answers = list(labels.values())
    largest = max(answers.count(c) for c in set(answers))
    return ObjectFoldSplitter(n_splits=min(n_folds, largest))


def recorded_costs(records: Iterable[InteractionRecord], behaviors: Sequence[str]) -> dict[str, float] | None:
    """Each behaviour's mean recorded duration (``end - start``, s); None if any is unrecorded."""
    total = dict.fromkeys(behaviors, 0.0)
    count = dict.fromkeys(behaviors, 0)
    for r in records:
        if r.behavior not in total:
            continue
        if r.start is None or r.end is None or not r.end > r.start:
            return None
        total[r.behavior] += r.end - r.start
        count[r.behavior] += 1
    if any(count[b] == 0 for b in behaviors):
        return None
    return {b: total[b] / count[b] for b in behaviors}


def behavior_costs(
    records: Iterable[InteractionRecord], behaviors: Sequence[str], csv: str | os.PathLike[str] | None = None
) -> tuple[dict[str, float], str]:
    """Each behaviour's cost and where it comes from: ``csv``, else the records' mean durations, else 1 each."""
    if csv:
        return read_costs_csv(csv, behaviors), "costs CSV"
    recorded = recorded_costs(records, behaviors)
    if recorded is None:
        return dict.fromkeys(behaviors, 1.0), "one per behaviour (no recorded durations)"
    return recorded, DURATION_COSTS


#: :func:`behavior_costs`' source when the costs are durations (in seconds).
DURATION_COSTS = "mean recorded duration in the training items (s)"


def cost_unit(cost_source: str) -> str:
    """``"s"`` where :func:`behavior_costs` took durations, else ``"cost"`` (a CSV's or unit costs)."""
    return "s" if cost_source == DURATION_COSTS else "cost"


def read_costs_csv(path: str | os.PathLike[str], behaviors: Sequence[str]) -> dict[str, float]:
    """A costs CSV: header ``behavior,cost``, a positive cost for every behaviour used."""
    f = Path(path)
    rows = iter_csv_rows(f)
    first = next(rows, None)
    if first is None or [c.strip() for c in first[1]][:2] != ["behavior", "cost"]:
        raise DataFormatError(f, "line 1", "expected the header behavior,cost")
    costs: dict[str, float] = {}
    for line, cells in rows:
        if len(cells) < 2:
            raise DataFormatError(f, f"line {line}", "expected a behaviour and its cost")
        b = cells[0].strip()
        cost = parse_float(cells[1], f, line, "cost")
        if not (math.isfinite(cost) and cost > 0):
            raise DataFormatError(f, f"line {line}, column 'cost'", f"expected a positive number, got {cells[1]!r}")
        costs[b] = cost
    missing = [b for b in behaviors if b not in costs]
    if missing:
        raise DataFormatError(f, None, f"expected a cost for every behaviour used; missing {missing}")
    return {b: costs[b] for b in behaviors}

