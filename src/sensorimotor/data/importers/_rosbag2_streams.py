"""The streams of a ROS 2 bag: message types, audio formats, and each topic's samples.

Part of the rosbag2 importer (:mod:`sensorimotor.data.importers.rosbag2`, which re-exports
the public names): the values of every message of a supported topic, gathered in one pass
(:class:`_Collector`), become a fixed-rate stream (:class:`_Stream`) or an audio stream
(:class:`_AudioStream`), each of which cuts itself to a manifest window.
"""

from __future__ import annotations

import re
from collections.abc import Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

from sensorimotor.data.importers._text import MAX_PERIOD_DEVIATION
from sensorimotor.data.records import Signal
from sensorimotor.errors import DataFormatError

if TYPE_CHECKING:
    from sensorimotor.data.importers._rosbag2_manifest import _Window

JOINT_STATE = "sensor_msgs/msg/JointState"
WRENCH_STAMPED = "geometry_msgs/msg/WrenchStamped"
AUDIO_DATA = "audio_common_msgs/msg/AudioData"
AUDIO_INFO = "audio_common_msgs/msg/AudioInfo"

#: Definitions of the audio_common messages (ros-drivers/audio_common), which are not in
#: rosbags' standard type stores.
AUDIO_MSG_DEFINITIONS: Mapping[str, str] = {
    AUDIO_DATA: "uint8[] data\n",
    AUDIO_INFO: (
        "uint8 channels\n"
        "uint32 sample_rate\n"
        "string sample_format\n"
        "uint32 bitrate\n"
        "string coding_format\n"
    ),
}

WRENCH_CHANNELS: tuple[str, ...] = (
    "force.x",
    "force.y",
    "force.z",
    "torque.x",
    "torque.y",
    "torque.z",
)
WRENCH_UNITS: tuple[str, ...] = ("N", "N", "N", "N*m", "N*m", "N*m")

# MAX_PERIOD_DEVIATION (importers._text): a window's consecutive stamps may differ from the
# topic's median period by at most that fraction of it, and its first and last samples must
# lie within (1 + it) periods of the window's edges.

#: Header stamps more than this many seconds (median) away from the bag's receive times
#: are taken to be on another clock, which the manifest's times cannot refer to.
MAX_CLOCK_OFFSET_S = 1.0

#: An audio window must hold its duration x rate samples to within this fraction plus
#: one chunk; otherwise chunks were dropped or the audio does not cover the window.
AUDIO_LENGTH_TOLERANCE = 0.05

#: Nominal rates within this fraction of a whole number of Hz are rounded to it.
RATE_SNAP_TOLERANCE = 1e-3

_NS = 1_000_000_000
_RAW_CODINGS = ("", "wave", "wav", "raw", "pcm")


@dataclass(frozen=True)
class AudioFormat:
    """How an AudioData stream's bytes are laid out.

    ``sample_format`` is a GStreamer raw format name: ``U8``, ``S8``, ``S16LE``,
    ``S16BE``, ``S24LE`` (packed, 3 bytes), ``S32LE``, ``S32BE``, ``F32LE`` or ``F32BE``;
    channels are interleaved.
    """

    channels: int
    sample_rate: int
    sample_format: str


#: The format assumed for an AudioData topic without an AudioInfo companion: that of
#: audio_capture's defaults (mono, 16 kHz, 16-bit little-endian).
DEFAULT_AUDIO_FORMAT = AudioFormat(channels=1, sample_rate=16000, sample_format="S16LE")

# sample format -> (numpy dtype of one sample, offset subtracted, scale divided by)
_PCM_FORMATS: Mapping[str, tuple[str, float, float]] = {
    "U8": ("u1", 128.0, 128.0),
    "S8": ("i1", 0.0, 128.0),
    "S16LE": ("<i2", 0.0, 32768.0),
    "S16BE": (">i2", 0.0, 32768.0),
    "S24LE": ("V3", 0.0, 8388608.0),
    "S32LE": ("<i4", 0.0, 2147483648.0),
    "S32BE": (">i4", 0.0, 2147483648.0),
    "F32LE": ("<f4", 0.0, 1.0),
    "F32BE": (">f4", 0.0, 1.0),
}


