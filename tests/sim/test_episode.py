"""Simulated interactions: signals, metadata, noise, events, configuration."""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest

mujoco = pytest.importorskip("mujoco")

from sensorimotor.data import Dataset, Interaction  # noqa: E402
from sensorimotor.errors import InvalidOptionError  # noqa: E402
from sensorimotor.sim.catalogue import ObjectParams  # noqa: E402
from sensorimotor.sim.events import ContactEvent  # noqa: E402
from sensorimotor.sim.scenes.arm.episode import (  # noqa: E402
    BEHAVIORS,
    FT_CHANNELS,
    SimConfig,
    run_episode,
    simulate_interaction,
)
from sensorimotor.sim.sensors import add_sensor_noise  # noqa: E402

CYL = ObjectParams("wood_cyl_01", "wood", "cylinder", 0.06, 0.06, 0.10, 0.15, "wood", "none", 0.0, math.inf)
NO_AUDIO = SimConfig(audio=False)


@pytest.fixture(scope="module")
def lift() -> Interaction:
    return simulate_interaction(CYL, "lift", 3, seed=11, config=NO_AUDIO)


def test_interaction_record(lift: Interaction) -> None:
    assert lift.id == "wood_cyl_01/lift/3"
    assert lift.object == "wood_cyl_01" and lift.behavior == "lift" and lift.trial == 3
    assert set(lift.signals) == {"torque", "position", "ft.wrist", "fingers"}
    t = lift.signals["torque"]
    assert t.rate == 500.0 and t.channels == tuple(f"joint{i}" for i in range(1, 8)) and t.units == ("N*m",) * 7
    n = t.n_timepoints
    assert 1.0 < t.duration < 6.0
    assert lift.signals["position"].samples.shape == (n, 7) and lift.signals["position"].units == ("rad",) * 7
    ft = lift.signals["ft.wrist"]
    assert ft.samples.shape == (n, 6) and ft.channels == FT_CHANNELS and ft.units == ("N",) * 3 + ("N*m",) * 3
    f = lift.signals["fingers"]
    assert f.channels == ("finger_left", "finger_right") and f.units == ("m", "m")
    # The fingers hold the 6 cm cylinder: about 3 cm each from the centreline.
    assert np.median(f.samples[-50:], axis=0) == pytest.approx([0.03, 0.03], abs=0.003)
    for s in lift.signals.values():
        assert np.all(np.isfinite(s.samples))
    md = lift.metadata
    assert md["seed"] == 11 and len(md["placement"]) == 3
    assert md["sim_seconds"] == pytest.approx(t.duration)
    assert md["n_events"] >= 0 and set(md["events_by_kind"]) == {"impact", "slide", "rattle"}
    ds = Dataset.from_interactions([lift], [CYL.to_object_info()])
    assert len(ds) == 1


def test_the_object_is_lifted() -> None:
    ep = run_episode(CYL, "lift", seed=11)
    z = ep.object_position[:, 2]
    assert z[0] < 0.002
    assert z[-1] == pytest.approx(ep.variation.lift_height, abs=0.01)
    assert [label for label, _ in ep.phases] == ["lift", "hold"]


def test_same_seed_same_interaction_and_trials_differ() -> None:
    a = simulate_interaction(CYL, "tap", 1, seed=5, config=NO_AUDIO)
    b = simulate_interaction(CYL, "tap", 1, seed=5, config=NO_AUDIO)
    c = simulate_interaction(CYL, "tap", 2, seed=6, config=NO_AUDIO)
    for m in a.signals:
        assert np.array_equal(a.signals[m].samples, b.signals[m].samples)
    assert a.metadata == b.metadata
    assert a.metadata["placement"] != c.metadata["placement"]
    ta, tc = a.signals["torque"].samples, c.signals["torque"].samples
    assert ta.shape != tc.shape or not np.allclose(ta, tc, atol=0.05)


