"""The ``sensorimotor`` command line.

Every user mistake ends with a one-line message naming the file, the field and what was
expected (exit status 2), never with a traceback; ``--debug`` shows the traceback anyway.
"""

from __future__ import annotations

import argparse
import contextlib
import json
import math
import re
import sys
import warnings
from collections.abc import Callable, Iterator, Sequence
from pathlib import Path
from typing import TYPE_CHECKING, Any

from sensorimotor import __version__
from sensorimotor.errors import (
    InvalidOptionError,
    SensorimotorError,
    SensorimotorWarning,
    SimulationError,
    disk_error_line,
    one_line,
)
from sensorimotor.processes import EXIT_TERMINATED, TerminatedError, check_workers, sigterm_as_interrupt
from sensorimotor.wording import plural, printable

if TYPE_CHECKING:
    from sensorimotor.experiments.base import Experiment

EXIT_OK = 0
EXIT_PROBLEMS = 1
EXIT_USAGE = 2
#: Exit status after the reader of stdout closed the pipe (128 + SIGPIPE, as a shell reports it).
EXIT_BROKEN_PIPE = 141


def _print_json(obj: Any) -> None:
    json.dump(obj, sys.stdout, indent=2, sort_keys=False)
    sys.stdout.write("\n")


# -- data commands ------------------------------------------------------------------
def _cmd_data_import(args: argparse.Namespace) -> int:
    from sensorimotor.data.importers import IMPORTERS, get_importer, import_dataset
    from sensorimotor.data.store import open_dataset
    from sensorimotor.data.summary import summarize_dataset

    importer = get_importer(args.format)
    allowed = {o.keyword for o in importer.options}
    options: dict[str, Any] = {}
    for imp in IMPORTERS.values():
        for o in imp.options:
            value = getattr(args, o.keyword, None)
            if value in (None, False):
                continue
            if o.keyword not in allowed:
                raise SensorimotorError(f"{o.flag} does not apply to format {args.format!r}")
            options[o.keyword] = Path(value) if o.kind == "path" else value
    if not args.quiet:
        print(f"importing {args.format} from {args.src} ...", file=sys.stderr)
    dest = import_dataset(args.format, args.src, args.dest, overwrite=args.overwrite, **options)
    summary = summarize_dataset(open_dataset(dest))
    if args.json:
        _print_json({"dest": str(dest), **summary.to_json()})
    else:
        print(f"wrote {dest}")
        print(summary.render())
    return EXIT_OK


def _cmd_data_info(args: argparse.Namespace) -> int:
    from sensorimotor.data.store import open_dataset
    from sensorimotor.data.summary import summarize_dataset
    from sensorimotor.experiments.requirements import experiment_readiness, readiness_json, render_readiness

    dataset = open_dataset(args.dataset)
    summary = summarize_dataset(dataset)
    # Which experiments the data can feed (their default configurations), and why not: the
    # data layer cannot know the experiments, so the two parts meet here.
    readiness = experiment_readiness(dataset)
    if args.json:
        _print_json(summary.to_json() | {"experiments": readiness_json(readiness)})
    else:
        print(summary.render())
        print(render_readiness(readiness))
    return EXIT_OK


def _cmd_data_objects(args: argparse.Namespace) -> int:
    from sensorimotor.data.catalog import object_rows, rows_to_csv, rows_to_text
    from sensorimotor.data.store import open_dataset

    dataset = open_dataset(args.dataset)
    rows = object_rows(dataset)
    if args.json:
        _print_json([r.to_json() for r in rows])
    else:
        sys.stdout.write(rows_to_csv(rows, dataset) if args.csv else rows_to_text(rows, dataset))
    return EXIT_OK


def _cmd_data_export(args: argparse.Namespace) -> int:
    from sensorimotor.data.export import export_dataset

    if not args.quiet:
        print(f"exporting {args.dataset} as {args.format} ...", file=sys.stderr)
    report = export_dataset(args.dataset, args.out, args.format, overwrite=args.overwrite, progress=not args.quiet)
    print(f"wrote {report.path}: {report.interactions} interactions, {report.files} files")
    renamed = {m: n for m, n in report.modalities.items() if m != n}
    for m, n in renamed.items():
        print(f"  modality {m} comes back as {n}")
    print(f"read it back with: {report.import_command}")
    return EXIT_OK


def _cmd_data_validate(args: argparse.Namespace) -> int:
    from sensorimotor.data.integrity import validate_dataset
    from sensorimotor.progress import progress

    def bar(items: Any, total: int) -> Any:
        return progress(items, total=total, desc="validating", enabled=not args.quiet)

    report = validate_dataset(args.dataset, progress=bar)
    if args.json:
        _print_json(report.to_json())
    else:
        for p in report.problems:
            print(f"problem: {p}")
        for w in report.warnings:
            print(f"warning: {w}")
        verdict = "valid" if report.ok else f"INVALID ({plural(len(report.problems), 'problem')})"
        print(f"{report.path}: {verdict}; {report.interactions} interactions, {report.arrays_checked} arrays checked")
    return EXIT_OK if report.ok else EXIT_PROBLEMS


def _cmd_data_fetch(args: argparse.Namespace) -> int:
    from sensorimotor.data.fetch import fetch_dataset

    dest = fetch_dataset(
        args.name,
        mirror=args.mirror,
        cache_dir=args.cache,
        dest=args.dest,
        overwrite=args.overwrite,
        progress=not args.quiet,
    )
    print(f"wrote {dest}")
    return EXIT_OK


def _cmd_data_formats(args: argparse.Namespace) -> int:
    from sensorimotor.data.importers import IMPORTERS

    for imp in IMPORTERS.values():
        flags = " ".join(f"[{o.flag}{'' if o.kind == 'flag' else ' ' + o.kind.upper()}]" for o in imp.options)
        print(f"{imp.name:<14} {imp.summary}" + (f"\n{'':<14} options: {flags}" if flags else ""))
    return EXIT_OK


