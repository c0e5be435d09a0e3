"""The generator: symbolic models of small arms against textbook closed forms, reproducible
output, and atomic writes of generated/<robot>/ (library and command line).

Everything here uses small arms written to ``tmp_path`` (a planar 2R in standard and modified
DH, a SCARA-like RRP and an RPR arm with a prismatic joint), except one test that checks the
committed ``generated/kr16`` with ``python -m kr16_models.generator.cli check kr16`` (about 20 s).
"""

import dataclasses
import hashlib
import io
import itertools
import inspect
import json
import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
import sympy as sp
from sympy.core.parameters import distribute
from sympy.core.sorting import _node_count, ordered
from sympy.printing.codeprinter import PrintMethodNotImplementedError
from sympy.simplify import cse_main

from kr16_models import generator
from kr16_models.generator.description import load
from kr16_models.generator.emit_c import KernelPrinter
from kr16_models.generator.kernel import (Argument, Kernel, cheapest, count_operations,
                                          class_iterable, class_precedence, direct_float_facts,
                                          direct_number_methods,
                                          memoised_derivatives,
                                          memoised_free_symbols, memoised_is_number,
                                          memoised_minus_sign,
                                          memoised_ordering, memoised_sympy, memoised_term_order,
                                          name_trig, numpy_function, shared_replacer,
                                          shared_finite_sets, shared_trig_names, substituted)
from kr16_models.generator.kinematics import cross, product
from kr16_models.generator.models import Models
from kr16_models.generator.pipeline import generate
from kr16_models.generator.writer import differences, write_robot
from conftest import random_rigid

ROOT = Path(__file__).resolve().parent.parent


# Small descriptions --------------------------------------------------------------------------
def _toml_value(value):
    if isinstance(value, str):
        return json.dumps(value)
    if isinstance(value, (list, tuple)):
        return "[" + ", ".join(_toml_value(v) for v in value) + "]"
    return repr(value)


#: A rod-like link whose inertia is physically consistent (used for every link: the symbolic
#: models do not depend on these numbers, only the numeric defaults do).
ROD = dict(XX=0.01, XY=0.0, XZ=0.0, YY=0.34, YZ=0.0, ZZ=0.34, MX=-0.5, MY=0.0, MZ=0.0, M=1.0,
           Ia=0.1, gear_ratio=100.0, Fc=1.0, Fv=0.5)


def arm_toml(name, convention, joints, tool_xyz=(0, 0, 0), title=None,
             gravity=(0.0, -9.81, 0.0)):
    """TOML text of a small arm; ``joints`` are (type, a, alpha, d, theta, sign) rows."""
    lines = [f'name = "{name}"', f'title = {_toml_value(title or name)}',
             f'convention = "{convention}"', f"gravity = {_toml_value(list(gravity))}", "",
             "[tool]", f"xyz = {_toml_value(list(tool_xyz))}", ""]
    for i, (kind, a, alpha, d, theta, sign) in enumerate(joints, start=1):
        lines += ["[[joints]]", f'name = "j{i}"', f'type = "{kind}"', f"a = {_toml_value(a)}",
                  f"alpha = {_toml_value(alpha)}", f"d = {_toml_value(d)}",
                  f"theta = {_toml_value(theta)}", f"sign = {sign}"]
        if kind == "revolute":
            lines += ["range_deg = [-170.0, 170.0]", "max_speed_deg_s = 90.0",
                      "max_accel_deg_s2 = 180.0", ""]
        else:
            lines += ["range_m = [0.0, 0.5]", "max_speed_m_s = 0.5", "max_accel_m_s2 = 1.0", ""]
    for _ in joints:
        lines += ["[[links]]"] + [f"{k} = {v!r}" for k, v in ROD.items()] + [""]
    return "\n".join(lines)


L1, L2 = 3, 2     # exact link lengths of the planar arms (integers stay exact SymPy Integers)
H = 2             # height of the first frame of the prismatic arms

ARMS = {
    # Planar 2R, standard DH: frame j at the distal end of link j.
    "planar_std": ("standard", [("revolute", L1, 0, 0, 0, 1), ("revolute", L2, 0, 0, 0, 1)],
                   (0, 0, 0)),
    # Planar 2R, modified DH: frame j at joint j; the tool carries the last length.
    "planar_mdh": ("modified", [("revolute", 0, 0, 0, 0, 1), ("revolute", L1, 0, 0, 0, 1)],
                   (L2, 0, 0)),
    # SCARA-like RRP (Spong): alpha2 = pi turns z2 down; the prismatic joint has sign -1 and an
    # offset 1, so d3 = 1 - q3 and the tool point's height is H - d3 = H - 1 + q3.
    "scara_rrp": ("standard", [("revolute", L1, 0, H, 0, 1), ("revolute", L2, "pi", 0, 0, 1),
                               ("prismatic", 0, 0, 1, 0, -1)], (0, 0, 0)),
    # RPR: joint 1 about the vertical, joint 2 slides horizontally along z1 = (-s1, c1, 0), joint
    # 3 turns about the vertical z2 at the slider's end and carries a link of length L2.
    "rpr": ("standard", [("revolute", 0, "-pi/2", H, 0, 1), ("prismatic", 0, "pi/2", 0, 0, 1),
                         ("revolute", L2, 0, 0, 0, 1)], (0, 0, 0)),
}


def write_arm(tmp_path, key, name=None, **kwargs) -> Path:
    convention, joints, tool = ARMS[key]
    name = name or key
    path = tmp_path / f"{name}.toml"
    path.write_text(arm_toml(name, convention, joints, tool, **kwargs), encoding="utf-8")
    return path


def frame_subs(symbols, base=None, tool=None) -> dict:
    """Substitutions of the symbolic base and tool transforms by numbers."""
    subs = {}
    for matrix, value in ((symbols.base, base), (symbols.tool, tool)):
        value = sp.eye(4) if value is None else sp.Matrix(value)
        for r in range(3):
            for c in range(4):
                subs[matrix[r, c]] = value[r, c]
    return subs


def translation_x(x):
    T = sp.eye(4)
    T[0, 3] = x
    return T


def assert_zero(expr, what=""):
    if isinstance(expr, sp.MatrixBase):
        for index, entry in enumerate(expr):
            assert_zero(entry, f"{what}[{index}]")
        return
    # Expanding the angle sums settles most cases quickly; simplify settles the rest.
    difference = sp.expand(sp.expand_trig(expr))
    if difference != 0:
        difference = sp.simplify(difference)
    assert difference == 0, f"{what}: difference {difference}"


def models_of(tmp_path, key):
    tool = ARMS[key][2]
    description = load(write_arm(tmp_path, key))
    models = Models(description)
    subs = frame_subs(models.symbols, tool=translation_x(tool[0]) if tool[0] else None)
    return models, subs


def symbolic_lengths(description, lengths: dict):
    """The description with the DH lengths ``a`` of the given rows replaced by symbols."""
    joints = list(description.joints)
    for index, symbol in lengths.items():
        joints[index] = dataclasses.replace(joints[index], a=symbol)
    return dataclasses.replace(description, joints=tuple(joints))


# (a) Symbolic kinematics ---------------------------------------------------------------------
@pytest.mark.parametrize("key", ["planar_std", "planar_mdh"])
@pytest.mark.parametrize("lengths", ["exact", "symbolic"])
def test_planar_2r_kinematics_textbook(tmp_path, key, lengths):
    description = load(write_arm(tmp_path, key))
    l1, l2 = sp.Integer(L1), sp.Integer(L2)
    if lengths == "symbolic":
        l1, l2 = sp.symbols("l1 l2", positive=True)
        rows = {0: l1, 1: l2} if key == "planar_std" else {1: l1}
        description = symbolic_lengths(description, rows)
    models = Models(description)
    s = models.symbols
    subs = frame_subs(s, tool=translation_x(l2) if key == "planar_mdh" else None)
    k = models.kinematics
    q1, q2 = s.q
    c1, s1, c12, s12 = sp.cos(q1), sp.sin(q1), sp.cos(q1 + q2), sp.sin(q1 + q2)

    p = k.tool_point.xreplace(subs)
    assert_zero(p - sp.Matrix([l1 * c1 + l2 * c12, l1 * s1 + l2 * s12, 0]), "p")
    pose = k.pose.xreplace(subs)
    assert_zero(pose[:3, :3] - sp.Matrix([[c12, -s12, 0], [s12, c12, 0], [0, 0, 1]]), "R")
    assert_zero(pose[:3, 3] - p, "pose position")

    expected_J = sp.Matrix([[-l1 * s1 - l2 * s12, -l2 * s12], [l1 * c1 + l2 * c12, l2 * c12],
                            [0, 0], [0, 0], [0, 0], [1, 1]])
    assert_zero(k.jacobian_frame0.xreplace(subs) - expected_J, "J frame 0")
    assert_zero(k.jacob0.xreplace(subs) - expected_J, "J0 (base = I)")
    # Tool-frame Jacobian: rotate by R^T = Rz(-(q1 + q2)).
    R = pose[:3, :3]
    expected_Je = sp.Matrix.vstack(R.T * expected_J[:3, :], R.T * expected_J[3:, :])
    assert_zero(k.jacobe.xreplace(subs) - expected_Je, "Je")


