"""What each mechanism of the ``authors`` preset does to C1: the preset, then the preset with one
group of its switches back at their off values (the tuned preset's, i.e. Table 1's and the DSVCS
defaults), each measured against the authors' run (``compare.trajectory``).

``python -m tethered_uav.scenarios.ablation --reference ../shared/reference/C1.csv --write
docs/authors_ablation.md`` (``make ablation``) writes the table from real runs.
"""
from __future__ import annotations

import argparse
from pathlib import Path

from ..io import compare
from ..io.atomic import write_text
from ..model.parameters import TABLE1
from . import config, presets
from . import run as scenarios


def _toml(v) -> str:
    return str(v).lower() if isinstance(v, bool) else repr(v)


def _plant(*keys: str) -> list[str]:
    return [f"plant.{k}={_toml(TABLE1[k])}" for k in keys]


def _controller(*keys: str) -> list[str]:
    return [f"controller.{k}={_toml(presets.CONTROLLER[k])}" for k in keys]


#: each group: its name, the authors-code.md block it comes from, the --set items that turn it off
GROUPS: tuple[tuple[str, str, list[str]], ...] = (
    ("yaw row (implicit-expansion inertia, yaw-only rotation, a44-a66, b66)", "Rigid Body Torque Equations 1",
     _plant("yaw_pitch_coupling", "yaw_only_rotation", "a44", "a55", "a66", "b66")),
    ("sway added mass a22 = 0.625", "init", _plant("a22")),
    ("heave damping b33 from their init", "init", _plant("b33")),
    ("skin friction (world-axis Re, no moments, no end faces, Re_min)", "D_1-5/Water Daming",
     _plant("skin_friction_world_re", "skin_friction_rotational", "wetted_end_faces", "Re_min")),
    ("roll/pitch the saturated world slopes", "6-DOF equations of motion Earth frame", _plant("attitude_authors")),
    ("tether switching at l + 3 mm, -0.01 N", "coupled / decoupled", _plant("taut_margin", "slack_tension")),
    ("UAV drag area 0.0331 m^2", "init", _plant("A_u1", "A_u2", "A_u3")),
    ("immersion saturated, hull wet when airborne", "Buoyancy", ["immersion='wetted'"]),
    ("their snap (rates kept, r_dot dropped)", "coupled / decoupled", ["impact='plastic'"]),
    ("500 Hz controller", "fixed step", _controller("rate_hz")),
    ("their gains, clamps, integrator bounds, gain schedule", "init / u_r_p_Lyapunov",
     _controller("gains", "clamps", "integrator_bounds", "gain_schedule")),
    ("tension estimate (world-frame vector difference)", "setpoint velocity controller",
     _controller("tension_estimate")),
    ("heave filter (true z_b through 1/(0.05s+1)^2)", "Preprocessing Unit", _controller("heave_filter")),
    ("law blend 1/(0.1s+1)^2", "u_r_p_Lyapunov radial position2", _controller("mode_blend")),
    ("reference rates differenced and bounded", "Preprocessing Unit", _controller("reference_rates")),
    ("attitude feedforward filters", "UAV controller", _controller("attitude_ff")),
    ("(56) as coded (M_cp diagonal, H_cp,1 coupling x flag)", "u_r_p_Lyapunov radial position2", _controller("cp_terms")),
    ("u_b_bar trigger", "setpoint velocity controller", _controller("ub_filter_start")),
    ("two coupling flags", "u_r_p_Lyapunov radial position2", _controller("coupling_flags")),
    ("radial PID held while pulling", "u_r_p_Lyapunov radial position2", _controller("radial_hold")),
    ("yaw command from the measured varphi", "UAV controller", _controller("yaw_reference")),
    ("buoy acceleration from the UAV's and the tether's", "Sensors and Filters", _controller("buoy_acceleration")),
    ("the tuned controller's mechanisms back on (heading filter, windup band, ...)", "(not in their code)",
     _controller("heading_filter", "windup_band", "du_max", "tilt_ff", "tau_a", "tau_heave", "radial_raw_accel")),
    ("sensor chain as coded (against the earlier stand-in authors_run)", "Sensors and Filters",
     ["sensors.model='authors_run'"]),
)
METRICS = ("position error RMS [0, 100] s (m)", "position error at the end (m)", "psi_b RMS error [12, 100] s (deg)",
           "v_b RMS error [12, 100] s (m/s)", "first taut difference (s)", "tension std / reference",
           "RMS u_b - u_b_ref / reference", "RMS alpha error / reference")
SHORT = ("pos RMS (m)", "pos end (m)", "psi_b (deg)", "v_b (m/s)", "taut (s)", "T std", "u_b err", "alpha err")


def rows(reference: Path, seed: int = 0, scenario: str = "C1") -> list[tuple[str, str, str, dict[str, float]]]:
    """(name, block, status, metrics) of the preset and of each group turned off."""
    ref = compare.load_csv(reference, compare.Z_OFFSET_REFERENCE)
    out = []
    for name, block, sets in (("authors preset", "", []), *GROUPS):
        run = scenarios.run(config.load(scenario, ["preset='authors'", *sets]), seed=seed)
        out.append((name, block, run.status, compare.trajectory(run.columns, ref)))
    return out


def markdown(table: list[tuple[str, str, str, dict[str, float]]], seed: int) -> str:
    head = ("| mechanism turned off | block (authors-code.md) | " + " | ".join(SHORT) + " |\n|---|---|"
            + "---:|" * len(SHORT) + "\n")
    body = "".join(f"| {n} | {b} | " + " | ".join(compare.cell(m[k]) for k in METRICS) + " |\n"
                   for n, b, _, m in table)
    notes = "".join(f"- {n}: {s}\n" for n, _, s, _ in table if s != "completed")
    same = [n for n, _, _, m in table[1:] if all(compare.cell(m[k]) == compare.cell(table[0][3][k]) for k in METRICS)]
    return (f"# The authors preset, mechanism by mechanism (C1, seed {seed})\n\nWritten by `python -m "
            "tethered_uav.scenarios.ablation` (`make ablation`) from real runs; do not edit by hand. First row: the "
            "preset; each further row: the preset with that group back at its off value (Table 1 / the DSVCS "
            "default), against the authors' C1 run. Ratios are ours over theirs.\n\n" + head + body
            + ("\nRows the same as the preset's to the last digit (the mechanism does not act in this run): "
               + "; ".join(same) + ".\n" if same else "") + (f"\nRuns that stopped:\n{notes}" if notes else ""))


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(prog="python -m tethered_uav.scenarios.ablation", description=__doc__.split("\n\n")[0])
    ap.add_argument("--reference", default="../shared/reference/C1.csv")
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--write", help="write the markdown table to this file")
    a = ap.parse_args(argv)
    text = markdown(rows(Path(a.reference), a.seed), a.seed)
    print(text)
    if a.write:
        write_text(a.write, text)                # atomically, as every file
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
