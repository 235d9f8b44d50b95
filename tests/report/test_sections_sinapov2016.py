"""Each table and figure of the ``sinapov2016`` report, on a tiny synthetic run."""

from __future__ import annotations

from typing import Any

from sensorimotor.experiments.metrics import check_metrics
from sensorimotor.experiments.metrics.sinapov2016 import Sinapov2016Metrics
from sensorimotor.report import sections_sinapov2016 as s16
from sensorimotor.report.types import ReportInput

PNG = b"\x89PNG"


def _s(mean: float | None, std: float | None = 0.0) -> dict[str, Any]:
    return {"mean": mean, "std": std, "values": [] if mean is None else [mean]}


def _metrics(**changes: Any) -> dict[str, Any]:
    m: dict[str, Any] = {
        "n_objects": 6,
        "contexts": ["lift/audio", "drop/torque"],
        "concepts": ["weight", "height"],
        "thresholds": {"weight": 0.123456, "height": 2.0},
        "units": {"weight": "kg", "height": "cm"},
        "main_method": "structural",
        "positive_series_available": {"weight": 40.0, "height": 24.0},
        "series_distinct": {"weight": True, "height": True},
        "order_recognition": {"weight": {"knn": 0.9, "tree": 0.8}, "height": {"knn": 0.6, "tree": 0.7}},
        "order_recognition_std": {"weight": {"knn": 0.01}},
        "order_recognition_by_method": {
            "structural": {"weight": {"knn": _s(0.9), "tree": _s(0.8)}, "height": {"knn": _s(0.6), "tree": _s(0.7)}},
            "spectral": {"weight": {"knn": _s(0.5), "tree": _s(None)}, "height": {"knn": _s(0.4), "tree": _s(0.3)}},
        },
        "tree_contexts": {
            "weight": {
                "root": {"lift/audio": 0.75, "drop/torque": 0.25},
                "root_decision_share": 0.5,
                "importance": {"lift/audio": 0.7},
            },
            "height": {"root": {"drop/torque": 1.0}, "root_decision_share": None, "importance": {}},
        },
        "threshold_sweep": {
            "weight": [
                {"factor": 0.5, "threshold": 0.0617, "positive_series": 10.0, "accuracy": _s(0.9, 0.1)},
                {"factor": 1.0, "threshold": 0.1235, "positive_series": 4.0, "accuracy": _s(None, None)},
            ],
            "height": [
                {"factor": 0.5, "threshold": 1.0, "positive_series": 12.0, "accuracy": _s(0.8)},
                {"factor": 1.0, "threshold": 2.0, "positive_series": 6.0, "accuracy": _s(0.7)},
            ],
        },
        "insertion_error_histogram": {"weight": [5, 3, 2], "height": [0, 0, 0]},
        "insertion_within_one": {"weight": 0.8, "height": float("nan")},
        "insertion_error_histogram_given_concept": {"weight": [6, 3, 1], "height": [1, 1, 1]},
        "insertion_within_one_given_concept": {"weight": 0.9, "height": 0.5},
        "insertion_within_one_by_method": {
            "structural": {"any": {"weight": 0.8}, "given": {"weight": 0.9, "height": 0.5}},
        },
        "recognition_by_length": {"weight": {"3": _s(0.6), "5": _s(0.7)}, "height": {"4": _s(0.5)}},
        "recognition_by_length_raw": {"weight": {"3": _s(0.4)}},
        "spearman_by_context": {
            "structural": {
                "lift/audio": {"weight": 0.81, "height": -0.2},
                "drop/torque": {"weight": None, "height": 0.33},
            }
        },
        "spearman_best": {"structural": {"weight": 0.81, "height": 0.33}, "spectral": {"weight": 0.5, "height": 0.1}},
        "n_clusters": {"structural": {"lift/audio": 4, "drop/torque": 3}},
        "cluster_means": {
            "lift/audio": {"sizes": [2, 1], "means": {"weight": [0.1, 0.25], "height": [5.0, 3.0]}},
            "drop/torque": {"sizes": [3], "means": {"weight": [0.15], "height": [4.0]}},
        },
        "example_orders": {
            "weight": {"context": "lift/audio", "rho": 0.81, "clusters": [["a", "b"], ["c"]], "means": [0.1, 0.25]}
        },
        "discovery_seconds": {"structural": _s(1.5), "spectral": _s(0.01)},
        "unit_seconds": _s(1.6),
        "summary_seconds": 0.02,
        "shape_checks": [{"fact": "weight orders", "paper": "yes", "ours": "0.81", "holds": True}],
    }
    m.update(changes)
    return m


CONFIG = {
    "classifiers": ["knn", "tree"],
    "k": 3,
    "pca_variance": 0.95,
    "n_positive": 10,
    "n_negative": 10,
    "series_length": 3,
    "n_folds": 5,
    "n_runs": 2,
}
REFERENCE = {
    "order_recognition": {"weight": {"knn": 80.0, "tree": 95.5}},
    "thresholds": {"weight": "0.1 kg"},
    "tree_contexts": {"weight": "lift/audio"},
    "insertion_within_one": {"weight": 90.0},
}


