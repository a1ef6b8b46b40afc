"""The buoy physics of the authors' Simulink model (../shared/reference/authors-code.md, "Read from the
Simulink file itself") as plant switches: each generated term against an independent numpy transcription of
the formula given there, at random states of a random two-component sea, and each switch's off value against
the model's own physics (MODEL.md, "The authors' plant variant")."""
from __future__ import annotations

import numpy as np
import pytest

from tethered_uav.model.environment import Waves
from tethered_uav.model.generated import load
from tethered_uav.model.parameters import TABLE1

N_STATES = 20
G = TABLE1["g"]


@pytest.fixture(scope="module")
def m():
    return load()


def _rot(phi: float, theta: float, psi: float) -> np.ndarray:
    """(1), Z-X-Y: R_z(psi) R_x(phi) R_y(theta), body to W (their ZXY body-to-earth block)."""
    c, s = np.cos, np.sin
    Rz = np.array([[c(psi), -s(psi), 0], [s(psi), c(psi), 0], [0, 0, 1]])
    Rx = np.array([[1, 0, 0], [0, c(phi), -s(phi)], [0, s(phi), c(phi)]])
    Ry = np.array([[c(theta), 0, s(theta)], [0, 1, 0], [-s(theta), 0, c(theta)]])
    return Rz @ Rx @ Ry


def _sea(rng):
    A = tuple(rng.uniform(0.1, 0.9, 2))
    T = tuple(rng.uniform(3.0, 8.0, 2))
    return Waves(A=A, T=T, psi_w=tuple(rng.uniform(-np.pi, np.pi, 2)), sigma=tuple(rng.uniform(0, 2 * np.pi, 2)))


def _phases(w: Waves, x: float, y: float, t: float):
    """Phase f of (11) of each component, and its k and omega (deep water, k = omega^2 / g)."""
    om = 2 * np.pi / np.asarray(w.T)
    k = om ** 2 / G
    f = -k * (x * np.cos(w.psi_w) + y * np.sin(w.psi_w)) + om * t + np.asarray(w.sigma)
    return f, k, om


def _states(m, seed: int):
    """Random slack states near the surface, a random sea, current and wind, time."""
    rng = np.random.default_rng(seed)
    names = m.manifest["state_slack"]
    for _ in range(N_STATES):
        x = rng.normal(0, 1.0, len(names))
        x[names.index("x_b")], x[names.index("y_b")] = rng.normal(0, 20, 2)
        x[names.index("r")], x[names.index("alpha")] = 6.0, 0.8
        waves = _sea(rng)
        t = rng.uniform(0, 100)
        f, _, _ = _phases(waves, x[names.index("x_b")], x[names.index("y_b")], t)
        zeta = float(np.sum(np.asarray(waves.A) * np.sin(f)))
        x[names.index("z_b")] = zeta + rng.uniform(-0.2, 0.2)      # from fully immersed to clear
        for v in ("x_b_d", "y_b_d", "z_b_d"):
            x[names.index(v)] = rng.normal(0, 3.0)
        env = m.env_vector(waves, rng.uniform(0, 1.5), rng.uniform(-np.pi, np.pi), tuple(rng.normal(0, 3, 2)))
        yield x, waves, t, env, rng


def _aux(m, x, p, t, env) -> dict:
    f = m.casadi("aux")
    return {k: np.asarray(v).ravel() for k, v in zip(f.name_out(), f(x, p, t, env))}


def _ittc(Re):
    return 0.075 / (np.log10(Re) - 2) ** 2


def _authors_angles(waves: Waves, x: float, y: float, t: float) -> tuple[float, float]:
    """authors-code.md: phi_b = atan(sum -A k sin(psi_w) cos f), theta_b = atan(sum -A k cos(psi_w) cos f),
    each saturated to +-0.15 rad, world-frame slopes not rotated to the heading."""
    f, k, _ = _phases(waves, x, y, t)
    A, psi = np.asarray(waves.A), np.asarray(waves.psi_w)
    phi = np.arctan(np.sum(-A * k * np.sin(psi) * np.cos(f)))
    theta = np.arctan(np.sum(-A * k * np.cos(psi) * np.cos(f)))
    return float(np.clip(phi, -0.15, 0.15)), float(np.clip(theta, -0.15, 0.15))


