"""The MuJoCo world: a table, a torque-controlled 7-DOF arm with a parallel gripper, and one
object built from its :class:`~sensorimotor.sim.catalogue.ObjectParams`.

Frames and units: metres, kilograms, seconds, radians; world z is up and the table top is
the plane z = 0. The arm stands on the table at the origin; objects are placed around
:data:`OBJECT_HOME` in front of it. The gripper's ``grip`` site is the centre between the
two finger pads; its z axis is the approach direction (down, when grasping from above) and
its y axis the closing direction.

How objects become physics:

- a rigid object is one free body with one geom (cylinder, box or sphere);
- a compliant object (finite ``stiffness``) is a base body plus a top block on a vertical
  slide joint whose spring has the object's stiffness: pressing it from above yields, so
  the torque during a crush depends on stiffness and height (a sphere is cut into two
  convex caps for this). Squeezing it sideways does not yield;
- a container with beads, rice or screws is a shell with a few spheres inside that stand
  for the contents (their count and size follow the fill level): each moves on three
  slide joints whose limits are the cavity's walls, bottom and lid, and they collide with
  each other; they rattle when it moves;
- water adds mass to the shell plus a sloshing mass on a 2-D spring (the classical
  equivalent mechanical model of the first sloshing mode; none when the bottle is full).

The arm's links do not collide (only the gripper, the object, its contents and the table do),
which keeps a step cheap.
"""

from __future__ import annotations

import functools
import math
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np

from sensorimotor.sim.catalogue import WALL, ObjectParams
from sensorimotor.sim.control import DEFAULT_KD, DEFAULT_KP
from sensorimotor.sim.events import Surface
from sensorimotor.sim.materials import content_props, damping_ratio, material_props
from sensorimotor.sim.mjcf import mjcf_number, mjcf_vector

#: MuJoCo time step in seconds (control at 500 Hz).
TIMESTEP = 0.002
#: Arm joint names, base to wrist.
ARM_JOINTS = tuple(f"joint{i}" for i in range(1, 8))
#: Finger joint names; each joint is the distance of its pad's inner face from the centreline (m).
FINGER_JOINTS = ("finger_left", "finger_right")
#: Largest finger joint value (half the gripper opening), m.
FINGER_MAX = 0.065
#: Where objects stand (x, y) on the table, m.
OBJECT_HOME = (0.52, 0.0)
#: Microphone position in the world, m (beside the workspace, as on the papers' robots).
MIC_POS = (0.45, -0.35, 0.25)
#: Half length of a finger pad along the approach axis, m.
PAD_HALF = 0.03
#: Distance from the grip site (pad centres) to the palm's underside, m.
PALM_CLEARANCE = 0.04
#: Fraction of a compliant object's height taken by its sliding top block.
TOP_FRACTION = 0.5
#: Most force each finger squeezes with, N.
GRIP_FORCE = 25.0
#: Torque limits of the arm's motors, N*m (those of a 7-DOF lightweight arm).
TORQUE_LIMITS = (176.0, 176.0, 110.0, 110.0, 110.0, 40.0, 40.0)
#: A compliant object's contact time constant is 0.01 s + this / stiffness (s*N/m).
SOFT_TIMECONST = 20.0
#: Contact dimension of content pieces (1: frictionless, far cheaper with many contacts).
PIECE_CONDIM = 1
#: Contact priorities (MuJoCo's geom ``priority``): the geom with the higher one supplies a
#: contact's friction, solref and solimp. Objects over the table, floor and palm (0); the finger
#: pads over objects.
OBJECT_PRIORITY, PAD_PRIORITY = 1, 2
#: Collision bits: 1 = the outside world (table, gripper, object), 2 = content pieces.
_WORLD_BITS, _CONTENT_BITS = 1, 2

