"""The data model: signals, interactions, objects and the schema that describes a dataset.

Everything here is a frozen dataclass. Arrays inside them are made read-only on
construction, so a record can be shared between a dataset and its user without copies
being changed behind anyone's back.
"""

from __future__ import annotations

import math
import re
from collections.abc import Iterable, Mapping, Sequence
from dataclasses import dataclass, field, replace
from types import MappingProxyType
from typing import Any, Literal

import numpy as np

from sensorimotor.errors import DataFormatError

#: Format version of the on-disk store that this version writes; bumped on incompatible changes.
#: 2: arrays in packs, the interactions manifest appended to (1: a Zarr group per interaction).
FORMAT_VERSION = 2
#: The versions this version reads (``data migrate`` converts an older one to the current).
READABLE_FORMAT_VERSIONS = (1, 2)

#: Property types an object may carry.
PropertyType = Literal["number", "string", "words"]

#: A behaviour or modality key: it names files (``<behavior>_<modality>.csv`` in an export), so
#: it is short enough for any file system (with what is added to it) and matched whole
#: (``fullmatch``: ``$`` alone would let ``lift\n`` through).
NAME_MAX = 100
_NAME_RE = re.compile(rf"[A-Za-z0-9][A-Za-z0-9_.\-]{{0,{NAME_MAX - 1}}}")


def check_name(kind: str, name: str) -> str:
    """Return ``name`` if it is a valid behaviour or modality key, else raise.

    Keys are used in file names, so they are limited to letters, digits, ``_``, ``.``
    and ``-``, starting with a letter or digit, at most :data:`NAME_MAX` characters.
    """
    if not isinstance(name, str) or not _NAME_RE.fullmatch(name):
        shown = repr(name) if not isinstance(name, str) or len(name) <= 60 else repr(name[:60]) + "..."
        raise DataFormatError(
            None,
            f"{kind} {shown}",
            f"expected a name of letters, digits, '_', '.' or '-' starting with a letter or digit, at most "
            f"{NAME_MAX} characters",
        )
    return name


def _readonly(array: np.ndarray) -> np.ndarray:
    view = array.view()
    view.flags.writeable = False
    return view


@dataclass(frozen=True)
class Signal:
    """A multichannel time series sampled at a fixed rate.

    Parameters
    ----------
    samples : ndarray of shape (n_timepoints, n_channels)
        The values. A 1-D array is taken as a single channel.
    rate : float
        Sample rate in Hz.
    channels : tuple of str
        One name per channel.
    units : tuple of str
        One unit per channel (``"N*m"``, ``"rad"``, ``"1"`` for audio in [-1, 1]).
    """

    samples: np.ndarray
    rate: float
    channels: tuple[str, ...]
    units: tuple[str, ...]

    def __post_init__(self) -> None:
        samples = np.asarray(self.samples)
        if samples.ndim == 1:
            samples = samples[:, None]
        if samples.ndim != 2:
            raise DataFormatError(
                None, "signal", f"expected samples of shape (n_timepoints, n_channels), got {samples.shape}"
            )
        if not np.issubdtype(samples.dtype, np.number) or np.issubdtype(samples.dtype, np.complexfloating):
            raise DataFormatError(None, "signal", f"expected real numeric samples, got dtype {samples.dtype}")
        channels = tuple(str(c) for c in self.channels)
        units = tuple(str(u) for u in self.units)
        if len(channels) != samples.shape[1]:
            raise DataFormatError(None, "signal", f"expected {samples.shape[1]} channel names, got {len(channels)}")
        if len(units) != samples.shape[1]:
            raise DataFormatError(None, "signal", f"expected {samples.shape[1]} units, got {len(units)}")
        rate = float(self.rate)
        if not math.isfinite(rate) or rate <= 0:
            raise DataFormatError(None, "signal", f"expected a positive sample rate, got {self.rate!r}")
        object.__setattr__(self, "samples", _readonly(samples))
        object.__setattr__(self, "rate", rate)
        object.__setattr__(self, "channels", channels)
        object.__setattr__(self, "units", units)

    @property
    def n_timepoints(self) -> int:
        return int(self.samples.shape[0])

    @property
    def n_channels(self) -> int:
        return int(self.samples.shape[1])

    @property
    def duration(self) -> float:
        """Length in seconds."""
        return self.n_timepoints / self.rate


