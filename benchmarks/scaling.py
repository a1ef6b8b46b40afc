"""Issue 28's scaling figure: wall time per simulated second of a batch of open-loop taut rollouts against
the batch size (1 to 4096), ours (``peers.ours``: the RK4 ``mapaccum`` in vector lanes, and as a compiled
``map``) and numba, the fastest peer of the peers table. ``python -m benchmarks.scaling --out docs/scaling.png``.

Each point: one call after a first (compiling) one, ``STEPS`` steps of 2 ms from the peers section's
test point, the initial states perturbed by N(0, 1e-3); both serial, on one core.
"""
from __future__ import annotations

import argparse
import tempfile
import time
from pathlib import Path

import numpy as np

from tethered_uav.model.generated import load

from . import peers
from .common import fmt_load, loadavg, say, test_point

SIZES = (1, 4, 16, 64, 256, 1024, 4096)
STEPS = 100          # 0.2 s simulated per run


def measure(peer: peers.Peer, case: tuple, X0: np.ndarray) -> list[float]:
    """Wall seconds per simulated second of the whole batch, for each of SIZES."""
    x0, u, p, env = case
    out = []
    for n in SIZES:
        peer.batch(X0[:n], u, p, env, STEPS)
        t0 = time.perf_counter()
        peer.batch(X0[:n], u, p, env, STEPS)
        out.append((time.perf_counter() - t0) / (STEPS * peers.H))
        say(f"  {peer.name}: {n} runs {out[-1]:.3g} s per simulated s")
    return out


def main(argv=None) -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--out", type=Path, default=Path("docs/scaling.png"))
    args = ap.parse_args(argv)
    from matplotlib.figure import Figure
    la = loadavg()
    m = load()
    x0, u, p, _, env = test_point(m)
    X0 = x0 + np.random.default_rng(28).normal(0.0, 1e-3, (max(SIZES), 18))
    with tempfile.TemporaryDirectory() as cache:
        lines = {"ours (generated CasADi C in vector lanes)": measure(peers.ours(m, Path(cache)), (x0, u, p, env), X0),
                 "ours (generated CasADi C, `map` of `mapaccum`)": measure(peers.ours(m, Path(cache), lanes=False),
                                                                        (x0, u, p, env), X0)}
    lines["numba (njit of the lambdified expressions)"] = measure(peers.numba_peer(), (x0, u, p, env), X0)
    fig = Figure(figsize=(6.4, 4.2))
    ax = fig.add_subplot()
    for label, ys in lines.items():
        ax.loglog(SIZES, ys, "o-", label=label)
    ax.set_xlabel("batch size (runs)")
    ax.set_ylabel("wall time per simulated second (s)")
    ax.set_title(f"open-loop taut rollouts, {STEPS} RK4 steps of 2 ms, one core\nload average {fmt_load(la)}",
                 fontsize=9)
    ax.grid(True, which="both", alpha=0.3)
    ax.legend(fontsize=8)
    fig.tight_layout()
    fig.savefig(args.out, dpi=120)
    say(f"wrote {args.out}")


if __name__ == "__main__":
    main()
