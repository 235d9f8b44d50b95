"""``sensorimotor simulate`` and ``sensorimotor plot``: the simulated robot's datasets, and figures of them."""

from __future__ import annotations

import argparse
import contextlib
import sys
from pathlib import Path

from sensorimotor.cli._common import EXIT_OK, _parse_set, common_options
from sensorimotor.errors import InvalidOptionError, SensorimotorError
from sensorimotor.processes import check_workers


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
