"""The sound of an interaction, synthesised from its contact events and joint speeds.

What the microphone hears is the sum of five physically motivated parts, all computed in
pascals at the microphone and mapped to int16 with one fixed gain
(:data:`~sensorimotor.sim.acoustics.FULL_SCALE_PA`), so that loudness carries information:

impacts and rattles
    Each impact excites the modes of *both* bodies (:func:`~sensorimotor.sim.acoustics.modal_modes`).
    The impulse ``J = (1 + e) m* v`` sets each body's modal velocity ``J / m_modal``; the
    Hertzian contact time low-passes the excitation (a raised-cosine force pulse), and a body of
    radiating area S vibrating at frequency f with velocity u gives ``p ~ rho0 2 pi f S u / 4 pi r``
    (times ``min(1, ka)`` for small radiators). The strike point varies from hit to hit, which
    the ``rng`` models as a random spread of the modal weights. Rattles are the same physics for
    content pieces hitting their container: the container's modes plus the piece's own, bright
    ones.
thuds
    The rigid-body deceleration of the struck object radiates a low-frequency pulse (the
    "acceleration noise" of impacts): the near-field pressure of a decelerating body,
    ``p ~ rho0 R^3 a(t) / (2 r^2)``.
friction
    A sliding contact radiates a fraction of the friction power ``mu N v`` as band-limited noise
    centred on the pair's roughness frequency (rising with slip speed) and partly filtered through
    both bodies' modes.
motors
    Each joint's drive whines at a frequency and level proportional to its speed, with two
    harmonics.
room
    Pink background noise and a faint mains hum.

Speed matters because the simulation must run at >= 20x real time including this: the modal
part is exact event-driven synthesis (the state of every mode is carried between 64-sample
blocks with a vectorised scan, then expanded with one matrix product), the noise is generated
as short-time spectra with a time-varying shape (sine-window overlap-add, 50 % overlap), and
the tonal part is computed at ~10 kHz, a whole number of samples per control step, and
interpolated up. A 5 s clip with 50 impacts, 2000 slide events and 7 moving joints takes
~25-40 ms on one (slow, shared) core.

Every random draw comes from the ``rng`` argument, in a fixed order: the room and friction
noise first, then the mains phase, then the strike-point spread of the impacts.
"""

from __future__ import annotations

import contextlib
import functools
import math
import os
from collections.abc import Iterator, Sequence
from fractions import Fraction
from operator import attrgetter
from pathlib import Path
from typing import Any

import numpy as np
import scipy.fft

from sensorimotor.data.wav import write_wav as write_pcm16
from sensorimotor.errors import InvalidOptionError
from sensorimotor.sim import acoustics as ac
from sensorimotor.sim.events import ContactEvent, Surface

__all__ = ["synthesize_audio", "write_wav"]

#: Block length of the modal engine, in samples.
_BLOCK = 64
#: Largest per-block decay (nepers) the state scan uses: faster modes have died out within a
#: block anyway, and the cap keeps the scan's rescaling factors finite.
_MAX_BLOCK_DECAY = 8.0
#: Largest growth exponent the chunked scan allows (e^500 is safely below float64's range).
_MAX_SCAN_EXPONENT = 500.0
#: Approximate sample rate of the tonal (motors + mains) track before interpolation.
_TONAL_RATE = 10000.0
#: Pressures (Pa) below this are flushed to zero: a millionth of one LSB, and it keeps float32
#: values from going subnormal, which makes arithmetic (and BLAS) a hundred times slower.
_TINY = 1e-12
#: Event kinds, with the code used internally.
_KINDS = {"impact": 0, "slide": 1, "rattle": 2}

_NUMERIC = ("t", "speed", "force", "duration")
_blas_controller: Any = None


