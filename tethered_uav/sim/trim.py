"""Steady towing of the taut system in calm water, and the model linearised about it.

The trim: the buoy moves over the ground at constant velocity with surge u_b (its yaw-frame
velocity [u_b, v_b] of (3)), the tether at constant elevation alpha and azimuth varphi, the UAV
yaw psi_u = varphi (47), every rate of the angles zero. The buoy's sway *through the water* is
zero: v_b is the current's component across the heading (with b22 = 0 the sway damping is
quadratic, so a free v_b would be a degenerate root). The unknowns
w = [z_b, phi_u, theta_u, psi_b, u1, u2, u3, u4] make the generated f_taut's accelerations vanish:
all except the buoy's acceleration across its heading, which vanishes by symmetry when the tether
pulls along the heading (a hinge offset r_GH,b on the buoy's x axis); it is checked afterwards
with all the others. Derivatives come from CasADi AD of the generated functions.
"""
from __future__ import annotations

from dataclasses import dataclass, field

import casadi as ca
import numpy as np

from ..model.environment import Environment
from .plant import Plant

UNKNOWNS = ("z_b", "phi_u", "theta_u", "psi_b", "u1", "u2", "u3", "u4")
RESIDUAL_TOL = 1e-9     # max |acceleration| accepted at the trim (m/s^2, rad/s^2)
DOMINANT = 0.3          # a coordinate counts in a mode's label above this share of the largest


@dataclass(frozen=True)
class Mode:
    """One eigenvalue of A (a complex pair counted once) and the coordinates that dominate it."""
    eigenvalue: complex
    omega_n: float          # natural frequency |lambda|, rad/s
    zeta: float             # damping ratio -Re(lambda)/|lambda|
    period: float           # 2 pi / |Im(lambda)| in s, inf for a real eigenvalue
    states: tuple[str, ...]

    @property
    def kind(self) -> str:
        if self.eigenvalue.real > 0:
            return "unstable"
        if self.eigenvalue.real == 0:
            return "undamped"
        return "oscillatory" if np.isfinite(self.period) else "real"


@dataclass(frozen=True)
class ZeroModes:
    """The zero eigenvalues of A: ``count`` of them; ``cyclic`` coordinates (their column of A is zero),
    one each; ``free`` double integrators (their acceleration row is zero, as the UAV attitude's with the
    torques held), two each; ``neutral`` directions of the null space of A that lie mostly in the other
    coordinates (by their dominant coordinates), one each."""
    count: int
    cyclic: tuple[str, ...]
    free: tuple[str, ...]
    neutral: tuple[tuple[str, ...], ...]

    @property
    def explained(self) -> int:
        return len(self.cyclic) + 2 * len(self.free) + len(self.neutral)

    def describe(self) -> str:
        other = self.count - self.explained
        return (f"{self.count} zero eigenvalues: cyclic {', '.join(self.cyclic) or '-'} (one each); double "
                f"integrators with the inputs held (two each): {', '.join(self.free) or '-'}"
                + "".join(f"; neutral {' + '.join(c)} (one)" for c in self.neutral)
                + (f"; {other} other" if other else ""))


