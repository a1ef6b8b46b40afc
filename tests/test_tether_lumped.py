"""The lumped-mass tether (issue 26): statics against the elastic catenary, energy without drag and
damping, MoorDyn with driven ends, bad input, the hinges' virtual work and the coupled step against the
rigid tether."""
from __future__ import annotations

import dataclasses

import casadi as ca
import numpy as np
import pytest
from formulas import elastic_catenary

from tethered_uav.errors import TetheredUAVError
from tethered_uav.model.environment import Waves
from tethered_uav.model.generated import load
from tethered_uav.model.tether_lumped import Line, LineType, line_type
from tethered_uav.sim import tether_lumped as TL
from tethered_uav.sim.plant import Plant

# a soft, heavy line: 8 % mean stretch hung as below (11 % at the top), so that the elastic term of the catenary matters
SOFT = LineType("soft", w=0.1, d=0.003, EA=50.0, BA=2.0, C_dn=1.2, C_dt=0.01)
# a line in water that stays stretched when its ends are moved (MoorDyn's damping also acts on slack segments)
SUBMERGED = LineType("submerged", w=0.5, d=0.01, EA=2000.0, BA=11.0, C_dn=1.2, C_dt=0.5)


@pytest.fixture(scope="module")
def still():
    """The plant's parameters (g, rho_w, rho_a, ...) and a still environment (no wave, current or wind)."""
    m = load()
    p = m.param_vector()
    return p, m.env_vector(), dict(zip(m.manifest["params"], p))


@pytest.mark.parametrize("kind, length, a, b, settle", [
    ("power_tether", 7.0, (0.0, 0.0, 10.0), (5.0, 0.0, 13.0), 6.0),        # in air, 0.6 m below its lower end
    (SUBMERGED, 7.0, (0.0, 0.0, -20.0), (5.0, 0.0, -17.0), 6.0),           # under water: buoyancy, 0.65 % stretch
    (SOFT, 10.0, (0.0, 0.0, 10.0), (8.0, 0.0, 11.0), 15.0),                 # 8 % mean stretch
])
def test_a_hanging_line_relaxes_to_the_elastic_catenary(still, kind, length, a, b, settle):
    """Relaxed to rest from a swung-out start by integrating with damping, the 20-segment line's nodes lie on
    the elastic catenary to 1 cm and its end forces are the catenary's end tensions to 1 %."""
    p, env, P = still
    line, a, b = Line(kind, length, 20), np.array(a), np.array(b)
    rho = P["rho_w"] if a[2] < 0 else P["rho_a"]
    w = (line.type.w - rho * np.pi * line.type.d ** 2 / 4) * P["g"]
    H, Va, shape = elastic_catenary((b[0] - a[0], b[2] - a[2]), length, w, line.type.EA)
    s = np.arange(1, line.n) * line.segment_length
    x, z, _ = shape(s)
    k = (b - a) / np.linalg.norm(b - a)                  # start: the shape swung 0.5 rad about the chord
    K = np.array([[0, -k[2], k[1]], [k[2], 0, -k[0]], [-k[1], k[0], 0]])
    swing = np.eye(3) + np.sin(0.5) * K + (1 - np.cos(0.5)) * K @ K       # Rodrigues
    start = a[:, None] + swing @ np.vstack([x, 0 * s, z])
    h = TL.STEP_FRACTION * line.rk4_step_limit
    n = int(np.ceil(settle / h))
    y = TL.rollout(line, TL.line_state(start), h, n, p, env, TL.held(a, b), relax=4.0)[:, -1]
    X, V = TL.split_state(y, line.n)
    assert np.abs(V).max() < 1e-4                                       # at rest
    assert np.linalg.norm(X - a[:, None] - np.vstack([x, 0 * s, z]), axis=0).max() < 0.01
    _, F_a, F_b, _ = (np.asarray(o).ravel() for o in line.rhs(X, V, a, 0 * a, b, 0 * b, line.vector, p, 0.0, env))
    T_a, T_b = shape(0.0)[2], shape(length)[2]
    assert np.linalg.norm(F_a - [H, 0, Va]) < 0.01 * T_a                # the line pulls a along its tangent
    assert np.linalg.norm(F_b - [-H, 0, -(Va + w * length)]) < 0.01 * T_b


