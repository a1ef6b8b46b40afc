"""The benchmarks of issues 3, 7, 18, 26 and 28 in one run: ``python -m benchmarks.run [--write BENCHMARKS.md]``.

Sections, all measured in the same run (ratios against baselines of this run):

1. C1, 100 s at 500 Hz (``benchmarks.c1``): the compiled closed-loop rollout alone and the whole
   ``simulate_compiled``; the Python-stepped ``scenarios.simulate``; a lambdify + ``solve_ivp``
   baseline with the same DSVCS (``benchmarks.baseline``); the whole ``tethered-uav run C1`` process.
2. Per-call cost of ``f_taut`` and ``jac_f_taut`` (this module, issue 3), described below.
3. Monte Carlo throughput with 1 and 2 workers (``benchmarks.mc``).
4. ``make generate`` wall time and the first-use compile time (``benchmarks.build``).
5. The NMPC's solve time per control period on C2 and the closed loop's real-time factor, IPOPT on the
   same problems (``benchmarks.nmpc``, issue 18).
6. C2 with the lumped-mass tether against the rigid one (``benchmarks.tether``, issue 26).
7. The same taut model through PyDy, JAX, numba and the lambdify baseline beside ours (``benchmarks.peers``,
   issue 28; the peers are the ``[bench]`` extra, a peer not installed is reported as not measured).

Then the floors of both issues: measured value, met or not. ``--quick`` (and ``--skip``) are for
development: a partial run says so at the top of what it writes.

Per-call section: call paths timed for ``f_taut`` and ``jac_f_taut`` (all in the same process and run):
zero-copy ``FastFunction`` (write inputs, ``eval()``, read outputs), ``FastFunction.__call__``,
the plain compiled ``casadi.Function`` call, the CasADi virtual machine (``Function.load`` of
the serialized ``.casadi`` file), and a SymPy baseline built from the derivation itself:
``sympy.lambdify(modules="numpy", cse=True)`` of the reduced residual's coefficient matrix A
and right-hand side b, solved with ``np.linalg.solve`` per call; its Jacobian is central
finite differences of that function in x and u (2 * (18 + 4) = 44 calls).
"""
from __future__ import annotations

import argparse
import datetime as _dt
import time
import timeit
from pathlib import Path

import casadi as ca
import numpy as np

from tethered_uav.model.compiled import CFLAGS, FastFunction, compile_function
from tethered_uav.model.generated import generated_dir, load
from tethered_uav.sim import hybrid

from . import build, c1, mc, nmpc, peers, tether
from .common import Floor, Section, fmt_load, loadavg, machine, say, speed_probe, steal_seconds, test_point

REPEATS = 5
MIN_TIME = 0.2          # seconds per repeat
FLOOR_NS = 1000.0       # f_taut through the low-overhead path
FLOOR_NS_28 = 500.0     # the same, issue 28
FLOOR_SPEEDUP = 100.0   # f_taut vs lambdify
ZC_ROW = "FastFunction zero-copy (all five inputs written, eval(), outputs)"
ELL_ROW = "… the same, t written as `inputs[3][...] = t`"
XT_ROW = "… zero-copy, writing only x and t (u, p, env unchanged)"
EVAL_ROW = "… `eval()` only (inputs unchanged; ≈ the C evaluation)"


