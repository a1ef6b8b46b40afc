"""``tethered-uav``: list, run, sweep and compare the paper's scenarios, draw their figures,
regenerate the model and run the benchmarks.

Exit codes: 0 done; 2 usage or input error (one line ``tethered-uav: ...`` naming the option,
file or key; nothing simulated when it is found before the run); 3 a run stopped by a validity
violation or a non-finite value (its reason printed, its data up to there written): a non-finite
state, the UAV in the sea, or with ``--strict`` the buoy leaving the water (otherwise its excursions
out of the water are recorded and the run goes on). A completed run whose tow was lost on the way
(never coupled, the tether slack at the end, the thrust pinned at its limit: ``scenarios.outcome``)
exits 0 with one line ``tethered-uav: warning: NAME: ...`` each, also in its JSON's ``warnings``.
"""
from __future__ import annotations

import argparse
import atexit
import functools
import importlib.util
import json
import os
import signal
import subprocess
import sys
import threading
import time
import warnings
from pathlib import Path

import numpy as np

from . import api
from .errors import OutputError, ResultsFileError, TetheredUAVError
from .hydro import command as hydro_command
from .io import compare
from .io.results import RunResult, arrays_path, check_file, check_files, check_folder, check_name, result_paths, write_text
from .model.compiled import MEMO
from .model.parameters import SYSTEMS
from .scenarios import cluster, config, montecarlo, presets, ranges, sweep, workers
from .sim import hybrid

ROOT = Path(__file__).resolve().parents[1]
STOPPED = 3
JOBS = config.Number(1, 256, integer=True)


class Progress:
    """A one-line progress bar on stderr: simulated time, wall time and real-time factor."""

    def __init__(self, name: str, t_end: float, enabled: bool):
        self.name, self.t_end, self.enabled = name, t_end, enabled and sys.stderr.isatty()
        self.t0 = self.last = time.perf_counter()

    def __call__(self, t: float) -> None:
        now = time.perf_counter()
        if self.enabled and now - self.last > 0.25:
            self.last = now
            done = min(t / self.t_end, 1.0)
            bar = "#" * int(30 * done)
            print(f"\r{self.name} [{bar:<30}] {t:6.1f}/{self.t_end:.0f} s simulated, {now - self.t0:5.1f} s wall, "
                  f"{t / max(now - self.t0, 1e-9):5.1f}x real time", end="", file=sys.stderr, flush=True)

    def close(self) -> None:
        if self.enabled:
            print(file=sys.stderr)


def _config(args) -> config.ScenarioConfig:
    """The scenario of a ``run``: name or file, then --config, then --system and --set."""
    options = {"system": ("--system", args.system), "strict": ("--strict", "true" if args.strict else None),
               "preset": ("--preset", args.preset), "control": ("--controller", args.controller)}
    sets = [f"{key}={value if key == 'strict' else repr(value)}" for key, (_, value) in options.items()
            if value is not None]
    also = {**options, "seed": ("--seed", args.seed), "duration": ("--duration", args.duration),
            "noise": ("--no-noise", True if args.no_noise else None)}
    for a in args.set or []:
        key = a.partition("=")[0].strip()
        if key in also and also[key][1] is not None:
            raise config.ConfigError(f"--set {key}: {also[key][0]} sets it too; give one of them")
        sets.append(a)
    extra = config.read(args.config) if args.config else None
    return config.load(args.scenario, sets, extra, str(args.config) if args.config else "")


def run_one(sc: config.ScenarioConfig, out: Path, seed: int | None = None, duration: float | None = None,
            noise: bool | None = None, quiet: bool = False, engine: str = "compiled") -> RunResult:
    """Run a scenario, write its results into ``out``, report on stdout."""
    t0 = time.perf_counter()
    bar = Progress(sc.name, duration or sc.duration, not quiet)
    result = api.run(sc, seed=seed, noise=noise, duration=duration, progress=bar, engine=engine)
    bar.close()
    previous = None if quiet else _previous(out, sc.name)
    path = result.save(out)
    if previous and not quiet:
        print(f"tethered-uav: replaced {previous}", file=sys.stderr)
    if not quiet:
        wall, t_end = time.perf_counter() - t0, result["t"][-1]
        print(f"{sc.name}: {result.status}; {hybrid.summary(result.meta['excursions'])}; "
              f"{t_end:.2f} s simulated in {wall:.1f} s "
              f"({t_end / wall:.0f}x real time, {engine}); wrote {path} and {path.with_suffix('.json')}")
    _warn(sc.name, result.meta["warnings"])
    return result