def test_energy_is_conserved_without_drag_and_damping(still):
    """A plucked, stretched line between fixed ends, no drag, no internal damping: kinetic + elastic +
    gravity energy (generated ``line_energy``) stays constant to 1e-6 of the kinetic energy's range over
    10 s of RK4 (h = 0.2 of the stability limit), while energy goes back and forth between its forms."""
    p, env, _ = still
    ideal = dataclasses.replace(line_type("power_tether"), EA=1000.0, BA=0.0, C_dn=0.0, C_dt=0.0)
    line = Line(ideal, 7.0, 10)
    a, b = np.array([0.0, 0.0, 10.0]), np.array([7.1, 0.0, 10.0])
    s = np.arange(1, line.n) / line.n
    y0 = TL.line_state(line.straight(a, b), np.vstack([0 * s, 0.5 * np.sin(np.pi * s), np.sin(np.pi * s)]))
    n = int(round(10.0 / (0.2 * line.rk4_step_limit)))
    ys = TL.rollout(line, y0, 10.0 / n, n, p, env, TL.held(a, b))
    E, tension = [], []
    for y in [y0, *ys[:, np.linspace(0, n - 1, 200).astype(int)].T]:
        X, V = TL.split_state(y, line.n)
        E.append([float(e) for e in line.energy(X, V, a, b, line.vector, p, 0.0, env)])
        tension.append(np.asarray(line.rhs(X, V, a, 0 * a, b, 0 * b, line.vector, p, 0.0, env)[3]).min())
    E = np.array(E)
    K, total = E[:, 0], E.sum(axis=1)
    assert K.max() > 5 * K.min() and min(tension) > 0          # energy exchanged; every segment stayed stretched
    assert np.abs(total - total[0]).max() < 1e-6 * (K.max() - K.min())


def _moordyn(moordyn, folder, kind: LineType, a0, b0, N: int, length: float, h: float, P: dict):
    """A MoorDyn (v2) system of one line of ``kind`` between two coupled points, RK4 with step h, no
    added mass, no bending stiffness, the plant's g and rho_w, 100 m deep."""
    text = f"""--------------------- MoorDyn Input File ------------------------------------
tethered_uav's lumped-mass line, for comparison
----------------------- LINE TYPES ------------------------------------------
TypeName   Diam    Mass/m     EA     BA/-zeta    EI    Cd     Ca    CdAx    CaAx
(name)     (m)     (kg/m)     (N)    (N-s/-)    (N-m^2) (-)   (-)    (-)     (-)
line  {kind.d}  {kind.w}  {kind.EA}  {kind.BA}  0  {kind.C_dn}  0.0  {kind.C_dt}  0.0
---------------------- POINTS --------------------------------
ID     Attachment  X       Y     Z      Mass   Volume  CdA    Ca
(#)    (-)         (m)     (m)   (m)    (kg)   (m^3)   (m^2)  (-)
1      Coupled  {a0[0]}  {a0[1]}  {a0[2]}  0  0  0  0
2      Coupled  {b0[0]}  {b0[1]}  {b0[2]}  0  0  0  0
---------------------- LINES --------------------------------------
ID    LineType   AttachA  AttachB  UnstrLen  NumSegs  LineOutputs
(#)   (name)     (#)      (#)      (m)       (-)      (-)
1     line  1  2  {length}  {N}  -
---------------------- OPTIONS -----------------------------------------
{h:.12g}  dtM
RK4  tScheme
{P["g"]}  g
{P["rho_w"]}  rho
100  WtrDpth
0  writeLog
1  disableOutput
1  disableOutTime
------------------------- need this line --------------------------------------
"""
    path = folder / "line.txt"
    path.write_text(text)
    system = moordyn.Create(str(path))
    moordyn.SetVerbosity(system, moordyn.LEVEL_NONE)
    return system


