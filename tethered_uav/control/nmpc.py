"""A nonlinear model-predictive controller for the taut towing phase (beyond the paper).

The optimal control problem (``OCP``) is built on the generated model only: its prediction
is the plant's own step (``step_taut``: RK4 of the generated ``f_taut`` with the motor lag of
Section 4.1) taken ``substeps`` times per shooting interval, the tension T of (30) is
``f_taut``'s second output and the immersed volume of (32) and the no-hanging bound of (31)
come from the generated ``aux``. Multiple shooting on N intervals of the horizon; the state is
the taut state (18) and the actuators (4), the decision per interval the commands u_c and the
slacks of the soft constraints

    T >= T_min (30),  T <= (1 - hang_margin) T_hang (31),  Upsilon_im >= immersion_min m_b / rho_w (32),
    |phi_u|, |theta_u| <= tilt_max,

with hard bounds on thrust (0 <= u1 <= u1_max) and torques.
The cost is least squares on surge u_b and azimuth varphi tracking, UAV altitude, UAV yaw
psi_u = varphi_bar (47), the rates, and the command's distance from the actuators' state; with a
world-frame path, on the predicted buoy's signed distance to the path's line at each node and its
speed along it (path following in the OCP, MODEL.md "Paths").

Real-time iteration (``RTI``): one Gauss-Newton QP per control period, linearised at the
previous solution shifted by one period, the measured state embedded as the initial value
(Diehl's RTI, as acados does). The QP's matrices come from CasADi AD of the model, compiled to
C; the QP solver is one that CasADi ships (``QP_SOLVERS``). ``reference_solve`` solves the same
problem to convergence with IPOPT (exact Hessian), the reference for the RTI.
"""
from __future__ import annotations

import time
from dataclasses import dataclass, field, fields

import casadi as ca
import numpy as np

from ..model.compiled import FastFunction, compile_function

QP_SOLVERS = ("qpoases", "daqp", "proxqp", "osqp", "qrqp")
#: the soft constraints' rows h >= 0, all relaxed by the interval's one slack (an exact L1 penalty)
SOFT = ("T_min", "T_hang", "immersion", "tilt", "tilt", "tilt", "tilt")
#: stage residual rows of the least-squares cost, each with its weight in ``Weights``
RESIDUALS = ("u_b", "varphi", "z_u", "psi_u", "position", "cross_track", "along", "rates", "tilt", "du", "torque")
#: reference rows per node: u_b_bar, varphi_bar, z_u_bar, a path point (x, y) and the path's unit
#: direction (c_x, c_y) there (zero without a path)
REFS = ("u_b", "varphi", "z_u", "x", "y", "c_x", "c_y")
NR = len(REFS)


@dataclass(frozen=True)
class Weights:
    """Least-squares weights (1 / acceptable deviation) of ``RESIDUALS``."""
    u_b: float = 3.0            # 1/(m/s) (10 lost E7's tether on its first crest after the hand-over)
    varphi: float = 5.0         # 1/rad
    z_u: float = 1.0            # 1/m
    psi_u: float = 2.0          # 1/rad
    position: float = 0.0       # 1/m, buoy position against a path's point (path following only)
    cross_track: float = 0.0    # 1/m, the buoy's signed distance to the path's line at the node (off: 0)
    along: float = 0.0          # 1/(m/s), the buoy's velocity along the path's direction less u_b_bar (off: 0)
    rates: float = 0.5          # 1/(rad/s) on alpha_d, varphi_d, the UAV's and the buoy's yaw rates
    tilt: float = 0.5           # 1/rad on phi_u, theta_u
    du: float = 0.05            # 1/N (or 1/(N m)) on u_c - u_a, the command's step from the actuators
    torque: float = 0.05        # 1/(N m) on u2, u3, u4
    terminal: float = 3.0       # factor on the last node's state residuals
    slack: float = 100.0        # on each slack, linear and quadratic (an exact penalty)

    def __post_init__(self):
        for f in fields(self):
            v = getattr(self, f.name)
            if not (isinstance(v, (int, float)) and np.isfinite(v) and v >= 0):
                raise ValueError(f"nmpc.weights.{f.name} = {v!r} must be a finite number >= 0")


