"""The hand-held scene (higy2016): preset, catalogue, sessions, modalities, designed confusions.

Sessions are short (about 5 s simulated, well under a second of CPU each); every test
simulates at most a few of them.
"""

from __future__ import annotations

import dataclasses
import math
from pathlib import Path

import numpy as np
import pytest

pytest.importorskip("mujoco")

from sensorimotor.data import open_dataset
from sensorimotor.errors import InvalidOptionError
from sensorimotor.sim.catalogue import HANDHELD_CONFUSIONS, make_catalogue
from sensorimotor.sim.generate import run_generation, session_seed
from sensorimotor.sim.presets import get_preset
from sensorimotor.sim.scenes.handheld.episode import (
    HANDHELD_BEHAVIORS,
    HANDHELD_MODALITIES,
    HandheldConfig,
    run_session,
    simulate_handheld_interaction,
)
from sensorimotor.sim.scenes.handheld.world import FINGER_JOINTS, build_hand_mjcf

G = 9.81
CHANNELS = {"fingers": 7, "springs": 7, "ft.raw": 6, "ft.wrist": 6, "ft.root": 6}


@pytest.fixture(scope="module")
def objects() -> dict:
    return {o.name: o for o in make_catalogue("handheld", 11, seed=0)}


# -- preset and catalogue (no physics) ----------------------------------------------------
def test_preset_describes_the_higy2016_setting() -> None:
    p = get_preset("handheld11")
    assert (p.catalogue, p.scene, p.sessions, p.n_objects, p.n_trials) == ("handheld", "handheld", True, 11, 30)
    assert p.behaviors == HANDHELD_BEHAVIORS == ("grasp", "weigh", "rotate")
    assert p.modalities == HANDHELD_MODALITIES and not p.audio
    assert "Higy" in p.description and "11 objects" in p.description
    with pytest.raises(InvalidOptionError, match="handheld"):
        dataclasses.replace(p, scene="kitchen")


def test_catalogue_has_the_designed_confusions(objects: dict) -> None:
    assert len(objects) == 11 and len({o.category for o in objects.values()}) >= 7
    assert set(HANDHELD_CONFUSIONS) == set(HANDHELD_MODALITIES)
    for pairs in HANDHELD_CONFUSIONS.values():
        assert pairs and all(a in objects and b in objects and a != b for a, b in pairs)
    empty, paper = objects["bottle_empty"], objects["bottle_paper"]
    # Same bottle, different mass: nothing but the mass differs.
    assert dataclasses.replace(empty, name=paper.name, shell_mass=paper.shell_mass) == paper
    assert paper.mass - empty.mass > 0.1
    # The first objects are fixed; beyond 11, new jittered objects with unique names.
    assert make_catalogue("handheld", 11, seed=5) == list(objects.values())
    big = make_catalogue("handheld", 14, seed=5)
    assert len({o.name for o in big}) == 14 and big[11].name == "bottle_empty_2"
    assert make_catalogue("handheld", 2, seed=0) == list(objects.values())[:2]


def test_config_is_validated() -> None:
    with pytest.raises(InvalidOptionError, match="fingers"):
        HandheldConfig(modalities=("torque",))
    with pytest.raises(InvalidOptionError):
        HandheldConfig(audio=True)
    with pytest.raises(InvalidOptionError):
        HandheldConfig(record_rate=300.0)
    specs = HandheldConfig().modality_specs()
    assert {m: len(s.channels or ()) for m, s in specs.items()} == CHANNELS
    assert all(s.rate == 100.0 and s.description for s in specs.values())
    assert specs["fingers"].channels == FINGER_JOINTS and set(specs["ft.root"].units or ()) == {"N", "N*m"}


def test_scene_compiles_with_every_object(objects: dict) -> None:
    import mujoco

    for obj in objects.values():
        model = mujoco.MjModel.from_xml_string(build_hand_mjcf(obj))
        assert model.nu == 9 and model.nsensordata == 6


# -- physics -------------------------------------------------------------------------------
def test_empty_and_paper_bottles_differ_only_in_weight(objects: dict) -> None:
    # One placement (one session seed) for both: the mass is the only difference.
    empty, paper, food = (
        run_session(objects[name], seed=11, until="grasp")["grasp"]
        for name in ("bottle_empty", "bottle_paper", "box_food")
    )
    # Finger postures as alike as the placement lets them be (the heavier bottle moves
    # less as the fingers close on it), where a wider object is far apart.
    np.testing.assert_allclose(empty.fingers[-1], paper.fingers[-1], atol=0.05)
    assert np.abs(food.fingers[-1] - empty.fingers[-1]).max() > 0.1
    springs = [r.commands[-1] - r.fingers[-1] for r in (empty, paper)]
    np.testing.assert_allclose(springs[0], springs[1], atol=0.04)
    # Palm up and still: the hand holds the object up with its weight, +z in the hand frame.
    dm = objects["bottle_paper"].mass - objects["bottle_empty"].mass
    lift = paper.object_wrench[-10:, 2].mean() - empty.object_wrench[-10:, 2].mean()
    assert lift == pytest.approx(dm * G, rel=0.03)
    # The raw sensor also carries the hand's weight (the same for both).
    raw = paper.ft_raw[-10:, 2].mean() - empty.ft_raw[-10:, 2].mean()
    assert raw == pytest.approx(dm * G, rel=0.05)
    assert empty.ft_raw[-1, 2] > 3.0


