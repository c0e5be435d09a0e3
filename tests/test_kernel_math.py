"""kernel_math.h, the helpers through which the generated kernels evaluate their sin, cos and
atan2 calls several at a time, and the emitter pass that gathers those calls.

The header is compiled here the two ways it can be built: with glibc's libmvec (as setup.py
builds the extensions on x86-64 Linux with glibc >= 2.35) and as plain C, and both are compared
with Python's math functions (the C library's scalar ones) on ordinary and special arguments.
"""

from __future__ import annotations

import ctypes
import math
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
import sympy as sp

from conftest import C_COMPILERS, MATH_BUILDS, compile_c, cpu_has_avx2, glibc_with_libmvec
from kr16_models.generator import emit_c

ROOT = Path(__file__).resolve().parents[1]
TEMPLATE = ROOT / "generator" / "templates" / emit_c.MATH_HEADER
#: Largest distance (ulp) allowed between libmvec's vector functions and the scalar ones:
#: libmvec's accuracy goal.
LIBMVEC_ULP = 4


def _extension_maps_libmvec() -> bool:
    """Whether importing a robot extension, in a fresh interpreter that has loaded only numpy
    before it, maps libmvec (Linux: /proc/self/maps)."""
    script = ("import numpy, pathlib; maps = pathlib.Path('/proc/self/maps')\n"
              "before = maps.exists() and 'libmvec' in maps.read_text()\n"
              "import kr16_models._kr16\n"
              "print(not before and maps.exists() and 'libmvec' in maps.read_text())")
    result = subprocess.run([sys.executable, "-c", script], cwd=ROOT, capture_output=True,
                            text=True, check=True)
    return result.stdout.strip() == "True"


@pytest.fixture(scope="module", params=[(build, compiler) for compiler in C_COMPILERS
                                        for build in MATH_BUILDS], ids=str)
