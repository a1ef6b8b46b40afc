"""A CasADi function's generated C evaluated on several argument sets at once, in the lanes of the
CPU's vector registers (SIMD): ``compile_lanes(f)`` -> ``LaneFunction``.

The C that CasADi generates for f is compiled as C++ with ``casadi_real`` a vector of ``lanes``
doubles (8 with AVX-512, 4 with AVX2, else 2): every arithmetic operation, comparison and
``if_else`` acts lane by lane, sin, cos, exp, log and tanh go to glibc's vector math library
(libmvec) on x86-64 Linux, the other functions of libm are called lane by lane. A ``Function.if_else``
(a switch that evaluates only the branch taken) evaluates its branch when every lane takes it, and
both branches, each lane keeping its own, when the lanes differ. A lane's values are therefore
those of its own arguments whatever the other lanes hold; they equal f's own C to rounding
(libmvec's functions are within 4 ulp; the compiler contracts nothing into fused multiply-adds).

The library is cached like ``compiled.compile_function``'s, keyed on f, this module's source and
the CPU (the code is compiled for the CPU it runs on, ``-march=native``).
"""
from __future__ import annotations

import ctypes
import platform
import re
import sys
import tempfile
from collections.abc import Iterator
from pathlib import Path

import casadi
import numpy as np

from .compiled import _cached_library, default_cache_dir, function_key, generate_c, load_verified

LEVEL = "-O1"              # C1's closed loop compiles in 2 s and runs as fast as at -O3 (-O0: 15x slower, nothing inlined)
FLAGS = (LEVEL, "-march=native", "-ffp-contract=off", "-std=gnu++17", "-fPIC", "-shared")
WIDEST = 8                 # the most lanes of any CPU here (AVX-512's 8 doubles)
VECTOR_MATH = platform.machine().lower() in ("x86_64", "amd64") and sys.platform.startswith("linux")

