"""Dataset generation: presets, seeds, streaming, resuming and worker-count independence.

The physics is replaced by a fast deterministic fake (same signature as
``simulate_interaction``), so these tests check the generator alone.
"""

from __future__ import annotations

import dataclasses
import os
import re
import subprocess
import sys
import time
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
import pytest

from sensorimotor.data import Interaction, ObjectInfo, Quantity, Signal, open_dataset, save_dataset
from sensorimotor.data.synthetic import make_synthetic_dataset
from sensorimotor.errors import InvalidOptionError, SensorimotorError, SimulationError
from sensorimotor.sim import generate, scenes
from sensorimotor.sim.generate import generate_dataset, interaction_seed, run_generation
from sensorimotor.sim.presets import PRESETS, get_preset
from sensorimotor.sim.scenes import Backend, SceneBackend, get_scene

HERE = Path(__file__).resolve().parent


# -- the fake physics (module level: spawned workers import it by name) ----------------
@dataclass(frozen=True)
class FakeObject:
    name: str
    category: str
    weight: float

    def to_object_info(self) -> ObjectInfo:
        return ObjectInfo(
            self.name,
            self.category,
            {
                "weight": Quantity(self.weight, "g"),
                "height": Quantity(100.0, "mm"),
                "material": "wood",
                "compliance": Quantity(0.0, "m/N"),
            },
        )


@dataclass(frozen=True)
class FakeConfig:
    control_rate: float = 500.0
    audio: bool = True
    audio_rate: int = 44100
    modalities: tuple[str, ...] = ("torque", "position", "ft.wrist", "fingers", "audio")
    delay: float = 0.0  # seconds the odd trials take, to make workers finish out of order


def fake_catalogue(kind: str, n_objects: int, *, seed: int) -> list[FakeObject]:
    rng = np.random.default_rng(seed)
    return [FakeObject(f"obj_{i:02d}", f"cat{i % 2}", round(float(rng.uniform(10, 500)), 3)) for i in range(n_objects)]


def fake_simulate(obj: FakeObject, behavior: str, trial: int, *, seed: int, config: FakeConfig) -> Interaction:
    if config.delay and trial % 2:
        time.sleep(config.delay)
    rng = np.random.default_rng(seed)
    signals = {}
    joints = tuple(f"joint{i}" for i in range(1, 8))
    if "torque" in config.modalities:
        torque = obj.weight / 100 + rng.normal(size=(50, 7))
        signals["torque"] = Signal(torque, config.control_rate, joints, ("N*m",) * 7)
    if "position" in config.modalities:
        signals["position"] = Signal(rng.normal(size=(50, 7)), config.control_rate, joints, ("rad",) * 7)
    if "audio" in config.modalities and config.audio:
        pcm = rng.integers(-3000, 3000, size=(220, 1)).astype(np.int16)
        signals["audio"] = Signal(pcm, config.audio_rate, ("mic",), ("int16 PCM (full scale 32768)",))
    meta = {"seed": seed, "sim_seconds": 0.1}
    return Interaction(f"{obj.name}/{behavior}/{trial}", obj.name, behavior, trial, signals, metadata=meta)


class CrashingSimulate:
    """The fake, raising after ``after`` interactions (a simulation that fails midway)."""

    def __init__(self, after: int) -> None:
        self.after = after
        self.calls = 0

    def __call__(self, *args: Any, **kwargs: Any) -> Interaction:
        if self.calls >= self.after:
            raise RuntimeError("simulated crash")
        self.calls += 1
        return fake_simulate(*args, **kwargs)


class ExitingSimulate(CrashingSimulate):
    """The fake, killing the process after ``after`` interactions (no cleanup at all)."""

    def __call__(self, *args: Any, **kwargs: Any) -> Interaction:
        if self.calls >= self.after:
            os._exit(3)
        return super().__call__(*args, **kwargs)


def engine_failure(obj: FakeObject, behavior: str, trial: int, *, seed: int, config: FakeConfig) -> Interaction:
    """What MuJoCo raises on a model its schema rejects (three lines of text)."""
    if behavior == "shake":
        raise ValueError("XML Error: Schema violation: unrecognized attribute: 'solmix'\nElement 'geom', line 83\n")
    return fake_simulate(obj, behavior, trial, seed=seed, config=config)


def run(out: Path, **kwargs: Any) -> generate.GenerationReport:
    options: dict[str, Any] = {
        "n_objects": 2,
        "n_trials": 1,
        "progress": False,
        "simulate": fake_simulate,
        "catalogue": fake_catalogue,
        "make_config": FakeConfig,
    }
    options.update(kwargs)
    return run_generation(options.pop("preset", "demo"), out, **options)


