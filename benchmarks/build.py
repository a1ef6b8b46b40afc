"""``make generate`` wall time and the first-use compile time, each in a subprocess.

* generate: ``python -m derivation.generate --out TMP`` (derivation -> CasADi -> C), so the
  committed ``generated/`` is not touched; the output is compared with it byte for byte.
* first-use compile: a fresh process with ``TETHERED_UAV_CACHE`` set to an empty temporary
  folder loads ``tethered_uav.model.generated.load()`` and compiles every generated C group (a run compiles
  only the groups it calls, on first use; here all of them) and then builds
  and compiles C1's closed-loop rollout (``build_step`` + ``compile_rollout``: codegen and cc);
  and, with another empty cache, the whole ``tethered-uav run C1`` process (first use end to end).
"""
from __future__ import annotations

import json
import os
import shutil
import sys
import tempfile
from pathlib import Path

from .common import ROOT, Floor, Section, fmt_load, loadavg, run_process, say, sec

FLOOR_GENERATE = 120.0
FLOOR_COMPILE = 60.0
FLOOR_COMPILE_28 = 8.0   # s, issue 28

_PROBE = r"""
import json, time, warnings
t0 = time.perf_counter()
with warnings.catch_warnings(record=True) as caught:
    warnings.simplefilter("always")
    from tethered_uav.model import generated as dynamics
    t1 = time.perf_counter()
    m = dynamics.load()
    external = sum(f.class_name() == "External" for f in m.functions.values())   # compiles every group
    t2 = time.perf_counter()
    from tethered_uav.sim import closed_loop as cl
    from tethered_uav.scenarios import run as scenarios
    plant, ctl, x0, hover, T = scenarios.setup(scenarios.scenario("C1"), seed=0)
    t3 = time.perf_counter()
    step = cl.build_step(plant, ctl)
    t4 = time.perf_counter()
    chunk = cl.compile_rollout(step)
    t5 = time.perf_counter()
print(json.dumps({"import": t1 - t0, "load": t2 - t1, "setup": t3 - t2, "build_step": t4 - t3,
                  "compile_rollout": t5 - t4, "groups": len(m.manifest["groups"]),
                  "external": external,
                  "functions": len(m.functions), "rollout_class": chunk.class_name(),
                  "warnings": [str(w.message)[:200] for w in caught]}))
"""


def generate() -> tuple[float, list[str], int]:
    with tempfile.TemporaryDirectory(prefix="bench-generate-") as tmp:
        wall, _ = run_process([sys.executable, "-m", "derivation.generate", "--out", tmp])
        fresh = {p.name: p.read_bytes() for p in Path(tmp).iterdir()}
    have = {p.name: p.read_bytes() for p in (ROOT / "generated").iterdir() if p.name != "ERRATA.md"}
    return wall, sorted(n for n in fresh.keys() | have.keys() if fresh.get(n) != have.get(n)), len(fresh)


def first_use() -> tuple[float, dict, float, int]:
    cache = Path(tempfile.mkdtemp(prefix="bench-cold-cache-"))
    cache2 = Path(tempfile.mkdtemp(prefix="bench-cold-cache-"))
    out = Path(tempfile.mkdtemp(prefix="bench-cold-out-"))
    try:
        wall, proc = run_process([sys.executable, "-c", _PROBE], env={**os.environ, "TETHERED_UAV_CACHE": str(cache)})
        info = json.loads(proc.stdout.strip().splitlines()[-1])
        info["libraries"] = len(list(cache.glob("*.so")))
        exe = Path(sys.executable).with_name("tethered-uav")
        cli = [str(exe)] if exe.is_file() else [sys.executable, "-m", "tethered_uav.cli"]
        wall_run, _ = run_process([*cli, "run", "C1", "--out", str(out), "--quiet"],
                                  env={**os.environ, "TETHERED_UAV_CACHE": str(cache2)})
        n_run = len(list(cache2.glob("*.so")))
    finally:
        for d in (cache, cache2, out):
            shutil.rmtree(d, ignore_errors=True)
    return wall, info, wall_run, n_run


def _libraries(n: int) -> str:
    return f"{n} librar{'y' if n == 1 else 'ies'}"


