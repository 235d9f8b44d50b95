"""The rosbag2 importer, on tiny bags written with rosbags' own Writer."""

from __future__ import annotations

import functools
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
import pytest

pytest.importorskip("rosbags")

from rosbags.rosbag2 import StoragePlugin, Writer

from sensorimotor.data.importers import IMPORTERS, load_source
from sensorimotor.data.importers.rosbag2 import (
    DEFAULT_AUDIO_FORMAT,
    AudioFormat,
    _typestore,
    decode_pcm,
    load_rosbag2,
    modality_key,
)
from sensorimotor.data.store import open_dataset, save_dataset
from sensorimotor.errors import DataFormatError, SensorimotorError

T0 = 1_700_000_000 * 1_000_000_000  # the bag's first message, epoch ns
MS = 1_000_000
JOINTS = ("shoulder", "elbow", "wrist")
AUDIO_RATE = 8000
CHUNK = 400  # audio frames per AudioData message: 50 ms at 8 kHz


def _store() -> Any:
    # The importer's own store, with the audio messages registered: the bag is written
    # with the same definitions it is read with.
    return _typestore()


STORE = _store()


def joint_values(i: int) -> tuple[np.ndarray, np.ndarray]:
    """Positions and efforts of JointState message i."""
    return np.array([0.1 * i, np.sin(i / 10), -1.0 + i / 1000]), np.array([i + 0.5, -i, 2.0 * i])


def wrench_values(i: int) -> np.ndarray:
    return np.array([i, i + 0.1, i + 0.2, -i, -i - 0.1, -i - 0.2], dtype=np.float64)


def audio_ints(n: int) -> np.ndarray:
    """The int16 audio samples 0..n-1 (an arbitrary pattern covering the full range)."""
    return (((np.arange(n, dtype=np.int64) * 7919) % 65536) - 32768).astype(np.int16)


@dataclass
class BagSpec:
    """What to write: ~3 s of 100 Hz JointState and WrenchStamped, 8 kHz audio."""

    seconds: float = 3.0
    wrench_seconds: float = 3.0
    audio_info: bool = True
    audio_rate: int = AUDIO_RATE
    info_rate: int | None = None  # the rate AudioInfo states, when not audio_rate
    coding: str = "wave"
    stamp_offset_ns: int = 0  # added to JointState stamps (another clock)
    drop_joints: tuple[int, ...] = ()
    zero_stamps: Callable[[int], bool] = field(default=lambda i: False)
    names_at: Callable[[int], tuple[str, ...]] = field(default=lambda i: JOINTS)
    storage: StoragePlugin = StoragePlugin.SQLITE3
    nan_at: int | None = None  # a JointState message with a NaN position


