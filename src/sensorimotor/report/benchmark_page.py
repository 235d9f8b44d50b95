"""The page of ``sensorimotor benchmark``: leaderboard, ranks, the Friedman test and the CD diagram.

It follows the run report's conventions (:mod:`sensorimotor.report.html`): one
self-contained file, every string from a dataset or a configuration escaped, figures embedded
as base64 PNG and also written under ``figures/``, tables and figures made by small functions
(one per table or figure) of the :class:`~sensorimotor.evaluation.leaderboard.BenchmarkResult`.
It reads on a phone too: a viewport meta tag, tables that scroll sideways inside their own box,
images no wider than the page. Each dataset's own run report is linked.
"""

from __future__ import annotations

import html
import json
import math
import os
from collections.abc import Callable, Sequence
from pathlib import Path

import numpy as np

from sensorimotor.data.fs import atomic_write_text
from sensorimotor.errors import SensorimotorError
from sensorimotor.evaluation.compare import MeanCI, cliques
from sensorimotor.evaluation.leaderboard import BenchmarkResult, Cell, Comparison
from sensorimotor.experiments.runner import RESULTS_FILE
from sensorimotor.report.figures import critical_difference_diagram, heatmap
from sensorimotor.report.formatting import MISSING, format_cell
from sensorimotor.report.html import FIGURES_DIR, REPORT_FILE, page_head, scrolling, section_parts, table_html
from sensorimotor.report.types import Figure, Section, Table

#: What the benchmark page adds to the reports' style: a reason column that wraps.
_EXTRA_STYLE = "td.reason{text-align:left;white-space:normal;min-width:16em}"


def _e(value: object) -> str:
    return html.escape(str(value), quote=True)


def ci_text(ci: MeanCI | None) -> str:
    """An accuracy interval as ``"mean ± half-width"`` in percent (one decimal), or the missing mark."""
    if ci is None or not math.isfinite(ci.mean):
        return MISSING
    half = f"{100 * ci.half_width:.1f}" if math.isfinite(ci.half_width) else "n/a"
    return f"{100 * ci.mean:.1f} ± {half}"


def _ran_datasets(result: BenchmarkResult) -> list[str]:
    return [d.name for d in result.datasets if d.ran]


def _by_rank(result: BenchmarkResult) -> list[str]:
    """Method names, best mean rank first (methods that never ran last)."""
    rank = {m.name: (m.mean_rank if math.isfinite(m.mean_rank) else math.inf) for m in result.methods}
    return sorted(rank, key=lambda n: (rank[n], [m.name for m in result.methods].index(n)))


def _cell_text(c: Cell) -> str:
    return ci_text(c.accuracy) if c.ran else ("n/a" if c.status == "inapplicable" else MISSING)


# -- tables and figures ---------------------------------------------------------------------------
def leaderboard_table(result: BenchmarkResult) -> Table:
    """Methods by mean rank: accuracy (%, mean ± 95% CI over folds) on each dataset, rank, wall time."""
    datasets = _ran_datasets(result)
    entry = {m.name: m for m in result.methods}
    rows = []
    for name in _by_rank(result):
        m = entry[name]
        cells = [_cell_text(result.cell(name, d)) for d in datasets]
        rank = f"{m.mean_rank:.2f}" if math.isfinite(m.mean_rank) else MISSING
        rows.append([name, rank, f"{m.datasets}", f"{m.seconds:.0f}", *cells])
    return Table(
        "Leaderboard: accuracy (%) as mean ± half-width of the 95% t interval over folds (n/a: cannot run there)",
        ["method", "mean rank", "datasets", "seconds", *datasets],
        rows,
    )


def _method_grid(result: BenchmarkResult, caption: str, text: Callable[[Cell], str]) -> Table:
    """A table of one ``text`` per method (by rank) and dataset that it ran on; MISSING where it did not run."""
    datasets = _ran_datasets(result)
    rows = [[name, *(text(c) if c.ran else MISSING for c in (result.cell(name, d) for d in datasets))]
            for name in _by_rank(result)]  # fmt: skip
    return Table(caption, ["method", *datasets], rows)


def ranks_table(result: BenchmarkResult) -> Table:
    """Each dataset's ranks of the methods that ran on it (1 = best; ties share their mean rank)."""
    return _method_grid(result, "Ranks per dataset (among the methods that ran there)",
                        lambda c: f"{c.rank:g}" if math.isfinite(c.rank) else MISSING)  # fmt: skip


def _ece_text(c: Cell) -> str:
    if c.ece is None:
        return MISSING
    calibrated = f" ({c.ece_calibrated.mean:.3f})" if c.ece_calibrated is not None else ""
    return f"{c.ece.mean:.3f}{calibrated}"


