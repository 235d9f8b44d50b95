"""What objects a dataset holds: their categories, properties and trials per context.

``sensorimotor data objects DATASET`` prints this, so that a user can find the names other
commands want (``model recognize --object``) and see which contexts each object was explored
in. :func:`object_rows` gives the rows; :func:`rows_to_csv` and :func:`rows_to_text` render
them (JSON is :meth:`ObjectRow.to_json` of each).
"""

from __future__ import annotations

import csv
import io
from collections import Counter
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

from sensorimotor.data.dataset import Dataset
from sensorimotor.data.records import PropertyValue, Quantity
from sensorimotor.wording import printable

__all__ = ["ObjectRow", "contexts_of", "object_rows", "rows_to_csv", "rows_to_text"]


@dataclass(frozen=True)
class ObjectRow:
    """One object: its name, category, properties and trials per context.

    Attributes
    ----------
    name, category : str
    properties : tuple of (str, PropertyValue)
        In the dataset's property order.
    trials : tuple of ((str, str), int)
        ``((behaviour, modality), number of interactions)`` for every context of the dataset,
        0 where the object has none.
    """

    name: str
    category: str
    properties: tuple[tuple[str, PropertyValue], ...]
    trials: tuple[tuple[tuple[str, str], int], ...]

    @property
    def n_interactions(self) -> int:
        """Interactions with the object, over all contexts counted once per interaction."""
        return max((n for _, n in self.trials), default=0)

    def to_json(self) -> dict[str, Any]:
        """JSON-able: properties as ``{"value", "unit"}``, strings or word lists; trials by context."""
        return {
            "name": self.name,
            "category": self.category,
            "properties": {k: _json_value(v) for k, v in self.properties},
            "trials": {f"{b}/{m}": n for (b, m), n in self.trials},
        }


def _json_value(v: PropertyValue) -> Any:
    if isinstance(v, Quantity):
        return {"value": v.value, "unit": v.unit}
    return list(v) if isinstance(v, tuple) else v


def _text_value(v: PropertyValue | None) -> str:
    if v is None:
        return ""
    if isinstance(v, Quantity):
        return f"{v.value:g}"
    return " ".join(v) if isinstance(v, tuple) else v


def contexts_of(dataset: Dataset) -> list[tuple[str, str]]:
    """Every (behaviour, modality) with at least one interaction, behaviour-major."""
    present = {(r.behavior, m) for r in dataset.records for m in r.modalities}
    return [(b, m) for b in dataset.behaviors for m in dataset.modalities if (b, m) in present]


def object_rows(dataset: Dataset) -> list[ObjectRow]:
    """One row per object of the dataset, in name order (also objects without interactions)."""
    counts = Counter((r.object, r.behavior, m) for r in dataset.records for m in r.modalities)
    contexts = contexts_of(dataset)
    rows = []
    for name in sorted(dataset.objects):
        obj = dataset.objects[name]
        props = tuple((p, obj.properties[p]) for p in dataset.property_specs if p in obj.properties)
        trials = tuple(((b, m), counts.get((name, b, m), 0)) for b, m in contexts)
        rows.append(ObjectRow(name, obj.category, props, trials))
    return rows


def _header(dataset: Dataset) -> list[str]:
    props = [f"{p} [{s.unit}]" if s.unit else p for p, s in dataset.property_specs.items()]
    return [printable(h) for h in ["name", "category", *props, *(f"{b}/{m}" for b, m in contexts_of(dataset))]]


def _cells(row: ObjectRow, dataset: Dataset) -> list[str]:
    """A row's cells as text and CSV show them: names with terminal controls escaped (``printable``)."""
    props = dict(row.properties)
    return [
        printable(row.name),
        printable(row.category),
        *(printable(_text_value(props.get(p))) for p in dataset.property_specs),
        *(str(n) for _, n in row.trials),
    ]


def rows_to_csv(rows: Sequence[ObjectRow], dataset: Dataset) -> str:
    """The rows as CSV: name, category, one column per property (unit in the header), one per context."""
    buf = io.StringIO()
    writer = csv.writer(buf, lineterminator="\n")
    writer.writerow(_header(dataset))
    for row in rows:
        writer.writerow(_cells(row, dataset))
    return buf.getvalue()


def rows_to_text(rows: Sequence[ObjectRow], dataset: Dataset) -> str:
    """The rows as an aligned text table; the trial columns show one count when all contexts agree."""
    props = list(dataset.property_specs)
    contexts = contexts_of(dataset)
    uniform = all(len({n for _, n in r.trials}) <= 1 for r in rows)
    head = ["name", "category", *(_header(dataset)[2 : 2 + len(props)])]
    head += ["trials per context"] if uniform else [f"{b}/{m}" for b, m in contexts]
    table = [head]
    for r in rows:
        cells = _cells(r, dataset)[: 2 + len(props)]
        cells += [str(r.n_interactions)] if uniform else [str(n) for _, n in r.trials]
        table.append(cells)
    widths = [max(len(line[j]) for line in table) for j in range(len(head))]
    lines = ["  ".join(c.ljust(w) for c, w in zip(line, widths, strict=True)).rstrip() for line in table]
    total = f"{len(rows)} objects, {len(contexts)} contexts"
    return "\n".join([*lines, total]) + "\n"
