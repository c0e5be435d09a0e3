"""LaTeX emitter: any equation of the models as a textbook prints it, and the whole document.

Notation (Khalil and Dombre): ``C_1 = cos q_1``, ``S_{23} = sin(q_2 + q_3)``, ``\\dot q_i``,
``\\ddot q_i``, the standard parameters ``XX_j .. M_j``, ``Ia_j``, the Coulomb friction ``Fc^+_j``
and ``Fc^-_j`` (symbols ``Fcp_j``, ``Fcn_j``), ``Fv_j``, gravity ``g_x``, and ``H(x)`` (1 for
``x > 0``, else 0) the switch of Coulomb friction. Long models (M, C, Q, the inverse
dynamics) are printed as the same straight-line sequence the C kernels compute: named
trigonometric values, then common subexpressions ``t_k``, then the entries, so that every
printed equation is short and the document is the model (tests parse it back and evaluate
it against the compiled kernels).

Entries are addressed 1-based, as in the textbooks:

``T_2_3`` (a DH transform ^{i-1}T_i), ``T_0_6`` or ``T_0_6[1,4]`` (the chain ^0T_i or one entry),
``J[r,c]`` (geometric Jacobian of the tool point in frame 0), ``M[i,j]``, ``C[i,j]``,
``Gamma[i,j,k]`` (a Christoffel symbol of the first kind), ``Q[i]``, ``F[i]`` (friction),
``Y[i,k]`` (regressor), ``tau[i]`` (a torque of the regressor, sum_k Y_ik pi_k), ``IK[k]``
(step k of the closed-form inverse kinematics).
"""

from __future__ import annotations

import functools
import math
import re
import unicodedata

import numpy as np
import sympy as sp
from sympy.printing.latex import LatexPrinter
from sympy.printing.precedence import PRECEDENCE

from kr16_models.identification import (REGROUPING_THRESHOLD, observation_states,
                                        parameter_names, regroup)

from . import __version__
from .kernel import Straightline, count_operations, name_trig, numpy_function, trig_name
from .kinematics import rpy_rate_matrix
from .models import GRAVITY_AT_REST_DOC, INERTIA_LAGRANGE_DOC
from .simplification import BudgetExceeded, simplify_trig
from .symbols import PARAMETERS_PER_LINK, PARAMETER_SYMBOLS

#: How the Coulomb friction parameters are printed: Fc+ and Fc- of the textbooks.
_PARAMETER_LATEX = {"Fcp": "Fc^{+}", "Fcn": "Fc^{-}"}

_NAME = re.compile(r"^([A-Za-z]+?)(\d+)$")


def symbol_latex(name: str) -> str | None:
    """The textbook LaTeX of one of the project's symbol names, or None if it is not one."""
    if name in ("gx", "gy", "gz"):
        return f"g_{{{name[1]}}}"
    if name in ("fx", "fy", "fz", "mx", "my", "mz"):
        return f"{name[0]}_{{{name[1]}}}"
    match = _NAME.match(name)
    if not match:
        return None
    stem, index = match.groups()
    if stem == "q":
        return f"q_{{{index}}}"
    if stem == "qd":
        return f"\\dot{{q}}_{{{index}}}"
    if stem == "qdd":
        return f"\\ddot{{q}}_{{{index}}}"
    if stem in ("c", "s"):
        return f"{stem.upper()}_{{{index}}}"
    if stem == "t":
        return f"t_{{{index}}}"
    if stem in PARAMETER_SYMBOLS:
        return f"{_PARAMETER_LATEX.get(stem, stem)}_{{{index}}}"
    if stem in ("base", "tool"):
        return f"{'B' if stem == 'base' else 'E'}_{{{index}}}"
    return None


class ModelPrinter(LatexPrinter):
    """SymPy's LaTeX printer with the robotics notation.

    Products are juxtaposed as in the textbooks; a ``\\cdot`` is written only before a
    parenthesised factor, where juxtaposition would read as a function call.
    """

    def __init__(self, settings=None):
        super().__init__({"fold_short_frac": False, **(settings or {})})

    def _print_Symbol(self, expr, style="plain"):
        return symbol_latex(expr.name) or super()._print_Symbol(expr)

    def _print_Float(self, expr):
        return repr(float(expr))

    def _print_sign(self, expr):
        return f"\\operatorname{{sign}}\\left({self._print(expr.args[0])}\\right)"

    def _print_Heaviside(self, expr):
        return f"H\\left({self._print(expr.args[0])}\\right)"

    def _print_Mul(self, expr):
        if expr.could_extract_minus_sign():
            return "- " + self._print_Mul(-expr)
        numerator, denominator = sp.fraction(expr, exact=True)
        if denominator != 1:
            return f"\\frac{{{self._print(numerator)}}}{{{self._print(denominator)}}}"
        coefficient, rest = expr.as_coeff_Mul()
        factors = [] if float(coefficient) == 1.0 else [self._print(coefficient)]
        for factor in self._as_ordered_factors(rest) if rest != 1 else []:
            text = self.parenthesize(factor, PRECEDENCE["Mul"])
            factors.append(("\\cdot " if factors and text.startswith("\\left(") else "") + text)
        return " ".join(factors) if factors else "1"

    def _as_ordered_factors(self, expr):
        return sorted(sp.Mul.make_args(expr), key=lambda f: (not f.is_Number, sp.default_sort_key(f)))


_PRINTER = ModelPrinter()


def latex(expr) -> str:
    return _PRINTER.doprint(expr)


