"""The "ijcai2016" 32-object set (Thomason et al. 2016): features and 105 word labels.

A Kinova MICO arm explored 32 household objects with 7 behaviours plus look, 5 trials
each (the objects and behaviours of the "I Spy" dataset). The source holds feature
vectors only, in ``sensorimotor_features/<behavior>_<modality>.txt``, and the objects'
labels for 105 predicates.
"""

from __future__ import annotations

import re
from dataclasses import dataclass
from os import PathLike
from pathlib import Path
from typing import Any

import numpy as np

from sensorimotor.data.dataset import Dataset
from sensorimotor.data.importers._text import (
    exists_at_all,
    iter_csv_rows,
    parse_float,
    parse_floats,
    parse_int,
    require_file,
)
from sensorimotor.data.records import DatasetInfo, Interaction, ModalitySpec, ObjectInfo, PropertySpec
from sensorimotor.errors import DataFormatError

__all__ = ["IJCAI2016_BEHAVIORS", "load_ijcai2016"]

#: The interactive behaviours; ``look`` comes on top of them.
IJCAI2016_BEHAVIORS: tuple[str, ...] = ("drop", "grasp", "hold", "lift", "lower", "press", "push")

N_TRIALS = 5

#: Where the files lie under the source folder.
SOURCE_DIR = "data/ijcai2016"
FEATURES_TEMPLATE = "sensorimotor_features/{behavior}_{suffix}.txt"
VGG_IDS_FILE = "sensorimotor_features/look_vgg_ids.txt"


@dataclass(frozen=True)
class _Modality:
    key: str  # modality key in the dataset
    suffix: str  # file name is <behavior>_<suffix>.txt
    dimension: int
    description: str


_AUDIO = _Modality("audio", "audio", 100, "audio features (100 values)")
_EFFORT = _Modality(
    "effort", "effort", 60,
    "arm joint efforts: 10 temporal bins x 6 joints; byte-identical to position in the source",
)
_POSITION = _Modality(
    "position", "position", 60,
    "arm joint positions: 10 temporal bins x 6 joints; byte-identical to effort in the source, "
    "so only one of the two signals is really present",
)
_FINGERS = _Modality(
    "fingers", "fingers", 20,
    "finger positions during the grasp: 10 temporal bins x 2 fingers (layout inferred from the "
    "values; the source does not document it)",
)
_ENDFINGERS = _Modality(
    "endfingers", "endfingers", 2, "the 2 fingers' positions at the end of the grasp"
)
_COLOR = _Modality("color", "color", 64, "colour histogram of the object's image (64 bins)")
_SHAPE = _Modality(
    "shape", "shape", 308,
    "shape histogram of the object's point cloud (308 bins; the source's fpfh features)",
)
_VGG = _Modality("vgg", "vgg", 4096, "VGG fc7 activations of the object's image (4096 values)")

#: Every (behaviour, modality) file read.
_FILES: tuple[tuple[str, _Modality], ...] = (
    *((b, m) for b in IJCAI2016_BEHAVIORS for m in (_AUDIO, _EFFORT, _POSITION)),
    ("grasp", _FINGERS),
    ("grasp", _ENDFINGERS),
    ("look", _COLOR),
    ("look", _SHAPE),
    ("look", _VGG),
)
_MODALITY_ORDER = (_AUDIO, _EFFORT, _POSITION, _FINGERS, _ENDFINGERS, _COLOR, _SHAPE, _VGG)
_BEHAVIOR_ORDER = (*IJCAI2016_BEHAVIORS, "look")
_LABEL_VALUES = {1.0: "words", -1.0: "words_negative", 0.0: None}


def _root(src: Path) -> Path:
    # A directory or a link loop named object_list.csv is an error about it, not "no source".
    for root in (src / SOURCE_DIR, src):  # src may be data/ijcai2016 itself
        if exists_at_all(root / "object_list.csv"):
            require_file(root / "object_list.csv")
            return root
    raise DataFormatError(
        src, None, "expected the ijcai2016-32obj folder, holding data/ijcai2016/object_list.csv"
    )


