"""The dataset summary behind `sensorimotor data info`."""

from __future__ import annotations

import json

import numpy as np

from sensorimotor.data import Dataset, Interaction, ModalitySpec, ObjectInfo, save_dataset
from sensorimotor.data.store import open_dataset
from sensorimotor.data.summary import summarize_dataset
from sensorimotor.data.synthetic import make_synthetic_dataset


def test_summary_counts() -> None:
    ds = make_synthetic_dataset(n_categories=2, objects_per_category=3, n_trials=2)
    s = summarize_dataset(ds)
    out = s.to_json()
    assert (out["objects"], out["categories"], out["interactions"]) == (6, 2, 24)
    assert out["behaviors"] == ["lift", "shake"] and out["modalities"] == ["torque", "audio"]
    assert s.trials_per_object_context == {"2": 6 * 2 * 2}
    assert not s.missing_contexts and not s.duplicate_trials and not s.nan_arrays
    json.dumps(out)
    text = s.render()
    assert "6 in 2 categories" in text
    # Counts agree with their nouns: one channel, two behaviours, pairs by their trials.
    assert "torque: stream, 3 channels; in 2 behaviours" in text or "torque: stream, 3 channels at" in text
    assert "in 2 behaviours" in text and "behaviors)" not in text and "1 channels" not in text
    assert "(object, context) pairs by their trials: 24 pairs with 2 trials" in text


def test_summary_finds_duplicates_missing_and_nans(tmp_path) -> None:
    objs = [ObjectInfo("a", "x"), ObjectInfo("b", "x")]
    v = np.array([1.0, 2.0])
    items = [
        Interaction("a1", "a", "lift", 1, features={"f": v}),
        Interaction("a2", "a", "lift", 2, features={"f": v.copy()}),  # exact duplicate
        Interaction("a3", "a", "lift", 3, features={"f": [1.0, np.nan]}),
        Interaction("b1", "b", "lift", 1, features={"g": v}),
    ]
    ds = Dataset.from_interactions(items, objs, modalities={"f": ModalitySpec("f", dimension=2, allow_nan=True)})
    for d in (ds, open_dataset(save_dataset(ds, tmp_path / "d"))):
        s = summarize_dataset(d)
        assert [(x.object, x.trials) for x in s.duplicate_trials] == [("a", (1, 2))]
        assert s.missing_contexts == {"lift/f": ("b",), "lift/g": ("a",)}
        assert s.nan_arrays == {"lift/f": 1}
        text = s.render()
        assert "trials 1, 2" in text and "lift/f: b" in text
