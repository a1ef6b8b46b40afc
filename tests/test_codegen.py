"""Generated CasADi/C model: agreement with SymPy and the VM, Jacobians, determinism, C build."""
from __future__ import annotations

import json
import shutil

import casadi as ca
import numpy as np
import pytest
import sympy as sp

from derivation import symbols as S
from derivation.generate import block_solve, drift
from derivation.model import build
from tethered_uav.model import compiled
from tethered_uav.model.generated import Waves, generated_dir, load

GEN = generated_dir()
N_STATES = 100


@pytest.fixture(scope="module")
def model():
    return load()


def _random_case(model, rng, slack=False):
    n = 10 if slack else 9
    q = rng.uniform(-0.5, 0.5, n)
    q[2] = rng.uniform(-0.05, 0.1)                    # z_b: buoy partly immersed
    q[3] = rng.uniform(0.2, 1.2)                      # alpha
    q[4] = q[8] = rng.uniform(-np.pi, np.pi)          # varphi, psi_b
    if slack:
        q[9] = rng.uniform(3, 7)                      # r
    x = np.concatenate([q, rng.uniform(-1, 1, n)])
    u = np.array([rng.uniform(30, 100), *rng.uniform(-1, 1, 3)])
    p = model.param_vector()
    env = model.env_vector(Waves(A=(rng.uniform(0, 0.7), 0.2), T=(rng.uniform(4, 8), 3.0),
                                 psi_w=(rng.uniform(-3, 3), 1.0), sigma=(0.5, 0.0)),
                           U_1=1.0, psi_1=rng.uniform(-3, 3), wind=(-5.0, 1.0))
    return x, u, p, float(rng.uniform(0, 50)), env


@pytest.mark.parametrize("name", ["f_taut", "f_slack", "jac_f_taut", "terms_39", "terms_cp", "terms_ur"])
def test_compiled_and_vm_agree(model, name):
    vm = ca.Function.load(str(GEN / f"{name}.casadi"))
    f = model[name]
    assert "CompiledFunction" not in type(vm).__name__
    rng = np.random.default_rng(11)
    for _ in range(N_STATES):
        x, u, p, t, env = _random_case(model, rng, name == "f_slack")
        named = {"x": x, "u": u, "p": p, "t": t, "env": env, "X1": [rng.uniform(3, 7), 0.7, 0.3]}
        args = [named.get(f.name_in(i), rng.uniform(-1, 1, f.size_in(i))) for i in range(f.n_in())]
        for a, b in zip(f.call(args), vm.call(args)):
            a, b = np.asarray(a), np.asarray(b)
            assert np.isfinite(b).all()
            assert np.allclose(a, b, rtol=1e-12, atol=1e-12 * max(1.0, np.abs(b).max()))


def _sympy_system(slack: bool):
    """(x, u, p, t, env) -> (A, b) of the runtime model's residual A z - b from the derivation (z the
    accelerations, and T when taut; linear in z, proved by the split): SymPy's Jacobian and
    substitution, lambdified, shared with the lambdify peer (``benchmarks.baseline``)."""
    from benchmarks.baseline import lambdified
    return lambdified(slack).f


# the SymPy model built once, by the xdist worker of the verify checks (test_derivation)
SHARES_THE_SYMPY_MODEL = pytest.mark.xdist_group("verify")


@pytest.mark.slow
@SHARES_THE_SYMPY_MODEL
@pytest.mark.parametrize("slack", [False, True])
def test_compiled_solution_satisfies_the_sympy_equations(model, slack):
    """xdot (and T) from the C code make the SymPy residual vanish, to 1e-12 relative."""
    system = _sympy_system(slack)
    f = model["f_slack" if slack else "f_taut"]
    rng = np.random.default_rng(12)
    n = 10 if slack else 9
    for _ in range(N_STATES):
        x, u, p, t, env = _random_case(model, rng, slack)
        out = f.call([x, u, p, t, env])
        z = np.asarray(out[0]).ravel()[n:]
        if not slack:
            z = np.append(z, float(out[1]))
        A, b = (np.asarray(a, float) for a in system(x, u, p, t, env))
        assert np.abs(A @ z - b.ravel()).max() <= 1e-12 * max(1.0, np.abs(b).max())


@pytest.mark.parametrize("name", ["f_taut", "f_slack"])
def test_jacobians_match_central_differences(model, name):
    f, jac = model[name], model["jac_" + name]
    rng = np.random.default_rng(13)
    for _ in range(10):
        x, u, p, t, env = _random_case(model, rng, name == "f_slack")
        Jx, Ju = (np.asarray(J) for J in jac(x, u, p, t, env))
        for J, arg, k in ((Jx, x, 0), (Ju, u, 1)):
            fd = np.zeros_like(J)
            for i in range(arg.size):
                h = 1e-6 * max(1.0, abs(arg[i]))
                hi, lo = arg.copy(), arg.copy()
                hi[i] += h
                lo[i] -= h
                call = lambda a: np.asarray(f.call([*(a if j == k else v for j, v in enumerate((x, u))), p, t, env])[0]).ravel()
                fd[:, i] = (call(hi) - call(lo)) / (2 * h)
            assert np.abs(J - fd).max() <= 1e-6 * max(1.0, np.abs(J).max())


