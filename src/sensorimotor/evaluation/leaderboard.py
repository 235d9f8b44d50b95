"""The benchmark's result: every (method, dataset) cell, ranks, and the tests over datasets.

Frozen dataclasses that round-trip JSON (``OUT/results.json`` of ``sensorimotor benchmark``),
built from per-fold metrics by :func:`build_benchmark_result`, which only aggregates:
:func:`~sensorimotor.evaluation.compare.mean_ci` per cell, each dataset's ranks of the
methods that ran on it, and the Friedman/Nemenyi comparisons
(:func:`~sensorimotor.evaluation.compare.friedman_nemenyi`) on complete blocks:

1. every method that ran anywhere, on the datasets where all of them ran;
2. where some method could not run on some dataset: the methods that ran on every dataset,
   on all of them.

A comparison that cannot be made (fewer than 3 methods, or fewer than 2 datasets) is kept,
with its reason, never dropped.
"""

from __future__ import annotations

import dataclasses
import json
import math
import os
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from sensorimotor.errors import DataFormatError
from sensorimotor.evaluation.compare import FriedmanTest, MeanCI, float_or_nan, friedman_nemenyi, mean_ci, ranks
from sensorimotor.evaluation.results import write_json

__all__ = [
    "BenchmarkResult",
    "Cell",
    "Comparison",
    "DatasetEntry",
    "MethodEntry",
    "build_benchmark_result",
    "leaderboard_csv",
]

#: A cell's statuses: the method ran; it cannot run on the dataset; the dataset was not run.
CELL_STATUSES = ("ran", "inapplicable", "not run")


def _num(x: float) -> float | None:
    return float(x) if math.isfinite(x) else None


def _ci_json(ci: MeanCI | None) -> dict[str, Any] | None:
    return None if ci is None else ci.to_json()


def _ci(obj: Mapping[str, Any] | None) -> MeanCI | None:
    return None if obj is None else MeanCI.from_json(obj)


@dataclass(frozen=True)
class Cell:
    """One method on one dataset.

    Attributes
    ----------
    method, dataset : str
    status : {"ran", "inapplicable", "not run"}
    reason : str
        Why it did not run (empty when it ran).
    accuracy : MeanCI or None
        Mean accuracy over the folds with its 95% t interval.
    fold_accuracies : tuple of float
    ece, ece_calibrated : MeanCI or None
        Expected calibration error over the folds (of the calibrated probabilities, for a
        method that calibrates).
    seconds : float
        Wall time of all its units on the dataset (shared work included).
    seconds_per_fold : float
        Mean wall time of a fold unit.
    rank : float
        Its rank among the methods that ran on the dataset (1 = best accuracy; NaN if none).
    """

    method: str
    dataset: str
    status: str
    reason: str = ""
    accuracy: MeanCI | None = None
    fold_accuracies: tuple[float, ...] = ()
    ece: MeanCI | None = None
    ece_calibrated: MeanCI | None = None
    seconds: float = math.nan
    seconds_per_fold: float = math.nan
    rank: float = math.nan

    @property
    def ran(self) -> bool:
        return self.status == "ran"

    def to_json(self) -> dict[str, Any]:
        return {
            "method": self.method,
            "dataset": self.dataset,
            "status": self.status,
            "reason": self.reason,
            "accuracy": _ci_json(self.accuracy),
            "fold_accuracies": [_num(a) for a in self.fold_accuracies],
            "ece": _ci_json(self.ece),
            "ece_calibrated": _ci_json(self.ece_calibrated),
            "seconds": _num(self.seconds),
            "seconds_per_fold": _num(self.seconds_per_fold),
            "rank": _num(self.rank),
        }

    @classmethod
    def from_json(cls, obj: Mapping[str, Any]) -> Cell:
        return cls(
            method=str(obj["method"]),
            dataset=str(obj["dataset"]),
            status=str(obj["status"]),
            reason=str(obj["reason"]),
            accuracy=_ci(obj["accuracy"]),
            fold_accuracies=tuple(float_or_nan(a) for a in obj["fold_accuracies"]),
            ece=_ci(obj["ece"]),
            ece_calibrated=_ci(obj["ece_calibrated"]),
            seconds=float_or_nan(obj["seconds"]),
            seconds_per_fold=float_or_nan(obj["seconds_per_fold"]),
            rank=float_or_nan(obj["rank"]),
        )