def _warn(name: str, found: list[str]) -> None:
    """A run's warnings (``scenarios.outcome``), one line each on stderr, even with --quiet."""
    for w in found:
        print(f"tethered-uav: warning: {name}: {w}", file=sys.stderr)


def _previous(folder: Path, name: str) -> str | None:
    """What a save of run ``name`` into folder replaces, in words (None: nothing)."""
    path = folder / f"{name}.json"
    if not path.is_file():
        return None
    try:
        res = RunResult.load(folder, name, required=())
        return f"{path} and its CSV ({res.status}, t_end {res['t'][-1]:g} s)"
    except TetheredUAVError as err:
        return f"{path} and its CSV, which did not load ({err})"


def _run(args) -> int:
    sc = _config(args)
    check_folder(args.out, "--out")
    check_files(_run_outputs(Path(args.out), sc.name, args.figures, bool(sc.path), sc.tether["model"] == "lumped"),
                "--out")
    result = run_one(sc, Path(args.out), args.seed, args.duration, False if args.no_noise else None, args.quiet,
                     "stepped" if args.stepped or sc.control != "dsvcs" or sc.path else "compiled")
    if args.figures:
        _draw(Path(args.out), [sc.name], animate=False, quiet=args.quiet)
    if not result.completed:
        print(f"tethered-uav: run stopped: {result.status}", file=sys.stderr)
        return STOPPED
    return 0


def _run_outputs(folder: Path, name: str, figures: bool, path: bool = False, line: bool = False) -> list[Path]:
    """What a run writes into folder: NAME.csv, NAME.json, with a lumped tether NAME_tether.npz and, with
    ``figures``, its figures."""
    written = [*result_paths(folder, name), *([arrays_path(folder, name)] if line else [])]
    if not figures:             # matplotlib (through viz.figures) only for a run that draws
        return written
    from .viz.figures import run_figure_paths
    return [*written, *run_figure_paths(folder, name, path, line)]


def _list(args) -> int:
    print("scenarios:")
    for name in config.names():
        sc = config.load(name)
        print(f"  {name:4s} {sc.description} [{sc.duration:g} s]")
    print(f"presets (--preset NAME; default {presets.DEFAULT}):")
    for name, pr in presets.PRESETS.items():
        print(f"  {name:8s} {pr.description}" + (" [default]" if name == presets.DEFAULT else ""))
    print("systems:")
    for name, over in SYSTEMS.items():
        print(f"  {name:6s} " + (", ".join(f"{k} = {v:g}" for k, v in over.items()) or "Table 1 as printed"))
    return 0


def _sweep(args) -> int:
    from .viz.figures import figure_paths
    out = check_folder(args.out, "--out")
    check_files([p for n in sweep.CASES for p in _run_outputs(out, n, not args.no_run_figures)] + [out / "sweep.json"]
                + figure_paths(out / "trajectories"), "--out")
    t0 = time.perf_counter()
    status, excursions, found = {}, {}, {}
    case = functools.partial(sweep.case, seed=args.seed, duration=args.duration, strict=args.strict)
    for name, result in zip(sweep.CASES, sweep.cases(case, args.jobs, args.dask)):
        result.save(out)
        status[name], excursions[name], found[name] = result.status, result.meta["excursions"], result.meta["warnings"]
        if not args.quiet:
            print(f"{name}: {result.status}; {hybrid.summary(excursions[name])} ({time.perf_counter() - t0:.0f} s)")
        _warn(name, found[name])
    drift = sweep.added_drift(out)
    write_text(out / "sweep.json", json.dumps({"status": status, "added_drift_m": drift, "excursions": excursions,
                                               "warnings": found}, indent=1) + "\n")
    paths = _draw(out, list(sweep.CASES), animate=False, quiet=True, overlay=True, each=not args.no_run_figures)
    if not args.quiet:
        print(f"added drift relative to the current-only case at t = {drift['t']:.1f} s: "
              + ", ".join(f"{k} {v:.2f} m" for k, v in drift.items() if k != "t"))
        print(f"wrote {out / 'sweep.json'} and {len(paths)} figure files")
    return 0 if all(s == "completed" for s in status.values()) else STOPPED


