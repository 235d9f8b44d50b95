"""The tables ``sensorimotor demo`` prints (:func:`sensorimotor.report.sections_sinapov2011.demo_text`)."""

from typing import Any

from sensorimotor.experiments.metrics import check_metrics
from sensorimotor.experiments.metrics.sinapov2011 import Sinapov2011Metrics
from sensorimotor.report.sections_sinapov2011 import demo_text


def _s(mean: float, std: float = 0.0) -> dict[str, Any]:
    return {"mean": mean, "std": std, "values": [mean]}


METRICS = {
    "table1": {
        "lift": {"audio": _s(0.5, 0.1), "combined": 0.75},  # a spread or a bare number
        "drop": {"audio": None, "combined": _s(0.25)},  # a missing cell (NaN, or no key) prints nan
        "average": {"audio": 0.5, "combined": 0.5},
    },
    "n_objects": 4,
    "chance": 0.25,
    "accuracy_by_n_behaviors": {"1": _s(0.5, 0.05), "2": _s(0.75)},
    "active_vs_random_by_k": {
        "k": [1, 2],
        "active": [0.5, 0.75],
        "random": [0.25, 0.5],
        "best_fixed": [0.5, 0.5],
        "best_fixed_orders": [["lift", "drop"]],
        "active_first": {"lift": 2, "drop": 0},
    },
    # The rest of a run's metrics, which the demo does not print.
    "n_folds": 2,
    "modalities": {"audio": "audio"},
    "reliability_by_context": {},
    "accuracy_by_behavior_set": {"lift": 0.5, "drop": 0.5, "lift+drop": 0.75},
    "accuracy_by_n_objects": {},
    "accuracy_by_n_objects_mean": {},
    "ri_same_vs_different": {},
    "disagreement_points": [],
    "disagreement_fit": {},
    "disagreement_fit_r": None,
    "modality_units": {},
    "peers": {},
}
REFERENCE = {"table1": {"lift": {"audio": 60.0}, "average": {"combined": 82.1}}, "accuracy_by_n_behaviors": {"1": 70.0}}


def test_the_demo_tables_beside_the_papers_numbers() -> None:
    check_metrics(Sinapov2011Metrics, METRICS)
    assert demo_text(METRICS, REFERENCE).split("\n") == [
        "",
        "Table I: accuracy (%) with one behaviour, ours on 4 objects (in brackets the paper's, on 50 real objects)",
        "behaviour                  audio              combined",
        "lift                50.0 ( 60.0)          75.0        ",
        "drop                 nan                  25.0        ",
        "average             50.0                  50.0 ( 82.1)",
        "chance: 25.0%",
        "",
        "Fig. 11: accuracy (%) with 1..N behaviours (mean ± std over behaviour combinations)",
        "  1:  50.0 ±  5.0   (paper 70.0)",
        "  2:  75.0 ±  0.0",
        "",
        "Online recogniser: accuracy (%) after k behaviours, chosen / random order / best fixed order",
        "  k=1:  50.0 /  25.0 /  50.0",
        "  k=2:  75.0 /  50.0 /  50.0",
    ]


def test_without_the_papers_numbers_the_brackets_are_blank() -> None:
    lines = demo_text(METRICS, {}).split("\n")
    assert lines[3] == "lift                50.0                  75.0        "
    assert lines[9] == "  1:  50.0 ±  5.0" and "paper" not in "".join(lines[2:])
