"""Report sections of ``tatiya2019``: minimum-delta projections, delta heatmaps, RMSE vs delta, shared sweep."""

from __future__ import annotations

from collections.abc import Mapping
from typing import TYPE_CHECKING, Any, Literal

import numpy as np

from sensorimotor.report.figures import heatmap, lines, pca_scatter, scatter_with_fit
from sensorimotor.report.formatting import MISSING, percent, plus_minus
from sensorimotor.report.registry import register_headline, register_report
from sensorimotor.report.types import Figure, ReportInput, Section, SectionSpec, Table, build_sections

if TYPE_CHECKING:
    from sensorimotor.experiments.metrics.tatiya2019 import ConcatenatedRow, Tatiya2019Metrics, TransferEntry

#: How many of the smallest-delta projections Fig. 4 lists.
TOP_PROJECTIONS = 5
#: Fewest projections for the cubic fit of Fig. 8.
MIN_FIT_POINTS = 4
#: Prefix of the checkpoint methods in ``by_method`` (``encoder-decoder@<epochs>/<classifier>``).
CHECKPOINT_PREFIX = "encoder-decoder@"


def _split(ctx: str) -> tuple[str, str]:
    b, m = ctx.rsplit("-", 1)
    return b, m


def _key(p: TransferEntry) -> str:
    return f"{p['source']}->{p['target']}"


def intro_paragraphs(run: ReportInput[Tatiya2019Metrics]) -> list[str]:
    """Repetitions, the network, the classifier, and what the delta means."""
    m, cfg = run.metrics, run.config
    return [
        f"{cfg['repetitions']} repetitions of {cfg['n_held_out']} source-only categories (chance "
        f"{100 * m['chance']:.0f}%); encoder-decoder {cfg['hidden']} / code {cfg['code_size']}, Adam "
        f"{cfg['learning_rate']}, {cfg['epochs']} full-batch epochs; classifier {m['classifier']}. "
        f"Accuracy delta = truth - projected (percentage points). Mean unit time {m['unit_seconds']['mean']:.1f} s.",
    ]


# --- shared-sweep mode ---------------------------------------------------------------------


def _sweep_counts(sweep: Mapping[str, TransferEntry]) -> list[int]:
    return [int(n) for n in sweep]


def shared_sweep_table(run: ReportInput[Tatiya2019Metrics]) -> Table | None:
    """Fig. 6 as a table: accuracy of truth and projection by number of shared categories (none in the other mode)."""
    sweep = run.metrics.get("shared_sweep")
    if sweep is None:
        return None
    rows = [
        [n, plus_minus(sweep[str(n)]["accuracy_truth"]), plus_minus(sweep[str(n)]["accuracy_projected"])]
        for n in _sweep_counts(sweep)
    ]
    return Table("Accuracy (%)", ["shared", "truth", "projected"], rows)


def shared_sweep_figure(run: ReportInput[Tatiya2019Metrics]) -> Figure | None:
    """Fig. 6: accuracy vs number of shared categories, projected and ground truth (none in the other mode)."""
    m = run.metrics
    sweep = m.get("shared_sweep")
    if sweep is None:
        return None
    ns = _sweep_counts(sweep)

    def series(key: Literal["accuracy_projected", "accuracy_truth"]) -> tuple[list[float], list[float]]:
        pairs = [percent(sweep[str(n)][key]) for n in ns]
        return [p[0] for p in pairs], [p[1] for p in pairs]

    return Figure(
        "shared_sweep",
        f"Fig. 6: accuracy vs number of shared categories for {run.config['sweep_projection']}",
        lines(
            ns,
            {"projected": series("accuracy_projected"), "ground truth": series("accuracy_truth")},
            xlabel="shared categories",
            chance=100 * m["chance"],
        ),
    )


# --- projections mode ----------------------------------------------------------------------


