"""A dataset from arrays already in memory: the Python way in for a user's own recordings.

:func:`build_dataset` takes plain Python - objects as a mapping of names to their category
and properties, interactions as mappings holding numpy arrays - and gives the same
:class:`~sensorimotor.data.Dataset` an importer gives: the same record checks, the same
one-line errors (naming the interaction or object and the field), and, with ``out``, the
same store written atomically (nothing appears at ``out`` unless every record is valid)::

    from sensorimotor.data import build_dataset

    ds = build_dataset(
        objects={"cup": {"category": "cup", "weight": 210.0}, "can": {"category": "can", "weight": 15.0}},
        property_units={"weight": "g"},
        streams={"torque": {"rate": 100.0, "channels": ["j1", "j2"], "units": ["N*m", "N*m"]}},
        interactions=[
            {"object": "cup", "behavior": "lift", "streams": {"torque": torque_cup}},   # (T, 2)
            {"object": "can", "behavior": "lift", "features": {"audio": audio_vec}},   # (d,)
        ],
        out="data/my-robot",
    )

docs/own-data.md walks from such arrays to each experiment.
"""

from __future__ import annotations

import math
from collections.abc import Iterable, Mapping, Sequence
from os import PathLike
from typing import Any

import numpy as np

from sensorimotor.data.dataset import Dataset
from sensorimotor.data.records import DatasetInfo, Interaction, ObjectInfo, PropertyValue, Quantity, Signal
from sensorimotor.data.store import open_dataset, save_dataset
from sensorimotor.errors import DataFormatError

__all__ = ["INTERACTION_KEYS", "STREAM_KEYS", "build_dataset"]

#: The keys an interaction mapping may hold (``object`` and ``behavior`` are required).
INTERACTION_KEYS = ("object", "behavior", "trial", "id", "streams", "features", "start", "end", "metadata")
#: The keys of one stream modality's description in ``streams=``.
STREAM_KEYS = ("rate", "channels", "units")


def _number_property(obj: str, prop: str, value: float, units: Mapping[str, str]) -> Quantity:
    if not math.isfinite(float(value)):
        raise DataFormatError(None, f"objects[{obj!r}][{prop!r}]", f"expected a finite number, got {value!r}")
    unit = units.get(prop)
    if not unit:
        raise DataFormatError(
            None,
            f"objects[{obj!r}][{prop!r}]",
            f"a number needs a unit: give property_units={{{prop!r}: 'g'}} (or whichever unit it is in)",
        )
    return Quantity(float(value), str(unit))


def _property(obj: str, prop: str, value: Any, units: Mapping[str, str]) -> PropertyValue:
    """One property value as the data model holds it (Quantity, str or tuple of words)."""
    if isinstance(value, Quantity | str):
        return value
    if isinstance(value, bool):
        return "yes" if value else "no"
    if isinstance(value, int | float | np.integer | np.floating):
        return _number_property(obj, prop, float(value), units)
    if isinstance(value, Sequence) and all(isinstance(w, str) for w in value):
        return tuple(value)
    raise DataFormatError(
        None,
        f"objects[{obj!r}][{prop!r}]",
        f"expected a number, a string or a list of words, got {type(value).__name__} {value!r}",
    )


def _objects(objects: Mapping[str, Mapping[str, Any]], units: Mapping[str, str]) -> list[ObjectInfo]:
    if not isinstance(objects, Mapping) or not objects:
        raise DataFormatError(None, "objects", "expected a non-empty mapping of object name to its fields")
    out: list[ObjectInfo] = []
    for name, fields in objects.items():
        if not isinstance(fields, Mapping):
            raise DataFormatError(None, f"objects[{name!r}]", "expected a mapping such as {'category': 'cup', ...}")
        fields = dict(fields)
        category = fields.pop("category", None)
        if not isinstance(category, str) or not category:
            raise DataFormatError(None, f"objects[{name!r}]", "expected a 'category' (a non-empty string)")
        props = {str(k): _property(str(name), str(k), v, units) for k, v in fields.items()}
        out.append(ObjectInfo(str(name), category, props))
    return out


