"""``sensorimotor benchmark``: the ``benchmark`` experiment on several datasets, and their comparison.

Each dataset is one ordinary run of the ``benchmark`` experiment (:func:`run_experiment`)
into ``OUT/<dataset>/``, so every (method, fold) of it is a unit of the runner: checkpointed,
resumed after a kill, on the serial, process or Dask backend. Then the runs' per-fold metrics
are aggregated - nothing is fitted - into ``OUT/results.json``
(:class:`~sensorimotor.evaluation.leaderboard.BenchmarkResult`) and ``OUT/leaderboard.csv``.

The default suite (:func:`default_suite`), when no dataset is given:

- the real datasets of the shared data folder (``$SENSORIMOTOR_SHARED_DATA``, else
  ``../shared/data`` beside the repository), each imported once into the cache with its
  importer (the folders :data:`~sensorimotor.data.fetch.DATASETS` names); an absent one is
  listed with the reason;
- the simulated presets at a small size (:data:`SIMULATED_SIZES`), generated once into the
  cache (as ``sensorimotor demo`` caches its data) and resumed if cut short. The ``demo``
  preset is left out: it is the sinapov2011 scene and behaviours at another size.
"""

from __future__ import annotations

import datetime as _dt
import os
import re
import time
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import TYPE_CHECKING, Any, cast

from sensorimotor import __version__
from sensorimotor.data.fs import atomic_write_text
from sensorimotor.errors import DataRequirementError, SensorimotorError
from sensorimotor.evaluation.leaderboard import BenchmarkResult, DatasetEntry, build_benchmark_result, leaderboard_csv
from sensorimotor.experiments.runner import RESULTS_FILE, prepare_out_dir, run_experiment

if TYPE_CHECKING:
    from sensorimotor.experiments.metrics.benchmark import BenchmarkMetrics, MethodMetrics

#: Bump when the suite's data change (sizes, presets), so an old cache is not reused.
SUITE_VERSION = 1
#: Environment variable naming the shared data folder (as the tests use it).
SHARED_DATA_ENV = "SENSORIMOTOR_SHARED_DATA"
#: Simulated presets of the default suite, as (objects, trials): small, so that the whole suite
#: runs in minutes; ``demo`` is left out (the sinapov2011 scene at another size).
SIMULATED_SIZES: Mapping[str, tuple[int, int]] = {
    "sinapov2011": (10, 5),
    "ordering32": (10, 5),
    "handheld11": (11, 5),
    "shape-sorter": (9, 5),
}
#: Options set for one dataset of the default suite, and why. The iCub grasps are 4 to 22
#: samples long: the torque filters' 10-sample windows would flatten them (as README's
#: sinapov2011 run on them sets).
SUITE_OVERRIDES: Mapping[str, Mapping[str, Any]] = {"icub-grasp": {"spike_width": 1, "smooth_width": 1}}
LEADERBOARD_FILE = "leaderboard.csv"

#: Prints a progress line (to stderr, or nowhere).
Say = Callable[[str], None]


@dataclass(frozen=True)
class SuiteDataset:
    """A dataset of a benchmark: its name, where it came from, its store path (or why there is none)."""

    name: str
    source: str
    path: Path | None
    reason: str = ""
    overrides: Mapping[str, Any] = field(default_factory=dict)


def shared_data_dir() -> Path | None:
    """The shared data folder: ``$SENSORIMOTOR_SHARED_DATA``, else ``../shared/data`` beside the repository or cwd."""
    env = os.environ.get(SHARED_DATA_ENV)
    if env:
        return Path(env) if Path(env).is_dir() else None
    repo = Path(__file__).resolve().parents[3]  # src/sensorimotor/experiments/ -> the checkout
    for base in (repo, Path.cwd()):
        path = base.parent / "shared" / "data"
        if path.is_dir():
            return path
    return None


def default_cache() -> Path:
    """Where the suite's data are kept: ``$SENSORIMOTOR_CACHE`` or the user cache directory."""
    from platformdirs import user_cache_dir

    return Path(os.environ.get("SENSORIMOTOR_CACHE") or user_cache_dir("sensorimotor"))


