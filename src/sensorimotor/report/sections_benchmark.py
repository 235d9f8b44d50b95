"""Report sections of ``benchmark`` on one dataset: each method's accuracy, calibration and wall time.

The comparison across datasets (ranks, the Friedman test, the critical-difference diagram) is
the benchmark's own page, :mod:`sensorimotor.report.benchmark_page`.
"""

from __future__ import annotations

from collections.abc import Mapping
from typing import TYPE_CHECKING, Any

from sensorimotor.evaluation.compare import mean_ci
from sensorimotor.report.formatting import MISSING, fixed
from sensorimotor.report.registry import register_report
from sensorimotor.report.types import ReportInput, Section, SectionSpec, Table, build_sections

if TYPE_CHECKING:
    from sensorimotor.experiments.metrics.benchmark import BenchmarkMetrics


def ci_percent(spread: Mapping[str, Any] | None) -> str:
    """A fraction spread as ``"mean ± half-width"`` of its 95% t interval, in percent."""
    if not spread or not spread.get("values"):
        return MISSING
    ci = mean_ci([float("nan") if v is None else float(v) for v in spread["values"]])
    if ci.n == 0:
        return MISSING
    half = "n/a" if ci.n < 2 else f"{100 * ci.half_width:.1f}"
    return f"{100 * ci.mean:.1f} ± {half}"


def summary_paragraphs(run: ReportInput[BenchmarkMetrics]) -> list[str]:
    m = run.metrics
    protocol = "trial folds (fold k = trial k)" if m["target"] == "object" else "object folds within categories"
    ran = [n for n, v in m["methods"].items() if v["status"] == "ran"]
    out = [
        f"{m['target'].capitalize()} recognition on {m['dataset']}: {m['n_classes']} classes (chance "
        f"{100 * m['chance']:.1f}%), {protocol}, {m['n_folds']} folds, identical for every method; "
        f"{len(ran)} of {len(m['methods'])} methods ran. Accuracy is the mean over folds ± the half-width of "
        "its 95% t interval (folds share training rows, so the interval is optimistic)."
    ]
    if not m["hyperparameter_selection"]:
        out.append("The per-context classifiers ran with fixed hyperparameters (see the deviations).")
    return out


def methods_table(run: ReportInput[BenchmarkMetrics]) -> Table:
    rows = []
    for name, v in run.metrics["methods"].items():
        if v["status"] != "ran":
            rows.append([name, MISSING, MISSING, MISSING, MISSING, f"not run: {v['reason']}"])
            continue
        ece = v["ece"]["mean"]
        calibrated = v.get("ece_calibrated")  # only a method that calibrates has it
        cal = calibrated["mean"] if calibrated is not None else None
        rows.append([
            name,
            ci_percent(v["accuracy"]),
            fixed(ece),
            fixed(cal) if cal is not None else MISSING,
            f"{v['seconds']:.1f}",
            f"{len(v['contexts'])} contexts, {v['fusion']}",
        ])  # fmt: skip
    return Table(
        "Accuracy (%, mean ± 95% CI over folds), expected calibration error and wall time (s) per method",
        ["method", "accuracy", "ECE", "ECE calibrated", "seconds", "notes"],
        rows,
    )


def selected_table(run: ReportInput[BenchmarkMetrics]) -> Table | None:
    """The hyperparameters each context chose in each fold (where a method chooses any)."""
    rows = []
    for name, v in run.metrics["methods"].items():
        if v["status"] != "ran":
            continue  # a method that did not run chose nothing
        for ctx, params in v.get("selected", {}).items():
            for p, values in params.items():
                rows.append([name, ctx, p, ", ".join(str(x) for x in values)])
    if not rows:
        return None
    return Table("Hyperparameters per context, one value per fold", ["method", "context", "parameter", "values"], rows)


SECTIONS = (
    SectionSpec("Methods on identical folds", paragraphs=(summary_paragraphs,), tables=(methods_table,)),
    SectionSpec("Hyperparameters", tables=(selected_table,), optional=True),
)


def benchmark_sections(run: ReportInput[BenchmarkMetrics]) -> list[Section]:
    return build_sections(SECTIONS, run)


register_report("benchmark", benchmark_sections)

__all__ = ["benchmark_sections", "ci_percent", "methods_table", "selected_table", "summary_paragraphs"]
