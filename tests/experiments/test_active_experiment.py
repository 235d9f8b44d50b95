"""The ``active`` experiment: queries, costs, policies and stopping on recorded data."""

from __future__ import annotations

import json
from collections.abc import Callable
from pathlib import Path
from typing import Any

import numpy as np
import pytest

from sensorimotor.data import Dataset, build_dataset
from sensorimotor.errors import DataRequirementError, SensorimotorError
from sensorimotor.experiments.metrics import check_metrics
from sensorimotor.experiments.metrics.active import ActiveMetrics
from sensorimotor.experiments.runner import run_experiment
from sensorimotor.report.sections_active import active_sections
from sensorimotor.report.types import ReportInput
from sensorimotor.tasks.active import POLICIES

#: behaviour -> (duration in s, how far apart the objects' feature centres are)
BEHAVIORS = {"tap": (1.0, 4.0), "squeeze": (5.0, 8.0), "wave": (1.0, 0.0)}


def _dataset(out: Path | None = None, *, n_objects: int = 9, n_trials: int = 4, seed: int = 0) -> Dataset:
    """Objects of three categories (3 each), three behaviours: cheap and telling, slow and telling, cheap and blind."""
    rng = np.random.default_rng(seed)
    objects = {f"o{i}": {"category": f"c{i % 3}", "weight": float(10 * (i + 1))} for i in range(n_objects)}
    items: list[dict[str, Any]] = []
    for b, (duration, spread) in BEHAVIORS.items():
        centres = spread * rng.normal(size=(n_objects, 5))
        for i, name in enumerate(objects):
            for t in range(1, n_trials + 1):
                start = 100.0 * t
                items.append(
                    {
                        "object": name,
                        "behavior": b,
                        "trial": t,
                        "start": start,
                        "end": start + duration * (1 + 0.1 * rng.random()),
                        "features": {"haptic": centres[i] + rng.normal(size=5)},
                    }
                )
    return build_dataset(objects, items, property_units={"weight": "g"}, name="toy", out=out)


@pytest.fixture(scope="module")
def stored(tmp_path_factory: pytest.TempPathFactory) -> Path:
    path = tmp_path_factory.mktemp("active") / "ds"
    _dataset(path)
    return path


def _run(stored: Path, out: Path, **overrides: Any) -> dict[str, Any]:
    r = run_experiment("active", stored, out, overrides=overrides, scheduler="serial", show_progress=False)
    return dict(r.metrics)


def test_object_query_costs_and_policies(
    stored: Path, tmp_path: Path, headline_check: Callable[..., list[Any]], report_pieces_check: Callable[..., None]
) -> None:
    m = _run(stored, tmp_path / "r", query="object", confidence=0.5)
    (head,) = headline_check(tmp_path / "r")
    report_pieces_check(tmp_path / "r")
    assert [r[0] for r in head.rows] == list(POLICIES)
    assert set(m["accuracy_at_stop"]) == set(POLICIES) == set(m["cost_to_decision"]) == set(m["accuracy_by_cost"])
    assert m["cost_source"].startswith("mean recorded duration")
    assert m["costs"]["squeeze"] == pytest.approx(5.25, abs=0.3) and m["costs"]["tap"] == pytest.approx(1.05, abs=0.1)
    total = sum(m["costs"].values())
    assert m["cost_to_decision"]["all"] == pytest.approx(total)
    # The cheap telling behaviour goes first; the blind one is never worth its cost first.
    assert m["first_behavior"]["info-gain-per-cost"].get("tap", 0) > 0.9
    assert m["first_behavior"]["greedy-entropy"].get("squeeze", 0) > 0.9
    assert m["cost_to_decision"]["info-gain-per-cost"] < 0.5 * total
    assert m["cost_to_decision"]["info-gain-per-cost"] < m["cost_to_decision"]["greedy-entropy"]
    assert m["accuracy_at_stop"]["info-gain-per-cost"] >= m["accuracy_at_stop"]["all"] - 0.1
    curve = m["accuracy_by_cost"]["info-gain-per-cost"]
    assert curve[0][0] == 0.0 and curve[-1][0] == pytest.approx(total)
    assert m["n_items"] == 9 * 4 and m["chance"] == pytest.approx(1 / 9)


def test_category_and_property_queries_use_object_folds(stored: Path, tmp_path: Path) -> None:
    m = _run(stored, tmp_path / "c", query="category")
    assert m["classes"] == ["c0", "c1", "c2"] and m["n_folds"] == 3 and m["n_items"] == 9 * 4
    w = _run(stored, tmp_path / "w", query="property:weight", buckets=3)
    assert w["classes"] == ["weight:high", "weight:low", "weight:medium"]


