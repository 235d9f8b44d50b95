"""Importers: real robot datasets and a user's own recordings into :class:`Dataset`.

Each format is a ``load_*`` function returning an in-memory dataset, registered here
(:func:`register_importer`) with its command-line options; :func:`import_dataset` loads and
writes it to the store. Loaders are imported lazily so that an optional dependency
(``rosbags``) is needed only by the format that uses it.

The registry fails loudly: an unknown format is a one-line error listing the registered ones
(:func:`get_importer`), and registering a format name twice is an error, not a silent
replacement of the first.
"""

from __future__ import annotations

import importlib
from collections.abc import Callable
from dataclasses import dataclass
from os import PathLike
from pathlib import Path
from typing import Any, Literal

from sensorimotor.data.dataset import Dataset
from sensorimotor.data.importers._text import describe
from sensorimotor.errors import DatasetNotFoundError
from sensorimotor.registry import Registry


@dataclass(frozen=True)
class ImporterOption:
    """A format-specific option, as a command-line flag and a loader keyword.

    Attributes
    ----------
    flag : str
        The command-line flag, ``--lower-case-words``.
    keyword : str
        The loader's keyword argument it sets (a Python identifier).
    help : str
        The flag's help text.
    kind : {"flag", "path", "str", "float"}
        ``"flag"``: a switch (``True`` when given); otherwise the type of the flag's value.
    """

    flag: str
    keyword: str
    help: str
    kind: Literal["flag", "path", "str", "float"] = "flag"


@dataclass(frozen=True)
class Importer:
    """A registered import format.

    Attributes
    ----------
    name : str
        The format's name (``sensorimotor import FORMAT``).
    summary : str
        One line for the command's help.
    loader : str
        ``"module:function"`` of the ``load_*`` function, imported on first use.
    options : tuple of ImporterOption
        The format's own options.
    """

    name: str
    summary: str
    loader: str
    options: tuple[ImporterOption, ...] = ()

    def load_function(self) -> Callable[..., Dataset]:
        """The loader, imported now."""
        module, _, func = self.loader.partition(":")
        fn: Callable[..., Dataset] = getattr(importlib.import_module(module), func)
        return fn


_PKG = "sensorimotor.data.importers"

#: Shared by the two formats whose source files name other files (the CLI's help lists the
#: formats that take a flag).
_ALLOW_OUTSIDE = ImporterOption(
    "--allow-outside",
    "allow_outside",
    "also read files that contexts.csv or the manifest names outside "
    "the source folder (an absolute path, or ../); refused by default",
)

#: Every import format by name, in registration order (add one with :func:`register_importer`).
IMPORTERS: Registry[Importer] = Registry("import format", "format")


def register_importer(importer: Importer) -> Importer:
    """Add ``importer`` to :data:`IMPORTERS` and return it.

    Raises
    ------
    SensorimotorError
        If a format of that name is registered already.
    """
    if not isinstance(importer, Importer):
        raise TypeError(f"expected an Importer, got {type(importer).__name__}")
    return IMPORTERS.add(importer.name, importer)


