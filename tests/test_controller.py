"""The DSVCS laws in isolation: the outer law inverts the model, the attitude loop settles a step."""
from __future__ import annotations

import numpy as np
from scipy.integrate import solve_ivp

from tethered_uav.control.laws import Gains, laws
from tethered_uav.sim.plant import Plant

NO_TANH = Gains(phi_max=100.0, theta_max=100.0, u1_max=1e6)   # the tanh bounds out of the way


def _outer(L, pl, X1, X2, R, w, psi_u, psi_b=0.0, u_b=0.0, dv_b=0.0, a_b=np.zeros(3), T_hat=0.0, a_b_raw=None,
           out=0):
    a_b_raw = a_b if a_b_raw is None else a_b_raw
    res = L["outer"](X1, X2, u_b, psi_b, dv_b, a_b, a_b_raw, R, [u_b, R[0, 2]], np.zeros(3), np.zeros(3), T_hat, w,
                     psi_u, pl.p, 1.0, w, 0.0, 0.0)
    return np.asarray(res[out]).ravel()


def _case(rng):
    X1 = np.array([rng.uniform(3, 6.9), rng.uniform(0.3, 1.1), rng.uniform(-3, 3)])
    return X1, rng.uniform(-0.5, 0.5, 3), rng.uniform(-1, 1, 3), rng.uniform(-3, 3)


def test_position_law_produces_the_commanded_accelerations():
    """(53) with zero tracking errors: the plant's r, alpha, varphi accelerate exactly as commanded
    (slack tether, no drag, still water)."""
    pl = Plant({"C_u1": 0.0, "C_u2": 0.0, "C_u3": 0.0})
    L, f, n = laws(pl.model, NO_TANH), pl.model["f_slack"], pl.n
    rng = np.random.default_rng(1)
    for _ in range(10):
        X1, X2, nu, psi_u = _case(rng)
        u1, phi, theta = _outer(L, pl, X1, X2, np.column_stack([X1, X2, nu]), 0.0, psi_u)
        x = pl.state(z_b=0.0625, r=X1[0], alpha=X1[1], varphi=X1[2], r_d=X2[0], alpha_d=X2[1], varphi_d=X2[2],
                     phi_u=phi, theta_u=theta, psi_u=psi_u)
        xd = np.asarray(f(x, [u1, 0, 0, 0], pl.p, 0.0, pl.model.env_vector())).ravel()
        got = np.array([xd[n + pl.names.index(k)] for k in ("r", "alpha", "varphi")])
        assert np.allclose(got, nu, atol=1e-4)


def test_velocity_law_produces_the_commanded_accelerations():
    """(58) with zero tracking errors, taut tether: once its tension estimate and buoy
    accelerations are the plant's own (found by secant steps on T_hat = T), the buoy's surge
    acceleration and the tether's alpha, varphi accelerations are the commanded ones.
    Moderate commands keep the thrust pointing up (a quadrotor cannot push down)."""
    pl = Plant({"C_u1": 0.0, "C_u2": 0.0, "C_u3": 0.0})
    L, f = laws(pl.model, NO_TANH), pl.model["f_taut"]
    taut = [i for i, k in enumerate(pl.names) if k not in ("r", "r_d")]
    rng = np.random.default_rng(2)
    for _ in range(5):
        X1 = np.array([7.0, rng.uniform(0.5, 1.0), rng.uniform(-3, 3)])
        X2 = np.array([0.0, *rng.uniform(-0.2, 0.2, 2)])
        nu = rng.uniform(-0.3, 0.3, 3)
        psi_u, psi_b = rng.uniform(-3, 3), X1[2] + rng.uniform(-0.5, 0.5)
        R = np.column_stack([X1, X2, nu])

        def plant(T_hat, a):
            dv = -np.sin(psi_b) * a[0] + np.cos(psi_b) * a[1]
            u1, phi, theta = _outer(L, pl, X1, X2, R, 1.0, psi_u, psi_b=psi_b, dv_b=dv, a_b=a, T_hat=T_hat)
            assert abs(phi) < 1.2 and abs(theta) < 1.2          # thrust up, not through the inversion's wrap
            x = pl.state(z_b=0.0625, alpha=X1[1], varphi=X1[2], alpha_d=X2[1], varphi_d=X2[2], phi_u=phi,
                         theta_u=theta, psi_u=psi_u, psi_b=psi_b)
            xd, T = (np.asarray(o).ravel() for o in f(x[taut], [u1, 0, 0, 0], pl.p, 0.0, pl.model.env_vector()))
            return xd, float(T[0])

        T, a = 0.0, np.zeros(3)
        for _ in range(40):
            xd, T1 = plant(T, a)
            _, T2 = plant(T + 1.0, a)
            T, a = T + (T1 - T) / (1.0 - (T2 - T1)), xd[9:12]
        xd, T1 = plant(T, xd[9:12])
        assert abs(T1 - T) < 1e-8
        a = xd[9:12]
        du = np.cos(psi_b) * a[0] + np.sin(psi_b) * a[1]
        assert np.allclose([du, xd[9 + 3], xd[9 + 4]], nu, atol=1e-6)


