import importlib.util
from collections.abc import Callable
from pathlib import Path
from typing import Any

import numpy as np
import pytest

from sensorimotor.data.store import save_dataset
from sensorimotor.data.synthetic import make_synthetic_dataset
from sensorimotor.errors import SensorimotorError
from sensorimotor.experiments.runner import run_experiment
from sensorimotor.experiments.tatiya2019 import parse_projection
from sensorimotor.tasks.transfer import ContextTable, KernelRidgeProjector, object_folds, paired_rows

needs_torch = pytest.mark.skipif(importlib.util.find_spec("torch") is None, reason="the torch extra is not installed")

TINY = {
    "modalities": ["audio"],
    "hidden": [16],
    "code_size": 8,
    "epochs": 30,
    "learning_rate": 1e-2,
    "n_held_out": 2,
    "repetitions": 2,
    "projections": ["lift-audio->shake-audio"],
    "shared_counts": [1, 4],
    "sweep_projection": "lift-audio->shake-audio",
}


@pytest.fixture(scope="module")
def dataset_dir(tmp_path_factory: pytest.TempPathFactory) -> Path:
    d = make_synthetic_dataset(
        n_categories=6, objects_per_category=3, behaviors=("lift", "shake"), n_trials=3, streams=False, seed=4
    )
    return save_dataset(d, tmp_path_factory.mktemp("tr") / "ds")


def test_projection_names() -> None:
    assert parse_projection("lift_slow-haptic->tap-audio") == (("lift_slow", "haptic"), ("tap", "audio"))
    with pytest.raises(SensorimotorError, match="expected"):
        parse_projection("lift")


def test_pairs_and_folds(dataset_dir: Path) -> None:
    from sensorimotor.data.store import open_dataset

    d = open_dataset(dataset_dir)
    s, t = ContextTable.of(d, "lift", "audio"), ContextTable.of(d, "shake", "audio")
    src, tgt = paired_rows(s, t, ["c0_o0", "c0_o1"])
    assert src.size == 2 * 3 * 3 and (s.objects[src] == t.objects[tgt]).all()
    folds = object_folds(t.objects, t.categories)
    assert len(folds) == 3 and all(len(f) == 6 for f in folds)
    krr = KernelRidgeProjector().fit_pairs(s.X, t.X, src, tgt)
    assert krr.predict(s.X[:4]).shape == (4, t.X.shape[1])


@needs_torch
def test_runs_projections_and_shared_sweep(
    dataset_dir: Path,
    tmp_path: Path,
    headline_check: Callable[..., list[Any]],
    report_pieces_check: Callable[..., None],
) -> None:
    res = run_experiment("tatiya2019", dataset_dir, tmp_path / "a", scheduler="serial", overrides=TINY, seed=1)
    (p,) = res.metrics["projections"]
    # The headline's per-method means over projections (one projection here: the values themselves).
    means = [100 * np.mean([e[k]["mean"] for e in entries]) for entries in res.metrics["by_method"].values()
             for k in ("accuracy_projected", "accuracy_delta")]  # fmt: skip
    (head,) = headline_check(tmp_path / "a", derived=[*means, len(res.metrics["projections"])])
    assert [r[0] for r in head.rows] == list(res.metrics["by_method"])
    assert (p["source"], p["target"]) == ("lift-audio", "shake-audio")
    for key in ("accuracy_truth", "accuracy_projected", "accuracy_delta", "rmse"):
        assert len(p[key]["values"]) == 2
    delta = np.array(p["accuracy_truth"]["values"]) - np.array(p["accuracy_projected"]["values"])
    assert np.allclose(delta, p["accuracy_delta"]["values"])
    assert set(res.metrics["by_method"]) == {
        "encoder-decoder/svm",
        "encoder-decoder/knn",
        "kernel-ridge/svm",
        "kernel-ridge/knn",
    }
    from sensorimotor.report import write_report

    html = write_report(tmp_path / "a").read_text()
    assert "minimum-delta" in html and "kernel-ridge" in html and "Fig. 5" in html
    # One projection (too few for Fig. 8's fit), no checkpoints; the sweep's pieces are the other mode's.
    sweep_pieces = ["shared_sweep_table", "shared_sweep_figure"]
    report_pieces_check(
        tmp_path / "a", absent=[*sweep_pieces, "rmse_figure", "training_length_table", "training_length_figure"]
    )
    pca = res.metrics["pca"]
    assert len(pca["real"]) == len(pca["real_labels"]) == 2 * 3 * 3 and len(pca["real"][0]) == 2
    again = run_experiment("tatiya2019", dataset_dir, tmp_path / "b", scheduler="serial", overrides=TINY, seed=1)
    assert again.metrics["projections"] == res.metrics["projections"]
    sweep = run_experiment(
        "tatiya2019",
        dataset_dir,
        tmp_path / "c",
        scheduler="serial",
        overrides=dict(TINY, mode="shared-sweep", sweep_projection="lift-audio->shake-audio", repetitions=1),
        seed=1,
    )
    assert list(sweep.metrics["shared_sweep"]) == ["1", "4"]
    assert "Fig. 6" in write_report(tmp_path / "c").read_text()
    projection_pieces = ["top_projections_table", "authors_top_table", "delta_heatmaps", "rmse_figure", "pca_figure"]
    later = ["training_length_table", "training_length_figure", "concatenated_table"]
    report_pieces_check(tmp_path / "c", absent=[*projection_pieces, *later])


