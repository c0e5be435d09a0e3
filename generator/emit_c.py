"""C99 emitter: one source file per kernel, one header per robot.

Each kernel becomes a pure, reentrant function with ``const double *restrict`` inputs first and
outputs last, plus a ``_batch`` variant that loops over ``count`` states in C (per-state inputs
advance, shared inputs stay). Emitters return ``(filename, text)`` pairs; only the writer
touches the disk.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import sympy as sp
from sympy.printing.c import C99CodePrinter

from .kernel import Argument, Kernel, Straightline, optimise


#: Nodes that, when they hold no symbol, are printed as one numeric literal.
_NUMERIC_NODES = (sp.Add, sp.Mul, sp.Pow, sp.NumberSymbol, sp.sin, sp.cos, sp.tan, sp.asin,
                  sp.acos, sp.atan, sp.atan2, sp.exp, sp.log)


class KernelPrinter(C99CodePrinter):
    """C99 printer: shortest round-trip floats, small powers expanded, no ``pow(x, 2)``.

    An exact constant (``sqrt(2)/2`` of a 45 degree rotation, ``pi`` in an offset) is printed as
    the double nearest its value: C99 defines no ``M_PI``, and a literal costs no operation.
    """

    def _print(self, expr, **kwargs):
        if isinstance(expr, _NUMERIC_NODES) and expr.is_number:
            return self._print_Float(sp.Float(sp.N(expr, 30), 30))
        if isinstance(expr, sp.Mul):
            numeric = [a for a in expr.args if a.is_number]
            if any(not a.is_Rational and not a.is_Float for a in numeric):
                # sqrt(2)/2 * x: one literal for the constant factors.
                rest = [a for a in expr.args if not a.is_number]
                factor = sp.Float(sp.N(sp.Mul(*numeric), 30), 30)
                return super()._print(sp.Mul(factor, *rest, evaluate=False), **kwargs)
        return super()._print(expr, **kwargs)

    def _print_Float(self, expr):
        text = repr(float(expr))
        return text if ("." in text or "e" in text or "n" in text) else text + ".0"

    def _print_Rational(self, expr):
        return f"{float(expr.p)!r}/{float(expr.q)!r}"

    def _print_Integer(self, expr):
        return f"{int(expr)}.0" if abs(int(expr)) < 2 ** 53 else repr(float(expr))

    def _print_Pow(self, expr):
        base, exponent = expr.args
        if exponent == sp.Rational(1, 2):
            return f"sqrt({self._print(base)})"
        if exponent == -sp.Rational(1, 2):
            return f"(1.0/sqrt({self._print(base)}))"
        if exponent.is_Integer and 1 < abs(int(exponent)) <= 4:
            factor = self.parenthesize(base, sp.printing.precedence.PRECEDENCE["Mul"])
            product = "*".join([factor] * abs(int(exponent)))
            return product if exponent > 0 else f"(1.0/({product}))"
        if exponent == -1:
            return f"(1.0/{self.parenthesize(base, sp.printing.precedence.PRECEDENCE['Mul'])})"
        return super()._print_Pow(expr)


_PRINTER = KernelPrinter()


def ccode(expr) -> str:
    return _PRINTER.doprint(expr)


def c_name(robot: str, kernel: str) -> str:
    return f"{robot}_{kernel}"


def signature(robot: str, code: Straightline, batch: bool = False) -> str:
    kernel = code.kernel
    arguments = [f"const double *restrict {arg.name}" for arg in kernel.inputs]
    arguments += [f"double *restrict {arg.name}" for arg in kernel.outputs]
    name = c_name(robot, kernel.name)
    if batch:
        return f"void {name}_batch(size_t count, {', '.join(arguments)})"
    return f"void {name}({', '.join(arguments)})"


def _layout_comment(arguments, direction) -> list:
    lines = []
    for arg in arguments:
        shape = "x".join(str(s) for s in arg.shape) or "scalar"
        per = "per state" if arg.batched else "shared by a batch"
        lines.append(f" *   {direction} {arg.name}[{arg.size}] ({shape}, row-major, {per}): {arg.doc}")
    return lines


#: The header of the helpers that evaluate several calls of an elementary function at once,
#: copied into every generated folder (see :func:`gathered_calls`).
MATH_HEADER = "kernel_math.h"
_TEMPLATES = Path(__file__).resolve().parent / "templates"
#: Lanes of one call of the vectorised functions: the emitter pads its arrays to a multiple.
MATH_LANES = 4
#: The functions whose calls a kernel gathers, in the order their groups are emitted, with the
#: names of their argument arrays (the helper of MATH_HEADER is ``kernel_<function>``).
GATHERED = {sp.sin: ("x",), sp.cos: ("x",), sp.atan2: ("y", "x")}


def math_header(banner: str) -> tuple:
    """(filename, text) of the helpers the kernels include: the template after the banner."""
    return MATH_HEADER, f"{banner}\n{(_TEMPLATES / MATH_HEADER).read_text()}"


@dataclass(frozen=True)
class CallGroup:
    """Calls of one function that do not depend on one another, evaluated by one
    ``kernel_<function>`` call into the array ``name``: ``results[i]`` (the symbol
    ``name[i]``) = function(*arguments[i])."""

    function: type
    name: str
    results: tuple
    arguments: tuple  # one tuple of argument expressions per call


def gathered_calls(temporaries, writes) -> tuple:
    """The temporaries with their calls of the :data:`GATHERED` functions gathered into
    :class:`CallGroup` steps.

    Each call in ``temporaries`` and ``writes`` is read from a group's result array instead (a
    temporary that is one call, ``c1 = cos(q1)``, keeps its name and is read from the array).
    The statements are scheduled in waves: every temporary whose inputs are known, in the
    given order, then one group per function of every call whose arguments are known, and so
    on. The sines and cosines of the joint angles thus form one group each, and the inverse
    kinematics of a 6R arm one group of 19 atan2 (all their arguments are algebraic in the
    pose), which the vectorised helpers evaluate four at a time. A call under a condition (a
    Piecewise branch) is evaluated unconditionally: none of these functions can fail, and the
    condition still selects the value. The sines and cosines of the reference angles in the
    inverse kinematics are other functions (ReferenceSin, ReferenceCos), left as scalar calls:
    they are computed only in the branch of a singular pose. Returns ``(steps, writes)``, the
    steps being ``(symbol, expression)`` pairs and groups, in an order that respects every
    dependency.
    """
    calls = {}  # call node -> placeholder symbol
    functions = tuple(GATHERED)

    def innermost_calls(expr):
        return [a for a in expr.atoms(*functions) if not any(x.has(*functions) for x in a.args)]

    def gather(expr):
        expr = sp.sympify(expr)
        while innermost := innermost_calls(expr):
            for node in sorted(innermost, key=sp.default_sort_key):
                calls.setdefault(node, sp.Dummy(f"call_{len(calls)}"))
            expr = expr.xreplace(calls)
        return expr

    pending = [(symbol, gather(expr)) for symbol, expr in temporaries]
    writes = tuple((name, index, gather(expr)) for name, index, expr in writes)
    produced = {symbol for symbol, _ in pending} | set(calls.values())
    pending_calls = list(calls.items())
    known, steps, element, groups = set(), [], {}, {f: 0 for f in functions}
    while pending or pending_calls:
        waiting = []
        for symbol, expr in pending:
            if (expr.free_symbols & produced) <= known:
                steps.append((symbol, expr.xreplace(element)))
                known.add(symbol)
            else:
                waiting.append((symbol, expr))
        ready = [(node, placeholder) for node, placeholder in pending_calls
                 if (node.free_symbols & produced) <= known]
        if not ready and waiting:
            raise ValueError("call gathering: the temporaries "
                             f"{[str(s) for s, _ in waiting]} wait on one another")
        for function in functions:
            wave = [(node, placeholder) for node, placeholder in ready if node.func is function]
            if not wave:
                continue
            name = f"{function.__name__}_{groups[function]}"
            groups[function] += 1
            results = tuple(sp.Symbol(f"{name}[{i}]", real=True) for i in range(len(wave)))
            steps.append(CallGroup(function, name, results, tuple(
                tuple(a.xreplace(element) for a in node.args) for node, _ in wave)))
            element.update((placeholder, result) for (_, placeholder), result in zip(wave, results))
        known.update(placeholder for _, placeholder in ready)
        pending_calls = [call for call in pending_calls if call[1] not in element]
        pending = waiting
    writes = tuple((name, index, expr.xreplace(element)) for name, index, expr in writes)
    return tuple(steps), writes


def _group_lines(group: CallGroup) -> list:
    function, count = group.function.__name__, len(group.results)
    padded = -(-count // MATH_LANES) * MATH_LANES
    arrays = [f"{group.name}_{argument}" for argument in GATHERED[group.function]]
    lines = [f"    /* {count} {function} in one call (kernel_math.h; zeros pad the arrays to "
             f"{MATH_LANES} lanes). */"]
    lines += [f"    const double {array}[{padded}] = "
              f"{{{', '.join(ccode(arguments[k]) for arguments in group.arguments)}}};"
              for k, array in enumerate(arrays)]
    lines += [f"    double {group.name}[{padded}];",
              f"    kernel_{function}({count}, {', '.join(arrays)}, {group.name});"]
    return lines


def body(code: Straightline) -> list:
    """The statements of an optimised kernel: reads, named trig values, temporaries, writes,
    with the calls of the :data:`GATHERED` functions gathered (:func:`gathered_calls`)."""
    lines = [f"    const double {symbol} = {argument}[{index}];"
             for symbol, argument, index in code.reads]
    steps, writes = gathered_calls(code.trig + code.temporaries, code.writes)
    for step in steps:
        if isinstance(step, CallGroup):
            lines += _group_lines(step)
        else:
            lines.append(f"    const double {step[0]} = {ccode(step[1])};")
    lines += [f"    {argument}[{index}] = {ccode(expr)};" for argument, index, expr in writes]
    return lines


def uses_math_header(code) -> bool:
    """Whether a kernel's source calls the helpers of :data:`MATH_HEADER`."""
    straightline = getattr(code, "terms", code)
    expressions = [e for _, e in straightline.trig + straightline.temporaries]
    expressions += [e for *_, e in straightline.writes]
    return any(sp.sympify(e).has(*GATHERED) for e in expressions)