# ----------------------------------------------------------------------------- sympy baseline
def sympy_baseline():
    """lambdified f(x, u, p, t, env) -> (xdot, T) of the same reduced taut model as f_taut."""
    import sympy as sp

    from derivation import symbols as S
    from derivation.terms import reduced_residual

    t0 = time.perf_counter()
    R, names, unknowns = reduced_residual(False)
    t_build = time.perf_counter() - t0

    t0 = time.perf_counter()
    by = {s.name: s for s in (*S.q, *S.qd)}
    xs = [by[n] for n in names] + [by[n + "_d"] for n in names]
    # the residual is linear in [qdd, T]: A = dR/d(unknowns), b = -R(unknowns = 0)
    zero = {s: 0 for s in unknowns}
    A = R.jacobian(unknowns)
    b = -R.xreplace(zero)
    args = [xs, [S.u1, S.u2, S.u3, S.u4], list(S.p), S.t, list(S.ENV)]
    lam = sp.lambdify(args, [A, b], modules="numpy", cse=True, use_imps=False)
    t_lambdify = time.perf_counter() - t0
    n = len(names)

    def f(x, u, p, t, env):
        A_, b_ = lam(x, u, p, t, env)
        z = np.linalg.solve(A_, b_[:, 0])
        return np.concatenate((x[n:], z[:n])), z[n]

    def jac(x, u, p, t, env, h=1e-6):
        dx = np.empty((2 * n, 2 * n))
        du = np.empty((2 * n, 4))
        for j in range(2 * n):
            e = np.zeros(2 * n)
            e[j] = h
            dx[:, j] = (f(x + e, u, p, t, env)[0] - f(x - e, u, p, t, env)[0]) / (2 * h)
        for j in range(4):
            e = np.zeros(4)
            e[j] = h * max(1.0, abs(u[j]))
            du[:, j] = (f(x, u + e, p, t, env)[0] - f(x, u - e, p, t, env)[0]) / (2 * e[j])
        return dx, du

    return f, jac, {"build": t_build, "lambdify": t_lambdify, "sympy": sp.__version__}


# ----------------------------------------------------------------------------- timing
def per_call(stmt) -> float:
    """Best of REPEATS, each >= MIN_TIME seconds; seconds per call."""
    timer = timeit.Timer(stmt)
    number = 1
    while True:
        if timer.timeit(number) >= MIN_TIME:
            break
        number *= 2
    return min(timer.repeat(REPEATS, number)) / number


def fmt(sec: float) -> str:
    ns = sec * 1e9
    if ns < 1e3:
        return f"{ns:.0f} ns"
    if ns < 1e6:
        return f"{ns / 1e3:.2f} µs"
    return f"{ns / 1e6:.3f} ms"


