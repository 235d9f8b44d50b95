"""The simulation commands: `simulate` (with a fake physics) and `plot interaction`."""

from __future__ import annotations

import functools
import wave
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import pytest

from sensorimotor.cli import main
from sensorimotor.data import DatasetInfo, Interaction, ObjectInfo, Quantity, Signal, open_dataset, write_dataset
from sensorimotor.sim import generate

PNG_SIGNATURE = b"\x89PNG\r\n\x1a\n"
JOINTS = tuple(f"joint{i}" for i in range(1, 8))


@dataclass(frozen=True)
class FakeObject:
    name: str

    def to_object_info(self) -> ObjectInfo:
        return ObjectInfo(self.name, "thing", {"weight": Quantity(100.0, "g")})


@dataclass(frozen=True)
class FakeConfig:
    modalities: tuple[str, ...] = ("torque", "audio")
    audio: bool = True


def fake_catalogue(kind: str, n_objects: int, *, seed: int) -> list[FakeObject]:
    return [FakeObject(f"{kind}_{seed}_{i}") for i in range(n_objects)]


def fake_simulate(obj: FakeObject, behavior: str, trial: int, *, seed: int, config: FakeConfig) -> Interaction:
    rng = np.random.default_rng(seed)
    signals = {"torque": Signal(rng.normal(size=(100, 7)), 500.0, JOINTS, ("N*m",) * 7)}
    return Interaction(f"{obj.name}/{behavior}/{trial}", obj.name, behavior, trial, signals)


@pytest.fixture
def fake_physics(monkeypatch: pytest.MonkeyPatch) -> None:
    real = generate.run_generation
    fake = functools.partial(real, simulate=fake_simulate, catalogue=fake_catalogue, make_config=FakeConfig)
    monkeypatch.setattr(generate, "run_generation", fake)


def test_simulate_writes_resumes_and_refuses(
    tmp_path: Path, fake_physics: None, capsys: pytest.CaptureFixture[str]
) -> None:
    out = tmp_path / "sim"
    argv = ["simulate", "demo", "--out", str(out), "--objects", "2", "--trials", "1", "--seed", "3"]
    assert main(argv) == 0
    captured = capsys.readouterr()
    assert "2 objects x 5 behaviours x 1 trials = 10 interactions" in captured.err
    assert f"wrote {out}: 10 interactions (10 simulated now)" in captured.out
    assert "simulated s per wall s" in captured.out and "per worker" in captured.out
    ds = open_dataset(out)
    assert len(ds) == 10 and ds.info.extra["generation"]["seed"] == 3
    assert main([*argv, "--quiet"]) == 0
    captured = capsys.readouterr()
    assert "10 kept from an earlier run" in captured.out and captured.err == ""
    assert main(["simulate", "demo", "--out", str(out), "--objects", "2", "--trials", "1"]) == 2
    err = capsys.readouterr().err
    assert err.splitlines()[-1].startswith("error: ") and "seed=3 (this run: 0)" in err


