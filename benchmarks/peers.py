"""Issue 28: the taut runtime model through its peers, beside the generated C.

Every peer takes the derivation's own linear system of the taut model, ``baseline.linear_system``:
A z = b, z = [q_ddot, T], A the reduced mass matrix with the tension column, b the forcing,
exactly as the lambdify + ``solve_ivp`` baseline does; none re-derives anything. The peers:

* ``pydy``: PyDy's ``generate_ode_function`` with A as the mass matrix and b as the right-hand
  side, Cython backend. PyDy wants as many speeds as unknowns, so T rides as the derivative of a
  19th, dummy speed (A and b do not depend on it); u and t are its specifieds, p and env its constants.
* ``jax``: ``sympy.lambdify(modules="jax", cse=True)`` of A and b, ``jnp.linalg.solve``, under
  ``jit``; ``jacfwd`` for the Jacobian; the rollout as ``lax.scan``, the batch as ``vmap`` of it.
* ``numba``: ``njit`` of ``sympy.lambdify(cse=True)`` of A's and b's entries. SymPy's numpy printer
  writes Piecewise as ``select`` and Max as ``reduce(maximum, ...)``, which numba does not compile,
  so the entries are printed by lambdify's ``math`` printer (scalar code, ternaries, builtin max).
* ``lambdify + solve_ivp``: the existing baseline (numpy lambdify, ``np.linalg.solve`` per call);
  its rollout is ``solve_ivp`` RK45 at its default tolerances over the same 100 s.

Ours: the generated ``f_taut`` / ``jac_f_taut`` through ``FastFunction`` (zero-copy), and an RK4
step of the generated ``f_taut`` (its serialized SX) under ``mapaccum`` (rollout), compiled by
``compiled.compile_function`` into a fresh cache (its compile timed); the batch is that rollout's C in
vector lanes (``lanes.compile_lanes``: 8 runs per call with AVX-512), or with ``lanes=False`` its ``map``.
"""
from __future__ import annotations

import tempfile
import time
import timeit
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path

import casadi as ca
import numpy as np

from tethered_uav.model.compiled import compile_function
from tethered_uav.model.generated import Waves, generated_dir, load
from tethered_uav.model.lanes import compile_lanes

from .common import Section, fmt_load, loadavg, say, test_point

H = 0.002              # the plant step of C1
N_STEPS = 50_000       # C1: 100 s at 2 ms
BATCH = 1000
TOL = 1e-10            # agreement with f_taut, relative
N_CHECK = 20           # random states of the agreement check
BATCH_BUDGET = 4.0     # seconds a batch row may take; fewer steps per rollout (scaled) beyond that
ROLL_BUDGET = 8.0      # the same for a single rollout of a peer stepped from Python

Rhs = Callable[..., tuple[np.ndarray, float]]


@dataclass
class Peer:
    """One way of evaluating the model: its RHS, Jacobian, rollout and batch, and what setting it up took."""
    name: str
    rhs: Rhs                                          # (x, u, p, t, env) -> (xdot, T)
    jac: Callable[..., tuple[np.ndarray, np.ndarray]]  # (x, u, p, t, env) -> (df/dx, df/du)
    jac_kind: str
    rollout: Callable[[np.ndarray, np.ndarray, np.ndarray, np.ndarray, int], np.ndarray]    # -> x after n steps
    batch: Callable[[np.ndarray, np.ndarray, np.ndarray, np.ndarray, int], np.ndarray]      # X0 (B, 18) -> X
    setup: dict[str, float] = field(default_factory=dict)
    note: str = ""
    python_stepped: bool = False                     # its rollout loop runs in Python


class PeerMissing(Exception):
    """The peer's package is not installed (or its backend does not build)."""


class Disagreement(SystemExit):
    """A peer's RHS is not the generated f_taut's: nothing is timed."""


