"""Each table and figure of the ``koonce`` report, on a tiny synthetic run."""

from __future__ import annotations

from typing import Any

import numpy as np

from sensorimotor.experiments.metrics import check_metrics
from sensorimotor.experiments.metrics.koonce import KoonceMetrics
from sensorimotor.report import sections_koonce as ko
from sensorimotor.report.types import ReportInput

PNG = b"\x89PNG"


def _block(auc: float | None) -> dict[str, Any]:
    return {"auc": auc, "accuracy": 0.8, "balanced_accuracy": 0.75, "n_fit": 3, "n_no_fit": 9}


def _metrics(**changes: Any) -> dict[str, Any]:
    stream = {
        "window": 5.0,
        "hop": 0.5,
        "consecutive": 2,
        "delays": [1.0, 1.5],
        "detection_rate": 0.667,
        "threshold": 0.5,
        "n_detected": 2,
        "n_entries": 3,
        "median_delay": 1.25,
        "false_alarms": 1,
        "non_fit_minutes": 2.5,
        "false_alarms_per_min": 0.4,
    }
    m: dict[str, Any] = {
        "n_trials": 6,
        "n_trials_with_entry": 3,
        "entries_by_pair": {"circle-in-circle": {"block": "circle", "hole": "circle", "trials": 2, "entries": 2}},
        "mismatched_entries": 0,
        "entry_time_s": {"median": 4.26, "min": 3.0, "max": 5.0},
        "trial_seconds": {"mean": 10.0, "total": 60.0},
        "n_segments": 40,
        "n_fit": 10,
        "n_no_fit": 28,
        "n_mixed_dropped": 2,
        "residual_variance": {"2": 0.2, "1": 0.5, "10": 0.05},
        "embedding_separation": {
            "silhouette": 0.3,
            "centroid_distance": 1.5,
            "fit_knn_purity": 0.6,
            "fit_share": 0.25,
            "axis_auc": [0.9, 0.5, float("nan")],
        },
        "mean_correlation": {"fit": 0.4, "no_fit": 0.2},
        "mean_matrices": {"fit": np.eye(3).tolist(), "no_fit": np.eye(3).tolist()},
        "detector": {
            "correlation/logistic": {
                "model": "logistic",
                "features": "correlation",
                "auc": 0.9,
                "accuracy": 0.8,
                "balanced_accuracy": 0.7,
                "fold_auc": [0.85, 0.95],
                "by_block": {"circle": _block(0.9)},
                "n_fit": 10,
                "n_no_fit": 28,
            }
        },
        "detector_headline": "correlation/logistic",
        "detector_auc": 0.9,
        "detector_accuracy": 0.8,
        "detector_balanced_accuracy": 0.7,
        "detector_by_block": {"circle": _block(0.9), "cross": _block(None)},
        "clustering": [
            {
                "method": "kmeans",
                "n_clusters": 2,
                "ari": 0.1,
                "nmi": 0.2,
                "purity": 0.7,
                "fit_cluster_share": 0.5,
                "fit_cluster_precision": 0.4,
                "cluster_sizes": [30, 8],
            }
        ],
        "streaming": {"5": [stream], "10": [dict(stream, window=10.0, threshold=0.75, median_delay=None)]},
        "streaming_delay_s": 1.25,
        "streaming_detection_rate": 0.667,
        "false_alarms_per_min": 0.4,
        "held_out_shape": {"hexagon": _block(0.6)},
        "held_out_shape_auc": {"hexagon": 0.6},
        "unit_seconds": {"embedding": 0.5},
        "shape_checks": [{"fact": "separates", "paper": "yes", "ours": "0.30", "holds": False}],
        "stream_traces": [{"trial": "t1", "entry_time": 4.0, "times": [1.0, 2.0], "scores": [0.1, 0.9]}],
    }
    m.update(changes)
    return m


CONFIG = {
    "segment_length": 1.0,
    "overlap": 0.5,
    "label_rule": "exclude",
    "n_neighbors": 8,
    "n_folds": 3,
    "isomap_dimensions": 3,
    "held_out_model": "logistic",
    "stream_hop": 0.5,
    "stream_consecutive": 2,
    "stream_windows": [5.0, 10.0],
    "stream_threshold": 0.5,
}


def _run(predictions: dict[str, list[Any]] | None = None, **changes: Any) -> ReportInput[KoonceMetrics]:
    """The report's input, its metrics held to the experiment's contract first."""
    metrics = _metrics(**changes)
    check_metrics(KoonceMetrics, metrics)
    return ReportInput(metrics, CONFIG, {}, predictions=predictions)


def test_overview() -> None:
    p = ko.overview_paragraphs(_run())
    assert p[0].startswith("6 trials (3 with an entry, median entry at 4.3 s;") and "left out" in p[0]
    assert "The paper: 2020 segments from 180 trials." in p[0] and "8 neighbours" in p[1]
    assert [list(r) for r in ko.checks_table(_run()).rows] == [["separates", "yes", "0.30", "no"]]
    assert [list(r) for r in ko.pairs_table(_run()).rows] == [["circle-in-circle", "circle", "circle", 2, 2]]


def test_residual_variance_sorted_by_dimension() -> None:
    t = ko.residual_variance_table(_run())
    assert [list(r) for r in t.rows] == [[1, "0.500"], [2, "0.200"], [10, "0.050"]]