@dataclass(frozen=True)
class DatasetEntry:
    """One dataset of the benchmark: where it came from, and whether it ran.

    Attributes
    ----------
    name : str
        Its name in the benchmark (the run directory ``OUT/<name>``).
    source : str
        Where it came from (a store path, an import of the shared data, a simulated preset).
    status : {"ran", "not run"}
    reason : str
        Why it did not run.
    path, fingerprint : str
        The stored dataset and its fingerprint (empty when there is none).
    n_classes, n_folds : int
    overrides : dict
        Options set for this dataset alone.
    """

    name: str
    source: str
    status: str
    reason: str = ""
    path: str = ""
    fingerprint: str = ""
    n_classes: int = 0
    n_folds: int = 0
    overrides: Mapping[str, Any] = field(default_factory=dict)

    @property
    def ran(self) -> bool:
        return self.status == "ran"

    def to_json(self) -> dict[str, Any]:
        return {
            "name": self.name,
            "source": self.source,
            "status": self.status,
            "reason": self.reason,
            "path": self.path,
            "fingerprint": self.fingerprint,
            "n_classes": self.n_classes,
            "n_folds": self.n_folds,
            "overrides": dict(self.overrides),
        }

    @classmethod
    def from_json(cls, obj: Mapping[str, Any]) -> DatasetEntry:
        return cls(**{**obj, "overrides": dict(obj["overrides"])})


@dataclass(frozen=True)
class MethodEntry:
    """One method's row of the leaderboard.

    Attributes
    ----------
    name, summary : str
    mean_rank : float
        Its mean rank over the datasets it ran on (ranks among the methods that ran there).
    datasets : int
        Datasets it ran on.
    seconds : float
        Its wall time over all of them.
    """

    name: str
    summary: str
    mean_rank: float = math.nan
    datasets: int = 0
    seconds: float = 0.0

    def to_json(self) -> dict[str, Any]:
        return {
            "name": self.name,
            "summary": self.summary,
            "mean_rank": _num(self.mean_rank),
            "datasets": self.datasets,
            "seconds": _num(self.seconds),
        }

    @classmethod
    def from_json(cls, obj: Mapping[str, Any]) -> MethodEntry:
        return cls(
            str(obj["name"]),
            str(obj["summary"]),
            float_or_nan(obj["mean_rank"]),
            int(obj["datasets"]),
            float_or_nan(obj["seconds"]),
        )


@dataclass(frozen=True)
class Comparison:
    """One Friedman/Nemenyi comparison over a complete block of methods x datasets."""

    title: str
    test: FriedmanTest

    def to_json(self) -> dict[str, Any]:
        return {"title": self.title, "test": self.test.to_json()}

    @classmethod
    def from_json(cls, obj: Mapping[str, Any]) -> Comparison:
        return cls(str(obj["title"]), FriedmanTest.from_json(obj["test"]))


@dataclass(frozen=True)
class BenchmarkResult:
    """Everything ``OUT/results.json`` of ``sensorimotor benchmark`` holds.

    Attributes
    ----------
    version : str
        sensorimotor's version.
    config : dict
        The benchmark's settings: target, methods, quick, seed, the options set.
    datasets : tuple of DatasetEntry
    methods : tuple of MethodEntry
        In the order they were asked for.
    cells : tuple of Cell
        Every (method, dataset) pair, methods within datasets in that order.
    comparisons : tuple of Comparison
    timing : dict
        ``started``, ``finished`` (ISO), ``wall_seconds``, ``data_seconds`` (preparing the data).
    """

    version: str
    config: Mapping[str, Any]
    datasets: tuple[DatasetEntry, ...]
    methods: tuple[MethodEntry, ...]
    cells: tuple[Cell, ...]
    comparisons: tuple[Comparison, ...]
    timing: Mapping[str, Any] = field(default_factory=dict)

    def cell(self, method: str, dataset: str) -> Cell:
        return next(c for c in self.cells if c.method == method and c.dataset == dataset)

    def to_json(self) -> dict[str, Any]:
        return {
            "version": self.version,
            "config": json.loads(json.dumps(self.config)),
            "datasets": [d.to_json() for d in self.datasets],
            "methods": [m.to_json() for m in self.methods],
            "cells": [c.to_json() for c in self.cells],
            "comparisons": [c.to_json() for c in self.comparisons],
            "timing": json.loads(json.dumps(self.timing)),
        }

    @classmethod
    def from_json(cls, obj: Mapping[str, Any]) -> BenchmarkResult:
        return cls(
            version=str(obj["version"]),
            config=dict(obj["config"]),
            datasets=tuple(DatasetEntry.from_json(d) for d in obj["datasets"]),
            methods=tuple(MethodEntry.from_json(m) for m in obj["methods"]),
            cells=tuple(Cell.from_json(c) for c in obj["cells"]),
            comparisons=tuple(Comparison.from_json(c) for c in obj["comparisons"]),
            timing=dict(obj["timing"]),
        )

    def save(self, path: str | os.PathLike[str]) -> Path:
        """Write as JSON atomically (temporary file, then rename)."""
        return write_json(path, self.to_json())

    @classmethod
    def load(cls, path: str | os.PathLike[str]) -> BenchmarkResult:
        path = Path(path)
        try:
            return cls.from_json(json.loads(path.read_text(encoding="utf-8")))
        except (OSError, json.JSONDecodeError, KeyError, TypeError) as exc:
            raise DataFormatError(path, None, f"expected a results.json of sensorimotor benchmark ({exc})") from None


