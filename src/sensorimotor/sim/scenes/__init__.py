"""The simulated scenes, one module each, in one registry.

A scene is what performs a preset's behaviours (:attr:`sensorimotor.sim.presets.SimPreset.scene`):

``"arm"`` (:mod:`~sensorimotor.sim.scenes.arm`)
    a 7-DOF arm with a gripper explores an object on a table;
``"handheld"`` (:mod:`~sensorimotor.sim.scenes.handheld`)
    a robot hand grasps, weighs and rotates an object in its palm;
``"shape-sorter"`` (:mod:`~sensorimotor.sim.scenes.shape_sorter`)
    the arm holds a block and explores a plate with three holes.

Each scene is a package (``scenes/<scene>/``: its ``world`` - the MuJoCo model - and its
``episode`` - one interaction and the scene's config); the package's ``__init__`` exposes the
same interface - a :class:`Scene` named ``SCENE`` whose :meth:`~Scene.load` gives the scene's
config type, catalogue and simulate function (a :class:`SceneBackend`, usually a
:class:`Backend`) - and is registered here. Presets and the generator find a scene
only through :func:`get_scene`, so a name that is not registered is an error listing the
known ones, never a silent default; registering a name twice is an error too.

Importing this package does not import the physics (MuJoCo): :meth:`Scene.load` does.
"""

from __future__ import annotations

from collections.abc import Mapping
from types import MappingProxyType

from sensorimotor.registry import Registry
from sensorimotor.sim.scenes import arm, handheld, shape_sorter
from sensorimotor.sim.scenes.base import Backend, CatalogueFn, ConfigFn, Scene, SceneBackend, SceneObject, SimulateFn

_REGISTRY: Registry[Scene] = Registry("scene", "scene")
#: Every registered scene by name, in registration order (read-only: use :func:`register_scene`).
SCENES: Mapping[str, Scene] = MappingProxyType(_REGISTRY)


def register_scene(scene: Scene) -> Scene:
    """Add ``scene`` to :data:`SCENES` and return it.

    Raises
    ------
    SensorimotorError
        If a scene of that name is registered already (two modules claiming one name would
        otherwise make one of them unreachable).
    """
    if not isinstance(scene, Scene):
        raise TypeError(f"expected a Scene, got {type(scene).__name__}")
    return _REGISTRY.add(scene.name, scene)


def get_scene(name: str) -> Scene:
    """The scene registered as ``name``.

    Raises
    ------
    InvalidOptionError
        If there is none (the one-line message lists the registered scenes).
    """
    return _REGISTRY.lookup(name)


for _module in (arm, handheld, shape_sorter):
    register_scene(_module.SCENE)
del _module

__all__ = [
    "SCENES",
    "Backend",
    "CatalogueFn",
    "ConfigFn",
    "Scene",
    "SceneBackend",
    "SceneObject",
    "SimulateFn",
    "get_scene",
    "register_scene",
]
