"""Report sections of ``recognition``: accuracy per behaviour beside Sinapov et al. 2014, fusion rules, contexts."""

from __future__ import annotations

from collections.abc import Mapping
from typing import TYPE_CHECKING, Any

import numpy as np

from sensorimotor.report.figures import bars_with_reference, heatmap, reliability_diagram
from sensorimotor.report.formatting import MISSING, percent, plus_minus
from sensorimotor.report.registry import register_headline, register_report
from sensorimotor.report.types import Figure, ReportInput, Section, SectionSpec, Table, build_sections

if TYPE_CHECKING:
    from sensorimotor.experiments.metrics.recognition import RecognitionMetrics


def _applies(run: ReportInput[RecognitionMetrics]) -> bool:
    # The reference numbers are CY101's; on any other dataset they are not comparable.
    return bool(run.reference) and str(run.data.get("name", "")).startswith("cy101")


def _behavior_reference(run: ReportInput[RecognitionMetrics]) -> dict[str, float]:
    """The paper's accuracy per behaviour (%), empty when it does not apply."""
    if not _applies(run):
        return {}
    return run.reference.get("accuracy_by_behavior", {}).get("values", {})


def _all_reference(run: ReportInput[RecognitionMetrics]) -> Mapping[str, Any] | None:
    """The paper's all-behaviours accuracy (MOSAIC, ``{mean, std}`` in %), when it applies."""
    return run.reference.get("accuracy_all_behaviors", {}).get("values") if _applies(run) else None


def summary_paragraphs(run: ReportInput[RecognitionMetrics]) -> list[str]:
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
        + (
            "(the weighted product, its weights learnt on out-of-fold outputs inside the training folds only)."
            if cfg["fusion"] == "stacked"
            else "(reliability weights from cross-validation inside the training folds only)."
        ),
        f"All behaviours fused: {plus_minus(m['accuracy_all_behaviors'])}%"
        + (f" (MOSAIC: {all_ref['mean']} ± {all_ref['std']}%)." if all_ref else "."),
    ]
    if run.reference and not _applies(run):
        out.append("The paper's numbers are for CY101 and are not shown for this dataset.")
    return out


def accuracy_table(run: ReportInput[RecognitionMetrics]) -> Table:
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


def accuracy_figure(run: ReportInput[RecognitionMetrics]) -> Figure:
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


def fusion_rule_table(run: ReportInput[RecognitionMetrics]) -> Table:
    """Accuracy per behaviour and all behaviours, one column per fusion rule."""
    by_rule = run.metrics["accuracy_by_rule"]
    rules = list(by_rule)
    rows = [
        [b] + [plus_minus(by_rule[r]["by_behavior"].get(b)) for r in rules] for b in run.metrics["accuracy_by_behavior"]
    ]
    rows.append(["all behaviours"] + [plus_minus(by_rule[r]["all_behaviors"]) for r in rules])
    return Table("Accuracy (%) by fusion rule", ["behaviour", *rules], rows)


def context_table(run: ReportInput[RecognitionMetrics]) -> Table:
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


def context_figure(run: ReportInput[RecognitionMetrics]) -> Figure:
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


def calibration_paragraphs(run: ReportInput[RecognitionMetrics]) -> list[str] | None:
    """How the posteriors were calibrated, and the reported rule's ECE."""
    m, cfg = run.metrics, run.config
    cal = m["calibration_by_rule"].get(cfg.get("fusion", ""))
    if cal is None:
        return None
    how = (
        "Each fold's fused posterior is divided by a temperature fitted on the out-of-fold fused outputs of its "
        "training items (no test item takes part); the answers, so the accuracies, are unchanged. "
        if cfg.get("calibration") == "temperature"
        else "The posteriors are reported as fused (calibration none). "
    )
    return [
        how + "The expected calibration error (ECE) is the rows-weighted mean gap between the confidence of the "
        "answer and how often it is right, over 15 equal-width bins, on every test item of every fold.",
        f"{cfg['fusion']}, all behaviours: ECE {100 * cal['ece']:.1f}% "
        f"(as fused: {100 * cal['uncalibrated_ece']:.1f}%), mean confidence "
        f"{100 * cal['mean_confidence']:.1f}% for {100 * cal['accuracy']:.1f}% right.",
    ]