def calibration_table(result: BenchmarkResult) -> Table:
    """Expected calibration error per method and dataset (the calibrated one in brackets)."""
    return _method_grid(
        result,
        "Expected calibration error of the fused probabilities, mean over folds (calibrated: in brackets)",
        _ece_text,
    )


def time_table(result: BenchmarkResult) -> Table:
    """Wall time (s) per method and dataset: all its units, and per fold."""
    return _method_grid(
        result,
        "Wall time (s) of each method: all its units on the dataset (per fold in brackets), single-threaded BLAS",
        lambda c: f"{c.seconds:.1f} ({c.seconds_per_fold:.1f})",
    )


def not_run_table(result: BenchmarkResult) -> Table | None:
    """Every method that could not run on a dataset, with its reason."""
    rows = [[c.method, c.dataset, c.reason] for c in result.cells if c.status == "inapplicable"]
    if not rows:
        return None
    return Table("Methods that cannot run on a dataset, and why", ["method", "dataset", "reason"], rows)


def datasets_table(result: BenchmarkResult) -> Table:
    rows = []
    for d in result.datasets:
        state = "ran" if d.ran else f"not run: {d.reason}"
        extra = ", ".join(f"{k}={v}" for k, v in d.overrides.items()) or MISSING
        rows.append([d.name, d.source, state, d.n_classes or MISSING, d.n_folds or MISSING, extra])
    return Table("Datasets", ["dataset", "source", "status", "classes", "folds", "options"], rows)


def comparison_paragraphs(comparison: Comparison) -> list[str]:
    """The test's line, and the pairs Nemenyi tells apart."""
    t = comparison.test
    out = [f"{comparison.title}: {t.line()}."]
    if t.ran:
        pairs = t.different_pairs()
        if pairs:
            out.append(
                "Nemenyi: significantly different pairs (better first): "
                + "; ".join(f"{a} > {b}" for a, b in pairs)
                + "."
            )
        else:
            out.append("Nemenyi: no pair of methods differs by more than the critical difference.")
        if len(t.datasets) < 10:
            out.append(
                f"With {len(t.datasets)} datasets the chi-square approximation is rough (Demšar 2006 "
                "suggests more than 10 datasets): read the p-value as a guide."
            )
    return out


def cd_figure(comparison: Comparison, index: int) -> Figure | None:
    t = comparison.test
    if not t.ran:
        return None
    groups = cliques(t.mean_ranks, t.critical_difference)
    png = critical_difference_diagram(
        t.methods,
        t.mean_ranks,
        t.critical_difference,
        groups,
        title=f"{len(t.methods)} methods over {len(t.datasets)} datasets",
    )
    return Figure(f"critical_difference_{index}", f"Critical-difference diagram: {comparison.title}", png)


def accuracy_figure(result: BenchmarkResult) -> Figure | None:
    datasets = _ran_datasets(result)
    names = _by_rank(result)
    if not datasets or not names:
        return None
    grid = np.full((len(names), len(datasets)), np.nan)
    for i, n in enumerate(names):
        for j, d in enumerate(datasets):
            c = result.cell(n, d)
            if c.ran and c.accuracy is not None:
                grid[i, j] = 100 * c.accuracy.mean
    return Figure(
        "accuracy",
        "Mean accuracy (%) per method (by mean rank) and dataset; blank: cannot run there",
        heatmap(names, datasets, grid, title="accuracy (%)"),
    )


def benchmark_sections(result: BenchmarkResult) -> list[Section]:
    """The page's sections, in order."""
    head = [
        f"{len(_ran_datasets(result))} of {len(result.datasets)} datasets ran, {len(result.methods)} methods, "
        f"target {result.config.get('target')}, identical folds for every method on a dataset "
        f"(the recognition protocol){', quick sizes' if result.config.get('quick') else ''}.",
        *(c.test.line() + "." for c in result.comparisons),
    ]
    fig = accuracy_figure(result)
    sections = [Section("Leaderboard", head, [leaderboard_table(result)], [fig] if fig else [])]
    for i, c in enumerate(result.comparisons):
        figure = cd_figure(c, i)
        sections.append(
            Section(f"Friedman and Nemenyi tests: {c.title}", comparison_paragraphs(c), (), [figure] if figure else [])
        )
    sections.append(Section("Ranks", tables=[ranks_table(result)]))
    sections.append(Section("Calibration", tables=[calibration_table(result)]))
    sections.append(Section("Wall time", tables=[time_table(result)]))
    missing = not_run_table(result)
    sections.append(Section("Datasets", tables=[datasets_table(result), *([missing] if missing else [])]))
    return sections


