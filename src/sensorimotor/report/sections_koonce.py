"""Report sections of ``koonce``: Isomap (Figs. 6-7), the fit detector, clustering, streaming, a new shape."""

from __future__ import annotations

from collections.abc import Mapping
from typing import TYPE_CHECKING

import numpy as np

from sensorimotor.report.figures import embedding_3d, heatmap, lines, operating_curve, stream_traces
from sensorimotor.report.formatting import fixed, scaled, yes_no
from sensorimotor.report.registry import register_headline, register_report
from sensorimotor.report.types import Figure, ReportInput, Section, SectionSpec, Table, build_sections

if TYPE_CHECKING:
    from sensorimotor.experiments.metrics.koonce import BlockScores, KoonceMetrics


def _per_block_table(title: str, first: str, rows: Mapping[str, BlockScores]) -> Table:
    """Segments, AUC and accuracies per block shape (the detector's, or the held-out shape's)."""
    return Table(
        title,
        [first, "fit segments", "no-fit segments", "ROC AUC", "accuracy", "balanced accuracy"],
        [
            [b, v["n_fit"], v["n_no_fit"], fixed(v["auc"]), fixed(v["accuracy"]), fixed(v["balanced_accuracy"])]
            for b, v in rows.items()
        ],
    )


def overview_paragraphs(run: ReportInput[KoonceMetrics]) -> list[str]:
    """Trials, entries, segmentation, and how the embeddings are made."""
    m, cfg, ref = run.metrics, run.config, run.reference
    return [
        f"{m['n_trials']} trials ({m['n_trials_with_entry']} with an entry, median entry at "
        f"{fixed(m['entry_time_s']['median'], 1)} s; mismatched pairs: {m['mismatched_entries']} entries), "
        f"{m['trial_seconds']['total']:.0f} s of torques; {cfg['segment_length']:g} s segments with "
        f"{100 * cfg['overlap']:.0f}% overlap: {m['n_segments']} segments ({m['n_fit']} fit, {m['n_no_fit']} no fit; "
        f"{m['n_mixed_dropped']} containing the entry "
        f"{'left out' if cfg['label_rule'] == 'exclude' else 'labelled by majority'}). "
        f"The paper: {ref.get('n_segments', 2020)} segments from {ref.get('n_trials', 180)} trials.",
        "7 x 7 Pearson correlation matrices of the joint torques, Frobenius distances, Isomap with "
        f"{cfg['n_neighbors']} neighbours. The paper gives Figs. 6-7 without values: only their shape compares.",
    ]


def checks_table(run: ReportInput[KoonceMetrics]) -> Table:
    """The paper's findings, ours beside them, and whether each holds."""
    return Table(
        "The paper's findings and ours",
        ["finding", "paper", "ours", "holds"],
        [[c["fact"], c["paper"], c["ours"], yes_no(c["holds"])] for c in run.metrics["shape_checks"]],
    )


def pairs_table(run: ReportInput[KoonceMetrics]) -> Table:
    """Trials and entries of every (block, hole) pair."""
    return Table(
        "Trials and entries per (block, hole)",
        ["pair", "block", "hole", "trials", "entries"],
        [[k, v["block"], v["hole"], v["trials"], v["entries"]] for k, v in run.metrics["entries_by_pair"].items()],
    )


def _residual_variance(m: KoonceMetrics) -> tuple[list[int], list[float]]:
    dims = sorted(int(k) for k in m["residual_variance"])
    return dims, [m["residual_variance"][str(d)] for d in dims]


def residual_variance_table(run: ReportInput[KoonceMetrics]) -> Table:
    """Fig. 7 as a table: residual variance by embedding dimension."""
    dims, rv = _residual_variance(run.metrics)
    return Table(
        "Fig. 7: residual variance",
        ["dimension", "residual variance"],
        [[d, fixed(v)] for d, v in zip(dims, rv, strict=True)],
    )


