"""The authors' sensor chain as coded (authors-code.md, "Sensor chain, as coded"), and the replay of
the estimation errors their C1 run logged.

Everything runs at the authors' 500 Hz (``RATE_HZ``), the step of their Simulink model. Conventions
of their file: ``LPF_w`` is w/(s + w) discretised with a zero-order hold,
y[k] = e^(-w/500) y[k-1] + (1 - e^(-w/500)) u[k-1] (from rest, y[0] = 0); the discrete derivative
``D`` is (u[k] - u[k-1])*500 with u[-1] = 0 (Simulink's previous input, initially 0; the first output
is then 0 as well, since every primary error below starts at 0, in the draw and in their log).

The noise sources (``SOURCES``) are Gaussian, zero mean, drawn at their own rate from a seeded numpy
generator (one child stream each, so a longer draw starts with the same samples) and held at 500 Hz
with one slow step of delay: the 500 Hz sample k is n[floor(k/N) - 1], zero for k < N, N = 500/rate.
The 500 Hz attitude source has no such delay (no rate transition): their log's attitude error is
non-zero from its second row, r's and alpha's from their seventh (``test_sensor_chain``). The primary
errors (``source_step``):

    e_r = LPF15(n_r),  e_a = LPF15(n_a) (alpha and varphi),  e_p = 0.5 LPF15(LPF15(n_g)) (x_u, y_u, z_u),
    e_i = LPF60(n_i) (phi_u, theta_u, psi_u)

and the chain (``chain_step``: primary errors in, every error out, ``CHAIN_SIGNALS``):

    r_d  = 0.5 LPF15(LPF15(D e_r)),       r_dd  = 0.3 LPF15(LPF15(D r_d)),
    alpha_d = 0.25 LPF15(LPF15(D e_alpha)),  alpha_dd = 0.5 LPF15(D alpha_d)   (varphi alike),
    x_u_d = 0.25 LPF15(D e_x),            x_u_dd = LPF15(D x_u_d)              (y_u, z_u alike),
    p_u, q_u, r_u = e_phi, e_theta, e_psi (the attitude error, added to the body rates as rad/s),
    psi_b = 0.

Sign: measured = true + error (the project's convention; their logged errors are true minus estimate,
so ``read_replay`` flips them). Both steps are CasADi functions of one 500 Hz sample and their state,
rolled over the sequence with ``mapaccum``. ``authors_chain`` is the entry point: own draws, or the
replayed primary errors of r, alpha, varphi and the attitude, with the GPS part drawn or, given their
run's state, recovered from e_x_b, e_y_b, e_z_b (``recover_gps``: their log has no clean GPS sequence,
e_x_b etc. carry the buoy-position estimate's state-dependent parts).
"""
from __future__ import annotations

import functools
import gzip
import math
import zlib
from pathlib import Path

import casadi as ca
import numpy as np

from ..errors import ResultsFileError, TetheredUAVError
from ..model.compiled import FastFunction

RATE_HZ = 500.0                       # the authors' fixed step, the chain's rate

#: the error columns of ``authors_chain`` (measured = true + error); units m, m/s, m/s^2, rad, rad/s, rad/s^2
CHAIN_SIGNALS: tuple[str, ...] = (
    "r", "r_d", "r_dd",
    "alpha", "alpha_d", "alpha_dd",
    "varphi", "varphi_d", "varphi_dd",
    "x_u", "y_u", "z_u", "x_u_d", "y_u_d", "z_u_d", "x_u_dd", "y_u_dd", "z_u_dd",
    "phi_u", "theta_u", "psi_u", "p_u", "q_u", "r_u",
    "psi_b",
)
#: the chain's input, one 500 Hz sample of the primary errors
PRIMARY: tuple[str, ...] = ("r", "alpha", "varphi", "x_u", "y_u", "z_u", "phi_u", "theta_u", "psi_u")
#: the noise sources: name, variance (m^2 or rad^2), rate (Hz), the primary errors that share one sample
SOURCES: tuple[tuple[str, float, float, tuple[str, ...]], ...] = (
    ("n_r", 1e-3, 100.0, ("r",)),
    ("n_a", 1e-5, 100.0, ("alpha", "varphi")),
    ("n_g", 5e-4, 20.0, ("x_u", "y_u", "z_u")),
    ("n_i", 1e-4, 500.0, ("phi_u", "theta_u", "psi_u")),
)
#: the columns of the authors' log (``C1_sensor_errors.csv.gz``) that replay reads, with our primary error
REPLAY_COLUMNS: dict[str, str] = {"e_r": "r", "e_alpha": "alpha", "e_varphi": "varphi",
                                  "e_phi_u": "phi_u", "e_theta_u": "theta_u", "e_psi_u": "psi_u"}