def hard_crash_run(out: str, after: int) -> None:
    """Entry point of the subprocess in :func:`test_resume_after_a_hard_kill`."""
    run(Path(out), simulate=ExitingSimulate(after), commit_every=3)


def fingerprint(path: Path) -> list[tuple[str, tuple[tuple[str, str], ...]]]:
    """Ids in manifest order, with the SHA-256 of each of their arrays."""
    ds = open_dataset(path)
    return [(r.id, tuple((m, ds.array_stats(r.id, m, "signal")[0]) for m in r.signal_modalities)) for r in ds.records]


# -- presets and seeds -----------------------------------------------------------------
def test_presets() -> None:
    s = get_preset("sinapov2011")
    assert (s.catalogue, s.n_objects, s.n_trials, s.n_interactions) == ("sinapov2011", 50, 10, 2500)
    assert s.behaviors == ("lift", "shake", "drop", "crush", "push")
    assert s.modalities == ("torque", "audio") and s.audio
    o = get_preset("ordering32")
    assert (o.catalogue, o.n_objects, o.n_trials) == ("ordering32", 32, 5)
    assert o.behaviors == ("grasp", "lift", "hold", "lower", "drop", "push", "press")
    assert o.modalities == ("torque", "position", "fingers") and not o.audio
    # The preset's own config, under --set overrides.
    built = generate._build_config(dict, o, {})
    assert built["lift_to"] == 0.35 and generate._build_config(dict, o, {"lift_to": 0.3})["lift_to"] == 0.3
    assert "lift_to" not in generate._build_config(dict, s, {})
    d = get_preset("demo")
    assert d.n_interactions <= 600 and d.audio
    assert all(p.description and p.name == k for k, p in PRESETS.items())
    with pytest.raises(AttributeError):
        s.n_objects = 3  # type: ignore[misc]


def test_unknown_preset_lists_the_allowed(tmp_path: Path) -> None:
    with pytest.raises(InvalidOptionError, match=r"sinapov2011.*ordering32"):
        get_preset("nope")
    with pytest.raises(InvalidOptionError, match="demo"):
        run(tmp_path / "x", preset="nope")
    assert not (tmp_path / "x").exists()


def test_interaction_seed_is_stable_and_distinct() -> None:
    a = interaction_seed(0, "obj_00", "lift", 1)
    assert a == interaction_seed(0, "obj_00", "lift", 1)
    others = {
        interaction_seed(1, "obj_00", "lift", 1),
        interaction_seed(0, "obj_01", "lift", 1),
        interaction_seed(0, "obj_00", "shake", 1),
        interaction_seed(0, "obj_00", "lift", 2),
    }
    assert a not in others and len(others) == 4
    assert 0 <= a < 2**63
    # Python's hash() is salted per process; this derivation must not be.
    code = "from sensorimotor.sim.generate import interaction_seed; print(interaction_seed(0, 'obj_00', 'lift', 1))"
    env = {**os.environ, "PYTHONHASHSEED": "123"}
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, env=env, check=True)
    assert int(out.stdout) == a


# -- what is written -------------------------------------------------------------------
def test_generates_a_described_dataset_in_canonical_order(tmp_path: Path) -> None:
    report = run(tmp_path / "ds", seed=7, n_objects=3, n_trials=2)
    assert (report.interactions, report.generated, report.resumed) == (30, 30, 0)
    assert report.sim_seconds == pytest.approx(3.0) and report.workers == 1 and report.audio
    ds = open_dataset(tmp_path / "ds")
    info = ds.info
    assert info.name == "demo" and info.license == "MIT" and info.description
    assert info.provenance.startswith("simulated by sensorimotor ") and info.provenance.endswith("seed 7")
    params = info.extra["generation"]
    assert params["preset"] == "demo" and params["seed"] == 7 and params["n_objects"] == 3 and params["n_trials"] == 2
    behaviors = get_preset("demo").behaviors
    expected = [f"obj_{o:02d}/{b}/{t}" for o in range(3) for b in behaviors for t in (1, 2)]
    assert [r.id for r in ds.records] == expected
    assert ds.behaviors == behaviors
    # Specs carry descriptions, channels, units and rates; only the preset's modalities.
    specs = ds.modality_specs
    assert set(specs) == {"torque", "audio"}
    assert specs["torque"].rate == 500.0 and specs["torque"].units == ("N*m",) * 7 and specs["torque"].description
    assert specs["audio"].rate == 44100 and specs["audio"].channels == ("mic",) and specs["audio"].description
    assert ds.property_specs["weight"].unit == "g" and ds.property_specs["weight"].description
    assert ds.property_specs["compliance"].unit == "m/N"
    assert ds.objects["obj_01"] == fake_catalogue("sinapov2011", 3, seed=7)[1].to_object_info()
    first = ds.interaction(expected[0])
    assert first.metadata["seed"] == interaction_seed(7, "obj_00", "lift", 1)
    assert first.signals["audio"].samples.dtype == np.int16