def residual_variance_figure(run: ReportInput[KoonceMetrics]) -> Figure:
    """Fig. 7: residual variance by embedding dimension."""
    dims, rv = _residual_variance(run.metrics)
    return Figure(
        "residual_variance",
        "Fig. 7: residual variance of the Isomap embeddings by dimension",
        lines(dims, {"ours": (rv, None)}, xlabel="embedding dimension", ylabel="residual variance", ylim=(0, None)),
    )


def separation_table(run: ReportInput[KoonceMetrics]) -> Table:
    """Fig. 6 in numbers: how well the 3-D embedding separates fit from no-fit segments."""
    m = run.metrics
    sep = m["embedding_separation"]
    return Table(
        "Fig. 6: separation of fit and no-fit segments in the 3-D embedding (descriptive: the embedding saw all "
        "segments)",
        ["measure", "value"],
        [
            ["silhouette of the labels", fixed(sep["silhouette"])],
            ["centroid distance / no-fit RMS spread", fixed(sep["centroid_distance"])],
            ["fits among a fit's 10 nearest segments of other trials", fixed(sep["fit_knn_purity"])],
            ["share of fit segments (chance of the line above)", fixed(sep["fit_share"])],
            ["ROC AUC of each coordinate alone (1, 2, 3)", " / ".join(fixed(v) for v in sep["axis_auc"])],
            [
                "mean |r| off the diagonal over segments: fit / no fit",
                f"{fixed(m['mean_correlation']['fit'])} / {fixed(m['mean_correlation']['no_fit'])}",
            ],
        ],
    )


def embedding_figure(run: ReportInput[KoonceMetrics]) -> Figure | None:
    """Fig. 6: the 3-D embedding of every segment (none without the coordinates in the predictions)."""
    pred = run.predictions
    if pred is None or "x" not in pred:
        return None
    pts = np.column_stack([pred["x"], pred["y"], pred["z"]])
    return Figure(
        "embedding_3d",
        "Fig. 6: 3-D Isomap embedding of the segments' torque correlation matrices (red: fit); right: "
        "dimensions 2 and 3",
        embedding_3d(pts, pred["label"], title="Isomap, 3-D"),
    )


def mean_correlation_figures(run: ReportInput[KoonceMetrics]) -> list[Figure]:
    """Fig. 5: the mean torque correlation matrix of the fit and of the no-fit segments."""
    mats = run.metrics["mean_matrices"]
    joints = [str(j + 1) for j in range(len(mats["no_fit"]))]
    out = []
    for key, name, matrix in (("fit", "fit", mats["fit"]), ("no_fit", "no fit", mats["no_fit"])):
        values = np.asarray(matrix, dtype=np.float64)
        if values.size:
            out.append(
                Figure(
                    f"mean_correlation_{key}",
                    f"Fig. 5: mean torque correlation matrix of the {name} segments (joints 1-7)",
                    heatmap(joints, joints, values, title=f"mean correlation, {name}", fmt="{:.2f}", cmap="RdBu_r"),
                )
            )
    return out


def detector_paragraphs(run: ReportInput[KoonceMetrics]) -> list[str]:
    """The headline detector's scores and how its Isomap features are made."""
    m, cfg = run.metrics, run.config
    return [
        f"Headline: {m['detector_headline']}, ROC AUC {fixed(m['detector_auc'])}, accuracy "
        f"{fixed(m['detector_accuracy'])} (balanced {fixed(m['detector_balanced_accuracy'])}). Isomap features are "
        f"{cfg['isomap_dimensions']}-D embeddings of the training folds, test segments placed out of sample.",
    ]


def detector_table(run: ReportInput[KoonceMetrics]) -> Table:
    """Every detector (features/model): AUC, accuracies, AUC per fold."""
    return Table(
        f"Fit detector, {run.config['n_folds']}-fold trial-held-out CV (features/model; accuracy at P = 0.5, SVM at 0)",
        ["detector", "ROC AUC", "accuracy", "balanced accuracy", "AUC per fold"],
        [
            [
                key,
                fixed(r["auc"]),
                fixed(r["accuracy"]),
                fixed(r["balanced_accuracy"]),
                " / ".join(fixed(v, 2) for v in r["fold_auc"]),
            ]
            for key, r in run.metrics["detector"].items()
        ],
    )


