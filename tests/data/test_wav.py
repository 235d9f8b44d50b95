"""Reading and writing WAV files (sensorimotor.data.wav), against files written by other tools."""

from __future__ import annotations

import io
import struct
import warnings
import wave
from pathlib import Path

import numpy as np
import pytest
from scipy.io import wavfile

from sensorimotor.data.wav import encode_wav, read_wav, write_wav
from sensorimotor.errors import DataFormatError

RATE = 8000
#: The sub-format GUID's tail of WAVE_FORMAT_EXTENSIBLE (KSDATAFORMAT_SUBTYPE_*).
_GUID_TAIL = b"\x00\x00\x10\x00\x80\x00\x00\xaa\x00\x38\x9b\x71"


def _pcm24_bytes(values: np.ndarray) -> bytes:
    """Little-endian 3-byte samples of integers in [-2**23, 2**23)."""
    return values.astype("<i4").view(np.uint8).reshape(-1, 4)[:, :3].tobytes()


def _stdlib_wav(path: Path, raw: bytes, channels: int, width: int, rate: int = RATE) -> Path:
    with wave.open(str(path), "wb") as w:
        w.setnchannels(channels)
        w.setsampwidth(width)
        w.setframerate(rate)
        w.writeframes(raw)
    return path


def _extensible_wav(path: Path, raw: bytes, channels: int, bits: int, tag: int) -> Path:
    """A WAVE_FORMAT_EXTENSIBLE file, as DAWs write 24-bit and multichannel audio."""
    block = channels * bits // 8
    fmt = struct.pack("<HHIIHH", 0xFFFE, channels, RATE, RATE * block, block, bits)
    fmt += struct.pack("<HHI", 22, bits, 0) + struct.pack("<I", tag) + _GUID_TAIL
    body = b"WAVE" + b"fmt " + struct.pack("<I", len(fmt)) + fmt + b"data" + struct.pack("<I", len(raw)) + raw
    path.write_bytes(b"RIFF" + struct.pack("<I", len(body)) + body)
    return path


@pytest.mark.parametrize("dtype", [np.float32, np.float64])
def test_reads_float_wav(tmp_path: Path, dtype: type) -> None:
    x = np.array([[0.0, -1.0], [0.25, 0.5], [1.0, -0.125]], dtype=dtype)
    wavfile.write(tmp_path / "f.wav", RATE, x)
    audio = read_wav(tmp_path / "f.wav")
    assert audio.encoding == "float" and audio.bits == 8 * np.dtype(dtype).itemsize
    assert audio.rate == RATE and audio.samples.dtype == np.float32
    np.testing.assert_array_equal(audio.samples, x.astype(np.float32))


def test_reads_float_wav_beyond_full_scale_unclipped(tmp_path: Path) -> None:
    wavfile.write(tmp_path / "f.wav", RATE, np.array([1.5, -2.0], dtype=np.float32))
    np.testing.assert_array_equal(read_wav(tmp_path / "f.wav").samples[:, 0], [1.5, -2.0])


def test_reads_24_bit_pcm(tmp_path: Path) -> None:
    values = np.array([-(1 << 23), -1, 0, 1, (1 << 23) - 1, 1 << 22])
    audio = read_wav(_stdlib_wav(tmp_path / "p.wav", _pcm24_bytes(values), channels=1, width=3))
    assert (audio.bits, audio.encoding, audio.samples.shape) == (24, "PCM", (6, 1))
    np.testing.assert_array_equal(audio.samples[:, 0], (values / float(1 << 23)).astype(np.float32))


def test_reads_24_bit_and_float_in_an_extensible_header(tmp_path: Path) -> None:
    values = np.array([[-(1 << 23), 5], [1 << 22, -(1 << 21)]])
    audio = read_wav(_extensible_wav(tmp_path / "e24.wav", _pcm24_bytes(values), 2, 24, tag=1))
    assert (audio.bits, audio.encoding) == (24, "PCM")
    np.testing.assert_array_equal(audio.samples, (values / float(1 << 23)).astype(np.float32))
    floats = np.array([0.5, -0.75], dtype="<f4")
    audio = read_wav(_extensible_wav(tmp_path / "ef.wav", floats.tobytes(), 1, 32, tag=3))
    assert (audio.bits, audio.encoding) == (32, "float")
    np.testing.assert_array_equal(audio.samples[:, 0], floats)


def test_reads_8_16_32_bit_pcm(tmp_path: Path) -> None:
    for width, values in ((1, [-128, 0, 127]), (2, [-32768, 1, 32767]), (4, [-(1 << 31), 1 << 30, 0])):
        arr = np.array(values)
        raw = (arr + 128).astype(np.uint8).tobytes() if width == 1 else arr.astype(f"<i{width}").tobytes()
        audio = read_wav(_stdlib_wav(tmp_path / f"w{width}.wav", raw, channels=1, width=width))
        assert audio.bits == 8 * width
        expected = (arr / float(1 << (8 * width - 1))).astype(np.float32)
        np.testing.assert_array_equal(audio.samples[:, 0], expected)


