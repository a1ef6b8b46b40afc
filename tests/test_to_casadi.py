"""Tests of derivation.to_casadi: values against SymPy at 30 digits, shape, sharing,
determinism of the generated C, and rejection of what cannot be translated."""
from __future__ import annotations

import contextlib
import io
import os
import subprocess
import sys
import textwrap

import casadi as ca
import numpy as np
import pytest
import sympy as sp

from derivation.to_casadi import UnsupportedExpression, to_casadi

x, y, z = sp.symbols("x y z", real=True)
SYMS = (x, y, z)
RTOL = 1e-12
N_RANDOM = 100
H = sp.Rational(1, 2)
f = sp.Function("f")

# (id, expression, extra points (x, y, z) added to the random ones: ties, zeros, axes)
QUADRANTS = [(1.0, 1.0, 0.0), (-1.0, 1.0, 0.0), (-1.0, -1.0, 0.0), (1.0, -1.0, 0.0),
             (0.0, 1.5, 0.0), (0.0, -1.5, 0.0), (-2.0, 0.0, 0.0), (2.0, 0.0, 0.0)]
TIES = [(0.0, 0.0, 0.0), (0.5, 0.5, 0.5), (-1.0, -1.0, 1.0), (1.25, -0.5, -0.5),
        (0.0, 0.75, 0.75), (-0.3, 0.0, 0.0), (1.5, 1.5, 0.0), (0.8, 0.0, 0.2), (-0.5, 1.0, 1.0)]
CASES = [
    ("add_int_rational", x - 2 * y + z / 3 + 7, TIES),
    ("mul_div", x * y / (1 + z**2) - 3 * x / (2 + y**2), TIES),
    ("float_consts", 0.1 * x + 1.5e-3 * y * z - 2.25, TIES),
    ("pi_E", sp.pi * x + sp.E * y - sp.pi / sp.E, TIES),
    ("int_pow_neg_base", x**3 - y**7 / 5 + (z - 3) ** 4, TIES),
    ("neg_int_pow", (x - 3) ** -1 + (y + 3) ** -3 + 2 / (z**2 + 1) ** 2, TIES),
    ("rational_pow", (1 + x**2) ** sp.Rational(3, 2) + (2 + sp.sin(y)) ** sp.Rational(-1, 3)
     + (3 + z) ** sp.Rational(-5, 2), TIES),
    ("sqrt", sp.sqrt(1 + z**2) + 1 / sp.sqrt(1 + x**2 + y**2), TIES),
    ("general_pow", (2 + sp.sin(x)) ** y + (1 + x**2) ** 2.5 + (3 + z) ** (x * y), TIES),
    ("trig", sp.sin(x) * sp.cos(y) + sp.tan(z / 2) + 3, TIES),
    ("inverse_trig", sp.asin(sp.tanh(x)) + sp.acos(y / 3) * sp.atan(x * z), TIES),
    ("hyperbolic", sp.sinh(x) + sp.cosh(y) * sp.tanh(z), TIES),
    ("exp_log", sp.exp(x) * sp.log(2 + y**2) + sp.log(3 + z), TIES),
    ("abs_sign", sp.Abs(x - y) + sp.sign(z) * x + sp.sign(x - y) + 5, TIES),
    ("min_max_3", sp.Min(x, y, z) + 3 * sp.Max(x, 2 * y, z - 1) + sp.Max(x, y, 1), TIES),
    ("atan2", sp.atan2(y, x) + 4, QUADRANTS),
    ("heaviside", sp.Heaviside(x) + 2 * sp.Heaviside(y - z) + 4 * sp.Heaviside(z, 0)
     + 8 * sp.Heaviside(x * y, 1) + 1, TIES),
    ("piecewise", sp.Piecewise((x**2, x < 0), (sp.sin(x), True)) + 2, TIES),
    ("piecewise_nested", sp.Piecewise((sp.Piecewise((y, y > z), (z, True)), x >= 0),
                                      (-x, True)) + 3, TIES),
    ("piecewise_logic", sp.Piecewise((1, sp.And(x > 0, y <= 0)),
                                     (2, sp.Or(sp.Eq(x, y), sp.Ne(z, 0) & (z > 1))),
                                     (3, y >= 1),  # sympy rewrites Not(relational) itself:
                                     (4, sp.Not(sp.And(x < 0.5, z > 0))), (5, True)), TIES),
    ("piecewise_no_default", sp.Piecewise((x + 10, x > -10)), TIES),
    ("shared", sp.sin(x + y) ** 2 * sp.cos(x + y) + sp.exp(sp.sin(x + y)) + 2, TIES),
]


