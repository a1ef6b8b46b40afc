"""World-frame paths for the buoy and a line-of-sight guidance law (beyond the paper).

A ``Path`` is a polyline in the horizontal plane of W (waypoints, a lawn-mower survey, a circle),
each segment flagged as a survey leg or not. ``Guidance`` turns the buoy's position into the
DSVCS's references: the surge u_b_bar (the path's speed) and the azimuth varphi_bar, the course
of an integral line-of-sight law (MODEL.md, "Paths"):

    chi_d = chi_p - atan((e + k_i z) / Delta),   z_dot = Delta e / (Delta^2 + (e + k_i z)^2),

chi_p the path's direction at the buoy's projection, e its signed cross-track error (left of
the path positive), Delta the look-ahead distance; the integral z takes out what is left of the
drift. The pull's direction is chi_d less the crab angle asin(v_c / u_b_bar) that cancels the
known current's component v_c across chi_d (the buoy moves along its heading through the water).
The NMPC takes the same course as its azimuth reference, and the path's points and directions
ahead (``Guidance.ahead``) for its cross-track and along-path cost.
"""
from __future__ import annotations

from dataclasses import dataclass, field
from functools import cached_property

import numpy as np


@dataclass(frozen=True)
class Path:
    """A polyline (n, 2) in W with a flag per segment: part of the survey (a leg) or not."""
    points: np.ndarray
    legs: np.ndarray

    @classmethod
    def waypoints(cls, points) -> "Path":
        p = np.asarray(points, float)
        if p.ndim != 2 or p.shape[1] != 2 or len(p) < 2:
            raise ValueError(f"path.waypoints: expected at least two [x, y] points, got {points!r}")
        return cls(p, np.ones(len(p) - 1, bool))

    @classmethod
    def lawnmower(cls, legs: int, length: float, spacing: float, lead_in: float = 0.0,
                  start=(0.0, 0.0), arc_points: int = 24) -> "Path":
        """``legs`` parallel legs of ``length`` along +x, ``spacing`` apart towards +y, joined by
        half circles of radius spacing / 2, after a straight ``lead_in`` along +x from ``start``."""
        if legs < 1 or length <= 0 or spacing <= 0 or lead_in < 0:
            raise ValueError("path.lawnmower: legs >= 1, length > 0, spacing > 0 and lead_in >= 0 are needed")
        x0, y0 = start
        pts, flags = [np.array([x0, y0])], []
        if lead_in > 0:
            pts.append(np.array([x0 + lead_in, y0]))
            flags.append(False)
        for i in range(legs):
            y = y0 + i * spacing
            a, b = (x0 + lead_in, x0 + lead_in + length) if i % 2 == 0 else (x0 + lead_in + length, x0 + lead_in)
            if i > 0:
                pts.append(np.array([a, y]))
                flags.append(False)
            pts.append(np.array([b, y]))
            flags.append(True)
            if i < legs - 1:                           # the turn: a half circle to the next leg
                c = np.array([b, y + spacing / 2])
                side = 1.0 if i % 2 == 0 else -1.0
                for th in np.linspace(-np.pi / 2, np.pi / 2, arc_points)[1:-1]:
                    pts.append(c + spacing / 2 * np.array([side * np.cos(th), np.sin(th)]))
                    flags.append(False)
        return cls(np.array(pts), np.array(flags, bool))

    @classmethod
    def circle(cls, center, radius: float, turns: float = 1.0, n: int = 120) -> "Path":
        """A counter-clockwise circle from its point south of the centre."""
        if radius <= 0 or turns <= 0:
            raise ValueError("path.circle: radius > 0 and turns > 0 are needed")
        th = -np.pi / 2 + np.linspace(0, 2 * np.pi * turns, int(n * turns) + 1)
        p = np.asarray(center, float) + radius * np.column_stack([np.cos(th), np.sin(th)])
        return cls(p, np.ones(len(p) - 1, bool))

    @cached_property
    def s(self) -> np.ndarray:
        """Arc length at each point (computed once: the guidance reads it several times a period)."""
        return np.concatenate([[0.0], np.cumsum(np.linalg.norm(np.diff(self.points, axis=0), axis=1))])

    def project(self, p, i0: int = 0, window: float = 30.0) -> tuple[int, float, float, float]:
        """(segment, arc length, signed cross-track error e, direction chi_p) of the point of the path
        nearest to p among the segments from i0 that start within ``window`` m of segment i0's end
        (progress only forward, never across to a neighbouring leg)."""
        a, b = self.points[:-1], self.points[1:]
        hi = max(i0 + 1, int(np.searchsorted(self.s, self.s[i0 + 1] + window, side="right")))
        hi = min(hi, len(a))
        d = b[i0:hi] - a[i0:hi]
        L2 = np.einsum("ij,ij->i", d, d)
        lam = np.clip(np.einsum("ij,ij->i", np.asarray(p) - a[i0:hi], d) / L2, 0.0, 1.0)
        near = a[i0:hi] + lam[:, None] * d
        j = int(np.argmin(np.linalg.norm(near - p, axis=1)))
        i = i0 + j
        chi = float(np.arctan2(d[j, 1], d[j, 0]))
        r = np.asarray(p) - near[j]
        e = float(-np.sin(chi) * r[0] + np.cos(chi) * r[1])
        return i, float(self.s[i] + lam[j] * np.sqrt(L2[j])), e, chi

    def at(self, s) -> tuple[np.ndarray, np.ndarray]:
        """(points (2, len(s)), directions) at arc lengths s (held at the end)."""
        s = np.clip(np.atleast_1d(np.asarray(s, float)), 0.0, self.s[-1])
        i = np.clip(np.searchsorted(self.s, s, side="right") - 1, 0, len(self.points) - 2)
        d = self.points[i + 1] - self.points[i]
        lam = (s - self.s[i]) / np.maximum(np.linalg.norm(d, axis=1), 1e-12)
        return (self.points[i] + lam[:, None] * d).T, np.arctan2(d[:, 1], d[:, 0])