def _cmd_data_example(args: argparse.Namespace) -> int:
    from sensorimotor.data.examples import example_path
    from sensorimotor.data.importers import import_dataset
    from sensorimotor.data.integrity import validate_dataset
    from sensorimotor.data.store import open_dataset
    from sensorimotor.data.summary import summarize_dataset

    dest = Path(args.dest) if args.dest else Path("data") / f"example-{args.format}"
    src = example_path(args.format)
    print(f"importing the bundled {args.format} example from {src}", file=sys.stderr)
    import_dataset(args.format, src, dest, overwrite=args.overwrite)
    report = validate_dataset(dest)
    print(summarize_dataset(open_dataset(dest)).render())
    print(f"\nwrote {dest}: {'valid' if report.ok else 'INVALID'} ({report.arrays_checked} arrays checked)")
    return EXIT_OK if report.ok else EXIT_PROBLEMS


def common_options() -> argparse.ArgumentParser:
    """Options every command takes (a parent parser)."""
    common = argparse.ArgumentParser(add_help=False)
    common.add_argument("--quiet", action="store_true", help="no progress output")
    common.add_argument("--debug", action="store_true", help="show tracebacks of errors")
    return common


def _add_data_parser(sub: argparse._SubParsersAction[argparse.ArgumentParser]) -> None:
    from sensorimotor.data.importers import IMPORTERS

    common = [common_options()]

    data = sub.add_parser("data", help="import, fetch, inspect and validate datasets")
    dsub = data.add_subparsers(dest="data_command", required=True, metavar="COMMAND")

    p = dsub.add_parser("import", parents=common, help="import a dataset into the store format")
    p.add_argument("format", metavar="FORMAT", help="one of: " + ", ".join(IMPORTERS))
    p.add_argument("src", metavar="SRC", help="the source file or directory")
    p.add_argument("dest", metavar="DEST", help="the dataset directory to write")
    p.add_argument("--overwrite", action="store_true", help="replace DEST if it exists")
    p.add_argument("--json", action="store_true", help="print the summary as JSON")
    # One argument per flag, its help naming every format that takes it.
    formats: dict[str, list[str]] = {}
    options: dict[str, Any] = {}
    for imp in IMPORTERS.values():
        for o in imp.options:
            formats.setdefault(o.flag, []).append(imp.name)
            options.setdefault(o.flag, o)
    for flag, o in options.items():
        text = f"({', '.join(formats[flag])}) {o.help}"
        if o.kind == "flag":
            p.add_argument(flag, dest=o.keyword, action="store_true", help=text)
        else:
            p.add_argument(flag, dest=o.keyword, type=float if o.kind == "float" else str, help=text)
    p.set_defaults(func=_cmd_data_import)

    p = dsub.add_parser(
        "info", parents=common, help="summarise a dataset, and list which experiments it can run (and why not)"
    )
    p.add_argument("dataset", metavar="DATASET")
    p.add_argument("--json", action="store_true", help="print one JSON object (experiments: runnable, problems)")
    p.set_defaults(func=_cmd_data_info)

    p = dsub.add_parser("objects", parents=common, help="list the objects: category, properties, trials per context")
    p.add_argument("dataset", metavar="DATASET")
    form = p.add_mutually_exclusive_group()
    form.add_argument("--json", action="store_true", help="print a JSON list, one object per entry")
    form.add_argument("--csv", action="store_true", help="print CSV: a column per property and per context")
    p.set_defaults(func=_cmd_data_objects)

    p = dsub.add_parser("export", parents=common, help="write a dataset in an import format (round trips)")
    p.add_argument("dataset", metavar="DATASET", help="a stored dataset directory")
    p.add_argument("out", metavar="OUT", help="the directory to write")
    p.add_argument("--format", required=True, choices=("features-csv", "csv-wav", "rosbag2"), help="the format")
    p.add_argument("--overwrite", action="store_true", help="replace OUT if it is an earlier export (or empty)")
    p.set_defaults(func=_cmd_data_export)

    p = dsub.add_parser("validate", parents=common, help="re-check schema, shapes and checksums; list every problem")
    p.add_argument("dataset", metavar="DATASET")
    p.add_argument("--json", action="store_true", help="print the report as JSON")
    p.set_defaults(func=_cmd_data_validate)

    p = dsub.add_parser("fetch", parents=common, help="download a public dataset, verify its checksums, import it")
    p.add_argument("name", metavar="NAME", help="cy101-bins, cy101-txt, icub-grasp or ijcai2016")
    p.add_argument("--mirror", help="a local folder or URL laid out like the shared data folder")
    p.add_argument("--dest", help="dataset directory to write (default: the user data directory)")
    p.add_argument("--cache", help="download cache (default: the user cache directory)")
    p.add_argument("--overwrite", action="store_true", help="replace the dataset if it exists")
    p.set_defaults(func=_cmd_data_fetch)

    p = dsub.add_parser("formats", parents=common, help="list the import formats and their options")
    p.set_defaults(func=_cmd_data_formats)

    p = dsub.add_parser("example", parents=common, help="import the bundled tiny example dataset (offline)")
    p.add_argument("dest", metavar="DEST", nargs="?", help="where to write it (default: data/example-FORMAT)")
    p.add_argument("--format", choices=("features-csv", "csv-wav"), default="csv-wav")
    p.add_argument("--overwrite", action="store_true", help="replace DEST if it exists")
    p.set_defaults(func=_cmd_data_example)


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


#: A ``--set`` value that starts like JSON: an array, an object, a quoted string or a number.
_LOOKS_LIKE_JSON = re.compile(r"\s*([\[{\"]|[-+]?\.?\d)")


