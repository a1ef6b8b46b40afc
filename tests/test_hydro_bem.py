"""The BEM set-up (``tethered_uav.hydro.bem``, capytaine) against analytic truth before it meets the hull."""
from __future__ import annotations

import numpy as np
import pytest
from formulas import HULME_HEAVE

from tethered_uav.hydro import bem

pytest.importorskip("capytaine")


@pytest.mark.slow
def test_hemisphere_heave_against_hulme():
    """A floating hemisphere (a = 1 m) in heave: added mass and damping within 2 % of Hulme (1982) over
    K a = 0.1-3, with the irregular-frequency lid of the hull (without it the damping at K a = 2.5 is 30 % off)."""
    cpt = bem.capytaine()
    a, g, rho, n = 1.0, 9.81, 1000.0, 60
    hull = cpt.mesh_sphere(radius=a, resolution=(n, 2 * n), axial_symmetry=True).immersed_part()
    z = -bem.LID_DEPTH * a
    lid = cpt.mesh_disk(radius=np.sqrt(a ** 2 - z ** 2), center=(0, 0, z), normal=(0, 0, 1), resolution=(8, 2 * n),
                        axial_symmetry=True)
    body = cpt.FloatingBody(mesh=hull, lid_mesh=lid, dofs=cpt.rigid_body_dofs(only=["Heave"]))
    Ka, added, damping = HULME_HEAVE.T
    omega = np.sqrt(Ka * g / a)
    bem.check_resolution(body, omega.max(), g, "hemisphere")
    ds = bem.solve(body, omega, rho=rho, g=g)
    V = 2 / 3 * np.pi * a ** 3
    A = ds.added_mass.sel(influenced_dof="Heave", radiating_dof="Heave").values / (rho * V)
    B = ds.radiation_damping.sel(influenced_dof="Heave", radiating_dof="Heave").values / (rho * V * omega)
    np.testing.assert_allclose(A, added, rtol=0.02)
    np.testing.assert_allclose(B, damping, rtol=0.02)
