"""Tethered UAV model runtime."""
__version__ = "0.1.0"