def calibration_table(run: ReportInput[RecognitionMetrics]) -> Table | None:
    """Per fusion rule: accuracy, ECE calibrated and as fused, mean confidence, temperature."""
    if not run.metrics["calibration_by_rule"]:
        return None
    rows = []
    for rule, cal in run.metrics["calibration_by_rule"].items():
        temperature = cal["temperature"]["mean"] if rule != "stacked" else None
        rows.append([
            rule,
            f"{100 * cal['accuracy']:.1f}",
            f"{100 * cal['ece']:.1f}",
            f"{100 * cal['uncalibrated_ece']:.1f}",
            f"{100 * cal['mean_confidence']:.1f}",
            MISSING if temperature is None else f"{temperature:.3g}",
        ])  # fmt: skip
    return Table(
        "Calibration of the all-behaviours posterior per fusion rule (%; stacked: its learnt weights set the scale)",
        ["rule", "accuracy", "ECE", "ECE as fused", "mean confidence", "temperature (mean over folds)"],
        rows,
    )


def calibration_figure(run: ReportInput[RecognitionMetrics]) -> Figure | None:
    """Reliability diagram of every fusion rule's all-behaviours posterior."""
    by_rule = run.metrics["calibration_by_rule"]
    if not by_rule:
        return None
    return Figure(
        "reliability_by_rule",
        "Reliability diagram: fraction right against the confidence of the answer (all behaviours fused)",
        reliability_diagram({r: c["bins"] for r, c in by_rule.items()}, title="calibrated posteriors"),
    )


def selection_table(run: ReportInput[RecognitionMetrics]) -> Table | None:
    """The hyperparameters chosen inside the training folds, per context: each value and how many folds chose it."""
    chosen = run.metrics["selected_params"]
    if not chosen:
        return None
    rows = []
    for context, folds in chosen.items():
        counts: dict[str, int] = {}
        for params in folds.values():
            for name, value in params.items():
                key = f"{name}={value:g}" if isinstance(value, int | float) else f"{name}={value}"
                counts[key] = counts.get(key, 0) + 1
        rows.append([context, ", ".join(f"{k} ({n}x)" for k, n in sorted(counts.items()))])
    return Table(
        "Hyperparameters chosen per context by the folds inside each training part (value, and how many folds "
        "chose it)",
        ["context", "chosen"],
        rows,
    )


SECTIONS = (
    SectionSpec("Summary", paragraphs=[summary_paragraphs], tables=[accuracy_table], figures=[accuracy_figure]),
    SectionSpec("Fusion rules", tables=[fusion_rule_table]),
    SectionSpec(
        "Calibration",
        paragraphs=[calibration_paragraphs],
        tables=[calibration_table],
        figures=[calibration_figure],
        optional=True,
    ),
    SectionSpec("Single contexts", tables=[context_table, selection_table], figures=[context_figure]),
)


def recognition_sections(run: ReportInput[RecognitionMetrics]) -> list[Section]:
    """The report of a ``recognition`` run."""
    return build_sections(SECTIONS, run)


def headline(run: ReportInput[RecognitionMetrics]) -> list[Table]:
    """Accuracy with every behaviour fused, per fusion rule (the reported one first), with its ECE."""
    m = run.metrics
    by_rule, cal = m["accuracy_by_rule"], m["calibration_by_rule"]
    reported = str(run.config.get("fusion", ""))
    rules = sorted(by_rule, key=lambda r: r != reported)
    rows = [
        [f"{r} (reported)" if r == reported else r, plus_minus(by_rule[r]["all_behaviors"]),
         f"{100 * cal[r]['ece']:.1f}" if r in cal else MISSING]
        for r in rules
    ]  # fmt: skip
    return [Table(
        f"{m['target'].capitalize()} recognition, every behaviour fused: accuracy (%, mean ± std over "
        f"{m['n_folds']} folds; chance {100 * m['chance']:.1f}%) and ECE (%) of the calibrated posterior",
        ["fusion rule", "accuracy", "ECE"],
        rows,
    )]  # fmt: skip


register_headline("recognition", headline)

register_report("recognition", recognition_sections)
