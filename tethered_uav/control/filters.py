"""The two signal helpers of the controller: angle wrapping and the first-order low-pass.
Both take CasADi expressions or numbers."""
from __future__ import annotations

import casadi as ca
import numpy as np


def wrap(x):
    """x wrapped to [-pi, pi): (x + pi) mod 2 pi - pi, the modulo taking the divisor's sign; a
    CasADi expression or numbers (numpy arrays included)."""
    if isinstance(x, (ca.SX, ca.MX, ca.DM)):
        m = ca.fmod(x + np.pi, 2 * np.pi)
        return ca.if_else(m < 0, m + 2 * np.pi, m) - np.pi
    return np.mod(np.asarray(x, float) + np.pi, 2 * np.pi) - np.pi


def lowpass(y, u, dt: float, tau):
    """One step of dt of the first-order lag tau y' = u - y, backward Euler: y + dt / (tau + dt) (u - y)."""
    return y + dt / (tau + dt) * (u - y)
