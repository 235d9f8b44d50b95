"""The "your own data" importers: features-csv, csv-wav, the shared objects.csv and the examples."""

from __future__ import annotations

import wave
from pathlib import Path

import numpy as np
import pytest

from sensorimotor.data.examples import EXAMPLES, example_path
from sensorimotor.data.examples.make_examples import write_examples
from sensorimotor.data.importers import load_source
from sensorimotor.data.importers.user_csv import (
    context_feature_names,
    load_csv_wav,
    load_features_csv,
    read_objects_csv,
    read_timeseries_csv,
    read_wav,
)
from sensorimotor.data.records import Quantity
from sensorimotor.data.store import open_dataset, save_dataset
from sensorimotor.errors import DataFormatError, InvalidOptionError

OBJECTS = (
    "name,category,weight[g],material,words\n"
    "cup_a,cup,120,plastic,red;cup\n"
    "cup_b,cup,300,,blue\n"
    "ball,ball,45.5,rubber,\n"
)


def _files(root: Path, files: dict[str, str]) -> Path:
    root.mkdir(parents=True, exist_ok=True)
    for name, text in files.items():
        (root / name).parent.mkdir(parents=True, exist_ok=True)
        (root / name).write_text(text, encoding="utf-8")
    return root


def _raises(fn: object, src: Path, file: str, where: str | None, match: str) -> DataFormatError:
    """Assert ``fn(src)`` raises a DataFormatError naming ``file`` and ``where``, matching ``match``."""
    with pytest.raises(DataFormatError, match=match) as info:
        fn(src)  # type: ignore[operator]
    err = info.value
    assert err.path is not None and Path(err.path).name == file, err
    if where is not None:
        assert err.where is not None and where in err.where, err
    return err


# -- objects.csv ---------------------------------------------------------------------------
def test_objects_csv_convention(tmp_path: Path) -> None:
    path = _files(tmp_path, {"objects.csv": OBJECTS}) / "objects.csv"
    objects, props = read_objects_csv(path)
    assert [o.name for o in objects] == ["cup_a", "cup_b", "ball"]
    assert props["weight"].type == "number" and props["weight"].unit == "g"
    assert props["material"].type == "string" and props["words"].type == "words"
    assert objects[0].properties == {
        "weight": Quantity(120, "g"),
        "material": "plastic",
        "words": ("red", "cup"),
    }
    assert "material" not in objects[1].properties  # an empty cell: the object lacks it
    assert "words" not in objects[2].properties
    assert objects[2].number("weight") == 45.5


@pytest.mark.parametrize(
    ("text", "where", "match"),
    [
        ("name,weight[g]\na,1\n", "line 1", "expected a column 'category'"),
        ("name,category,name\na,b,c\n", "line 1, column 3", "duplicate column 'name'"),
        ("name,category\na,x\nb,y\na,z\n", "line 4, column 'name'", r"duplicate object 'a' \(also on line 2\)"),
        ("name,category,weight[g]\na,x,heavy\n", "line 2, column 'weight[g]'", "expected a number, got 'heavy'"),
        ("name,category,weight[g]\na,x,nan\n", "line 2, column 'weight[g]'", "expected a finite number"),
        ("name,category,weight[]\na,x,1\n", "line 1, column 3", "expected a unit"),
        ("name,category,w[g\na,x,1\n", "line 1, column 3", "expected a property column"),
        ("name,category,bad name\na,x,1\n", "line 1, column 3", "expected a name of letters"),
        ("name,category\na,x,extra\n", "line 2", "expected 2 columns as in the header, found 3"),
        ("name,category\n,x\n", "line 2, column 'name'", "expected an object name"),
        ("name,category\na,\n", "line 2, column 'category'", "expected a category"),
        ("name,category\n", None, "expected at least one object"),
        ("", None, "empty file"),
    ],
)
def test_objects_csv_errors(tmp_path: Path, text: str, where: str | None, match: str) -> None:
    path = _files(tmp_path, {"objects.csv": text}) / "objects.csv"
    _raises(read_objects_csv, path, "objects.csv", where, match)


# -- features-csv --------------------------------------------------------------------------
FEATS = "object,trial,f1,f2\ncup_a,1,0.5,1\ncup_a,2,0.25,2\nball,1,3,4\n"


def _features_dir(tmp_path: Path, **extra: str) -> Path:
    files = {"objects.csv": OBJECTS, "lift_haptic.csv": FEATS}
    files.update({k.replace("__", "."): v for k, v in extra.items()})
    return _files(tmp_path / "feats", files)


