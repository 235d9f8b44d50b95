"""``explore``'s session logs: the header, the file names, writing them, recognising ours."""

from __future__ import annotations

import json
from pathlib import Path
from types import SimpleNamespace
from typing import Any

import numpy as np

from sensorimotor.tasks.active import StopRule
from sensorimotor.tasks.active_model import (
    is_session_log,
    live_streams,
    session_header,
    session_stem,
    write_session_log,
)


def _header(cost_source: str, rule: StopRule | None, budget: float) -> dict[str, Any]:
    model: Any = SimpleNamespace(cost_source=cost_source)
    return session_header(model, model_dir="m", scene="s", obj="cup", trial=7, seed=3, policy="random", rule=rule,
                          budget=budget)  # fmt: skip


def test_the_header_names_the_session_and_its_stopping_rule() -> None:
    rule = StopRule(0.9, 0.0, float("inf"), 0.02)
    header = _header("mean recorded duration in the training items (s)", rule, 0.0)
    assert header == {"model": "m", "scene": "s", "object": "cup", "trial": 7, "seed": 3, "policy": "random",
                      "cost_unit": "s", "stop_rule": {"confidence": 0.9, "min_gain_per_cost": 0.0,
                                                      "min_accuracy_gain": 0.02, "budget": None}}  # fmt: skip
    assert list(header) == ["model", "scene", "object", "trial", "seed", "policy", "cost_unit", "stop_rule"]
    assert _header("costs CSV", StopRule(0.9, 0.0, 5.0, 0.02), 5.0)["stop_rule"]["budget"] == 5.0
    every = _header("costs CSV", None, 0.0)
    assert every["cost_unit"] == "cost" and every["stop_rule"] is None


def test_a_written_log_is_recognised_as_ours(tmp_path: Path) -> None:
    stem = session_stem(tmp_path, "cup", 7, "random")
    assert stem == tmp_path / "cup-trial7-random"
    records = [{"record": "session", "query": "object"}, {"record": "step", "step": 1}, {"record": "decision"}]
    path = write_session_log(stem, records)
    assert path == tmp_path / "cup-trial7-random.jsonl"
    assert path.read_text() == "".join(json.dumps(r) + "\n" for r in records)
    assert is_session_log(path)


def test_other_files_are_not_session_logs(tmp_path: Path) -> None:
    cases = {"missing": None, "text": "hello\n", "other-record": '{"record": "step"}\n', "a-list": "[1, 2]\n",
             "deep": "[" * 100_000 + "\n", "binary": b"\xff\xfe\x00"}  # fmt: skip
    for name, content in cases.items():
        path = tmp_path / f"{name}.jsonl"
        if isinstance(content, bytes):
            path.write_bytes(content)
        elif content is not None:
            path.write_text(content)
        assert not is_session_log(path), name
    assert not is_session_log(tmp_path)  # a directory


def test_live_streams_perform_the_behaviour_on_the_object_as_the_trial() -> None:
    calls: list[tuple[str, str, int]] = []

    class Robot:
        def perform(self, obj: str, behavior: str, trial: int) -> Any:
            calls.append((obj, behavior, trial))
            return SimpleNamespace(signals={"torque": SimpleNamespace(samples=[[1.0, 2.0]])})

    perform = live_streams(Robot(), "cup", 4)
    assert calls == []  # nothing is simulated until a behaviour is asked for
    streams = perform("lift")
    assert calls == [("cup", "lift", 4)]
    assert isinstance(streams["torque"], np.ndarray) and streams["torque"].shape == (1, 2)


def test_a_dotted_object_name_keeps_its_whole_name_in_the_file_names(tmp_path: Path) -> None:
    # with_suffix cut "cup.01-trial1-random" to "cup.jsonl", while explore printed the whole name.
    path = write_session_log(session_stem(tmp_path, "cup.01", 1, "random"), [{"record": "session"}])
    assert path == tmp_path / "cup.01-trial1-random.jsonl" and path.is_file()


def test_an_infinite_budget_is_no_budget_and_the_header_is_valid_json() -> None:
    header = _header("costs CSV", StopRule(0.9, 0.0, float("inf"), 0.02), float("inf"))
    assert header["stop_rule"]["budget"] is None
    json.dumps(header, allow_nan=False)


def test_only_durations_are_costs_in_seconds() -> None:
    # "one per behaviour (no recorded durations)" contains "duration", and was called seconds.
    from sensorimotor.tasks.active import behavior_costs

    assert _header(behavior_costs([], ["lift", "drop"])[1], None, 0.0)["cost_unit"] == "cost"
