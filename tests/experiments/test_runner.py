"""The runner: backends agree, checkpoints resume, configurations are guarded."""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import textwrap
import time
from pathlib import Path

import pytest

from sensorimotor.data import save_dataset
from sensorimotor.data.synthetic import make_synthetic_dataset
from sensorimotor.errors import InvalidOptionError, SensorimotorError
from sensorimotor.experiments import EXPERIMENTS, get_experiment
from sensorimotor.experiments.base import unit_seed
from sensorimotor.experiments.runner import CHECKPOINT_DIR, Backend, run_experiment

OVERRIDES = {"target": "object"}


@pytest.fixture(scope="module")
def dataset(tmp_path_factory: pytest.TempPathFactory) -> Path:
    ds = make_synthetic_dataset(n_categories=2, objects_per_category=3, n_trials=4, noise=1.0, seed=4)
    return save_dataset(ds, tmp_path_factory.mktemp("data") / "ds")


@pytest.fixture(scope="module")
def serial(dataset: Path, tmp_path_factory: pytest.TempPathFactory):
    return run_experiment(
        "recognition", dataset, tmp_path_factory.mktemp("serial"), scheduler="serial", overrides=OVERRIDES
    )


def test_registry() -> None:
    assert "recognition" in EXPERIMENTS
    with pytest.raises(InvalidOptionError, match="recognition"):
        get_experiment("nope")


def test_outputs_and_metrics(serial, dataset: Path) -> None:
    m = serial.metrics
    assert set(m) >= {"accuracy_by_context", "accuracy_by_behavior", "accuracy_all_behaviors", "accuracy_by_rule"}
    assert set(m["accuracy_by_behavior"]) == {"lift", "shake"}
    assert len(m["accuracy_all_behaviors"]["values"]) == 4  # one per trial fold
    assert serial.timing.units == 4 * 4 and serial.timing.units_resumed == 0
    assert serial.config["seed"] == 0 and serial.data["fingerprint"]


def test_processes_give_identical_metrics(serial, dataset: Path, tmp_path: Path) -> None:
    r = run_experiment("recognition", dataset, tmp_path, workers=2, overrides=OVERRIDES)
    assert r.timing.backend == "processes"
    assert r.metrics == serial.metrics


def test_dask_local_cluster_gives_identical_metrics(serial, dataset: Path, tmp_path: Path) -> None:
    pytest.importorskip("distributed")
    r = run_experiment("recognition", dataset, tmp_path, scheduler="local:2", overrides=OVERRIDES)
    assert r.timing.backend.startswith("dask")
    assert r.metrics == serial.metrics


def test_rerun_resumes_everything(serial, dataset: Path, tmp_path: Path) -> None:
    run_experiment("recognition", dataset, tmp_path, scheduler="serial", overrides=OVERRIDES)
    again = run_experiment("recognition", dataset, tmp_path, scheduler="serial", overrides=OVERRIDES)
    assert again.timing.units_resumed == again.timing.units
    assert again.metrics == serial.metrics


def test_damaged_checkpoint_is_recomputed(serial, dataset: Path, tmp_path: Path) -> None:
    run_experiment("recognition", dataset, tmp_path, scheduler="serial", overrides=OVERRIDES)
    victim = sorted((tmp_path / CHECKPOINT_DIR).glob("*.npz"))[0]
    victim.write_bytes(b"broken")
    again = run_experiment("recognition", dataset, tmp_path, scheduler="serial", overrides=OVERRIDES)
    assert again.timing.units_resumed == again.timing.units - 1
    assert again.metrics == serial.metrics


def test_other_config_in_same_out_is_refused(dataset: Path, tmp_path: Path) -> None:
    run_experiment("recognition", dataset, tmp_path, scheduler="serial", overrides=OVERRIDES, quick=True)
    with pytest.raises(SensorimotorError, match="another experiment, configuration or dataset"):
        run_experiment("recognition", dataset, tmp_path, scheduler="serial", overrides={"target": "object", "C": 2.0})
    r = run_experiment(
        "recognition", dataset, tmp_path, scheduler="serial", overrides={"target": "object", "C": 2.0}, fresh=True
    )
    assert r.timing.units_resumed == 0


def test_unknown_option_is_refused(dataset: Path, tmp_path: Path) -> None:
    with pytest.raises(InvalidOptionError, match="classifier"):
        run_experiment("recognition", dataset, tmp_path, overrides={"clasifier": "svm"})


def test_seed_changes_unit_seeds() -> None:
    assert unit_seed(0, "a") == unit_seed(0, "a")
    assert unit_seed(0, "a") != unit_seed(1, "a") != unit_seed(0, "b")


def test_backend_parsing() -> None:
    assert Backend.parse(None, 1).kind == "serial"
    assert Backend.parse("local:3", None) == Backend("dask", 3, None)
    assert Backend.parse("tcp://10.0.0.1:8786", None).address == "tcp://10.0.0.1:8786"
    for bad in ("local:x", "local:0", "cluster"):
        with pytest.raises(SensorimotorError):
            Backend.parse(bad, None)


def test_killed_run_resumes_to_the_same_metrics(serial, dataset: Path, tmp_path: Path) -> None:
    out = tmp_path / "out"
    script = textwrap.dedent(
        f"""
        import time
        from sensorimotor.experiments.recognition import RecognitionExperiment
        from sensorimotor.experiments.runner import run_experiment
        slow = RecognitionExperiment.run_unit
        def run_unit(self, *a, **k):
            time.sleep(0.3)  # slow enough to be killed halfway
            return slow(self, *a, **k)
        RecognitionExperiment.run_unit = run_unit
        run_experiment("recognition", {str(dataset)!r}, {str(out)!r}, scheduler="serial", overrides={OVERRIDES!r})
        """
    )
    proc = subprocess.Popen([sys.executable, "-c", script], start_new_session=True)
    deadline = time.monotonic() + 120
    while time.monotonic() < deadline:
        if len(list((out / CHECKPOINT_DIR).glob("*.npz"))) >= 4:
            break
        time.sleep(0.02)
    os.killpg(proc.pid, signal.SIGKILL)
    proc.wait()
    done = len(list((out / CHECKPOINT_DIR).glob("*.npz")))
    assert 4 <= done < 16, "the run should have been killed halfway"
    assert not (out / "results.json").exists()
    resumed = run_experiment("recognition", dataset, out, scheduler="serial", overrides=OVERRIDES)
    assert resumed.timing.units_resumed == done
    assert resumed.metrics == serial.metrics
    assert json.loads((out / "results.json").read_text())["metrics"] == serial.metrics
