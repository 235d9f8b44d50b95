"""Runs an experiment's units on a backend, checkpoints them, and writes the results.

Backends:

- ``serial``: in this process.
- local worker processes (the default): ``concurrent.futures`` with ``spawn``.
- ``local:N``: a Dask ``LocalCluster`` with N single-threaded worker processes.
- ``tcp://HOST:PORT`` (or any Dask address): an existing Dask distributed cluster; the
  dataset path must be readable by its workers.

Every unit runs with BLAS limited to one thread, so its numbers are bit-identical
whichever backend or worker count runs it. Finished units are checkpointed under
``OUT/checkpoints/`` as they arrive (temporary file, then rename); a run started again
with the same configuration and data skips them, so an interrupted run finishes with the
same results as an uninterrupted one.
"""

from __future__ import annotations

import datetime as _dt
import hashlib
import json
import os
import time
from collections.abc import Iterator, Mapping
from concurrent.futures import ProcessPoolExecutor, as_completed
from dataclasses import dataclass
from multiprocessing import get_context
from pathlib import Path
from typing import Any

import numpy as np
import pyarrow as pa
import pyarrow.parquet as pq

from sensorimotor import __version__
from sensorimotor.data.dataset import Dataset
from sensorimotor.data.store import open_dataset, read_schema
from sensorimotor.errors import SensorimotorError
from sensorimotor.evaluation.results import ExperimentResult, Timing
from sensorimotor.experiments.base import Experiment, Unit, UnitOutput, get_experiment, merge_config, unit_seed
from sensorimotor.optional import missing_extra
from sensorimotor.progress import progress as progress_bar

RESULTS_FILE = "results.json"
PREDICTIONS_FILE = "predictions.parquet"
RUN_FILE = "run.json"
CHECKPOINT_DIR = "checkpoints"
_VALUES_KEY = "__values__"


@dataclass(frozen=True)
class Backend:
    """Where units run: ``kind`` is serial, processes or dask."""

    kind: str
    workers: int
    address: str | None = None

    @classmethod
    def parse(cls, scheduler: str | None, workers: int | None) -> Backend:
        if scheduler in (None, "", "processes"):
            n = workers or min(os.cpu_count() or 1, 2)
            return cls("serial", 1) if n <= 1 else cls("processes", n)
        if scheduler == "serial":
            return cls("serial", 1)
        if scheduler.startswith("local:"):
            try:
                n = int(scheduler.removeprefix("local:"))
            except ValueError:
                n = 0
            if n < 1:
                raise SensorimotorError(f"--scheduler {scheduler!r}: expected local:N with N >= 1 workers")
            return cls("dask", n, None)
        if "://" in scheduler:
            return cls("dask", workers or 0, scheduler)
        raise SensorimotorError(
            f"--scheduler {scheduler!r}: expected 'serial', 'processes', 'local:N' or a Dask address like tcp://HOST:PORT"
        )

    def describe(self) -> str:
        if self.kind == "dask":
            return f"dask {self.address}" if self.address else f"dask LocalCluster({self.workers} workers)"
        return self.kind


def data_fingerprint(path: str | os.PathLike[str]) -> str:
    """SHA-256 over a stored dataset's manifest sums: changes whenever any array or record does."""
    schema = read_schema(path)
    files = schema["files"]
    h = hashlib.sha256()
    for key in ("objects_sha256", "interactions_sha256"):
        h.update(files[key].encode())
    h.update(json.dumps(schema["modalities"], sort_keys=True).encode())
    return h.hexdigest()


# -- unit execution (also in worker processes) --------------------------------------
_OPEN: dict[str, Dataset] = {}


def _dataset(path: str) -> Dataset:
    ds = _OPEN.get(path)
    if ds is None:
        ds = _OPEN[path] = open_dataset(path)
    return ds


def execute_unit(
    experiment: str, data_path: str, config: Mapping[str, Any], unit: Unit, seed: int
) -> tuple[str, UnitOutput]:
    """Run one unit with single-threaded BLAS (the task every backend executes)."""
    from threadpoolctl import threadpool_limits

    with threadpool_limits(1):
        out = get_experiment(experiment).run_unit(_dataset(data_path), config, unit, unit_seed(seed, unit.key))
    return unit.key, UnitOutput(dict(out.values), {k: np.asarray(v) for k, v in out.arrays.items()})