def test_features_csv_loads(tmp_path: Path) -> None:
    src = _features_dir(
        tmp_path,
        lift_grasp_fingers__csv="object,trial,a,b,c\ncup_b,7,1,2,3\n",
        lift_slow_audio__csv="object,trial,m1\ncup_a,1,9\n",
        contexts__csv="file,behavior,modality\nlift_slow_audio.csv,lift_slow,audio\n",
        press_haptic__csv="object,trial,f1,f2\nball,1,5,6\n",
    )
    ds = load_features_csv(src)
    assert set(ds.contexts()) == {
        ("lift", "haptic"),
        ("lift", "grasp_fingers"),  # split at the first underscore
        ("lift_slow", "audio"),  # from contexts.csv
        ("press", "haptic"),
    }
    ctx = ds.context("lift", "haptic")
    assert list(ctx.ids) == ["cup_a/lift/1", "cup_a/lift/2", "ball/lift/1"]
    np.testing.assert_array_equal(ctx.X, [[0.5, 1], [0.25, 2], [3, 4]])
    assert list(ctx.categories) == ["cup", "cup", "ball"]
    assert ds.modality_specs["grasp_fingers"].dimension == 3
    assert "f1, f2" in ds.modality_specs["haptic"].description
    assert ds.info.extra["feature_names"]["haptic"] == ["f1", "f2"]
    assert ds.interaction("cup_b/lift/7").features["grasp_fingers"].shape == (3,)
    assert ds.property_specs["weight"].unit == "g"
    assert len(load_source("features-csv", src)) == len(ds)


@pytest.mark.parametrize(
    ("text", "where", "match"),
    [
        ("object,trial,f1,f2\nmug,1,1,2\n", "line 2, column 'object'", "unknown object 'mug'"),
        ("object,trial,f1,f2\nball,1,1,2\nball,1,3,4\n", "line 3", r"duplicate \(object, trial\).*line 2"),
        ("object,trial,f1,f2\nball,1,1,x\n", "line 2, column 'f2'", "expected a number, got 'x'"),
        ("object,trial,f1,f2\nball,1,nan,2\n", "line 2, column 'f1'", "expected a finite number, got 'nan'"),
        ("object,trial,f1,f2\nball,1,,2\n", "line 2, column 'f1'", "expected a number, found an empty cell"),
        ("object,trial,f1,f2\nball,1,1\n", "line 2", "expected 4 columns as in the header, found 3"),
        ("object,trial,f1,f1\nball,1,1,2\n", "line 1, column 4", "duplicate column 'f1'"),
        ("object,f1,f2\nball,1,2\n", "line 1", "expected the header to start with object,trial"),
        ("object,trial\nball,1\n", "line 1", "expected at least one feature column"),
        ("object,trial,f1,f2\nball,one,1,2\n", "line 2, column 'trial'", "expected an integer"),
        ("object,trial,f1,f2\n", None, "expected at least one row"),
    ],
)
def test_features_csv_context_errors(tmp_path: Path, text: str, where: str | None, match: str) -> None:
    src = _features_dir(tmp_path, press_audio__csv=text)
    _raises(load_features_csv, src, "press_audio.csv", where, match)


def test_features_csv_missing_objects(tmp_path: Path) -> None:
    src = _files(tmp_path / "feats", {"lift_haptic.csv": FEATS})
    _raises(load_features_csv, src, "objects.csv", None, "expected this objects table to exist")


def test_features_csv_objects_errors_surface(tmp_path: Path) -> None:
    src = _features_dir(tmp_path, objects__csv="name,category,weight[g]\nball,ball,light\n")
    _raises(load_features_csv, src, "objects.csv", "line 2, column 'weight[g]'", "expected a number")


def test_features_csv_per_behavior_feature_counts(tmp_path: Path) -> None:
    # A feature set reduced per context: haptic has 2 features in lift and 3 in press.
    src = _features_dir(tmp_path, press_haptic__csv="object,trial,p1,p2,p3\nball,1,1,2,3\ncup_a,1,4,5,6\n")
    ds = load_features_csv(src)
    spec = ds.modality_specs["haptic"]
    assert spec.dimension is None and dict(spec.dimensions) == {"lift": 2, "press": 3}
    assert (spec.feature_dimension("lift"), spec.feature_dimension("press")) == (2, 3)
    assert ds.context("lift", "haptic").X.shape == (3, 2)
    np.testing.assert_array_equal(ds.context("press", "haptic").X, [[4, 5, 6], [1, 2, 3]])  # objects.csv order
    assert ds.info.extra["feature_names"]["haptic"] == {"lift": ["f1", "f2"], "press": ["p1", "p2", "p3"]}
    assert context_feature_names(ds, "press", "haptic") == ["p1", "p2", "p3"]
    assert "3 in press (p1, p2, p3)" in spec.description
    stored = open_dataset(save_dataset(ds, tmp_path / "stored"))
    assert stored.modality_specs["haptic"] == spec
    assert context_feature_names(stored, "lift", "haptic") == ["f1", "f2"]
    np.testing.assert_array_equal(stored.context("press", "haptic").X, ds.context("press", "haptic").X)


