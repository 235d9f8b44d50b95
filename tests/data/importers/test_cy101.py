"""CY101 importers: Tatiya's pickled .bin files and Sinapov's text files."""

from __future__ import annotations

import os
import pickle
import shutil
from collections.abc import Callable
from pathlib import Path

import numpy as np
import pytest

from sensorimotor.data.dataset import Dataset
from sensorimotor.data.importers.cy101 import (
    CY101_BEHAVIORS,
    CY101_CATEGORIES,
    CY101_OBJECTS,
    load_cy101_bins,
    load_cy101_txt,
)
from sensorimotor.data.records import Quantity
from sensorimotor.data.safe_pickle import load_pickles
from sensorimotor.data.store import open_dataset, save_dataset
from sensorimotor.errors import DataFormatError

# -- the .bin layout, spelled out independently of the loader ------------------------
BIN_MODALITIES = {
    "audio": ("audio_10x10_datasets", "audio", 100),
    "haptic": ("proprioception_10x10_datasets", "proprioception_10bin_features", 70),
    "surf": ("surf_128_datasets", "surf", 128),
    "vibro": ("vibro_5x20_datasets", "vibro", 100),
}


def bin_path(root: Path, behavior: str, modality: str) -> Path:
    folder, suffix, _ = BIN_MODALITIES[modality]
    return root / "Datasets" / folder / f"{behavior}_{suffix}.bin"


def write_bin(path: Path, *objects: object) -> None:
    path.parent.mkdir(parents=True, exist_ok=True)
    path.unlink(missing_ok=True)  # may be a link to the shared fake
    with path.open("wb") as f:
        for obj in objects:
            pickle.dump(obj, f, protocol=3)


