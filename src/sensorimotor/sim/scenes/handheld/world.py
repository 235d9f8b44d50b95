"""The hand-held scene: a three-fingered robot hand on a wrist, holding one object.

After the iCub setup of higy2016, reduced to what its haptic modalities need. Frames and
units: metres, kilograms, seconds, radians; world z is up.

- A **forearm** moves on a vertical slide joint (``lift``, for weighing) and carries the
  **wrist**, a hinge about the forearm's axis (``wrist_roll``, pronosupination, for
  rotating). Both are stiff position servos.
- The **hand** is welded to the wrist through a six-axis force/torque sensor (site ``ft``
  at the hand's origin, the wrist point; its frame is the hand frame: x along the fingers,
  z the palm normal). It sees the wrist-to-hand wrench: the hand's own weight and inertia
  plus what the object does to it.
- The palm faces up (hand z = world z at ``wrist_roll`` = 0). Index and middle fingers
  stand at the far edge of the palm and the thumb at the near edge, facing them; each
  curls up and over an object lying on the palm. Seven joints, as the iCub's recorded
  ones: thumb opposition, proximal and distal; index and middle proximal and distal.
- Every finger joint is driven by a position actuator of low gain: a **series spring**
  between the motor's position (the command, what the motor encoders predict for the
  joint) and the joint's measured position. Under contact the spring deflects, and the
  misalignment ``command - position`` is the iCub's "spring" cue: it grows with the force
  the finger exerts.
- The **object** is a free body lying on the palm (cylinders with their axis across the
  palm, along hand y; boxes with depth along x, width along y, height along z). A
  compliant object (finite ``stiffness``) is two halves joined by a spring along the
  palm normal, like the table-top world's crushable objects: closing fingers squeeze the
  upper half towards the lower one by force / stiffness, whatever the object's mass (MuJoCo's
  soft contacts would sink in by an amount set by the masses instead).

The hand collides only with the object; its own parts and the object's halves do not
collide with each other, which keeps a step cheap.
"""

from __future__ import annotations

import functools
import math
from collections.abc import Sequence
from typing import Any

import numpy as np

from sensorimotor.sim.catalogue import ObjectParams
from sensorimotor.sim.materials import material_props
from sensorimotor.sim.mjcf import mjcf_number as _f
from sensorimotor.sim.mjcf import mjcf_vector as _vec

#: MuJoCo time step in seconds.
HAND_TIMESTEP = 0.002
#: The seven recorded finger joints, in channel order (thumb, index, middle).
FINGER_JOINTS = (
    "thumb_oppose",
    "thumb_proximal",
    "thumb_distal",
    "index_proximal",
    "index_distal",
    "middle_proximal",
    "middle_distal",
)
#: The fingers, each with its joints' indices into :data:`FINGER_JOINTS`; one motor per finger.
FINGERS: dict[str, tuple[int, ...]] = {"thumb": (1, 2), "index": (3, 4), "middle": (5, 6)}
#: Gain of each finger joint's series spring, N*m/rad (command - position = torque / gain).
SPRING_GAIN = (0.6, 1.0, 0.6, 1.0, 0.6, 1.0, 0.6)
#: Finger joint command of the open hand, rad.
OPEN_POSTURE = (0.0, 0.15, 0.1, 0.15, 0.1, 0.15, 0.1)
#: Largest command of a proximal and a distal joint, rad.
PROXIMAL_MAX, DISTAL_MAX = 2.2, 1.7
#: Where an object is placed: its centre above this point of the palm (hand frame, m).
PALM_CENTRE = (0.055, 0.0)
#: Half-size of the palm box (x, y, z), m; its top face is the plane hand z = 0.
PALM_HALF = (0.045, 0.042, 0.008)
#: Length of a proximal and of a distal phalanx, m (thumb and fingers alike).
PROXIMAL_LENGTH, DISTAL_LENGTH = 0.045, 0.04
#: Radius of a phalanx (capsule), m.
PHALANX_RADIUS = 0.009
#: Height of the hand's wrist point (F/T site) above the ground at lift = 0, m.
HAND_HEIGHT = 1.0
#: Mass of the hand (palm) and of one phalanx, kg; the model-based F/T estimate knows them.
PALM_MASS, PHALANX_MASS = 0.35, 0.015
#: Fraction of a compliant object's extent along the palm normal taken by its upper half.
TOP_FRACTION = 0.5
#: Friction of the finger pads and palm (rubber-covered, as the iCub's skin).
HAND_FRICTION = 1.0
#: Collision bits: the hand's geoms collide with the object's, nothing else collides.
_HAND_BITS, _OBJECT_BITS = 1, 2