def detector_by_block_table(run: ReportInput[KoonceMetrics]) -> Table:
    """The headline detector per block shape."""
    m = run.metrics
    return _per_block_table(
        f"Headline detector ({m['detector_headline']}) per block shape", "block", m["detector_by_block"]
    )


def clustering_table(run: ReportInput[KoonceMetrics]) -> Table:
    """Unsupervised two-cluster methods scored against the fit labels."""
    return Table(
        "Unsupervised clustering (2 clusters) scored against the labels",
        ["method", "ARI", "NMI", "purity", "fits in the fit-densest cluster", "fit share of that cluster", "sizes"],
        [
            [
                c["method"],
                fixed(c["ari"]),
                fixed(c["nmi"]),
                fixed(c["purity"]),
                fixed(c["fit_cluster_share"]),
                fixed(c["fit_cluster_precision"]),
                " / ".join(str(s) for s in c["cluster_sizes"]),
            ]
            for c in run.metrics["clustering"]
        ],
    )


def held_out_shape_table(run: ReportInput[KoonceMetrics]) -> Table:
    """A detector trained on two block shapes, tested on the third."""
    return _per_block_table(
        f"A new shape: trained on the other two block shapes, tested on this one ({run.config['held_out_model']})",
        "held-out block",
        run.metrics["held_out_shape"],
    )


def peers_paragraphs(run: ReportInput[KoonceMetrics]) -> list[str]:
    """What today's peers see and how they are timed (none without peers)."""
    if not run.metrics.get("peers"):
        return []
    cfg = run.config
    return [
        "Issue 19's peers, the time-series classifiers a researcher would try today, beside the detectors on the "
        f"same segments and the same {cfg['n_folds']} trial-held-out folds: MiniRocket "
        f"({cfg.get('minirocket_kernels', 10_000)} kernels) with a ridge classifier, and a small 1-D CNN "
        f"({cfg.get('cnn_epochs', 60)} epochs, CPU). They see each segment's raw joint torques resampled to "
        f"{cfg.get('peer_length', 256)} samples (bin means), not its correlation matrix. Wall times: the folds' fits "
        "and scores (CV), and the whole unit (loading the trials, cutting the segments and their features, the CV)."
    ]


def peers_table(run: ReportInput[KoonceMetrics]) -> Table | None:
    """Today's peers beside every detector: accuracy, AUC and wall time side by side (none without peers)."""
    m = run.metrics
    peers = m.get("peers") or {}
    if not peers:
        return None
    seconds = m.get("detector_seconds") or {}
    rows = []
    for key, r in [*m["detector"].items(), *peers.items()]:
        t = seconds.get(key)
        rows.append(
            [
                key,
                fixed(r["accuracy"]),
                fixed(r["balanced_accuracy"]),
                fixed(r["auc"]),
                " / ".join(f"{b} {fixed(v['auc'], 2)}" for b, v in r["by_block"].items()),
                fixed(t["cv_seconds"] if t else None, 1),
                fixed(t["unit_seconds"] if t else None, 1),
            ]
        )
    return Table(
        f"Today's peers: fit detection, {run.config['n_folds']}-fold trial-held-out CV on the same folds "
        "(features/model; accuracy at P = 0.5, SVM at 0)",
        [
            "detector",
            "accuracy",
            "balanced accuracy",
            "ROC AUC",
            "ROC AUC per block",
            "CV wall time (s)",
            "unit wall time (s)",
        ],
        rows,
    )


