"""Tests of dataset downloads: mirrors, checksum failures that keep nothing, the cache."""

from __future__ import annotations

import hashlib
import importlib.util
import os
import re
import threading
from collections.abc import Iterator
from functools import partial
from http.server import SimpleHTTPRequestHandler, ThreadingHTTPServer
from pathlib import Path
from typing import Any

import numpy as np
import pooch
import pytest

from sensorimotor.data import fetch
from sensorimotor.data import importers as importers_mod
from sensorimotor.data.checksums import file_sha256
from sensorimotor.data.dataset import Dataset
from sensorimotor.data.fetch import (
    DATASETS,
    RemoteDataset,
    dataset_files,
    download_dataset,
    fetch_dataset,
    list_remote_datasets,
    parse_sums,
)
from sensorimotor.data.importers import IMPORTERS, Importer
from sensorimotor.data.records import DatasetInfo, Interaction, ModalitySpec, ObjectInfo
from sensorimotor.data.store import open_dataset
from sensorimotor.errors import (
    ChecksumError,
    DataFormatError,
    DatasetNotFoundError,
    InvalidOptionError,
    SensorimotorError,
)

TOY_FILES = {"a.txt": b"1.0,2.0,3.0\n", "sub/b.bin": bytes(range(256)) * 4}
TOY_FOLDER = "toy-folder"


def load_toy(src: str | os.PathLike[str]) -> Dataset:
    """A fake importer: one interaction whose features are the numbers in ``a.txt``."""
    values = np.array([float(v) for v in (Path(src) / "a.txt").read_text().split(",")])
    return Dataset.from_interactions(
        [Interaction("cube-lift-1", "cube", "lift", 1, features={"audio": values})],
        [ObjectInfo("cube", "block")],
        info=DatasetInfo(name="toy", description="test data"),
        modalities={"audio": ModalitySpec("audio", dimension=3, description="toy features")},
    )


def load_broken(src: str | os.PathLike[str]) -> Dataset:
    raise DataFormatError(Path(src) / "a.txt", "line 1", "expected something else")


