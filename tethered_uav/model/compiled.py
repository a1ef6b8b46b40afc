"""Load the generated CasADi function groups as compiled C, and call them cheaply.

``load_group`` compiles ``generated/NAME.c`` once into a content-keyed shared library in
a cache directory (``$TETHERED_UAV_CACHE`` or ``~/.cache/tethered_uav``) and falls back to
the serialized ``FUNCNAME.casadi`` files (CasADi virtual machine) when no C compiler works.
Beside each library ``LIB.so.sha256`` holds its size and SHA-256: a library that does not match
(cut, damaged, or written by a process that was killed) is rebuilt before it is loaded, and one
that fails to load is rebuilt once, then reported (``CacheError``). ``LIB.so.lock`` lets one process
build a library while the others wait for it.
``remembered`` loads a function's library by a key of what built it, without building it again.
``FastFunction`` evaluates one function through preallocated numpy buffers.
"""
from __future__ import annotations

import contextlib
import functools
import hashlib
import json
import os
import shlex
import shutil
import subprocess
import sys
import tempfile
import threading
import warnings
from collections.abc import Callable, Iterator
from pathlib import Path
from typing import TypeVar

import casadi
import numpy as np

from ..errors import CacheError

# -freciprocal-math lets the compiler divide once by a repeated denominator and multiply
# (CasADi writes every x * (1/y) back as x / y): results move by rounding only, and f_taut
# takes 304 -> 279 ns per C call.
# -Wall -Wextra: the compiler's warnings are kept beside each library (``compiler_warnings``; the generated
# groups have none, tests/test_codegen.py)
# -fno-schedule-insns2: no instruction scheduling after register allocation (an out-of-order core reorders them
# itself): C1's closed loop compiles in 2.1 s instead of 2.6 s (C2's 2.3 s instead of 2.6 s) and runs as fast
# (C1 55.5 / 54.9 ms, C2 79.3 / 79.6 ms, f_taut the same to noise); at -O1 the pass is off anyway
CFLAGS = ("-O3", "-fno-schedule-insns2", "-freciprocal-math", "-fPIC", "-shared", "-std=c99", "-Wall", "-Wextra")
LDLIBS = ("-lm",)
# CasADi's helpers (casadi_sq, casadi_copy, ...) static, so that the compiler inlines them instead of
# calling them through the PLT of the -fPIC library (C1's rollout: 2-5 % of its time in such calls)
CODEGEN = {"static_aux": True}

# ``remembered``'s mode: "on" loads a remembered library (the ``tethered-uav`` program's default); "off" builds the
# function every time (the default of Python code, which may change the package's objects at run time); "check"
# builds it on a hit too and fails unless the library is the one remembered (the test suite's setting)
MEMO = "TETHERED_UAV_MEMO"
MEMO_MODES = ("on", "off", "check")

T = TypeVar("T")
_LOADED: dict[tuple[Path, str], dict[str, casadi.Function]] = {}
_LOCK = threading.Lock()


class CompilerMissingWarning(UserWarning):
    """No working C compiler: the slower CasADi virtual machine is used instead."""


class CacheUnusable(OSError):
    """The compile cache folder is not a folder or cannot be made."""


def _fallback_message(what: str, err: Exception) -> str:
    """The warning of a fall back to the virtual machine (the same text for every library when
    the cache folder is the cause, so that it is shown once)."""
    if isinstance(err, CacheUnusable):
        return f"{err}: the CasADi virtual machine is used instead (slower)"
    return f"could not compile {what}: {err}. Falling back to the CasADi virtual machine (slower)."


def require(path: Path) -> Path:
    """path, or FileNotFoundError naming it and the command that writes it."""
    if not path.is_file():
        raise FileNotFoundError(f"generated file {path} is missing; run `make generate`")
    return path


def default_cache_dir() -> Path:
    """``$TETHERED_UAV_CACHE`` if set, else ``~/.cache/tethered_uav``."""
    env = os.environ.get("TETHERED_UAV_CACHE")
    return Path(env) if env else Path.home() / ".cache" / "tethered_uav"


def digest(path: Path) -> str:
    """``SIZE SHA256`` of a file."""
    h = hashlib.sha256()
    with path.open("rb") as fh:
        for block in iter(lambda: fh.read(1 << 20), b""):
            h.update(block)
    return f"{path.stat().st_size} {h.hexdigest()}"


def _sidecar(lib: Path) -> Path:
    return lib.with_name(lib.name + ".sha256")


def _warnings(lib: Path) -> Path:
    return lib.with_name(lib.name + ".warnings")


