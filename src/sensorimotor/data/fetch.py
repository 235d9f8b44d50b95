"""Download the public robot datasets, verify every file's SHA-256, and import them.

Each dataset in :data:`DATASETS` is a set of files in a public GitHub repository at a
fixed commit. The package records the SHA-256 of every file (``sums/<name>.sha256``,
in ``sha256sum`` format), so a download is accepted only if it is byte for byte the file
that was checked when the dataset was added here.

:func:`fetch_dataset` gets the files into a download cache, then imports the cached
folder into the store. Files come from GitHub by default, or from a mirror laid out as
``<mirror>/<folder>/<path>``: a local directory, a ``file://`` URL or an ``http(s)://``
URL. Nothing unverified is kept: a file whose sum differs, or that cannot be fetched,
is deleted and the fetch fails before anything is imported. Files that were already
verified stay in the cache, so a second attempt fetches only what is missing.

HTTP(S) downloads go through :mod:`pooch`, with the recorded sums as its registry: it
verifies each file before giving it its real name, retries a failed download
(:data:`DEFAULT_RETRIES`) and shows a progress bar of its bytes. A local mirror is copied.

Locations (``$VAR`` overrides the default):

- cache: ``$SENSORIMOTOR_CACHE`` or ``user_cache_dir("sensorimotor")/downloads``,
  then ``/<name>/<path>``;
- datasets: ``$SENSORIMOTOR_DATA`` or ``user_data_dir("sensorimotor")/datasets``,
  then ``/<name>``.
"""

from __future__ import annotations

import contextlib
import hashlib
import logging
import os
import re
import secrets
import shutil
import sys
import urllib.parse
import urllib.request
from collections.abc import Iterator
from dataclasses import dataclass
from importlib import resources
from os import PathLike
from pathlib import Path, PurePosixPath
from typing import BinaryIO

import platformdirs
from tqdm.auto import tqdm

from sensorimotor import __version__
from sensorimotor.data import importers as _importers
from sensorimotor.data.checksums import file_sha256
from sensorimotor.data.store import reserve_destination
from sensorimotor.errors import (
    ChecksumError,
    DataFormatError,
    DatasetNotFoundError,
    SensorimotorError,
    one_line,
)
from sensorimotor.registry import Registry

#: Raw file URL at a commit; ``path`` is percent-quoted.
GITHUB_RAW_TEMPLATE = "https://raw.githubusercontent.com/{repo}/{commit}/{path}"
#: Environment variable that replaces the default download cache directory.
CACHE_ENV = "SENSORIMOTOR_CACHE"
#: Environment variable that replaces the default directory of imported datasets.
DATA_ENV = "SENSORIMOTOR_DATA"
#: Seconds a connection or a read may stall before the download fails.
DEFAULT_TIMEOUT = 60.0
#: Further attempts at a failed download (pooch waits 1 s, then 2 s, ... between them).
DEFAULT_RETRIES = 3

_CHUNK = 1 << 20
_SUMS_PACKAGE = "sensorimotor.data"
_SUMS_DIR = "sums"
# sha256sum's line format: digest, a space, then " " (text) or "*" (binary), then the path.
_SUM_LINE = re.compile(r"^([0-9A-Fa-f]{64}) [ *](.+)$")
_USER_AGENT = f"sensorimotor/{__version__} (+dataset fetch)"


