"""Hand-held exploration sessions (higy2016): grasp, weigh and rotate an object placed in the hand.

A **session** starts with the hand open, palm up; the experimenter places the object on
the palm (a few millimetres off-centre, turned a little, let go from just above it - the
session's :class:`SessionVariation`), and the robot performs the three exploratory
procedures in sequence without letting go:

``grasp``
    Each finger's motor closes its joints at a constant speed until the series-spring
    misalignment (command - position) of one of its joints passes a threshold - the
    iCub's contact detection - and then holds; the hand then keeps the grasp.
``weigh``
    The forearm moves the hand rapidly up and down three times (a smooth-edged sinusoid).
``rotate``
    The wrist turns the hand about the forearm's axis (pronosupination) by about 75
    degrees and back.

Each procedure is one interaction of the session (the trial number is the session). The
procedures of one session share the seed: :func:`simulate_handheld_interaction` for
``weigh`` simulates the session's grasp first (unrecorded), and for ``rotate`` the grasp
and the weigh, so every interaction is computed on its own (any worker, any order) and
equals what one continuous session would record.

Five modalities, at :attr:`HandheldConfig.record_rate` (100 Hz, the iCub's F/T rate):

``fingers``
    The 7 finger joint positions (rad), with encoder noise.
``springs``
    Command minus measured position of the same joints (rad): the springs' deflection,
    which grows with the force each phalanx exerts.
``ft.raw``
    The six-axis F/T sensor between wrist and hand, in its own (hand) frame: the hand's own
    weight and inertia plus the object's load, with white noise and an offset that drifts
    from session to session.
``ft.wrist``
    A model-based estimate of the object's wrench at the wrist, in the hand frame: the raw
    reading less the offset measured with the empty hand before the session and less the
    hand's own weight and inertia as the robot's (slightly wrong) model predicts them.
``ft.root``
    The same wrench with force and torque turned into the root (world) frame, where the
    object's weight points down whatever the hand's orientation.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from sensorimotor.data import Interaction, ModalitySpec, Signal
from sensorimotor.errors import InvalidOptionError
from sensorimotor.seeding import streams
from sensorimotor.sim.catalogue import ObjectParams
from sensorimotor.sim.control import min_jerk
from sensorimotor.sim.scenes.handheld.world import (
    DISTAL_MAX,
    FINGER_JOINTS,
    FINGERS,
    HAND_TIMESTEP,
    PROXIMAL_MAX,
    make_hand_world,
)
from sensorimotor.sim.sensors import add_sensor_noise

__all__ = [
    "HANDHELD_BEHAVIORS",
    "HANDHELD_MODALITIES",
    "HandheldConfig",
    "ProcedureRecord",
    "SessionVariation",
    "draw_session_variation",
    "run_session",
    "simulate_handheld_interaction",
]

#: The exploratory procedures of a session, in the order they are performed.
HANDHELD_BEHAVIORS = ("grasp", "weigh", "rotate")
#: Modalities a hand-held interaction can carry.
HANDHELD_MODALITIES = ("fingers", "springs", "ft.raw", "ft.wrist", "ft.root")
#: Channel names of the F/T streams.
FT_CHANNELS = ("force.x", "force.y", "force.z", "torque.x", "torque.y", "torque.z")
_FT_UNITS = ("N",) * 3 + ("N*m",) * 3
#: Largest placement offset along the palm's length (x) and across it (y), m.
MAX_OFFSET = (0.01, 0.015)
#: Seconds of the grasp procedure (closing takes about 0.7 s at the default speed).
GRASP_TIME = 1.2
#: Weigh: seconds of the up-and-down motion, of its fade in/out, and of stillness after it.
WEIGH_TIME, WEIGH_RAMP, WEIGH_REST = 1.5, 0.2, 0.25
#: Rotate: seconds to turn, to hold turned, to turn back and to rest.
ROTATE_TURN, ROTATE_HOLD, ROTATE_REST = 0.8, 0.3, 0.2
#: How far the distal joints' commands move per radian of the proximal ones (the coupling).
DISTAL_COUPLING = 1.0

_MODALITY_DESCRIPTIONS = {
    "fingers": (
        "positions of the 7 finger joints (thumb opposition, proximal, distal; index and middle proximal, "
        "distal) from the joint encoders, with encoder noise"
    ),
    "springs": (
        "finger spring misalignment: commanded (motor-predicted) minus measured position of the 7 finger "
        "joints; it grows with the force each phalanx exerts on the object"
    ),
    "ft.raw": (
        "raw 6-axis force/torque sensor between the wrist and the hand, in the sensor (hand) frame: the "
        "hand's own weight and inertia plus the object's load, with noise and a per-session offset drift"
    ),
    "ft.wrist": (
        "model-based estimate of the wrench the object puts on the hand, at the wrist in the hand frame: "
        "raw F/T less its offset measured before the session and less the hand's modelled weight and inertia"
    ),
    "ft.root": (
        "the wrist F/T estimate with force and torque rotated into the root (world) frame, independent of "
        "the hand's orientation"
    ),
}


@dataclass(frozen=True)
class HandheldConfig:
    """Settings of the hand-held scene's recording (defaults: the higy2016 setting).

    Attributes
    ----------
    control_rate : float
        Control rate in Hz; must equal 1 / the MuJoCo time step (500 Hz).
    record_rate : float
        Rate of the recorded streams in Hz; must divide ``control_rate``.
    audio : bool
        Must be False: the scene records no sound (the field exists because presets pass it).
    modalities : tuple of str
        Which streams an interaction carries (of :data:`HANDHELD_MODALITIES`).
    finger_noise : float
        Std of the finger joint encoders' noise, rad (it is in both fingers and springs).
        0.01 rad (0.6 deg): the iCub's finger encoders are Hall-effect sensors, coarser than
        the arm's optical encoders.
    ft_force_noise, ft_torque_noise : float
        Std of the F/T sensor's white noise, N and N*m.
    ft_force_drift, ft_torque_drift : float
        Std of the raw F/T sensor's offset, drawn per session, N and N*m.
    ft_force_tare_error, ft_torque_tare_error : float
        Std of what remains of that offset after the robot measures it with the empty hand
        before the session (what the wrist and root estimates keep of it), N and N*m.
    hand_model_error : float
        Relative error of the robot's model of the hand's mass and inertia: the wrist
        estimate keeps this fraction of the hand's own wrench.
    contact_threshold : float
        Spring misalignment (rad) at which a closing finger is taken to touch and stops.
    close_speed : float
        Speed of the finger motors while closing, rad/s.
    weigh_amplitude : float
        Peak height of the weigh motion about its start, m.
    weigh_frequency : float
        Cycles per second of the weigh motion (3 cycles in :data:`WEIGH_TIME`).
    rotate_angle : float
        How far the wrist turns, rad.
    placement_std : tuple of float
        Std of the object's placement offset along and across the palm, m (clipped at
        :data:`MAX_OFFSET`).
    yaw_range : float
        The object is placed turned about the palm normal by up to this, rad. The default,
        1 rad, is the "varying pose" of the paper's placements by hand: a cylinder lying
        askew across the palm presents an elliptical section up to 1/cos(1) = 1.85 times
        its diameter, so how far the fingers close depends on the placement as much as on
        the object (with 0.3 rad the finger snapshot alone recognised 95% of the grasps,
        twice the paper's best single modality).
    drop_range : tuple of float
        The object is let go between these heights above the palm, m.
    speed_std : float
        Relative std of the session's speed factor (closing, weighing, rotating).
    settle_time : float
        Seconds the placed object is left to come to rest before the grasp.
    """

    control_rate: float = 500.0
    record_rate: float = 100.0
    audio: bool = False
    modalities: tuple[str, ...] = HANDHELD_MODALITIES
    finger_noise: float = 0.01
    ft_force_noise: float = 0.08
    ft_torque_noise: float = 0.004
    ft_force_drift: float = 0.5
    ft_torque_drift: float = 0.025
    ft_force_tare_error: float = 0.03
    ft_torque_tare_error: float = 0.0015
    hand_model_error: float = 0.03
    contact_threshold: float = 0.12
    close_speed: float = 2.0
    weigh_amplitude: float = 0.03
    weigh_frequency: float = 2.0
    rotate_angle: float = 1.3
    placement_std: tuple[float, float] = (0.005, 0.008)
    yaw_range: float = 1.0
    drop_range: tuple[float, float] = (0.001, 0.004)
    speed_std: float = 0.03
    settle_time: float = 0.3

    def __post_init__(self) -> None:
        if not math.isclose(self.control_rate * HAND_TIMESTEP, 1.0, rel_tol=1e-9):
            raise InvalidOptionError("control_rate", self.control_rate, (1.0 / HAND_TIMESTEP,))
        ratio = self.control_rate / self.record_rate if self.record_rate > 0 else math.nan
        if not (ratio >= 1 and math.isclose(ratio, round(ratio), rel_tol=1e-9)):
            divisors = tuple(self.control_rate / k for k in (1, 2, 5, 10))
            raise InvalidOptionError("record_rate", self.record_rate, divisors)
        if self.audio:
            raise InvalidOptionError("audio", self.audio, (False,))
        for m in self.modalities:
            if m not in HANDHELD_MODALITIES:
                raise InvalidOptionError("modality", m, HANDHELD_MODALITIES)

    @property
    def record_every(self) -> int:
        """Control steps per recorded sample."""
        return round(self.control_rate / self.record_rate)

    def modality_specs(self) -> dict[str, ModalitySpec]:
        """Specs (rate, channels, units, description) of the modalities recorded."""
        out = {}
        for m in self.modalities:
            channels, units = (FT_CHANNELS, _FT_UNITS) if m.startswith("ft.") else (FINGER_JOINTS, ("rad",) * 7)
            out[m] = ModalitySpec(m, self.record_rate, channels, units, description=_MODALITY_DESCRIPTIONS[m])
        return out


@dataclass(frozen=True)
class SessionVariation:
    """What differs between two sessions with the same object.

    Attributes
    ----------
    dx, dy : float
        Offset of the object's centre from the palm's centre, along and across the palm, m.
    yaw : float
        Turn of the object about the palm normal, rad.
    drop : float
        Height above the palm it is let go from, m.
    speed : float
        Speed factor of the session's motions (the finger motors, the weigh, the rotation).
    weigh_amplitude : float
        m.
    rotate_angle : float
        rad.
    ft_offset : tuple of float
        The raw F/T sensor's offset during the session (6 values: N, N*m).
    ft_tare_error : tuple of float
        What the wrist and root estimates keep of it (6 values).
    """

    dx: float
    dy: float
    yaw: float
    drop: float
    speed: float
    weigh_amplitude: float
    rotate_angle: float
    ft_offset: tuple[float, ...]
    ft_tare_error: tuple[float, ...]

    @property
    def placement(self) -> tuple[float, float, float]:
        return (self.dx, self.dy, self.yaw)


def draw_session_variation(rng: np.random.Generator, config: HandheldConfig = HandheldConfig()) -> SessionVariation:
    """Draw one session's variation (placement, speeds, the F/T sensor's offset)."""
    std = np.asarray(config.placement_std, dtype=float)
    dx, dy = np.clip(rng.normal(0.0, 1.0, size=2) * std, -np.asarray(MAX_OFFSET), np.asarray(MAX_OFFSET))
    yaw = float(rng.uniform(-config.yaw_range, config.yaw_range))
    drop = float(rng.uniform(*config.drop_range))
    s = config.speed_std
    speed = float(1.0 + np.clip(rng.normal(0.0, s), -2.5 * s, 2.5 * s))
    amplitude = float(config.weigh_amplitude * (1.0 + 0.03 * np.clip(rng.normal(), -2.5, 2.5)))
    angle = float(config.rotate_angle + 0.03 * np.clip(rng.normal(), -2.5, 2.5))
    drift = np.array([config.ft_force_drift] * 3 + [config.ft_torque_drift] * 3)
    tare = np.array([config.ft_force_tare_error] * 3 + [config.ft_torque_tare_error] * 3)
    offset = rng.normal(size=6) * drift
    tare_error = rng.normal(size=6) * tare
    return SessionVariation(
        dx=float(dx),
        dy=float(dy),
        yaw=yaw,
        drop=drop,
        speed=speed,
        weigh_amplitude=amplitude,
        rotate_angle=angle,
        ft_offset=tuple(float(v) for v in offset),
        ft_tare_error=tuple(float(v) for v in tare_error),
    )


@dataclass
class ProcedureRecord:
    """Noise-free streams of one exploratory procedure, at the record rate.

    Attributes
    ----------
    behavior : str
    fingers : ndarray of shape (T, 7)
        Finger joint positions, rad.
    commands : ndarray of shape (T, 7)
        Their motor commands, rad.
    ft_raw : ndarray of shape (T, 6)
        F/T sensor reading (hand frame), N and N*m, without offset or noise.
    object_wrench : ndarray of shape (T, 6)
        What the hand exerts on the object, at the wrist in the hand frame.
    hand_rotation : ndarray of shape (T, 3, 3)
        Orientation of the hand (and sensor) frame in the root frame.
    object_position : ndarray of shape (T, 3)
        Object frame (centre of its bottom) in the hand frame, m; for tests and plots.
    squeeze : ndarray of shape (T,) or None
        Compression of a compliant object, m (positive when squeezed).
    rate : float
        Hz.
    metadata : dict
    """

    behavior: str
    fingers: np.ndarray
    commands: np.ndarray
    ft_raw: np.ndarray
    object_wrench: np.ndarray
    hand_rotation: np.ndarray
    object_position: np.ndarray
    squeeze: np.ndarray | None
    rate: float
    metadata: dict[str, Any] = field(default_factory=dict)

    @property
    def n_samples(self) -> int:
        return int(self.fingers.shape[0])

    @property
    def duration(self) -> float:
        """Recorded seconds."""
        return self.n_samples / self.rate

    @property
    def hand_wrench(self) -> np.ndarray:
        """The hand's own share of the F/T reading (its weight and inertia), shape (T, 6)."""
        return self.ft_raw - self.object_wrench


