"""Generating simulated datasets: every (object, behaviour, trial) of a preset, into the store.

The generator looks the preset's scene up in the scene registry
(:mod:`sensorimotor.sim.scenes`), builds its object catalogue, runs one simulated interaction per
(object, behaviour, trial) - in this process or in a pool of worker processes - and
streams the results into a dataset in the store format as they finish, committing every
few interactions so that an interrupted run resumes where it stopped.

Two things make the dataset independent of how it was produced:

- each interaction's seed derives from ``(seed, object name, behaviour, trial)`` through
  :mod:`sensorimotor.seeding` (a SHA-256 digest of the names, not Python's salted ``hash``),
  so it does not depend on the order, the process or the worker count (in a preset of
  sessions, from ``(seed, object name, trial)``: a session's behaviours share it);
- interactions are added to the dataset in the canonical order (object, behaviour,
  trial) whatever order the workers finish them in, so the manifests list the same ids
  in the same order with the same array checksums for any ``workers``.

The generation parameters are stored in the dataset's ``info.extra["generation"]``; a
rerun into the same directory with different ones is refused rather than mixing two
datasets.
"""

from __future__ import annotations

import contextlib
import inspect
import json
import math
import multiprocessing
import numbers
import os
import time
from collections.abc import Iterator, Mapping, Sequence
from concurrent.futures import FIRST_COMPLETED, Future, ProcessPoolExecutor, wait
from dataclasses import dataclass
from os import PathLike
from pathlib import Path
from typing import Any

import numpy as np

from sensorimotor import __version__
from sensorimotor.data.records import (
    DatasetInfo,
    Interaction,
    ModalitySpec,
    ObjectInfo,
    PropertySpec,
    Quantity,
    Signal,
)
from sensorimotor.data.store import DatasetWriter, create_dataset, read_schema
from sensorimotor.errors import (
    InvalidOptionError,
    SensorimotorError,
    SimulationError,
    check_positive_integer,
    one_line,
)
from sensorimotor.processes import init_worker, stop_pool
from sensorimotor.progress import progress as progress_bar
from sensorimotor.seeding import SCHEME as SEEDING_SCHEME
from sensorimotor.seeding import derive_seed
from sensorimotor.sim.presets import SimPreset, get_preset
from sensorimotor.sim.scenes import CatalogueFn, ConfigFn, SceneBackend, SimulateFn, get_scene

#: Key of ``info.extra`` that holds the generation parameters.
GENERATION_KEY = "generation"
#: Parameters that must match for a rerun to resume an existing dataset. The engine's version
#: ("mujoco") must match too, and is checked first, with a message of its own: another MuJoCo
#: release moves the numbers, so one dataset must not mix two.
RESUME_KEYS = (
    "preset", "catalogue", "seed", "seeding", "n_objects", "n_trials", "behaviors", "config_overrides", "sensorimotor"
)
#: Commit after this many interactions: at most this many are lost to a hard crash, and a
#: commit (which rewrites the small manifests) stays rare next to the simulation.
COMMIT_EVERY = 10
#: Results computed ahead of the next one to write, per worker: enough to keep workers busy
#: behind a slow interaction, few enough to bound the memory of the reorder buffer.
AHEAD_PER_WORKER = 4

_JOINTS = tuple(f"joint{i}" for i in range(1, 8))
#: Stream layout of each modality the episode records: channels, units, description.
_STREAMS: dict[str, tuple[tuple[str, ...], tuple[str, ...], str]] = {
    "torque": (
        _JOINTS,
        ("N*m",) * 7,
        "joint torques of the 7 arm joints as applied by the actuators, with sensor noise and "
        "occasional spikes",
    ),
    "position": (_JOINTS, ("rad",) * 7, "angles of the 7 arm joints"),
    "ft.wrist": (
        ("force.x", "force.y", "force.z", "torque.x", "torque.y", "torque.z"),
        ("N", "N", "N", "N*m", "N*m", "N*m"),
        "wrist force/torque sensor between the arm and the gripper, in the sensor frame",
    ),
    "fingers": (
        ("finger_left", "finger_right"),
        ("m", "m"),
        "positions of the two gripper finger joints (opening of each finger)",
    ),
    "audio": (
        ("mic",),
        ("int16 PCM (full scale 32768)",),
        "sound at a microphone near the workspace, 16-bit, synthesised from the contact events "
        "(impacts, sliding, rattling contents), motor hum and room noise",
    ),
}
_PROPERTIES: dict[str, PropertySpec] = {
    "weight": PropertySpec("weight", "number", "g", "mass of the object with its contents"),
    "height": PropertySpec("height", "number", "mm", "height of the object"),
    "width": PropertySpec("width", "number", "mm", "outer diameter (cylinder, sphere) or width (box)"),
    "material": PropertySpec("material", "string", None, "material of the object's shell"),
    "contents": PropertySpec("contents", "string", None, "what is inside: none, water, beads, rice or screws"),
    "compliance": PropertySpec(
        "compliance", "number", "m/N", "1 / stiffness along the crush axis (0 for rigid objects)"
    ),
}


