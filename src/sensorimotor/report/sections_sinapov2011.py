"""Report sections of ``sinapov2011``: Table I and Figs. 9-13 beside the paper, and the online recogniser."""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from typing import TYPE_CHECKING, Any, cast

import numpy as np

from sensorimotor.report.figures import bars_with_reference, lines, scatter_with_fit
from sensorimotor.report.formatting import MISSING, percent, percent_cell, plus_minus
from sensorimotor.report.registry import register_headline, register_report
from sensorimotor.report.types import Figure, ReportInput, Section, SectionSpec, Table, build_sections

if TYPE_CHECKING:
    from sensorimotor.experiments.metrics.sinapov2011 import ConditionImprovement, Sinapov2011Metrics, SpreadJSON

#: Names of the peer methods in the peers table.
PEER_NAMES = {
    "ours": "ours (SOM + Needleman-Wunsch k-NN)",
    "dtw-knn": "DTW k-NN (tslearn)",
    "svm-summary": "SVM on summary features",
    "minirocket": "MiniRocket + ridge (sktime)",
    "cnn1d": "1-D CNN (PyTorch)",
}


def _conditions(m: Sinapov2011Metrics) -> list[str]:
    return list(m["table1"]["average"])


def _behaviors(m: Sinapov2011Metrics) -> list[str]:
    return [b for b in m["table1"] if b != "average"]


def _combined(m: Sinapov2011Metrics) -> str:
    """The condition the figures show: all modalities combined, else the first one."""
    conds = _conditions(m)
    return "combined" if "combined" in conds else conds[0]


def _means_stds(spreads: Sequence[Mapping[str, Any] | None]) -> tuple[list[float], list[float]]:
    pairs = [percent(s) for s in spreads]
    return [p[0] for p in pairs], [p[1] for p in pairs]


def _spread(cell: SpreadJSON | float) -> SpreadJSON:
    """A behaviour's Table I cell, a spread (only the ``average`` row holds plain numbers)."""
    if not isinstance(cell, Mapping):
        raise TypeError(f"a Table I behaviour cell is a spread, not {cell!r}")
    return cell


def intro_paragraphs(run: ReportInput[Sinapov2011Metrics]) -> list[str]:
    """The protocol, and per modality the SOM's quality and where the time went."""
    m, cfg = run.metrics, run.config
    unit_lines = [
        f"{mod}: SOM quantisation error {u['quantization_error']:.3f}, topographic error {u['topographic_error']:.3f}, "
        f"mean sequence length {u['mean_length']:.0f}, gap cost {u['gap']:.3f}; alignment {u['seconds_align']:.1f} s "
        f"({u['gcups']:.1f} GCUPS), SOM {u['seconds_som']:.1f} s, loading and features {u['seconds_load']:.1f} s"
        for mod, u in m["modality_units"].items()
    ]
    return [
        f"{m['n_objects']} objects (chance {100 * m['chance']:.1f}%), {m['n_folds']}-fold trial cross-validation; "
        f"{cfg['k']}-NN over Needleman-Wunsch distances of {cfg['som_rows']}x{cfg['som_cols']} SOM token sequences "
        f"({cfg['costs']} substitution costs); modalities fused by reliability-weighted sums, the weights estimated "
        "inside the training folds only. The paper's numbers come from a real Barrett WAM and its own 50 objects; "
        "ours from the data named above, so they are compared in shape, not expected to match digit for digit.",
        *unit_lines,
    ]


def table1(run: ReportInput[Sinapov2011Metrics]) -> Table:
    """Table I: accuracy per behaviour and modality condition, the paper's column beside ours where it has one."""
    t1 = run.metrics["table1"]
    paper = run.reference.get("table1", {})
    conds = _conditions(run.metrics)
    in_paper = {c: any(c in v for v in paper.values()) for c in conds}
    header = ["behaviour"]
    for c in conds:
        header += [f"{c} (ours)", f"{c} (paper)"] if in_paper[c] else [f"{c} (ours)"]
    rows = []
    for b in [*_behaviors(run.metrics), "average"]:
        row = [b]
        for c in conds:
            # .get: a behaviour without streams of a condition's modalities has no cell for it.
            row.append(percent_cell(t1[b].get(c)))
            if in_paper[c]:
                p = paper.get(b, {}).get(c)
                row.append(MISSING if p is None else f"{p:.1f}")
        rows.append(row)
    return Table("Table I: object recognition accuracy (%) with one behaviour", header, rows)


