"""The paper's scenarios (C1, C2 of Section 4.2; E1-E7 of Section 4.4), their runs and results files.

A run writes ``DIR/NAME.csv`` with the columns, units and meanings of the authors' reference
file (``../shared/reference/C1.csv``) but in the paper's frame (z = 0 at mean sea level), one row
per control step (50 Hz), and ``DIR/NAME.json`` with the scenario, parameters, seed, package
version and how the run ended. The data computed before a validity stop are written too.
"""
from __future__ import annotations

from pathlib import Path
from typing import Callable

import numpy as np

from . import __version__
from .controller import TUNED
from .dsvcs import DSVCS
from .config import ConfigError, ScenarioConfig, load
from .plant import Plant, Result
from .references import Schedule
from .results import RunResult
from .sensors import SensorSpec

COLUMNS = ("t,x_b,y_b,z_b,xdot_b,ydot_b,zdot_b,x_u,y_u,z_u,u_b,v_b,u_b_ref,u_b_setpoint,alpha_deg,"
           "varphi_deg,alpha_ref_deg,varphi_ref_deg,r,r_ref,z_u_ref,T,immersed_volume,zeta_at_buoy,phi_w,"
           "theta_w,phi_u,theta_u,psi_u,phi_u_cmd,theta_u_cmd,psi_u_cmd,phi_b,theta_b,psi_b,u1_cmd,u2_cmd,"
           "u3_cmd,u4_cmd,coupled,velocity_mode").split(",")


# The scenarios ship as TOML files (scenario_files/, see config.py). Their yaw damping of the buoy
# is fitted to the reference run: the skin-friction moment alone (MODEL.md) leaves a yaw mode of
# about 1.2 s period with a damping ratio near 0.05, absent from the authors' run; b66 = 2 N m s
# removes it and brings the buoy's path within 1% of theirs.
UnknownScenario = ConfigError


def scenario(name: str | Path, overrides: list[str] | None = None) -> ScenarioConfig:
    """A shipped scenario by name, or a TOML file, with ``--set``-style overrides."""
    return load(name, overrides)


def setup(sc: ScenarioConfig, seed: int | None = None, noise: bool | None = None, duration: float | None = None,
          params: dict | None = None) -> tuple[Plant, DSVCS, np.ndarray, np.ndarray, float]:
    """Plant, controller, initial state and actuators, and end time of a run from the reference's
    initial state (UAV at r = 3.5 m, alpha = 45 deg, yaw 45 deg; buoy at its draft, drifting with
    the water). Arguments given here override the scenario's own."""
    T_end = sc.duration if duration is None else duration
    plant = Plant({**sc.params, **(params or {})}, env=sc.env, system=sc.system, coupling=sc.coupling)
    x0 = plant.state(alpha=np.pi / 4, r=3.5, psi_u=np.pi / 4)
    x0[plant.names.index("z_b")] = plant.floating_z_b(x0)
    x0[plant.names.index("x_b_d"):plant.names.index("x_b_d") + 3] = plant.aux(x0, 0.0)["U_water"]
    sensors = SensorSpec(enabled=sc.noise if noise is None else noise)
    ctl = DSVCS(plant, Schedule(sc.schedule), t_end=T_end, sensors=sensors, seed=sc.seed if seed is None else seed,
                gains=TUNED)
    hover = np.array([plant.params["m_u"] * plant.params["g"], 0, 0, 0])
    return plant, ctl, x0, hover, T_end


def simulate(name: str | Path | ScenarioConfig, seed: int | None = None, noise: bool | None = None,
             duration: float | None = None, params: dict | None = None,
             progress: Callable[[float], None] | None = None) -> tuple[Plant, DSVCS, Result]:
    """Run a scenario (a name, a TOML path or a loaded configuration)."""
    sc = name if isinstance(name, ScenarioConfig) else scenario(name)
    plant, ctl, x0, hover, T_end = setup(sc, seed, noise, duration, params)
    return plant, ctl, plant.run(x0, ctl, T_end, u_a0=hover, progress=progress)


