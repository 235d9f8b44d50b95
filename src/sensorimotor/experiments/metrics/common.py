"""Pieces that several experiments' metrics contracts share."""

from __future__ import annotations

from typing import TypedDict

from sensorimotor.evaluation.results import SpreadJSON


class ShapeCheck(TypedDict):
    """One of the paper's qualitative findings, ours beside it, and whether it holds."""

    fact: str
    paper: str
    ours: str
    holds: bool


__all__ = ["ShapeCheck", "SpreadJSON"]
