"""The sinapov2016 experiment on a tiny synthetic dataset whose contexts order the objects."""

from __future__ import annotations

import json
import shutil
from collections.abc import Callable
from pathlib import Path
from typing import Any

import numpy as np
import pyarrow.parquet as pq
import pytest

from sensorimotor.data.dataset import Dataset
from sensorimotor.data.records import DatasetInfo, Interaction, ObjectInfo, Quantity, Signal
from sensorimotor.data.store import save_dataset
from sensorimotor.errors import InvalidOptionError, SensorimotorError
from sensorimotor.experiments.base import get_experiment
from sensorimotor.experiments.runner import run_experiment
from sensorimotor.experiments.sinapov2016 import (
    RUNS_PER_UNIT,
    Sinapov2016Config,
    Sinapov2016Experiment,
    insertion_model_sets,
    paper_threshold,
)

TINY = {
    "series_length": 4,
    "n_positive": 8,
    "n_negative": 8,
    "n_folds": 2,
    "n_runs": 2,
    "n_sweep_runs": 1,
    "sweep_factors": [0.0, 1.0],
    "k": 3,
    "n_insertion_tasks": 6,
    "n_insertion_models": 2,
    "test_lengths": [3],
    "n_length_runs": 1,
    "chain_seed_pairs": 1,
}


#: Timings differ from run to run; every other metric must not.
TIMINGS = ("summary_seconds", "unit_seconds", "discovery_seconds")


def stripped(metrics: dict[str, object]) -> str:
    """The metrics but their timings, as canonical JSON."""
    return json.dumps({k: v for k, v in metrics.items() if k not in TIMINGS}, sort_keys=True, default=str)


def ordered_dataset(seed: int = 0) -> Dataset:
    """12 objects; lift torque follows weight, press audio features follow height, grasp fingers are noise."""
    rng = np.random.default_rng(seed)
    weights = rng.permutation(np.linspace(50, 950, 12))
    heights = rng.permutation(np.linspace(40, 300, 12))
    objects = [
        ObjectInfo(f"o{i}", f"c{i % 3}", {"weight": Quantity(float(w), "g"), "height": Quantity(float(h), "mm")})
        for i, (w, h) in enumerate(zip(weights, heights, strict=True))
    ]
    ch = ("j1", "j2")
    items = []
    for o, w, h in zip(objects, weights, heights, strict=True):
        for t in range(1, 4):
            ramp = np.linspace(0, 1, 30)[:, None]
            torque = ramp * (w / 100.0) + 0.05 * rng.normal(size=(30, 2))
            fingers = rng.normal(size=(30, 2))
            items.append(
                Interaction(
                    f"{o.name}/lift/{t}",
                    o.name,
                    "lift",
                    t,
                    {
                        "torque": Signal(torque, 500.0, ch, ("N*m",) * 2),
                        "fingers": Signal(fingers, 500.0, ch, ("m",) * 2),
                    },
                )
            )
            items.append(
                Interaction(
                    f"{o.name}/press/{t}", o.name, "press", t, {},
                    {"audio": np.array([h / 50.0, 1.0]) + 0.02 * rng.normal(size=2)},
                )
            )  # fmt: skip
    return Dataset.from_interactions(items, objects, info=DatasetInfo(name="ordered-synthetic"))


@pytest.fixture(scope="module")
def dataset_dir(tmp_path_factory: pytest.TempPathFactory) -> Path:
    return save_dataset(ordered_dataset(), tmp_path_factory.mktemp("sin16") / "ds")


def test_thresholds_convert_to_the_data_units() -> None:
    assert paper_threshold("weight", "g") == 50.0
    assert paper_threshold("weight", "oz") == pytest.approx(1.7637, rel=1e-4)
    assert paper_threshold("height", "in") == pytest.approx(50 / 25.4)
    assert paper_threshold("width", "m") == pytest.approx(0.015)
    assert paper_threshold("weight", "mm") is None and paper_threshold("volume", "l") is None


