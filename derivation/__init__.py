"""Symbolic derivation of the tethered-UAV model (SymPy) and its export to CasADi."""