def _driven_ends(a0: np.ndarray, b0: np.ndarray, period: float = 4.0):
    """Both ends moved smoothly from rest (a heave-surge of a, a figure of b): numpy and CasADi forms."""
    w = 2 * np.pi / period

    def motion(t, lib):
        c, s = lib.cos(w * t), lib.sin(w * t)
        cat = (lambda *v: ca.vertcat(*v)) if lib is ca else (lambda *v: np.array(v))
        return (a0 + cat(0.3 * (1 - c), 0, 0.2 * (1 - c)), cat(0.3 * w * s, 0, 0.2 * w * s),
                b0 + cat(0.3 * (1 - c), 0.3 * s * s, 0.2 * (1 - lib.cos(2 * w * t))),
                cat(0.3 * w * s, 0.6 * w * s * c, 0.4 * w * lib.sin(2 * w * t)))
    t = ca.MX.sym("t")
    return (lambda tt: motion(tt, np), ca.Function("driven", [t], list(motion(t, ca))))


@pytest.mark.parametrize("kind, compare_tension", [(SUBMERGED, True), (dataclasses.replace(line_type("power_tether"), BA=0.0),
                                                                      False)])
def test_the_line_follows_moordyn_with_driven_ends(still, tmp_path, kind, compare_tension):
    """One line under water, both ends driven for 20 s, against MoorDyn (Hall & Goupee's lumped-mass model):
    nodes within 2 cm; the end segments' tensions and the forces on the ends with an RMS difference of at most
    2 % of their mean. The tensions are compared on a line that stays stretched: MoorDyn's internal damping
    also acts on a slack segment (it pushes), ours does not (a cable does not push), so on the power tether
    (strains of 1e-5, slack in any motion) only the nodes are compared, without internal damping."""
    moordyn = pytest.importorskip("moordyn", reason="MoorDyn is the independent lumped-mass code (`pip install moordyn`, "
                                                    "in the dev extra)")
    p, env, P = still
    line = Line(kind, 7.0, 10)
    a0, b0 = np.array([0.0, 0.0, -20.0]), np.array([5.0, 0.0, -16.0])
    dt, every = 1e-3, 10                    # MoorDyn's coupling step (its ends' motion within it is its own), samples
    sub = int(np.ceil(dt / (TL.STEP_FRACTION * line.rk4_step_limit)))
    h, n = dt / sub, 20000
    ends_np, ends_ca = _driven_ends(a0, b0)
    system = _moordyn(moordyn, tmp_path, kind, a0, b0, line.n, line.length, h, P)
    try:
        moordyn.Init(system, [*a0, *b0], [0.0] * 6)                   # MoorDyn's static start
        md_line = moordyn.GetLine(system, 1)
        X0 = np.array([moordyn.GetLineNodePos(md_line, i) for i in range(1, line.n)]).T
        md_X, md_T = [], []
        for k in range(n):
            a, av, b, bv = ends_np(k * dt)
            f = moordyn.Step(system, [*a, *b], [*av, *bv], k * dt, dt)
            if (k + 1) % every:
                continue
            md_X.append(np.array([moordyn.GetLineNodePos(md_line, i) for i in range(1, line.n)]).T)
            md_T.append([np.linalg.norm(moordyn.GetLineNodeTen(md_line, i)) for i in (0, line.n)]
                        + [np.linalg.norm(f[:3]), np.linalg.norm(f[3:])])
    finally:
        moordyn.Close(system)
    ys = TL.rollout(line, TL.line_state(X0), h, n * sub, p, env, ends_ca)[:, every * sub - 1::every * sub]
    ours = []
    for k, y in enumerate(ys.T):
        X, V = TL.split_state(y, line.n)
        assert np.linalg.norm(X - md_X[k], axis=0).max() < 0.02
        t = (k + 1) * every * dt
        a, av, b, bv = ends_np(t)
        _, F_a, F_b, T = line.rhs(X, V, a, av, b, bv, line.vector, p, t, env)
        ours.append([float(T[0]), float(T[-1]), float(ca.norm_2(F_a)), float(ca.norm_2(F_b))])
    if compare_tension:
        ours, md_T = np.array(ours), np.array(md_T)
        rms = np.sqrt(np.mean((ours - md_T) ** 2, axis=0))
        assert (rms <= 0.02 * md_T.mean(axis=0)).all(), (rms, md_T.mean(axis=0))