# 1 ------------------------------------------------------------------------------------------
@pytest.mark.parametrize("attitude", [0.0, 1.0])
def test_world_frame_reynolds_skin_friction_is_the_authors_formula(m, attitude):
    """skin_friction_world_re: eta = r_b_dot - U_water in W; Re_i = max(l_b |eta_i| / nu_w, Re_min) per world
    axis; C_S,i = 0.075 / (log10 Re_i - 2)^2; nu = R_b^T eta; D'_ii = |nu_i| C_S,i A_w rho_w / 2 + b_ii with
    A_w = 2 l_b sat(zeta - z_b + h_b/2, 0, h_b) + l_b h_b (their area: wetted_end_faces = 0, the hull wet);
    force -R_b diag(D') R_b^T eta. R_b from the model's own tilt, or the authors' (attitude_authors)."""
    P = {**TABLE1, "skin_friction_world_re": 1.0, "skin_friction_per_axis": 1.0, "skin_friction_rotational": 0.0,
         "wetted_end_faces": 0.0, "Re_min": 0.5e5, "b11": 0.3, "b22": 0.7, "b33": 25.5, "attitude_authors": attitude}
    p = m.param_vector(P)
    names = m.manifest["state_slack"]
    n_clear = 0
    for x, waves, t, env, _ in _states(m, 11 + int(attitude)):
        a = _aux(m, x, p, t, env)
        xb, yb, zb, psi = (x[names.index(k)] for k in ("x_b", "y_b", "z_b", "psi_b"))
        phi, theta = _authors_angles(waves, xb, yb, t) if attitude else a["tilt_b"]
        R = _rot(phi, theta, psi)
        eta = np.array([x[names.index(k)] for k in ("x_b_d", "y_b_d", "z_b_d")]) - a["U_water"]
        Re = np.maximum(P["l_b"] * np.abs(eta) / P["nu_w"], P["Re_min"])
        f, _, _ = _phases(waves, xb, yb, t)
        zeta = float(np.sum(np.asarray(waves.A) * np.sin(f)))
        h_im = np.clip(zeta - zb + P["h_b"] / 2, 0, P["h_b"])
        n_clear += h_im == 0
        A_w = 2 * P["l_b"] * h_im + P["l_b"] * P["h_b"]
        nu = R.T @ eta
        D = np.abs(nu) * _ittc(Re) * A_w * P["rho_w"] / 2 + np.array([P["b11"], P["b22"], P["b33"]])
        F = -R @ np.diag(D) @ R.T @ eta
        assert np.allclose(a["F_hydro"], F, rtol=1e-9, atol=1e-12 * np.max(np.abs(F))), (a["F_hydro"], F)
    assert n_clear > 0          # some states have the hull out of the water: the drag stays on (A_w = l_b h_b)


def test_with_the_switch_off_the_skin_friction_takes_body_axis_reynolds_numbers(m):
    """skin_friction_world_re = 0 keeps skin_friction_per_axis's physics: C_S,i from the body axis's own Re."""
    P = {**TABLE1, "skin_friction_per_axis": 1.0, "skin_friction_rotational": 0.0, "wetted_end_faces": 0.0,
         "Re_min": 0.5e5}
    p = m.param_vector(P)
    names = m.manifest["state_slack"]
    for x, _, t, env, _ in _states(m, 5):
        a = _aux(m, x, p, t, env)
        R = _rot(*a["tilt_b"], x[names.index("psi_b")])
        eta = np.array([x[names.index(k)] for k in ("x_b_d", "y_b_d", "z_b_d")]) - a["U_water"]
        nu = R.T @ eta
        h_im = np.clip(a["zeta_b"][0] - x[names.index("z_b")] + P["h_b"] / 2, 0, P["h_b"])
        A_w = 2 * P["l_b"] * h_im + P["l_b"] * P["h_b"]
        Re = np.maximum(P["l_b"] * np.abs(nu) / P["nu_w"], P["Re_min"])
        D = np.abs(nu) * _ittc(Re) * A_w * P["rho_w"] / 2 + np.array([P["b11"], P["b22"], P["b33"]])
        assert np.allclose(a["F_hydro"], -R @ (D * nu), rtol=1e-9, atol=1e-9)


