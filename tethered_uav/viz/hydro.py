"""The figure of a hydro table: A(ω) and B(ω) of the plant's modes beside Table 1 (and, given, the fit)."""
from __future__ import annotations

from collections.abc import Callable
from pathlib import Path

import numpy as np
from matplotlib.figure import Figure

from ..io.atomic import save_figure

PLANT_MODES = (0, 1, 2, 5)     # surge, sway, heave, yaw: the buoy's integrated modes (Assumption 2 drops roll, pitch)
NAMES = ("surge", "sway", "heave", "roll", "pitch", "yaw")


def hydro_figure(t: dict[str, np.ndarray], table1: dict[str, float], band: tuple[float, float], title: str,
                 fitted: Callable[[int, np.ndarray], np.ndarray] | None = None) -> Figure:
    """Two rows (added mass, damping) by the four plant modes; A(∞) dashed, Table 1 dotted, the encounter
    band of the system's scenarios shaded; ``fitted(i, ω)``, if given, the fit's kernel K̂_ii(jω), drawn as
    B̂ = Re K̂ and Â = A(∞) + Im K̂ / ω."""
    fig = Figure(figsize=(13, 6), layout="constrained")
    axes = fig.subplots(2, len(PLANT_MODES), sharex=True)
    w = t["omega"]
    for col, i in enumerate(PLANT_MODES):
        top, bottom = axes[0, col], axes[1, col]
        top.plot(w, t["A"][:, i, i], label="BEM A(ω)")
        top.axhline(t["A_inf"][i, i], ls="--", c="k", lw=0.8, label="A(∞)")
        bottom.plot(w, t["B"][:, i, i], label="BEM B(ω)")
        if fitted is not None:
            fine = np.linspace(w[0], w[-1], 400)
            K = fitted(i, fine)
            top.plot(fine, t["A_inf"][i, i] + K.imag / fine, ls="--", c="C3", label="state-space fit")
            bottom.plot(fine, K.real, ls="--", c="C3", label="state-space fit")
        for ax, key in ((top, "a"), (bottom, "b")):
            ax.axhline(table1[f"{key}{i + 1}{i + 1}"], ls=":", c="C1", label="Table 1")
            if band[1] > 0:
                ax.axvspan(*band, color="0.9", zorder=0, label="encounter band")
            ax.grid(alpha=0.3)
        unit = ("kg", "N s/m") if i < 3 else ("kg m²", "N m s")
        top.set_title(NAMES[i])
        top.set_ylabel(f"a{i + 1}{i + 1} ({unit[0]})")
        bottom.set_ylabel(f"b{i + 1}{i + 1} ({unit[1]})")
        bottom.set_xlabel("ω (rad/s)")
    axes[0, 0].legend(fontsize=7)
    axes[1, 0].legend(fontsize=7)
    fig.suptitle(title)
    return fig


def write_hydro_figure(path: Path, *args, **kwargs) -> Path:
    return save_figure(hydro_figure(*args, **kwargs), path, dpi=110)
