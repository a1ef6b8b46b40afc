"""MODEL.md "NMPC", E3 and E5 in the turns: does the buoy leave the water without the tether's pull?

``python -m benchmarks.nmpc_free_buoy E5 91.6 90.0 91.0 91.4`` runs the scenario with the NMPC to
91.6 s, then from its state at each of the given times makes the tether slack (r = l - 4 m and
l - 8 m, r_d = 0, the UAV at hover thrust; T = 0 until it is taut again) and steps the plant's own
hybrid period (waves at the true time) for up to 3 s: the lowest immersed volume and the first
exit before the tether is taut again. Arguments with "=" override the scenario (as ``--set``), e.g.
``nmpc.immersion_slack=0`` for E3 as it was before its own immersion slack, ``nmpc.z_u_offset=0
nmpc.immersion_slack=0 nmpc.tilt_margin=0`` for E5 as it was before its own settings.
"""
from __future__ import annotations

import sys

import numpy as np

from tethered_uav.control import handover, nmpc
from tethered_uav.scenarios import config
from tethered_uav.scenarios import run as scenarios
from tethered_uav.sim import hybrid


def main(name: str, t_run: float, starts: list[float], overrides: tuple[str, ...] = ()) -> None:
    sc = config.load(name, ["control='nmpc'", *overrides])
    plant, dsvcs, x0, hover, _ = scenarios.setup(sc, duration=t_run)
    ctl = handover.NMPCController(dsvcs, nmpc.Settings(**sc.nmpc), u_a0=hover)
    res = plant.run(x0, ctl, t_run, u_a0=hover)
    tr, X, UA = np.array(res.t), np.array(res.x), np.array(res.u_a)
    names, nx = plant.names, len(plant.names)
    ir, ird = names.index("r"), names.index("r_d")
    n = hybrid.n_sub(0.02, plant.dt)
    f = plant.period(n)
    z_in, taut_in, wet_in, T_in, stop_in, t_stop_in, u_in, k0_in, p_in, env_in, act_in = f.inputs
    z_out, taut_out, wet_out, T_out = f.outputs[:4]
    p_in[:], act_in[:] = plant.p, plant.act
    env_in.reshape(len(plant.env_at(0.0)), n, order="F")[:] = plant.env_at(0.0)[:, None]
    hover_u = np.array([plant.params["m_u"] * plant.params["g"], 0, 0, 0])
    for ts in starts:
        i = int(np.argmin(np.abs(tr - ts)))
        for dr in (4.0, 8.0):
            z = np.concatenate([X[i], UA[i]])
            z[ir], z[ird] = plant.params["l"] - dr, 0.0
            wet, taut, T = True, False, 0.0
            vmin, t_exit, t_taut, clear = np.inf, None, None, 0.0
            k0 = int(round(tr[i] / 0.02))
            for k in range(k0, k0 + 150):
                z_in[:], taut_in[0], wet_in[0], T_in[0], stop_in[0], t_stop_in[0], u_in[:], k0_in[0] = \
                    z, taut, wet, T, 0, 0, hover_u, k * n
                f.eval()
                z, taut, wet, T = z_out.copy(), bool(taut_out[0]), bool(wet_out[0]), float(T_out[0])
                if taut:
                    t_taut = (k + 1) * 0.02
                    break
                a = plant.aux(z[:nx], (k + 1) * 0.02)
                v = a["Upsilon_im"][0]
                vmin = min(vmin, v)
                if v <= 0:
                    t_exit = t_exit or (k + 1) * 0.02
                    clear = max(clear, a["clearance"][0])
            print(f"{name} from t = {tr[i]:.2f} s, tether slack by {dr:g} m: lowest immersed volume "
                  f"{vmin * 1e3:.2f} L, first exit {t_exit}, highest clearance {clear * 1e3:.1f} mm, "
                  f"taut again at {t_taut}")


if __name__ == "__main__":
    rest = sys.argv[3:]
    main(sys.argv[1], float(sys.argv[2]), [float(a) for a in rest if "=" not in a], tuple(a for a in rest if "=" in a))
