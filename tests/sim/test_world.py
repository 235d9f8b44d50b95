"""The MuJoCo world and the arm's kinematics and trajectories."""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest

mujoco = pytest.importorskip("mujoco")

from sensorimotor.sim.catalogue import ObjectParams, make_catalogue  # noqa: E402
from sensorimotor.sim.control import (  # noqa: E402
    DEFAULT_KD,
    DEFAULT_KP,
    Q_NOMINAL,
    Kinematics,
    cartesian_segment,
    down_orientation,
    feedforward,
    hold_segment,
    min_jerk,
    oscillation_segment,
)
from sensorimotor.sim.scenes.arm.world import (  # noqa: E402
    ARM_ACTUATORS,
    ARM_JOINTS,
    OBJECT_HOME,
    ROLE_CONTENT,
    ROLE_GRIPPER,
    ROLE_OBJECT,
    ROLE_TABLE,
    TORQUE_LIMITS,
    build_mjcf,
    content_layout,
    make_world,
    slosh_params,
)

CYL = ObjectParams("cyl", "test", "cylinder", 0.06, 0.06, 0.12, 0.1, "wood", "none", 0.0, math.inf)


def _representatives() -> list[ObjectParams]:
    cat = make_catalogue("sinapov2011", 50, seed=0)
    seen, out = set(), []
    for o in cat:
        key = (o.shape, o.rigid, o.contents)
        if key not in seen:
            seen.add(key)
            out.append(o)
    return out


@pytest.mark.parametrize("obj", _representatives(), ids=lambda o: o.name)
def test_every_kind_of_object_compiles_and_rests_on_the_table(obj: ObjectParams) -> None:
    world = make_world(obj)
    m, d = world.model, world.data
    assert m.opt.timestep == pytest.approx(0.002)
    assert m.nu == 9
    world.reset(Q_NOMINAL, 0.05, (0.01, -0.01, 0.2), np.random.default_rng(0))
    a = world.obj_qadr
    assert d.qpos[a : a + 2] == pytest.approx([OBJECT_HOME[0] + 0.01, OBJECT_HOME[1] - 0.01])
    # Hold the arm still and let the object (and its contents) settle: nothing flies off.
    q0 = d.qpos[:7].copy()
    for _ in range(250):
        mujoco.mj_step1(m, d)
        d.ctrl[:7] = DEFAULT_KP * q0 + d.qfrc_bias[:7]
        mujoco.mj_step2(m, d)
    assert abs(d.qpos[a + 2]) < 0.005
    assert np.linalg.norm(d.qpos[a : a + 2] - [OBJECT_HOME[0] + 0.01, OBJECT_HOME[1] - 0.01]) < 0.005
    lay = content_layout(obj)
    for q in world.piece_qadr:
        # Pieces (joint coordinates from the cavity's centre) rest on the bottom, inside.
        assert lay is not None
        assert np.all(np.abs(d.qpos[q : q + 3]) <= np.array(lay.inner_half) - lay.radius + 1e-3)
        assert d.qpos[q + 2] < -(lay.inner_half[2] - lay.radius) + lay.radius
    assert float(mujoco.mj_getTotalmass(m)) > obj.mass


def test_geom_roles_and_surfaces() -> None:
    beads = next(o for o in make_catalogue("sinapov2011", 50, seed=0) if o.contents == "beads")
    world = make_world(beads)
    roles = set(world.geom_role.tolist())
    assert {ROLE_TABLE, ROLE_GRIPPER, ROLE_OBJECT, ROLE_CONTENT} <= roles
    for g, role in enumerate(world.geom_role):
        surface = world.geom_surface[g]
        assert (surface is None) == (role == 0)
        if role == ROLE_OBJECT:
            assert surface.material == beads.material and surface.mass == pytest.approx(beads.mass)
        if role == ROLE_CONTENT:
            assert surface.role == "content" and surface.material == "plastic"
    assert world.container_surface.role == "container"
    assert len(world.piece_qadr) == content_layout(beads).n_pieces
    assert len(world.mic_position) == 3


def test_the_objects_contact_parameters_win_over_the_tables_and_the_pads_over_the_objects() -> None:
    # Metal's friction (0.35) is below the table's (0.36): a max rule would give the table's.
    metal = dataclasses.replace(CYL, material="metal")
    world = make_world(metal)
    m, d = world.model, world.data
    world.reset(Q_NOMINAL, 0.05, (0.0, 0.0, 0.0), np.random.default_rng(0))
    q0 = d.qpos[:7].copy()
    for _ in range(100):  # the arm held still, the object settles onto the table
        mujoco.mj_step1(m, d)
        d.ctrl[:7] = DEFAULT_KP * q0 + d.qfrc_bias[:7]
        mujoco.mj_step2(m, d)
    table = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_GEOM, "table")
    shell = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_GEOM, "obj_shell")
    pad = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_GEOM, "pad_left")
    assert m.geom_priority[pad] > m.geom_priority[shell] > m.geom_priority[table]
    on_table = [c for c in d.contact[: d.ncon] if {int(c.geom1), int(c.geom2)} == {table, shell}]
    assert on_table, "the object stands on the table"
    for c in on_table:
        assert c.friction[0] == pytest.approx(m.geom_friction[shell, 0]) != pytest.approx(m.geom_friction[table, 0])
        assert np.allclose(c.solref, m.geom_solref[shell]) and np.allclose(c.solimp, m.geom_solimp[shell])


