"""Issue 18: the NMPC's cost per control period and its comparison with the tuned DSVCS.

``python -m benchmarks.nmpc --out out/nmpc --write docs/nmpc_benchmark.md`` runs C2, E7, E3 and E5 with
the DSVCS (compiled) and with the NMPC (stepped, ``control = "nmpc"``), writes their results
into ``--out``, and writes a markdown section (solve time per period, median and 99th
percentile, the closed loop's real-time factor, the QP solvers on the same QPs, IPOPT on the
same problems) plus the comparison table and figure (docs/nmpc_comparison.png). Every number
is measured in this run; the load average is stated, the machine is shared.
"""
from __future__ import annotations

import argparse
import time
from pathlib import Path

import numpy as np

from tethered_uav.control import handover, nmpc
from tethered_uav.io.results import RunResult
from tethered_uav.scenarios import config
from tethered_uav.scenarios import run as scenarios
from tethered_uav.sim.plant import Plant

from .common import Floor, Section, fmt_load, loadavg, say

CASES = ("C2", "E7", "E3", "E5")
SURVEY = "S1_survey"
FLOOR_MEDIAN_MS, FLOOR_P99_MS, FLOOR_REAL_TIME = 5.0, 15.0, 5.0


def metrics(res: RunResult, t_from: float, u1_cap: float) -> dict[str, float]:
    """The comparison's columns over t >= t_from (the first hand-over of the NMPC run)."""
    c = res.columns
    m = c["t"] >= t_from
    dt = float(np.median(np.diff(c["t"])))
    return {"rms_u_b": float(np.sqrt(np.nanmean((c["u_b"][m] - c["u_b_ref"][m]) ** 2))),
            "T_min": float(c["T"][m].min()), "T_max": float(c["T"][m].max()),
            "immersion_min": float(c["immersed_volume"][m].min()),
            "slack_s": float(np.sum(c["coupled"][m] < 1) * dt),
            "thrust_sat_s": float(np.sum(c["u1_cmd"][m] >= u1_cap - 1e-9) * dt),
            "rms_z_u": float(np.sqrt(np.nanmean((c["z_u"][m] - c["z_u_ref"][m]) ** 2)))}


def own_settings(sc: config.ScenarioConfig) -> str:
    """The scenario's own NMPC settings (its ``[nmpc]`` table), or "defaults"."""
    flat = {**{k: v for k, v in sc.nmpc.items() if k != "weights"},
            **{f"weights.{k}": v for k, v in sc.nmpc.get("weights", {}).items()}}
    return ", ".join(f"{k} = {v:g}" if isinstance(v, float) else f"{k} = {v}" for k, v in flat.items()) or "defaults"


def in_charge(res: RunResult) -> tuple[np.ndarray, np.ndarray]:
    """(wall ms, CPU ms) of the NMPC's solve in every period it was in charge."""
    pp = res.meta["solver"]["per_period"]
    ap = np.asarray(pp["applied"], bool)
    return np.asarray(pp["solve_ms"])[ap], np.asarray(pp["cpu_ms"])[ap]


def warm(sc: config.ScenarioConfig) -> Plant:
    """Build the scenario's NMPC once, so that the timed run finds its compiled functions in the cache;
    the scenario's plant."""
    plant, dsvcs, _, hover, _ = scenarios.setup(sc)
    handover.NMPCController(dsvcs, nmpc.Settings(**sc.nmpc), u_a0=hover)
    return plant


