"""What a scene is: the shape every simulated scene has, so that the generator treats them alike.

A scene is what performs a preset's behaviours on its objects: the table-top arm, the robot
hand, the shape sorter. Each scene module of this package describes one as a :class:`Scene`;
:mod:`sensorimotor.sim.scenes` registers them. A scene's physics (MuJoCo models, controllers,
sound) is imported only by :meth:`Scene.load`, so that the registry, the presets and
``sensorimotor simulate --help`` stay cheap to import and work without MuJoCo.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any

if TYPE_CHECKING:  # the records pull in the store (zarr, pyarrow): not for the registry's import
    from sensorimotor.data.records import Interaction

#: ``simulate(obj, behavior, trial, *, seed, config) -> Interaction``: one interaction of one
#: object of the scene's catalogue (:func:`sensorimotor.sim.episode.simulate_interaction`).
SimulateFn = Callable[..., "Interaction"]
#: ``make_catalogue(kind, n_objects, *, seed) -> list of objects``: the objects the scene can
#: simulate, each with a ``name`` and a ``to_object_info()`` (:func:`sensorimotor.sim.catalogue.make_catalogue`).
CatalogueFn = Callable[..., Sequence[Any]]
#: ``config_type(**fields) -> config``: the scene's configuration, built from the preset's
#: modalities, audio flag and settings (:class:`sensorimotor.sim.episode.SimConfig`).
ConfigFn = Callable[..., Any]


@dataclass(frozen=True)
class SceneBackend:
    """A scene's physics, as the generator calls it.

    Attributes
    ----------
    config_type : callable
        The scene's configuration dataclass; its fields are what ``--set`` may change.
    make_catalogue : callable
        ``make_catalogue(kind, n_objects, *, seed)``: the objects of one catalogue kind.
    simulate : callable
        ``simulate(obj, behavior, trial, *, seed, config)``: one interaction. A module-level
        function, so that worker processes can unpickle it by name.
    """

    config_type: ConfigFn
    make_catalogue: CatalogueFn
    simulate: SimulateFn


@dataclass(frozen=True)
class Scene:
    """A registered scene: its name, what it is, the objects it simulates and how to load its physics.

    Attributes
    ----------
    name : str
        The key presets name it by (``SimPreset.scene``); it also appears in simulation errors.
    description : str
        One sentence: what performs the behaviours, on what.
    catalogues : tuple of str
        The catalogue kinds whose objects the scene simulates (``SimPreset.catalogue`` must be
        one of them).
    load : callable
        ``load() -> SceneBackend``: imports the physics. Raises :class:`ImportError` when a
        part of it (MuJoCo) is missing.
    """

    name: str
    description: str
    catalogues: tuple[str, ...]
    load: Callable[[], SceneBackend]

    def __post_init__(self) -> None:
        # A malformed scene fails when its module is imported, not in the middle of a run.
        if not self.name or not isinstance(self.name, str):
            raise ValueError(f"a scene's name must be a non-empty string, got {self.name!r}")
        if not self.description:
            raise ValueError(f"scene {self.name!r} has no description")
        if (
            not isinstance(self.catalogues, tuple)
            or not self.catalogues
            or not all(isinstance(c, str) and c for c in self.catalogues)
        ):
            raise ValueError(f"scene {self.name!r} must name the catalogue kinds it simulates, got {self.catalogues!r}")
        if not callable(self.load):
            raise ValueError(f"scene {self.name!r}: load must be callable, got {self.load!r}")
