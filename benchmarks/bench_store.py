"""How the store scales: write, read every signal, validate, and ``reproduce recognition --quick`` at N interactions.

Each size gets a synthetic stream dataset of realistic shape: 7 joint torques at 500 Hz
(float64) and one audio channel at 44.1 kHz (int16), ``--seconds`` long (3 s: about 350 KB
per interaction), of 10 objects and 5 behaviours (the sizes differ in trials). It is written
as ``simulate`` writes, through a ``DatasetWriter`` that commits every 10 interactions.
Measured per size, in the same run:

- write: MB/s of sample bytes, bytes on disk, file-system entries;
- read: every signal read once (``Dataset.context(..., kind="streams")`` for each context), MB/s;
- validate: ``validate_dataset``, MB/s;
- recognition: ``sensorimotor reproduce recognition --quick --set target=object --workers 1``,
  wall time and peak memory (the largest RSS of the command's processes);
- the machine's own disk: ``dd`` writing and reading a file of the same size (direct I/O
  where the file system allows it), so the MB/s above have a peer measured beside them.

Each cost's growth exponent k (cost ~ N^k) is fitted by least squares on log-log axes over
the sizes. Run::

    python benchmarks/bench_store.py --sizes 500 2000 8000 --json store.json

``--smoke`` runs two tiny sizes without recognition (the CI smoke test).
"""

from __future__ import annotations

import argparse
import json
import math
import os
import shutil
import subprocess
import sys
import tempfile
import time
from pathlib import Path
from typing import Any

import numpy as np

JOINTS = tuple(f"joint{i}" for i in range(1, 8))
TORQUE_RATE, AUDIO_RATE = 500.0, 44100.0
#: As ``simulate`` commits.
COMMIT_EVERY = 10


#: Objects (the classes recognised) at every size: the sizes differ in trials, so that the
#: recognition's growth is the store's and the data's, not that of more classes.
N_OBJECTS = 10