# Link layout: (body offset along the parent's z, joint axis, mass kg, com z, diag inertia).
_LINKS = (
    (0.15, "0 0 1", 3.5, 0.10, (0.030, 0.030, 0.010)),
    (0.19, "0 1 0", 3.5, 0.10, (0.030, 0.030, 0.010)),
    (0.20, "0 0 1", 3.0, 0.10, (0.025, 0.025, 0.008)),
    (0.20, "0 1 0", 2.7, 0.10, (0.020, 0.020, 0.006)),
    (0.20, "0 0 1", 1.7, 0.10, (0.012, 0.012, 0.004)),
    (0.20, "0 1 0", 1.8, 0.02, (0.005, 0.005, 0.004)),
    (0.00, "0 0 1", 0.3, 0.04, (0.001, 0.001, 0.001)),
)
_RANGES = (2.9, 2.0, 2.9, 2.0, 2.9, 2.0, 3.0)
_ARMATURE = (0.4, 0.4, 0.25, 0.25, 0.1, 0.06, 0.06)
_DAMPING = (1.0, 1.0, 0.6, 0.6, 0.3, 0.2, 0.1)
#: Flange to the hand body (where the force/torque sensor sits), m.
_FLANGE = 0.08
#: Hand body origin to the grip site, m.
GRIP_Z = 0.07


# Short names for the f-strings of the model builders.
_f, _vec = mjcf_number, mjcf_vector




def arm_xml() -> str:
    """The arm and gripper as nested MJCF bodies (children of the base, ``link0``)."""
    parts = []
    indent = "    "
    for i, (off, axis, mass, com_z, inertia) in enumerate(_LINKS):
        r = _RANGES[i]
        parts.append(
            f'{indent}<body name="link{i + 1}" pos="0 0 {_f(off)}">\n'
            f'{indent}  <joint name="joint{i + 1}" axis="{axis}" range="{_f(-r)} {_f(r)}" '
            f'armature="{_f(_ARMATURE[i])}" damping="{_f(_DAMPING[i])}"/>\n'
            f'{indent}  <inertial pos="0 0 {_f(com_z)}" mass="{_f(mass)}" diaginertia="{_vec(inertia)}"/>\n'
            f'{indent}  <geom class="visual" type="capsule" fromto="0 0 0 0 0 {_f(max(off, 0.05))}" '
            f'size="{_f(0.06 - 0.005 * i)}"/>\n'
        )
        indent += "  "
    pad = (
        '<geom name="pad_{side}" class="pad" type="box" size="0.011 0.005 {ph}" pos="0 {sy} {pz}"/>'
    )
    parts.append(
        f'{indent}<body name="hand" pos="0 0 {_f(_FLANGE)}">\n'
        f'{indent}  <site name="ft" pos="0 0 0" size="0.01"/>\n'
        f'{indent}  <site name="grip" pos="0 0 {_f(GRIP_Z)}" size="0.005"/>\n'
        f'{indent}  <inertial pos="0 0 0.015" mass="0.6" diaginertia="0.0008 0.0008 0.0006"/>\n'
        f'{indent}  <geom name="palm" class="gripper" type="box" size="0.03 0.08 0.0145" pos="0 0 0.0155"/>\n'
        f'{indent}  <body name="finger_left" pos="0 0 0">\n'
        f'{indent}    <joint name="finger_left" type="slide" axis="0 1 0" range="0 {_f(FINGER_MAX)}" '
        'armature="0.1" damping="15"/>\n'
        f'{indent}    <inertial pos="0 0.01 {_f(GRIP_Z)}" mass="0.05" diaginertia="2e-5 2e-5 1e-5"/>\n'
        f"{indent}    {pad.format(side='left', sy=_f(0.005), pz=_f(GRIP_Z), ph=_f(PAD_HALF))}\n"
        f"{indent}  </body>\n"
        f'{indent}  <body name="finger_right" pos="0 0 0">\n'
        f'{indent}    <joint name="finger_right" type="slide" axis="0 -1 0" range="0 {_f(FINGER_MAX)}" '
        'armature="0.1" damping="15"/>\n'
        f'{indent}    <inertial pos="0 -0.01 {_f(GRIP_Z)}" mass="0.05" diaginertia="2e-5 2e-5 1e-5"/>\n'
        f"{indent}    {pad.format(side='right', sy=_f(-0.005), pz=_f(GRIP_Z), ph=_f(PAD_HALF))}\n"
        f"{indent}  </body>\n"
        f"{indent}</body>\n"
    )
    for i in range(len(_LINKS) - 1, -1, -1):
        indent = "    " + "  " * i
        parts.append(f"{indent}</body>\n")
    return "".join(parts)


