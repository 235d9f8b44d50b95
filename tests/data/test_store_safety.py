"""Issue 16: nothing a user had is lost, and nothing wrong is read silently.

Overwrite refusals, concurrent writers, checksums verified as arrays are read, the schema's
own checksum, stale temporary directories, and destinations that cannot be written.
"""

from __future__ import annotations

import json
import os
import shutil
import subprocess
import sys
import textwrap
import time
from pathlib import Path
from typing import Any

import numpy as np
import pytest

from sensorimotor.cli import main
from sensorimotor.data import Dataset, DatasetInfo, Interaction, ObjectInfo, open_dataset, save_dataset
from sensorimotor.data.examples import example_path
from sensorimotor.data.importers import import_dataset
from sensorimotor.data.integrity import validate_dataset
from sensorimotor.data.store import (
    SCHEMA_FILE,
    DatasetWriter,
    dataset_fingerprint,
    read_manifest,
    read_schema,
    schema_checksum,
    stale_temp_paths,
)
from sensorimotor.data.synthetic import make_synthetic_dataset
from sensorimotor.errors import ChecksumError, DataFormatError, SensorimotorError


def _tree(path: Path) -> dict[str, bytes]:
    """Every file under ``path`` by relative name, with its bytes (to compare trees)."""
    return {p.relative_to(path).as_posix(): p.read_bytes() for p in sorted(path.rglob("*")) if p.is_file()}


def _dead_pid() -> int:
    proc = subprocess.Popen([sys.executable, "-c", "pass"])
    proc.wait()
    return proc.pid


def _cli_error(capsys: pytest.CaptureFixture[str], argv: list[str]) -> str:
    """Run the CLI, expect the one-line user error (exit 2) and return that line."""
    capsys.readouterr()
    rc = main(argv)
    err = capsys.readouterr().err
    lines = [ln for ln in err.splitlines() if ln.startswith("error:")]
    assert rc == 2, err
    assert len(lines) == 1 and "--debug" not in err and "Traceback" not in err, err
    return lines[0]


@pytest.fixture
def features_src(tmp_path: Path) -> Path:
    src = tmp_path / "src"
    shutil.copytree(example_path("features-csv"), src)
    return src


# -- item 1: --overwrite replaces only a dataset of ours -------------------------------
def test_overwrite_refuses_a_directory_that_is_not_a_dataset(tmp_path: Path) -> None:
    user = tmp_path / "thesis"
    user.mkdir()
    (user / "thesis.tex").write_text("\\documentclass{article}")
    with pytest.raises(SensorimotorError, match=r"thesis.*not a sensorimotor dataset"):
        save_dataset(make_synthetic_dataset(seed=1), user, overwrite=True)
    assert _tree(user) == {"thesis.tex": b"\\documentclass{article}"}
    assert sorted(p.name for p in tmp_path.iterdir()) == ["thesis"]


def test_overwrite_replaces_a_dataset_and_an_empty_directory(tmp_path: Path) -> None:
    path = save_dataset(make_synthetic_dataset(seed=1), tmp_path / "ds")
    save_dataset(make_synthetic_dataset(seed=2, behaviors=("poke",)), path, overwrite=True)
    assert open_dataset(path).behaviors == ("poke",)
    (tmp_path / "empty").mkdir()
    save_dataset(make_synthetic_dataset(seed=3), tmp_path / "empty", overwrite=True)
    assert len(open_dataset(tmp_path / "empty")) > 0
    assert sorted(p.name for p in tmp_path.iterdir()) == ["ds", "empty"]


def test_overwrite_refuses_dest_equal_to_src(features_src: Path, capsys: pytest.CaptureFixture[str]) -> None:
    before = _tree(features_src)
    with pytest.raises(SensorimotorError, match="source"):
        import_dataset("features-csv", features_src, features_src, overwrite=True)
    line = _cli_error(capsys, ["data", "import", "features-csv", str(features_src), str(features_src), "--overwrite"])
    assert str(features_src) in line
    assert _tree(features_src) == before