def table1_figure(run: ReportInput[Sinapov2011Metrics]) -> Figure:
    """Table I's combined condition as bars, ours beside the paper."""
    m = run.metrics
    t1, comb, behaviors = m["table1"], _combined(m), _behaviors(m)
    # [comb]: a behaviour of the run has streams of some modality, so a combined cell (one modality: its cell).
    means, stds = _means_stds([_spread(t1[b][comb]) for b in behaviors])
    paper = run.reference.get("table1", {})
    return Figure(
        "table1_combined",
        f"Table I, {comb}: ours vs the paper",
        bars_with_reference(
            behaviors,
            means,
            stds,
            reference={b: v[comb] for b, v in paper.items() if comb in v} or None,
            reference_label="Sinapov et al. 2011",
            chance=100 * m["chance"],
            title=f"accuracy by behaviour ({comb})",
        ),
    )


def reliability_table(run: ReportInput[Sinapov2011Metrics]) -> Table:
    """The reliability weight of every context."""
    return Table(
        "Reliability weights (inner-CV accuracy on the training folds), %",
        ["context", "weight"],
        [[c, plus_minus(v)] for c, v in run.metrics["reliability_by_context"].items()],
    )


def _paper_by_n_behaviors(run: ReportInput[Sinapov2011Metrics]) -> dict[int, float]:
    return {int(k): v for k, v in run.reference.get("accuracy_by_n_behaviors", {}).items()}


def behaviors_table(run: ReportInput[Sinapov2011Metrics]) -> Table:
    """Fig. 11 as a table: accuracy by number of behaviours, ours and the paper's."""
    by_n, ref_n = run.metrics["accuracy_by_n_behaviors"], _paper_by_n_behaviors(run)
    return Table(
        "Fig. 11: accuracy (%) by number of behaviours",
        ["behaviours", "ours", "paper"],
        [[int(n), plus_minus(v), f"{ref_n[int(n)]:.1f}" if int(n) in ref_n else MISSING] for n, v in by_n.items()],
    )


def behaviors_figure(run: ReportInput[Sinapov2011Metrics]) -> Figure:
    """Fig. 11: accuracy with 1..N behaviours, ours as a line and the paper's as points."""
    by_n, ref_n = run.metrics["accuracy_by_n_behaviors"], _paper_by_n_behaviors(run)
    ns = [int(n) for n in by_n]
    return Figure(
        "accuracy_by_n_behaviors",
        "Fig. 11: accuracy with 1..N behaviours applied to the test object (mean ± std over behaviour combinations)",
        lines(
            ns,
            {"ours": _means_stds([by_n[str(n)] for n in ns])},
            xlabel="behaviours performed",
            reference={"paper": (list(ref_n), list(ref_n.values()))} if ref_n else None,
            title="multiple behaviours",
        ),
    )


def objects_figure(run: ReportInput[Sinapov2011Metrics]) -> Figure:
    """Fig. 9: accuracy of the combined condition vs number of objects, one line per behaviour."""
    m = run.metrics
    comb = _combined(m)
    # [comb], not .get: comb is a condition of Table I's average row, and the run keys both
    # that row and accuracy_by_n_objects by every one of its conditions (the contract's docstring).
    obj = m["accuracy_by_n_objects"][comb]
    sizes = sorted({int(n) for b in obj for n in obj[b]})
    series = {b: _means_stds([obj[b][str(n)] for n in sizes]) for b in obj}
    return Figure(
        "accuracy_by_n_objects",
        f"Fig. 9: accuracy ({comb}) vs number of objects, mean ± std over random object subsets",
        lines(sizes, series, xlabel="objects", chance=[100 / n for n in sizes], title="scalability per behaviour"),
    )


def objects_mean_figure(run: ReportInput[Sinapov2011Metrics]) -> Figure:
    """Fig. 10: accuracy averaged over behaviours vs number of objects, one line per condition."""
    mean_obj = run.metrics["accuracy_by_n_objects_mean"]
    sizes = sorted({int(n) for c in mean_obj for n in mean_obj[c]})
    return Figure(
        "accuracy_by_n_objects_mean",
        "Fig. 10: accuracy averaged over behaviours vs number of objects, per modality condition",
        lines(
            sizes,
            {c: _means_stds([mean_obj[c][str(n)] for n in sizes]) for c in mean_obj},
            xlabel="objects",
            chance=[100 / n for n in sizes],
            title="scalability per modality condition",
        ),
    )