def _stream_spec(modality: str, streams: Mapping[str, Mapping[str, Any]], where: str) -> Mapping[str, Any]:
    spec = streams.get(modality)
    if spec is None:
        raise DataFormatError(
            None,
            where,
            f"modality {modality!r} has no entry in streams=: give streams={{{modality!r}: {{'rate': <Hz>}}}}"
            f" (and optionally 'channels' and 'units'); described: {sorted(streams) or 'none'}",
        )
    unknown = sorted(set(spec) - set(STREAM_KEYS))
    if unknown:
        raise DataFormatError(None, f"streams[{modality!r}]", f"unknown keys {unknown}; expected {list(STREAM_KEYS)}")
    if "rate" not in spec:
        raise DataFormatError(None, f"streams[{modality!r}]", "expected a 'rate' in Hz")
    return spec


def _signal(modality: str, samples: Any, spec: Mapping[str, Any], where: str) -> Signal:
    arr = np.asarray(samples)
    if arr.ndim not in (1, 2) or arr.shape[0] < 1:
        raise DataFormatError(None, where, f"expected samples of shape (n_timepoints, n_channels), got {arr.shape}")
    n_channels = 1 if arr.ndim == 1 else arr.shape[1]
    channels = tuple(spec.get("channels") or (f"{modality}_{i}" for i in range(n_channels)))
    units = tuple(spec.get("units") or ("",) * n_channels)
    try:
        return Signal(arr, float(spec["rate"]), channels, units)
    except (DataFormatError, TypeError, ValueError) as exc:
        detail = exc.expected if isinstance(exc, DataFormatError) else str(exc)
        raise DataFormatError(None, where, detail) from None


def _features(samples: Any, where: str) -> np.ndarray:
    arr = np.asarray(samples)
    if arr.ndim != 1 or arr.shape[0] < 1 or not np.issubdtype(arr.dtype, np.number):
        raise DataFormatError(None, where, f"expected a 1-D numeric feature vector, got shape {arr.shape} {arr.dtype}")
    return arr.astype(np.float64)


def _arrays(item: Mapping[str, Any], key: str, where: str) -> Mapping[str, Any]:
    value = item.get(key) or {}
    if not isinstance(value, Mapping):
        raise DataFormatError(None, f"{where}.{key}", "expected a mapping of modality name to array")
    return value


def _trial(trial: Any, trials: dict[tuple[str, str], int], key: tuple[str, str]) -> Any:
    """The trial given, or the next one of ``key`` (1, 2, ... in the order given)."""
    if trial is None:
        trial = trials.get(key, 0) + 1
    if isinstance(trial, int | np.integer) and not isinstance(trial, bool):
        trials[key] = max(trials.get(key, 0), int(trial))
    return trial  # anything else is refused by Interaction, with the interaction named


def _interaction(
    i: int,
    item: Mapping[str, Any] | Interaction,
    streams: Mapping[str, Mapping[str, Any]],
    trials: dict[tuple[str, str], int],
) -> Interaction:
    where = f"interactions[{i}]"
    if isinstance(item, Interaction):
        return item
    if not isinstance(item, Mapping):
        raise DataFormatError(None, where, f"expected a mapping with keys {list(INTERACTION_KEYS)}")
    unknown = sorted(set(item) - set(INTERACTION_KEYS))
    if unknown:
        raise DataFormatError(None, where, f"unknown keys {unknown}; expected some of {list(INTERACTION_KEYS)}")
    for key in ("object", "behavior"):
        if not isinstance(item.get(key), str) or not item[key]:
            raise DataFormatError(None, where, f"expected {key!r} (a non-empty string)")
    obj, behavior = str(item["object"]), str(item["behavior"])
    trial = _trial(item.get("trial"), trials, (obj, behavior))
    signals = {
        str(m): _signal(str(m), x, _stream_spec(str(m), streams, f"{where}.streams[{m!r}]"), f"{where}.streams[{m!r}]")
        for m, x in _arrays(item, "streams", where).items()
    }
    features = {str(m): _features(x, f"{where}.features[{m!r}]") for m, x in _arrays(item, "features", where).items()}
    if not signals and not features:
        raise DataFormatError(None, where, "expected at least one stream ('streams') or feature vector ('features')")
    try:
        return Interaction(
            id=str(item.get("id") or f"{obj}/{behavior}/{trial}"),
            object=obj,
            behavior=behavior,
            trial=trial,
            signals=signals,
            features=features,
            start=item.get("start"),
            end=item.get("end"),
            metadata=dict(item.get("metadata") or {}),
        )
    except DataFormatError as exc:
        raise DataFormatError(None, where, exc.expected) from None


