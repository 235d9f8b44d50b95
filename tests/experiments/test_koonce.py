"""The koonce experiment on a tiny synthetic shape-sorter-like dataset."""

from __future__ import annotations

import json
from collections.abc import Callable
from pathlib import Path
from typing import Any

import pytest

from sensorimotor.data import DatasetInfo, Interaction, ObjectInfo, Signal
from sensorimotor.data.dataset import Dataset
from sensorimotor.data.store import save_dataset
from sensorimotor.data.synthetic import make_synthetic_dataset
from sensorimotor.errors import DataRequirementError, InvalidOptionError, SensorimotorError
from sensorimotor.experiments.runner import run_experiment
from sensorimotor.report.html import write_report
from sensorimotor.tasks.fit_detection import make_synthetic_trials

pytestmark = [
    pytest.mark.filterwarnings("ignore:The number of connected components"),
    pytest.mark.filterwarnings("ignore::scipy.sparse.SparseEfficiencyWarning"),
]

TINY = {"n_neighbors": 8, "stream_thresholds": [0.5, 0.9], "stream_windows": [10.0, 5.0]}


@pytest.fixture(scope="module")
def dataset_dir(tmp_path_factory: pytest.TempPathFactory) -> Path:
    trials = make_synthetic_trials(2, rate=50.0, duration=40.0, seed=0)
    joints = tuple(f"joint{i}" for i in range(1, 8))
    interactions = [
        Interaction(
            id=t.id,
            object=t.object,
            behavior="explore",
            trial=int(t.id.rsplit("/", 1)[1]),
            signals={"torque": Signal(t.stream, t.rate, joints, ("N*m",) * 7)},
            metadata={"entry_time": t.entry_time},
        )
        for t in trials
    ]
    objects = [
        ObjectInfo(o, o.split("-in-")[0], {"block": o.split("-in-")[0], "hole": o.split("-in-")[1]})
        for o in dict.fromkeys(t.object for t in trials)
    ]
    ds = Dataset.from_interactions(interactions, objects, info=DatasetInfo(name="tiny-shape-sorter"))
    return save_dataset(ds, tmp_path_factory.mktemp("koonce") / "ds")


def test_runs_every_figure_and_writes_the_report(
    dataset_dir: Path,
    tmp_path: Path,
    headline_check: Callable[..., list[Any]],
    report_pieces_check: Callable[..., None],
) -> None:
    res = run_experiment("koonce", dataset_dir, tmp_path / "a", quick=True, scheduler="serial", overrides=TINY)
    m = res.metrics
    detector, residuals = headline_check(tmp_path / "a")
    report_pieces_check(tmp_path / "a", absent=["peers_table"])
    assert detector.rows[0] == ["ROC AUC", f"{m['detector_auc']:.3f}"] and len(residuals.rows) == 10
    assert m["n_trials"] == 18 and m["n_trials_with_entry"] == 6 and m["mismatched_entries"] == 0
    assert m["n_segments"] + m["n_mixed_dropped"] == 18 * 7 and m["n_fit"] > 0
    rv = [m["residual_variance"][str(d)] for d in range(1, 11)]
    assert all(0.0 <= v <= 1.0 for v in rv) and rv[-1] < rv[0]
    assert set(m["detector"]) == {"correlation/logistic", "isomap/logistic"}
    assert m["detector_auc"] == m["detector"]["correlation/logistic"]["auc"] > 0.9
    assert 0.0 <= m["detector_accuracy"] <= 1.0 and set(m["detector_by_block"]) == {"circle", "cross", "hexagon"}
    assert set(m["streaming"]) == {"10", "5"} and [r["threshold"] for r in m["streaming"]["10"]] == [0.5, 0.9]
    assert m["streaming_delay_s"] >= 0.0 and m["false_alarms_per_min"] >= 0.0
    assert set(m["held_out_shape_auc"]) == {"circle", "cross", "hexagon"}
    assert [c["method"] for c in m["clustering"]] == ["kmeans-isomap", "agglomerative"]
    assert len(m["shape_checks"]) == 4 and m["shape_checks"][3]["holds"]
    saved = json.loads((tmp_path / "a" / "results.json").read_text())
    assert saved["metrics"]["held_out_shape_auc"] == pytest.approx(m["held_out_shape_auc"])
    page = write_report(tmp_path / "a")
    text = page.read_text()
    assert "Fig. 6" in text and "Fig. 7" in text and "streaming" in text
    figures = {p.name for p in (tmp_path / "a" / "figures").iterdir()}
    assert {"embedding_3d.png", "residual_variance.png", "streaming_operating_curve.png"} <= figures
    # The same seed gives the same numbers; a run resumed from checkpoints too.
    again = run_experiment("koonce", dataset_dir, tmp_path / "a", quick=True, scheduler="serial", overrides=TINY)
    assert again.metrics["detector_auc"] == m["detector_auc"]
    assert again.metrics["streaming_delay_s"] == m["streaming_delay_s"]