def test_config_overrides_are_applied_and_checked(tmp_path: Path) -> None:
    run(tmp_path / "ds", config_overrides={"audio": False})
    ds = open_dataset(tmp_path / "ds")
    assert set(ds.modalities) == {"torque"}
    assert ds.info.extra["generation"]["config_overrides"] == {"audio": False}
    with pytest.raises(InvalidOptionError, match="control_rate"):
        run(tmp_path / "other", config_overrides={"nope": 1})


@pytest.mark.parametrize(
    ("kwargs", "match"),
    [
        ({"workers": 0}, "workers"),
        ({"n_objects": -1}, "n_objects"),
        ({"seed": -1}, "seed"),
        ({"n_trials": 1.5}, "n_trials"),
        ({"n_trials": True}, "n_trials=True: expected an integer >= 1"),
        ({"commit_every": 0}, "commit_every=0: expected an integer >= 1"),
        ({"seed": 1.0}, "seed=1.0: expected an integer >= 0"),
        ({"seed": False}, "seed=False"),
    ],
)
def test_bad_arguments(tmp_path: Path, kwargs: dict[str, Any], match: str) -> None:
    with pytest.raises(SensorimotorError, match=match) as exc:
        run(tmp_path / "ds", **kwargs)
    assert "\n" not in str(exc.value)
    assert not (tmp_path / "ds").exists()


# -- resuming --------------------------------------------------------------------------
def test_resume_after_an_exception_matches_an_uninterrupted_run(tmp_path: Path) -> None:
    whole = tmp_path / "whole"
    run(whole)
    part = tmp_path / "part"
    with pytest.raises(SimulationError, match=r"'obj_01/drop/1' of scene 'arm'.*RuntimeError: simulated crash"):
        run(part, simulate=CrashingSimulate(7), commit_every=3)
    # Every interaction that finished before the failure is kept.
    assert len(open_dataset(part)) == 7
    report = run(part)
    assert (report.resumed, report.generated, report.interactions) == (7, 3, 10)
    assert fingerprint(part) == fingerprint(whole)
    assert open_dataset(part).objects == open_dataset(whole).objects


def test_resume_after_a_hard_kill(tmp_path: Path) -> None:
    part = tmp_path / "part"
    code = (
        f"import sys; sys.path.insert(0, {str(HERE)!r}); "
        "import test_generate; test_generate.hard_crash_run(sys.argv[1], 7)"
    )
    proc = subprocess.run([sys.executable, "-c", code, str(part)], capture_output=True, text=True, check=False)
    assert proc.returncode == 3, proc.stderr
    # Killed with 7 done and commits every 3: 6 committed, a stale lock and an orphaned array left.
    assert len(open_dataset(part)) == 6
    assert (part / ".lock").exists()
    report = run(part)
    assert (report.resumed, report.generated) == (6, 4)
    whole = run(tmp_path / "whole").path
    assert fingerprint(part) == fingerprint(whole)


def test_rerunning_a_finished_dataset_does_nothing(tmp_path: Path) -> None:
    run(tmp_path / "ds")
    before = fingerprint(tmp_path / "ds")
    report = run(tmp_path / "ds")
    assert (report.generated, report.resumed, report.interactions) == (0, 10, 10)
    assert fingerprint(tmp_path / "ds") == before


@pytest.fixture(scope="module")
def finished(tmp_path_factory: pytest.TempPathFactory) -> Path:
    return run(tmp_path_factory.mktemp("finished") / "ds").path


@pytest.mark.parametrize(
    ("kwargs", "match"),
    [
        ({"seed": 1}, "seed=0"),
        ({"n_trials": 3}, "n_trials=1"),
        ({"n_objects": 4}, "n_objects=2"),
        ({"preset": "sinapov2011"}, "preset='demo'"),
        ({"config_overrides": {"audio": False}}, "config_overrides"),
    ],
)
def test_a_mismatched_rerun_is_refused(finished: Path, kwargs: dict[str, Any], match: str) -> None:
    before = fingerprint(finished)
    with pytest.raises(SensorimotorError, match=match):
        run(finished, **kwargs)
    assert fingerprint(finished) == before


