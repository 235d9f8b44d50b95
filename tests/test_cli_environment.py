"""Odd environments and paths (issue 27, item 10): each is one clean line, or the run just works.

A file name that is not UTF-8, a newline in a path, a closed stdout and a working directory
deleted under the shell.
"""

from __future__ import annotations

import os
import shlex
import signal
import subprocess
import sys
from pathlib import Path

import pytest

from sensorimotor.cli import main
from sensorimotor.data import save_dataset
from sensorimotor.data.examples import example_path
from sensorimotor.data.synthetic import make_synthetic_dataset

POSIX = pytest.mark.skipif(os.name != "posix", reason="needs a POSIX shell and file names of bytes")


@pytest.fixture(scope="module")
def stored(tmp_path_factory: pytest.TempPathFactory) -> Path:
    return save_dataset(make_synthetic_dataset(seed=0), tmp_path_factory.mktemp("env") / "ds")


def _one_error_line(capsys: pytest.CaptureFixture[str]) -> str:
    err = capsys.readouterr().err
    assert err.startswith("error: ") and err.count("\n") == 1 and "Traceback" not in err, err
    return err


@POSIX
def test_a_path_that_is_not_utf8_is_refused_before_any_work(
    stored: Path, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    out = os.fsdecode(str(tmp_path).encode() + b"/latin\xe9")  # as Python hands such a name over
    argv = ["reproduce", "recognition", "--data", str(stored), "--out", out, "--scheduler", "serial", "--quiet"]
    assert main(argv) == 2
    err = _one_error_line(capsys)
    assert "latin\\udce9: is not valid UTF-8" in err, err
    assert list(tmp_path.iterdir()) == []  # no run.json, no checkpoints


def test_a_newline_in_a_path_cannot_break_the_one_line_error(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    bad = tmp_path / "two\nlines\x1b[2J"
    assert main(["data", "info", str(bad)]) == 2
    err = _one_error_line(capsys)
    assert "two\\x0alines\\x1b[2J" in err, err


@POSIX
def test_a_closed_stdout_loses_the_printing_not_the_import(tmp_path: Path) -> None:
    dest = tmp_path / "imported"
    cmd = f'"{sys.executable}" -m sensorimotor data import csv-wav "{example_path("csv-wav")}" "{dest}" >&-'
    run = subprocess.run(["bash", "-c", cmd], capture_output=True, text=True, timeout=300, check=False)
    assert run.returncode == 0, run.stderr
    assert "Traceback" not in run.stderr and "AttributeError" not in run.stderr, run.stderr
    assert (dest / "schema.json").is_file()
    info = subprocess.run(
        ["bash", "-c", f'"{sys.executable}" -m sensorimotor data info "{dest}" >&-'],
        capture_output=True, text=True, timeout=300, check=False,
    )  # fmt: skip
    assert info.returncode == 0 and info.stderr == "", info.stderr


@POSIX
def test_a_deleted_working_directory(stored: Path, tmp_path: Path) -> None:
    gone = tmp_path / "gone"

    def run_in_deleted_cwd(*args: str) -> subprocess.CompletedProcess[str]:
        gone.mkdir()
        quoted = " ".join(shlex.quote(a) for a in args)
        script = f'cd "{gone}" && rmdir "{gone}" && "{sys.executable}" -m sensorimotor {quoted}'
        return subprocess.run(["bash", "-c", script], capture_output=True, text=True, timeout=600, check=False)

    # Relative paths have nowhere to be: one line, nothing written.
    rel = run_in_deleted_cwd("reproduce", "recognition", "--data", str(stored), "--out", "runs/x", "--quiet")
    assert rel.returncode == 2 and rel.stderr.count("\n") == 1, rel.stderr
    assert "--out runs/x: a relative path, but the current directory no longer exists" in rel.stderr
    # Absolute paths work, worker processes included.
    out = tmp_path / "run"
    ok = run_in_deleted_cwd(
        "reproduce", "recognition", "--data", str(stored), "--out", str(out), "--quiet", "--workers", "2",
        "--scheduler", "processes", "--set", "target=object", "--set", 'behaviors=["lift"]',
        "--set", 'modalities=["torque"]',
    )  # fmt: skip
    assert ok.returncode == 0, ok.stderr
    assert (out / "results.json").is_file()


@POSIX
def test_ctrl_c_after_a_complete_import_does_not_change_its_status(tmp_path: Path) -> None:
    # The work is done and printed; a Ctrl-C during the interpreter's exit (emulated: sent to
    # itself right after main returns, then a moment of shutdown) killed it with status -2.
    dest = tmp_path / "imported"
    code = (
        "import os, signal, sys, time\n"
        "from sensorimotor.cli import main\n"
        f"sys.argv = ['sensorimotor', 'data', 'import', 'csv-wav', {str(example_path('csv-wav'))!r}, {str(dest)!r}]\n"
        "status = main()\n"
        "os.kill(os.getpid(), signal.SIGINT)\n"
        "time.sleep(0.5)\n"
        "sys.exit(status)\n"
    )
    # Ctrl-C as in a terminal (a test run in the background would pass SIGINT on ignored).
    run = subprocess.run(
        [sys.executable, "-c", code],
        capture_output=True,
        text=True,
        timeout=300,
        check=False,
        preexec_fn=lambda: signal.signal(signal.SIGINT, signal.SIG_DFL),
    )
    assert run.returncode == 0, (run.returncode, run.stderr[-2000:])
    assert "KeyboardInterrupt" not in run.stderr
    assert (dest / "schema.json").is_file()
