"""What every benchmark section shares: wall-time helpers, the machine's description, floors."""
from __future__ import annotations

import contextlib
import os
import platform
import shlex
import statistics
import subprocess
import sys
import time
from collections.abc import Iterator
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]


@dataclass
class Floor:
    """One floor of an issue: what it demands, what was measured, whether it is met (None: not measured)."""
    issue: str
    floor: str
    measured: str
    met: bool | None
    what: str


@dataclass
class Section:
    title: str
    md: str
    floors: list[Floor] = field(default_factory=list)
    load: tuple[float, float, float] | None = None     # load average when the section started


def say(*args) -> None:
    print(*args, flush=True)


def timed(f, *args, **kwargs):
    """(result, wall seconds) of one call."""
    t0 = time.perf_counter()
    out = f(*args, **kwargs)
    return out, time.perf_counter() - t0


def repeat(f, n: int) -> list[float]:
    """Wall seconds of n calls of f()."""
    return [timed(f)[1] for _ in range(n)]


def stats(times: list[float]) -> tuple[float, float]:
    """(min, median)."""
    return min(times), statistics.median(times)


def sec(s: float) -> str:
    if s < 1e-3:
        return f"{s * 1e6:.1f} µs"
    if s < 1:
        return f"{s * 1e3:.1f} ms"
    return f"{s:.2f} s"


def loadavg() -> tuple[float, float, float]:
    try:
        return os.getloadavg()
    except OSError:
        return (float("nan"),) * 3


def speed_probe() -> float:
    """Seconds of a fixed 3,000,000-iteration Python loop, best of 3: how fast the machine runs right now (a
    virtual machine's host can slow it down by a factor of two without any load average showing it)."""
    best = float("inf")
    for _ in range(3):
        t0 = time.perf_counter()
        for _ in range(3_000_000):
            pass
        best = min(best, time.perf_counter() - t0)
    return best


def steal_seconds() -> float:
    """CPU seconds the hypervisor has taken from this machine since boot (/proc/stat's steal; NaN elsewhere)."""
    try:
        fields = Path("/proc/stat").read_text().splitlines()[0].split()
        return int(fields[8]) / os.sysconf("SC_CLK_TCK")
    except (OSError, IndexError, ValueError):
        return float("nan")


def fmt_load(la) -> str:
    return " / ".join(f"{v:.2f}" for v in la) + " (1 / 5 / 15 min)"


def run_process(cmd: list[str], env: dict | None = None, cwd: Path = ROOT) -> tuple[float, subprocess.CompletedProcess]:
    """Wall seconds of a subprocess (start to exit) and its result; raises on a non-zero exit."""
    t0 = time.perf_counter()
    proc = subprocess.run(cmd, cwd=cwd, env=env, capture_output=True, text=True)
    wall = time.perf_counter() - t0
    if proc.returncode != 0:
        raise RuntimeError(f"`{shlex.join(cmd)}` exited with {proc.returncode}:\n{proc.stderr[-3000:]}")
    return wall, proc


def _first_line(cmd: list[str]) -> str:
    try:
        out = subprocess.run(cmd, capture_output=True, text=True, timeout=20)
        return (out.stdout or out.stderr).strip().splitlines()[0]
    except (OSError, IndexError, subprocess.SubprocessError):
        return "not available"


def machine() -> list[tuple[str, str]]:
    """The machine and the software versions, as (name, value) rows."""
    import casadi
    import numpy
    import scipy
    import sympy
    model, flags = "unknown", {}
    try:
        for line in Path("/proc/cpuinfo").read_text().splitlines():
            key, _, val = line.partition(":")
            key = key.strip().lower()
            if key in ("model name", "cpu model", "hardware") and model == "unknown":
                model = val.strip()
            if key in ("cpu mhz", "cache size", "siblings", "cpu cores") and key not in flags:
                flags[key] = val.strip()
    except OSError:
        pass
    try:
        usable = len(os.sched_getaffinity(0))
    except AttributeError:
        usable = os.cpu_count()
    ram = "unknown"
    try:
        for line in Path("/proc/meminfo").read_text().splitlines():
            if line.startswith("MemTotal:"):
                ram = f"{int(line.split()[1]) / 1024 ** 2:.1f} GiB"
                break
    except OSError:
        pass
    os_name = platform.platform()
    try:
        for line in Path("/etc/os-release").read_text().splitlines():
            if line.startswith("PRETTY_NAME="):
                os_name = f"{line.split('=', 1)[1].strip(chr(34))}; {os_name}"
    except OSError:
        pass
    cc = shlex.split(os.environ.get("CC") or "cc")
    return [
        ("CPU (/proc/cpuinfo model name)", model),
        ("CPU MHz, cache (/proc/cpuinfo)", f"{flags.get('cpu mhz', '?')} MHz, {flags.get('cache size', '?')}"),
        ("cores (os.cpu_count / usable by this process)", f"{os.cpu_count()} / {usable}"),
        ("RAM (MemTotal)", ram),
        ("OS", os_name),
        ("Python", f"{platform.python_version()} ({sys.executable})"),
        ("CasADi", casadi.__version__),
        ("numpy", numpy.__version__),
        ("SciPy", scipy.__version__),
        ("SymPy", sympy.__version__),
        (f"C compiler (`{shlex.join(cc)} --version`)", _first_line([*cc, "--version"])),
        ("OPENBLAS_CORETYPE", os.environ.get("OPENBLAS_CORETYPE", "not set")),
        ("TETHERED_UAV_CACHE", os.environ.get("TETHERED_UAV_CACHE", "not set (~/.cache/tethered_uav)")),
    ]


def test_point(m):
    """The per-call test point (x, u, p, t, env) of the taut model: buoy at rest, tether at 0.78 rad, one wave."""
    from tethered_uav.model.generated import Waves

    names = m.manifest["state_taut"]
    x = np.zeros(len(names))
    x[names.index("z_b")] = 0.0625
    x[names.index("alpha")] = 0.78
    u = np.array([60.0, 0.0, 0.0, 0.0])
    p = m.param_vector()
    env = m.env_vector(Waves(A=(0.75,), T=(5.7,), psi_w=(0.0,), sigma=(0.0,)))
    t = 0.3
    return x, u, p, t, env


@contextlib.contextmanager
def environ(var: str, value: str) -> Iterator[None]:
    """The environment variable var set to value for the block."""
    before = os.environ.get(var)
    os.environ[var] = value
    try:
        yield
    finally:
        if before is None:
            del os.environ[var]
        else:
            os.environ[var] = before
