"""Report sections of each experiment (registered with :func:`section_builder`)."""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any

import numpy as np

from sensorimotor.evaluation.results import ExperimentResult
from sensorimotor.report.figures import bars_with_reference, heatmap
from sensorimotor.report.html import Figure, Section, Table, section_builder


def _pct(spread: Mapping[str, Any] | None) -> tuple[float, float]:
    if not spread or spread.get("mean") is None:
        return float("nan"), float("nan")
    return 100 * float(spread["mean"]), 100 * float(spread["std"] or 0.0)


def _pm(spread: Mapping[str, Any] | None) -> str:
    m, s = _pct(spread)
    return "—" if np.isnan(m) else f"{m:.1f} ± {s:.1f}"


@section_builder("recognition")
def recognition_sections(result: ExperimentResult, predictions: Mapping[str, list[Any]] | None) -> list[Section]:
    m, cfg = result.metrics, result.config
    ref = result.reference
    by_b_ref: dict[str, float] = ref.get("accuracy_by_behavior", {}).get("values", {}) if ref else {}
    all_ref = ref.get("accuracy_all_behaviors", {}).get("values") if ref else None
    applies = bool(ref) and str(result.data.get("name", "")).startswith("cy101")
    protocol = (
        "object-fold CV (fold k = object k of every category)"
        if cfg["target"] == "category"
        else "trial-fold CV (fold k = trial k of every object)"
    )
    intro = [
        f"{cfg['target'].capitalize()} recognition on {result.data.get('name')}: {m['n_classes']} classes "
        f"(chance {100 * m['chance']:.1f}%), {protocol}, {m['n_folds']} folds. "
        f"Per-context classifier: {cfg['classifier']}; reported fusion rule: {cfg['fusion']} "
        "(reliability weights from cross-validation inside the training folds only).",
        f"All behaviours fused: {_pm(m['accuracy_all_behaviors'])}%"
        + (f" (MOSAIC: {all_ref['mean']} ± {all_ref['std']}%)." if applies and all_ref else "."),
    ]
    if ref and not applies:
        intro.append("The paper's numbers are for CY101 and are not shown for this dataset.")
    behaviors = list(m["accuracy_by_behavior"])
    rows = []
    for b in behaviors:
        mean, std = _pct(m["accuracy_by_behavior"][b])
        r = by_b_ref.get(b) if applies else None
        rows.append(
            [b, f"{mean:.1f} ± {std:.1f}", "—" if r is None else f"{r:.1f}", "—" if r is None else f"{mean - r:+.1f}"]
        )
    mean_all, std_all = _pct(m["accuracy_all_behaviors"])
    rows.append(
        [
            "all behaviours",
            f"{mean_all:.1f} ± {std_all:.1f}",
            f"{all_ref['mean']:.1f} (MOSAIC)" if applies and all_ref else "—",
            f"{mean_all - all_ref['mean']:+.1f}" if applies and all_ref else "—",
        ]
    )
    table = Table(
        "Accuracy (%) per behaviour, all modalities fused; reference: Sinapov et al. 2014 SVM baseline",
        ["behaviour", "ours", "reference", "difference"],
        rows,
    )
    means = [_pct(m["accuracy_by_behavior"][b])[0] for b in behaviors]
    stds = [_pct(m["accuracy_by_behavior"][b])[1] for b in behaviors]
    fig = Figure(
        "accuracy_by_behavior",
        "Per-behaviour accuracy (all modalities fused), ours vs the Sinapov et al. 2014 baseline",
        bars_with_reference(
            behaviors,
            means,
            stds,
            reference=by_b_ref if applies else None,
            reference_label="Sinapov et al. 2014",
            chance=100 * m["chance"],
            title="accuracy by behaviour",
        ),
    )
    rules = list(m["accuracy_by_rule"])
    rule_rows = [[b] + [_pm(m["accuracy_by_rule"][r]["by_behavior"].get(b)) for r in rules] for b in behaviors] + [
        ["all behaviours"] + [_pm(m["accuracy_by_rule"][r]["all_behaviors"]) for r in rules]
    ]
    rule_table = Table("Accuracy (%) by fusion rule", ["behaviour", *rules], rule_rows)

    contexts = list(m["accuracy_by_context"])
    mods = list(dict.fromkeys(c.split("/", 1)[1] for c in contexts))
    grid = np.full((len(behaviors), len(mods)), np.nan)
    for c in contexts:
        b, mod = c.split("/", 1)
        if b in behaviors:
            grid[behaviors.index(b), mods.index(mod)] = _pct(m["accuracy_by_context"][c])[0]
    ctx_fig = Figure(
        "accuracy_by_context",
        "Single-context accuracy (%) by behaviour and modality",
        heatmap(behaviors, mods, grid, title="accuracy by context (%)"),
    )
    ctx_table = Table(
        "Single-context accuracy and reliability (inner-CV accuracy used as fusion weight), %",
        ["context", "accuracy", "reliability"],
        [[c, _pm(m["accuracy_by_context"][c]), _pm(m["reliability_by_context"].get(c))] for c in contexts],
    )
    return [
        Section("Summary", paragraphs=intro, tables=[table], figures=[fig]),
        Section("Fusion rules", tables=[rule_table]),
        Section("Single contexts", tables=[ctx_table], figures=[ctx_fig]),
    ]
