"""Every registered scene, simulated: determinism and the streams it declares (as dm_control's suite_test).

The scenes are discovered from the registry, so a new scene is covered without a line here.
Each runs through the same path as ``sensorimotor simulate`` (a preset of the scene, its
config, :class:`~sensorimotor.sim.generate.LiveSimulator`), with the scene's own cheap
settings (:attr:`~sensorimotor.sim.scenes.Scene.test_config`), recording every stream the
scene can record (:attr:`~sensorimotor.sim.scenes.Scene.modalities`).
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np
import pytest

from sensorimotor.data import Interaction
from sensorimotor.sim.generate import LiveSimulator, modality_specs
from sensorimotor.sim.presets import PRESETS, SimPreset
from sensorimotor.sim.scenes import SCENES, Scene

pytest.importorskip("mujoco")

SEED = 11


def _preset_of(scene: Scene) -> SimPreset:
    presets = [p for p in PRESETS.values() if p.scene == scene.name]
    assert presets, f"scene {scene.name!r} has no preset: nothing would ever simulate it"
    return presets[0]


def _simulator(scene: Scene) -> LiveSimulator:
    """A preset of the scene, recording every stream the scene can record (not only the preset's)."""
    preset = _preset_of(scene)
    overrides = {**scene.test_config, "modalities": list(scene.modalities)}
    return LiveSimulator(preset.name, seed=SEED, n_objects=min(2, preset.n_objects), config_overrides=overrides)


def _cases(live: LiveSimulator) -> list[tuple[str, str, int]]:
    """A few interactions: the first object's first behaviour, the last object's last, trial 2."""
    objects, behaviors = live.objects, live.behaviors
    return [(objects[0], behaviors[0], 1), (objects[-1], behaviors[-1], 2)]


def _assert_identical(one: Interaction, two: Interaction) -> None:
    assert one.id == two.id
    assert list(one.signals) == list(two.signals)
    for m, s in one.signals.items():
        t = two.signals[m]
        assert (s.rate, s.channels, s.units) == (t.rate, t.channels, t.units), m
        assert s.samples.dtype == t.samples.dtype and np.array_equal(s.samples, t.samples), m
    assert list(one.features) == list(two.features)
    for m, v in one.features.items():
        assert np.array_equal(v, two.features[m]), m
    assert (one.start, one.end) == (two.start, two.end)
    assert _plain(one.metadata) == _plain(two.metadata)


def _plain(value: Any) -> Any:
    if isinstance(value, np.ndarray):
        return ("array", value.dtype.str, value.shape, value.tobytes())
    if hasattr(value, "items"):
        return {k: _plain(v) for k, v in value.items()}
    if isinstance(value, list | tuple):
        return [_plain(v) for v in value]
    return value


@pytest.fixture(scope="module", params=list(SCENES))
def simulated(request: pytest.FixtureRequest) -> tuple[Scene, LiveSimulator, list[Interaction]]:
    scene = SCENES[request.param]
    live = _simulator(scene)
    return scene, live, [live.perform(*case) for case in _cases(live)]


def test_a_seed_gives_the_same_interaction_bit_for_bit(
    simulated: tuple[Scene, LiveSimulator, list[Interaction]],
) -> None:
    scene, live, interactions = simulated
    # A fresh simulator (new catalogue, new config), the cases in reverse order: nothing carried over.
    again = _simulator(scene)
    for case, first in reversed(list(zip(_cases(live), interactions, strict=True))):
        _assert_identical(first, again.perform(*case))


def test_each_recorded_stream_is_one_the_scene_declares(
    simulated: tuple[Scene, LiveSimulator, list[Interaction]],
) -> None:
    scene, live, interactions = simulated
    declared = modality_specs(live.config)
    assert scene.modalities, f"scene {scene.name!r} names no streams it can record"
    assert list(declared) == list(scene.modalities), (scene.name, list(declared))
    for it in interactions:
        assert list(it.signals) == list(declared), it.id
        for m, s in it.signals.items():
            spec = declared[m]
            assert s.rate == spec.rate, (it.id, m)
            assert s.channels == spec.channels and s.units == spec.units, (it.id, m)
            assert s.samples.ndim == 2 and s.samples.shape[1] == len(spec.channels or ()), (it.id, m, s.samples.shape)
            assert s.samples.shape[0] > 0 and np.isfinite(s.samples).all(), (it.id, m)


def test_the_streams_of_an_interaction_span_one_duration(
    simulated: tuple[Scene, LiveSimulator, list[Interaction]],
) -> None:
    _, _, interactions = simulated
    for it in interactions:
        durations = {m: s.samples.shape[0] / s.rate for m, s in it.signals.items()}
        # Length = rate x duration: the streams agree to a sample of the slowest one.
        one_sample = max(1.0 / s.rate for s in it.signals.values())
        assert max(durations.values()) - min(durations.values()) <= one_sample + 1e-9, (it.id, durations)
        sim_seconds = it.metadata.get("sim_seconds")
        assert isinstance(sim_seconds, float) and math.isfinite(sim_seconds), it.id
        # A scene may simulate more than it records (the hand settles before a grasp), never less.
        assert max(durations.values()) <= sim_seconds + one_sample + 1e-9, (it.id, durations, sim_seconds)
