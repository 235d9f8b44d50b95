"""The ijcai2016 32-object importer, on a small fake of its layout and on the real files."""

from __future__ import annotations

import shutil
from pathlib import Path

import numpy as np
import pytest

from sensorimotor.data.importers.ijcai2016 import IJCAI2016_BEHAVIORS, load_ijcai2016
from sensorimotor.data.store import open_dataset, save_dataset
from sensorimotor.errors import DataFormatError

NAMES = ["diced_tomatoes_can_full", "Pink_crayon_bank", "orange_plastic_ball"]
DIMS = {"audio": 100, "effort": 60, "position": 60, "fingers": 20, "endfingers": 2, "color": 64, "shape": 308,
        "vgg": 4096}  # fmt: skip
FILES = [
    *((b, m) for b in IJCAI2016_BEHAVIORS for m in ("audio", "effort", "position")),
    ("grasp", "fingers"),
    ("grasp", "endfingers"),
    ("look", "color"),
    ("look", "shape"),
]
# predicate -> label per object id 1..3
LABELS = {"heavy": ["1.0", "-1.0", "0.0"], "round": ["-1.0", "0.0", "1.0"], "pink": ["0.0", "1.0", "0.0"],
          "metal": ["1.0", "0.0", "0.0"]}  # fmt: skip
# look_vgg rows in a shuffled (object, trial) order, as look_vgg_ids.txt gives them.
VGG_KEYS = [(o, t) for t in range(1, 6) for o in (2, 3, 1)]


def value(behavior: str, modality: str, oid: int, trial: int) -> np.ndarray:
    base = 100 * oid + 10 * trial + [b for b, _ in FILES].index(behavior)
    return base + np.arange(DIMS[modality]) / 4


def row(oid: int, trial: int, values: np.ndarray) -> str:
    return ",".join([str(oid), str(trial), *(repr(float(v)) for v in values)])


def features_dir(root: Path) -> Path:
    return root / "data" / "ijcai2016" / "sensorimotor_features"


def write_source(root: Path) -> Path:
    d = root / "data" / "ijcai2016"
    features_dir(root).mkdir(parents=True)
    (d / "object_list.csv").write_text("".join(f"{n},{i}\n" for i, n in enumerate(NAMES, start=1)))
    header = "predicate," + ",".join(str(i) for i in range(1, len(NAMES) + 1))
    (d / "labels.csv").write_text("\n".join([header, *(f"{p},{','.join(v)}" for p, v in LABELS.items())]) + "\n")
    (d / "action_costs.txt").write_text("look,0.8,0.8\ngrasp,4.3,22.0\nlift,2.5,11.1\n")
    for b, m in FILES:
        text = "".join(row(o, t, value(b, m, o, t)) + "\n" for o in range(1, 4) for t in range(1, 6))
        if (b, m) == ("push", "position"):
            # Same values, but push's files differ in bytes: a space after the first comma.
            text = text.replace(",", ", ", 1)
        (features_dir(root) / f"{b}_{m}.txt").write_text(text)
    # effort and position byte-identical, as in the source (push excepted, above).
    for b in IJCAI2016_BEHAVIORS:
        if b != "push":
            shutil.copyfile(features_dir(root) / f"{b}_effort.txt", features_dir(root) / f"{b}_position.txt")
    vgg = [
        ",".join([f"pics/{NAMES[o - 1]}_{t}.JPG", *(repr(float(v)) for v in value("look", "vgg", o, t))])
        for o, t in VGG_KEYS
    ]
    (features_dir(root) / "look_vgg.txt").write_text("\n".join(vgg) + "\n")
    (features_dir(root) / "look_vgg_ids.txt").write_text("".join(f"{o},{t}\n" for o, t in VGG_KEYS))
    return root


@pytest.fixture
def src(tmp_path: Path) -> Path:
    return write_source(tmp_path / "ijcai2016-32obj")


