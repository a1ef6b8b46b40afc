"""The derivation against itself, the paper and mechanics: structure, energy, errata."""
from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest
import sympy as sp
from scipy.integrate import solve_ivp

from derivation import symbols as S
from derivation import verify
from derivation.generate import VERDICTS
from derivation.model import build
from tethered_uav.model.parameters import TABLE1

pytestmark = [pytest.mark.slow, pytest.mark.xdist_group("verify")]   # the SymPy model and the verify checks (shared, about 1 min)

ROOT = Path(__file__).resolve().parents[1]
PARAMS = {S.P[k]: v for k, v in TABLE1.items()}
STILL = {s: 0 for s in S.ENV}          # no waves, no current, no wind
# Table 1 in still water at t = 0, in one pass over the tree (``xreplace``: symbols for numbers, the
# same expression as ``subs`` entry by entry, which traversed the whole matrix once per entry)
NUMERIC = {**PARAMS, **STILL, S.t: 0}

# printed terms that are correct (the derivation must agree with each)
AGREEING = ["(1)", "(2)", "(3)", "(5)", "(C4)-(C5)", "(7)", "(C7b)", "(C8)", "(C10)", "(C12)", "(25)",
            "(D13)", "(38)", "(40)", "(41)", "(42)", "(43)", "(45a)", "(45b)", "(45c)", "(45d)", "(55)",
            "(51) M_dc", "(51) b_dc", "(51) Phi_dc", "(51) H_dc1", "(56) M_cp", "(56) H_cp", "(56) b_cp",
            "(D18)", "(22)", "(27) M_2u", "(27) C_2u", "(28)", "(46)", "(62) intended", "(11)", "(12)",
            "(15)", "(16)", "(31)", "(34)",
            # issue 16: full-generality checks that agree, and the paper's simplifications of those that differ
            "(45d) buoy angle rates", "(56) M_cp turning buoy", "(17)-(18) no rotational added mass", "(22) tau_2b",
            "(D16) tau_6-11 as moments", "(9)", "(C9)", "(C7a)", "(10a)", "(C11)", "(10b)", "(24)", "(26)", "(D17)",
            # issue 16, every numbered equation: definitions, constraints, Euler-Lagrange, the control laws
            "(4)", "(6)", "(8)", "(14)", "(19)-(20)", "(29)", "(33)", "(35)-(39)", "(36)", "(37)", "(48)", "(49)",
            "(59)", "(60)", "(61)", "(30)", "(32)", "(47)", "(57)", "(58)", "(63)", "(64)", "(65)"]


@pytest.fixture(scope="module")
def verification(fresh_generated):
    """The agreeing and the differing checks' keys and ERRATA.md of a fresh regeneration, which runs verify."""
    verdicts = json.loads((fresh_generated / VERDICTS).read_text())
    return set(verdicts["agreeing"]), set(verdicts["differing"]), (fresh_generated / "ERRATA.md").read_text()


@pytest.mark.slow   # the module's verification fixture runs verify unless make check-generated kept its run
@pytest.mark.parametrize("key", AGREEING)
def test_printed_term_agrees_with_derivation(verification, key):
    assert key in verification[0]


@pytest.mark.slow   # the module's verification fixture runs verify unless make check-generated kept its run
@pytest.mark.parametrize("key", sorted(verify.JUDGEMENTS))
def test_erratum_is_found(verification, key):
    assert key in verification[1]


@pytest.mark.slow   # the module's verification fixture runs verify unless make check-generated kept its run
def test_every_check_is_classified(verification):
    assert verification[0] | verification[1] == set(AGREEING) | set(verify.JUDGEMENTS)


@pytest.mark.slow   # the module's verification fixture runs verify unless make check-generated kept its run
def test_errata_file_is_what_verification_writes(verification):
    assert (ROOT / "generated" / "ERRATA.md").read_text() == verification[2]


def _numeric(model, expr):
    """expr at ``NUMERIC``, lambdified with its common subexpressions computed once (the same values to
    rounding; printing and evaluating the expanded trees cost seconds per matrix)."""
    args = list(model.coords) + list(model.rates)
    return sp.lambdify(args, expr.xreplace(NUMERIC), "numpy", cse=True)


def _states(model, rng, n=20):
    for _ in range(n):
        q = rng.uniform(-0.6, 0.6, model.n)
        q[model.index("varphi")] = rng.uniform(-np.pi, np.pi)
        if model.n == 12:
            q[model.index("r")] = rng.uniform(2, 7)
        yield q, rng.uniform(-1, 1, model.n)


