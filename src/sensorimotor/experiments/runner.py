"""Runs an experiment's units on a backend, checkpoints them, and writes the results.

Backends:

- ``serial``: in this process.
- local worker processes (the default): ``concurrent.futures`` with ``spawn``.
- ``local:N``: a Dask ``LocalCluster`` with N single-threaded worker processes.
- ``tcp://HOST:PORT`` (or any Dask address): an existing Dask distributed cluster; the
  dataset path must be readable by its workers.

On Dask, a cluster without a worker is reported after :data:`DASK_NO_WORKER_WARN_S` seconds
(and is an error after ``wait_for_workers`` seconds, where given), a scheduler that goes away
is a one-line error, and Ctrl-C stops the run without the workers' tracebacks.

Every unit runs with BLAS limited to one thread, so its numbers are bit-identical
whichever backend or worker count runs it. Finished units are checkpointed under
``OUT/checkpoints/`` as they arrive (temporary file, then rename); a run started again
with the same configuration and data skips them, so an interrupted run finishes with the
same results as an uninterrupted one.
"""

from __future__ import annotations

import contextlib
import datetime as _dt
import json
import logging
import os
import signal
import socket
import time
import warnings
import zipfile
from collections import Counter, OrderedDict
from collections.abc import Callable, Generator, Iterable, Iterator, Mapping
from concurrent.futures import FIRST_COMPLETED, ProcessPoolExecutor, wait
from dataclasses import dataclass
from multiprocessing import get_context
from pathlib import Path
from typing import Any
from urllib.parse import urlsplit

import numpy as np
import pyarrow as pa
import pyarrow.parquet as pq

from sensorimotor import __version__
from sensorimotor.data.dataset import Dataset
from sensorimotor.data.fs import atomic_open, atomic_write_text, json_marker
from sensorimotor.data.store import dataset_fingerprint, earlier_dataset_fingerprints, open_dataset
from sensorimotor.errors import SensorimotorError, SensorimotorWarning, one_line
from sensorimotor.evaluation.results import ExperimentResult, Timing
from sensorimotor.experiments.base import Experiment, Unit, UnitOutput, get_experiment
from sensorimotor.experiments.metrics.check import check_metrics
from sensorimotor.experiments.requirements import require_data
from sensorimotor.optional import missing_extra
from sensorimotor.processes import check_workers, init_worker, signal_handled, stop_pool
from sensorimotor.progress import progress as progress_bar
from sensorimotor.seeding import derive_seed

RESULTS_FILE = "results.json"
PREDICTIONS_FILE = "predictions.parquet"
RUN_FILE = "run.json"
CHECKPOINT_DIR = "checkpoints"
_VALUES_KEY = "__values__"
#: Seconds to wait for a Dask scheduler at a given address (Dask's own default is 30).
DASK_CONNECT_TIMEOUT_S = 5
#: Seconds a Dask run waits on a cluster without any worker before it says so on stderr (a
#: warning); it goes on waiting, unless ``wait_for_workers`` (``--dask-wait-for-workers``) ends it.
#: The option's help and docs/experiments.md say 60 s too.
DASK_NO_WORKER_WARN_S = 60.0
#: How often (seconds) a Dask run checks, while it waits for its units, that the cluster has a worker.
DASK_POLL_S = 1.0
#: Seconds given to closing the Dask client and the LocalCluster (after an error or Ctrl-C too).
DASK_CLOSE_TIMEOUT_S = 10.0


@dataclass(frozen=True)
class Backend:
    """Where units run: ``kind`` is serial, processes or dask."""

    kind: str
    workers: int
    address: str | None = None

    @classmethod
    def parse(cls, scheduler: str | None, workers: int | None) -> Backend:
        check_workers(workers)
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


# -- unit execution (also in worker processes) --------------------------------------
_OPEN: dict[str, Dataset] = {}


def _dataset(path: str) -> Dataset:
    ds = _OPEN.get(path)
    if ds is None:
        ds = _OPEN[path] = open_dataset(path)
    return ds