def _read_objects(path: Path) -> dict[int, str]:
    """Object id -> name, from ``name,id`` rows (ids 1..n)."""
    out: dict[int, str] = {}
    names: dict[str, int] = {}
    for line, cells in iter_csv_rows(path):
        if line == 1 and [c.strip() for c in cells] == ["name", "id"]:
            continue
        if len(cells) != 2:
            raise DataFormatError(path, f"line {line}", f"expected 2 cells (name, id), got {len(cells)}")
        name = cells[0].strip()
        oid = parse_int(cells[1], path, line, 2)
        if not name:
            raise DataFormatError(path, f"line {line}, column 1", "expected an object name")
        if oid in out:
            raise DataFormatError(path, f"line {line}, column 2", f"expected unique ids, {oid} repeats")
        if name in names:
            raise DataFormatError(path, f"line {line}, column 1", f"expected unique names, {name!r} repeats")
        out[oid] = name
        names[name] = oid
    if not out:
        # Checked here: with no objects, labels.csv would be blamed for its columns.
        raise DataFormatError(path, None, "expected rows 'name,id' (ids 1..n), found none")
    if sorted(out) != list(range(1, len(out) + 1)):
        raise DataFormatError(path, None, f"expected object ids 1..{len(out)}, got {sorted(out)}")
    return dict(sorted(out.items()))


def _read_labels(path: Path, objects: dict[int, str]) -> tuple[dict[str, dict[str, list[str]]], int]:
    """Per object name, its positive and negative predicates; and the number of predicates."""
    rows = iter_csv_rows(path)
    header = next(rows, None)
    if header is None:
        raise DataFormatError(path, None, "expected a header 'predicate,1,...,n' and one row per predicate")
    line, cells = header
    if not cells or cells[0].strip() != "predicate":
        raise DataFormatError(path, f"line {line}, column 1", "expected the header to start with 'predicate'")
    columns = [parse_int(c, path, line, j) for j, c in enumerate(cells[1:], start=2)]
    if sorted(columns) != sorted(objects):
        raise DataFormatError(
            path, f"line {line}", f"expected one column per object id 1..{len(objects)}, got {columns}"
        )
    out: dict[str, dict[str, list[str]]] = {name: {"words": [], "words_negative": []} for name in objects.values()}
    seen: dict[str, int] = {}
    for line, cells in rows:
        predicate = cells[0].strip()
        if not predicate:
            raise DataFormatError(path, f"line {line}, column 1", "expected a predicate")
        if predicate in seen:
            raise DataFormatError(
                path,
                f"line {line}, column 1",
                f"expected unique predicates, {predicate!r} is also on line {seen[predicate]}",
            )
        seen[predicate] = line
        if len(cells) != len(columns) + 1:
            raise DataFormatError(
                path, f"line {line}", f"expected {len(columns) + 1} cells (predicate, one per object), got {len(cells)}"
            )
        for j, (oid, cell) in enumerate(zip(columns, cells[1:], strict=True), start=2):
            value = parse_float(cell, path, line, j)
            if value not in _LABEL_VALUES:
                raise DataFormatError(
                    path, f"line {line}, column {j}", f"expected 1.0, -1.0 or 0.0 (unknown), got {cell.strip()!r}"
                )
            kind = _LABEL_VALUES[value]
            if kind is not None:
                out[objects[oid]][kind].append(predicate)
    if not seen:
        raise DataFormatError(path, None, "expected at least one predicate row after the header, found none")
    return out, len(seen)


def _read_action_costs(path: Path) -> dict[str, list[float]]:
    require_file(path)
    out: dict[str, list[float]] = {}
    for line, cells in iter_csv_rows(path):
        if len(cells) != 3:
            raise DataFormatError(path, f"line {line}", f"expected 3 cells (behavior, cost, cost), got {len(cells)}")
        behavior = cells[0].strip()
        if behavior in out:
            raise DataFormatError(
                path, f"line {line}, column 1", f"expected one row per behaviour, {behavior!r} repeats"
            )
        out[behavior] = [parse_float(c, path, line, j) for j, c in enumerate(cells[1:], start=2)]
    if not out:
        raise DataFormatError(path, None, "expected rows 'behavior,cost,cost', found none")
    return out


def _check_key(
    path: Path, line: int, oid: int, trial: int, objects: dict[int, str], lines: dict[tuple[int, int], int]
) -> None:
    if oid not in objects:
        raise DataFormatError(path, f"line {line}, column 1", f"expected an object id 1..{len(objects)}, got {oid}")
    if not 1 <= trial <= N_TRIALS:
        raise DataFormatError(path, f"line {line}, column 2", f"expected a trial 1..{N_TRIALS}, got {trial}")
    if (oid, trial) in lines:
        raise DataFormatError(
            path,
            f"line {line}",
            f"expected one row per object and trial, ({oid}, {trial}) is also on line {lines[(oid, trial)]}",
        )
    lines[(oid, trial)] = line


def _check_complete(path: Path, lines: dict[tuple[int, int], int], objects: dict[int, str]) -> None:
    missing = [(o, t) for o in objects for t in range(1, N_TRIALS + 1) if (o, t) not in lines]
    if missing:
        shown = ", ".join(f"({o}, {t})" for o, t in missing[:5])
        raise DataFormatError(
            path, None, f"expected a row for every object id and trial, {len(missing)} missing: {shown}"
        )


