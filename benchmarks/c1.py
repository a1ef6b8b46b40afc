"""C1 (noise on, seed 0), 100 s at 500 Hz: the compiled closed loop, the Python-stepped path and
the lambdify + solve_ivp baseline (``benchmarks.baseline``), all in one process and run; and the
whole ``tethered-uav run C1`` process (subprocesses, warm cache)."""
from __future__ import annotations

import contextlib
import os
import shlex
import shutil
import sys
import tempfile
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from tethered_uav.model import compiled
from tethered_uav.scenarios import run as scenarios
from tethered_uav.sim import closed_loop as cl

from .baseline import Baseline, lambdified
from .common import (
    Floor,
    Section,
    environ,
    fmt_load,
    loadavg,
    repeat,
    run_process,
    say,
    sec,
    stats,
    timed,
)
from .split import BOUNDS, INLINE_TRIG, bound, split

FLOOR_ROLLOUT = 0.2      # s of wall time for C1 (100 s) after compilation
FLOOR_PROCESS = 2.0      # s, the whole `tethered-uav run C1` process, warm cache
FLOOR_RATIO = 50.0       # compiled vs the lambdify + solve_ivp baseline
FLOOR_AUTHORS = 0.4      # s, C1 with the authors preset (500 Hz control) after compilation
FLOOR_ROLLOUT_28 = 0.03  # s, issue 28: C1's compiled rollout
FLOOR_PROCESS_28 = 0.3   # s, issue 28: the warm `tethered-uav run C1` process
TOLERANCES = (("RK45", 1e-6, 1e-8), ("RK45", 1e-3, 1e-6))    # the second is solve_ivp's default


@dataclass
class Options:
    repeats: int = 7                  # compiled rollout and simulate_compiled
    stepped_repeats: int = 2
    process_repeats: int = 5
    baseline_horizon: float = 100.0   # simulated seconds of the baseline (scaled to 100 s if shorter)
    baseline: bool = True
    stepped: bool = True


def _state_diff(a: np.ndarray, b: np.ndarray) -> float:
    """max |a - b| / max(|b|, 1) over all states and instants."""
    return float(np.max(np.abs(a - b) / np.maximum(np.abs(b), 1.0)))


def _cli() -> list[str]:
    exe = Path(sys.executable).with_name("tethered-uav")
    return [str(exe)] if exe.is_file() else [sys.executable, "-m", "tethered_uav.cli"]


def split_table(splits: list[dict]) -> str:
    """The rollout of each preset beside its plant alone and its controller alone (``benchmarks.split``)."""
    L = ["| preset | control periods × plant steps (chunk) | whole rollout | plant alone (`hybrid.period`) | "
         "controller alone (DSVCS step) | plant share, controller share (of the medians' sum) |",
         "|---|---|---:|---:|---:|---:|"]
    for s in splits:
        (l_min, l_med), (p_min, p_med), (c_min, c_med) = s["loop"], s["plant"], s["ctl"]
        L.append(f"| {s['preset']} | {s['periods']:,} × {s['n_sub']} ({s['chunk']}) | {sec(l_med)} median, "
                 f"{sec(l_min)} min | {sec(p_med)}, {sec(p_min)} | {sec(c_med)}, {sec(c_min)} | "
                 f"{p_med / (p_med + c_med):.0%}, {c_med / (p_med + c_med):.0%} |")
    return "\n".join(L)


def bound_table(bounds: list[dict]) -> str:
    """The rollout built each way of ``benchmarks.split.BOUNDS``, against the first and the floor."""
    L = ["| build | flags added to the loop's | rollout median, min | ÷ as built | ÷ the 30 ms floor | "
         "largest state difference from as built |", "|---|---|---:|---:|---:|---:|"]
    base = bounds[0]["rollout"][1]
    for b in bounds:
        (mn, md), flags = b["rollout"], shlex.join(b["flags"]).replace(str(INLINE_TRIG), INLINE_TRIG.name)
        L.append(f"| {b['build']} | {f'`{flags}`' if flags else '—'} | {sec(md)}, {sec(mn)} | "
                 f"{md / base:.2f} | {md / FLOOR_ROLLOUT_28:.2f} | {b['d']:.1e} |")
    return "\n".join(L)


