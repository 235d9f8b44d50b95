"""The on-disk store: round trips, appends, atomicity and crash safety."""

from __future__ import annotations

import contextlib
import json
import os
import re
import subprocess
import sys
from pathlib import Path
from typing import Any

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st
from hypothesis.extra import numpy as hnp

from sensorimotor.data import (
    Dataset,
    DatasetInfo,
    DatasetWriter,
    Interaction,
    ObjectInfo,
    Quantity,
    Signal,
    create_dataset,
    open_dataset,
    save_dataset,
)
from sensorimotor.data.integrity import validate_dataset
from sensorimotor.data.store import (
    INTERACTIONS_LOG,
    PACKS_DIR,
    SCHEMA_FILE,
    orphaned_paths,
    read_manifest,
    read_schema,
)
from sensorimotor.data.synthetic import make_synthetic_dataset
from sensorimotor.errors import ChecksumError, DataFormatError, DatasetNotFoundError, SensorimotorError


def assert_same_dataset(a: Dataset, b: Dataset) -> None:
    assert a.objects == b.objects
    assert a.behaviors == b.behaviors
    assert a.contexts() == b.contexts()
    assert [r.id for r in a.records] == [r.id for r in b.records]
    for x, y in zip(a, b, strict=True):
        assert (x.id, x.object, x.behavior, x.trial, x.start, x.end) == (
            y.id,
            y.object,
            y.behavior,
            y.trial,
            y.start,
            y.end,
        )
        assert dict(x.metadata) == dict(y.metadata)
        assert set(x.signals) == set(y.signals) and set(x.features) == set(y.features)
        for m in x.signals:
            sx, sy = x.signals[m], y.signals[m]
            assert sx.samples.dtype == sy.samples.dtype
            np.testing.assert_array_equal(sx.samples, sy.samples)
            assert (sx.rate, sx.channels, sx.units) == (sy.rate, sy.channels, sy.units)
        for m in x.features:
            np.testing.assert_array_equal(x.features[m], y.features[m])


def test_round_trip_synthetic(tmp_path: Path) -> None:
    ds = make_synthetic_dataset(seed=1)
    path = save_dataset(ds, tmp_path / "ds")
    back = open_dataset(path)
    assert_same_dataset(ds, back)
    assert back.property_specs["weight"].unit == "g"
    report = validate_dataset(path)
    assert report.ok, report.problems
    assert report.arrays_checked == 2 * len(ds)


def _entries(path: Path) -> dict[str, list[dict[str, Any]]]:
    table = read_manifest(path, read_schema(path), "interactions")
    return dict(zip(table.column("id").to_pylist(), table.column("arrays").to_pylist(), strict=True))


def test_one_interaction_reads_without_the_others(tmp_path: Path) -> None:
    ds = make_synthetic_dataset(seed=2)
    path = save_dataset(ds, tmp_path / "ds")
    entries = {iid: next(e for e in arrays if e["kind"] == "signal") for iid, arrays in _entries(path).items()}
    keep_id = next(iter(entries))
    # Damage every other interaction's stream in its pack: the kept one must still read.
    for iid, e in entries.items():
        if iid != keep_id:
            with (path / e["path"]).open("r+b") as f:
                f.seek(e["offset"])
                f.write(bytes(e["nbytes"]))
    back = open_dataset(path)
    np.testing.assert_array_equal(
        back.interaction(keep_id).signals["torque"].samples, ds.interaction(keep_id).signals["torque"].samples
    )
    other = next(iid for iid in entries if iid != keep_id)
    with pytest.raises(ChecksumError, match=other):
        back.interaction(other)


def test_a_dataset_is_few_files(tmp_path: Path) -> None:
    # One pack per context (and kind), not a file per interaction and modality.
    ds = make_synthetic_dataset(seed=2, n_trials=10)
    path = save_dataset(ds, tmp_path / "ds")
    packs = sorted(p.relative_to(path).as_posix() for p in (path / PACKS_DIR).rglob("*.bin"))
    contexts = {(r.behavior, m, "signals") for r in ds.records for m in r.signal_modalities}
    contexts |= {(r.behavior, m, "features") for r in ds.records for m in r.feature_modalities}
    assert len(packs) == len(contexts) < len(ds)
    assert {p.split("/")[1] for p in packs} == {k for _, _, k in contexts}


