"""Reports read on a phone and a desktop: opened in headless Chromium at 390 and 1280 px.

Skips where Chromium is absent (``.ci/run`` installs Debian's ``chromium``; the canary checks
every experiment's report from its small runs with the same check, ``.ci/browser_check.py``).
"""

from __future__ import annotations

from pathlib import Path

import pytest
from browser_layout import WIDTHS, check_pages, find_chromium, page_problems

from sensorimotor.data import save_dataset
from sensorimotor.data.synthetic import make_synthetic_dataset
from sensorimotor.evaluation.results import ExperimentResult, Timing
from sensorimotor.experiments.runner import run_experiment
from sensorimotor.report import write_report
from sensorimotor.report.html import render_html
from sensorimotor.report.types import Figure, Section, Table

CHROMIUM = find_chromium()
pytestmark = pytest.mark.skipif(
    CHROMIUM is None, reason="no Chromium on PATH (chromium, chromium-browser, google-chrome): install Debian's "
    "`chromium` package, as .ci/run does"
)


def _result() -> ExperimentResult:
    timing = Timing("2026-01-01T00:00:00+00:00", "2026-01-01T00:00:01+00:00", 1.0, 1, 0, "serial", 1)
    return ExperimentResult("recognition", "0", {"seed": 0}, {"name": "tiny"}, {}, timing)


def test_a_wide_table_and_a_wide_figure_stay_on_a_phone(tmp_path: Path) -> None:
    from sensorimotor.report.figures import heatmap

    names = [f"object_{i:02d}" for i in range(14)]
    wide = Table("Accuracy (%) of every pair", ["pair", *names], [[n, *[f"{50 + i:.1f} ± 2.0" for i in range(14)]]
                                                                 for n in names])  # fmt: skip
    png = heatmap(names, names, [[100.0] * 14] * 14, title="best pair accuracy (%)", vmax=100.0)
    page = tmp_path / "report.html"
    section = Section("Pairs", ["A paragraph."], [wide], [Figure("pairs", "heat", png)])
    page.write_text(render_html(_result(), [section]))
    assert CHROMIUM is not None
    for width in WIDTHS:
        assert page_problems(page, width, chromium=CHROMIUM) == []


def test_the_check_sees_what_a_reader_loses(tmp_path: Path) -> None:
    # A page without the report's style: a table wider than the phone, outside any scrolling box.
    cells = "".join(f"<td>{'value ' * 4}{i}</td>" for i in range(12))
    page = tmp_path / "bare.html"
    page.write_text(f"<!DOCTYPE html><html><head></head><body><table><caption>wide</caption><tr>{cells}</tr>"
                    "</table></body></html>")  # fmt: skip
    assert CHROMIUM is not None
    problems = page_problems(page, 390, chromium=CHROMIUM)
    assert any("the page is" in p for p in problems) and any("table 1 (wide) is cut off" in p for p in problems)


def test_a_real_report_reads_at_both_widths(tmp_path: Path) -> None:
    data = save_dataset(make_synthetic_dataset(n_categories=3, behaviors=("lift", "shake", "drop"), seed=0),
                        tmp_path / "ds")  # fmt: skip
    out = tmp_path / "run"
    run_experiment("recognition", data, out, scheduler="serial", overrides={"target": "object"}, show_progress=False)
    assert CHROMIUM is not None
    assert check_pages([write_report(out)], chromium=CHROMIUM) == []
