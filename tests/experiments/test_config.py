"""Typed configurations: defaults, quick defaults, checks, unknown keys, description."""

from __future__ import annotations

import dataclasses
import json
from dataclasses import dataclass

import pytest

from sensorimotor.errors import InvalidOptionError, SensorimotorError
from sensorimotor.experiments.config import ExperimentConfig, option
from sensorimotor.experiments.options import integer, names, number


@dataclass(frozen=True)
class Toy(ExperimentConfig):
    k: int = option(3, "neighbours per query", integer(1), quick=1)
    C: float = option(1.0, "regularisation", number(0, closed="neither"))
    behaviors: list[str] | None = option(None, "behaviours (None: all)", names(none=True))
    sweep: list[str] = option(["a", "b"], "a list default")


def test_defaults_and_quick() -> None:
    assert Toy.defaults() == {"k": 3, "C": 1.0, "behaviors": None, "sweep": ["a", "b"]}
    assert Toy.defaults(quick=True)["k"] == 1
    cfg = Toy.from_mapping({}, quick=True, seed=7)
    assert (cfg.k, cfg.seed, cfg.quick) == (1, 7, True)


def test_mutable_defaults_are_not_shared() -> None:
    a, b = Toy.from_mapping({}), Toy.from_mapping({})
    a.sweep.append("c")
    assert b.sweep == ["a", "b"] and Toy.defaults()["sweep"] == ["a", "b"]


def test_values_are_checked_and_unknown_keys_listed() -> None:
    assert Toy.from_mapping({"k": 5, "behaviors": ["lift"]}).behaviors == ["lift"]
    with pytest.raises(SensorimotorError, match=r"k=0: expected an integer >= 1"):
        Toy.from_mapping({"k": 0})
    with pytest.raises(SensorimotorError, match=r"C=\"abc\""):
        Toy.from_mapping({"C": "abc"})
    with pytest.raises(InvalidOptionError, match=r"'k', 'C', 'behaviors', 'sweep'"):
        Toy.from_mapping({"kk": 1})


def test_round_trip_through_a_stored_configuration() -> None:
    cfg = Toy.from_mapping({"k": 4}, quick=True, seed=3)
    stored = json.loads(json.dumps(cfg.to_dict()))
    assert stored["seed"] == 3 and stored["quick"] is True
    assert Toy.from_mapping(stored) == cfg
    with pytest.raises(dataclasses.FrozenInstanceError):
        cfg.k = 2  # type: ignore[misc]


def test_describe_lists_every_option_with_type_default_and_help() -> None:
    rows = {r["name"]: r for r in Toy.describe()}
    assert list(rows) == ["k", "C", "behaviors", "sweep"]
    assert rows["k"] == {"name": "k", "type": "int", "default": 3, "help": "neighbours per query", "quick": 1}
    assert rows["behaviors"]["type"] == "list[str] | None"
    assert "quick" not in rows["C"]


def test_auto_or_a_number() -> None:
    from sensorimotor.experiments.options import auto_or
    from sensorimotor.experiments.recognition import RecognitionExperiment

    check = auto_or(number(0, closed="neither"), "a number > 0")
    check("C", "auto")
    check("C", 2.5)
    for bad in (0, -1.0, "fast", None, True):
        with pytest.raises(SensorimotorError, match=r'C=.*: expected "auto" or a number > 0'):
            check("C", bad)
    exp = RecognitionExperiment()
    assert exp.make_config({}).C == "auto" and exp.make_config({"C": 10}).C == 10
    with pytest.raises(SensorimotorError, match=r'k=0: expected "auto" or an integer >= 1'):
        exp.make_config({"k": 0})
    with pytest.raises(SensorimotorError, match="calibration"):
        exp.make_config({"calibration": "platt"})
