"""The iCub grasp dataset (Soh, Su & Demiris 2012) as raw streams.

Each ``iCubGraspDataset/<object>_<trial>.txt`` file is one grasp by the iCub's hand: a
``-10000`` header line, then time slices of 7 lines each (9 hand-joint encoders, the 5
per-finger tactile maxima, and 12 taxels for each of the 5 fingers). A grasp becomes one
:class:`~sensorimotor.data.records.Interaction` with behaviour ``grasp`` and three stream
modalities, ``encoders`` (T, 9), ``tactile`` (T, 60) and ``tactile_max`` (T, 5).

The dataset does not state its sample rate, so the streams carry a nominal rate of
:data:`NOMINAL_RATE` Hz: one sample per time slice, so "seconds" are slice indices.
"""

from __future__ import annotations

import re
from collections.abc import Mapping
from os import PathLike
from pathlib import Path

import numpy as np

from sensorimotor.data.dataset import Dataset
from sensorimotor.data.importers._text import (
    MAX_TRIAL,
    describe,
    exists_at_all,
    parse_float,
    parse_floats,
    read_text,
    require_file,
    warn_hidden,
)
from sensorimotor.data.records import (
    DatasetInfo,
    Interaction,
    ModalitySpec,
    ObjectInfo,
    PropertySpec,
    Signal,
)
from sensorimotor.errors import DataFormatError

#: The dataset does not give its sampling rate; one sample per time slice, called 1 Hz.
NOMINAL_RATE = 1.0

#: Behaviour key of every interaction.
BEHAVIOR = "grasp"

#: The 10 classes the dataset's own MATLAB loader uses, in its order.
RELIABLE_OBJECTS: tuple[str, ...] = (
    "empty_vitamin_water",
    "med_vitamin_water",
    "full_vitamin_water",
    "empty_coke",
    "med_coke",
    "blue_bear",
    "monkey_toy",
    "book",
    "lotion",
    "none",
)

#: Objects whose data the README says "should not be considered reliable".
UNRELIABLE_OBJECTS: tuple[str, ...] = ("full_coke",)

FINGERS: tuple[str, ...] = ("thumb", "index", "middle", "ring", "little")
TAXELS_PER_FINGER = 12
ENCODER_CHANNELS: tuple[str, ...] = tuple(f"joint{j}" for j in range(7, 16))
TACTILE_CHANNELS: tuple[str, ...] = tuple(
    f"{finger}.{k}" for finger in FINGERS for k in range(1, TAXELS_PER_FINGER + 1)
)

HEADER_VALUE = -10000.0
LINES_PER_SLICE = 7
#: Values expected on each of a slice's 7 lines.
_LINE_WIDTHS = (len(ENCODER_CHANNELS), len(FINGERS), *(TAXELS_PER_FINGER,) * len(FINGERS))
_LINE_ROLES = (
    "encoders (joints 7-15)",
    "per-finger tactile maxima",
    *(f"{finger} taxels" for finger in FINGERS),
)

_FILE_RE = re.compile(r"^(?P<object>.+)_(?P<trial>\d+)\.txt$")

# The README's own words for each object, and for the bottle/can series (the same
# container with different contents) what the container is and how full it is; "med"
# is the README's "half-full".
_README_NAMES: Mapping[str, str] = {
    "empty_vitamin_water": "plastic bottle (empty)",
    "med_vitamin_water": "plastic bottle (half-full)",
    "full_vitamin_water": "plastic bottle (full)",
    "empty_coke": "soda can (empty)",
    "med_coke": "soda can (half-full)",
    "full_coke": "soda can (full); the README calls its data unreliable",
    "blue_bear": "teddy bear",
    "monkey_toy": "monkey soft-toy",
    "book": "hardcover book",
    "lotion": "a bottle of lotion",
    "none": "no object (baseline empty grasp)",
}
_CONTAINERS: Mapping[str, tuple[str, str]] = {
    "empty_vitamin_water": ("bottle", "empty"),
    "med_vitamin_water": ("bottle", "half"),
    "full_vitamin_water": ("bottle", "full"),
    "empty_coke": ("can", "empty"),
    "med_coke": ("can", "half"),
    "full_coke": ("can", "full"),
}

_RATE_NOTE = (
    f"The dataset does not state its sample rate: {NOMINAL_RATE:g} Hz is nominal, one sample "
    "per time slice of the source file."
)

