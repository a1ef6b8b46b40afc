"""The DSVCS of Section 3: its settings, its step (one CasADi function) and its discrete state.

``DSVCS.step()`` is the controller for one period, ``(t, x, taut, c, w, q) -> (u_c, c_next, row)``:
measurements with the pre-drawn sensor errors, the heading and heave filters, (46), the coupling
state machine, the tension estimate (66), the laws (53)/(58)/(65) and the integrators with
anti-windup. ``c`` is the controller's own state (``DSVCS.state``), ``w`` the period's sensor errors
and open-loop references (``DSVCS.inputs``), ``q`` the plant's parameters, environment and
actuator constants. The compiled closed loop inlines this function; ``DSVCS(t, x, taut)`` calls it
from Python for ``Plant.run``. The rates and the UAV's velocity come from the GPS/INS without
error (MODEL.md). Every mechanism beyond the paper's text is a field with an off value; the presets
(``scenarios.presets``) set them in bundles (MODEL.md, "Presets").
"""
from __future__ import annotations

from dataclasses import dataclass, field

import casadi as ca
import numpy as np

from ..model.compiled import FastFunction
from ..model.layout import Layout
from .filters import lowpass, wrap
from .laws import TUNED, Clamps, Gains, laws
from .references import LowPass, Schedule, alpha_bar
from .sensors import RATE_SIGNALS, SIGNALS, SensorSpec, draw

REF_KEYS = ("r_ref", "r_dot", "r_ddot", "varphi_ref", "varphi_dot", "varphi_ddot", "u_b_ref", "u_b_dot",
            "z_u_ref", "z_u_dot", "z_u_ddot", "velocity_mode", "u_b0")
COLUMN_REFS = ("u_b0", "varphi_ref", "r_ref", "z_u_ref", "velocity_mode")
STATE = (("I_dc", 3), ("I_cp", 3), ("I_att", 3), ("coupled", 1), ("ramp", 1), ("tilt_prev", 2), ("v_prev", 3),
         ("vb_prev", 3), ("a_b", 3), ("vz_b", 1), ("u1_est", 1), ("T_hat", 1), ("first", 1))
# the states of the optional mechanisms, carried only by a controller that uses them (``DSVCS.state``)
OPTIONAL_STATE = {"heading": 3, "z_bar": 2, "ramp2": 1, "err_prev": len(SIGNALS), "abar_prev": 2, "vd_prev": 1,
                  "att_f": 6, "att_f_yaw": 3, "ub_f": 3, "ub_on": 1, "active": 1, "taut_f": 2, "x2_prev": 3,
                  "vu_prev": 3, "pid_r": 1}
INPUTS = Layout(("err", len(SIGNALS)), ("rate_err", len(RATE_SIGNALS)), ("ref", len(REF_KEYS)))
# the signal whose rate each column of RATE_SIGNALS errs (the UAV's body rates taken as its Euler rates)
RATE_OF = dict(zip(("r", "alpha", "varphi", "x_u", "y_u", "z_u", "phi_u", "theta_u", "psi_u"), RATE_SIGNALS))
# and each second derivative's (buoy_acceleration = "authors")
ACCEL_OF = {n: n + "_dd" for n in ("r", "alpha", "varphi", "x_u", "y_u", "z_u")}
ROW = Layout(("alpha_ref", 1), ("cmd", 3), ("T_hat", 1), ("w", 1), ("u_b_ref", 1))
TENSION_ESTIMATES = ("uav", "surge", "authors")
HEAVE_FILTERS = ("tuned", "authors")
MODE_BLENDS = ("smoothstep", "authors")          # the weight between the laws: ramp and smoothstep, or 1/(tau s + 1)^2
REFERENCE_RATES = ("analytic", "authors")        # (46)'s rates by AD of the filters', or differenced and bounded
ATTITUDE_FF = ("differenced", "authors")         # (65)'s tilt-command rate and acceleration feedforward
UB_FILTER_STARTS = ("schedule", "event", "authors")   # the u_b_bar filter starts at t_couple, when the tether comes
                                                      # taut, or on the authors' trigger (speed error and r)
COUPLING_FLAGS = ("state_machine", "authors")    # one coupling state from r, or the authors' two flags
YAW_REFERENCES = ("azimuth_ref", "measured")     # psi_u,c = varphi_bar (47), or the measured varphi (their code)
BUOY_ACCELERATIONS = ("differenced", "authors")  # the buoy's acceleration: its estimated velocity differenced, or
                                                 # the UAV's less the tether vector's second derivative (their code)
