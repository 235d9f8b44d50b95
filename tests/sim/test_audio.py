"""Audio synthesis from contact events: shape, determinism, and that it sounds like physics.

Synthetic :class:`ContactEvent` lists only, no MuJoCo. The spectral tests look at the sound of
the events alone: with the same seed the room background is identical (it is drawn from the
generator first), so subtracting an event-free clip leaves just what the events added.
"""

from __future__ import annotations

import math
import wave
from collections.abc import Callable
from pathlib import Path

import numpy as np
import pytest

from sensorimotor.errors import InvalidOptionError
from sensorimotor.sim import acoustics as ac
from sensorimotor.sim.audio import _render_modes, synthesize_audio, write_wav
from sensorimotor.sim.events import MATERIALS, ContactEvent, Surface

RATE = 44100
TABLE = Surface("wood", 1.2, 25.0, "table")


def _obj(material: str, size: float = 0.1, mass: float = 0.2, role: str = "object") -> Surface:
    return Surface(material, size, mass, role)


def _impact(t: float, a: Surface, b: Surface = TABLE, speed: float = 1.4) -> ContactEvent:
    return ContactEvent(t, "impact", speed, 10.0, 0.0, a, b)


def _render(
    events: list[ContactEvent], duration: float = 1.0, *, seed: int = 0, speeds: np.ndarray | None = None
) -> np.ndarray:
    return synthesize_audio(
        events, duration=duration, motor_speeds=speeds, motor_rate=500.0, rate=RATE, rng=np.random.default_rng(seed)
    )


def _events_only(
    events: list[ContactEvent], duration: float = 1.0, *, seed: int = 0, speeds: np.ndarray | None = None
) -> np.ndarray:
    """What the events and motors add to the recording (the same seed's room background subtracted)."""
    full = _render(events, duration, seed=seed, speeds=speeds).astype(float)
    return full - _render([], duration, seed=seed).astype(float)


