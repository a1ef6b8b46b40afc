"""Assumption 2 / (67): the buoy's body z-axis lies on the surface normal (issue 16).

Both the SymPy ``water.tangent_angles`` and the generated plant's ``tilt_b`` output of
``generated/aux.casadi`` are checked: R_1(phi_b, theta_b, psi_b) e_z of (1) must equal
the unit upward normal of z = zeta(x, y, t) of (11) to 1e-12, for slopes up to 1 in any
direction and any buoy yaw. The normal comes from the gradient of zeta (SymPy
``surface_normal`` resp. the CasADi gradient of ``generated/sea_surface.casadi``), not
from ``tangent_angles``.
"""
from __future__ import annotations

from pathlib import Path

import casadi as ca
import numpy as np
import pytest
import sympy as sp

from derivation import symbols as S
from derivation import water
from derivation.paper import xw, yw
from derivation.terms import RED
from tethered_uav.model.parameters import TABLE1

ROOT = Path(__file__).resolve().parents[1]
SLOPES = (0.0, 0.06, 0.17, 0.4, 0.7, 1.0)
TOL = 1e-12


def R1(phi, theta, psi):
    """(1): R_z(psi) R_x(phi) R_y(theta), numpy."""
    cf, sf, ct, st, cp, sp_ = np.cos(phi), np.sin(phi), np.cos(theta), np.sin(theta), np.cos(psi), np.sin(psi)
    Rz = np.array([[cp, -sp_, 0], [sp_, cp, 0], [0, 0, 1]])
    Rx = np.array([[1, 0, 0], [0, cf, -sf], [0, sf, cf]])
    Ry = np.array([[ct, 0, st], [0, 1, 0], [-st, 0, ct]])
    return Rz @ Rx @ Ry


def _sea_states(rng, n_each=6):
    """(env, x, y, t, psi, slope): random multi-component seas scaled so |grad zeta| = slope."""
    X, Y = sp.symbols("X Y", real=True)
    grad = sp.lambdify([X, Y, S.t, S.P["g"], *S.ENV], [water.zeta(X, Y).diff(X), water.zeta(X, Y).diff(Y)])
    g = TABLE1["g"]
    for slope in SLOPES:
        for _ in range(n_each):
            while True:
                A = rng.uniform(0.1, 1.0, S.N_WAVES)
                om = rng.uniform(0.5, 2.0, S.N_WAVES)
                psw = rng.uniform(-np.pi, np.pi, S.N_WAVES)
                sig = rng.uniform(-np.pi, np.pi, S.N_WAVES)
                x, y, t = rng.uniform(-30, 30), rng.uniform(-30, 30), rng.uniform(0, 50)
                env = np.concatenate([A, om, psw, sig, [0.0, 0.0, 0.0, 0.0]])
                gx, gy = grad(x, y, t, g, *env)
                s = np.hypot(gx, gy)
                if s > 1e-3 or slope == 0.0:
                    break
            env[:S.N_WAVES] *= (slope / s) if s > 0 else 0.0    # zeta is linear in the amplitudes
            yield env, x, y, t, rng.uniform(-np.pi, np.pi), slope


def _unit_normal(gx, gy):
    n = np.array([-gx, -gy, 1.0])
    return n / np.linalg.norm(n)


def test_sympy_tangent_angles_put_the_z_axis_on_the_normal():
    X, Y, psi = sp.symbols("X Y psi", real=True)
    args = [X, Y, psi, S.t, S.P["g"], *S.ENV]
    angles = sp.lambdify(args, list(water.tangent_angles(X, Y, psi)))
    normal = sp.lambdify(args, list(water.surface_normal(X, Y)[:2]))
    g = TABLE1["g"]
    rng = np.random.default_rng(16)
    worst = {}
    for env, x, y, t, ps, slope in _sea_states(rng):
        phi, theta = angles(x, y, ps, t, g, *env)
        nx, ny = normal(x, y, ps, t, g, *env)
        n_hat = _unit_normal(-nx, -ny)
        assert np.hypot(nx, ny) == pytest.approx(slope, rel=1e-9, abs=1e-12)
        err = np.linalg.norm(R1(phi, theta, ps)[:, 2] - n_hat)
        worst[slope] = max(worst.get(slope, 0.0), err)
    assert max(worst.values()) < TOL, worst


def test_generated_tilt_b_puts_the_z_axis_on_the_normal():
    aux = ca.Function.load(str(ROOT / "generated" / "aux.casadi"))
    sea = ca.Function.load(str(ROOT / "generated" / "sea_surface.casadi"))
    xyz = ca.MX.sym("xyz", 3)
    tt, pp, ee = ca.MX.sym("t"), ca.MX.sym("p", len(S.p)), ca.MX.sym("env", len(S.ENV))
    slope_fn = ca.Function("grad", [xyz, tt, pp, ee], [ca.jacobian(sea(xyz, tt, pp, ee), xyz)])
    p = np.array([TABLE1[n] for n in S.PARAM_NAMES])
    n_red = len(RED)
    ix, iy, ipsi = RED.index("x_b"), RED.index("y_b"), RED.index("psi_b")
    rng = np.random.default_rng(61)
    worst = 0.0
    for env, x, y, t, ps, slope in _sea_states(rng, n_each=4):
        state = np.zeros(2 * (n_red + 1))
        state[ix], state[iy], state[ipsi], state[n_red] = x, y, ps, TABLE1["l"]
        out = aux(x=state, p=p, t=t, env=env)
        phi, theta = np.array(out["tilt_b"]).ravel()
        gx, gy, _ = np.array(slope_fn(np.array([x, y, 0.0]), t, p, env)).ravel()
        assert np.hypot(gx, gy) == pytest.approx(slope, rel=1e-9, abs=1e-12)
        worst = max(worst, np.linalg.norm(R1(phi, theta, ps)[:, 2] - _unit_normal(gx, gy)))
    assert worst < TOL, worst


def test_printed_13_roll_is_the_exact_tangent_roll_at_zero_yaw():
    """(13) at psi = 0: phi_w = atan(dzeta/dy) is exact; only theta_w is off (sign, c_phi)."""
    phi, theta = water.tangent_angles(xw, yw, 0, 1)
    zt = water.zeta(xw, yw, 1)
    assert sp.simplify(sp.tan(phi) - zt.diff(yw)) == 0
    assert sp.simplify(sp.tan(theta) + sp.cos(phi) * zt.diff(xw)) == 0