def test_append_keeps_existing_files(tmp_path: Path) -> None:
    ds = make_synthetic_dataset(seed=3)
    path = save_dataset(ds, tmp_path / "ds")
    files = [p for p in path.rglob("*") if p.is_file() and p.name != SCHEMA_FILE]
    before = {p: p.read_bytes() for p in files}
    with DatasetWriter(path) as w:
        w.add_objects([ObjectInfo("new_obj", "c9", {"weight": Quantity(3, "g")})])
        w.add(
            Interaction(
                "new/drop/1",
                "new_obj",
                "drop",
                1,
                signals={"torque": Signal(np.zeros((5, 3)), 500, ("joint1", "joint2", "joint3"), ("N*m",) * 3)},
                features={"audio": np.arange(4.0)},
                metadata={"note": "appended"},
            )
        )
    # Nothing stored is rewritten: packs are untouched and the log only grows at its end.
    for p, data in before.items():
        now = p.read_bytes() if p.exists() else None
        if p.name == INTERACTIONS_LOG:
            assert now is not None and now[: len(data)] == data and len(now) > len(data)
        elif p.suffix == ".bin":
            assert now == data
    back = open_dataset(path)
    assert len(back) == len(ds) + 1
    assert "drop" in back.behaviors
    assert back.interaction("new/drop/1").metadata["note"] == "appended"
    assert validate_dataset(path).ok


def test_a_commit_without_new_objects_keeps_the_objects_manifest(tmp_path: Path) -> None:
    path = save_dataset(make_synthetic_dataset(seed=3), tmp_path / "ds")
    before = read_schema(path)["files"]
    with DatasetWriter(path) as w:
        w.add(Interaction("c0_o0/drop/1", "c0_o0", "drop", 1, features={"audio": np.arange(4.0)}))
    after = read_schema(path)["files"]
    assert after["objects"] == before["objects"] and after["interactions"] == before["interactions"]
    assert after["interactions_bytes"] > before["interactions_bytes"]


def test_writer_error_leaves_dataset_unchanged(tmp_path: Path) -> None:
    ds = make_synthetic_dataset(seed=4)
    path = save_dataset(ds, tmp_path / "ds")
    schema_before = (path / SCHEMA_FILE).read_bytes()
    with pytest.raises(DataFormatError), DatasetWriter(path) as w:
        w.add(Interaction("ok/lift/9", "c0_o0", "lift", 9, features={"audio": np.zeros(4)}))
        w.add(Interaction("bad", "c0_o0", "lift", 10, features={"audio": np.zeros(5)}))  # wrong dim
    assert (path / SCHEMA_FILE).read_bytes() == schema_before
    assert len(open_dataset(path)) == len(ds)
    assert not (path / ".lock").exists()


@pytest.mark.parametrize(
    ("interaction", "message"),
    [
        (Interaction("x", "nobody", "lift", 1, features={"audio": np.zeros(4)}), "not among the dataset's objects"),
        (Interaction("c0_o0/lift/1", "c0_o0", "lift", 7, features={"audio": np.zeros(4)}), "unique interaction ids"),
        (Interaction("y", "c0_o0", "lift", 7, features={"audio": np.full(4, np.nan)}), "finite features"),
        (
            Interaction(
                "z",
                "c0_o0",
                "lift",
                7,
                signals={"torque": Signal(np.zeros((5, 2)), 500, ("a", "b"), ("N*m", "N*m"))},
            ),
            "expected channels",
        ),
        (
            Interaction(
                "w",
                "c0_o0",
                "lift",
                7,
                signals={"torque": Signal(np.zeros((5, 3)), 100, ("joint1", "joint2", "joint3"), ("N*m",) * 3)},
            ),
            "expected rate",
        ),
    ],
)
def test_writer_rejects_inconsistent_records(tmp_path: Path, interaction: Interaction, message: str) -> None:
    path = save_dataset(make_synthetic_dataset(seed=5), tmp_path / "ds")
    with pytest.raises(DataFormatError, match=message), DatasetWriter(path) as w:
        w.add(interaction)


