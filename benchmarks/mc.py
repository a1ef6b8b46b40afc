"""Monte Carlo throughput of C1 (100 s per run) through ``tethered_uav.scenarios.montecarlo.run``."""
from __future__ import annotations

import numpy as np

from tethered_uav.scenarios import montecarlo

from .common import Floor, Section, fmt_load, loadavg, say, sec, timed

FLOOR_1000 = 120.0     # s for 1000 runs of C1
FLOOR_1000_28 = 12.0   # s, issue 28


def _one(runs: int, workers: int, duration: float | None, lanes: bool = True):
    montecarlo._context.cache_clear()       # every measurement builds its context (warm library cache)
    montecarlo._lane_function.cache_clear()
    mc, t = timed(montecarlo.run, "C1", runs, seed=0, workers=workers, duration=duration, lanes=lanes)
    say(f"  {runs} runs, {workers} worker{'s' * (workers > 1)}{'' if lanes else ', one after the other'}: {sec(t)} "
        f"({runs / t:.1f} runs/s, {mc.stopped} stopped)")
    return mc, t


def _deviation(a, b) -> float:
    """Largest relative difference of the metrics of two Monte Carlos of the same seeds."""
    x, y = (np.array([list(m.values()) for m in mc.metrics]) for mc in (a, b))
    with np.errstate(invalid="ignore"):
        return float(np.nanmax(np.abs(x - y) / np.maximum(np.abs(y), 1e-300)))


def section(runs: int = 100, direct: int | None = 1000, duration: float | None = None) -> Section:
    la = loadavg()
    say(f"\n== Monte Carlo throughput (load {fmt_load(la)})")
    res = {w: _one(runs, w, duration) for w in (1, 2)}
    same = np.array_equal(*(np.array([list(m.values()) for m in res[w][0].metrics]) for w in (1, 2)),
                          equal_nan=True)
    single = _one(runs, 2, duration, lanes=False)
    big = _one(direct, 2, duration) if direct else None
    D, width = res[1][0].duration, res[1][0].widths[0]
    L = ["| runs | workers | runs per call into C | wall time | runs / s | stopped | 1000 runs (extrapolated: "
         "wall × 1000 / runs) | ratio to one after the other |", "|---:|---:|---|---:|---:|---:|---:|---:|"]
    rows = [(1, res[1], f"{width} (lanes)", ""), (2, res[2], f"{width} (lanes)", f"{single[1] / res[2][1]:.2f}×"),
            (2, single, "1 (`lanes=False`)", "1.00×")]
    for w, (mc, t), per_call, ratio in rows:
        L.append(f"| {runs} | {w} | {per_call} | {sec(t)} | {runs / t:.1f} | {mc.stopped} | {sec(t * 1000 / runs)} "
                 f"| {ratio} |")
    if big:
        L.append(f"| {direct} | 2 | {width} (lanes) | {sec(big[1])} | {direct / big[1]:.1f} | {big[0].stopped} "
                 f"| (measured) | {single[1] * direct / runs / big[1]:.2f}× (against the extrapolation) |")
    t_ex = res[2][1] * 1000 / runs
    if big:
        measured, value = f"{sec(big[1])} measured ({direct} runs, 2 workers); extrapolated from {runs}: {sec(t_ex)}", big[1]
    else:
        measured, value = f"{sec(t_ex)} extrapolated from {runs} runs, 2 workers (not measured directly)", t_ex
    floors = [Floor("7", "1000 Monte Carlo runs of C1 in ≤ 120 s", measured, value <= FLOOR_1000,
                    f"`montecarlo.run(\"C1\", runs, workers=2)` wall time, C1 {D:g} s per run")]
    floors.append(Floor("28", "1000 Monte Carlo runs of C1 in ≤ 12 s on 2 cores", measured, value <= FLOOR_1000_28,
                        f"as issue 7's, the runs of a batch {width} at a time in vector lanes (`model.lanes`); the "
                        "remainder is each run's noise draw and metrics in Python and every worker's setup"))
    md = f"""## 3. Monte Carlo throughput

Load average at the start of this section: {fmt_load(la)}.
`tethered_uav.scenarios.montecarlo.run("C1", runs, seed=0, workers=w)`: C1, {D:g} s per run, sensor noise on,
seeds from `SeedSequence(0)`, no parameter spreads; the runs of a batch advanced {width} at a time in the
CPU's vector lanes (`model.lanes`, the default), or one after the other (`lanes=False`: `Function.map` of the
compiled rollout), `workers = 2` in a `ProcessPoolExecutor`. Wall time of the whole call,
including the per-process context (setup, `build_step`, `compile_rollout` and the lanes' library from the warm
library cache: the context caches are cleared before every measurement) and the metrics of every run.
1 and 2 workers give identical metrics: {'yes' if same else 'NO'}. Lanes against one after the other, largest
relative difference of any metric of the {runs} runs: {_deviation(res[2][0], single[0]):.1e}.

{chr(10).join(L)}
"""
    return Section("Monte Carlo", md, floors, la)