@dataclass(frozen=True)
class RemoteDataset:
    """A public dataset that :func:`fetch_dataset` can download.

    Parameters
    ----------
    name : str
        The name to fetch it by; also the name of its recorded sums file.
    folder : str
        Its folder in a mirror: files are at ``<mirror>/<folder>/<path>``.
    repo : str
        GitHub ``owner/name`` that holds the files.
    commit : str
        The 40-digit commit the files (and their recorded sums) come from.
    format : str
        The import format (a key of :data:`sensorimotor.data.importers.IMPORTERS`).
    description : str
        One line on what the data is.
    license : str
        The terms, as far as the source states them.
    citation : str
        What to cite when using it.
    sums_path : str or None
        A ``sha256sum``-format file to use instead of the packaged sums (for testing a
        new dataset or a private copy); ``None`` uses ``sums/<name>.sha256``.
    """

    name: str
    folder: str
    repo: str
    commit: str
    format: str
    description: str
    license: str
    citation: str
    sums_path: str | None = None

    @property
    def homepage(self) -> str:
        """The repository at the recorded commit."""
        return f"https://github.com/{self.repo}/tree/{self.commit}"

    def github_url(self, path: str) -> str:
        """Raw download URL of one file (a path from :func:`dataset_files`)."""
        return GITHUB_RAW_TEMPLATE.format(
            repo=self.repo, commit=self.commit, path=urllib.parse.quote(path)
        )


_CY101_CITATION = (
    "J. Sinapov, C. Schenck, K. Staley, V. Sukhoy, A. Stoytchev, 'Grounding semantic "
    "categories in behavioral interactions: Experiments with 100 objects', Robotics and "
    "Autonomous Systems 62(5), 2014"
)
_NO_LICENSE = "no licence stated in the source repository: research use, cite the paper"

#: Every dataset that can be fetched, by name (a name given twice is an error).
DATASETS: Registry[RemoteDataset] = Registry("dataset", "dataset")
for _remote in (
    RemoteDataset(
        name="cy101-bins",
        folder="cy101-tatiya-bins",
        repo="gtatiya/Cross-Perception-Behavior-Knowledge-Transfer",
        commit="b454b47d5f6a709f390f56592eae1c9855d21fce",
        format="cy101-bins",
        description="CY101, 100 objects x 9 behaviours x 5 trials: audio, haptic, SURF and "
        "vibro feature vectors (Tatiya's .bin files, 36 files, 14.5 MB)",
        license=_NO_LICENSE,
        citation=_CY101_CITATION + "; G. Tatiya, R. Hosseini, M. C. Hughes, J. Sinapov, "
        "'Sensorimotor Cross-Behavior Knowledge Transfer for Grounded Category "
        "Recognition', ICDL-EpiRob 2019",
    ),
    RemoteDataset(
        name="cy101-txt",
        folder="cy101-sinapov-txt",
        repo="shiqizhang6/perception_pomdp",
        commit="1caf4093fef1b3834f5417bfca91af8585dc2d91",
        format="cy101-txt",
        description="CY101 feature vectors as Sinapov's text files, with word labels, "
        "weights and heights (51 files, 30.5 MB)",
        license=_NO_LICENSE,
        citation=_CY101_CITATION,
    ),
    RemoteDataset(
        name="icub-grasp",
        folder="icub-grasp-soh",
        repo="clear-nus/icub_grasp_dataset",
        commit="87dceecaa2f8056025f2ad42b55cb5f46fb77229",
        format="icub-grasp",
        description="iCub hand grasps of 9 objects plus none: finger encoders and "
        "fingertip taxels (231 files, 1.3 MB)",
        license="free use and distribution keeping the copyright notice (README.txt, "
        "Copyright 2012 Harold Soh); cite the IROS 2012 paper",
        citation="H. Soh, Y. Su, Y. Demiris, 'Online Spatio-Temporal Gaussian Process "
        "Experts with Application to Tactile Classification', IROS 2012",
    ),
    RemoteDataset(
        name="ijcai2016",
        folder="ijcai2016-32obj",
        repo="shiqizhang6/perception_pomdp",
        commit="1caf4093fef1b3834f5417bfca91af8585dc2d91",
        format="ijcai2016",
        description="32 household objects x 7 behaviours x 5 trials: audio, effort and "
        "look features with 105 word labels (58 files, 16.5 MB)",
        license=_NO_LICENSE,
        citation="J. Thomason, J. Sinapov, M. Svetlik, P. Stone, R. Mooney, 'Learning "
        "Multi-Modal Grounded Linguistic Semantics by Playing I Spy', IJCAI 2016",
    ),
):
    DATASETS.add(_remote.name, _remote)


