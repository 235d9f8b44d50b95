"""Every plot of the package: matplotlib (Agg), returned as PNG bytes."""

from __future__ import annotations

import io
from collections.abc import Mapping, Sequence

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt
import numpy as np


def _png(fig: plt.Figure) -> bytes:
    buf = io.BytesIO()
    fig.savefig(buf, format="png", dpi=110, bbox_inches="tight")
    plt.close(fig)
    return buf.getvalue()


def bars_with_reference(
    labels: Sequence[str],
    ours: Sequence[float],
    ours_std: Sequence[float],
    *,
    reference: Mapping[str, float] | None = None,
    reference_label: str = "paper",
    ours_label: str = "ours",
    ylabel: str = "accuracy (%)",
    title: str = "",
    chance: float | None = None,
) -> bytes:
    """Grouped bars: our mean ± std per label, and the reference value beside it when known."""
    x = np.arange(len(labels))
    width = 0.38 if reference else 0.6
    fig, ax = plt.subplots(figsize=(max(5.0, 0.7 * len(labels) + 2), 3.6))
    ax.bar(
        x - (width / 2 if reference else 0), ours, width, yerr=ours_std, capsize=3, label=ours_label, color="#3b6ea8"
    )
    if reference:
        ref = [reference.get(lab, np.nan) for lab in labels]
        ax.bar(x + width / 2, ref, width, label=reference_label, color="#c8873a")
    if chance is not None:
        ax.axhline(chance, color="gray", lw=1, ls="--", label="chance")
    ax.set_xticks(x, labels, rotation=30, ha="right")
    ax.set_ylabel(ylabel)
    ax.set_ylim(0, 100)
    ax.set_title(title)
    ax.legend(loc="lower right", fontsize=8)
    ax.grid(axis="y", alpha=0.3)
    return _png(fig)


def heatmap(
    rows: Sequence[str],
    cols: Sequence[str],
    values: np.ndarray,
    *,
    title: str = "",
    fmt: str = "{:.0f}",
    cmap: str = "viridis",
) -> bytes:
    """A labelled matrix of values (NaN cells blank), each cell annotated."""
    values = np.asarray(values, dtype=float)
    fig, ax = plt.subplots(figsize=(1.0 * len(cols) + 2.5, 0.45 * len(rows) + 1.5))
    im = ax.imshow(values, cmap=cmap, aspect="auto")
    ax.set_xticks(range(len(cols)), cols, rotation=30, ha="right")
    ax.set_yticks(range(len(rows)), rows)
    finite = values[np.isfinite(values)]
    mid = (finite.max() + finite.min()) / 2 if finite.size else 0
    for i in range(len(rows)):
        for j in range(len(cols)):
            if np.isfinite(values[i, j]):
                ax.text(
                    j,
                    i,
                    fmt.format(values[i, j]),
                    ha="center",
                    va="center",
                    fontsize=8,
                    color="white" if values[i, j] < mid else "black",
                )
    fig.colorbar(im, ax=ax, fraction=0.05)
    ax.set_title(title)
    return _png(fig)