# the authors' coupling logic (authors-code.md, "Coupling, as coded"): the active flag is off at r <= R_ACTIVE_MIN,
# on when both buoy speeds are ACTIVE_ON under the request, off when both are ACTIVE_OFF over u_b_bar; the pulling
# flag needs r within PULL_MARGIN of l (or the plant taut); u_b_bar starts at a speed error of UB_START_ERROR with
# r within UB_START_MARGIN of l; their tension estimate's floor and smooth bound (tanh of width 3 N under 8 N)
R_ACTIVE_MIN, ACTIVE_ON, ACTIVE_OFF, PULL_MARGIN = 4.81, 0.75, 1.0, 0.1
UB_START_ERROR, UB_START_MARGIN = 1.0, 0.05
T_SMOOTH = (8.0, 3.0)
RATE_BOUNDS = (1.0, 2.0)                         # rad/s, rad/s^2: the authors' bounds of the differenced rates
ATT_FILTER = (1 / 40, 1 / 60, 5.0)               # s, s, rad/s^2: their command-rate and feedforward filters, bound


def heading_filter(dt: float, tau_yaw: float, tau_psi: float) -> ca.Function:
    """The buoy-heading estimate (not in the paper; MODEL.md, "Heading filter"): the buoy turns
    towards its pull with a short lag, so varphi through a first-order lag (tau_yaw) predicts psi_b;
    the rest, psi_b minus that, is averaged: the mean of all samples while there are fewer than
    tau_psi/dt, a first-order low-pass (tau_psi) after. (s, psi_b, varphi) -> (psi_hat, s_next),
    s = [lagged varphi, averaged rest, samples so far], zero before the first sample."""
    s, psi_b, varphi = ca.SX.sym("s", 3), ca.SX.sym("psi_b"), ca.SX.sym("varphi")
    lagged = ca.if_else(s[2] == 0, varphi, s[0] + dt / (tau_yaw + dt) * wrap(varphi - s[0]))
    n = s[2] + 1
    rest = s[1] + ca.fmax(dt / (tau_psi + dt), 1 / n) * wrap(psi_b - lagged - s[1])
    return ca.Function("heading_filter", [s, psi_b, varphi], [lagged + rest, ca.vertcat(lagged, rest, n)],
                       ["s", "psi_b", "varphi"], ["psi_hat", "s_next"])


