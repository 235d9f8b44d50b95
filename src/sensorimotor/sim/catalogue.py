"""Catalogues of simulated objects, generated from parameters.

An :class:`ObjectParams` is everything the world needs to build an object: shape, size,
mass, material, contents and compliance. :func:`make_catalogue` draws a seeded catalogue
for one of the papers' object sets:

``"sinapov2011"``
    A household-like mix in ten categories (cups, bottles, cans, balls, boxes, containers
    with rattling contents, foam, paper, wooden and metal objects). Objects within a
    category are built to be confusable (the same bottle empty, half full and full; two
    cans that differ only in size), as real object sets are.
``"ordering32"``
    32 cylinders and boxes whose weight, height and width are spread roughly uniformly and
    independently (a Latin hypercube), for learning to order objects by a property.
``"handheld"``
    The 11 objects of higy2016 held in a robot hand (bottles, balls, a sponge, a cup, a
    soft toy, boxes, a wooden cylinder), chosen so that every single haptic modality
    confuses some of them; :data:`HANDHELD_CONFUSIONS` says which.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from sensorimotor.data import ObjectInfo, Quantity
from sensorimotor.errors import DataFormatError, InvalidOptionError
from sensorimotor.seeding import generator
from sensorimotor.sim.events import MATERIALS
from sensorimotor.sim.materials import CONTENT_KINDS, content_props

#: Shapes the world can build.
SHAPES = ("cylinder", "box", "sphere")
#: Catalogue kinds :func:`make_catalogue` knows.
CATALOGUES = ("sinapov2011", "ordering32", "handheld")
#: Wall thickness of hollow objects in m (sets the inner volume that contents fill).
WALL = 0.003
#: Widest object the gripper can close on, in m (its fingers open to 10 cm).
MAX_WIDTH = 0.092


@dataclass(frozen=True)
class ObjectParams:
    """Parameters of one simulated object.

    Attributes
    ----------
    name : str
        Unique name, e.g. ``"bottle_half_03"``.
    category : str
        Category label, e.g. ``"bottle"``.
    shape : {"cylinder", "box", "sphere"}
        Outer shape.
    width : float
        Outer diameter (cylinder, sphere) or box width in m; the gripper closes across it.
    depth : float
        Box depth in m (equal to ``width`` for cylinders and spheres).
    height : float
        Height in m (equal to ``width`` for spheres).
    shell_mass : float
        Mass of the object without contents in kg.
    material : str
        One of :data:`sensorimotor.sim.events.MATERIALS`.
    contents : {"none", "water", "beads", "rice", "screws"}
        What fills the object. Beads, rice and screws rattle (a few spheres inside a
        shell); water adds mass and sloshes.
    fill : float
        Fraction of the inner volume filled with contents, 0..1.
    stiffness : float
        Stiffness along the crush (vertical) axis in N/m; ``math.inf`` for rigid objects.
    """

    name: str
    category: str
    shape: str
    width: float
    depth: float
    height: float
    shell_mass: float
    material: str
    contents: str
    fill: float
    stiffness: float

    def __post_init__(self) -> None:
        where = f"object {self.name!r}"
        if not isinstance(self.name, str) or not self.name:
            raise DataFormatError(None, "object", f"expected a non-empty name, got {self.name!r}")
        if self.shape not in SHAPES:
            raise InvalidOptionError("shape", self.shape, SHAPES)
        if self.material not in MATERIALS:
            raise InvalidOptionError("material", self.material, MATERIALS)
        if self.contents not in CONTENT_KINDS:
            raise InvalidOptionError("contents", self.contents, CONTENT_KINDS)
        for field in ("width", "depth", "height", "shell_mass"):
            value = getattr(self, field)
            if not (isinstance(value, int | float) and math.isfinite(value) and value > 0):
                raise DataFormatError(None, where, f"expected a positive finite {field}, got {value!r}")
        if not 0.0 <= self.fill <= 1.0:
            raise DataFormatError(None, where, f"expected fill in [0, 1], got {self.fill!r}")
        if self.contents == "none" and self.fill != 0.0:
            raise DataFormatError(None, where, f"expected fill 0 without contents, got {self.fill!r}")
        if not (self.stiffness > 0):
            raise DataFormatError(None, where, f"expected a positive stiffness (inf if rigid), got {self.stiffness!r}")
        if self.contents != "none" and self.shape == "sphere":
            raise DataFormatError(None, where, "expected a cylinder or box for an object with contents")
        if self.contents != "none" and math.isfinite(self.stiffness):
            raise DataFormatError(None, where, "expected a rigid (stiffness inf) object for an object with contents")
        if self.width > MAX_WIDTH:
            raise DataFormatError(None, where, f"expected width <= {MAX_WIDTH} m (gripper opening), got {self.width}")

    # -- derived quantities -------------------------------------------------------
    @property
    def rigid(self) -> bool:
        """Whether the object does not yield when crushed."""
        return math.isinf(self.stiffness)

    @property
    def inner_volume(self) -> float:
        """Volume inside the walls in m^3 (what contents can fill)."""
        w, d, h = self.width - 2 * WALL, self.depth - 2 * WALL, self.height - 2 * WALL
        if self.shape == "cylinder":
            return math.pi * (w / 2) ** 2 * h
        if self.shape == "box":
            return w * d * h
        return 4.0 / 3.0 * math.pi * (w / 2) ** 3

    @property
    def contents_mass(self) -> float:
        """Mass of the contents in kg."""
        if self.contents == "none":
            return 0.0
        return self.fill * self.inner_volume * content_props(self.contents).bulk_density

    @property
    def mass(self) -> float:
        """Total mass in kg (shell and contents)."""
        return self.shell_mass + self.contents_mass

    @property
    def compliance(self) -> float:
        """Compliance along the crush axis in m/N (0 for rigid objects)."""
        return 0.0 if self.rigid else 1.0 / self.stiffness

    def to_object_info(self) -> ObjectInfo:
        """The object's record for a dataset, with units on every number."""
        return ObjectInfo(
            name=self.name,
            category=self.category,
            properties={
                "weight": Quantity(round(self.mass * 1000.0, 3), "g"),
                "height": Quantity(round(self.height * 1000.0, 3), "mm"),
                "width": Quantity(round(self.width * 1000.0, 3), "mm"),
                "material": self.material,
                "contents": self.contents,
                "compliance": Quantity(self.compliance, "m/N"),
            },
        )