def random_states(m, rng: np.random.Generator, k: int) -> list[tuple]:
    """k random taut cases (x, u, p, t, env): buoy partly immersed, waves, current and wind."""
    cases = []
    for _ in range(k):
        q = rng.uniform(-0.5, 0.5, 9)
        q[2] = rng.uniform(-0.05, 0.1)
        q[3] = rng.uniform(0.2, 1.2)
        q[4] = q[8] = rng.uniform(-np.pi, np.pi)
        x = np.concatenate([q, rng.uniform(-1, 1, 9)])
        u = np.array([rng.uniform(30, 100), *rng.uniform(-1, 1, 3)])
        env = m.env_vector(Waves(A=(rng.uniform(0, 0.7), 0.2), T=(rng.uniform(4, 8), 3.0),
                                 psi_w=(rng.uniform(-3, 3), 1.0), sigma=(0.5, 0.0)),
                           U_1=1.0, psi_1=rng.uniform(-3, 3), wind=(-5.0, 1.0))
        cases.append((x, u, m.param_vector(), float(rng.uniform(0, 50)), env))
    return cases


def rel_err(a, b) -> float:
    """|a - b| / max(|b|, tiny), Euclidean norms."""
    a, b = np.ravel(np.asarray(a, float)), np.ravel(np.asarray(b, float))
    return float(np.linalg.norm(a - b) / max(np.linalg.norm(b), 1e-300))


def disagreement(rhs: Rhs, ours: Rhs, cases: list[tuple]) -> float:
    """Largest relative error of xdot and of T of rhs against ours over the cases."""
    worst = 0.0
    for c in cases:
        (xd, T), (xd0, T0) = rhs(*c), ours(*c)
        worst = max(worst, rel_err(xd, xd0), rel_err(T, T0))
    return worst


# ----------------------------------------------------------------------------- shared helpers
def _rk4(f, x, u, p, t, env, h):
    k1 = f(x, u, p, t, env)
    k2 = f(x + h / 2 * k1, u, p, t + h / 2, env)
    k3 = f(x + h / 2 * k2, u, p, t + h / 2, env)
    k4 = f(x + h * k3, u, p, t + h, env)
    return x + h / 6 * (k1 + 2 * k2 + 2 * k3 + k4)


def _python_rollout(rhs: Rhs):
    def rollout(x0, u, p, env, n):
        f = lambda x, u, p, t, env: rhs(x, u, p, t, env)[0]      # noqa: E731
        x, t = np.array(x0, float), 0.0
        for _ in range(n):
            x, t = _rk4(f, x, u, p, t, env, H), t + H
        return x
    return rollout


def _python_batch(rollout):
    return lambda X0, u, p, env, n: np.array([rollout(x0, u, p, env, n) for x0 in X0])


def fd_jacobian(rhs: Rhs):
    """Central differences of rhs in x and u (2 * (18 + 4) calls), as the per-call section's baseline."""
    def jac(x, u, p, t, env, h=1e-6):
        f = lambda x, u: np.array(rhs(x, u, p, t, env)[0])      # noqa: E731  (a copy: rhs may return its buffer)
        dx = np.empty((x.size, x.size))
        du = np.empty((x.size, u.size))
        for j in range(x.size):
            e = np.zeros(x.size)
            e[j] = h
            dx[:, j] = (f(x + e, u) - f(x - e, u)) / (2 * h)
        for j in range(u.size):
            e = np.zeros(u.size)
            e[j] = h * max(1.0, abs(u[j]))
            du[:, j] = (f(x, u + e) - f(x, u - e)) / (2 * e[j])
        return dx, du
    return jac


def _system():
    from .baseline import linear_system
    return linear_system(False)