@needs_torch
def test_bad_configuration(dataset_dir: Path, tmp_path: Path) -> None:
    with pytest.raises(SensorimotorError, match="not in the dataset"):
        run_experiment(
            "tatiya2019",
            dataset_dir,
            tmp_path / "x",
            scheduler="serial",
            overrides=dict(TINY, projections=["tap-audio->lift-audio"]),
        )
    with pytest.raises(SensorimotorError, match="shared_counts"):
        run_experiment(
            "tatiya2019", dataset_dir, tmp_path / "y", scheduler="serial", overrides=dict(TINY, shared_counts=[9])
        )


@needs_torch
def test_mean_target_pairing_collapses_the_pairs(dataset_dir: Path, tmp_path: Path) -> None:
    from sensorimotor.data.store import open_dataset
    from sensorimotor.tasks.transfer import mean_target_rows

    d = open_dataset(dataset_dir)
    s, t = ContextTable.of(d, "lift", "audio"), ContextTable.of(d, "shake", "audio")
    src, tgt = paired_rows(s, t, ["c0_o0"])
    rows, mean = mean_target_rows(t.X, src, tgt)
    assert rows.size == 3 and np.allclose(mean, t.X[t.objects == "c0_o0"].mean(axis=0))
    res = run_experiment(
        "tatiya2019", dataset_dir, tmp_path / "m", scheduler="serial", overrides=dict(TINY, pairing="mean-target")
    )
    assert len(res.metrics["projections"]) == 1
    with pytest.raises(SensorimotorError, match="pairing"):
        run_experiment("tatiya2019", dataset_dir, tmp_path / "n", scheduler="serial", overrides=dict(TINY, pairing="x"))


def test_concatenated_sources_table() -> None:
    a = ContextTable(
        np.arange(6.0).reshape(3, 2),
        np.array(["o1", "o1", "o2"], dtype=object),
        np.array(["c"] * 3),
        np.array([0, 1, 0]),
    )
    b = ContextTable(
        np.array([[10.0], [11.0], [12.0]]),
        np.array(["o2", "o1", "o1"], dtype=object),
        np.array(["c"] * 3),
        np.array([0, 0, 2]),
    )
    c = ContextTable.concatenate([a, b])
    # (o1, 0) and (o2, 0) are in both; (o1, 1) and (o1, 2) in one only
    assert c.objects.tolist() == ["o1", "o2"] and c.trials.tolist() == [0, 0]
    assert c.X.tolist() == [[0.0, 1.0, 11.0], [4.0, 5.0, 10.0]]
    with pytest.raises(SensorimotorError, match="no source contexts"):
        ContextTable.concatenate([])


@needs_torch
def test_concatenated_sources_and_checkpoints_in_the_sweep(dataset_dir: Path, tmp_path: Path) -> None:
    res = run_experiment(
        "tatiya2019",
        dataset_dir,
        tmp_path / "cc",
        scheduler="serial",
        overrides=dict(TINY, repetitions=1, checkpoints=[10], baselines=[]),
        seed=2,
    )
    (row,) = res.metrics["concatenated"]
    assert row["target"] == "shake-audio" and row["sources"] == ["lift-audio"]
    assert row["best_single"]["source"] == "lift-audio" and row["n_single_sources"] == 1
    # one source context: the concatenation is that context, trained from another seed
    assert len(row["concatenated"]["accuracy_delta"]["values"]) == 1
    assert {"encoder-decoder@10/svm", "encoder-decoder/svm"} <= set(res.metrics["by_method"])
    from sensorimotor.report import write_report

    html = write_report(tmp_path / "cc").read_text()
    assert "concatenated sources" in html and "Training length" in html
    with pytest.raises(SensorimotorError, match="checkpoints"):
        run_experiment(
            "tatiya2019", dataset_dir, tmp_path / "cd", scheduler="serial", overrides=dict(TINY, checkpoints=[30])
        )


def test_the_pca_is_a_unit_after_the_one_that_keeps_its_features(dataset_dir: Path) -> None:
    from sensorimotor.data.store import open_dataset
    from sensorimotor.experiments.base import UnitOutput
    from sensorimotor.experiments.tatiya2019 import PCA_UNIT, Tatiya2019Config, Tatiya2019Experiment

    d, exp = open_dataset(dataset_dir), Tatiya2019Experiment()
    config = exp.make_config(TINY)
    assert isinstance(config, Tatiya2019Config) and config.repetitions == 2
    units = exp.units(d, config)
    assert [u.key for u in units] == [
        "rep0-lift-audio",
        "rep0-concatenated-shake-audio",
        "rep1-lift-audio",
        "rep1-concatenated-shake-audio",
        PCA_UNIT,
    ]
    assert units[-1].needs == ("rep0-lift-audio",) and all(not u.needs for u in units[:-1])
    # No PCA without its projection, nor in the shared-category sweep.
    assert PCA_UNIT not in [u.key for u in exp.units(d, exp.make_config(dict(TINY, sweep_projection="x->y")))]
    assert PCA_UNIT not in [u.key for u in exp.units(d, exp.make_config(dict(TINY, mode="shared-sweep")))]
    rng = np.random.default_rng(0)
    kept = UnitOutput(
        arrays={
            "pca.real": rng.normal(size=(6, 4)),
            "pca.projected": rng.normal(size=(6, 4)),
            "pca.real_labels": np.array(["a", "b"] * 3),
            "pca.projected_labels": np.array(["a", "b"] * 3),
        }
    )
    pca = exp.run_unit(d, config, units[-1], 0, {"rep0-lift-audio": kept}).values
    assert pca["projection"] == "lift-audio->shake-audio" and np.shape(pca["real"]) == (6, 2)
    assert len(pca["explained_variance"]) == 2 and pca["real_labels"] == ["a", "b"] * 3