def list_remote_datasets() -> list[RemoteDataset]:
    """Every fetchable dataset, sorted by name."""
    return [DATASETS[k] for k in sorted(DATASETS)]


def get_remote_dataset(name: str) -> RemoteDataset:
    """The fetchable dataset called ``name``; the error lists the known names."""
    return DATASETS.lookup(name)


# -- recorded sums ------------------------------------------------------------------
def _check_relative_path(path: str, source: str, where: str) -> str:
    """Normalise ``./a/b`` to ``a/b``; refuse anything that could leave the cache folder."""
    p = PurePosixPath(path)
    parts = [part for part in p.parts if part != "."]
    if p.is_absolute() or not parts or ".." in parts or "\\" in path or ":" in parts[0]:
        raise DataFormatError(
            source, where, f"expected a relative path inside the dataset, found {path!r}"
        )
    return "/".join(parts)


def parse_sums(text: str, source: str) -> list[tuple[str, str]]:
    """Parse ``sha256sum`` output into ``(path, sha256)`` pairs, in file order.

    Parameters
    ----------
    text : str
        Lines ``<64 hex digits>  <path>``; blank lines are skipped.
    source : str
        Named in errors.

    Returns
    -------
    list of (str, str)
        Paths relative to the dataset folder (``./`` removed) and lower-case sums.
    """
    out: list[tuple[str, str]] = []
    seen: set[str] = set()
    for lineno, line in enumerate(text.splitlines(), start=1):
        if not line.strip():
            continue
        where = f"line {lineno}"
        m = _SUM_LINE.match(line)
        if m is None:
            raise DataFormatError(
                source, where, f"expected '<64 hex digits>  <path>', found {line[:80]!r}"
            )
        path = _check_relative_path(m.group(2), source, where)
        if path in seen:
            raise DataFormatError(source, where, f"expected each path once, {path!r} repeats")
        seen.add(path)
        out.append((path, m.group(1).lower()))
    if not out:
        raise DataFormatError(source, None, "expected at least one '<sha256>  <path>' line")
    return out


def dataset_files(name: str) -> list[tuple[str, str]]:
    """The files of a fetchable dataset with their recorded SHA-256 sums.

    Parameters
    ----------
    name : str
        A key of :data:`DATASETS`.

    Returns
    -------
    list of (str, str)
        ``(path, sha256)`` with paths relative to the dataset folder, like
        ``iCubGraspDataset/blue_bear_1.txt``; they are also the repository paths.
    """
    entry = get_remote_dataset(name)
    if entry.sums_path is not None:
        source = Path(entry.sums_path)
        try:
            text = source.read_text(encoding="utf-8")
        except FileNotFoundError:
            raise DatasetNotFoundError(f"{source}: no such sums file (dataset {name})") from None
        return parse_sums(text, str(source))
    res = resources.files(_SUMS_PACKAGE).joinpath(_SUMS_DIR).joinpath(f"{name}.sha256")
    try:
        text = res.read_text(encoding="utf-8")
    except FileNotFoundError:
        raise SensorimotorError(
            f"{res}: the recorded sums of dataset {name} are missing from the package"
        ) from None
    return parse_sums(text, str(res))


# -- locations ----------------------------------------------------------------------
def default_cache_dir() -> Path:
    """Root of the download cache: ``$SENSORIMOTOR_CACHE`` or the user cache's ``downloads``."""
    env = os.environ.get(CACHE_ENV)
    if env:
        return Path(env).expanduser()
    return Path(platformdirs.user_cache_dir("sensorimotor")) / "downloads"


def default_data_dir() -> Path:
    """Where fetched datasets are imported: ``$SENSORIMOTOR_DATA`` or the user data dir."""
    env = os.environ.get(DATA_ENV)
    if env:
        return Path(env).expanduser()
    return Path(platformdirs.user_data_dir("sensorimotor")) / "datasets"


