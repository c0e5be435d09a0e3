"""A small intermediate representation of one kernel, and its optimisation.

A :class:`Kernel` is a pure function: named input arrays (each a tuple of symbols at fixed
indices), named output arrays (each a tuple of expressions), a docstring. :func:`optimise`
turns it into straight-line code: the sines and cosines of joint angles become named
intermediates (``c1 = cos(q1)``, ``s23 = sin(q2 + q3)``, as Khalil and Dombre write them), then
one common-subexpression elimination runs over all outputs in a canonical order, so that the
result does not depend on PYTHONHASHSEED or on the machine.
"""

from __future__ import annotations

import contextlib
from dataclasses import dataclass, replace
from functools import cached_property

import sympy as sp
from sympy.calculus.accumulationbounds import AccumBounds
from sympy.concrete.summations import Sum
from sympy.core import function as core_function, operations, sorting
from sympy.core.add import _addsort
from sympy.core.mul import _mulsort
from sympy.core.basic import Basic
from sympy.core.expr import Expr
from sympy.core.function import Derivative, _coeff_isneg
from sympy.core.parameters import distribute
from sympy.core.operations import LatticeOp
from sympy.integrals.integrals import Integral
from sympy.logic import boolalg
from sympy.simplify import cse_main
from sympy.simplify.radsimp import fraction


@dataclass(frozen=True)
class Argument:
    """One flat array argument.

    ``entries`` lists, index by index, the symbol read from (inputs) or the expression written
    to (outputs) that index; input entries that are not symbols (the constant last row of a
    transform) are never read. ``shape`` is the per-state shape the Python API returns;
    ``batched`` says whether the array has one copy per state in a batch; an ``optional``
    input may be given as None, which stands for zeros.
    """

    name: str
    entries: tuple
    shape: tuple
    batched: bool
    doc: str
    optional: bool = False

    @property
    def size(self) -> int:
        return len(self.entries)


@dataclass(frozen=True)
class Kernel:
    """A model to emit. A kernel with a ``failure_error`` may find that a state has no result
    (forward dynamics: M(q) not positive definite): its single-state C function then writes NaN
    and returns nonzero, and a single-state call from Python raises ValueError with that text;
    ``overflow_error`` opens the ValueError it raises instead when the C function succeeded but
    a result is not finite (an intermediate overflowed), which goes on to name the largest
    magnitude of each per-state input. A batch keeps the rows as the kernel wrote them.

    ``alternatives`` are other derivations of the same outputs (kernels of the same name,
    inputs and output shapes, each with its own ``doc``); they are equal as functions, not as
    expressions, and CSE does not find the one in the other. Which is shorter depends on the
    arm and on whether the constants are symbols or numbers (the gravity torques: Newton-Euler
    at rest for symbolic parameters, the derivative of the potential energy once the nominal
    values fold it), so the pipeline emits, for the kernel and for its specialised variant each,
    the derivation with the fewest operations (:func:`cheapest`). ``specialised_derivations``,
    if given, are the derivations the specialised variant is made of instead of the kernel's
    own: the Jacobians with the tool point folded into the angle sums are never the shorter with
    the tool as symbols, and their optimisation is the longer one on a large arm, but once the
    tool is numbers they may be.

    ``left_out``, if set, names the kernel a call runs when it leaves this kernel's optional
    per-state input out (None): the same outputs with that input zero, without the inputs
    they then no longer read (rne without a wrench on the tool needs neither base nor tool),
    so with fewer operations. Where that kernel was emitted, the wrapper calls it; otherwise
    it passes zeros to this one.
    """

    name: str
    doc: str
    inputs: tuple
    outputs: tuple
    failure_error: str = ""
    overflow_error: str = ""
    left_out: str = ""
    alternatives: tuple = ()
    specialised_derivations: tuple = ()

    def __post_init__(self):
        for other in self.alternatives + self.specialised_derivations:
            shapes = [(a.name, a.shape) for a in other.outputs]
            if (other.name != self.name or other.inputs != self.inputs or other.alternatives
                    or other.specialised_derivations
                    or shapes != [(a.name, a.shape) for a in self.outputs]):
                raise ValueError(f"kernel {self.name}: an alternative derivation must have its "
                                 "name, inputs and output shapes, and no alternatives of its own")

    def derivations(self) -> tuple:
        """The kernel itself (its first derivation), then each alternative."""
        return (replace(self, alternatives=(), specialised_derivations=()),) + self.alternatives


@dataclass(frozen=True)
class Straightline:
    """A kernel as straight-line code: reads, named trig values, temporaries, output writes."""

    kernel: Kernel
    reads: tuple        # (symbol, argument name, index)
    trig: tuple         # (symbol, expression) e.g. (c23, cos(q2 + q3))
    temporaries: tuple  # (symbol, expression)
    writes: tuple       # (argument name, index, expression)

    @cached_property
    def operation_count(self) -> int:
        """Floating-point operations (SymPy's count_ops over every assignment, trig included,
        by :func:`count_operations`), counted once: the pipeline compares it and the manifest
        and the C banner print it."""
        expressions = [e for _, e in self.trig] + [e for _, e in self.temporaries]
        expressions += [e for _, _, e in self.writes]
        return count_operations(expressions)


def _has_denominator(term) -> bool:
    """Whether SymPy's ``fraction`` may put ``term``, a factor of a product, in the
    denominator (a negative or undetermined power, a fraction)."""
    if term.is_commutative and (term.is_Pow or isinstance(term, sp.exp)):
        exponent = term.as_base_exp()[1]
        return not exponent.is_positive and (exponent.is_negative or exponent.is_Mul)
    return term.is_Rational and not term.is_Integer


