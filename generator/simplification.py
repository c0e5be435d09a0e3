"""Cheap exact simplification of the models' trigonometric polynomials, within a fixed budget.

The entries of the kinematic and dynamic models are polynomials in the sines and cosines of
the joint angles, in the joint rates and in the dynamic parameters. Expanded over those
generators (exact rational arithmetic: a float of the description is the binary number it
stands for), two identities of the textbooks are applied until neither changes anything:

* Pythagoras, ``S_k^2 + C_k^2 = 1``: for each angle, the polynomial is rewritten with the even
  powers of the sine eliminated (``S^2 -> 1 - C^2``) or with those of the cosine eliminated,
  and the form with the fewest terms is kept (the original on a tie), so that every
  ``C^2 + S^2`` combination cancels and nothing grows;
* angle sums, ``C_a C_b - S_a S_b = C_{ab}`` and ``S_a C_b + C_a S_b = S_{ab}``, for angles
  ``a`` and ``b`` that are consecutive runs of joints (``q_2`` and ``q_3``, ``q_2 + q_3`` and
  ``q_4``), where both terms are present with matching coefficients.

Both rules are identities, so the result equals the input exactly (up to the rounding of the
final coefficients to floats). The work is counted in term operations, never in seconds: past
``budget`` operations :class:`BudgetExceeded` is raised and the caller keeps the expression it
had, so the outcome depends on the expression only and regeneration stays byte-identical.
"""

from __future__ import annotations

import math
from fractions import Fraction

import sympy as sp
from sympy.polys.domains import QQ
from sympy.polys.rings import PolyRing

#: Work one simplification may spend, in exponent entries touched: a term operation (in a
#: product of polynomials with m and n terms, m n of them; in a sum, m + n; in one pass of a
#: rule, one per term) costs the number of generators, the length of a monomial.
SIMPLIFICATION_BUDGET = 30_000_000

#: Rounds of (Pythagoras, angle sums) at most; each round only removes terms.
MAX_ROUNDS = 4

#: A coefficient p/q with q up to this is printed as the fraction (1/2, not 0.5).
SMALL_DENOMINATOR = 16


class BudgetExceeded(Exception):
    """The simplification would need more than its budget of term operations."""


class _Counter:
    def __init__(self, budget: int):
        self.left = budget
        self.width = 1

    def spend(self, term_operations: int) -> None:
        self.left -= term_operations * self.width
        if self.left < 0:
            raise BudgetExceeded


def _runs(joint_symbols) -> list:
    """Angles q_i + ... + q_j of the consecutive runs of two joints or more, shortest first."""
    n = len(joint_symbols)
    return [sp.Add(*joint_symbols[i:j + 1]) for length in range(1, n) for i in range(n - length)
            for j in (i + length,)]


def _leaves(expr, trig, opaque, symbols, seen) -> None:
    """Collect the generators of ``expr``: trig atoms (by angle), opaque non-polynomial
    nodes and plain symbols."""
    if expr in seen:
        return
    seen.add(expr)
    if expr.is_Number:
        return
    if expr.is_Symbol:
        symbols.add(expr)
    elif isinstance(expr, (sp.sin, sp.cos)):
        trig.add(expr.args[0])
    elif expr.is_Add or expr.is_Mul:
        for arg in expr.args:
            _leaves(arg, trig, opaque, symbols, seen)
    elif expr.is_Pow and expr.exp.is_Integer and expr.exp > 0:
        _leaves(expr.base, trig, opaque, symbols, seen)
    else:
        opaque.add(expr)