def test_overwrite_refuses_an_ancestor_of_src(tmp_path: Path) -> None:
    # A dataset of ours that holds the source: replacing it would delete the source.
    dest = save_dataset(make_synthetic_dataset(seed=1), tmp_path / "ds")
    src = dest / "raw"
    shutil.copytree(example_path("features-csv"), src)
    before = _tree(dest)
    with pytest.raises(SensorimotorError, match="source"):
        import_dataset("features-csv", src, dest, overwrite=True)
    assert _tree(dest) == before


def test_save_refuses_the_datasets_own_directory(tmp_path: Path) -> None:
    path = save_dataset(make_synthetic_dataset(seed=1), tmp_path / "ds")
    before = _tree(path)
    with pytest.raises(SensorimotorError, match="source"):
        save_dataset(open_dataset(path), path, overwrite=True)
    with pytest.raises(SensorimotorError, match="source"):
        save_dataset(open_dataset(path), tmp_path, overwrite=True)
    assert _tree(path) == before


def test_overwrite_refuses_a_symlink(tmp_path: Path) -> None:
    real = save_dataset(make_synthetic_dataset(seed=1), tmp_path / "real")
    link = tmp_path / "link"
    link.symlink_to(real)
    with pytest.raises(SensorimotorError, match="symbolic link"):
        save_dataset(make_synthetic_dataset(seed=2), link, overwrite=True)
    assert link.is_symlink() and len(open_dataset(real)) == len(make_synthetic_dataset(seed=1))


