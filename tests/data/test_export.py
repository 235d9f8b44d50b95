"""Exports in the formats we import, read back by our importers and compared array by array.

Property tests build small random datasets, store them, export them in each format and import
the export again; what a format cannot carry exactly is what docs/formats.md ("Export")
states, and is tested as stated.
"""

from __future__ import annotations

import json
import warnings
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from sensorimotor.data import Dataset, Interaction, ObjectInfo, Quantity, Signal, open_dataset, save_dataset
from sensorimotor.data.export import (
    EXPORT_MARKER,
    export_csv_wav,
    export_dataset,
    export_features_csv,
    export_rosbag2,
    rosbag2_plan,
)
from sensorimotor.data.importers.user_csv import load_csv_wav, load_features_csv
from sensorimotor.data.records import DatasetInfo, ModalitySpec, PropertySpec
from sensorimotor.errors import InvalidOptionError, SensorimotorError, SensorimotorWarning

SETTINGS = settings(
    max_examples=12,
    deadline=None,
    suppress_health_check=[HealthCheck.function_scoped_fixture, HealthCheck.too_slow],
)
WRENCH = ("force.x", "force.y", "force.z", "torque.x", "torque.y", "torque.z")
WRENCH_UNITS = ("N", "N", "N", "N*m", "N*m", "N*m")
AUDIO_RATE = 8000
#: Stream rates: whole periods in ns (exact in a bag) and not (37.3 Hz, 1000/3 Hz).
RATES = (100.0, 250.0, 40.0, 37.3, 1000.0 / 3.0)
finite = st.floats(-1e12, 1e12, allow_nan=False, allow_infinity=False, allow_subnormal=True)
tiny_or_huge = st.sampled_from([5e-324, -2.2250738585072014e-308, 1.7976931348623157e308, 0.1, 1 / 3, -0.0])


def _values(draw: st.DrawFn, shape: tuple[int, int]) -> np.ndarray:
    cells = draw(st.lists(st.one_of(finite, tiny_or_huge), min_size=shape[0] * shape[1], max_size=shape[0] * shape[1]))
    return np.array(cells, dtype=np.float64).reshape(shape)


@st.composite
def objects(draw: st.DrawFn) -> list[ObjectInfo]:
    n = draw(st.integers(1, 3))
    choices = st.sampled_from(["red cup", "ball,small", "box", "can_1", "Bär"])
    names = draw(st.lists(choices, min_size=n, max_size=n, unique=True))
    out = []
    for name in names:
        props: dict[str, Any] = {"weight": Quantity(draw(st.one_of(finite, tiny_or_huge)), "g")}
        if draw(st.booleans()):
            props["material"] = draw(st.sampled_from(["wood", "soft plastic", "a,b"]))
        if draw(st.booleans()):
            props["words"] = tuple(draw(st.lists(st.sampled_from(["red", "light", "big"]), min_size=1, max_size=2)))
        out.append(ObjectInfo(name, draw(st.sampled_from(["cup", "ball"])), props))
    return out


@dataclass(frozen=True)
class Drawn:
    """A drawn dataset and what was drawn for its streams."""

    dataset: Dataset
    rate: float
    units: str
    audio: bool
    wrench: bool