def execute_unit(
    experiment: str,
    data_path: str,
    config: Mapping[str, Any],
    unit: Unit,
    seed: int,
    inputs: Mapping[str, UnitOutput] | None = None,
) -> tuple[str, UnitOutput]:
    """Run one unit with single-threaded BLAS (the task every backend executes).

    ``config`` is the checked configuration as a dict (it travels to workers as JSON-able
    values); ``inputs`` holds the outputs of the units ``unit`` needs.
    """
    from threadpoolctl import threadpool_limits

    exp = get_experiment(experiment)
    typed = exp.make_config(config)
    with threadpool_limits(1):
        out = exp.run_unit(_dataset(data_path), typed, unit, derive_seed(seed, unit.key), dict(inputs or {}))
    return unit.key, UnitOutput(dict(out.values), {k: np.asarray(v) for k, v in out.arrays.items()})


# -- checkpoints ----------------------------------------------------------------------
def _checkpoint_path(out: Path, key: str) -> Path:
    return out / CHECKPOINT_DIR / f"{key}.npz"


def save_checkpoint(out: Path, key: str, output: UnitOutput) -> None:
    path = _checkpoint_path(out, key)
    path.parent.mkdir(parents=True, exist_ok=True)
    values = np.frombuffer(json.dumps(dict(output.values), allow_nan=True).encode(), dtype=np.uint8)
    with atomic_open(path) as f:
        # Any: savez's stub types **kwds beside allow_pickle (bool), so a dict of arrays is refused.
        members: dict[str, Any] = {_VALUES_KEY: values}
        arrays: dict[str, Any] = dict(output.arrays)
        np.savez(f, **members, **arrays)


def load_checkpoint(out: Path, key: str) -> UnitOutput | None:
    path = _checkpoint_path(out, key)
    if not path.is_file():
        return None
    try:
        with np.load(path, allow_pickle=False) as z:
            arrays = {k: z[k] for k in z.files if k != _VALUES_KEY}
            values = json.loads(z[_VALUES_KEY].tobytes().decode())
        if not isinstance(values, dict):
            raise ValueError(f"values are a {type(values).__name__}, not an object")
    except (OSError, ValueError, KeyError, EOFError, zipfile.BadZipFile, UnicodeDecodeError) as exc:
        # A write cut short (kill -9, a full disk) or a damaged file: recompute its unit rather
        # than block the resumed run. json.JSONDecodeError is a ValueError.
        warnings.warn(
            f"{path}: unreadable checkpoint ({type(exc).__name__}: {exc}); discarded, its unit is recomputed",
            SensorimotorWarning,
            stacklevel=2,
        )
        path.unlink(missing_ok=True)
        return None
    return UnitOutput(values, arrays)


#: The bytes of unit outputs a run keeps in memory once they are checkpointed (the last
#: used); the others are read back from their checkpoints when asked for, so a run's
#: memory does not grow with its units' outputs.
KEPT_OUTPUT_BYTES = 64 << 20


class CheckpointedOutputs(Mapping[str, UnitOutput]):
    """A run's finished units' outputs: kept in memory up to ``budget`` bytes (the last used), else read from ``out``.

    Every output added must already be checkpointed in ``out`` (:func:`save_checkpoint`).
    """

    def __init__(self, out: Path, budget: int = KEPT_OUTPUT_BYTES) -> None:
        self._out = out
        self._budget = budget
        self._keys: dict[str, None] = {}
        self._kept: OrderedDict[str, tuple[UnitOutput, int]] = OrderedDict()
        self._bytes = 0

    def add(self, key: str, output: UnitOutput) -> None:
        self._keys[key] = None
        self._keep(key, output)

    def in_order(self, keys: Iterable[str]) -> CheckpointedOutputs:
        """These outputs, iterated in the order of ``keys`` (every one of them added)."""
        keys = list(keys)
        missing = [k for k in keys if k not in self._keys]
        if missing:
            raise SensorimotorError(f"units {missing} have no output")
        self._keys = dict.fromkeys(keys)
        return self

    def _keep(self, key: str, output: UnitOutput) -> None:
        if key in self._kept:
            self._bytes -= self._kept.pop(key)[1]
        size = sum(int(np.asarray(a).nbytes) for a in output.arrays.values())
        self._kept[key] = (output, size)
        self._bytes += size
        while self._bytes > self._budget and len(self._kept) > 1:
            self._bytes -= self._kept.popitem(last=False)[1][1]

    def __getitem__(self, key: str) -> UnitOutput:
        if key not in self._keys:
            raise KeyError(key)
        if key in self._kept:
            self._kept.move_to_end(key)
            return self._kept[key][0]
        output = load_checkpoint(self._out, key)
        if output is None:
            raise SensorimotorError(
                f"{_checkpoint_path(self._out, key)}: the checkpoint of finished unit {key!r} is gone or damaged; "
                "rerun to recompute it"
            )
        self._keep(key, output)
        return output

    def __contains__(self, key: object) -> bool:
        return key in self._keys

    def __iter__(self) -> Iterator[str]:
        return iter(self._keys)

    def __len__(self) -> int:
        return len(self._keys)


