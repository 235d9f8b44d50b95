"""A dataset of interactions: selection, contexts and arrays for learning.

A :class:`Dataset` is immutable. Its index (ids, objects, behaviours, trials, which
modalities each interaction has) is in memory; the arrays come from an
:class:`ArraySource`, which for a stored dataset reads one interaction or one context
at a time from disk.
"""

from __future__ import annotations

import functools
from collections.abc import Iterable, Iterator, Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from types import MappingProxyType
from typing import Any, Literal, Protocol, overload

import numpy as np

from sensorimotor.data.checksums import array_sha256
from sensorimotor.data.records import (
    DatasetInfo,
    Interaction,
    ModalitySpec,
    ObjectInfo,
    PropertySpec,
    Quantity,
    Signal,
)
from sensorimotor.errors import DataFormatError, InvalidOptionError, SensorimotorError

Context = tuple[str, str]
Target = Literal["object", "category"]


@dataclass(frozen=True)
class InteractionRecord:
    """An interaction's index entry: everything but the arrays."""

    id: str
    object: str
    behavior: str
    trial: int
    signal_modalities: tuple[str, ...] = ()
    feature_modalities: tuple[str, ...] = ()
    start: float | None = None
    end: float | None = None
    metadata: Mapping[str, Any] = field(default_factory=dict)

    @property
    def modalities(self) -> tuple[str, ...]:
        return tuple(sorted(set(self.signal_modalities) | set(self.feature_modalities)))

    @classmethod
    def of(cls, interaction: Interaction) -> InteractionRecord:
        return cls(
            id=interaction.id,
            object=interaction.object,
            behavior=interaction.behavior,
            trial=interaction.trial,
            signal_modalities=tuple(sorted(interaction.signals)),
            feature_modalities=tuple(sorted(interaction.features)),
            start=interaction.start,
            end=interaction.end,
            metadata=dict(interaction.metadata),
        )


class ArraySource(Protocol):
    """Where a dataset's arrays come from."""

    def array_stats(self, interaction_id: str, modality: str, kind: str) -> tuple[str, int]:
        """SHA-256 and NaN count of one array; ``kind`` is ``"signal"`` or ``"features"``."""
        ...

    def load_signal(self, interaction_id: str, modality: str) -> Signal: ...

    def load_features(self, behavior: str, modality: str) -> Mapping[str, np.ndarray]:
        """All feature vectors of a context, by interaction id."""
        ...


class MemorySource:
    """Arrays held in memory, from :class:`Interaction` records."""

    def __init__(self, interactions: Iterable[Interaction]) -> None:
        self._signals: dict[tuple[str, str], Signal] = {}
        self._features: dict[Context, dict[str, np.ndarray]] = {}
        self._behavior_of: dict[str, str] = {}
        for it in interactions:
            self._behavior_of[it.id] = it.behavior
            for m, s in it.signals.items():
                self._signals[(it.id, m)] = s
            for m, v in it.features.items():
                self._features.setdefault((it.behavior, m), {})[it.id] = v

    def load_signal(self, interaction_id: str, modality: str) -> Signal:
        return self._signals[(interaction_id, modality)]

    def array_stats(self, interaction_id: str, modality: str, kind: str) -> tuple[str, int]:
        if kind == "signal":
            arr = np.asarray(self._signals[(interaction_id, modality)].samples)
        else:
            behavior = self._behavior_of[interaction_id]
            arr = self._features[(behavior, modality)][interaction_id]
        nans = int(np.isnan(arr).sum()) if np.issubdtype(arr.dtype, np.floating) else 0
        return array_sha256(arr), nans

    def load_features(self, behavior: str, modality: str) -> Mapping[str, np.ndarray]:
        return self._features.get((behavior, modality), {})