def _improvement_by_condition(m: Sinapov2011Metrics) -> Mapping[str, ConditionImprovement]:
    """Fig. 12 per condition; none where the pair protocol did not run (its metrics are empty then)."""
    return m["ri_same_vs_different"].get("by_condition", {})


def _greater(a: SpreadJSON, b: SpreadJSON) -> str:
    x, y = percent(a)[0], percent(b)[0]
    return MISSING if not (np.isfinite(x) and np.isfinite(y)) else ("yes" if x > y else "no")


def improvement_table(run: ReportInput[Sinapov2011Metrics]) -> Table:
    """Fig. 12 as a table: recognition improvement of the same behaviour twice vs two different ones."""
    return Table(
        "Fig. 12: recognition improvement (percentage points) of two executions, 5-fold CV with two trials per fold; "
        "the paper finds different > same",
        ["condition", "same behaviour twice", "two different behaviours", "different > same"],
        [
            [c, plus_minus(v["same"]), plus_minus(v["different"]), _greater(v["different"], v["same"])]
            for c, v in _improvement_by_condition(run.metrics).items()
        ],
    )


def improvement_figure(run: ReportInput[Sinapov2011Metrics]) -> Figure | None:
    """Fig. 12 as bars (none without conditions)."""
    by_c = _improvement_by_condition(run.metrics)
    conds = list(by_c)
    if not conds:
        return None
    means, stds = _means_stds([by_c[c]["same"] for c in conds] + [by_c[c]["different"] for c in conds])
    return Figure(
        "ri_same_vs_different",
        "Fig. 12: recognition improvement, same behaviour twice vs two different behaviours",
        bars_with_reference(
            [f"{c}: same" for c in conds] + [f"{c}: different" for c in conds],
            means,
            stds,
            ylabel="improvement (points)",
            title="recognition improvement",
            ylim=None,
        ),
    )


def fit_paragraphs(run: ReportInput[Sinapov2011Metrics]) -> list[str]:
    """Fig. 13's linear fit of improvement on disagreement, in words."""
    pts, fit = run.metrics["disagreement_points"], run.metrics["disagreement_fit"]
    if not fit:
        return ["Too few behaviour pairs for a fit."]
    # A fit that is not empty holds every key (DisagreementFit: all of them or none).
    return [
        f"Linear fit over all {len(pts)} points: improvement = {100 * fit['slope']:.1f} x disagreement "
        f"{100 * fit['intercept']:+.1f} points, r = {fit['r']:.2f}; per condition r: "
        + ", ".join(f"{c} {r:.2f}" for c, r in fit.get("r_by_condition", {}).items())
    ]


def disagreement_figure(run: ReportInput[Sinapov2011Metrics]) -> Figure | None:
    """Fig. 13: disagreement vs improvement of every behaviour pair, with the fit (none without a fit)."""
    pts, fit = run.metrics["disagreement_points"], run.metrics["disagreement_fit"]
    if not fit:
        return None
    # A fit that is not empty holds every key (DisagreementFit: all of them or none).
    groups = {
        c: (
            [p["disagreement"] for p in pts if p["condition"] == c],
            [100 * p["improvement"] for p in pts if p["condition"] == c],
        )
        for c in dict.fromkeys(p["condition"] for p in pts)
    }
    return Figure(
        "disagreement_vs_improvement",
        f"Fig. 13: disagreement vs recognition improvement for every behaviour pair and modality condition; "
        f"linear fit r = {fit['r']:.2f} (p = {fit['p']:.2g})",
        scatter_with_fit(
            groups,
            slope=100 * fit["slope"],
            intercept=100 * fit["intercept"],
            r=fit["r"],
            xlabel="disagreement",
            ylabel="improvement (points)",
            title="classifier diversity",
        ),
    )


def online_paragraphs(run: ReportInput[Sinapov2011Metrics]) -> list[str]:
    """How often each behaviour was chosen first by the online recogniser."""
    first = run.metrics["active_vs_random_by_k"]["active_first"]
    text = ", ".join(f"{b} {n}" for b, n in sorted(first.items(), key=lambda kv: -kv[1]) if n)
    return [f"First behaviour chosen (test items per behaviour): {text}."]


def online_table(run: ReportInput[Sinapov2011Metrics]) -> Table:
    """Accuracy after k behaviours: chosen online, random order, best fixed order."""
    on = run.metrics["active_vs_random_by_k"]
    return Table(
        "Online recogniser: accuracy (%) after k behaviours",
        ["k", "chosen online", "random order", "best fixed order"],
        [
            [k, percent_cell(a), percent_cell(r), percent_cell(f)]
            for k, a, r, f in zip(on["k"], on["active"], on["random"], on["best_fixed"], strict=True)
        ],
    )