# ----------------------------------------------------------------------------- ours
def ours(m, cache_dir: Path | None, lanes: bool = True) -> Peer:
    """The generated f_taut (FastFunction) and an RK4 of its SX under mapaccum, compiled; the batch in vector
    lanes (``model.lanes``: its C on 8 runs at a time with AVX-512), or with ``lanes=False`` a ``map``."""
    fast, jfast = m.fast["f_taut"], m.fast["jac_f_taut"]
    xi, ui, pi, ti, ei = fast.inputs
    jxi, jui, jpi, jti, jei = jfast.inputs

    def rhs(x, u, p, t, env):
        """The zero-copy path of the per-call section; the outputs are fast's buffers (valid until its next call)."""
        xi[...], ui[...], pi[...], ti[0], ei[...] = x, u, p, t, env
        fast.eval()
        return fast.outputs[0], fast.outputs[1][0]

    def jac(x, u, p, t, env):
        jxi[...], jui[...], jpi[...], jti[0], jei[...] = x, u, p, t, env
        jfast.eval()
        return jfast.outputs

    f = ca.Function.load(str(generated_dir() / "f_taut.casadi"))
    xt, u, p, env = ca.SX.sym("xt", 19), ca.SX.sym("u", 4), ca.SX.sym("p", f.size1_in(2)), ca.SX.sym("env", f.size1_in(4))
    fx = lambda x, u, p, t, env: f(x, u, p, t, env)[0]      # noqa: E731
    step = ca.Function("rk4_taut", [xt, u, p, env],
                       [ca.vertcat(_rk4(fx, xt[:18], u, p, xt[18], env, H), xt[18] + H)])
    compiled: dict[tuple[int, int], ca.Function] = {}
    setup: dict[str, float] = {}

    def get(n: int, runs: int):
        """The compiled n-step rollout of ``runs`` initial states at once (0: one state; -1: in lanes)."""
        if (n, runs) not in compiled:
            t0 = time.perf_counter()
            roll = step.mapaccum(f"rk4_rollout_{n}", n)
            a = [ca.MX.sym(step.name_in(i), step.sparsity_in(i)) for i in range(4)]   # MX: the loop is not inlined
            last = ca.Function(f"rk4_last_{n}", a, [roll(*a)[:, -1]])
            if runs < 0:
                compiled[n, runs] = compile_lanes(last, cache_dir)
            else:
                g = last.map(f"rk4_batch_{n}_{runs}", "serial", runs, [1, 2, 3], []) if runs else last
                compiled[n, runs] = compile_function(g, cache_dir)
            setup[f"compile {'lanes' if runs < 0 else 'batch' if runs else 'one'} ({n} steps)"] = (
                time.perf_counter() - t0)
        return compiled[n, runs]

    def rollout(x0, u, p, env, n):
        return np.asarray(get(n, 0)(np.r_[x0, 0.0], u, p, env)).ravel()[:18]

    def batch(X0, u, p, env, n):
        X = np.vstack([np.asarray(X0).T, np.zeros((1, len(X0)))])
        return np.asarray(get(n, len(X0))(X, u, p, env))[:18].T

    def lane_batch(X0, u, p, env, n):
        F = get(n, -1)
        x_in, u_in, p_in, e_in = F.inputs
        u_in[0], p_in[0], e_in[0] = (np.repeat(np.asarray(v, float)[:, None], F.lanes, 1) for v in (u, p, env))
        out = np.empty((len(X0), 18))
        for kept, runs in F.groups(len(X0)):
            x_in[0, :18], x_in[0, 18] = np.asarray(X0)[runs].T, 0.0
            F.eval()
            out[kept] = F.outputs[0][0, :18, :kept.stop - kept.start].T
        return out

    name = "ours (generated CasADi C)" if lanes else "ours (generated CasADi C, `map`)"
    return Peer(name, rhs, jac, "generated `jac_f_taut`", rollout, lane_batch if lanes else batch, setup,
                "batch: its runs side by side in the CPU's vector lanes (`model.lanes`), one core" if lanes else "")


# ----------------------------------------------------------------------------- lambdify + solve_ivp
def baseline() -> Peer:
    from .baseline import lambdified
    lam = lambdified(False)
    t_lambdify = lam.t_lambdify - _system().t_split      # its time without the split into A and b

    def rhs(x, u, p, t, env):
        A, b = lam.f(x, u, p, t, env)
        z = np.linalg.solve(A, np.ravel(b))
        return np.concatenate((x[9:], z[:9])), float(z[9])

    def rollout(x0, u, p, env, n):
        from scipy.integrate import solve_ivp
        sol = solve_ivp(lambda t, x: rhs(x, u, p, t, env)[0], (0.0, n * H), x0, method="RK45")
        return sol.y[:, -1]

    return Peer("lambdify + solve_ivp (the existing baseline)", rhs, fd_jacobian(rhs), "central FD (44 calls)",
                rollout, _python_batch(rollout), {"lambdify (numpy)": t_lambdify},
                "rollout: `solve_ivp` RK45, rtol 1e-3, atol 1e-6 (adaptive), over the same simulated time", True)