@pytest.mark.parametrize("key", ["scara_rrp", "rpr"])
def test_prismatic_arm_kinematics_textbook(tmp_path, key):
    models, subs = models_of(tmp_path, key)
    s, k = models.symbols, models.kinematics
    q1, q2, q3 = s.q
    l1, l2 = sp.Integer(L1), sp.Integer(L2)
    c1, s1 = sp.cos(q1), sp.sin(q1)
    if key == "scara_rrp":
        c12, s12 = sp.cos(q1 + q2), sp.sin(q1 + q2)
        p = sp.Matrix([l1 * c1 + l2 * c12, l1 * s1 + l2 * s12, H - 1 + q3])
        R = sp.Matrix([[c12, s12, 0], [s12, -c12, 0], [0, 0, -1]])
        J = sp.Matrix([[-l1 * s1 - l2 * s12, -l2 * s12, 0], [l1 * c1 + l2 * c12, l2 * c12, 0],
                       [0, 0, 1], [0, 0, 0], [0, 0, 0], [1, 1, 0]])
    else:
        c13, s13 = sp.cos(q1 + q3), sp.sin(q1 + q3)
        p = sp.Matrix([-q2 * s1 + l2 * c13, q2 * c1 + l2 * s13, H])
        R = sp.Matrix([[c13, -s13, 0], [s13, c13, 0], [0, 0, 1]])
        J = sp.Matrix([[-q2 * c1 - l2 * s13, -s1, -l2 * s13], [-q2 * s1 + l2 * c13, c1, l2 * c13],
                       [0, 0, 0], [0, 0, 0], [0, 0, 0], [1, 0, 1]])
    assert_zero(k.tool_point.xreplace(subs) - p, "p")
    assert_zero(k.pose.xreplace(subs)[:3, :3] - R, "R")
    Jk = k.jacobian_frame0.xreplace(subs)
    for column in range(3):
        assert_zero(Jk[:, column] - J[:, column], f"J column {column + 1}")
    # The linear rows are the derivative of the position, for any arm.
    assert_zero(Jk[:3, :] - p.jacobian(s.q), "dp/dq")


def test_kinematics_with_base_and_tool(tmp_path):
    """World pose = base . 0T_n . tool, J0 rotated by the base (symbolic base and tool)."""
    models, _ = models_of(tmp_path, "planar_std")
    s, k = models.symbols, models.kinematics
    assert_zero(k.pose - s.base * k.chain[-1] * s.tool, "pose")
    R = s.base[:3, :3]
    J = k.jacobian_frame0
    assert_zero(k.jacob0 - sp.Matrix.vstack(R * J[:3, :], R * J[3:, :]), "J0")
    # jacobian_frame0 linear rows: derivative of the (symbolic) tool point.
    assert_zero(J[:3, :] - k.tool_point.jacobian(s.q), "dp/dq with a tool")


def point_mass_parameters(symbols, convention, masses, lengths):
    """Substitutions for point masses m_j at the distal end of link j.

    Standard DH: the distal end of link j is the origin of frame j, so MS_j = 0 and the tensor
    about the origin is 0. Modified DH: frame j sits at joint j; the distal end is (l_j, 0, 0) in
    frame j, so MX_j = m_j l_j, YY_j = ZZ_j = m_j l_j^2 (|c|^2 E - c c^T with c = (l_j, 0, 0)).
    """
    subs = {}
    for j, (m, l) in enumerate(zip(masses, lengths), start=1):
        p = symbols.link_parameters(j)
        for name in ("XX", "XY", "XZ", "YY", "YZ", "ZZ", "MX", "MY", "MZ", "Fc_pos", "Fc_neg",
                     "Fv"):
            subs[p[name]] = 0
        subs[p["M"]] = m
        if convention == "modified":
            subs[p["MX"]] = m * l
            subs[p["YY"]] = subs[p["ZZ"]] = m * l ** 2
    return subs


@pytest.mark.parametrize("key", ["planar_std", "planar_mdh"])
def test_planar_2r_point_mass_dynamics_textbook(tmp_path, key):
    convention = ARMS[key][0]
    models, subs = models_of(tmp_path, key)
    s, dyn = models.symbols, models.dynamics
    m1, m2, g = sp.symbols("m1 m2 g", positive=True)
    Ia1, Ia2 = s.link_parameters(1)["Ia"], s.link_parameters(2)["Ia"]
    subs.update(point_mass_parameters(s, convention, (m1, m2), (L1, L2)))
    subs.update({s.gravity[0]: 0, s.gravity[1]: -g, s.gravity[2]: 0})
    subs.update({f: 0 for f in dyn.f_ext})
    q1, q2 = s.q
    qd1, qd2 = s.qd
    l1, l2 = sp.Integer(L1), sp.Integer(L2)
    c1, c2, s2, c12 = sp.cos(q1), sp.cos(q2), sp.sin(q2), sp.cos(q1 + q2)

    M = sp.Matrix([[m1 * l1**2 + m2 * (l1**2 + 2 * l1 * l2 * c2 + l2**2) + Ia1,
                    m2 * (l1 * l2 * c2 + l2**2)],
                   [m2 * (l1 * l2 * c2 + l2**2), m2 * l2**2 + Ia2]])
    assert_zero(dyn.inertia.xreplace(subs) - M, "M")
    h = -m2 * l1 * l2 * s2
    Cqd = sp.Matrix([h * (2 * qd1 * qd2 + qd2**2), -h * qd1**2])
    assert_zero(dyn.coriolis.xreplace(subs) * sp.Matrix(s.qd) - Cqd, "C qd")
    G = sp.Matrix([(m1 + m2) * g * l1 * c1 + m2 * g * l2 * c12, m2 * g * l2 * c12])
    assert_zero(dyn.gravity.xreplace(subs) - G, "Q")
    # Newton-Euler gives the same torques.
    tau = M * sp.Matrix(s.qdd) + Cqd + G
    assert_zero(dyn.inverse_dynamics.xreplace(subs) - tau, "rne")


@pytest.mark.parametrize("key", ["planar_std", "planar_mdh", "scara_rrp", "rpr"])
def test_newton_euler_equals_lagrange_numerically(tmp_path, key):
    """For random physical parameters and states: rne = M qdd + C qd + Q + friction, and the
    regressor times the parameters is rne (f_ext = 0); Coulomb friction differs by direction
    (Fc_pos, Fc_neg drawn apart) and rates take both signs."""
    models, subs = models_of(tmp_path, key)
    s, dyn = models.symbols, models.dynamics
    n = models.description.n
    rng = np.random.default_rng(7)
    subs.update({f: 0 for f in dyn.f_ext})
    subs.update(dict(zip(s.gravity, (0.3, -9.81, 1.2))))
    values = []
    for j in range(1, n + 1):
        m = rng.uniform(0.5, 3)
        c = rng.uniform(-0.3, 0.3, 3)
        A = rng.normal(size=(3, 3))
        I_G = A @ A.T + 0.1 * np.eye(3)
        I_O = I_G + m * (c @ c * np.eye(3) - np.outer(c, c))
        row = [I_O[0, 0], I_O[0, 1], I_O[0, 2], I_O[1, 1], I_O[1, 2], I_O[2, 2], *(m * c), m,
               rng.uniform(0, 1), rng.uniform(0, 2), rng.uniform(2, 4), rng.uniform(0, 2)]
        values += row
    arguments = s.q + s.qd + s.qdd + s.parameters

    def numeric(expr):
        return sp.lambdify(arguments, expr.xreplace(subs), "numpy")

    M_f, C_f, Q_f = numeric(dyn.inertia), numeric(dyn.coriolis), numeric(dyn.gravity)
    F_f, rne_f, Y_f = numeric(dyn.friction), numeric(dyn.inverse_dynamics), numeric(dyn.regressor)
    for trial in range(5):
        state = rng.uniform(-1, 1, 3 * n)
        qd, qdd = state[n:2 * n], state[2 * n:]
        args = (*state, *values)
        M = np.array(M_f(*args), dtype=float)
        C = np.array(C_f(*args), dtype=float)
        Q = np.array(Q_f(*args), dtype=float).ravel()
        F = np.array(F_f(*args), dtype=float).ravel()
        rne = np.array(rne_f(*args), dtype=float).ravel()
        np.testing.assert_allclose(rne, M @ qdd + C @ qd + Q + F, rtol=1e-10, atol=1e-10)
        assert np.array_equal(M, M.T) and np.all(np.linalg.eigvalsh(M) > 0)
        Y = np.array(Y_f(*args), dtype=float)
        np.testing.assert_allclose(Y @ np.array(values), rne, rtol=1e-10, atol=1e-10)




@pytest.mark.parametrize("key", ["planar_std", "planar_mdh", "scara_rrp", "rpr"])
def test_alternative_derivations_are_the_same_functions(tmp_path, key):
    """Every alternative derivation of a kernel (and of its specialised variant) equals its
    first derivation at random inputs: random states, parameters, gravity, base and tool, with
    a tool offset so that moving the flange's Jacobian and acceleration to the tool point is
    exercised."""
    path = tmp_path / f"{key}.toml"
    convention, joints, _ = ARMS[key]
    path.write_text(arm_toml(key, convention, joints, (0.2, -0.1, 0.3)), encoding="utf-8")
    models = Models(load(path))
    rng = np.random.default_rng(3)
    with_alternatives = [k for k in models.kernels()
                         if k.alternatives or k.specialised_derivations]
    assert {k.name for k in with_alternatives} == {"jacob0", "jacobe", "jacob_analytic",
                                                  "jdot_qd", "inertia", "gravload"}
    for general in with_alternatives:
        specialised = models.specialised(general)
        for kernel, derivations in ((general, general.derivations()
                                     + general.specialised_derivations),
                                    (specialised, specialised.derivations())):
            if len(derivations) == 1:  # a specialised variant of one derivation
                continue
            symbols = [e for a in kernel.inputs for e in a.entries if isinstance(e, sp.Symbol)]
            values = {sym: rng.uniform(-1, 1) for sym in symbols}
            for a in kernel.inputs:  # rigid base and tool, so that rotations are rotations
                if a.name in ("base", "tool"):
                    values.update(zip(a.entries[:12], random_rigid(rng).ravel()[:12]))
            first, *others = derivations
            assert others, kernel.name
            expected = np.array([float(sp.sympify(e).xreplace(values))
                                 for a in first.outputs for e in a.entries])
            for other in others:
                got = np.array([float(sp.sympify(e).xreplace(values))
                                for a in other.outputs for e in a.entries])
                np.testing.assert_allclose(got, expected, rtol=1e-12, atol=1e-12,
                                           err_msg=f"{kernel.name}: {other.doc}")


