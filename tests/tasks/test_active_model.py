"""The model ``explore`` answers a query with: training, live log-likelihoods, arrays + JSON."""

from __future__ import annotations

import json
import pickle
from pathlib import Path
from typing import Any

import numpy as np
import pytest

from sensorimotor.data import Dataset, build_dataset
from sensorimotor.errors import DataFormatError, SensorimotorError
from sensorimotor.models.classifiers import make_classifier
from sensorimotor.tasks.active import PROBABILITY_FLOOR, StopRule
from sensorimotor.tasks.active_model import (
    ActiveModel,
    ContextModel,
    explore_object,
    first_unseen_trial,
    live_simulator,
    session_log,
)
from sensorimotor.tasks.context_models import stream_features

#: behaviour -> (duration in s, how far apart the objects' stream levels are)
BEHAVIORS = {"tap": (1.0, 3.0), "squeeze": (4.0, 6.0), "wave": (1.0, 0.0)}


def _streams(rng: np.random.Generator, level: np.ndarray) -> dict[str, np.ndarray]:
    n = 40 + int(rng.integers(0, 10))
    return {"torque": level[None, :] + 0.5 * rng.normal(size=(n, 2))}


def _dataset(n_objects: int = 6, n_trials: int = 4, seed: int = 0) -> Dataset:
    rng = np.random.default_rng(seed)
    objects = {f"o{i}": {"category": f"c{i % 2}", "weight": float(i + 1)} for i in range(n_objects)}
    items: list[dict[str, Any]] = []
    for b, (duration, spread) in BEHAVIORS.items():
        levels = spread * rng.normal(size=(n_objects, 2))
        for i, name in enumerate(objects):
            for t in range(1, n_trials + 1):
                items.append({"object": name, "behavior": b, "trial": t, "start": 10.0 * t,
                              "end": 10.0 * t + duration, "streams": _streams(rng, levels[i])})  # fmt: skip
    return build_dataset(objects, items, streams={"torque": {"rate": 100.0}}, property_units={"weight": "kg"})


@pytest.fixture(scope="module")
def dataset() -> Dataset:
    return _dataset()


@pytest.fixture(scope="module")
def model(dataset: Dataset) -> ActiveModel:
    return ActiveModel.fit(dataset, query="object", seed=0)


def test_fit(model: ActiveModel, dataset: Dataset) -> None:
    assert model.classes == tuple(sorted(dataset.object_names)) and model.behaviors == list(BEHAVIORS)
    assert model.costs == pytest.approx({b: d for b, (d, _) in BEHAVIORS.items()})
    assert "duration" in model.cost_source
    # Out-of-fold outputs for every (object, trial) of the training data.
    assert model.train_codes.shape == (6 * 4,) and model.train_loglik["tap"].shape == (24, 6)
    reliability = {c.behavior: c.reliability for c in model.contexts}
    assert reliability["squeeze"] > 0.8 and reliability["wave"] < 0.5
    assert model.fixed_order[0] == "tap"  # telling and cheap
    assert model.training["trials"] == [1, 2, 3, 4] and model.training["generation"] is None
    # C chosen per context inside the training data; the belief calibrated per number of behaviours.
    assert all(c.C in (0.01, 0.1, 1.0, 10.0, 100.0) for c in model.contexts)
    assert len(model.temperatures) == len(BEHAVIORS) + 1 and model.temperatures[0] == 1.0