#: What each kind of output directory is called in an error, and the file that says it is ours.
OUTPUT_KINDS: dict[str, tuple[str, str]] = {
    "run": ("run", RUN_FILE),
    "model": ("saved model", "model.json"),
    "benchmark": ("benchmark", RESULTS_FILE),
}


def _is_ours(out: Path, kind: str) -> bool:
    """Whether the non-empty directory ``out`` is an output of ours of ``kind`` (its marker file says so)."""
    marker = json_marker(out / OUTPUT_KINDS[kind][1], max_bytes=16 << 20)
    if marker is None:
        return False
    if kind == "run":
        return isinstance(marker.get("experiment"), str) and isinstance(marker.get("config"), dict)
    if kind == "model":
        return str(marker.get("kind", "")).startswith("sensorimotor.")
    # A benchmark's results.json: the suite's datasets, methods and cells.
    return {"datasets", "methods", "cells"} <= set(marker)


def check_output_owner(out: Path, kind: str, option: str = "--out") -> None:
    """Refuse to write a ``kind`` output into the existing directory ``out`` unless it is empty or ours.

    The store's rule for every output directory: a run directory (``run.json``), a saved model
    (``model.json`` of ours) or a benchmark (its ``results.json``) may be written into again; an
    empty directory may be claimed; anything else, such as a user's own files or a dataset, is
    refused in one line, before any work, so that nothing of theirs is replaced.

    Raises
    ------
    SensorimotorError
        ``out`` holds files that are not a ``kind`` output of ours.
    """
    from sensorimotor.data.store import SCHEMA_FILE

    what, marker = OUTPUT_KINDS[kind]
    try:
        if not out.is_dir() or not any(out.iterdir()):
            return
    except OSError as exc:
        raise SensorimotorError(f"{option} {out}: cannot list this directory ({exc.strerror or exc})") from None
    if _is_ours(out, kind):
        return
    if (out / SCHEMA_FILE).is_file():
        raise SensorimotorError(
            f"{option} {out}: is a dataset; a {what} is written into a directory of its own (a new or empty one)"
        )
    raise SensorimotorError(
        f"{option} {out}: holds files that are not a {what} of ours (no {marker} of ours); "
        "refusing to write over them: use a new or empty directory"
    )