@pytest.fixture
def toy(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> dict[str, Path]:
    """A fake dataset 'toy' with a mirror, a sums file and a registered fake importer."""
    mirror = tmp_path / "mirror"
    for rel, data in TOY_FILES.items():
        f = mirror / TOY_FOLDER / rel
        f.parent.mkdir(parents=True, exist_ok=True)
        f.write_bytes(data)
    sums = tmp_path / "toy.sha256"
    sums.write_text(
        "".join(f"{hashlib.sha256(d).hexdigest()}  ./{p}\n" for p, d in TOY_FILES.items())
    )
    entry = RemoteDataset(
        name="toy",
        folder=TOY_FOLDER,
        repo="someone/toy-repo",
        commit="0123456789abcdef0123456789abcdef01234567",
        format="toy-format",
        description="two tiny files",
        license="none",
        citation="none",
        sums_path=str(sums),
    )
    monkeypatch.setitem(DATASETS, "toy", entry)
    fake = Importer("toy-format", "fake", f"{__name__}:load_toy")
    monkeypatch.setitem(IMPORTERS, "toy-format", fake)
    return {"mirror": mirror, "cache": tmp_path / "cache", "dest": tmp_path / "store" / "toy"}


@pytest.fixture
def download_counter(monkeypatch: pytest.MonkeyPatch) -> list[str]:
    """Records the path of every file actually fetched from a source."""
    calls: list[str] = []
    real = fetch._download

    def counting(source: Any, path: str, *args: Any) -> None:
        calls.append(path)
        real(source, path, *args)

    monkeypatch.setattr(fetch, "_download", counting)
    return calls


def _leftovers(cache: Path) -> list[Path]:
    return [p for p in cache.rglob("*") if p.name.endswith(".part")]


@pytest.fixture
def http_mirror(toy: dict[str, Path]) -> Iterator[str]:
    """The toy mirror served over HTTP on the loopback interface only."""
    handler = partial(_QuietHandler, directory=str(toy["mirror"]))
    server = ThreadingHTTPServer(("127.0.0.1", 0), handler)
    # A short poll interval keeps shutdown (and so each test) quick.
    thread = threading.Thread(target=server.serve_forever, args=(0.02,), daemon=True)
    thread.start()
    try:
        yield f"http://127.0.0.1:{server.server_address[1]}"
    finally:
        server.shutdown()
        server.server_close()


class _QuietHandler(SimpleHTTPRequestHandler):
    def log_message(self, format: str, *args: Any) -> None:
        pass


# -- the catalogue ------------------------------------------------------------------
def test_catalogue_names_formats_and_commits() -> None:
    names = [d.name for d in list_remote_datasets()]
    assert names == ["cy101-bins", "cy101-txt", "icub-grasp", "ijcai2016"]
    for d in list_remote_datasets():
        assert d.format in IMPORTERS
        assert re.fullmatch(r"[0-9a-f]{40}", d.commit)
        assert d.license and d.citation and d.description
        assert d.homepage == f"https://github.com/{d.repo}/tree/{d.commit}"


def test_packaged_sums_have_the_expected_files() -> None:
    counts = {name: len(dataset_files(name)) for name in DATASETS}
    assert counts == {"cy101-bins": 36, "cy101-txt": 51, "icub-grasp": 231, "ijcai2016": 58}
    files = dict(dataset_files("icub-grasp"))
    assert "README.txt" in files and "iCubGraspDataset/blue_bear_1.txt" in files
    assert all(re.fullmatch(r"[0-9a-f]{64}", s) for s in files.values())
    assert DATASETS["cy101-bins"].github_url("Datasets/audio_10x10_datasets/crush_audio.bin") == (
        "https://raw.githubusercontent.com/gtatiya/Cross-Perception-Behavior-Knowledge-Transfer/"
        "b454b47d5f6a709f390f56592eae1c9855d21fce/Datasets/audio_10x10_datasets/crush_audio.bin"
    )


def test_every_checksum_file_belongs_to_a_registered_dataset() -> None:
    from importlib import resources

    folder = resources.files("sensorimotor.data").joinpath("sums")
    sums = {p.name for p in folder.iterdir() if p.name.endswith(".sha256")}
    assert sums == {f"{name}.sha256" for name in DATASETS}, "a checksum file without an entry, or an entry without one"


def test_unknown_dataset_lists_known_names() -> None:
    with pytest.raises(InvalidOptionError, match="icub-grasp"):
        fetch_dataset("no-such-set")
    with pytest.raises(InvalidOptionError):
        dataset_files("no-such-set")


@pytest.mark.parametrize(
    ("text", "match"),
    [
        ("nonsense\n", "line 1: expected '<64 hex digits>"),
        (f"{'a' * 64}  ./ok.txt\n{'b' * 63}  ./x.txt\n", "line 2"),
        (f"{'a' * 64}  /etc/passwd\n", "relative path"),
        (f"{'a' * 64}  ./sub/../../escape\n", "relative path"),
        (f"{'a' * 64}  ./x\n{'b' * 64}  x\n", "repeats"),
        ("\n\n", "at least one"),
    ],
)
def test_parse_sums_rejects_bad_lines(text: str, match: str) -> None:
    with pytest.raises(DataFormatError, match=match) as info:
        parse_sums(text, "SUMS")
    assert info.value.path == "SUMS"


def test_parse_sums_normalises_paths_and_case() -> None:
    text = f"{'A' * 64}  ./d/x.txt\n\n{'b' * 64} *y.bin\n"
    assert parse_sums(text, "S") == [("d/x.txt", "a" * 64), ("y.bin", "b" * 64)]


# -- fetching from mirrors ----------------------------------------------------------
def test_fetch_from_local_mirror_imports(toy: dict[str, Path]) -> None:
    out = fetch_dataset("toy", mirror=toy["mirror"], cache_dir=toy["cache"], dest=toy["dest"])
    assert out == toy["dest"]
    ds = open_dataset(out)
    assert len(ds) == 1 and ds.object_names == ("cube",)
    for rel, data in TOY_FILES.items():
        assert (toy["cache"] / "toy" / rel).read_bytes() == data
    assert _leftovers(toy["cache"]) == []


def test_fetch_from_file_url(toy: dict[str, Path]) -> None:
    uri = toy["mirror"].as_uri()
    assert uri.startswith("file://")
    fetch_dataset("toy", mirror=uri, cache_dir=toy["cache"], dest=toy["dest"], progress=False)
    assert (toy["dest"] / "schema.json").is_file()


def test_fetch_over_http(toy: dict[str, Path], http_mirror: str) -> None:
    fetch_dataset("toy", mirror=http_mirror + "/", cache_dir=toy["cache"], dest=toy["dest"])
    assert len(open_dataset(toy["dest"])) == 1
    assert file_sha256(toy["cache"] / "toy" / "sub/b.bin") == hashlib.sha256(
        TOY_FILES["sub/b.bin"]
    ).hexdigest()


def test_http_404_is_an_error_naming_the_url(toy: dict[str, Path], http_mirror: str) -> None:
    (toy["mirror"] / TOY_FOLDER / "sub" / "b.bin").unlink()
    msg = r"toy-folder/sub/b\.bin: download failed: HTTP 404"
    with pytest.raises(SensorimotorError, match=msg):
        fetch_dataset("toy", mirror=http_mirror, cache_dir=toy["cache"], dest=toy["dest"], retries=0)
    assert not toy["dest"].exists()
    assert not (toy["cache"] / "toy" / "sub" / "b.bin").exists()
    assert _leftovers(toy["cache"]) == []
    assert sorted(p.name for p in (toy["cache"] / "toy").rglob("*") if p.is_file()) == ["a.txt"]


def test_http_corruption_is_a_checksum_error(toy: dict[str, Path], http_mirror: str) -> None:
    (toy["mirror"] / TOY_FOLDER / "a.txt").write_bytes(b"9.0,9.0,9.0\n")
    with pytest.raises(ChecksumError, match=r"http://127\.0\.0\.1:\d+/toy-folder/a\.txt") as info:
        fetch_dataset("toy", mirror=http_mirror, cache_dir=toy["cache"], dest=toy["dest"], retries=0)
    assert hashlib.sha256(b"9.0,9.0,9.0\n").hexdigest() in str(info.value)
    assert hashlib.sha256(TOY_FILES["a.txt"]).hexdigest() in str(info.value)
    assert not (toy["cache"] / "toy" / "a.txt").exists()
    assert not toy["dest"].exists()
    assert [p for p in (toy["cache"] / "toy").rglob("*") if p.is_file()] == []


def test_http_failures_are_retried(toy: dict[str, Path], monkeypatch: pytest.MonkeyPatch) -> None:
    """A server error, then a truncated body: the third attempt gets the file."""
    monkeypatch.setattr(pooch.core.time, "sleep", lambda seconds: None)  # pooch's back-off
    attempts: list[str] = []

    class Flaky(_QuietHandler):
        def do_GET(self) -> None:
            attempts.append(self.path)
            if self.path.endswith("a.txt") and attempts.count(self.path) == 1:
                self.send_error(503)
            elif self.path.endswith("a.txt") and attempts.count(self.path) == 2:
                self.send_response(200)
                self.send_header("Content-Length", "12")
                self.end_headers()
                self.wfile.write(b"9.0,9.0,9.0\n")  # the right length, the wrong bytes
            else:
                super().do_GET()

    handler = partial(Flaky, directory=str(toy["mirror"]))
    server = ThreadingHTTPServer(("127.0.0.1", 0), handler)
    threading.Thread(target=server.serve_forever, args=(0.02,), daemon=True).start()
    try:
        url = f"http://127.0.0.1:{server.server_address[1]}"
        download_dataset("toy", mirror=url, cache_dir=toy["cache"], retries=2)
    finally:
        server.shutdown()
        server.server_close()
    assert attempts.count(f"/{TOY_FOLDER}/a.txt") == 3
    assert (toy["cache"] / "toy" / "a.txt").read_bytes() == TOY_FILES["a.txt"]


def test_http_timeout_is_an_error(toy: dict[str, Path]) -> None:
    released = threading.Event()

    class Stalling(_QuietHandler):
        def do_GET(self) -> None:
            released.wait(5.0)  # answer nothing until the client has given up

    server = ThreadingHTTPServer(("127.0.0.1", 0), Stalling)
    server.daemon_threads = False  # so server_close() waits for the stalled handler
    threading.Thread(target=server.serve_forever, args=(0.02,), daemon=True).start()
    try:
        url = f"http://127.0.0.1:{server.server_address[1]}"
        with pytest.raises(SensorimotorError, match=r"a\.txt: download failed: .*timed out"):
            download_dataset("toy", mirror=url, cache_dir=toy["cache"], timeout=0.2, retries=0)
    finally:
        released.set()
        server.shutdown()
        server.server_close()
    assert _leftovers(toy["cache"]) == []
    assert not (toy["cache"] / "toy" / "a.txt").exists()


def test_default_source_is_github_at_the_commit(
    toy: dict[str, Path], monkeypatch: pytest.MonkeyPatch
) -> None:
    requested: list[str] = []

    def fake_download(self: pooch.HTTPDownloader, url: str, output_file: str, _: object) -> None:
        requested.append(url)
        assert self.kwargs["timeout"] == 5.0
        assert self.kwargs["headers"]["User-Agent"].startswith("sensorimotor/")
        rel = url.rsplit("/01234567", 1)[1].split("/", 1)[1]
        Path(output_file).write_bytes(TOY_FILES[rel])

    monkeypatch.setattr(pooch.HTTPDownloader, "__call__", fake_download)
    download_dataset("toy", cache_dir=toy["cache"], timeout=5.0)
    base = "https://raw.githubusercontent.com/someone/toy-repo/" + DATASETS["toy"].commit
    assert requested == [f"{base}/a.txt", f"{base}/sub/b.bin"]


# -- failures keep nothing ----------------------------------------------------------
def test_corrupted_file_raises_and_keeps_nothing(toy: dict[str, Path]) -> None:
    bad = toy["mirror"] / TOY_FOLDER / "sub" / "b.bin"
    bad.write_bytes(b"tampered")
    expected = hashlib.sha256(TOY_FILES["sub/b.bin"]).hexdigest()
    actual = hashlib.sha256(b"tampered").hexdigest()
    with pytest.raises(ChecksumError) as info:
        fetch_dataset("toy", mirror=toy["mirror"], cache_dir=toy["cache"], dest=toy["dest"])
    msg = str(info.value)
    assert str(bad) in msg and "sub/b.bin" in msg and expected in msg and actual in msg
    assert not (toy["cache"] / "toy" / "sub" / "b.bin").exists()
    assert _leftovers(toy["cache"]) == []
    assert not toy["dest"].exists()
    # The file verified before the failure stays: it holds the recorded bytes.
    assert (toy["cache"] / "toy" / "a.txt").read_bytes() == TOY_FILES["a.txt"]


def test_missing_file_on_mirror_is_an_error(toy: dict[str, Path]) -> None:
    (toy["mirror"] / TOY_FOLDER / "a.txt").unlink()
    with pytest.raises(DatasetNotFoundError, match=r"a\.txt: missing from the mirror"):
        fetch_dataset("toy", mirror=toy["mirror"], cache_dir=toy["cache"], dest=toy["dest"])
    assert not toy["dest"].exists()
    assert _leftovers(toy["cache"]) == []


def test_failed_import_leaves_no_dataset(
    toy: dict[str, Path], monkeypatch: pytest.MonkeyPatch
) -> None:
    monkeypatch.setitem(
        IMPORTERS, "toy-format", Importer("toy-format", "fake", f"{__name__}:load_broken")
    )
    with pytest.raises(DataFormatError, match="expected something else"):
        fetch_dataset("toy", mirror=toy["mirror"], cache_dir=toy["cache"], dest=toy["dest"])
    assert not toy["dest"].exists()
    # Nor any temporary directory of the store beside it.
    parent = toy["dest"].parent
    assert not parent.exists() or list(parent.iterdir()) == []


def test_bad_mirror_arguments(toy: dict[str, Path]) -> None:
    kw: dict[str, Any] = {"cache_dir": toy["cache"], "dest": toy["dest"]}
    with pytest.raises(DatasetNotFoundError, match="no such mirror directory"):
        fetch_dataset("toy", mirror=toy["mirror"] / "nope", **kw)
    with pytest.raises(SensorimotorError, match="expected a local directory"):
        fetch_dataset("toy", mirror="ftp://example.org/x", **kw)
    with pytest.raises(SensorimotorError, match="only local file"):
        fetch_dataset("toy", mirror="file://host/x", **kw)


# -- the cache ----------------------------------------------------------------------
def test_cached_files_are_not_fetched_again(
    toy: dict[str, Path], download_counter: list[str]
) -> None:
    kw: dict[str, Any] = {"mirror": toy["mirror"], "cache_dir": toy["cache"], "dest": toy["dest"]}
    fetch_dataset("toy", **kw)
    assert download_counter == ["a.txt", "sub/b.bin"]
    cached = toy["cache"] / "toy" / "a.txt"
    mtime = cached.stat().st_mtime_ns
    fetch_dataset("toy", overwrite=True, **kw)
    assert download_counter == ["a.txt", "sub/b.bin"]
    assert cached.stat().st_mtime_ns == mtime
    # A damaged cached copy is replaced by a verified one.
    cached.write_bytes(b"damaged")
    fetch_dataset("toy", overwrite=True, **kw)
    assert download_counter[2:] == ["a.txt"]
    assert cached.read_bytes() == TOY_FILES["a.txt"]


def test_damaged_cache_and_missing_mirror_file_keeps_nothing(toy: dict[str, Path]) -> None:
    cached = toy["cache"] / "toy" / "a.txt"
    cached.parent.mkdir(parents=True)
    cached.write_bytes(b"damaged")
    (toy["mirror"] / TOY_FOLDER / "a.txt").unlink()
    with pytest.raises(DatasetNotFoundError):
        download_dataset("toy", mirror=toy["mirror"], cache_dir=toy["cache"])
    assert not cached.exists()


def test_existing_dest_fails_before_downloading(
    toy: dict[str, Path], download_counter: list[str]
) -> None:
    toy["dest"].mkdir(parents=True)
    with pytest.raises(SensorimotorError, match="already exists"):
        fetch_dataset("toy", mirror=toy["mirror"], cache_dir=toy["cache"], dest=toy["dest"])
    assert download_counter == []


def test_overwrite_of_a_users_folder_fails_before_downloading(
    toy: dict[str, Path], download_counter: list[str]
) -> None:
    toy["dest"].mkdir(parents=True)
    (toy["dest"] / "thesis.tex").write_text("mine")
    with pytest.raises(SensorimotorError, match="refusing to overwrite it"):
        fetch_dataset("toy", mirror=toy["mirror"], cache_dir=toy["cache"], dest=toy["dest"], overwrite=True)
    assert download_counter == [] and (toy["dest"] / "thesis.tex").read_text() == "mine"


def test_environment_sets_default_locations(
    toy: dict[str, Path], tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    monkeypatch.setenv("SENSORIMOTOR_CACHE", str(tmp_path / "envcache"))
    monkeypatch.setenv("SENSORIMOTOR_DATA", str(tmp_path / "envdata"))
    out = fetch_dataset("toy", mirror=toy["mirror"])
    assert out == tmp_path / "envdata" / "toy"
    assert (tmp_path / "envcache" / "toy" / "sub" / "b.bin").is_file()
    assert fetch.clear_cache("toy") is True
    assert not (tmp_path / "envcache" / "toy").exists()
    assert fetch.clear_cache("toy") is False


def test_defaults_without_environment(monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.delenv("SENSORIMOTOR_CACHE", raising=False)
    monkeypatch.delenv("SENSORIMOTOR_DATA", raising=False)
    assert fetch.default_cache_dir().parts[-2:] == ("sensorimotor", "downloads")
    assert fetch.default_data_dir().parts[-2:] == ("sensorimotor", "datasets")


def test_progress_bar_is_silent_without_a_terminal(
    toy: dict[str, Path], capsys: pytest.CaptureFixture[str]
) -> None:
    download_dataset("toy", mirror=toy["mirror"], cache_dir=toy["cache"], progress=True)
    assert capsys.readouterr().err == ""


# -- real data ----------------------------------------------------------------------
@pytest.mark.realdata
@pytest.mark.parametrize("name", sorted(DATASETS))
def test_recorded_sums_equal_shared_sums(shared_data: Path, name: str) -> None:
    shared = shared_data / DATASETS[name].folder / "SHA256SUMS"
    assert dataset_files(name) == parse_sums(shared.read_text(), str(shared))


@pytest.mark.realdata
@pytest.mark.parametrize("name", sorted(DATASETS))
def test_real_mirror_matches_every_recorded_sum(
    shared_data: Path, tmp_path: Path, name: str
) -> None:
    cache = download_dataset(name, mirror=shared_data, cache_dir=tmp_path, progress=False)
    files = dataset_files(name)
    # Each file was hashed while copied; check the cache holds exactly those files.
    on_disk = sorted(p.relative_to(cache).as_posix() for p in cache.rglob("*") if p.is_file())
    assert on_disk == sorted(p for p, _ in files)


@pytest.mark.realdata
def test_fetch_icub_grasp_from_shared_mirror(
    shared_data: Path, tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    """The whole path on real data; the import step is the real icub loader when present."""
    if importlib.util.find_spec("sensorimotor.data.importers.icub") is None:
        calls: list[tuple[str, Path]] = []

        def fake_import(fmt: str, src: Path, dest: Path, *, overwrite: bool = False) -> Path:
            calls.append((fmt, Path(src)))
            return Path(dest)

        monkeypatch.setattr(importers_mod, "import_dataset", fake_import)
    dest = tmp_path / "store" / "icub-grasp"
    out = fetch_dataset(
        "icub-grasp", mirror=shared_data, cache_dir=tmp_path / "cache", dest=dest, progress=False
    )
    assert out == dest
    cache = tmp_path / "cache" / "icub-grasp"
    for path, sha in dataset_files("icub-grasp"):
        assert file_sha256(cache / path) == sha
    if importlib.util.find_spec("sensorimotor.data.importers.icub") is None:
        assert calls == [("icub-grasp", cache)]
        pytest.skip("icub importer not written yet: files verified, import step mocked")
    assert len(open_dataset(dest)) > 0


def test_no_network_says_what_to_do_offline(toy: dict[str, Path]) -> None:
    import socket

    with socket.socket() as s:  # a port nothing listens on: the connection is refused
        s.bind(("127.0.0.1", 0))
        port = s.getsockname()[1]
    with pytest.raises(SensorimotorError) as info:
        download_dataset("toy", mirror=f"http://127.0.0.1:{port}", cache_dir=toy["cache"], timeout=2, retries=0)
    msg = str(info.value)
    assert "\n" not in msg and len(msg) < 300 and "cannot reach 127.0.0.1 (offline?)" in msg
    assert "--mirror DIR" in msg and "sensorimotor data import" in msg


def test_a_dataset_named_twice_is_an_error() -> None:
    # A dict literal keeps the last of two entries with one name, without a word.
    import dataclasses

    from sensorimotor.data.fetch import DATASETS
    from sensorimotor.errors import SensorimotorError

    name, item = next(iter(DATASETS.items()))
    assert all(key == entry.name for key, entry in DATASETS.items())
    with pytest.raises(SensorimotorError, match="registered twice"):
        DATASETS.add(name, dataclasses.replace(item))
    assert DATASETS[name] is item
