"""Each table and figure of the ``sinapov2011`` report, on a tiny synthetic run."""

from __future__ import annotations

from typing import Any

from sensorimotor.experiments.metrics import check_metrics
from sensorimotor.experiments.metrics.sinapov2011 import Sinapov2011Metrics
from sensorimotor.report import sections_sinapov2011 as s11
from sensorimotor.report.types import ReportInput

PNG = b"\x89PNG"


def _s(mean: float | None, std: float = 0.0) -> dict[str, Any]:
    return {"mean": mean, "std": std, "values": [] if mean is None else [mean]}


def _metrics(**changes: Any) -> dict[str, Any]:
    m: dict[str, Any] = {
        "n_objects": 4,
        "chance": 0.25,
        "n_folds": 5,
        "modalities": {"audio": "audio", "torque": "proprioception"},
        "table1": {
            "lift": {"audio": _s(0.5), "combined": _s(0.8, 0.1)},
            "drop": {"audio": _s(0.6), "combined": _s(0.9)},
            "average": {"audio": 0.55, "combined": 0.85},
        },
        "reliability_by_context": {"lift/audio": _s(0.4), "drop/audio": _s(0.5)},
        "accuracy_by_n_behaviors": {"1": _s(0.8), "2": _s(0.9, 0.02)},
        "accuracy_by_behavior_set": {"lift": 0.75, "drop": 0.85, "lift+drop": 0.9},
        "accuracy_by_n_objects": {
            "combined": {"lift": {"2": _s(1.0), "4": _s(0.8)}, "drop": {"2": _s(0.9), "4": _s(0.7)}}
        },
        "accuracy_by_n_objects_mean": {"audio": {"2": _s(0.9), "4": _s(0.6)}, "combined": {"2": _s(1.0), "4": _s(0.8)}},
        "ri_same_vs_different": {
            "by_condition": {
                "audio": {
                    "single": {"lift": 0.5, "drop": 0.6},
                    "same": _s(0.02),
                    "different": _s(0.05),
                    "same_by_behavior": {"lift": 0.02, "drop": 0.02},
                    "different_by_pair": {"lift+drop": 0.05},
                },
                "combined": {
                    "single": {"lift": 0.8, "drop": 0.9},
                    "same": _s(0.03),
                    "different": _s(None),
                    "same_by_behavior": {"lift": 0.03, "drop": 0.03},
                    "different_by_pair": {"lift+drop": None},
                },
            },
            "condition": "combined",
            "same": _s(0.03),
            "different": _s(None),
        },
        "disagreement_points": [
            {"condition": "audio", "pair": "lift+drop", "disagreement": 0.2, "improvement": 0.05},
            {"condition": "combined", "pair": "lift+drop", "disagreement": 0.1, "improvement": 0.01},
        ],
        "disagreement_fit": {"slope": 0.4, "intercept": -0.01, "r": 0.5, "p": 0.03, "r_by_condition": {"audio": 0.6}},
        "disagreement_fit_r": 0.5,
        "active_vs_random_by_k": {
            "k": [1, 2],
            "active": [0.8, 0.95],
            "random": [0.7, float("nan")],
            "best_fixed": [0.75, 0.9],
            "best_fixed_orders": [["lift", "drop"], ["drop", "lift"]],
            "active_first": {"lift": 3, "drop": 0, "shake": 5},
        },
        "modality_units": {
            "audio": {
                "quantization_error": 0.1234,
                "topographic_error": 0.05,
                "mean_length": 12.4,
                "gap": 0.5,
                "seconds_align": 1.25,
                "gcups": 2.0,
                "seconds_som": 0.5,
                "seconds_load": 0.25,
            }
        },
        "peers": {},
    }
    m.update(changes)
    return m


CONFIG = {"k": 3, "som_rows": 4, "som_cols": 5, "costs": "euclidean"}
REFERENCE = {
    "table1": {"lift": {"combined": 70.0}, "average": {"combined": 75.0}},
    "accuracy_by_n_behaviors": {"1": 60.0, "3": 80.0},
}


def _run(**changes: Any) -> ReportInput[Sinapov2011Metrics]:
    """The report's input, its metrics held to the experiment's contract first."""
    metrics = _metrics(**changes)
    check_metrics(Sinapov2011Metrics, metrics)
    return ReportInput(metrics, CONFIG, REFERENCE, {"name": "tiny"})


def test_intro_has_one_line_per_modality() -> None:
    p = s11.intro_paragraphs(_run())
    assert len(p) == 2 and "4 objects (chance 25.0%), 5-fold" in p[0] and "3-NN" in p[0] and "4x5 SOM" in p[0]
    assert p[1].startswith("audio: SOM quantisation error 0.123, topographic error 0.050, mean sequence length 12")


def test_table1_adds_the_paper_column_only_where_it_has_one() -> None:
    t = s11.table1(_run())
    assert t.header == ["behaviour", "audio (ours)", "combined (ours)", "combined (paper)"]
    assert [list(r) for r in t.rows] == [
        ["lift", "50.0 ± 0.0", "80.0 ± 10.0", "70.0"],
        ["drop", "60.0 ± 0.0", "90.0 ± 0.0", "—"],
        ["average", "55.0", "85.0", "75.0"],
    ]