def test_each_node_takes_the_medium_on_its_side_of_the_waves():
    """A slack, straight line through a wave's surface, in a current and a wind: a node moving with the
    medium at it (the generated ``water_velocity`` below the surface ``sea_surface``, the wind above) has
    no drag, only weight and buoyancy of that medium's density; moved across the line by delta besides, it
    gets -1/2 rho C_dn d |delta| delta per length, rho of its side (written out here)."""
    m = load()
    p = m.param_vector()
    P = dict(zip(m.manifest["params"], p))
    env = m.env_vector(Waves(A=(0.75,), T=(5.7,), psi_w=(0.4,), sigma=(0.0,)), U_1=0.5, psi_1=1.0, wind=(-5.0, 1.0))
    line, t = Line("dyneema_3mm", 7.0, 10), 1.3
    a, b = np.array([0.0, 0.0, -1.0]), np.array([5.0, 0.0, 1.0])          # 5.4 m apart: every segment slack
    X = line.straight(a, b)
    wet = np.array([X[2, k] < float(m["sea_surface"](X[:, k], t, p, env)) for k in range(line.n - 1)])
    assert wet.any() and not wet.all()
    U = np.column_stack([np.asarray(m["water_velocity"](X[:, k], t, p, env)).ravel() if wet[k]
                         else [env[-2], env[-1], 0.0] for k in range(line.n - 1)])
    rho = np.where(wet, P["rho_w"], P["rho_a"])
    kind = line.type
    still = np.vstack([0 * rho, 0 * rho, -P["g"] + rho * P["g"] * np.pi * kind.d ** 2 / 4 / kind.w])
    delta = np.array([0.0, 0.3, 0.0])                                       # normal to the line
    for V, want in ((U, still), (U + delta[:, None],
                                 still - 0.5 * rho * kind.C_dn * kind.d * np.linalg.norm(delta) * delta[:, None] / kind.w)):
        acc = np.asarray(line.rhs(X, V, a, 0 * a, b, 0 * b, line.vector, p, t, env)[0])
        np.testing.assert_allclose(acc, want, rtol=1e-12, atol=1e-12)


@pytest.mark.parametrize("field, value", [("EA", 0.0), ("EA", -1e5), ("w", 0.0), ("w", -0.006), ("d", 0.0),
                                          ("d", -0.003), ("EA", float("nan")), ("BA", -1.0), ("C_dn", -0.1)])
def test_a_meaningless_line_type_is_refused_by_name(field, value):
    with pytest.raises(TetheredUAVError, match=f"'dyneema_3mm': {field} = "):
        dataclasses.replace(line_type("dyneema_3mm"), **{field: value})


@pytest.mark.parametrize("n, message", [(0, "integer >= 2"), (-4, "integer >= 2"), (1, "integer >= 2"), (2.5, "integer"),
                                        (True, "integer"), (7, "was not generated; sizes")])
def test_a_bad_segment_count_is_refused(n, message):
    with pytest.raises(TetheredUAVError, match=message):
        Line("dyneema_3mm", 7.0, n)


def test_a_bad_length_or_an_unknown_line_type_is_refused():
    for length in (0.0, -7.0, float("inf")):
        with pytest.raises(TetheredUAVError, match="line length"):
            Line("dyneema_3mm", length)
    with pytest.raises(TetheredUAVError, match="unknown line type 'kevlar'; known: dyneema_3mm, power_tether"):
        Line("kevlar")


