"""Readers of a dataset that a writer appends to see one committed generation (issue 27, item 2).

``data validate``, ``data export`` and ``data objects`` failed with "not a readable Parquet
file" on a healthy dataset while ``simulate`` appended: a commit deleted the manifests of the
generation a reader had just read ``schema.json`` of.
"""

from __future__ import annotations

import threading
from collections.abc import Callable
from pathlib import Path
from typing import Any

import numpy as np
import pytest

from sensorimotor.data import (
    DatasetWriter,
    Interaction,
    ObjectInfo,
    Signal,
    integrity,
    open_dataset,
    save_dataset,
    store,
    store_reader,
)
from sensorimotor.data.integrity import validate_dataset
from sensorimotor.data.store_reader import dataset_fingerprint
from sensorimotor.data.synthetic import make_synthetic_dataset


def _interaction(i: int, *, signal: bool = False) -> Interaction:
    signals = {"torque": Signal(np.full((5, 3), float(i)), 500, ("joint1", "joint2", "joint3"), ("N*m",) * 3)}
    return Interaction(
        f"more/{i}",
        "c0_o0",
        "lift",
        100 + i,
        features={"audio": np.full(4, float(i))},
        signals=signals if signal else {},
    )


@pytest.fixture
def stored(tmp_path: Path) -> Path:
    return save_dataset(make_synthetic_dataset(seed=0), tmp_path / "ds")


def _commit(w: DatasetWriter, i: int) -> None:
    """One commit that adds an object, so it writes a new objects manifest (as a new object's first trial does)."""
    w.add_objects([ObjectInfo(f"new{i}", "c0")])
    w.add(_interaction(i))
    w.commit()


def _commits_after_the_schema_is_read(
    monkeypatch: pytest.MonkeyPatch, module: Any, path: Path, n_commits: int
) -> list[int]:
    """Make ``n_commits`` appends happen right after the next reader in ``module`` read ``schema.json``.

    ``module`` is where the reader looks ``specs_from_schema`` up: ``store_reader`` for
    ``open_dataset``, ``integrity`` for ``validate_dataset``. Each commit adds an object: the
    interactions log only grows, so a commit without objects leaves every reader's generation
    whole; one with objects replaces the objects manifest, of which the writer keeps one
    generation back.
    """
    real: Callable[..., Any] = module.specs_from_schema
    done: list[int] = []

    def specs_then_commit(*args: Any, **kwargs: Any) -> Any:
        out = real(*args, **kwargs)
        if not done:
            done.append(n_commits)
            with DatasetWriter(path) as w:
                for i in range(n_commits):
                    _commit(w, i)
        return out

    monkeypatch.setattr(module, "specs_from_schema", specs_then_commit)
    return done


@pytest.mark.parametrize("n_commits", [1, 3])
def test_open_dataset_reads_one_generation_while_a_writer_commits(
    stored: Path, monkeypatch: pytest.MonkeyPatch, n_commits: int
) -> None:
    before = len(open_dataset(stored))
    done = _commits_after_the_schema_is_read(monkeypatch, store_reader, stored, n_commits)
    ds = open_dataset(stored)
    assert done == [n_commits]
    # One commit: the generation it read is kept for it. More: it starts again on the newest.
    assert len(ds) == (before if n_commits == 1 else before + n_commits)
    assert {r.id for r in ds.records} <= {r.id for r in open_dataset(stored).records}
    ds.context("lift", "audio")  # its arrays are all there


@pytest.mark.parametrize("n_commits", [1, 3])
def test_validate_checks_one_generation_while_a_writer_commits(
    stored: Path, monkeypatch: pytest.MonkeyPatch, n_commits: int
) -> None:
    done = _commits_after_the_schema_is_read(monkeypatch, integrity, stored, n_commits)
    report = validate_dataset(stored)
    assert done == [n_commits]  # the writer did commit while validate read
    assert report.ok, report.problems
    assert not [w for w in report.warnings if "interrupted write" in w], report.warnings