def test_reliability_table() -> None:
    assert [list(r) for r in s11.reliability_table(_run()).rows] == [
        ["lift/audio", "40.0 ± 0.0"],
        ["drop/audio", "50.0 ± 0.0"],
    ]


def test_behaviors_table_sets_the_paper_beside_ours() -> None:
    assert [list(r) for r in s11.behaviors_table(_run()).rows] == [[1, "80.0 ± 0.0", "60.0"], [2, "90.0 ± 2.0", "—"]]


def test_improvement_table_compares_different_and_same() -> None:
    rows = [list(r) for r in s11.improvement_table(_run()).rows]
    assert rows == [["audio", "2.0 ± 0.0", "5.0 ± 0.0", "yes"], ["combined", "3.0 ± 0.0", "—", "—"]]


def test_improvement_figure_needs_conditions() -> None:
    fig = s11.improvement_figure(_run())
    assert fig is not None and fig.png.startswith(PNG)
    assert s11.improvement_figure(_run(ri_same_vs_different={})) is None  # the pair protocol did not run
    assert s11.improvement_table(_run(ri_same_vs_different={})).rows == []


def test_fit_paragraph_and_figure_need_a_fit() -> None:
    (text,) = s11.fit_paragraphs(_run())
    assert text == (
        "Linear fit over all 2 points: improvement = 40.0 x disagreement -1.0 points, r = 0.50; per condition r: "
        "audio 0.60"
    )
    fig = s11.disagreement_figure(_run())
    assert fig is not None and "r = 0.50 (p = 0.03)" in fig.caption
    assert s11.fit_paragraphs(_run(disagreement_fit={})) == ["Too few behaviour pairs for a fit."]
    assert s11.disagreement_figure(_run(disagreement_fit={})) is None


def test_online_table_and_first_choices() -> None:
    assert [list(r) for r in s11.online_table(_run()).rows] == [[1, "80.0", "70.0", "75.0"], [2, "95.0", "—", "90.0"]]
    assert s11.online_paragraphs(_run()) == ["First behaviour chosen (test items per behaviour): shake 5, lift 3."]


def test_objects_figures() -> None:
    fig9 = s11.objects_figure(_run())
    assert fig9.name == "accuracy_by_n_objects" and "(combined)" in fig9.caption and fig9.png.startswith(PNG)
    assert s11.objects_mean_figure(_run()).png.startswith(PNG)


def test_peers_table_names_the_best_method() -> None:
    assert s11.peers_table(_run()) is None
    peers = {  # every method has a row for every behaviour, "drop" an empty one here
        "ours": {"lift": {"audio": _s(0.5), "combined": _s(0.9)}, "drop": {}},
        "dtw-knn": {"lift": {"audio": _s(0.7)}, "drop": {}},
    }
    t = s11.peers_table(_run(peers=peers))
    assert t is not None and t.header == [
        "behaviour",
        "condition",
        "ours (SOM + Needleman-Wunsch k-NN)",
        "DTW k-NN (tslearn)",
        "best",
    ]
    assert [list(r) for r in t.rows] == [
        ["lift", "audio", "50.0 ± 0.0", "70.0 ± 0.0", "DTW k-NN (tslearn)"],
        ["lift", "combined", "90.0 ± 0.0", "—", "ours (SOM + Needleman-Wunsch k-NN)"],
        ["drop", "audio", "—", "—", "—"],
        ["drop", "combined", "—", "—", "—"],
    ]


def test_peers_summary_puts_mean_accuracy_beside_wall_time() -> None:
    assert s11.peers_summary_table(_run()) is None
    peers = {
        "ours": {"lift": {"audio": _s(0.5), "combined": _s(0.9)}, "drop": {"audio": _s(0.7), "combined": _s(0.8)}},
        "minirocket": {"lift": {"audio": _s(0.6), "combined": _s(1.0)}, "drop": {"audio": _s(0.4)}},
    }
    t = s11.peers_summary_table(_run(peers=peers, peer_seconds={"ours": 12.34, "minirocket": 5.0}))
    assert t is not None and t.header == ["method", "audio", "combined", "wall time (s)"]
    assert [list(r) for r in t.rows] == [
        ["ours (SOM + Needleman-Wunsch k-NN)", "60.0", "85.0", "12.3"],
        ["MiniRocket + ridge (sktime)", "50.0", "—", "5.0"],  # a mean over some behaviours would mislead
    ]
    old_run = s11.peers_summary_table(_run(peers=peers))  # a run from before the timings were kept
    assert old_run is not None and [r[-1] for r in old_run.rows] == ["—", "—"]


def test_sections_leave_out_peers_when_there_are_none() -> None:
    titles = [s.title for s in s11.sinapov2011_sections(_run())]
    assert titles[0] == "Table I: one behaviour" and "Peers on the same folds" not in titles and len(titles) == 6
