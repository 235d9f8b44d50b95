"""Datasets of format 1 are read as they are and converted by ``data migrate`` (issue 29, item 2).

``fixtures/store-v1.tar.gz`` holds three datasets written by sensorimotor 3778a7e, the last
version that wrote format 1: the two bundled examples as imported (``csv-wav``,
``features-csv``) and two objects x one trial of the simulated ``demo`` preset (``sim-demo``).
"""

from __future__ import annotations

import tarfile
from pathlib import Path

import numpy as np
import pytest

from sensorimotor.cli import main
from sensorimotor.data import DatasetWriter, open_dataset
from sensorimotor.data.examples import example_path
from sensorimotor.data.importers import import_dataset
from sensorimotor.data.integrity import validate_dataset
from sensorimotor.data.migrate import migrate_dataset
from sensorimotor.data.records import FORMAT_VERSION
from sensorimotor.data.store import (
    PACKS_DIR,
    dataset_fingerprint,
    earlier_dataset_fingerprints,
    read_manifest,
    read_schema,
    save_dataset,
)
from sensorimotor.errors import DataFormatError, SensorimotorError

FIXTURE = Path(__file__).parent / "fixtures" / "store-v1.tar.gz"
#: The fingerprints sensorimotor 3778a7e gave the fixtures: what run directories made on them hold.
RECORDED = {
    "csv-wav": "d106aa4a2ce321967eefb8cacc25dc7a8b0f039f54fb86304ba4051e0d3c3edf",
    "features-csv": "875348ffeef38f7312c129b094d534e9d930164f6fd588cd314cb940f042b0f9",
    "sim-demo": "de5efa1ada08e7be207819e19f5d012ebe2ad2f0a20202896320e3c1e4a1e051",
}


@pytest.fixture(scope="module")
def v1(tmp_path_factory: pytest.TempPathFactory) -> Path:
    root = tmp_path_factory.mktemp("v1")
    with tarfile.open(FIXTURE) as tar:
        tar.extractall(root, filter="data")
    return root


def _assert_same_arrays(a: Path, b: Path) -> int:
    """Every interaction of ``a`` and ``b`` equal, arrays bit for bit with their dtypes; how many arrays."""
    da, db = open_dataset(a), open_dataset(b)
    assert [r.id for r in da.records] == [r.id for r in db.records]
    assert da.objects == db.objects and da.modality_specs == db.modality_specs and da.behaviors == db.behaviors
    n = 0
    for x, y in zip(da, db, strict=True):
        assert (x.object, x.behavior, x.trial, x.start, x.end, dict(x.metadata)) == (
            y.object,
            y.behavior,
            y.trial,
            y.start,
            y.end,
            dict(y.metadata),
        )
        assert x.signals.keys() == y.signals.keys() and x.features.keys() == y.features.keys()
        for m in x.signals:
            sx, sy = np.asarray(x.signals[m].samples), np.asarray(y.signals[m].samples)
            assert sx.dtype == sy.dtype and sx.tobytes() == sy.tobytes() and sx.shape == sy.shape
            n += 1
        for m in x.features:
            assert x.features[m].dtype == y.features[m].dtype
            assert x.features[m].tobytes() == y.features[m].tobytes()
            n += 1
    return n


@pytest.mark.parametrize("name", sorted(RECORDED))
def test_a_format_1_dataset_is_read_as_it_is(v1: Path, name: str) -> None:
    path = v1 / name
    assert read_schema(path)["format_version"] == 1
    report = validate_dataset(path)
    assert report.ok, report.problems
    assert report.arrays_checked > 0
    # A run recorded on it before this version still resumes on it.
    assert RECORDED[name] in earlier_dataset_fingerprints(path)


@pytest.mark.parametrize("name", sorted(RECORDED))
def test_migrate_keeps_every_array_and_the_fingerprint(v1: Path, tmp_path: Path, name: str) -> None:
    dest = tmp_path / name
    report = migrate_dataset(v1 / name, dest)
    assert (report.from_version, report.to_version) == (1, FORMAT_VERSION)
    assert read_schema(dest)["format_version"] == FORMAT_VERSION
    assert report.fingerprint == dataset_fingerprint(dest) == dataset_fingerprint(v1 / name)
    assert _assert_same_arrays(v1 / name, dest) == report.arrays > 0
    assert not (dest / "signals.zarr").exists() and not (dest / "features").exists()
    assert any((dest / PACKS_DIR).rglob("*.bin"))
    # Every array is in a pack, at an offset.
    table = read_manifest(dest, read_schema(dest), "interactions")
    entries = [e for arrays in table.column("arrays").to_pylist() for e in arrays]
    assert entries and all(e["offset"] is not None and e["path"].startswith(PACKS_DIR) for e in entries)


@pytest.mark.parametrize("name", ["csv-wav", "features-csv"])
def test_the_examples_imported_now_have_the_fingerprint_of_format_1(v1: Path, tmp_path: Path, name: str) -> None:
    # Content-only fingerprints: the same import, stored in either format, is the same dataset.
    import_dataset(name, example_path(name), tmp_path / name)  # type: ignore[arg-type]
    assert dataset_fingerprint(tmp_path / name) == dataset_fingerprint(v1 / name)
    _assert_same_arrays(v1 / name, tmp_path / name)


def test_appending_to_format_1_says_to_migrate(v1: Path) -> None:
    with pytest.raises(DataFormatError, match=r"found 1 .*sensorimotor data migrate") as info:
        DatasetWriter(v1 / "sim-demo")
    assert "\n" not in str(info.value)
    assert not (v1 / "sim-demo" / ".lock").exists()


def test_the_cli_migrates_and_says_what_it_checked(
    v1: Path, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    assert main(["data", "migrate", str(v1 / "sim-demo"), str(tmp_path / "new"), "--quiet"]) == 0
    out = capsys.readouterr().out
    assert "format 1 -> 2" in out and "10 interactions, 20 arrays checked" in out
    # DEST exists now: refused without --overwrite, in one line.
    assert main(["data", "migrate", str(v1 / "sim-demo"), str(tmp_path / "new"), "--quiet"]) != 0
    err = capsys.readouterr().err
    assert str(tmp_path / "new") in err and len(err.strip().splitlines()) == 1


def test_a_damaged_source_leaves_nothing_at_dest(tmp_path: Path) -> None:
    from sensorimotor.data.synthetic import make_synthetic_dataset

    src = save_dataset(make_synthetic_dataset(seed=1), tmp_path / "src")
    table = read_manifest(src, read_schema(src), "interactions")
    e = next(e for arrays in table.column("arrays").to_pylist() for e in arrays if e["kind"] == "signal")
    with (src / e["path"]).open("r+b") as f:
        f.seek(e["offset"])
        f.write(b"\xff" * 8)
    with pytest.raises(SensorimotorError, match="SHA-256"):
        migrate_dataset(src, tmp_path / "dest")
    assert not (tmp_path / "dest").exists()


def test_dest_may_not_be_inside_the_source(v1: Path) -> None:
    with pytest.raises(SensorimotorError, match="is inside the source"):
        migrate_dataset(v1 / "csv-wav", v1 / "csv-wav" / "new")
    assert not (v1 / "csv-wav" / "new").exists()
