"""``sensorimotor experiments`` and ``sensorimotor reproduce``: list the experiments, run one."""

from __future__ import annotations

import argparse
import json
import sys
from collections.abc import Sequence
from pathlib import Path
from typing import TYPE_CHECKING, Any

from sensorimotor.cli._common import (
    EXIT_OK,
    _add_dask_wait_option,
    _parse_set,
    _removed_if_new_on_failure,
    common_options,
)
from sensorimotor.errors import InvalidOptionError, SensorimotorError
from sensorimotor.processes import check_workers

if TYPE_CHECKING:
    from sensorimotor.experiments.base import Experiment


def experiment_options(cls: type[Experiment]) -> list[dict[str, Any]]:
    """Each option of experiment ``cls``: name, type, default, ``--quick`` default (where different), help.

    Parameters
    ----------
    cls : type of Experiment
        A registered experiment.

    Returns
    -------
    list of dict
        One row per option, as :meth:`~sensorimotor.experiments.config.ExperimentConfig.describe`
        gives it from the experiment's ``Config``.
    """
    return cls.Config.describe()


def _cmd_experiments(args: argparse.Namespace) -> int:
    from sensorimotor.experiments import EXPERIMENTS

    if args.json:
        listing = [
            {"name": name, "summary": cls.summary, "paper": cls.paper, "config": experiment_options(cls)}
            for name, cls in sorted(EXPERIMENTS.items())
        ]
        # default=str: a default that JSON cannot hold (a path) is still shown, as text.
        json.dump(listing, sys.stdout, indent=2, default=str)
        sys.stdout.write("\n")
        return EXIT_OK
    for name, cls in sorted(EXPERIMENTS.items()):
        print(f"{name:<14} {cls.summary}")
    if not args.quiet:  # on stderr, so that stdout stays one experiment a line
        print("(`sensorimotor experiments --json`: each one's options, with types, defaults and help)", file=sys.stderr)
    return EXIT_OK


def _experiments_epilog() -> str:
    """The registered experiments and their summaries, for ``reproduce --help``."""
    from sensorimotor.experiments import EXPERIMENTS

    lines = [f"  {name:<14} {cls.summary}" for name, cls in sorted(EXPERIMENTS.items())]
    return "\n".join(["experiments (`sensorimotor experiments --json` describes their options):", *lines])


class _HelpWithExperiments(argparse.Action):
    """``-h``/``--help`` that lists the registered experiments after the options.

    The list is made when help is asked for, so that building the parser (every command)
    does not import every experiment.
    """

    def __init__(self, option_strings: Sequence[str], dest: str = argparse.SUPPRESS, **kwargs: Any) -> None:
        super().__init__(option_strings, dest=dest, default=argparse.SUPPRESS, nargs=0, **kwargs)

    def __call__(self, parser: argparse.ArgumentParser, *args: Any, **kwargs: Any) -> None:
        parser.epilog = _experiments_epilog()
        parser.print_help()
        parser.exit()



#: Options of ``recognition`` that ``reproduce`` takes as flags too (``--target object``).
_RECOGNITION_FLAGS = ("target", "classifier", "fusion", "scene")


def _unknown_option(args: argparse.Namespace, key: str) -> SensorimotorError:
    """The one-line error for an option ``key`` (from ``--set`` or a flag) that the experiment does not have."""
    from sensorimotor.experiments.base import get_experiment

    given = f"--{key}" if key in _RECOGNITION_FLAGS and getattr(args, key, None) is not None else f"--set {key}"
    valid = [row["name"] for row in experiment_options(type(get_experiment(args.experiment)))]
    return SensorimotorError(
        f"{given}: {args.experiment} has no option {key!r}; valid keys: {', '.join(valid)} "
        "(`sensorimotor experiments --json` describes them)"
    )



def _has_checkpoints(out: Path) -> bool:
    from sensorimotor.experiments.runner import CHECKPOINT_DIR

    return any((out / CHECKPOINT_DIR).glob("*.npz"))