# -- checkpoints ----------------------------------------------------------------------
def _checkpoint_path(out: Path, key: str) -> Path:
    return out / CHECKPOINT_DIR / f"{key}.npz"


def save_checkpoint(out: Path, key: str, output: UnitOutput) -> None:
    path = _checkpoint_path(out, key)
    path.parent.mkdir(parents=True, exist_ok=True)
    tmp = path.with_name(f".{path.name}.tmp")
    values = np.frombuffer(json.dumps(dict(output.values), allow_nan=True).encode(), dtype=np.uint8)
    with tmp.open("wb") as f:
        np.savez(f, **{_VALUES_KEY: values}, **dict(output.arrays))
    os.replace(tmp, path)


def load_checkpoint(out: Path, key: str) -> UnitOutput | None:
    path = _checkpoint_path(out, key)
    if not path.is_file():
        return None
    try:
        with np.load(path, allow_pickle=False) as z:
            arrays = {k: z[k] for k in z.files if k != _VALUES_KEY}
            values = json.loads(z[_VALUES_KEY].tobytes().decode())
    except (OSError, ValueError, KeyError, json.JSONDecodeError):
        path.unlink(missing_ok=True)  # a damaged checkpoint is recomputed
        return None
    return UnitOutput(values, arrays)


def _check_run_file(out: Path, identity: Mapping[str, Any], fresh: bool) -> None:
    path = out / RUN_FILE
    if path.is_file() and not fresh:
        try:
            previous = json.loads(path.read_text())
        except json.JSONDecodeError:
            previous = None
        if previous != json.loads(json.dumps(identity)):
            raise SensorimotorError(
                f"{out}: holds checkpoints of a run with another experiment, configuration or dataset; "
                "use another --out, or --fresh to discard them"
            )
        return
    if fresh and (out / CHECKPOINT_DIR).is_dir():
        for p in (out / CHECKPOINT_DIR).glob("*.npz"):
            p.unlink()
    out.mkdir(parents=True, exist_ok=True)
    tmp = path.with_name(f".{path.name}.tmp")
    tmp.write_text(json.dumps(identity, indent=2) + "\n")
    os.replace(tmp, path)


# -- backends -------------------------------------------------------------------------
def _run_serial(todo: list[Unit], args: tuple[str, str, dict[str, Any], int]) -> Iterator[tuple[str, UnitOutput]]:
    name, path, config, seed = args
    for unit in todo:
        yield execute_unit(name, path, config, unit, seed)


def _run_processes(
    todo: list[Unit], args: tuple[str, str, dict[str, Any], int], workers: int
) -> Iterator[tuple[str, UnitOutput]]:
    name, path, config, seed = args
    with ProcessPoolExecutor(max_workers=min(workers, len(todo)), mp_context=get_context("spawn")) as pool:
        futures = [pool.submit(execute_unit, name, path, config, unit, seed) for unit in todo]
        try:
            for fut in as_completed(futures):
                yield fut.result()
        except BaseException:
            for fut in futures:
                fut.cancel()
            raise


def _run_dask(
    todo: list[Unit], args: tuple[str, str, dict[str, Any], int], backend: Backend
) -> Iterator[tuple[str, UnitOutput]]:
    try:
        from distributed import Client, LocalCluster
        from distributed import as_completed as dask_completed
    except ImportError as exc:
        raise missing_extra("dask", exc) from None
    name, path, config, seed = args
    cluster = None
    if backend.address is None:
        cluster = LocalCluster(n_workers=backend.workers, threads_per_worker=1, processes=True, dashboard_address=None)
        client = Client(cluster)
    else:
        client = Client(backend.address)
    try:
        futures = [
            client.submit(execute_unit, name, path, config, unit, seed, key=f"{name}-{unit.key}-{seed}", pure=False)
            for unit in todo
        ]
        for fut in dask_completed(futures):
            yield fut.result()
    finally:
        client.close()
        if cluster is not None:
            cluster.close()