def _source(robot: str, code, banner: str, statements: list, notes=()) -> str:
    """The text of one kernel's C file: the documented single-state function holding
    ``statements``, its exported wrapper and the batch loop."""
    kernel = code.kernel
    name = c_name(robot, kernel.name)
    includes = [f'#include "{robot}.h"']
    if uses_math_header(code):
        includes.append(f'#include "{MATH_HEADER}"')
    lines = [banner, *includes, "", "#include <math.h>", "", "/*"]
    lines += [f" * {line}".rstrip() for line in kernel.doc.strip().splitlines()]
    lines += [" *"] + _layout_comment(kernel.inputs, "in ") + _layout_comment(kernel.outputs, "out")
    lines += [f" * {note}" for note in notes] + [" */"]
    lines += [f"static inline void {name}_one(" + signature(robot, code).split("(", 1)[1], "{"]
    lines += statements
    lines += ["}", "", signature(robot, code), "{"]
    call = ", ".join(arg.name for arg in kernel.inputs + kernel.outputs)
    lines += [f"    {name}_one({call});", "}", "", signature(robot, code, True), "{"]
    advanced = [f"{arg.name} + k * {arg.size}" if arg.batched else arg.name
                for arg in kernel.inputs + kernel.outputs]
    lines += ["    for (size_t k = 0; k < count; ++k) {",
              f"        {name}_one({', '.join(advanced)});", "    }", "}", ""]
    return "\n".join(lines)


