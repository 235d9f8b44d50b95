"""Recording levels of a dataset's audio: peak level per behaviour, clipping and noise floor.

The simulated microphone's gain (``sim.acoustics.FULL_SCALE_PA``) is a fixed gain, set as a
recording engineer sets a preamp for a session: the loudest behaviour must keep headroom. This
script measures what that gain gives on a stored dataset (simulated or imported)::

    python benchmarks/audio_levels.py DATASET [--modality audio] [--csv levels.csv]

It prints, per behaviour, the number of recordings, the 50th/90th/99th percentile and the
maximum of each recording's peak |sample| in dBFS (0 dBFS = int16 full scale, 32768), the
recordings with a clipped sample, the median noise floor (RMS of the first 40 ms, before the
behaviour makes a sound, in LSB) and the median number of bits the peak uses.
"""

from __future__ import annotations

import argparse
import csv
import math
import sys
from pathlib import Path

import numpy as np

from sensorimotor.data import open_dataset

FULL_SCALE = 32768.0
FLOOR_SECONDS = 0.04


def _db(x: float) -> float:
    return 20.0 * math.log10(max(x, 1e-12))


def levels(path: Path, modality: str) -> list[dict[str, object]]:
    """Per-behaviour level statistics of ``modality`` in the dataset at ``path``."""
    ds = open_dataset(path)
    peaks: dict[str, list[float]] = {}
    floors: dict[str, list[float]] = {}
    for record in ds.records:
        if modality not in record.signal_modalities:
            continue
        signal = ds.interaction(record.id).signals[modality]
        x = np.abs(np.asarray(signal.samples, dtype=np.float64))
        peaks.setdefault(record.behavior, []).append(float(x.max(initial=0.0)))
        head = x[: max(1, round(FLOOR_SECONDS * signal.rate))]
        floors.setdefault(record.behavior, []).append(float(np.sqrt(np.mean(head**2))))
    rows: list[dict[str, object]] = []
    for behavior, values in peaks.items():
        p = np.asarray(values)
        q50, q90, q99 = np.percentile(p, [50, 90, 99])
        rows.append(
            {
                "behavior": behavior,
                "recordings": len(p),
                "peak_p50_dbfs": round(_db(q50 / FULL_SCALE), 1),
                "peak_p90_dbfs": round(_db(q90 / FULL_SCALE), 1),
                "peak_p99_dbfs": round(_db(q99 / FULL_SCALE), 1),
                "peak_max_dbfs": round(_db(float(p.max()) / FULL_SCALE), 1),
                "clipped": int((p >= FULL_SCALE - 1).sum()),
                "floor_rms_lsb": round(float(np.median(floors[behavior])), 1),
                "bits_used_p50": round(math.log2(max(q50, 1.0)) + 1, 1),
            }
        )
    return rows


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("dataset", type=Path)
    parser.add_argument("--modality", default="audio")
    parser.add_argument("--csv", type=Path, default=None, help="also write the table as CSV")
    args = parser.parse_args(argv)
    rows = levels(args.dataset, args.modality)
    if not rows:
        print(f"{args.dataset}: no {args.modality!r} recordings", file=sys.stderr)
        return 1
    keys = list(rows[0])
    print("  ".join(keys))
    for row in rows:
        print("  ".join(str(row[k]) for k in keys))
    if args.csv is not None:
        with args.csv.open("w", newline="", encoding="utf-8") as fh:
            writer = csv.DictWriter(fh, fieldnames=keys)
            writer.writeheader()
            writer.writerows(rows)
    return 0


if __name__ == "__main__":
    sys.exit(main())
