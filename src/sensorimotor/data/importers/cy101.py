"""CY101 (Sinapov et al. 2014): 100 objects, 20 categories, 9 behaviours, 5 trials.

Two published versions of its feature vectors are read here:

* :func:`load_cy101_bins` reads Tatiya's pickled ``.bin`` files (audio, haptic, SURF and
  vibro features, complete 5 trials everywhere);
* :func:`load_cy101_txt` reads Sinapov's original text files (more modalities, plus
  ``look``, the objects' weight and height and word labels), handling the documented
  irregularities of those files.

Both number objects as Tatiya's ``constant.py`` does (:data:`CY101_OBJECTS`), so the two
datasets list objects and categories in the same order.
"""

from __future__ import annotations

import re
from collections.abc import Iterator, Mapping
from dataclasses import dataclass
from itertools import combinations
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
    read_text,
    require_file,
)
from sensorimotor.data.records import (
    DatasetInfo,
    Interaction,
    ModalitySpec,
    ObjectInfo,
    PropertySpec,
    Quantity,
)
from sensorimotor.data.safe_pickle import load_pickles
from sensorimotor.errors import DataFormatError

__all__ = [
    "CY101_BEHAVIORS",
    "CY101_CATEGORIES",
    "CY101_OBJECTS",
    "load_cy101_bins",
    "load_cy101_txt",
]

#: Categories in Tatiya's numbering (category id = index + 1). Not alphabetical:
#: eggcoloringcup (9) comes before egg (10).
CY101_CATEGORIES: tuple[str, ...] = (
    "ball", "basket", "bigstuffedanimal", "bottle", "can", "cannedfood", "cone", "cup",
    "eggcoloringcup", "egg", "medicine", "metal", "noodle", "pasta", "pvc",
    "smallstuffedanimal", "timber", "tin", "tupperware", "weight",
)  # fmt: skip

#: Objects in Tatiya's numbering (object id = index + 1); object ``i`` is in category
#: ``i // 5``. Not a plain sort: cannedfood_tomatoes (29) precedes cannedfood_tomato_paste.
CY101_OBJECTS: tuple[str, ...] = (
    "ball_base", "ball_basket", "ball_blue", "ball_transparent", "ball_yellow_purple",
    "basket_cylinder", "basket_funnel", "basket_green", "basket_handle", "basket_semicircle",
    "bigstuffedanimal_bear", "bigstuffedanimal_bunny", "bigstuffedanimal_frog",
    "bigstuffedanimal_pink_dog", "bigstuffedanimal_tan_dog",
    "bottle_fuse", "bottle_google", "bottle_green", "bottle_red", "bottle_sobe",
    "can_arizona", "can_coke", "can_red_bull_large", "can_red_bull_small", "can_starbucks",
    "cannedfood_chili", "cannedfood_cowboy_cookout", "cannedfood_soup", "cannedfood_tomatoes",
    "cannedfood_tomato_paste",
    "cone_1", "cone_2", "cone_3", "cone_4", "cone_5",
    "cup_blue", "cup_isu", "cup_metal", "cup_paper_green", "cup_yellow",
    "eggcoloringcup_blue", "eggcoloringcup_green", "eggcoloringcup_orange", "eggcoloringcup_pink",
    "eggcoloringcup_yellow",
    "egg_cardboard", "egg_plastic_wrap", "egg_rough_styrofoam", "egg_smooth_styrofoam", "egg_wood",
    "medicine_ampicillin", "medicine_aspirin", "medicine_bilberry_extract", "medicine_calcium",
    "medicine_flaxseed_oil",
    "metal_flower_cylinder", "metal_food_can", "metal_mix_covered_cup", "metal_tea_jar",
    "metal_thermos",
    "noodle_1", "noodle_2", "noodle_3", "noodle_4", "noodle_5",
    "pasta_cremette", "pasta_macaroni", "pasta_penne", "pasta_pipette", "pasta_rotini",
    "pvc_1", "pvc_2", "pvc_3", "pvc_4", "pvc_5",
    "smallstuffedanimal_bunny", "smallstuffedanimal_chick", "smallstuffedanimal_headband_bear",
    "smallstuffedanimal_moose", "smallstuffedanimal_otter",
    "timber_pentagon", "timber_rectangle", "timber_semicircle", "timber_square",
    "timber_squiggle",
    "tin_pokemon", "tin_poker", "tin_snack_depot", "tin_snowman", "tin_tea",
    "tupperware_coffee_beans", "tupperware_ground_coffee", "tupperware_marbles",
    "tupperware_pasta", "tupperware_rice",
    "weight_1", "weight_2", "weight_3", "weight_4", "weight_5",
)  # fmt: skip

