"""Result records: frozen dataclasses that round-trip to JSON."""

from __future__ import annotations

import json
import math
import os
from collections.abc import Iterable, Mapping
from dataclasses import asdict, dataclass, field
from pathlib import Path
from typing import Any, TypedDict

import numpy as np

from sensorimotor.data.fs import atomic_write_text
from sensorimotor.errors import DataFormatError


def write_json(path: str | os.PathLike[str], obj: Any) -> Path:
    """Write ``obj`` as indented JSON (no NaN) atomically: a temporary file beside ``path``, then rename."""
    path = Path(path)
    text = json.dumps(obj, indent=2, allow_nan=False) + "\n"
    atomic_write_text(path, text)
    return path


class SpreadJSON(TypedDict):
    """A :class:`Spread` as ``results.json`` holds it (a NaN mean or std is ``null`` there)."""

    mean: float
    std: float
    values: list[float]


@dataclass(frozen=True)
class Spread:
    """A metric over folds or repetitions: mean, standard deviation and every value."""

    mean: float
    std: float
    values: tuple[float, ...]

    @classmethod
    def of(cls, values: Iterable[float]) -> Spread:
        vals = tuple(float(v) for v in values)
        if not vals:
            return cls(math.nan, math.nan, ())
        return cls(float(np.mean(vals)), float(np.std(vals)), vals)

    def to_json(self) -> SpreadJSON:
        return {"mean": self.mean, "std": self.std, "values": list(self.values)}

    @classmethod
    def json_of(cls, values: Iterable[float]) -> SpreadJSON:
        """``Spread.of(values).to_json()``: the form a metrics contract declares."""
        return cls.of(values).to_json()

    @classmethod
    def from_json(cls, obj: Mapping[str, Any]) -> Spread:
        return cls(float(obj["mean"]), float(obj["std"]), tuple(float(v) for v in obj["values"]))


@dataclass(frozen=True)
class Timing:
    """When and how a run was done."""

    started: str
    finished: str
    wall_seconds: float
    units: int
    units_resumed: int
    backend: str
    workers: int


def _jsonable(obj: Any) -> Any:
    if isinstance(obj, Spread):
        return _jsonable(obj.to_json())
    if isinstance(obj, Mapping):
        return {str(k): _jsonable(v) for k, v in obj.items()}
    if isinstance(obj, list | tuple):
        return [_jsonable(v) for v in obj]
    if isinstance(obj, np.generic):
        return obj.item()
    if isinstance(obj, float) and not math.isfinite(obj):
        return None
    return obj


@dataclass(frozen=True)
class ExperimentResult:
    """Everything ``results.json`` holds.

    Attributes
    ----------
    experiment : str
        Registered experiment name.
    version : str
        sensorimotor version that produced it.
    config : dict
        The full configuration (including the seed).
    data : dict
        Dataset name, path and fingerprint (SHA-256 over its manifests).
    metrics : dict
        The experiment's metrics; a :class:`Spread` is stored as ``{mean, std, values}``.
    timing : Timing
    reference : dict
        The paper's reported numbers the report sets beside ours.
    deviations : tuple of str
        Departures from the paper that apply to this run.
    """

    experiment: str
    version: str
    config: dict[str, Any]
    data: dict[str, Any]
    metrics: dict[str, Any]
    timing: Timing
    reference: dict[str, Any] = field(default_factory=dict)
    deviations: tuple[str, ...] = ()

    def __post_init__(self) -> None:
        # Hold the JSON form (a Spread becomes {mean, std, values}), so that a result read
        # back from results.json equals the one that was written.
        for name in ("config", "data", "metrics", "reference"):
            object.__setattr__(self, name, json.loads(json.dumps(_jsonable(getattr(self, name)), allow_nan=False)))
        object.__setattr__(self, "deviations", tuple(self.deviations))

    def to_json(self) -> dict[str, Any]:
        out = asdict(self)
        out["deviations"] = list(self.deviations)
        return out

    @classmethod
    def from_json(cls, obj: Mapping[str, Any]) -> ExperimentResult:
        return cls(
            experiment=str(obj["experiment"]),
            version=str(obj["version"]),
            config=dict(obj["config"]),
            data=dict(obj["data"]),
            metrics=dict(obj["metrics"]),
            timing=Timing(**obj["timing"]),
            reference=dict(obj.get("reference", {})),
            deviations=tuple(obj.get("deviations", ())),
        )

    def save(self, path: str | os.PathLike[str]) -> Path:
        """Write as JSON atomically (temporary file, then rename)."""
        return write_json(path, self.to_json())

    @classmethod
    def load(cls, path: str | os.PathLike[str]) -> ExperimentResult:
        path = Path(path)
        try:
            return cls.from_json(json.loads(path.read_text(encoding="utf-8")))
        except (OSError, json.JSONDecodeError, KeyError, TypeError) as exc:
            raise DataFormatError(path, None, f"expected a results.json written by sensorimotor ({exc})") from None