def count_operations(expressions) -> int:
    """``sum(sympy.count_ops(e) for e in expressions)``: the same number, in DAG time.

    count_ops walks the tree and builds new expressions on its way: the negation of every
    negative term and of every product with a negative number, and each product's numerator
    and denominator (``fraction``); on the kernels of a numeric seven-joint arm that takes
    half a minute. Here its rules are followed node by node without building anything, except
    for a product with a denominator or with a second number (``Mul(-1, 2, x + y)``, which
    SymPy builds when it does not distribute), which goes through SymPy's own operations as
    there. What count_ops records for a node depends on the node alone (it adds up what it
    records while walking), so it is memoised over the call, by identity (see
    :func:`memoised_sympy`).
    """
    memo = {}

    def count(a):
        """Operations count_ops records for ``a`` taken from its stack, and below it."""
        entry = memo.get(id(a))
        if entry is None:
            entry = memo[id(a)] = (a, _taken(a))
        return entry[1]

    def _taken(a):
        if a.is_Rational:
            return (a.p < 0) + (a.q != 1) if a is not sp.S.One else 0
        if a.is_Mul:
            if not _coeff_isneg(a):
                return _product(a.args, lambda: a, pushed=False)
            first = a.args[0]
            if first is sp.S.NegativeOne:  # count_ops: a.as_two_terms()[1]
                return 1 + _product(a.args[1:], lambda: a.as_two_terms()[1], pushed=False)
            return 1 + _product((-first,) + a.args[1:], lambda: -a, pushed=False)
        if a.is_Add:
            total, negatives = len(a.args) - 1, 0
            for term in a.args:
                if _coeff_isneg(term):
                    negatives += 1
                    total += _negation(term)
                else:
                    total += count(term)
            return total + (negatives == len(a.args))
        return _rest(a)

    def _negation(term):
        """count(-term), for a term whose leading number is negative."""
        if term.is_Number:
            return count(-term)
        first = term.args[0]
        factors = term.args[1:] if first is sp.S.NegativeOne else (-first,) + term.args[1:]
        return _product(factors, lambda: -term, pushed=True)

    def _product(terms, build, pushed):
        """What count_ops records, from its ``fraction`` on, for the product of ``terms``
        (leading number not negative; ``build()`` makes it): taken from the stack if
        ``pushed``, else where a negation left it."""
        if any(map(_has_denominator, terms)) or any(t.is_Number for t in terms[1:]):
            node = build()
            if pushed:
                return count(node)
            numerator, denominator = fraction(node)
            if numerator.is_Integer:
                return 1 + (1 if numerator < 0 else 0) + count(denominator)
            if denominator is not sp.S.One:
                return (0 if denominator.is_Integer else count(denominator)) + 1 + count(numerator)
            return _rest(node)
        if len(terms) == 1:
            return count(terms[0]) if pushed else _rest(terms[0])
        return len(terms) - 1 + sum(map(count, terms))

    def _rest(a):
        """count_ops' rules after those for a number, a product and a sum."""
        if a.is_Pow and a.exp is sp.S.NegativeOne:
            return 1 + count(a.base)
        if a is sp.S.Exp1:
            return 1
        if a.is_Pow and a.base is sp.S.Exp1:
            return 1 + count(a.exp)
        total = 0
        if a.is_Mul or isinstance(a, LatticeOp):
            total += len(a.args) - 1
        elif a.args and (a.is_Pow or a.is_Function or isinstance(a, (Derivative, Integral, Sum))):
            total += 1
        if not a.is_Symbol:
            total += sum(map(count, a.args))
        return total

    total = 0
    for expression in map(sp.sympify, expressions):
        if isinstance(expression, Expr) and not expression.is_Relational:
            total += count(expression)
        else:
            total += sp.count_ops(expression)
    return total


def trig_name(function, argument, joint_index: dict, wide: bool):
    """``c1``, ``s23``: the textbook name of sin/cos of a sum of joint variables, or None when
    the argument is not a plain sum of joint variables (then a numbered name is used)."""
    terms = sp.Add.make_args(argument)
    indices = []
    for term in terms:
        if term not in joint_index:
            return None
        indices.append(joint_index[term])
    indices.sort()
    letter = "c" if function is sp.cos else "s"
    return letter + ("_".join(map(str, indices)) if wide else "".join(map(str, indices)))


def _trig_atoms(expressions) -> set:
    """The sin and cos nodes of ``expressions`` (as ``atoms(sin, cos)``), visiting a shared
    subexpression once: ``atoms`` walks the tree, which grows exponentially with the depth of
    shared subexpressions (the composed inverse kinematics)."""
    found, seen, stack = set(), set(), list(expressions)
    while stack:  # seen by identity: every node is alive, held by ``expressions``
        e = stack.pop()
        if id(e) in seen:
            continue
        seen.add(id(e))
        if isinstance(e, (sp.sin, sp.cos)):
            found.add(e)
        stack.extend(e.args)
    return found


def _nothing_to_combine(cls, args):
    """The arguments of ``cls(*args)`` (``cls`` Add or Mul) as its ``flatten`` returns them,
    where that is only ``args`` in the canonical order; else None (``flatten`` has something
    to do).

    ``flatten`` combines like terms (the same term with other coefficients), powers of one
    base, numbers and numeric powers, splices nested sums or products, distributes a number
    over a sum of two arguments, builds each power of a product again (``Pow(base, exp)``,
    which evaluates an unevaluated one), and sorts the rest (``Basic.compare``), the number
    first. When no two arguments share a term (a base), none but a leading one is a number,
    none is of ``cls`` nor a numeric power nor an order term nor infinite nor an interval
    (``AccumBounds``), each power of a product has a number or a symbol for exponent and is
    what ``Pow`` makes of its base and exponent, each term of a sum is what ``Add.flatten``
    puts back (:func:`_term_kept`), and the pair (number, sum) is not what results, there is
    nothing to combine: ``flatten`` returns ``args`` in that order, and so does this, at the
    cost of the sort and the checks. Where the answer is None, only ``flatten`` knows; None is
    always safe."""
    if len(args) < 2 or not all(isinstance(a, Expr) for a in args):
        return None  # a Python number (sympified by the constructor), a relational
    number = args[0] if args[0].is_Number else None
    rest = list(args[1:]) if number is not None else list(args)
    if number is not None and (not number.is_finite or number.is_zero or number is sp.S.One):
        return None  # 0 * x, 0 + x, 1 * x: the number goes (or all does); oo, nan
    seen = set()
    mul = cls is sp.Mul
    for a in rest:
        if (a.is_Atom and not a.is_Symbol) or a.__class__ is cls or a.is_Order \
                or not a.is_commutative or isinstance(a, AccumBounds):
            return None  # a number, I, oo, pi: the constructor folds or places it
        if a.is_Pow and a.base.is_Number:
            return None
        # The part a like term or power would share: a product's term without its number, a
        # power's base (x and x**2 combine in a product).
        if mul:
            key, exponent = a.as_base_exp()
            if (a.is_Pow or exponent is not sp.S.One) and not (
                    a.is_Pow and exponent.is_Atom and sp.Pow(key, exponent) == a):
                return None  # exp(x), x**(y + z), an unevaluated power: flatten decides
        else:
            coefficient, key = a.as_coeff_Mul()
            if not (key is a if coefficient is sp.S.One else _term_kept(a, coefficient, key)):
                return None  # a term flatten rebuilds otherwise (1*x, 2*(x*y), 0*x)
        if key in seen or (mul and key.is_Number):
            return None
        seen.add(key)
    if mul and number is not None and len(rest) == 1 and rest[0].is_Add:
        return None  # 2 * (x + y) is distributed (or not, per sympy's ``distribute``)
    (_mulsort if mul else _addsort)(rest)
    return ([number] if number is not None else []) + rest


