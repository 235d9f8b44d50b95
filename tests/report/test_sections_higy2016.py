"""Each table and figure of the ``higy2016`` report, on a tiny synthetic run."""

from __future__ import annotations

from typing import Any

from sensorimotor.experiments.metrics import check_metrics
from sensorimotor.experiments.metrics.higy2016 import Higy2016Metrics
from sensorimotor.report import sections_higy2016 as hg
from sensorimotor.report.types import ReportInput

PNG = b"\x89PNG"


def _s(mean: float, std: float = 0.0) -> dict[str, Any]:
    return {"mean": mean, "std": std, "values": [mean]}


def _pair(a: str, b: str, best: float, winners: list[str], by_context: dict[str, float]) -> dict[str, Any]:
    return {"pair": [a, b], "best_accuracy": best, "best_modalities": winners, "accuracy_by_modality": by_context}


def _metrics(**changes: Any) -> dict[str, Any]:
    m: dict[str, Any] = {
        "n_objects": 3,
        "chance": 1 / 3,
        "procedure": "grasp",
        "procedures": ["grasp", "weigh"],
        "contexts": {"grasp": ["fingers/fourier", "ft/snapshot"], "weigh": ["ft/snapshot"]},
        "n_sessions": 10,
        "n_sessions_dropped": 1,
        "n_train": 21,
        "n_test": 6,
        "accuracy_by_modality": {"fingers/fourier": _s(0.6, 0.1), "ft/snapshot": _s(0.8)},
        "accuracy_by_context": {
            "grasp": {"fingers/fourier": _s(0.6, 0.1), "ft/snapshot": _s(0.8)},
            "weigh": {"ft/snapshot": _s(0.7)},
        },
        "best_single": "ft/snapshot",
        "pair_table": [
            _pair("a", "b", 1.0, ["ft/snapshot"], {"fingers/fourier": 0.5, "ft/snapshot": 1.0}),
            _pair("a", "c", 0.75, ["fingers/fourier", "ft/snapshot"], {"fingers/fourier": 0.75, "ft/snapshot": 0.75}),
            _pair("b", "c", 0.5, ["ft/snapshot"], {"fingers/fourier": 0.25, "ft/snapshot": 0.5}),
        ],
        "pair_best_share": {"fingers/fourier": 0.25, "ft/snapshot": 0.75},
        "pair_best_mean": 0.75,
        "accuracy_by_strategy": {"best-single": _s(0.8), "averaging": _s(0.9)},
        "accuracy_by_strategy_by_procedure": {
            "grasp": {"averaging": _s(0.9)},
            "all": {"averaging": _s(0.95), "concatenation": _s(0.85)},
        },
        "accuracy_by_procedure": {"grasp": _s(0.9), "all": _s(0.97)},
        "accuracy_by_procedure_feature": {"grasp": {"fourier": _s(0.7), "snapshot": _s(0.6), "both": _s(0.9)}},
        "accuracy_by_n_sessions": {
            "modality": {"ft/snapshot": {"1": _s(0.8), "2": _s(0.9)}},
            "procedure": {"all": {"1": _s(0.97), "2": _s(1.0), "8": _s(1.0)}},
        },
        "unit_seconds": _s(1.5),
        "shape_checks": [{"fact": "fusion helps", "paper": "yes", "ours": "90 > 80", "holds": True}],
    }
    m.update(changes)
    return m


CONFIG = {
    "n_test_sessions": 2,
    "repetitions": 1,
    "kernel": "rbf",
    "second_kernel": "linear",
    "n_lambdas": 5,
    "n_sigmas": 4,
    "train_scores": "leave-one-out",
    "features": "fourier",
    "n_fourier": 8,
    "procedure_strategy": "averaging",
}


def _run(**changes: Any) -> ReportInput[Higy2016Metrics]:
    """The report's input, its metrics held to the experiment's contract first."""
    metrics = _metrics(**changes)
    check_metrics(Higy2016Metrics, metrics)
    return ReportInput(metrics, CONFIG, {"accuracy_by_procedure": {"all": 99.0}})


def test_intro_names_the_procedures_and_the_source() -> None:
    p = hg.intro_paragraphs(_run())
    assert "3 objects (chance 33.3%)" in p[0] and "Procedures: grasp, weigh; studied alone: grasp." in p[0]
    assert "5 x 4 grid" in p[1] and p[2].startswith("The paper's numbers (Higy et al. 2016)")


def test_checks_and_modality_tables() -> None:
    assert [list(r) for r in hg.checks_table(_run()).rows] == [["fusion helps", "yes", "90 > 80", "yes"]]
    t = hg.modality_table(_run())
    assert t.caption.endswith("grasp") and [list(r) for r in t.rows] == [
        ["fingers/fourier", "60.0 ± 10.0"],
        ["ft/snapshot", "80.0 ± 0.0"],
    ]


def test_hard_pairs_hardest_first_without_the_perfect_ones() -> None:
    t = hg.hard_pairs_table(_run())
    assert "(mean best pair accuracy 75.0%)" in t.caption
    assert [list(r) for r in t.rows] == [
        ["b vs c", "50.0", "ft/snapshot"],
        ["a vs c", "75.0", "fingers/fourier, ft/snapshot"],
    ]


def test_strategy_tables() -> None:
    assert [list(r) for r in hg.strategy_table(_run()).rows] == [
        ["best-single", "80.0 ± 0.0"],
        ["averaging", "90.0 ± 0.0"],
    ]
    t = hg.strategy_by_procedure_table(_run())
    assert t.header == ["strategy", "grasp", "all"]
    assert [list(r) for r in t.rows] == [
        ["averaging", "90.0 ± 0.0", "95.0 ± 0.0"],
        ["concatenation", "—", "85.0 ± 0.0"],
    ]


def test_procedure_table_adds_single_feature_rows() -> None:
    assert [list(r) for r in hg.procedure_table(_run()).rows] == [
        ["grasp", "90.0 ± 0.0"],
        ["all", "97.0 ± 0.0"],
        ["grasp (fourier)", "70.0 ± 0.0"],
        ["grasp (snapshot)", "60.0 ± 0.0"],
    ]


def test_sessions_table_columns_are_the_context_session_counts() -> None:
    t = hg.sessions_table(_run())
    assert t.header == ["group", "1", "2"]
    assert [list(r) for r in t.rows] == [
        ["ft/snapshot", "80.0 ± 0.0", "90.0 ± 0.0"],
        ["all", "97.0 ± 0.0", "100.0 ± 0.0"],
    ]


def test_figures() -> None:
    run = _run()
    figs = [
        hg.modality_figure(run),
        hg.pair_figure(run),
        hg.pair_share_figure(run),
        hg.strategy_figure(run),
        hg.procedure_figure(run),
        hg.sessions_modality_figure(run),
        hg.sessions_procedure_figure(run),
    ]
    assert all(f.png.startswith(PNG) for f in figs)
    assert "best-single = ft/snapshot" in figs[3].caption and "averaging over each procedure" in figs[4].caption


def test_sections_in_page_order() -> None:
    titles = [s.title for s in hg.higy2016_sections(_run())]
    assert titles == [
        "Summary",
        "Single contexts (grasp)",
        "Object pairs",
        "Combination strategies",
        "Procedures",
        "Repeated sessions",
    ]