def _draw(folder: Path, names: list[str], animate: bool, quiet: bool, overlay: bool = False,
          clip: tuple[float, float] | None = None, speedup: float = 5.0, fps: float = 10.0,
          each: bool = True) -> list[Path]:
    from .viz import figures
    paths = []
    runs = {name: RunResult.load(folder, check_name(name, "run name")) for name in names}   # all checked first
    check_files(([p for n, r in runs.items() for p in figures.run_figure_paths(folder, n, "path" in r.meta,
                                                                             "line" in r.arrays)] if each else [])
                + [folder / f"{n}.gif" for n in runs if animate]
                + (figures.figure_paths(folder / "trajectories") if overlay else []))     # every place, first
    plants = {name: _plant(folder, name, res.meta) for name, res in runs.items()} if animate else {}
    for name, res in runs.items():
        if each:
            paths += figures.run_figures(folder, name, res.columns, res.arrays.get("line"))
        if animate:
            from .viz import animation
            cols = {**res.columns, **({"line": res.arrays["line"]} if "line" in res.arrays else {})}
            if clip:
                keep = (cols["t"] >= clip[0]) & (cols["t"] <= clip[1])
                cols = {k: v[keep] for k, v in cols.items()}
            paths.append(animation.animate(cols, plants[name], folder / f"{name}.gif", fps=fps, speedup=speedup))
    if overlay:
        paths += figures.trajectories({n: r.columns for n, r in runs.items()}, folder / "trajectories")
    if not quiet:
        for p in paths:
            print(f"wrote {p}")
    return paths


def _plant(folder: Path, name: str, meta: dict):
    """The plant of a run's JSON, for its animation (one ResultsFileError line naming the file)."""
    from .viz import animation
    try:
        return animation.plant_for_run(meta)
    except TetheredUAVError as err:
        raise ResultsFileError(f"{folder / f'{name}.json'}: its scenario or parameters do not make a plant "
                               f"({err})") from None


def _figures(args) -> int:
    folder = Path(args.run)
    if args.clip and not args.clip[0] < args.clip[1]:
        raise config.ConfigError(f"figures --clip {args.clip[0]:g} {args.clip[1]:g}: START must be below END")
    unused = [o for o, v in (("--clip", args.clip), ("--speedup", args.speedup), ("--fps", args.fps)) if v is not None]
    if unused and not args.animate:
        raise config.ConfigError(f"figures {unused[0]}: applies to the animation only; add --animate")
    if not folder.is_dir():
        raise FileNotFoundError(f"{folder}: no runs (no such folder)")
    check_folder(folder, "figures")
    names = args.names or sorted(p.stem for p in folder.glob("*.csv") if (folder / f"{p.stem}.json").is_file())
    if not names:
        raise FileNotFoundError(f"{folder}: no runs (NAME.csv with NAME.json) to draw")
    _draw(folder, names, args.animate, args.quiet, overlay=len(names) > 1, clip=args.clip,
          speedup=5.0 if args.speedup is None else args.speedup, fps=10.0 if args.fps is None else args.fps)
    return 0


def _compared_runs(scenario: str, folders: list[Path]) -> list[Path]:
    """folders, once each holds a run of scenario; else ConfigError (a folder given for the scenario says so)."""
    folder_hint = f"{scenario} is a folder: give the scenario's name first and the folder as --run {scenario}"
    try:
        check_name(scenario, "compare SCENARIO")            # it names the files read and written
    except OutputError:
        if Path(scenario).is_dir():
            raise config.ConfigError(f"compare {scenario}: {folder_hint}") from None
        raise
    for i, f in enumerate(folders):
        check_folder(f, "--run")
        twin = next((g for g in folders[:i] if g.name == f.name), None)
        if twin is not None:
            raise config.ConfigError(f"--run {f}: labelled {f.name!r} as --run {twin} is; one would replace the "
                                     "other (give folders of different names)")
        if not (f / f"{scenario}.csv").exists():
            hint = folder_hint if Path(scenario).is_dir() else f"`tethered-uav run {scenario} --out {f}` writes one"
            raise config.ConfigError(f"compare {scenario}: no run of {scenario} in {f} ({f / scenario}.csv not "
                                     f"found); {hint}")
    return folders


