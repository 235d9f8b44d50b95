"""The benchmark experiment and its run over datasets: identical folds, backends agree, resumes, reasons."""

from __future__ import annotations

from collections.abc import Callable, Mapping
from pathlib import Path
from typing import Any

import pyarrow.parquet as pq
import pytest

from sensorimotor.data import save_dataset
from sensorimotor.data.synthetic import make_synthetic_dataset, make_synthetic_recordings
from sensorimotor.errors import DataRequirementError
from sensorimotor.evaluation.leaderboard import BenchmarkResult
from sensorimotor.experiments.benchmark_suite import LEADERBOARD_FILE, SuiteDataset, given_datasets, run_benchmark
from sensorimotor.experiments.runner import CHECKPOINT_DIR, PREDICTIONS_FILE, RESULTS_FILE, run_experiment

#: Three cheap methods, and one that reads streams (inapplicable on feature vectors).
METHODS = ["logreg", "knn", "default"]
OVERRIDES = {"methods": [*METHODS, "sinapov2011"]}
#: Wall times differ between runs; everything else must not.
TIME_KEYS = {"seconds", "seconds_prepare", "seconds_per_fold"}


def _without_times(metrics: Mapping[str, Any]) -> dict[str, Any]:
    return {k: (_without_times(v) if isinstance(v, Mapping) else v) for k, v in metrics.items() if k not in TIME_KEYS}


@pytest.fixture(scope="module")
def features(tmp_path_factory: pytest.TempPathFactory) -> Path:
    ds = make_synthetic_dataset(n_categories=2, objects_per_category=3, n_trials=3, streams=False, noise=1.0, seed=4)
    return save_dataset(ds, tmp_path_factory.mktemp("data") / "features")


@pytest.fixture(scope="module")
def recordings(tmp_path_factory: pytest.TempPathFactory) -> Path:
    ds = make_synthetic_recordings(n_objects=4, n_trials=3, seed=1)
    return save_dataset(ds, tmp_path_factory.mktemp("data") / "recordings")


@pytest.fixture(scope="module")
def serial_dir(tmp_path_factory: pytest.TempPathFactory) -> Path:
    return tmp_path_factory.mktemp("serial")


@pytest.fixture(scope="module")
def serial(features: Path, serial_dir: Path):
    return run_experiment("benchmark", features, serial_dir, scheduler="serial", overrides=OVERRIDES)


def test_methods_on_identical_folds(serial, serial_dir: Path, report_pieces_check: Callable[..., None]) -> None:
    m = serial.metrics
    report_pieces_check(serial_dir, absent=[])  # the methods' table, and the hyperparameters the classifiers chose
    assert m["target"] == "object" and m["n_folds"] == 3 and m["n_classes"] == 6
    for name in METHODS:
        v = m["methods"][name]
        assert v["status"] == "ran" and v["folds"] == [0, 1, 2], name
        assert len(v["accuracy"]["values"]) == 3 and 0 <= v["accuracy"]["mean"] <= 1
        assert 0 <= v["ece"]["mean"] <= 1 and v["seconds"] > 0
    # default is logreg with a temperature: the same predictions, another calibration
    assert m["methods"]["default"]["accuracy"] == m["methods"]["logreg"]["accuracy"]
    assert "ece_calibrated" in m["methods"]["default"] and "temperature" in m["methods"]["default"]
    assert serial.timing.units == 3 * 3  # a unit per (method, fold)


def test_every_method_tests_the_same_items_in_each_fold(serial, serial_dir: Path) -> None:
    table = pq.read_table(serial_dir / PREDICTIONS_FILE).to_pydict()
    tested: dict[str, set[tuple[int, str, int]]] = {}
    for method, fold, obj, trial in zip(table["method"], table["fold"], table["object"], table["trial"], strict=True):
        tested.setdefault(method, set()).add((fold, obj, trial))
    assert set(tested) == set(METHODS) and len({frozenset(v) for v in tested.values()}) == 1
    # fold k tests trial k + 1 of every object
    assert {(f, t) for f, _, t in tested["logreg"]} == {(0, 1), (1, 2), (2, 3)}


def test_an_inapplicable_method_is_listed_with_its_reason(serial) -> None:
    s = serial.metrics["methods"]["sinapov2011"]
    assert s["status"] == "inapplicable" and "raw streams" in s["reason"]


def test_processes_give_identical_metrics(serial, features: Path, tmp_path: Path) -> None:
    r = run_experiment("benchmark", features, tmp_path, workers=2, overrides=OVERRIDES)
    assert r.timing.backend == "processes"
    assert _without_times(r.metrics) == _without_times(serial.metrics)


def test_resume_after_a_partial_run(serial, features: Path, tmp_path: Path) -> None:
    run_experiment("benchmark", features, tmp_path, scheduler="serial", overrides=OVERRIDES)
    done = sorted((tmp_path / CHECKPOINT_DIR).glob("*.npz"))
    for p in done[::2]:  # as if the run had been killed with half its units done
        p.unlink()
    again = run_experiment("benchmark", features, tmp_path, scheduler="serial", overrides=OVERRIDES)
    assert again.timing.units_resumed == len(done) - len(done[::2])
    assert _without_times(again.metrics) == _without_times(serial.metrics)


