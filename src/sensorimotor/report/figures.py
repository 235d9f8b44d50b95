"""Every plot of the package: matplotlib (Agg), returned as PNG bytes."""

from __future__ import annotations

import functools
import io
from collections.abc import Callable, Mapping, Sequence
from typing import TYPE_CHECKING, Any, ParamSpec, TypeVar

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt
import numpy as np
from matplotlib.ticker import MaxNLocator

from sensorimotor.data.records import Interaction
from sensorimotor.errors import SensorimotorError

if TYPE_CHECKING:
    from sensorimotor.fusion.calibration import ReliabilityRecord

P = ParamSpec("P")
R = TypeVar("R")


def plain_text(fn: Callable[P, R]) -> Callable[P, R]:
    """Draw every text of the figure ``fn`` makes as it is written, never as mathtext.

    Names come from users' data: an object called ``mug_$5_or_$10`` would otherwise be parsed
    as TeX and stop the report with a ``ParseSyntaxException``. The setting holds only while
    ``fn`` runs (a user's own matplotlib keeps its own).
    """

    @functools.wraps(fn)
    def drawn(*args: P.args, **kwargs: P.kwargs) -> R:
        with plt.rc_context({"text.parse_math": False}):
            return fn(*args, **kwargs)

    return drawn


def figure_png(fig: plt.Figure) -> bytes:
    """The figure as PNG bytes (110 dpi, tight bounding box); the figure is closed."""
    buf = io.BytesIO()
    fig.savefig(buf, format="png", dpi=110, bbox_inches="tight")
    plt.close(fig)
    return buf.getvalue()


@plain_text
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
    ylim: tuple[float, float] | None = (0, 100),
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
    if ylim is not None:
        ax.set_ylim(*ylim)
    ax.set_title(title)
    # Below the axes, not over the bars.
    ax.legend(loc="upper center", bbox_to_anchor=(0.5, -0.28), ncol=3, fontsize=8, frameon=False)
    ax.grid(axis="y", alpha=0.3)
    return figure_png(fig)


#: Largest row or column count whose heatmap cells are annotated.
HEATMAP_ANNOTATE_MAX = 30


def color_limits(values: np.ndarray, *, vmax: float | None = None) -> tuple[float, float]:
    """The colour scale of :func:`heatmap`: the finite values' range, capped at ``vmax``, at least one unit wide.

    Returns
    -------
    (low, high) : tuple of float
    """
    finite = np.asarray(values, dtype=float)
    finite = finite[np.isfinite(finite)]
    hi = vmax if vmax is not None else (float(finite.max()) if finite.size else 1.0)
    lo = min(float(finite.min()), hi) if finite.size else hi - 1.0
    return (hi - 1.0 if lo >= hi else lo), hi


@plain_text
def heatmap(
    rows: Sequence[str],
    cols: Sequence[str],
    values: np.ndarray,
    *,
    title: str = "",
    fmt: str = "{:.0f}",
    cmap: str = "viridis",
    vmax: float | None = None,
) -> bytes:
    """A labelled matrix of values (NaN cells blank), each cell annotated.

    Past :data:`HEATMAP_ANNOTATE_MAX` rows or columns (a 100-object pair table), the figure
    stops growing, the cells are not annotated and the tick labels shrink. ``vmax`` caps the
    colour scale (100 for a percentage); where every value is the same the scale spans one
    unit below it, not matplotlib's ±10% (a colour bar of accuracies to 110%).
    """
    values = np.asarray(values, dtype=float)
    finite = values[np.isfinite(values)]
    lo, hi = color_limits(values, vmax=vmax)
    big = max(len(rows), len(cols)) > HEATMAP_ANNOTATE_MAX
    width, height = 1.0 * len(cols) + 2.5, 0.45 * len(rows) + 1.5
    if big:
        width, height = min(width, 16.0), min(height, 14.0)
    fig, ax = plt.subplots(figsize=(width, height))
    im = ax.imshow(values, cmap=cmap, aspect="auto", vmin=lo, vmax=hi)
    tick: dict[str, Any] = {"fontsize": 5} if big else {}
    ax.set_xticks(range(len(cols)), cols, rotation=90 if big else 30, ha="center" if big else "right", **tick)
    ax.set_yticks(range(len(rows)), rows, **tick)
    mid = (finite.max() + finite.min()) / 2 if finite.size else 0
    for i in range(len(rows)) if not big else ():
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
    return figure_png(fig)


