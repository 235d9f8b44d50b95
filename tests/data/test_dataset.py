"""Dataset selection, contexts and arrays for learning."""

from __future__ import annotations

import numpy as np
import pytest

from sensorimotor.data import Dataset, DatasetInfo, Interaction, ObjectInfo, Quantity, Signal
from sensorimotor.data.synthetic import make_synthetic_dataset
from sensorimotor.errors import DataFormatError, InvalidOptionError, SensorimotorError


def test_counts_and_contexts() -> None:
    ds = make_synthetic_dataset(n_categories=3, objects_per_category=2, behaviors=("lift", "drop"), n_trials=4)
    assert len(ds) == 3 * 2 * 2 * 4
    assert ds.categories == ("c0", "c1", "c2")
    assert ds.behaviors == ("lift", "drop")
    assert ds.modalities == ("torque", "audio")
    assert ds.contexts() == [("lift", "torque"), ("lift", "audio"), ("drop", "torque"), ("drop", "audio")]


def test_context_arrays_line_up_with_labels() -> None:
    ds = make_synthetic_dataset(n_features=5, n_trials=3)
    c = ds.context("shake", "audio")
    assert c.X is not None and c.X.shape == (len(c), 5)
    for i, iid in enumerate(c.ids):
        it = ds.interaction(iid)
        np.testing.assert_array_equal(c.X[i], it.features["audio"])
        assert (c.objects[i], c.trials[i]) == (it.object, it.trial)
        assert c.categories[i] == ds.objects[it.object].category
    assert list(c.labels("category")) == list(c.categories)
    s = ds.context("shake", "torque")
    assert s.streams is not None and all(x.shape == (20, 3) for x in s.streams)
    with pytest.raises(InvalidOptionError, match="target"):
        c.labels("colour")  # type: ignore[arg-type]


def test_select() -> None:
    ds = make_synthetic_dataset(n_trials=3)
    sub = ds.select(behavior="lift", modality="audio", trial=[1, 2])
    assert sub.behaviors == ("lift",)
    assert sub.modalities == ("audio",)
    assert {r.trial for r in sub.records} == {1, 2}
    assert all(not r.signal_modalities for r in sub.records)
    by_cat = ds.select(category="c1")
    assert set(by_cat.object_names) == {"c1_o0", "c1_o1"}
    assert len(ds.select(object=["c0_o0"])) == 2 * 3
    with pytest.raises(InvalidOptionError, match="not one of"):
        ds.select(behavior="juggle")


def test_context_errors() -> None:
    ds = make_synthetic_dataset(features=False)
    with pytest.raises(InvalidOptionError, match="context"):
        ds.context("lift", "audio")
    with pytest.raises(SensorimotorError, match="no features"):
        ds.context("lift", "torque", kind="features")
    with pytest.raises(SensorimotorError, match="no interaction"):
        ds.interaction("nope")


def test_records_validate_their_input() -> None:
    with pytest.raises(DataFormatError, match="channel names"):
        Signal(np.zeros((4, 2)), 100, ("a",), ("V", "V"))
    with pytest.raises(DataFormatError, match="positive sample rate"):
        Signal(np.zeros((4, 1)), 0, ("a",), ("V",))
    with pytest.raises(DataFormatError, match="numeric"):
        Signal(np.array([["x"]]), 1, ("a",), ("V",))
    with pytest.raises(DataFormatError, match="at least one"):
        Interaction("i", "o", "lift", 1)
    with pytest.raises(DataFormatError, match="letters, digits"):
        Interaction("i", "o", "lift off", 1, features={"a": [1.0]})
    with pytest.raises(DataFormatError, match="integer trial"):
        Interaction("i", "o", "lift", 1.5, features={"a": [1.0]})  # type: ignore[arg-type]
    with pytest.raises(DataFormatError, match="1-D"):
        Interaction("i", "o", "lift", 1, features={"a": np.zeros((2, 2))})


