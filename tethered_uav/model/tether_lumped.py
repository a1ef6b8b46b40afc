"""The lumped-mass tether (issue 26, beyond the paper): line types and the generated line.

The physics is in ``derivation/tether_lumped.py`` and generated into the group ``tether_lumped``
(``generated/tether_lumped.json`` lists its functions, sizes and parameters); this module picks a
line type, checks it and calls the generated functions. MODEL.md, "Lumped-mass tether", gives the
line types' values and their reasoning.
"""
from __future__ import annotations

import cmath
import json
import math
from dataclasses import asdict, dataclass
from functools import cached_property
from pathlib import Path

import casadi as ca
import numpy as np

from ..errors import TetheredUAVError
from .compiled import load_group
from .compiled import require as _require
from .generated import generated_dir

GROUP = "tether_lumped"


class LineError(TetheredUAVError):
    """A line type or a line that is physically meaningless, or a size the generated code lacks."""


@dataclass(frozen=True)
class LineType:
    """A cable's properties per unit length: mass w (kg/m), volume-equivalent diameter d (m), axial
    stiffness EA (N), internal damping BA (N s: tension BA times the strain rate), and the normal and
    tangential drag coefficients C_dn (on d) and C_dt (on pi d)."""
    name: str
    w: float
    d: float
    EA: float
    BA: float
    C_dn: float
    C_dt: float

    def __post_init__(self):
        for k in ("w", "d", "EA"):
            v = getattr(self, k)
            if not (isinstance(v, (int, float)) and math.isfinite(v) and v > 0):
                raise LineError(f"line type {self.name!r}: {k} = {v!r} must be a finite number > 0")
        for k in ("BA", "C_dn", "C_dt"):
            v = getattr(self, k)
            if not (isinstance(v, (int, float)) and math.isfinite(v) and v >= 0):
                raise LineError(f"line type {self.name!r}: {k} = {v!r} must be a finite number >= 0")


# typical values, MODEL.md "Lumped-mass tether": BA is numerical (near critical damping of the highest
# axial mode of 20 segments of 7 m, zeta = BA / (L_s sqrt(EA w)) = 0.9), not a measured material damping
LINE_TYPES: dict[str, LineType] = {
    "dyneema_3mm": LineType("dyneema_3mm", w=0.006, d=0.003, EA=2.5e5, BA=12.0, C_dn=1.2, C_dt=0.01),
    "power_tether": LineType("power_tether", w=0.025, d=0.005, EA=1.5e5, BA=20.0, C_dn=1.2, C_dt=0.01),
}


VALUES = ("w", "d", "EA", "BA", "C_dn", "C_dt")        # a LineType's numbers


def from_values(name: str, values: dict) -> LineType:
    """A LineType named ``name`` with the numbers VALUES of ``values`` (e.g. a resolved [tether] table)."""
    return LineType(name, **{k: values[k] for k in VALUES})


def line_type(name: str) -> LineType:
    """A line type of LINE_TYPES by name."""
    if name not in LINE_TYPES:
        raise LineError(f"unknown line type {name!r}; known: {', '.join(LINE_TYPES)}")
    return LINE_TYPES[name]


def manifest(gen_dir: Path | None = None) -> dict:
    """The group's manifest (``tether_lumped.json``)."""
    return json.loads(_require(Path(gen_dir or generated_dir()) / f"{GROUP}.json").read_text())


