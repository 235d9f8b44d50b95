"""ROS 2 bags: joint states, wrenches and audio cut into interactions by a manifest.

A bag (a directory with ``metadata.yaml`` and its ``.db3`` or ``.mcap`` files, or a single
such file) holds streams on topics; a manifest CSV says which time windows are which
interaction. Every window becomes one :class:`~sensorimotor.data.records.Interaction`
holding each supported stream cut to it.

Supported message types (topic names are free; the modality key is the sanitised topic
name, see :func:`modality_key`):

- ``sensor_msgs/msg/JointState``: two modalities, ``<key>.position`` (rad) and
  ``<key>.effort`` (N*m), one channel per joint named from the message's ``name`` field;
- ``geometry_msgs/msg/WrenchStamped``: ``<key>`` with channels ``force.x`` .. ``torque.z``
  (N and N*m);
- ``audio_common_msgs/msg/AudioData``: ``<key>``, raw PCM decoded to float32 in [-1, 1],
  with the format from an ``audio_common_msgs/msg/AudioInfo`` companion topic (else
  :data:`DEFAULT_AUDIO_FORMAT`).

Every other topic is ignored and listed in ``info.extra["ignored_topics"]``.

Time axis: the manifest's ``start,end`` are seconds from the bag's first message (its
receive time); ``start_abs,end_abs`` are epoch seconds on the bag's clock. A window takes
the samples with ``start <= t < end``. JointState and WrenchStamped samples are timed by
their header stamp (by the bag's receive time when a topic never fills its stamps); their
rate is the median stamp period over the whole topic, and a window whose stamps stray
from it by more than :data:`MAX_PERIOD_DEVIATION` is an error. An AudioData chunk has no
header: its receive time is taken as the time of its first sample. docs/rosbag2.md has
the details and an example.
"""

from __future__ import annotations

import functools
import importlib
import re
import sqlite3
from collections.abc import Iterable, Mapping, Sequence
from dataclasses import dataclass, field, replace
from decimal import Decimal, InvalidOperation
from os import PathLike
from pathlib import Path
from types import ModuleType
from typing import Any

import numpy as np

from sensorimotor.data.dataset import Dataset
from sensorimotor.data.importers._text import (
    MAX_PERIOD_DEVIATION,
    MISSING,
    file_problem,
    iter_csv_rows,
    parse_float,
    parse_trial,
)
from sensorimotor.data.importers.user_csv import read_objects_csv
from sensorimotor.data.records import (
    DatasetInfo,
    Interaction,
    ModalitySpec,
    ObjectInfo,
    Signal,
    check_name,
)
from sensorimotor.errors import DataFormatError, SensorimotorError, one_line
from sensorimotor.optional import missing_extra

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
_RELATIVE_COLUMNS = ("start", "end")
_ABSOLUTE_COLUMNS = ("start_abs", "end_abs")
_ID_COLUMNS = ("object", "behavior", "trial")
_NAME_RE = re.compile(r"^[A-Za-z0-9][A-Za-z0-9_.\-]*$")
_PROPERTY_RE = re.compile(r"^([A-Za-z0-9][A-Za-z0-9_.\-]*)\[([^\[\]]*[^\[\]\s][^\[\]]*)\]$")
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


# -- the manifest and objects.csv -----------------------------------------------------------
@dataclass(frozen=True)
class _Window:
    """One manifest row. Its times are integer nanoseconds: from the bag's first message,
    or since the epoch when ``absolute`` (until :func:`_place_windows` puts them on the
    bag's clock)."""

    line: int
    object: str
    behavior: str
    trial: int
    start_ns: int
    end_ns: int
    absolute: bool = True


def _parse_seconds_ns(value: str, path: Path, line: int, column: str) -> int:
    # Via Decimal so that epoch seconds keep their nanoseconds (a float would not).
    parse_float(value, path, line, column)
    try:
        return int(Decimal(value.strip()) * _NS)
    except InvalidOperation:  # pragma: no cover - parse_float already rejected it
        raise DataFormatError(
            path, f"line {line}, column {column!r}", "expected a number"
        ) from None


