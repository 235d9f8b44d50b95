"""WAV files: the one place that reads and writes them, on :mod:`scipy.io.wavfile`.

:func:`read_wav` reads integer PCM of any width scipy reads (8, 16, 24, 32 and 64-bit, also
in a WAVE_FORMAT_EXTENSIBLE header, little or big-endian) and 32 or 64-bit IEEE float, as
float32 in [-1, 1]. :func:`write_wav` writes 16-bit PCM, the format a person can listen to
anywhere.

scipy decodes the samples. Before it does, this module reads the header's few fields itself
(:func:`_read_header`): scipy does not return the bit depth (24-bit data comes back as int32)
nor the frame count the header promises, and it refuses a 0 Hz file with a message about
the byte rate; the checks on those fields say what is wrong in the words of this package.
"""

from __future__ import annotations

import io
import struct
import warnings
from dataclasses import dataclass
from os import PathLike
from pathlib import Path
from typing import Literal

import numpy as np
from scipy.io import wavfile

from sensorimotor.data.store import atomic_write_bytes
from sensorimotor.errors import DataFormatError

#: The ``wFormatTag`` of IEEE float samples (integer PCM is 1, extensible 0xFFFE).
_FORMAT_FLOAT = 3
_FORMAT_EXTENSIBLE = 0xFFFE
#: Where the real format tag sits in an extensible fmt chunk: the sub-format GUID's first bytes.
_EXTENSIBLE_TAG_OFFSET = 24


@dataclass(frozen=True)
class WavAudio:
    """The contents of a WAV file.

    Attributes
    ----------
    samples : ndarray of shape (n_frames, n_channels), float32
        Integer samples divided by their full scale (8-bit, which is unsigned, first
        centred); float samples as stored (not clipped).
    rate : float
        The header's frame rate in Hz.
    bits : int
        Bits per sample, as the header says.
    encoding : {"PCM", "float"}
        Integer PCM or IEEE float samples.
    """

    samples: np.ndarray
    rate: float
    bits: int
    encoding: Literal["PCM", "float"]


@dataclass(frozen=True)
class _Header:
    """The fields of a WAV header that :func:`read_wav` checks before decoding."""

    format_tag: int  # the real one, looked up through an extensible header
    rate: int
    block_align: int  # bytes per frame
    bits: int
    data_frames: int  # as the data chunk's size says
    frames_present: int  # whole frames in the file after the data chunk's header
    data_offset: int = 0  # where the data chunk's samples start
    byte_order: Literal["<", ">"] = "<"  # RIFF: little-endian; RIFX: big-endian