# 2 ------------------------------------------------------------------------------------------
def test_authors_attitude_is_the_saturated_world_frame_slope(m):
    """attitude_authors: the generated roll and pitch (aux tilt_b, the angles the plant's rows use) are the
    world-frame slopes of authors-code.md, saturated to +-0.15 rad, whatever the buoy's heading."""
    p = m.param_vector({"attitude_authors": 1.0})
    names = m.manifest["state_slack"]
    saturated = 0
    for x, waves, t, env, _ in _states(m, 21):
        got = _aux(m, x, p, t, env)["tilt_b"]
        want = _authors_angles(waves, x[names.index("x_b")], x[names.index("y_b")], t)
        saturated += int(np.any(np.abs(want) == 0.15))
        assert np.allclose(got, want, rtol=1e-12, atol=1e-14)
        x2 = x.copy()
        x2[names.index("psi_b")] += 1.0                      # not rotated to the heading
        assert np.array_equal(_aux(m, x2, p, t, env)["tilt_b"], got)
    assert 0 < saturated < N_STATES


def test_authors_attitude_leans_against_the_normal_in_x_and_changes_nothing_in_still_water(m):
    """One wave along x: theta_b has the sign of dzeta/dx, so the body z-axis (R_1's third column) leans
    opposite to the surface normal (-dzeta/dx, 0, 1) (authors-code.md); in still water both attitudes are 0."""
    env = m.env_vector(Waves(A=(0.6,), T=(5.0,), psi_w=(0.0,), sigma=(0.0,)))
    names = m.manifest["state_slack"]
    x = np.zeros(len(names))
    x[names.index("r")], x[names.index("alpha")], x[names.index("x_b")] = 6.0, 0.8, 1.3
    tilt = _aux(m, x, m.param_vector({"attitude_authors": 1.0}), 0.4, env)["tilt_b"]
    normal = _aux(m, x, m.param_vector(), 0.4, env)["tilt_b"]
    f, k, _ = _phases(Waves(A=(0.6,), T=(5.0,), psi_w=(0.0,), sigma=(0.0,)), 1.3, 0.0, 0.4)
    slope_x = float(-0.6 * k[0] * np.cos(f[0]))
    assert abs(slope_x) > 0.02
    assert _rot(*tilt, 0.0)[0, 2] * slope_x > 0 and _rot(*normal, 0.0)[0, 2] * slope_x < 0
    for on in (0.0, 1.0):
        assert np.array_equal(_aux(m, x, m.param_vector({"attitude_authors": on}), 0.4, m.env_vector())["tilt_b"],
                              [0.0, 0.0])


# 5 ------------------------------------------------------------------------------------------
@pytest.mark.parametrize("on", [0.0, 1.0])
def test_water_velocity_with_the_authors_stokes_drift(m, on):
    """stokes_drift_authors: U_water = orbital velocity (12) + U_1 (cos psi_1, sin psi_1) + sum A^2 omega k
    e^(-0.1 k) (cos psi_w, sin psi_w) (authors-code.md); off, the drift of (15) at the buoy's depth,
    A^2 omega k e^(2 k z_b)."""
    p = m.param_vector({"stokes_drift_authors": on})
    names = m.manifest["state_slack"]
    for x, waves, t, env, _ in _states(m, 31):
        xb, yb, zb = (x[names.index(k)] for k in ("x_b", "y_b", "z_b"))
        f, k, om = _phases(waves, xb, yb, t)
        A, psi = np.asarray(waves.A), np.asarray(waves.psi_w)
        orb = np.array([np.sum(A * om * np.exp(k * zb) * np.sin(f) * np.cos(psi)),
                        np.sum(A * om * np.exp(k * zb) * np.sin(f) * np.sin(psi)),
                        np.sum(A * om * np.exp(k * zb) * np.cos(f))])
        U1, psi1 = env[list(m.manifest["env"]).index("U_1")], env[list(m.manifest["env"]).index("psi_1")]
        U_s = A ** 2 * om * k * (np.exp(-0.1 * k) if on else np.exp(2 * k * zb))
        want = orb + np.array([U1 * np.cos(psi1) + np.sum(U_s * np.cos(psi)), U1 * np.sin(psi1) + np.sum(U_s * np.sin(psi)), 0])
        assert np.allclose(_aux(m, x, p, t, env)["U_water"], want, rtol=1e-9, atol=1e-12)
        wv = np.asarray(m.casadi("water_velocity")([xb, yb, zb], t, p, env)).ravel()
        assert np.allclose(wv, want, rtol=1e-9, atol=1e-12)