def _term_kept(term, coefficient, rest) -> bool:
    """Whether ``Add.flatten`` puts the product ``term`` (``coefficient * rest``, a number
    other than 1 times the rest, as ``as_coeff_Mul`` splits it) back as it is: it joins the
    number to a product's arguments (``term`` itself where that product has two or more), to a
    sum unevaluated, and builds ``Mul(coefficient, rest)`` of anything else."""
    if coefficient.is_zero or not coefficient.is_finite:
        return False
    if rest.is_Mul:
        return len(term.args) > 2  # not a product nested in a product
    return rest.is_Add or _nothing_to_combine(sp.Mul, (coefficient, rest)) is not None


def _canonical_rebuild(cls, new):
    """``cls(*new)`` for a sum or product (``cls`` Add or Mul) where its ``flatten`` has
    nothing to combine (:func:`_nothing_to_combine`), built without SymPy's cache and
    ``flatten``; else None (the caller calls the constructor). Rebuilding the nodes of a tree
    with some leaves replaced, as naming the sines and cosines does, was spent mostly in
    ``flatten``."""
    ordered_args = _nothing_to_combine(cls, new)
    if ordered_args is None:
        return None
    return cls._exec_constructor_postprocessors(cls._from_args(ordered_args, True))


@contextlib.contextmanager
def direct_flatten():
    """``Add.flatten`` and ``Mul.flatten`` return the arguments in the canonical order at once
    where there is nothing to combine (:func:`_nothing_to_combine`), as ``flatten`` itself
    would after its walk, and run as SymPy's otherwise. The constructor around them (SymPy's
    cache, the removal of 0 or 1, the postprocessors) is unchanged, so every sum and product
    is the same expression; only the time changes. Rebuilding an expression with some
    arguments replaced, as the CSE does for every node it keeps, builds mostly such sums and
    products: under cProfile, ``Mul.flatten`` and ``Add.flatten`` took 6.6 s of a KR 16-2's
    24 s before this."""
    originals = {cls: cls.__dict__.get("flatten") for cls in (sp.Add, sp.Mul)}
    if not all(isinstance(original, classmethod) for original in originals.values()):
        yield  # another SymPy: nothing to patch
        return

    def direct(cls, original):
        function = original.__func__

        def flatten(klass, seq):
            if klass is cls:
                ordered_args = _nothing_to_combine(cls, seq)
                if ordered_args is not None:
                    return ordered_args, [], None
            return function(klass, seq)

        flatten.__doc__ = function.__doc__
        return classmethod(flatten)

    with _replaced([(cls, "flatten", direct(cls, original))
                    for cls, original in originals.items()]):
        yield


def shared_replacer(mapping: dict, shared: dict | None = None, private=frozenset()):
    """A function ``f`` with ``f(e) == e.xreplace(mapping)`` that visits each node once over
    all the expressions it is given: ``xreplace`` walks the tree, which repeats a
    subexpression shared between entries (or within one) at every use, and rebuilds each copy.
    The result is built by the same constructors in the same order, so it is the same
    expression (for finite expressions: a product with a zero factor is zero at once). Nodes
    are remembered by identity (see :func:`memoised_sympy`), the keys of ``mapping`` are
    found by value.

    ``shared``, if given, is a memo of the same kind kept by the caller across replacers whose
    mappings agree but on the keys in ``private``: the results of nodes with no key of
    ``private`` below them are taken from it and kept in it (:func:`name_trig`)."""
    done = {}  # id -> (node, result, whether no key of ``private`` is below it)

    def visit(expr):
        entry = done.get(id(expr))
        if entry is None:
            if shared is not None and id(expr) in shared:
                entry = done[id(expr)] = (expr, shared[id(expr)][1], True)
                return entry[1]
            result = mapping.get(expr)
            common = not private or expr not in private
            if result is None:
                args = expr.args
                if args:
                    new = tuple(visit(a) for a in args)
                    common = all(done[id(a)][2] for a in args)
                    if expr.is_Mul and any(a is sp.S.Zero for a in new):
                        # What Mul makes of a zero factor when no factor is infinite, without
                        # asking each whether it is (a query through the whole expression).
                        result = sp.S.Zero
                    elif new == args:
                        result = expr
                    else:
                        result = None
                        if expr.__class__ is sp.Add or expr.__class__ is sp.Mul:
                            result = _canonical_rebuild(expr.__class__, new)
                        if result is None:
                            result = expr.func(*new)
                else:
                    result = expr
            entry = done[id(expr)] = (expr, result, common)
            if common and shared is not None:
                shared[id(expr)] = (expr, result)
        return entry[1]

    return visit


#: While :func:`shared_trig_names` is active: {joint symbols: {id(node): (node, node with
#: its sin and cos named)}} for the nodes under which every sin and cos has a textbook name.
_TRIG_NAMED = None