def synthesize_audio(
    events: Sequence[ContactEvent],
    *,
    duration: float,
    motor_speeds: np.ndarray | None,
    motor_rate: float,
    rate: int = 44100,
    rng: np.random.Generator,
) -> np.ndarray:
    """Synthesise what the microphone records during an interaction.

    Parameters
    ----------
    events : sequence of ContactEvent
        The interaction's impacts, slides and rattles (any order). Events starting at or after
        ``duration`` are ignored; slides running past it are cut.
    duration : float
        Length of the recording in s.
    motor_speeds : ndarray of shape (T, n_joints) or None
        Joint speeds in rad/s sampled at ``motor_rate`` (joint1..joint7); ``None`` for silent
        motors. Speeds past the end of the array hold the last row.
    motor_rate : float
        Sample rate of ``motor_speeds`` in Hz.
    rate : int
        Audio sample rate in Hz.
    rng : numpy.random.Generator
        Source of the background noise, friction noise and strike-point variation; the same
        generator state gives the same samples.

    Returns
    -------
    ndarray of shape (round(duration * rate),) of int16
        The recording; full scale (32767) is :data:`~sensorimotor.sim.acoustics.FULL_SCALE_PA`.

    Raises
    ------
    ValueError
        If ``duration``, ``rate`` or ``motor_rate`` is not positive and finite, an event has a
        non-finite time, speed, force or duration, or ``motor_speeds`` is not a finite 2-D
        array.
    InvalidOptionError
        If an event's kind or a surface's material is unknown.
    """
    if not (math.isfinite(duration) and duration >= 0):
        raise ValueError(f"duration must be finite and >= 0, got {duration!r}")
    if int(rate) != rate or rate <= 0:
        raise ValueError(f"rate must be a positive integer, got {rate!r}")
    rate = int(rate)
    n = round(duration * rate)
    speeds = _check_motor_speeds(motor_speeds, motor_rate)
    parsed = _Events(events)
    if n == 0:
        return np.zeros(0, dtype=np.int16)
    table = _SurfaceTable(parsed.surfaces, rate)
    with _single_threaded_blas():
        # The room's share of the generator is drawn first, so the same seed gives the same
        # background whatever the events are.
        pressure = _render_noise(parsed, table, n, rate, rng)
        pressure += _render_tonal(speeds, float(motor_rate), n, rate, rng)
        pressure += _render_impacts(parsed, table, n, rate, rng)
    pcm = np.rint(pressure * np.float32(32767.0 / ac.FULL_SCALE_PA))
    np.clip(pcm, -32768, 32767, out=pcm)
    return pcm.astype(np.int16)


def write_wav(path: str | os.PathLike[str], samples: np.ndarray, rate: int) -> None:
    """Write mono 16-bit PCM samples to a WAV file, atomically.

    The file is written beside ``path`` under a temporary name and renamed into place, so a
    reader never sees a half-written file.

    Parameters
    ----------
    path : path-like
        Destination file (its folder must exist).
    samples : ndarray of shape (n,) or (n, 1) of int16
        The samples, e.g. from :func:`synthesize_audio`.
    rate : int
        Sample rate in Hz.

    Raises
    ------
    ValueError
        If ``samples`` is not a 1-D (or one-column) int16 array or ``rate`` is not a positive
        integer.
    """
    arr = np.asarray(samples)
    if arr.ndim == 2 and arr.shape[1] == 1:
        arr = arr[:, 0]
    if arr.ndim != 1 or arr.dtype != np.int16:
        raise ValueError(f"samples must be a 1-D int16 array, got {arr.dtype} of shape {arr.shape}")
    if int(rate) != rate or rate <= 0:
        raise ValueError(f"rate must be a positive integer, got {rate!r}")
    parent = Path(path).parent
    if not parent.is_dir():
        raise FileNotFoundError(f"{parent}: no such directory (write_wav does not create folders)")
    write_pcm16(path, arr, int(rate))


# --------------------------------------------------------------------------------------------
# Input handling


class _Events:
    """The events as arrays, with their surfaces deduplicated.

    Attributes
    ----------
    t, speed, force, duration : ndarray of shape (n_events,)
    kind : ndarray of shape (n_events,) of int
        Codes of :data:`_KINDS`.
    a, b : ndarray of shape (n_events,) of int
        Index of each side's surface in ``surfaces``.
    surfaces : list of Surface
        The distinct surfaces.
    """

    def __init__(self, events: Sequence[ContactEvent]) -> None:
        n = len(events)
        # One C-level pass per field: several times faster than building per-event tuples.
        fields = {name: np.fromiter(map(attrgetter(name), events), float, n) for name in _NUMERIC}
        for name, values in fields.items():
            bad = ~np.isfinite(values)
            if bad.any():
                i = int(np.argmax(bad))
                raise ValueError(f"event {i} ({events[i]!r}) has a non-finite {name}")
        self.t = fields["t"]
        self.speed = np.abs(fields["speed"])
        self.force = np.abs(fields["force"])
        self.duration = fields["duration"]
        try:
            self.kind = np.fromiter(map(_KINDS.__getitem__, map(attrgetter("kind"), events)), np.intp, n)
        except KeyError as exc:
            raise InvalidOptionError("ContactEvent.kind", exc.args[0], tuple(_KINDS)) from None
        # The physics reuses one Surface object per body: find the distinct objects by
        # identity, then merge equal ones by value.
        side_a = list(map(attrgetter("a"), events))
        side_b = list(map(attrgetter("b"), events))
        ids = np.fromiter(map(id, side_a + side_b), np.int64, 2 * n)
        unique_ids, first, inverse = np.unique(ids, return_index=True, return_inverse=True)
        both = side_a + side_b
        by_value: dict[Surface, int] = {}
        self.surfaces: list[Surface] = []
        lut = np.zeros(len(unique_ids), dtype=np.intp)
        # In order of first appearance, not of memory address (np.unique sorts the ids), so
        # the surfaces, and every sum over them, come in the same order in every run.
        for u in np.argsort(first, kind="stable"):
            s = both[first[u]]
            if s not in by_value:
                ac.material_acoustics(s.material)  # unknown material: a clear error now
                by_value[s] = len(self.surfaces)
                self.surfaces.append(s)
            lut[u] = by_value[s]
        index = lut[inverse.ravel()]
        self.a, self.b = index[:n], index[n:]

    def select(self, mask: np.ndarray) -> dict[str, np.ndarray]:
        return {k: getattr(self, k)[mask] for k in ("t", "speed", "force", "duration", "a", "b")}