def _power(x: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    return np.fft.rfftfreq(len(x), 1.0 / RATE), np.abs(np.fft.rfft(x)) ** 2


def _hf_fraction(x: np.ndarray, cutoff: float = 2000.0) -> float:
    f, p = _power(x)
    return float(p[f > cutoff].sum() / p.sum())


def _centroid(x: np.ndarray, lo: float = 0.0, hi: float = RATE / 2) -> float:
    f, p = _power(x)
    band = (f >= lo) & (f <= hi)
    return float((f[band] * p[band]).sum() / p[band].sum())


def _dominant(x: np.ndarray, lo: float = 0.0) -> float:
    f, p = _power(x)
    p = np.where(f >= lo, p, 0.0)
    return float(f[np.argmax(p)])


def _pitch(x: np.ndarray, lo: float = 0.0) -> float:
    """Lowest strong spectral peak above ``lo``: within 10 dB of the strongest."""
    f, p = _power(x)
    p = np.where(f >= lo, p, 0.0)
    return float(f[np.argmax(p > 0.1 * p.max())])


# -- shape, dtype, determinism ---------------------------------------------------------------


@pytest.mark.parametrize(("duration", "rate"), [(0.5, 44100), (1.2345, 44100), (0.3, 16000), (0.25, 48000)])
def test_length_dtype_and_finite(duration: float, rate: int) -> None:
    events = [_impact(0.05, _obj("metal")), ContactEvent(0.1, "slide", 0.1, 3.0, 0.05, _obj("wood"), TABLE)]
    speeds = np.full((int(duration * 500), 7), 0.8)
    y = synthesize_audio(
        events, duration=duration, motor_speeds=speeds, motor_rate=500.0, rate=rate, rng=np.random.default_rng(0)
    )
    assert y.dtype == np.int16
    assert y.shape == (round(duration * rate),)
    assert np.abs(y).max() > 0


def test_zero_duration_is_empty() -> None:
    y = _render([_impact(0.0, _obj("metal"))], duration=0.0)
    assert y.dtype == np.int16 and y.shape == (0,)


def test_same_seed_same_samples_other_seed_other_noise() -> None:
    events = [_impact(0.1, _obj("glass")), ContactEvent(0.3, "slide", 0.2, 4.0, 0.2, _obj("glass"), TABLE)]
    a, b, c = _render(events, seed=7), _render(events, seed=7), _render(events, seed=8)
    np.testing.assert_array_equal(a, b)
    assert not np.array_equal(a, c)
    # Different background, not a different event: the difference is noise-sized.
    quiet_a, quiet_c = _render([], seed=7), _render([], seed=8)
    assert not np.array_equal(quiet_a, quiet_c)
    assert np.corrcoef(quiet_a, quiet_c)[0, 1] < 0.2


def test_empty_events_give_quiet_room_noise_and_hum() -> None:
    y = _render([], duration=1.0).astype(float)
    rms = math.sqrt(float(np.mean(y**2)))
    assert 1.0 < rms < 40.0  # ~37 dB SPL background: a few LSB, not silence, not loud
    f, p = _power(y)
    hum = p[np.abs(f - ac.MAINS_HZ) < 1.5].max()
    near = np.median(p[(f > 55) & (f < 95)])
    assert hum > 5 * near  # the (faint) mains hum stands out of the background


def test_events_past_the_end_are_ignored() -> None:
    late = [
        _impact(1.5, _obj("metal")),
        ContactEvent(1.2, "rattle", 0.5, 0.0, 0.0, _obj("metal", 0.02, 0.01, "content"), _obj("metal")),
    ]
    np.testing.assert_array_equal(_render(late, duration=1.0), _render([], duration=1.0))
    # A slide running past the end is cut, not an error; one right at the end too.
    running = [ContactEvent(0.9, "slide", 0.3, 5.0, 0.5, _obj("wood"), TABLE), _impact(1.0 - 1e-6, _obj("metal"))]
    y = _render(running, duration=1.0)
    assert y.shape == (RATE,) and np.abs(y.astype(float)).max() > 0


def test_negative_times_start_at_zero() -> None:
    y = _render([_impact(-0.2, _obj("metal"))], duration=0.2)
    assert y.shape == (round(0.2 * RATE),)
    assert np.abs(y[: RATE // 100].astype(float)).max() > 1000


# -- loudness carries information -----------------------------------------------------------


def test_no_per_clip_normalisation_faster_impact_is_louder() -> None:
    obj = _obj("wood", 0.08, 0.3)
    soft = _events_only([_impact(0.1, obj, speed=0.5)])
    hard = _events_only([_impact(0.1, obj, speed=2.0)])
    assert np.sum(hard**2) > 4.0 * np.sum(soft**2)
    assert np.abs(hard).max() > 2.0 * np.abs(soft).max()


def test_heavier_object_shakes_the_table_more() -> None:
    light = _events_only([_impact(0.1, _obj("wood", 0.08, 0.05))])
    heavy = _events_only([_impact(0.1, _obj("wood", 0.08, 0.8))])
    f, p_light = _power(light)
    _, p_heavy = _power(heavy)
    low = f < 700  # the table's modes
    assert p_heavy[low].sum() > 2.0 * p_light[low].sum()


def test_louder_than_full_scale_clips_instead_of_wrapping() -> None:
    y = _render([_impact(0.1 + 0.01 * i, _obj("metal", 0.12, 2.0), speed=6.0) for i in range(20)], duration=0.5)
    assert y.max() == 32767 or y.min() == -32768
    assert np.abs(y.astype(float)).mean() > 1000  # no wrap-around to small values


# -- it sounds like the materials, sizes and contents --------------------------------------


def test_metal_impact_is_brighter_than_foam(record_property: Callable[[str, object], None]) -> None:
    metal = _events_only([_impact(0.1, _obj("metal", 0.1, 0.1))])
    foam = _events_only([_impact(0.1, _obj("foam", 0.1, 0.1))])
    hf_metal, hf_foam = _hf_fraction(metal), _hf_fraction(foam)
    record_property("hf_fraction_metal", hf_metal)
    record_property("hf_fraction_foam", hf_foam)
    assert hf_metal > 0.5
    assert hf_foam < 0.1
    assert _centroid(metal) > 3 * _centroid(foam)
    # And in the raw recording, background included: far more energy above 2 kHz.
    f, p_metal = _power(_render([_impact(0.1, _obj("metal", 0.1, 0.1))]).astype(float))
    _, p_foam = _power(_render([_impact(0.1, _obj("foam", 0.1, 0.1))]).astype(float))
    assert p_metal[f > 2000].sum() > 100 * p_foam[f > 2000].sum()


@pytest.mark.parametrize(
    ("material", "f_small", "f_big"),
    [("metal", 2400.0, 1000.0), ("glass", 2400.0, 1000.0), ("ceramic", 2400.0, 1000.0), ("wood", 2400.0, 1000.0),
     ("plastic", 1600.0, 1000.0)],
)
def test_bigger_object_rings_lower(material: str, f_small: float, f_big: float) -> None:
    # Sizes whose fundamentals (f1 = c / size) lie above the table's modes (< 800 Hz); a small
    # plastic body radiates too little to stand out above 2 kHz.
    c = ac.ACOUSTICS[material].modal_constant
    small = _events_only([_impact(0.1, _obj(material, c / f_small, 0.05))])
    big = _events_only([_impact(0.1, _obj(material, c / f_big, 0.05))])
    assert _pitch(small, lo=850.0) == pytest.approx(f_small, rel=0.05)
    assert _pitch(big, lo=850.0) == pytest.approx(f_big, rel=0.05)
    assert _dominant(big, lo=850.0) < _dominant(small, lo=850.0)


def test_materials_sound_different() -> None:
    centroids = {m: _centroid(_events_only([_impact(0.1, _obj(m, 0.1, 0.2))])) for m in ("metal", "wood", "plastic")}
    energies = {m: float(np.sum(_events_only([_impact(0.1, _obj(m, 0.1, 0.2))]) ** 2)) for m in MATERIALS}
    assert centroids["metal"] > centroids["wood"] > centroids["plastic"]
    # Hard shells ring loudest; soft, porous bodies barely make a sound.
    assert min(energies[m] for m in ("metal", "glass", "ceramic")) > 10 * max(energies[m] for m in ("foam", "fabric"))


def test_metal_rings_longer_than_wood() -> None:
    def decay_time(x: np.ndarray) -> float:
        env = np.convolve(x**2, np.ones(441) / 441, mode="same")
        peak = int(np.argmax(env))
        below = np.flatnonzero(env[peak:] < env[peak] * 1e-3)
        return below[0] / RATE if len(below) else len(x) / RATE

    metal = decay_time(_events_only([_impact(0.05, _obj("metal", 0.1, 0.2))], duration=2.0))
    wood = decay_time(_events_only([_impact(0.05, _obj("wood", 0.1, 0.2))], duration=2.0))
    assert metal > 3 * wood


def _rattles(piece: Surface, container: Surface, times: np.ndarray, speed: float) -> list[ContactEvent]:
    """Pieces hitting the container's walls and, every other time, each other."""
    return [
        ContactEvent(float(t), "rattle", speed, 0.0, 0.0, piece, container if i % 2 else piece)
        for i, t in enumerate(times)
    ]


def test_rattles_add_energy_with_number_and_speed() -> None:
    container = _obj("plastic", 0.1, 0.05, "container")
    piece = _obj("metal", 0.02, 0.01, "content")
    times = np.sort(np.random.default_rng(1).uniform(0.0, 1.0, 300))

    def rattles(count: int, speed: float) -> list[ContactEvent]:
        return _rattles(piece, container, times[:count], speed)

    cases = [(0, 0.3), (30, 0.3), (300, 0.3), (300, 1.0)]
    energy = {(c, s): float(np.sum(_events_only(rattles(c, s)) ** 2)) for c, s in cases}
    assert energy[(0, 0.3)] == 0.0
    assert energy[(30, 0.3)] > 0
    assert energy[(300, 0.3)] > 5 * energy[(30, 0.3)]
    assert energy[(300, 1.0)] > 5 * energy[(300, 0.3)]
    # The pieces' own small modes make rattling bright.
    assert _hf_fraction(_events_only(rattles(300, 0.3))) > 0.5


def test_screws_and_beads_rattle_differently() -> None:
    container = _obj("plastic", 0.1, 0.05, "container")
    times = np.sort(np.random.default_rng(2).uniform(0.0, 1.0, 200))
    screws = _events_only(_rattles(_obj("metal", 0.02, 0.01, "content"), container, times, 0.5))
    beads = _events_only(_rattles(_obj("plastic", 0.008, 0.01, "content"), container, times, 0.5))
    assert abs(_centroid(screws) - _centroid(beads)) > 1000


def test_friction_follows_speed_times_force_and_materials() -> None:
    def slide(material: str, speed: float, force: float) -> np.ndarray:
        obj = _obj(material, 0.1, 0.3)
        events = [ContactEvent(0.1 + 0.002 * i, "slide", speed, force, 0.002, obj, TABLE) for i in range(350)]
        return _events_only(events)

    base = float(np.sum(slide("wood", 0.1, 3.0) ** 2))
    assert float(np.sum(slide("wood", 0.2, 3.0) ** 2)) > 1.5 * base
    assert float(np.sum(slide("wood", 0.1, 12.0) ** 2)) > 3.0 * base
    # Sliding metal hisses higher than sliding rubber; foam barely makes a sound.
    assert _centroid(slide("metal", 0.1, 3.0)) > 1.5 * _centroid(slide("rubber", 0.1, 3.0))
    assert float(np.sum(slide("foam", 0.1, 3.0) ** 2)) < 0.3 * base


def test_motor_hum_grows_louder_and_higher_with_speed() -> None:
    def hum(speed: float) -> np.ndarray:
        return _events_only([], speeds=np.full((500, 7), speed))

    slow, fast = hum(0.3), hum(1.2)
    assert np.sum(fast**2) > 4 * np.sum(slow**2)
    assert _dominant(fast, lo=20.0) > 2 * _dominant(slow, lo=20.0)
    assert 100.0 < _dominant(fast, lo=20.0) < 1000.0
    still = hum(0.0)
    assert np.sum(still**2) == 0.0


def test_motor_hum_follows_changing_speed() -> None:
    speeds = np.zeros((500, 7))
    speeds[250:, 3] = 1.5  # joint 4 starts moving halfway through
    y = _events_only([], speeds=speeds)
    first, second = y[: RATE // 2], y[RATE // 2 + 500 :]
    assert np.sum(first**2) < 0.01 * np.sum(second**2)
    expected = ac.MOTORS[3].hz_per_rad_s * 1.5
    assert abs(_dominant(second, lo=20.0) - expected) < 10.0


def test_motor_speeds_shorter_than_the_clip_hold_the_last_value() -> None:
    y = _events_only([], duration=1.0, speeds=np.full((100, 7), 1.0))  # 0.2 s of speeds
    tail = y[RATE // 2 :]
    assert np.sum(tail**2) > 0


# -- the modal engine is exact -------------------------------------------------------------


def test_render_modes_matches_a_direct_sum_of_damped_sines() -> None:
    rng = np.random.default_rng(3)
    n = 9000
    freqs = np.array([90.0, 1500.0, 9000.0, 15000.0, 400.0])
    decays = np.array([1.0, 12.0, 300.0, 2000.0, 60.0])
    starts = rng.integers(0, n, 25)
    starts[:2] = (0, n - 1)
    starts[5] = starts[6]  # two excitations in the same sample
    amps = rng.standard_normal((25, 5))
    got = _render_modes(n, freqs, decays, 1000 * 44, starts, amps)
    t = np.arange(n)
    want = np.zeros(n)
    for s, a in zip(starts, amps, strict=True):
        dt = np.clip(t - s, 0, None) / 44000.0
        on = t >= s
        want += on * (a[None, :] * np.exp(-decays * dt[:, None]) * np.sin(2 * np.pi * freqs * dt[:, None])).sum(axis=1)
    assert np.abs(got - want).max() < 1e-5 * np.abs(want).max()


# -- acoustics -----------------------------------------------------------------------------


def test_every_material_has_acoustics() -> None:
    assert set(ac.ACOUSTICS) == set(MATERIALS)
    for material in MATERIALS:
        freqs, decays, weights = ac.modal_modes(material, 0.1)
        assert len(freqs) == len(decays) == len(weights) > 0
        assert np.all(np.diff(freqs) > 0) and np.all(decays > 0)
    with pytest.raises(InvalidOptionError, match="material"):
        ac.material_acoustics("unobtainium")


def test_modal_physics_scales() -> None:
    f_small, _, _ = ac.modal_modes("metal", 0.05)
    f_big, _, _ = ac.modal_modes("metal", 0.2)
    assert f_big[0] == pytest.approx(f_small[0] / 4)
    _, d_metal, _ = ac.modal_modes("metal", 0.1)
    _, d_foam, _ = ac.modal_modes("foam", 0.1)
    assert d_foam[0] > 10 * d_metal[0]  # foam is damped, metal rings
    f_table, _, _ = ac.modal_modes("wood", 1.2, "table")
    assert f_table[0] < 100.0
    # Soft contacts last longer and so excite less at high frequencies.
    one = np.ones(1)
    hard = ac.hertz_contact_time(0.05 * one, 0.005 * one, 9e9 * one, one)
    soft = ac.hertz_contact_time(0.05 * one, 0.005 * one, 0.3e6 * one, one)
    assert 5e-5 < hard[0] < 5e-4 and soft[0] > 20 * hard[0]
    spectrum = ac.pulse_spectrum(np.array([0.0, 100.0, 1000.0, 10000.0]), soft)
    assert spectrum[0] == pytest.approx(1.0) and spectrum[-1] < 0.01 < spectrum[1]
    assert ac.pulse_spectrum(np.array([1.0]), np.array([1.0]))[0] == pytest.approx(0.5)


# -- bad input ------------------------------------------------------------------------------


def test_bad_events_and_arguments_raise() -> None:
    ok = _obj("wood")
    with pytest.raises(InvalidOptionError, match="material"):
        _render([_impact(0.1, _obj("unobtainium"))])
    with pytest.raises(InvalidOptionError, match="kind"):
        _render([ContactEvent(0.1, "bump", 1.0, 1.0, 0.0, ok, TABLE)])  # type: ignore[arg-type]
    with pytest.raises(ValueError, match="non-finite speed"):
        _render([_impact(0.1, ok, speed=float("nan"))])
    with pytest.raises(ValueError, match="duration"):
        _render([], duration=-1.0)
    with pytest.raises(ValueError, match="motor_speeds"):
        _render([], speeds=np.ones(500))
    with pytest.raises(ValueError, match="NaN"):
        _render([], speeds=np.full((500, 7), np.nan))
    with pytest.raises(ValueError, match="rate"):
        synthesize_audio([], duration=1.0, motor_speeds=None, motor_rate=500.0, rate=0, rng=np.random.default_rng(0))


# -- WAV -----------------------------------------------------------------------------------


def test_write_wav_round_trips(tmp_path: Path) -> None:
    y = _render([_impact(0.05, _obj("ceramic"))], duration=0.3)
    path = tmp_path / "clip.wav"
    write_wav(path, y, RATE)
    with wave.open(str(path), "rb") as w:
        assert (w.getnchannels(), w.getsampwidth(), w.getframerate(), w.getnframes()) == (1, 2, RATE, len(y))
        back = np.frombuffer(w.readframes(w.getnframes()), dtype="<i2")
    np.testing.assert_array_equal(back, y)
    assert [p.name for p in tmp_path.iterdir()] == ["clip.wav"]  # no temporary left behind
    write_wav(path, y[:, None][:100], RATE)  # (n, 1) is fine too, and overwrites
    with wave.open(str(path), "rb") as w:
        assert w.getnframes() == 100


def test_write_wav_rejects_non_pcm_and_leaves_nothing(tmp_path: Path) -> None:
    with pytest.raises(ValueError, match="int16"):
        write_wav(tmp_path / "x.wav", np.zeros(10), RATE)
    with pytest.raises(ValueError, match="rate"):
        write_wav(tmp_path / "x.wav", np.zeros(10, np.int16), -5)
    with pytest.raises(OSError):
        write_wav(tmp_path / "missing" / "x.wav", np.zeros(10, np.int16), RATE)
    assert list(tmp_path.iterdir()) == []
