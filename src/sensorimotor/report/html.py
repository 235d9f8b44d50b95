"""The HTML report: one self-contained file with tables, embedded figures and deviations.

Every string that can come from a dataset or a configuration is escaped, so an object
named ``<script>`` is shown, not run. Figures are embedded as base64 PNG and also written
under ``figures/`` for use elsewhere.
"""

from __future__ import annotations

import base64
import html
import json
import os
from collections.abc import Callable, Sequence
from pathlib import Path
from typing import Any

import pyarrow.parquet as pq

from sensorimotor.data.fs import atomic_write_text
from sensorimotor.errors import SensorimotorError
from sensorimotor.evaluation.results import ExperimentResult
from sensorimotor.experiments.base import EXPERIMENTS
from sensorimotor.experiments.metrics import check_metrics
from sensorimotor.experiments.runner import PREDICTIONS_FILE, RESULTS_FILE
from sensorimotor.report.formatting import format_cell
from sensorimotor.report.registry import generic_sections, get_report_builder, headline_tables, section_builder
from sensorimotor.report.types import Figure, ReportInput, Section, Table

REPORT_FILE = "report.html"
FIGURES_DIR = "figures"


def _e(value: Any) -> str:
    return html.escape(str(value), quote=True)


def _render_table(t: Table) -> str:
    head = "".join(f"<th>{_e(h)}</th>" for h in t.header)
    body = "".join("<tr>" + "".join(f"<td>{_e(format_cell(c))}</td>" for c in r) + "</tr>" for r in t.rows)
    return table_html(t.caption, head, body)


#: The pages' style: wide tables scroll inside their own box (their first column stays in view),
#: images shrink to the column, and a phone's narrow screen gets smaller margins and type.
STYLE = """
body{font-family:system-ui,sans-serif;max-width:1100px;margin:2em auto;padding:0 1em;color:#222;line-height:1.4}
.scroll{overflow-x:auto;-webkit-overflow-scrolling:touch;max-width:100%;margin:1em 0}
table{border-collapse:collapse;font-size:0.9em}
th,td{border:1px solid #ccc;padding:3px 8px;text-align:right;white-space:nowrap}
th:first-child,td:first-child{text-align:left;position:sticky;left:0;background:#fff}
caption{text-align:left;font-weight:600;margin-bottom:4px;white-space:normal}
figure{margin:1em 0}
img{max-width:100%;height:auto}
figcaption{font-size:0.85em;color:#555}
code,pre{background:#f4f4f4;padding:2px 4px;white-space:pre-wrap;overflow-wrap:anywhere}
.meta td{text-align:left;white-space:normal}
@media (max-width:480px){body{margin:1em auto;padding:0 0.5em}table{font-size:0.8em}}
"""


def page_head(title: str, extra_style: str = "") -> str:
    """A page's opening up to ``<body>``: the charset, a viewport for phones, the title and :data:`STYLE`."""
    return (
        "<!DOCTYPE html><html lang='en'><head><meta charset='utf-8'>"
        "<meta name='viewport' content='width=device-width, initial-scale=1'>"
        f"<title>{_e(title)} — sensorimotor report</title><style>{STYLE}{extra_style}</style></head><body>"
    )


def scrolling(table: str) -> str:
    """A table's HTML inside a box that scrolls sideways when the table is wider than the screen."""
    return f"<div class='scroll'>{table}</div>"


def table_html(caption: str, head: str, body: str) -> str:
    """A captioned table of header cells ``head`` and rows ``body`` (both HTML), in a :func:`scrolling` box."""
    return scrolling(
        f"<table><caption>{_e(caption)}</caption><thead><tr>{head}</tr></thead><tbody>{body}</tbody></table>"
    )


def section_parts(sections: Sequence[Section], render_table: Callable[[Table], str] = _render_table) -> list[str]:
    """Each section as HTML pieces: its heading, paragraphs, tables (by ``render_table``) and embedded figures."""
    parts: list[str] = []
    for s in sections:
        parts.append(f"<h2>{_e(s.title)}</h2>")
        parts += [f"<p>{_e(p)}</p>" for p in s.paragraphs]
        parts += [render_table(t) for t in s.tables]
        for f in s.figures:
            data = base64.b64encode(f.png).decode("ascii")
            parts.append(
                f"<figure><img alt='{_e(f.caption)}' src='data:image/png;base64,{data}'>"
                f"<figcaption>{_e(f.caption)}</figcaption></figure>"
            )
    return parts


