"""The shape-sorter scene (koonce): a block held in the gripper explores a plate with three holes.

A **plate** has three holes - a circle, a cross and a hexagon - with a small clearance
(:data:`CLEARANCE`). MuJoCo has no constructive solid geometry, so each hole is the space
left between boxes: the circle's wall is :data:`CIRCLE_SIDES` boxes tangent to it (a
polygon circumscribing the circle), the hexagon's six boxes lie on its flats and the
cross's wall is four corner boxes and four end caps. A base slab under the walls is the
holes' bottom, :data:`HOLE_DEPTH` below the plate's top. As in the paper's fixture (which
slid left and right), the plate is shifted so that the trial's hole sits at
:data:`HOLE_HOME` in front of the robot.

A **block** (circle = cylinder, cross = two boxes, hexagon = a convex hexagonal prism mesh)
is held in the gripper of the 7-DOF arm of :mod:`sensorimotor.sim.world`. The paper's
blocks sat in foam can coolers taped so that they could not slip; here the block is a
child body of the hand (rigidly held, no grasp to simulate), and only it collides with
the plate, which keeps a step cheap. The arm is the same torque-controlled arm (the same
links, gains, PD law on MuJoCo's bias forces and torque limits), and the recorded joint
torques are its actuators' forces with the torque sensors' noise.

Sizes make every mismatched pair impossible to insert at any position or turn: the
hexagon's corners reach past the circle hole's wall, the circle is wider than the hexagon
hole's flats, the cross's tips reach past both, and the circle and hexagon are wider than
the cross's arms (:func:`check_sizes`).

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

import functools
import math
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from sensorimotor.data import Interaction, ObjectInfo, Signal
from sensorimotor.errors import InvalidOptionError
from sensorimotor.seeding import streams
from sensorimotor.sim.control import DEFAULT_KD, DEFAULT_KP, Q_NOMINAL, Kinematics, cartesian_segment, down_orientation
from sensorimotor.sim.sensors import add_sensor_noise
from sensorimotor.sim.world import (
    ARM_JOINTS,
    FINGER_MAX,
    GRIP_Z,
    TIMESTEP,
    TORQUE_LIMITS,
    arm_xml,
)
from sensorimotor.sim.world import mjcf_number as _f
from sensorimotor.sim.world import mjcf_vector as _vec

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

#: Block and hole shapes, in the plate's order.
BLOCK_SHAPES = ("circle", "cross", "hexagon")
#: The one behaviour name of a trial (the whole random exploration).
SHAPESORTER_BEHAVIOR = "explore"
#: Modalities a trial can carry.
SHAPESORTER_MODALITIES = ("torque", "position")
#: Clearance between a block and its hole on every side, m.
CLEARANCE = 0.002
#: Circle block radius, m.
CIRCLE_RADIUS = 0.040
#: Hexagon block circumradius (centre to corner), m.
HEXAGON_RADIUS = 0.043
#: Cross block: half length of an arm (centre to tip) and half width of an arm, m.
CROSS_HALF_LENGTH, CROSS_HALF_WIDTH = 0.046, 0.010
#: Height of every block, m.
BLOCK_HEIGHT = 0.08
#: Where the block's top sits above the grip site (the pad centres) along the approach, m.
BLOCK_TOP_ABOVE_GRIP = 0.02
#: Boxes that make the circle hole's wall (a polygon circumscribing the circle).
CIRCLE_SIDES = 32
#: Depth of every hole below the plate's top, m.
HOLE_DEPTH = 0.025
#: Height of the plate's top above the table, m.
PLATE_TOP = 0.08
#: Where the presented hole's centre is on the table (x, y), m.
HOLE_HOME = (0.55, 0.0)
#: Distance between the holes' centres along y on the plate, m.
HOLE_SPACING = 0.17
#: How far the plate's wall boxes reach out from a hole's centre, m.
WALL_REACH = 0.08
#: How deep below the plate's top the block's bottom must be, inside the footprint, to be in its hole, m.
ENTRY_DEPTH = 0.004
#: Collision bits: the block (2) collides with the plate (conaffinity 2) and nothing else does.
_BLOCK_BITS = 2




def check_sizes(clearance: float = CLEARANCE) -> None:
    """Raise ``RuntimeError`` unless every mismatched block is too big for every other hole.

    The conditions (each block's and hole's extent; the circle hole is the polygon of
    :data:`CIRCLE_SIDES` sides circumscribing a circle, so its corners reach a little further):

    - hexagon block's corners beyond the circle hole's polygon corners;
    - circle block's radius beyond the hexagon hole's inradius;
    - cross block's corners beyond the circle hole and the hexagon hole's circumradius;
    - circle radius and hexagon inradius beyond the cross hole's arm half width.
    """
    c = clearance
    circle_hole_corner = (CIRCLE_RADIUS + c) / math.cos(math.pi / CIRCLE_SIDES)
    hex_in = HEXAGON_RADIUS * math.cos(math.pi / 6)
    hex_hole_in = hex_in + c
    hex_hole_out = hex_hole_in / math.cos(math.pi / 6)
    cross_corner = math.hypot(CROSS_HALF_LENGTH, CROSS_HALF_WIDTH)
    problems = [
        what
        for ok, what in (
            (circle_hole_corner < HEXAGON_RADIUS, "a hexagon block would fit the circle hole"),
            (hex_hole_in < CIRCLE_RADIUS, "a circle block would fit the hexagon hole"),
            (cross_corner > circle_hole_corner, "a cross block would fit the circle hole"),
            (cross_corner > hex_hole_out, "a cross block would fit the hexagon hole"),
            (min(CIRCLE_RADIUS, hex_in) > CROSS_HALF_WIDTH + c, "a block would fit the cross hole"),
        )
        if not ok
    ]
    if problems:
        raise RuntimeError(f"shape-sorter sizes with clearance {clearance} m: " + "; ".join(problems))


@dataclass(frozen=True)
class ShapeSorterPair:
    """One (block, hole) combination: the "object" of a shape-sorter dataset.

    Attributes
    ----------
    block : {"circle", "cross", "hexagon"}
        The block in the gripper.
    hole : {"circle", "cross", "hexagon"}
        The hole presented.
    """

    block: str
    hole: str

    def __post_init__(self) -> None:
        for name, value in (("block", self.block), ("hole", self.hole)):
            if value not in BLOCK_SHAPES:
                raise InvalidOptionError(name, value, BLOCK_SHAPES)

    @property
    def name(self) -> str:
        """``"<block>-in-<hole>"``."""
        return f"{self.block}-in-{self.hole}"

    @property
    def matched(self) -> bool:
        """Whether the block can enter the hole."""
        return self.block == self.hole

    def to_object_info(self) -> ObjectInfo:
        """The pair's record for a dataset (category: the block's shape)."""
        return ObjectInfo(
            name=self.name,
            category=self.block,
            properties={"block": self.block, "hole": self.hole, "matched": "yes" if self.matched else "no"},
        )


def make_shapesorter_catalogue(
    kind: str = "shape-sorter", n_objects: int = 9, *, seed: int = 0
) -> list[ShapeSorterPair]:
    """The (block, hole) pairs, block-major: ``n_objects`` of the 9 (the seed is unused).

    Raises
    ------
    InvalidOptionError
        For another ``kind`` or more than 9 pairs.
    """
    del seed  # the pairs are fixed; the argument keeps the generator's catalogue signature
    if kind != "shape-sorter":
        raise InvalidOptionError("catalogue", kind, ("shape-sorter",))
    pairs = [ShapeSorterPair(b, h) for b in BLOCK_SHAPES for h in BLOCK_SHAPES]
    if not 1 <= n_objects <= len(pairs):
        raise InvalidOptionError("n_objects", n_objects, tuple(range(1, len(pairs) + 1)))
    return pairs[:n_objects]


# -- the MJCF ----------------------------------------------------------------------------
def _hexagon_mesh(radius: float, half_height: float) -> str:
    pts = []
    for z in (-half_height, half_height):
        for k in range(6):
            a = k * math.pi / 3
            pts.append((radius * math.cos(a), radius * math.sin(a), z))
    return " ".join(_vec(p) for p in pts)


def _block_xml(shape: str) -> tuple[str, str]:
    """(asset XML, body XML) of the block as a child of the hand (hand frame: z = approach)."""
    h = BLOCK_HEIGHT / 2
    zc = GRIP_Z - BLOCK_TOP_ABOVE_GRIP + h
    attrs = (
        f'contype="{_BLOCK_BITS}" conaffinity="0" condim="3" friction="0.5 0.005 0.0001" '
        'solref="0.005 1" solimp="0.9 0.95 0.001" rgba="0.8 0.6 0.3 1" density="600"'
    )
    assets = ""
    if shape == "circle":
        geoms = f'<geom name="block_0" type="cylinder" size="{_f(CIRCLE_RADIUS)} {_f(h)}" {attrs}/>'
    elif shape == "cross":
        geoms = (
            f'<geom name="block_0" type="box" size="{_f(CROSS_HALF_LENGTH)} {_f(CROSS_HALF_WIDTH)} {_f(h)}" {attrs}/>'
            f'<geom name="block_1" type="box" size="{_f(CROSS_HALF_WIDTH)} {_f(CROSS_HALF_LENGTH)} {_f(h)}" {attrs}/>'
        )
    else:
        assets = f'<mesh name="hexagon_block" vertex="{_hexagon_mesh(HEXAGON_RADIUS, h)}"/>'
        geoms = f'<geom name="block_0" type="mesh" mesh="hexagon_block" {attrs}/>'
    body = (
        f'<body name="block" pos="0 0 {_f(zc)}">{geoms}'
        f'<site name="block_bottom" pos="0 0 {_f(h)}" size="0.004"/></body>'
    )
    return assets, body


def _box(name: str, center: tuple[float, float], half: tuple[float, float], yaw: float, z0: float, z1: float) -> str:
    hz = (z1 - z0) / 2
    return (
        f'<geom name="{name}" class="plate" type="box" size="{_f(half[0])} {_f(half[1])} {_f(hz)}" '
        f'pos="{_f(center[0])} {_f(center[1])} {_f(z0 + hz)}" euler="0 0 {_f(yaw)}"/>'
    )


def _polygon_wall(prefix: str, cx: float, cy: float, inradius: float, sides: int, phase: float) -> list[str]:
    """Boxes whose inner faces are the sides of a regular polygon (a convex hole)."""
    out = []
    side = 2 * inradius * math.tan(math.pi / sides)
    thick = WALL_REACH - inradius
    # Each box runs past its side's ends (outside the neighbouring sides' half-planes, so
    # never into the hole) to close the wall's corners.
    half_len = side / 2 + thick * math.tan(math.pi / sides) + 1e-3
    z0, z1 = PLATE_TOP - HOLE_DEPTH, PLATE_TOP
    for k in range(sides):
        a = phase + 2 * math.pi * k / sides
        r = inradius + thick / 2
        out.append(_box(f"{prefix}{k}", (cx + r * math.cos(a), cy + r * math.sin(a)), (thick / 2, half_len), a, z0, z1))
    return out


def _cross_wall(prefix: str, cx: float, cy: float) -> list[str]:
    lx, wx = CROSS_HALF_LENGTH + CLEARANCE, CROSS_HALF_WIDTH + CLEARANCE
    z0, z1 = PLATE_TOP - HOLE_DEPTH, PLATE_TOP
    out = []
    corner = (WALL_REACH - wx) / 2
    for i, (sx, sy) in enumerate(((1, 1), (1, -1), (-1, 1), (-1, -1))):
        c = wx + corner
        out.append(_box(f"{prefix}c{i}", (cx + sx * c, cy + sy * c), (corner, corner), 0.0, z0, z1))
    cap = (WALL_REACH - lx) / 2
    for i, (ux, uy) in enumerate(((1, 0), (-1, 0), (0, 1), (0, -1))):
        c = lx + cap
        half = (cap, wx) if ux else (wx, cap)
        out.append(_box(f"{prefix}e{i}", (cx + ux * c, cy + uy * c), half, 0.0, z0, z1))
    return out


def _plate_xml(hole: str) -> str:
    """The plate's geoms, shifted so that ``hole`` is at :data:`HOLE_HOME`."""
    index = BLOCK_SHAPES.index(hole)
    x0 = HOLE_HOME[0]
    geoms = []
    for k, shape in enumerate(BLOCK_SHAPES):
        cy = HOLE_HOME[1] + (k - index) * HOLE_SPACING
        prefix = f"plate_{shape}_"
        if shape == "circle":
            geoms += _polygon_wall(prefix, x0, cy, CIRCLE_RADIUS + CLEARANCE, CIRCLE_SIDES, 0.0)
        elif shape == "hexagon":
            inradius = HEXAGON_RADIUS * math.cos(math.pi / 6) + CLEARANCE
            # Flats' normals at 30 + 60 k degrees: the block's corners point along x.
            geoms += _polygon_wall(prefix, x0, cy, inradius, 6, math.pi / 6)
        else:
            geoms += _cross_wall(prefix, x0, cy)
    # Fill between the cells and the base slab (the holes' bottoms) under everything.
    span_y = len(BLOCK_SHAPES) * HOLE_SPACING
    cy_plate = HOLE_HOME[1] + (1 - index) * HOLE_SPACING
    base_top = PLATE_TOP - HOLE_DEPTH
    geoms.append(_box("plate_base", (x0, cy_plate), (WALL_REACH + 0.02, span_y / 2), 0.0, 0.0, base_top))
    for k in range(len(BLOCK_SHAPES) - 1):
        cy = HOLE_HOME[1] + (k + 0.5 - index) * HOLE_SPACING
        half_gap = HOLE_SPACING / 2 - WALL_REACH + 0.005
        geoms.append(_box(f"plate_fill{k}", (x0, cy), (WALL_REACH, half_gap), 0.0, base_top, PLATE_TOP))
    return "\n    ".join(geoms)