@dataclass(frozen=True)
class ContentLayout:
    """How a container's contents are lumped into a few spheres.

    Attributes
    ----------
    n_pieces : int
        Number of spheres.
    radius : float
        Sphere radius in m.
    piece_mass : float
        Mass of one sphere in kg (the contents' mass shared out).
    inner_half : tuple of float
        Half-extents (x = depth, y = width, z) of the box the pieces move in, m (for a
        cylinder, the square inscribed in its round cavity).
    """

    n_pieces: int
    radius: float
    piece_mass: float
    inner_half: tuple[float, float, float]


def content_layout(obj: ObjectParams) -> ContentLayout | None:
    """The sphere stand-in for ``obj``'s rattling contents (``None`` if it has none)."""
    if obj.contents in ("none", "water") or obj.fill <= 0.0:
        return None
    t = max(WALL, 0.004)
    ix, iy = (obj.depth / 2 - t, obj.width / 2 - t)
    if obj.shape == "cylinder":
        # The pieces move in the square inscribed in the round cavity.
        ix = iy = (obj.width / 2 - t) / math.sqrt(2.0)
    iz = obj.height / 2 - t
    # More fill -> more and larger pieces, so a full container rattles less freely.
    n = int(np.clip(round(4 + 8 * obj.fill), 4, 12))
    packed = 0.6 * obj.fill * obj.inner_volume
    radius = (packed / (n * 4.0 / 3.0 * math.pi)) ** (1.0 / 3.0)
    radius = float(np.clip(radius, 0.004, 0.3 * min(ix, iy, iz)))
    return ContentLayout(n, radius, obj.contents_mass / n, (ix, iy, iz))


@dataclass(frozen=True)
class SloshParams:
    """The first sloshing mode of a liquid fill as a spring-mass (Abramson's model).

    Attributes
    ----------
    mass : float
        Sloshing mass in kg (the rest of the liquid moves with the shell).
    frequency : float
        Natural frequency in Hz.
    height : float
        Height of the sloshing mass above the object's bottom in m.
    """

    mass: float
    frequency: float
    height: float


def slosh_params(obj: ObjectParams) -> SloshParams | None:
    """Sloshing model of ``obj``'s water (``None`` without water or when nearly full)."""
    if obj.contents != "water" or obj.fill <= 0.0:
        return None
    radius = obj.width / 2 - WALL
    depth = max(obj.fill * (obj.height - 2 * WALL), 1e-3)
    xi = 1.841  # first root of J1', the first antisymmetric mode of a cylinder
    ratio = 2.0 * math.tanh(xi * depth / radius) / (xi * (xi**2 - 1.0)) * radius / depth
    # A full container has no free surface: scale the sloshing mass down above 85 % fill.
    headroom = float(np.clip((1.0 - obj.fill) / 0.15, 0.0, 1.0))
    mass = obj.contents_mass * min(ratio, 0.9) * headroom
    if mass < 1e-3:
        return None
    omega2 = 9.81 * xi / radius * math.tanh(xi * depth / radius)
    return SloshParams(mass, math.sqrt(omega2) / (2 * math.pi), depth / 2)


def _contact_attrs(material: str, stiffness: float) -> str:
    props = material_props(material)
    zeta = damping_ratio(props.restitution)
    # 5 time steps: stiffer contacts with little damping gain energy at 2 ms steps.
    timeconst = 0.01
    if not math.isinf(stiffness):
        # Compliant objects land and get struck more softly. (Their yield under the fingers
        # is not modelled: MuJoCo's soft contacts sink in by an amount set by the object's
        # mass rather than its stiffness, and let a squeezed light object creep out of the
        # grip; the fingers' pads win over the object's contact parameters instead.)
        timeconst = float(np.clip(0.01 + SOFT_TIMECONST / stiffness, 0.01, 0.04))
    # The object's contact parameters are used in its contacts with the table, the floor and
    # the palm: its geoms' class has the higher priority (see build_mjcf).
    return (
        f'friction="{_f(props.friction)} 0.005 0.0001" solref="{_f(timeconst)} {_f(zeta)}" '
        'solimp="0.9 0.95 0.001"'
    )


