"""The lumped-mass line of ``tether_lumped`` as CasADi functions: the group ``tether_lumped``.

Written by ``generate`` into generated/ beside the other groups, with its own manifest
``tether_lumped.json`` (the line's sizes, parameters and state layout), so that the files of the
paper's model are untouched. N is a generation-time size; the line's functions exist for each N of
``SIZES`` (suffix ``_N{N}``), the coupled step for those of ``STEP_SIZES``. The segment and node
terms are translated from SymPy once and assembled along the line here (the sums of Newton's law at
the nodes, no physics of their own).

- ``line_rhs_N{N}(nodes, node_vel, end_a, end_a_vel, end_b, end_b_vel, line, p, t, env)
  -> (node_acc, F_end_a, F_end_b, T_seg)``: nodes, node_vel, node_acc 3 x (N - 1) (a column per
  interior node, from end a); F_end_a, F_end_b the forces the line exerts on the bodies at its ends
  (the end segment's tension plus the end node's own weight, buoyancy and drag; the end node's
  inertia, half a segment's mass, is left to the body); T_seg the N tensions.
- ``line_energy_N{N}(nodes, node_vel, end_a, end_b, line, p, t, env) -> (K, U_elastic, U_gravity)``:
  the interior nodes' kinetic and gravity (with buoyancy) energies and the segments' elastic energy.
- ``hinges(x, p, t, env) -> (H_b, v_H_b, H_u, v_H_u)`` and ``hinge_forces(x, F_b, F_u, p, t, env) -> Q``
  on the slack state x = [RED, r, RED_d, r_d]: the line's ends, the hinge points of the slack model's kinematics
  with the offsets r_GH (or, with the switch ``tether_at_centres``, the centres of gravity), and the generalized
  forces J^T F of forces at the hinges (``tether_lumped.reduced_hinges``).
- ``f_slack_lumped(x, u, Q, p, t, env) -> xdot``: the slack runtime model (T = 0) with the generalized
  force Q added to its rows; ``f_slack_lumped_paper`` the same with the paper's reduced coupling of the buoy.
- ``step_lumped_N{N}(z, y, u_c, line, p, t, env, h, act) -> (z_next, y_next)``: one RK4 step of h of
  the bodies (z = [x, u_a] with the motor lag, as ``step_slack``) and the line (y = [nodes, node_vel],
  column-major), the line's end forces entering the bodies through ``hinge_forces``.
- ``line_substep_N{N}(y, t, ends, line, p, env, h) -> y_next``: one semi-implicit (symplectic) Euler step of h
  of the line alone from t (v += h a(x, v, t), then x += h v), its ends moving at constant velocity:
  ends = [H_a, v_a, H_b, v_b, t_e], end a at H_a + (t - t_e) v_a.
- ``line_substep_implicit_N{N}(y, t, ends, line, p, env, h) -> y_next`` (a graph, NAME.casadi only): the same
  step by backward Euler (Newton with the tension's Jacobians by AD, block-tridiagonal solves), stable at any h:
  the option of a stiff or heavily damped line (``tether.integrator = "implicit"``).
- ``body_step_lumped_N{N}(z, y0, y1, y2, u_c, line, p, t, env, h, act) -> z_next`` (``body_step_lumped_paper_N{N}``
  with ``f_slack_lumped_paper``): one RK4 step of h of the
  bodies with the motor lag (z as ``step_lumped``), the line's interior state given at t, t + h/2 and t + h
  (y0, y1, y2): each stage's end forces from its own hinges and those nodes. With ``line_substep`` the
  multirate step of the runtime (``sim.lumped``, MODEL.md "Lumped-mass tether").
"""
from __future__ import annotations

import casadi as ca
import sympy as sp

from . import symbols as S
from . import tether_lumped as TL
from .terms import RED, reduced_residual
from .to_casadi import to_casadi

GROUP = "tether_lumped"
SIZES = (5, 10, 20, 40)
DEFAULT_N = 10
STEP_SIZES = (10, 20)      # the sizes with a generated coupled step (MODEL.md, "Lumped-mass tether")


