"""The lumped-mass tether's convergence in the segment count N (issue 26): ``python -m benchmarks.tether_convergence``.

Statics: each line type hung in air between (0, 0, 10) and (5, 0, 13) m, 7 m long, relaxed to rest, against
the elastic catenary (``tests/formulas.py``): the largest node distance and the end forces' error.
Dynamics: the power tether in air, end b moved by 0.3 m in 4 s (x, y, z), 5 s, against N = 40: the end
tension's RMS difference and the midpoint's largest distance. Cost: the RK4 step the stiffest mode allows
and the steps per 2 ms plant step.
"""
from __future__ import annotations

import time

import casadi as ca
import numpy as np

from tests.formulas import elastic_catenary
from tethered_uav.model.generated import load
from tethered_uav.model.tether_lumped import LINE_TYPES, Line
from tethered_uav.sim import tether_lumped as TL

A, B = np.array([0.0, 0.0, 10.0]), np.array([5.0, 0.0, 13.0])


def statics(kind: str, n: int, p, env, P) -> tuple[float, float]:
    line = Line(kind, 7.0, n)
    w = (line.type.w - P["rho_a"] * np.pi * line.type.d ** 2 / 4) * P["g"]
    H, Va, shape = elastic_catenary((B[0] - A[0], B[2] - A[2]), 7.0, w, line.type.EA)
    s = np.arange(1, n) * line.segment_length
    x, z, _ = shape(s)
    k = (B - A) / np.linalg.norm(B - A)
    K = np.array([[0, -k[2], k[1]], [k[2], 0, -k[0]], [-k[1], k[0], 0]])
    start = A[:, None] + (np.eye(3) + np.sin(0.5) * K + (1 - np.cos(0.5)) * K @ K) @ np.vstack([x, 0 * s, z])
    h = TL.STEP_FRACTION * line.rk4_step_limit
    y = TL.rollout(line, TL.line_state(start), h, int(np.ceil(8.0 / h)), p, env, TL.held(A, B), relax=4.0)[:, -1]
    X, V = TL.split_state(y, n)
    F_a = np.asarray(line.rhs(X, V, A, 0 * A, B, 0 * B, line.vector, p, 0.0, env)[1]).ravel()
    pos = float(np.linalg.norm(X - A[:, None] - np.vstack([x, 0 * s, z]), axis=0).max())
    return pos, float(np.linalg.norm(F_a - [H, 0, Va]) / shape(0.0)[2])


def dynamics(n: int, p, env, T: float = 5.0, dt: float = 0.002) -> tuple[np.ndarray, np.ndarray]:
    """End b's tension and the midpoint every dt."""
    line = Line("power_tether", 7.0, n)
    t = ca.MX.sym("t")
    w = 2 * np.pi / 4.0
    c, s = ca.cos(w * t), ca.sin(w * t)
    ends = ca.Function("drive", [t], [ca.DM(A), ca.DM.zeros(3), ca.DM(B) + 0.3 * ca.vertcat(1 - c, s * s, 1 - c),
                                      0.3 * w * ca.vertcat(s, 2 * s * c, s)])
    sub = int(np.ceil(dt / (TL.STEP_FRACTION * line.rk4_step_limit)))
    steps = int(round(T / dt))
    y0 = TL.line_state(statics_shape(line, p, env))
    ys = TL.rollout(line, y0, dt / sub, steps * sub, p, env, ends)[:, sub - 1::sub]
    tension, mid = [], []
    for k in range(steps):
        X, V = TL.split_state(ys[:, k], n)
        e = [np.asarray(v).ravel() for v in ends((k + 1) * dt)]
        tension.append(float(np.asarray(line.rhs(X, V, *e, line.vector, p, (k + 1) * dt, env)[3]).ravel()[-1]))
        mid.append(X[:, n // 2 - 1])
    return np.array(tension), np.array(mid)


def statics_shape(line: Line, p, env) -> np.ndarray:
    """The line at rest between A and B (relaxed from the chord's sag-free start)."""
    h = TL.STEP_FRACTION * line.rk4_step_limit
    s = np.arange(1, line.n) / line.n
    start = line.straight(A, B) - np.vstack([0 * s, 0 * s, 0.9 * np.sin(np.pi * s)])
    y = TL.rollout(line, TL.line_state(start), h, int(np.ceil(8.0 / h)), p, env, TL.held(A, B), relax=4.0)[:, -1]
    return TL.split_state(y, line.n)[0]


def main() -> None:
    m = load()
    p, env = m.param_vector(), m.env_vector()
    P = dict(zip(m.manifest["params"], p))
    print("| line | N | statics: node error (mm) | end force error (%) | RK4 step limit (ms) | steps per 2 ms |")
    print("|---|---|---|---|---|---|")
    for kind in LINE_TYPES:
        for n in (5, 10, 20, 40):
            pos, force = statics(kind, n, p, env, P)
            line = Line(kind, 7.0, n)
            print(f"| {kind} | {n} | {1e3 * pos:.1f} | {100 * force:.3f} | {1e3 * line.rk4_step_limit:.3f} | "
                  f"{TL.substeps(line, 0.002)} |")
    t0 = time.time()
    ref_T, ref_mid = dynamics(40, p, env)
    print(f"\npower tether, end b driven 5 s, against N = 40 (mean end tension {ref_T.mean():.3f} N; {time.time() - t0:.0f} s):")
    print("| N | end tension RMS difference (% of mean) | midpoint's largest distance (mm) |")
    print("|---|---|---|")
    for n in (10, 20):                                      # even N: a node at the midpoint
        T, mid = dynamics(n, p, env)
        rms = np.sqrt(np.mean((T - ref_T) ** 2)) / ref_T.mean()
        print(f"| {n} | {100 * rms:.2f} | {1e3 * np.linalg.norm(mid - ref_mid, axis=1).max():.1f} |")


if __name__ == "__main__":
    main()