def compiler_warnings(lib: Path) -> str:
    """What the compiler said on stderr when it built lib ("" if nothing)."""
    return _warnings(lib).read_text()


def verified(lib: Path) -> bool:
    """Whether lib exists and matches the size and hash recorded beside it."""
    try:
        return _sidecar(lib).read_text().strip() == digest(lib)
    except OSError:
        return False


def compile_library(source: Path, name: str, cache_dir: Path, rebuild: bool = False, opt: str = "-O3") -> Path:
    """Return the cached shared library for ``source``, compiling it if it is missing, does not
    match the size and hash beside it, or ``rebuild`` (``opt``: the optimisation flag in place of
    CFLAGS' -O3).

    Raises ``OSError`` (no compiler, unwritable cache) or ``RuntimeError`` (compile error).
    """
    return _cached_library(source.read_bytes(), lambda: source, name, cache_dir, rebuild, opt)


def _cached_library(content: bytes, source: Callable[[], Path], name: str, cache_dir: Path, rebuild: bool,
                    opt: str, toolchain: tuple[str, tuple[str, ...], tuple[str, ...]] = ("CC", CFLAGS, LDLIBS)) -> Path:
    """``compile_library`` keyed on ``content`` (what determines the C ``source()`` writes, called on a miss only);
    ``toolchain``: the compiler's environment variable ("CC", or "CXX" for C++), its flags (the first, the
    optimisation level, replaced by ``opt``) and libraries."""
    var, cflags, ldlibs = toolchain
    compiler = _compiler(var)
    if shutil.which(compiler[0]) is None:
        raise OSError(f"{'C++' if var == 'CXX' else 'C'} compiler {compiler[0]!r} not found (set ${var})")
    key = hashlib.sha256(content)
    flags = (opt, *cflags[1:])
    for part in (*compiler, *flags, *ldlibs, casadi.__version__):
        key.update(b"\0" + part.encode())
    lib = cache_dir / f"{name}-{key.hexdigest()[:20]}.so"
    if not rebuild and verified(lib):
        return lib
    try:
        cache_dir.mkdir(parents=True, exist_ok=True)
    except OSError as err:
        raise CacheUnusable(f"the compile cache {cache_dir} cannot be used ({err.strerror or err}; "
                            "set TETHERED_UAV_CACHE to a writable folder)") from None
    with _one_build(lib):
        if not rebuild and verified(lib):       # built by another process while this one waited
            return lib
        _build([*compiler, *flags], source(), ldlibs, name, cache_dir, lib)
    return lib


def _compiler(var: str) -> list[str]:
    """The compiler command that ``$var`` names ("CC" or "CXX"; cc or c++ where unset)."""
    return shlex.split(os.environ.get(var) or {"CC": "cc", "CXX": "c++"}[var])


@contextlib.contextmanager
def _one_build(lib: Path) -> Iterator[None]:
    """One build of lib at a time across processes (``LIB.so.lock``, flock): the others wait for it,
    then find it built, instead of compiling it again side by side. No lock where flock is missing."""
    try:
        import fcntl
    except ImportError:                         # not POSIX: concurrent builds stay safe, only duplicated
        yield
        return
    with open(lib.with_name(lib.name + ".lock"), "a") as fh:
        fcntl.flock(fh, fcntl.LOCK_EX)          # released when fh closes
        yield


def _build(compile_: list[str], source: Path, ldlibs: tuple[str, ...], name: str, cache_dir: Path, lib: Path) -> None:
    """Compile source into lib through temporary files, then rename them into place."""
    tmps = []
    for suffix in (".so.tmp", ".sha256.tmp", ".warnings.tmp"):
        fd, tmp = tempfile.mkstemp(prefix=f".{name}-", suffix=suffix, dir=cache_dir)
        os.close(fd)
        tmps.append(tmp)
    tmp, tmp_sum, tmp_warn = tmps
    try:
        cmd = [*compile_, str(source), "-o", tmp, *ldlibs]
        proc = subprocess.run(cmd, capture_output=True, text=True)
        if proc.returncode != 0:
            raise RuntimeError(f"`{shlex.join(cmd)}` failed:\n{proc.stderr.strip()[-2000:]}")
        Path(tmp_sum).write_text(digest(Path(tmp)) + "\n")
        Path(tmp_warn).write_text(proc.stderr)
        for t in (tmp_sum, tmp_warn):
            os.chmod(t, 0o644)
        # atomic renames: a loader sees a complete library, and a library without its matching
        # hash (between the renames, or from a concurrent build) only makes it build again
        os.replace(tmp_warn, _warnings(lib))
        os.replace(tmp, lib)
        os.replace(tmp_sum, _sidecar(lib))
    finally:
        for t in tmps:
            if os.path.exists(t):
                os.unlink(t)