def _wall_time(result: ExperimentResult) -> str:
    """The run's wall time, and what it covers when units came from an earlier run's checkpoints."""
    t = result.timing
    where = f"{t.wall_seconds:.1f} s on {t.backend}"
    if not t.units_resumed:
        return f"{where} ({t.units} units)"
    if t.units_resumed == t.units:
        return f"{where}: every one of the {t.units} units was resumed from an earlier run's checkpoints"
    return f"{where} for {t.units - t.units_resumed} of {t.units} units ({t.units_resumed} resumed from checkpoints)"


def render_html(result: ExperimentResult, sections: Sequence[Section]) -> str:
    """The report page as a string (figures embedded)."""
    parts = [page_head(result.experiment), f"<h1>{_e(result.experiment)}</h1>"]
    meta = [
        ("dataset", result.data.get("name", "")),
        ("data fingerprint", result.data.get("fingerprint", "")[:16]),
        ("sensorimotor", result.version),
        ("finished", result.timing.finished),
        ("wall time", _wall_time(result)),
    ]
    rows = "".join(f"<tr><td>{_e(k)}</td><td>{_e(v)}</td></tr>" for k, v in meta)
    parts.append(scrolling(f"<table class='meta'>{rows}</table>"))
    parts += section_parts(sections)
    parts.append("<h2>Deviations from the paper</h2>")
    if result.deviations:
        parts.append("<ul>" + "".join(f"<li>{_e(d)}</li>" for d in result.deviations) + "</ul>")
    else:
        parts.append("<p>None for this configuration.</p>")
    parts.append("<h2>Configuration</h2>")
    parts.append(f"<pre>{_e(json.dumps(result.config, indent=2))}</pre>")
    parts.append("</body></html>")
    return "\n".join(parts)


def write_report(out: str | os.PathLike[str]) -> Path:
    """Build ``report.html`` (and ``figures/*.png``) from a run directory's ``results.json``.

    Parameters
    ----------
    out : path
        The run directory.

    Returns
    -------
    Path
        The page written.

    Raises
    ------
    SensorimotorError
        If the directory has no ``results.json``, its experiment has no registered report
        builder (see :mod:`sensorimotor.report.registry`), or its metrics do not follow the
        experiment's contract (:mod:`sensorimotor.experiments.metrics`).
    """
    out_dir = Path(out)
    results = out_dir / RESULTS_FILE
    if not results.is_file():
        raise SensorimotorError(f"{out_dir}: no {RESULTS_FILE} (run `sensorimotor reproduce` first)")
    result = ExperimentResult.load(results)
    builder = get_report_builder(result.experiment)
    experiment = EXPERIMENTS.get(result.experiment)
    if experiment is not None:
        # One line naming what differs, not a KeyError in a section (a results.json of another version).
        check_metrics(experiment.Metrics, result.metrics, where=f"{results}: the metrics")
    pred_path = out_dir / PREDICTIONS_FILE
    predictions = pq.read_table(pred_path).to_pydict() if pred_path.is_file() else None
    run = ReportInput.of(result, predictions)
    headline = headline_tables(result.experiment, run)
    secs = ([Section("Headline", tables=headline)] if headline else []) + builder(run)
    fig_dir = out_dir / FIGURES_DIR
    fig_dir.mkdir(exist_ok=True)
    for s in secs:
        for f in s.figures:
            (fig_dir / f"{f.name}.png").write_bytes(f.png)
    page = out_dir / REPORT_FILE
    atomic_write_text(page, render_html(result, secs))
    return page


# Figure, Section, Table, generic_sections and section_builder are re-exported: they were
# defined here before the report had its own types and registry modules.
__all__ = [
    "FIGURES_DIR",
    "REPORT_FILE",
    "STYLE",
    "Figure",
    "Section",
    "Table",
    "generic_sections",
    "page_head",
    "render_html",
    "scrolling",
    "section_builder",
    "table_html",
    "write_report",
]