@dataclass(frozen=True)
class GenerationReport:
    """What one generation run did.

    Attributes
    ----------
    path : Path
        The dataset directory.
    preset : str
        The preset generated.
    interactions : int
        Interactions in the dataset now.
    generated : int
        Interactions simulated by this run.
    resumed : int
        Interactions already in the dataset from an earlier run, skipped.
    sim_seconds : float
        Simulated time of the interactions generated by this run, in seconds.
    wall_seconds : float
        Wall-clock time of this run, in seconds.
    workers : int
        Processes that simulated (1: this process).
    audio : bool
        Whether sound was synthesised.
    """

    path: Path
    preset: str
    interactions: int
    generated: int
    resumed: int
    sim_seconds: float
    wall_seconds: float
    workers: int
    audio: bool

    @property
    def realtime_factor(self) -> float:
        """Simulated seconds per wall-clock second (NaN when nothing was generated)."""
        if self.generated == 0 or self.wall_seconds <= 0:
            return math.nan
        return self.sim_seconds / self.wall_seconds

    @property
    def realtime_factor_per_worker(self) -> float:
        """Simulated seconds per wall-clock second and per worker process."""
        return self.realtime_factor / self.workers


@dataclass(frozen=True)
class _Task:
    obj: Any  # ObjectParams
    behavior: str
    trial: int
    seed: int
    scene: str = "arm"

    @property
    def id(self) -> str:
        return interaction_id(self.obj.name, self.behavior, self.trial)


def interaction_id(object_name: str, behavior: str, trial: int) -> str:
    """The id of a simulated interaction: ``"<object>/<behavior>/<trial>"``."""
    return f"{object_name}/{behavior}/{trial}"


def interaction_seed(seed: int, object_name: str, behavior: str, trial: int) -> int:
    """The seed of one interaction, derived from the run's seed and what is simulated.

    ``derive_seed(seed, "interaction", object_name, behavior, trial, bits=63)``
    (:mod:`sensorimotor.seeding`): stable across processes, platforms and Python versions,
    and independent of which other objects, behaviours or trials the run has.

    Returns
    -------
    int
        A seed in ``[0, 2**63)``.
    """
    return derive_seed(seed, "interaction", object_name, behavior, int(trial), bits=63)


def session_seed(seed: int, object_name: str, trial: int) -> int:
    """The seed shared by the behaviours of one session (a preset with ``sessions``).

    Like :func:`interaction_seed`, keyed by ``("session", object_name, trial)``.
    """
    return derive_seed(seed, "session", object_name, int(trial), bits=63)


def trial_seed(spec: SimPreset, seed: int, object_name: str, behavior: str, trial: int) -> int:
    """The seed one interaction of preset ``spec`` is simulated with (a session's, where it has sessions)."""
    if spec.sessions:
        return session_seed(seed, object_name, trial)
    return interaction_seed(seed, object_name, behavior, trial)


# -- the physics, resolved lazily ------------------------------------------------------
def engine_version() -> str | None:
    """The version of the MuJoCo that simulates (``None`` without MuJoCo)."""
    try:
        import mujoco
    except ImportError:
        return None
    return str(mujoco.__version__)


def _stored_engine(generation: Mapping[str, Any], extra: Mapping[str, Any]) -> str | None:
    if generation.get("mujoco"):
        return str(generation["mujoco"])
    # Datasets made before the version was a generation parameter: "MuJoCo 4.0.1".
    simulator = str(extra.get("simulator") or "")
    if not simulator.startswith("MuJoCo "):
        return None
    return simulator.removeprefix("MuJoCo ").strip() or None