# -- sinapov2011: templates ----------------------------------------------------------
# One row per object: (category, variant, shape, width mm, depth mm, height mm, shell g,
# material, contents, fill, stiffness N/m). Confusable pairs are deliberate.
_INF = math.inf
_HOUSEHOLD: tuple[tuple[str, str, str, float, float, float, float, str, str, float, float], ...] = (
    ("cup", "plastic", "cylinder", 78, 78, 95, 18, "plastic", "none", 0.0, 1800),
    ("cup", "paper", "cylinder", 80, 80, 100, 10, "paper", "none", 0.0, 900),
    ("cup", "ceramic", "cylinder", 82, 82, 95, 290, "ceramic", "none", 0.0, _INF),
    ("cup", "metal", "cylinder", 80, 80, 90, 160, "metal", "none", 0.0, _INF),
    ("cup", "paperbig", "cylinder", 86, 86, 120, 14, "paper", "none", 0.0, 700),
    ("bottle", "empty", "cylinder", 66, 66, 210, 25, "plastic", "none", 0.0, 1500),
    ("bottle", "half", "cylinder", 66, 66, 210, 25, "plastic", "water", 0.5, _INF),
    ("bottle", "full", "cylinder", 66, 66, 210, 25, "plastic", "water", 0.95, _INF),
    ("bottle", "smallempty", "cylinder", 58, 58, 170, 18, "plastic", "none", 0.0, 1700),
    ("bottle", "smallfull", "cylinder", 58, 58, 170, 18, "plastic", "water", 0.9, _INF),
    ("can", "empty", "cylinder", 66, 66, 122, 15, "metal", "none", 0.0, 5000),
    ("can", "full", "cylinder", 66, 66, 122, 15, "metal", "water", 0.95, _INF),
    ("can", "half", "cylinder", 66, 66, 122, 15, "metal", "water", 0.5, _INF),
    ("can", "tall", "cylinder", 58, 58, 150, 17, "metal", "none", 0.0, 5500),
    ("can", "food", "cylinder", 74, 74, 110, 55, "metal", "water", 0.9, _INF),
    ("ball", "rubber", "sphere", 65, 65, 65, 120, "rubber", "none", 0.0, _INF),
    ("ball", "foam", "sphere", 70, 70, 70, 12, "foam", "none", 0.0, 350),
    ("ball", "plastic", "sphere", 72, 72, 72, 35, "plastic", "none", 0.0, _INF),
    ("ball", "wood", "sphere", 55, 55, 55, 60, "wood", "none", 0.0, _INF),
    ("ball", "tennis", "sphere", 66, 66, 66, 58, "fabric", "none", 0.0, 4000),
    ("box", "cardboard", "box", 70, 100, 80, 40, "cardboard", "none", 0.0, 2500),
    ("box", "cardboardtall", "box", 70, 90, 150, 60, "cardboard", "none", 0.0, 2200),
    ("box", "wood", "box", 70, 100, 80, 180, "wood", "none", 0.0, _INF),
    ("box", "plastic", "box", 75, 110, 70, 70, "plastic", "none", 0.0, _INF),
    ("box", "cardboardsmall", "box", 60, 80, 60, 25, "cardboard", "none", 0.0, 3000),
    ("container", "beads", "cylinder", 72, 72, 110, 45, "plastic", "beads", 0.4, _INF),
    ("container", "rice", "cylinder", 72, 72, 110, 45, "plastic", "rice", 0.5, _INF),
    ("container", "screws", "cylinder", 74, 74, 100, 80, "metal", "screws", 0.3, _INF),
    ("container", "beadsbox", "box", 70, 95, 85, 55, "cardboard", "beads", 0.35, _INF),
    ("container", "empty", "cylinder", 72, 72, 110, 45, "plastic", "none", 0.0, _INF),
    ("foam", "block", "box", 70, 90, 80, 16, "foam", "none", 0.0, 500),
    ("foam", "blocksoft", "box", 70, 90, 80, 14, "foam", "none", 0.0, 250),
    ("foam", "cylinder", "cylinder", 70, 70, 100, 14, "foam", "none", 0.0, 400),
    ("foam", "tall", "box", 60, 60, 140, 18, "foam", "none", 0.0, 350),
    ("foam", "small", "box", 55, 70, 55, 8, "foam", "none", 0.0, 700),
    ("paper", "ball", "sphere", 65, 65, 65, 20, "paper", "none", 0.0, 300),
    ("paper", "ballbig", "sphere", 80, 80, 80, 30, "paper", "none", 0.0, 250),
    ("paper", "tube", "cylinder", 45, 45, 110, 14, "paper", "none", 0.0, 1200),
    ("paper", "roll", "cylinder", 90, 90, 100, 25, "paper", "none", 0.0, 800),
    ("paper", "bag", "box", 80, 100, 120, 30, "paper", "none", 0.0, 450),
    ("wood", "block", "box", 60, 60, 60, 140, "wood", "none", 0.0, _INF),
    ("wood", "cylinder", "cylinder", 50, 50, 120, 150, "wood", "none", 0.0, _INF),
    ("wood", "blockbig", "box", 75, 75, 90, 330, "wood", "none", 0.0, _INF),
    ("wood", "dowel", "cylinder", 35, 35, 150, 95, "wood", "none", 0.0, _INF),
    ("wood", "flat", "box", 80, 120, 40, 230, "wood", "none", 0.0, _INF),
    ("metal", "cylinder", "cylinder", 40, 40, 100, 340, "metal", "none", 0.0, _INF),
    ("metal", "block", "box", 50, 50, 50, 330, "metal", "none", 0.0, _INF),
    ("metal", "tin", "box", 80, 110, 60, 110, "metal", "none", 0.0, _INF),
    ("metal", "pipe", "cylinder", 45, 45, 150, 260, "metal", "none", 0.0, _INF),
    ("metal", "cup", "cylinder", 75, 75, 85, 210, "metal", "none", 0.0, _INF),
)


