"""What a scene is: the shape every simulated scene has, so that the generator treats them alike.

A scene is what performs a preset's behaviours on its objects: the table-top arm, the robot
hand, the shape sorter. Each scene module of this package describes one as a :class:`Scene`;
:mod:`sensorimotor.sim.scenes` registers them. A scene's physics (MuJoCo models, controllers,
sound) is imported only by :meth:`Scene.load`, so that the registry, the presets and
``sensorimotor simulate --help`` stay cheap to import and work without MuJoCo.
"""

from __future__ import annotations

from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass, field
from types import MappingProxyType
from typing import TYPE_CHECKING, Any, Protocol, runtime_checkable

if TYPE_CHECKING:  # the records pull in the store (zarr, pyarrow): not for the registry's import
    from sensorimotor.data.records import Interaction, ObjectInfo


class SceneObject(Protocol):
    """One object of a scene's catalogue: what the generator needs of it (the physics reads the rest)."""

    @property
    def name(self) -> str:
        """The object's name, unique in its catalogue (the dataset's object key)."""
        ...

    def to_object_info(self) -> ObjectInfo:
        """The object's name, category and properties, as a dataset stores them."""
        ...


class CatalogueFn(Protocol):
    """``make_catalogue(kind, n_objects, *, seed)``: the objects of one catalogue kind.

    As :func:`sensorimotor.sim.catalogue.make_catalogue`; the same arguments give the same
    objects.
    """

    def __call__(self, kind: str, n_objects: int, /, *, seed: int) -> Sequence[SceneObject]: ...


class SimulateFn(Protocol):
    """``simulate(obj, behavior, trial, *, seed, config)``: one interaction of one catalogue object.

    As :func:`sensorimotor.sim.scenes.arm.episode.simulate_interaction`; ``obj`` is one of the
    scene's catalogue objects and ``config`` an instance of its config type, so both are the
    scene's own types here. The same arguments give the same interaction, bit for bit.
    """

    def __call__(self, obj: Any, behavior: str, trial: int, /, *, seed: int, config: Any) -> Interaction: ...


#: ``config_type(**fields) -> config``: the scene's configuration dataclass, built from the
#: preset's modalities, audio flag and settings (:class:`sensorimotor.sim.scenes.arm.episode.SimConfig`).
#: Each scene has its own fields (``--set`` may change any of them), so no protocol fixes them.
ConfigFn = Callable[..., Any]


@runtime_checkable
class SceneBackend(Protocol):
    """A scene's physics, as the generator calls it (:class:`Backend` is the usual one).

    Attributes
    ----------
    config_type : callable
        The scene's configuration dataclass; its fields are what ``--set`` may change.
    make_catalogue : CatalogueFn
        ``make_catalogue(kind, n_objects, *, seed)``: the objects of one catalogue kind.
    simulate : SimulateFn
        ``simulate(obj, behavior, trial, *, seed, config)``: one interaction. A module-level
        function, so that worker processes can unpickle it by name.
    """

    @property
    def config_type(self) -> ConfigFn: ...

    @property
    def make_catalogue(self) -> CatalogueFn: ...

    @property
    def simulate(self) -> SimulateFn: ...


@dataclass(frozen=True)
class Backend:
    """The three functions of a scene's physics: a :class:`SceneBackend` that each scene's ``load`` returns."""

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
    modalities : tuple of str
        Every stream the scene can record (its config's ``modalities`` choose among them);
        the suite test simulates them all and checks each against what the scene declares.
    test_config : mapping
        Cheap settings for the tests that run every scene (``tests/sim/test_suite.py``):
        config overrides, as ``--set`` gives them, that keep one interaction short without
        changing what it records (its streams, rates and channels).
    """

    name: str
    description: str
    catalogues: tuple[str, ...]
    load: Callable[[], SceneBackend]
    modalities: tuple[str, ...] = ()
    test_config: Mapping[str, Any] = field(default_factory=lambda: MappingProxyType({}))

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