def prepare_out_dir(
    path: str | os.PathLike[str], *, option: str = "--out", keep: bool = True, kind: str | None = None
) -> Path:
    """Make sure the output directory ``path`` exists or can be created; a one-line error if not.

    Called before any work, so that an ``--out`` that is a file, lies under a file or cannot be
    created fails at once, not after the run. ``keep=False`` only probes: the directories it
    created are removed again (for commands that write ``path`` later, and may fail before).
    ``kind`` (a key of :data:`OUTPUT_KINDS`) also checks that an existing directory is empty or
    an output of ours of that kind (:func:`check_output_owner`).
    """
    out = Path(path)
    try:
        if out.exists() and not out.is_dir():
            raise SensorimotorError(f"{option} {out}: is an existing file; expected a directory to write into")
        if kind is not None:
            check_output_owner(out, kind, option)
        missing = [p for p in (out, *out.parents) if not p.exists()]
        for parent in out.parents:
            if parent.exists():
                if not parent.is_dir():
                    raise SensorimotorError(f"{option} {out}: {parent} is a file, so this directory cannot be created")
                break
        out.mkdir(parents=True, exist_ok=True)
    except OSError as exc:  # a name too long, a symlink loop, no permission, a read-only file system
        raise SensorimotorError(f"{option} {out}: cannot create this directory ({exc.strerror or exc})") from None
    if not os.access(out, os.W_OK | os.X_OK):
        raise SensorimotorError(f"{option} {out}: this directory is not writable")
    if not keep:
        for p in missing:  # deepest first
            with contextlib.suppress(OSError):
                p.rmdir()
    return out


def _check_run_file(out: Path, identity: Mapping[str, Any], fresh: bool, data: Path | None = None) -> None:
    prepare_out_dir(out, kind="run")
    path = out / RUN_FILE
    if path.is_file() and not fresh:
        try:
            previous = json.loads(path.read_text())
        except (json.JSONDecodeError, UnicodeDecodeError):
            previous = None
        expected = json.loads(json.dumps(identity))
        if previous == expected:
            return
        if not (data is not None and _same_run_before_content_fingerprints(previous, expected, data)):
            raise SensorimotorError(
                f"{out}: holds checkpoints of a run with another experiment, configuration or dataset; "
                "use another --out, or --fresh to discard them"
            )
        fresh = False  # the same run, recorded with the old fingerprint: keep its checkpoints, record the new one
    if fresh and (out / CHECKPOINT_DIR).is_dir():
        for p in (out / CHECKPOINT_DIR).glob("*.npz"):
            p.unlink()
    atomic_write_text(path, json.dumps(identity, indent=2) + "\n")


def _same_run_before_content_fingerprints(previous: Any, expected: Mapping[str, Any], data: Path) -> bool:
    """Whether ``previous`` is this run as recorded with an earlier fingerprint of the same data."""
    if not isinstance(previous, dict) or set(previous) != set(expected):
        return False
    if any(previous[k] != v for k, v in expected.items() if k != "data_fingerprint"):
        return False
    try:
        return previous["data_fingerprint"] in earlier_dataset_fingerprints(data)
    except (OSError, SensorimotorError):
        return False


# -- backends -------------------------------------------------------------------------
#: What every backend runs: the experiment's name, the dataset's path, the config, the seed.
RunArgs = tuple[str, str, dict[str, Any], int]


def check_dependencies(units: list[Unit]) -> None:
    """Every unit's needs are units of the run, listed before it (so there is no cycle)."""
    seen: set[str] = set()
    for u in units:
        for n in u.needs:
            if n not in seen:
                raise SensorimotorError(f"unit {u.key!r} needs {n!r}, which is not a unit listed before it")
        seen.add(u.key)


def _schedule(
    todo: list[Unit],
    done: Mapping[str, UnitOutput],
    submit: Callable[[Unit, dict[str, UnitOutput]], Any],
    wait_any: Callable[[list[Any]], Iterable[Any]],
) -> Iterator[tuple[str, UnitOutput]]:
    """Run ``todo`` as their needs finish: submit each unit once its inputs exist, yield outputs as they come.

    ``done`` holds the outputs already there (checkpoints); ``submit`` starts a unit and returns a
    future; ``wait_any`` returns the finished ones among the futures it is given. An output is
    held here only until the last unit that needs it has been submitted.
    """
    finished = set(done)
    needed = Counter(n for u in todo for n in u.needs)
    known: dict[str, UnitOutput] = {}
    waiting = list(todo)
    pending: dict[Any, Unit] = {}
    while waiting or pending:
        ready = [u for u in waiting if all(n in finished for n in u.needs)]
        for u in ready:
            pending[submit(u, {n: _read_by(u, known[n] if n in known else done[n]) for n in u.needs})] = u
            for n in u.needs:
                needed[n] -= 1
                if not needed[n]:
                    known.pop(n, None)
        waiting = [u for u in waiting if not all(n in finished for n in u.needs)]
        if not pending:  # check_dependencies rules this out; never wait forever
            raise SensorimotorError(f"units {[u.key for u in waiting]} need units that never finish")
        for fut in wait_any(list(pending)):
            pending.pop(fut)
            key, output = fut.result()
            del fut  # a unit run here (_Deferred) holds its inputs
            finished.add(key)
            if needed[key]:
                known[key] = output
            yield key, output