@plain_text
def lines(
    x: Sequence[float],
    series: Mapping[str, tuple[Sequence[float], Sequence[float] | None]],
    *,
    xlabel: str,
    ylabel: str = "accuracy (%)",
    title: str = "",
    reference: Mapping[str, tuple[Sequence[float], Sequence[float]]] | None = None,
    chance: Sequence[float] | float | None = None,
    ylim: tuple[float | None, float | None] | None = (0, 100),
) -> bytes:
    """Lines of mean ± std over ``x`` per series; reference points (x, y) as markers.

    Each series has its own marker and dash pattern, so series that coincide stay told apart
    (identical policies); integer ``x`` (behaviours, objects) gets integer ticks only; a line
    at the top of ``ylim`` (100%) is drawn over the frame, not hidden under it; a chance given
    per point is marked at those points, not joined by a straight line between them.
    """
    fig, ax = plt.subplots(figsize=(5.6, 3.6))
    for i, (label, (mean, std)) in enumerate(series.items()):
        ax.errorbar(x, mean, yerr=std, marker=_MARKERS[i % len(_MARKERS)], ms=4, capsize=2, lw=1.3,
                    ls=_DASHES[i % len(_DASHES)], label=label, clip_on=False, zorder=3)  # fmt: skip
    for label, (rx, ry) in (reference or {}).items():
        ax.plot(rx, ry, ls="none", marker="*", ms=11, color="#c8873a", label=label, clip_on=False, zorder=4)
    if chance is not None and np.ndim(chance) == 0:
        ax.axhline(float(chance), color="gray", lw=1, ls="--", label="chance")  # type: ignore[arg-type]
    elif chance is not None:
        # Chance known at these points only: marked there, not joined by a line it does not follow.
        ax.plot(x, chance, ls="none", marker="_", ms=12, mew=1.5, color="gray", label="chance")
    ax.set_xlabel(xlabel)
    ax.set_ylabel(ylabel)
    if len(x) and np.allclose(np.asarray(x, dtype=float), np.round(np.asarray(x, dtype=float))):
        ax.xaxis.set_major_locator(MaxNLocator(integer=True))
    if ylim is not None:
        ax.set_ylim(*ylim)
    ax.set_title(title)
    ax.grid(alpha=0.3)
    ax.legend(fontsize=7, loc="best")
    return figure_png(fig)


#: Markers and dash patterns of successive series (:func:`lines`), so coinciding ones differ.
_MARKERS = ("o", "s", "^", "D", "v", "P", "X")
_DASHES = ("-", "--", "-.", ":", (0, (5, 1)), (0, (3, 1, 1, 1, 1, 1)))


@plain_text
def scatter_with_fit(
    groups: Mapping[str, tuple[Sequence[float], Sequence[float]]],
    *,
    slope: float,
    intercept: float,
    r: float,
    xlabel: str,
    ylabel: str,
    title: str = "",
) -> bytes:
    """Scatter of (x, y) points per group with one fitted line and its r."""
    fig, ax = plt.subplots(figsize=(5.2, 3.8))
    xs: list[float] = []
    for label, (x, y) in groups.items():
        ax.scatter(x, y, s=22, label=label)
        xs += list(x)
    if xs and np.isfinite(slope):
        grid = np.linspace(min(xs), max(xs), 20)
        ax.plot(grid, slope * grid + intercept, color="black", lw=1, label=f"fit, r = {r:.2f}")
    ax.set_xlabel(xlabel)
    ax.set_ylabel(ylabel)
    ax.set_title(title)
    ax.grid(alpha=0.3)
    ax.legend(fontsize=7)
    return figure_png(fig)


