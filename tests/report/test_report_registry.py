"""The registry of report builders: one per experiment, and a loud error for a missing one."""

from __future__ import annotations

from pathlib import Path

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
