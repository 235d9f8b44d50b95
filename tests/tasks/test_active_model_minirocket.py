"""``ActiveModel`` with MiniRocket features: each context's featurizer saved as arrays + JSON and restored."""

from __future__ import annotations

import json
from collections.abc import Callable
from pathlib import Path
from typing import Any

import numpy as np
import pytest

from sensorimotor.cli import main
from sensorimotor.data import Dataset
from sensorimotor.data.store import save_dataset
from sensorimotor.data.synthetic import make_synthetic_dataset
from sensorimotor.errors import DataFormatError, InvalidOptionError
from sensorimotor.tasks import context_models
from sensorimotor.tasks.active import StopRule
from sensorimotor.tasks.active_model import ActiveModel, explore_object

KEY = "ctx/lift/torque/featurizer"


@pytest.fixture(scope="module")
def dataset() -> Dataset:
    return make_synthetic_dataset(features=False, n_categories=2, objects_per_category=2, n_trials=3, seed=3)


@pytest.fixture(scope="module")
def model(dataset: Dataset) -> ActiveModel:
    pytest.importorskip("sktime", reason="MiniRocket needs the peers extra (sktime)")
    with pytest.MonkeyPatch.context() as m:  # 84 kernels (the fewest) keep the classifiers fast
        m.setattr(context_models, "MINIROCKET_PARAMS", {"num_kernels": 84, "level_bins": 1})
        return ActiveModel.fit(dataset, features="minirocket", seed=2)


@pytest.fixture(scope="module")
def saved(model: ActiveModel, tmp_path_factory: pytest.TempPathFactory) -> Path:
    return model.save(tmp_path_factory.mktemp("model") / "m")


def _streams(dataset: Dataset, behavior: str, trial: int) -> list[dict[str, np.ndarray]]:
    return [{m: np.asarray(s.samples) for m, s in dataset.interaction(f"{o}/{behavior}/{trial}").signals.items()}
            for o in sorted(dataset.object_names)]  # fmt: skip


def test_the_featurizers_round_trip_with_identical_logliks(model: ActiveModel, saved: Path, dataset: Dataset) -> None:
    assert model.features == "minirocket"
    assert all(c.featurizer is not None and c.featurizer.n_features_out_ == c.mean.shape[0] == 84 + 3
               for c in model.contexts)  # fmt: skip
    meta = json.loads((saved / "model.json").read_text())
    assert meta["features"] == "minirocket" and meta["contexts"][0]["featurizer"]["n_features"] == 87
    with np.load(saved / "arrays.npz", allow_pickle=False) as z:
        assert f"{KEY}/biases" in z.files
    loaded = ActiveModel.load(saved)
    assert loaded.features == "minirocket"
    for b in model.behaviors:
        for streams in _streams(dataset, b, 2):
            np.testing.assert_array_equal(loaded.loglik(b, streams), model.loglik(b, streams))
    # explore works unchanged on it: streams in, an answer out
    obj = sorted(dataset.object_names)[0]

    def perform(behavior: str) -> dict[str, np.ndarray]:
        return {m: np.asarray(s.samples) for m, s in dataset.interaction(f"{obj}/{behavior}/1").signals.items()}

    run = explore_object(loaded, perform, policy="info-gain-per-cost", rule=StopRule(0.99, 0.0, float("inf")), seed=0)
    assert 0 <= run.answer < len(model.classes) and run.steps


def test_fit_active_takes_the_features_flag(
    dataset: Dataset, tmp_path: Path, monkeypatch: pytest.MonkeyPatch, capsys: pytest.CaptureFixture[str]
) -> None:
    pytest.importorskip("sktime", reason="MiniRocket needs the peers extra (sktime)")
    monkeypatch.setattr(context_models, "MINIROCKET_PARAMS", {"num_kernels": 84, "level_bins": 1})
    data = save_dataset(dataset, tmp_path / "ds")
    args = ["model", "fit-active", "--data", str(data), "--out", str(tmp_path / "m"), "--quiet"]
    assert main([*args, "--features", "minirocket"]) == 0
    assert ActiveModel.load(tmp_path / "m").features == "minirocket"
    capsys.readouterr()


def _copy(saved: Path, tmp_path: Path) -> tuple[Path, dict[str, Any], dict[str, np.ndarray]]:
    d = tmp_path / "m"
    d.mkdir()
    with np.load(saved / "arrays.npz", allow_pickle=False) as z:
        arrays = {k: z[k] for k in z.files}
    return d, json.loads((saved / "model.json").read_text()), arrays


def _write(d: Path, meta: dict[str, Any], arrays: dict[str, np.ndarray]) -> None:
    (d / "model.json").write_text(json.dumps(meta))
    np.savez(d / "arrays.npz", **arrays)


def _drop(arrays: dict[str, np.ndarray], key: str) -> None:
    del arrays[key]


DAMAGES: list[tuple[Callable[[dict[str, Any], dict[str, np.ndarray]], None], str]] = [
    (lambda meta, a: meta["contexts"][0]["featurizer"].update(length=8),
     r"model\.json: contexts \(lift/torque\)\.featurizer\.length: "),
    (lambda meta, a: meta["contexts"][0]["featurizer"].update(format="other"),
     r"model\.json: contexts \(lift/torque\)\.featurizer\.format: "),
    (lambda meta, a: meta["contexts"][0]["featurizer"].update(rate=None),
     r"model\.json: contexts \(lift/torque\)\.featurizer\.rate: "),
    (lambda meta, a: meta["contexts"][0].update(featurizer=[]),
     r"model\.json: contexts \(lift/torque\)\.featurizer: "),
    (lambda meta, a: _drop(a, f"{KEY}/biases"), r"arrays\.npz: ctx/lift/torque/featurizer/biases: "),
    (lambda meta, a: a.update({f"{KEY}/biases": a[f"{KEY}/biases"].astype(np.float64)}),
     r"arrays\.npz: ctx/lift/torque/featurizer/biases: "),
    (lambda meta, a: a.update({f"{KEY}/channel_indices": a[f"{KEY}/channel_indices"] + 9}),
     r"arrays\.npz: ctx/lift/torque/featurizer/channel_indices: "),
]  # fmt: skip


@pytest.mark.parametrize(("damage", "match"), DAMAGES)
def test_a_damaged_featurizer_is_refused_naming_the_file_and_key(
    saved: Path, tmp_path: Path, damage: Callable[..., None], match: str
) -> None:
    d, meta, arrays = _copy(saved, tmp_path)
    damage(meta, arrays)
    _write(d, meta, arrays)
    with pytest.raises(DataFormatError, match=f"^{d}/{match}") as info:
        ActiveModel.load(d)
    assert "\n" not in str(info.value)


def test_a_model_without_featurizers_still_loads(saved: Path, tmp_path: Path, dataset: Dataset) -> None:
    binned = ActiveModel.fit(dataset, seed=2)
    assert binned.features == "binned" and all(c.featurizer is None for c in binned.contexts)
    d, meta, arrays = _copy(binned.save(tmp_path / "b"), tmp_path)
    del meta["features"]  # as saved before MiniRocket
    _write(d, meta, arrays)
    loaded = ActiveModel.load(d)
    assert loaded.features == "binned" and all(c.featurizer is None for c in loaded.contexts)
    streams = _streams(dataset, "lift", 1)[0]
    np.testing.assert_array_equal(loaded.loglik("lift", streams), binned.loglik("lift", streams))
    with pytest.raises(InvalidOptionError, match="features"):
        ActiveModel.fit(dataset, features="rocket")