def test_features_csv_per_behavior_feature_names(tmp_path: Path) -> None:
    # The same number of features under other names: one dimension, names per behaviour.
    src = _features_dir(tmp_path, press_haptic__csv="object,trial,f2,f1\nball,1,1,2\n")
    ds = load_features_csv(src)
    assert ds.modality_specs["haptic"].dimension == 2 and not ds.modality_specs["haptic"].dimensions
    assert ds.info.extra["feature_names"]["haptic"] == {"lift": ["f1", "f2"], "press": ["f2", "f1"]}
    assert context_feature_names(ds, "press", "haptic") == ["f2", "f1"]


def test_features_csv_feature_names_of_one_list(tmp_path: Path) -> None:
    # Every behaviour with the same features: one list, as before per-context lists existed.
    ds = load_features_csv(_features_dir(tmp_path, press_haptic__csv="object,trial,f1,f2\nball,1,1,2\n"))
    assert ds.info.extra["feature_names"] == {"haptic": ["f1", "f2"]}
    assert ds.modality_specs["haptic"].description == "2 features per trial (f1, f2), from features-csv"
    assert context_feature_names(ds, "press", "haptic") == ["f1", "f2"]
    assert context_feature_names(ds, "press", "audio") is None
    assert context_feature_names(load_source("csv-wav", example_path("csv-wav")), "press", "audio") is None


def test_features_csv_bad_file_name(tmp_path: Path) -> None:
    src = _features_dir(tmp_path, notes__csv="object,trial,f1\nball,1,1\n")
    _raises(load_features_csv, src, "notes.csv", None, r"<behavior>_<modality>\.csv")


def test_features_csv_bad_behavior_name(tmp_path: Path) -> None:
    src = _features_dir(tmp_path)
    (src / "contexts.csv").write_text("file,behavior,modality\nlift_haptic.csv,li ft,haptic\n")
    _raises(load_features_csv, src, "contexts.csv", "line 2, column 'behavior'", "expected a name")


def test_features_csv_contexts_missing_file(tmp_path: Path) -> None:
    src = _features_dir(tmp_path, contexts__csv="file,behavior,modality\nnope.csv,a,b\n")
    _raises(load_features_csv, src, "contexts.csv", "line 2, column 'file'", "expected an existing CSV")


def test_features_csv_contexts_bad_header(tmp_path: Path) -> None:
    src = _features_dir(tmp_path, contexts__csv="file,behaviour,modality\n")
    _raises(load_features_csv, src, "contexts.csv", "line 1", "expected the columns file,behavior,modality")


def test_features_csv_same_context_twice(tmp_path: Path) -> None:
    src = _features_dir(
        tmp_path,
        other__csv=FEATS,
        contexts__csv="file,behavior,modality\nother.csv,lift,haptic\n",
    )
    _raises(load_features_csv, src, "lift_haptic.csv", None, "context lift/haptic is also read from other.csv")


def test_features_csv_no_context_files(tmp_path: Path) -> None:
    src = _files(tmp_path / "feats", {"objects.csv": OBJECTS})
    _raises(load_features_csv, src, "feats", None, "expected at least one context file")


# -- csv-wav -------------------------------------------------------------------------------
def _wav(path: Path, data: np.ndarray, rate: int = 8000, width: int = 2) -> Path:
    """Write integer samples of shape (n,) or (n, channels)."""
    path.parent.mkdir(parents=True, exist_ok=True)
    data = data[:, None] if data.ndim == 1 else data
    if width == 1:
        raw = (data + 128).astype(np.uint8).tobytes()
    elif width == 3:
        b = data.astype("<i4").view(np.uint8).reshape(-1, 4)[:, :3]
        raw = b.tobytes()
    else:
        raw = data.astype({2: "<i2", 4: "<i4"}[width]).tobytes()
    with wave.open(str(path), "wb") as w:
        w.setnchannels(data.shape[1])
        w.setsampwidth(width)
        w.setframerate(rate)
        w.writeframes(raw)
    return path


def _series(n: int = 5, rate: float = 100.0, header: str = "time,fx[N],fy[N]", channels: int = 2) -> str:
    rows = [header] + [
        ",".join([f"{i / rate:.4f}", *(f"{0.1 * i + c:.3f}" for c in range(channels))]) for i in range(n)
    ]
    return "\n".join(rows) + "\n"


def _recordings(tmp_path: Path, manifest: str | None = None, objects: bool = True) -> Path:
    root = tmp_path / "rec"
    files = {
        "ft/a1.csv": _series(),
        "ft/a2.csv": _series(6),
        "ft/b1.csv": _series(4),
    }
    if objects:
        files["objects.csv"] = OBJECTS
    _files(root, files)
    _wav(root / "snd" / "a1.wav", np.array([0, 16384, -32768, 32767], dtype=np.int16))
    _wav(root / "snd" / "b1.wav", np.zeros(10, dtype=np.int16))
    if manifest is None:
        manifest = (
            "object,behavior,trial,start,end,ft,audio\n"
            "cup_a,push,1,0.5,1.5,ft/a1.csv,snd/a1.wav\n"
            "cup_a,push,2,,,ft/a2.csv,\n"
            "ball,push,1,3,4,ft/b1.csv,snd/b1.wav\n"
        )
    (root / "manifest.csv").write_text(manifest, encoding="utf-8")
    return root


