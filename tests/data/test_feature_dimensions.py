"""Per-behaviour feature dimensions: the spec, its inference, the store, validation and summary."""

from __future__ import annotations

import copy
import json
import pickle
from pathlib import Path

import numpy as np
import pytest

from sensorimotor.data import Dataset, DatasetWriter, Interaction, ModalitySpec, ObjectInfo, open_dataset, save_dataset
from sensorimotor.data.integrity import validate_dataset
from sensorimotor.data.store import SCHEMA_FILE, read_schema, schema_checksum
from sensorimotor.data.summary import summarize_dataset
from sensorimotor.data.synthetic import make_synthetic_dataset
from sensorimotor.errors import DataFormatError, SensorimotorError

OBJECTS = [ObjectInfo("cup", "cup"), ObjectInfo("can", "can")]


def _items(widths: dict[str, int], *, modality: str = "audio", seed: int = 0, trials: int = 2) -> list[Interaction]:
    """Two objects x ``trials`` trials per behaviour, ``widths[behavior]`` features each."""
    rng = np.random.default_rng(seed)
    return [
        Interaction(f"{o.name}/{b}/{t}", o.name, b, t, features={modality: rng.normal(size=d)})
        for b, d in widths.items()
        for o in OBJECTS
        for t in range(1, trials + 1)
    ]


def _mixed() -> Dataset:
    return Dataset.from_interactions(_items({"crush": 24, "grasp": 9}), OBJECTS)


# -- the spec -----------------------------------------------------------------------------------
def test_equal_dimensions_fold_into_one() -> None:
    spec = ModalitySpec("audio", dimensions={"crush": 8, "grasp": 8})
    assert spec == ModalitySpec("audio", dimension=8)
    assert spec.dimension == 8 and not spec.dimensions and not spec.per_behavior_dimensions
    assert spec.feature_dimension("anything") == 8


def test_a_single_dimension_is_written_as_before() -> None:
    # The JSON (hence the schema checksum) of a dataset without per-behaviour dimensions.
    legacy = {"dimension": 5, "dtype": "float64", "shape": [5]}
    assert ModalitySpec("haptic", dimension=5).to_json()["features"] == legacy
    assert ModalitySpec.from_json({"name": "haptic", "features": legacy}) == ModalitySpec("haptic", dimension=5)
    assert "features" not in ModalitySpec("torque", 100.0, ("j1",), ("N*m",)).to_json()


def test_per_behavior_dimensions() -> None:
    spec = ModalitySpec("audio", dimensions={"crush": 24, "grasp": 9})
    assert spec.dimension is None and spec.has_features and spec.per_behavior_dimensions
    assert (spec.feature_dimension("crush"), spec.feature_dimension("grasp"), spec.feature_dimension("tap")) == (
        24,
        9,
        None,
    )
    assert spec.to_json()["features"] == {
        "dimensions": {"crush": 24, "grasp": 9},
        "dtype": "float64",
        "shape": ["n_features"],
    }
    assert ModalitySpec.from_json(json.loads(json.dumps(spec.to_json()))) == spec
    assert pickle.loads(pickle.dumps(spec)) == spec and copy.deepcopy(spec) == spec
    assert hash(spec) == hash(ModalitySpec("audio", dimensions={"grasp": 9, "crush": 24}))
    assert spec.restricted_to(["crush"]) == ModalitySpec("audio", dimension=24)
    assert spec.with_feature_dimension("tap", 3).feature_dimension("tap") == 3
    assert dict(ModalitySpec("audio", dimension=4).with_feature_dimension("tap", 3, known=["lift"]).dimensions) == {
        "lift": 4,
        "tap": 3,
    }


@pytest.mark.parametrize(
    ("kwargs", "match"),
    [
        ({"dimension": 24, "dimensions": {"crush": 24, "grasp": 9}}, "either one feature dimension"),
        ({"dimensions": {"crush": -1, "grasp": 9}}, "integer feature dimension >= 0 for behaviour 'crush', got -1"),
        ({"dimensions": {"crush": 2.5, "grasp": 9}}, "integer feature dimension >= 0"),
        ({"dimension": -1}, "integer feature dimension >= 0, got -1"),
        ({"dimension": True}, "integer feature dimension >= 0, got True"),
        ({"dimensions": {"cr ush": 2, "grasp": 9}}, "letters, digits"),
    ],
)
def test_bad_dimensions_are_refused(kwargs: dict[str, object], match: str) -> None:
    with pytest.raises(DataFormatError, match=match):
        ModalitySpec("audio", **kwargs)  # type: ignore[arg-type]