def points(extra) -> np.ndarray:
    rng = np.random.default_rng(20241213)
    return np.vstack([rng.uniform(-2.0, 2.0, size=(N_RANDOM, 3)), np.array(extra, float)])


def casadi_values(expr, pts: np.ndarray, cls=ca.SX) -> np.ndarray:
    syms = [cls.sym(s.name) for s in SYMS]
    fun = ca.Function("f", syms, [to_casadi(expr, dict(zip(SYMS, syms)))])
    return np.array(fun.map(len(pts))(*pts.T)).ravel()


def sympy_value(expr, p) -> float:
    exact = {s: sp.Float(float(v), 30) for s, v in zip(SYMS, p)}  # doubles are exact at 30 digits
    return float(expr.xreplace(exact).evalf(30))


def assert_close(got: np.ndarray, expr, pts: np.ndarray) -> None:
    for g, p in zip(got, pts):
        ref = sympy_value(expr, p)
        assert abs(g - ref) <= RTOL * abs(ref), f"{expr} at {tuple(p)}: casadi {g!r}, sympy {ref!r}"


@pytest.mark.parametrize("expr,extra", [c[1:] for c in CASES], ids=[c[0] for c in CASES])
def test_values_match_sympy(expr, extra):
    pts = points(extra)
    assert_close(casadi_values(expr, pts), expr, pts)


@pytest.mark.parametrize("name", ["general_pow", "piecewise_logic", "heaviside", "min_max_3"])
def test_values_match_sympy_mx(name):
    _, expr, extra = next(c for c in CASES if c[0] == name)
    pts = points(extra)[::5]
    assert_close(casadi_values(expr, pts, ca.MX), expr, pts)


def test_comparison_is_not_vacuous():
    pts = points(TIES)[:10]
    with pytest.raises(AssertionError):  # a wrong translation (or a NaN) must be caught
        assert_close(casadi_values(sp.sin(x) + 1e-11, pts), sp.sin(x), pts)
    with pytest.raises(AssertionError):
        assert_close(np.full(len(pts), np.nan), sp.sin(x), pts)


def test_piecewise_without_default_is_nan_outside():
    pts = np.array([[-1.0, 0, 0], [0.0, 0, 0], [2.0, 0, 0]])
    expr = sp.Piecewise((x, x > 0), (x**2, x < -0.5))
    got = casadi_values(expr, pts)
    np.testing.assert_array_equal(got, [1.0, np.nan, 2.0])
    assert expr.subs(x, 0) is sp.nan  # SymPy's own value where no condition holds


def test_atan2_quadrants():
    pts = np.array(QUADRANTS[:4])
    got = casadi_values(sp.atan2(y, x), pts)
    np.testing.assert_allclose(got, [np.pi / 4, 3 * np.pi / 4, -3 * np.pi / 4, -np.pi / 4],
                               rtol=RTOL)
    assert_close(got, sp.atan2(y, x), pts)


def test_heaviside_convention():
    pts = np.array([[0.0, 0, 0], [1e-300, 0, 0], [-1e-300, 0, 0], [3.0, 0, 0], [-3.0, 0, 0]])
    np.testing.assert_array_equal(casadi_values(sp.Heaviside(x), pts), [0.5, 1, 0, 1, 0])
    np.testing.assert_array_equal(casadi_values(sp.Heaviside(x, 0), pts), [0, 1, 0, 1, 0])
    np.testing.assert_array_equal(casadi_values(sp.Heaviside(x, 1), pts), [1, 1, 0, 1, 0])
    assert sp.Heaviside(0) == H  # the convention is SymPy's own default


def test_boolean_constants_and_constant_outputs():
    X = ca.SX.sym("x")
    consts = [sp.true, sp.false, sp.Integer(3), sp.Rational(2, 7), sp.pi, sp.E, sp.Float(0.1),
              sp.Float("1e-300"), sp.Float(2.0**0.5), sp.Integer(-7) / 10**20]
    out = to_casadi(consts, {x: X})
    assert isinstance(out, ca.SX) and out.shape == (len(consts), 1)
    np.testing.assert_array_equal(  # exact: float(Float), p/q correctly rounded
        np.array(ca.evalf(out)).ravel(),
        [1.0, 0.0, 3.0, 2 / 7, np.pi, np.e, 0.1, 1e-300, 2.0**0.5, -7 / 10**20])
    assert isinstance(to_casadi(sp.Integer(2), {x: ca.MX.sym("x")}), ca.MX)