def test_csv_wav_loads(tmp_path: Path) -> None:
    root = _recordings(tmp_path)
    ds = load_csv_wav(root)
    assert [r.id for r in ds.records] == ["cup_a/push/1", "cup_a/push/2", "ball/push/1"]
    a1 = ds.interaction("cup_a/push/1")
    assert (a1.start, a1.end) == (0.5, 1.5)
    ft = a1.signals["ft"]
    assert ft.rate == 100.0 and ft.channels == ("fx", "fy") and ft.units == ("N", "N")
    np.testing.assert_allclose(ft.samples[:, 1], 1 + 0.1 * np.arange(5))
    audio = a1.signals["audio"]
    assert audio.rate == 8000.0 and audio.units == ("1",) and audio.channels == ("audio",)
    assert audio.samples.dtype == np.float32
    np.testing.assert_allclose(audio.samples[:, 0], [0, 0.5, -1, 32767 / 32768])
    a2 = ds.interaction("cup_a/push/2")
    assert set(a2.signals) == {"ft"} and a2.start is None
    assert a2.metadata["files"] == {"ft": "ft/a2.csv"}
    assert ds.objects["ball"].category == "ball" and ds.property_specs["weight"].unit == "g"
    assert ds.modality_specs["ft"].rate == 100.0
    # a manifest given as a file, and objects.csv left out: category = object name
    (root / "objects.csv").unlink()
    ds2 = load_csv_wav(root / "manifest.csv")
    assert ds2.objects["cup_a"].category == "cup_a" and len(ds2.objects) == 2
    assert len(load_source("csv-wav", root)) == 3


def test_csv_wav_round_trip(tmp_path: Path) -> None:
    ds = load_csv_wav(_recordings(tmp_path))
    back = open_dataset(save_dataset(ds, tmp_path / "store"))
    a, b = ds.interaction("cup_a/push/1"), back.interaction("cup_a/push/1")
    np.testing.assert_array_equal(a.signals["audio"].samples, b.signals["audio"].samples)
    assert (b.start, b.end) == (0.5, 1.5)


def test_wav_sample_widths_and_channels(tmp_path: Path) -> None:
    stereo = np.array([[0, -32768], [16384, 32767]], dtype=np.int16)
    audio = read_wav(_wav(tmp_path / "s.wav", stereo, rate=16000))
    assert audio.samples.shape == (2, 2) and audio.rate == 16000.0 and audio.bits == 16
    assert audio.encoding == "PCM"
    np.testing.assert_allclose(audio.samples, stereo / 32768)
    for width, values in ((1, [-128, 0, 127]), (3, [-(1 << 23), 0, 1 << 22]), (4, [-(1 << 31), 1 << 30, 0])):
        arr = np.array(values, dtype=np.int64)
        audio = read_wav(_wav(tmp_path / f"w{width}.wav", arr, width=width))
        assert audio.bits == 8 * width
        np.testing.assert_allclose(audio.samples[:, 0], arr / float(1 << (8 * width - 1)), rtol=1e-6)


def test_stereo_channel_names(tmp_path: Path) -> None:
    root = _recordings(tmp_path, "object,behavior,trial,mic\nball,tap,1,s.wav\n")
    _wav(root / "s.wav", np.zeros((4, 2), dtype=np.int16))
    assert load_csv_wav(root).interaction("ball/tap/1").signals["mic"].channels == ("audio1", "audio2")


def test_timeseries_units_optional_and_rate_rounding(tmp_path: Path) -> None:
    text = "time[s],x,y[m]\n" + "".join(f"{i * 0.0333:.4f},{i},{2 * i}\n" for i in range(31))
    path = _files(tmp_path, {"t.csv": text}) / "t.csv"
    samples, rate, channels, units = read_timeseries_csv(path)
    assert channels == ("x", "y") and units == ("", "m") and samples.shape == (31, 2)
    assert rate == pytest.approx(1 / 0.0333)
    path.write_text("time,x\n" + "".join(f"{i / 50:.3f},{i}\n" for i in range(11)))
    assert read_timeseries_csv(path)[1] == 50.0


HEAD = "object,behavior,trial,ft\n"