class LineInputs:
    """CasADi symbols of the inputs shared by the line's terms: line parameters, p, t, env."""

    def __init__(self):
        self.line = ca.SX.sym("line", len(TL.LINE_PARAM_NAMES))
        self.p, self.t, self.env = ca.SX.sym("p", len(S.p)), ca.SX.sym("t"), ca.SX.sym("env", len(S.ENV))
        self.map = {**dict(zip(S.p, ca.vertsplit(self.p))), **dict(zip(S.ENV, ca.vertsplit(self.env))), S.t: self.t,
                    **{TL.LINE[n]: self.line[i] for i, n in enumerate(TL.LINE_PARAM_NAMES)}}


def _vec_map(sym: sp.Matrix, value: ca.SX) -> dict:
    return dict(zip(sym, ca.vertsplit(value)))


def segment_and_node(I: LineInputs) -> tuple[ca.Function, ca.Function, ca.Function, ca.Function]:
    """One segment's tension and its force on node a, one node's load, and their energies."""
    ra, rb, va, vb, q = (TL.vec(n) for n in ("ra", "rb", "va", "vb", "q"))
    L_s, l = sp.Symbol("L_s", positive=True), sp.Symbol("l_node", positive=True)
    cra, crb, cva, cvb, cq = (ca.SX.sym(n, 3) for n in ("r_a", "r_b", "v_a", "v_b", "q"))
    cL, cl = ca.SX.sym("L_s"), ca.SX.sym("l")
    m = {**I.map, **_vec_map(ra, cra), **_vec_map(rb, crb), **_vec_map(va, cva), **_vec_map(vb, cvb),
         **_vec_map(q, cq), L_s: cL, l: cl}
    seg_T = to_casadi(TL.segment_tension(ra, rb, va, vb, L_s), m)
    seg = ca.Function("segment", [cra, crb, cva, cvb, cL, I.line],
                      [seg_T, seg_T * (crb - cra) / ca.norm_2(crb - cra)])
    node = ca.Function("node_load", [cra, cva, cq, cl, I.line, I.p, I.t, I.env],
                       [to_casadi(TL.node_load(ra, va, q, l), m)])
    e_el = ca.Function("elastic", [cra, crb, cL, I.line], [to_casadi(TL.elastic_energy(ra, rb, L_s), m)])
    e_g = ca.Function("gravity", [cra, cl, I.line, I.p, I.t, I.env], [to_casadi(TL.gravity_energy(ra, l), m)])
    return seg, node, e_el, e_g


def _unit(v: ca.SX) -> ca.SX:
    return v / ca.norm_2(v)


def _segment_length(line: ca.SX, N: int) -> ca.SX:
    return line[TL.LINE_PARAM_NAMES.index("L")] / N


def _segments(seg: ca.Function, r: list, v: list, line: ca.SX) -> tuple[tuple, tuple]:
    """The tensions and the forces on their first node of the segments between the nodes r (velocities v)."""
    L_s = _segment_length(line, len(r) - 1)
    return tuple(zip(*(seg(r[i], r[i + 1], v[i], v[i + 1], L_s, line) for i in range(len(r) - 1))))


