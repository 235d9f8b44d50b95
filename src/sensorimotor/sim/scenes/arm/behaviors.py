"""Scripted exploratory behaviours, as the papers' robots performed them.

A behaviour is a :class:`Script`: where the gripper starts (a pose above or beside the
object) and a list of :class:`Segment` s - Cartesian moves of the grip site, holds, a
joint-space shake - each with a finger command and, for pressing, a force guard. Segments
marked ``record=False`` bring the world to the behaviour's starting state (the object
grasped and lifted before a shake, say) and are simulated but not recorded.

Trial-to-trial variation comes from a :class:`TrialVariation` drawn from the episode's
seed, as in the papers' experiments: a person puts the object down at about the same spot
(an offset of about 1 cm and a yaw) while the robot replays the same motions, aimed at
that spot with a few millimetres of execution error and a small speed variation - so a
grasp lands a little off-centre or the fingers turn a box as they close. (With
``track_object`` the robot aims at where the object really is instead, as a robot with
vision would.)

Heights are in the table frame (the table top is z = 0); ``obj.height`` is the top.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Literal

import numpy as np

from sensorimotor.errors import InvalidOptionError
from sensorimotor.sim.catalogue import ObjectParams
from sensorimotor.sim.scenes.arm.world import FINGER_MAX, OBJECT_HOME, PAD_HALF, PALM_CLEARANCE

#: Every behaviour the simulator performs ("press" is the same controller as "crush").
BEHAVIORS = ("lift", "shake", "drop", "crush", "push", "grasp", "hold", "poke", "tap", "lower", "press")

#: Largest placement offset per axis (m).
MAX_OFFSET = 0.011
#: Wrist force (N) at which a crush/press stops pressing.
PRESS_FORCE = 30.0
#: How far lift raises a grasped object (m), before the trial's jitter.
LIFT_HEIGHT = 0.15
#: Deepest a crush/press goes below the object's top: this fraction of its height...
PRESS_DEPTH_FRACTION = 0.4
#: ...but no more than this (m).
PRESS_DEPTH_MAX = 0.04
#: Pressing speed (m/s, before the trial's speed variation).
PRESS_SPEED = 0.04
#: Half-thickness of a closed finger pair along the push direction (m).
_PAD_HALF_X = 0.011
#: Lowest the pad centres may go (m): the pads' lower edges stay above the table.
_MIN_PAD_Z = PAD_HALF + 0.006


@dataclass(frozen=True)
class Segment:
    """One piece of a behaviour.

    Attributes
    ----------
    kind : {"move", "hold", "shake"}
        ``move``: minimum-jerk straight line of the grip site to ``position``/``yaw``;
        ``hold``: keep the joints still; ``shake``: joint sinusoid around the current pose.
    duration : float
        Seconds.
    position : tuple of float or None
        Target grip-site position (m) of a move.
    yaw : float or None
        Target gripper yaw (rad) of a move (the gripper always points down).
    finger : float or None
        Finger target (m, half opening) reached by the end of ``finger_time``; ``None``
        keeps the current one.
    finger_time : float or None
        Seconds the finger command takes to ramp to ``finger`` (default: the duration).
    guard_force : float or None
        End the segment early once the wrist force (relative to its value when the
        segment starts) exceeds this many newtons.
    amplitude : tuple of float or None
        Shake amplitude per arm joint (rad).
    frequency : float
        Shake frequency (Hz).
    record : bool
        Whether the segment is part of the recorded interaction.
    label : str
        Phase name (``"approach"``, ``"close"``, ``"lift"``...), for plots and debugging.
    """

    kind: Literal["move", "hold", "shake"]
    duration: float
    position: tuple[float, float, float] | None = None
    yaw: float | None = None
    finger: float | None = None
    finger_time: float | None = None
    guard_force: float | None = None
    amplitude: tuple[float, ...] | None = None
    frequency: float = 0.0
    record: bool = True
    label: str = ""


@dataclass(frozen=True)
class Script:
    """A behaviour, ready to execute.

    Attributes
    ----------
    behavior : str
    start_position : tuple of float
        Grip-site position (m) the arm starts at (solved by IK before the episode).
    start_yaw : float
        Gripper yaw at the start (rad).
    start_finger : float
        Finger position at the start (m).
    segments : tuple of Segment
    """

    behavior: str
    start_position: tuple[float, float, float]
    start_yaw: float
    start_finger: float
    segments: tuple[Segment, ...] = field(default_factory=tuple)

    @property
    def recorded_duration(self) -> float:
        """Planned seconds of recorded segments (a guard can end one earlier)."""
        return float(sum(s.duration for s in self.segments if s.record))


@dataclass(frozen=True)
class TrialVariation:
    """What differs between two trials of the same behaviour on the same object.

    Attributes
    ----------
    dx, dy : float
        Object placement offset from :data:`~sensorimotor.sim.scenes.arm.world.OBJECT_HOME` (m).
    yaw : float
        Object yaw (rad).
    aim_dx, aim_dy, aim_yaw : float
        Where the robot aims its motions (offset from the home spot and gripper yaw).
    grasp_height : float
        Height of the pad centres above the table when grasping (m).
    lift_height : float
        How high lift (and everything after it) raises the object (m).
    speed : float
        Speed factor (durations are divided by it).
    shake_frequency : float
        Hz.
    """

    dx: float
    dy: float
    yaw: float
    aim_dx: float
    aim_dy: float
    aim_yaw: float
    grasp_height: float
    lift_height: float
    speed: float
    shake_frequency: float

    @property
    def placement(self) -> tuple[float, float, float]:
        return (self.dx, self.dy, self.yaw)


def grasp_height_range(obj: ObjectParams) -> tuple[float, float]:
    """Lowest and highest pad-centre height (m) that grasps ``obj`` from above.

    The pads must not touch the table and the palm must clear the object's top; between
    those, the pads must overlap the object by most of their length.
    """
    lo = max(_MIN_PAD_Z, obj.height - PALM_CLEARANCE + 0.008)
    hi = max(lo, obj.height - 0.4 * PAD_HALF)
    return lo, hi


def draw_variation(
    obj: ObjectParams,
    rng: np.random.Generator,
    *,
    placement_std: float = 0.006,
    yaw_range: float = 0.25,
    aim_std: float = 0.002,
    speed_std: float = 0.02,
    track_object: bool = False,
) -> TrialVariation:
    """Draw one trial's variation.

    Parameters
    ----------
    obj : ObjectParams
    rng : numpy.random.Generator
    placement_std : float
        Std of the placement offset per axis (m), clipped at :data:`MAX_OFFSET`.
    yaw_range : float
        Objects are placed with a yaw uniform in +-``yaw_range`` rad (it matters for
        boxes and for where a round object's contents sit).
    aim_std : float
        Std of the robot's execution error per axis (m).
    speed_std : float
        Relative std of the speed factor, clipped at 2.5 std.
    track_object : bool
        Aim at the object's actual placement (and yaw) rather than at the home spot.
    """
    # Offsets beyond ~1 cm would put a narrow object off the fingers' pads (2.2 cm wide).
    dx, dy = np.clip(rng.normal(0.0, placement_std, size=2), -MAX_OFFSET, MAX_OFFSET)
    yaw = float(rng.uniform(-yaw_range, yaw_range))
    ex, ey = rng.normal(0.0, aim_std, size=2)
    eyaw = float(rng.normal(0.0, 0.03))
    lo, hi = grasp_height_range(obj)
    grasp = float(np.clip(0.5 * obj.height, lo, hi))
    grasp = float(np.clip(grasp + rng.normal(0.0, 0.003), lo, hi))
    speed = float(1.0 + np.clip(rng.normal(0.0, speed_std), -2.5 * speed_std, 2.5 * speed_std))
    aim_dx, aim_dy, aim_yaw = float(ex), float(ey), eyaw
    if track_object:
        aim_dx, aim_dy = float(dx + ex), float(dy + ey)
        aim_yaw = yaw + eyaw if obj.shape == "box" else eyaw
    return TrialVariation(
        dx=float(dx),
        dy=float(dy),
        yaw=yaw,
        aim_dx=aim_dx,
        aim_dy=aim_dy,
        aim_yaw=aim_yaw,
        grasp_height=grasp,
        lift_height=float(LIFT_HEIGHT + rng.normal(0.0, 0.002)),
        speed=speed,
        shake_frequency=float(2.5 + rng.normal(0.0, 0.03)),
    )


def _open_width(obj: ObjectParams) -> float:
    return min(obj.width / 2 + 0.025, FINGER_MAX)


def _grasp_segments(obj: ObjectParams, var: TrialVariation, *, record: bool) -> list[Segment]:
    x, y = OBJECT_HOME[0] + var.aim_dx, OBJECT_HOME[1] + var.aim_dy
    sp = var.speed
    return [
        Segment("move", 0.8 / sp, (x, y, var.grasp_height), var.aim_yaw, record=record, label="approach"),
        Segment("hold", 0.5 / sp, finger=0.0, finger_time=0.4 / sp, record=record, label="close"),
        Segment("hold", 0.25 / sp, record=record, label="settle"),
    ]


def _above(obj: ObjectParams, var: TrialVariation, clearance: float) -> tuple[float, float, float]:
    """Grip-site position with the pads' lower edges ``clearance`` above the object's top."""
    return (OBJECT_HOME[0] + var.aim_dx, OBJECT_HOME[1] + var.aim_dy, obj.height + PAD_HALF + clearance)


def make_script(behavior: str, obj: ObjectParams, var: TrialVariation, *, lift_to: float | None = None) -> Script:
    """The script of ``behavior`` on ``obj`` for one trial.

    ``lift_to``: lift the grasped object until the grip site is this high above the table
    (m, plus the trial's jitter of ``var.lift_height``) instead of ``var.lift_height`` above
    the grasp. The arm then holds every object in the same posture, so the held torques differ
    by the object's weight and not by how high it was grasped.

    Raises
    ------
    InvalidOptionError
        For an unknown behaviour.
    """
    if behavior not in BEHAVIORS:
        raise InvalidOptionError("behavior", behavior, BEHAVIORS)
    sp = var.speed
    x, y = OBJECT_HOME[0] + var.aim_dx, OBJECT_HOME[1] + var.aim_dy
    yaw = var.aim_yaw
    above = _above(obj, var, 0.02)
    grasp_family = ("grasp", "lift", "hold", "shake", "drop", "lower")
    if behavior in grasp_family:
        segs = _grasp_segments(obj, var, record=behavior == "grasp")
        if behavior == "grasp":
            return Script(behavior, above, yaw, _open_width(obj), tuple(segs))
        # When the grasp is not recorded, start with the open fingers already around the
        # object: the descent through free air would cost simulation time and change nothing.
        start = Script(behavior, (x, y, var.grasp_height), yaw, _open_width(obj))
        segs = segs[1:]
        lift_z = var.grasp_height + var.lift_height if lift_to is None else lift_to + var.lift_height - LIFT_HEIGHT
        lifted = (x, y, lift_z)
        # An unrecorded lift (before a shake, say) goes a little faster.
        lift_time = 1.2 / sp if behavior == "lift" else 0.9 / sp
        lift = Segment("move", lift_time, lifted, yaw, record=behavior == "lift", label="lift")
        segs.append(lift)
        if behavior == "lift":
            segs.append(Segment("hold", 0.5 / sp, label="hold"))
            return Script(behavior, start.start_position, yaw, start.start_finger, tuple(segs))
        segs.append(Segment("hold", 0.15 / sp, record=False, label="settle"))
        if behavior == "hold":
            segs.append(Segment("hold", 1.5 / sp, label="hold"))
        elif behavior == "shake":
            # Elbow and wrist pitch in phase plus a little shoulder yaw: the object moves
            # up and down by ~10 cm peak to peak with a tilt, at ~1.5 g.
            amp = (0.03, 0.0, 0.0, 0.06, 0.0, 0.15, 0.0)
            segs.append(Segment("shake", 2.0, amplitude=amp, frequency=var.shake_frequency * sp, label="shake"))
            segs.append(Segment("hold", 0.3 / sp, label="settle"))
        elif behavior == "drop":
            segs.append(Segment("hold", 0.2 / sp, label="hold"))
            segs.append(Segment("hold", 1.5, finger=FINGER_MAX, finger_time=0.08, label="release"))
        elif behavior == "lower":
            down = (x, y, var.grasp_height + 0.008)
            segs.append(Segment("move", 1.3 / sp, down, yaw, label="lower"))
            segs.append(Segment("hold", 0.4 / sp, finger=_open_width(obj), finger_time=0.3 / sp, label="release"))
            segs.append(Segment("hold", 0.3 / sp, label="settle"))
        return Script(behavior, start.start_position, yaw, start.start_finger, tuple(segs))

    if behavior in ("crush", "press"):
        depth = min(PRESS_DEPTH_FRACTION * obj.height, PRESS_DEPTH_MAX)
        top_touch = (x, y, obj.height + PAD_HALF + 0.003)
        bottom = (x, y, obj.height + PAD_HALF - depth)
        press_time = max((0.003 + depth) / (PRESS_SPEED * sp), 0.4)
        segs = [
            Segment("move", 0.5 / sp, top_touch, yaw, label="approach"),
            Segment("move", press_time, bottom, yaw, guard_force=PRESS_FORCE, label="press"),
            Segment("hold", 0.5 / sp, label="hold"),
            Segment("move", 0.6 / sp, above, yaw, label="retract"),
        ]
        return Script(behavior, above, yaw, 0.0, tuple(segs))

    if behavior in ("push", "poke"):
        z = float(np.clip(0.4 * obj.height if behavior == "push" else 0.5 * obj.height, _MIN_PAD_Z, 0.08))
        # The closed pads stand 2.5 cm behind the object's near face (the robot's side).
        back = OBJECT_HOME[0] + var.aim_dx - obj.depth / 2 - _PAD_HALF_X - 0.025
        start_at = (back, y, z + 0.05)
        at = (back, y, z)
        if behavior == "push":
            segs = [
                Segment("move", 0.6 / sp, at, 0.0, label="approach"),
                Segment("move", 1.6 / sp, (back + 0.025 + 0.10, y, z), 0.0, label="push"),
                Segment("hold", 0.2 / sp, label="hold"),
                Segment("move", 0.5 / sp, (back + 0.125, y, z + 0.05), 0.0, label="retract"),
            ]
            return Script(behavior, start_at, 0.0, 0.0, tuple(segs))
        segs = [
            Segment("move", 0.35 / sp, (back + 0.025 + 0.015, y, z), 0.0, label="poke"),
            Segment("move", 0.45 / sp, at, 0.0, label="back"),
            Segment("hold", 0.4 / sp, label="hold"),
        ]
        return Script(behavior, at, 0.0, 0.0, tuple(segs))

    # tap: two quick taps on the top with the closed fingers.
    high = _above(obj, var, 0.03)
    low = (x, y, obj.height + PAD_HALF - 0.008)
    segs = []
    for _ in range(2):
        segs += [
            Segment("move", 0.3 / sp, low, yaw, label="tap"),
            Segment("move", 0.35 / sp, high, yaw, label="up"),
            Segment("hold", 0.25 / sp, label="hold"),
        ]
    return Script(behavior, high, yaw, 0.0, tuple(segs))


def describe(behavior: str) -> str:
    """One line on what ``behavior`` does (for dataset descriptions)."""
    text = {
        "grasp": "descend over the object with open fingers and close them on it",
        "lift": "lift the grasped object by about 15 cm",
        "hold": "hold the lifted object still",
        "shake": "shake the lifted object up and down (elbow and wrist) for 2 s",
        "drop": "open the fingers and let the lifted object fall onto the table",
        "lower": "lower the lifted object back onto the table and release it",
        "crush": "press down on the object's top until a force or depth limit",
        "press": "press down on the object's top until a force or depth limit",
        "push": "push the object 10 cm across the table with the closed fingers",
        "poke": "poke the object's side quickly with the closed fingers",
        "tap": "tap the object's top twice with the closed fingers",
    }
    if behavior not in text:
        raise InvalidOptionError("behavior", behavior, BEHAVIORS)
    return text[behavior]
