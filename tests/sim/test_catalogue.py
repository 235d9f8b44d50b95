"""Object catalogues: distinct, seeded, with physical properties and units."""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest

from sensorimotor.data import ObjectInfo, Quantity
from sensorimotor.errors import DataFormatError, InvalidOptionError
from sensorimotor.sim.catalogue import MAX_WIDTH, ObjectParams, make_catalogue
from sensorimotor.sim.events import MATERIALS

BOTTLE = ObjectParams("bottle_x", "bottle", "cylinder", 0.066, 0.066, 0.21, 0.025, "plastic", "water", 0.5, math.inf)


def test_sinapov2011_has_50_distinct_objects_in_10_categories() -> None:
    cat = make_catalogue("sinapov2011", 50, seed=0)
    assert len(cat) == 50
    assert len({o.name for o in cat}) == 50
    categories = {o.category for o in cat}
    assert len(categories) == 10
    assert {"cup", "bottle", "can", "ball", "box", "container", "foam", "paper", "wood", "metal"} == categories
    # Everything the issue lists is there: fills, rattling contents, soft objects.
    assert {o.contents for o in cat} == {"none", "water", "beads", "rice", "screws"}
    assert any(not o.rigid for o in cat) and any(o.rigid for o in cat)
    assert {o.material for o in cat} <= set(MATERIALS)
    # No two objects have identical physical parameters.
    keys = {dataclasses.astuple(o)[2:] for o in cat}
    assert len(keys) == 50


def test_sinapov2011_contains_confusable_objects() -> None:
    cat = {o.name: o for o in make_catalogue("sinapov2011", 50, seed=0)}
    bottles = [o for o in cat.values() if o.category == "bottle" and o.width > 0.062]
    # The same bottle empty, half and full: same outline, different fill.
    assert {o.fill > 0 for o in bottles} == {True, False}
    assert max(o.height for o in bottles) - min(o.height for o in bottles) < 0.02


def test_catalogue_is_seeded() -> None:
    a = make_catalogue("sinapov2011", 50, seed=3)
    b = make_catalogue("sinapov2011", 50, seed=3)
    c = make_catalogue("sinapov2011", 50, seed=4)
    assert a == b
    assert a != c
    assert [o.name for o in a] == [o.name for o in c]


@pytest.mark.parametrize("n", [1, 7, 10, 64])
def test_catalogue_sizes(n: int) -> None:
    cat = make_catalogue("sinapov2011", n, seed=0)
    assert len(cat) == n
    assert len({o.name for o in cat}) == n
    if n >= 10:
        assert len({o.category for o in cat}) == 10


def test_ordering32_spreads_weight_height_width_uniformly_and_independently() -> None:
    cat = make_catalogue("ordering32", 32, seed=0)
    assert len(cat) == 32 and len({o.name for o in cat}) == 32
    props = np.array([[o.mass * 1000, o.height * 1000, o.width * 1000] for o in cat])
    lo, hi = props.min(0), props.max(0)
    assert hi[0] - lo[0] > 500 and hi[1] - lo[1] > 200 and hi[2] - lo[2] > 50
    # A Latin hypercube: every 1/8 of each range holds 4 objects.
    for j in range(3):
        counts = np.histogram(props[:, j], bins=8, range=(lo[j], hi[j] + 1e-9))[0]
        assert counts.min() >= 2 and counts.max() <= 6
    corr = np.corrcoef(props.T)
    assert np.abs(corr[np.triu_indices(3, 1)]).max() < 0.5
    assert all(o.width <= MAX_WIDTH for o in cat)


def test_object_info_has_units() -> None:
    info = BOTTLE.to_object_info()
    assert isinstance(info, ObjectInfo)
    assert info.category == "bottle"
    p = info.properties
    assert p["weight"].unit == "g" and p["weight"].value == pytest.approx(BOTTLE.mass * 1000, abs=1e-3)
    assert p["height"].unit == "mm" and p["height"].value == pytest.approx(210.0)
    assert p["width"].unit == "mm" and p["width"].value == pytest.approx(66.0)
    assert p["material"] == "plastic" and p["contents"] == "water"
    assert p["compliance"] == Quantity(0.0, "m/N")
    soft = dataclasses.replace(BOTTLE, contents="none", fill=0.0, stiffness=500.0)
    assert soft.to_object_info().properties["compliance"].value == pytest.approx(1 / 500)


def test_mass_includes_contents() -> None:
    half = BOTTLE
    full = dataclasses.replace(BOTTLE, fill=1.0)
    empty = dataclasses.replace(BOTTLE, contents="none", fill=0.0)
    assert empty.mass == pytest.approx(0.025)
    assert half.contents_mass == pytest.approx(0.5 * full.contents_mass)
    # ~0.65 l inside a 6.6 x 21 cm bottle.
    assert 0.5 < full.contents_mass < 0.8


@pytest.mark.parametrize(
    ("change", "error"),
    [
        ({"shape": "cone"}, InvalidOptionError),
        ({"material": "cheese"}, InvalidOptionError),
        ({"contents": "sand"}, InvalidOptionError),
        ({"width": -0.01}, DataFormatError),
        ({"height": math.nan}, DataFormatError),
        ({"fill": 1.5}, DataFormatError),
        ({"contents": "none", "fill": 0.3}, DataFormatError),
        ({"stiffness": 0.0}, DataFormatError),
        ({"stiffness": 500.0}, DataFormatError),  # contents need a rigid shell
        ({"shape": "sphere"}, DataFormatError),  # contents need a cylinder or box
        ({"width": 0.2, "depth": 0.2}, DataFormatError),  # wider than the gripper opens
        ({"name": ""}, DataFormatError),
    ],
)
def test_object_params_are_validated(change: dict, error: type[Exception]) -> None:
    with pytest.raises(error):
        dataclasses.replace(BOTTLE, **change)


def test_make_catalogue_rejects_bad_arguments() -> None:
    with pytest.raises(InvalidOptionError, match="sinapov2011"):
        make_catalogue("handheld11", 11, seed=0)
    with pytest.raises(DataFormatError):
        make_catalogue("sinapov2011", 0, seed=0)
    with pytest.raises(DataFormatError):
        make_catalogue("sinapov2011", 2.5, seed=0)  # type: ignore[arg-type]
