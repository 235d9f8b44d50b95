"""The HTML report: one file, figures embedded, dataset strings escaped."""

from __future__ import annotations

import re
from pathlib import Path

import numpy as np

from sensorimotor.data import Dataset, DatasetInfo, Interaction, ObjectInfo, save_dataset
from sensorimotor.experiments.runner import run_experiment
from sensorimotor.report import write_report


def test_report_escapes_dataset_strings(tmp_path: Path) -> None:
    rng = np.random.default_rng(0)
    evil = "<script>alert(1)</script>"
    objects = [ObjectInfo(evil, "<b>cat</b>"), ObjectInfo("plain", "other")]
    items = [
        Interaction(f"{o.name}/{b}/{t}", o.name, b, t, features={"audio": rng.normal(size=3) + i})
        for i, o in enumerate(objects)
        for b in ("lift", "drop")
        for t in range(1, 4)
    ]
    ds = Dataset.from_interactions(items, objects, info=DatasetInfo("<img src=x onerror=alert(2)>"))
    path = save_dataset(ds, tmp_path / "ds")
    out = tmp_path / "out"
    run_experiment("recognition", path, out, scheduler="serial", overrides={"target": "object"})
    page = write_report(out).read_text()
    assert "<script>" not in page and "<img src=x" not in page and "<b>cat" not in page
    assert "&lt;img src=x onerror=alert(2)&gt;" in page
    assert page.count("data:image/png;base64,") >= 2
    assert not re.search(r"<img[^>]+src=['\"](?!data:)", page)  # no external files
    assert (out / "figures" / "accuracy_by_behavior.png").is_file()
