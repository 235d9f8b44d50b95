"""MJCF text helpers shared by every scene's model builder."""

from __future__ import annotations

from collections.abc import Sequence


def mjcf_number(x: float) -> str:
    """A number as MJCF text (6 significant digits), shared by every scene's model builder."""
    return f"{x:.6g}"


def mjcf_vector(v: Sequence[float]) -> str:
    """Numbers as space-separated MJCF text."""
    return " ".join(mjcf_number(float(x)) for x in v)