@contextlib.contextmanager
def shared_trig_names():
    """Let :func:`name_trig` remember, over every kernel it names while the context lasts, the
    nodes it rebuilt: the kernels of a robot share most of their subexpressions (the
    kinematics under the Jacobians, M under the forward dynamics, each derivation of a kernel
    and its alternatives), and each rebuilt them anew. Only nodes under which every sin and
    cos gets a textbook name (``c23``, which depends on the angle alone) are shared; a
    numbered one (``c_0``) is numbered kernel by kernel. The same expressions result, built
    once; and the CSE of each kernel then meets the same objects, which the memos of
    :func:`memoised_sympy` know already."""
    global _TRIG_NAMED
    if _TRIG_NAMED is not None:  # already active: keep its memo
        yield
        return
    _TRIG_NAMED = {}
    try:
        yield
    finally:
        _TRIG_NAMED = None


def name_trig(expressions, joint_symbols):
    """Replace every sin/cos in ``expressions`` by a named symbol; return (expressions, table)."""
    joint_index = {q: i + 1 for i, q in enumerate(joint_symbols)}
    wide = len(joint_symbols) >= 10
    atoms = _trig_atoms(expressions)
    table, mapping, numbered = [], {}, set()
    for atom in sorted(atoms, key=lambda a: (sp.count_ops(a.args[0]), sp.default_sort_key(a))):
        name = trig_name(atom.func, atom.args[0], joint_index, wide)
        if name is None:
            name = f"{'c' if atom.func is sp.cos else 's'}_{len(numbered)}"
            numbered.add(atom)
        symbol = sp.Symbol(name, real=True)
        mapping[atom] = symbol
        table.append((symbol, atom))
    shared = None if _TRIG_NAMED is None else _TRIG_NAMED.setdefault(tuple(joint_symbols), {})
    replaced = list(map(shared_replacer(mapping, shared, numbered), expressions))
    return replaced, tuple(table)


#: The modules whose ``ordered`` :func:`memoised_ordering` replaces: SymPy's CSE (the canonical
#: order of sums and products), the constructors of And and Or (their arguments' order) and of
#: functions (the order of the numbers of arguments a function takes: each Heaviside built
#: again ordered its (1, 2), the ints sympified for their sort keys each time).
_ORDERING_MODULES = (cse_main, operations, boolalg, core_function)


_ABSENT = object()


@contextlib.contextmanager
def _replaced(replacements):
    """Set each ``(owner, name, value)`` while the context lasts; on leaving, error or not,
    put back what each owner had (an attribute it did not have of its own is removed again,
    so that it inherits as before)."""
    originals = [(owner, name, owner.__dict__.get(name, _ABSENT))
                 for owner, name, _ in replacements]
    for owner, name, value in replacements:
        setattr(owner, name, value)
    try:
        yield
    finally:
        for owner, name, original in reversed(originals):
            if original is _ABSENT:
                delattr(owner, name)
            else:
                setattr(owner, name, original)


@contextlib.contextmanager
def memoised_ordering():
    """Make SymPy's canonical ordering of arguments cost what the DAG costs, not the tree.

    ``cse(order="canonical")`` orders the arguments of every sum and product, and And orders
    its conditions, with ``sympy.core.sorting.ordered``: by node count (``_node_count``), ties
    broken by ``default_sort_key``. Both walk the tree, which is exponential in the depth of
    shared subexpressions (the composed inverse kinematics: 45 million tree nodes over 700
    distinct ones): the node count recurses at each use, and ``ordered`` groups the tied
    arguments in a dict keyed by their sort keys, nested tuples as large as the tree, hashed
    anew each time (a SymPy Float's hash is computed from its mpf value).

    Here the node count and the key are memoised, and ``ordered`` (called with its default
    keys) is the stable sort on the key (node count, sort key), the order ``ordered`` defines: it
    sorts by node count, then sorts each tie by sort key, and leaves arguments of equal keys in
    their given order. Tuples compare element by element and stop at the first difference, so
    a sort key is rarely walked far. The order, hence the output, is the same; only the time
    changes. Entered again while it is active (``optimise`` inside ``generate``), it keeps the
    memo it already has.
    """
    if not hasattr(sorting, "_node_count") or not all(
            hasattr(module, "ordered") for module in _ORDERING_MODULES):
        yield  # another SymPy: nothing to patch
        return
    if getattr(cse_main.ordered, "memoised", False):  # already active: keep its memo
        yield
        return
    counts = {}

    def node_count(e):
        entry = counts.get(id(e))
        if entry is None:
            entry = counts[id(e)] = (e, 0.5 if e.is_Float else 1 + sum(map(node_count, e.args)))
        return entry[1]

    canonical_keys, int_keys = {}, {}

    def canonical_key(e):
        if not isinstance(e, Basic):
            if e.__class__ is int:  # by value (an int's id is not its own); True is not 1
                key = int_keys.get(e)
                if key is None:
                    key = int_keys[e] = (sorting._nodes(e), sorting.default_sort_key(e))
                return key
            return (sorting._nodes(e), sorting.default_sort_key(e))
        entry = canonical_keys.get(id(e))
        if entry is None:
            entry = canonical_keys[id(e)] = (e, (sorting._nodes(e), sorting.default_sort_key(e)))
        return entry[1]

    def ordered(seq, keys=None, default=True, warn=False):
        if keys is not None or not default or warn:
            return sorting.ordered(seq, keys, default, warn)
        return iter(sorted(seq, key=canonical_key))

    ordered.memoised = True
    with _replaced([(sorting, "_node_count", node_count)]
                   + [(module, "ordered", ordered) for module in _ORDERING_MODULES]):
        yield


@contextlib.contextmanager
def memoised_free_symbols():
    """Memoise ``Basic.free_symbols`` while the generator runs.

    SymPy's assumptions (asked when a relational or a sum is built, as in the conditions of the
    inverse kinematics once numbers are substituted) collect the free symbols of whole
    expressions, a walk of the tree at every use of a shared subexpression: with a numeric
    twist, 45 million calls and 170 s to specialise the UR5's ikine. The set is a pure function
    of the expression, each call gets its own copy (callers may change it), and subclasses that
    define their own (Symbol, Derivative, ...) keep them: only the time changes.
    """
    original = Basic.__dict__.get("free_symbols")
    if not isinstance(original, property):  # another SymPy: nothing to memoise
        yield
        return
    memo, basic_rule = {}, {}

    def takes_basic_rule(cls) -> bool:
        # Found in the classes' dicts (the metaclass of functions has a free_symbols of its
        # own, which ``cls.free_symbols`` would find first).
        found = basic_rule.get(cls)
        if found is None:
            owner = next(c for c in cls.__mro__ if "free_symbols" in c.__dict__)
            found = basic_rule[cls] = owner is Basic
        return found

    def frozen(e):
        """The free symbols of ``e``: for a class that takes Basic's rule (the union over the
        arguments), memoised as a frozenset, so that the union over a node's arguments reads
        theirs without copying them; else the set of the class's own rule."""
        if not takes_basic_rule(e.__class__):
            return e.free_symbols
        entry = memo.get(id(e))
        if entry is None:
            entry = memo[id(e)] = (e, frozenset().union(*map(frozen, e.args)))
        return entry[1]

    memoised = property(lambda self: set(frozen(self)), doc=original.__doc__)
    with _replaced([(Basic, "free_symbols", memoised)]):
        yield