def test_simulate_unknown_preset(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    assert main(["simulate", "nope", "--out", str(tmp_path / "x")]) == 2
    err = capsys.readouterr().err
    assert "preset='nope'" in err and "sinapov2011" in err and "ordering32" in err
    assert not (tmp_path / "x").exists()


@pytest.mark.parametrize(
    ("extra", "expected"),
    [
        (["--objects", "0"], "error: --objects 0: expected an integer >= 1"),
        (["--trials", "-2"], "error: --trials -2: expected an integer >= 1"),
        (["--set", "foo=2"], "error: --set foo: preset demo has no option 'foo'; valid keys: control_rate, "),
    ],
)
def test_simulate_checks_its_options_before_it_announces_a_plan(
    tmp_path: Path, capsys: pytest.CaptureFixture[str], extra: list[str], expected: str
) -> None:
    assert main(["simulate", "demo", "--out", str(tmp_path / "x"), *extra]) == 2
    err = capsys.readouterr().err
    # One line, worded as reproduce words it, and no "simulating ... interactions" before it.
    assert err.count("\n") == 1 and err.startswith(expected) and "simulating" not in err
    assert not (tmp_path / "x").exists()


def test_simulate_passes_config_overrides(tmp_path: Path, fake_physics: None) -> None:
    out = tmp_path / "sim"
    assert main(["simulate", "demo", "--out", str(out), "--objects", "1", "--trials", "1", "--set", "audio=false"]) == 0
    assert open_dataset(out).info.extra["generation"]["config_overrides"] == {"audio": False}


# -- plot interaction ------------------------------------------------------------------
@pytest.fixture
def stored(tmp_path: Path) -> Path:
    rng = np.random.default_rng(0)
    rate = 44100
    t = np.arange(int(0.5 * rate)) / rate
    tone = 0.3 * np.sin(2 * np.pi * 1200 * t) * np.exp(-8 * t) + 0.01 * rng.normal(size=t.size)
    pcm = np.round(tone * 32767).astype(np.int16)[:, None]
    torque = np.cumsum(rng.normal(size=(250, 7)), axis=0) * 0.01
    signals = {
        "torque": Signal(torque, 500.0, JOINTS, ("N*m",) * 7),
        "audio": Signal(pcm, rate, ("mic",), ("int16 PCM (full scale 32768)",)),
    }
    its = [
        Interaction("cup_01/drop/1", "cup_01", "drop", 1, signals),
        Interaction("cup_01/lift/1", "cup_01", "lift", 1, {"torque": signals["torque"]}),
    ]
    return write_dataset(
        tmp_path / "ds",
        info=DatasetInfo(name="tiny"),
        objects=[ObjectInfo("cup_01", "cup")],
        interactions=its,
    )


def test_plot_interaction_png_and_wav(stored: Path, tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    png = tmp_path / "fig.png"
    wav = tmp_path / "sound.wav"
    assert main(["plot", "interaction", str(stored), "cup_01/drop/1", "--out", str(png), "--wav", str(wav)]) == 0
    assert png.read_bytes().startswith(PNG_SIGNATURE)
    expected = open_dataset(stored).interaction("cup_01/drop/1").signals["audio"].samples[:, 0]
    with wave.open(str(wav), "rb") as w:
        assert (w.getnchannels(), w.getsampwidth(), w.getframerate()) == (1, 2, 44100)
        frames = np.frombuffer(w.readframes(w.getnframes()), dtype="<i2")
    np.testing.assert_array_equal(frames, expected)
    assert f"wrote {png}" in capsys.readouterr().out


def test_plot_interaction_default_name(
    stored: Path, tmp_path: Path, monkeypatch: pytest.MonkeyPatch, capsys: pytest.CaptureFixture[str]
) -> None:
    monkeypatch.chdir(tmp_path)
    assert main(["plot", "interaction", str(stored), "cup_01/lift/1"]) == 0
    assert (tmp_path / "cup_01_lift_1.png").read_bytes().startswith(PNG_SIGNATURE)
    capsys.readouterr()
    with pytest.raises(SystemExit):
        main(["plot", "interaction", "--help"])
    assert "cup_01_drop_1.png" in " ".join(capsys.readouterr().out.split())  # the help names the rule, as above


def test_plot_interaction_errors(stored: Path, tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    assert main(["plot", "interaction", str(stored), "nope/lift/1", "--out", str(tmp_path / "a.png")]) == 2
    assert "no interaction with id 'nope/lift/1'" in capsys.readouterr().err
    wav = tmp_path / "a.wav"
    assert main(["plot", "interaction", str(stored), "cup_01/lift/1", "--wav", str(wav)]) == 2
    assert "has no 'audio' stream (its streams: torque)" in capsys.readouterr().err
    assert not wav.exists()
