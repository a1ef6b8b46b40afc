"""Issue 16: every check of ``derivation.verify`` can fail, and every correction is load-bearing.

* An "agrees" check fails once one term of the derived side is changed (a sign flipped).
* A "DIFFERS" check's proof (printed + correction = derived) fails once the correction is
  changed (scaled, or one of its parts dropped).
"""
from __future__ import annotations

import pytest
import sympy as sp

from tethered_uav.derivation import paper, verify

pytestmark = pytest.mark.xdist_group("verify")     # with test_derivation: one build of the checks


@pytest.fixture(scope="module")
def all_checks(verify_checks):
    return verify_checks


def _flip_one_term(M: sp.Matrix) -> sp.Matrix | None:
    """Flip the sign of one additive term of the first nonzero entry; add a term if all are zero."""
    M = sp.Matrix(verify._m(M))
    for k, e in enumerate(M):
        if e == 0:
            continue
        e = sp.expand(e) if sp.count_ops(e) < 2000 else e
        M[k] = e - 2 * e.args[0] if isinstance(e, sp.Add) else -e
        return M
    M[0] = sp.Integer(1)     # a zero vector ((D17)): any added term must show
    return M


@pytest.mark.slow
def test_every_agreeing_check_fails_when_the_derived_term_changes(all_checks):
    ok = [c for c in all_checks if c.key not in paper.ERRATA]
    assert len(ok) >= 40
    survived = []
    for c in ok:
        assert verify.agrees(c), c.key
        mutated = _flip_one_term(c.derived)
        if verify.agrees(verify.Check(c.key, c.printed, mutated)):
            survived.append(c.key)
    assert not survived, f"checks that cannot see a changed term: {survived}"


@pytest.mark.slow
def test_every_correction_is_needed_and_exact(all_checks):
    bad = [c for c in all_checks if c.key in paper.ERRATA]
    assert {c.key for c in bad} == set(paper.ERRATA)
    for c in bad:
        assert not verify.agrees(c), c.key
        delta = verify.correction(c)
        assert verify.prove(c, delta)[0], c.key
        assert not verify.prove(c, delta * sp.Rational(1001, 1000))[0], f"{c.key}: scaled correction passes"
        e = paper.ERRATA[c.key]
        if len(e.parts) > 1:                      # each part is needed
            for p in e.parts:
                rest = [q for q in e.parts if q is not p]
                d = paper.Erratum(c.key, tuple(rest), e.effect).delta(*c.args)
                d = verify._m(c.tf(d) if c.tf else d)
                assert not verify.prove(c, d)[0], f"{c.key}: part {p.what!r} is not needed"


def test_a_wrong_judgement_cannot_pass():
    """The (13) mix-up of issue 16: a correction on phi_w (row 1), which is right, fails the proof."""
    from tethered_uav.derivation import water
    phw, thw = water.tangent_angles(paper.xw, paper.yw, 0, 1)
    c = verify.Check("(13)", verify._pr("(13)"), sp.Matrix([phw, thw]))
    good = verify.correction(c)
    assert verify.prove(c, good)[0]
    wrong_row = sp.Matrix([good[1], 0])           # the same correction put on the roll
    assert not verify.prove(c, wrong_row)[0]
