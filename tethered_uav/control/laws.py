"""The DSVCS control laws of Section 3, as CasADi functions of the generated model terms.

Outer loop: the relative-position law (53) on X = [r, alpha, varphi] (reconstructed, see
MODEL.md) and the surge-velocity law (58) on X' = [u_b, alpha, varphi], blended by a weight w
(0: position, 1: velocity). Each is U = b^-1 (M nu - Phi T_hat - H) with the PID-like
nu = X_ref_dd - k_P e - k_I int(e) - k_D e_dot, M, Phi, H, b generated from the derivation ((51),
(56)); the u_r row of (58) takes the buoy's acceleration unfiltered, the other rows low-passed
(MODEL.md, "Buoy acceleration"). The spherical force U_S = [u_r, u_alpha, u_varphi] becomes thrust
and tilt through (60), (62) (derived) with psi_u,c = varphi_bar (47), bounded by
phi_m tanh(phi/phi_m) (Section 3.2.4); the attitude law (65) uses M_ur, H_ur, Phi_ur of (63).
Built from the model's serialized SX functions (``Model.casadi``) so that the laws can be
evaluated, differentiated or compiled with the rest of a closed loop.
"""
from __future__ import annotations

from dataclasses import dataclass
from functools import lru_cache

import casadi as ca
import numpy as np

from ..model.generated import Model
from .filters import wrap


@dataclass(frozen=True)
class Gains:
    """Section 4.1 (the k_D of u_b in (58) is zero: its equation is first order)."""
    kP: tuple = (45.0, 9.6, 9.6)
    kI: tuple = (9.0, 5.6, 5.6)
    kD: tuple = (19.5, 1.6, 1.6)
    kP_v: tuple = (25.0, 9.6, 9.6)
    kI_v: tuple = (12.0, 5.6, 5.6)
    kD_v: tuple = (0.0, 1.6, 1.6)
    kP_att: tuple = (10.0, 10.0, 30.0)
    kI_att: tuple = (0.2, 0.2, 0.6)
    kD_att: tuple = (5.0, 5.0, 15.0)
    phi_max: float = np.pi / 4
    theta_max: float = np.pi / 4
    u1_max: float = 108.0
    du_max: float = 3.0          # m/s^2, bound on the commanded surge acceleration (MODEL.md)


# Section 4.1's gains, except (MODEL.md, "Gains"): the derivative gain on alpha and varphi of both
# outer laws (1.6 -> 4.8: with 1.6 the loop oscillates and diverges within about 10 s of hovering), a
# faster, better damped roll/pitch loop (k_P 10 -> 20, k_D 5 -> 14: with the paper's, the tilt lags
# the outer loop at the 50 Hz control rate and a 0.8 Hz oscillation remains while towing), and the
# surge loop (k'_P of u_b 25 -> 20: with 25 the towing rings at about 1.1 Hz; k'_I 12 -> 5).
TUNED = Gains(kD=(19.5, 4.8, 4.8), kP_v=(20.0, 9.6, 9.6), kI_v=(5.0, 5.6, 5.6), kD_v=(0.0, 4.8, 4.8),
              kP_att=(20.0, 20.0, 30.0), kD_att=(14.0, 14.0, 15.0))
PAPER = Gains()       # Section 4.1 as printed
# the printed alpha/varphi k_I and k_D exchanged (generated/ERRATA.md, "Section 4.1 gains"):
# the authors' code and its 2-D predecessor
PAPER_CORRECTED = Gains(kI=(9.0, 1.6, 1.6), kD=(19.5, 5.6, 5.6), kI_v=(12.0, 1.6, 1.6), kD_v=(0.0, 5.6, 5.6))
# the authors' code (../shared/reference/authors-code.md): the corrected set with their roll/pitch loop 20/0.4/10
AUTHORS = Gains(kI=(9.0, 1.6, 1.6), kD=(19.5, 5.6, 5.6), kI_v=(12.0, 1.6, 1.6), kD_v=(0.0, 5.6, 5.6),
                kP_att=(20.0, 20.0, 30.0), kI_att=(0.4, 0.4, 0.6), kD_att=(10.0, 10.0, 15.0), du_max=np.inf)
CP_TERMS = ("derived", "authors", "authors_buoy")
GAINS = {"tuned": TUNED, "paper": PAPER, "paper_corrected": PAPER_CORRECTED, "authors": AUTHORS}


