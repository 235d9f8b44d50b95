"""Report sections of ``koonce``: Isomap (Figs. 6-7), the fit detector, clustering, streaming, a new shape."""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from typing import Any

import matplotlib.pyplot as plt
import numpy as np

from sensorimotor.evaluation.results import ExperimentResult
from sensorimotor.report.figures import figure_png, heatmap, lines
from sensorimotor.report.html import Figure, Section, Table, section_builder


def _f(x: Any, digits: int = 3) -> str:
    if x is None or (isinstance(x, float) and not math.isfinite(x)):
        return "n/a"
    return f"{float(x):.{digits}f}"


def _per_block_table(title: str, first: str, rows: Mapping[str, Mapping[str, Any]]) -> Table:
    """Segments, AUC and accuracies per block shape (the detector's, or the held-out shape's)."""
    return Table(
        title,
        [first, "fit segments", "no-fit segments", "ROC AUC", "accuracy", "balanced accuracy"],
        [
            [b, v["n_fit"], v["n_no_fit"], _f(v["auc"]), _f(v["accuracy"]), _f(v["balanced_accuracy"])]
            for b, v in rows.items()
        ],
    )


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


@section_builder("koonce")
def koonce_sections(result: ExperimentResult, predictions: Mapping[str, list[Any]] | None) -> list[Section]:
    m, cfg, ref = result.metrics, result.config, result.reference or {}
    sep = m["embedding_separation"]
    intro = [
        f"{m['n_trials']} trials ({m['n_trials_with_entry']} with an entry, median entry at "
        f"{_f(m['entry_time_s']['median'], 1)} s; mismatched pairs: {m['mismatched_entries']} entries), "
        f"{m['trial_seconds']['total']:.0f} s of torques; {cfg['segment_length']:g} s segments with "
        f"{100 * cfg['overlap']:.0f}% overlap: {m['n_segments']} segments ({m['n_fit']} fit, {m['n_no_fit']} no fit; "
        f"{m['n_mixed_dropped']} containing the entry "
        f"{'left out' if cfg['label_rule'] == 'exclude' else 'labelled by majority'}). "
        f"The paper: {ref.get('n_segments', 2020)} segments from {ref.get('n_trials', 180)} trials.",
        "7 x 7 Pearson correlation matrices of the joint torques, Frobenius distances, Isomap with "
        f"{cfg['n_neighbors']} neighbours. The paper gives Figs. 6-7 without values: only their shape compares.",
    ]
    checks = Table(
        "The paper's findings and ours",
        ["finding", "paper", "ours", "holds"],
        [[c["fact"], c["paper"], c["ours"], "yes" if c["holds"] else "no"] for c in m["shape_checks"]],
    )
    pairs = Table(
        "Trials and entries per (block, hole)",
        ["pair", "block", "hole", "trials", "entries"],
        [[k, v["block"], v["hole"], v["trials"], v["entries"]] for k, v in m["entries_by_pair"].items()],
    )
    overview = Section("Overview", intro, [checks, pairs])

    dims = sorted((int(k) for k in m["residual_variance"]), key=int)
    rv = [m["residual_variance"][str(d)] for d in dims]
    fig7 = Figure(
        "residual_variance",
        "Fig. 7: residual variance of the Isomap embeddings by dimension",
        lines(dims, {"ours": (rv, None)}, xlabel="embedding dimension", ylabel="residual variance", ylim=(0, None)),
    )
    t7 = Table(
        "Fig. 7: residual variance",
        ["dimension", "residual variance"],
        [[d, _f(v)] for d, v in zip(dims, rv, strict=True)],
    )
    figs = [fig7]
    if predictions is not None and "x" in predictions:
        pts = np.column_stack([predictions["x"], predictions["y"], predictions["z"]])
        figs.insert(
            0,
            Figure(
                "embedding_3d",
                "Fig. 6: 3-D Isomap embedding of the segments' torque correlation matrices (red: fit); right: "
                "dimensions 2 and 3",
                embedding_3d(pts, predictions["label"], title="Isomap, 3-D"),
            ),
        )
    t6 = Table(
        "Fig. 6: separation of fit and no-fit segments in the 3-D embedding (descriptive: the embedding saw all "
        "segments)",
        ["measure", "value"],
        [
            ["silhouette of the labels", _f(sep["silhouette"])],
            ["centroid distance / no-fit RMS spread", _f(sep["centroid_distance"])],
            ["fits among a fit's 10 nearest segments of other trials", _f(sep["fit_knn_purity"])],
            ["share of fit segments (chance of the line above)", _f(sep["fit_share"])],
            ["ROC AUC of each coordinate alone (1, 2, 3)", " / ".join(_f(v) for v in sep.get("axis_auc", []))],
            [
                "mean |r| off the diagonal over segments: fit / no fit",
                f"{_f(m['mean_correlation']['fit'])} / {_f(m['mean_correlation']['no_fit'])}",
            ],
        ],
    )
    mats = m.get("mean_matrices") or {}
    joints = [str(j + 1) for j in range(len(mats.get("no_fit", [])))]
    for key, name in (("fit", "fit"), ("no_fit", "no fit")):
        values = np.asarray(mats.get(key, []), dtype=float)
        if values.size:
            figs.append(
                Figure(
                    f"mean_correlation_{key}",
                    f"Fig. 5: mean torque correlation matrix of the {name} segments (joints 1-7)",
                    heatmap(joints, joints, values, title=f"mean correlation, {name}", fmt="{:.2f}", cmap="RdBu_r"),
                )
            )
    iso = Section("Isomap embeddings (Figs. 6-7)", [], [t7, t6], figs)

    det_rows = []
    for key, r in m["detector"].items():
        det_rows.append(
            [
                key,
                _f(r["auc"]),
                _f(r["accuracy"]),
                _f(r["balanced_accuracy"]),
                " / ".join(_f(v, 2) for v in r["fold_auc"]),
            ]
        )
    t_det = Table(
        f"Fit detector, {cfg['n_folds']}-fold trial-held-out CV (features/model; accuracy at P = 0.5, SVM at 0)",
        ["detector", "ROC AUC", "accuracy", "balanced accuracy", "AUC per fold"],
        det_rows,
    )
    t_block = _per_block_table(
        f"Headline detector ({m['detector_headline']}) per block shape", "block", m["detector_by_block"]
    )
    t_clu = Table(
        "Unsupervised clustering (2 clusters) scored against the labels",
        ["method", "ARI", "NMI", "purity", "fits in the fit-densest cluster", "fit share of that cluster", "sizes"],
        [
            [
                c["method"],
                _f(c["ari"]),
                _f(c["nmi"]),
                _f(c["purity"]),
                _f(c["fit_cluster_share"]),
                _f(c["fit_cluster_precision"]),
                " / ".join(str(s) for s in c["cluster_sizes"]),
            ]
            for c in m["clustering"]
        ],
    )
    t_held = _per_block_table(
        f"A new shape: trained on the other two block shapes, tested on this one ({cfg['held_out_model']})",
        "held-out block",
        m["held_out_shape"],
    )
    detector = Section(
        "Beyond the paper: a fit detector, clustering and a new shape",
        [
            f"Headline: {m['detector_headline']}, ROC AUC {_f(m['detector_auc'])}, accuracy "
            f"{_f(m['detector_accuracy'])} (balanced {_f(m['detector_balanced_accuracy'])}). Isomap features are "
            f"{cfg['isomap_dimensions']}-D embeddings of the training folds, test segments placed out of sample.",
        ],
        [t_det, t_block, t_clu, t_held],
    )

    s_rows = []
    for window, rows in m["streaming"].items():
        for r in rows:
            s_rows.append(
                [
                    f"{window} s",
                    f"{r['threshold']:g}",
                    f"{r['n_detected']}/{r['n_entries']}",
                    _f(r["median_delay"], 1),
                    r["false_alarms"],
                    _f(r["non_fit_minutes"], 1),
                    _f(r["false_alarms_per_min"], 3),
                ]
            )
    t_stream = Table(
        f"Streaming detector on held-out trials (step {cfg['stream_hop']:g} s, alarm after "
        f"{cfg['stream_consecutive']} scores above the threshold)",
        [
            "window",
            "threshold",
            "entries detected",
            "median delay (s)",
            "false alarms",
            "non-fit minutes",
            "false alarms / min",
        ],
        s_rows,
    )
    s_figs = [
        Figure(
            "streaming_operating_curve",
            "Streaming detector: false alarms vs delay by threshold",
            operating_curve(m["streaming"]),
        )
    ]
    if m.get("stream_traces"):
        s_figs.append(
            Figure(
                "streaming_traces",
                f"Streaming detector's score on held-out trials ({cfg['stream_windows'][0]:g} s window)",
                stream_traces(m["stream_traces"], threshold=float(cfg["stream_threshold"])),
            )
        )
    streaming = Section(
        "Beyond the paper: a streaming fit detector",
        [
            f"Headline ({cfg['stream_windows'][0]:g} s window, threshold {cfg['stream_threshold']:g}): median delay "
            f"{_f(m['streaming_delay_s'], 1)} s after the entry (the score of a window is available at its end), "
            f"{_f(m['false_alarms_per_min'], 3)} false alarms per minute of non-fit exploration, "
            f"{_f(m['streaming_detection_rate'], 2)} of the entries detected."
        ],
        [t_stream],
        s_figs,
    )
    return [overview, iso, detector, streaming]


__all__ = ["embedding_3d", "koonce_sections", "operating_curve", "stream_traces"]