def _check_motor_speeds(motor_speeds: np.ndarray | None, motor_rate: float) -> np.ndarray | None:
    if motor_speeds is None:
        return None
    speeds = np.asarray(motor_speeds, dtype=float)
    if speeds.ndim != 2:
        raise ValueError(f"motor_speeds must have shape (T, n_joints), got {speeds.shape}")
    if not np.isfinite(speeds).all():
        raise ValueError("motor_speeds contains NaN or infinite values")
    if not (math.isfinite(motor_rate) and motor_rate > 0):
        raise ValueError(f"motor_rate must be positive and finite, got {motor_rate!r}")
    return speeds if speeds.size else None


@contextlib.contextmanager
def _single_threaded_blas() -> Iterator[None]:
    """Keep BLAS on one thread: the products here are small, and threads only contend."""
    global _blas_controller
    if _blas_controller is None:
        try:
            from threadpoolctl import ThreadpoolController

            _blas_controller = ThreadpoolController()
        except ImportError:  # pragma: no cover - threadpoolctl is a dependency
            _blas_controller = False
    if _blas_controller is False:
        yield
        return
    with _blas_controller.limit(limits=1, user_api="blas"):
        yield


class _SurfaceTable:
    """Per-surface acoustic properties as arrays, and the modes of every distinct resonator."""

    def __init__(self, surfaces: Sequence[Surface], rate: int) -> None:
        acs = [ac.material_acoustics(s.material, s.role) for s in surfaces]
        self.is_table = np.array([s.role == "table" for s in surfaces], dtype=bool)
        self.size = np.clip([float(s.size) for s in surfaces], 1e-3, 10.0)
        self.mass = np.clip([float(s.mass) for s in surfaces], 1e-4, None)
        self.modulus = np.array([a.contact_modulus for a in acs])
        self.restitution = np.array([a.restitution for a in acs])
        self.radiation = np.array([a.radiation for a in acs])
        self.friction = np.array([a.friction for a in acs])
        self.roughness = np.array([a.roughness_hz for a in acs])
        self.friction_noise = np.array([a.friction_noise for a in acs])
        self.coloring = np.array([a.modal_coloring for a in acs])
        # A table's modal mass and radiating area are its panel's, not the whole table's.
        self.modal_mass = np.where(self.is_table, ac.TABLE_MODAL_MASS, ac.MODAL_MASS_FRACTION * self.mass)
        self.area = np.where(self.is_table, ac.TABLE_RADIATING_AREA, self.size**2)
        self.radius = np.sqrt(self.area / math.pi)
        # The table is flat: only the other body's curvature counts.
        self.contact_radius = np.where(self.is_table, np.inf, np.minimum(0.5 * self.size, ac.CONTACT_RADIUS))
        # Modes: bodies of the same material and (to 1 %) the same size share a resonator,
        # so an object's drop and the rattles inside it ring the same modes.
        freqs, decays, weights = [], [], []
        resonators: dict[tuple[str, bool, int], tuple[int, int]] = {}
        self.mode_slices: list[slice] = []
        n_modes = 0
        for i, s in enumerate(surfaces):
            key = (s.material, bool(self.is_table[i]), round(math.log(self.size[i]) / math.log(1.01)))
            if key not in resonators:
                f, d, w = ac.modal_modes(s.material, self.size[i], s.role, max_hz=0.45 * rate)
                freqs.append(f)
                decays.append(d)
                weights.append(w)
                resonators[key] = (n_modes, n_modes + len(f))
                n_modes += len(f)
            self.mode_slices.append(slice(*resonators[key]))
        self.freqs = np.concatenate(freqs) if freqs else np.zeros(0)
        self.decays = np.concatenate(decays) if decays else np.zeros(0)
        self.weights = np.concatenate(weights) if weights else np.zeros(0)


# --------------------------------------------------------------------------------------------
# Impacts, rattles and thuds