#: the log's buoy-position errors, from which ``recover_gps`` takes the GPS part
BUOY_COLUMNS = ("e_x_b", "e_y_b", "e_z_b")
#: the columns of their run (``C1.csv``) that ``recover_gps`` reads: the true tether coordinates and UAV position
STATE_COLUMNS = ("t", "r", "alpha_deg", "varphi_deg", "x_u", "y_u", "z_u")


def _lpf(s, u, w: float):
    """LPF_w of the authors' file, one step: (output, next state); the output is the state."""
    a = math.exp(-w / RATE_HZ)
    return s, a * s + (1.0 - a) * u


class _State:
    """The scalar states of one step, made as they are taken: ``lpf`` and ``diff`` take one each
    and record its next value."""

    def __init__(self):
        self.syms, self.next = [], []

    def take(self):
        self.syms.append(ca.SX.sym(f"s{len(self.syms)}"))
        return self.syms[-1]

    def lpf(self, u, w: float):
        y, s_next = _lpf(self.take(), u, w)
        self.next.append(s_next)
        return y

    def diff(self, u):
        """D u: (u - previous u) * 500, the previous u the state (0 at the start)."""
        prev = self.take()
        self.next.append(u)
        return (u - prev) * RATE_HZ


def _build(name: str, n_in: int, body, in_name: str, out_name: str) -> ca.Function:
    u, st = ca.SX.sym(in_name, n_in), _State()
    out = body(st, ca.vertsplit(u))
    s = ca.vertcat(*st.syms)
    return ca.Function(name, [s, u], [ca.vertcat(*st.next), ca.vertcat(*out)], ["s", in_name], ["s_next", out_name])


def _source_body(st: _State, n):
    """The primary errors of the held sources n = (n_r, n_a, n_g, n_i)."""
    n_r, n_a, n_g, n_i = n
    e_r, e_a, e_i = st.lpf(n_r, 15.0), st.lpf(n_a, 15.0), st.lpf(n_i, 60.0)
    e_p = 0.5 * st.lpf(st.lpf(n_g, 15.0), 15.0)
    return [e_r, e_a, e_a, e_p, e_p, e_p, e_i, e_i, e_i]


def _chain_body(st: _State, e):
    """Every error of CHAIN_SIGNALS from the primary errors e (PRIMARY)."""
    p = dict(zip(PRIMARY, e))
    out = {"r": p["r"], "psi_b": 0.0}
    out["r_d"] = 0.5 * st.lpf(st.lpf(st.diff(p["r"]), 15.0), 15.0)
    out["r_dd"] = 0.3 * st.lpf(st.lpf(st.diff(out["r_d"]), 15.0), 15.0)
    for a in ("alpha", "varphi"):
        out[a] = p[a]
        out[f"{a}_d"] = 0.25 * st.lpf(st.lpf(st.diff(p[a]), 15.0), 15.0)
        out[f"{a}_dd"] = 0.5 * st.lpf(st.diff(out[f"{a}_d"]), 15.0)
    for x in ("x_u", "y_u", "z_u"):
        out[x] = p[x]
        out[f"{x}_d"] = 0.25 * st.lpf(st.diff(p[x]), 15.0)
        out[f"{x}_dd"] = st.lpf(st.diff(out[f"{x}_d"]), 15.0)
    for ang, rate in (("phi_u", "p_u"), ("theta_u", "q_u"), ("psi_u", "r_u")):
        out[ang] = out[rate] = p[ang]
    return [out[k] for k in CHAIN_SIGNALS]


def source_step() -> ca.Function:
    """``(s, n) -> (s_next, e)``: one 500 Hz sample of the held noise n = (n_r, n_a, n_g, n_i) to the
    primary errors e (``PRIMARY``); s the filters' states, zero at rest."""
    return _build("sensor_sources", len(SOURCES), _source_body, "n", "e")


def chain_step() -> ca.Function:
    """``(s, e) -> (s_next, err)``: one 500 Hz sample of the primary errors e (``PRIMARY``) to every
    error (``CHAIN_SIGNALS``); s the filters' and differences' states, zero at rest."""
    return _build("sensor_chain", len(PRIMARY), _chain_body, "e", "err")


BLOCK = 1000                          # samples per mapaccum call (a long mapaccum is slow to build)


