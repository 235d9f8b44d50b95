"""A shape-sorter trial (koonce): the random exploration of :mod:`~sensorimotor.sim.scenes.shape_sorter.world`'s plate.

A **trial** follows the paper's random exploration (Section III-C), with positions being
those of the centre of the block's bottom face:

1. start above the hole; sample a point ``P0`` in the exploratory region (a disc around
   the hole, a little below the plate's top) and move towards it until a joint torque
   passes its limit (the board was hit);
2. behaviours, each: a random point ``P1`` in the region, move to
   ``T1 = start + 1.2 (P1 - start)``; a random point ``P2``, move to
   ``T2 = start + 0.9 (P2 - start)``. Every move stops early when a joint torque passes
   its limit, and the arm then holds the posture it has reached;
3. as soon as the block is in its hole (:meth:`ShapeSorterWorld.block_in_hole`: its bottom
   below the plate's top inside the hole's footprint, a geometric fact of the simulation)
   the entry time is recorded and the trial goes on for :attr:`ShapeSorterConfig.after_entry`
   more behaviours; a trial whose block never enters (all mismatched pairs) ends after
   :attr:`ShapeSorterConfig.max_behaviors` behaviours.

The point targets of the behaviours lie below the plate's top (as the paper's pushes
"against the fixture"), so the block slides over the plate pressed against it and drops
into a matching hole when it passes over it well enough aligned; the exploration turns the
block a little about the vertical too (the paper's "rotating").
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from sensorimotor.data import Interaction, Signal
from sensorimotor.errors import InvalidOptionError
from sensorimotor.seeding import streams
from sensorimotor.sim.control import DEFAULT_KD, DEFAULT_KP, Q_NOMINAL, Kinematics, cartesian_segment, down_orientation
from sensorimotor.sim.scenes.arm.world import (
    ARM_JOINTS,
    TIMESTEP,
)
from sensorimotor.sim.scenes.shape_sorter.world import (
    BLOCK_SHAPES,
    PLATE_TOP,
    SHAPESORTER_BEHAVIOR,
    SHAPESORTER_MODALITIES,
    ShapeSorterPair,
    ShapeSorterWorld,
    build_shapesorter_mjcf,
    check_sizes,
    make_shapesorter_catalogue,
)
from sensorimotor.sim.sensors import add_sensor_noise

__all__ = [
    "BLOCK_SHAPES",
    "SHAPESORTER_BEHAVIOR",
    "SHAPESORTER_MODALITIES",
    "ShapeSorterConfig",
    "ShapeSorterPair",
    "ShapeSorterWorld",
    "TrialRecord",
    "build_shapesorter_mjcf",
    "check_sizes",
    "make_shapesorter_catalogue",
    "run_trial",
    "simulate_shapesorter_interaction",
]


# -- the trial -----------------------------------------------------------------------------
@dataclass(frozen=True)
class ShapeSorterConfig:
    """Settings of a shape-sorter trial (defaults: the preset's).

    Attributes
    ----------
    control_rate : float
        Control and recording rate, Hz; must equal 1 / the time step (500 Hz).
    audio : bool
        Must be False (the scene records no sound; presets pass the field).
    modalities : tuple of str
        Of :data:`SHAPESORTER_MODALITIES`.
    torque_noise, torque_offset : float
        Std of the torque sensors' white noise and per-trial offset, N*m.
    position_noise : float
        Std of the joint encoders' noise, rad.
    spike_prob, spike_size : float
        Probability of a torque spike per sample and channel, and its size in noise stds.
    start_height : float
        Height of the block's bottom above the plate's top at the start, m.
    region_radius : float
        Radius of the exploratory region (a disc around the hole's centre), m.
    press_depth : tuple of float
        The region's points lie this far below the plate's top (uniform), m.
    yaw_range : float
        Each target turns the block about the vertical by up to this from the hole's
        orientation, rad.
    start_offset : float
        The starting point lies up to this far from above the hole's centre, m.
    move_speed : float
        Speed of a move's straight line (its duration is distance / speed), m/s.
    move_time : tuple of float
        Shortest and longest duration of one move, s.
    torque_limit_force : float
        A joint's torque limit is the torque a force of this size at the block would put on
        it at most (its Jacobian column's norm times the force), N.
    torque_limit_floor : float
        Least torque limit of a joint, N*m.
    pause : float
        Seconds the arm holds between two moves.
    max_behaviors : int
        Behaviours of a trial whose block never enters its hole.
    after_entry : int
        Behaviours performed after the block has entered its hole.
    """

    control_rate: float = 500.0
    audio: bool = False
    modalities: tuple[str, ...] = ("torque",)
    torque_noise: float = 0.06
    torque_offset: float = 0.03
    position_noise: float = 2e-4
    spike_prob: float = 0.002
    spike_size: float = 10.0
    start_height: float = 0.03
    region_radius: float = 0.015
    press_depth: tuple[float, float] = (0.006, 0.015)
    yaw_range: float = 0.03
    start_offset: float = 0.01
    move_speed: float = 0.012
    move_time: tuple[float, float] = (2.0, 4.5)
    torque_limit_force: float = 40.0
    torque_limit_floor: float = 0.5
    pause: float = 0.5
    max_behaviors: int = 10
    after_entry: int = 5

    def __post_init__(self) -> None:
        if not math.isclose(self.control_rate * TIMESTEP, 1.0, rel_tol=1e-9):
            raise InvalidOptionError("control_rate", self.control_rate, (1.0 / TIMESTEP,))
        if self.audio:
            raise InvalidOptionError("audio", self.audio, (False,))
        for m in self.modalities:
            if m not in SHAPESORTER_MODALITIES:
                raise InvalidOptionError("modality", m, SHAPESORTER_MODALITIES)


@dataclass
class TrialRecord:
    """Noise-free streams and facts of one trial.

    Attributes
    ----------
    torque : ndarray of shape (T, 7)
        Actuator torques, N*m.
    position : ndarray of shape (T, 7)
        Joint angles, rad.
    block : ndarray of shape (T, 3)
        The block's bottom centre, m.
    in_hole : ndarray of shape (T,) of bool
        :meth:`ShapeSorterWorld.block_in_hole` at each step.
    entry_time : float or None
        First time the block was in its hole, s (None: it never entered).
    moves : list of dict
        One per move: ``start`` (s), ``kind`` (``push``, ``t1``, ``t2``), ``behavior``
        (0 for the initial push) and ``stopped`` (whether a torque limit ended it).
    rate : float
        Hz.
    """

    torque: np.ndarray
    position: np.ndarray
    block: np.ndarray
    in_hole: np.ndarray
    entry_time: float | None
    moves: list[dict[str, Any]] = field(default_factory=list)
    rate: float = 500.0

    @property
    def duration(self) -> float:
        return self.torque.shape[0] / self.rate


def _streams(seed: int) -> dict[str, np.random.Generator]:
    return streams(seed, ("exploration", "sensors"))


def _torque_limits(world: ShapeSorterWorld, q: np.ndarray, config: ShapeSorterConfig) -> np.ndarray:
    import mujoco

    m = world.model
    d = mujoco.MjData(m)
    d.qpos[world.arm.arm_qpos] = q
    mujoco.mj_forward(m, d)
    jacp = np.zeros((3, m.nv))
    mujoco.mj_jacSite(m, d, jacp, None, world.site)
    col = np.linalg.norm(jacp[:, world.arm.arm_dofs], axis=0)
    return np.maximum(config.torque_limit_force * col, config.torque_limit_floor)


def _region_point(rng: np.random.Generator, center: np.ndarray, config: ShapeSorterConfig) -> np.ndarray:
    r = config.region_radius * math.sqrt(rng.random())
    a = 2 * math.pi * rng.random()
    depth = rng.uniform(*config.press_depth)
    return np.array([center[0] + r * math.cos(a), center[1] + r * math.sin(a), PLATE_TOP - depth])


def run_trial(pair: ShapeSorterPair, *, seed: int, config: ShapeSorterConfig = ShapeSorterConfig()) -> TrialRecord:
    """Simulate one trial of random exploration with ``pair`` (noise-free streams).

    Parameters
    ----------
    pair : ShapeSorterPair
    seed : int
        Seeds the exploration's random points and turns.
    config : ShapeSorterConfig

    Returns
    -------
    TrialRecord
    """
    import mujoco

    rng = _streams(seed)["exploration"]
    world = ShapeSorterWorld(pair)
    m, d = world.model, world.data
    rate = config.control_rate
    kin = Kinematics(m, world.site, qpos=world.arm.arm_qpos, dofs=world.arm.arm_dofs)
    center = world.hole_center
    off = config.start_offset * math.sqrt(rng.random())
    a0 = 2 * math.pi * rng.random()
    start = np.array([center[0] + off * math.cos(a0), center[1] + off * math.sin(a0), PLATE_TOP + config.start_height])
    q_home = kin.solve(start, down_orientation(0.0), Q_NOMINAL, iterations=300)
    world.reset(q_home)
    limits = _torque_limits(world, q_home, config)
    kp, kd = DEFAULT_KP, DEFAULT_KD

    n_behaviors = config.max_behaviors + config.after_entry
    n_max = round(((1 + 2 * n_behaviors) * config.move_time[1] + (2 + 2 * n_behaviors) * config.pause) * rate) + 10
    torque = np.empty((n_max, 7))
    position = np.empty((n_max, 7))
    block = np.empty((n_max, 3))
    in_hole = np.zeros(n_max, dtype=bool)
    ctrl = d.ctrl
    arm = world.arm
    arm_q = d.qpos[arm.arm_qpos]
    bias = d.qfrc_bias[arm.arm_dofs]
    arm_ctrl = ctrl[arm.arm_actuators]
    act = d.actuator_force[arm.arm_actuators]
    site_pos = d.site_xpos[world.site]
    step1, step2 = mujoco.mj_step1, mujoco.mj_step2
    # The torque guard watches a low-passed (20 ms) load torque, as a real one does.
    alpha = 1.0 - math.exp(-1.0 / (0.02 * rate))

    i = 0
    entry: float | None = None
    moves: list[dict[str, Any]] = []
    q_cmd = np.array(q_home)

    def step(command: np.ndarray) -> None:
        """One control step with feed-forward ``command`` (gravity added), recorded at row i."""
        nonlocal i, entry
        step1(m, d)
        position[i] = arm_q
        np.add(command, bias, out=arm_ctrl)
        step2(m, d)
        torque[i] = act
        block[i] = site_pos
        in_hole[i] = world.block_in_hole()
        if in_hole[i] and entry is None:
            entry = i / rate
        i += 1

    def hold(duration: float) -> None:
        ff = kp * q_cmd
        for _ in range(max(round(duration * rate), 1)):
            if i >= n_max:
                return
            step(ff)

    def move(target: np.ndarray, yaw: float, kind: str, behavior: int) -> None:
        nonlocal q_cmd
        p0 = kin.forward(q_cmd)[0]
        duration = float(np.clip(np.linalg.norm(target - p0) / config.move_speed, *config.move_time))
        traj = cartesian_segment(kin, q_cmd, target, down_orientation(yaw), duration, rate=rate)
        ff = traj.q * kp[None, :] + traj.qd * kd[None, :]
        load = np.zeros(7)
        stopped = False
        moves.append({"start": round(i / rate, 4), "kind": kind, "behavior": behavior})
        for k in range(len(traj)):
            if i >= n_max:
                break
            step(ff[k])
            load += alpha * (act - bias - load)
            if np.any(np.abs(load) > limits):
                stopped = True
                break
        # After a stop the arm holds the posture it reached (the motion's command stops there).
        q_cmd = np.array(arm_q) if stopped else np.array(traj.q[-1])
        moves[-1]["stopped"] = stopped

    def yaw() -> float:
        return float(rng.uniform(-config.yaw_range, config.yaw_range))

    hold(config.pause)
    move(_region_point(rng, center, config), yaw(), "push", 0)
    hold(config.pause)
    behavior = 0
    entered_at: int | None = None
    while True:
        behavior += 1
        p1 = _region_point(rng, center, config)
        move(start + 1.2 * (p1 - start), yaw(), "t1", behavior)
        hold(config.pause)
        p2 = _region_point(rng, center, config)
        move(start + 0.9 * (p2 - start), yaw(), "t2", behavior)
        hold(config.pause)
        if entry is not None and entered_at is None:
            entered_at = behavior
        if entered_at is not None and behavior >= entered_at + config.after_entry:
            break
        if entered_at is None and behavior >= config.max_behaviors:
            break
    return TrialRecord(
        torque=torque[:i].copy(),
        position=position[:i].copy(),
        block=block[:i].copy(),
        in_hole=in_hole[:i].copy(),
        entry_time=entry,
        moves=moves,
        rate=rate,
    )


def simulate_shapesorter_interaction(
    pair: ShapeSorterPair, behavior: str, trial: int, *, seed: int, config: ShapeSorterConfig = ShapeSorterConfig()
) -> Interaction:
    """Simulate one trial as a dataset stores it.

    Parameters
    ----------
    pair : ShapeSorterPair
    behavior : {"explore"}
    trial : int
        Stored as given.
    seed : int
    config : ShapeSorterConfig

    Returns
    -------
    Interaction
        Id ``f"{pair.name}/explore/{trial}"`` with the streams in ``config.modalities``
        and metadata ``seed``, ``block``, ``hole``, ``matched``, ``entry_time`` (s from
        the start, or None), ``in_hole_after_entry`` (fraction of the samples after the
        entry with the block in its hole), ``n_behaviors``, ``moves`` and ``sim_seconds``.
    """
    if behavior != SHAPESORTER_BEHAVIOR:
        raise InvalidOptionError("behavior", behavior, (SHAPESORTER_BEHAVIOR,))
    rec = run_trial(pair, seed=seed, config=config)
    rng = _streams(seed)["sensors"]
    # Both streams are always drawn, in a fixed order: a subset of modalities gets the same values.
    torque = add_sensor_noise(
        rec.torque,
        std=config.torque_noise,
        offset_std=config.torque_offset,
        spike_prob=config.spike_prob,
        spike_size=config.spike_size,
        rng=rng,
    )
    position = add_sensor_noise(rec.position, std=config.position_noise, rng=rng)
    values = {"torque": (torque, "N*m"), "position": (position, "rad")}
    signals = {mod: Signal(values[mod][0], rec.rate, ARM_JOINTS, (values[mod][1],) * 7) for mod in config.modalities}
    after = None
    if rec.entry_time is not None:
        k = round(rec.entry_time * rec.rate)
        after = round(float(rec.in_hole[k:].mean()), 4)
    metadata = {
        "seed": int(seed),
        "block": pair.block,
        "hole": pair.hole,
        "matched": pair.matched,
        "entry_time": None if rec.entry_time is None else round(rec.entry_time, 4),
        "in_hole_after_entry": after,
        "n_behaviors": max((mv["behavior"] for mv in rec.moves), default=0),
        "moves": rec.moves,
        "sim_seconds": round(rec.duration, 4),
    }
    return Interaction(
        id=f"{pair.name}/{SHAPESORTER_BEHAVIOR}/{trial}",
        object=pair.name,
        behavior=SHAPESORTER_BEHAVIOR,
        trial=trial,
        signals=signals,
        start=0.0,
        end=rec.duration,
        metadata=metadata,
    )
