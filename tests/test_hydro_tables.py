"""The committed BEM tables of the hull (``tethered_uav/hydro/data``), checked without capytaine against
hydrostatics, long-wave limits and the hull's symmetries, and their comparison with Table 1."""
from __future__ import annotations

import numpy as np
import pytest

from tethered_uav.hydro import tables
from tethered_uav.model.parameters import TABLE1, parameters


@pytest.mark.parametrize("system", tables.SYSTEMS)
def test_table_is_the_floating_hull_of_its_system(system):
    t, p = tables.load(system), parameters(system)
    assert str(t["system"]) == system and f"--system {system}" in str(t["command"])
    assert float(t["draft"]) == pytest.approx(p["m_b"] / (p["rho_w"] * p["l_b"] * p["h_b"]), rel=1e-12)
    assert (float(t["l_b"]), float(t["h_b"]), float(t["mass"])) == (p["l_b"], p["h_b"], p["m_b"])
    np.testing.assert_array_equal(t["omega"], tables.OMEGA)
    lo, hi = tables.encounter_band(system)
    assert t["omega"][0] <= max(lo, 0.2) and hi < t["omega"][-1]          # the range covers the encounters
    assert t["A"].shape == t["B"].shape == (tables.OMEGA.size, 6, 6) and t["A_inf"].shape == (6, 6)


@pytest.mark.parametrize("system", tables.SYSTEMS)
def test_hydrostatics_and_long_wave_heave_force(system):
    """C33 = ρ g l_b h_b (the waterplane of (22)); at the lowest frequency the heave excitation tends to the
    Froude–Krylov force ρ g A_wp per metre of wave, whatever the heading."""
    t, p = tables.load(system), parameters(system)
    c33 = p["rho_w"] * p["g"] * p["l_b"] * p["h_b"]
    assert t["stiffness"][2, 2] == pytest.approx(c33, rel=1e-9)
    np.testing.assert_allclose(np.abs(t["excitation"][0, :, 2]), c33, rtol=0.01)


@pytest.mark.parametrize("system", tables.SYSTEMS)
def test_reciprocity_passivity_and_symmetry(system):
    """A and B symmetric (reciprocity; the panel method holds it only to its discretization error, here at
    most 5.4 % of the surge-pitch and sway-roll couplings, checked to 10 %), B ≥ 0 on its diagonal; the hull
    symmetric about xz and yz: no surge-sway, heave-surge or yaw coupling, no surge force in beam seas nor
    sway force in following seas."""
    t = tables.load(system)
    A, B, X = t["A"], t["B"], t["excitation"]
    scale = np.max(np.abs(B))
    for M in (A, B):
        for i, j in ((0, 4), (1, 3)):
            assert np.max(np.abs(M[:, i, j] - M[:, j, i])) < 0.1 * np.max(np.abs(M[:, i, j]))
    assert np.all(np.diagonal(B, axis1=1, axis2=2) >= -1e-3 * scale)
    for i, j in ((0, 1), (0, 2), (1, 2), (0, 5), (2, 5)):
        assert np.max(np.abs(A[:, i, j])) < 1e-3 * np.max(np.abs(A)) and np.max(np.abs(B[:, i, j])) < 1e-3 * scale
    beam, following = list(tables.HEADINGS).index(np.pi / 2), 0
    assert np.max(np.abs(X[:, beam, 0])) < 1e-3 * np.max(np.abs(X[:, following, 0]))
    assert np.max(np.abs(X[:, following, 1])) < 1e-3 * np.max(np.abs(X[:, beam, 1]))


def test_comparison_prints_table1_authors_and_bem():
    """Table 1's column is Table 1; the authors' b33 = 2 m_b ω at C2's wave (T = 5.7 s) is Table 1's 27.5 N s/m,
    a rule of thumb: the hull's BEM damping there is a tenth of it."""
    t = tables.load("table1")
    heads, rows = tables.comparison("table1", t)
    by = {r.name: r for r in rows}
    assert [r.table1 for r in rows] == [TABLE1[r.name] for r in rows]
    assert by["b33"].authors == pytest.approx(2 * 12.5 * 2 * np.pi / 5.7) and abs(by["b33"].authors - 27.5) < 0.1
    assert "wave" in heads[0] and heads[-1] == "ω = ∞"
    assert by["b33"].bem[0] < 0.15 * 27.5 and by["a33"].bem[-1] == pytest.approx(t["A_inf"][2, 2])
    assert tables.markdown("table1", t).count("\n") == len(rows) + 1
