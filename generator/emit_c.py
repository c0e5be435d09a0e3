"""C99 emitter: one source file per kernel, one header per robot.

Each kernel becomes a pure, reentrant function with ``const double *restrict`` inputs first and
outputs last, plus a ``_batch`` variant over ``count`` states (per-state inputs advance, shared
inputs stay). The batch evaluates eight states per 512-bit vector where the build and the CPU
allow it (AVX-512), four per 256-bit vector with AVX2 (:func:`vector_body`, compiled once per
width under ``#if KERNEL_MATH_AVX2``), and loops over the single-state code otherwise, the
portable C99 path. Emitters return ``(filename, text)`` pairs; only the
writer touches the disk.
"""

from __future__ import annotations

import re
from dataclasses import dataclass
from pathlib import Path

import sympy as sp
from sympy.printing.c import C99CodePrinter
from sympy.printing.codeprinter import PrintMethodNotImplementedError

from .kernel import Argument, Kernel, Straightline, optimise, shared_replacer, substituted


#: Nodes that, when they hold no symbol, are printed as one numeric literal.
_NUMERIC_NODES = (sp.Add, sp.Mul, sp.Pow, sp.NumberSymbol, sp.sin, sp.cos, sp.tan, sp.asin,
                  sp.acos, sp.atan, sp.atan2, sp.exp, sp.log)


class KernelPrinter(C99CodePrinter):
    """C99 printer: shortest round-trip floats, small powers expanded, no ``pow(x, 2)``.

    An exact constant (``sqrt(2)/2`` of a 45 degree rotation, ``pi`` in an offset) is printed as
    the double nearest its value: C99 defines no ``M_PI``, and a literal costs no operation.
    """

    def __init__(self, settings=None):
        super().__init__(settings)
        self._symbols = {}  # the text of each symbol printed so far (its name, as SymPy's)

    def _print(self, expr, **kwargs):
        if expr.__class__ is sp.Symbol:
            # The most printed node: its text is SymPy's, found once (the printer's lookup of
            # a method by class, the reserved words and dereference checks at every use were
            # a tenth of the C printing).
            text = self._symbols.get(expr)
            if text is None:
                text = self._symbols[expr] = super()._print(expr, **kwargs)
            return text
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

    def text(self, expr) -> str:
        """``doprint(expr)``, the C text of one expression, without the passes of ``doprint``
        that change nothing for the generator's expressions: sympify (already a SymPy
        expression), the removal of ``re(UnevaluatedExpr(x))`` (a walk of the whole
        expression; an ``re`` has no C form, so an expression that prints has none),
        declarations of number constants (the constants print as literals) and the
        indentation of the lines (one line, not indented). Where one of these could matter
        (not a SymPy expression, a function without a C form, a text of several lines,
        anything left in ``_not_supported`` or ``_number_symbols``), it is ``doprint``'s
        text, or error. A quarter of the C printing's time."""
        if not isinstance(expr, sp.Basic):
            return self.doprint(expr)
        self._not_supported, self._number_symbols = set(), set()
        try:
            text = self._print(expr)
        except PrintMethodNotImplementedError:
            return self.doprint(expr)
        if "\n" in text or self._not_supported or self._number_symbols:
            return self.doprint(expr)
        return text.lstrip(" \t")

    def _print_Heaviside(self, expr):
        # H(x) with H(0) = 0 (the Coulomb friction switch): 1.0 or 0.0; H(-x) reads as x < 0.
        # A double, not C's int comparison, so that -H(-x) is -0.0 at rest as in the vector
        # path (kernel_vec_negative), bit for bit.
        argument = expr.args[0]
        if argument.could_extract_minus_sign():
            return f"(({self._print(-argument)}) < 0 ? 1.0 : 0.0)"
        return f"(({self._print(argument)}) > 0 ? 1.0 : 0.0)"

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
    return _PRINTER.text(expr)


def source_name(kernel) -> str:
    """The name of a kernel's C file (which its vector section includes again, once per
    width)."""
    return f"{kernel.name}.c"


def c_name(robot: str, kernel: str) -> str:
    return f"{robot}_{kernel}"


def signature(robot: str, code: Straightline, batch: bool = False) -> str:
    kernel = code.kernel
    arguments = [f"const double *restrict {arg.name}" for arg in kernel.inputs]
    arguments += [f"double *restrict {arg.name}" for arg in kernel.outputs]
    name = c_name(robot, kernel.name)
    if batch:
        return f"void {name}_batch(size_t count, {', '.join(arguments)})"
    return f"{return_type(kernel)} {name}({', '.join(arguments)})"


