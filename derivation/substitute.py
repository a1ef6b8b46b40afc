"""Substitution in SymPy expressions for the derivation's large trees."""

from __future__ import annotations

import sympy as sp


def replace(e, rule: dict):
    """``e.xreplace(rule)`` for an expression, a Matrix or a list (one memo for the whole list), with a
    Min or Max whose arguments change rebuilt unevaluated. SymPy's evaluation of a Min/Max compares its new arguments pairwise
    (``_find_localzeros``); on the Reynolds-number floors of (20) in the runtime residuals that cost half of
    ``make generate`` and dropped nothing (a floor's arguments are not comparable symbolically; the
    generated code is byte-identical either way). Equal subexpressions are replaced once."""
    memo: dict = {}

    def go(x: sp.Basic) -> sp.Basic:
        if x in rule:
            return rule[x]
        if not x.args:
            return x
        if x not in memo:
            args = tuple(go(a) for a in x.args)
            if all(a is b for a, b in zip(args, x.args)):
                memo[x] = x
            else:
                memo[x] = x.func(*args, evaluate=False) if isinstance(x, (sp.Min, sp.Max)) else x.func(*args)
        return memo[x]
    if isinstance(e, list):
        return [go(x) for x in e]
    return e.applyfunc(go) if isinstance(e, sp.MatrixBase) else go(e)
