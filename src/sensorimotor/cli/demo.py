"""``sensorimotor demo``: simulate a small dataset once, reproduce sinapov2011 on it, print its tables."""

from __future__ import annotations

import argparse
import sys
from pathlib import Path
from typing import Any

from sensorimotor import __version__
from sensorimotor.cli._common import EXIT_OK, common_options
from sensorimotor.processes import check_workers

#: Bump when the demo's data or configuration change, so an old cache is not reused (2: the
#: scenes' contact priorities of MuJoCo 4.1; 3: seeds derived by ``sensorimotor.seeding``;
#: 4: store format 2, which an older cache, of format 1, cannot be resumed in).
#: The engine's version is part of the key too.
DEMO_VERSION = 4
#: The demo's experiment configuration: the sinapov2011 protocol in full on the demo data,
#: with fewer object-subset sizes for Figs. 9-10.
DEMO_OVERRIDES: dict[str, Any] = {"object_counts": [2, 5, 10, 15, 20], "n_subsets": 10}


def _demo_cache(args: argparse.Namespace) -> Path:
    import os

    from platformdirs import user_cache_dir

    from sensorimotor.sim.generate import engine_version

    base = Path(args.cache or os.environ.get("SENSORIMOTOR_CACHE") or user_cache_dir("sensorimotor"))
    size = "" if args.objects is None and args.trials is None else f"-{args.objects}x{args.trials}"
    return base / f"demo-v{DEMO_VERSION}-{__version__}-mujoco{engine_version()}-seed{args.seed}{size}"


def _cmd_demo(args: argparse.Namespace) -> int:
    import time

    from sensorimotor.experiments.runner import RESULTS_FILE, prepare_out_dir, run_experiment
    from sensorimotor.report import write_report
    from sensorimotor.report.sections_sinapov2011 import demo_text
    from sensorimotor.sim import generate
    from sensorimotor.sim.presets import get_preset

    check_workers(args.workers)
    # Before the simulation, which takes minutes: a bad --out would fail only after it.
    prepare_out_dir(args.out, keep=False, kind="run")
    t0 = time.perf_counter()
    cache = _demo_cache(args)
    preset = get_preset("demo")
    n_objects, n_trials = args.objects or preset.n_objects, args.trials or preset.n_trials
    say = (lambda *a: None) if args.quiet else (lambda *a: print(*a, file=sys.stderr))
    say(
        f"[1/3] demo data: {n_objects} simulated objects x {len(preset.behaviors)} behaviours x "
        f"{n_trials} trials in {cache} (simulated once, then reused)"
    )
    gen = generate.run_generation(
        "demo",
        cache,
        n_objects=n_objects,
        n_trials=n_trials,
        workers=args.workers,
        seed=args.seed,
        progress=not args.quiet,
    )
    say(f"      {gen.interactions} interactions ({gen.generated} simulated now) after {time.perf_counter() - t0:.0f} s")
    say("[2/3] sinapov2011: SOM token sequences, Needleman-Wunsch 3-NN, reliability-weighted fusion")
    result = run_experiment(
        "sinapov2011",
        cache,
        args.out,
        seed=args.seed,
        workers=args.workers,
        overrides=DEMO_OVERRIDES,
        fresh=args.fresh,
        show_progress=not args.quiet,
    )
    say("[3/3] report")
    page = write_report(args.out)
    print(demo_text(dict(result.metrics), dict(result.reference)))
    print(f"\nwrote {Path(args.out) / RESULTS_FILE} and {page} in {time.perf_counter() - t0:.0f} s")
    return EXIT_OK


def _add_demo_parser(sub: argparse._SubParsersAction[argparse.ArgumentParser]) -> None:
    common = [common_options()]
    p = sub.add_parser(
        "demo",
        parents=common,
        help="simulate a small dataset (once), reproduce sinapov2011 on it, print the tables, write the report",
    )
    p.add_argument("--out", default="runs/demo", help="output directory (default runs/demo)")
    p.add_argument("--workers", type=int, default=2, help="worker processes (default 2)")
    p.add_argument("--seed", type=int, default=0, help="seed of the simulation and the experiment (default 0)")
    p.add_argument(
        "--cache", help="where the simulated data are kept (default: the user cache, or $SENSORIMOTOR_CACHE)"
    )
    p.add_argument("--fresh", action="store_true", help="recompute the experiment (the data stay cached)")
    p.add_argument("--objects", type=int, help="objects to simulate (default 20)")
    p.add_argument("--trials", type=int, help="trials per object and behaviour (default 6; at least 2)")
    p.set_defaults(func=_cmd_demo)
