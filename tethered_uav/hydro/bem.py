"""Boundary-element radiation and diffraction of a rigid floating body (capytaine, the ``[hydro]`` extra).

Only ``tethered-uav hydro`` and the tests import this module; a plain run reads the committed tables
(``hydro.tables``). Conventions: deep water, W's z up with the mean free surface at z = 0, the six
rigid-body modes surge, sway, heave, roll, pitch, yaw about the body's centre of gravity; capytaine's
added mass A(ω) and damping B(ω) are those of the radiation force −A ẍ − B ẋ (Cummins' equation).
"""
from __future__ import annotations

import logging
from types import ModuleType
from typing import Any

import numpy as np

from ..errors import ConfigError

DOFS = ("Surge", "Sway", "Heave", "Roll", "Pitch", "Yaw")
PANELS_PER_WAVELENGTH = 8      # capytaine's own limit: a wavelength of at least 8 panel radii
LID_DEPTH = 0.01               # the irregular-frequency lid, as a share of the draft below the surface


def capytaine() -> ModuleType:
    """The capytaine module, or one line naming the extra that provides it."""
    try:
        import capytaine as cpt
    except ImportError:
        raise ConfigError("hydro: needs capytaine: pip install 'tethered-uav[hydro]'") from None
    cpt.set_logging(logging.ERROR)
    return cpt


def wavelength(omega: float, g: float) -> float:
    """Deep-water wavelength 2π g / ω² of the dispersion relation k = ω²/g (as (11))."""
    return 2 * np.pi * g / omega ** 2


def check_resolution(body: Any, omega_max: float, g: float, where: str) -> None:
    """Raise one line if the mesh cannot resolve the shortest wave of the range (capytaine's rule)."""
    shortest, needed = wavelength(omega_max, g), body.minimal_computable_wavelength
    if shortest < needed:
        raise ConfigError(f"{where}: the mesh is too coarse for omega = {omega_max:g} rad/s: its wavelength "
                          f"{shortest:.4g} m is below {PANELS_PER_WAVELENGTH} panel radii ({needed:.4g} m); "
                          "give a smaller --panel or a lower --omega-max")


def solve(body: Any, omega: np.ndarray, headings: tuple[float, ...] | np.ndarray = (), rho: float = 1000.0,
          g: float = 9.81) -> Any:
    """Radiation of every dof of ``body`` (and diffraction at ``headings``, rad) at each ω: an xarray
    dataset with added_mass, radiation_damping (omega, influenced_dof, radiating_dof) and, with headings,
    excitation_force (omega, wave_direction, influenced_dof) per unit wave amplitude."""
    cpt = capytaine()
    problems = [cpt.RadiationProblem(body=body, radiating_dof=dof, omega=w, rho=rho, g=g)
                for w in omega for dof in body.dofs]
    problems += [cpt.DiffractionProblem(body=body, wave_direction=beta, omega=w, rho=rho, g=g)
                 for w in omega for beta in headings]
    results = cpt.BEMSolver().solve_all(problems, progress_bar=False)
    return cpt.assemble_dataset(results, hydrostatics=False)


def infinite_frequency(body: Any, rho: float = 1000.0) -> np.ndarray:
    """A(∞), 6 × 6: the radiation problem at ω = ∞ (capytaine's free-surface condition φ = 0)."""
    cpt = capytaine()
    problems = [cpt.RadiationProblem(body=body, radiating_dof=dof, omega=np.inf, rho=rho) for dof in body.dofs]
    ds = cpt.assemble_dataset(cpt.BEMSolver().solve_all(problems, progress_bar=False), hydrostatics=False)
    return ds.added_mass.sel(influenced_dof=list(body.dofs), radiating_dof=list(body.dofs)).values.reshape(
        len(body.dofs), len(body.dofs))


def hull_body(l_b: float, h_b: float, draft: float, panel: float, mass: float) -> Any:
    """The buoy's hull (MODEL.md: a cuboid l_b × h_b × h_b, its centre of gravity at its centre) floating
    at ``draft``: its wetted bottom and sides in panels of at most ``panel`` m (an even number along x and
    y, for the two reflection symmetries), a lid at the waterplane against irregular frequencies, and the
    six rigid-body modes about the centre of gravity."""
    cpt = capytaine()
    if not 0 < draft < h_b:
        raise ConfigError(f"hydro --draft: {draft:g} m is outside the hull (0 < draft < h_b = {h_b:g} m)")
    nx, ny = (2 * int(np.ceil(s / (2 * panel))) for s in (l_b, h_b))
    nz = int(np.ceil(draft / panel))
    hull = cpt.mesh_parallelepiped(size=(l_b, h_b, draft), center=(0, 0, -draft / 2), resolution=(nx, ny, nz),
                                   missing_sides={"top"}, reflection_symmetry=True)
    # capytaine's mesh_rectangle takes its size as (y, x) extents
    lid = cpt.mesh_rectangle(size=(h_b, l_b), center=(0, 0, -LID_DEPTH * draft), normal=(0, 0, 1),
                             resolution=(ny, nx), reflection_symmetry=True)
    cg = (0.0, 0.0, h_b / 2 - draft)
    return cpt.FloatingBody(mesh=hull, lid_mesh=lid, dofs=cpt.rigid_body_dofs(rotation_center=cg),
                            center_of_mass=cg, mass=mass)


def hull_tables(l_b: float, h_b: float, draft: float, mass: float, omega: np.ndarray, headings: np.ndarray,
                panel: float, rho: float, g: float) -> dict[str, np.ndarray]:
    """A(ω), B(ω), A(∞), the excitation per heading and the hydrostatic stiffness of the hull, with the
    mesh's size and capytaine's version: the arrays of a hydro table (``hydro.tables``)."""
    cpt = capytaine()
    body = hull_body(l_b, h_b, draft, panel, mass)
    check_resolution(body, float(np.max(omega)), g, "hydro --omega-max")
    ds = solve(body, omega, headings, rho, g)
    order = {"influenced_dof": list(DOFS), "radiating_dof": list(DOFS)}
    return {
        "omega": np.asarray(omega, float), "headings": np.asarray(headings, float),
        "A": ds.added_mass.sel(**order).transpose("omega", "influenced_dof", "radiating_dof").values,
        "B": ds.radiation_damping.sel(**order).transpose("omega", "influenced_dof", "radiating_dof").values,
        "A_inf": infinite_frequency(body, rho),
        "excitation": ds.excitation_force.sel(influenced_dof=list(DOFS)).transpose(
            "omega", "wave_direction", "influenced_dof").values,
        "stiffness": np.asarray(body.compute_hydrostatic_stiffness(rho=rho, g=g).sel(
            influenced_dof=list(DOFS), radiating_dof=list(DOFS)).values, float),
        "l_b": np.float64(l_b), "h_b": np.float64(h_b), "draft": np.float64(draft), "mass": np.float64(mass),
        "rho": np.float64(rho), "g": np.float64(g), "panel": np.float64(panel),
        "faces": np.int64(body.mesh.nb_faces), "lid_faces": np.int64(body.lid_mesh.nb_faces),
        "capytaine": np.str_(cpt.__version__),
    }