class _Trigonometric:
    """A polynomial ring over the sines and cosines of a set of angles and the other symbols."""

    def __init__(self, expr, joint_symbols, counter: _Counter):
        trig, opaque, symbols = set(), set(), set()
        _leaves(expr, trig, opaque, symbols, set())
        self.counter = counter
        runs = list(joint_symbols) + _runs(joint_symbols)
        angles = sorted(trig | set(runs), key=sp.default_sort_key)
        others = sorted(symbols | opaque, key=sp.default_sort_key)
        self.angles = angles
        self.generators = [f(a) for a in angles for f in (sp.cos, sp.sin)] + others
        self.ring = PolyRing([sp.Dummy() for _ in self.generators], QQ)
        self.index = {g: k for k, g in enumerate(self.generators)}
        counter.width = len(self.generators)
        self.group = {a: (2 * k, 2 * k + 1) for k, a in enumerate(angles)}
        # Angle sums: (a, b, a + b) with a and b consecutive runs of joints.
        position = {q: i for i, q in enumerate(joint_symbols)}
        run_span = {}
        for run in runs:
            indices = sorted(position[q] for q in sp.Add.make_args(run))
            run_span[(indices[0], indices[-1])] = run
        self.sums = []
        for (i, j), a in sorted(run_span.items()):
            for (k, m), b in sorted(run_span.items()):
                if k == j + 1 and (i, m) in run_span:
                    self.sums.append((self.group[a], self.group[b], self.group[run_span[i, m]]))

    # Expression -> polynomial ------------------------------------------------------------
    def polynomial(self, expr) -> dict:
        """{exponent tuple: Fraction} of ``expr``, expanded."""
        ring, gens, memo = self.ring, self.ring.gens, {}

        def build(node):
            found = memo.get(node)
            if found is not None:
                return found
            if node in self.index:
                result = gens[self.index[node]]
            elif node.is_Number:
                result = ring(QQ.from_sympy(sp.Rational(node) if node.is_Float else node))
            elif node.is_Add:
                result = ring.zero
                for arg in node.args:
                    term = build(arg)
                    self.counter.spend(len(result) + len(term))
                    result = result + term
            elif node.is_Mul:
                result = ring.one
                for arg in node.args:
                    factor = build(arg)
                    self.counter.spend(len(result) * len(factor))
                    result = result * factor
            elif node.is_Pow and node.exp.is_Integer and node.exp > 0:
                base, result = build(node.base), ring.one
                for _ in range(int(node.exp)):
                    self.counter.spend(len(result) * len(base))
                    result = result * base
            else:  # a trig atom of an angle or an opaque node: generators
                result = gens[self.index[node]]
            memo[node] = result
            return result

        return {monomial: Fraction(int(c.numerator), int(c.denominator))
                for monomial, c in build(expr).items()}

    # Rules ------------------------------------------------------------------------------------
    def _eliminate(self, poly: dict, keep: int, drop: int) -> dict:
        """Even powers of generator ``drop`` rewritten through drop^2 = 1 - keep^2."""
        self.counter.spend(len(poly))
        out = {}
        for monomial, coefficient in poly.items():
            power = monomial[drop]
            if power < 2:
                out[monomial] = out.get(monomial, 0) + coefficient
                continue
            half, rest = divmod(power, 2)
            for j in range(half + 1):
                term = list(monomial)
                term[drop], term[keep] = rest, monomial[keep] + 2 * j
                term = tuple(term)
                out[term] = out.get(term, 0) + coefficient * math.comb(half, j) * (-1) ** j
                self.counter.spend(1)
        return {m: c for m, c in out.items() if c != 0}

    def pythagoras(self, poly: dict) -> dict:
        for c, s in self.group.values():
            if not any(m[c] >= 2 or m[s] >= 2 for m in poly):
                continue
            candidates = [poly, self._eliminate(poly, c, s), self._eliminate(poly, s, c)]
            poly = min(candidates, key=len)  # the first of the shortest: the original on a tie
        return poly

    def angle_sums(self, poly: dict) -> dict:
        """C_a C_b - S_a S_b -> C_ab and S_a C_b + C_a S_b -> S_ab where both terms are there."""
        for (ca, sa), (cb, sb), (cab, sab) in self.sums:
            for first, second, partner_first, partner_second, sign, target in (
                    (ca, cb, sa, sb, -1, cab), (sa, cb, ca, sb, 1, sab)):
                self.counter.spend(len(poly))
                for monomial in sorted(poly):
                    if monomial not in poly or monomial[first] < 1 or monomial[second] < 1:
                        continue
                    partner = list(monomial)
                    partner[first] -= 1
                    partner[second] -= 1
                    folded = list(partner)
                    partner[partner_first] += 1
                    partner[partner_second] += 1
                    partner = tuple(partner)
                    coefficient = poly[monomial]
                    if poly.get(partner) != sign * coefficient:
                        continue
                    del poly[monomial], poly[partner]
                    folded[target] += 1
                    folded = tuple(folded)
                    poly[folded] = poly.get(folded, 0) + coefficient
                    if poly[folded] == 0:
                        del poly[folded]
        return poly

    # Polynomial -> expression ------------------------------------------------------------
    def split(self, poly: dict, collect) -> dict:
        """{symbol or None: polynomial}: the coefficient of each symbol of ``collect`` (the
        monomials holding it to the first power, without it) and the rest."""
        groups = {}
        indices = [(p, self.index[p]) for p in collect if p in self.index]
        for monomial, coefficient in poly.items():
            key = next(((p, k) for p, k in indices if monomial[k] == 1), None)
            if key is not None:
                monomial = monomial[:key[1]] + (0,) + monomial[key[1] + 1:]
            groups.setdefault(key and key[0], {})[monomial] = coefficient
        return groups

    def expression(self, poly: dict) -> sp.Expr:
        return sp.Add(*[_number(poly[m]) * sp.Mul(*[self.generators[k] ** e
                                                    for k, e in enumerate(m) if e])
                        for m in sorted(poly)])


def _number(value: Fraction):
    if value.denominator <= SMALL_DENOMINATOR:
        return sp.Rational(value.numerator, value.denominator)
    return sp.Float(float(value))


def simplify_trig(expr, joint_symbols, collect=(), budget: int = SIMPLIFICATION_BUDGET):
    """``expr`` expanded, with S^2 + C^2 = 1 and the angle-sum identities applied.

    Parameters
    ----------
    expr : sympy.Expr
        A polynomial in sines and cosines of the joint angles and in other symbols; any other
        node (``sign(qd1)``, a quotient) is kept whole as one generator.
    joint_symbols : sequence of sympy.Symbol
        The joint angles ``q1 .. qn``, in order (angle sums are formed of consecutive runs).
    collect : sequence of sympy.Symbol
        Symbols the result is linear in and grouped by (the dynamic parameters).
    budget : int
        Term operations allowed.

    Returns
    -------
    sympy.Expr
        The simplified expression, equal to ``expr``.

    Raises
    ------
    BudgetExceeded
        The expansion or the rules would cost more than ``budget`` term operations.
    """
    expr = sp.sympify(expr)
    counter = _Counter(budget)
    space = _Trigonometric(expr, tuple(joint_symbols), counter)
    terms = []
    # Each coefficient on its own: the shortest form of each is what is printed.
    for symbol, poly in space.split(space.polynomial(expr), collect).items():
        for _ in range(MAX_ROUNDS):
            size = len(poly)
            poly = space.angle_sums(space.pythagoras(poly))
            if len(poly) == size:
                break
        coefficient = space.expression(poly)
        terms.append(coefficient if symbol is None else coefficient * symbol)
    return sp.Add(*terms)
