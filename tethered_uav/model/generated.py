"""The generated model, compiled: right-hand sides, Jacobians, tension, energies, model terms.

Everything here comes from ``generated/`` (written by ``make generate`` from the SymPy
derivation); no physics is typed in this package. Inputs of every function are named:
``x`` state, ``u`` = [u1, u2, u3, u4], ``p`` parameters, ``t`` time, ``env`` waves, current
and wind (see ``Model.env_vector``).
"""
from __future__ import annotations

import json
import os
from collections.abc import Callable, Iterator, Mapping, Sequence
from functools import lru_cache
from pathlib import Path

import casadi as ca
import numpy as np

from .compiled import FastFunction, cached_function, digest, load_group
from .compiled import require as _require
from .environment import Waves
from .parameters import parameters

PACKAGED = Path(__file__).resolve().parents[1] / "_generated"     # an installed wheel's copy
SOURCE = Path(__file__).resolve().parents[2] / "generated"         # the source checkout's, the one written


def generated_dir() -> Path:
    """``$TETHERED_UAV_GENERATED``, else the copy inside an installed package, else the source
    checkout's ``generated/`` folder."""
    env = os.environ.get("TETHERED_UAV_GENERATED")
    if env:
        return Path(env)
    return PACKAGED if (PACKAGED / "manifest.json").is_file() else SOURCE


def compile_all(gen_dir: Path | None = None) -> list[str]:
    """Every group that a manifest of ``gen_dir`` (default ``generated_dir()``; a manifest: a JSON file with
    ``groups``, as ``manifest.json`` and ``tether_lumped.json``) lists, compiled into the cache (``load_group``) ahead
    of its first use, in turn; returns their names (``make warm``: CI runs it beside the regeneration, on the core
    that the regeneration leaves idle)."""
    folder = Path(gen_dir or generated_dir())
    done = []
    for listing in sorted(folder.glob("*.json")):
        for group in json.loads(listing.read_text()).get("groups", {}):
            load_group(folder, group, manifest=listing.name)
            done.append(group)
    return done


class _ByGroup(Mapping):
    """Function name -> ``make(group)[name]``, each group made on the first use of one of its names
    (a run compiles only the groups it calls)."""

    def __init__(self, groups: dict[str, list[str]], make: Callable[[str], dict]):
        self._group = {f: g for g, names in groups.items() for f in names}
        self._make, self._made = make, {}

    def __getitem__(self, name: str):
        if name not in self._made:
            self._made.update(self._make(self._group[name]))
        return self._made[name]

    def __iter__(self) -> Iterator[str]:
        return iter(self._group)

    def __len__(self) -> int:
        return len(self._group)


@lru_cache(maxsize=1)
def _code() -> str:
    """The hash of this module, which builds the specialized graphs: a cached graph of other code is built again."""
    return digest(Path(__file__))


