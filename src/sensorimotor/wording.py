"""How counted things are written in every message and table: ``1 channel``, ``2 channels``."""

from __future__ import annotations

_PLURALS = {"category": "categories", "property": "properties", "modality": "modalities"}


def plural(n: int, word: str) -> str:
    """``1 object``, ``2 objects``, ``2 categories``."""
    return f"{n} {word}" if n == 1 else f"{n} {_PLURALS.get(word, word + 's')}"


__all__ = ["plural"]
