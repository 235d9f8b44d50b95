"""Each table and figure of the ``tatiya2019`` report, on a tiny synthetic run."""

from __future__ import annotations

from typing import Any

import pytest

from sensorimotor.experiments.metrics import check_metrics
from sensorimotor.experiments.metrics.tatiya2019 import Tatiya2019Metrics
from sensorimotor.report import sections_tatiya2019 as ta
from sensorimotor.report.types import ReportInput

PNG = b"\x89PNG"


def _s(*values: float) -> dict[str, Any]:
    mean = sum(values) / len(values)
    std = (sum((v - mean) ** 2 for v in values) / len(values)) ** 0.5
    return {"mean": mean, "std": std, "values": list(values)}


def _projection(source: str, target: str, truth: float, projected: float, rmse: float) -> dict[str, Any]:
    return {
        "source": source,
        "target": target,
        "accuracy_truth": _s(truth),
        "accuracy_projected": _s(projected),
        "accuracy_delta": _s(truth - projected),
        "rmse": _s(rmse),
    }


PROJECTIONS = [
    _projection("lift-audio", "shake-audio", 0.9, 0.5, 0.4),
    _projection("shake-audio", "lift-audio", 0.8, 0.7, 0.2),
    _projection("lift-haptic", "shake-audio", 0.9, 0.85, 0.1),
    _projection("shake-haptic", "lift-haptic", 0.6, 0.3, 0.5),
]


def _metrics(**changes: Any) -> dict[str, Any]:
    """A projections run's metrics; a change to None removes the key (one of the other mode)."""
    m: dict[str, Any] = {
        "mode": "projections",
        "classifier": "svm",
        "chance": 0.5,
        "unit_seconds": _s(2.0),
        "projections": PROJECTIONS,
        "by_method": {
            "encoder-decoder/svm": PROJECTIONS[:2],
            "kernel-ridge/svm": PROJECTIONS[2:],
        },
    }
    m.update(changes)
    return {k: v for k, v in m.items() if v is not None}


CONFIG = {
    "repetitions": 1,
    "n_held_out": 2,
    "hidden": [16],
    "code_size": 8,
    "learning_rate": 0.01,
    "epochs": 30,
    "sweep_projection": "lift-audio->shake-audio",
}
REFERENCE = {
    "top5": {"lift-audio->shake-audio": {"truth": 95.0, "projected": 60.0}, "a-b->c-d": {"truth": 1, "projected": 2}}
}


def _run(**changes: Any) -> ReportInput[Tatiya2019Metrics]:
    """The report's input, its metrics held to the experiment's contract first."""
    metrics = _metrics(**changes)
    check_metrics(Tatiya2019Metrics, metrics)
    return ReportInput(metrics, CONFIG, REFERENCE)


def test_intro() -> None:
    (p,) = ta.intro_paragraphs(_run())
    assert p.startswith("1 repetitions of 2 source-only categories (chance 50%)") and "unit time 2.0 s" in p


def test_top_projections_smallest_delta_first() -> None:
    t = ta.top_projections_table(_run())
    assert [r[0] for r in t.rows] == [
        "lift-haptic->shake-audio",
        "shake-audio->lift-audio",
        "shake-haptic->lift-haptic",
        "lift-audio->shake-audio",
    ]
    assert list(t.rows[-1]) == ["lift-audio->shake-audio", "90.0 ± 0.0", "50.0 ± 0.0", "40.0 ± 0.0", "95.0 / 60.0"]
    assert t.rows[0][-1] == "—"


def test_authors_table_sets_ours_beside_theirs() -> None:
    assert [list(r) for r in ta.authors_top_table(_run()).rows] == [
        ["lift-audio->shake-audio", "95.0 / 60.0", "90.0 ± 0.0 / 50.0 ± 0.0"],
        ["a-b->c-d", "1.0 / 2.0", "—"],
    ]


def test_methods_table_means_over_projections() -> None:
    rows = [list(r) for r in ta.methods_table(_run()).rows]
    assert rows == [["encoder-decoder/svm", 2, "60.0", "25.0", "25.0"], ["kernel-ridge/svm", 2, "57.5", "17.5", "17.5"]]


def test_delta_heatmaps_one_per_modality_pair_with_data() -> None:
    names = [f.name for f in ta.delta_heatmaps(_run())]
    assert names == ["delta_audio_to_audio", "delta_haptic_to_audio", "delta_haptic_to_haptic"]


