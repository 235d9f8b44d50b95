"""``sensorimotor benchmark``: methods x datasets on identical folds, and the leaderboard."""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

from sensorimotor.cli._common import EXIT_OK, _add_dask_wait_option, _parse_set, common_options
from sensorimotor.errors import SensorimotorError
from sensorimotor.processes import check_workers


def _cmd_benchmark(args: argparse.Namespace) -> int:
    import time

    from sensorimotor.experiments.benchmark_suite import default_suite, given_datasets, run_benchmark
    from sensorimotor.experiments.runner import RESULTS_FILE, check_wait_for_workers, prepare_out_dir
    from sensorimotor.report import write_report
    from sensorimotor.report.benchmark_page import leaderboard_text, write_benchmark_report
    from sensorimotor.tasks.benchmark import METHODS

    if args.list_methods:
        for name, method in METHODS.items():
            missing = method.unavailable()
            print(f"{name:<18} {method.summary}" + (f"\n{'':<18} not available here: {missing}" if missing else ""))
        return EXIT_OK
    if not args.out:
        raise SensorimotorError("--out: required (the directory of the benchmark's results and report)")
    check_workers(args.workers)
    methods = [m.strip() for m in args.methods.split(",") if m.strip()] if args.methods else None
    for m in methods or []:
        METHODS.lookup(m)  # an unknown name: one line listing the methods, before any work
    overrides = _parse_set(args.set or [])
    check_wait_for_workers(args.dask_wait_for_workers)
    prepare_out_dir(args.out, keep=False, kind="benchmark")  # before the data are made, which takes minutes
    say = (lambda *a: None) if args.quiet else (lambda *a: print(*a, file=sys.stderr))
    t0 = time.perf_counter()
    if args.data:
        datasets = given_datasets(args.data)
    else:
        say("benchmark data: the shared datasets' imports and the simulated presets (made once, then cached)")
        datasets = default_suite(
            args.cache, seed=args.seed, workers=args.workers or 2, progress=not args.quiet, say=say
        )
    data_seconds = time.perf_counter() - t0
    result = run_benchmark(
        datasets,
        args.out,
        methods=methods,
        target=args.target,
        quick=args.quick,
        seed=args.seed,
        scheduler=args.scheduler,
        workers=args.workers,
        overrides=overrides,
        fresh=args.fresh,
        show_progress=not args.quiet,
        say=say,
        data_seconds=data_seconds,
        dask_wait_for_workers=args.dask_wait_for_workers,
    )
    out = Path(args.out)
    for d in result.datasets:
        if d.ran:
            write_report(out / d.name)
    page = write_benchmark_report(out)
    print(leaderboard_text(result))
    print(f"wrote {out / RESULTS_FILE}, {out / 'leaderboard.csv'} and {page} in {result.timing['wall_seconds']:.0f} s")
    return EXIT_OK


def _add_benchmark_parser(sub: argparse._SubParsersAction[argparse.ArgumentParser]) -> None:
    p = sub.add_parser(
        "benchmark",
        parents=[common_options()],
        help="run methods x datasets on identical folds; leaderboard with confidence intervals and a Friedman test",
    )
    p.add_argument(
        "--data",
        action="extend",
        nargs="+",
        metavar="STORE",
        help="dataset directories in the store format (default: the shared datasets and the simulated presets)",
    )
    p.add_argument("--methods", help="comma-separated methods (default: all; --list-methods lists them)")
    p.add_argument("--target", choices=("object", "category"), default="object", help="what to recognise (object)")
    p.add_argument("--out", help="output directory: OUT/<dataset>/ runs, results.json, leaderboard.csv, report.html")
    p.add_argument("--quick", action="store_true", help="the reduced sizes (every method, smaller data and folds)")
    p.add_argument("--seed", type=int, default=0, help="seed of every random choice and of the simulations (0)")
    where = p.add_mutually_exclusive_group()
    where.add_argument("--workers", type=int, help="local worker processes (default: up to 2)")
    where.add_argument("--scheduler", help="serial, processes (default), local:N (Dask LocalCluster) or tcp://HOST:PORT")
    _add_dask_wait_option(p)
    p.add_argument("--cache", help="where the default suite's data are kept (default: user cache, $SENSORIMOTOR_CACHE)")
    p.add_argument("--fresh", action="store_true", help="discard the checkpoints of earlier runs in OUT")
    p.add_argument("--set", action="append", metavar="KEY=VALUE", help="a benchmark experiment option, every dataset")
    p.add_argument("--list-methods", action="store_true", help="list the methods (and why any cannot run), then stop")
    p.set_defaults(func=_cmd_benchmark)