class LazyStreams(Sequence[np.ndarray]):
    """A context's streams, each read from its source when it is indexed and not kept.

    What :meth:`Dataset.streams` gives: a pass over it holds one stream at a time, so a
    context is featurised in memory that does not grow with the dataset. Each item is read
    again when indexed again (from the page cache, its SHA-256 checked once per reader).
    """

    def __init__(self, source: ArraySource, ids: Sequence[str], modality: str) -> None:
        self._source, self._ids, self._modality = source, tuple(ids), modality

    def __len__(self) -> int:
        return len(self._ids)

    @overload
    def __getitem__(self, i: int) -> np.ndarray: ...
    @overload
    def __getitem__(self, i: slice) -> LazyStreams: ...
    def __getitem__(self, i: int | slice) -> np.ndarray | LazyStreams:
        if isinstance(i, slice):
            return LazyStreams(self._source, self._ids[i], self._modality)
        return np.asarray(self._source.load_signal(self._ids[i], self._modality).samples)


@dataclass(frozen=True)
class ContextData:
    """One context's data, ready for learning.

    Attributes
    ----------
    behavior, modality : str
        The context.
    ids : ndarray of shape (n,)
        Interaction ids.
    objects, categories : ndarray of shape (n,)
        Object name and category of each row.
    trials : ndarray of shape (n,)
        Trial number of each row.
    X : ndarray of shape (n, d) or None
        Feature vectors, when the context has them.
    streams : list of ndarray of shape (T_i, C) or None
        Raw streams, when the context has them (and they were asked for).
    """

    behavior: str
    modality: str
    ids: np.ndarray
    objects: np.ndarray
    categories: np.ndarray
    trials: np.ndarray
    X: np.ndarray | None = None
    streams: list[np.ndarray] | None = None

    def __len__(self) -> int:
        return int(self.ids.shape[0])

    def labels(self, target: Target = "object") -> np.ndarray:
        """Labels for ``target``: ``"object"`` or ``"category"``."""
        if target == "object":
            return self.objects
        if target == "category":
            return self.categories
        raise InvalidOptionError("target", target, ("object", "category"))


def _as_set(value: str | int | Iterable[Any] | None) -> set[Any] | None:
    if value is None:
        return None
    if isinstance(value, str | int):
        return {value}
    return set(value)


@dataclass(frozen=True)
class _Index:
    """Where each context's rows are, made once per dataset (its records never change).

    ``features`` and ``signals`` map a context to the positions of its records with feature
    vectors, and with streams, of that modality, in dataset order.
    """

    features: Mapping[Context, tuple[int, ...]]
    signals: Mapping[Context, tuple[int, ...]]
    contexts: frozenset[Context]
    objects: frozenset[str]
    modalities: frozenset[str]

    @classmethod
    def of(cls, records: Sequence[InteractionRecord]) -> _Index:
        features: dict[Context, list[int]] = {}
        signals: dict[Context, list[int]] = {}
        for i, r in enumerate(records):
            for m in r.feature_modalities:
                features.setdefault((r.behavior, m), []).append(i)
            for m in r.signal_modalities:
                signals.setdefault((r.behavior, m), []).append(i)
        return cls(
            features={k: tuple(v) for k, v in features.items()},
            signals={k: tuple(v) for k, v in signals.items()},
            contexts=frozenset(features) | frozenset(signals),
            objects=frozenset(r.object for r in records),
            modalities=frozenset(m for _, m in (*features, *signals)),
        )