PRELUDE = r"""/* casadi_real as a vector of CASADI_LANES doubles (tethered_uav.model.lanes) */
#include <math.h>
#if defined(__AVX512F__)
#define CASADI_LANES 8
#define CASADI_MV "eN8"
#elif defined(__AVX2__)
#define CASADI_LANES 4
#define CASADI_MV "dN4"
#else
#define CASADI_LANES 2
#define CASADI_MV "bN2"
#endif
typedef double casadi_vd __attribute__((vector_size(8 * CASADI_LANES), aligned(8)));
typedef long long casadi_vi __attribute__((vector_size(8 * CASADI_LANES), aligned(8)));
struct casadi_lanes {
  casadi_vd v;
  casadi_lanes() = default;
  casadi_lanes(double x) : v(casadi_vd{} + x) {}
  casadi_lanes(casadi_vd x) : v(x) {}
};
typedef casadi_lanes V;
static inline V casadi_truth(casadi_vi m) { return __builtin_convertvector(-m, casadi_vd); }
static inline V operator+(V a, V b) { return a.v + b.v; }
static inline V operator-(V a, V b) { return a.v - b.v; }
static inline V operator*(V a, V b) { return a.v * b.v; }
static inline V operator/(V a, V b) { return a.v / b.v; }
static inline V operator-(V a) { return -a.v; }
static inline V& operator+=(V& a, V b) { a.v += b.v; return a; }
static inline V& operator-=(V& a, V b) { a.v -= b.v; return a; }
static inline V& operator*=(V& a, V b) { a.v *= b.v; return a; }
static inline V& operator/=(V& a, V b) { a.v /= b.v; return a; }
static inline V operator<(V a, V b) { return casadi_truth(a.v < b.v); }
static inline V operator<=(V a, V b) { return casadi_truth(a.v <= b.v); }
static inline V operator==(V a, V b) { return casadi_truth(a.v == b.v); }
static inline V operator!=(V a, V b) { return casadi_truth(a.v != b.v); }
static inline V operator!(V a) { return casadi_truth(a.v == 0); }
static inline V operator&&(V a, V b) { return casadi_truth((a.v != 0) & (b.v != 0)); }
static inline V operator||(V a, V b) { return casadi_truth((a.v != 0) | (b.v != 0)); }
/* (c?x:0), lane by lane (a NaN c is true, as in C) */
static inline V casadi_if_zero(V c, V x) { return c.v != 0 ? x.v : casadi_vd{}; }
#define CASADI_LANEWISE1(F) static inline V F(V a) { \
  V r; for (int l = 0; l < CASADI_LANES; ++l) r.v[l] = ::F(a.v[l]); return r; }
#define CASADI_LANEWISE2(F) static inline V F(V a, V b) { \
  V r; for (int l = 0; l < CASADI_LANES; ++l) r.v[l] = ::F(a.v[l], b.v[l]); return r; }
#ifdef CASADI_VECTOR_MATH
typedef double casadi_va __attribute__((vector_size(8 * CASADI_LANES)));
#define CASADI_VECTOR1(F) extern "C" casadi_va casadi_mv_##F(casadi_va) __asm__("_ZGV" CASADI_MV "v_" #F); \
  static inline V F(V a) { return (casadi_vd) casadi_mv_##F((casadi_va) a.v); }
CASADI_VECTOR1(sin) CASADI_VECTOR1(cos) CASADI_VECTOR1(exp) CASADI_VECTOR1(log) CASADI_VECTOR1(tanh)
#else
CASADI_LANEWISE1(sin) CASADI_LANEWISE1(cos) CASADI_LANEWISE1(exp) CASADI_LANEWISE1(log) CASADI_LANEWISE1(tanh)
#endif
CASADI_LANEWISE1(tan) CASADI_LANEWISE1(sqrt) CASADI_LANEWISE1(atan) CASADI_LANEWISE1(asin) CASADI_LANEWISE1(acos)
CASADI_LANEWISE1(floor) CASADI_LANEWISE1(ceil) CASADI_LANEWISE1(sinh) CASADI_LANEWISE1(cosh) CASADI_LANEWISE1(erf)
CASADI_LANEWISE1(expm1) CASADI_LANEWISE1(log1p)
CASADI_LANEWISE2(fmod) CASADI_LANEWISE2(atan2) CASADI_LANEWISE2(pow)
/* C's fmin and fmax: a NaN argument gives the other one */
static inline V fmin(V a, V b) { casadi_vd r = a.v < b.v ? a.v : b.v; r = b.v != b.v ? a.v : r; return a.v != a.v ? b.v : r; }
static inline V fmax(V a, V b) { casadi_vd r = a.v > b.v ? a.v : b.v; r = b.v != b.v ? a.v : r; return a.v != a.v ? b.v : r; }
static inline V casadi_fmin(V a, V b) { return fmin(a, b); }
static inline V casadi_fmax(V a, V b) { return fmax(a, b); }
static inline void casadi_copy(const V* x, long long n, V* y) {
  if (y) { if (x) __builtin_memmove(y, x, n * sizeof(V)); else for (long long i = 0; i < n; ++i) y[i] = 0.; }
}
static inline V casadi_fabs(V a) { return (casadi_vd) ((casadi_vi) a.v & ~(casadi_vi{} + (1LL << 63))); }
static inline V casadi_sign(V x) { return x.v < 0 ? casadi_vd{} - 1 : x.v > 0 ? casadi_vd{} + 1 : x.v; }
/* the lanes whose switch input is nonzero as an integer (casadi_to_int), one bit each */
static inline int casadi_lane_mask(const V* c) {
  int m = 0;
  if (c) for (int l = 0; l < CASADI_LANES; ++l) m |= ((long long) c->v[l] != 0) << l;
  return m;
}
#define casadi_real casadi_lanes
"""
REPLACED = ("fmax", "fmin", "fabs", "sign", "copy")     # CasADi's helpers that the prelude defines for lanes
SWITCH = re.compile(
    r"/\* (\w+):\(.*?\)->\((.*?)\) \*/\n"
    r"static int (casadi_f\d+)\(const casadi_real\*\* arg, casadi_real\*\* res, casadi_int\* iw, casadi_real\* w, "
    r"int mem\) \{\n  if \(arg\[0\] \? casadi_to_int\(\*arg\[0\]\) : 0\) \{\n"
    r"    if \((casadi_f\d+)\(arg\+1, res, iw, w, 0\)\) return 1;\n  \} else \{\n"
    r"    if \((casadi_f\d+)\(arg\+1, res, iw, w, 0\)\) return 1;\n  \}\n  return 0;\n\}")