def _read_by(unit: Unit, output: UnitOutput) -> UnitOutput:
    """``output`` as ``unit`` takes it: the arrays it reads (:attr:`Unit.reads`), with every value."""
    if unit.reads is None:
        return output
    return UnitOutput(output.values, {k: a for k, a in output.arrays.items() if k in unit.reads})


class _Deferred:
    """A unit to run in this process when waited for (so each is checkpointed as it finishes)."""

    def __init__(self, work: Callable[[], tuple[str, UnitOutput]]) -> None:
        self._work = work

    def result(self) -> tuple[str, UnitOutput]:
        return self._work()


def _run_serial(
    todo: list[Unit], done: Mapping[str, UnitOutput], args: RunArgs
) -> Generator[tuple[str, UnitOutput], None, None]:
    name, path, config, seed = args

    def submit(unit: Unit, inputs: dict[str, UnitOutput]) -> _Deferred:
        return _Deferred(lambda: execute_unit(name, path, config, unit, seed, inputs))

    yield from _schedule(todo, done, submit, lambda futures: futures[:1])  # one at a time, in order


def _run_processes(
    todo: list[Unit], done: Mapping[str, UnitOutput], args: RunArgs, workers: int
) -> Generator[tuple[str, UnitOutput], None, None]:
    name, path, config, seed = args
    pool = ProcessPoolExecutor(
        max_workers=min(workers, len(todo)),
        mp_context=get_context("spawn"),
        initializer=init_worker,  # workers end with this process, even after kill -9
        initargs=(os.getpid(),),
    )
    try:
        yield from _schedule(
            todo,
            done,
            lambda unit, inputs: pool.submit(execute_unit, name, path, config, unit, seed, inputs),
            lambda futures: wait(futures, return_when=FIRST_COMPLETED).done,
        )
    except BaseException:
        # An error, Ctrl-C, SIGTERM or a consumer that stopped: end the workers now rather
        # than wait for their running units, whose results nobody will read.
        stop_pool(pool)
        raise
    pool.shutdown(wait=True)


@contextlib.contextmanager
def _quiet_dask_logs() -> Iterator[None]:
    """Within the block, the log handlers of distributed (and its tornado) show critical records only.

    What goes wrong in a Dask run reaches the user as one line (an exception, a warning);
    distributed's own logs of it (a lost connection, workers closed by Ctrl-C, each with its
    traceback) would print around that line. The handlers' levels are restored afterwards.
    """
    with contextlib.suppress(ImportError):  # its import sets up its loggers and their handlers
        import distributed  # noqa: F401
    loggers = [
        logging.getLogger(name)
        for name, logger in list(logging.root.manager.loggerDict.items())
        if name.split(".")[0] in ("distributed", "tornado") and isinstance(logger, logging.Logger)
    ]
    handlers = {h: h.level for lg in loggers for h in lg.handlers}
    for h in handlers:
        h.setLevel(logging.CRITICAL)
    try:
        yield
    finally:
        for h, level in handlers.items():
            h.setLevel(level)