def test_rmse_figure_needs_four_projections() -> None:
    fig = ta.rmse_figure(_run())
    assert fig is not None and fig.png.startswith(PNG) and "cubic fit" in fig.caption
    assert ta.rmse_figure(_run(projections=PROJECTIONS[:3])) is None


def test_pca_figure() -> None:
    assert ta.pca_figure(_run()) is None
    pca = {
        "projection": "lift-audio->shake-audio",
        "real": [[0.0, 1.0], [1.0, 0.0]],
        "real_labels": ["a", "b"],
        "projected": [[0.1, 0.9]],
        "projected_labels": ["a"],
        "explained_variance": [0.5, 0.25],
    }
    fig = ta.pca_figure(_run(pca=pca))
    assert fig is not None and "explained variance 75%" in fig.caption


def test_training_length_from_checkpoints() -> None:
    assert ta.training_length_table(_run()) is None and ta.training_length_paragraphs(_run()) is None
    final = [_projection("a-x", "b-x", 0.9, 0.5, 0.1)]  # delta 0.4
    early = [_projection("a-x", "b-x", 0.9, 0.3, 0.1)]  # delta 0.6
    run = _run(
        by_method={"encoder-decoder/svm": final, "encoder-decoder@10/svm": early, "encoder-decoder@5/knn": early}
    )
    t = ta.training_length_table(run)
    assert t is not None and t.header[-1] == "mean |delta - delta at 30|"
    assert [list(r) for r in t.rows] == [[10, "60.0", "20.0"], [30, "40.0", "0.0"]]
    assert ta.training_length_paragraphs(run) == [
        "The same networks evaluated after fewer epochs (checkpoints of one run), 1 projections x 1 repetitions, "
        "classifier svm."
    ]
    fig = ta.training_length_figure(run)
    assert fig is not None and fig.name == "training_length"


def test_concatenated_table() -> None:
    assert ta.concatenated_table(_run()) is None
    row = {
        "target": "shake-audio",
        "sources": ["lift-audio", "lift-haptic"],
        "concatenated": PROJECTIONS[0],
        "best_single": PROJECTIONS[2],
        "n_single_sources": 2,
    }
    t = ta.concatenated_table(_run(concatenated=[row, dict(row, best_single=None)]))
    assert t is not None
    assert [list(r) for r in t.rows] == [
        ["shake-audio", 2, "90.0 ± 0.0", "50.0 ± 0.0", "40.0 ± 0.0", "lift-haptic", "85.0 ± 0.0", "5.0 ± 0.0"],
        ["shake-audio", 2, "90.0 ± 0.0", "50.0 ± 0.0", "40.0 ± 0.0", "—", "—", "—"],
    ]


def test_shared_sweep_mode() -> None:
    sweep = {
        "1": dict(PROJECTIONS[0], accuracy_truth=_s(0.9), accuracy_projected=_s(0.4, 0.6)),
        "4": dict(PROJECTIONS[0], accuracy_truth=_s(0.9), accuracy_projected=_s(0.8)),
    }
    run = _run(mode="shared-sweep", shared_sweep=sweep, projections=None, by_method=None)
    assert [list(r) for r in ta.shared_sweep_table(run).rows] == [
        [1, "90.0 ± 0.0", "50.0 ± 10.0"],
        [4, "90.0 ± 0.0", "80.0 ± 0.0"],
    ]
    (sec,) = ta.tatiya2019_sections(run)
    assert sec.title == "Fig. 6: shared categories" and [f.name for f in sec.figures] == ["shared_sweep"]
    # Each mode's pieces give nothing on the other mode's metrics.
    assert ta.top_projections_table(run) is None and ta.authors_top_table(run) is None
    assert ta.delta_heatmaps(run) == [] and ta.rmse_figure(run) is None
    assert ta.shared_sweep_table(_run()) is None and ta.shared_sweep_figure(_run()) is None


@pytest.mark.parametrize("extra", [{}, {"concatenated": []}])
def test_projection_sections_leave_out_what_was_not_run(extra: dict[str, Any]) -> None:
    titles = [s.title for s in ta.tatiya2019_sections(_run(**extra))]
    assert titles == ["Transfer: minimum-delta projections", "Figs. 7-8: every projection"]
