"""``recognition --set folds=N``: the protocol's folds, at most N (trials dealt into N folds)."""

from __future__ import annotations

from pathlib import Path

import pyarrow.parquet as pq
import pytest

from sensorimotor.data import save_dataset
from sensorimotor.data.synthetic import make_synthetic_dataset
from sensorimotor.experiments.runner import run_experiment


@pytest.fixture(scope="module")
def dataset(tmp_path_factory: pytest.TempPathFactory) -> Path:
    ds = make_synthetic_dataset(n_categories=2, objects_per_category=2, n_trials=6, noise=1.0, seed=5)
    return save_dataset(ds, tmp_path_factory.mktemp("folds") / "ds")


def _run(dataset: Path, out: Path, **overrides: object) -> dict[str, object]:
    result = run_experiment(
        "recognition", dataset, out, scheduler="serial", show_progress=False,
        overrides={"target": "object", "C": 1.0, **overrides},
    )  # fmt: skip
    return dict(result.metrics)


def test_folds_caps_the_trial_folds(dataset: Path, tmp_path: Path) -> None:
    whole = _run(dataset, tmp_path / "whole")
    capped = _run(dataset, tmp_path / "capped", folds=3)
    assert whole["n_folds"] == 6 and capped["n_folds"] == 3
    # Each of the three folds tests on two trials: every interaction is still tested once.
    rows = {k: pq.read_table(tmp_path / k / "predictions.parquet").num_rows for k in ("whole", "capped")}
    assert rows["whole"] == rows["capped"] > 0


def test_more_folds_than_trials_is_the_protocol_itself(dataset: Path, tmp_path: Path) -> None:
    assert _run(dataset, tmp_path / "a", folds=10) == _run(dataset, tmp_path / "b")