class Dataset:
    """A set of interactions with objects, behaviours and modalities.

    Build one with :meth:`from_interactions`, or open a stored one with
    :func:`sensorimotor.data.store.open_dataset`.
    """

    def __init__(
        self,
        *,
        info: DatasetInfo,
        objects: Mapping[str, ObjectInfo],
        records: Sequence[InteractionRecord],
        modalities: Mapping[str, ModalitySpec],
        properties: Mapping[str, PropertySpec],
        source: ArraySource,
        behaviors: Sequence[str] | None = None,
    ) -> None:
        self._info = info
        self._objects = MappingProxyType(dict(objects))
        self._records = tuple(records)
        self._modalities = MappingProxyType(dict(modalities))
        self._properties = MappingProxyType(dict(properties))
        self._source = source
        self._by_id = {r.id: i for i, r in enumerate(self._records)}
        if len(self._by_id) != len(self._records):
            seen: set[str] = set()
            dup = next(r.id for r in self._records if r.id in seen or seen.add(r.id))  # type: ignore[func-returns-value]
            raise DataFormatError(None, f"interaction {dup!r}", "expected unique interaction ids, found a duplicate")
        present = dict.fromkeys(r.behavior for r in self._records)  # first-appearance order
        order = list(behaviors) if behaviors is not None else []
        self._behaviors = tuple([b for b in order if b in present] + [b for b in present if b not in order])

    # -- construction -------------------------------------------------------------
    @classmethod
    def from_interactions(
        cls,
        interactions: Iterable[Interaction],
        objects: Iterable[ObjectInfo],
        *,
        info: DatasetInfo | None = None,
        modalities: Mapping[str, ModalitySpec] | None = None,
        properties: Mapping[str, PropertySpec] | None = None,
    ) -> Dataset:
        """An in-memory dataset. Modality and property specs are inferred where not given."""
        from sensorimotor.data.validation import SchemaBuilder

        items = list(interactions)
        builder = SchemaBuilder(modalities=modalities, properties=properties)
        objs = builder.add_objects(objects, existing={})
        seen_ids: set[str] = set()
        for it in items:
            builder.check_interaction(it, objs, seen_ids)
        return cls(
            info=info or DatasetInfo(name="unnamed"),
            objects=objs,
            records=[InteractionRecord.of(it) for it in items],
            modalities=builder.modalities,
            properties=builder.properties,
            source=MemorySource(items),
        )

    # -- descriptive ---------------------------------------------------------------
    @property
    def info(self) -> DatasetInfo:
        return self._info

    @property
    def objects(self) -> Mapping[str, ObjectInfo]:
        """All objects of the dataset by name (also those without interactions in a selection)."""
        return self._objects

    @property
    def records(self) -> tuple[InteractionRecord, ...]:
        return self._records

    @property
    def modality_specs(self) -> Mapping[str, ModalitySpec]:
        return self._modalities

    @property
    def property_specs(self) -> Mapping[str, PropertySpec]:
        return self._properties

    @property
    def stored_at(self) -> Path | None:
        """The dataset directory its arrays are read from; None for an in-memory dataset."""
        root = getattr(self._source, "root", None)
        return Path(root) if root is not None else None

    @property
    def behaviors(self) -> tuple[str, ...]:
        """Behaviours with at least one interaction."""
        return self._behaviors

    @functools.cached_property
    def _index(self) -> _Index:
        # Once per dataset: every question below would otherwise walk all the records, and
        # the experiments ask them once per context and unit.
        return _Index.of(self._records)

    @property
    def modalities(self) -> tuple[str, ...]:
        """Modalities with at least one interaction, in schema order."""
        present = self._index.modalities
        return tuple(m for m in self._modalities if m in present)

    @property
    def object_names(self) -> tuple[str, ...]:
        """Objects with at least one interaction, in the dataset's object order."""
        present = self._index.objects
        return tuple(o for o in self._objects if o in present)

    @property
    def categories(self) -> tuple[str, ...]:
        """Categories of the objects with interactions, in first-appearance order."""
        return tuple(dict.fromkeys(self._objects[o].category for o in self.object_names))

    def __len__(self) -> int:
        return len(self._records)

    def __iter__(self) -> Iterator[Interaction]:
        for r in self._records:
            yield self._materialise(r)

    def __repr__(self) -> str:
        return (
            f"Dataset({self._info.name!r}: {len(self.object_names)} objects, {len(self.behaviors)} behaviors, "
            f"{len(self.modalities)} modalities, {len(self)} interactions)"
        )

    def contexts(self) -> list[Context]:
        """The (behaviour, modality) pairs with at least one interaction, behaviour-major."""
        present = self._index.contexts
        return [(b, m) for b in self.behaviors for m in self._modalities if (b, m) in present]

    def context_holdings(self) -> dict[Context, set[str]]:
        """What each context holds: ``{"streams", "features"}`` or one of them (from the index, no rescan)."""
        index = self._index
        return {c: {k for k, rows in (("streams", index.signals), ("features", index.features)) if c in rows}
                for c in index.contexts}  # fmt: skip

    def feature_dimension(self, behavior: str, modality: str) -> int | None:
        """Length of the feature vectors of the context (None when it has none).

        A modality's behaviours may differ (:attr:`ModalitySpec.dimensions`); an unknown
        modality is an :class:`InvalidOptionError` listing the known ones.
        """
        if modality not in self._modalities:
            raise InvalidOptionError("modality", modality, sorted(self._modalities))
        if (behavior, modality) not in self._index.features:
            return None
        return self._modalities[modality].feature_dimension(behavior)

    def common_feature_dimension(
        self, modality: str, behaviors: Iterable[str] | None = None, *, needed_by: str
    ) -> int | None:
        """The one length of ``modality``'s feature vectors over ``behaviors``, or an error naming two contexts.

        For what combines a modality's features across behaviours (stacks their rows, or fits
        one model on them): contexts used one at a time need no such check.

        Parameters
        ----------
        modality : str
            The modality.
        behaviors : iterable of str, optional
            The behaviours combined (default: every behaviour of the dataset); those without
            features of ``modality`` are left out.
        needed_by : str
            What needs one feature space, for the message (``"the online recogniser"``).

        Returns
        -------
        int or None
            The common dimension; None when no behaviour has features of ``modality``.

        Raises
        ------
        SensorimotorError
            Two behaviours' feature vectors differ in length: ``modality 'audio' has 24
            features in crush and 9 in grasp; NEEDED_BY needs one feature space per modality``.
        """
        first: tuple[str, int] | None = None
        for b in self.behaviors if behaviors is None else behaviors:
            d = self.feature_dimension(b, modality)
            if d is None:
                continue
            if first is None:
                first = (b, d)
            elif d != first[1]:
                raise SensorimotorError(
                    f"modality {modality!r} has {first[1]} features in {first[0]} and {d} in {b}; "
                    f"{needed_by} needs one feature space per modality"
                )
        return None if first is None else first[1]

    # -- access --------------------------------------------------------------------
    def interaction(self, interaction_id: str) -> Interaction:
        """The interaction with this id, arrays included."""
        try:
            record = self._records[self._by_id[interaction_id]]
        except KeyError:
            raise SensorimotorError(
                f"no interaction with id {interaction_id!r} in dataset {self._info.name!r}"
            ) from None
        return self._materialise(record)

    def array_stats(self, interaction_id: str, modality: str, kind: Literal["signal", "features"]) -> tuple[str, int]:
        """SHA-256 and NaN count of one stored array (from the manifest for a stored dataset)."""
        return self._source.array_stats(interaction_id, modality, kind)

    def _materialise(self, r: InteractionRecord) -> Interaction:
        signals = {m: self._source.load_signal(r.id, m) for m in r.signal_modalities}
        features = {m: self._source.load_features(r.behavior, m)[r.id] for m in r.feature_modalities}
        return Interaction(
            id=r.id,
            object=r.object,
            behavior=r.behavior,
            trial=r.trial,
            signals=signals,
            features=features,
            start=r.start,
            end=r.end,
            metadata=r.metadata,
        )

    def select(
        self,
        *,
        behavior: str | Iterable[str] | None = None,
        modality: str | Iterable[str] | None = None,
        object: str | Iterable[str] | None = None,
        category: str | Iterable[str] | None = None,
        trial: int | Iterable[int] | None = None,
    ) -> Dataset:
        """A view restricted to the given values (each a single value or a collection).

        Selecting modalities drops the other modalities from every interaction and drops
        interactions left with none.
        """
        behaviors, mods, objs, cats, trials = map(_as_set, (behavior, modality, object, category, trial))
        for kind, wanted, known in (
            ("behavior", behaviors, set(self.behaviors)),
            ("modality", mods, set(self._modalities)),
            ("object", objs, set(self._objects)),
            ("category", cats, {o.category for o in self._objects.values()}),
        ):
            if wanted is not None and not wanted <= known:
                unknown = sorted(map(str, wanted - known))
                raise InvalidOptionError(kind, unknown[0], sorted(known))
        out: list[InteractionRecord] = []
        for r in self._records:
            if behaviors is not None and r.behavior not in behaviors:
                continue
            if objs is not None and r.object not in objs:
                continue
            if cats is not None and self._objects[r.object].category not in cats:
                continue
            if trials is not None and r.trial not in trials:
                continue
            if mods is not None:
                sig = tuple(m for m in r.signal_modalities if m in mods)
                feat = tuple(m for m in r.feature_modalities if m in mods)
                if not sig and not feat:
                    continue
                r = InteractionRecord(r.id, r.object, r.behavior, r.trial, sig, feat, r.start, r.end, r.metadata)
            out.append(r)
        return Dataset(
            info=self._info,
            objects=self._objects,
            records=out,
            modalities=self._modalities,
            properties=self._properties,
            source=self._source,
            behaviors=self._behaviors,
        )

    def context(
        self,
        behavior: str,
        modality: str,
        *,
        kind: Literal["auto", "features", "streams", "labels"] = "auto",
    ) -> ContextData:
        """One context as arrays for learning, rows in dataset order.

        Parameters
        ----------
        behavior, modality : str
            The context.
        kind : {"auto", "features", "streams", "labels"}
            ``"features"`` gives ``X``; ``"streams"`` gives the list of raw streams;
            ``"auto"`` gives features when the context has them, streams otherwise;
            ``"labels"`` gives the rows of ``"auto"`` with no arrays loaded.
        """
        if kind not in ("auto", "features", "streams", "labels"):
            raise InvalidOptionError("kind", kind, ("auto", "features", "streams", "labels"))
        index, key = self._index, self._known_context(behavior, modality)
        feat_rows = [self._records[i] for i in index.features.get(key, ())]
        sig_rows = [self._records[i] for i in index.signals.get(key, ())]
        labels_only = kind == "labels"
        if kind in ("auto", "labels"):
            kind = "features" if feat_rows else "streams"
        rows = feat_rows if kind == "features" else sig_rows
        if not rows:
            raise SensorimotorError(f"context {behavior}/{modality} has no {kind} in dataset {self._info.name!r}")
        X = None
        streams = None
        if labels_only:
            pass
        elif kind == "features":
            table = self._source.load_features(behavior, modality)
            X = np.stack([table[r.id] for r in rows]) if rows else np.empty((0, 0))
        else:
            streams = list(LazyStreams(self._source, [r.id for r in rows], modality))
        return ContextData(
            behavior=behavior,
            modality=modality,
            ids=np.array([r.id for r in rows], dtype=object),
            objects=np.array([r.object for r in rows], dtype=object),
            categories=np.array([self._objects[r.object].category for r in rows], dtype=object),
            trials=np.array([r.trial for r in rows], dtype=np.int64),
            X=X,
            streams=streams,
        )

    def streams(self, behavior: str, modality: str) -> LazyStreams:
        """The context's streams in the rows' order of ``context(behavior, modality, kind="streams")``, read lazily.

        Unlike :meth:`context`, nothing is read until a stream is indexed, and nothing is
        kept: featurising a context one stream at a time this way needs memory for one
        stream, not for the context (:func:`~sensorimotor.tasks.context_models.context_features`).
        """
        key = self._known_context(behavior, modality)
        return LazyStreams(self._source, [self._records[i].id for i in self._index.signals.get(key, ())], modality)

    def _known_context(self, behavior: str, modality: str) -> Context:
        """``(behavior, modality)``, or an :class:`InvalidOptionError` listing the contexts when it has no rows."""
        if (behavior, modality) not in self._index.contexts:
            raise InvalidOptionError("context", f"{behavior}/{modality}", [f"{b}/{m}" for b, m in self.contexts()])
        return (behavior, modality)

    def property_values(self, name: str) -> dict[str, float | str | tuple[str, ...]]:
        """One property of every object that has it: numbers as floats (in the spec's unit)."""
        if name not in self._properties:
            raise InvalidOptionError("property", name, sorted(self._properties))
        out: dict[str, float | str | tuple[str, ...]] = {}
        for o in self._objects.values():
            v = o.properties.get(name)
            if v is None:
                continue
            out[o.name] = v.value if isinstance(v, Quantity) else v
        return out
