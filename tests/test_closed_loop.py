"""A short closed loop: C1's hover and repositioning (0-12 s) with sensor noise on."""
from __future__ import annotations

import numpy as np

from tethered_uav.control.dsvcs import DSVCS
from tethered_uav.control.laws import TUNED
from tethered_uav.control.references import Schedule
from tethered_uav.control.sensors import SensorSpec
from tethered_uav.sim.plant import Environment, Plant


def test_c1_repositioning_tracks_its_references_with_noise():
    pl = Plant(env=Environment(U_1=1.0, psi_1=np.pi, wind=(-5.0, 0.0)), coupling="paper")
    x0 = pl.state(z_b=0.0625, alpha=np.pi / 4, r=3.5, psi_u=np.pi / 4, x_b_d=-1.0)
    ctl = DSVCS(pl, Schedule.C1(), sensors=SensorSpec(enabled=True), t_end=12.0, seed=3, gains=TUNED)
    res = pl.run(x0, ctl, 12.0, u_a0=np.array([49.05, 0, 0, 0]))
    assert res.status == "completed" and not res.switches          # still slack: r < l throughout
    t = np.array(res.t)[:-1]
    w = t >= 5.0                                                   # after the repositioning step
    ref = {k: ctl.logged(k) for k in ("r_ref", "alpha_ref", "z_u_ref")}
    rms = lambda e: float(np.sqrt(np.mean(e[w] ** 2)))               # noqa: E731
    assert rms(res.state("r")[:-1] - ref["r_ref"]) < 0.05
    assert np.degrees(rms(res.state("alpha")[:-1] - ref["alpha_ref"])) < 1.0
    assert np.abs(res.series("r_u")[:-1, 2] - ref["z_u_ref"])[w].max() < 0.35
    assert np.degrees(np.abs(res.state("varphi")[:-1])[w].max()) < 2.0     # azimuth held at 0
    assert np.abs(res.series("uv_b")[:-1, 0][w] + 1.0).max() < 0.05      # buoy drifting with the current


def test_tension_estimate_tracks_the_true_tension_in_steady_towing():
    """(66) as the DSVCS computes it (the UAV's body-z balance) against the plant's constraint
    force, during C1's straight tow at 5 m/s (t in [25, 38] s), with sensor noise on."""
    from tethered_uav.scenarios import run as scenarios
    _, ctl, res = scenarios.simulate("C1", seed=0, noise=True, duration=38.0)
    assert res.status == "completed"
    n = len(ctl.rows)
    t, T = np.array(res.t[:n]), np.array(res.T[:n])
    T_hat = ctl.logged("T_hat")
    w = (t >= 25.0) & (t <= 38.0)
    assert T[w].min() > 10.0                                     # taut and pulling
    box = np.ones(50) / 50                                        # 1 s moving averages
    avg_T, avg_hat = np.convolve(T[w], box, "valid"), np.convolve(T_hat[w], box, "valid")
    assert np.max(np.abs(avg_hat / avg_T - 1)) < 0.05