@st.composite
def stream_datasets(draw: st.DrawFn) -> Drawn:
    """Objects x behaviours x trials, each with a stream ``haptic`` of a random rate, channel
    count and unit, and sometimes a wrench and int16 audio lasting as long."""
    objs = draw(objects())
    rate = draw(st.sampled_from(RATES))
    n_ch = draw(st.integers(1, 3))
    units = draw(st.sampled_from(["N*m", "rad", "m"]))
    audio = AUDIO_RATE % rate == 0 and draw(st.booleans())
    wrench = draw(st.booleans())
    behaviors = draw(st.lists(st.sampled_from(["lift", "shake_it"]), min_size=1, max_size=2, unique=True))
    interactions = []
    for o in objs:
        for b in behaviors:
            for trial in draw(st.lists(st.integers(0, 5), min_size=1, max_size=2, unique=True)):
                n = draw(st.integers(3, 6))
                channels = [f"j{i}" for i in range(n_ch)]
                signals = {"haptic": Signal(_values(draw, (n, n_ch)), rate, channels, [units] * n_ch)}
                if wrench:
                    signals["ft.wrist"] = Signal(_values(draw, (n, 6)), rate, WRENCH, WRENCH_UNITS)
                if audio:
                    k = n * int(AUDIO_RATE / rate)
                    # From a drawn seed: hundreds of drawn integers would make the examples slow.
                    rng = np.random.default_rng(draw(st.integers(0, 2**32)))
                    pcm = rng.integers(-32768, 32768, size=k).astype(np.int16)
                    signals["audio"] = Signal(pcm, float(AUDIO_RATE), ["mic"], ["int16 PCM (full scale 32768)"])
                start = draw(st.one_of(st.none(), finite.map(abs)))
                interactions.append(
                    Interaction(f"{o.name}/{b}/{trial}", o.name, b, trial, signals, start=start,
                                end=None if start is None else start + 1 / 3)
                )
    return Drawn(Dataset.from_interactions(interactions, objs), rate, units, audio, wrench)


@st.composite
def feature_datasets(draw: st.DrawFn) -> Dataset:
    """Objects x behaviours x trials with feature vectors of two modalities (one sometimes absent),
    a modality's dimension the same in every behaviour or its own in each."""
    objs = draw(objects())
    behaviors = draw(st.lists(st.sampled_from(["lift", "push", "shake_it"]), min_size=1, max_size=2, unique=True))
    per_behavior = draw(st.booleans())
    dims = {m: draw(st.integers(1, 4)) for m in ("audio", "haptic_bins")}
    dims_of = {b: {m: draw(st.integers(1, 4)) if per_behavior else d for m, d in dims.items()} for b in behaviors}
    interactions = []
    for o in objs:
        for b in behaviors:
            for trial in draw(st.lists(st.integers(0, 10**9), min_size=1, max_size=2, unique=True)):
                feats = {m: _values(draw, (1, d))[0] for m, d in dims_of[b].items()}
                if draw(st.booleans()):
                    del feats["audio"]
                interactions.append(Interaction(f"{o.name}/{b}/{trial}", o.name, b, trial, features=feats))
    return Dataset.from_interactions(interactions, objs)


# -- comparisons ----------------------------------------------------------------------------
def by_key(ds: Dataset) -> dict[tuple[str, str, int], Interaction]:
    return {(it.object, it.behavior, it.trial): it for it in ds}


def assert_same_objects(a: Dataset, b: Dataset) -> None:
    assert list(a.objects) == list(b.objects)
    for name, o in a.objects.items():
        back = b.objects[name]
        assert back.category == o.category
        assert dict(back.properties) == dict(o.properties)  # Quantity values exactly, with units
    for name, spec in a.property_specs.items():
        assert (b.property_specs[name].type, b.property_specs[name].unit) == (spec.type, spec.unit)


def stored(ds: Dataset, tmp: Path) -> Dataset:
    return open_dataset(save_dataset(ds, tmp / "ds"))


def fresh(tmp_path_factory: pytest.TempPathFactory) -> Path:
    return tmp_path_factory.mktemp("rt")


# -- features-csv ---------------------------------------------------------------------------
@SETTINGS
@given(feature_datasets())
def test_features_csv_round_trip_is_exact(tmp_path_factory: pytest.TempPathFactory, original: Dataset) -> None:
    tmp = fresh(tmp_path_factory)
    ds = stored(original, tmp)
    report = export_features_csv(ds, tmp / "out")
    back = load_features_csv(tmp / "out")
    assert_same_objects(ds, back)
    a, b = by_key(ds), by_key(back)
    assert a.keys() == b.keys() and report.interactions == len(a)
    for key, it in a.items():
        assert set(b[key].features) == set(it.features)
        for m, v in it.features.items():
            np.testing.assert_array_equal(b[key].features[m], v)  # repr: exact float64
            assert b[key].features[m].tobytes() == v.tobytes()  # even -0.0 and subnormals