class _WorkerWatch:
    """Waits for Dask futures and meanwhile checks, every :data:`DASK_POLL_S` s, that the cluster has a worker.

    Without any worker for :data:`DASK_NO_WORKER_WARN_S` seconds it warns (one line on stderr
    from the command line) and goes on waiting; without one for ``limit`` seconds, where given,
    it raises a :class:`SensorimotorError`.

    Parameters
    ----------
    client : distributed.Client
        The run's client.
    where : str
        The cluster, as messages name it (``dask scheduler tcp://HOST:PORT``).
    hint : str
        How to give it a worker (``start one with `dask worker tcp://HOST:PORT```).
    limit : float or None
        Seconds without a worker after which the run fails; None: it waits on.
    checkpoints : Path
        Where the finished units are kept, for the message.
    """

    def __init__(self, client: Any, where: str, hint: str, limit: float | None, checkpoints: Path) -> None:
        self._client = client
        self._where = where
        self._hint = hint
        self._limit = limit
        self._checkpoints = checkpoints
        self._since: float | None = time.monotonic()  # without a worker since then (None: it has one)
        self._warned = False

    def wait_any(self, futures: list[Any]) -> Iterable[Any]:
        """The finished ones among ``futures``, once one has finished."""
        from distributed import TimeoutError as DaskTimeoutError
        from distributed import wait as dask_wait

        while True:
            try:
                return dask_wait(futures, timeout=DASK_POLL_S, return_when="FIRST_COMPLETED").done
            except DaskTimeoutError:
                self.check()

    def check(self) -> None:
        """Note whether the cluster has a worker now; warn, or raise, when it has had none too long."""
        if self._client.status != "running":
            return  # reconnecting or closed: its futures end the wait, as lost
        now = time.monotonic()
        if self._client.nthreads():
            self._since, self._warned = None, False
            return
        if self._since is None:
            self._since = now
        idle = now - self._since
        if self._limit is not None and idle >= self._limit:
            raise SensorimotorError(
                f"{self._where}: no worker for {self._limit:g} s (--dask-wait-for-workers {self._limit:g}); "
                f"{self._hint}; finished units are kept in {self._checkpoints}, rerun to resume"
            )
        if not self._warned and idle >= DASK_NO_WORKER_WARN_S:
            self._warned = True
            then = (
                f"waiting up to {self._limit:g} s in all ({self._hint})"
                if self._limit is not None
                else f"still waiting ({self._hint}), or pass --dask-wait-for-workers SECONDS to stop after SECONDS"
            )
            warnings.warn(
                f"{self._where}: no worker for {DASK_NO_WORKER_WARN_S:g} s; {then}", SensorimotorWarning, stacklevel=2
            )


def _connection_lost(exc: BaseException, client: Any) -> bool:
    """Whether ``exc`` says that ``client`` lost its scheduler (not that a unit failed)."""
    from concurrent.futures import CancelledError

    from distributed.comm import CommClosedError

    # The runner cancels no future: a cancelled one was lost with the scheduler. An OSError
    # may be a unit's own (a file it cannot read): lost only if the client is no longer connected.
    if isinstance(exc, CancelledError | CommClosedError):
        return True
    return isinstance(exc, OSError) and client.status != "running"


def _close_dask(client: Any, cluster: Any) -> None:
    """Close ``client`` and ``cluster`` (None: none), each within :data:`DASK_CLOSE_TIMEOUT_S`.

    Errors while closing (a scheduler already gone, workers stopped by Ctrl-C) are not reported:
    the run has its result, or its own error, already.
    """
    for part in (client, cluster):
        if part is not None:
            with contextlib.suppress(Exception):
                part.close(timeout=DASK_CLOSE_TIMEOUT_S)