def test_separation_table_writes_missing_as_na() -> None:
    rows = {r[0]: r[1] for r in ko.separation_table(_run()).rows}
    assert rows["silhouette of the labels"] == "0.300"
    assert rows["ROC AUC of each coordinate alone (1, 2, 3)"] == "0.900 / 0.500 / n/a"
    assert rows["mean |r| off the diagonal over segments: fit / no fit"] == "0.400 / 0.200"


def test_detector_tables() -> None:
    assert [list(r) for r in ko.detector_table(_run()).rows] == [
        ["correlation/logistic", "0.900", "0.800", "0.700", "0.85 / 0.95"]
    ]
    by_block = ko.detector_by_block_table(_run())
    assert by_block.caption == "Headline detector (correlation/logistic) per block shape"
    assert [list(r) for r in by_block.rows] == [
        ["circle", 3, 9, "0.900", "0.800", "0.750"],
        ["cross", 3, 9, "n/a", "0.800", "0.750"],
    ]
    held = ko.held_out_shape_table(_run())
    assert held.header[0] == "held-out block" and "(logistic)" in held.caption
    assert [list(r) for r in ko.clustering_table(_run()).rows] == [
        ["kmeans", "0.100", "0.200", "0.700", "0.500", "0.400", "30 / 8"]
    ]


def test_streaming_table_and_paragraph() -> None:
    assert [list(r) for r in ko.streaming_table(_run()).rows] == [
        ["5 s", "0.5", "2/3", "1.2", 1, "2.5", "0.400"],
        ["10 s", "0.75", "2/3", "n/a", 1, "2.5", "0.400"],
    ]
    (p,) = ko.streaming_paragraphs(_run())
    assert p.startswith("Headline (5 s window, threshold 0.5): median delay 1.2 s") and "0.67 of the entries" in p


PEERS = {
    "raw/minirocket": {
        "model": "minirocket",
        "features": "raw",
        "n_fit": 10,
        "n_no_fit": 28,
        "auc": 0.95,
        "accuracy": 0.9,
        "balanced_accuracy": 0.85,
        "fold_auc": [0.9, 1.0],
        "by_block": {"circle": _block(0.97), "cross": _block(None)},
    }
}
SECONDS = {
    "correlation/logistic": {"cv_seconds": 0.25, "unit_seconds": 1.5},
    "raw/minirocket": {"cv_seconds": 12.34, "unit_seconds": 14.0},
}


def test_peers_table_beside_the_detectors_only_with_peers() -> None:
    assert ko.peers_table(_run()) is None and ko.peers_paragraphs(_run()) == []
    run = _run(peers=PEERS, detector_seconds=SECONDS)
    t = ko.peers_table(run)
    assert t is not None and t.caption.startswith("Today's peers: fit detection, 3-fold")
    assert t.header[1:4] == ["accuracy", "balanced accuracy", "ROC AUC"] and "CV wall time (s)" in t.header
    assert [list(r) for r in t.rows] == [
        ["correlation/logistic", "0.800", "0.700", "0.900", "circle 0.90", "0.2", "1.5"],
        ["raw/minirocket", "0.900", "0.850", "0.950", "circle 0.97 / cross n/a", "12.3", "14.0"],
    ]
    (p,) = ko.peers_paragraphs(run)
    assert "same 3 trial-held-out folds" in p and "256 samples" in p
    # A run checkpointed before the times were kept: n/a, not an error.
    (row,) = [r for r in ko.peers_table(_run(peers=PEERS)).rows if r[0] == "raw/minirocket"]
    assert list(row[-2:]) == ["n/a", "n/a"]


def test_figures_present_only_with_their_data() -> None:
    assert ko.embedding_figure(_run()) is None
    pred = {"x": [0.0, 1.0, 2.0], "y": [0.0, 1.0, 0.5], "z": [1.0, 0.0, 0.5], "label": [0, 1, 0]}
    fig = ko.embedding_figure(_run(pred))
    assert fig is not None and fig.png.startswith(PNG)
    assert [f.name for f in ko.mean_correlation_figures(_run())] == ["mean_correlation_fit", "mean_correlation_no_fit"]
    assert ko.mean_correlation_figures(_run(mean_matrices={"fit": [], "no_fit": []})) == []
    assert ko.traces_figure(_run(stream_traces=[])) is None
    assert ko.traces_figure(_run()) is not None
    assert ko.operating_curve_figure(_run()).png.startswith(PNG)
    assert ko.residual_variance_figure(_run()).png.startswith(PNG)


def test_sections_in_page_order() -> None:
    secs = ko.koonce_sections(_run(stream_traces=[], mean_matrices={"fit": [], "no_fit": []}))
    assert [s.title for s in secs] == [
        "Overview",
        "Isomap embeddings (Figs. 6-7)",
        "Beyond the paper: a fit detector, clustering and a new shape",
        "Beyond the paper: a streaming fit detector",
    ]
    assert [f.name for f in secs[1].figures] == ["residual_variance"]
    with_peers = ko.koonce_sections(_run(stream_traces=[], mean_matrices={"fit": [], "no_fit": []}, peers=PEERS))
    assert [s.title for s in with_peers][3] == "Today's peers: time-series classifiers on the raw torques"
    assert len(with_peers) == 5 and with_peers[3].tables[0].rows[-1][0] == "raw/minirocket"
