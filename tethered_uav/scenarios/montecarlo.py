"""Monte Carlo runs of a scenario through the compiled closed loop (``closed_loop``).

``run(scenario, runs)`` draws one seed per run from ``np.random.SeedSequence(seed)`` (the sensor
errors of ``sensors.draw``) and, with ``spreads``, the parameters of every run from a generator
of its own seed. The closed-loop step is built and compiled once; its inputs (errors,
references, parameters) are arguments, so the same library serves every run. The references
depend on the schedule only: runs without spreads share one computation of them; a run with
drawn parameters is set up from its own configuration, as ``--set plant.NAME=VALUE`` would,
references included (``l`` moves the schedule's approach and pull distances). Every run's draw is
checked (its ranges, ``parameters.validate``) before the first batch; a bad one names its run and seed.

Runs go in batches: one call into C per chunk of 50 control periods advances a whole batch. With
``lanes`` (the default) the runs of a batch are advanced together in the CPU's vector lanes, 8 at a
time with AVX-512 (``model.lanes``: the same C, equal to a run's own to rounding); with
``lanes=False`` one after the other (``Function.map`` over the runs), bit for bit as ``run``. With
``workers > 1`` the batches are shared among that many processes; with ``dask`` they go to the
workers of a Dask distributed cluster. A run's result depends on its seed, its parameters and
``lanes`` only, never on the batching or the workers.

Per run: ``compare.metrics`` of its table and how it ended. ``MonteCarlo.aggregate``: mean and
5-95 % band of every metric; ``MonteCarlo.save`` writes ``montecarlo.json`` and the figure (the
command line also when interrupted, with the runs done: ``interrupted`` and ``runs_requested``).
"""
from __future__ import annotations

import argparse
import contextlib
import difflib
import json
import sys
import threading
import time
import warnings
from dataclasses import dataclass
from functools import lru_cache
from pathlib import Path
from typing import Callable, Iterator, NamedTuple

import casadi as ca
import numpy as np

from ..control.dsvcs import DSVCS
from ..control.sensors import draw
from ..io import compare
from ..io.atomic import check_files, check_folder, save_figure, write_all
from ..model.compiled import FastFunction
from ..model.lanes import LEVEL as LANES_LEVEL
from ..model.lanes import WIDEST, LaneFunction, compile_lanes
from ..model.parameters import ParameterError, validate
from ..sim import closed_loop as cl
from ..sim.columns import finite_rows
from ..sim.plant import Plant, rollout_level
from ..version import __version__
from . import cluster, config, outcome, ranges
from . import run as scenarios
from .cluster import DaskLost, DaskMissing, DaskUnavailable  # noqa: F401 (montecarlo's errors, as before)
from .workers import Terminated

BATCH = 16                   # runs per batch: one map over them per chunk of the rollout
MEMORY = 2 * 1024**3         # bytes the runs' kept series may take (8 bytes per value)
SERIES = ("u_b", "alpha_deg", "alpha_ref_deg", "varphi_deg", "T")     # kept per run, for the figure
KINDS = {"normal": "relative std", "uniform": "lo, hi"}
RUNS = config.Number(1, 10**7, integer=True)
WORKERS = config.Number(1, 256, integer=True)
BATCH_SIZE = config.Number(1, 1024, integer=True, why="runs of one batch are advanced together in memory")


# ---- seeds and parameter spreads -------------------------------------------------------------

def run_seeds(seed: int, runs: int) -> list[int]:
    """The runs' seeds: the first ``runs`` 64-bit words of ``SeedSequence(seed)`` (so the first
    n runs of a larger Monte Carlo are those of a smaller one)."""
    if runs < 1:
        raise config.ConfigError(f"runs must be >= 1, got {runs}")
    return [int(s) for s in np.random.SeedSequence(seed).generate_state(runs, np.uint64)]


def check_spreads(spreads: dict, params: dict[str, float]) -> dict[str, tuple]:
    """Validated spreads ``{name: ("normal", rel_std) | ("uniform", lo, hi)}`` of the parameters
    ``params``, in name order; a ValueError names the first bad entry."""
    return {name: _check_spread(name, spreads[name], params) for name in sorted(spreads)}