def line_functions(N: int, I: LineInputs, terms: tuple) -> list[ca.Function]:
    """``line_rhs_N{N}`` and ``line_energy_N{N}`` (module docstring)."""
    seg, node, e_el, e_g = terms
    X, V = ca.SX.sym("nodes", 3, N - 1), ca.SX.sym("node_vel", 3, N - 1)
    ra, va, rb, vb = (ca.SX.sym(n, 3) for n in ("end_a", "end_a_vel", "end_b", "end_b_vel"))
    r = [ra, *ca.horzsplit(X), rb]
    v = [va, *ca.horzsplit(V), vb]
    L_s, w = _segment_length(I.line, N), I.line[TL.LINE_PARAM_NAMES.index("w")]
    T, F = _segments(seg, r, v, I.line)
    # tangent at a node: the mean direction of its two segments (Hall & Goupee 2015), at an end its segment's
    tangent = [_unit(r[1] - r[0])] + [_unit(r[k + 1] - r[k - 1]) for k in range(1, N)] + [_unit(r[N] - r[N - 1])]
    share = [L_s / 2] + [L_s] * (N - 1) + [L_s / 2]
    load = [node(r[k], v[k], tangent[k], share[k], I.line, I.p, I.t, I.env) for k in range(N + 1)]
    acc = [(F[k] - F[k - 1] + load[k]) / (w * L_s) for k in range(1, N)]          # Newton at node k
    F_a, F_b = F[0] + load[0], -F[N - 1] + load[N]
    ins = [X, V, ra, va, rb, vb, I.line, I.p, I.t, I.env]
    names = ["nodes", "node_vel", "end_a", "end_a_vel", "end_b", "end_b_vel", "line", "p", "t", "env"]
    rhs = ca.Function(f"line_rhs_N{N}", ins, [ca.horzcat(*acc), F_a, F_b, ca.vertcat(*T)],
                      names, ["node_acc", "F_end_a", "F_end_b", "T_seg"], {"cse": True})
    K = sum(0.5 * w * L_s * ca.dot(v[k], v[k]) for k in range(1, N))
    U_el = sum(e_el(r[i], r[i + 1], L_s, I.line) for i in range(N))
    U_g = sum(e_g(r[k], L_s, I.line, I.p, I.t, I.env) for k in range(1, N))
    energy = ca.Function(f"line_energy_N{N}", [X, V, ra, rb, I.line, I.p, I.t, I.env], [K, U_el, U_g],
                         ["nodes", "node_vel", "end_a", "end_b", "line", "p", "t", "env"],
                         ["K", "U_elastic", "U_gravity"], {"cse": True})
    return [rhs, energy]


def body_functions() -> list[ca.Function]:
    """``hinges``, ``hinge_forces``, ``f_slack_lumped`` and ``f_slack_lumped_paper`` on the slack state (module
    docstring)."""
    from .generate import Inputs
    I = Inputs(True)
    h, names = TL.reduced_hinges()
    F_b, F_u = ca.SX.sym("F_b", 3), ca.SX.sym("F_u", 3)
    m = {**I.map, **_vec_map(TL.vec("F_b"), F_b), **_vec_map(TL.vec("F_u"), F_u)}
    ins, inames = [I.x, I.p, I.t, I.env], ["x", "p", "t", "env"]
    hinges = ca.Function("hinges", ins, [to_casadi(h[k], m) for k in ("H_b", "v_H_b", "H_u", "v_H_u")],
                         inames, ["H_b", "v_H_b", "H_u", "v_H_u"], {"cse": True})
    forces = ca.Function("hinge_forces", [I.x, F_b, F_u, I.p, I.t, I.env], [to_casadi(h["Q"], m)],
                         ["x", "F_b", "F_u", "p", "t", "env"], ["Q"], {"cse": True})
    return [hinges, forces, slack_lumped(I, "full"), slack_lumped(I, "paper")]


def slack_lumped(I, coupling: str) -> ca.Function:
    """``f_slack_lumped`` (the full coupling) or ``f_slack_lumped_paper`` (the paper's reduced coupling of the
    buoy, ``model.build``): the slack runtime model with the generalized force Q added."""
    from .generate import block_solve
    Q = ca.SX.sym("Q", I.n)
    R = I.cas(reduced_residual(True, coupling)[0]) - Q            # (35) with the line's forces in tau
    A = ca.jacobian(R, I.qdd)
    z = block_solve(A, -ca.substitute(R, I.qdd, ca.SX.zeros(I.n)), I.n)
    return ca.Function("f_slack_lumped" + ("" if coupling == "full" else "_paper"), [I.x, I.u, Q, I.p, I.t, I.env],
                       [ca.vertcat(I.x[I.n:], z)], ["x", "u", "Q", "p", "t", "env"], ["xdot"], {"cse": True})