def _streams(seed: int) -> dict[str, np.random.Generator]:
    return streams(seed, ("session", *HANDHELD_BEHAVIORS))


def _weigh_profile(n: int, dt: float, var: SessionVariation, config: HandheldConfig) -> np.ndarray:
    """Forearm height command (m) at each of ``n`` steps of the weigh procedure."""
    t = np.arange(1, n + 1) * dt * var.speed
    env = min_jerk(t / WEIGH_RAMP)[0] * min_jerk((WEIGH_TIME - t) / WEIGH_RAMP)[0]
    return var.weigh_amplitude * env * np.sin(2 * math.pi * config.weigh_frequency * t)


def _rotate_profile(n: int, dt: float, var: SessionVariation) -> np.ndarray:
    """Wrist roll command (rad) at each of ``n`` steps of the rotate procedure."""
    t = np.arange(1, n + 1) * dt * var.speed
    out = min_jerk(t / ROTATE_TURN)[0] - min_jerk((t - ROTATE_TURN - ROTATE_HOLD) / ROTATE_TURN)[0]
    return var.rotate_angle * out


def _durations(var: SessionVariation) -> dict[str, float]:
    sp = var.speed
    return {
        "grasp": GRASP_TIME / sp,
        "weigh": (WEIGH_TIME + WEIGH_REST) / sp,
        "rotate": (2 * ROTATE_TURN + ROTATE_HOLD + ROTATE_REST) / sp,
    }


