"""C2 (noise on, seed 0), 100 s, with the lumped-mass tether at its defaults (``tether.model = "lumped"``:
the Dyneema line in 10 segments) against the rigid tether of the same run (issue 26): the compiled
closed-loop rollouts alone, after compilation."""
from __future__ import annotations

from tethered_uav.scenarios import config
from tethered_uav.scenarios import run as scenarios
from tethered_uav.sim import closed_loop as cl

from .common import Floor, Section, fmt_load, loadavg, repeat, say, sec, stats, timed

FLOOR_REAL_TIME = 50.0     # x real time, C2 with the lumped tether (issue 26)
REPEATS = 5


def _rollout(sets: list[str]) -> dict:
    """Setup, build, compile (from the cache if warm) and REPEATS timed rollouts of C2 with ``sets``."""
    sc = config.load("C2", sets)
    plant, ctl, x0, hover, T_end = scenarios.setup(sc, seed=0)
    step, t_build = timed(cl.build_step, plant, ctl)
    chunk, t_compile = timed(cl.compile_rollout, step, None, cl.chunk(ctl))
    times = repeat(lambda: cl.rollout(chunk, plant, ctl, x0, hover, T_end), REPEATS)
    return {"plant": plant, "T": T_end, "build": t_build, "compile": t_compile, "times": stats(times)}


def section() -> Section:
    la = loadavg()
    say(f"\n== C2 with the lumped tether (load {fmt_load(la)})")
    rigid, line = _rollout([]), _rollout(["tether.model=lumped"])
    plant = line["plant"]
    rows = ["| tether | build + compile (cache) | rollout median | min | × real time (median) | ÷ rigid |",
            "|---|---:|---:|---:|---:|---:|"]
    for name, r in (("rigid (the paper's)", rigid), ("lumped, dyneema_3mm, N = 10", line)):
        mn, med = r["times"]
        rows.append(f"| {name} | {sec(r['build'] + r['compile'])} | {sec(med)} | {sec(mn)} | "
                    f"{r['T'] / med:,.0f}× | {med / rigid['times'][1]:.1f} |")
    table = "\n".join(rows)
    factor = line["T"] / line["times"][1]
    floor = Floor("26", f"C2 with the lumped tether (default line and N) ≥ {FLOOR_REAL_TIME:.0f}× real time",
                  f"{factor:,.0f}× ({sec(line['times'][1])} median for {line['T']:g} s; the rigid tether "
                  f"{rigid['T'] / rigid['times'][1]:,.0f}× in the same run)", factor >= FLOOR_REAL_TIME,
                  f"`closed_loop.rollout` alone (with the line's relaxed start), median of {REPEATS} calls")
    md = f"""## C2 with the lumped-mass tether (issue 26)

Load average at the start of this section: {fmt_load(la)}.
C2 with sensor noise on, seed 0, 100 s: the rigid tether's compiled rollout and, in the same run,
`--set tether.model=lumped` (the Dyneema line, {plant.line.n} segments of {plant.line.segment_length:g} m). Each of
its 2 ms plant steps takes {plant.n_sub} semi-implicit Euler steps of the line ({1e6 * plant.dt / plant.n_sub:.1f} µs,
0.8 of the limit {1e6 * plant.line.euler_step_limit:.1f} µs of its highest mode, {plant.line.omega_max:,.0f} rad/s, zeta
{plant.line.zeta_max:.2f}) and {plant.k_body} RK4 steps of the bodies (`sim.lumped`); the rollout includes the
line's start (4 s of dynamic relaxation, ends held). Each rollout after compilation, median of {REPEATS} calls.

{table}
"""
    print(table)
    return Section("tether", md, [floor], la)