@dataclass
class Guidance:
    """The integral line-of-sight law on a ``Path`` at ``speed``, stepped once per control period."""
    path: Path
    speed: float                 # m/s, u_b_bar
    lookahead: float = 10.0      # m, Delta
    k_i: float = 0.2             # integral gain of the cross-track error
    dt: float = 0.02
    current: tuple = (0.0, 0.0)  # (U_1, psi_1) of (16), for the crab angle
    segment: int = 0
    z: float = 0.0
    chi_d: float | None = None
    log: dict = field(default_factory=lambda: {"t": [], "s": [], "e": [], "chi_d": [], "leg": []})

    def step(self, t: float, p) -> float:
        """chi_d (continuous, unwrapped against the previous one) for the buoy at p = (x_b, y_b)."""
        self.segment, s, e, chi = self.path.project(p, self.segment)
        D, ez = self.lookahead, e + self.k_i * self.z
        chi_d = chi - np.arctan(ez / D)
        self.z += self.dt * D * e / (D * D + ez * ez)
        v_c = self.current[0] * np.sin(self.current[1] - chi_d)          # the current across chi_d
        chi_d -= np.arcsin(np.clip(v_c / self.speed, -0.9, 0.9))
        if self.chi_d is not None:
            chi_d = self.chi_d + (chi_d - self.chi_d + np.pi) % (2 * np.pi) - np.pi
        self.chi_d = float(chi_d)
        on_leg = bool(self.path.legs[self.segment]) and s < self.path.s[-1] - 1e-6     # not past the end
        for k, v in (("t", t), ("s", s), ("e", e), ("chi_d", chi_d), ("leg", on_leg)):
            self.log[k].append(v)
        return self.chi_d

    def ahead(self, t: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """The path's points the buoy should reach at times t from now, at ``speed`` from its last
        projection (rows x, y), and the path's directions there (the NMPC's path references)."""
        s0 = self.log["s"][-1] if self.log["s"] else 0.0
        return self.path.at(s0 + self.speed * (np.asarray(t) - t[0]))


class Guided:
    """A DSVCS steered along a path: from ``t_start`` on, each period's azimuth reference (and its
    rates) is the guidance's chi_d through a critically damped second-order filter (``filter_omega``),
    written into the DSVCS's references before its step. Everything else is the DSVCS's."""

    def __init__(self, dsvcs, guidance: Guidance, t_start: float, filter_omega: float = 1.0):
        from .references import LowPass
        self.dsvcs, self.guidance, self.t_start = dsvcs, guidance, t_start
        self._filter = LowPass(2, filter_omega, dt=dsvcs.dt)
        self._names = list(dsvcs.plant.names)

    def __getattr__(self, name):
        return getattr(self.dsvcs, name)

    def __call__(self, t: float, x: np.ndarray, taut: bool) -> np.ndarray:
        d, k = self.dsvcs, self.dsvcs.k
        if t >= self.t_start - 1e-9 and k < len(d.refs["varphi_ref"]):
            p = (x[self._names.index("x_b")], x[self._names.index("y_b")])
            if not self.guidance.log["t"]:
                self._filter.reset(float(d.refs["varphi_ref"][k]))
            y, y_d, y_dd = self._filter.step(self.guidance.step(t, p))
            for key, v in (("varphi_ref", y), ("varphi_dot", y_d), ("varphi_ddot", y_dd)):
                d.refs[key] = np.asarray(d.refs[key], float)
                d.refs[key][k] = v
        return d(t, x, taut)

    def report(self, n: int) -> dict[str, np.ndarray]:
        return self.dsvcs.report(n)


def from_table(table: dict, dt: float, current: tuple = (0.0, 0.0)) -> Guidance:
    """A Guidance from a scenario's [path] table (config.SCHEMA["path"]) in the current (U_1, psi_1)."""
    kind = table.get("kind", "waypoints")
    if kind == "lawnmower":
        path = Path.lawnmower(table.get("legs", 4), table.get("length", 100.0), table.get("spacing", 20.0),
                              table.get("lead_in", 0.0), tuple(table.get("start", (0.0, 0.0))))
    elif kind == "circle":
        path = Path.circle(table.get("center", (0.0, 0.0)), table.get("radius", 30.0), table.get("turns", 1.0))
    elif kind == "waypoints":
        path = Path.waypoints(table.get("points", []))
    else:
        raise ValueError(f"path.kind {kind!r} is unknown (known: waypoints, lawnmower, circle)")
    for key, default in (("speed", 2.0), ("lookahead", 10.0)):
        if table.get(key, default) <= 0:
            raise ValueError(f"path.{key} must be positive, got {table[key]!r}")
    if table.get("k_i", 0.2) < 0:
        raise ValueError(f"path.k_i must be >= 0, got {table['k_i']!r}")
    return Guidance(path, table.get("speed", 2.0), table.get("lookahead", 10.0), table.get("k_i", 0.2), dt,
                    tuple(current))