def columns(plant: Plant, ctl: DSVCS, t: np.ndarray, x: np.ndarray, aux: dict[str, np.ndarray],
            alpha_ref: np.ndarray, cmd: np.ndarray, u: np.ndarray, T: np.ndarray, taut: np.ndarray
            ) -> dict[str, np.ndarray]:
    """The results as named columns (COLUMNS) from per-step arrays (one row per control step):
    the state x, the plant's aux outputs, the DSVCS's alpha_bar (46), commands and inputs."""
    n = len(t)
    st = dict(zip(plant.names, x.T))
    ref = {k: np.asarray(ctl.refs[k][:n], float) for k in ("u_b_ref", "u_b0", "varphi_ref", "r_ref", "z_u_ref",
                                                            "velocity_mode")}
    deg = np.degrees
    cols = {
        "t": t, "x_b": st["x_b"], "y_b": st["y_b"], "z_b": st["z_b"],
        "xdot_b": st["x_b_d"], "ydot_b": st["y_b_d"], "zdot_b": st["z_b_d"],
        "x_u": aux["r_u"][:, 0], "y_u": aux["r_u"][:, 1], "z_u": aux["r_u"][:, 2],
        "u_b": aux["uv_b"][:, 0], "v_b": aux["uv_b"][:, 1], "u_b_ref": ref["u_b_ref"], "u_b_setpoint": ref["u_b0"],
        "alpha_deg": deg(st["alpha"]), "varphi_deg": deg(st["varphi"]), "alpha_ref_deg": deg(alpha_ref),
        "varphi_ref_deg": deg(ref["varphi_ref"]), "r": st["r"], "r_ref": ref["r_ref"], "z_u_ref": ref["z_u_ref"],
        "T": T, "immersed_volume": aux["Upsilon_im"][:, 0], "zeta_at_buoy": aux["zeta_b"][:, 0],
        "phi_w": aux["tilt_b"][:, 0], "theta_w": aux["tilt_b"][:, 1],
        "phi_u": st["phi_u"], "theta_u": st["theta_u"], "psi_u": st["psi_u"],
        "phi_u_cmd": cmd[:, 1], "theta_u_cmd": cmd[:, 2], "psi_u_cmd": ref["varphi_ref"],
        "phi_b": aux["tilt_b"][:, 0], "theta_b": aux["tilt_b"][:, 1], "psi_b": st["psi_b"],
        "u1_cmd": u[:, 0], "u2_cmd": u[:, 1], "u3_cmd": u[:, 2], "u4_cmd": u[:, 3],
        "coupled": np.asarray(taut, float), "velocity_mode": ref["velocity_mode"],
    }
    return {c: cols[c] for c in COLUMNS}


def table(plant: Plant, ctl: DSVCS, res: Result) -> dict[str, np.ndarray]:
    """The columns of a Python-stepped run (``simulate``), one row per control step."""
    n = len(ctl.log)
    aux = {k: res.series(k)[:n] for k in ("r_u", "uv_b", "Upsilon_im", "zeta_b", "tilt_b")}
    log = lambda k: np.array([e[k] for e in ctl.log])                      # noqa: E731
    return columns(plant, ctl, np.array(res.t[:n]), np.array(res.x[:n])[:, :len(plant.names)], aux,
                   log("alpha_ref"), log("cmd"), log("u"), np.array(res.T[:n]), np.array(res.taut[:n]))


def result(sc: ScenarioConfig, plant: Plant, ctl: DSVCS, columns: dict[str, np.ndarray], status: str,
           switches: list[tuple[float, str]], engine: str) -> RunResult:
    """A run's columns and metadata (what NAME.csv and NAME.json hold)."""
    meta = {"scenario": sc.name, "description": sc.description, "source": sc.source, "seed": ctl.seed,
            "sensor_noise": ctl.sensors.enabled, "package_version": __version__, "status": status,
            "system": sc.system, "coupling": sc.coupling, "duration": ctl.t_end, "engine": engine,
            "switches": [[float(t), kind] for t, kind in switches], "parameters": plant.params,
            "environment": repr(sc.env), "scenario_file": sc.data, "frame": "z = 0 at mean sea level"}
    return RunResult(columns, meta)