def load_backend(scene: str) -> SceneBackend:
    """The physics of the registered scene ``scene`` (:meth:`sensorimotor.sim.scenes.Scene.load`).

    The scene's modules are imported here, not with this module, so that presets, seeds and
    the resume logic work (and are testable) without MuJoCo, and importing this stays cheap.

    Raises
    ------
    InvalidOptionError
        If no scene is registered as ``scene`` (the message lists those that are).
    SensorimotorError
        If the physics cannot be imported (MuJoCo missing).
    """
    spec = get_scene(scene)
    try:
        return spec.load()
    except ImportError as exc:
        raise _physics_missing(exc) from exc


def _physics_missing(exc: ImportError) -> SensorimotorError:
    need = "" if (exc.name or "").startswith("sensorimotor") else "; it needs MuJoCo (pip install mujoco)"
    return SensorimotorError(f"the physics simulation is not available ({exc}){need}")


def _build_config(make_config: ConfigFn, preset: SimPreset, overrides: Mapping[str, Any]) -> Any:
    fields: dict[str, Any] = {"modalities": preset.modalities, "audio": preset.audio, **preset.config}
    # JSON (the stored parameters, --set) has lists where the config wants tuples.
    fields.update({k: tuple(v) if isinstance(v, list) else v for k, v in overrides.items()})
    try:
        params = inspect.signature(make_config).parameters
    except (TypeError, ValueError):
        params = None
    if params is not None and not any(p.kind is inspect.Parameter.VAR_KEYWORD for p in params.values()):
        for key in overrides:
            if key not in params:
                raise InvalidOptionError("config", key, tuple(params))
    try:
        return make_config(**fields)
    except (TypeError, ValueError) as exc:
        raise SensorimotorError(f"config_overrides {dict(overrides)!r}: {exc}") from None


def _config_value(config: Any, name: str, default: Any) -> Any:
    if isinstance(config, Mapping):
        return config.get(name, default)
    return getattr(config, name, default)


def modality_specs(config: Any) -> dict[str, ModalitySpec]:
    """The streams a scene configured by ``config`` declares: each modality's rate, channels and units.

    What a dataset of that configuration describes its streams by; every interaction the
    scene simulates records exactly these (``tests/sim/test_suite.py`` checks it).
    """
    own = getattr(config, "modality_specs", None)
    if callable(own):
        # A scene that describes its own streams (the hand-held scene).
        return dict(own())
    control_rate = float(_config_value(config, "control_rate", 500.0))
    audio_rate = float(_config_value(config, "audio_rate", 44100))
    audio = bool(_config_value(config, "audio", True))
    out: dict[str, ModalitySpec] = {}
    for m in _config_value(config, "modalities", ()):
        if m not in _STREAMS or (m == "audio" and not audio):
            continue
        channels, units, description = _STREAMS[m]
        rate = audio_rate if m == "audio" else control_rate
        out[m] = ModalitySpec(m, rate, channels, units, description=description)
    return out


def _property_specs(info: ObjectInfo) -> dict[str, PropertySpec]:
    """Described specs for the known properties the objects carry with the expected unit."""
    out: dict[str, PropertySpec] = {}
    for name, value in info.properties.items():
        spec = _PROPERTIES.get(name)
        if spec is None:
            continue
        number_ok = spec.type == "number" and isinstance(value, Quantity) and value.unit == spec.unit
        if number_ok or (spec.type == "string" and isinstance(value, str)):
            out[name] = spec
    return out


# -- running the interactions ----------------------------------------------------------
def _pack(it: Interaction) -> dict[str, Any]:
    # An Interaction holds read-only mapping proxies, which do not pickle: workers send
    # plain containers back and the parent rebuilds the record.
    return {
        "id": it.id,
        "object": it.object,
        "behavior": it.behavior,
        "trial": it.trial,
        "signals": {m: (np.asarray(s.samples), s.rate, s.channels, s.units) for m, s in it.signals.items()},
        "features": {m: np.asarray(v) for m, v in it.features.items()},
        "start": it.start,
        "end": it.end,
        "metadata": dict(it.metadata),
    }