def text(expr) -> str:
    """Plain text with the same notation (c23 -> C23, qd1 -> qd1)."""
    return sp.sstr(expr)


def named(expr, joint_symbols):
    """Sines and cosines of joint angles replaced by C_i, S_ij symbols."""
    (replaced,), _ = name_trig([sp.sympify(expr)], joint_symbols)
    return replaced


def straightline_latex(code: Straightline, label) -> list:
    """The equations ``(lhs, rhs)`` of an optimised kernel: trig values, temporaries, outputs;
    ``lhs`` is LaTeX, ``rhs`` the expression.

    ``label(argument, index)`` gives the LaTeX of an output entry (``M_{11}``).
    """
    lines = [(latex(symbol), value) for symbol, value in code.trig]
    lines += [(latex(symbol), value) for symbol, value in code.temporaries]
    lines += [(label(argument, index), value) for argument, index, value in code.writes]
    return lines


def matrix_label(name: str, shape):
    """Label of entry ``index`` (row-major) of an output of ``shape``: ``M_{1,2}``."""

    def label(argument, index):
        if len(shape) == 1:
            return f"{name}_{{{index + 1}}}"
        row, column = divmod(index, shape[-1])
        return f"{name}_{{{row + 1},{column + 1}}}"

    return label


# --------------------------------------------------------------------------------------------
# Entries addressed by name
# --------------------------------------------------------------------------------------------

_ENTRY = re.compile(r"^(?P<name>[A-Za-z]+)(?:_(?P<a>\d+)_(?P<b>\d+))?(?:\[(?P<index>[\d,\s]+)\])?$")


class EntryError(ValueError):
    pass


def _indices(match, count, limits, entry):
    raw = match.group("index")
    if raw is None:
        raise EntryError(f"{entry}: give {count} 1-based indices, e.g. "
                         f"{match.group('name')}[{','.join(['1'] * count)}]")
    values = [int(x) for x in raw.split(",")]
    if len(values) != count or any(not 1 <= v <= m for v, m in zip(values, limits)):
        raise EntryError(f"{entry}: expected {count} indices within {limits}, got {values}")
    return [v - 1 for v in values]


def entry_expression(models, entry: str, simplify: bool = False):
    """(label, expression) of one addressed entry (see the module docstring)."""
    match = _ENTRY.match(entry.replace(" ", ""))
    if not match:
        raise EntryError(f"{entry}: not an entry name (try T_0_6[1,4], J[1,1], M[1,1], "
                         f"C[1,2], Gamma[1,2,3], Q[2], F[1], Y[1,4], tau[1])")
    name, n = match.group("name"), models.description.n
    kin, dyn = models.kinematics, models.dynamics
    if name == "T" and match.group("a") is not None:
        a, b = int(match.group("a")), int(match.group("b"))
        if a == b - 1 and 1 <= b <= n:
            matrix, label = kin.transforms[b - 1], f"{{}}^{{{a}}}T_{{{b}}}"
        elif a == 0 and 1 <= b <= n:
            matrix, label = kin.chain[b - 1], f"{{}}^{{0}}T_{{{b}}}"
        else:
            raise EntryError(f"{entry}: transforms are T_(i-1)_i and T_0_i for i = 1..{n}")
        if match.group("index") is None:
            return label, matrix
        r, c = _indices(match, 2, (4, 4), entry)
        return f"{label}\\left[{r + 1},{c + 1}\\right]", matrix[r, c]
    tables = {
        "J": (lambda i: jacobian_entry(models, *i), 2, (6, n), "J"),
        "M": (lambda i: dyn.inertia[i[0], i[1]], 2, (n, n), "M"),
        "C": (lambda i: coriolis_entry(models, *i), 2, (n, n), "C"),
        "Gamma": (lambda i: christoffel_entry(models, *i), 3, (n, n, n), "\\Gamma"),
        "Q": (lambda i: dyn.gravity[i[0]], 1, (n,), "Q"),
        "F": (lambda i: dyn.friction[i[0]], 1, (n,), "F"),
        "Y": (lambda i: dyn.regressor[i[0], i[1]], 2, (n, PARAMETERS_PER_LINK * n), "Y"),
        "tau": (lambda i: torque_entry(models, i[0]), 1, (n,), "\\tau"),
    }
    if name == "IK":
        found = inverse_kinematics_steps(models)
        if not found:
            raise EntryError(f"{entry}: {models.description.name} has no closed-form inverse "
                             "kinematics (no spherical wrist)")
        steps, _ = found
        (k,) = _indices(match, 1, (len(steps),), entry)
        title, lines = steps[k]
        return title, lines
    if name not in tables:
        raise EntryError(f"{entry}: unknown model {name!r}; known: T, {', '.join(tables)}")
    getter, count, limits, symbol = tables[name]
    index = _indices(match, count, limits, entry)
    expr = getter(index)
    if simplify:
        expr = simplified(expr, models)  # BudgetExceeded is for the caller to handle
    return f"{symbol}_{{{','.join(str(i + 1) for i in index)}}}", expr


def jacobian_entry(models, row: int, column: int):
    """J[row, column] of the tool point in frame 0 by the cross-product rule, for this entry
    only (the whole Jacobian is derived and folded in :mod:`kr16_models.generator.kinematics`)."""
    kin = models.kinematics
    joint = models.description.joints[column]
    z, o = kin.axes[column]
    if joint.revolute:
        vector = z.cross(kin.tool_point - o).col_join(z)
    else:
        vector = z.col_join(sp.zeros(3, 1))
    return sp.expand(joint.sign * vector[row])