def build_dataset(
    objects: Mapping[str, Mapping[str, Any]],
    interactions: Iterable[Mapping[str, Any] | Interaction],
    *,
    streams: Mapping[str, Mapping[str, Any]] | None = None,
    property_units: Mapping[str, str] | None = None,
    name: str = "my-robot",
    description: str = "",
    provenance: str = "built from arrays in Python (sensorimotor.data.build_dataset)",
    out: str | PathLike[str] | None = None,
    overwrite: bool = False,
) -> Dataset:
    """Build a dataset from objects and arrays in memory; with ``out``, write it to the store.

    Parameters
    ----------
    objects : mapping of str to mapping
        ``{name: {"category": str, <property>: value, ...}}``. A value is a number (its unit
        in ``property_units``), a :class:`~sensorimotor.data.Quantity`, a string (a material),
        a bool (stored as ``"yes"``/``"no"``) or a list of words.
    interactions : iterable of mapping (or :class:`~sensorimotor.data.Interaction`)
        Each with ``object`` and ``behavior``; ``trial`` (numbered 1, 2, ... per object and
        behaviour in the order given when absent); ``streams``: ``{modality: ndarray of shape
        (n_timepoints, n_channels) or (n_timepoints,)}``; ``features``: ``{modality: ndarray
        of shape (n_features,)}``; optionally ``id``, ``start``, ``end`` (s), ``metadata``.
    streams : mapping of str to mapping, optional
        For each stream modality ``{"rate": Hz, "channels": [...], "units": [...]}``; the
        channels default to ``<modality>_0, <modality>_1, ...`` and the units to ``""``.
    property_units : mapping of str to str, optional
        The unit of each number property (``{"weight": "g"}``).
    name, description, provenance : str
        The dataset's descriptive fields (``schema.json``).
    out : path-like, optional
        Write the dataset there (atomically; a new path, or with ``overwrite`` a dataset of
        ours) and return it opened from the store.
    overwrite : bool
        Replace the dataset at ``out``.

    Returns
    -------
    Dataset
        In memory, or the stored dataset at ``out``.

    Raises
    ------
    DataFormatError
        A field is missing or malformed; the message names the object or interaction
        (``interactions[3].streams['audio']``) and what was expected. Nothing is written.
    """
    units = dict(property_units or {})
    stream_specs = dict(streams or {})
    for m, spec in stream_specs.items():
        if not isinstance(spec, Mapping):
            raise DataFormatError(None, f"streams[{m!r}]", "expected a mapping such as {'rate': 100.0}")
    objs = _objects(objects, units)
    trials: dict[tuple[str, str], int] = {}
    items = [_interaction(i, item, stream_specs, trials) for i, item in enumerate(interactions)]
    if not items:
        raise DataFormatError(None, "interactions", "expected at least one interaction")
    info = DatasetInfo(name=name, description=description, provenance=provenance)
    dataset = Dataset.from_interactions(items, objs, info=info)
    if out is None:
        return dataset
    save_dataset(dataset, out, overwrite=overwrite)
    return open_dataset(out)
