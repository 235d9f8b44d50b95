"""Generation presets: which objects, behaviours, trials and sensors a simulated dataset has.

A preset names the scene that performs its behaviours (a key of
:data:`sensorimotor.sim.scenes.SCENES`), a catalogue kind of that scene, its default size,
the behaviours performed in order and the modalities recorded. The generator
(:mod:`sensorimotor.sim.generate`) turns one into a dataset in the store format.

A preset is checked against the scene registry when it is made, so a preset naming a scene
that is not registered (or a catalogue its scene does not simulate) fails when this module
is imported.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass, field
from typing import Any

from sensorimotor.errors import InvalidOptionError
from sensorimotor.registry import Registry
from sensorimotor.sim.scenes import get_scene


@dataclass(frozen=True)
class SimPreset:
    """What a simulated dataset contains.

    Attributes
    ----------
    name : str
        Preset key; also the generated dataset's name.
    description : str
        One paragraph for the dataset's info and ``sensorimotor simulate --help``.
    catalogue : str
        Catalogue kind passed to the scene's ``make_catalogue``: one of its
        :attr:`~sensorimotor.sim.scenes.Scene.catalogues`.
    n_objects : int
        Default number of objects (``--objects`` overrides it).
    behaviors : tuple of str
        Behaviours performed on every object, in this order.
    n_trials : int
        Default trials per (object, behaviour), numbered from 1 (``--trials`` overrides it).
    modalities : tuple of str
        Modalities recorded (``SimConfig.modalities``); audio is synthesised only when
        ``"audio"`` is among them.
    scene : str
        What performs the behaviours, a key of :data:`sensorimotor.sim.scenes.SCENES`: the
        table-top arm and gripper (``"arm"``), the hand holding an object (``"handheld"``) or
        the arm exploring a plate with holes with a block (``"shape-sorter"``).
    sessions : bool
        Whether a trial is one session in which all the behaviours are performed in turn on
        one placement of the object: its interactions then share one seed, from (seed,
        object, trial).
    config : mapping
        The preset's own settings of the scene's config (``--set`` overrides them).
    """

    name: str
    description: str
    catalogue: str
    n_objects: int
    behaviors: tuple[str, ...]
    n_trials: int
    modalities: tuple[str, ...]
    scene: str = "arm"
    sessions: bool = False
    config: Mapping[str, Any] = field(default_factory=dict)

    def __post_init__(self) -> None:
        scene = get_scene(self.scene)  # an unregistered scene: one line listing the registered ones
        if self.catalogue not in scene.catalogues:
            raise InvalidOptionError("catalogue", self.catalogue, scene.catalogues)

    @property
    def audio(self) -> bool:
        """Whether this preset records (and so synthesises) sound."""
        return "audio" in self.modalities

    @property
    def n_interactions(self) -> int:
        """Interactions at the default size."""
        return self.n_objects * len(self.behaviors) * self.n_trials


_SINAPOV_BEHAVIORS = ("lift", "shake", "drop", "crush", "push")

#: Every preset, by name (a name given twice is an error).
PRESETS: Registry[SimPreset] = Registry("preset", "preset")
for _preset in (
    SimPreset(
        name="sinapov2011",
        description=(
            "Simulated 7-DOF arm performing lift, shake, drop, crush and push on 50 household-like "
            "objects (cups, bottles, cans, balls, boxes, containers with rattling contents, soft "
            "foam and paper objects, wood and metal objects), 10 trials each, recording the 7 joint "
            "torques at 500 Hz and sound at 44.1 kHz, after Sinapov et al. (2011), "
            "'Interactive object recognition using proprioceptive and auditory feedback'."
        ),
        catalogue="sinapov2011",
        n_objects=50,
        behaviors=_SINAPOV_BEHAVIORS,
        n_trials=10,
        modalities=("torque", "audio"),
    ),
    SimPreset(
        name="ordering32",
        description=(
            "Simulated 7-DOF arm performing grasp, lift, hold, lower, drop, push and press on 32 "
            "objects whose weight, height and width are spread roughly uniformly and independently, "
            "5 trials each, lifted to one height so the arm holds each in the same posture, recording "
            "joint torques, joint positions and finger positions at 500 Hz (no sound), for learning to "
            "order objects by a property."
        ),
        catalogue="ordering32",
        n_objects=32,
        behaviors=("grasp", "lift", "hold", "lower", "drop", "push", "press"),
        n_trials=5,
        modalities=("torque", "position", "fingers"),
        # Every object held in one posture: the torques of lift, hold and lower then show
        # its weight (sinapov2016's robot lifted objects from one table spot likewise).
        config={"lift_to": 0.35},
    ),
    SimPreset(
        name="demo",
        description=(
            "A small simulated dataset for a first look (what `sensorimotor demo` runs on): 20 "
            "household-like objects x lift, shake, drop, crush and push x 6 trials, with the 7 joint "
            "torques at 500 Hz and sound at 44.1 kHz (the sinapov2011 setting, shrunk to generate in "
            "about a minute on 2 cores)."
        ),
        catalogue="sinapov2011",
        n_objects=20,
        behaviors=_SINAPOV_BEHAVIORS,
        n_trials=6,
        modalities=("torque", "audio"),
    ),
    SimPreset(
        name="handheld11",
        description=(
            "Simulated three-fingered robot hand (7 compliant finger joints, a wrist F/T sensor) holding "
            "11 objects placed in its open palm with a varying pose - an empty and a paper-filled water "
            "bottle, a hard bottle, a sponge, foam and tennis balls, a cup, a soft toy, a tea box, a food "
            "box, a wooden cylinder - 30 sessions each of grasp, weigh (up and down three times) and "
            "rotate (wrist turn), recording finger positions, finger spring misalignment and raw, wrist "
            "and root-frame force/torque at 100 Hz, after Higy et al. (2016), 'Combining sensory "
            "modalities and exploratory procedures to improve haptic object recognition in robotics'."
        ),
        catalogue="handheld",
        n_objects=11,
        behaviors=("grasp", "weigh", "rotate"),
        n_trials=30,
        modalities=("fingers", "springs", "ft.raw", "ft.wrist", "ft.root"),
        scene="handheld",
        sessions=True,
    ),
    SimPreset(
        name="shape-sorter",
        description=(
            "Simulated 7-DOF arm holding a block (circle, cross or hexagon) and exploring a plate with "
            "three holes (circle, cross, hexagon; 2 mm clearance) by random pushes and slides, 3 blocks x "
            "3 holes x 20 trials, recording the 7 joint torques at 500 Hz; each trial records when the block "
            "enters its hole (mismatched pairs never fit) and goes on for five more behaviours, after "
            "Koonce et al., 'Learning to Solve Insertion Tasks Using Exploratory Behaviors'."
        ),
        catalogue="shape-sorter",
        n_objects=9,
        behaviors=("explore",),
        n_trials=20,
        modalities=("torque",),
        scene="shape-sorter",
    ),
):
    PRESETS.add(_preset.name, _preset)


def get_preset(name: str) -> SimPreset:
    """The preset called ``name``.

    Raises
    ------
    InvalidOptionError
        If there is no such preset (the message lists the allowed names).
    """
    try:
        return PRESETS[name]
    except (KeyError, TypeError):
        raise InvalidOptionError("preset", name, tuple(PRESETS)) from None