def _shared_datasets(cache: Path, say: Say) -> list[SuiteDataset]:
    """Each fetchable dataset found in the shared folder, imported once into ``cache``."""
    from sensorimotor.data.fetch import DATASETS
    from sensorimotor.data.importers import import_dataset

    shared = shared_data_dir()
    out = []
    for name, entry in sorted(DATASETS.items()):
        if shared is None:
            where = f"${SHARED_DATA_ENV}" if os.environ.get(SHARED_DATA_ENV) else "../shared/data"
            out.append(SuiteDataset(name, f"shared data folder/{entry.folder}", None, f"{where} not found"))
            continue
        src = shared / entry.folder
        source = f"{entry.format} import of {src}"
        if not src.is_dir():
            out.append(SuiteDataset(name, source, None, f"{src} not found"))
            continue
        dest = cache / "imports" / name
        if not (dest / "schema.json").is_file():
            say(f"  importing {name} from {src}")
            try:
                import_dataset(entry.format, src, dest, overwrite=dest.exists())
            except SensorimotorError as exc:
                out.append(SuiteDataset(name, source, None, f"import failed: {exc}"))
                continue
        out.append(SuiteDataset(name, source, dest, overrides=SUITE_OVERRIDES.get(name, {})))
    return out


def _simulated_datasets(cache: Path, *, seed: int, workers: int, progress: bool, say: Say) -> list[SuiteDataset]:
    """The simulated presets of :data:`SIMULATED_SIZES`, generated once into ``cache``."""
    from sensorimotor.data.records import FORMAT_VERSION
    from sensorimotor.sim import generate

    engine = generate.engine_version()
    out = []
    for preset, (n_objects, n_trials) in SIMULATED_SIZES.items():
        name = f"sim-{preset}"
        source = f"simulated preset {preset}: {n_objects} objects x {n_trials} trials, seed {seed}"
        if engine is None:
            out.append(SuiteDataset(name, source, None, "MuJoCo is not installed"))
            continue
        # The store format in the key: a cache of an older format is read but cannot be resumed in.
        dest = cache / f"sim-mujoco{engine}-store{FORMAT_VERSION}-seed{seed}" / f"{preset}-{n_objects}x{n_trials}"
        report = generate.run_generation(
            preset, dest, n_objects=n_objects, n_trials=n_trials, workers=workers, seed=seed, progress=progress
        )
        if report.generated:
            say(f"  simulated {name}: {report.generated} interactions in {report.wall_seconds:.0f} s")
        out.append(SuiteDataset(name, source, dest))
    return out


def default_suite(
    cache: str | os.PathLike[str] | None = None,
    *,
    seed: int = 0,
    workers: int = 2,
    progress: bool = True,
    say: Say = lambda _: None,
) -> list[SuiteDataset]:
    """The default datasets: the shared data's imports and the simulated presets (see the module docstring).

    Parameters
    ----------
    cache : path-like or None
        Where imports and simulations are kept (:func:`default_cache` when None).
    seed : int
        Seed of the simulations.
    workers : int
        Worker processes of the simulations.
    """
    root = Path(cache) if cache is not None else default_cache()
    root = root / f"benchmark-v{SUITE_VERSION}-{__version__}"
    return _shared_datasets(root, say) + _simulated_datasets(
        root, seed=seed, workers=workers, progress=progress, say=say
    )


def _slug(text: str) -> str:
    return re.sub(r"[^A-Za-z0-9_.-]+", "_", text).strip("._") or "dataset"


def given_datasets(paths: Sequence[str | os.PathLike[str]]) -> list[SuiteDataset]:
    """Stored datasets named on the command line, each under its own name (made unique)."""
    from sensorimotor.data.store import open_dataset

    out: list[SuiteDataset] = []
    taken: set[str] = set()
    for p in paths:
        path = Path(p)
        base = _slug(open_dataset(path).info.name)
        name, n = base, 2
        while name in taken:
            name, n = f"{base}-{n}", n + 1
        taken.add(name)
        out.append(SuiteDataset(name, str(path), path))
    return out


