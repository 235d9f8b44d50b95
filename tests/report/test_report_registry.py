"""The registry of report builders: one per experiment, and a loud error for a missing one."""

from __future__ import annotations

from collections.abc import Callable
from pathlib import Path
from typing import Any

import pytest

import sensorimotor.experiments  # noqa: F401 - fills EXPERIMENTS
from sensorimotor.errors import SensorimotorError
from sensorimotor.evaluation.results import ExperimentResult, Timing
from sensorimotor.experiments import EXPERIMENTS
from sensorimotor.experiments.runner import RESULTS_FILE
from sensorimotor.report import (
    REPORT_BUILDERS,
    ReportInput,
    generic_sections,
    get_report_builder,
    register_report,
    write_report,
)


def _result_dir(tmp_path: Path, experiment: str) -> Path:
    timing = Timing("2026-01-01T00:00:00", "2026-01-01T00:00:01", 1.0, 1, 0, "serial", 1)
    metrics = {"accuracy": {"mean": 0.5, "std": 0.25, "values": [0.25, 0.75]}, "n": 3, "long": list(range(20))}
    ExperimentResult(experiment, "0", {"seed": 0}, {"name": "tiny"}, metrics, timing).save(tmp_path / RESULTS_FILE)
    return tmp_path


def test_every_experiment_has_a_report_builder() -> None:
    missing = sorted(set(EXPERIMENTS) - set(REPORT_BUILDERS))
    assert EXPERIMENTS and not missing, f"experiments without a report builder: {missing}"


def test_an_experiment_without_a_builder_is_an_error(tmp_path: Path) -> None:
    out = _result_dir(tmp_path, "not-registered")
    with pytest.raises(SensorimotorError, match=r"no report builder for experiment 'not-registered'.*'sinapov2011'"):
        write_report(out)
    assert not (out / "report.html").exists()


def test_registering_a_second_builder_is_an_error(monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.setitem(REPORT_BUILDERS, "mine", generic_sections)
    register_report("mine", generic_sections)  # the same one again is fine
    with pytest.raises(SensorimotorError, match="registered twice"):
        register_report("mine", lambda run: [])
    assert get_report_builder("mine") is generic_sections


def test_the_generic_fallback_is_explicit(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.setitem(REPORT_BUILDERS, "mine", generic_sections)
    page = write_report(_result_dir(tmp_path, "mine")).read_text()
    assert "<td>accuracy</td><td>0.50 ± 0.25</td>" in page and "<td>long</td><td>[20 values]</td>" in page


def test_generic_sections_flattens_nested_metrics() -> None:
    (sec,) = generic_sections(ReportInput({"a": {"b": 1.0, "c": [1, 2]}, "d": "x"}))
    assert [list(r) for r in sec.tables[0].rows] == [["a.b", "1.00"], ["a.c", "[1, 2]"], ["d", "x"]]


def test_every_built_in_experiment_has_a_headline() -> None:
    from sensorimotor.report.registry import HEADLINES

    assert set(EXPERIMENTS) <= set(HEADLINES) | {"benchmark"}


def test_a_headline_opens_the_report_and_its_numbers_are_checked(
    tmp_path: Path, headline_check: Callable[..., list[Any]]
) -> None:
    from sensorimotor.report.formatting import plus_minus
    from sensorimotor.report.registry import HEADLINES, register_headline
    from sensorimotor.report.types import Table

    def right(run: ReportInput) -> list[Table]:
        return [Table("Accuracy (%)", ["", "accuracy"], [["all", plus_minus(run.metrics["accuracy"])]])]

    def stale(run: ReportInput) -> list[Table]:  # a number results.json does not hold
        return [Table("Accuracy (%)", ["", "accuracy"], [["all", "51.0 ± 25.0"]])]

    out = _result_dir(tmp_path, "headline-probe")
    register_report("headline-probe", generic_sections)
    try:
        register_headline("headline-probe", right)
        assert headline_check(out)[0].rows == [["all", "50.0 ± 25.0"]]
        page = write_report(out).read_text()
        assert page.index("<h2>Headline</h2>") < page.index("<h2>Metrics</h2>") and "50.0 ± 25.0" in page
        HEADLINES["headline-probe"] = stale
        with pytest.raises(AssertionError, match=r"51\.0 in row 'all' is no number of results\.json"):
            headline_check(out)
    finally:
        REPORT_BUILDERS.pop("headline-probe", None)
        HEADLINES.pop("headline-probe", None)
