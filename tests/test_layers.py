"""The package's architecture as its folders show it: every import goes down the layers
(version < errors < model < control < sim < io < scenarios < viz < hydro < api, cli; hydro, the BEM
tables and their command, reads the systems of scenarios), the runtime never imports the SymPy
derivation, and no module imports itself through others."""
from __future__ import annotations

import ast
from pathlib import Path

PACKAGE = Path(__file__).resolve().parents[1] / "tethered_uav"
LAYERS = ["version", "errors", "model", "control", "sim", "io", "scenarios", "viz", "hydro", "api", "cli"]


def _modules(package: Path) -> dict[str, Path]:
    out = {}
    for path in package.rglob("*.py"):
        rel = path.relative_to(package.parent).with_suffix("")
        parts = list(rel.parts)
        if parts[-1] == "__init__":
            parts = parts[:-1]
        out[".".join(parts)] = path
    return out


def _imports(name: str, path: Path, known: set[str]) -> set[str]:
    """The package modules that module `name` imports (at any depth of its code)."""
    package = name if path.name == "__init__.py" else name.rsplit(".", 1)[0]
    found = set()
    for node in ast.walk(ast.parse(path.read_text())):
        if isinstance(node, ast.ImportFrom):
            base = node.module or ""
            if node.level:
                up = package.split(".")
                base = ".".join(up[:len(up) - node.level + 1] + ([base] if base else []))
            for alias in node.names:
                full = f"{base}.{alias.name}"
                found.add(full if full in known else base)
        elif isinstance(node, ast.Import):
            found.update(a.name for a in node.names)
    return {m for m in found if m in known and m != name}


def _layer(module: str) -> int | None:
    parts = module.split(".")
    return LAYERS.index(parts[1]) if len(parts) > 1 and parts[1] in LAYERS else None


def _graph(package: Path = PACKAGE) -> dict[str, set[str]]:
    mods = _modules(package)
    return {m: _imports(m, p, set(mods)) for m, p in mods.items()}


def test_every_module_has_a_layer():
    strays = [m for m in _graph() if m != "tethered_uav" and _layer(m) is None]
    assert strays == []


def test_every_sub_package_is_a_regular_package():
    missing = [d for d in PACKAGE.rglob("*") if d.is_dir() and any(d.glob("*.py")) and not (d / "__init__.py").is_file()]
    assert missing == []


def test_imports_go_down_the_layers():
    wrong = [(m, d) for m, deps in _graph().items() for d in deps
             if _layer(m) is not None and _layer(d) is not None and _layer(d) > _layer(m)]
    assert wrong == []


def _top_level_imports(path: Path) -> set[str]:
    """Every top-level name that a module imports, relative imports aside (at any depth of its code)."""
    names = set()
    for node in ast.walk(ast.parse(path.read_text())):
        if isinstance(node, ast.ImportFrom) and not node.level and node.module:
            names.add(node.module.split(".")[0])
        elif isinstance(node, ast.Import):
            names.update(a.name.split(".")[0] for a in node.names)
    return names


def test_the_runtime_never_imports_the_derivation_or_sympy():
    wrong = {m: sorted(_top_level_imports(p) & {"derivation", "sympy", "mpmath"}) for m, p in _modules(PACKAGE).items()}
    assert {m: n for m, n in wrong.items() if n} == {}


def test_the_derivation_is_beside_the_runtime_not_inside_it():
    assert (PACKAGE.parent / "derivation" / "model.py").is_file() and not (PACKAGE / "derivation").exists()


def _cycles(graph: dict[str, set[str]]) -> list[list[str]]:
    state, cycles = {}, []

    def visit(m: str, stack: list[str]) -> None:
        state[m] = "open"
        for d in sorted(graph[m]):
            if state.get(d) == "open":
                cycles.append(stack[stack.index(d):] + [d])
            elif d not in state:
                visit(d, stack + [d])
        state[m] = "done"

    for m in sorted(graph):
        if m not in state:
            visit(m, [m])
    return cycles


def test_no_import_cycle():
    assert _cycles(_graph()) == []


def test_the_checks_see_a_cycle_and_an_upward_import(tmp_path):
    """The checks above can fail: a package with sim -> scenarios -> sim is caught by both."""
    pkg = tmp_path / "tethered_uav"
    for sub in ("sim", "scenarios"):
        (pkg / sub).mkdir(parents=True)
        (pkg / sub / "__init__.py").write_text("")
    (pkg / "__init__.py").write_text("")
    (pkg / "sim" / "loop.py").write_text("from ..scenarios import run\n")
    (pkg / "scenarios" / "run.py").write_text("def f():\n    from ..sim import loop\n")
    graph = _graph(pkg)
    assert graph["tethered_uav.sim.loop"] == {"tethered_uav.scenarios.run"}
    assert _layer("tethered_uav.scenarios.run") > _layer("tethered_uav.sim.loop")
    assert _cycles(graph) == [["tethered_uav.scenarios.run", "tethered_uav.sim.loop", "tethered_uav.scenarios.run"]]


def test_the_dsvcs_is_both_kinds_of_controller_and_a_plain_function_is_neither_compiled():
    from tethered_uav.control.base import CompiledController, Controller
    from tethered_uav.scenarios import config
    from tethered_uav.scenarios.run import setup
    _, ctl, *_ = setup(config.load("C1"), duration=0.1)
    assert isinstance(ctl, Controller) and isinstance(ctl, CompiledController)

    class Hover:
        dt = 0.02

        def __call__(self, t, x, taut):
            return [49.05, 0, 0, 0]
    assert isinstance(Hover(), Controller) and not isinstance(Hover(), CompiledController)