@pytest.mark.parametrize("key", ["planar_std", "scara_rrp", "rpr"])
def test_general_code_with_the_numbers_put_in_computes_the_specialised_kernel(tmp_path, key):
    """``substituted``: the general kernel's straight-line code with the description's
    constants put in computes what the specialised kernel's own CSE computes, at random states,
    in no more operations than the general code; a temporary that folds to a number is gone."""
    path = tmp_path / f"{key}.toml"
    convention, joints, _ = ARMS[key]
    path.write_text(arm_toml(key, convention, joints, (0.2, -0.1, 0.3)), encoding="utf-8")
    models = Models(load(path))
    rng = np.random.default_rng(5)
    values, q = models.nominal_values(), models.symbols.q
    checked = set()
    with memoised_sympy():
        for general in models.kernels():
            specialised = models.specialised(general)
            if specialised is None:
                continue
            code = cheapest(general, q)
            put_in = substituted(code, specialised, values)
            assert put_in.operation_count <= code.operation_count, general.name
            assert not any(e.is_Number for _, e in put_in.temporaries), general.name
            own = cheapest(specialised, q)
            inputs = [rng.uniform(-1, 1, (50, a.size)) for a in specialised.inputs]
            expected = numpy_function(own)(*inputs)
            for name, value in numpy_function(put_in)(*inputs).items():
                scale = max(1.0, float(np.max(np.abs(expected[name]))))
                assert np.max(np.abs(value - expected[name])) <= 1e-12 * scale, general.name
            checked.add(general.name)
    assert {"fkine", "jacob0", "inertia", "rne", "rne_no_wrench", "regressor"} <= checked


def test_cheapest_derivation_is_emitted_and_alternatives_must_match():
    """The pipeline emits the derivation with the fewest operations (the first of equals), not
    trying those of the specialised variant; an alternative with other inputs or output shapes
    is refused."""
    x, y = sp.symbols("x y", real=True)
    inputs = (Argument("x", (x, y), (2,), True, "x"),)

    def kernel(entries, doc, alternatives=()):
        return Kernel("k", doc, inputs, (Argument("out", entries, (2,), True, "out"),),
                      alternatives=alternatives)

    expanded = kernel((x * x + 2 * x * y + y * y, x * x - y * y), "expanded")
    factored = kernel(((x + y) ** 2, (x + y) * (x - y)), "factored")
    same = kernel((x * x + 2 * x * y + y * y, x * x - y * y), "same count")
    chosen = cheapest(dataclasses.replace(expanded, alternatives=(factored,)), (x, y))
    assert chosen.kernel.doc == "factored"
    assert chosen.operation_count < cheapest(expanded, (x, y)).operation_count
    swapped = dataclasses.replace(factored, alternatives=(expanded,))
    assert cheapest(swapped, (x, y)).kernel.doc == "factored"
    tie = dataclasses.replace(expanded, alternatives=(same,))
    assert cheapest(tie, (x, y)).kernel.doc == "expanded"
    # The derivations of the specialised variant are not tried for the kernel itself.
    only_specialised = dataclasses.replace(expanded, specialised_derivations=(factored,))
    assert cheapest(only_specialised, (x, y)).kernel.doc == "expanded"
    with pytest.raises(ValueError, match="alternative derivation"):
        kernel((x, y), "k", alternatives=(Kernel("k", "other inputs", (), factored.outputs),))
    with pytest.raises(ValueError, match="alternative derivation"):
        kernel((x, y), "k", alternatives=(Kernel(
            "k", "other shape", inputs, (Argument("out", (x,), (1,), True, "out"),)),))


@pytest.mark.parametrize("key", ["planar_std", "planar_mdh", "scara_rrp", "rpr"])
def test_external_wrench_enters_as_minus_jacobian_transpose(tmp_path, key):
    """rne(f_ext) - rne(0) = -J0^T f_ext, with a random rigid base and tool (world frame)."""
    models, _ = models_of(tmp_path, key)
    s, dyn, k = models.symbols, models.dynamics, models.kinematics
    n = models.description.n
    rng = np.random.default_rng(8)
    subs = frame_subs(s, base=random_rigid(rng, 0.5), tool=random_rigid(rng, 0.5))
    subs.update(dict(zip(s.gravity, (0.0, 0.0, -9.81))))
    values = np.tile([0.3, 0.0, 0.0, 0.4, 0.0, 0.5, 0.1, 0.0, 0.0, 1.0, 0.1, 0.0, 0.0, 0.2], n)
    subs.update(dict(zip(s.parameters, values)))
    arguments = s.q + s.qd + s.qdd + dyn.f_ext
    rne = sp.lambdify(arguments, dyn.inverse_dynamics.xreplace(subs), "numpy")
    J0 = sp.lambdify(s.q, k.jacob0.xreplace(subs), "numpy")
    for trial in range(3):
        state = rng.uniform(-1, 1, 3 * n)
        wrench = rng.normal(size=6) * [10, 10, 10, 1, 1, 1]
        difference = (np.array(rne(*state, *wrench), dtype=float).ravel()
                      - np.array(rne(*state, *np.zeros(6)), dtype=float).ravel())
        J = np.array(J0(*state[:n]), dtype=float)
        np.testing.assert_allclose(difference, -J.T @ wrench, rtol=1e-10, atol=1e-10)


# (b) Reproducibility -------------------------------------------------------------------------
HASH_SCRIPT = """
import hashlib, json, sys
from kr16_models.generator.description import load
from kr16_models.generator.pipeline import generate
files = generate(load(sys.argv[1]))
print(hashlib.sha256(json.dumps(sorted(files.items())).encode()).hexdigest())
"""


def files_hash(files) -> str:
    return hashlib.sha256(json.dumps(sorted(files.items())).encode()).hexdigest()


def run(args, env=None, **kwargs):
    full_env = dict(os.environ, **(env or {}))
    return subprocess.run([sys.executable, *args], cwd=ROOT, env=full_env, capture_output=True,
                          text=True, timeout=600, **kwargs)


@pytest.fixture(scope="module")
def small_arm(tmp_path_factory):
    """A 3-joint arm with a prismatic joint: path, description and generated files."""
    path = write_arm(tmp_path_factory.mktemp("arm"), "rpr", name="arm3")
    description = load(path)
    return path, description, generate(description)


def test_generate_is_deterministic_in_process(small_arm):
    path, description, files = small_arm
    assert generate(load(path)) == files
    assert generate(description) == files


def test_robots_generated_side_by_side_equal_one_by_one(small_arm, tmp_path):
    from kr16_models.generator.pipeline import generate_all

    path, description, files = small_arm
    other = load(write_arm(tmp_path, "planar_mdh", name="arm2m"))
    before = os.environ.get("SYMPY_CACHE_SIZE")
    results = generate_all([description, other], progress=False, jobs=2)
    assert [files for files, _ in results] == [files, generate(other)]
    assert all(seconds > 0 for _, seconds in results)
    assert os.environ.get("SYMPY_CACHE_SIZE") == before  # set for the workers only


@pytest.mark.parametrize("given", [None, "500"])
def test_the_command_line_gives_sympy_the_generators_cache_size(tmp_path, given):
    """The command line asks SymPy, imported after it starts, for the generator's cache size
    (kr16_models.generator.SYMPY_CACHE_SIZE), which its worker processes inherit; a size the
    user set is kept; the output is the same as in a process with SymPy's default cache."""
    from kr16_models.generator import SYMPY_CACHE_SIZE

    path = write_arm(tmp_path, "planar_std", name="arm2")
    script = ("import sys, os\n"
              "from kr16_models.generator.cli import main\n"
              f"code = main(['generate', {str(path)!r}, '--output', {str(tmp_path / 'out')!r}, "
              "'--quiet'])\n"
              "import sympy.core.cache as cache\n"
              "print(code, cache.SYMPY_CACHE_SIZE, os.environ['SYMPY_CACHE_SIZE'])\n")
    env = {key: value for key, value in os.environ.items() if key != "SYMPY_CACHE_SIZE"}
    if given is not None:
        env["SYMPY_CACHE_SIZE"] = given
    result = subprocess.run([sys.executable, "-c", script], cwd=ROOT, env=env, text=True,
                            capture_output=True, timeout=600)
    assert result.returncode == 0, result.stderr
    expected = given or SYMPY_CACHE_SIZE
    assert result.stdout.splitlines()[-1].split() == ["0", expected, expected]
    written = {p.name: p.read_text() for p in (tmp_path / "out" / "arm2").iterdir()
               if p.name != "manifest.json"}
    files = generate(load(path))
    assert written == {name: text for name, text in files.items() if name in written}
    assert set(written) == set(files) - {"manifest.json"}


def test_generation_time_is_recorded_and_regeneration_is_byte_identical(tmp_path):
    """The manifest records how long the generation took; regenerating keeps the folder
    byte-identical (and its recorded time), and check ignores only that line."""
    path = write_arm(tmp_path, "planar_std", name="arm2")
    output = tmp_path / "out"
    generate_command = ["-m", "kr16_models.generator.cli", "generate", str(path), "--output", str(output),
                        "--quiet"]
    assert run(generate_command).returncode == 0
    manifest = output / "arm2" / "manifest.json"
    seconds = json.loads(manifest.read_text())["generation_seconds"]
    assert isinstance(seconds, float) and seconds >= 0
    before = snapshot(output / "arm2")
    result = run(generate_command)
    assert result.returncode == 0 and "arm2: up to date" in result.stdout
    assert snapshot(output / "arm2") == before
    check = ["-m", "kr16_models.generator.cli", "check", str(path), "--output", str(output), "--quiet"]
    manifest.write_text(manifest.read_text().replace(f'"generation_seconds": {seconds}',
                                                     '"generation_seconds": 1234.5'))
    assert run(check).returncode == 0
    manifest.write_text(manifest.read_text().replace('"robot": "arm2"', '"robot": "arm3"'))
    result = run(check)
    assert result.returncode == 1 and "first differing file: manifest.json" in result.stdout


