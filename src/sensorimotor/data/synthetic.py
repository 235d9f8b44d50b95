"""Tiny seeded synthetic datasets for tests, examples and quick experiments.

Objects differ by a per-object offset, so a classifier has something to learn, and
trials add noise, so it is not trivial.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

from sensorimotor.data.dataset import Dataset
from sensorimotor.data.records import DatasetInfo, Interaction, ObjectInfo, Quantity, Signal


def make_synthetic_dataset(
    *,
    n_categories: int = 2,
    objects_per_category: int = 2,
    behaviors: Sequence[str] = ("lift", "shake"),
    n_trials: int = 3,
    n_features: int = 4,
    n_channels: int = 3,
    n_timepoints: int = 20,
    streams: bool = True,
    features: bool = True,
    noise: float = 0.5,
    seed: int = 0,
) -> Dataset:
    """A small dataset with a ``torque`` stream and/or ``audio`` feature vectors.

    Parameters
    ----------
    n_categories, objects_per_category : int
        Objects are named ``c<k>_o<j>`` in category ``c<k>``.
    behaviors : sequence of str
        Behaviour names.
    n_trials : int
        Trials per (object, behaviour), numbered from 1.
    n_features : int
        Dimension of the ``audio`` feature vectors.
    n_channels, n_timepoints : int
        Shape ``(n_timepoints, n_channels)`` of the ``torque`` streams (500 Hz, N*m).
    streams, features : bool
        Which modalities to include.
    noise : float
        Trial-to-trial noise (standard deviation) relative to the object offsets.
    seed : int
        Seed of every random draw.

    Returns
    -------
    Dataset
        ``n_categories * objects_per_category * len(behaviors) * n_trials`` interactions.
    """
    rng = np.random.default_rng(seed)
    objects = [
        ObjectInfo(
            f"c{k}_o{j}",
            f"c{k}",
            {"weight": Quantity(round(float(rng.uniform(10, 500)), 1), "g"), "material": ("wood", "metal")[j % 2]},
        )
        for k in range(n_categories)
        for j in range(objects_per_category)
    ]
    channels = tuple(f"joint{i + 1}" for i in range(n_channels))
    interactions = []
    for o in objects:
        offset_f = rng.normal(size=n_features)
        offset_s = rng.normal(size=n_channels)
        for b in behaviors:
            for t in range(1, n_trials + 1):
                sig = {}
                feat = {}
                if streams:
                    samples = offset_s + noise * rng.normal(size=(n_timepoints, n_channels))
                    sig["torque"] = Signal(samples, 500.0, channels, ("N*m",) * n_channels)
                if features:
                    feat["audio"] = offset_f + noise * rng.normal(size=n_features)
                interactions.append(Interaction(f"{o.name}/{b}/{t}", o.name, b, t, sig, feat))
    return Dataset.from_interactions(
        interactions,
        objects,
        info=DatasetInfo(name="synthetic", description=f"make_synthetic_dataset(seed={seed})"),
    )


def make_synthetic_recordings(
    *,
    n_objects: int = 4,
    behaviors: Sequence[str] = ("lift", "drop"),
    n_trials: int = 4,
    n_joints: int = 3,
    duration_s: float = 0.2,
    sound_rate: float = 8000.0,
    noise: float = 0.3,
    seed: int = 0,
) -> Dataset:
    """Tiny raw recordings: a ``torque`` stream (500 Hz) and an ``audio`` stream per interaction.

    Each (object, behaviour) has its own torque profile (a ramp and a bump whose height and
    timing depend on both) and its own sound (two tones and a decay); trials add noise and
    jitter the length by a few percent, so sequence methods have something to align.

    Parameters
    ----------
    n_objects : int
        Objects ``o0``, ``o1``, ... in categories ``c0``/``c1`` (alternating).
    behaviors : sequence of str
    n_trials : int
        Trials per (object, behaviour), numbered from 1.
    n_joints : int
        Torque channels.
    duration_s : float
        Nominal length of every recording.
    sound_rate : float
        Audio sample rate in Hz (>= 4 kHz, so the pipeline treats it as sound).
    noise : float
        Trial noise relative to the signal amplitude.
    seed : int

    Returns
    -------
    Dataset
        ``n_objects * len(behaviors) * n_trials`` interactions.
    """
    rng = np.random.default_rng(seed)
    objects = [ObjectInfo(f"o{i}", f"c{i % 2}", {}) for i in range(n_objects)]
    channels = tuple(f"joint{i + 1}" for i in range(n_joints))
    interactions = []
    for o in objects:
        for b in behaviors:
            gain = rng.uniform(0.5, 2.0, size=n_joints)
            when = rng.uniform(0.3, 0.7)
            tones = rng.uniform(300, 3000, size=2)
            decay = rng.uniform(5, 30)
            for t in range(1, n_trials + 1):
                dur = duration_s * (1 + rng.uniform(-0.05, 0.05))
                n_t = max(8, round(dur * 500))
                u = np.linspace(0, 1, n_t)[:, None]
                bump = np.exp(-(((u - when) / 0.08) ** 2))
                torque = gain * (u + 2 * bump) + noise * rng.normal(size=(n_t, n_joints))
                n_a = round(dur * sound_rate)
                ts = np.arange(n_a) / sound_rate
                wave = np.exp(-decay * ts) * (
                    np.sin(2 * np.pi * tones[0] * ts) + 0.5 * np.sin(2 * np.pi * tones[1] * ts)
                )
                wave = wave + noise * 0.1 * rng.normal(size=n_a)
                sig = {
                    "torque": Signal(torque, 500.0, channels, ("N*m",) * n_joints),
                    "audio": Signal((0.5 * wave / max(np.abs(wave).max(), 1e-9))[:, None], sound_rate, ("mic",), ("",)),
                }
                interactions.append(Interaction(f"{o.name}/{b}/{t}", o.name, b, t, sig, {}))
    return Dataset.from_interactions(
        interactions,
        objects,
        info=DatasetInfo(name="synthetic-recordings", description=f"make_synthetic_recordings(seed={seed})"),
    )
