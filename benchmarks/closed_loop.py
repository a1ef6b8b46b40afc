"""Wall time of scenario C1 (noise on, seed 0), Python-stepped against the compiled closed loop.

``python -m benchmarks.closed_loop [--duration 100]`` runs both in one process and prints:

* end to end: ``scenarios.simulate`` against ``closed_loop.simulate_compiled`` from a warm cache;
* the parts: the setup both share (Plant, initial state, the DSVCS with its references from
  ``Schedule.run`` and its pre-drawn errors), ``Plant.run`` stepping the DSVCS, and for the
  compiled path the graph (``build_step``), codegen with the cache load (``compile_rollout``) and
  the rollout by compiled ``mapaccum`` chunks; the first compile into a fresh cache (codegen and C compiler);
* the ratios and the largest state difference between the two runs.
"""
from __future__ import annotations

import argparse
import tempfile
import time
from pathlib import Path

import numpy as np

from tethered_uav import closed_loop as cl
from tethered_uav import scenarios


def _timed(f, *args, **kwargs):
    t0 = time.perf_counter()
    out = f(*args, **kwargs)
    return out, time.perf_counter() - t0


def main(duration: float = 100.0) -> None:
    sc = scenarios.scenario("C1")
    (plant, ctl, x0, hover, t_end), t_setup = _timed(scenarios.setup, sc, seed=0, duration=duration)
    step, t_build = _timed(cl.build_step, plant, ctl)
    with tempfile.TemporaryDirectory() as cold:
        _, t_cold = _timed(cl.compile_rollout, step, Path(cold))
    compiled, t_load = _timed(cl.compile_rollout, step)
    _, t_rollout = _timed(cl.rollout, compiled, plant, ctl, x0, hover, t_end)
    res, t_loop = _timed(plant.run, x0, ctl, t_end, u_a0=hover)
    run, t_compiled = _timed(cl.simulate_compiled, "C1", seed=0, duration=duration)
    (_, ctl, res), t_python = _timed(scenarios.simulate, "C1", seed=0, duration=duration)
    X = np.array(res.x[:len(ctl.log)])
    err = np.max(np.abs(run.rows["x"] - X) / np.maximum(np.abs(X), 1.0))
    print(f"C1, {duration:g} s, noise on, seed 0: {len(X)} control steps, {len(X) * 10} plant steps")
    print("end to end")
    print(f"  Python-stepped (scenarios.simulate)           {t_python:8.3f} s")
    print(f"  compiled, warm cache (simulate_compiled)      {t_compiled:8.3f} s   ratio {t_python / t_compiled:5.1f}")
    print("parts")
    print(f"  shared setup (Plant, DSVCS: Schedule.run)     {t_setup:8.3f} s")
    print(f"  Plant.run stepping the DSVCS                  {t_loop:8.3f} s")
    print(f"  build_step (graph)                            {t_build:8.3f} s")
    print(f"  compile_rollout, warm cache (codegen + load)  {t_load:8.3f} s")
    print(f"  rollout (compiled mapaccum chunks)            {t_rollout:8.3f} s   ratio {t_loop / t_rollout:5.1f}")
    print(f"  compile_rollout, cold cache (codegen + cc)    {t_cold:8.3f} s")
    print(f"status {run.status} / {res.status}; max relative state difference {err:.1e}")


if __name__ == "__main__":
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--duration", type=float, default=100.0)
    main(ap.parse_args().duration)
