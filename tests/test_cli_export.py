"""``sensorimotor data export``: each format written and imported back, its errors one line."""

from __future__ import annotations

import sys
from pathlib import Path

import numpy as np
import pytest

from sensorimotor.cli import build_parser, main
from sensorimotor.data import open_dataset, save_dataset
from sensorimotor.data.export import EXPORT_FORMATS
from sensorimotor.data.synthetic import make_synthetic_dataset


@pytest.fixture
def stored(tmp_path: Path) -> Path:
    # torque streams and audio feature vectors
    return save_dataset(make_synthetic_dataset(seed=0), tmp_path / "ds")


def _error_line(capsys: pytest.CaptureFixture[str]) -> str:
    err = capsys.readouterr().err
    lines = [ln for ln in err.splitlines() if ln.startswith("error: ")]
    assert len(lines) == 1 and "Traceback" not in err, err
    return lines[0]


@pytest.mark.parametrize(
    ("fmt", "modality", "source", "flags"),
    [
        ("features-csv", "audio", "", []),
        ("csv-wav", "torque", "manifest.csv", []),
        ("rosbag2", "torque.effort", "bag", ["--manifest", "manifest.csv", "--objects", "objects.csv"]),
    ],
)
def test_export_then_import(
    stored: Path,
    tmp_path: Path,
    capsys: pytest.CaptureFixture[str],
    fmt: str,
    modality: str,
    source: str,
    flags: list[str],
) -> None:
    if fmt == "rosbag2":
        pytest.importorskip("rosbags")
    out = tmp_path / "out"
    assert main(["data", "export", str(stored), str(out), "--format", fmt, "--quiet"]) == 0
    captured = capsys.readouterr()
    assert f"wrote {out}: 24 interactions" in captured.out and f"data import {fmt} " in captured.out
    assert "warning: " in captured.err  # the other kind (streams or features) is skipped, and said so
    paths = [str(out / f) if not f.startswith("--") else f for f in flags]
    assert main(["data", "import", fmt, str(out / source), str(tmp_path / "back"), "--quiet", *paths]) == 0
    back, original = open_dataset(tmp_path / "back"), open_dataset(stored)
    assert len(back) == 24 and modality in back.modalities
    kind = "features" if fmt == "features-csv" else "signals"
    it = back.interaction(original.records[0].id)
    name = "audio" if fmt == "features-csv" else "torque"
    got = it.features[modality] if kind == "features" else it.signals[modality].samples
    want = original.interaction(original.records[0].id)
    np.testing.assert_array_equal(got, want.features[name] if kind == "features" else want.signals[name].samples)


def test_existing_out_needs_overwrite_and_must_be_ours(
    stored: Path, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    out = tmp_path / "out"
    argv = ["data", "export", str(stored), str(out), "--format", "csv-wav", "--quiet"]
    assert main(argv) == 0
    assert main(argv) == 2
    assert "already exists (pass overwrite" in _error_line(capsys)
    assert main([*argv, "--overwrite"]) == 0
    assert main(["data", "export", str(stored), str(stored), "--format", "csv-wav", "--overwrite"]) == 2
    assert "refusing to write" in _error_line(capsys)
    theirs = tmp_path / "theirs"
    theirs.mkdir()
    (theirs / "x.txt").write_text("keep")
    assert main(["data", "export", str(stored), str(theirs), "--format", "csv-wav", "--overwrite"]) == 2
    assert "not an export of ours" in _error_line(capsys) and (theirs / "x.txt").read_text() == "keep"


def test_a_format_that_cannot_carry_the_dataset_is_one_line(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    only_features = save_dataset(make_synthetic_dataset(seed=0).select(modality="audio"), tmp_path / "f")
    assert main(["data", "export", str(only_features), str(tmp_path / "o"), "--format", "csv-wav"]) == 2
    assert "no streams for csv-wav" in _error_line(capsys)
    assert not (tmp_path / "o").exists()


def test_missing_rosbags_names_the_extra(
    stored: Path, tmp_path: Path, capsys: pytest.CaptureFixture[str], monkeypatch: pytest.MonkeyPatch
) -> None:
    monkeypatch.setitem(sys.modules, "rosbags.rosbag2", None)  # as if not installed
    assert main(["data", "export", str(stored), str(tmp_path / "o"), "--format", "rosbag2"]) == 2
    assert "sensorimotor[ros]" in _error_line(capsys)
    assert not (tmp_path / "o").exists()


def test_the_parser_offers_every_export_format(capsys: pytest.CaptureFixture[str]) -> None:
    parser = build_parser()
    for fmt in EXPORT_FORMATS:
        assert parser.parse_args(["data", "export", "D", "O", "--format", fmt]).format == fmt
    with pytest.raises(SystemExit):
        parser.parse_args(["data", "export", "D", "O", "--format", "hdf5"])
    assert "invalid choice: 'hdf5'" in capsys.readouterr().err
