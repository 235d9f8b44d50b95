"""Sections made from their pieces: what is left out, what is kept, in which order."""

from __future__ import annotations

from sensorimotor.report.types import Figure, ReportInput, SectionSpec, Table, build_sections

RUN = ReportInput({"name": "x"})
TABLE = Table("t", ["a"], [[1]])
FIG_A, FIG_B = Figure("a", "A", b"png"), Figure("b", "B", b"png")


def test_pieces_that_give_none_are_left_out() -> None:
    spec = SectionSpec(
        lambda run: f"about {run.metrics['name']}",
        paragraphs=["fixed", lambda run: ["one", "two"], lambda run: None],
        tables=[lambda run: None, lambda run: TABLE],
        figures=[lambda run: [FIG_A, FIG_B], lambda run: None, lambda run: FIG_A, lambda run: []],
    )
    sec = spec.build(RUN)
    assert sec is not None and sec.title == "about x"
    assert list(sec.paragraphs) == ["fixed", "one", "two"]
    assert list(sec.tables) == [TABLE] and list(sec.figures) == [FIG_A, FIG_B, FIG_A]


def test_optional_sections_without_tables_or_figures_are_left_out() -> None:
    empty = SectionSpec("empty", paragraphs=["text"], tables=[lambda run: None], optional=True)
    shown = SectionSpec("shown", paragraphs=["text"], tables=[lambda run: None])
    assert empty.build(RUN) is None
    assert [s.title for s in build_sections([empty, shown], RUN)] == ["shown"]
    assert build_sections([shown], RUN)[0].tables == []
