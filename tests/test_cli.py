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
    chunk = next(p for p in (stored / "features").rglob("*.parquet"))
    chunk.write_bytes(b"not parquet")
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
