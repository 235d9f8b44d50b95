"""The scene registry: every scene has the same interface, and names that are not registered fail loudly."""

from __future__ import annotations

import dataclasses
import inspect
import subprocess
import sys

import pytest

from sensorimotor.errors import InvalidOptionError, SensorimotorError
from sensorimotor.sim import scenes
from sensorimotor.sim.presets import PRESETS, SimPreset, get_preset
from sensorimotor.sim.scenes import SCENES, Backend, Scene, SceneBackend, get_scene, register_scene


def _toy_backend() -> SceneBackend:
    return Backend(config_type=dict, make_catalogue=lambda kind, n, *, seed: [], simulate=lambda *a, **k: None)


def test_the_registry_holds_the_three_scenes_in_their_own_modules() -> None:
    assert tuple(SCENES) == ("arm", "handheld", "shape-sorter")
    for module in (scenes.arm, scenes.handheld, scenes.shape_sorter):
        assert SCENES[module.NAME] is module.SCENE and module.SCENE.catalogues == module.CATALOGUES
    with pytest.raises(TypeError):
        SCENES["kitchen"] = SCENES["arm"]  # type: ignore[index]


def test_importing_the_registry_and_the_presets_does_not_import_the_physics() -> None:
    code = (
        "import sys; import sensorimotor.sim.presets, sensorimotor.sim.scenes; "
        "physics = ('mujoco', 'sensorimotor.sim.scenes.arm.episode', 'sensorimotor.sim.scenes.arm.world', "
        "'sensorimotor.sim.scenes.handheld.world', 'sensorimotor.sim.scenes.shape_sorter.world', 'sensorimotor.data'); "
        "print(sorted(m for m in physics if m in sys.modules))"
    )
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert out.stdout.strip() == "[]"


@pytest.mark.parametrize("name", list(SCENES))
def test_each_scene_exposes_the_interface(name: str) -> None:
    scene = get_scene(name)
    assert isinstance(scene, Scene) and scene.name == name and scene.description and scene.catalogues
    backend = scene.load()
    assert isinstance(backend, SceneBackend)
    # The config type: a frozen dataclass with the fields every preset passes.
    config = backend.config_type()
    assert dataclasses.is_dataclass(config) and {"modalities", "audio"} <= {f.name for f in dataclasses.fields(config)}
    with pytest.raises(dataclasses.FrozenInstanceError):
        config.audio = True  # type: ignore[misc]
    # The catalogue: objects of every kind the scene names, with names and dataset records.
    for kind in scene.catalogues:
        (obj,) = backend.make_catalogue(kind, 1, seed=0)
        assert obj.name and obj.to_object_info().name == obj.name
    # The simulate function: module level (workers unpickle it by name), with the generator's signature.
    simulate = backend.simulate
    assert simulate.__qualname__ == simulate.__name__ and simulate.__module__.startswith("sensorimotor.sim.")
    params = list(inspect.signature(simulate).parameters.values())
    assert [p.kind for p in params[:3]] == [inspect.Parameter.POSITIONAL_OR_KEYWORD] * 3  # obj, behavior, trial
    assert [(p.name, p.kind) for p in params[3:]] == [
        ("seed", inspect.Parameter.KEYWORD_ONLY),
        ("config", inspect.Parameter.KEYWORD_ONLY),
    ]


def test_the_scenes_load_the_physics_they_wrap() -> None:
    from sensorimotor.sim import catalogue
    from sensorimotor.sim.scenes.arm import episode
    from sensorimotor.sim.scenes.handheld import episode as handheld
    from sensorimotor.sim.scenes.shape_sorter import episode as shapesorter

    assert get_scene("arm").load() == Backend(
        episode.SimConfig, catalogue.make_catalogue, episode.simulate_interaction
    )
    assert get_scene("handheld").load() == Backend(
        handheld.HandheldConfig, catalogue.make_catalogue, handheld.simulate_handheld_interaction
    )
    assert get_scene("shape-sorter").load() == Backend(
        shapesorter.ShapeSorterConfig,
        shapesorter.make_shapesorter_catalogue,
        shapesorter.simulate_shapesorter_interaction,
    )


def test_an_unknown_scene_is_one_line_listing_the_known_ones() -> None:
    for name in ("kitchen", ["arm"]):
        with pytest.raises(InvalidOptionError) as exc:
            get_scene(name)  # type: ignore[arg-type]
        assert str(exc.value).endswith("is not one of: 'arm', 'handheld', 'shape-sorter'")
        assert "\n" not in str(exc.value)


@pytest.mark.parametrize("name", list(PRESETS))
def test_every_presets_scene_is_registered_and_simulates_its_catalogue(name: str) -> None:
    preset = get_preset(name)
    assert preset.scene in SCENES
    assert preset.catalogue in get_scene(preset.scene).catalogues


def test_a_preset_of_an_unregistered_scene_or_a_foreign_catalogue_is_an_error() -> None:
    demo = get_preset("demo")
    with pytest.raises(InvalidOptionError, match=r"scene='kitchen' is not one of: 'arm'"):
        dataclasses.replace(demo, scene="kitchen")
    with pytest.raises(InvalidOptionError, match=r"catalogue='sinapov2011' is not one of: 'handheld'"):
        dataclasses.replace(demo, scene="handheld")
    with pytest.raises(InvalidOptionError, match="scene="):
        SimPreset("p", "d", "sinapov2011", 1, ("lift",), 1, ("torque",), scene="")


def test_a_scene_registered_twice_is_an_error() -> None:
    before = dict(SCENES)
    with pytest.raises(SensorimotorError, match="scene 'arm' is registered twice"):
        register_scene(dataclasses.replace(get_scene("arm"), description="another arm"))
    toy = Scene("toy", "a scene of the tests", ("toys",), _toy_backend)
    try:
        assert register_scene(toy) is toy and get_scene("toy") is toy
        with pytest.raises(SensorimotorError, match="scene 'toy' is registered twice"):
            register_scene(toy)
    finally:
        scenes._REGISTRY.pop("toy", None)
    assert dict(SCENES) == before
    with pytest.raises(TypeError):
        register_scene("arm")  # type: ignore[arg-type]


@pytest.mark.parametrize(
    ("fields", "match"),
    [
        ({"name": ""}, "non-empty string"),
        ({"description": ""}, "no description"),
        ({"catalogues": ()}, "catalogue kinds"),
        ({"catalogues": "toys"}, "catalogue kinds"),  # a str, not a tuple of kinds
        ({"load": None}, "load must be callable"),
    ],
)
def test_a_malformed_scene_fails_when_made(fields: dict[str, object], match: str) -> None:
    base = {"name": "toy", "description": "d", "catalogues": ("toys",), "load": _toy_backend}
    with pytest.raises(ValueError, match=match):
        Scene(**{**base, **fields})  # type: ignore[arg-type]


def test_a_preset_named_twice_is_an_error() -> None:
    # A dict literal keeps the last of two entries with one name, without a word.
    import dataclasses

    from sensorimotor.errors import SensorimotorError

    name, item = next(iter(PRESETS.items()))
    assert all(key == entry.name for key, entry in PRESETS.items())
    with pytest.raises(SensorimotorError, match="registered twice"):
        PRESETS.add(name, dataclasses.replace(item))
    assert PRESETS[name] is item
