"""Every seed the package derives, from one run seed and a key made of names.

A run has one integer seed. Everything random in it - a simulated interaction, a catalogue's
objects, a sensor's noise, an experiment unit's folds - gets its own seed or generator from
that seed and a *key*: a path of names such as ``("catalogue", "ordering32")`` or
``("interaction", "bottle_1", "shake", 3)``. The key is joined with ``/`` and hashed with
SHA-256, so a derived seed

- depends only on the run seed and the names, never on an index in a list (adding an object,
  a behaviour, a catalogue kind or a noise stream leaves every other value unchanged);
- is the same on every process, platform and Python version (no salted ``hash``).

Integer seeds are the digest's leading bytes; generators are
``numpy.random.default_rng(numpy.random.SeedSequence(<the digest as a 256-bit integer>))``.
Parts are joined with ``/``, so ``("a/b",)`` and ``("a", "b")`` are the same key: a key is
a path, and callers spell each path one way.
"""

from __future__ import annotations

import hashlib
from collections.abc import Sequence

import numpy as np

__all__ = ["SCHEME", "derive_seed", "generator", "key_digest", "seed_sequence", "streams"]

#: The derivation's name, stored with whatever it seeds (a simulated dataset's generation
#: parameters): a dataset made with another derivation is not resumed or extended by this one.
SCHEME = "sha256-key-path/1"
#: The widths :func:`derive_seed` can give: 32 bits (what scikit-learn's ``random_state``
#: and ``numpy.random.RandomState`` accept) or 63 (a non-negative signed 64-bit integer).
BITS = (32, 63)

KeyPart = str | int


def _check_seed(seed: object) -> int:
    if isinstance(seed, bool) or not isinstance(seed, int | np.integer) or int(seed) < 0:
        raise ValueError(f"seed: expected a non-negative integer, got {seed!r}")
    return int(seed)


def key_digest(seed: int, *key: KeyPart) -> bytes:
    """The SHA-256 digest behind every value derived from ``seed`` and ``key``.

    Parameters
    ----------
    seed : int
        The run's seed (non-negative).
    *key : str or int
        The names that say what is seeded; integers are written in decimal.

    Returns
    -------
    bytes
        32 bytes: ``sha256(f"{seed}/{key[0]}/{key[1]}/...")``.
    """
    path = "/".join(str(int(k)) if isinstance(k, int | np.integer) else str(k) for k in key)
    return hashlib.sha256(f"{_check_seed(seed)}/{path}".encode()).digest()


def derive_seed(seed: int, *key: KeyPart, bits: int = 32) -> int:
    """An integer seed for what ``key`` names.

    Parameters
    ----------
    seed : int
        The run's seed.
    *key : str or int
        What is seeded (see the module docstring).
    bits : {32, 63}
        The width: 32 for scikit-learn estimators, 63 for a seed in ``[0, 2**63)``.

    Returns
    -------
    int
        The digest's first 4 bytes (``bits=32``) or first 8 bytes less one bit (``bits=63``),
        little-endian.
    """
    if bits not in BITS:
        raise ValueError(f"bits: expected one of {BITS}, got {bits!r}")
    digest = key_digest(seed, *key)
    if bits == 32:
        return int.from_bytes(digest[:4], "little")
    return int.from_bytes(digest[:8], "little") >> 1


def seed_sequence(seed: int, *key: KeyPart) -> np.random.SeedSequence:
    """A :class:`numpy.random.SeedSequence` whose entropy is the whole 256-bit digest."""
    return np.random.SeedSequence(int.from_bytes(key_digest(seed, *key), "little"))


def generator(seed: int, *key: KeyPart) -> np.random.Generator:
    """A generator for what ``key`` names: ``default_rng(seed_sequence(seed, *key))``."""
    return np.random.default_rng(seed_sequence(seed, *key))


def streams(seed: int, names: Sequence[str]) -> dict[str, np.random.Generator]:
    """Independent generators, one per name, each keyed by its name (not its position).

    Parameters
    ----------
    seed : int
        The seed they derive from (for example an interaction's).
    names : sequence of str
        Distinct stream names, such as ``("variation", "sensors")``.

    Returns
    -------
    dict of str to numpy.random.Generator
        ``{name: generator(seed, "stream", name)}``: a stream's values do not change when
        streams are added, removed or reordered.
    """
    if len(set(names)) != len(names):
        raise ValueError(f"names: expected distinct stream names, got {list(names)!r}")
    return {n: generator(seed, "stream", n) for n in names}
