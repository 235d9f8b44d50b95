"""The simulator end to end: physics + audio into a stored dataset, as a person would use it."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

pytest.importorskip("mujoco")

from sensorimotor.data.integrity import validate_dataset
from sensorimotor.data.store import dataset_fingerprint, open_dataset
from sensorimotor.sim.catalogue import make_catalogue
from sensorimotor.sim.generate import generate_dataset
from sensorimotor.sim.scenes.arm.episode import simulate_interaction


def _audio(obj_name: str, behavior: str, seed: int = 3) -> np.ndarray:
    obj = next(o for o in make_catalogue("sinapov2011", 50, seed=0) if o.name == obj_name)
    it = simulate_interaction(obj, behavior, 1, seed=seed)
    return it.signals["audio"].samples[:, 0].astype(np.float64) / 32768.0


def _hf_energy(x: np.ndarray, rate: int = 44100, cutoff: float = 2000.0) -> float:
    power = np.abs(np.fft.rfft(x)) ** 2
    freqs = np.fft.rfftfreq(x.size, 1 / rate)
    return float(power[freqs > cutoff].sum())


def _first(prefix: str) -> str:
    return next(o.name for o in make_catalogue("sinapov2011", 50, seed=0) if o.name.startswith(prefix))


def test_dropped_metal_sounds_brighter_than_foam() -> None:
    metal = _audio(_first("cup_metal"), "drop")
    foam = _audio(_first("foam"), "drop")
    assert _hf_energy(metal) > 10 * _hf_energy(foam)


def test_shaken_contents_make_more_sound_than_an_empty_container() -> None:
    empty = _hf_energy(_audio(_first("container_empty"), "shake"))
    # Rattles are bright: compare the energy above 2 kHz, where the motors' hum is absent.
    assert _hf_energy(_audio(_first("container_beads"), "shake")) > empty
    assert _hf_energy(_audio(_first("container_screws"), "shake")) > 10 * empty


def test_generated_dataset_is_valid_and_independent_of_workers(tmp_path: Path) -> None:
    one = generate_dataset("demo", tmp_path / "one", n_objects=2, n_trials=2, workers=1, seed=5, progress=False)
    two = generate_dataset("demo", tmp_path / "two", n_objects=2, n_trials=2, workers=2, seed=5, progress=False)
    report = validate_dataset(one)
    assert report.ok, report.problems
    ds = open_dataset(one)
    assert len(ds) == 2 * 5 * 2 and set(ds.modalities) == {"torque", "audio"}
    assert ds.modality_specs["torque"].rate == 500.0 and ds.modality_specs["audio"].rate == 44100.0
    # Bit-identical whatever the worker count, audio included.
    # (the fingerprint covers every manifest row, each array's SHA-256 among them)
    assert dataset_fingerprint(one) == dataset_fingerprint(two)