def run_session(
    obj: ObjectParams, *, seed: int, until: str = "rotate", config: HandheldConfig = HandheldConfig()
) -> dict[str, ProcedureRecord]:
    """Simulate one session up to and including procedure ``until``.

    Parameters
    ----------
    obj : ObjectParams
    seed : int
        The session's seed (placement, speeds, sensor offset).
    until : {"grasp", "weigh", "rotate"}
        Last procedure simulated; a shorter session records the same values for the
        procedures it has.
    config : HandheldConfig

    Returns
    -------
    dict of str to ProcedureRecord
        One per procedure performed, in order.
    """
    import mujoco

    if until not in HANDHELD_BEHAVIORS:
        raise InvalidOptionError("behavior", until, HANDHELD_BEHAVIORS)
    var = draw_session_variation(_streams(seed)["session"], config)
    world = make_hand_world(obj)
    m, d = world.model, world.data
    world.reset(var.placement, var.drop)
    dt = 1.0 / config.control_rate
    every = config.record_every
    fq = world.finger_qadr
    fctrl = world.finger_ctrl
    lift, roll = world.lift_ctrl, world.roll_ctrl
    oa, sq = world.obj_qadr, world.squeeze_qadr
    fa, ta = world.ft_force_adr, world.ft_torque_adr
    site = world.ft_site
    step = mujoco.mj_step

    for _ in range(max(round(config.settle_time * config.control_rate), 1)):
        step(m, d)

    commands = np.array(d.ctrl[fctrl], dtype=float)
    caps = np.full(7, PROXIMAL_MAX)
    caps[[idx[1] for idx in FINGERS.values()]] = DISTAL_MAX
    closing = {f: True for f in FINGERS}
    stop_times: dict[str, float | None] = dict.fromkeys(FINGERS)
    durations = _durations(var)
    out: dict[str, ProcedureRecord] = {}
    t_sim = config.settle_time
    for behavior in HANDHELD_BEHAVIORS[: HANDHELD_BEHAVIORS.index(until) + 1]:
        n = max(round(durations[behavior] * config.control_rate), 1)
        if behavior == "weigh":
            lift_cmd = _weigh_profile(n, dt, var, config)
        elif behavior == "rotate":
            roll_cmd = _rotate_profile(n, dt, var)
        n_rec = n // every
        rec: dict[str, np.ndarray] = {
            "fingers": np.empty((n_rec, 7)),
            "commands": np.empty((n_rec, 7)),
            "ft_raw": np.empty((n_rec, 6)),
            "object_wrench": np.empty((n_rec, 6)),
            "hand_rotation": np.empty((n_rec, 3, 3)),
            "object_position": np.empty((n_rec, 3)),
        }
        squeeze = np.empty(n_rec) if sq >= 0 else None
        dq_close = config.close_speed * var.speed * dt
        for k in range(n):
            if behavior == "grasp":
                misalignment = commands - d.qpos[fq]
                for finger, (jp, jd) in FINGERS.items():
                    if not closing[finger]:
                        continue
                    if misalignment[jp] > config.contact_threshold or misalignment[jd] > config.contact_threshold:
                        closing[finger] = False
                        stop_times[finger] = round(k * dt, 6)
                        continue
                    commands[jp] = min(commands[jp] + dq_close, caps[jp])
                    commands[jd] = min(commands[jd] + DISTAL_COUPLING * dq_close, caps[jd])
                d.ctrl[fctrl] = commands
            elif behavior == "weigh":
                d.ctrl[lift] = lift_cmd[k]
            else:
                d.ctrl[roll] = roll_cmd[k]
            step(m, d)
            if (k + 1) % every:
                continue
            i = (k + 1) // every - 1
            rec["fingers"][i] = d.qpos[fq]
            rec["commands"][i] = commands
            rec["ft_raw"][i, :3] = d.sensordata[fa : fa + 3]
            rec["ft_raw"][i, 3:] = d.sensordata[ta : ta + 3]
            rec["object_wrench"][i] = world.object_wrench()
            rot = d.site_xmat[site].reshape(3, 3)
            rec["hand_rotation"][i] = rot
            rec["object_position"][i] = rot.T @ (d.qpos[oa : oa + 3] - d.site_xpos[site])
            if squeeze is not None:
                squeeze[i] = -d.qpos[sq]
        t_sim += n * dt
        meta: dict[str, Any] = {
            "placement": [round(var.dx, 6), round(var.dy, 6), round(var.yaw, 6)],
            "sim_seconds": round(t_sim, 6),
        }
        if behavior == "grasp":
            meta["finger_stop_times"] = dict(stop_times)
        out[behavior] = ProcedureRecord(
            behavior=behavior, squeeze=squeeze, rate=config.record_rate, metadata=meta, **rec
        )
    return out


