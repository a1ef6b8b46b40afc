"""The results-file columns (those of the authors' reference file, in the paper's frame, then
``airborne``: 1 while the buoy is out of the water, and ``T_hat``: the controller's tension
estimate) of a run, one row per control step, from what the plant records and what the
controller reports."""
from __future__ import annotations

import numpy as np

from ..errors import ControllerError
from .plant import Plant, Result

#: the columns of the authors' reference file (../shared/reference/C1.csv), and ours: those and airborne
REFERENCE_COLUMNS = ("t,x_b,y_b,z_b,xdot_b,ydot_b,zdot_b,x_u,y_u,z_u,u_b,v_b,u_b_ref,u_b_setpoint,alpha_deg,"
                     "varphi_deg,alpha_ref_deg,varphi_ref_deg,r,r_ref,z_u_ref,T,immersed_volume,zeta_at_buoy,phi_w,"
                     "theta_w,phi_u,theta_u,psi_u,phi_u_cmd,theta_u_cmd,psi_u_cmd,phi_b,theta_b,psi_b,u1_cmd,u2_cmd,"
                     "u3_cmd,u4_cmd,coupled,velocity_mode").split(",")
COLUMNS = [*REFERENCE_COLUMNS, "airborne", "T_hat"]
#: what a controller may report (``Controller.columns``); NaN where it does not
CONTROLLER_COLUMNS = ("u_b_ref", "u_b_setpoint", "alpha_ref_deg", "varphi_ref_deg", "r_ref", "z_u_ref",
                      "phi_u_cmd", "theta_u_cmd", "psi_u_cmd", "velocity_mode", "T_hat")
AUX_COLUMNS = ("r_u", "uv_b", "Upsilon_im", "zeta_b", "tilt_b")


def columns(plant: Plant, t: np.ndarray, x: np.ndarray, aux: dict[str, np.ndarray], u: np.ndarray,
            T: np.ndarray, taut: np.ndarray, reported: dict[str, np.ndarray], wet: np.ndarray
            ) -> dict[str, np.ndarray]:
    """The columns (COLUMNS) from per-step arrays (one row per control step): the state x, the
    plant's aux outputs, the inputs u, the tension and modes (taut, wet; ``airborne`` is 1 while the
    hull is out of the water), and the controller's ``reported`` columns."""
    n = len(t)
    unknown = set(reported) - set(CONTROLLER_COLUMNS)
    if unknown:
        raise ValueError(f"a controller reported unknown columns {sorted(unknown)}; known: {CONTROLLER_COLUMNS}")
    st = dict(zip(plant.names, x.T))
    cols = {
        "t": t, "x_b": st["x_b"], "y_b": st["y_b"], "z_b": st["z_b"],
        "xdot_b": st["x_b_d"], "ydot_b": st["y_b_d"], "zdot_b": st["z_b_d"],
        "x_u": aux["r_u"][:, 0], "y_u": aux["r_u"][:, 1], "z_u": aux["r_u"][:, 2],
        "u_b": aux["uv_b"][:, 0], "v_b": aux["uv_b"][:, 1],
        "alpha_deg": np.degrees(st["alpha"]), "varphi_deg": np.degrees(st["varphi"]), "r": st["r"],
        "T": T, "immersed_volume": aux["Upsilon_im"][:, 0], "zeta_at_buoy": aux["zeta_b"][:, 0],
        "phi_w": aux["tilt_b"][:, 0], "theta_w": aux["tilt_b"][:, 1],
        "phi_u": st["phi_u"], "theta_u": st["theta_u"], "psi_u": st["psi_u"],
        "phi_b": aux["tilt_b"][:, 0], "theta_b": aux["tilt_b"][:, 1], "psi_b": st["psi_b"],
        "u1_cmd": u[:, 0], "u2_cmd": u[:, 1], "u3_cmd": u[:, 2], "u4_cmd": u[:, 3],
        "coupled": np.asarray(taut, float), "airborne": 1.0 - np.asarray(wet, float),
        **{k: np.full(n, np.nan) for k in CONTROLLER_COLUMNS},
        **{k: np.asarray(v, float)[:n] for k, v in reported.items()},
    }
    return {c: cols[c] for c in COLUMNS}


def table(plant: Plant, ctl, res: Result) -> dict[str, np.ndarray]:
    """The columns of a Python-stepped run (``Plant.run``), one row per control step (the record
    after the last step is left out, as in a compiled run); the controller's own columns from its
    ``report(n)`` if it has one."""
    n = max(len(res.t) - 1, 0)
    aux = {k: res.series(k)[:n] for k in AUX_COLUMNS}
    reported = _reported(ctl, n) if hasattr(ctl, "report") else {}
    return columns(plant, np.array(res.t[:n]), np.array(res.x[:n])[:, :len(plant.names)], aux,
                   np.array(res.u_c[:n]), np.array(res.T[:n]), np.array(res.taut[:n]), reported,
                   np.array(res.wet[:n]))


def _reported(ctl, n: int) -> dict[str, np.ndarray]:
    """``ctl.report(n)`` checked: a table of CONTROLLER_COLUMNS, each n numbers."""
    name, out = type(ctl).__name__, ctl.report(n)
    if not isinstance(out, dict):
        raise ControllerError(f"controller {name}: report({n}) returned {type(out).__name__}, not a dict of columns")
    for k, v in out.items():
        if k not in CONTROLLER_COLUMNS:
            raise ControllerError(f"controller {name}: report({n}) has the unknown column {k!r} "
                                  f"(known: {', '.join(CONTROLLER_COLUMNS)})")
        try:
            shape = np.asarray(v, dtype=float).shape
        except (TypeError, ValueError):
            shape = None
        if shape is None or len(shape) != 1 or shape[0] < n:
            raise ControllerError(f"controller {name}: report({n}) column {k!r} is not {n} numbers")
    return out


#: tilt commands: NaN where the controller in charge commands the torques directly (the NMPC)
TILT_COMMANDS = ("phi_u_cmd", "theta_u_cmd")


def finite_rows(cols: dict[str, np.ndarray]) -> tuple[int, str | None]:
    """How many leading rows of a run's columns hold finite values only, and why the next one
    does not (None: all do). A column that is NaN throughout is one a controller does not report
    (``columns``) and is left out; in TILT_COMMANDS a NaN is a period without a tilt command."""
    def finite(k: str, v: np.ndarray) -> np.ndarray:
        return ~np.isinf(v) if k in TILT_COMMANDS else np.isfinite(v)
    bad = [(int(np.argmax(~finite(k, v))), k) for k, v in cols.items()
           if not np.all(finite(k, v)) and not np.all(np.isnan(v))]
    if not bad:
        return len(cols["t"]), None
    i, key = min(bad, key=lambda b: b[0])
    t = float(cols["t"][i]) if i < len(cols["t"]) and np.isfinite(cols["t"][i]) else float("nan")
    return i, (f"non-finite {key} = {cols[key][i]} at t = {t:.3f} s (a reference or command that is not a "
               "number; the rows before it are kept)")