def _read_features(path: Path, dimension: int, objects: dict[int, str]) -> dict[tuple[int, int], np.ndarray]:
    """Rows ``object_id, trial, features...`` as {(object id, trial): vector}."""
    require_file(path)
    out: dict[tuple[int, int], np.ndarray] = {}
    lines: dict[tuple[int, int], int] = {}
    for line, cells in iter_csv_rows(path):
        if len(cells) != dimension + 2:
            raise DataFormatError(
                path, f"line {line}", f"expected object id, trial and {dimension} values, got {len(cells)} cells"
            )
        oid = parse_int(cells[0], path, line, 1)
        trial = parse_int(cells[1], path, line, 2)
        _check_key(path, line, oid, trial, objects, lines)
        out[(oid, trial)] = parse_floats(cells[2:], path, line, first_column=2)
    _check_complete(path, lines, objects)
    return out


def _read_vgg(path: Path, ids_path: Path, dimension: int, objects: dict[int, str]) -> dict[tuple[int, int], np.ndarray]:
    """``look_vgg.txt`` (image path, features) with its rows' ids from ``look_vgg_ids.txt``."""
    require_file(ids_path)
    keys: list[tuple[int, int]] = []
    lines: dict[tuple[int, int], int] = {}
    for line, cells in iter_csv_rows(ids_path):
        if len(cells) != 2:
            raise DataFormatError(ids_path, f"line {line}", f"expected 2 cells (object id, trial), got {len(cells)}")
        oid = parse_int(cells[0], ids_path, line, 1)
        trial = parse_int(cells[1], ids_path, line, 2)
        _check_key(ids_path, line, oid, trial, objects, lines)
        keys.append((oid, trial))
    _check_complete(ids_path, lines, objects)
    require_file(path)
    out: dict[tuple[int, int], np.ndarray] = {}
    n = 0
    for n, (line, cells) in enumerate(iter_csv_rows(path), start=1):
        if n > len(keys):
            raise DataFormatError(path, f"line {line}", f"expected {len(keys)} rows, one per row of {ids_path.name}")
        if len(cells) != dimension + 1:
            raise DataFormatError(
                path, f"line {line}", f"expected an image path and {dimension} values, got {len(cells)} cells"
            )
        oid, trial = keys[n - 1]
        # The image is named after the object and trial: a cheap check that the id file fits.
        stem = re.sub(r"\.[A-Za-z]+$", "", cells[0].strip().rsplit("/", 1)[-1])
        if stem != f"{objects[oid]}_{trial}":
            raise DataFormatError(
                path,
                f"line {line}, column 1",
                f"expected the image of {objects[oid]} trial {trial} (line {n} of {ids_path.name}), "
                f"got {cells[0].strip()!r}",
            )
        out[(oid, trial)] = parse_floats(cells[1:], path, line, first_column=1)
    if n != len(keys):
        raise DataFormatError(path, None, f"expected {len(keys)} rows, one per row of {ids_path.name}, got {n}")
    return out