def _read_manifest(path: Path) -> list[_Window]:
    """The manifest's rows, checked for everything that does not need the bag."""
    rows = iter_csv_rows(path)
    try:
        header_line, header = next(rows)
    except StopIteration:
        raise DataFormatError(
            path, None, "expected a header row: start,end,object,behavior,trial"
        ) from None
    names = [c.strip() for c in header]
    has_rel = all(c in names for c in _RELATIVE_COLUMNS)
    has_abs = all(c in names for c in _ABSOLUTE_COLUMNS)
    if has_rel and has_abs:
        raise DataFormatError(
            path,
            f"line {header_line}",
            "expected either start,end or start_abs,end_abs columns, not both",
        )
    time_cols = _ABSOLUTE_COLUMNS if has_abs else _RELATIVE_COLUMNS
    missing = [c for c in (*time_cols, *_ID_COLUMNS) if c not in names]
    if missing:
        raise DataFormatError(
            path,
            f"line {header_line}",
            "expected columns start,end,object,behavior,trial (or start_abs,end_abs instead of "
            f"start,end); missing {', '.join(missing)} in header {names}",
        )
    col = {c: names.index(c) for c in (*time_cols, *_ID_COLUMNS)}
    windows: list[_Window] = []
    seen: dict[tuple[str, str, int], int] = {}
    for line, cells in rows:
        if len(cells) != len(names):
            raise DataFormatError(
                path,
                f"line {line}",
                f"expected {len(names)} cells like the header, got {len(cells)}",
            )
        start, end = cells[col[time_cols[0]]], cells[col[time_cols[1]]]
        start_ns = _parse_seconds_ns(start, path, line, time_cols[0])
        end_ns = _parse_seconds_ns(end, path, line, time_cols[1])
        if end_ns <= start_ns:
            raise DataFormatError(
                path,
                f"line {line}",
                f"expected {time_cols[1]} > {time_cols[0]}, got {start.strip()} and {end.strip()}",
            )
        obj = cells[col["object"]].strip()
        if not obj:
            raise DataFormatError(path, f"line {line}, column 'object'", "expected an object name")
        behavior = cells[col["behavior"]].strip()
        try:
            check_name("behavior", behavior)
        except DataFormatError as exc:
            raise DataFormatError(path, f"line {line}, column 'behavior'", exc.expected) from None
        trial = parse_trial(cells[col["trial"]], path, line, "trial")
        ident = (obj, behavior, trial)
        if ident in seen:
            raise DataFormatError(
                path,
                f"line {line}",
                f"expected a unique (object, behavior, trial), but {ident} is also on line "
                f"{seen[ident]}",
            )
        seen[ident] = line
        windows.append(_Window(line, obj, behavior, trial, start_ns, end_ns, has_abs))
    if not windows:
        raise DataFormatError(path, None, "expected at least one row after the header")
    return windows


def _place_windows(
    windows: Sequence[_Window], path: Path, bag_start_ns: int, bag_last_ns: int
) -> list[_Window]:
    """The windows on the bag's clock (epoch ns), each checked to lie in the bag's span."""
    out: list[_Window] = []
    span = (bag_last_ns - bag_start_ns) / _NS
    for w in windows:
        shift = 0 if w.absolute else bag_start_ns
        placed = replace(w, start_ns=w.start_ns + shift, end_ns=w.end_ns + shift, absolute=True)
        if placed.start_ns < bag_start_ns or placed.end_ns > bag_last_ns:
            rel = (
                f"[{(placed.start_ns - bag_start_ns) / _NS:.9g}, "
                f"{(placed.end_ns - bag_start_ns) / _NS:.9g}]"
            )
            raise DataFormatError(
                path,
                f"line {w.line}",
                f"expected a window inside the bag's time span [0, {span:.9g}] s from its first "
                f"message (epoch [{bag_start_ns / _NS:.9f}, {bag_last_ns / _NS:.9f}]), "
                f"got {rel} s",
            )
        out.append(placed)
    return out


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


def _rosbags(module: str) -> ModuleType:
    """A module of the optional ``rosbags`` package; every import of it goes through here,
    so that its absence is the one-line error naming the ``ros`` extra wherever it shows."""
    try:
        return importlib.import_module(module)
    except ImportError as exc:
        raise missing_extra("ros", exc) from None


@functools.cache
def _typestore() -> Any:
    # Cached: the store generates (de)serialisers per type on first use, which costs more
    # than reading a small bag. It is not changed after the audio types are registered.
    typesys = _rosbags("rosbags.typesys")
    store = typesys.get_typestore(typesys.Stores.ROS2_HUMBLE)
    types: dict[str, Any] = {}
    for name, text in AUDIO_MSG_DEFINITIONS.items():
        types.update(typesys.get_types_from_msg(text, name))
    store.register(types)
    return store