def layout(n: int) -> tuple[int, int, int]:
    """(objects, behaviours, trials) with objects x behaviours x trials = ``n`` (trials rounded down)."""
    objects, behaviors = (N_OBJECTS, 5) if n >= 100 else (2, 2)
    return objects, behaviors, max(2, n // (objects * behaviors))


def write(root: Path, n: int, seconds: float, seed: int) -> tuple[float, int]:
    """Write the dataset of ``n`` interactions; (seconds, sample bytes written)."""
    from sensorimotor.data import DatasetInfo, DatasetWriter, Interaction, ObjectInfo, Signal
    from sensorimotor.data.store import create_dataset

    n_objects, n_behaviors, n_trials = layout(n)
    objects = [ObjectInfo(f"o{i}", f"c{i % 4}") for i in range(n_objects)]
    behaviors = [f"b{j}" for j in range(n_behaviors)]
    rng = np.random.default_rng(seed)
    n_t, n_a = int(seconds * TORQUE_RATE), int(seconds * AUDIO_RATE)
    written = 0
    t0 = time.perf_counter()
    create_dataset(root, info=DatasetInfo(name=f"bench-store-{n}"), behaviors=behaviors)
    with DatasetWriter(root, commit_every=COMMIT_EVERY) as w:
        w.add_objects(objects)
        for k, o in enumerate(objects):
            for j, b in enumerate(behaviors):
                for t in range(1, n_trials + 1):
                    torque = rng.normal(k + j, 1.0, size=(n_t, 7))
                    audio = rng.integers(-3000, 3000, size=(n_a, 1), dtype=np.int16)
                    signals = {
                        "torque": Signal(torque, TORQUE_RATE, JOINTS, ("N*m",) * 7),
                        "audio": Signal(audio, AUDIO_RATE, ("mic",), ("1",)),
                    }
                    w.add(Interaction(f"{o.name}/{b}/{t}", o.name, b, t, signals=signals))
                    written += torque.nbytes + audio.nbytes
    return time.perf_counter() - t0, written


def disk_usage(root: Path) -> tuple[int, int]:
    """(bytes on disk, file-system entries) under ``root``."""
    size = entries = 0
    for dirpath, dirs, files in os.walk(root):
        entries += len(dirs) + len(files)
        for f in files:
            size += os.lstat(os.path.join(dirpath, f)).st_blocks * 512
    return size, entries


def read_all(root: Path) -> tuple[float, int]:
    """Read every signal once; (seconds, sample bytes read)."""
    from sensorimotor.data.store import open_dataset

    t0 = time.perf_counter()
    ds = open_dataset(root)
    read = 0
    for b, m in ds.contexts():
        read += sum(s.nbytes for s in ds.context(b, m, kind="streams").streams or [])
    return time.perf_counter() - t0, read


def validate(root: Path) -> float:
    from sensorimotor.data.integrity import validate_dataset

    t0 = time.perf_counter()
    report = validate_dataset(root)
    if not report.ok:
        raise SystemExit(f"{root}: the dataset just written does not validate: {report.problems[:3]}")
    return time.perf_counter() - t0


def recognition(root: Path, out: Path) -> tuple[float, float]:
    """``reproduce recognition --quick`` in a process of its own; (seconds, peak RSS in MB)."""
    cmd = [sys.executable, "-m", "sensorimotor", "--quiet", "reproduce", "recognition", "--quick", "--data", str(root),
           "--out", str(out), "--set", "target=object", "--workers", "1"]  # fmt: skip
    # The wrapper's children are the command and what it starts: their largest RSS is the peak.
    wrapper = (
        "import resource, subprocess, sys, time; t = time.perf_counter(); "
        "r = subprocess.run(sys.argv[1:]); s = time.perf_counter() - t; "
        "print(s, resource.getrusage(resource.RUSAGE_CHILDREN).ru_maxrss); sys.exit(r.returncode)"
    )
    run = subprocess.run([sys.executable, "-c", wrapper, *cmd], capture_output=True, text=True, check=False)
    if run.returncode != 0:
        raise SystemExit(f"recognition failed on {root}: {run.stderr.strip()[-500:]}")
    seconds, kb = run.stdout.split()[-2:]
    return float(seconds), int(kb) / 1024


def dd(path: Path, n_bytes: int) -> tuple[float, float]:
    """MB/s of ``dd`` writing then reading ``n_bytes`` at ``path`` (direct I/O where allowed)."""
    count = max(1, math.ceil(n_bytes / (1 << 20)))

    def timed(args: list[str]) -> float | None:
        t0 = time.perf_counter()
        argv = ["dd", *args, "bs=1M", f"count={count}", "status=none"]
        ok = subprocess.run(argv, capture_output=True, check=False).returncode == 0
        return time.perf_counter() - t0 if ok else None

    w = timed(["if=/dev/zero", f"of={path}", "oflag=direct"]) or timed(["if=/dev/zero", f"of={path}", "conv=fsync"])
    r = timed([f"if={path}", "of=/dev/null", "iflag=direct"]) or timed([f"if={path}", "of=/dev/null"])
    path.unlink(missing_ok=True)
    mb = count * (1 << 20) / 1e6
    return (mb / w if w else math.nan), (mb / r if r else math.nan)


def exponent(sizes: list[int], costs: list[float]) -> float:
    """k of cost ~ N^k, least squares on log-log axes (NaN with fewer than two sizes)."""
    pts = [(math.log(n), math.log(c)) for n, c in zip(sizes, costs, strict=True) if c > 0]
    if len(pts) < 2:
        return math.nan
    x, y = np.array(pts).T
    return float(np.polyfit(x, y, 1)[0])


def measure(n: int, work: Path, *, seconds: float, with_recognition: bool, seed: int) -> dict[str, Any]:
    root = work / f"ds{n}"
    w_s, w_bytes = write(root, n, seconds, seed)
    on_disk, entries = disk_usage(root)
    r_s, r_bytes = read_all(root)
    v_s = validate(root)
    row: dict[str, Any] = {
        "n": n,
        "sample_mb": w_bytes / 1e6,
        "write_s": w_s,
        "write_mb_s": w_bytes / 1e6 / w_s,
        "on_disk_mb": on_disk / 1e6,
        "entries": entries,
        "entries_per_100": 100 * entries / n,
        "read_s": r_s,
        "read_mb_s": r_bytes / 1e6 / r_s,
        "validate_s": v_s,
        "validate_mb_s": w_bytes / 1e6 / v_s,
    }
    row["dd_write_mb_s"], row["dd_read_mb_s"] = dd(work / "dd.bin", on_disk)
    if with_recognition:
        row["recognition_s"], row["recognition_peak_mb"] = recognition(root, work / f"run{n}")
    shutil.rmtree(root)
    return row


COLUMNS = [
    ("n", "interactions", "{:d}"),
    ("write_mb_s", "write MB/s", "{:.1f}"),
    ("dd_write_mb_s", "dd write MB/s", "{:.0f}"),
    ("read_mb_s", "read MB/s", "{:.1f}"),
    ("dd_read_mb_s", "dd read MB/s", "{:.0f}"),
    ("on_disk_mb", "on disk MB", "{:.1f}"),
    ("entries", "entries", "{:d}"),
    ("validate_s", "validate s", "{:.2f}"),
    ("recognition_s", "recognition s", "{:.1f}"),
    ("recognition_peak_mb", "recognition peak MB", "{:.0f}"),
]


def table(rows: list[dict[str, Any]]) -> str:
    cols = [c for c in COLUMNS if any(c[0] in r for r in rows)]
    lines = ["| " + " | ".join(h for _, h, _ in cols) + " |", "|" + "---|" * len(cols)]
    for r in rows:
        lines.append("| " + " | ".join(f.format(r[k]) if k in r else "" for k, _, f in cols) + " |")
    return "\n".join(lines)


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--sizes", type=int, nargs="+", default=[500, 2000, 8000], help="numbers of interactions")
    p.add_argument("--seconds", type=float, default=3.0, help="length of each interaction's streams")
    p.add_argument("--no-recognition", action="store_true", help="leave out reproduce recognition")
    p.add_argument("--work", type=Path, help="where the datasets are written (default: a temporary directory)")
    p.add_argument("--json", type=Path, help="also write every measurement and the exponents as JSON")
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--smoke", action="store_true", help="two tiny sizes, short streams, no recognition (CI)")
    args = p.parse_args(argv)
    if args.smoke:
        args.sizes, args.seconds, args.no_recognition = [8, 16], 0.2, True
    work_dir = Path(tempfile.mkdtemp(prefix="bench-store-", dir=args.work))
    rows = []
    try:
        for n in args.sizes:
            recognise = not args.no_recognition
            rows.append(measure(n, work_dir, seconds=args.seconds, with_recognition=recognise, seed=args.seed))
            print(f"N={n}: " + json.dumps({k: round(v, 3) if isinstance(v, float) else v for k, v in rows[-1].items()}),
                  flush=True)  # fmt: skip
            if args.json:  # after every size: a run stopped early keeps what it measured
                write_json(args.json, rows)
    finally:
        shutil.rmtree(work_dir, ignore_errors=True)
    print()
    print(table(rows))
    print()
    print("growth exponents (cost ~ N^k): " + ", ".join(f"{c} {k:.2f}" for c, k in exponents_of(rows).items()))
    return 0


COSTS = ("write_s", "read_s", "validate_s", "on_disk_mb", "entries", "recognition_s", "recognition_peak_mb")


def exponents_of(rows: list[dict[str, Any]]) -> dict[str, float]:
    sizes = [r["n"] for r in rows]
    return {c: exponent(sizes, [r[c] for r in rows]) for c in COSTS if all(c in r for r in rows)}


def write_json(path: Path, rows: list[dict[str, Any]]) -> None:
    from sensorimotor.data.fs import atomic_write_text

    text = json.dumps({"rows": rows, "exponents": exponents_of(rows)}, indent=2, allow_nan=True)
    atomic_write_text(path, text + "\n")


if __name__ == "__main__":
    sys.exit(main())