def build_shapesorter_mjcf(pair: ShapeSorterPair) -> str:
    """The MJCF text of the arm holding ``pair.block`` over the plate presenting ``pair.hole``."""
    check_sizes()
    assets, block = _block_xml(pair.block)
    arm = arm_xml()
    grip_site = f'<site name="grip" pos="0 0 {_f(GRIP_Z)}" size="0.005"/>'
    if grip_site not in arm:
        raise RuntimeError("the arm's MJCF changed: no grip site to hang the block from")
    arm = arm.replace(grip_site, grip_site + "\n" + block, 1)
    limits = "".join(
        f'    <general name="motor{i + 1}" joint="joint{i + 1}" gainprm="1" biastype="affine" '
        f'biasprm="0 {_f(-DEFAULT_KP[i])} {_f(-DEFAULT_KD[i])}" forcerange="{_f(-lim)} {_f(lim)}"/>\n'
        for i, lim in enumerate(TORQUE_LIMITS)
    )
    return f"""<mujoco model="shape_sorter">
  <compiler angle="radian" autolimits="true"/>
  <option timestep="{_f(TIMESTEP)}" integrator="implicitfast" cone="pyramidal"/>
  <size memory="2M"/>
  <default>
    <geom contype="0" conaffinity="0"/>
    <default class="visual"><geom contype="0" conaffinity="0" group="1" density="0" rgba="0.7 0.7 0.75 1"/></default>
    <default class="gripper"><geom contype="0" conaffinity="0" rgba="0.3 0.3 0.3 1"/></default>
    <default class="pad"><geom contype="0" conaffinity="0" rgba="0.1 0.1 0.1 1"/></default>
    <default class="plate"><geom contype="0" conaffinity="{_BLOCK_BITS}" condim="3" friction="0.5 0.005 0.0001"
      solref="0.005 1" solimp="0.9 0.95 0.001" rgba="0.6 0.45 0.3 1"/></default>
  </default>
  <asset>{assets}</asset>
  <worldbody>
    <geom name="table" type="box" size="0.8 0.8 0.05" pos="0.4 0 -0.05" rgba="0.5 0.5 0.5 1"/>
    {_plate_xml(pair.hole)}
    <body name="link0" pos="0 0 0">
      <geom class="visual" type="cylinder" size="0.08 0.075" pos="0 0 0.075"/>
{arm}    </body>
  </worldbody>
  <actuator>
{limits}    <position name="grip_left" joint="finger_left" kp="500" ctrlrange="0 {_f(FINGER_MAX)}"/>
    <position name="grip_right" joint="finger_right" kp="500" ctrlrange="0 {_f(FINGER_MAX)}"/>
  </actuator>
</mujoco>
"""