@dataclass
class DSVCS:
    """The controller of Section 3 for one plant and schedule; callable as ``controller(t, x, taut)``."""
    plant: object
    schedule: Schedule
    t_end: float = 100.0
    dt: float = 0.02
    sensors: SensorSpec = SensorSpec()
    seed: int = 0
    gains: Gains = TUNED
    blend_time: float = 0.1          # s, smooth transition between the two outer-loop laws
    couple_margin: float = 0.05      # m, r within this of l counts as taut (2.5 times mav(r))
    decouple_margin: float = 0.15    # m, r shorter than l by this counts as slack
    windup_band: float = 0.2         # m/s, the u_b error is integrated only inside this band
    tau_T: float = 0.1               # s, low-pass of the tension estimate
    tau_a: float = 0.2               # s, low-pass of the buoy's acceleration in (46), (53), (58)'s
                                     # alpha and varphi rows (its u_r row and v_b_dot take it unfiltered)
    tau_heave: float = 0.05          # s, low-pass of the buoy's heave rate in the (46) feedforward
    tilt_ff: float = 0.7             # weight of the tilt-rate feedforward under the position law (53)
    tau_yaw: float = 0.15            # s, lag of the buoy's heading behind the tether azimuth
    tau_psi: float = 20.0            # s, averaging of the measured heading's rest (heading_filter)
    # named options (off values in brackets; MODEL.md, "Presets"): the heading filter [False: the
    # measured psi_b], the tension estimate ("uav": (66)'s UAV case, lag-modelled thrust, low-passed;
    # "surge": (66)'s first case as printed; "authors": their D'_b,11(u_b_bar) |u_b_bar - u_b| / cos
    # alpha_bar, at least T_min, zero while decoupled), the lag-free buoy acceleration in (58)'s u_r row
    # [False], the authors' u_b gain schedule, clamps of the outer law and integrator bounds [off]
    heading_filter: bool = True
    tension_estimate: str = "uav"
    radial_raw_accel: bool = True
    gain_schedule: bool = False
    clamps: bool = False
    integrator_bounds: tuple | None = None    # (u_b or r, alpha, varphi, roll, pitch, yaw) bounds of I_dc/I_cp, I_att
    T_min: float = 5.0               # N, floor of the authors' tension estimate while coupled
    heave_filter: str = "tuned"      # z_b in (46): "tuned" (its rate through tau_heave, the rest as measured) or
                                     # "authors" (the true z_b through 1/(tau_z s + 1)^2 and the filter's rates)
    tau_z: float = 0.05              # s, the authors' heave filter
    # the authors' code (authors-code.md; MODEL.md, "Presets"), each off by its first value: the law blend
    # (MODE_BLENDS), (46)'s reference rates (REFERENCE_RATES), the attitude feedforward (ATTITUDE_FF), (56) as
    # coded (laws.CP_TERMS), the start of the u_b_bar filter (UB_FILTER_STARTS)
    mode_blend: str = "smoothstep"
    reference_rates: str = "analytic"
    attitude_ff: str = "differenced"
    cp_terms: str = "derived"
    ub_filter_start: str = "schedule"
    coupling_flags: str = "state_machine"
    yaw_reference: str = "azimuth_ref"
    buoy_acceleration: str = "differenced"
    radial_hold: bool = False        # the pulling flag holds (53)'s radial PID (``_hold_radial``) [False]
    rows: list = field(default_factory=list)

    row = ROW

    def __post_init__(self):
        if self.heave_filter not in HEAVE_FILTERS:
            raise ValueError(f"controller.heave_filter {self.heave_filter!r} is unknown (known: {', '.join(HEAVE_FILTERS)})")
        for key, known in (("mode_blend", MODE_BLENDS), ("reference_rates", REFERENCE_RATES),
                           ("attitude_ff", ATTITUDE_FF), ("ub_filter_start", UB_FILTER_STARTS),
                           ("coupling_flags", COUPLING_FLAGS), ("yaw_reference", YAW_REFERENCES),
                           ("buoy_acceleration", BUOY_ACCELERATIONS)):
            if getattr(self, key) not in known:
                raise ValueError(f"controller.{key} {getattr(self, key)!r} is unknown (known: {', '.join(known)})")
        if self.tension_estimate not in TENSION_ESTIMATES:
            raise ValueError(f"controller.tension_estimate {self.tension_estimate!r} is unknown "
                             f"(known: {', '.join(TENSION_ESTIMATES)})")
        self.state = self._state_layout()
        n = int(np.ceil(self.t_end / self.dt)) + 2
        self.refs = self.schedule.run(np.arange(n) * self.dt)
        self.errors = draw(self.sensors, n, self.seed, self.dt)
        self.k = 0
        self._fast: FastFunction | None = None      # step() on buffers, built at the first call from Python
        self._c = self.initial_state()
        self._q = np.concatenate([self.plant.p, self.plant.env_at(0.0), self.plant.act])

    def _state_layout(self) -> Layout:
        """c's layout: STATE and the states of the mechanisms switched on."""
        on = {"heading": self.heading_filter, "z_bar": self.heave_filter == "authors",
              "ramp2": self.mode_blend == "authors", "err_prev": self.sensors.rate_noise != 0,
              "abar_prev": self.reference_rates == "authors", "vd_prev": self.reference_rates == "authors",
              "att_f": self.attitude_ff == "authors",
              "att_f_yaw": self.attitude_ff == "authors" and self.yaw_reference == "measured",
              "ub_f": self.ub_filter_start != "schedule", "ub_on": self.ub_filter_start != "schedule",
              "active": self.coupling_flags == "authors", "taut_f": self.coupling_flags == "authors",
              "x2_prev": self.buoy_acceleration == "authors", "vu_prev": self.buoy_acceleration == "authors",
              "pid_r": self.radial_hold}
        return Layout(*STATE, *((k, n) for k, n in OPTIONAL_STATE.items() if on[k]))

    def initial_state(self) -> np.ndarray:
        """c before the first period: integrators, filters and ramp at zero."""
        c = np.zeros(self.state.size)
        self.state.split(c)["first"][:] = 1.0
        return c

    def inputs(self, k: np.ndarray, errors: np.ndarray | None = None) -> np.ndarray:
        """w of periods k (one column each): the sensor-error row (of ``errors``, default the
        controller's own draw) and the open-loop references."""
        errors = self.errors if errors is None else errors
        kc = np.minimum(k, len(errors) - 1)
        return np.vstack([errors[kc].T, [self.refs[r][kc] for r in REF_KEYS]])

    def columns(self, rows: np.ndarray) -> dict[str, np.ndarray]:
        """The results-file columns that this controller knows (references and commands), from its
        rows of n periods (``ROW``, one column per period)."""
        R, n = ROW.split(rows), rows.shape[1]
        ref = {k: np.asarray(self.refs[k][:n], float) for k in COLUMN_REFS}
        return {"u_b_ref": R["u_b_ref"][0], "u_b_setpoint": ref["u_b0"], "alpha_ref_deg": np.degrees(R["alpha_ref"][0]),
                "varphi_ref_deg": np.degrees(ref["varphi_ref"]), "r_ref": ref["r_ref"], "z_u_ref": ref["z_u_ref"],
                "phi_u_cmd": R["cmd"][1], "theta_u_cmd": R["cmd"][2], "psi_u_cmd": ref["varphi_ref"],
                "velocity_mode": ref["velocity_mode"], "T_hat": R["T_hat"][0]}

    def logged(self, name: str) -> np.ndarray:
        """A row entry (``ROW``: alpha_ref, cmd, T_hat, w) or an open-loop reference (``refs``) at
        every period run from Python so far."""
        if name in ROW.slices:
            v = ROW.split(self._rows())[name]
            return v[0] if len(v) == 1 else v.T
        return np.asarray(self.refs[name][:min(len(self.rows), len(self.errors))], float)

    def _rows(self, n: int | None = None) -> np.ndarray:
        """The rows of the first n periods run from Python, one column each (as a compiled run's)."""
        return np.reshape(np.array(self.rows[:n]), (-1, ROW.size)).T

    def report(self, n: int) -> dict[str, np.ndarray]:
        """``columns`` of the first n periods run from Python."""
        return self.columns(self._rows(n))

    def __call__(self, t: float, x: np.ndarray, taut: bool) -> np.ndarray:
        """One control period from Python, the controller's state carried from call to call."""
        w = self.inputs(np.array([self.k]))
        self.k += 1
        if self._fast is None:          # on buffers: a plain call converts every argument to a DM (210 against 40 us)
            self._fast = FastFunction(self.step().expand())
        u, self._c, row = (v.ravel() for v in self._fast(t, x, float(taut), self._c, w, self._q))
        self.rows.append(row)
        return u

    def __getstate__(self) -> dict:
        return {**self.__dict__, "_fast": None}         # the buffers stay with their process

    def _weight(self, c: dict, new: dict, mode, r, l, taut, nu_b, ref: dict):
        """The coupling state machine: on a velocity request the position law first pulls the tether to
        r = l; coupled once r >= l - couple_margin, decoupled below l - decouple_margin; the weight
        between the laws ramps over blend_time through a smoothstep (Section 3.2). With
        ``coupling_flags = "authors"`` the coupled state is their pulling flag (``_authors_flags``)."""
        if self.coupling_flags == "authors":
            new["coupled"] = self._authors_flags(c, new, mode, r, l, taut, nu_b, ref)
        else:
            new["coupled"] = ca.if_else(r >= l - self.couple_margin, 1, ca.if_else(r < l - self.decouple_margin, 0,
                                                                                   c["coupled"]))
        target = ca.if_else(ca.logic_and(mode, new["coupled"]), 1.0, 0.0)
        if self.mode_blend == "authors":         # the mode flag through 1/(blend_time s + 1)^2
            new["ramp"] = lowpass(c["ramp"], target, self.dt, self.blend_time)
            new["ramp2"] = lowpass(c["ramp2"], new["ramp"], self.dt, self.blend_time)
            return new["ramp2"]
        step = self.dt / self.blend_time
        ramp = ca.fmin(ca.fmax(c["ramp"] + ca.fmin(ca.fmax(target - c["ramp"], -step), step), 0.0), 1.0)
        new["ramp"] = ramp
        return ramp * ramp * (3 - 2 * ramp)

    def _authors_flags(self, c: dict, new: dict, mode, r, l, taut, nu_b, ref: dict):
        """The authors' two coupling flags (authors-code.md, "Coupling, as coded"). *active*: off before the
        velocity request (their T_init) and while the measured r <= R_ACTIVE_MIN; on when both buoy speeds
        (surge, sway) are ACTIVE_ON under the request, off when both are ACTIVE_OFF over u_b_bar, else held.
        Returns the *pulling* flag, active and (r >= l - PULL_MARGIN or the plant taut); the plant's taut
        flag through 1/(blend_time s + 1)^2 is kept in ``taut_f``."""
        on = ca.logic_and(nu_b[0] <= ref["u_b0"] - ACTIVE_ON, nu_b[1] <= ref["u_b0"] - ACTIVE_ON)
        off = ca.logic_and(nu_b[0] >= ref["u_b_ref"] + ACTIVE_OFF, nu_b[1] >= ref["u_b_ref"] + ACTIVE_OFF)
        held = ca.if_else(on, 1, ca.if_else(off, 0, c["active"]))
        new["active"] = ca.if_else(ca.logic_and(mode, r > R_ACTIVE_MIN), held, 0)
        f = c["taut_f"]
        first = lowpass(f[0], taut, self.dt, self.blend_time)
        new["taut_f"] = ca.vertcat(first, lowpass(f[1], first, self.dt, self.blend_time))
        return ca.logic_and(new["active"], ca.logic_or(r >= l - PULL_MARGIN, taut > 0.5))

    def _hold_radial(self, c: dict, new: dict, hold, pid_r, e_r) -> None:
        """The pulling flag holds (53)'s radial PID (authors-code.md, "Coupling, as coded"): while ``hold``
        its output keeps the value of the last period before (``c["pid_r"]``) and its integrator stands;
        otherwise the PID is live, its integrator taking the whole error (not weighted by 1 - w)."""
        new["pid_r"] = ca.if_else(hold, c["pid_r"], pid_r)
        I_r = ca.if_else(hold, c["I_dc"][0], c["I_dc"][0] + self.dt * e_r)
        new["I_dc"] = ca.vertcat(I_r, new["I_dc"][1:])

    def _estimate_tension(self, c: dict, new: dict, X1, psi_b, Xi, v_u, w, p, u_b, du_b, ref, v_b) -> None:
        """The tension estimate (``tension_estimate``). "uav": (66), second case, from the differenced
        INS velocity and the lag-modelled thrust, low-passed (tau_T); zero while the velocity law is
        not engaged. "surge": (66), first case, from the measured u_b and its rate. "authors": their code
        (authors-code.md, "Tension estimate, as coded"), not (66): the surge damping D'_b,11 at the
        reference speed times the world-frame speed error |u_b_bar (cos varphi_bar, sin varphi_bar) -
        v_b,xy| over cos alpha_bar, at least T_min, under T_SMOOTH[0] bounded smoothly from below.
        ``w`` is the gate: the estimate is zero where it is 0."""
        model, dt = self.plant.model, self.dt
        te = model.casadi("tension_estimate")
        if self.tension_estimate != "uav":
            params = list(self.plant.params)
            h_im = p[params.index("m_b")] / (p[params.index("rho_w")] * p[params.index("l_b")] * p[params.index("h_b")])
            if self.tension_estimate == "surge":                                   # (66), first case
                T = te(X1, psi_b, Xi, u_b, du_b, 0.0, 0.0, h_im, p)[0][0]
            else:
                D11 = te(X1, psi_b, Xi, ref["u_b_ref"], 0.0, 0.0, 0.0, h_im, p)[1]
                heading = ca.vertcat(ca.cos(ref["varphi_ref"]), ca.sin(ref["varphi_ref"]))
                speed_error = ca.norm_2(ref["u_b_ref"] * heading - v_b[:2])
                T = ca.fmax(D11 * speed_error / ca.cos(ref["alpha_bar"]), self.T_min)
                top, width = T_SMOOTH
                T = ca.if_else(T < top, width * ca.tanh((T - top) / width) + top, T)
            new["v_prev"] = v_u
            new["T_hat"] = ca.if_else(w > 0, T, 0.0)
            return
        v_prev = ca.if_else(c["first"], v_u, c["v_prev"])
        dw_u = ca.dot(model.casadi("body_z_axis")(Xi), (v_u - v_prev) / dt)
        new["v_prev"] = v_u
        T_uav = te(X1, psi_b, Xi, 0.0, 0.0, dw_u, c["u1_est"], 0.0, p)[0][1]
        new["T_hat"] = lowpass(c["T_hat"], ca.if_else(w > 0, ca.fmax(T_uav, 0.0), 0.0), dt, self.tau_T)

    def _rate_errors(self, c: dict, new: dict, err, chain=None):
        """The rate errors of the authors' sensors: the chain's own (``chain``, the RATE_SIGNALS columns of
        the period's draw; zero but for sensors.model "authors_chain") plus ``sensors.rate_noise`` times the
        derivative of the matching signal's error (differenced; 0 at the first period). Returns a function
        of signal names."""
        k, d = self.sensors.rate_noise, {}
        if k:
            prev = ca.if_else(c["first"], err, c["err_prev"])
            new["err_prev"] = err
            d = dict(zip(SIGNALS, ca.vertsplit(k * (err - prev) / self.dt)))
        if chain is not None and self.sensors.model == "authors_chain":
            e = dict(zip(RATE_SIGNALS, ca.vertsplit(chain)))
            d = {**d, **{n: d.get(n, 0.0) + e[m] for n, m in RATE_OF.items()}, **{m: e[m] for m in ACCEL_OF.values()}}
        return lambda *names: ca.vertcat(*(d.get(n, 0.0) for n in names))

    def _buoy_acceleration(self, c: dict, new: dict, v_u, X2_true, X1, X2, rate_err):
        """The buoy's acceleration as the authors' code forms it (authors-code.md, "Sensor chain, as coded"):
        the UAV's acceleration less the second derivative of the tether vector r_u - r_b of (9) at the
        measured r, alpha, varphi, their rates and second derivatives. The true UAV acceleration and second
        derivatives are the true velocity and rates differenced over the period (0 at the first); the
        chain's errors of the second derivatives (``rate_err``, zero but for "authors_chain") are added."""
        dt = self.dt
        ddot = lambda v, key: (v - ca.if_else(c["first"], v, c[key])) / dt          # noqa: E731
        a_u = ddot(v_u, "vu_prev") + rate_err(*(ACCEL_OF[n] for n in ("x_u", "y_u", "z_u")))
        X3 = ddot(X2_true, "x2_prev") + rate_err(*(ACCEL_OF[n] for n in ("r", "alpha", "varphi")))
        new["vu_prev"], new["x2_prev"] = v_u, X2_true
        q, qd = ca.MX.sym("q", 3), ca.MX.sym("qd", 3)
        s_d = -self.plant.model.casadi("buoy_from_uav")(ca.DM.zeros(3), ca.DM.zeros(3), q, qd)[1]   # d/dt (r_u - r_b)
        s_dd = ca.Function("s_dd", [q, qd], [ca.jacobian(s_d, q), ca.jacobian(s_d, qd)])
        J1, J2 = s_dd(X1, X2)
        return a_u - (J1 @ X2 + J2 @ X3)

    def _differenced_rates(self, c: dict, new: dict, a_bar, ref: dict):
        """(46)'s rates as the authors' code takes them: alpha_bar differenced, its rate bounded to
        +-1 rad/s and differenced again, bounded to +-2 rad/s^2; varphi_bar's acceleration likewise
        from the differenced varphi_bar rate (``ref`` updated). Returns [alpha_bar, rate, acceleration]."""
        dt, (b1, b2) = self.dt, RATE_BOUNDS
        prev = ca.if_else(c["first"], ca.vertcat(a_bar[0], 0.0), c["abar_prev"])
        rate = ca.fmin(ca.fmax((a_bar[0] - prev[0]) / dt, -b1), b1)
        acc = ca.fmin(ca.fmax((rate - prev[1]) / dt, -b2), b2)
        new["abar_prev"] = ca.vertcat(a_bar[0], rate)
        vd_prev = ca.if_else(c["first"], ref["varphi_dot"], c["vd_prev"])
        ref["varphi_ddot"] = ca.fmin(ca.fmax((ref["varphi_dot"] - vd_prev) / dt, -b2), b2)
        new["vd_prev"] = ref["varphi_dot"]
        return ca.vertcat(a_bar[0], rate, acc)

    def _surge_reference(self, c: dict, new: dict, ref: dict, u_b, r, l) -> None:
        """The u_b_bar filter run in the step, started by an event: its input is the request u_b0 from the
        first period ("event") at which the tether counts as taut in velocity mode and the request differs
        from the buoy's speed, or ("authors", their code) at which the request exceeds the buoy's speed by
        UB_START_ERROR with the measured r within UB_START_MARGIN of l; zero before, latched. The same
        filter as the schedule's, exact for the held input; ``ref``'s u_b_ref and u_b_dot replaced by its
        output and rate."""
        f = LowPass(*self.schedule.p.u_filter, dt=self.dt)
        if self.ub_filter_start == "authors":
            start = ca.logic_and(ca.logic_and(ref["velocity_mode"], ref["u_b0"] - u_b >= UB_START_ERROR),
                                 l - r < UB_START_MARGIN)
        else:
            start = ca.logic_and(ca.logic_and(new["coupled"], ref["velocity_mode"]), ca.fabs(ref["u_b0"] - u_b) > 0)
        new["ub_on"] = ca.logic_or(c["ub_on"], start)
        u_in = new["ub_on"] * ref["u_b0"]
        x = c["ub_f"]
        ref["u_b_ref"], ref["u_b_dot"] = x[0], (ca.DM(f.A) @ x + ca.DM(f.B) * u_in)[0]
        new["ub_f"] = ca.DM(f.Ad) @ x + ca.DM(f.Bd) * u_in

    def _tilt_feedforward(self, c: dict, new: dict, tilt_c, key: str = "att_f"):
        """The attitude command's rate and acceleration for (65) as the authors' code makes them: the rate
        through s/(s/40 + 1), the acceleration through s^2/((s/40 + 1)(s/60 + 1)) bounded to +-5 rad/s^2
        (backward-Euler lags, ``ATT_FILTER``), from rest at the first command; its states in ``c[key]``."""
        t1, t2, bound = ATT_FILTER
        n = tilt_c.shape[0]
        f = ca.if_else(c["first"], ca.repmat(tilt_c, 3, 1), c[key])
        y0 = lowpass(f[0:n], tilt_c, self.dt, t1)
        y1 = lowpass(f[n:2 * n], tilt_c, self.dt, t1)
        y2 = lowpass(f[2 * n:3 * n], y1, self.dt, t2)
        new[key] = ca.vertcat(y0, y1, y2)
        acc = ((tilt_c - y1) / t1 - (y1 - y2) / t2) / t2
        return (tilt_c - y0) / t1, ca.fmin(ca.fmax(acc, -bound), bound)

    def step(self) -> ca.Function:
        """``(t, x, c, w, q) -> (u_c, c_next, row)`` for one period; the laws are ``laws.py``'s, the
        model terms the generated functions."""
        plant, model, dt = self.plant, self.plant.model, self.dt
        names, params = plant.names, list(plant.params)
        q_sizes = (len(plant.p), len(plant.env_at(0.0)), len(plant.act))
        t, x, cv = ca.MX.sym("t"), ca.MX.sym("x", len(names)), ca.MX.sym("c", self.state.size)
        taut = ca.MX.sym("taut")          # the plant's tether mode (the authors' coupling flags read it)
        wv, q = ca.MX.sym("w", INPUTS.size), ca.MX.sym("q", sum(q_sizes))
        p, env, act = ca.vertsplit(q, np.cumsum([0, *q_sizes]).tolist())
        c, W = self.state.split(cv), INPUTS.split(wv)
        first = c["first"]
        err = dict(zip(SIGNALS, ca.vertsplit(W["err"])))
        ref = dict(zip(REF_KEYS, ca.vertsplit(W["ref"])))
        true = lambda *n: ca.vertcat(*(x[names.index(k)] for k in n))                # noqa: E731
        meas = lambda n: x[names.index(n)] + err[n]                                  # noqa: E731
        new = dict(c)

        X1 = ca.vertcat(meas("r"), meas("alpha"), meas("varphi"))
        rate_err = self._rate_errors(c, new, W["err"], W["rate_err"])
        X2 = true("r_d", "alpha_d", "varphi_d") + rate_err("r", "alpha", "varphi")
        if self.heading_filter:
            psi_b, new["heading"] = heading_filter(dt, self.tau_yaw, self.tau_psi)(c["heading"], meas("psi_b"), X1[2])
        else:
            psi_b = meas("psi_b")
        aux = model.casadi("aux")
        a = dict(zip(aux.name_out(), aux(x, p, t, env)))
        r_u = a["r_u"] + ca.vertcat(err["x_u"], err["y_u"], err["z_u"])
        v_u = a["v_u"] + rate_err("x_u", "y_u", "z_u")
        r_b, v_b = model.casadi("buoy_from_uav")(r_u, v_u, X1, X2)                    # (9), (10)
        u_b = model.casadi("yaw_frame")(psi_b, v_b)[0]                               # (3)
        if self.buoy_acceleration == "authors":
            a_raw = self._buoy_acceleration(c, new, a["v_u"], true("r_d", "alpha_d", "varphi_d"), X1, X2, rate_err)
        else:
            a_raw = (v_b - ca.if_else(first, v_b, c["vb_prev"])) / dt
        a_b = lowpass(c["a_b"], a_raw, dt, self.tau_a)
        new["a_b"], new["vb_prev"] = a_b, v_b
        new["vz_b"] = lowpass(c["vz_b"], v_b[2], dt, self.tau_heave)
        dv_b = model.casadi("yaw_frame")(psi_b, a_raw)[1]                            # (3)
        z_b = (r_b[2], new["vz_b"], a_b[2])
        if self.heave_filter == "authors":       # the true z_b through 1/(tau_z s + 1)^2, its rates from the filter's
            z_true = true("z_b")                 # states (their code feeds the plant's z_b to alpha_bar, unmeasured)
            zf = ca.if_else(first, ca.repmat(z_true, 2, 1), c["z_bar"])
            new["z_bar"] = ca.vertcat(lowpass(zf[0], z_true, dt, self.tau_z), lowpass(zf[1], zf[0], dt, self.tau_z))
            rate = (new["z_bar"][0] - new["z_bar"][1]) / self.tau_z
            z_b = (new["z_bar"][1], rate, ((z_true - new["z_bar"][0]) / self.tau_z - rate) / self.tau_z)
        a_bar = alpha_bar()(ca.vertcat(ref["z_u_ref"], z_b[0], ref["r_ref"]), ca.vertcat(  # (46) and its rates
            ref["z_u_dot"], z_b[1], ref["r_dot"]), ca.vertcat(ref["z_u_ddot"], z_b[2], ref["r_ddot"]))
        if self.reference_rates == "authors":
            a_bar = self._differenced_rates(c, new, a_bar, ref)
        R = ca.vertcat(ca.horzcat(ref["r_ref"], ref["r_dot"], ref["r_ddot"]), a_bar.T,
                       ca.horzcat(ref["varphi_ref"], ref["varphi_dot"], ref["varphi_ddot"]))

        l = p[params.index("l")]
        nu_b = model.casadi("yaw_frame")(psi_b, v_b)                                 # (3)
        wgt = self._weight(c, new, ref["velocity_mode"], X1[0], l, taut, nu_b, ref)
        authors_flags = self.coupling_flags == "authors"
        # the plant's taut flag, smoothed, weights the gain schedule and H_cp,1 in the authors' code
        w_taut = new["taut_f"][1] if authors_flags else wgt
        if self.ub_filter_start != "schedule":
            self._surge_reference(c, new, ref, u_b, X1[0], l)
        Xi = ca.vertcat(meas("phi_u"), meas("theta_u"), meas("psi_u"))
        du_b = model.casadi("yaw_frame")(psi_b, a_raw)[0]                            # (3)
        self._estimate_tension(c, new, X1, psi_b, Xi, v_u, taut if authors_flags else wgt, p, u_b, du_b,
                               {**ref, "alpha_bar": a_bar[0]}, v_b)

        # outer loop (53)/(58) blended, thrust and tilt (60), (62); integrators with anti-windup
        L = laws(model, self.gains, Clamps() if self.clamps else None, self.cp_terms)
        k_v = ca.fmin(ca.fmax(ref["u_b_ref"], 1.0), 5.0) * (0.5 + 0.5 * w_taut) if self.gain_schedule else 1.0
        hold = ca.logic_and(ref["velocity_mode"], new["coupled"]) if self.radial_hold else 0.0
        cmd, e_dc, e_cp, _, pid_r = L["outer"](X1, X2, u_b, psi_b, dv_b, a_b, a_raw if self.radial_raw_accel else a_b,
                                               R, ca.vertcat(ref["u_b_ref"], ref["u_b_dot"]), c["I_dc"], c["I_cp"],
                                               new["T_hat"], wgt, meas("psi_u"), p, k_v, w_taut, hold,
                                               c["pid_r"] if self.radial_hold else 0.0)
        new["I_dc"] = c["I_dc"] + dt * e_dc * (1 - wgt)
        if self.radial_hold:
            self._hold_radial(c, new, hold, pid_r, e_dc[0])
        if np.isfinite(self.windup_band):
            e_cp = ca.vertcat(ca.if_else(ca.fabs(e_cp[0]) > self.windup_band, 0.0, e_cp[0]), e_cp[1:])
        new["I_cp"] = c["I_cp"] + dt * e_cp * wgt
        if authors_flags:        # their surge integrator: reset unless active and taut, integrating fully otherwise
            towing = ca.logic_and(new["active"], taut > 0.5)
            new["I_cp"] = ca.vertcat(ca.if_else(towing, c["I_cp"][0] + dt * e_cp[0], 0.0), new["I_cp"][1:])
        if self.integrator_bounds is not None:
            b = ca.DM(self.integrator_bounds[:3])
            new["I_dc"], new["I_cp"] = (ca.fmin(ca.fmax(new[k], -b), b) for k in ("I_dc", "I_cp"))

        # attitude (65) with psi_u,c = varphi_bar and the differenced tilt command (47), its rate
        # feedforward weighted by tilt_ff while the position law acts
        tilt_c = cmd[1:3]
        ff = self.tilt_ff + (1 - self.tilt_ff) * wgt
        if self.attitude_ff == "authors":
            tilt_rate, tilt_acc = (ff * v for v in self._tilt_feedforward(c, new, tilt_c))
        else:
            tilt_rate, tilt_acc = ca.if_else(first, ca.DM.zeros(2), ff * (tilt_c - c["tilt_prev"]) / dt), ca.DM.zeros(2)
        new["tilt_prev"] = tilt_c
        yaw = R[2, :]                                                                # (47): psi_u,c = varphi_bar
        if self.yaw_reference == "measured":     # their code: the measured varphi, its rate through their filters
            if self.attitude_ff == "authors":
                yaw = ca.horzcat(X1[2], *self._tilt_feedforward(c, new, X1[2], "att_f_yaw"))
            else:
                yaw = ca.horzcat(X1[2], X2[2], 0.0)
        Xi_ref = ca.vertcat(ca.horzcat(tilt_c[0], tilt_rate[0], tilt_acc[0]),
                            ca.horzcat(tilt_c[1], tilt_rate[1], tilt_acc[1]), yaw)
        Xi_d = true("phi_u_d", "theta_u_d", "psi_u_d") + rate_err("phi_u", "theta_u", "psi_u")
        tq, e_a = L["attitude"](Xi, Xi_d, Xi_ref, c["I_att"], X1, new["T_hat"], p)
        new["I_att"] = c["I_att"] + dt * e_a
        if self.integrator_bounds is not None:
            b = ca.DM(self.integrator_bounds[3:])
            new["I_att"] = ca.fmin(ca.fmax(new["I_att"], -b), b)
        u = ca.vertcat(cmd[0], tq)
        new["u1_est"] = lowpass(c["u1_est"], cmd[0], dt, act[0])                     # motor lag model
        new["first"] = 0

        row = ROW.join({"alpha_ref": a_bar[0], "cmd": cmd, "T_hat": new["T_hat"], "w": wgt, "u_b_ref": ref["u_b_ref"]})
        return ca.Function("dsvcs", [t, x, taut, cv, wv, q], [u, self.state.join(new), row],
                           ["t", "x", "taut", "c", "w", "q"], ["u_c", "c_next", "row"])
