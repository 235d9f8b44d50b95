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