def memo(mode: str) -> contextlib.AbstractContextManager[None]:
    """``$TETHERED_UAV_MEMO`` (``compiled.remembered``) set to mode for the block."""
    return environ(compiled.MEMO, mode)


def section(opt: Options) -> Section:
    la = loadavg()
    say(f"\n== C1, 100 s at 500 Hz (load {fmt_load(la)})")
    sc = scenarios.scenario("C1")
    D = float(sc.duration)
    plant, ctl, x0, hover, T_end = scenarios.setup(sc, seed=0)
    # compilation first (from the cache if it is warm; the first-use compile is timed in build.py)
    step, t_build0 = timed(cl.build_step, plant, ctl)
    chunk, t_compile0 = timed(cl.compile_rollout, step)
    say(f"  build_step {sec(t_build0)}, compile_rollout {sec(t_compile0)} (untimed warm-up; class {chunk.class_name()})")
    out, _ = timed(cl.rollout, chunk, plant, ctl, x0, hover, T_end)          # warm-up call

    # (a) compiled: the rollout alone, then the whole simulate_compiled and its parts
    t_roll = repeat(lambda: cl.rollout(chunk, plant, ctl, x0, hover, T_end), opt.repeats)
    say(f"  compiled rollout only: min {sec(min(t_roll))}, median {sec(stats(t_roll)[1])} ({opt.repeats} calls)")
    t_setup = repeat(lambda: scenarios.setup(sc, seed=0), opt.repeats)
    t_bstep = repeat(lambda: cl.build_step(plant, ctl), opt.repeats)
    t_warm = repeat(lambda: cl.compile_rollout(step), opt.repeats)
    with memo("on"):                                # as the tethered-uav program runs
        t_sim = repeat(lambda: scenarios.simulate_compiled("C1", seed=0), opt.repeats)
    with memo("off"):                               # what a run costs that does not find its memo (a new one)
        t_sim_off = repeat(lambda: scenarios.simulate_compiled("C1", seed=0), opt.repeats)
    run = scenarios.simulate_compiled("C1", seed=0)
    say(f"  simulate_compiled (warm cache): min {sec(min(t_sim))}, median {sec(stats(t_sim)[1])}; "
        f"status {run.status}, {len(run.switches)} mode switches")
    Xc = run.rows["x"]

    # (b) the Python-stepped path
    stepped = None
    if opt.stepped:
        t_step, res = [], None
        for _ in range(opt.stepped_repeats):
            (p_, ctl_s, res), t = timed(scenarios.simulate, "C1", seed=0)
            t_step.append(t)
        Xs = np.array(res.x[:len(ctl_s.rows)])
        t_loops = []
        for _ in range(opt.stepped_repeats):
            p2, ctl2, x02, hov2, T2 = scenarios.setup(sc, seed=0)
            t_loops.append(timed(p2.run, x02, ctl2, T2, u_a0=hov2)[1])
        t_loop = stats(t_loops)[1]
        stepped = {"t": t_step, "t_loop": t_loop, "t_loops": t_loops, "status": res.status, "diff": _state_diff(Xs, Xc),
                   "switches": len(res.switches)}
        say(f"  scenarios.simulate: min {sec(min(t_step))}, median {sec(stats(t_step)[1])}; Plant.run alone "
            f"median {sec(t_loop)}; max rel. state difference from the compiled run {stepped['diff']:.1e}")

    # (c) the lambdify + solve_ivp baseline
    base = []
    info = None
    if opt.baseline:
        say("  building the lambdified taut and slack models (SymPy derivation + lambdify) ...")
        lt, ls = lambdified(False, sc.coupling), lambdified(True, sc.coupling)
        info = {"taut": (lt.t_build, lt.t_lambdify), "slack": (ls.t_build, ls.t_lambdify)}
        H = min(opt.baseline_horizon, D)
        for method, rtol, atol in TOLERANCES:
            (pb, ctl_b, x0b, hovb, _), t_bsetup = timed(scenarios.setup, sc, seed=0)
            b = Baseline(pb, sc.coupling, method, rtol, atol)
            r, t_b = timed(b.run, ctl_b, x0b, hovb, 0.0, H)
            n = len(r.x) - 1
            diff = _state_diff(np.array(r.x[:n]), Xc[:n])
            base.append({"method": method, "rtol": rtol, "atol": atol, "H": H, "t": t_b, "t_setup": t_bsetup,
                         "t100": t_b * D / H, "nfev": r.nfev, "ivp": r.ivp_calls, "switches": len(r.switches),
                         "diff": diff})
            say(f"  baseline {method} rtol={rtol:g} atol={atol:g}: {H:g} s simulated in {sec(t_b)}"
                + (f" (scaled to {D:g} s: {sec(t_b * D / H)})" if H < D else "")
                + f"; {r.nfev} RHS evaluations, {r.ivp_calls} solve_ivp calls, {len(r.switches)} switches; "
                  f"max rel. state difference from the compiled run {diff:.1e}")

    # the whole `tethered-uav run C1` process, warm cache
    tmp = Path(tempfile.mkdtemp(prefix="bench-c1-"))
    try:
        cmd = [*_cli(), "run", "C1", "--out", str(tmp), "--quiet"]
        # as a user's process runs it: the package's bytecode cached (pip writes it at install; the warm-up here),
        # whatever PYTHONDONTWRITEBYTECODE the benchmarking shell has
        env = {k: v for k, v in os.environ.items() if k != "PYTHONDONTWRITEBYTECODE"}
        run_process(cmd, env)                                                  # warm-up, discarded
        t_proc = [run_process(cmd, env)[0] for _ in range(opt.process_repeats)]
    finally:
        shutil.rmtree(tmp, ignore_errors=True)
    say(f"  `tethered-uav run C1` process: min {sec(min(t_proc))}, median {sec(stats(t_proc)[1])} "
        f"({opt.process_repeats} runs after one warm-up)")

    out = _report(D, la, chunk, t_roll, t_setup, t_bstep, t_warm, t_sim, t_sim_off, run, stepped, base, info, t_proc, cmd)
    splits = [split(p, opt.repeats) for p in ("tuned", "authors")]
    for s in splits:
        say(f"  {s['preset']}: rollout median {sec(s['loop'][1])}; plant alone {sec(s['plant'][1])}, "
            f"controller alone {sec(s['ctl'][1])}")
    bounds = bound(opt.repeats)
    for b in bounds:
        say(f"  rollout {b['build']}: median {sec(b['rollout'][1])}, state {b['d']:.1e} from as built")
    r_min, r_med = stats(t_roll)
    best = next(b for b in bounds if b["build"] == BOUNDS[-1][0])     # sin, cos inline and the inexact flags
    out.floors.append(Floor("28", "C1 rollout (compiled closed loop, tuned preset) ≤ 30 ms",
                            f"{sec(r_med)} median, {sec(r_min)} min", r_med <= FLOOR_ROLLOUT_28,
                            "as issue 7's rollout row; limit: the plant's RK4, 4 `f_taut` per 2 ms step (200 000 per "
                            f"run: {r_med / 200_000 * 1e9:.0f} ns each with its share of the rest, where 30 ms leaves "
                            "150 ns), and the DSVCS every 20 ms (see the split below: the plant is most of it); built "
                            "with sin and cos inline (no libm call) and the flags that trade exactness for speed, the "
                            f"same rollout takes {best['rollout'][1] / bounds[0]['rollout'][1]:.2f} of its time as built "
                            f"(the bound below, timed in turns: {sec(best['rollout'][1])} median, "
                            f"{best['rollout'][1] / FLOOR_ROLLOUT_28:.2f}× the floor)"
                            + ("" if best["rollout"][1] < FLOOR_ROLLOUT_28 else ", so no build of the generated code "
                               "reaches the floor")
                            + "; only fewer evaluations (another integrator than the paper's 500 Hz RK4) would reach "
                            "it with the package's exact build"))
    a_min, a_med = splits[1]["loop"]
    out.floors.append(Floor("14", "C1 with `--preset authors` (500 Hz control) ≤ 0.4 s after compilation",
                            f"{sec(a_med)} median, {sec(a_min)} min", a_med <= FLOOR_AUTHORS,
                            f"`closed_loop.rollout` alone (50 000 control periods), median of {opt.repeats} calls"))
    out.md += f"""
### Where the rollout's time goes: plant and controller

C1, seed 0, with the tuned preset (50 Hz control) and the authors preset (500 Hz control), each
rollout (`closed_loop.rollout`, median and min of {opt.repeats} calls) beside its two halves compiled
on their own (`benchmarks/split.py`): the plant (`hybrid.period`, as built into the loop) fed the
run's own commands, and the controller's step fed the run's own states, in chunks of the loop's size
through zero-copy buffers. The halves recompute the loop's values (largest difference from the loop's:
plant state {max(s['d_plant'] for s in splits):.1e}, command {max(s['d_ctl'] for s in splits):.1e}). The
loop's median beyond the halves' ({', '.join(f"{s['preset']} {sec(s['loop'][1] - s['plant'][1] - s['ctl'][1])}"
                                              for s in splits)}) is the rest of every control period: its
row (the aux outputs and the controller's row, written for every period) and the state carried between periods.

{split_table(splits)}

### What a build could still buy: the rollout's bound

The same C1 rollout (tuned preset, seed 0) compiled four ways, each into a fresh cache, and timed in
turns ({opt.repeats} rounds of one rollout each, `benchmarks/split.py`'s `bound`): as the loop is built
(`tethered_uav.model.compiled.CFLAGS`); with sin and cos inline (`benchmarks/inline_trig.h`: reduction by
π/2 and Taylor series, no libm call); with the flags that trade exactness for speed; and with both.
The package uses none of the three: they bound what a build of the same generated code could give.
The library as built is also loaded from {len(bounds) - len(BOUNDS)} copies of its file (the same bytes): their times
differ from its own by where the code lands in memory only, the spread to read the other rows against.

{bound_table(bounds)}
"""
    return out