def test_generate_does_not_depend_on_hash_seed(small_arm):
    path, _, files = small_arm
    digests = set()
    for seed in ("0", "12345"):
        result = run(["-c", HASH_SCRIPT, str(path)], env={"PYTHONHASHSEED": seed})
        assert result.returncode == 0, result.stderr
        digests.add(result.stdout.strip())
    assert digests == {files_hash(files)}, "output depends on PYTHONHASHSEED"


def test_every_file_carries_the_banner(small_arm):
    _, description, files = small_arm
    facts = [f"generator {generator.__version__}", f"SymPy {sp.__version__}",
             f"sha256 {description.sha256}", "DO NOT EDIT"]
    for name, text in files.items():
        if name == "manifest.json":
            continue  # JSON has no comments: the same facts are fields (below)
        head = text
        if name.endswith(".pyx"):
            # A Cython directive comment comes first, the banner right after it.
            first, head = text.split("\n", 1)
            assert first.startswith("# cython:"), name
        comment = {".c": "/*", ".h": "/*", ".tex": "%"}.get(Path(name).suffix, "#")
        assert head.startswith(f"{comment} Generated by the kr16-models generator"), name
        banner = head[:head.index("*/") + 2] if comment == "/*" else \
            "\n".join(line for line in head.splitlines()[:3])
        for fact in facts:
            assert fact in banner, f"{name}: {fact!r} missing from the banner"
    manifest = json.loads(files["manifest.json"])
    assert manifest["generator_version"] == generator.__version__
    assert manifest["sympy_version"] == sp.__version__
    assert manifest["description"] == {"file": "arm3.toml", "sha256": description.sha256}


def test_manifest_hashes_match_file_texts(small_arm):
    _, _, files = small_arm
    manifest = json.loads(files["manifest.json"])
    assert set(manifest["files"]) == set(files) - {"manifest.json"}
    for name, digest in manifest["files"].items():
        assert hashlib.sha256(files[name].encode()).hexdigest() == digest, name
    assert manifest["sources"] == sorted(n for n in files if n.endswith(".c"))
    assert manifest["extension"] == "_arm3.pyx" and "_arm3.pyx" in files
    assert set(manifest["kernels"]) >= {"fkine", "jacob0", "inertia", "rne", "accel"}


@pytest.mark.parametrize("robot", sorted(p.name for p in (ROOT / "generated").iterdir()
                                         if (p / "manifest.json").is_file()))
def test_committed_manifests_match_committed_files(robot):
    folder = ROOT / "generated" / robot
    manifest = json.loads((folder / "manifest.json").read_text())
    present = {p.name for p in folder.iterdir() if p.is_file()} - {"manifest.json"}
    assert present == set(manifest["files"])
    for name, digest in manifest["files"].items():
        assert hashlib.sha256((folder / name).read_bytes()).hexdigest() == digest, name


@pytest.mark.parametrize("robot", sorted(p.name for p in (ROOT / "generated").iterdir()
                                         if (p / "manifest.json").is_file()))
def test_committed_manifests_say_which_inverse_kinematics(robot):
    manifest = json.loads((ROOT / "generated" / robot / "manifest.json").read_text())
    kind = manifest["inverse_kinematics"]["kind"]
    assert manifest["inverse_kinematics"]["reason"]
    assert kind in ("closed form (spherical wrist)", "closed form (UR family)", "numeric only")
    assert ("ikine" in manifest["kernels"]) == kind.startswith("closed form")
    expected = {"kr16": "spherical wrist", "puma560": "spherical wrist", "ur5": "UR family"}
    if robot in expected:
        assert kind == f"closed form ({expected[robot]})"


def test_small_arm_is_numeric_only_in_manifest_metadata_and_log(small_arm):
    from kr16_models.generator.pipeline import Progress

    path, description, files = small_arm
    assert json.loads(files["manifest.json"])["inverse_kinematics"]["kind"] == "numeric only"
    assert Models(description).metadata()["inverse_kinematics"]["kind"] == "numeric only"
    stream = io.StringIO()
    assert generate(description, Progress("arm3", stream=stream)) == files
    log = stream.getvalue().splitlines()
    assert any(line.startswith("[arm3] inverse kinematics: numeric only (") for line in log), log


# (c) Atomic writes ---------------------------------------------------------------------------
def snapshot(folder: Path) -> dict:
    return {p.name: p.read_bytes() for p in sorted(folder.iterdir())}


def siblings(folder: Path) -> list:
    return sorted(p.name for p in folder.parent.iterdir())


@pytest.fixture
def written(tmp_path, small_arm):
    """generated/arm3 written once; returns (target, files, a changed set of files)."""
    _, _, files = small_arm
    target = tmp_path / "generated" / "arm3"
    assert write_robot(target, files) is True
    changed = dict(files)
    changed["rne.c"] = files["rne.c"] + "/* changed */\n"
    return target, files, changed


def test_write_robot_writes_exactly_the_files(written):
    target, files, _ = written
    assert snapshot(target) == {name: text.encode() for name, text in files.items()}
    assert siblings(target) == ["arm3"]
    assert write_robot(target, files) is False  # up to date: nothing rewritten
    assert differences(target, files) == []


def test_write_robot_replaces_and_removes_stale_files(written):
    target, files, changed = written
    (target / "stale.c").write_text("old")
    assert write_robot(target, changed) is True
    assert snapshot(target) == {name: text.encode() for name, text in changed.items()}
    assert siblings(target) == ["arm3"]


def _failing_after_first(exception):
    calls = []
    real = os.fsync

    def fsync(fd):
        calls.append(fd)
        if len(calls) > 1:
            raise exception
        return real(fd)
    return fsync


@pytest.mark.parametrize("exception", [OSError(28, "No space left on device"),
                                       KeyboardInterrupt()], ids=["OSError", "KeyboardInterrupt"])
def test_failure_midway_leaves_previous_folder(written, monkeypatch, exception):
    target, _, changed = written
    before = snapshot(target)
    monkeypatch.setattr(os, "fsync", _failing_after_first(exception))
    with pytest.raises(type(exception)):
        write_robot(target, changed)
    monkeypatch.undo()
    assert snapshot(target) == before
    assert siblings(target) == ["arm3"], "staging folder left behind"


def test_non_text_value_leaves_previous_folder(written):
    target, files, _ = written
    before = snapshot(target)
    bad = {}
    for i, (name, text) in enumerate(files.items()):
        bad[name] = text
        if i == 3:
            bad["broken.c"] = 42  # not a str: fails after some files were written
    with pytest.raises(TypeError):
        write_robot(target, bad)
    assert snapshot(target) == before
    assert siblings(target) == ["arm3"]


@pytest.mark.parametrize("exception", [OSError(5, "Input/output error"), KeyboardInterrupt()],
                         ids=["OSError", "KeyboardInterrupt"])
def test_failure_during_the_swap_restores_previous_folder(written, monkeypatch, exception):
    """The interrupt lands after the old folder was moved aside, before the new one is in."""
    target, _, changed = written
    before = snapshot(target)
    real = os.replace

    def replace(src, dst):
        if Path(src).name.startswith(".arm3.new-"):
            raise exception
        return real(src, dst)
    monkeypatch.setattr(os, "replace", replace)
    with pytest.raises(type(exception)):
        write_robot(target, changed)
    monkeypatch.undo()
    assert snapshot(target) == before
    assert siblings(target) == ["arm3"], "staging or backup folder left behind"


def test_line_ending_changes_are_differences(written):
    """A generated file whose bytes changed (CRLF line endings, e.g. a checkout with
    core.autocrlf) no longer matches its manifest hash: check must report it and write_robot
    must rewrite it. Today both compare with read_text(), whose universal newlines hide it."""
    target, files, _ = written
    path = target / "fkine.c"
    path.write_bytes(files["fkine.c"].replace("\n", "\r\n").encode())
    manifest = json.loads(files["manifest.json"])
    assert hashlib.sha256(path.read_bytes()).hexdigest() != manifest["files"]["fkine.c"]
    assert differences(target, files) == ["fkine.c"]
    assert write_robot(target, files) is True
    assert path.read_bytes() == files["fkine.c"].encode()


def test_stale_backup_from_an_earlier_crash_is_replaced(written):
    target, _, changed = written
    stale = target.parent / ".arm3.old"
    stale.mkdir()
    (stale / "x.c").write_text("stale")
    assert write_robot(target, changed) is True
    assert snapshot(target)["rne.c"] == changed["rne.c"].encode()
    assert siblings(target) == ["arm3"]


def test_write_robot_keeps_the_folder_permissions(tmp_path, small_arm):
    """Replacing generated/<robot>/ must not change its permissions. tempfile.mkdtemp creates
    the staging folder with mode 0o700, and the rename makes that the mode of the result."""
    _, _, files = small_arm
    target = tmp_path / "generated" / "arm3"
    target.mkdir(parents=True)
    os.chmod(target, 0o755)
    (target / "old.c").write_text("old")
    write_robot(target, files)
    mode = target.stat().st_mode & 0o777
    assert mode == 0o755, f"generated/arm3 has mode {oct(mode)} after write_robot, was 0o755"


# Command line --------------------------------------------------------------------------------
def test_cli_generate_bad_description_leaves_output_untouched(tmp_path):
    good = write_arm(tmp_path, "planar_std", name="arm2")
    output = tmp_path / "out"
    result = run(["-m", "kr16_models.generator.cli", "generate", str(good), "--output", str(output),
                  "--quiet"])
    assert result.returncode == 0, result.stderr
    assert "arm2: written" in result.stdout
    before = snapshot(output / "arm2")

    bad = tmp_path / "bad" / "arm2.toml"
    bad.parent.mkdir()
    bad.write_text(good.read_text().replace("a = 2", 'a = "abc"', 1))
    result = run(["-m", "kr16_models.generator.cli", "generate", str(bad), "--output", str(output)])
    assert result.returncode != 0
    assert str(bad) in result.stderr and "joints[1].a" in result.stderr
    assert "'abc'" in result.stderr and "Traceback" not in result.stderr
    assert snapshot(output / "arm2") == before
    assert siblings(output / "arm2") == ["arm2"]

    # A valid change listed before a bad description: nothing is written either.
    changed = tmp_path / "changed" / "arm2.toml"
    changed.parent.mkdir()
    changed.write_text(good.read_text().replace('title = "arm2"', 'title = "Other"'))
    result = run(["-m", "kr16_models.generator.cli", "generate", str(changed), str(bad), "--output",
                  str(output), "--quiet"])
    assert result.returncode != 0 and "joints[1].a" in result.stderr
    assert snapshot(output / "arm2") == before