def test_content_layout_follows_fill() -> None:
    box = ObjectParams("c", "container", "box", 0.07, 0.09, 0.09, 0.05, "cardboard", "beads", 0.2, math.inf)
    low = content_layout(box)
    high = content_layout(dataclasses.replace(box, fill=0.8))
    assert low is not None and high is not None
    assert 4 <= low.n_pieces < high.n_pieces <= 12
    assert high.n_pieces * high.piece_mass == pytest.approx(dataclasses.replace(box, fill=0.8).contents_mass)
    assert content_layout(CYL) is None


def test_slosh_only_with_a_free_surface() -> None:
    half = ObjectParams("b", "bottle", "cylinder", 0.066, 0.066, 0.21, 0.025, "plastic", "water", 0.5, math.inf)
    s = slosh_params(half)
    assert s is not None and 0 < s.mass < half.contents_mass
    assert 1.0 < s.frequency < 10.0
    assert slosh_params(dataclasses.replace(half, fill=1.0)) is None
    assert slosh_params(CYL) is None


def test_mjcf_is_text_with_the_arm() -> None:
    xml = build_mjcf(CYL)
    for name in ("joint1", "joint7", "finger_left", "finger_right", "ft_force", "ft_torque", 'site name="mic"'):
        assert name in xml
    assert 'timestep="0.002"' in xml


def test_min_jerk_and_orientation() -> None:
    s = np.linspace(0, 1, 101)
    pos, vel = min_jerk(s)
    assert pos[0] == 0 and pos[-1] == pytest.approx(1) and vel[0] == 0 and vel[-1] == pytest.approx(0)
    assert np.all(np.diff(pos) >= 0)
    r = down_orientation(0.3)
    assert r @ r.T == pytest.approx(np.eye(3))
    assert r[:, 2] == pytest.approx([0, 0, -1])


def test_ik_reaches_targets_and_trajectories_are_smooth() -> None:
    world = make_world(CYL)
    kin = Kinematics(world.model, world.grip_site, qpos=world.arm.arm_qpos, dofs=world.arm.arm_dofs)
    for target, yaw in [((0.52, 0.0, 0.05), 0.0), ((0.5, 0.05, 0.3), 0.4), ((0.6, -0.03, 0.1), -0.3)]:
        q = kin.solve(np.array(target), down_orientation(yaw), Q_NOMINAL, iterations=200)
        p, r = kin.forward(q)
        assert p == pytest.approx(target, abs=5e-4)
        assert r == pytest.approx(down_orientation(yaw), abs=5e-3)
    q0 = kin.solve(np.array([0.52, 0.0, 0.2]), down_orientation(0.0), Q_NOMINAL, iterations=200)
    traj = cartesian_segment(kin, q0, np.array([0.52, 0.0, 0.05]), down_orientation(0.0), 1.0, rate=500.0)
    assert len(traj) == 500
    assert traj.q[-1] == pytest.approx(kin.solve(np.array([0.52, 0.0, 0.05]), down_orientation(0.0), q0), abs=1e-3)
    # The path stays close to the straight line (vertical here).
    for q in traj.q[::50]:
        p, _ = kin.forward(q)
        assert np.hypot(p[0] - 0.52, p[1]) < 0.003
    assert np.abs(traj.qd[-1]).max() < 1e-6 and np.abs(traj.qd).max() < 2.0
    hold = hold_segment(q0, 0.1, rate=500.0)
    assert len(hold) == 50 and np.all(hold.qd == 0)
    shake = oscillation_segment(q0, np.full(7, 0.1), 2.0, 1.0, rate=500.0)
    assert shake.q[-1] == pytest.approx(q0, abs=1e-9) and np.abs(shake.q - q0).max() > 0.05


def test_feedforward_plus_actuator_bias_is_the_pd_law() -> None:
    rng = np.random.default_rng(0)
    q, qd, q_des, qd_des, bias = (rng.normal(size=7) * 0.1 for _ in range(5))
    world = make_world(CYL)
    m, d = world.model, world.data
    d.qpos[:7], d.qvel[:7] = q, qd
    traj = hold_segment(q_des, 0.002, rate=500.0)
    traj = dataclasses.replace(traj, qd=qd_des[None, :])
    d.ctrl[:7] = feedforward(traj)[0] + bias
    mujoco.mj_forward(m, d)
    limits = np.array(TORQUE_LIMITS)
    # The PD law written out: what the actuators should compute from that control input.
    expected = np.clip(DEFAULT_KP * (q_des - q) + DEFAULT_KD * (qd_des - qd) + bias, -limits, limits)
    assert d.actuator_force[:7] == pytest.approx(expected)


def test_the_arm_layout_is_found_by_name() -> None:
    world = make_world(CYL)
    m, arm = world.model, world.arm
    # The hot loops bind slices of MjData: each must cover exactly the named joints and motors.
    assert [m.joint(i).name for i in range(m.njnt)][arm.arm_qpos] == list(ARM_JOINTS)
    assert [m.actuator(i).name for i in range(m.nu)][arm.arm_actuators] == list(ARM_ACTUATORS)
    assert [m.actuator(i).name for i in range(m.nu)][arm.finger_actuators] == ["grip_left", "grip_right"]
    assert (arm.arm_qpos, arm.arm_dofs, arm.finger_qpos) == (slice(0, 7), slice(0, 7), slice(7, 9))