def _unpack(p: Mapping[str, Any]) -> Interaction:
    return Interaction(
        id=p["id"],
        object=p["object"],
        behavior=p["behavior"],
        trial=p["trial"],
        signals={m: Signal(*args) for m, args in p["signals"].items()},
        features=p["features"],
        start=p["start"],
        end=p["end"],
        metadata=p["metadata"],
    )


def _simulate_task(simulate: SimulateFn, task: _Task, config: Any) -> Interaction:
    from threadpoolctl import threadpool_limits

    try:
        # Single-threaded BLAS/FFT everywhere: a multi-threaded reduction sums in another
        # order, and the dataset must not depend on how many processes made it.
        with threadpool_limits(1):
            it = simulate(task.obj, task.behavior, task.trial, seed=task.seed, config=config)
    except SensorimotorError as exc:
        exc.add_note(f"while simulating interaction {task.id!r} of scene {task.scene!r} (seed {task.seed})")
        raise
    except Exception as exc:
        # The engine's (or our physics code's) own error, as one line of ours that says where;
        # the original stays chained for --debug.
        raise SimulationError(
            f"simulating interaction {task.id!r} of scene {task.scene!r} (seed {task.seed}) failed: {one_line(exc)}"
        ) from exc
    if it.id != task.id:
        raise RuntimeError(f"the simulation returned interaction {it.id!r} for {task.id!r}")
    return it


def _run_task(simulate: SimulateFn, task: _Task, config: Any) -> dict[str, Any]:
    """Worker entry point: one (object, behaviour, trial)."""
    return _pack(_simulate_task(simulate, task, config))


def _init_worker(parent_pid: int) -> None:
    # The worker ends with the generating process (even after its kill -9) and leaves Ctrl-C
    # to it (processes.init_worker).
    init_worker(parent_pid)
    # One simulation per core: nested BLAS/FFT threads would only oversubscribe it.
    with contextlib.suppress(ImportError):
        from threadpoolctl import threadpool_limits

        threadpool_limits(1)


def _results_in_order(
    tasks: Sequence[_Task], simulate: SimulateFn, config: Any, workers: int
) -> Iterator[Interaction]:
    """The interactions of ``tasks``, in the tasks' order, however many processes run them."""
    if workers <= 1 or len(tasks) <= 1:
        for task in tasks:
            yield _simulate_task(simulate, task, config)
        return
    ctx = multiprocessing.get_context("spawn")
    pool = ProcessPoolExecutor(max_workers=workers, mp_context=ctx, initializer=_init_worker, initargs=(os.getpid(),))
    running: dict[Future[dict[str, Any]], int] = {}
    ready: dict[int, Interaction] = {}
    submitted = next_out = 0
    try:
        while next_out < len(tasks):
            while submitted < len(tasks) and submitted - next_out < AHEAD_PER_WORKER * workers:
                running[pool.submit(_run_task, simulate, tasks[submitted], config)] = submitted
                submitted += 1
            done, _ = wait(running, return_when=FIRST_COMPLETED)
            for future in done:
                ready[running.pop(future)] = _unpack(future.result())
            # Out-of-order results wait here until everything before them is written.
            while next_out in ready:
                yield ready.pop(next_out)
                next_out += 1
    except BaseException:
        # A failed simulation, Ctrl-C, SIGTERM or a writer that stopped: end the workers now
        # instead of waiting for the interactions they are simulating, which nobody will write.
        stop_pool(pool)
        raise
    pool.shutdown(wait=True)


def _sim_seconds(it: Interaction) -> float:
    value = it.metadata.get("sim_seconds")
    if isinstance(value, int | float) and math.isfinite(value):
        return float(value)
    return max((s.duration for s in it.signals.values()), default=0.0)


# -- the dataset -----------------------------------------------------------------------
def _check_seed(seed: object) -> None:
    """Raise a one-line :class:`SensorimotorError` unless ``seed`` is an integer >= 0 (not a bool)."""
    from sklearn.utils import check_scalar  # here: importing the generator stays cheap

    try:
        if isinstance(seed, bool):  # True is an Integral
            raise TypeError("seed")
        check_scalar(seed, "seed", numbers.Integral, min_val=0)
    except (TypeError, ValueError):
        raise SensorimotorError(f"seed={seed!r}: expected an integer >= 0") from None