def test_not_a_dataset(tmp_path: Path) -> None:
    with pytest.raises(DatasetNotFoundError, match="no such dataset"):
        open_dataset(tmp_path / "missing")
    (tmp_path / "half").mkdir()
    with pytest.raises(DatasetNotFoundError, match="interrupted write"):
        open_dataset(tmp_path / "half")


def test_existing_destination_needs_overwrite(tmp_path: Path) -> None:
    ds = make_synthetic_dataset(seed=6)
    path = save_dataset(ds, tmp_path / "ds")
    with pytest.raises(SensorimotorError, match="already exists"):
        save_dataset(ds, path)
    other = make_synthetic_dataset(seed=7, behaviors=("poke",))
    save_dataset(other, path, overwrite=True)
    assert open_dataset(path).behaviors == ("poke",)


def test_failed_write_leaves_nothing(tmp_path: Path) -> None:
    objs = [ObjectInfo("a", "c")]
    good = Interaction("a1", "a", "lift", 1, features={"audio": np.zeros(3)})
    bad = Interaction("a2", "a", "lift", 2, features={"audio": np.zeros(4)})
    from sensorimotor.data.store import write_dataset

    with pytest.raises(DataFormatError):
        write_dataset(tmp_path / "ds", info=DatasetInfo("x"), objects=objs, interactions=[good, bad])
    assert list(tmp_path.iterdir()) == []


