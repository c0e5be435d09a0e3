"""Numbers as users write them (generator/numbers.py) and what the description accepts.

Snapping to multiples of 15 degrees, numeric angles kept numeric and compact, rotated base and
tool, exact offsets emitted as C99 literals, point masses against the numpy reference, the
singular-M message, optional limits, and the inverse kinematics of an arm the recogniser
cannot solve. Small arms are written to ``tmp_path``; the UR5 and Panda data live in
``tests/data/``.
"""

import dataclasses
import math
from pathlib import Path

import numpy as np
import pytest
import sympy as sp
from sympy.simplify.fu import TR10i

from kr16_models.generator import numbers
from kr16_models.generator.description import DescriptionError, load
from kr16_models.generator.inverse_kinematics import CLOSED_FORM, NUMERIC_ONLY, recognise
from kr16_models.generator.kernel import numpy_function, optimise
from kr16_models.generator.kinematics import fold, time_derivative
from kr16_models.generator.models import Models
from kr16_models.generator.pipeline import generate
from kr16_models import Robot
from kr16_models.model import RobotModel
from kr16_models.reference import dynamics as reference_dynamics
from kr16_models.reference import kinematics as reference_kinematics
from conftest import C_COMPILERS, KERNEL_ATOL, compile_c
from test_generation import arm_toml

DATA = Path(__file__).resolve().parent / "data"
PI = sp.pi


# The snapping rule ---------------------------------------------------------------------------
@pytest.mark.parametrize("text, unit, exact", [
    ("1.5708", "rad", PI / 2),
    ("1.570796327", "rad", PI / 2),
    ("-1.5707963267948966", "rad", -PI / 2),
    ("1.5707963267948968", "rad", PI / 2),     # one unit in the last place off: rule 3
    ("3.14159", "rad", PI),
    ("0.785398", "rad", PI / 4),
    ("1.571", "rad", PI / 2),                  # resolution 5e-4 rad: still snaps
    ("0.5235987755982988", "rad", PI / 6),
    ("2.0943951", "rad", 2 * PI / 3),
])
def test_written_digits_that_round_to_a_multiple_of_15_degrees_snap(text, unit, exact):
    value, snapped = numbers.angle(text, unit)
    assert value == exact and snapped
    # The rule as documented: the exact angle rounded to the written digits is the text.
    digits = len(text.lstrip("-").replace(".", "").lstrip("0"))
    assert float(f"{float(sp.N(exact, 30)):.{digits}g}") == pytest.approx(float(text), abs=1e-15)


@pytest.mark.parametrize("text, unit, exact", [
    ("90.0", "deg", PI / 2), ("-45", "deg", -PI / 4), ("0", "rad", 0), ("-0.0", "rad", 0),
    ("-pi/2", "rad", -PI / 2), ("3*pi/4", "rad", 3 * PI / 4), ("pi", "rad", PI),
])
def test_exact_values_stay_exact_and_are_not_reported_as_snapped(text, unit, exact):
    assert numbers.angle(text, unit) == (exact, False)


@pytest.mark.parametrize("text, unit", [
    ("1.57", "rad"), ("3.14", "rad"), ("0.3", "rad"), ("1", "rad"), ("1e2", "deg"),
    ("89.99", "deg"), ("1.5707", "rad"), ("5*pi/9", "rad"),
])
def test_other_numbers_stay_numeric(text, unit):
    value, snapped = numbers.angle(text, unit)
    assert isinstance(value, sp.Float) and not snapped
    expected = float(sp.N(sp.sympify(text.replace("pi", "pi")), 20)) if "pi" in text else float(text)
    if unit == "deg":
        expected = math.radians(expected)
    assert float(value) == expected
    # Its sine is one number, not a symbolic sin(...).
    assert sp.sin(value).is_Float


def test_lengths_exact_when_integral():
    assert numbers.length("0") == 0 and numbers.length("2.0") == 2
    assert numbers.length("0.4318") == sp.Float("0.4318", 17)
    with pytest.raises(numbers.NumberError):
        numbers.length("nan")


def test_written_float_keeps_its_digits():
    import tomllib

    data = tomllib.loads("a = 1.57080\nb = -1.5707963267948966", parse_float=numbers.WrittenFloat)
    assert data["a"] == 1.5708 and data["a"].text == "1.57080"
    assert numbers.angle(data["b"]) == (-PI / 2, True)