def _parse_set(items: Sequence[str]) -> dict[str, Any]:
    """``KEY=VALUE`` pairs; VALUE is JSON, or a plain word (``pairing=mean-target``) taken as a string.

    A value that starts like JSON but does not parse (``C=1.O``, ``behaviors=[press,``) is an
    error: taken as a string, it would fail later with a confusing message, or not at all.
    """
    out: dict[str, Any] = {}
    for item in items:
        key, sep, raw = item.partition("=")
        if not sep or not key:
            raise SensorimotorError(f"--set {item!r}: expected KEY=VALUE (VALUE in JSON, or a plain string)")
        try:
            out[key] = json.loads(raw)
        except json.JSONDecodeError as exc:
            if _LOOKS_LIKE_JSON.match(raw):
                raise SensorimotorError(
                    f"--set {item}: VALUE is not valid JSON ({exc.msg} at character {exc.pos + 1}); "
                    'write numbers like 1.5, lists like ["a", "b"], strings in double quotes'
                ) from None
            out[key] = raw
    return out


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


@contextlib.contextmanager
def _removed_if_new_on_failure(out: Path, keep: Callable[[Path], bool] = lambda _: False) -> Iterator[None]:
    """Remove the directory ``out`` again if it is new and the block fails, unless ``keep(out)``.

    A model or a run stopped by a full disk (or anything else) leaves nothing where there was
    nothing; a run that checkpointed some units keeps them, so that it resumes.
    """
    import shutil

    try:
        existed = out.exists()
    except OSError:  # a name too long, a component that is a file: the command names it
        existed = True
    try:
        yield
    except BaseException:
        if not existed and out.is_dir() and not keep(out):
            shutil.rmtree(out, ignore_errors=True)
        raise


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


# -- simulation and plots -------------------------------------------------------------
def _cmd_simulate(args: argparse.Namespace) -> int:
    from sensorimotor.sim import generate
    from sensorimotor.sim.presets import get_preset

    check_workers(args.workers)
    overrides = _parse_set(args.set or [])
    preset = get_preset(args.preset)
    # Every option checked before the plan is announced, each error worded as reproduce's.
    for flag, value in (("--objects", args.objects), ("--trials", args.trials)):
        if value is not None and value < 1:
            raise SensorimotorError(f"{flag} {value}: expected an integer >= 1")
    try:
        generate.check_generation(args.preset, seed=args.seed, config_overrides=overrides)
    except InvalidOptionError as exc:
        if exc.name != "config":
            raise
        raise SensorimotorError(
            f"--set {exc.value}: preset {preset.name} has no option {exc.value!r}; valid keys: "
            f"{', '.join(generate.config_keys(args.preset))}"
        ) from None
    n_objects = args.objects or preset.n_objects
    n_trials = args.trials or preset.n_trials
    if not args.quiet:
        total = n_objects * len(preset.behaviors) * n_trials
        print(
            f"simulating {preset.name}: {n_objects} objects x {len(preset.behaviors)} behaviours x "
            f"{n_trials} trials = {total} interactions on {args.workers} worker(s) into {args.out}",
            file=sys.stderr,
        )
    report = generate.run_generation(
        args.preset,
        args.out,
        n_objects=args.objects,
        n_trials=args.trials,
        workers=args.workers,
        seed=args.seed,
        progress=not args.quiet,
        config_overrides=overrides,
    )
    resumed = f", {report.resumed} kept from an earlier run" if report.resumed else ""
    print(f"wrote {report.path}: {report.interactions} interactions ({report.generated} simulated now{resumed})")
    if report.generated:
        print(
            f"{report.sim_seconds:.1f} simulated s in {report.wall_seconds:.1f} wall s: "
            f"{report.realtime_factor:.1f} simulated s per wall s "
            f"({report.realtime_factor_per_worker:.1f} per worker, {report.workers} worker(s), "
            f"audio {'on' if report.audio else 'off'})"
        )
    return EXIT_OK


def _sanitised_filename(text: str) -> str:
    """``text`` as a safe file name: runs of other characters become ``_``."""
    import re

    return re.sub(r"[^A-Za-z0-9_.-]+", "_", text).strip("._") or "interaction"


def _check_out_file(path: Path, option: str) -> None:
    """A file to write: not a directory, and its folder exists or can be created (one line if not)."""
    from sensorimotor.experiments.runner import prepare_out_dir

    with contextlib.suppress(OSError):  # a name too long: prepare_out_dir below says so
        if path.is_dir():
            raise SensorimotorError(f"{option} {path}: is a directory; expected a file name")
    prepare_out_dir(path.parent, option=f"{option} {path}: its folder", keep=False)


def _cmd_plot_interaction(args: argparse.Namespace) -> int:
    from sensorimotor.data.store import atomic_write_bytes, open_dataset
    from sensorimotor.data.wav import write_wav
    from sensorimotor.report.figures import plot_interaction

    out = Path(args.out) if args.out else Path(f"{_sanitised_filename(args.id)}.png")
    _check_out_file(out, "--out")
    if args.wav:
        _check_out_file(Path(args.wav), "--wav")
    it = open_dataset(args.dataset).interaction(args.id)
    if args.wav:
        signal = it.signals.get(args.audio)
        if signal is None:
            found = ", ".join(sorted(it.signals)) or "none"
            raise SensorimotorError(f"interaction {args.id!r} has no {args.audio!r} stream (its streams: {found})")
        write_wav(Path(args.wav), signal.samples, signal.rate)
        print(f"wrote {args.wav} ({signal.duration:.2f} s at {signal.rate:g} Hz)")
    atomic_write_bytes(out, plot_interaction(it))
    print(f"wrote {out}")
    return EXIT_OK


