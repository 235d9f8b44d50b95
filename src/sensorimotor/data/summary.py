"""A readable summary of a dataset (``sensorimotor data info``)."""

from __future__ import annotations

from collections import Counter, defaultdict
from dataclasses import asdict, dataclass, field
from typing import Any, Literal

from sensorimotor.data.dataset import Dataset
from sensorimotor.data.records import ModalitySpec
from sensorimotor.wording import plural


@dataclass(frozen=True)
class ModalitySummary:
    """One modality: what it holds and in which behaviours."""

    name: str
    kind: str  # "stream", "features" or "stream+features"
    rate: float | None
    channels: int | None
    dimension: int | None
    behaviors: tuple[str, ...]
    description: str = ""
    #: Feature dimension of each behaviour, only where they differ (``dimension`` is then None).
    dimensions: dict[str, int] = field(default_factory=dict)


@dataclass(frozen=True)
class DuplicateTrials:
    """Interactions of one object and context whose arrays are identical, bit for bit."""

    object: str
    behavior: str
    modality: str
    trials: tuple[int, ...]


@dataclass(frozen=True)
class DatasetSummary:
    """Counts, contexts and data-quality findings of a dataset."""

    name: str
    objects: int
    categories: int
    interactions: int
    behaviors: tuple[str, ...]
    modalities: tuple[str, ...]
    modality_details: tuple[ModalitySummary, ...]
    properties: dict[str, str]
    trials_per_object_context: dict[str, int]  # "n trials" -> number of (object, context) pairs
    missing_contexts: dict[str, tuple[str, ...]]  # "behavior/modality" -> objects lacking it
    nan_arrays: dict[str, int]  # "behavior/modality" -> arrays holding NaN
    duplicate_trials: tuple[DuplicateTrials, ...]
    extra: dict[str, Any] = field(default_factory=dict)

    def to_json(self) -> dict[str, Any]:
        """A JSON-ready dict; ``objects``, ``categories``, ``interactions`` are integers."""
        out = asdict(self)
        out["behaviors"] = list(self.behaviors)
        out["modalities"] = list(self.modalities)
        return out

    def render(self) -> str:
        """Human-readable text."""
        lines = [
            f"dataset {self.name}",
            f"  objects: {self.objects} in {self.categories} categories; interactions: {self.interactions}",
            f"  behaviors ({len(self.behaviors)}): {', '.join(self.behaviors)}",
            "  modalities:",
        ]
        for m in self.modality_details:
            what = []
            if m.channels is not None:
                channels = plural(m.channels, "channel")
                what.append(f"{channels} at {m.rate:g} Hz" if m.rate else channels)
            if m.dimension is not None:
                what.append(f"{m.dimension}-D features")
            elif m.dimensions:
                # One dimension per behaviour: "24-D features in crush, 9-D in grasp".
                per = [f"{d}-D in {b}" for b, d in m.dimensions.items()]
                what.append(", ".join([per[0].replace("-D", "-D features", 1), *per[1:]]))
            lines.append(f"    {m.name}: {m.kind}, {'; '.join(what)}; in {plural(len(m.behaviors), 'behaviour')}")
        if self.properties:
            lines.append("  object properties: " + ", ".join(f"{k} [{v}]" for k, v in self.properties.items()))
        dist = "; ".join(
            f"{plural(int(v), 'pair')} with {plural(int(k), 'trial')}"
            for k, v in sorted(self.trials_per_object_context.items(), key=lambda kv: int(kv[0]))
        )
        lines.append(f"  (object, context) pairs by their trials: {dist}")
        if self.missing_contexts:
            lines.append(f"  missing contexts ({sum(map(len, self.missing_contexts.values()))} object-context pairs):")
            for ctx, objs in sorted(self.missing_contexts.items()):
                shown = ", ".join(objs[:5]) + (f" and {len(objs) - 5} more" if len(objs) > 5 else "")
                lines.append(f"    {ctx}: {shown}")
        else:
            lines.append("  missing contexts: none")
        if self.nan_arrays:
            lines.append("  arrays with NaN: " + ", ".join(f"{k}: {v}" for k, v in sorted(self.nan_arrays.items())))
        else:
            lines.append("  arrays with NaN: none")
        if self.duplicate_trials:
            lines.append(f"  exact duplicate trials ({len(self.duplicate_trials)} groups):")
            for d in self.duplicate_trials[:20]:
                lines.append(f"    {d.object} {d.behavior}/{d.modality}: trials {', '.join(map(str, d.trials))}")
            if len(self.duplicate_trials) > 20:
                lines.append(f"    ... and {len(self.duplicate_trials) - 20} more")
        else:
            lines.append("  exact duplicate trials: none")
        return "\n".join(lines)