#: The interactive behaviours, named as in the files (the papers call crush "press",
#: lift_slow "lift" and low_drop "drop").
CY101_BEHAVIORS: tuple[str, ...] = (
    "crush", "grasp", "hold", "lift_slow", "low_drop", "poke", "push", "shake", "tap",
)  # fmt: skip

N_TRIALS = 5
_OBJECT_ORDER = {name: i for i, name in enumerate(CY101_OBJECTS)}

_CITATION = (
    "Sinapov, Schenck, Staley, Sukhoy, Stoytchev. Grounding semantic categories in behavioral "
    "interactions: Experiments with 100 objects. Robotics and Autonomous Systems 62(5), 2014."
)
_LICENSE = (
    "No license stated by the source repository: research use only; cite the papers and ask "
    "the authors before redistributing copies."
)
_DATASET_PAGE = "https://www.eecs.tufts.edu/~gtatiya/pages/2014/CY101Dataset.html"

# Descriptions shared by both versions; the text files have a few more modalities.
_DESCRIPTIONS = {
    "audio": "audio spectrogram features: 10 temporal bins x 10 frequency bins, "
    "row-major (x.reshape(10, 10)[time, frequency])",
    "haptic": "arm joint torques: 10 temporal bins x 7 joints, row-major "
    "(x.reshape(10, 7)[time, joint])",
    "surf": "visual SURF features of the camera images (128 values)",
    "vibro": "vibrotactile features: 5 temporal bins x 20 bins, row-major (x.reshape(5, 20))",
    "flow": "visual optical-flow features (10 values)",
    "fingers": "finger readings recorded by the grasp behaviour (6 values; "
    "the source does not document them further)",
    "color": "colour histogram of the object's image from the look behaviour (512 bins)",
}


# -- Tatiya's .bin files ------------------------------------------------------------------
@dataclass(frozen=True)
class _BinModality:
    key: str  # modality key in the dataset
    folder: str  # folder under Datasets/
    suffix: str  # file name is <behavior>_<suffix>.bin
    dimension: int


_BIN_MODALITIES: tuple[_BinModality, ...] = (
    _BinModality("audio", "audio_10x10_datasets", "audio", 100),
    _BinModality("haptic", "proprioception_10x10_datasets", "proprioception_10bin_features", 70),
    _BinModality("surf", "surf_128_datasets", "surf", 128),
    _BinModality("vibro", "vibro_5x20_datasets", "vibro", 100),
)

#: Where each .bin file lies under the source folder.
BIN_PATH_TEMPLATE = "Datasets/{folder}/{behavior}_{suffix}.bin"

_N_ROWS = len(CY101_OBJECTS) * N_TRIALS


def _label_array(value: object, path: Path, which: str, what: str) -> np.ndarray:
    if not isinstance(value, np.ndarray) or not np.issubdtype(value.dtype, np.integer):
        kind = value.dtype if isinstance(value, np.ndarray) else type(value).__name__
        raise DataFormatError(path, which, f"expected an integer array of {what}, got {kind}")
    if value.shape != (_N_ROWS,):
        raise DataFormatError(path, which, f"expected {what} of shape ({_N_ROWS},), got {value.shape}")
    return value.astype(np.int64)


def _bin_row_keys(categories: np.ndarray, objects: np.ndarray, path: Path) -> list[tuple[int, int]]:
    """(object index, trial) of each row, checking the labels.

    The rows are not in id order (they follow the ASCII sort of the names, so
    cannedfood_tomato_paste, 30, comes before cannedfood_tomatoes, 29, and egg before
    eggcoloringcup); the object labels say which object each row is, and a row's trial
    is its rank among that object's rows.
    """
    bad = np.flatnonzero((objects < 1) | (objects > len(CY101_OBJECTS)))
    if bad.size:
        i = int(bad[0])
        raise DataFormatError(path, f"pickle 3, row {i}", f"expected an object label 1..100, got {objects[i]}")
    counts = np.bincount(objects, minlength=len(CY101_OBJECTS) + 1)[1:]
    wrong = np.flatnonzero(counts != N_TRIALS)
    if wrong.size:
        k = int(wrong[0])
        raise DataFormatError(
            path, "pickle 3", f"expected {N_TRIALS} rows of each object label, label {k + 1} has {counts[k]}"
        )
    expected_categories = (objects - 1) // N_TRIALS + 1
    bad = np.flatnonzero(categories != expected_categories)
    if bad.size:
        i = int(bad[0])
        raise DataFormatError(
            path,
            f"pickle 2, row {i}",
            f"expected category label {expected_categories[i]} for object label {objects[i]} "
            f"(category = (object - 1) // 5 + 1), got {categories[i]}",
        )
    seen = np.zeros(len(CY101_OBJECTS), dtype=np.int64)
    keys: list[tuple[int, int]] = []
    for label in objects:
        seen[label - 1] += 1
        keys.append((int(label) - 1, int(seen[label - 1])))
    return keys


