from __future__ import annotations

import io

import numpy as np
from PIL import Image

from sensorimotor.report.figures import HEATMAP_ANNOTATE_MAX, heatmap


def _size(png: bytes) -> tuple[int, int]:
    return Image.open(io.BytesIO(png)).size


def test_heatmap_of_many_classes_stops_growing() -> None:
    rng = np.random.default_rng(0)
    small = [f"o{i}" for i in range(5)]
    big = [f"o{i}" for i in range(3 * HEATMAP_ANNOTATE_MAX)]
    w_small, _ = _size(heatmap(small, small, rng.random((5, 5))))
    w_big, h_big = _size(heatmap(big, big, rng.random((len(big), len(big)))))
    assert w_small < w_big <= 16 * 110 + 100 and h_big <= 14 * 110 + 100
