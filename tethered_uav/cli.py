"""``tethered-uav``: list, run, sweep and compare the paper's scenarios, draw their figures,
regenerate the model and run the benchmarks.

Exit codes: 0 done; 2 usage or input error; 3 a run stopped by a validity violation (its reason
printed, its data written).
"""
from __future__ import annotations

import argparse
import json
import subprocess
import sys
import time
from pathlib import Path

import numpy as np

from . import api
from .io import compare
from .io.results import RunResult
from .model.parameters import SYSTEMS, ParameterError
from .scenarios import config, montecarlo, sweep
from .sim import trim

ROOT = Path(__file__).resolve().parents[1]
STOPPED = 3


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
    sets = list(args.set or [])
    if args.system:
        sets.insert(0, f"system={args.system}")
    if args.controller:
        sets.insert(0, f"controller={args.controller!r}")
    sc = config.load(args.scenario)
    data = sc.data
    if args.config:
        data = _merge(data, config.read(args.config))
    return config.from_data(config.override(data, sets), sc.source + (f" + {args.config}" if args.config else ""))


def _merge(base: dict, extra: dict) -> dict:
    out = dict(base)
    for k, v in extra.items():
        out[k] = _merge(out[k], v) if isinstance(v, dict) and isinstance(out.get(k), dict) else v
    return out


def run_one(sc: config.ScenarioConfig, out: Path, seed: int | None = None, duration: float | None = None,
            noise: bool | None = None, quiet: bool = False, engine: str = "compiled") -> RunResult:
    """Run a scenario, write its results into ``out``, report on stdout."""
    t0 = time.perf_counter()
    bar = Progress(sc.name, duration or sc.duration, not quiet)
    result = api.run(sc, seed=seed, noise=noise, duration=duration, progress=bar, engine=engine)
    bar.close()
    path = result.save(out)
    if not quiet:
        wall, t_end = time.perf_counter() - t0, result["t"][-1]
        print(f"{sc.name}: {result.status}; {t_end:.2f} s simulated in {wall:.1f} s "
              f"({t_end / wall:.0f}x real time, {engine}); wrote {path} and {path.with_suffix('.json')}")
    return result


def _run(args) -> int:
    sc = _config(args)
    result = run_one(sc, Path(args.out), args.seed, args.duration, False if args.no_noise else None, args.quiet,
                     "stepped" if args.stepped or sc.controller != "dsvcs" or sc.path else "compiled")
    if args.figures:
        _draw(Path(args.out), [sc.name], animate=False, quiet=args.quiet)
    if not result.completed:
        print(f"tethered-uav: run stopped: {result.status}", file=sys.stderr)
        return STOPPED
    return 0


def _list(args) -> int:
    print("scenarios:")
    for name in config.names():
        sc = config.load(name)
        print(f"  {name:4s} {sc.description} [{sc.duration:g} s]")
    print("systems:")
    for name, over in SYSTEMS.items():
        print(f"  {name:6s} " + (", ".join(f"{k} = {v:g}" for k, v in over.items()) or "Table 1 as printed"))
    return 0


def _sweep(args) -> int:
    from concurrent.futures import ProcessPoolExecutor
    out = Path(args.out)
    t0 = time.perf_counter()
    with ProcessPoolExecutor(max_workers=args.jobs) as pool:
        futures = [pool.submit(sweep.run_case, n, str(out), args.seed, args.duration) for n in sweep.CASES]
        status = {}
        for f in futures:
            name, st = f.result()
            status[name] = st
            if not args.quiet:
                print(f"{name}: {st} ({time.perf_counter() - t0:.0f} s)")
    drift = sweep.added_drift(out)
    (out / "sweep.json").write_text(json.dumps({"status": status, "added_drift_m": drift}, indent=1) + "\n")
    paths = _draw(out, list(sweep.CASES), animate=False, quiet=True, overlay=True)
    if not args.quiet:
        print(f"added drift relative to the current-only case at t = {drift['t']:.1f} s: "
              + ", ".join(f"{k} {v:.2f} m" for k, v in drift.items() if k != "t"))
        print(f"wrote {out / 'sweep.json'} and {len(paths)} figure files")
    return 0 if all(s == "completed" for s in status.values()) else STOPPED