def test_session_grasps_weighs_and_rotates_without_dropping(objects: dict) -> None:
    obj = objects["bottle_paper"]
    rec = run_session(obj, seed=3)
    assert list(rec) == list(HANDHELD_BEHAVIORS)
    grasp, weigh, rotate = rec["grasp"], rec["weigh"], rec["rotate"]
    # The fingers closed and stopped on the object (spring threshold), and hold on.
    assert all(t is not None for t in grasp.metadata["finger_stop_times"].values())
    assert np.all(grasp.fingers[-1, 1:] > 0.6)
    assert np.linalg.norm(rotate.object_position[-1] - grasp.object_position[-1]) < 0.01
    # Weighing accelerates the load up and down: the wrench swings about the weight.
    wz = weigh.object_wrench[:, 2]
    assert wz.max() > 1.3 * obj.mass * G and wz.min() < 0.7 * obj.mass * G
    # Turned, the weight leaves the hand's z axis but stays down in the root frame.
    turned = np.argmax(np.abs(np.arctan2(rotate.hand_rotation[:, 2, 1], rotate.hand_rotation[:, 2, 2])))
    w = rotate.object_wrench[turned]
    root = rotate.hand_rotation[turned] @ w[:3]
    assert abs(w[2]) < 0.5 * obj.mass * G
    assert root[2] == pytest.approx(obj.mass * G, rel=0.15)
    # A shorter session records the same grasp.
    again = run_session(obj, seed=3, until="grasp")["grasp"]
    np.testing.assert_array_equal(again.fingers, grasp.fingers)
    np.testing.assert_array_equal(again.ft_raw, grasp.ft_raw)


def test_soft_object_yields_under_the_fingers(objects: dict) -> None:
    sponge = run_session(objects["sponge_kitchen"], seed=2, until="grasp")["grasp"]
    assert sponge.squeeze is not None and sponge.squeeze[-1] > 0.005
    assert run_session(objects["wood_cylinder"], seed=2, until="grasp")["grasp"].squeeze is None


def test_interactions_are_seeded_and_noisy(objects: dict) -> None:
    obj = objects["ball_tennis"]
    a = simulate_handheld_interaction(obj, "grasp", 4, seed=21)
    b = simulate_handheld_interaction(obj, "grasp", 4, seed=21)
    c = simulate_handheld_interaction(obj, "grasp", 4, seed=22)
    assert a.id == "ball_tennis/grasp/4" and a.metadata["session"] == 4
    assert {m: s.samples.shape[1] for m, s in a.signals.items()} == CHANNELS
    for m in CHANNELS:
        np.testing.assert_array_equal(a.signals[m].samples, b.signals[m].samples)
        assert np.all(np.isfinite(a.signals[m].samples))
    assert not np.array_equal(a.signals["fingers"].samples, c.signals["fingers"].samples)
    # The springs are the commands less the noisy encoders; the wrist and root estimates
    # agree while the palm faces up.
    s = a.signals
    np.testing.assert_allclose(s["ft.root"].samples, s["ft.wrist"].samples, atol=1e-3)
    # The raw sensor's offset drifts between sessions; the tared estimates do not.
    off = [simulate_handheld_interaction(obj, "grasp", 1, seed=k).signals for k in (30, 31)]
    assert abs(off[0]["ft.raw"].samples[:, :3].mean() - off[1]["ft.raw"].samples[:, :3].mean()) > 0.02
    only = simulate_handheld_interaction(obj, "grasp", 4, seed=21, config=HandheldConfig(modalities=("ft.root",)))
    np.testing.assert_array_equal(only.signals["ft.root"].samples, s["ft.root"].samples)


def test_tiny_generation_writes_sessions(tmp_path: Path) -> None:
    report = run_generation("handheld11", tmp_path / "a", n_objects=2, n_trials=1, progress=False, seed=4)
    assert report.interactions == 6 and not report.audio
    ds = open_dataset(tmp_path / "a")
    specs = ds.modality_specs
    assert {m: len(specs[m].channels or ()) for m in CHANNELS} == CHANNELS
    ids = sorted(r.id for r in ds.records)
    assert ids == sorted(f"{o}/{b}/1" for o in ("bottle_empty", "bottle_paper") for b in HANDHELD_BEHAVIORS)
    session = [ds.interaction(f"bottle_paper/{b}/1") for b in HANDHELD_BEHAVIORS]
    # One session: one seed and one placement for its three procedures.
    assert len({it.metadata["seed"] for it in session}) == 1
    assert session[0].metadata["seed"] == session_seed(4, "bottle_paper", 1)
    assert len({tuple(it.metadata["placement"]) for it in session}) == 1
    for it in session:
        for m, n in CHANNELS.items():
            x = it.signals[m].samples
            assert x.shape[1] == n and x.shape[0] > 50 and np.all(np.isfinite(x))
    # Same seed, same data.
    run_generation("handheld11", tmp_path / "b", n_objects=2, n_trials=1, progress=False, seed=4)
    other = open_dataset(tmp_path / "b").interaction("bottle_paper/rotate/1")
    for m in CHANNELS:
        np.testing.assert_array_equal(other.signals[m].samples, session[2].signals[m].samples)
    assert math.isfinite(report.sim_seconds) and report.sim_seconds > 10