def _jitter(rng: np.random.Generator, value: float, rel: float) -> float:
    return float(value * (1.0 + rel * rng.uniform(-1.0, 1.0)))


def _household(n_objects: int, rng: np.random.Generator) -> list[ObjectParams]:
    categories = list(dict.fromkeys(t[0] for t in _HOUSEHOLD))
    by_cat = {c: [t for t in _HOUSEHOLD if t[0] == c] for c in categories}
    # Round robin over categories so a small catalogue still spans them all; beyond the
    # 50 templates, further rounds reuse them with new size and mass jitter.
    rows: list[tuple[str, str, str, float, float, float, float, str, str, float, float]] = []
    rnd = 0
    while len(rows) < n_objects:
        for c in categories:
            rows.append(by_cat[c][rnd % len(by_cat[c])])
            if len(rows) == n_objects:
                break
        rnd += 1
    out = []
    count: dict[str, int] = {}
    for cat, variant, shape, w, d, h, shell_g, material, contents, fill, stiffness in rows:
        count[cat] = count.get(cat, 0) + 1
        width = min(_jitter(rng, w, 0.04) / 1000.0, MAX_WIDTH)
        height = _jitter(rng, h, 0.04) / 1000.0
        if shape == "sphere":
            depth = height = width
        elif shape == "cylinder":
            depth = width
        else:
            depth = _jitter(rng, d, 0.04) / 1000.0
        out.append(
            ObjectParams(
                name=f"{cat}_{variant}_{count[cat]:02d}",
                category=cat,
                shape=shape,
                width=round(width, 4),
                depth=round(depth, 4),
                height=round(height, 4),
                shell_mass=round(_jitter(rng, shell_g, 0.08) / 1000.0, 4),
                material=material,
                contents=contents,
                fill=round(min(_jitter(rng, fill, 0.05), 1.0), 3),
                stiffness=stiffness if math.isinf(stiffness) else round(_jitter(rng, stiffness, 0.1), 1),
            )
        )
    return out