@pytest.mark.parametrize(
    ("series", "where", "match"),
    [
        ("time,fx\n0,1\n0.01,x\n", "line 3, column 'fx'", "expected a number, got 'x'"),
        ("time,fx\n0,1\n0.01,\n", "line 3, column 'fx'", "found an empty cell"),
        ("time,fx\n0,1\n0.01,1\n0.01,2\n", "line 4, column 'time'", "expected time to increase strictly"),
        ("time,fx\n0,1\n0.02,1\n0.01,2\n", "line 4, column 'time'", "expected time to increase strictly"),
        ("time,fx\n0,1\n0.01,1\n0.02,2\n0.05,3\n", "line 5, column 'time'", "expected uniform sampling"),
        ("t,fx\n0,1\n0.01,2\n", "line 1, column 1", "expected 'time'"),
        ("time\n0\n0.01\n", "line 1", "expected at least one channel"),
        ("time,fx\n0,1\n", None, "expected at least 2 samples"),
        ("time,fx\n0,1\n0.01,1,2\n", "line 3", "expected 2 columns"),
        ("time,fx,fx\n0,1,1\n0.01,1,1\n", "line 1, column 3", "duplicate column 'fx'"),
    ],
)
def test_csv_series_errors(tmp_path: Path, series: str, where: str | None, match: str) -> None:
    root = _recordings(tmp_path, HEAD + "ball,tap,1,bad.csv\n")
    (root / "bad.csv").write_text(series)
    _raises(load_csv_wav, root, "bad.csv", where, match)


@pytest.mark.parametrize(
    ("manifest", "where", "match"),
    [
        (HEAD + "ball,tap,1,missing.csv\n", "line 2, column 'ft'", "expected the referenced file 'missing.csv'"),
        (HEAD + "ball,tap,1,ft/a1.mp3\n", "line 2, column 'ft'", "expected a .csv or .wav file"),
        (HEAD + "ball,tap,1,ft/a1.csv\nball,tap,1,ft/a2.csv\n", "line 3", r"duplicate \(object, behavior, trial\)"),
        (HEAD + "mug,tap,1,ft/a1.csv\n", "line 2, column 'object'", "unknown object 'mug'"),
        (HEAD + "ball,t ap,1,ft/a1.csv\n", "line 2, column 'behavior'", "expected a name"),
        (HEAD + "ball,tap,x,ft/a1.csv\n", "line 2, column 'trial'", "expected an integer"),
        (HEAD + "ball,tap,1,\n", "line 2", "expected at least one file"),
        (HEAD + "ball,tap,1\n", "line 2", "expected 4 columns"),
        (HEAD, None, "expected at least one row"),
        ("object,behavior,trial\nball,tap,1\n", "line 1", "expected at least one modality column"),
        ("object,trial,ft\nball,1,ft/a1.csv\n", "line 1", "expected a column 'behavior'"),
        ("object,behavior,trial,f t\nball,tap,1,ft/a1.csv\n", "line 1, column 4", "expected a name"),
        (
            "object,behavior,trial,start,end,ft\nball,tap,1,2,1,ft/a1.csv\n",
            "line 2, column 'end'",
            "expected end >= start",
        ),
        ("object,behavior,trial,start,ft\nball,tap,1,soon,ft/a1.csv\n", "line 2, column 'start'", "expected a number"),
    ],
)
def test_manifest_errors(tmp_path: Path, manifest: str, where: str | None, match: str) -> None:
    _raises(load_csv_wav, _recordings(tmp_path, manifest), "manifest.csv", where, match)


def test_missing_manifest(tmp_path: Path) -> None:
    (tmp_path / "empty").mkdir()
    _raises(load_csv_wav, tmp_path / "empty", "manifest.csv", None, "expected a manifest")


def test_truncated_wav(tmp_path: Path) -> None:
    root = _recordings(tmp_path, "object,behavior,trial,mic\nball,tap,1,t.wav\n")
    data = _wav(root / "t.wav", np.arange(100, dtype=np.int16)).read_bytes()
    (root / "t.wav").write_bytes(data[:-50])
    _raises(load_csv_wav, root, "t.wav", "data", r"expected 100 frames as the header says, found 75")


@pytest.mark.parametrize("content", [b"", b"RIFF\x10\x00\x00\x00WAVE", b"not a wav file at all, just text"])
def test_unreadable_wav(tmp_path: Path, content: bytes) -> None:
    root = _recordings(tmp_path, "object,behavior,trial,mic\nball,tap,1,t.wav\n")
    (root / "t.wav").write_bytes(content)
    _raises(load_csv_wav, root, "t.wav", "header", "expected a PCM or float WAV file")


def test_empty_wav(tmp_path: Path) -> None:
    root = _recordings(tmp_path, "object,behavior,trial,mic\nball,tap,1,t.wav\n")
    _wav(root / "t.wav", np.zeros(0, dtype=np.int16))
    _raises(load_csv_wav, root, "t.wav", "data", "expected at least one audio frame")


def _two_trials(tmp_path: Path, first: str, second: str, column: str = "ft") -> Path:
    return _recordings(tmp_path, f"object,behavior,trial,{column}\nball,tap,1,{first}\nball,tap,2,{second}\n")


