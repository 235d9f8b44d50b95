"""The package's small exception hierarchy.

Every error a user can cause (a malformed file, an unknown id, a bad option) is a
:class:`SensorimotorError`; the CLI prints its message without a traceback.
"""

from __future__ import annotations

from collections.abc import Sequence
from os import PathLike
from typing import Any


def _rebuild(cls: type[BaseException], args: tuple[Any, ...]) -> BaseException:
    """An exception of ``cls`` with ``args``, made without calling its ``__init__`` (for unpickling)."""
    exc = cls.__new__(cls, *args)
    exc.args = args
    return exc


class SensorimotorError(Exception):
    """Base class of every error caused by user input or user data.

    Instances pickle whatever their ``__init__`` takes: errors raised in worker processes or on
    Dask workers come back to the parent as themselves.
    """

    def __reduce__(self) -> tuple[Any, ...]:
        # The default reduce calls cls(*self.args), which fails for an __init__ that builds its
        # message from other parameters (DataFormatError's path, where, expected): a worker's
        # error then breaks the process pool instead of reaching the user. Rebuild without
        # __init__ instead; the state (fields, notes, ImportError's name and path) comes back
        # through the base class's __setstate__.
        reduced = super().__reduce__()
        state = reduced[2] if len(reduced) > 2 else None
        return (_rebuild, (type(self), self.args), state)


def one_line(exc: BaseException) -> str:
    """An exception as one line: its type, its message's lines joined with "; ", and its notes.

    For errors that come from a dependency (a MuJoCo XML error is three lines), so that the CLI
    can still report them in a line of its own.
    """
    lines = [ln.strip() for ln in str(exc).splitlines() if ln.strip()]
    lines += [n.strip() for n in getattr(exc, "__notes__", ()) if n.strip()]
    return f"{type(exc).__name__}: " + "; ".join(lines) if lines else type(exc).__name__


#: What the disk said, for the errors a person can act on (``errno`` name -> words and a fix).
_DISK_ERRORS = {
    "ENOSPC": ("no space left on the device", "free some space, or write elsewhere (--out)"),
    "EDQUOT": ("the disk quota is used up", "free some space, or write elsewhere (--out)"),
    "EROFS": ("the file system is read-only", "write elsewhere (--out)"),
    "EACCES": ("permission denied", "write elsewhere (--out), or change the folder's permissions"),
    "EPERM": ("operation not permitted", "write elsewhere (--out), or change the folder's permissions"),
}


def disk_error_line(exc: BaseException, *, where: str | None = None) -> str | None:
    """A full, read-only or forbidden disk as one line naming the path and the cause, else None.

    ``[Errno 28] No space left on device: '/runs/x/results.json'`` becomes
    ``/runs/x/results.json: no space left on the device (ENOSPC); free some space, or write
    elsewhere (--out)``. Paths are shown escaped, so a newline in one cannot break the line.
    ``where`` (the command's output) is named when the error has no file name, as a write
    into an open file has none.
    """
    import errno as errno_names

    code = getattr(exc, "errno", None)
    name = errno_names.errorcode.get(code) if isinstance(code, int) else None
    if not isinstance(exc, OSError) or name not in _DISK_ERRORS:
        return None
    words, fix = _DISK_ERRORS[name]
    path = exc.filename if exc.filename is not None else where
    if path is None:  # a stream: the terminal's output redirected to a full disk, say
        return f"writing the output: {words} ({name}); free some space, or send the output elsewhere"
    shown = path if isinstance(path, str) and path.isprintable() else repr(path)
    return f"{shown}: {words} ({name}); {fix}"


def check_positive_integer(name: str, value: object, what: str = "") -> None:
    """Raise a one-line :class:`SensorimotorError` unless ``value`` is an integer >= 1 (not a bool).

    ``what`` says what the number counts, for the message (``"worker processes"``).
    """
    import numbers

    from sklearn.utils import check_scalar  # here: the command line starts without scikit-learn

    try:
        if isinstance(value, bool):  # True is an Integral
            raise TypeError(name)
        check_scalar(value, name, numbers.Integral, min_val=1)
    except (TypeError, ValueError):
        suffix = f" ({what})" if what else ""
        given = f"{name} {value!r}" if name.startswith("--") else f"{name}={value!r}"  # a flag, or a key
        raise SensorimotorError(f"{given}: expected an integer >= 1{suffix}") from None


class SimulationError(SensorimotorError):
    """The physics engine failed while simulating one interaction (the message names it)."""


class DataFormatError(SensorimotorError, ValueError):
    """A file or record does not have the expected content.

    Parameters
    ----------
    path : str or path-like or None
        The file (or directory) that holds the problem.
    where : str or None
        Where in it: ``"line 12"``, ``"key 'rate'"``, ``"row 3, column 'trial'"``.
    expected : str
        What was expected there, and ideally what was found.
    """

    def __init__(self, path: str | PathLike[str] | None, where: str | None, expected: str) -> None:
        self.path = None if path is None else str(path)
        self.where = where
        self.expected = expected
        parts = [p for p in (self.path, where) if p]
        prefix = ": ".join(parts)
        super().__init__(f"{prefix}: {expected}" if prefix else expected)


class ChecksumError(DataFormatError):
    """A file or array does not match its recorded SHA-256 sum."""


class DatasetNotFoundError(SensorimotorError, FileNotFoundError):
    """A path that should hold a dataset does not."""


class DataRequirementError(SensorimotorError, ValueError):
    """A dataset lacks what an experiment needs (raised before any work).

    Parameters
    ----------
    experiment : str
        The experiment's name.
    dataset : str
        The dataset (its directory, or its name when in memory).
    problems : sequence of str
        One line per unmet requirement: what is missing and which ``--set`` or importer
        option would fix it; joined with "; " into the message's one line.
    """

    def __init__(self, experiment: str, dataset: str, problems: Sequence[str]) -> None:
        self.experiment = experiment
        self.dataset = dataset
        self.problems = tuple(problems)
        super().__init__(f"{dataset}: cannot run {experiment}: " + "; ".join(self.problems))


class InvalidOptionError(SensorimotorError, ValueError):
    """An option was given a value outside its allowed set.

    The message lists the allowed values.
    """

    def __init__(self, name: str, value: object, allowed: object) -> None:
        self.name = name
        self.value = value
        allowed_list = ", ".join(repr(a) for a in allowed)  # type: ignore[attr-defined]
        super().__init__(f"{name}={value!r} is not one of: {allowed_list}")


class SensorimotorWarning(UserWarning):
    """Something was wrong but could be recovered from (a damaged checkpoint was recomputed).

    The CLI prints these as one ``warning: ...`` line.
    """
