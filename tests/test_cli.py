"""The command line: data info/validate/import, JSON output and user-facing errors."""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import pytest

from sensorimotor.cli import main
from sensorimotor.data import save_dataset
from sensorimotor.data.synthetic import make_synthetic_dataset


@pytest.fixture
def stored(tmp_path: Path) -> Path:
    return save_dataset(make_synthetic_dataset(seed=0), tmp_path / "ds")


def test_info_json(stored: Path, capsys: pytest.CaptureFixture[str]) -> None:
    assert main(["data", "info", str(stored), "--json"]) == 0
    out = json.loads(capsys.readouterr().out)
    assert isinstance(out["objects"], int) and out["objects"] == 4
    assert out["categories"] == 2 and out["interactions"] == 24
    assert out["behaviors"] == ["lift", "shake"] and out["modalities"] == ["torque", "audio"]


def test_info_text(stored: Path, capsys: pytest.CaptureFixture[str]) -> None:
    assert main(["data", "info", str(stored)]) == 0
    assert "4 in 2 categories" in capsys.readouterr().out


def test_validate(stored: Path, capsys: pytest.CaptureFixture[str]) -> None:
    assert main(["data", "validate", str(stored)]) == 0
    assert "valid" in capsys.readouterr().out
    pack = next(p for p in (stored / "packs").rglob("*.bin"))
    pack.write_bytes(b"not a pack")
    assert main(["data", "validate", str(stored), "--json"]) == 1
    report = json.loads(capsys.readouterr().out)
    assert not report["ok"] and report["problems"]


def test_user_error_is_one_line_without_traceback(tmp_path: Path) -> None:
    proc = subprocess.run(
        [sys.executable, "-m", "sensorimotor.cli", "data", "info", str(tmp_path / "nope")],
        capture_output=True,
        text=True,
        check=False,
    )
    assert proc.returncode == 2
    assert "Traceback" not in proc.stderr
    assert proc.stderr.startswith("error: ") and "no such dataset" in proc.stderr


