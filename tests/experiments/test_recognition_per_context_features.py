"""A features-csv directory whose modalities have a number of features per behaviour, end to end.

Import it, describe it, and reproduce ``recognition`` on it from the command line: one model
per context, so each context's own feature space is enough, and the results keep the real
modality names.
"""

from __future__ import annotations

import json
from collections.abc import Callable
from pathlib import Path

import numpy as np
import pytest

from sensorimotor.cli import main

#: (behaviour, modality) -> number of features: a feature set reduced per context.
WIDTHS = {("crush", "audio"): 24, ("grasp", "audio"): 9, ("crush", "haptic"): 5, ("grasp", "haptic"): 7}


def _write_source(src: Path, *, n_objects: int = 6, n_trials: int = 3, seed: int = 0) -> Path:
    """Objects of three categories, each a cloud of trials around its own centre in every context."""
    rng = np.random.default_rng(seed)
    src.mkdir()
    names = [f"obj{i}" for i in range(n_objects)]
    rows = "".join(f"{o},cat{i % 3}\n" for i, o in enumerate(names))
    (src / "objects.csv").write_text("name,category\n" + rows)
    for (b, m), d in WIDTHS.items():
        centres = 3.0 * rng.normal(size=(n_objects, d))
        lines = ["object,trial," + ",".join(f"{m}_{b}_{j}" for j in range(d))]
        for i, o in enumerate(names):
            for t in range(1, n_trials + 1):
                v = centres[i] + rng.normal(size=d)
                lines.append(f"{o},{t}," + ",".join(f"{x:.5f}" for x in v))
        (src / f"{b}_{m}.csv").write_text("\n".join(lines) + "\n")
    return src


def test_import_info_and_recognition(
    tmp_path: Path, capsys: pytest.CaptureFixture[str], report_pieces_check: Callable[..., None]
) -> None:
    src = _write_source(tmp_path / "src")
    data = tmp_path / "data"
    assert main(["data", "import", "features-csv", str(src), str(data), "--quiet"]) == 0
    capsys.readouterr()
    assert main(["data", "info", str(data)]) == 0
    text = capsys.readouterr().out
    assert "audio: features, 24-D features in crush, 9-D in grasp" in text
    assert "haptic: features, 5-D features in crush, 7-D in grasp" in text
    assert main(["data", "info", str(data), "--json"]) == 0
    details = {m["name"]: m for m in json.loads(capsys.readouterr().out)["modality_details"]}
    assert details["audio"]["dimensions"] == {"crush": 24, "grasp": 9} and details["audio"]["dimension"] is None
    assert main(["data", "validate", str(data)]) == 0
    capsys.readouterr()

    out = tmp_path / "run"
    argv = ["reproduce", "recognition", "--data", str(data), "--out", str(out)]
    assert main([*argv, "--scheduler", "serial", "--target", "object"]) == 0
    metrics = json.loads((out / "results.json").read_text())["metrics"]
    by_context = metrics["accuracy_by_context"]
    # Per-modality results under the real modality names, one per (behaviour, modality).
    assert sorted(by_context) == ["crush/audio", "crush/haptic", "grasp/audio", "grasp/haptic"]
    assert sorted(metrics["accuracy_by_behavior"]) == ["crush", "grasp"]
    # Well-separated objects: every context and the fusion recognise them far above chance (1/6).
    assert min(v["mean"] for v in by_context.values()) > 0.6
    assert metrics["accuracy_all_behaviors"]["mean"] > 0.9
    assert (out / "report.html").is_file()
    report_pieces_check(out)