def _json_normalised(overrides: Mapping[str, Any] | None) -> dict[str, Any]:
    try:
        return json.loads(json.dumps(dict(overrides or {}), sort_keys=True, allow_nan=False))
    except (TypeError, ValueError) as exc:
        raise SensorimotorError(f"config_overrides must be JSON values ({exc})") from None


def _check_resumable(root: Path, params: Mapping[str, Any]) -> None:
    """Refuse to add to a dataset at ``root`` that another generation started."""
    extra = read_schema(root)["info"].get("extra") or {}
    stored = extra.get(GENERATION_KEY)
    if not isinstance(stored, dict):
        raise SensorimotorError(
            f"{root}: is a dataset not written by `sensorimotor simulate`; choose another output directory"
        )
    engine = _stored_engine(stored, extra)
    if engine != params["mujoco"]:
        made = f"MuJoCo {engine}" if engine else "an unrecorded MuJoCo version"
        raise SensorimotorError(
            f"{root}: was simulated with {made} and this is MuJoCo {params['mujoco']}; another engine "
            "version moves the numbers, so it cannot be resumed or extended: write to another output "
            + (f"directory, or install mujoco=={engine} to resume it" if engine else "directory")
        )
    diffs = [
        f"{k}={stored.get(k)!r} (this run: {params[k]!r})" for k in RESUME_KEYS if stored.get(k) != params[k]
    ]
    if diffs:
        raise SensorimotorError(
            f"{root}: holds a different generation, so it cannot be resumed: "
            + "; ".join(diffs)
            + ". Rerun with the same options to resume it, or write to another output directory"
        )


def _is_empty_dir(path: Path) -> bool:
    return path.is_dir() and not any(path.iterdir())


def check_generation(
    preset: str,
    *,
    n_objects: int | None = None,
    n_trials: int | None = None,
    workers: int = 1,
    seed: int = 0,
    commit_every: int = 10,
    config_overrides: Mapping[str, Any] | None = None,
) -> None:
    """Check :func:`run_generation`'s options without simulating: a one-line error for the first bad one.

    ``config_overrides`` are checked against the preset's scene configuration (every key one of
    its fields, the values ones it accepts), which loads the scene's backend.

    Raises
    ------
    SensorimotorError
        A bad count or seed (named as the argument, ``n_objects=0``); an
        :class:`~sensorimotor.errors.InvalidOptionError` named ``config`` for an unknown
        override key.
    """
    spec = get_preset(preset)
    for name, value in (("n_objects", n_objects), ("n_trials", n_trials)):
        if value is not None:  # None: the preset's size
            check_positive_integer(name, value)
    check_positive_integer("workers", workers, "worker processes")
    check_positive_integer("commit_every", commit_every)
    _check_seed(seed)
    if config_overrides:
        _build_config(load_backend(spec.scene).config_type, spec, _json_normalised(config_overrides))


def config_keys(preset: str) -> tuple[str, ...]:
    """The keys ``simulate --set`` takes for ``preset``: its scene configuration's fields."""
    make_config = load_backend(get_preset(preset).scene).config_type
    try:
        return tuple(inspect.signature(make_config).parameters)
    except (TypeError, ValueError):
        return ()