# -- sources ------------------------------------------------------------------------
@dataclass(frozen=True)
class _Source:
    """Where one dataset's files come from: a base URL or a local folder."""

    entry: RemoteDataset
    base_url: str | None = None  # http(s) mirror root; None with base_dir None means GitHub
    base_dir: Path | None = None  # local mirror root

    def locate(self, path: str) -> str:
        """The URL or local path of one file, for opening and for error messages."""
        if self.base_dir is not None:
            return str(self.base_dir / self.entry.folder / path)
        if self.base_url is not None:
            quoted = urllib.parse.quote(f"{self.entry.folder}/{path}")
            return f"{self.base_url}/{quoted}"
        return self.entry.github_url(path)


def _resolve_source(entry: RemoteDataset, mirror: str | PathLike[str] | None) -> _Source:
    if mirror is None:
        return _Source(entry)
    text = str(os.fspath(mirror))
    scheme = urllib.parse.urlsplit(text).scheme.lower()
    if scheme in ("http", "https"):
        return _Source(entry, base_url=text.rstrip("/"))
    if scheme == "file":
        parts = urllib.parse.urlsplit(text)
        if parts.netloc not in ("", "localhost"):
            raise SensorimotorError(f"{text}: only local file:// URLs can be a mirror")
        base = Path(urllib.request.url2pathname(parts.path))
    elif len(scheme) > 1:  # one letter is a Windows drive, not a scheme
        raise SensorimotorError(
            f"mirror {text!r}: expected a local directory, a file:// URL or an http(s):// URL"
        )
    else:
        base = Path(text).expanduser()
    if not base.is_dir():
        raise DatasetNotFoundError(f"{base}: no such mirror directory")
    return _Source(entry, base_dir=base)


def _copy_stream(src: BinaryIO, dst: BinaryIO) -> str:
    """Copy ``src`` to ``dst`` in chunks; the SHA-256 of what was copied."""
    h = hashlib.sha256()
    while chunk := src.read(_CHUNK):
        h.update(chunk)
        dst.write(chunk)
    return h.hexdigest()


def _checksum_error(source: _Source, path: str, expected: str, actual: str) -> ChecksumError:
    return ChecksumError(
        source.locate(path),
        f"file {path} of dataset {source.entry.name}",
        f"expected SHA-256 {expected}, found {actual}; the download was deleted",
    )


def _copy_from_mirror(source: _Source, path: str, expected: str, target: Path) -> None:
    """Copy one file of a local mirror to ``target`` through a temporary sibling, verified."""
    where = source.locate(path)
    # The name ends in ".part" so that importers' globs (*.txt, *.bin) never match it.
    tmp = target.with_name(f".{target.name}.{secrets.token_hex(4)}.part")
    try:
        try:
            with open(where, "rb") as f, tmp.open("wb") as out:
                actual = _copy_stream(f, out)
        except FileNotFoundError:
            raise DatasetNotFoundError(
                f"{where}: missing from the mirror (file {path} of dataset {source.entry.name})"
            ) from None
        except OSError as exc:
            raise SensorimotorError(f"{where}: cannot copy from the mirror: {exc}") from exc
        if actual != expected:
            raise _checksum_error(source, path, expected, actual)
        os.replace(tmp, target)
    finally:
        with contextlib.suppress(FileNotFoundError):
            tmp.unlink()


class _HashingDownloader:
    """pooch's HTTP downloader, keeping the SHA-256 of what it wrote for the checksum error.

    pooch checks the sum itself and deletes a file that does not match, but its error does
    not say what the file's sum was.
    """

    def __init__(self, timeout: float, progress: bool) -> None:
        import pooch

        headers = {"User-Agent": _USER_AGENT}
        self.http = pooch.HTTPDownloader(timeout=timeout, headers=headers, progressbar=progress)
        self.sha256: str | None = None

    def __call__(self, url: str, output_file: str, pooch_obj: object) -> None:
        self.sha256 = None
        self.http(url, output_file, pooch_obj)
        self.sha256 = file_sha256(Path(output_file))