@dataclass(frozen=True)
class Clamps:
    """The bounds of the authors' outer law (authors-code.md, "clamps"); m_u g units where marked."""
    e: tuple = (2.0, np.radians(30.0), np.radians(10.0))        # e_r m, e_alpha, e_varphi rad
    e_dot: tuple = (100.0, 7.0, 7.0)                           # their rates, m/s and rad/s
    u_z_min: float = 0.5                                       # m_u g
    u_r_min: float = 5.0                                       # N, coupled
    u_r_min_dc: float = 0.35                                   # m_u g, decoupled
    u_alpha: tuple = (-2.0, 5.0)                               # m_u g
    u_varphi: float = 0.2                                      # m_u g


def _pid(e, e_i, e_d, ref_dd, kP, kI, kD):
    K = lambda k: ca.diag(k if isinstance(k, ca.SX) else ca.DM(k))           # noqa: E731
    return ref_dd - K(kP) @ e - K(kI) @ e_i - K(kD) @ e_d


def _bound(x, lo, hi):
    return ca.fmin(ca.fmax(x, lo), hi)


def _clamp_errors(e, e_d, clamps: Clamps | None):
    if clamps is None:
        return e, e_d
    return (ca.vertcat(*(_bound(e[i], -clamps.e[i], clamps.e[i]) for i in range(3))),
            ca.vertcat(*(_bound(e_d[i], -clamps.e_dot[i], clamps.e_dot[i]) for i in range(3))))


