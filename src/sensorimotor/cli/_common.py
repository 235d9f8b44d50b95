"""What the ``sensorimotor`` commands share: exit statuses, common options, ``--set`` and output cleanup."""

from __future__ import annotations

import argparse
import contextlib
import json
import re
import sys
from collections.abc import Callable, Iterator, Sequence
from pathlib import Path
from typing import Any

from sensorimotor.errors import SensorimotorError

EXIT_OK = 0
EXIT_PROBLEMS = 1
EXIT_USAGE = 2
#: Exit status after the reader of stdout closed the pipe (128 + SIGPIPE, as a shell reports it).
EXIT_BROKEN_PIPE = 141


def _print_json(obj: Any) -> None:
    json.dump(obj, sys.stdout, indent=2, sort_keys=False)
    sys.stdout.write("\n")


def common_options() -> argparse.ArgumentParser:
    """Options every command takes (a parent parser)."""
    common = argparse.ArgumentParser(add_help=False)
    common.add_argument("--quiet", action="store_true", help="no progress output")
    common.add_argument("--debug", action="store_true", help="show tracebacks of errors")
    return common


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


def _add_dask_wait_option(p: Any) -> None:
    """``--dask-wait-for-workers`` (reproduce and benchmark, which take ``--scheduler``)."""
    p.add_argument(
        "--dask-wait-for-workers",
        type=float,
        metavar="SECONDS",
        help="(Dask) fail, keeping the finished units' checkpoints, once the cluster has had no worker for SECONDS "
        "(default: say so on stderr after 60 s without a worker, and go on waiting for one)",
    )
