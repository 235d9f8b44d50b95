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


def test_a_context_of_streams_is_featurised_once_by_its_own_unit(
    dataset: Path, tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    # Every fold of a context of streams takes its features from one featurising unit (on any
    # backend, not once per worker); contexts of feature vectors read theirs as before.
    from sensorimotor.data import open_dataset
    from sensorimotor.errors import SensorimotorError
    from sensorimotor.experiments import recognition
    from sensorimotor.experiments.base import UnitOutput
    from sensorimotor.experiments.runner import CHECKPOINT_DIR

    calls: list[tuple[str, str]] = []
    featurise = recognition.context_features

    def counted(ds, behavior, modality, **kwargs):  # type: ignore[no-untyped-def]
        calls.append((behavior, modality))
        return featurise(ds, behavior, modality, **kwargs)

    monkeypatch.setattr(recognition, "context_features", counted)
    recognition._FEATURE_CACHE.clear()
    ds = open_dataset(dataset)
    streamed = sorted((b, m) for b, m in ds.contexts() if not ds.modality_specs[m].has_features)
    metrics = _run(dataset, tmp_path / "run", folds=3)
    assert sorted(c for c in calls if c in streamed) == streamed and metrics["n_folds"] == 3
    saved = sorted(p.name for p in (tmp_path / "run" / CHECKPOINT_DIR).glob("features-*.npz"))
    assert saved == sorted(f"features-{b}-{m}.npz" for b, m in streamed)
    b, m = streamed[0]
    other = UnitOutput({}, {"ids": featurise(ds, b, m).ids[::-1].astype(str), "X": featurise(ds, b, m).X})
    with pytest.raises(SensorimotorError, match=f"context {b}/{m}.*--fresh"):
        recognition.featurised_context(ds, b, m, other)