@contextlib.contextmanager
def memoised_is_number():
    """Memoise ``Expr.is_number`` (whether every argument is a number, a walk of the whole
    expression at each call) while the generator runs: SymPy's ordering of the terms of a sum
    asks it of every factor of every term, and the C printer of every node it prints. The
    answer is a pure function of the expression; classes with their own rule (numbers,
    symbols, ...) keep it: only the time changes."""
    original = Expr.__dict__.get("is_number")
    if not isinstance(original, property):  # another SymPy: nothing to memoise
        yield
        return
    memo = {}

    def is_number(self):
        entry = memo.get(id(self))
        if entry is None:
            entry = memo[id(self)] = (self, original.fget(self))
        return entry[1]

    with _replaced([(Expr, "is_number", property(is_number, doc=original.__doc__))]):
        yield


@contextlib.contextmanager
def shared_finite_sets():
    """``FiniteSet`` of Python ints made once per tuple of ints while the generator runs: SymPy
    builds one for the ``nargs`` of every function it creates (each Heaviside of the friction
    terms built again, FiniteSet(1, 2): its elements sympified and sorted by their infimum,
    a few percent of a generation). The set is immutable, so the instances of a function
    share one equal set; any other FiniteSet is built as SymPy builds it."""
    from sympy.sets.sets import FiniteSet

    original = FiniteSet.__dict__.get("__new__")
    if not isinstance(original, staticmethod):  # another SymPy: nothing to share
        yield
        return
    build, made = original.__func__, {}

    def finite_set(cls, *args, **kwargs):
        if cls is not FiniteSet or kwargs or not all(a.__class__ is int for a in args):
            return build(cls, *args, **kwargs)
        found = made.get(args)
        if found is None:
            found = made[args] = build(cls, *args)
        return found

    with _replaced([(FiniteSet, "__new__", staticmethod(finite_set))]):
        yield


@contextlib.contextmanager
def memoised_derivatives():
    """Memoise ``expr.diff(x)`` by one symbol while the generator runs.

    SymPy's ``Derivative`` evaluates ``d/dx`` of a node by its ``_eval_derivative``, which
    differentiates the arguments by calling ``diff`` on each, then walks the whole result
    (``replace``) to make any unevaluated ``Derivative`` in it canonical: at every level of
    the recursion, so a derivative costs the tree times its depth, and a subexpression shared
    by the entries of M(q) is differentiated again at each use. Here ``(expr, x)`` is looked
    up first; on a miss the value is the one SymPy computes for a single symbol: zero when
    ``x`` is not a free symbol, else ``_eval_derivative_n_times(x, 1)``, whose result SymPy's
    walk returns unchanged when it holds no ``Derivative`` (checked over the DAG). Any other
    call (several variables, options, a result holding a ``Derivative``) goes to SymPy as it
    is. Only the time changes.
    """
    original = Expr.__dict__.get("diff")
    if original is None:  # another SymPy: nothing to memoise
        yield
        return
    memo, holds = {}, {}

    def holds_derivative(e):
        entry = holds.get(id(e))
        if entry is None:
            found = isinstance(e, Derivative) or any(map(holds_derivative, e.args))
            entry = holds[id(e)] = (e, found)
        return entry[1]

    def single_symbol(symbols):
        """x for ``diff(x)`` or ``diff((x, 1))`` (as a product differentiates its factors),
        0 for ``diff((x, 0))``, None for any other call."""
        if len(symbols) != 1:
            return None
        x = symbols[0]
        if isinstance(x, tuple) and len(x) == 2 and x[1] in (0, 1):
            x = x[0] if x[1] == 1 else 0
        return x if x == 0 or isinstance(x, sp.Symbol) else None

    def product_rule(product, x):
        """What ``Mul._eval_derivative_n_times(x, 1)`` returns, the sum over the factors of
        the product with that factor differentiated, without building the products of a
        factor whose derivative is zero: SymPy builds each, and a product with a zero
        coefficient asks every other factor whether it is finite (a query through the whole
        factor, built anew in each derivative). Zero, as SymPy makes it of finite factors."""
        args = product.args
        terms = []
        for i, factor in enumerate(args):
            d = factor.diff(x)
            if d is not sp.S.Zero:
                terms.append(sp.Mul(*args[:i], d, *args[i + 1:]))
        return sp.Add(*terms)

    def diff(self, *symbols, **assumptions):
        x = single_symbol(symbols)
        if assumptions or x is None or isinstance(self, Derivative):
            return original(self, *symbols, **assumptions)
        if x == 0:  # the zeroth derivative
            return self
        key = (id(self), x)
        entry = memo.get(key)
        if entry is None:
            if x not in self.free_symbols:
                found = sp.S.Zero
            else:
                found = (product_rule(self, x) if self.is_Mul and self.is_commutative
                         else self._eval_derivative_n_times(x, sp.S.One))
                if found is None or holds_derivative(found):
                    found = original(self, x)
            entry = memo[key] = (self, found)
        return entry[1]

    diff.__doc__ = original.__doc__
    with _replaced([(Expr, "diff", diff)]):
        yield