def test_features_csv_takes_each_contexts_dimension_and_stored_names(tmp_path: Path) -> None:
    objs = [ObjectInfo("a", "x"), ObjectInfo("b", "y")]
    its = [
        Interaction(f"{o}/{b}/1", o, b, 1, features={"audio": np.arange(d, dtype=float) + (o == "b")})
        for o in ("a", "b")
        for b, d in (("crush", 3), ("grasp", 2))
    ]
    info = DatasetInfo("f", extra={"feature_names": {"audio": ["low", "mid", "high"]}})
    ds = Dataset.from_interactions(its, objs, info=info)
    export_features_csv(ds, tmp_path / "out")
    assert (tmp_path / "out" / "crush_audio.csv").read_text().splitlines()[0] == "object,trial,low,mid,high"
    # The stored names do not fit grasp's 2 features: that file gets numbered names.
    assert (tmp_path / "out" / "grasp_audio.csv").read_text().splitlines()[0] == "object,trial,feature_1,feature_2"
    back = load_features_csv(tmp_path / "out")
    assert dict(back.modality_specs["audio"].dimensions) == {"crush": 3, "grasp": 2}
    assert back.info.extra["feature_names"]["audio"]["crush"] == ["low", "mid", "high"]


def test_features_csv_names_survive_two_round_trips(tmp_path: Path) -> None:
    from sensorimotor.data.examples import example_path

    first = load_features_csv(example_path("features-csv"))
    export_features_csv(first, tmp_path / "once")
    again = load_features_csv(tmp_path / "once")
    assert again.info.extra["feature_names"] == first.info.extra["feature_names"]
    assert_same_objects(first, again)
    a, b = by_key(first), by_key(again)
    assert a.keys() == b.keys()
    for key, it in a.items():
        for m, v in it.features.items():
            assert b[key].features[m].tobytes() == v.tobytes()


def test_features_csv_lists_behaviours_with_underscores_and_skips_streams(tmp_path: Path) -> None:
    objs = [ObjectInfo("a", "x")]
    sig = Signal(np.zeros((4, 1)), 10.0, ["c"], ["1"])
    its = [
        Interaction("1", "a", "lift_slow", 1, {"s": sig}, {"f": np.ones(2)}),
        Interaction("2", "a", "lift", 1, features={"slow_f": np.zeros(2)}),
    ]
    with pytest.warns(SensorimotorWarning, match="streams s not exported"):
        report = export_features_csv(Dataset.from_interactions(its, objs), tmp_path / "out")
    assert report.skipped and (tmp_path / "out" / "contexts.csv").read_text().splitlines()[1:] == [
        "lift_slow_f-2.csv,lift_slow,f",
    ]
    # Two contexts would share the name lift_slow_f.csv: the second gets another.
    back = load_features_csv(tmp_path / "out")
    assert sorted((it.behavior, *it.features) for it in back) == [("lift", "slow_f"), ("lift_slow", "f")]


def test_features_csv_refuses_what_it_cannot_hold(tmp_path: Path) -> None:
    objs = [ObjectInfo("a", "x")]
    nan = Dataset.from_interactions(
        [Interaction("1", "a", "b", 1, features={"f": [np.nan]})],
        objs,
        modalities={"f": ModalitySpec("f", dimension=1, allow_nan=True)},  # NaN is legitimate in a dataset
    )
    with pytest.raises(SensorimotorError, match=r"interaction '1', modality 'f'.*NaN"):
        export_features_csv(nan, tmp_path / "o1")
    stream = {"s": Signal(np.zeros(3), 1.0, ["c"], ["1"])}
    only = Dataset.from_interactions([Interaction("1", "a", "b", 1, stream)], objs)
    with pytest.raises(SensorimotorError, match="no feature vectors"):
        export_features_csv(only, tmp_path / "o2")
    words = Dataset.from_interactions(
        [Interaction("1", "a", "b", 1, features={"f": [1.0]})],
        [ObjectInfo("a", "x", {"tags": ("red",)})],
        properties={"tags": PropertySpec("tags", "words")},
    )
    with pytest.raises(SensorimotorError, match=r"property 'tags'.*'words'"):
        export_features_csv(words, tmp_path / "o3")
    assert not any(p.name.startswith(("o1", "o2", "o3")) for p in tmp_path.iterdir())


