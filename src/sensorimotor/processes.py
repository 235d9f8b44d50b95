"""Worker processes that end with their parent, and SIGTERM as a clean stop.

The experiment runner and the dataset generator run work in ``spawn`` process pools. A
worker left behind when its parent is killed (``kill -9``, an out-of-memory kill, a closed
terminal) would go on computing for nobody, and keep the resource tracker alive with it;
:func:`init_worker` makes each worker end with its parent. :func:`stop_pool` ends a pool's
workers at once when the parent stops early, and :func:`sigterm_as_interrupt` turns SIGTERM
into :class:`TerminatedError`, unwound like Ctrl-C, so that ``kill PID`` cleans up as well.
"""

from __future__ import annotations

import contextlib
import ctypes
import os
import signal
import sys
import threading
import time
from collections.abc import Iterator
from concurrent.futures import ProcessPoolExecutor
from typing import Any

from sensorimotor.errors import check_positive_integer

#: ``prctl`` option of Linux: the signal a process receives when its parent dies.
PR_SET_PDEATHSIG = 1
#: How often a worker without ``prctl`` checks that its parent is still there (seconds).
PARENT_POLL_S = 0.5
#: Exit status of a worker that ends because its parent is gone.
EXIT_PARENT_GONE = 1
#: Seconds a worker of a stopped pool gets to end after SIGTERM, before SIGKILL.
STOP_GRACE_S = 3.0
#: Exit status after SIGTERM (128 + 15, as a shell reports it).
EXIT_TERMINATED = 128 + signal.SIGTERM


def check_workers(workers: int | None, option: str = "--workers") -> None:
    """``workers`` is None (a default) or an integer >= 1: 0 and negatives are errors, not defaults."""
    if workers is not None:
        check_positive_integer(option, workers, "worker processes")


class TerminatedError(KeyboardInterrupt):
    """SIGTERM arrived. A :class:`KeyboardInterrupt`, so that it unwinds like Ctrl-C does."""


def _set_parent_death_signal() -> bool:
    """Ask Linux to SIGKILL this process when its parent dies; False where that is not available."""
    if not sys.platform.startswith("linux"):
        return False
    try:
        libc = ctypes.CDLL(None, use_errno=True)
        return int(libc.prctl(PR_SET_PDEATHSIG, int(signal.SIGKILL), 0, 0, 0)) == 0
    except (OSError, AttributeError):
        return False


def _watch_parent(parent_pid: int) -> None:
    # Orphans are re-parented (to init or a subreaper), so a new parent PID means ours died.
    while os.getppid() == parent_pid:
        time.sleep(PARENT_POLL_S)
    os._exit(EXIT_PARENT_GONE)


def exit_with_parent(parent_pid: int) -> None:
    """Make the calling process end when its parent, process ``parent_pid``, does.

    On Linux the kernel sends SIGKILL (``prctl(PR_SET_PDEATHSIG)``), which works even while
    the worker is inside C code that holds the GIL. Elsewhere a daemon thread polls the parent
    PID every :data:`PARENT_POLL_S` seconds.

    Linux sends the signal when the parent *thread* that started the worker ends, so a pool
    must be created and used by one thread (as the runner's and the generator's are: their
    workers are spawned by ``submit`` in the thread that iterates over the results).

    Parameters
    ----------
    parent_pid : int
        The PID of the process that started this one (``os.getpid()`` there).
    """
    if _set_parent_death_signal():
        # The parent may have died before prctl took effect; then nobody would signal us.
        if os.getppid() != parent_pid:
            os._exit(EXIT_PARENT_GONE)
        return
    threading.Thread(target=_watch_parent, args=(parent_pid,), name="parent-watch", daemon=True).start()


def init_worker(parent_pid: int) -> None:
    """Initializer of a pool's worker processes (``initargs=(os.getpid(),)``).

    The worker ends with its parent, and ignores SIGINT: Ctrl-C reaches the whole process
    group, and it is the parent that stops the pool (:func:`stop_pool`), without a traceback
    from every worker.
    """
    exit_with_parent(parent_pid)
    signal.signal(signal.SIGINT, signal.SIG_IGN)


def stop_pool(pool: ProcessPoolExecutor, *, grace_s: float = STOP_GRACE_S) -> None:
    """End ``pool`` now: cancel the tasks not started and end its workers (running tasks are lost).

    ``shutdown(wait=True)`` would wait for the running tasks to finish, minutes after the
    user asked to stop; their results would be thrown away anyway.
    """
    # concurrent.futures has no public way to reach the workers before Python 3.14
    # (terminate_workers); _processes has held them since 3.2.
    processes = list((getattr(pool, "_processes", None) or {}).values())
    pool.shutdown(wait=False, cancel_futures=True)
    for p in processes:
        with contextlib.suppress(Exception):
            p.terminate()
    deadline = time.monotonic() + grace_s
    for p in processes:
        with contextlib.suppress(Exception):
            p.join(max(0.0, deadline - time.monotonic()))
            if p.is_alive():
                p.kill()
                p.join(1.0)
    with contextlib.suppress(Exception):
        pool.shutdown(wait=True)  # joins the pool's manager thread, quick now that its workers are gone


def _raise_terminated(signum: int, frame: Any) -> None:
    raise TerminatedError(f"signal {signum}")


@contextlib.contextmanager
def signal_handled(signum: int, handler: Any) -> Iterator[None]:
    """Within the block, signal ``signum`` goes to ``handler`` (a function, ``SIG_IGN`` or ``SIG_DFL``).

    The previous handler is restored afterwards. Outside the main thread, where no signal
    handler can be set, the block runs as it is.
    """
    if threading.current_thread() is not threading.main_thread():
        yield
        return
    previous = signal.signal(signum, handler)
    try:
        yield
    finally:
        signal.signal(signum, previous)


@contextlib.contextmanager
def sigterm_as_interrupt() -> Iterator[None]:
    """Within the block, SIGTERM raises :class:`TerminatedError` (in the main thread only).

    Cleanup code written for Ctrl-C (``finally``, ``except KeyboardInterrupt``) then runs for
    ``kill PID`` too: pools are stopped, temporary files removed. The previous handler is
    restored afterwards.
    """
    with signal_handled(signal.SIGTERM, _raise_terminated):
        yield


__all__ = [
    "EXIT_TERMINATED",
    "TerminatedError",
    "check_workers",
    "exit_with_parent",
    "init_worker",
    "signal_handled",
    "sigterm_as_interrupt",
    "stop_pool",
]