@contextlib.contextmanager
def memoised_term_order():
    """Memoise SymPy's default order of terms and sort keys while the generator runs:
    ``Expr.as_ordered_terms()`` and ``sort_key()`` (of ``Expr`` and ``Basic``, default order).

    The printers order the terms of every sum they print (the scalar C, the four-state C and
    the LaTeX print the same sums), and the canonical ordering of the CSE sorts the arguments
    of every sum and product by their sort keys, which recurse through the whole tree below
    them (SymPy's own cache holds the last thousand). Both are pure functions of the
    expression; each caller of ``as_ordered_terms`` gets its own list, and a sort key is a
    tuple. Subclasses that define their own sort key (symbols, numbers) keep it. Only the time
    changes.
    """
    original_terms = Expr.__dict__.get("as_ordered_terms")
    original_keys = {cls: cls.__dict__.get("sort_key") for cls in (Expr, Basic)}
    if original_terms is None or None in original_keys.values():  # another SymPy
        yield
        return
    terms_memo = {}

    def as_ordered_terms(self, order=None, data=False):
        if order is not None or data:
            return original_terms(self, order, data)
        entry = terms_memo.get(id(self))
        if entry is None:
            entry = terms_memo[id(self)] = (self, tuple(original_terms(self)))
        return list(entry[1])

    def memoised_key(original):
        memo = {}
        # SymPy's own cache (cacheit) around it is skipped on a miss: it looks the expression
        # up by value, which compares an equal copy (a node built again) to its leaves.
        compute = getattr(original, "__wrapped__", original)

        def sort_key(self, order=None):
            if order is not None:
                return original(self, order)
            entry = memo.get(id(self))
            if entry is None:
                entry = memo[id(self)] = (self, compute(self))
            return entry[1]

        sort_key.__doc__ = original.__doc__
        return sort_key

    as_ordered_terms.__doc__ = original_terms.__doc__
    with _replaced([(Expr, "as_ordered_terms", as_ordered_terms)]
                   + [(cls, "sort_key", memoised_key(original))
                      for cls, original in original_keys.items()]):
        yield


#: The facts of a Float that SymPy's constructors ask (``Mul.flatten``: is the coefficient
#: zero; sums and ``as_coeff_mul``: is a coefficient negative) and that Float does not fix for
#: the class (it does finite, infinite, real), each decided by Float's own rule for it.
_FLOAT_FACTS = ("zero", "negative", "positive", "extended_negative", "extended_positive")


@contextlib.contextmanager
def direct_float_facts():
    """Answer the questions SymPy's constructors ask of a Float by Float's own rules.

    Every product with a Float coefficient makes a new Float (the product of the coefficients),
    and asks whether it is zero; every sum and ``as_coeff_mul`` asks whether a coefficient is
    negative. SymPy's assumption system answers a first question on an object by copying its
    default facts and deducing all the others (``_ask``): these questions on numbers took 84 s
    of the 471 s a seven-joint arm with numeric twists took. Float decides each of
    :data:`_FLOAT_FACTS` by a rule of its own (``_eval_is_zero``: its mpf is zero, ...),
    which is what ``_ask`` returns for it; here the property calls the rule. Only the time
    changes.
    """
    names = [f"is_{fact}" for fact in _FLOAT_FACTS]
    if any(name in sp.Float.__dict__ or not hasattr(sp.Float, f"_eval_{name}") for name in names):
        yield  # another SymPy: nothing to patch
        return
    with _replaced([(sp.Float, name, property(getattr(sp.Float, f"_eval_{name}")))
                    for name in names]):
        yield


@contextlib.contextmanager
def direct_number_methods():
    """Three methods of SymPy's numbers answered without the detour SymPy takes, the same
    values: ``complex()`` of a Float or an Integer, and a Float's hash and equality.

    ``as_ordered_terms`` (the printers and the canonical sort keys of the CSE order every
    sum) takes ``complex()`` of every term's coefficient; SymPy's ``Expr.__complex__``
    evaluates the number again (``evalf``, a new Float), splits it into real and imaginary
    parts, and converts each: 5% of a KR 16-2's generation. For a Float, evalf keeps its mpf
    and rounds it once to 53 bits, as ``float()`` does, and the imaginary part is 0.0:
    ``complex(float(x))`` is the same number, the sign of a zero included. An Integer of at
    most 2**53 in magnitude is a double exactly. (A Rational p/q keeps SymPy's method: evalf
    rounds it to 57 bits, then to 53, which can differ from the nearest double by one unit.)
    A Float hashes by ``float(self)`` (a rounding of its mpf) at every dictionary lookup,
    which the CSE and SymPy's cache do many times per number: the value is kept in the slot
    ``Basic`` keeps its own hash in (``_mhash``; a Float's value never changes). A Float
    compares with a Float through ``Basic.__eq__``, which compares their
    ``_hashable_content()``, (mpf, precision), after checks that hold for two Floats: here
    the two pairs are compared directly."""
    methods = [(sp.Float, "__hash__"), (sp.Float, "__eq__")]
    if (any(name not in cls.__dict__ for cls, name in methods)
            or "__complex__" not in Expr.__dict__
            or any("__complex__" in cls.__dict__ for cls in (sp.Float, sp.Integer))
            or "_mhash" not in Basic.__slots__):
        yield  # another SymPy: nothing to patch
        return
    float_hash, float_eq = sp.Float.__dict__["__hash__"], sp.Float.__dict__["__eq__"]
    expr_complex = Expr.__dict__["__complex__"]
    Float, exact = sp.Float, 2 ** 53

    def float_complex(self):
        return complex(float(self))

    def integer_complex(self):
        p = self.p
        return complex(float(p)) if -exact <= p <= exact else expr_complex(self)

    def __hash__(self):
        value = self._mhash
        if value is None:
            value = self._mhash = float_hash(self)
        return value

    def __eq__(self, other):
        if type(other) is Float:
            return self._mpf_ == other._mpf_ and self._prec == other._prec
        return float_eq(self, other)

    float_complex.__doc__ = integer_complex.__doc__ = expr_complex.__doc__
    __hash__.__doc__, __eq__.__doc__ = float_hash.__doc__, float_eq.__doc__
    with _replaced([(sp.Float, "__complex__", float_complex),
                    (sp.Integer, "__complex__", integer_complex),
                    (sp.Float, "__hash__", __hash__), (sp.Float, "__eq__", __eq__)]):
        yield