def _add_sim_parsers(sub: argparse._SubParsersAction[argparse.ArgumentParser]) -> None:
    from sensorimotor.sim.presets import PRESETS

    common = [common_options()]
    p = sub.add_parser(
        "simulate",
        parents=common,
        help="generate a dataset with the simulated robot (resumes an interrupted run)",
        description="Presets. " + " ".join(f"{k}: {v.description}" for k, v in PRESETS.items()),
    )
    p.add_argument("preset", metavar="PRESET", help="one of: " + ", ".join(PRESETS))
    p.add_argument("--out", required=True, help="dataset directory to write (or to resume)")
    p.add_argument("--objects", type=int, help="number of objects (default: the preset's)")
    p.add_argument("--trials", type=int, help="trials per object and behaviour (default: the preset's)")
    p.add_argument("--workers", type=int, default=1, help="worker processes (default 1); same data for any value")
    p.add_argument("--seed", type=int, default=0, help="seed of the catalogue and every interaction (default 0)")
    p.add_argument("--set", action="append", metavar="KEY=VALUE", help="override a SimConfig field (JSON value)")
    p.set_defaults(func=_cmd_simulate)

    plot = sub.add_parser("plot", help="draw figures of datasets")
    psub = plot.add_subparsers(dest="plot_command", required=True, metavar="COMMAND")
    p = psub.add_parser("interaction", parents=common, help="an interaction's streams and spectrogram as a PNG")
    p.add_argument("dataset", metavar="DATASET")
    p.add_argument("id", metavar="ID", help="the interaction id, e.g. cup_01/lift/1")
    p.add_argument("--out", help="PNG file to write (default: the interaction's id as a file name, / and other "
                   "characters unsafe in one made _, with .png, in the current folder: cup_01_drop_1.png)")
    p.add_argument("--wav", metavar="PATH", help="also write the interaction's sound as a 16-bit WAV file")
    p.add_argument("--audio", default="audio", metavar="MODALITY", help="the sound stream for --wav (default audio)")
    p.set_defaults(func=_cmd_plot_interaction)


# -- demo and trained models ------------------------------------------------------------
#: Bump when the demo's data or configuration change, so an old cache is not reused (2: the
#: scenes' contact priorities of MuJoCo 4.1; 3: seeds derived by ``sensorimotor.seeding``).
#: The engine's version is part of the key too.
DEMO_VERSION = 3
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


def _print_sinapov_tables(metrics: dict[str, Any], reference: dict[str, Any]) -> None:
    t1 = metrics["table1"]
    conds = list(t1["average"])
    paper = reference.get("table1", {})
    head = f"{'behaviour':<10}" + "".join(f"{c:>22}" for c in conds)
    print(
        f"\nTable I: accuracy (%) with one behaviour, ours on {metrics['n_objects']} objects "
        "(in brackets the paper's, on 50 real objects)"
    )
    print(head)
    for b, row in t1.items():
        cells = []
        for c in conds:
            v = row.get(c)
            ours = 100 * (v["mean"] if isinstance(v, dict) else v) if v is not None else float("nan")
            p = paper.get(b, {}).get(c)
            cells.append(f"{ours:>14.1f}" + (f" ({p:5.1f})" if p is not None else " " * 8))
        print(f"{b:<10}" + "".join(cells))
    print(f"chance: {100 * metrics['chance']:.1f}%")
    ref_n = reference.get("accuracy_by_n_behaviors", {})
    print("\nFig. 11: accuracy (%) with 1..N behaviours (mean ± std over behaviour combinations)")
    for n, v in metrics["accuracy_by_n_behaviors"].items():
        p = ref_n.get(n)
        print(f"  {n}: {100 * v['mean']:5.1f} ± {100 * v['std']:4.1f}" + (f"   (paper {p})" if p is not None else ""))
    online = metrics["active_vs_random_by_k"]
    print("\nOnline recogniser: accuracy (%) after k behaviours, chosen / random order / best fixed order")
    for k, a, r, f in zip(online["k"], online["active"], online["random"], online["best_fixed"], strict=True):
        print(f"  k={k}: {100 * a:5.1f} / {100 * r:5.1f} / {100 * f:5.1f}")


def _cmd_demo(args: argparse.Namespace) -> int:
    import time

    from sensorimotor.experiments.runner import RESULTS_FILE, prepare_out_dir, run_experiment
    from sensorimotor.report import write_report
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
    _print_sinapov_tables(dict(result.metrics), dict(result.reference))
    print(f"\nwrote {Path(args.out) / RESULTS_FILE} and {page} in {time.perf_counter() - t0:.0f} s")
    return EXIT_OK


def _cmd_model_fit(args: argparse.Namespace) -> int:
    from sensorimotor.data.store import open_dataset
    from sensorimotor.experiments.runner import prepare_out_dir
    from sensorimotor.tasks.recognizer import InteractiveRecognizer

    prepare_out_dir(args.out, keep=False, kind="model")  # before the training, not after it
    dataset = open_dataset(args.data)
    if args.hold_out_trial is not None:
        trials = sorted({r.trial for r in dataset.records})
        if args.hold_out_trial not in trials:
            # Otherwise it would train on every trial, and `recognize --trial T` test on training data.
            raise SensorimotorError(
                f"--hold-out-trial {args.hold_out_trial}: {args.data} has no such trial; "
                f"its trials: {', '.join(map(str, trials))}"
            )
        keep = [t for t in trials if t != args.hold_out_trial]
        if not keep:
            raise SensorimotorError(f"--hold-out-trial {args.hold_out_trial}: no other trial left to train on")
        dataset = dataset.select(trial=keep)
    model = InteractiveRecognizer.fit(
        dataset,
        behaviors=args.behaviors.split(",") if args.behaviors else None,
        modalities=args.modalities.split(",") if args.modalities else None,
        k=_auto_or_count("--k", args.k),
        seed=args.seed,
    )
    with _removed_if_new_on_failure(Path(args.out)):
        out = model.save(args.out)
    weights = ", ".join(f"{b}/{m} {ctx['weight']:.2f} (k={ctx['k']})" for (b, m), ctx in model.contexts.items())
    print(f"trained on {len(dataset)} interactions of {len(model.classes)} objects; reliability weights: {weights}")
    print(f"wrote {out}")
    return EXIT_OK


