"""``recognition`` and ``active`` with ``features=minirocket``: per-fold featurizers fitted on training rows only."""

from __future__ import annotations

import sys
from pathlib import Path
from typing import Any

import numpy as np
import pytest

from sensorimotor.data import Dataset
from sensorimotor.data.records import Interaction, Signal
from sensorimotor.data.store import save_dataset
from sensorimotor.data.synthetic import make_synthetic_dataset
from sensorimotor.errors import InvalidOptionError
from sensorimotor.experiments.base import EXPERIMENTS, Unit
from sensorimotor.experiments.runner import run_experiment
from sensorimotor.optional import MissingExtraError
from sensorimotor.tasks.active import POLICIES
from sensorimotor.tasks.context_models import fold_rows, protocol_splitter

# 84 kernels (MiniRocket's fewest) keep the classifiers fast; the path is the same (tests/conftest.py).
pytestmark = pytest.mark.usefixtures("few_minirocket_kernels")


def _dataset(seed: int = 1) -> Dataset:
    return make_synthetic_dataset(features=False, n_categories=2, objects_per_category=2, n_trials=3, seed=seed)


@pytest.fixture(scope="module")
def stored(tmp_path_factory: pytest.TempPathFactory) -> Path:
    return save_dataset(_dataset(), tmp_path_factory.mktemp("minirocket") / "ds")


@pytest.mark.parametrize("name", ["recognition", "active"])
def test_a_bad_features_value_is_refused(name: str) -> None:
    with pytest.raises(InvalidOptionError, match="features='rocket' is not one of: 'binned', 'minirocket'"):
        EXPERIMENTS[name]().make_config({"features": "rocket"})


@pytest.mark.parametrize("name", ["recognition", "active"])
def test_a_missing_sktime_is_a_one_line_error_before_any_work(
    name: str, stored: Path, tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    monkeypatch.setitem(sys.modules, "sktime", None)
    with pytest.raises(MissingExtraError, match=r"sensorimotor\[peers\]") as info:
        run_experiment(name, stored, tmp_path / "r", overrides={"features": "minirocket"}, scheduler="serial",
                       show_progress=False)  # fmt: skip
    assert "\n" not in str(info.value) and not (tmp_path / "r").exists()


def test_recognition_with_minirocket_runs(sktime: Any, stored: Path, tmp_path: Path) -> None:
    r = run_experiment("recognition", stored, tmp_path / "r", overrides={"target": "object", "features": "minirocket"},
                       scheduler="serial", show_progress=False)  # fmt: skip
    m = r.metrics
    assert m["n_folds"] == 3 and 0.0 <= m["accuracy_all_behaviors"]["mean"] <= 1.0
    assert set(m["accuracy_by_context"]) == {"lift/torque", "shake/torque"}
    assert any("MiniRocket" in d for d in r.deviations)


def _scrambled(ds: Dataset, rows: set[tuple[str, str, int]]) -> Dataset:
    """``ds`` with the torque streams of the (object, behaviour, trial) ``rows`` replaced by noise."""
    rng = np.random.default_rng(5)
    out = []
    for r in ds.records:
        it = ds.interaction(r.id)
        if (it.object, it.behavior, it.trial) in rows:
            s = it.signals["torque"]
            noise = rng.normal(scale=50.0, size=np.shape(s.samples))
            it = Interaction(it.id, it.object, it.behavior, it.trial, {"torque": Signal(noise, s.rate, s.channels,
                             s.units)}, dict(it.features))  # fmt: skip
        out.append(it)
    return Dataset.from_interactions(out, ds.objects.values(), info=ds.info)


def test_recognition_featurizers_never_see_the_test_rows(sktime: Any) -> None:
    exp = EXPERIMENTS["recognition"]()
    config = exp.make_config({"target": "object", "features": "minirocket"})
    ds = _dataset()
    data = ds.context("lift", "torque", kind="labels")
    _, test = fold_rows(data, protocol_splitter("object"), 1)
    held = {(str(o), "lift", int(t)) for o, t in zip(data.objects[test], data.trials[test], strict=True)}
    other = _scrambled(ds, held)
    unit = Unit("fold1-lift-torque", {"fold": 1, "behavior": "lift", "modality": "torque"})
    a, b = (exp.run_unit(d, config, unit, 11, {}) for d in (ds, other))
    # The training part's outputs (the reliability, the inner folds' probabilities) are the same:
    # neither the featurizer nor the classifiers saw the test rows. Only their predictions change.
    assert a.values["reliability"] == b.values["reliability"] and a.values["selected"] == b.values["selected"]
    np.testing.assert_array_equal(a.arrays["train_proba"], b.arrays["train_proba"])
    assert not np.array_equal(a.arrays["proba"], b.arrays["proba"])


def test_active_with_minirocket_runs(sktime: Any, stored: Path, tmp_path: Path) -> None:
    r = run_experiment("active", stored, tmp_path / "r", overrides={"features": "minirocket", "random_repeats": 2},
                       scheduler="serial", show_progress=False)  # fmt: skip
    m = r.metrics
    assert m["mode"] == "recorded" and set(m["accuracy_at_stop"]) == set(POLICIES) and m["n_folds"] == 3
    assert any("MiniRocket" in d for d in r.deviations)