def torque_entry(models, i: int):
    """tau_i = (Y pi)_i without external wrench: Newton-Euler plus friction (the same sum as
    the regressor row times the parameters, derived without the regressor's passes)."""
    s, dyn = models.symbols, models.dynamics
    return dyn.newton_euler(s.qd, s.qdd, s.gravity)[i] + dyn.friction[i]


def christoffel_entry(models, i: int, j: int, k: int):
    """Gamma_ijk = 1/2 (dM_ij/dq_k + dM_ik/dq_j - dM_jk/dq_i), from three entries of M."""
    M, q = models.dynamics.inertia, models.symbols.q
    return (M[i, j].diff(q[k]) + M[i, k].diff(q[j]) - M[j, k].diff(q[i])) / 2


def coriolis_entry(models, i: int, j: int):
    """C_ij = sum_k Gamma_ijk qd_k, from the entries of M it needs."""
    qd = models.symbols.qd
    return sp.Add(*[christoffel_entry(models, i, j, k) * qd[k] for k in range(len(qd))])


def simplified(expr, models, budget=None):
    """``expr`` expanded and collected by dynamic parameter, with S^2 + C^2 = 1 and the
    angle sums applied to each coefficient (:func:`kr16_models.generator.simplification.simplify_trig`).

    Raises :class:`kr16_models.generator.simplification.BudgetExceeded` past the budget of term
    operations."""
    # The parameters absent from expr are skipped by simplify_trig (expr.free_symbols would
    # walk the whole tree of a Newton-Euler torque, whose subexpressions are shared).
    options = {} if budget is None else {"budget": budget}
    return simplify_trig(expr, models.symbols.q, models.symbols.parameters, **options)


def entry_latex(models, entry: str, simplify: bool = False, plain: bool = False) -> str:
    """The LaTeX (or plain text) of one entry: ``label = expression``, long ones through named
    common subexpressions (``t_k``) unless ``simplify`` asks for the expanded, collected form.

    The Jacobian is always simplified. An entry too large for the simplification budget
    (:data:`kr16_models.generator.simplification.SIMPLIFICATION_BUDGET`) is printed through common
    subexpressions, after a comment line that says so.
    """
    from .kernel import Argument, Kernel, optimise

    label, expr = entry_expression(models, entry)
    name = _ENTRY.match(entry.replace(" ", "")).group("name")
    if name == "IK":
        return label + "\n" + " \\\\\n".join(f"{lhs} = {latex(rhs)}" for lhs, rhs in expr)
    if isinstance(expr, sp.MatrixBase):
        body = named(expr, models.symbols.q)
        return (f"{label} = {text(body)}" if plain else f"{label} = {latex(body)}")
    expr = sp.sympify(expr)
    if simplify or name == "J":
        try:
            expr = simplified(expr, models)
        except BudgetExceeded:
            note = (f"{'#' if plain else '%'} {entry}: too large to simplify within the budget; "
                    "printed through the subexpressions its derivation shares\n")
            lines = shared_subexpressions(expr, models.symbols.q) + [(label, None)]
            return note + _print_lines(lines, plain)
    if simplify or name in ("T", "J") or count_operations([expr]) < 60:
        body = named(expr, models.symbols.q)
        return f"{label} = {text(body) if plain else latex(body)}"
    kernel = Kernel("entry", entry, (), (Argument("out", (expr,), (1,), True, ""),))
    inputs = tuple(Argument(str(s), (s,), (1,), True, "") for s in sorted(expr.free_symbols, key=str))
    code = optimise(Kernel("entry", entry, inputs, kernel.outputs), models.symbols.q)
    if plain:
        lines = [f"{s} = {text(v)}" for s, v in code.trig + code.temporaries]
        return "\n".join(lines + [f"{entry} = {text(code.writes[0][2])}"])
    return " \\\\\n".join(f"{lhs} = {latex(rhs)}" for lhs, rhs in
                                  straightline_latex(code, lambda a, i: label))


def shared_subexpressions(expr, joint_symbols) -> list:
    """``[(symbol, value), ..., (None, root)]``: ``expr`` as a sequence of assignments, one per
    subexpression its derivation shares (a node used twice or more), sines and cosines named.

    One pass over the distinct nodes (the expression is a DAG: Newton-Euler reuses each link's
    velocities and forces), so it costs what the derivation built, not the size of the tree,
    and the numbering follows the expression's canonical argument order: deterministic.
    """
    joint_index = {q: i + 1 for i, q in enumerate(joint_symbols)}
    wide = len(joint_symbols) >= 10
    uses, order, seen, stack = {}, [], set(), [(sp.sympify(expr), False)]
    while stack:  # post-order over the distinct nodes, counting the uses of each
        node, done = stack.pop()
        if done:
            order.append(node)
            continue
        if node in seen:
            continue
        seen.add(node)
        stack.append((node, True))
        if not node.is_Atom and not isinstance(node, (sp.sin, sp.cos)):
            for arg in node.args:
                uses[arg] = uses.get(arg, 0) + 1
                stack.append((arg, False))
    names, lines, numbered = {}, [], 0
    for node in order:
        if isinstance(node, (sp.sin, sp.cos)):
            name = trig_name(node.func, node.args[0], joint_index, wide)
            if name is None:
                name = f"{'c' if node.func is sp.cos else 's'}_{numbered}"
                numbered += 1
            names[node] = sp.Symbol(name, real=True)
            lines.append((names[node], node))
            continue
        if node.is_Atom:
            continue
        rebuilt = node.func(*[names.get(arg, arg) for arg in node.args])
        if uses.get(node, 0) >= 2 and count_operations([rebuilt]) > 1:
            symbol = sp.Symbol(f"t{len(lines)}", real=True)
            lines.append((symbol, rebuilt))
            names[node] = symbol
        else:
            names[node] = rebuilt
    root = names.get(sp.sympify(expr), sp.sympify(expr))
    return lines + [(None, root)]