def load_verified(build: Callable[[bool], Path], load: Callable[[Path], T]) -> T:
    """load(build(False)); if that fails, load(build(True)) (rebuilt once); if that fails too,
    one CacheError line naming the library."""
    lib = build(False)
    try:
        return load(lib)
    except RuntimeError:
        lib = build(True)
        try:
            return load(lib)
        except RuntimeError as err:
            reason = str(err).strip().splitlines()[-1] if str(err).strip() else type(err).__name__
            raise CacheError(f"{lib}: the compiled library does not load even after a rebuild ({reason}); "
                             f"remove {lib.parent} or set TETHERED_UAV_CACHE to another folder") from None


def load_group(gen_dir: Path, name: str, cache_dir: Path | None = None,
               manifest: str = "manifest.json") -> dict[str, casadi.Function]:
    """Load the functions of group ``name`` listed in ``gen_dir/manifest`` (``manifest.json``, or a
    group's own, e.g. ``tether_lumped.json``).

    Compiled C (``casadi.external``) when possible, at the manifest's ``opt`` for the group (-O3 where it
    names none), else one ``CompilerMissingWarning`` and the serialized functions. Cached per process:
    same (dir, name) -> same dict.
    """
    gen_dir = Path(gen_dir).resolve()
    with _LOCK:
        if (gen_dir, name) in _LOADED:
            return _LOADED[gen_dir, name]
        listing = require(gen_dir / manifest)
        listed = json.loads(listing.read_text())
        groups = listed["groups"]
        if name not in groups:
            raise KeyError(f"group {name!r} is not in {listing}; run `make generate`")
        source = require(gen_dir / f"{name}.c")
        saved = {f: require(gen_dir / f"{f}.casadi") for f in groups[name]}
        cache = Path(cache_dir or default_cache_dir())
        opt = listed.get("opt", {}).get(name, "-O3")
        build = lambda rebuild: compile_library(source, name, cache, rebuild, opt)    # noqa: E731

        def load(lib: Path) -> dict[str, casadi.Function]:
            importer = casadi.Importer(str(lib), "dll")
            return {f: casadi.external(f, importer) for f in saved}
        try:
            funcs = load_verified(build, load)
        except (OSError, RuntimeError) as err:
            warnings.warn(_fallback_message(str(source), err), CompilerMissingWarning, stacklevel=2)
            funcs = {f: casadi.Function.load(str(path)) for f, path in saved.items()}
        _LOADED[gen_dir, name] = funcs
        return funcs


def cached_function(key: str, name: str, make: Callable[[], casadi.Function],
                    cache_dir: Path | None = None) -> casadi.Function:
    """``make()``, kept serialized in the cache (``specialized/NAME-HASH.casadi``, HASH of key and the CasADi
    version) so that a later process loads it instead of building it. The file starts with the SHA-256 of
    the rest: a missing, damaged or foreign one is built again and replaced; a cache that cannot be
    written only costs the build."""
    key_hash = hashlib.sha256(f"{key}\0{casadi.__version__}".encode()).hexdigest()[:20]
    path = Path(cache_dir or default_cache_dir()) / "specialized" / f"{name}-{key_hash}.casadi"
    try:
        check, _, text = path.read_text().partition("\n")
        if check == hashlib.sha256(text.encode()).hexdigest():
            return casadi.Function.deserialize(text)
    except (OSError, RuntimeError, UnicodeDecodeError):
        pass
    text = make().serialize()
    # the function as a later process loads it: the same serialization, hence the same key in compile_function
    f = casadi.Function.deserialize(text)
    _keep(path, hashlib.sha256(text.encode()).hexdigest() + "\n" + text)
    return f


def _keep(path: Path, text: str) -> None:
    """text into the cache file path, whole or not at all (a temporary file renamed); a cache that cannot be
    written is passed over."""
    tmp = None
    try:
        path.parent.mkdir(parents=True, exist_ok=True)
        fd, tmp = tempfile.mkstemp(prefix=f".{path.stem}-", suffix=".tmp", dir=path.parent)
        with os.fdopen(fd, "w") as fh:
            fh.write(text)
        os.chmod(tmp, 0o644)
        os.replace(tmp, path)
    except OSError:
        if tmp and os.path.exists(tmp):
            os.unlink(tmp)


