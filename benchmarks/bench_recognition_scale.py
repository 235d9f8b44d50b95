"""Recognition at many classes: time and memory of ``reproduce recognition`` as the trials grow, at fixed classes.

Two datasets, each written at several numbers of trials with its classes fixed:

- ``streams``: bench_store's streams (7 joint torques at 500 Hz and one audio channel at
  44.1 kHz, ``--seconds`` long) of ``--stream-objects`` objects (400) x 5 behaviours: 32,000
  streams at 16 trials;
- ``features``: one 32-D feature vector per interaction (each object's mean plus unit
  noise), ``--feature-objects`` objects (4,000) x 10 behaviours: 200,000 vectors at 5 trials
  (at least 3 trials, so that the inner folds can choose k or C).

At each size, ``sensorimotor reproduce recognition --quick --set target=object --set
folds=10 --workers W`` runs for each W of ``--workers`` (1 and 2), with ``--set
classifier=...`` from ``--classifier``. Measured per run: wall seconds; the peak of the whole
command's memory (the sum of the RSS of its process tree, sampled every 0.2 s) and the
largest single process's peak RSS; the all-contexts accuracy. The growth exponents k
(cost ~ N^k, least squares on log-log axes, N the interactions) are fitted per dataset and
worker count. Run::

    python benchmarks/bench_recognition_scale.py --streams 8000 16000 32000 \\
        --features 120000 160000 200000 --json scale.json

``--smoke`` runs two tiny sizes of each with k-NN (the CI smoke test).
"""

from __future__ import annotations

import argparse
import contextlib
import json
import shutil
import subprocess
import sys
import tempfile
import time
from pathlib import Path
from typing import Any

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))
import bench_store  # the streams are bench_store's

FEATURE_BEHAVIORS, FEATURE_TRIALS_AT_LEAST = 10, 3
STREAM_BEHAVIORS = 5


def feature_trials(n: int, n_objects: int) -> int:
    """Trials of each object in each behaviour for about ``n`` feature vectors (at least 3: two inner folds)."""
    return max(FEATURE_TRIALS_AT_LEAST, round(n / (n_objects * FEATURE_BEHAVIORS)))


def write_features(root: Path, n: int, n_objects: int, seed: int) -> None:
    """``n_objects`` x 10 behaviours x :func:`feature_trials` interactions, one 32-D vector each: mean plus noise."""
    from sensorimotor.data import Interaction

    trials = feature_trials(n, n_objects)
    rng = np.random.default_rng(seed)
    means = rng.normal(0.0, 1.0, size=(n_objects, FEATURE_BEHAVIORS, bench_store.FEATURE_DIM))
    noise = rng.normal(0.0, 0.5, size=(4096, bench_store.FEATURE_DIM))
    behaviors = [f"b{j}" for j in range(FEATURE_BEHAVIORS)]

    def interactions() -> Any:
        i = 0
        for o in range(n_objects):
            for j, b in enumerate(behaviors):
                for t in range(1, trials + 1):
                    i += 1
                    vector = means[o, j] + noise[i % 4096]
                    yield Interaction(f"o{o}/{b}/{t}", f"o{o}", b, t, features={"haptic": vector})

    bench_store.write_feature_vectors(root, f"bench-features-{n}", n_objects, behaviors, interactions())


def _watch(proc: subprocess.Popen[str]) -> tuple[int, int]:
    """Until ``proc`` ends: the peak of its process tree's summed RSS, and of its largest process's (bytes)."""
    import psutil

    top = psutil.Process(proc.pid)
    peak_tree = peak_one = 0
    while proc.poll() is None:
        with contextlib.suppress(psutil.Error):  # the command just ended
            rss = []
            for p in [top, *top.children(recursive=True)]:
                with contextlib.suppress(psutil.Error):  # a worker that just ended
                    rss.append(p.memory_info().rss)
            peak_tree, peak_one = max(peak_tree, sum(rss)), max(peak_one, max(rss, default=0))
        time.sleep(0.2)
    return peak_tree, peak_one


def recognition(root: Path, out: Path, workers: int, classifier: str) -> dict[str, Any]:
    """One ``reproduce recognition --quick`` in a process tree of its own: seconds, peak memory, accuracy."""
    cmd = [sys.executable, "-m", "sensorimotor", "--quiet", "reproduce", "recognition", "--quick", "--data", str(root),
           "--out", str(out), "--fresh", "--set", "target=object", "--set", "folds=10", "--set",
           f"classifier={classifier}", "--workers", str(workers)]  # fmt: skip
    t0 = time.perf_counter()
    # Its errors go to a file, not a pipe: a full pipe would stop the command.
    with tempfile.TemporaryFile(mode="w+") as errors:
        proc = subprocess.Popen(cmd, stdout=subprocess.DEVNULL, stderr=errors, text=True)
        peak_tree, peak_one = _watch(proc)
        seconds = time.perf_counter() - t0
        errors.seek(0)
        err = errors.read()
    if proc.returncode != 0:
        raise SystemExit(f"recognition failed on {root} (workers {workers}): {err.strip()[-800:]}")
    metrics = json.loads((out / "results.json").read_text())["metrics"]
    return {
        "workers": workers,
        "seconds": seconds,
        "peak_mb": peak_tree / 1e6,
        "peak_one_process_mb": peak_one / 1e6,
        "accuracy": metrics["accuracy_all_behaviors"]["mean"],
        "n_classes": metrics["n_classes"],
    }