# ----------------------------------------------------------------------------- PyDy
def pydy() -> Peer:
    try:
        from pydy.codegen.ode_function_generators import generate_ode_function
    except ImportError as err:
        raise PeerMissing(f"pydy is not installed ({err})") from None
    import sympy as sp
    s = _system()
    x, uu, pp, t, env = s.args
    q, qd = x[:9], x[9:]
    dummy = sp.Symbol("T_dummy_speed", real=True)
    t0 = time.perf_counter()
    with tempfile.TemporaryDirectory() as tmp:
        try:
            f = generate_ode_function(s.b, q, [*qd, dummy], [*pp, *env], mass_matrix=s.A,
                                      coordinate_derivatives=sp.Matrix(qd), specifieds=[*uu, t],
                                      generator="cython", tmp_dir=tmp)
        except ImportError as err:
            raise PeerMissing(f"PyDy's Cython backend does not build ({err})") from None
    t_gen = time.perf_counter() - t0

    def rhs(x, u, p, t, env):
        out = f(np.r_[x, 0.0], t, np.r_[u, t], np.r_[p, env]).copy()     # PyDy reuses its output array
        return out[:18], float(out[18])

    roll = _python_rollout(rhs)
    return Peer("PyDy (Cython backend)", rhs, fd_jacobian(rhs), "central FD (44 calls)", roll, _python_batch(roll),
                {"generate_ode_function (codegen + Cython + cc)": t_gen},
                "rollout: RK4 stepped from Python, one generated-function call per stage", True)


# ----------------------------------------------------------------------------- JAX
def jax_peer() -> Peer:
    try:
        import jax
        import jax.numpy as jnp
    except ImportError as err:
        raise PeerMissing(f"jax is not installed ({err})") from None
    import sympy as sp
    jax.config.update("jax_enable_x64", True)
    jax.config.update("jax_platforms", "cpu")
    s = _system()
    t0 = time.perf_counter()
    lam = sp.lambdify(s.args, [s.A, s.b], modules="jax", cse=True, use_imps=False)
    setup = {"lambdify (jax)": time.perf_counter() - t0}

    def f(x, u, p, t, env):
        A, b = lam(x, u, p, t, env)
        z = jnp.linalg.solve(A, b[:, 0])
        return jnp.concatenate([x[9:], z[:9]]), z[9]

    fx = lambda x, u, p, t, env: f(x, u, p, t, env)[0]      # noqa: E731

    def scan(x0, u, p, env, n):
        def body(c, _):
            x, t = c
            return (_rk4(fx, x, u, p, t, env, H), t + H), None
        return jax.lax.scan(body, (x0, 0.0), None, length=n)[0][0]

    f_jit = jax.jit(f)
    jac_jit = jax.jit(jax.jacfwd(fx, argnums=(0, 1)))
    roll_jit = jax.jit(scan, static_argnums=4)
    batch_jit = jax.jit(jax.vmap(scan, in_axes=(0, None, None, None, None)), static_argnums=4)
    first: set = set()

    def timed_first(key, g, *a):
        """Call g; its first call per key (trace + XLA compile + run) goes into setup."""
        if key in first:
            return g(*a)
        t0 = time.perf_counter()
        out = jax.block_until_ready(g(*a))
        setup[f"jit {key} (first call)"] = time.perf_counter() - t0
        first.add(key)
        return out

    def rhs(x, u, p, t, env):
        xd, T = timed_first("rhs", f_jit, x, u, p, t, env)
        return np.asarray(xd), float(T)

    def jac(x, u, p, t, env):
        return tuple(np.asarray(J) for J in timed_first("jacfwd", jac_jit, x, u, p, t, env))

    def rollout(x0, u, p, env, n):
        return np.asarray(timed_first(f"scan ({n} steps)", roll_jit, x0, u, p, env, n))

    def batch(X0, u, p, env, n):
        return np.asarray(timed_first(f"vmap scan ({n} steps)", batch_jit, X0, u, p, env, n))

    return Peer(f"JAX {jax.__version__} (jit, CPU, float64)", rhs, jac, "`jax.jacfwd` under `jit`", rollout, batch, setup,
                "rollout: `lax.scan` of RK4; batch: `vmap` of that over the initial states")