def _print_lines(lines, plain: bool) -> str:
    """``lhs = rhs`` rows; the row whose lhs is a string is the label of the last value."""
    rows, label = [], None
    for lhs, rhs in lines:
        if lhs is None:
            value = rhs
            continue
        if rhs is None:
            label = lhs
            continue
        rows.append(f"{text(lhs) if plain else latex(lhs)} = {text(rhs) if plain else latex(rhs)}")
    rows.append(f"{label} = {text(value) if plain else latex(value)}")
    return ("\n" if plain else " \\\\\n").join(rows)


# --------------------------------------------------------------------------------------------
# Equations that fit the page
# --------------------------------------------------------------------------------------------

#: Width of the document's text block: A4 less two 18 mm margins, in TeX points.
TEXT_WIDTH_PT = (210 - 2 * 18) / 25.4 * 72.27

#: Share of the text width an estimated line may fill (the estimate is an approximation of
#: TeX's metrics; the test of the document checks the real widths in pdflatex's log).
FILL = 0.86

#: Indentation of a continuation line (``&\quad``, after the ``lhs =`` column) in points.
CONTINUATION_INDENT_PT = 10.0

# Approximate widths, in points at 10 pt, of what a printed equation is made of (Computer
# Modern math italic; subscripts at 70 %).
_GLYPH = {"upper": 7.6, "lower": 5.2, "digit": 5.0, ".": 2.8, ",": 2.8, "(": 3.9, ")": 3.9,
          "[": 2.8, "]": 2.8, "-": 7.8, "+": 7.8, "=": 7.8, "&": 0.0, "{": 0.0, "}": 0.0,
          "'": 2.8, "|": 2.8, "/": 5.0}
_BINARY_PT = 4.4  # the medium spaces around a binary + or - and around =
_COMMAND_PT = {"left": 0.0, "right": 0.0, "cdot": 7.2, "operatorname": 0.0, "dot": 0.0,
               "ddot": 0.0, "quad": 10.0, "qquad": 20.0, "pi": 5.7, "Gamma": 6.3, "tau": 4.4,
               "omega": 6.2, "theta": 4.7, "phi": 5.9, "psi": 6.9, "alpha": 6.4, "sqrt": 8.3,
               "operatorname{sign}": 17.0, "operatorname{atan2}": 27.0, "ldots": 13.0}
_COMMAND = re.compile(r"\\([A-Za-z]+(?:\{sign\}|\{atan2\})?)")


def _group(text: str, start: int) -> int:
    """Index just past the brace group that opens at ``text[start] == '{'``."""
    depth = 0
    for k in range(start, len(text)):
        depth += {"{": 1, "}": -1}.get(text[k], 0)
        if depth == 0:
            return k + 1
    return len(text)


def latex_width(text: str, scale: float = 1.0) -> float:
    """Estimated width in points of a math-mode LaTeX string as this module prints it."""
    width, k = 0.0, 0
    while k < len(text):
        char = text[k]
        if char in "_^":
            if k + 1 < len(text) and text[k + 1] == "{":
                end = _group(text, k + 1)
                width += latex_width(text[k + 2:end - 1], scale * 0.7)
                k = end
            else:
                width += _GLYPH["digit"] * scale * 0.7
                k += 2
            continue
        if char == "\\":
            match = _COMMAND.match(text, k)
            if match is None:  # "\\" or "\," and the like
                k += 2
                continue
            name = match.group(1)
            k = match.end()
            if name == "frac":
                numerator_end = _group(text, k)
                denominator_end = _group(text, numerator_end)
                width += max(latex_width(text[k + 1:numerator_end - 1], scale),
                             latex_width(text[numerator_end + 1:denominator_end - 1], scale))
                k = denominator_end
                continue
            width += _COMMAND_PT.get(name, 6.0) * scale
            continue
        if char == " ":
            nxt = text[k + 1:k + 3]
            if nxt in ("+ ", "- ", "= "):
                width += 2 * _BINARY_PT * scale
            k += 1
            continue
        if char.isupper():
            width += _GLYPH["upper"] * scale
        elif char.islower():
            width += _GLYPH["lower"] * scale
        elif char.isdigit():
            width += _GLYPH["digit"] * scale
        else:
            width += _GLYPH.get(char, 5.0) * scale
        k += 1
    return width


def _terms(expr) -> list:
    """The pieces of a sum as the printer writes it: the first term, then ``+ term`` or
    ``- term`` (the printer's order)."""
    pieces = []
    for k, term in enumerate(_PRINTER._as_ordered_terms(expr, order=None)):
        if k == 0:
            pieces.append(("", term))
        elif term.could_extract_minus_sign():
            pieces.append(("- ", -term))
        else:
            pieces.append(("+ ", term))
    return pieces


