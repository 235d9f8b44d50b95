"""Report sections of ``recognition``: accuracy per behaviour beside Sinapov et al. 2014, fusion rules, contexts."""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any

import numpy as np

from sensorimotor.report.figures import bars_with_reference, heatmap
from sensorimotor.report.formatting import MISSING, percent, plus_minus
from sensorimotor.report.registry import register_report
from sensorimotor.report.types import Figure, ReportInput, Section, SectionSpec, Table, build_sections


def _applies(run: ReportInput) -> bool:
    # The reference numbers are CY101's; on any other dataset they are not comparable.
    return bool(run.reference) and str(run.data.get("name", "")).startswith("cy101")


def _behavior_reference(run: ReportInput) -> dict[str, float]:
    """The paper's accuracy per behaviour (%), empty when it does not apply."""
    if not _applies(run):
        return {}
    return run.reference.get("accuracy_by_behavior", {}).get("values", {})


def _all_reference(run: ReportInput) -> Mapping[str, Any] | None:
    """The paper's all-behaviours accuracy (MOSAIC, ``{mean, std}`` in %), when it applies."""
    return run.reference.get("accuracy_all_behaviors", {}).get("values") if _applies(run) else None


def summary_paragraphs(run: ReportInput) -> list[str]:
    """Task, protocol, classifier, and the all-behaviours accuracy beside MOSAIC."""
    m, cfg = run.metrics, run.config
    all_ref = _all_reference(run)
    protocol = (
        "object-fold CV (fold k = object k of every category)"
        if cfg["target"] == "category"
        else "trial-fold CV (fold k = trial k of every object)"
    )
    out = [
        f"{cfg['target'].capitalize()} recognition on {run.data.get('name')}: {m['n_classes']} classes "
        f"(chance {100 * m['chance']:.1f}%), {protocol}, {m['n_folds']} folds. "
        f"Per-context classifier: {cfg['classifier']}; reported fusion rule: {cfg['fusion']} "
        "(reliability weights from cross-validation inside the training folds only).",
        f"All behaviours fused: {plus_minus(m['accuracy_all_behaviors'])}%"
        + (f" (MOSAIC: {all_ref['mean']} ± {all_ref['std']}%)." if all_ref else "."),
    ]
    if run.reference and not _applies(run):
        out.append("The paper's numbers are for CY101 and are not shown for this dataset.")
    return out


def accuracy_table(run: ReportInput) -> Table:
    """Accuracy per behaviour and all behaviours fused, ours beside the reference and the difference."""
    m = run.metrics
    by_ref, all_ref = _behavior_reference(run), _all_reference(run)
    rows = []
    for b, spread in m["accuracy_by_behavior"].items():
        mean, std = percent(spread)
        r = by_ref.get(b)
        rows.append(
            [
                b,
                f"{mean:.1f} ± {std:.1f}",
                MISSING if r is None else f"{r:.1f}",
                MISSING if r is None else f"{mean - r:+.1f}",
            ]
        )
    mean_all, std_all = percent(m["accuracy_all_behaviors"])
    rows.append(
        [
            "all behaviours",
            f"{mean_all:.1f} ± {std_all:.1f}",
            f"{all_ref['mean']:.1f} (MOSAIC)" if all_ref else MISSING,
            f"{mean_all - all_ref['mean']:+.1f}" if all_ref else MISSING,
        ]
    )
    return Table(
        "Accuracy (%) per behaviour, all modalities fused; reference: Sinapov et al. 2014 SVM baseline",
        ["behaviour", "ours", "reference", "difference"],
        rows,
    )


def accuracy_figure(run: ReportInput) -> Figure:
    """Bars of the accuracy per behaviour beside the reference."""
    m = run.metrics
    behaviors = list(m["accuracy_by_behavior"])
    spreads = [percent(m["accuracy_by_behavior"][b]) for b in behaviors]
    return Figure(
        "accuracy_by_behavior",
        "Per-behaviour accuracy (all modalities fused), ours vs the Sinapov et al. 2014 baseline",
        bars_with_reference(
            behaviors,
            [s[0] for s in spreads],
            [s[1] for s in spreads],
            reference=_behavior_reference(run) if _applies(run) else None,
            reference_label="Sinapov et al. 2014",
            chance=100 * m["chance"],
            title="accuracy by behaviour",
        ),
    )


def fusion_rule_table(run: ReportInput) -> Table:
    """Accuracy per behaviour and all behaviours, one column per fusion rule."""
    by_rule = run.metrics["accuracy_by_rule"]
    rules = list(by_rule)
    rows = [
        [b] + [plus_minus(by_rule[r]["by_behavior"].get(b)) for r in rules] for b in run.metrics["accuracy_by_behavior"]
    ]
    rows.append(["all behaviours"] + [plus_minus(by_rule[r]["all_behaviors"]) for r in rules])
    return Table("Accuracy (%) by fusion rule", ["behaviour", *rules], rows)


def context_table(run: ReportInput) -> Table:
    """Accuracy and reliability of every single context."""
    m = run.metrics
    return Table(
        "Single-context accuracy and reliability (inner-CV accuracy used as fusion weight), %",
        ["context", "accuracy", "reliability"],
        [
            [c, plus_minus(v), plus_minus(m["reliability_by_context"].get(c))]
            for c, v in m["accuracy_by_context"].items()
        ],
    )


def context_figure(run: ReportInput) -> Figure:
    """Heatmap of single-context accuracy, behaviours by modalities."""
    m = run.metrics
    behaviors = list(m["accuracy_by_behavior"])
    contexts = list(m["accuracy_by_context"])
    mods = list(dict.fromkeys(c.split("/", 1)[1] for c in contexts))
    grid = np.full((len(behaviors), len(mods)), np.nan)
    for c in contexts:
        b, mod = c.split("/", 1)
        if b in behaviors:
            grid[behaviors.index(b), mods.index(mod)] = percent(m["accuracy_by_context"][c])[0]
    return Figure(
        "accuracy_by_context",
        "Single-context accuracy (%) by behaviour and modality",
        heatmap(behaviors, mods, grid, title="accuracy by context (%)"),
    )


SECTIONS = (
    SectionSpec("Summary", paragraphs=[summary_paragraphs], tables=[accuracy_table], figures=[accuracy_figure]),
    SectionSpec("Fusion rules", tables=[fusion_rule_table]),
    SectionSpec("Single contexts", tables=[context_table], figures=[context_figure]),
)


def recognition_sections(run: ReportInput) -> list[Section]:
    """The report of a ``recognition`` run."""
    return build_sections(SECTIONS, run)


register_report("recognition", recognition_sections)