MODALITIES: Mapping[str, ModalitySpec] = {
    "encoders": ModalitySpec(
        "encoders",
        rate=NOMINAL_RATE,
        channels=ENCODER_CHANNELS,
        units=("deg",) * len(ENCODER_CHANNELS),
        description="Encoder angles of the iCub hand joints 7-15 (degrees). " + _RATE_NOTE,
    ),
    "tactile": ModalitySpec(
        "tactile",
        rate=NOMINAL_RATE,
        channels=TACTILE_CHANNELS,
        units=("raw",) * len(TACTILE_CHANNELS),
        description=(
            "Fingertip taxels, 12 per finger for thumb, index, middle, ring and little "
            "(channels thumb.1 .. little.12). Raw readings 0-255 where LOWER means MORE "
            "pressure (255 = no contact). " + _RATE_NOTE
        ),
    ),
    "tactile_max": ModalitySpec(
        "tactile_max",
        rate=NOMINAL_RATE,
        channels=FINGERS,
        units=("raw",) * len(FINGERS),
        description=(
            "Per-finger tactile maxima as shipped by the dataset, max(255 - taxel reading): "
            "HIGHER means MORE pressure. Close to, but in about a third of the slices not "
            "exactly, the value derived from the same slice's taxels (it differs by a few "
            "units, presumably a separate read). " + _RATE_NOTE
        ),
    ),
}

PROPERTIES: Mapping[str, PropertySpec] = {
    "description": PropertySpec(
        "description", "string", description="The object as the dataset's README describes it"
    ),
    "container": PropertySpec(
        "container",
        "string",
        description="bottle (plastic) or can (soda), for the objects that differ only in contents",
    ),
    "contents": PropertySpec(
        "contents",
        "string",
        description="How full the container is: empty, half (the README's 'med'/half-full) or full",
    ),
}

_INFO = DatasetInfo(
    name="icub-grasp",
    description=(
        "Grasps by the iCub humanoid's hand on 9 everyday objects and an empty grasp ('none'): "
        "hand-joint encoders and fingertip tactile taxels per time slice."
    ),
    provenance=(
        "github.com/clear-nus/icub_grasp_dataset, commit 87dceecaa2f8056025f2ad42b55cb5f46fb77229 "
        "(iCubGraspDataset/*.txt); imported with sensorimotor's icub-grasp importer"
    ),
    license=(
        "Copyright 2012 Harold Soh. Free to use and distribute as long as the copyright "
        "information is kept intact; cite the IROS 2012 paper (README.txt)"
    ),
    citation=(
        "H. Soh, Y. Su, Y. Demiris, 'Online Spatio-Temporal Gaussian Process Experts with "
        "Application to Tactile Classification', IEEE/RSJ IROS 2012"
    ),
    extra={"rate_is_nominal": True},
)


def _grasp_dir(src: Path) -> Path:
    """The folder holding the ``.txt`` files: ``src/iCubGraspDataset`` or ``src`` itself."""
    if not src.is_dir():
        raise DataFormatError(
            src, None, "expected the icub-grasp-soh folder (with iCubGraspDataset/)"
        )
    inner = src / "iCubGraspDataset"
    if exists_at_all(inner) and not inner.is_dir():
        # A link loop or a file by that name would otherwise be read as "no inner folder".
        raise DataFormatError(inner, None, f"expected the folder of grasp files, found {describe(inner)}")
    return inner if inner.is_dir() else src