# -- csv-wav --------------------------------------------------------------------------------
@SETTINGS
@given(stream_datasets())
def test_csv_wav_round_trip(tmp_path_factory: pytest.TempPathFactory, drawn: Drawn) -> None:
    tmp = fresh(tmp_path_factory)
    ds = stored(drawn.dataset, tmp)
    export_csv_wav(ds, tmp / "out")
    back = load_csv_wav(tmp / "out")
    assert_same_objects(ds, back)
    a, b = by_key(ds), by_key(back)
    assert a.keys() == b.keys()
    for key, it in a.items():
        got = b[key]
        assert (got.start, got.end) == (it.start, it.end)  # repr: exact
        assert set(got.signals) == set(it.signals)
        for m, s in it.signals.items():
            g = got.signals[m]
            if m == "audio":  # 16-bit WAV: int16 / 32768 as float32, channel "audio", unit "1"
                assert g.samples.dtype == np.float32 and (g.channels, g.units, g.rate) == (("audio",), ("1",), s.rate)
                np.testing.assert_array_equal(g.samples * 32768.0, s.samples)
                continue
            np.testing.assert_array_equal(g.samples, s.samples)  # CSV text with repr: exact
            assert (g.channels, g.units) == (s.channels, s.units)
            if s.rate == round(s.rate):
                assert g.rate == s.rate
            else:  # from the time column: within rounding, not exactly
                assert g.rate == pytest.approx(s.rate, rel=1e-12)


def test_csv_wav_rate_from_time_column_is_not_always_exact(tmp_path: Path) -> None:
    rate = 1000.0 / 3.0
    its = [
        Interaction(f"{k}", "a", "b", k, {"s": Signal(np.zeros((n, 1)), rate, ["c"], [""])})
        for k, n in ((1, 7), (2, 11))
    ]
    export_csv_wav(Dataset.from_interactions(its, [ObjectInfo("a", "x")]), tmp_path / "out")
    got = load_csv_wav(tmp_path / "out").modality_specs["s"].rate
    assert got == pytest.approx(rate, rel=1e-12)


def test_csv_wav_rate_near_a_whole_number_becomes_it(tmp_path: Path) -> None:
    # The importer rounds a rate within 0.05 % of a whole number of Hz to it: 100.02 Hz is lost.
    its = [Interaction("1", "a", "b", 1, {"s": Signal(np.zeros((9, 1)), 100.02, ["c"], [""])})]
    export_csv_wav(Dataset.from_interactions(its, [ObjectInfo("a", "x")]), tmp_path / "out")
    assert load_csv_wav(tmp_path / "out").modality_specs["s"].rate == 100.0


def test_csv_wav_refusals(tmp_path: Path) -> None:
    objs = [ObjectInfo("a", "x")]
    def one(modality: str, n: int, channel: str) -> Dataset:
        signal = Signal(np.zeros((n, 1)), 5.0, [channel], ["1"])
        return Dataset.from_interactions([Interaction("1", "a", "b", 1, {modality: signal})], objs)

    with pytest.raises(SensorimotorError, match=r"modality 's'.*at least 2 samples"):
        export_csv_wav(one("s", 1, "c"), tmp_path / "o")
    with pytest.raises(SensorimotorError, match=r"channel 'c\[x\]'"):
        export_csv_wav(one("s", 2, "c[x]"), tmp_path / "o")
    col = one("trial", 2, "c")
    with pytest.raises(SensorimotorError, match=r"modality 'trial'.*manifest"):
        export_csv_wav(col, tmp_path / "o")
    assert not (tmp_path / "o").exists()


