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
from sensorimotor.errors import DataRequirementError, InvalidOptionError, SensorimotorError, SensorimotorWarning
from sensorimotor.experiments import EXPERIMENTS, get_experiment
from sensorimotor.experiments.runner import CHECKPOINT_DIR, Backend, load_checkpoint, run_experiment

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
    # 4 contexts x 4 trial folds, each fold's calibration unit, and the 2 contexts of streams' featurising units.
    assert serial.timing.units == 4 * 4 + 4 + 2 and serial.timing.units_resumed == 0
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
    with pytest.warns(SensorimotorWarning, match="unreadable checkpoint"):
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


def test_truncated_checkpoint_is_discarded_with_a_warning(serial, dataset: Path, tmp_path: Path) -> None:
    run_experiment("recognition", dataset, tmp_path, scheduler="serial", overrides=OVERRIDES)
    victim = sorted((tmp_path / CHECKPOINT_DIR).glob("*.npz"))[0]
    victim.write_bytes(victim.read_bytes()[: victim.stat().st_size // 2])  # a write cut short
    with pytest.warns(UserWarning, match=rf"{victim.name}.*recomput"):
        again = run_experiment("recognition", dataset, tmp_path, scheduler="serial", overrides=OVERRIDES)
    assert again.timing.units_resumed == again.timing.units - 1
    assert again.metrics == serial.metrics
    assert load_checkpoint(tmp_path, victim.stem) is not None  # written again, readable


@pytest.mark.parametrize(
    "content", [b"", b"PK\x03\x04" + b"\0" * 40, b"\x93NUMPY" + b"\xff" * 20], ids=["empty", "zip-header", "npy-header"]
)
def test_any_unreadable_checkpoint_is_none(tmp_path: Path, content: bytes) -> None:
    path = tmp_path / CHECKPOINT_DIR / "fold0-lift-audio.npz"
    path.parent.mkdir()
    path.write_bytes(content)
    with pytest.warns(UserWarning, match="fold0-lift-audio.npz"):
        assert load_checkpoint(tmp_path, "fold0-lift-audio") is None
    assert not path.exists()


@pytest.mark.parametrize("workers", [0, -3])
def test_workers_must_be_positive(workers: int) -> None:
    with pytest.raises(SensorimotorError, match=f"--workers {workers}: expected an integer >= 1"):
        Backend.parse(None, workers)
    with pytest.raises(SensorimotorError, match="--workers"):
        Backend.parse("processes", workers)


def test_an_unreachable_scheduler_is_one_line_naming_it(dataset: Path, tmp_path: Path) -> None:
    pytest.importorskip("distributed")
    import socket

    with socket.socket() as s:  # a port with nothing listening
        s.bind(("127.0.0.1", 0))
        address = f"tcp://127.0.0.1:{s.getsockname()[1]}"
    t0 = time.monotonic()
    with pytest.raises(SensorimotorError, match=f"--scheduler {address}: no Dask scheduler answered") as info:
        run_experiment("recognition", dataset, tmp_path, scheduler=address, overrides=OVERRIDES)
    assert time.monotonic() - t0 < 15
    assert "\n" not in str(info.value)


def _corrupt_copy(dataset: Path, dest: Path) -> Path:
    import shutil

    shutil.copytree(dataset, dest)
    for pack in (dest / "packs" / "features").rglob("*.bin"):
        pack.write_bytes(b"garbage")  # shorter than a vector: every pack is truncated
    return dest


def test_a_data_error_in_a_worker_is_the_same_line_on_every_backend(
    dataset: Path, tmp_path: Path, capfd: pytest.CaptureFixture[str]
) -> None:
    from sensorimotor.cli import main

    bad = _corrupt_copy(dataset, tmp_path / "bad")
    schedulers = ["serial", "processes"]
    try:
        import distributed  # noqa: F401

        schedulers.append("local:2")
    except ImportError:
        pass
    lines = {}
    for scheduler in schedulers:
        out = tmp_path / scheduler.replace(":", "-")
        argv = ["reproduce", "recognition", "--data", str(bad), "--out", str(out), "--quiet", "--target", "object"]
        assert main([*argv, "--scheduler", scheduler, "--workers", "2"]) == 2
        lines[scheduler] = capfd.readouterr().err
    assert len(set(lines.values())) == 1, lines
    (line,) = set(lines.values())
    assert line.startswith("error: ") and line.count("\n") == 1 and "Traceback" not in line
    assert "packs/features/" in line


#: (experiment, option) -> why no value check makes sense for it. Empty: every option of every
#: typed configuration can be checked (a free-form string still gets ``text()``, which refuses
#: a number or a list). An option goes here only with its reason, e.g. one whose values are
#: checked by a dependency that cannot be imported before the run.
UNCHECKED_OPTIONS: dict[tuple[str, str], str] = {}


@pytest.mark.parametrize("name", sorted(EXPERIMENTS))
def test_every_option_has_a_check(name: str) -> None:
    import dataclasses

    exp = get_experiment(name)
    for f in dataclasses.fields(exp.Config):
        assert f.metadata.get("help"), f"{name}.{f.name}: no help"
        if (name, f.name) not in UNCHECKED_OPTIONS:
            assert f.metadata.get("check") is not None, f"{name}.{f.name}: no check"
    for quick in (False, True):
        config = exp.make_config({}, quick=quick)  # every check runs on the defaults
        assert config.quick is quick and set(config.to_dict()) == {"seed", "quick", *exp.default_config(quick=quick)}


@pytest.mark.parametrize(
    ("overrides", "message"),
    [
        ({"C": -1}, 'C=-1: expected "auto" or a number > 0'),
        ({"C": "abc"}, 'C="abc": expected "auto" or a number > 0'),
        ({"C": float("nan")}, 'C=NaN: expected "auto" or a number > 0'),
        ({"classifier": "knn", "k": 0}, 'k=0: expected "auto" or an integer >= 1'),
        ({"classifier": "knn", "k": True}, 'k=true: expected "auto" or an integer >= 1'),
        ({"classifier": "knn", "k": 100}, "k=100: expected at most 12, the fewest training rows"),
        ({"behaviors": 5}, 'behaviors=5: expected null or a non-empty list of names like ["a", "b"]'),
        ({"behaviors": "lift"}, 'behaviors="lift": expected null or a non-empty list of names'),
        (
            {"behaviors": ["lift", "press"]},
            "behaviors=['lift', 'press']: 'press' is not a behaviour of the dataset; expected some of: lift, shake",
        ),
        ({"modalities": ["torqe"]}, "modalities=['torqe']: 'torqe' is not a modality of the dataset"),
        ({"max_behaviors": -1}, "max_behaviors=-1: expected null or an integer >= 1"),
        ({"max_behaviors": 0}, "max_behaviors=0: expected null or an integer >= 1"),
        ({"stream_bins": 2.5}, "stream_bins=2.5: expected an integer >= 1"),
        ({"fusion": 3}, "fusion=3 is not one of"),
    ],
    ids=lambda v: v if isinstance(v, str) else json.dumps(v),
)
def test_bad_values_fail_before_any_work(
    dataset: Path, tmp_path: Path, monkeypatch: pytest.MonkeyPatch, overrides: dict, message: str
) -> None:
    from sensorimotor.experiments.recognition import RecognitionExperiment

    def no_work(*args: object, **kwargs: object) -> None:
        raise AssertionError("a unit ran")

    monkeypatch.setattr(RecognitionExperiment, "units", no_work)
    config = {**OVERRIDES, **overrides}
    with pytest.raises(SensorimotorError) as info:
        run_experiment("recognition", dataset, tmp_path / "out", scheduler="serial", overrides=config)
    assert "\n" not in str(info.value)
    # What the data lack is one line after the dataset and the experiment, one problem each.
    text = "; ".join(info.value.problems) if isinstance(info.value, DataRequirementError) else str(info.value)
    assert text.startswith(message)
    assert not (tmp_path / "out").exists()


# -- units that need units ---------------------------------------------------------------
def _toy_units() -> list:
    from sensorimotor.experiments.base import Unit

    first = [Unit(f"a{i}", {"i": i}) for i in range(4)]
    second = [Unit(f"b{j}", {"j": j}, needs=tuple(u.key for u in first[j:])) for j in range(3)]
    return [*first, *second, Unit("c", needs=tuple(u.key for u in second))]


def _toy_value(unit, inputs) -> float:
    return float(unit.params.get("i", 0)) + sum(float(o.values["v"]) for o in inputs.values())


def test_units_run_after_what_they_need_on_threads() -> None:
    import random
    from concurrent.futures import FIRST_COMPLETED, ThreadPoolExecutor, wait

    from sensorimotor.experiments.base import UnitOutput
    from sensorimotor.experiments.runner import _schedule

    units = _toy_units()
    rng = random.Random(0)
    finished: list[str] = []

    def work(unit, inputs):
        assert set(inputs) == set(unit.needs) and all(n in finished for n in unit.needs)
        time.sleep(rng.random() * 0.02)
        finished.append(unit.key)
        return unit.key, UnitOutput({"v": _toy_value(unit, inputs)})

    with ThreadPoolExecutor(3) as pool:
        got = dict(
            _schedule(
                units, {}, lambda u, i: pool.submit(work, u, i), lambda f: wait(f, return_when=FIRST_COMPLETED).done
            )
        )
    assert set(got) == {u.key for u in units}
    # b0 = a0+a1+a2+a3 = 6, b1 = a1+a2+a3 = 6, b2 = a2+a3 = 5; c = 17
    assert got["c"].values["v"] == 17.0


def test_resumed_outputs_feed_the_units_that_need_them() -> None:
    from sensorimotor.experiments.base import UnitOutput
    from sensorimotor.experiments.runner import _Deferred, _schedule

    units = _toy_units()
    done = {f"a{i}": UnitOutput({"v": float(i)}) for i in range(4)}
    todo = [u for u in units if u.key not in done]
    calls: list[str] = []

    def submit(u, inputs):
        calls.append(u.key)
        return _Deferred(lambda: (u.key, UnitOutput({"v": _toy_value(u, inputs)})))

    got = dict(_schedule(todo, done, submit, lambda f: f[:1]))
    assert calls == ["b0", "b1", "b2", "c"] and got["c"].values["v"] == 17.0


def test_an_output_is_held_only_until_the_last_unit_that_needs_it_is_submitted() -> None:
    # The scheduler hands each output to the units that need it, and then lets it go: a run's
    # memory does not grow with its finished units' outputs.
    import gc
    import weakref

    import numpy as np

    from sensorimotor.experiments.base import UnitOutput
    from sensorimotor.experiments.runner import _Deferred, _schedule

    units = _toy_units()
    alive: dict[str, weakref.ref] = {}
    submitted: list[str] = []
    gone_at: dict[str, int] = {}

    def submit(u, inputs):
        submitted.append(u.key)
        gc.collect()
        for key, ref in alive.items():
            if ref() is None:
                gone_at.setdefault(key, len(submitted))

        def work():
            array = np.full(3, _toy_value(u, inputs))
            alive[u.key] = weakref.ref(array)
            return u.key, UnitOutput({"v": float(array[0])}, {"x": array})

        return _Deferred(work)

    for _ in _schedule(units, {}, submit, lambda f: f[:1]):
        pass  # the consumer (the runner) checkpoints each output and keeps none
    # The a's are needed by the b's only (b0, b1 and b2 are submitted together, and run one
    # at a time, each holding its inputs until it has run): every a is gone when c, which
    # needs the b's alone, is submitted; before, the scheduler held every output to the end.
    assert submitted[-1] == "c"
    assert all(gone_at.get(f"a{i}", 99) <= len(submitted) for i in range(4)), gone_at


def test_a_unit_is_sent_only_the_arrays_it_reads() -> None:
    import numpy as np

    from sensorimotor.experiments.base import Unit, UnitOutput
    from sensorimotor.experiments.runner import _Deferred, _schedule

    units = [Unit("a"), Unit("b", needs=("a",), reads=("small",)), Unit("c", needs=("a",))]
    got: dict[str, dict] = {}

    def submit(u, inputs):
        got[u.key] = {n: (dict(o.values), sorted(o.arrays)) for n, o in inputs.items()}
        arrays = {"small": np.zeros(2), "big": np.zeros(1000)} if u.key == "a" else {}
        return _Deferred(lambda: (u.key, UnitOutput({"v": 1}, arrays)))

    for _ in _schedule(units, {}, submit, lambda f: f[:1]):
        pass
    assert got["b"] == {"a": ({"v": 1}, ["small"])}  # every value, the arrays it reads
    assert got["c"] == {"a": ({"v": 1}, ["big", "small"])}


def test_checkpointed_outputs_keep_a_budget_and_read_the_rest_back(tmp_path: Path) -> None:
    import numpy as np

    from sensorimotor.experiments.base import UnitOutput
    from sensorimotor.experiments.runner import CheckpointedOutputs, save_checkpoint

    outputs = CheckpointedOutputs(tmp_path, budget=3 * 800)
    for i in range(6):
        out = UnitOutput({"i": i}, {"x": np.full(100, float(i))})  # 800 bytes
        save_checkpoint(tmp_path, f"u{i}", out)
        outputs.add(f"u{i}", out)
    assert len(outputs._kept) == 3 and list(outputs) == [f"u{i}" for i in range(6)]
    assert "u0" in outputs and "v" not in outputs and len(outputs._kept) == 3  # no read to answer `in`
    assert outputs["u0"].values == {"i": 0} and outputs["u0"].arrays["x"][0] == 0.0  # read back
    assert list(outputs._kept) == ["u4", "u5", "u0"]
    assert next(iter(outputs.in_order([f"u{i}" for i in reversed(range(6))]))) == "u5"
    (tmp_path / CHECKPOINT_DIR / "u1.npz").unlink()
    with pytest.raises(SensorimotorError, match=r"u1\.npz: the checkpoint of finished unit 'u1' is gone"):
        outputs["u1"]
    with pytest.raises(KeyError):
        outputs["v"]


def test_a_need_that_is_not_listed_before_is_an_error() -> None:
    from sensorimotor.experiments.base import Unit
    from sensorimotor.experiments.runner import check_dependencies

    check_dependencies(_toy_units())
    with pytest.raises(SensorimotorError, match="'b' needs 'a', which is not a unit listed before it"):
        check_dependencies([Unit("b", needs=("a",)), Unit("a")])
    with pytest.raises(SensorimotorError, match="needs 'x'"):
        check_dependencies([Unit("a", needs=("x",))])


def test_seed_and_quick_are_not_set_options(dataset: Path, tmp_path: Path) -> None:
    with pytest.raises(SensorimotorError, match="--set seed: set it with --seed"):
        run_experiment("recognition", dataset, tmp_path, overrides={"seed": 3})


def test_an_experiment_without_a_typed_config_is_refused() -> None:
    from sensorimotor.experiments.base import Experiment, register

    class Untyped(Experiment):
        name = "untyped-demo"
        summary = "a dict configuration"

        def units(self, dataset, config):
            return []

        def run_unit(self, dataset, config, unit, seed, inputs):
            raise AssertionError

        def summarize(self, dataset, config, outputs):
            raise AssertionError

    with pytest.raises(SensorimotorError, match="'untyped-demo' declares no Config"):
        register(Untyped)
    assert "untyped-demo" not in EXPERIMENTS


def test_the_config_class_and_metrics_contract_are_the_experiments_type_arguments() -> None:
    from typing import TypedDict, is_typeddict

    from sensorimotor.experiments.base import Experiment
    from sensorimotor.experiments.metrics.recognition import RecognitionMetrics
    from sensorimotor.experiments.recognition import RecognitionConfig
    from sensorimotor.experiments.sinapov2011 import Sinapov2011Config

    for name, cls in EXPERIMENTS.items():
        (base,) = [b for b in cls.__orig_bases__ if getattr(b, "__origin__", None) is Experiment]
        assert base.__args__ == (cls.Config, cls.Metrics) and is_typeddict(cls.Metrics), name
        assert type(get_experiment(name).make_config({})) is cls.Config

    class Typed(Experiment[RecognitionConfig, RecognitionMetrics]):
        name = "typed-demo"
        summary = "a typed configuration"

        def units(self, dataset, config):
            return []

        def run_unit(self, dataset, config, unit, seed, inputs):
            raise AssertionError

        def summarize(self, dataset, config, outputs):
            raise AssertionError

    assert Typed.Config is RecognitionConfig and Typed.Metrics is RecognitionMetrics
    with pytest.raises(TypeError, match=r"Config = .*Sinapov2011Config.*Experiment\[RecognitionConfig, \.\.\.\]"):

        class Mismatched(Experiment[RecognitionConfig, RecognitionMetrics]):
            Config = Sinapov2011Config

    with pytest.raises(TypeError, match="names no TypedDict of metrics"):

        class Untyped(Experiment[RecognitionConfig, dict]):  # type: ignore[type-var]
            pass

    class Other(TypedDict):
        value: int

    with pytest.raises(TypeError, match="names no ExperimentConfig"):

        class NoConfig(Experiment[Other, Other]):  # type: ignore[type-var]
            pass


def test_a_run_recorded_with_the_old_fingerprint_still_resumes(dataset: Path, tmp_path: Path) -> None:
    import json

    from sensorimotor.data.store import dataset_fingerprint, earlier_dataset_fingerprints
    from sensorimotor.errors import SensorimotorError

    out = tmp_path / "run"
    first = run_experiment("recognition", dataset, out, scheduler="serial", overrides=OVERRIDES, show_progress=False)
    run = json.loads((out / "run.json").read_text())
    (earlier,) = earlier_dataset_fingerprints(dataset)  # of a format 2 dataset: the one that covered the format
    (out / "run.json").write_text(json.dumps(run | {"data_fingerprint": earlier}))
    again = run_experiment("recognition", dataset, out, scheduler="serial", overrides=OVERRIDES, show_progress=False)
    assert again.timing.units_resumed == again.timing.units and again.metrics == first.metrics
    assert json.loads((out / "run.json").read_text())["data_fingerprint"] == dataset_fingerprint(dataset)
    # Any other old fingerprint is another dataset, refused as before.
    (out / "run.json").write_text(json.dumps(run | {"data_fingerprint": "0" * 64}))
    with pytest.raises(SensorimotorError, match="holds checkpoints of a run with another"):
        run_experiment("recognition", dataset, out, scheduler="serial", overrides=OVERRIDES, show_progress=False)