def _pieces(expr, room: float) -> list:
    """LaTeX pieces of ``expr`` between which a line may break, each narrower than ``room``
    where the expression allows it: a sum breaks before its terms, a product whose printed
    width exceeds ``room`` inside its widest parenthesised sum (with plain parentheses, which
    may span lines), a quotient by a number as that number's reciprocal times the numerator."""
    text = latex(expr)
    if latex_width(text) <= room or not (expr.is_Add or expr.is_Mul):
        return [text]
    if expr.is_Add:
        out = []
        for sign, term in _terms(expr):
            inner = _pieces(term, room)
            out += [sign + inner[0]] + inner[1:]
        return out
    # A product: sign, numeric reciprocal, factors in the printer's order.
    if expr.could_extract_minus_sign():
        inner = _pieces(-expr, room)
        return ["- " + inner[0]] + inner[1:]
    numerator, denominator = sp.fraction(expr, exact=True)
    prefix = ""
    if denominator != 1:
        if not denominator.is_Number:
            return [text]
        prefix, expr = f"\\frac{{1}}{{{latex(denominator)}}} ", numerator
    coefficient, rest = expr.as_coeff_Mul()
    factors = list(_PRINTER._as_ordered_factors(rest)) if rest != 1 else []
    sums = [f for f in factors if f.is_Add]
    if not sums:
        return [text]
    widest = max(sums, key=lambda f: latex_width(latex(f)))
    before, after = [], []
    if float(coefficient) != 1.0:
        before.append(latex(coefficient))
    seen = False
    for factor in factors:
        if factor is widest and not seen:
            seen = True
            continue
        printed = _PRINTER.parenthesize(factor, PRECEDENCE["Mul"])
        (after if seen else before).append(printed)
    inner = _pieces(widest, room)
    head = prefix + " ".join(before)
    opening = (head + " \\cdot (" if head.strip() else "(")
    out = [opening + inner[0]] + inner[1:]
    out[-1] += ")" + ("".join(" " + a for a in after))
    return out


def _string_pieces(text: str) -> list:
    """A preformatted sum of simple terms (no parentheses across terms) split before its
    top-level ``+`` and ``-``."""
    pieces, depth, start = [], 0, 0
    for k, char in enumerate(text):
        depth += {"{": 1, "}": -1, "(": 1, ")": -1}.get(char, 0)
        if depth == 0 and k > start and text[k - 1:k + 2] in (" + ", " - "):
            pieces.append(text[start:k - 1])
            start = k
    pieces.append(text[start:])
    return pieces


def broken_lines(lhs: str, rhs, width: float = TEXT_WIDTH_PT * FILL) -> list:
    """The align* rows of ``lhs = rhs``: ``lhs &= ...`` then ``&\\quad ...`` continuation
    rows, each estimated narrower than ``width`` points where the expression allows it.

    ``rhs`` is an expression or an already printed LaTeX string (split at its top-level
    sums only). The rows read back as the one equation when joined (what the document's
    parse-back test does)."""
    head = latex_width(lhs) + _GLYPH["="] + 2 * _BINARY_PT
    room = width - head
    continuation = width - head - CONTINUATION_INDENT_PT
    if isinstance(rhs, str):
        pieces = _string_pieces(rhs) if latex_width(rhs) > room else [rhs]
    else:
        pieces = _pieces(rhs, min(room, continuation))
    rows, current, limit = [], "", room
    for piece in pieces:
        candidate = f"{current} {piece}" if current else piece
        if current and latex_width(candidate) > limit:
            rows.append(current)
            current, limit = piece, continuation
        else:
            current = candidate
    rows.append(current)
    return [f"{lhs} &= {rows[0]}"] + [f"&\\quad {row}" for row in rows[1:]]


# --------------------------------------------------------------------------------------------
# The document
# --------------------------------------------------------------------------------------------

_PREAMBLE = r"""\documentclass[10pt]{article}
\usepackage[a4paper,margin=18mm]{geometry}
\usepackage{amsmath}
\allowdisplaybreaks
\setlength{\parindent}{0pt}
"""


#: How text-mode LaTeX writes the ASCII characters it treats specially: escaped, or (those
#: that LaTeX's default OT1 text fonts have no glyph for) by their code in the typewriter font,
#: which has every ASCII glyph and needs no other font encoding.
_TEXT_SPECIALS = {
    "{": r"\{", "}": r"\}", "$": r"\$", "&": r"\&", "#": r"\#", "%": r"\%", "_": r"\_",
    **{char: rf"\texttt{{\char{ord(char)}}}" for char in '\\^~<>|"'},
}
#: Combining accents that LaTeX's text accent commands write (base letter + accent).
_ACCENTS = {
    "\u0300": "`", "\u0301": "'", "\u0302": "^", "\u0303": "~", "\u0304": "=", "\u0306": "u",
    "\u0307": ".", "\u0308": '"', "\u030a": "r", "\u030b": "H", "\u030c": "v", "\u0327": "c",
}
#: A character LaTeX has no glyph for by default, written by its code point.
_CODEPOINT_MACRO = r"\newcommand{\codepoint}[1]{\texttt{<U+#1>}}"