IF_ZERO = re.compile(r"\((\w+)\?([^:()]+|\(\*\w+\+\+\)):0\)")      # CasADi's if_else_zero: (c?x:0)


class LanesUnavailable(RuntimeError):
    """f's C cannot be evaluated in lanes (a construct the transformation does not know)."""


def _numel(out: str) -> int:
    """Elements of one output in a CasADi signature comment: ``o0[24]``, ``o1``, ``events[7x10]``."""
    m = re.search(r"\[(\d+)(?:x(\d+))?\]", out)
    return 1 if m is None else int(m.group(1)) * int(m.group(2) or 1)


def _switch(m: re.Match, sz_res: int) -> str:
    """A two-branch switch for lanes: one branch when all lanes agree, else both and a per-lane choice."""
    name, outs, f, on, off = m.groups()
    sizes = [_numel(o) for o in outs.split(",")]
    tmp = "".join(f"  casadi_real t{i}[{n}];\n" for i, n in enumerate(sizes))
    ptrs = ", ".join(f"res[{i}] ? t{i} : 0" for i in range(len(sizes)))
    pick = "".join(f"  if (res[{i}]) for (int i = 0; i < {n}; ++i) res[{i}][i] = on ? t{i}[i].v : res[{i}][i].v;\n"
                   for i, n in enumerate(sizes))
    return (f"/* {name}: one branch if the lanes agree, else both */\n"
            f"static int {f}(const casadi_real** arg, casadi_real** res, casadi_int* iw, casadi_real* w, int mem) {{\n"
            f"  int m = casadi_lane_mask(arg[0]);\n"
            f"  if (m == (1 << CASADI_LANES) - 1) return {on}(arg+1, res, iw, w, 0);\n"
            f"  if (m == 0) return {off}(arg+1, res, iw, w, 0);\n"
            f"{tmp}  casadi_real* r[{sz_res}] = {{{ptrs}}};\n"
            f"  if ({on}(arg+1, r, iw, w, 0) || {off}(arg+1, res, iw, w, 0)) return 1;\n"
            f"  casadi_vi on;\n"
            f"  for (int l = 0; l < CASADI_LANES; ++l) on[l] = -(long long) ((m >> l) & 1);\n"
            f"{pick}  return 0;\n}}")


def _drop_helper(src: str, name: str) -> str:
    """src without CasADi's static helper casadi_NAME (its definition and its prefix macro)."""
    src = src.replace(f"#define casadi_{name} CASADI_PREFIX({name})\n", "")
    head = re.search(rf"^static \w+ casadi_{name}\(.*$", src, re.M)
    if head is None:
        return src
    end = head.end() + 1 if head.group(0).rstrip().endswith("}") else src.index("\n}\n", head.end()) + 3
    return src[:head.start()] + src[end:]


def lane_source(c: str, name: str) -> str:
    """CasADi's generated C of function ``name`` (``CODEGEN`` options) as C++ on lanes; adds
    ``int NAME_lanes(void)``. Raises ``LanesUnavailable`` for a switch it cannot rewrite."""
    sz_res = int(re.search(rf"int {name}_work\(.*?if \(sz_res\) \*sz_res = (\d+);", c, re.S).group(1))
    for helper in REPLACED:
        c = _drop_helper(c, helper)
    c, _ = SWITCH.subn(lambda m: _switch(m, sz_res), c)
    if "casadi_to_int(*arg" in c:
        raise LanesUnavailable(f"{name}: a switch of another form than CasADi's two-branch if_else")
    c = IF_ZERO.sub(r"casadi_if_zero(\1,\2)", c)
    return (PRELUDE + c + f'\nextern "C" CASADI_SYMBOL_EXPORT int {name}_lanes(void) {{ return CASADI_LANES; }}\n')


