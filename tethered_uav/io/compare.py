"""Fidelity metrics of a C1/C2 run, ours beside the authors' reference, and an overlay figure."""
from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path

import numpy as np

from ..control.filters import wrap
from ..sim.columns import COLUMNS
from .results import read_table

Z_OFFSET_REFERENCE = 10.0   # the reference file's mean water level is at z = 10 m


def load_csv(path: Path, z_offset: float = 0.0, required: Sequence[str] = COLUMNS) -> dict[str, np.ndarray]:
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
        "tension mean (N)": stat(np.mean, d["T"]), "tension min (N)": stat(np.min, d["T"]),
        "tension max (N)": stat(np.max, d["T"]),
        "max altitude error (m)": stat(np.max, np.abs(d["z_u"] - d["z_u_ref"]), w20),
        "max |theta_u| (deg)": stat(lambda v: np.degrees(np.max(np.abs(v))), d["theta_u"]),
        "sway v_b min (m/s)": stat(np.min, d["v_b"]), "sway v_b max (m/s)": stat(np.max, d["v_b"]),
        "buoy path (m)": float(path), "final x_b (m)": float(d["x_b"][-1]), "final y_b (m)": float(d["y_b"][-1]),
        "duration (s)": float(t[-1]),
    }


def table(ours: dict[str, float], ref: dict[str, float]) -> str:
    lines = ["| metric | ours | reference |", "|---|---:|---:|"]
    lines += [f"| {k} | {ours[k]:.3f} | {ref[k]:.3f} |" for k in ours]
    return "\n".join(lines)