def _escape(value: str) -> str:
    """Text from a description (a title, a joint name) as LaTeX that prints it and runs nothing:
    printable ASCII as it is but the specials (``\\ { } $ & # % _ ^ ~ < > | "``, so that
    ``\\input`` is text: its backslash is character 92 of the typewriter font), a letter
    with an accent that LaTeX writes by its accent commands (``\\'{e}``), any other character as ``\\codepoint{XXXX}`` (defined in the preamble of a
    document that uses it). :func:`unescape` reads it back exactly."""
    out = []
    for char in value:
        if char in _TEXT_SPECIALS:
            out.append(_TEXT_SPECIALS[char])
        elif 0x20 <= ord(char) < 0x7F:
            out.append(char)
        else:
            parts = unicodedata.normalize("NFD", char)
            if (len(parts) == 2 and 0x20 < ord(parts[0]) < 0x7F and parts[0].isalpha()
                    and parts[1] in _ACCENTS and unicodedata.normalize("NFC", parts) == char):
                out.append(f"\\{_ACCENTS[parts[1]]}{{{parts[0]}}}")
            else:
                out.append(f"\\codepoint{{{ord(char):04X}}}")
    return "".join(out)


_UNESCAPE = re.compile(r"\\codepoint\{([0-9A-F]{4,6})\}|\\(.)\{([A-Za-z])\}|"
                       + "|".join(re.escape(v) for v in sorted(_TEXT_SPECIALS.values(), key=len,
                                                               reverse=True)) + "|.", re.S)


def unescape(latex_text: str) -> str:
    """The text that :func:`_escape` wrote as ``latex_text``."""
    specials = {v: k for k, v in _TEXT_SPECIALS.items()}
    accents = {v: k for k, v in _ACCENTS.items()}

    def one(match):
        code, accent, letter = match.groups()
        if code:
            return chr(int(code, 16))
        if accent is not None:
            return unicodedata.normalize("NFC", letter + accents[accent])
        return specials.get(match.group(0), match.group(0))

    return _UNESCAPE.sub(one, latex_text)


def _align(equations) -> list:
    """One align* block, one equation ``(lhs, rhs)`` per row, long ones broken over rows."""
    if not equations:
        return []
    rows = [row for lhs, rhs in equations for row in broken_lines(lhs, rhs)]
    return ["\\begin{align*}"] + [f"  {row} \\\\" for row in rows] + ["\\end{align*}"]


def _display(lhs: str, matrix) -> list:
    """A matrix as one display when it fits the line, else entry by entry."""
    printed = latex(matrix)
    if latex_width(f"{lhs} = {printed}") <= TEXT_WIDTH_PT * FILL:
        return ["\\[", f"{lhs} = {printed}", "\\]"]
    rows, columns = matrix.shape
    return _align([(f"{lhs}[{r + 1},{c + 1}]", matrix[r, c])
                   for r in range(rows) for c in range(columns)])


@functools.lru_cache(maxsize=None)
def _rpy_rates_display() -> str:
    """The display of the roll-pitch-yaw rate matrix E and its inverse, the same for every
    robot (made once per process): E^-1 by LU (Gaussian elimination, SymPy's default,
    simplifies to the same matrix in three times the time)."""
    roll, pitch, yaw = sp.symbols("phi theta psi", real=True)
    E = rpy_rate_matrix(roll, pitch, yaw)
    return f"\\[ E = {latex(E)}, \\quad E^{{-1}} = {latex(sp.simplify(E.inv(method='LU')))} \\]"


def _document_entry(expr, models):
    """An entry of the pose or the Jacobian as the document prints it: simplified
    (:func:`simplified`) unless that is over the budget, with named sines and cosines."""
    try:
        expr = simplified(expr, models)
    except BudgetExceeded:
        pass
    return named(expr, models.symbols.q)


def _angle_latex(x: float) -> str:
    """An angle as a multiple of pi where it is one (to 1e-12), else its value."""
    k = round(x / math.pi * 12)
    return latex(sp.Rational(k, 12) * sp.pi) if abs(x - k * math.pi / 12) < 1e-12 else repr(x)


def _chain_table(description) -> list:
    """The joint table of a chain-form description: origin (translation, roll-pitch-yaw) in
    the parent link frame and axis in the joint frame; ^{i-1}T_i = origin . motion(q_i)."""
    out = ["\\section{Joint chain}",
           "${}^{i-1}T_i = T(x, y, z)\\,R_z(\\psi) R_y(\\theta) R_x(\\phi)\\,X_i(q_i)$, with "
           "$X_i$ a rotation by $q_i$ about (revolute) or a translation by $q_i$ along "
           "(prismatic) the axis $u$.", "",
           "\\begin{tabular}{lllll}", "joint & type & $(x, y, z)$ (m) & $(\\phi, \\theta, "
           "\\psi)$ & $u$ \\\\ \\hline"]
    for joint in description.joints:
        xyz = ", ".join(repr(float(x)) for x in joint.origin.xyz)
        rpy = ", ".join(_angle_latex(x) for x in joint.origin.rpy)
        axis = ", ".join(repr(x) for x in joint.axis)
        out.append(f"{_escape(joint.name)} & {joint.type} & $({xyz})$ & $({rpy})$ & "
                   f"$({axis})$ \\\\")
    return out


