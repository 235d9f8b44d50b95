"""The one seeding module: seeds keyed by names, stable, independent of positions."""

from __future__ import annotations

import hashlib
import os
import subprocess
import sys

import numpy as np
import pytest

from sensorimotor.seeding import derive_seed, generator, key_digest, seed_sequence, streams


def test_derive_seed_is_stable_and_depends_on_every_part() -> None:
    a = derive_seed(0, "interaction", "cup", "lift", 1, bits=63)
    assert a == derive_seed(0, "interaction", "cup", "lift", 1, bits=63)
    others = {
        derive_seed(1, "interaction", "cup", "lift", 1, bits=63),
        derive_seed(0, "interaction", "can", "lift", 1, bits=63),
        derive_seed(0, "interaction", "cup", "shake", 1, bits=63),
        derive_seed(0, "interaction", "cup", "lift", 2, bits=63),
    }
    assert a not in others and len(others) == 4


def test_derive_seed_widths() -> None:
    values32 = [derive_seed(s, "k") for s in range(200)]
    values63 = [derive_seed(s, "k", bits=63) for s in range(200)]
    assert all(0 <= v < 2**32 for v in values32) and max(values32) >= 2**31
    assert all(0 <= v < 2**63 for v in values63) and max(values63) >= 2**62
    with pytest.raises(ValueError, match="bits"):
        derive_seed(0, "k", bits=64)


def test_the_digest_is_sha256_of_the_key_path() -> None:
    # The documented derivation, written out: a change to it changes every figure.
    assert key_digest(3, "folds", "a", 2) == hashlib.sha256(b"3/folds/a/2").digest()
    assert derive_seed(3, "folds", "a", 2) == int.from_bytes(hashlib.sha256(b"3/folds/a/2").digest()[:4], "little")
    assert key_digest(3, np.int64(2)) == key_digest(3, 2)


@pytest.mark.parametrize("bad", [-1, 1.5, "0", True, None])
def test_bad_seeds_are_refused(bad: object) -> None:
    with pytest.raises(ValueError, match="seed"):
        derive_seed(bad, "k")  # type: ignore[arg-type]


def test_generators_are_reproducible_and_keyed() -> None:
    assert np.array_equal(generator(5, "catalogue", "a").random(4), generator(5, "catalogue", "a").random(4))
    assert not np.array_equal(generator(5, "catalogue", "a").random(4), generator(5, "catalogue", "b").random(4))
    assert seed_sequence(5, "x").entropy == int.from_bytes(key_digest(5, "x"), "little")


def test_streams_do_not_depend_on_the_other_names() -> None:
    one = streams(9, ("sensors",))["sensors"].random(3)
    many = streams(9, ("variation", "pieces", "sensors", "audio"))
    assert np.array_equal(one, many["sensors"].random(3))
    assert not np.array_equal(many["variation"].random(3), many["pieces"].random(3))
    with pytest.raises(ValueError, match="distinct"):
        streams(9, ("a", "a"))


def test_derived_seeds_are_the_same_in_another_process() -> None:
    code = "from sensorimotor.seeding import derive_seed; print(derive_seed(0, 'unit', 'a', bits=63))"
    env = {**os.environ, "PYTHONHASHSEED": "123"}
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True, env=env)
    assert int(out.stdout) == derive_seed(0, "unit", "a", bits=63)
