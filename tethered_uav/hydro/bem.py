"""Boundary-element radiation and diffraction of a rigid floating body (capytaine, the ``[hydro]`` extra).

Only ``tethered-uav hydro`` and the tests import this module; a plain run reads the committed tables
(``hydro.tables``). Conventions: deep water, W's z up with the mean free surface at z = 0, the six
rigid-body modes surge, sway, heave, roll, pitch, yaw about the body's centre of gravity; capytaine's
added mass A(ω) and damping B(ω) are those of the radiation force −A ẍ − B ẋ (Cummins' equation).
"""
from __future__ import annotations

import logging

import numpy as np

from ..errors import ConfigError

DOFS = ("Surge", "Sway", "Heave", "Roll", "Pitch", "Yaw")
PANELS_PER_WAVELENGTH = 8      # capytaine's own limit: a wavelength of at least 8 panel radii
LID_DEPTH = 0.01               # the irregular-frequency lid, as a share of the draft below the surface


def capytaine():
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


def check_resolution(body, omega_max: float, g: float, where: str) -> None:
    """Raise one line if the mesh cannot resolve the shortest wave of the range (capytaine's rule)."""
    shortest, needed = wavelength(omega_max, g), body.minimal_computable_wavelength
    if shortest < needed:
        raise ConfigError(f"{where}: the mesh is too coarse for omega = {omega_max:g} rad/s: its wavelength "
                          f"{shortest:.4g} m is below {PANELS_PER_WAVELENGTH} panel radii ({needed:.4g} m); "
                          "give a smaller --panel or a lower --omega-max")


def solve(body, omega: np.ndarray, headings: np.ndarray = np.array([]), rho: float = 1000.0, g: float = 9.81):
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


def infinite_frequency(body, rho: float = 1000.0) -> np.ndarray:
    """A(∞), 6 × 6: the radiation problem at ω = ∞ (capytaine's free-surface condition φ = 0)."""
    cpt = capytaine()
    problems = [cpt.RadiationProblem(body=body, radiating_dof=dof, omega=np.inf, rho=rho) for dof in body.dofs]
    ds = cpt.assemble_dataset(cpt.BEMSolver().solve_all(problems, progress_bar=False), hydrostatics=False)
    return ds.added_mass.sel(influenced_dof=list(body.dofs), radiating_dof=list(body.dofs)).values.reshape(
        len(body.dofs), len(body.dofs))
