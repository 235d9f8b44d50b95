"""One simulated interaction: build the world, run a behaviour, record what the robot senses.

:func:`run_episode` gives the noise-free physics (arrays and contact events);
:func:`simulate_interaction` adds sensor noise and sound and returns an
:class:`~sensorimotor.data.Interaction` ready for a dataset. All randomness comes from the
``seed``: :func:`sensorimotor.seeding.streams` derives independent, named streams for the
trial variation, the contents' starting positions, the sensor noise and the audio, so e.g.
turning audio off does not change the torques.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from sensorimotor.data import Interaction, Signal
from sensorimotor.errors import InvalidOptionError
from sensorimotor.seeding import streams
from sensorimotor.sim.catalogue import ObjectParams
from sensorimotor.sim.control import (
    Q_NOMINAL,
    JointTrajectory,
    Kinematics,
    cartesian_segment,
    down_orientation,
    feedforward,
    hold_segment,
    oscillation_segment,
)
from sensorimotor.sim.events import ContactEvent
from sensorimotor.sim.scenes.arm.behaviors import (
    BEHAVIORS,
    Script,
    Segment,
    TrialVariation,
    draw_variation,
    make_script,
)
from sensorimotor.sim.scenes.arm.world import ARM_JOINTS, FINGER_JOINTS, TIMESTEP, make_world
from sensorimotor.sim.sensors import ContactEventDetector, add_sensor_noise

__all__ = ["BEHAVIORS", "EpisodeResult", "SimConfig", "run_episode", "simulate_interaction"]

#: Modalities a simulated interaction can carry.
MODALITIES = ("torque", "position", "ft.wrist", "fingers", "audio")
#: Channel names of the wrist force/torque sensor.
FT_CHANNELS = ("force.x", "force.y", "force.z", "torque.x", "torque.y", "torque.z")
#: Unit of the audio channel.
AUDIO_UNIT = "int16 PCM (full scale 32768)"


@dataclass(frozen=True)
class SimConfig:
    """Settings of the simulated robot's recording (defaults: the realistic setting).

    Attributes
    ----------
    control_rate : float
        Control and recording rate in Hz; must equal 1 / the MuJoCo time step (500 Hz).
    audio : bool
        Synthesise the audio modality (needs :mod:`sensorimotor.sim.audio`).
    audio_rate : int
        Audio sample rate in Hz.
    modalities : tuple of str
        Which signals an interaction carries (of :data:`MODALITIES`).
    torque_noise : float
        Std of the joint torque sensors' white noise, N*m.
    torque_offset : float
        Std of each torque sensor's per-trial offset, N*m.
    position_noise : float
        Std of the joint encoders' noise, rad.
    ft_force_noise : float
        Std of the wrist force sensor's noise, N.
    ft_torque_noise : float
        Std of the wrist torque sensor's noise, N*m.
    finger_noise : float
        Std of the finger position sensors' noise, m.
    spike_prob : float
        Probability that one sample of one channel (torque, F/T) is a spike.
    spike_size : float
        Typical spike amplitude in units of the channel's noise std.
    placement_std : float
        Std of the object's placement offset per axis, m.
    yaw_range : float
        Largest placement yaw, rad.
    aim_std : float
        Std of the robot's execution error (where its motions go), m.
    track_object : bool
        Aim the motions at the object's actual placement (a robot with vision) instead of
        replaying the same motions at the home spot (the papers' robots).
    speed_std : float
        Relative std of the behaviour speed from trial to trial.
    settle_time : float
        Seconds simulated before anything else so the object and contents come to rest.
    impact_speed : float
        Least approach speed (m/s) of a recorded impact or rattle event.
    slide_speed : float
        Least slip speed (m/s) of a recorded slide event.
    lift_to : float or None
        Lift grasped objects to this grip-site height above the table (m) rather than
        a fixed distance above the grasp (see :func:`~sensorimotor.sim.scenes.arm.behaviors.make_script`).
    """

    control_rate: float = 500.0
    audio: bool = True
    audio_rate: int = 44100
    modalities: tuple[str, ...] = ("torque", "position", "ft.wrist", "fingers", "audio")
    torque_noise: float = 0.06
    torque_offset: float = 0.03
    position_noise: float = 2e-4
    ft_force_noise: float = 0.15
    ft_torque_noise: float = 0.01
    finger_noise: float = 5e-5
    spike_prob: float = 0.002
    spike_size: float = 10.0
    placement_std: float = 0.006
    yaw_range: float = 0.25
    aim_std: float = 0.002
    track_object: bool = False
    speed_std: float = 0.02
    settle_time: float = 0.15
    impact_speed: float = 0.01
    slide_speed: float = 0.01
    lift_to: float | None = None

    def __post_init__(self) -> None:
        if not math.isclose(self.control_rate * TIMESTEP, 1.0, rel_tol=1e-9):
            raise InvalidOptionError("control_rate", self.control_rate, (1.0 / TIMESTEP,))
        for m in self.modalities:
            if m not in MODALITIES:
                raise InvalidOptionError("modality", m, MODALITIES)


@dataclass
class EpisodeResult:
    """Noise-free output of one episode.

    Attributes
    ----------
    torque : ndarray of shape (T, 7)
        Actuator torques applied at each step, N*m.
    position : ndarray of shape (T, 7)
        Joint angles, rad.
    velocity : ndarray of shape (T, 7)
        Joint speeds, rad/s.
    ft : ndarray of shape (T, 6)
        Wrist force (N) and torque (N*m) in the sensor frame, tared with the gripper empty
        before the behaviour.
    fingers : ndarray of shape (T, 2)
        Finger joint positions, m.
    events : list of ContactEvent
        Sound-making contact events, times from the recording start.
    rate : float
        Sample rate of the arrays, Hz.
    variation : TrialVariation
    script : Script
    object_position : ndarray of shape (T, 3)
        Position of the object's frame (bottom centre), m; for tests and plots.
    crush : ndarray of shape (T,) or None
        Compression of a compliant object, m (positive when compressed).
    phases : list of (str, int)
        Label and first recorded step of each recorded segment.
    metadata : dict
    """

    torque: np.ndarray
    position: np.ndarray
    velocity: np.ndarray
    ft: np.ndarray
    fingers: np.ndarray
    events: list[ContactEvent]
    rate: float
    variation: TrialVariation
    script: Script
    object_position: np.ndarray
    crush: np.ndarray | None
    phases: list[tuple[str, int]] = field(default_factory=list)
    metadata: dict[str, Any] = field(default_factory=dict)

    @property
    def n_steps(self) -> int:
        return int(self.torque.shape[0])

    @property
    def duration(self) -> float:
        """Recorded seconds."""
        return self.n_steps / self.rate


def _streams(seed: int) -> dict[str, np.random.Generator]:
    return streams(seed, ("variation", "pieces", "sensors", "audio"))


def _trajectory(seg: Segment, kin: Kinematics, q_cmd: np.ndarray, rate: float) -> JointTrajectory:
    if seg.kind == "move":
        assert seg.position is not None and seg.yaw is not None
        return cartesian_segment(
            kin, q_cmd, np.asarray(seg.position, float), down_orientation(seg.yaw), seg.duration, rate=rate
        )
    if seg.kind == "shake":
        assert seg.amplitude is not None
        return oscillation_segment(q_cmd, np.asarray(seg.amplitude, float), seg.frequency, seg.duration, rate=rate)
    return hold_segment(q_cmd, seg.duration, rate=rate)


def run_episode(
    obj: ObjectParams, behavior: str, *, seed: int, config: SimConfig = SimConfig()
) -> EpisodeResult:
    """Simulate ``behavior`` on ``obj`` and record the ideal sensor streams and events.

    Parameters
    ----------
    obj : ObjectParams
    behavior : str
        One of :data:`BEHAVIORS`.
    seed : int
        Seeds the trial variation and the contents' starting positions.
    config : SimConfig

    Returns
    -------
    EpisodeResult
    """
    import mujoco

    if behavior not in BEHAVIORS:
        raise InvalidOptionError("behavior", behavior, BEHAVIORS)
    rngs = _streams(seed)
    var = draw_variation(
        obj,
        rngs["variation"],
        placement_std=config.placement_std,
        yaw_range=config.yaw_range,
        aim_std=config.aim_std,
        track_object=config.track_object,
        speed_std=config.speed_std,
    )
    script = make_script(behavior, obj, var, lift_to=config.lift_to)
    world = make_world(obj)
    m, d = world.model, world.data
    rate = config.control_rate
    kin = Kinematics(m, world.grip_site, qpos=world.arm.arm_qpos, dofs=world.arm.arm_dofs)
    q_cmd = kin.solve(
        np.asarray(script.start_position, float), down_orientation(script.start_yaw), Q_NOMINAL, iterations=300
    )
    world.reset(q_cmd, script.start_finger, var.placement, rngs["pieces"])

    segments = [Segment("hold", config.settle_time, record=False, label="settle"), *script.segments]
    n_max = sum(max(round(s.duration * rate), 1) for s in segments if s.record)
    # Whole rows of MuJoCo's state are logged (one copy each per step) and split afterwards.
    qpos_log = np.empty((n_max, m.nq))
    velocity = np.empty((n_max, 7))
    torque = np.empty((n_max, 7))
    sens_log = np.empty((n_max, m.nsensordata))
    detector = ContactEventDetector(
        world, dt=1.0 / rate, impact_speed=config.impact_speed, slide_speed=config.slide_speed
    )

    # Views into MjData stay valid for its lifetime: bind them once for the hot loop.
    qpos, ctrl = d.qpos, d.ctrl
    arm = world.arm
    arm_v = d.qvel[arm.arm_dofs]
    bias = d.qfrc_bias[arm.arm_dofs]
    arm_ctrl = ctrl[arm.arm_actuators]
    finger_ctrl = ctrl[arm.finger_actuators]
    act = d.actuator_force[arm.arm_actuators]
    sens = d.sensordata
    fa, ta = world.ft_force_adr, world.ft_torque_adr
    step1, step2 = mujoco.mj_step1, mujoco.mj_step2

    finger_cmd = float(script.start_finger)
    i = 0
    recording = False
    ft_tare = np.zeros(6)
    phases: list[tuple[str, int]] = []
    for seg in segments:
        traj = _trajectory(seg, kin, q_cmd, rate)
        ff = feedforward(traj)
        n = len(traj)
        f_end = finger_cmd if seg.finger is None else float(seg.finger)
        ramp_n = max(round((seg.finger_time if seg.finger_time is not None else seg.duration) * rate), 1)
        finger_traj = f_end + (finger_cmd - f_end) * np.clip(1.0 - np.arange(1, n + 1) / ramp_n, 0.0, 1.0)
        if seg.record and not recording:
            recording = True
            detector.start()
        guard = seg.guard_force
        guard_tare = np.array(sens[fa : fa + 3])
        guard_f = np.zeros(3)
        alpha = 1.0 - math.exp(-1.0 / (0.02 * rate))
        if seg.record:
            phases.append((seg.label, i))
        stopped_at = n - 1
        for k in range(n):
            step1(m, d)
            if seg.record:
                qpos_log[i] = qpos
                velocity[i] = arm_v
            np.add(ff[k], bias, out=arm_ctrl)
            finger_ctrl[:] = finger_traj[k]
            step2(m, d)
            if seg.record:
                torque[i] = act
                sens_log[i] = sens
                detector.step(i / rate)
                i += 1
            if guard is not None:
                # The guard watches a low-passed force (20 ms), as a real one does, so the
                # transient of first contact does not end the press before it has pressed.
                guard_f += alpha * (sens[fa : fa + 3] - guard_tare - guard_f)
                if float(guard_f @ guard_f) > guard * guard:
                    stopped_at = k
                    break
        q_cmd = np.array(traj.q[stopped_at])
        finger_cmd = float(finger_traj[stopped_at])
        if seg is segments[0]:
            # Tare the wrist sensor once settled, with the gripper empty (as before a trial).
            ft_tare = np.concatenate([sens[fa : fa + 3], sens[ta : ta + 3]])

    ft_rec = np.concatenate([sens_log[:i, fa : fa + 3], sens_log[:i, ta : ta + 3]], axis=1) - ft_tare
    oa, ca = world.obj_qadr, world.crush_qadr
    metadata = {
        "seed": int(seed),
        "placement": [round(var.dx, 6), round(var.dy, 6), round(var.yaw, 6)],
        "n_events": len(detector.events),
        "sim_seconds": round(i / rate, 6),
        "grasp_height": round(var.grasp_height, 6),
        "mic_position": list(world.mic_position),
        "events_by_kind": {k: sum(e.kind == k for e in detector.events) for k in ("impact", "slide", "rattle")},
    }
    return EpisodeResult(
        torque=torque[:i].copy(),
        position=qpos_log[:i, arm.arm_qpos].copy(),
        velocity=velocity[:i].copy(),
        ft=ft_rec,
        fingers=qpos_log[:i, arm.finger_qpos].copy(),
        events=detector.events,
        rate=rate,
        variation=var,
        script=script,
        object_position=qpos_log[:i, oa : oa + 3].copy(),
        crush=None if ca < 0 else -qpos_log[:i, ca].copy(),
        phases=phases,
        metadata=metadata,
    )


def _noisy_signals(ep: EpisodeResult, config: SimConfig, rng: np.random.Generator) -> dict[str, Signal]:
    out: dict[str, Signal] = {}
    rate = ep.rate
    mods = config.modalities
    # Streams are drawn in a fixed order whatever the modalities, so a subset of
    # modalities gets exactly the same noise on each.
    torque = add_sensor_noise(
        ep.torque,
        std=config.torque_noise,
        offset_std=config.torque_offset,
        spike_prob=config.spike_prob,
        spike_size=config.spike_size,
        rng=rng,
    )
    position = add_sensor_noise(ep.position, std=config.position_noise, rng=rng)
    ft_std = np.array([config.ft_force_noise] * 3 + [config.ft_torque_noise] * 3)
    ft = add_sensor_noise(ep.ft, std=ft_std, spike_prob=config.spike_prob, spike_size=config.spike_size, rng=rng)
    fingers = add_sensor_noise(ep.fingers, std=config.finger_noise, rng=rng)
    if "torque" in mods:
        out["torque"] = Signal(torque, rate, ARM_JOINTS, ("N*m",) * 7)
    if "position" in mods:
        out["position"] = Signal(position, rate, ARM_JOINTS, ("rad",) * 7)
    if "ft.wrist" in mods:
        out["ft.wrist"] = Signal(ft, rate, FT_CHANNELS, ("N",) * 3 + ("N*m",) * 3)
    if "fingers" in mods:
        out["fingers"] = Signal(fingers, rate, FINGER_JOINTS, ("m",) * 2)
    return out


def _audio_signal(ep: EpisodeResult, config: SimConfig, rng: np.random.Generator) -> Signal | None:
    try:
        from sensorimotor.sim.audio import synthesize_audio
    except ImportError:
        return None
    samples = synthesize_audio(
        ep.events,
        duration=ep.duration,
        motor_speeds=ep.velocity,
        motor_rate=ep.rate,
        rate=config.audio_rate,
        rng=rng,
    )
    samples = np.asarray(samples, dtype=np.int16).reshape(-1, 1)
    return Signal(samples, float(config.audio_rate), ("mic",), (AUDIO_UNIT,))


def simulate_interaction(
    obj: ObjectParams, behavior: str, trial: int, *, seed: int, config: SimConfig = SimConfig()
) -> Interaction:
    """Simulate one interaction as a dataset would store it.

    Parameters
    ----------
    obj : ObjectParams
    behavior : str
        One of :data:`BEHAVIORS`.
    trial : int
        Trial number (1-based), stored as given.
    seed : int
        The only source of randomness (placement, grasp, speed, noise, sound).
    config : SimConfig

    Returns
    -------
    Interaction
        Id ``f"{obj.name}/{behavior}/{trial}"``, with the signals in ``config.modalities``
        (audio only when ``config.audio`` and the audio module is available) and metadata
        ``seed``, ``placement`` ([dx, dy, yaw]), ``n_events``, ``sim_seconds`` and a few more.
    """
    ep = run_episode(obj, behavior, seed=seed, config=config)
    rngs = _streams(seed)
    signals = _noisy_signals(ep, config, rngs["sensors"])
    if config.audio and "audio" in config.modalities:
        audio = _audio_signal(ep, config, rngs["audio"])
        if audio is not None:
            signals["audio"] = audio
    metadata: Mapping[str, Any] = dict(ep.metadata)
    return Interaction(
        id=f"{obj.name}/{behavior}/{trial}",
        object=obj.name,
        behavior=behavior,
        trial=trial,
        signals=signals,
        start=0.0,
        end=ep.duration,
        metadata=metadata,
    )