def _open_reader(bag: Path) -> Any:
    reader_cls = _rosbags("rosbags.rosbag2").Reader
    expected = "expected a ROS 2 bag: a directory with metadata.yaml and its .db3 or .mcap files"
    if bag.is_dir():
        # A link loop or a directory in a bag's place gets a misleading message from rosbags
        # ("metadata file ... does not exist", "disk I/O error"): name the entry instead.
        for entry in [bag / "metadata.yaml", *sorted(bag.glob("*.db3")), *sorted(bag.glob("*.mcap"))]:
            problem = file_problem(entry)
            if problem is not None and problem != MISSING:
                raise DataFormatError(entry, None, problem)
    try:
        reader = reader_cls(bag)
        reader.open()
    except Exception as exc:  # rosbags raises many kinds (OSError, YAML, sqlite) on a non-bag
        # one_line: a YAML error is several lines, and the CLI prints one.
        raise DataFormatError(bag, None, f"{expected} ({one_line(exc)})") from None
    return reader


_SUPPORTED_TYPES = (JOINT_STATE, WRENCH_STAMPED, AUDIO_DATA, AUDIO_INFO)


def _collectors_for(
    bag: Path, connections: Iterable[Any]
) -> tuple[dict[str, _Collector], dict[str, str]]:
    """One collector per topic of a supported type, and the other topics with their types.

    Raises
    ------
    DataFormatError
        When one topic is recorded under two message types.
    """
    collectors: dict[str, _Collector] = {}
    ignored: dict[str, str] = {}
    for conn in connections:
        if conn.msgtype not in _SUPPORTED_TYPES:
            ignored[conn.topic] = conn.msgtype
            continue
        have = collectors.get(conn.topic)
        if have is not None and have.msgtype != conn.msgtype:
            raise DataFormatError(
                bag,
                f"topic {conn.topic!r}",
                f"expected one message type, got {have.msgtype} and {conn.msgtype}",
            )
        collectors[conn.topic] = _Collector(conn.topic, conn.msgtype)
    return collectors, ignored


def _collect_messages(
    bag: Path, reader: Any, store: Any, collectors: Mapping[str, _Collector]
) -> None:
    """Deserialise every message of the collected topics into its collector, in bag order."""
    wanted = [conn for conn in reader.connections if conn.topic in collectors]
    counts: dict[str, int] = dict.fromkeys(collectors, 0)
    # An empty connection list would mean every topic to rosbags.
    for conn, received, raw in reader.messages(connections=wanted) if wanted else ():
        c = collectors[conn.topic]
        index = counts[conn.topic]
        counts[conn.topic] += 1
        try:
            msg = store.deserialize_cdr(raw, conn.msgtype)
        except Exception as exc:  # generated deserialisers fail in many ways on bad bytes
            raise DataFormatError(
                bag,
                f"topic {conn.topic!r}, message index {index}",
                f"expected a valid {conn.msgtype} ({exc})",
            ) from None
        _add_message(c, msg, int(received), index, bag)


def _read_collectors(bag: Path) -> tuple[dict[str, _Collector], dict[str, str], int, int]:
    """Open the bag and gather its supported topics in one pass.

    Returns
    -------
    collectors : dict
        By topic, the values of every message of a supported type.
    ignored : dict
        By topic, the message type of each unsupported topic.
    start_ns, last_ns : int
        First and last message time of the bag.
    """
    reader_error = _rosbags("rosbags.rosbag2").ReaderError
    store = _typestore()
    reader = _open_reader(bag)
    try:
        if reader.message_count == 0:
            raise DataFormatError(bag, None, "expected a bag with messages, got an empty one")
        start_ns, last_ns = int(reader.start_time), int(reader.end_time) - 1
        collectors, ignored = _collectors_for(bag, reader.connections)
        _collect_messages(bag, reader, store, collectors)
    except (reader_error, sqlite3.Error, OSError) as exc:
        raise DataFormatError(bag, None, f"expected a readable ROS 2 bag ({one_line(exc)})") from None
    finally:
        reader.close()
    return collectors, ignored, start_ns, last_ns


def _build_streams(
    bag: Path, collectors: Mapping[str, _Collector]
) -> tuple[list[_Stream | _AudioStream], dict[str, Any], set[str]]:
    """The streams of every collected topic with messages.

    Returns
    -------
    streams : list
        Stamped and audio streams, in topic order.
    topics : dict
        By topic, its timing metadata.
    used_infos : set of str
        The AudioInfo topics that gave an audio stream its format.
    """
    infos = {t: c for t, c in collectors.items() if c.msgtype == AUDIO_INFO}
    streams: list[_Stream | _AudioStream] = []
    topics: dict[str, Any] = {}
    used_infos: set[str] = set()
    for topic, c in collectors.items():
        if c.msgtype == AUDIO_INFO or not c.received:
            continue
        key = modality_key(topic)
        if not key:
            raise DataFormatError(
                bag, f"topic {topic!r}", "expected a topic name with a letter or digit"
            )
        if c.msgtype == AUDIO_DATA:
            info = _audio_info_for(topic, infos)
            if info is not None and info.info is not None:
                used_infos.add(info.topic)
            audio, meta = _audio_stream(c, key, info, bag)
            streams.append(audio)
        else:
            stamped, meta = _stamped_streams(c, key, bag)
            streams.extend(stamped)
        topics[topic] = meta
    return streams, topics, used_infos


