"""Figures and the single-file HTML report of an experiment run."""

from sensorimotor.report.html import write_report

__all__ = ["write_report"]
