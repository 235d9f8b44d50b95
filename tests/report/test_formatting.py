"""How the report writes numbers."""

from __future__ import annotations

import math

from sensorimotor.report.formatting import fixed, format_cell, percent, percent_cell, plus_minus, scaled, yes_no


def test_percent_and_plus_minus() -> None:
    assert percent({"mean": 0.5, "std": None}) == (50.0, 0.0)
    assert all(math.isnan(v) for v in percent(None)) and all(math.isnan(v) for v in percent({"mean": None}))
    assert plus_minus({"mean": 0.123, "std": 0.0456}) == "12.3 ± 4.6" and plus_minus({}) == "—"


def test_cells() -> None:
    assert percent_cell({"mean": 0.5, "std": 0.1}) == "50.0 ± 10.0"
    assert percent_cell(0.25) == "25.0" and percent_cell(float("nan")) == "—" and percent_cell(None) == "—"
    assert scaled(0.5) == "50.0" and scaled(0.123, "{:+.2f}", 1.0) == "+0.12" and scaled(float("nan")) == "—"
    assert fixed(1 / 3) == "0.333" and fixed(None) == "n/a" and fixed(float("inf"), 1) == "n/a" and fixed(2, 1) == "2.0"
    assert format_cell(0.5) == "0.50" and format_cell(3) == "3" and yes_no(1) == "yes" and yes_no(False) == "no"