def test_matrix_keeps_shape_and_is_dense():
    X, Y = ca.SX.sym("x"), ca.SX.sym("y")
    m = sp.Matrix([[x, 0, sp.sin(y)], [x * y, y**2, 0]])
    out = to_casadi(m, {x: X, y: Y})
    assert out.shape == (2, 3) and out.nnz() == 6
    val = np.array(ca.Function("m", [X, Y], [out])(0.5, -2.0))
    np.testing.assert_allclose(val, np.array(m.subs({x: 0.5, y: -2.0}), dtype=float), rtol=RTOL)
    col = to_casadi([x, y, x + y], {x: X, y: Y})
    assert col.shape == (3, 1) and to_casadi(x, {x: X}).shape == (1, 1)


def test_cse_shares_subexpressions():
    X, Y = ca.SX.sym("x"), ca.SX.sym("y")
    inner = sp.sin(sp.sin(x + y) * sp.cos(x * y) + sp.exp(x - y) / (1 + x**2)
                   + sp.sqrt(1 + y**2) * sp.atan(x))
    expr = sp.Add(*[sp.cos(k * inner) for k in range(1, 16)])  # k * inner stays a product
    shared = ca.Function("s", [X, Y], [to_casadi(expr, {x: X, y: Y})])
    mods = [{"sin": ca.sin, "cos": ca.cos, "exp": ca.exp, "sqrt": ca.sqrt, "atan": ca.atan}]
    naive = ca.Function("n", [X, Y], [sp.lambdify((x, y), expr, modules=mods)(X, Y)])
    assert 3 * shared.n_instructions() < naive.n_instructions()
    np.testing.assert_allclose(float(shared(0.3, -0.8)), float(naive(0.3, -0.8)), rtol=1e-13)
    # across a batch: sin(x + y) is built once for all outputs
    batch = ca.Function("b", [X, Y], [to_casadi([k * sp.sin(x + y) ** k for k in range(1, 6)],
                                                {x: X, y: Y})])
    ops = [batch.instruction_id(k) for k in range(batch.n_instructions())]
    assert ops.count(ca.OP_SIN) == 1 and ops.count(ca.OP_ADD) == 1


DETERMINISM_SCRIPT = textwrap.dedent("""
    import sys
    import casadi as ca, sympy as sp
    from derivation.to_casadi import to_casadi
    x, y, z = sp.symbols("x y z", real=True)
    s = sp.sin(x + y) * sp.exp(z) + sp.Min(x, y, z) * sp.Max(z, x * y, 1)
    exprs = sp.Matrix([[s**2 + sp.cos(s) * sp.Heaviside(x - z), sp.atan2(s, x)],
                       [sp.Piecewise((s, sp.And(x > y, sp.Or(z < 0, sp.Eq(y, 1)))),
                                     (sp.Piecewise((x * y * z, z >= x), (s / (1 + x**2), True)),
                                      sp.Ne(x, z)), (0, True)),
                        (x * y + y * z + z * x) ** 3 + sp.sqrt(1 + (x * y + z) ** 2)]])
    syms = [ca.SX.sym(n) for n in "xyz"]
    fun = ca.Function("g", syms, [to_casadi(exprs, dict(zip((x, y, z), syms)))])
    cg = ca.CodeGenerator("g.c")
    cg.add(fun)
    sys.stdout.write(cg.dump())
""")


def _generate_here(script: str) -> str:
    buf = io.StringIO()
    with contextlib.redirect_stdout(buf):
        exec(script, {})
    return buf.getvalue()


def test_generated_c_is_deterministic():
    script = DETERMINISM_SCRIPT
    here = _generate_here(script)
    assert "casadi_real" in here and len(here) > 2000
    assert _generate_here(script) == here  # translated again in this process
    for seed in ("1", "987654"):  # and under other string-hash seeds
        env = dict(os.environ, PYTHONHASHSEED=seed)
        done = subprocess.run([sys.executable, "-c", script], capture_output=True, text=True, env=env)
        assert done.returncode == 0, done.stderr
        assert done.stdout == here, f"generated C differs under PYTHONHASHSEED={seed}"