def _rates(N: int, rhs: ca.Function, hinges: ca.Function, forces: ca.Function, f: ca.Function, uc: ca.MX,
           line: ca.MX, p: ca.MX, env: ca.MX, act: ca.MX):
    """(z, y, t) -> (z_dot, node_acc): the bodies' and motor lag's rates (thrust saturated as step_slack's, in
    [0, u1_max]) with the line's end forces at its state y, and the line's node accelerations."""
    nx, m = hinges.size1_in(0), 3 * (N - 1)
    sat = ca.vertcat(ca.fmin(ca.fmax(uc[0], 0), act[1]), uc[1:])

    def rates(zz, yy, tt):
        x, u_a = zz[:nx], zz[nx:]
        H_b, v_H_b, H_u, v_H_u = hinges(x, p, tt, env)
        acc, F_a, F_b, _ = rhs(ca.reshape(yy[:m], 3, N - 1), ca.reshape(yy[m:], 3, N - 1), H_b, v_H_b, H_u, v_H_u,
                               line, p, tt, env)
        Q = forces(x, F_a, F_b, p, tt, env)                   # end a on the buoy, end b on the UAV
        return ca.vertcat(f(x, u_a, Q, p, tt, env), (sat - u_a) / act[0]), acc
    return rates


def step_function(N: int, rhs: ca.Function, hinges: ca.Function, forces: ca.Function, f: ca.Function) -> ca.Function:
    """``step_lumped_N{N}``: one RK4 step of bodies, motor lag and line together (module docstring)."""
    nx, m = hinges.size1_in(0), 3 * (N - 1)
    # MX: the four stages call the functions of the group (serialized and generated once), not copies
    z, y, uc = ca.MX.sym("z", nx + 4), ca.MX.sym("y", 2 * m), ca.MX.sym("u_c", 4)
    line, p, t, env = ca.MX.sym("line", rhs.size1_in(6)), ca.MX.sym("p", len(S.p)), ca.MX.sym("t"), ca.MX.sym("env", len(S.ENV))
    h, act = ca.MX.sym("h"), ca.MX.sym("act", 2)
    rates = _rates(N, rhs, hinges, forces, f, uc, line, p, env, act)

    def ode(zz, yy, tt):
        z_dot, acc = rates(zz, yy, tt)
        return z_dot, ca.vertcat(yy[m:], ca.reshape(acc, m, 1))

    k1 = ode(z, y, t)
    k2 = ode(z + h / 2 * k1[0], y + h / 2 * k1[1], t + h / 2)
    k3 = ode(z + h / 2 * k2[0], y + h / 2 * k2[1], t + h / 2)
    k4 = ode(z + h * k3[0], y + h * k3[1], t + h)
    z1, y1 = (s + h / 6 * (a + 2 * b + 2 * c + d) for s, a, b, c, d in zip((z, y), k1, k2, k3, k4))
    return ca.Function(f"step_lumped_N{N}", [z, y, uc, line, p, t, env, h, act], [z1, y1],
                       ["z", "y", "u_c", "line", "p", "t", "env", "h", "act"], ["z_next", "y_next"])


def line_substep(N: int, rhs: ca.Function) -> ca.Function:
    """``line_substep_N{N}``: one semi-implicit (symplectic) Euler step of the line alone, its ends moving at
    constant velocity (module docstring)."""
    m = 3 * (N - 1)
    y, t, ends, h = ca.MX.sym("y", 2 * m), ca.MX.sym("t"), ca.MX.sym("ends", 13), ca.MX.sym("h")
    line, p, env = ca.MX.sym("line", rhs.size1_in(6)), ca.MX.sym("p", len(S.p)), ca.MX.sym("env", len(S.ENV))
    H_a, v_a, H_b, v_b, t_e = ends[0:3], ends[3:6], ends[6:9], ends[9:12], ends[12]
    acc = rhs(ca.reshape(y[:m], 3, N - 1), ca.reshape(y[m:], 3, N - 1), H_a + (t - t_e) * v_a, v_a,
              H_b + (t - t_e) * v_b, v_b, line, p, t, env)[0]
    v1 = y[m:] + h * ca.reshape(acc, m, 1)                  # the velocities first, then the positions with them
    return ca.Function(f"line_substep_N{N}", [y, t, ends, line, p, env, h], [ca.vertcat(y[:m] + h * v1, v1)],
                       ["y", "t", "ends", "line", "p", "env", "h"], ["y_next"])