@plain_text
def pca_scatter(
    real: np.ndarray,
    real_labels: Sequence[str],
    projected: np.ndarray,
    projected_labels: Sequence[str],
    *,
    title: str = "",
) -> bytes:
    """Two panels of 2-D points coloured by label: real features and projected ones, on the same axes."""
    labels = sorted(set(real_labels) | set(projected_labels))
    colours = {lab: plt.get_cmap("tab10")(i % 10) for i, lab in enumerate(labels)}
    fig, axes = plt.subplots(1, 2, figsize=(9.0, 3.8), sharex=True, sharey=True)
    for ax, pts, labs, name in (
        (axes[0], real, real_labels, "ground truth"),
        (axes[1], projected, projected_labels, "projected"),
    ):
        pts = np.asarray(pts)
        for lab in labels:
            sel = np.array([x == lab for x in labs])
            if sel.any():
                ax.scatter(pts[sel, 0], pts[sel, 1], s=14, color=colours[lab], label=lab)
        ax.set_title(name)
        ax.grid(alpha=0.3)
    axes[1].legend(fontsize=7, loc="best")
    fig.suptitle(title)
    return figure_png(fig)


#: Streams sampled at least this fast are drawn as sound: a waveform and a spectrogram.
AUDIO_MIN_RATE = 4000.0
#: Streams come first in this order (the rest alphabetically), sound last.
_STREAM_ORDER = ("torque", "position", "ft.wrist", "fingers", "haptic", "proprioception")


def _stream_label(modality: str, units: Sequence[str]) -> str:
    distinct = sorted(set(units))
    return f"{modality} ({distinct[0]})" if len(distinct) == 1 and distinct[0] else modality


def _audio_scale(samples: np.ndarray) -> tuple[np.ndarray, str]:
    """Samples in [-1, 1] where the dtype tells the full scale (integer PCM)."""
    if np.issubdtype(samples.dtype, np.integer):
        return samples.astype(np.float64) / float(-np.iinfo(samples.dtype).min), "amplitude (full scale)"
    return samples.astype(np.float64), "amplitude"