def section(case: str = "C2", ipopt_points: int = 5) -> Section:
    """``benchmarks.run``'s NMPC section: ``case`` with the NMPC (the closed loop stepped from Python),
    the solve time per period in charge and the real-time factor of the whole run, and IPOPT to
    convergence on ``ipopt_points`` of the RTI's problems from the same run."""
    la = loadavg()
    say(f"\n== NMPC, {case} (load {fmt_load(la)})")
    sc = config.load(case, ["control='nmpc'"])
    plant = warm(sc)
    t0, c0 = time.perf_counter(), time.process_time()
    res = scenarios.run(sc)
    wall, cpu = time.perf_counter() - t0, time.process_time() - c0
    ms, cms = in_charge(res)
    T = float(res["t"][-1])
    st = nmpc.Settings(**sc.nmpc)
    points = qp_points(sc, 40.0, every=max(1, 1500 // max(ipopt_points, 1)))[:ipopt_points]
    ref = ipopt(plant, points, sc)
    say(f"  {res.status}: solve median {np.median(ms):.2f} ms, p99 {np.percentile(ms, 99):.2f} ms; "
        f"{T / wall:.1f}x real time; IPOPT median {ref['median']:.0f} ms")
    rows = [f"| RTI (one QP per period, {st.qp_solver}) | {len(ms)} | {np.median(ms):.2f} | {np.percentile(ms, 99):.2f} | "
            f"{ms.max():.2f} | {np.median(cms):.2f} | {np.percentile(cms, 99):.2f} |",
            f"| IPOPT to convergence (exact Hessian, tol 1e-10) | {ref['n']} ({ref['ok']} converged) | "
            f"{ref['median']:.1f} | {ref['p99']:.1f} | - | - | - |"]
    floors = [Floor("18", f"NMPC solve per period, median ≤ {FLOOR_MEDIAN_MS:g} ms", f"{np.median(ms):.2f} ms",
                    bool(np.median(ms) <= FLOOR_MEDIAN_MS), f"{case}, wall time of each period the NMPC is in charge"),
              Floor("18", f"NMPC solve per period, 99th percentile ≤ {FLOOR_P99_MS:g} ms",
                    f"{np.percentile(ms, 99):.2f} ms", bool(np.percentile(ms, 99) <= FLOOR_P99_MS),
                    f"{case}, as above"),
              Floor("18", f"closed loop with the NMPC ≥ {FLOOR_REAL_TIME:g}x real time", f"{T / wall:.1f}x",
                    bool(T / wall >= FLOOR_REAL_TIME), f"`scenarios.run` of {case} with `control = \"nmpc\"`, "
                    f"{T:g} s simulated, wall time of the whole run")]
    md = f"""## NMPC solve time (issue 18)

Load average at the start of this section: {fmt_load(la)}.
{case} with `control = "nmpc"` ({res.status}): the DSVCS couples, the NMPC tows from t =
{res.meta['solver']['handovers'][0][0]:.2f} s. Horizon {st.horizon:g} s, N = {st.N} shooting intervals of
{st.horizon / st.N:g} s, {st.substeps} plant RK4 steps (`step_taut`) per interval; one Gauss-Newton QP per 20 ms
period (its preparation one compiled CasADi function), {st.N * (4 + 1)} variables, solved by {st.qp_solver}.
Solve time = preparation + QP + bookkeeping, per period in charge (wall, and this process's CPU time).
The closed loop (DSVCS, NMPC and plant stepped from Python): {T:g} s simulated in {wall:.1f} s wall
({T / wall:.1f}x real time), {cpu:.1f} s CPU ({T / cpu:.1f}x). IPOPT solves the same problems from the RTI's
points of a 40 s run.

| solver | periods / problems | median ms | 99th percentile ms | max ms | CPU median ms | CPU 99th percentile ms |
|---|---:|---:|---:|---:|---:|---:|
{chr(10).join(rows)}
"""
    return Section("NMPC", md, floors, la)


def qp_points(sc: config.ScenarioConfig, duration: float, every: int = 10) -> list:
    """The RTI's linearisation points (w, x_hat, t0, refs, q) of every ``every``-th period of a run."""
    plant, dsvcs, x0, hover, _ = scenarios.setup(sc, duration=duration)
    ctl = handover.NMPCController(dsvcs, nmpc.Settings(**sc.nmpc), u_a0=hover)
    points = []
    step = ctl.rti.step

    def record(x_hat, t0, refs, q, guess_u=None):
        if ctl.rti.w is not None and len(ctl.rti.stats.t) % every == 0:
            points.append((ctl.rti.w.copy(), x_hat.copy(), t0, refs.copy(), q.copy()))
        return step(x_hat, t0, refs, q, guess_u)

    ctl.rti.step = record
    plant.run(x0, ctl, duration, u_a0=hover)
    return points


def qp_solvers(sc: config.ScenarioConfig, duration: float, every: int = 10) -> dict[str, dict]:
    """Each QP solver on the same QPs: the linearisation points of an NMPC run (every ``every``-th
    period), each QP solved once per solver from the same point."""
    points = qp_points(sc, duration, every)
    plant, dsvcs = scenarios.setup(sc, duration=duration)[:2]
    out = {}
    for name in nmpc.QP_SOLVERS:
        rti = nmpc.RTI(nmpc.OCP(plant, nmpc.Settings(**{**sc.nmpc, "qp_solver": name})), dsvcs.dt)
        ms, ok = [], 0
        for w, x_hat, t0, refs, q in points:
            rti.w = w.copy()
            good, _, qp_ms = rti.iterate(x_hat, t0, refs, q)
            ok += good
            ms.append(qp_ms)
        out[name] = {"n": len(points), "ok": ok, "median": float(np.median(ms)), "p99": float(np.percentile(ms, 99))}
        say(f"  {name}: {out[name]}")
    out["ipopt"] = ipopt(plant, points[:: max(1, len(points) // 5)], sc)
    return out


def ipopt(plant, points, sc) -> dict:
    """IPOPT to convergence on the same problems, from the RTI's point."""
    ocp = nmpc.OCP(plant, nmpc.Settings(**sc.nmpc))
    solver = ocp.nlp_solver()
    ms, ok = [], 0
    for w, x_hat, t0, refs, q in points:
        lbw, ubw = ocp.fixed(x_hat)
        t = time.perf_counter()
        solver(x0=w, p=ocp.parameters(x_hat, t0, refs, q), lbx=lbw, ubx=ubw, lbg=ocp.lbg, ubg=ocp.ubg)
        ms.append(1e3 * (time.perf_counter() - t))
        ok += bool(solver.stats()["success"])
    return {"n": len(points), "ok": ok, "median": float(np.median(ms)), "p99": float(np.percentile(ms, 99))}


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--out", default="out/nmpc")
    ap.add_argument("--write", default="docs/nmpc_benchmark.md")
    ap.add_argument("--duration", type=float, default=None, help="shorter runs, for development")
    args = ap.parse_args()
    out = Path(args.out)
    load0 = loadavg()
    rows, runs, stats, cpu = [], {}, {}, {}
    for name in (*CASES, SURVEY):
        for ctl in ("dsvcs", "nmpc"):
            sc = config.load(name, [f"control='{ctl}'"])
            if ctl == "nmpc":
                warm(sc)
            t0, c0 = time.perf_counter(), time.process_time()
            res = scenarios.run(sc, duration=args.duration)
            wall = time.perf_counter() - t0
            cpu[name, ctl] = time.process_time() - c0
            res.save(out / ctl)
            runs[name, ctl] = (res, wall)
            say(f"{name} {ctl}: {res.status}, {res['t'][-1]:.1f} s in {wall:.1f} s")
    lines, floors = [], []
    for name in CASES:
        res_n, wall_n = runs[name, "nmpc"]
        s = res_n.meta["solver"]
        t_from = s["handovers"][0][0] if s["handovers"] else float(res_n["t"][-1])
        stats[name] = s
        for ctl, cap in (("dsvcs", 108.0), ("nmpc", 120.0)):
            res, wall = runs[name, ctl]
            m = metrics(res, t_from, cap)
            rows.append(f"| {name} | {ctl} | {res.status} | {m['rms_u_b']:.3f} | {m['T_min']:.1f} / {m['T_max']:.1f} | "
                        f"{m['immersion_min'] * 1e3:.2f} | {m['slack_s']:.2f} | {m['thrust_sat_s']:.2f} | "
                        f"{m['rms_z_u']:.2f} | {res['t'][-1] / wall:.1f}x |")
        bad = handover.violations(res_n.columns, res_n.meta, 120.0)
        pp = s["per_period"]
        ap = np.asarray(pp["applied"], bool)
        wall_ms, cpu_ms = np.asarray(pp["solve_ms"])[ap], np.asarray(pp["cpu_ms"])[ap]
        fails = int(np.sum(~np.asarray(pp["success"], bool)[ap]))
        q = lambda v, p: float(np.percentile(v, p)) if len(v) else float("nan")     # noqa: E731
        lines.append(f"- {name}: {res_n.status}; NMPC in charge from t = {t_from:.2f} s for {ap.sum()} periods "
                     f"({len(ap) - ap.sum()} more in the shadow, the warm-up); solve time per period in charge: "
                     f"wall median {q(wall_ms, 50):.2f} ms, 99th percentile {q(wall_ms, 99):.2f} ms; CPU median "
                     f"{q(cpu_ms, 50):.2f} ms, 99th percentile {q(cpu_ms, 99):.2f} ms; failed QPs in charge {fails} "
                     f"(all periods: {s['failed_qps']}, {s['failures']}); constraint violations on the results: "
                     f"{bad or 'none'}; share of periods with each constraint active on the horizon "
                     + ", ".join(f"{k} {v:.3f}" for k, v in s["active_share"].items()))
        rt_wall, rt_cpu = res_n["t"][-1] / wall_n, res_n["t"][-1] / cpu[name, "nmpc"]
        floors += [f"| {name} | median solve time per period <= 5 ms | wall {q(wall_ms, 50):.2f} ms, CPU "
                   f"{q(cpu_ms, 50):.2f} ms | {'met' if q(wall_ms, 50) <= 5 else 'not met'} |",
                   f"| {name} | 99th percentile <= 15 ms | wall {q(wall_ms, 99):.2f} ms, CPU {q(cpu_ms, 99):.2f} ms | "
                   f"{'met' if q(wall_ms, 99) <= 15 else 'not met'} |",
                   f"| {name} | closed loop >= 5x real time | wall {rt_wall:.1f}x, CPU {rt_cpu:.1f}x | "
                   f"{'met' if rt_wall >= 5 else 'not met'} |",
                   f"| {name} | no constraint violated, taut after coupling | {bad or 'none'} ({res_n.status}) | "
                   f"{'met' if not bad and res_n.completed else 'not met'} |"]
    survey = []
    for ctl in ("dsvcs", "nmpc"):
        res, wall = runs[SURVEY, ctl]
        p = res.meta["path"]
        f = lambda v: "-" if v is None else f"{v:.2f}"                                  # noqa: E731
        survey.append(f"| {ctl} | {res.status} | {f(p['cross_track_rms_legs'])} | {f(p['cross_track_max_legs'])} | "
                      f"{res['t'][-1] / wall:.1f}x |")
    rms = runs[SURVEY, "nmpc"][0].meta["path"]["cross_track_rms_legs"]
    ok = rms is not None and rms <= 2 and runs[SURVEY, "nmpc"][0].completed
    floors.append(f"| {SURVEY} | cross-track RMS on the legs <= 2 m with the NMPC | "
                  f"{'-' if rms is None else f'{rms:.2f} m'} ({runs[SURVEY, 'nmpc'][0].status}) | "
                  f"{'met' if ok else 'not met'} |")
    from tethered_uav.viz.figures import path_figure
    for ctl in ("dsvcs", "nmpc"):
        res = runs[SURVEY, ctl][0]
        path_figure(res.columns, res.meta["path"]).savefig(Path(args.write).parent / f"survey_{ctl}.png", dpi=120)
    say("QP solvers on the same QPs (C2):")
    solvers = qp_solvers(config.load("C2", ["control='nmpc'"]), min(args.duration or 40.0, 40.0))
    load1 = loadavg()
    from tethered_uav.viz.figures import nmpc_comparison
    fig = nmpc_comparison({k: v[0] for k, v in runs.items() if k[0] in CASES}, Path(args.write).parent / "nmpc_comparison.png")
    st = nmpc.Settings()
    text = [
        "## NMPC (issue 18)", "",
        f"Written by `python -m benchmarks.nmpc --write {args.write}`; load average at the start "
        f"{fmt_load(load0)}, at the end {fmt_load(load1)} (2 cores, shared with other sessions: "
        "a load above 0 inflates the times below).", "",
        f"Horizon {st.horizon:g} s, N = {st.N} shooting intervals of {st.horizon / st.N:g} s, {st.substeps} plant RK4 "
        f"step (`step_taut`) per interval; 22 states, 4 commands and 1 slack per interval; Gauss-Newton RTI, one "
        f"condensed QP ({st.N * 5} variables) per 20 ms period, solved by {st.qp_solver}.", "",
        "Solve time per period (linearisation + QP, wall time) in the closed loops:", "", *lines, "",
        "The QP solvers that CasADi ships, on the same QPs (every 10th period of a C2 run), and IPOPT to "
        "convergence (exact Hessian) on the same problems:", "",
        "| solver | QPs | solved | median ms | 99th percentile ms |", "|---|---|---|---|---|",
        *(f"| {k} | {v['n']} | {v['ok']} | {v['median']:.2f} | {v['p99']:.2f} |" for k, v in solvers.items()), "",
        "The issue's floors, measured here:", "", "| case | floor | measured | |", "|---|---|---|---|", *floors, "",
        "### NMPC against the tuned DSVCS", "",
        "From the NMPC's first hand-over on (same window for both): RMS(u_b - u_b_ref) m/s, tension min / peak N, "
        "lowest immersed volume (litres), slack time s, thrust-saturated time s (the DSVCS's cap 108 N, the NMPC's "
        "bound 120 N), RMS(z_u - z_u_ref) m (the DSVCS's altitude reference; an NMPC with `z_u_offset` flies "
        "under it by design), real-time factor of the whole run (DSVCS compiled, NMPC stepped).", "",
        "| case | controller | status | RMS u_b | T min / peak | immersion min | slack | thrust sat. | RMS z_u | real time |",
        "|---|---|---|---|---|---|---|---|---|---|", *rows, "",
        "The NMPC's settings that a scenario sets for itself (its `[nmpc]` table; MODEL.md, \"NMPC\"):", "",
        *(f"- {n}: {own_settings(config.load(n))}" for n in (*CASES, SURVEY)), "",
        f"![NMPC against the DSVCS]({fig.name})", "",
        f"### The lawn-mower survey ({SURVEY})", "",
        "Four 100 m legs 20 m apart, an 80 m lead-in, current 1 m/s across the legs, system S1, 2 m/s along the "
        "path; cross-track error of the guidance on the legs (m):", "",
        "| controller | status | RMS | max | real time |", "|---|---|---|---|---|", *survey, "",
        "![survey with the DSVCS](survey_dsvcs.png) ![survey with the NMPC](survey_nmpc.png)", ""]
    Path(args.write).write_text("\n".join(text))
    say(f"wrote {args.write} and {fig}")


if __name__ == "__main__":
    main()