class Model:
    """All generated function groups of one ``generated/`` folder, each compiled (``load_group``) when
    one of its functions is first used."""

    def __init__(self, gen_dir: Path | None = None):
        self.dir = Path(gen_dir) if gen_dir else generated_dir()
        manifest = self.dir / "manifest.json"
        if not manifest.is_file():
            raise FileNotFoundError(f"{manifest} is missing; run `make generate`")
        self.manifest = json.loads(manifest.read_text())
        groups = self.manifest["groups"]
        self.functions: Mapping[str, ca.Function] = _ByGroup(groups, lambda g: load_group(self.dir, g))
        self.fast: Mapping[str, FastFunction] = _ByGroup(
            groups, lambda g: {k: FastFunction(f) for k, f in load_group(self.dir, g).items()})
        """Low-overhead call path (``Function.buffer``) for every function."""
        self._graphs: dict[str, ca.Function] = {}
        self._specialized: dict[tuple, ca.Function] = {}

    def __getitem__(self, name: str) -> ca.Function:
        return self.functions[name]

    def casadi(self, name: str) -> ca.Function:
        """A generated function as its serialized expression graph (``NAME.casadi``): for AD, for
        building larger functions from it and for code generation, where the compiled one cannot go."""
        if name not in self._graphs:
            self._graphs[name] = ca.Function.load(str(_require(self.dir / f"{name}.casadi")))
        return self._graphs[name]

    def specialized(self, name: str, fixed: Mapping[str, float] | None = None,
                    outputs: Sequence[str] | None = None, bound: Mapping[str, Sequence[float]] | None = None
                    ) -> ca.Function:
        """``casadi(name)`` as one SX graph with the entries ``fixed`` of p and env (name -> value)
        taken as constants and only the ``outputs`` named (default all), for building the plant of
        one parameter set and sea. A plant switch's Piecewise folds to the branch taken, the terms
        of a wave of amplitude 0 vanish, and what no output needs is not computed; every value is
        the generated function's at these inputs. The inputs are unchanged (the fixed entries of p
        and env are not read), except the whole inputs ``bound`` (input name -> its values, e.g. the
        radiation fits ``rad``), which are constants and no longer inputs."""
        bound = {k: tuple(map(float, v)) for k, v in (bound or {}).items()}
        key = (name, tuple(sorted((fixed or {}).items())), tuple(outputs or ()), tuple(sorted(bound.items())))
        unknown = set(fixed or {}) - set(self.manifest["params"]) - set(self.manifest["env"])
        if unknown:
            raise KeyError(f"specialized: {sorted(unknown)} are neither parameters nor environment entries")
        if key not in self._specialized:
            source = _require(self.dir / f"{name}.casadi")
            self._specialized[key] = cached_function(f"{digest(source)} {_code()} {key!r}", name,
                                                     lambda: self._specialize(name, fixed, outputs, bound))
        return self._specialized[key]

    def _specialize(self, name: str, fixed: Mapping[str, float] | None, outputs: Sequence[str] | None,
                    bound: Mapping[str, tuple[float, ...]]) -> ca.Function:
        """``specialized``'s graph, built (what the cache keeps)."""
        f = self.casadi(name).expand()
        ins = f.sx_in()
        args = list(ins)
        for vec in ("p", "env"):
            names = list(self.manifest["params" if vec == "p" else "env"])
            entries = ca.vertsplit(ins[f.index_in(vec)])
            for k, v in (fixed or {}).items():
                if k in names:
                    entries[names.index(k)] = ca.SX(float(v))
            args[f.index_in(vec)] = ca.vertcat(*entries)
        for k, v in bound.items():
            args[f.index_in(k)] = ca.SX(ca.DM(v))
        outs = dict(zip(f.name_out(), f.call(args)))
        keep = list(outputs or f.name_out())
        free = [i for i, k in enumerate(f.name_in()) if k not in bound]
        return ca.Function(name, [ins[i] for i in free], [outs[k] for k in keep],
                           [f.name_in(i) for i in free], keep, {"cse": True})

    @property
    def n_waves(self) -> int:
        return int(self.manifest["n_waves"])

    def param_vector(self, overrides: dict[str, float] | None = None, system: str = "table1") -> np.ndarray:
        """The validated parameters of ``system`` with ``overrides``, ordered as the generated
        functions expect; raises ParameterError naming a bad parameter and its rule."""
        values = parameters(system, overrides)
        return np.array([values[k] for k in self.manifest["params"]], float)

    def env_vector(self, waves: Waves = Waves(), U_1: float = 0.0, psi_1: float = 0.0,
                   wind: tuple[float, float] = (0.0, 0.0)) -> np.ndarray:
        """[A_n, omega_n = 2 pi / T_n, psi_w,n, sigma_n] for n <= n_waves, current, wind."""
        n = len(waves.A)
        if not (len(waves.T) == len(waves.psi_w) == len(waves.sigma) == n):
            raise ValueError("waves: A, T, psi_w and sigma must have the same length")
        if n > self.n_waves:
            raise ValueError(f"waves: {n} components given, the generated model holds {self.n_waves}")
        if any(T <= 0 for T in waves.T):
            raise ValueError("waves: every period T must be > 0")
        pad = [0.0] * (self.n_waves - n)
        omega = [2 * np.pi / T for T in waves.T]
        return np.array([*waves.A, *pad, *omega, *pad, *waves.psi_w, *pad, *waves.sigma, *pad,
                         U_1, psi_1, *wind], float)


@lru_cache(maxsize=None)
def load(gen_dir: str | None = None) -> Model:
    """The model of ``gen_dir`` (default: the project's generated/), loaded once per process."""
    return Model(Path(gen_dir) if gen_dir else None)