def test_costs_csv_and_budget(stored: Path, tmp_path: Path) -> None:
    costs = tmp_path / "costs.csv"
    costs.write_text("behavior,cost\ntap,2\nsqueeze,1\nwave,1\n")
    m = _run(stored, tmp_path / "r", query="object", costs=str(costs), budget=1.0, confidence=1.0)
    assert m["costs"] == {"tap": 2.0, "squeeze": 1.0, "wave": 1.0} and m["cost_source"] == "costs CSV"
    assert m["cost_to_decision"]["info-gain-per-cost"] <= 1.0 and m["cost_to_decision"]["all"] == 4.0
    bad = tmp_path / "bad.csv"
    bad.write_text("behavior,cost\ntap,2\n")
    with pytest.raises(SensorimotorError, match=r"bad.csv: expected a cost for every behaviour used; missing"):
        _run(stored, tmp_path / "r2", query="object", costs=str(bad))


def test_serial_and_two_workers_agree(stored: Path, tmp_path: Path) -> None:
    a = _run(stored, tmp_path / "a", query="category")
    b = run_experiment(
        "active", stored, tmp_path / "b", overrides={"query": "category"}, workers=2, show_progress=False
    ).metrics
    assert json.dumps(a, sort_keys=True) == json.dumps(dict(b), sort_keys=True)


@pytest.mark.parametrize(
    ("overrides", "match"),
    [
        ({"query": "property:colour"}, r"query='property:colour'"),
        ({"query": "word:heavy"}, r"every object has the answer \['no'\]"),
        ({"query": "category", "behaviors": ["tap"]}, r"needs two behaviours"),
        ({"query": "property:weight", "buckets": 4}, r"need 3 objects per answer"),
    ],
)
def test_requirements(stored: Path, tmp_path: Path, overrides: dict[str, Any], match: str) -> None:
    with pytest.raises(DataRequirementError, match=match):
        _run(stored, tmp_path / "r", **overrides)
    assert not (tmp_path / "r").exists()


def test_report_sections(stored: Path, tmp_path: Path) -> None:
    m = _run(stored, tmp_path / "r", query="object")
    check_metrics(ActiveMetrics, m)
    sections = active_sections(ReportInput(metrics=m, data={"name": "toy"}))
    assert [s.title for s in sections] == ["Summary", "Calibration", "First behaviour"]
    table = sections[0].tables[0]
    assert [row[0] for row in table.rows] == list(POLICIES)
    assert [f.name for f in sections[0].figures] == ["accuracy_by_cost", "accuracy_within_budget"]
    assert all(f.png.startswith(b"\x89PNG") for f in sections[0].figures)
    # Told a budget, no policy spends more than it.
    for curve in m["accuracy_within_budget"].values():
        assert all(spent <= budget + 1e-9 for budget, _, spent in curve)
    # The calibration section: each policy's ECE at its stop as results.json has it, and its diagram.
    cal = sections[1]
    assert [row[0] for row in cal.tables[0].rows] == list(POLICIES)
    assert [row[3] for row in cal.tables[0].rows] == [f"{100 * m['ece_at_stop'][p]:.1f}" for p in POLICIES]
    assert [f.name for f in cal.figures] == ["reliability_at_stop"] and cal.figures[0].png.startswith(b"\x89PNG")
    assert len(m["temperatures"]) == 4 and m["temperatures"][0] == 1.0
    assert set(m["selected_params"]) and all(set(v) == {"C"} for f in m["selected_params"].values() for v in f.values())


def test_calibration_none_keeps_the_fused_belief(stored: Path, tmp_path: Path) -> None:
    cal = _run(stored, tmp_path / "t", query="object", calibration="temperature", C=1.0)
    raw = _run(stored, tmp_path / "n", query="object", calibration="none", C=1.0)
    assert raw["temperatures"] == [1.0] * 4 and raw["selected_params"] == {} == cal["selected_params"]
    # The same answers after every behaviour (calibration moves no arg-max), read at other stops.
    assert cal["accuracy_by_cost"]["all"] == raw["accuracy_by_cost"]["all"]
    assert set(cal["ece_at_stop"]) == set(raw["ece_at_stop"]) == set(POLICIES)


def test_a_dataset_of_one_behaviour_is_refused(tmp_path: Path) -> None:
    rng = np.random.default_rng(0)
    items = [{"object": f"o{i}", "behavior": "grasp", "features": {"f": rng.normal(size=3)}} for i in range(3)] * 3
    build_dataset({f"o{i}": {"category": "c"} for i in range(3)}, items, out=tmp_path / "ds")
    with pytest.raises(DataRequirementError, match=r"the dataset has one behaviour \(grasp\)"):
        _run(tmp_path / "ds", tmp_path / "r", query="object")