def top_projections_table(run: ReportInput[Tatiya2019Metrics]) -> Table | None:
    """Fig. 4: the smallest-delta projections, the authors' numbers beside them (none in the shared-sweep mode)."""
    projs = run.metrics.get("projections")
    if projs is None:
        return None
    top = sorted(projs, key=lambda p: p["accuracy_delta"]["mean"])[:TOP_PROJECTIONS]
    top_ref = run.reference.get("top5", {})
    rows = []
    for p in top:
        r = top_ref.get(_key(p))
        rows.append(
            [
                _key(p),
                plus_minus(p["accuracy_truth"]),
                plus_minus(p["accuracy_projected"]),
                plus_minus(p["accuracy_delta"]),
                MISSING if r is None else f"{r['truth']:.1f} / {r['projected']:.1f}",
            ]
        )
    return Table(
        "Fig. 4: the five projections with the smallest accuracy delta (%); "
        "the authors' truth / projected where they list it",
        ["projection", "truth", "projected", "delta", "authors"],
        rows,
    )


def authors_top_table(run: ReportInput[Tatiya2019Metrics]) -> Table | None:
    """The authors' five best projections, ours beside them (none in the shared-sweep mode)."""
    projs = run.metrics.get("projections")
    if projs is None:
        return None
    by_key = {_key(p): p for p in projs}
    rows = []
    for key, r in run.reference.get("top5", {}).items():
        p = by_key.get(key)
        rows.append(
            [
                key,
                f"{r['truth']:.1f} / {r['projected']:.1f}",
                MISSING if p is None else f"{plus_minus(p['accuracy_truth'])} / {plus_minus(p['accuracy_projected'])}",
            ]
        )
    return Table(
        "The authors' top five, ours beside them (truth / projected, %)", ["projection", "authors", "ours"], rows
    )


def methods_table(run: ReportInput[Tatiya2019Metrics]) -> Table:
    """Encoder-decoder vs kernel ridge per classifier, means over the projections."""
    rows = []
    for name, entries in run.metrics.get("by_method", {}).items():
        d = [e["accuracy_delta"]["mean"] for e in entries]
        pr = [e["accuracy_projected"]["mean"] for e in entries]
        rows.append(
            [name, len(entries), f"{100 * np.mean(pr):.1f}", f"{100 * np.mean(d):.1f}", f"{100 * np.median(d):.1f}"]
        )
    return Table(
        "Encoder-decoder vs kernel ridge, per classifier: accuracy (%) with projected features, and its delta (points) "
        "from the target's real features; means over the projections",
        ["method", "projections", "projected accuracy", "mean delta", "median delta"],
        rows,
    )


def delta_heatmaps(run: ReportInput[Tatiya2019Metrics]) -> list[Figure]:
    """Fig. 7: accuracy delta of every projection, one heatmap per (source, target) modality pair."""
    projs = run.metrics.get("projections", [])
    behaviors = list(
        dict.fromkeys(_split(p["source"])[0] for p in projs) | dict.fromkeys(_split(p["target"])[0] for p in projs)
    )
    mods = list(dict.fromkeys(_split(p["source"])[1] for p in projs))
    out = []
    for sm in mods:
        for tm in mods:
            grid = np.full((len(behaviors), len(behaviors)), np.nan)
            for p in projs:
                (sb, s_m), (tb, t_m) = _split(p["source"]), _split(p["target"])
                if s_m == sm and t_m == tm:
                    grid[behaviors.index(sb), behaviors.index(tb)] = percent(p["accuracy_delta"])[0]
            if np.isfinite(grid).any():
                out.append(
                    Figure(
                        f"delta_{sm}_to_{tm}",
                        f"Fig. 7: accuracy delta, {sm} -> {tm} (rows: source, columns: target)",
                        heatmap(behaviors, behaviors, grid, title=f"{sm} -> {tm} delta (points)", cmap="magma_r"),
                    )
                )
    return out