def read_grasp_file(path: Path) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Read one grasp file.

    Parameters
    ----------
    path : Path
        An ``<object>_<trial>.txt`` file of the dataset.

    Returns
    -------
    encoders : ndarray of shape (T, 9)
        Joints 7-15 in degrees.
    tactile_max : ndarray of shape (T, 5)
        The shipped per-finger maxima of 255 - reading.
    tactile : ndarray of shape (T, 60)
        Raw taxel readings, finger-major (thumb.1 .. little.12).
    """
    lines = [
        (i, s.split()) for i, s in enumerate(read_text(path).splitlines(), start=1) if s.strip()
    ]
    if not lines:
        raise DataFormatError(path, None, "expected a '-10000' header line, found an empty file")
    header_line, header = lines[0]
    if len(header) != 1 or parse_float(header[0], path, header_line, 1) != HEADER_VALUE:
        raise DataFormatError(
            path, f"line {header_line}", f"expected the header '-10000', got {' '.join(header)!r}"
        )
    body = lines[1:]
    if not body or len(body) % LINES_PER_SLICE:
        raise DataFormatError(
            path,
            None,
            f"expected a positive multiple of {LINES_PER_SLICE} non-empty lines after the header "
            f"(time slices of {LINES_PER_SLICE} lines), found {len(body)}",
        )
    rows: list[list[np.ndarray]] = [[] for _ in range(LINES_PER_SLICE)]
    for k, (line_no, values) in enumerate(body):
        role = k % LINES_PER_SLICE
        width = _LINE_WIDTHS[role]
        if len(values) != width:
            raise DataFormatError(
                path,
                f"line {line_no}",
                f"expected {width} values ({_LINE_ROLES[role]}), found {len(values)}",
            )
        rows[role].append(parse_floats(values, path, line_no))
    encoders = np.stack(rows[0])
    tactile_max = np.stack(rows[1])
    tactile = np.concatenate([np.stack(r) for r in rows[2:]], axis=1)
    return encoders, tactile_max, tactile


def _object_info(name: str) -> ObjectInfo:
    props: dict[str, str] = {"description": _README_NAMES[name]}
    if name in _CONTAINERS:
        props["container"], props["contents"] = _CONTAINERS[name]
    return ObjectInfo(name=name, category=name, properties=props)


def load_icub_grasp(src: str | PathLike[str], *, include_unreliable: bool = False) -> Dataset:
    """Load the iCub grasp dataset as raw streams.

    Every ``<object>_<trial>.txt`` file present for an included object becomes one
    interaction with behaviour ``grasp``, id ``<object>_<trial>`` and trial = the file's
    number (so some objects have 21 or 22 trials, not the 20 the README describes).

    Parameters
    ----------
    src : path
        The ``icub-grasp-soh`` folder (holding ``iCubGraspDataset/``), or the
        ``iCubGraspDataset`` folder itself.
    include_unreliable : bool
        Also import ``full_coke``, whose data the README calls unreliable.

    Returns
    -------
    Dataset
        10 objects (11 with ``include_unreliable``), category = object name, with streams

        - ``encoders`` of shape (T, 9): joints 7-15 in degrees;
        - ``tactile`` of shape (T, 60): 5 fingers x 12 taxels, raw 0-255, lower = more pressure;
        - ``tactile_max`` of shape (T, 5): the shipped per-finger max(255 - reading).

        T (4 to 24 on the real data) is the number of time slices. The sample rate is
        unknown: streams carry the nominal :data:`NOMINAL_RATE` (1 Hz, one sample per slice).

    Raises
    ------
    DataFormatError
        For a file name not of the form ``<object>_<trial>.txt`` or naming an unknown
        object or a trial over 1e9, a duplicate trial, a bad header, a line count that is not
        a multiple of 7, a line with the wrong number of values, a non-numeric value, a
        directory or symbolic link loop named like a grasp file, or no grasp files.
    """
    folder = _grasp_dir(Path(src))
    known = RELIABLE_OBJECTS + UNRELIABLE_OBJECTS
    included = RELIABLE_OBJECTS + (UNRELIABLE_OBJECTS if include_unreliable else ())
    files: dict[tuple[str, int], Path] = {}
    warn_hidden(folder, [p.name for p in sorted(folder.iterdir()) if p.name.startswith(".")])
    for path in sorted(folder.iterdir()):
        match = _FILE_RE.match(path.name)
        if path.name.startswith(".") or (path.is_dir() and match is None):
            continue  # hidden entries (said above) and other folders are not grasps
        if match is None:
            raise DataFormatError(path, None, "expected a grasp file named <object>_<trial>.txt")
        # A directory or a link loop named like a grasp is a grasp that cannot be read.
        require_file(path)
        obj, digits = match["object"], match["trial"]
        if len(digits) > len(str(MAX_TRIAL)) or int(digits) > MAX_TRIAL:
            raise DataFormatError(path, None, f"expected a trial number from 0 to {MAX_TRIAL}, got {digits}")
        trial = int(digits)
        if obj not in known:
            raise DataFormatError(
                path, None, f"expected an object among {', '.join(known)}, got {obj!r}"
            )
        if (obj, trial) in files:
            raise DataFormatError(
                path,
                None,
                f"duplicate trial {trial} of {obj!r} (also in {files[(obj, trial)].name})",
            )
        files[(obj, trial)] = path
    if not files:
        raise DataFormatError(folder, None, "expected grasp files <object>_<trial>.txt, found none")

    interactions: list[Interaction] = []
    for obj in included:
        for trial in sorted(t for o, t in files if o == obj):
            path = files[(obj, trial)]
            encoders, tactile_max, tactile = read_grasp_file(path)
            signals = {
                m: Signal(
                    samples, NOMINAL_RATE, MODALITIES[m].channels or (), MODALITIES[m].units or ()
                )
                for m, samples in (
                    ("encoders", encoders),
                    ("tactile", tactile),
                    ("tactile_max", tactile_max),
                )
            }
            interactions.append(
                Interaction(
                    id=f"{obj}_{trial}",
                    object=obj,
                    behavior=BEHAVIOR,
                    trial=trial,
                    signals=signals,
                    metadata={"file": path.name, "n_slices": int(encoders.shape[0])},
                )
            )
    if not interactions:
        raise DataFormatError(
            folder, None, f"expected grasp files of the objects {', '.join(included)}, found none"
        )
    present = [o for o in included if any(it.object == o for it in interactions)]
    return Dataset.from_interactions(
        interactions,
        [_object_info(o) for o in present],
        info=_INFO,
        modalities=MODALITIES,
        properties=PROPERTIES,
    )


__all__ = [
    "NOMINAL_RATE",
    "RELIABLE_OBJECTS",
    "UNRELIABLE_OBJECTS",
    "load_icub_grasp",
    "read_grasp_file",
]
