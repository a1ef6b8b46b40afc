"""The lumped-mass tether against the rigid one in the closed loop (issue 26): ``python -m benchmarks.tether_rigid``.

1. C2 with the rigid tether and with the two line types at their defaults (N = 10): the buoy's and the
   UAV's position RMS difference from the rigid run, the tension's mean and peak (at the UAV) while
   towing, the slack time after the first taut instant, the first taut instant and the buoy's surge
   tracking.
2. C1 as the line stiffens and lightens (EA up, w and d down, BA keeping the highest mode's damping
   ratio) against the rigid C1: the same measures; with the buoy's hinge at its centre
   (``parameters.x_GH_b = 0``, the rigid model's kinematics) and at 0.4 m (the default), and over the
   slack approach alone (the first 12.6 s, before the rigid tether's first snap).

``--centres``: instead, the C1 table of 2. and the damped table with the line's ends at the bodies' centres of
gravity (``parameters.tether_at_centres = 1``), where the rigid model's kinematics put the tether, its force still at
the hinges: the comparison on equal kinematics.
``--damped``: instead, C1 with the light thin lines stepped implicitly, lightly and critically damped
(``damped_table``). ``--sweep``: instead, C2 with each w and EA of SWEEP_W x SWEEP_EA, and each l and w of SWEEP_L x SWEEP_LW
(``sweep_table``). ``--write docs/tether.md``:
instead, the documentation page, C1, C2 and E7 with the rigid tether and the two
line types side by side, the sweep, and its figures (docs/tether_tension.png, docs/tether_C2_shapes.png).
"""
from __future__ import annotations

import argparse
from pathlib import Path

import numpy as np

import tethered_uav as tu
from tethered_uav.io.results import RunResult

TOW = 30.0          # s, the towing phase's start for the tension measures (C1, C2: the pull starts at 10 s)
# (EA, w, BA, d): the Dyneema line, then lighter and thinner (BA for zeta = 0.44 of the highest mode), then stiffer
# the line's ends at the bodies' centres of gravity, as the rigid tether's kinematics (C9) put it; its force at the hinges
CENTRES = ["parameters.tether_at_centres=1"]
STIFFER = ((2.5e5, 0.006, 12.0, 0.003), (2.5e5, 0.0006, 3.8, 0.001), (1e6, 0.0006, 7.6, 0.001),
           (4e6, 0.0006, 15.0, 0.001))


def first_taut(r: RunResult) -> float:
    """The first instant the tether counts as taut (``coupled``), NaN if never."""
    c = r["coupled"] > 0
    return float(r["t"][np.argmax(c)]) if c.any() else float("nan")


def measures(r: RunResult, ref: RunResult) -> dict[str, float]:
    """Position RMS differences from ``ref`` (buoy and UAV, over the rows both have), the tension's mean and
    peak after TOW, the slack time after the first taut instant, the first taut instant's difference from
    ref's, and the RMS of u_b minus the scenario's setpoint after 50 s."""
    n = min(len(r["t"]), len(ref["t"]))
    rms = {k: float(np.sqrt(np.mean(sum((r[f"{c}_{k}"][:n] - ref[f"{c}_{k}"][:n]) ** 2 for c in "xyz"))))
           for k in ("b", "u")}
    t, first = r["t"], first_taut(r)
    slack = float(np.sum((r["coupled"] == 0) & (t > first)) * (t[1] - t[0]))
    tow, late = t >= TOW, t >= 50.0
    u_set = r.meta["scenario_file"].get("schedule", {}).get("u_b_setpoint", 5.0)
    return {"buoy_rms": rms["b"], "uav_rms": rms["u"], "T_mean": float(np.mean(r["T"][tow])) if tow.any() else np.nan,
            "T_peak": float(np.max(r["T"])), "slack": slack, "first": first, "d_first": first - first_taut(ref),
            "u_b_rms": float(np.sqrt(np.mean((r["u_b"][late] - u_set) ** 2))) if late.any() else np.nan}