def rmse_figure(run: ReportInput[Tatiya2019Metrics]) -> Figure | None:
    """Fig. 8: training RMSE vs accuracy delta with a cubic fit (none with too few projections)."""
    projs = run.metrics.get("projections", [])
    x = np.array([p["rmse"]["mean"] for p in projs])
    y = np.array([percent(p["accuracy_delta"])[0] for p in projs])
    if x.size < MIN_FIT_POINTS:
        return None
    coef = np.polyfit(x, y, 3)
    slope, intercept = np.polyfit(x, y, 1)
    r = float(np.corrcoef(np.polyval(coef, x), y)[0, 1])
    return Figure(
        "rmse_vs_delta",
        f"Fig. 8: RMSE vs accuracy delta, cubic fit (r of fit = {r:.2f}); linear line shown",
        scatter_with_fit(
            {"projections": (x.tolist(), y.tolist())},
            slope=float(slope),
            intercept=float(intercept),
            r=r,
            xlabel="training RMSE",
            ylabel="delta (points)",
        ),
    )


def pca_figure(run: ReportInput[Tatiya2019Metrics]) -> Figure | None:
    """Fig. 5: real and projected features of the source-only categories in 2-D PCA (none without it)."""
    pca = run.metrics.get("pca")
    if not pca:
        return None
    return Figure(
        "pca_real_vs_projected",
        f"Fig. 5: {pca['projection']}, source-only categories in the 2-D PCA of the real target features "
        f"(first repetition; explained variance {100 * sum(pca['explained_variance']):.0f}%)",
        pca_scatter(
            np.asarray(pca["real"], dtype=np.float64),
            pca["real_labels"],
            np.asarray(pca["projected"], dtype=np.float64),
            pca["projected_labels"],
            title=pca["projection"],
        ),
    )


# --- training length (checkpoints) ---------------------------------------------------------


def _training_curve(run: ReportInput[Tatiya2019Metrics]) -> tuple[list[int], list[float], list[float], int, int] | None:
    """Per epoch count: mean delta and mean |delta - final delta| (points); None without checkpoints.

    Also returns the number of final projections and of repetitions per projection.
    """
    methods, clf, epochs = run.metrics.get("by_method", {}), run.metrics["classifier"], int(run.config["epochs"])
    final = methods.get(f"encoder-decoder/{clf}")
    at = sorted(
        (int(name[len(CHECKPOINT_PREFIX) :].split("/")[0]), entries)
        for name, entries in methods.items()
        if name.startswith(CHECKPOINT_PREFIX) and name.endswith(f"/{clf}")
    )
    if final is None or not at:
        return None
    final_d = np.concatenate([e["accuracy_delta"]["values"] for e in final])
    xs, mean_d, mad = [], [], []
    for e_, entries in [*at, (epochs, final)]:
        d = np.concatenate([e["accuracy_delta"]["values"] for e in entries])
        xs.append(e_)
        mean_d.append(100 * float(d.mean()))
        mad.append(100 * float(np.abs(d - final_d).mean()))
    return xs, mean_d, mad, len(final), len(final_d) // max(len(final), 1)


def training_length_paragraphs(run: ReportInput[Tatiya2019Metrics]) -> list[str] | None:
    """What the checkpoints are (none without them)."""
    curve = _training_curve(run)
    if curve is None:
        return None
    n_final, reps = curve[3], curve[4]
    return [
        f"The same networks evaluated after fewer epochs (checkpoints of one run), {n_final} projections x "
        f"{reps} repetitions, classifier {run.metrics['classifier']}."
    ]


def training_length_table(run: ReportInput[Tatiya2019Metrics]) -> Table | None:
    """Mean delta, and its mean paired change from the final epoch, by epochs trained."""
    curve = _training_curve(run)
    if curve is None:
        return None
    xs, mean_d, mad = curve[:3]
    epochs = int(run.config["epochs"])
    return Table(
        "Accuracy delta by training length (points)",
        ["epochs", "mean delta", f"mean |delta - delta at {epochs}|"],
        [[x, f"{a:.1f}", f"{b:.1f}"] for x, a, b in zip(xs, mean_d, mad, strict=True)],
    )