def _cpu() -> str:
    """What -march=native compiles for: the machine and the CPU's feature flags."""
    try:
        flags = next((ln for ln in Path("/proc/cpuinfo").read_text().splitlines() if ln.startswith("flags")), "")
    except OSError:
        flags = ""
    return f"{platform.machine()} {flags}"


class LaneFunction:
    """f of ``compile_lanes`` on ``lanes`` argument sets at once, through preallocated buffers.

    ``inputs[i]`` / ``outputs[j]``: arrays of shape (columns, rows, lanes) of f's i-th input / j-th
    output (dense), the lanes last: write the inputs, call ``eval()``, read the outputs. An instance is
    not thread-safe: ``new()`` gives one with its own buffers."""

    def __init__(self, f: casadi.Function, lib: Path) -> None:
        self.function, self.path = f, lib
        try:
            self._lib = ctypes.CDLL(str(lib))
        except OSError as err:
            raise RuntimeError(str(err)) from None
        name = f.name()
        self.lanes = int(getattr(self._lib, f"{name}_lanes")())
        work = [ctypes.c_longlong() for _ in range(4)]
        getattr(self._lib, f"{name}_work")(*map(ctypes.byref, work))
        sz_arg, sz_res, _, sz_w = (w.value for w in work)

        self.inputs = tuple(np.zeros((f.size2_in(i), f.size1_in(i), self.lanes)) for i in range(f.n_in()))
        self.outputs = tuple(np.zeros((f.size2_out(i), f.size1_out(i), self.lanes)) for i in range(f.n_out()))
        self._w = np.zeros(sz_w * self.lanes)
        ptr = ctypes.POINTER(ctypes.c_double)
        self._arg = (ptr * sz_arg)(*(a.ctypes.data_as(ptr) for a in self.inputs))
        self._res = (ptr * sz_res)(*(r.ctypes.data_as(ptr) for r in self.outputs))
        self._f, self._wp, self.name = getattr(self._lib, name), self._w.ctypes.data_as(ptr), name

    def new(self) -> LaneFunction:
        """Another instance on the same library, with buffers of its own."""
        return LaneFunction(self.function, self.path)

    def groups(self, n: int) -> Iterator[tuple[slice, np.ndarray]]:
        """The calls for n argument sets: per call, the slice of the sets it computes and the set of every lane
        (the last call's spare lanes repeat its last set)."""
        for g in range(0, n, self.lanes):
            yield slice(g, min(g + self.lanes, n)), np.minimum(np.arange(g, g + self.lanes), n - 1)

    def eval(self) -> None:
        """Evaluate on the current ``inputs`` into ``outputs``."""
        if self._f(self._arg, self._res, None, self._wp, 0):
            raise RuntimeError(f"{self.name} (lanes) failed")


def compile_lanes(f: casadi.Function, cache_dir: Path | None = None, opt: str = LEVEL) -> LaneFunction:
    """f's C on lanes, compiled on first use (C++: ``$CXX`` or c++) into the cache. Raises ``OSError``
    (no compiler, cache unusable), ``RuntimeError`` (compile error) or ``LanesUnavailable``."""
    name = f.name()
    if not all(f.sparsity_in(i).is_dense() for i in range(f.n_in())) or not all(
            f.sparsity_out(i).is_dense() for i in range(f.n_out())):
        raise LanesUnavailable(f"{name}: a sparse input or output")
    with tempfile.TemporaryDirectory() as tmp:
        def source() -> Path:
            path = Path(tmp) / f"{name}.cc"
            path.write_text(lane_source(generate_c(f, Path(tmp)).read_text(), name))
            return path

        content = "\0".join((function_key(f), Path(__file__).read_text(), _cpu()))
        flags = (*FLAGS, *(("-DCASADI_VECTOR_MATH",) if VECTOR_MATH else ()))
        libs = ("-lmvec", "-lm") if VECTOR_MATH else ("-lm",)
        cache = Path(cache_dir or default_cache_dir())
        return load_verified(
            lambda rebuild: _cached_library(content.encode(), source, f"{name}-lanes", cache, rebuild, opt,
                                            ("CXX", flags, libs)),
            lambda lib: LaneFunction(f, lib))
