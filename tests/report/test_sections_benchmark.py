"""The benchmark's report: one dataset's sections, and the page over datasets (leaderboard, tests, CD diagram)."""

from __future__ import annotations

import re
from pathlib import Path

import pytest

from sensorimotor.evaluation.leaderboard import BenchmarkResult, DatasetEntry, build_benchmark_result
from sensorimotor.experiments.metrics import check_metrics
from sensorimotor.experiments.metrics.benchmark import BenchmarkMetrics, MethodMetrics
from sensorimotor.experiments.runner import RESULTS_FILE
from sensorimotor.report.benchmark_page import (
    benchmark_sections,
    ci_text,
    leaderboard_table,
    leaderboard_text,
    not_run_table,
    render_benchmark_html,
    write_benchmark_report,
)
from sensorimotor.report.figures import critical_difference_diagram
from sensorimotor.report.sections_benchmark import benchmark_sections as dataset_sections
from sensorimotor.report.sections_benchmark import ci_percent, methods_table, selected_table
from sensorimotor.report.types import ReportInput

PNG = b"\x89PNG"


def _spread(values: list[float]) -> dict:
    return {"mean": sum(values) / len(values), "std": 0.0, "values": values}


def _ran(values: list[float], **extra) -> dict:
    return {
        "status": "ran", "summary": "s", "reads": "features", "fusion": "weighted-product", "contexts": ["lift/audio"],
        "folds": list(range(len(values))), "accuracy": _spread(values), "ece": _spread([0.1] * len(values)),
        "seconds": 2.0, "seconds_prepare": 0.0, "seconds_per_fold": _spread([1.0] * len(values)), **extra,
    }  # fmt: skip


@pytest.fixture
def one_dataset() -> ReportInput[BenchmarkMetrics]:
    """The report's input, its metrics held to the experiment's contract first."""
    methods = {
        "logreg": _ran([0.8, 1.0], selected={"lift/audio": {"C": [1.0, 10.0]}}),
        "default": _ran([0.8, 1.0], ece_calibrated=_spread([0.05, 0.05])),
        "sinapov2011": {"status": "inapplicable", "summary": "s", "reason": "reads raw streams"},
    }
    metrics = {"target": "object", "dataset": "tiny", "n_objects": 4, "n_classes": 4, "chance": 0.25, "n_folds": 2,
               "contexts": ["lift/audio"], "hyperparameter_selection": True, "methods": methods}  # fmt: skip
    check_metrics(BenchmarkMetrics, metrics)
    return ReportInput(metrics)


def test_one_dataset_sections(one_dataset: ReportInput[BenchmarkMetrics]) -> None:
    assert ci_percent({"values": [0.8, 1.0]}) == "90.0 ± 127.1"
    assert ci_percent({"values": [0.5]}) == "50.0 ± n/a" and ci_percent(None) == "—"
    table = methods_table(one_dataset)
    rows = {r[0]: r for r in table.rows}
    assert rows["logreg"][1] == "90.0 ± 127.1" and rows["default"][3] == "0.050"
    assert rows["sinapov2011"][-1] == "not run: reads raw streams"
    assert selected_table(one_dataset).rows == [["logreg", "lift/audio", "C", "1.0, 10.0"]]
    titles = [s.title for s in dataset_sections(one_dataset)]
    assert titles == ["Methods on identical folds", "Hyperparameters"]


@pytest.fixture
def result() -> BenchmarkResult:
    datasets = [DatasetEntry(f"d{i}", f"store {i}", "ran", n_classes=4, n_folds=3) for i in range(3)]
    datasets.append(DatasetEntry("<script>gone</script>", "nowhere", "not run", "not found"))
    base = {"a": [0.9, 0.95, 1.0], "b": [0.6, 0.7, 0.8], "c": [0.3, 0.4, 0.5]}
    metrics = {
        d.name: {m: _ran([v - 0.05 * i for v in vals]) for m, vals in base.items()}
        | {"s": {"status": "inapplicable", "summary": "S", "reason": "reads raw streams"}}
        for i, d in enumerate(datasets[:3])
    }
    for by_method in metrics.values():  # each method's as a benchmark run's results.json holds it
        for name, v in by_method.items():
            check_metrics(MethodMetrics, v, where=name)
    methods = [("a", "A"), ("b", "B"), ("c", "C"), ("s", "S")]
    return build_benchmark_result(version="0", config={"target": "object"}, datasets=datasets, methods=methods,
                                  metrics=metrics, timing={"wall_seconds": 1.0, "data_seconds": 0.5})  # fmt: skip


def test_page_tables(result: BenchmarkResult) -> None:
    table = leaderboard_table(result)
    assert table.header[:4] == ["method", "mean rank", "datasets", "seconds"] and table.header[4:] == ["d0", "d1", "d2"]
    assert [r[0] for r in table.rows] == ["a", "b", "c", "s"]  # by mean rank; s never ran
    assert table.rows[0][4].startswith("95.0 ± ") and table.rows[3][4] == "n/a"
    assert not_run_table(result).rows[0] == ["s", "d0", "reads raw streams"]
    assert ci_text(None) == "—"
    text = leaderboard_text(result)
    assert "method" in text.splitlines()[1] and "Friedman test over 3 datasets, 3 methods" in text
    assert "datasets not run: <script>gone</script> (not found)" in text


def test_page_html_is_escaped_and_responsive(result: BenchmarkResult) -> None:
    page = render_benchmark_html(result, benchmark_sections(result), links=["d0"])
    assert "<meta name='viewport' content='width=device-width, initial-scale=1'>" in page
    assert "overflow-x:auto" in page and "img{max-width:100%" in page
    assert "<script>gone" not in page and "&lt;script&gt;gone&lt;/script&gt;" in page
    assert page.count("<div class='scroll'><table>") >= 5  # every table scrolls inside its box
    assert "href='d0/report.html'" in page
    assert re.search(r"<img alt='Critical-difference diagram: [^']*' src='data:image/png;base64,", page)


def test_write_benchmark_report(result: BenchmarkResult, tmp_path: Path) -> None:
    result.save(tmp_path / RESULTS_FILE)
    page = write_benchmark_report(tmp_path)
    assert page.name == "report.html" and "Friedman" in page.read_text()
    assert (tmp_path / "figures" / "critical_difference_0.png").read_bytes().startswith(PNG)


def test_critical_difference_diagram() -> None:
    png = critical_difference_diagram(
        ["a", "b", "c", "d", "e"], [1.2, 2.0, 3.1, 3.9, 4.8], 1.5, [(0, 1), (1, 2), (2, 3, 4)]
    )
    assert png.startswith(PNG)
    assert critical_difference_diagram(["a", "b", "c"], [1.0, 2.0, 3.0], float("nan"), []).startswith(PNG)