def _cmd_model_recognize(args: argparse.Namespace) -> int:
    from sensorimotor.data.store import open_dataset
    from sensorimotor.tasks.recognizer import InteractiveRecognizer

    model = InteractiveRecognizer.load(args.model)
    dataset = open_dataset(args.data)
    available = {r.behavior: r.id for r in dataset.records if r.object == args.object and r.trial == args.trial}
    if not available:
        raise SensorimotorError(f"{args.data}: no interaction of object {args.object!r} with trial {args.trial}")
    order = None if args.order == "auto" else args.order.split(",")
    session = model.session()
    step = 0
    while True:
        left = [b for b in model.behaviors if b not in session.tried and b in available]
        if not left:
            break
        if order is None:
            pick, expected = session.suggest()
            if pick not in available:
                pick = min(left, key=lambda b: expected.get(b, float("inf")))
            why = "expected entropy " + ", ".join(f"{b} {expected[b]:.2f}" for b in left if b in expected)
        else:
            todo = [b for b in order if b in left]
            if not todo:
                break
            pick, why = todo[0], "given order"
        it = dataset.interaction(available[pick])
        session.observe(pick, {m: sig.samples for m, sig in it.signals.items()})
        step += 1
        top = ", ".join(f"{printable(o)} {p:.2f}" for o, p in session.top(3))
        print(printable(f"{step}. {pick:<8} ({why})") + f"\n   posterior: {top}")
    best = printable(session.top(1)[0][0]) if session.tried else "nothing tried"
    print(f"recognised: {best} (truth: {printable(args.object)})")
    return EXIT_OK


def _cmd_model_fit_active(args: argparse.Namespace) -> int:
    from sensorimotor.data.store import open_dataset
    from sensorimotor.experiments.runner import prepare_out_dir
    from sensorimotor.tasks.active_model import ActiveModel

    prepare_out_dir(args.out, keep=False, kind="model")  # before the training, not after it
    dataset = open_dataset(args.data)
    _require_active_data(dataset, args)
    model = ActiveModel.fit(
        dataset,
        query=args.query,
        buckets=args.buckets,
        behaviors=args.behaviors.split(",") if args.behaviors else None,
        modalities=args.modalities.split(",") if args.modalities else None,
        C=_auto_or_positive("--C", args.C),
        calibration=args.calibration,
        costs=args.costs,
        seed=args.seed,
        features=args.features,
        progress=not args.quiet,
    )
    with _removed_if_new_on_failure(Path(args.out)):
        out = model.save(args.out)
    costs = ", ".join(f"{b} {c:.2f}" for b, c in model.costs.items())
    print(f"trained on {len(dataset)} interactions for query {model.query!r} ({len(model.classes)} answers)")
    print(f"costs ({model.cost_source}): {costs}; best fixed order: {', '.join(model.fixed_order)}")
    print(f"wrote {out}")
    return EXIT_OK


def _require_active_data(dataset: Any, args: argparse.Namespace) -> None:
    """What ``reproduce active`` (and ``data info``) require of the data, for the model's query and selection."""
    from sensorimotor.experiments import get_experiment
    from sensorimotor.experiments.requirements import require_data

    experiment = get_experiment("active")
    chosen: dict[str, Any] = {"query": args.query, "buckets": args.buckets, "features": args.features}
    if args.behaviors:
        chosen["behaviors"] = args.behaviors.split(",")
    if args.modalities:
        chosen["modalities"] = args.modalities.split(",")
    config = experiment.make_config(chosen, quick=False, seed=args.seed)
    require_data(experiment, dataset, config)


def _auto_or_positive(flag: str, value: str) -> float | str:
    """``auto``, or a positive number, from a flag's text."""
    if value == "auto":
        return value
    try:
        number = float(value)
    except ValueError:
        number = float("nan")
    if not (math.isfinite(number) and number > 0):
        raise SensorimotorError(f"{flag} {value}: expected auto or a positive number")
    return number


def _auto_or_count(flag: str, value: str) -> int | str:
    """``auto``, or an integer >= 1, from a flag's text."""
    if value == "auto":
        return value
    if not re.fullmatch(r"[0-9]+", value) or int(value) < 1:
        raise SensorimotorError(f"{flag} {value}: expected auto or an integer >= 1")
    return int(value)


def _stop_rule(args: argparse.Namespace) -> Any:
    """``explore``'s stopping rule from its flags, each checked."""
    from sensorimotor.tasks.active import StopRule

    checks = (
        ("--confidence", args.confidence, 0 < args.confidence <= 1, "a number in (0, 1]"),
        ("--min-gain-per-cost", args.min_gain_per_cost, args.min_gain_per_cost >= 0, "a number >= 0"),
        ("--min-accuracy-gain", args.min_accuracy_gain, 0 <= args.min_accuracy_gain <= 1, "a number in [0, 1]"),
        ("--budget", args.budget, args.budget >= 0, "a number >= 0 (0: no budget)"),
    )
    for flag, value, ok, expected in checks:
        if not ok:
            raise SensorimotorError(f"{flag} {value}: expected {expected}")
    return StopRule(args.confidence, args.min_gain_per_cost, args.budget or float("inf"), args.min_accuracy_gain)


def _is_session_log(path: Path) -> bool:
    """Whether ``path`` is a session log that ``explore`` wrote (its first record is the session's)."""
    try:
        with path.open("rb") as fh:
            first = json.loads(fh.readline(1 << 20))
    except (OSError, ValueError, RecursionError):
        return False
    return isinstance(first, dict) and first.get("record") == "session"