def _check_distinct_modalities(bag: Path, streams: Iterable[_Stream | _AudioStream]) -> None:
    """Refuse two topics whose names give the same modality key."""
    owners: dict[str, str] = {}
    for s in streams:
        if s.modality in owners:
            raise DataFormatError(
                bag,
                f"topic {s.topic!r}",
                f"expected distinct modality keys, {s.modality!r} is also that of "
                f"{owners[s.modality]!r}",
            )
        owners[s.modality] = s.topic


def _read_bag(bag: Path) -> tuple[list[_Stream | _AudioStream], dict[str, Any], int, int]:
    """Every supported stream of the bag, its topic metadata, first and last message time."""
    collectors, ignored, start_ns, last_ns = _read_collectors(bag)
    streams, topics, used_infos = _build_streams(bag, collectors)
    # Reported as ignored: AudioInfo topics no audio stream used, and topics without messages.
    for topic, c in collectors.items():
        if c.msgtype == AUDIO_INFO and topic not in used_infos:
            ignored[topic] = c.msgtype
        elif not c.received:
            ignored.setdefault(topic, c.msgtype)
    _check_distinct_modalities(bag, streams)
    if not streams:
        raise DataFormatError(
            bag,
            None,
            "expected a JointState, WrenchStamped or AudioData topic with messages, "
            f"got topics {sorted(ignored)}",
        )
    extra = {
        "topics": topics,
        "ignored_topics": sorted(ignored),
        "ignored_topic_types": dict(sorted(ignored.items())),
    }
    return streams, extra, start_ns, last_ns


def read_names_csv(path: Path, imported: Sequence[str]) -> dict[str, str]:
    """The renames of a names CSV: ``{imported modality: modality}``.

    Parameters
    ----------
    path : Path
        CSV with columns ``imported_as`` and ``modality`` (others are ignored), such as the
        ``modalities.csv`` that ``sensorimotor data export --format rosbag2`` writes.
    imported : sequence of str
        The modalities the bag gives (every ``imported_as`` must be one of them).

    Returns
    -------
    dict of str to str
        Only the rows that rename; a stream not listed keeps its name.
    """
    rows = iter_csv_rows(path)
    first = next(rows, None)
    if first is None:
        raise DataFormatError(path, "line 1", "expected a header with columns imported_as,modality")
    header = [c.strip() for c in first[1]]
    if "imported_as" not in header or "modality" not in header:
        raise DataFormatError(path, "line 1", f"expected columns imported_as and modality, found {header}")
    i, j = header.index("imported_as"), header.index("modality")
    names: dict[str, str] = {}
    for line, cells in rows:
        if len(cells) <= max(i, j):
            raise DataFormatError(path, f"line {line}", f"expected {len(header)} cells, found {len(cells)}")
        src, dst = cells[i].strip(), cells[j].strip()
        if src not in imported:
            expected = f"expected one of the bag's streams {list(imported)}, got {src!r}"
            raise DataFormatError(path, f"line {line}, column 'imported_as'", expected)
        if not dst or src in names:
            what = "a modality name" if not dst else f"{src!r} once"
            raise DataFormatError(path, f"line {line}", f"expected {what}")
        names[src] = dst
    final = [names.get(m, m) for m in imported]
    dup = next((m for m in final if final.count(m) > 1), None)
    if dup is not None:
        raise DataFormatError(path, None, f"expected distinct modality names; two streams would be {dup!r}")
    return {k: v for k, v in names.items() if k != v}