def _read_bin(path: Path, dimension: int) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(features (500, dimension), category labels (500,), object labels (500,)) of a .bin file."""
    require_file(path, "expected this file to exist (one of the 36 CY101 .bin files)")
    data, categories, objects = load_pickles(path, count=3)
    if not isinstance(data, np.ndarray) or not np.issubdtype(data.dtype, np.floating):
        kind = data.dtype if isinstance(data, np.ndarray) else type(data).__name__
        raise DataFormatError(path, "pickle 1", f"expected a float array of features, got {kind}")
    if data.shape != (_N_ROWS, dimension):
        raise DataFormatError(
            path, "pickle 1", f"expected features of shape ({_N_ROWS}, {dimension}), got {data.shape}"
        )
    bad = np.argwhere(~np.isfinite(data))
    if bad.size:
        i, j = (int(x) for x in bad[0])
        raise DataFormatError(path, f"pickle 1, row {i}, column {j}", f"expected a finite number, got {data[i, j]}")
    cats = _label_array(categories, path, "pickle 2", "category labels 1..20")
    objs = _label_array(objects, path, "pickle 3", "object labels 1..100")
    return np.asarray(data, dtype=np.float64), cats, objs


def _bins_root(src: Path) -> Path:
    if (src / "Datasets").is_dir():
        return src
    if (src / _BIN_MODALITIES[0].folder).is_dir():  # src is the Datasets folder itself
        return src.parent
    raise DataFormatError(
        src, None, "expected the cy101-tatiya-bins folder, holding Datasets/<modality folder>/*.bin"
    )


def _repeated_trials(matrix: np.ndarray) -> Iterator[tuple[int, int, int]]:
    """(object index, trial a, trial b) of identical trials (1-based), rows in id order."""
    per_object = matrix.reshape(len(CY101_OBJECTS), N_TRIALS, -1)
    for a, b in combinations(range(N_TRIALS), 2):
        for obj in np.flatnonzero(np.all(per_object[:, a] == per_object[:, b], axis=1)):
            yield int(obj), a + 1, b + 1


def _cy101_objects() -> list[ObjectInfo]:
    return [ObjectInfo(name, CY101_CATEGORIES[i // N_TRIALS]) for i, name in enumerate(CY101_OBJECTS)]


def load_cy101_bins(src: str | PathLike[str]) -> Dataset:
    """Load CY101 from Tatiya's pickled ``.bin`` feature files.

    The pickles are read with a restricted unpickler
    (:func:`sensorimotor.data.safe_pickle.load_pickles`) that refuses anything but numpy
    arrays, so a tampered file cannot run code.

    Parameters
    ----------
    src : str or path-like
        The ``cy101-tatiya-bins`` folder, holding ``Datasets/`` (the ``Datasets`` folder
        itself is also accepted).

    Returns
    -------
    Dataset
        100 objects (in Tatiya's id order, :data:`CY101_OBJECTS`) in 20 categories
        (:data:`CY101_CATEGORIES`, in that order), the 9 behaviours of
        :data:`CY101_BEHAVIORS` and 4 feature modalities:

        * ``audio``, shape (100,): 10 time x 10 frequency bins;
        * ``haptic``, shape (70,): 10 time bins x 7 joint torques (the files call it
          proprioception);
        * ``surf``, shape (128,): visual SURF features;
        * ``vibro``, shape (100,): 5 time x 20 bins.

        One interaction per (object, behaviour, trial), trials 1..5, id
        ``"<object>/<behavior>/<trial>"``, with all 4 vectors: 4,500 in all, in
        (behaviour, object id, trial) order, so a context's ``X.reshape(20, 5, 5, -1)`` is
        [category, object in category, trial, feature]. ``metadata["row"]`` is the
        interaction's row in the ``.bin`` files. ``info.extra["repeated_trials"]`` lists
        the trials whose vector repeats another trial's (see Notes).

    Raises
    ------
    DataFormatError
        When a file is missing or is not three pickles: a (500, F) float array of the
        expected F, then (500,) integer category labels and (500,) object labels 1..100
        with 5 rows per object and category ``(object - 1) // 5 + 1``, the same in all 36
        files; or when a pickle names anything but numpy data.

    Notes
    -----
    The files' rows are not in id order, as the source's notes claim, but in the ASCII
    order of the object names (cannedfood_tomato_paste before cannedfood_tomatoes, the
    five egg objects before the five eggcoloringcup ones); the object labels are right
    (they agree with the named text files), so rows are placed by their labels and a
    row's trial is its rank among its object's rows.

    basket_cylinder's trial 5 is a copy of its trial 4 in every file but the push ones
    (Sinapov's text features have only 4 trials for this object), and in crush and grasp
    vibro ball_base's trial 2 repeats trial 1. The repeats are kept, as the source has
    them, and listed in ``info.extra``.
    """
    root = _bins_root(Path(src))
    keys: list[tuple[int, int]] | None = None
    reference: tuple[str, np.ndarray, np.ndarray] | None = None
    # (behavior, modality) -> (500, F) with rows in id order: object-major, trial-minor.
    matrices: dict[tuple[str, str], np.ndarray] = {}
    repeated: list[dict[str, Any]] = []
    for behavior in CY101_BEHAVIORS:
        for m in _BIN_MODALITIES:
            rel = BIN_PATH_TEMPLATE.format(folder=m.folder, behavior=behavior, suffix=m.suffix)
            path = root / rel
            data, cats, objs = _read_bin(path, m.dimension)
            if reference is None:
                keys = _bin_row_keys(cats, objs, path)
                reference = (rel, cats, objs)
            else:
                # Rows must line up across files, or trials would be mixed up.
                for which, got, want in (("pickle 2", cats, reference[1]), ("pickle 3", objs, reference[2])):
                    differ = np.flatnonzero(got != want)
                    if differ.size:
                        i = int(differ[0])
                        raise DataFormatError(
                            path,
                            f"{which}, row {i}",
                            f"expected the same labels as {reference[0]} ({want[i]}), got {got[i]}",
                        )
            assert keys is not None
            ordered = np.empty_like(data)
            for row, (obj, trial) in enumerate(keys):
                ordered[obj * N_TRIALS + trial - 1] = data[row]
            matrices[(behavior, m.key)] = ordered
            repeated.extend(
                {"file": rel, "behavior": behavior, "modality": m.key, "object": CY101_OBJECTS[o],
                 "trials": [a, b]}
                for o, a, b in _repeated_trials(ordered)
            )  # fmt: skip
    assert keys is not None
    row_of = {key: row for row, key in enumerate(keys)}
    interactions = [
        Interaction(
            id=f"{CY101_OBJECTS[obj]}/{behavior}/{trial}",
            object=CY101_OBJECTS[obj],
            behavior=behavior,
            trial=trial,
            features={m.key: matrices[(behavior, m.key)][obj * N_TRIALS + trial - 1] for m in _BIN_MODALITIES},
            metadata={"row": row_of[(obj, trial)]},
        )
        for behavior in CY101_BEHAVIORS
        for obj in range(len(CY101_OBJECTS))
        for trial in range(1, N_TRIALS + 1)
    ]
    info = DatasetInfo(
        name="cy101-bins",
        description=(
            "CY101: an upper-torso humanoid explored 100 household objects (20 categories x 5) "
            "with 9 behaviours, 5 trials each; audio, haptic (joint torque), SURF and "
            "vibrotactile feature vectors as published by Tatiya. Caveat: basket_cylinder's "
            "trial 5 copies its trial 4 in every file but push, and ball_base's trial 2 copies "
            "trial 1 in crush and grasp vibro (info.extra['repeated_trials'])."
        ),
        provenance=(
            "github.com/gtatiya/Cross-Perception-Behavior-Knowledge-Transfer, commit "
            "b454b47d5f6a709f390f56592eae1c9855d21fce, Datasets/ (36 .bin files). "
            f"Dataset page: {_DATASET_PAGE}"
        ),
        license=_LICENSE,
        citation=(
            _CITATION + " Tatiya, Hosseini, Hughes, Sinapov. Sensorimotor Cross-Behavior Knowledge "
            "Transfer for Grounded Category Recognition. ICDL-EpiRob 2019."
        ),
        extra={
            "repeated_trials": repeated,
            "object_ids": {name: i + 1 for i, name in enumerate(CY101_OBJECTS)},
            "category_ids": {name: i + 1 for i, name in enumerate(CY101_CATEGORIES)},
            "behavior_paper_names": {"crush": "press", "lift_slow": "lift", "low_drop": "drop"},
            "row_order": (
                "rows of the .bin files follow the ASCII order of the object names, not the ids; "
                "interactions are placed by the files' object labels (metadata['row'] is the row)"
            ),
        },
    )
    modalities = {
        m.key: ModalitySpec(m.key, dimension=m.dimension, description=_DESCRIPTIONS[m.key])
        for m in _BIN_MODALITIES
    }
    return Dataset.from_interactions(interactions, _cy101_objects(), info=info, modalities=modalities)


# -- Sinapov's text files ---------------------------------------------------------------
@dataclass(frozen=True)
class _TxtModality:
    key: str  # modality key in the dataset
    file_suffix: str  # file name is <behavior>_<file_suffix>.txt
    dimension: int


_TXT_AUDIO = _TxtModality("audio", "audio", 100)
_TXT_HAPTIC = _TxtModality("haptic", "haptics", 70)
_TXT_SURF = _TxtModality("surf", "surf", 128)
_TXT_VIBRO = _TxtModality("vibro", "vibro", 100)
_TXT_FLOW = _TxtModality("flow", "flow", 10)
_TXT_FINGERS = _TxtModality("fingers", "fingers", 6)
_TXT_COLOR = _TxtModality("color", "color", 512)

#: Every (behaviour, modality) file the text version has.
_TXT_FILES: tuple[tuple[str, _TxtModality], ...] = (
    *(
        (b, m)
        for b in CY101_BEHAVIORS
        for m in (_TXT_AUDIO, _TXT_HAPTIC, _TXT_SURF, _TXT_VIBRO, _TXT_FLOW)
    ),
    ("grasp", _TXT_FINGERS),
    ("look", _TXT_COLOR),
    ("look", _TXT_SURF),
)
_TXT_MODALITY_ORDER = ("audio", "haptic", "surf", "vibro", "flow", "fingers", "color")
_TXT_BEHAVIORS = (*CY101_BEHAVIORS, "look")

#: Where the text version's files lie under the source folder.
TXT_DIR = "data/cy101"
TXT_FEATURES_TEMPLATE = "sensorimotor_features/{behavior}_{suffix}.txt"

NO_OBJECT = "no_object"
_OBJECT_NAME_RE = re.compile(r"^[A-Za-z0-9][A-Za-z0-9_.\-]*$")
_ID_RE = re.compile(r"^(.+)_t([1-5])$")
# cone_1, noodle_1, pvc_1 and weight_1 are written cone_t1_<trial> in some files.
_FIRST_OF_SERIES_RE = re.compile(r"^(.+)_t1_([1-5])$")
# Stray recordings of can_red_bull_small with another numbering (documented extras).
_STRAY_CAN_RE = re.compile(r"^can_red_bull_small_\d+(?:_\d+)?$")
# In hold_haptics the numbered series (cone, noodle, pvc, weight) lose their number:
# cone_t1..cone_t5 four times over. Which object each block is cannot be told.
_BARE_SERIES_FILES = frozenset({"hold_haptics.txt"})
# The one short row (63 values instead of 70).
_SHORT_ROWS = frozenset({("hold_haptics.txt", "smallstuffedanimal_otter_t3")})
# The one all-NaN row.
_NAN_ROWS = frozenset({("hold_vibro.txt", "smallstuffedanimal_otter_t3")})
# look_color holds one value of about -2**31 (-2147483519 in the file; -2147483520 as
# float32), an int32 overflow written in place of a count. Counts are never negative.
_SENTINEL_FILES = frozenset({"look_color.txt"})
_SENTINEL_MAX = -(2.0**31) + 256


def _txt_root(src: Path) -> Path:
    # A directory or a link loop named objects.txt is an error about that path, not "no source".
    if exists_at_all(src / TXT_DIR / "objects.txt"):
        require_file(src / TXT_DIR / "objects.txt")
        return src / TXT_DIR
    if exists_at_all(src / "objects.txt") and (src / "sensorimotor_features").is_dir():
        require_file(src / "objects.txt")
        return src  # src is data/cy101 itself
    raise DataFormatError(
        src,
        None,
        "expected the cy101-sinapov-txt folder, holding data/cy101/objects.txt and "
        "data/cy101/sensorimotor_features/",
    )


def _read_object_names(path: Path) -> list[str]:
    names: list[str] = []
    seen: dict[str, int] = {}
    for i, line in enumerate(read_text(path).splitlines(), start=1):
        name = line.strip()
        if not name:
            continue
        if not _OBJECT_NAME_RE.match(name):
            # Junk would otherwise become an object, and the error would blame another file.
            raise DataFormatError(
                path,
                f"line {i}",
                f"expected an object name of letters, digits, '_', '.' or '-', got {name[:40]!r}",
            )
        if name in seen:
            raise DataFormatError(
                path, f"line {i}", f"expected unique object names, {name!r} is also on line {seen[name]}"
            )
        seen[name] = i
        if name != NO_OBJECT:
            names.append(name)
    if not names:
        raise DataFormatError(path, None, "expected at least one object name")
    # Tatiya's numbering first, so both CY101 versions list objects alike.
    return sorted(names, key=lambda n: (_OBJECT_ORDER.get(n, len(_OBJECT_ORDER)), seen[n]))


def _check_header(path: Path, line: int, cells: list[str], expected: list[str]) -> None:
    found = [c.strip() for c in cells if c.strip()]
    if found != expected:
        raise DataFormatError(path, f"line {line}", f"expected the header {expected}, got {found}")


def _object_row_name(path: Path, line: int, name: str, objects: set[str], seen: dict[str, int]) -> bool:
    """Whether a row of a per-object table is for a real object (False for no_object)."""
    if name == NO_OBJECT:
        return False
    if name not in objects:
        raise DataFormatError(path, f"line {line}, column 1", f"expected an object of objects.txt, got {name!r}")
    if name in seen:
        raise DataFormatError(
            path, f"line {line}, column 1", f"expected one row per object, {name!r} is also on line {seen[name]}"
        )
    seen[name] = line
    return True


def _check_all_objects(path: Path, seen: Mapping[str, int], objects: list[str]) -> None:
    missing = [o for o in objects if o not in seen]
    if missing:
        raise DataFormatError(
            path,
            None,
            f"expected a row for every object, {len(missing)} missing: {', '.join(missing[:5])} "
            "(objects of objects.txt)",
        )


def _read_weight_height(path: Path, objects: list[str]) -> dict[str, tuple[float, float]]:
    rows = iter_csv_rows(path, delimiter="\t")
    header = next(rows, None)
    if header is None:
        raise DataFormatError(path, None, "expected a header 'object, weight, height' and one row per object")
    # The header has an extra tab (object<TAB><TAB>weight<TAB>height).
    _check_header(path, header[0], header[1], ["object", "weight", "height"])
    known = set(objects)
    seen: dict[str, int] = {}
    out: dict[str, tuple[float, float]] = {}
    for line, cells in rows:
        values = [c.strip() for c in cells]
        if len(values) != 3 or not all(values):
            raise DataFormatError(
                path, f"line {line}", f"expected 3 tab-separated cells (object, weight, height), got {len(values)}"
            )
        if not _object_row_name(path, line, values[0], known, seen):
            continue
        weight = parse_float(values[1], path, line, "weight")
        height = parse_float(values[2], path, line, "height")
        for col, value in (("weight", weight), ("height", height)):
            if value <= 0:
                raise DataFormatError(path, f"line {line}, column {col!r}", f"expected a positive {col}, got {value}")
        out[values[0]] = (weight, height)
    _check_all_objects(path, seen, objects)
    return out


def _read_words(path: Path, objects: list[str]) -> dict[str, tuple[str, ...]]:
    rows = iter_csv_rows(path)
    header = next(rows, None)
    if header is None:
        raise DataFormatError(path, None, "expected a header 'object,words' and one row per object")
    _check_header(path, header[0], header[1], ["object", "words"])
    known = set(objects)
    seen: dict[str, int] = {}
    out: dict[str, tuple[str, ...]] = {}
    for line, cells in rows:
        if len(cells) != 2:
            raise DataFormatError(
                path, f"line {line}", f"expected 2 cells (object, quoted list of words), got {len(cells)}"
            )
        name = cells[0].strip()
        if not _object_row_name(path, line, name, known, seen):
            continue
        # Lists have the odd trailing comma and repeated word: drop empties, keep first.
        words = (w.strip() for w in cells[1].split(","))
        out[name] = tuple(dict.fromkeys(w for w in words if w))
    _check_all_objects(path, seen, objects)
    return out


@dataclass
class _TxtLog:
    """What the text loader set aside, for ``info.extra``."""

    dropped_rows: list[dict[str, Any]]
    missing_values: list[dict[str, Any]]

    def drop(self, file: str, line: int, row_id: str, reason: str) -> None:
        self.dropped_rows.append({"file": file, "line": line, "id": row_id, "reason": reason})


def _parse_row_id(
    row_id: str, path: Path, line: int, objects: set[str], series: set[str]
) -> tuple[str, int] | str:
    """(object, trial) of a feature row, or the reason a documented odd row is dropped."""
    if row_id.startswith(NO_OBJECT):
        return "no_object recording (no object in the robot's hand)"
    if _STRAY_CAN_RE.match(row_id):
        return "stray can_red_bull_small_<k>_<k> row, outside the <object>_t<trial> naming"
    m = _FIRST_OF_SERIES_RE.match(row_id)
    if m and f"{m.group(1)}_1" in objects:
        return f"{m.group(1)}_1", int(m.group(2))
    m = _ID_RE.match(row_id)
    if not m:
        raise DataFormatError(
            path, f"line {line}, column 1", f"expected an id '<object>_t<trial>' with trial 1-5, got {row_id!r}"
        )
    name = m.group(1)
    if name in objects:
        return name, int(m.group(2))
    if name in series and path.name in _BARE_SERIES_FILES:
        return f"ambiguous id: names the series {name!r} but not which of its objects"
    raise DataFormatError(
        path, f"line {line}, column 1", f"expected an object of objects.txt in the id, got {name!r} (id {row_id!r})"
    )


def _read_txt_features(
    path: Path, rel: str, dimension: int, objects: set[str], series: set[str], log: _TxtLog
) -> dict[tuple[str, int], np.ndarray]:
    """One text feature file as {(object, trial): vector}, odd rows dropped and logged."""
    require_file(path, "expected this file to exist (one of the 48 CY101 feature files)")
    out: dict[tuple[str, int], np.ndarray] = {}
    lines: dict[tuple[str, int], int] = {}
    n_dropped = len(log.dropped_rows)
    for line, cells in iter_csv_rows(path):
        row_id = cells[0].strip()
        key = _parse_row_id(row_id, path, line, objects, series)
        if isinstance(key, str):
            log.drop(rel, line, row_id, key)
            continue
        values = cells[1:]
        if len(values) != dimension:
            if (path.name, row_id) in _SHORT_ROWS:
                log.drop(rel, line, row_id, f"short row: {len(values)} values instead of {dimension}")
                continue
            raise DataFormatError(path, f"line {line}", f"expected {dimension} values after the id, got {len(values)}")
        vector = parse_floats(values, path, line, first_column=1, allow_nan=True)
        finite = np.isfinite(vector)
        if not finite.all():
            if (path.name, row_id) in _NAN_ROWS and not finite.any():
                log.drop(rel, line, row_id, "every value is NaN")
                continue
            parse_floats(values, path, line, first_column=1)  # raises, naming the column
        if path.name in _SENTINEL_FILES:
            for j in np.flatnonzero(vector <= _SENTINEL_MAX):
                log.missing_values.append(
                    {"file": rel, "line": line, "id": row_id, "column": int(j) + 2,
                     "value": values[j].strip(),
                     "reason": "int32 overflow sentinel (about -2**31) in place of a count; read as NaN"}
                )  # fmt: skip
                vector[j] = np.nan
        if key in out:
            if np.array_equal(out[key], vector, equal_nan=True):
                log.drop(rel, line, row_id, f"repeats line {lines[key]} with equal values")
                continue
            raise DataFormatError(
                path,
                f"line {line}",
                f"expected one row per object and trial, {row_id!r} repeats line {lines[key]} "
                "with different values",
            )
        out[key] = vector
        lines[key] = line
    if not out:
        # An empty file would otherwise make a context's vectors vanish without a word.
        dropped = len(log.dropped_rows) - n_dropped
        raise DataFormatError(
            path,
            None,
            "expected rows '<object>_t<trial>,<values...>', found none"
            + (f" but {dropped} rows set aside as documented oddities" if dropped else ""),
        )
    return out


def load_cy101_txt(src: str | PathLike[str]) -> Dataset:
    """Load CY101 from Sinapov's original text feature files, with weights, heights and words.

    Parameters
    ----------
    src : str or path-like
        The ``cy101-sinapov-txt`` folder, holding ``data/cy101/`` (that folder itself is
        also accepted).

    Returns
    -------
    Dataset
        The objects of ``objects.txt`` but ``no_object`` (100), in Tatiya's id order
        (:data:`CY101_OBJECTS`), category = the name before its first ``_``; the 9
        behaviours of :data:`CY101_BEHAVIORS` plus ``look``. Feature modalities, from
        ``sensorimotor_features/<behavior>_<file>.txt``:

        * ``audio`` (100), ``surf`` (128), ``vibro`` (100), ``flow`` (10) from the files
          of the same name, for the 9 behaviours;
        * ``haptic`` (70): 10 time bins x 7 joint torques, from ``<behavior>_haptics.txt``;
        * ``fingers`` (6): ``grasp_fingers.txt``, context (grasp, fingers);
        * ``color`` (512): ``look_color.txt``, context (look, color);
        * ``surf`` (128) also for look: ``look_surf.txt``, context (look, surf).

        One interaction per (object, behaviour, trial) that any file has, id
        ``"<object>/<behavior>/<trial>"``, holding the vectors that exist for it.
        Object properties: ``weight`` (oz), ``height`` (in) and ``words`` (the labels
        of ``cy101_labels.csv``, empty entries and repeats dropped).

    Raises
    ------
    DataFormatError
        For a missing file, a row id that neither parses as ``<object>_t<trial>`` nor is a
        documented oddity, an unknown object, a row of the wrong length, a non-numeric
        cell, a NaN outside the documented row, a repeated (object, trial) with
        different values, or an object without weight, height or words.

    Notes
    -----
    The documented irregularities of the files are handled, and every row set aside is
    listed in ``info.extra["dropped_rows"]`` as ``{"file", "line", "id", "reason"}``:

    * ``cone_t1_<k>`` (also noodle, pvc, weight) is object ``cone_1``, trial ``k``;
    * ``no_object*`` rows (recordings without an object) and ``can_red_bull_small_<k>``
      / ``can_red_bull_small_<k>_<k>`` rows are dropped;
    * in ``hold_haptics.txt``, ids such as ``cone_t3`` that name a numbered series but
      not which object are dropped, as is the 63-value row ``smallstuffedanimal_otter_t3``;
    * the all-NaN ``hold_vibro.txt`` row ``smallstuffedanimal_otter_t3`` is dropped;
    * the int32-overflow sentinel in ``look_color.txt`` (-2147483519, about -2**31) is
      read as NaN (the ``color`` modality allows NaN) and listed in
      ``info.extra["missing_values"]``.

    Weight and height units are not stated by the source; ounces and inches are
    inferred from the values (weight_1..5 are 5.4..25.7, cone heights 5..15). The
    haptic vectors of hold differ from Tatiya's hold_proprioception, and the vibro
    features differ from Tatiya's everywhere; audio and SURF match value for value.
    """
    root = _txt_root(Path(src))
    objects = _read_object_names(root / "objects.txt")
    known = set(objects)
    series = {name[: -len("_1")] for name in objects if name.endswith("_1")}
    weight_height = _read_weight_height(root / "objects_weight_height.txt", objects)
    words = _read_words(root / "cy101_labels.csv", objects)

    log = _TxtLog([], [])
    table: dict[tuple[str, str, int], dict[str, np.ndarray]] = {}
    for behavior, m in _TXT_FILES:
        rel = TXT_FEATURES_TEMPLATE.format(behavior=behavior, suffix=m.file_suffix)
        rows = _read_txt_features(root / rel, rel, m.dimension, known, series, log)
        for (obj, trial), vector in rows.items():
            table.setdefault((obj, behavior, trial), {})[m.key] = vector

    behavior_index = {b: i for i, b in enumerate(_TXT_BEHAVIORS)}
    object_index = {o: i for i, o in enumerate(objects)}
    interactions = [
        Interaction(id=f"{obj}/{behavior}/{trial}", object=obj, behavior=behavior, trial=trial, features=feats)
        for (obj, behavior, trial), feats in sorted(
            table.items(), key=lambda kv: (behavior_index[kv[0][1]], object_index[kv[0][0]], kv[0][2])
        )
    ]
    object_infos = [
        ObjectInfo(
            name,
            name.split("_", 1)[0],
            {
                "weight": Quantity(weight_height[name][0], "oz"),
                "height": Quantity(weight_height[name][1], "in"),
                "words": words[name],
            },
        )
        for name in objects
    ]
    dims = {m.key: m.dimension for _, m in _TXT_FILES}
    modalities = {
        key: ModalitySpec(key, dimension=dims[key], description=_DESCRIPTIONS[key], allow_nan=key == "color")
        for key in _TXT_MODALITY_ORDER
    }
    properties = {
        "weight": PropertySpec(
            "weight", "number", "oz",
            "object weight from objects_weight_height.txt; the source states no unit, ounces are "
            "inferred from the values (weight_1..weight_5: 5.4, 10.2, 15.3, 20.4, 25.7)",
        ),
        "height": PropertySpec(
            "height", "number", "in",
            "object height from objects_weight_height.txt; the source states no unit, inches are "
            "inferred from the values (cone_1..cone_5: 5, 6, 9, 12, 15)",
        ),
        "words": PropertySpec(
            "words", "words", None,
            "words describing the object, from cy101_labels.csv (multi-word labels such as "
            "'stuffed animal' kept whole)",
        ),
    }  # fmt: skip
    info = DatasetInfo(
        name="cy101-txt",
        description=(
            "CY101: an upper-torso humanoid explored 100 household objects (20 categories x 5) "
            "with 9 behaviours and look, 5 trials each; Sinapov's original feature vectors "
            "(audio, haptic, SURF, vibro, optical flow, grasp fingers, look colour and SURF), "
            "with each object's weight, height and word labels. Not every (object, trial) has "
            "every modality (basket_cylinder has 4 trials in most files); irregular rows of the source are listed in "
            f"info.extra['dropped_rows'] ({len(log.dropped_rows)} rows) and "
            "info.extra['missing_values']."
        ),
        provenance=(
            "github.com/shiqizhang6/perception_pomdp, commit 1caf4093fef1b3834f5417bfca91af8585dc2d91, "
            f"data/cy101/ (added by Jivko Sinapov in b40b737). Dataset page: {_DATASET_PAGE}"
        ),
        license=_LICENSE,
        citation=_CITATION,
        extra={
            "dropped_rows": log.dropped_rows,
            "missing_values": log.missing_values,
            "modality_files": {
                "audio": "<behavior>_audio.txt",
                "haptic": "<behavior>_haptics.txt",
                "surf": "<behavior>_surf.txt and look_surf.txt",
                "vibro": "<behavior>_vibro.txt",
                "flow": "<behavior>_flow.txt",
                "fingers": "grasp_fingers.txt",
                "color": "look_color.txt",
            },
            "behavior_paper_names": {"crush": "press", "lift_slow": "lift", "low_drop": "drop"},
        },
    )
    return Dataset.from_interactions(
        interactions, object_infos, info=info, modalities=modalities, properties=properties
    )
