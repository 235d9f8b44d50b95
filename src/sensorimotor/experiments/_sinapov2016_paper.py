"""The paper's numbers for ``sinapov2016``, and ours checked against them.

Table 1, the insertion shares and the tree's contexts as the paper reports them, its
thresholds converted to a dataset's unit (:func:`paper_threshold`), and the claims of the
paper next to a run's metrics (:func:`shape_checks`: ``results.json``'s ``shape_checks``).
"""

from __future__ import annotations

import numpy as np

from sensorimotor.experiments.metrics.sinapov2016 import ShapeCheck, Sinapov2016Metrics

#: The paper's thresholds (value, unit) and Table 1 (percent: k-NN, SVM, decision tree).
PAPER_THRESHOLDS = {"weight": (50.0, "g"), "width": (15.0, "mm"), "height": (50.0, "mm")}
PAPER_TABLE1 = {
    "weight": {"knn": 89.48, "svm": 92.42, "tree": 96.67},
    "width": {"knn": 78.82, "svm": 82.49, "tree": 91.70},
    "height": {"knn": 86.44, "svm": 90.18, "tree": 98.42},
}
#: Share of insertion tasks with |error| <= 1 (percent, Fig. 6 / text).
PAPER_INSERTION_WITHIN_ONE = {"weight": 88.0, "width": 70.0, "height": 73.0}
#: The tree's contexts the paper names.
PAPER_TREE_CONTEXTS = {
    "weight": "hold-haptic at the root (~75% of decisions), also lift and lower",
    "width": "grasp-fingers only",
}
#: Unit conversions to the paper's units (grams, millimetres).
_TO_PAPER_UNIT = {
    "g": ("g", 1.0),
    "kg": ("g", 1000.0),
    "oz": ("g", 28.349523125),
    "lb": ("g", 453.59237),
    "mm": ("mm", 1.0),
    "cm": ("mm", 10.0),
    "m": ("mm", 1000.0),
    "in": ("mm", 25.4),
}


def paper_threshold(concept: str, unit: str | None) -> float | None:
    """The paper's threshold of ``concept`` in ``unit`` (None when the paper has none or the unit is unknown)."""
    if concept not in PAPER_THRESHOLDS or unit not in _TO_PAPER_UNIT:
        return None
    value, paper_unit = PAPER_THRESHOLDS[concept]
    base, factor = _TO_PAPER_UNIT[unit]
    return value / factor if base == paper_unit else None


def shape_checks(metrics: Sinapov2016Metrics) -> list[ShapeCheck]:
    """The paper's claims next to ours (percent)."""
    out: list[ShapeCheck] = []
    rec = metrics["order_recognition"]
    for c, row in rec.items():
        if c in PAPER_TABLE1 and "tree" in row:
            out.append(
                {
                    "fact": f"{c}: decision tree recognises orders at the paper's level (>= 95%)",
                    "paper": f"{PAPER_TABLE1[c]['tree']:.2f}",
                    "ours": f"{100 * row['tree']:.2f}",
                    "holds": 100 * row["tree"] >= 95.0,
                }
            )
        best = max(row, key=lambda n: row[n])
        out.append(
            {
                "fact": f"{c}: the decision tree is the best classifier",
                "paper": "tree",
                "ours": f"{best} ({100 * row[best]:.1f})",
                "holds": row["tree"] >= row[best] - 1e-12,
            }
        )
    for c, share in metrics["insertion_within_one"].items():
        if c in PAPER_INSERTION_WITHIN_ONE:
            out.append(
                {
                    "fact": f"{c}: insertion |error| <= 1",
                    "paper": f"{PAPER_INSERTION_WITHIN_ONE[c]:.0f}",
                    "ours": f"{100 * share:.1f}",
                    "holds": 100 * share >= PAPER_INSERTION_WITHIN_ONE[c] - 3.0,
                }
            )
    for c, rows in metrics["threshold_sweep"].items():
        means = [r["accuracy"]["mean"] for r in rows]
        finite = [m for m in means if m is not None and np.isfinite(m)]
        if len(finite) >= 2:
            out.append(
                {
                    "fact": f"{c}: accuracy grows with the threshold, above chance at 0",
                    "paper": "rising (Fig. 5)",
                    "ours": f"{100 * finite[0]:.1f} -> {100 * finite[-1]:.1f}",
                    "holds": finite[-1] > finite[0] and finite[0] > 0.5,
                }
            )
    return out


__all__ = [
    "PAPER_INSERTION_WITHIN_ONE",
    "PAPER_TABLE1",
    "PAPER_THRESHOLDS",
    "PAPER_TREE_CONTEXTS",
    "paper_threshold",
    "shape_checks",
]