def row(name: str, m: dict[str, float]) -> str:
    return (f"| {name} | {m['buoy_rms']:.2f} | {m['uav_rms']:.2f} | {m['T_mean']:.1f} | {m['T_peak']:.0f} | "
            f"{m['slack']:.2f} | {m['first']:.2f} ({m['d_first']:+.2f}) | {m['u_b_rms']:.2f} |")


HEADER = ("| run | buoy position, RMS difference (m) | UAV (m) | T mean after 30 s (N) | T peak (N) | "
          "slack after first taut (s) | first taut (s) (difference) | RMS(u_b - setpoint) after 50 s (m/s) |\n"
          "|---|---:|---:|---:|---:|---:|---:|---:|")


def lumped_sets(EA: float, w: float, BA: float, d: float) -> list[str]:
    return ["tether.model=lumped", f"tether.EA={EA}", f"tether.w={w}", f"tether.BA={BA}", f"tether.d={d}"]


def c2_table() -> str:
    return scenario_table("C2")[0]


def c1_table(hinge: float, duration: float | None = None, centres: bool = False) -> str:
    sets = [f"parameters.x_GH_b={hinge}"] + (CENTRES if centres else [])
    ref = tu.run("C1", set=sets, duration=duration)
    rows = [row("rigid", measures(ref, ref))]
    for EA, w, BA, d in STIFFER:
        r = tu.run("C1", set=sets + lumped_sets(EA, w, BA, d), duration=duration)
        rows.append(row(f"EA {EA:.2g} N, w {w:g} kg/m, d {1e3 * d:g} mm", measures(r, ref)))
    return "\n".join([HEADER, *rows])


LINES = ("dyneema_3mm", "power_tether")
PAGE = """# A tether with mass, stretch and drag

The paper's tether is massless and inextensible: a rigid link while taut, nothing while slack, and a
plastic impact when it snaps taut. `--set tether.model=lumped` replaces it by a lumped-mass line (the
model of MoorDyn: N segments with axial stiffness and damping, weight, buoyancy and Morison drag in air
and water), attached at the hinges of both bodies; the DSVCS runs unchanged. MODEL.md, "Lumped-mass
tether", gives the model, the line types, the integrator and its checks.

```sh
tethered-uav run C2 --set tether.model=lumped                          # the Dyneema line, 10 segments
tethered-uav run C2 --set tether.model=lumped --set tether.line=power_tether --figures
tethered-uav run C2 --set tether.model=lumped --set tether.EA=1e6 --set tether.N=20
tethered-uav run C2 --set tether.model=lumped --set tether.BA=6000 --set tether.integrator=implicit   # a heavily damped line
```

A lumped run writes the tension at both ends (`T` at the UAV, `T_b` at the buoy) and the stretch into its
CSV, the line's nodes into NAME_tether.npz; `--figures` adds NAME_tether.png, and the animation draws
the sagging line. A stiff or heavily damped line takes `tether.integrator=implicit`, a backward Euler line
step that is stable at any step (MODEL.md, "The implicit line step"). `--set parameters.tether_at_centres=1`
puts the line's ends at the centres of gravity, where the rigid model's kinematics put its tether (the force
still at the hinges): not physical, but the comparison on equal kinematics, in which a light line comes within
0.5 m of the rigid run in C1 (MODEL.md, "On equal kinematics").

Below, C1, C2 and E7 as shipped (seed 0) with the rigid tether and the two line types (generated by
`python -m benchmarks.tether_rigid --write docs/tether.md`). Differences are from the rigid run; the
slack time counts the samples after the first taut instant in which the tether is slack.

{tables}

![The tension at the UAV in the three scenarios](tether_tension.png)

In E7 (system S2: 15 m of line, a 1.65 m wave) the lines bounce slack and taut far longer after their first
snap than the rigid tether does, the heavier power tether longest, and the buoy's track departs from the
rigid run's by metres; once towing, the speed still holds.

The snaps: the rigid tether's impact is plastic, the lines rebound (their tension peaks are set by EA,
and the UAV bounces slack and taut a few times before the tow settles); once towing, the mean tension is
within a few percent of the rigid one's. The buoy end's tension `T_b` swings about `T` (in C2 by 15 N
RMS while towing): the line's nodes next to the buoy pass through the wave crests, and water drag is
strong there (½ ρ_w C_dn d v² is 45 N per metre of the Dyneema line at 5 m/s, against 0.05 N in air):

![The C2 run with the Dyneema line: shapes and tensions](tether_C2_shapes.png)

## Where the DSVCS stops holding the tow

C2 with the Dyneema line's other values and each mass per length w and axial stiffness EA below
(`python -m benchmarks.tether_rigid --sweep`):

{sweep}

Up to 0.2 kg/m every run tows without a warning; the stiff line (EA = 1e6 N) degrades the surge tracking.
At 0.5 kg/m (3.5 kg of line) the DSVCS still tows, with the thrust pinned at its limit for 5–7 s and the
tether counted as slack most of the time after the first snap (the pull seldom exceeds the line's weight).
At 1 kg/m the UAV cannot carry the line: its thrust limit, 108 N, leaves 59 N above its own weight, and
the UAV reaches the sea at 15 s whatever EA is. The line's weight, not its stiffness, breaks the DSVCS here.

The same with the tether's length l (and the line's) at EA = 2.5e5 N:

{sweep_l}

What counts is the line's whole weight w l. At 3.5 kg (7 m of 0.5 kg/m) the tow holds with the thrust
pinned for a while. At 3 kg on 15 m (0.2 kg/m) the run completes, but the surge tracking is lost (2.8 m/s
RMS). At 5 kg (10 m of 0.5 kg/m) the UAV reaches the sea at 61 s, and at 7.5 kg on 15 m it never couples.
A longer light line (15 m of 0.05 kg/m, 0.75 kg) still tows, but it is slack for 43 s after its first snap.
"""


