"""Translate SymPy expressions into CasADi SX/MX graphs: see :func:`to_casadi`.

The whole batch goes through ``sympy.cse`` first; the replacements are then built in
order with a memo, so a shared sub-expression becomes one CasADi node. Everything is
iterated in a fixed order (SymPy args, the cse list), never in hash order, so the same
input yields the same graph and byte-identical generated C. Before that, sin/cos/exp calls
whose arguments agree after ``sympy.expand`` are written as one call (``_unify_calls``), and
a half-integer power b**(k/2) is b**((k-1)/2) * sqrt(b), not pow().

Conventions (CasADi is real-valued double arithmetic):

* ``Heaviside(x, H0)`` -> ``(x > 0) + H0*(x == 0)``. SymPy's default ``H0 = 1/2`` is kept,
  i.e. H(0) = 1/2; an explicit ``Heaviside(x, 0)`` or ``Heaviside(x, 1)`` is honoured.
* ``Piecewise`` -> nested ``casadi.if_else`` (no short-circuit: both branches are evaluated,
  but the untaken one is multiplied away by ``if_else_zero``, so an inf/nan there does not
  leak). With no ``True`` final clause the value is NaN where no condition holds, as in SymPy.
* ``b**e`` with non-integer ``e`` and ``b < 0`` is NaN in CasADi (C ``pow``), complex in SymPy.
* ``atan2(0, 0)`` is 0 in CasADi, NaN in SymPy.
"""
from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from functools import reduce
from typing import Callable, Union

import casadi as ca
import sympy as sp
from sympy.core.function import AppliedUndef
from sympy.functions.elementary.piecewise import ExprCondPair
from sympy.logic.boolalg import BooleanFalse, BooleanTrue

from .substitute import replace

CasadiExpr = Union[ca.SX, ca.MX]


class UnsupportedExpression(ValueError):
    """A sub-expression, or a free symbol missing from ``inputs``, that cannot be translated."""


_UNARY: dict[type, Callable] = {
    sp.sin: ca.sin, sp.cos: ca.cos, sp.tan: ca.tan, sp.asin: ca.asin, sp.acos: ca.acos,
    sp.atan: ca.atan, sp.sinh: ca.sinh, sp.cosh: ca.cosh, sp.tanh: ca.tanh, sp.exp: ca.exp,
    sp.log: ca.log, sp.Abs: ca.fabs, sp.sign: ca.sign, sp.Not: ca.logic_not}
_BINARY: dict[type, Callable] = {
    sp.atan2: ca.atan2, sp.StrictLessThan: ca.lt, sp.LessThan: ca.le, sp.StrictGreaterThan: ca.gt,
    sp.GreaterThan: ca.ge, sp.Equality: ca.eq, sp.Unequality: ca.ne}
_NARY: dict[type, Callable] = {sp.Min: ca.fmin, sp.Max: ca.fmax, sp.And: ca.logic_and,
                               sp.Or: ca.logic_or}
_CONSTANTS = {sp.pi: math.pi, sp.E: math.e, sp.true: 1.0, sp.false: 0.0}  # lookup only
_SUPPORTED = (sp.Symbol, sp.Rational, sp.Float, type(sp.pi), type(sp.E), BooleanTrue,
              BooleanFalse, sp.Add, sp.Mul, sp.Pow, sp.Piecewise, ExprCondPair, sp.Heaviside,
              *_UNARY, *_BINARY, *_NARY)


def _missing(s: sp.Symbol, inputs: Mapping) -> UnsupportedExpression:
    hint = any(getattr(k, "name", None) == s.name for k in inputs)
    return UnsupportedExpression(f"free symbol {s} is not in inputs" + (
        " (inputs has a symbol of that name with other assumptions)" if hint else ""))


def _unsupported(e: sp.Basic) -> UnsupportedExpression:
    kind = "undefined function" if isinstance(e, AppliedUndef) else type(e).__name__
    return UnsupportedExpression(f"cannot translate {e} (type {kind}) to CasADi")


def _validate(e: sp.Basic, inputs: Mapping, seen: set, calls: list) -> None:
    """Reject unsupported nodes and missing symbols, naming them as the caller wrote them.
    Collects the sin/cos/exp nodes into ``calls`` (post-order, deterministic)."""
    if e in seen:  # membership test only; traversal order is that of the args
        return
    seen.add(e)
    if isinstance(e, sp.Symbol):
        if e not in inputs:
            raise _missing(e, inputs)
    elif not isinstance(e, _SUPPORTED):
        raise _unsupported(e)
    for a in e.args:
        _validate(a, inputs, seen, calls)
    if isinstance(e, _SHARED_CALLS):
        calls.append(e)


_SHARED_CALLS = (sp.sin, sp.cos, sp.exp)
_MAX_ARG_OPS = 80   # arguments larger than this are left as they are


def _unify_calls(flat: list, calls: list) -> list:
    """One node for sin/cos/exp of the same argument written differently.

    Two calls of one function whose arguments are equal after ``sympy.expand`` (e.g. a wave
    phase ``a - b/g`` and ``(g*a - b)/g``) are both written as the first one met, so the memo
    and cse build a single call. An exact rewrite; the values differ only by rounding.
    """
    first: dict = {}
    mapping: dict = {}
    for c in calls:
        if sp.count_ops(c.args[0]) > _MAX_ARG_OPS:
            continue
        rep = first.setdefault((type(c), sp.expand(c.args[0])), c)
        if rep is not c:
            mapping[c] = rep
    with sp.evaluate(False):    # rebuild only the changed nodes, without re-simplifying Max/Min
        for _ in range(len(mapping)):  # a representative may hold calls that are mapped too
            new = replace(flat, mapping)
            if new == flat:
                break
            flat = new
    return flat


