"""The shape-sorter scene (koonce): the arm holds a block and explores a plate with three holes.

The preset ``shape-sorter`` runs in it. Its physics is this package's two modules, which this
one only names for the registry (importing it imports no physics):

- :mod:`sensorimotor.sim.scenes.shape_sorter.world` - the plate, the held block and the
  catalogue of (block, hole) pairs, on the arm of :mod:`sensorimotor.sim.scenes.arm.world`;
- :mod:`sensorimotor.sim.scenes.shape_sorter.episode` - one trial of random exploration with the
  controller of :mod:`sensorimotor.sim.control`, and its config
  (:class:`~sensorimotor.sim.scenes.shape_sorter.episode.ShapeSorterConfig`).
"""

from __future__ import annotations

from sensorimotor.sim.scenes.base import Backend, Scene, SceneBackend

#: The scene's registry key (also the preset's and the catalogue's name).
NAME = "shape-sorter"
#: Catalogue kinds of :func:`sensorimotor.sim.scenes.shape_sorter.episode.make_shapesorter_catalogue`.
CATALOGUES = ("shape-sorter",)


def load() -> SceneBackend:
    """The shape sorter's physics: :class:`ShapeSorterConfig`, its catalogue and its simulate function.

    Raises
    ------
    ImportError
        When the physics cannot be imported.
    """
    from sensorimotor.sim.scenes.shape_sorter.episode import (
        ShapeSorterConfig,
        make_shapesorter_catalogue,
        simulate_shapesorter_interaction,
    )

    return Backend(
        config_type=ShapeSorterConfig,
        make_catalogue=make_shapesorter_catalogue,
        simulate=simulate_shapesorter_interaction,
    )


SCENE = Scene(
    name=NAME,
    description="the arm holds a circle, cross or hexagon block and explores a plate with three holes",
    catalogues=CATALOGUES,
    load=load,
    modalities=("torque", "position"),
    # Two behaviours (and one after an entry) instead of up to fifteen: ~6 s simulated, not ~50.
    test_config={"max_behaviors": 2, "after_entry": 1},
)