# -- the run --------------------------------------------------------------------------
def run_experiment(
    name: str,
    data: str | os.PathLike[str],
    out: str | os.PathLike[str],
    *,
    quick: bool = False,
    seed: int = 0,
    scheduler: str | None = None,
    workers: int | None = None,
    overrides: Mapping[str, Any] | None = None,
    fresh: bool = False,
    show_progress: bool = True,
) -> ExperimentResult:
    """Run experiment ``name`` on the stored dataset ``data``; write its results into ``out``.

    Parameters
    ----------
    name : str
        A registered experiment (``sensorimotor experiments`` lists them).
    data : path-like
        A dataset directory in the store format.
    out : path-like
        Output directory: ``results.json``, ``predictions.parquet``, ``checkpoints/``.
    quick : bool
        The experiment's reduced configuration (for smoke tests).
    seed : int
        Seed of every random choice.
    scheduler : str or None
        ``None``/``"processes"`` (local worker processes), ``"serial"``, ``"local:N"``
        or a Dask scheduler address.
    workers : int or None
        Local worker processes (default: up to 2).
    overrides : mapping
        Configuration values replacing the defaults (unknown keys are errors).
    fresh : bool
        Discard checkpoints of an earlier run in ``out``.
    show_progress : bool
        Show a progress bar (only on a terminal).
    """
    data_path = Path(data).resolve()
    out_dir = Path(out)
    experiment: Experiment = get_experiment(name)
    dataset = open_dataset(data_path)
    config = merge_config(experiment.default_config(quick=quick), overrides or {})
    config["seed"] = int(seed)
    config["quick"] = bool(quick)
    experiment.check_config(dataset, config)
    backend = Backend.parse(scheduler, workers)
    fingerprint = data_fingerprint(data_path)
    identity = {"experiment": name, "config": config, "data_fingerprint": fingerprint}
    _check_run_file(out_dir, identity, fresh)

    units = experiment.units(dataset, config)
    keys = [u.key for u in units]
    if len(set(keys)) != len(keys):
        raise SensorimotorError(f"experiment {name!r} produced duplicate unit keys")
    started = _dt.datetime.now(_dt.UTC)
    t0 = time.perf_counter()
    outputs: dict[str, UnitOutput] = {}
    for u in units:
        done = load_checkpoint(out_dir, u.key)
        if done is not None:
            outputs[u.key] = done
    resumed = len(outputs)
    todo = [u for u in units if u.key not in outputs]
    args = (name, str(data_path), config, int(seed))
    if todo:
        if backend.kind == "serial":
            stream = _run_serial(todo, args)
        elif backend.kind == "processes":
            stream = _run_processes(todo, args, backend.workers)
        else:
            stream = _run_dask(todo, args, backend)
        desc = f"{name} ({resumed} resumed)" if resumed else name
        for key, output in progress_bar(stream, total=len(todo), desc=desc, enabled=show_progress):
            save_checkpoint(out_dir, key, output)
            outputs[key] = output

    summary = experiment.summarize(dataset, config, {k: outputs[k] for k in keys})
    if summary.predictions:
        table = pa.table({k: pa.array(np.asarray(v).tolist()) for k, v in summary.predictions.items()})
        tmp = out_dir / f".{PREDICTIONS_FILE}.tmp"
        pq.write_table(table, tmp)
        os.replace(tmp, out_dir / PREDICTIONS_FILE)
    finished = _dt.datetime.now(_dt.UTC)
    result = ExperimentResult(
        experiment=name,
        version=__version__,
        config=config,
        data={"name": dataset.info.name, "path": str(data_path), "fingerprint": fingerprint},
        metrics=dict(summary.metrics),
        timing=Timing(
            started=started.isoformat(timespec="seconds"),
            finished=finished.isoformat(timespec="seconds"),
            wall_seconds=round(time.perf_counter() - t0, 3),
            units=len(units),
            units_resumed=resumed,
            backend=backend.describe(),
            workers=backend.workers,
        ),
        reference=experiment.reference(config),
        deviations=tuple(experiment.deviations(config)),
    )
    result.save(out_dir / RESULTS_FILE)
    return result