def _ends_jacobian(hinges, x: np.ndarray, p: np.ndarray, env: np.ndarray) -> np.ndarray:
    """d[H_b, H_u]/dq of the generated ``hinges`` at the slack state x, by central differences (6 x 10)."""
    J = np.zeros((6, 10))
    for i in range(10):
        d = np.zeros(20)
        d[i] = 1e-6
        hi, lo = (np.concatenate([np.asarray(o).ravel() for o in hinges(x + sgn * d, p, 0.0, env)[::2]])
                  for sgn in (1, -1))
        J[:, i] = (hi - lo) / 2e-6
    return J


def test_the_hinge_forces_are_the_virtual_work_of_the_end_forces(still):
    """In still water (the buoy level, so the reduced kinematics are exact): Q = J_b^T F_b + J_u^T F_u with
    J the hinges' Jacobian in the reduced slack coordinates by central differences, the hinge velocities
    J q_dot, and the hinges r_GH from the centres of gravity."""
    _, env, P = still
    p = load().param_vector({"x_GH_u": 0.05, "y_GH_u": -0.02, "z_GH_u": -0.1})
    f = Line().functions
    rng = np.random.default_rng(26)
    for _ in range(5):
        x = np.concatenate([rng.uniform(-1, 1, 3), [rng.uniform(0.2, 1.3)], rng.uniform(-3, 3, 5), [rng.uniform(5, 7)],
                            rng.uniform(-1, 1, 10)])
        F_b, F_u = rng.normal(size=3), rng.normal(size=3)
        H_b, v_b, H_u, v_u = (np.asarray(o).ravel() for o in f["hinges"](x, p, 0.0, env))
        J = _ends_jacobian(f["hinges"], x, p, env)
        Q = np.asarray(f["hinge_forces"](x, F_b, F_u, p, 0.0, env)).ravel()
        np.testing.assert_allclose(Q, J.T @ np.concatenate([F_b, F_u]), atol=1e-7)
        np.testing.assert_allclose(np.concatenate([v_b, v_u]), J @ x[10:], atol=1e-7)
        R_b = np.asarray(load()["body_rotation"]([0.0, 0.0, x[8]]))              # level buoy, yaw psi_b
        np.testing.assert_allclose(H_b, x[:3] + R_b @ [P["x_GH_b"], P["y_GH_b"], P["z_GH_b"]], atol=1e-12)


def test_at_the_centres_the_line_ends_at_the_centres_and_pulls_at_the_hinges(still):
    """``tether_at_centres`` = 1: the line's ends are the centres of gravity (the buoy's r_b = x[:3], the UAV's
    r from it, as the rigid tether's kinematics (C9)), their velocities J_G q_dot by central differences, and
    the generalized force is the hinges' (the force at the hinge, as the moments of (22), (28))."""
    _, env, _ = still
    offsets = {"x_GH_u": 0.05, "y_GH_u": -0.02, "z_GH_u": -0.1}
    p_h, p_c = (load().param_vector({**offsets, "tether_at_centres": s}) for s in (0.0, 1.0))
    f = Line().functions
    rng = np.random.default_rng(261)
    for _ in range(5):
        x = np.concatenate([rng.uniform(-1, 1, 3), [rng.uniform(0.2, 1.3)], rng.uniform(-3, 3, 5), [rng.uniform(5, 7)],
                            rng.uniform(-1, 1, 10)])
        G_b, v_b, G_u, v_u = (np.asarray(o).ravel() for o in f["hinges"](x, p_c, 0.0, env))
        H_b, _, H_u, _ = (np.asarray(o).ravel() for o in f["hinges"](x, p_h, 0.0, env))
        np.testing.assert_allclose(G_b, x[:3], atol=1e-12)
        assert abs(np.linalg.norm(G_u - G_b) - x[9]) < 1e-12
        assert np.linalg.norm(H_b - G_b) > 0.3 and np.linalg.norm(H_u - G_u) > 0.1     # the hinges are elsewhere
        J = _ends_jacobian(f["hinges"], x, p_c, env)
        np.testing.assert_allclose(np.concatenate([v_b, v_u]), J @ x[10:], atol=1e-7)
        F_b, F_u = rng.normal(size=3), rng.normal(size=3)
        np.testing.assert_array_equal(np.asarray(f["hinge_forces"](x, F_b, F_u, p_c, 0.0, env)),
                                      np.asarray(f["hinge_forces"](x, F_b, F_u, p_h, 0.0, env)))

