"""Closed loop with the simulated robot: ``active --scene``, ``model fit-active`` and ``explore``."""

from __future__ import annotations

import json
from collections.abc import Callable
from pathlib import Path
from typing import Any

import numpy as np
import pytest

from sensorimotor.cli import main
from sensorimotor.data import open_dataset
from sensorimotor.errors import DataRequirementError, SensorimotorError
from sensorimotor.experiments.runner import run_experiment
from sensorimotor.sim.generate import LiveSimulator, generate_dataset
from sensorimotor.tasks.active import POLICIES

N_OBJECTS, N_TRIALS = 3, 3


@pytest.fixture(scope="module")
def simulated(tmp_path_factory: pytest.TempPathFactory) -> Path:
    out = tmp_path_factory.mktemp("closed-loop") / "sim"
    generate_dataset("sinapov2011", out, n_objects=N_OBJECTS, n_trials=N_TRIALS, workers=1, seed=4, progress=False)
    return out


def test_the_live_robot_repeats_the_stored_trials_and_makes_new_ones(simulated: Path) -> None:
    dataset = open_dataset(simulated)
    sim = LiveSimulator("sinapov2011", seed=4, n_objects=N_OBJECTS)
    assert set(sim.objects) == set(dataset.object_names)
    obj = sim.objects[0]
    stored = dataset.interaction(f"{obj}/drop/2")
    again = sim.perform(obj, "drop", 2)
    for m, s in stored.signals.items():
        assert np.array_equal(np.asarray(again.signals[m].samples), np.asarray(s.samples)), m
    new = sim.perform(obj, "drop", N_TRIALS + 1)
    a, b = np.asarray(new.signals["torque"].samples), np.asarray(again.signals["torque"].samples)
    assert a.shape != b.shape or not np.array_equal(a, b)
    # Another seed for the interactions, the same objects.
    other = LiveSimulator("sinapov2011", seed=9, catalogue_seed=4, n_objects=N_OBJECTS)
    assert other.objects == sim.objects


def test_active_in_closed_loop(simulated: Path, tmp_path: Path, report_pieces_check: Callable[..., None]) -> None:
    r = run_experiment(
        "active", simulated, tmp_path / "r", overrides={"scene": "sinapov2011", "random_repeats": 2},
        scheduler="serial", show_progress=False,
    )  # fmt: skip
    m = r.metrics
    assert m["mode"] == "closed loop" and set(m["accuracy_at_stop"]) == set(POLICIES)
    loop = m["closed_loop"]
    assert loop["first_live_trial"] == N_TRIALS + 1 and loop["live_interactions"] == N_OBJECTS * 5 * 2
    # The test items are the live trials only: every object's two new trials, one fold.
    assert m["n_items"] == N_OBJECTS * 2 and m["n_folds"] == 1
    assert set(m["accuracy_within_budget"]) == set(POLICIES)
    for curve in m["accuracy_within_budget"].values():
        assert all(spent <= budget + 1e-9 for budget, _, spent in curve)
    report_pieces_check(tmp_path / "r")