def document(models, codes: dict, banner: str) -> tuple:
    """(file name, text) of the LaTeX document of one robot's models."""
    d, kin = models.description, models.kinematics
    n, q = d.n, models.symbols.q
    out = [banner, _PREAMBLE, f"\\title{{{_escape(d.title)}: closed-form models}}",
           f"\\author{{kr16-models generator {__version__}}}", "\\date{}", "\\begin{document}",
           "\\maketitle",
           "Notation: $C_i = \\cos q_i$, $S_{ij} = \\sin(q_i + q_j)$; $\\dot q_i$, $\\ddot q_i$ "
           "joint velocities and accelerations; per link $j$ the standard parameters "
           "$XX_j \\ldots ZZ_j$ (inertia about the frame origin), $MX_j, MY_j, MZ_j$ (first "
           "moments), $M_j$ (mass), $Ia_j$ (rotor inertia), $Fc^{+}_j, Fc^{-}_j$ (Coulomb "
           "friction while $\\dot q_j > 0$ and $\\dot q_j < 0$), $Fv_j$ (viscous friction), "
           "$H(x) = 1$ for $x > 0$ and $0$ otherwise; $g$ the "
           "gravity in frame 0; $B$ and $E$ the base and tool transforms. Joint values are the "
           "controller's axis values: $\\theta_i = \\theta_i^0 + s_i q_i$. The long models are "
           "printed as the sequence the compiled kernels evaluate ($t_k$: common "
           "subexpressions).", "",
           ]
    out += _chain_table(d) if d.convention == "chain" else [
        f"\\section{{DH table ({d.convention} convention)}}",
        "\\begin{tabular}{lllllll}", "joint & type & $a$ (m) & $\\alpha$ & $d$ (m) & "
        "$\\theta^0$ & $s$ \\\\ \\hline"]
    for joint in d.joints if d.convention != "chain" else ():
        out.append(f"{_escape(joint.name)} & {joint.type} & ${latex(joint.a)}$ & "
                   f"${latex(joint.alpha)}$ & ${latex(joint.d)}$ & ${latex(joint.theta)}$ & "
                   f"${joint.sign:+d}$ \\\\")
    out += ["\\end{tabular}", "", "\\section{Transforms}"]
    for i, T in enumerate(kin.transforms, start=1):
        out += _display(f"{{}}^{{{i - 1}}}T_{{{i}}}", named(T, q))
    out += ["\\section{Tool pose}",
            f"World pose of the tool: $T = B\\,{{}}^{{0}}T_{{{n}}}\\,E$, with"]
    chain = kin.chain[-1]
    out += _align([(f"{{}}^{{0}}T_{{{n}}}[{r + 1},{c + 1}]", _document_entry(chain[r, c], models))
                   for r in range(3) for c in range(4)])
    out += ["\\section{Geometric Jacobian}",
            "Tool point, frame 0 ($[v;\\omega] = J\\dot q$; world frame: rotate both halves by $B$):"]
    J = kin.jacobian_frame0
    out += _align([(f"J_{{{r + 1},{c + 1}}}", _document_entry(J[r, c], models))
                   for c in range(n) for r in range(6) if J[r, c] != 0])
    out += ["Analytic Jacobian of $x = (p, \\phi, \\theta, \\psi)$ (roll, pitch, yaw; "
            "$R = R_z(\\psi) R_y(\\theta) R_x(\\phi)$, singular at $\\theta = \\pm\\pi/2$): "
            "$J_a = \\operatorname{diag}(I_3, E^{-1}) J$ with $\\omega = E\\,(\\dot\\phi, \\dot\\theta, \\dot\\psi)^T$,",
            _rpy_rates_display()]
    method = ("Lagrange" if codes["inertia"].kernel.doc == INERTIA_LAGRANGE_DOC
              else "composite rigid body algorithm")
    sections = [("inertia", f"Inertia matrix $M(q)$ ({method}; $Ia_j$ on the diagonal)", "M"),
                ("gravload", "Gravity torques $Q(q) = \\partial U / \\partial q$" + (
                    " (Newton-Euler at rest: $\\dot q = \\ddot q = 0$)"
                    if codes["gravload"].kernel.doc == GRAVITY_AT_REST_DOC else ""), "Q"),
                ("friction", "Friction $F = Fc^{+} H(\\dot q) - Fc^{-} H(-\\dot q) + Fv\\,\\dot q$",
                 "F"),
                ("coriolis", "Coriolis matrix $C(q,\\dot q)$ (Christoffel symbols of $M$)", "C"),
                ("rne", "Inverse dynamics (Newton-Euler, with $f_{ext}$ in the world frame)",
                 "\\tau")]
    for kernel, title, symbol in sections:
        code = codes[kernel]
        shape = code.kernel.outputs[0].shape
        out += [f"\\section{{{title}}}"]
        out += _align(straightline_latex(code, matrix_label(symbol, shape)))
    out += _base_parameters_section(d, codes["regressor"])
    out += _inverse_kinematics_section(models)
    out += ["\\end{document}", ""]
    if any("\\codepoint{" in line for line in out):
        out.insert(2, _CODEPOINT_MACRO)  # after the banner and the preamble
    return "equations.tex", "\n".join(out)


#: Significant digits of the regrouping coefficients in the document.
COEFFICIENT_DIGITS = 10


def base_parameters(description, regressor_code):
    """The regrouping of the standard parameters into base parameters
    (:class:`kr16_models.identification.BaseParameters`), found from the emitted regressor
    evaluated in numpy on the same random states as the runtime's ``base_parameters``."""
    joints = description.joints
    q, qd, qdd = observation_states(
        [-math.inf if j.q_min is None else j.q_min for j in joints],
        [math.inf if j.q_max is None else j.q_max for j in joints],
        # Optional limits: the regrouping does not depend on the scale of the states.
        [j.max_speed or 1.0 for j in joints], [j.max_accel or 1.0 for j in joints])
    gravity0 = np.array(description.gravity_in_frame0(), dtype=float).ravel()
    Y = numpy_function(regressor_code)(q, qd, qdd, gravity0)["Y"]
    return regroup(Y.reshape(-1, PARAMETERS_PER_LINK * description.n),
                   parameter_names(description.n))


