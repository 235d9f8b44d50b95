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


def test_example_imports_offline(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    for fmt in ("csv-wav", "features-csv"):
        assert main(["data", "example", str(tmp_path / fmt), "--format", fmt]) == 0
        out = capsys.readouterr().out
        assert "valid" in out and "INVALID" not in out
        assert main(["data", "validate", str(tmp_path / fmt)]) == 0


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
    assert "accuracy_all_behaviors" in capsys.readouterr().out
    results = json.loads((out / "results.json").read_text())
    assert results["config"]["seed"] == 3 and results["config"]["quick"] is True
    assert (out / "report.html").is_file() and (out / "predictions.parquet").is_file()
    assert main([*argv, "--set", "C=0.5"]) == 2  # a different config in the same --out
    assert "--fresh" in capsys.readouterr().err