def test_the_engine_version_is_recorded_and_another_one_cannot_extend_the_dataset(
    finished: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    ds = open_dataset(finished)
    made = generate.engine_version()
    assert ds.info.extra["generation"]["mujoco"] == made and ds.info.extra["simulator"] == f"MuJoCo {made}"
    assert f"MuJoCo {made}" in ds.info.provenance and ds.info.extra["generation"]["sensorimotor"]
    before = fingerprint(finished)
    monkeypatch.setattr(generate, "engine_version", lambda: "9.9.0")
    for kwargs in ({}, {"n_objects": 3}):  # neither resumed nor extended
        with pytest.raises(SensorimotorError, match=f"simulated with MuJoCo {made} and this is MuJoCo 9.9.0") as exc:
            run(finished, **kwargs)
        assert "\n" not in str(exc.value) and f"mujoco=={made}" in str(exc.value)
    assert fingerprint(finished) == before


def test_a_dataset_seeded_by_another_derivation_is_not_resumed(
    finished: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    assert open_dataset(finished).info.extra["generation"]["seeding"] == generate.SEEDING_SCHEME
    before = fingerprint(finished)
    monkeypatch.setattr(generate, "SEEDING_SCHEME", "another/9")
    with pytest.raises(SensorimotorError, match="seeding='sha256-key-path/1'"):
        run(finished)
    assert fingerprint(finished) == before


def test_older_datasets_name_their_engine_in_the_simulator_field() -> None:
    assert generate._stored_engine({}, {"simulator": "MuJoCo 4.0.1"}) == "4.0.1"
    assert generate._stored_engine({"mujoco": "4.1.0"}, {"simulator": "MuJoCo 4.0.1"}) == "4.1.0"
    assert generate._stored_engine({}, {}) is None


@pytest.mark.parametrize("workers", [1, 2])
def test_an_engine_error_is_one_line_naming_the_interaction_and_scene(tmp_path: Path, workers: int) -> None:
    with pytest.raises(SimulationError) as exc:
        run(tmp_path / "ds", simulate=engine_failure, workers=workers)
    text = str(exc.value)
    assert "\n" not in text
    # With two workers either object's shake may fail first.
    assert re.match(r"simulating interaction 'obj_0[01]/shake/1' of scene 'arm' \(seed \d+\) failed", text)
    assert text.endswith("failed: ValueError: XML Error: Schema violation: unrecognized attribute: 'solmix'; "
                         "Element 'geom', line 83")
    if workers == 1:  # what finished before the failure is kept for a rerun
        assert [r.id for r in open_dataset(tmp_path / "ds").records] == ["obj_00/lift/1"]


def test_other_directories_are_refused_or_used(tmp_path: Path) -> None:
    other = save_dataset(make_synthetic_dataset(seed=0), tmp_path / "other")
    with pytest.raises(SensorimotorError, match="not written by `sensorimotor simulate`"):
        run(other)
    junk = tmp_path / "junk"
    junk.mkdir()
    (junk / "notes.txt").write_text("mine")
    with pytest.raises(SensorimotorError, match="not a sensorimotor dataset"):
        run(junk)
    assert (junk / "notes.txt").read_text() == "mine"
    empty = tmp_path / "empty"
    empty.mkdir()
    assert run(empty).interactions == 10


# -- workers ---------------------------------------------------------------------------
def test_the_dataset_does_not_depend_on_the_worker_count(tmp_path: Path) -> None:
    # Odd trials are slow, so the two workers finish out of order.
    slow = {"delay": 0.03}
    one = run(tmp_path / "one", workers=1, n_trials=2, config_overrides=slow)
    two = run(tmp_path / "two", workers=2, n_trials=2, config_overrides=slow)
    assert two.workers == 2 and one.workers == 1
    assert fingerprint(tmp_path / "one") == fingerprint(tmp_path / "two")


def test_generate_dataset_uses_the_physics_of_the_presets_scene(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    # The generator finds the physics through the scene registry: replace the arm's there.
    fake = Backend(config_type=FakeConfig, make_catalogue=fake_catalogue, simulate=fake_simulate)
    arm = get_scene("arm")
    monkeypatch.setitem(scenes._REGISTRY, "arm", dataclasses.replace(arm, load=lambda: fake))
    out = generate_dataset("demo", tmp_path / "ds", n_objects=2, n_trials=1, progress=False)
    assert out == tmp_path / "ds" and len(open_dataset(out)) == 10


def test_a_missing_physics_is_one_line(monkeypatch: pytest.MonkeyPatch) -> None:
    def load() -> SceneBackend:
        raise ModuleNotFoundError("No module named 'mujoco'", name="mujoco")

    monkeypatch.setitem(scenes._REGISTRY, "arm", dataclasses.replace(get_scene("arm"), load=load))
    with pytest.raises(SensorimotorError, match=r"physics simulation is not available .*pip install mujoco") as exc:
        generate.load_backend("arm")
    assert "\n" not in str(exc.value)
    with pytest.raises(InvalidOptionError, match=r"scene='kitchen' is not one of: 'arm', 'handheld'"):
        generate.load_backend("kitchen")