def training_length_figure(run: ReportInput[Tatiya2019Metrics]) -> Figure | None:
    """The training-length table as lines."""
    curve = _training_curve(run)
    if curve is None:
        return None
    xs, mean_d, mad = curve[:3]
    epochs = int(run.config["epochs"])
    return Figure(
        "training_length",
        "Mean accuracy delta and its mean paired change from the final epoch, by epochs trained",
        lines(
            xs,
            {"mean delta": (mean_d, None), f"mean |change from epoch {epochs}|": (mad, None)},
            xlabel="epochs",
            ylabel="points",
            ylim=None,
        ),
    )


# --- concatenated sources ------------------------------------------------------------------


def _concatenated_row(r: ConcatenatedRow) -> list[Any]:
    c, b = r["concatenated"], r["best_single"]
    return [
        r["target"],
        len(r["sources"]),
        plus_minus(c["accuracy_truth"]),
        plus_minus(c["accuracy_projected"]),
        plus_minus(c["accuracy_delta"]),
        MISSING if b is None else b["source"],
        MISSING if b is None else plus_minus(b["accuracy_projected"]),
        MISSING if b is None else plus_minus(b["accuracy_delta"]),
    ]


def concatenated_table(run: ReportInput[Tatiya2019Metrics]) -> Table | None:
    """All other behaviours' contexts as one source vs the best single source (none when not run)."""
    rows = run.metrics.get("concatenated")
    if not rows:
        return None
    return Table(
        "Concatenated sources vs the best single source (%)",
        [
            "target",
            "sources",
            "truth",
            "concatenated projected",
            "concatenated delta",
            "best single source",
            "its projected",
            "its delta",
        ],
        [_concatenated_row(r) for r in rows],
    )


SHARED_SWEEP_SECTIONS = (
    SectionSpec(
        "Fig. 6: shared categories",
        paragraphs=[intro_paragraphs],
        tables=[shared_sweep_table],
        figures=[shared_sweep_figure],
    ),
)

PROJECTION_SECTIONS = (
    SectionSpec(
        "Transfer: minimum-delta projections",
        paragraphs=[intro_paragraphs],
        tables=[top_projections_table, authors_top_table, methods_table],
    ),
    SectionSpec("Figs. 7-8: every projection", figures=[delta_heatmaps, rmse_figure, pca_figure]),
    SectionSpec(
        "Training length",
        paragraphs=[training_length_paragraphs],
        tables=[training_length_table],
        figures=[training_length_figure],
        optional=True,
    ),
    SectionSpec(
        "Beyond the paper: concatenated sources",
        paragraphs=[
            "For each target, one network takes every context of the other behaviours at once (their features "
            "side by side, trial by trial). The best single source is picked after the fact as the one with the "
            "smallest mean delta over the same repetitions, which favours it."
        ],
        tables=[concatenated_table],
        optional=True,
    ),
)


#: Every section of either mode, for the tests that call each piece on a run (a piece of the
#: other mode gives nothing); a report shows one mode's sections.
SECTIONS = (*SHARED_SWEEP_SECTIONS, *PROJECTION_SECTIONS)


def tatiya2019_sections(run: ReportInput[Tatiya2019Metrics]) -> list[Section]:
    """The report of a ``tatiya2019`` run: the shared-category sweep, or the projections."""
    specs = SHARED_SWEEP_SECTIONS if run.metrics["mode"] == "shared-sweep" else PROJECTION_SECTIONS
    return build_sections(specs, run)


def headline(run: ReportInput[Tatiya2019Metrics]) -> list[Table]:
    """Encoder-decoder vs kernel ridge: projected accuracy and accuracy delta, means over the projections."""
    return [methods_table(run)]


register_headline("tatiya2019", headline)

register_report("tatiya2019", tatiya2019_sections)