def _compare(args) -> int:
    from .viz import figures
    folders = _compared_runs(args.scenario, [Path(f) for f in (args.run or ["out"])])
    if args.append and not args.write:
        raise config.ConfigError("compare --append: appends to the --write file; give --write FILE")
    if args.write:
        check_file(args.write, "--write")
        check_folder(Path(args.write).parent / "docs", "--write")
    # the figures written: each run's overlay on the reference (beside the run, and in docs/ with --write),
    # or without a reference the runs over each other (in docs/ with --write)
    docs = Path(args.write).parent / "docs" if args.write else None
    beside = {f.name: f / f"{args.scenario}_compare.png" for f in folders} if args.reference else {}
    in_docs = {f.name: docs / (f"{args.scenario}_compare.png" if len(folders) == 1
                               else f"{args.scenario}_{f.name}_compare.png") for f in folders} if docs and beside else {}
    overlay = docs / f"{args.scenario}_compare.png" if docs and not args.reference else None
    check_files([*beside.values(), *in_docs.values(), *([overlay] if overlay else [])], "compare")
    ref = compare.load_csv(Path(args.reference), compare.Z_OFFSET_REFERENCE) if args.reference else None
    loaded = {f.name: RunResult.load(f, args.scenario) for f in folders}     # columns checked against the JSON
    runs = {k: r.columns for k, r in loaded.items()}
    status = {k: r.meta["status"] + "".join(f"; warning: {w}" for w in r.meta.get("warnings", []))
              for k, r in loaded.items()}
    if ref is None:
        text = compare.side_by_side(runs)
    elif len(runs) == 1:
        ours = next(iter(runs.values()))
        text = compare.table(compare.metrics(ours), compare.metrics(ref), compare.trajectory(ours, ref))
    else:
        text = compare.side_by_side(runs, ref)
    text = "\n".join(f"- {k}: {v}" for k, v in status.items()) + "\n\n" + text
    print(text)
    figs = []
    for f, (label, ours) in zip(folders, runs.items()):
        if ref is None:
            continue
        figures.compare_figure(ours, ref, beside[label])
        print(f"wrote {beside[label]}")
        if args.write:
            figures.compare_figure(ours, ref, in_docs[label])
            figs.append((label, in_docs[label], (f / f"{args.scenario}.json").read_text()))
    if overlay:
        figures.overlay_figure(runs, overlay)
        print(f"wrote {overlay}")
        figs.append((", ".join(runs), overlay, ""))
        figs += [(label, None, (f / f"{args.scenario}.json").read_text()) for f, label in zip(folders, runs)]
    if args.write:
        cmd = (f"`tethered-uav compare {args.scenario}" + (f" --reference {args.reference}" if ref else "")
               + "".join(f" --run {f}" for f in folders) + f" --write {args.write}" + (" --append" if args.append else "")
               + "`")
        body = "\n\n".join(
            f"### {label}" + (f"\n\n![overlay]({doc.relative_to(Path(args.write).parent).as_posix()})" if doc else "")
            + (f"\n\n<details><summary>run metadata</summary>\n\n```json\n{meta}```\n</details>" if meta else "")
            for label, doc, meta in figs)
        head = (f"# Fidelity: {args.scenario}, ours beside the authors' run\n\n" if not args.append
                else f"\n## {args.scenario}\n\n")
        out = (f"{head}Written by {cmd} from real runs; do not edit by hand. Windows: t in [30, 100] s (altitude "
               f"error: [20, 100] s) unless named.\n\n{text}\n\n{body}\n")
        before = Path(args.write).read_text(encoding="utf-8") if args.append and Path(args.write).is_file() else ""
        write_text(args.write, before + out)            # appended or new, atomically
    return 0


def _in_repo(module: str, *extra: str) -> int:
    """Run a module of the source checkout (derivation, benchmarks) with this Python."""
    if not (ROOT / "pyproject.toml").is_file():
        raise FileNotFoundError(f"{ROOT / 'pyproject.toml'} not found: this needs the source checkout")
    return subprocess.call([sys.executable, "-m", module, *extra], cwd=ROOT)


