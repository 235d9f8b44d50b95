"""The lerobot importer, on datasets written by the lerobot package itself (lerobot_fixtures/)."""

from __future__ import annotations

import importlib.util
import json
import shutil
import sys
from collections.abc import Callable
from pathlib import Path
from types import ModuleType
from typing import Any

import numpy as np
import pyarrow as pa
import pyarrow.compute as pc
import pyarrow.parquet as pq
import pytest

from sensorimotor.data.importers import IMPORTERS, load_source
from sensorimotor.data.importers.lerobot import load_lerobot, modality_key
from sensorimotor.data.store import open_dataset, save_dataset
from sensorimotor.errors import DataFormatError, SensorimotorError

FIXTURES = Path(__file__).parent / "lerobot_fixtures"
VERSIONS = ("v2.1", "v3.0")
PATTERN = r"(?P<behavior>\w+) the (?P<object>.+)"
STREAMS = ("observation.state", "observation.effort", "observation.wrench", "observation.current", "action")
IDS = ("red sponge/squeeze/1", "blue cup/shake/1", "red sponge/squeeze/2", "red sponge/shake/1")


def _fixture_script() -> ModuleType:
    """make_fixtures.py, which says what the fixtures hold (it imports lerobot only when writing)."""
    spec = importlib.util.spec_from_file_location("lerobot_make_fixtures", FIXTURES / "make_fixtures.py")
    assert spec is not None and spec.loader is not None
    module = importlib.util.module_from_spec(spec)
    sys.modules[spec.name] = module
    spec.loader.exec_module(module)
    return module


MAKE = _fixture_script()


def copy_fixture(version: str, tmp_path: Path) -> Path:
    return Path(shutil.copytree(FIXTURES / version, tmp_path / f"ds-{version}"))


def write(path: Path, text: str) -> Path:
    path.write_text(text, encoding="utf-8")
    return path


def edit_info(root: Path, change: Callable[[dict[str, Any]], None]) -> None:
    path = root / "meta/info.json"
    info = json.loads(path.read_text())
    change(info)
    path.write_text(json.dumps(info, indent=4))


def data_file(root: Path, version: str, episode: int = 1) -> Path:
    if version == "v2.1":
        return root / f"data/chunk-000/episode_{episode:06d}.parquet"
    return root / "data/chunk-000/file-000.parquet"


def edit_table(path: Path, change: Callable[[pa.Table], pa.Table]) -> None:
    pq.write_table(change(pq.read_table(path)), path)


def one_line_error(exc: pytest.ExceptionInfo[BaseException], *parts: str) -> str:
    text = str(exc.value)
    assert "\n" not in text, text
    for part in parts:
        assert part in text, text
    return text


# -- what is read ---------------------------------------------------------------------------
@pytest.mark.parametrize("version", VERSIONS)
def test_reads_episodes_channels_and_fps(version: str) -> None:
    ds = load_lerobot(FIXTURES / version, task_pattern=PATTERN)
    assert tuple(r.id for r in ds.records) == IDS
    assert [r.metadata["episode_index"] for r in ds.records] == [0, 1, 2, 3]
    assert ds.interaction("blue cup/shake/1").metadata["tasks"] == ["shake the blue cup"]
    assert set(ds.modalities) == set(STREAMS)
    specs = ds.modality_specs
    joints = ("shoulder", "elbow", "gripper")
    assert specs["observation.state"].channels == joints  # names as a list
    assert specs["observation.effort"].channels == joints  # names as {"motors": [...]}
    assert specs["observation.wrench"].channels == tuple(f"observation.wrench_{i}" for i in range(6))
    assert specs["observation.current"].channels == ("gripper",)
    assert all(specs[m].rate == MAKE.FPS == 10 for m in STREAMS)
    assert {o: ds.objects[o].category for o in ds.objects} == {"red sponge": "red sponge", "blue cup": "blue cup"}
    for record, (_, n_frames) in zip(ds.records, MAKE.EPISODES, strict=True):
        it = ds.interaction(record.id)
        assert all(it.signals[m].n_timepoints == n_frames for m in STREAMS)
    # Images, videos and non-float features are skipped, and said so.
    skipped = ds.info.extra["skipped_features"]
    assert set(skipped) == {"observation.button", "observation.images.wrist", "observation.images.front"}
    assert "video" in skipped["observation.images.front"] and "int64" in skipped["observation.button"]
    assert "observation.images.front" in ds.info.description
    assert ds.info.extra["codebase_version"] == version