@pytest.mark.parametrize("n, n_sub", [(10, 20), (20, 37)])
def test_the_coupled_step_with_a_light_stiff_line_follows_the_rigid_tether(n, n_sub):
    """The bodies and a taut Dyneema line stepped together (``step_lumped``, n_sub RK4 steps per 2 ms), the
    hinges at the centres of gravity as in the rigid model's kinematics: over 0.5 s of a constant pull
    the buoy and the tether's angle follow the rigid taut plant to 2 mm and 2 mrad, and the line's pull on
    the UAV averages the rigid tether's tension to 2 % (the UAV bounces on the line's stretch, EA / l =
    36 kN/m against 5 kg, at 85 rad/s, +-10 N, barely damped)."""
    plant = Plant(params={"x_GH_b": 0.0})
    line = Line("dyneema_3mm", plant.params["l"], n)
    x0 = plant.state(alpha=1.0)
    x0[plant.names.index("z_b")] = plant.floating_z_b(x0)
    u = np.array([75.0, 0.0, 0.0, 0.0])
    n_steps, dt, env = 250, plant.dt, plant._env0
    rigid = plant.rollout(x0, u, n_steps, taut=True)
    assert TL.substeps(line, dt) == n_sub
    step, hinges = TL.step_lumped(line, dt, n_sub), line.functions["hinges"]
    H_b, _, H_u, _ = (np.asarray(o).ravel() for o in hinges(x0, plant.p, 0.0, env))
    z, y = np.concatenate([x0, u]), TL.line_state(line.straight(H_b, H_u))
    ir = plant.names.index("r")
    taut = [i for i in range(20) if i not in (ir, 19)]
    lumped, pull, T_rigid = [], [], []
    for k in range(n_steps):
        t = (k + 1) * dt
        z, y = (np.asarray(o).ravel() for o in step(z, y, u, line.vector, plant.p, k * dt, env, plant.act))
        lumped.append(z[:20])
        X, V = TL.split_state(y, line.n)
        pull.append(np.linalg.norm(np.asarray(line.rhs(X, V, *hinges(z[:20], plant.p, t, env), line.vector, plant.p,
                                                      t, env)[2])))
        T_rigid.append(float(plant.model["f_taut"](rigid[k][taut], u, plant.p, t, env)[1]))
    lumped = np.array(lumped)
    for name, tol in (("x_b", 2e-3), ("y_b", 1e-9), ("z_b", 2e-3), ("alpha", 2e-3), ("varphi", 1e-9)):
        i = plant.names.index(name)
        assert np.abs(lumped[:, i] - rigid[:, i]).max() < tol, name
    assert abs(np.mean(pull) - np.mean(T_rigid)) < 0.02 * np.mean(T_rigid)
    assert 0 < lumped[-1, ir] - plant.params["l"] < 2 * max(T_rigid) * plant.params["l"] / line.type.EA   # stretched


def _implicit_steps(line: Line, n: int, decay: float = 1.0) -> ca.Function:
    """(y, t, ends, line, p, env, h) -> the states after each of n generated ``line_substep_implicit`` steps
    (a column each), the node velocities multiplied by ``decay`` after each (1: the line's own physics)."""
    sub = line.graph(f"line_substep_implicit_N{line.n}")
    m = 3 * (line.n - 1)
    yt, ends, lp, p, env, h = (ca.SX.sym(k, n) for k, n in (("yt", 2 * m + 1), ("ends", 13), ("line", len(line.vector)),
                                                            ("p", sub.size1_in(4)), ("env", sub.size1_in(5)), ("h", 1)))
    y1 = sub(yt[:-1], yt[-1], ends, lp, p, env, h)
    one = ca.Function("one", [yt, ends, lp, p, env, h], [ca.vertcat(y1[:m], decay * y1[m:], yt[-1] + h)])
    return one.mapaccum(n)