def _noisy_signals(
    record: ProcedureRecord, var: SessionVariation, config: HandheldConfig, rng: np.random.Generator
) -> dict[str, Signal]:
    # Every stream is drawn whatever the modalities, in a fixed order, so a subset of the
    # modalities gets exactly the same values.
    fingers = add_sensor_noise(record.fingers, std=config.finger_noise, rng=rng)
    ft_std = np.array([config.ft_force_noise] * 3 + [config.ft_torque_noise] * 3)
    raw = add_sensor_noise(record.ft_raw, std=ft_std, rng=rng) + np.asarray(var.ft_offset)
    # The robot subtracts the offset it measured before the session and its model's
    # prediction of the hand's own load (wrong by hand_model_error).
    tared = raw - (np.asarray(var.ft_offset) + np.asarray(var.ft_tare_error))
    wrist = tared - (1.0 + config.hand_model_error) * record.hand_wrench
    rot = record.hand_rotation
    root = np.concatenate(
        [np.einsum("tij,tj->ti", rot, wrist[:, :3]), np.einsum("tij,tj->ti", rot, wrist[:, 3:])], axis=1
    )
    values = {
        "fingers": fingers,
        # Motor encoders are far finer than the joints' magnetic ones: the spring cue
        # inherits the joint encoders' noise.
        "springs": record.commands - fingers,
        "ft.raw": raw,
        "ft.wrist": wrist,
        "ft.root": root,
    }
    specs = config.modality_specs()
    return {
        name: Signal(values[name], record.rate, spec.channels or (), spec.units or ()) for name, spec in specs.items()
    }


