"""The generator's inverse kinematics: the equation-type recogniser on textbook equations, the
spherical-wrist and UR-family detection, arms without a closed form, reproducibility."""

import hashlib
import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
import sympy as sp

from kr16_models.generator.description import load
from kr16_models.generator.inverse_kinematics import (InverseKinematics, NotRecognised,
                                          ParallelAxesInverseKinematics, Type2, Type3, Type8,
                                          classify, classify_system, classify_type8,
                                          closed_form_solver, inverse_kinematic_kernels,
                                          inverse_kinematics_kind, parallel_axes,
                                          spherical_wrist)
from kr16_models.generator.models import Models

ROOT = Path(__file__).resolve().parent.parent
x, y, X, Y, Z, Z1, Z2 = sp.symbols("x y X Y Z Z1 Z2", real=True)
t1, t2 = sp.symbols("t1 t2", real=True)


def numeric(expr, values):
    return float(sp.sympify(expr).subs(values).evalf(30))


def test_type2_roots_solve_the_equation():
    equation = 0.3 * sp.sin(x) - 0.7 * sp.cos(x) - 0.2
    kind = classify(equation, x)
    assert isinstance(kind, Type2)
    assert (kind.X, kind.Y, kind.Z) == (sp.Float(0.3), sp.Float(-0.7), sp.Float(0.2))
    assert numeric(kind.discriminant, {}) == pytest.approx(0.3 ** 2 + 0.7 ** 2 - 0.2 ** 2)
    angles = [numeric(root.angle, {}) for root in kind.roots()]
    for a in angles:
        assert 0.3 * np.sin(a) - 0.7 * np.cos(a) == pytest.approx(0.2, abs=1e-14)
    assert abs(np.sin(angles[0] - angles[1])) > 0.1            # two distinct roots


def test_type2_with_zero_right_side_has_roots_pi_apart():
    kind = classify(X * sp.sin(x) + Y * sp.cos(x), x)
    first, second = kind.roots()
    values = {X: 0.4, Y: -1.3}
    a, b = numeric(first.angle, values), numeric(second.angle, values)
    assert np.cos(a - b) == pytest.approx(-1.0)
    assert 0.4 * np.sin(a) - 1.3 * np.cos(a) == pytest.approx(0.0, abs=1e-15)


def test_type3_system_and_dependent_equations():
    kind = classify_system(2 * sp.sin(x) + sp.cos(x) - Z1, sp.sin(x) - 3 * sp.cos(x) - Z2, x)
    assert isinstance(kind, Type3) and kind.determinant == -7
    angle = 0.83
    values = {Z1: 2 * np.sin(angle) + np.cos(angle), Z2: np.sin(angle) - 3 * np.cos(angle)}
    assert numeric(kind.root().angle, values) == pytest.approx(angle, abs=1e-14)
    with pytest.raises(NotRecognised, match="dependent"):
        classify_system(sp.sin(x) + sp.cos(x) - Z1, 2 * sp.sin(x) + 2 * sp.cos(x) - Z2, x)


@pytest.mark.parametrize("Y1, Y2, orientation, swap", [(0.5, 0.0, 1, False), (0.3, -0.4, -1, True)])
def test_type8_elbow_roots(Y1, Y2, orientation, swap):
    """X C1 + Y1 C12 - Y2 S12 = Z1, X S1 + Y1 S12 + Y2 C12 = Z2 (a planar arm with a two-length
    forearm), given in either order and orientation: both elbow roots reproduce (Z1, Z2)."""
    Xv = 0.7
    real = Xv * sp.cos(t1) + Y1 * sp.cos(t1 + t2) - Y2 * sp.sin(t1 + t2) - Z1
    imaginary = orientation * (Xv * sp.sin(t1) + Y1 * sp.sin(t1 + t2) + Y2 * sp.cos(t1 + t2) - Z2)
    kind = classify_type8(*((imaginary, real) if swap else (real, imaginary)), t1, t2)
    assert isinstance(kind, Type8)
    a1, a2 = 0.4, 1.1
    z = Xv * np.exp(1j * a1) + (Y1 + 1j * Y2) * np.exp(1j * (a1 + a2))
    values = {Z1: z.real, Z2: z.imag}
    found = []
    for ti, tj, _ in kind.roots():
        b1, b2 = numeric(ti.angle, values), numeric(tj.angle, values)
        w = Xv * np.exp(1j * b1) + (Y1 + 1j * Y2) * np.exp(1j * (b1 + b2))
        assert abs(w - z) < 1e-13
        found.append((b1, b2))
    assert any(abs(np.exp(1j * b1) - np.exp(1j * a1)) < 1e-12 and
               abs(np.exp(1j * b2) - np.exp(1j * a2)) < 1e-12 for b1, b2 in found)


