"""The shape sorter's world (koonce): the plate with three holes, the block held by the arm, the catalogue.


A **plate** has three holes - a circle, a cross and a hexagon - with a small clearance
(:data:`CLEARANCE`). MuJoCo has no constructive solid geometry, so each hole is the space
left between boxes: the circle's wall is :data:`CIRCLE_SIDES` boxes tangent to it (a
polygon circumscribing the circle), the hexagon's six boxes lie on its flats and the
cross's wall is four corner boxes and four end caps. A base slab under the walls is the
holes' bottom, :data:`HOLE_DEPTH` below the plate's top. As in the paper's fixture (which
slid left and right), the plate is shifted so that the trial's hole sits at
:data:`HOLE_HOME` in front of the robot.

A **block** (circle = cylinder, cross = two boxes, hexagon = a convex hexagonal prism mesh)
is held in the gripper of the 7-DOF arm of :mod:`sensorimotor.sim.scenes.arm.world`. The paper's
blocks sat in foam can coolers taped so that they could not slip; here the block is a
child body of the hand (rigidly held, no grasp to simulate), and only it collides with
the plate, which keeps a step cheap. The arm is the same torque-controlled arm (the same
links, gains, PD law on MuJoCo's bias forces and torque limits), and the recorded joint
torques are its actuators' forces with the torque sensors' noise.

Sizes make every mismatched pair impossible to insert at any position or turn: the
hexagon's corners reach past the circle hole's wall, the circle is wider than the hexagon
hole's flats, the cross's tips reach past both, and the circle and hexagon are wider than
the cross's arms (:func:`check_sizes`).

The trial that explores it is :mod:`sensorimotor.sim.scenes.shape_sorter.episode`.
"""

from __future__ import annotations

import functools
import math
from dataclasses import dataclass
from typing import Any

import numpy as np

from sensorimotor.data import ObjectInfo
from sensorimotor.errors import InvalidOptionError
from sensorimotor.sim.control import DEFAULT_KD, DEFAULT_KP
from sensorimotor.sim.mjcf import mjcf_number as _f
from sensorimotor.sim.mjcf import mjcf_vector as _vec
from sensorimotor.sim.scenes.arm.world import (
    FINGER_MAX,
    GRIP_Z,
    TIMESTEP,
    TORQUE_LIMITS,
    ArmLayout,
    arm_xml,
)

__all__ = [
    "BLOCK_SHAPES",
    "SHAPESORTER_BEHAVIOR",
    "SHAPESORTER_MODALITIES",
    "ShapeSorterPair",
    "ShapeSorterWorld",
    "build_shapesorter_mjcf",
    "check_sizes",
    "make_shapesorter_catalogue",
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
        self.site = int(self.model.site("block_bottom").id)
        self.arm = ArmLayout.of(self.model)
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
        self.data.qpos[self.arm.arm_qpos] = q_arm
        self.data.qpos[self.arm.finger_qpos] = self._finger()
        self.data.ctrl[self.arm.finger_actuators] = self._finger()
        mujoco.mj_forward(self.model, self.data)

    def _finger(self) -> float:
        # The fingers rest closed on the block (visual only: they do not collide).
        half = {"circle": CIRCLE_RADIUS, "cross": CROSS_HALF_WIDTH, "hexagon": HEXAGON_RADIUS * math.cos(math.pi / 6)}
        return min(half[self.pair.block] + 0.005, FINGER_MAX)