def test_context_model_is_the_fitted_pipeline() -> None:
    rng = np.random.default_rng(1)
    for n_classes in (2, 3):
        classes = np.array([f"k{i}" for i in range(n_classes)], dtype=object)
        X = rng.normal(size=(10 * n_classes, 4)) + np.repeat(np.arange(n_classes), 10)[:, None]
        y = classes[np.repeat(np.arange(n_classes), 10)]
        pipe = make_classifier("logreg", random_state=0).fit(X, y)
        ctx = ContextModel.from_pipeline(pipe, "b", "m", 100.0, 0.7, classes)
        assert np.allclose(ctx.proba(X, n_classes), pipe.predict_proba(X))
    # A class the context never saw gets probability zero, in its column.
    pipe = make_classifier("logreg", random_state=0).fit(X[:20], y[:20])
    ctx = ContextModel.from_pipeline(pipe, "b", "m", 100.0, 0.7, np.array(["k0", "zz", "k1"], dtype=object))
    p = ctx.proba(X[:3], 3)
    assert np.allclose(p[:, 1], 0.0) and np.allclose(p[:, [0, 2]], pipe.predict_proba(X[:3]))
    with pytest.raises(SensorimotorError, match="5 features"):
        ctx.proba(np.zeros((1, 5)), 3)


def test_loglik_of_a_live_interaction(model: ActiveModel, dataset: Dataset) -> None:
    r = next(r for r in dataset.records if r.behavior == "squeeze" and r.object == "o2" and r.trial == 1)
    streams = {m: s.samples for m, s in dataset.interaction(r.id).signals.items()}
    ll = model.loglik("squeeze", streams)
    ctx = next(c for c in model.contexts if c.behavior == "squeeze")
    p = ctx.proba(stream_features(streams["torque"], 100.0, n_bins=model.n_bins)[None, :], 6)[0]
    scale = model.behavior_temperatures["squeeze"]  # the behaviour's own calibration
    assert np.allclose(ll, ctx.reliability * np.log(np.clip(p, PROBABILITY_FLOOR, 1.0)) / scale)
    assert model.classes[int(np.argmax(ll))] == "o2"
    with pytest.raises(SensorimotorError, match="no trained context for squeeze/audio"):
        model.loglik("squeeze", {"audio": streams["torque"]})


def test_save_and_load_round_trip(model: ActiveModel, dataset: Dataset, tmp_path: Path) -> None:
    model.save(tmp_path / "m")
    back = ActiveModel.load(tmp_path / "m")
    assert back.classes == model.classes and back.costs == model.costs and back.fixed_order == model.fixed_order
    assert back.answers == model.answers and back.query == model.query
    assert back.behavior_temperatures == model.behavior_temperatures and set(model.behavior_temperatures) == set(
        BEHAVIORS
    )
    assert back.temperatures == model.temperatures and [c.C for c in back.contexts] == [c.C for c in model.contexts]
    for b in model.behaviors:
        assert np.array_equal(back.train_loglik[b], model.train_loglik[b])
    streams = {m: s.samples for m, s in dataset.interaction(dataset.records[0].id).signals.items()}
    b = dataset.records[0].behavior
    assert np.array_equal(back.loglik(b, streams), model.loglik(b, streams))
    # Nothing in it is a pickle: the arrays load without pickles.
    with np.load(tmp_path / "m" / "arrays.npz", allow_pickle=False) as z:
        assert all(z[k].dtype != object for k in z.files)