def kernel_source(robot: str, code: Straightline, banner: str) -> tuple:
    """(filename, text) of one kernel's C source."""
    text = _source(robot, code, banner, body(code),
                   [f"Operations after CSE: {code.operation_count}."])
    return f"{code.kernel.name}.c", text


def header(robot: str, codes, banner: str) -> tuple:
    guard = f"{robot.upper()}_KERNELS_H"
    lines = [banner, f"#ifndef {guard}", f"#define {guard}", "", "#include <stddef.h>", ""]
    for code in codes:
        lines.append(f"{signature(robot, code)};")
        lines.append(f"{signature(robot, code, True)};")
    lines += ["", f"#endif /* {guard} */", ""]
    return f"{robot}.h", "\n".join(lines)


class ForwardDynamics:
    """The forward-dynamics kernel: qdd = M(q)^-1 (tau - rne(q, qd, 0, f_ext)).

    M and the torques at qdd = 0 go through one CSE, so that they share their trigonometric
    values and subexpressions; a Cholesky factorisation of M then solves for qdd in C. It has
    the interface of an optimised kernel (``kernel``, ``operation_count``) so that the header,
    the Cython wrappers and the manifest treat it like any other.
    """

    def __init__(self, inertia: Kernel, rne: Kernel, joint_symbols):
        name = rne.name.replace("rne", "accel", 1)  # accel, or accel_nominal from rne_nominal
        n = inertia.outputs[0].shape[0]
        self.n = n
        arguments = {a.name: a for a in rne.inputs}
        at_rest = {s: 0 for s in arguments["qdd"].entries}
        terms = Kernel("accel_terms", "", tuple(a for a in rne.inputs if a.name != "qdd"), (
            Argument("L", inertia.outputs[0].entries, (n, n), True, "M(q)"),
            Argument("h", tuple(sp.sympify(e).xreplace(at_rest) for e in rne.outputs[0].entries),
                     (n,), True, "rne(q, qd, 0, f_ext)")))
        self.terms = optimise(terms, joint_symbols)
        tau = Argument("tau", arguments["qdd"].entries, (n,), True, "joint torques (N m or N)")
        inputs = tuple(tau if a.name == "qdd" else a for a in rne.inputs)
        outputs = (Argument("qdd", arguments["qdd"].entries, (n,), True,
                            "joint accelerations (rad/s^2 or m/s^2); NaN if M(q) is singular "
                            "or not positive definite"),)
        self.kernel = Kernel(
            name, "Forward dynamics: qdd = M(q)^-1 (tau - C(q, qd) qd - Q(q) - friction + "
            "J^T f_ext),\nby a Cholesky solve of M(q) qdd = tau - rne(q, qd, 0, f_ext)." +
            "".join("\n" + line for line in rne.doc.splitlines() if line.startswith("Specialised")),
            inputs, outputs,
            nan_error="accel: M(q) is singular (or not positive definite) at this state, so the "
                      "accelerations are undefined: some joint moves no mass or inertia (a "
                      "point mass on its axis, a massless link without rotor inertia Ia); give "
                      "that link inertia or its joint a rotor inertia")

    @property
    def operation_count(self) -> int:
        n = self.n
        cholesky = n * (n + 1) * (2 * n + 1) // 6 + n * n  # multiply-adds, divisions, sqrt
        substitutions = 2 * n * n
        return self.terms.operation_count + cholesky + substitutions + n


