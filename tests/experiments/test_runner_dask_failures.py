"""The runner on a Dask cluster that has no worker, loses its scheduler, or gets Ctrl-C."""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import textwrap
import threading
import time
import warnings
from collections.abc import Iterator
from pathlib import Path
from typing import Any

import pytest

from sensorimotor.data import save_dataset
from sensorimotor.data.synthetic import make_synthetic_dataset
from sensorimotor.errors import SensorimotorError, SensorimotorWarning
from sensorimotor.experiments import runner
from sensorimotor.experiments.runner import CHECKPOINT_DIR, run_experiment

pytest.importorskip("distributed")

OVERRIDES = {"target": "object"}
#: Seconds any one wait of these tests may take before it counts as a hang.
DEADLINE_S = 45.0

#: A module that slows every recognition unit down, in whatever process imports it; on
#: PYTHONPATH as ``sitecustomize``, it reaches the LocalCluster's worker processes too.
SLOW_UNITS = """
import time
from sensorimotor.experiments.recognition import RecognitionExperiment
_run_unit = RecognitionExperiment.run_unit
def run_unit(self, *args, **kwargs):
    time.sleep({seconds})
    return _run_unit(self, *args, **kwargs)
RecognitionExperiment.run_unit = run_unit
"""

#: A Dask scheduler with one threaded worker in a process of its own (killed by the test);
#: its units are slowed, so that the run is still going when its scheduler dies.
SCHEDULER_SCRIPT = (
    SLOW_UNITS.format(seconds=0.2)
    + """
from distributed import LocalCluster
cluster = LocalCluster(
    n_workers=1, threads_per_worker=1, processes=False, protocol="tcp", host="127.0.0.1",
    dashboard_address=None, scheduler_kwargs={"dashboard": False},
)
print(cluster.scheduler_address, flush=True)
while True:
    time.sleep(1)
"""
)


@pytest.fixture(scope="module")
def dataset(tmp_path_factory: pytest.TempPathFactory) -> Path:
    ds = make_synthetic_dataset(n_categories=2, objects_per_category=3, n_trials=4, noise=1.0, seed=4)
    return save_dataset(ds, tmp_path_factory.mktemp("data") / "ds")


@pytest.fixture
def no_worker_cluster() -> Iterator[Any]:
    """A real scheduler, in this process, without any worker (its address is tcp://)."""
    from distributed import LocalCluster

    cluster = LocalCluster(
        n_workers=0,
        processes=False,
        protocol="tcp",
        host="127.0.0.1",
        dashboard_address=None,
        scheduler_kwargs={"dashboard": False},
    )
    try:
        yield cluster
    finally:
        cluster.close()


@pytest.fixture
def fast_checks(monkeypatch: pytest.MonkeyPatch) -> None:
    """The runner warns after 1 s without a worker, and looks every 0.1 s."""
    # raising=False: on a runner without these constants the tests run, and fail, all the same.
    monkeypatch.setattr(runner, "DASK_NO_WORKER_WARN_S", 1.0, raising=False)
    monkeypatch.setattr(runner, "DASK_POLL_S", 0.1, raising=False)


def _checkpoints(out: Path) -> int:
    return len(list((out / CHECKPOINT_DIR).glob("*.npz")))


def _poll(condition: Any, what: str, timeout: float = DEADLINE_S) -> None:
    deadline = time.monotonic() + timeout
    while not condition():
        if time.monotonic() > deadline:
            raise AssertionError(f"timed out waiting for {what}")
        time.sleep(0.02)


# -- 1. a scheduler without a worker ----------------------------------------------------
def test_no_worker_is_said_once_and_the_run_waits_for_one(
    dataset: Path, tmp_path: Path, no_worker_cluster: Any, fast_checks: None
) -> None:
    address = no_worker_cluster.scheduler_address

    def add_a_worker_once_warned(caught: list[warnings.WarningMessage]) -> None:
        deadline = time.monotonic() + 20  # without the warning, still end the run (the test then fails)
        while time.monotonic() < deadline and not any("no worker" in str(w.message) for w in caught):
            time.sleep(0.02)
        no_worker_cluster.scale(1)

    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        helper = threading.Thread(target=add_a_worker_once_warned, args=(caught,), daemon=True)
        helper.start()
        result = run_experiment(
            "recognition", dataset, tmp_path, scheduler=address, overrides=OVERRIDES, show_progress=False
        )
    helper.join(5)
    said = [str(w.message) for w in caught if issubclass(w.category, SensorimotorWarning)]
    assert len(said) == 1, said
    (line,) = said
    assert line.startswith(f"dask scheduler {address}: no worker for 1 s; still waiting")
    assert f"start one with `dask worker {address}`" in line and "--dask-wait-for-workers SECONDS" in line
    assert "\n" not in line
    assert result.timing.units == _checkpoints(tmp_path)  # it waited, then ran everything


def test_dask_wait_for_workers_fails_in_one_line_after_that_time(
    dataset: Path, tmp_path: Path, no_worker_cluster: Any, fast_checks: None, capfd: pytest.CaptureFixture[str]
) -> None:
    from sensorimotor.cli import main

    address = no_worker_cluster.scheduler_address
    out = tmp_path / "out"
    argv = ["reproduce", "recognition", "--data", str(dataset), "--out", str(out), "--quiet", "--target", "object"]
    t0 = time.monotonic()
    assert main([*argv, "--scheduler", address, "--dask-wait-for-workers", "2.5"]) == 2
    assert 2.5 <= time.monotonic() - t0 < 20
    err = capfd.readouterr().err
    assert err.splitlines() == [
        f"warning: dask scheduler {address}: no worker for 1 s; waiting up to 2.5 s in all "
        f"(start one with `dask worker {address}`)",
        f"error: dask scheduler {address}: no worker for 2.5 s (--dask-wait-for-workers 2.5); "
        f"start one with `dask worker {address}`; finished units are kept in {out / CHECKPOINT_DIR}, rerun to resume",
    ]
    assert _checkpoints(out) == 0