@pytest.mark.parametrize(
    ("damage", "match"),
    [
        (lambda d: (d / "model.json").write_text("{"), "JSON"),
        (lambda d: (d / "arrays.npz").unlink(), "arrays.npz"),
        (lambda d: _edit_json(d, kind="something else"), "kind"),
        (lambda d: _edit_json(d, classes="o1"), "classes"),
        (lambda d: _drop_array(d, "ctx/tap/torque/coef"), "ctx/tap/torque/coef"),
        (lambda d: _drop_array(d, "oof/wave"), "oof/wave"),
        (lambda d: (d / "arrays.npz").write_bytes(pickle.dumps({"a": 1})), "arrays.npz"),
        (lambda d: _edit_json(d, temperatures=[1.0, -2.0, 1.0, 1.0]), "temperatures"),
        (lambda d: _edit_json(d, temperatures=[1.0, 2.0]), "temperatures"),
        (lambda d: _edit_json(d, temperatures="hot"), "temperatures"),
        (lambda d: _edit_json(d, behavior_temperatures={"tap": 1.0}), "behavior_temperatures"),
        (lambda d: _edit_json(d, behavior_temperatures={"tap": 0, "squeeze": 1, "wave": 1}), "behavior_temperatures"),
        # Damaged numbers answered, wrongly, with rc 0 (and NaN in the session log): refused now.
        (lambda d: _set_array(d, "ctx/tap/torque/coef", np.nan), r"ctx/tap/torque/coef: finite numbers, found"),
        (lambda d: _set_array(d, "ctx/tap/torque/intercept", np.inf), "ctx/tap/torque/intercept: finite"),
        (lambda d: _set_array(d, "ctx/tap/torque/mean", -np.inf), "ctx/tap/torque/mean: finite"),
        (lambda d: _set_array(d, "ctx/tap/torque/scale", 0.0), "ctx/tap/torque/scale: positive scales"),
        (lambda d: _edit_contexts(d, reliability=7.0), "reliability"),
        (lambda d: _edit_contexts(d, rate=-5), "rate"),
    ],
)
def test_a_damaged_model_is_refused(model: ActiveModel, tmp_path: Path, damage: Any, match: str) -> None:
    model.save(tmp_path / "m")
    damage(tmp_path / "m")
    with pytest.raises(DataFormatError, match=match):
        ActiveModel.load(tmp_path / "m")


def _edit_json(d: Path, **changes: Any) -> None:
    meta = json.loads((d / "model.json").read_text())
    meta.update(changes)
    (d / "model.json").write_text(json.dumps(meta))


def _set_array(d: Path, key: str, value: float) -> None:
    with np.load(d / "arrays.npz") as z:
        arrays = {k: z[k] for k in z.files}
    arrays[key] = np.full_like(arrays[key], value, dtype=np.float64)
    np.savez(d / "arrays.npz", **arrays)


def _edit_contexts(d: Path, **changes: Any) -> None:
    meta = json.loads((d / "model.json").read_text())
    meta["contexts"][0].update(changes)
    (d / "model.json").write_text(json.dumps(meta))


def _drop_array(d: Path, key: str) -> None:
    with np.load(d / "arrays.npz") as z:
        arrays = {k: z[k] for k in z.files if k != key}
    np.savez(d / "arrays.npz", **arrays)


def test_explore_object_and_its_log(model: ActiveModel, dataset: Dataset) -> None:
    asked: list[str] = []

    def perform(behavior: str) -> dict[str, np.ndarray]:
        asked.append(behavior)
        r = next(r for r in dataset.records if r.behavior == behavior and r.object == "o3" and r.trial == 4)
        return {m: s.samples for m, s in dataset.interaction(r.id).signals.items()}

    result = explore_object(model, perform, policy="info-gain-per-cost", rule=StopRule(confidence=0.9), seed=0)
    assert asked == [s.behavior for s in result.steps] and "wave" not in asked
    records = session_log(model, result, header={"object": "o3"}, truth="o3")
    assert [r["record"] for r in records] == ["session", *["step"] * len(asked), "decision"]
    assert records[-1]["answer"] == model.classes[result.answer] and records[-1]["stopped"] == result.stopped
    assert sum(records[1]["posterior"].values()) == pytest.approx(1.0)
    json.dumps(records)  # JSON Lines: every record is plain JSON


def test_category_and_property_models(dataset: Dataset) -> None:
    m = ActiveModel.fit(dataset, query="property:weight", buckets=2, seed=0)
    assert m.classes == ("weight:high", "weight:low") and m.answers["o0"] == "weight:low"
    assert m.train_codes.shape == (24,)
    with pytest.raises(SensorimotorError, match="two objects with each answer"):
        ActiveModel.fit(_dataset(n_objects=3), query="category")


def test_explore_needs_a_model_of_the_scene(model: ActiveModel) -> None:
    with pytest.raises(SensorimotorError, match="not simulated"):
        live_simulator(model, "sinapov2011", seed=0)
    assert first_unseen_trial(model, 0) == 5
