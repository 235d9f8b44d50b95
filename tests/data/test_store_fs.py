"""The package's one atomic write (``sensorimotor.data.fs``): a reader sees the old file or the new one, whole."""

from __future__ import annotations

import os
from pathlib import Path

import pytest

from sensorimotor.data import fs


def _siblings(path: Path) -> list[str]:
    return sorted(p.name for p in path.parent.iterdir())


def test_atomic_write_bytes_creates_parents_and_replaces(tmp_path: Path) -> None:
    path = tmp_path / "a" / "b" / "f.bin"
    fs.atomic_write_bytes(path, b"one")
    fs.atomic_write_bytes(path, b"two")
    assert path.read_bytes() == b"two"
    assert _siblings(path) == ["f.bin"]  # no temporary file left


def test_atomic_open_writes_text_in_its_encoding(tmp_path: Path) -> None:
    path = tmp_path / "page.html"
    with fs.atomic_open(path, "w", encoding="utf-8") as f:
        f.write("naïve ✓\n")
    assert path.read_bytes() == "naïve ✓\n".encode()


def test_a_failed_write_leaves_the_old_file_and_no_temporary(tmp_path: Path) -> None:
    path = tmp_path / "results.json"
    path.write_text("old")
    with pytest.raises(RuntimeError, match="disk full"), fs.atomic_open(path, "w", encoding="utf-8") as f:
        f.write("half of the new")
        raise RuntimeError("disk full")
    assert path.read_text() == "old"
    assert _siblings(path) == ["results.json"]


def test_a_failed_rename_removes_the_temporary(tmp_path: Path) -> None:
    path = tmp_path / "taken"
    (path / "inside").mkdir(parents=True)  # a non-empty directory: os.replace cannot replace it
    with pytest.raises(OSError), fs.atomic_open(path) as f:
        f.write(b"x")
    assert _siblings(path) == ["taken"]


def test_the_data_reach_the_disk_before_the_rename(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    path = tmp_path / "f"
    events: list[str] = []
    real_fsync, real_replace = os.fsync, os.replace
    monkeypatch.setattr(fs.os, "fsync", lambda fd: (events.append("fsync"), real_fsync(fd))[1])
    monkeypatch.setattr(fs.os, "replace", lambda a, b: (events.append("replace"), real_replace(a, b))[1])
    fs.atomic_write_bytes(path, b"data")
    assert events == ["fsync", "replace"]