def test_unknown_format_lists_the_allowed(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    assert main(["data", "import", "nope", str(tmp_path), str(tmp_path / "x")]) == 2
    err = capsys.readouterr().err
    assert "cy101-bins" in err and "rosbag2" in err


def test_option_of_another_format_is_refused(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    assert main(["data", "import", "cy101-bins", str(tmp_path), str(tmp_path / "x"), "--include-unreliable"]) == 2
    assert "does not apply" in capsys.readouterr().err


def test_formats_lists_every_importer(capsys: pytest.CaptureFixture[str]) -> None:
    from sensorimotor.data.importers import IMPORTERS

    assert main(["data", "formats"]) == 0
    out = capsys.readouterr().out
    assert all(name in out for name in IMPORTERS)


def test_example_imports_offline(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    for fmt in ("csv-wav", "features-csv"):
        assert main(["data", "example", str(tmp_path / fmt), "--format", fmt]) == 0
        out = capsys.readouterr().out
        assert "valid" in out and "INVALID" not in out
        assert main(["data", "validate", str(tmp_path / fmt)]) == 0


def test_example_without_dest_writes_under_data_in_the_current_folder(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch, capsys: pytest.CaptureFixture[str]
) -> None:
    monkeypatch.chdir(tmp_path)
    assert main(["data", "example", "--quiet"]) == 0
    assert f"wrote {Path('data') / 'example-csv-wav'}: valid" in capsys.readouterr().out
    assert main(["data", "validate", str(tmp_path / "data" / "example-csv-wav")]) == 0


def test_the_gitignore_covers_the_folders_readme_writes_into() -> None:
    ignored = (Path(__file__).resolve().parents[1] / ".gitignore").read_text().split()
    assert "/runs/" in ignored and "/data/" in ignored


@pytest.mark.realdata
def test_import_cy101_bins_and_info(shared_data: Path, tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    dest = tmp_path / "cy101"
    src = shared_data / "cy101-tatiya-bins"
    assert main(["data", "import", "cy101-bins", str(src), str(dest), "--quiet"]) == 0
    capsys.readouterr()
    assert main(["data", "info", str(dest), "--json"]) == 0
    info = json.loads(capsys.readouterr().out)
    assert (info["objects"], info["categories"], info["interactions"]) == (100, 20, 4500)
    assert len(info["behaviors"]) == 9 and info["modalities"] == ["audio", "haptic", "surf", "vibro"]
    dims = {m["name"]: m["dimension"] for m in info["modality_details"]}
    assert dims == {"audio": 100, "haptic": 70, "surf": 128, "vibro": 100}
    # CY101's documented duplicate: basket_cylinder trials 4 and 5.
    assert any(d["object"] == "basket_cylinder" and d["trials"] == [4, 5] for d in info["duplicate_trials"])
    assert main(["data", "validate", str(dest)]) == 0


def test_experiments_and_reproduce(stored: Path, tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    assert main(["experiments"]) == 0
    assert "recognition" in capsys.readouterr().out
    out = tmp_path / "run"
    argv = [
        "reproduce",
        "recognition",
        "--data",
        str(stored),
        "--out",
        str(out),
        "--quick",
        "--scheduler",
        "serial",
        "--target",
        "object",
        "--seed",
        "3",
    ]
    assert main(argv) == 0
    assert "every behaviour fused" in capsys.readouterr().out
    results = json.loads((out / "results.json").read_text())
    assert results["config"]["seed"] == 3 and results["config"]["quick"] is True
    assert (out / "report.html").is_file() and (out / "predictions.parquet").is_file()
    assert main([*argv, "--set", "C=0.5"]) == 2  # a different config in the same --out
    assert "--fresh" in capsys.readouterr().err


def test_an_unexpected_error_is_one_line_and_debug_shows_the_traceback(
    monkeypatch: pytest.MonkeyPatch, capsys: pytest.CaptureFixture[str]
) -> None:
    # The parser takes `experiments`' function from the module that adds the command.
    from sensorimotor.cli import reproduce

    def broken(args: object) -> int:
        raise ValueError("XML Error: Schema violation\nElement 'geom', line 83")

    monkeypatch.setattr(reproduce, "_cmd_experiments", broken)
    assert main(["experiments"]) == 1
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "Traceback" not in err
    assert err.startswith("error: ValueError: XML Error: Schema violation; Element 'geom', line 83 (rerun with --debug")
    with pytest.raises(ValueError, match="Schema violation"):
        main(["--debug", "experiments"])


@pytest.mark.parametrize(
    ("code", "path", "expected"),
    [
        ("ENOSPC", "/runs/x/results.json",
         "error: /runs/x/results.json: no space left on the device (ENOSPC); free some space, or write elsewhere"),
        ("EROFS", "/mnt/ro/model.json", "error: /mnt/ro/model.json: the file system is read-only (EROFS); write"),
        ("EACCES", "/runs/a\nb", "error: '/runs/a\\nb': permission denied (EACCES)"),
    ],
)
def test_a_full_or_read_only_disk_is_one_line_naming_the_path_and_the_cause(
    monkeypatch: pytest.MonkeyPatch, capsys: pytest.CaptureFixture[str], code: str, path: str, expected: str
) -> None:
    import errno
    import os

    from sensorimotor.cli import reproduce

    number = getattr(errno, code)

    def full(args: object) -> int:
        raise OSError(number, os.strerror(number), path)

    monkeypatch.setattr(reproduce, "_cmd_experiments", full)
    assert main(["experiments"]) == 1
    err = capsys.readouterr().err
    # Not the internal-error line ("rerun with --debug"): the disk is the user's to fix.
    assert err.count("\n") == 1 and err.startswith(expected) and "--debug" not in err


def test_quiet_and_debug_go_before_or_after_the_command(capsys: pytest.CaptureFixture[str]) -> None:
    for argv in (["--quiet", "experiments"], ["experiments", "--quiet"], ["--debug", "--quiet", "experiments"]):
        assert main(argv) == 0
        assert "sinapov2011" in capsys.readouterr().out
    with pytest.raises(SystemExit):
        main(["--loud", "experiments"])


def test_python_dash_m_and_a_closed_pipe_end_quietly() -> None:
    argv = [sys.executable, "-m", "sensorimotor", "--version"]
    run = subprocess.run(argv, capture_output=True, text=True, check=False)
    assert run.returncode == 0 and run.stdout.startswith("sensorimotor ")
    # The reader goes away before anything is written (as `| head` does once it has its lines).
    proc = subprocess.Popen(
        [sys.executable, "-m", "sensorimotor", "data", "formats"], stdout=subprocess.PIPE, stderr=subprocess.PIPE
    )
    assert proc.stdout is not None and proc.stderr is not None
    proc.stdout.close()
    err = proc.stderr.read().decode()
    assert proc.wait(timeout=60) == 141
    assert err == ""


def test_a_missing_extra_is_one_line_naming_it(stored: Path, tmp_path: Path) -> None:
    # torch hidden from the import system, as in an install without the torch extra.
    code = (
        "import sys\n"
        "class NoTorch:\n"
        "    def find_spec(self, name, path=None, target=None):\n"
        "        if name.split('.')[0] == 'torch':\n"
        "            raise ModuleNotFoundError(f'No module named {name!r}', name=name)\n"
        "sys.meta_path.insert(0, NoTorch())\n"
        "from sensorimotor.cli import main\n"
        "sys.exit(main(sys.argv[1:]))\n"
    )
    argv = ["reproduce", "tatiya2019", "--data", str(stored), "--out", str(tmp_path / "out"), "--quiet"]
    run = subprocess.run([sys.executable, "-c", code, *argv], capture_output=True, text=True, check=False)
    assert run.returncode == 2, run.stderr
    assert run.stderr.count("\n") == 1 and "pip install 'sensorimotor[torch]'" in run.stderr
    assert not (tmp_path / "out" / "results.json").exists()


def test_the_core_never_imports_the_optional_parts() -> None:
    code = (
        "import sys, sensorimotor.cli, sensorimotor.experiments, sensorimotor.sim.generate, sensorimotor.report; "
        "from sensorimotor.experiments.base import EXPERIMENTS; "
        "print(sorted(m for m in ('torch', 'tslearn', 'rosbags', 'distributed') if m in sys.modules))"
    )
    run = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert run.stdout.strip() == "[]"


def _error_line(capsys: pytest.CaptureFixture[str]) -> str:
    err = capsys.readouterr().err
    assert err.startswith("error: ") and err.count("\n") == 1 and "Traceback" not in err, err
    return err


@pytest.mark.parametrize("value", ["C=1.O", "behaviors=[press,", 'C="abc', "k=3x", "x={}}", "C=-.5e"])
def test_a_set_value_that_looks_like_json_must_parse(
    stored: Path, tmp_path: Path, capsys: pytest.CaptureFixture[str], value: str
) -> None:
    argv = ["reproduce", "recognition", "--data", str(stored), "--out", str(tmp_path / "o"), "--set", value]
    assert main(argv) == 2
    err = _error_line(capsys)
    assert f"--set {value}: VALUE is not valid JSON" in err
    assert not (tmp_path / "o").exists()


def test_plain_words_stay_strings() -> None:
    from sensorimotor.cli import _parse_set

    parsed = _parse_set(["pairing=mean-target", "device=cpu", "C=0.5", 'b=["lift"]', "t=true", "n=null", "s=-inf"])
    assert parsed == {"pairing": "mean-target", "device": "cpu", "C": 0.5, "b": ["lift"], "t": True, "n": None,
                      "s": "-inf"}  # fmt: skip


@pytest.mark.parametrize("workers", ["0", "-3"])
def test_worker_counts_below_one_are_errors_in_every_command(
    stored: Path, tmp_path: Path, capsys: pytest.CaptureFixture[str], workers: str
) -> None:
    for argv in (
        ["reproduce", "recognition", "--data", str(stored), "--out", str(tmp_path / "r")],
        ["simulate", "demo", "--out", str(tmp_path / "s"), "--objects", "2", "--trials", "2"],
        ["demo", "--out", str(tmp_path / "d"), "--cache", str(tmp_path / "cache"), "--objects", "2"],
    ):
        assert main([*argv, "--workers", workers, "--quiet"]) == 2, argv
        assert f"--workers {workers}: expected an integer >= 1" in _error_line(capsys)
    assert sorted(p.name for p in tmp_path.iterdir()) == ["ds"]  # nothing simulated, nothing written


def _bad_outs(tmp_path: Path) -> list[tuple[Path, str]]:
    (tmp_path / "a-file").write_text("not a directory")
    return [
        (tmp_path / "a-file", "is an existing file"),
        (tmp_path / "a-file" / "run", "a-file is a file, so this directory cannot be created"),
        (tmp_path / ("x" * 300) / "run", "cannot create this directory"),
    ]


def test_an_out_that_cannot_be_a_directory_fails_before_any_work(
    stored: Path, tmp_path: Path, capsys: pytest.CaptureFixture[str], monkeypatch: pytest.MonkeyPatch
) -> None:
    from sensorimotor.experiments.recognition import RecognitionExperiment
    from sensorimotor.sim import generate
    from sensorimotor.tasks.live_recognizer import InteractiveRecognizer

    def no_work(*args: object, **kwargs: object) -> None:
        raise AssertionError("work started")

    monkeypatch.setattr(RecognitionExperiment, "units", no_work)
    monkeypatch.setattr(InteractiveRecognizer, "fit", no_work)
    monkeypatch.setattr(generate, "run_generation", no_work)
    for out, message in _bad_outs(tmp_path):
        for argv in (
            ["reproduce", "recognition", "--data", str(stored), "--scheduler", "serial"],
            ["model", "fit", "--data", str(stored)],
            ["demo", "--cache", str(tmp_path / "cache")],
        ):
            assert main([*argv, "--out", str(out), "--quiet"]) == 2, argv
            err = _error_line(capsys)
            assert f"--out {out}: " in err and message in err, err
    assert (tmp_path / "a-file").read_text() == "not a directory"
    assert sorted(p.name for p in tmp_path.iterdir()) == ["a-file", "ds"]  # no cache, no debris


def test_a_plot_out_that_cannot_be_written_fails_before_plotting(
    stored: Path, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    from sensorimotor.data import open_dataset

    iid = open_dataset(stored).records[0].id
    for out, message in [*_bad_outs(tmp_path)[1:], (tmp_path, "is a directory; expected a file name")]:
        png = out if out == tmp_path else out / "x.png"
        assert main(["plot", "interaction", str(stored), iid, "--out", str(png)]) == 2
        err = _error_line(capsys)
        assert f"--out {png}" in err and message in err, err


def test_hold_out_trial_must_be_a_trial_of_the_data(
    stored: Path, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    argv = ["model", "fit", "--data", str(stored), "--out", str(tmp_path / "m"), "--hold-out-trial", "99"]
    assert main(argv) == 2
    err = _error_line(capsys)
    assert "--hold-out-trial 99" in err and "its trials: 1, 2, 3" in err
    assert not (tmp_path / "m").exists()


def test_a_truncated_checkpoint_is_one_warning_line_and_the_run_goes_on(
    stored: Path, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    out = tmp_path / "run"
    argv = ["reproduce", "recognition", "--data", str(stored), "--out", str(out), "--quick", "--scheduler", "serial",
            "--target", "object", "--quiet"]  # fmt: skip
    assert main(argv) == 0
    victim = sorted((out / "checkpoints").glob("*.npz"))[0]
    victim.write_bytes(victim.read_bytes()[:100])
    capsys.readouterr()
    assert main(argv) == 0
    captured = capsys.readouterr()
    assert captured.err.count("\n") == 1 and captured.err.startswith(f"warning: {victim}: unreadable checkpoint")
    units = len(list((out / "checkpoints").glob("*.npz")))
    timing = json.loads((out / "results.json").read_text())["timing"]
    assert (timing["units"], timing["units_resumed"]) == (units, units - 1) and victim.is_file()


def test_reproduce_ends_with_the_headline_quiet_without_it_and_json_instead(
    stored: Path, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    out = tmp_path / "run"
    argv = ["reproduce", "recognition", "--data", str(stored), "--out", str(out), "--quick", "--scheduler", "serial",
            "--target", "object"]  # fmt: skip
    assert main(argv) == 0
    printed = capsys.readouterr().out
    metrics = json.loads((out / "results.json").read_text())["metrics"]
    stacked = metrics["accuracy_by_rule"]["stacked"]["all_behaviors"]
    row = next(line for line in printed.splitlines() if line.startswith("stacked (reported)"))
    # The same numbers as results.json, in %: the reported rule's accuracy and its ECE.
    assert f"{100 * stacked['mean']:.1f} ± {100 * stacked['std']:.1f}" in row
    assert row.endswith(f"{100 * metrics['calibration_by_rule']['stacked']['ece']:.1f}")
    assert "Object recognition, every behaviour fused" in printed and "units" in printed
    assert main([*argv, "--quiet"]) == 0
    assert capsys.readouterr().out.splitlines() == [f"wrote {out / 'results.json'} and {out / 'report.html'}"]
    assert main([*argv, "--json"]) == 0
    assert json.loads(capsys.readouterr().out) == metrics


def test_experiments_json_describes_every_option(capsys: pytest.CaptureFixture[str]) -> None:
    from sensorimotor.experiments import EXPERIMENTS

    assert main(["experiments", "--json"]) == 0
    listing = json.loads(capsys.readouterr().out)
    assert [e["name"] for e in listing] == sorted(EXPERIMENTS)
    for e in listing:
        cls = EXPERIMENTS[e["name"]]
        assert (e["summary"], e["paper"]) == (cls.summary, cls.paper)
        assert [row["name"] for row in e["config"]] == list(cls().default_config(quick=False)), e["name"]
        for row in e["config"]:
            assert {"name", "type", "default", "help"} <= set(row) <= {"name", "type", "default", "help", "quick"}
            assert isinstance(row["type"], str) and row["type"] and isinstance(row["help"], str)
            if cls.Config is not None:
                assert row["help"], (e["name"], row["name"])
    rows = {row["name"]: row for row in next(e for e in listing if e["name"] == "recognition")["config"]}
    assert rows["max_behaviors"] == {
        "name": "max_behaviors",
        "type": "int | None",
        "default": None,
        "help": "keep only the first N selected behaviours (None: all)",
        "quick": 3,
    }
    assert rows["C"]["type"] == "float | str" and rows["C"]["default"] == "auto" and "quick" not in rows["C"]


def test_experiments_text_keeps_one_line_each_and_hints_at_json(capsys: pytest.CaptureFixture[str]) -> None:
    from sensorimotor.experiments import EXPERIMENTS

    assert main(["experiments"]) == 0
    captured = capsys.readouterr()
    lines = captured.out.splitlines()
    assert [line.split()[0] for line in lines] == sorted(EXPERIMENTS)
    assert "--json" in captured.err
    assert main(["experiments", "--quiet"]) == 0
    assert capsys.readouterr().err == ""


def test_reproduce_help_lists_the_experiments(capsys: pytest.CaptureFixture[str]) -> None:
    from sensorimotor.experiments import EXPERIMENTS

    with pytest.raises(SystemExit) as stop:
        main(["reproduce", "--help"])
    assert stop.value.code == 0
    out = capsys.readouterr().out
    assert "--set KEY=VALUE" in out and "experiments --json" in out
    listed = out[out.index("experiments (") :]
    for name, cls in EXPERIMENTS.items():
        assert f"  {name:<14} {cls.summary}" in listed.splitlines()


def test_the_parser_does_not_import_the_experiments() -> None:
    # Only `reproduce --help` lists them: every other command starts without importing them all.
    code = "import sys, sensorimotor.cli as c; c.build_parser(); print('sensorimotor.experiments' in sys.modules)"
    run = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert run.stdout.strip() == "False"


@pytest.mark.parametrize(
    ("extra", "given", "experiment"),
    [
        (["--set", "kk=1"], "--set kk", "recognition"),
        (["--set", "C=1", "--set", "stream_bin=4"], "--set stream_bin", "recognition"),
        (["--target", "object"], "--target", "koonce"),
    ],
)
def test_an_unknown_option_is_one_line_listing_the_valid_keys(
    stored: Path, tmp_path: Path, capsys: pytest.CaptureFixture[str], extra: list[str], given: str, experiment: str
) -> None:
    from sensorimotor.experiments import get_experiment

    argv = ["reproduce", experiment, "--data", str(stored), "--out", str(tmp_path / "o"), "--quiet", *extra]
    assert main(argv) == 2
    err = _error_line(capsys)
    valid = ", ".join(get_experiment(experiment).default_config(quick=False))
    assert err.startswith(f"error: {given}: {experiment} has no option ") and f"valid keys: {valid} " in err, err
    assert not (tmp_path / "o").exists()


def test_fit_active_refuses_what_active_cannot_run(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    from sensorimotor.data.synthetic import make_synthetic_dataset

    one = save_dataset(make_synthetic_dataset(n_categories=2, behaviors=("lift",), seed=0), tmp_path / "one")
    assert main(["data", "info", str(one)]) == 0
    info = capsys.readouterr().out
    assert main(["model", "fit-active", "--data", str(one), "--out", str(tmp_path / "m")]) == 2
    err = _error_line(capsys)
    # The same requirement, in the same words, as data info's verdict for active; nothing written.
    assert "cannot run active: the dataset has one behaviour (lift)" in err and "one behaviour (lift)" in info
    assert not (tmp_path / "m").exists()


def test_names_reach_the_terminal_escaped(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    import numpy as np

    from sensorimotor.data import build_dataset

    rng = np.random.default_rng(0)
    evil = "cup\x1b]0;pwned\x07\x1b[2J\u2028x"  # retitles the window, clears the screen, breaks the line
    build_dataset(
        objects={evil: {"category": "c\x1b[31mred"}, "can": {"category": "can"}},
        streams={"torque": {"rate": 100.0, "channels": ["j1"], "units": ["N*m"]}},
        interactions=[{"object": o, "behavior": "lift", "streams": {"torque": rng.normal(size=(50, 1))}}
                      for o in (evil, "can") for _ in range(3)],
        out=tmp_path / "ds",
    )  # fmt: skip
    for extra in ([], ["--csv"]):
        assert main(["data", "objects", str(tmp_path / "ds"), *extra]) == 0
        out = capsys.readouterr().out
        assert "\x1b" not in out and "\x07" not in out and "\u2028" not in out
        assert "cup\\x1b]0;pwned\\x07\\x1b[2J\\u2028x" in out and "c\\x1b[31mred" in out
    assert main(["data", "objects", str(tmp_path / "ds"), "--json"]) == 0
    assert {r["name"] for r in json.loads(capsys.readouterr().out)} == {evil, "can"}  # JSON keeps them exact


def test_a_context_recorded_on_one_object_is_a_requirement_not_a_crash(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    import numpy as np

    from sensorimotor.data import build_dataset

    rng = np.random.default_rng(0)
    objects = {f"o{i}": {"category": f"c{i % 2}"} for i in range(6)}
    rows = [{"object": o, "behavior": b, "streams": {"torque": rng.normal(size=(50, 2))}}
            for o in objects for b in ("lift", "shake") for _ in range(3)]  # fmt: skip
    rows += [{"object": "o0", "behavior": "poke", "streams": {"torque": rng.normal(size=(50, 2))}}] * 3
    data = tmp_path / "ds"
    build_dataset(objects=objects, streams={"torque": {"rate": 100.0, "channels": ["a", "b"]}}, interactions=rows,
                  out=data)  # fmt: skip
    for argv in (["reproduce", "active", "--data", str(data), "--out", str(tmp_path / "run")],
                 ["model", "fit-active", "--data", str(data), "--out", str(tmp_path / "model")]):  # fmt: skip
        assert main(argv) == 2
        assert "context poke/torque is recorded on o0 only" in _error_line(capsys)
    assert not (tmp_path / "run").exists() and not (tmp_path / "model").exists()
    # Leaving the context out, as the error says, runs.
    assert main(["model", "fit-active", "--data", str(data), "--out", str(tmp_path / "m2"), "--behaviors", "lift,shake",
                 "--quiet"]) == 0  # fmt: skip


def test_an_ascii_terminal_gets_escapes_not_a_crash(stored: Path, tmp_path: Path) -> None:
    import os
    import subprocess
    import sys

    env = os.environ | {"PYTHONIOENCODING": "ascii"}
    argv = [sys.executable, "-m", "sensorimotor", "reproduce", "recognition", "--data", str(stored), "--out",
            str(tmp_path / "run"), "--quick", "--scheduler", "serial", "--target", "object"]  # fmt: skip
    done = subprocess.run(argv, capture_output=True, env=env, timeout=300, check=False)
    assert done.returncode == 0, done.stderr.decode(errors="replace")
    assert b"\\xb1" in done.stdout and b"wrote " in done.stdout  # the headline's +-, escaped


@pytest.mark.skipif(not Path("/dev/full").exists(), reason="no /dev/full on this system")
def test_output_to_a_full_device_is_one_line() -> None:
    import subprocess
    import sys

    with open("/dev/full", "w") as full:
        done = subprocess.run([sys.executable, "-m", "sensorimotor", "experiments"], stdout=full,
                              stderr=subprocess.PIPE, timeout=120, check=False)  # fmt: skip
    err = done.stderr.decode()
    assert done.returncode == 1 and err.count("\n") == 1, err
    assert err.startswith("error: writing the output: no space left on the device (ENOSPC)")
