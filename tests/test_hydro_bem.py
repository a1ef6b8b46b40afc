"""The BEM set-up (``tethered_uav.hydro.bem``, capytaine) against analytic truth before it meets the hull."""
from __future__ import annotations

import numpy as np
import pytest
from formulas import HULME_HEAVE

from tethered_uav import cli
from tethered_uav.hydro import bem, tables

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


def _radiation(system: str, panel: float, omega: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """A(ω), B(ω) (ω, 6, 6) of the system's floating hull meshed with ``panel``."""
    t = tables.load(system)
    body = bem.hull_body(float(t["l_b"]), float(t["h_b"]), float(t["draft"]), panel, float(t["mass"]))
    ds = bem.solve(body, omega, rho=float(t["rho"]), g=float(t["g"]))
    order = {"influenced_dof": list(bem.DOFS), "radiating_dof": list(bem.DOFS)}
    return tuple(ds[k].sel(**order).transpose("omega", "influenced_dof", "radiating_dof").values
                 for k in ("added_mass", "radiation_damping"))


def test_committed_table_is_what_the_command_computes():
    t = tables.load("table1")
    pick = [4, 39]                                     # 1.0 and 8.0 rad/s
    A, B = _radiation("table1", float(t["panel"]), t["omega"][pick])
    np.testing.assert_allclose(A, t["A"][pick], rtol=1e-6, atol=1e-9)
    np.testing.assert_allclose(B, t["B"][pick], rtol=1e-6, atol=1e-9)


@pytest.mark.slow
def test_mesh_convergence_on_the_hull():
    """The committed mesh against one twice as fine (panel 0.0125 m) at 2, 6, 10 and 14 rad/s: A_ii and B_ii
    change by under 2 % of their peak over the table, for surge, sway, heave, pitch and yaw. (Roll, which
    the plant does not integrate, changes by 2.7 % and 3.4 %: docs/hydro.md.)"""
    t = tables.load("table1")
    pick = [9, 29, 49, 69]
    A, B = _radiation("table1", float(t["panel"]) / 2, t["omega"][pick])
    for i in (0, 1, 2, 4, 5):
        for fine, coarse in ((A, t["A"]), (B, t["B"])):
            assert np.max(np.abs(fine[:, i, i] - coarse[pick, i, i])) < 0.02 * np.max(np.abs(coarse[:, i, i])), i


@pytest.mark.parametrize("argv, message", [
    (["--draft", "0.3"], "hydro --draft: 0.3 m is outside the hull (0 < draft < h_b = 0.25 m)"),
    (["--draft", "0"], "hydro --draft: 0 m is outside the hull"),
    (["--panel", "0.1"], "hydro --omega-max: the mesh is too coarse for omega = 15 rad/s"),
])
def test_hydro_bad_input_gives_one_line_and_exit_2(argv, message, tmp_path, capsys):
    assert cli.main(["hydro", "--out", str(tmp_path), *argv]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and err[0].startswith(f"tethered-uav: {message}")
    assert not list(tmp_path.iterdir())


@pytest.mark.slow
def test_hydro_command_writes_its_table_and_figure(tmp_path, capsys):
    """A coarse, short table end to end: the NPZ with the command line, the mesh and the fits; the figure;
    the comparison printed with Table 1's and the authors' columns."""
    argv = ["hydro", "--out", str(tmp_path), "--omega-max", "2", "--panel", "0.05"]
    assert cli.main(argv) == 0
    t = tables.load("table1", tmp_path)
    command = str(t["command"])
    assert command.startswith("tethered-uav hydro --system table1") and all(
        part in command for part in (f"--out {tmp_path}", "--omega-max 2", "--panel 0.05"))
    assert float(t["panel"]) == 0.05 and t["omega"][-1] == 2.0 and int(t["faces"]) > 0
    assert str(t["capytaine"]) == bem.capytaine().__version__
    assert (tmp_path / "hydro_table1.png").stat().st_size > 10_000
    out = capsys.readouterr().out
    assert "| a22 | kg | 19.6 | 0.625 |" in out and "radiation fits" in out
