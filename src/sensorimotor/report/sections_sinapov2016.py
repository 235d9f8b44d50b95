"""Report sections of ``sinapov2016``: Table 1, tree contexts, Figs. 4-6, discovery methods compared."""

from __future__ import annotations

from typing import TYPE_CHECKING, Any, Literal

import numpy as np

from sensorimotor.report.figures import bars_with_reference, lines
from sensorimotor.report.formatting import plus_minus, scaled, yes_no
from sensorimotor.report.registry import register_headline, register_report
from sensorimotor.report.types import Figure, ReportInput, Section, SectionSpec, Table, build_sections

if TYPE_CHECKING:
    from sensorimotor.experiments.metrics.sinapov2016 import Sinapov2016Metrics

_CLF_LABEL = {"knn": "k-NN", "svm": "SVM", "tree": "Decision Tree"}


def _label(classifier: str) -> str:
    return _CLF_LABEL.get(classifier, classifier)


def intro_paragraphs(run: ReportInput[Sinapov2016Metrics]) -> list[str]:
    """Objects, contexts, the discovery method, series and thresholds."""
    m, cfg, ref = run.metrics, run.config, run.reference
    th_text = ", ".join(f"{c} {m['thresholds'][c]:.4g} {m['units'][c]}" for c in m["concepts"])
    return [
        f"{run.data.get('name')}: {m['n_objects']} objects, {len(m['contexts'])} contexts "
        f"({', '.join(m['contexts'])}). Orders discovered per context by the {m['main_method']} method from kNN-count "
        f"similarities (k = {cfg['k']}, PCA to {cfg['pca_variance']} of the variance).",
        f"Per concept and run: {cfg['n_positive']} positive and {cfg['n_negative']} negative series of "
        f"{cfg['series_length']} objects, {cfg['n_folds']}-fold CV, {cfg['n_runs']} runs; thresholds (the data's "
        f"units): {th_text}. The paper's thresholds are "
        f"{', '.join(f'{c} {v}' for c, v in ref.get('thresholds', {}).items()) or 'not given'}.",
        "The paper's numbers are for its own robot and 32 objects; on other data only the shape compares.",
    ]


def checks_table(run: ReportInput[Sinapov2016Metrics]) -> Table:
    """The paper's findings, ours beside them, and whether each holds."""
    return Table(
        "The paper's findings and ours (percent)",
        ["finding", "paper", "ours", "holds"],
        [[c["fact"], c["paper"], c["ours"], yes_no(c["holds"])] for c in run.metrics["shape_checks"]],
    )


def order_recognition_table(run: ReportInput[Sinapov2016Metrics]) -> Table:
    """Table 1: order recognition accuracy per concept and classifier, ours and the paper's."""
    m, clfs = run.metrics, list(run.config["classifiers"])
    std = m["order_recognition_std"]
    paper = run.reference.get("order_recognition", {})
    return Table(
        f"Table 1: order recognition accuracy (%), {m['main_method']} orders — ours (mean ± std over runs) and "
        "the paper's",
        ["concept", *[f"{_label(n)} (ours)" for n in clfs], *[f"{_label(n)} (paper)" for n in clfs]],
        [
            [
                c,
                *[f"{100 * m['order_recognition'][c][n]:.2f} ± {100 * std.get(c, {}).get(n, 0.0):.2f}" for n in clfs],
                *[scaled(paper.get(c, {}).get(n), "{:.2f}", 1.0) for n in clfs],
            ]
            for c in m["concepts"]
        ],
    )


def order_recognition_figure(run: ReportInput[Sinapov2016Metrics]) -> Figure:
    """Table 1's decision-tree column as bars beside the paper's."""
    m = run.metrics
    concepts, std = m["concepts"], m["order_recognition_std"]
    paper = run.reference.get("order_recognition", {})
    return Figure(
        "order_recognition_tree",
        "Table 1 as bars: decision-tree accuracy per concept, ours and the paper's",
        bars_with_reference(
            concepts,
            [100 * m["order_recognition"][c]["tree"] for c in concepts],
            [100 * std.get(c, {}).get("tree", 0.0) for c in concepts],
            reference={c: paper[c]["tree"] for c in concepts if c in paper} or None,
            reference_label="Sinapov et al. 2016",
            chance=50.0,
            title="decision tree",
        ),
    )


