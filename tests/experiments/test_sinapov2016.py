"""The sinapov2016 experiment on a tiny synthetic dataset whose contexts order the objects."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest

from sensorimotor.data.dataset import Dataset
from sensorimotor.data.records import DatasetInfo, Interaction, ObjectInfo, Quantity, Signal
from sensorimotor.data.store import save_dataset
from sensorimotor.errors import SensorimotorError
from sensorimotor.experiments.runner import run_experiment
from sensorimotor.experiments.sinapov2016 import paper_threshold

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


def test_runs_every_figure_resumes_and_writes_the_report(dataset_dir: Path, tmp_path: Path) -> None:
    res = run_experiment("sinapov2016", dataset_dir, tmp_path / "a", scheduler="serial", overrides=TINY, seed=1)
    m = res.metrics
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
    assert (tmp_path / "a" / "figures" / "threshold_sweep.png").is_file()

    # resumable and reproducible: a second run from the checkpoints gives the same metrics
    again = run_experiment("sinapov2016", dataset_dir, tmp_path / "a", scheduler="serial", overrides=TINY, seed=1)
    assert again.timing.units_resumed == 2
    drop = ("summary_seconds", "unit_seconds", "discovery_seconds")
    strip = lambda d: json.dumps({k: v for k, v in d.items() if k not in drop}, sort_keys=True)  # noqa: E731
    assert strip(again.metrics) == strip(m)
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