def test_write_wav_bytes_are_the_stdlib_writer_s(tmp_path: Path) -> None:
    # The shipped example WAVs and the simulator's files were written by the stdlib's wave
    # module: the same samples must give the same bytes.
    cases = (np.array([0.1, -0.5, 1.2, -3.0]), np.array([[1, -2], [40000, -40000]]), np.arange(9, dtype=np.int16))
    for samples in cases:
        x = samples[:, None] if samples.ndim == 1 else samples
        if x.dtype.kind == "f":
            x = np.round(np.clip(x, -1.0, 1.0) * 32767.0)
        pcm = np.clip(x, -32768, 32767).astype("<i2")
        buf = io.BytesIO()
        with wave.open(buf, "wb") as w:
            w.setnchannels(pcm.shape[1])
            w.setsampwidth(2)
            w.setframerate(RATE)
            w.writeframes(pcm.tobytes())
        assert encode_wav(samples, RATE + 0.2) == buf.getvalue()
    write_wav(tmp_path / "sub" / "x.wav", np.array([0.5, -0.5]), RATE)
    audio = read_wav(tmp_path / "sub" / "x.wav")
    np.testing.assert_array_equal(audio.samples[:, 0], np.float32([16384 / 32768, -16384 / 32768]))


def test_write_wav_refuses_a_rate_below_1_hz() -> None:
    with pytest.raises(ValueError, match="at least 1 Hz"):
        encode_wav(np.zeros(4), 0.4)


def _error(path: Path) -> DataFormatError:
    with pytest.raises(DataFormatError) as info:
        read_wav(path)
    err = info.value
    assert str(path) in str(err) and "\n" not in str(err)
    return err


def test_bad_files_are_one_line_naming_the_file(tmp_path: Path) -> None:
    good = encode_wav(np.arange(100, dtype=np.int16), RATE)
    cases = {
        "truncated.wav": (good[:-51], "data", "expected 100 frames as the header says, found 74"),
        "empty.wav": (b"", "header", "expected a PCM or float WAV file"),
        "riff-only.wav": (b"RIFF\x10\x00\x00\x00WAVE", "header", "expected a PCM or float WAV file"),
        "text.wav": (b"not a wav file at all, just text", "header", "expected a PCM or float WAV file"),
        "no-frames.wav": (encode_wav(np.zeros(0, np.int16), RATE), "data", "expected at least one audio frame"),
        "zero-hz.wav": (good[:24] + b"\x00" * 4 + good[28:], "header", "expected a positive sample rate, found 0 Hz"),
        "alaw.wav": (good[:20] + b"\x06\x00" + good[22:], "header", "Unknown wave file format: ALAW"),
    }
    for name, (content, where, expected) in cases.items():
        (tmp_path / name).write_bytes(content)
        err = _error(tmp_path / name)
        assert err.where == where and expected in err.expected, (name, str(err))


def test_a_directory_is_one_line(tmp_path: Path) -> None:
    (tmp_path / "d.wav").mkdir()
    assert "expected a readable file" in _error(tmp_path / "d.wav").expected


def test_unknown_chunks_are_skipped_quietly(tmp_path: Path) -> None:
    good = encode_wav(np.array([1, 2, 3], dtype=np.int16), RATE)
    extra = b"abcd" + struct.pack("<I", 3) + b"xyz\x00"  # an odd-sized chunk, padded
    body = good[8:36] + extra + good[36:]
    (tmp_path / "x.wav").write_bytes(b"RIFF" + struct.pack("<I", len(body)) + body)
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        audio = read_wav(tmp_path / "x.wav")
    np.testing.assert_array_equal(audio.samples[:, 0], np.float32([1, 2, 3]) / 32768)


@pytest.mark.parametrize("dtype", [np.uint8, np.int16, np.int32, np.int64, np.float32, np.float64])
@pytest.mark.parametrize("channels", [1, 3])
def test_samples_are_read_from_the_bytes_not_through_numpy_fromfile(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch, dtype: type, channels: int
) -> None:
    # numpy.fromfile on a file object turned a Ctrl-C into "TypeError: expected str, bytes or
    # os.PathLike object, not BytesIO" (once in about 70 tries): the bytes in memory are decoded
    # with numpy.frombuffer instead, to the same values as scipy's reader.
    rng = np.random.default_rng(0)
    info = np.iinfo(dtype) if np.dtype(dtype).kind in "iu" else None
    values = (rng.integers(info.min, info.max, size=(50, channels), endpoint=True, dtype=dtype) if info
              else rng.uniform(-1, 1, size=(50, channels)).astype(dtype))  # fmt: skip
    path = tmp_path / "a.wav"
    wavfile.write(path, RATE, values)
    rate, expected = wavfile.read(path)

    def refuse(*args: object, **kwargs: object) -> None:
        raise AssertionError("numpy.fromfile was called")

    monkeypatch.setattr(np, "fromfile", refuse)
    audio = read_wav(path)
    assert audio.rate == rate and audio.samples.dtype == np.float32
    reference = expected.reshape(50, channels)
    scale = 1.0 if info is None else float(1 << (8 * np.dtype(dtype).itemsize - 1))
    centred = reference.astype(np.float64) - (128 if dtype is np.uint8 else 0)
    np.testing.assert_array_equal(audio.samples, (centred / scale).astype(np.float32))