def test_runs_every_figure_resumes_and_writes_the_report(
    dataset_dir: Path,
    tmp_path: Path,
    headline_check: Callable[..., list[Any]],
    report_pieces_check: Callable[..., None],
) -> None:
    res = run_experiment("sinapov2016", dataset_dir, tmp_path / "a", scheduler="serial", overrides=TINY, seed=1)
    m = res.metrics
    (head,) = headline_check(tmp_path / "a")
    report_pieces_check(tmp_path / "a", absent=[])
    assert [r[0] for r in head.rows] == ["weight", "height"]
    # fingers only with grasp (the dataset has none), so lift/torque and press/audio are the contexts
    assert m["contexts"] == ["lift/torque", "press/audio"]
    assert m["concepts"] == ["weight", "height"] and m["thresholds"] == {"weight": 50.0, "height": 50.0}
    rec = m["order_recognition"]
    assert set(rec) == {"weight", "height"} and all(set(r) == {"knn", "svm", "tree"} for r in rec.values())
    assert all(0 <= v <= 1 for r in rec.values() for v in r.values())
    # each concept has one context that orders by it: the tree uses it, and the orders follow the property
    assert rec["weight"]["tree"] >= 0.8 and rec["height"]["tree"] >= 0.8
    assert list(m["tree_contexts"]["weight"]["root"]) == ["lift/torque"]
    assert list(m["tree_contexts"]["height"]["root"]) == ["press/audio"]
    for method in ("structural", "spectral"):
        assert abs(m["spearman_by_context"][method]["lift/torque"]["weight"]) > 0.9
        assert abs(m["spearman_by_context"][method]["press/audio"]["height"]) > 0.9
    assert set(m["order_recognition_by_method"]) == {"structural", "spectral"}
    # Fig. 6: 6 tasks per concept, errors 0..3
    for mode in ("insertion_error_histogram", "insertion_error_histogram_given_concept"):
        assert all(len(h) == 4 and sum(h) == 6 for h in m[mode].values())
    assert set(m["insertion_within_one"]) == {"weight", "height"}
    by_method = m["insertion_within_one_by_method"]
    assert set(by_method) == {"structural", "spectral"}
    assert by_method["structural"]["any"] == m["insertion_within_one"]
    # Fig. 5 and other lengths
    assert [r["factor"] for r in m["threshold_sweep"]["weight"]] == [0.0, 1.0]
    assert set(m["recognition_by_length"]["weight"]) == {"3", "4"} == set(m["recognition_by_length_raw"]["weight"])
    # Fig. 4: the best context per concept with its clusters' means
    ex = m["example_orders"]["weight"]
    assert ex["context"] == "lift/torque" and len(ex["clusters"]) == len(ex["means"])
    assert sorted(o for c in ex["clusters"] for o in c) == sorted(f"o{i}" for i in range(12))
    assert res.reference["order_recognition"]["weight"]["tree"] == 96.67
    assert any("Kemp-Tenenbaum" in d for d in res.deviations)

    from sensorimotor.report import write_report

    html = write_report(tmp_path / "a").read_text()
    for text in ("Table 1", "Fig. 4", "Fig. 5", "Fig. 6", "96.67", "spectral"):
        assert text in html
    # Words, not a Python dict: "weight 50 g, width 15 mm", and the thresholds set by hand the same way.
    assert "thresholds are weight 50 g, width 15 mm, height 50 mm." in html and "{&#x27;" not in html
    experiment = get_experiment("sinapov2016")
    by_hand = experiment.make_config({"thresholds": {"weight": 50, "height": 40.5}}, quick=False, seed=0)
    assert "Thresholds set by hand: weight 50, height 40.5." in experiment.deviations(by_hand)
    assert (tmp_path / "a" / "figures" / "threshold_sweep.png").is_file()

    # resumable and reproducible: a second run from the checkpoints gives the same metrics
    again = run_experiment("sinapov2016", dataset_dir, tmp_path / "a", scheduler="serial", overrides=TINY, seed=1)
    assert again.timing.units_resumed == again.timing.units == len(list((tmp_path / "a" / "checkpoints").iterdir()))
    assert stripped(again.metrics) == stripped(m)
    other = run_experiment("sinapov2016", dataset_dir, tmp_path / "b", scheduler="serial", overrides=TINY, seed=2)
    assert other.metrics["order_recognition_by_method"] != m["order_recognition_by_method"]