def object_extent(obj: ObjectParams) -> tuple[float, float, float]:
    """Size of ``obj`` along hand x, y and z (the palm normal) as it lies on the palm, m."""
    if obj.shape == "cylinder":
        return (obj.width, obj.height, obj.width)
    if obj.shape == "box":
        return (obj.depth, obj.width, obj.height)
    return (obj.width, obj.width, obj.width)


def _finger_xml(name: str, pos: Sequence[float], quat: str, joints: tuple[str, ...], indent: str) -> str:
    """A finger: optional roll joint, then proximal and distal phalanges on hinges about -y."""
    r = _f(PHALANX_RADIUS)
    inertia = _f(PHALANX_MASS * 0.4 * PHALANX_RADIUS**2 + PHALANX_MASS * PROXIMAL_LENGTH**2 / 12)
    out = [f'{indent}<body name="{name}" pos="{_vec(pos)}" quat="{quat}">']
    if len(joints) == 3:
        out.append(f'{indent}  <joint name="{joints[0]}" axis="1 0 0" range="-0.6 0.6" class="finger"/>')
    prox, dist = joints[-2], joints[-1]
    out += [
        f'{indent}  <joint name="{prox}" axis="0 -1 0" range="-0.2 {_f(PROXIMAL_MAX + 0.2)}" class="finger"/>',
        f'{indent}  <inertial pos="{_f(PROXIMAL_LENGTH / 2)} 0 0" mass="{_f(PHALANX_MASS)}" '
        f'diaginertia="{_f(2e-6)} {inertia} {inertia}"/>',
        f'{indent}  <geom name="{name}_proximal" class="phalanx" fromto="0 0 0 {_f(PROXIMAL_LENGTH)} 0 0" size="{r}"/>',
        f'{indent}  <body name="{name}_distal" pos="{_f(PROXIMAL_LENGTH)} 0 0">',
        f'{indent}    <joint name="{dist}" axis="0 -1 0" range="-0.2 {_f(DISTAL_MAX + 0.2)}" class="finger"/>',
        f'{indent}    <inertial pos="{_f(DISTAL_LENGTH / 2)} 0 0" mass="{_f(PHALANX_MASS)}" '
        f'diaginertia="{_f(2e-6)} {inertia} {inertia}"/>',
        f'{indent}    <geom name="{name}_distal" class="phalanx" fromto="0 0 0 {_f(DISTAL_LENGTH)} 0 0" size="{r}"/>',
        f"{indent}  </body>",
        f"{indent}</body>",
    ]
    return "\n".join(out)


def _hand_xml() -> str:
    px, _, pz = PALM_HALF
    x_far, x_near = PALM_CENTRE[0] + px, PALM_CENTRE[0] - px
    # The knuckles sit low at the palm's edges so that an object lying on the palm clears
    # the open fingers' bases.
    z = 0.002 - PHALANX_RADIUS
    fingers = [
        # The thumb is the same finger turned to face the others (180 degrees about z).
        _finger_xml("thumb", (x_near, 0.0, z), "0 0 0 1", FINGER_JOINTS[0:3], "          "),
        _finger_xml("index", (x_far, 0.022, z), "1 0 0 0", FINGER_JOINTS[3:5], "          "),
        _finger_xml("middle", (x_far, -0.022, z), "1 0 0 0", FINGER_JOINTS[5:7], "          "),
    ]
    return (
        '        <body name="hand" pos="0 0 0">\n'
        '          <site name="ft" pos="0 0 0" size="0.01"/>\n'
        f'          <inertial pos="{_f(PALM_CENTRE[0])} 0 {_f(-pz)}" mass="{_f(PALM_MASS)}" '
        'diaginertia="0.0003 0.0003 0.0005"/>\n'
        f'          <geom name="palm" class="hand" type="box" size="{_vec(PALM_HALF)}" '
        f'pos="{_f(PALM_CENTRE[0])} 0 {_f(-pz)}"/>\n' + "\n".join(fingers) + "\n        </body>\n"
    )