def _block_tridiagonal_solve(K: ca.SX, b: ca.SX, bs: int) -> ca.SX:
    """Solve K v = b for K block tridiagonal in blocks of bs x bs (block LU without pivoting, each pivot
    block by ``ca.solve``): the matrix of the implicit line step, I - h A_v - h^2 A_x, a node coupled to its
    two neighbours only. Refused if K has an entry outside the band."""
    n = K.size1() // bs
    blk = lambda i, j: K[i * bs:(i + 1) * bs, j * bs:(j + 1) * bs]          # noqa: E731
    for i in range(n):
        for j in range(n):
            if abs(i - j) > 1 and blk(i, j).nnz():
                raise ValueError(f"block ({i}, {j}) of the line's implicit step is not zero: not block tridiagonal")
    D, c = [blk(0, 0)], [b[:bs]]
    for i in range(1, n):                  # forward: D_i -= L_i D_(i-1)^-1 U_(i-1), c_i -= L_i D_(i-1)^-1 c_(i-1)
        W = ca.solve(D[-1], ca.horzcat(blk(i - 1, i), c[-1]))
        D.append(blk(i, i) - blk(i, i - 1) @ W[:, :bs])
        c.append(b[i * bs:(i + 1) * bs] - blk(i, i - 1) @ W[:, bs])
    v = [None] * n
    v[-1] = ca.solve(D[-1], c[-1])
    for i in reversed(range(n - 1)):
        v[i] = ca.solve(D[i], c[i] - blk(i, i + 1) @ v[i + 1])
    return ca.vertcat(*v)


NEWTON = 3      # Newton iterations of the implicit line step (a segment snapping taut takes two, one more refines)


def line_substep_implicit(N: int, rhs: ca.Function, seg: ca.Function) -> ca.Function:
    """``line_substep_implicit_N{N}``: one backward Euler step of the line alone (module docstring), its ends at
    t + h: v1 = v + h a(x + h v1, v1, t + h), solved for v1 by NEWTON Newton iterations from v1 = v, each with
    the Jacobians (AD) of the acceleration's stiff part, the segments' tension (EA, BA); weight, buoyancy and drag
    are in the residual, not in its Jacobian (drag's |v| v has no AD derivative at v = 0, where the nodes start).
    Each iteration solves (I - h A_v - h^2 A_x) dv = -G, G = v1 - v - h a. Stable at any h on the line's axial
    modes, so its stiffness and a heavy internal damping (BA) do not bound the step; first order."""
    m = 3 * (N - 1)
    y, t, ends, h = ca.SX.sym("y", 2 * m), ca.SX.sym("t"), ca.SX.sym("ends", 13), ca.SX.sym("h")
    line, p, env = ca.SX.sym("line", rhs.size1_in(6)), ca.SX.sym("p", len(S.p)), ca.SX.sym("env", len(S.ENV))
    v_a, v_b, t1 = ends[3:6], ends[9:12], t + h
    H_a, H_b = ends[0:3] + (t1 - ends[12]) * v_a, ends[6:9] + (t1 - ends[12]) * v_b
    xs, vs = ca.SX.sym("xs", m), ca.SX.sym("vs", m)             # the point of an iteration's linearisation
    X, V = ca.reshape(xs, 3, N - 1), ca.reshape(vs, 3, N - 1)
    a = ca.reshape(rhs(X, V, H_a, v_a, H_b, v_b, line, p, t1, env)[0], m, 1)
    _, F = _segments(seg, [H_a, *ca.horzsplit(X), H_b], [v_a, *ca.horzsplit(V), v_b], line)
    m_node = line[TL.LINE_PARAM_NAMES.index("w")] * _segment_length(line, N)
    a_tension = ca.vertcat(*((F[k] - F[k - 1]) / m_node for k in range(1, N)))      # Newton at the nodes, tension only
    lin = ca.Function("lin", [xs, vs, ends, line, p, env, t, h],
                      [a, ca.SX.eye(m) - h * ca.jacobian(a_tension, vs) - h * h * ca.jacobian(a_tension, xs)])
    x, v = y[:m], y[m:]
    v1 = v
    for _ in range(NEWTON):
        a1, J = lin(x + h * v1, v1, ends, line, p, env, t, h)
        v1 = v1 - _block_tridiagonal_solve(J, v1 - v - h * a1, 3)
    return ca.Function(f"line_substep_implicit_N{N}", [y, t, ends, line, p, env, h], [ca.vertcat(x + h * v1, v1)],
                       ["y", "t", "ends", "line", "p", "env", "h"], ["y_next"], {"cse": True})