def _render_impacts(
    ev: _Events, table: _SurfaceTable, n: int, rate: int, rng: np.random.Generator
) -> np.ndarray:
    """Modal ringing of impacts and rattles plus the impacts' thuds, Pa, shape (n,)."""
    out = np.zeros(n, dtype=np.float32)
    selected = (ev.kind != _KINDS["slide"]) & (ev.t < n / rate)
    hits = ev.select(selected)
    if not len(hits["t"]):
        return out
    is_impact = ev.kind[selected] == _KINDS["impact"]
    a, b = hits["a"], hits["b"]
    v = np.minimum(hits["speed"], ac.MAX_IMPACT_SPEED)
    m_eff = 1.0 / (1.0 / table.mass[a] + 1.0 / table.mass[b])
    r_eff = 1.0 / (1.0 / table.contact_radius[a] + 1.0 / table.contact_radius[b])
    e_eff = 1.0 / (1.0 / table.modulus[a] + 1.0 / table.modulus[b])
    tau = ac.hertz_contact_time(np.minimum(m_eff, ac.CONTACT_MASS), r_eff, e_eff, v)
    impulse = (1.0 + np.sqrt(table.restitution[a] * table.restitution[b])) * m_eff * v
    t0 = np.maximum(hits["t"], 0.0)
    # The force pulse peaks half a contact time after first touch; the modes ring from there.
    starts = np.round((t0 + 0.5 * tau) * rate).astype(np.intp)
    keep = starts < n

    n_hits, n_modes = len(v), len(table.freqs)
    amps = np.zeros((n_hits, n_modes))
    source_gain = ac.REFERENCE_DISTANCE / ac.MIC_DISTANCE
    for side in (a, b):
        # Pressure at the mic per unit (2 pi f * modal weight) for each hit, on this side.
        u = ac.VIBRATION_FRACTION * impulse / table.modal_mass[side]
        base = ac.AIR_DENSITY * table.area[side] * u * table.radiation[side]
        base *= source_gain / (4.0 * math.pi * ac.REFERENCE_DISTANCE)
        for s in np.unique(side):
            rows = np.flatnonzero(side == s)
            sl = table.mode_slices[s]
            f = table.freqs[sl]
            ka = 2.0 * math.pi * f * table.radius[s] / ac.SPEED_OF_SOUND
            per_mode = 2.0 * math.pi * f * np.minimum(ka, 1.0) * table.weights[sl]
            spread = np.exp(0.3 * rng.standard_normal((len(rows), len(f))))
            excitation = ac.pulse_spectrum(f[None, :], tau[rows, None])
            amps[rows, sl] += base[rows, None] * per_mode[None, :] * excitation * spread
    amps[amps < _TINY] = 0.0
    out += _render_modes(n, table.freqs, table.decays, rate, starts[keep], amps[keep])

    # Thuds of impacts (rattle pieces are far too small to matter), from each moving body.
    for side in (a, b):
        moving = is_impact & ~table.is_table[side]
        if not moving.any():
            continue
        s = side[moving]
        dv = impulse[moving] / table.mass[s]
        tau_eff = np.maximum(tau[moving], ac.MIN_THUD_PULSE)
        # A light hollow body deforms instead of stopping as a whole: only about the volume
        # its mass would fill at water density decelerates like a rigid sphere.
        radius = np.minimum(0.5 * table.size[s], np.cbrt(0.75 * table.mass[s] / (math.pi * 1000.0)))
        # Near field of a decelerating sphere, averaged over directions (cos theta -> 1/2).
        peak = 0.5 * ac.AIR_DENSITY * radius**3 * (2.0 * dv / tau_eff) / (2.0 * ac.MIC_DISTANCE**2)
        _add_pulses(out, np.round(t0[moving] * rate).astype(np.intp), tau_eff * rate, peak)
    return out


def _add_pulses(out: np.ndarray, starts: np.ndarray, lengths: np.ndarray, peaks: np.ndarray) -> None:
    """Add raised-cosine pulses ``peak (1 - cos(2 pi t / L)) / 2`` to ``out`` in place."""
    n = len(out)
    lengths = np.maximum(np.round(lengths).astype(np.intp), 2)
    keep = (starts < n) & (peaks > 1e-7)
    starts, lengths, peaks = starts[keep], lengths[keep], peaks[keep]
    if not len(starts):
        return
    total = int(lengths.sum())
    k = np.arange(total) - np.repeat(np.cumsum(lengths) - lengths, lengths)
    length = np.repeat(lengths, lengths)
    values = np.repeat(peaks, lengths) * 0.5 * (1.0 - np.cos(2.0 * math.pi * (k + 0.5) / length))
    idx = np.repeat(starts, lengths) + k
    inside = idx < n
    np.add.at(out, idx[inside], values[inside].astype(np.float32))


