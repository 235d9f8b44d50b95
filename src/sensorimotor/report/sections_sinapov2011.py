"""Report sections of ``sinapov2011``: Table I and Figs. 9-13 beside the paper, and the online recogniser."""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any

import numpy as np

from sensorimotor.evaluation.results import ExperimentResult
from sensorimotor.report.figures import bars_with_reference, lines, scatter_with_fit
from sensorimotor.report.html import Figure, Section, Table, section_builder
from sensorimotor.report.sections import _pct, _pm


def _cell(value: Any) -> str:
    if isinstance(value, Mapping):
        return _pm(value)
    if value is None or not np.isfinite(float(value)):
        return "—"
    return f"{100 * float(value):.1f}"


@section_builder("sinapov2011")
def sinapov2011_sections(result: ExperimentResult, predictions: Mapping[str, list[Any]] | None) -> list[Section]:
    m, cfg, ref = result.metrics, result.config, result.reference or {}
    t1 = m["table1"]
    conds = list(t1["average"])
    paper = ref.get("table1", {})
    behaviors = [b for b in t1 if b != "average"]
    units = m.get("modality_units", {})
    unit_lines = [
        f"{mod}: SOM quantisation error {u['quantization_error']:.3f}, topographic error {u['topographic_error']:.3f}, "
        f"mean sequence length {u['mean_length']:.0f}, gap cost {u['gap']:.3f}; alignment {u['seconds_align']:.1f} s "
        f"({u['gcups']:.1f} GCUPS), SOM {u['seconds_som']:.1f} s, loading and features {u['seconds_load']:.1f} s"
        for mod, u in units.items()
    ]
    intro = [
        f"{m['n_objects']} objects (chance {100 * m['chance']:.1f}%), {m['n_folds']}-fold trial cross-validation; "
        f"{cfg['k']}-NN over Needleman-Wunsch distances of {cfg['som_rows']}x{cfg['som_cols']} SOM token sequences "
        f"({cfg['costs']} substitution costs); modalities fused by reliability-weighted sums, the weights estimated "
        "inside the training folds only. The paper's numbers come from a real Barrett WAM and its own 50 objects; "
        "ours from the data named above, so they are compared in shape, not expected to match digit for digit.",
        *unit_lines,
    ]
    header = ["behaviour"]
    for c in conds:
        header += [f"{c} (ours)", f"{c} (paper)"] if any(c in v for v in paper.values()) else [f"{c} (ours)"]
    rows = []
    for b in [*behaviors, "average"]:
        row = [b]
        for c in conds:
            row.append(_cell(t1[b].get(c)))
            if any(c in v for v in paper.values()):
                p = paper.get(b, {}).get(c)
                row.append("—" if p is None else f"{p:.1f}")
        rows.append(row)
    table1 = Table("Table I: object recognition accuracy (%) with one behaviour", header, rows)
    comb = "combined" if "combined" in conds else conds[0]
    fig_t1 = Figure(
        "table1_combined",
        f"Table I, {comb}: ours vs the paper",
        bars_with_reference(
            behaviors,
            [_pct(t1[b][comb])[0] for b in behaviors],
            [_pct(t1[b][comb])[1] for b in behaviors],
            reference={b: v[comb] for b, v in paper.items() if comb in v} or None,
            reference_label="Sinapov et al. 2011",
            chance=100 * m["chance"],
            title=f"accuracy by behaviour ({comb})",
        ),
    )
    rel = m.get("reliability_by_context", {})
    rel_table = Table(
        "Reliability weights (inner-CV accuracy on the training folds), %",
        ["context", "weight"],
        [[c, _pm(v)] for c, v in rel.items()],
    )

    by_n = m["accuracy_by_n_behaviors"]
    ns = [int(n) for n in by_n]
    ref_n = {int(k): v for k, v in ref.get("accuracy_by_n_behaviors", {}).items()}
    fig11 = Figure(
        "accuracy_by_n_behaviors",
        "Fig. 11: accuracy with 1..N behaviours applied to the test object (mean ± std over behaviour combinations)",
        lines(
            ns,
            {"ours": ([_pct(by_n[str(n)])[0] for n in ns], [_pct(by_n[str(n)])[1] for n in ns])},
            xlabel="behaviours performed",
            reference={"paper": (list(ref_n), list(ref_n.values()))} if ref_n else None,
            title="multiple behaviours",
        ),
    )
    n_table = Table(
        "Fig. 11: accuracy (%) by number of behaviours",
        ["behaviours", "ours", "paper"],
        [[n, _pm(by_n[str(n)]), f"{ref_n[n]:.1f}" if n in ref_n else "—"] for n in ns],
    )

    figs_obj = []
    obj = m["accuracy_by_n_objects"]
    if comb in obj:
        sizes = sorted({int(n) for b in obj[comb] for n in obj[comb][b]})
        series = {
            b: ([_pct(obj[comb][b][str(n)])[0] for n in sizes], [_pct(obj[comb][b][str(n)])[1] for n in sizes])
            for b in obj[comb]
        }
        figs_obj.append(
            Figure(
                "accuracy_by_n_objects",
                f"Fig. 9: accuracy ({comb}) vs number of objects, mean ± std over random object subsets",
                lines(
                    sizes, series, xlabel="objects", chance=[100 / n for n in sizes], title="scalability per behaviour"
                ),
            )
        )
    mean_obj = m["accuracy_by_n_objects_mean"]
    sizes = sorted({int(n) for c in mean_obj for n in mean_obj[c]})
    figs_obj.append(
        Figure(
            "accuracy_by_n_objects_mean",
            "Fig. 10: accuracy averaged over behaviours vs number of objects, per modality condition",
            lines(
                sizes,
                {
                    c: ([_pct(mean_obj[c][str(n)])[0] for n in sizes], [_pct(mean_obj[c][str(n)])[1] for n in sizes])
                    for c in mean_obj
                },
                xlabel="objects",
                chance=[100 / n for n in sizes],
                title="scalability per modality condition",
            ),
        )
    )

    ri = m["ri_same_vs_different"] or {"by_condition": {}}

    def _gt(a: Mapping[str, Any], b: Mapping[str, Any]) -> str:
        x, y = _pct(a)[0], _pct(b)[0]
        return "—" if not (np.isfinite(x) and np.isfinite(y)) else ("yes" if x > y else "no")

    ri_rows = [
        [c, _pm(v["same"]), _pm(v["different"]), _gt(v["different"], v["same"])] for c, v in ri["by_condition"].items()
    ]
    ri_table = Table(
        "Fig. 12: recognition improvement (percentage points) of two executions, 5-fold CV with two trials per fold; "
        "the paper finds different > same",
        ["condition", "same behaviour twice", "two different behaviours", "different > same"],
        ri_rows,
    )
    conds_ri = list(ri["by_condition"])
    fig12 = (
        None
        if not conds_ri
        else Figure(
            "ri_same_vs_different",
            "Fig. 12: recognition improvement, same behaviour twice vs two different behaviours",
            bars_with_reference(
                [f"{c}: same" for c in conds_ri] + [f"{c}: different" for c in conds_ri],
                [_pct(ri["by_condition"][c]["same"])[0] for c in conds_ri]
                + [_pct(ri["by_condition"][c]["different"])[0] for c in conds_ri],
                [_pct(ri["by_condition"][c]["same"])[1] for c in conds_ri]
                + [_pct(ri["by_condition"][c]["different"])[1] for c in conds_ri],
                ylabel="improvement (points)",
                title="recognition improvement",
                ylim=None,
            ),
        )
    )
    pts = m["disagreement_points"]
    fit = m["disagreement_fit"]
    groups = {
        c: (
            [p["disagreement"] for p in pts if p["condition"] == c],
            [100 * p["improvement"] for p in pts if p["condition"] == c],
        )
        for c in dict.fromkeys(p["condition"] for p in pts)
    }
    figs13 = []
    if fit:
        figs13.append(
            Figure(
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
        )
    fit_par = [
        f"Linear fit over all {len(pts)} points: improvement = {100 * fit['slope']:.1f} x disagreement "
        f"{100 * fit['intercept']:+.1f} points, r = {fit['r']:.2f}; per condition r: "
        + ", ".join(f"{c} {r:.2f}" for c, r in fit.get("r_by_condition", {}).items())
        if fit
        else "Too few behaviour pairs for a fit."
    ]

    online = m["active_vs_random_by_k"]
    ks = online["k"]
    fig_on = Figure(
        "active_vs_random_by_k",
        "Online recogniser: accuracy after k behaviours, next behaviour chosen by expected entropy reduction vs a "
        "random order (expectation over all orders) vs the best fixed order (chosen on the training folds)",
        lines(
            ks,
            {
                "chosen online": ([100 * v for v in online["active"]], None),
                "random order": ([100 * v for v in online["random"]], None),
                "best fixed order": ([100 * v for v in online["best_fixed"]], None),
            },
            xlabel="behaviours performed",
            title="choosing the next behaviour",
        ),
    )
    on_table = Table(
        "Online recogniser: accuracy (%) after k behaviours",
        ["k", "chosen online", "random order", "best fixed order"],
        [
            [k, _cell(a), _cell(r), _cell(f)]
            for k, a, r, f in zip(ks, online["active"], online["random"], online["best_fixed"], strict=True)
        ],
    )
    peer_sections = []
    peers = m.get("peers") or {}
    if peers:
        names = {
            "ours": "ours (SOM + Needleman-Wunsch k-NN)",
            "dtw-knn": "DTW k-NN (tslearn)",
            "svm-summary": "SVM on summary features",
        }
        methods = list(peers)
        prow = []
        for b in behaviors:
            for c in conds:
                vals = [peers[meth].get(b, {}).get(c) for meth in methods]
                means = [_pct(v)[0] if v else float("nan") for v in vals]
                best = methods[int(np.nanargmax(means))] if np.isfinite(means).any() else "—"
                prow.append([b, c, *[_pm(v) if v else "—" for v in vals], names.get(best, best)])
        peer_sections.append(
            Section(
                "Peers on the same folds",
                paragraphs=[
                    "The same folds, the same reliability-weighted fusion of modalities, and for the k-NN peers "
                    "the same k and inner cross-validation; numbers as measured, whichever wins."
                ],
                tables=[
                    Table(
                        "Accuracy (%) per behaviour and modality condition",
                        ["behaviour", "condition", *[names.get(x, x) for x in methods], "best"],
                        prow,
                    )
                ],
            )
        )
    first = ", ".join(f"{b} {n}" for b, n in sorted(online["active_first"].items(), key=lambda kv: -kv[1]) if n)
    return [
        Section("Table I: one behaviour", paragraphs=intro, tables=[table1, rel_table], figures=[fig_t1]),
        Section("Figs. 9-10: number of objects", figures=figs_obj),
        Section("Fig. 11: several behaviours", tables=[n_table], figures=[fig11]),
        Section("Fig. 12: same vs different behaviours", tables=[ri_table], figures=[fig12] if fig12 else []),
        Section("Fig. 13: disagreement and improvement", paragraphs=fit_par, figures=figs13),
        Section(
            "Beyond the paper: online recognition",
            paragraphs=[f"First behaviour chosen (test items per behaviour): {first}."],
            tables=[on_table],
            figures=[fig_on],
        ),
        *peer_sections,
    ]
