"""Issue 18: the NMPC's cost per control period and its comparison with the tuned DSVCS.

``python -m benchmarks.nmpc --out out/nmpc --write docs/nmpc_benchmark.md`` runs C2 and E7 with
the DSVCS (compiled) and with the NMPC (stepped, ``controller = "nmpc"``), writes their results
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

from .common import fmt_load, loadavg, say

CASES = ("C2", "E7")


def metrics(res: RunResult, t_from: float, u1_cap: float) -> dict[str, float]:
    """The comparison's columns over t >= t_from (the first hand-over of the NMPC run)."""
    c = res.columns
    m = c["t"] >= t_from
    dt = float(np.median(np.diff(c["t"])))
    return {"rms_u_b": float(np.sqrt(np.nanmean((c["u_b"][m] - c["u_b_ref"][m]) ** 2))),
            "T_min": float(c["T"][m].min()), "T_max": float(c["T"][m].max()),
            "immersion_min": float(c["immersed_volume"][m].min()),
            "slack_s": float(np.sum(c["coupled"][m] < 1) * dt),
            "thrust_sat_s": float(np.sum(c["u1_cmd"][m] >= u1_cap - 1e-9) * dt)}


def qp_solvers(sc: config.ScenarioConfig, duration: float, every: int = 10) -> dict[str, dict]:
    """Each QP solver on the same QPs: the linearisation points of an NMPC run (every ``every``-th
    period), each QP solved once per solver from the same point."""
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
    out = {}
    for name in nmpc.QP_SOLVERS:
        rti = nmpc.RTI(nmpc.OCP(plant, nmpc.Settings(**{**sc.nmpc, "qp_solver": name})), ctl.dt)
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
    rows, runs, stats = [], {}, {}
    for name in CASES:
        for ctl in ("dsvcs", "nmpc"):
            sc = config.load(name, [f"controller='{ctl}'"])
            t0 = time.perf_counter()
            res = scenarios.run(sc, duration=args.duration)
            wall = time.perf_counter() - t0
            res.save(out / ctl)
            runs[name, ctl] = (res, wall)
            say(f"{name} {ctl}: {res.status}, {res['t'][-1]:.1f} s in {wall:.1f} s")
    lines = []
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
                        f"{res['t'][-1] / wall:.1f}x |")
        bad = handover.violations(res_n.columns, res_n.meta, 120.0)
        lines.append(f"- {name}: NMPC from t = {t_from:.2f} s; {s['periods']} RTI periods, solve time per period "
                     f"median {s['solve_ms_median']:.2f} ms, 99th percentile {s['solve_ms_p99']:.2f} ms, max "
                     f"{s['solve_ms_max']:.1f} ms; failed QPs {s['failed_qps']} ({s['failures']}); constraint "
                     f"violations on the results: {bad or 'none'}; active share {s['active_share']}")
    say("QP solvers on the same QPs (C2):")
    solvers = qp_solvers(config.load("C2", ["controller='nmpc'"]), min(args.duration or 40.0, 40.0))
    load1 = loadavg()
    from tethered_uav.viz.figures import nmpc_comparison
    fig = nmpc_comparison({k: v[0] for k, v in runs.items()}, Path(args.write).parent / "nmpc_comparison.png")
    st = nmpc.Settings()
    text = [
        "## NMPC (issue 18)", "",
        f"Written by `python -m benchmarks.nmpc --write {args.write}`; load average at the start "
        f"{fmt_load(load0)}, at the end {fmt_load(load1)} (2 cores, shared with other sessions: the "
        "times below are inflated by that load).", "",
        f"Horizon {st.horizon:g} s, N = {st.N} shooting intervals of {st.horizon / st.N:g} s, {st.substeps} plant RK4 "
        f"step (`step_taut`) per interval; 22 states, 4 commands and 1 slack per interval; Gauss-Newton RTI, one "
        f"condensed QP ({st.N * 5} variables) per 20 ms period, solved by {st.qp_solver}.", "",
        "Solve time per period (linearisation + QP, wall time) in the closed loops:", "", *lines, "",
        "The QP solvers that CasADi ships, on the same QPs (every 10th period of a C2 run), and IPOPT to "
        "convergence (exact Hessian) on the same problems:", "",
        "| solver | QPs | solved | median ms | 99th percentile ms |", "|---|---|---|---|---|",
        *(f"| {k} | {v['n']} | {v['ok']} | {v['median']:.2f} | {v['p99']:.2f} |" for k, v in solvers.items()), "",
        "### NMPC against the tuned DSVCS", "",
        "From the NMPC's first hand-over on (same window for both): RMS(u_b - u_b_ref) m/s, tension min / peak N, "
        "lowest immersed volume (litres), slack time s, thrust-saturated time s (the DSVCS's cap 108 N, the NMPC's "
        "bound 120 N), real-time factor of the whole run (DSVCS compiled, NMPC stepped).", "",
        "| case | controller | status | RMS u_b | T min / peak | immersion min | slack | thrust sat. | real time |",
        "|---|---|---|---|---|---|---|---|---|", *rows, "", f"![NMPC against the DSVCS]({fig.name})", ""]
    Path(args.write).write_text("\n".join(text))
    say(f"wrote {args.write} and {fig}")


if __name__ == "__main__":
    main()
