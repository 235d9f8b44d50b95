"""Full and read-only disks (issue 27, item 9): one line naming the path and the cause, nothing left behind.

The in-process tests make the writes fail as a full disk does (``OSError(ENOSPC)`` from a write
into an open file, which carries no file name); the mounted ones use a real full and a real
read-only tmpfs where this process may mount one (root with CAP_SYS_ADMIN), else they skip.
"""

from __future__ import annotations

import errno
import subprocess
import sys
from collections.abc import Iterator
from pathlib import Path

import pytest

from sensorimotor.cli import main
from sensorimotor.data import save_dataset
from sensorimotor.data.synthetic import make_synthetic_dataset


@pytest.fixture(scope="module")
def stored(tmp_path_factory: pytest.TempPathFactory) -> Path:
    return save_dataset(make_synthetic_dataset(seed=0), tmp_path_factory.mktemp("disks") / "ds")


def _one_error_line(capsys: pytest.CaptureFixture[str]) -> str:
    err = capsys.readouterr().err
    assert err.startswith("error: ") and err.count("\n") == 1 and "Traceback" not in err, err
    assert "rerun with --debug" not in err, err  # not the internal-error line
    return err


def _full_disk(*args: object, **kwargs: object) -> None:
    raise OSError(errno.ENOSPC, "No space left on device")  # as a write() into an open file: no file name


FIT = ["--behaviors", "lift", "--modalities", "torque"]
FIT_ACTIVE = ["--behaviors", "lift,shake", "--modalities", "torque"]  # choosing needs two behaviours


@pytest.mark.parametrize(
    ("argv", "patched"),
    [
        (["model", "fit", *FIT], "sensorimotor.models.saved.atomic_open"),
        (["model", "fit-active", *FIT_ACTIVE], "sensorimotor.models.saved.atomic_open"),
        (["reproduce", "recognition", "--scheduler", "serial", "--set", "target=object", "--set",
          'behaviors=["lift"]', "--set", 'modalities=["torque"]'], "sensorimotor.experiments.runner.save_checkpoint"),
    ],
)  # fmt: skip
def test_a_full_disk_names_the_output_and_leaves_nothing(
    stored: Path,
    tmp_path: Path,
    capsys: pytest.CaptureFixture[str],
    monkeypatch: pytest.MonkeyPatch,
    argv: list[str],
    patched: str,
) -> None:
    monkeypatch.setattr(patched, _full_disk)
    out = tmp_path / "out"
    assert main([*argv, "--data", str(stored), "--out", str(out), "--quiet"]) == 1
    err = _one_error_line(capsys)
    assert err == f"error: {out}: no space left on the device (ENOSPC); free some space, or write elsewhere (--out)\n"
    assert not out.exists()  # not even an empty directory


def test_a_run_that_checkpointed_units_keeps_them_to_resume(
    stored: Path, tmp_path: Path, capsys: pytest.CaptureFixture[str], monkeypatch: pytest.MonkeyPatch
) -> None:
    from sensorimotor.experiments import runner

    real = runner.save_checkpoint
    calls: list[str] = []

    def full_after_one(out: Path, key: str, output: object) -> None:
        calls.append(key)
        if len(calls) > 1:
            _full_disk()
        real(out, key, output)  # type: ignore[arg-type]

    monkeypatch.setattr(runner, "save_checkpoint", full_after_one)
    out = tmp_path / "out"
    argv = ["reproduce", "recognition", "--data", str(stored), "--out", str(out), "--quiet", "--scheduler", "serial"]
    assert main(argv) == 1
    assert "no space left on the device" in _one_error_line(capsys)
    assert len(list((out / runner.CHECKPOINT_DIR).glob("*.npz"))) == 1  # kept: the rerun resumes from it


# -- real mounts ---------------------------------------------------------------------------
def _mount(where: Path, options: str) -> bool:
    where.mkdir()
    run = subprocess.run(["mount", "-t", "tmpfs", "-o", options, "tmpfs", str(where)], capture_output=True, check=False)
    return run.returncode == 0


@pytest.fixture
def mounts(tmp_path: Path) -> Iterator[tuple[Path, Path]]:
    if sys.platform != "linux":
        pytest.skip("tmpfs mounts are Linux's")
    full, readonly = tmp_path / "full", tmp_path / "ro"
    try:
        if not (_mount(full, "size=64k") and _mount(readonly, "ro,size=64k")):
            pytest.skip("cannot mount a tmpfs here (needs root with CAP_SYS_ADMIN)")
    except FileNotFoundError:
        pytest.skip("no mount command")
    (full / "fill").write_bytes(b"\0" * 60 * 1024)
    try:
        yield full, readonly
    finally:
        for m in (full, readonly):
            subprocess.run(["umount", str(m)], capture_output=True, check=False)


def test_real_full_and_read_only_disks(
    stored: Path, mounts: tuple[Path, Path], capsys: pytest.CaptureFixture[str]
) -> None:
    full, readonly = mounts
    for argv in (["model", "fit", *FIT], ["model", "fit-active", *FIT_ACTIVE]):
        out = full / "model"
        assert main([*argv, "--data", str(stored), "--out", str(out), "--quiet"]) == 1
        assert f"{out}: no space left on the device (ENOSPC)" in _one_error_line(capsys)
        assert sorted(p.name for p in full.iterdir()) == ["fill"]
        ro = readonly / "model"
        assert main([*argv, "--data", str(stored), "--out", str(ro), "--quiet"]) == 2
        assert f"--out {ro}: cannot create this directory (Read-only file system)" in _one_error_line(capsys)
    assert list(readonly.iterdir()) == []