# -- building it ------------------------------------------------------------------------------
def _spread_ci(spread: Mapping[str, Any] | None) -> MeanCI | None:
    """The t interval of a stored spread (``{mean, std, values}``), or None."""
    if not spread:
        return None
    values = [float_or_nan(v) for v in spread.get("values", [])]
    return mean_ci(values) if values else None


def method_cell(method: str, dataset: str, metrics: Mapping[str, Any] | None) -> Cell:
    """A cell from a method's metrics of a ``benchmark`` run (None: the dataset did not run)."""
    if metrics is None:
        return Cell(method, dataset, "not run", "the dataset was not run")
    if metrics.get("status") != "ran":
        return Cell(method, dataset, "inapplicable", str(metrics.get("reason", "")))
    acc = metrics["accuracy"]
    per_fold = metrics.get("seconds_per_fold") or {}
    return Cell(
        method,
        dataset,
        "ran",
        accuracy=_spread_ci(acc),
        fold_accuracies=tuple(float_or_nan(v) for v in acc["values"]),
        ece=_spread_ci(metrics.get("ece")),
        ece_calibrated=_spread_ci(metrics.get("ece_calibrated")),
        seconds=float_or_nan(metrics.get("seconds")),
        seconds_per_fold=float_or_nan(per_fold.get("mean")),
    )


def _matrix(cells: Sequence[Cell], methods: Sequence[str], datasets: Sequence[str]) -> np.ndarray:
    """Mean accuracies, (n_datasets, n_methods), NaN where a method did not run."""
    at = {(c.method, c.dataset): c for c in cells}
    out = np.full((len(datasets), len(methods)), np.nan)
    for i, d in enumerate(datasets):
        for j, m in enumerate(methods):
            c = at.get((m, d))
            if c is not None and c.ran and c.accuracy is not None:
                out[i, j] = c.accuracy.mean
    return out


def _comparisons(scores: np.ndarray, methods: Sequence[str], datasets: Sequence[str], alpha: float) -> list[Comparison]:
    """The complete blocks to test (see the module docstring) and their tests."""
    ran = np.isfinite(scores)
    used = [j for j in range(len(methods)) if ran[:, j].any()]
    if not datasets or not used:
        reason = "no dataset was run" if not datasets else "no method ran on any dataset"
        return [Comparison("all methods", _empty_test(methods, datasets, alpha, reason))]
    out = []
    full_rows = [i for i in range(len(datasets)) if ran[i, used].all()]
    title = f"all {len(used)} methods that ran, on the {len(full_rows)} dataset(s) where every one of them ran"
    out.append(Comparison(title, _block_test(scores, used, full_rows, methods, datasets, alpha)))
    everywhere = [j for j in used if ran[:, j].all()]
    if everywhere != used:
        title = f"the {len(everywhere)} methods that ran on every dataset, on all {len(datasets)}"
        out.append(
            Comparison(title, _block_test(scores, everywhere, list(range(len(datasets))), methods, datasets, alpha))
        )
    return out


def _empty_test(methods: Sequence[str], datasets: Sequence[str], alpha: float, reason: str) -> FriedmanTest:
    nan = math.nan
    return FriedmanTest(tuple(methods), tuple(datasets), (nan,) * len(methods), nan, nan, nan, nan, nan, alpha, reason)


