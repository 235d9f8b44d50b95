"""Check that a refactoring leaves every experiment's metrics unchanged.

Runs each experiment on the stored datasets given (simulated presets, CY101, the iCub
grasps), with fixed seeds, and writes every run's ``results.json`` metrics, canonicalised,
to one JSON file. Run it before a change and after it, then compare::

    python benchmarks/metrics_identity.py --data DIR --out before.json
    python benchmarks/metrics_identity.py --data DIR --out after.json --compare before.json

``DIR`` holds datasets under the names below (``sensorimotor simulate PRESET --out
DIR/NAME`` or ``sensorimotor data import ...``); a missing one is skipped and reported.
``--quick`` runs the experiments' reduced configurations (the same methods, fewer
repetitions); by default each case runs as written below. The comparison is exact: any
number that differs in any digit is reported with its path in the metrics, except measured
times (keys named like ``seconds``, ``seconds_total``, ``gcups``), which differ on every run.
"""

from __future__ import annotations

import argparse
import json
import math
import re
import sys
import tempfile
import time
from pathlib import Path
from typing import Any

#: (case name, experiment, dataset directory name, --set overrides, quick)
CASES: list[tuple[str, str, str, dict[str, Any], bool]] = [
    ("sinapov2011-sim", "sinapov2011", "sinapov2011", {}, True),
    ("recognition-sim", "recognition", "sinapov2011", {"target": "object"}, True),
    ("recognition-cy101", "recognition", "cy101", {}, True),
    ("tatiya2019-cy101", "tatiya2019", "cy101", {}, True),
    ("sinapov2016-sim", "sinapov2016", "ordering32", {"thresholds": {"weight": 50, "height": 40, "width": 10}}, True),
    ("sinapov2016-cy101", "sinapov2016", "cy101-txt", {}, True),
    ("koonce-sim", "koonce", "sorter", {}, True),
    ("higy2016-sim", "higy2016", "hh11", {}, True),
    ("higy2016-icub", "higy2016", "icub", {"n_test_sessions": 5}, True),
    ("higy2016-cy101", "higy2016", "cy101", {"n_test_sessions": 2, "repetitions": 2}, True),
]


def canonical(value: Any) -> Any:
    """JSON-able ``value`` with floats as exact hex strings (so equality is bit equality)."""
    if isinstance(value, float):
        return value.hex() if math.isfinite(value) else repr(value)
    if isinstance(value, dict):
        return {str(k): canonical(v) for k, v in sorted(value.items(), key=lambda kv: str(kv[0]))}
    if isinstance(value, list | tuple):
        return [canonical(v) for v in value]
    return value


#: Metrics that are measured times (and rates from them): they differ on every run.
TIMING = re.compile(r"(^|[_./])(seconds|gcups|wall)([_./]|$)")


def differences(a: Any, b: Any, path: str = "") -> list[str]:
    """Paths at which two canonical values differ (measured times excepted)."""
    if TIMING.search(path.rsplit("/", 1)[-1]):
        return []
    if isinstance(a, dict) and isinstance(b, dict):
        out = [f"{path}/{k}: only in one" for k in sorted(set(a) ^ set(b))]
        for k in sorted(set(a) & set(b)):
            out += differences(a[k], b[k], f"{path}/{k}")
        return out
    if isinstance(a, list) and isinstance(b, list):
        if len(a) != len(b):
            return [f"{path}: length {len(a)} != {len(b)}"]
        return [d for i, (x, y) in enumerate(zip(a, b, strict=True)) for d in differences(x, y, f"{path}[{i}]")]
    return [] if a == b else [f"{path}: {a!r} != {b!r}"]


def main(argv: list[str] | None = None) -> int:
    from sensorimotor.experiments.runner import run_experiment

    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--data", required=True, type=Path, help="directory holding the datasets by name")
    p.add_argument("--out", required=True, type=Path, help="where to write the canonical metrics (JSON)")
    p.add_argument("--compare", type=Path, help="an earlier output to compare with")
    p.add_argument("--only", nargs="*", help="case names to run (default: all)")
    p.add_argument("--workers", type=int, default=2)
    args = p.parse_args(argv)
    found: dict[str, Any] = {}
    for name, experiment, data, overrides, quick in CASES:
        if args.only and name not in args.only:
            continue
        path = args.data / data
        if not (path / "schema.json").exists():
            print(f"{name}: skipped, no dataset at {path}", file=sys.stderr)
            continue
        t0 = time.perf_counter()
        with tempfile.TemporaryDirectory() as tmp:
            try:
                result = run_experiment(
                    experiment, path, Path(tmp) / "run", quick=quick, seed=0, workers=args.workers,
                    overrides=overrides, show_progress=False,
                )  # fmt: skip
                metrics = canonical(result.metrics)
            except Exception as exc:  # recorded, so that an error is a difference too
                metrics = {"error": f"{type(exc).__name__}: {exc}"}
        found[name] = {"experiment": experiment, "overrides": overrides, "metrics": metrics}
        print(f"{name}: {time.perf_counter() - t0:.1f} s", file=sys.stderr)
        args.out.write_text(json.dumps(found, indent=1, sort_keys=True) + "\n")  # after each case
    if args.compare is None:
        return 0
    before = json.loads(args.compare.read_text())
    bad = 0
    for name in sorted(set(before) & set(found)):
        diff = differences(before[name]["metrics"], found[name]["metrics"])
        print(f"{name}: {'identical' if not diff else f'{len(diff)} differences'}")
        for d in diff[:20]:
            print(f"  {d}")
        bad += bool(diff)
    for name in sorted(set(before) ^ set(found)):
        print(f"{name}: in only one of the two files")
    return 1 if bad else 0


if __name__ == "__main__":
    raise SystemExit(main())
