"""How the store scales: write, read every signal, validate, and ``reproduce recognition --quick`` at N interactions.

Each size gets a synthetic stream dataset of realistic shape: 7 joint torques at 500 Hz
(float64) and one audio channel at 44.1 kHz (int16), ``--seconds`` long (3 s: about 350 KB
per interaction), of 10 objects and 5 behaviours (the sizes differ in trials). Measured per
size, in the same run:

- write: as an import writes (``write_dataset``), MB/s of sample bytes, bytes on disk,
  file-system entries; and again as ``simulate`` writes, appending with a commit every 10
  interactions (each commit syncs its bytes to the disk): MB/s, and the time in commits per
  interaction (constant in N when a commit writes only what is new);
- read: every signal read once, a context at a time and one stream at a time
  (``Dataset.streams(behavior, modality)``, as recognition featurises them), MB/s;
- validate: ``validate_dataset``, MB/s;
- recognition: ``sensorimotor reproduce recognition --quick --set target=object --set folds=10
  --workers 1``, wall time and peak memory (the largest RSS of the command's processes); ten
  folds at every size, as the trials grow (the protocol's one fold per trial makes it N^2);
- Zarr v3 at its best (:func:`zarr_peer`), the same bytes, up to ``--zarr-up-to``: the format
  a maintained library offers for this, measured beside the packs;
- the machine's own disk: ``dd`` writing and reading a file of the same size (direct I/O
  where the file system allows it), so the MB/s above have a peer measured beside them.

Each cost's growth exponent k (cost ~ N^k) is fitted by least squares on log-log axes over
the sizes. Run::

    python benchmarks/bench_store.py --sizes 500 2000 8000 --json store.json

``--recognition-up-to`` bounds the sizes recognition runs at (it is the slowest cost), and
``--features-only 1000000`` adds a features-only dataset of that many interactions (one 32-D
vector each, 8 behaviours, as an import writes it): write, file count, open, read every
context, validate. ``--smoke`` runs tiny sizes without recognition (the CI smoke test).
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
#: Recognition's trial folds at every size: the protocol's own (one per trial) would grow with
#: the trials, and with them the cost, as N^2.
RECOGNITION_FOLDS = 10
#: Distinct noise draws the streams are made of.
POOL = 64


#: Objects (the classes recognised) at every size: the sizes differ in trials, so that the
#: recognition's growth is the store's and the data's, not that of more classes.
N_OBJECTS = 10


def layout(n: int, n_objects: int = N_OBJECTS) -> tuple[int, int, int]:
    """(objects, behaviours, trials) with objects x behaviours x trials = ``n`` (trials rounded down)."""
    objects, behaviors = (n_objects, 5) if n >= 100 else (2, 2)
    return objects, behaviors, max(2, n // (objects * behaviors))


def _interactions(
    n: int, seconds: float, seed: int, n_objects: int = N_OBJECTS
) -> tuple[list[Any], list[str], Any]:
    """The objects, behaviours and an iterator of the ``n`` interactions (drawn before the clock starts)."""
    from sensorimotor.data import Interaction, ObjectInfo, Signal

    n_objects, n_behaviors, n_trials = layout(n, n_objects)
    objects = [ObjectInfo(f"o{i}", f"c{i % 4}") for i in range(n_objects)]
    behaviors = [f"b{j}" for j in range(n_behaviors)]
    rng = np.random.default_rng(seed)
    n_t, n_a = int(seconds * TORQUE_RATE), int(seconds * AUDIO_RATE)
    # Cycled, so that the write is timed, not the generator: each interaction's torque is its
    # context's level plus one of POOL noise draws.
    noise = [rng.normal(0.0, 1.0, size=(n_t, 7)) for _ in range(POOL)]
    sounds = [rng.integers(-3000, 3000, size=(n_a, 1), dtype=np.int16) for _ in range(POOL)]

    def each() -> Any:
        for k, o in enumerate(objects):
            for j, b in enumerate(behaviors):
                for t in range(1, n_trials + 1):
                    i = k * 7919 + j * 104729 + t
                    signals = {
                        "torque": Signal(noise[i % POOL] + float(k + j), TORQUE_RATE, JOINTS, ("N*m",) * 7),
                        "audio": Signal(sounds[(i * 31) % POOL], AUDIO_RATE, ("mic",), ("1",)),
                    }
                    yield Interaction(f"{o.name}/{b}/{t}", o.name, b, t, signals=signals)

    return objects, behaviors, each()


def write(root: Path, n: int, seconds: float, seed: int, n_objects: int = N_OBJECTS) -> tuple[float, int]:
    """Write the dataset of ``n`` interactions as an import does (``write_dataset``); (seconds, sample bytes)."""
    from sensorimotor.data import DatasetInfo
    from sensorimotor.data.store import write_dataset

    objects, behaviors, interactions = _interactions(n, seconds, seed, n_objects)
    written = [0]

    def counted() -> Any:
        for it in interactions:
            written[0] += sum(np.asarray(s.samples).nbytes for s in it.signals.values())
            yield it

    t0 = time.perf_counter()
    write_dataset(root, info=DatasetInfo(name=f"bench-store-{n}"), objects=objects, interactions=counted(),
                  behaviors=behaviors)  # fmt: skip
    return time.perf_counter() - t0, written[0]


def write_appending(root: Path, n: int, seconds: float, seed: int) -> tuple[float, float]:
    """Write it as ``simulate`` does: appending, a commit every 10 interactions; (seconds, seconds in commits)."""
    from sensorimotor.data import DatasetInfo, DatasetWriter
    from sensorimotor.data.store import create_dataset

    objects, behaviors, interactions = _interactions(n, seconds, seed)
    t0 = time.perf_counter()
    create_dataset(root, info=DatasetInfo(name=f"bench-store-{n}"), behaviors=behaviors)
    in_commits = [0.0]
    with DatasetWriter(root, commit_every=COMMIT_EVERY) as w:
        commit = w.commit

        def timed() -> None:
            c0 = time.perf_counter()
            commit()
            in_commits[0] += time.perf_counter() - c0

        w.commit = timed  # type: ignore[method-assign]  # add() commits through the instance
        w.add_objects(objects)
        w.add_all(interactions)
    return time.perf_counter() - t0, in_commits[0]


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
        read += sum(s.nbytes for s in ds.streams(b, m))
    return time.perf_counter() - t0, read


def plain_read(root: Path) -> tuple[float, int]:
    """The peer of :func:`read_all`: every file of the dataset read once, in 1 MiB blocks; (seconds, bytes)."""
    t0 = time.perf_counter()
    n = 0
    buf = bytearray(1 << 20)
    for dirpath, _, files in os.walk(root):
        for name in files:
            with open(os.path.join(dirpath, name), "rb", buffering=0) as f:
                while k := f.readinto(buf):
                    n += k
    return time.perf_counter() - t0, n


def zarr_peer(work: Path, n: int, seconds: float, seed: int) -> tuple[float, float, float]:
    """The same sample bytes in Zarr v3 at its best, one sharded array per modality; MB/s (write, read, read one).

    Uncompressed, one interaction per chunk, 64 per shard, written a shard at a time (an
    appending writer that wrote one interaction at a time would rewrite its shard each time,
    far slower); read whole, then one interaction at a time as an experiment reads.
    """
    import zarr

    rng = np.random.default_rng(seed)
    n_t, n_a = int(seconds * TORQUE_RATE), int(seconds * AUDIO_RATE)
    torque = rng.normal(size=(64, n_t, 7))
    audio = rng.integers(-3000, 3000, size=(64, n_a, 1), dtype=np.int16)
    root = work / "zarr-peer"
    group = zarr.open_group(str(root), mode="w")
    t0 = time.perf_counter()
    arrays = []
    for name, block in (("torque", torque), ("audio", audio)):
        z = group.create_array(name, shape=(n, *block.shape[1:]), chunks=(1, *block.shape[1:]),
                               shards=(64, *block.shape[1:]), dtype=block.dtype, compressors=None)  # fmt: skip
        for i in range(0, n, 64):
            z[i : i + 64] = block[: min(64, n - i)]
        arrays.append(z)
    w_s = time.perf_counter() - t0
    mb = n * (torque[0].nbytes + audio[0].nbytes) / 1e6
    t0 = time.perf_counter()
    for z in arrays:
        z[...]
    r_s = time.perf_counter() - t0
    t0 = time.perf_counter()
    for z in arrays:
        for i in range(n):
            z[i]
    r1_s = time.perf_counter() - t0
    shutil.rmtree(root)
    return mb / w_s, mb / r_s, mb / r1_s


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
           "--out", str(out), "--set", "target=object", "--set", f"folds={RECOGNITION_FOLDS}",
           "--workers", "1"]  # fmt: skip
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


def measure(
    n: int, work: Path, *, seconds: float, with_recognition: bool, with_zarr: bool, seed: int
) -> dict[str, Any]:
    root = work / f"ds{n}"
    w_s, w_bytes = write(root, n, seconds, seed)
    on_disk, entries = disk_usage(root)
    p_s, p_bytes = plain_read(root)
    r_s, r_bytes = read_all(root)
    v_s = validate(root)
    if with_recognition:
        rec_s, rec_mb = recognition(root, work / f"run{n}")
    shutil.rmtree(root)
    a_s, a_commit_s = write_appending(root, n, seconds, seed)
    shutil.rmtree(root)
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
        "plain_read_mb_s": p_bytes / 1e6 / p_s,
        "validate_s": v_s,
        "validate_mb_s": w_bytes / 1e6 / v_s,
        "append_write_mb_s": w_bytes / 1e6 / a_s,
        "commit_ms_per_interaction": 1e3 * a_commit_s / n,
    }
    row["dd_write_mb_s"], row["dd_read_mb_s"] = dd(work / "dd.bin", on_disk)
    if with_recognition:
        row["recognition_s"], row["recognition_peak_mb"] = rec_s, rec_mb
    if with_zarr:
        row["zarr_write_mb_s"], row["zarr_read_mb_s"], row["zarr_read_one_mb_s"] = zarr_peer(work, n, seconds, seed)
    return row


#: The features-only dataset: behaviours, and the length of each interaction's one feature vector.
FEATURE_BEHAVIORS, FEATURE_DIM = 8, 32


def write_feature_vectors(root: Path, name: str, n_objects: int, behaviors: list[str], interactions: Any) -> None:
    """A dataset of one ``FEATURE_DIM``-D "haptic" vector per interaction, of objects ``o0``... in 20 categories."""
    from sensorimotor.data import DatasetInfo, ModalitySpec, ObjectInfo
    from sensorimotor.data.store import write_dataset

    write_dataset(
        root,
        info=DatasetInfo(name=name),
        objects=[ObjectInfo(f"o{k}", f"c{k % 20}") for k in range(n_objects)],
        interactions=interactions,
        modalities={"haptic": ModalitySpec("haptic", dimension=FEATURE_DIM)},
        behaviors=behaviors,
    )


def measure_features(n: int, work: Path, *, seed: int) -> dict[str, Any]:
    """A features-only dataset of ``n`` interactions (one 32-D vector each, 8 behaviours), as an import writes it."""
    from sensorimotor.data import Interaction
    from sensorimotor.data.store import open_dataset

    root = work / f"features{n}"
    n_objects = max(2, -(-n // (FEATURE_BEHAVIORS * 10)))  # 10 trials of each object in each behaviour
    behaviors = [f"b{j}" for j in range(FEATURE_BEHAVIORS)]
    rng = np.random.default_rng(seed)
    pool = rng.normal(size=(4096, FEATURE_DIM))

    def interactions() -> Any:
        for i in range(n):
            o, rest = divmod(i, FEATURE_BEHAVIORS * 10)
            b, t = divmod(rest, 10)
            yield Interaction(f"o{o}/b{b}/{t}", f"o{o}", behaviors[b], t, features={"haptic": pool[i % 4096] + o})

    t0 = time.perf_counter()
    write_feature_vectors(root, f"bench-features-{n}", n_objects, behaviors, interactions())
    w_s = time.perf_counter() - t0
    _, entries = disk_usage(root)
    t0 = time.perf_counter()
    ds = open_dataset(root)
    open_s = time.perf_counter() - t0
    t0 = time.perf_counter()
    vectors = sum(len(ds.context(b, "haptic", kind="features").ids) for b in behaviors)
    read_s = time.perf_counter() - t0
    assert vectors == n, (vectors, n)
    v_s = validate(root)
    shutil.rmtree(root)
    return {"n": n, "objects": n_objects, "write_s": w_s, "entries": entries, "open_s": open_s, "read_s": read_s,
            "validate_s": v_s}  # fmt: skip


COLUMNS = [
    ("n", "interactions", "{:d}"),
    ("write_mb_s", "write MB/s", "{:.1f}"),
    ("append_write_mb_s", "appending write MB/s", "{:.1f}"),
    ("commit_ms_per_interaction", "commit ms per interaction", "{:.2f}"),
    ("dd_write_mb_s", "dd write MB/s", "{:.0f}"),
    ("read_mb_s", "read MB/s", "{:.1f}"),
    ("plain_read_mb_s", "plain read MB/s", "{:.0f}"),
    ("dd_read_mb_s", "dd read MB/s", "{:.0f}"),
    ("zarr_write_mb_s", "Zarr write MB/s", "{:.0f}"),
    ("zarr_read_mb_s", "Zarr read MB/s", "{:.0f}"),
    ("zarr_read_one_mb_s", "Zarr read one at a time MB/s", "{:.0f}"),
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
    p.add_argument("--recognition-up-to", type=int, default=2000, help="run recognition at sizes up to this")
    p.add_argument("--zarr-up-to", type=int, default=2000, help="measure the Zarr peer at sizes up to this")
    p.add_argument("--features-only", type=int, nargs="*", default=[], help="features-only sizes (e.g. 1000000)")
    p.add_argument("--smoke", action="store_true", help="two tiny sizes, short streams, no recognition (CI)")
    args = p.parse_args(argv)
    if args.smoke:
        args.sizes, args.seconds, args.no_recognition, args.features_only = [8, 16], 0.2, True, [160, 320]
    work_dir = Path(tempfile.mkdtemp(prefix="bench-store-", dir=args.work))
    rows: list[dict[str, Any]] = []
    feature_rows: list[dict[str, Any]] = []
    try:
        for n in args.features_only:
            feature_rows.append(measure_features(n, work_dir, seed=args.seed))
            print(f"features-only N={n}: " + json.dumps({k: round(v, 3) for k, v in feature_rows[-1].items()}),
                  flush=True)  # fmt: skip
            if args.json:
                write_json(args.json, rows, feature_rows)
        for n in args.sizes:
            recognise = not args.no_recognition and n <= args.recognition_up_to
            rows.append(measure(n, work_dir, seconds=args.seconds, with_recognition=recognise,
                                with_zarr=n <= args.zarr_up_to, seed=args.seed))  # fmt: skip
            print(f"N={n}: " + json.dumps({k: round(v, 3) if isinstance(v, float) else v for k, v in rows[-1].items()}),
                  flush=True)  # fmt: skip
            if args.json:  # after every size: a run stopped early keeps what it measured
                write_json(args.json, rows, feature_rows)
    finally:
        shutil.rmtree(work_dir, ignore_errors=True)
    print()
    print(table(rows))
    print()
    print("growth exponents (cost ~ N^k): " + ", ".join(f"{c} {k:.2f}" for c, k in exponents_of(rows).items()))
    if feature_rows:
        print("features only: " + "; ".join(json.dumps({k: round(v, 2) for k, v in r.items()}) for r in feature_rows))
        print("features-only exponents: " + ", ".join(f"{c} {k:.2f}" for c, k in exponents_of(feature_rows).items()))
    return 0


COSTS = ("write_s", "commit_ms_per_interaction", "read_s", "open_s", "validate_s", "on_disk_mb", "entries",
         "recognition_s", "recognition_peak_mb")  # fmt: skip


def exponents_of(rows: list[dict[str, Any]]) -> dict[str, float]:
    """Each cost's exponent over the sizes that measured it."""
    out = {}
    for c in COSTS:
        have = [r for r in rows if c in r]
        if len(have) >= 2:
            out[c] = exponent([r["n"] for r in have], [r[c] for r in have])
    return out


def write_json(path: Path, rows: list[dict[str, Any]], feature_rows: list[dict[str, Any]]) -> None:
    from sensorimotor.data.fs import atomic_write_text

    doc = {"rows": rows, "exponents": exponents_of(rows), "features_only": feature_rows,
           "features_only_exponents": exponents_of(feature_rows)}  # fmt: skip
    text = json.dumps(doc, indent=2, allow_nan=True)
    atomic_write_text(path, text + "\n")


if __name__ == "__main__":
    sys.exit(main())
