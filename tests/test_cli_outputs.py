"""Output directories: a command writes only into a new or empty directory, or one of its own kind of ours.

Issue 27, item 1: ``--out`` replaced a user's own ``results.json``, ``report.html`` and
``model.json`` and wrote into datasets. Every output directory follows the store's rule now.
"""

from __future__ import annotations

from pathlib import Path

import pytest

from sensorimotor.cli import main
from sensorimotor.data import save_dataset
from sensorimotor.data.synthetic import make_synthetic_dataset
from sensorimotor.experiments.runner import check_output_owner, run_experiment


@pytest.fixture(scope="module")
def stored(tmp_path_factory: pytest.TempPathFactory) -> Path:
    return save_dataset(make_synthetic_dataset(seed=0), tmp_path_factory.mktemp("outs") / "ds")


def _users_files(root: Path, names: tuple[str, ...]) -> dict[str, bytes]:
    root.mkdir(parents=True)
    files = {name: f"the user's own {name}\n".encode() for name in names}
    for name, content in files.items():
        (root / name).write_bytes(content)
    return files


def _one_error_line(capsys: pytest.CaptureFixture[str]) -> str:
    err = capsys.readouterr().err
    assert err.startswith("error: ") and err.count("\n") == 1 and "Traceback" not in err, err
    return err


def _snapshot(root: Path) -> dict[str, bytes]:
    return {str(p.relative_to(root)): p.read_bytes() for p in sorted(root.rglob("*")) if p.is_file()}


@pytest.mark.parametrize(
    ("argv", "names"),
    [
        (["reproduce", "recognition", "--scheduler", "serial"], ("results.json", "report.html")),
        (["demo"], ("results.json", "report.html")),
        (["model", "fit"], ("model.json", "arrays.npz")),
        (["model", "fit-active"], ("model.json",)),
        (["benchmark"], ("results.json", "leaderboard.csv")),
    ],
)
def test_a_directory_of_someone_elses_files_is_refused_and_kept(
    stored: Path, tmp_path: Path, capsys: pytest.CaptureFixture[str], argv: list[str], names: tuple[str, ...]
) -> None:
    out = tmp_path / "mine"
    files = _users_files(out, names)
    data = [] if argv[0] == "demo" else ["--data", str(stored)]
    cache = ["--cache", str(tmp_path / "cache")] if argv[0] == "demo" else []
    assert main([*argv, *data, *cache, "--out", str(out), "--quiet"]) == 2
    err = _one_error_line(capsys)
    assert f"--out {out}: holds files that are not a " in err and "use a new or empty directory" in err, err
    assert _snapshot(out) == files  # nothing replaced, nothing added
    assert not (tmp_path / "cache").exists()  # refused before any work


@pytest.mark.parametrize(
    "argv",
    [["reproduce", "recognition", "--scheduler", "serial"], ["model", "fit"], ["model", "fit-active"], ["benchmark"]],
)
def test_a_dataset_is_never_an_output_directory(
    stored: Path, capsys: pytest.CaptureFixture[str], argv: list[str]
) -> None:
    before = _snapshot(stored)
    assert main([*argv, "--data", str(stored), "--out", str(stored), "--quiet"]) == 2
    err = _one_error_line(capsys)
    assert f"--out {stored}: is a dataset; a " in err, err
    assert _snapshot(stored) == before


def test_a_run_of_ours_and_an_empty_directory_are_written(stored: Path, tmp_path: Path) -> None:
    empty = tmp_path / "empty"
    empty.mkdir()
    overrides = {"target": "object", "behaviors": ["lift"], "modalities": ["torque"]}
    first = run_experiment("recognition", stored, empty, overrides=overrides, scheduler="serial", show_progress=False)
    again = run_experiment("recognition", stored, empty, overrides=overrides, scheduler="serial", show_progress=False)
    assert again.timing.units_resumed == again.timing.units and again.metrics == first.metrics
    check_output_owner(empty, "run")  # a run of ours
    with pytest.raises(Exception, match="not a saved model of ours"):
        check_output_owner(empty, "model")  # but not a model


def test_a_saved_model_of_ours_is_replaced(stored: Path, tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    model = tmp_path / "model"
    argv = ["model", "fit", "--data", str(stored), "--behaviors", "lift", "--modalities", "torque"]
    assert main([*argv, "--out", str(model)]) == 0
    assert main([*argv, "--out", str(model)]) == 0  # ours: written again
    capsys.readouterr()
    assert main(["reproduce", "recognition", "--data", str(stored), "--out", str(model), "--quiet"]) == 2
    assert "holds files that are not a run of ours (no run.json of ours)" in _one_error_line(capsys)


def test_a_marker_that_only_looks_like_ours_is_not_ours(tmp_path: Path) -> None:
    out = tmp_path / "x"
    out.mkdir()
    for content in ('{"experiment": 3, "config": {}}', "[1, 2]", "not json", '{"config": {}}'):
        (out / "run.json").write_text(content)
        with pytest.raises(Exception, match="not a run of ours"):
            check_output_owner(out, "run")
    (out / "run.json").unlink()
    (out / "run.json").symlink_to(tmp_path / "elsewhere.json")
    (tmp_path / "elsewhere.json").write_text('{"experiment": "recognition", "config": {}}')
    with pytest.raises(Exception, match="not a run of ours"):
        check_output_owner(out, "run")  # a link is not a file of ours