def _half_cylinder_vertices(radius: float, length: float, z0: float, z1: float, n: int = 16) -> str:
    """Vertices of the slice z0..z1 of a cylinder lying along y (axis at z = radius)."""
    pts: list[tuple[float, float, float]] = []
    for a in np.linspace(0.0, math.pi, n):
        for sign in (1.0, -1.0):
            x, zc = radius * math.cos(a), radius + sign * radius * math.sin(a)
            if z0 - 1e-9 <= zc <= z1 + 1e-9:
                pts += [(x, -length / 2, zc), (x, length / 2, zc)]
    for zc in (z0, z1):
        half = math.sqrt(max(radius**2 - (zc - radius) ** 2, 0.0))
        pts += [(sx * half, sy * length / 2, zc) for sx in (-1.0, 1.0) for sy in (-1.0, 1.0)]
    return " ".join(_vec(p) for p in pts)


def _cap_vertices(radius: float, z0: float, z1: float, n_ring: int = 14, n_lat: int = 6) -> str:
    """Vertices of the slice z0..z1 of a sphere whose bottom touches z = 0."""
    pts: list[tuple[float, float, float]] = []
    for zc in np.linspace(z0, z1, n_lat):
        rr = math.sqrt(max(radius**2 - (zc - radius) ** 2, 0.0))
        pts += [(rr * math.cos(a), rr * math.sin(a), zc) for a in np.linspace(0, 2 * math.pi, n_ring, endpoint=False)]
    for zc in (0.0, 2 * radius):
        if z0 - 1e-9 <= zc <= z1 + 1e-9:
            pts.append((0.0, 0.0, zc))
    return " ".join(_vec(p) for p in pts)


def _part_geom(obj: ObjectParams, name: str, z0: float, z1: float, mass: float, attrs: str) -> tuple[str, str]:
    """(asset, geom) of the slice z0..z1 of the object (its frame at the centre of its bottom)."""
    ex, ey, ez = object_extent(obj)
    whole = z0 <= 0.0 and z1 >= ez
    if obj.shape == "box":
        size = _vec((ex / 2, ey / 2, (z1 - z0) / 2))
        pos = f"0 0 {_f((z0 + z1) / 2)}"
        return "", f'<geom name="{name}" type="box" size="{size}" pos="{pos}" mass="{_f(mass)}" {attrs}/>'
    r = ex / 2
    if whole and obj.shape == "sphere":
        return "", f'<geom name="{name}" type="sphere" size="{_f(r)}" pos="0 0 {_f(r)}" mass="{_f(mass)}" {attrs}/>'
    if whole:
        return "", (
            f'<geom name="{name}" type="cylinder" size="{_f(r)} {_f(ey / 2)}" pos="0 0 {_f(r)}" '
            f'quat="0.707107 0.707107 0 0" mass="{_f(mass)}" {attrs}/>'
        )
    verts = _cap_vertices(r, z0, z1) if obj.shape == "sphere" else _half_cylinder_vertices(r, ey, z0, z1)
    asset = f'<mesh name="{name}_mesh" vertex="{verts}"/>'
    return asset, f'<geom name="{name}" type="mesh" mesh="{name}_mesh" mass="{_f(mass)}" {attrs}/>'


def _object_xml(obj: ObjectParams) -> tuple[str, str]:
    """(asset XML, body XML) of the object; its frame is the centre of its bottom (on the palm)."""
    props = material_props(obj.material)
    attrs = f'class="object" friction="{_f(props.friction)} 0.005 0.0001"'
    ez = object_extent(obj)[2]
    body = ['<body name="object" pos="0 0 0">', '<freejoint name="object_free"/>']
    assets = []
    if obj.rigid:
        a, g = _part_geom(obj, "obj_whole", 0.0, ez, obj.mass, attrs)
        assets.append(a)
        body.append(g)
    else:
        z_split = ez * (1.0 - TOP_FRACTION)
        # The halves' masses follow their volumes only roughly; an even split keeps the
        # centre of mass near the middle, as in the real, uniform objects.
        m_top = obj.mass * TOP_FRACTION
        a, g = _part_geom(obj, "obj_base", 0.0, z_split, obj.mass - m_top, attrs)
        assets.append(a)
        body.append(g)
        # Near-critical damping of the upper half on its spring plus a viscous part that
        # grows with stiffness (foam and felt are lossy): squeezed, they do not ring.
        damping = 2 * 0.7 * math.sqrt(obj.stiffness * m_top) + 2e-3 * obj.stiffness
        travel = 0.8 * TOP_FRACTION * ez
        body.append('<body name="object_top" pos="0 0 0">')
        body.append(
            f'<joint name="object_squeeze" type="slide" axis="0 0 1" range="{_f(-travel)} 0.0005" '
            f'stiffness="{_f(obj.stiffness)}" damping="{_f(damping)}" armature="0.001"/>'
        )
        a, g = _part_geom(obj, "obj_top", z_split, ez, m_top, attrs)
        assets.append(a)
        body.append(g)
        body.append("</body>")
    body.append("</body>")
    return "".join(assets), "\n    ".join(body)