def test_load_fake(src: Path) -> None:
    ds = load_ijcai2016(src)
    assert list(ds.objects) == NAMES
    assert all(o.category == o.name for o in ds.objects.values())
    assert ds.behaviors == (*IJCAI2016_BEHAVIORS, "look")
    assert len(ds) == 3 * 5 * 8
    assert len([r for r in ds.records if r.behavior != "look"]) == 3 * 5 * 7
    assert {m: s.dimension for m, s in ds.modality_specs.items()} == DIMS
    assert set(ds.contexts()) == {*FILES, ("look", "vgg")}
    it = ds.interaction("Pink_crayon_bank/lift/4")
    assert set(it.features) == {"audio", "effort", "position"}
    np.testing.assert_array_equal(it.features["audio"], value("lift", "audio", 2, 4))
    grasp = ds.interaction("orange_plastic_ball/grasp/1")
    assert set(grasp.features) == {"audio", "effort", "position", "fingers", "endfingers"}
    look = ds.interaction("diced_tomatoes_can_full/look/5")
    assert set(look.features) == {"color", "shape", "vgg"}
    # vgg rows are placed by look_vgg_ids.txt, not by file order.
    np.testing.assert_array_equal(look.features["vgg"], value("look", "vgg", 1, 5))
    ctx = ds.context("look", "vgg")
    assert ctx.X is not None and ctx.X.shape == (15, 4096)


def test_words_costs_and_caveats(src: Path) -> None:
    ds = load_ijcai2016(src)
    props = {n: dict(o.properties) for n, o in ds.objects.items()}
    assert props["diced_tomatoes_can_full"] == {"words": ("heavy", "metal"), "words_negative": ("round",)}
    assert props["Pink_crayon_bank"] == {"words": ("pink",), "words_negative": ("heavy",)}
    assert props["orange_plastic_ball"] == {"words": ("round",), "words_negative": ()}
    assert ds.property_specs["words"].type == "words" and "unknown" in ds.property_specs["words_negative"].description
    extra = ds.info.extra
    assert extra["action_costs"] == {"look": [0.8, 0.8], "grasp": [4.3, 22.0], "lift": [2.5, 11.1]}
    assert extra["effort_position_identical"] == [b for b in IJCAI2016_BEHAVIORS if b != "push"]
    assert extra["object_ids"] == {n: i for i, n in enumerate(NAMES, start=1)}
    assert "byte-identical" in ds.info.description


def test_round_trip(src: Path, tmp_path: Path) -> None:
    ds = load_ijcai2016(src)
    back = open_dataset(save_dataset(ds, tmp_path / "stored"))
    assert len(back) == len(ds)
    assert back.objects["orange_plastic_ball"].properties["words_negative"] == ()
    np.testing.assert_array_equal(back.context("look", "vgg").X, ds.context("look", "vgg").X)  # type: ignore[arg-type]


def _error(src: Path, path: Path, match: str) -> DataFormatError:
    with pytest.raises(DataFormatError, match=match) as exc:
        load_ijcai2016(src)
    assert exc.value.path == str(path)
    return exc.value


def _edit(path: Path, old: str, new: str) -> None:
    text = path.read_text()
    assert old in text
    path.write_text(text.replace(old, new, 1))


def test_bad_label_value(src: Path) -> None:
    path = src / "data" / "ijcai2016" / "labels.csv"
    _edit(path, "pink,0.0,1.0", "pink,0.0,0.5")
    err = _error(src, path, r"expected 1\.0, -1\.0 or 0\.0")
    assert err.where == "line 4, column 3"


def test_labels_wrong_columns(src: Path) -> None:
    path = src / "data" / "ijcai2016" / "labels.csv"
    _edit(path, "predicate,1,2,3", "predicate,1,2,4")
    _error(src, path, "one column per object id")


def test_duplicate_predicate(src: Path) -> None:
    path = src / "data" / "ijcai2016" / "labels.csv"
    path.write_text(path.read_text() + "heavy,0.0,0.0,0.0\n")
    _error(src, path, "expected unique predicates, 'heavy' is also on line 2")


@pytest.mark.parametrize(
    ("old", "new", "where", "match"),
    [
        ("2,3,", "2,9,", "line 8, column 2", "expected a trial 1..5, got 9"),
        ("2,3,", "7,3,", "line 8, column 1", "expected an object id 1..3, got 7"),
        ("2,3,", "2,2,", "line 8", r"\(2, 2\) is also on line 7"),
        ("2,3,", "x,3,", "line 8, column 1", "expected an integer, got 'x'"),
        ("2,3,230.0,", "2,3,abc,", "line 8, column 3", "expected a number, got 'abc'"),
        ("2,3,230.0,", "2,3,", "line 8", "expected object id, trial and 100 values, got 101 cells"),
    ],
)
def test_malformed_feature_rows(src: Path, old: str, new: str, where: str, match: str) -> None:
    path = features_dir(src) / "drop_audio.txt"
    _edit(path, old, new)
    err = _error(src, path, match)
    assert err.where == where


def test_missing_row_and_file(src: Path) -> None:
    path = features_dir(src) / "hold_effort.txt"
    lines = path.read_text().splitlines()
    path.write_text("\n".join(lines[:-1]) + "\n")
    _error(src, path, r"1 missing: \(3, 5\)")
    path.unlink()
    _error(src, path, "expected this file to exist")


