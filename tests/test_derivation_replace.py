"""``derivation.model.replace``: SymPy's xreplace, with a changed Min/Max left unevaluated."""
from __future__ import annotations

import sympy as sp

from tethered_uav.derivation.model import replace

a, b, c, x, y = sp.symbols("a b c x y", positive=True)


def test_it_gives_xreplace_where_min_max_have_nothing_to_drop():
    e = sp.Max(sp.Abs(x * sp.cos(y)) * a / b, c) + sp.sin(x) * sp.Min(sp.Max(x - y, 0), a)
    rule = {x: a * sp.cos(b) + 1, y: c ** 2}
    assert replace(e, rule) == e.xreplace(rule)
    M = sp.Matrix([[e, x], [y, 2 * e]])
    assert replace(M, rule) == M.xreplace(rule)


def test_a_changed_min_max_is_not_evaluated_and_the_rest_is():
    e = sp.Max(x, y) + x
    out = replace(e, {y: x + 1})            # xreplace evaluates Max(x, x + 1) to x + 1
    assert e.xreplace({y: x + 1}) == 2 * x + 1
    assert any(isinstance(t, sp.Max) for t in out.args) and out.subs(x, 2) == 5
    assert replace(x * y + x, {y: x}) == x ** 2 + x