def _generate(args) -> int:
    if importlib.util.find_spec("sympy") is None:
        raise FileNotFoundError("regenerating needs SymPy: pip install 'tethered-uav[derive]'")
    return _in_repo("derivation.generate", *(["--check", "generated"] if args.check else ["--out", "generated"]))


def _bench(args) -> int:
    return _in_repo("benchmarks.run", "--write", "BENCHMARKS.md")


def _trim_parser(sub: argparse._SubParsersAction) -> argparse.ArgumentParser:
    """The ``trim`` subcommand (angles in degrees)."""
    t = sub.add_parser("trim", help="steady towing: trim, linearisation and modes")
    real = config.option(config.Number())
    t.add_argument("--u-b", type=config.option(ranges.TRIM["u_b"]), required=True, help="buoy surge over the ground, m/s")
    t.add_argument("--alpha", type=config.option(ranges.TRIM["alpha"]), required=True, help="tether elevation, deg")
    t.add_argument("--varphi", type=config.option(ranges.TRIM["varphi"]), default=0.0,
                   help="tether azimuth, deg (default 0)")
    t.add_argument("--system", choices=list(SYSTEMS), default="table1", help="system variant (Section 4.4)")
    t.add_argument("--current", nargs=2, type=real, default=(0.0, 0.0), metavar=("U_1", "PSI_1"),
                   help="current speed m/s and direction rad (16)")
    t.add_argument("--coupling", choices=("paper", "full"), default="paper")
    t.add_argument("--set", action="append", default=[], metavar="parameters.NAME=VALUE",
                   help="override a physical parameter, e.g. parameters.m_b=14 (repeatable)")
    return t


def _trim(args: argparse.Namespace) -> int:
    """Print the trim's report."""
    from .sim import trim  # imported by this command only
    other = [a for a in args.set if not a.strip().startswith("parameters.")]
    if other:
        raise config.ConfigError(f"trim --set {other[0]!r}: only parameters.NAME=VALUE applies to a trim")
    params = config.check(config.override({"parameters": {}}, args.set), config.SCHEMA, "")["parameters"]
    U_1, psi_1 = (ranges.TRIM[k].check(v, f"trim --current {k.replace('current_', '')}")
                  for k, v in zip(("current_speed", "current_heading"), args.current))
    print(trim.trim(args.u_b, np.radians(args.alpha), np.radians(args.varphi), args.system, params or None,
               current=(U_1, psi_1), coupling=args.coupling).report())
    return 0


class Parser(argparse.ArgumentParser):
    """argparse with its errors on one line (``tethered-uav run: argument --duration: ...``), exit 2."""

    def error(self, message: str):
        self.exit(2, f"{self.prog}: {message} (see {self.prog} --help)\n")


