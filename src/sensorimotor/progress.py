"""Progress bars that are quiet when asked and sane when output is not a terminal."""

from __future__ import annotations

import sys
from collections.abc import Iterable, Iterator
from typing import TypeVar

from tqdm import tqdm

T = TypeVar("T")


def progress(iterable: Iterable[T], *, total: int | None = None, desc: str = "", enabled: bool = True) -> Iterator[T]:
    """Wrap ``iterable`` in a progress bar with ETA on stderr.

    The bar is shown only when ``enabled`` and stderr is a terminal; otherwise items pass
    through untouched (no carriage-return noise in logs and CI).
    """
    show = enabled and sys.stderr.isatty()
    if not show:
        yield from iterable
        return
    yield from tqdm(iterable, total=total, desc=desc, unit="it", dynamic_ncols=True, leave=False)