def _read_header(raw: bytes) -> _Header | None:
    """The fmt and data chunks' fields, or ``None`` where they cannot be found.

    ``None`` leaves the file to scipy, whose error then says what is wrong with it.
    """
    orders: dict[bytes, Literal["<", ">"]] = {b"RIFF": "<", b"RIFX": ">"}
    order = orders.get(raw[:4])
    if order is None or raw[8:12] != b"WAVE":
        return None
    fmt: tuple[int, ...] | None = None
    at = 12
    try:
        while at + 8 <= len(raw):
            chunk, size = raw[at : at + 4], struct.unpack_from(order + "I", raw, at + 4)[0]
            if chunk == b"fmt ":
                if size < 16:  # too short to hold the fields: scipy says so
                    return None
                fmt = struct.unpack_from(order + "HHIIHH", raw, at + 8)
                if fmt[0] == _FORMAT_EXTENSIBLE and size >= _EXTENSIBLE_TAG_OFFSET + 2:
                    tag = struct.unpack_from(order + "H", raw, at + 8 + _EXTENSIBLE_TAG_OFFSET)[0]
                    fmt = (tag, *fmt[1:])
            elif chunk == b"data" and fmt is not None:
                tag, _, rate, _, block_align, bits = fmt
                if block_align < 1:
                    return None
                present = (len(raw) - at - 8) // block_align
                return _Header(tag, rate, block_align, bits, size // block_align, present, at + 8, order)
            at += 8 + size + (size & 1)  # chunks are padded to an even size
    except struct.error:  # a chunk cut short: scipy reports it
        return None
    return None


def _check_header(path: Path, header: _Header) -> None:
    """One-line errors for a header whose rate, frame count or data are unusable."""
    if header.rate < 1:
        # Checked here: a 0 Hz file taken as its modality's reference would get the next,
        # valid file blamed for a rate mismatch.
        raise DataFormatError(path, "header", f"expected a positive sample rate, found {header.rate} Hz")
    if header.frames_present < header.data_frames:
        raise DataFormatError(
            path,
            "data",
            f"expected {header.data_frames} frames as the header says, found {header.frames_present} (truncated file)",
        )
    if header.data_frames == 0:
        raise DataFormatError(path, "data", "expected at least one audio frame, found none")


#: The sample types :func:`_samples` decodes itself: (format tag, bits) -> numpy type code.
_PLAIN_TYPES = {(1, 8): "u1", (1, 16): "i2", (1, 32): "i4", (1, 64): "i8", (_FORMAT_FLOAT, 32): "f4",
                (_FORMAT_FLOAT, 64): "f8"}  # fmt: skip


def _samples(raw: bytes, header: _Header) -> tuple[int, np.ndarray] | None:
    """``(rate, samples)`` straight from the bytes (``np.frombuffer``), or None for scipy to decode.

    scipy's reader goes through ``numpy.fromfile`` on a file object, which a Ctrl-C at the
    wrong moment turns into an unrelated ``TypeError``; reading the bytes already in memory
    cannot be interrupted that way. Other sample types (24-bit, odd layouts) go to scipy.
    """
    code = _PLAIN_TYPES.get((header.format_tag, header.bits))
    width = header.bits // 8
    if code is None or header.block_align % width:
        return None
    channels = header.block_align // width
    dtype = np.dtype(code).newbyteorder(header.byte_order) if width > 1 else np.dtype(code)
    data = np.frombuffer(raw, dtype=dtype, count=header.data_frames * channels, offset=header.data_offset)
    return header.rate, data.reshape(header.data_frames, channels).astype(dtype.newbyteorder("="))


def _to_float32(data: np.ndarray) -> np.ndarray:
    """Samples as float32 in [-1, 1]: integers divided by their type's full scale.

    scipy returns integer PCM left-justified in its container (24-bit as int32 times 256),
    so the container's full scale is right for every bit depth, and exact: the scale is a
    power of two.
    """
    if data.dtype.kind == "f":
        return data.astype(np.float32)
    if data.dtype == np.uint8:  # 8-bit WAV is unsigned, centred on 128
        return ((data.astype(np.int32) - 128) / 128.0).astype(np.float32)
    scale = float(1 << (8 * data.dtype.itemsize - 1))
    return (data.astype(np.float64) / scale).astype(np.float32)


def read_wav(path: str | PathLike[str]) -> WavAudio:
    """Read a WAV file's samples as float32 in [-1, 1].

    Parameters
    ----------
    path : path-like
        An uncompressed WAV file: integer PCM (8, 16, 24, 32 or 64-bit) or IEEE float (32
        or 64-bit), mono or multichannel.

    Returns
    -------
    WavAudio
        Samples of shape (n_frames, n_channels), rate, bits per sample and encoding.

    Raises
    ------
    DataFormatError
        One line naming the file: it cannot be read, is not a WAV file of those formats, has
        a rate below 1 Hz, holds fewer frames than its header says, or none.
    """
    path = Path(path)
    try:
        raw = path.read_bytes()
    except OSError as exc:
        raise DataFormatError(path, None, f"expected a readable file ({exc.strerror})") from None
    header = _read_header(raw)
    if header is not None:
        _check_header(path, header)
    plain = None if header is None else _samples(raw, header)
    try:
        with warnings.catch_warnings():
            # Unknown chunks (metadata some tools add) are skipped, as they should be.
            warnings.simplefilter("ignore", wavfile.WavFileWarning)
            rate, data = plain if plain is not None else wavfile.read(io.BytesIO(raw))
    except (ValueError, struct.error, EOFError) as exc:
        reason = " ".join(str(exc).split()) or "truncated header"
        raise DataFormatError(path, "header", f"expected a PCM or float WAV file ({reason})") from None
    data = data[:, None] if data.ndim == 1 else data
    if data.shape[0] == 0:  # where the header could not be read before, scipy's view
        raise DataFormatError(path, "data", "expected at least one audio frame, found none")
    bits = header.bits if header is not None else 8 * data.dtype.itemsize
    encoding: Literal["PCM", "float"] = "float" if data.dtype.kind == "f" else "PCM"
    return WavAudio(_to_float32(data), float(rate), bits, encoding)


def encode_wav(samples: np.ndarray, rate: float) -> bytes:
    """The bytes of a 16-bit PCM WAV file holding ``samples``.

    Parameters
    ----------
    samples : ndarray of shape (n,) or (n, n_channels)
        Integer samples are written as int16 (clipped); floats are taken in [-1, 1]
        (clipped, then scaled by 32767 and rounded).
    rate : float
        Sample rate in Hz (rounded to an integer).

    Returns
    -------
    bytes
        A canonical 44-byte header (RIFF, fmt, data) and the samples.

    Raises
    ------
    ValueError
        If ``rate`` rounds to less than 1 Hz.
    """
    x = np.asarray(samples)
    if x.ndim == 1:
        x = x[:, None]
    if not np.issubdtype(x.dtype, np.integer):
        x = np.round(np.clip(x, -1.0, 1.0) * 32767.0)
    pcm = np.clip(x, -32768, 32767).astype("<i2")
    if round(rate) < 1:
        raise ValueError(f"rate must be at least 1 Hz, got {rate!r}")
    buf = io.BytesIO()
    wavfile.write(buf, round(rate), pcm)
    return buf.getvalue()


def write_wav(path: str | PathLike[str], samples: np.ndarray, rate: float) -> None:
    """Write samples as 16-bit PCM WAV, atomically (temporary file, then rename).

    Parameters
    ----------
    path : path-like
        Destination file.
    samples : ndarray of shape (n,) or (n, n_channels)
        Integer samples are written as int16 (clipped); floats are taken in [-1, 1].
    rate : float
        Sample rate in Hz (rounded to an integer).
    """
    atomic_write_bytes(Path(path), encode_wav(samples, rate))


__all__ = ["WavAudio", "encode_wav", "read_wav", "write_wav"]