def test_not_recognised():
    with pytest.raises(NotRecognised):
        classify(sp.sin(x) ** 2 + sp.cos(x), x)
    with pytest.raises(NotRecognised):
        classify(y + 1, x)
    with pytest.raises(NotRecognised, match="type 8"):
        classify_type8(sp.cos(t1) + sp.cos(t1 + t2) - Z1, sp.cos(t1) - Z2, t1, t2)


@pytest.mark.parametrize("name", ["kr16", "kr16_arc_hw", "kr16_mdh", "puma560"])
def test_shipped_arms_have_a_spherical_wrist_and_a_closed_form(name):
    description = load(name)
    assert spherical_wrist(description)
    solver = InverseKinematics(description)
    # The wrist centre in frame 6 is on the axis of joint 6, at the flange distance.
    expected = {"kr16": 0.158, "kr16_arc_hw": 0.2, "kr16_mdh": 0.0, "puma560": 0.0}[name]
    assert float(sp.Matrix(solver.wrist_in_frame6).norm()) == pytest.approx(expected)
    assert [k.name for k in inverse_kinematic_kernels(Models(description))] == ["ikine"]


def _arm(tmp_path, convention, rows):
    """A description of a six-joint revolute arm with the given (a, alpha, d) rows."""
    sys.path.insert(0, str(ROOT / "tests"))
    from test_generation import arm_toml

    joints = [("revolute", a, alpha, d, 0, 1) for a, alpha, d in rows]
    path = tmp_path / "arm6.toml"
    path.write_text(arm_toml("arm6", convention, joints))
    return load(path)


def test_wrist_detection_from_the_dh_rows(tmp_path):
    kuka = [(0.26, "-pi/2", 0.675), (0.68, 0, 0), (0.035, "pi/2", 0), (0, "-pi/2", 0.67),
            (0, "pi/2", 0), (0, 0, 0.158)]
    assert spherical_wrist(_arm(tmp_path, "standard", kuka))
    offset = list(kuka)
    offset[4] = (0, "pi/2", 0.05)                    # d5 != 0: axes 4-5 and 5-6 miss each other
    assert not spherical_wrist(_arm(tmp_path, "standard", offset))
    parallel = list(kuka)
    parallel[3] = (0, 0, 0.67)                       # axes 4 and 5 parallel
    assert not spherical_wrist(_arm(tmp_path, "standard", parallel))
    modified = [(0, 0, 0.675), (0.26, "-pi/2", 0), (0.68, 0, 0), (0.035, "pi/2", 0.67),
                (0, "-pi/2", 0), (0, "pi/2", 0)]
    assert spherical_wrist(_arm(tmp_path, "modified", modified))
    modified[5] = (0.1, "pi/2", 0)                   # a5 != 0 (row 6 holds a5)
    assert not spherical_wrist(_arm(tmp_path, "modified", modified))


