"""Named slices of the flat vectors that the compiled closed loop carries from step to step."""
from __future__ import annotations

import casadi as ca


class Layout:
    """Named slices of a flat vector, in the order given."""

    def __init__(self, *fields: tuple[str, int]):
        self.slices: dict[str, slice] = {}
        self.size = 0
        for name, n in fields:
            self.slices[name] = slice(self.size, self.size + n)
            self.size += n

    def split(self, v) -> dict:
        """The named parts of v (CasADi column, or numpy along the first axis)."""
        return {k: v[s] for k, s in self.slices.items()}

    def join(self, parts: dict) -> ca.MX:
        return ca.vertcat(*(parts[k] for k in self.slices))