def load_ijcai2016(src: str | PathLike[str]) -> Dataset:
    """Load the 32-object "ijcai2016" feature set with its predicate labels.

    Parameters
    ----------
    src : str or path-like
        The ``ijcai2016-32obj`` folder, holding ``data/ijcai2016/`` (that folder itself is
        also accepted).

    Returns
    -------
    Dataset
        32 objects named as in ``object_list.csv``, in id order. The source has no
        categories, so each object's category is its own name (category recognition is
        object recognition here). Behaviours :data:`IJCAI2016_BEHAVIORS` plus ``look``;
        feature modalities, from ``sensorimotor_features/<behavior>_<file>.txt``:

        * ``audio`` (100), ``effort`` (60: 10 time bins x 6 joints) and ``position`` (60)
          for the 7 behaviours;
        * ``fingers`` (20) and ``endfingers`` (2): ``grasp_fingers.txt`` and
          ``grasp_endfingers.txt``, contexts (grasp, fingers) and (grasp, endfingers);
        * ``color`` (64), ``shape`` (308), ``vgg`` (4096): ``look_color.txt``,
          ``look_shape.txt`` and ``look_vgg.txt`` (rows identified by
          ``look_vgg_ids.txt``), contexts (look, ...).

        One interaction per (object, behaviour, trial), id ``"<object>/<behavior>/<trial>"``:
        1,120 for the 7 behaviours and 160 for look. Object properties ``words`` (the
        predicates labelled 1.0 in ``labels.csv``) and ``words_negative`` (labelled -1.0);
        a predicate in neither is unknown for that object. ``info.extra`` holds
        ``action_costs`` (behaviour -> the two numbers of ``action_costs.txt``),
        ``object_ids`` and ``effort_position_identical`` (the behaviours whose effort and
        position files are byte-identical).

    Raises
    ------
    DataFormatError
        For a missing file (or a directory or symbolic link loop in its place), a table
        without rows, a row of the wrong length, a non-numeric cell, an unknown object id
        or trial, a repeated or missing (object, trial), a label other than 1.0, -1.0 or
        0.0, or a look_vgg row whose image does not match look_vgg_ids.txt.

    Notes
    -----
    For every behaviour, ``<b>_effort.txt`` and ``<b>_position.txt`` are byte-identical in
    the source: only one haptic or proprioceptive signal is really present, and which
    one is unknown. Both are kept, as the source has them.
    """
    root = _root(Path(src))
    objects = _read_objects(root / "object_list.csv")
    labels_path = require_file(root / "labels.csv")
    labels, n_predicates = _read_labels(labels_path, objects)
    action_costs = _read_action_costs(root / "action_costs.txt")

    table: dict[tuple[int, str, int], dict[str, np.ndarray]] = {}
    for behavior, m in _FILES:
        rel = FEATURES_TEMPLATE.format(behavior=behavior, suffix=m.suffix)
        if m is _VGG:
            rows = _read_vgg(root / rel, root / VGG_IDS_FILE, m.dimension, objects)
        else:
            rows = _read_features(root / rel, m.dimension, objects)
        for (oid, trial), vector in rows.items():
            table.setdefault((oid, behavior, trial), {})[m.key] = vector
    identical = [
        b
        for b in IJCAI2016_BEHAVIORS
        if (root / FEATURES_TEMPLATE.format(behavior=b, suffix="effort")).read_bytes()
        == (root / FEATURES_TEMPLATE.format(behavior=b, suffix="position")).read_bytes()
    ]

    order = {b: i for i, b in enumerate(_BEHAVIOR_ORDER)}
    interactions = [
        Interaction(
            id=f"{objects[oid]}/{behavior}/{trial}",
            object=objects[oid],
            behavior=behavior,
            trial=trial,
            features=feats,
        )
        for (oid, behavior, trial), feats in sorted(table.items(), key=lambda kv: (order[kv[0][1]], kv[0][0], kv[0][2]))
    ]
    object_infos = [
        ObjectInfo(
            name,
            name,
            {"words": tuple(labels[name]["words"]), "words_negative": tuple(labels[name]["words_negative"])},
        )
        for name in objects.values()
    ]
    modalities = {m.key: ModalitySpec(m.key, dimension=m.dimension, description=m.description) for m in _MODALITY_ORDER}
    properties = {
        "words": PropertySpec(
            "words", "words", None, "predicates labelled 1.0 (applies) for the object in labels.csv"
        ),
        "words_negative": PropertySpec(
            "words_negative",
            "words",
            None,
            "predicates labelled -1.0 (does not apply) in labels.csv; a predicate in neither "
            "words nor words_negative is unknown (0.0) for the object",
        ),
    }
    caveat = (
        f"effort and position are byte-identical for {len(identical)} of "
        f"{len(IJCAI2016_BEHAVIORS)} behaviours ({', '.join(identical) or 'none'}): only one "
        "haptic or proprioceptive signal is really present, and which one is unknown"
    )
    extra: dict[str, Any] = {
        "action_costs": action_costs,
        "action_costs_columns": "behavior, cost, cost as in action_costs.txt (presumably seconds)",
        "object_ids": {name: oid for oid, name in objects.items()},
        "effort_position_identical": identical,
        "caveats": [caveat, "objects have no categories in the source: category = object name"],
        "n_predicates": n_predicates,
    }
    info = DatasetInfo(
        name="ijcai2016",
        description=(
            "32 household objects explored by a Kinova MICO arm with 7 behaviours (drop, grasp, "
            "hold, lift, lower, press, push) and look, 5 trials each (the I Spy objects): audio, "
            "joint effort/position, finger and visual feature vectors, with labels for "
            f"{n_predicates} predicates. Caveat: {caveat}."
        ),
        provenance=(
            "github.com/shiqizhang6/perception_pomdp, commit 1caf4093fef1b3834f5417bfca91af8585dc2d91, "
            "data/ijcai2016/ (added by Jivko Sinapov in 2017)"
        ),
        license="No license stated by the source repository: research use only; cite the paper.",
        citation=(
            "Thomason, Sinapov, Svetlik, Stone, Mooney. Learning Multi-Modal Grounded Linguistic "
            "Semantics by Playing I Spy. IJCAI 2016."
        ),
        extra=extra,
    )
    return Dataset.from_interactions(
        interactions, object_infos, info=info, modalities=modalities, properties=properties
    )
