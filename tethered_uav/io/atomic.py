"""Atomic writes for every file the package writes: results, figures, animations, reports.

A file is written into a temporary file beside it, closed and renamed over it, with
SIGINT, SIGTERM and SIGHUP held back meanwhile (``held_signals``; they act once the file is in
place). A full disk, an interruption or a kill therefore leaves either the previous complete
file or the new one, never a cut file under the real name; a failure is one ``OutputError``
line naming the file. The files are not forced to the disk (no fsync): a kill leaves the page
cache to the kernel, which writes it back; only a power loss within seconds of a write could lose
it, and a seeded run is written again by running it again. A C1 run's 1.5 MB CSV took 0.1-0.2 s
of fsync on this project's machine, a quarter of a warm ``tethered-uav run C1``. The temporary
files are named ``.NAME.PID.XXXX.tethered-uav-tmp.EXT`` (the extension kept for writers that read
it): the next write of NAME removes those whose process is gone (a SIGKILL cannot be held). New
files follow the umask, as other programs'.
"""
from __future__ import annotations

import contextlib
import glob
import os
import signal
import tempfile
import threading
from collections.abc import Callable, Iterable, Iterator, Sequence
from pathlib import Path
from typing import IO

from ..errors import OutputError

TMP_MARK = ".tethered-uav-tmp"
HELD = (signal.SIGINT, signal.SIGTERM, signal.SIGHUP)
"""The signals held back while files are written and renamed into place."""


def check_folder(folder: str | Path, what: str = "") -> Path:
    """folder, if it is (or can be made as) a writable folder; else one OutputError line naming it
    (after ``what``, e.g. the option). Only a probe file is created (and removed) in it or in its
    nearest existing parent."""
    folder = Path(folder)
    where = f"{what} {folder}".strip()
    probe = folder
    while not probe.exists() and probe != probe.parent:
        if probe.is_symlink():
            raise OutputError(f"{where}: {probe} is a broken symbolic link, not a folder")
        probe = probe.parent
    if not probe.is_dir():
        raise OutputError(f"{where}: {'it' if probe == folder else probe} is a file, not a folder")
    try:
        tempfile.TemporaryFile(dir=probe, prefix=".probe-").close()
    except OSError as err:
        raise OutputError(f"{where}: cannot write into {probe} ({err.strerror or err})") from None
    return folder


def check_file(path: str | Path, what: str = "") -> Path:
    """path, if a file can be written there (``check_folder`` of its folder, not a folder itself)."""
    path = Path(path)
    where = f"{what} {path}".strip()
    if path.is_dir():
        raise OutputError(f"{where}: is a folder, not a file")
    if path.exists() and not os.access(path, os.W_OK):
        raise OutputError(f"{where}: is not writable")
    check_folder(path.parent, f"{where}: its folder")
    return path


def check_files(paths: Iterable[Path], what: str = "") -> None:
    """``check_file`` of each path: every output place of a command, before it computes anything."""
    for p in paths:
        check_file(p, what)


def heeded(signals: tuple[int, ...]) -> list[int]:
    """The signals of ``signals`` that this process does not ignore: one that it inherited ignored (SIGHUP
    under ``nohup``) stays ignored, as the one who started it asked."""
    return [s for s in signals if signal.getsignal(s) is not signal.SIG_IGN]


@contextlib.contextmanager
def held_signals() -> Iterator[None]:
    """SIGINT, SIGTERM and SIGHUP recorded, not acted on, until the block ends; then the first one
    is raised again with the previous handlers back (SIGTERM and SIGHUP end the process, or raise
    ``Terminated`` in the command line; SIGINT raises KeyboardInterrupt). Only the main thread can
    hold them; elsewhere the block runs as it is."""
    if threading.current_thread() is not threading.main_thread():
        yield
        return
    caught: list[int] = []
    old = {s: signal.signal(s, lambda number, frame: caught.append(number)) for s in heeded(HELD)}
    try:
        yield
    finally:
        for s, handler in old.items():
            signal.signal(s, signal.SIG_DFL if handler is None else handler)
        if caught:
            signal.raise_signal(caught[0])