def test_peers_join_the_detectors_and_leave_every_other_metric_alone(dataset_dir: Path, tmp_path: Path) -> None:
    pytest.importorskip("torch")
    base = run_experiment("koonce", dataset_dir, tmp_path / "base", quick=True, scheduler="serial", overrides=TINY)
    peers = {"peers": ["cnn1d"], "peer_length": 32, "cnn_epochs": 3}
    res = run_experiment(
        "koonce", dataset_dir, tmp_path / "peers", quick=True, scheduler="serial", overrides={**TINY, **peers}
    )
    m = res.metrics
    assert set(m["peers"]) == {"raw/cnn1d"} and set(m["detector_seconds"]) == {
        "correlation/logistic",
        "isomap/logistic",
        "raw/cnn1d",
    }
    assert all(t["cv_seconds"] > 0 and t["unit_seconds"] >= t["cv_seconds"] for t in m["detector_seconds"].values())
    cnn, head = m["peers"]["raw/cnn1d"], m["detector"]["correlation/logistic"]
    # The same segments, and one AUC per fold of the detectors' folds.
    assert (cnn["model"], cnn["features"], len(cnn["fold_auc"])) == ("cnn1d", "raw", 3)
    assert (cnn["n_fit"], cnn["n_no_fit"]) == (head["n_fit"], head["n_no_fit"])
    assert 0.0 <= cnn["auc"] <= 1.0 and set(cnn["by_block"]) == {"circle", "cross", "hexagon"}
    # Everything else is what a run without peers gives (times aside); without peers, no new keys.
    assert "peers" not in base.metrics and "detector_seconds" not in base.metrics
    timing = {"unit_seconds", "peers", "detector_seconds"}
    assert {k: v for k, v in m.items() if k not in timing} == {k: v for k, v in base.metrics.items() if k not in timing}
    assert any("Peers (cnn1d)" in d for d in res.deviations)
    text = write_report(tmp_path / "peers").read_text()
    assert "Today&#x27;s peers" in text or "Today's peers" in text
    assert "Today" not in write_report(tmp_path / "base").read_text()


def test_refuses_data_without_entry_times_and_bad_options(dataset_dir: Path, tmp_path: Path) -> None:
    plain = save_dataset(make_synthetic_dataset(n_categories=2, objects_per_category=2, seed=0), tmp_path / "plain")
    with pytest.raises(DataRequirementError, match="context explore/torque is not in the dataset"):
        run_experiment("koonce", plain, tmp_path / "b", quick=True, scheduler="serial")
    with pytest.raises(SensorimotorError, match="entry_time"):
        run_experiment("koonce", plain, tmp_path / "c", quick=True, scheduler="serial", overrides={"behavior": "lift"})
    with pytest.raises(InvalidOptionError):
        run_experiment(
            "koonce", dataset_dir, tmp_path / "d", quick=True, scheduler="serial", overrides={"label_rule": "x"}
        )
    with pytest.raises(SensorimotorError, match="stream_threshold"):
        run_experiment(
            "koonce", dataset_dir, tmp_path / "e", quick=True, scheduler="serial", overrides={"stream_threshold": 0.4}
        )


def test_a_missing_peer_package_is_named_before_any_work(
    dataset_dir: Path, tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    import importlib.util

    from sensorimotor.optional import MissingExtraError

    with pytest.raises(InvalidOptionError, match="rocket"):
        run_experiment("koonce", dataset_dir, tmp_path / "f", quick=True, overrides={"peers": ["rocket"]})
    real = importlib.util.find_spec
    monkeypatch.setattr(importlib.util, "find_spec", lambda name, *a: None if name == "sktime" else real(name, *a))
    with pytest.raises(MissingExtraError, match=r"sensorimotor\[peers\]"):
        run_experiment("koonce", dataset_dir, tmp_path / "g", quick=True, overrides={"peers": ["minirocket"]})
    assert not (tmp_path / "g").exists()


def test_the_typed_configuration_keeps_the_options() -> None:
    from sensorimotor.experiments.koonce import KoonceConfig, KoonceExperiment, _fold_seed

    exp = KoonceExperiment()
    full, quick = exp.default_config(quick=False), exp.default_config(quick=True)
    assert len(full) == 25 and (full["n_folds"], full["stream_windows"], full["stream_hop"]) == (5, [10.0, 5.0], 0.5)
    # Today's peers are off unless asked for, so a default run's metrics are the ones it had.
    assert (full["peers"], full["peer_length"], full["minirocket_kernels"], full["cnn_epochs"]) == ([], 256, 10_000, 60)
    changed = {k: v for k, v in quick.items() if full[k] != v}
    assert changed == {
        "detector_models": ["logistic"],
        "n_folds": 3,
        "stream_windows": [10.0],
        "stream_hop": 1.0,
        "stream_thresholds": [0.5],
    }
    config = exp.make_config(TINY, quick=True, seed=5)
    assert isinstance(config, KoonceConfig) and config.n_neighbors == 8 and config.stream_windows == [10.0, 5.0]
    # The detectors' and the streaming evaluation's folds follow the run's seed.
    assert _fold_seed(config) != _fold_seed(exp.make_config(TINY, quick=True, seed=6))
    with pytest.raises(SensorimotorError, match="n_folds=1"):
        exp.make_config({"n_folds": 1})