def build_hand_mjcf(obj: ObjectParams) -> str:
    """The MJCF text of the hand scene with ``obj`` (created at the origin; placed by a reset)."""
    assets, obj_body = _object_xml(obj)
    springs = "".join(
        f'    <position name="{j}" joint="{j}" kp="{_f(k)}" ctrlrange="-0.6 {_f(PROXIMAL_MAX + 0.2)}"/>\n'
        for j, k in zip(FINGER_JOINTS, SPRING_GAIN, strict=True)
    )
    return f"""<mujoco model="sensorimotor_hand">
  <compiler angle="radian" autolimits="true"/>
  <option timestep="{_f(HAND_TIMESTEP)}" integrator="implicitfast" cone="elliptic" impratio="5"/>
  <size memory="2M"/>
  <default>
    <geom contype="0" conaffinity="0" condim="4" solref="0.008 1" solimp="0.9 0.95 0.001"/>
    <default class="hand"><geom contype="{_HAND_BITS}" conaffinity="{_OBJECT_BITS}"
      friction="{_f(HAND_FRICTION)} 0.01 0.0001" priority="1" rgba="0.25 0.25 0.3 1"/></default>
    <default class="phalanx"><geom type="capsule" contype="{_HAND_BITS}" conaffinity="{_OBJECT_BITS}"
      friction="{_f(HAND_FRICTION)} 0.01 0.0001" priority="1" rgba="0.3 0.3 0.35 1"/></default>
    <default class="object"><geom contype="{_OBJECT_BITS}" conaffinity="{_HAND_BITS}" rgba="0.8 0.5 0.2 1"/></default>
    <default class="finger"><joint damping="0.015" armature="0.0001"/></default>
  </default>
  <asset>{assets}</asset>
  <worldbody>
    <body name="forearm" pos="0 0 {_f(HAND_HEIGHT)}">
      <joint name="lift" type="slide" axis="0 0 1" range="-0.2 0.2" damping="5" armature="0.5"/>
      <inertial pos="-0.1 0 0" mass="1.2" diaginertia="0.004 0.01 0.01"/>
      <body name="wrist" pos="0 0 0">
        <joint name="wrist_roll" axis="1 0 0" range="-2 2" damping="0.2" armature="0.01"/>
        <inertial pos="-0.02 0 0" mass="0.2" diaginertia="1e-4 1e-4 1e-4"/>
{_hand_xml()}      </body>
    </body>
    {obj_body}
  </worldbody>
  <actuator>
    <position name="lift" joint="lift" kp="20000" kv="600" ctrlrange="-0.2 0.2"/>
    <position name="wrist_roll" joint="wrist_roll" kp="60" kv="2.5" ctrlrange="-2 2"/>
{springs}  </actuator>
  <sensor>
    <force name="ft_force" site="ft"/>
    <torque name="ft_torque" site="ft"/>
  </sensor>
</mujoco>
"""


