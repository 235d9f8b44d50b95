"""The hand-held scene (higy2016): a three-fingered robot hand grasps, weighs and rotates an object in its palm.

The preset ``handheld11`` runs in it. Its physics is two modules, which this one only names for
the registry:

- :mod:`sensorimotor.sim.hand` - the MuJoCo model of the hand on its wrist, with the object;
- :mod:`sensorimotor.sim.handheld` - one session (grasp, weigh, rotate without letting go) and
  its recorded streams (:class:`~sensorimotor.sim.handheld.HandheldConfig`).

The objects are the ``"handheld"`` catalogue of :func:`sensorimotor.sim.catalogue.make_catalogue`.
"""

from __future__ import annotations

from sensorimotor.sim.scenes.base import Scene, SceneBackend

#: The scene's registry key.
NAME = "handheld"
#: Catalogue kinds of :func:`sensorimotor.sim.catalogue.make_catalogue` that this scene simulates.
CATALOGUES = ("handheld",)


def load() -> SceneBackend:
    """The hand's physics: :class:`HandheldConfig`, :func:`make_catalogue` and :func:`simulate_handheld_interaction`.

    Raises
    ------
    ImportError
        When the physics cannot be imported.
    """
    from sensorimotor.sim.catalogue import make_catalogue
    from sensorimotor.sim.handheld import HandheldConfig, simulate_handheld_interaction

    return SceneBackend(
        config_type=HandheldConfig, make_catalogue=make_catalogue, simulate=simulate_handheld_interaction
    )


SCENE = Scene(
    name=NAME,
    description="a three-fingered robot hand grasps, weighs and rotates an object placed in its palm",
    catalogues=CATALOGUES,
    load=load,
)