def test_cli_check_reports_out_of_date(tmp_path):
    path = write_arm(tmp_path, "planar_std", name="arm2")
    files = generate(load(path))
    output = tmp_path / "fresh"
    output.mkdir()
    check = ["-m", "kr16_models.generator.cli", "check", str(path), "--output", str(output), "--quiet"]
    result = run(check)
    assert result.returncode == 1, result.stdout + result.stderr
    assert "out of date" in result.stdout
    assert f"first differing file: {sorted(files)[0]}" in result.stdout

    write_robot(output / "arm2", files)
    result = run(check)
    assert result.returncode == 0 and "arm2: up to date" in result.stdout

    (output / "arm2" / "rne.c").write_text(files["rne.c"].replace("tau", "tau ", 1))
    result = run(check)
    assert result.returncode == 1 and "first differing file: rne.c" in result.stdout


def test_cli_check_committed_kr16():
    """The committed generated/kr16 is what the generator produces (about 20 s)."""
    result = run(["-m", "kr16_models.generator.cli", "check", "kr16", "--quiet"])
    assert result.returncode == 0, result.stdout + result.stderr
    assert "kr16: up to date" in result.stdout


# The canonical ordering of the CSE -----------------------------------------------------------
def _tied_expressions(seed: int) -> list:
    """Random expressions over few symbols and numbers, many of them with equal node counts
    (ties that the sort key must break) and some equal outright (kept in their given order)."""
    rng = np.random.default_rng(seed)
    x, y, z = sp.symbols("x y z", real=True)
    atoms = [x, y, z, sp.Integer(2), sp.Rational(1, 3), sp.Float(0.25), sp.pi]
    out = []
    for _ in range(60):
        a, b, c = (atoms[i] for i in rng.integers(0, len(atoms), 3))
        kind = rng.integers(0, 5)
        out.append([a * b + c, sp.sin(a) * b, a + b, sp.cos(b + c) * a, (a - c) ** 2][kind])
    return out


@pytest.mark.parametrize("seed", range(5))
def test_canonical_order_is_sympys_ordered(seed):
    """The memoised ordering CSE runs under gives the order SymPy's own ``ordered`` gives,
    ties and equal elements included (it only changes the time): a CSE under it prints the
    same temporaries and results, and a conjunction the same conditions in the same order."""
    expressions = _tied_expressions(seed)
    expected = list(ordered(expressions))
    assert expected != expressions  # the order is not trivially the given one
    counts = [_node_count(e) for e in set(expressions)]
    assert len(set(counts)) < len(counts)  # distinct expressions tied on node count
    with memoised_ordering():
        assert cse_main.ordered is not ordered
        active = cse_main.ordered
        with memoised_ordering():  # entered again (optimise inside generate): the same memo
            assert cse_main.ordered is active
        assert cse_main.ordered is active  # still active after the inner exit
        got = list(cse_main.ordered(expressions))
        patched = sp.cse(expressions, order="canonical")
        conjunction = sp.And(*[sp.Gt(e, 0) for e in expressions], evaluate=False)
    assert cse_main.ordered is ordered  # restored
    assert [sp.srepr(e) for e in got] == [sp.srepr(e) for e in expected]
    plain = sp.cse(expressions, order="canonical")
    assert sp.srepr(patched) == sp.srepr(plain)
    plain = sp.And(*[sp.Gt(e, 0) for e in expressions], evaluate=False)
    assert sp.srepr(conjunction) == sp.srepr(plain)


def test_memoised_free_symbols_are_sympys():
    """Under the memo, free_symbols gives SymPy's own sets (classes with their own, such as
    Derivative and Piecewise, included), a fresh copy each time (a caller that changes it
    changes nothing else), and the property is restored on leaving, even on an error."""
    x, y, z = sp.symbols("x y z", real=True)
    f = sp.Function("f")
    shared = sp.sin(x * y) + z
    expressions = [shared * shared.diff(x), sp.Derivative(f(x, y), x) + shared,
                   sp.Piecewise((x, y > 0), (z, True)), sp.Integer(3)]
    expected = [e.free_symbols for e in expressions]
    original = sp.Basic.__dict__["free_symbols"]
    with memoised_free_symbols():
        assert sp.Basic.__dict__["free_symbols"] is not original
        for _ in range(2):
            got = [e.free_symbols for e in expressions]
            assert got == expected
            got[0].add(sp.Symbol("w"))  # the caller's copy only
    assert sp.Basic.__dict__["free_symbols"] is original
    with pytest.raises(RuntimeError):
        with memoised_free_symbols():
            raise RuntimeError
    assert sp.Basic.__dict__["free_symbols"] is original


def test_memoised_derivatives_are_sympys():
    """Under the memo, ``diff`` by one symbol gives SymPy's own expression (the same tree,
    compared by srepr) for sums, products, powers, sines and cosines sharing subexpressions,
    by ``x``, ``(x, 1)`` and ``(x, 0)``; a call it does not cover (two variables, a function
    without a derivative rule, so a result holding a Derivative) is SymPy's; ``diff`` is
    restored on leaving, even on an error."""
    q1, q2, q3, a, b = sp.symbols("q1 q2 q3 a b", real=True)
    f = sp.Function("f")
    shared = a * sp.cos(q1) * sp.sin(q2 + q3) - b * sp.sin(q1) ** 2
    M = [shared * shared + sp.cos(q2) * shared, (shared + q3) ** 3 / (2 + sp.cos(q3)),
         sp.Rational(1, 2) * (shared - sp.sin(q1 + q2)) * a * q2, sp.Integer(7), a * f(q1) * shared]
    calls = [(q1,), (q2,), (q3,), ((q2, 1),), ((q1, 0),), (q1, q2), ((q1, 2),)]
    expected = [[sp.srepr(e.diff(*call)) for call in calls] for e in M]
    original = sp.Expr.__dict__["diff"]
    with memoised_derivatives():
        assert sp.Expr.__dict__["diff"] is not original
        for _ in range(2):  # filled, then from the memo
            got = [[sp.srepr(e.diff(*call)) for call in calls] for e in M]
            assert got == expected
        assert "Derivative" in got[4][0]  # f(q1) has no rule: SymPy's unevaluated derivative
    # Products of factors of which some are constant (the product rule's zero terms), numbers
    # of every kind among them, in random sums, products and powers.
    rng = np.random.default_rng(5)
    atoms = [q1, q2, a, b, sp.sin(q1), sp.cos(q1 + q2), sp.Integer(2), sp.Rational(-3, 2),
             sp.Float(0.68), sp.Float(-1.25), sp.sin(a) * b]
    cases = [_random_expression(rng, 3, atoms) for _ in range(300)]
    expected = [sp.srepr(e.diff(q1)) for e in cases]
    with memoised_derivatives():
        assert [sp.srepr(e.diff(q1)) for e in cases] == expected
    assert sp.Expr.__dict__["diff"] is original
    with pytest.raises(RuntimeError):
        with memoised_derivatives():
            raise RuntimeError
    assert sp.Expr.__dict__["diff"] is original


def test_memoised_term_order_is_sympys():
    """Under the memo, the terms of a sum come in SymPy's own order (default order, and any
    other asked for), sort keys of expressions and conditions are SymPy's, the printers print
    the same text, each caller gets its own list, and the methods are restored on leaving,
    even on an error."""
    expressions = [e for e in _tied_expressions(7) if e.is_Add]
    expressions += [sp.Add(*_tied_expressions(8)), 2 - 3 * sp.Symbol("x", real=True)]
    expected = [e.as_ordered_terms() for e in expressions]
    lex = [e.as_ordered_terms(order="rev-lex") for e in expressions]
    printed = [(sp.ccode(e), sp.latex(e), sp.default_sort_key(e)) for e in expressions]
    original = sp.Expr.__dict__["as_ordered_terms"]
    keys = [sp.Expr.__dict__["sort_key"], sp.Basic.__dict__["sort_key"]]
    conditions = [sp.And(e > 0, e < 2) for e in expressions]
    condition_keys = [c.sort_key() for c in conditions]
    sort_keys = [e.sort_key() for e in expressions]
    with memoised_term_order():
        assert sp.Expr.__dict__["as_ordered_terms"] is not original
        assert [sp.Expr.__dict__["sort_key"], sp.Basic.__dict__["sort_key"]] != keys
        for _ in range(2):
            assert [e.sort_key() for e in expressions] == sort_keys
            assert [c.sort_key() for c in conditions] == condition_keys
        for _ in range(2):  # filled, then from the memo
            got = [e.as_ordered_terms() for e in expressions]
            assert got == expected
            got[0].append(sp.Integer(5))  # the caller's list only
            assert [e.as_ordered_terms(order="rev-lex") for e in expressions] == lex
            assert [(sp.ccode(e), sp.latex(e), sp.default_sort_key(e))
                    for e in expressions] == printed
    assert sp.Expr.__dict__["as_ordered_terms"] is original
    assert [sp.Expr.__dict__["sort_key"], sp.Basic.__dict__["sort_key"]] == keys
    with pytest.raises(RuntimeError):
        with memoised_term_order():
            raise RuntimeError
    assert sp.Expr.__dict__["as_ordered_terms"] is original
    assert [sp.Expr.__dict__["sort_key"], sp.Basic.__dict__["sort_key"]] == keys


