"""Tests of tethered_uav.compiled on a toy function group built in a temporary directory."""
from __future__ import annotations

import json
import multiprocessing
import os
import re
import shutil
import warnings
from pathlib import Path

import casadi as ca
import numpy as np
import pytest

from tethered_uav.errors import CacheError
from tethered_uav.model import compiled
from tethered_uav.model.compiled import CompilerMissingWarning, FastFunction, compile_function, load_group, remembered, verified
from tethered_uav.model.generated import Model, compile_all

GROUP = "toy"


def toy_functions() -> list[ca.Function]:
    """f(x, p), its (sparse) Jacobian, a matrix/scalar-valued g and h with a sparse input."""
    x, p = ca.SX.sym("x", 6), ca.SX.sym("p", 3)
    f = ca.vertcat(ca.sin(x[0]) * p[0] + ca.cos(x[1] * x[2]),
                   ca.sqrt(x[3] ** 2 + p[1] ** 2 + 1) * x[4],
                   ca.cos(x[5] + p[2]) * ca.sin(x[0] * x[3]),
                   x[1] * x[5] / ca.sqrt(1 + p[0] ** 2))
    g = ca.reshape(ca.vertcat(f, ca.sin(p[1:])), 2, 3)
    d = ca.SX.sym("d", ca.Sparsity.diag(3))
    return [ca.Function("f_toy", [x, p], [f], ["x", "p"], ["f"]),
            ca.Function("jac_f_toy", [x, p], [ca.jacobian(f, x)], ["x", "p"], ["jac"]),
            ca.Function("g_toy", [x, p], [g, ca.sumsqr(f)], ["x", "p"], ["g", "s"]),
            ca.Function("h_toy", [d, x], [ca.mtimes(d, x[:3]) + ca.cos(x[3:])], ["d", "x"], ["h"])]


def make_group(gen_dir: Path) -> dict[str, ca.Function]:
    """Write the generator's layout (NAME.c/.h, FUNCNAME.casadi, manifest.json) to gen_dir."""
    gen_dir.mkdir(parents=True, exist_ok=True)
    funcs = toy_functions()
    cg = ca.CodeGenerator(f"{GROUP}.c", {"with_header": True})
    for fn in funcs:
        cg.add(fn)
        fn.save(str(gen_dir / f"{fn.name()}.casadi"))
    cg.generate(f"{gen_dir}/")
    (gen_dir / "manifest.json").write_text(json.dumps({"groups": {GROUP: [fn.name() for fn in funcs]}}))
    return {fn.name(): fn for fn in funcs}


def random_args(fn: ca.Function, rng: np.random.Generator) -> list[np.ndarray]:
    return [ca.DM(fn.sparsity_in(i), rng.uniform(-2, 2, fn.nnz_in(i))).full() for i in range(fn.n_in())]


def dense_outputs(fn: ca.Function, args: list) -> list[np.ndarray]:
    return [np.array(ca.densify(out)) for out in fn.call(args)]


def assert_same(fn_a: ca.Function, fn_b: ca.Function, args: list) -> None:
    for a, b in zip(dense_outputs(fn_a, args), dense_outputs(fn_b, args)):
        np.testing.assert_allclose(a, b, rtol=1e-12, atol=1e-300)