def _dimensions(dataset: Dataset, modality: str, spec: ModalitySpec) -> tuple[int | None, dict[str, int]]:
    """``modality``'s feature dimension, or (None and) each behaviour's where the dataset's behaviours differ.

    Over the behaviours present only: a selection of behaviours that agree has one dimension.
    """
    if not spec.per_behavior_dimensions:
        return spec.dimension, {}
    have = {r.behavior for r in dataset.records if modality in r.feature_modalities}
    dims = {b: d for b in dataset.behaviors if b in have and (d := spec.feature_dimension(b)) is not None}
    if len(set(dims.values())) == 1:
        return next(iter(dims.values())), {}
    return None, dims


def summarize_dataset(dataset: Dataset) -> DatasetSummary:
    """Summarise a dataset. Duplicates and NaNs come from array checksums, not a full read."""
    behaviors_of: dict[str, set[str]] = defaultdict(set)
    trials: Counter[tuple[str, str, str]] = Counter()
    by_hash: dict[tuple[str, str, str, str], list[int]] = defaultdict(list)
    nan_arrays: Counter[str] = Counter()
    for r in dataset.records:
        kinds: tuple[tuple[Literal["signal", "features"], tuple[str, ...]], ...] = (
            ("signal", r.signal_modalities),
            ("features", r.feature_modalities),
        )
        for array_kind, mods in kinds:
            for m in mods:
                behaviors_of[m].add(r.behavior)
                if array_kind == "features" or m not in r.feature_modalities:
                    trials[(r.object, r.behavior, m)] += 1
                sha, nans = dataset.array_stats(r.id, m, array_kind)
                if nans:
                    nan_arrays[f"{r.behavior}/{m}"] += 1
                by_hash[(r.object, r.behavior, m, sha)].append(r.trial)
    duplicates = tuple(
        DuplicateTrials(o, b, m, tuple(sorted(ts))) for (o, b, m, _), ts in by_hash.items() if len(ts) > 1
    )
    objects = dataset.object_names
    missing: dict[str, tuple[str, ...]] = {}
    for b, m in dataset.contexts():
        lacking = tuple(o for o in objects if (o, b, m) not in trials)
        if lacking:
            missing[f"{b}/{m}"] = lacking
    hist = Counter(trials.values())
    details = []
    for m in dataset.modalities:
        spec = dataset.modality_specs[m]
        kind = "+".join(k for k, has in (("stream", spec.has_stream), ("features", spec.has_features)) if has)
        dimension, dimensions = _dimensions(dataset, m, spec)
        details.append(
            ModalitySummary(
                name=m,
                kind=kind,
                rate=spec.rate,
                channels=len(spec.channels) if spec.channels is not None else None,
                dimension=dimension,
                behaviors=tuple(b for b in dataset.behaviors if b in behaviors_of[m]),
                description=spec.description,
                dimensions=dimensions,
            )
        )
    return DatasetSummary(
        name=dataset.info.name,
        objects=len(objects),
        categories=len(dataset.categories),
        interactions=len(dataset),
        behaviors=dataset.behaviors,
        modalities=dataset.modalities,
        modality_details=tuple(details),
        properties={k: (f"{p.type}, {p.unit}" if p.unit else p.type) for k, p in dataset.property_specs.items()},
        trials_per_object_context={str(k): v for k, v in sorted(hist.items())},
        missing_contexts=missing,
        nan_arrays=dict(nan_arrays),
        duplicate_trials=duplicates,
    )