def _solid_geom(obj: ObjectParams, z0: float, z1: float, mass: float, name: str, attrs: str) -> str:
    """A geom filling the object's outline between heights z0 and z1 of its own frame."""
    hz = (z1 - z0) / 2
    zc = (z0 + z1) / 2
    if obj.shape == "cylinder":
        return (
            f'<geom name="{name}" class="object" type="cylinder" size="{_f(obj.width / 2)} {_f(hz)}" '
            f'pos="0 0 {_f(zc)}" mass="{_f(mass)}" {attrs}/>'
        )
    if obj.shape == "box":
        # Width runs along the object's y axis: the gripper (closing along its own y) grasps
        # across the width when its yaw equals the object's.
        return (
            f'<geom name="{name}" class="object" type="box" '
            f'size="{_f(obj.depth / 2)} {_f(obj.width / 2)} {_f(hz)}" pos="0 0 {_f(zc)}" mass="{_f(mass)}" {attrs}/>'
        )
    # A sphere cut into a lower and an upper cap: a convex mesh of each.
    return f'<geom name="{name}" class="object" type="mesh" mesh="{name}_mesh" mass="{_f(mass)}" {attrs}/>'


def _cap_vertices(radius: float, z0: float, z1: float, n_ring: int = 12, n_lat: int = 5) -> str:
    """Vertices of the part of a sphere (centre at z = radius) between heights z0 and z1."""
    pts = []
    for z in np.linspace(z0, z1, n_lat):
        rr = math.sqrt(max(radius**2 - (z - radius) ** 2, 0.0))
        if rr < 1e-4:
            pts.append((0.0, 0.0, z))
            continue
        for k in range(n_ring):
            a = 2 * math.pi * (k + 0.5 * (round(z * 1e4) % 2)) / n_ring
            pts.append((rr * math.cos(a), rr * math.sin(a), z))
    # The sphere's own pole/equator points keep the caps' extremes exact.
    for z in (0.0, 2 * radius):
        if z0 - 1e-9 <= z <= z1 + 1e-9:
            pts.append((0.0, 0.0, z))
    return " ".join(_vec(p) for p in pts)


