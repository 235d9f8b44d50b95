"""build_dataset: a dataset from arrays in memory, with the importers' checks and errors."""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np
import pytest

from sensorimotor.data import Quantity, build_dataset, open_dataset
from sensorimotor.errors import DataFormatError, SensorimotorError

STREAMS = {"torque": {"rate": 100.0, "channels": ["j1", "j2"], "units": ["N*m", "N*m"]}, "audio": {"rate": 8000}}
OBJECTS = {
    "cup": {"category": "cup", "weight": 210.0, "material": "ceramic", "words": ["hard", "white"], "hollow": True},
    "can": {"category": "can", "weight": Quantity(15.0, "g"), "material": "metal", "words": ["soft"], "hollow": False},
}


def _interactions(rng: np.random.Generator) -> list[dict[str, Any]]:
    out: list[dict[str, Any]] = []
    for obj in OBJECTS:
        for behavior in ("lift", "shake"):
            for _ in range(2):
                out.append(
                    {
                        "object": obj,
                        "behavior": behavior,
                        "streams": {"torque": rng.normal(size=(30, 2)), "audio": rng.normal(size=200)},
                        "features": {"summary": rng.normal(size=4)},
                    }
                )
    return out


def test_a_stored_dataset_holds_the_arrays_given(tmp_path: Path) -> None:
    items = _interactions(np.random.default_rng(0))
    ds = build_dataset(OBJECTS, items, streams=STREAMS, property_units={"weight": "g"}, out=tmp_path / "ds")
    assert ds.stored_at == tmp_path / "ds" and open_dataset(tmp_path / "ds").info.name == "my-robot"
    assert [r.trial for r in ds.records] == [1, 2] * 4  # numbered per (object, behaviour)
    assert ds.objects["cup"].properties["weight"] == Quantity(210.0, "g")
    assert ds.objects["cup"].properties["hollow"] == "yes" and ds.objects["can"].properties["words"] == ("soft",)
    assert ds.property_specs["weight"].unit == "g"
    for item, it in zip(items, ds, strict=True):
        assert it.id == f"{item['object']}/{item['behavior']}/{it.trial}"
        torque = it.signals["torque"]
        assert torque.rate == 100.0 and torque.channels == ("j1", "j2") and torque.units == ("N*m", "N*m")
        assert np.array_equal(torque.samples, item["streams"]["torque"])
        audio = it.signals["audio"]
        assert audio.channels == ("audio_0",) and audio.units == ("",)
        assert np.array_equal(audio.samples[:, 0], item["streams"]["audio"])
        assert np.array_equal(it.features["summary"], item["features"]["summary"])


def test_in_memory_without_out(tmp_path: Path) -> None:
    ds = build_dataset(
        {"a": {"category": "x"}}, [{"object": "a", "behavior": "poke", "trial": 7, "features": {"f": [1.0, 2.0]}}]
    )
    assert ds.stored_at is None and ds.records[0].trial == 7 and ds.records[0].id == "a/poke/7"


@pytest.mark.parametrize(
    ("objects", "item", "streams", "match"),
    [
        ({"a": {"category": "x", "weight": 3.0}}, {}, {}, r"objects\['a'\]\['weight'\]: a number needs a unit"),
        ({"a": {"weight": 3.0}}, {}, {}, r"objects\['a'\]: expected a 'category'"),
        ({"a": {"category": "x", "w": {"v": 1}}}, {}, {}, r"objects\['a'\]\['w'\]: expected a number"),
        ({"a": {"category": "x"}}, {"streams": {"torque": np.zeros((5, 2))}}, {}, r"has no entry in streams="),
        ({"a": {"category": "x"}}, {"streams": {"t": np.zeros((5, 2))}}, {"t": {"hz": 5}}, r"unknown keys \['hz'\]"),
        ({"a": {"category": "x"}}, {"streams": {"t": np.zeros((5, 2))}}, {"t": {"rate": -1}}, r"positive sample rate"),
        (
            {"a": {"category": "x"}},
            {"streams": {"t": np.zeros((5, 2))}},
            {"t": {"rate": 5, "channels": ["c"]}},
            r"interactions\[0\]\.streams\['t'\]: expected 2 channel names",
        ),
        ({"a": {"category": "x"}}, {"streams": {"t": np.zeros((2, 2, 2))}}, {"t": {"rate": 5}}, r"shape"),
        ({"a": {"category": "x"}}, {"features": {"f": np.zeros((2, 2))}}, {}, r"1-D numeric feature vector"),
        ({"a": {"category": "x"}}, {"colour": "red", "features": {"f": [1.0]}}, {}, r"unknown keys \['colour'\]"),
        ({"a": {"category": "x"}}, {"trial": "one", "features": {"f": [1.0]}}, {}, r"interactions\[0\].*integer trial"),
        ({"a": {"category": "x"}}, {"features": {}}, {}, r"at least one stream"),
        ({"a": {"category": "x"}}, {"object": "b", "features": {"f": [1.0]}}, {}, r"'b'"),
    ],
)
def test_bad_input_is_one_line_naming_the_field_and_writes_nothing(
    tmp_path: Path, objects: dict[str, Any], item: dict[str, Any], streams: dict[str, Any], match: str
) -> None:
    full = {"object": "a", "behavior": "lift", **item}
    with pytest.raises(SensorimotorError, match=match) as exc:
        build_dataset(objects, [full], streams=streams, out=tmp_path / "ds")
    assert isinstance(exc.value, DataFormatError) and "\n" not in str(exc.value)
    assert not (tmp_path / "ds").exists() and list(tmp_path.iterdir()) == []


def test_an_existing_dataset_is_replaced_only_with_overwrite(tmp_path: Path) -> None:
    one = [{"object": "a", "behavior": "lift", "features": {"f": [1.0]}}]
    build_dataset({"a": {"category": "x"}}, one, out=tmp_path / "ds")
    with pytest.raises(SensorimotorError, match="exists"):
        build_dataset({"a": {"category": "x"}}, one, out=tmp_path / "ds")
    two = [{"object": "a", "behavior": "lift", "features": {"f": [2.0]}}] * 1
    ds = build_dataset({"a": {"category": "x"}}, two, out=tmp_path / "ds", overwrite=True)
    assert float(next(iter(ds)).features["f"][0]) == 2.0


def test_two_interactions_with_one_id_are_refused() -> None:
    dup = {"object": "a", "behavior": "lift", "trial": 1, "features": {"f": [1.0]}}
    with pytest.raises(DataFormatError, match="a/lift/1"):
        build_dataset({"a": {"category": "x"}}, [dup, dup])