def test_modalities_are_selected_and_noise_is_independent_of_them() -> None:
    full = simulate_interaction(CYL, "poke", 1, seed=2, config=NO_AUDIO)
    only = simulate_interaction(CYL, "poke", 1, seed=2, config=SimConfig(audio=False, modalities=("torque",)))
    assert set(only.signals) == {"torque"}
    assert np.array_equal(only.signals["torque"].samples, full.signals["torque"].samples)


def test_audio_when_asked() -> None:
    pytest.importorskip("sensorimotor.sim.audio")
    it = simulate_interaction(CYL, "tap", 1, seed=3, config=SimConfig(modalities=("torque", "audio")))
    audio = it.signals["audio"]
    assert audio.rate == 44100 and audio.channels == ("mic",) and audio.samples.dtype == np.int16
    assert audio.n_timepoints == round(it.signals["torque"].duration * 44100)


def test_config_is_validated() -> None:
    with pytest.raises(InvalidOptionError, match="control_rate"):
        SimConfig(control_rate=1000.0)
    with pytest.raises(InvalidOptionError, match="modality"):
        SimConfig(modalities=("torque", "smell"))
    with pytest.raises(InvalidOptionError, match="behavior"):
        simulate_interaction(CYL, "juggle", 1, seed=0, config=NO_AUDIO)


def test_noise_has_spikes_a_median_filter_removes() -> None:
    rng = np.random.default_rng(0)
    clean = np.zeros((5000, 7))
    noisy = add_sensor_noise(clean, std=0.05, rng=rng, spike_prob=0.002, spike_size=10.0)
    assert np.std(noisy) > 0.04
    # sinapov2011's filter: over windows of 10, replace values > 3 std from the median.
    n_spikes = int((np.abs(noisy) > 0.3).sum())
    assert n_spikes > 20
    filtered = noisy.copy()
    for start in range(0, len(noisy), 10):
        w = filtered[start : start + 10]
        med, sd = np.median(w, axis=0), 0.05
        w[np.abs(w - med) > 3 * sd] = np.broadcast_to(med, w.shape)[np.abs(w - med) > 3 * sd]
    assert int((np.abs(filtered) > 0.3).sum()) < n_spikes / 10
    offset = add_sensor_noise(clean, std=0.0, offset_std=1.0, rng=np.random.default_rng(1))
    assert np.ptp(offset, axis=0) == pytest.approx(np.zeros(7)) and np.abs(offset[0]).max() > 0.1


def test_events_of_a_drop() -> None:
    ep = run_episode(CYL, "drop", seed=4)
    assert ep.events and all(isinstance(e, ContactEvent) for e in ep.events)
    assert all(0.0 <= e.t <= ep.duration for e in ep.events)
    impacts = [e for e in ep.events if e.kind == "impact" and e.b.role == "table"]
    assert impacts and impacts[0].a.role == "object" and impacts[0].a.material == "wood"
    # Falling ~15 cm: about 1.7 m/s at the first impact.
    assert 1.0 < impacts[0].speed < 2.5 and impacts[0].force > 1.0
    # The object ends on the table.
    assert ep.object_position[-1, 2] < 0.05


def test_soft_objects_report_deformation() -> None:
    foam = dataclasses.replace(CYL, name="foam", material="foam", stiffness=400.0, shell_mass=0.015)
    ep = run_episode(foam, "crush", seed=1)
    assert ep.crush is not None and ep.crush.max() > 0.01
    deform = [e for e in ep.events if e.kind == "slide" and e.a is e.b]
    assert deform and all(e.a.material == "foam" for e in deform)


@pytest.mark.parametrize("behavior", ["grasp", "hold", "push", "lower"])
def test_other_behaviours_run(behavior: str) -> None:
    assert behavior in BEHAVIORS
    ep = run_episode(CYL, behavior, seed=0)
    assert 1.0 < ep.duration < 6.0
    assert np.all(np.isfinite(ep.torque)) and np.abs(ep.torque).max() < 176.0
    if behavior == "push":
        moved = ep.object_position[-1, :2] - ep.object_position[0, :2]
        assert 0.05 < moved[0] < 0.15 and abs(moved[1]) < 0.03
    if behavior == "lower":
        assert ep.object_position[-1, 2] < 0.01 and ep.fingers[-1].min() > 0.03
