"""Issue 16: every check of ``derivation.verify`` can fail, and every correction is load-bearing.

* An "agrees" check fails once one term of the derived side is changed (a sign flipped).
* A "DIFFERS" check's proof (printed + correction = derived) fails once the correction is
  changed (scaled, or one of its parts dropped).
"""
from __future__ import annotations

import json

import numpy as np
import pytest
import sympy as sp

from derivation import paper, verify
from derivation.generate import VERDICTS

pytestmark = pytest.mark.xdist_group("verify")     # with test_derivation: one build of the checks


@pytest.fixture(scope="module")
def all_checks(verify_checks):
    return verify_checks


def _flip_one_term(M: sp.Matrix) -> tuple[int, sp.Expr]:
    """(k, entry k of M with the sign of one additive term flipped): the first nonzero entry; entry 0
    with a term added if all are zero. Every other entry is unchanged, so a check with the changed
    matrix agrees exactly when its entry k does."""
    M = sp.Matrix(verify._m(M))
    for k, e in enumerate(M):
        if e == 0:
            continue
        e = sp.expand(e) if sp.count_ops(e) < 2000 else e
        return k, (e - 2 * e.args[0] if isinstance(e, sp.Add) else -e)
    return 0, sp.Integer(1)     # a zero vector ((D17)): any added term must show


@pytest.mark.slow
def test_every_agreeing_check_fails_when_the_derived_term_changes(all_checks, fresh_generated):
    """Each check that agrees (as the regeneration's verify found, ``verify.json``) stops agreeing
    once one term of its derived side changes."""
    agreeing = set(json.loads((fresh_generated / VERDICTS).read_text())["agreeing"])
    ok = [c for c in all_checks if c.key not in paper.ERRATA]
    assert len(ok) >= 40
    survived = []
    for c in ok:
        assert c.key in agreeing, c.key
        k, mutated = _flip_one_term(c.derived)
        if verify.agrees(verify.Check(c.key, sp.Matrix([verify._m(c.printed)[k]]), sp.Matrix([mutated]))):
            survived.append(c.key)
    assert not survived, f"checks that cannot see a changed term: {survived}"


@pytest.mark.slow
def test_every_correction_is_needed_and_exact(all_checks):
    bad = [c for c in all_checks if c.key in paper.ERRATA]
    assert {c.key for c in bad} == set(paper.ERRATA)
    for c in bad:
        assert not verify.agrees(c), c.key
        delta = verify.correction(c)
        assert verify.prove(c, delta, symbolic=False)[0], c.key     # symbolically too: test_derivation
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
    from derivation import water
    phw, thw = water.tangent_angles(paper.xw, paper.yw, 0, 1)
    c = verify.Check("(13)", verify._pr("(13)"), sp.Matrix([phw, thw]))
    good = verify.correction(c)
    assert verify.prove(c, good)[0]
    wrong_row = sp.Matrix([good[1], 0])           # the same correction put on the roll
    assert not verify.prove(c, wrong_row)[0]


@pytest.mark.slow
def test_every_numbered_equation_is_checked(all_checks):
    from derivation import verify_runtime
    keys = [c.key for c in all_checks] + [c.key for c in verify_runtime.checks()]
    assert verify.unchecked(keys) == []


def test_every_runtime_check_agrees_and_fails_when_the_printed_term_changes():
    """The checks against the runtime (controller terms and laws, the plant's mode switches): each agrees, and
    fails once one term of its printed side is changed."""
    from derivation import verify_runtime
    survived = []
    for c in verify_runtime.checks():
        assert verify_runtime.agrees(c), c.key
        printed = sp.Matrix(verify._m(c.printed))
        k, printed[k] = _flip_one_term(printed)
        if verify_runtime.agrees(c, printed):
            survived.append(c.key)
    assert not survived, f"runtime checks that cannot see a changed term: {survived}"


def test_an_inequality_check_needs_both_outcomes():
    """(30) compared only where the tether stays taut would prove nothing: such a check fails."""
    from dataclasses import replace

    from derivation import verify_runtime
    c = next(c for c in verify_runtime.checks() if c.key == "(30)")

    def only_taut(v):
        c.runtime(v)
        v["T"] = abs(v["T"]) + 1.0
        return np.array([1.0])
    assert verify_runtime.max_relative_difference(replace(c, both=False, runtime=only_taut)) == 0.0
    assert verify_runtime.max_relative_difference(replace(c, runtime=only_taut)) == float("inf")


def test_gain_erratum_is_proved_and_every_part_is_needed(monkeypatch):
    """printed + correction = the authors' coded gains; a scaled or a dropped correction fails; the error
    dynamics give the damping ratios of the authors-code facts (0.16 printed, 0.92 coded)."""
    res, proof = verify.gain_erratum()
    assert round(res[("printed", "(58)")][2], 2) == 0.16 and round(res[("coded", "(58)")][2], 2) == 0.92
    for law in ("(53)", "(58)"):
        roots = res[("printed", law)][1]
        kP, kI, kD = res[("printed", law)][0]
        assert np.allclose(np.polyval([1, kD, kP, kI], roots), 0, atol=1e-9)
    good = dict(paper.GAINS_CORRECTION)
    for bad in ({**good, "kI": (0, -4.004, -4.004)}, {k: v for k, v in good.items() if k != "kD_v"},
                {**good, "kD": (0, 0, 0)}):
        monkeypatch.setattr(paper, "GAINS_CORRECTION", bad)
        with pytest.raises(SystemExit):
            verify.gain_erratum()


def test_the_runtime_gain_presets_are_the_printed_and_the_corrected_sets():
    from tethered_uav.control.laws import PAPER, PAPER_CORRECTED
    printed = paper.gains_section_4_1()
    for k, v in printed.items():
        assert np.allclose(getattr(PAPER, k), v), k
        fixed = np.add(v, paper.GAINS_CORRECTION.get(k, (0, 0, 0)))
        assert np.allclose(getattr(PAPER_CORRECTED, k), fixed), k