def test_truncated_manifest_is_detected(tmp_path: Path) -> None:
    path = save_dataset(make_synthetic_dataset(seed=8), tmp_path / "ds")
    schema = json.loads((path / SCHEMA_FILE).read_text())
    manifest = path / schema["files"]["interactions"]
    data = manifest.read_bytes()
    manifest.write_bytes(data[: len(data) // 2])
    with pytest.raises(DataFormatError, match="expected at least"):
        open_dataset(path)
    report = validate_dataset(path)
    assert not report.ok
    assert any("truncated" in p for p in report.problems)
    manifest.write_bytes(data[:-1] + bytes([data[-1] ^ 1]))  # whole, one bit changed
    with pytest.raises(DataFormatError, match="SHA-256"):
        open_dataset(path)


def test_what_an_uncommitted_append_left_is_ignored_then_cut(tmp_path: Path) -> None:
    ds = make_synthetic_dataset(seed=8)
    path = save_dataset(ds, tmp_path / "ds")
    log = path / INTERACTIONS_LOG
    committed = log.read_bytes()
    pack = next((path / PACKS_DIR).rglob("*.bin"))
    pack_bytes = pack.read_bytes()
    with log.open("ab") as f:
        f.write(b"half a record batch")
    with pack.open("ab") as f:
        f.write(b"an array no manifest names")
    assert len(open_dataset(path)) == len(ds)
    assert validate_dataset(path).ok
    with DatasetWriter(path):
        pass  # a writer opening the dataset cuts both back to what is committed
    assert log.read_bytes() == committed and pack.read_bytes() == pack_bytes


def test_validate_reports_every_problem(tmp_path: Path) -> None:
    path = save_dataset(make_synthetic_dataset(seed=9), tmp_path / "ds")
    signals = [e for arrays in _entries(path).values() for e in arrays if e["kind"] == "signal"]
    # Change one signal's bytes and cut another's pack short.
    first, second = signals[0], next(e for e in signals if e["path"] != signals[0]["path"])
    with (path / first["path"]).open("r+b") as f:
        f.seek(first["offset"])
        f.write(b"garbage!")
    os.truncate(path / second["path"], second["offset"])
    report = validate_dataset(path)
    assert not report.ok
    assert len(report.problems) >= 2
    assert all("signal" in p for p in report.problems)


def _crash_writer(path: Path, n_before_crash: int) -> None:
    code = f"""
import os, numpy as np
from sensorimotor.data import DatasetWriter, Interaction
w = DatasetWriter({str(path)!r})
for i in range({n_before_crash}):
    w.add(Interaction(f"crash/{{i}}", "c0_o0", "lift", 100 + i, features={{"audio": np.ones(4)}},
          signals={{}} if False else {{}}))
    if i == 2:
        w.commit()
os._exit(1)  # die without committing the rest or releasing the lock
"""
    subprocess.run([sys.executable, "-c", code], check=False)


def test_crashed_append_resumes(tmp_path: Path) -> None:
    ds = make_synthetic_dataset(seed=10)
    path = save_dataset(ds, tmp_path / "ds")
    _crash_writer(path, 6)
    back = open_dataset(path)  # still valid: the first three were committed
    assert len(back) == len(ds) + 3
    assert (path / ".lock").exists()  # stale lock of a dead process
    # Arrays of the uncommitted ones are not referenced and a new writer removes them.
    with DatasetWriter(path) as w:
        assert "crash/2" in w.ids and "crash/3" not in w.ids
        for i in range(3, 6):
            w.add(Interaction(f"crash/{i}", "c0_o0", "lift", 100 + i, features={"audio": np.ones(4)}))
    report = validate_dataset(path)
    assert report.ok and not report.warnings
    assert orphaned_paths(path) == []
    assert len(open_dataset(path)) == len(ds) + 6


def test_interrupted_create_is_not_a_dataset(tmp_path: Path) -> None:
    code = f"""
import os
import sensorimotor.data.store as store
import sensorimotor.data.store_writer as store_writer  # where the commit looks it up
real = store_writer.atomic_write_bytes
def boom(path, data):
    if path.name == "schema.json" and "generation\\": 1" in data.decode():
        os._exit(3)
    real(path, data)
store_writer.atomic_write_bytes = boom
from sensorimotor.data.synthetic import make_synthetic_dataset
store.save_dataset(make_synthetic_dataset(seed=11), {str(tmp_path / "ds")!r})
"""
    subprocess.run([sys.executable, "-c", code], check=False)
    assert not (tmp_path / "ds").exists()


# -- property-based round trip ---------------------------------------------------------
names = st.text(alphabet="abcdefghij_0123456789", min_size=1, max_size=8).filter(lambda s: s[0] != "_")
finite = st.floats(allow_nan=False, allow_infinity=False, width=64)


@st.composite
def datasets(draw: st.DrawFn) -> Dataset:
    n_obj = draw(st.integers(1, 3))
    objs = [
        ObjectInfo(
            f"obj{i}",
            draw(names),
            {"mass": Quantity(draw(st.floats(0, 1e6)), "kg"), "words": tuple(draw(st.lists(names, max_size=3)))},
        )
        for i in range(n_obj)
    ]
    n_ch = draw(st.integers(1, 3))
    dim = draw(st.integers(1, 5))
    dtype = draw(st.sampled_from([np.float64, np.float32, np.int16]))
    behaviors = draw(st.lists(names, min_size=1, max_size=2, unique=True))
    items = []
    for o in objs:
        for b in behaviors:
            for t in range(draw(st.integers(1, 2))):
                samples = draw(
                    hnp.arrays(
                        dtype,
                        st.tuples(st.integers(0, 6), st.just(n_ch)),
                        elements=st.integers(-32768, 32767)
                        if dtype is np.int16
                        else st.floats(allow_nan=False, allow_infinity=False, width=32 if dtype is np.float32 else 64),
                    )
                )
                items.append(
                    Interaction(
                        f"{o.name}|{b}|{t}",
                        o.name,
                        b,
                        t,
                        signals={"s": Signal(samples, 250.0, [f"c{k}" for k in range(n_ch)], ["V"] * n_ch)},
                        features={"f": np.array(draw(st.lists(finite, min_size=dim, max_size=dim)))},
                        start=draw(st.none() | st.floats(0, 10)),
                        metadata={"k": draw(st.integers(-5, 5))},
                    )
                )
    return Dataset.from_interactions(items, objs, info=DatasetInfo("h"))


@settings(
    max_examples=25, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture, HealthCheck.too_slow]
)
@given(ds=datasets())
def test_round_trip_property(tmp_path_factory: pytest.TempPathFactory, ds: Dataset) -> None:
    path = save_dataset(ds, tmp_path_factory.mktemp("h") / "ds")
    back = open_dataset(path)
    assert_same_dataset(ds, back)
    assert validate_dataset(path).ok


def test_create_empty_then_append(tmp_path: Path) -> None:
    path = create_dataset(tmp_path / "empty", info=DatasetInfo("e"))
    assert len(open_dataset(path)) == 0
    assert validate_dataset(path).ok
    with DatasetWriter(path, commit_every=2) as w:
        w.add_objects([ObjectInfo("a", "c")])
        for t in range(5):
            w.add(Interaction(f"a{t}", "a", "tap", t, features={"audio": np.full(2, t)}))
    ds = open_dataset(path)
    assert len(ds) == 5
    np.testing.assert_array_equal(ds.context("tap", "audio").X[:, 0], np.arange(5))


def test_a_full_pack_is_closed_and_the_next_array_starts_another(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    from sensorimotor.data import store_packs

    monkeypatch.setattr(store_packs, "PACK_BYTES", 1000)  # read where PackAppender looks it up
    ds = make_synthetic_dataset(seed=5)
    path = save_dataset(ds, tmp_path / "ds")
    packs = list((path / PACKS_DIR).rglob("*.bin"))
    contexts = {(r.behavior, m) for r in ds.records for m in (*r.signal_modalities, *r.feature_modalities)}
    assert len(packs) > len(contexts)
    largest = max(np.asarray(s.samples).nbytes for it in ds for s in it.signals.values())
    assert all(p.stat().st_size < 1000 + largest for p in packs)
    assert_same_dataset(ds, open_dataset(path))
    assert validate_dataset(path).ok


def test_a_signal_is_read_into_memory_of_its_own(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    # Not a view of a mapped pack (whose pages would stay in the reader's memory while it is
    # open), and a reader keeps few packs open however many it reads.
    from sensorimotor.data import store_packs

    monkeypatch.setattr(store_packs, "PACK_BYTES", 1000)
    monkeypatch.setattr(store_packs, "OPEN_PACKS", 2)
    ds = make_synthetic_dataset(seed=5)
    path = save_dataset(ds, tmp_path / "ds")
    assert len(list((path / PACKS_DIR / "signals").rglob("*.bin"))) > 2
    back = open_dataset(path)

    def open_signal_packs() -> int:
        n = 0
        for fd in os.listdir("/proc/self/fd"):
            with contextlib.suppress(OSError):  # the listing's own descriptor, closed since
                n += os.readlink(f"/proc/self/fd/{fd}").startswith(str(path / PACKS_DIR / "signals"))
        return n

    for it in ds:
        samples = back.interaction(it.id).signals["torque"].samples
        np.testing.assert_array_equal(samples, it.signals["torque"].samples)
        base = samples
        while base is not None:
            assert not isinstance(base, (np.memmap, memoryview))
            base = getattr(base, "base", None)
        assert open_signal_packs() <= 2


def test_a_truncated_pack_is_named(tmp_path: Path) -> None:
    path = save_dataset(make_synthetic_dataset(seed=5), tmp_path / "ds")
    iid, e = next((iid, e) for iid, arrays in _entries(path).items() for e in arrays if e["kind"] == "signal")
    pack = path / e["path"]
    with pack.open("r+b") as f:
        f.truncate(e["offset"] + e["nbytes"] - 1)
    expected = rf"{re.escape(pack.name)}.*interaction {re.escape(repr(iid))}.*truncated"
    with pytest.raises(DataFormatError, match=expected):
        open_dataset(path).interaction(iid)
    assert not validate_dataset(path).ok
