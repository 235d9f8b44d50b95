"""Result records round-trip to JSON."""

from __future__ import annotations

import math

import pytest

from sensorimotor.errors import DataFormatError
from sensorimotor.evaluation import ExperimentResult, Spread, Timing


def test_spread() -> None:
    s = Spread.of([0.5, 0.7])
    assert s.mean == pytest.approx(0.6) and s.std == pytest.approx(0.1)
    assert Spread.from_json(s.to_json()) == s
    assert math.isnan(Spread.of([]).mean)


def _result() -> ExperimentResult:
    return ExperimentResult(
        experiment="x",
        version="0",
        config={"seed": 1, "list": (1, 2)},
        data={"name": "d"},
        metrics={"acc": Spread.of([1.0, 0.5]), "nan": float("nan"), "nested": {"a": Spread.of([0.1])}},
        timing=Timing("a", "b", 1.0, 3, 1, "serial", 1),
        deviations=("one",),
    )


def test_result_round_trip(tmp_path) -> None:
    r = _result()
    assert r.metrics["acc"] == {"mean": 0.75, "std": 0.25, "values": [1.0, 0.5]}
    assert r.metrics["nan"] is None  # NaN is not valid JSON: stored as null
    assert ExperimentResult.from_json(r.to_json()) == r
    path = r.save(tmp_path / "results.json")
    assert ExperimentResult.load(path) == r


def test_load_bad_file(tmp_path) -> None:
    (tmp_path / "r.json").write_text("{}")
    with pytest.raises(DataFormatError, match=r"results\.json"):
        ExperimentResult.load(tmp_path / "r.json")
