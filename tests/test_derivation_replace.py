"""Derivation helpers: ``substitute.replace`` (xreplace with a changed Min/Max left unevaluated) and
generate's numeric shortcut before ``simplify``."""
from __future__ import annotations

import sympy as sp

from derivation.substitute import replace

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


def test_a_coefficient_is_nonzero_somewhere_only_if_it_does_not_vanish():
    from derivation.generate import _nonzero_somewhere
    assert not _nonzero_somewhere(sp.sin(x) ** 2 + sp.cos(x) ** 2 - 1)          # 0, left to simplify
    assert not _nonzero_somewhere((x + y) ** 2 - x ** 2 - 2 * x * y - y ** 2)
    assert _nonzero_somewhere(sp.sin(x) ** 2 - sp.cos(y) ** 2 + a / b)
    assert not _nonzero_somewhere(sp.sqrt(-a - x))                               # not real: left to simplify
