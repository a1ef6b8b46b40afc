"""Fault injection (issue 17): a full disk, signals during the save, a damaged compile cache and
two first runs at once. Nothing already written is lost, and nothing looks complete that is not."""
from __future__ import annotations

import os
import resource
import shutil
import signal
import subprocess
import sys
from pathlib import Path

import pytest

from tethered_uav import cli
from tethered_uav.errors import CacheError, ResultsFileError
from tethered_uav.io.results import RunResult
from tethered_uav.model import compiled

ROOT = Path(__file__).resolve().parents[1]


def files(folder: Path) -> dict[str, bytes]:
    return {p.name: p.read_bytes() for p in sorted(folder.iterdir())}


def as_from_a_terminal(then=None):
    """A child's preexec: SIGINT and SIGHUP by their default action, as a command typed at a terminal has
    them (a suite started in the background of a shell without job control inherits SIGINT ignored, one
    started under nohup SIGHUP), then ``then``."""
    def preexec() -> None:
        signal.signal(signal.SIGINT, signal.SIG_DFL)
        signal.signal(signal.SIGHUP, signal.SIG_DFL)
        if then:
            then()
    return preexec


def tethered_uav(*argv: object, env: dict | None = None, preexec=None, script: str | None = None
                 ) -> subprocess.CompletedProcess:
    """The command line (or a script that ends in it) in a fresh Python process."""
    code = script or "import sys; from tethered_uav import cli; sys.exit(cli.main(sys.argv[1:]))"
    return subprocess.run([sys.executable, "-c", code, *map(str, argv)], capture_output=True, text=True, cwd=ROOT,
                          env={**os.environ, **(env or {})}, preexec_fn=as_from_a_terminal(preexec), timeout=300)


@pytest.fixture
def previous(tmp_path) -> Path:
    """A folder holding a complete 1 s run of C1."""
    out = tmp_path / "out"
    assert cli.main(["run", "C1", "--duration", "1", "--out", str(out), "--quiet"]) == 0
    return out


def test_full_disk_keeps_the_previous_result(previous):
    """``ulimit -f``: the new CSV does not fit; the previous CSV and JSON stay as they were."""
    # the 60 s run's compiled closed loop first (a cold cache would compile it under the limit, and a
    # shared library is larger than the limit: this test is about the results, not the cache)
    assert cli.main(["run", "C1", "--duration", "60", "--out", str(previous.parent / "warm"), "--quiet"]) == 0
    before = files(previous)
    limit = 400_000        # above the closed loop's C source (codegen writes it to hash it), below a 60 s CSV
    proc = tethered_uav("run", "C1", "--duration", "60", "--out", previous, "--quiet",
                        preexec=lambda: resource.setrlimit(resource.RLIMIT_FSIZE, (limit, limit)))
    err = proc.stderr.strip().splitlines()
    assert proc.returncode == 2 and len(err) == 1, proc.stderr
    assert err[0] == (f"tethered-uav: {previous / 'C1.csv'}: cannot write: File too large; "
                      "any previous C1.csv is kept")
    assert files(previous) == before                       # nothing lost, no temporary file left
    assert RunResult.load(previous, "C1")["t"][-1] == pytest.approx(0.98)


KILL_AT_RENAME = """
import os, signal, sys
from tethered_uav import cli
sig = getattr(signal, sys.argv.pop(1))
real = os.replace
def replace(src, dst):          # a signal between renaming the new CSV and the new JSON
    real(src, dst)
    if str(dst).endswith(".csv"):
        os.kill(os.getpid(), sig)
os.replace = replace
sys.exit(cli.main(sys.argv[1:]))
"""


@pytest.mark.parametrize("sig, code", [("SIGTERM", -signal.SIGTERM), ("SIGINT", 130), ("SIGHUP", -signal.SIGHUP)])
def test_signal_during_the_save_leaves_a_complete_result(previous, sig, code):
    """SIGTERM, SIGHUP and SIGINT are held until both files are in place: the new result is complete."""
    proc = tethered_uav(sig, "run", "C1", "--duration", "2", "--out", previous, "--quiet", script=KILL_AT_RENAME)
    assert proc.returncode == code, proc.stderr
    assert "Traceback" not in proc.stderr
    assert sorted(files(previous)) == ["C1.csv", "C1.json"]            # no temporary files
    res = RunResult.load(previous, "C1")
    assert res.completed and res["t"][-1] == pytest.approx(1.98)