@dataclass(frozen=True)
class Settings:
    """The OCP and its solution; every field is recorded in the results JSON."""
    horizon: float = 2.0            # s
    N: int = 10                     # shooting intervals
    substeps: int = 2               # plant RK4 steps (step_taut) per interval
    qp_solver: str = "daqp"
    T_min: float = 5.0              # N, (30) with a margin
    hang_margin: float = 0.1        # share of T_hang kept free, (31)
    immersion_min: float = 0.2      # share of the floating volume m_b / rho_w, (32)
    tilt_max: float = np.pi / 4     # rad, |phi_u|, |theta_u| (the DSVCS's phi_max)
    tilt_margin: float = 0.0        # rad kept free under tilt_max by the OCP's tilt rows (0: off, the rows at
                                    # tilt_max; a run's results are checked against tilt_max)
    torque_max: tuple = (10.0, 10.0, 5.0)   # N m, |u2|, |u3|, |u4|
    wave_preview: bool = True       # predict with the scenario's waves (False: calm water)
    handover_iterations: int = 8    # full Gauss-Newton iterations at each hand-over
    iterations: int = 1             # Gauss-Newton QPs per control period (1: the RTI)
    warmup: float = 2.0             # s of taut tether with the DSVCS's velocity law engaged, the RTI
                                    # iterating in the shadow, before the hand-over
    cross_track_scale: float = 0.0  # m: the cross-track residual e / sqrt(1 + (e / scale)^2), bounded
                                    # by the scale far from the path (0: off, the residual e itself)
    cross_track_tau: float = 0.0    # s: the cross-track residual is e + tau de/dt (the error decaying at
                                    # the rate 1/tau within the horizon; 0: off, e alone)
    course_preview: bool = False    # on a path: varphi_bar at node k is the guidance's course turned by the
                                    # path's turn between the buoy's point and node k's (False: held)
    immersion_slack: float = 0.0    # > 0: the immersion row (32) as a share of the floating volume m_b / rho_w
                                    # with a slack of its own, this its weight (linear and quadratic; 0: off,
                                    # the row in m^3 sharing the interval's one slack, weight ``slack``)
    z_u_offset: float = 0.0         # m added to the DSVCS's altitude reference z_u_bar in the NMPC's z_u row (< 0: the
                                    # UAV lower, the tether flatter; 0: off, the DSVCS's reference)
    z_u_offset_ramp: float = 0.0    # s: the offset enters through a smoothstep over this time from the NMPC's first
                                    # hand-over (0: off, the whole offset from the shadow's first period on)
    levenberg: float = 1e-4         # added to the QP Hessian's diagonal (moves the steps, not the fixed point)
    weights: Weights = Weights()

    def __post_init__(self):
        if isinstance(self.weights, dict):                  # a scenario's [nmpc.weights] table
            object.__setattr__(self, "weights", Weights(**self.weights))
        if self.qp_solver not in QP_SOLVERS:
            raise ValueError(f"nmpc.qp_solver {self.qp_solver!r} is unknown (known: {', '.join(QP_SOLVERS)})")
        for name, ok in (("horizon", self.horizon > 0), ("N", self.N >= 2), ("substeps", self.substeps >= 1),
                         ("warmup", self.warmup >= 0), ("cross_track_scale", self.cross_track_scale >= 0),
                         ("cross_track_tau", self.cross_track_tau >= 0), ("immersion_slack", self.immersion_slack >= 0),
                         ("tilt_margin", 0 <= self.tilt_margin < self.tilt_max),
                         ("z_u_offset_ramp", self.z_u_offset_ramp >= 0),
                         ("handover_iterations", self.handover_iterations >= 1), ("iterations", self.iterations >= 1),
                         ("T_min", self.T_min >= 0), ("hang_margin", 0 <= self.hang_margin < 1),
                         ("immersion_min", 0 <= self.immersion_min <= 1), ("tilt_max", 0 < self.tilt_max < np.pi / 2),
                         ("torque_max", len(self.torque_max) == 3 and all(v > 0 for v in self.torque_max)),
                         ("levenberg", self.levenberg >= 0)):
            if not ok:
                raise ValueError(f"nmpc.{name} = {getattr(self, name)!r} is out of range")

    def record(self) -> dict:
        out = {f.name: getattr(self, f.name) for f in fields(self) if f.name != "weights"}
        out["weights"] = {f.name: getattr(self.weights, f.name) for f in fields(self.weights)}
        return {k: (list(v) if isinstance(v, tuple) else v) for k, v in out.items()}