def test_the_fingerprint_is_of_one_generation_while_a_writer_commits(
    stored: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    # Three commits right after the fingerprint read schema.json: its manifests are gone, and
    # it starts again on the newest generation (it failed on a missing manifest before).
    real: Callable[..., Any] = store_reader.read_schema
    done: list[int] = []

    def schema_then_commit(*args: Any, **kwargs: Any) -> Any:
        out = real(*args, **kwargs)
        if not done:
            done.append(3)
            with DatasetWriter(stored) as w:
                for i in range(3):
                    _commit(w, i)
        return out

    monkeypatch.setattr(store_reader, "read_schema", schema_then_commit)
    seen = dataset_fingerprint(stored)
    assert done == [3]
    monkeypatch.undo()
    assert seen == dataset_fingerprint(stored)


def test_the_previous_objects_manifest_is_kept_and_the_one_before_removed(stored: Path) -> None:
    def manifests() -> list[str]:
        return sorted(p.name for p in stored.glob("objects-*.parquet"))

    g = int(store.read_schema(stored)["generation"])
    name = store.OBJECTS_TEMPLATE.format
    assert manifests() == [store.read_schema(stored)["files"]["objects"]]
    first = manifests()
    with DatasetWriter(stored) as w:
        w.add(_interaction(10))
        w.commit()
        assert manifests() == first  # no new object: nothing rewritten
        _commit(w, 0)
        assert manifests() == sorted([*first, name(generation=g + 2)])
        _commit(w, 1)
    assert manifests() == [name(generation=g + 2), name(generation=g + 3)]
    assert store.orphaned_paths(stored) == []  # the kept generation is not an orphan
    assert validate_dataset(stored).warnings == ()


def test_a_reader_keeps_its_generation_while_a_writer_appends_rows(
    stored: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    before = len(open_dataset(stored))
    real: Callable[..., Any] = store_reader.specs_from_schema

    def specs_then_commit(*args: Any, **kwargs: Any) -> Any:
        out = real(*args, **kwargs)
        monkeypatch.setattr(store_reader, "specs_from_schema", real)
        with DatasetWriter(stored) as w:
            for i in range(5):
                w.add(_interaction(i))
                w.commit()
        return out

    monkeypatch.setattr(store_reader, "specs_from_schema", specs_then_commit)
    ds = open_dataset(stored)
    assert len(ds) == before  # the generation it started on, whole, without starting again
    assert len(open_dataset(stored)) == before + 5


def test_validate_says_a_writer_is_appending_and_does_not_call_its_files_orphans(stored: Path) -> None:
    with DatasetWriter(stored) as w:
        w.add(_interaction(0, signal=True))  # its arrays are written, not committed
        report = validate_dataset(stored)
        assert report.ok, report.problems
        assert any("is appending to this dataset" in x and "still growing" in x for x in report.warnings)
        assert any("not committed yet" in x for x in report.warnings), report.warnings
        assert not [x for x in report.warnings if "interrupted write" in x]
    assert not any("appending" in x for x in validate_dataset(stored).warnings)


def test_readers_in_a_loop_beside_a_writer_that_commits_often(stored: Path) -> None:
    stop = threading.Event()
    errors: list[BaseException] = []

    def write() -> None:
        try:
            with DatasetWriter(stored) as w:
                for i in range(60):
                    w.add(_interaction(i, signal=True))
                    w.commit()
        except BaseException as exc:
            errors.append(exc)
        finally:
            stop.set()

    writer = threading.Thread(target=write)
    writer.start()
    reads = 0
    try:
        while not stop.is_set() or reads < 3:
            ds = open_dataset(stored)
            assert len(ds) >= 24
            report = validate_dataset(stored)
            assert report.ok, report.problems
            reads += 1
    finally:
        writer.join()
    assert not errors, errors
    assert len(open_dataset(stored)) == 24 + 60


def test_a_schema_without_a_checksum_shows_its_own_error_not_a_changing_dataset(tmp_path: Path) -> None:
    # An earlier version's schema.json has no checksum; committed_checksum said "None" for it,
    # which never equals None, so every read error was retried as a dataset that changed.
    import json

    from sensorimotor.data.store import open_dataset, save_dataset
    from sensorimotor.errors import SensorimotorError

    path = save_dataset(make_synthetic_dataset(seed=0), tmp_path / "ds")
    schema_file = path / "schema.json"
    schema = json.loads(schema_file.read_text())
    schema.pop("checksum")
    schema_file.write_text(json.dumps(schema))
    (path / schema["files"]["interactions"]).write_bytes(b"not parquet")
    with pytest.raises(SensorimotorError) as err:
        open_dataset(path)
    assert "changed" not in str(err.value)