@pytest.mark.parametrize("version", VERSIONS)
def test_values_equal_what_lerobot_wrote(version: str) -> None:
    # Against the seeded frames given to lerobot, and against the Parquet rows read here.
    root = FIXTURES / version
    ds = load_lerobot(root, task_pattern=PATTERN)
    for episode, (record, (_, n_frames)) in enumerate(zip(ds.records, MAKE.EPISODES, strict=True)):
        it = ds.interaction(record.id)
        frames = MAKE.episode_frames(episode, n_frames)
        table = pq.read_table(data_file(root, version, episode))
        rows = table.filter(pc.equal(table.column("episode_index"), episode))
        for m in STREAMS:
            written = np.stack([f[m] for f in frames]).astype(np.float64)
            np.testing.assert_array_equal(it.signals[m].samples, written)
            stored = np.asarray(rows.column(m).to_pylist(), dtype=np.float64).reshape(n_frames, -1)
            np.testing.assert_array_equal(it.signals[m].samples, stored)
            assert it.signals[m].samples.dtype == np.float64


def test_both_versions_import_the_same() -> None:
    a, b = (load_lerobot(FIXTURES / v, task_pattern=PATTERN) for v in VERSIONS)
    assert [r.id for r in a.records] == [r.id for r in b.records]
    for r in a.records:
        for m in STREAMS:
            np.testing.assert_array_equal(
                a.interaction(r.id).signals[m].samples, b.interaction(r.id).signals[m].samples
            )


@pytest.mark.parametrize("version", VERSIONS)
def test_round_trip_through_the_store(version: str, tmp_path: Path) -> None:
    ds = load_lerobot(FIXTURES / version, task_pattern=PATTERN)
    back = open_dataset(save_dataset(ds, tmp_path / "ds"))
    assert [r.id for r in back.records] == list(IDS)
    for a in ds:
        b = back.interaction(a.id)
        for m, s in a.signals.items():
            np.testing.assert_array_equal(b.signals[m].samples, s.samples)
            assert (b.signals[m].rate, b.signals[m].channels) == (s.rate, s.channels)
    assert back.info.extra["skipped_features"] == ds.info.extra["skipped_features"]