for _importer in (
    Importer(
        "cy101-bins",
        "CY101 feature vectors, Tatiya's pickled .bin files (audio, haptic, surf, vibro)",
        f"{_PKG}.cy101:load_cy101_bins",
    ),
    Importer(
        "cy101-txt",
        "CY101 feature vectors, Sinapov's text files, with weight, height and word labels",
        f"{_PKG}.cy101:load_cy101_txt",
    ),
    Importer(
        "icub-grasp",
        "iCub grasp dataset (Soh et al. 2012): hand encoders and tactile taxels as streams",
        f"{_PKG}.icub:load_icub_grasp",
        (
            ImporterOption(
                "--include-unreliable",
                "include_unreliable",
                "also import full_coke, which the dataset's README calls unreliable",
            ),
        ),
    ),
    Importer(
        "ijcai2016",
        "32-object set (Thomason et al. 2016): audio/effort/position features, 105 word labels",
        f"{_PKG}.ijcai2016:load_ijcai2016",
    ),
    Importer(
        "features-csv",
        "your own feature vectors: objects.csv plus <behavior>_<modality>.csv (docs/formats.md)",
        f"{_PKG}.user_csv:load_features_csv",
        (_ALLOW_OUTSIDE,),
    ),
    Importer(
        "csv-wav",
        "your own raw recordings: a manifest CSV of CSV time series and WAV audio (docs/formats.md)",
        f"{_PKG}.user_csv:load_csv_wav",
        (_ALLOW_OUTSIDE,),
    ),
    Importer(
        "rosbag2",
        "ROS 2 bags (JointState, WrenchStamped, audio) cut by a manifest (docs/rosbag2.md)",
        f"{_PKG}.rosbag2:load_rosbag2",
        (
            ImporterOption(
                "--manifest",
                "manifest",
                "CSV of start,end,object,behavior,trial: seconds from the bag's first message "
                "(or start_abs,end_abs: epoch seconds)",
                "path",
            ),
            ImporterOption(
                "--objects",
                "objects",
                "optional objects.csv (name, category, numeric properties)",
                "path",
            ),
            ImporterOption(
                "--names",
                "names",
                "optional CSV of imported_as,modality renaming streams (an export's modalities.csv)",
                "path",
            ),
        ),
    ),
    Importer(
        "lerobot",
        "LeRobot datasets (codebase v2.1, v3.0): one interaction per episode, float features as streams",
        f"{_PKG}.lerobot:load_lerobot",
        (
            ImporterOption(
                "--mapping",
                "mapping",
                "CSV of episode_index,object,behavior[,trial], a row for every episode",
                "path",
            ),
            ImporterOption(
                "--object-from",
                "object_from",
                "take each episode's object from 'task' (its task string) or a column of the episodes table",
                "str",
            ),
            ImporterOption(
                "--behavior-from",
                "behavior_from",
                "take each episode's behaviour from 'task' or a column of the episodes table",
                "str",
            ),
            ImporterOption(
                "--task-pattern",
                "task_pattern",
                "regular expression the task string matches, with groups (?P<object>...) and/or (?P<behavior>...)",
                "str",
            ),
            ImporterOption("--behavior", "behavior", "one behaviour for every episode", "str"),
            ImporterOption(
                "--objects",
                "objects",
                "optional objects.csv (name, category, numeric properties)",
                "path",
            ),
        ),
    ),
):
    register_importer(_importer)
del _importer


def get_importer(name: str) -> Importer:
    """The importer registered under ``name``.

    Raises
    ------
    InvalidOptionError
        If there is none (the one-line message lists the registered formats).
    """
    return IMPORTERS.lookup(name)


def load_source(format: str, src: str | PathLike[str], **options: Any) -> Dataset:
    """Read ``src`` in the given import format into an in-memory dataset."""
    importer = get_importer(format)
    if not Path(src).exists():
        found = describe(Path(src))  # a link loop or a dangling link is not "nothing"
        what = "no such file or directory" if found == "nothing" else f"expected a file or directory, found {found}"
        raise DatasetNotFoundError(f"{src}: {what} (the {format} source)")
    return importer.load_function()(src, **options)


def import_dataset(
    format: str,
    src: str | PathLike[str],
    dest: str | PathLike[str],
    *,
    overwrite: bool = False,
    **options: Any,
) -> Path:
    """Import ``src`` in the given format and write it as a dataset at ``dest``.

    Nothing is written at ``dest`` unless the whole source imported cleanly. ``dest`` is
    checked and locked before the source is read (see
    :func:`~sensorimotor.data.store.write_dataset`), so that a second import into it fails at
    once; it may be neither ``src`` nor a directory that holds ``src``.
    """
    from sensorimotor.data.store import check_not_source, reserve_destination, save_dataset

    check_not_source(dest, src)
    with reserve_destination(dest, overwrite=overwrite):
        dataset = load_source(format, src, **options)
        return save_dataset(dataset, dest, overwrite=overwrite)


__all__ = [
    "IMPORTERS",
    "Importer",
    "ImporterOption",
    "get_importer",
    "import_dataset",
    "load_source",
    "register_importer",
]
