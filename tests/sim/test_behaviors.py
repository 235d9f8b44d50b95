"""Behaviour scripts and trial-to-trial variation (no physics needed)."""

from __future__ import annotations

import math

import numpy as np
import pytest

from sensorimotor.errors import InvalidOptionError
from sensorimotor.sim.catalogue import ObjectParams, make_catalogue
from sensorimotor.sim.scenes.arm.behaviors import (
    BEHAVIORS,
    MAX_OFFSET,
    PRESS_FORCE,
    Script,
    describe,
    draw_variation,
    grasp_height_range,
    make_script,
)
from sensorimotor.sim.scenes.arm.world import FINGER_MAX, OBJECT_HOME, PAD_HALF, PALM_CLEARANCE

CYL = ObjectParams("cyl", "test", "cylinder", 0.06, 0.06, 0.12, 0.1, "wood", "none", 0.0, math.inf)
TALL = ObjectParams("tall", "test", "cylinder", 0.06, 0.06, 0.25, 0.1, "wood", "none", 0.0, math.inf)
SHORT = ObjectParams("short", "test", "box", 0.05, 0.07, 0.04, 0.1, "wood", "none", 0.0, math.inf)


@pytest.mark.parametrize("behavior", BEHAVIORS)
def test_every_behaviour_has_a_script_of_a_few_seconds(behavior: str) -> None:
    var = draw_variation(CYL, np.random.default_rng(0))
    script = make_script(behavior, CYL, var)
    assert isinstance(script, Script) and script.behavior == behavior
    assert 1.0 <= script.recorded_duration <= 6.0
    assert any(s.record for s in script.segments)
    # Recorded segments come last: the unrecorded ones only prepare the start state.
    flags = [s.record for s in script.segments]
    assert flags == sorted(flags)
    for seg in script.segments:
        assert seg.duration > 0
        if seg.kind == "move":
            assert seg.position is not None and seg.yaw is not None
            assert seg.position[2] > PAD_HALF  # the pads never aim into the table
        if seg.finger is not None:
            assert 0.0 <= seg.finger <= FINGER_MAX
    assert describe(behavior)


def test_press_is_crush_with_a_force_guard() -> None:
    var = draw_variation(CYL, np.random.default_rng(1))
    crush, press = make_script("crush", CYL, var), make_script("press", CYL, var)
    assert crush.segments == press.segments
    guarded = [s for s in crush.segments if s.guard_force is not None]
    assert len(guarded) == 1 and guarded[0].guard_force == PRESS_FORCE
    # It presses below the top by at most 40 % of the height.
    assert guarded[0].position[2] >= CYL.height + PAD_HALF - 0.4 * CYL.height - 1e-9


def test_grasp_heights_keep_pads_off_the_table_and_palm_off_the_top() -> None:
    for obj in (CYL, TALL, SHORT, *make_catalogue("sinapov2011", 50, seed=0)):
        lo, hi = grasp_height_range(obj)
        assert lo <= hi
        assert lo - PAD_HALF > 0.004
        assert lo + PALM_CLEARANCE > obj.height
        for seed in range(5):
            var = draw_variation(obj, np.random.default_rng(seed))
            assert lo <= var.grasp_height <= hi


def test_variation_is_seeded_and_small() -> None:
    a = draw_variation(CYL, np.random.default_rng(5))
    b = draw_variation(CYL, np.random.default_rng(5))
    assert a == b
    draws = [draw_variation(CYL, np.random.default_rng(s)) for s in range(200)]
    dx = np.array([v.dx for v in draws])
    assert 0.004 < dx.std() < 0.01 and np.abs(dx).max() <= MAX_OFFSET + 1e-12
    aim = np.array([v.aim_dx for v in draws])
    assert 0.0005 < aim.std() < 0.005
    speed = np.array([v.speed for v in draws])
    assert speed.min() > 0.9 and speed.max() < 1.1 and speed.std() > 0.01
    # The robot replays its motions at the home spot, wherever the object was put...
    var = draws[0]
    script = make_script("grasp", CYL, var)
    assert script.start_position[0] == pytest.approx(OBJECT_HOME[0] + var.aim_dx)
    assert script.start_position[2] > CYL.height + PAD_HALF
    # ...unless it tracks the object.
    tracked = draw_variation(CYL, np.random.default_rng(0), track_object=True)
    assert tracked.aim_dx - tracked.dx == pytest.approx(var.aim_dx, abs=1e-12)


def test_unknown_behaviour() -> None:
    var = draw_variation(CYL, np.random.default_rng(0))
    with pytest.raises(InvalidOptionError, match="lift"):
        make_script("juggle", CYL, var)
    with pytest.raises(InvalidOptionError):
        describe("juggle")


@pytest.mark.parametrize("behavior", ["lift", "hold", "lower"])
def test_lift_to_holds_every_object_at_one_height(behavior: str) -> None:
    heights = []
    for obj in (SHORT, CYL, TALL):
        var = draw_variation(obj, np.random.default_rng(1))
        relative = make_script(behavior, obj, var)
        absolute = make_script(behavior, obj, var, lift_to=0.35)
        lift_rel = next(s for s in relative.segments if s.label == "lift")
        lift_abs = next(s for s in absolute.segments if s.label == "lift")
        assert lift_rel.position[2] == pytest.approx(var.grasp_height + var.lift_height)
        heights.append(lift_abs.position[2])
    # The same seed: the same jitter, so the same height whatever the object.
    assert heights == pytest.approx([heights[0]] * 3) and abs(heights[0] - 0.35) < 0.01