@contextlib.contextmanager
def class_iterable():
    """SymPy's ``iterable(item)`` decided once per class for the CSE's SymPy nodes.

    The CSE asks it of every node it visits, in each of its three walks; for a SymPy
    expression it looks for an ``_iterable`` attribute, then calls ``iter`` and catches the
    TypeError: a few percent of a generation. What it answers for an object of a class whose
    instances have no ``__dict__`` (no ``_iterable`` of their own) depends on the class alone:
    ``iter`` looks up ``__iter__`` on the type, as does the test on the excluded types. So for
    such a SymPy object, with the default exclusions, the answer is found once per class; any
    other item takes SymPy's ``iterable``. Only the time changes."""
    original = cse_main.__dict__.get("iterable")
    if original is None or original.__defaults__ is None:
        yield  # another SymPy: nothing to patch
        return
    default_exclude, = original.__defaults__
    answers = {}

    def iterable(i, exclude=default_exclude):
        cls = i.__class__
        if exclude is not default_exclude or not isinstance(i, Basic) or cls.__dictoffset__:
            return original(i, exclude)
        answer = answers.get(cls)
        if answer is None:
            answer = answers[cls] = original(i)
        return answer

    iterable.__doc__ = original.__doc__
    with _replaced([(cse_main, "iterable", iterable)]):
        yield


@contextlib.contextmanager
def class_precedence():
    """SymPy's ``precedence(item)`` with its lookup done once per class.

    The printers ask the precedence of every node they print, some twice (a sum of its terms,
    ``parenthesize`` of its argument); each call asks the item for a ``precedence`` attribute,
    then walks its class's MRO for the first class name with a rule, a function (numbers,
    products: by sign) or a value: about a sixth of the time the C printer takes. Which rule that
    walk finds depends on the class alone, unless an instance has a ``precedence`` of its
    own; so for a class whose instances have no ``__dict__`` (SymPy's numbers, symbols, sums,
    products, powers) the rule is found once, and the rule itself decides each item, once per
    SymPy object (a rule is a function of the item: a product's of its sign, which walks its
    arguments). Any other item (a function application, a class, a non-SymPy object) takes
    SymPy's ``precedence``. The modules of the printers the generator uses, and SymPy's own
    precedence module (whose ``precedence_traditional`` calls it), see this function while
    the context lasts. Only the time changes."""
    from sympy.printing import c, codeprinter, latex, str as str_printer
    from sympy.printing import precedence as module

    if not hasattr(module, "PRECEDENCE_FUNCTIONS") or not hasattr(module, "PRECEDENCE_VALUES"):
        yield  # another SymPy: nothing to patch
        return
    original = module.precedence
    users = [m for m in (module, str_printer, codeprinter, c, latex)
             if m.__dict__.get("precedence") is original]
    functions, values, atom = (module.PRECEDENCE_FUNCTIONS, module.PRECEDENCE_VALUES,
                               module.PRECEDENCE["Atom"])
    rules, answers = {}, {}

    def remembered(rule):
        """``rule`` (a product's: by its sign) decided once per expression object: the
        printers ask it of a product at each level that parenthesises it."""
        def decided(item):
            entry = answers.get(id(item))
            if entry is None:
                entry = answers[id(item)] = (item, rule(item))
            return entry[1]
        return decided

    def rule_of(cls):
        if cls.__dictoffset__ != 0 or issubclass(cls, type):
            return original  # an instance may hold its own precedence, or it is a class
        if hasattr(cls, "precedence"):
            return original  # SymPy asks the item: the same answer, by SymPy
        for base in cls.__mro__:
            if base.__name__ in functions:
                rule = functions[base.__name__]
                return remembered(rule) if issubclass(cls, Basic) else rule
            if base.__name__ in values:
                value = values[base.__name__]
                return lambda item: value
        return lambda item: atom

    def precedence(item):
        rule = rules.get(type(item))
        if rule is None:
            rule = rules[type(item)] = rule_of(type(item))
        return rule(item)

    precedence.__doc__ = original.__doc__
    with _replaced([(m, "precedence", precedence) for m in users]):
        yield


@contextlib.contextmanager
def memoised_minus_sign():
    """Memoise ``could_extract_minus_sign()`` of sums and products while the generator runs.

    The CSE asks it of every distinct subexpression (``opt_cse``: a negated sum is a
    candidate common subexpression); a sum answers by asking each of its terms, a product by
    building its own negation to compare with itself, and a sum with as many negative terms as
    positive ones by building its negation and both sort keys. Every kernel's CSE asks again
    of the subexpressions the kernels share. It is a pure function of the expression. Only the
    time changes."""
    originals = {cls: cls.__dict__.get("could_extract_minus_sign") for cls in (sp.Add, sp.Mul)}
    if None in originals.values():  # another SymPy: nothing to memoise
        yield
        return
    memo = {}

    def memoised(original):
        def could_extract_minus_sign(self):
            entry = memo.get(id(self))
            if entry is None:
                entry = memo[id(self)] = (self, original(self))
            return entry[1]

        could_extract_minus_sign.__doc__ = original.__doc__
        return could_extract_minus_sign

    with _replaced([(cls, "could_extract_minus_sign", memoised(original))
                    for cls, original in originals.items()]):
        yield


@contextlib.contextmanager
def memoised_sympy():
    """The generator's SymPy walks memoised (:func:`memoised_ordering`,
    :func:`memoised_free_symbols`, :func:`memoised_derivatives`, :func:`memoised_term_order`,
    :func:`memoised_minus_sign`), a Float's facts decided directly (:func:`direct_float_facts`),
    the complex value of Floats and Integers and a Float's hash and equality computed directly
    (:func:`direct_number_methods`), the printers' precedence rule and the CSE's ``iterable``
    found once per class (:func:`class_precedence`, :func:`class_iterable`), ``is_number``
    memoised (:func:`memoised_is_number`), one ``FiniteSet`` per tuple of ints (the numbers of
    arguments of a function, :func:`shared_finite_sets`), and the nodes :func:`name_trig`
    rebuilds shared between kernels (:func:`shared_trig_names`), and every sum and product
    built without ``flatten``'s walk where it has nothing to combine (:func:`direct_flatten`;
    those :func:`name_trig` rebuilds also without SymPy's cache, :func:`_canonical_rebuild`):
    the same results, in DAG rather than tree time, each computed once. The patches are
    process-wide while the context lasts (``generate`` runs in it), and undone on leaving
    it, error or not (:func:`_replaced`).

    Every memo is keyed by the expression object (its ``id``, the object held beside its value
    so that the id stays its own), not by its value: SymPy expressions compare by value, and
    a lookup that meets an equal copy (a node built again once SymPy's cache of the last
    thousand has dropped the first) compares the two down to their leaves, at every lookup.
    With the numbers of a description substituted, that was three quarters of the CSE of the
    regressor. A copy gets its own entry, with the same value, so only the time changes."""
    with memoised_ordering(), memoised_free_symbols(), memoised_derivatives(), \
            memoised_term_order(), memoised_minus_sign(), direct_float_facts(), \
            direct_number_methods(), class_precedence(), class_iterable(), \
            memoised_is_number(), shared_finite_sets(), shared_trig_names(), direct_flatten():
        yield