# -- rosbag2 --------------------------------------------------------------------------------
rosbags = pytest.importorskip("rosbags")
from sensorimotor.data.importers.rosbag2 import load_rosbag2  # noqa: E402


def assert_bag_rate(got: float, rate: float) -> None:
    """What docs/formats.md states: the rate of whole-ns stamps' median period, snapped to a
    whole number of Hz when within 0.1 % of one."""
    period = 1e9 / rate
    snapped = abs(rate - round(rate)) <= 1e-3 * rate
    if snapped:
        assert got == round(rate)
    elif period == round(period):  # a whole period in ns: the rate comes back exactly
        assert got == rate
    else:  # stamps are whole ns: the median period is off by less than 1 ns, the rate not exact
        assert got != rate and abs(1e9 / got - period) < 1.0


def load_bag(out: Path) -> Dataset:
    return load_rosbag2(out / "bag", manifest=out / "manifest.csv", objects=out / "objects.csv")


@SETTINGS
@given(stream_datasets())
def test_rosbag2_round_trip(tmp_path_factory: pytest.TempPathFactory, drawn: Drawn) -> None:
    tmp = fresh(tmp_path_factory)
    ds = stored(drawn.dataset, tmp)
    report = export_rosbag2(ds, tmp / "out")
    back = load_bag(tmp / "out")
    field = "effort" if drawn.units == "N*m" else "position"
    assert report.modalities["haptic"] == f"haptic.{field}"
    assert report.modalities.get("ft.wrist", "ft.wrist") == "ft.wrist"
    assert set(back.modalities) == set(report.modalities.values())
    assert_same_objects(ds, back)
    a, b = by_key(ds), by_key(back)
    assert a.keys() == b.keys()
    for key, it in a.items():
        for m, s in it.signals.items():
            g = b[key].signals[report.modalities[m]]
            if m == "audio":  # S16LE: int16 / 32768 as float32, channels ch0..., unit "1"
                assert (g.channels, g.units, g.rate) == (("ch0",), ("1",), s.rate)
                np.testing.assert_array_equal(g.samples * 32768.0, s.samples)
                continue
            np.testing.assert_array_equal(g.samples, s.samples)  # CDR float64: exact
            assert g.channels == s.channels
            unit = "N*m" if field == "effort" else "rad"  # JointState's units, whatever they were
            assert g.units == (s.units if m == "ft.wrist" else (unit,) * len(s.units))
            assert_bag_rate(g.rate, s.rate)


@pytest.mark.parametrize(("rate", "back"), [(500.0, 500.0), (1000.0 / 3.0, 333.0), (37.3, None)])
def test_rosbag2_rates(tmp_path: Path, rate: float, back: float | None) -> None:
    its = [Interaction(f"{t}", "o", "b", t, {"s": Signal(np.zeros((9, 1)), rate, ["j"], ["rad"])}) for t in (1, 2)]
    export_rosbag2(Dataset.from_interactions(its, [ObjectInfo("o", "c")]), tmp_path / "out")
    got = load_bag(tmp_path / "out").modality_specs["s.position"].rate
    assert_bag_rate(got, rate)
    if back is not None:
        assert got == back


def test_rosbag2_float32_audio_is_exact(tmp_path: Path) -> None:
    pcm = np.random.default_rng(0).normal(size=(800, 2)).astype(np.float32)  # beyond [-1, 1] too
    its = [Interaction("1", "o", "b", 1, {"mic": Signal(pcm, 8000.0, ["l", "r"], ["Pa", "Pa"])})]
    (plan,) = rosbag2_plan(Dataset.from_interactions(its, [ObjectInfo("o", "c")]))
    assert (plan.topic, plan.sample_format) == ("/mic", "F32LE")
    export_rosbag2(Dataset.from_interactions(its, [ObjectInfo("o", "c")]), tmp_path / "out")
    got = load_bag(tmp_path / "out").interaction("o/b/1").signals["mic"]
    assert got.samples.dtype == np.float32 and (got.channels, got.units) == (("ch0", "ch1"), ("1", "1"))
    np.testing.assert_array_equal(got.samples, pcm)