@dataclass
class Trim:
    """A steady towing state of the taut model with its linearisation x_dot = A dx + B du."""
    names: list[str]
    x: np.ndarray           # taut state (manifest "state_taut")
    u: np.ndarray           # [u1, u2, u3, u4]
    T: float                # tether tension, N
    A: np.ndarray
    B: np.ndarray
    modes: list[Mode]       # nonzero eigenvalues
    zero: ZeroModes
    u_b: float
    alpha: float
    varphi: float
    u_r: float              # surge speed through the water, m/s
    current: tuple[float, float]
    coupling: str
    system: str
    residual: float         # max |acceleration| of a fresh f_taut evaluation
    plant: Plant = field(repr=False)

    def value(self, name: str) -> float:
        """One entry of the trim state by name, e.g. ``"z_b"``."""
        return float(self.x[self.names.index(name)])

    def plant_state(self) -> np.ndarray:
        """The trim state as a ``Plant`` state vector (with r = l, r_d = 0)."""
        return self.plant.state(**dict(zip(self.names, self.x)))

    def report(self) -> str:
        """The trim, its checks and the modes as text (angles in degrees)."""
        def deg(v: float) -> float:
            return _shown(np.degrees(v))
        a = self.plant.aux(self.plant_state(), 0.0)
        hang = float(a["T_hang"][0])
        lines = [
            f"trim: u_b = {self.u_b:g} m/s, alpha = {deg(self.alpha):g} deg, varphi = {deg(self.varphi):g} deg, "
            f"system {self.system}, coupling {self.coupling}, current U_1 = {self.current[0]:g} m/s at "
            f"psi_1 = {deg(self.current[1]):g} deg, calm water",
            f"  buoy: z_b = {self.value('z_b'):.6f} m, psi_b = {deg(self.value('psi_b')):.4f} deg, "
            f"velocity [{_shown(self.value('x_b_d')):.4f}, {_shown(self.value('y_b_d')):.4f}] m/s, surge through "
            f"the water u_r = {self.u_r:.4f} m/s, immersed volume {a['Upsilon_im'][0]:.6g} m^3 (32)",
            f"  UAV: phi_u = {deg(self.value('phi_u')):.4f} deg, theta_u = {deg(self.value('theta_u')):.4f} deg, "
            f"psi_u = {deg(self.value('psi_u')):.4f} deg (47), r_u = [{', '.join(f'{v:.3f}' for v in a['r_u'])}] m",
            f"  input: u1 = {self.u[0]:.4f} N, u2..u4 = [{', '.join(f'{_shown(v):.3g}' for v in self.u[1:])}] N m"
            + (f"  (above the thrust limit {self.plant.act[1]:g} N)" if self.u[0] > self.plant.act[1] else ""),
            f"  tension T = {self.T:.4f} N (30: T > 0; 31: T < m_b g / sin(alpha) = {hang:.2f} N)",
            f"  max |acceleration| at the trim: {self.residual:.2e}",
            f"modes of A ({len(self.x)} states): {self.zero.describe()}",
            f"  {'eigenvalue':>24s} {'omega_n rad/s':>13s} {'zeta':>8s} {'period s':>9s}  kind         dominant",
        ]
        for m in self.modes:
            ev = f"{m.eigenvalue.real:.4g}" + (f" ± {abs(m.eigenvalue.imag):.4g}j" if m.eigenvalue.imag else "")
            lines.append(f"  {ev:>24s} {m.omega_n:13.4g} {m.zeta:8.4f} {m.period:9.4g}  {m.kind:12s} "
                         f"{', '.join(m.states)}")
        return "\n".join(lines)


def _shown(v: float) -> float:
    """v for printing, with rounding residue (|v| < 1e-12) shown as 0."""
    return 0.0 if abs(v) < 1e-12 else float(v)


def _functions(plant: Plant) -> tuple[ca.Function, ca.Function | None]:
    """The f_taut of the plant's coupling and its generated Jacobian, if any."""
    name = "f_taut" + plant.suffix
    return plant.model.casadi(name), plant.model.functions.get("jac_" + name)


def _state(plant: Plant, w: ca.MX, u_b: float, alpha: float, varphi: float) -> ca.MX:
    """The taut state of unknowns w: buoy at the origin, sway through the water zero, rates zero."""
    names = plant.model.manifest["state_taut"]
    x = [ca.MX(0.0)] * len(names)
    x[names.index("z_b")], x[names.index("alpha")], x[names.index("varphi")] = w[0], alpha, varphi
    x[names.index("phi_u")], x[names.index("theta_u")] = w[1], w[2]
    x[names.index("psi_u")], x[names.index("psi_b")] = varphi, w[3]
    water = plant.model.casadi("water_velocity")(ca.vertcat(0, 0, w[0]), 0.0, plant.p, plant._env0)
    yaw_frame = plant.model.casadi("yaw_frame")                                     # (3)
    v_b = yaw_frame(w[3], water)[1]                      # the current across the heading
    v_W = yaw_frame(-w[3], ca.vertcat(u_b, v_b, 0))      # back to W: R_z(psi_b) = R_z(-psi_b)^T
    x[names.index("x_b_d")], x[names.index("y_b_d")] = v_W[0], v_W[1]
    return ca.vertcat(*x)