# ----------------------------------------------------------------------------- numba
def numba_peer() -> Peer:
    try:
        import numba
    except ImportError as err:
        raise PeerMissing(f"numba is not installed ({err})") from None
    import sympy as sp
    s = _system()
    t0 = time.perf_counter()
    entries = sp.lambdify(s.args, [*s.A, *s.b], modules="math", cse=True, use_imps=False)
    setup = {"lambdify (math printer)": time.perf_counter() - t0}
    nz = s.A.shape[0]
    k = nz * nz
    lam = numba.njit(entries)

    @numba.njit
    def f(x, u, p, t, env):
        v = lam(x, u, p, t, env)
        A = np.empty((nz, nz))
        b = np.empty(nz)
        for i in range(k):
            A[i // nz, i % nz] = v[i]
        for i in range(nz):
            b[i] = v[k + i]
        z = np.linalg.solve(A, b)
        xd = np.empty(18)
        xd[:9] = x[9:]
        xd[9:] = z[:9]
        return xd, z[9]

    @numba.njit
    def rollout_nb(x0, u, p, env, n):
        x, t = x0.copy(), 0.0
        for _ in range(n):
            k1 = f(x, u, p, t, env)[0]
            k2 = f(x + H / 2 * k1, u, p, t + H / 2, env)[0]
            k3 = f(x + H / 2 * k2, u, p, t + H / 2, env)[0]
            k4 = f(x + H * k3, u, p, t + H, env)[0]
            x = x + H / 6 * (k1 + 2 * k2 + 2 * k3 + k4)
            t += H
        return x

    @numba.njit
    def batch_nb(X0, u, p, env, n):
        out = np.empty_like(X0)
        for i in range(X0.shape[0]):
            out[i] = rollout_nb(X0[i], u, p, env, n)
        return out

    def rhs(x, u, p, t, env):
        if "njit rhs (first call)" not in setup:
            t0 = time.perf_counter()
            f(x, u, p, t, env)
            setup["njit rhs (first call)"] = time.perf_counter() - t0
        xd, T = f(x, u, p, t, env)
        return xd, float(T)

    def compiled_first(key, g):
        def call(*a):
            if key not in setup:
                t0 = time.perf_counter()
                g(*a[:-1], 1)
                setup[key] = time.perf_counter() - t0
            return g(*a)
        return call

    return Peer(f"numba {numba.__version__} (njit)", rhs, fd_jacobian(rhs), "central FD (44 calls) under the njit RHS",
                compiled_first("njit rollout (first call)", rollout_nb), compiled_first("njit batch (first call)", batch_nb),
                setup, "RHS, rollout loop and batch loop all `njit` (one core)")


# ----------------------------------------------------------------------------- timing and the report
def per_call(stmt, min_time: float = 0.2, repeats: int = 5) -> float:
    """Best of ``repeats``, each >= min_time seconds; seconds per call."""
    timer = timeit.Timer(stmt)
    number = 1
    while timer.timeit(number) < min_time:
        number *= 2
    return min(timer.repeat(repeats, number)) / number


PEERS = {"baseline": baseline, "pydy": pydy, "jax": jax_peer, "numba": numba_peer}


def build_peers(only: tuple[str, ...] | None = None) -> tuple[dict[str, Peer], dict[str, str]]:
    """The peers that build here, and why each of the others does not."""
    built, missing = {}, {}
    for key, make in PEERS.items():
        if only and key not in only:
            continue
        try:
            say(f"  building peer {key} ...")
            built[key] = make()
        except PeerMissing as err:
            missing[key] = str(err)
    return built, missing


def _fmt(sec: float) -> str:
    if sec < 1e-6:
        return f"{sec * 1e9:.0f} ns"
    if sec < 1e-3:
        return f"{sec * 1e6:.2f} µs"
    if sec < 1:
        return f"{sec * 1e3:.1f} ms"
    return f"{sec:.2f} s"


def section(batch_budget: float = BATCH_BUDGET) -> Section:
    """The peer table: RHS, Jacobian, a C1-length rollout and a batch of 1000, ratios against ours."""
    la = loadavg()
    say(f"\n== peers: PyDy, JAX, numba, lambdify + solve_ivp (load {fmt_load(la)})")
    m = load()
    x0, u0, p0, _, env0 = test_point(m)
    rng = np.random.default_rng(28)
    cases = random_states(m, rng, N_CHECK)
    X0 = x0 + rng.normal(0.0, 1e-3, (BATCH, 18))
    with tempfile.TemporaryDirectory() as cache:
        ref = ours(m, Path(cache))
        t0 = time.perf_counter()
        s = _system()
        t_sys = time.perf_counter() - t0
        peers, missing = build_peers()

        # --- agreement before anything is timed
        checks = {}
        for key, peer in peers.items():
            err = disagreement(peer.rhs, ref.rhs, cases)
            checks[key] = err
            say(f"  {peer.name}: largest relative difference from f_taut over {N_CHECK} random states {err:.1e}")
            if not err <= TOL:
                raise Disagreement(f"peer {peer.name} disagrees with the generated f_taut: relative difference "
                                   f"{err:.2e} > {TOL:g} at random states; nothing was timed")
        jerr = {key: max(rel_err(a, b) for c in cases[:5] for a, b in zip(peer.jac(*c), ref.jac(*c)))
                for key, peer in peers.items()}

        rows = {"ours": ref, **peers}
        x_ref = ref.rollout(x0, u0, p0, env0, N_STEPS)
        res, finals = {}, {}
        for key, peer in rows.items():
            say(f"  timing {peer.name}")
            res[key], final = _time_rows(peer, (x0, u0, p0, env0), X0, batch_budget)
            if final is not None:
                finals[key] = rel_err(final, x_ref)
            for k, (v, note) in res[key].items():
                say(f"    {k:8s} {_fmt(v)} {note}")
    return _report(la, rows, res, checks, jerr, finals, missing, s, t_sys, x0, u0)


def _scaled(t: float, n: int, runs: int | None = None) -> tuple[float, str]:
    """(t scaled to N_STEPS steps (and BATCH runs), how it was scaled)."""
    factor = N_STEPS / n * (BATCH / runs if runs else 1.0)
    how = [f"{n:,} steps"] * (n != N_STEPS) + [f"{runs} rollouts"] * bool(runs and runs != BATCH)
    return t * factor, (", ".join(how) + f", scaled ×{factor:,.4g}") if how else ""


def _time_rows(peer: Peer, case: tuple, X0: np.ndarray, batch_budget: float) -> tuple[dict, np.ndarray | None]:
    """The four rows of one peer, and its state after a full-length rollout (None if it ran a shorter one).
    A compiled peer's first call (which compiles) is made before it is timed; a Python-stepped peer
    (``python_stepped``) runs fewer steps and rollouts within the budgets, scaled up."""
    x0, u0, p0, env0 = case
    r = {"rhs": (per_call(lambda: peer.rhs(x0, u0, p0, 0.3, env0)), ""),
         "jac": (per_call(lambda: peer.jac(x0, u0, p0, 0.3, env0), repeats=3), "")}
    n = N_STEPS
    if peer.python_stepped:
        n = int(min(N_STEPS, max(50, ROLL_BUDGET / (4 * r["rhs"][0]))))
    if not peer.python_stepped:
        peer.rollout(x0, u0, p0, env0, n)
    final, t_roll = None, float("inf")
    for _ in range(1 if peer.python_stepped else 3):
        t0 = time.perf_counter()
        out = peer.rollout(x0, u0, p0, env0, n)
        t_roll = min(t_roll, time.perf_counter() - t0)
    if n == N_STEPS:
        final = out
    r["rollout"] = _scaled(t_roll, n)
    nb = int(min(N_STEPS, max(10, batch_budget / (BATCH * r["rollout"][0] / N_STEPS))))
    runs = BATCH
    if peer.python_stepped:
        runs = int(min(BATCH, max(1, batch_budget / (r["rollout"][0] * nb / N_STEPS))))
    else:
        peer.batch(X0[:runs], u0, p0, env0, nb)
    t0 = time.perf_counter()
    peer.batch(X0[:runs], u0, p0, env0, nb)
    r["batch"] = _scaled(time.perf_counter() - t0, nb, runs)
    return r, final


def _report(la, rows, res, checks, jerr, finals, missing, s, t_sys, x0, u0) -> Section:
    labels = {"rhs": "one RHS call (xdot, T)", "jac": "one Jacobian (df/dx, df/du)",
              "rollout": f"one {N_STEPS:,}-step RK4 rollout (C1: 100 s at 2 ms)",
              "batch": f"a batch of {BATCH:,} rollouts of {N_STEPS:,} steps"}
    L = ["| row | peer | time | × ours | note |", "|---|---|---:|---:|---|"]
    for row, label in labels.items():
        base = res["ours"][row][0]
        for key, peer in rows.items():
            v, note = res[key][row]
            L.append(f"| {label} | {peer.name} | {_fmt(v)} | {v / base:,.1f} | {note} |")
    setup = ["| peer | setup step | time |", "|---|---|---:|"]
    setup.append(f"| all peers | `baseline.linear_system`: `reduced_residual` + A, b from it | "
                 f"{_fmt(s.t_build)} + {_fmt(s.t_split)} (this run: {_fmt(t_sys)}) |")
    for peer in rows.values():
        for k, v in peer.setup.items():
            setup.append(f"| {peer.name} | {k} | {_fmt(v)} |")
    agree = [f"- {rows[k].name}: RHS {checks[k]:.1e}, Jacobian ({rows[k].jac_kind}) {jerr[k]:.1e}"
             + (f"; state after the {N_STEPS:,}-step rollout {finals[k]:.1e}" if k in finals else "")
             for k in checks]
    notes = [f"- {p.name}: {p.note}" for p in rows.values() if p.note]
    absent = [f"- {k}: not measured — {why}" for k, why in missing.items()]
    md = f"""## Peers (issue 28): the same model through PyDy, JAX and numba

Load average at the start of this section: {fmt_load(la)}.

Every peer evaluates the derivation's own taut system (`benchmarks.baseline.linear_system(False)`:
A, the reduced mass matrix with the tension column, and the forcing b of
`derivation.terms.reduced_residual(False)`), no re-derivation. Before anything was timed each peer's
(xdot, T) was checked against the generated `f_taut` at {N_CHECK} random states (waves, current,
wind; required ≤ {TOL:g} relative, the run stops otherwise). Largest relative differences:

{chr(10).join(agree)}

Test point of the timed rows: the per-call section's (z_b = {x0[2]:g}, alpha = {x0[3]:g}, u = {u0.tolist()},
t = 0.3, one wave component). Rollouts: open loop, u held, h = {H * 1e3:g} ms, from that point; the batch
from {BATCH:,} initial states perturbed by N(0, 1e-3). RHS and Jacobian: `timeit`, best of 5 (3) repeats
of ≥ 0.2 s; rollouts: best of 3 (Python-stepped peers: one); the batch: one call after a first
(compiling) call. A peer's row marked "scaled" ran fewer steps or rollouts (its time budget here:
{BATCH_BUDGET:g} s per batch) and is multiplied up to the full size. Ours' batch runs in vector lanes (one core);
numba's loops are serial too; JAX/XLA may use both cores.

{chr(10).join(L)}

Setup (once per process; compile steps are the first call, which also runs once):

{chr(10).join(setup)}

{chr(10).join(notes)}
{chr(10).join(absent)}
"""
    say(md)
    return Section("peers", md, [], la)


if __name__ == "__main__":
    section()