def streaming_paragraphs(run: ReportInput[KoonceMetrics]) -> list[str]:
    """The streaming detector's headline numbers."""
    m, cfg = run.metrics, run.config
    return [
        f"Headline ({cfg['stream_windows'][0]:g} s window, threshold {cfg['stream_threshold']:g}): median delay "
        f"{fixed(m['streaming_delay_s'], 1)} s after the entry (the score of a window is available at its end), "
        f"{fixed(m['false_alarms_per_min'], 3)} false alarms per minute of non-fit exploration, "
        f"{fixed(m['streaming_detection_rate'], 2)} of the entries detected."
    ]


def streaming_table(run: ReportInput[KoonceMetrics]) -> Table:
    """Detections, delays and false alarms of the streaming detector per window and threshold."""
    cfg = run.config
    rows = [
        [
            f"{window} s",
            f"{r['threshold']:g}",
            f"{r['n_detected']}/{r['n_entries']}",
            fixed(r["median_delay"], 1),
            r["false_alarms"],
            fixed(r["non_fit_minutes"], 1),
            fixed(r["false_alarms_per_min"], 3),
        ]
        for window, rs in run.metrics["streaming"].items()
        for r in rs
    ]
    return Table(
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
        rows,
    )


def operating_curve_figure(run: ReportInput[KoonceMetrics]) -> Figure:
    """False alarms against delay, one point per threshold."""
    return Figure(
        "streaming_operating_curve",
        "Streaming detector: false alarms vs delay by threshold",
        operating_curve(run.metrics["streaming"]),
    )


def traces_figure(run: ReportInput[KoonceMetrics]) -> Figure | None:
    """The streaming score along a few held-out trials (none when the run kept no traces)."""
    traces = run.metrics["stream_traces"]
    if not traces:
        return None
    cfg = run.config
    return Figure(
        "streaming_traces",
        f"Streaming detector's score on held-out trials ({cfg['stream_windows'][0]:g} s window)",
        stream_traces(traces, threshold=float(cfg["stream_threshold"])),
    )


SECTIONS = (
    SectionSpec("Overview", paragraphs=[overview_paragraphs], tables=[checks_table, pairs_table]),
    SectionSpec(
        "Isomap embeddings (Figs. 6-7)",
        tables=[residual_variance_table, separation_table],
        figures=[embedding_figure, residual_variance_figure, mean_correlation_figures],
    ),
    SectionSpec(
        "Beyond the paper: a fit detector, clustering and a new shape",
        paragraphs=[detector_paragraphs],
        tables=[detector_table, detector_by_block_table, clustering_table, held_out_shape_table],
    ),
    SectionSpec(
        "Today's peers: time-series classifiers on the raw torques",
        paragraphs=[peers_paragraphs],
        tables=[peers_table],
        optional=True,
    ),
    SectionSpec(
        "Beyond the paper: a streaming fit detector",
        paragraphs=[streaming_paragraphs],
        tables=[streaming_table],
        figures=[operating_curve_figure, traces_figure],
    ),
)


def koonce_sections(run: ReportInput[KoonceMetrics]) -> list[Section]:
    """The report of a ``koonce`` run."""
    return build_sections(SECTIONS, run)


def headline(run: ReportInput[KoonceMetrics]) -> list[Table]:
    """The headline fit detector's scores, and Isomap's residual variance by dimension."""
    m = run.metrics
    detector = Table(
        f"Fit detector {m['detector_headline']}, {run.config['n_folds']}-fold trial-held-out CV",
        ["score", "value"],
        [["ROC AUC", fixed(m["detector_auc"])], ["accuracy (%)", scaled(m["detector_accuracy"])],
         ["balanced accuracy (%)", scaled(m["detector_balanced_accuracy"])]],
    )  # fmt: skip
    return [detector, residual_variance_table(run)]


register_headline("koonce", headline)

register_report("koonce", koonce_sections)

# The figure functions were defined here before all plotting moved to figures.py.
__all__ = ["embedding_3d", "koonce_sections", "operating_curve", "stream_traces"]