def test_rosbag2_plan_pairs_positions_and_efforts(tmp_path: Path) -> None:
    joints = ["a", "b"]
    sig = {
        "arm.position": Signal(np.arange(8.0).reshape(4, 2), 100.0, joints, ["rad"] * 2),
        "arm.effort": Signal(-np.arange(8.0).reshape(4, 2), 100.0, joints, ["N*m"] * 2),
    }
    ds = Dataset.from_interactions([Interaction("1", "o", "lift", 1, sig)], [ObjectInfo("o", "c")])
    (plan,) = rosbag2_plan(ds)
    assert (plan.topic, dict(plan.fields)) == ("/arm", {"position": "arm.position", "effort": "arm.effort"})
    export_rosbag2(ds, tmp_path / "out")
    back = load_bag(tmp_path / "out").interaction("o/lift/1")
    for m, s in sig.items():
        np.testing.assert_array_equal(back.signals[m].samples, s.samples)


def test_rosbag2_refusals(tmp_path: Path) -> None:
    objs = [ObjectInfo("o", "c")]
    s = Signal(np.zeros((10, 1)), 100.0, ["j"], ["rad"])
    short = Signal(np.zeros((2, 1)), 100.0, ["k"], ["rad"])
    lacking = Dataset.from_interactions(
        [Interaction("1", "o", "b", 1, {"x": s, "y": s}), Interaction("2", "o", "b", 2, {"x": s})], objs
    )
    with pytest.raises(SensorimotorError, match="interaction '2' lacks the stream 'y'"):
        export_rosbag2(lacking, tmp_path / "o")
    uneven = Dataset.from_interactions([Interaction("1", "o", "b", 1, {"x": s, "y": short})], objs)
    with pytest.raises(SensorimotorError, match=r"'y' lasts 0\.02 s of the window's 0\.1 s"):
        export_rosbag2(uneven, tmp_path / "o")
    clash = Dataset.from_interactions([Interaction("1", "o", "b", 1, {"x": s, "x.position": s})], objs)
    with pytest.raises(SensorimotorError, match=r"'x' and 'x\.position' would share the ROS topic '/x'"):
        export_rosbag2(clash, tmp_path / "o")
    feats = Dataset.from_interactions([Interaction("1", "o", "b", 1, features={"f": [1.0]})], objs)
    with pytest.raises(SensorimotorError, match="no streams for rosbag2"):
        export_rosbag2(feats, tmp_path / "o")
    assert not (tmp_path / "o").exists()


@pytest.mark.parametrize(("n_fast", "ok"), [(104, True), (106, False)])
def test_rosbag2_window_bound_is_the_importers(tmp_path: Path, n_fast: int, ok: bool) -> None:
    # slow: 10 samples at 100 Hz (0.1 s); fast at 1 kHz sets the window: 0.104 s leaves slow's
    # last sample 1.4 periods from the end, which the importer takes; 0.106 s (1.6) it refuses.
    signals = {
        "slow": Signal(np.zeros((10, 1)), 100.0, ["a"], ["rad"]),
        "fast": Signal(np.zeros((n_fast, 1)), 1000.0, ["b"], ["rad"]),
    }
    ds = Dataset.from_interactions([Interaction("1", "o", "b", 1, signals)], [ObjectInfo("o", "c")])
    if not ok:
        with pytest.raises(SensorimotorError, match=r"'slow' lasts 0\.1 s of the window's 0\.106 s"):
            export_rosbag2(ds, tmp_path / "out")
        return
    export_rosbag2(ds, tmp_path / "out")
    back = load_bag(tmp_path / "out").interaction("o/b/1")
    assert back.signals["slow.position"].n_timepoints == 10 and back.signals["fast.position"].n_timepoints == n_fast


