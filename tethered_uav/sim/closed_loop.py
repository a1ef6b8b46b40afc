"""The closed loop -- a controller with a CasADi step (``control.base.CompiledController``, e.g. the
DSVCS) and the hybrid plant -- as one CasADi function per control period, rolled out with
``mapaccum`` in compiled C.

``build_step(plant, ctl)`` gives ``cl_step(z, w, q) -> (z_next, row, events)`` for one control
period (``ctl.dt``, made of ``plant.dt`` substeps); the vectors are laid out by ``layouts``:

* ``z``: the plant state and actuators (and with hydro = "bem" the radiation memory's states ``xi``),
  the modes (taut, wet), the last tension, the stop code and time (``hybrid.period``), then the
  controller's own state (``ctl.state``);
* ``w``: the period's first substep index, then the controller's inputs (``ctl.inputs``);
* ``q``: parameters p, environment and actuators (no gust: it is a Python callable);
* ``row``: the plant's state and outputs at the control instant, the command, then the controller's row;
* ``events``: per substep ``hybrid.EVENTS`` (tether switches, the hull's exits and entries).

With a lumped-mass tether (``lumped.LumpedPlant``, ``[tether] model = "lumped"``) the period is
``lumped.period`` (no taut/slack switch; the taut flag follows the line's pull), z carries the line's
state, q its parameters and the row its end tensions, stretch, nodes and hinges.

``rollout`` calls ``compiled.compile_function(cl_step.mapaccum(CHUNK))`` chunk after chunk, on
zero-copy buffers, for a run of any length. p, the environment and the inputs are arguments, so one
library (compiled in a few seconds) serves every parameter set, sea and duration with the same plant
switches and the same wave components at amplitude 0 (``hybrid.fixed_inputs``: built in as constants).
"""
from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path
from typing import NamedTuple

import casadi as ca
import numpy as np

from ..control.base import CompiledController
from ..model.compiled import FastFunction, compile_function, remembered
from ..model.layout import Layout
from . import hybrid, lumped
from .columns import columns
from .lumped import LumpedPlant
from .plant import Plant

AUX_KEYS = ("r_u", "v_u", "uv_b", "Upsilon_im", "zeta_b", "tilt_b")
CHUNK = 50      # control periods per call of the compiled rollout (1 s at 50 Hz)


@dataclass(frozen=True)
class Layouts:
    z: Layout
    w: Layout
    q: Layout
    row: Layout


def layouts(plant: Plant, ctl: CompiledController) -> Layouts:
    """The vectors of ``cl_step`` for one plant and controller; a ``LumpedPlant`` adds the line's state y
    to z, its parameters to q, and the buoy end's tension, the stretch and the interior nodes to the row."""
    nx, lumped = 2 * plant.n, isinstance(plant, LumpedPlant)
    line = (("y", 2 * plant.m),) if lumped else ()
    memory = (("xi", plant.n_xi),) if plant.n_xi else ()
    z = Layout(("x", nx), ("u_a", 4), *memory, *line, ("taut", 1), ("wet", 1), ("T", 1), ("stop", 1), ("t_stop", 1),
               ("c", ctl.state.size))
    w = Layout(("k0", 1), ("ctl", ctl.inputs(np.zeros(1, int)).shape[0]))
    q = Layout(("p", len(plant.p)), ("env", len(plant.env_at(0.0))), ("act", len(plant.act)),
               *((("line", len(plant.line.vector)),) if lumped else ()))
    row = Layout(("x", nx), ("r_u", 3), ("v_u", 3), ("uv_b", 2), ("Upsilon_im", 1), ("zeta_b", 1), ("tilt_b", 2),
                 ("u", 4), ("T", 1), ("taut", 1), ("wet", 1), ("ctl", ctl.row.size),
                 *((("T_b", 1), ("stretch", 1), ("nodes", plant.m), ("ends", 6)) if lumped else ()))
    return Layouts(z, w, q, row)