def generate_c(f: casadi.Function, folder: Path) -> Path:
    """``folder/NAME.c``: CasADi's C of f with the ``CODEGEN`` options."""
    gen = casadi.CodeGenerator(f"{f.name()}.c", CODEGEN)
    gen.add(f)
    gen.generate(f"{folder}/")
    return folder / f"{f.name()}.c"


def function_key(f: casadi.Function) -> str:
    """What fixes ``generate_c``'s C of f: its serialization and ``CODEGEN`` (CasADi's version is in every library's
    key). A cache hit keyed on it skips the code generation (C1's closed loop: 14 ms instead of 33)."""
    return f"{f.serialize()}\0{sorted(CODEGEN.items())}"


def compile_function(f: casadi.Function, cache_dir: Path | None = None, opt: str = "-O3") -> casadi.Function:
    """f as compiled C from the cache, keyed on f (code-generated and compiled on first use), or,
    with one ``CompilerMissingWarning``, f itself in the CasADi virtual machine. ``opt`` replaces
    -O3 (gcc -O1 compiles long straight-line code, as a Jacobian's, ten times faster and runs it as fast)."""
    return _compile(f, cache_dir, opt)[0]


def _compile(f: casadi.Function, cache_dir: Path | None, opt: str) -> tuple[casadi.Function, Path | None]:
    """``compile_function`` and the library it loaded (None: f itself, no compiler)."""
    with tempfile.TemporaryDirectory() as tmp:
        cache, content = Path(cache_dir or default_cache_dir()), function_key(f).encode()
        try:
            return load_verified(lambda rebuild: _cached_library(content, lambda: generate_c(f, Path(tmp)), f.name(),
                                                                 cache, rebuild, opt),
                                 lambda lib: (casadi.external(f.name(), str(lib)), lib))
        except (OSError, RuntimeError) as err:
            warnings.warn(_fallback_message(f.name(), err), CompilerMissingWarning, stacklevel=3)
            return f, None


def remembered(memo: str | None, make: Callable[[], casadi.Function], cache_dir: Path | None = None,
               opt: str = "-O3") -> casadi.Function:
    """``compile_function(make(), cache_dir, opt)``, the library it loads remembered under the text ``memo``
    (``memo/HASH.json`` in the cache, HASH of memo, opt, the C compiler and CasADi's version): a later call with the
    same memo loads that library without calling make (C1's closed loop: its build and the serialization that keys
    its library, 40 ms of a warm ``run C1``), where ``$TETHERED_UAV_MEMO=on`` (``cli.entry`` sets it). memo must name
    everything make's function depends on (``memo_stamp`` and the arguments that build it); None, or the variable
    unset or ``off``, builds it every time, and ``check`` builds it on a hit too and raises ``CacheError`` unless its
    library is the one remembered. A remembered library that is gone, damaged or does not load is built again."""
    mode = memo_mode()
    if memo is None or mode == "off":
        return compile_function(make(), cache_dir, opt)
    cache = Path(cache_dir or default_cache_dir())
    key = hashlib.sha256("\0".join([memo, opt, *_compiler("CC"), casadi.__version__]).encode())
    note = cache / "memo" / f"{key.hexdigest()[:20]}.json"
    hit = _recalled(note)
    if hit and mode == "on":
        try:
            return casadi.external(hit[0], str(hit[1]))
        except RuntimeError:
            pass
    f, built = _compile(make(), cache_dir, opt)
    if hit and mode == "check" and hit != (f.name(), built):
        raise CacheError(f"{note} remembers {hit[1].name} for {f.name()}, but building it gives "
                         f"{built.name if built else 'no library'}: its memo misses something the function depends on")
    if built is not None:
        _keep(note, json.dumps({"function": f.name(), "library": built.name}) + "\n")
    return f


def memo_mode() -> str:
    """``$TETHERED_UAV_MEMO`` (``MEMO_MODES``; "off" where unset), or ``CacheError`` naming it."""
    mode = os.environ.get(MEMO) or "off"
    if mode not in MEMO_MODES:
        raise CacheError(f"${MEMO} = {mode!r} is not one of {', '.join(MEMO_MODES)}")
    return mode


def _recalled(note: Path) -> tuple[str, Path] | None:
    """The function and the library (beside the memo folder) that the memo file note names, if it is whole."""
    try:
        recorded = json.loads(note.read_text())
        name, library = recorded["function"], recorded["library"]
    except (OSError, ValueError, KeyError, TypeError):
        return None
    lib = note.parent.parent / str(library)
    return (name, lib) if isinstance(name, str) and lib.parent == note.parent.parent and verified(lib) else None


