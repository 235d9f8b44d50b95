"""Write the shipped example datasets (``features-csv/`` and ``csv-wav/``) deterministically.

Run ``python -m sensorimotor.data.examples.make_examples [DEST]`` to regenerate them
(DEST defaults to this package's folder). The same seed always gives the same bytes, so
a test can check that the shipped files are what this script writes.

The data are synthetic: 4 objects in 2 categories, 2 behaviours, 3 trials each. An
object's weight sets the level of its torques and haptic features; its material sets the
pitch and decay of its sound, so both object and category are learnable.
"""

from __future__ import annotations

import sys
from pathlib import Path

import numpy as np

from sensorimotor.data.wav import write_wav

SEED = 20240601
BEHAVIORS = ("press", "shake")
TRIALS = (1, 2, 3)
#: name, category, weight in g, height in cm, material, words
OBJECTS = (
    ("red_cup", "cup", 120.0, 9.5, "plastic", ("red", "cup", "light")),
    ("blue_cup", "cup", 310.0, 11.0, "ceramic", ("blue", "cup", "heavy")),
    ("small_ball", "ball", 45.0, 6.0, "rubber", ("small", "ball", "soft")),
    ("large_ball", "ball", 210.0, 14.0, "rubber", ("large", "ball", "soft")),
)
#: Base frequency (Hz) and decay time (s) of each material's sound.
MATERIAL_SOUND = {"plastic": (900.0, 0.05), "ceramic": (1600.0, 0.12), "rubber": (300.0, 0.03)}
TORQUE_RATE = 100
TORQUE_SECONDS = 1.0
TORQUE_JOINTS = ("shoulder", "elbow", "wrist")
AUDIO_RATE = 8000
AUDIO_SECONDS = 0.25
HAPTIC_BINS = 6
AUDIO_BANDS = 8


def _objects_csv() -> str:
    lines = ["name,category,weight[g],height[cm],material,words"]
    for name, category, weight, height, material, words in OBJECTS:
        lines.append(f"{name},{category},{weight:g},{height:g},{material},{';'.join(words)}")
    return "\n".join(lines) + "\n"


def _torque(rng: np.random.Generator, weight: float, behavior: str) -> np.ndarray:
    """Joint torques of shape (n_timepoints, 3) in N*m."""
    t = np.arange(int(TORQUE_RATE * TORQUE_SECONDS)) / TORQUE_RATE
    load = weight / 1000.0 * 9.81 * 0.3
    if behavior == "press":
        shape = np.clip(np.sin(np.pi * t), 0.0, None)[:, None]
    else:
        shape = (0.5 + 0.5 * np.sin(2 * np.pi * 4 * t))[:, None]
    gains = np.array([1.0, 0.6, 0.25])
    return load * shape * gains + 0.01 * rng.standard_normal((t.size, len(TORQUE_JOINTS)))


def _audio(rng: np.random.Generator, material: str, behavior: str) -> np.ndarray:
    """Mono audio of shape (n_frames,) in [-1, 1]."""
    freq, decay = MATERIAL_SOUND[material]
    t = np.arange(int(AUDIO_RATE * AUDIO_SECONDS)) / AUDIO_RATE
    onsets = (0.02,) if behavior == "press" else (0.02, 0.09, 0.16)
    x = np.zeros_like(t)
    for onset in onsets:
        dt = np.clip(t - onset, 0.0, None)
        x += (t >= onset) * np.exp(-dt / decay) * np.sin(2 * np.pi * freq * dt)
    x += 0.02 * rng.standard_normal(t.size)
    return 0.8 * x / np.abs(x).max()


def _haptic_features(torque: np.ndarray) -> np.ndarray:
    """Mean torque of the first joint in equal time bins."""
    return np.array([b.mean() for b in np.array_split(torque[:, 0], HAPTIC_BINS)])


def _audio_features(audio: np.ndarray) -> np.ndarray:
    """Log energy in equal-width frequency bands."""
    power = np.abs(np.fft.rfft(audio)) ** 2
    return np.log10(np.array([b.sum() for b in np.array_split(power, AUDIO_BANDS)]) + 1e-9)


def _table(header: list[str], rows: list[list[str]]) -> str:
    return "\n".join(",".join(r) for r in [header, *rows]) + "\n"


def write_examples(dest: Path) -> None:
    """Write ``features-csv/`` and ``csv-wav/`` under ``dest`` (same bytes on every run)."""
    rng = np.random.default_rng(SEED)
    feat_dir = dest / "features-csv"
    rec_dir = dest / "csv-wav"
    for d in (feat_dir, rec_dir / "torque", rec_dir / "audio"):
        d.mkdir(parents=True, exist_ok=True)
    objects_csv = _objects_csv()
    (feat_dir / "objects.csv").write_text(objects_csv, encoding="utf-8", newline="\n")
    (rec_dir / "objects.csv").write_text(objects_csv, encoding="utf-8", newline="\n")

    features: dict[tuple[str, str], list[list[str]]] = {}
    manifest: list[list[str]] = []
    clock = 0.0  # the trials as cut from one long session, 2 s apart
    for behavior in BEHAVIORS:
        for name, _, weight, _, material, _ in OBJECTS:
            for trial in TRIALS:
                stem = f"{name}_{behavior}_{trial}"
                torque = _torque(rng, weight, behavior)
                audio = _audio(rng, material, behavior)
                times = np.arange(torque.shape[0]) / TORQUE_RATE
                rows = [[f"{t:.2f}", *(f"{v:.4f}" for v in row)] for t, row in zip(times, torque, strict=True)]
                header = ["time", *(f"{j}[N*m]" for j in TORQUE_JOINTS)]
                (rec_dir / "torque" / f"{stem}.csv").write_text(_table(header, rows), encoding="utf-8", newline="\n")
                write_wav(rec_dir / "audio" / f"{stem}.wav", audio, AUDIO_RATE)
                manifest.append(
                    [
                        name,
                        behavior,
                        str(trial),
                        f"{clock:.2f}",
                        f"{clock + TORQUE_SECONDS:.2f}",
                        f"torque/{stem}.csv",
                        f"audio/{stem}.wav",
                    ]
                )
                clock += 2.0
                for modality, vector in (
                    ("haptic", _haptic_features(torque)),
                    ("audio", _audio_features(audio)),
                ):
                    features.setdefault((behavior, modality), []).append(
                        [name, str(trial), *(f"{v:.4f}" for v in vector)]
                    )
    manifest_header = ["object", "behavior", "trial", "start", "end", "torque", "audio"]
    (rec_dir / "manifest.csv").write_text(_table(manifest_header, manifest), encoding="utf-8", newline="\n")
    names = {
        "haptic": [f"torque_bin{i}" for i in range(1, HAPTIC_BINS + 1)],
        "audio": [f"band{i}" for i in range(1, AUDIO_BANDS + 1)],
    }
    for (behavior, modality), rows in features.items():
        text = _table(["object", "trial", *names[modality]], rows)
        (feat_dir / f"{behavior}_{modality}.csv").write_text(text, encoding="utf-8", newline="\n")


def main(argv: list[str] | None = None) -> int:
    args = sys.argv[1:] if argv is None else argv
    dest = Path(args[0]) if args else Path(__file__).resolve().parent
    write_examples(dest)
    print(f"wrote example datasets under {dest}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