def build_step(plant: Plant, ctl: CompiledController) -> ca.Function:
    """``cl_step(z, w, q) -> (z_next, row, events)``: one control period of the closed loop."""
    if plant.env.gust is not None:
        raise NotImplementedError("the compiled closed loop takes no gust(t)")
    L, n = layouts(plant, ctl), hybrid.n_sub(ctl.dt, plant.dt)
    z, w, q = ca.MX.sym("z", L.z.size), ca.MX.sym("w", L.w.size), ca.MX.sym("q", L.q.size)
    Z, W, Q = L.z.split(z), L.w.split(w), L.q.split(q)
    t = W["k0"] * plant.dt
    lumped_line = isinstance(plant, LumpedPlant)
    u_c, c_next, ctl_row = _inlined(ctl.step())(t, Z["x"], Z["taut"], Z["c"], W["ctl"],
                                                 ca.vertcat(Q["p"], Q["env"], Q["act"]) if lumped_line else q)
    a = dict(zip(AUX_KEYS, hybrid.aux_outputs(plant.model, plant.fixed, AUX_KEYS)(Z["x"], Q["p"], t, Q["env"])))
    values = {"x": Z["x"], **a, "u": u_c, "T": Z["T"], "taut": Z["taut"], "wet": Z["wet"], "ctl": ctl_row}
    envs, nx = ca.repmat(Q["env"], 1, n), 2 * plant.n
    if lumped_line:
        T_u, T_b, stretch, _, _, H_b, H_u = lumped.line_outputs(plant)(Z["x"], Z["y"], Q["line"], Q["p"], t, Q["env"])
        row = L.row.join({**values, "T": T_u, "T_b": T_b, "stretch": stretch, "nodes": Z["y"][:plant.m],
                          "ends": ca.vertcat(H_b, H_u)})
        zp, y, taut, wet, T, stop, t_stop, events = lumped.period(plant, n)(
            ca.vertcat(Z["x"], Z["u_a"]), Z["y"], Z["taut"], Z["wet"], Z["stop"], Z["t_stop"], u_c, W["k0"], Q["p"],
            envs, Q["act"], Q["line"])
        Z["y"] = y
    else:
        row = L.row.join(values)
        period = plant.period_function(n)
        zp, taut, wet, T, stop, t_stop, events = period(ca.vertcat(Z["x"], Z["u_a"], Z.get("xi", ca.MX(0, 1))),
                                                        Z["taut"], Z["wet"], Z["T"], Z["stop"], Z["t_stop"], u_c,
                                                        W["k0"], Q["p"], envs, Q["act"])
        if plant.n_xi:
            Z["xi"] = zp[nx + 4:]
    Z.update(x=zp[:nx], u_a=zp[nx:nx + 4], taut=taut, wet=wet, T=T, stop=stop, t_stop=t_stop, c=c_next)
    # no MX cse here: it leaves the generated C as it is (C1, C2, E5, lumped) and took 30 ms of every build
    return ca.Function("cl_step", [z, w, q], [L.z.join(Z), row, events], ["z", "w", "q"], ["z_next", "row", "events"])


def chunk(ctl: CompiledController) -> int:
    """Control periods per call of the compiled rollout: CHUNK, or one second of a faster controller."""
    return max(CHUNK, int(round(1.0 / ctl.dt)))


def _inlined(f: ca.Function) -> ca.Function:
    """f expanded to one SX graph with its common subexpressions shared (the generated functions it calls
    inlined; the same values)."""
    f = f.expand()
    ins = f.sx_in()
    return ca.Function(f.name(), ins, f.call(ins), f.name_in(), f.name_out(), {"cse": True})


def rollout_function(step: ca.Function, periods: int = CHUNK) -> ca.Function:
    """``cl_rollout``: ``step`` over ``periods`` control periods (``mapaccum``)."""
    return step.mapaccum("cl_rollout", periods)


def compile_rollout(step: ca.Function, cache_dir: Path | None = None, periods: int = CHUNK,
                    opt: str = "-O3") -> ca.Function:
    """``rollout_function``, compiled (``compiled.compile_function``) at ``opt`` (a plant's ``rollout_opt``)."""
    return compile_function(rollout_function(step, periods), cache_dir, opt)