@pytest.mark.parametrize("value", ["0", "-3", "nan", "inf"])
def test_dask_wait_for_workers_must_be_a_positive_time(
    dataset: Path, tmp_path: Path, value: str, capfd: pytest.CaptureFixture[str]
) -> None:
    from sensorimotor.cli import main

    argv = ["reproduce", "recognition", "--data", str(dataset), "--out", str(tmp_path / "out"), "--quiet"]
    assert main([*argv, "--scheduler", "local:1", "--dask-wait-for-workers", value]) == 2
    err = capfd.readouterr().err
    assert err == f"error: --dask-wait-for-workers {float(value)!r}: expected a number of seconds > 0\n"
    assert not (tmp_path / "out").exists()  # before any work
    # benchmark takes --scheduler too, and checks the option before its datasets are made
    bench = ["benchmark", "--data", str(dataset), "--out", str(tmp_path / "bench"), "--quiet"]
    assert main([*bench, "--scheduler", "local:1", "--dask-wait-for-workers", value]) == 2
    assert capfd.readouterr().err == err
    assert not (tmp_path / "bench").exists()


# -- 2. a scheduler that stops mid-run ---------------------------------------------------
def test_a_scheduler_lost_mid_run_is_one_line_and_the_rerun_resumes(
    dataset: Path, tmp_path: Path, capfd: pytest.CaptureFixture[str]
) -> None:
    out = tmp_path / "out"
    scheduler = subprocess.Popen(
        [sys.executable, "-c", SCHEDULER_SCRIPT], stdout=subprocess.PIPE, text=True, start_new_session=True
    )
    try:
        assert scheduler.stdout is not None
        address = scheduler.stdout.readline().strip()
        assert address.startswith("tcp://"), address

        def kill_after_the_first_unit() -> None:
            deadline = time.monotonic() + DEADLINE_S
            while _checkpoints(out) < 1 and time.monotonic() < deadline:
                time.sleep(0.005)
            os.killpg(scheduler.pid, signal.SIGKILL)  # the scheduler and its worker, at once

        killer = threading.Thread(target=kill_after_the_first_unit, daemon=True)
        killer.start()
        t0 = time.monotonic()
        with pytest.raises(SensorimotorError) as info:
            run_experiment("recognition", dataset, out, scheduler=address, overrides=OVERRIDES, show_progress=False)
        killer.join(5)
        assert time.monotonic() - t0 < DEADLINE_S
    finally:
        if scheduler.poll() is None:
            os.killpg(scheduler.pid, signal.SIGKILL)
        scheduler.wait()
    assert str(info.value) == (
        f"dask scheduler {address}: connection lost (the scheduler stopped or is unreachable); "
        f"finished units are kept in {out / CHECKPOINT_DIR}, rerun to resume"
    )
    assert "Traceback" not in capfd.readouterr().err  # distributed's own logs of it stay quiet
    done = _checkpoints(out)
    assert 1 <= done < 20, "the scheduler should have died mid-run"
    resumed = run_experiment("recognition", dataset, out, scheduler="serial", overrides=OVERRIDES, show_progress=False)
    assert resumed.timing.units_resumed == done
    fresh = run_experiment(
        "recognition", dataset, tmp_path / "serial", scheduler="serial", overrides=OVERRIDES, show_progress=False
    )
    assert resumed.metrics == fresh.metrics


# -- 3. Ctrl-C on a LocalCluster -----------------------------------------------------------
@pytest.mark.skipif(os.name != "posix", reason="sends SIGINT to a process group")
def test_ctrl_c_on_a_local_cluster_says_interrupted_only(dataset: Path, tmp_path: Path) -> None:
    site = tmp_path / "site"
    site.mkdir()
    (site / "sitecustomize.py").write_text(textwrap.dedent(SLOW_UNITS.format(seconds=0.3)))
    env = {**os.environ, "PYTHONPATH": os.pathsep.join([str(site), *filter(None, [os.environ.get("PYTHONPATH")])])}
    out = tmp_path / "out"
    argv = ["reproduce", "recognition", "--data", str(dataset), "--out", str(out), "--target", "object", "--quiet"]
    # A session of its own: SIGINT to its group is what a terminal's Ctrl-C sends, to the
    # command and its LocalCluster's worker processes alike.
    proc = subprocess.Popen(
        [sys.executable, "-m", "sensorimotor", *argv, "--scheduler", "local:2"],
        env=env,
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
        start_new_session=True,
        # Ctrl-C as in a terminal: a test run in the background (`pytest &`, nohup) ignores SIGINT,
        # and the command would inherit that and finish every unit.
        preexec_fn=lambda: signal.signal(signal.SIGINT, signal.SIG_DFL),
    )
    try:
        _poll(lambda: _checkpoints(out) >= 1 or proc.poll() is not None, "the first unit")
        os.killpg(proc.pid, signal.SIGINT)
        _, err = proc.communicate(timeout=DEADLINE_S)
    finally:
        if proc.poll() is None:
            os.killpg(proc.pid, signal.SIGKILL)
            proc.wait()
    assert _checkpoints(out) < 20, "the run should have been interrupted midway"
    assert proc.returncode == 130, err
    assert "Traceback" not in err and err.strip().splitlines() == ["interrupted"], err