def test_registry_cli_and_load_source(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    from sensorimotor.cli import main

    assert IMPORTERS["lerobot"].loader.endswith("lerobot:load_lerobot")
    assert len(load_source("lerobot", FIXTURES / "v3.0", task_pattern=PATTERN)) == 4
    assert main(["data", "formats"]) == 0
    assert "lerobot" in capsys.readouterr().out
    dest = tmp_path / "d"
    args = ["data", "import", "lerobot", str(FIXTURES / "v2.1"), str(dest), "--quiet"]
    assert main([*args, "--object-from", "task", "--behavior", "explore"]) == 0
    assert sorted(open_dataset(dest).objects) == [
        "shake the blue cup",
        "shake the red sponge",
        "squeeze the red sponge",
    ]
    # Without a source for the object, one line naming the options.
    assert main(["data", "import", "lerobot", str(FIXTURES / "v2.1"), str(tmp_path / "e"), "--quiet"]) == 2
    err = capsys.readouterr().err.splitlines()
    assert len(err) == 1 and "--mapping" in err[0] and "--object-from" in err[0]


def test_modality_key() -> None:
    assert modality_key("observation.state") == "observation.state"
    assert modality_key("observation/ft wrist") == "observation_ft_wrist"
    assert modality_key("_x") == "x"


# -- objects, behaviours and trials ---------------------------------------------------------
@pytest.mark.parametrize("version", VERSIONS)
def test_fields_of_the_episode(version: str, tmp_path: Path) -> None:
    ds = load_lerobot(FIXTURES / version, object_from="task", behavior_from="task")
    assert ds.records[0].object == "squeeze the red sponge" and ds.records[0].behavior == "squeeze_the_red_sponge"
    assert [r.trial for r in ds.records] == [1, 1, 2, 1]
    # A column of the episodes table.
    root = copy_fixture(version, tmp_path)
    names = ["sponge", "cup", "sponge", "sponge"]
    if version == "v2.1":
        path = root / "meta/episodes.jsonl"
        rows = [json.loads(line) for line in path.read_text().splitlines()]
        path.write_text("".join(json.dumps({**r, "object": n}) + "\n" for r, n in zip(rows, names, strict=True)))
    else:
        path = next((root / "meta/episodes").glob("*/*.parquet"))
        edit_table(path, lambda t: t.append_column("object", pa.array(names)))
    ds = load_lerobot(root, object_from="object", behavior="press")
    assert [r.id for r in ds.records] == ["sponge/press/1", "cup/press/1", "sponge/press/2", "sponge/press/3"]
    with pytest.raises(DataFormatError) as exc:
        load_lerobot(root, object_from="colour", behavior="press")
    one_line_error(exc, "'colour'", "--object-from", "'object'")


def test_mapping_csv(tmp_path: Path) -> None:
    m = write(
        tmp_path / "m.csv",
        "episode_index,object,behavior,trial,note\n3,sponge,shake,7,x\n0,sponge,squeeze,1,\n1,cup,shake,1,\n2,sponge,squeeze,2,\n",
    )
    ds = load_lerobot(FIXTURES / "v3.0", mapping=m)
    assert [r.id for r in ds.records] == ["sponge/squeeze/1", "cup/shake/1", "sponge/squeeze/2", "sponge/shake/7"]
    # Objects from the mapping, the behaviour from an option, trials counted in episode order.
    m2 = write(tmp_path / "m2.csv", "episode_index,object\n0,a\n1,b\n2,a\n3,a\n")
    ds = load_lerobot(FIXTURES / "v2.1", mapping=m2, behavior="poke")
    assert [r.id for r in ds.records] == ["a/poke/1", "b/poke/1", "a/poke/2", "a/poke/3"]


@pytest.mark.parametrize(
    ("text", "parts"),
    [
        ("episode_index,object,behavior\n0,a,x\n1,a,x\n2,a,x\n", ("m.csv", "episode 3 has none")),
        ("episode_index,object,behavior\n0,a,x\n1,a,x\n2,a,x\n3,a,x\n4,a,x\n", ("line 6", "got 4")),
        ("episode_index,object,behavior\n0,a,x\n0,b,x\n", ("line 3", "also on line 2")),
        ("episode_index,object,behavior,trial\n0,a,x,1\n1,a,x,1\n2,a,x,2\n3,a,x,3\n", ("line 3", "('a', 'x', 1)")),
        ("episode_index,thing\n0,a\n", ("line 1", "episode_index,object,behavior")),
        ("episode_index,object,behavior\n0,a,pick up\n", ("line 2", "'behavior'")),
        ("episode_index,object,behavior\n-1,a,x\n", ("line 2", "'episode_index'")),
        ("episode_index,object,behavior\n0,,x\n", ("line 2", "'object'", "empty")),
        ("episode_index,object,behavior\n", ("m.csv", "at least one row")),
    ],
)
def test_malformed_mapping(tmp_path: Path, text: str, parts: tuple[str, ...]) -> None:
    m = write(tmp_path / "m.csv", text)
    with pytest.raises(DataFormatError) as exc:
        load_lerobot(FIXTURES / "v2.1", mapping=m)
    one_line_error(exc, *parts)


def test_each_label_needs_exactly_one_source(tmp_path: Path) -> None:
    with pytest.raises(SensorimotorError, match="needs each episode's object") as exc:
        load_lerobot(FIXTURES / "v3.0", behavior="x")
    one_line_error(exc, "--mapping", "--object-from", "--task-pattern")
    with pytest.raises(SensorimotorError, match="needs each episode's behavior"):
        load_lerobot(FIXTURES / "v3.0", object_from="task")
    with pytest.raises(SensorimotorError, match="object twice: --object-from and --task-pattern group 'object'"):
        load_lerobot(FIXTURES / "v3.0", object_from="task", task_pattern=PATTERN)
    m = write(tmp_path / "m.csv", "episode_index,object,behavior\n0,a,x\n")
    with pytest.raises(SensorimotorError, match="behavior twice: --mapping column 'behavior' and --behavior"):
        load_lerobot(FIXTURES / "v3.0", mapping=m, behavior="x")
    with pytest.raises(SensorimotorError, match="expected a regular expression"):
        load_lerobot(FIXTURES / "v3.0", task_pattern="(", behavior="x")
    with pytest.raises(SensorimotorError, match="named group"):
        load_lerobot(FIXTURES / "v3.0", task_pattern=".*", behavior="x")
    with pytest.raises(DataFormatError, match="behavior 'pick up'"):
        load_lerobot(FIXTURES / "v3.0", object_from="task", behavior="pick up")


def test_a_task_that_does_not_match_the_pattern() -> None:
    with pytest.raises(DataFormatError) as exc:
        load_lerobot(FIXTURES / "v2.1", task_pattern=r"squeeze the (?P<object>.+)", behavior="squeeze")
    one_line_error(exc, "episodes.jsonl", "line 2", "'shake the blue cup'", "--task-pattern")


def test_objects_csv(tmp_path: Path) -> None:
    o = write(tmp_path / "objects.csv", "name,category,weight[g]\nred sponge,sponge,12\nblue cup,cup,80\nbowl,cup,\n")
    ds = load_lerobot(FIXTURES / "v3.0", task_pattern=PATTERN, objects=o)
    assert ds.objects["red sponge"].category == "sponge" and ds.objects["blue cup"].number("weight") == 80.0
    o2 = write(tmp_path / "o2.csv", "name,category\nred sponge,sponge\n")
    with pytest.raises(DataFormatError) as exc:
        load_lerobot(FIXTURES / "v3.0", task_pattern=PATTERN, objects=o2)
    one_line_error(exc, "o2.csv", "'blue cup'", "episode 1")


# -- malformed datasets ---------------------------------------------------------------------
def _load(root: Path) -> Any:
    return load_lerobot(root, task_pattern=PATTERN)


@pytest.mark.parametrize("version", VERSIONS)
def test_missing_info_json(version: str, tmp_path: Path) -> None:
    root = copy_fixture(version, tmp_path)
    (root / "meta/info.json").unlink()
    with pytest.raises(DataFormatError) as exc:
        _load(root)
    one_line_error(exc, "meta/info.json", "LeRobot dataset")
    with pytest.raises(DataFormatError, match=r"meta/info\.json"):
        _load(tmp_path)  # not a dataset at all


@pytest.mark.parametrize(
    ("change", "parts"),
    [
        (lambda i: i.update(codebase_version="v2.0"), ("'codebase_version'", "v2.1, v3.0", "'v2.0'")),
        (lambda i: i.pop("codebase_version"), ("'codebase_version'", "None")),
        (lambda i: i.update(fps=0), ("'fps'",)),
        (lambda i: i.update(total_episodes="4"), ("'total_episodes'",)),
        (lambda i: i.update(total_frames=41), ("'total_frames'", "42")),
        (lambda i: i["features"]["observation.state"].update(names=["a", "b"]), ("observation.state']", "3 names")),
        (lambda i: i["features"]["observation.effort"].update(names={"motors": ["a", "a", "b"]}), ("distinct", "'a'")),
        (lambda i: i["features"]["action"].update(names=7), ("features['action'].names",)),
        (lambda i: i["features"]["action"].update(shape=[0]), ("features['action'].shape",)),
        (lambda i: i["features"].pop("timestamp"), ("'features'", "timestamp")),
        (lambda i: i.update(data_path="../elsewhere.parquet"), ("'data_path'", "inside the dataset")),
        (lambda i: i.update(data_path="data/{nope}.parquet"), ("'data_path'", "template")),
    ],
)
@pytest.mark.parametrize("version", VERSIONS)
def test_malformed_info_json(
    version: str, tmp_path: Path, change: Callable[[dict[str, Any]], None], parts: tuple[str, ...]
) -> None:
    root = copy_fixture(version, tmp_path)
    edit_info(root, change)
    with pytest.raises(DataFormatError) as exc:
        _load(root)
    one_line_error(exc, "info.json", *parts)


@pytest.mark.parametrize("version", VERSIONS)
def test_a_data_file_that_does_not_match_info_json(version: str, tmp_path: Path) -> None:
    root = copy_fixture(version, tmp_path)
    path = data_file(root, version)
    edit_table(path, lambda t: t.drop_columns(["observation.wrench"]))
    with pytest.raises(DataFormatError) as exc:
        _load(root)
    one_line_error(exc, path.name, "columns", "missing observation.wrench")
    # A column info.json does not list.
    root = copy_fixture(version, tmp_path / "b")
    path = data_file(root, version)
    edit_table(path, lambda t: t.append_column("extra", pa.array(np.zeros(t.num_rows))))
    with pytest.raises(DataFormatError) as exc:
        _load(root)
    one_line_error(exc, path.name, "not in info.json: extra")


@pytest.mark.parametrize(
    ("change", "parts"),
    [
        # A shape that is not that of the values.
        (lambda i: i["features"]["action"].update(shape=[4], names=None), ("'action'", "shape [4]")),
        (lambda i: i["features"]["observation.current"].update(shape=[2], names=None), ("shape [2]",)),
        (lambda i: i["features"]["action"].update(shape=[3, 1], names=None), ("shape [3, 1]",)),
        # A float feature whose column holds integers.
        (lambda i: i["features"]["observation.button"].update(dtype="float32"), ("'observation.button'", "int64")),
    ],
)
@pytest.mark.parametrize("version", VERSIONS)
def test_a_column_whose_shape_or_type_does_not_match(
    version: str, tmp_path: Path, change: Callable[[dict[str, Any]], None], parts: tuple[str, ...]
) -> None:
    root = copy_fixture(version, tmp_path)
    edit_info(root, change)
    with pytest.raises(DataFormatError) as exc:
        _load(root)
    one_line_error(exc, ".parquet", *parts)


def test_an_episode_index_gap(tmp_path: Path) -> None:
    root = copy_fixture("v2.1", tmp_path)
    path = root / "meta/episodes.jsonl"
    lines = path.read_text().splitlines()
    path.write_text("\n".join(lines[:2] + lines[3:]) + "\n")
    with pytest.raises(DataFormatError) as exc:
        _load(root)
    one_line_error(exc, "episodes.jsonl", "episode 2 is missing")
    path.write_text("\n".join([*lines, lines[1]]) + "\n")
    with pytest.raises(DataFormatError) as exc:
        _load(root)
    one_line_error(exc, "line 5", "episode 1 is also at line 2")

    root = copy_fixture("v3.0", tmp_path)
    path = next((root / "meta/episodes").glob("*/*.parquet"))
    edit_table(path, lambda t: t.filter(pc.not_equal(t.column("episode_index"), 1)))
    with pytest.raises(DataFormatError) as exc:
        _load(root)
    one_line_error(exc, "meta/episodes", "episode 1 is missing")
    edit_info(root, lambda i: i.update(total_episodes=1))
    with pytest.raises(DataFormatError, match="found episode 2"):
        _load(root)


@pytest.mark.parametrize("version", VERSIONS)
def test_an_episode_whose_frames_are_missing(version: str, tmp_path: Path) -> None:
    root = copy_fixture(version, tmp_path)
    path = data_file(root, version)
    # Drop frame 4 of episode 1.
    edit_table(
        path,
        lambda t: t.filter(
            pc.invert(pc.and_(pc.equal(t.column("episode_index"), 1), pc.equal(t.column("frame_index"), 4)))
        ),
    )
    with pytest.raises(DataFormatError) as exc:
        _load(root)
    one_line_error(exc, path.name, "frames")
    # A data file that is not there at all.
    path.unlink()
    with pytest.raises(DataFormatError) as exc:
        _load(root)
    one_line_error(exc, path.name, "data file of episode")


def test_frames_out_of_order_and_a_length_that_does_not_match(tmp_path: Path) -> None:
    root = copy_fixture("v3.0", tmp_path)
    path = data_file(root, "v3.0")
    edit_table(path, lambda t: t.take(pa.array([*range(12), 13, 12, *range(14, t.num_rows)])))
    with pytest.raises(DataFormatError) as exc:
        _load(root)
    one_line_error(exc, "episode 1, row 0 of its frames", "frame_index 0..9")
    root = copy_fixture("v3.0", tmp_path / "b")
    path = next((root / "meta/episodes").glob("*/*.parquet"))
    edit_table(path, lambda t: t.set_column(2, "length", pa.array([12, 11, 10, 9])))
    with pytest.raises(DataFormatError) as exc:
        _load(root)
    one_line_error(exc, "file-000.parquet", "episode 1", "expected 11 frames", "found 10")
    # Rows of an episode that the episode table does not place in the file.
    root = copy_fixture("v3.0", tmp_path / "c")
    path = data_file(root, "v3.0")
    edit_table(path, lambda t: pa.concat_tables([t, t.slice(0, 2).set_column(9, "episode_index", pa.array([7, 7]))]))
    with pytest.raises(DataFormatError) as exc:
        _load(root)
    one_line_error(exc, "file-000.parquet", "'episode_index'", "episodes 0, 1, 2, 3", "2 rows of others")


def _set_column(t: pa.Table, name: str, values: Any, type: pa.DataType | None = None) -> pa.Table:
    i = t.schema.get_field_index(name)
    return t.set_column(i, t.schema.field(i), pa.array(values, type=type or t.schema.field(i).type))


@pytest.mark.parametrize("version", VERSIONS)
def test_non_monotonic_or_irregular_timestamps(version: str, tmp_path: Path) -> None:
    root = copy_fixture(version, tmp_path)
    path = data_file(root, version)
    table = pq.read_table(path)
    ts = table.column("timestamp").to_numpy().copy()
    first = 0 if version == "v2.1" else 12  # episode 1's first row
    ts[first + 3], ts[first + 4] = ts[first + 4], ts[first + 3]
    pq.write_table(_set_column(table, "timestamp", ts), path)
    with pytest.raises(DataFormatError) as exc:
        _load(root)
    one_line_error(exc, path.name, "'timestamp', episode 1, frame_index 4", "increasing")
    ts[first + 3], ts[first + 4] = ts[first + 4], ts[first + 3]
    ts[first + 5 :] += 0.5 * (ts < 10)[first + 5 :] * (np.arange(len(ts)) < first + 10)[first + 5 :]
    pq.write_table(_set_column(table, "timestamp", ts), path)
    with pytest.raises(DataFormatError) as exc:
        _load(root)
    one_line_error(exc, "episode 1, frame_index 5", "1/fps = 0.1 s apart")


@pytest.mark.parametrize("version", VERSIONS)
def test_nan_or_null_values(version: str, tmp_path: Path) -> None:
    root = copy_fixture(version, tmp_path)
    path = data_file(root, version)
    table = pq.read_table(path)
    current = table.column("observation.current").to_numpy().copy()
    first = 0 if version == "v2.1" else 12
    current[first + 2] = np.nan
    pq.write_table(_set_column(table, "observation.current", current), path)
    with pytest.raises(DataFormatError) as exc:
        _load(root)
    one_line_error(exc, "'observation.current', episode 1, frame_index 2", "finite", "'gripper'")
    values: list[Any] = table.column("observation.state").to_pylist()
    values[first] = None
    pq.write_table(_set_column(table, "observation.state", values), path)
    with pytest.raises(DataFormatError, match=r"observation\.state"):
        _load(root)


def test_a_file_that_is_not_parquet(tmp_path: Path) -> None:
    root = copy_fixture("v3.0", tmp_path)
    data_file(root, "v3.0").write_bytes(b"not parquet at all")
    with pytest.raises(DataFormatError) as exc:
        _load(root)
    one_line_error(exc, "file-000.parquet", "Parquet")
    root = copy_fixture("v2.1", tmp_path)
    (root / "meta/episodes.jsonl").write_text('{"episode_index": 0, "tasks": ["t"], "length": 3}\n{oops\n')
    with pytest.raises(DataFormatError) as exc:
        _load(root)
    one_line_error(exc, "episodes.jsonl", "line 2", "JSON")
    (root / "meta/episodes.jsonl").write_text('{"episode_index": 0, "tasks": "t", "length": 3}\n')
    with pytest.raises(DataFormatError, match="'tasks'"):
        _load(root)
    shutil.rmtree(root / "meta")
    (root / "meta").mkdir()
    (root / "meta/info.json").write_text("{")
    with pytest.raises(DataFormatError, match="expected JSON"):
        _load(root)


def test_v30_without_episode_tables(tmp_path: Path) -> None:
    root = copy_fixture("v3.0", tmp_path)
    shutil.rmtree(root / "meta/episodes")
    with pytest.raises(DataFormatError) as exc:
        _load(root)
    one_line_error(exc, "meta/episodes", "chunk-XXX/file-XXX.parquet")


# -- a dataset written now, by lerobot -------------------------------------------------------
def test_a_dataset_lerobot_writes_now(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    # Runs where lerobot is installed (not in the test lock: it pins an older torch), for
    # example: PYTHONPATH=src <lerobot venv>/bin/python -m pytest tests/data/importers/test_lerobot.py
    monkeypatch.setenv("HF_HUB_OFFLINE", "1")
    monkeypatch.setenv("HF_LEROBOT_HOME", str(tmp_path / "home"))
    pytest.importorskip("lerobot", reason="lerobot is not installed (it is not in the test lock)")
    from lerobot.datasets.lerobot_dataset import CODEBASE_VERSION

    episodes = (("lift the mug", 5), ("lift the box", 7), ("lift the mug", 6))
    root = MAKE.write_dataset(tmp_path / "fresh", episodes)
    ds = load_lerobot(root, task_pattern=PATTERN)
    assert ds.info.extra["codebase_version"] == CODEBASE_VERSION
    assert [r.id for r in ds.records] == ["mug/lift/1", "box/lift/1", "mug/lift/2"]
    for index, (record, (_, n)) in enumerate(zip(ds.records, episodes, strict=True)):
        written = np.stack([f["observation.state"] for f in MAKE.episode_frames(index, n)]).astype(np.float64)
        np.testing.assert_array_equal(ds.interaction(record.id).signals["observation.state"].samples, written)


# -- every file of the fixtures, damaged -------------------------------------------------------
#: Files the importer does not read (statistics, the task lists: every episode row lists its
#: tasks, and videos); damaging them changes nothing.
UNREAD = ("stats.json", "episodes_stats.jsonl", "tasks.jsonl", "tasks.parquet", ".mp4")


def _damage(path: Path, how: str) -> None:
    data = path.read_bytes()
    path.unlink()
    if how == "truncated":
        path.write_bytes(data[: len(data) // 2])
    elif how == "junk":
        path.write_bytes(b"\xff\xfe\x01@junk!~|;" + data[8:])
    elif how == "directory":
        path.mkdir()
    else:  # a symbolic link loop
        path.symlink_to(path.name)


@pytest.mark.parametrize("how", ["truncated", "junk", "directory", "loop"])
@pytest.mark.parametrize(
    ("version", "name"),
    [(v, str(p.relative_to(FIXTURES / v))) for v in VERSIONS for p in sorted((FIXTURES / v).rglob("*")) if p.is_file()],
)
def test_each_damaged_file_is_one_line_naming_it(version: str, name: str, how: str, tmp_path: Path) -> None:
    root = copy_fixture(version, tmp_path)
    _damage(root / name, how)
    if name.endswith(UNREAD):
        assert len(_load(root)) == 4
        return
    with pytest.raises(DataFormatError) as exc:
        _load(root)
    one_line_error(exc, Path(name).name)