def _check_spread(name: str, spec, params: dict[str, float]) -> tuple:
    where = f"spread of {name!r}"
    if name not in params:
        close = difflib.get_close_matches(name, list(params), n=1)
        raise config.ConfigError(f"{where}: no such parameter" + (f" (did you mean {close[0]!r}?)" if close
                                                           else f"; parameters: {', '.join(params)}"))
    kind, *args = spec if isinstance(spec, (tuple, list)) and spec else (spec,)
    if kind not in KINDS:
        raise config.ConfigError(f"{where}: unknown kind {kind!r} (known: normal, uniform)")
    n = 1 if kind == "normal" else 2
    if len(args) != n or not all(isinstance(a, (int, float)) and np.isfinite(a) for a in args):
        raise config.ConfigError(f"{where}: {kind} takes {n} finite number{'s' * (n > 1)} ({KINDS[kind]}), got {list(args)}")
    if kind == "normal" and args[0] < 0:
        raise config.ConfigError(f"{where}: the std must be >= 0")
    if kind == "uniform" and args[0] > args[1]:
        raise config.ConfigError(f"{where}: needs lo <= hi")
    return (kind, *map(float, args))


def parse_spread(text: str) -> tuple[str, tuple]:
    """``NAME=normal:STD`` or ``NAME=uniform:LO:HI`` (the CLI's ``--spread``)."""
    name, sep, spec = text.partition("=")
    kind, *args = spec.split(":")
    try:
        if not sep or not name:
            raise ValueError
        return name.strip(), (kind.strip(), *map(float, args))
    except ValueError:
        raise config.ConfigError(f"--spread {text!r}: expected NAME=normal:STD or NAME=uniform:LO:HI") from None


def draw_params(spreads: dict[str, tuple], base: dict[str, float], seed: int) -> dict[str, float]:
    """One run's parameters: for each spread (in name order) ``base * (1 + std N(0, 1))`` or
    ``U(lo, hi)``, from the first child of ``SeedSequence(seed)`` (independent of the sensor
    errors, which use ``SeedSequence(seed)`` itself)."""
    rng = np.random.default_rng(np.random.SeedSequence(seed).spawn(1)[0])
    out = {}
    for name, (kind, *a) in sorted(spreads.items()):
        out[name] = float(base[name] * (1 + a[0] * rng.standard_normal()) if kind == "normal" else rng.uniform(*a))
    return out


def check_draws(source: str, base: dict[str, float], params: list[dict[str, float]], seeds: list[int]) -> None:
    """Every run's drawn parameters in their ranges (``ranges.PARAMETERS``) and valid together
    (``parameters.validate``), before the first run; one ConfigError names the run and its seed."""
    for i, (drawn, seed) in enumerate(zip(params, seeds)):
        where = f"{source}: run {i} (seed {seed})"
        for name, value in drawn.items():
            ranges.PARAMETERS[name].check(value, f"{where}: drawn parameters.{name}")
        try:
            validate({**base, **drawn})
        except ParameterError as err:
            raise config.ConfigError(f"{where}: drawn {err}") from None


# ---- one batch of runs -------------------------------------------------------------------------

class Batch(NamedTuple):
    """What a worker needs for some runs: the scenario (as validated data), the duration and
    the runs' seeds and drawn parameters."""
    data: str
    source: str
    duration: float | None
    seeds: list[int]
    params: list[dict[str, float]]
    lanes: bool = True


class LanesWarning(UserWarning):
    """The runs cannot be advanced in vector lanes here: one after the other instead (slower)."""


class Outcome(NamedTuple):
    """One run: how it ended, its metrics, the SERIES (NaN after a stop) and its warnings
    (``scenarios.outcome``)."""
    status: str
    metrics: dict[str, float]
    series: dict[str, np.ndarray]
    warnings: list[str]
    lanes: int = 1                       # runs its batch advanced at once (1: one after the other)


@dataclass
class _Context:
    """What every run of a scenario shares: the compiled rollout and the runs without spreads'
    plant, controller (references) and initial state."""
    sc: config.ScenarioConfig
    duration: float | None
    plant: Plant
    ctl: DSVCS
    z0: np.ndarray
    step: ca.Function        # ``closed_loop.build_step``
    chunk: ca.Function
    k: np.ndarray            # the control periods of the rollout, padded to whole chunks
    n: int                   # periods of a run