@contextlib.contextmanager
def _quiet_pooch() -> Iterator[None]:
    """pooch logs every download and retry to stderr; the CLI prints one line per error."""
    import pooch

    logger = pooch.get_logger()
    level = logger.level
    logger.setLevel(logging.WARNING)
    try:
        yield
    finally:
        logger.setLevel(level)


def _download_http(
    source: _Source, path: str, expected: str, cache: Path, timeout: float, retries: int, progress: bool
) -> None:
    """Download one file into ``cache / path`` with pooch: verified, retried; errors name the URL."""
    import pooch
    import requests

    where = source.locate(path)
    # One registry entry per file: the URL is ours (GitHub's quoting, or the mirror's folder).
    registry = pooch.create(
        path=cache,
        base_url="",
        registry={path: f"sha256:{expected}"},
        urls={path: where},
        retry_if_failed=retries,
    )
    downloader = _HashingDownloader(timeout, progress)
    try:
        with _quiet_pooch():
            registry.fetch(path, downloader=downloader)
    except ValueError as exc:  # pooch's hash mismatch, after the retries
        if downloader.sha256 is None or downloader.sha256 == expected:
            raise SensorimotorError(f"{where}: download failed: {exc}") from exc
        raise _checksum_error(source, path, expected, downloader.sha256) from None
    except requests.exceptions.HTTPError as exc:
        resp = exc.response
        status = f"HTTP {resp.status_code} {resp.reason}" if resp is not None else str(exc)
        raise SensorimotorError(f"{where}: download failed: {status}") from exc
    except requests.exceptions.Timeout as exc:
        raise SensorimotorError(f"{where}: download failed: no data for {timeout:g} s (timed out)") from exc
    except requests.exceptions.ConnectionError as exc:
        host = urllib.parse.urlsplit(where).hostname or where
        raise SensorimotorError(
            f"{path}: download failed: cannot reach {host} (offline?); fetch from a copy with --mirror DIR (laid out "
            "like the shared data folder), or import files you have: `sensorimotor data import FORMAT SRC DEST`"
        ) from exc
    except (requests.exceptions.RequestException, OSError) as exc:
        raise SensorimotorError(f"{where}: download failed: {one_line(exc)}") from exc


def _download(
    source: _Source, path: str, expected: str, cache: Path, timeout: float, retries: int, progress: bool
) -> None:
    """Make ``cache / path`` the verified file from ``source``. Failures name the file."""
    if source.base_dir is not None:
        _copy_from_mirror(source, path, expected, cache / path)
    else:
        _download_http(source, path, expected, cache, timeout, retries, progress)


def _fetch_file(
    source: _Source, path: str, expected: str, cache: Path, timeout: float, retries: int, progress: bool
) -> bool:
    """Make ``cache/path`` the verified file; False when it was already there.

    The file is written to a temporary sibling and renamed only once its sum matches,
    so the cache never holds an unverified file under a real name.
    """
    target = cache / path
    if target.is_file():
        if file_sha256(target) == expected:
            return False
        # A stale or damaged copy: it must not survive a failed re-download either.
        target.unlink()
    target.parent.mkdir(parents=True, exist_ok=True)
    _download(source, path, expected, cache, timeout, retries, progress)
    return True


def download_dataset(
    name: str,
    *,
    mirror: str | PathLike[str] | None = None,
    cache_dir: str | PathLike[str] | None = None,
    progress: bool = True,
    timeout: float = DEFAULT_TIMEOUT,
    retries: int = DEFAULT_RETRIES,
) -> Path:
    """Get every file of a dataset into the cache and verify it; no import.

    Parameters and errors as in :func:`fetch_dataset`.

    Returns
    -------
    Path
        ``<cache_dir>/<name>``, laid out like the dataset's mirror folder.
    """
    entry = get_remote_dataset(name)
    files = dataset_files(name)
    source = _resolve_source(entry, mirror)
    cache = (Path(cache_dir).expanduser() if cache_dir is not None else default_cache_dir()) / name
    cache.mkdir(parents=True, exist_ok=True)
    show = progress and sys.stderr.isatty()
    bar = tqdm(files, desc=f"fetch {name}", unit="file", disable=not show, leave=False)
    with bar:
        for path, sha in bar:
            _fetch_file(source, path, sha, cache, timeout, retries, show)
    return cache