def scenario_table(name: str) -> tuple[str, dict]:
    """The rigid run and the two line types' of a shipped scenario, as a table; the runs by label."""
    runs = {"rigid": tu.run(name)}
    for line in LINES:
        runs[line] = tu.run(name, set=["tether.model=lumped", f"tether.line={line}"])
    rows = [row(k if k == "rigid" else f"lumped, {k}", measures(r, runs["rigid"])) for k, r in runs.items()]
    return "\n".join([f"**{name}** ({runs['rigid'].meta['description']})", "", HEADER, *rows]), runs


def write_page(path: Path) -> None:
    """docs/tether.md and its two figures beside it."""
    from tethered_uav.viz.figures import Figure, save_figure, tether_figure
    tables, all_runs = [], {}
    for name in ("C1", "C2", "E7"):
        table, all_runs[name] = scenario_table(name)
        tables.append(table)
    fig = Figure(figsize=(11, 8))
    for ax, (name, runs) in zip(fig.subplots(3, 1), all_runs.items()):
        for k, r in runs.items():
            ax.plot(r["t"], r["T"], lw=0.7, label=k)
        ax.set(ylabel=f"{name}: T (N)", ylim=(0, 2.5 * max(np.percentile(r["T"], 99) for r in runs.values())))
        ax.grid(alpha=0.3)
        ax.legend(fontsize=8, loc="upper right")
    ax.set(xlabel="t (s)")
    fig.tight_layout()
    save_figure(fig, path.parent / "tether_tension.png", dpi=100)
    c2 = all_runs["C2"]["dyneema_3mm"]
    save_figure(tether_figure(c2.columns, c2.arrays["line"]), path.parent / "tether_C2_shapes.png", dpi=100)
    path.write_text(PAGE.format(tables="\n\n".join(tables), sweep=sweep_table(), sweep_l=sweep_table(lengths=True)))


SWEEP_W, SWEEP_EA = (0.006, 0.05, 0.2, 0.5, 1.0), (5e4, 2.5e5, 1e6)     # kg/m, N: the Dyneema line's 0.006 and 2.5e5
SWEEP_L, SWEEP_LW = (7.0, 10.0, 15.0), (0.05, 0.2, 0.5)                # m (C2's 7 m, S1's 10, S2's 15), kg/m


