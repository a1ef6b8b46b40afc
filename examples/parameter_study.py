"""A parameter study: C1 towed at three surge setpoints, each run compiled.

    python examples/parameter_study.py [DURATION]
"""
from __future__ import annotations

import sys

import numpy as np

import tethered_uav as tu

duration = float(sys.argv[1]) if len(sys.argv) > 1 else 40.0
print("u_b setpoint (m/s)   RMS(u_b - u_b_ref) over t > 20 s (m/s)   mean T (N)")
for u in (3.0, 4.0, 5.0):
    res = tu.run("C1", duration=duration, set=[f"schedule.u_b_setpoint={u}"])
    w = res["t"] > 20.0
    rms = float(np.sqrt(np.mean((res["u_b"][w] - res["u_b_ref"][w]) ** 2)))
    print(f"{u:17.1f}   {rms:10.4f}   {np.mean(res['T'][w]):10.2f}   ({res.status})")