def load_rosbag2(
    src: str | PathLike[str],
    *,
    manifest: str | PathLike[str] | None = None,
    objects: str | PathLike[str] | None = None,
    names: str | PathLike[str] | None = None,
) -> Dataset:
    """Cut a ROS 2 bag into interactions, one per manifest row.

    Parameters
    ----------
    src : path-like
        A ROS 2 bag: a directory with ``metadata.yaml`` (sqlite3 or mcap storage), or a
        single ``.db3``/``.mcap`` file.
    manifest : path-like
        Required (``None`` is an error saying so; the CLI leaves out an option not given).
        CSV with columns ``start,end,object,behavior,trial`` (seconds from the bag's first
        message), or ``start_abs,end_abs,...`` (epoch seconds on the bag's clock). Other
        columns are ignored.
    objects : path-like, optional
        ``objects.csv`` with ``name,category`` and numeric ``property[unit]`` columns.
        Without it, each manifest object is its own category.
    names : path-like, optional
        CSV with columns ``imported_as,modality`` renaming imported streams (the
        ``modalities.csv`` of a rosbag2 export gives each stream its original name back).

    Returns
    -------
    Dataset
        One interaction per row, id ``object/behavior/trial``, ``start``/``end`` in seconds
        from the bag's first message; each supported stream cut to ``start <= t < end`` as
        a signal of shape (n_timepoints, n_channels). ``info.extra`` holds per-topic timing
        (``topics``) and ``ignored_topics``; each interaction's ``metadata["timing"]`` gives,
        by modality, the first sample's offset from ``start`` and the window's period std.

    Raises
    ------
    DataFormatError
        A path that is not a bag, a malformed manifest or objects.csv, an empty,
        ill-ordered or out-of-span window, a trial outside 0..1e9, a stream with no or
        irregular samples in a window, NaN or inf in a window (named by bag, topic and
        message index), a JointState name list that changes, an unknown or duplicate object.
    MissingExtraError
        When ``rosbags`` (the ``ros`` extra) is not installed.
    """
    bag = Path(src)
    if manifest is None:
        raise SensorimotorError(
            "the rosbag2 importer needs a manifest: --manifest M.csv (docs/rosbag2.md)"
        )
    manifest_path = Path(manifest)
    if not bag.exists():
        raise DataFormatError(
            bag, None, "expected a ROS 2 bag directory, found nothing at this path"
        )
    # Text files first: their mistakes are found without reading a large bag.
    windows = _read_manifest(manifest_path)
    if objects is not None:
        object_list, properties = read_objects_csv(Path(objects))
        known = {o.name for o in object_list}
        for w in windows:
            if w.object not in known:
                raise DataFormatError(
                    manifest_path,
                    f"line {w.line}, column 'object'",
                    f"expected an object listed in {objects}, got {w.object!r}",
                )
    else:
        object_list = [ObjectInfo(name, name) for name in dict.fromkeys(w.object for w in windows)]
        properties = {}
    streams, extra, start_ns, last_ns = _read_bag(bag)
    if names is not None:
        renames = read_names_csv(Path(names), [s.modality for s in streams])
        streams = [replace(s, modality=renames.get(s.modality, s.modality)) for s in streams]
    windows = _place_windows(windows, manifest_path, start_ns, last_ns)

    interactions: list[Interaction] = []
    for w in windows:
        signals: dict[str, Signal] = {}
        timing: dict[str, dict[str, float]] = {}
        for s in streams:
            signals[s.modality], timing[s.modality] = s.cut(w, manifest_path, str(bag))
        interactions.append(
            Interaction(
                id=f"{w.object}/{w.behavior}/{w.trial}",
                object=w.object,
                behavior=w.behavior,
                trial=w.trial,
                signals=signals,
                start=(w.start_ns - start_ns) / _NS,
                end=(w.end_ns - start_ns) / _NS,
                metadata={"manifest_line": w.line, "timing": timing},
            )
        )

    modalities = {
        s.modality: ModalitySpec(
            s.modality,
            rate=s.rate,
            channels=s.channels,
            units=s.units,
            description=s.description,
        )
        for s in streams
    }
    info = DatasetInfo(
        name=(bag.stem if bag.is_file() else bag.name) or "rosbag2",
        description=(
            f"{len(interactions)} interactions cut from the ROS 2 bag {bag.name} by "
            f"{manifest_path.name}; "
            f"modalities {', '.join(modalities)}"
        ),
        provenance=f"sensorimotor rosbag2 import of {bag} with manifest {manifest_path}"
        + (f" and objects {objects}" if objects is not None else ""),
        extra={"bag_start_ns": start_ns, "bag_duration_s": (last_ns - start_ns) / _NS, **extra},
    )
    return Dataset.from_interactions(
        interactions, object_list, info=info, modalities=modalities, properties=properties
    )


__all__ = [
    "AUDIO_MSG_DEFINITIONS",
    "DEFAULT_AUDIO_FORMAT",
    "AudioFormat",
    "decode_pcm",
    "load_rosbag2",
    "modality_key",
    "read_names_csv",
]