def test_the_implicit_step_is_stable_far_past_the_explicit_limit_and_relaxes_to_the_elastic_catenary(still):
    """The backward Euler step (``line_substep_implicit``, tether.integrator = "implicit") of the power tether in 20
    segments with a hundred times its internal damping (BA = 2000 N s, the highest mode's damping ratio 93) at 1 ms,
    over a thousand times semi-implicit Euler's stability limit: from a start bowed out sideways, its velocities
    decaying besides, it comes to rest on the elastic catenary (nodes to 1 cm, end forces to 1 %, as the explicit
    relaxation above)."""
    p, env, P = still
    kind = dataclasses.replace(line_type("power_tether"), BA=2000.0)
    length, a, b = 7.0, np.array([0.0, 0.0, 10.0]), np.array([5.0, 0.0, 13.0])
    line, h = Line(kind, length, 20), 1e-3
    assert h > 1000 * line.euler_step_limit
    w = (kind.w - P["rho_a"] * np.pi * kind.d ** 2 / 4) * P["g"]
    H, Va, shape = elastic_catenary((b[0] - a[0], b[2] - a[2]), length, w, kind.EA)
    s = np.arange(1, line.n) * line.segment_length
    x, z, _ = shape(s)
    start = a[:, None] + np.vstack([x, 0.5 * np.sin(np.pi * s / length), z])      # bowed out sideways
    ends = np.r_[a, 0, 0, 0, b, 0, 0, 0, 0]
    out = _implicit_steps(line, 8000, decay=np.exp(-4.0 * h))(np.r_[TL.line_state(start), 0.0], ends, line.vector,
                                                              p, env, h)
    X, V = TL.split_state(np.asarray(out)[:-1, -1], line.n)
    assert np.all(np.isfinite(X)) and np.abs(V).max() < 1e-4
    assert np.linalg.norm(X - a[:, None] - np.vstack([x, 0 * s, z]), axis=0).max() < 0.01
    _, F_a, F_b, _ = (np.asarray(o).ravel() for o in line.rhs(X, V, a, 0 * a, b, 0 * b, line.vector, p, 0.0, env))
    assert np.linalg.norm(F_a - [H, 0, Va]) < 0.01 * shape(0.0)[2]
    assert np.linalg.norm(F_b - [-H, 0, -(Va + w * length)]) < 0.01 * shape(length)[2]


def test_the_implicit_step_converges_at_first_order_to_the_lines_motion(still):
    """The submerged line with both ends driven for 2 s: the implicit step at h = 1 ms and 0.5 ms against RK4 at 0.1 of
    its stability limit. Backward Euler is first order: halving h about halves the largest node error (ratio
    0.4-0.6), and at 0.5 ms the nodes are within 1 cm."""
    p, env, _ = still
    line = Line(SUBMERGED, 7.0, 10)
    a0, b0 = np.array([0.0, 0.0, -20.0]), np.array([5.0, 0.0, -16.0])
    ends_np, ends_ca = _driven_ends(a0, b0, period=2.0)
    y0 = TL.line_state(line.straight(a0, b0) + np.array([[0.0], [0.0], [-0.2]]) * np.sin(np.pi * np.arange(1, 10) / 10))
    h_ref = 0.1 * line.rk4_step_limit
    n_ref = int(np.ceil(2.0 / h_ref))
    ref = TL.split_state(TL.rollout(line, y0, 2.0 / n_ref, n_ref, p, env, ends_ca)[:, -1], line.n)[0]
    errors = []
    for h in (1e-3, 5e-4):
        n = int(round(2.0 / h))
        sub = line.graph(f"line_substep_implicit_N{line.n}")
        y = y0.copy()
        for k in range(n):                        # each step from its start's ends, moving at their velocity
            a, av, b, bv = ends_np(k * h)
            y = np.asarray(sub(y, k * h, np.r_[a, av, b, bv, k * h], line.vector, p, env, h)).ravel()
        errors.append(np.linalg.norm(TL.split_state(y, line.n)[0] - ref, axis=0).max())
    assert 0.4 < errors[1] / errors[0] < 0.6 and errors[1] < 0.01, errors
