"""The benchmark's result: cells, ranks, complete blocks for the tests, the JSON round trip, the CSV."""

from __future__ import annotations

import csv
import io
import math
from pathlib import Path

import pytest

from sensorimotor.evaluation.leaderboard import (
    LEADERBOARD_COLUMNS,
    BenchmarkResult,
    DatasetEntry,
    build_benchmark_result,
    leaderboard_csv,
)


def _ran(values: list[float], seconds: float = 1.0) -> dict:
    mean = sum(values) / len(values)
    return {
        "status": "ran",
        "accuracy": {"mean": mean, "std": 0.0, "values": values},
        "ece": {"mean": 0.1, "std": 0.0, "values": [0.1] * len(values)},
        "seconds": seconds,
        "seconds_per_fold": {
            "mean": seconds / len(values),
            "std": 0.0,
            "values": [seconds / len(values)] * len(values),
        },
    }


METHODS = [("a", "method a"), ("b", "method b"), ("c", "method c"), ("s", "a stream method")]


@pytest.fixture
def result() -> BenchmarkResult:
    datasets = [
        DatasetEntry("d1", "store d1", "ran", n_classes=4, n_folds=3),
        DatasetEntry("d2", "store d2", "ran", n_classes=4, n_folds=3),
        DatasetEntry("d3", "store d3", "ran", n_classes=4, n_folds=3),
        DatasetEntry("gone", "shared/gone", "not run", "../shared/data/gone not found"),
    ]
    no_streams = {"status": "inapplicable", "reason": "reads raw streams"}
    metrics = {
        "d1": {
            "a": _ran([0.9, 1.0, 0.8]),
            "b": _ran([0.5, 0.6, 0.7]),
            "c": _ran([0.7, 0.7, 0.7]),
            "s": _ran([1.0] * 3),
        },
        "d2": {"a": _ran([0.8, 0.8, 0.8]), "b": _ran([0.8, 0.8, 0.8]), "c": _ran([0.4, 0.5, 0.6]), "s": no_streams},
        "d3": {"a": _ran([0.95, 0.95, 0.9]), "b": _ran([0.1, 0.2, 0.3]), "c": _ran([0.6, 0.6, 0.6]), "s": no_streams},
    }
    return build_benchmark_result(
        version="0", config={"target": "object"}, datasets=datasets, methods=METHODS, metrics=metrics,
        timing={"wall_seconds": 3.0},
    )  # fmt: skip


def test_cells_ranks_and_rows(result: BenchmarkResult) -> None:
    a1 = result.cell("a", "d1")
    assert a1.ran and a1.accuracy is not None and a1.accuracy.mean == pytest.approx(0.9) and a1.accuracy.n == 3
    assert a1.accuracy.half_width == pytest.approx(4.302653 * 0.1 / math.sqrt(3), rel=1e-5)
    assert a1.fold_accuracies == (0.9, 1.0, 0.8) and a1.seconds_per_fold == pytest.approx(1 / 3)
    # d1: s 1.0 > a 0.9 > c 0.7 > b 0.6; d2: a = b tie 1.5, c 3; d3: a, c, b
    assert [result.cell(m, "d1").rank for m in "sacb"] == [1.0, 2.0, 3.0, 4.0]
    assert [result.cell(m, "d2").rank for m in "abc"] == [1.5, 1.5, 3.0]
    s2 = result.cell("s", "d2")
    assert s2.status == "inapplicable" and s2.reason == "reads raw streams" and math.isnan(s2.rank)
    assert result.cell("a", "gone").status == "not run"
    rows = {m.name: m for m in result.methods}
    assert rows["a"].mean_rank == pytest.approx((2 + 1.5 + 1) / 3) and rows["a"].datasets == 3
    assert rows["s"].mean_rank == 1.0 and rows["s"].datasets == 1 and rows["a"].seconds == 3.0


def test_comparisons_are_complete_blocks(result: BenchmarkResult) -> None:
    everyone, everywhere = result.comparisons
    # every method: only d1 has them all, so no test, with the reason
    assert everyone.test.methods == ("a", "b", "c", "s") and everyone.test.datasets == ("d1",)
    assert not everyone.test.ran and "on d2, d3 some of these methods did not run" in everyone.test.reason
    # the methods that ran on every dataset, on all three
    assert everywhere.test.methods == ("a", "b", "c") and everywhere.test.datasets == ("d1", "d2", "d3")
    # ranks within the block: d1 a, c, b; d2 a = b, c; d3 a, c, b
    assert everywhere.test.ran and everywhere.test.mean_ranks == pytest.approx((3.5 / 3, 7.5 / 3, 7 / 3))


def test_json_round_trip(result: BenchmarkResult, tmp_path: Path) -> None:
    path = result.save(tmp_path / "results.json")
    again = BenchmarkResult.load(path)
    assert again.to_json() == result.to_json()
    assert again.cell("a", "d1") == result.cell("a", "d1")
    assert again.comparisons[1].test == result.comparisons[1].test
    assert again.datasets == result.datasets


def test_leaderboard_csv(result: BenchmarkResult) -> None:
    rows = list(csv.DictReader(io.StringIO(leaderboard_csv(result))))
    assert tuple(rows[0]) == LEADERBOARD_COLUMNS and len(rows) == 4 * 4
    a1 = next(r for r in rows if r["method"] == "a" and r["dataset"] == "d1")
    assert float(a1["accuracy"]) == pytest.approx(0.9) and a1["n_folds"] == "3" and a1["rank"] == "2"
    assert float(a1["ci_low"]) < 0.9 < float(a1["ci_high"])
    s2 = next(r for r in rows if r["method"] == "s" and r["dataset"] == "d2")
    assert s2["status"] == "inapplicable" and s2["accuracy"] == "" and s2["reason"] == "reads raw streams"


def test_nothing_ran() -> None:
    empty = build_benchmark_result(
        version="0", config={}, datasets=[DatasetEntry("x", "?", "not run", "absent")], methods=METHODS, metrics={},
        timing={},
    )  # fmt: skip
    (only,) = empty.comparisons
    assert not only.test.ran and only.test.reason == "no dataset was run"
    assert BenchmarkResult.from_json(empty.to_json()).to_json() == empty.to_json()
