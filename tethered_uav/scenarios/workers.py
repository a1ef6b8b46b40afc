"""Worker processes that end with their command (``sweep --jobs``, ``montecarlo --workers``).

``pool(n)`` is a ``ProcessPoolExecutor`` whose workers leave SIGINT to the command, each lead a
process group of its own (with the compilers it starts), take SIGTERM and SIGHUP by their default action
(a results file a worker is saving is still held whole, ``io.results``) and, on Linux, get
SIGTERM when the command dies, even by SIGKILL (``PR_SET_PDEATHSIG``). When the command leaves the
block by an exception (``Terminated``, ``KeyboardInterrupt``, an error), the pending work is
cancelled and every worker's group is sent SIGTERM and the worker waited for (``TERM_WAIT``, then
SIGKILL), so none goes on writing after it and the command never waits for one that hangs. Results come
back through files (``Pool``), so that a worker ended mid-way leaves no half message in the pool's pipe.
``on_signals`` turns SIGTERM and SIGHUP into ``Terminated`` in the command's main thread.
"""
from __future__ import annotations

import contextlib
import ctypes
import functools
import os
import pickle
import shutil
import signal
import tempfile
import threading
from collections.abc import Callable, Iterable, Iterator
from typing import TYPE_CHECKING

from ..io.atomic import heeded

if TYPE_CHECKING:           # imported by pool(): concurrent.futures and multiprocessing are 10-20 ms of every command
    from concurrent.futures import Future, ProcessPoolExecutor

SIGNALS = (signal.SIGTERM, signal.SIGHUP)
TERM_WAIT = 10.0                        # s a worker has to end after SIGTERM before it is killed
PR_SET_PDEATHSIG = 1


class Terminated(BaseException):
    """SIGTERM or SIGHUP arrived (``signum``): the command ends its workers, then dies by it."""

    def __init__(self, signum: int):
        super().__init__(signal.Signals(signum).name)
        self.signum = signum


def _raise(signum: int, frame) -> None:
    raise Terminated(signum)


@contextlib.contextmanager
def on_signals() -> Iterator[None]:
    """SIGTERM and SIGHUP raise ``Terminated`` inside the block (main thread only; elsewhere as is; an
    ignored one stays ignored, ``heeded``)."""
    if threading.current_thread() is not threading.main_thread():
        yield
        return
    old = {s: signal.signal(s, _raise) for s in heeded(SIGNALS)}
    try:
        yield
    finally:
        for s, handler in old.items():
            signal.signal(s, signal.SIG_DFL if handler is None else handler)


def _start_worker(parent: int) -> None:
    """A worker's first act: SIGINT to the command, SIGTERM and SIGHUP as the system's, gone with its parent."""
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    os.setpgid(0, 0)                    # a group of its own, with the compilers it starts: ended as one
    for s in heeded(SIGNALS):
        signal.signal(s, signal.SIG_DFL)
    with contextlib.suppress(OSError, AttributeError):
        ctypes.CDLL(None, use_errno=True).prctl(PR_SET_PDEATHSIG, signal.SIGTERM)
    if os.getppid() != parent:          # the command died before the line above
        os._exit(1)


def _through_file(folder: str, fn: Callable, *args):
    """fn(*args) pickled into a new file of ``folder``, whose path is what the worker sends back. That message
    is a few hundred bytes, written to the pipe in one piece: a worker ended while sending cannot leave half
    of a large result in the pipe, where CPython's ProcessPoolExecutor would wait for the rest for ever and
    hold the command's exit (seen as a hung ``montecarlo`` after Ctrl-C, about one time in thirty)."""
    fd, path = tempfile.mkstemp(dir=folder, suffix=".pickle")
    with os.fdopen(fd, "wb") as fh:
        pickle.dump(fn(*args), fh, pickle.HIGHEST_PROTOCOL)
    return path


def _read(path: str):
    with open(path, "rb") as fh:
        value = pickle.load(fh)
    os.unlink(path)
    return value


class _Result:
    def __init__(self, future: Future):
        self._future = future

    def result(self):
        return _read(self._future.result())


class Pool:
    """``submit(fn, *args).result()`` and ``map(fn, items)`` in the worker processes, each result handed back
    through a file (``_through_file``)."""

    def __init__(self, executor: ProcessPoolExecutor, folder: str):
        self.executor, self._folder = executor, folder

    def submit(self, fn: Callable, *args) -> _Result:
        return _Result(self.executor.submit(_through_file, self._folder, fn, *args))

    def map(self, fn: Callable, items: Iterable) -> Iterator:
        return map(_read, self.executor.map(functools.partial(_through_file, self._folder, fn), items))


@contextlib.contextmanager
def pool(workers: int) -> Iterator[Pool]:
    """``workers`` processes; on any exception out of the block, cancelled, terminated and reaped."""
    from concurrent.futures import ProcessPoolExecutor
    ex = ProcessPoolExecutor(workers, initializer=_start_worker, initargs=(os.getpid(),))
    folder = tempfile.mkdtemp(prefix="tethered-uav-results-")
    try:
        yield Pool(ex, folder)
    except BaseException:
        processes = list((getattr(ex, "_processes", None) or {}).values())
        ex.shutdown(wait=False, cancel_futures=True)
        for p in processes:
            with contextlib.suppress(OSError, ValueError, TypeError):
                os.killpg(p.pid, signal.SIGTERM)
            with contextlib.suppress(OSError, ValueError, AttributeError):
                p.terminate()           # one that has not yet made its own group (killpg found none)
        for p in processes:
            with contextlib.suppress(OSError, ValueError, AssertionError):
                p.join(TERM_WAIT)
                if p.is_alive():        # one that does not end by SIGTERM: killed, it and its group
                    with contextlib.suppress(OSError):
                        os.killpg(p.pid, signal.SIGKILL)
                    p.kill()
                    p.join()
        raise
    else:
        ex.shutdown(wait=True)
    finally:
        shutil.rmtree(folder, ignore_errors=True)