def run_generation(
    preset: str,
    out: str | PathLike[str],
    *,
    n_objects: int | None = None,
    n_trials: int | None = None,
    workers: int = 1,
    seed: int = 0,
    progress: bool = True,
    config_overrides: Mapping[str, Any] | None = None,
    commit_every: int = COMMIT_EVERY,
    simulate: SimulateFn | None = None,
    catalogue: CatalogueFn | None = None,
    make_config: ConfigFn | None = None,
) -> GenerationReport:
    """Generate (or resume generating) a preset's dataset and report what was done.

    Parameters are those of :func:`generate_dataset`, plus:

    commit_every : int
        Commit the dataset after this many new interactions (what a hard crash can lose).
    simulate, catalogue, make_config : callable or None
        The physics; by default those of the preset's scene (its
        :class:`~sensorimotor.sim.scenes.SceneBackend`: ``simulate``, ``make_catalogue`` and
        ``config_type``). Tests pass fast stand-ins; with ``workers > 1``, ``simulate`` must
        be picklable (a module-level function).

    Returns
    -------
    GenerationReport
    """
    spec = get_preset(preset)
    check_generation(preset, n_objects=n_objects, n_trials=n_trials, workers=workers, seed=seed,
                     commit_every=commit_every)  # fmt: skip
    seed = int(seed)
    n_objects = int(n_objects or spec.n_objects)
    n_trials = int(n_trials or spec.n_trials)
    overrides = _json_normalised(config_overrides)
    if simulate is None or catalogue is None or make_config is None:
        backend = load_backend(spec.scene)
        simulate = simulate or backend.simulate
        catalogue = catalogue or backend.make_catalogue
        make_config = make_config or backend.config_type
    config = _build_config(make_config, spec, overrides)

    objects = list(catalogue(spec.catalogue, n_objects, seed=seed))
    infos = [o.to_object_info() for o in objects]
    names = [o.name for o in objects]
    if len(objects) != n_objects or len(set(names)) != len(names):
        raise RuntimeError(f"the catalogue returned {len(objects)} objects ({len(set(names))} distinct names)")

    params: dict[str, Any] = {
        "mujoco": engine_version(),
        "preset": spec.name,
        "catalogue": spec.catalogue,
        "seed": seed,
        "seeding": SEEDING_SCHEME,
        "n_objects": n_objects,
        "n_trials": n_trials,
        "behaviors": list(spec.behaviors),
        "config_overrides": overrides,
        "sensorimotor": __version__,
    }
    extra: dict[str, Any] = {GENERATION_KEY: params, "simulator": f"MuJoCo {params['mujoco']}"}
    info = DatasetInfo(
        name=spec.name,
        description=spec.description,
        provenance=f"simulated by sensorimotor {__version__} with MuJoCo {params['mujoco']}, seed {seed}",
        license="MIT",
        extra=extra,
    )

    root = Path(out)
    if not root.exists() or _is_empty_dir(root):
        create_dataset(
            root,
            info=info,
            modalities=modality_specs(config),
            properties=_property_specs(infos[0]) if infos else {},
            behaviors=spec.behaviors,
            overwrite=root.exists(),
        )
    else:
        _check_resumable(root, params)

    tasks = [
        _Task(o, b, t, trial_seed(spec, seed, o.name, b, t), spec.scene)
        for o in objects
        for b in spec.behaviors
        for t in range(1, n_trials + 1)
    ]
    start = time.perf_counter()
    used_workers = 1
    generated = 0
    sim_seconds = 0.0
    writer = DatasetWriter(root, commit_every=commit_every)
    try:
        stored = writer.objects
        for o in infos:
            if o.name in stored and stored[o.name] != o:
                raise SensorimotorError(
                    f"{root}: object {o.name!r} differs from the stored one (the catalogue changed since "
                    "this dataset was started); write to another output directory"
                )
        writer.add_objects([o for o in infos if o.name not in stored])
        done = writer.ids
        pending = [t for t in tasks if t.id not in done]
        used_workers = max(1, min(workers, len(pending)))
        results = _results_in_order(pending, simulate, config, used_workers)
        desc = f"simulating {spec.name}"
        for it in progress_bar(results, total=len(pending), desc=desc, enabled=progress):
            writer.add(it)
            generated += 1
            sim_seconds += _sim_seconds(it)
    except BaseException:
        # Keep every interaction that finished: a rerun resumes after them.
        with contextlib.suppress(Exception):
            writer.commit()
        writer.close(commit=False)
        raise
    writer.close()
    return GenerationReport(
        path=root,
        preset=spec.name,
        interactions=len(tasks) - len(pending) + generated,
        generated=generated,
        resumed=len(tasks) - len(pending),
        sim_seconds=sim_seconds,
        wall_seconds=time.perf_counter() - start,
        workers=used_workers,
        audio="audio" in modality_specs(config),
    )


