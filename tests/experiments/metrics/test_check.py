"""The metrics-contract checker: what it accepts, what it names, and where the runner and the report use it."""

from __future__ import annotations

import json
import shutil
from pathlib import Path
from typing import Literal, NotRequired, TypedDict

import pytest

from sensorimotor.data import save_dataset
from sensorimotor.data.synthetic import make_synthetic_dataset
from sensorimotor.errors import SensorimotorError
from sensorimotor.experiments.metrics import MetricsContractError, SpreadJSON, check_metrics, mismatches
from sensorimotor.experiments.recognition import RecognitionExperiment
from sensorimotor.experiments.runner import run_experiment
from sensorimotor.report import write_report


class Row(TypedDict):
    """A row of a table."""

    name: str
    count: int


class Demo(TypedDict):
    """A contract with one of every kind of field."""

    accuracy: float
    n: int
    ok: bool
    mode: Literal["a", "b"]
    spread: SpreadJSON
    rows: list[Row]
    by_context: dict[str, Row | None]
    pair: tuple[str, int]
    #: Only sometimes.
    extra: NotRequired[dict[str, float]]


def _valid() -> dict[str, object]:
    return {
        "accuracy": 0.5,
        "n": 3,
        "ok": True,
        "mode": "a",
        "spread": {"mean": 0.5, "std": None, "values": [0.5]},
        "rows": [{"name": "x", "count": 1}],
        "by_context": {"lift/audio": {"name": "y", "count": 2}, "drop/audio": None},
        "pair": ["p", 1],
    }


def test_a_valid_value_passes_with_and_without_a_not_required_key() -> None:
    check_metrics(Demo, _valid())
    check_metrics(Demo, _valid() | {"extra": {"k": 1.0}})
    # A float takes an int and null (a NaN in results.json); an int takes no float.
    check_metrics(Demo, _valid() | {"accuracy": 1, "spread": {"mean": None, "std": None, "values": []}})


@pytest.mark.parametrize(
    ("change", "named"),
    [
        ({"accuracy": "0.5"}, "accuracy: expected float, found str"),
        ({"n": 3.0}, "n: expected int, found float"),
        ({"n": True}, "n: expected int, found bool"),
        ({"ok": 1}, "ok: expected bool, found int"),
        ({"mode": "c"}, "mode: 'c' is not one of ('a', 'b')"),
        ({"rows": [{"name": "x"}]}, "rows[0].count: missing"),
        ({"rows": {"name": "x"}}, "rows: expected a list"),
        ({"by_context": {"b/m": {"name": "y", "count": 2, "size": 1}}}, "by_context.b/m.size: not declared"),
        ({"pair": ["p"]}, "pair: expected 2 items, found 1"),
        ({"extra": {"k": "v"}}, "extra.k: expected float, found str"),
        ({"renamed": 1}, "renamed: not declared in Demo"),
    ],
)
def test_each_mismatch_is_named_by_its_path(change: dict[str, object], named: str) -> None:
    with pytest.raises(MetricsContractError, match="do not follow Demo") as info:
        check_metrics(Demo, _valid() | change, where="demo's metrics")
    assert named in str(info.value) and str(info.value).startswith("demo's metrics")


def test_a_missing_key_and_the_count_of_the_rest() -> None:
    value = _valid()
    del value["n"]
    assert mismatches(Demo, value) == ["n: missing"]
    many = {f"k{i}": i for i in range(8)}
    with pytest.raises(MetricsContractError, match=r"\(and \d+ more\)"):
        check_metrics(Demo, many)


@pytest.fixture(scope="module")
def dataset(tmp_path_factory: pytest.TempPathFactory) -> Path:
    ds = make_synthetic_dataset(n_categories=2, objects_per_category=3, n_trials=4, noise=1.0, seed=4)
    return save_dataset(ds, tmp_path_factory.mktemp("data") / "ds")


def test_a_metric_renamed_in_summarize_fails_the_run_before_results_json(
    dataset: Path, tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    real = RecognitionExperiment.summarize

    def renamed(self, *args, **kwargs):  # type: ignore[no-untyped-def]
        summary = real(self, *args, **kwargs)
        metrics = dict(summary.metrics)
        metrics["accuracy_of_all_behaviors"] = metrics.pop("accuracy_all_behaviors")
        return type(summary)(metrics, summary.predictions)

    monkeypatch.setattr(RecognitionExperiment, "summarize", renamed)
    with pytest.raises(MetricsContractError) as info:
        run_experiment("recognition", dataset, tmp_path / "run", scheduler="serial", overrides={"target": "object"})
    text = str(info.value)
    assert "accuracy_all_behaviors: missing" in text and "accuracy_of_all_behaviors: not declared" in text
    assert not (tmp_path / "run" / "results.json").exists()


def test_the_report_refuses_a_results_json_that_breaks_the_contract_in_one_line(dataset: Path, tmp_path: Path) -> None:
    run = tmp_path / "run"
    run_experiment("recognition", dataset, run, scheduler="serial", overrides={"target": "object"})
    write_report(run)
    broken = tmp_path / "broken"
    shutil.copytree(run, broken)
    result = json.loads((broken / "results.json").read_text())
    result["metrics"]["accuracy_by_behaviour"] = result["metrics"].pop("accuracy_by_behavior")
    (broken / "results.json").write_text(json.dumps(result))
    with pytest.raises(SensorimotorError, match=r"results.json: the metrics do not follow RecognitionMetrics") as info:
        write_report(broken)
    assert "\n" not in str(info.value) and "accuracy_by_behavior: missing" in str(info.value)