def _render_modes(
    n: int, freqs: np.ndarray, decays: np.ndarray, rate: int, starts: np.ndarray, amps: np.ndarray
) -> np.ndarray:
    """Sum of damped sines ``amps[i, m] exp(-decay_m t) sin(2 pi f_m t)`` from ``starts[i]``.

    Exact event-driven synthesis: each excitation's first (partial) block is written directly;
    after that its mode's complex state is carried from block to block by a scan, and every
    block is expanded from the states of all modes with one matrix product.

    Parameters
    ----------
    n : int
        Output length in samples.
    freqs, decays : ndarray of shape (n_modes,)
        Mode frequencies (Hz) and amplitude decay rates (1/s).
    rate : int
        Sample rate in Hz.
    starts : ndarray of shape (n_exc,) of int
        Start sample of each excitation, 0 <= start < n.
    amps : ndarray of shape (n_exc, n_modes)
        Initial amplitude of every mode for each excitation.

    Returns
    -------
    ndarray of shape (n,) of float32
    """
    n_modes = len(freqs)
    if not len(starts) or not n_modes:
        return np.zeros(n, dtype=np.float32)
    B = _BLOCK
    n_blocks = -(-n // B)
    log_pole = (-decays + 2j * math.pi * freqs) / rate
    powers = np.exp(np.outer(log_pole, np.arange(-B + 1, B + 1)))  # (n_modes, 2B): p^k, k > -B
    order = np.argsort(starts, kind="stable")
    starts, amps = starts[order], amps[order]
    block = starts // B
    offset = starts - block * B
    first = np.flatnonzero(np.concatenate([[True], block[1:] != block[:-1]]))
    blocks_with = block[first]
    # Each excitation as the complex amplitude b with value Re(b p^c) at column c of its
    # block: b = -i a p^-offset (the imaginary part of the phasor is the sine).
    b = (-1j * amps) * powers[:, B - 1 - offset].T
    basis = np.concatenate([powers[:, B - 1 : 2 * B - 1].real, -powers[:, B - 1 : 2 * B - 1].imag])
    basis = basis.astype(np.float32)  # (2 n_modes, B): Re(z p^c) = [Re z, Im z] @ basis

    # 1. Each excitation inside its own block, from its start to the block's end, summed per
    #    block (rows are sorted by block, so a segmented sum does it).
    head = _matmul(np.concatenate([b.real, b.imag], axis=1).astype(np.float32), basis)
    head = np.where(np.arange(B)[None, :] >= offset[:, None], head, np.float32(0.0))
    head = np.add.reduceat(head, first, axis=0)

    # 2. The state each block hands to the next, b p^B summed per block, carried on by a scan.
    inject = np.zeros((n_blocks, n_modes), dtype=complex)
    handed = np.add.reduceat(b, first, axis=0) * powers[:, 2 * B - 1]
    last = blocks_with + 1 < n_blocks
    inject[blocks_with[last] + 1] = handed[last]
    step = B * np.maximum(log_pole.real, -_MAX_BLOCK_DECAY / B) + 1j * B * log_pole.imag
    state = _scan(inject, step)
    state[np.abs(state) < _TINY] = 0.0  # dead modes: keep the float32 product normal

    # 3. Every block from the states: Re(state @ p^c), plus the heads.
    body = _matmul(np.concatenate([state.real, state.imag], axis=1).astype(np.float32), basis)
    body[blocks_with] += head
    return body.ravel()[:n]


_ALIGN = 64  # bytes: the widest SIMD load (AVX-512)


def _aligned(a: np.ndarray) -> np.ndarray:
    """A C-contiguous copy of ``a`` whose data starts on a 64-byte boundary."""
    buf = np.empty(a.nbytes + _ALIGN, dtype=np.uint8)
    start = -buf.ctypes.data % _ALIGN
    out = buf[start : start + a.nbytes].view(a.dtype).reshape(a.shape)
    out[...] = a
    return out


def _matmul(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """``a @ b`` with both operands 64-byte aligned.

    BLAS kernels take different code paths (and so sum in a different order) depending on
    where the operands start in memory; aligning them makes the float32 result, and the
    int16 audio rounded from it, the same in every run and every process.
    """
    return _aligned(a) @ _aligned(b)


def _scan(inject: np.ndarray, log_step: np.ndarray) -> np.ndarray:
    """``s[b] = exp(log_step) * s[b - 1] + inject[b]`` for every column, vectorised.

    Blocks are grouped into chunks short enough that ``exp(-log_step * chunk)`` stays finite;
    inside a chunk the recursion is a rescaled cumulative sum, and only the chunks' carries
    are propagated in a (short) Python loop.

    Parameters
    ----------
    inject : ndarray of shape (n_blocks, n_modes) of complex
    log_step : ndarray of shape (n_modes,) of complex
        Logarithm of each column's per-block factor (real part <= 0).

    Returns
    -------
    ndarray of shape (n_blocks, n_modes) of complex
    """
    n_blocks, n_modes = inject.shape
    worst = float(np.max(-log_step.real)) if n_modes else 0.0
    chunk = n_blocks if worst <= 0 else max(1, min(n_blocks, int(_MAX_SCAN_EXPONENT / worst)))
    n_chunks = -(-n_blocks // chunk)
    padded = np.zeros((n_chunks * chunk, n_modes), dtype=complex)
    padded[:n_blocks] = inject
    padded = padded.reshape(n_chunks, chunk, n_modes)
    j = np.arange(chunk)[:, None]
    grow = np.exp(-j * log_step)  # p^-j
    decay = np.exp(j * log_step)  # p^j
    local = np.cumsum(padded * grow, axis=1) * decay  # each chunk as if it started from rest
    if n_chunks > 1:
        step_chunk = np.exp(chunk * log_step)
        carry = np.zeros((n_chunks, n_modes), dtype=complex)  # state just before each chunk
        for c in range(1, n_chunks):
            carry[c] = step_chunk * carry[c - 1] + local[c - 1, -1]
            carry[c][np.abs(carry[c]) < _TINY] = 0.0  # a decayed mode must never go subnormal
        local += (decay * np.exp(log_step))[None] * carry[:, None, :]
    return local.reshape(n_chunks * chunk, n_modes)[:n_blocks]


# --------------------------------------------------------------------------------------------
# Noise: room background and friction


def _frame_size(rate: int) -> int:
    """Power-of-two frame length of ~12 ms (512 at 44.1 kHz)."""
    return 2 ** max(4, round(math.log2(0.0116 * rate)))


def _render_noise(
    ev: _Events, table: _SurfaceTable, n: int, rate: int, rng: np.random.Generator
) -> np.ndarray:
    """Room noise plus friction noise, Pa, shape (n,).

    Noise is built frame by frame as random spectra with the wanted power spectrum, inverse
    transformed and overlap-added with a sine window at 50 % overlap (whose squares sum to 1, so
    the variance follows the shape exactly). Each bin's real and imaginary parts are uniform
    random numbers from the generator's raw bits: the time samples, sums of hundreds of
    them, are Gaussian, and this is several times cheaper than drawing normals.
    """
    N = _frame_size(rate)
    H = N // 2
    n_frames = -(-n // H) + 1  # frame j is centred on output sample j * H
    n_bins = N // 2 + 1
    f = np.arange(n_bins) * (rate / N)
    # E|X_k|^2 = N^2 P_k / 2 gives a frame variance of sum(P_k); X = c (u1 + i u2), var(u) = 1.
    to_scale2 = (N / 2.0) ** 2 * 12.0 / 65536.0**2
    power = np.zeros((1, n_bins), dtype=np.float32)
    power[0, 1:-1] = _room_shape(f[1:-1]) * to_scale2
    slides = _friction_power(ev, table, n, rate, n_frames, H, f)
    if slides is not None:
        power = power + (slides * to_scale2).astype(np.float32)
    scale = np.sqrt(power)
    n_values = n_frames * n_bins * 2
    raw = rng.bit_generator.random_raw(-(-n_values // 4))
    uniform = raw.view(np.int16)[:n_values].reshape(n_frames, n_bins, 2)
    spectra = uniform.astype(np.float32).view(np.complex64)[..., 0]
    spectra *= scale  # (broadcasting over a trailing axis of 2 would be several times slower)
    frames = scipy.fft.irfft(spectra, n=N, axis=1)
    frames *= np.sin(math.pi * (np.arange(N) + 0.5) / N).astype(np.float32)
    buf = np.zeros((n_frames + 1, H), dtype=np.float32)
    buf[:-1] += frames[:, :H]
    buf[1:] += frames[:, H:]
    return buf.ravel()[H : H + n].copy()


def _room_shape(f: np.ndarray) -> np.ndarray:
    """Power per bin of the room background: pink (1/f), rolled off above 12 kHz, Pa^2."""
    shape = 1.0 / f / (1.0 + (f / 12000.0) ** 4)
    return shape * (ac.ROOM_NOISE_PA**2 / math.fsum(shape))


def _friction_power(
    ev: _Events, table: _SurfaceTable, n: int, rate: int, n_frames: int, hop: int, f: np.ndarray
) -> np.ndarray | None:
    """Friction noise power per frame and bin (Pa^2), shape (n_frames, n_bins), or None."""
    slides = ev.select((ev.kind == _KINDS["slide"]) & (ev.t < n / rate))
    if not len(slides["t"]):
        return None
    a, b = slides["a"], slides["b"]
    v = np.minimum(slides["speed"], 3.0)
    force = np.minimum(slides["force"], 500.0)
    mu = 0.5 * (table.friction[a] + table.friction[b])
    efficiency = ac.FRICTION_EFFICIENCY * np.minimum(table.friction_noise[a], table.friction_noise[b])
    # Radiated into the half space above the table: p^2 = rho0 c0 W / (2 pi r^2).
    p2 = ac.AIR_DENSITY * ac.SPEED_OF_SOUND * efficiency * mu * force * v / (2 * math.pi * ac.MIC_DISTANCE**2)
    # Spread each slide's energy over the frames it covers (frame hop = hop / rate seconds).
    t0 = np.maximum(slides["t"], 0.0)
    t1 = np.minimum(t0 + np.maximum(slides["duration"], 1.0 / rate), n / rate)
    j0 = np.round(t0 * rate / hop).astype(np.intp)
    j1 = np.maximum(np.round(t1 * rate / hop).astype(np.intp), j0)
    count = j1 - j0 + 1
    frame_power = p2 * (t1 - t0) / (hop / rate) / count
    # Spectral classes: the pair and the slip speed in half-octave steps.
    speed_class = np.clip(np.round(2.0 * np.log2(np.maximum(v, 1e-4) / ac.FRICTION_REFERENCE_SPEED)), -8, 6)
    n_surfaces = len(ev.surfaces)
    keys = (a * n_surfaces + b) * 16 + (speed_class.astype(np.intp) + 8)
    uniq_keys, row = np.unique(keys, return_inverse=True)
    row = row.ravel()
    uniq = [(k // 16 // n_surfaces, k // 16 % n_surfaces, k % 16 - 8) for k in uniq_keys.tolist()]
    frame = np.repeat(j0, count) + (np.arange(int(count.sum())) - np.repeat(np.cumsum(count) - count, count))
    weights = np.bincount(
        np.minimum(frame, n_frames - 1) * len(uniq) + np.repeat(row, count),
        np.repeat(frame_power, count),
        minlength=n_frames * len(uniq),
    ).reshape(n_frames, len(uniq))
    shapes = np.stack([_friction_shape(table, int(sa), int(sb), float(c), f) for sa, sb, c in uniq])
    shapes[shapes < 1e-9] = 0.0
    power = _matmul(weights, shapes)
    power[power < _TINY**2] = 0.0
    return power


def _friction_shape(table: _SurfaceTable, a: int, b: int, speed_class: float, f: np.ndarray) -> np.ndarray:
    """Normalised power spectrum (sums to 1) of sliding ``a`` on ``b`` at a speed class."""
    centre = math.sqrt(table.roughness[a] * table.roughness[b]) * 2.0 ** (speed_class / 4.0)
    inner = f[1:-1]
    # A bump of about +-1.3 octaves in power per octave (hence the 1 / f per linear bin).
    broad = np.exp(-0.5 * (np.log(inner / centre) / 0.9) ** 2) / inner
    broad /= math.fsum(broad)  # exactly rounded: a SIMD sum's last bits depend on alignment
    shape = np.zeros_like(f)
    coloring = 0.5 * (table.coloring[a] + table.coloring[b])
    shape[1:-1] = (1.0 - coloring) * broad
    if coloring > 0:
        # The rubbed bodies' modes that fall inside the roughness band ring along.
        modal = np.zeros_like(f)
        df = f[1] - f[0]
        for s in (a, b):
            sl = table.mode_slices[s]
            fm, wm = table.freqs[sl], table.weights[sl]
            bins = np.clip(np.round(fm / df).astype(np.intp), 1, len(f) - 2)
            band = np.exp(-0.5 * (np.log(fm / centre) / 0.9) ** 2)
            np.add.at(modal, bins, table.coloring[s] * wm**2 * band)
        total = math.fsum(modal)
        if total > 0:
            shape += coloring * modal / total
        else:
            shape[1:-1] += coloring * broad
    return shape


# --------------------------------------------------------------------------------------------
# Tones: motors and mains hum


def _render_tonal(
    speeds: np.ndarray | None, motor_rate: float, n: int, rate: int, rng: np.random.Generator
) -> np.ndarray:
    """Motor whine and mains hum, Pa, shape (n,).

    Synthesised at a low rate locked to the control rate (a whole number of samples per
    control step, so per-step parameters broadcast without gathers), then interpolated up.
    Linear interpolation leaves images near multiples of the low rate; for whine below 1 kHz
    they are > 40 dB down, and on a signal ~50 dB below full scale they sink in the room noise.
    """
    per_step = max(1, math.ceil(_TONAL_RATE / motor_rate))
    if per_step * motor_rate > rate:
        per_step = max(1, math.floor(rate / motor_rate))
    low_rate = per_step * motor_rate
    n_steps = math.ceil(n / rate * motor_rate) + 2
    phase0 = rng.uniform(0.0, 1.0)  # the recording starts anywhere in the mains cycle
    cycles = np.arange(n_steps * per_step) * (ac.MAINS_HZ / low_rate) + phase0
    mains = ((cycles - np.floor(cycles)) * (2.0 * math.pi)).astype(np.float32)
    s, c = np.sin(mains), np.cos(mains)
    p1, p2, p3 = (np.float32(p) for p in ac.MAINS_PA)
    low = s * (p1 + 3.0 * p3 + 2.0 * p2 * c - 4.0 * p3 * s * s)
    if speeds is not None:
        low += _motor_whine(speeds, motor_rate, n_steps, per_step)
    return _resample_linear(low, low_rate, n, rate)


def _motor_whine(speeds: np.ndarray, motor_rate: float, n_steps: int, per_step: int) -> np.ndarray:
    """Sum over joints of the motors' whine, Pa, at ``per_step`` samples per control step.

    Returns
    -------
    ndarray of shape (n_steps * per_step,) of float32
    """
    n_joints = speeds.shape[1]
    # Hold the last speed past the end of the recording (or cut it).
    rows = np.minimum(np.arange(n_steps), len(speeds) - 1)
    w = np.minimum(np.abs(speeds[rows].T), ac.MOTOR_MAX_SPEED)  # (n_joints, n_steps)
    motors = [ac.motor_acoustics(j) for j in range(n_joints)]
    gain = ac.REFERENCE_DISTANCE / ac.MIC_DISTANCE
    amp = w * (np.array([m.pa_at_1_rad_s for m in motors]) * gain)[:, None]
    amp[amp < _TINY] = 0.0
    active = np.flatnonzero(amp.max(axis=1) > 1e-7)
    if not len(active):
        return np.zeros(n_steps * per_step, dtype=np.float32)
    w, amp = w[active], amp[active]
    freq = np.minimum(w * np.array([motors[j].hz_per_rad_s for j in active])[:, None], ac.MOTOR_MAX_HZ)
    # Frequency is constant over each control step, so the phase is exactly piecewise linear.
    step_phase = 2.0 * math.pi * freq / motor_rate
    phase_at = np.cumsum(step_phase, axis=1) - step_phase
    phase_at -= (2.0 * math.pi) * np.floor(phase_at / (2.0 * math.pi))  # np.mod is ~10x slower
    # Layout (joint, sample within step, step): the long step axis is innermost, so every
    # per-step parameter broadcasts along fast contiguous rows.
    m = (np.arange(per_step) / per_step).astype(np.float32)[None, :, None]
    phase = np.multiply(step_phase.astype(np.float32)[:, None, :], m)
    phase += phase_at.astype(np.float32)[:, None, :]
    # The level is held over each 2 ms step: speeds change little from one step to the next,
    # so the steps leave sidebands ~40 dB under the whine, and holding saves two passes.
    # sin 2x = 2 sin x cos x and sin 3x = sin x (3 - 4 sin^2 x): harmonics without more sines,
    # tone = sin x * (a (1 + 3 h3) + 2 a h2 cos x - 4 a h3 sin^2 x).
    h2 = np.array([motors[j].harmonics[0] for j in active])[:, None]
    h3 = np.array([motors[j].harmonics[1] for j in active])[:, None]
    k1 = (amp * (1.0 + 3.0 * h3)).astype(np.float32)[:, None, :]
    k2 = (amp * 2.0 * h2).astype(np.float32)[:, None, :]
    k3 = (amp * -4.0 * h3).astype(np.float32)[:, None, :]
    s = np.sin(phase)
    tone = np.cos(phase, out=phase)
    tone *= k2
    tone += k1
    sq = np.multiply(s, s)
    sq *= k3
    tone += sq
    tone *= s
    return tone.sum(axis=0).T.ravel()  # (steps, samples within step) in time order


def _resample_linear(low: np.ndarray, low_rate: float, n: int, rate: int) -> np.ndarray:
    """Linear interpolation of ``low`` (at ``low_rate``) onto ``n`` samples at ``rate``.

    The ratio is a fraction p/q, so the read positions repeat every q output samples with an
    offset of p: the pattern is computed once and the index built by broadcasting.
    """
    ratio = Fraction(low_rate / rate).limit_denominator(10000)
    idx, frac = _resample_pattern(n, ratio.numerator, ratio.denominator, len(low))
    step = np.diff(low, append=low[-1:])
    return (low[idx] + step[idx] * frac).ravel()[:n]


@functools.lru_cache(maxsize=16)
def _resample_pattern(n: int, p: int, q: int, n_low: int) -> tuple[np.ndarray, np.ndarray]:
    """Read positions of :func:`_resample_linear` (cached: clip lengths repeat)."""
    k = np.arange(q)
    frac = ((k * p) % q / q).astype(np.float32)
    idx = np.minimum(np.arange(-(-n // q))[:, None] * p + ((k * p) // q)[None, :], n_low - 1)
    idx.flags.writeable = False
    frac.flags.writeable = False
    return idx, frac