def tree_contexts_table(run: ReportInput[Sinapov2016Metrics]) -> Table:
    """Which contexts the decision trees split on first and weigh most."""
    tc = run.metrics["tree_contexts"]
    return Table(
        "Decision tree: root context (share of runs), share of series decided at the root, top contexts by "
        "importance; the paper: " + "; ".join(f"{k}: {v}" for k, v in run.reference.get("tree_contexts", {}).items()),
        ["concept", "root context", "decided at root (%)", "most important contexts"],
        [
            [
                c,
                ", ".join(f"{k} ({100 * v:.0f}%)" for k, v in list(tc[c]["root"].items())[:3]),
                scaled(tc[c]["root_decision_share"]),
                ", ".join(f"{k} ({v:.2f})" for k, v in tc[c]["importance"].items()),
            ]
            for c in run.metrics["concepts"]
        ],
    )


def methods_table(run: ReportInput[Sinapov2016Metrics]) -> Table:
    """Every discovery method: recognition accuracy per classifier and its best |Spearman rho|."""
    m, clfs = run.metrics, list(run.config["classifiers"])
    by_method, best_rho = m["order_recognition_by_method"], m["spearman_best"]
    return Table(
        "Discovery methods compared: recognition accuracy (%) per classifier and the best |Spearman rho| of any "
        "context's order with the property",
        ["concept", "method", *[_label(n) for n in clfs], "best |rho|"],
        [
            [c, me, *[plus_minus(by_method[me][c][n]) for n in clfs], scaled(best_rho[me][c], "{:.2f}", 1.0)]
            for c in m["concepts"]
            for me in by_method
        ],
    )


def spearman_table(run: ReportInput[Sinapov2016Metrics]) -> Table:
    """Spearman's rho of every context's order with every property, and the cluster counts, per method."""
    m = run.metrics
    sp, concepts = m["spearman_by_context"], m["concepts"]
    methods = list(sp)
    return Table(
        "Spearman's rho between each context's order and each property (signed; the orientation of an order "
        "is arbitrary)",
        ["context", *[f"{c} ({me})" for c in concepts for me in methods], *[f"clusters ({me})" for me in methods]],
        [
            [
                cn,
                *[scaled(sp[me][cn][c], "{:+.2f}", 1.0) for c in concepts for me in methods],
                *[m["n_clusters"][me][cn] for me in methods],
            ]
            for cn in m["contexts"]
        ],
    )


def threshold_table(run: ReportInput[Sinapov2016Metrics]) -> Table:
    """Fig. 5 as a table: accuracy and positive series by threshold."""
    m = run.metrics
    sweep, units = m["threshold_sweep"], m["units"]
    return Table(
        "Fig. 5: accuracy (%) by threshold (in the data's units), and how many positive series exist",
        ["concept", "threshold", "positive series", "accuracy"],
        [
            [c, f"{r['threshold']:.4g} {units[c]}", f"{r['positive_series']:.0f}", plus_minus(r["accuracy"])]
            for c in m["concepts"]
            for r in sweep[c]
        ],
    )


def threshold_figure(run: ReportInput[Sinapov2016Metrics]) -> Figure:
    """Fig. 5: decision-tree accuracy as each concept's threshold is scaled."""
    sweep, concepts = run.metrics["threshold_sweep"], run.metrics["concepts"]
    factors = [r["factor"] for r in sweep[concepts[0]]] if concepts else []
    series = {
        c: (
            [100 * (r["accuracy"]["mean"] or np.nan) for r in sweep[c]],
            [100 * (r["accuracy"]["std"] or 0.0) for r in sweep[c]],
        )
        for c in concepts
    }
    return Figure(
        "threshold_sweep",
        "Fig. 5: decision-tree accuracy as the threshold changes (x: multiples of each concept's threshold)",
        lines(factors, series, xlabel="threshold / default threshold", chance=50.0),
    )


def insertion_table(run: ReportInput[Sinapov2016Metrics]) -> Table:
    """Fig. 6 as a table: insertion error histograms and the share within one slot."""
    m = run.metrics
    hist, hist_g = m["insertion_error_histogram"], m["insertion_error_histogram_given_concept"]
    paper = run.reference.get("insertion_within_one", {})
    return Table(
        "Fig. 6: insertion — error histogram (tasks) and share with |error| <= 1 (%)",
        ["concept", "histogram (any concept)", "<= 1 (any)", "histogram (concept given)", "<= 1 (given)", "paper <= 1"],
        [
            [
                c,
                " ".join(str(v) for v in hist[c]),
                scaled(m["insertion_within_one"][c]),
                " ".join(str(v) for v in hist_g[c]),
                scaled(m["insertion_within_one_given_concept"][c]),
                scaled(paper.get(c), "{:.0f}", 1.0),
            ]
            for c in m["concepts"]
        ],
    )