def _cmd_reproduce(args: argparse.Namespace) -> int:
    from sensorimotor.experiments.runner import RESULTS_FILE, run_experiment
    from sensorimotor.report import write_report

    check_workers(args.workers)
    overrides = _parse_set(args.set or [])
    for key in _RECOGNITION_FLAGS:
        value = getattr(args, key, None)
        if value is not None:
            overrides[key] = value
    try:
        with _removed_if_new_on_failure(Path(args.out), keep=_has_checkpoints):
            result = run_experiment(
                args.experiment,
                args.data,
                args.out,
                quick=args.quick,
                seed=args.seed,
                scheduler=args.scheduler,
                workers=args.workers,
                overrides=overrides,
                fresh=args.fresh,
                show_progress=not args.quiet,
                dask_wait_for_workers=args.dask_wait_for_workers,
            )
    except InvalidOptionError as exc:
        if exc.name != "option" or exc.value not in overrides:
            raise
        raise _unknown_option(args, str(exc.value)) from None
    page = write_report(args.out)
    out = Path(args.out)
    if args.json:
        print(json.dumps(result.metrics, indent=2))
        return EXIT_OK
    if not args.quiet:
        _print_headline(result)
    print(f"wrote {out / RESULTS_FILE} and {page}")
    return EXIT_OK


def _print_headline(result: Any) -> None:
    """What the run took, then the experiment's headline tables (the ones that open its report)."""
    from sensorimotor.report.formatting import text_table
    from sensorimotor.report.registry import headline_tables
    from sensorimotor.report.types import ReportInput

    t = result.timing
    resumed = f", {t.units_resumed} resumed from checkpoints" if t.units_resumed else ""
    print(f"{result.experiment}: {t.units} units{resumed}; {t.wall_seconds:.1f} s on {t.backend}")
    for table in headline_tables(result.experiment, ReportInput.of(result)):
        print()
        print(text_table(table.caption, table.header, table.rows))
    print()


def _add_reproduce_parsers(sub: argparse._SubParsersAction[argparse.ArgumentParser]) -> None:
    common = [common_options()]
    p = sub.add_parser("experiments", parents=common, help="list the registered experiments")
    p.add_argument("--json", action="store_true", help="each experiment with its options (type, default, help)")
    p.set_defaults(func=_cmd_experiments)
    p = sub.add_parser(
        "reproduce",
        parents=common,
        help="run an experiment and write results and a report",
        add_help=False,
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    p.add_argument("-h", "--help", action=_HelpWithExperiments, help="show this help message and the experiments")
    p.add_argument("experiment", metavar="EXPERIMENT", help="a registered experiment (listed below)")
    p.add_argument("--data", required=True, help="a dataset directory in the store format")
    p.add_argument("--out", required=True, help="output directory (results.json, predictions, figures, report.html)")
    p.add_argument("--quick", action="store_true", help="the experiment's reduced configuration (smoke tests, CI)")
    p.add_argument("--seed", type=int, default=0, help="seed of every random choice (default 0)")
    p.add_argument("--scheduler", help="serial, processes (default), local:N (Dask LocalCluster) or tcp://HOST:PORT")
    _add_dask_wait_option(p)
    p.add_argument("--workers", type=int, help="local worker processes (default: up to 2)")
    p.add_argument("--fresh", action="store_true", help="discard checkpoints of an earlier run in --out")
    p.add_argument("--json", action="store_true", help="print the run's metrics as JSON instead of its headline")
    p.add_argument("--target", choices=("object", "category"), help="(recognition) what to recognise")
    p.add_argument("--classifier", help="(recognition) svm, knn or logreg")
    p.add_argument("--fusion", help="(recognition) sum, weighted, product or weighted-product")
    p.add_argument("--scene", help="(active) closed loop: the preset that simulated --data performs the test trials")
    p.add_argument(
        "--set",
        action="append",
        metavar="KEY=VALUE",
        help="override a configuration value (the keys: `sensorimotor experiments --json`)",
    )
    p.set_defaults(func=_cmd_reproduce)