def base_parameter_lines(base) -> list:
    """``(XX_{2}^{R}, XX_{2} - YY_{2} + 0.4624 M_{2})``, one per base parameter, in the
    standard order, the coefficients to :data:`COEFFICIENT_DIGITS` significant digits."""
    lines = []
    for row, index in enumerate(base.independent):
        head = symbol_latex(base.names[index])
        terms = [head]
        for k, name in base.regrouped(row):
            k = float(f"{k:.{COEFFICIENT_DIGITS}g}")
            factor = "" if abs(k) == 1 else f"{abs(k)!r} "
            terms.append(f"{'-' if k < 0 else '+'} {factor}{symbol_latex(name)}")
        label = head
        if len(terms) > 1:  # regrouped: R, after braces if the head has a superscript (Fc^{+})
            label = (f"{{{head}}}" if "^" in head else head) + "^{R}"
        lines.append((label, " ".join(terms)))
    return lines


def _base_parameters_section(description, regressor_code) -> list:
    base = base_parameters(description, regressor_code)
    unused = [symbol_latex(base.names[j]) for column, j in enumerate(base.dependent)
              if not np.any(np.abs(base.K[:, column]) > REGROUPING_THRESHOLD)]
    g = ", ".join(repr(float(x)) for x in description.gravity)
    out = ["\\section{Base parameters}",
           f"The torques depend on the ${PARAMETERS_PER_LINK * description.n}$ standard "
           f"parameters only through these ${base.rank}$ base parameters (Gautier's numerical method: the columns of the "
           "regressor $Y$, stacked over random states within the limits, taken in the standard "
           "order, and kept when independent of the ones kept before; $\\tau = Y_b \\beta$ "
           f"with $Y_b$ the kept columns). Gravity $({g})$ in the world frame. "
           "A superscript $R$ marks a regrouped parameter."]
    out += _align(base_parameter_lines(base))
    if unused:
        out.append("No effect on the torques (not identifiable): $" + "$, $".join(unused) + "$.")
    return out


def inverse_kinematics_steps(models) -> list:
    """([(title, [(lhs, rhs), ...]), ...], w): the closed-form inverse kinematics step by step,
    as the equation types it solves, and the wrist centre in frame n (empty for an arm
    without a spherical wrist)."""
    from .inverse_kinematics import InverseKinematics

    ik = models.recognised[0]
    if not isinstance(ik, InverseKinematics):
        # Numeric inverse kinematics only, or the UR family's closed form (its derivation is
        # written out in generator/inverse_kinematics.py, not in the document).
        return []
    shoulder, elbow = ik.shoulder, ik.elbow
    steps = [
        ("Step 1, $\\theta_1$ (type 2, $p_x, p_y, p_z$ standing for $P$):",
         [("X", shoulder.X), ("Y", shoulder.Y), ("Z", shoulder.Z)]),
        ("Step 2, $\\theta_2$ and $\\theta_2 + \\theta_3$ (type 8) in the plane of the arm:",
         [("u_{a}", named(ik.plane[0], ik.theta)), ("u_{b}", named(ik.plane[1], ik.theta)),
          ("X", elbow.X), ("Y_{1}", elbow.Y1), ("Y_{2}", elbow.Y2), ("Z_{1}", elbow.Z1),
          ("Z_{2}", elbow.Z2)]),
        ("Step 3, the wrist: ${}^{3}R_{6} = ({}^{0}R_{3})^T r = f$, with",
         [(f"f_{{{i + 1}{j + 1}}}", ik.R36[i, j]) for i in range(3) for j in range(3)]),
    ]
    for label, equation in (("$\\theta_4$ (type 2)", ik.wrist_first),
                            ("$\\theta_5$ (type 3)", ik.wrist_middle),
                            ("$\\theta_6$ (type 3)", ik.wrist_last)):
        names = ("X", "Y", "Z") if len(equation.__dataclass_fields__) == 3 else \
            ("X1", "Y1", "Z1", "X2", "Y2", "Z2")
        steps.append((f"Then {label}:",
                      [(f"{name[0]}_{{{name[1:]}}}" if len(name) > 1 else name,
                        sp.sympify(getattr(equation, name))) for name in names]))
    return [(title, lines) for title, lines in steps], ik.wrist_in_frame6


def _inverse_kinematics_section(models) -> list:
    """The closed-form inverse kinematics section of the document."""
    found = inverse_kinematics_steps(models)
    if not found:
        return []
    steps, w = found
    out = ["\\section{Inverse kinematics (Paul's method, wrist decoupling)}",
           "With ${}^{0}T_{6} = B^{-1} T E^{-1}$ of rotation $r$ and position $p$, the wrist "
           "centre is $P = p + r\\,w$; the joint angles $\\theta_i$ follow in turn from "
           "equations of the types of Khalil and Dombre's table (type 2: "
           "$X S + Y C = Z$; type 3: two such equations; type 8: the elbow). In this section "
           "$C_i, S_i$ stand for $\\cos\\theta_i, \\sin\\theta_i$ of the DH angles "
           "$\\theta_i = \\theta_i^0 + s_i q_i$.",
           f"\\[ w = {latex(w)} \\]"]
    for title, lines in steps:
        out.append(title)
        out += _align(lines)
    return out