def test_from_interactions_checks_consistency() -> None:
    objs = [ObjectInfo("a", "x", {"weight": Quantity(1, "g")}), ObjectInfo("b", "x", {"weight": Quantity(2, "kg")})]
    with pytest.raises(DataFormatError, match="expected unit 'g'"):
        Dataset.from_interactions([], objs)
    with pytest.raises(DataFormatError, match="unique object names"):
        Dataset.from_interactions([], [ObjectInfo("a", "x"), ObjectInfo("a", "y")])
    one = [ObjectInfo("a", "x")]
    items = [
        Interaction("1", "a", "lift", 1, features={"f": [1.0, 2.0]}),
        Interaction("2", "a", "lift", 2, features={"f": [1.0]}),
    ]
    with pytest.raises(DataFormatError, match="expected 2 features, got 1"):
        Dataset.from_interactions(items, one)


def test_arrays_are_read_only() -> None:
    ds = make_synthetic_dataset()
    it = next(iter(ds))
    with pytest.raises(ValueError):
        it.features["audio"][0] = 1.0
    with pytest.raises(ValueError):
        it.signals["torque"].samples[0, 0] = 1.0


def test_property_values() -> None:
    ds = make_synthetic_dataset()
    weights = ds.property_values("weight")
    assert set(weights) == set(ds.objects)
    assert all(isinstance(v, float) for v in weights.values())
    assert ds.objects["c0_o1"].number("weight") == weights["c0_o1"]
    with pytest.raises(InvalidOptionError):
        ds.property_values("colour")


def test_synthetic_is_seeded() -> None:
    a = make_synthetic_dataset(seed=5).context("lift", "audio").X
    b = make_synthetic_dataset(seed=5).context("lift", "audio").X
    c = make_synthetic_dataset(seed=6).context("lift", "audio").X
    np.testing.assert_array_equal(a, b)
    assert not np.array_equal(a, c)


def test_repr_and_info() -> None:
    ds = make_synthetic_dataset()
    assert "synthetic" in repr(ds)
    assert isinstance(ds.info, DatasetInfo)


def test_context_labels_without_arrays() -> None:
    ds = make_synthetic_dataset()
    full = ds.context("lift", "torque")
    index = ds.context("lift", "torque", kind="labels")
    assert index.X is None and index.streams is None
    assert list(index.ids) == list(full.ids) and list(index.trials) == list(full.trials)


def test_the_index_answers_as_a_walk_over_the_records_does() -> None:
    # contexts, modalities, object names and each context's rows come from an index made once;
    # they must be what walking every record gives, for a selection too.
    full = make_synthetic_dataset(n_categories=3, objects_per_category=2, behaviors=("lift", "shake", "drop"), seed=1)
    some = full.select(object=["c0_o0", "c2_o1"], behavior=["shake", "drop"])
    for ds in (full, some, full.select(modality="torque")):
        recs = ds.records
        present = {(r.behavior, m) for r in recs for m in r.modalities}
        assert ds.contexts() == [(b, m) for b in ds.behaviors for m in ds.modality_specs if (b, m) in present]
        assert ds.modalities == tuple(m for m in ds.modality_specs if any(m in r.modalities for r in recs))
        assert ds.object_names == tuple(o for o in ds.objects if any(r.object == o for r in recs))
        for b, m in ds.contexts():
            features = [r.id for r in recs if r.behavior == b and m in r.feature_modalities]
            streams = [r.id for r in recs if r.behavior == b and m in r.signal_modalities]
            assert list(ds.context(b, m, kind="labels").ids) == (features or streams)


def test_streams_are_read_when_indexed() -> None:
    ds = make_synthetic_dataset(n_trials=2, seed=6)
    reads: list[str] = []
    load = ds._source.load_signal

    def counted(interaction_id: str, modality: str) -> Signal:
        reads.append(interaction_id)
        return load(interaction_id, modality)

    ds._source.load_signal = counted  # type: ignore[method-assign]
    lazy = ds.streams("lift", "torque")
    assert reads == []
    eager = ds.context("lift", "torque", kind="streams")
    assert len(lazy) == len(eager) == len(reads) > 2 and lazy[1:].__len__() == len(eager) - 1
    reads.clear()
    for a, b in zip(lazy, eager.streams or [], strict=True):
        np.testing.assert_array_equal(a, b)
    assert reads == list(eager.ids)
    np.testing.assert_array_equal(lazy[1:][0], eager.streams[1])
    with pytest.raises(InvalidOptionError, match="context"):
        ds.streams("lift", "nope")