def test_a_hangup_under_nohup_is_ignored(previous):
    """Started with SIGHUP ignored (``nohup``): a SIGHUP during the save changes nothing, the run ends with 0
    and its result is complete (the command does not take over a signal its caller ignores)."""
    ignore = lambda: signal.signal(signal.SIGHUP, signal.SIG_IGN)  # noqa: E731
    proc = tethered_uav("SIGHUP", "run", "C1", "--duration", "2", "--out", previous, "--quiet", script=KILL_AT_RENAME,
                        preexec=ignore)
    assert proc.returncode == 0 and proc.stderr == "", proc.stderr
    assert RunResult.load(previous, "C1")["t"][-1] == pytest.approx(1.98)


def test_kill_during_the_save_is_detected(previous, capsys):
    """SIGKILL cannot be held: the new CSV beside the previous JSON is recognised as a mismatch,
    and ``figures`` refuses it in one line."""
    proc = tethered_uav("SIGKILL", "run", "C1", "--duration", "2", "--out", previous, "--quiet", script=KILL_AT_RENAME)
    assert proc.returncode == -signal.SIGKILL, proc.stderr
    with pytest.raises(ResultsFileError, match="100 rows, but C1.json records 50"):
        RunResult.load(previous, "C1")
    before = files(previous)
    assert cli.main(["figures", str(previous)]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "the CSV is not the one its JSON describes" in err[0]
    assert files(previous) == before                                 # nothing drawn


# ---- the compile cache -------------------------------------------------------------------------------

TINY = """
import sys
from pathlib import Path
import casadi as ca
from tethered_uav.model.compiled import compile_function
x = ca.SX.sym("x")
f = compile_function(ca.Function("hostile_tiny", [x], [2 * x + 1]), Path(sys.argv[1]))
print(f.class_name(), float(f(3.0)))
"""


def _tiny(cache: Path) -> tuple[str, float]:
    proc = tethered_uav(cache, script=TINY)            # a process of its own: a bad load could be a bus error
    assert proc.returncode == 0 and proc.stderr == "", proc.stderr
    name, value = proc.stdout.split()
    return name, float(value)


def test_damaged_library_is_rebuilt(tmp_path):
    cache = tmp_path / "cache"
    assert _tiny(cache) == ("External", 7.0)
    (lib,) = cache.glob("hostile_tiny-*.so")
    good = lib.read_bytes()
    assert compiled.verified(lib)
    cut = tmp_path / "cut.so"
    cut.write_bytes(good[:len(good) // 2])                           # cut: a bus error if it were loaded
    os.replace(cut, lib)
    assert not compiled.verified(lib)
    assert _tiny(cache) == ("External", 7.0)
    assert compiled.verified(lib) and lib.stat().st_size == len(good)
    lib.with_name(lib.name + ".sha256").unlink()                     # a library without its hash
    assert _tiny(cache) == ("External", 7.0) and compiled.verified(lib)
    assert sorted(p.name for p in cache.iterdir()) == [lib.name, lib.name + ".lock", lib.name + ".sha256", lib.name + ".warnings"]


def test_library_that_fails_to_load_is_rebuilt_once(tmp_path):
    """A library whose hash matches but which does not load (not a shared object) is rebuilt once."""
    cache = tmp_path / "cache"
    _tiny(cache)
    (lib,) = cache.glob("hostile_tiny-*.so")
    lib.write_bytes(b"not a shared library\n")
    lib.with_name(lib.name + ".sha256").write_text(compiled.digest(lib))
    assert compiled.verified(lib)
    assert _tiny(cache) == ("External", 7.0)
    assert compiled.verified(lib) and lib.read_bytes()[:4] == b"\x7fELF"


def test_library_that_never_loads_is_reported_in_one_line(tmp_path):
    calls = []
    lib = tmp_path / "x.so"

    def build(rebuild: bool) -> Path:
        calls.append(rebuild)
        return lib

    def load(path: Path):
        raise RuntimeError("Error in Importer::Importer\n.../casadi.cpp:1: cannot open shared object")

    with pytest.raises(CacheError) as caught:
        compiled.load_verified(build, load)
    assert calls == [False, True]
    assert str(caught.value).startswith(f"{lib}: the compiled library does not load even after a rebuild")
    assert "cannot open shared object" in str(caught.value) and "\n" not in str(caught.value)
    assert compiled.load_verified(lambda rebuild: lib, lambda path: {"ok": path}) == {"ok": lib}


def _closed_loop_cache(tmp_path: Path, leave_out: str | None = None) -> Path:
    """A cache with the verified libraries of a C1 run (from the default cache, warmed by a run)
    except those whose names start with leave_out."""
    assert cli.main(["run", "C1", "--duration", "1", "--out", str(tmp_path / "warm"), "--quiet"]) == 0
    cache = tmp_path / "cache"
    cache.mkdir()
    for lib in compiled.default_cache_dir().glob("*.so"):
        if compiled.verified(lib) and not (leave_out and lib.name.startswith(leave_out)):
            for p in (lib, lib.with_name(lib.name + ".sha256")):
                shutil.copy(p, cache / p.name)
    return cache


def test_truncated_library_in_a_run_is_rebuilt(tmp_path):
    """A run whose cached library was cut: rebuilt, the run is the same as with a good cache."""
    cache = _closed_loop_cache(tmp_path, leave_out="cl_rollout")
    env = {"TETHERED_UAV_CACHE": str(cache)}
    assert tethered_uav("run", "C1", "--duration", "1", "--out", tmp_path / "first", "--quiet", env=env).returncode == 0
    (lib,) = cache.glob("cl_rollout-*.so")          # the closed loop's library, which the run built and loads
    assert compiled.verified(lib)
    size = lib.stat().st_size
    lib.write_bytes(lib.read_bytes()[:size // 3])
    proc = tethered_uav("run", "C1", "--duration", "1", "--out", tmp_path / "out", "--quiet", env=env)
    assert proc.returncode == 0 and proc.stderr == "", proc.stderr
    assert compiled.verified(lib) and lib.stat().st_size == size
    assert (tmp_path / "out" / "C1.csv").read_bytes() == (tmp_path / "warm" / "C1.csv").read_bytes()


@pytest.mark.slow
def test_two_first_runs_at_once(tmp_path):
    """Two runs start together on a cache without the closed loop's library: one builds it while the other waits, both
    give the same run as a warm cache, and the cache ends with one verified library, no leftovers."""
    cache = _closed_loop_cache(tmp_path, leave_out="cl_rollout")
    assert not list(cache.glob("cl_rollout-*"))
    code = "import sys; from tethered_uav import cli; sys.exit(cli.main(sys.argv[1:]))"
    procs = [subprocess.Popen([sys.executable, "-c", code, "run", "C1", "--duration", "1", "--quiet", "--out",
                               str(tmp_path / f"out{i}")], cwd=ROOT, env={**os.environ, "TETHERED_UAV_CACHE": str(cache)},
                              stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True) for i in range(2)]
    for p in procs:
        _, err = p.communicate(timeout=600)
        assert p.returncode == 0 and err == "", err
    warm = (tmp_path / "warm" / "C1.csv").read_bytes()
    assert all((tmp_path / f"out{i}" / "C1.csv").read_bytes() == warm for i in range(2))
    libs = list(cache.glob("cl_rollout-*.so"))
    assert len(libs) == 1 and compiled.verified(libs[0])
    assert not [p for p in cache.iterdir() if p.name.startswith(".")]


def test_unusable_cache_folder_is_one_warning(tmp_path):
    """$TETHERED_UAV_CACHE a file: the run goes on in CasADi's virtual machine, with one line saying why."""
    not_a_folder = tmp_path / "file"
    not_a_folder.write_text("x")
    proc = tethered_uav("run", "C1", "--duration", "1", "--out", tmp_path / "out", "--quiet",
                        env={"TETHERED_UAV_CACHE": str(not_a_folder)})
    assert proc.returncode == 0, proc.stderr
    assert proc.stderr.splitlines() == [f"tethered-uav: warning: the compile cache {not_a_folder} cannot be used "
                                        "(File exists; set TETHERED_UAV_CACHE to a writable folder): the CasADi "
                                        "virtual machine is used instead (slower)"]
    assert RunResult.load(tmp_path / "out", "C1").completed and not_a_folder.read_text() == "x"


# ---- round two (issue 25): signals and worker processes ----------------------------------------------

CLI = "import sys; from tethered_uav import cli; sys.exit(cli.main(sys.argv[1:]))"


def _parent(pid: int) -> int | None:
    """The parent of a process, None if it is gone or a zombie (from /proc: psutil may be missing)."""
    try:
        stat = Path(f"/proc/{pid}/stat").read_text()
    except OSError:
        return None
    state, ppid = stat.rsplit(")", 1)[1].split()[:2]
    return None if state == "Z" else int(ppid)


def _descendants(pid: int) -> set[int]:
    procs = {int(p.name): _parent(int(p.name)) for p in Path("/proc").iterdir() if p.name.isdigit()}
    out, new = set(), {pid}
    while new:
        new = {c for c, ppid in procs.items() if ppid in new} - out
        out |= new
    return out


MONTECARLO = ["montecarlo", "C1", "--runs", "8", "--workers", "2", "--duration", "30"]
SWEEP = ["sweep", "--jobs", "2", "--duration", "30"]


@pytest.mark.parametrize("argv, sig", [(MONTECARLO, "SIGTERM"), (SWEEP, "SIGHUP"), (MONTECARLO, "SIGINT"),
                                       (SWEEP, "SIGKILL")],
                         ids=["montecarlo SIGTERM", "sweep SIGHUP", "montecarlo SIGINT", "sweep SIGKILL"])
def test_a_signal_ends_the_workers_with_the_command(argv, sig, tmp_path):
    proc = subprocess.Popen([sys.executable, "-c", CLI, *argv, "--out", str(tmp_path / "out"), "--quiet"], cwd=ROOT,
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, preexec_fn=as_from_a_terminal())
    kids: set[int] = set()
    for _ in range(6000):                            # until both workers run (at most 10 minutes, then fail)
        kids = _descendants(proc.pid)
        if len(kids) >= 2 or proc.poll() is not None:
            break
        subprocess.run(["sleep", "0.1"])
    assert len(kids) >= 2, proc.communicate()
    proc.send_signal(getattr(signal, sig))
    _, err = proc.communicate(timeout=300)
    if sig == "SIGKILL":                 # nothing to hold it: the workers get SIGTERM as their parent dies
        assert proc.returncode == -signal.SIGKILL
        for _ in range(3000):            # until they are gone (at most 5 minutes, then fail)
            if all(_parent(k) is None for k in kids):
                break
            subprocess.run(["sleep", "0.1"])
    else:
        code, line = (130, "interrupted") if sig == "SIGINT" else (-getattr(signal, sig), f"terminated by {sig}")
        assert proc.returncode == code, err
        assert err.strip().splitlines() == [f"tethered-uav: {line}"]
    assert [k for k in kids if _parent(k) is not None] == []         # no worker (nor its compiler) left


def _deaf_worker() -> int:
    """A task that will not end by SIGTERM (as one stuck in a call that holds it would)."""
    import time
    signal.signal(signal.SIGTERM, signal.SIG_IGN)
    time.sleep(120)
    return os.getpid()


def test_a_worker_deaf_to_sigterm_is_killed_and_the_command_does_not_wait_for_it(monkeypatch):
    import time

    from tethered_uav.scenarios import workers
    monkeypatch.setattr(workers, "TERM_WAIT", 1.0)
    start = time.monotonic()
    with pytest.raises(KeyboardInterrupt):
        with workers.pool(1) as ex:
            ex.submit(_deaf_worker)
            pid = next(iter(ex.executor._processes))
            subprocess.run(["sleep", "1"])                      # the task has begun
            raise KeyboardInterrupt
    assert time.monotonic() - start < 60                       # not the task's 120 s
    with pytest.raises(ProcessLookupError):
        os.kill(pid, 0)


# ---- round two: every file written atomically, every place checked first ----------------------------

PREVIOUS = ("C1_states.png", "C1_states.pdf", "C1_buoy.png", "C1_buoy.pdf", "C1.gif", "mc/montecarlo.json",
            "mc/montecarlo.png", "w/F.md", "w/docs/C1_compare.png")


@pytest.fixture(scope="module")
def drawn(tmp_path_factory) -> Path:
    """A 0.5 s run of C1 and the files a previous figures, --animate, montecarlo and compare --write
    left (their content: b"previous NAME")."""
    out = tmp_path_factory.mktemp("drawn")
    assert cli.main(["run", "C1", "--duration", "0.5", "--out", str(out), "--quiet"]) == 0
    for name in PREVIOUS:
        (out / name).parent.mkdir(parents=True, exist_ok=True)
        (out / name).write_bytes(f"previous {name}".encode())
    return out


def tree(folder: Path) -> dict[str, bytes]:
    return {str(p.relative_to(folder)): p.read_bytes() for p in sorted(folder.rglob("*")) if p.is_file()}


ANIMATE = """
import sys
from tethered_uav.io.results import RunResult
from tethered_uav.viz import animation
res = RunResult.load(sys.argv[1], "C1")
try:
    animation.animate(res.columns, animation.plant_for_run(res.meta), sys.argv[1] + "/C1.gif")
except Exception as err:
    sys.exit(f"tethered-uav: {err}")
"""


MC_SAVE = """
import resource, sys
from tethered_uav import cli
from tethered_uav.scenarios import montecarlo
real = montecarlo.MonteCarlo.save
def save(self, out):            # the disk fills once the runs are done (not while the compiler writes)
    resource.setrlimit(resource.RLIMIT_FSIZE, (20_000, 20_000))
    return real(self, out)
montecarlo.MonteCarlo.save = save
sys.exit(cli.main(sys.argv[1:]))
"""


PDF_FULL = """
import errno, sys
from matplotlib.figure import Figure
from tethered_uav import cli
real = Figure.savefig
def savefig(self, fname, **kw):          # the disk is full once the PNG is written
    if kw.get("format") == "pdf":
        raise OSError(errno.EFBIG, "File too large")
    return real(self, fname, **kw)
Figure.savefig = savefig
sys.exit(cli.main(sys.argv[1:]))
"""


@pytest.mark.parametrize("argv, limit, script, name", [
    (["figures", "DRAWN"], 100_000, None, "C1_states.png"),
    (["figures", "DRAWN"], None, PDF_FULL, "C1_states.pdf"),      # the PNG was written: the pair is kept
    (["montecarlo", "C1", "--runs", "2", "--duration", "1", "--out", "DRAWN/mc", "--quiet"], None, MC_SAVE,
     "montecarlo.png"),
    (["compare", "C1", "--run", "DRAWN", "--write", "DRAWN/w/F.md"], 20_000, None, "C1_compare.png"),
    (["DRAWN"], 50_000, ANIMATE, "C1.gif"),
], ids=["figures", "figures pdf", "montecarlo.png", "compare --write", "animation"])
def test_full_disk_keeps_every_previous_file(drawn, tmp_path, argv, limit, script, name):
    folder = tmp_path / "copy"
    shutil.copytree(drawn, folder)
    before = tree(folder)
    argv = [str(a).replace("DRAWN", str(folder)) for a in argv]
    proc = tethered_uav(*argv, script=script,
                        preexec=limit and (lambda: resource.setrlimit(resource.RLIMIT_FSIZE, (limit, limit))))
    err = proc.stderr.strip().splitlines()
    assert proc.returncode in (1, 2) and len(err) == 1, proc.stderr
    assert f"{name}: cannot write: File too large; any previous {name} is kept" in err[0]
    assert tree(folder) == before                  # nothing cut, no temporary file left


SIGNAL_IN_SAVEFIG = """
import os, signal, sys
from matplotlib.figure import Figure
from tethered_uav import cli
real = Figure.savefig
def savefig(self, fname, **kw):        # Ctrl-C while a figure is being written
    os.kill(os.getpid(), signal.SIGINT)
    return real(self, fname, **kw)
Figure.savefig = savefig
sys.exit(cli.main(sys.argv[1:]))
"""


def test_ctrl_c_while_drawing_leaves_whole_figures(drawn, tmp_path):
    folder = tmp_path / "copy"
    shutil.copytree(drawn, folder)
    proc = tethered_uav("figures", folder, script=SIGNAL_IN_SAVEFIG)
    assert proc.returncode == 130 and proc.stderr.strip() == "tethered-uav: interrupted", proc.stderr
    png, pdf = ((folder / f"C1_states.{ext}").read_bytes() for ext in ("png", "pdf"))
    assert png[:8] == b"\x89PNG\r\n\x1a\n" and png[-8:-4] == b"IEND"     # the new pair, whole: the signal
    assert pdf[:5] == b"%PDF-" and pdf.rstrip().endswith(b"%%EOF")        # acted once both were in place
    assert (folder / "C1_buoy.pdf").read_bytes() == b"previous C1_buoy.pdf"            # not begun: the previous one
    assert sorted(p.name for p in folder.iterdir() if p.name.startswith(".")) == []


def test_temporary_files_of_a_killed_save_are_cleaned_on_the_next(previous):
    proc = tethered_uav("SIGKILL", "run", "C1", "--duration", "2", "--out", previous, "--quiet", script=KILL_AT_RENAME)
    assert proc.returncode == -signal.SIGKILL
    left = [p.name for p in previous.iterdir() if p.name.startswith(".")]
    assert len(left) == 1 and left[0].startswith(".C1.json.") and left[0].endswith(".tethered-uav-tmp.json")
    assert cli.main(["run", "C1", "--duration", "1", "--out", str(previous), "--quiet"]) == 0
    assert sorted(files(previous)) == ["C1.csv", "C1.json"]


def test_results_and_figures_follow_the_umask(tmp_path):
    from matplotlib.figure import Figure

    from tethered_uav.io import atomic
    res = RunResult.load(_one_run(tmp_path), "C1")
    for umask, mode in ((0o022, 0o644), (0o007, 0o660)):
        out = tmp_path / f"out{umask:o}"
        old = os.umask(umask)
        try:
            res.save(out)
            atomic.save_figure(Figure(figsize=(1, 1)), out / "f.png")
            atomic.write_text(out / "F.md", "x")
        finally:
            os.umask(old)
        assert {p.name: p.stat().st_mode & 0o777 for p in out.iterdir()} == dict.fromkeys(
            ["C1.csv", "C1.json", "f.png", "F.md"], mode)


def _one_run(tmp_path: Path) -> Path:
    out = tmp_path / "run"
    assert cli.main(["run", "C1", "--duration", "0.2", "--out", str(out), "--quiet"]) == 0
    return out


@pytest.mark.parametrize("argv, folder_at", [
    (["run", "C1", "--duration", "1000", "--out", "OUT"], "C1.json"),
    (["run", "C1", "--duration", "1000", "--out", "OUT"], "C1.csv"),
    (["run", "C1", "--duration", "1000", "--out", "OUT", "--figures"], "C1_buoy.pdf"),
    (["montecarlo", "C1", "--runs", "500", "--duration", "100", "--out", "OUT"], "montecarlo.png"),
    (["sweep", "--out", "OUT"], "sweep.json"), (["sweep", "--out", "OUT"], "E4.json"),
    (["sweep", "--out", "OUT"], "trajectories.pdf"),
    (["figures", "DRAWN"], "C1_states.png"), (["figures", "DRAWN", "--animate"], "C1.gif"),
    (["compare", "C1", "--run", "DRAWN", "--write", "DRAWN/w/F.md"], "w/docs/C1_compare.png"),
    (["compare", "C1", "--run", "DRAWN", "--reference", ROOT.parent / "shared/reference/C1.csv"], "C1_compare.png"),
])
def test_an_output_place_that_is_a_folder_is_found_first(drawn, tmp_path, argv, folder_at, capsys):
    """Found before anything runs (1000 s of C1 would take a while): no result is half written."""
    folder = tmp_path / "copy"
    shutil.copytree(drawn, folder)
    out = folder if "DRAWN" in argv else tmp_path / "out"
    (out / folder_at).unlink(missing_ok=True)
    (out / folder_at).mkdir(parents=True)
    before = tree(folder) if out == folder else {}
    code = cli.main([str(a).replace("DRAWN", str(folder)).replace("OUT", str(out)) for a in argv])
    err = capsys.readouterr().err.strip().splitlines()
    assert code == 2 and len(err) == 1 and f"{out / folder_at}: is a folder, not a file" in err[0], err
    assert (tree(folder) == before) if out == folder else tree(out) == {}