def _random_expression(rng, depth, atoms):
    """A random sum, product, power, negation or Heaviside switch of ``atoms``."""
    if depth == 0 or rng.random() < 0.2:
        return atoms[rng.integers(len(atoms))]
    kind = rng.random()
    if kind < 0.7:
        count = rng.integers(2, 5) if kind < 0.35 else rng.integers(2, 4)
        terms = [_random_expression(rng, depth - 1, atoms) for _ in range(count)]
        return sp.Add(*terms) if kind < 0.35 else sp.Mul(*terms)
    if kind < 0.8:
        exponent = [-1, 2, -2, sp.Rational(1, 2), 3][rng.integers(5)]
        return sp.Pow(_random_expression(rng, depth - 1, atoms), exponent)
    if kind < 0.9:
        return -_random_expression(rng, depth - 1, atoms)
    argument = _random_expression(rng, depth - 1, atoms)
    return sp.Heaviside(argument, 0) if argument.is_real else argument


def test_count_operations_is_count_ops():
    """count_operations gives SymPy's count_ops, summed: on the cases its rules single out
    (negated terms and products, numerators and denominators, a rational times a sum kept
    whole, Floats, functions, conditions) and on random expressions, with and without
    SymPy distributing numbers over sums; a shared subexpression is counted at each use."""
    from sympy.core.parameters import distribute

    x, y, z, q = sp.symbols("x y z q", real=True)
    with distribute(False):
        whole = [sp.Mul(-2, x + y), sp.Mul(-1, x + y), sp.Mul(2, x - y),
                 sp.Mul(-sp.Rational(1, 2), x - y), sp.Mul(-0.68, x - y),
                 sp.Mul(sp.Rational(3, 2), x + y), sp.Mul(-2, x - y),
                 sp.Mul(-3, sp.Mul(2, x - y, evaluate=False), evaluate=False)]
        whole += [sp.Add(x, whole[-2]), sp.Add(y, whole[-1])]
    cases = whole + [x + whole[0], y + whole[1], sp.Add(-x, -whole[0]), -x, -x - y, -x + y,
                     x - y, x / y, -x / y, -1 / y, 2 / x, -2 / x, x ** -2, -x ** -2, x / 2,
                     -x / 2, -3 * x / 2, sp.sqrt(x), 1 / sp.sqrt(x), -2.5 * sp.cos(x + y),
                     sp.Float(-2.5), sp.Rational(-1, 3), sp.Integer(-4), sp.Integer(1),
                     2 * sp.Heaviside(x, 0) - sp.Heaviside(-x, 0),
                     sp.Piecewise((x, x > 0), (-y, True)), sp.atan2(-y, x) - 1, sp.exp(-x) * y,
                     sp.E, sp.Max(x, y) + 1, x ** y, x ** (-2 * y), 1.0 * x, -1.0 * x,
                     3 * x / (y * z ** 2), -x * y / (z + 1), sp.Abs(x - y), x > y]
    for case in cases:
        assert count_operations([case]) == sp.count_ops(case), sp.srepr(case)
    rng = np.random.default_rng(3)
    atoms = [x, y, z, sp.sin(q), sp.cos(q), sp.Integer(2), sp.Rational(1, 2), sp.Float(0.68),
             sp.Integer(-1), sp.Rational(-3, 2), sp.Float(-1.25)]
    for i in range(600):
        with distribute(bool(i % 2)):
            expression = _random_expression(rng, 3, atoms)
        assert count_operations([expression]) == sp.count_ops(expression), sp.srepr(expression)
    shared = sp.sin(q) * x + 2
    assert count_operations([shared * y - shared, shared]) == \
        sp.count_ops(shared * y - shared) + sp.count_ops(shared)


def test_memoised_minus_sign_is_sympys():
    """Under the memo, sums and products say whether a minus sign can be extracted as SymPy
    does (sums with more, fewer and as many negative terms as positive ones, numbers of every
    kind, random expressions, each asked twice), and the methods are restored on leaving,
    even on an error."""
    x, y, z = sp.symbols("x y z", real=True)
    rng = np.random.default_rng(8)
    atoms = [x, y, z, sp.sin(x), sp.Integer(-1), sp.Rational(1, 2), sp.Float(-0.68),
             sp.Float(1.25), -x, -2 * y]
    cases = [x - y, y - x, -x - y + z, x - 1, 1 - x, 3 - sp.sqrt(2), sp.sqrt(2) - 3,
             -x * y, 2.5 * x * z, sp.Float(-0.5) * (x - y)]
    cases += [_random_expression(rng, 3, atoms) for _ in range(400)]
    cases = [e for e in cases if e.is_Add or e.is_Mul]
    expected = [e.could_extract_minus_sign() for e in cases]
    assert True in expected and False in expected
    originals = {cls: cls.__dict__["could_extract_minus_sign"] for cls in (sp.Add, sp.Mul)}
    with memoised_minus_sign():
        assert all(cls.__dict__["could_extract_minus_sign"] is not f
                   for cls, f in originals.items())
        for _ in range(2):  # filled, then from the memo
            assert [e.could_extract_minus_sign() for e in cases] == expected
    with pytest.raises(RuntimeError):
        with memoised_minus_sign():
            raise RuntimeError
    assert all(cls.__dict__["could_extract_minus_sign"] is f for cls, f in originals.items())


def test_shared_trig_names_are_name_trigs_own():
    """With the rebuilt nodes shared between calls, name_trig names every sin and cos as it
    does call by call: textbook names (``c1``, ``s23``) shared, and a numbered one (``s_0``,
    an angle that is not a sum of joint variables) numbered in each call's own order, so
    that a subexpression holding it, met again in a call that numbers it otherwise, gets that
    call's name; the memo is dropped on leaving, even on an error."""
    q1, q2, x = sp.symbols("q1 q2 x", real=True)
    joints = (q1, q2)
    shared = x * sp.sin(q1 + 0.3) + sp.cos(q1) * sp.sin(q1 + q2)
    calls = [[shared, shared * sp.cos(q2)],
             [sp.sin(x) * x + shared, shared ** 2],  # s_0 of the first is s_1 here
             [shared - sp.cos(q1 + 0.5), sp.cos(q1) * x],
             [shared * sp.sin(q2 + 0.1)]]
    expected = [name_trig(expressions, joints) for expressions in calls]
    assert expected[0][1][0] == (sp.Symbol("c1", real=True), sp.cos(q1))
    assert sp.Symbol("s_1", real=True) in expected[1][0][1].free_symbols
    with shared_trig_names():
        for _ in range(2):  # filled, then from the memo
            got = [name_trig(expressions, joints) for expressions in calls]
            assert [(list(map(sp.srepr, e)), t) for e, t in got] == \
                [(list(map(sp.srepr, e)), t) for e, t in expected]
        with shared_trig_names():  # entered again: the same memo
            assert name_trig(calls[1], joints) == expected[1]
    with pytest.raises(RuntimeError):
        with shared_trig_names():
            raise RuntimeError
    assert name_trig(calls[1], joints) == expected[1]


def test_memos_are_by_identity_and_hold_their_objects():
    """The memos key an expression by the object: an equal copy built apart (SymPy's cache
    cleared in between) gets SymPy's values too, and an object dropped after its lookup is held
    by the memo, so a new expression that could take its id never gets its values."""
    from sympy.core.cache import clear_cache

    x, y = sp.symbols("x y", real=True)

    def sum_of(i):
        return sp.Add(sp.Mul(i + 2, sp.sin(x)), sp.Mul(y, sp.cos(x + y), i + 1), i * x * y)

    def product_of(i):  # alone, the product in the sum
        return sp.Mul(y, sp.cos(x + y), i + 1)

    lookups = [(memoised_term_order, lambda e: e.sort_key()),
               (memoised_term_order, lambda e: e.as_ordered_terms()),
               (memoised_free_symbols, lambda e: e.free_symbols),
               (memoised_is_number, lambda e: e.is_number),
               (memoised_derivatives, lambda e: e.diff(x)),
               (memoised_minus_sign, lambda e: e.could_extract_minus_sign()),
               (memoised_ordering, lambda e: _node_count(e)),
               (memoised_ordering, lambda e: list(ordered([e, x * e]))),
               (memoised_sympy, lambda e: count_operations([e]))]
    for (memoised, value), make in itertools.product(lookups, (sum_of, product_of)):
        expected = [value(make(i)) for i in range(60)]
        with memoised():
            first = make(3)
            clear_cache()
            copy = make(3)
            assert copy == first and copy is not first
            assert value(first) == value(copy) == expected[3]
            del first, copy
            for i in range(60):  # each built, looked up and dropped, SymPy's cache with it
                clear_cache()
                assert value(make(i)) == expected[i]
    replace = shared_replacer({sp.sin(x): y})
    clear_cache()
    assert replace(sum_of(5)) == sum_of(5).xreplace({sp.sin(x): y})


def _rebuild_pool():
    """Arguments of sums and products, and what to replace in them: like terms, powers of one
    base, numbers in every place (the identities, a Float one, infinities, I), numeric powers,
    nested sums and products, functions."""
    x, y, z = sp.symbols("x y z", real=True)
    leaves = [x, y, z, 2 * x, -x, x * y, 0.5 * x * y, x ** 2, 1 / x, sp.sqrt(x), sp.sin(x),
              sp.cos(y), sp.exp(x), sp.exp(y), sp.Heaviside(z), x + y, 2 * x + 1, -y + 0.25 * z,
              sp.S.Zero, sp.S.One, sp.S.NegativeOne, sp.Integer(2), sp.Float(0.5), sp.Float(1.0),
              sp.Float(0.0), sp.Rational(1, 3), sp.sqrt(2), sp.pi, sp.I, sp.oo, sp.Pow(2, x),
              sp.sin(x) ** 2, sp.cos(y) * sp.sin(x)]
    mappings = [{sp.sin(x): sp.Symbol("s1", real=True), sp.cos(y): sp.Symbol("c2", real=True)},
                {x: sp.Float(0.158), y: sp.S.Zero}, {x: sp.S.One, z: sp.Float(-2.0)},
                {x: y}, {x: y + z}, {y: 2 * x * z}, {sp.sin(x): sp.S.Zero},
                {x: sp.Symbol("t0", real=True), z: sp.Rational(3, 2)}, {x: 0}]
    return leaves, mappings


