"""What a completed run did not do: its warnings, recorded in the results JSON (``meta["warnings"]``)
and printed by the command line.

A run's status says only how it ended: "completed" is a run that reached its end time with every
value finite. A tow can still be lost on the way; ``warnings`` names it:

* ``never coupled``: the tether was not taut once in the run after the pull began (the schedule's
  ``t_velocity``), while the run went on at least ``GRACE`` s after it;
* ``tow lost``: taut after the pull began, then slack for the last ``LOST`` s of the run or more;
* ``thrust pinned``: the thrust command held at its limit for ``PINNED`` s or more at a stretch
  (brief saturations in the transients of C1 and C2, under half a second, are not named).

``thrust_at_limit_s`` is the whole time the thrust command spent at its limit.
"""
from __future__ import annotations

import numpy as np

GRACE = 5.0       # s after the pull begins without a taut tether: never coupled
LOST = 5.0        # s of slack tether at the end of a run, after coupling: the tow is lost
PINNED = 2.0      # s at a stretch with the thrust command at its limit


def _longest(mask: np.ndarray) -> tuple[int, int]:
    """(start, length) of the longest run of True in mask ((0, 0) if none)."""
    edges = np.flatnonzero(np.diff(np.concatenate([[0], mask.astype(int), [0]])))
    if not len(edges):
        return 0, 0
    starts, ends = edges[::2], edges[1::2]
    i = int(np.argmax(ends - starts))
    return int(starts[i]), int(ends[i] - starts[i])


def thrust_at_limit(columns: dict[str, np.ndarray], u1_max: float) -> np.ndarray:
    """Rows whose thrust command is at its limit u1_max."""
    return np.asarray(columns["u1_cmd"]) >= u1_max * (1 - 1e-9)


def warnings(columns: dict[str, np.ndarray], t_pull: float, u1_max: float) -> list[str]:
    """The warnings of a run's columns (see the module's text); [] for a tow that went as planned."""
    t, taut = np.asarray(columns["t"]), np.asarray(columns["coupled"]) > 0.5
    if len(t) < 2:
        return []
    dt, out = float(t[1] - t[0]), []
    after = t >= t_pull - 1e-9
    if not taut[after].any():
        if t[-1] - t_pull >= GRACE:
            out.append(f"never coupled: the tether was not taut once after the pull began at t = {t_pull:g} s "
                       f"(to t = {t[-1]:g} s)")
    else:
        last = float(t[after][taut[after]][-1])
        if t[-1] - last >= LOST:
            out.append(f"tow lost: the tether slack from t = {last:.2f} s to the end ({t[-1] - last:.1f} s)")
    start, n = _longest(thrust_at_limit(columns, u1_max))
    if n * dt >= PINNED:
        out.append(f"thrust pinned at its limit u1_max = {u1_max:g} N for {n * dt:.1f} s from t = {t[start]:.2f} s")
    return out