def _latin_hypercube(n: int, dims: int, rng: np.random.Generator) -> np.ndarray:
    """(n, dims) samples in [0, 1): one per stratum in every dimension, strata shuffled."""
    u = (np.arange(n)[:, None] + rng.uniform(0.0, 1.0, size=(n, dims))) / n
    for j in range(dims):
        u[:, j] = rng.permutation(u[:, j])
    return u


def _ordering(n_objects: int, rng: np.random.Generator) -> list[ObjectParams]:
    # Ranges wide enough for the paper's series of five objects with steps above its
    # thresholds (50 g, 15 mm width, 50 mm height).
    weight_g = (50.0, 650.0)
    height_mm = (40.0, 280.0)
    width_mm = (30.0, 90.0)
    u = _latin_hypercube(n_objects, 3, rng)
    out = []
    for i in range(n_objects):
        weight = (weight_g[0] + u[i, 0] * (weight_g[1] - weight_g[0])) / 1000.0
        height = (height_mm[0] + u[i, 1] * (height_mm[1] - height_mm[0])) / 1000.0
        width = (width_mm[0] + u[i, 2] * (width_mm[1] - width_mm[0])) / 1000.0
        shape = "cylinder" if i % 2 == 0 else "box"
        depth = width if shape == "cylinder" else width * float(rng.uniform(1.0, 1.3))
        volume = (math.pi * width**2 / 4.0 if shape == "cylinder" else width * depth) * height
        density = weight / volume
        # The material follows from the density, as it would for real objects.
        if density > 2000.0:
            material = "metal"
        elif density > 900.0:
            material = str(rng.choice(["plastic", "ceramic"]))
        elif density > 350.0:
            material = str(rng.choice(["wood", "plastic"]))
        else:
            material = str(rng.choice(["cardboard", "paper", "plastic"]))
        stiffness = math.inf
        if material in ("cardboard", "paper"):
            stiffness = round(float(rng.uniform(1500.0, 5000.0)), 1)
        out.append(
            ObjectParams(
                name=f"object_{i + 1:02d}",
                category=f"{shape}_{material}",
                shape=shape,
                width=round(width, 4),
                depth=round(depth, 4),
                height=round(height, 4),
                shell_mass=round(weight, 4),
                material=material,
                contents="none",
                fill=0.0,
                stiffness=stiffness,
            )
        )
    return out