def _check_session_out(out: Path, stems: list[Path]) -> None:
    """Before the exploration: ``out`` can be written, and what it would write replaces only ours.

    ``out`` may not be a dataset, a run or a saved model; a session log or figure of the same
    name may be replaced only if it is a session of ours (its ``.jsonl`` says so).
    """
    from sensorimotor.data.store import SCHEMA_FILE
    from sensorimotor.experiments.runner import RUN_FILE, prepare_out_dir

    prepare_out_dir(out, keep=False)  # a file, a read-only mount: one line now, not after the exploration
    for marker, what in ((SCHEMA_FILE, "a dataset"), (RUN_FILE, "a run"), ("model.json", "a saved model")):
        if (out / marker).is_file():
            raise SensorimotorError(
                f"--out {printable(str(out))}: is {what}; session logs go into a directory of their own "
                "(a new or empty one, or one of earlier sessions)"
            )
    for stem in stems:
        log, figure = stem.with_suffix(".jsonl"), stem.with_suffix(".png")
        taken = [p for p in (log, figure) if p.exists() or p.is_symlink()]
        if taken and not _is_session_log(log):
            raise SensorimotorError(
                f"--out {printable(str(out))}: {printable(taken[0].name)} exists and is not a session of ours; "
                "refusing to replace it: use another --out"
            )


def _cmd_explore(args: argparse.Namespace) -> int:
    import numpy as np

    from sensorimotor.data.store import atomic_write_bytes
    from sensorimotor.report.figures import exploration_figure
    from sensorimotor.tasks.active import POLICIES
    from sensorimotor.tasks.active_model import (
        ActiveModel,
        explore_object,
        first_unseen_trial,
        live_simulator,
        session_log,
    )

    model = ActiveModel.load(args.model)
    if args.query is not None and args.query != model.query:
        raise SensorimotorError(
            f"--query {args.query}: the model answers {model.query!r}; train one for {args.query!r} with "
            f"`sensorimotor model fit-active --data DATA --query {args.query} --out MODEL`"
        )
    if args.policy not in POLICIES:
        raise InvalidOptionError("--policy", args.policy, POLICIES)
    sim = live_simulator(model, args.scene, seed=args.seed)
    objects = args.objects.split(",") if args.objects else sim.objects[:1]
    unknown = [o for o in objects if o not in sim.objects]
    if unknown:
        raise InvalidOptionError("--objects", unknown[0], tuple(sim.objects))
    trial = args.trial or first_unseen_trial(model, args.seed)
    if trial < first_unseen_trial(model, args.seed):
        raise SensorimotorError(
            f"--trial {trial}: with seed {args.seed} that trial is in the model's training data; "
            f"use --trial {first_unseen_trial(model, args.seed)} or later, or another --seed"
        )
    rule = None if args.policy == "all" else _stop_rule(args)
    out = Path(args.out)
    _check_session_out(out, [out / f"{obj}-trial{trial}-{args.policy}" for obj in objects])
    correct = 0
    for obj in objects:
        truth = model.answers.get(obj)
        print(f"{obj} (trial {trial}, seed {args.seed}; query {model.query!r}, truth {truth}), policy {args.policy}:")

        def perform(behavior: str, obj: str = obj) -> dict[str, np.ndarray]:
            return {m: np.asarray(sig.samples) for m, sig in sim.perform(obj, behavior, trial).signals.items()}

        def show(step: Any) -> None:
            top = np.argsort(-step.posterior)[:3]
            belief = ", ".join(f"{model.classes[i]} {step.posterior[i]:.2f}" for i in top)
            print(f"  {step.behavior:<8} cost {step.cost:.2f} (spent {step.spent:.2f}; expected gain "
                  f"{step.gain_per_cost:.3f} bits per unit)  ->  {belief}")  # fmt: skip

        result = explore_object(model, perform, policy=args.policy, rule=rule, seed=args.seed, on_step=show)
        header = {"model": str(args.model), "scene": args.scene, "object": obj, "trial": trial, "seed": args.seed,
                  "policy": args.policy, "cost_unit": "s" if "duration" in model.cost_source else "cost",
                  "stop_rule": None if rule is None else {"confidence": rule.confidence,
                  "min_gain_per_cost": rule.min_gain_per_cost, "min_accuracy_gain": rule.min_accuracy_gain,
                  "budget": args.budget or None}}  # fmt: skip
        records = session_log(model, result, header=header, truth=truth)
        decision = records[-1]
        correct += bool(decision["correct"])
        verdict = {True: "correct", False: "wrong", None: "truth unknown"}[decision["correct"]]
        print(f"  answer: {decision['answer']} ({verdict}) after {decision['behaviors']} behaviour(s), "
              f"cost {decision['spent']:.2f}; stopped: {decision['stopped']}")  # fmt: skip
        stem = out / f"{obj}-trial{trial}-{args.policy}"
        lines = "".join(json.dumps(r) + "\n" for r in records)
        atomic_write_bytes(stem.with_suffix(".jsonl"), lines.encode())
        atomic_write_bytes(stem.with_suffix(".png"), exploration_figure(records))
        print(f"  wrote {stem}.jsonl and {stem}.png")
    if len(objects) > 1:
        print(f"{correct} of {len(objects)} answered correctly")
    return EXIT_OK


# -- benchmark ----------------------------------------------------------------------------------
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