def online_figure(run: ReportInput[Sinapov2011Metrics]) -> Figure:
    """The online table as lines."""
    on = run.metrics["active_vs_random_by_k"]
    return Figure(
        "active_vs_random_by_k",
        "Online recogniser: accuracy after k behaviours, next behaviour chosen by expected entropy reduction vs a "
        "random order (expectation over all orders) vs the best fixed order (chosen on the training folds)",
        lines(
            on["k"],
            {
                "chosen online": ([100 * v for v in on["active"]], None),
                "random order": ([100 * v for v in on["random"]], None),
                "best fixed order": ([100 * v for v in on["best_fixed"]], None),
            },
            xlabel="behaviours performed",
            title="choosing the next behaviour",
        ),
    )


def peers_table(run: ReportInput[Sinapov2011Metrics]) -> Table | None:
    """Every peer method's accuracy per behaviour and condition, and which is best (none without peers)."""
    peers = run.metrics["peers"]
    if not peers:
        return None
    methods = list(peers)
    rows = []
    for b in _behaviors(run.metrics):
        for c in _conditions(run.metrics):
            # [b]: every method has a row for every behaviour; .get(c): a behaviour without
            # streams of a condition's modalities has no cell for it.
            vals = [peers[meth][b].get(c) for meth in methods]
            means = [percent(v)[0] if v else float("nan") for v in vals]
            best = methods[int(np.nanargmax(means))] if np.isfinite(means).any() else MISSING
            rows.append([b, c, *[plus_minus(v) if v else MISSING for v in vals], PEER_NAMES.get(best, best)])
    return Table(
        "Accuracy (%) per behaviour and modality condition",
        ["behaviour", "condition", *[PEER_NAMES.get(x, x) for x in methods], "best"],
        rows,
    )


def peers_summary_table(run: ReportInput[Sinapov2011Metrics]) -> Table | None:
    """Each method's accuracy averaged over the behaviours, per condition, beside its wall time (none without peers).

    The wall time is each peer's work on every context from the vector sequences on, ours its
    SOMs and alignments (``peer_seconds``); runs from before it was recorded show none.
    """
    peers = run.metrics["peers"]
    if not peers:
        return None
    seconds = run.metrics.get("peer_seconds", {})
    conds = _conditions(run.metrics)
    behaviors = _behaviors(run.metrics)
    rows = []
    for meth in peers:
        cells = []
        for c in conds:
            means = [percent(peers[meth][b].get(c))[0] for b in behaviors]  # .get(c): as in peers_table
            finite = [m for m in means if np.isfinite(m)]
            # Only when every behaviour has the condition: a mean over some would not compare.
            cells.append(f"{np.mean(finite):.1f}" if finite and len(finite) == len(means) else MISSING)
        sec = seconds.get(meth)
        rows.append(
            [PEER_NAMES.get(meth, meth), *cells, MISSING if sec is None or not np.isfinite(sec) else f"{sec:.1f}"]
        )
    return Table(
        "Mean Table I accuracy (%) over the behaviours and wall time (s, summed over contexts)",
        ["method", *conds, "wall time (s)"],
        rows,
    )


SECTIONS = (
    SectionSpec(
        "Table I: one behaviour",
        paragraphs=[intro_paragraphs],
        tables=[table1, reliability_table],
        figures=[table1_figure],
    ),
    SectionSpec("Figs. 9-10: number of objects", figures=[objects_figure, objects_mean_figure]),
    SectionSpec("Fig. 11: several behaviours", tables=[behaviors_table], figures=[behaviors_figure]),
    SectionSpec("Fig. 12: same vs different behaviours", tables=[improvement_table], figures=[improvement_figure]),
    SectionSpec("Fig. 13: disagreement and improvement", paragraphs=[fit_paragraphs], figures=[disagreement_figure]),
    SectionSpec(
        "Beyond the paper: online recognition",
        paragraphs=[online_paragraphs],
        tables=[online_table],
        figures=[online_figure],
    ),
    SectionSpec(
        "Peers on the same folds",
        paragraphs=[
            "The same folds, the same reliability-weighted fusion of modalities, and for the k-NN peers "
            "the same k and inner cross-validation; numbers as measured, whichever wins. Wall time is each "
            "method's work from the vector sequences on, summed over the contexts: for ours its SOMs and "
            "alignments, for a peer its whole cross-validation, inner folds included."
        ],
        tables=[peers_summary_table, peers_table],
        optional=True,
    ),
)


