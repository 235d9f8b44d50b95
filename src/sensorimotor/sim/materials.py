"""Physical properties of the materials the simulated objects are made of.

The numbers are order-of-magnitude values for household objects (not engineering data):
densities set default masses, friction and restitution set how objects slide and bounce in
MuJoCo, and the contact softness makes foam and paper yield to the gripper while wood and
metal do not. The sound of a material (its modes and damping) is the acoustics module's
business; it keys on the same names (:data:`sensorimotor.sim.events.MATERIALS`).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from types import MappingProxyType

from sensorimotor.errors import InvalidOptionError
from sensorimotor.sim.events import MATERIALS


@dataclass(frozen=True)
class MaterialProps:
    """Mechanical properties of one material.

    Attributes
    ----------
    density : float
        Bulk density of the solid material in kg/m^3 (a shell's mass is computed from it
        by the catalogue, not here).
    friction : float
        Sliding friction coefficient against a wooden table.
    restitution : float
        Fraction of the normal approach speed kept after an impact, 0..1; mapped onto
        MuJoCo's contact damping ratio.
    soft : bool
        Whether objects of this material are usually compliant (foam, paper, fabric...).
    """

    density: float
    friction: float
    restitution: float
    soft: bool


_PROPS: dict[str, MaterialProps] = {
    "wood": MaterialProps(density=650.0, friction=0.45, restitution=0.45, soft=False),
    "metal": MaterialProps(density=2700.0, friction=0.35, restitution=0.55, soft=False),
    "plastic": MaterialProps(density=1000.0, friction=0.40, restitution=0.50, soft=False),
    "glass": MaterialProps(density=2500.0, friction=0.30, restitution=0.55, soft=False),
    "ceramic": MaterialProps(density=2300.0, friction=0.45, restitution=0.45, soft=False),
    "foam": MaterialProps(density=40.0, friction=0.80, restitution=0.15, soft=True),
    "paper": MaterialProps(density=700.0, friction=0.50, restitution=0.20, soft=True),
    "cardboard": MaterialProps(density=600.0, friction=0.50, restitution=0.25, soft=True),
    "rubber": MaterialProps(density=1100.0, friction=0.90, restitution=0.75, soft=False),
    "fabric": MaterialProps(density=300.0, friction=0.70, restitution=0.10, soft=True),
}
assert set(_PROPS) == set(MATERIALS)


@dataclass(frozen=True)
class ContentProps:
    """What a container's contents are made of.

    Attributes
    ----------
    material : str
        Material of one piece (sets the sound of its impacts).
    piece_size : float
        Real size of one piece in m (bead, grain, screw); the simulation lumps many real
        pieces into a few larger spheres, but sound keys on this size.
    bulk_density : float
        Mass per volume of the filled part of the container in kg/m^3 (pieces and voids).
    restitution : float
        Bounciness of the pieces, 0..1.
    friction : float
        Friction coefficient between pieces and against the walls.
    """

    material: str
    piece_size: float
    bulk_density: float
    restitution: float
    friction: float


#: Contents that can fill a container. ``"water"`` is not a set of pieces: the episode
#: models it as added mass plus a sloshing spring-mass (see :mod:`sensorimotor.sim.scenes.arm.world`).
CONTENTS: MappingProxyType[str, ContentProps] = MappingProxyType(
    {
        "water": ContentProps("plastic", 0.0, 1000.0, 0.0, 0.0),
        "beads": ContentProps("plastic", 0.008, 650.0, 0.55, 0.35),
        "rice": ContentProps("plastic", 0.005, 850.0, 0.15, 0.70),
        "screws": ContentProps("metal", 0.02, 1900.0, 0.45, 0.40),
    }
)

#: Contents names accepted by the catalogue, ``"none"`` included.
CONTENT_KINDS = ("none", *CONTENTS)


def material_props(name: str) -> MaterialProps:
    """Mechanical properties of material ``name``.

    Raises
    ------
    InvalidOptionError
        If ``name`` is not one of :data:`sensorimotor.sim.events.MATERIALS`.
    """
    try:
        return _PROPS[name]
    except KeyError:
        raise InvalidOptionError("material", name, MATERIALS) from None


def content_props(name: str) -> ContentProps:
    """Properties of contents ``name`` (``"water"``, ``"beads"``, ``"rice"``, ``"screws"``)."""
    try:
        return CONTENTS[name]
    except KeyError:
        raise InvalidOptionError("contents", name, tuple(CONTENTS)) from None


def damping_ratio(restitution: float) -> float:
    """MuJoCo contact damping ratio that gives roughly the requested restitution.

    A damped spring contact with damping ratio z loses energy so that the rebound speed is
    about ``exp(-pi z / sqrt(1 - z^2))`` of the approach speed; this inverts that relation,
    clipped to [0.15, 1]: below 0.15 MuJoCo's discrete-time contacts (time constant 10 ms at
    2 ms steps) gain energy, so the bounciest materials all bounce about alike.
    """
    e = min(max(restitution, 0.02), 0.95)
    log_e = math.log(e)
    z = -log_e / math.sqrt(math.pi**2 + log_e**2)
    return min(max(z, 0.15), 1.0)