@dataclass(frozen=True)
class Interaction:
    """One execution of one behaviour on one object.

    Parameters
    ----------
    id : str
        Unique within a dataset.
    object : str
        Name of the object acted on (a key of the dataset's objects).
    behavior : str
        The exploratory behaviour (``"lift"``, ``"shake"``...).
    trial : int
        Trial number of this (object, behaviour), as numbered by the source (often 1-based).
    signals : mapping of str to Signal
        Raw streams by modality.
    features : mapping of str to ndarray of shape (n_features,)
        Feature vectors by modality.
    start, end : float or None
        Start and end time in seconds in the recording it was cut from, if known.
    metadata : mapping
        Free JSON-serialisable metadata.
    """

    id: str
    object: str
    behavior: str
    trial: int
    signals: Mapping[str, Signal] = field(default_factory=dict)
    features: Mapping[str, np.ndarray] = field(default_factory=dict)
    start: float | None = None
    end: float | None = None
    metadata: Mapping[str, Any] = field(default_factory=dict)

    def __post_init__(self) -> None:
        if not isinstance(self.id, str) or not self.id:
            raise DataFormatError(None, "interaction", f"expected a non-empty string id, got {self.id!r}")
        if not isinstance(self.object, str) or not self.object:
            raise DataFormatError(None, f"interaction {self.id!r}", "expected a non-empty object name")
        check_name("behavior", self.behavior)
        if isinstance(self.trial, bool) or not isinstance(self.trial, (int, np.integer)):
            raise DataFormatError(None, f"interaction {self.id!r}", f"expected an integer trial, got {self.trial!r}")
        object.__setattr__(self, "trial", int(self.trial))
        for m, s in self.signals.items():
            check_name("modality", m)
            if not isinstance(s, Signal):
                raise DataFormatError(None, f"interaction {self.id!r}, modality {m!r}", "expected a Signal")
        feats: dict[str, np.ndarray] = {}
        for m, v in self.features.items():
            check_name("modality", m)
            arr = np.asarray(v, dtype=np.float64)
            if arr.ndim != 1:
                raise DataFormatError(
                    None,
                    f"interaction {self.id!r}, modality {m!r}",
                    f"expected a 1-D feature vector, got shape {arr.shape}",
                )
            feats[m] = _readonly(arr)
        if not self.signals and not feats:
            raise DataFormatError(None, f"interaction {self.id!r}", "expected at least one signal or feature vector")
        for name in ("start", "end"):
            value = getattr(self, name)
            if value is not None:
                object.__setattr__(self, name, float(value))
        if self.start is not None and self.end is not None and self.end < self.start:
            raise DataFormatError(None, f"interaction {self.id!r}", "expected end >= start")
        object.__setattr__(self, "signals", MappingProxyType(dict(self.signals)))
        object.__setattr__(self, "features", MappingProxyType(feats))
        object.__setattr__(self, "metadata", MappingProxyType(dict(self.metadata)))

    @property
    def modalities(self) -> tuple[str, ...]:
        """Modalities present as a signal or a feature vector, sorted."""
        return tuple(sorted(set(self.signals) | set(self.features)))


@dataclass(frozen=True)
class Quantity:
    """A number with a unit, such as ``Quantity(5.4, "oz")``."""

    value: float
    unit: str

    def __post_init__(self) -> None:
        object.__setattr__(self, "value", float(self.value))


PropertyValue = Quantity | str | tuple[str, ...]


@dataclass(frozen=True)
class PropertySpec:
    """Type and unit of one object property, shared by all objects of a dataset.

    ``type`` is ``"number"`` (with ``unit``), ``"string"`` (material, contents) or
    ``"words"`` (a set of word labels).
    """

    name: str
    type: PropertyType
    unit: str | None = None
    description: str = ""

    def __post_init__(self) -> None:
        if self.type not in ("number", "string", "words"):
            raise DataFormatError(
                None, f"property {self.name!r}", f"expected type 'number', 'string' or 'words', got {self.type!r}"
            )
        if self.type == "number" and not self.unit:
            raise DataFormatError(None, f"property {self.name!r}", "a number property needs a unit")