# -- inference and checks -----------------------------------------------------------------------
def test_behaviours_may_differ_when_inferred() -> None:
    ds = _mixed()
    spec = ds.modality_specs["audio"]
    assert dict(spec.dimensions) == {"crush": 24, "grasp": 9}
    assert ds.context("crush", "audio").X.shape == (4, 24) and ds.context("grasp", "audio").X.shape == (4, 9)
    assert (ds.feature_dimension("crush", "audio"), ds.feature_dimension("grasp", "audio")) == (24, 9)
    assert ds.feature_dimension("tap", "audio") is None


def test_the_trials_of_one_context_must_agree() -> None:
    bad = Interaction("cup/grasp/9", "cup", "grasp", 9, features={"audio": np.zeros(8)})
    with pytest.raises(DataFormatError, match="'cup/grasp/9', modality 'audio': expected 9 features for behaviour"):
        Dataset.from_interactions([*_items({"crush": 24, "grasp": 9}), bad], OBJECTS)
    again = Interaction("cup/crush/9", "cup", "crush", 9, features={"audio": np.zeros(8)})
    with pytest.raises(DataFormatError, match="expected 24 features, got 8"):
        Dataset.from_interactions([*_items({"crush": 24}), again], OBJECTS)


def test_a_declared_single_dimension_holds_for_every_behaviour() -> None:
    with pytest.raises(DataFormatError, match="modality 'audio': expected 24 features, got 9"):
        Dataset.from_interactions(
            _items({"crush": 24, "grasp": 9}), OBJECTS, modalities={"audio": ModalitySpec("audio", dimension=24)}
        )


def test_declared_per_behavior_dimensions_take_a_new_behaviour() -> None:
    declared = {"audio": ModalitySpec("audio", dimensions={"crush": 24, "grasp": 9})}
    ds = Dataset.from_interactions(_items({"crush": 24, "grasp": 9, "tap": 3}), OBJECTS, modalities=declared)
    assert dict(ds.modality_specs["audio"].dimensions) == {"crush": 24, "grasp": 9, "tap": 3}
    with pytest.raises(DataFormatError, match="expected 9 features for behaviour 'grasp', got 3"):
        Dataset.from_interactions(_items({"crush": 24, "grasp": 3}), OBJECTS, modalities=declared)


def test_combining_behaviours_needs_one_feature_space() -> None:
    ds = _mixed()
    with pytest.raises(SensorimotorError) as info:
        ds.common_feature_dimension("audio", needed_by="the test")
    assert str(info.value) == (
        "modality 'audio' has 24 features in crush and 9 in grasp; the test needs one feature space per modality"
    )
    assert ds.common_feature_dimension("audio", ["grasp"], needed_by="x") == 9
    assert ds.select(behavior="crush").common_feature_dimension("audio", needed_by="x") == 24
    same = make_synthetic_dataset(n_categories=2, objects_per_category=2, n_trials=1)
    assert same.common_feature_dimension("audio", needed_by="x") == same.modality_specs["audio"].dimension
    assert same.common_feature_dimension("torque", needed_by="x") is None  # streams only


# -- the store ----------------------------------------------------------------------------------
def test_round_trip_through_the_store(tmp_path: Path) -> None:
    ds = _mixed()
    stored = open_dataset(save_dataset(ds, tmp_path / "d"))
    assert stored.modality_specs == ds.modality_specs
    for b in ("crush", "grasp"):
        np.testing.assert_array_equal(stored.context(b, "audio").X, ds.context(b, "audio").X)
    schema = read_schema(tmp_path / "d")
    assert schema["modalities"][0]["features"]["dimensions"] == {"crush": 24, "grasp": 9}
    report = validate_dataset(tmp_path / "d")
    assert report.ok and not report.warnings, report.problems


def test_a_selection_keeps_its_own_dimensions(tmp_path: Path) -> None:
    save_dataset(_mixed().select(behavior="crush"), tmp_path / "d")
    assert read_schema(tmp_path / "d")["modalities"][0]["features"] == {
        "dimension": 24,
        "dtype": "float64",
        "shape": [24],
    }


def test_appending_a_behaviour_of_its_own_width(tmp_path: Path) -> None:
    save_dataset(_mixed(), tmp_path / "d")
    with DatasetWriter(tmp_path / "d") as w:
        w.add_all(_items({"tap": 3}, seed=1))
    ds = open_dataset(tmp_path / "d")
    assert dict(ds.modality_specs["audio"].dimensions) == {"crush": 24, "grasp": 9, "tap": 3}
    assert ds.context("tap", "audio").X.shape == (4, 3) and ds.context("crush", "audio").X.shape == (4, 24)
    assert validate_dataset(tmp_path / "d").ok
    with (
        pytest.raises(DataFormatError, match="expected 3 features for behaviour 'tap', got 4"),
        DatasetWriter(tmp_path / "d") as w,
    ):
        w.add(Interaction("cup/tap/9", "cup", "tap", 9, features={"audio": np.zeros(4)}))


