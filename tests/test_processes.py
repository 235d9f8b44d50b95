"""Worker processes end with their parent (kill -9, SIGTERM), and SIGTERM is a clean stop.

Each test starts a real run with two spawn workers whose units (or simulations) never end,
kills or terminates the parent, and checks that every process it started is gone within a
few seconds. The run's process group is killed at the end whatever happens.
"""

from __future__ import annotations

import contextlib
import os
import signal
import subprocess
import sys
import textwrap
import time
from collections.abc import Iterator
from pathlib import Path

import pytest

from sensorimotor.data import save_dataset
from sensorimotor.data.synthetic import make_synthetic_dataset
from sensorimotor.errors import SensorimotorError
from sensorimotor.processes import EXIT_TERMINATED, check_workers, sigterm_as_interrupt

pytestmark = pytest.mark.skipif(sys.platform == "win32", reason="POSIX signals and process groups")

#: How long the killed run's workers may take to end (they are told at once on Linux).
GONE_WITHIN_S = 8.0
#: How long the workers may take to start (spawn imports the package in each).
START_WITHIN_S = 90.0

# A unit that marks that it started, then never ends (a long computation).
RUNNER_SCRIPT = """
import os, sys, time
from pathlib import Path

from sensorimotor.experiments.base import register
from sensorimotor.experiments.recognition import RecognitionExperiment


@register
class EndlessRecognition(RecognitionExperiment):
    name = "endless-recognition"

    def run_unit(self, dataset, config, unit, seed, inputs):
        Path(os.environ["MARKS"], str(os.getpid())).touch()
        time.sleep(600)


if __name__ == "__main__":
    from sensorimotor.cli import main

    sys.exit(main(sys.argv[1:]))
"""

# A simulation that marks that it started, then never ends (a stuck physics step).
GENERATION_SCRIPT = """
import os, sys, time
from dataclasses import dataclass
from pathlib import Path

from sensorimotor.data import ObjectInfo


@dataclass(frozen=True)
class Thing:
    name: str
    category: str

    def to_object_info(self):
        return ObjectInfo(self.name, self.category, {})


def make_config(**fields):
    return fields


def catalogue(kind, n_objects, *, seed):
    return [Thing(f"obj_{i}", "c") for i in range(n_objects)]


def simulate(obj, behavior, trial, *, seed, config):
    Path(os.environ["MARKS"], str(os.getpid())).touch()
    time.sleep(600)


if __name__ == "__main__":
    from sensorimotor.sim.generate import run_generation

    run_generation(
        "demo", sys.argv[1], n_objects=4, n_trials=2, workers=2, progress=False,
        simulate=simulate, catalogue=catalogue, make_config=make_config,
    )
"""


def _state(pid: int) -> str | None:
    """The process's state letter (``Z``: a zombie), or None once it is gone."""
    try:
        stat = Path(f"/proc/{pid}/stat").read_text()
    except OSError:
        if sys.platform.startswith("linux"):
            return None
        try:
            os.kill(pid, 0)
        except ProcessLookupError:
            return None
        return "R"
    return stat.rsplit(")", 1)[1].split()[0]


def _descendants(pid: int) -> list[int]:
    try:
        import psutil
    except ImportError:
        psutil = None
    if psutil is not None:
        with contextlib.suppress(psutil.NoSuchProcess):
            return [p.pid for p in psutil.Process(pid).children(recursive=True)]
        return []
    parents: dict[int, int] = {}
    for stat in Path("/proc").glob("[0-9]*/stat"):
        with contextlib.suppress(OSError, ValueError, IndexError):
            parents[int(stat.parent.name)] = int(stat.read_text().rsplit(")", 1)[1].split()[1])
    out, todo = [], [pid]
    while todo:
        kids = [c for c, p in parents.items() if p == todo.pop()]
        out += kids
        todo += kids
    return out


def _alive(pids: list[int]) -> list[int]:
    return [p for p in pids if _state(p) not in (None, "Z", "X")]


@contextlib.contextmanager
def _run(argv: list[str], marks: Path, n_marks: int = 2) -> Iterator[tuple[subprocess.Popen[str], list[int]]]:
    """Start ``argv``, wait until ``n_marks`` workers are busy; yield it and its descendants."""
    env = {**os.environ, "MARKS": str(marks), "PYTHONUNBUFFERED": "1"}
    proc = subprocess.Popen(argv, env=env, start_new_session=True, stderr=subprocess.PIPE, text=True)
    try:
        deadline = time.monotonic() + START_WITHIN_S
        while len(list(marks.iterdir())) < n_marks:
            if proc.poll() is not None:
                pytest.fail(f"the run ended early ({proc.returncode}): {proc.stderr.read() if proc.stderr else ''}")
            if time.monotonic() > deadline:
                pytest.fail("the workers did not start")
            time.sleep(0.05)
        children = _descendants(proc.pid)
        assert len(children) >= 2 and {int(p.name) for p in marks.iterdir()} <= set(children)
        yield proc, children
    finally:
        with contextlib.suppress(ProcessLookupError, PermissionError):
            os.killpg(proc.pid, signal.SIGKILL)  # the whole group: the run and anything it left behind
        proc.wait(timeout=30)
        if proc.stderr is not None:
            proc.stderr.close()