@dataclass(frozen=True)
class ObjectInfo:
    """An object with its category and physical properties.

    Parameters
    ----------
    name : str
        Unique name.
    category : str
        Category label.
    properties : mapping of str to Quantity, str or tuple of str
        Numbers carry their unit (:class:`Quantity`); ``material``/``contents`` are strings;
        word labels are tuples of words.
    """

    name: str
    category: str
    properties: Mapping[str, PropertyValue] = field(default_factory=dict)

    def __post_init__(self) -> None:
        if not isinstance(self.name, str) or not self.name:
            raise DataFormatError(None, "object", f"expected a non-empty name, got {self.name!r}")
        if not isinstance(self.category, str) or not self.category:
            raise DataFormatError(None, f"object {self.name!r}", "expected a non-empty category")
        props: dict[str, PropertyValue] = {}
        for k, v in self.properties.items():
            if isinstance(v, Quantity | str):
                props[k] = v
            elif isinstance(v, Sequence):
                props[k] = tuple(str(w) for w in v)
            else:
                raise DataFormatError(
                    None,
                    f"object {self.name!r}, property {k!r}",
                    f"expected a Quantity, a string or a list of words, got {type(v).__name__}",
                )
        object.__setattr__(self, "properties", MappingProxyType(props))

    def number(self, name: str) -> float:
        """Value of a numeric property (NaN when the object lacks it)."""
        v = self.properties.get(name)
        return v.value if isinstance(v, Quantity) else math.nan


def _feature_dimensions(
    name: str, dimension: int | None, dimensions: Mapping[str, int]
) -> tuple[int | None, dict[str, int]]:
    """``(dimension, dimensions)`` in their one canonical form, checked.

    A modality whose behaviours all have the same number of features is stored with that
    number alone, so a dataset without per-behaviour dimensions keeps its schema (and its
    checksum) of before they existed.
    """
    where = f"modality {name!r}"
    widths: dict[str, int] = {}
    for behavior, width in dict(dimensions).items():
        check_name("behavior", behavior)
        if isinstance(width, bool) or not isinstance(width, (int, np.integer)) or width < 0:
            raise DataFormatError(
                None, where, f"expected an integer feature dimension >= 0 for behaviour {behavior!r}, got {width!r}"
            )
        widths[behavior] = int(width)
    if dimension is not None:
        if isinstance(dimension, bool) or not isinstance(dimension, (int, np.integer)) or dimension < 0:
            raise DataFormatError(None, where, f"expected an integer feature dimension >= 0, got {dimension!r}")
        dimension = int(dimension)
    distinct = set(widths.values())
    if dimension is not None and distinct - {dimension}:
        raise DataFormatError(
            None, where, "expected either one feature dimension or per-behaviour dimensions that differ, got both"
        )
    if len(distinct) == 1:
        return distinct.pop(), {}
    return dimension, widths if len(distinct) > 1 else {}