# Descriptions ------------------------------------------------------------------------------
def _arm(tmp_path, joints, name="arm", extra="", **kwargs):
    path = tmp_path / f"{name}.toml"
    text = arm_toml(name, kwargs.pop("convention", "standard"), joints, **kwargs)
    path.write_text(text.replace('\n[tool]', extra + '\n[tool]', 1), encoding="utf-8")
    return path


def test_description_reports_each_snap_with_its_field(tmp_path):
    path = _arm(tmp_path, [("revolute", 0.3, 1.5707963267948966, 0.4, 0, 1),
                           ("revolute", 0.5, 0.0, 0, 3.14159, 1)],
                extra='\n[base]\nrpy_deg = [0.0, 0.0, 45.0]\n')
    description = load(path)
    assert description.joints[0].alpha == PI / 2 and description.joints[1].theta == PI
    assert description.base.rpy[2] == PI / 4
    fields = {field: (written, value) for field, written, value in description.snapped}
    assert fields == {"joints[0].alpha": ("1.5707963267948966 rad", "pi/2"),
                      "joints[1].theta": ("3.14159 rad", "pi")}


def test_prismatic_joint_needs_a_range(tmp_path):
    path = _arm(tmp_path, [("prismatic", 0, 0, 0, 0, 1)])
    path.write_text(path.read_text().replace("range_m = [0.0, 0.5]\n", ""))
    with pytest.raises(DescriptionError, match=r"joints\[0\]\.range_m: .*prismatic joint needs a range"):
        load(path)
    path.write_text(path.read_text().replace('type = "prismatic"', 'type = "prismatic"\nendless = true'))
    with pytest.raises(DescriptionError, match="only a revolute joint can be endless"):
        load(path)


def test_speed_and_acceleration_limits_are_optional(tmp_path):
    path = _arm(tmp_path, [("revolute", 0.3, 0, 0, 0, 1)])
    path.write_text(path.read_text().replace("max_speed_deg_s = 90.0\n", "")
                    .replace("max_accel_deg_s2 = 180.0\n", ""))
    description = load(path)
    assert description.joints[0].max_speed is None and description.joints[0].max_accel is None
    model = RobotModel.from_metadata(Models(description).metadata())
    assert np.isnan(model.qd_max).all() and np.isnan(model.qdd_max).all()
    assert "manifest.json" in generate(description)  # every model, the document included


def test_robot_without_speed_limits_says_so(monkeypatch):
    robot = Robot("kr16")
    speeds = robot.model.qd_max.copy()
    speeds[[1, 4]] = np.nan
    robot.model = dataclasses.replace(robot.model, qd_max=speeds)
    with pytest.raises(ValueError, match=r"qd_max: robot kr16 has no such limit for joint\(s\) "
                                         r"A2, A5; give max_speed_deg_s"):
        robot.qd_max
    np.testing.assert_array_equal(robot.qdd_max, Robot("kr16").qdd_max)


# Numeric angles stay numeric and compact -----------------------------------------------------
THREE_R = [("revolute", 0.3, 0.2, 0.4, 0, 1), ("revolute", 0.5, -1.1, 0.1, 0.25, 1),
           ("revolute", 0.2, 0.7, 0.05, 0, 1)]


def _trig_arguments(expressions):
    return [a.args[0] for e in expressions for a in sp.sympify(e).atoms(sp.sin, sp.cos)]


def test_numeric_twists_fold_no_worse_than_symbolic_ones(tmp_path):
    """With numeric twists every sine and cosine of a constant is one Float, and the models are
    no larger than those of the same arm with the twists as symbols (the general case)."""
    numeric = Models(load(_arm(tmp_path, THREE_R)))
    alphas = sp.symbols("alpha1:4", real=True)
    symbolic_description = dataclasses.replace(numeric.description, joints=tuple(
        dataclasses.replace(j, alpha=a) for j, a in zip(numeric.description.joints, alphas)))
    symbolic = Models(symbolic_description)
    for name in ("pose", "jacobian_frame0"):
        values = list(getattr(numeric.kinematics, name))
        assert all(arg.free_symbols & set(numeric.symbols.q) for arg in _trig_arguments(values))
        general = list(getattr(symbolic.kinematics, name))
        assert sum(map(sp.count_ops, values)) <= sum(map(sp.count_ops, general))
    for name in ("inertia", "gravity"):
        values = list(getattr(numeric.dynamics, name))
        general = list(getattr(symbolic.dynamics, name))
        assert sum(map(sp.count_ops, values)) <= sum(map(sp.count_ops, general))