def write_bag(path: Path, spec: BagSpec | None = None) -> Path:
    spec = spec or BagSpec()
    ts = STORE.types
    header = ts["std_msgs/msg/Header"]
    stamp_t = ts["builtin_interfaces/msg/Time"]
    vec = ts["geometry_msgs/msg/Vector3"]

    def hdr(ns: int) -> Any:
        return header(stamp=stamp_t(sec=ns // 10**9, nanosec=ns % 10**9), frame_id="base")

    n = round(spec.seconds * 100)
    with Writer(path, version=9, storage_plugin=spec.storage) as w:
        js = w.add_connection("/joint_states", "sensor_msgs/msg/JointState", typestore=STORE)
        ft = w.add_connection("/wrist_ft", "geometry_msgs/msg/WrenchStamped", typestore=STORE)
        au = w.add_connection("/audio", "audio_common_msgs/msg/AudioData", typestore=STORE)
        chat = w.add_connection("/chatter", "std_msgs/msg/String", typestore=STORE)
        if spec.audio_info:
            info = w.add_connection(
                "/audio_info", "audio_common_msgs/msg/AudioInfo", typestore=STORE
            )
            msg = ts["audio_common_msgs/msg/AudioInfo"](
                channels=1,
                sample_rate=spec.info_rate or spec.audio_rate,
                sample_format="S16LE",
                bitrate=128000,
                coding_format=spec.coding,
            )
            w.write(info, T0 + 1, STORE.serialize_cdr(msg, "audio_common_msgs/msg/AudioInfo"))
        n_chunks = round(spec.seconds * spec.audio_rate / CHUNK)
        chunk_ns = CHUNK * 10**9 // spec.audio_rate
        pcm = audio_ints(n_chunks * CHUNK)
        for k in range(n_chunks):
            data = pcm[k * CHUNK : (k + 1) * CHUNK].astype("<i2").view(np.uint8)
            msg = ts["audio_common_msgs/msg/AudioData"](data=data)
            w.write(
                au, T0 + k * chunk_ns, STORE.serialize_cdr(msg, "audio_common_msgs/msg/AudioData")
            )
        for i in range(n):
            t = T0 + i * 10 * MS
            if i not in spec.drop_joints:
                pos, eff = joint_values(i)
                if i == spec.nan_at:
                    pos[1] = np.nan
                msg = ts["sensor_msgs/msg/JointState"](
                    header=hdr(0 if spec.zero_stamps(i) else t + spec.stamp_offset_ns),
                    name=list(spec.names_at(i)),
                    position=pos,
                    velocity=np.zeros(0),
                    effort=eff,
                )
                w.write(js, t + 1 * MS, STORE.serialize_cdr(msg, "sensor_msgs/msg/JointState"))
            if i < spec.wrench_seconds * 100:
                f = wrench_values(i)
                msg = ts["geometry_msgs/msg/WrenchStamped"](
                    header=hdr(t + 5 * MS),
                    wrench=ts["geometry_msgs/msg/Wrench"](force=vec(*f[:3]), torque=vec(*f[3:])),
                )
                w.write(ft, t + 6 * MS, STORE.serialize_cdr(msg, "geometry_msgs/msg/WrenchStamped"))
        msg = ts["std_msgs/msg/String"](data="hello")
        w.write(chat, T0 + 100 * MS, STORE.serialize_cdr(msg, "std_msgs/msg/String"))
    return path


MANIFEST = """start,end,object,behavior,trial
0.5,1.5,cup,lift,1
1.5,2.5,cup,shake,1
0.2625,1.0,ball,lift,2
"""


def write(path: Path, text: str) -> Path:
    path.write_text(text)
    return path


@pytest.fixture(scope="module")
def bag(tmp_path_factory: pytest.TempPathFactory) -> Path:
    return write_bag(tmp_path_factory.mktemp("bag") / "session1")


@pytest.fixture(scope="module")
def manifest(tmp_path_factory: pytest.TempPathFactory) -> Path:
    return write(tmp_path_factory.mktemp("manifest") / "manifest.csv", MANIFEST)


def _error(
    tmp_path: Path, bag: Path, manifest_text: str, objects_text: str | None = None
) -> DataFormatError:
    m = write(tmp_path / "m.csv", manifest_text)
    o = None if objects_text is None else write(tmp_path / "objects.csv", objects_text)
    with pytest.raises(DataFormatError) as info:
        load_rosbag2(bag, manifest=m, objects=o)
    return info.value


# -- the happy path -------------------------------------------------------------------
def test_loads_streams_with_shapes_channels_and_rates(bag: Path, manifest: Path) -> None:
    ds = load_rosbag2(bag, manifest=manifest)
    assert len(ds) == 3
    assert set(ds.modalities) == {
        "joint_states.position",
        "joint_states.effort",
        "wrist_ft",
        "audio",
    }
    specs = ds.modality_specs
    assert specs["joint_states.position"].channels == JOINTS
    assert specs["joint_states.position"].units == ("rad",) * 3
    assert specs["joint_states.effort"].units == ("N*m",) * 3
    assert specs["wrist_ft"].channels == (
        "force.x",
        "force.y",
        "force.z",
        "torque.x",
        "torque.y",
        "torque.z",
    )
    assert specs["wrist_ft"].units == ("N", "N", "N", "N*m", "N*m", "N*m")
    assert specs["joint_states.position"].rate == 100.0
    assert specs["wrist_ft"].rate == 100.0
    assert specs["audio"].rate == AUDIO_RATE
    assert all(specs[m].description for m in ds.modalities)

    it = ds.interaction("cup/lift/1")
    assert (it.start, it.end) == (0.5, 1.5)
    assert it.signals["joint_states.position"].samples.shape == (100, 3)
    assert it.signals["wrist_ft"].samples.shape == (100, 6)
    audio = it.signals["audio"]
    assert audio.samples.shape == (8000, 1)
    assert audio.samples.dtype == np.float32
    assert audio.channels == ("ch0",) and audio.units == ("1",)
    assert float(np.abs(audio.samples).max()) <= 1.0
    assert it.metadata["timing"]["joint_states.position"]["offset_s"] == 0.0
    assert it.metadata["timing"]["wrist_ft"]["offset_s"] == pytest.approx(0.005)


def test_values_equal_what_was_written_in_the_window(bag: Path, manifest: Path) -> None:
    ds = load_rosbag2(bag, manifest=manifest)
    it = ds.interaction("ball/lift/2")  # [0.2625, 1.0): joints 27..99, audio 2100..7999
    pos = np.stack([joint_values(i)[0] for i in range(27, 100)])
    eff = np.stack([joint_values(i)[1] for i in range(27, 100)])
    np.testing.assert_array_equal(it.signals["joint_states.position"].samples, pos)
    np.testing.assert_array_equal(it.signals["joint_states.effort"].samples, eff)
    # Wrench stamps are at 5 ms past each 10 ms: 0.265 .. 0.995 -> messages 26..99.
    wrench = np.stack([wrench_values(i) for i in range(26, 100)])
    np.testing.assert_array_equal(it.signals["wrist_ft"].samples, wrench)
    expected = audio_ints(8000)[2100:8000].astype(np.float32)[:, None] / 32768
    np.testing.assert_array_equal(it.signals["audio"].samples, expected)


def test_info_lists_ignored_topics_and_timing(bag: Path, manifest: Path) -> None:
    ds = load_rosbag2(bag, manifest=manifest)
    extra = ds.info.extra
    assert extra["ignored_topics"] == ["/chatter"]
    topic = extra["topics"]["/joint_states"]
    assert topic["time_source"] == "header"
    assert topic["rate"] == 100.0
    assert topic["period_std_s"] == pytest.approx(0.0)
    assert extra["topics"]["/audio"]["audio_info_topic"] == "/audio_info"
    assert ds.objects["cup"].category == "cup"


def test_round_trip_through_the_store(bag: Path, manifest: Path, tmp_path: Path) -> None:
    ds = load_rosbag2(bag, manifest=manifest)
    back = open_dataset(save_dataset(ds, tmp_path / "ds"))
    assert len(back) == len(ds)
    for a in ds:
        b = back.interaction(a.id)
        assert (b.object, b.behavior, b.trial, b.start, b.end) == (
            a.object,
            a.behavior,
            a.trial,
            a.start,
            a.end,
        )
        for m, s in a.signals.items():
            np.testing.assert_array_equal(b.signals[m].samples, s.samples)
            assert (b.signals[m].rate, b.signals[m].channels) == (s.rate, s.channels)
    assert back.modality_specs["audio"].rate == AUDIO_RATE
    assert back.info.extra["ignored_topics"] == ["/chatter"]


def test_registry_and_load_source(bag: Path, manifest: Path) -> None:
    assert IMPORTERS["rosbag2"].loader.endswith("rosbag2:load_rosbag2")
    assert len(load_source("rosbag2", bag, manifest=manifest)) == 3


def test_absolute_times_and_objects_csv(bag: Path, tmp_path: Path) -> None:
    t0 = T0 / 1e9
    m = write(
        tmp_path / "m.csv",
        "start_abs,end_abs,object,behavior,trial,note\n"
        f"{t0 + 0.5:.3f},{t0 + 1.5:.3f},cup,lift,1,x\n",
    )
    o = write(
        tmp_path / "objects.csv",
        "name,category,weight[g],material,words\n"
        "cup,container,120,ceramic,red;cup\n"
        "bowl,container,,,\n",
    )
    ds = load_rosbag2(bag, manifest=m, objects=o)
    it = ds.interaction("cup/lift/1")
    assert (it.start, it.end) == (0.5, 1.5)
    assert it.signals["joint_states.position"].n_timepoints == 100
    assert ds.objects["cup"].category == "container"
    assert ds.objects["cup"].number("weight") == 120.0
    assert "weight" not in ds.objects["bowl"].properties
    assert ds.property_specs["weight"].unit == "g"
    assert ds.objects["cup"].properties["material"] == "ceramic"
    assert ds.objects["cup"].properties["words"] == ("red", "cup")
    assert ds.objects["bowl"].properties == {}


def test_mcap_storage_and_default_audio_format(tmp_path: Path) -> None:
    spec = BagSpec(seconds=1.0, audio_info=False, audio_rate=16000, storage=StoragePlugin.MCAP)
    bag = write_bag(tmp_path / "bag", spec)
    assert list(bag.glob("*.mcap"))
    m = write(tmp_path / "m.csv", "start,end,object,behavior,trial\n0.2,0.6,cup,lift,1\n")
    ds = load_rosbag2(bag, manifest=m)
    it = ds.interaction("cup/lift/1")
    assert it.signals["joint_states.position"].n_timepoints == 40
    # Without AudioInfo, the documented default: mono S16LE at 16 kHz.
    assert ds.modality_specs["audio"].rate == DEFAULT_AUDIO_FORMAT.sample_rate == 16000
    assert ds.info.extra["topics"]["/audio"]["audio_info_topic"] is None
    expected = audio_ints(16000)[3200:9600].astype(np.float32)[:, None] / 32768
    np.testing.assert_array_equal(it.signals["audio"].samples, expected)


def test_audio_that_does_not_fit_its_rate(tmp_path: Path) -> None:
    # 16 kHz audio that AudioInfo calls 8 kHz: twice the samples the window's duration holds.
    bag = write_bag(tmp_path / "bag", BagSpec(seconds=1.0, audio_rate=16000, info_rate=8000))
    err = _error(tmp_path, bag, "start,end,object,behavior,trial\n0.2,0.6,cup,lift,1\n")
    assert err.where == "line 2" and "expected about 3200 audio samples" in err.expected


def test_receive_times_when_stamps_are_never_set(tmp_path: Path) -> None:
    bag = write_bag(tmp_path / "bag", BagSpec(seconds=1.0, zero_stamps=lambda i: True))
    m = write(tmp_path / "m.csv", "start,end,object,behavior,trial\n0.2,0.6,cup,lift,1\n")
    ds = load_rosbag2(bag, manifest=m)
    assert ds.info.extra["topics"]["/joint_states"]["time_source"] == "receive"
    it = ds.interaction("cup/lift/1")
    # Received 1 ms after each stamp: messages 20..59 still fall in [0.2, 0.6).
    assert it.metadata["timing"]["joint_states.position"]["offset_s"] == pytest.approx(0.001)
    np.testing.assert_array_equal(
        it.signals["joint_states.position"].samples[0], joint_values(20)[0]
    )


# -- helpers ---------------------------------------------------------------------------
def test_modality_key() -> None:
    assert modality_key("/joint_states") == "joint_states"
    assert modality_key("/robot/wrist ft") == "robot.wrist_ft"
    assert modality_key("/_private/x") == "private.x"


def test_audio_info_companion_topic() -> None:
    from sensorimotor.data.importers.rosbag2 import _audio_info_for, _Collector

    def infos(*topics: str) -> dict[str, _Collector]:
        return {t: _Collector(t, "audio_common_msgs/msg/AudioInfo") for t in topics}

    pick = _audio_info_for
    both = infos("/audio/audio_info", "/mic/audio_info")
    assert pick("/audio/audio", both).topic == "/audio/audio_info"
    assert pick("/audio", infos("/audio_info", "/mic/audio_info")).topic == "/audio_info"
    assert pick("/mic", infos("/mic_info", "/audio_info")).topic == "/mic_info"
    assert pick("/mic", infos("/elsewhere/info")).topic == "/elsewhere/info"  # the only one
    assert pick("/mic", infos("/a/audio_info", "/b/audio_info")) is None


@pytest.mark.parametrize(
    ("fmt", "raw", "expected"),
    [
        ("U8", [0, 128, 255], [-1.0, 0.0, 127 / 128]),
        ("S8", [0x80, 0, 0x7F], [-1.0, 0.0, 127 / 128]),
        ("S16LE", [0x00, 0x80, 0xFF, 0x7F], [-1.0, 32767 / 32768]),
        ("S16BE", [0x80, 0x00, 0x7F, 0xFF], [-1.0, 32767 / 32768]),
        ("S24LE", [0x00, 0x00, 0x80, 0x01, 0x00, 0x00], [-1.0, 1 / 8388608]),
        ("S32LE", [0, 0, 0, 0x80], [-1.0]),
        ("F32LE", list(np.array([0.25], "<f4").view(np.uint8)), [0.25]),
        ("F32BE", list(np.array([-0.5], ">f4").view(np.uint8)), [-0.5]),
    ],
)
def test_decode_pcm(fmt: str, raw: list[int], expected: list[float]) -> None:
    out = decode_pcm(np.array(raw, dtype=np.uint8), AudioFormat(1, 8000, fmt))
    assert out.dtype == np.float32
    np.testing.assert_allclose(out[:, 0], expected, rtol=1e-6)


def test_decode_pcm_interleaved_channels() -> None:
    raw = np.array([1, 2, 3, 4], dtype="<i2").view(np.uint8)
    out = decode_pcm(raw, AudioFormat(2, 8000, "S16LE"))
    np.testing.assert_array_equal(out * 32768, [[1, 2], [3, 4]])


# -- errors ----------------------------------------------------------------------------
def test_manifest_missing_columns(tmp_path: Path, bag: Path) -> None:
    err = _error(tmp_path, bag, "start,end,object,trial\n0.5,1.5,cup,1\n")
    assert err.path == str(tmp_path / "m.csv") and err.where == "line 1"
    assert "missing behavior" in err.expected


def test_manifest_both_time_conventions(tmp_path: Path, bag: Path) -> None:
    err = _error(tmp_path, bag, "start,end,start_abs,end_abs,object,behavior,trial\n")
    assert "not both" in err.expected


def test_end_not_after_start(tmp_path: Path, bag: Path) -> None:
    err = _error(
        tmp_path, bag, "start,end,object,behavior,trial\n0.5,1.5,cup,lift,1\n1.0,1.0,cup,lift,2\n"
    )
    assert err.where == "line 3" and "expected end > start" in err.expected


def test_window_outside_the_bag(tmp_path: Path, bag: Path) -> None:
    err = _error(tmp_path, bag, "start,end,object,behavior,trial\n2.5,10,cup,lift,1\n")
    assert err.where == "line 2" and "inside the bag's time span" in err.expected
    err = _error(tmp_path, bag, "start,end,object,behavior,trial\n-0.5,1,cup,lift,1\n")
    assert "inside the bag's time span" in err.expected


def test_duplicate_object_behavior_trial(tmp_path: Path, bag: Path) -> None:
    err = _error(
        tmp_path, bag, "start,end,object,behavior,trial\n0.5,1,cup,lift,1\n1,1.5,cup,lift,1\n"
    )
    assert err.where == "line 3" and "also on line 2" in err.expected


@pytest.mark.parametrize(
    ("row", "where", "fragment"),
    [
        ("x,1.5,cup,lift,1", "line 2, column 'start'", "expected a number"),
        ("0.5,1.5,cup,lift,one", "line 2, column 'trial'", "expected an integer"),
        ("0.5,1.5,cup,lift now,1", "line 2, column 'behavior'", "letters, digits"),
        ("0.5,1.5,,lift,1", "line 2, column 'object'", "object name"),
        ("0.5,1.5,cup,lift", "line 2", "expected 5 cells"),
    ],
)
def test_malformed_manifest_rows(
    tmp_path: Path, bag: Path, row: str, where: str, fragment: str
) -> None:
    err = _error(tmp_path, bag, f"start,end,object,behavior,trial\n{row}\n")
    assert err.where == where and fragment in err.expected


def test_empty_manifest(tmp_path: Path, bag: Path) -> None:
    assert "at least one row" in _error(tmp_path, bag, "start,end,object,behavior,trial\n").expected
    assert "header" in _error(tmp_path, bag, "").expected


def test_unknown_object_with_objects_csv(tmp_path: Path, bag: Path) -> None:
    err = _error(
        tmp_path,
        bag,
        "start,end,object,behavior,trial\n0.5,1.5,mug,lift,1\n",
        "name,category\ncup,container\n",
    )
    assert err.path == str(tmp_path / "m.csv") and err.where == "line 2, column 'object'"
    assert "'mug'" in err.expected


@pytest.mark.parametrize(
    ("objects", "where", "fragment"),
    [
        ("name,weight[g]\ncup,1\n", "line 1", "'category'"),
        ("name,category,weight[]\ncup,c,1\n", "line 1, column 3", "unit inside the brackets"),
        (
            "name,category,weight[g]\ncup,c,heavy\n",
            "line 2, column 'weight[g]'",
            "expected a number",
        ),
        ("name,category\ncup,c\ncup,d\n", "line 3", "duplicate object"),
        ("name,category\ncup,\n", "line 2, column 'category'", "category"),
    ],
)
def test_malformed_objects_csv(
    tmp_path: Path, bag: Path, objects: str, where: str, fragment: str
) -> None:
    err = _error(tmp_path, bag, "start,end,object,behavior,trial\n0.5,1.5,cup,lift,1\n", objects)
    assert (
        err.path == str(tmp_path / "objects.csv")
        and err.where is not None
        and err.where.startswith(where)
        and fragment in err.expected
    )


def test_window_without_samples_of_a_stream(tmp_path: Path) -> None:
    bag = write_bag(tmp_path / "bag", BagSpec(wrench_seconds=1.0))
    err = _error(tmp_path, bag, "start,end,object,behavior,trial\n1.5,2.5,cup,lift,1\n")
    assert err.where == "line 2" and "'/wrist_ft'" in err.expected and "found none" in err.expected
    err = _error(tmp_path, bag, "start,end,object,behavior,trial\n0.5,1.5,cup,lift,1\n")
    assert "'/wrist_ft'" in err.expected and "cover the window" in err.expected


def test_irregular_stamps(tmp_path: Path) -> None:
    bag = write_bag(tmp_path / "bag", BagSpec(drop_joints=(70, 71)))
    err = _error(tmp_path, bag, "start,end,object,behavior,trial\n0.5,1.5,cup,lift,1\n")
    assert (
        err.where == "line 2"
        and "regular stamps" in err.expected
        and "'/joint_states'" in err.expected
    )
    # A gap outside every window does no harm.
    m = write(tmp_path / "ok.csv", "start,end,object,behavior,trial\n1.0,2.0,cup,lift,1\n")
    assert len(load_rosbag2(bag, manifest=m)) == 1


def test_some_stamps_missing(tmp_path: Path) -> None:
    bag = write_bag(tmp_path / "bag", BagSpec(seconds=1.0, zero_stamps=lambda i: i == 30))
    err = _error(tmp_path, bag, "start,end,object,behavior,trial\n0.2,0.6,cup,lift,1\n")
    assert err.path == str(bag) and err.where == "topic '/joint_states', message index 30"


def test_stamps_on_another_clock(tmp_path: Path) -> None:
    bag = write_bag(tmp_path / "bag", BagSpec(seconds=1.0, stamp_offset_ns=-T0))  # sim time
    err = _error(tmp_path, bag, "start,end,object,behavior,trial\n0.2,0.6,cup,lift,1\n")
    assert err.path == str(bag) and err.where == "topic '/joint_states'"
    assert "on the bag's clock" in err.expected


def test_compressed_audio_is_refused(tmp_path: Path) -> None:
    bag = write_bag(tmp_path / "bag", BagSpec(seconds=1.0, coding="mp3"))
    err = _error(tmp_path, bag, "start,end,object,behavior,trial\n0.2,0.6,cup,lift,1\n")
    assert err.where == "topic '/audio_info'" and "'mp3'" in err.expected


def test_bag_without_supported_topics(tmp_path: Path) -> None:
    bag = tmp_path / "bag"
    with Writer(bag, version=9) as w:
        chat = w.add_connection("/chatter", "std_msgs/msg/String", typestore=STORE)
        msg = STORE.types["std_msgs/msg/String"](data="hi")
        w.write(chat, T0, STORE.serialize_cdr(msg, "std_msgs/msg/String"))
    err = _error(tmp_path, bag, "start,end,object,behavior,trial\n0,0.5,cup,lift,1\n")
    assert err.path == str(bag) and "JointState, WrenchStamped or AudioData" in err.expected


def test_joint_names_changing(tmp_path: Path) -> None:
    names = ("shoulder", "elbow", "hand")
    bag = write_bag(
        tmp_path / "bag", BagSpec(seconds=1.0, names_at=lambda i: names if i >= 42 else JOINTS)
    )
    err = _error(tmp_path, bag, "start,end,object,behavior,trial\n0.2,0.6,cup,lift,1\n")
    assert err.path == str(bag) and err.where == "topic '/joint_states', message index 42"
    assert "same joint names" in err.expected


def test_not_a_bag(tmp_path: Path, manifest: Path) -> None:
    empty = tmp_path / "empty"
    empty.mkdir()
    text = write(tmp_path / "notes.txt", "hello")
    for path in (empty, text, tmp_path / "missing"):
        with pytest.raises(DataFormatError) as info:
            load_rosbag2(path, manifest=manifest)
        assert info.value.path == str(path) and "ROS 2 bag" in info.value.expected


# -- bad inputs of the fault campaign (issue 16) ---------------------------------------
def test_nan_in_a_window_names_the_bag_topic_and_message(tmp_path: Path) -> None:
    # It used to name the interaction only.
    bag = write_bag(tmp_path / "bag", BagSpec(seconds=1.0, nan_at=42))
    err = _error(tmp_path, bag, "start,end,object,behavior,trial\n0.2,0.6,cup,lift,1\n")
    assert err.path == str(bag) and err.where == "topic '/joint_states', message index 42"
    assert "finite" in err.expected and "nan in channel 'elbow'" in err.expected and "m.csv line 2" in err.expected
    assert "cup/lift/1" in err.expected
    # Outside every window it does no harm.
    m = write(tmp_path / "ok.csv", "start,end,object,behavior,trial\n0.5,0.9,cup,lift,1\n")
    assert len(load_rosbag2(bag, manifest=m)) == 1


def _without_rosbags(monkeypatch: pytest.MonkeyPatch) -> None:
    """Make rosbags unimportable, as if it were not installed, for this test only."""
    import sys

    from sensorimotor.data.importers import rosbag2

    class NotInstalled:
        @staticmethod
        def find_spec(name: str, *args: object) -> None:
            if name == "rosbags" or name.startswith("rosbags."):
                raise ModuleNotFoundError(f"No module named {name!r}", name=name)

    for name in [m for m in sys.modules if m == "rosbags" or m.startswith("rosbags.")]:
        monkeypatch.delitem(sys.modules, name)
    monkeypatch.setattr(sys, "meta_path", [NotInstalled(), *sys.meta_path])
    # A fresh cache, so that the store is built (and rosbags imported) again.
    monkeypatch.setattr(rosbag2, "_typestore", functools.cache(rosbag2._typestore.__wrapped__))


def test_without_rosbags_the_error_names_the_extra(
    bag: Path, manifest: Path, tmp_path: Path, monkeypatch: pytest.MonkeyPatch, capsys: pytest.CaptureFixture[str]
) -> None:
    # A ModuleNotFoundError from _typestore used to reach the generic fallback.
    from sensorimotor.cli import main
    from sensorimotor.optional import MissingExtraError

    _without_rosbags(monkeypatch)
    with pytest.raises(MissingExtraError, match=r"pip install 'sensorimotor\[ros\]'"):
        load_rosbag2(bag, manifest=manifest)
    rc = main(["data", "import", "rosbag2", str(bag), str(tmp_path / "d"), "--manifest", str(manifest), "--quiet"])
    err = capsys.readouterr().err.splitlines()
    assert rc == 2 and len(err) == 1 and "sensorimotor[ros]" in err[0] and "--debug" not in err[0]
    assert not (tmp_path / "d").exists()


def test_without_manifest_option(bag: Path, tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    # The CLI leaves out an option not given: load_rosbag2 used to fail with TypeError.
    from sensorimotor.cli import main

    assert main(["data", "import", "rosbag2", str(bag), str(tmp_path / "d"), "--quiet"]) == 2
    err = capsys.readouterr().err.splitlines()
    assert len(err) == 1 and "--manifest" in err[0] and "--debug" not in err[0]
    with pytest.raises(SensorimotorError, match="--manifest"):
        load_rosbag2(bag)


@pytest.mark.parametrize("kind", ["loop", "directory"])
def test_manifest_that_is_a_loop_or_a_directory(bag: Path, tmp_path: Path, kind: str) -> None:
    m = tmp_path / "m.csv"
    if kind == "loop":
        m.symlink_to(m.name)
    else:
        m.mkdir()
    with pytest.raises(DataFormatError, match="expected a file, found") as info:
        load_rosbag2(bag, manifest=m)
    assert info.value.path == str(m)


@pytest.mark.parametrize(
    ("row", "where", "fragment"),
    [
        ("0.5,1.5,cup,lift,1e20", "line 2, column 'trial'", "expected an integer"),
        ("0.5,1.5,cup,lift," + "1" * 140_000, "line 2", "at most 131072 characters"),
    ],
)
def test_manifest_trial_out_of_range_and_huge_cell(
    tmp_path: Path, bag: Path, row: str, where: str, fragment: str
) -> None:
    err = _error(tmp_path, bag, f"start,end,object,behavior,trial\n{row}\n")
    assert err.where == where and fragment in err.expected and len(str(err)) < 500


def test_bag_metadata_errors_are_one_line(tmp_path: Path, manifest: Path) -> None:
    bag = write_bag(tmp_path / "bag", BagSpec(seconds=1.0))
    (bag / "metadata.yaml").write_bytes(b"\x01@junk\n" + (bag / "metadata.yaml").read_bytes())
    with pytest.raises(DataFormatError) as info:
        load_rosbag2(bag, manifest=manifest)
    assert "\n" not in str(info.value) and "metadata.yaml" in str(info.value)


def test_nan_in_float_audio_names_the_chunk(tmp_path: Path) -> None:
    from sensorimotor.data.importers.rosbag2 import _AudioStream, _Window

    # 4 chunks of 400 F32LE frames at 8 kHz (50 ms each); chunk 2 holds a NaN.
    samples = np.zeros(1600, dtype="<f4")
    samples[2 * 400 + 17] = np.nan
    stream = _AudioStream(
        "mic", "/mic", T0 + np.arange(4) * 50 * MS, np.arange(5) * 400, samples.view(np.uint8),
        AudioFormat(1, 8000, "F32LE"), "",
    )  # fmt: skip
    window = _Window(3, "cup", "lift", 1, T0, T0 + 200 * MS)
    with pytest.raises(DataFormatError) as info:
        stream.cut(window, tmp_path / "m.csv", "b")
    err = info.value
    assert err.path == "b" and err.where == "topic '/mic', message index 2"
    assert "m.csv line 3 (cup/lift/1), got nan in channel 'ch0'" in err.expected


def test_names_csv_renames_streams(bag: Path, manifest: Path, tmp_path: Path) -> None:
    names = tmp_path / "names.csv"
    names.write_text("modality,imported_as,note\ntorque,joint_states.effort,x\naudio,audio,same\n")
    ds = load_rosbag2(bag, manifest=manifest, names=names)
    assert set(ds.modalities) == {"joint_states.position", "torque", "wrist_ft", "audio"}
    plain = load_rosbag2(bag, manifest=manifest)
    it, ref = ds.interaction("cup/lift/1"), plain.interaction("cup/lift/1")
    assert np.array_equal(it.signals["torque"].samples, ref.signals["joint_states.effort"].samples)
    assert ds.modality_specs["torque"].units == ("N*m",) * 3


@pytest.mark.parametrize(
    ("text", "match"),
    [
        ("imported_as,modality\nnope,torque\n", r"line 2, column 'imported_as': expected one of the bag's streams"),
        ("imported,modality\naudio,sound\n", r"line 1: expected columns imported_as and modality"),
        ("imported_as,modality\naudio,\n", r"line 2: expected a modality name"),
        ("imported_as,modality\naudio,a\naudio,b\n", r"line 3: expected 'audio' once"),
        ("imported_as,modality\naudio,wrist_ft\n", r"two streams would be 'wrist_ft'"),
        ("", r"line 1: expected a header"),
    ],
)
def test_a_bad_names_csv_is_one_line(bag: Path, manifest: Path, tmp_path: Path, text: str, match: str) -> None:
    names = tmp_path / "names.csv"
    names.write_text(text)
    with pytest.raises(DataFormatError, match=match) as exc:
        load_rosbag2(bag, manifest=manifest, names=names)
    assert str(names) in str(exc.value) and "\n" not in str(exc.value)