def optimise(kernel: Kernel, joint_symbols) -> Straightline:
    """Named trig intermediates, then one CSE over all outputs (canonical order)."""
    flat = [(arg.name, i, sp.sympify(e)) for arg in kernel.outputs for i, e in enumerate(arg.entries)]
    expressions, trig = name_trig([e for _, _, e in flat], joint_symbols)
    with memoised_ordering():
        temporaries, reduced = sp.cse(expressions, symbols=sp.numbered_symbols("t", real=True),
                                      order="canonical")
    writes = tuple((name, i, e) for (name, i, _), e in zip(flat, reduced))
    return _straightline(kernel, trig, temporaries, writes)


def _straightline(kernel: Kernel, trig, temporaries, writes) -> Straightline:
    """The straight-line code of ``kernel`` from its named trig values, temporaries (in order)
    and output writes: the temporaries and trig values the writes need, and the reads of the
    inputs they use; ValueError for a symbol that is none of these."""
    temporaries = _needed(temporaries, writes)
    used = set()
    for _, e in temporaries:
        used |= e.free_symbols
    for _, _, e in writes:
        used |= e.free_symbols
    # Only the trig values used after CSE (or once numbers removed their terms), and what they read.
    trig = tuple((s, e) for s, e in trig if s in used)
    for _, e in trig:
        used |= e.free_symbols
    readable = {entry for arg in kernel.inputs for entry in arg.entries}
    unknown = sorted(map(str, used - readable - {s for s, _ in trig} - {s for s, _ in temporaries}))
    if unknown:
        raise ValueError(f"kernel {kernel.name}: symbols {unknown} are not among its inputs")
    reads = tuple((entry, arg.name, i) for arg in kernel.inputs for i, entry in enumerate(arg.entries)
                  if isinstance(entry, sp.Symbol) and entry in used)
    return Straightline(kernel, reads, trig, tuple(temporaries), writes)


def _needed(temporaries, writes) -> tuple:
    """The temporaries that the writes use, directly or through other temporaries, in their
    order: SymPy's CSE can leave one whose every use it later folded into another (one in
    each of the KR 16-2's Coriolis kernels, which the C compiler reported unused)."""
    needed = set()
    for _, _, e in writes:
        needed |= e.free_symbols
    kept = []
    for symbol, e in reversed(temporaries):
        if symbol in needed:
            kept.append((symbol, e))
            needed |= e.free_symbols
    return tuple(reversed(kept))


def substituted(code: Straightline, kernel: Kernel, values: dict) -> Straightline:
    """The straight-line code of ``kernel``, the variant of ``code.kernel`` with the constants
    ``values`` ({symbol: number}) compiled in, as ``code`` with them substituted statement by
    statement: the general kernel's common subexpressions kept, so never more operations than
    ``code`` (a product of numbers folds, a product by zero vanishes). A temporary that becomes
    a number or a symbol is substituted into the statements after it. SymPy does not
    distribute a number over a sum meanwhile (``0.68*(x + y)`` stays a product)."""
    mapping = dict(values)
    visit = shared_replacer(mapping)
    temporaries = []
    with distribute(False):
        for symbol, e in code.temporaries:
            value = visit(e)
            if value.is_Atom:  # a number or a symbol: written where it is used
                mapping[symbol] = value
            else:
                temporaries.append((symbol, value))
        writes = tuple((name, i, visit(e)) for name, i, e in code.writes)
    return _straightline(kernel, code.trig, temporaries, writes)


def cheapest(kernel: Kernel, joint_symbols) -> Straightline:
    """:func:`optimise` of each derivation of ``kernel``; the one with the fewest operations
    (the first of equals, so a kernel without alternatives is its own optimisation)."""
    codes = [optimise(k, joint_symbols) for k in kernel.derivations()]
    return min(codes, key=lambda code: code.operation_count)


def numpy_function(code: Straightline):
    """The straight-line code as a numpy function of the kernel's inputs, evaluated over a batch.

    Each batched input is passed as an array of shape (N, size) and each unbatched one as
    (size,); the result maps each output name to an array (N, size). The generator uses it to
    evaluate a model numerically (the regrouping of the base parameters) from exactly the code
    it emits, without a compiler.
    """
    from sympy.printing.numpy import NumPyPrinter

    printer = NumPyPrinter({"fully_qualified_modules": True})
    inputs = [arg.name for arg in code.kernel.inputs]
    lines = [f"def {code.kernel.name}({', '.join(inputs)}):"]
    lines += [f"    {symbol} = {name}[..., {index}]" for symbol, name, index in code.reads]
    lines += [f"    {symbol} = {printer.doprint(e)}" for symbol, e in code.trig + code.temporaries]
    batch = " * ".join(f"{arg.name}[..., 0]" for arg in code.kernel.inputs if arg.batched)
    lines.append(f"    shape = numpy.shape({batch or '0.0'})")
    lines.append("    out = {}")
    for arg in code.kernel.outputs:
        lines.append(f"    out[{arg.name!r}] = numpy.zeros(shape + ({arg.size},))")
    lines += [f"    out[{name!r}][..., {index}] = {printer.doprint(e)}"
              for name, index, e in code.writes if e != 0]
    lines.append("    return out")
    namespace = {"numpy": __import__("numpy")}
    exec("\n".join(lines), namespace)  # noqa: S102 - source printed from the model above
    return namespace[code.kernel.name]