# Like the real files: rows follow the ASCII sort of the names, labels give Tatiya ids.
ROW_OBJECTS = np.repeat([CY101_OBJECTS.index(n) + 1 for n in sorted(CY101_OBJECTS)], 5).astype(np.int32)
ROW_CATEGORIES = ((ROW_OBJECTS - 1) // 5 + 1).astype(np.int32)


def fake_matrix(behavior: str, modality: str) -> np.ndarray:
    seed = CY101_BEHAVIORS.index(behavior) * 10 + list(BIN_MODALITIES).index(modality)
    return np.random.default_rng(seed).normal(size=(500, BIN_MODALITIES[modality][2]))


@pytest.fixture(scope="module")
def bins_base(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """A complete fake cy101-tatiya-bins folder (36 files of 500 rows), written once."""
    root = tmp_path_factory.mktemp("cy101-bins")
    for b in CY101_BEHAVIORS:
        for m in BIN_MODALITIES:
            data = fake_matrix(b, m)
            if (b, m) == ("shake", "audio"):
                # basket_cylinder (id 6) trial 5 copies trial 4, as in the real files.
                rows = np.flatnonzero(ROW_OBJECTS == 6)
                data[rows[4]] = data[rows[3]]
            write_bin(bin_path(root, b, m), data, ROW_CATEGORIES, ROW_OBJECTS)
    return root


@pytest.fixture
def bins_src(bins_base: Path, tmp_path: Path) -> Path:
    """A private copy of the fake (links; a test replaces the files it breaks)."""
    dst = tmp_path / "cy101-bins"
    shutil.copytree(bins_base, dst, copy_function=os.symlink)
    return dst


@pytest.fixture(scope="module")
def bins_ds(bins_base: Path) -> Dataset:
    return load_cy101_bins(bins_base)


def test_bins_load_everything_in_id_order(bins_ds: Dataset) -> None:
    ds = bins_ds
    assert len(ds) == 4500
    assert list(ds.objects) == list(CY101_OBJECTS)
    assert ds.categories == CY101_CATEGORIES
    assert ds.behaviors == CY101_BEHAVIORS
    assert ds.modalities == ("audio", "haptic", "surf", "vibro")
    dims = {m: s.dimension for m, s in ds.modality_specs.items()}
    assert dims == {"audio": 100, "haptic": 70, "surf": 128, "vibro": 100}
    assert ds.objects["eggcoloringcup_blue"].category == "eggcoloringcup"
    assert ds.objects["egg_wood"].category == "egg"
    ctx = ds.context("shake", "audio")
    assert ctx.X is not None and ctx.X.shape == (500, 100)
    # Rows in id order: object-major, trial-minor, whatever the files' row order.
    assert list(ctx.objects) == list(np.repeat(CY101_OBJECTS, 5))
    assert list(ctx.trials) == [1, 2, 3, 4, 5] * 100
    raw = fake_matrix("shake", "audio")
    it = ds.interaction("egg_wood/shake/3")
    egg_wood = CY101_OBJECTS.index("egg_wood") + 1
    row = int(np.flatnonzero(np.equal(ROW_OBJECTS, egg_wood))[2])
    assert it.metadata["row"] == row
    np.testing.assert_array_equal(it.features["audio"], raw[row])
    np.testing.assert_array_equal(ds.interaction("egg_wood/tap/3").features["surf"], fake_matrix("tap", "surf")[row])
    rows = [ds.interaction(i).metadata["row"] for i in ctx.ids]
    assert sorted(rows) == list(range(500))


def test_bins_record_repeated_trials(bins_ds: Dataset) -> None:
    ds = bins_ds
    repeated = ds.info.extra["repeated_trials"]
    assert repeated == [
        {
            "file": "Datasets/audio_10x10_datasets/shake_audio.bin",
            "behavior": "shake",
            "modality": "audio",
            "object": "basket_cylinder",
            "trials": [4, 5],
        }
    ]
    assert "basket_cylinder" in ds.info.description


def test_bins_accept_the_datasets_folder_itself(bins_base: Path) -> None:
    assert len(load_cy101_bins(bins_base / "Datasets")) == 4500


def _expect_error(src: Path, path: Path, match: str) -> DataFormatError:
    with pytest.raises(DataFormatError, match=match) as exc:
        load_cy101_bins(src)
    assert exc.value.path == str(path)
    return exc.value


def test_bins_missing_file(bins_src: Path) -> None:
    path = bin_path(bins_src, "poke", "vibro")
    path.unlink()
    _expect_error(bins_src, path, "expected this file to exist")


def test_bins_not_a_cy101_folder(tmp_path: Path) -> None:
    with pytest.raises(DataFormatError, match="Datasets"):
        load_cy101_bins(tmp_path)


@pytest.mark.parametrize(
    ("objects", "where", "match"),
    [
        (lambda: (np.zeros((500, 99)), ROW_CATEGORIES, ROW_OBJECTS), "pickle 1", r"shape \(500, 100\)"),
        (lambda: (np.zeros((499, 100)), ROW_CATEGORIES, ROW_OBJECTS), "pickle 1", r"shape \(500, 100\)"),
        (lambda: (np.zeros((500, 100), np.int64), ROW_CATEGORIES, ROW_OBJECTS), "pickle 1", "float array"),
        (lambda: ([[0.0] * 100] * 500, ROW_CATEGORIES, ROW_OBJECTS), "pickle 1", "float array"),
        (lambda: (np.zeros((500, 100)), ROW_CATEGORIES.astype(float), ROW_OBJECTS), "pickle 2", "integer array"),
        (lambda: (np.zeros((500, 100)), ROW_CATEGORIES, ROW_OBJECTS[:499]), "pickle 3", r"shape \(500,\)"),
        (lambda: (np.zeros((500, 100)), ROW_CATEGORIES, np.where(ROW_OBJECTS == 2, 1, ROW_OBJECTS)),
         "pickle 3", "label 1 has 10"),
        (lambda: (np.zeros((500, 100)), ROW_CATEGORIES, np.where(ROW_OBJECTS == 2, 101, ROW_OBJECTS)),
         "pickle 3, row 5", "object label 1..100"),
        (lambda: (np.zeros((500, 100)), np.where(ROW_CATEGORIES == 3, 4, ROW_CATEGORIES), ROW_OBJECTS),
         "pickle 2, row 50", "category label 3"),
        (lambda: (np.zeros((500, 100)), ROW_CATEGORIES), "pickle 3", "expected 3 pickles"),
        (lambda: (np.zeros((500, 100)), ROW_CATEGORIES, ROW_OBJECTS, ROW_OBJECTS), "byte", "end of the file"),
    ],
    ids=["columns", "rows", "int-data", "list-data", "float-labels", "short-labels", "object-count",
         "object-range", "category", "two-pickles", "four-pickles"],
)  # fmt: skip
def test_bins_malformed_first_file(
    bins_src: Path, objects: Callable[[], tuple[object, ...]], where: str, match: str
) -> None:
    path = bin_path(bins_src, "crush", "audio")  # the first file read
    write_bin(path, *objects())
    err = _expect_error(bins_src, path, match)
    assert err.where is not None and err.where.startswith(where)


def test_bins_nan_in_features(bins_src: Path) -> None:
    path = bin_path(bins_src, "crush", "audio")
    data = fake_matrix("crush", "audio")
    data[7, 3] = np.nan
    write_bin(path, data, ROW_CATEGORIES, ROW_OBJECTS)
    err = _expect_error(bins_src, path, "finite")
    assert err.where == "pickle 1, row 7, column 3"


def test_bins_labels_must_agree_across_files(bins_src: Path) -> None:
    path = bin_path(bins_src, "crush", "haptic")  # the second file read
    swapped = ROW_OBJECTS.copy()
    swapped[[0, 5]] = swapped[[5, 0]]  # still 5 rows per object, but rows no longer line up
    write_bin(path, fake_matrix("crush", "haptic"), (swapped - 1) // 5 + 1, swapped)
    _expect_error(bins_src, path, "same labels as Datasets/audio_10x10_datasets/crush_audio.bin")


def test_bins_malicious_pickle_is_refused(bins_src: Path) -> None:
    path = bin_path(bins_src, "crush", "audio")
    marker = bins_src / "pwned"
    path.unlink()
    # GLOBAL posix.system, the argument, TUPLE1, REDUCE: os.system("touch <marker>").
    path.write_bytes(b"\x80\x03cposix\nsystem\nX" + len(f"touch {marker}").to_bytes(4, "little")
                     + f"touch {marker}".encode() + b"\x85R.")  # fmt: skip
    err = _expect_error(bins_src, path, "refused to import posix.system")
    assert err.where == "pickle 1"
    assert not marker.exists()


# -- the text files -------------------------------------------------------------------
# A few real names, chosen for the documented oddities: cone_1 and weight_1 are written
# cone_t1_<k> in the haptics files, smallstuffedanimal_otter has the short and NaN rows,
# smallstuffedanimal_moose the look_color sentinel.
TXT_OBJECTS = [
    "weight_1", "ball_base", "cone_1", "cone_2", "smallstuffedanimal_otter", "basket_cylinder",
    "smallstuffedanimal_moose", "can_red_bull_small",
]  # fmt: skip
TXT_TRIALS = (1, 2, 3)
TXT_DIMS = {"audio": 100, "haptics": 70, "surf": 128, "vibro": 100, "flow": 10, "fingers": 6, "color": 512}
TXT_FILES = [
    *((b, m) for b in CY101_BEHAVIORS for m in ("audio", "haptics", "surf", "vibro", "flow")),
    ("grasp", "fingers"),
    ("look", "color"),
    ("look", "surf"),
]
WEIGHT_HEIGHT = {name: (1.0 + i, 2.0 + i / 2) for i, name in enumerate(TXT_OBJECTS)}
WEIGHT_HEIGHT["weight_1"] = (5.4, 9.0)
SENTINEL = "-2147483519"


def txt_value(behavior: str, modality: str, obj: str, trial: int) -> np.ndarray:
    """The fake feature vector of (behavior, modality, object, trial)."""
    base = 1000 * TXT_OBJECTS.index(obj) + 100 * trial + [b for b, _ in TXT_FILES].index(behavior)
    return base + np.arange(TXT_DIMS[modality]) / 8 + (modality == "surf") * 0.5


def txt_row(row_id: str, values: np.ndarray) -> str:
    return ",".join([row_id, *(repr(float(v)) for v in values)])


def feature_path(root: Path, behavior: str, modality: str) -> Path:
    return root / "data" / "cy101" / "sensorimotor_features" / f"{behavior}_{modality}.txt"


def write_txt_source(root: Path) -> Path:
    """A small fake cy101-sinapov-txt folder with every documented oddity."""
    d = root / "data" / "cy101"
    (d / "sensorimotor_features").mkdir(parents=True)
    (d / "objects.txt").write_text("\n".join([*sorted(TXT_OBJECTS), "no_object"]) + "\n")
    rows = [f"{n}\t{w}\t{h}" for n, (w, h) in WEIGHT_HEIGHT.items()]
    # The header has an extra tab, as in the real file.
    header = "object\t\tweight\theight"
    (d / "objects_weight_height.txt").write_text("\n".join([header, *rows, "no_object\t0\t0"]) + "\n")
    labels = ["object,words"]
    for n in TXT_OBJECTS:
        words = {"smallstuffedanimal_otter": "squishy, stuffed animal, soft, light, green,",
                 "can_red_bull_small": "blue, cylindrical, can, metal, cylindrical"}.get(n, "hard, small")
        labels.append(f'{n},"{words}"')
    labels.append('no_object,""')
    (d / "cy101_labels.csv").write_text("\n".join(labels) + "\n")
    for b, m in TXT_FILES:
        irregular = m in ("haptics", "fingers")
        lines = []
        for obj in TXT_OBJECTS:
            for t in TXT_TRIALS:
                if obj == "basket_cylinder" and t == 3 and b != "push":
                    continue  # 4 trials in the real files; here 2
                row_id = f"{obj}_t{t}"
                if irregular and obj in ("cone_1", "weight_1"):
                    row_id = f"{obj[:-2]}_t1_{t}"
                values = [repr(float(v)) for v in txt_value(b, m, obj, t)]
                if (b, m, row_id) == ("hold", "haptics", "smallstuffedanimal_otter_t3"):
                    values = values[:63]
                if (b, m, row_id) == ("hold", "vibro", "smallstuffedanimal_otter_t3"):
                    values = ["NaN"] * len(values)
                if (b, m, row_id) == ("look", "color", "smallstuffedanimal_moose_t2"):
                    values[82] = SENTINEL
                lines.append(",".join([row_id, *values]))
        if irregular:
            zeros = np.zeros(TXT_DIMS[m])
            lines += [txt_row("no_object_2_1", zeros), txt_row("no_object_t10", zeros),
                      txt_row("can_red_bull_small_2_1", zeros)]  # fmt: skip
        if (b, m) == ("hold", "haptics"):
            # Ids that lost the object's number: which cone is it?
            lines += [txt_row("cone_t1", np.full(70, 7.0)), txt_row("cone_t2", np.full(70, 8.0)),
                      txt_row("can_red_bull_small_1", np.zeros(70)), txt_row("no_object_3", np.zeros(70))]  # fmt: skip
        feature_path(root, b, m).write_text("\n".join(lines) + "\n")
    return root


@pytest.fixture
def txt_src(tmp_path: Path) -> Path:
    return write_txt_source(tmp_path / "cy101-txt")


def test_txt_objects_properties_and_modalities(txt_src: Path) -> None:
    ds = load_cy101_txt(txt_src)
    # Tatiya's id order, not the alphabetical order of objects.txt; no no_object.
    assert list(ds.objects) == sorted(TXT_OBJECTS, key=CY101_OBJECTS.index)
    assert ds.objects["smallstuffedanimal_otter"].category == "smallstuffedanimal"
    assert ds.objects["cone_2"].category == "cone"
    for name, (w, h) in WEIGHT_HEIGHT.items():
        assert ds.objects[name].properties["weight"] == Quantity(w, "oz")
        assert ds.objects[name].properties["height"] == Quantity(h, "in")
    assert ds.property_specs["weight"].unit == "oz" and "inferred" in ds.property_specs["weight"].description
    assert ds.property_specs["height"].unit == "in" and "inferred" in ds.property_specs["height"].description
    # Trailing comma and repeated word dropped, multi-word labels kept.
    otter_words = ds.objects["smallstuffedanimal_otter"].properties["words"]
    assert otter_words == ("squishy", "stuffed animal", "soft", "light", "green")
    assert ds.objects["can_red_bull_small"].properties["words"] == ("blue", "cylindrical", "can", "metal")
    assert ds.behaviors == (*CY101_BEHAVIORS, "look")
    assert set(ds.modalities) == {"audio", "haptic", "surf", "vibro", "flow", "fingers", "color"}
    dims = {m: s.dimension for m, s in ds.modality_specs.items()}
    assert dims == {"audio": 100, "haptic": 70, "surf": 128, "vibro": 100, "flow": 10, "fingers": 6, "color": 512}
    assert ds.modality_specs["color"].allow_nan and not ds.modality_specs["audio"].allow_nan
    contexts = set(ds.contexts())
    assert ("grasp", "fingers") in contexts and ("look", "color") in contexts and ("look", "surf") in contexts
    assert ("look", "audio") not in contexts and ("tap", "fingers") not in contexts


def test_txt_interactions_and_values(txt_src: Path) -> None:
    ds = load_cy101_txt(txt_src)
    # 8 objects x 3 trials, basket_cylinder's trial 3 only in push: 10 behaviours.
    assert len(ds) == 10 * 24 - 9
    it = ds.interaction("ball_base/shake/2")
    assert set(it.features) == {"audio", "haptic", "surf", "vibro", "flow"}
    np.testing.assert_array_equal(it.features["haptic"], txt_value("shake", "haptics", "ball_base", 2))
    np.testing.assert_array_equal(it.features["surf"], txt_value("shake", "surf", "ball_base", 2))
    # cone_t1_3 -> cone_1, trial 3.
    np.testing.assert_array_equal(
        ds.interaction("cone_1/crush/3").features["haptic"], txt_value("crush", "haptics", "cone_1", 3)
    )
    np.testing.assert_array_equal(
        ds.interaction("weight_1/grasp/2").features["fingers"], txt_value("grasp", "fingers", "weight_1", 2)
    )
    # The short haptic row and the NaN vibro row are dropped; the other vectors stay.
    otter = ds.interaction("smallstuffedanimal_otter/hold/3")
    assert set(otter.features) == {"audio", "surf", "flow"}
    # The ambiguous hold_haptics rows do not end up on cone_2.
    assert "haptic" in ds.interaction("cone_2/hold/1").features
    np.testing.assert_array_equal(
        ds.interaction("cone_2/hold/1").features["haptic"], txt_value("hold", "haptics", "cone_2", 1)
    )
    # The sentinel reads as NaN, the rest of the vector as given.
    color = ds.interaction("smallstuffedanimal_moose/look/2").features["color"]
    expected = txt_value("look", "color", "smallstuffedanimal_moose", 2)
    expected[82] = np.nan
    np.testing.assert_array_equal(color, expected)
    assert set(ds.interaction("ball_base/look/1").features) == {"color", "surf"}
    assert "basket_cylinder/shake/3" not in {r.id for r in ds.records}
    assert "basket_cylinder/push/3" in {r.id for r in ds.records}


def test_txt_records_every_dropped_row(txt_src: Path) -> None:
    extra = load_cy101_txt(txt_src).info.extra
    dropped = extra["dropped_rows"]
    assert all(set(d) == {"file", "line", "id", "reason"} for d in dropped)
    by_id: dict[str, list[dict[str, object]]] = {}
    for d in dropped:
        by_id.setdefault(str(d["id"]), []).append(d)
    n_irregular = sum(m in ("haptics", "fingers") for _, m in TXT_FILES)
    assert len(by_id["no_object_2_1"]) == n_irregular
    assert len(by_id["can_red_bull_small_2_1"]) == n_irregular
    assert [d["file"] for d in by_id["cone_t1"]] == ["sensorimotor_features/hold_haptics.txt"]
    assert "ambiguous" in str(by_id["cone_t2"][0]["reason"])
    assert len(by_id["can_red_bull_small_1"]) == 1 and len(by_id["no_object_3"]) == 1
    otter = {d["file"]: d for d in by_id["smallstuffedanimal_otter_t3"]}
    assert set(otter) == {"sensorimotor_features/hold_haptics.txt", "sensorimotor_features/hold_vibro.txt"}
    assert "63 values" in str(otter["sensorimotor_features/hold_haptics.txt"]["reason"])
    assert "NaN" in str(otter["sensorimotor_features/hold_vibro.txt"]["reason"])
    # Line numbers point at the rows in the files.
    for d in (otter["sensorimotor_features/hold_vibro.txt"], by_id["cone_t1"][0]):
        line = (txt_src / "data" / "cy101" / str(d["file"])).read_text().splitlines()[int(d["line"]) - 1]  # type: ignore[call-overload]
        assert line.startswith(f"{d['id']},")
    # 3 extra rows per irregular file, 4 more in hold_haptics, the short and the NaN row.
    assert len(dropped) == 3 * n_irregular + 4 + 2
    assert extra["missing_values"] == [
        {
            "file": "sensorimotor_features/look_color.txt",
            "line": 19,  # 5 objects x 3 trials, basket_cylinder x 2, then moose t1, t2
            "id": "smallstuffedanimal_moose_t2",
            "column": 84,
            "value": SENTINEL,
            "reason": extra["missing_values"][0]["reason"],
        }
    ]


def test_txt_round_trips_through_the_store(txt_src: Path, tmp_path: Path) -> None:
    ds = load_cy101_txt(txt_src)
    back = open_dataset(save_dataset(ds, tmp_path / "stored"))
    assert len(back) == len(ds) and list(back.objects) == list(ds.objects)
    assert back.objects["weight_1"].properties["weight"] == Quantity(5.4, "oz")
    np.testing.assert_array_equal(back.context("look", "color").X, ds.context("look", "color").X)  # type: ignore[arg-type]
    assert back.info.extra["dropped_rows"] == ds.info.extra["dropped_rows"]


def _replace_line(path: Path, startswith: str, new: str | None) -> None:
    lines = path.read_text().splitlines()
    i = next(i for i, line in enumerate(lines) if line.startswith(startswith))
    if new is None:
        del lines[i]
    else:
        lines[i] = new
    path.write_text("\n".join(lines) + "\n")


def _append_line(path: Path, line: str) -> None:
    path.write_text(path.read_text() + line + "\n")


def _txt_error(src: Path, path: Path, match: str) -> DataFormatError:
    with pytest.raises(DataFormatError, match=match) as exc:
        load_cy101_txt(src)
    assert exc.value.path == str(path)
    return exc.value


def test_txt_non_numeric_cell(txt_src: Path) -> None:
    path = feature_path(txt_src, "tap", "audio")
    values = [repr(float(v)) for v in txt_value("tap", "audio", "ball_base", 1)]
    values[4] = "abc"
    _replace_line(path, "ball_base_t1,", ",".join(["ball_base_t1", *values]))
    err = _txt_error(txt_src, path, "expected a number, got 'abc'")
    assert err.where == "line 4, column 6"


@pytest.mark.parametrize(
    ("row_id", "match"),
    [
        ("ball_base_t6", "expected an id '<object>_t<trial>'"),
        ("ball_base", "expected an id '<object>_t<trial>'"),
        ("ball_red_t1", "expected an object of objects.txt in the id, got 'ball_red'"),
        ("cone_t1", "expected an object of objects.txt in the id, got 'cone'"),  # only hold_haptics
    ],
)
def test_txt_unexpected_ids(txt_src: Path, row_id: str, match: str) -> None:
    path = feature_path(txt_src, "crush", "haptics")
    _append_line(path, txt_row(row_id, np.zeros(70)))
    err = _txt_error(txt_src, path, match)
    assert err.where is not None and err.where.endswith("column 1")


def test_txt_duplicate_rows(txt_src: Path) -> None:
    path = feature_path(txt_src, "poke", "surf")
    _append_line(path, txt_row("cone_2_t1", txt_value("poke", "surf", "cone_2", 1)))
    dropped = load_cy101_txt(txt_src).info.extra["dropped_rows"]
    assert {"file": "sensorimotor_features/poke_surf.txt", "line": 24, "id": "cone_2_t1",
            "reason": "repeats line 10 with equal values"} in dropped  # fmt: skip
    _append_line(path, txt_row("cone_2_t1", txt_value("poke", "surf", "cone_2", 2)))
    err = _txt_error(txt_src, path, "repeats line 10 with different values")
    assert err.where == "line 25"


def test_txt_wrong_row_length(txt_src: Path) -> None:
    path = feature_path(txt_src, "shake", "haptics")  # the otter exception is hold_haptics only
    _replace_line(path, "smallstuffedanimal_otter_t3,", txt_row("smallstuffedanimal_otter_t3", np.zeros(63)))
    _txt_error(txt_src, path, "expected 70 values after the id, got 63")


def test_txt_nan_outside_the_documented_row(txt_src: Path) -> None:
    path = feature_path(txt_src, "hold", "vibro")
    values = [repr(float(v)) for v in txt_value("hold", "vibro", "ball_base", 2)]
    values[0] = "nan"
    _replace_line(path, "ball_base_t2,", ",".join(["ball_base_t2", *values]))
    err = _txt_error(txt_src, path, "finite number")
    assert err.where == "line 5, column 2"
    # A partly-NaN otter row is not the documented all-NaN one either.
    values = ["NaN"] + [repr(float(v)) for v in txt_value("hold", "vibro", "smallstuffedanimal_otter", 3)[1:]]
    _replace_line(path, "ball_base_t2,", txt_row("ball_base_t2", txt_value("hold", "vibro", "ball_base", 2)))
    _replace_line(path, "smallstuffedanimal_otter_t3,", ",".join(["smallstuffedanimal_otter_t3", *values]))
    _txt_error(txt_src, path, "finite number")


def test_txt_missing_feature_file(txt_src: Path) -> None:
    path = feature_path(txt_src, "look", "surf")
    path.unlink()
    _txt_error(txt_src, path, "expected this file to exist")


def test_txt_object_tables(txt_src: Path) -> None:
    d = txt_src / "data" / "cy101"
    wh = d / "objects_weight_height.txt"
    original = wh.read_text()
    _replace_line(wh, "cone_2\t", None)
    _txt_error(txt_src, wh, "expected a row for every object, 1 missing: cone_2")
    wh.write_text(original)
    _replace_line(wh, "cone_2\t", "cone_2\theavy\t3")
    err = _txt_error(txt_src, wh, "expected a number, got 'heavy'")
    assert err.where == "line 5, column 'weight'"
    wh.write_text(original)
    _append_line(wh, "cone_9\t1\t2")
    _txt_error(txt_src, wh, "expected an object of objects.txt, got 'cone_9'")
    wh.write_text(original)
    _append_line(wh, "cone_2\t1\t2")
    _txt_error(txt_src, wh, "expected one row per object, 'cone_2' is also on line 5")
    wh.write_text(original)

    labels = d / "cy101_labels.csv"
    _replace_line(labels, "ball_base,", None)
    _txt_error(txt_src, labels, "expected a row for every object, 1 missing: ball_base")

    objects = d / "objects.txt"
    _append_line(objects, "ball_base")
    _txt_error(txt_src, objects, "expected unique object names")


def test_txt_not_a_cy101_folder(tmp_path: Path) -> None:
    with pytest.raises(DataFormatError, match=r"data/cy101/objects\.txt"):
        load_cy101_txt(tmp_path)


# -- the real data ----------------------------------------------------------------------
@pytest.fixture(scope="module")
def real_bins(shared_data: Path) -> Dataset:
    return load_cy101_bins(shared_data / "cy101-tatiya-bins")


@pytest.fixture(scope="module")
def real_txt(shared_data: Path) -> Dataset:
    return load_cy101_txt(shared_data / "cy101-sinapov-txt")


@pytest.mark.realdata
def test_real_bins(real_bins: Dataset, shared_data: Path) -> None:
    ds = real_bins
    assert len(ds.objects) == 100 and list(ds.objects) == list(CY101_OBJECTS)
    assert len(ds.categories) == 20 and ds.categories == CY101_CATEGORIES
    assert len(ds.behaviors) == 9 and len(ds.modalities) == 4
    assert len(ds) == 4500
    dims = {m: s.dimension for m, s in ds.modality_specs.items()}
    assert dims == {"audio": 100, "haptic": 70, "surf": 128, "vibro": 100}
    ctx = ds.context("shake", "audio")
    assert ctx.X is not None and ctx.X.shape == (500, 100)
    X, _, objs = load_pickles(bin_path(shared_data / "cy101-tatiya-bins", "shake", "audio"), count=3)
    assert isinstance(X, np.ndarray) and isinstance(objs, np.ndarray)
    rows = [ds.interaction(i).metadata["row"] for i in ctx.ids]
    np.testing.assert_array_equal(ctx.X, X[rows])
    # The file's rows are its objects in name order; each row's label names its object.
    assert [CY101_OBJECTS[o - 1] for o in objs[::5]] == sorted(CY101_OBJECTS)
    assert all(CY101_OBJECTS[objs[r] - 1] == o for r, o in zip(rows, ctx.objects, strict=True))
    repeated = {
        (d["behavior"], d["modality"], d["object"], tuple(d["trials"])) for d in ds.info.extra["repeated_trials"]
    }
    assert ("shake", "audio", "basket_cylinder", (4, 5)) in repeated
    assert ("push", "audio", "basket_cylinder", (4, 5)) not in repeated
    assert ("crush", "vibro", "ball_base", (1, 2)) in repeated


@pytest.mark.realdata
def test_real_bins_round_trip(real_bins: Dataset, tmp_path: Path) -> None:
    back = open_dataset(save_dataset(real_bins, tmp_path / "cy101"))
    assert len(back) == 4500 and list(back.objects) == list(CY101_OBJECTS)
    assert back.categories == CY101_CATEGORIES
    for b, m in [("shake", "audio"), ("crush", "haptic"), ("tap", "surf"), ("hold", "vibro")]:
        np.testing.assert_array_equal(back.context(b, m).X, real_bins.context(b, m).X)  # type: ignore[arg-type]
    assert back.info.extra["repeated_trials"] == real_bins.info.extra["repeated_trials"]


@pytest.mark.realdata
def test_real_txt(real_txt: Dataset, real_bins: Dataset) -> None:
    ds = real_txt
    assert list(ds.objects) == list(CY101_OBJECTS)
    assert ds.categories == CY101_CATEGORIES
    assert all({"weight", "height", "words"} <= set(o.properties) for o in ds.objects.values())
    assert ds.objects["weight_1"].properties["weight"] == Quantity(5.4, "oz")
    assert [ds.objects[f"weight_{k}"].number("weight") for k in range(1, 6)] == [5.4, 10.2, 15.3, 20.4, 25.7]
    assert [ds.objects[f"cone_{k}"].number("height") for k in range(1, 6)] == [5, 6, 9, 12, 15]
    assert len(ds.behaviors) == 10 and len(ds) == 4999
    assert len(ds.context("look", "surf")) == 498 and len(ds.context("hold", "haptic")) == 409
    # Sinapov's audio equals Tatiya's value for value (basket_cylinder trial 5 is Tatiya's copy).
    txt, bins = ds.context("shake", "audio"), real_bins.context("shake", "audio")
    assert txt.X is not None and bins.X is not None and len(txt) == 499
    by_id = dict(zip(bins.ids, bins.X, strict=True))
    for i, x in zip(txt.ids, txt.X, strict=True):
        np.testing.assert_array_equal(x, by_id[i])
    # cone_1 comes from cone_t1_<k> rows, and matches too.
    np.testing.assert_array_equal(
        ds.interaction("cone_1/crush/2").features["haptic"], real_bins.interaction("cone_1/crush/2").features["haptic"]
    )
    dropped = ds.info.extra["dropped_rows"]
    reasons = {(d["file"], d["id"]): d["reason"] for d in dropped}
    assert "63 values" in reasons[("sensorimotor_features/hold_haptics.txt", "smallstuffedanimal_otter_t3")]
    assert "NaN" in reasons[("sensorimotor_features/hold_vibro.txt", "smallstuffedanimal_otter_t3")]
    assert sum(str(d["id"]).startswith("no_object") for d in dropped) == 347
    assert len(dropped) == 445
    assert [(m["id"], m["column"]) for m in ds.info.extra["missing_values"]] == [("smallstuffedanimal_moose_t2", 84)]
    assert np.isnan(ds.interaction("smallstuffedanimal_moose/look/2").features["color"][82])


# -- bad inputs of the fault campaign (issue 16) ---------------------------------------
@pytest.mark.parametrize("text", ["", "\n\n", "no_object_t1," + ",".join(["0.0"] * 100) + "\n"])
def test_txt_feature_file_without_rows_is_an_error(txt_src: Path, text: str) -> None:
    # An empty file used to be read as "no vectors for this context", silently.
    path = feature_path(txt_src, "crush", "audio")
    path.write_text(text)
    err = _txt_error(txt_src, path, "expected rows '<object>_t<trial>,")
    assert err.where is None


def _loop(path: Path) -> None:
    path.unlink()
    path.symlink_to(path.name)


def _directory(path: Path) -> None:
    path.unlink()
    path.mkdir()


@pytest.mark.parametrize(("make", "found"), [(_loop, "a symbolic link loop"), (_directory, "a directory")])
@pytest.mark.parametrize(
    "rel", ["objects_weight_height.txt", "cy101_labels.csv", "objects.txt", "sensorimotor_features/tap_flow.txt"]
)
def test_txt_loop_or_directory_where_a_file_is_expected(
    txt_src: Path, rel: str, make: Callable[[Path], None], found: str
) -> None:
    path = txt_src / "data" / "cy101" / rel
    make(path)
    _txt_error(txt_src, path, f"expected a file, found {found}")


def test_txt_cell_over_the_csv_field_limit(txt_src: Path) -> None:
    labels = txt_src / "data" / "cy101" / "cy101_labels.csv"
    original = labels.read_text()
    _replace_line(labels, "ball_base,", "ball_base," + "x" * 140_000)
    err = _txt_error(txt_src, labels, "at most 131072 characters")
    assert err.where == "line 3" and len(str(err)) < 500
    labels.write_text(original)
    path = feature_path(txt_src, "crush", "audio")
    _append_line(path, "ball_base_t3," + "1" * 140_000)
    err = _txt_error(txt_src, path, "at most 131072 characters")
    assert err.where == f"line {len(path.read_text().splitlines())}"


def test_txt_object_names_must_be_names(txt_src: Path) -> None:
    # Junk in objects.txt used to become an object, and the error blamed another file.
    objects = txt_src / "data" / "cy101" / "objects.txt"
    _append_line(objects, "\x01@junk!~|;")
    err = _txt_error(txt_src, objects, "expected an object name of letters, digits")
    assert err.where == f"line {len(TXT_OBJECTS) + 2}"


def test_bins_loop_or_directory_where_a_file_is_expected(bins_src: Path) -> None:
    path = bin_path(bins_src, "crush", "audio")
    _loop(path)
    _expect_error(bins_src, path, "expected a file, found a symbolic link loop")
    path.unlink()
    path.mkdir()
    _expect_error(bins_src, path, "expected a file, found a directory")