def _drawn_arguments(rng, leaves, count):
    """``count`` draws of (Add or Mul, 2 to 4 arguments from ``leaves``); every other draw, on
    average, the arguments as a canonical node of the drawn ones holds them (draws whose node
    is no sum or product, or that SymPy cannot build, are left out). SymPy's cache is cleared
    before each node is built."""
    from sympy.core.cache import clear_cache

    for _ in range(count):
        cls = (sp.Add, sp.Mul)[rng.integers(2)]
        args = tuple(leaves[i] for i in rng.integers(len(leaves), size=rng.integers(2, 5)))
        if rng.integers(2):
            clear_cache()
            try:
                node = cls(*args)
            except (TypeError, ValueError, NotImplementedError):
                continue  # an order term SymPy cannot combine with the others
            if node.__class__ is not cls:
                continue
            args = node.args
        yield cls, args


def test_canonical_rebuild_is_sympys_constructor():
    """Where _canonical_rebuild makes a sum or product itself, it is what Add or Mul makes of the
    same arguments, argument for argument in the same order (srepr); it declines (None) where
    the constructor would combine, fold or distribute, and it does build many."""
    from kr16_models.generator.kernel import _canonical_rebuild

    rng = np.random.default_rng(5)
    leaves, _ = _rebuild_pool()
    built = 0
    for cls, args in _drawn_arguments(rng, leaves, 4000):
        for distributing in (True, False):
            with distribute(distributing):
                fast = _canonical_rebuild(cls, args)
                if fast is not None:
                    built += 1
                    assert sp.srepr(fast) == sp.srepr(cls(*args)), (cls, args)
    assert built > 1000


def test_direct_flatten_builds_what_sympys_constructors_build():
    """Under direct_flatten every sum and product is what SymPy's Add and Mul build of the same
    arguments, argument for argument in the same order (srepr, SymPy's cache cleared before
    each so that neither side returns the other's node), with and without distributing numbers
    over sums: for arguments as a canonical node holds them and for arbitrary ones, among them
    unevaluated powers (which flatten evaluates), an interval and an order term. The direct
    path does serve many of them, and SymPy's flatten is back on leaving, also after an
    error."""
    from sympy.calculus.accumulationbounds import AccumBounds
    from sympy.core.cache import clear_cache

    from kr16_models.generator.kernel import _nothing_to_combine, direct_flatten

    x, y, _ = sp.symbols("x y z", real=True)
    leaves, _ = _rebuild_pool()
    leaves += [sp.Pow(x ** 2, 3, evaluate=False), sp.Pow(x, 0, evaluate=False),
               sp.Pow(x * y, 2, evaluate=False), sp.Pow(sp.sin(x), 1, evaluate=False),
               sp.Pow(x, y), sp.Pow(x, y + 1), AccumBounds(-1, 1), sp.Order(x), sp.zoo]
    originals = {cls: cls.__dict__["flatten"] for cls in (sp.Add, sp.Mul)}
    rng = np.random.default_rng(11)
    direct = 0
    for cls, args in _drawn_arguments(rng, leaves, 3000):
        for distributing in (True, False):
            with distribute(distributing):
                clear_cache()
                try:
                    expected = sp.srepr(cls(*args))
                except (TypeError, ValueError, NotImplementedError) as error:
                    expected = type(error)
                with direct_flatten():
                    clear_cache()
                    try:
                        got = sp.srepr(cls(*args))
                    except (TypeError, ValueError, NotImplementedError) as error:
                        got = type(error)
                    direct += _nothing_to_combine(cls, [a for a in args
                                                        if a is not cls.identity]) is not None
                assert got == expected, (cls, args, distributing)
    assert direct > 1000
    assert all(cls.__dict__["flatten"] is original for cls, original in originals.items())
    with pytest.raises(RuntimeError):
        with direct_flatten():
            assert sp.Mul.__dict__["flatten"] is not originals[sp.Mul]
            raise RuntimeError
    assert all(cls.__dict__["flatten"] is original for cls, original in originals.items())


def test_shared_replacer_is_xreplace_built_by_sympys_constructors():
    """shared_replacer rebuilds each node as SymPy's constructors build it from the replaced
    arguments (srepr of xreplace, with and without distributing numbers over sums), for
    replacements that keep the terms apart (trig names) and ones that merge or fold them."""
    rng = np.random.default_rng(7)
    leaves, mappings = _rebuild_pool()
    # Finite under every mapping (no 1/x: shared_replacer takes a zero factor as zero).
    finite = [e for e in leaves if e not in (sp.oo, sp.I) and not e.has(sp.Pow(leaves[0], -1))]
    for _ in range(300):
        terms = [sp.Mul(*(finite[i] for i in rng.integers(len(finite), size=rng.integers(1, 4))))
                 for _ in range(rng.integers(1, 5))]
        expr = sp.Add(*terms) * finite[rng.integers(len(finite))] + terms[0] ** 2
        for mapping in mappings:
            for distributing in (True, False):
                with distribute(distributing):
                    assert (sp.srepr(shared_replacer(mapping)(expr))
                            == sp.srepr(expr.xreplace(mapping))), (expr, mapping)


def test_class_iterable_is_sympys():
    """Under class_iterable the CSE's iterable gives SymPy's answer for SymPy's nodes, its
    containers, matrices, and Python objects, with and without exclusions; SymPy's function is
    back on leaving, also after an error."""
    from sympy.simplify import cse_main

    x, y = sp.symbols("x y")
    items = [x, x + y, x * y, sp.sin(x), sp.Integer(3), sp.Float(0.5), sp.Tuple(x, y),
             sp.Dict({x: y}), sp.FiniteSet(1, 2), sp.ImmutableMatrix([[x, y]]), sp.Eq(x, y),
             sp.Piecewise((x, x > 0), (y, True)), [x], (x,), {x}, {x: 1}, "x", 3, None,
             (i for i in range(2)), sp.Add, sp.Lambda(x, x + 1)]
    original = cse_main.iterable

    def answers():
        return [(original(i), original(i, exclude=None), original(i, exclude=(sp.Tuple,)))
                for i in items]

    expected = answers()
    with class_iterable():
        assert cse_main.iterable is not original
        for _ in range(2):  # found, then remembered
            got = [(cse_main.iterable(i), cse_main.iterable(i, exclude=None),
                    cse_main.iterable(i, exclude=(sp.Tuple,))) for i in items]
            assert [g for g, i in zip(got, items) if not inspect.isgenerator(i)] == \
                [e for e, i in zip(expected, items) if not inspect.isgenerator(i)]
    assert cse_main.iterable is original
    with pytest.raises(RuntimeError):
        with class_iterable():
            raise RuntimeError
    assert cse_main.iterable is original


def test_shared_finite_sets_are_sympys():
    """Under shared_finite_sets a FiniteSet of Python ints is SymPy's (elements, order, type)
    and made once per tuple, so that two functions share their nargs; a set of anything else
    is SymPy's, built each time; SymPy's constructor is back on leaving, also after an error."""
    from sympy.sets.sets import FiniteSet

    x = sp.Symbol("x")
    original = FiniteSet.__dict__["__new__"]
    cases = [(1, 2), (2, 1), (3,), (0, 5, 2), (x, 1), (sp.Integer(1), 2), (True, 2), (1.5, 2)]
    expected = [sp.srepr(FiniteSet(*c)) for c in cases]
    with shared_finite_sets():
        assert [sp.srepr(FiniteSet(*c)) for c in cases] == expected
        assert FiniteSet(1, 2) is FiniteSet(1, 2)
        assert FiniteSet(x, 1) is not FiniteSet(x, 1)
        assert sp.Heaviside(x + 1).nargs is sp.Heaviside(x + 2).nargs
        assert sp.Heaviside(x + 1).nargs == FiniteSet(1, 2)
    assert FiniteSet.__dict__["__new__"] is original
    with pytest.raises(RuntimeError):
        with shared_finite_sets():
            raise RuntimeError
    assert FiniteSet.__dict__["__new__"] is original


def test_fewer_collections_sets_and_restores_the_collector_thresholds():
    """Inside fewer_collections the first threshold is COLLECTION_THRESHOLD, the others kept;
    on leaving, the thresholds are what they were, also after an error; generate runs in it."""
    import gc

    from kr16_models.generator import pipeline

    before = gc.get_threshold()
    with pipeline.fewer_collections():
        assert gc.get_threshold() == (pipeline.COLLECTION_THRESHOLD, *before[1:])
        assert pipeline.COLLECTION_THRESHOLD > before[0]
    assert gc.get_threshold() == before
    with pytest.raises(RuntimeError):
        with pipeline.fewer_collections():
            raise RuntimeError
    assert gc.get_threshold() == before
    seen = []
    real = pipeline._generate
    try:
        pipeline._generate = lambda description, progress: seen.append(gc.get_threshold())
        pipeline.generate(None)
    finally:
        pipeline._generate = real
    assert seen == [(pipeline.COLLECTION_THRESHOLD, *before[1:])]
    assert gc.get_threshold() == before


def test_product_is_sympys_matrix_product():
    """product(A, B) is A * B entry for entry, as SymPy builds it (srepr): zeros, Floats whose
    terms share their symbols (summed in the same order), sums and rows or columns of zeros;
    and cross(a, b) is a.cross(b)."""
    rng = np.random.default_rng(11)
    x, y, z = sp.symbols("x y z", real=True)
    pool = [sp.S.Zero, sp.S.Zero, sp.Float(0.0), sp.Float(0.1), sp.Float(-0.3), sp.Integer(2),
            x, 0.7 * x, -0.2 * x, x + y, sp.sin(z) * y, 0.5 * sp.cos(x) - y]
    for _ in range(200):
        m, k, n = rng.integers(1, 5, size=3)
        A = sp.Matrix(m, k, [pool[i] for i in rng.integers(len(pool), size=m * k)])
        B = sp.Matrix(k, n, [pool[i] for i in rng.integers(len(pool), size=k * n)])
        expected, got = A * B, product(A, B)
        assert got.shape == expected.shape
        assert [sp.srepr(e) for e in got] == [sp.srepr(e) for e in expected]
        a, b = (sp.Matrix([pool[i] for i in rng.integers(len(pool), size=3)]) for _ in "ab")
        assert [sp.srepr(e) for e in cross(a, b)] == [sp.srepr(e) for e in a.cross(b)]