UNSUPPORTED = [
    (sp.Derivative(f(x), x) + y, "Derivative(f(x), x)", "Derivative"),
    (f(x) * 2, "f(x)", "undefined function"),
    (sp.Integral(sp.sin(x), x), "Integral(sin(x), x)", "Integral"),
    # cse would rewrite this one to Integral(x0, x): the message must quote the caller's text
    (sp.Integral(sp.sin(x + y), x) + sp.cos(sp.sin(x + y)), "Integral(sin(x + y), x)", "Integral"),
    (x + sp.I * y, "I", "ImaginaryUnit"),
    (sp.zoo * x, "zoo", "ComplexInfinity"),
    (sp.nan, "nan", "NaN"),
    (sp.oo + x, "oo", "Infinity"),
    (sp.floor(x) + 1, "floor(x)", "floor"),
    (sp.Piecewise((x, sp.Xor(x > 0, y > 0)), (y, True)), "(x > 0) ^ (y > 0)", "Xor"),
    (sp.Matrix([[x, sp.sec(y)]]), "sec(y)", "sec"),
    ([x, sp.sin(sp.Derivative(f(y), y))], "Derivative(f(y), y)", "Derivative"),
]


@pytest.mark.parametrize("expr,text,kind", UNSUPPORTED, ids=[u[1] for u in UNSUPPORTED])
def test_unsupported_raises(expr, text, kind):
    inputs = {x: ca.SX.sym("x"), y: ca.SX.sym("y")}
    with pytest.raises(UnsupportedExpression) as info:
        to_casadi(expr, inputs)
    assert text in str(info.value) and kind in str(info.value)
    assert isinstance(info.value, ValueError)


def test_missing_input_symbol_is_named():
    w = sp.Symbol("w_missing")
    with pytest.raises(UnsupportedExpression, match="w_missing"):
        to_casadi([x, sp.sin(w) + x], {x: ca.SX.sym("x")})
    with pytest.raises(UnsupportedExpression, match="assumptions"):  # same name, not real=True
        to_casadi(x + 1, {sp.Symbol("x"): ca.SX.sym("x")})


def test_inputs_must_be_one_casadi_kind():
    with pytest.raises(TypeError):
        to_casadi(x + y, {x: ca.SX.sym("x"), y: ca.MX.sym("y")})
    with pytest.raises(TypeError):
        to_casadi(x, {x: 1.0})


def _ops(fun: ca.Function) -> list[int]:
    return [fun.instruction_id(k) for k in range(fun.n_instructions())]


def test_calls_of_one_argument_written_two_ways_are_one_call():
    X, Y, Z = (ca.SX.sym(n) for n in "xyz")
    phase1 = x - y / z                       # a wave phase, and the same phase over a common
    phase2 = (z * x - y) / z                 # denominator, as the derivation writes both
    exprs = [sp.sin(phase1) * sp.cos(phase1), sp.sin(phase2) + sp.exp(phase2), sp.exp(phase1)]
    fun = ca.Function("u", [X, Y, Z], [to_casadi(exprs, {x: X, y: Y, z: Z})])
    ops = _ops(fun)
    assert ops.count(ca.OP_SIN) == 1 and ops.count(ca.OP_COS) == 1 and ops.count(ca.OP_EXP) == 1
    pt = {x: 0.7, y: -1.3, z: 2.1}
    got = np.array(fun(0.7, -1.3, 2.1)).ravel()
    np.testing.assert_allclose(got, [float(e.subs(pt)) for e in exprs], rtol=RTOL)


def test_half_integer_powers_use_the_shared_sqrt():
    X, Y = ca.SX.sym("x"), ca.SX.sym("y")
    b = 1 + x**2 + y**2
    exprs = [sp.sqrt(b), b ** sp.Rational(3, 2), x / b ** sp.Rational(5, 2), b ** sp.Rational(-3, 2)]
    fun = ca.Function("h", [X, Y], [to_casadi(exprs, {x: X, y: Y})])
    ops = _ops(fun)
    assert ca.OP_POW not in ops and ca.OP_CONSTPOW not in ops and ops.count(ca.OP_SQRT) == 1
    got = np.array(fun(0.4, -1.7)).ravel()
    np.testing.assert_allclose(got, [float(e.subs({x: 0.4, y: -1.7})) for e in exprs], rtol=RTOL)