@dataclass(frozen=True)
class ModalitySpec:
    """What a modality holds: a stream (rate, channels, units), feature vectors (dimension), or both.

    A modality's feature vectors have one length in each context (behaviour, modality).
    When every behaviour has the same length it is ``dimension`` (and ``dimensions`` is
    empty); when behaviours differ, ``dimension`` is None and ``dimensions`` maps each
    behaviour to its own length. :meth:`feature_dimension` answers for either form.
    """

    name: str
    rate: float | None = None
    channels: tuple[str, ...] | None = None
    units: tuple[str, ...] | None = None
    dimension: int | None = None
    description: str = ""
    #: Whether NaN values are legitimate (missing samples) rather than an error.
    allow_nan: bool = False
    #: Length of the feature vectors of each behaviour, only where behaviours differ
    #: (equal lengths are folded into ``dimension``). Not hashed: a mapping is not hashable.
    dimensions: Mapping[str, int] = field(default_factory=dict, hash=False)

    def __post_init__(self) -> None:
        dimension, dimensions = _feature_dimensions(self.name, self.dimension, self.dimensions)
        object.__setattr__(self, "dimension", dimension)
        object.__setattr__(self, "dimensions", MappingProxyType(dimensions))

    def __reduce__(self) -> tuple[Any, ...]:
        # A mappingproxy does not pickle: rebuild from a plain dict (worker processes, deepcopy).
        return (
            type(self),
            (
                self.name,
                self.rate,
                self.channels,
                self.units,
                self.dimension,
                self.description,
                self.allow_nan,
                dict(self.dimensions),
            ),
        )

    @property
    def has_stream(self) -> bool:
        return self.channels is not None

    @property
    def has_features(self) -> bool:
        return self.dimension is not None or bool(self.dimensions)

    @property
    def per_behavior_dimensions(self) -> bool:
        """Whether the feature vectors' length differs from one behaviour to another."""
        return bool(self.dimensions)

    def feature_dimension(self, behavior: str) -> int | None:
        """Length of this modality's feature vectors in ``behavior`` (None: no features known there)."""
        if self.dimension is not None:
            return self.dimension
        return self.dimensions.get(behavior)

    def with_feature_dimension(self, behavior: str, width: int, *, known: Sequence[str] = ()) -> ModalitySpec:
        """This spec with ``behavior``'s feature vectors ``width`` long.

        Parameters
        ----------
        behavior : str
            The behaviour whose dimension is set.
        width : int
            Its feature vectors' length.
        known : sequence of str
            The behaviours that already have this modality's features; needed only to turn a
            single ``dimension`` into per-behaviour dimensions (each of them keeps it).
        """
        widths = {b: self.dimension for b in known} if self.dimension is not None else dict(self.dimensions)
        widths[behavior] = int(width)
        return replace(self, dimension=None, dimensions=widths)

    def restricted_to(self, behaviors: Iterable[str]) -> ModalitySpec:
        """This spec with the per-behaviour dimensions of ``behaviors`` only (a dataset's selection)."""
        if not self.dimensions:
            return self
        keep = set(behaviors)
        widths = {b: d for b, d in self.dimensions.items() if b in keep}
        return replace(self, dimension=None, dimensions=widths)

    def to_json(self) -> dict[str, Any]:
        out: dict[str, Any] = {"name": self.name, "description": self.description, "allow_nan": self.allow_nan}
        if self.has_stream:
            out["stream"] = {
                "rate": self.rate,
                "channels": list(self.channels or ()),
                "units": list(self.units or ()),
                "dtype": "float64",
                "shape": ["n_timepoints", len(self.channels or ())],
            }
        if self.dimensions:
            # Only where behaviours differ: a single dimension is written as before, so the
            # schema (and its checksum) of such a dataset is what it always was.
            out["features"] = {"dimensions": dict(self.dimensions), "dtype": "float64", "shape": ["n_features"]}
        elif self.has_features:
            out["features"] = {"dimension": self.dimension, "dtype": "float64", "shape": [self.dimension]}
        return out

    @classmethod
    def from_json(cls, obj: Mapping[str, Any]) -> ModalitySpec:
        stream = obj.get("stream")
        feats = obj.get("features")
        dimension = None if feats is None or feats.get("dimension") is None else int(feats["dimension"])
        dimensions = {} if feats is None else feats.get("dimensions") or {}
        if not isinstance(dimensions, Mapping):
            raise TypeError(f"modality {obj.get('name')!r}: features.dimensions must be an object")
        if feats is not None and dimension is None and not dimensions:
            raise KeyError(f"modality {obj.get('name')!r}: features.dimension")
        return cls(
            name=str(obj["name"]),
            rate=None if stream is None or stream.get("rate") is None else float(stream["rate"]),
            channels=None if stream is None else tuple(stream["channels"]),
            units=None if stream is None else tuple(stream["units"]),
            dimension=dimension,
            description=str(obj.get("description", "")),
            allow_nan=bool(obj.get("allow_nan", False)),
            dimensions=dimensions,
        )


@dataclass(frozen=True)
class DatasetInfo:
    """Descriptive fields of a dataset: name, where it came from and under what terms."""

    name: str
    description: str = ""
    provenance: str = ""
    license: str = ""
    citation: str = ""
    extra: Mapping[str, Any] = field(default_factory=dict)