def test_the_ur5_is_of_the_ur_family():
    description = load("ur5")
    assert parallel_axes(description) and not spherical_wrist(description)
    solver = closed_form_solver(description)
    assert isinstance(solver, ParallelAxesInverseKinematics)
    assert inverse_kinematics_kind(solver) == "closed form (UR family)"
    # The wrist point (origin of frame 5) is d6 behind the flange on the axis of joint 6.
    assert [float(x) for x in solver.wrist_in_frame6] == [0.0, 0.0, -0.0823]
    # The shoulder equation's constant is the offset of the arm's plane, d4.
    assert float(solver.shoulder.Z) == pytest.approx(0.10915)
    models = Models(description)
    assert [k.name for k in inverse_kinematic_kernels(models)] == ["ikine"]
    assert models.metadata()["inverse_kinematics"]["kind"] == "closed form (UR family)"
    assert "UR family" in models.metadata()["inverse_kinematics"]["reason"]


def test_ur_family_detection_from_the_dh_rows(tmp_path):
    ur10 = [(0, "pi/2", 0.1273), (-0.612, 0, 0), (-0.5723, 0, 0), (0, "pi/2", 0.163941),
            (0, "-pi/2", 0.1157), (0, 0, 0.0922)]
    assert parallel_axes(_arm(tmp_path, "standard", ur10))
    assert ParallelAxesInverseKinematics(_arm(tmp_path, "standard", ur10)).KIND == \
        "closed form (UR family)"
    tilted = list(ur10)
    tilted[1] = (-0.612, "pi/6", 0)                 # axes 2 and 3 not parallel
    assert not parallel_axes(_arm(tmp_path, "standard", tilted))
    assert closed_form_solver(_arm(tmp_path, "standard", tilted)) is None
    offset = list(ur10)
    offset[4] = (0.05, "-pi/2", 0.1157)             # a5 != 0: the wrist point moves with q5
    assert parallel_axes(_arm(tmp_path, "standard", offset))
    with pytest.raises(NotRecognised):
        ParallelAxesInverseKinematics(_arm(tmp_path, "standard", offset))
    assert inverse_kinematics_kind(closed_form_solver(_arm(tmp_path, "standard", offset))) == \
        "numeric only"


def test_arm_without_a_closed_form_gets_no_kernel(tmp_path):
    rows = [(0.26, "-pi/2", 0.675), (0.68, "pi/3", 0), (0.035, "pi/2", 0), (0, "-pi/2", 0.67),
            (0, "pi/2", 0), (0, 0, 0.158)]          # axes 2 and 3 not parallel: no type 8
    description = _arm(tmp_path, "standard", rows)
    assert spherical_wrist(description)
    with pytest.raises(NotRecognised):
        InverseKinematics(description)
    assert inverse_kinematic_kernels(Models(description)) == []


HASH_SCRIPT = """
import hashlib, sys
from kr16_models.generator.description import load
from kr16_models.generator.emit_c import kernel_source
from kr16_models.generator.inverse_kinematics import inverse_kinematic_kernels
from kr16_models.generator.kernel import optimise
from kr16_models.generator.models import Models
models = Models(load(sys.argv[1]))
code = optimise(inverse_kinematic_kernels(models)[0], models.symbols.q)
print(hashlib.sha256(kernel_source("kr16", code, "")[1].encode()).hexdigest())
"""


@pytest.mark.parametrize("name", ["kr16", "ur5"])
def test_ikine_source_does_not_depend_on_hash_seed(name):
    from kr16_models.generator.emit_c import kernel_source
    from kr16_models.generator.kernel import optimise

    models = Models(load(name))
    code = optimise(inverse_kinematic_kernels(models)[0], models.symbols.q)
    here = hashlib.sha256(kernel_source("kr16", code, "")[1].encode()).hexdigest()
    digests = set()
    for seed in ("0", "4242"):
        result = subprocess.run([sys.executable, "-c", HASH_SCRIPT, name], cwd=ROOT,
                                capture_output=True, text=True, timeout=600,
                                env=dict(os.environ, PYTHONHASHSEED=seed))
        assert result.returncode == 0, result.stderr
        digests.add(result.stdout.strip())
    assert digests == {here}