# -- handheld: the 11 objects of higy2016 ---------------------------------------------
# One row per object: (category, variant, shape, width mm, depth mm, height mm, mass g,
# material, stiffness N/m). In the hand (see sim.scenes.handheld.world) a cylinder lies across the palm
# (width = diameter, height = length); a box has its depth along the palm, its width across
# it and its height up. The order puts confusable objects next to each other, so a small
# catalogue (the first n) still holds a designed confusion.
_HANDHELD: tuple[tuple[str, str, str, float, float, float, float, str, float], ...] = (
    # An empty water bottle and the same bottle stuffed with paper: one shape and wall
    # compliance, six times the mass.
    ("bottle", "empty", "cylinder", 66, 66, 200, 25, "plastic", 2000),
    ("bottle", "paper", "cylinder", 66, 66, 200, 150, "plastic", 2000),
    # A sponge and a soft foam ball: both light and soft, different shapes.
    ("sponge", "kitchen", "box", 90, 70, 40, 12, "foam", 250),
    ("ball", "foam", "sphere", 70, 70, 70, 14, "foam", 300),
    # A plastic cup (light, yielding), a tennis ball, a soft toy and a tea box: the last
    # three weigh the same.
    ("cup", "plastic", "cylinder", 72, 72, 95, 15, "plastic", 800),
    ("ball", "tennis", "sphere", 66, 66, 66, 58, "fabric", 5000),
    ("toy", "turtle", "box", 85, 75, 50, 60, "fabric", 500),
    ("box", "tea", "box", 90, 65, 55, 60, "cardboard", 3000),
    # A hard plastic bottle of the water bottles' shape; a round food box; a wooden toy.
    ("bottle", "hard", "cylinder", 66, 66, 200, 90, "plastic", _INF),
    ("box", "food", "cylinder", 84, 84, 80, 100, "cardboard", 4000),
    ("wood", "cylinder", "cylinder", 50, 50, 110, 130, "wood", _INF),
)