class OCP:
    """The multiple-shooting problem for one plant: w = [x_0, v_0, ..., x_{N-1}, v_{N-1}, x_N],
    v_k = [u_c, slacks]; parameters P = [x_hat, t0, refs (3 x (N+1)), q = [p, env, act]]."""

    def __init__(self, plant, settings: Settings = Settings()):
        self.plant, self.s = plant, settings
        model = plant.model
        self.names = list(model.manifest["state_taut"])
        slack_names = list(model.manifest["state_slack"])
        self.taut_idx = [slack_names.index(n) for n in self.names]
        self.nx, self.nu, self.nh = len(self.names) + 4, 4, len(SOFT)
        self.ns = 2 if settings.immersion_slack > 0 else 1
        # which slack relaxes each soft row (S[i, j] = 1: row i relaxed by slack j) and each slack's weight
        self.S = np.zeros((self.nh, self.ns))
        self.S[:, 0] = 1.0
        if self.ns == 2:
            self.S[SOFT.index("immersion")] = [0.0, 1.0]
        self.slack_w = np.array([settings.weights.slack, settings.immersion_slack][:self.ns])
        self.nv = self.nu + self.ns
        self.h = settings.horizon / settings.N
        self._step = model.casadi("step_taut" + plant.suffix)
        # the plant's switches and absent wave components built in (``Model.specialized``: the generated functions'
        # values, half their instructions), not the BEM values a plant integrates with (``hydro_params``): the OCP's
        # model reads them from p
        self.folded = {k: v for k, v in plant.fixed if k not in plant.hydro_params}
        self._f = model.specialized("f_taut" + plant.suffix, self.folded)
        self._aux = model.specialized("aux", self.folded)
        self.nq = len(plant.p) + len(plant.env_at(0.0)) + len(plant.act)
        self.rk4, self.node = self._rk4(), self._node()
        self.stage = self._stage()
        self._build()

    # --- one shooting interval --------------------------------------------------------------
    def _embed(self, x, p):
        """The plant's state z = [slack-layout state with r = l, u_a] of a taut-layout x."""
        pl = self.plant
        names = list(pl.model.manifest["state_slack"])
        full = ca.SX.zeros(len(names))
        full[self.taut_idx] = x[:-4]
        full[names.index("r")] = p[list(pl.model.manifest["params"]).index("l")]
        return full, ca.vertcat(full, x[-4:])

    def _taut_part(self, z):
        """The taut-layout x of a plant state (or rate) z = [slack-layout state, u_a]: ``_embed`` undone."""
        nxs = len(self.plant.model.manifest["state_slack"])
        return ca.vertcat(z[:nxs][self.taut_idx], z[nxs:])

    def _split_q(self, q):
        n_p, n_e = len(self.plant.p), len(self.plant.env_at(0.0))
        return q[:n_p], q[n_p:n_p + n_e], q[n_p + n_e:]

    def _rk4(self) -> ca.Function:
        """(x, u, t, q) -> (x_next, A = dx_next/dx, B = dx_next/du): one plant step (``step_taut``,
        RK4 of (45) with the motor lag of Section 4.1) of h / substeps, and its Jacobians by AD."""
        x, u, t, q = ca.SX.sym("x", self.nx), ca.SX.sym("u", self.nu), ca.SX.sym("t"), ca.SX.sym("q", self.nq)
        p, env, act = self._split_q(q)
        x_next = self._taut_part(self._step(self._embed(x, p)[1], u, p, t, env, self.h / self.s.substeps, act)[0])
        return ca.Function("nmpc_rk4", [x, u, t, q], [x_next, ca.jacobian(x_next, x),
                                                       ca.jacobian(x_next, u)])

    def rk4_stages(self) -> ca.Function:
        """``rk4`` built for compiling: the four RK4 stages call the generated z-rate (``rate_taut``, the one
        that ``step_taut`` integrates: (45) with the motor lag of Section 4.1) and its Jacobian in (x, u) by SX
        AD as one subroutine (``nmpc_rate_jac``); the step's Jacobians follow by the chain rule through the
        stages, D_i = J_i [dx_i / d(x, u); du / d(x, u)] with dx_i = dx + c_i h D_(i-1). Same values as ``rk4``
        (test). Measured against AD of the whole MX step through the rate: 5.6 s of gcc at -O1 against 20 s at
        -O3, and 17-27 % faster per call (with the generic rate, before the specialization below)."""
        nx, nu = self.nx, self.nu
        xs, us, ts, qs = ca.SX.sym("x", nx), ca.SX.sym("u", nu), ca.SX.sym("t"), ca.SX.sym("q", self.nq)
        p, env, act = self._split_q(qs)
        # specialized (1,084 instructions instead of 1,944): E5's stage compiles in 2.2 s instead of 5.4 s and runs in
        # 29 us instead of 44
        rate = self.plant.model.specialized("rate_taut" + self.plant.suffix, self.folded)
        z_dot = self._taut_part(rate(self._embed(xs, p)[1], us, p, ts, env, act)[0])
        rate_jac = ca.Function("nmpc_rate_jac", [xs, us, ts, qs], [z_dot, ca.jacobian(z_dot, ca.vertcat(xs, us))],
                               {"cse": True})
        x, u, t, q = ca.MX.sym("x", nx), ca.MX.sym("u", nu), ca.MX.sym("t"), ca.MX.sym("q", self.nq)
        h, I = self.h / self.s.substeps, ca.DM.eye(nx + nu)
        dx, du = I[:nx, :], I[nx:, :]                   # dx / d(x, u) and du / d(x, u) at the step's start
        k, D = [], []
        for c in (0.0, h / 2, h / 2, h):
            ki, Ji = rate_jac(x + c * k[-1] if k else x, u, t + c, q)
            D.append(Ji @ ca.vertcat(dx + c * D[-1] if D else dx, du))
            k.append(ki)
        x_next = x + h / 6 * (k[0] + 2 * k[1] + 2 * k[2] + k[3])
        J = dx + h / 6 * (D[0] + 2 * D[1] + 2 * D[2] + D[3])
        return ca.Function("nmpc_rk4_stages", [x, u, t, q], [x_next, J[:, :nx], J[:, nx:]])

    def _node(self) -> ca.Function:
        """(x, v, t, ref, q) -> (h, y): a node's soft-constraint residuals h (>= 0 when satisfied,
        the slack added) and its cost residual y."""
        s, pl = self.s, self.plant
        x, v, t = ca.SX.sym("x", self.nx), ca.SX.sym("v", self.nv), ca.SX.sym("t")
        ref, q = ca.SX.sym("ref", NR), ca.SX.sym("q", self.nq)
        p, env, act = self._split_q(q)
        full = self._embed(x, p)[0]
        params = list(pl.model.manifest["params"])
        u, slack = v[:self.nu], v[self.nu:]
        T = self._f(x[:-4], x[-4:], p, t, env)[1]                                  # (30)'s T
        a = dict(zip(self._aux.name_out(), self._aux(full, p, t, env)))
        v_float = p[params.index("m_b")] / p[params.index("rho_w")]
        im = a["Upsilon_im"] - s.immersion_min * v_float
        if s.immersion_slack > 0:
            im = im / v_float                                                      # a share of v_float
        st = dict(zip(self.names, ca.vertsplit(x[:-4])))
        tilt = s.tilt_max - s.tilt_margin
        h = ca.DM(self.S) @ slack + ca.vertcat(T - s.T_min,                         # (30)
                               (1 - s.hang_margin) * a["T_hang"] - T,              # (31)
                               im,                                                 # (32)
                               tilt - st["phi_u"], tilt + st["phi_u"], tilt - st["theta_u"], tilt + st["theta_u"])
        W = s.weights
        e = ref[5] * (st["y_b"] - ref[4]) - ref[6] * (st["x_b"] - ref[3])      # signed, left positive
        if s.cross_track_scale > 0:
            e = e / ca.sqrt(1 + (e / s.cross_track_scale) ** 2)
        e = e + s.cross_track_tau * (ref[5] * st["y_b_d"] - ref[6] * st["x_b_d"])
        y = ca.vertcat(W.u_b * (a["uv_b"][0] - ref[0]), W.varphi * (st["varphi"] - ref[1]),
                       W.z_u * (a["r_u"][2] - ref[2]), W.psi_u * (st["psi_u"] - ref[1]),
                       W.position * (st["x_b"] - ref[3]), W.position * (st["y_b"] - ref[4]),
                       W.cross_track * e,
                       W.along * (ref[5] * st["x_b_d"] + ref[6] * st["y_b_d"] - ref[0]),
                       W.rates * ca.vertcat(st["alpha_d"], st["varphi_d"], st["phi_u_d"], st["theta_u_d"],
                                            st["psi_u_d"], st["psi_b_d"]),
                       W.tilt * ca.vertcat(st["phi_u"], st["theta_u"]),
                       W.du * (u - x[-4:]), W.torque * u[1:])
        return ca.Function("nmpc_node", [x, v, t, ref, q], [h, y])

    def _stage(self) -> ca.Function:
        """(x, v, t, ref, q) -> (x_next, h, y): the interval's end state (``substeps`` plant steps
        with the command held), and the node's h and y (``_node``)."""
        x, v, t = ca.SX.sym("x", self.nx), ca.SX.sym("v", self.nv), ca.SX.sym("t")
        ref, q = ca.SX.sym("ref", NR), ca.SX.sym("q", self.nq)
        z, hs = x, self.h / self.s.substeps
        for j in range(self.s.substeps):
            z = self.rk4(z, v[:self.nu], t + j * hs, q)[0]
        h, y = self.node(x, v, t, ref, q)
        return ca.Function("nmpc_stage", [x, v, t, ref, q], [z, h, y], ["x", "v", "t", "ref", "q"],
                           ["x_next", "h", "y"])

    def node_jac(self) -> ca.Function:
        """(x, v, t, ref, q) -> ([h; y], d[h; y]/dx, d[h; y]/dv): ``node`` and its Jacobians by AD."""
        nx, nv = self.nx, self.nv
        xs, vs, ts, rs, qs = ca.SX.sym("x", nx), ca.SX.sym("v", nv), ca.SX.sym("t"), ca.SX.sym("r", NR), ca.SX.sym("q", self.nq)
        hy = ca.vertcat(*self.node(xs, vs, ts, rs, qs))
        return ca.Function("nmpc_node_jac", [xs, vs, ts, rs, qs], [hy, ca.jacobian(hy, xs), ca.jacobian(hy, vs)])

    def preparation(self, rk4: ca.Function | None = None, node_jac: ca.Function | None = None) -> ca.Function:
        """The RTI's whole preparation as one function, (w, x_hat, t0, refs, q) ->
        (H, g, A, lba, M, m, h_soft): the Gauss-Newton QP at w condensed onto the decisions dV
        (dx_k = M_k dV + m_k from the linearised continuity, gaps included; the rows A dV >= lba
        the linearised soft constraints) and the soft residuals h without their slacks. The
        stage Jacobians are AD of ``rk4`` and ``node`` (``node_jac``), called, not inlined: given
        compiled (``RTI``), the rest is a few hundred dense products."""
        o, s = self, self.s
        nx, nv, nu, N, nh = o.nx, o.nv, o.nu, s.N, o.nh
        rk4, node_jac = rk4 or self.rk4, node_jac or self.node_jac()
        n = N * nv
        w, x_hat, t0 = ca.MX.sym("w", o.nw), ca.MX.sym("x_hat", nx), ca.MX.sym("t0")
        refs, q = ca.MX.sym("refs", NR, N + 1), ca.MX.sym("q", o.nq)
        X = [w[k * o.nz:k * o.nz + nx] for k in range(N + 1)]
        V = [w[k * o.nz + nx:(k + 1) * o.nz] for k in range(N)]
        W = s.weights
        hs = o.h / s.substeps
        Mk, mk = ca.MX(nx, 0), x_hat - X[0]
        H, g, A, lba, Ms, ms, hsoft = ca.MX(n, n), ca.MX(n, 1), [], [], [], [mk], []
        for k in range(N + 1):
            c = k * nv
            Ms.append(ca.horzcat(Mk, ca.MX(nx, n - c)))
            last = k == N
            out, Jx, Jv = node_jac(X[k], ca.MX.zeros(nv) if last else V[k], t0 + k * o.h, refs[:, k], q)
            if last:
                Jy, y = W.terminal * Jx[nh:nh + o.ny_N, :], W.terminal * out[nh:nh + o.ny_N]
                R, r = Jy @ Mk, y + Jy @ mk
                H += ca.diagcat(R.T @ R, ca.MX(n - c, n - c))
                g += ca.vertcat(R.T @ r, ca.MX(n - c, 1))
                break
            R, r = ca.horzcat(Jx[nh:, :] @ Mk, Jv[nh:, :]), out[nh:] + Jx[nh:, :] @ mk
            pad = n - c - nv
            H += ca.diagcat(R.T @ R, ca.MX(pad, pad))
            g += ca.vertcat(R.T @ r, ca.MX(pad, 1))
            A.append(ca.horzcat(Jx[:nh, :] @ Mk, Jv[:nh, :], ca.MX(nh, pad)))
            lba.append(-out[:nh] - Jx[:nh, :] @ mk)
            hsoft.append(out[:nh] - ca.DM(o.S) @ V[k][nu:])
            z, Fx, Fu = X[k], ca.MX.eye(nx), ca.MX(nx, nu)
            for j in range(s.substeps):                 # the chain rule through the plant steps
                z, Aj, Bj = rk4(z, V[k][:nu], t0 + k * o.h + j * hs, q)
                Fx, Fu = Aj @ Fx, Aj @ Fu + Bj
            Mk = ca.horzcat(Fx @ Mk, Fu, ca.MX(nx, nv - nu))
            mk = Fx @ mk + z - X[k + 1]
            ms.append(mk)
        si = np.zeros(n)
        si[(np.arange(N)[:, None] * nv + nu + np.arange(o.ns)).ravel()] = np.tile(o.slack_w, N)   # the slacks
        H = ca.densify(H + ca.diag(si + s.levenberg))
        g = ca.densify(g + si * (1.0 + ca.vertcat(*V)))
        return ca.Function("nmpc_preparation", [w, x_hat, t0, refs, q],
                           [H, g, ca.densify(ca.vertcat(*A)), ca.densify(ca.vertcat(*lba)),
                            ca.densify(ca.vertcat(*Ms)), ca.densify(ca.vertcat(*ms)),
                            ca.densify(ca.vertcat(*hsoft))],
                           ["w", "x_hat", "t0", "refs", "q"], ["H", "g", "A", "lba", "M", "m", "h_soft"])

    # --- the whole problem ------------------------------------------------------------------
    def _build(self) -> None:
        nx, nv, N = self.nx, self.nv, self.s.N
        self.nz = nx + nv
        self.nw = N * self.nz + nx
        self.ny = self.stage.size1_out(2)
        self.ny_N = self.ny - (2 * self.nu - 1)                 # the state rows of y, at the last node
        # per stage: the continuity rows, then the soft inequalities h >= 0 (HPIPM's layout; the
        # initial value x_0 = x_hat is a bound)
        self.ng = N * (nx + self.nh)
        self.lbg, self.ubg = np.zeros(self.ng), np.zeros(self.ng)
        for k in range(N):
            i = k * (nx + self.nh) + nx
            self.ubg[i:i + self.nh] = np.inf
        self.lbw, self.ubw = self._bounds()

    def nlp(self) -> dict:
        """The problem as CasADi expressions: {x: w, p: P, f, g} with g in [lbg, ubg]."""
        s, nx, nv, N = self.s, self.nx, self.nv, self.s.N
        w, P = ca.MX.sym("w", self.nw), ca.MX.sym("P", self.nP)
        t0 = P[nx]                      # P[:nx], x_hat, enters as the bounds of x_0 (``fixed``)
        refs = ca.reshape(P[nx + 1:nx + 1 + NR * (N + 1)], NR, N + 1)
        q = P[nx + 1 + NR * (N + 1):]
        X = [w[k * self.nz:k * self.nz + nx] for k in range(N + 1)]
        V = [w[k * self.nz + nx:(k + 1) * self.nz] for k in range(N)]
        g, f = [], 0
        for k in range(N):
            x_next, h, y = self.stage(X[k], V[k], t0 + k * self.h, refs[:, k], q)
            g += [x_next - X[k + 1], h]
            f = f + 0.5 * ca.sumsqr(y) + self._slack_cost(V[k][self.nu:])
        y_N = self.stage(X[N], ca.DM.zeros(nv), t0 + N * self.h, refs[:, N], q)[2]
        f = f + 0.5 * ca.sumsqr(s.weights.terminal * y_N[:self.ny_N])
        return {"x": w, "p": P, "f": f, "g": ca.vertcat(*g)}

    def fixed(self, x_hat: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """The bounds on w with x_0 = x_hat (the initial-value embedding)."""
        lb, ub = self.lbw.copy(), self.ubw.copy()
        lb[:self.nx] = ub[:self.nx] = x_hat
        return lb, ub

    def _slack_cost(self, sl):
        """An exact penalty on the slacks: linear and quadratic, both with the slack's weight (``slack``;
        the immersion's own ``immersion_slack``)."""
        w = ca.DM(self.slack_w)
        return ca.dot(w, sl) + 0.5 * ca.dot(w, sl ** 2)

    @property
    def nP(self) -> int:
        return self.nx + 1 + NR * (self.s.N + 1) + self.nq

    def _bounds(self) -> tuple[np.ndarray, np.ndarray]:
        s, nx, nv = self.s, self.nx, self.nv
        lb, ub = np.full(self.nw, -np.inf), np.full(self.nw, np.inf)
        umax = np.array([self.plant.act[1], *s.torque_max])
        umin = np.array([0.0, *(-np.asarray(s.torque_max))])
        for k in range(s.N + 1):
            o = k * (nx + nv)
            if k < s.N:
                lb[o + nx:o + nx + self.nu], ub[o + nx:o + nx + self.nu] = umin, umax
                lb[o + nx + self.nu:o + nx + nv] = 0.0
        return lb, ub

    def parameters(self, x_hat: np.ndarray, t0: float, refs: np.ndarray, q: np.ndarray) -> np.ndarray:
        return np.concatenate([x_hat, [t0], full_refs(refs).ravel(order="F"), q])

    def split(self, w: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """(X (N+1, nx), V (N, nv)) of a decision vector."""
        nx, nv, N = self.nx, self.nv, self.s.N
        body = w[:N * (nx + nv)].reshape(N, nx + nv)
        return np.vstack([body[:, :nx], w[-nx:]]), body[:, nx:]

    def join(self, X: np.ndarray, V: np.ndarray) -> np.ndarray:
        return np.concatenate([np.hstack([X[:-1], V]).ravel(), X[-1]])

    def guess(self, x0: np.ndarray, u: np.ndarray) -> np.ndarray:
        """A cold start: every node at x0, every command u, the slacks zero (multiple shooting
        closes the gaps in the first iterations)."""
        X, V = np.tile(np.asarray(x0, float), (self.s.N + 1, 1)), np.zeros((self.s.N, self.nv))
        V[:, :self.nu] = u
        return self.join(X, V)

    def nlp_solver(self, options: dict | None = None) -> ca.Function:
        """IPOPT on the same problem (exact Hessian), the full-convergence reference."""
        opts = {"ipopt.print_level": 0, "print_time": False, "ipopt.tol": 1e-10, "ipopt.max_iter": 500,
                "ipopt.sb": "yes", **(options or {})}
        return ca.nlpsol("nmpc_ipopt", "ipopt", self.nlp(), opts)


def full_refs(refs: np.ndarray) -> np.ndarray:
    """The references (NR, N + 1), the rows a caller leaves out (no path) zero."""
    r = np.asarray(refs, float)
    return np.vstack([r, np.zeros((NR - len(r), r.shape[1]))]) if len(r) < NR else r


@dataclass
class Stats:
    """Per-period solver statistics of an RTI controller."""
    t: list = field(default_factory=list)
    solve_ms: list = field(default_factory=list)        # QP matrices + QP solve, wall time
    cpu_ms: list = field(default_factory=list)          # the same, this process's CPU time (less the load)
    qp_ms: list = field(default_factory=list)           # the QP solver alone
    iterations: list = field(default_factory=list)      # QP iterations (summed over a hand-over's)
    success: list = field(default_factory=list)
    active: list = field(default_factory=list)          # ACTIVITY: at or beyond the bound anywhere on the horizon
    failures: dict = field(default_factory=dict)        # why QPs failed: status -> count


class RTI:
    """The real-time iteration on an ``OCP``: ``step(x_hat, t0, refs, q)`` -> u_c for one period.

    The whole preparation (stage Jacobians and the condensing of the Gauss-Newton QP onto the
    decisions dV, the states following from the linearised continuity, gaps included) is one
    compiled function (``OCP.preparation``); the QP, dense and small (N (4 + 1) variables), is
    solved by ``qp_solver``."""

    def __init__(self, ocp: OCP, dt: float, cache_dir=None):
        self.ocp, self.dt = ocp, dt
        # the stage functions compiled (the plant step's, shared by every OCP of the plant and step), the
        # condensing around them in CasADi's virtual machine: compiled too, it took 40 s of gcc and ran slower
        rk4 = compile_function(ocp.rk4_stages(), cache_dir, opt="-O1")
        self.prep = FastFunction(ocp.preparation(rk4, compile_function(ocp.node_jac(), cache_dir, opt="-O1")))
        self.n_rows = ocp.s.N * ocp.nh
        self._uba = np.full(self.n_rows, np.inf)
        self._lbv = np.tile(ocp.lbw[ocp.nx:ocp.nz], ocp.s.N)
        self._ubv = np.tile(ocp.ubw[ocp.nx:ocp.nz], ocp.s.N)
        self._new_qp()
        self.tilt = [ocp.names.index("phi_u"), ocp.names.index("theta_u")]
        self.w: np.ndarray | None = None
        self.stats = Stats()

    def _new_qp(self) -> None:
        """A fresh QP solver (qpOASES keeps a failed QP's working set: it starts anew after one)."""
        n = self.ocp.s.N * self.ocp.nv
        self.qp = ca.conic("nmpc_qp", self.ocp.s.qp_solver, {"h": ca.Sparsity.dense(n, n),
                                                              "a": ca.Sparsity.dense(self.n_rows, n)},
                           QP_OPTIONS[self.ocp.s.qp_solver])
        self._qp = FastFunction(self.qp)            # on buffers: a dict call converted every matrix to a DM
        self._qp_in = [self._qp.inputs[self.qp.index_in(k)] for k in ("h", "g", "a", "lba", "uba", "lbx", "ubx")]
        self._qp_x = self._qp.outputs[self.qp.index_out("x")]

    def shift(self) -> None:
        """The previous solution advanced by one control period (linear interpolation between
        the nodes; the last node and control held)."""
        X, V = self.ocp.split(self.w)
        b = min(self.dt / self.ocp.h, 1.0)
        X[:-1] += b * (X[1:] - X[:-1])
        V[:-1] += b * (V[1:] - V[:-1])
        self.w = self.ocp.join(X, V)

    def linearise(self, x_hat: np.ndarray, t0: float, refs: np.ndarray, q: np.ndarray):
        """The condensed QP at self.w: (H, g, A, lba, uba, lbx, ubx) in dV, and (M, m) with
        dx_k = M[k] dV + m[k] (one call of the compiled ``OCP.preparation``)."""
        o, N, nx, nv = self.ocp, self.ocp.s.N, self.ocp.nx, self.ocp.nv
        f = self.prep
        f.inputs[0][:], f.inputs[1][:], f.inputs[2][0] = self.w, x_hat, t0
        f.inputs[3][:], f.inputs[4][:] = full_refs(refs), q
        f.eval()
        H, g, A, lba, M, m, h_soft = (v.copy() for v in f.outputs)
        self.h_soft = h_soft.reshape(N, o.nh)
        V = o.split(self.w)[1].ravel()
        lbv, ubv = self._lbv - V, self._ubv - V
        return (H, g, A, lba, self._uba, lbv, ubv), (M.reshape(N + 1, nx, N * nv), m.reshape(N + 1, nx))

    def iterate(self, x_hat, t0, refs, q) -> tuple[bool, int, float]:
        """One Gauss-Newton QP at self.w and the full step; returns (success, QP iterations, QP ms)."""
        o = self.ocp
        with np.errstate(all="ignore"):                 # a diverged point: caught just below
            (H, g, A, lba, uba, lbv, ubv), (M, m) = self.linearise(x_hat, t0, refs, q)
        if not all(np.all(np.isfinite(a)) for a in (H, g, A, m)):
            self.status = "non-finite linearisation"
            return False, 0, 0.0
        t_qp = time.perf_counter()
        for buf, v in zip(self._qp_in, (H, g, A, lba, uba, lbv, ubv)):
            buf[...] = v
        self._qp.eval()
        ms = 1e3 * (time.perf_counter() - t_qp)
        st = self._qp.stats()
        dv = self._qp_x.copy()
        ok = bool(st.get("success", False)) and bool(np.all(np.isfinite(dv)))
        self.status = st.get("return_status")
        if not ok:
            self._new_qp()
        if ok:
            X, V = o.split(self.w)
            X = X + M @ dv + m
            V = np.minimum(np.maximum(V + dv.reshape(V.shape), o.lbw[o.nx:o.nz]), o.ubw[o.nx:o.nz])
            self.w = o.join(X, V)
        return ok, int(st.get("iter_count", st.get("n_iter", 0)) or 0), ms

    def step(self, x_hat: np.ndarray, t0: float, refs: np.ndarray, q: np.ndarray,
             guess_u: np.ndarray | None = None) -> tuple[np.ndarray, bool]:
        """(u_c, success) for the period starting at t0; a fresh start (``self.w`` None) begins
        from ``OCP.guess`` with guess_u and iterates ``handover_iterations`` times, else one
        shifted RTI. A failed QP leaves the solution as it was (the caller falls back)."""
        o = self.ocp
        t_start, c_start = time.perf_counter(), time.process_time()
        fresh = self.w is None
        if fresh:
            self.w = o.guess(x_hat, guess_u)
        else:
            self.shift()
        total_iter, qp_ms, ok = 0, 0.0, True
        for _ in range(o.s.handover_iterations if fresh else o.s.iterations):
            ok, it, ms = self.iterate(x_hat, t0, refs, q)
            total_iter, qp_ms = total_iter + it, qp_ms + ms
            if not ok:
                break
        V = o.split(self.w)[1]
        s = self.stats
        s.t.append(t0)
        s.solve_ms.append(1e3 * (time.perf_counter() - t_start))
        s.cpu_ms.append(1e3 * (time.process_time() - c_start))
        s.qp_ms.append(qp_ms)
        s.iterations.append(total_iter)
        s.success.append(ok)
        s.active.append(self._activity(V))
        u = V[0, :o.nu].copy()
        if not ok:
            s.failures[str(self.status)] = s.failures.get(str(self.status), 0) + 1
            self.w = None               # start afresh next period
        return u, ok

    def _activity(self, V: np.ndarray) -> list[bool]:
        o = self.ocp
        u = V[:, :o.nu]
        lb, ub = o.lbw[o.nx:o.nx + o.nu], o.ubw[o.nx:o.nx + o.nu]
        near = lambda a, b: np.abs(a - b) <= 1e-6 * np.maximum(1.0, np.abs(b))       # noqa: E731
        soft = np.array(SOFT)
        return [*(bool(np.any(self.h_soft[:, soft == name] <= 1e-6)) for name in dict.fromkeys(SOFT)),
                bool(np.any(near(u[:, 0], lb[0]) | near(u[:, 0], ub[0]))),
                bool(np.any(near(np.abs(u[:, 1:]), ub[1:])))]


QP_OPTIONS = {
    "qpoases": {"printLevel": "none", "error_on_fail": False},
    "daqp": {"error_on_fail": False},
    "proxqp": {"error_on_fail": False, "proxqp": {"eps_abs": 1e-9}},
    "osqp": {"error_on_fail": False, "osqp": {"verbose": False, "eps_abs": 1e-8, "eps_rel": 1e-8, "polish": True,
                                              "max_iter": 20000}},
    "qrqp": {"print_iter": False, "print_header": False, "error_on_fail": False},
}
ACTIVITY = (*dict.fromkeys(SOFT), "thrust_bound", "torque_bound")