def _report(D, la, chunk, t_roll, t_setup, t_bstep, t_warm, t_sim, t_sim_off, run, stepped, base, info, t_proc, cmd) -> Section:
    r_min, r_med = stats(t_roll)
    s_min, s_med = stats(t_sim)
    rows = [("compiled: `closed_loop.rollout` only (after compilation)",
             "the chunked calls of the compiled `mapaccum` (5000 periods, 50 000 plant steps) + unpacking",
             len(t_roll), r_min, r_med),
            ("compiled: whole `closed_loop.simulate_compiled` (warm cache)",
             "setup + the closed loop's library, found by the run's memo (`compiled.remembered`: no graph built) + "
             "rollout + table", len(t_sim), s_min, s_med),
            ("… the same, `TETHERED_UAV_MEMO=off`", "setup + build_step + compile_rollout (serialization, hash, load) "
             "+ rollout + table: a run that is new", len(t_sim_off), *stats(t_sim_off)),
            ("… its part `scenarios.setup`", "Plant, DSVCS (Schedule.run, pre-drawn errors), x0", len(t_setup),
             *stats(t_setup)),
            ("… its part `closed_loop.build_step`", "the CasADi graph of one control period", len(t_bstep),
             *stats(t_bstep)),
            ("… its part `closed_loop.compile_rollout`, warm cache", "serialization of the mapaccum, its hash, "
             "library load", len(t_warm), *stats(t_warm))]
    if stepped:
        rows.append(("Python-stepped: `scenarios.simulate`", "setup + `Plant.run` calling the DSVCS every 20 ms, "
                     "generated C per RK4 step through `FastFunction`", len(stepped["t"]), *stats(stepped["t"])))
        rows.append(("… its part `Plant.run`", "the stepping loop alone (fresh setup each time)",
                     len(stepped["t_loops"]), *stats(stepped["t_loops"])))
    for b in base:
        scaled = b["H"] < D
        rows.append((f"baseline: lambdify + `solve_ivp` {b['method']} rtol={b['rtol']:g} atol={b['atol']:g}"
                     + (f" ({b['H']:g} s, **scaled ×{D / b['H']:g}**)" if scaled else ""),
                     "the loop: DSVCS every 20 ms, one `solve_ivp` per period (and per mode segment) "
                     "(after lambdify, excluding setup)", 1, b["t100"], b["t100"]))
    L = ["| path | what is timed | calls | min | median | × real time (median) | median ÷ compiled rollout median |",
         "|---|---|---:|---:|---:|---:|---:|"]
    for name, what, n, mn, md in rows:
        rt = "—" if name.startswith("…") and "Plant.run" not in name else f"{D / md:,.0f}×"
        L.append(f"| {name} | {what} | {n} | {sec(mn)} | {sec(md)} | {rt} | {md / r_med:,.2g} |")
    table = "\n".join(L)

    # ratios compiled : stepped : baseline
    floors = [Floor("7", "C1 (100 s at 500 Hz) ≤ 0.2 s after compilation (≥ 500× real time)",
                    f"{sec(r_med)} median, {sec(r_min)} min ({D / r_med:,.0f}× real time)", r_med <= FLOOR_ROLLOUT,
                    f"`closed_loop.rollout` alone, median of {len(t_roll)} calls")]
    ratio_lines = []
    st = stepped["t"] if stepped else None
    if base:
        fastest = min(base, key=lambda b: b["t100"])
        bt = fastest["t100"]
        tag = (f"lambdify + solve_ivp {fastest['method']} rtol={fastest['rtol']:g}"
               + (f", {fastest['H']:g} s scaled to {D:g} s" if fastest["H"] < D else ""))
        ratio = bt / r_med
        floors.append(Floor("7", "≥ 50× faster than the lambdify + solve_ivp baseline",
                            f"{ratio:,.0f}× (rollout {sec(r_med)} vs baseline {sec(bt)}); whole simulate_compiled "
                            f"{bt / s_med:,.0f}×", ratio >= FLOOR_RATIO,
                            f"compiled rollout median vs the faster of the {len(base)} baseline tolerances ({tag}), "
                            "both after their one-time preparation (compile / lambdify)"))
        if st:
            ratio_lines.append(f"- compiled rollout : Python-stepped `Plant.run` : baseline loop = 1 : "
                               f"{stepped['t_loop'] / r_med:,.1f} : {bt / r_med:,.1f}")
            ratio_lines.append(f"- whole `simulate_compiled` : whole `scenarios.simulate` : baseline (setup + loop) "
                               f"= 1 : {stats(st)[1] / s_med:,.1f} : {(bt + fastest['t_setup']) / s_med:,.1f}")
    elif st:
        ratio_lines.append(f"- compiled rollout : Python-stepped `Plant.run` = 1 : {stepped['t_loop'] / r_med:,.1f}")
    if not base:
        floors.append(Floor("7", "≥ 50× faster than the lambdify + solve_ivp baseline", "not measured (skipped)",
                            None, ""))
    p_min, p_med = stats(t_proc)
    floors.append(Floor("7", "whole `tethered-uav run C1` process ≤ 2 s, warm cache",
                        f"{sec(p_med)} median, {sec(p_min)} min", p_med <= FLOOR_PROCESS,
                        f"subprocess wall time, median of {len(t_proc)} runs after a warm-up"))
    floors.append(Floor("28", "warm `tethered-uav run C1` process ≤ 0.3 s",
                        f"{sec(p_med)} median, {sec(p_min)} min", p_med <= FLOOR_PROCESS_28,
                        "as issue 7's process row; the closed loop's library found by the run's memo (no graph built "
                        "nor serialized) and the interpreter's teardown skipped (`cli.entry`); what is left: interpreter "
                        "start, the imports of numpy, CasADi and the package, the plant and controller set up, the "
                        "rollout itself and the results written"))

    agree = [f"- compiled run: {run.status}, {len(run.switches)} mode switches "
             f"({', '.join(f'{t:.2f} s {k}' for t, k in run.switches)})."]
    if stepped:
        agree.append(f"- Python-stepped run: {stepped['status']}, {stepped['switches']} switches; largest state "
                     f"difference from the compiled run, max |Δx| / max(|x|, 1) over all states and control "
                     f"instants: {stepped['diff']:.1e}.")
    for b in base:
        agree.append(f"- baseline {b['method']} rtol={b['rtol']:g}, atol={b['atol']:g}: {b['H']:g} s simulated, "
                     f"{b['nfev']:,} right-hand-side evaluations (including the tension event's), {b['ivp']:,} "
                     f"`solve_ivp` calls, {b['switches']} mode switches; largest state difference from the compiled "
                     f"run (same measure, over its {b['H']:g} s): {b['diff']:.1e}. Setup (`scenarios.setup`) "
                     f"{sec(b['t_setup'])}.")
    if info:
        agree.append(f"- Preparing the baseline (not in its time): SymPy derivation of the runtime residuals "
                     f"{info['taut'][0]:.1f} s (taut) + {info['slack'][0]:.1f} s (slack), differentiation and "
                     f"lambdify {info['taut'][1]:.1f} s + {info['slack'][1]:.1f} s.")
    scaled = [b for b in base if b["H"] < D]
    first = next((t for t, k in run.switches if k == "slack->taut"), None)
    scale_note = (f"\n\n**The baseline was run on a shortened horizon ({scaled[0]['H']:g} s) and its time multiplied "
                  f"by {D / scaled[0]['H']:g}**"
                  + (f"; C1 is slack until {first:.1f} s, so the scaled figure does not weigh taut periods as the "
                     "full run does" if first else "") + ".") if scaled else ""
    md = f"""## 1. C1, 100 s at 500 Hz: compiled, Python-stepped, lambdify + solve_ivp

Load average at the start of this section: {fmt_load(la)}.
C1 with sensor noise on, seed 0: 5000 control periods of 20 ms, each of 10 RK4 plant steps of 2 ms
(the compiled and stepped paths), taut/slack switching, the DSVCS of Section 3 in the loop.
Compiled rollout: `{chunk.class_name()}` function (`cl_step.mapaccum({cl.CHUNK})`, from the cache keyed on its serialization).

{table}

{chr(10).join(ratio_lines)}

- The baseline (`benchmarks/baseline.py`): the taut and slack runtime models' residuals from the SymPy
  derivation (`derivation.terms.reduced_residual(slack, "paper")`, C1's coupling), linear in the
  accelerations (and T when taut): coefficient matrix and right-hand side lambdified with
  `sympy.lambdify(..., modules="numpy", cse=True)`, `np.linalg.solve` per evaluation, motor lag appended.
  The same `DSVCS` object (numpy, and the CasADi law functions it is built on) is called every 20 ms;
  each period is one `scipy.integrate.solve_ivp` call with the command held, **method RK45** (adaptive
  Dormand–Prince), with a terminal event at T = 0 (taut → slack) or r = l (slack → taut, then the plastic
  impact), the rest of the period in the new mode. Two tolerances: rtol = 1e-6, atol = 1e-8, and
  solve_ivp's default rtol = 1e-3, atol = 1e-6; the floor uses the faster of the two.
  No validity checks (32) in the baseline.

{chr(10).join(agree)}{scale_note}

Whole process: `tethered-uav {' '.join(cmd[-5:-3])} --out TMP --quiet` (TMP a temporary
folder), wall time from start to exit measured with `subprocess.run`, warm cache and the package's bytecode
cached (`PYTHONDONTWRITEBYTECODE` unset, as an installed package has it), one warm-up run discarded,
then {len(t_proc)} runs: {', '.join(sec(t) for t in t_proc)} (min {sec(p_min)}, median {sec(p_med)}).
"""
    return Section("C1", md, floors, la)