def run_benchmark(
    datasets: Sequence[SuiteDataset],
    out: str | os.PathLike[str],
    *,
    methods: Sequence[str] | None = None,
    target: str = "object",
    quick: bool = False,
    seed: int = 0,
    scheduler: str | None = None,
    workers: int | None = None,
    overrides: Mapping[str, Any] | None = None,
    fresh: bool = False,
    show_progress: bool = True,
    say: Say = lambda _: None,
    data_seconds: float = 0.0,
    dask_wait_for_workers: float | None = None,
) -> BenchmarkResult:
    """Run the ``benchmark`` experiment on every dataset into ``out/<name>/``; compare the methods.

    Writes ``out/results.json`` and ``out/leaderboard.csv``. A dataset without a path, or whose
    data the experiment cannot use (:class:`~sensorimotor.errors.DataRequirementError`), is
    listed as not run, with the reason.

    Parameters
    ----------
    datasets : sequence of SuiteDataset
    out : path-like
    methods : sequence of str or None
        Methods of :data:`~sensorimotor.tasks.benchmark.METHODS` (None: every one).
    target, quick, seed, scheduler, workers, fresh, show_progress, dask_wait_for_workers
        As for :func:`~sensorimotor.experiments.runner.run_experiment`.
    overrides : mapping
        Options of the ``benchmark`` experiment for every dataset (a dataset's own come on top).
    data_seconds : float
        Time spent preparing the datasets, for the record.
    """
    from sensorimotor.experiments.base import get_experiment
    from sensorimotor.tasks.benchmark import METHODS

    started = _dt.datetime.now(_dt.UTC)
    t0 = time.perf_counter()
    out_dir = prepare_out_dir(out, kind="benchmark")
    names = list(methods) if methods else list(METHODS)
    common = dict(overrides or {}) | {"target": target, "methods": names}
    # Every option checked once, before the first dataset (a bad --set is one line at once).
    get_experiment("benchmark").make_config(common, quick=quick, seed=seed)
    entries: list[DatasetEntry] = []
    metrics: dict[str, dict[str, MethodMetrics]] = {}
    for i, ds in enumerate(datasets, 1):
        if ds.path is None:
            say(f"[{i}/{len(datasets)}] {ds.name}: not run ({ds.reason})")
            entries.append(DatasetEntry(ds.name, ds.source, "not run", ds.reason, overrides=dict(ds.overrides)))
            continue
        say(f"[{i}/{len(datasets)}] {ds.name}")
        try:
            result = run_experiment(
                "benchmark",
                ds.path,
                out_dir / ds.name,
                quick=quick,
                seed=seed,
                scheduler=scheduler,
                workers=workers,
                overrides=common | dict(ds.overrides),
                fresh=fresh,
                show_progress=show_progress,
                dask_wait_for_workers=dask_wait_for_workers,
            )
        except DataRequirementError as exc:
            say(f"      not run: {exc}")
            entries.append(
                DatasetEntry(ds.name, ds.source, "not run", str(exc), str(ds.path), overrides=dict(ds.overrides))
            )
            continue
        # The runner checked them against the benchmark's contract before it wrote them.
        m = cast("BenchmarkMetrics", result.metrics)
        metrics[ds.name] = m["methods"]
        entries.append(
            DatasetEntry(
                ds.name,
                ds.source,
                "ran",
                "",
                str(ds.path),
                result.data["fingerprint"],
                int(m["n_classes"]),
                int(m["n_folds"]),
                dict(ds.overrides),
            )
        )
        say(
            f"      {result.timing.units} units ({result.timing.units_resumed} resumed) in "
            f"{result.timing.wall_seconds:.0f} s"
        )
    finished = _dt.datetime.now(_dt.UTC)
    bench = build_benchmark_result(
        version=__version__,
        config={"target": target, "methods": names, "quick": quick, "seed": seed, "overrides": dict(overrides or {})},
        datasets=entries,
        methods=[(n, METHODS[n].summary) for n in names],
        metrics=metrics,
        timing={
            "started": started.isoformat(timespec="seconds"),
            "finished": finished.isoformat(timespec="seconds"),
            "wall_seconds": round(time.perf_counter() - t0 + data_seconds, 3),
            "data_seconds": round(data_seconds, 3),
        },
    )
    bench.save(out_dir / RESULTS_FILE)
    atomic_write_text(out_dir / LEADERBOARD_FILE, leaderboard_csv(bench))
    return bench


__all__ = [
    "LEADERBOARD_FILE",
    "SIMULATED_SIZES",
    "SUITE_OVERRIDES",
    "SuiteDataset",
    "default_cache",
    "default_suite",
    "given_datasets",
    "run_benchmark",
    "shared_data_dir",
]