def test_rosbag2_manifest_and_mapping_files(tmp_path: Path) -> None:
    s = Signal(np.ones((5, 2)), 50.0, ["j1", "j2"], ["N*m"] * 2)
    its = [Interaction(f"{t}", "o", "b", t, {"torque": s}) for t in (1, 2)]
    with warnings.catch_warnings():
        warnings.simplefilter("error")  # nothing skipped
        report = export_rosbag2(Dataset.from_interactions(its, [ObjectInfo("o", "c")]), tmp_path / "out")
    out = tmp_path / "out"
    assert (out / "manifest.csv").read_text().splitlines() == [
        "start,end,object,behavior,trial",
        "0.000000000,0.100000000,o,b,1",
        "1.100000000,1.200000000,o,b,2",
    ]
    assert (out / "modalities.csv").read_text().splitlines()[1] == (
        "torque,/torque,sensor_msgs/msg/JointState,effort,torque.effort"
    )
    marker = json.loads((out / EXPORT_MARKER).read_text())
    assert marker["export_format"] == "rosbag2" and marker["modalities"] == {"torque": "torque.effort"}
    assert "--manifest" in report.import_command and "--objects" in report.import_command


# -- the destination ------------------------------------------------------------------------
def tiny(tmp_path: Path) -> Path:
    ds = Dataset.from_interactions(
        [Interaction("1", "o", "b", 1, {"s": Signal(np.arange(6.0).reshape(3, 2), 10.0, ["x", "y"], ["m", "m"])})],
        [ObjectInfo("o", "c")],
    )
    return save_dataset(ds, tmp_path / "ds")


def test_overwrite_replaces_only_an_export_of_ours(tmp_path: Path) -> None:
    src = tiny(tmp_path)
    out = tmp_path / "out"
    export_dataset(src, out, "csv-wav")
    with pytest.raises(SensorimotorError, match="already exists"):
        export_dataset(src, out, "csv-wav")
    (out / "manifest.csv").write_text("stale\n")
    export_dataset(src, out, "csv-wav", overwrite=True)
    assert (out / "manifest.csv").read_text().startswith("object,behavior,trial")
    theirs = tmp_path / "theirs"
    theirs.mkdir()
    (theirs / "notes.txt").write_text("mine")
    with pytest.raises(SensorimotorError, match="not an export of ours"):
        export_dataset(src, theirs, "csv-wav", overwrite=True)
    assert (theirs / "notes.txt").read_text() == "mine"
    with pytest.raises(SensorimotorError, match="not an export of ours"):  # a dataset is not an export
        export_dataset(src, tiny(tmp_path / "other"), "csv-wav", overwrite=True)
    empty = tmp_path / "empty"
    empty.mkdir()
    export_dataset(src, empty, "csv-wav", overwrite=True)
    assert (empty / EXPORT_MARKER).is_file()
    assert not [p for p in tmp_path.iterdir() if p.name.startswith(".")]  # no temporaries, no lock left


def test_never_into_the_source(tmp_path: Path) -> None:
    src = tiny(tmp_path)
    for out in (src, src / "inside", tmp_path):
        with pytest.raises(SensorimotorError, match=r"source|inside the dataset"):
            export_dataset(src, out, "csv-wav", overwrite=True)
    assert open_dataset(src).interaction("1").signals["s"].n_timepoints == 3


def test_unknown_format_lists_the_formats(tmp_path: Path) -> None:
    with pytest.raises(InvalidOptionError, match=r"features-csv.*csv-wav.*rosbag2"):
        export_dataset(tiny(tmp_path), tmp_path / "o", "hdf5")


def test_a_failed_export_leaves_nothing(tmp_path: Path) -> None:
    # The second stream fails once the first file is written: the build is thrown away.
    its = [
        Interaction(f"{k}", "o", "b", k, {"s": Signal(np.zeros((n, 1)), 10.0, ["x"], ["m"])})
        for k, n in ((1, 3), (2, 1))
    ]
    ds = Dataset.from_interactions(its, [ObjectInfo("o", "c")])
    with pytest.raises(SensorimotorError, match="at least 2 samples"):
        export_dataset(ds, tmp_path / "deep" / "out", "csv-wav")
    assert not (tmp_path / "deep").exists()