class Line:
    """A line of ``kind`` (a LineType or its name), unstretched length ``length`` (m), in ``n``
    segments (a size the code was generated for; default the manifest's ``default_n``). End a is the
    buoy's hinge, end b the UAV's; ``nodes`` are the n - 1 interior nodes, a column each."""

    def __init__(self, kind: LineType | str = "dyneema_3mm", length: float = 7.0, n: int | None = None,
                 gen_dir: Path | None = None):
        self.dir = Path(gen_dir or generated_dir())
        self.manifest = manifest(self.dir)
        self.type = line_type(kind) if isinstance(kind, str) else kind
        n = self.manifest["default_n"] if n is None else n
        if isinstance(n, bool) or not isinstance(n, int) or n < 2:
            raise LineError(f"segment count n = {n!r} must be an integer >= 2")
        if n not in self.manifest["sizes"]:
            raise LineError(f"segment count n = {n} was not generated; sizes: {self.manifest['sizes']}")
        if not (isinstance(length, (int, float)) and math.isfinite(length) and length > 0):
            raise LineError(f"line length = {length!r} must be a finite number > 0")
        self.n, self.length = n, float(length)
        values = {**asdict(self.type), "L": self.length}
        self.vector = np.array([values[k] for k in self.manifest["line_params"]], float)

    @cached_property
    def functions(self) -> dict[str, ca.Function]:
        """The group's functions, compiled (``load_group``)."""
        return load_group(self.dir, GROUP, manifest=f"{GROUP}.json")

    def graph(self, name: str) -> ca.Function:
        """A graph of the group (its manifest's ``graphs``, written as NAME.casadi only: the implicit line steps,
        which a plant specializes into its loop), loaded into CasADi's virtual machine."""
        if name not in self.manifest.get("graphs", ()):
            raise LineError(f"{name} is not a generated graph of {GROUP}; graphs: {self.manifest.get('graphs', [])}")
        return ca.Function.load(str(_require(self.dir / f"{name}.casadi")))

    @property
    def rhs(self) -> ca.Function:
        """``line_rhs_N{n}``: (nodes, node_vel, end_a, end_a_vel, end_b, end_b_vel, line, p, t, env) ->
        (node_acc, F_end_a, F_end_b, T_seg)."""
        return self.functions[f"line_rhs_N{self.n}"]

    @property
    def energy(self) -> ca.Function:
        """``line_energy_N{n}``: (nodes, node_vel, end_a, end_b, line, p, t, env) -> (K, U_elastic, U_gravity)."""
        return self.functions[f"line_energy_N{self.n}"]

    @property
    def segment_length(self) -> float:
        return self.length / self.n

    @property
    def omega_max(self) -> float:
        """The highest axial frequency of the discretized line, adjacent nodes in opposition:
        2 sqrt(EA / (m_s L_s)), m_s = w L_s (rad/s)."""
        L_s = self.segment_length
        return 2.0 * math.sqrt(self.type.EA / (self.type.w * L_s * L_s))

    @property
    def zeta_max(self) -> float:
        """That mode's damping ratio from the internal damping: m_s x_dd + (4 BA / L_s) x_d + (4 EA / L_s) x = 0
        gives zeta = 2 BA / (m_s L_s omega_max) = BA / (L_s sqrt(EA w))."""
        return self.type.BA / (self.segment_length * math.sqrt(self.type.EA * self.type.w))

    @property
    def rk4_step_limit(self) -> float:
        """The largest step h for which explicit RK4 is stable on that mode: |R(h lambda)| <= 1 for both
        eigenvalues lambda = omega_max (-zeta +- sqrt(zeta^2 - 1)), R(z) = 1 + z + z^2/2 + z^3/6 + z^4/24
        (2 sqrt(2) / omega_max undamped; an overdamped mode, zeta > 1, is bounded by its fast real root)."""
        z, w = self.zeta_max, self.omega_max
        root = cmath.sqrt(z * z - 1)
        lams = (w * (-z + root), w * (-z - root))
        stable = lambda h: all(abs(sum((h * lam) ** k / math.factorial(k) for k in range(5))) <= 1 + 1e-12
                               for lam in lams)                                         # noqa: E731
        lo, hi = 0.0, 4.0 / w
        for _ in range(60):
            lo, hi = ((lo + hi) / 2, hi) if stable((lo + hi) / 2) else (lo, (lo + hi) / 2)
        return lo

    def end_rate(self, mass: float) -> float:
        """The fastest rate |lambda| of a body of mass m on one segment held at its far end with the segment's
        damping, m x_dd + (BA / L_s) x_d + (EA / L_s) x = 0 (1/s): the stiffest motion a body stepped against
        given interior nodes sees (``sim.lumped``); sqrt(EA / (L_s m)) while underdamped, up to about
        BA / (L_s m) for a heavily damped line."""
        c, k = self.type.BA / self.segment_length, self.type.EA / self.segment_length
        return max(abs(lam) for lam in (-c / (2 * mass) + s * cmath.sqrt((c / (2 * mass)) ** 2 - k / mass)
                                        for s in (1, -1)))

    @property
    def euler_step_limit(self) -> float:
        """The largest step h for which semi-implicit Euler (v += h a, then x += h v; ``line_substep``) is stable
        on that mode: its update of x_dd + 2 zeta omega x_d + omega^2 x = 0 has the determinant 1 - 2 zeta omega h
        and the trace 2 - (omega h)^2 - 2 zeta omega h, and both eigenvalues lie in the unit disc (Jury) for
        omega h <= 2 (sqrt(zeta^2 + 1) - zeta) (2 / omega_max undamped)."""
        z = self.zeta_max
        return 2.0 * (math.sqrt(z * z + 1.0) - z) / self.omega_max

    def straight(self, end_a: np.ndarray, end_b: np.ndarray) -> np.ndarray:
        """Interior nodes evenly spaced on the chord from end_a to end_b (3 x (n - 1))."""
        s = np.arange(1, self.n) / self.n
        a, b = np.asarray(end_a, float), np.asarray(end_b, float)
        return a[:, None] + (b - a)[:, None] * s[None, :]