def percall() -> Section:
    """Section 2: per-call cost of f_taut and jac_f_taut (issue 3)."""
    la = loadavg()
    say(f"\n== per-call cost of f_taut and jac_f_taut (load {fmt_load(la)})")
    m = load()
    x, u, p, t, env = test_point(m)
    gen = generated_dir()
    vm = {k: ca.Function.load(str(gen / f"{k}.casadi")) for k in ("f_taut", "jac_f_taut")}
    plain = {k: m[k] for k in ("f_taut", "jac_f_taut")}
    compiled = all(f.class_name() == "External" for f in plain.values())

    print("building the SymPy baseline (derivation + lambdify) ...", flush=True)
    f_sym, jac_sym, info = sympy_baseline()

    # --- the baseline must be the same model
    ref_xdot, ref_T = (np.asarray(v).ravel() for v in plain["f_taut"](x, u, p, t, env))
    s_xdot, s_T = f_sym(x, u, p, t, env)
    err_f = np.linalg.norm(s_xdot - ref_xdot) / np.linalg.norm(ref_xdot)
    err_T = abs(s_T - ref_T[0]) / abs(ref_T[0])
    if not (err_f <= 1e-9 and err_T <= 1e-9):
        raise SystemExit(f"lambdify baseline disagrees with f_taut: rel err xdot {err_f:.2e}, T {err_T:.2e}")
    J = [np.asarray(v) for v in plain["jac_f_taut"](x, u, p, t, env)]
    Jfd = jac_sym(x, u, p, t, env)
    err_J = max(np.linalg.norm(a - b) / np.linalg.norm(a) for a, b in zip(J, Jfd))
    for a, v in zip(vm["f_taut"](x, u, p, t, env), (ref_xdot, ref_T)):
        assert np.allclose(np.asarray(a).ravel(), v, rtol=1e-12, atol=1e-12)
    print(f"check: |xdot_sympy - xdot|/|xdot| = {err_f:.1e}, T {err_T:.1e}; "
          f"FD Jacobian vs jac_f_taut {err_J:.1e}", flush=True)

    # the plant's: what every run evaluates, the switches and the absent waves folded (``Model.specialized``)
    fixed = dict(hybrid.fixed_inputs(m, dict(zip(m.manifest["params"], p)), env))
    plants = {k: m.specialized(k, fixed) for k in ("f_taut", "jac_f_taut")}
    counts = {k: (vm[k].expand().n_instructions(), f.n_instructions()) for k, f in plants.items()}
    plants = {k: FastFunction(compile_function(f)) for k, f in plants.items()}
    for k, f in plants.items():
        got, want = f(x, u, p, t, env), plain[k](x, u, p, t, env)
        want = [np.ravel(np.asarray(b), 'F') for b in want]
        err = max(float(np.max(np.abs(np.ravel(a, 'F') - b)) / max(1.0, float(np.max(np.abs(b)))))
                  for a, b in zip(got, want))
        if err > 1e-12:
            raise SystemExit(f"the plant's {k} disagrees with the generated one: {err:.1e}")

    results: dict[str, dict[str, float]] = {}
    function_of: dict[str, str] = {}        # a row group's name -> the generated function it times
    cases = [(k, k, m.fast[k]) for k in plants] + [(f"{k}, the plant's", k, f) for k, f in plants.items()]
    for name, function, fast in cases:
        function_of[name] = function
        general = name == function
        xi, ui, pi, ti, ei = fast.inputs
        outs = fast.outputs
        nout = len(outs)

        def zero_copy(fast=fast, xi=xi, ui=ui, pi=pi, ti=ti, ei=ei, outs=outs, nout=nout):
            xi[...] = x
            ui[...] = u
            pi[...] = p
            ti[0] = t
            ei[...] = env
            fast.eval()
            return outs[0][0], outs[nout - 1]

        def zero_copy_ellipsis(fast=fast, xi=xi, ui=ui, pi=pi, ti=ti, ei=ei, outs=outs, nout=nout):
            xi[...] = x
            ui[...] = u
            pi[...] = p
            ti[...] = t
            ei[...] = env
            fast.eval()
            return outs[0][0], outs[nout - 1]

        def x_t_only(fast=fast, xi=xi, ti=ti, outs=outs, nout=nout):
            xi[...] = x
            ti[0] = t
            fast.eval()
            return outs[0][0], outs[nout - 1]

        rows = {ZC_ROW: lambda: zero_copy()}
        if general:
            rows[ELL_ROW] = lambda: zero_copy_ellipsis()
        rows.update({XT_ROW: lambda: x_t_only(), EVAL_ROW: fast.eval})
        if general:
            fn, vf = plain[name], vm[name]
            base = f_sym if name == "f_taut" else jac_sym
            rows.update({
                "FastFunction.__call__": lambda: fast(x, u, p, t, env),
                "casadi.Function call (compiled C)": lambda: fn(x, u, p, t, env),
                "casadi VM (Function.load of .casadi)": lambda: vf(x, u, p, t, env),
                ("sympy lambdify + np.linalg.solve" if name == "f_taut"
                 else "sympy lambdify, central FD (44 f calls)"): lambda: base(x, u, p, t, env),
            })
        results[name] = {}
        for label, stmt in rows.items():
            results[name][label] = per_call(stmt)
            print(f"  {name:11s} {label:58s} {fmt(results[name][label])}", flush=True)

    # --- report
    L = []
    L.append("| function | call path | per call | speed-up vs lambdify | × zero-copy time |")
    L.append("|---|---|---:|---:|---:|")
    for name, res in results.items():
        zc = next(iter(res.values()))
        function = function_of[name]
        lam = list(results[function].values())[-1]
        for label, sec in res.items():
            L.append(f"| `{function}`{name[len(function):]} | {label} | {fmt(sec)} | {lam / sec:,.1f}× | {sec / zc:,.2f} |")
    table = "\n".join(L)

    f_res = results["f_taut"]
    zc_f = next(iter(f_res.values()))
    lam_f = list(f_res.values())[-1]
    own = results["f_taut, the plant's"]
    zc_own, eval_own = own[ZC_ROW], own[EVAL_ROW]
    floors = [
        f"- f_taut ≤ 1 µs per call through the low-overhead path: zero-copy {fmt(zc_f)}, "
        f"`__call__` {fmt(f_res['FastFunction.__call__'])} — "
        f"**{'met' if zc_f <= FLOOR_NS * 1e-9 else 'NOT met'}** (all five inputs written). "
        f"With t written as `[...] = t`: {fmt(f_res[ELL_ROW])} "
        f"({'≤' if f_res[ELL_ROW] <= FLOOR_NS * 1e-9 else '>'} 1 µs). "
        f"Writing only x and t: {fmt(f_res[XT_ROW])} "
        f"({'≤' if f_res[XT_ROW] <= FLOOR_NS * 1e-9 else '>'} 1 µs); `eval()` alone: {fmt(f_res[EVAL_ROW])} "
        f"({'≤' if f_res[EVAL_ROW] <= FLOOR_NS * 1e-9 else '>'} 1 µs).",
        f"- f_taut ≥ 100× faster than lambdify: zero-copy {lam_f / zc_f:,.0f}×, "
        f"`__call__` {lam_f / f_res['FastFunction.__call__']:,.0f}×, "
        f"plain call {lam_f / f_res['casadi.Function call (compiled C)']:,.0f}× — "
        f"**{'met' if lam_f / zc_f >= FLOOR_SPEEDUP else 'NOT met'}** "
        f"(t as `[...] = t`: {lam_f / f_res[ELL_ROW]:,.0f}×; "
        f"x and t only: {lam_f / f_res[XT_ROW]:,.0f}×; `eval()` alone: {lam_f / f_res[EVAL_ROW]:,.0f}×).",
    ]
    floor_objs = [
        Floor("3", "`f_taut` ≤ 1 µs per call through the low-overhead path",
              f"the plant's {fmt(zc_own)} (zero-copy, all five inputs written); the generated one with every "
              f"switch an input {fmt(zc_f)}", zc_own <= FLOOR_NS * 1e-9,
              "`timeit`, best of 5 repeats of ≥ 0.2 s; the plant's: `Model.specialized` at the test point's "
              "switches and waves (what every run evaluates), compiled"),
        Floor("3", "`f_taut` ≥ 100× faster than lambdify", f"{lam_f / zc_f:,.0f}× (zero-copy vs lambdify + solve)",
              lam_f / zc_f >= FLOOR_SPEEDUP, "same run, same test point"),
        Floor("28", "`f_taut` ≤ 0.5 µs through the low-overhead path",
              f"the plant's `eval()` {fmt(eval_own)}, with all five inputs written {fmt(zc_own)}; the generated "
              f"one's `eval()` {fmt(f_res[EVAL_ROW])}", eval_own <= FLOOR_NS_28 * 1e-9,
              f"`eval()` on inputs in place (an integrator's buffers); instructions: the generated f_taut "
              f"{counts['f_taut'][0]:,}, the plant's {counts['f_taut'][1]:,} (the switches' Piecewise folded); "
              f"limit with the writes: five numpy stores from Python, about {fmt((zc_own - eval_own) / 5)} each"),
    ]
    names = m.manifest["state_taut"]
    state = ", ".join(f"{n}={x[i]:g}" for i, n in enumerate(names) if x[i] != 0) + " (all else 0)"
    md = f"""## 2. Per-call cost of the RHS and its Jacobian (issue 3)

Load average at the start of this section: {fmt_load(la)}.

### Setup

- Test point: {state}; u = {u.tolist()}; Table 1 parameters (`param_vector()`); t = {t};
  env: one wave component A = 0.75 m, T = 5.7 s (psi_w = sigma = 0), no current or wind.
- Timing: `timeit`, best of {REPEATS} repeats, each repeat ≥ {MIN_TIME} s of calls; per-call time.
- Compiled path: generated C built with `cc {' '.join(CFLAGS)}` (`tethered_uav.model.compiled.CFLAGS`)
  and loaded through `casadi.external` ({'yes' if compiled else 'NO — VM fallback was used'}).
- Zero-copy row: writes all five inputs every call — x, u, p, env as `FastFunction.inputs[i][...] = v`,
  the scalar t as `inputs[3][0] = t` (numpy's scalar element store; `[...] = t` on a 1-element
  array costs ~0.1 µs more, shown in the next row) — calls `eval()`, reads the outputs in place.
  The other "…" rows are the same path writing only x and t (an integrator step, parameters
  fixed) and `eval()` alone. Nothing is cached: every `eval()` runs the whole generated C on
  the buffers. `__call__` copies inputs in and outputs out.
  Plain and VM rows pass numpy arrays and get `casadi.DM` back.
- "The plant's" rows: the same functions as every run builds them (`Model.specialized` with
  `hybrid.fixed_inputs` at the test point: the plant switches at their Table 1 values and the absent
  wave components as constants), code-generated and compiled (`compiled.compile_function`), checked
  against the generated ones to 1e-12 first. CasADi instructions, generated -> the plant's: `f_taut`
  {counts['f_taut'][0]:,} -> {counts['f_taut'][1]:,}, `jac_f_taut` {counts['jac_f_taut'][0]:,} ->
  {counts['jac_f_taut'][1]:,}.
- SymPy baseline (same model): `derivation.terms.reduced_residual(False)` — the taut rows for
  {', '.join(names[:9])} with (67) imposed, plus the slack model's radial row at r = l — is
  linear in [q_ddot, T]; its coefficient matrix A (derivative of the
  residual in the unknowns) and b = -residual(unknowns = 0) are lambdified with
  `sympy.lambdify(..., modules="numpy", cse=True)` and solved with `np.linalg.solve` per call.
  Jacobian baseline: central finite differences of that function in x (2·18 calls) and
  u (2·4 calls), 44 calls per Jacobian (the generated `jac_f_taut` returns both df_dx and df_du).
  Building the reduced residual took {info['build']:.1f} s, differentiating/lambdifying {info['lambdify']:.1f} s.
- Agreement before timing: lambdified xdot vs `f_taut` rel. error {err_f:.1e}, T {err_T:.1e}
  (required ≤ 1e-9); FD Jacobian vs `jac_f_taut` rel. error {err_J:.1e}.

### Results

{table}

### Floors of issue 3 (details)

{chr(10).join(floors)}
"""
    print()
    print(table)
    print()
    print("\n".join(floors))
    return Section("per-call", md, floor_objs, la)