def test_stream_methods_share_their_preparation(recordings: Path, tmp_path: Path) -> None:
    methods = ["logreg", "sinapov2011", "dtw-knn"]
    r = run_experiment("benchmark", recordings, tmp_path, scheduler="serial",
                       overrides={"methods": methods, "dtw_max_cells": 10.0})  # fmt: skip
    # dtw-knn's shared work finds the data too long for its budget: listed with the reason
    d = r.metrics["methods"]["dtw-knn"]
    assert d["status"] == "inapplicable" and "above dtw_max_cells=10" in d["reason"]
    s = r.metrics["methods"]["sinapov2011"]
    assert s["status"] == "ran" and s["fusion"] == "weighted" and s["seconds_prepare"] > 0
    assert set(s["contexts"]) == {"lift/torque", "lift/audio", "drop/torque", "drop/audio"}
    keys = {p.stem for p in (tmp_path / CHECKPOINT_DIR).glob("*.npz")}
    assert {"prep-sinapov2011-torque", "prep-sinapov2011-audio", "fold0-sinapov2011", "fold2-logreg"} <= keys
    # the stream contexts' binned features feed the per-context classifiers
    assert r.metrics["methods"]["logreg"]["contexts"] == s["contexts"]


def test_data_that_cannot_fold_is_refused_before_any_work(tmp_path: Path) -> None:
    one_trial = save_dataset(make_synthetic_dataset(n_trials=1, streams=False, seed=0), tmp_path / "one")
    with pytest.raises(DataRequirementError, match="the trial folds need at least 2 distinct trials"):
        run_experiment("benchmark", one_trial, tmp_path / "out", scheduler="serial")
    assert not (tmp_path / "out").exists()


def test_run_benchmark_over_two_datasets(features: Path, recordings: Path, tmp_path: Path) -> None:
    datasets = [*given_datasets([features, recordings]), SuiteDataset("absent", "nowhere", None, "not found")]
    bench = run_benchmark(datasets, tmp_path, methods=METHODS, quick=True, scheduler="serial")
    assert [d.name for d in bench.datasets] == ["synthetic", "synthetic-recordings", "absent"]
    assert [d.status for d in bench.datasets] == ["ran", "ran", "not run"]
    assert bench.cell("logreg", "absent").status == "not run"
    (test,) = [c.test for c in bench.comparisons]
    assert test.ran and test.methods == tuple(METHODS) and len(test.datasets) == 2
    assert BenchmarkResult.load(tmp_path / RESULTS_FILE).to_json() == bench.to_json()
    assert (tmp_path / LEADERBOARD_FILE).read_text().startswith("method,dataset,status,accuracy")
    assert (tmp_path / "synthetic" / RESULTS_FILE).is_file() and (tmp_path / "synthetic-recordings").is_dir()
    # a second run resumes every unit and gives the same table
    again = run_benchmark(datasets, tmp_path, methods=METHODS, quick=True, scheduler="serial")
    assert [c.accuracy for c in again.cells] == [c.accuracy for c in bench.cells]


def test_contexts_a_method_left_out_are_listed_and_the_method_still_ran() -> None:
    # A fold's "skipped" is the contexts it left out (a list) when the method ran: before, a
    # non-empty list marked the whole method inapplicable, with the list as its reason.
    from sensorimotor.experiments.base import UnitOutput
    from sensorimotor.experiments.benchmark import _method_metrics, _Plan

    fold = {"seconds": 0.5, "accuracy": 0.75, "ece": 0.1}
    outputs = {
        "fold0-logreg": UnitOutput({**fold, "skipped": ["drop/audio"]}),
        "fold1-logreg": UnitOutput({**fold, "skipped": []}),
    }
    plan = _Plan(setup=None, runs={"logreg": (("lift", "audio"),)}, folds={"logreg": (0, 1)}, skipped={})  # type: ignore[arg-type]
    m = _method_metrics("logreg", plan, outputs)
    assert m["status"] == "ran" and m.get("contexts_skipped") == ["drop/audio"]
    outputs["fold1-logreg"] = UnitOutput({"seconds": 0.0, "skipped": "its shared work cannot run here"})
    m = _method_metrics("logreg", plan, outputs)
    assert m["status"] == "inapplicable" and m["reason"] == "its shared work cannot run here"


def test_readiness_imports_no_extra_when_a_method_without_one_can_run(
    recordings: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    # `data info` asks whether the benchmark can run: a method that needs no extra settles it,
    # without importing torch or sktime (most of its time); with none such, the extras are tried.
    from sensorimotor.data import open_dataset
    from sensorimotor.experiments.requirements import experiment_readiness
    from sensorimotor.tasks import benchmark as methods

    tried: list[str] = []

    def recorded(name: str) -> object:
        tried.append(name)
        raise methods.MissingExtraError(f"{name} is not installed")

    monkeypatch.setattr(methods, "require", recorded)
    ds = open_dataset(recordings)
    (ready,) = experiment_readiness(ds, ["benchmark"])
    assert ready.runnable and tried == []
    from sensorimotor.experiments.base import get_experiment

    exp = get_experiment("benchmark")
    only_extras = [n for n in methods.METHODS if methods.METHODS.lookup(n).extras]
    problems = exp.data_problems(ds, exp.make_config({"methods": only_extras}))
    assert set(tried) >= {"peers", "torch"} and any("is not installed" in p.message for p in problems)