def _block_test(
    scores: np.ndarray,
    cols: Sequence[int],
    rows: Sequence[int],
    methods: Sequence[str],
    datasets: Sequence[str],
    alpha: float,
) -> FriedmanTest:
    block = scores[np.ix_(list(rows), list(cols))]
    names = [methods[j] for j in cols]
    blocks = [datasets[i] for i in rows]
    test = friedman_nemenyi(block, names, blocks, alpha=alpha)
    if len(blocks) < 2 and len(names) >= 3:
        missing = [d for d in datasets if d not in blocks]
        why = f"; on {', '.join(missing)} some of these methods did not run" if missing else ""
        return FriedmanTest(test.methods, test.datasets, test.mean_ranks, *(math.nan,) * 5, alpha, test.reason + why)
    return test


def build_benchmark_result(
    *,
    version: str,
    config: Mapping[str, Any],
    datasets: Sequence[DatasetEntry],
    methods: Sequence[tuple[str, str]],
    metrics: Mapping[str, Mapping[str, Mapping[str, Any]]],
    timing: Mapping[str, Any],
    alpha: float = 0.05,
) -> BenchmarkResult:
    """The benchmark's result from each dataset's per-method metrics (aggregation only).

    Parameters
    ----------
    version : str
    config : mapping
    datasets : sequence of DatasetEntry
        Every dataset, run or not.
    methods : sequence of (name, summary)
        In the order to show them.
    metrics : mapping
        Dataset name -> method name -> the method's metrics of the ``benchmark`` run
        (``metrics["methods"][name]`` of its results.json); datasets not run are absent.
    timing : mapping
    alpha : float
        Level of the tests.
    """
    names = [m for m, _ in methods]
    run_names = [d.name for d in datasets if d.ran]
    cells = [
        method_cell(m, d.name, metrics[d.name].get(m) if d.ran and d.name in metrics else None)
        for d in datasets
        for m in names
    ]
    scores = _matrix(cells, names, run_names)
    rank = ranks(scores)
    rank_of = {(names[j], run_names[i]): rank[i, j] for i in range(len(run_names)) for j in range(len(names))}
    cells = [
        dataclasses.replace(c, rank=float(rank_of.get((c.method, c.dataset), math.nan))) if c.ran else c for c in cells
    ]
    entries = []
    for j, (name, summary) in enumerate(methods):
        mine = [c for c in cells if c.method == name and c.ran]
        col = rank[:, j] if len(run_names) else np.array([])
        col = col[np.isfinite(col)]
        entries.append(
            MethodEntry(
                name,
                summary,
                float(col.mean()) if col.size else math.nan,
                len(mine),
                float(sum(c.seconds for c in mine if math.isfinite(c.seconds))),
            )
        )
    return BenchmarkResult(
        version=version,
        config=dict(config),
        datasets=tuple(datasets),
        methods=tuple(entries),
        cells=tuple(cells),
        comparisons=tuple(_comparisons(scores, names, run_names, alpha)),
        timing=dict(timing),
    )


#: Columns of ``leaderboard.csv``: one row per (method, dataset).
LEADERBOARD_COLUMNS = (
    "method",
    "dataset",
    "status",
    "accuracy",
    "ci_low",
    "ci_high",
    "ci_half_width",
    "n_folds",
    "ece",
    "ece_calibrated",
    "seconds",
    "seconds_per_fold",
    "rank",
    "mean_rank",
    "reason",
)


def _csv_number(x: float | None) -> str:
    return "" if x is None or not math.isfinite(x) else f"{x:.6g}"


def leaderboard_csv(result: BenchmarkResult) -> str:
    """``leaderboard.csv``: one row per (method, dataset), with the method's mean rank; empty cells where unknown."""
    from sensorimotor.data.export import csv_text

    mean_rank = {m.name: m.mean_rank for m in result.methods}
    rows: list[list[Any]] = [list(LEADERBOARD_COLUMNS)]
    for c in sorted(result.cells, key=lambda c: ([m.name for m in result.methods].index(c.method), c.dataset)):
        acc = c.accuracy
        rows.append(
            [
                c.method,
                c.dataset,
                c.status,
                _csv_number(acc.mean if acc else None),
                _csv_number(acc.low if acc else None),
                _csv_number(acc.high if acc else None),
                _csv_number(acc.half_width if acc else None),
                acc.n if acc else "",
                _csv_number(c.ece.mean if c.ece else None),
                _csv_number(c.ece_calibrated.mean if c.ece_calibrated else None),
                _csv_number(c.seconds),
                _csv_number(c.seconds_per_fold),
                _csv_number(c.rank),
                _csv_number(mean_rank[c.method]),
                c.reason,
            ]
        )
    return csv_text(rows)
