"""The document's simplification: exact identities only, within a deterministic budget."""

import random

import pytest
import sympy as sp

from kr16_models.generator.simplification import BudgetExceeded, simplify_trig

q1, q2, q3, q4 = sp.symbols("q1:5", real=True)
JOINTS = (q1, q2, q3, q4)
a, b, p1, p2 = sp.symbols("a b p1 p2", real=True)


def same_value(x, y, trials=5):
    rng = random.Random(3)
    symbols = sorted(x.free_symbols | y.free_symbols, key=str)
    for _ in range(trials):
        values = {s: rng.uniform(-2, 2) for s in symbols}
        assert abs(float(x.xreplace(values)) - float(y.xreplace(values))) < 1e-12


def test_pythagoras_cancels():
    expr = a * sp.cos(q1) ** 2 + a * sp.sin(q1) ** 2 + b
    assert simplify_trig(expr, JOINTS) == a + b


def test_angle_sums_of_consecutive_joints_fold():
    expr = sp.cos(q2) * sp.cos(q3) - sp.sin(q2) * sp.sin(q3)
    assert simplify_trig(expr, JOINTS) == sp.cos(q2 + q3)
    expr = sp.sin(q2) * sp.cos(q3) + sp.cos(q2) * sp.sin(q3)
    assert simplify_trig(expr, JOINTS) == sp.sin(q2 + q3)


def test_nothing_grows_and_the_value_is_kept():
    # XX S^2 + YY C^2 keeps its two terms (1 - C^2 would add one).
    expr = p1 * sp.sin(q4) ** 2 + p2 * sp.cos(q4) ** 2
    assert simplify_trig(expr, JOINTS, collect=(p1, p2)) == expr
    rng = random.Random(7)
    trig = [f(q) for q in JOINTS for f in (sp.sin, sp.cos)]
    for _ in range(20):
        expr = sum(rng.choice([-2, -1, 1, 3]) * sp.Mul(*rng.sample(trig, 3)) * rng.choice([p1, p2, 1])
                   for _ in range(6)) * (sp.cos(q1) ** 2 + sp.sin(q1) ** 2)
        result = simplify_trig(expr, JOINTS, collect=(p1, p2))
        same_value(expr, result)
        assert sp.count_ops(result) <= sp.count_ops(sp.expand(expr))


def test_the_budget_is_an_operation_count():
    expr = sp.expand((sp.cos(q1) + sp.sin(q2) + a + b) ** 6)
    with pytest.raises(BudgetExceeded):
        simplify_trig(expr, JOINTS, budget=1000)
    assert simplify_trig(expr, JOINTS) == simplify_trig(expr, JOINTS)


def test_entries_too_large_are_printed_through_shared_subexpressions():
    """The fallback of ``latex --simplify``: assignments that evaluate to the entry."""
    from kr16_models.generator.description import load
    from kr16_models.generator.emit_latex import shared_subexpressions
    from kr16_models.generator.models import Models

    models = Models(load("puma560"))
    s = models.symbols
    tau = models.dynamics.newton_euler(s.qd, s.qdd, s.gravity)[0]
    lines = shared_subexpressions(tau, s.q)
    assert lines[-1][0] is None and len(lines) > 10
    rng = random.Random(5)
    values = {x: rng.uniform(-1, 1) for x in tau.free_symbols}
    for lhs, rhs in lines[:-1]:  # each value (a named sine or a t_k) from the ones before
        values[lhs] = float(rhs.xreplace(values))
    assert abs(float(lines[-1][1].xreplace(values)) - float(tau.xreplace(values))) < 1e-9