#: Which objects each handheld modality is designed to confuse (names of the first 11).
#: Finger positions see shape and size (and how far a soft object yields); the springs see
#: how hard each phalanx presses, which the grasp's contact threshold makes about the same
#: on any firm object of a similar shape; the F/T streams see mass and inertia.
HANDHELD_CONFUSIONS: dict[str, tuple[tuple[str, str], ...]] = {
    # One bottle shape: the fingers close to the same posture whatever its mass or
    # hardness; the cup is only a little wider and shorter.
    "fingers": (("bottle_empty", "bottle_paper"), ("bottle_empty", "bottle_hard"), ("bottle_paper", "cup_plastic")),
    # Firm objects of a like cross-section: the fingers stop at the same misalignment.
    "springs": (("bottle_empty", "bottle_paper"), ("bottle_hard", "wood_cylinder"), ("box_tea", "box_food")),
    # Loads 12-15 g and 58-60 g apart by less than the tared sensor's session-to-session
    # error and noise...
    "ft.wrist": (
        ("sponge_kitchen", "ball_foam"),
        ("ball_foam", "cup_plastic"),
        ("ball_tennis", "box_tea"),
        ("toy_turtle", "box_tea"),
    ),
    "ft.root": (
        ("sponge_kitchen", "ball_foam"),
        ("ball_foam", "cup_plastic"),
        ("ball_tennis", "box_tea"),
        ("toy_turtle", "box_tea"),
    ),
    # ...and the raw sensor's offset drift (about 50 g) hides bigger differences too.
    "ft.raw": (
        ("sponge_kitchen", "ball_foam"),
        ("ball_tennis", "box_tea"),
        ("bottle_empty", "cup_plastic"),
        ("bottle_hard", "box_food"),
    ),
}


def _handheld(n_objects: int, rng: np.random.Generator) -> list[ObjectParams]:
    out = []
    for i in range(n_objects):
        cat, variant, shape, w, d, h, mass_g, material, stiffness = _HANDHELD[i % len(_HANDHELD)]
        rnd = i // len(_HANDHELD)
        # The first 11 are the paper's objects as they are (the two water bottles must be
        # exactly alike); further rounds are new objects of the same kinds, with jitter.
        rel = 0.0 if rnd == 0 else 1.0
        width = min(_jitter(rng, w, 0.04 * rel) / 1000.0, MAX_WIDTH)
        height = _jitter(rng, h, 0.04 * rel) / 1000.0
        if shape == "sphere":
            depth = height = width
        elif shape == "cylinder":
            depth = width
        else:
            depth = _jitter(rng, d, 0.04 * rel) / 1000.0
        out.append(
            ObjectParams(
                name=f"{cat}_{variant}" + (f"_{rnd + 1}" if rnd else ""),
                category=cat,
                shape=shape,
                width=round(width, 4),
                depth=round(depth, 4),
                height=round(height, 4),
                shell_mass=round(_jitter(rng, mass_g, 0.08 * rel) / 1000.0, 4),
                material=material,
                contents="none",
                fill=0.0,
                stiffness=stiffness if math.isinf(stiffness) else round(_jitter(rng, stiffness, 0.1 * rel), 1),
            )
        )
    return out


def make_catalogue(kind: str, n_objects: int, *, seed: int) -> list[ObjectParams]:
    """Draw a catalogue of ``n_objects`` distinct objects.

    Parameters
    ----------
    kind : {"sinapov2011", "ordering32", "handheld"}
        Which object set (see the module docstring).
    n_objects : int
        How many objects (50, 32 and 11 are the papers' sizes; fewer take an even share of
        the categories - for ``handheld``, the first ones, confusable pairs together - more
        reuse templates with new jitter).
    seed : int
        Seeds the size, mass and stiffness jitter (and, for ``ordering32``, the properties;
        the first 11 ``handheld`` objects are fixed).

    Returns
    -------
    list of ObjectParams
        With unique names.
    """
    if kind not in CATALOGUES:
        raise InvalidOptionError("kind", kind, CATALOGUES)
    if isinstance(n_objects, bool) or not isinstance(n_objects, int | np.integer) or n_objects < 1:
        raise DataFormatError(None, "n_objects", f"expected a positive integer, got {n_objects!r}")
    rng = generator(seed, "catalogue", kind)
    if kind == "sinapov2011":
        return _household(int(n_objects), rng)
    if kind == "handheld":
        return _handheld(int(n_objects), rng)
    return _ordering(int(n_objects), rng)