@functools.lru_cache(maxsize=16)
def _compiled(pair: ShapeSorterPair) -> Any:  # a mujoco.MjModel (mujoco ships no types)
    import mujoco

    return mujoco.MjModel.from_xml_string(build_shapesorter_mjcf(pair))


class ShapeSorterWorld:
    """A compiled shape-sorter world for one (block, hole) pair.

    Attributes
    ----------
    model, data : mujoco.MjModel, mujoco.MjData
    pair : ShapeSorterPair
    site : int
        Id of the ``block_bottom`` site (the centre of the block's bottom face).
    hole_center : ndarray of shape (2,)
        The presented hole's centre (x, y), m.
    """

    def __init__(self, pair: ShapeSorterPair) -> None:
        import mujoco

        self.pair = pair
        self.model = _compiled(pair)
        self.data = mujoco.MjData(self.model)
        self.site = int(mujoco.mj_name2id(self.model, mujoco.mjtObj.mjOBJ_SITE, "block_bottom"))
        self.hole_center = np.asarray(HOLE_HOME, dtype=float)
        self._footprint = self._hole_radius(pair.hole)

    @staticmethod
    def _hole_radius(shape: str) -> float:
        """Radius of a disc around the hole's centre inside which a block in the hole's depth must be."""
        if shape == "circle":
            return CIRCLE_RADIUS + CLEARANCE
        if shape == "hexagon":
            return HEXAGON_RADIUS * math.cos(math.pi / 6) + CLEARANCE
        return CROSS_HALF_WIDTH + CLEARANCE

    def block_bottom(self) -> np.ndarray:
        """Position of the block's bottom centre (3,), m."""
        return self.data.site_xpos[self.site]

    def block_in_hole(self) -> bool:
        """Whether the block's bottom is below the plate's top inside the presented hole.

        Below by at least :data:`ENTRY_DEPTH`, with the bottom's centre within the hole's
        inner radius of its centre: a mismatched block can never get there, a matched one
        only once it has passed the rim.
        """
        p = self.block_bottom()
        dx, dy = p[0] - self.hole_center[0], p[1] - self.hole_center[1]
        return bool(p[2] < PLATE_TOP - ENTRY_DEPTH and dx * dx + dy * dy < self._footprint**2)

    def reset(self, q_arm: np.ndarray) -> None:
        import mujoco

        mujoco.mj_resetData(self.model, self.data)
        self.data.qpos[:7] = q_arm
        self.data.qpos[7:9] = self._finger()
        self.data.ctrl[7:9] = self._finger()
        mujoco.mj_forward(self.model, self.data)

    def _finger(self) -> float:
        # The fingers rest closed on the block (visual only: they do not collide).
        half = {"circle": CIRCLE_RADIUS, "cross": CROSS_HALF_WIDTH, "hexagon": HEXAGON_RADIUS * math.cos(math.pi / 6)}
        return min(half[self.pair.block] + 0.005, FINGER_MAX)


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
    d.qpos[:7] = q
    mujoco.mj_forward(m, d)
    jacp = np.zeros((3, m.nv))
    mujoco.mj_jacSite(m, d, jacp, None, world.site)
    col = np.linalg.norm(jacp[:, :7], axis=0)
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
    kin = Kinematics(m, world.site)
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
    arm_q = d.qpos[:7]
    bias = d.qfrc_bias[:7]
    arm_ctrl = ctrl[:7]
    act = d.actuator_force[:7]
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
