"""``sensorimotor data ...``: import, fetch, inspect, export, validate and migrate datasets."""

from __future__ import annotations

import argparse
import sys
from pathlib import Path
from typing import Any

from sensorimotor.cli._common import EXIT_OK, EXIT_PROBLEMS, _print_json, common_options
from sensorimotor.errors import SensorimotorError
from sensorimotor.wording import plural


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


def _cmd_data_migrate(args: argparse.Namespace) -> int:
    from sensorimotor.data.migrate import migrate_dataset
    from sensorimotor.progress import progress

    def bar(items: Any, total: int, desc: str) -> Any:
        return progress(items, total=total, desc=desc, enabled=not args.quiet)

    report = migrate_dataset(args.src, args.dest, overwrite=args.overwrite, progress=bar)
    if args.json:
        _print_json(report.to_json())
    else:
        print(
            f"wrote {report.dest}: format {report.from_version} -> {report.to_version}, "
            f"{plural(report.interactions, 'interaction')}, {report.arrays} arrays checked; "
            f"fingerprint {report.fingerprint[:16]} as the source's"
        )
    return EXIT_OK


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

    p = dsub.add_parser(
        "migrate", parents=common, help="write a dataset in the current store format, and check it is unchanged"
    )
    p.add_argument("src", metavar="SRC", help="a stored dataset (of any format this version reads)")
    p.add_argument("dest", metavar="DEST", help="the dataset directory to write")
    p.add_argument("--overwrite", action="store_true", help="replace DEST if it is a dataset of ours")
    p.add_argument("--json", action="store_true", help="print the report as JSON")
    p.set_defaults(func=_cmd_data_migrate)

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
