"""Fidelity metrics of a C1/C2 run, ours beside the authors' reference, and an overlay figure."""
from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path

import numpy as np

from ..control.filters import wrap
from ..sim.columns import REFERENCE_COLUMNS
from .results import read_table

Z_OFFSET_REFERENCE = 10.0   # the reference file's mean water level is at z = 10 m


def load_csv(path: Path, z_offset: float = 0.0, required: Sequence[str] = REFERENCE_COLUMNS) -> dict[str, np.ndarray]:
    """A results or reference CSV (``results.read_table``: columns, row shapes and numbers
    checked), its heights moved down by z_offset."""
    cols = read_table(path, required)
    for k in ("z_b", "z_u", "z_u_ref", "zeta_at_buoy"):
        cols[k] = cols[k] - z_offset
    return cols


def metrics(d: dict[str, np.ndarray]) -> dict[str, float]:
    """The headline figures of the reference README, computed the same way for any run."""
    t = d["t"]
    w = (t >= 30) & (t <= 100)
    w20 = (t >= 20) & (t <= 100)
    def stat(f, e, window=w):           # NaN where the run does not reach the window
        return float(f(e[window])) if window.any() else float("nan")

    rms = lambda e: stat(lambda v: np.sqrt(np.mean(v ** 2)), e)              # noqa: E731
    taut = np.flatnonzero(d["coupled"] > 0.5)
    path = np.sum(np.hypot(np.diff(d["x_b"]), np.diff(d["y_b"])))
    return {
        "first taut (s)": float(t[taut[0]]) if taut.size else float("nan"),
        "RMS u_b - u_b_ref (m/s)": rms(d["u_b"] - d["u_b_ref"]),
        "RMS alpha error (deg)": rms(d["alpha_deg"] - d["alpha_ref_deg"]),
        "RMS azimuth error (deg)": rms(np.degrees(wrap(np.radians(d["varphi_deg"] - d["varphi_ref_deg"])))),
        "tension mean (N)": stat(np.mean, d["T"]), "tension std (N)": stat(np.std, d["T"]),
        "tension min (N)": stat(np.min, d["T"]),
        "tension max (N)": stat(np.max, d["T"]),
        "max altitude error (m)": stat(np.max, np.abs(d["z_u"] - d["z_u_ref"]), w20),
        "max abs theta_u (deg)": stat(lambda v: np.degrees(np.max(np.abs(v))), d["theta_u"]),
        "sway v_b min (m/s)": stat(np.min, d["v_b"]), "sway v_b max (m/s)": stat(np.max, d["v_b"]),
        "buoy path (m)": float(path), "final x_b (m)": float(d["x_b"][-1]), "final y_b (m)": float(d["y_b"][-1]),
        "duration (s)": float(t[-1]),
    }


#: what a table shows for a metric that a run has no value of, and the line that says why
NOT_REACHED = "—"
NOT_REACHED_NOTE = f"{NOT_REACHED}: the run ended before the metric's window (or, for a time, never reached the event)."


def cell(v: float) -> str:
    """A table's number to three decimals, or ``NOT_REACHED`` where the metric has no value (NaN)."""
    return NOT_REACHED if np.isnan(v) else f"{v:.3f}"


def with_note(lines: list[str]) -> str:
    """The table's lines, and ``NOT_REACHED_NOTE`` below them if any cell is ``NOT_REACHED``."""
    text = "\n".join(lines)
    return text + "\n\n" + NOT_REACHED_NOTE if f"| {NOT_REACHED} |" in text else text


def table(ours: dict[str, float], ref: dict[str, float], against: dict[str, float] | None = None) -> str:
    """Markdown: one run's metrics beside the reference's, then (if given) its ``trajectory`` differences."""
    lines = ["| metric | ours | reference |", "|---|---:|---:|"]
    lines += [f"| {k} | {cell(ours[k])} | {cell(ref[k])} |" for k in ours]
    if against is not None:
        lines += ["", "| against the reference | ours |", "|---|---:|"] + [f"| {k} | {cell(v)} |" for k, v in against.items()]
    return with_note(lines)


def trajectory(ours: dict[str, np.ndarray], ref: dict[str, np.ndarray]) -> dict[str, float]:
    """Trajectory-level differences from the reference, ours interpolated on its times: the
    horizontal buoy-position error (RMS over [0, 100] s and at the end of the shorter run), the psi_b
    and v_b RMS errors over [12, 100] s, the first-taut time difference (ours - theirs) and the
    tension mean and standard deviation over [30, 100] s relative to the reference's."""
    t = ref["t"][ref["t"] <= min(ours["t"][-1], ref["t"][-1]) + 1e-9]
    at = {k: np.interp(t, ours["t"], ours[k]) for k in ("x_b", "y_b", "psi_b", "v_b", "T")}
    R = {k: ref[k][:len(t)] for k in ("x_b", "y_b", "psi_b", "v_b", "T")}
    pos = np.hypot(at["x_b"] - R["x_b"], at["y_b"] - R["y_b"])

    def rms(e, lo, hi):
        w = (t >= lo) & (t <= hi)
        return float(np.sqrt(np.mean(e[w] ** 2))) if w.any() else float("nan")

    dpsi = (at["psi_b"] - R["psi_b"] + np.pi) % (2 * np.pi) - np.pi
    mo, mr = metrics(ours), metrics(ref)
    return {
        "position error RMS [0, 100] s (m)": rms(pos, 0, 100),
        "position error at the end (m)": float(pos[-1]), "end time (s)": float(t[-1]),
        "psi_b RMS error [12, 100] s (deg)": np.degrees(rms(dpsi, 12, 100)),
        "v_b RMS error [12, 100] s (m/s)": rms(at["v_b"] - R["v_b"], 12, 100),
        "first taut difference (s)": mo["first taut (s)"] - mr["first taut (s)"],
        "tension mean / reference": mo["tension mean (N)"] / mr["tension mean (N)"],
        "tension std / reference": mo["tension std (N)"] / mr["tension std (N)"],
        "RMS u_b - u_b_ref / reference": mo["RMS u_b - u_b_ref (m/s)"] / mr["RMS u_b - u_b_ref (m/s)"],
        "RMS alpha error / reference": mo["RMS alpha error (deg)"] / mr["RMS alpha error (deg)"],
    }


def side_by_side(runs: dict[str, dict[str, np.ndarray]], ref: dict[str, np.ndarray] | None = None) -> str:
    """Markdown: the headline metrics of several runs (beside the reference's, if given), then their
    trajectory differences from it (``trajectory``)."""
    heads = {k: metrics(v) for k, v in runs.items()}
    first = next(iter(heads.values()))
    if ref is None:
        lines = ["| metric | " + " | ".join(runs) + " |", "|---|" + "---:|" * len(runs)]
        return with_note(lines + [f"| {k} | " + " | ".join(cell(heads[n][k]) for n in runs) + " |" for k in first])
    mr = metrics(ref)
    lines = ["| metric | " + " | ".join(runs) + " | reference |", "|---|" + "---:|" * (len(runs) + 1)]
    lines += [f"| {k} | " + " | ".join(cell(heads[n][k]) for n in runs) + f" | {cell(mr[k])} |" for k in mr]
    traj = {k: trajectory(v, ref) for k, v in runs.items()}
    lines += ["", "| against the reference | " + " | ".join(runs) + " |", "|---|" + "---:|" * len(runs)]
    lines += [f"| {k} | " + " | ".join(cell(traj[n][k]) for n in runs) + " |" for k in next(iter(traj.values()))]
    return with_note(lines)