def fetch_dataset(
    name: str,
    *,
    mirror: str | PathLike[str] | None = None,
    cache_dir: str | PathLike[str] | None = None,
    dest: str | PathLike[str] | None = None,
    overwrite: bool = False,
    progress: bool = True,
    timeout: float = DEFAULT_TIMEOUT,
    retries: int = DEFAULT_RETRIES,
) -> Path:
    """Download a public dataset, verify each file's SHA-256, and import it into the store.

    Parameters
    ----------
    name : str
        A key of :data:`DATASETS` (``cy101-bins``, ``cy101-txt``, ``icub-grasp``,
        ``ijcai2016``).
    mirror : str or path-like or None
        ``None`` downloads from GitHub at the recorded commit. Otherwise a copy laid
        out as ``<mirror>/<folder>/<path>``: a local directory, a ``file://`` URL or an
        ``http(s)://`` URL.
    cache_dir : str or path-like or None
        Root of the download cache; files go to ``<cache_dir>/<name>/<path>``. Default
        :func:`default_cache_dir`. A cached file whose sum matches is not fetched again.
    dest : str or path-like or None
        Where to write the imported dataset. Default ``default_data_dir() / name``.
    overwrite : bool
        Replace an existing dataset at ``dest``; without it an existing ``dest`` is an
        error, raised before anything is downloaded.
    progress : bool
        Show progress bars over files and over each download's bytes (only when stderr is
        a terminal).
    timeout : float
        Seconds a connection or read may stall.
    retries : int
        Further attempts at a download that failed (a dropped connection, an HTTP error, a
        wrong sum), after waiting 1, 2, ... s (pooch's ``retry_if_failed``).

    Returns
    -------
    Path
        ``dest``.

    Raises
    ------
    ChecksumError
        A file's SHA-256 differs from the recorded one; it names the file and both sums.
    SensorimotorError
        A file is missing from the mirror (:class:`DatasetNotFoundError`), a download
        fails or times out, or ``dest`` exists without ``overwrite``.

    Notes
    -----
    On any error the file being fetched is deleted and nothing is imported; ``dest``
    is left as it was. Files verified before the error stay in the cache: they hold
    the recorded bytes, and the next attempt skips them.
    """
    entry = get_remote_dataset(name)
    target = Path(dest).expanduser() if dest is not None else default_data_dir() / name
    if target.exists() and not overwrite:
        raise SensorimotorError(f"{target}: already exists (pass overwrite to replace it)")
    # Held from before the download: a destination that may not be written (a user's folder
    # for --overwrite, one another process is writing) is refused before anything is fetched.
    with reserve_destination(target, overwrite=overwrite):
        cache = download_dataset(
            name, mirror=mirror, cache_dir=cache_dir, progress=progress, timeout=timeout, retries=retries
        )
        # Looked up on the module at call time so tests can replace the import step.
        return _importers.import_dataset(entry.format, cache, target, overwrite=overwrite)


def clear_cache(name: str, *, cache_dir: str | PathLike[str] | None = None) -> bool:
    """Delete the cached download of one dataset; False when there was none."""
    get_remote_dataset(name)
    cache = (Path(cache_dir).expanduser() if cache_dir is not None else default_cache_dir()) / name
    if not cache.exists():
        return False
    shutil.rmtree(cache)
    return True


__all__ = [
    "DATASETS",
    "RemoteDataset",
    "clear_cache",
    "dataset_files",
    "default_cache_dir",
    "default_data_dir",
    "download_dataset",
    "fetch_dataset",
    "get_remote_dataset",
    "list_remote_datasets",
    "parse_sums",
]