@lru_cache(maxsize=None)
def laws(model: Model, gains: Gains = Gains(), clamps: Clamps | None = None,
         cp_terms: str = "derived") -> dict[str, ca.Function]:
    """``outer`` and ``attitude`` as CasADi functions (named inputs and outputs) of the model's terms.
    ``clamps`` (the authors' code; None: none, as printed) bounds the outer law's errors and
    spherical force; the input ``k_v`` scales the u_b row's k'_P, k'_I (the authors' gain schedule; 1: none).
    ``cp_terms`` "authors": (56)'s M_cp with its off-diagonal entries times 0 and H_cp,1 times the input
    w_H (their code: their smoothed coupling flag); "authors_buoy": the same M_cp, and only the terms of
    H_cp,1 in the buoy's acceleration times w_H (the rest, gravity and the UAV's own, in full);
    "derived": as derived. While the input ``hold_r`` is 1, (53)'s radial PID output (-k_P e - k_I e_I - k_D
    e_dot of r, output ``pid_r``) is replaced by the input ``pid_r_held`` (the authors' pulling flag holds it);
    0: live."""
    if cp_terms not in CP_TERMS:
        raise ValueError(f"controller.cp_terms {cp_terms!r} is unknown (known: {', '.join(CP_TERMS)})")
    _vm = model.casadi
    p = ca.SX.sym("p", _vm("terms_dc").size_in(3))
    X1, X2 = ca.SX.sym("X1", 3), ca.SX.sym("X2", 3)           # [r, alpha, varphi] and rates
    u_b, psi_b, dv_b, a_b = ca.SX.sym("u_b"), ca.SX.sym("psi_b"), ca.SX.sym("dv_b"), ca.SX.sym("a_b", 3)
    a_b_raw = ca.SX.sym("a_b_raw", 3)   # the unfiltered estimate, for the radial row of (58)
    ref = ca.SX.sym("ref", 3, 3)        # rows r_bar, alpha_bar, varphi_bar; columns value, rate, accel
    ref_u = ca.SX.sym("ref_u", 2)       # u_b_bar and its rate
    I_dc, I_cp, T_hat, w = ca.SX.sym("I_dc", 3), ca.SX.sym("I_cp", 3), ca.SX.sym("T_hat"), ca.SX.sym("w")

    k_v = ca.SX.sym("k_v")              # gain schedule of the u_b row (authors' code), 1 without
    w_H = ca.SX.sym("w_H")              # H_cp,1's factor in the authors' (56): their smoothed taut flag
    hold_r, pid_r_held = ca.SX.sym("hold_r"), ca.SX.sym("pid_r_held")   # the authors' hold of the radial PID
    M, Phi, H, b = _vm("terms_dc")(X1, X2, a_b, p)                                # (51)
    e = X1 - ref[:, 0]
    e_c, e_d = _clamp_errors(e, X2 - ref[:, 1], clamps)
    nu = _pid(e_c, I_dc, e_d, ref[:, 2], gains.kP, gains.kI, gains.kD)
    pid_r = nu[0] - ref[0, 2]                       # (53)'s radial PID, its feedforward r_bar_dd apart
    nu[0] = ref[0, 2] + ca.if_else(hold_r > 0.5, pid_r_held, pid_r)               # held while pulling
    U_dc = ca.solve(b, M @ nu - Phi * T_hat - H)                                   # (53)
    M, Phi, H, b = _vm("terms_cp")(X1, X2, psi_b, dv_b, a_b, p)[:4]              # (56)
    radial = _vm("terms_cp")(X1, X2, psi_b, dv_b, a_b_raw, p)[:4]                # its u_r row, lag-free
    M[0, :], Phi[0], H[0], b[0, :] = radial[0][0, :], radial[1][0], radial[2][0], radial[3][0, :]
    if cp_terms == "authors":                                                      # (56) as the authors coded it
        M, H[0] = ca.diag(ca.diag(M)), w_H * H[0]
    elif cp_terms == "authors_buoy":       # the other reading: only H_cp,1's buoy-acceleration terms times w_H
        free = _vm("terms_cp")(X1, X2, psi_b, 0, ca.DM.zeros(3), p)[2][0]         # H_cp,1 of a buoy at rest
        M, H[0] = ca.diag(ca.diag(M)), free + w_H * (H[0] - free)
    e_v = ca.vertcat(u_b - ref_u[0], e_c[1:])
    scale = ca.vertcat(k_v, 1, 1)
    nu = _pid(e_v, I_cp, ca.vertcat(0, e_d[1:]), ca.vertcat(ref_u[1], ref[1:, 2]),
              scale * ca.DM(gains.kP_v), scale * ca.DM(gains.kI_v), gains.kD_v)
    if np.isfinite(gains.du_max):
        nu[0] = ca.fmin(ca.fmax(nu[0], -gains.du_max), gains.du_max)              # feasible surge accel.
    U_cp = ca.solve(b, M @ nu - Phi * T_hat - H)                                   # (58)
    U_S = (1 - w) * U_dc + w * U_cp
    params = model.manifest["params"]
    mg = p[params.index("m_u")] * p[params.index("g")]
    if clamps is not None:
        u_r_min = clamps.u_r_min * w + clamps.u_r_min_dc * mg * (1 - w)
        U_S = ca.vertcat(ca.fmax(U_S[0], u_r_min), _bound(U_S[1], clamps.u_alpha[0] * mg, clamps.u_alpha[1] * mg),
                         _bound(U_S[2], -clamps.u_varphi * mg, clamps.u_varphi * mg))
    U_C = _vm("spherical_frame")(X1) @ U_S                                         # (60)
    if clamps is not None:
        U_C[2] = ca.fmax(U_C[2], clamps.u_z_min * mg)
    psi_u = ca.SX.sym("psi_u")
    u1_phi_theta = _vm("thrust_inverse")(U_C, psi_u)                               # (62)
    u1 = ca.fmin(u1_phi_theta[0], gains.u1_max)
    phi_c = gains.phi_max * ca.tanh(u1_phi_theta[1] / gains.phi_max)
    theta_c = gains.theta_max * ca.tanh(u1_phi_theta[2] / gains.theta_max)
    outer = ca.Function(
        "outer", [X1, X2, u_b, psi_b, dv_b, a_b, a_b_raw, ref, ref_u, I_dc, I_cp, T_hat, w, psi_u, p, k_v, w_H,
                  hold_r, pid_r_held],
        [ca.vertcat(u1, phi_c, theta_c), e, e_v, U_S, pid_r],
        ["X1", "X2", "u_b", "psi_b", "dv_b", "a_b", "a_b_raw", "ref", "ref_u", "I_dc", "I_cp", "T_hat", "w", "psi_u", "p",
         "k_v", "w_H", "hold_r", "pid_r_held"],
        ["u1_phi_theta", "e_dc", "e_cp", "U_S", "pid_r"])

    Xi, Xi_d, Xi_ref, I_att = ca.SX.sym("Xi_u", 3), ca.SX.sym("Xi_u_d", 3), ca.SX.sym("Xi_ref", 3, 3), ca.SX.sym("I_att", 3)
    M_ur, H_ur, Phi_ur, _ = _vm("terms_ur")(Xi, Xi_d, X1, p)                       # (63)
    e_a = Xi - Xi_ref[:, 0]
    e_a[2] = wrap(e_a[2])                                                          # yaw error wrapped
    nu = _pid(e_a, I_att, Xi_d - Xi_ref[:, 1], Xi_ref[:, 2], gains.kP_att, gains.kI_att, gains.kD_att)
    torques = M_ur @ nu - Phi_ur * T_hat - H_ur                                    # (65)
    attitude = ca.Function("attitude", [Xi, Xi_d, Xi_ref, I_att, X1, T_hat, p], [torques, e_a],
                           ["Xi_u", "Xi_u_d", "Xi_ref", "I_att", "X1", "T_hat", "p"], ["torques", "e_att"])
    return {"outer": outer, "attitude": attitude}