# 3 ------------------------------------------------------------------------------------------
def _psi_dd(m, x, p, t, env, u):
    names = m.manifest["state_slack"]
    keep = [i for i, k in enumerate(names) if k not in ("r", "r_d")]
    xd, T = m.casadi("f_taut_paper")(x[keep], u, p, t, env)
    taut = [k for k in names if k not in ("r", "r_d")]
    return float(np.asarray(xd).ravel()[len(taut) // 2 + taut.index("psi_b")]), float(T)


def test_yaw_only_rotation_is_their_yaw_row_with_omega_z_and_a_yaw_only_rotation(m):
    """yaw_only_rotation (with yaw_pitch_coupling): psi_b_dd = [J^-1 (m - omega x J omega)]_3 with omega =
    (0, 0, psi_b_dot), m = r_GH x (R_z(psi_b)^T T e_r) - diag(b44, b55, b66) omega (no rotational skin friction)
    and J their implicitly expanded inertia: in waves, whatever the buoy's roll and pitch."""
    P = {**TABLE1, "yaw_pitch_coupling": 1.0, "yaw_only_rotation": 1.0, "attitude_authors": 1.0,
         "skin_friction_rotational": 0.0, "a44": 0.625, "a55": 0.625, "a66": 12.5, "b66": 1.0}
    p = m.param_vector(P)
    names = m.manifest["state_slack"]
    J = np.tile([P["J_b_xx"], P["J_b_yy"], P["J_b_zz"]], (3, 1)) + np.diag([P["a44"], P["a55"], P["a66"]])
    Ji = np.linalg.inv(J)
    u = [1.5 * P["m_u"] * G, 0.0, 0.0, 0.0]
    for x, _, t, env, _ in _states(m, 41):
        psi, w = x[names.index("psi_b")], x[names.index("psi_b_d")]
        al, vp = x[names.index("alpha")], x[names.index("varphi")]
        psi_dd, T = _psi_dd(m, x, p, t, env, u)
        e_r = np.array([np.cos(al) * np.cos(vp), np.cos(al) * np.sin(vp), np.sin(al)])
        c, s = np.cos(psi), np.sin(psi)
        Rz = np.array([[c, -s, 0], [s, c, 0], [0, 0, 1]])
        om = np.array([0.0, 0.0, w])
        mom = np.cross([P["x_GH_b"], P["y_GH_b"], P["z_GH_b"]], Rz.T @ (T * e_r)) - np.array([0, 0, P["b66"] * w])
        want = (Ji @ (mom - np.cross(om, J @ om)))[2]
        assert psi_dd == pytest.approx(want, rel=1e-9, abs=1e-12)


def test_yaw_only_rotation_changes_nothing_in_still_water(m):
    """With no waves the buoy's roll and pitch are 0, R_2 = I and R_1 = R_z: both yaw rows are the same."""
    u = [1.5 * TABLE1["m_u"] * G, 0.3, -0.2, 0.1]
    for x, _, t, _, rng in _states(m, 51):
        env = m.env_vector(Waves(), rng.uniform(0, 1.5), rng.uniform(-np.pi, np.pi), (-5.0, 0.0))
        a, b = (_psi_dd(m, x, m.param_vector({"yaw_pitch_coupling": 1.0, "yaw_only_rotation": on, "a44": 0.625,
                                              "a55": 0.625, "a66": 12.5}), t, env, u) for on in (0.0, 1.0))
        assert a == pytest.approx(b, rel=1e-12, abs=1e-12)
