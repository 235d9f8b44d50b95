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


def test_calibration_items_are_the_same_in_every_context_and_run() -> None:
    import numpy as np

    from sensorimotor.experiments.recognition import calibration_items

    objects = np.array([f"o{i % 50}" for i in range(1000)], dtype=object)
    trials = np.arange(1000) // 50
    kept = calibration_items(objects, trials, 4)
    assert 150 < kept.sum() < 350  # about 1 in 4
    # The choice is the item's, not the row's: the same items in another order, the same answer.
    order = np.random.default_rng(0).permutation(1000)
    np.testing.assert_array_equal(calibration_items(objects[order], trials[order], 4), kept[order])
    assert calibration_items(objects, trials, 1).all()


def test_a_bounded_calibration_keeps_the_same_training_items_in_every_context(
    dataset: Path, tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    # Beyond CALIBRATION_CELLS (items x classes), a fold unit keeps the out-of-fold outputs of
    # 1 in `stride` training items, the same items in every context, so that they still fuse
    # for the fold's temperature and stacked weights; test predictions are every item's.
    import numpy as np

    from sensorimotor.experiments import recognition
    from sensorimotor.experiments.runner import CHECKPOINT_DIR, load_checkpoint

    whole = _run(dataset, tmp_path / "whole", folds=3)
    monkeypatch.setattr(recognition, "CALIBRATION_CELLS", 12)  # 24 rows x 4 objects: 1 in 8
    bounded = _run(dataset, tmp_path / "bounded", folds=3)
    assert bounded["accuracy_by_context"] == whole["accuracy_by_context"]
    assert bounded["reliability_by_context"] == whole["reliability_by_context"]
    assert np.isfinite(bounded["ece_all_behaviors"])
    units = sorted((tmp_path / "bounded" / CHECKPOINT_DIR).glob("fold1-*.npz"))
    assert len(units) > 1
    items = set()
    for path in units:
        out = load_checkpoint(tmp_path / "bounded", path.stem)
        assert out is not None and 0 < out.arrays["train_proba"].shape[0] < 16  # of 16 training rows
        items.add(tuple(zip(out.arrays["train_objects"].tolist(), out.arrays["train_trials"].tolist(), strict=True)))
    assert len(items) == 1


def test_units_come_a_fold_at_a_time_each_followed_by_its_calibration(dataset: Path) -> None:
    # A fold's calibration needs every context's unit of the fold: listed right after them,
    # it runs (and the fold's outputs are let go) before the next fold's units are made.
    from sensorimotor.data import open_dataset
    from sensorimotor.experiments.recognition import RecognitionExperiment

    exp = RecognitionExperiment()
    ds = open_dataset(dataset)
    config = exp.make_config({"target": "object", "folds": 3})
    keys = [u.key for u in exp.units(ds, config)]
    n_contexts = len(ds.contexts())
    featurise = [k for k in keys if k.startswith("features-")]
    assert keys[: len(featurise)] == featurise
    rest = keys[len(featurise):]
    assert len(rest) == 3 * (n_contexts + 1)
    for k in range(3):
        block = rest[k * (n_contexts + 1): (k + 1) * (n_contexts + 1)]
        assert all(key.startswith(f"fold{k}-") for key in block[:-1]) and block[-1] == f"calibrate-fold{k}"
