"""Figures and the single-file HTML report of an experiment run.

Importing the package registers the report builder of every built-in experiment (one
module per experiment, ``sections_<experiment>``); :func:`register_report` adds one for an
experiment of your own.
"""

from sensorimotor.report import (  # noqa: F401 - registers the report builders
    sections_higy2016,
    sections_koonce,
    sections_recognition,
    sections_sinapov2011,
    sections_sinapov2016,
    sections_tatiya2019,
)
from sensorimotor.report.html import render_html, write_report
from sensorimotor.report.registry import REPORT_BUILDERS, generic_sections, get_report_builder, register_report
from sensorimotor.report.types import Figure, ReportBuilder, ReportInput, Section, SectionSpec, Table

__all__ = [
    "REPORT_BUILDERS",
    "Figure",
    "ReportBuilder",
    "ReportInput",
    "Section",
    "SectionSpec",
    "Table",
    "generic_sections",
    "get_report_builder",
    "register_report",
    "render_html",
    "write_report",
]