class LiveSimulator:
    """The simulated robot, live: performs one behaviour on one object of a preset when asked.

    The objects are those ``simulate PRESET --seed SEED --objects N_OBJECTS`` makes (the
    catalogue depends on the seed and on their number), and an interaction of trial ``t`` is
    the one that run would store as trial ``t``; a trial past the stored ones is one that no
    dataset of that run holds (its seed is derived from its number, never used in training).

    Parameters
    ----------
    preset : str
        A key of :data:`sensorimotor.sim.presets.PRESETS`.
    seed : int
        The run's seed: of the interactions and, unless ``catalogue_seed`` is given, of the
        catalogue.
    catalogue_seed : int or None
        The seed of the run whose objects to use, when the interactions take another.
    n_objects : int or None
        The catalogue's size (the preset's when None).
    config_overrides : mapping, optional
        As :func:`generate_dataset`'s.
    """

    def __init__(
        self,
        preset: str,
        *,
        seed: int = 0,
        catalogue_seed: int | None = None,
        n_objects: int | None = None,
        config_overrides: Mapping[str, Any] | None = None,
    ) -> None:
        self.spec = get_preset(preset)
        _check_seed(seed)
        if catalogue_seed is not None:
            _check_seed(catalogue_seed)
        if n_objects is not None:
            check_positive_integer("n_objects", n_objects)
        self.seed = int(seed)
        self.catalogue_seed = self.seed if catalogue_seed is None else int(catalogue_seed)
        backend = load_backend(self.spec.scene)
        self._simulate = backend.simulate
        self._config = _build_config(backend.config_type, self.spec, _json_normalised(config_overrides))
        n = int(n_objects or self.spec.n_objects)
        objects = backend.make_catalogue(self.spec.catalogue, n, seed=self.catalogue_seed)
        self._objects = {o.name: o for o in objects}

    @property
    def config(self) -> Any:
        """The scene's configuration the interactions are simulated with."""
        return self._config

    @property
    def objects(self) -> list[str]:
        """The names of the catalogue's objects."""
        return list(self._objects)

    @property
    def behaviors(self) -> tuple[str, ...]:
        return tuple(self.spec.behaviors)

    def _object(self, name: str) -> Any:
        if name not in self._objects:
            raise InvalidOptionError("object", name, tuple(self._objects))
        return self._objects[name]

    def perform(self, object_name: str, behavior: str, trial: int) -> Interaction:
        """Simulate ``behavior`` on the object as trial ``trial`` (single-threaded, deterministic)."""
        if behavior not in self.spec.behaviors:
            raise InvalidOptionError("behavior", behavior, tuple(self.spec.behaviors))
        check_positive_integer("trial", trial)
        obj = self._object(object_name)
        seed = trial_seed(self.spec, self.seed, obj.name, behavior, trial)
        return _simulate_task(self._simulate, _Task(obj, behavior, int(trial), seed, self.spec.scene), self._config)


def generate_dataset(
    preset: str,
    out: str | PathLike[str],
    *,
    n_objects: int | None = None,
    n_trials: int | None = None,
    workers: int = 1,
    seed: int = 0,
    progress: bool = True,
    config_overrides: Mapping[str, Any] | None = None,
) -> Path:
    """Simulate a preset's interactions into a dataset at ``out``; resume an interrupted run.

    Parameters
    ----------
    preset : str
        A key of :data:`sensorimotor.sim.presets.PRESETS`.
    out : path-like
        The dataset directory. If it holds an unfinished (or finished) run with the same
        parameters, the interactions already there are kept and only the missing ones
        are simulated.
    n_objects, n_trials : int or None
        Size of the catalogue and trials per (object, behaviour); the preset's defaults
        when None.
    workers : int
        Worker processes (spawned); 1 simulates in this process. The dataset is the same
        for any value. Spawned workers import the main module, so a script that asks for
        more than one must call this under ``if __name__ == "__main__":``.
    seed : int
        Seed of the catalogue and, with (object, behaviour, trial), of each interaction.
    progress : bool
        Show a progress bar on stderr (when it is a terminal).
    config_overrides : mapping or None
        Fields of the scene's config to change (JSON values): of
        :class:`sensorimotor.sim.scenes.arm.episode.SimConfig` for the arm scene.

    Returns
    -------
    Path
        ``out``.

    Raises
    ------
    InvalidOptionError
        For an unknown preset or configuration field.
    SensorimotorError
        If ``out`` holds another dataset or a generation with other parameters.
    """
    return run_generation(
        preset,
        out,
        n_objects=n_objects,
        n_trials=n_trials,
        workers=workers,
        seed=seed,
        progress=progress,
        config_overrides=config_overrides,
    ).path
