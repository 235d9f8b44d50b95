"""Contact events: what the physics tells the sound synthesiser.

The episode runner extracts these from MuJoCo's contacts at every step; the audio module
turns them into sound. Keeping them a small plain record lets each side be tested alone.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Literal

EventKind = Literal["impact", "slide", "rattle"]

#: Materials the catalogue and the acoustics both know.
MATERIALS = (
    "wood",
    "metal",
    "plastic",
    "glass",
    "ceramic",
    "foam",
    "paper",
    "cardboard",
    "rubber",
    "fabric",
)


@dataclass(frozen=True)
class Surface:
    """One side of a contact, as far as sound is concerned.

    Attributes
    ----------
    material : str
        One of :data:`MATERIALS` (contents use the material of the piece: ``"plastic"``
        beads, ``"metal"`` screws...).
    size : float
        Characteristic size in metres (the larger dimension of the struck body); sets the
        pitch of its vibration modes.
    mass : float
        Mass in kg (heavier bodies ring lower and louder).
    role : str
        ``"object"``, ``"table"``, ``"gripper"``, ``"content"`` or ``"container"``.
    """

    material: str
    size: float
    mass: float
    role: str


@dataclass(frozen=True)
class ContactEvent:
    """A sound-making contact event.

    Attributes
    ----------
    t : float
        Time in seconds from the start of the interaction.
    kind : {"impact", "slide", "rattle"}
        ``impact``: a new contact with a normal approach speed; ``slide``: an ongoing
        contact sliding tangentially during ``duration`` seconds; ``rattle``: an impact of
        a free content piece (bead, grain, screw) inside its container.
    speed : float
        Normal approach speed (impact, rattle) or tangential slip speed (slide), m/s.
    force : float
        Normal contact force in N (for slide; for impacts the peak force of the step).
    duration : float
        For slide events, how long the slide lasts (usually one control step).
    a, b : Surface
        The two bodies in contact.
    """

    t: float
    kind: EventKind
    speed: float
    force: float
    duration: float
    a: Surface
    b: Surface