def _gone(pids: list[int]) -> list[int]:
    """The processes of ``pids`` still alive after :data:`GONE_WITHIN_S` seconds."""
    deadline = time.monotonic() + GONE_WITHIN_S
    while _alive(pids) and time.monotonic() < deadline:
        time.sleep(0.05)
    return _alive(pids)


@pytest.fixture(scope="module")
def dataset(tmp_path_factory: pytest.TempPathFactory) -> Path:
    ds = make_synthetic_dataset(n_categories=2, objects_per_category=2, n_trials=3, seed=1)
    return save_dataset(ds, tmp_path_factory.mktemp("data") / "ds")


def _reproduce(tmp_path: Path, dataset: Path) -> list[str]:
    script = tmp_path / "endless_run.py"
    script.write_text(textwrap.dedent(RUNNER_SCRIPT))
    out = tmp_path / "out"
    return [sys.executable, str(script), "reproduce", "endless-recognition", "--data", str(dataset), "--out", str(out),
            "--workers", "2", "--quiet", "--target", "object"]  # fmt: skip


def test_the_workers_of_a_killed_run_end_with_it(tmp_path: Path, dataset: Path) -> None:
    (marks := tmp_path / "marks").mkdir()
    with _run(_reproduce(tmp_path, dataset), marks) as (proc, children):
        os.kill(proc.pid, signal.SIGKILL)
        proc.wait(timeout=10)
        assert _gone(children) == [], "orphaned workers (or resource tracker) of the killed run"


def test_the_workers_of_a_killed_generation_end_with_it(tmp_path: Path) -> None:
    script = tmp_path / "endless_generation.py"
    script.write_text(textwrap.dedent(GENERATION_SCRIPT))
    (marks := tmp_path / "marks").mkdir()
    with _run([sys.executable, str(script), str(tmp_path / "ds")], marks) as (proc, children):
        os.kill(proc.pid, signal.SIGKILL)
        proc.wait(timeout=10)
        assert _gone(children) == [], "orphaned simulation workers of the killed generation"


def test_sigterm_stops_a_run_cleanly(tmp_path: Path, dataset: Path) -> None:
    (marks := tmp_path / "marks").mkdir()
    with _run(_reproduce(tmp_path, dataset), marks) as (proc, children):
        t0 = time.monotonic()
        os.kill(proc.pid, signal.SIGTERM)
        assert proc.wait(timeout=30) == EXIT_TERMINATED
        assert time.monotonic() - t0 < GONE_WITHIN_S, "the run waited for its endless units"
        assert proc.stderr is not None and proc.stderr.read() == "terminated\n"
        assert _gone(children) == []


def test_sigterm_raises_in_the_block_and_the_handler_is_restored() -> None:
    before = signal.getsignal(signal.SIGTERM)
    with pytest.raises(KeyboardInterrupt), sigterm_as_interrupt():
        os.kill(os.getpid(), signal.SIGTERM)
        time.sleep(5)  # the handler raises here, at once
    assert signal.getsignal(signal.SIGTERM) == before


def test_a_worker_whose_parent_is_already_gone_exits(tmp_path: Path) -> None:
    # The parent (a shell) exits at once; its child, re-parented by the time it asks, must not stay.
    survived = tmp_path / "survived"
    code = (
        "import sys, time; time.sleep(1); from sensorimotor.processes import exit_with_parent; "
        f"exit_with_parent(int(sys.argv[1])); open({str(survived)!r}, 'w').close()"
    )
    shell = subprocess.run(
        ["sh", "-c", f'"{sys.executable}" -c "$0" $$ & echo $!', code], check=True, timeout=30, capture_output=True
    )
    assert _gone([int(shell.stdout)]) == []
    assert not survived.exists()


@pytest.mark.parametrize("workers", [0, -3, 1.5, True])
def test_worker_counts_below_one_are_errors(workers: object) -> None:
    with pytest.raises(SensorimotorError, match=r"--workers .*: expected an integer >= 1"):
        check_workers(workers)  # type: ignore[arg-type]
    check_workers(None)
    check_workers(3)