def test_velocity_law_takes_the_raw_buoy_acceleration_in_its_radial_row_only():
    """(58) with two buoy-acceleration estimates: its u_r equation (row 0 of (56)) holds for the
    unfiltered one, its alpha and varphi equations for the filtered one; with zero tracking errors
    nu is the reference's acceleration (MODEL.md, "Buoy acceleration")."""
    pl = Plant()
    L = laws(pl.model, NO_TANH)
    terms = pl.model.casadi("terms_cp")
    rng = np.random.default_rng(4)
    for _ in range(5):
        X1 = np.array([7.0, rng.uniform(0.5, 1.0), rng.uniform(-3, 3)])
        X2 = np.array([0.0, *rng.uniform(-0.2, 0.2, 2)])
        nu = rng.uniform(-0.3, 0.3, 3)
        psi_b, dv, T_hat = X1[2] + rng.uniform(-0.5, 0.5), rng.uniform(-1, 1), rng.uniform(10, 40)
        a_f, a_r = rng.uniform(-2, 2, 3), rng.uniform(-2, 2, 3)
        U = _outer(L, pl, X1, X2, np.column_stack([X1, X2, nu]), 1.0, 0.0, psi_b=psi_b, dv_b=dv, a_b=a_f,
                   T_hat=T_hat, a_b_raw=a_r, out=3)
        res = {}
        for name, a in (("filtered", a_f), ("raw", a_r)):
            M, Phi, H, b = (np.asarray(o) for o in terms(X1, X2, psi_b, dv, a, pl.p)[:4])
            res[name] = b @ U - (M @ nu - Phi.ravel() * T_hat - H.ravel())
        assert abs(res["raw"][0]) < 1e-8 and np.allclose(res["filtered"][1:], 0.0, atol=1e-8)
        assert abs(res["filtered"][0]) > 1e-3       # the two estimates differ in that row


def test_attitude_loop_follows_its_linear_design():
    """(65) cancels the UAV's rotational dynamics, so a step in the attitude reference must follow
    e'' = -k_P e - k_I int(e) - k_D e' (per axis) up to the motor lag and the 50 Hz hold."""
    g = Gains()
    pl = Plant()
    L = laws(pl.model, g)
    step = np.array([0.1, -0.1, 0.5])
    I_att = np.zeros(3)
    hover = 5.0 * 9.81

    def control(t, x, taut):
        nonlocal I_att
        Xi = np.array([x[pl.names.index(k)] for k in ("phi_u", "theta_u", "psi_u")])
        Xi_d = np.array([x[pl.names.index(k + "_d")] for k in ("phi_u", "theta_u", "psi_u")])
        X1 = np.array([x[pl.names.index(k)] for k in ("r", "alpha", "varphi")])
        Xi_ref = np.column_stack([step, np.zeros(3), np.zeros(3)])
        tq, e = (np.asarray(o).ravel() for o in L["attitude"](Xi, Xi_d, Xi_ref, I_att, X1, 0.0, pl.p))
        I_att = I_att + 0.02 * e
        return np.array([hover / np.cos(Xi[0]) / np.cos(Xi[1]), *tq])

    x0 = pl.state(z_b=0.0625, alpha=0.8, r=4.0)
    res = pl.run(x0, control, 4.0, u_a0=np.array([hover, 0, 0, 0]))
    assert res.status == "completed"
    t = np.array(res.t)
    for k, name in enumerate(("phi_u", "theta_u", "psi_u")):
        kP, kI, kD = g.kP_att[k], g.kI_att[k], g.kD_att[k]
        lin = solve_ivp(lambda _t, s: [s[1], -kP * s[0] - kI * s[2] - kD * s[1], s[0]],
                        (0, 4), [-step[k], 0, 0], t_eval=t, rtol=1e-10, atol=1e-12)
        e = res.state(name) - step[k]
        assert np.sqrt(np.mean((e - lin.y[0]) ** 2)) < 0.05 * abs(step[k])
        assert abs(e[-1]) < 0.03 * abs(step[k])


def test_alpha_bar_feedforward_is_the_time_derivative_of_46():
    """alpha_bar's rate and acceleration equal central differences of (46) along a trajectory."""
    from tethered_uav.control.references import alpha_bar
    f = alpha_bar()
    s = lambda t: np.array([5.0 + 0.3 * np.sin(t), 0.7 * np.sin(1.1 * t), 7.0 + 0.2 * np.cos(0.5 * t)])  # noqa: E731
    h, t = 1e-4, 0.8
    sd = (s(t + h) - s(t - h)) / (2 * h)
    sdd = (s(t + h) - 2 * s(t) + s(t - h)) / h ** 2
    a = lambda tt: float(np.arcsin((s(tt)[0] - s(tt)[1]) / s(tt)[2]))  # noqa: E731
    out = np.asarray(f(s(t), sd, sdd)).ravel()
    assert abs(out[0] - a(t)) < 1e-14
    assert abs(out[1] - (a(t + h) - a(t - h)) / (2 * h)) < 1e-7
    assert abs(out[2] - (a(t + h) - 2 * a(t) + a(t - h)) / h ** 2) < 1e-5
