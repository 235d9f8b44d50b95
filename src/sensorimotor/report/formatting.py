"""How numbers are written in the report: percentages, mean ± std, missing values.

Every section module formats through these, so a spread looks the same on every page.
A *spread* is the JSON form of :class:`~sensorimotor.evaluation.results.Spread`:
``{"mean": ..., "std": ..., "values": [...]}``, with a missing mean written as ``None``.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from typing import Any

#: What a value the run does not have is shown as.
MISSING = "—"


def percent(spread: Mapping[str, Any] | None) -> tuple[float, float]:
    """Mean and std of a fraction spread, in percent; NaN, NaN when it is missing.

    Parameters
    ----------
    spread : mapping or None
        ``{mean, std, ...}`` of a fraction in [0, 1]; a ``None`` std counts as 0.

    Returns
    -------
    tuple of float
        ``(100 * mean, 100 * std)``.
    """
    if not spread or spread.get("mean") is None:
        return float("nan"), float("nan")
    return 100 * float(spread["mean"]), 100 * float(spread["std"] or 0.0)


def plus_minus(spread: Mapping[str, Any] | None) -> str:
    """A fraction spread as ``"mean ± std"`` in percent with one decimal, or :data:`MISSING`."""
    m, s = percent(spread)
    return MISSING if math.isnan(m) else f"{m:.1f} ± {s:.1f}"


def percent_cell(value: Mapping[str, Any] | float | None) -> str:
    """A spread as :func:`plus_minus`, a plain fraction as a percentage with one decimal."""
    if isinstance(value, Mapping):
        return plus_minus(value)
    if value is None or not math.isfinite(float(value)):
        return MISSING
    return f"{100 * float(value):.1f}"


def scaled(value: Any, fmt: str = "{:.1f}", scale: float = 100.0) -> str:
    """``fmt`` of ``scale * value`` (a percentage by default), or :data:`MISSING` for None or NaN."""
    if value is None or (isinstance(value, float) and not math.isfinite(value)):
        return MISSING
    return fmt.format(scale * float(value))


def fixed(value: Any, digits: int = 3) -> str:
    """A number with ``digits`` decimals, or ``"n/a"`` for None or a non-finite float."""
    if value is None or (isinstance(value, float) and not math.isfinite(value)):
        return "n/a"
    return f"{float(value):.{digits}f}"


def format_cell(value: Any) -> str:
    """A table cell as the page writes it: floats with two decimals, anything else as ``str``."""
    if isinstance(value, float):
        return f"{value:.2f}"
    return str(value)


def text_table(caption: str, header: Sequence[str], rows: Sequence[Sequence[Any]]) -> str:
    """A table as aligned plain text for a terminal: its caption, then the header and rows in columns.

    The first column is aligned left, the others right (numbers), as the page does.
    """
    n = len(header)
    cells = [[str(h) for h in header]] + [[format_cell(c) for c in r][:n] + [""] * (n - len(r)) for r in rows]
    widths = [max(len(r[j]) for r in cells) for j in range(n)]

    def line(r: Sequence[str]) -> str:
        return "  ".join(c.ljust(w) if j == 0 else c.rjust(w) for j, (c, w) in enumerate(zip(r, widths, strict=True)))

    head, *body = (line(r).rstrip() for r in cells)
    return "\n".join([caption, head, "  ".join("-" * w for w in widths), *body])


def yes_no(flag: Any) -> str:
    """``"yes"`` or ``"no"``."""
    return "yes" if flag else "no"


__all__ = [
    "MISSING",
    "fixed",
    "format_cell",
    "percent",
    "percent_cell",
    "plus_minus",
    "scaled",
    "text_table",
    "yes_no",
]