def _draw(folder: Path, names: list[str], animate: bool, quiet: bool, overlay: bool = False,
          clip: tuple[float, float] | None = None, speedup: float = 5.0, fps: float = 10.0) -> list[Path]:
    from .viz import figures
    paths = []
    for name in names:
        paths += figures.run_figures(folder, name)
        if animate:
            from .viz import animation
            res = RunResult.load(folder, name)
            cols = res.columns
            if clip:
                keep = (cols["t"] >= clip[0]) & (cols["t"] <= clip[1])
                cols = {k: v[keep] for k, v in cols.items()}
            paths.append(animation.animate(cols, animation.plant_for_run(res.meta), folder / f"{name}.gif",
                                           fps=fps, speedup=speedup))
    if overlay:
        runs = {n: compare.load_csv(folder / f"{n}.csv") for n in names}
        paths += figures.trajectories(runs, folder / "trajectories")
    if not quiet:
        for p in paths:
            print(f"wrote {p}")
    return paths


def _figures(args) -> int:
    folder = Path(args.run)
    names = args.names or sorted(p.stem for p in folder.glob("*.csv") if (folder / f"{p.stem}.json").is_file())
    if not names:
        raise FileNotFoundError(f"{folder}: no runs (NAME.csv with NAME.json) to draw")
    _draw(folder, names, args.animate, args.quiet, overlay=len(names) > 1, clip=args.clip, speedup=args.speedup,
          fps=args.fps)
    return 0


def _compare(args) -> int:
    from .viz import figures
    ref = compare.load_csv(Path(args.reference), compare.Z_OFFSET_REFERENCE)
    ours = compare.load_csv(Path(args.run) / f"{args.scenario}.csv")
    text = compare.table(compare.metrics(ours), compare.metrics(ref))
    print(text)
    fig = Path(args.run) / f"{args.scenario}_compare.png"
    figures.compare_figure(ours, ref, fig)
    print(f"wrote {fig}")
    if args.write:
        meta = (Path(args.run) / f"{args.scenario}.json").read_text()
        fig = Path(args.write).parent / "docs" / fig.name
        fig.parent.mkdir(exist_ok=True)
        figures.compare_figure(ours, ref, fig)
        Path(args.write).write_text(
            f"# Fidelity: {args.scenario}, ours beside the authors' run\n\nWritten by `tethered-uav compare "
            f"{args.scenario} --reference {args.reference} --run {args.run} --write {args.write}` from a real "
            f"run; do not edit by hand. Windows: t in [30, 100] s (altitude error: [20, 100] s).\n\n{text}\n\n"
            f"![overlay]({fig.as_posix()})\n\nRun metadata:\n\n```json\n{meta}```\n")
    return 0


def _in_repo(module: str, *extra: str) -> int:
    """Run a module of the source checkout (derivation, benchmarks) with this Python."""
    if not (ROOT / "pyproject.toml").is_file():
        raise FileNotFoundError(f"{ROOT / 'pyproject.toml'} not found: this needs the source checkout")
    return subprocess.call([sys.executable, "-m", module, *extra], cwd=ROOT)


def _generate(args) -> int:
    try:
        import sympy  # noqa: F401
    except ImportError:
        raise FileNotFoundError("regenerating needs SymPy: pip install 'tethered-uav[derive]'") from None
    return _in_repo("tethered_uav.derivation.generate", *(["--check", "generated"] if args.check else ["--out", "generated"]))


def _bench(args) -> int:
    return _in_repo("benchmarks.run", "--write", "BENCHMARKS.md")


def _trim_parser(sub: argparse._SubParsersAction) -> argparse.ArgumentParser:
    """The ``trim`` subcommand (angles in degrees)."""
    t = sub.add_parser("trim", help="steady towing: trim, linearisation and modes")
    t.add_argument("--u-b", type=float, required=True, help="buoy surge over the ground, m/s")
    t.add_argument("--alpha", type=float, required=True, help="tether elevation, deg")
    t.add_argument("--varphi", type=float, default=0.0, help="tether azimuth, deg (default 0)")
    t.add_argument("--system", choices=list(SYSTEMS), default="table1", help="system variant (Section 4.4)")
    t.add_argument("--current", nargs=2, type=float, default=(0.0, 0.0), metavar=("U_1", "PSI_1"),
                   help="current speed m/s and direction rad (16)")
    t.add_argument("--coupling", choices=("paper", "full"), default="paper")
    t.add_argument("--set", action="append", default=[], metavar="parameters.NAME=VALUE",
                   help="override a physical parameter, e.g. parameters.m_b=14 (repeatable)")
    return t


