"""Benchmark the simulated robot: how fast a preset generates, sound included.

Generates a preset at a given size into a temporary directory (deleted afterwards unless
``--out`` is given) and prints one table row: interactions, simulated seconds, wall
seconds, simulated seconds per wall second (overall and per worker process), and the
projected wall time of the full preset with the same workers. The target
(shared/specs/performance.md) is at least 20 simulated s per wall s per core, audio
included, and the 2,500-interaction ``sinapov2011`` preset in under 10 minutes on 2 cores.

    python benchmarks/bench_sim.py --preset sinapov2011 --objects 4 --trials 2 --workers 2
    python benchmarks/bench_sim.py --engine --no-audio --objects 10   # MuJoCo's share, one process
    python benchmarks/bench_sim.py --smoke

``--engine`` times every call into MuJoCo's stepping functions (in one process) and adds the
engine's seconds, microseconds per step and share of the wall time to the row: what a faster
MuJoCo release can gain, next to the Python control, sensors and sound around it. To compare
two MuJoCo versions, run it in two environments one after the other on an idle machine.

Not collected by pytest (its testpaths are ``tests``).
"""

from __future__ import annotations

import argparse
import os
import shutil
import sys
import tempfile
import time
from collections import Counter
from collections.abc import Callable
from pathlib import Path
from typing import Any

from sensorimotor.sim.generate import run_generation
from sensorimotor.sim.presets import PRESETS, get_preset

#: MuJoCo's stepping functions that the scenes call (each step is mj_step, or mj_step1 + mj_step2).
ENGINE_CALLS = ("mj_step", "mj_step1", "mj_step2", "mj_forward")


def time_engine_calls() -> tuple[Counter[str], Counter[str]]:
    """Wrap MuJoCo's stepping functions to add up their time (seconds) and calls, in this process."""
    import mujoco

    seconds: Counter[str] = Counter()
    calls: Counter[str] = Counter()

    def timed(name: str, fn: Callable[..., Any]) -> Callable[..., Any]:
        def call(*args: Any) -> Any:
            t0 = time.perf_counter()
            try:
                return fn(*args)
            finally:
                seconds[name] += time.perf_counter() - t0
                calls[name] += 1

        return call

    for name in ENGINE_CALLS:
        setattr(mujoco, name, timed(name, getattr(mujoco, name)))
    return seconds, calls


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--preset", default="sinapov2011", choices=list(PRESETS))
    parser.add_argument("--objects", type=int, help="objects (default: 5, or the preset's with --full)")
    parser.add_argument("--trials", type=int, help="trials per object and behaviour (default: 2)")
    parser.add_argument("--workers", type=int, default=min(2, os.cpu_count() or 1), help="worker processes")
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--no-audio", action="store_true", help="skip sound synthesis (to see its share)")
    parser.add_argument("--full", action="store_true", help="the preset's full size")
    parser.add_argument("--smoke", action="store_true", help="a tiny run (2 objects x 1 trial) to check it works")
    parser.add_argument("--out", help="keep the dataset here instead of a temporary directory")
    parser.add_argument("--engine", action="store_true", help="also time MuJoCo's own stepping (one process)")
    args = parser.parse_args(argv)
    if args.engine:
        args.workers = 1
        engine_seconds, engine_calls = time_engine_calls()

    preset = get_preset(args.preset)
    if args.smoke:
        n_objects, n_trials = args.objects or 2, args.trials or 1
    elif args.full:
        n_objects, n_trials = args.objects or preset.n_objects, args.trials or preset.n_trials
    else:
        n_objects, n_trials = args.objects or 5, args.trials or 2
    overrides = {"audio": False} if args.no_audio else {}

    tmp = None if args.out else Path(tempfile.mkdtemp(prefix="bench-sim-"))
    out = Path(args.out) if args.out else tmp / "ds"  # type: ignore[operator]
    try:
        report = run_generation(
            preset.name,
            out,
            n_objects=n_objects,
            n_trials=n_trials,
            workers=args.workers,
            seed=args.seed,
            progress=True,
            config_overrides=overrides,
        )
    finally:
        if tmp is not None:
            shutil.rmtree(tmp, ignore_errors=True)

    if report.generated == 0:
        print(f"nothing generated: {out} already holds all {report.interactions} interactions", file=sys.stderr)
        return 1
    per_interaction = report.wall_seconds / report.generated
    projected = per_interaction * preset.n_interactions
    header = (
        f"{'preset':<12} {'interactions':>12} {'workers':>7} {'audio':>5} {'sim s':>9} {'wall s':>9} "
        f"{'sim/wall':>9} {'per core':>9} {'full preset':>12}"
    )
    print(header)
    print("-" * len(header))
    print(
        f"{preset.name:<12} {report.generated:>12} {report.workers:>7} {'yes' if report.audio else 'no':>5} "
        f"{report.sim_seconds:>9.1f} {report.wall_seconds:>9.1f} {report.realtime_factor:>9.1f} "
        f"{report.realtime_factor_per_worker:>9.1f} {projected / 60:>10.1f} m"
    )
    if args.engine:
        import mujoco

        spent = sum(engine_seconds.values())
        steps = engine_calls["mj_step"] + engine_calls["mj_step2"]
        print(
            f"\nMuJoCo {mujoco.__version__}: {spent:.2f} s in its stepping functions, {steps} steps, "
            f"{1e6 * spent / max(steps, 1):.1f} us per step, {100 * spent / report.wall_seconds:.0f}% of the wall time"
        )
    print(
        f"\n'full preset': projected wall time of all {preset.n_interactions} {preset.name} interactions "
        f"with {report.workers} worker(s); 'per core' is sim/wall per worker process "
        "(the pool's startup is included, so small runs understate it)."
    )
    return 0


if __name__ == "__main__":
    sys.exit(main())