# ----------------------------------------------------------------------------- the whole run
def floors_table(floors: list[Floor]) -> str:
    L = ["| issue | floor | measured | verdict | what is measured |", "|---|---|---|---|---|"]
    for f in floors:
        verdict = "not measured" if f.met is None else ("**met**" if f.met else "**NOT met**")
        L.append(f"| {f.issue} | {f.floor} | {f.measured} | {verdict} | {f.what} |")
    return "\n".join(L)


def main(argv=None) -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--write", type=Path, metavar="FILE", help="also write the Markdown report to FILE")
    ap.add_argument("--quick", action="store_true",
                    help="development run: baseline on 5 s (scaled), 8 Monte Carlo runs, fewer repeats, "
                         "no per-call section, no generate (the report says it is partial)")
    ap.add_argument("--skip", action="append", default=[], choices=SECTIONS,
                    help="leave a section out (repeatable)")
    args = ap.parse_args(argv)
    skip = set(args.skip) | ({"percall", "generate"} if args.quick else set())
    partial = bool(skip) or args.quick
    started = _dt.datetime.now().isoformat(timespec="seconds")
    la0, t0, probe0, steal0 = loadavg(), time.perf_counter(), speed_probe(), steal_seconds()
    mach = machine()
    say("\n".join(f"{k}: {v}" for k, v in mach))
    say(f"load average at start: {fmt_load(la0)}")

    sections = []
    if "c1" not in skip:
        opt = c1.Options(baseline="baseline" not in skip, stepped="stepped" not in skip)
        if args.quick:
            opt = c1.Options(repeats=3, stepped_repeats=1, process_repeats=3, baseline_horizon=5.0,
                             baseline=opt.baseline, stepped=opt.stepped)
        sections.append(c1.section(opt))
    if "percall" not in skip:
        sections.append(percall())
    if "mc" not in skip:
        sections.append(mc.section(runs=8 if args.quick else 100, direct=None if args.quick else 1000))
    if not {"generate", "compile"} <= skip:
        sections.append(build.section("generate" not in skip, "compile" not in skip))
    if "nmpc" not in skip:
        sections.append(nmpc.section(ipopt_points=2 if args.quick else 5))
    if "tether" not in skip:
        sections.append(tether.section())
    if "peers" not in skip:
        sections.append(peers.section(batch_budget=1.0 if args.quick else peers.BATCH_BUDGET))
    la1, total, probe1, steal = loadavg(), time.perf_counter() - t0, speed_probe(), steal_seconds() - steal0

    floors = [f for s in sections for f in s.floors]
    table = floors_table(floors)
    say("\n== floors\n" + table)
    say(f"load average at end: {fmt_load(la1)}; benchmark wall time {total / 60:.1f} min")
    if not args.write:
        return
    mtable = "\n".join(f"| {k} | {v} |" for k, v in mach)
    banner = (f"\n**PARTIAL RUN** (`--quick` / `--skip {' '.join(sorted(skip))}`): not the benchmark of record; "
              "rerun without options.\n" if partial else "")
    loads = "\n".join(f"| {s.title} | {fmt_load(s.load)} |" for s in sections if s.load)
    md = f"""# Benchmarks

Generated by `python -m benchmarks.run --write {args.write}` (`make bench`), started {started}, one run of
{total / 60:.1f} min: every number below was measured in this run, every ratio against a baseline measured
in it. Do not edit by hand; rerun the command.
{banner}
## Machine

| | |
|---|---|
{mtable}
| load average at start | {fmt_load(la0)} |
| load average at end | {fmt_load(la1)} |
| speed probe at start / end (`speed_probe`: a 3,000,000-iteration Python loop, best of 3) | {probe0:.3f} s / {probe1:.3f} s |
| CPU time taken by the hypervisor during the run (/proc/stat steal) | {steal:.1f} s |

Other processes may have been running on the machine, and the host of this virtual machine may have slowed it
(the same code has run up to twice as slow from one hour to the next here, with the same load average). The speed
probe times the interpreter alone: compiled rollouts have run 30 % slower with it unchanged, so it can show a slow
host but not prove a fast one. The load average at the start of every section:

| section | load average at its start |
|---|---|
{loads}

## Floors (issues 3, 7, 18, 26 and 28), measured in this run

Reported, not asserted: a floor that is not met says so.

{table}

{chr(10).join(s.md for s in sections)}"""
    args.write.write_text(md)
    say(f"\nwrote {args.write}")


SECTIONS = ("c1", "stepped", "baseline", "percall", "mc", "generate", "compile", "nmpc", "tether", "peers")


if __name__ == "__main__":
    main()