def insertion_by_method_table(run: ReportInput[Sinapov2016Metrics]) -> Table:
    """Insertion within one slot per discovery method, concept not given and given."""
    ins_by = run.metrics["insertion_within_one_by_method"]
    modes: tuple[Literal["any"], Literal["given"]] = ("any", "given")
    return Table(
        "Insertion |error| <= 1 (%) by discovery method (the same tasks), concept not given / given",
        ["concept", *[f"{me} ({mode})" for me in ins_by for mode in modes]],
        [[c, *[scaled(ins_by[me][mode].get(c)) for me in ins_by for mode in modes]] for c in run.metrics["concepts"]],
    )


def insertion_figure(run: ReportInput[Sinapov2016Metrics]) -> Figure:
    """Fig. 6: the insertion error histogram of every concept, as shares of the tasks."""
    hist = run.metrics["insertion_error_histogram"]
    return Figure(
        "insertion_errors",
        "Fig. 6: insertion errors |chosen - true slot| (share of tasks, %), concept not given (max over every "
        "concept's tree, the paper's rule)",
        lines(
            list(range(int(run.config["series_length"]))),
            {c: ([100 * v / max(sum(hist[c]), 1) for v in hist[c]], None) for c in run.metrics["concepts"]},
            xlabel="|error| (slots)",
            ylabel="tasks (%)",
        ),
    )


def example_orders_table(run: ReportInput[Sinapov2016Metrics]) -> Table:
    """Fig. 4 as a table: the clusters of each concept's best-following order, in path order."""
    rows: list[list[Any]] = [
        [c, ex["context"], k, f"{mean:.3g}", ", ".join(objs)]
        for c, ex in run.metrics["example_orders"].items()
        for k, (objs, mean) in enumerate(zip(ex["clusters"], ex["means"], strict=True))
    ]
    return Table(
        "Fig. 4: the order of the context whose order best follows each property (clusters in path order)",
        ["concept", "context", "position", "mean", "objects"],
        rows,
    )


def example_order_figures(run: ReportInput[Sinapov2016Metrics]) -> list[Figure]:
    """Fig. 4: the property's mean along each concept's best-following order."""
    m = run.metrics
    units = m["units"]
    return [
        Figure(
            f"example_order_{c}",
            f"Fig. 4: mean {c} of each cluster along the {m['main_method']} order of {ex['context']} "
            f"(rho {ex['rho']:+.2f})",
            lines(
                list(range(len(ex["means"]))),
                {f"{c} ({units[c]})": (ex["means"], None)},
                xlabel="position on the path",
                ylabel=f"{c} ({units[c]})",
                ylim=None,
            ),
        )
        for c, ex in m["example_orders"].items()
    ]


def lengths_table(run: ReportInput[Sinapov2016Metrics]) -> Table:
    """Beyond the paper: trees trained on one series length recognising series of other lengths."""
    m = run.metrics
    concepts = m["concepts"]
    bl, raw = m["recognition_by_length"], m["recognition_by_length_raw"]
    lengths = sorted({int(k) for c in concepts for k in bl[c]})
    return Table(
        f"Beyond the paper: decision trees trained on series of {int(run.config['series_length'])} recognising "
        "series of other lengths (%); 'per pair': the distance divided by length^2, 'raw': the paper's distance",
        ["concept", "distance", *[str(n) for n in lengths]],
        [[c, "per pair", *[plus_minus(bl[c].get(str(n))) for n in lengths]] for c in concepts]
        + [[c, "raw", *[plus_minus(raw[c].get(str(n))) for n in lengths]] for c in concepts if c in raw],
    )


SECTIONS = (
    SectionSpec("Summary", paragraphs=[intro_paragraphs], tables=[checks_table]),
    SectionSpec(
        "Order recognition (Table 1)",
        tables=[order_recognition_table, tree_contexts_table],
        figures=[order_recognition_figure],
    ),
    SectionSpec("Threshold sweep (Fig. 5)", tables=[threshold_table], figures=[threshold_figure]),
    SectionSpec(
        "Object insertion (Fig. 6)", tables=[insertion_table, insertion_by_method_table], figures=[insertion_figure]
    ),
    SectionSpec("Discovered orders (Fig. 4)", tables=[example_orders_table], figures=[example_order_figures]),
    SectionSpec("Which discovery method to trust", tables=[methods_table, spearman_table]),
    SectionSpec("Series of other lengths", tables=[lengths_table]),
)


def sinapov2016_sections(run: ReportInput[Sinapov2016Metrics]) -> list[Section]:
    """The report of a ``sinapov2016`` run."""
    return build_sections(SECTIONS, run)


def headline(run: ReportInput[Sinapov2016Metrics]) -> list[Table]:
    """Table 1: order recognition accuracy per concept and classifier, ours and the paper's."""
    return [order_recognition_table(run)]


register_headline("sinapov2016", headline)

register_report("sinapov2016", sinapov2016_sections)
