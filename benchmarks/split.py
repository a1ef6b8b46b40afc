"""Where a compiled C1 rollout's time goes: the plant alone and the controller alone, each compiled as
``mapaccum`` chunks the size of the closed loop's and fed the closed-loop run's own signals (the plant
its commands, the DSVCS its states), so that each computes what it computes inside the loop."""
from __future__ import annotations

import contextlib
import shlex
import shutil
import tempfile
from pathlib import Path

import casadi as ca
import numpy as np

from tethered_uav.model import compiled
from tethered_uav.model.compiled import FastFunction, compile_function
from tethered_uav.scenarios import run as scenarios
from tethered_uav.sim import closed_loop as cl
from tethered_uav.sim import hybrid

from .common import environ, repeat, stats

INLINE_TRIG = Path(__file__).with_name("inline_trig.h")
AGREE = 1e-6        # the largest difference of a half's outputs from the loop's (the controller inlined otherwise: 1e-9)


def _plant_chunk(plant, n: int, K: int) -> FastFunction:
    """``hybrid.period`` (the plant's n substeps, as in the loop) rolled over K periods; the carried
    state [z, taut, wet, T, stop, t_stop], the command and k0 per period."""
    per = plant.period_function(n)
    ins = [ca.MX.sym(per.name_in(i), per.sparsity_in(i)) for i in range(per.n_in())]
    outs = per(*ins)
    f = ca.Function("plant_only", [ca.vertcat(*ins[:6]), *ins[6:]], [ca.vertcat(*outs[:6])])
    return FastFunction(compile_function(f.mapaccum("plant_only_acc", K)))


def _ctl_chunk(ctl, K: int) -> FastFunction:
    """The controller's step, inlined as in ``closed_loop.build_step``, rolled over K periods."""
    st = cl._inlined(ctl.step())
    t, x, taut, c, w, q = st.sx_in()
    u, c_next, row = st.call([t, x, taut, c, w, q])
    f = ca.Function("ctl_only", [c, ca.vertcat(t, taut, w), x, q], [c_next, ca.vertcat(u, row)], {"cse": True})
    return FastFunction(compile_function(f.mapaccum("ctl_only_acc", K)))


def split(preset: str, repeats: int) -> dict:
    """Wall times (min, median) of C1's rollout with ``preset`` and of its plant and controller alone;
    the largest differences of their outputs from the loop's (0: they recompute the loop's values)."""
    sc = scenarios.scenario("C1", [f"preset={preset}"])
    plant, ctl, x0, hover, T_end = scenarios.setup(sc, seed=0)
    K, n = cl.chunk(ctl), hybrid.n_sub(ctl.dt, plant.dt)
    chunk = cl.compile_rollout(cl.build_step(plant, ctl), None, K)
    w, zs, rows, _ = cl.rollout(chunk, plant, ctl, x0, hover, T_end)
    t_loop = repeat(lambda: cl.rollout(chunk, plant, ctl, x0, hover, T_end), repeats)
    L = cl.layouts(plant, ctl)
    R, N = L.row.split(rows), w.shape[1] - w.shape[1] % K
    keys = ("x", "u_a", "taut", "wet", "T", "stop", "t_stop")
    Z0 = L.z.split(cl.initial_state(plant, ctl, x0, hover))

    fp = _plant_chunk(plant, n, K)
    fp.inputs[3][...] = plant.p[:, None]
    fp.inputs[4][...] = np.tile(plant.env_at(0.0)[:, None], (1, n * K))
    fp.inputs[5][...] = plant.act[:, None]

    def plant_only() -> np.ndarray:
        fp.inputs[0][...], out = np.concatenate([Z0[k] for k in keys]), []
        for i in range(0, N, K):
            fp.inputs[1][...], fp.inputs[2][...] = R["u"][:, i:i + K], w[:1, i:i + K]
            fp.eval()
            out.append(fp.outputs[0].copy())
            fp.inputs[0][...] = fp.outputs[0][:, -1]
        return np.hstack(out)

    fc = _ctl_chunk(ctl, K)
    fc.inputs[3][...] = cl.constants(plant)[:, None]
    tw = np.vstack([w[0] * plant.dt, R["taut"], w[1:]])

    def ctl_only() -> np.ndarray:
        fc.inputs[0][...], out = ctl.initial_state(), []
        for i in range(0, N, K):
            fc.inputs[1][...], fc.inputs[2][...] = tw[:, i:i + K], R["x"][:, i:i + K]
            fc.eval()
            out.append(fc.outputs[1].copy())
            fc.inputs[0][...] = fc.outputs[0][:, -1]
        return np.hstack(out)

    nx = 2 * plant.n
    d_plant = float(np.max(np.abs(plant_only()[:nx] - zs[:nx, :N])))
    d_ctl = float(np.max(np.abs(ctl_only()[:4] - R["u"][:, :N])))
    if d_plant > AGREE or d_ctl > AGREE:       # timing halves that compute something else would say nothing
        raise RuntimeError(f"{preset}: the halves do not recompute the loop (largest differences: plant state "
                           f"{d_plant:.1e}, command {d_ctl:.1e}, beyond {AGREE:g})")
    return {"preset": preset, "periods": N, "n_sub": n, "chunk": K, "loop": stats(t_loop),
            "plant": stats(repeat(plant_only, repeats)), "ctl": stats(repeat(ctl_only, repeats)),
            "d_plant": d_plant, "d_ctl": d_ctl}


