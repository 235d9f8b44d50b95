"""The ``sensorimotor`` command line.

Every user mistake ends with a one-line message naming the file, the field and what was
expected (exit status 2), never with a traceback; ``--debug`` shows the traceback anyway.

This package only parses and prints: :func:`main` and the parser are here, each group of
commands in a module of its own (:mod:`~sensorimotor.cli.data`, :mod:`~sensorimotor.cli.reproduce`,
:mod:`~sensorimotor.cli.simulate`, :mod:`~sensorimotor.cli.benchmark`, :mod:`~sensorimotor.cli.demo`,
:mod:`~sensorimotor.cli.model`, :mod:`~sensorimotor.cli.explore`), the work in the layers below.
"""

from __future__ import annotations

import argparse
import contextlib
import sys
import warnings
from collections.abc import Iterator, Sequence
from typing import Any

from sensorimotor import __version__
from sensorimotor.cli._common import (
    EXIT_BROKEN_PIPE,
    EXIT_OK,
    EXIT_PROBLEMS,
    EXIT_USAGE,
    _parse_set,
    common_options,
)
from sensorimotor.cli.benchmark import _add_benchmark_parser
from sensorimotor.cli.data import _add_data_parser
from sensorimotor.cli.demo import _add_demo_parser, _demo_cache
from sensorimotor.cli.explore import _add_explore_parser, _stop_rule
from sensorimotor.cli.model import _add_model_parsers
from sensorimotor.cli.reproduce import _add_reproduce_parsers, experiment_options
from sensorimotor.cli.simulate import _add_sim_parsers
from sensorimotor.errors import SensorimotorError, SensorimotorWarning, SimulationError, disk_error_line, one_line
from sensorimotor.processes import EXIT_TERMINATED, TerminatedError, sigterm_as_interrupt
from sensorimotor.wording import printable

__all__ = [
    "EXIT_BROKEN_PIPE",
    "EXIT_OK",
    "EXIT_PROBLEMS",
    "EXIT_USAGE",
    "_demo_cache",
    "_parse_set",
    "_stop_rule",
    "build_parser",
    "common_options",
    "experiment_options",
    "main",
]


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(
        prog="sensorimotor",
        description="Recognise, categorise and order objects from what a robot feels and hears.",
    )
    parser.add_argument("--version", action="version", version=f"sensorimotor {__version__}")
    parser.add_argument("--quiet", dest="global_quiet", action="store_true", help="no progress output")
    parser.add_argument("--debug", dest="global_debug", action="store_true", help="show tracebacks of errors")
    sub = parser.add_subparsers(dest="command", required=True, metavar="COMMAND")
    # In the order `sensorimotor --help` lists them.
    _add_data_parser(sub)
    _add_reproduce_parsers(sub)
    _add_sim_parsers(sub)
    _add_benchmark_parser(sub)
    _add_demo_parser(sub)
    _add_model_parsers(sub)
    _add_explore_parser(sub)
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


def _output_argument(args: argparse.Namespace) -> str | None:
    """The command's ``--out`` or ``--dest``, if it has one: what a disk error without a file name names."""
    return next((getattr(args, a) for a in ("out", "dest") if isinstance(getattr(args, a, None), str)), None)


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
            code = int(args.func(args))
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
        # A full or read-only disk is the user's to fix, not a bug.
        disk = disk_error_line(exc, where=_output_argument(args))
        print(printable(f"error: {disk}" if disk else f"error: {one_line(exc)} (rerun with --debug for the traceback)"),
              file=sys.stderr)  # fmt: skip
        return EXIT_PROBLEMS