def parser() -> argparse.ArgumentParser:
    ap = Parser(prog="tethered-uav", description=__doc__.split("\n\n")[0].replace("\n", " "))
    sub = ap.add_subparsers(dest="command", required=True)
    sub.add_parser("list", help="the scenarios and systems")
    r = sub.add_parser("run", help="simulate a scenario and write its results")
    r.add_argument("scenario", help="a scenario name (see `list`) or a scenario .toml file")
    r.add_argument("--system", choices=list(SYSTEMS), help="system variant (Section 4.4)")
    r.add_argument("--preset", choices=list(presets.PRESETS),
                   help=f"plant, controller and sensor bundle (default {presets.DEFAULT}; see `list`)")
    r.add_argument("--seed", type=config.option(config.SEED), default=None,
                   help="seed of the sensor errors (default: the scenario's)")
    r.add_argument("--duration", type=config.option(config.DURATION), default=None, help="simulated seconds")
    r.add_argument("--out", default="out", help="results folder (default: out)")
    r.add_argument("--set", action="append", metavar="KEY=VALUE",
                   help="override by dotted name, e.g. parameters.l=10, schedule.u_b_setpoint=3, "
                        "controller.rate_hz=500, sensors.model=authors_run or plant.yaw_pitch_coupling=1")
    r.add_argument("--config", help="a TOML file whose tables override the scenario's")
    r.add_argument("--no-noise", action="store_true", help="turn the sensor errors off")
    r.add_argument("--figures", action="store_true", help="also draw the run's figures")
    r.add_argument("--controller", choices=config.CONTROLLERS,
                   help="dsvcs (default) or nmpc: the DSVCS couples, the NMPC tows (runs stepped)")
    r.add_argument("--stepped", action="store_true",
                   help="step the plant from Python (default: the whole loop compiled; same results)")
    r.add_argument("--quiet", action="store_true")
    r.add_argument("--strict", action="store_true", help="stop when the buoy leaves the water (32), exit 3")
    s = sub.add_parser("sweep", help="the Section 4.4 grid E1-E7 in parallel processes or on a Dask cluster")
    s.add_argument("--out", default="out/sweep")
    s.add_argument("--jobs", type=config.option(JOBS), default=None, help="local processes (default: 2)")
    s.add_argument("--dask", metavar="ADDRESS", help="run the cases on this Dask distributed scheduler instead")
    s.add_argument("--seed", type=config.option(config.SEED), default=None)
    s.add_argument("--duration", type=config.option(config.DURATION), default=None)
    s.add_argument("--strict", action="store_true", help="stop each run when its buoy leaves the water (32)")
    s.add_argument("--no-run-figures", action="store_true",
                   help="draw the overlay of the trajectories only, not each run's figures (most of a sweep's time; "
                        "draw them later with `tethered-uav figures OUT`)")
    s.add_argument("--quiet", action="store_true")
    f = sub.add_parser("figures", help="draw the figures of the runs in a folder")
    f.add_argument("run", help="folder with NAME.csv and NAME.json")
    f.add_argument("names", nargs="*", help="runs to draw (default: all in the folder)")
    f.add_argument("--animate", action="store_true", help="also write a 3D animation NAME.gif")
    f.add_argument("--clip", nargs=2, type=config.option(ranges.FIGURES["clip"]), metavar=("START", "END"),
                   help="animate only t in [START, END] s")
    f.add_argument("--speedup", type=config.option(ranges.FIGURES["speedup"]),
                   help="simulated seconds per second of animation (default 5)")
    f.add_argument("--fps", type=config.option(ranges.FIGURES["fps"]), help="frames per second of animation (default 10)")
    f.add_argument("--quiet", action="store_true")
    c = sub.add_parser("compare", help="compare a run with the reference run")
    c.add_argument("scenario", help="the scenario whose runs are compared (each --run folder's SCENARIO.csv and .json)")
    c.add_argument("--reference", help="the authors' CSV (z offset +10 m); without it, the runs side by side")
    c.add_argument("--run", action="append", help="folder of our run (default: out); repeat to put runs side by side")
    c.add_argument("--write", help="also write the table as markdown to this file")
    c.add_argument("--append", action="store_true", help="with --write: append a section instead of a new file")
    g = sub.add_parser("generate", help="regenerate generated/ from the derivation (needs SymPy)")
    g.add_argument("--check", action="store_true", help="only check that generated/ is up to date")
    sub.add_parser("bench", help="run the benchmarks and write BENCHMARKS.md")
    _trim_parser(sub)
    montecarlo.add_parser(sub)
    hydro_command.add_parser(sub)
    return ap


COMMANDS = {"list": _list, "run": _run, "sweep": _sweep, "figures": _figures, "compare": _compare,
            "generate": _generate, "bench": _bench, "trim": _trim,
            "montecarlo": montecarlo.command,
            "hydro": lambda args: hydro_command.command(args, hydro_command.command_line(args))}


def _option(dest: str) -> str:
    """The option of an argparse destination (a positional argument by its name)."""
    return dest if dest in ("scenario", "run", "names") else "--" + dest.replace("_", "-")


def _os_error(err: OSError) -> str:
    """``PATH: reason`` of an OS error (both paths of a rename)."""
    paths = [str(p) for p in (err.filename, err.filename2) if p is not None]
    return ": ".join([" -> ".join(paths)] if paths else []) + (": " if paths else "") + (err.strerror or str(err))


