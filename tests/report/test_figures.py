from __future__ import annotations

import io

import numpy as np
from PIL import Image

from sensorimotor.report.figures import (
    HEATMAP_ANNOTATE_MAX,
    bars_with_reference,
    color_limits,
    exploration_figure,
    heatmap,
    lines,
)


def _size(png: bytes) -> tuple[int, int]:
    return Image.open(io.BytesIO(png)).size


def test_heatmap_of_many_classes_stops_growing() -> None:
    rng = np.random.default_rng(0)
    small = [f"o{i}" for i in range(5)]
    big = [f"o{i}" for i in range(3 * HEATMAP_ANNOTATE_MAX)]
    w_small, _ = _size(heatmap(small, small, rng.random((5, 5))))
    w_big, h_big = _size(heatmap(big, big, rng.random((len(big), len(big)))))
    assert w_small < w_big <= 16 * 110 + 100 and h_big <= 14 * 110 + 100


def test_a_heatmap_of_percentages_never_scales_past_100() -> None:
    # Every pair at 100%: matplotlib alone would draw a colour bar from 90 to 110.
    assert color_limits(np.full((3, 3), 100.0), vmax=100.0) == (99.0, 100.0)
    assert color_limits(np.array([[50.0, np.nan], [80.0, 100.0]]), vmax=100.0) == (50.0, 100.0)
    assert color_limits(np.array([[2.0, 5.0]])) == (2.0, 5.0)
    assert color_limits(np.full((2, 2), np.nan)) == (0.0, 1.0)


def test_exploration_figure_of_a_session_log() -> None:
    belief = {"a": 0.2, "b": 0.3, "c": 0.5}
    records = [
        {"record": "session", "query": "object", "object": "a", "truth": "a",
         "prior": {"a": 1 / 3, "b": 1 / 3, "c": 1 / 3}, "stop_rule": {"confidence": 0.9}, "cost_unit": "s"},
        {"record": "step", "step": 1, "behavior": "lift", "cost": 1.5, "spent": 1.5, "posterior": belief},
        {"record": "step", "step": 2, "behavior": "drop", "cost": 1.0, "spent": 2.5,
         "posterior": {"a": 0.95, "b": 0.03, "c": 0.02}},
        {"record": "decision", "answer": "a", "correct": True, "stopped": "confidence", "behaviors": 2, "spent": 2.5},
    ]  # fmt: skip
    png = exploration_figure(records, classes_shown=2)
    assert png.startswith(b"\x89PNG") and _size(png)[0] > 300


def test_names_with_tex_in_them_are_drawn_as_written() -> None:
    import matplotlib

    money, tex = "mug_$5_or_$10", r"$\frac{a}{"
    before = matplotlib.rcParams["text.parse_math"]
    for png in (
        bars_with_reference([money, tex], [50.0, 60.0], [1.0, 2.0], reference={money: 40.0}, title=money),
        heatmap([money, tex], [money, tex], np.eye(2), title=tex),
        lines([1, 2], {money: ([1.0, 2.0], None), tex: ([2.0, 3.0], [0.1, 0.1])}, xlabel=tex),
    ):
        assert png.startswith(b"\x89PNG")
    belief = {money: 0.6, tex: 0.4}
    records = [
        {"record": "session", "query": "object", "object": money, "truth": money, "prior": {money: 0.5, tex: 0.5},
         "stop_rule": {"confidence": 0.9}, "cost_unit": "s"},
        {"record": "step", "step": 1, "behavior": "lift_$x$", "cost": 1.0, "spent": 1.0, "posterior": belief},
        {"record": "decision", "answer": money, "correct": True, "stopped": "exhausted", "behaviors": 1, "spent": 1.0},
    ]  # fmt: skip
    assert exploration_figure(records).startswith(b"\x89PNG")
    assert matplotlib.rcParams["text.parse_math"] == before  # a user's own matplotlib keeps its setting
