"""Monte Carlo throughput of C1 (100 s per run) through ``tethered_uav.scenarios.montecarlo.run``."""
from __future__ import annotations

import numpy as np

from tethered_uav.scenarios import montecarlo

from .common import Floor, Section, fmt_load, loadavg, say, sec, timed

FLOOR_1000 = 120.0     # s for 1000 runs of C1
FLOOR_1000_28 = 12.0   # s, issue 28


def _one(runs: int, workers: int, duration: float | None):
    montecarlo._context.cache_clear()       # every measurement builds its context (warm library cache)
    mc, t = timed(montecarlo.run, "C1", runs, seed=0, workers=workers, duration=duration)
    say(f"  {runs} runs, {workers} worker{'s' * (workers > 1)}: {sec(t)} ({runs / t:.1f} runs/s, "
        f"{mc.stopped} stopped)")
    return mc, t


def section(runs: int = 100, direct: int | None = 1000, duration: float | None = None) -> Section:
    la = loadavg()
    say(f"\n== Monte Carlo throughput (load {fmt_load(la)})")
    res = {w: _one(runs, w, duration) for w in (1, 2)}
    same = np.array_equal(*(np.array([list(m.values()) for m in res[w][0].metrics]) for w in (1, 2)),
                          equal_nan=True)
    big = _one(direct, 2, duration) if direct else None
    D = res[1][0].duration
    L = ["| runs | workers | wall time | runs / s | stopped | 1000 runs (extrapolated: wall × 1000 / runs) |",
         "|---:|---:|---:|---:|---:|---:|"]
    for w, (mc, t) in res.items():
        L.append(f"| {runs} | {w} | {sec(t)} | {runs / t:.1f} | {mc.stopped} | {sec(t * 1000 / runs)} |")
    if big:
        L.append(f"| {direct} | 2 | {sec(big[1])} | {direct / big[1]:.1f} | {big[0].stopped} | (measured) |")
    t_ex = res[2][1] * 1000 / runs
    if big:
        measured, value = f"{sec(big[1])} measured ({direct} runs, 2 workers); extrapolated from {runs}: {sec(t_ex)}", big[1]
    else:
        measured, value = f"{sec(t_ex)} extrapolated from {runs} runs, 2 workers (not measured directly)", t_ex
    floors = [Floor("7", "1000 Monte Carlo runs of C1 in ≤ 120 s", measured, value <= FLOOR_1000,
                    f"`montecarlo.run(\"C1\", runs, workers=2)` wall time, C1 {D:g} s per run")]
    floors.append(Floor("28", "1000 Monte Carlo runs of C1 in ≤ 12 s on 2 cores", measured, value <= FLOOR_1000_28,
                        "as issue 7's; limit: each run's closed loop itself (the C1 rollout row above), since a batch "
                        "of 16 runs is one `Function.map` of the compiled rollout per chunk that calls the scalar C once a "
                        "run (the compiler does not vectorise across the runs: a run in a mapped batch costs what a "
                        "rollout alone does), plus each run's noise draw and metrics in Python"))
    md = f"""## 3. Monte Carlo throughput

Load average at the start of this section: {fmt_load(la)}.
`tethered_uav.scenarios.montecarlo.run("C1", runs, seed=0, workers=w)`: C1, {D:g} s per run, sensor noise on,
seeds from `SeedSequence(0)`, no parameter spreads; batches of runs mapped over in the compiled
rollout (`Function.map`), `workers = 2` in a `ProcessPoolExecutor`. Wall time of the whole call,
including the per-process context (setup, `build_step`, `compile_rollout` from the warm library
cache: the context cache is cleared before every measurement) and the metrics of every run.
1 and 2 workers give identical metrics: {'yes' if same else 'NO'}.

{chr(10).join(L)}
"""
    return Section("Monte Carlo", md, floors, la)