def sweep_table(name: str = "C2", lengths: bool = False) -> str:
    """The scenario with the Dyneema line's other values and each w and EA of SWEEP_W x SWEEP_EA (``lengths``:
    each tether length l and w of SWEEP_L x SWEEP_LW): whether the run completes and tows without a warning,
    its slack time after the first snap, its tension's mean and peak and its surge tracking."""
    head = "| l (m) | w (kg/m) |" if lengths else "| w (kg/m) | EA (N) |"
    rows = [f"{head} status, warnings | slack after first taut (s) | T mean after 30 s (N) | T peak (N) | "
            "RMS(u_b - setpoint) after 50 s (m/s) |", "|---:|---:|---|---:|---:|---:|---:|"]
    grid = ([(f"{l:g}", f"{w:g}", [f"tether.w={w}", f"parameters.l={l}"]) for l in SWEEP_L for w in SWEEP_LW]
            if lengths else
            [(f"{w:g}", f"{EA:.2g}", [f"tether.w={w}", f"tether.EA={EA}"]) for w in SWEEP_W for EA in SWEEP_EA])
    for a, b, sets in grid:
        r = tu.run(name, set=["tether.model=lumped", *sets])
        m = measures(r, r)
        rows.append(f"| {a} | {b} | {r.status}{', ' + '; '.join(r.meta['warnings']) if r.meta['warnings'] else ''}"
                    f" | {m['slack']:.2f} | {m['T_mean']:.1f} | {m['T_peak']:.0f} | {m['u_b_rms']:.2f} |")
    return "\n".join(rows)


def damped_table(centres: bool = False) -> str:
    """C1 (the buoy's hinge at 0.4 m) with the light thin lines of STIFFER stepped implicitly (tether.integrator =
    "implicit"), at their light damping and with BA = 2 sqrt(EA l m_u): the UAV's bounce on the whole line (k = EA / l,
    c = BA / l) critically damped, its snap near the rigid tether's plastic impact. (EA = 4e6 N would need more
    body steps than the plant allows at that damping.) ``centres``: the line's ends at the centres (CENTRES)."""
    ref = tu.run("C1")
    l, m_u = ref.meta["parameters"]["l"], ref.meta["parameters"]["m_u"]
    rows = [row("rigid", measures(ref, ref))]
    for EA, w, BA, d in STIFFER[1:3]:
        for ba in (BA, 2 * np.sqrt(EA * l * m_u)):
            r = tu.run("C1", set=lumped_sets(EA, w, ba, d) + ["tether.integrator=implicit"] + (CENTRES if centres else []))
            rows.append(row(f"EA {EA:.2g} N, BA {ba:.0f} N s, implicit", measures(r, ref)))
    return "\n".join([HEADER, *rows])


def main(argv=None) -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--write", type=Path, help="write the docs page (docs/tether.md) and its figures instead")
    ap.add_argument("--sweep", action="store_true", help="the sweeps of w and EA, and of l and w, on C2 instead")
    ap.add_argument("--damped", action="store_true", help="C1 with the light thin lines stepped implicitly, lightly "
                                                           "and critically damped, instead")
    ap.add_argument("--centres", action="store_true", help="C1 as the line stiffens and lightens, and the damped lines, "
                                                            "with the line's ends at the centres (the rigid tether's), instead")
    args = ap.parse_args(argv)
    if args.write:
        write_page(args.write)
        return
    if args.sweep:
        print(sweep_table() + "\n\n" + sweep_table(lengths=True))
        return
    if args.damped:
        print(damped_table())
        return
    if args.centres:
        print("C1, the line's ends at the centres, as the line stiffens and lightens\n" + c1_table(0.4, centres=True))
        print("\nC1, the line's ends at the centres, stepped implicitly\n" + damped_table(centres=True))
        return
    print("C2, the line types\n" + c2_table())
    for hinge in (0.0, 0.4):
        print(f"\nC1, x_GH_b = {hinge} m\n" + c1_table(hinge))
    print("\nC1, x_GH_b = 0 m, the slack approach (12.6 s)\n" + c1_table(0.0, 12.6))


if __name__ == "__main__":
    main()