class Run(NamedTuple):
    """A compiled run: the results columns (``columns.COLUMNS``; with a lumped line also ``T_b`` and
    ``stretch``, and ``line``: its polyline from the buoy's hinge to the UAV's, shape (n, 3, N + 1)),
    how it ended (``Result.status``),
    the mode switches (``Result.switches``), the hull's excursions (``hybrid.excursions``) and the
    rows of ``cl_step`` by name, one per control step (``rows["x"]`` the state at the control
    instants, shape (n, 20); ``rows["ctl"]`` the controller's row)."""
    table: dict[str, np.ndarray]
    status: str
    switches: list[tuple[float, str]]
    rows: dict[str, np.ndarray]
    excursions: dict
    plant: Plant | None = None
    ctl: CompiledController | None = None


def periods(plant: Plant, ctl: CompiledController, t_end: float, chunk: int) -> tuple[int, np.ndarray]:
    """N, the control periods of a run to t_end (as ``Plant.run``), and their indices padded to
    whole chunks of the rollout."""
    N = hybrid.n_periods(t_end, hybrid.n_sub(ctl.dt, plant.dt), plant.dt)
    return N, np.arange(-(-N // chunk) * chunk)


def initial_state(plant: Plant, ctl: CompiledController, x0: np.ndarray, u_a0: np.ndarray) -> np.ndarray:
    """z at t = 0: taut (r = l, r_d = 0) as ``Plant.run`` decides it, the controller at rest."""
    L = layouts(plant, ctl)
    z = np.zeros(L.z.size)
    Z = L.z.split(z)
    Z["x"][:], Z["u_a"][:], Z["c"][:] = x0, u_a0, ctl.initial_state()
    ir, ird, l = plant.names.index("r"), plant.names.index("r_d"), plant.params["l"]
    Z["wet"][:] = float(plant.wet(x0))
    if isinstance(plant, LumpedPlant):         # the line hanging at rest between the hinges, slack
        Z["y"][:] = plant.start(x0)
        return z
    Z["taut"][:] = float(x0[ir] >= l - 1e-9)
    if Z["taut"][0]:
        Z["x"][ir], Z["x"][ird] = l, 0.0
    return z


def step_inputs(plant: Plant, ctl: CompiledController, k: np.ndarray, errors: np.ndarray | None = None) -> np.ndarray:
    """The inputs w of periods k (one column each): first substep, the controller's inputs (with
    the sensor errors ``errors``, default its own)."""
    return np.vstack([k * hybrid.n_sub(ctl.dt, plant.dt), ctl.inputs(k, errors)])


def constants(plant: Plant) -> np.ndarray:
    """The input q: parameters, environment and actuator constants (and a lumped line's parameters)."""
    return np.concatenate([plant.p, plant.env_at(0.0), plant.act,
                           plant.line.vector if isinstance(plant, LumpedPlant) else []])


def rollout(chunk: ca.Function, plant: Plant, ctl: CompiledController, x0: np.ndarray, u_a0: np.ndarray,
            t_end: float, progress: Callable[[float], None] | None = None
            ) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """The N periods of ``Plant.run(x0, ctl, t_end, u_a0=u_a0)`` by ``compile_rollout``'s chunks
    (the last one run past N and cut; none after a validity stop); returns the inputs w and the
    states, rows and events of every period (one column per period, n_sub per period for the
    events). ``progress(t)`` is called after every chunk."""
    L, n_sub, K = layouts(plant, ctl), hybrid.n_sub(ctl.dt, plant.dt), chunk.size2_in(1)
    N, k = periods(plant, ctl, t_end, K)
    w = step_inputs(plant, ctl, k)
    # zero-copy buffers: converting the chunks' arguments and results to and from casadi.DM cost
    # more than the C (C1 authors: 7 ms per chunk against 1.7 ms)
    f = FastFunction(chunk)
    z_in, w_in, q_in = f.inputs
    z_out, rows_out, ev_out = f.outputs
    q_in[...] = constants(plant)[:, None]
    z_in[...] = initial_state(plant, ctl, x0, u_a0)
    zs, rows, events = (np.empty((o.shape[0], len(k) * o.shape[1] // K)) for o in f.outputs)
    c = 0
    for c in range(0, len(k), K):
        w_in[...] = w[:, c:c + K]
        f.eval()
        e = c * n_sub
        zs[:, c:c + K], rows[:, c:c + K], events[:, e:e + K * n_sub] = z_out, rows_out, ev_out
        z_in[...] = z_out[:, -1]
        if progress:
            progress(min(c + K, N) * n_sub * plant.dt)
        if L.z.split(z_in)["stop"][0]:
            break
    n = min(N, c + K)
    return w[:, :N], zs[:, :n], rows[:, :n], events[:, :n * n_sub]


def ending(plant: Plant, ctl: CompiledController, zs: np.ndarray) -> tuple[int, str]:
    """How many periods of the states zs to keep, and how the run ended: cut after the period of
    the first validity violation, with ``Plant.run``'s reason."""
    Z = layouts(plant, ctl).z.split(zs)
    if not np.any(Z["stop"]):
        return zs.shape[1], "completed"
    i = int(np.argmax(Z["stop"][0] != 0))
    t = float(Z["t_stop"][0, i])
    return i + 1, plant.invalid(Z["x"][:, i], t) or f"invalid state at t = {t:.3f} s"


def switches(plant: Plant, ctl: CompiledController, w: np.ndarray, events: np.ndarray, n: int) -> list[tuple[float, str]]:
    """``Result.switches`` of the first n periods, in the order ``Plant.run`` records them (per substep, a
    switch to slack before one to taut)."""
    n_sub = hybrid.n_sub(ctl.dt, plant.dt)
    ev = events[:, :n * n_sub]
    substep = (np.repeat(w[0, :n].astype(int), n_sub) + np.tile(np.arange(n_sub), n)) * plant.dt
    found = [(j, 0, (float(substep[j]), "taut->slack")) for j in np.flatnonzero(ev[0])]
    found += [(j, 1, (float(ev[2, j]), "slack->taut")) for j in np.flatnonzero(ev[1])]
    return [s for _, _, s in sorted(found, key=lambda f: f[:2])]


def simulate(plant: Plant, ctl: CompiledController, x0: np.ndarray, u_a0: np.ndarray, t_end: float,
             cache_dir: Path | None = None, progress: Callable[[float], None] | None = None,
             memo: str | None = None) -> Run:
    """``Plant.run(x0, ctl, t_end, u_a0=u_a0)`` through the compiled closed loop; ``memo``: what built plant and
    ctl, under which the rollout's library is remembered (``compiled.remembered``; None: built every time)."""
    if isinstance(plant, LumpedPlant):
        plant.check_start(x0)
    chunk_ = remembered(memo, lambda: rollout_function(build_step(plant, ctl), chunk(ctl)), cache_dir,
                        plant.rollout_opt)
    w, zs, rows, events = rollout(chunk_, plant, ctl, x0, u_a0, t_end, progress)
    n, status, R, table = finish(plant, ctl, w, zs, rows)
    exc = hybrid.excursions(events[:, :n * hybrid.n_sub(ctl.dt, plant.dt)], plant.dt)
    return Run(table, status, switches(plant, ctl, w, events, n), {k: v if k == "line" else v.T for k, v in R.items()},
               exc, plant, ctl)


def finish(plant: Plant, ctl: CompiledController, w: np.ndarray, zs: np.ndarray, rows: np.ndarray
           ) -> tuple[int, str, dict[str, np.ndarray], dict[str, np.ndarray]]:
    """A rollout's periods kept and its status (``ending``), its rows by name and its results
    columns, from the inputs w, states zs and rows of its periods."""
    n, status = ending(plant, ctl, zs)
    R = layouts(plant, ctl).row.split(rows[:, :n])
    R.update(ctl.row.split(R["ctl"]))
    aux = {k: R[k].T for k in AUX_KEYS}
    table = columns(plant, w[0, :n] * plant.dt, R["x"].T, aux, R["u"].T, R["T"][0], R["taut"][0],
                    ctl.columns(R["ctl"]), R["wet"][0])
    if isinstance(plant, LumpedPlant):
        table.update(T_b=R["T_b"][0], stretch=R["stretch"][0])
        R["line"] = lumped.polyline(R["ends"].T, R["nodes"].T)
    return n, status, R, table