def _dask_client(backend: Backend) -> tuple[Any, Any]:
    """A Dask client for ``backend``, and the LocalCluster it started (None for an address)."""
    try:
        from distributed import Client, LocalCluster
    except ImportError as exc:
        raise missing_extra("dask", exc) from None
    if backend.address is None:
        # The workers' own logs (a unit's error with its traceback, "Compute Failed") would
        # print around the one-line error that the runner raises; errors reach the user as
        # exceptions instead.
        # Ctrl-C is this process's to handle, not the workers': a terminal sends it to the whole
        # process group, and each LocalCluster worker would print a traceback. An ignored signal
        # stays ignored across exec, so workers started with SIGINT ignored leave it to this
        # process, which closes the cluster (a Ctrl-C in the seconds they start is lost).
        with signal_handled(signal.SIGINT, signal.SIG_IGN):
            cluster = LocalCluster(
                n_workers=backend.workers,
                threads_per_worker=1,
                processes=True,
                # No dashboard; the scheduler's HTTP server (health checks) on a free local port,
                # not on 8787, where a second cluster would warn that the port is taken.
                dashboard_address="127.0.0.1:0",
                scheduler_kwargs={"dashboard": False},
                silence_logs=logging.CRITICAL,
            )
        return Client(cluster), cluster
    try:
        return Client(backend.address, timeout=DASK_CONNECT_TIMEOUT_S), None
    except OSError:  # TimeoutError and refused connections: nothing answers there
        raise SensorimotorError(
            f"--scheduler {backend.address}: no Dask scheduler answered within {DASK_CONNECT_TIMEOUT_S} s; "
            "start one with `dask scheduler`, or check the host and port"
        ) from None
    except (ValueError, TypeError) as exc:
        raise SensorimotorError(
            f"--scheduler {backend.address}: expected a Dask address like tcp://HOST:PORT ({exc})"
        ) from None
    except Exception as exc:
        # Something that is not a Dask scheduler answered (Dask reads its bytes as frame lengths).
        raise SensorimotorError(
            f"--scheduler {backend.address}: what answers there is not a Dask scheduler ({one_line(exc)})"
        ) from None


def check_wait_for_workers(seconds: float | None, option: str = "--dask-wait-for-workers") -> None:
    """``seconds`` is None (wait on) or a finite number of seconds > 0; a one-line error if not."""
    if seconds is None:
        return
    ok = isinstance(seconds, int | float) and not isinstance(seconds, bool) and 0 < seconds < float("inf")
    if not ok:
        raise SensorimotorError(f"{option} {seconds!r}: expected a number of seconds > 0")


def _probe_scheduler(address: str) -> None:
    """Fail at once, naming ``address``, when nothing listens there (Dask would retry for its timeout)."""
    parts = urlsplit(address)
    try:
        host, port = parts.hostname, parts.port
    except ValueError as exc:  # a port that is not a number
        raise SensorimotorError(
            f"--scheduler {address}: expected a Dask address like tcp://HOST:PORT ({exc})"
        ) from None
    if parts.scheme not in ("tcp", "tls", "ws", "wss") or host is None or port is None:
        return  # another transport, or Dask's default port: let Client say
    try:
        socket.create_connection((host, port), timeout=DASK_CONNECT_TIMEOUT_S).close()
    except OSError as exc:
        raise SensorimotorError(
            f"--scheduler {address}: no Dask scheduler answered ({exc.strerror or type(exc).__name__}); "
            "start one with `dask scheduler`, or check the host and port"
        ) from None


