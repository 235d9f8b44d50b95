"""The hand-held scene (higy2016): a three-fingered robot hand grasps, weighs and rotates an object in its palm.

The preset ``handheld11`` runs in it. Its physics is this package's two modules, which this one
only names for the registry (importing it imports no physics):

- :mod:`sensorimotor.sim.scenes.handheld.world` - the MuJoCo model of the hand on its wrist, with the object;
- :mod:`sensorimotor.sim.scenes.handheld.episode` - one session (grasp, weigh, rotate without letting go) and
  its recorded streams (:class:`~sensorimotor.sim.scenes.handheld.episode.HandheldConfig`).

The objects are the ``"handheld"`` catalogue of :func:`sensorimotor.sim.catalogue.make_catalogue`.
"""

from __future__ import annotations

from sensorimotor.sim.scenes.base import Backend, Scene, SceneBackend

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
    from sensorimotor.sim.scenes.handheld.episode import HandheldConfig, simulate_handheld_interaction

    return Backend(
        config_type=HandheldConfig, make_catalogue=make_catalogue, simulate=simulate_handheld_interaction
    )


SCENE = Scene(
    name=NAME,
    description="a three-fingered robot hand grasps, weighs and rotates an object placed in its palm",
    catalogues=CATALOGUES,
    load=load,
    modalities=("fingers", "springs", "ft.raw", "ft.wrist", "ft.root"),
)
