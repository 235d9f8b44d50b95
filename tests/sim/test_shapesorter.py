"""The shape-sorter scene: a matched block enters its hole, a mismatched one never does."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

pytest.importorskip("mujoco")

from sensorimotor.errors import InvalidOptionError
from sensorimotor.sim.presets import get_preset
from sensorimotor.sim.scenes.shape_sorter.episode import (
    BLOCK_SHAPES,
    PLATE_TOP,
    ShapeSorterConfig,
    ShapeSorterPair,
    check_sizes,
    make_shapesorter_catalogue,
    run_trial,
    simulate_shapesorter_interaction,
)

#: Aimed straight at the hole's centre, aligned, one behaviour: the quickest trial that can enter.
AIMED = ShapeSorterConfig(
    start_offset=0.0, region_radius=0.0, yaw_range=0.0, max_behaviors=1, after_entry=1, move_time=(1.0, 1.5), pause=0.1
)


def test_sizes_rule_out_every_mismatched_pair() -> None:
    check_sizes()
    # With a clearance this large the circle block would slip into the hexagon hole.
    with pytest.raises(RuntimeError, match="circle block would fit the hexagon hole"):
        check_sizes(0.01)


def test_catalogue_and_preset() -> None:
    pairs = make_shapesorter_catalogue("shape-sorter", 9)
    assert [p.name for p in pairs][:3] == ["circle-in-circle", "circle-in-cross", "circle-in-hexagon"]
    assert sum(p.matched for p in pairs) == 3
    info = pairs[4].to_object_info()
    assert info.category == "cross" and info.properties["matched"] == "yes"
    preset = get_preset("shape-sorter")
    assert preset.scene == "shape-sorter" and preset.n_interactions == 180
    with pytest.raises(InvalidOptionError):
        ShapeSorterPair("square", "circle")
    with pytest.raises(InvalidOptionError):
        make_shapesorter_catalogue("shape-sorter", 10)


def test_matched_block_enters_its_hole_and_stays() -> None:
    rec = run_trial(ShapeSorterPair("cross", "cross"), seed=0, config=AIMED)
    assert rec.entry_time is not None and 0.0 < rec.entry_time < rec.duration
    k = round(rec.entry_time * rec.rate)
    # Entry is geometric: before it the bottom is above the rim, after it below, within the hole.
    assert rec.block[: k - 1, 2].min() > PLATE_TOP - 0.004
    # It stays: its bottom never rises back to the plate's top (the later moves may lift it a
    # little above the 4 mm that count as "in the hole", but never out), and it is in the hole
    # most of the time.
    assert rec.block[k:, 2].max() < PLATE_TOP - 0.001
    assert rec.in_hole[k:].mean() > 0.8 and rec.block[:, 2].min() < PLATE_TOP - 0.01
    assert rec.torque.shape == (rec.position.shape[0], 7) and np.isfinite(rec.torque).all()
    # One push, then the behaviour of the entry and one more (two moves each).
    assert [m["kind"] for m in rec.moves] == ["push", "t1", "t2", "t1", "t2"]


@pytest.mark.parametrize(("block", "hole"), [("hexagon", "circle"), ("circle", "hexagon"), ("cross", "hexagon")])
def test_mismatched_block_never_enters(block: str, hole: str) -> None:
    rec = run_trial(ShapeSorterPair(block, hole), seed=0, config=AIMED)
    assert rec.entry_time is None and not rec.in_hole.any()
    # Pressed onto the plate right over the hole, it rests on the rim.
    assert rec.block[:, 2].min() > PLATE_TOP - 0.002
    assert [m["kind"] for m in rec.moves] == ["push", "t1", "t2"]


def test_interaction_is_seeded_and_records_the_entry() -> None:
    pair = ShapeSorterPair("circle", "circle")
    a = simulate_shapesorter_interaction(pair, "explore", 3, seed=5, config=AIMED)
    b = simulate_shapesorter_interaction(pair, "explore", 3, seed=5, config=AIMED)
    assert a.id == "circle-in-circle/explore/3" and a.metadata["matched"] is True
    assert a.metadata["entry_time"] is not None and a.metadata["in_hole_after_entry"] > 0.9
    np.testing.assert_array_equal(a.signals["torque"].samples, b.signals["torque"].samples)
    assert a.signals["torque"].rate == 500.0 and a.signals["torque"].n_channels == 7
    with pytest.raises(InvalidOptionError):
        simulate_shapesorter_interaction(pair, "lift", 1, seed=0, config=AIMED)
    with pytest.raises(InvalidOptionError):
        ShapeSorterConfig(modalities=("audio",))


def test_random_exploration_differs_between_seeds() -> None:
    cfg = ShapeSorterConfig(max_behaviors=1, after_entry=1, move_time=(1.0, 1.5), pause=0.1)
    pair = ShapeSorterPair("hexagon", "cross")
    r1, r2 = run_trial(pair, seed=1, config=cfg), run_trial(pair, seed=2, config=cfg)
    assert r1.entry_time is None and r2.entry_time is None
    assert not np.allclose(r1.block[-1], r2.block[-1])
    assert set(BLOCK_SHAPES) == {"circle", "cross", "hexagon"}


def test_generator_writes_a_shape_sorter_dataset(tmp_path: Path) -> None:
    from sensorimotor.data.store import open_dataset
    from sensorimotor.sim.generate import run_generation

    short = {"start_offset": 0.0, "region_radius": 0.0, "yaw_range": 0.0, "max_behaviors": 1, "after_entry": 1}
    rep = run_generation(
        "shape-sorter", tmp_path / "ds", n_objects=2, n_trials=1, progress=False, config_overrides=short
    )
    assert rep.interactions == 2
    ds = open_dataset(tmp_path / "ds")
    meta = {r.object: r.metadata for r in ds.records}
    assert meta["circle-in-circle"]["entry_time"] is not None and meta["circle-in-cross"]["entry_time"] is None
    assert ds.objects["circle-in-cross"].properties["hole"] == "cross"
    assert ds.modality_specs["torque"].rate == 500.0