def _run(**changes: Any) -> ReportInput[Sinapov2016Metrics]:
    """The report's input, its metrics held to the experiment's contract first."""
    metrics = _metrics(**changes)
    check_metrics(Sinapov2016Metrics, metrics)
    return ReportInput(metrics, CONFIG, REFERENCE, {"name": "tiny"})


def test_intro_lists_thresholds_in_the_data_units() -> None:
    p = s16.intro_paragraphs(_run())
    assert p[0].startswith("tiny: 6 objects, 2 contexts (lift/audio, drop/torque)")
    assert "thresholds (the data's units): weight 0.1235 kg, height 2 cm." in p[1]


def test_order_recognition_table_ours_then_paper() -> None:
    t = s16.order_recognition_table(_run())
    assert t.header == ["concept", "k-NN (ours)", "Decision Tree (ours)", "k-NN (paper)", "Decision Tree (paper)"]
    assert [list(r) for r in t.rows] == [
        ["weight", "90.00 ± 1.00", "80.00 ± 0.00", "80.00", "95.50"],
        ["height", "60.00 ± 0.00", "70.00 ± 0.00", "—", "—"],
    ]


def test_tree_contexts_table() -> None:
    t = s16.tree_contexts_table(_run())
    assert t.caption.endswith("the paper: weight: lift/audio")
    assert [list(r) for r in t.rows] == [
        ["weight", "lift/audio (75%), drop/torque (25%)", "50.0", "lift/audio (0.70)"],
        ["height", "drop/torque (100%)", "—", ""],
    ]


def test_methods_and_spearman_tables() -> None:
    t = s16.methods_table(_run())
    assert [list(r) for r in t.rows] == [
        ["weight", "structural", "90.0 ± 0.0", "80.0 ± 0.0", "0.81"],
        ["weight", "spectral", "50.0 ± 0.0", "—", "0.50"],
        ["height", "structural", "60.0 ± 0.0", "70.0 ± 0.0", "0.33"],
        ["height", "spectral", "40.0 ± 0.0", "30.0 ± 0.0", "0.10"],
    ]
    rho = s16.spearman_table(_run())
    assert rho.header == ["context", "weight (structural)", "height (structural)", "clusters (structural)"]
    assert [list(r) for r in rho.rows] == [["lift/audio", "+0.81", "-0.20", 4], ["drop/torque", "—", "+0.33", 3]]


def test_threshold_table() -> None:
    assert [list(r) for r in s16.threshold_table(_run()).rows] == [
        ["weight", "0.0617 kg", "10", "90.0 ± 10.0"],
        ["weight", "0.1235 kg", "4", "—"],
        ["height", "1 cm", "12", "80.0 ± 0.0"],
        ["height", "2 cm", "6", "70.0 ± 0.0"],
    ]


def test_insertion_tables() -> None:
    assert [list(r) for r in s16.insertion_table(_run()).rows] == [
        ["weight", "5 3 2", "80.0", "6 3 1", "90.0", "90"],
        ["height", "0 0 0", "—", "1 1 1", "50.0", "—"],
    ]
    t = s16.insertion_by_method_table(_run())
    assert t.header == ["concept", "structural (any)", "structural (given)"]
    assert [list(r) for r in t.rows] == [["weight", "80.0", "90.0"], ["height", "—", "50.0"]]


def test_example_orders_table_and_figures() -> None:
    t = s16.example_orders_table(_run())
    assert [list(r) for r in t.rows] == [
        ["weight", "lift/audio", 0, "0.1", "a, b"],
        ["weight", "lift/audio", 1, "0.25", "c"],
    ]
    (fig,) = s16.example_order_figures(_run())
    assert fig.name == "example_order_weight" and "(rho +0.81)" in fig.caption and fig.png.startswith(PNG)
    assert s16.example_order_figures(_run(example_orders={})) == []


def test_lengths_table_adds_raw_rows_where_there_are_some() -> None:
    t = s16.lengths_table(_run())
    assert t.header == ["concept", "distance", "3", "4", "5"]
    assert [list(r) for r in t.rows] == [
        ["weight", "per pair", "60.0 ± 0.0", "—", "70.0 ± 0.0"],
        ["height", "per pair", "—", "50.0 ± 0.0", "—"],
        ["weight", "raw", "40.0 ± 0.0", "—", "—"],
    ]


def test_figures_and_sections() -> None:
    run = _run()
    for fig in (s16.order_recognition_figure(run), s16.threshold_figure(run), s16.insertion_figure(run)):
        assert fig.png.startswith(PNG)
    titles = [s.title for s in s16.sinapov2016_sections(run)]
    assert titles[0] == "Summary" and titles[-1] == "Series of other lengths" and len(titles) == 7