def return_type(kernel) -> str:
    """The C type a single-state function returns: ``int`` (0, or nonzero where the state has no
    result) for a kernel that can fail (``failure_error``), else ``void``. Batches return
    nothing: a state without a result gets NaN in its row."""
    return "int" if kernel.failure_error else "void"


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
#: helper of MATH_HEADER that evaluates MATH_LANES of them per call.
GATHERED = {sp.sin: "kernel_sin4", sp.cos: "kernel_cos4", sp.atan2: "kernel_atan2_4"}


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
    """The helper calls of one group, MATH_LANES values each, into its array: argument by
    argument (``y0..y3, x0..x3`` for atan2), the unused ones of a last call zeros."""
    function, count = group.function.__name__, len(group.results)
    padded = -(-count // MATH_LANES) * MATH_LANES
    zero = (sp.Integer(0),) * len(group.arguments[0])
    arguments = list(group.arguments) + [zero] * (padded - count)
    lines = [f"    /* {count} {function}, {MATH_LANES} per call (kernel_math.h). */",
             f"    double {group.name}[{padded}];"]
    for start in range(0, padded, MATH_LANES):
        calls = arguments[start:start + MATH_LANES]
        values = [ccode(call[k]) for k in range(len(zero)) for call in calls]
        target = group.name if start == 0 else f"{group.name} + {start}"
        lines.append(f"    {GATHERED[group.function]}({min(count - start, MATH_LANES)}, "
                     f"{', '.join(values)}, {target});")
    return lines


class Printed:
    """What :func:`body` printed of a kernel, for :func:`vector_body`: its statements with
    the calls gathered (:func:`gathered_calls`, once for both) and the text of each
    expression it printed, by the expression's id, beside the expression."""

    def __init__(self):
        self.code, self.gathered = None, None
        self.texts = {}

    def steps(self, code: Straightline) -> tuple:
        """``gathered_calls`` of ``code``, gathered once (again for another code)."""
        if code is not self.code:
            self.code = code
            self.gathered = gathered_calls(code.trig + code.temporaries, code.writes)
        return self.gathered

    def text(self, expr) -> str:
        """``ccode(expr)``, recorded."""
        text = ccode(expr)
        self.texts[id(expr)] = (expr, text)
        return text


def body(code: Straightline, printed: Printed | None = None) -> list:
    """The statements of an optimised kernel: reads, named trig values, temporaries, writes,
    with the calls of the :data:`GATHERED` functions gathered (:func:`gathered_calls`). What
    it prints is recorded in ``printed`` for :func:`vector_body`."""
    printed = printed or Printed()
    lines = [f"    const double {symbol} = kernel_read({argument}[{index}]);"
             for symbol, argument, index in code.reads]
    steps, writes = printed.steps(code)
    for step in steps:
        if isinstance(step, CallGroup):
            lines += _group_lines(step)
        else:
            lines.append(f"    const double {step[0]} = {printed.text(step[1])};")
    lines += [f"    {argument}[{index}] = {printed.text(expr)};" for argument, index, expr in writes]
    return lines


def uses_math_header(code) -> bool:
    """Whether a kernel's source calls the helpers of :data:`MATH_HEADER`."""
    straightline = getattr(code, "terms", code)
    expressions = [e for _, e in straightline.trig + straightline.temporaries]
    expressions += [e for *_, e in straightline.writes]
    return any(sp.sympify(e).has(*GATHERED) for e in expressions)


class NoVectorForm(NotImplementedError):
    """A kernel holds an expression that :class:`VectorPrinter` has no lane-exact form of; its
    batch then has the portable path only."""


#: The C types of the vector path, by the kind of a value: one per lane ("vector"), the
#: outcome of a comparison per lane ("mask"), shared by the states ("scalar"), a shared
#: comparison ("flag", a double 0 or 1 as the scalar kernels hold it).
_VECTOR_TYPES = {"vector": "kernel_vec", "mask": "kernel_mask", "scalar": "double",
                 "flag": "double"}
_BOOLEANS = (sp.core.relational.Relational, sp.And, sp.Or, sp.Not, sp.Xor,
             sp.logic.boolalg.BooleanAtom)
#: A placeholder of an argument in the scalar text of a call (see VectorPrinter._lanewise).
_PLACEHOLDER = re.compile(r"@(\d+)@")
_CALL = re.compile(r"^([A-Za-z_]\w*)\((.*)\)$", re.S)


class _TemplatePrinter(KernelPrinter):
    """The scalar printer with given subexpressions printed as placeholders ``@i@``: the text
    a scalar kernel has for a call, with its arguments left open."""

    def __init__(self, placeholders: dict):
        super().__init__()
        self.placeholders = placeholders

    def _print(self, expr, **kwargs):
        if expr in self.placeholders:
            return f"@{self.placeholders[expr]}@"
        return super()._print(expr, **kwargs)


@dataclass(frozen=True)
class _LanewiseCall:
    """A C function called lane by lane on expressions (a node of :meth:`VectorPrinter._lanewise`)."""

    function: str
    arguments: tuple


class VectorPrinter(KernelPrinter):
    """The scalar printer's text, over the states of a vector at once.

    Sums, products and integer powers print exactly as :class:`KernelPrinter` prints them: on
    ``kernel_vec`` values, GCC's vector operators evaluate them in the same order and round
    each lane as the scalar operation rounds it, a shared (scalar) operand being used in every
    lane. What C writes as a scalar construct gets its lane form from kernel_math.h: ``sqrt``
    (correctly rounded, as the scalar one), ``sign``, the friction switch ``Heaviside``,
    comparisons (masks), ``&&``, ``||``, ``!`` (bitwise on masks), a conditional (both values computed, one chosen per lane by
    ``kernel_vec_select``), and any other function of <math.h> called lane by lane, only on
    the lanes whose branch uses it. A value that depends on no per-state input stays a scalar
    ``double``, computed once for all the states. ``kinds`` maps each symbol to its kind
    (:data:`_VECTOR_TYPES`); the caller adds a temporary's kind before printing its users.
    """

    def __init__(self, kinds: dict):
        super().__init__()
        self.kinds = kinds
        self.mask = None  # the lanes the branch being printed is evaluated for; None: all
        self._kind_of = {}

    def kind(self, expr) -> str:
        """"vector", "mask", "scalar" or "flag" (see :data:`_VECTOR_TYPES`)."""
        if isinstance(expr, sp.Symbol):
            return self.kinds.get(expr, "scalar")
        if isinstance(expr, _LanewiseCall):
            return "vector"
        kind = self._kind_of.get(expr)
        if kind is None:
            lanes = any(self.kinds.get(s, "scalar") in ("vector", "mask")
                        for s in expr.free_symbols)
            if isinstance(expr, _BOOLEANS):
                kind = "mask" if lanes else "flag"
            else:
                kind = "vector" if lanes else "scalar"
            self._kind_of[expr] = kind
        return kind

    def vector(self, expr) -> str:
        """``expr`` as a ``kernel_vec`` (a scalar broadcast to every lane)."""
        text = self._print(expr)
        return text if self.kind(expr) == "vector" else f"kernel_vec_set1({text})"

    def mask_of(self, condition) -> str:
        """A condition as a ``kernel_mask``."""
        text = self._print(condition)
        return text if self.kind(condition) == "mask" else f"kernel_mask_set1({text})"

    def _print(self, expr, **kwargs):
        if not isinstance(expr, sp.Basic) or self.kind(expr) in ("scalar", "flag"):
            return super()._print(expr, **kwargs)
        if isinstance(expr, (sp.Symbol, sp.Add, sp.Mul)):
            return super()._print(expr, **kwargs)
        if hasattr(expr, "_vector_ccode"):  # a function with its own C form and lane form
            return expr._vector_ccode(self)
        if isinstance(expr, sp.Pow):
            return self._vector_pow(expr, **kwargs)
        if isinstance(expr, sp.Piecewise):
            return self._vector_piecewise(expr)
        if isinstance(expr, sp.core.relational.Relational):
            return f"({self._print(expr.lhs)} {expr.rel_op} {self._print(expr.rhs)})"
        if isinstance(expr, (sp.And, sp.Or)):
            operator = " & " if isinstance(expr, sp.And) else " | "
            return "(" + operator.join(self.mask_of(a) for a in expr.args) + ")"
        if isinstance(expr, sp.Not):
            return f"(~{self.mask_of(expr.args[0])})"
        if isinstance(expr, sp.sign):
            return f"kernel_vec_sign({self.vector(expr.args[0])})"
        if isinstance(expr, sp.Heaviside):  # as the scalar printer writes it: x > 0, x < 0
            argument = expr.args[0]
            if argument.could_extract_minus_sign():
                return f"kernel_vec_negative({self.vector(-argument)})"
            return f"kernel_vec_positive({self.vector(argument)})"
        if isinstance(expr, (sp.Function, sp.Max, sp.Min)):
            return self._lanewise(expr)
        raise NoVectorForm(f"no vector form of {type(expr).__name__}: {expr}")

    def _vector_pow(self, expr, **kwargs):
        base, exponent = expr.args
        if exponent == sp.Rational(1, 2):
            return f"kernel_vec_sqrt({self.vector(base)})"
        if exponent == -sp.Rational(1, 2):
            return f"(1.0/kernel_vec_sqrt({self.vector(base)}))"
        if exponent.is_Integer and (1 < abs(int(exponent)) <= 4 or exponent == -1):
            return super()._print(expr, **kwargs)  # products and one division, as scalar
        raise NoVectorForm(f"no vector form of the power {expr}")

    def _vector_piecewise(self, expr):
        if expr.args[-1].cond != True:  # noqa: E712 - SymPy's true
            super()._print_Piecewise(expr)  # raises the scalar printer's ValueError
        return self._chain([(e, c) for e, c in expr.args[:-1]], expr.args[-1].expr)

    def select(self, condition, when_true, when_false) -> str:
        """``condition ? when_true : when_false`` lane by lane, each value computed for the
        lanes that take it (see :meth:`lanewise`)."""
        return self._chain([(when_true, condition)], when_false)

    def _chain(self, pairs, otherwise) -> str:
        """``c0 ? e0 : c1 ? e1 : ... : otherwise`` over ``pairs`` ``(e, c)``."""
        outer = self.mask
        conditions = [self.mask_of(c) for _, c in pairs]

        def lanes(*masks):
            masks = [m for m in (outer, *masks) if m is not None]
            return f"({' & '.join(masks)})" if masks else None

        def value(e, mask):
            self.mask = mask
            try:
                return self.vector(e)
            finally:
                self.mask = outer

        earlier = [f"~{c}" for c in conditions]
        text = value(otherwise, lanes(*earlier))
        for k in reversed(range(len(conditions))):
            chosen = value(pairs[k][0], lanes(*earlier[:k], conditions[k]))
            text = f"kernel_vec_select({conditions[k]}, {chosen}, {text})"
        return text

    def lanewise(self, function: str, arguments) -> str:
        """The C function ``function`` of one or two arguments called lane by lane
        (``kernel_vec_lanewise1/2``), on the lanes of the branch being printed only: a value
        that a scalar kernel computes in one branch of a conditional is computed for the
        states that take it, not for all of them."""
        if not 1 <= len(arguments) <= 2:
            raise NoVectorForm(f"no lane-wise form of {function} of {len(arguments)} arguments")
        return (f"kernel_vec_lanewise{len(arguments)}({function}, "
                f"{self.mask or 'kernel_mask_set1(1)'}, "
                f"{', '.join(self.vector(a) for a in arguments)})")

    def _lanewise(self, expr):
        """A call as the scalar kernel makes it, one lane at a time (:meth:`lanewise`): the
        scalar text of the call, its arguments open, names the C functions and how they nest
        (``fmax(a, fmax(b, c))`` for a Max of three)."""
        template = _TemplatePrinter({a: i for i, a in enumerate(expr.args)}).text(expr)

        def call(text):
            text = text.strip()
            placeholder = _PLACEHOLDER.fullmatch(text)
            if placeholder:
                return expr.args[int(placeholder.group(1))]
            match = _CALL.match(text)
            if not match:
                raise NoVectorForm(f"no vector form of {expr} (printed {template})")
            arguments, depth, start = [], 0, 0
            inner = match.group(2)
            for i, char in enumerate(inner):
                depth += char == "("
                depth -= char == ")"
                if char == "," and depth == 0:
                    arguments.append(inner[start:i])
                    start = i + 1
            arguments.append(inner[start:])
            return _LanewiseCall(match.group(1), tuple(call(a) for a in arguments))

        tree = call(template)
        if not isinstance(tree, _LanewiseCall):
            raise NoVectorForm(f"no vector form of {expr} (printed {template})")
        return self._print(tree)

    def _print__LanewiseCall(self, call):
        return self.lanewise(call.function, call.arguments)


def _arithmetic(expr) -> bool:
    """Whether :class:`VectorPrinter` prints ``expr`` as the scalar printer does: a tree of
    symbols, numbers, sums, products and the integer powers both print as products (``x*x``,
    ``1.0/x``), or a number (one literal)."""
    if expr.is_Symbol or expr.is_Number:
        return True
    if expr.is_Add or expr.is_Mul:
        return all(map(_arithmetic, expr.args))
    exponent = expr.exp if expr.is_Pow else None
    if exponent is not None and exponent.is_Integer and (
            1 < abs(int(exponent)) <= 4 or exponent == -1):
        return _arithmetic(expr.base)
    return expr.is_number


#: Outputs of at least this many doubles per state (and a multiple of 4, so that every row of
#: an aligned result is aligned) are written with streaming stores by a batch large enough
#: (kernel_math.h's kernel_math_streams): the regressor and the link frames, whose batches are
#: store-bound (the KR16's regressor: 270 ns per state with its 4 KB per state in the caches,
#: 440 ns at 10^4 states, 270 again streamed). A Jacobian or M (36 doubles) measured no
#: faster streamed at 10^5 states, and a result written around the caches is slower to read.
STREAMED_SIZE = 64


def streamed(kernel) -> list:
    """The outputs of ``kernel`` that its batch may write with streaming stores."""
    return [a for a in kernel.outputs
            if a.batched and a.size >= STREAMED_SIZE and a.size % 4 == 0]


def vector_body(code: Straightline, local=(), printed: Printed | None = None) -> list:
    """The statements of an optimised kernel over the consecutive states of a vector (a
    ``_lanes4`` or ``_lanes8`` function, written once with kernel_math.h's generic names): each
    per-state input entry gathered into a ``kernel_vec`` (lane i: state i),
    shared inputs read as scalars, the temporaries of :func:`body` in the same order with the
    same expressions (:class:`VectorPrinter`), each gathered call group one libmvec call per
    call, and each output entry scattered back, except for the arrays named in ``local``,
    written as ``kernel_vec`` arrays the caller declares. A temporary or an output that
    :func:`body` printed (``printed``) and that is arithmetic (:func:`_arithmetic`) keeps its
    scalar text. Raises :class:`NoVectorForm` for an expression without a lane-exact form."""
    inputs = {arg.name: arg for arg in code.kernel.inputs}
    sizes = {arg.name: arg.size for arg in code.kernel.outputs}
    kinds, lines = {}, []
    for symbol, argument, index in code.reads:
        if inputs[argument].batched:
            kinds[symbol] = "vector"
            lines.append(f"    const kernel_vec {symbol} = kernel_vec_load({argument} + {index}, "
                         f"{inputs[argument].size});")
        else:
            kinds[symbol] = "scalar"
            lines.append(f"    const double {symbol} = kernel_read({argument}[{index}]);")
    printer = VectorPrinter(kinds)
    printed = printed or Printed()

    def scalar_text(expr):
        """The text body() printed of ``expr`` where the vector path prints the same."""
        found = printed.texts.get(id(expr))
        return found[1] if found is not None and _arithmetic(expr) else None

    def vector(expr):  # printer.vector, from the scalar text where there is one
        text = scalar_text(expr)
        if text is None:
            return printer.vector(expr)
        return text if printer.kind(expr) == "vector" else f"kernel_vec_set1({text})"

    steps, writes = printed.steps(code)
    for step in steps:
        if isinstance(step, CallGroup):
            function = step.function.__name__
            lines.append(f"    kernel_vec {step.name}[{len(step.results)}];")
            for k, (result, arguments) in enumerate(zip(step.results, step.arguments)):
                kinds[result] = "vector"
                lines.append(f"    {step.name}[{k}] = kernel_vec_{function}("
                             f"{', '.join(printer.vector(a) for a in arguments)});")
        else:
            symbol, expr = step
            kinds[symbol] = printer.kind(expr)
            text = scalar_text(expr)
            text = printer.text(expr) if text is None else text
            lines.append(f"    const {_VECTOR_TYPES[kinds[symbol]]} {symbol} = {text};")
    scattered, streaming = {}, {a.name for a in streamed(code.kernel)} - set(local)
    for argument, index, expr in writes:
        if argument in local:
            lines.append(f"    {argument}[{index}] = {vector(expr)};")
        else:
            scattered.setdefault(argument, {})[index] = vector(expr)
    for argument, values in scattered.items():
        # Four consecutive entries at a time transposed into four stores, one per state.
        index = 0
        while index < sizes[argument]:
            group = [values.get(index + k) for k in range(4)]
            if None not in group:
                stored = f"{argument} + {index}, {sizes[argument]}, {', '.join(group)});"
                # Aligned where the batch streams (``stream``): rows of 4k doubles, entry 4j.
                if argument in streaming and index % 4 == 0:
                    lines.append(f"    kernel_vec_put4(stream, {stored}")
                else:
                    lines.append(f"    kernel_vec_store4({stored}")
                index += 4
                continue
            if group[0] is not None:
                lines.append(f"    kernel_vec_store({argument} + {index}, {sizes[argument]}, "
                             f"{group[0]});")
            index += 1
    return lines


def _unused_inputs(kernel, statements: list) -> list:
    """``(void)name;`` for each input the statements never read (the friction of an arm without
    friction, a specialised kernel whose inputs all vanished), so that -Wunused-parameter stays
    quiet and the signature stays the kernel's."""
    body = "\n".join(statements)
    return [f"    (void){a.name};  /* not read: every term it enters is zero */"
            for a in kernel.inputs if not re.search(rf"\b{re.escape(a.name)}\b", body)]


#: The states per vector of the batch kernels' vector path: each kernel's vector section is
#: compiled once per width (kernel_math.h's kernel_v8 with AVX-512, kernel_v4 with AVX2), and
#: the batch takes the widest the CPU has.
VECTOR_WIDTHS = (8, 4)


def _vector_source(robot: str, code, statements: list) -> list:
    """The vector section of a kernel's C file: its function over the states of one vector
    and its batch over any count of states, written once with kernel_math.h's generic names
    (``kernel_vec``, ``KERNEL_VEC_NAME``...), which the file compiles once per width of
    :data:`VECTOR_WIDTHS` (see :func:`_source`)."""
    kernel = code.kernel
    name = c_name(robot, kernel.name)
    arguments = signature(robot, code).split("(", 1)[1]
    everything = kernel.inputs + kernel.outputs
    batched = [a for a in everything if a.batched]
    # A kernel with a large output takes ``stream``: whether its stores of that output stream.
    large = streamed(kernel)
    flag = ", int stream" if large else ""
    lines = ["/* KERNEL_VEC_WIDTH consecutive states at once, one per lane of a vector: the "
             "statements", f" * of {name}_one, lane by lane. */",
             f"KERNEL_VEC_ABI static inline void KERNEL_VEC_NAME({name})({arguments[:-1]}{flag})",
             "{"]
    lines += _unused_inputs(kernel, statements) + statements
    lines += ["}", "",
              "/* KERNEL_VEC_WIDTH states per call of the function above; the last "
              "count % KERNEL_VEC_WIDTH states", " * through it too, padded with copies of "
              "the last state, so that a state's result does not", " * depend on its place "
              "in the batch. */",
              f"KERNEL_VEC_TARGET static void KERNEL_VEC_NAME({name}_batch)(size_t count, "
              f"{arguments}", "{",
              "    size_t k = 0;"]
    if large:
        lines.append("    /* A result too large for the caches is written around them (the "
                     "same values). */")
        lines.append("    const int stream = " + " && ".join(
            f"kernel_math_streams({a.name}, count * {a.size})" for a in large) + ";")
    # The other outputs go through the caches; a large batch asks for their lines ahead.
    ahead = [a for a in kernel.outputs if a.batched and a not in large]
    if ahead:
        lines.append("    /* A result larger than the caches: its lines asked for ahead of the "
                     "stores. */")
        lines.append(f"    const int ahead = kernel_math_outgrows_caches(count * "
                     f"{sum(a.size for a in ahead)});")
    lines.append("    for (; k + KERNEL_VEC_WIDTH <= count; k += KERNEL_VEC_WIDTH)"
                 + (" {" if ahead else ""))
    if ahead:
        lines.append("        if (ahead) {")
        lines += [f"            kernel_prefetch_ahead({a.name} + k * {a.size}, KERNEL_VEC_WIDTH "
                  f"* {a.size}, {a.name} + count * {a.size});" for a in ahead]
        lines.append("        }")
    advanced = [f"{a.name} + k * {a.size}" if a.batched else a.name for a in everything]
    lines.append(f"        KERNEL_VEC_NAME({name})"
                 f"({', '.join(advanced + (['stream'] if large else []))});")
    if ahead:
        lines.append("    }")
    if large:
        lines += ["    if (stream)", "        kernel_math_stream_fence();"]
    lines += ["    if (k < count) {"]
    lines += [f"        double {a.name}_tail[KERNEL_VEC_WIDTH * {a.size}];" for a in batched]
    lines += [f"        kernel_pad_tail(KERNEL_VEC_WIDTH, count - k, {a.size}, "
              f"{a.name} + k * {a.size}, {a.name}_tail);" for a in batched if a in kernel.inputs]
    tail = [f"{a.name}_tail" if a.batched else a.name for a in everything]
    lines.append(f"        KERNEL_VEC_NAME({name})"
                 f"({', '.join(tail + (['0'] if large else []))});")
    lines += [f"        kernel_copy((count - k) * {a.size}, {a.name}_tail, "
              f"{a.name} + k * {a.size});" for a in batched if a in kernel.outputs]
    lines += ["    }", "}"]
    return lines


def _vector_passes(filename: str) -> list:
    """The lines that compile the vector section of ``filename`` (the file itself, which
    includes itself) once per width of :data:`VECTOR_WIDTHS`."""
    lines = ["#if KERNEL_MATH_AVX2",
             "/* The batch's vector path: the section of this file after its #else, compiled "
             "once per width", " * (kernel_math.h: 8 states per vector with AVX-512, 4 with "
             "AVX2). */"]
    for width in VECTOR_WIDTHS:
        lines += [f"#define KERNEL_VEC_WIDTH {width}", f'#include "{filename}"',
                  "#undef KERNEL_VEC_WIDTH"]
    return lines + ["#endif", ""]


def _source(robot: str, code, banner: str, statements: list, notes=(),
            vector_statements=None) -> str:
    """The text of one kernel's C file: the documented single-state function holding
    ``statements``, its exported wrapper and the batch; with ``vector_statements`` (the body
    of a function over the states of one vector, :func:`_vector_source`), the batch runs them
    where kernel_math.h has its vector path, at the widest width the CPU has, and loops over
    the single-state function otherwise. A file with a vector section includes itself, once
    per width, the section alone compiled then (``KERNEL_VEC_WIDTH`` defined)."""
    kernel = code.kernel
    name = c_name(robot, kernel.name)
    includes = [f'#include "{robot}.h"']
    # With the header, the single-state statements are compiled twice: as they are (the
    # portable path) and for AVX2, taken where the CPU has it (kernel_math.h).
    vector = vector_statements is not None
    clone = uses_math_header(code) or vector
    if clone:
        includes.append(f'#include "{MATH_HEADER}"')
    lines = [banner] + (["#ifndef KERNEL_VEC_WIDTH"] if vector else [])
    lines += [*includes, "", "#include <math.h>", "", "/*"]
    lines += [f" * {line}".rstrip() for line in kernel.doc.strip().splitlines()]
    lines += [" *"] + _layout_comment(kernel.inputs, "in ") + _layout_comment(kernel.outputs, "out")
    lines += [f" * {note}" for note in notes] + [" */"]
    arguments = signature(robot, code).split("(", 1)[1]
    call = ", ".join(arg.name for arg in kernel.inputs + kernel.outputs)
    inline = "KERNEL_MATH_INLINE " if clone else ""
    # A kernel that can fail returns its status from each single-state function (its
    # statements end in return).
    returned = return_type(kernel)
    give = "return " if returned != "void" else ""
    lines += [f"static inline {inline}{returned} {name}_one(" + arguments, "{"]
    lines += _unused_inputs(kernel, statements) + statements
    lines += ["}", ""]
    if clone:
        lines += ["#if KERNEL_MATH_AVX2",
                  f"/* The statements of {name}_one compiled for AVX2: the same operations "
                  "in the same order,", " * each rounded as in the portable code (no FMA), "
                  "so the same result bit for bit. */",
                  f"KERNEL_MATH_TARGET static {returned} {name}_one_avx2({arguments}", "{",
                  f"    {give}{name}_one({call});", "}", "#endif", ""]
    lines += [signature(robot, code), "{"]
    if clone and give:
        lines += ["#if KERNEL_MATH_AVX2", "    if (kernel_math_avx2_enabled)",
                  f"        return {name}_one_avx2({call});", "#endif"]
    elif clone:
        lines += ["#if KERNEL_MATH_AVX2", "    if (kernel_math_avx2_enabled) {",
                  f"        {name}_one_avx2({call});", "        return;", "    }", "#endif"]
    lines += [f"    {give}{name}_one({call});", "}", ""]
    if vector:
        lines += _vector_passes(source_name(kernel))
    lines += [signature(robot, code, True), "{"]
    if vector:
        lines.append("#if KERNEL_MATH_AVX2")
        for width in VECTOR_WIDTHS:
            lines += [f"    if (kernel_math_width == {width}) {{",
                      f"        {name}_batch_lanes{width}(count, {call});", "        return;",
                      "    }"]
        lines.append("#endif")
    advanced = [f"{arg.name} + k * {arg.size}" if arg.batched else arg.name
                for arg in kernel.inputs + kernel.outputs]
    lines += ["    for (size_t k = 0; k < count; ++k) {",
              f"        {name}({', '.join(advanced)});", "    }", "}", ""]
    if vector:
        lines += ["#else /* KERNEL_VEC_WIDTH: the vector section */",
                  *_vector_source(robot, code, vector_statements),
                  "#endif /* KERNEL_VEC_WIDTH */", ""]
    return "\n".join(lines)


def _vector_statements(code: Straightline, build):
    """``build()``, the statements of a vector function, or None (the batch has the
    portable path only) when the kernel has a shared output or an expression without a
    lane-exact form."""
    if not all(arg.batched for arg in code.kernel.outputs):
        return None
    try:
        return build()
    except NoVectorForm:
        return None


def kernel_source(robot: str, code: Straightline, banner: str) -> tuple:
    """(filename, text) of one kernel's C source."""
    printed = Printed()
    text = _source(robot, code, banner, body(code, printed),
                   [f"Operations after CSE: {code.operation_count}."],
                   _vector_statements(code, lambda: vector_body(code, printed=printed)))
    return source_name(code.kernel), text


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
    values and subexpressions; an L D L^T factorisation of M then solves for qdd in C
    (:func:`_ldl_solve`). It has the interface of an optimised kernel (``kernel``,
    ``operation_count``) so that the header, the Cython wrappers and the manifest treat it
    like any other.
    """

    def __init__(self, inertia: Kernel, rne: Kernel, joint_symbols,
                 general: ForwardDynamics | None = None, values: dict | None = None):
        """``general``, for a specialised variant (``rne`` the specialised inverse dynamics,
        ``values`` its constants): the general kernel, whose terms with the numbers put in
        (:func:`~kr16_models.generator.kernel.substituted`) are taken where they are the
        shorter."""
        # accel from rne, accel_nominal from rne_nominal, accel_no_wrench from rne_no_wrench
        name = rne.name.replace("rne", "accel", 1)
        n = inertia.outputs[0].shape[0]
        self.n = n
        arguments = {a.name: a for a in rne.inputs}
        at_rest = shared_replacer({s: 0 for s in arguments["qdd"].entries})
        wrench = "f_ext" in arguments
        self.bias = "rne(q, qd, 0, f_ext)" if wrench else "rne(q, qd, 0)"
        terms = Kernel("accel_terms", "", tuple(a for a in rne.inputs if a.name != "qdd"), (
            Argument("L", inertia.outputs[0].entries, (n, n), True, "M(q)"),
            Argument("h", tuple(at_rest(sp.sympify(e)) for e in rne.outputs[0].entries),
                     (n,), True, self.bias)))
        self.terms = optimise(terms, joint_symbols)
        if general is not None:
            other = substituted(general.terms, terms, values)
            if other.operation_count < self.terms.operation_count:
                self.terms = other
        tau = Argument("tau", arguments["qdd"].entries, (n,), True, "joint torques (N m or N)")
        inputs = tuple(tau if a.name == "qdd" else a for a in rne.inputs)
        outputs = (Argument("qdd", arguments["qdd"].entries, (n,), True,
                            "joint accelerations (rad/s^2 or m/s^2); NaN if M(q) is singular "
                            "or not positive definite"),)
        self.kernel = Kernel(
            name, ("Forward dynamics: qdd = M(q)^-1 (tau - C(q, qd) qd - Q(q) - friction + "
                   "J^T f_ext),\nby an L D L^T solve of M(q) qdd = tau - rne(q, qd, 0, f_ext)."
                   if wrench else
                   "Forward dynamics without a wrench on the tool: qdd = M(q)^-1 (tau - C(q, qd) "
                   "qd - Q(q) - friction),\nby an L D L^T solve of M(q) qdd = tau - "
                   "rne(q, qd, 0) (what accel computes when f_ext is left out).") +
            "".join("\n" + line for line in rne.doc.splitlines() if line.startswith("Specialised")),
            inputs, outputs, left_out=rne.left_out.replace("rne", "accel", 1),
            failure_error="accel: M(q) is singular (or not positive definite) at this state, so "
                          "the accelerations are undefined: some joint moves no mass or inertia "
                          "(a point mass on its axis, a massless link without rotor inertia Ia); "
                          "give that link inertia or its joint a rotor inertia",
            overflow_error="accel: the accelerations overflow to a non-finite value at this state, "
                           "M(q) being positive definite")

    @property
    def operation_count(self) -> int:
        n = self.n
        # L D L^T: (i + 1)^2 multiplications, subtractions and one division in row i;
        # then n (n - 1) / 2 multiply-subtracts (two operations each) each way and n products
        # by 1/D (_ldl_solve); and the n subtractions of tau - h.
        factorisation = n * (n + 1) * (2 * n + 1) // 6
        substitutions = 2 * n * n - n
        return self.terms.operation_count + factorisation + substitutions + n


def _ldl_solve(n: int, value: str, x: str, failed: str | None = None) -> list:
    """The statements that solve M x = b for ``x`` (holding b on entry) with M in ``L`` (row
    major, its lower triangle read), values of C type ``value`` (``double``, or ``kernel_vec``
    for the vector path, operation for operation the same): M = L D L^T, L unit lower
    triangular, computed row by row in place below the diagonal with 1/D on the diagonal;
    then L y = b, z = D^-1 y and L^T x = z. No square root, and one division per row, off the
    substitutions: the sqrt and the division of each row of a Cholesky factorisation, and
    the division of each row of both substitutions, were a chain of long-latency operations
    that set the time of a single state. M is positive definite exactly when every pivot D
    is positive: the scalar kernel returns 1 with NaN in the array ``failed`` (default
    ``x``) at the first that is not, the vector path records the lane in ``singular`` and
    runs on."""
    scalar = value == "double"
    not_positive = ([
        "        if (!(d > 0.0)) {",
        f"            for (int k = 0; k < {n}; ++k) {failed or x}[k] = NAN;",
        "            return 1;",
        "        }",
    ] if scalar else ["        singular |= ~(d > 0.0);"])
    return [
        "    /* M = L D L^T in place (L below the diagonal, 1/D on it; row[j] = L[i][j] D[j]), */",
        "    /* then L y = b, z = D^-1 y and L^T x = z. */",
        f"    for (int i = 0; i < {n}; ++i) {{",
        f"        {value} row[{n}];",
        "        for (int j = 0; j < i; ++j) {",
        f"            {value} s = L[i * {n} + j];",
        f"            for (int k = 0; k < j; ++k) s -= row[k] * L[j * {n} + k];",
        "            row[j] = s;",
        f"            L[i * {n} + j] = s * L[j * {n} + j];",
        "        }",
        f"        {value} d = L[i * {n} + i];",
        f"        for (int k = 0; k < i; ++k) d -= row[k] * L[i * {n} + k];",
        *not_positive,
        f"        L[i * {n} + i] = 1.0 / d;",
        "    }",
        f"    for (int i = 1; i < {n}; ++i)",
        f"        for (int k = 0; k < i; ++k) {x}[i] -= L[i * {n} + k] * {x}[k];",
        f"    for (int i = {n} - 1; i >= 0; --i) {{",
        f"        {value} s = {x}[i] * L[i * {n} + i];",
        f"        for (int k = i + 1; k < {n}; ++k) s -= L[k * {n} + i] * {x}[k];",
        f"        {x}[i] = s;",
        "    }",
    ]


def forward_dynamics_source(robot: str, code: ForwardDynamics, banner: str) -> tuple:
    n = code.n
    # The solve works in x, on the stack with L and h, and qdd is written once at the end: a
    # solve in qdd itself, its stores to the caller's array between loads from L, ran 272 to
    # 357 ns for the KR 16-2's general accel_no_wrench as the address of qdd moved through
    # 4 KB against the stack (loads taken to depend on stores with the same low 12 address
    # bits, a false dependence), and 256 to 275 ns in x (gcc -O3, a C loop over offsets).
    statements = [f"    double L[{n * n}], h[{n}], x[{n}];",
                  f"    /* M(q) into L, {code.bias} into h. */"]
    printed = Printed()
    statements += body(code.terms, printed)
    statements += [
        f"    for (int i = 0; i < {n}; ++i) x[i] = tau[i] - h[i];",
        *_ldl_solve(n, "double", "x", failed="qdd"),
        f"    for (int i = 0; i < {n}; ++i) qdd[i] = x[i];",
        "    return 0;",
    ]
    return source_name(code.kernel), _source(
        robot, code, banner, statements,
        vector_statements=_vector_statements(code, lambda: _forward_dynamics_vector(code, printed)))


def _forward_dynamics_vector(code: ForwardDynamics, printed: Printed | None = None) -> list:
    """The statements of :func:`forward_dynamics_source` over the states of a vector: the same
    L D L^T solve (:func:`_ldl_solve`), operation for operation, on ``kernel_vec`` values. A
    state whose M(q) is not positive definite runs on (its lane computes NaN or garbage, which
    stays in its lane) and gets NaN at the end, as the scalar kernel returns it early."""
    n = code.n
    statements = [f"    kernel_vec L[{n * n}], h[{n}], x[{n}];",
                  "    kernel_mask singular = kernel_mask_set1(0);",
                  f"    /* M(q) into L, {code.bias} into h. */"]
    statements += vector_body(code.terms, local=("L", "h"), printed=printed)
    statements += [
        f"    for (int i = 0; i < {n}; ++i) x[i] = kernel_vec_load(tau + i, {n}) - h[i];",
        *_ldl_solve(n, "kernel_vec", "x"),
        f"    for (int i = 0; i < {n}; ++i)",
        f"        kernel_vec_store(qdd + i, {n}, kernel_vec_select(singular, kernel_vec_set1(NAN), "
        "x[i]));",
    ]
    return statements