def _object_xml(obj: ObjectParams) -> tuple[str, str]:
    """(asset XML, body XML) of the object, its frame at the centre of its bottom face."""
    attrs = _contact_attrs(obj.material, obj.stiffness)
    h = obj.height
    assets = ""
    body = ['<body name="object" pos="0 0 0">', '<freejoint name="object_free"/>']
    slosh = slosh_params(obj)
    water_fixed = obj.contents_mass - (slosh.mass if slosh else 0.0) if obj.contents == "water" else 0.0
    layout = content_layout(obj)
    if layout is not None:
        body.append(_solid_geom(obj, 0.0, h, obj.shell_mass, "obj_shell", attrs))
        body += [_piece_xml(obj, layout, i) for i in range(layout.n_pieces)]
    elif obj.rigid:
        if obj.shape == "sphere":
            body.append(
                f'<geom name="obj_shell" class="object" type="sphere" size="{_f(h / 2)}" pos="0 0 {_f(h / 2)}" '
                f'mass="{_f(obj.shell_mass)}" {attrs}/>'
            )
        else:
            body.append(_solid_geom(obj, 0.0, h, obj.shell_mass + water_fixed, "obj_shell", attrs))
    else:
        z_split = h * (1.0 - TOP_FRACTION)
        m_top = obj.shell_mass * TOP_FRACTION
        m_base = obj.shell_mass - m_top + water_fixed
        if obj.shape == "sphere":
            r = h / 2
            assets += f'<mesh name="obj_shell_mesh" vertex="{_cap_vertices(r, 0.0, z_split)}"/>'
            assets += f'<mesh name="obj_top_mesh" vertex="{_cap_vertices(r, z_split, h)}"/>'
        body.append(_solid_geom(obj, 0.0, z_split, m_base, "obj_shell", attrs))
        # Damping ratio 0.3 for the top block on its spring plus a viscous part that grows
        # with stiffness (foam and paper are lossy): they do not ring when released.
        damping = 2 * 0.3 * math.sqrt(obj.stiffness * max(m_top, 1e-3)) + 1e-3 * obj.stiffness
        travel = 0.9 * TOP_FRACTION * h
        top = f'<body name="object_top" pos="0 0 {_f(z_split)}">' if obj.shape != "sphere" else (
            '<body name="object_top" pos="0 0 0">'
        )
        body.append(top)
        body.append(
            f'<joint name="object_crush" type="slide" axis="0 0 1" range="{_f(-travel)} 0.001" '
            f'stiffness="{_f(obj.stiffness)}" damping="{_f(damping)}" armature="0.002"/>'
        )
        if obj.shape == "sphere":
            body.append(_solid_geom(obj, z_split, h, m_top, "obj_top", attrs))
        else:
            body.append(_solid_geom(obj, 0.0, h - z_split, m_top, "obj_top", attrs))
        body.append("</body>")
    if slosh is not None:
        omega = 2 * math.pi * slosh.frequency
        k = slosh.mass * omega**2
        c = 2 * 0.08 * slosh.mass * omega
        travel = 0.4 * (obj.width / 2)
        body.append(f'<body name="slosh" pos="0 0 {_f(slosh.height)}">')
        for axis, name in (("1 0 0", "slosh_x"), ("0 1 0", "slosh_y")):
            body.append(
                f'<joint name="{name}" type="slide" axis="{axis}" range="{_f(-travel)} {_f(travel)}" '
                f'stiffness="{_f(k)}" damping="{_f(c)}"/>'
            )
        body.append(f'<inertial pos="0 0 0" mass="{_f(slosh.mass)}" diaginertia="1e-6 1e-6 1e-6"/>')
        body.append("</body>")
    body.append("</body>")
    return assets, "\n      ".join(body)


def _piece_xml(obj: ObjectParams, layout: ContentLayout, i: int) -> str:
    """One piece of contents: a sphere on three slide joints inside the container.

    The joints' limits are the cavity's walls, bottom and lid (the sphere's centre stays a
    radius away from them), which is far cheaper than colliding with wall geoms; the pieces
    still collide with each other. Starting positions are set by :meth:`World.reset`.
    """
    props = content_props(obj.contents)
    zeta = damping_ratio(props.restitution)
    r = layout.radius
    ix, iy, iz = layout.inner_half
    t = max(WALL, 0.004)
    joints = "".join(
        f'<joint name="piece{i}_{ax}" type="slide" axis="{axis}" range="{_f(-(half - r))} {_f(half - r)}" '
        f'solreflimit="0.01 {_f(zeta)}" solimplimit="0.9 0.95 0.001" damping="0.0005"/>'
        for ax, axis, half in (("x", "1 0 0", ix), ("y", "0 1 0", iy), ("z", "0 0 1", iz))
    )
    return (
        f'<body name="piece{i}" pos="0 0 {_f(t + iz)}">{joints}'
        f'<geom name="piece{i}" type="sphere" size="{_f(r)}" mass="{_f(layout.piece_mass)}" '
        f'contype="{_CONTENT_BITS}" conaffinity="{_CONTENT_BITS}" condim="{PIECE_CONDIM}" '
        f'friction="{_f(props.friction)} 0.005 0.0001" solref="0.01 {_f(zeta)}" solimp="0.9 0.95 0.001"/>'
        "</body>"
    )


