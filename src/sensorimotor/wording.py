"""How words reach a person: counted things (``1 channel``, ``2 channels``), and names made safe for a terminal."""

from __future__ import annotations

import unicodedata


def plural(n: int, word: str) -> str:
    """``1 object``, ``2 objects``, ``2 categories``, ``3 hidden entries``."""
    if n == 1:
        return f"{n} {word}"
    many = word[:-1] + "ies" if word.endswith("y") and word[-2:-1] not in "aeiou" else word + "s"
    return f"{n} {many}"


#: Unicode categories a terminal may act on rather than show: controls (ESC, BEL, CR, ...),
#: format characters (bidirectional overrides) and line/paragraph separators.
_UNSAFE = frozenset({"Cc", "Cf", "Zl", "Zp"})


def printable(text: str) -> str:
    r"""``text`` with every character a terminal would act on written as an escape (``\x1b``, ``\u2028``).

    Names come from users' data: ``ESC]0;...BEL`` would retitle the window and ``ESC[2J`` clear
    the screen. Everything else, every other script included, is kept as it is.

    Examples
    --------
    >>> printable("cup\x1b[2J")
    'cup\\x1b[2J'
    >>> printable("tasse_à_café")
    'tasse_à_café'
    """
    if text.isprintable():
        return text
    return "".join(
        (f"\\x{ord(ch):02x}" if ord(ch) < 256 else f"\\u{ord(ch):04x}") if unicodedata.category(ch) in _UNSAFE else ch
        for ch in text
    )


__all__ = ["plural", "printable"]