def _guess(plant: Plant, varphi: float) -> np.ndarray:
    """Floating buoy, level UAV hovering, buoy heading along the tether."""
    z_b = plant.floating_z_b(plant.state())
    return np.array([z_b, 0.0, 0.0, varphi, plant.params["m_u"] * plant.params["g"], 0.0, 0.0, 0.0])


def _residual(plant: Plant, names: list[str], xdot: ca.MX, psi_b: ca.MX) -> ca.MX:
    """The accelerations, the buoy's two horizontal ones replaced by the one along its heading."""
    acc = xdot[len(names) // 2:]
    along = plant.model.casadi("yaw_frame")(psi_b, acc[:3])[0]                    # (3)
    return ca.vertcat(along, acc[2:])


def _solve(plant: Plant, f: ca.Function, u_b: float, alpha: float, varphi: float) -> tuple[np.ndarray, np.ndarray]:
    """Newton's method (CasADi rootfinder) on the 8 unknowns; returns the state and input."""
    names = plant.model.manifest["state_taut"]
    w = ca.MX.sym("w", len(UNKNOWNS))
    x = _state(plant, w, u_b, alpha, varphi)
    xdot = f(x, w[4:], plant.p, 0.0, plant._env0)[0]
    g = ca.Function("g", [w], [_residual(plant, names, xdot, w[3])])
    solver = ca.rootfinder("trim", "newton", g, {"abstol": 1e-12, "max_iter": 60, "error_on_fail": False,
                                                 "show_eval_warnings": False})
    sol = solver(_guess(plant, varphi))
    finite = bool(np.all(np.isfinite(np.asarray(sol))))
    if not (solver.stats()["success"] and finite):
        status = solver.stats()["return_status"] if finite else "non-finite iterate"
        raise ValueError(f"trim did not converge (Newton: {status}) for u_b = {u_b:g} m/s, "
                         f"alpha = {np.degrees(alpha):g} deg: there may be no steady tow here (a tension above "
                         "(31) would lift the buoy clear of the water, (32))")
    xs = ca.Function("x", [w], [x])(sol)
    return np.asarray(xs, float).ravel(), np.asarray(sol, float).ravel()[4:]


def _check(plant: Plant, x: np.ndarray, u: np.ndarray, f: ca.Function) -> tuple[float, float]:
    """A fresh f_taut evaluation at the trim: (max |acceleration|, T); raises unless (30), (32) hold."""
    xdot, T = (np.asarray(v, float).ravel() for v in f(x, u, plant.p, 0.0, plant._env0))
    acc = np.abs(xdot[len(x) // 2:])
    residual = float(np.max(acc))
    if not residual <= RESIDUAL_TOL:
        worst = plant.model.manifest["state_taut"][len(x) // 2 + int(np.argmax(acc))]
        raise ValueError(f"trim not reached: |d {worst}/dt| = {residual:.3g} > {RESIDUAL_TOL:g} (a buoy pulled "
                         "across its heading would need a sideslip, which this trim does not model)")
    if not T[0] > 0:
        raise ValueError(f"trim violates (30): tension T = {T[0]:.4g} N <= 0 (the buoy must move faster "
                         "than the current along its heading)")
    volume = plant.aux(plant.state(**dict(zip(plant.model.manifest["state_taut"], x))), 0.0)["Upsilon_im"][0]
    if not volume > 0:
        raise ValueError("trim violates (32): the buoy is lifted clear of the water (immersed volume 0)")
    return residual, float(T[0])


def linearise(plant: Plant, x: np.ndarray, u: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """A = df/dx, B = df/du of the taut model at (x, u): the generated jac_f_taut where it exists
    (full coupling), else CasADi AD of the generated f_taut."""
    f, jac = _functions(plant)
    if jac is None:
        xs, us = ca.MX.sym("x", f.size1_in(0)), ca.MX.sym("u", f.size1_in(1))
        xdot = f(xs, us, plant.p, 0.0, plant._env0)[0]
        jac = ca.Function("jac_ad", [xs, us], [ca.jacobian(xdot, xs), ca.jacobian(xdot, us)])
        return tuple(np.asarray(m, float) for m in jac(x, u))
    return tuple(np.asarray(m, float) for m in jac(x, u, plant.p, 0.0, plant._env0))


def _tiny(A: np.ndarray, rel: float = 1e-6) -> float:
    """|lambda| below this (rel = 1e-6) is a zero eigenvalue: a 2x2 Jordan block (a double integrator)
    splits numerically into about +-sqrt(eps |A|), far below it. With rel = 1e-10 it bounds the real
    or imaginary parts that are rounding (of order eps |A|)."""
    return rel * max(1.0, float(np.linalg.norm(A, 2)))


def modes(A: np.ndarray, names: list[str]) -> list[Mode]:
    """The nonzero eigenvalues of A, a complex pair once, each with omega_n, zeta, period and the
    coordinates dominating the position part of its eigenvector (v_rate = lambda v_position, so
    that part is never zero); fastest decay last."""
    lam, vec = np.linalg.eig(A)
    n, tiny, fine = len(names) // 2, _tiny(A), _tiny(A, 1e-10)
    out = []
    for k in np.argsort(-lam.real):
        if abs(lam[k]) < tiny or lam[k].imag < -fine:
            continue
        ev = complex(*(v if abs(v) >= fine else 0.0 for v in (lam[k].real, lam[k].imag)))
        w = np.abs(vec[:n, k])
        states = tuple(names[i] for i in np.argsort(-w) if w[i] >= DOMINANT * w.max())
        period = 2 * np.pi / ev.imag if ev.imag else float("inf")
        out.append(Mode(ev, abs(ev), 0.0 - ev.real / abs(ev), period, states))
    return out


def zero_modes(A: np.ndarray, names: list[str]) -> ZeroModes:
    """The zero eigenvalues of A explained by its structure (see ``ZeroModes``); the null space comes from
    the SVD of A, projected off the cyclic and free coordinates."""
    n, tiny = len(names) // 2, _tiny(A)
    cyclic = [i for i in range(n) if np.all(np.abs(A[:, i]) < tiny)]
    free = [i for i in range(n) if np.all(np.abs(A[n + i]) < tiny)]
    _, sv, vt = np.linalg.svd(A)
    rest = [i for i in range(2 * n) if i not in cyclic and i not in free and i - n not in free]
    u, sp, _ = np.linalg.svd(vt[sv < tiny][:, rest].T, full_matrices=False)
    neutral = []
    for k in np.flatnonzero(sp > DOMINANT):             # mostly outside the cyclic and free coordinates
        w = np.abs(u[:, k])
        neutral.append(tuple(names[rest[i]] for i in np.argsort(-w) if w[i] >= DOMINANT * w.max()))
    return ZeroModes(int(np.sum(np.abs(np.linalg.eigvals(A)) < tiny)), tuple(names[i] for i in cyclic),
                     tuple(names[i] for i in free), tuple(neutral))


def trim(u_b: float, alpha: float, varphi: float, system: str = "table1", params: dict[str, float] | None = None,
         current: tuple[float, float] = (0.0, 0.0), coupling: str = "paper") -> Trim:
    """Steady towing at surge u_b (m/s over the ground), elevation alpha and azimuth varphi (rad) in
    calm water with the current (U_1, psi_1) of (16); raises ValueError if it cannot be found or
    violates (30) or (32)."""
    if not 0 < alpha < np.pi / 2:
        raise ValueError(f"alpha = {np.degrees(alpha):g} deg: steady towing needs 0 < alpha < 90 deg")
    if not all(np.isfinite([u_b, varphi, *current])):
        raise ValueError("trim: u_b, varphi and the current must be finite numbers")
    plant = Plant(params, env=Environment(U_1=current[0], psi_1=current[1]), system=system, coupling=coupling)
    f, _ = _functions(plant)
    x, u = _solve(plant, f, u_b, alpha, varphi)
    residual, T = _check(plant, x, u, f)
    names = list(plant.model.manifest["state_taut"])
    A, B = linearise(plant, x, u)
    water = np.asarray(plant.aux(plant.state(**dict(zip(names, x))), 0.0)["U_water"])
    psi_b = x[names.index("psi_b")]
    u_r = u_b - float(plant.model["yaw_frame"](psi_b, water)[0])                  # (3)
    return Trim(names, x, u, T, A, B, modes(A, names), zero_modes(A, names), u_b, alpha, varphi, float(u_r),
                tuple(current), coupling, system, residual, plant)