def test_a_stored_single_dimension_holds_for_a_new_behaviour(tmp_path: Path) -> None:
    save_dataset(Dataset.from_interactions(_items({"crush": 24}), OBJECTS), tmp_path / "d")
    with pytest.raises(DataFormatError, match="expected 24 features, got 9"), DatasetWriter(tmp_path / "d") as w:
        w.add_all(_items({"grasp": 9}))
    assert open_dataset(tmp_path / "d").modality_specs["audio"].dimension == 24


def test_datasets_of_one_dimension_keep_their_schema(tmp_path: Path) -> None:
    # The schema of a dataset without per-behaviour dimensions has exactly its former keys, and
    # the checksum it carries verifies (open_dataset would raise otherwise).
    ds = make_synthetic_dataset(n_categories=2, objects_per_category=2, n_trials=2)
    save_dataset(ds, tmp_path / "d")
    schema = read_schema(tmp_path / "d")
    audio = next(m for m in schema["modalities"] if m["name"] == "audio")
    d = ds.modality_specs["audio"].dimension
    assert audio["features"] == {"dimension": d, "dtype": "float64", "shape": [d]}
    assert schema["checksum"] == schema_checksum(schema)
    assert open_dataset(tmp_path / "d").modality_specs == ds.modality_specs


def _edit_schema(root: Path, dims: dict[str, int]) -> None:
    """Give audio other per-behaviour dimensions, with a checksum that matches the edit."""
    schema = read_schema(root)
    schema["modalities"][0]["features"]["dimensions"] = dims
    schema["checksum"] = schema_checksum(schema)
    (root / SCHEMA_FILE).write_text(json.dumps(schema, indent=2))


def test_validate_reports_a_dimension_that_does_not_fit_the_parts(tmp_path: Path) -> None:
    save_dataset(_mixed(), tmp_path / "d")
    _edit_schema(tmp_path / "d", {"crush": 24, "grasp": 8})
    report = validate_dataset(tmp_path / "d")
    assert not report.ok
    assert any("shape [9] differs from the schema's [8]" in p for p in report.problems), report.problems
    with pytest.raises(DataFormatError, match="expected vectors of 8 values for behaviour 'grasp'"):
        open_dataset(tmp_path / "d").context("grasp", "audio")


def test_validate_reports_a_behaviour_without_a_dimension(tmp_path: Path) -> None:
    save_dataset(_mixed(), tmp_path / "d")
    _edit_schema(tmp_path / "d", {"crush": 24, "tap": 8})
    report = validate_dataset(tmp_path / "d")
    assert any("has no feature dimension for behaviour 'grasp'" in p for p in report.problems), report.problems
    with pytest.raises(DataFormatError, match="expected a feature dimension for behaviour 'grasp'"):
        open_dataset(tmp_path / "d").context("grasp", "audio")


def test_a_malformed_dimensions_entry_is_one_error(tmp_path: Path) -> None:
    save_dataset(_mixed(), tmp_path / "d")
    _edit_schema(tmp_path / "d", {"crush": 24, "grasp": "nine"})  # type: ignore[dict-item]
    with pytest.raises(DataFormatError, match=r"schema\.json: key 'modalities' or 'properties'.*behaviour 'grasp'"):
        open_dataset(tmp_path / "d")


# -- the summary --------------------------------------------------------------------------------
def test_data_info_shows_per_behaviour_dimensions(tmp_path: Path) -> None:
    for ds in (_mixed(), open_dataset(save_dataset(_mixed(), tmp_path / "d"))):
        s = summarize_dataset(ds)
        (audio,) = s.modality_details
        assert audio.dimension is None and audio.dimensions == {"crush": 24, "grasp": 9}
        assert "audio: features, 24-D features in crush, 9-D in grasp; in 2 behaviours" in s.render()
        assert s.to_json()["modality_details"][0]["dimensions"] == {"crush": 24, "grasp": 9}
    (one,) = summarize_dataset(_mixed().select(behavior="grasp")).modality_details
    assert (one.dimension, one.dimensions) == (9, {})
    same = summarize_dataset(make_synthetic_dataset(n_categories=2, objects_per_category=2, n_trials=1))
    assert all(m.dimensions == {} for m in same.modality_details)
