"""The sea and the air of Section 2.4 (waves (11), current (16), wind (27)) and the actuators of
Section 4.1, as the inputs of the generated functions take them."""
from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass


@dataclass(frozen=True)
class Waves:
    """Wave components of (11): amplitudes A (m), periods T (s), directions psi_w, phases sigma."""
    A: tuple[float, ...] = ()
    T: tuple[float, ...] = ()
    psi_w: tuple[float, ...] = ()
    sigma: tuple[float, ...] = ()



@dataclass(frozen=True)
class Environment:
    """Water and air (Section 2.4): waves, the current U_1 at psi_1, wind U_wd plus a gust(t)."""
    waves: Waves = Waves()
    U_1: float = 0.0
    psi_1: float = 0.0
    wind: tuple[float, float] = (0.0, 0.0)
    gust: Callable[[float], tuple[float, float]] | None = None


@dataclass(frozen=True)
class Actuators:
    """Section 4.1: motor time constant and thrust limit (thrust-to-weight about 2.5)."""
    tau_m: float = 0.05
    u1_max: float = 120.0
