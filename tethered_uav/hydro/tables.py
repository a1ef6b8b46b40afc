"""The committed BEM tables of the buoy (``tethered_uav/hydro/data/hydro_SYSTEM.npz``, written by
``tethered-uav hydro``) and their comparison with Table 1 and the authors' code; numpy only."""
from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np

from ..errors import ConfigError
from ..model.parameters import parameters
from ..scenarios import config

DATA = Path(__file__).resolve().parent / "data"
SYSTEMS = ("table1", "S1", "S2")          # the systems whose tables are committed
OMEGA = np.round(np.arange(1, 76) * 0.2, 10)    # rad/s: 0.2-15, uniform (the radiation kernel's cosine transform)
HEADINGS = np.arange(5) * np.pi / 4      # rad: 0 (following, along +x) to pi; the hull is symmetric about both axes
PANEL = 0.025                            # m: the committed mesh (capytaine's rule allows 20.9 rad/s; its B(ω) spikes above 16.5)
MODES = ("surge", "sway", "heave", "roll", "pitch", "yaw")


def draft(p: dict[str, float]) -> float:
    """The floating draft of the cuboid hull at rest: m_b = ρ_w l_b h_b d (Archimedes, (22))."""
    return p["m_b"] / (p["rho_w"] * p["l_b"] * p["h_b"])


def path(system: str, folder: Path = DATA) -> Path:
    return Path(folder) / f"hydro_{system}.npz"


def load(system: str, folder: Path = DATA) -> dict[str, np.ndarray]:
    """The arrays of a hydro table (``hydro.bem.hull_tables``) and the command that wrote it."""
    if system not in SYSTEMS and folder == DATA:
        raise ConfigError(f"hydro: no committed table for system {system!r} (committed: {', '.join(SYSTEMS)})")
    with np.load(path(system, folder), allow_pickle=False) as f:
        return {k: f[k] for k in f.files}


def encounter_band(system: str) -> tuple[float, float]:
    """The lowest and highest encounter frequency (34) |ω − k U cos β| of the system's scenarios' waves
    over every heading β, with U up to the surge set-point plus the current (a bound on the speed)."""
    low, high = np.inf, 0.0
    for name in config.names():
        sc = config.load(name)
        if sc.system != system:
            continue
        U = sc.schedule.u_b_setpoint + sc.env.U_1
        for T in sc.env.waves.T:
            w = 2 * np.pi / T
            kU = w ** 2 / parameters(system)["g"] * U
            low, high = min(low, max(w - kU, 0.0)), max(high, w + kU)
    return (low, high) if high > 0 else (0.0, 0.0)


def wave_frequencies(system: str) -> list[float]:
    """The distinct wave frequencies 2π/T of the scenarios that use ``system``."""
    found = {round(2 * np.pi / T, 6) for n in config.names() if (sc := config.load(n)).system == system
             for T in sc.env.waves.T}
    return sorted(found)


def heave_resonance(t: dict[str, np.ndarray]) -> float:
    """The undamped heave natural frequency: ω² (m_b + A33(ω)) = C33, A33 interpolated in the table
    (NaN if it is outside the table's range)."""
    w, a33, c33 = t["omega"], t["A"][:, 2, 2], t["stiffness"][2, 2]
    residual = w ** 2 * (t["mass"] + a33) - c33
    crossing = np.flatnonzero(np.diff(np.sign(residual)))
    if crossing.size == 0:
        return float("nan")
    i = int(crossing[0])
    return float(w[i] - residual[i] * (w[i + 1] - w[i]) / (residual[i + 1] - residual[i]))


@dataclass(frozen=True)
class Row:
    name: str
    unit: str
    table1: float
    authors: float | None
    bem: list[float]


def comparison(system: str, t: dict[str, np.ndarray]) -> tuple[list[str], list[Row]]:
    """Table 1's, the authors' and the BEM's a_ii, b_ii at the system's wave frequencies, its heave
    resonance and (added mass) infinite frequency. The authors' code: a11 = a22 = 0.05 m_b, a33 = m_b,
    b33 = 2 m_b mean(ω) (authors-code.md; here over the system's wave frequencies)."""
    p = parameters(system)
    waves, wn = wave_frequencies(system), heave_resonance(t)
    where = [*waves] + ([wn] if np.isfinite(wn) else [])
    heads = ([f"ω = {w:.3g} (wave)" for w in waves] + ([f"ω = {wn:.3g} (heave resonance)"] if np.isfinite(wn) else [])
             + ["ω = ∞"])
    authors = {"a11": 0.05 * p["m_b"], "a22": 0.05 * p["m_b"], "a33": p["m_b"],
               "b33": 2 * p["m_b"] * float(np.mean(waves)) if waves else None}
    rows = []
    for kind, key in (("a", "A"), ("b", "B")):
        for i in range(6):
            name = f"{kind}{i + 1}{i + 1}"
            unit = ("kg" if i < 3 else "kg m²") if kind == "a" else ("N s/m" if i < 3 else "N m s")
            at = [float(np.interp(w, t["omega"], t[key][:, i, i])) for w in where]
            at.append(float(t["A_inf"][i, i]) if kind == "a" else 0.0)
            rows.append(Row(name, unit, p[name], authors.get(name), at))
    return heads, rows


def markdown(system: str, t: dict[str, np.ndarray]) -> str:
    """The comparison as a markdown table."""
    heads, rows = comparison(system, t)
    out = ["| | unit | Table 1 | authors' code | " + " | ".join(f"BEM, {h}" for h in heads) + " |",
           "|---|---|---|---|" + "---|" * len(heads)]
    for r in rows:
        authors = "—" if r.authors is None else f"{r.authors:.4g}"
        out.append(f"| {r.name} | {r.unit} | {r.table1:.4g} | {authors} | " + " | ".join(f"{v:.4g}" for v in r.bem) + " |")
    return "\n".join(out)