def measure(kind: str, n: int, objects: int, work: Path, args: argparse.Namespace) -> list[dict[str, Any]]:
    root = work / f"{kind}{n}"
    t0 = time.perf_counter()
    if kind == "streams":
        bench_store.write(root, n, args.seconds, args.seed, n_objects=objects)
        _, behaviors, trials = bench_store.layout(n, objects)
        n = objects * behaviors * trials
    else:
        write_features(root, n, objects, args.seed)
        n = objects * FEATURE_BEHAVIORS * feature_trials(n, objects)
    written = time.perf_counter() - t0
    rows = []
    for w in args.workers:
        row = {"dataset": kind, "n": n, "objects": objects, "write_s": written,
               **recognition(root, work / f"run-{kind}{n}-w{w}", w, args.classifier)}  # fmt: skip
        print(json.dumps({k: round(v, 3) if isinstance(v, float) else v for k, v in row.items()}), flush=True)
        rows.append(row)
        shutil.rmtree(work / f"run-{kind}{n}-w{w}", ignore_errors=True)
    shutil.rmtree(root, ignore_errors=True)
    return rows


def exponents(rows: list[dict[str, Any]]) -> dict[str, float]:
    """Per dataset and workers: the exponents of seconds and peak memory in N."""
    out = {}
    for kind in sorted({r["dataset"] for r in rows}):
        for w in sorted({r["workers"] for r in rows}):
            have = [r for r in rows if r["dataset"] == kind and r["workers"] == w]
            if len({r["n"] for r in have}) >= 2:
                for cost in ("seconds", "peak_mb"):
                    out[f"{kind} w{w} {cost}"] = bench_store.exponent([r["n"] for r in have], [r[cost] for r in have])
    return out


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--streams", type=int, nargs="*", default=[8000, 16000, 32000], help="stream dataset sizes")
    p.add_argument("--features", type=int, nargs="*", default=[120000, 160000, 200000], help="feature dataset sizes")
    p.add_argument("--stream-objects", type=int, default=400)
    p.add_argument("--feature-objects", type=int, default=4000)
    p.add_argument("--seconds", type=float, default=1.0, help="length of each interaction's streams")
    p.add_argument("--workers", type=int, nargs="+", default=[1, 2])
    p.add_argument("--classifier", default="logreg", help="recognition's classifier (its C or k stays auto)")
    p.add_argument("--work", type=Path, help="where the datasets are written (default: a temporary directory)")
    p.add_argument("--json", type=Path, help="also write every measurement and the exponents as JSON")
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--smoke", action="store_true", help="two tiny sizes of each, short streams, k-NN (CI)")
    args = p.parse_args(argv)
    if args.smoke:
        args.streams, args.features, args.seconds, args.classifier = [100, 200], [120, 240], 0.1, "knn"
        args.stream_objects, args.feature_objects = 4, 4
    work = Path(tempfile.mkdtemp(prefix="bench-recognition-", dir=args.work))
    rows: list[dict[str, Any]] = []
    try:
        for kind, sizes, objects in (("streams", args.streams, args.stream_objects),
                                     ("features", args.features, args.feature_objects)):  # fmt: skip
            for n in sizes:
                rows += measure(kind, n, objects, work, args)
                if args.json:  # after every size: a run stopped early keeps what it measured
                    from sensorimotor.data.fs import atomic_write_text

                    doc = {"rows": rows, "exponents": exponents(rows), "classifier": args.classifier}
                    atomic_write_text(args.json, json.dumps(doc, indent=2, allow_nan=True) + "\n")
    finally:
        shutil.rmtree(work, ignore_errors=True)
    print()
    print(f"{'dataset':9} {'N':>8} {'objects':>7} {'workers':>7} {'seconds':>9} {'peak MB':>8} {'accuracy':>8}")
    print("-" * 62)
    for r in rows:
        print(f"{r['dataset']:9} {r['n']:8d} {r['objects']:7d} {r['workers']:7d} {r['seconds']:9.1f} "
              f"{r['peak_mb']:8.0f} {r['accuracy']:8.3f}")  # fmt: skip
    print("growth exponents (cost ~ N^k): " + ", ".join(f"{c} {k:.2f}" for c, k in exponents(rows).items()))
    return 0


if __name__ == "__main__":
    sys.exit(main())
