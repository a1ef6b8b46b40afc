"""The committed BEM tables of the buoy (``tethered_uav/hydro/data/hydro_SYSTEM.npz``, written by
``tethered-uav hydro``) and their comparison with Table 1 and the authors' code; numpy only."""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..model.parameters import parameters
from ..model.radiation_memory import DATA, SYSTEMS, load, path  # noqa: F401 (the committed tables: where, which, read)
from ..scenarios import config

OMEGA = np.round(np.arange(1, 76) * 0.2, 10)    # rad/s: 0.2-15, uniform (the radiation kernel's cosine transform)
HEADINGS = np.arange(5) * np.pi / 4      # rad: 0 (following, along +x) to pi; the hull is symmetric about both axes
PANEL = 0.025                            # m: the committed mesh (capytaine's rule allows 20.9 rad/s; its B(ω) spikes above 16.5)
MODES = ("surge", "sway", "heave", "roll", "pitch", "yaw")


def draft(p: dict[str, float]) -> float:
    """The floating draft of the cuboid hull at rest: m_b = ρ_w l_b h_b d (Archimedes, (22))."""
    return p["m_b"] / (p["rho_w"] * p["l_b"] * p["h_b"])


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


def heave_pole(t: dict) -> complex:
    """The free heave's complex frequency predicted from the BEM table alone: the root near resonance of the
    impedance C33 + s² (m_b + A33(ω)) + s B33(ω) at s = jω, continued off the axis by a cubic in s fitted
    over 6-11 rad/s (the heave resonance's neighbourhood)."""
    w, near = t["omega"], (t["omega"] >= 6.0) & (t["omega"] <= 11.0)
    s = 1j * w[near]
    Z = t["stiffness"][2, 2] + s ** 2 * (t["mass"] + t["A"][near, 2, 2]) + s * t["B"][near, 2, 2]
    roots = np.roots(np.linalg.lstsq(np.vander(s, 4), Z, rcond=None)[0])
    return complex(roots[np.argmin(np.abs(roots.imag - 8.0) + 100 * (roots.real > 0))])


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