@plain_text
def plot_interaction(interaction: Interaction, *, max_points: int = 20000) -> bytes:
    """Every stream of one interaction, like Figs. 4, 6 and 7 of Sinapov et al. (2011).

    Each slow stream (joint torques, positions, forces...) is a line plot with one line
    per channel; each sound stream (sampled at :data:`AUDIO_MIN_RATE` Hz or faster) is a
    waveform (its envelope) and a spectrogram in dB. All panels share the time axis.

    Parameters
    ----------
    interaction : Interaction
        Its signals are drawn; feature vectors are not.
    max_points : int
        Longer slow streams are thinned to about this many points per line.

    Returns
    -------
    bytes
        A PNG image.

    Raises
    ------
    SensorimotorError
        If the interaction has no signals.
    """
    from scipy.signal import spectrogram

    signals = dict(interaction.signals)
    if not signals:
        raise SensorimotorError(f"interaction {interaction.id!r} has no streams to plot (only feature vectors)")
    audio = sorted(m for m, s in signals.items() if s.rate >= AUDIO_MIN_RATE)
    rank = {m: i for i, m in enumerate(_STREAM_ORDER)}
    slow = sorted((m for m in signals if m not in audio), key=lambda m: (rank.get(m, len(rank)), m))
    heights = [1.0] * len(slow) + [0.7, 1.0] * len(audio)
    fig, axes = plt.subplots(
        len(heights),
        1,
        figsize=(9.0, 0.4 + 2.1 * sum(heights)),
        sharex=True,
        squeeze=False,
        gridspec_kw={"height_ratios": heights},
    )
    panels = iter(axes[:, 0])
    for m in slow:
        s = signals[m]
        ax = next(panels)
        step = max(1, s.n_timepoints // max_points)
        t = np.arange(0, s.n_timepoints, step) / s.rate
        for c, name in enumerate(s.channels):
            ax.plot(t, s.samples[::step, c], lw=0.8, label=name)
        ax.set_ylabel(_stream_label(m, s.units))
        ax.grid(alpha=0.3)
        if 1 < s.n_channels <= 12:
            # Outside the axes, so that every panel keeps the same width and time scale.
            ax.legend(loc="upper left", bbox_to_anchor=(1.005, 1.0), fontsize=7, frameon=False)
    for m in audio:
        s = signals[m]
        x, ylabel = _audio_scale(s.samples[:, 0])
        ax = next(panels)
        # The envelope (min and max per block) shows a long recording as the eye sees it,
        # without drawing every sample.
        block = max(1, x.size // 2000)
        n = (x.size // block) * block
        if n:
            blocks = x[:n].reshape(-1, block)
            t = (np.arange(blocks.shape[0]) * block + block / 2) / s.rate
            ax.fill_between(t, blocks.min(axis=1), blocks.max(axis=1), color="#3b6ea8", lw=0.3)
        ax.set_ylabel(f"{m}\n{ylabel}")
        # Zoom to the clip's own peak (shown in the label) so quiet sounds stay visible.
        peak = float(np.abs(x).max()) if x.size else 0.0
        if peak > 0:
            ax.set_ylim(-1.1 * peak, 1.1 * peak)
            ax.set_ylabel(f"{m}\n{ylabel}\npeak {peak:.3g}")
        ax.grid(alpha=0.3)
        ax = next(panels)
        nperseg = int(min(1024, max(16, x.size)))
        if x.size >= nperseg:
            f, t, sxx = spectrogram(x, fs=s.rate, nperseg=nperseg, noverlap=nperseg // 2)
            db = 10.0 * np.log10(sxx + 1e-20)
            top = float(db.max())
            mesh = ax.pcolormesh(
                t, f / 1000.0, db, shading="auto", cmap="magma", vmin=top - 90.0, vmax=top, rasterized=True
            )
            fig.colorbar(mesh, cax=ax.inset_axes((1.01, 0.0, 0.015, 1.0)), label="dB")
        ax.set_ylabel(f"{m}\nfrequency (kHz)")
    axes[-1, 0].set_xlabel("time (s)")
    axes[0, 0].set_title(
        f"{interaction.id}: object {interaction.object}, behaviour {interaction.behavior}, trial {interaction.trial}",
        fontsize=10,
    )
    return figure_png(fig)


@plain_text
def embedding_3d(points: np.ndarray, labels: Sequence[int], *, title: str = "") -> bytes:
    """Fig. 6: the 3-D Isomap embedding, no-fit segments grey, fit segments red (drawn on top)."""
    pts = np.asarray(points, dtype=float)
    lab = np.asarray(labels)
    fig = plt.figure(figsize=(9.5, 4.2))
    ax = fig.add_subplot(1, 2, 1, projection="3d")
    for value, colour, name, size in ((0, "#9a9a9a", "no fit", 5), (1, "#d62728", "fit", 12)):
        sel = lab == value
        ax.scatter(pts[sel, 0], pts[sel, 1], pts[sel, 2], s=size, color=colour, label=f"{name} ({int(sel.sum())})")
    ax.set_xlabel("1")
    ax.set_ylabel("2")
    ax.set_zlabel("3")
    ax.legend(fontsize=7, loc="upper left")
    ax.set_title(title, fontsize=9)
    # The same points seen along the first axis (dimensions 2 and 3), where 3-D plots hide depth.
    ax2 = fig.add_subplot(1, 2, 2)
    for value, colour, size in ((0, "#9a9a9a", 5), (1, "#d62728", 12)):
        sel = lab == value
        ax2.scatter(pts[sel, 1], pts[sel, 2], s=size, color=colour)
    ax2.set_xlabel("dimension 2")
    ax2.set_ylabel("dimension 3")
    ax2.grid(alpha=0.3)
    return figure_png(fig)


@plain_text
def stream_traces(traces: Sequence[Mapping[str, Any]], *, threshold: float, title: str = "") -> bytes:
    """The streaming detector's score along a few held-out trials, the entry and the threshold."""
    n = max(len(traces), 1)
    fig, axes = plt.subplots(n, 1, figsize=(7.5, 1.6 * n + 0.6), sharex=True, squeeze=False)
    for ax, tr in zip(axes[:, 0], traces, strict=False):
        ax.plot(tr["times"], tr["scores"], lw=1.2, color="#3b6ea8")
        ax.axhline(threshold, color="gray", lw=1, ls="--")
        if tr["entry_time"] is not None:
            ax.axvline(float(tr["entry_time"]), color="#d62728", lw=1.2)
        ax.set_ylabel("P(fit)", fontsize=8)
        ax.set_title(f"{tr['trial']}" + ("" if tr["entry_time"] is not None else " (no entry)"), fontsize=8)
        ax.grid(alpha=0.3)
    axes[-1, 0].set_xlabel("time (s): score available at the window's end; red: the block enters")
    fig.suptitle(title, fontsize=9)
    return figure_png(fig)


@plain_text
def operating_curve(streaming: Mapping[str, Sequence[Mapping[str, Any]]]) -> bytes:
    """False alarms per minute against the median delay, one point per threshold, one line per window."""
    fig, ax = plt.subplots(figsize=(5.6, 3.8))
    for window, rows in streaming.items():
        x = [r["false_alarms_per_min"] for r in rows]
        y = [r["median_delay"] if r["median_delay"] is not None else np.nan for r in rows]
        ax.plot(x, y, marker="o", ms=4, label=f"{window} s window")
        for r, xi, yi in zip(rows, x, y, strict=True):
            ax.annotate(f"{r['threshold']:g}", (xi, yi), fontsize=6, textcoords="offset points", xytext=(3, 3))
    ax.set_xlabel("false alarms per minute of non-fit exploration")
    ax.set_ylabel("median delay after entry (s)")
    ax.grid(alpha=0.3)
    ax.legend(fontsize=7)
    ax.set_title("streaming detector: thresholds (labels)", fontsize=9)
    return figure_png(fig)


#: Why an exploration stopped (:attr:`sensorimotor.tasks.active.Exploration.stopped`), in words.
_STOP_WORDS = {
    "confidence": "confident enough",
    "gain": "too little expected gain",
    "accuracy-gain": "no behaviour left worth its cost",
    "budget": "budget spent",
    "exhausted": "every behaviour done",
}


@plain_text
def exploration_figure(records: Sequence[Mapping[str, Any]], *, classes_shown: int = 4) -> bytes:
    """A live exploration (``explore``'s session log): the belief against the cost spent.

    Parameters
    ----------
    records : sequence of mapping
        The session log (:func:`sensorimotor.tasks.active_model.session_log`): a ``session``
        record, ``step`` records, a ``decision`` record.
    classes_shown : int
        The answers drawn: the truth and those with the highest final belief.
    """
    head = next(r for r in records if r.get("record") == "session")
    steps = [r for r in records if r.get("record") == "step"]
    decision = next(r for r in records if r.get("record") == "decision")
    beliefs = [head["prior"], *(s["posterior"] for s in steps)]
    spent = [0.0, *(float(s["spent"]) for s in steps)]
    final = beliefs[-1]
    shown = sorted(final, key=lambda c: -final[c])[:classes_shown]
    truth = head.get("truth")
    if truth in final and truth not in shown:
        shown[-1] = truth
    fig, ax = plt.subplots(figsize=(7.5, 4.0))
    for c in shown:
        style = {"linewidth": 2.5, "color": "black"} if c == truth else {"linewidth": 1.5}
        ax.step(spent, [b[c] for b in beliefs], where="post", marker="o", label=c + (" (truth)" if c == truth else ""),
                **style)  # fmt: skip
    rest = [c for c in final if c not in shown]
    if rest:  # every answer is in the figure: those not drawn one by one, as their summed belief
        ax.step(spent, [sum(b[c] for c in rest) for b in beliefs], where="post", color="grey", linewidth=1,
                linestyle=":", label=f"the other {len(rest)} answers, summed")  # fmt: skip
    threshold = (head.get("stop_rule") or {}).get("confidence")
    if threshold is not None:
        ax.axhline(float(threshold), linestyle="--", color="grey", linewidth=1, label=f"confidence {threshold:g}")
    for s in steps:
        ax.annotate(s["behavior"], (float(s["spent"]), 1.02), xycoords=("data", "axes fraction"), ha="center",
                    fontsize=8, rotation=30)  # fmt: skip
    ax.set_xlabel(f"cost spent ({head.get('cost_unit', 'cost')})")
    ax.set_ylabel(f"belief ({head.get('query')})")
    ax.set_ylim(0, 1.0)
    ax.set_xlim(left=0)
    verdict = {True: "correct", False: "wrong", None: "truth unknown"}[decision.get("correct")]
    why = _STOP_WORDS.get(str(decision["stopped"]), str(decision["stopped"]))
    ax.set_title(f"{head.get('object', '')}: {decision['answer']} ({verdict}); {why}", fontsize=10, pad=28)
    ax.legend(fontsize=8, loc="center right")
    return figure_png(fig)


@plain_text
def reliability_diagram(curves: Mapping[str, ReliabilityRecord], *, title: str = "") -> bytes:
    """Accuracy against confidence per equal-width bin, one line per curve, with the diagonal.

    Parameters
    ----------
    curves : mapping of str to ReliabilityRecord
        Per label, the bins as results store them: ``confidence`` and ``accuracy`` (None in
        an empty bin) and ``count``. A marker's area grows with its bin's rows.
    title : str
    """
    fig, ax = plt.subplots(figsize=(4.6, 4.2))
    ax.plot([0, 1], [0, 1], color="gray", lw=1, ls="--", label="calibrated")
    for label, bins in curves.items():
        triples = zip(bins["confidence"], bins["accuracy"], bins["count"], strict=True)
        pts = [(float(c), float(a), int(n)) for c, a, n in triples if c is not None and a is not None]
        if not pts:
            continue
        conf, acc, n = (np.array(v) for v in zip(*pts, strict=True))
        size = 12 + 80 * n / max(int(n.max()), 1)
        line = ax.plot(conf, acc, lw=1.2, label=str(label))[0]
        ax.scatter(conf, acc, s=size, color=line.get_color(), alpha=0.6)
    ax.set_xlim(0, 1)
    ax.set_ylim(0, 1.02)
    ax.set_xlabel("confidence of the answer")
    ax.set_ylabel("fraction right")
    ax.set_title(title)
    ax.grid(alpha=0.3)
    ax.legend(fontsize=7, loc="upper left")
    return figure_png(fig)


@plain_text
def critical_difference_diagram(
    methods: Sequence[str],
    mean_ranks: Sequence[float],
    critical_difference: float,
    groups: Sequence[Sequence[int]],
    *,
    title: str = "",
) -> bytes:
    """Demšar's critical-difference diagram: mean ranks on an axis, bars joining methods not told apart.

    Parameters
    ----------
    methods : sequence of str
    mean_ranks : sequence of float
        Each method's mean rank (1 = best), in the order of ``methods``.
    critical_difference : float
        Nemenyi's critical difference, drawn as a scale bar above the axis.
    groups : sequence of sequence of int
        Indices of methods not significantly different (each drawn as a thick bar).
    title : str
    """
    ranks = np.asarray(mean_ranks, dtype=float)
    k = len(methods)
    order = np.argsort(ranks, kind="stable")
    left = list(order[: (k + 1) // 2])  # the better half, labelled on the left
    right = list(order[(k + 1) // 2 :])[::-1]
    rows = max(len(left), len(right))
    height = 1.6 + 0.28 * rows + 0.18 * len(groups)
    fig, ax = plt.subplots(figsize=(7.0, height))
    lo, hi = 1, max(k, 2)
    ax.set_xlim(lo - 0.5 - 0.25 * k, hi + 0.5 + 0.25 * k)
    ax.set_ylim(-(rows + 1.2) * 0.28 - 0.18 * len(groups), 0.75)
    ax.axis("off")
    ax.hlines(0, lo, hi, color="black", lw=1)
    for r in range(lo, hi + 1):
        ax.vlines(r, 0, 0.08, color="black", lw=1)
        ax.text(r, 0.13, str(r), ha="center", va="bottom", fontsize=8)
    if np.isfinite(critical_difference) and critical_difference > 0:
        ax.hlines(0.5, lo, lo + critical_difference, color="#b0362e", lw=2)
        ax.text(lo + critical_difference / 2, 0.55, f"CD = {critical_difference:.2f}", ha="center", va="bottom",
                fontsize=8, color="#b0362e")  # fmt: skip
    bar_y = [-0.12 - 0.18 * g for g in range(len(groups))]
    for y, group in zip(bar_y, groups, strict=True):
        members = ranks[list(group)]
        ax.hlines(y, members.min() - 0.03, members.max() + 0.03, color="#3b6ea8", lw=4, alpha=0.8)
    base = (bar_y[-1] if bar_y else 0.0) - 0.25
    for side, idx in (("left", left), ("right", right)):
        for row, i in enumerate(idx):
            y = base - 0.28 * row
            x_text = lo - 0.3 if side == "left" else hi + 0.3
            ax.plot([ranks[i], ranks[i], x_text], [0, y, y], color="#555555", lw=0.8)
            ax.text(x_text + (-0.05 if side == "left" else 0.05), y, f"{methods[i]} ({ranks[i]:.2f})",
                    ha="right" if side == "left" else "left", va="center", fontsize=8)  # fmt: skip
    ax.set_title(title, fontsize=9)
    return figure_png(fig)