def section(do_generate: bool = True, do_compile: bool = True) -> Section:
    la = loadavg()
    say(f"\n== make generate and first-use compile (load {fmt_load(la)})")
    floors, parts = [], []
    if do_generate:
        wall, diff, n = generate()
        say(f"  python -m derivation.generate --out TMP: {sec(wall)}; "
            f"differs from generated/ in {diff or 'nothing'}")
        floors.append(Floor("7", "`make generate` ≤ 2 min", sec(wall), wall <= FLOOR_GENERATE,
                            "`python -m derivation.generate --out TMP` subprocess wall time (one run)"))
        parts.append(f"- `make generate`: `{Path(sys.executable).name} -m derivation.generate --out TMP` (what the "
                     f"Makefile target runs, into a temporary folder): **{sec(wall)}** wall time, one run; "
                     f"{n} files written, identical byte for byte to the committed `generated/` (ERRATA.md aside): "
                     f"{'yes' if not diff else 'NO, differs in ' + ', '.join(diff)}.")
    else:
        floors.append(Floor("7", "`make generate` ≤ 2 min", "not measured (skipped)", None, ""))
    if do_compile:
        wall, info, wall_run, n_run = first_use()
        total = info["load"] + info["build_step"] + info["compile_rollout"]
        say(f"  first use: dynamics.load() {sec(info['load'])} ({info['libraries'] - 1} groups), build_step "
            f"{sec(info['build_step'])}, compile_rollout {sec(info['compile_rollout'])}; process {sec(wall)}; "
            f"cold `tethered-uav run C1` {sec(wall_run)}")
        floors.append(Floor("7", "first-use compile ≤ 60 s",
                            f"{sec(total)} (process {sec(wall)}; cold `tethered-uav run C1` {sec(wall_run)})",
                            total <= FLOOR_COMPILE,
                            "empty cache: `dynamics.load()` + C1's `build_step` + `compile_rollout`, one run"))
        floors.append(Floor("28", "first-use compile of the closed loop ≤ 8 s",
                            f"{sec(wall_run)} (the whole cold `tethered-uav run C1`, {_libraries(n_run)} compiled)",
                            wall_run <= FLOOR_COMPILE_28,
                            "empty cache: the first `tethered-uav run C1` process end to end, interpreter start and the "
                            "run included; it compiles only what the run calls (a generated group on the first use of "
                            "one of its functions) and the closed loop's mapaccum source (see the parts below)"))
        compiled = info["external"] == info["functions"] and info["rollout_class"] == "External"
        parts.append(
            f"- First-use compile, a fresh process with `TETHERED_UAV_CACHE` an empty temporary folder (one run): "
            f"`import tethered_uav.dynamics` {sec(info['import'])}; `dynamics.load()` compiling the "
            f"{info['groups']} generated C groups (`cc` with `tethered_uav.model.compiled.CFLAGS`, one after the other) "
            f"**{sec(info['load'])}**; C1's `scenarios.setup` {sec(info['setup'])}; `closed_loop.build_step` "
            f"{sec(info['build_step'])}; `closed_loop.compile_rollout` (codegen of the mapaccum and cc) "
            f"**{sec(info['compile_rollout'])}**; compile total **{sec(total)}**; the whole process {sec(wall)}. "
            f"{info['libraries']} libraries written; all {info['functions']} functions and the rollout compiled "
            f"(`External`): {'yes' if compiled else 'NO (VM fallback)'}"
            + (f"; warnings: {info['warnings']}" if info["warnings"] else "") + ".")
        parts.append(f"- First use end to end: `tethered-uav run C1 --quiet` with another empty cache folder "
                     f"(compiles the {_libraries(n_run)} the run calls, then runs C1 and writes its files): "
                     f"**{sec(wall_run)}** process wall time.")
    else:
        floors.append(Floor("7", "first-use compile ≤ 60 s", "not measured (skipped)", None, ""))
        floors.append(Floor("28", "first-use compile of the closed loop ≤ 8 s", "not measured (skipped)", None, ""))
    md = f"""## 4. `make generate` and first-use compile

Load average at the start of this section: {fmt_load(la)}.

{chr(10).join(parts) if parts else '(skipped)'}
"""
    return Section("build", md, floors, la)