def test_channel_count_mismatch(tmp_path: Path) -> None:
    root = _two_trials(tmp_path, "ft/a1.csv", "three.csv")
    (root / "three.csv").write_text(_series(header="time,fx[N],fy[N],fz[N]", channels=3))
    _raises(load_csv_wav, root, "three.csv", None, "expected 2 channels for modality 'ft' as in a1.csv, found 3")


def test_channel_names_mismatch(tmp_path: Path) -> None:
    root = _two_trials(tmp_path, "ft/a1.csv", "other.csv")
    (root / "other.csv").write_text(_series(header="time,fx[N],fy[lbf]"))
    _raises(load_csv_wav, root, "other.csv", "header", r"expected channels fx\[N\], fy\[N\]")


def test_wav_channel_count_mismatch(tmp_path: Path) -> None:
    root = _two_trials(tmp_path, "snd/a1.wav", "st.wav", "mic")
    _wav(root / "st.wav", np.zeros((3, 2), dtype=np.int16))
    _raises(load_csv_wav, root, "st.wav", None, "expected 1 channels for modality 'mic'")


def test_wav_rate_mismatch(tmp_path: Path) -> None:
    root = _two_trials(tmp_path, "snd/a1.wav", "fast.wav", "mic")
    _wav(root / "fast.wav", np.zeros(4, dtype=np.int16), rate=16000)
    _raises(load_csv_wav, root, "fast.wav", None, "expected a sample rate of 8000 Hz .* found 16000 Hz")


def test_csv_rate_mismatch(tmp_path: Path) -> None:
    root = _two_trials(tmp_path, "ft/a1.csv", "slow.csv")
    (root / "slow.csv").write_text(_series(rate=50.0))
    _raises(load_csv_wav, root, "slow.csv", None, "expected a sample rate of 100 Hz .* found 50 Hz")


def test_csv_rates_within_tolerance_share_one_rate(tmp_path: Path) -> None:
    root = _two_trials(tmp_path, "ft/a1.csv", "near.csv")
    (root / "near.csv").write_text(_series(n=101, rate=100.2))
    ds = load_csv_wav(root)
    assert {ds.interaction(f"ball/tap/{t}").signals["ft"].rate for t in (1, 2)} == {ds.modality_specs["ft"].rate}


def test_mixed_kinds_in_one_modality(tmp_path: Path) -> None:
    root = _two_trials(tmp_path, "ft/a1.csv", "snd/a1.wav")
    _raises(load_csv_wav, root, "a1.wav", None, "expected a .csv file for modality 'ft'")


# -- the shipped examples ------------------------------------------------------------------
def test_example_paths() -> None:
    assert example_path("features-csv").joinpath("objects.csv").is_file()
    assert example_path("csv-wav").joinpath("manifest.csv").is_file()
    with pytest.raises(InvalidOptionError, match="features-csv"):
        example_path("nope")  # type: ignore[arg-type]


def test_examples_are_small() -> None:
    total = sum(p.stat().st_size for name in EXAMPLES for p in example_path(name).rglob("*") if p.is_file())
    assert total < 300_000


@pytest.mark.parametrize(("name", "loader"), [("features-csv", load_features_csv), ("csv-wav", load_csv_wav)])
def test_examples_import_and_round_trip(tmp_path: Path, name: str, loader: object) -> None:
    ds = loader(example_path(name))  # type: ignore[operator]
    assert len(ds.object_names) == 4 and len(ds.categories) == 2 and len(ds.behaviors) == 2
    assert len(ds) == 4 * 2 * 3
    back = open_dataset(save_dataset(ds, tmp_path / name))
    assert back.modality_specs == ds.modality_specs and dict(back.objects) == dict(ds.objects)
    for a, b in zip(ds, back, strict=True):
        assert (a.id, a.start, a.end) == (b.id, b.start, b.end)
        for m in a.signals:
            np.testing.assert_array_equal(a.signals[m].samples, b.signals[m].samples)
        for m in a.features:
            np.testing.assert_array_equal(a.features[m], b.features[m])


def test_example_streams() -> None:
    ds = load_csv_wav(example_path("csv-wav"))
    it = ds.interaction("red_cup/press/1")
    assert it.signals["torque"].rate == 100.0 and it.signals["torque"].samples.shape == (100, 3)
    assert it.signals["audio"].rate == 8000.0 and it.signals["audio"].samples.shape == (2000, 1)