def build_mjcf(obj: ObjectParams) -> str:
    """The MJCF text of the world with ``obj``.

    The object body is created at the world origin; :meth:`World.reset` places it.
    """
    assets, obj_body = _object_xml(obj)
    table = material_props("wood")
    # Torque motors with the joint PD law in their affine bias (see sim.control).
    limits = "".join(
        f'    <general name="motor{i + 1}" joint="joint{i + 1}" gainprm="1" biastype="affine" '
        f'biasprm="0 {_f(-DEFAULT_KP[i])} {_f(-DEFAULT_KD[i])}" forcerange="{_f(-lim)} {_f(lim)}"/>\n'
        for i, lim in enumerate(TORQUE_LIMITS)
    )
    return f"""<mujoco model="sensorimotor_world">
  <compiler angle="radian" autolimits="true"/>
  <option timestep="{_f(TIMESTEP)}" integrator="implicitfast" cone="elliptic" impratio="10"/>
  <size memory="4M"/>
  <default>
    <geom contype="{_WORLD_BITS}" conaffinity="{_WORLD_BITS}" condim="3"/>
    <default class="visual"><geom contype="0" conaffinity="0" group="1" density="0" rgba="0.7 0.7 0.75 1"/></default>
    <default class="gripper"><geom friction="0.6 0.005 0.0001" solref="0.006 0.8" rgba="0.3 0.3 0.3 1"/></default>
    <!-- Contact parameters come from the geom of higher priority. The pads' stiff, well-damped
         ones win over the object's, which keeps a saturated finger from chattering on a hard
         surface; the object's (its material's friction, restitution and compliance) win over
         the table's, the floor's and the palm's. -->
    <default class="pad"><geom friction="1.2 0.02 0.0001" condim="4" solref="0.006 0.9" solimp="0.9 0.95 0.001"
      priority="{PAD_PRIORITY}" rgba="0.1 0.1 0.1 1"/></default>
    <default class="object"><geom priority="{OBJECT_PRIORITY}" rgba="0.8 0.5 0.2 1"/></default>
  </default>
  <asset>{assets}</asset>
  <worldbody>
    <!-- A box, not a plane: MuJoCo 4.0's cylinder-plane collision can report a deep false
         contact for a cylinder standing flat, which launches it. -->
    <geom name="table" type="box" size="0.8 0.8 0.05" pos="0.4 0 -0.05"
          friction="{_f(table.friction * 0.8)} 0.005 0.0001" solref="0.006 0.9"/>
    <!-- The floor catches what falls off the table (a box for the same reason). -->
    <geom name="floor" type="box" size="3 3 0.05" pos="0.4 0 -0.8"/>
    <site name="mic" pos="{_vec(MIC_POS)}" size="0.01"/>
    <body name="link0" pos="0 0 0">
      <geom class="visual" type="cylinder" size="0.08 0.075" pos="0 0 0.075"/>
{arm_xml()}    </body>
    {obj_body}
  </worldbody>
  <actuator>
{limits}    <position name="grip_left" joint="finger_left" kp="2500" ctrlrange="0 {_f(FINGER_MAX)}"
              forcerange="{_f(-GRIP_FORCE)} {_f(GRIP_FORCE)}"/>
    <position name="grip_right" joint="finger_right" kp="2500" ctrlrange="0 {_f(FINGER_MAX)}"
              forcerange="{_f(-GRIP_FORCE)} {_f(GRIP_FORCE)}"/>
  </actuator>
  <sensor>
    <force name="ft_force" site="ft"/>
    <torque name="ft_torque" site="ft"/>
  </sensor>
</mujoco>
"""


#: Sound-relevant role of each geom (indices into World.geom_role; 0 for geoms that never touch anything).
ROLE_TABLE, ROLE_GRIPPER, ROLE_OBJECT, ROLE_CONTENT = 1, 2, 3, 4
#: Names of the arm's actuators (one torque motor per joint) and of the gripper's.
ARM_ACTUATORS = tuple(f"motor{i}" for i in range(1, 8))
FINGER_ACTUATORS = ("grip_left", "grip_right")


def _contiguous(name: str, indices: Sequence[int]) -> slice:
    """``indices`` as one slice: the hot loops bind views of MjData, which need a contiguous block."""
    first = int(indices[0])
    if list(indices) != list(range(first, first + len(indices))):
        raise AssertionError(f"the {name} are not contiguous in the model: {list(indices)}")
    return slice(first, first + len(indices))