def modality_key(topic: str) -> str:
    """The modality key of a topic: ``/robot/wrist_ft`` -> ``robot.wrist_ft``.

    Slashes become dots, characters outside ``[A-Za-z0-9_.-]`` become ``_`` and leading
    characters that are not a letter or digit are dropped.
    """
    key = re.sub(r"[^A-Za-z0-9_.\-]", "_", topic.strip("/").replace("/", "."))
    return re.sub(r"^[^A-Za-z0-9]+", "", key)


def decode_pcm(data: np.ndarray, audio_format: AudioFormat) -> np.ndarray:
    """Decode interleaved raw PCM bytes to float32 samples in [-1, 1].

    Parameters
    ----------
    data : ndarray of uint8, shape (n_bytes,)
        Whole frames (``n_bytes`` a multiple of channels x bytes per sample).
    audio_format : AudioFormat
        Layout of the bytes.

    Returns
    -------
    ndarray of float32, shape (n_frames, channels)
    """
    dtype_str, offset, scale = _PCM_FORMATS[audio_format.sample_format]
    raw = np.ascontiguousarray(data, dtype=np.uint8)
    if audio_format.sample_format == "S24LE":
        b = raw.reshape(-1, 3).astype(np.int32)
        ints = b[:, 0] | (b[:, 1] << 8) | (b[:, 2] << 16)
        values = np.where(ints >= 1 << 23, ints - (1 << 24), ints).astype(np.float64)
    else:
        values = raw.view(np.dtype(dtype_str)).astype(np.float64)
    out = ((values - offset) / scale).astype(np.float32)
    return out.reshape(-1, audio_format.channels)


def _bytes_per_sample(sample_format: str) -> int:
    return np.dtype(_PCM_FORMATS[sample_format][0]).itemsize



# -- streams read from the bag --------------------------------------------------------------
def _non_finite(bag: str, topic: str, index: int, w: _Window, manifest: Path, found: str) -> DataFormatError:
    """NaN or inf in a window, named by bag, topic and message, and by the interaction it spoils."""
    return DataFormatError(
        bag,
        f"topic {topic!r}, message index {index}",
        f"expected finite values in the window of {manifest.name} line {w.line} "
        f"({w.object}/{w.behavior}/{w.trial}), got {found}",
    )


@dataclass
class _Stream:
    """A fixed-rate stream of one topic: every message's time and values."""

    modality: str
    topic: str
    times: np.ndarray  # (n,) int64 ns on the bag's clock, in message order
    values: np.ndarray  # (n, C) float64
    channels: tuple[str, ...]
    units: tuple[str, ...]
    period_ns: float
    rate: float
    description: str

    def cut(self, w: _Window, manifest: Path, bag: str) -> tuple[Signal, dict[str, float]]:
        idx = np.flatnonzero((self.times >= w.start_ns) & (self.times < w.end_ns))
        where = f"line {w.line}"
        if idx.size == 0:
            raise DataFormatError(
                manifest,
                where,
                f"expected samples of topic {self.topic!r} of bag {bag} in the window, found none",
            )
        t = self.times[idx]
        tol = (1 + MAX_PERIOD_DEVIATION) * self.period_ns
        if t[0] - w.start_ns > tol or w.end_ns - t[-1] > tol:
            raise DataFormatError(
                manifest,
                where,
                f"expected topic {self.topic!r} of bag {bag} to cover the window to within "
                f"{tol / 1e6:.3g} ms, but its samples there span "
                f"[{(t[0] - w.start_ns) / _NS:.6g}, {(t[-1] - w.start_ns) / _NS:.6g}] s of the "
                f"window's {(w.end_ns - w.start_ns) / _NS:.6g} s",
            )
        d = np.diff(t).astype(np.float64)
        bad = np.flatnonzero(np.abs(d - self.period_ns) > MAX_PERIOD_DEVIATION * self.period_ns)
        if bad.size:
            k = int(bad[0])
            raise DataFormatError(
                manifest,
                where,
                f"expected regular stamps on topic {self.topic!r} of bag {bag} (period "
                f"{self.period_ns / 1e6:.6g} ms +/- {MAX_PERIOD_DEVIATION:.0%}), got "
                f"{d[k] / 1e6:.6g} ms between message indices {int(idx[k])} and {int(idx[k + 1])}",
            )
        values = self.values[idx]
        bad_rows = np.flatnonzero(~np.isfinite(values).all(axis=1))
        if bad_rows.size:
            k = int(bad_rows[0])
            j = int(np.flatnonzero(~np.isfinite(values[k]))[0])
            found = f"{values[k, j]} in channel {self.channels[j]!r}"
            raise _non_finite(bag, self.topic, int(idx[k]), w, manifest, found)
        timing = {
            "offset_s": float((t[0] - w.start_ns) / _NS),
            "period_std_s": float(d.std() / _NS) if d.size else 0.0,
        }
        return Signal(values, self.rate, self.channels, self.units), timing