@pytest.mark.parametrize("slack", [False, True])
def test_mass_matrix_symmetric_positive_definite(slack):
    m = build(slack)
    M = _numeric(m, m.M)
    for q, qd in _states(m, np.random.default_rng(1)):
        Mq = np.asarray(M(*q, *qd), float)
        assert np.allclose(Mq, Mq.T, atol=0, rtol=1e-14)
        assert np.linalg.eigvalsh(Mq).min() > 0


@pytest.mark.parametrize("slack", [False, True])
def test_kinetic_energy_is_quadratic_form_of_M(slack):
    m = build(slack)
    qd = sp.Matrix(m.rates)
    gap = _numeric(m, sp.Matrix([m.K - (qd.T * m.M * qd)[0] / 2]))
    for q, v in _states(m, np.random.default_rng(2)):
        assert abs(float(np.asarray(gap(*q, *v)).ravel()[0])) < 1e-12


def _mdot_minus_2c(M, C, coords, rates):
    Md = sum((M.diff(c) * cd for c, cd in zip(coords, rates)), sp.zeros(*M.shape))
    return Md - 2 * C


def test_mdot_minus_2c_skew_for_the_derived_c():
    m = build(False)
    N = _numeric(m, _mdot_minus_2c(m.M, m.C, m.coords, m.rates))
    for q, qd in _states(m, np.random.default_rng(3)):
        Nq = np.asarray(N(*q, *qd), float)
        assert np.abs(Nq + Nq.T).max() < 1e-10


def test_mdot_minus_2c_not_skew_for_the_papers_c():
    """(40)-(41), with M_b taken constant as the paper does."""
    from derivation import paper
    m = build(False)
    M15 = paper.PRINTED["(40)"].expr.subs({s: 1.0 + i for i, s in enumerate(set(paper.Mb.values()))})
    N = _mdot_minus_2c(M15, paper.PRINTED["(41)"].expr, m.coords[:5], m.rates[:5])
    f = _numeric(m, N)
    worst = max(np.abs(np.asarray(f(*q, *qd), float) + np.asarray(f(*q, *qd), float).T).max()
                for q, qd in _states(m, np.random.default_rng(4)))
    assert worst > 1e-2


def test_slack_rows_at_full_length_equal_the_taut_model():
    taut, slack = build(False), build(True)
    at_l = {S.r: S.P["l"], S.r_d: 0, S.r_dd: 0}
    rt = taut.residual()
    rs = slack.residual().xreplace(at_l)
    f = sp.lambdify(list(taut.coords) + list(taut.rates) + list(taut.accels) + [S.T, S.u1, S.u2, S.u3, S.u4],
                    (rt - rs[:11, :]).xreplace(NUMERIC), "numpy", cse=True)
    rng = np.random.default_rng(5)
    for _ in range(10):
        x = rng.uniform(-0.5, 0.5, 33 + 5)
        assert np.abs(np.asarray(f(*x), float)).max() < 1e-10


def test_energy_conserved_without_damping_waves_or_inputs():
    """K + U + buoyancy potential along 10 s of the taut model (DOP853, tight tolerance)."""
    m = build(False)
    rhs = -(m.C * sp.Matrix(m.rates) + m.G - m.forces["buoyancy"])
    M = _numeric(m, m.M)
    h = _numeric(m, rhs)
    h_b, l_b, rho, g = TABLE1["h_b"], TABLE1["l_b"], TABLE1["rho_w"], TABLE1["g"]
    # potential of rho g Upsilon_im while 0 < h_b/2 - z_b < h_b (still water)
    U_B = lambda z: -rho * g * l_b * h_b * (h_b / 2 * z - z * z / 2)
    E = _numeric(m, sp.Matrix([m.K + m.U]))

    def f(_t, x):
        q, v = x[:11], x[11:]
        return np.concatenate([v, np.linalg.solve(np.asarray(M(*q, *v), float), np.asarray(h(*q, *v), float).ravel())])

    q0 = np.zeros(11)
    q0[2], q0[3], q0[4], q0[5], q0[10] = 0.03, -1.3, 0.3, 0.1, 0.3   # UAV hanging below
    v0 = np.zeros(11)
    v0[0], v0[3], v0[4], v0[6], v0[10] = 0.1, 0.05, 0.1, 0.5, 0.1
    sol = solve_ivp(f, (0, 10), np.concatenate([q0, v0]), method="DOP853", rtol=1e-12, atol=1e-12,
                    dense_output=False, t_eval=np.linspace(0, 10, 51))
    assert sol.success
    energy = [float(np.asarray(E(*x[:11], *x[11:])).ravel()[0]) + U_B(x[2]) for x in sol.y.T]
    assert np.all(np.abs(sol.y[2]) < h_b / 2)          # stayed in the linear buoyancy range
    assert np.ptp(energy) <= 1e-8 * max(abs(e) for e in energy)