@lru_cache(maxsize=4)
def _context(data: str, source: str, duration: float | None) -> _Context:
    """Built and compiled once per process and scenario."""
    sc = config.from_data(json.loads(data), source)
    plant, ctl, x0, hover, T = scenarios.setup(sc, duration=duration)
    step = cl.build_step(plant, ctl)
    chunk = cl.compile_rollout(step, opt=plant.rollout_opt)
    n, k = cl.periods(plant, ctl, T, chunk.size2_in(1))
    return _Context(sc, duration, plant, ctl, cl.initial_state(plant, ctl, x0, hover), step, chunk, k, n)


@lru_cache(maxsize=4)
def _lane_function(data: str, source: str, duration: float | None) -> LaneFunction | None:
    """The context's rollout in vector lanes (``compile_lanes`` at its -O1, or ``$TETHERED_UAV_ROLLOUT_OPT``), or
    None with one ``LanesWarning``."""
    ctx = _context(data, source, duration)
    try:
        return compile_lanes(cl.rollout_function(ctx.step, ctx.chunk.size2_in(1)), opt=rollout_level(LANES_LEVEL))
    except (OSError, RuntimeError) as err:
        reason = str(err).strip().splitlines()[0] if str(err).strip() else type(err).__name__
        warnings.warn(f"montecarlo: the runs go one after the other, not in vector lanes ({reason})", LanesWarning,
                      stacklevel=2)
        return None


class _Run(NamedTuple):
    """A run's plant, controller (its references), initial z and inputs w (one column a period), q."""
    plant: Plant
    ctl: DSVCS
    z0: np.ndarray
    w: np.ndarray
    q: np.ndarray


def _setup(ctx: _Context, seed: int, params: dict[str, float]) -> _Run:
    """A run's inputs: the shared ones for the scenario's parameters, its own for drawn ones."""
    if params:                       # the run's own configuration: parameters, and the schedule they set
        d = ctx.sc.data
        sc = config.from_data({**d, "plant": {**d.get("plant", {}), **params}}, ctx.sc.source)   # as --set plant.K
        plant, ctl, x0, hover, _ = scenarios.setup(sc, seed=seed, duration=ctx.duration)
        z0, errors = cl.initial_state(plant, ctl, x0, hover), ctl.errors
    else:
        plant, ctl, z0 = ctx.plant, ctx.ctl, ctx.z0
        errors = draw(ctl.sensors, len(ctl.errors), seed)
    return _Run(plant, ctl, z0, cl.step_inputs(plant, ctl, ctx.k, errors), cl.constants(plant))


_SCRATCH = threading.local()


def _scratch(*shapes: tuple[int, ...]) -> list[np.ndarray]:
    """Arrays of these shapes, the same ones on every call of this thread with the same shapes: a rollout's
    states and rows (C1's 16 runs: 66 MB) would otherwise be new memory for every batch, and the first writes
    into new pages cost more than the C of the runs (the authors' preset: 155 ms a run). Valid until the
    thread's next call."""
    if getattr(_SCRATCH, "shapes", None) != shapes:
        _SCRATCH.shapes, _SCRATCH.arrays = shapes, [np.empty(s) for s in shapes]
    return _SCRATCH.arrays