@pytest.fixture(autouse=True)
def cache_dir(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> Path:
    monkeypatch.setenv("TETHERED_UAV_CACHE", str(tmp_path / "cache"))
    return tmp_path / "cache"


@pytest.fixture
def gen_dir(tmp_path: Path) -> Path:
    make_group(tmp_path / "generated")
    return tmp_path / "generated"


def libraries(cache: Path) -> list[Path]:
    return sorted(cache.glob("*.so"))


def test_compiled_matches_vm(gen_dir: Path, cache_dir: Path) -> None:
    reference = toy_functions()
    with warnings.catch_warnings():
        warnings.simplefilter("error", CompilerMissingWarning)
        funcs = load_group(gen_dir, GROUP)
    assert sorted(funcs) == sorted(fn.name() for fn in reference)
    assert all(fn.class_name() == "External" for fn in funcs.values())
    assert len(libraries(cache_dir)) == 1
    rng = np.random.default_rng(0)
    for ref in reference:
        for _ in range(100):
            assert_same(funcs[ref.name()], ref, random_args(ref, rng))
    assert load_group(gen_dir, GROUP) is funcs


def test_fast_function_matches_plain_call(gen_dir: Path) -> None:
    rng = np.random.default_rng(1)
    for fn in load_group(gen_dir, GROUP).values():
        fast = FastFunction(fn)
        for _ in range(5):
            args = random_args(fn, rng)
            expected = dense_outputs(fn, args)
            results = fast(*args)  # casadi-shaped (n, 1) arguments
            shaped = fast(*[a.reshape(buf.shape, order="F") for a, buf in zip(args, fast.inputs)])
            for res, again, exp, out in zip(results, shaped, expected, fast.outputs):
                np.testing.assert_array_equal(res, again)
                assert res is not out  # __call__ returns copies
                np.testing.assert_allclose(res, exp.reshape(res.shape, order="F"), rtol=1e-14, atol=0)
            # zero-copy path: outputs must follow changed inputs, not stay stale
            previous = [out.copy() for out in fast.outputs]
            args = random_args(fn, rng)
            for buf, arg in zip(fast.inputs, args):
                buf[...] = arg.reshape(buf.shape, order="F")
            fast.eval()
            for out, exp, old in zip(fast.outputs, dense_outputs(fn, args), previous):
                np.testing.assert_allclose(out, exp.reshape(out.shape, order="F"), rtol=1e-14, atol=0)
                assert not np.array_equal(out, old)


def _concurrent_worker(gen_dir: str, cache: str, barrier, queue) -> None:
    barrier.wait()
    fn = load_group(Path(gen_dir), GROUP, Path(cache))["jac_f_toy"]
    queue.put((fn.class_name(), np.array(ca.densify(fn(np.arange(6.0), np.ones(3))))))


def test_a_model_compiles_a_group_on_the_first_use_of_one_of_its_functions(gen_dir: Path, cache_dir: Path) -> None:
    """``Model`` over two groups: nothing is compiled until a function is called for; then only its group,
    and the values are the compiled ones (also through ``fast``)."""
    for ext in ("c", "h"):
        shutil.copy(gen_dir / f"{GROUP}.{ext}", gen_dir / f"other.{ext}")
    names = [fn.name() for fn in toy_functions()]
    (gen_dir / "manifest.json").write_text(json.dumps({"groups": {GROUP: names[:2], "other": names[2:]}}))
    model = Model(gen_dir)
    assert libraries(cache_dir) == [] and sorted(model.functions) == sorted(names)
    fn = model["jac_f_toy"]
    assert [p.name.split("-")[0] for p in libraries(cache_dir)] == [GROUP] and fn.class_name() == "External"
    args = random_args(fn, np.random.default_rng(3))
    assert_same(fn, toy_functions()[1], args)
    np.testing.assert_allclose(model.fast["jac_f_toy"](*args)[0], dense_outputs(fn, args)[0], rtol=1e-14)
    assert len(libraries(cache_dir)) == 1


def test_compile_all_builds_every_group_of_every_manifest_ahead_of_its_use(gen_dir: Path, cache_dir: Path) -> None:
    """``make warm``: the groups of both manifests (the JSON files that list groups) compiled into the cache; a
    model's first use then builds none."""
    for ext in ("c", "h"):
        shutil.copy(gen_dir / f"{GROUP}.{ext}", gen_dir / f"other.{ext}")
    (gen_dir / "other.json").write_text(json.dumps({"groups": {"other": ["f_toy"]}, "opt": {"other": "-O1"}}))
    (gen_dir / "notes.json").write_text(json.dumps({"what": "no groups"}))
    assert compile_all(gen_dir) == [GROUP, "other"]
    built = libraries(cache_dir)
    assert sorted(p.name.split("-")[0] for p in built) == sorted([GROUP, "other"])
    for key in [k for k in compiled._LOADED if k[0] == gen_dir.resolve()]:     # as a new process: nothing loaded
        del compiled._LOADED[key]
    assert Model(gen_dir)["g_toy"].class_name() == "External" and libraries(cache_dir) == built


def test_concurrent_first_loads(gen_dir: Path, tmp_path: Path) -> None:
    cache = tmp_path / "fresh_cache"
    ctx = multiprocessing.get_context("spawn")
    barrier, queue = ctx.Barrier(2), ctx.Queue()
    procs = [ctx.Process(target=_concurrent_worker, args=(str(gen_dir), str(cache), barrier, queue))
             for _ in range(2)]
    for proc in procs:
        proc.start()
    results = [queue.get(timeout=60) for _ in procs]
    for proc in procs:
        proc.join(timeout=60)
        assert proc.exitcode == 0
    expected = np.array(ca.densify(toy_functions()[1](np.arange(6.0), np.ones(3))))
    for class_name, value in results:
        assert class_name == "External"
        np.testing.assert_allclose(value, expected, rtol=1e-12, atol=1e-300)
    assert len(libraries(cache)) == 1
    lib = libraries(cache)[0]
    # nothing else: the library, its hash, its warnings and the lock that let one process build it
    assert sorted(p.name for p in cache.iterdir()) == [lib.name, lib.name + ".lock", lib.name + ".sha256", lib.name + ".warnings"]
    assert verified(lib)


@pytest.mark.skipif(shutil.which("cc") is None, reason="no C compiler")
def test_concurrent_first_loads_compile_once(gen_dir: Path, tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    """Two processes that load the same missing library at once: the compiler runs once (the other waits on
    the library's lock and finds it built), through a compiler that logs each call and takes half a second."""
    log, cc = tmp_path / "calls", tmp_path / "slow-cc"
    cc.write_text(f'#!/bin/sh\necho "$$" >> {log}\nsleep 0.5\nexec cc "$@"\n')
    cc.chmod(0o755)
    monkeypatch.setenv("CC", str(cc))
    cache = tmp_path / "fresh_cache"
    ctx = multiprocessing.get_context("spawn")
    barrier, queue = ctx.Barrier(2), ctx.Queue()
    procs = [ctx.Process(target=_concurrent_worker, args=(str(gen_dir), str(cache), barrier, queue)) for _ in range(2)]
    for proc in procs:
        proc.start()
    assert [queue.get(timeout=60)[0] for _ in procs] == ["External", "External"]
    for proc in procs:
        proc.join(timeout=60)
        assert proc.exitcode == 0
    assert len(log.read_text().split()) == 1


@pytest.mark.parametrize("compiler", ["/nonexistent/bin/cc", "false"])
def test_no_working_compiler_falls_back_to_vm(gen_dir: Path, cache_dir: Path, compiler: str,
                                              monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.setenv("CC", compiler)
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        funcs = load_group(gen_dir, GROUP)
    assert [w.category for w in caught] == [CompilerMissingWarning]
    assert "virtual machine" in str(caught[0].message)
    assert libraries(cache_dir) == []
    rng = np.random.default_rng(2)
    for ref in toy_functions():
        assert funcs[ref.name()].class_name() != "External"
        for _ in range(10):
            assert_same(funcs[ref.name()], ref, random_args(ref, rng))


@pytest.mark.parametrize("missing", [f"{GROUP}.c", "jac_f_toy.casadi", "manifest.json"])
def test_missing_generated_file(gen_dir: Path, missing: str) -> None:
    (gen_dir / missing).unlink()
    with pytest.raises(FileNotFoundError, match=re.escape(missing) + ".*make generate"):
        load_group(gen_dir, GROUP)


def test_cache_key_follows_source(gen_dir: Path, tmp_path: Path, cache_dir: Path) -> None:
    load_group(gen_dir, GROUP)
    first = libraries(cache_dir)
    same = shutil.copytree(gen_dir, tmp_path / "same")
    load_group(same, GROUP)
    assert libraries(cache_dir) == first  # identical source reuses the library
    changed = shutil.copytree(gen_dir, tmp_path / "changed")
    with open(changed / f"{GROUP}.c", "a") as src:
        src.write("\n/* modified */\n")
    funcs = load_group(changed, GROUP)
    assert len(libraries(cache_dir)) == 2 and first[0] in libraries(cache_dir)
    assert_same(funcs["f_toy"], toy_functions()[0], [np.ones(6), np.ones(3)])


def test_a_compiled_functions_key_follows_the_function(cache_dir: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    """compile_function keys its library on the function (its serialization), not on its name: the same
    function rebuilt reuses the library without generating C; one that differs by a constant gets its own."""
    x = ca.MX.sym("x", 2)
    twice, thrice = (ca.Function("scaled", [x], [k * ca.sin(x)]) for k in (2.0, 3.0))
    assert float(compile_function(twice, cache_dir)(np.ones(2))[0]) == pytest.approx(2 * np.sin(1.0), rel=1e-15)
    first = libraries(cache_dir)
    generated = []
    with monkeypatch.context() as m:
        m.setattr(ca.CodeGenerator, "generate", lambda self, *a: generated.append(1))
        again = compile_function(ca.Function("scaled", [x], [2.0 * ca.sin(x)]), cache_dir)
    assert libraries(cache_dir) == first and not generated and float(again(np.ones(2))[0]) == float(twice(np.ones(2))[0])
    assert float(compile_function(thrice, cache_dir)(np.ones(2))[0]) == pytest.approx(3 * np.sin(1.0), rel=1e-15)
    assert len(libraries(cache_dir)) == 2


def _scaled(k: float, made: list | None = None):
    """make() of remembered: the function k sin(x), counting its builds in made."""
    def make() -> ca.Function:
        if made is not None:
            made.append(k)
        x = ca.MX.sym("x", 2)
        return ca.Function("scaled", [x], [k * ca.sin(x)])
    return make


TWO = pytest.approx(2 * np.sin(1.0), rel=1e-15)


def _at_one(f: ca.Function) -> float:
    return float(f(np.ones(2))[0])


def test_a_remembered_function_loads_its_library_without_being_built(cache_dir: Path, monkeypatch) -> None:
    """remembered: a memo seen before loads the library it names, without make; another memo, or none, or
    $TETHERED_UAV_MEMO=off, builds; a memo file that is damaged, or names a library gone, only costs a build."""
    monkeypatch.setenv(compiled.MEMO, "on")
    made = []
    assert _at_one(remembered("two", _scaled(2.0, made), cache_dir)) == TWO
    [note] = (cache_dir / "memo").glob("*.json")
    again = remembered("two", _scaled(5.0, made), cache_dir)          # a hit: make is not called
    assert made == [2.0] and _at_one(again) == TWO
    assert _at_one(remembered("three", _scaled(3.0, made), cache_dir)) == pytest.approx(3 * np.sin(1.0), rel=1e-15)
    remembered(None, _scaled(2.0, made), cache_dir)
    monkeypatch.setenv(compiled.MEMO, "off")
    remembered("two", _scaled(2.0, made), cache_dir)
    assert made == [2.0, 3.0, 2.0, 2.0]
    monkeypatch.setenv(compiled.MEMO, "on")
    for damage in (lambda: note.write_text("{not json"),
                   lambda: [lib.unlink() for lib in libraries(cache_dir) if lib.name in note.read_text()]):
        damage()
        assert _at_one(remembered("two", _scaled(2.0, made), cache_dir)) == TWO
    assert made == [2.0, 3.0, 2.0, 2.0, 2.0, 2.0]
    assert _at_one(remembered("two", _scaled(5.0, made), cache_dir)) == TWO  # whole again


def test_a_memo_that_names_another_library_fails_its_check(cache_dir: Path, monkeypatch) -> None:
    """$TETHERED_UAV_MEMO=check builds on a hit too and fails, naming the memo, where the memo's library is not
    the one its function compiles to (a memo that misses something the function depends on)."""
    monkeypatch.setenv(compiled.MEMO, "check")
    remembered("k", _scaled(2.0), cache_dir)
    remembered("k", _scaled(2.0), cache_dir)                              # the same function: passes
    with pytest.raises(CacheError, match=r"memo/.*\.json remembers scaled-.*\.so for scaled, but building it gives"):
        remembered("k", _scaled(3.0), cache_dir)
    monkeypatch.setenv(compiled.MEMO, "often")
    with pytest.raises(CacheError, match=r"\$TETHERED_UAV_MEMO = 'often' is not one of on, off, check"):
        remembered("k", _scaled(2.0), cache_dir)


def test_the_memo_stamp_follows_every_file_but_the_bytecode(tmp_path: Path) -> None:
    code = tmp_path / "pkg"
    (code / "sub" / "__pycache__").mkdir(parents=True)
    (code / "sub" / "a.py").write_text("A = 1\n")
    stamps = [compiled.memo_stamp.__wrapped__(code)]
    (code / "sub" / "__pycache__" / "a.pyc").write_bytes(b"\0")
    assert compiled.memo_stamp.__wrapped__(code) == stamps[0]
    for change in (lambda: (code / "sub" / "a.py").write_text("A = 22\n"),                 # size
                   lambda: os.utime(code / "sub" / "a.py", ns=(1, 10 ** 18)),            # same size, other time
                   lambda: (code / "b.npz").write_bytes(b"")):                           # a new file
        change()
        stamps.append(compiled.memo_stamp.__wrapped__(code))
    assert len(set(stamps)) == 4