def test_bad_options_are_reported(dataset_dir: Path, tmp_path: Path) -> None:
    with pytest.raises(SensorimotorError, match="lower thresholds"):
        run_experiment("sinapov2016", dataset_dir, tmp_path / "x", scheduler="serial",
                       overrides=dict(TINY, thresholds={"weight": 500.0}))  # fmt: skip
    with pytest.raises(SensorimotorError, match="concepts"):
        run_experiment("sinapov2016", dataset_dir, tmp_path / "y", scheduler="serial",
                       overrides=dict(TINY, concepts=["colour"]))  # fmt: skip
    with pytest.raises(SensorimotorError, match="main_method"):
        run_experiment("sinapov2016", dataset_dir, tmp_path / "z", scheduler="serial",
                       overrides=dict(TINY, methods=["spectral"]))  # fmt: skip


# -- the configuration and the units ---------------------------------------------------------
def test_config_keeps_the_option_names_defaults_and_quick_defaults() -> None:
    full, quick = Sinapov2016Config.defaults(), Sinapov2016Config.defaults(quick=True)
    assert (full["n_runs"], full["n_sweep_runs"], full["n_insertion_tasks"], full["n_insertion_models"]) == (
        100,
        20,
        500,
        5,
    )
    assert (quick["n_runs"], quick["n_sweep_runs"], quick["n_insertion_tasks"], quick["n_insertion_models"]) == (
        3,
        2,
        20,
        2,
    )
    assert full["only_in"] == {"fingers": ["grasp"]} and full["methods"] == ["structural", "spectral"]
    assert {k for k in full if full[k] != quick[k]} == {
        "n_runs", "n_sweep_runs", "n_insertion_tasks", "n_insertion_models", "n_length_runs",
        "chain_seed_pairs", "chain_reversal_passes",
    }  # fmt: skip
    assert all(row["help"] for row in Sinapov2016Config.describe())
    exp = get_experiment("sinapov2016")
    assert exp.make_config(TINY, seed=3).k == 3 and exp.make_config({}, seed=3).seed == 3
    # values that must agree are one line before any data is read
    with pytest.raises(InvalidOptionError, match="main_method"):
        exp.make_config({"methods": ["spectral"]})
    with pytest.raises(SensorimotorError, match="'tree' is needed"):
        exp.make_config({"classifiers": ["knn"]})
    with pytest.raises(SensorimotorError, match="n_negative=3: expected at least n_folds=5"):
        exp.make_config({"n_negative": 3})
    with pytest.raises(SensorimotorError, match="n_bins"):
        exp.make_config({"n_bins": 0})


def test_insertion_tasks_are_split_over_the_model_sets() -> None:
    assert insertion_model_sets(7, 3) == [(0, 0, 3), (1, 3, 2), (2, 5, 2)]
    assert insertion_model_sets(2, 5) == [(0, 0, 1), (1, 1, 1)]  # sets without a task are left out
    assert sum(n for _, _, n in insertion_model_sets(500, 5)) == 500


def test_summary_phase_units_need_every_order_unit() -> None:
    exp = Sinapov2016Experiment()
    config = exp.make_config(dict(TINY, n_runs=2 * RUNS_PER_UNIT + 3, sweep_factors=[0.0, 0.5, 1.0]))
    units = exp.units(ordered_dataset(), config)
    orders = [u for u in units if u.key.startswith("order-")]
    assert [u.key for u in orders] == ["order-lift-torque", "order-press-audio"]
    assert all(not u.needs for u in orders) and units[: len(orders)] == orders
    rest = units[len(orders) :]
    assert all(u.needs == ("order-lift-torque", "order-press-audio") for u in rest)
    kinds = [u.params["kind"] for u in rest]
    assert set(kinds) == {"properties", "recognition", "sweep", "insertion", "length"}
    # per concept: the runs in chunks, one unit per threshold, model set and test length
    per_concept = {"recognition": 3, "sweep": 3, "insertion": 2, "length": 1}
    for c in ("weight", "height"):
        for kind, n in per_concept.items():
            assert sum(u.params["kind"] == kind and u.params.get("concept") == c for u in rest) == n
    chunks = [(u.params["start"], u.params["stop"]) for u in rest if u.key.startswith("recognition-weight")]
    assert chunks == [
        (0, RUNS_PER_UNIT),
        (RUNS_PER_UNIT, 2 * RUNS_PER_UNIT),
        (2 * RUNS_PER_UNIT, 2 * RUNS_PER_UNIT + 3),
    ]
    assert len({u.key for u in units}) == len(units)