def sinapov2011_sections(run: ReportInput[Sinapov2011Metrics]) -> list[Section]:
    """The report of a ``sinapov2011`` run."""
    return build_sections(SECTIONS, run)


def headline(run: ReportInput[Sinapov2011Metrics]) -> list[Table]:
    """Table I's average per condition with one behaviour, then accuracy with 1..N behaviours; ours and the paper's."""
    m, ref = run.metrics, run.reference
    paper_t1 = ref.get("table1", {}).get("average", {})
    ref_n = _paper_by_n_behaviors(run)
    rows = [[f"one behaviour, {c} (Table I average)", percent_cell(m["table1"]["average"][c]),
             MISSING if paper_t1.get(c) is None else f"{paper_t1[c]:.1f}"] for c in _conditions(m)]  # fmt: skip
    rows += [[f"{n} behaviour{'s' if int(n) > 1 else ''}, {_combined(m)} (Fig. 11)", plus_minus(v),
              f"{ref_n[int(n)]:.1f}" if int(n) in ref_n else MISSING]
             for n, v in m["accuracy_by_n_behaviors"].items()]  # fmt: skip
    return [Table(
        f"Object recognition accuracy (%; {m['n_objects']} objects, chance {100 * m['chance']:.1f}%), ours and the "
        "paper's",
        ["", "ours", "paper"],
        rows,
    )]  # fmt: skip


def demo_text(metrics: Mapping[str, Any], reference: Mapping[str, Any]) -> str:
    """The tables ``sensorimotor demo`` prints: Table I, Fig. 11 and the online recogniser, as plain text.

    Parameters
    ----------
    metrics : mapping
        A ``sinapov2011`` run's metrics (:class:`~sensorimotor.experiments.metrics.sinapov2011.Sinapov2011Metrics`),
        of which it prints ``table1`` (behaviour -> condition -> accuracy, a spread or, in the
        ``average`` row, a number), ``n_objects``, ``chance``, ``accuracy_by_n_behaviors`` and
        ``active_vs_random_by_k``; accuracies as fractions.
    reference : mapping
        The paper's numbers (``table1``, ``accuracy_by_n_behaviors``; percent), either may be absent.

    Returns
    -------
    str
        The lines, starting with an empty one and without a final newline (``print`` adds it).
    """
    # The demo command passes a finished run's metrics, which the runner checked against the contract.
    m = cast("Sinapov2011Metrics", metrics)
    t1 = m["table1"]
    conds = list(t1["average"])
    paper = reference.get("table1", {})
    lines = [
        "",
        f"Table I: accuracy (%) with one behaviour, ours on {m['n_objects']} objects "
        "(in brackets the paper's, on 50 real objects)",
        f"{'behaviour':<10}" + "".join(f"{c:>22}" for c in conds),
    ]
    for b, row in t1.items():
        cells = []
        for c in conds:
            v = row.get(c)  # a behaviour without streams of a condition's modalities has no cell for it
            ours = 100 * (v["mean"] if isinstance(v, Mapping) else v) if v is not None else float("nan")
            p = paper.get(b, {}).get(c)
            cells.append(f"{ours:>14.1f}" + (f" ({p:5.1f})" if p is not None else " " * 8))
        lines.append(f"{b:<10}" + "".join(cells))
    lines.append(f"chance: {100 * m['chance']:.1f}%")
    ref_n = reference.get("accuracy_by_n_behaviors", {})
    lines += ["", "Fig. 11: accuracy (%) with 1..N behaviours (mean ± std over behaviour combinations)"]
    for n, spread in m["accuracy_by_n_behaviors"].items():
        p = ref_n.get(n)
        paper_n = f"   (paper {p})" if p is not None else ""
        lines.append(f"  {n}: {100 * spread['mean']:5.1f} ± {100 * spread['std']:4.1f}{paper_n}")
    online = m["active_vs_random_by_k"]
    lines += ["", "Online recogniser: accuracy (%) after k behaviours, chosen / random order / best fixed order"]
    for k, a, r, f in zip(online["k"], online["active"], online["random"], online["best_fixed"], strict=True):
        lines.append(f"  k={k}: {100 * a:5.1f} / {100 * r:5.1f} / {100 * f:5.1f}")
    return "\n".join(lines)


register_headline("sinapov2011", headline)

register_report("sinapov2011", sinapov2011_sections)
