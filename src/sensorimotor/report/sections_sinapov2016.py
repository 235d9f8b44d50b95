"""Report sections of ``sinapov2016``: Table 1, tree contexts, Figs. 4-6, discovery methods compared."""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any

import numpy as np

from sensorimotor.evaluation.results import ExperimentResult
from sensorimotor.report.figures import bars_with_reference, lines
from sensorimotor.report.html import Figure, Section, Table, section_builder
from sensorimotor.report.sections import _pm

_CLF_LABEL = {"knn": "k-NN", "svm": "SVM", "tree": "Decision Tree"}


def _num(value: Any, fmt: str = "{:.1f}", scale: float = 100.0) -> str:
    if value is None or (isinstance(value, float) and not np.isfinite(value)):
        return "—"
    return fmt.format(scale * float(value))


@section_builder("sinapov2016")
def sinapov2016_sections(result: ExperimentResult, predictions: Mapping[str, list[Any]] | None) -> list[Section]:
    m, cfg, ref = result.metrics, result.config, result.reference or {}
    concepts: list[str] = m["concepts"]
    main = m["main_method"]
    clfs = list(cfg["classifiers"])
    units = m["units"]
    paper1 = ref.get("order_recognition", {})
    th_text = ", ".join(f"{c} {m['thresholds'][c]:.4g} {units[c]}" for c in concepts)
    intro = [
        f"{result.data.get('name')}: {m['n_objects']} objects, {len(m['contexts'])} contexts "
        f"({', '.join(m['contexts'])}). Orders discovered per context by the {main} method from kNN-count "
        f"similarities (k = {cfg['k']}, PCA to {cfg['pca_variance']} of the variance).",
        f"Per concept and run: {cfg['n_positive']} positive and {cfg['n_negative']} negative series of "
        f"{cfg['series_length']} objects, {cfg['n_folds']}-fold CV, {cfg['n_runs']} runs; thresholds (the data's "
        f"units): {th_text}. The paper's thresholds are {ref.get('thresholds', {})}.",
        "The paper's numbers are for its own robot and 32 objects; on other data only the shape compares.",
    ]
    checks = Table(
        "The paper's findings and ours (percent)",
        ["finding", "paper", "ours", "holds"],
        [[c["fact"], c["paper"], c["ours"], "yes" if c["holds"] else "no"] for c in m["shape_checks"]],
    )
    std = m.get("order_recognition_std", {})
    t1 = Table(
        f"Table 1: order recognition accuracy (%), {main} orders — ours (mean ± std over runs) and the paper's",
        [
            "concept",
            *[f"{_CLF_LABEL.get(n, n)} (ours)" for n in clfs],
            *[f"{_CLF_LABEL.get(n, n)} (paper)" for n in clfs],
        ],
        [
            [
                c,
                *[f"{100 * m['order_recognition'][c][n]:.2f} ± {100 * std.get(c, {}).get(n, 0.0):.2f}" for n in clfs],
                *[_num(paper1.get(c, {}).get(n), "{:.2f}", 1.0) for n in clfs],
            ]
            for c in concepts
        ],
    )
    fig1 = Figure(
        "order_recognition_tree",
        "Table 1 as bars: decision-tree accuracy per concept, ours and the paper's",
        bars_with_reference(
            concepts,
            [100 * m["order_recognition"][c]["tree"] for c in concepts],
            [100 * std.get(c, {}).get("tree", 0.0) for c in concepts],
            reference={c: paper1[c]["tree"] for c in concepts if c in paper1} or None,
            reference_label="Sinapov et al. 2016",
            chance=50.0,
            title="decision tree",
        ),
    )
    tc = m["tree_contexts"]
    t_tree = Table(
        "Decision tree: root context (share of runs), share of series decided at the root, top contexts by "
        "importance; the paper: " + "; ".join(f"{k}: {v}" for k, v in ref.get("tree_contexts", {}).items()),
        ["concept", "root context", "decided at root (%)", "most important contexts"],
        [
            [
                c,
                ", ".join(f"{k} ({100 * v:.0f}%)" for k, v in list(tc[c]["root"].items())[:3]),
                _num(tc[c]["root_decision_share"]),
                ", ".join(f"{k} ({v:.2f})" for k, v in tc[c]["importance"].items()),
            ]
            for c in concepts
        ],
    )

    by_method = m["order_recognition_by_method"]
    best_rho = m["spearman_best"]
    t_methods = Table(
        "Discovery methods compared: recognition accuracy (%) per classifier and the best |Spearman rho| of any "
        "context's order with the property",
        ["concept", "method", *[_CLF_LABEL.get(n, n) for n in clfs], "best |rho|"],
        [
            [c, me, *[_pm(by_method[me][c][n]) for n in clfs], _num(best_rho[me][c], "{:.2f}", 1.0)]
            for c in concepts
            for me in by_method
        ],
    )
    sp = m["spearman_by_context"]
    methods = list(sp)
    t_rho = Table(
        "Spearman's rho between each context's order and each property (signed; the orientation of an order "
        "is arbitrary)",
        ["context", *[f"{c} ({me})" for c in concepts for me in methods], *[f"clusters ({me})" for me in methods]],
        [
            [
                cn,
                *[_num(sp[me][cn][c], "{:+.2f}", 1.0) for c in concepts for me in methods],
                *[m["n_clusters"][me][cn] for me in methods],
            ]
            for cn in m["contexts"]
        ],
    )

    sweep = m["threshold_sweep"]
    factors = [r["factor"] for r in sweep[concepts[0]]] if concepts else []
    series = {
        c: (
            [100 * (r["accuracy"]["mean"] or np.nan) for r in sweep[c]],
            [100 * (r["accuracy"]["std"] or 0.0) for r in sweep[c]],
        )
        for c in concepts
    }
    fig5 = Figure(
        "threshold_sweep",
        "Fig. 5: decision-tree accuracy as the threshold changes (x: multiples of each concept's threshold)",
        lines(factors, series, xlabel="threshold / default threshold", chance=50.0),
    )
    t5 = Table(
        "Fig. 5: accuracy (%) by threshold (in the data's units), and how many positive series exist",
        ["concept", "threshold", "positive series", "accuracy"],
        [
            [c, f"{r['threshold']:.4g} {units[c]}", f"{r['positive_series']:.0f}", _pm(r["accuracy"])]
            for c in concepts
            for r in sweep[c]
        ],
    )

    hist = m["insertion_error_histogram"]
    hist_g = m["insertion_error_histogram_given_concept"]
    L = int(cfg["series_length"])
    fig6 = Figure(
        "insertion_errors",
        "Fig. 6: insertion errors |chosen - true slot| (share of tasks, %), concept not given (max over every "
        "concept's tree, the paper's rule)",
        lines(
            list(range(L)),
            {c: ([100 * v / max(sum(hist[c]), 1) for v in hist[c]], None) for c in concepts},
            xlabel="|error| (slots)",
            ylabel="tasks (%)",
        ),
    )
    paper_ins = ref.get("insertion_within_one", {})
    t6 = Table(
        "Fig. 6: insertion — error histogram (tasks) and share with |error| <= 1 (%)",
        ["concept", "histogram (any concept)", "<= 1 (any)", "histogram (concept given)", "<= 1 (given)", "paper <= 1"],
        [
            [
                c,
                " ".join(str(v) for v in hist[c]),
                _num(m["insertion_within_one"][c]),
                " ".join(str(v) for v in hist_g[c]),
                _num(m["insertion_within_one_given_concept"][c]),
                _num(paper_ins.get(c), "{:.0f}", 1.0),
            ]
            for c in concepts
        ],
    )

    ins_by = m.get("insertion_within_one_by_method", {})
    t6m = Table(
        "Insertion |error| <= 1 (%) by discovery method (the same tasks), concept not given / given",
        ["concept", *[f"{me} ({mode})" for me in ins_by for mode in ("any", "given")]],
        [[c, *[_num(ins_by[me][mode].get(c)) for me in ins_by for mode in ("any", "given")]] for c in concepts],
    )

    bl, raw = m["recognition_by_length"], m.get("recognition_by_length_raw", {})
    lengths = sorted({int(k) for c in concepts for k in bl[c]})
    t_len = Table(
        f"Beyond the paper: decision trees trained on series of {L} recognising series of other lengths (%); "
        "'per pair': the distance divided by length^2, 'raw': the paper's distance",
        ["concept", "distance", *[str(n) for n in lengths]],
        [[c, "per pair", *[_pm(bl[c].get(str(n))) for n in lengths]] for c in concepts]
        + [[c, "raw", *[_pm(raw[c].get(str(n))) for n in lengths]] for c in concepts if c in raw],
    )

    figs4: list[Figure] = []
    rows4: list[list[Any]] = []
    for c, ex in m["example_orders"].items():
        means = ex["means"]
        figs4.append(
            Figure(
                f"example_order_{c}",
                f"Fig. 4: mean {c} of each cluster along the {main} order of {ex['context']} (rho {ex['rho']:+.2f})",
                lines(
                    list(range(len(means))),
                    {f"{c} ({units[c]})": (means, None)},
                    xlabel="position on the path",
                    ylabel=f"{c} ({units[c]})",
                    ylim=None,
                ),
            )
        )
        for k, (objs, mean) in enumerate(zip(ex["clusters"], means, strict=True)):
            rows4.append([c, ex["context"], k, f"{mean:.3g}", ", ".join(objs)])
    t4 = Table(
        "Fig. 4: the order of the context whose order best follows each property (clusters in path order)",
        ["concept", "context", "position", "mean", "objects"],
        rows4,
    )
    return [
        Section("Summary", paragraphs=intro, tables=[checks]),
        Section("Order recognition (Table 1)", tables=[t1, t_tree], figures=[fig1]),
        Section("Threshold sweep (Fig. 5)", tables=[t5], figures=[fig5]),
        Section("Object insertion (Fig. 6)", tables=[t6, t6m], figures=[fig6]),
        Section("Discovered orders (Fig. 4)", tables=[t4], figures=figs4),
        Section("Which discovery method to trust", tables=[t_methods, t_rho]),
        Section("Series of other lengths", tables=[t_len]),
    ]