def forward_dynamics_source(robot: str, code: ForwardDynamics, banner: str) -> tuple:
    n = code.n
    statements = [f"    double L[{n * n}], h[{n}];", "    /* M(q) into L, rne(q, qd, 0, f_ext) into h. */"]
    statements += body(code.terms)
    statements += [
        f"    for (int i = 0; i < {n}; ++i) qdd[i] = tau[i] - h[i];",
        "    /* M = L L^T in place (lower triangle), then L y = b and L^T x = y. */",
        f"    for (int j = 0; j < {n}; ++j) {{",
        f"        double d = L[j * {n} + j];",
        f"        for (int k = 0; k < j; ++k) d -= L[j * {n} + k] * L[j * {n} + k];",
        "        if (!(d > 0.0)) {",
        f"            for (int i = 0; i < {n}; ++i) qdd[i] = NAN;",
        "            return;",
        "        }",
        "        d = sqrt(d);",
        f"        L[j * {n} + j] = d;",
        f"        for (int i = j + 1; i < {n}; ++i) {{",
        f"            double s = L[i * {n} + j];",
        f"            for (int k = 0; k < j; ++k) s -= L[i * {n} + k] * L[j * {n} + k];",
        f"            L[i * {n} + j] = s / d;",
        "        }",
        "    }",
        f"    for (int i = 0; i < {n}; ++i) {{",
        "        double s = qdd[i];",
        f"        for (int k = 0; k < i; ++k) s -= L[i * {n} + k] * qdd[k];",
        f"        qdd[i] = s / L[i * {n} + i];",
        "    }",
        f"    for (int i = {n} - 1; i >= 0; --i) {{",
        "        double s = qdd[i];",
        f"        for (int k = i + 1; k < {n}; ++k) s -= L[k * {n} + i] * qdd[k];",
        f"        qdd[i] = s / L[i * {n} + i];",
        "    }",
    ]
    return f"{code.kernel.name}.c", _source(robot, code, banner, statements)