@functools.cache
def _rolled(which: str) -> ca.Function:
    """``which``'s step (source_step or chain_step) over BLOCK samples: (s0, U) -> (S, Y)."""
    step = {"sources": source_step, "chain": chain_step}[which]()
    return step.mapaccum(step.name() + "_acc", BLOCK)


def _roll(which: str, u: np.ndarray) -> np.ndarray:
    """The step over the rows of u from rest (``mapaccum`` over blocks of BLOCK samples, the state
    carried from block to block), one output row per row of u."""
    f = FastFunction(_rolled(which))
    (s_in, u_in), (s_out, y_out) = f.inputs, f.outputs
    n = len(u)
    out = np.empty((-(-n // BLOCK) * BLOCK, y_out.shape[0]))
    U = np.zeros((len(out), u.shape[1]))
    U[:n] = u
    s_in[...] = 0.0
    for i in range(0, len(U), BLOCK):
        u_in[...] = U[i:i + BLOCK].T
        f.eval()
        out[i:i + BLOCK] = y_out.T
        s_in[...] = s_out[:, -1]
    return out[:n]


def chain(primary: np.ndarray) -> np.ndarray:
    """The chain over a 500 Hz sequence of primary errors, shape (n, len(PRIMARY)) -> (n, len(CHAIN_SIGNALS))."""
    primary = np.asarray(primary, float)
    if primary.ndim != 2 or primary.shape[1] != len(PRIMARY):
        raise ValueError(f"chain: expected primary errors of shape (n, {len(PRIMARY)}), got {primary.shape}")
    return _roll("chain", primary)


def held_noise(n_samples: int, seed: int) -> np.ndarray:
    """The sources (``SOURCES``) at 500 Hz, shape (n_samples, 4): drawn at their rates from child
    streams of ``np.random.default_rng(seed)``, held, delayed by one slow step (none at 500 Hz)."""
    streams = np.random.default_rng(seed).spawn(len(SOURCES))
    k, out = np.arange(n_samples), np.zeros((n_samples, len(SOURCES)))
    for j, ((_, var, rate, _), rng) in enumerate(zip(SOURCES, streams)):
        N = round(RATE_HZ / rate)
        delay = 0 if N == 1 else 1
        slow = k // N - delay
        draw = rng.standard_normal(max(int(slow[-1]) + 1, 0) if n_samples else 0) * math.sqrt(var)
        out[slow >= 0, j] = draw[slow[slow >= 0]]
    return out


def primary_errors(n_samples: int, seed: int) -> np.ndarray:
    """Own draw of the primary errors, 500 Hz, shape (n_samples, len(PRIMARY))."""
    return _roll("sources", held_noise(n_samples, seed))


def _bad(path, what: str) -> ResultsFileError:
    return ResultsFileError(f"{path}: {what}")


def _malformed(path, opener, names: list[str], cols: list[int]) -> str | None:
    """The first data row of a CSV that numpy could not read, and why."""
    with opener(path, "rt", encoding="utf-8") as f:
        f.readline()
        for i, line in enumerate(f, 1):
            fields = line.rstrip("\r\n").split(",")
            if len(fields) != len(names):
                return f"data row {i} has {len(fields)} fields, the header {len(names)}"
            for j in cols:
                try:
                    float(fields[j])
                except ValueError:
                    return f"data row {i}, column {names[j]}: {fields[j].strip()!r} is not a number"
    return None


def _read_columns(path: str | Path, columns: tuple[str, ...], what: str) -> np.ndarray:
    """The named columns of a CSV (gzip or not), all finite; a file that cannot be read, misses a column
    or holds a non-number or a non-finite value raises ``ResultsFileError`` (one line naming the file)."""
    path = Path(path)
    opener = gzip.open if path.suffix == ".gz" else open
    try:
        with opener(path, "rt", encoding="utf-8") as f:
            header = f.readline().strip()
            if not header:
                raise _bad(path, f"empty file, expected a header line {','.join(columns[:3])},...")
            names = [h.strip() for h in header.split(",")]
            missing = [c for c in columns if c not in names]
            if missing:
                raise _bad(path, f"missing column{'s' * (len(missing) > 1)} {', '.join(missing)} (has {', '.join(names)})")
            cols = [names.index(c) for c in columns]
            try:
                data = np.loadtxt(f, delimiter=",", usecols=cols, ndmin=2)
            except ValueError as err:
                raise _bad(path, _malformed(path, opener, names, cols) or f"malformed: {err}") from None
    except FileNotFoundError:
        raise _bad(path, f"no such {what}") from None
    except (OSError, EOFError, zlib.error, UnicodeDecodeError) as err:
        raise _bad(path, f"cannot read the {what}: {getattr(err, 'strerror', None) or err}") from None
    bad = ~np.isfinite(data)
    if bad.any():
        i, j = np.argwhere(bad)[0]
        at = f" (t = {data[i, 0]:g} s)" if j else ""
        raise _bad(path, f"non-finite value {float(data[i, j])} in column {columns[j]}, data row {i + 1}{at}")
    return data


def _read_log(path: str | Path, columns: tuple[str, ...], n_samples: int) -> np.ndarray:
    """The first n_samples rows (500 Hz from t = 0) of the log's columns, as logged (true minus estimate)."""
    data = _read_columns(path, ("t", *columns), "sensor-error file")
    if len(data) < n_samples:
        raise _bad(path, f"{len(data)} rows, the run needs {n_samples} at {RATE_HZ:g} Hz "
                    f"(to t = {(n_samples - 1) / RATE_HZ:g} s)")
    t = data[:n_samples, 0]
    if len(t) and abs(t[0]) > 1e-9:
        raise _bad(path, f"t starts at {t[0]:g} s, expected 0")
    step = np.diff(t)
    off = np.flatnonzero(np.abs(step - 1 / RATE_HZ) > 1e-6)
    if len(off):
        i = int(off[0])
        raise _bad(path, f"not at {RATE_HZ:g} Hz: t steps by {step[i]:g} s to data row {i + 2}, expected {1 / RATE_HZ:g} s")
    return data[:n_samples, 1:]


def read_replay(path: str | Path, n_samples: int) -> np.ndarray:
    """The first n_samples rows (500 Hz) of the authors' logged errors in ``path`` (a CSV, gzip or not,
    with at least the columns t and ``REPLAY_COLUMNS``), as our primary errors of those signals: shape
    (n_samples, len(REPLAY_COLUMNS)), columns ``REPLAY_COLUMNS.values()``, sign flipped (theirs true
    minus estimate, ours measured minus true). A file that cannot be read, misses a column, is not at
    500 Hz from t = 0, holds a non-finite value or fewer than n_samples rows raises ``ResultsFileError``
    (one line naming the file)."""
    return -_read_log(path, tuple(REPLAY_COLUMNS), n_samples)


def gps_per_axis(path: str | Path, state: str | Path, n_samples: int) -> np.ndarray:
    """The UAV position error of the authors' run per axis, 500 Hz, shape (3, n_samples) (theirs: true
    minus estimate), from their log ``path`` and their run's state ``state`` (C1.csv, 50 Hz, interpolated).
    Their buoy estimate is X_b = X_u - R_S2C [r, 0, 0] at the measured r, alpha, varphi (9), so per axis
    e_u = e_b + arm(r, alpha, varphi) - arm(r - e_r, alpha - e_alpha, varphi - e_varphi) (arm from the
    generated ``buoy_from_uav``); e_u also holds their UAV position's lag of one 500 Hz step, dt v_u (v_u
    differenced from the state), which is removed."""
    from ..model.generated import load
    log = _read_log(path, ("e_r", "e_alpha", "e_varphi", *BUOY_COLUMNS), n_samples)
    run = _read_columns(state, STATE_COLUMNS, "state file of the authors' run")
    t = np.arange(n_samples) / RATE_HZ
    if len(run) < 2 or run[0, 0] > 1e-9 or run[-1, 0] < t[-1] - 1e-9 or np.any(np.diff(run[:, 0]) <= 0):
        raise _bad(state, f"its t must increase from 0 to at least {t[-1]:g} s (the run's length)")
    at = lambda col: np.interp(t, run[:, 0], col)                                       # noqa: E731
    s = np.vstack([at(run[:, 1]), np.radians(at(run[:, 2])), at(np.unwrap(np.radians(run[:, 3])))])
    v_u = np.vstack([at(np.gradient(run[:, k], run[:, 0])) for k in (4, 5, 6)])
    arm = load().casadi("buoy_from_uav").map(n_samples)
    zeros, rates = np.zeros((3, n_samples)), np.zeros((3, n_samples))
    minus_arm = lambda q: np.asarray(arm(zeros, zeros, q, rates)[0])                   # noqa: E731
    return log[:, 3:].T + minus_arm(s - log[:, :3].T) - minus_arm(s) - v_u / RATE_HZ


def recover_gps(path: str | Path, state: str | Path, n_samples: int) -> np.ndarray:
    """The GPS position error of the authors' run, 500 Hz, shape (n_samples,) (ours: measured minus true;
    one sample shared by x_u, y_u, z_u), from their log and their run's state (``gps_per_axis``). The three
    axes agree to a tenth of the error (7.5 %, MODEL.md); their mean, run back through the source's two
    low-passes (``gps_source``), is held over each 20 Hz step to within 4 % of the source's spread. The
    recovered source samples are those steps' means, and the error returned is theirs through the
    source's filters, as ``primary_errors`` forms it from a draw."""
    held = gps_source(-gps_per_axis(path, state, n_samples).mean(axis=0))
    N = round(RATE_HZ / SOURCES[2][2])
    steps = -(-len(held) // N)
    means = np.resize(held, steps * N).reshape(steps, N)
    means[-1, len(held) - (steps - 1) * N:] = np.nan                # the last, partial step: its own samples
    noise = np.zeros((n_samples, len(SOURCES)))
    noise[:, 2] = np.repeat(np.nanmean(means, axis=1), N)[:n_samples]
    return _roll("sources", noise)[:, PRIMARY.index("x_u")]


def gps_source(e_p: np.ndarray) -> np.ndarray:
    """The held GPS source n_g at 500 Hz whose 0.5 LPF15(LPF15(.)) is e_p (the inverse of ``_source_body``'s
    GPS row, sample k of the result the held value at k; the last two, which e_p does not determine,
    repeat the one before)."""
    a = math.exp(-15.0 / RATE_HZ)
    inverse = lambda y: (y[1:] - a * y[:-1]) / (1.0 - a)                              # noqa: E731
    n = inverse(inverse(2.0 * np.asarray(e_p, float)))
    return np.concatenate([n, np.repeat(n[-1:], len(e_p) - len(n))])


def authors_chain(n_samples: int, dt: float, seed: int, replay: str | Path | None = None,
                  enabled: bool = True, pad: int = 0, replay_gps: str | Path | None = None) -> np.ndarray:
    """The authors' sensor errors at every control period, shape (n_samples, len(CHAIN_SIGNALS)):
    row k is the chain's 500 Hz sample at t = k dt (dt a whole number of 500 Hz steps; at 500 Hz every
    sample, at 50 Hz every 10th), measured = true + error. ``replay``: the primary errors of r, alpha,
    varphi and the attitude from the authors' log (``read_replay``), the GPS part drawn with ``seed`` or,
    with ``replay_gps`` (their run's state file), recovered from the log (``recover_gps``); otherwise all
    drawn. The last ``pad`` rows may lie past the end of the replay file (they repeat its
    last row: periods drawn past the run, which the run does not use). Zeros if not ``enabled``."""
    n_samples, pad = int(n_samples), int(pad)
    if n_samples < 0 or pad < 0:
        raise ValueError("n_samples and pad must be non-negative")
    step = round(dt * RATE_HZ)
    if step < 1 or abs(step / RATE_HZ - dt) > 1e-9 * max(dt, 1.0):
        raise TetheredUAVError(f"the authors' sensor chain runs at {RATE_HZ:g} Hz: the control period {dt!r} s "
                         f"must be a whole number of {1 / RATE_HZ:g} s steps")
    if not enabled or n_samples == 0:
        return np.zeros((n_samples, len(CHAIN_SIGNALS)))
    n_fast = (n_samples - 1) * step + 1
    e = primary_errors(n_fast, seed)
    if replay:
        n_file = max((n_samples - pad - 1) * step + 1, 1)
        logged = read_replay(replay, n_file)
        if replay_gps:
            gps = recover_gps(replay, replay_gps, n_file)
            logged = np.column_stack([logged, gps, gps, gps])
        logged = np.vstack([logged, np.repeat(logged[-1:], max(n_fast - n_file, 0), axis=0)])[:n_fast]
        cols = [*REPLAY_COLUMNS.values(), *(("x_u", "y_u", "z_u") if replay_gps else ())]
        e[:, [PRIMARY.index(c) for c in cols]] = logged
    return chain(e)[::step]


def columns(errors: np.ndarray) -> dict[str, np.ndarray]:
    """An ``authors_chain`` array as named columns."""
    return dict(zip(CHAIN_SIGNALS, np.asarray(errors).T))


def to_signals(errors: np.ndarray, signals: tuple[str, ...]) -> np.ndarray:
    """The columns ``signals`` (e.g. ``sensors.SIGNALS``, all in CHAIN_SIGNALS) of an ``authors_chain`` array."""
    return np.asarray(errors)[:, [CHAIN_SIGNALS.index(s) for s in signals]]