# -- the same metrics on every backend, and after a resume ------------------------------------
@pytest.fixture(scope="module")
def serial_run(
    dataset_dir: Path, tmp_path_factory: pytest.TempPathFactory
) -> tuple[Path, str, dict[str, list[object]]]:
    """A serial run: its directory, its metrics (stripped) and its predictions."""
    out = tmp_path_factory.mktemp("sin16-serial") / "run"
    res = run_experiment("sinapov2016", dataset_dir, out, scheduler="serial", overrides=TINY, seed=4)
    return out, stripped(res.metrics), pq.read_table(out / "predictions.parquet").to_pydict()


def test_two_worker_processes_give_the_serial_metrics(
    dataset_dir: Path, tmp_path: Path, serial_run: tuple[Path, str, dict[str, list[object]]]
) -> None:
    _, metrics, predictions = serial_run
    res = run_experiment("sinapov2016", dataset_dir, tmp_path / "p", workers=2, overrides=TINY, seed=4)
    assert res.timing.backend.startswith("processes") and res.timing.workers == 2
    assert stripped(res.metrics) == metrics
    assert pq.read_table(tmp_path / "p" / "predictions.parquet").to_pydict() == predictions


def test_lost_grounding_checkpoints_are_recomputed_to_the_same_metrics(
    dataset_dir: Path, tmp_path: Path, serial_run: tuple[Path, str, dict[str, list[object]]]
) -> None:
    source, metrics, predictions = serial_run
    out = tmp_path / "r"
    shutil.copytree(source, out)
    lost = ["properties", "recognition-weight-runs0-1", "sweep-height-1", "insertion-weight-0", "length-height-0"]
    for key in lost:
        (out / "checkpoints" / f"{key}.npz").unlink()
    res = run_experiment("sinapov2016", dataset_dir, out, scheduler="serial", overrides=TINY, seed=4)
    assert res.timing.units_resumed == res.timing.units - len(lost)
    assert stripped(res.metrics) == metrics
    assert pq.read_table(out / "predictions.parquet").to_pydict() == predictions


def test_a_run_killed_among_the_grounding_units_resumes_to_the_same_metrics(
    dataset_dir: Path,
    tmp_path: Path,
    serial_run: tuple[Path, str, dict[str, list[object]]],
    monkeypatch: pytest.MonkeyPatch,
) -> None:
    _, metrics, _ = serial_run
    out = tmp_path / "k"

    def killed(*args: object, **kwargs: object) -> None:
        raise KeyboardInterrupt  # as a Ctrl-C in the middle of the run

    with monkeypatch.context() as patch:
        patch.setattr(Sinapov2016Experiment, "_run_insertion", killed)
        with pytest.raises(KeyboardInterrupt):
            run_experiment("sinapov2016", dataset_dir, out, scheduler="serial", overrides=TINY, seed=4)
    done = {p.stem for p in (out / "checkpoints").iterdir()}
    assert {"order-lift-torque", "order-press-audio", "properties"} <= done
    assert not any(k.startswith("insertion-") for k in done)
    res = run_experiment("sinapov2016", dataset_dir, out, scheduler="serial", overrides=TINY, seed=4)
    assert res.timing.units_resumed == len(done) < res.timing.units
    assert stripped(res.metrics) == metrics