def test_grouped_fold_is_tr10i():
    """Folding group by group gives exactly what TR10i gives on the whole sum."""
    k = Models(load("kr16")).kinematics
    for T in k.chain[:4]:
        for entry in T[:3, :]:
            product = sp.expand(entry * sp.cos(k.symbols.q[4]) + entry * sp.sin(k.symbols.q[0]))
            assert fold(product) == TR10i(product)


def test_time_derivative_is_the_sum_of_partial_derivatives():
    k = Models(load("puma560")).kinematics
    q, qd = k.symbols.q, k.symbols.qd
    rates = dict(zip(q, qd))
    rng = np.random.default_rng(3)
    for entry in list(k.jacobian_frame0[:, 2]) + list(k.tool_point):
        one_pass = time_derivative(entry, rates)
        summed = sum(entry.diff(v) * r for v, r in rates.items())
        values = {s: rng.uniform(-2, 2) for s in summed.free_symbols | one_pass.free_symbols}
        assert float(one_pass.subs(values)) == pytest.approx(float(summed.subs(values)), abs=1e-12)


def test_large_arm_routes_equal_the_small_arm_routes(tmp_path, monkeypatch):
    """The chain kept as products equals the folded chain, the Jacobian (the derivative of the
    tool point) equals the cross-product rule ``[s_i z_i x (p - o_i); s_i z_i]`` built here
    from the frames, either way, and jdot_qd in one pass equals the sum over the joints."""
    import kr16_models.generator.kinematics as kinematics

    def sum_in_a_product(T):  # a product kept unexpanded: a factor of a term is a sum
        return any(a.is_Add for e in T[:3, :3] for term in sp.Add.make_args(e)
                   for a in sp.Mul.make_args(term))

    description = load(_arm(tmp_path, THREE_R + [("prismatic", 0.1, 0.4, 0.2, 0.3, -1)]))
    monkeypatch.setattr(kinematics, "FOLD_TERMS", 10 ** 6)  # every link folded
    small = Models(description).kinematics
    assert not any(map(sum_in_a_product, small.chain))
    monkeypatch.setattr(kinematics, "FOLD_TERMS", 0)
    monkeypatch.setattr(kinematics, "ONE_PASS_TERMS", 0)
    large = Models(description).kinematics
    assert sum_in_a_product(large.chain[-1])
    rng = np.random.default_rng(4)
    for name in ("pose", "tool_point", "jacobian_frame0", "jdot_qd", "jdot_qd_from_flange"):
        a, b = getattr(small, name), getattr(large, name)
        values = {s: rng.uniform(-1, 1) for s in a.free_symbols | b.free_symbols}
        difference = (a - b).subs(values)
        assert max(abs(float(x)) for x in difference) < 1e-12, name
    for k in (small, large):
        p = k.tool_point
        columns = []
        for joint, (z, o) in zip(description.joints, k.axes):
            z = joint.sign * z
            columns.append(z.cross(p - o).col_join(z) if joint.revolute
                           else z.col_join(sp.zeros(3, 1)))
        rule = sp.Matrix.hstack(*columns)
        values = {s: sp.Float(rng.uniform(-1, 1))
                  for s in rule.free_symbols | k.jacobian_frame0.free_symbols}
        difference = (k.jacobian_frame0 - rule).xreplace(values)
        assert max(abs(float(x)) for x in difference) < 1e-12