def _pow(base: sp.Expr, ex: sp.Expr, T: Callable) -> CasadiExpr:
    """``base**ex``; a half-integer power uses the (shared) sqrt(base) instead of pow()."""
    b = T(base)
    if ex == 1:
        return b
    if ex == -1:
        return 1 / b
    if ex.is_Rational and ex.q == 2:  # b**(k/2) = b**((k-1)/2) * sqrt(b)
        if ex < 0:
            return 1 / _pow(base, -ex, T)
        root = T(sp.Pow(base, sp.S.Half, evaluate=False))
        return root if ex == sp.S.Half else ca.constpow(b, float(ex - sp.S.Half)) * root
    if ex.is_Number:  # casadi expands small integer powers into multiplications itself
        return ca.constpow(b, float(ex))
    return ca.power(b, T(ex))


def _is_reciprocal(f: sp.Expr) -> bool:
    return f.is_Pow and f.exp.is_Number and f.exp.is_extended_negative


def to_casadi(exprs: sp.Expr | Sequence[sp.Expr] | sp.MatrixBase,
              inputs: Mapping[sp.Symbol, CasadiExpr]) -> CasadiExpr:
    """Translate ``exprs`` into a dense CasADi column (or matrix, for a SymPy Matrix).

    ``inputs`` maps every free symbol of ``exprs`` to a scalar CasADi SX or MX expression;
    the result has the same CasADi type. Raises :class:`UnsupportedExpression` for a missing
    symbol or an untranslatable node (Derivative, f(x), I, oo, nan, ...).
    """
    cls = ca.MX if any(isinstance(v, ca.MX) for v in inputs.values()) else ca.SX
    if not all(isinstance(v, cls) and v.is_scalar() for v in inputs.values()):
        raise TypeError("inputs values must all be scalar casadi.SX, or all scalar casadi.MX")
    if isinstance(exprs, sp.MatrixBase):
        shape, flat = exprs.shape, list(exprs)  # row-major
    else:
        flat = list(exprs) if isinstance(exprs, (list, tuple)) else [exprs]
        shape = (len(flat), 1)
    flat = [sp.sympify(e, strict=True) for e in flat]
    seen: set = set()
    calls: list = []
    for e in flat:
        _validate(e, inputs, seen, calls)
    flat = _unify_calls(flat, calls)

    memo: dict[sp.Basic, CasadiExpr] = dict(inputs)

    def T(e: sp.Basic) -> CasadiExpr:
        if e not in memo:
            memo[e] = node(e)
        return memo[e]

    def node(e: sp.Basic) -> CasadiExpr:
        if isinstance(e, sp.Symbol):
            raise _missing(e, inputs)
        if isinstance(e, sp.Rational):
            return cls(e.p / e.q)  # correctly rounded p/q
        if isinstance(e, sp.Float):
            return cls(float(e))
        if e in _CONSTANTS:
            return cls(_CONSTANTS[e])
        if type(e) in _UNARY:
            return _UNARY[type(e)](T(e.args[0]))
        if type(e) in _BINARY:
            return _BINARY[type(e)](T(e.args[0]), T(e.args[1]))
        if type(e) in _NARY:
            return reduce(_NARY[type(e)], [T(a) for a in e.args])
        if isinstance(e, sp.Add):  # a term with a negative coefficient is subtracted
            val = None
            for t in e.args:
                neg = bool(t.as_coeff_Mul()[0].is_extended_negative)
                v = T(-t if neg else t)
                val = (-v if neg else v) if val is None else (val - v if neg else val + v)
            return val
        if isinstance(e, sp.Mul):  # coeff * (numerator factors) / (denominator factors)
            coeff, factors = e.as_coeff_mul()
            num = [T(f) for f in factors if not _is_reciprocal(f)]
            den = [_pow(f.base, -f.exp, T) for f in factors if _is_reciprocal(f)]
            val = reduce(lambda a, b: a * b, num) if num else cls(1.0)
            if den:
                val = val / reduce(lambda a, b: a * b, den)
            return -val if coeff == -1 else val if coeff == 1 else T(coeff) * val
        if isinstance(e, sp.Pow):
            if e.exp == sp.S.Half:
                return ca.sqrt(T(e.base))
            return _pow(e.base, e.exp, T)
        if isinstance(e, sp.Heaviside):
            x, h0 = T(e.args[0]), T(e.args[1] if len(e.args) > 1 else sp.S.Half)
            return ca.gt(x, 0) + h0 * ca.eq(x, 0)
        if isinstance(e, sp.Piecewise):
            val = cls(math.nan)  # SymPy's value where no condition holds
            for pair in reversed(e.args):
                val = T(pair.expr) if pair.cond is sp.true else ca.if_else(
                    T(pair.cond), T(pair.expr), val)
            return val
        raise _unsupported(e)

    replacements, reduced = sp.cse(flat, symbols=sp.numbered_symbols("_cse", cls=sp.Dummy),
                                   optimizations=None, order="canonical")
    for sym, sub in replacements:
        memo[sym] = T(sub)
    outs = [T(r) for r in reduced]
    rows, cols = shape
    if rows == 0 or cols == 0:
        return cls(rows, cols)
    return ca.densify(ca.vertcat(*[ca.horzcat(*outs[i * cols:(i + 1) * cols])
                                   for i in range(rows)]))