def test_make_examples_reproduces_the_shipped_files(tmp_path: Path) -> None:
    write_examples(tmp_path)
    for name in EXAMPLES:
        shipped = example_path(name)
        ours = sorted(p.relative_to(tmp_path / name) for p in (tmp_path / name).rglob("*") if p.is_file())
        theirs = sorted(p.relative_to(shipped) for p in shipped.rglob("*") if p.is_file())
        assert ours == theirs
        for rel in ours:
            a, b = (tmp_path / name / rel).read_bytes(), (shipped / rel).read_bytes()
            if a == b:
                continue
            # Only last-digit differences from another numpy build are tolerated.
            if rel.suffix == ".wav":
                x = np.frombuffer(a[44:], "<i2").astype(int)
                y = np.frombuffer(b[44:], "<i2").astype(int)
                assert a[:44] == b[:44] and np.abs(x - y).max() <= 1, rel
            else:
                rows_a = [r.split(",") for r in a.decode().splitlines()]
                rows_b = [r.split(",") for r in b.decode().splitlines()]
                assert rows_a[0] == rows_b[0] and len(rows_a) == len(rows_b), rel
                for ra, rb in zip(rows_a[1:], rows_b[1:], strict=True):
                    for ca, cb in zip(ra, rb, strict=True):
                        try:
                            assert abs(float(ca) - float(cb)) <= 2e-4, rel
                        except ValueError:
                            assert ca == cb, rel


# -- bad inputs of the fault campaign (issue 16) ---------------------------------------
def _loop(path: Path) -> None:
    path.unlink(missing_ok=True)
    path.symlink_to(path.name)


def _directory(path: Path) -> None:
    path.unlink(missing_ok=True)
    path.mkdir()


@pytest.mark.parametrize(("make", "found"), [(_loop, "a symbolic link loop"), (_directory, "a directory")])
@pytest.mark.parametrize("name", ["lift_haptic.csv", "objects.csv", "contexts.csv"])
def test_features_csv_loop_or_directory_where_a_file_is_expected(
    tmp_path: Path, name: str, make: object, found: str
) -> None:
    # A context file used to end in OSError/IsADirectoryError; a contexts.csv was skipped silently.
    src = _features_dir(tmp_path)
    make(src / name)  # type: ignore[operator]
    _raises(load_features_csv, src, name, None, f"expected a file, found {found}")


@pytest.mark.parametrize(("make", "found"), [(_loop, "a symbolic link loop"), (_directory, "a directory")])
def test_csv_wav_loop_or_directory_where_a_file_is_expected(tmp_path: Path, make: object, found: str) -> None:
    root = _recordings(tmp_path)
    make(root / "objects.csv")  # type: ignore[operator]  # was read as "no objects.csv", silently
    _raises(load_csv_wav, root, "objects.csv", None, f"expected a file, found {found}")
    root = _recordings(tmp_path / "2")
    make(root / "snd" / "a1.wav")  # type: ignore[operator]
    where = "line 2, column 'audio'"
    _raises(load_csv_wav, root, "manifest.csv", where, f"'snd/a1.wav': expected a file, found {found}")


def test_cell_over_the_csv_field_limit(tmp_path: Path) -> None:
    huge = "1" * 140_000
    src = _features_dir(tmp_path, press_haptic__csv=f"object,trial,f1,f2\nball,1,3,4\nball,2,{huge},4\n")
    err = _raises(load_features_csv, src, "press_haptic.csv", "line 3", "at most 131072 characters")
    assert len(str(err)) < 500
    root = _recordings(tmp_path, HEAD + f"ball,tap,1,{huge}\n")
    _raises(load_csv_wav, root, "manifest.csv", "line 2", "at most 131072 characters")
    root = _recordings(tmp_path / "2", HEAD + "ball,tap,1,ft/big.csv\n")
    (root / "ft" / "big.csv").write_text(_series() + f'0.05,"{huge}",1\n')
    _raises(load_csv_wav, root, "big.csv", "line 7", "at most 131072 characters")


@pytest.mark.parametrize("trial", ["1e20", "9223372036854775808", "-1", "1" * 5000])
def test_trial_out_of_range_is_refused_at_parse_time(tmp_path: Path, trial: str) -> None:
    # 1e20 passed validation and crashed the Parquet write with OverflowError.
    src = _features_dir(tmp_path, press_haptic__csv=f"object,trial,f1,f2\nball,{trial},3,4\n")
    err = _raises(load_features_csv, src, "press_haptic.csv", "line 2, column 'trial'", "expected an integer")
    assert len(str(err)) < 500
    root = _recordings(tmp_path, HEAD + f"ball,tap,{trial},ft/a1.csv\n")
    _raises(load_csv_wav, root, "manifest.csv", "line 2, column 'trial'", "expected an integer")


def test_trial_numbers_in_range_still_import(tmp_path: Path) -> None:
    src = _features_dir(tmp_path, press_haptic__csv="object,trial,f1,f2\nball,0,3,4\nball,1e3,3,4\nball,7.0,1,2\n")
    assert {r.trial for r in load_features_csv(src).records if r.behavior == "press"} == {0, 1000, 7}


