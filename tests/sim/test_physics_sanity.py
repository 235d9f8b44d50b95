"""Physical sanity of the simulated robot, as the issue lists it.

Each comparison runs the same trial seed on objects that differ in one property only, so
the placement, grasp and speed variation are shared and only the physics differs.
"""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest

pytest.importorskip("mujoco")

from sensorimotor.sim.catalogue import ObjectParams
from sensorimotor.sim.scenes.arm.episode import EpisodeResult, SimConfig, run_episode, simulate_interaction

BASE = ObjectParams("probe", "probe", "cylinder", 0.06, 0.06, 0.12, 0.05, "wood", "none", 0.0, math.inf)
SEEDS = (0, 1)


def _hold_torque(ep: EpisodeResult) -> np.ndarray:
    """Mean |torque| of the shoulder (joint 2) and elbow (joint 4) while holding the object up."""
    start = dict(ep.phases)["hold"]
    return np.abs(ep.torque[start:, [1, 3]]).mean(axis=0)


@pytest.mark.parametrize("seed", SEEDS)
def test_heavier_objects_need_more_lift_torque(seed: int) -> None:
    light, heavy = (dataclasses.replace(BASE, name=f"m{m}", shell_mass=m) for m in (0.05, 0.6))
    ep_light, ep_heavy = run_episode(light, "lift", seed=seed), run_episode(heavy, "lift", seed=seed)
    # Both were lifted.
    for ep in (ep_light, ep_heavy):
        assert ep.object_position[-1, 2] > 0.1
    t_light, t_heavy = _hold_torque(ep_light), _hold_torque(ep_heavy)
    # 0.55 kg more at ~0.5 m from the shoulder and ~0.25 m from the elbow.
    assert t_heavy[0] - t_light[0] > 1.5
    assert t_heavy[1] - t_light[1] > 0.7


def _press_torque(ep: EpisodeResult) -> float:
    """Largest change of the shoulder torque while pressing and holding the press."""
    phases = dict(ep.phases)
    start, end = phases["press"], phases["retract"]
    return float(np.abs(ep.torque[start:end, 1] - ep.torque[start, 1]).max())


@pytest.mark.parametrize("seed", SEEDS)
def test_crushing_a_soft_object_reaches_a_lower_peak_torque(seed: int) -> None:
    rigid = BASE
    soft = dataclasses.replace(BASE, name="soft", material="foam", stiffness=300.0, shell_mass=0.02)
    ep_rigid, ep_soft = run_episode(rigid, "crush", seed=seed), run_episode(soft, "crush", seed=seed)
    assert ep_soft.crush is not None and ep_soft.crush.max() > 0.02  # it yielded by centimetres
    assert _press_torque(ep_soft) < 0.6 * _press_torque(ep_rigid)
    f_rigid = np.linalg.norm(ep_rigid.ft[:, :3], axis=1).max()
    f_soft = np.linalg.norm(ep_soft.ft[:, :3], axis=1).max()
    assert f_soft < 0.6 * f_rigid


def test_crush_torque_depends_on_stiffness() -> None:
    torques = []
    for k in (300.0, 800.0):
        obj = dataclasses.replace(BASE, name=f"k{k}", material="foam", stiffness=k, shell_mass=0.02)
        torques.append(_press_torque(run_episode(obj, "crush", seed=0)))
    assert torques[0] < torques[1]


def test_shaking_beads_rattles_and_an_empty_container_does_not() -> None:
    empty = dataclasses.replace(BASE, name="empty", material="plastic")
    beads = dataclasses.replace(empty, name="beads", contents="beads", fill=0.4)
    ep_empty, ep_beads = run_episode(empty, "shake", seed=0), run_episode(beads, "shake", seed=0)
    rattles = [e for e in ep_beads.events if e.kind == "rattle"]
    assert not [e for e in ep_empty.events if e.kind == "rattle"]
    assert len(rattles) > 100
    assert {e.b.role for e in rattles} <= {"container", "content"} and {e.a.role for e in rattles} == {"content"}
    assert max(e.speed for e in rattles) > 0.1


def test_a_dropped_object_hits_the_table() -> None:
    metal = dataclasses.replace(BASE, name="metal", material="metal", shell_mass=0.3)
    ep = run_episode(metal, "drop", seed=1)
    impacts = [e for e in ep.events if e.kind == "impact" and e.b.role == "table"]
    assert impacts and impacts[0].speed > 1.0 and impacts[0].a.material == "metal"
    # Nothing touches the table while the object is still held.
    assert impacts[0].t > 0.2


def test_same_seed_same_arrays_different_trials_differ() -> None:
    cfg = SimConfig(audio=False)
    a = simulate_interaction(BASE, "push", 1, seed=42, config=cfg)
    b = simulate_interaction(BASE, "push", 1, seed=42, config=cfg)
    c = simulate_interaction(BASE, "push", 2, seed=43, config=cfg)
    for m in a.signals:
        assert np.array_equal(a.signals[m].samples, b.signals[m].samples)
    pa, pc = a.signals["position"].samples, c.signals["position"].samples
    n = min(len(pa), len(pc))
    assert np.abs(pa[:n] - pc[:n]).max() > 0.005