def _add_dask_wait_option(p: Any) -> None:
    """``--dask-wait-for-workers`` (reproduce and benchmark, which take ``--scheduler``)."""
    p.add_argument(
        "--dask-wait-for-workers",
        type=float,
        metavar="SECONDS",
        help="(Dask) fail, keeping the finished units' checkpoints, once the cluster has had no worker for SECONDS "
        "(default: say so on stderr after 60 s without a worker, and go on waiting for one)",
    )


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(
        prog="sensorimotor",
        description="Recognise, categorise and order objects from what a robot feels and hears.",
    )
    parser.add_argument("--version", action="version", version=f"sensorimotor {__version__}")
    parser.add_argument("--quiet", dest="global_quiet", action="store_true", help="no progress output")
    parser.add_argument("--debug", dest="global_debug", action="store_true", help="show tracebacks of errors")
    sub = parser.add_subparsers(dest="command", required=True, metavar="COMMAND")
    _add_data_parser(sub)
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
    _add_sim_parsers(sub)
    _add_benchmark_parser(sub)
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
    model = sub.add_parser("model", help="train an online recogniser, and recognise with it")
    msub = model.add_subparsers(dest="model_command", required=True, metavar="COMMAND")
    p = msub.add_parser("fit", parents=common, help="train the sinapov2011 recogniser on a dataset; save arrays + JSON")
    p.add_argument("--data", required=True, help="a dataset directory with stream modalities")
    p.add_argument("--out", required=True, help="model directory to write (model.json, arrays.npz)")
    p.add_argument("--behaviors", help="comma-separated behaviours (default: all)")
    p.add_argument("--modalities", help="comma-separated stream modalities (default: all)")
    p.add_argument(
        "--k", default="auto", help="neighbours of the k-NN, or auto: chosen per context inside the training data"
    )
    p.add_argument("--seed", type=int, default=0, help="seed of the SOMs (default 0)")
    p.add_argument(
        "--hold-out-trial", type=int, metavar="T", help="train without trial T (to test `model recognize --trial T`)"
    )
    p.set_defaults(func=_cmd_model_fit)
    p = msub.add_parser(
        "recognize", parents=common, help="feed one object's interactions to a model, one behaviour at a time"
    )
    p.add_argument("model", metavar="MODEL", help="a directory written by `sensorimotor model fit`")
    p.add_argument("--data", required=True, help="dataset holding the test object's interactions")
    p.add_argument("--object", required=True, help="the test object's name (used only to pick its recordings)")
    p.add_argument("--trial", type=int, required=True, help="which trial of each behaviour to feed")
    p.add_argument(
        "--order", default="auto", help="auto (the model picks the next behaviour) or a comma-separated order"
    )
    p.set_defaults(func=_cmd_model_recognize)
    p = msub.add_parser(
        "fit-active", parents=common, help="train the model `explore` answers a query with (arrays + JSON)"
    )
    p.add_argument("--data", required=True, help="a dataset directory (the simulated preset's, for explore)")
    p.add_argument("--out", required=True, help="model directory to write (model.json, arrays.npz)")
    p.add_argument("--query", default="object", help="object, category, property:NAME or word:WORD (default object)")
    p.add_argument("--buckets", type=int, default=3, help="classes of a numeric property query (default 3)")
    p.add_argument("--behaviors", help="comma-separated behaviours (default: all)")
    p.add_argument("--modalities", help="comma-separated modalities (default: all)")
    p.add_argument("--costs", help="a behavior,cost CSV (default: mean recorded durations)")
    p.add_argument(
        "--C", default="auto", help="inverse regularisation, or auto: chosen per context inside the training data"
    )
    p.add_argument(
        "--calibration",
        choices=("temperature", "none"),
        default="temperature",
        help="calibrate the belief by a temperature per number of behaviours (default temperature)",
    )
    p.add_argument(
        "--features",
        choices=("binned", "minirocket"),
        default="binned",
        help="features of stream contexts: binned, or minirocket (fitted on the training streams; the peers extra) "
        "(default binned)",
    )
    p.add_argument("--seed", type=int, default=0, help="seed of the classifiers (default 0)")
    p.set_defaults(func=_cmd_model_fit_active)
    p = sub.add_parser(
        "explore",
        parents=common,
        help="closed loop: the simulated robot explores objects until the policy can answer the query",
    )
    p.add_argument("--model", required=True, help="a directory written by `sensorimotor model fit-active`")
    p.add_argument("--scene", required=True, help="the simulation preset the model was trained on")
    p.add_argument("--objects", help="comma-separated objects of the scene (default: its first)")
    p.add_argument("--query", help="the model's query (checked; a model answers the query it was trained for)")
    p.add_argument("--seed", type=int, default=0, help="seed of the live interactions and of the random policy")
    p.add_argument("--trial", type=int, help="trial number to perform (default: the first the model never saw)")
    p.add_argument("--policy", default="info-gain-per-cost", help="info-gain-per-cost (default), greedy-entropy, "
                   "random, best-fixed or all")  # fmt: skip
    p.add_argument("--confidence", type=float, default=0.9, help="stop at this belief in the top answer (0.9)")
    p.add_argument("--min-gain-per-cost", type=float, default=0.0, help="stop below this expected gain per cost")
    # The default is tasks.active.ACCURACY_GAIN_STOP (a test holds them equal; that module is slow to import).
    p.add_argument("--min-accuracy-gain", type=float, default=0.02,
                   help="stop when no untried behaviour is expected to raise the chance of a right answer by this "
                   "much per mean behaviour's cost (0.02: two points; 0: never)")  # fmt: skip
    p.add_argument("--budget", type=float, default=0.0, help="stop before exceeding this cost (0: none)")
    p.add_argument("--out", default="runs/explore", help="where the session logs and figures go (runs/explore)")
    p.set_defaults(func=_cmd_explore)
    return parser


def _quiet_broken_pipe() -> int:
    """The reader of stdout went away (``| head``): stop without a word, as a pipe's writer should."""
    import os

    # Python flushes stdout again at exit; point it at /dev/null so that flush cannot fail too.
    devnull = os.open(os.devnull, os.O_WRONLY)
    os.dup2(devnull, sys.stdout.fileno())
    return EXIT_BROKEN_PIPE


_default_showwarning = warnings.showwarning


def _show_warning(message: Warning | str, category: type[Warning], *args: Any, **kwargs: Any) -> None:
    """Our warnings as one ``warning: ...`` line on stderr; other libraries' as Python shows them."""
    if issubclass(category, SensorimotorWarning):
        print(f"warning: {message}", file=sys.stderr)
    else:
        _default_showwarning(message, category, *args, **kwargs)


def _writable_streams() -> None:
    """Let stdout and stderr write any text in any encoding (``PYTHONIOENCODING=ascii``, a C locale).

    A character the encoding lacks (``±`` in a headline, a name in another script) is written
    as a backslash escape instead of stopping a finished run with ``UnicodeEncodeError``.
    """
    for stream in (sys.stdout, sys.stderr):
        reconfigure = getattr(stream, "reconfigure", None)  # a test's StringIO has none, and needs none
        if reconfigure is not None:
            with contextlib.suppress(ValueError, OSError):  # a closed stream: nothing to do
                reconfigure(errors="backslashreplace")