@pytest.mark.slow
@SHARES_THE_SYMPY_MODEL
def test_terms_39_match_sympy(model):
    m = build(False)
    args = list(m.coords) + list(m.rates) + [S.u1, S.u2, S.u3, S.u4, S.T] + list(S.p) + [S.t] + list(S.ENV)
    ref = sp.lambdify(args, [m.M, m.C, m.D, m.G, m.tau(), m.q_tilde], "numpy", cse=True)
    rng = np.random.default_rng(14)
    for _ in range(N_STATES):
        q = rng.uniform(-0.5, 0.5, 11)
        qd = rng.uniform(-1, 1, 11)
        u, T = rng.uniform(-1, 1, 4) + [50, 0, 0, 0], rng.uniform(0, 50)
        _, _, p, t, env = _random_case(model, rng)
        got = model["terms_39"](q, qd, u, T, p, t, env)
        want = ref(*q, *qd, *u, T, *p, t, *env)
        for a, b in zip(got, want):
            b = np.asarray(b, float).reshape(np.asarray(a).shape)
            assert np.allclose(np.asarray(a), b, rtol=1e-12, atol=1e-12 * max(1.0, np.abs(b).max()))


@pytest.mark.slow
@SHARES_THE_SYMPY_MODEL          # and the regeneration, with test_derivation's verification
def test_committed_generated_files_match_a_fresh_regeneration_and_drift_is_seen(tmp_path, fresh_generated):
    copy = tmp_path / "generated"
    shutil.copytree(GEN, copy)
    with open(copy / "f_taut.casadi", "ab") as fh:
        fh.write(b"\n")
    (copy / "equations.md").write_text("edited by hand\n")
    with open(copy / "ERRATA.md", "a") as fh:
        fh.write("a judgement edited by hand\n")
    assert drift(GEN, fresh_generated) == []
    assert drift(copy, fresh_generated) == ["ERRATA.md", "equations.md", "f_taut.casadi"]


@pytest.mark.slow
@pytest.mark.skipif(shutil.which("cc") is None, reason="no C compiler")
@pytest.mark.parametrize("group", ["dynamics", "jacobians", "model_terms", "controller_terms", "tether_lumped"])
def test_generated_c_builds_with_strict_warnings(group):
    """The group's library, as the runtime builds it (-std=c99 -Wall -Wextra at the manifest's opt, -O3 by
    default; from the compile cache when the suite has built it already), was compiled without a single warning."""
    listing = GEN / ("tether_lumped.json" if group == "tether_lumped" else "manifest.json")
    opt = json.loads(listing.read_text())["opt"].get(group, "-O3")
    lib = compiled.compile_library(GEN / f"{group}.c", group, compiled.default_cache_dir(), opt=opt)
    assert "-Wall" in compiled.CFLAGS and "-Wextra" in compiled.CFLAGS
    assert compiled.compiler_warnings(lib) == ""


@pytest.mark.skipif(shutil.which("cc") is None, reason="no C compiler")
def test_the_compilers_warnings_are_kept_beside_the_library(tmp_path):
    source = tmp_path / "w.c"
    source.write_text("int f(int a) { int unused; return a; }\n")
    assert "unused" in compiled.compiler_warnings(compiled.compile_library(source, "w", tmp_path))


def test_generated_files_say_do_not_edit():
    for c in GEN.glob("*.c"):
        head = c.read_text()[:400]
        assert "Do not edit" in head and "instructions" in head


def test_block_solve_matches_a_dense_solve():
    """LDL^T on the mass-matrix blocks, the other blocks by ca.solve or division, in an order
    that feeds solved unknowns forward; compared with numpy on random SPD mass matrices."""
    rng = np.random.default_rng(15)
    n_sym = 5                                     # 5 accelerations, then T
    pattern = np.zeros((6, 6), bool)
    pattern[:3, :3] = pattern[3:5, 3:5] = True    # two mass-matrix blocks
    pattern[3, 5] = pattern[5, 0] = pattern[5, 5] = True   # T into row 3; the T row on q_0
    a = ca.SX.sym("a", int(pattern.sum()))
    A = ca.SX(6, 6)
    for k, (i, j) in enumerate(zip(*np.nonzero(pattern))):
        A[int(i), int(j)] = a[k]
    b = ca.SX.sym("b", 6)
    fun = ca.Function("s", [a, b], [block_solve(A, b, n_sym)])
    for _ in range(20):
        M = np.zeros((5, 5))
        for blk in (slice(0, 3), slice(3, 5)):
            G = rng.normal(size=(blk.stop - blk.start,) * 2)
            M[blk, blk] = G @ G.T + 0.1 * np.eye(blk.stop - blk.start)
        full = np.zeros((6, 6))
        full[:5, :5] = M
        full[3, 5], full[5, 0], full[5, 5] = rng.normal(size=3)
        rhs = rng.normal(size=6)
        got = np.asarray(fun(full[pattern], rhs)).ravel()
        np.testing.assert_allclose(got, np.linalg.solve(full, rhs), rtol=1e-10, atol=1e-12)


def test_casadi_helpers_are_static():
    """casadi_sq & co. with external linkage would be PLT calls in the shared library."""
    for c in GEN.glob("*.c"):
        code = c.read_text()
        assert "\ncasadi_real casadi_" not in code, c.name