def test_wav_with_a_zero_sample_rate_is_rejected_itself(tmp_path: Path) -> None:
    # The 0 Hz file became the reference, and the error then blamed the next, valid file.
    root = _two_trials(tmp_path, "snd/zero.wav", "snd/a1.wav", column="mic")
    data = bytearray(_wav(root / "snd" / "zero.wav", np.arange(8, dtype=np.int16)).read_bytes())
    data[24:28] = (0).to_bytes(4, "little")  # the fmt chunk's sample rate
    (root / "snd" / "zero.wav").write_bytes(bytes(data))
    _raises(load_csv_wav, root, "zero.wav", "header", "expected a positive sample rate, found 0 Hz")


def test_csv_wav_refuses_files_outside_its_folder(tmp_path: Path) -> None:
    root = _recordings(tmp_path)
    outside = tmp_path / "elsewhere.csv"
    outside.write_text(_series())
    for rel in (str(outside), "../elsewhere.csv", "ft/../../elsewhere.csv"):
        (root / "manifest.csv").write_text(HEAD + f"ball,tap,1,{rel}\n")
        err = _raises(load_csv_wav, root, "manifest.csv", "line 2, column 'ft'", "outside the manifest's folder")
        assert "--allow-outside" in err.expected
        assert len(load_csv_wav(root, allow_outside=True)) == 1
    # Inside is fine however it is spelled.
    (root / "manifest.csv").write_text(HEAD + "ball,tap,1,ft/../ft/a1.csv\n")
    assert len(load_csv_wav(root)) == 1


def test_features_csv_refuses_context_files_outside_its_folder(tmp_path: Path) -> None:
    (tmp_path / "x.csv").write_text(FEATS)
    src = _features_dir(tmp_path, contexts__csv="file,behavior,modality\n../x.csv,tap,audio\n")
    err = _raises(load_features_csv, src, "contexts.csv", "line 2, column 'file'", "outside the source folder")
    assert "--allow-outside" in err.expected
    assert ("tap", "audio") in load_features_csv(src, allow_outside=True).contexts()


def test_allow_outside_is_an_option_of_both_formats(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    from sensorimotor.cli import main
    from sensorimotor.data.importers import IMPORTERS

    for fmt in ("features-csv", "csv-wav"):
        (option,) = (o for o in IMPORTERS[fmt].options if o.flag == "--allow-outside")
        assert option.keyword == "allow_outside" and option.kind == "flag" and "outside" in option.help
    root = _recordings(tmp_path)
    (tmp_path / "elsewhere.csv").write_text(_series())
    (root / "manifest.csv").write_text(HEAD + "ball,tap,1,../elsewhere.csv\n")
    assert main(["data", "import", "csv-wav", str(root), str(tmp_path / "d1"), "--quiet"]) == 2
    assert "outside" in capsys.readouterr().err
    assert main(["data", "import", "csv-wav", str(root), str(tmp_path / "d2"), "--quiet", "--allow-outside"]) == 0


def test_csv_wav_modality_without_any_file_is_an_error(tmp_path: Path) -> None:
    # Its column was read as "no such modality", silently.
    root = _recordings(tmp_path, "object,behavior,trial,ft,mic\nball,tap,1,ft/a1.csv,\ncup_a,tap,1,ft/a2.csv,\n")
    _raises(load_csv_wav, root, "manifest.csv", "line 1, column 5", "expected a file for modality 'mic'")


def test_a_source_that_is_a_symlink_loop_says_so(tmp_path: Path) -> None:
    from sensorimotor.data.importers import load_source
    from sensorimotor.errors import DatasetNotFoundError

    loop = tmp_path / "loop"
    loop.symlink_to(loop)
    with pytest.raises(DatasetNotFoundError, match="found a symbolic link loop"):
        load_source("features-csv", loop)


def test_csv_wav_reads_float_wav(tmp_path: Path) -> None:
    from scipy.io import wavfile

    root = _recordings(tmp_path, "object,behavior,trial,mic\nball,tap,1,f.wav\n")
    wavfile.write(root / "f.wav", 8000, np.array([0.5, -0.25, 1.0], dtype=np.float32))
    ds = load_csv_wav(root)
    np.testing.assert_array_equal(ds.interaction("ball/tap/1").signals["mic"].samples[:, 0], [0.5, -0.25, 1.0])
    assert ds.modality_specs["mic"].description.startswith("WAV audio (32-bit float) as float32")


def test_hidden_files_are_skipped_saying_so(tmp_path: Path) -> None:
    import shutil
    import warnings

    from sensorimotor.errors import SensorimotorWarning

    src = tmp_path / "src"
    shutil.copytree(example_path("features-csv"), src)
    (src / "..evil_audio.csv").write_text("object,trial,f1\\n")
    with warnings.catch_warnings(record=True) as seen:
        warnings.simplefilter("always")
        ds = load_features_csv(src)
    said = [str(w.message) for w in seen if issubclass(w.category, SensorimotorWarning)]
    assert said == [f"{src}: skipped 1 hidden entry (a name starting with '.'): ..evil_audio.csv"]
    assert len(ds) == len(load_features_csv(example_path("features-csv")))
