"""The one registry of report builders: experiment name -> the function that makes its sections.

The built-in builders register themselves when :mod:`sensorimotor.report` is imported. An
experiment without a builder is an error when its report is written, never a silent
fallback. For an experiment of your own, register a builder; to get every metric as one
flat table, register :func:`generic_sections` explicitly::

    from sensorimotor.report import generic_sections, register_report

    register_report("my-experiment", generic_sections)
"""

from __future__ import annotations

from collections.abc import Callable, Mapping
from typing import Any

from sensorimotor.errors import SensorimotorError
from sensorimotor.registry import Registry
from sensorimotor.report.formatting import format_cell
from sensorimotor.report.types import HeadlineBuilder, ReportBuilder, ReportInput, Section, Table

REPORT_BUILDERS: Registry[ReportBuilder] = Registry("report builder for experiment", "experiment")
#: Each experiment's headline (:func:`register_headline`).
HEADLINES: Registry[HeadlineBuilder] = Registry("headline for experiment", "experiment")


def register_report(experiment: str, builder: ReportBuilder) -> ReportBuilder:
    """Make ``builder`` the report of ``experiment`` (registering another one for it is an error).

    Parameters
    ----------
    experiment : str
        The registered experiment name (``results.json``'s ``experiment``).
    builder : callable
        ``builder(ReportInput) -> list[Section]``.

    Returns
    -------
    callable
        ``builder``, so that the call can wrap a definition.

    Raises
    ------
    SensorimotorError
        If another builder is already registered for ``experiment``.
    """
    return REPORT_BUILDERS.add(experiment, builder, again_ok=True)


def register_headline(experiment: str, builder: HeadlineBuilder) -> HeadlineBuilder:
    """Make ``builder`` the headline of ``experiment``: the tables that open its report and end ``reproduce``.

    A headline is short (the paper's main table, or each method's answer), in % with units,
    and made from ``results.json`` alone. An experiment without one ends ``reproduce`` with
    the report's path only.
    """
    return HEADLINES.add(experiment, builder, again_ok=True)


def headline_tables(experiment: str, run: ReportInput) -> list[Table]:
    """The headline of ``experiment`` for ``run`` (empty when none is registered)."""
    builder = HEADLINES.get(experiment)
    return [] if builder is None else list(builder(run))


def section_builder(experiment: str) -> Callable[[ReportBuilder], ReportBuilder]:
    """Decorator form of :func:`register_report`."""

    def deco(fn: ReportBuilder) -> ReportBuilder:
        return register_report(experiment, fn)

    return deco


def get_report_builder(experiment: str) -> ReportBuilder:
    """The builder registered for ``experiment``.

    Raises
    ------
    SensorimotorError
        If there is none; the message lists the registered experiments and how to add one.
    """
    try:
        return REPORT_BUILDERS[experiment]
    except KeyError:
        known = ", ".join(repr(k) for k in sorted(REPORT_BUILDERS))
        raise SensorimotorError(
            f"no report builder for experiment {experiment!r} (registered: {known}); register one with "
            f"sensorimotor.report.register_report({experiment!r}, builder), or register generic_sections "
            "for a table of every metric"
        ) from None


#: Lists longer than this are shown by their length in :func:`generic_sections`.
GENERIC_LIST_MAX = 12


def _flatten(prefix: str, obj: Any, out: list[tuple[str, str]]) -> None:
    if isinstance(obj, Mapping):
        if set(obj) == {"mean", "std", "values"}:
            out.append((prefix, f"{format_cell(obj['mean'])} ± {format_cell(obj['std'])}"))
            return
        for k, v in obj.items():
            _flatten(f"{prefix}.{k}" if prefix else str(k), v, out)
    elif isinstance(obj, list) and len(obj) > GENERIC_LIST_MAX:
        out.append((prefix, f"[{len(obj)} values]"))
    else:
        out.append((prefix, format_cell(obj)))


def generic_sections(run: ReportInput) -> list[Section]:
    """Every metric as a row of one table (dotted keys); register it explicitly to use it."""
    rows: list[tuple[str, str]] = []
    _flatten("", run.metrics, rows)
    return [Section("Metrics", tables=[Table("All metrics", ["metric", "value"], rows)])]


__all__ = [
    "HEADLINES",
    "REPORT_BUILDERS",
    "generic_sections",
    "get_report_builder",
    "headline_tables",
    "register_headline",
    "register_report",
    "section_builder",
]
