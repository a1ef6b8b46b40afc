"""A scenario's ``[tether]`` table: the paper's rigid tether (the default) or the lumped-mass line.

``model = "rigid"``: the massless, inextensible tether with its taut/slack switch (every result as
without the table). ``model = "lumped"``: the line of ``model.tether_lumped`` (MODEL.md, "Lumped-mass
tether"), a line type of ``LINE_TYPES`` (``line``, default ``dyneema_3mm``) in ``N`` segments (a size
with a generated coupled step, default the manifest's) with its values overridden by ``w``, ``d``,
``EA``, ``BA``, ``C_dn``, ``C_dt``; its length is the plant's tether length l; ``integrator`` the line's
step (``INTEGRATORS``: "semi_implicit", the default, or "implicit" for a stiff or heavily damped line,
``sim.lumped``). ``resolve`` gives the table every value filled in, as the results JSON records it.
"""
from __future__ import annotations

from dataclasses import asdict

from ..errors import ConfigError
from ..model.tether_lumped import LINE_TYPES, VALUES, manifest
from ..sim.lumped import INTEGRATORS

MODELS = ("rigid", "lumped")
DEFAULT_LINE = "dyneema_3mm"


def resolve(table: dict, source: str) -> dict:
    """The [tether] table with every value filled in: {"model": "rigid"}, or the lumped line's model, line
    type, N and its numbers. One ConfigError line names a value that is unknown or would be ignored."""
    model = table.get("model", "rigid")
    if model not in MODELS:
        raise ConfigError(f"{source}: tether.model {model!r} is unknown (known: {', '.join(MODELS)})")
    if model == "rigid":
        extra = sorted(set(table) - {"model"})
        if extra:
            raise ConfigError(f"{source}: tether.{extra[0]} applies to the lumped tether only (tether.model = "
                              "'rigid'), so it would be ignored; add tether.model = 'lumped'")
        return {"model": "rigid"}
    name = table.get("line", DEFAULT_LINE)
    if name not in LINE_TYPES:
        raise ConfigError(f"{source}: tether.line {name!r} is unknown (known: {', '.join(LINE_TYPES)})")
    m = manifest()
    n = table.get("N", m["default_n"])
    if n not in m["step_sizes"]:
        raise ConfigError(f"{source}: tether.N = {n}: the lumped line's coupled step is generated for N = "
                          f"{' and '.join(map(str, m['step_sizes']))} only (derivation/tether_functions.py, STEP_SIZES)")
    integrator = table.get("integrator", INTEGRATORS[0])
    if integrator not in INTEGRATORS:
        raise ConfigError(f"{source}: tether.integrator {integrator!r} is unknown (known: {', '.join(INTEGRATORS)})")
    values = {**asdict(LINE_TYPES[name]), **{k: table[k] for k in VALUES if k in table}}
    return {"model": "lumped", "line": name, "N": n, **{k: float(values[k]) for k in VALUES}, "integrator": integrator}
