"""Each table and figure of the ``recognition`` report, on a tiny synthetic run."""

from __future__ import annotations

from typing import Any

import pytest

from sensorimotor.experiments.metrics import check_metrics
from sensorimotor.experiments.metrics.recognition import RecognitionMetrics
from sensorimotor.report import sections_recognition as rec
from sensorimotor.report.types import ReportInput

PNG = b"\x89PNG"


def _s(mean: float, std: float = 0.0) -> dict[str, Any]:
    return {"mean": mean, "std": std, "values": [mean]}


def _run(dataset: str = "cy101-small", reference: bool = True) -> ReportInput[RecognitionMetrics]:
    """The report's input, its metrics held to the experiment's contract first (no calibration, no selection)."""
    metrics = {
        "target": "object",
        "chance": 0.25,
        "n_classes": 4,
        "n_folds": 5,
        "accuracy_by_context": {"lift/audio": _s(0.5), "lift/haptic": _s(0.7), "drop/audio": _s(0.9)},
        "reliability_by_context": {"lift/audio": _s(0.4), "drop/audio": _s(0.8)},
        "accuracy_by_behavior": {"lift": _s(0.8, 0.1), "drop": _s(0.9)},
        "accuracy_all_behaviors": _s(0.95, 0.05),
        "accuracy_by_rule": {
            "sum": {"by_behavior": {"lift": _s(0.7), "drop": _s(0.6)}, "all_behaviors": _s(0.8)},
            "weighted": {"by_behavior": {"lift": _s(0.75)}, "all_behaviors": _s(0.85)},
        },
        "calibration": "none",
        "ece_all_behaviors": 0.1,
        "calibration_by_rule": {},
        "selected_params": {},
    }
    check_metrics(RecognitionMetrics, metrics)
    config = {"target": "object", "classifier": "svm", "fusion": "weighted"}
    ref = (
        {
            "accuracy_by_behavior": {"values": {"lift": 70.0}},
            "accuracy_all_behaviors": {"values": {"mean": 90.0, "std": 2.0}},
        }
        if reference
        else {}
    )
    return ReportInput(metrics, config, ref, {"name": dataset})


def test_summary_paragraphs_name_mosaic_only_on_cy101() -> None:
    on, off = rec.summary_paragraphs(_run()), rec.summary_paragraphs(_run("mine"))
    assert "trial-fold CV" in on[0] and "4 classes (chance 25.0%)" in on[0]
    assert on[1] == "All behaviours fused: 95.0 ± 5.0% (MOSAIC: 90.0 ± 2.0%)."
    assert off[1] == "All behaviours fused: 95.0 ± 5.0%."
    assert off[2].startswith("The paper's numbers are for CY101")
    assert len(rec.summary_paragraphs(_run("mine", reference=False))) == 2


def test_accuracy_table_sets_the_reference_beside_ours() -> None:
    t = rec.accuracy_table(_run())
    assert t.header == ["behaviour", "ours", "reference", "difference"]
    assert [list(r) for r in t.rows] == [
        ["lift", "80.0 ± 10.0", "70.0", "+10.0"],
        ["drop", "90.0 ± 0.0", "—", "—"],
        ["all behaviours", "95.0 ± 5.0", "90.0 (MOSAIC)", "+5.0"],
    ]
    other = rec.accuracy_table(_run("mine"))
    assert other.rows[0][2:] == ["—", "—"] and other.rows[-1][2:] == ["—", "—"]


def test_fusion_rule_table_has_a_column_per_rule() -> None:
    t = rec.fusion_rule_table(_run())
    assert t.header == ["behaviour", "sum", "weighted"]
    assert [list(r) for r in t.rows] == [
        ["lift", "70.0 ± 0.0", "75.0 ± 0.0"],
        ["drop", "60.0 ± 0.0", "—"],
        ["all behaviours", "80.0 ± 0.0", "85.0 ± 0.0"],
    ]


def test_context_table_shows_missing_reliability() -> None:
    t = rec.context_table(_run())
    assert [r[0] for r in t.rows] == ["lift/audio", "lift/haptic", "drop/audio"]
    assert t.rows[1][1:] == ["70.0 ± 0.0", "—"]


@pytest.mark.parametrize("piece", [rec.accuracy_figure, rec.context_figure])
def test_figures_are_pngs(piece: Any) -> None:
    fig = piece(_run())
    assert fig.png.startswith(PNG) and fig.name in {"accuracy_by_behavior", "accuracy_by_context"}


def test_sections_in_page_order() -> None:
    secs = rec.recognition_sections(_run())
    assert [s.title for s in secs] == ["Summary", "Fusion rules", "Single contexts"]
    assert [f.name for s in secs for f in s.figures] == ["accuracy_by_behavior", "accuracy_by_context"]


def test_calibration_and_selection_sections_of_a_real_run(tmp_path: Any) -> None:
    from sensorimotor.data import save_dataset
    from sensorimotor.data.synthetic import make_synthetic_dataset
    from sensorimotor.evaluation.results import ExperimentResult
    from sensorimotor.experiments.runner import run_experiment

    save_dataset(make_synthetic_dataset(n_categories=2, objects_per_category=3, n_trials=4, seed=1), tmp_path / "ds")
    run_experiment("recognition", tmp_path / "ds", tmp_path / "out", overrides={"target": "object"},
                   scheduler="serial", show_progress=False)  # fmt: skip
    result = ExperimentResult.load(tmp_path / "out" / "results.json")
    run = ReportInput.of(result)
    titles = [s.title for s in rec.recognition_sections(run)]
    assert titles == ["Summary", "Fusion rules", "Calibration", "Single contexts"]
    table = rec.calibration_table(run)
    m = result.metrics
    assert table is not None and [r[0] for r in table.rows] == list(m["calibration_by_rule"])
    assert [r[2] for r in table.rows] == [f"{100 * c['ece']:.1f}" for c in m["calibration_by_rule"].values()]
    fig = rec.calibration_figure(run)
    assert fig is not None and fig.png.startswith(PNG)
    chosen = rec.selection_table(run)
    assert chosen is not None and {r[0] for r in chosen.rows} == set(m["selected_params"])
    assert all("C=" in r[1] for r in chosen.rows)
    assert rec.calibration_table(_run()) is None and rec.selection_table(_run()) is None