def _rollout(chunk: ca.Function, z: np.ndarray, W: np.ndarray, q: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """B runs at once, chunk after chunk: z (nz, B), W (nw, B, periods), q (nq, B) -> the states
    and rows of every period, (nz, B, periods) and (nrow, B, periods) (``_scratch``)."""
    B, K, n = z.shape[1], chunk.size2_in(1), W.shape[2]
    f = FastFunction(chunk.map(B))
    z_in, w_in, q_in = f.inputs
    z_in[...], q_in[...] = z.reshape(z_in.shape), np.repeat(q, K, axis=1)
    zs, rows = _scratch((chunk.size1_out(0), B, n), (chunk.size1_out(1), B, n))
    for c in range(0, n, K):
        w_in[...] = W[:, :, c:c + K].reshape(len(W), B * K)
        f.eval()
        zs[:, :, c:c + K], rows[:, :, c:c + K] = (f.outputs[i].reshape(-1, B, K) for i in (0, 1))
        z_in[...] = zs[:, :, c + K - 1].reshape(z_in.shape)
    return zs, rows


def _lane_rollout(f: LaneFunction, z: np.ndarray, W: np.ndarray, q: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """``_rollout`` with f: the runs in groups of ``f.lanes``, the last one filled up with copies of its last run.
    The results are views of period-major arrays (``_scratch``), which the chunks fill in whole blocks."""
    (z_in, w_in, q_in), (z_out, rows_out, _) = f.inputs, f.outputs
    B, K, n = z.shape[1], w_in.shape[0], W.shape[2]
    zs, rows = _scratch((n, z_out.shape[1], B), (n, rows_out.shape[1], B))
    Wt = W.transpose(2, 0, 1)
    for kept, runs in f.groups(B):
        z_in[0], q_in[...] = z[:, runs], q[None, :, runs]
        k = kept.stop - kept.start
        for c in range(0, n, K):
            w_in[...] = Wt[c:c + K][:, :, runs]
            f.eval()
            zs[c:c + K, :, kept], rows[c:c + K, :, kept] = z_out[:, :, :k], rows_out[:, :, :k]
            z_in[0] = z_out[-1]
    return zs.transpose(1, 2, 0), rows.transpose(1, 2, 0)


def _outcome(ctx: _Context, run: _Run, zs: np.ndarray, rows: np.ndarray, lanes: int) -> Outcome:
    """A run's status, metrics and series from its states and rows, as ``closed_loop.simulate``."""
    n, status, _, table = cl.finish(run.plant, run.ctl, run.w, zs[:, :ctx.n], rows[:, :ctx.n])
    finite, why = finite_rows(table)                 # completed only if every value is finite
    if why and status == "completed":
        n, status, table = finite, why, {k: v[:finite] for k, v in table.items()}
    series = {s: np.pad(table[s], (0, ctx.n - n), constant_values=np.nan) for s in SERIES}
    found = outcome.warnings(table, run.ctl.schedule.p.t_velocity, scenarios.u1_limit(run.plant, run.ctl))
    return Outcome(status, compare.metrics(table), series, found, lanes)


def run_batch(batch: Batch) -> list[Outcome]:
    """The runs of one batch (here, in a worker process or on a Dask worker)."""
    key = (batch.data, batch.source, batch.duration)
    ctx, f = _context(*key), _lane_function(*key) if batch.lanes else None
    f = f and f.new()                        # buffers of this call's own: batches may run in threads (Dask)
    runs = [_setup(ctx, s, p) for s, p in zip(batch.seeds, batch.params)]
    inputs = (np.stack([getattr(r, k) for r in runs], 1) for k in ("z0", "w", "q"))
    zs, rows = _lane_rollout(f, *inputs) if f else _rollout(ctx.chunk, *inputs)
    return [_outcome(ctx, r, zs[:, b], rows[:, b], f.lanes if f else 1) for b, r in enumerate(runs)]


# ---- executing the batches ------------------------------------------------------------------------

def _batches(batches: list[Batch], workers: int, dask: str | None) -> Iterator[list[Outcome]]:
    """The batches here, in ``workers`` processes or on the Dask cluster at ``dask`` (``cluster.each``), results
    in batch order. (Processes beat ``Function.map(B, "thread", 2)`` on two cores: about 5.5 s against 6.6 s
    for 100 runs of C1, the conversion of the rows to metrics being parallel too.)"""
    ends = np.cumsum([len(b.seeds) for b in batches])
    labels = [f"runs {end - len(b.seeds) + 1}-{end}" for b, end in zip(batches, ends)]
    yield from cluster.each(run_batch, batches, labels, "the runs before them are kept", workers, dask)


# ---- the Monte Carlo ------------------------------------------------------------------------------

@dataclass
class MonteCarlo:
    """The runs of a Monte Carlo: seeds, parameters, status and metrics per run, the SERIES of
    every run on the common time grid ``t`` (rows: runs) and the references of the figure."""
    scenario: str
    seed: int
    duration: float
    spreads: dict[str, tuple]
    seeds: list[int]
    params: list[dict[str, float]]
    status: list[str]
    metrics: list[dict[str, float]]
    t: np.ndarray
    series: dict[str, np.ndarray]
    references: dict[str, np.ndarray]
    warnings: list[list[str]]            # per run (``scenarios.outcome``)
    requested: int | None = None         # runs asked for (more than ``runs``: interrupted)
    scenario_file: dict | None = None    # the scenario's validated content, with its overrides (as a run's JSON)
    lanes: bool = True                   # runs advanced in vector lanes (False: one after the other)
    widths: list[int] | None = None      # per run: the runs its batch advanced at once (1: one after the other)

    @property
    def runs(self) -> int:
        return len(self.seeds)

    @property
    def stopped(self) -> int:
        """Runs stopped by a validity violation."""
        return sum(s != "completed" for s in self.status)

    @property
    def aggregate(self) -> dict[str, dict[str, float | int | None]]:
        """Per metric over the runs where it is defined: mean, 5 and 95 % percentiles, count."""
        out = {}
        for k in self.metrics[0]:
            v = np.array([m[k] for m in self.metrics])
            v = v[np.isfinite(v)]
            out[k] = ({"mean": float(v.mean()), "p5": float(np.percentile(v, 5)), "p95": float(np.percentile(v, 95)),
                       "n": int(v.size)} if v.size else {"mean": None, "p5": None, "p95": None, "n": 0})
        return out

    def band(self, name: str) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """5 %, median and 95 % of a series at every time (over the runs still going)."""
        with warnings.catch_warnings():              # all-NaN columns once every run has stopped
            warnings.simplefilter("ignore", RuntimeWarning)
            p = np.nanpercentile(self.series[name], [5, 50, 95], axis=0)
        return p[0], p[1], p[2]

    def to_json(self) -> dict:
        """What ``montecarlo.json`` holds (NaN as null)."""
        return _finite({"scenario": self.scenario, "runs": self.runs, "seed": self.seed, "duration": self.duration,
                        "spreads": {k: list(v) for k, v in self.spreads.items()}, "stopped": self.stopped,
                        "aggregate": self.aggregate, "package_version": __version__, "warned": self.warned,
                        "runs_requested": self.requested or self.runs,
                        "interrupted": bool(self.requested and self.requested > self.runs),
                        "scenario_file": self.scenario_file, "lanes": self.lanes,
                        "lane_widths": sorted(set(self.widths or [1])),
                        "per_run": [{"seed": s, "parameters": p, "status": st, "metrics": m, "warnings": w}
                                    for s, p, st, m, w in zip(self.seeds, self.params, self.status, self.metrics,
                                                              self.warnings)]})

    @property
    def warned(self) -> int:
        """Completed runs with warnings (a tow lost on the way)."""
        return sum(bool(w) and s == "completed" for s, w in zip(self.status, self.warnings))

    def save(self, out: Path) -> tuple[Path, Path]:
        """Write ``out/montecarlo.json`` and ``out/montecarlo.png``; returns both paths."""
        paths = outputs(Path(out))
        check_files(paths)
        text, fig = json.dumps(self.to_json(), indent=1) + "\n", self.plot()
        write_all([(paths[0], lambda fh: fh.write(text), False),          # both or neither
                   (paths[1], lambda fh: fig.savefig(fh, format="png", dpi=110), True)])
        return paths

    def figure(self, path: Path) -> Path:
        """``plot`` into path."""
        return save_figure(self.plot(), path, dpi=110)

    def plot(self):
        """u_b, alpha, varphi and T over time: median and 5-95 % band, references dashed."""
        from matplotlib.figure import Figure
        panels = [("u_b", "u_b (m/s)", self.references["u_b_ref"]),
                  ("alpha_deg", "alpha (deg)", self.band("alpha_ref_deg")[1]),
                  ("varphi_deg", "varphi (deg)", self.references["varphi_ref_deg"]), ("T", "T (N)", None)]
        fig = Figure(figsize=(9, 10))
        axes = fig.subplots(4, 1, sharex=True)
        for ax, (k, label, ref) in zip(axes, panels):
            lo, med, hi = self.band(k)
            ax.fill_between(self.t, lo, hi, color="C0", alpha=0.3, lw=0, label="5-95 %")
            ax.plot(self.t, med, color="C0", lw=1, label="median")
            if ref is not None:
                ax.plot(self.t, ref, "k--", lw=0.8, label="reference")
            ax.set_ylabel(label)
        axes[0].legend(loc="lower right")
        axes[0].set_title(f"{self.scenario}: {self.runs} runs, seed {self.seed}"
                          + (f", spreads {', '.join(self.spreads)}" if self.spreads else "")
                          + (f", {self.stopped} stopped" if self.stopped else ""))
        axes[-1].set_xlabel("t (s)")
        fig.tight_layout()
        return fig


def _finite(x):
    """JSON-safe: NaN and infinities as null."""
    if isinstance(x, dict):
        return {k: _finite(v) for k, v in x.items()}
    if isinstance(x, list):
        return [_finite(v) for v in x]
    return None if isinstance(x, float) and not np.isfinite(x) else x


def run(scenario: str | Path | config.ScenarioConfig, runs: int, seed: int = 0, spreads: dict | None = None,
        workers: int = 1, dask: str | None = None, duration: float | None = None, batch: int | None = None,
        progress: Callable[[int, int], None] | None = None,
        keep: Callable[[MonteCarlo], None] | None = None, lanes: bool = True) -> MonteCarlo:
    """``runs`` copies of a scenario (name, TOML path or configuration) with seeds from
    ``SeedSequence(seed)`` and optional ``spreads`` (see ``check_spreads``), in batches of
    ``batch`` runs (default: at most BATCH, at least four batches per local worker, whole groups of
    ``lanes.WIDEST`` runs with ``lanes``) on
    ``workers`` local processes or the Dask cluster at ``dask``. ``progress(done, runs)`` is
    called after every batch; ``keep(mc)``, on an interruption (Ctrl-C, SIGTERM, SIGHUP) or a batch
    lost on the Dask cluster (``DaskLost``), with the runs done so far. ``lanes``: the runs of a batch
    advanced together in vector lanes (equal to ``lanes=False`` to rounding), else one after the other
    (bit for bit as ``run``). The results do not depend on ``batch``, ``workers`` or ``dask``."""
    sc = scenario if isinstance(scenario, config.ScenarioConfig) else scenarios.scenario(scenario)
    if sc.control != "dsvcs" or sc.path:         # the compiled DSVCS loop is what runs here
        raise config.ConfigError(f"{sc.source}: montecarlo runs the compiled DSVCS loop; "
                                 f"control = {sc.control!r}{' and a [path]' if sc.path else ''} would be ignored")
    duration = config.arguments(duration=duration)["duration"]
    if dask is not None and not (isinstance(dask, str) and dask.strip()):
        raise config.ConfigError(f"argument dask: expected a scheduler address (tcp://HOST:PORT), got {dask!r}")
    runs, seed = (RUNS.check(runs, "argument runs"), config.SEED.check(seed, "argument seed"))
    workers = WORKERS.check(workers, "argument workers")
    periods = round((sc.duration if duration is None else duration) / DSVCS.dt)
    if runs * periods * len(SERIES) * 8 > MEMORY:
        raise config.ConfigError(f"argument runs: {runs} runs of {periods * DSVCS.dt:g} s keep "
                                 f"{runs * periods * len(SERIES) * 8 / 1024**3:.1f} GiB of series (at most "
                                 f"{MEMORY / 1024**3:g} GiB); use fewer runs or a shorter duration")
    key = (json.dumps(sc.data, sort_keys=True), sc.source, duration)
    ctx = _context(*key)
    spreads = check_spreads(spreads or {}, {k: v for k, v in ctx.plant.params.items() if k in ranges.PARAMETERS})
    seeds = run_seeds(seed, runs)
    params = [draw_params(spreads, ctx.plant.params, s) for s in seeds]
    check_draws(sc.source, ctx.plant.params, params, seeds)
    lanes = config.check(lanes, bool, "argument lanes")
    fill = WIDEST if lanes else 1                # a batch of whole lane groups: no lane idle but the last's
    batch = BATCH_SIZE.check(batch, "argument batch") if batch is not None else (
        BATCH if dask is not None else min(BATCH, -(-runs // (4 * workers * fill)) * fill))
    batches = [Batch(*key, seeds[i:i + batch], params[i:i + batch], lanes) for i in range(0, runs, batch)]
    outcomes: list[Outcome] = []
    refs = ctx.ctl.refs
    collect = lambda: MonteCarlo(                                          # noqa: E731
        sc.name, seed, sc.duration if duration is None else duration, spreads, seeds[:len(outcomes)],
        params[:len(outcomes)], [o.status for o in outcomes], [o.metrics for o in outcomes],
        ctx.k[:ctx.n] * ctx.ctl.dt, {s: np.array([o.series[s] for o in outcomes]) for s in SERIES},
        {"u_b_ref": refs["u_b_ref"][:ctx.n], "varphi_ref_deg": np.degrees(refs["varphi_ref"][:ctx.n])},
        [o.warnings for o in outcomes], runs, sc.data, lanes, [o.lanes for o in outcomes])
    try:
        with contextlib.closing(_batches(batches, workers, dask)) as results:
            for res in results:                      # closed (its workers ended) on any exception
                outcomes += res
                if progress:
                    progress(len(outcomes), runs)
    except (KeyboardInterrupt, Terminated, DaskLost):
        if keep is not None and outcomes:        # the runs done are results: kept, marked interrupted
            keep(collect())
        raise
    return collect()


def outputs(out: Path) -> tuple[Path, Path]:
    """The files ``MonteCarlo.save`` writes into out."""
    return out / "montecarlo.json", out / "montecarlo.png"


# ---- command line ---------------------------------------------------------------------------------

def add_parser(sub) -> None:
    """The ``montecarlo`` subcommand."""
    m = sub.add_parser("montecarlo", help="many runs of a scenario: seeds and parameter spreads, metrics' band")
    m.add_argument("scenario", help="a scenario name (see `list`) or a scenario .toml file")
    m.add_argument("--runs", type=config.option(RUNS), required=True, help="number of runs")
    m.add_argument("--seed", type=config.option(config.SEED), default=0, help="base seed of the runs' seeds (default: 0)")
    m.add_argument("--workers", type=config.option(WORKERS), default=1, help="local worker processes (default: 1)")
    m.add_argument("--duration", type=config.option(config.DURATION), default=None, help="simulated seconds per run")
    m.add_argument("--spread", action="append", default=[], metavar="NAME=KIND:ARGS",
                   help="a parameter spread: m_b=normal:0.05 (relative std) or l=uniform:6.8:7.2 (bounds)")
    m.add_argument("--preset", help="plant, controller and sensor bundle (see `list`; default: the scenario's)")
    m.add_argument("--set", action="append", default=[], metavar="KEY=VALUE",
                   help="override a scenario key, as `run --set` does (e.g. hydro=bem); recorded in montecarlo.json")
    m.add_argument("--dask", metavar="ADDRESS", help="run the batches on this Dask distributed scheduler")
    m.add_argument("--no-lanes", dest="lanes", action="store_false",
                   help="advance the runs one after the other (bit for bit as `run`), not together in the CPU's "
                        "vector lanes (the default; equal to rounding, about 3x faster)")
    m.add_argument("--out", default="out/montecarlo", help="results folder (default: out/montecarlo)")
    m.add_argument("--quiet", action="store_true")


def command(args: argparse.Namespace) -> int:
    """``tethered-uav montecarlo``: run, write montecarlo.json and .png, print the aggregate."""
    spreads: dict[str, tuple] = {}
    for text in args.spread:
        name, spec = parse_spread(text)
        if name in spreads:
            raise config.ConfigError(f"--spread {name}: given twice ({name}={':'.join(map(str, spreads[name]))}, "
                                     f"then {text!r}); give each parameter once")
        spreads[name] = spec
    check_folder(args.out, "--out")
    check_files(outputs(Path(args.out)), "--out")
    t0 = time.perf_counter()
    show = not args.quiet and sys.stderr.isatty()
    bar = (lambda done, n: print(f"\r{args.scenario}: {done}/{n} runs, {time.perf_counter() - t0:.0f} s", end="",
                                 file=sys.stderr, flush=True)) if show else None
    sc = config.load(args.scenario, ([f"preset={args.preset!r}"] if args.preset is not None else []) + args.set)
    mc = run(sc, args.runs, args.seed, spreads, args.workers, args.dask, args.duration, progress=bar,
             keep=lambda done: done.save(Path(args.out)), lanes=args.lanes)      # DaskMissing: one line, exit 2 (cli.main)
    if show:
        print(file=sys.stderr)
    paths = mc.save(Path(args.out))
    if not args.quiet:
        print(f"{mc.scenario}: {mc.runs} runs ({mc.stopped} stopped) in {time.perf_counter() - t0:.1f} s")
        print("| metric | mean | 5 % | 95 % |\n|---|---:|---:|---:|")
        fmt = lambda v: "n/a" if v is None else f"{v:.3f}"            # noqa: E731
        for k, a in mc.aggregate.items():
            print(f"| {k} | {fmt(a['mean'])} | {fmt(a['p5'])} | {fmt(a['p95'])} |")
        print(f"wrote {paths[0]} and {paths[1]}")
    if mc.warned:
        print(f"tethered-uav: warning: {mc.warned} of {mc.runs} completed runs have warnings, e.g. "
              f"{next(w for w in mc.warnings if w)[0]} (montecarlo.json has each run's)", file=sys.stderr)
    if mc.stopped:
        print(f"tethered-uav: {mc.stopped} of {mc.runs} runs stopped (montecarlo.json has each reason)", file=sys.stderr)
        return 3
    return 0