def test_cli_overwrite_of_a_user_directory_is_one_line(
    tmp_path: Path, features_src: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    user = tmp_path / "notes"
    user.mkdir()
    (user / "thesis.tex").write_text("x")
    line = _cli_error(capsys, ["data", "import", "features-csv", str(features_src), str(user), "--overwrite"])
    assert str(user) in line and "not a sensorimotor dataset" in line
    assert _tree(user) == {"thesis.tex": b"x"}


# -- item 2: two writers of one DEST ------------------------------------------------------
def _start_slow_save(
    dest: Path, seed: int, tmp: Path, *, overwrite: bool = False
) -> tuple[subprocess.Popen[str], Path]:
    """A process that saves a dataset at ``dest`` and waits, mid-build, for a go file."""
    ready, go = tmp / f"ready-{seed}", tmp / f"go-{seed}"
    code = textwrap.dedent(
        f"""
        import os, time
        import sensorimotor.data.store as store
        from sensorimotor.data.synthetic import make_synthetic_dataset
        real = store.DatasetWriter.add_all
        def slow(self, items):
            open({str(ready)!r}, "w").close()
            while not os.path.exists({str(go)!r}):
                time.sleep(0.02)
            return real(self, items)
        store.DatasetWriter.add_all = slow
        store.save_dataset(make_synthetic_dataset(seed={seed}), {str(dest)!r}, overwrite={overwrite})
        """
    )
    proc = subprocess.Popen([sys.executable, "-c", code], stderr=subprocess.PIPE, text=True)
    for _ in range(3000):
        if ready.exists() or proc.poll() is not None:
            break
        time.sleep(0.01)
    assert ready.exists(), proc.communicate()[1]
    return proc, go


@pytest.mark.parametrize("overwrite", [False, True])
def test_a_second_writer_of_one_dest_fails(tmp_path: Path, overwrite: bool) -> None:
    dest = tmp_path / "ds"
    if overwrite:
        save_dataset(make_synthetic_dataset(seed=5), dest)
    proc, go = _start_slow_save(dest, 1, tmp_path, overwrite=overwrite)
    try:
        with pytest.raises(SensorimotorError, match=r"ds.*another process \(pid \d+\)"):
            save_dataset(make_synthetic_dataset(seed=2, behaviors=("poke",)), dest, overwrite=overwrite)
    finally:
        go.touch()
        _, err = proc.communicate(timeout=120)
    assert proc.returncode == 0, err
    # The first writer's dataset, complete; the second one replaced nothing.
    back = open_dataset(dest)
    assert back.behaviors == ("lift", "shake") and back.info.description.endswith("seed=1)")
    assert validate_dataset(dest).ok
    assert sorted(p.name for p in tmp_path.iterdir() if p.name.startswith(".")) == []


def test_cli_import_into_a_dest_being_written_is_one_line(
    tmp_path: Path, features_src: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    dest = tmp_path / "ds"
    proc, go = _start_slow_save(dest, 1, tmp_path)
    try:
        line = _cli_error(capsys, ["data", "import", "features-csv", str(features_src), str(dest), "--overwrite"])
    finally:
        go.touch()
        _, err = proc.communicate(timeout=120)
    assert proc.returncode == 0, err
    assert str(dest) in line and "another process" in line
    assert open_dataset(dest).info.description.endswith("seed=1)")


def test_overwrite_respects_an_appending_writer(tmp_path: Path) -> None:
    dest = save_dataset(make_synthetic_dataset(seed=1), tmp_path / "ds")
    before = _tree(dest)
    with DatasetWriter(dest):
        with pytest.raises(SensorimotorError, match="another process"):
            save_dataset(make_synthetic_dataset(seed=2), dest, overwrite=True)
        assert (dest / ".lock").exists()
    assert _tree(dest) == before


def test_a_stale_lock_of_a_dead_writer_does_not_block(tmp_path: Path) -> None:
    (tmp_path / ".ds.lock").write_text(str(_dead_pid()))
    save_dataset(make_synthetic_dataset(seed=1), tmp_path / "ds")
    assert sorted(p.name for p in tmp_path.iterdir()) == ["ds"]


# -- item 3: arrays are verified as they are read ----------------------------------------
def _array_entries(path: Path) -> list[tuple[str, dict[str, Any]]]:
    """(interaction id, array entry) of every array in the committed interactions manifest."""
    table = read_manifest(path, read_schema(path), "interactions")
    ids, arrays = table.column("id").to_pylist(), table.column("arrays").to_pylist()
    return [(iid, e) for iid, entries in zip(ids, arrays, strict=True) for e in entries or []]


def _signal_entry(path: Path) -> tuple[str, dict[str, Any], Path]:
    iid, e = next((iid, e) for iid, e in _array_entries(path) if e["kind"] == "signal")
    return iid, e, path / e["path"]


def _overwrite(pack: Path, offset: int, data: bytes) -> None:
    with pack.open("r+b") as f:
        f.seek(offset)
        f.write(data)


def test_a_changed_signal_value_is_a_checksum_error(tmp_path: Path) -> None:
    path = save_dataset(make_synthetic_dataset(seed=1), tmp_path / "ds")
    iid, e, pack = _signal_entry(path)
    _overwrite(pack, e["offset"], np.array([4e37]).tobytes())
    ds = open_dataset(path)
    with pytest.raises(ChecksumError) as info:
        ds.interaction(iid)
    msg = str(info.value)
    assert iid in msg and e["modality"] in msg and str(pack) in msg and "\n" not in msg
    behavior = next(r.behavior for r in ds.records if r.id == iid)
    with pytest.raises(ChecksumError):
        ds.context(behavior, e["modality"], kind="streams")


@pytest.mark.parametrize("damage", ["value", "truncate"])
def test_reproduce_on_a_damaged_array_is_one_line(
    tmp_path: Path, capsys: pytest.CaptureFixture[str], damage: str
) -> None:
    path = save_dataset(make_synthetic_dataset(seed=1), tmp_path / "ds")
    _, e, pack = _signal_entry(path)
    if damage == "value":
        _overwrite(pack, e["offset"], np.array([4e37]).tobytes())
    else:
        os.truncate(pack, e["offset"] + 7)
    out = tmp_path / "run"
    argv = ["reproduce", "recognition", "--data", str(path), "--out", str(out), "--quick", "--scheduler", "serial"]
    line = _cli_error(capsys, argv)
    assert str(pack) in line
    assert not (out / "results.json").exists()


def test_a_zeroed_array_is_a_checksum_error(tmp_path: Path) -> None:
    # What a file system that lost a block reads back: zeros where the values were.
    path = save_dataset(make_synthetic_dataset(seed=1), tmp_path / "ds")
    iid, e, pack = _signal_entry(path)
    _overwrite(pack, e["offset"], bytes(e["nbytes"]))
    with pytest.raises(ChecksumError, match=e["modality"]):
        open_dataset(path).interaction(iid)


def test_a_truncated_pack_is_one_line_naming_the_file(tmp_path: Path) -> None:
    path = save_dataset(make_synthetic_dataset(seed=1), tmp_path / "ds")
    iid, e, pack = _signal_entry(path)
    os.truncate(pack, e["offset"] + 7)
    with pytest.raises(DataFormatError) as info:
        open_dataset(path).interaction(iid)
    msg = str(info.value)
    assert str(pack) in msg and "truncated" in msg and iid in msg and "\n" not in msg
    report = validate_dataset(path)
    assert any(str(pack) in p and "truncated" in p for p in report.problems)


def test_a_changed_feature_vector_is_a_checksum_error(tmp_path: Path) -> None:
    path = save_dataset(make_synthetic_dataset(seed=1), tmp_path / "ds")
    iid, e = next((iid, e) for iid, e in _array_entries(path) if e["kind"] == "features")
    pack = path / e["path"]
    v = np.frombuffer(pack.read_bytes(), "<f8", count=1, offset=e["offset"])
    _overwrite(pack, e["offset"], (v + 1.0).tobytes())
    with pytest.raises(ChecksumError) as info:
        open_dataset(path).interaction(iid)
    assert iid in str(info.value) and e["modality"] in str(info.value) and str(pack) in str(info.value)
    assert not validate_dataset(path).ok


def test_a_missing_feature_vector_is_an_error_naming_the_pack(tmp_path: Path) -> None:
    path = save_dataset(make_synthetic_dataset(seed=1), tmp_path / "ds")
    entries = [(iid, e) for iid, e in _array_entries(path) if e["kind"] == "features"]
    iid, e = max(entries, key=lambda ie: ie[1]["offset"])  # the last vector of a pack
    pack = path / e["path"]
    os.truncate(pack, e["offset"])
    behavior = next(r.behavior for r in open_dataset(path).records if r.id == iid)
    with pytest.raises(DataFormatError, match="truncated") as info:
        open_dataset(path).context(behavior, e["modality"])
    assert str(pack) in str(info.value)


def test_each_array_is_hashed_once(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    # Patched where StoreSource looks it up: the reader module, not the store's facade.
    import sensorimotor.data.store_reader as store_reader

    path = save_dataset(make_synthetic_dataset(seed=1), tmp_path / "ds")
    iid, _, _ = _signal_entry(path)
    ds = open_dataset(path)
    calls: list[int] = []
    real = store_reader.array_sha256

    def counting(arr: np.ndarray) -> str:
        calls.append(1)
        return real(arr)

    monkeypatch.setattr(store_reader, "array_sha256", counting)
    for _ in range(3):
        ds.interaction(iid)
    n = len(calls)
    assert n >= 1
    ds.select(behavior=ds.interaction(iid).behavior).interaction(iid)
    assert len(calls) == n


def test_dataset_fingerprint_covers_schema_and_manifests(tmp_path: Path) -> None:
    a = save_dataset(make_synthetic_dataset(seed=1), tmp_path / "a")
    fp = dataset_fingerprint(a)
    assert len(fp) == 64 and fp == dataset_fingerprint(a)
    # A legitimate change of the schema alone (its checksum recomputed) changes the fingerprint.
    schema = json.loads((a / SCHEMA_FILE).read_text())
    schema["info"]["description"] = "changed"
    _rewrite_schema(a, schema)
    assert dataset_fingerprint(a) != fp
    # A manifest that differs from its recorded sum is no fingerprint at all.
    manifest = a / schema["files"]["objects"]
    manifest.write_bytes(manifest.read_bytes() + b"x")
    with pytest.raises(ChecksumError, match="objects"):
        dataset_fingerprint(a)


def test_identical_data_written_apart_have_one_fingerprint(tmp_path: Path) -> None:
    # Each writer draws its own Zarr group keys and numbers its own manifests: the fingerprint
    # depends on the content only, so a run resumes against an identical regenerated dataset.
    a = save_dataset(make_synthetic_dataset(seed=1), tmp_path / "a")
    b = save_dataset(make_synthetic_dataset(seed=1), tmp_path / "b")
    keys = {d: json.loads((d / SCHEMA_FILE).read_text())["files"] for d in (a, b)}
    assert keys[a]["interactions_sha256"] != keys[b]["interactions_sha256"]  # the stored bytes differ
    assert dataset_fingerprint(a) == dataset_fingerprint(b)
    assert dataset_fingerprint(save_dataset(make_synthetic_dataset(seed=2), tmp_path / "c")) != dataset_fingerprint(a)


# -- item 4: schema.json is protected ---------------------------------------------------------
def _rewrite_schema(path: Path, schema: dict[str, object]) -> None:
    schema.pop("checksum", None)
    schema["checksum"] = schema_checksum(schema)
    (path / SCHEMA_FILE).write_text(json.dumps(schema, indent=2))


@pytest.mark.parametrize(
    ("old", "new"), [('"rate": 500.0', '"rate": 900.0'), ('"joint2"', '"joint9"'), ('"N*m"', '"N*M"')]
)
def test_an_edited_schema_is_reported(tmp_path: Path, old: str, new: str) -> None:
    path = save_dataset(make_synthetic_dataset(seed=1), tmp_path / "ds")
    f = path / SCHEMA_FILE
    text = f.read_text()
    assert old in text
    f.write_text(text.replace(old, new, 1))
    with pytest.raises(ChecksumError, match=r"schema\.json"):
        open_dataset(path)
    report = validate_dataset(path)
    assert not report.ok and any("schema.json" in p and "checksum" in p for p in report.problems)


def test_the_checksum_holds_for_any_json_info(tmp_path: Path) -> None:
    ds = make_synthetic_dataset(seed=1)
    info = DatasetInfo("x", extra={"by_trial": {9: "a", 10: "b"}, "pair": (1, 2.5), "name": "caf\u00e9"})
    path = save_dataset(Dataset.from_interactions(list(ds), objects=ds.objects.values(), info=info), tmp_path / "ds")
    assert open_dataset(path).info.extra["pair"] == [1, 2.5]


def test_a_schema_without_checksum_is_accepted_with_a_warning(tmp_path: Path) -> None:
    path = save_dataset(make_synthetic_dataset(seed=1), tmp_path / "ds")
    schema = json.loads((path / SCHEMA_FILE).read_text())
    assert isinstance(schema.pop("checksum"), str)
    (path / SCHEMA_FILE).write_text(json.dumps(schema, indent=2))
    assert len(open_dataset(path)) == len(make_synthetic_dataset(seed=1))
    report = validate_dataset(path)
    assert report.ok and any("no checksum" in w for w in report.warnings)
    # The next commit writes a protected schema again.
    with DatasetWriter(path) as w:
        w.add(Interaction("new/lift/9", "c0_o0", "lift", 9, features={"audio": np.zeros(4)}))
    assert "checksum" in json.loads((path / SCHEMA_FILE).read_text())
    assert not validate_dataset(path).warnings


# -- item 7: stale temporary directories ---------------------------------------------------
def _killed_save(dest: Path, *, overwrite: bool) -> None:
    code = textwrap.dedent(
        f"""
        import os
        import sensorimotor.data.store as store
        from sensorimotor.data.synthetic import make_synthetic_dataset
        def die(self, items):
            os._exit(9)  # as kill -9 would: no cleanup at all
        store.DatasetWriter.add_all = die
        store.save_dataset(make_synthetic_dataset(seed=1), {str(dest)!r}, overwrite={overwrite})
        """
    )
    assert subprocess.run([sys.executable, "-c", code], check=False).returncode == 9


def test_a_killed_import_leaves_debris_that_the_next_write_removes(tmp_path: Path) -> None:
    dest = tmp_path / "ds"
    _killed_save(dest, overwrite=False)
    assert [p for p in tmp_path.iterdir() if p.name.startswith(".ds.")]  # the debris of the kill
    save_dataset(make_synthetic_dataset(seed=2), dest)
    assert sorted(p.name for p in tmp_path.iterdir()) == ["ds"]


def test_validate_reports_stale_temp_directories(tmp_path: Path) -> None:
    dest = save_dataset(make_synthetic_dataset(seed=1), tmp_path / "ds")
    _killed_save(dest, overwrite=True)
    stale = stale_temp_paths(dest)
    assert stale
    report = validate_dataset(dest)
    assert report.ok and any(str(stale[0]) in w for w in report.warnings)
    save_dataset(make_synthetic_dataset(seed=2), dest, overwrite=True)
    assert sorted(p.name for p in tmp_path.iterdir()) == ["ds"]
    assert not validate_dataset(dest).warnings


def test_a_live_writers_temp_directory_is_kept(tmp_path: Path) -> None:
    live = tmp_path / f".ds.new-{os.getpid()}-0123abcd"
    live.mkdir()
    save_dataset(make_synthetic_dataset(seed=1), tmp_path / "ds")
    assert live.is_dir()


def test_a_dataset_moved_aside_by_a_killed_overwrite_is_restored(tmp_path: Path) -> None:
    dest = save_dataset(make_synthetic_dataset(seed=1), tmp_path / "ds")
    before = _tree(dest)
    aside = tmp_path / f".ds.old-{_dead_pid()}-0123abcd"
    os.replace(dest, aside)  # killed between the two renames of a replacement
    report = validate_dataset(dest)
    assert not report.ok and any("moves it back" in w for w in report.warnings)
    with pytest.raises(SensorimotorError, match="already exists"):
        save_dataset(make_synthetic_dataset(seed=2), dest)
    assert _tree(dest) == before and not aside.exists()


# -- item 11 (DEST): destinations that cannot be written --------------------------------------
@pytest.mark.parametrize("overwrite", [False, True])
def test_dest_that_is_a_file(tmp_path: Path, overwrite: bool) -> None:
    f = tmp_path / "afile"
    f.write_text("keep")
    with pytest.raises(SensorimotorError, match=r"afile.*is a file"):
        save_dataset(make_synthetic_dataset(seed=1), f, overwrite=overwrite)
    assert f.read_text() == "keep" and sorted(p.name for p in tmp_path.iterdir()) == ["afile"]


def test_dest_under_a_file(tmp_path: Path) -> None:
    f = tmp_path / "afile"
    f.write_text("keep")
    with pytest.raises(SensorimotorError, match=r"afile/x/ds.*afile.*is a file"):
        save_dataset(make_synthetic_dataset(seed=1), f / "x" / "ds")
    assert f.read_text() == "keep" and sorted(p.name for p in tmp_path.iterdir()) == ["afile"]


def test_dest_that_cannot_be_created(tmp_path: Path) -> None:
    dest = tmp_path / "deep" / ("x" * 300)  # a name longer than any file system allows
    with pytest.raises(SensorimotorError, match="cannot be created"):
        save_dataset(make_synthetic_dataset(seed=1), dest)
    assert list(tmp_path.iterdir()) == []


def test_a_failed_import_removes_the_parents_it_made(tmp_path: Path) -> None:
    from sensorimotor.data.store import write_dataset

    bad = [Interaction("a1", "a", "lift", 1, features={"audio": np.zeros(3)})]
    bad.append(Interaction("a2", "a", "lift", 2, features={"audio": np.zeros(4)}))
    with pytest.raises(DataFormatError):
        write_dataset(
            tmp_path / "p" / "q" / "ds", info=DatasetInfo("x"), objects=[ObjectInfo("a", "c")], interactions=bad
        )
    assert list(tmp_path.iterdir()) == []


@pytest.mark.parametrize("where", ["afile", "afile/ds", "afile --overwrite"])
def test_cli_bad_dest_is_one_line(
    tmp_path: Path, features_src: Path, capsys: pytest.CaptureFixture[str], where: str
) -> None:
    (tmp_path / "afile").write_text("keep")
    dest, *flags = where.split()
    line = _cli_error(capsys, ["data", "import", "features-csv", str(features_src), str(tmp_path / dest), *flags])
    assert str(tmp_path / dest) in line
    assert (tmp_path / "afile").read_text() == "keep"
    assert sorted(p.name for p in tmp_path.iterdir()) == ["afile", "src"]