def body_step(N: int, rhs: ca.Function, hinges: ca.Function, forces: ca.Function, f: ca.Function,
              suffix: str = "") -> ca.Function:
    """``body_step_lumped{suffix}_N{N}`` (the bodies of ``f``): one RK4 step of the bodies and the motor lag,
    the line's interior state given at the step's start, middle and end (module docstring)."""
    nx, m = hinges.size1_in(0), 3 * (N - 1)
    z, uc = ca.MX.sym("z", nx + 4), ca.MX.sym("u_c", 4)
    ys = [ca.MX.sym(n, 2 * m) for n in ("y0", "y1", "y2")]
    line, p, t, env = ca.MX.sym("line", rhs.size1_in(6)), ca.MX.sym("p", len(S.p)), ca.MX.sym("t"), ca.MX.sym("env", len(S.ENV))
    h, act = ca.MX.sym("h"), ca.MX.sym("act", 2)
    rates = _rates(N, rhs, hinges, forces, f, uc, line, p, env, act)

    def ode(zz, yy, tt):
        return rates(zz, yy, tt)[0]

    k1 = ode(z, ys[0], t)
    k2 = ode(z + h / 2 * k1, ys[1], t + h / 2)
    k3 = ode(z + h / 2 * k2, ys[1], t + h / 2)
    k4 = ode(z + h * k3, ys[2], t + h)
    return ca.Function(f"body_step_lumped{suffix}_N{N}", [z, *ys, uc, line, p, t, env, h, act],
                       [z + h / 6 * (k1 + 2 * k2 + 2 * k3 + k4)],
                       ["z", "y0", "y1", "y2", "u_c", "line", "p", "t", "env", "h", "act"], ["z_next"])


def functions() -> tuple[list[ca.Function], list[ca.Function]]:
    """Every function of the group, in a fixed order, and the graphs written as NAME.casadi only: the implicit
    line steps, which a plant specializes into its own loop (their C, 66 000 instructions, would triple the
    group's compile for calls from Python that nothing makes)."""
    I = LineInputs()
    terms = segment_and_node(I)
    hinges, forces, f, f_paper = body_functions()
    out = [hinges, forces, f]
    steps, graphs = [], []
    for N in SIZES:
        rhs, energy = line_functions(N, I, terms)
        out += [rhs, energy]
        if N in STEP_SIZES:
            out.append(step_function(N, rhs, hinges, forces, f))
            graphs.append(line_substep_implicit(N, rhs, terms[0]))
            steps += [line_substep(N, rhs), body_step(N, rhs, hinges, forces, f),
                      body_step(N, rhs, hinges, forces, f_paper, "_paper")]
    return out + [f_paper] + steps, graphs


def manifest(funcs: list[ca.Function], graphs: list[ca.Function]) -> dict:
    """The group's manifest: its functions and graphs, the line's sizes and parameters, the state layouts."""
    # -O1: its 770 kB of straight-line code compile in 5.4 s instead of 8.7 s at -O3; a run calls only ``hinges``
    # from it (the closed loop inlines the graphs)
    return {"groups": {GROUP: [f.name() for f in funcs]}, "opt": {GROUP: "-O1"}, "graphs": [f.name() for f in graphs],
            "sizes": list(SIZES), "default_n": DEFAULT_N,
            "line_params": list(TL.LINE_PARAM_NAMES), "ends": {"a": "buoy hinge", "b": "UAV hinge"},
            "state_slack": [*RED, "r", *(n + "_d" for n in RED), "r_d"],
            "step_lumped": [f"step_lumped_N{N}" for N in STEP_SIZES], "step_sizes": list(STEP_SIZES)}
