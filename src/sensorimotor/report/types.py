"""The pieces a report is made of, and the declarative form of a report's sections.

A report builder turns what a run wrote (:class:`ReportInput`) into a list of
:class:`Section`. Builders are written as a tuple of :class:`SectionSpec`: each lists small
functions that each make one paragraph list, :class:`Table` or :class:`Figure` from the
run (or ``None`` when the run's metrics lack it), so every table and figure can be tested
on its own with a few synthetic metrics.
"""

from __future__ import annotations

from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass, field
from typing import Any, Generic, TypeVar

from sensorimotor.evaluation.results import ExperimentResult


@dataclass(frozen=True)
class Table:
    """A captioned table; cells are formatted by the page (floats with two decimals)."""

    caption: str
    header: Sequence[str]
    rows: Sequence[Sequence[Any]]


@dataclass(frozen=True)
class Figure:
    """A PNG figure, embedded in the page and written as ``figures/<name>.png``."""

    name: str  # file name stem, e.g. "accuracy_by_behavior"
    caption: str
    png: bytes


@dataclass(frozen=True)
class Section:
    """One ``<h2>`` part of the page: paragraphs, then tables, then figures."""

    title: str
    paragraphs: Sequence[str] = ()
    tables: Sequence[Table] = ()
    figures: Sequence[Figure] = ()


#: The metrics contract of the experiment a report is for (a TypedDict of
#: :mod:`sensorimotor.experiments.metrics`).
M = TypeVar("M", bound=Mapping[str, object])


@dataclass(frozen=True)
class ReportInput(Generic[M]):
    """What a report reads from a run directory.

    A report's sections take ``ReportInput[NameMetrics]``, the experiment's metrics contract,
    so that the type checker holds every key they read to what the experiment declares.

    Attributes
    ----------
    metrics : mapping
        ``results.json``'s metrics (a spread is ``{mean, std, values}``), of the contract ``M``.
    config : mapping
        The run's full configuration.
    reference : mapping
        The paper's numbers set beside ours (empty when there are none).
    data : mapping
        Dataset name, path and fingerprint.
    predictions : mapping of str to list, or None
        Columns of ``predictions.parquet`` when the run wrote one.
    """

    metrics: M
    config: Mapping[str, Any] = field(default_factory=dict)
    reference: Mapping[str, Any] = field(default_factory=dict)
    data: Mapping[str, Any] = field(default_factory=dict)
    predictions: Mapping[str, list[Any]] | None = None

    @staticmethod
    def of(result: ExperimentResult, predictions: Mapping[str, list[Any]] | None = None) -> ReportInput[dict[str, Any]]:
        """The input of a loaded result (a missing reference becomes an empty mapping)."""
        return ReportInput(result.metrics, result.config, result.reference or {}, result.data, predictions)


#: Makes the sections of one experiment's report.
ReportBuilder = Callable[[ReportInput[Any]], list[Section]]
#: Makes an experiment's headline: the short tables that open its report and end ``reproduce``.
HeadlineBuilder = Callable[[ReportInput[Any]], Sequence[Table]]
#: Paragraphs of a section: fixed text, or a function of the run (``None``: no paragraphs).
ParagraphPiece = str | Callable[[ReportInput[Any]], Sequence[str] | None]
#: One table of a section (``None``: the metrics lack it).
TablePiece = Callable[[ReportInput[Any]], Table | None]
#: One figure, or a few of one kind (``None`` or empty: the metrics lack them).
FigurePiece = Callable[[ReportInput[Any]], Figure | Sequence[Figure] | None]


@dataclass(frozen=True)
class SectionSpec:
    """A section as the list of functions that make its parts.

    Attributes
    ----------
    title : str or callable
        The heading, or a function of the run that makes it.
    paragraphs, tables, figures : sequence
        Pieces in page order; a piece that gives ``None`` is left out.
    optional : bool
        Leave the whole section out when none of its tables and figures are there
        (otherwise it is shown, even empty).
    """

    title: str | Callable[[ReportInput[Any]], str]
    paragraphs: Sequence[ParagraphPiece] = ()
    tables: Sequence[TablePiece] = ()
    figures: Sequence[FigurePiece] = ()
    optional: bool = False

    def build(self, run: ReportInput[Any]) -> Section | None:
        """The section of ``run``, or ``None`` for an optional section with nothing to show."""
        tables = [t for t in (piece(run) for piece in self.tables) if t is not None]
        figures: list[Figure] = []
        for piece in self.figures:
            made = piece(run)
            if isinstance(made, Figure):
                figures.append(made)
            elif made:
                figures += list(made)
        if self.optional and not tables and not figures:
            return None
        paragraphs: list[str] = []
        for p in self.paragraphs:
            text = p if isinstance(p, str) else p(run)
            if isinstance(text, str):
                paragraphs.append(text)
            elif text:
                paragraphs += list(text)
        title = self.title if isinstance(self.title, str) else self.title(run)
        return Section(title, paragraphs, tables, figures)


def build_sections(specs: Sequence[SectionSpec], run: ReportInput[Any]) -> list[Section]:
    """Every section of ``specs`` that has something to show, in order."""
    return [s for s in (spec.build(run) for spec in specs) if s is not None]


__all__ = [
    "Figure",
    "FigurePiece",
    "HeadlineBuilder",
    "ParagraphPiece",
    "ReportBuilder",
    "ReportInput",
    "Section",
    "SectionSpec",
    "Table",
    "TablePiece",
    "build_sections",
]