@functools.lru_cache(maxsize=None)
def memo_stamp(*folders: Path) -> str:
    """The name, size and modification time of every file under the folders (not ``__pycache__``), with the
    versions of Python, NumPy and CasADi: what changes when the code or the model that builds a function does."""
    parts = [sys.version, np.__version__, casadi.__version__]
    for folder in folders:
        for root, dirs, files in os.walk(folder):
            dirs[:] = sorted(d for d in dirs if d != "__pycache__")
            for name in sorted(files):
                path = os.path.join(root, name)
                parts.append(f"{os.path.relpath(path, folder)} {file_stamp(path)}")
    return hashlib.sha256("\n".join(parts).encode()).hexdigest()


def file_stamp(path: str) -> str:
    """``SIZE MTIME_NS`` of a file: what changes when it is written."""
    st = os.stat(path)
    return f"{st.st_size} {st.st_mtime_ns}"


class FastFunction:
    """Evaluate a ``casadi.Function`` on preallocated float64 buffers (``Function.buffer()``).

    ``inputs[i]`` / ``outputs[j]`` are dense arrays, shape ``(n,)`` for column vectors and
    ``(rows, cols)`` (Fortran order) otherwise; sparse inputs/outputs are gathered from /
    scattered into them around the call (structural zeros read as 0).

    Zero-copy use: write into ``fast.inputs[i][...]``, call ``fast.eval()``, read
    ``fast.outputs[j]`` (overwritten by the next evaluation). Never rebind these arrays.
    ``fast(*args)`` does the same but copies arguments in and outputs out. An instance is
    not thread-safe; use one per thread.
    """

    def __init__(self, function: casadi.Function) -> None:
        self.function = function
        # casadi 3.8: (FunctionBuffer, trigger). The trigger calls FunctionBuffer::_eval
        # from a raw pointer, so self._buffer must stay alive as long as the trigger.
        self._buffer, self._trigger = function.buffer()
        self._gather: list[tuple[np.ndarray, np.ndarray, np.ndarray]] = []
        self._scatter: list[tuple[np.ndarray, np.ndarray, np.ndarray]] = []
        self.inputs = tuple(self._bind(function.sparsity_in(i), i, self._buffer.set_arg, self._gather)
                            for i in range(function.n_in()))
        self.outputs = tuple(self._bind(function.sparsity_out(i), i, self._buffer.set_res, self._scatter)
                             for i in range(function.n_out()))
        if not self._gather and not self._scatter:
            # all dense: ``eval`` is the trigger itself, one Python frame less per call
            # (~60 ns). The trigger keeps the buffer it points into alive on its own.
            self._trigger.buffer = self._buffer
            self.eval = self._trigger

    @staticmethod
    def _bind(sp: casadi.Sparsity, i: int, setter: Callable[[int, memoryview], None],
              sparse: list[tuple[np.ndarray, np.ndarray, np.ndarray]]) -> np.ndarray:
        flat = np.zeros(sp.numel())
        if sp.is_dense():
            setter(i, memoryview(flat))
        else:
            nz = np.zeros(sp.nnz())
            setter(i, memoryview(nz))
            sparse.append((flat, nz, np.array(sp.find(), dtype=np.intp)))
        shape = (sp.size1(),) if sp.size2() == 1 else (sp.size1(), sp.size2())
        return flat.reshape(shape, order="F")

    def eval(self) -> None:
        """Evaluate on the current ``inputs`` into ``outputs`` (return code not checked).

        For a function with only dense inputs and outputs this method is replaced, per
        instance, by CasADi's buffer trigger (same effect, less overhead)."""
        for flat, nz, idx in self._gather:
            np.take(flat, idx, out=nz)
        self._trigger()
        for flat, nz, idx in self._scatter:
            flat[idx] = nz

    def stats(self) -> dict:
        """The function's statistics of the last evaluation on these buffers (a solver's status, iterations)."""
        return self._buffer.stats()

    def __call__(self, *args) -> tuple[np.ndarray, ...]:
        """Copy ``args`` into ``inputs``, evaluate, return copies of the outputs."""
        if len(args) != len(self.inputs):
            raise TypeError(f"{self.function.name()} takes {len(self.inputs)} inputs, got {len(args)}")
        for buf, arg in zip(self.inputs, args):
            # exact shape: plain copy (fast); else column-major reshape (DM, (n, 1), scalar)
            buf[...] = arg if getattr(arg, "shape", None) == buf.shape else np.reshape(arg, buf.shape, order="F")
        self.eval()
        if self._buffer.ret():
            raise RuntimeError(f"{self.function.name()} failed with code {self._buffer.ret()}")
        return tuple([out.copy() for out in self.outputs])