def _alive(pid: int) -> bool:
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    except PermissionError:
        return True
    return True


def clean_stale(path: Path) -> None:
    """Remove the temporary files of path left by processes that are gone."""
    prefix = f".{path.name}."
    for tmp in path.parent.glob(f"{glob.escape(prefix)}*{TMP_MARK}*"):
        pid = tmp.name[len(prefix):].split(".", 1)[0]
        if pid.isdigit() and not _alive(int(pid)):
            with contextlib.suppress(OSError):
                tmp.unlink()


def _umask() -> int:
    mask = os.umask(0o022)
    os.umask(mask)
    return mask


def _new(path: Path) -> Path:
    """A new, empty temporary file for path (mode 0666 less the umask)."""
    path.parent.mkdir(parents=True, exist_ok=True)
    clean_stale(path)
    fd, tmp = tempfile.mkstemp(prefix=f".{path.name}.{os.getpid()}.", suffix=f"{TMP_MARK}{path.suffix}",
                               dir=path.parent)
    os.fchmod(fd, 0o666 & ~_umask())
    os.close(fd)
    return Path(tmp)


def _failed(path: Path, err: OSError) -> OutputError:
    return OutputError(f"{path}: cannot write: {err.strerror or err}; any previous {path.name} is kept")


def temporary(path: Path, write: Callable[[IO], None], binary: bool = False) -> Path:
    """write(file) into a temporary file beside path, closed; its path. A failure (a full
    disk) removes it and raises one OutputError line."""
    tmp = _new(path)
    try:
        with open(tmp, "wb" if binary else "w", **({} if binary else {"newline": "", "encoding": "utf-8"})) as fh:
            write(fh)
    except OSError as err:
        tmp.unlink()
        raise _failed(path, err) from None
    except BaseException:
        tmp.unlink()
        raise
    return tmp


def commit(pairs: Sequence[tuple[Path, Path]]) -> None:
    """Rename each temporary file over its path, in order."""
    try:
        for tmp, path in pairs:
            os.replace(tmp, path)
    finally:
        for tmp, _ in pairs:
            if tmp.exists():
                tmp.unlink()


def write_file(path: str | Path, write: Callable[[IO], None], binary: bool = False) -> Path:
    """write(file) into path, atomically."""
    path = check_file(path)
    with held_signals():
        commit([(temporary(path, write, binary), path)])
    return path


def write_all(items: Sequence[tuple[Path, Callable[[IO], None], bool]]) -> None:
    """(path, write, binary) of files that belong together: all written to temporary files, then
    all renamed into place (a failure of any keeps every previous one)."""
    check_files(p for p, _, _ in items)
    with held_signals():
        done: list[tuple[Path, Path]] = []
        try:
            for path, write, binary in items:
                done.append((temporary(path, write, binary), path))
        except BaseException:
            for tmp, _ in done:
                tmp.unlink(missing_ok=True)
            raise
        commit(done)


def write_text(path: str | Path, text: str) -> Path:
    """text into path, atomically (as every results file)."""
    return write_file(path, lambda fh: fh.write(text))


def save_figure(fig, path: str | Path, **options) -> Path:
    """A Matplotlib figure into path (its format from the extension), atomically."""
    path = Path(path)
    return write_file(path, lambda fh: fig.savefig(fh, format=path.suffix[1:], **options), binary=True)


@contextlib.contextmanager
def atomic_path(path: str | Path) -> Iterator[Path]:
    """A temporary path (with path's extension) for a long writer that takes a file name (signals act
    meanwhile); renamed over path when the block ends without an error, removed otherwise (an
    OSError: one OutputError line)."""
    path = check_file(path)
    tmp = _new(path)
    try:
        yield tmp
    except OSError as err:
        tmp.unlink(missing_ok=True)
        raise _failed(path, err) from None
    except BaseException:
        tmp.unlink(missing_ok=True)
        raise
    with held_signals():
        commit([(tmp, path)])