def test_arm_kept_as_products_matches_the_reference(tmp_path, monkeypatch):
    """Derived with no fold at all, an arm's kinematic kernels, gravity torques and inverse
    dynamics (the numpy form of the straight-line code the C is printed from) equal the
    reference."""
    import kr16_models.generator.kinematics as kinematics

    monkeypatch.setattr(kinematics, "FOLD_TERMS", 0)
    description = load(_arm(tmp_path, THREE_R + [("prismatic", 0.1, 0.4, 0.2, 0.3, -1)]))
    models = Models(description)
    model = RobotModel.from_metadata(models.metadata())
    kernels = {k.name: k for k in models.kernels()}

    def emitted(name):  # the specialised variant's code, first derivation
        return numpy_function(optimise(models.specialised(kernels[name]), models.symbols.q))

    rng = np.random.default_rng(6)
    q = rng.uniform(-1.5, 1.5, (20, 4))
    qd = rng.uniform(-1, 1, (20, 4))
    fkine = emitted("fkine")
    np.testing.assert_allclose(fkine(q)["T"].reshape(-1, 4, 4),
                               [reference_kinematics.fkine(model, x) for x in q],
                               rtol=0, atol=KERNEL_ATOL)
    jacob0 = emitted("jacob0")
    np.testing.assert_allclose(jacob0(q)["J"].reshape(-1, 6, 4),
                               [reference_kinematics.jacob0(model, x) for x in q],
                               rtol=0, atol=KERNEL_ATOL)
    jdot = emitted("jdot_qd")
    np.testing.assert_allclose(jdot(q, qd)["a"].reshape(-1, 6),
                               [reference_kinematics.jdot_qd(model, x, v) for x, v in zip(q, qd)],
                               rtol=0, atol=KERNEL_ATOL)
    # The energy's gradient (the first derivation of Q) and Newton-Euler with a wrench on the
    # tool both go through the chain.
    gravload = emitted("gravload")
    np.testing.assert_allclose(gravload(q)["Q"], [reference_dynamics.gravload(model, x) for x in q],
                               rtol=1e-11, atol=KERNEL_ATOL)
    qdd, f_ext = rng.uniform(-1, 1, (20, 4)), rng.uniform(-5, 5, (20, 6))
    rne = emitted("rne")
    expected = [reference_dynamics.rne(model, *x, f_ext=f) for *x, f in zip(q, qd, qdd, f_ext)]
    np.testing.assert_allclose(rne(q, qd, qdd, f_ext)["tau"], expected, rtol=1e-11,
                               atol=KERNEL_ATOL)


# Emitted C: rotated frames and exact offsets ---------------------------------------------------
def test_rotated_base_and_tool_and_exact_offsets_build_as_c99(tmp_path):
    """A base turned 45 degrees, a tool turned 30 and 60 degrees, theta = 5 pi / 9 and
    alpha = pi: generation succeeds, the C has no M_PI and builds as warning-free C99, and the
    specialised forward kinematics equals the reference."""
    joints = [("revolute", 0.3, "pi", 0.4, "5*pi/9", 1), ("revolute", 0.5, "-pi/2", 0.1, 0, 1),
              ("revolute", 0.2, 0.7, 0.05, 0, -1)]
    path = _arm(tmp_path, joints, extra='\n[base]\nxyz = [0.1, 0.0, 0.2]\nrpy_deg = [0.0, 0.0, 45.0]\n')
    path.write_text(path.read_text().replace("[tool]\n", "[tool]\nrpy_deg = [30.0, 60.0, 0.0]\n"))
    description = load(path)
    files = generate(description)
    out = tmp_path / "out"
    out.mkdir()
    for name, text in files.items():
        (out / name).write_text(text)
        assert "M_PI" not in text, name
    sources = sorted(out.glob("*.c"))
    compile_c(C_COMPILERS[0], sources, None, includes=[out])

    models = Models(description)
    code = optimise(models.specialised(models.kinematic_kernels()[0]), models.symbols.q)
    model = RobotModel.from_metadata(models.metadata())
    rng = np.random.default_rng(5)
    q = rng.uniform(-2, 2, (50, 3))
    T = numpy_function(code)(q)["T"].reshape(-1, 4, 4)
    expected = np.array([reference_kinematics.fkine(model, x) for x in q])
    np.testing.assert_allclose(T, expected, rtol=0, atol=KERNEL_ATOL)
    c, s = math.cos(math.pi / 4), math.sin(math.pi / 4)
    np.testing.assert_allclose(model.base[:3, :3], [[c, -s, 0], [s, c, 0], [0, 0, 1]], atol=1e-16)


# Point masses ------------------------------------------------------------------------------
@pytest.fixture(scope="module")
def ur5():
    description = load(DATA / "ur5_rtb.toml")
    return Models(description)


def test_point_masses_load(ur5):
    d = ur5.description
    assert [j.alpha for j in d.joints] == [PI / 2, 0, 0, PI / 2, -PI / 2, 0]
    assert [field for field, _, _ in d.snapped] == ["joints[0].alpha", "joints[3].alpha",
                                                    "joints[4].alpha"]
    assert d.joints[0].q_min is None and d.joints[0].max_speed is None


@pytest.mark.parametrize("kernel", ["gravload", "rne"])
def test_point_mass_arm_against_the_reference(ur5, kernel):
    """roboticstoolbox's UR5 (point masses, no inertia): gravity torques and inverse dynamics of
    the emitted code against the numpy Newton-Euler reference."""
    models = ur5
    general = {k.name: k for k in models.dynamic_kernels()}[kernel]
    code = optimise(models.specialised(general), models.symbols.q)
    model = RobotModel.from_metadata(models.metadata())
    rng = np.random.default_rng(6)
    q, qd, qdd = (rng.uniform(-3, 3, (40, 6)) for _ in range(3))
    if kernel == "gravload":
        tau = numpy_function(code)(q)["Q"]
        expected = [reference_dynamics.gravload(model, x) for x in q]
    else:
        tau = numpy_function(code)(q, qd, qdd, np.zeros((40, 6)))["tau"]
        expected = [reference_dynamics.rne(model, *x) for x in zip(q, qd, qdd)]
    np.testing.assert_allclose(tau, expected, rtol=1e-11, atol=KERNEL_ATOL)