@dataclass
class _AudioStream:
    """An AudioData topic: the raw bytes of all chunks and each chunk's receive time."""

    modality: str
    topic: str
    chunk_times: np.ndarray  # (n_chunks,) int64 ns
    frame_offsets: np.ndarray  # (n_chunks + 1,) int64: first frame of each chunk
    data: np.ndarray  # (n_bytes,) uint8
    audio_format: AudioFormat
    description: str

    @property
    def rate(self) -> float:
        return float(self.audio_format.sample_rate)

    @property
    def channels(self) -> tuple[str, ...]:
        return tuple(f"ch{c}" for c in range(self.audio_format.channels))

    @property
    def units(self) -> tuple[str, ...]:
        return ("1",) * self.audio_format.channels

    def cut(self, w: _Window, manifest: Path, bag: str) -> tuple[Signal, dict[str, float]]:
        fmt = self.audio_format
        rate = fmt.sample_rate
        frames = np.diff(self.frame_offsets)
        ends = self.chunk_times + frames * (_NS / rate)
        where = f"line {w.line}"
        pieces: list[np.ndarray] = []
        chunks: list[tuple[int, int]] = []  # (message index, frames) of each piece
        first_time: float | None = None
        frame_bytes = fmt.channels * _bytes_per_sample(fmt.sample_format)
        for k in np.flatnonzero((self.chunk_times < w.end_ns) & (ends > w.start_ns)):
            # Sample j of chunk k is at chunk_time + j / rate; integers keep the edges exact.
            ct, n = int(self.chunk_times[k]), int(frames[k])
            j0 = min(max(-((ct - w.start_ns) * rate // _NS), 0), n)
            j1 = min(max(-((ct - w.end_ns) * rate // _NS), 0), n)
            if j1 <= j0:
                continue
            if first_time is None:
                first_time = ct + j0 * _NS / rate
            lo = (int(self.frame_offsets[k]) + j0) * frame_bytes
            pieces.append(self.data[lo : lo + (j1 - j0) * frame_bytes])
            chunks.append((int(k), j1 - j0))
        if first_time is None:
            raise DataFormatError(
                manifest,
                where,
                f"expected samples of topic {self.topic!r} of bag {bag} in the window, found none",
            )
        samples = decode_pcm(np.concatenate(pieces), fmt)
        bad = np.flatnonzero(~np.isfinite(samples).all(axis=1))  # float formats only
        if bad.size:
            ends = np.cumsum([n for _, n in chunks])
            piece = int(np.searchsorted(ends, int(bad[0]), side="right"))
            j = int(np.flatnonzero(~np.isfinite(samples[bad[0]]))[0])
            found = f"{samples[bad[0], j]} in channel {self.channels[j]!r}"
            raise _non_finite(bag, self.topic, chunks[piece][0], w, manifest, found)
        expected = (w.end_ns - w.start_ns) * rate / _NS
        slack = AUDIO_LENGTH_TOLERANCE * expected + (int(frames.max()) if frames.size else 0)
        if abs(samples.shape[0] - expected) > slack:
            raise DataFormatError(
                manifest,
                where,
                f"expected about {expected:.0f} audio samples of topic {self.topic!r} of bag {bag} "
                f"in the window ({rate} Hz), got {samples.shape[0]}: chunks dropped, or audio "
                "that does not cover the window",
            )
        timing = {"offset_s": float((first_time - w.start_ns) / _NS)}
        return Signal(samples, self.rate, self.channels, self.units), timing


@dataclass
class _Collector:
    """Per-topic values gathered in one pass over the bag."""

    topic: str
    msgtype: str
    stamps: list[int] = field(default_factory=list)
    received: list[int] = field(default_factory=list)
    rows: list[np.ndarray] = field(default_factory=list)
    efforts: list[np.ndarray] = field(default_factory=list)
    names: tuple[str, ...] | None = None
    info: AudioFormat | None = None
    info_coding: str = ""


def _stamp_ns(header: Any) -> int:
    return int(header.stamp.sec) * _NS + int(header.stamp.nanosec)


def _add_message(c: _Collector, msg: Any, received: int, index: int, bag: Path) -> None:
    where = f"topic {c.topic!r}, message index {index}"
    c.received.append(received)
    if c.msgtype == JOINT_STATE:
        names = tuple(str(n) for n in msg.name)
        if c.names is None:
            if not names:
                raise DataFormatError(
                    bag,
                    where,
                    "expected JointState messages with joint names, got an empty name list",
                )
            c.names = names
        elif names != c.names:
            raise DataFormatError(
                bag,
                where,
                f"expected the same joint names in every message, {list(c.names)}, "
                f"got {list(names)}",
            )
        for field_name, values, out in (
            ("position", msg.position, c.rows),
            ("effort", msg.effort, c.efforts),
        ):
            arr = np.asarray(values, dtype=np.float64)
            if arr.size not in (0, len(names)):
                raise DataFormatError(
                    bag,
                    where,
                    f"expected {len(names)} {field_name} values (one per joint) or none, "
                    f"got {arr.size}",
                )
            out.append(arr)
        c.stamps.append(_stamp_ns(msg.header))
    elif c.msgtype == WRENCH_STAMPED:
        f, t = msg.wrench.force, msg.wrench.torque
        c.rows.append(np.array([f.x, f.y, f.z, t.x, t.y, t.z], dtype=np.float64))
        c.stamps.append(_stamp_ns(msg.header))
    elif c.msgtype == AUDIO_DATA:
        c.rows.append(np.asarray(msg.data, dtype=np.uint8))
    elif c.msgtype == AUDIO_INFO:
        info = AudioFormat(
            int(msg.channels), int(msg.sample_rate), str(msg.sample_format).strip().upper()
        )
        coding = str(msg.coding_format).strip().lower()
        if c.info is None:
            c.info, c.info_coding = info, coding
        elif (info, coding) != (c.info, c.info_coding):
            raise DataFormatError(
                bag,
                where,
                f"expected the same AudioInfo in every message, {c.info} ({c.info_coding!r}), "
                f"got {info} ({coding!r})",
            )


def _stream_times(c: _Collector, bag: Path) -> tuple[np.ndarray, str]:
    """The times of a stamped topic's messages and where they come from."""
    stamps = np.asarray(c.stamps, dtype=np.int64)
    received = np.asarray(c.received, dtype=np.int64)
    unset = stamps == 0
    if unset.all():
        return received, "receive"
    # The clock first: a simulated clock starting at 0 would otherwise read as a missing stamp.
    offset = float(np.median(received[~unset] - stamps[~unset])) / _NS
    if abs(offset) > MAX_CLOCK_OFFSET_S:
        raise DataFormatError(
            bag,
            f"topic {c.topic!r}",
            f"expected header stamps on the bag's clock, but they are {offset:.6g} s (median) "
            "from the receive times (record with one clock, e.g. use_sim_time for both, or "
            "zero the stamps)",
        )
    if unset.any():
        k = int(np.flatnonzero(unset)[0])
        raise DataFormatError(
            bag,
            f"topic {c.topic!r}, message index {k}",
            "expected a header stamp in every message (or in none), got 0",
        )
    return stamps, "header"


def _nominal_rate(c: _Collector, times: np.ndarray, bag: Path) -> tuple[float, float, float]:
    """(median period in ns, nominal rate in Hz, period std in s) of a topic."""
    if times.size < 2:
        raise DataFormatError(
            bag,
            f"topic {c.topic!r}",
            f"expected at least 2 messages to estimate the sample rate, got {times.size}",
        )
    d = np.diff(times).astype(np.float64)
    period = float(np.median(d))
    if period <= 0:
        raise DataFormatError(
            bag,
            f"topic {c.topic!r}",
            "expected increasing stamps, but most message periods are zero or negative",
        )
    rate = _NS / period
    if abs(rate - round(rate)) <= RATE_SNAP_TOLERANCE * rate:
        rate = float(round(rate))
    return period, rate, float(d.std() / _NS)


def _stamped_streams(c: _Collector, key: str, bag: Path) -> tuple[list[_Stream], dict[str, Any]]:
    times, source = _stream_times(c, bag)
    period, rate, std = _nominal_rate(c, times, bag)
    timing = (
        f"nominal rate {rate:g} Hz from the median {source} period; period std {std * 1e3:.3g} ms"
    )
    streams: list[_Stream] = []
    if c.msgtype == WRENCH_STAMPED:
        streams.append(
            _Stream(
                key,
                c.topic,
                times,
                np.stack(c.rows),
                WRENCH_CHANNELS,
                WRENCH_UNITS,
                period,
                rate,
                f"force (N) and torque (N*m) from {c.topic} ({WRENCH_STAMPED}); {timing}",
            )
        )
    else:
        names = c.names or ()
        for suffix, arrays, unit in (("position", c.rows, "rad"), ("effort", c.efforts, "N*m")):
            sizes = {a.size for a in arrays}
            if sizes == {0}:  # the driver never fills this field
                continue
            if 0 in sizes:
                k = next(i for i, a in enumerate(arrays) if a.size == 0)
                raise DataFormatError(
                    bag,
                    f"topic {c.topic!r}, message index {k}",
                    f"expected {len(names)} {suffix} values, got none",
                )
            streams.append(
                _Stream(
                    f"{key}.{suffix}",
                    c.topic,
                    times,
                    np.stack(arrays),
                    names,
                    (unit,) * len(names),
                    period,
                    rate,
                    f"joint {suffix}s ({unit}) from {c.topic} ({JOINT_STATE}); {timing}",
                )
            )
    meta = {
        "type": c.msgtype,
        "messages": len(c.received),
        "time_source": source,
        "rate": rate,
        "median_period_s": period / _NS,
        "period_std_s": std,
        "modalities": [s.modality for s in streams],
    }
    return streams, meta


def _audio_stream(
    c: _Collector, key: str, info: _Collector | None, bag: Path
) -> tuple[_AudioStream, dict[str, Any]]:
    where = f"topic {c.topic!r}"
    if info is not None and info.info is not None:
        fmt, coding = info.info, info.info_coding
        info_where = f"topic {info.topic!r}"
        if coding not in _RAW_CODINGS:
            raise DataFormatError(
                bag,
                info_where,
                f"expected raw PCM audio (coding_format 'wave'), got {coding!r}, which is not "
                "decoded",
            )
        if fmt.sample_format not in _PCM_FORMATS:
            raise DataFormatError(
                bag,
                info_where,
                f"expected a sample_format among {', '.join(_PCM_FORMATS)}, "
                f"got {fmt.sample_format!r}",
            )
        if fmt.channels < 1 or fmt.sample_rate < 1:
            raise DataFormatError(
                bag, info_where, f"expected channels >= 1 and sample_rate >= 1, got {fmt}"
            )
    else:
        fmt = DEFAULT_AUDIO_FORMAT
    frame_bytes = fmt.channels * _bytes_per_sample(fmt.sample_format)
    for k, chunk in enumerate(c.rows):
        if chunk.size % frame_bytes:
            raise DataFormatError(
                bag,
                f"{where}, message index {k}",
                f"expected whole {fmt.sample_format} frames of {frame_bytes} bytes "
                f"({fmt.channels} channels), "
                f"got {chunk.size} bytes",
            )
    frames = np.array([chunk.size // frame_bytes for chunk in c.rows], dtype=np.int64)
    offsets = np.concatenate([[0], np.cumsum(frames)]).astype(np.int64)
    data = np.concatenate(c.rows) if c.rows else np.zeros(0, np.uint8)
    source = (
        f"format from {info.topic}"
        if info is not None and info.info is not None
        else ("no AudioInfo topic: assumed the default format")
    )
    stream = _AudioStream(
        key,
        c.topic,
        np.asarray(c.received, dtype=np.int64),
        offsets,
        data,
        fmt,
        f"audio from {c.topic} ({AUDIO_DATA}), {fmt.channels} ch {fmt.sample_format} "
        f"at {fmt.sample_rate} Hz "
        f"({source}), as float32 in [-1, 1]; each chunk timed by its receive time",
    )
    meta = {
        "type": c.msgtype,
        "messages": len(c.received),
        "time_source": "receive",
        "rate": float(fmt.sample_rate),
        "channels": fmt.channels,
        "sample_format": fmt.sample_format,
        "audio_info_topic": info.topic if info is not None and info.info is not None else None,
        "modalities": [key],
    }
    return stream, meta


def _audio_info_for(topic: str, infos: Mapping[str, _Collector]) -> _Collector | None:
    """The AudioInfo companion of an AudioData topic (see the module docstring)."""
    parent = topic.rsplit("/", 1)[0]
    for candidate in (f"{topic}_info", f"{parent}/audio_info"):
        if candidate in infos:
            return infos[candidate]
    return next(iter(infos.values())) if len(infos) == 1 else None