@dataclass(frozen=True)
class ArmLayout:
    """Where the arm's and the gripper's state and actuators lie in a compiled model, found by name.

    Every scene that uses :func:`arm_xml` (the arm's world, the shape sorter) reads its state
    through these slices.

    Attributes
    ----------
    arm_qpos, arm_dofs, arm_actuators : slice
        The seven arm joints' ``qpos``, their ``qvel``/``qfrc_*`` entries, and their motors'
        ``ctrl``/``actuator_force`` entries.
    finger_qpos, finger_actuators : slice
        The same for the two gripper fingers.
    """

    arm_qpos: slice
    arm_dofs: slice
    arm_actuators: slice
    finger_qpos: slice
    finger_actuators: slice

    @classmethod
    def of(cls, model: Any) -> ArmLayout:
        """The layout of ``model`` (a ``mujoco.MjModel`` built from :func:`arm_xml`)."""
        return cls(
            arm_qpos=_contiguous("arm joints", [int(model.joint(n).qposadr[0]) for n in ARM_JOINTS]),
            arm_dofs=_contiguous("arm joints", [int(model.joint(n).dofadr[0]) for n in ARM_JOINTS]),
            arm_actuators=_contiguous("arm motors", [int(model.actuator(n).id) for n in ARM_ACTUATORS]),
            finger_qpos=_contiguous("finger joints", [int(model.joint(n).qposadr[0]) for n in FINGER_JOINTS]),
            finger_actuators=_contiguous("finger actuators", [int(model.actuator(n).id) for n in FINGER_ACTUATORS]),
        )