def test_direct_number_methods_are_sympys():
    """Under direct_number_methods, complex() of Floats (of every size and precision, signed
    zeros, infinities and nan), Integers (either side of 2**53) and Rationals, a Float's hash
    and its equality with every kind of number give what SymPy gives, bit for bit, and the
    sums they order come out in SymPy's order; the methods are SymPy's again on leaving, also
    after an error."""
    rng = np.random.default_rng(11)
    floats = [sp.Float(v) for v in (0.0, -0.0, 2.5, -1e-300, 1e300, -7.25, 0.1, float("inf"),
                                    float("-inf"), float("nan"), 5e-324)]
    floats += [sp.Float("0.1", 30), sp.Float("1e-40", 60), sp.Float(1, 3), sp.Float(2.5, 100)]
    floats += [sp.Float(v) for v in rng.normal(0.0, 1e3, 200)]
    floats += [sp.Float(str(v), int(d)) for v, d in zip(rng.normal(0.0, 1.0, 100),
                                                        rng.integers(5, 60, 100))]
    rationals = [sp.Integer(0), sp.Integer(-3), sp.Integer(2) ** 80 + 1, sp.Integer(2) ** 53,
                 -sp.Integer(2) ** 53 - 1, sp.Integer(2) ** 54 + 1, sp.Rational(1, 3),
                 sp.Rational(-2, 7), sp.Rational(10 ** 30 + 7, 3 ** 40), sp.S.Half]
    rationals += [sp.Rational(int(p), int(q)) for p, q in zip(rng.integers(-10 ** 9, 10 ** 9, 200),
                                                              rng.integers(1, 10 ** 9, 200))]
    rationals += [sp.Integer(int(p)) for p in rng.integers(-2 ** 62, 2 ** 62, 100)]
    others = [sp.S.NaN, sp.S.Infinity, sp.S.NegativeInfinity, sp.pi, 2.5, 0, "x"]
    x, y = sp.symbols("x y", real=True)
    sums = [c * x + d * y + e for c, d, e in zip(floats[:60], rationals[:60], floats[60:120])]

    def bits(z):
        return (np.float64(z.real).tobytes(), np.float64(z.imag).tobytes())

    def observed():
        return ([bits(complex(n)) for n in floats + rationals],
                [hash(f) for f in floats],
                [[f == g for g in floats + rationals + others] for f in floats[:40]],
                [f != floats[0] for f in floats],
                [[sp.srepr(t) for t in e.as_ordered_terms()] for e in sums])

    expected = observed()
    assert len(set(expected[1])) > 300
    with direct_number_methods():
        assert "__complex__" in sp.Float.__dict__ and "__complex__" in sp.Integer.__dict__
        for _ in range(2):  # the hash computed, then kept
            assert observed() == expected
        assert sp.Float(0.5) == sp.Float(0.5) and sp.Float(0.5) != sp.Float(0.5, 30)
    with pytest.raises(RuntimeError):
        with direct_number_methods():
            raise RuntimeError
    assert "__complex__" not in sp.Float.__dict__ and "__complex__" not in sp.Integer.__dict__
    assert observed() == expected


def _printed_expressions():
    """Expressions of every kind the printers meet, and some they never do: numbers of each
    sign and type, sums, products with negative and fractional coefficients, powers, functions,
    conditionals, relationals and logic, an unevaluated product."""
    x, y, z = sp.symbols("x y z", real=True)
    f = sp.Function("f")
    numbers = [sp.Integer(3), sp.Integer(-3), sp.Rational(2, 7), sp.Rational(-2, 7), sp.Float(0.25),
               sp.Float(-0.25), sp.S.Zero, sp.S.One, sp.S.NegativeOne, sp.S.Half, sp.pi,
               sp.sqrt(2), -sp.sqrt(2) / 2, sp.S.Infinity, sp.S.NegativeInfinity]
    expressions = numbers + [x, -x, x + y, x - y, -x - y, 2 * x, -2 * x, x / y, -x / (y * z),
                             x ** 2, x ** -2, (x + y) ** 3, 1 / (x + y), sp.sqrt(x + y),
                             1 / sp.sqrt(x), x ** sp.Rational(3, 2), sp.Float(-0.68) * (x + y),
                             sp.Mul(sp.Float(0.68), x + y, evaluate=False), sp.sin(x) * sp.cos(y),
                             -sp.sin(x + y), sp.atan2(x, -y), f(x) + 1, sp.Abs(x) - y,
                             sp.Piecewise((x, x > 0), (-y, True)), sp.Heaviside(-x) * y,
                             sp.sign(x) * -3, x < y, sp.And(x < y, y > 0), sp.Not(x > 0),
                             sp.Max(x, y), sp.exp(-x) / 2, sp.Matrix([[x, -y]])]
    expressions += [a * b for a, b in itertools.product(numbers[:10], [x, x + y, x * y])]
    return expressions


def test_class_precedence_is_sympys():
    """Under class_precedence every item has the precedence SymPy gives it (SymPy's numbers,
    symbols, sums, products, powers, functions, relationals, classes, Python objects), and the C
    and LaTeX printers print the same text; SymPy's function is back on leaving, also after an
    error."""
    from sympy.printing import precedence as module
    from sympy.printing import str as str_printer

    items = _printed_expressions() + [sp.Add, sp.Symbol, 3, -2.5, "x", None, (1, 2)]
    items += [a for e in _printed_expressions() if isinstance(e, sp.Basic) for a in e.args]

    def c_text(e):
        try:
            return KernelPrinter().doprint(e)
        except Exception as error:  # no C form (f(x), a matrix): the same error each time
            return type(error).__name__

    def observed():
        return ([module.precedence(e) for e in items],
                [module.precedence_traditional(e) for e in items],
                [c_text(e) for e in items if isinstance(e, sp.Basic)],
                [sp.latex(e) for e in items if isinstance(e, sp.Basic)])

    original = module.precedence
    expected = observed()
    assert set(expected[0]) >= {module.PRECEDENCE[k] for k in ("Add", "Mul", "Pow", "Atom")}
    with class_precedence():
        assert module.precedence is not original and str_printer.precedence is module.precedence
        for _ in range(2):  # the rules found, then kept
            assert observed() == expected
    assert module.precedence is original and str_printer.precedence is original
    with pytest.raises(RuntimeError):
        with class_precedence():
            raise RuntimeError
    assert module.precedence is original and observed() == expected


def test_kernel_printer_text_is_doprint():
    """KernelPrinter.text, the C printer's shortcut, prints what doprint prints (conditionals
    of several lines, constants, Python numbers), and fails where doprint fails."""
    printer = KernelPrinter()
    items = [e for e in _printed_expressions() if not isinstance(e, sp.Matrix)]
    items += [0.5, 2, sp.Piecewise((sp.Symbol("x"), sp.Symbol("x") > 1), (0, True)) + 1]
    printable = 0
    for e in items:
        try:
            expected = printer.doprint(e)
        except Exception as error:  # what doprint raises, text raises
            with pytest.raises(type(error)):
                printer.text(e)
            continue
        printable += 1
        assert printer.text(e) == expected, e
    assert printable > 60
    with pytest.raises(PrintMethodNotImplementedError, match=r"Unsupported by .*: re\b"):
        printer.text(sp.re(sp.Symbol("w")))  # no C form, as doprint says


def test_kernel_printer_prints_each_symbol_as_sympy_does():
    """The C printer keeps the text of each symbol it printed; that text is SymPy's C99
    printer's, also for a C keyword (SymPy appends its suffix) and a dereferenced symbol, and
    the same at every use, alone or inside an expression."""
    from sympy.printing.c import C99CodePrinter

    x, keyword, pointer = sp.Symbol("x1"), sp.Symbol("double"), sp.Symbol("p")
    for settings in (None, {"dereference": {pointer}}):
        ours, sympys = KernelPrinter(settings), C99CodePrinter(settings)
        for _ in range(2):
            for symbol in (x, keyword, pointer):
                assert ours.text(symbol) == sympys.doprint(symbol), (symbol, settings)
            assert ours.text(keyword * x + pointer) == sympys.doprint(keyword * x + pointer)
        assert set(ours._symbols) == {x, keyword, pointer}
    assert KernelPrinter().text(keyword) == "double_"


def test_direct_float_facts_are_sympys():
    """Under direct_float_facts a Float's zero, sign and finiteness are what SymPy's assumptions
    say, and the properties are SymPy's again on leaving, also after an error."""
    floats = [sp.Float(v) for v in (0.0, -0.0, 2.5, -1e-300, 1e300, -7.25)]
    floats.append(sp.Float("1e-40", 60))
    facts = ["is_zero", "is_finite", "is_infinite", "is_negative", "is_positive",
             "is_extended_negative", "is_extended_positive", "is_nonzero", "is_real"]
    expected = [[getattr(sp.Float(f), fact) for fact in facts] for f in floats]
    with direct_float_facts():
        assert "is_zero" in sp.Float.__dict__
        assert [[getattr(sp.Float(f), fact) for fact in facts] for f in floats] == expected
    assert "is_zero" not in sp.Float.__dict__
    with pytest.raises(RuntimeError):
        with direct_float_facts():
            raise RuntimeError
    assert "is_zero" not in sp.Float.__dict__
    assert [[getattr(sp.Float(f), fact) for fact in facts] for f in floats] == expected
