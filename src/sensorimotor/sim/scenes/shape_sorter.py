"""The shape-sorter scene (koonce): the arm holds a block and explores a plate with three holes.

The preset ``shape-sorter`` runs in it. Its physics, its catalogue of (block, hole) pairs and
its config are one module, :mod:`sensorimotor.sim.shapesorter` (which reuses the arm of
:mod:`sensorimotor.sim.world` and the controller of :mod:`sensorimotor.sim.control`); this
one only names them for the registry.
"""

from __future__ import annotations

from sensorimotor.sim.scenes.base import Scene, SceneBackend

#: The scene's registry key (also the preset's and the catalogue's name).
NAME = "shape-sorter"
#: Catalogue kinds of :func:`sensorimotor.sim.shapesorter.make_shapesorter_catalogue`.
CATALOGUES = ("shape-sorter",)


def load() -> SceneBackend:
    """The shape sorter's physics: :class:`ShapeSorterConfig`, its catalogue and its simulate function.

    Raises
    ------
    ImportError
        When the physics cannot be imported.
    """
    from sensorimotor.sim.shapesorter import (
        ShapeSorterConfig,
        make_shapesorter_catalogue,
        simulate_shapesorter_interaction,
    )

    return SceneBackend(
        config_type=ShapeSorterConfig,
        make_catalogue=make_shapesorter_catalogue,
        simulate=simulate_shapesorter_interaction,
    )


SCENE = Scene(
    name=NAME,
    description="the arm holds a circle, cross or hexagon block and explores a plate with three holes",
    catalogues=CATALOGUES,
    load=load,
)