class QuietPipe:
    """stdout or stderr that, once it cannot be written (its reader gone, ``list | head -1``: a
    BrokenPipeError; a full disk; a descriptor closed before the start, ``2>&-``), drops what is written,
    as Unix tools end quietly on SIGPIPE, while the command goes on writing its files."""

    def __init__(self, stream, fd: int):
        self.closed_pipe = stream is None
        if stream is None:          # the descriptor on /dev/null, for this process and the ones it starts
            null = os.open(os.devnull, os.O_WRONLY)
            if null != fd:
                os.dup2(null, fd)
                os.close(null)
            stream = open(fd, "w", closefd=False)
        self.stream = stream

    def write(self, text: str) -> int:
        if not self.closed_pipe:
            try:
                self.stream.write(text)
                self.stream.flush()
            except OSError:
                self._close()
        return len(text)

    def flush(self) -> None:
        if not self.closed_pipe:
            try:
                self.stream.flush()
            except OSError:
                self._close()

    def isatty(self) -> bool:
        return not self.closed_pipe and self.stream.isatty()

    def _close(self) -> None:
        """Point the stream's descriptor at /dev/null, so that no flush at exit fails again."""
        self.closed_pipe = True
        try:
            fd = self.stream.fileno()
        except (OSError, ValueError):
            return
        null = os.open(os.devnull, os.O_WRONLY)
        os.dup2(null, fd)
        os.close(null)

    def __getattr__(self, name: str):
        return getattr(self.stream, name)


def _one_line_warnings():
    """A ``warnings.showwarning``: each warning once, as one line ``tethered-uav: warning: ...``."""
    seen = set()

    def show(message, category, filename, lineno, file=None, line=None) -> None:
        text = str(message).strip().splitlines()[0]
        if text not in seen:
            seen.add(text)
            print(f"tethered-uav: warning: {text}", file=sys.stderr)
    return show


def main(argv: list[str] | None = None) -> int:
    """The command line: one line on stderr and exit 2 for any bad input or file, 3 for a stopped
    run, 130 when interrupted; never a traceback for what a user gave."""
    streams = sys.stdout, sys.stderr
    sys.stdout, sys.stderr = QuietPipe(sys.stdout, 1), QuietPipe(sys.stderr, 2)
    try:
        return _main(argv)
    finally:
        sys.stdout, sys.stderr = streams


def _main(argv: list[str] | None) -> int:
    args = parser().parse_args(argv)
    empty = next((k for k, v in vars(args).items() if v == "" or (isinstance(v, list) and "" in v)), None)
    if empty is not None:
        print(f"tethered-uav {args.command}: argument {_option(empty)}: expected a value, got '' (see tethered-uav "
              f"{args.command} --help)", file=sys.stderr)
        return 2
    try:
        with np.errstate(all="ignore"), warnings.catch_warnings(), workers.on_signals():
            warnings.showwarning = _one_line_warnings()          # non-finite values: checked in the results
            return COMMANDS[args.command](args)
    except workers.Terminated as err:           # its workers ended: die by the signal, as Unix commands do
        print(f"tethered-uav: terminated by {err}", file=sys.stderr)
        sys.stderr.flush()
        signal.raise_signal(err.signum)
        return 128 + err.signum                 # where the signal's action is not to end the process
    except UnicodeDecodeError as err:
        print(f"tethered-uav: input is not UTF-8 text (byte {err.object[err.start]:#04x} at offset {err.start})",
              file=sys.stderr)
        return 2
    except (TetheredUAVError, ValueError, cluster.DaskMissing) as err:
        print(f"tethered-uav: {str(err).strip().splitlines()[0] if str(err).strip() else type(err).__name__}",
              file=sys.stderr)
        return 2
    except OSError as err:
        print(f"tethered-uav: {_os_error(err)}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        print("tethered-uav: interrupted", file=sys.stderr)
        return 130


def entry() -> None:
    """The ``tethered-uav`` program: ``main`` with a run's closed loop found by its memo where it was built before
    (``compiled.remembered``; the program runs the package's files as they are, so what built the loop is known),
    then, once its output is flushed and its exit handlers have run, the process ends without the interpreter's
    teardown (freeing every module and CasADi object: about 40 ms of a warm ``run C1``), unless a thread or a child
    process it started is still there: then it exits the usual way."""
    os.environ.setdefault(MEMO, "on")
    code = main()
    for stream in (sys.stdout, sys.stderr):
        try:
            stream.flush()
        except (OSError, ValueError):       # a reader gone, or a stream closed: nothing more can reach it
            pass
    mp = sys.modules.get("multiprocessing")
    if threading.active_count() > 1 or (mp is not None and mp.active_children()):
        sys.exit(code)
    atexit._run_exitfuncs()
    os._exit(code)


if __name__ == "__main__":
    entry()