def _trim(args: argparse.Namespace) -> int:
    """Print the trim's report."""
    other = [a for a in args.set if not a.strip().startswith("parameters.")]
    if other:
        raise config.ConfigError(f"trim --set {other[0]!r}: only parameters.NAME=VALUE applies to a trim")
    params = config.override({"parameters": {}}, args.set)["parameters"]
    print(trim.trim(args.u_b, np.radians(args.alpha), np.radians(args.varphi), args.system, params or None,
               current=tuple(args.current), coupling=args.coupling).report())
    return 0


def parser() -> argparse.ArgumentParser:
    ap = argparse.ArgumentParser(prog="tethered-uav", description=__doc__.split("\n\n")[0].replace("\n", " "))
    sub = ap.add_subparsers(dest="command", required=True)
    sub.add_parser("list", help="the scenarios and systems")
    r = sub.add_parser("run", help="simulate a scenario and write its results")
    r.add_argument("scenario", help="a scenario name (see `list`) or a scenario .toml file")
    r.add_argument("--system", choices=list(SYSTEMS), help="system variant (Section 4.4)")
    r.add_argument("--seed", type=int, default=None, help="seed of the sensor errors (default: the scenario's)")
    r.add_argument("--duration", type=float, default=None, help="simulated seconds")
    r.add_argument("--out", default="out", help="results folder (default: out)")
    r.add_argument("--set", action="append", metavar="KEY=VALUE",
                   help="override by dotted name, e.g. parameters.l=10 or schedule.u_b_setpoint=3")
    r.add_argument("--config", help="a TOML file whose tables override the scenario's")
    r.add_argument("--no-noise", action="store_true", help="turn the sensor errors off")
    r.add_argument("--figures", action="store_true", help="also draw the run's figures")
    r.add_argument("--controller", choices=config.CONTROLLERS,
                   help="dsvcs (default) or nmpc: the DSVCS couples, the NMPC tows (runs stepped)")
    r.add_argument("--stepped", action="store_true",
                   help="step the plant from Python (default: the whole loop compiled; same results)")
    r.add_argument("--quiet", action="store_true")
    s = sub.add_parser("sweep", help="the Section 4.4 grid E1-E7 in parallel processes")
    s.add_argument("--out", default="out/sweep")
    s.add_argument("--jobs", type=int, default=2)
    s.add_argument("--seed", type=int, default=None)
    s.add_argument("--duration", type=float, default=None)
    s.add_argument("--quiet", action="store_true")
    f = sub.add_parser("figures", help="draw the figures of the runs in a folder")
    f.add_argument("run", help="folder with NAME.csv and NAME.json")
    f.add_argument("names", nargs="*", help="runs to draw (default: all in the folder)")
    f.add_argument("--animate", action="store_true", help="also write a 3D animation NAME.gif")
    f.add_argument("--clip", nargs=2, type=float, metavar=("START", "END"), help="animate only t in [START, END] s")
    f.add_argument("--speedup", type=float, default=5.0, help="simulated seconds per second of animation")
    f.add_argument("--fps", type=float, default=10.0, help="frames per second of animation")
    f.add_argument("--quiet", action="store_true")
    c = sub.add_parser("compare", help="compare a run with the reference run")
    c.add_argument("scenario")
    c.add_argument("--reference", required=True, help="the authors' CSV (z offset +10 m)")
    c.add_argument("--run", default="out", help="folder of our run (default: out)")
    c.add_argument("--write", help="also write the table as markdown to this file")
    g = sub.add_parser("generate", help="regenerate generated/ from the derivation (needs SymPy)")
    g.add_argument("--check", action="store_true", help="only check that generated/ is up to date")
    sub.add_parser("bench", help="run the benchmarks and write BENCHMARKS.md")
    _trim_parser(sub)
    montecarlo.add_parser(sub)
    return ap


COMMANDS = {"list": _list, "run": _run, "sweep": _sweep, "figures": _figures, "compare": _compare,
            "generate": _generate, "bench": _bench, "trim": _trim,
            "montecarlo": montecarlo.command}


def main(argv: list[str] | None = None) -> int:
    args = parser().parse_args(argv)
    try:
        return COMMANDS[args.command](args)
    except (config.ConfigError, ParameterError, FileNotFoundError, ValueError) as err:
        print(f"tethered-uav: {err}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        print("tethered-uav: interrupted", file=sys.stderr)
        return 130


if __name__ == "__main__":
    sys.exit(main())
