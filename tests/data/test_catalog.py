"""data objects: every object with its category, properties and trials per context."""

from __future__ import annotations

import csv
import io
import json
from pathlib import Path

import numpy as np
import pytest

from sensorimotor.cli import main
from sensorimotor.data import build_dataset
from sensorimotor.data.catalog import contexts_of, object_rows, rows_to_csv, rows_to_text


@pytest.fixture
def stored(tmp_path: Path) -> Path:
    rng = np.random.default_rng(1)
    objects = {
        "cup": {"category": "cup", "weight": 210.0, "material": "ceramic"},
        "can": {"category": "can", "weight": 15.5},
        "unused": {"category": "can", "weight": 1.0},
    }
    items = [
        {"object": "cup", "behavior": "lift", "streams": {"torque": rng.normal(size=(9, 2))}},
        {"object": "cup", "behavior": "lift", "streams": {"torque": rng.normal(size=(9, 2))}},
        {"object": "cup", "behavior": "shake", "features": {"audio": rng.normal(size=3)}},
        {"object": "can", "behavior": "lift", "features": {"audio": rng.normal(size=3)}},
    ]
    units = {"weight": "g"}
    build_dataset(objects, items, streams={"torque": {"rate": 50.0}}, property_units=units, out=tmp_path / "d")
    return tmp_path / "d"


def test_rows_count_trials_per_context(stored: Path) -> None:
    from sensorimotor.data import open_dataset

    ds = open_dataset(stored)
    assert contexts_of(ds) == [("lift", "torque"), ("lift", "audio"), ("shake", "audio")]
    rows = {r.name: r for r in object_rows(ds)}
    assert list(rows) == ["can", "cup", "unused"]
    assert dict(rows["cup"].trials) == {("lift", "torque"): 2, ("lift", "audio"): 0, ("shake", "audio"): 1}
    assert dict(rows["can"].trials) == {("lift", "torque"): 0, ("lift", "audio"): 1, ("shake", "audio"): 0}
    assert rows["unused"].n_interactions == 0 and rows["cup"].category == "cup"
    text = rows_to_text(list(rows.values()), ds)
    assert "lift/torque" in text and text.rstrip().endswith("3 objects, 3 contexts")
    table = list(csv.reader(io.StringIO(rows_to_csv(list(rows.values()), ds))))
    assert table[0] == ["name", "category", "weight [g]", "material", "lift/torque", "lift/audio", "shake/audio"]
    assert table[2] == ["cup", "cup", "210", "ceramic", "2", "0", "1"] and table[1][3] == ""


def test_cli_json_csv_and_text(stored: Path, capsys: pytest.CaptureFixture[str]) -> None:
    assert main(["data", "objects", str(stored), "--json"]) == 0
    out = json.loads(capsys.readouterr().out)
    assert [o["name"] for o in out] == ["can", "cup", "unused"]
    assert out[1]["properties"] == {"weight": {"value": 210.0, "unit": "g"}, "material": "ceramic"}
    assert out[1]["trials"] == {"lift/torque": 2, "lift/audio": 0, "shake/audio": 1}
    assert main(["data", "objects", str(stored), "--csv"]) == 0
    assert capsys.readouterr().out.startswith("name,category,weight [g],material,lift/torque")
    assert main(["data", "objects", str(stored)]) == 0
    assert "unused" in capsys.readouterr().out


def test_cli_refuses_a_missing_dataset(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    assert main(["data", "objects", str(tmp_path / "nope")]) != 0
    err = capsys.readouterr().err.strip()
    assert "nope" in err and len(err.splitlines()) == 1