# what a build can still buy, on top of the loop's own (CFLAGS): no libm call for sin and cos (inline_trig.h), the
# flags that trade exactness for speed, and both; the C compiler named by $CC, with these added
BOUNDS = (("as built (CFLAGS)", ()),
          ("sin, cos inline", ("-include", str(INLINE_TRIG))),
          ("-march=native -ffast-math", ("-march=native", "-ffast-math")),
          ("both", ("-march=native", "-ffast-math", "-include", str(INLINE_TRIG))))
COPIES = 3      # the library as built loaded again from copies of its file: where its code lands moves its time


def _compiler_with(flags: tuple[str, ...]) -> contextlib.AbstractContextManager[None]:
    """$CC with flags appended, for the block."""
    return environ("CC", shlex.join([*compiled._compiler("CC"), *flags]))


def bound(repeats: int) -> list[dict]:
    """C1's rollout (tuned preset, seed 0) built as in BOUNDS, each in a fresh cache, and the one as built also
    loaded from COPIES copies of its library file, timed in turns (repeats rounds of one rollout each), with
    the largest state difference of each from the first."""
    plant, ctl, x0, hover, T_end = scenarios.setup(scenarios.scenario("C1"), seed=0)
    step, K = cl.build_step(plant, ctl), cl.chunk(ctl)
    builds, chunks = [], []
    for name, flags in BOUNDS:
        with tempfile.TemporaryDirectory() as tmp, _compiler_with(flags):
            builds.append((name, flags))
            chunks.append(cl.compile_rollout(step, Path(tmp), K))
            if not flags:                       # the same library again, from copies of its file
                lib = next(Path(tmp).glob("cl_rollout-*.so"))
                for k in range(1, COPIES + 1):
                    builds.append((f"{name}, copy {k} of its library", flags))
                    chunks.append(ca.external("cl_rollout", str(shutil.copy(lib, lib.with_name(f"copy{k}.so")))))
    runs = [cl.rollout(c, plant, ctl, x0, hover, T_end)[1] for c in chunks]
    times = [[] for _ in chunks]
    for _ in range(repeats):
        for c, t in zip(chunks, times):
            t.append(repeat(lambda: cl.rollout(c, plant, ctl, x0, hover, T_end), 1)[0])
    nx = 2 * plant.n
    out = [{"build": name, "flags": flags, "rollout": stats(t), "d": float(np.max(np.abs(z[:nx] - runs[0][:nx])))}
           for (name, flags), t, z in zip(builds, times, runs)]
    far = [b["build"] for b in out if b["d"] > AGREE]
    if far:                                     # a build that runs another trajectory bounds nothing
        raise RuntimeError(f"the rollout built with {', '.join(far)} leaves the run as built by more than {AGREE:g}")
    return out