def test_singular_inertia_matrix_is_named_by_forward_dynamics():
    """A massless last link without rotor inertia moves nothing: M(q) is singular, and accel
    of one state says so instead of returning NaN (a batch keeps the NaN rows)."""
    robot = Robot("kr16")
    parameters = robot.parameters
    parameters[5, :11] = 0.0
    robot.parameters = parameters
    q = robot.random_q(rng=7)
    with pytest.raises(ValueError, match="M\\(q\\) is singular.*moves no mass or inertia"):
        robot.accel(q, np.zeros(6), np.zeros(6))
    assert np.isnan(robot.accel(np.array([q, q]), np.zeros((2, 6)), np.zeros((2, 6)))).all()
    # Kinematics, inverse dynamics and gravity need no inertia on that link.
    assert np.all(np.isfinite(robot.rne(q, np.ones(6), np.ones(6))))


# Inverse kinematics: closed form or numeric, never a traceback -------------------------------
def test_degenerate_wrist_arm_gets_the_numeric_solver(tmp_path):
    """Six revolute joints with a spherical wrist but every a = d = 0: no closed form, the
    other models are generated, and the manifest and metadata say numeric only."""
    joints = [("revolute", 0, alpha, 0, 0, 1)
              for alpha in ("-pi/2", 0, "pi/2", "-pi/2", "pi/2", 0)]
    description = load(_arm(tmp_path, joints, name="degenerate"))
    solver, kind, reason = recognise(description)
    assert solver is None and kind == NUMERIC_ONLY and "spherical wrist" in reason
    models = Models(description)
    assert "ikine" not in [k.name for k in models.kernels()]
    metadata = models.metadata()
    assert metadata["inverse_kinematics"]["kind"] == NUMERIC_ONLY
    assert RobotModel.from_metadata(metadata).inverse_kinematics == NUMERIC_ONLY


def test_a_failing_recogniser_means_numeric_inverse_kinematics(monkeypatch):
    import kr16_models.generator.inverse_kinematics as inverse_kinematics

    def fails(description):
        raise ZeroDivisionError("division by zero")

    monkeypatch.setattr(inverse_kinematics, "InverseKinematics", fails)
    solver, kind, reason = recognise(load("kr16"))
    assert solver is None and kind == NUMERIC_ONLY and "ZeroDivisionError" in reason


def test_shipped_robots_say_which_inverse_kinematics_they_have():
    robot = Robot("kr16")
    assert robot.model.inverse_kinematics == f"{CLOSED_FORM} (spherical wrist)"
    assert "inverse kinematics: closed form (spherical wrist)" in repr(robot)
    assert recognise(load("kr16"))[1] == robot.model.inverse_kinematics


# The PUMA 560 at full precision ----------------------------------------------------------------
def test_puma560_links_are_corkes_values_at_full_precision():
    """The shipped PUMA 560 holds the conversion of Corke's published numbers to 15 significant
    digits (with the torque-neutral completions of links 1 to 3), not rounded to 6 digits."""
    import sys

    sys.path.insert(0, str(Path(__file__).resolve().parent.parent / "tools"))
    try:
        import estimate_dynamics
    finally:
        sys.path.pop(0)
    expected = [estimate_dynamics.corke_to_standard(link)
                for link in estimate_dynamics.puma_consistent()]
    for link, values in zip(load("puma560").links, expected):
        for key, value in values.items():
            written = 0.0 if abs(value) < 1e-12 else float(f"{value:.15g}")
            assert getattr(link, key) == written, key
            assert abs(written - value) <= 1e-14 * abs(value), key
    # Full precision: some values differ from their 6-digit rounding (as shipped before).
    assert any(getattr(link, key) != float(f"{getattr(link, key):.6g}")
               for link in load("puma560").links for key in ("XX", "ZZ", "Ia", "Fv"))
    # Corke's link 3 as published breaks the triangle inequality; the correction keeps it.
    assert estimate_dynamics.puma_links(raw=True)[1]
