"""The plant option ``hydro = "bem"`` (issue 27): the committed BEM tables of the buoy, and their
infinite-frequency added mass and radiation fits as the plant's inputs (numpy only; the memory itself is
``derivation.radiation``, the tables are written by ``tethered-uav hydro``, ``hydro.bem``).

The added masses a11, a22, a33, a66 become A_ii(inf) of the committed table; the radiation damping
b11, b22, b33, b66 is replaced by the memory (set to 0); the fits of ``MODES`` are packed, each padded
to the generated order, into the input ``rad`` of the generated ``plant_bem`` groups.
"""
from __future__ import annotations

from pathlib import Path

import numpy as np

from ..errors import ConfigError

DATA = Path(__file__).resolve().parents[1] / "hydro" / "data"   # hydro_SYSTEM.npz, package data
SYSTEMS = ("table1", "S1", "S2")     # the systems whose tables are committed
HYDRO = ("table1", "bem")            # the plant option: (19)'s a_ii, b_ii of the parameters, or the BEM memory
MODES = (0, 1, 2, 5)                 # the fitted modes: surge, sway, heave, yaw (Assumption 2 drops roll, pitch)
HULL = (("mass", "m_b"), ("l_b", "l_b"), ("h_b", "h_b"), ("rho", "rho_w"))    # the table's hull: its key, the parameter


def path(system: str, folder: Path = DATA) -> Path:
    return Path(folder) / f"hydro_{system}.npz"


def load(system: str, folder: Path = DATA) -> dict[str, np.ndarray]:
    """The arrays of a hydro table (``hydro.bem.hull_tables``) and the command that wrote it."""
    if system not in SYSTEMS and folder == DATA:
        raise ConfigError(f"hydro: no committed table for system {system!r} (committed: {', '.join(SYSTEMS)})")
    with np.load(path(system, folder), allow_pickle=False) as f:
        return {k: f[k] for k in f.files}


def overrides(t: dict[str, np.ndarray], system: str, params: dict[str, float]) -> dict[str, float]:
    """The parameters that ``hydro = "bem"`` sets from the table t of ``system`` (``load``): A(inf) as the added
    masses, b = 0 in the modes of the memory; a ConfigError if the table is of another hull than ``params``'s."""
    for key, name in HULL:
        if not np.isclose(float(t[key]), params[name], rtol=1e-9, atol=0.0):
            raise ConfigError(f"hydro = 'bem': the committed BEM table of system {system!r} is for {name} = "
                              f"{float(t[key]):g}, the run has {params[name]:g}; compute the table of this hull "
                              f"with `tethered-uav hydro`")
    A_inf = np.diag(t["A_inf"])
    axes = (1, 2, 3, 6)              # the parameters' axis numbers of MODES (body axes 1-3 and yaw)
    return {f"a{k}{k}": float(A_inf[i]) for k, i in zip(axes, MODES)} | {f"b{k}{k}": 0.0 for k in axes}


def pack(t: dict[str, np.ndarray], order: int) -> np.ndarray:
    """rad: for each mode of MODES, its fit's A (padded to order x order, column-major), B and C (padded
    to order), the layout of ``derivation.radiation.RAD``."""
    parts = []
    for i in MODES:
        A, B, C = t[f"fit{i}_A"], t[f"fit{i}_B"].ravel(), t[f"fit{i}_C"].ravel()
        n = B.size
        if n > order:
            raise ConfigError(f"hydro = 'bem': the radiation fit of mode {i + 1} has order {n}, the generated "
                              f"memory holds {order}")
        parts += [np.pad(A, (0, order - n)).ravel(order="F"), np.pad(B, (0, order - n)), np.pad(C, (0, order - n))]
    return np.concatenate(parts)