def kernel_math(request, tmp_path_factory):
    """The helpers of the header built one way: {"sin": f(x), "cos": f(x), "atan2": f(y, x)}
    over float64 arrays, each checking that the helper writes nothing past its padded array."""
    build, compiler = request.param
    libmvec = build == "libmvec"
    folder = tmp_path_factory.mktemp(build)
    source = folder / "wrapper.c"
    source.write_text(
        f'#include "{TEMPLATE.name}"\n'
        "#define COUNT(i) (n - (i) < 4 ? n - (i) : 4)\n"
        "void sin_n(int n, const double *x, double *r)\n"
        "{ for (int i = 0; i < n; i += 4) kernel_sin4(COUNT(i), x[i], x[i + 1], x[i + 2],\n"
        "                                             x[i + 3], r + i); }\n"
        "void cos_n(int n, const double *x, double *r)\n"
        "{ for (int i = 0; i < n; i += 4) kernel_cos4(COUNT(i), x[i], x[i + 1], x[i + 2],\n"
        "                                             x[i + 3], r + i); }\n"
        "void atan2_n(int n, const double *y, const double *x, double *r)\n"
        "{ for (int i = 0; i < n; i += 4) kernel_atan2_4(COUNT(i), y[i], y[i + 1], y[i + 2],\n"
        "                                                y[i + 3], x[i], x[i + 1], x[i + 2],\n"
        "                                                x[i + 3], r + i); }\n")
    library = folder / "wrapper.so"
    compile_c(compiler, [source], library, [TEMPLATE.parent], libmvec, ["-shared", "-fPIC"])
    compiled = ctypes.CDLL(str(library))
    pointer = ctypes.POINTER(ctypes.c_double)

    def helper(name, arity):
        function = getattr(compiled, f"{name}_n")
        function.argtypes = [ctypes.c_int] + [pointer] * (arity + 1)

        def call(*arguments, guard=16):
            n = len(arguments[0])
            padded = -(-n // emit_c.MATH_LANES) * emit_c.MATH_LANES
            inputs = [np.zeros(padded) for _ in arguments]
            for array, values in zip(inputs, arguments):
                array[:n] = values
            out = np.full(padded + guard, 7.0)  # the guard cells must stay untouched
            function(n, *(a.ctypes.data_as(pointer) for a in (*inputs, out)))
            assert np.all(out[padded:] == 7.0), f"kernel_{name} wrote past its padded arrays"
            return out[:n]

        return call

    helpers = {"sin": helper("sin", 1), "cos": helper("cos", 1), "atan2": helper("atan2", 2)}
    helpers["vector"] = libmvec and cpu_has_avx2()
    return helpers


def _ulps(a, b):
    """Distance in units in the last place (same sign, finite)."""
    return abs(np.array(a).view(np.int64) - np.array(b).view(np.int64))


def test_the_build_links_libmvec_where_glibc_has_it():
    """On x86-64 Linux with glibc >= 2.35 the robot extensions are linked with libmvec, so the
    kernels take the vectorised atan2 on an AVX2 CPU; elsewhere they do not need it."""
    assert _extension_maps_libmvec() == glibc_with_libmvec()


def _check(helper, scalar, arguments, vector):
    for n in (1, 3, 4, 5, 19, len(arguments[0])):
        got = helper(*(a[:n] for a in arguments))
        expected = np.array([scalar(*values) for values in zip(*(a[:n] for a in arguments))])
        assert np.array_equal(np.signbit(got), np.signbit(expected))
        if vector:
            assert _ulps(got, expected).max() <= LIBMVEC_ULP
        else:
            assert np.array_equal(got, expected)


def test_kernel_atan2_matches_the_scalar_atan2(kernel_math):
    rng = np.random.default_rng(7)
    magnitudes = 10.0 ** rng.uniform(-300, 300, (2, 5000))
    signs = rng.choice([-1.0, 1.0], (2, 5000))
    for y, x in [signs * magnitudes, rng.normal(size=(2, 5000)),
                 np.array([rng.normal(size=5000) * 1e-9, rng.normal(size=5000)])]:
        _check(kernel_math["atan2"], math.atan2, (y, x), kernel_math["vector"])


@pytest.mark.parametrize("name", ["sin", "cos"])
def test_kernel_sin_cos_match_the_scalar_functions(kernel_math, name):
    """Joint angles (within a few turns), tiny and large arguments."""
    rng = np.random.default_rng(8)
    for x in [rng.uniform(-20.0, 20.0, 5000), rng.normal(size=5000) * 1e-9,
              rng.uniform(-1e5, 1e5, 5000)]:
        _check(kernel_math[name], getattr(math, name), (x,), kernel_math["vector"])


def test_kernel_atan2_special_values(kernel_math):
    """Signed zeros, infinities and NaN as C99 Annex F gives them (the kernels' KUKA Status
    bits test the sign of atan2 results)."""
    specials = [0.0, -0.0, 1.0, -1.0, 1e-310, -1e-310, math.inf, -math.inf, math.nan]
    y, x = np.array([(a, b) for a in specials for b in specials]).T
    got = kernel_math["atan2"](y, x)
    expected = np.array([math.atan2(a, b) for a, b in zip(y, x)])
    assert np.array_equal(np.isnan(got), np.isnan(expected))
    finite = ~np.isnan(expected)
    assert np.array_equal(np.signbit(got[finite]), np.signbit(expected[finite]))
    assert np.allclose(got[finite], expected[finite], rtol=1e-15, atol=0.0)


def test_gathered_calls_keep_dependencies_and_group_by_wave():
    """Independent calls of a function share a group, a call on another call's result waits
    for the next wave, a call under a condition is gathered too, a temporary that is one call
    keeps its name, and the value of every statement is unchanged."""
    a, b, c, d = sp.symbols("a b c d", real=True)
    c1, t0, t1, t2, t3 = sp.symbols("c1 t0:4", real=True)
    temporaries = [(c1, sp.cos(a)), (t0, c1 * b + sp.sin(a)),
                   (t1, sp.atan2(t0, c) + sp.atan2(d, a)),
                   (t2, sp.Piecewise((0, a > 0), (sp.atan2(t1, b) * sp.sin(d), True))),
                   (t3, sp.atan2(sp.atan2(a, d), b))]
    writes = [("out", 0, t2 + t3), ("out", 1, sp.atan2(c, d) + sp.cos(t1))]
    steps, new_writes = emit_c.gathered_calls(temporaries, writes)
    groups = [(s.function, len(s.results)) for s in steps if isinstance(s, emit_c.CallGroup)]
    # Wave 1: sin(a), sin(d); cos(a); atan2(d, a), atan2(a, d), atan2(c, d). Wave 2 (after t0
    # and the first atan2): atan2(t0, c), atan2(atan2(a, d), b). Wave 3 (after t1): cos(t1);
    # atan2(t1, b).
    assert groups == [(sp.sin, 2), (sp.cos, 1), (sp.atan2, 3), (sp.atan2, 2), (sp.cos, 1),
                      (sp.atan2, 1)]
    plain = [s for s in steps if not isinstance(s, emit_c.CallGroup)]
    assert not any(e.has(*emit_c.GATHERED) for _, e in plain)
    assert not any(e.has(*emit_c.GATHERED) for *_, e in new_writes)
    assert (c1, sp.Symbol("cos_0[0]", real=True)) in plain
    # Evaluate the scheduled statements in order: every symbol is defined before its use and
    # the writes equal those of the original code.
    inputs = {a: 0.3, b: -1.2, c: 0.7, d: -0.4}
    values = dict(inputs)
    for step in steps:
        if isinstance(step, emit_c.CallGroup):
            function = getattr(math, step.function.__name__)
            for result, arguments in zip(step.results, step.arguments):
                values[result] = function(*(float(x.subs(values)) for x in arguments))
        else:
            assert step[1].free_symbols <= set(values)
            values[step[0]] = float(step[1].subs(values))
    reference = dict(inputs)
    for symbol, expr in temporaries:
        reference[symbol] = float(expr.subs(reference))
    for (_, _, original), (_, _, scheduled) in zip(writes, new_writes):
        assert float(scheduled.subs(values)) == pytest.approx(float(original.subs(reference)),
                                                              rel=1e-15)


def test_vector_body_keeps_the_scalar_text_only_of_arithmetic():
    """The vector statements are the same whether or not the scalar text of the
    temporaries and outputs and the gathered calls are handed over from body(): arithmetic
    keeps its text (broadcast where it is shared by the lanes), and a square root, a switch,
    a condition, a call or a power the vector path has its own form of is printed again
    (kernel_vec_sqrt, kernel_vec_positive, kernel_vec_select, ...)."""
    from kr16_models.generator.kernel import Argument, Kernel, optimise

    x, y, p = sp.symbols("x y p", real=True)
    q = sp.symbols("q1:3", real=True)
    # Each used twice, so that the CSE makes it a temporary.
    shared = [x * y + 2.5 * x ** 2 - y / 3, sp.sqrt(x ** 2 + y ** 2), sp.Heaviside(-y, 0),
              1 / (x + y) ** 2 + p ** 3, sp.Piecewise((x, x > y), (y * p, True)),
              sp.sqrt(2) / 2 * x * sp.cos(q[0]), sp.atan2(y, x) * x,
              (x * y + 1) ** -1 * sp.sin(q[0] + q[1])]
    outputs = [e * p for e in shared] + [e - x for e in shared] + [p * p + 1, x * y * p]
    kernel = Kernel("mixed", "", (Argument("s", (x, y) + q, (4,), True, ""),
                                  Argument("c", (p,), (1,), False, "")),
                    (Argument("out", tuple(outputs), (len(outputs),), True, ""),))
    code = optimise(kernel, q)
    printed = emit_c.Printed()
    scalar = emit_c.body(code, printed)
    texts = printed.texts.values()
    assert any(not emit_c._arithmetic(e) for e, _ in texts)
    written = {id(e) for *_, e in printed.gathered[1]}
    assert any(emit_c._arithmetic(e) and id(e) in written for e, _ in texts)
    assert emit_c.vector_body(code, printed=printed) == emit_c.vector_body(code)
    assert any("kernel_vec_set1(" in line for line in emit_c.vector_body(code, printed=printed))
    assert any("kernel_vec_sqrt" in line for line in emit_c.vector_body(code, printed=printed))
    assert len(scalar) > len(code.reads)