def test_active_in_closed_loop_with_minirocket(
    simulated: Path, tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    # The live units return the live streams' series; each context unit fits its featurizer
    # on the recorded training rows and transforms the live ones.
    pytest.importorskip("sktime", reason="MiniRocket needs the peers extra (sktime)")
    from sensorimotor.tasks import context_models

    monkeypatch.setattr(context_models, "MINIROCKET_PARAMS", {"num_kernels": 84, "level_bins": 1})  # fast, same path
    r = run_experiment(
        "active", simulated, tmp_path / "r", overrides={"scene": "sinapov2011", "random_repeats": 2,
        "features": "minirocket", "behaviors": ["drop", "shake"]}, scheduler="serial", show_progress=False,
    )  # fmt: skip
    assert r.metrics["n_items"] == N_OBJECTS * 2 and set(r.metrics["accuracy_at_stop"]) == set(POLICIES)


def test_closed_loop_needs_the_scenes_dataset(simulated: Path, tmp_path: Path) -> None:
    with pytest.raises(DataRequirementError, match="simulated by preset 'sinapov2011'"):
        run_experiment("active", simulated, tmp_path / "r", overrides={"scene": "demo"}, scheduler="serial",
                       show_progress=False)  # fmt: skip
    assert not (tmp_path / "r").exists()


def test_fit_active_and_explore_from_the_cli(
    simulated: Path, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    model = tmp_path / "model"
    assert main(["model", "fit-active", "--data", str(simulated), "--out", str(model)]) == 0
    obj = sorted(open_dataset(simulated).object_names)[0]
    out = tmp_path / "explore"
    args = ["explore", "--model", str(model), "--scene", "sinapov2011", "--objects", obj, "--seed", "4",
            "--out", str(out)]  # fmt: skip
    assert main(args) == 0
    printed = capsys.readouterr().out
    assert f"{obj} (trial {N_TRIALS + 1}, seed 4" in printed and "answer:" in printed
    log = out / f"{obj}-trial{N_TRIALS + 1}-info-gain-per-cost.jsonl"
    records: list[dict[str, Any]] = [json.loads(line) for line in log.read_text().splitlines()]
    assert records[0]["record"] == "session" and records[0]["truth"] == obj
    steps = [r for r in records if r["record"] == "step"]
    assert steps and all(s["behavior"] in printed for s in steps)
    assert records[-1]["record"] == "decision" and records[-1]["behaviors"] == len(steps)
    assert log.with_suffix(".png").read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    # A trial the model trained on is refused, and so is a scene it was not trained on.
    assert main([*args, "--trial", "1"]) != 0
    assert "in the model's training data" in capsys.readouterr().err
    assert main(["explore", "--model", str(model), "--scene", "ordering32", "--out", str(out)]) != 0
    assert "explore needs a model trained" in capsys.readouterr().err
    # Issue 27 item 1: a session of ours is replaced; someone else's file of that name, a
    # dataset or a model is refused before the robot moves.
    assert main(args) == 0
    capsys.readouterr()
    log.write_text("my own notes\n")
    assert main(args) == 2
    assert "is not a session of ours; refusing to replace it" in capsys.readouterr().err
    assert log.read_text() == "my own notes\n"
    for other, what in ((simulated, "a dataset"), (model, "a saved model")):
        before = sorted(p.name for p in other.iterdir())
        assert main([*args[:-1], str(other)]) == 2
        assert f"is {what}; session logs go into a directory of their own" in capsys.readouterr().err
        assert sorted(p.name for p in other.iterdir()) == before
    mine = tmp_path / "mine"
    mine.mkdir()
    (mine / "model.json").write_text("{}")
    assert main(["model", "fit-active", "--data", str(simulated), "--out", str(mine)]) == 2
    assert "holds files that are not a saved model of ours" in capsys.readouterr().err
    assert (mine / "model.json").read_text() == "{}"


def test_explore_and_reproduce_active_share_the_accuracy_gain_stop() -> None:
    from sensorimotor.cli import _stop_rule, build_parser
    from sensorimotor.experiments import get_experiment
    from sensorimotor.tasks.active import ACCURACY_GAIN_STOP

    args = build_parser().parse_args(["explore", "--model", "m", "--scene", "sinapov2011"])
    assert args.min_accuracy_gain == ACCURACY_GAIN_STOP
    assert get_experiment("active").make_config({}, quick=False, seed=0).min_accuracy_gain == ACCURACY_GAIN_STOP
    assert _stop_rule(args).min_accuracy_gain == ACCURACY_GAIN_STOP
    bad = build_parser().parse_args(["explore", "--model", "m", "--scene", "s", "--min-accuracy-gain", "2"])
    with pytest.raises(SensorimotorError, match=r"--min-accuracy-gain 2\.0: expected a number in"):
        _stop_rule(bad)