def table_text(table: Table) -> str:
    """A table as fixed-width text for a terminal: the first column left-aligned, the others right."""
    rows = [list(map(str, table.header))] + [[format_cell(c) for c in r] for r in table.rows]
    widths = [max(len(r[i]) for r in rows) for i in range(len(table.header))]
    lines = [table.caption]
    for n, r in enumerate(rows):
        cells = [r[0].ljust(widths[0])] + [c.rjust(w) for c, w in zip(r[1:], widths[1:], strict=True)]
        lines.append("  ".join(cells).rstrip())
        if n == 0:
            lines.append("  ".join("-" * w for w in widths))
    return "\n".join(lines)


def leaderboard_text(result: BenchmarkResult) -> str:
    """The run's headline for the terminal: the leaderboard, what could not run, and the Friedman lines."""
    parts = [table_text(leaderboard_table(result))]
    skipped = [d for d in result.datasets if not d.ran]
    if skipped:
        parts.append("datasets not run: " + "; ".join(f"{d.name} ({d.reason})" for d in skipped))
    cannot = [c for c in result.cells if c.status == "inapplicable"]
    if cannot:
        parts.append(
            f"{len(cannot)} (method, dataset) pairs cannot run (n/a), each with its reason in report.html: "
            + "; ".join(f"{c.method} on {c.dataset}" for c in cannot[:6])
            + ("; ..." if len(cannot) > 6 else "")
        )
    parts += [f"{c.title}: {c.test.line()}" for c in result.comparisons]
    return "\n".join(parts)


# -- the page -------------------------------------------------------------------------------------
def _render_table(t: Table) -> str:
    head = "".join(f"<th>{_e(h)}</th>" for h in t.header)
    last = len(t.header) - 1
    body = "".join(
        "<tr>"
        + "".join(
            f"<td{' class=reason' if t.header[last] == 'reason' and i == last else ''}>{_e(format_cell(c))}</td>"
            for i, c in enumerate(r)
        )
        + "</tr>"
        for r in t.rows
    )
    return table_html(t.caption, head, body)


def render_benchmark_html(result: BenchmarkResult, sections: Sequence[Section], links: Sequence[str] = ()) -> str:
    """The page as a string (figures embedded); ``links``: datasets whose run report is ``<name>/report.html``."""
    parts = [page_head("benchmark", _EXTRA_STYLE), "<h1>benchmark</h1>"]
    timing = result.timing
    meta = [
        ("sensorimotor", result.version),
        ("finished", timing.get("finished", "")),
        (
            "wall time",
            f"{float(timing.get('wall_seconds', 0)):.0f} s (data {float(timing.get('data_seconds', 0)):.0f} s)",
        ),
        ("methods", ", ".join(m.name for m in result.methods)),
    ]
    rows = "".join(f"<tr><td>{_e(k)}</td><td>{_e(v)}</td></tr>" for k, v in meta)
    parts.append(scrolling(f"<table class='meta'>{rows}</table>"))
    parts += section_parts(sections, _render_table)
    if links:
        items = "".join(f"<li><a href='{_e(n)}/{REPORT_FILE}'>{_e(n)}</a></li>" for n in links)
        parts.append(f"<h2>Each dataset's run report</h2><ul>{items}</ul>")
    parts.append("<h2>Configuration</h2>")
    parts.append(f"<pre>{_e(json.dumps(result.config, indent=2))}</pre>")
    parts.append("</body></html>")
    return "\n".join(parts)


def write_benchmark_report(out: str | os.PathLike[str]) -> Path:
    """Build ``OUT/report.html`` (and ``OUT/figures/*.png``) from the benchmark's ``OUT/results.json``."""
    out_dir = Path(out)
    path = out_dir / RESULTS_FILE
    if not path.is_file():
        raise SensorimotorError(f"{out_dir}: no {RESULTS_FILE} (run `sensorimotor benchmark` first)")
    result = BenchmarkResult.load(path)
    sections = benchmark_sections(result)
    fig_dir = out_dir / FIGURES_DIR
    fig_dir.mkdir(exist_ok=True)
    for s in sections:
        for f in s.figures:
            (fig_dir / f"{f.name}.png").write_bytes(f.png)
    links = [d.name for d in result.datasets if d.ran and (out_dir / d.name / REPORT_FILE).is_file()]
    page = out_dir / REPORT_FILE
    atomic_write_text(page, render_benchmark_html(result, sections, links))
    return page


__all__ = [
    "benchmark_sections",
    "calibration_table",
    "ci_text",
    "datasets_table",
    "leaderboard_table",
    "leaderboard_text",
    "not_run_table",
    "ranks_table",
    "render_benchmark_html",
    "table_text",
    "time_table",
    "write_benchmark_report",
]
