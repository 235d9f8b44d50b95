"""Consistency checks shared by in-memory datasets and the store's writer.

:class:`SchemaBuilder` keeps the modality and property specs of a dataset under
construction: it infers a spec from the first record that uses a new modality or
property and checks every later record against it, so a dataset's arrays always agree
with its schema. A modality's feature vectors have one length per context: behaviours may
differ (see :meth:`SchemaBuilder._feature_spec`), the trials of one context may not.
"""

from __future__ import annotations

from collections.abc import Iterable, Mapping

import numpy as np

from sensorimotor.data.records import (
    Interaction,
    ModalitySpec,
    ObjectInfo,
    PropertySpec,
    Quantity,
    check_name,
)
from sensorimotor.errors import DataFormatError


def _property_type(value: object) -> str:
    if isinstance(value, Quantity):
        return "number"
    if isinstance(value, str):
        return "string"
    return "words"


class SchemaBuilder:
    """Accumulates and enforces modality and property specs."""

    def __init__(
        self,
        *,
        modalities: Mapping[str, ModalitySpec] | None = None,
        properties: Mapping[str, PropertySpec] | None = None,
    ) -> None:
        self.modalities: dict[str, ModalitySpec] = dict(modalities or {})
        self.properties: dict[str, PropertySpec] = dict(properties or {})
        # Modalities whose feature dimension this builder inferred, with the behaviours seen
        # so far: their behaviours may each have their own number of features.
        self._inferred: dict[str, list[str]] = {}

    # -- objects ---------------------------------------------------------------------
    def add_objects(self, objects: Iterable[ObjectInfo], existing: Mapping[str, ObjectInfo]) -> dict[str, ObjectInfo]:
        """Check new objects against the property specs; return existing + new by name."""
        out = dict(existing)
        for o in objects:
            if o.name in out:
                raise DataFormatError(None, f"object {o.name!r}", "expected unique object names, found a duplicate")
            for k, v in o.properties.items():
                check_name("property", k)
                kind = _property_type(v)
                spec = self.properties.get(k)
                if spec is None:
                    spec = PropertySpec(k, kind, v.unit if isinstance(v, Quantity) else None)  # type: ignore[arg-type]
                    self.properties[k] = spec
                if spec.type != kind:
                    raise DataFormatError(
                        None, f"object {o.name!r}, property {k!r}", f"expected a {spec.type} value, got a {kind}"
                    )
                if isinstance(v, Quantity):
                    if v.unit != spec.unit:
                        raise DataFormatError(
                            None,
                            f"object {o.name!r}, property {k!r}",
                            f"expected unit {spec.unit!r}, got {v.unit!r}",
                        )
                    if not np.isfinite(v.value):
                        raise DataFormatError(None, f"object {o.name!r}, property {k!r}", "expected a finite number")
            out[o.name] = o
        return out

    # -- interactions ----------------------------------------------------------------
    def check_interaction(self, it: Interaction, objects: Mapping[str, ObjectInfo], seen_ids: set[str]) -> None:
        """Raise unless ``it`` is consistent with the objects, the ids seen so far and the specs."""
        where = f"interaction {it.id!r}"
        if it.id in seen_ids:
            raise DataFormatError(None, where, "expected unique interaction ids, found a duplicate")
        if it.object not in objects:
            raise DataFormatError(None, where, f"object {it.object!r} is not among the dataset's objects")
        for m, s in it.signals.items():
            spec = self.modalities.get(m)
            if spec is None or not spec.has_stream:
                base = spec or ModalitySpec(m)
                spec = ModalitySpec(
                    m, s.rate, s.channels, s.units, base.dimension, base.description, base.allow_nan, base.dimensions
                )
                self.modalities[m] = spec
            if s.channels != spec.channels:
                raise DataFormatError(
                    None,
                    f"{where}, modality {m!r}",
                    f"expected channels {list(spec.channels or ())}, got {list(s.channels)}",
                )
            if spec.rate is not None and abs(s.rate - spec.rate) > 1e-9 * spec.rate:
                raise DataFormatError(
                    None, f"{where}, modality {m!r}", f"expected rate {spec.rate} Hz, got {s.rate} Hz"
                )
            if s.units != spec.units:
                raise DataFormatError(
                    None, f"{where}, modality {m!r}", f"expected units {list(spec.units or ())}, got {list(s.units)}"
                )
            if not spec.allow_nan and np.issubdtype(s.samples.dtype, np.floating) and not np.isfinite(s.samples).all():
                raise DataFormatError(None, f"{where}, modality {m!r}", "expected finite samples, found NaN or inf")
        for m, v in it.features.items():
            spec = self._feature_spec(m, it.behavior, int(v.shape[0]), f"{where}, modality {m!r}")
            if not spec.allow_nan and not np.isfinite(v).all():
                raise DataFormatError(None, f"{where}, modality {m!r}", "expected finite features, found NaN or inf")
        seen_ids.add(it.id)

    def _feature_spec(self, modality: str, behavior: str, width: int, where: str) -> ModalitySpec:
        """The spec of ``modality`` once a ``width``-long vector of ``behavior`` is checked against it.

        Each context's first vector fixes its length where the spec does not: in a modality
        whose dimension this builder inferred, or one that already has per-behaviour
        dimensions, a new behaviour may have its own. A single dimension given to the
        builder (declared, or read from a stored schema) holds for every behaviour.
        """
        spec = self.modalities.get(modality)
        if spec is None or not spec.has_features:
            base = spec or ModalitySpec(modality)
            spec = ModalitySpec(modality, base.rate, base.channels, base.units, width, base.description, base.allow_nan)
            self.modalities[modality] = spec
            self._inferred[modality] = [behavior]
            return spec
        known = self._inferred.get(modality)
        expected = spec.feature_dimension(behavior)
        if known is not None and behavior not in known:
            known.append(behavior)
            if expected != width:
                spec = spec.with_feature_dimension(behavior, width, known=known[:-1])
                self.modalities[modality] = spec
                return spec
        elif expected is None:
            spec = spec.with_feature_dimension(behavior, width)
            self.modalities[modality] = spec
            return spec
        if width != expected:
            detail = f" for behaviour {behavior!r}" if spec.per_behavior_dimensions else ""
            raise DataFormatError(None, where, f"expected {expected} features{detail}, got {width}")
        return spec
