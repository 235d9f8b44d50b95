"""Figures and the single-file HTML report of an experiment run.

Importing the package registers the report builder of every built-in experiment: each
module ``sections_<experiment>`` of this package is imported here, found by its name, so a
new one needs no list to be added to. :func:`register_report` adds one for an experiment
of your own.
"""

import importlib
import pkgutil

from sensorimotor.report.html import render_html, write_report
from sensorimotor.report.registry import REPORT_BUILDERS, generic_sections, get_report_builder, register_report
from sensorimotor.report.types import Figure, ReportBuilder, ReportInput, Section, SectionSpec, Table

#: The section modules, each registering its experiment's builder as it is imported.
SECTION_MODULES = tuple(
    importlib.import_module(f"{__name__}.{m.name}")
    for m in sorted(pkgutil.iter_modules(__path__), key=lambda m: m.name)
    if m.name.startswith("sections_")
)

__all__ = [
    "REPORT_BUILDERS",
    "SECTION_MODULES",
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
