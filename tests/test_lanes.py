"""A CasADi function's C in vector lanes (``model.lanes``) against CasADi's own evaluation, lane by lane."""
from __future__ import annotations

import casadi as ca
import numpy as np
import pytest

from tethered_uav.model import lanes as lanes_module
from tethered_uav.model.lanes import LanesUnavailable, compile_lanes


def _function() -> ca.Function:
    """Every construct the closed loop's C uses: arithmetic, libm, comparisons, logic, SX if_else,
    a ``Function.if_else`` switch with a nested one, and a ``mapaccum`` loop."""
    x, p = ca.SX.sym("x", 3), ca.SX.sym("p", 2)
    e = ca.vertcat(ca.sin(x[0]) * ca.cos(x[1]) + ca.exp(-x[2] ** 2) - ca.log(1 + x[1] ** 2),
                   ca.tanh(x[0] / (1 + ca.fabs(x[2]))) + ca.sqrt(1 + x[0] ** 2) * ca.sign(x[1]) + ca.fmod(x[2], 0.7),
                   ca.atan2(x[1], x[0]) + ca.fmin(x[0], p[0]) * ca.fmax(x[2], p[1])
                   + ca.if_else(ca.logic_and(x[0] > p[0], ca.logic_not(x[1] <= 0)), x[2] / 3, ca.floor(x[1] * 5))
                   + ca.if_else(ca.logic_or(x[0] == p[1], x[2] < p[0]), 1.5, -2.0))
    step = ca.Function("step", [x, p], [0.9 * x + 0.1 * ca.tanh(e)])
    X, P = ca.MX.sym("x", 3), ca.MX.sym("p", 2)
    inner = ca.Function.if_else("inner", ca.Function("a", [X, P], [X * P[1]]), ca.Function("b", [X, P], [ca.cos(X)]))
    outer = ca.Function.if_else("outer", ca.Function("hi", [X, P], [step(X, P)]),
                                ca.Function("lo", [X, P], [inner(X[2] > 0, X, P) - 0.5]))
    one = ca.Function("one", [X, P], [outer(X[0] > P[0], X, P)])
    return one.mapaccum("roll", 6)


@pytest.fixture(scope="module")
def lanes():
    f = _function()
    return f, compile_lanes(f)


def _eval_lanes(F, x0: np.ndarray, p: np.ndarray) -> np.ndarray:
    """F on x0 (3, lanes) and p (2, 6, lanes): its output, shape (6, 3, lanes)."""
    F.inputs[0][0], F.inputs[1][...] = x0, p.transpose(1, 0, 2)
    F.eval()
    return F.outputs[0].copy()


def test_every_lane_equals_casadis_evaluation_of_its_own_arguments(lanes):
    f, F = lanes
    L = F.lanes
    assert L in (2, 4, 8)
    rng = np.random.default_rng(1)
    x0, p = rng.normal(size=(3, L)), rng.normal(size=(2, 6, L))
    x0[0, ::2] += 3.0                       # the lanes take different branches of the switch
    out = _eval_lanes(F, x0, p)
    branches = set()
    for lane in range(L):
        ref = np.asarray(f(x0[:, lane], p[:, :, lane]))
        branches.add(bool(x0[0, lane] > p[0, 0, lane]))
        np.testing.assert_allclose(out[:, :, lane].T, ref, rtol=1e-13, atol=1e-14)
    assert branches == {True, False}


@pytest.mark.parametrize("march,width", [("-march=x86-64", 2), ("-march=x86-64-v3", 4)])
def test_narrower_cpus_get_their_lanes_and_the_same_values(march, width, monkeypatch, tmp_path):
    """The 2-lane (SSE2) and 4-lane (AVX2) builds, which this machine's -march=native would not make."""
    if lanes_module.platform.machine() != "x86_64" or (width == 4 and " avx2" not in lanes_module._cpu()):
        pytest.skip("an x86-64 CPU (with AVX2 for 4 lanes) runs these builds")
    monkeypatch.setattr(lanes_module, "FLAGS", tuple(march if f == "-march=native" else f for f in lanes_module.FLAGS))
    f = _function()
    F = compile_lanes(f, tmp_path)
    assert F.lanes == width
    rng = np.random.default_rng(3)
    x0, p = rng.normal(size=(3, width)), rng.normal(size=(2, 6, width))
    x0[0, 0] += 3.0
    out = _eval_lanes(F, x0, p)
    for lane in range(width):
        np.testing.assert_allclose(out[:, :, lane].T, np.asarray(f(x0[:, lane], p[:, :, lane])), rtol=1e-13, atol=1e-14)


def test_a_lanes_values_do_not_depend_on_the_other_lanes(lanes):
    """Bit for bit the same lane whether its companions take its branches or others (both evaluated, then chosen)."""
    _, F = lanes
    rng = np.random.default_rng(2)
    x0, p = rng.normal(size=(3, F.lanes)), rng.normal(size=(2, 6, F.lanes))
    x0[0, 1:] += 3.0
    mixed = _eval_lanes(F, x0, p)
    alone = _eval_lanes(F, np.repeat(x0[:, :1], F.lanes, 1), np.repeat(p[:, :, :1], F.lanes, 2))
    assert np.array_equal(mixed[:, :, 0], alone[:, :, 0]) and np.array_equal(alone[:, :, 0], alone[:, :, -1])


def test_a_switch_of_more_than_two_branches_is_refused_with_its_reason():
    x = ca.MX.sym("x")
    cond = ca.Function.conditional("cond", [ca.Function(f"b{i}", [x], [x * i]) for i in range(2)],
                                   ca.Function("b2", [x], [-x]))
    c = ca.MX.sym("c")
    with pytest.raises(LanesUnavailable, match="switch of another form"):
        compile_lanes(ca.Function("h", [c, x], [cond(c, x)]))


def test_a_sparse_argument_is_refused():
    x = ca.SX.sym("x", ca.Sparsity.diag(2))
    with pytest.raises(LanesUnavailable, match="sparse"):
        compile_lanes(ca.Function("s", [x], [ca.sin(x)]))


def test_new_gives_buffers_of_its_own(lanes):
    f, F = lanes
    G = F.new()
    assert G.lanes == F.lanes and all(a is not b and not np.shares_memory(a, b) for a, b in zip(G.inputs, F.inputs))
    rng = np.random.default_rng(4)
    x0, p = rng.normal(size=(3, F.lanes)), rng.normal(size=(2, 6, F.lanes))
    expected = _eval_lanes(F, x0, p)
    _eval_lanes(G, -x0, p)
    assert np.array_equal(F.outputs[0], expected)


def test_fmin_and_fmax_give_the_other_argument_for_a_nan():
    a, b = ca.SX.sym("a"), ca.SX.sym("b")
    f = ca.Function("minmax", [a, b], [ca.vertcat(ca.fmin(a, b), ca.fmax(a, b))])
    F = compile_lanes(f)
    pairs = [(1.0, 2.0), (2.0, 1.0), (np.nan, 1.0), (1.0, np.nan), (np.nan, np.nan), (-3.0, -3.0)]
    x = np.array((pairs * F.lanes)[:F.lanes])
    F.inputs[0][0, 0], F.inputs[1][0, 0] = x[:, 0], x[:, 1]
    F.eval()
    expected = np.array([[np.fmin(u, v), np.fmax(u, v)] for u, v in x])
    assert np.array_equal(F.outputs[0][0].T, expected, equal_nan=True)