def test_vgg_rows_must_match_their_ids(src: Path) -> None:
    ids = features_dir(src) / "look_vgg_ids.txt"
    _edit(ids, "2,1\n3,1\n", "3,1\n2,1\n")
    err = _error(src, features_dir(src) / "look_vgg.txt", "expected the image of orange_plastic_ball trial 1")
    assert err.where == "line 1, column 1"
    _edit(ids, "3,1\n2,1\n", "2,1\n")
    _error(src, ids, r"1 missing: \(3, 1\)")


def test_object_list_problems(src: Path) -> None:
    path = src / "data" / "ijcai2016" / "object_list.csv"
    _edit(path, "orange_plastic_ball,3", "orange_plastic_ball,4")
    _error(src, path, "expected object ids 1..3")
    _edit(path, "orange_plastic_ball,4", "Pink_crayon_bank,3")
    _error(src, path, "expected unique names, 'Pink_crayon_bank' repeats")


def test_not_an_ijcai_folder(tmp_path: Path) -> None:
    with pytest.raises(DataFormatError, match="object_list"):
        load_ijcai2016(tmp_path)


@pytest.mark.realdata
def test_real_ijcai2016(shared_data: Path) -> None:
    ds = load_ijcai2016(shared_data / "ijcai2016-32obj")
    assert len(ds.objects) == 32
    assert list(ds.objects)[:2] == ["diced_tomatoes_can_full", "small_orange_bug_repellent"]
    assert ds.objects["Pink_crayon_bank"].category == "Pink_crayon_bank"
    assert len([r for r in ds.records if r.behavior != "look"]) == 1120
    assert len(ds.context("look", "vgg")) == 160 and len(ds) == 1280
    assert {m: s.dimension for m, s in ds.modality_specs.items()} == DIMS
    words = [w for o in ds.objects.values() for w in o.properties["words"]]  # type: ignore[union-attr]
    negative = [w for o in ds.objects.values() for w in o.properties["words_negative"]]  # type: ignore[union-attr]
    assert len(words) == 428 and len(negative) == 311
    assert len(set(words) | set(negative)) == 105
    assert ds.info.extra["effort_position_identical"] == list(IJCAI2016_BEHAVIORS)
    assert ds.info.extra["action_costs"]["look"] == [0.8, 0.8]
    assert ds.info.extra["action_costs"]["grasp"] == [4.3, 22.0]
    X = np.loadtxt(shared_data / "ijcai2016-32obj/data/ijcai2016/sensorimotor_features/lift_audio.txt", delimiter=",")
    ctx = ds.context("lift", "audio")
    np.testing.assert_array_equal(ctx.X, X[:, 2:])  # type: ignore[arg-type]


# -- bad inputs of the fault campaign (issue 16) ---------------------------------------
@pytest.mark.parametrize("text", ["", "name,id\n"])
def test_empty_object_list_is_named(src: Path, text: str) -> None:
    # It used to pass, and labels.csv was blamed for expecting "object ids 1..0".
    path = src / "data" / "ijcai2016" / "object_list.csv"
    path.write_text(text)
    _error(src, path, "expected rows 'name,id'")


@pytest.mark.parametrize(
    ("name", "text", "match"),
    [
        ("labels.csv", "predicate,1,2,3\n", "expected at least one predicate row"),
        ("action_costs.txt", "", "expected rows 'behavior,cost,cost'"),
    ],
)
def test_tables_without_rows_are_errors(src: Path, name: str, text: str, match: str) -> None:
    path = src / "data" / "ijcai2016" / name
    path.write_text(text)
    _error(src, path, match)


def test_cell_over_the_csv_field_limit(src: Path) -> None:
    path = features_dir(src) / "drop_audio.txt"
    _edit(path, "2,3,", "2,3," + "1" * 140_000 + ",")
    err = _error(src, path, "at most 131072 characters")
    assert err.where == "line 8" and len(str(err)) < 500


@pytest.mark.parametrize("rel", ["labels.csv", "action_costs.txt", "sensorimotor_features/lift_audio.txt"])
def test_loop_or_directory_where_a_file_is_expected(src: Path, rel: str) -> None:
    path = src / "data" / "ijcai2016" / rel
    path.unlink()
    path.symlink_to(path.name)
    _error(src, path, "expected a file, found a symbolic link loop")
    path.unlink()
    path.mkdir()
    _error(src, path, "expected a file, found a directory")