# -- the simulated robot through ROS 2 --------------------------------------------------------
@dataclass(frozen=True)
class FakeRobotConfig:
    """The scene config the generator builds (its fields are the preset's)."""

    audio: bool = True
    audio_rate: int = 8000
    modalities: tuple[str, ...] = ("torque", "audio")


@dataclass(frozen=True)
class FakeObject:
    name: str
    category: str
    weight: float

    def to_object_info(self) -> ObjectInfo:
        return ObjectInfo(self.name, self.category, {"weight": Quantity(self.weight, "g"), "material": "wood"})


def fake_catalogue(kind: str, n_objects: int, *, seed: int) -> list[FakeObject]:
    rng = np.random.default_rng(seed)
    return [FakeObject(f"obj_{i:02d}", f"cat{i % 2}", round(float(rng.uniform(10, 500)), 3)) for i in range(n_objects)]


def fake_robot(obj: FakeObject, behavior: str, trial: int, *, seed: int, config: FakeRobotConfig) -> Interaction:
    """Joint torques (float64, 500 Hz) and int16 sound lasting as long, as the simulator records."""
    rng = np.random.default_rng(seed)
    torque = obj.weight / 300 + rng.normal(size=(50, 7))
    pcm = (rng.normal(size=(50 * config.audio_rate // 500, 1)) * obj.weight * 20).clip(-32768, 32767)
    signals = {
        "torque": Signal(torque, 500.0, tuple(f"joint{i}" for i in range(1, 8)), ("N*m",) * 7),
        "audio": Signal(pcm.astype(np.int16), float(config.audio_rate), ("mic",), ("int16 PCM (full scale 32768)",)),
    }
    return Interaction(f"{obj.name}/{behavior}/{trial}", obj.name, behavior, trial, signals)


def renamed(metrics: Any, names: dict[str, str]) -> Any:
    """``metrics`` with every context key ``behavior/modality`` given the modality's new name."""
    if isinstance(metrics, dict):
        out = {}
        for k, v in metrics.items():
            b, sep, m = str(k).partition("/")
            out[f"{b}/{names.get(m, m)}" if sep else k] = renamed(v, names)
        return out
    if isinstance(metrics, list):
        return [renamed(v, names) for v in metrics]
    return metrics


def test_simulated_robot_through_rosbag2_reproduces_recognition(tmp_path: Path) -> None:
    from sensorimotor.data.importers import import_dataset
    from sensorimotor.experiments.runner import run_experiment
    from sensorimotor.sim.generate import run_generation

    sim = tmp_path / "sim"
    run_generation(
        "demo", sim, n_objects=4, n_trials=3, progress=False,
        simulate=fake_robot, catalogue=fake_catalogue, make_config=FakeRobotConfig,
    )
    report = export_rosbag2(sim, tmp_path / "export")
    assert report.modalities == {"torque": "torque.effort", "audio": "audio"}
    out = tmp_path / "export"
    files = {"manifest": out / "manifest.csv", "objects": out / "objects.csv"}
    import_dataset("rosbag2", out / "bag", tmp_path / "back", **files)
    # With the export's modalities.csv as --names, every stream gets its own name back.
    import_dataset("rosbag2", out / "bag", tmp_path / "named", names=out / "modalities.csv", **files)
    options = {"quick": True, "scheduler": "serial", "show_progress": False, "overrides": {"target": "object"}}
    original = run_experiment("recognition", sim, tmp_path / "r1", **options)
    again = run_experiment("recognition", tmp_path / "back", tmp_path / "r2", **options)
    named = run_experiment("recognition", tmp_path / "named", tmp_path / "r3", **options)
    by_context = original.metrics["accuracy_by_context"]
    assert len({v["mean"] for v in by_context.values()}) > 1  # not a degenerate run where all agree
    assert renamed(original.metrics, dict(report.modalities)) == again.metrics
    assert named.metrics == original.metrics
