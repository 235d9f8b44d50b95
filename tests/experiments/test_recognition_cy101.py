"""The recognition experiment on the real CY101 features (quick configuration)."""

from __future__ import annotations

from collections.abc import Callable
from pathlib import Path
from typing import Any

import numpy as np
import pytest

from sensorimotor.data.importers import import_dataset
from sensorimotor.experiments.runner import run_experiment
from sensorimotor.report import write_report


@pytest.mark.realdata
def test_category_recognition_quick(
    shared_data: Path,
    tmp_path: Path,
    headline_check: Callable[..., list[Any]],
    report_pieces_check: Callable[..., None],
) -> None:
    data = import_dataset("cy101-bins", shared_data / "cy101-tatiya-bins", tmp_path / "cy101")
    r = run_experiment("recognition", data, tmp_path / "out", quick=True, workers=2)
    m = r.metrics
    (head,) = headline_check(tmp_path / "out")
    report_pieces_check(tmp_path / "out")
    assert head.rows[0][0] == "stacked (reported)"
    # Three behaviours x four modalities x five object folds, and each fold's calibration.
    assert r.timing.units == 3 * 4 * 5 + 5
    assert m["n_classes"] == 20 and m["n_folds"] == 5
    for b, spread in m["accuracy_by_behavior"].items():
        singles = [v["mean"] for c, v in m["accuracy_by_context"].items() if c.startswith(f"{b}/")]
        # Fusing a behaviour's modalities beats its average single modality, far above chance (5%).
        assert spread["mean"] > np.mean(singles) > 0.2
    assert m["accuracy_all_behaviors"]["mean"] > max(v["mean"] for v in m["accuracy_by_behavior"].values())
    assert "Sinapov et al. 2014" in write_report(tmp_path / "out").read_text()


def test_the_typed_configuration_keeps_the_options() -> None:
    from sensorimotor.errors import InvalidOptionError, SensorimotorError
    from sensorimotor.experiments.recognition import RecognitionConfig, RecognitionExperiment

    exp = RecognitionExperiment()
    assert exp.default_config(quick=False) == {
        "target": "category",
        "classifier": "logreg",
        "folds": None,
        "C": "auto",
        "k": "auto",
        "calibration": "temperature",
        "fusion": "stacked",
        "behaviors": None,
        "modalities": None,
        "max_behaviors": None,
        "stream_bins": 10,
        "features": "binned",
    }
    assert exp.default_config(quick=True) == dict(exp.default_config(quick=False), max_behaviors=3)
    config = exp.make_config({"classifier": "knn", "k": 5}, quick=True, seed=2)
    assert isinstance(config, RecognitionConfig)
    assert (config.classifier, config.k, config.max_behaviors, config.seed, config.quick) == ("knn", 5, 3, 2, True)
    with pytest.raises(InvalidOptionError, match="stream_bins"):
        exp.make_config({"stream_bin": 4})
    with pytest.raises(SensorimotorError, match="fusion"):
        exp.make_config({"fusion": "max"})