def simulate_handheld_interaction(
    obj: ObjectParams, behavior: str, trial: int, *, seed: int, config: HandheldConfig = HandheldConfig()
) -> Interaction:
    """Simulate one procedure of one session as a dataset stores it.

    Parameters
    ----------
    obj : ObjectParams
    behavior : {"grasp", "weigh", "rotate"}
    trial : int
        The session number (1-based), stored as given.
    seed : int
        The session's seed, the same for its three procedures (the generator derives it
        from the dataset's seed, the object and the session).
    config : HandheldConfig

    Returns
    -------
    Interaction
        Id ``f"{obj.name}/{behavior}/{trial}"``, with the streams in ``config.modalities``
        and metadata ``seed``, ``session``, ``placement`` ([dx, dy, yaw]), ``sim_seconds``
        (simulated time, the session's earlier procedures included) and, for a grasp, the
        time each finger stopped closing.
    """
    if behavior not in HANDHELD_BEHAVIORS:
        raise InvalidOptionError("behavior", behavior, HANDHELD_BEHAVIORS)
    records = run_session(obj, seed=seed, until=behavior, config=config)
    record = records[behavior]
    rngs = _streams(seed)
    var = draw_session_variation(rngs["session"], config)
    signals = _noisy_signals(record, var, config, rngs[behavior])
    metadata = {"seed": int(seed), "session": int(trial), **record.metadata}
    return Interaction(
        id=f"{obj.name}/{behavior}/{trial}",
        object=obj.name,
        behavior=behavior,
        trial=trial,
        signals=signals,
        start=0.0,
        end=record.duration,
        metadata=metadata,
    )