class HandWorld:
    """A compiled hand scene with one object, and the indices the session runner needs.

    Parameters
    ----------
    obj : ObjectParams
        The object to be placed in the hand.

    Attributes
    ----------
    model, data : mujoco.MjModel, mujoco.MjData
    obj : ObjectParams
    finger_qadr : ndarray of shape (7,) of int
        qpos addresses of :data:`FINGER_JOINTS`.
    lift_qadr, roll_qadr : int
        qpos addresses of the forearm's slide and the wrist's roll.
    finger_ctrl : slice
        Their actuators (the series springs' motor commands).
    lift_ctrl, roll_ctrl : int
        Actuators of the forearm's slide and the wrist's roll.
    obj_qadr : int
        qpos address of the object's free joint.
    squeeze_qadr : int
        qpos address of a compliant object's squeeze joint (-1 for a rigid object).
    hand_geoms : ndarray of shape (n_geoms,) of bool
        Which geoms belong to the hand (the object's contacts with them load the F/T sensor).
    ft_site : int
        Id of the F/T sensor's site.
    ft_force_adr, ft_torque_adr : int
        Addresses of its force and torque readings in ``data.sensordata``.
    """

    def __init__(self, obj: ObjectParams) -> None:
        import mujoco

        self.obj = obj
        self.model = _compiled(obj)
        self.data = mujoco.MjData(self.model)
        m = self.model

        self.lift_qadr = int(m.joint("lift").qposadr[0])
        self.roll_qadr = int(m.joint("wrist_roll").qposadr[0])
        self.finger_qadr = np.array([m.joint(j).qposadr[0] for j in FINGER_JOINTS], dtype=np.int64)
        first = int(m.actuator(FINGER_JOINTS[0]).id)
        assert [m.actuator(j).id for j in FINGER_JOINTS] == list(range(first, first + 7))
        self.finger_ctrl = slice(first, first + 7)
        self.lift_ctrl = int(m.actuator("lift").id)
        self.roll_ctrl = int(m.actuator("wrist_roll").id)
        self.obj_qadr = int(m.joint("object_free").qposadr[0])
        try:
            self.squeeze_qadr = int(m.joint("object_squeeze").qposadr[0])
        except KeyError:  # a rigid object
            self.squeeze_qadr = -1
        hand_body = int(m.body("hand").id)
        in_hand = np.zeros(m.nbody, dtype=bool)
        for b in range(m.nbody):
            # Parents come before children, so one pass marks the whole subtree.
            in_hand[b] = b == hand_body or (b > 0 and in_hand[int(m.body_parentid[b])])
        self.hand_geoms = in_hand[np.asarray(m.geom_bodyid)]
        self.ft_site = int(m.site("ft").id)
        self.ft_force_adr = int(m.sensor("ft_force").adr[0])
        self.ft_torque_adr = int(m.sensor("ft_torque").adr[0])
        self._force6 = np.zeros(6)

    def reset(self, placement: Sequence[float], drop: float) -> None:
        """Open the hand, palm up, and put the object above the palm.

        Parameters
        ----------
        placement : (dx, dy, yaw)
            Offset of the object's centre from :data:`PALM_CENTRE` in m (hand frame) and its
            turn about the palm normal in rad.
        drop : float
            Height in m above the palm the object is let go from.
        """
        import mujoco

        m, d = self.model, self.data
        mujoco.mj_resetData(m, d)
        d.qpos[self.finger_qadr] = OPEN_POSTURE
        d.ctrl[self.finger_ctrl] = OPEN_POSTURE
        dx, dy, yaw = (float(v) for v in placement)
        a = self.obj_qadr
        d.qpos[a : a + 3] = (PALM_CENTRE[0] + dx, PALM_CENTRE[1] + dy, HAND_HEIGHT + drop)
        d.qpos[a + 3 : a + 7] = (math.cos(yaw / 2), 0.0, 0.0, math.sin(yaw / 2))
        mujoco.mj_forward(m, d)

    def object_wrench(self) -> np.ndarray:
        """The wrench the hand exerts on the object, at the F/T site in the hand frame.

        The sum over the hand-object contacts, each turned about the site; it is what a
        perfect model-based estimate at the wrist reads (the F/T reading less the hand's own
        weight and inertia), with the sensor's sign (the push that holds the object up is +z
        with the palm up).

        Returns
        -------
        ndarray of shape (6,)
            Force (N) and torque (N*m).
        """
        import mujoco

        m, d = self.model, self.data
        force = np.zeros(3)
        torque = np.zeros(3)
        site = d.site_xpos[self.ft_site]
        hand = self.hand_geoms
        f6 = self._force6
        for i in range(d.ncon):
            con = d.contact[i]
            g1, g2 = int(con.geom[0]), int(con.geom[1])
            if hand[g1] == hand[g2]:
                continue
            mujoco.mj_contactForce(m, d, i, f6)
            frame = con.frame.reshape(3, 3)
            # f6 is what geom1 exerts on geom2, in the contact frame (rows are its axes).
            f = frame.T @ f6[:3]
            t = frame.T @ f6[3:]
            if not hand[g1]:
                f, t = -f, -t
            force += f
            torque += t + np.cross(con.pos - site, f)
        rot = d.site_xmat[self.ft_site].reshape(3, 3)
        return np.concatenate([rot.T @ force, rot.T @ torque])


@functools.lru_cache(maxsize=32)
def _compiled(obj: ObjectParams) -> Any:  # a mujoco.MjModel (mujoco ships no types)
    import mujoco

    return mujoco.MjModel.from_xml_string(build_hand_mjcf(obj))


def make_hand_world(obj: ObjectParams) -> HandWorld:
    """A fresh hand scene (own MjData) for ``obj``; compiled models are cached per object."""
    return HandWorld(obj)