def _run_dask(
    todo: list[Unit],
    done: Mapping[str, UnitOutput],
    args: RunArgs,
    backend: Backend,
    *,
    checkpoints: Path,
    wait_for_workers: float | None = None,
) -> Generator[tuple[str, UnitOutput], None, None]:
    """Run ``todo`` on Dask; a scheduler lost, or no worker for ``wait_for_workers`` s, is one line.

    ``checkpoints`` (where finished units are kept) is named in those errors: a rerun resumes.
    """
    name, path, config, seed = args
    with _quiet_dask_logs():
        client, cluster = _dask_client(backend)  # first: it names the extra if distributed is missing
        if backend.address is not None:
            where, hint = f"dask scheduler {backend.address}", f"start one with `dask worker {backend.address}`"
        else:
            where, hint = backend.describe(), "its worker processes stopped (out of memory?)"
        watch = _WorkerWatch(client, where, hint, wait_for_workers, checkpoints)

        def submit(unit: Unit, inputs: dict[str, UnitOutput]) -> Any:
            key = f"{name}-{unit.key}-{seed}"
            return client.submit(execute_unit, name, path, config, unit, seed, inputs, key=key, pure=False)

        try:
            yield from _schedule(todo, done, submit, watch.wait_any)
        except SensorimotorError:
            raise
        except Exception as exc:
            if not _connection_lost(exc, client):
                raise
            raise SensorimotorError(
                f"{where}: connection lost (the scheduler stopped or is unreachable); "
                f"finished units are kept in {checkpoints}, rerun to resume"
            ) from None
        finally:  # after Ctrl-C too: quietly, and within a time limit
            _close_dask(client, cluster)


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
    dask_wait_for_workers: float | None = None,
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
    dask_wait_for_workers : float or None
        On Dask: seconds to wait while the cluster has no worker before the run fails with a
        one-line error (its finished units stay checkpointed). None: warn after
        :data:`DASK_NO_WORKER_WARN_S` seconds and go on waiting for a worker.
    """
    check_wait_for_workers(dask_wait_for_workers)
    data_path = Path(data).resolve()
    out_dir = Path(out)
    experiment: Experiment = get_experiment(name)
    for key in ("seed", "quick"):
        if key in (overrides or {}):
            raise SensorimotorError(f"--set {key}: set it with --{key}")
    typed = experiment.make_config(overrides or {}, quick=quick, seed=int(seed))  # before the data: a bad --set is
    dataset = open_dataset(data_path)  # one line at once
    experiment.check_config(dataset, typed)  # options that disagree, a missing extra: what --set or pip fixes
    # What the data lack, every unmet requirement in one line: before the run directory, a
    # checkpoint or a unit exists (the checks read the dataset's index only).
    require_data(experiment, dataset, typed)
    config = experiment.config_dict(typed)
    backend = Backend.parse(scheduler, workers)
    if backend.kind == "dask" and backend.address is not None:
        _probe_scheduler(backend.address)  # before any work, and in a moment rather than Dask's 30 s
    fingerprint = dataset_fingerprint(data_path)
    identity = {"experiment": name, "config": config, "data_fingerprint": fingerprint}
    _check_run_file(out_dir, identity, fresh, data_path)

    units = experiment.units(dataset, typed)
    keys = [u.key for u in units]
    if len(set(keys)) != len(keys):
        raise SensorimotorError(f"experiment {name!r} produced duplicate unit keys")
    check_dependencies(units)
    started = _dt.datetime.now(_dt.UTC)
    t0 = time.perf_counter()
    outputs = CheckpointedOutputs(out_dir)
    for u in units:
        done = load_checkpoint(out_dir, u.key)
        if done is not None:
            outputs.add(u.key, done)
    resumed = len(outputs)
    todo = [u for u in units if u.key not in outputs]
    args = (name, str(data_path), config, int(seed))
    if todo:
        if backend.kind == "serial":
            stream = _run_serial(todo, outputs, args)
        elif backend.kind == "processes":
            stream = _run_processes(todo, outputs, args, backend.workers)
        else:
            kept = out_dir / CHECKPOINT_DIR
            stream = _run_dask(todo, outputs, args, backend, checkpoints=kept, wait_for_workers=dask_wait_for_workers)
        desc = f"{name} ({resumed} resumed)" if resumed else name
        # closing: a stop here (Ctrl-C while a checkpoint is written) ends the backend's workers
        # now, not when the generator is collected, maybe at exit with its logs on again.
        with contextlib.closing(stream):
            for key, output in progress_bar(stream, total=len(todo), desc=desc, enabled=show_progress):
                save_checkpoint(out_dir, key, output)
                outputs.add(key, output)

    summary = experiment.summarize(dataset, typed, outputs.in_order(keys))
    if summary.predictions:
        table = pa.table({k: pa.array(np.asarray(v).tolist()) for k, v in summary.predictions.items()})
        with atomic_open(out_dir / PREDICTIONS_FILE) as f:
            pq.write_table(table, f)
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
        reference=experiment.reference(typed),
        deviations=tuple(experiment.deviations(typed)),
    )
    check_metrics(experiment.Metrics, result.metrics, where=f"experiment {name!r}'s metrics")
    result.save(out_dir / RESULTS_FILE)
    return result
