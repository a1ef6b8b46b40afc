"""``tethered-uav``: run a scenario and compare it with the authors' reference run."""
from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

from . import compare, scenarios
from .parameters import ParameterError


def _run(args) -> int:
    t0 = time.perf_counter()
    plant, ctl, res = scenarios.simulate(args.scenario, seed=args.seed, noise=not args.no_noise,
                                         duration=args.duration)
    path = scenarios.write(args.scenario, Path(args.out), plant, ctl, res, args.seed, not args.no_noise)
    if not args.quiet:
        print(f"{args.scenario}: {res.status}; {res.t[-1]:.2f} s simulated in {time.perf_counter() - t0:.1f} s; "
              f"wrote {path} and {path.with_suffix('.json')}")
    if res.status != "completed":
        print(f"tethered-uav: run stopped: {res.status}", file=sys.stderr)
        return 3
    return 0


def _compare(args) -> int:
    ref = compare.load_csv(Path(args.reference), compare.Z_OFFSET_REFERENCE)
    ours = compare.load_csv(Path(args.run) / f"{args.scenario}.csv")
    text = compare.table(compare.metrics(ours), compare.metrics(ref))
    print(text)
    fig = Path(args.run) / f"{args.scenario}_compare.png"
    compare.figure(ours, ref, fig)
    print(f"wrote {fig}")
    if args.write:
        meta = (Path(args.run) / f"{args.scenario}.json").read_text()
        fig = Path(args.write).parent / "docs" / fig.name
        fig.parent.mkdir(exist_ok=True)
        compare.figure(ours, ref, fig)
        Path(args.write).write_text(
            f"# Fidelity: {args.scenario}, ours beside the authors' run\n\nWritten by `tethered-uav compare "
            f"{args.scenario} --reference {args.reference} --run {args.run} --write {args.write}` from a real "
            f"run; do not edit by hand. Windows: t in [30, 100] s (altitude error: [20, 100] s).\n\n{text}\n\n"
            f"![overlay]({fig.as_posix()})\n\nRun metadata:\n\n```json\n{meta}```\n")
    return 0


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(prog="tethered-uav", description=__doc__.splitlines()[0])
    sub = ap.add_subparsers(dest="command", required=True)
    r = sub.add_parser("run", help="simulate a scenario and write its results")
    r.add_argument("scenario")
    r.add_argument("--out", default="out", help="results folder (default: out)")
    r.add_argument("--seed", type=int, default=0, help="seed of the sensor errors")
    r.add_argument("--duration", type=float, default=None, help="simulated seconds")
    r.add_argument("--no-noise", action="store_true", help="turn the sensor errors off")
    r.add_argument("--quiet", action="store_true")
    c = sub.add_parser("compare", help="compare a run with the reference run")
    c.add_argument("scenario")
    c.add_argument("--reference", required=True, help="the authors' CSV (z offset +10 m)")
    c.add_argument("--run", default="out", help="folder of our run (default: out)")
    c.add_argument("--write", help="also write the table as markdown to this file")
    args = ap.parse_args(argv)
    try:
        return _run(args) if args.command == "run" else _compare(args)
    except (scenarios.UnknownScenario, ParameterError, FileNotFoundError, ValueError) as err:
        msg = err.args[0] if isinstance(err, KeyError) else str(err)
        print(f"tethered-uav: {msg}", file=sys.stderr)
        return 2


if __name__ == "__main__":
    sys.exit(main())