class World:
    """A compiled world with one object, and the indices the episode runner needs.

    Parameters
    ----------
    obj : ObjectParams
        The object on the table.

    Attributes
    ----------
    model, data : mujoco.MjModel, mujoco.MjData
        The simulation.
    obj : ObjectParams
    geom_role : ndarray of shape (n_geoms,) of int
        ``ROLE_*`` of each geom (0 for geoms that never touch anything).
    geom_surface : list of Surface or None
        What each geom sounds like when struck (``None`` for silent geoms).
    container_surface : Surface
        The object seen from inside, for rattle events.
    """

    def __init__(self, obj: ObjectParams) -> None:
        import mujoco

        self.obj = obj
        self.model = _compiled(obj)
        self.data = mujoco.MjData(self.model)
        m = self.model

        self.arm = ArmLayout.of(m)
        obj_joint = m.joint("object_free")
        self.obj_qadr = int(obj_joint.qposadr[0])
        self.obj_dadr = int(obj_joint.dofadr[0])
        self.obj_body = int(m.body("object").id)
        try:
            crush = m.joint("object_crush")
        except KeyError:  # a rigid object
            self.crush_qadr = self.crush_dadr = -1
        else:
            self.crush_qadr, self.crush_dadr = int(crush.qposadr[0]), int(crush.dofadr[0])
        self.layout = content_layout(obj)
        n_pieces = self.layout.n_pieces if self.layout else 0
        # Each piece's x, y, z joints are consecutive: one qpos address per piece.
        self.piece_qadr = [int(m.joint(f"piece{i}_x").qposadr[0]) for i in range(n_pieces)]
        #: Joint ids of the pieces' slide joints (their limits are the cavity's walls).
        self.piece_joints = np.array(
            [m.joint(f"piece{i}_{ax}").id for i in range(n_pieces) for ax in "xyz"], dtype=np.int64
        )
        self.grip_site = int(m.site("grip").id)
        self.mic_site = int(m.site("mic").id)
        self.ft_force_adr = int(m.sensor("ft_force").adr[0])
        self.ft_torque_adr = int(m.sensor("ft_torque").adr[0])

        size = max(obj.width, obj.depth, obj.height)
        obj_surface = Surface(obj.material, size, obj.mass, "object")
        self.container_surface = Surface(obj.material, size, obj.mass, "container")
        roles = np.zeros(m.ngeom, dtype=np.int8)
        surfaces: list[Surface | None] = [None] * m.ngeom
        table_surface = Surface("wood", 1.2, 25.0, "table")
        floor_surface = Surface("ceramic", 3.0, 500.0, "table")
        pad_surface = Surface("rubber", 0.06, 0.05, "gripper")
        palm_surface = Surface("metal", 0.12, 0.6, "gripper")
        piece_surface = None
        if self.layout is not None:
            cp = content_props(obj.contents)
            piece_surface = Surface(cp.material, cp.piece_size, self.layout.piece_mass, "content")
        for g in range(m.ngeom):
            name = mujoco.mj_id2name(m, mujoco.mjtObj.mjOBJ_GEOM, g) or ""
            if name in ("table", "floor"):
                roles[g], surfaces[g] = ROLE_TABLE, table_surface if name == "table" else floor_surface
            elif name.startswith("pad_"):
                roles[g], surfaces[g] = ROLE_GRIPPER, pad_surface
            elif name == "palm":
                roles[g], surfaces[g] = ROLE_GRIPPER, palm_surface
            elif name.startswith("obj_"):
                roles[g], surfaces[g] = ROLE_OBJECT, obj_surface
            elif name.startswith("piece"):
                roles[g], surfaces[g] = ROLE_CONTENT, piece_surface
        self.geom_role = roles
        self.geom_surface = surfaces
        self.geom_body = np.asarray(m.geom_bodyid, dtype=np.int64)
        self.body_root = np.asarray(m.body_rootid, dtype=np.int64)

    @property
    def mic_position(self) -> tuple[float, float, float]:
        return tuple(float(x) for x in self.model.site_pos[self.mic_site])  # type: ignore[return-value]

    def reset(self, q_arm: np.ndarray, finger: float, placement: Sequence[float], rng: np.random.Generator) -> None:
        """Put the arm at ``q_arm``, the fingers at ``finger`` and the object at its place.

        Parameters
        ----------
        q_arm : ndarray of shape (7,)
            Arm joint angles in rad.
        finger : float
            Finger joint value (half opening) in m.
        placement : (dx, dy, yaw)
            Offset of the object from :data:`OBJECT_HOME` in m and its yaw in rad.
        rng : numpy.random.Generator
            Jitters the starting positions of the contents' pieces.
        """
        import mujoco

        m, d = self.model, self.data
        mujoco.mj_resetData(m, d)
        d.qpos[self.arm.arm_qpos] = q_arm
        d.qpos[self.arm.finger_qpos] = finger
        dx, dy, yaw = (float(v) for v in placement)
        a = self.obj_qadr
        d.qpos[a : a + 3] = (OBJECT_HOME[0] + dx, OBJECT_HOME[1] + dy, 0.0005)
        d.qpos[a + 3 : a + 7] = (math.cos(yaw / 2), 0.0, 0.0, math.sin(yaw / 2))
        if self.layout is not None:
            self._place_pieces(rng)
        d.ctrl[self.arm.finger_actuators] = finger
        mujoco.mj_forward(m, d)

    def _place_pieces(self, rng: np.random.Generator) -> None:
        assert self.layout is not None
        lay = self.layout
        r = lay.radius
        ix, iy, iz = lay.inner_half
        gap = 2.1 * r
        # Cells of a lattice in the cavity, filled from the bottom layer up (joint
        # coordinates are relative to the cavity's centre); the pieces settle before
        # anything is recorded.
        nx = max(int((2 * (ix - r)) // gap) + 1, 1)
        ny = max(int((2 * (iy - r)) // gap) + 1, 1)
        layer = [((i - (nx - 1) / 2) * gap, (j - (ny - 1) / 2) * gap) for i in range(nx) for j in range(ny)]
        cells: list[tuple[float, float, float]] = []
        k = 0
        while len(cells) < lay.n_pieces:
            z = -(iz - r) + 0.02 * r + k * gap
            cells += [(x, y, min(z, iz - r)) for x, y in layer]
            k += 1
        for (x, y, z), qadr in zip(cells, self.piece_qadr, strict=False):
            jitter = rng.uniform(-0.02, 0.02, size=2) * r
            self.data.qpos[qadr : qadr + 3] = (x + jitter[0], y + jitter[1], z)


@functools.lru_cache(maxsize=64)
def _compiled(obj: ObjectParams) -> Any:  # a mujoco.MjModel (mujoco ships no types)
    import mujoco

    return mujoco.MjModel.from_xml_string(build_mjcf(obj))


def make_world(obj: ObjectParams) -> World:
    """A fresh world (own MjData) for ``obj``; compiled models are cached per object."""
    return World(obj)