def _closed_streams_to_devnull() -> None:
    """A standard stream closed by the caller (``>&-``) becomes ``os.devnull``: what is printed is lost, not the run.

    Python sets ``sys.stdout`` to ``None`` when file descriptor 1 is closed; every ``flush``
    would then fail after the work was done (``data import`` exited 1 after writing the dataset).
    """
    import os

    for name in ("stdout", "stderr"):
        if getattr(sys, name) is None:
            setattr(sys, name, open(os.devnull, "w", encoding="utf-8"))  # noqa: SIM115 - lives as long as the process


#: Arguments that name files or directories (the importers' file options included).
_PATH_ARGUMENTS = ("data", "dataset", "out", "dest", "src", "cache", "model", "wav", "mirror", "manifest")


def _argument_strings(args: argparse.Namespace) -> Iterator[tuple[str, str]]:
    """Every string the user gave, with its argument's name (``--out``, ``--data``)."""
    for dest, value in vars(args).items():
        if dest == "func":
            continue
        for item in value if isinstance(value, list | tuple) else [value]:
            if isinstance(item, str):
                yield dest, item


def _check_arguments_and_cwd(args: argparse.Namespace) -> None:
    """Before any work: every argument is valid UTF-8, and relative paths have a directory to be in.

    A file name with a byte that is not UTF-8 (``latin\xe9``) reaches Python as a surrogate,
    which Parquet, Zarr and JSON cannot write: it is refused here, not after ``run.json`` was.
    A working directory deleted under the shell cannot resolve relative paths (refused), and
    breaks worker processes, which start in it: with absolute paths only, work goes on from ``/``.
    """
    import os

    for dest, text in _argument_strings(args):
        if any("\ud800" <= ch <= "\udfff" for ch in text):
            raise SensorimotorError(
                f"--{dest.replace('_', '-')} {text.encode('utf-8', 'backslashreplace').decode()}: "
                "is not valid UTF-8 (a file name in another encoding?); rename it, or pass another"
            )
    try:
        os.getcwd()
    except FileNotFoundError:
        relative = [(d, t) for d, t in _argument_strings(args) if d in _PATH_ARGUMENTS and not os.path.isabs(t)]
        if relative:
            dest, text = relative[0]
            raise SensorimotorError(
                f"--{dest.replace('_', '-')} {printable(text)}: a relative path, but the current directory "
                "no longer exists (deleted?); cd to an existing directory, or pass absolute paths"
            ) from None
        os.chdir("/")  # worker processes start in the parent's directory


def _run_command(args: argparse.Namespace) -> int:
    """``args.func(args)``; a disk error without a file name (a write into an open file) names the output."""
    try:
        return int(args.func(args))
    except OSError as exc:
        where = next((getattr(args, a) for a in ("out", "dest") if isinstance(getattr(args, a, None), str)), None)
        if exc.filename is None and where is not None:
            exc.filename = where
        raise


def _ignore_ctrl_c_from_now() -> None:
    """Once a command's work is done and its last line printed, a Ctrl-C cannot change its status.

    Interpreter shutdown (worker pools and threads joined, files closed) takes a moment, and
    a Ctrl-C then killed a complete ``data import`` with status -2, as if it had failed.
    """
    import signal
    import threading

    if threading.current_thread() is threading.main_thread():
        signal.signal(signal.SIGINT, signal.SIG_IGN)


def main(argv: Sequence[str] | None = None) -> int:
    """The ``sensorimotor`` command; ``argv`` defaults to the process's arguments.

    Run as the process's command (``argv`` not given), Ctrl-C is ignored from the moment it
    returns: what remains is the interpreter's exit, and the status is the command's.
    """
    code = _main(argv)
    if argv is None:
        _ignore_ctrl_c_from_now()
    return code


def _main(argv: Sequence[str] | None) -> int:
    _closed_streams_to_devnull()
    _writable_streams()
    parser = build_parser()
    args = parser.parse_args(argv)
    # --quiet / --debug may come before the command too (sensorimotor --quiet experiments).
    args.quiet = bool(getattr(args, "quiet", False) or args.global_quiet)
    args.debug = bool(getattr(args, "debug", False) or args.global_debug)
    try:
        _check_arguments_and_cwd(args)
        # SIGTERM (kill PID, a batch system's time limit) unwinds like Ctrl-C: pools are stopped,
        # temporary files removed, and the run resumes later from its checkpoints.
        with sigterm_as_interrupt(), warnings.catch_warnings():
            warnings.showwarning = _show_warning
            code = _run_command(args)
            sys.stdout.flush()  # a closed pipe shows here, inside the handler, not at exit
        return code
    except BrokenPipeError:
        return _quiet_broken_pipe()
    except TerminatedError:
        print("terminated", file=sys.stderr)
        return EXIT_TERMINATED
    except KeyboardInterrupt:
        print("interrupted", file=sys.stderr)
        return 130
    except SensorimotorError as exc:
        if args.debug:
            raise
        # Notes say where it happened ("while simulating interaction ...").
        notes = [n.strip() for n in getattr(exc, "__notes__", ()) if n.strip()]
        # Escaped: a path or a name with a newline or an escape sequence stays one plain line.
        print("error: " + printable("; ".join([str(exc), *notes])), file=sys.stderr)
        return EXIT_PROBLEMS if isinstance(exc, SimulationError) else EXIT_USAGE
    except Exception as exc:
        # A dependency's or our own bug: still one line, the traceback only with --debug.
        if args.debug:
            raise
        disk = disk_error_line(exc)  # a full or read-only disk is the user's to fix, not a bug
        print(printable(f"error: {disk}" if disk else f"error: {one_line(exc)} (rerun with --debug for the traceback)"),
              file=sys.stderr)  # fmt: skip
        return EXIT_PROBLEMS


if __name__ == "__main__":
    sys.exit(main())
