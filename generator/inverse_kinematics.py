"""Closed-form inverse geometric model (MGI) by Paul's method: arms with a spherical wrist
(decoupled at the wrist centre) and arms of the UR family (axes 2, 3 and 4 parallel).

:func:`recognise` picks the family: :class:`InverseKinematics` (below) for a spherical wrist,
:class:`ParallelAxesInverseKinematics` for the UR family (its docstring has the derivation), or
None, and names the result, with the reason, for the manifest, the runtime metadata and the
generation log ("closed form (spherical wrist)", "closed form (UR family)", "numeric only").

The spherical wrist
-------------------
For a six-joint revolute arm whose last three axes meet in one point (a spherical wrist,
detected from the DH rows in either convention: :func:`spherical_wrist`), the derivation
follows Khalil and Dombre (Modeling, Identification and Control of Robots, 2002, section 4.4:
Paul's method and its table of equation types; section 4.6: the decoupled six-joint arm) and
chapter I.6.3 of the study:

1. ``^0T_6 = base^-1 T tool^-1``; the wrist centre ``P = ^0T_6 w`` with ``w`` the wrist centre in
   frame 6 (a constant of the DH rows, the point where axes 4, 5 and 6 meet).
2. Paul: ``^1T_0 P = ^1T_4 O`` (the origin of frame 4 is the wrist centre). One row of the
   right-hand side is constant (the offsets along the axis of joint 2), which leaves an equation
   in theta1 alone, of type 2: ``X S1 + Y C1 = Z``. Two roots: shoulder front / back.
3. The two other rows are of type 8 in (theta2, theta2 + theta3) (generalised to a forearm with
   two lengths: ``X e^{i t2} + (Y1 + i Y2) e^{i(t2 + t3)} = Z1 + i Z2``): theta3 from the
   discriminant (elbow up / down), then theta2 from a type-3 system.
4. ``^3R_6 = (^0R_3)^T R``; premultiplied by ``^4R_3`` (Paul again), the angle between axes 5 and
   6 is invariant, which is a type-2 equation in theta4 (two roots: the wrist flip); the axis of
   joint 6 seen in frame 4 gives theta5 (type 3) and the axis of joint 5 seen in frame 6 gives
   theta6 (type 3).

Degenerate cases are resolved inside the kernel: a negative discriminant (pose out of reach)
gives ``valid = 0``, NaN joint values and status -1 in that branch (so that a branch without a
solution cannot be mistaken for a pose; the arithmetic itself never makes a NaN, the square
roots take clamped discriminants); the shoulder singularity (wrist centre on axis 1: theta1
undetermined) takes q1 from ``q_ref``; the wrist singularity (q5 = 0: only q4 +- q6 is
determined) takes q4 from ``q_ref``.

Every step works on small template expressions in local symbols (the wrist centre, ``c1``,
``s1``, the entries of ``^3R_6``, ...), which are then composed by substitution: the composed
outputs share their subexpressions, which the kernel optimiser's CSE turns into straight-line
code.

The eight branches, ``b = 4 i1 + 2 i3 + i4`` (``i = 0`` for the first root, ``1`` for the second):
``i1`` shoulder root, ``i3`` elbow root, ``i4`` wrist root (q4 + pi, -q5, q6 + pi). Their KUKA
Status bits are computed per solution in the kernel (``status`` output): bit 0 (1) = wrist
centre behind axis 1 (negative x in the A1 frame: KUKA's "overhead area"), bit 1 (2) = A3 at or
above its stretched-arm angle (the wrist centre on the line through axes 2 and 3; A3 >= 0 when
axes 3 and 4 intersect), bit 2 (4) = A5 <= 0. The runtime (kr16_models/ikine.py) documents the
sources of these definitions and how sure they are.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import sympy as sp

from .description import Description
from .kernel import Argument, Kernel, memoised_ordering
from .kinematics import axis_vector, chain_transform, dh_transform, fold
from .symbols import joint_symbols, matrix_symbols, transform_entries

#: Wrist centre closer than this to axis 1 (m): shoulder singularity, q1 taken from q_ref.
SHOULDER_SINGULAR_DISTANCE = 1e-9
#: |sin(theta5)| below this: wrist singularity, q4 taken from q_ref.
WRIST_SINGULAR_SIN = 1e-9
#: A normalised discriminant (a squared sine) down to -DISCRIMINANT_TOLERANCE counts as zero, so
#: that poses on the workspace boundary (arm stretched or folded) are reached despite rounding.
DISCRIMINANT_TOLERANCE = 1e-12
#: Branches: shoulder root x elbow root x wrist root.
BRANCHES = 8

_PI = sp.Float(math.pi, 17)


class NotRecognised(ValueError):
    """An equation (or the arm) is not of a form this solver knows."""


# Expression nodes SymPy leaves alone --------------------------------------------------------------
# The composed solutions share deep subexpressions. A Piecewise would be folded (piecewise_fold
# walks the whole tree, not the shared graph) and sin/cos would be renamed by the kernel
# optimiser with a substitution that also walks the tree; these small function classes print as
# the same C but are opaque to both.
class _Opaque(sp.Function):
    """A real-valued function node printed as C and never rewritten by SymPy (``evalf`` gives
    its value, for tests that evaluate expressions). ``_ccode`` is its C, ``_vector_ccode``
    the same over the states of a vector (:class:`kr16_models.generator.emit_c.VectorPrinter`)."""

    is_real = True

    def _latex(self, printer):
        args = ", ".join(printer._print(x) for x in self.args)
        return rf"\operatorname{{{type(self).__name__}}}\left({args}\right)"


class Select(_Opaque):
    """``condition ? when_true : when_false`` (a C ternary)."""

    nargs = 3

    @classmethod
    def eval(cls, condition, when_true, when_false):
        if condition is sp.true:
            return when_true
        if condition is sp.false:
            return when_false
        return None

    def _ccode(self, printer):
        condition, a, b = (printer._print(x) for x in self.args)
        return f"(({condition}) ? ({a}) : ({b}))"

    def _vector_ccode(self, printer):
        return printer.select(*self.args)


class Sqrt(_Opaque):
    """sqrt(x) of a nonnegative x."""

    nargs = 1
    is_nonnegative = True

    def _ccode(self, printer):
        return f"sqrt({printer._print(self.args[0])})"

    def _vector_ccode(self, printer):
        return f"kernel_vec_sqrt({printer.vector(self.args[0])})"

    def _eval_evalf(self, prec):
        return sp.sqrt(self.args[0])._eval_evalf(prec)


class NonNegative(_Opaque):
    """max(x, 0): a discriminant clamped at zero, so that its square root is never NaN (a NaN
    discriminant gives 0 too)."""

    nargs = 1
    is_nonnegative = True

    def _ccode(self, printer):
        # Not fmax: for -0.0, C's fmax may return either zero (glibc's versions differ), and
        # the sign reaches the atan2 downstream. This is +0.0 for -0.0 and for NaN.
        x = printer._print(self.args[0])
        return f"(({x} > 0.0) ? ({x}) : (0.0))"

    def _vector_ccode(self, printer):
        x = printer.vector(self.args[0])
        return f"kernel_vec_select(({x} > 0.0), {x}, kernel_vec_set1(0.0))"

    def _eval_evalf(self, prec):
        return sp.Max(self.args[0], 0)._eval_evalf(prec)


class Reciprocal(_Opaque):
    """1 / x (SymPy would rewrite x**-1 of a large x when optimising)."""

    nargs = 1

    def _ccode(self, printer):
        return f"(1.0/({printer._print(self.args[0])}))"

    def _vector_ccode(self, printer):
        return f"(1.0/({printer.vector(self.args[0])}))"

    def _eval_evalf(self, prec):
        return (1 / self.args[0])._eval_evalf(prec)


class ReferenceSin(_Opaque):
    """sin of a reference angle (a kernel input), kept out of the named trig intermediates.

    An optional second argument labels the use: distinct labels keep the CSE from hoisting the
    call out of the ternary of a singular branch (it is then evaluated only there).
    """

    nargs = (1, 2)

    def _ccode(self, printer):
        return f"sin({printer._print(self.args[0])})"

    def _vector_ccode(self, printer):
        return printer.lanewise("sin", self.args[:1])

    def _eval_evalf(self, prec):
        return sp.sin(self.args[0])._eval_evalf(prec)


class ReferenceCos(_Opaque):
    """cos of a reference angle (a kernel input), kept out of the named trig intermediates.

    An optional second argument labels the use: distinct labels keep the CSE from hoisting the
    call out of the ternary of a singular branch (it is then evaluated only there).
    """

    nargs = (1, 2)

    def _ccode(self, printer):
        return f"cos({printer._print(self.args[0])})"

    def _vector_ccode(self, printer):
        return printer.lanewise("cos", self.args[:1])

    def _eval_evalf(self, prec):
        return sp.cos(self.args[0])._eval_evalf(prec)


def _all(conditions):
    """The conjunction of conditions, unevaluated (evaluating it would query assumptions of
    the whole composed expressions); And orders its conditions, by the memoised ordering."""
    conditions = [c for c in conditions if c is not sp.true]
    if not conditions:
        return sp.true
    if len(conditions) == 1:
        return conditions[0]
    with memoised_ordering():
        return sp.And(*conditions, evaluate=False)


def _substitute(expr, mapping):
    """``expr`` with the symbols of ``mapping`` replaced, walking the (small) template once and
    rebuilding only Add and Mul with evaluation; the replacement values are not walked."""
    memo = {}

    def walk(e):
        if e in mapping:
            return mapping[e]
        if not e.args:
            return e
        if e in memo:
            return memo[e]
        args = tuple(walk(a) for a in e.args)
        if all(a is b for a, b in zip(args, e.args)):
            result = e
        elif isinstance(e, (sp.Add, sp.Mul)):
            result = e.func(*args)
        elif isinstance(e, sp.Piecewise):
            raise TypeError("templates use Select, not Piecewise")
        else:
            result = e.func(*args, evaluate=False)
        memo[e] = result
        return result

    return walk(sp.sympify(expr))


# Equation types (Khalil and Dombre, table 4.1; the study, tableau I.2) ---------------------------
_S, _C, _SIJ, _CIJ = sp.symbols("S C S_ij C_ij", real=True)


def _same(a, b) -> bool:
    return sp.expand(a - b) == 0


@dataclass(frozen=True)
class Root:
    """One root of an equation: sin and cos of the unknown, the angle itself, and when it is
    real (a SymPy condition, ``sp.true`` if always)."""

    sin: sp.Expr
    cos: sp.Expr
    angle: sp.Expr
    real: sp.Basic
    discriminant: sp.Expr
    singular: sp.Basic = sp.false


def _linear_form(expr, variables):
    """Coefficients of ``expr`` as an affine form in ``variables`` (exact, no Float 1.0), then
    the constant term; raises if ``expr`` is not affine in them."""
    e = sp.expand(expr)
    coefficients = [e.coeff(v) for v in variables]
    rest = sp.expand(e - sum(c * v for c, v in zip(coefficients, variables)))
    if any(x.has(v) for x in coefficients + [rest] for v in variables):
        raise NotRecognised("not linear in the sines and cosines")
    return coefficients + [rest]


def _linear_sin_cos(expr, unknown):
    """(X, Y, rest) such that ``expr = X sin(unknown) + Y cos(unknown) + rest``."""
    e = sp.sympify(expr).xreplace({sp.sin(unknown): _S, sp.cos(unknown): _C})
    if e.has(unknown):
        raise NotRecognised(f"{unknown} appears other than as sin({unknown}), cos({unknown})")
    return tuple(_linear_form(e, (_S, _C)))


@dataclass(frozen=True)
class Type2:
    """``X S + Y C = Z`` in one unknown (S, C its sine and cosine)."""

    X: sp.Expr
    Y: sp.Expr
    Z: sp.Expr

    @property
    def discriminant(self):
        return self.X ** 2 + self.Y ** 2 - self.Z ** 2

    def roots(self, reference=None, singular_norm=None) -> tuple:
        """Both roots: ``S = (X Z + e Y sqrt(D)) / (X^2 + Y^2)``,
        ``C = (Y Z - e X sqrt(D)) / (X^2 + Y^2)``, ``e = +1, -1``, ``D = X^2 + Y^2 - Z^2``.

        Where ``X^2 + Y^2 < singular_norm^2`` (the equation vanishes: any angle solves it when
        Z = 0), the first root is ``reference`` and the second ``reference + pi``.
        """
        X, Y, Z = self.X, self.Y, self.Z
        norm2 = X ** 2 + Y ** 2
        roots = []
        if Z == 0:
            inverse = Reciprocal(Sqrt(norm2))
            first = sp.atan2(Y, -X)
            for e in (1, -1):
                roots.append(Root(e * Y * inverse, -e * X * inverse,
                                  first if e == 1 else first + _PI, sp.true, norm2))
        else:
            D = self.discriminant
            root = Sqrt(NonNegative(D))
            real = sp.GreaterThan(D, -DISCRIMINANT_TOLERANCE * norm2)
            inverse = Reciprocal(norm2)
            for e in (1, -1):
                s, c = X * Z + e * Y * root, Y * Z - e * X * root
                roots.append(Root(s * inverse, c * inverse, sp.atan2(s, c), real, D))
        if reference is None:
            return tuple(roots)
        singular = sp.StrictLessThan(norm2, sp.Float(singular_norm) ** 2)
        first, second = roots
        first = Root(Select(singular, ReferenceSin(reference), first.sin),
                     Select(singular, ReferenceCos(reference), first.cos),
                     Select(singular, reference, first.angle), first.real, first.discriminant,
                     singular)
        if Z == 0:  # the second root is the first plus pi, singular case included
            second = Root(-first.sin, -first.cos, first.angle + _PI, second.real,
                          second.discriminant, singular)
        else:
            second = Root(Select(singular, -ReferenceSin(reference), second.sin),
                          Select(singular, -ReferenceCos(reference), second.cos),
                          Select(singular, reference + _PI, second.angle), second.real,
                          second.discriminant, singular)
        return first, second


@dataclass(frozen=True)
class Type3:
    """``X1 S + Y1 C = Z1, X2 S + Y2 C = Z2``: one root when ``X1 Y2 - X2 Y1 != 0``."""

    X1: sp.Expr
    Y1: sp.Expr
    Z1: sp.Expr
    X2: sp.Expr
    Y2: sp.Expr
    Z2: sp.Expr

    @property
    def determinant(self):
        return self.X1 * self.Y2 - self.X2 * self.Y1

    def root(self) -> Root:
        """``S = (Z1 Y2 - Z2 Y1) / det``, ``C = (X1 Z2 - X2 Z1) / det``; the angle is the atan2
        of the numerators times the sign of det (known here), so it needs no division."""
        det = self.determinant
        s = self.Z1 * self.Y2 - self.Z2 * self.Y1
        c = self.X1 * self.Z2 - self.X2 * self.Z1
        if det.is_positive or det.is_nonnegative:
            angle = sp.atan2(s, c)
        elif det.is_negative or det.is_nonpositive:
            angle = sp.atan2(-s, -c)
        else:
            angle = sp.atan2(s * det, c * det)
        inverse = 1 / det if det.is_Number else Reciprocal(det)
        return Root(s * inverse, c * inverse, angle, sp.true, det)


@dataclass(frozen=True)
class Type8:
    """``X C_i + Y1 C_ij - Y2 S_ij = Z1, X S_i + Y1 S_ij + Y2 C_ij = Z2``: in complex form
    ``X e^{i ti} + (Y1 + i Y2) e^{i (ti + tj)} = Z1 + i Z2``, Khalil and Dombre's type 8 with a
    forearm of two lengths (Y2 = 0 is the textbook case)."""

    X: sp.Expr
    Y1: sp.Expr
    Y2: sp.Expr
    Z1: sp.Expr
    Z2: sp.Expr

    @property
    def length(self):
        return sp.sqrt(self.Y1 ** 2 + self.Y2 ** 2)

    @property
    def discriminant(self):
        """``(2 X L sin(psi))^2`` with ``psi = tj + phi``, ``L e^{i phi} = Y1 + i Y2``:
        ``((X + L)^2 - |Z|^2) (|Z|^2 - (X - L)^2)``, factored so that it is accurate near the
        workspace boundary."""
        X, L = self.X, self.length
        R2 = self.Z1 ** 2 + self.Z2 ** 2
        return ((X + L) ** 2 - R2) * (R2 - (X - L) ** 2)

    def roots(self) -> tuple:
        """((root of ti, root of tj, sin psi numerator) for e = +1, -1): ``cos psi =
        (|Z|^2 - X^2 - L^2) / (2 X L)``, ``sin psi = e sqrt(D) / |2 X L|``, ``tj = psi - phi``,
        then ti from the type-3 system ``Re/Im(e^{i ti} (X + L e^{i psi})) = Z1, Z2``."""
        X, Y1, Y2, L = self.X, self.Y1, self.Y2, self.length
        k = 2 * X * L
        if k == 0:
            raise NotRecognised("type 8 with a zero length")
        if _same(sp.Abs(X), L):
            raise NotRecognised("type 8 with X = L: theta_i undetermined at the folded arm")
        phi = sp.Float(math.atan2(float(Y2), float(Y1)), 17)
        cos_phi, sin_phi = Y1 / L, Y2 / L
        R2 = self.Z1 ** 2 + self.Z2 ** 2
        numerator = R2 - X ** 2 - L ** 2
        D = self.discriminant
        root = Sqrt(NonNegative(D))
        real = sp.GreaterThan(D, -DISCRIMINANT_TOLERANCE * k ** 2)
        sign = 1 if k > 0 else -1
        psi_first = sp.atan2(root, sign * numerator)
        result = []
        for e in (1, -1):
            cos_psi, sin_psi = numerator / k, e * root / abs(k)
            psi = psi_first if e == 1 else -psi_first
            tj = Root(sin_psi * cos_phi - cos_psi * sin_phi, cos_psi * cos_phi + sin_psi * sin_phi,
                      psi - phi, real, D)
            B1, B2 = X + L * cos_psi, L * sin_psi
            ti = Type3(-B2, B1, self.Z1, B1, B2, self.Z2).root()
            result.append((ti, tj, e * root))
        return tuple(result)


def classify(equation, unknown) -> Type2:
    """The type of ``equation = 0`` in the sine and cosine of ``unknown`` (type 2)."""
    X, Y, rest = _linear_sin_cos(equation, unknown)
    if X == 0 and Y == 0:
        raise NotRecognised(f"the equation does not involve {unknown}")
    return Type2(X, Y, -rest)


def classify_system(first, second, unknown) -> Type3:
    """Two equations ``= 0`` linear in sin/cos of ``unknown`` with a nonzero determinant: type 3."""
    X1, Y1, r1 = _linear_sin_cos(first, unknown)
    X2, Y2, r2 = _linear_sin_cos(second, unknown)
    system = Type3(X1, Y1, -r1, X2, Y2, -r2)
    if sp.expand(system.determinant) == 0:
        raise NotRecognised(f"the two equations in {unknown} are dependent")
    return system


def classify_type8(first, second, ti, tj) -> Type8:
    """Two equations ``= 0`` in (ti, ti + tj) of the form of :class:`Type8`, in either order and
    either orientation of the second one."""
    rows = []
    for eq in (first, second):
        e = sp.expand(sp.sympify(eq).xreplace({
            sp.cos(ti + tj): _CIJ, sp.sin(ti + tj): _SIJ, sp.cos(ti): _C, sp.sin(ti): _S}))
        if e.has(ti) or e.has(tj):
            raise NotRecognised(f"not an equation in cos/sin of {ti} and {ti} + {tj}")
        rows.append(_linear_form(e, (_C, _S, _CIJ, _SIJ)))
    for real, imaginary in ((rows[0], rows[1]), (rows[1], rows[0])):
        for orientation in (1, -1):
            im = [orientation * x for x in imaginary]
            X, Y1, Y2 = real[0], real[2], -real[3]
            if (X != 0 and (Y1 != 0 or Y2 != 0) and real[1] == 0 and im[0] == 0
                    and _same(im[1], X) and _same(im[3], Y1) and _same(im[2], Y2)
                    and not (X.free_symbols or Y1.free_symbols or Y2.free_symbols)):
                return Type8(X, Y1, Y2, -real[4], -im[4])
    raise NotRecognised("the two equations are not of type 8")


# The arm -------------------------------------------------------------------------------------
def spherical_wrist(description: Description) -> bool:
    """Whether the arm has six revolute joints whose last three axes meet in one point.

    Standard DH (axes 4, 5, 6 are z3, z4, z5): a4 = a5 = d5 = 0 and z3, z4, z5 not parallel
    (sin alpha4, sin alpha5 != 0). Modified DH (axes z4, z5, z6; row i holds alpha_(i-1),
    a_(i-1)): rows 5 and 6 have a = 0, row 5 has d = 0, and sin alpha != 0 on rows 5 and 6.
    """
    joints = description.joints
    if len(joints) != 6 or not all(j.revolute for j in joints):
        return False
    if description.convention == "chain":
        return _chain_axes_meet(description)
    first, second = joints[3:5] if description.convention == "standard" else joints[4:6]
    middle = joints[4]
    return (first.a == 0 and second.a == 0 and middle.d == 0
            and sp.sin(first.alpha) != 0 and sp.sin(second.alpha) != 0)


#: Chain form: axes 4, 5 and 6 meet when their common normals are shorter than this (m).
AXES_MEET_DISTANCE = 1e-12


def _chain_axes_meet(description: Description) -> bool:
    """Whether the axes of joints 4, 5 and 6 of a chain-form arm meet in one point, none
    parallel to the next (checked at q = 0: the three axes move together with joint 4's
    frame, so their geometry does not depend on q)."""
    import numpy as np

    T, lines = np.eye(4), []
    for joint in description.joints:
        T = T @ np.array(joint.origin.matrix(), dtype=float)
        lines.append((T[:3, :3] @ np.array(joint.axis), T[:3, 3]))
    (u4, o4), (u5, o5), (u6, o6) = lines[3:]
    for (u, o), (v, p) in (((u4, o4), (u5, o5)), ((u5, o5), (u6, o6))):
        normal = np.cross(u, v)
        if np.linalg.norm(normal) < 1e-9:
            return False
        if abs(np.dot(p - o, normal)) / np.linalg.norm(normal) > AXES_MEET_DISTANCE:
            return False
    # The meeting point of 4 and 5 lies on axis 6.
    normal = np.cross(u4, u5)
    t = np.dot(np.cross(o5 - o4, u5), normal) / np.dot(normal, normal)
    point = o4 + t * u4
    return bool(np.linalg.norm(np.cross(point - o6, u6)) < AXES_MEET_DISTANCE)


def _wrist_point(description: Description) -> sp.Matrix:
    """Chain form: the point where axes 4 and 5 meet, in frame 4 (homogeneous, exact), or None
    when it is the origin of frame 4. Axis 4 passes through that origin along the joint's
    axis; axis 5 through the origin p of joint 5 along u (its axis seen in frame 4)."""
    joint4, joint5 = description.joints[3:5]
    a4, a5 = axis_vector(joint4), axis_vector(joint5)
    origin5 = joint5.origin.matrix()
    p, u = origin5[:3, 3], origin5[:3, :3] * a5
    normal = a4.cross(u)
    t = sp.simplify(p.cross(u).dot(normal) / normal.dot(normal))
    if t == 0:
        return None
    return (t * a4).col_join(sp.Matrix([1]))


def _rigid_inverse(T: sp.Matrix) -> sp.Matrix:
    R, p = T[:3, :3], T[:3, 3]
    inverse = sp.eye(4)
    inverse[:3, :3] = R.T
    inverse[:3, 3] = -R.T * p
    return inverse


class InverseKinematics:
    """The closed-form inverse kinematics of one spherical-wrist arm, as template derivations.

    Raises :class:`NotRecognised` if the arm is not of the decoupled form this solver handles.
    """

    KIND = "closed form (spherical wrist)"
    KERNEL_DOC = (
        "Every closed-form inverse kinematics solution (Paul's method, wrist decoupling):\n"
        "the joint values q with base . 0T_n(q) . tool = T, 8 branches b = 4 i1 + 2 i3 + i4\n"
        "(shoulder, elbow, wrist root). valid[b] = 0 where the branch has no solution (then\n"
        "solutions[b] is NaN and status[b] = -1). status[b]: KUKA Status bits (1: wrist\n"
        "centre behind axis 1, 2: A3 at or above its stretched-arm angle, 4: A5 <= 0).\n"
        "Shoulder singularity: q1 from q_ref; wrist singularity (q5 = 0): q4 = q_ref[3].\n"
        "Joint limits not applied.")
    STATUS_DOC = "KUKA Status bits per branch (-1: no solution)"

    def __init__(self, description: Description):
        if not spherical_wrist(description):
            raise NotRecognised(f"{description.name}: no spherical wrist")
        self.description = description
        self.n = description.n
        self.theta = joint_symbols("theta", self.n)
        conv = description.convention
        if conv == "chain":
            # The joint value is the angle of the joint's motion itself: theta_i = q_i.
            self.frames = tuple(chain_transform(j, th)
                                for j, th in zip(description.joints, self.theta))
            self.offsets = (sp.Integer(0),) * self.n
            self.signs = (1,) * self.n
        else:
            self.frames = tuple(dh_transform(conv, j.a, j.alpha, j.d, th)
                                for j, th in zip(description.joints, self.theta))
            # Offsets as floats: an exact pi/2 would print as M_PI, which C99 does not define.
            self.offsets = tuple(sp.Float(float(j.theta), 17) if j.theta != 0 else sp.Integer(0)
                                 for j in description.joints)
            self.signs = tuple(j.sign for j in description.joints)
        t1, t2, t3, t4, t5, t6 = self.theta
        A1, A2, A3, A4, A5, A6 = self.frames

        # Wrist centre: the origin of frame 4 (standard: o4 = o5 on axes 4, 5, 6; modified:
        # o4 = o5 too), a function of theta1..3 only; in frame 6 it is a constant.
        # Chain form: the point where axes 4 and 5 meet, a constant of frame 4 on axis 4 (a
        # URDF may place joint 5 anywhere along axis 4); DH: the origin of frame 4.
        centre = _wrist_point(description) if conv == "chain" else None
        if centre is None:
            wrist = fold_vector((A1 * A2 * A3 * A4)[:3, 3])
        else:
            wrist = fold_vector((A1 * A2 * A3 * A4 * centre)[:3, 0])
        if any(e.has(t4) for e in wrist):
            raise NotRecognised("the wrist centre depends on theta4")
        W = A5 * A6
        if centre is None:
            self.wrist_in_frame6 = (-(W[:3, :3].T * W[:3, 3])).applyfunc(sp.simplify)
        else:
            self.wrist_in_frame6 = (W[:3, :3].T * (centre[:3, 0] - W[:3, 3])).applyfunc(
                sp.simplify)
        if self.wrist_in_frame6.has(t5) or self.wrist_in_frame6.has(t6):
            raise NotRecognised("the wrist centre moves with theta5 or theta6")

        # Step 1: ^1T_0 P = ^1T_4 O. Template symbols: the wrist centre in frame 0.
        self.p = sp.Matrix(sp.symbols("px py pz", real=True))
        self.c1, self.s1 = sp.symbols("c1 s1", real=True)
        left = (_rigid_inverse(A1) * self.p.col_join(sp.Matrix([1])))[:3, 0].applyfunc(
            lambda e: sp.expand(sp.trigsimp(e)))
        right = fold_vector((A2 * A3 * A4)[:3, 3] if centre is None
                            else (A2 * A3 * A4 * centre)[:3, 0])
        constant = [k for k in range(3) if not right[k].has(t2) and not right[k].has(t3)]
        if len(constant) != 1:
            raise NotRecognised("no single row of ^1T_4 O free of theta2, theta3")
        k = constant[0]
        self.shoulder = classify(left[k] - right[k], t1)
        trig1 = {sp.cos(t1): self.c1, sp.sin(t1): self.s1}
        # x of the wrist centre in the A1 frame (x axis of DH frame 1, a point on axis 1):
        x1 = A1[:3, 0]
        on_axis = sp.zeros(3, 1) if conv == "standard" else A1[:3, 3]
        front = sp.expand(((self.p - on_axis).T * x1)[0, 0]).xreplace(trig1)
        self.front_negative = sp.StrictLessThan(front, 0)

        # Step 2: the two other rows, type 8 in (theta2, theta2 + theta3).
        self.u = sp.symbols("u_a u_b", real=True)
        rows = [r for r in range(3) if r != k]
        self.plane = tuple(_substitute(left[r], trig1) for r in rows)
        self.elbow = classify_type8(right[rows[0]] - self.u[0], right[rows[1]] - self.u[1], t2, t3)

        # Step 3: ^3R_6 = (^0R_3)^T R, with R the rotation of ^0T_6 (template symbols r_ij).
        self.R = matrix_symbols("r", 3, 3)
        self.arm_trig = sp.symbols("c2 s2 c3 s3 c23 s23", real=True)
        c2, s2, c3, s3, c23, s23 = self.arm_trig
        trig123 = dict(trig1)
        trig123.update({sp.cos(t2 + t3): c23, sp.sin(t2 + t3): s23, sp.cos(t2): c2,
                        sp.sin(t2): s2, sp.cos(t3): c3, sp.sin(t3): s3})
        R03 = (A1 * A2 * A3)[:3, :3].applyfunc(fold).xreplace(trig123)
        if any(R03.has(t) for t in (t1, t2, t3)):
            raise NotRecognised("^0R_3 is not a function of theta1, theta2, theta3 sums")
        self.R36 = R03.T * self.R

        # Step 4: Paul on the wrist, ^4R_6 = ^4R_3 ^3R_6 (template symbols f_ij for ^3R_6).
        F = matrix_symbols("f", 3, 3)
        self.F = F
        z = sp.Matrix([0, 0, 1])
        if conv == "standard":
            u, w = z, (A6[:3, :3].T * z).applyfunc(sp.simplify)      # axis 5 in 4, axis 6 in 6
        elif conv == "chain":  # each joint's own axis, in its frame
            axis5, axis6 = (axis_vector(j) for j in description.joints[4:6])
            u, w = (A5[:3, :3] * axis5).applyfunc(sp.simplify), axis6
        else:
            u, w = (A5[:3, :3] * z).applyfunc(sp.simplify), z
        R46 = (A5 * A6)[:3, :3]
        invariant = sp.simplify((u.T * R46 * w)[0, 0])
        if invariant.has(t5) or invariant.has(t6):
            raise NotRecognised("the angle between axes 5 and 6 is not constant")
        R43 = A4[:3, :3].T
        self.wrist_first = classify((u.T * R43 * F * w)[0, 0] - invariant, t4)
        self.c4, self.s4 = sp.symbols("c4 s4", real=True)
        trig4 = {sp.cos(t4): self.c4, sp.sin(t4): self.s4}
        axis6 = (R43 * F * w).xreplace(trig4)
        axis6_model = (R46 * w).applyfunc(sp.simplify)
        axis5 = (u.T * R43 * F).xreplace(trig4)
        axis5_model = (u.T * R46).applyfunc(sp.simplify)
        if axis6_model.has(t6) or axis5_model.has(t5):
            raise NotRecognised("the wrist axes do not separate theta5 and theta6")
        self.wrist_middle = _system(axis6_model, axis6, t5)
        self.wrist_last = _system(axis5_model, axis5, t6)

    # Composition -------------------------------------------------------------------------
    def solve(self, T: sp.Matrix, q_ref, base: sp.Matrix, tool: sp.Matrix):
        """Per branch: (q, valid, status) as expressions of the kernel inputs."""
        T06 = _rigid_inverse(base) * T * _rigid_inverse(tool)
        R = T06[:3, :3]
        P = T06[:3, 3] + R * self.wrist_in_frame6
        rotation = {self.R[i, j]: R[i, j] for i in range(3) for j in range(3)}
        position = dict(zip(self.p, P))
        theta_ref = [o + s * q for o, s, q in zip(self.offsets, self.signs, q_ref)]

        reference1 = sp.Symbol("theta_ref1", real=True)
        shoulder_roots = [_compose_root(r, {**position, reference1: theta_ref[0]})
                          for r in self.shoulder.roots(reference1, SHOULDER_SINGULAR_DISTANCE)]
        # Template roots of the arm and the wrist, composed per branch below.
        elbow_roots = self.elbow.roots()
        wrist_roots = self.wrist_first.roots(sp.Symbol("theta_ref4", real=True), WRIST_SINGULAR_SIN)

        branches = []
        for r1 in shoulder_roots:
            arm = {self.c1: r1.cos, self.s1: r1.sin}
            plane = {self.u[0]: _substitute(self.plane[0], {**position, **arm}),
                     self.u[1]: _substitute(self.plane[1], {**position, **arm})}
            for r2, r3, elbow_sign in elbow_roots:
                c2, s2 = _substitute(r2.cos, plane), _substitute(r2.sin, plane)
                c3, s3 = _substitute(r3.cos, plane), _substitute(r3.sin, plane)
                trig = dict(zip(self.arm_trig, (c2, s2, c3, s3, c2 * c3 - s2 * s3,
                                                s2 * c3 + c2 * s3)))
                trig.update(arm)
                F = {self.F[i, j]: _substitute(self.R36[i, j], {**trig, **rotation})
                     for i in range(3) for j in range(3)}
                angles123 = (r1.angle, _substitute(r2.angle, plane), _substitute(r3.angle, plane))
                real = _all([r1.real, _substitute(r3.real, plane)])
                bit0 = _substitute(self.front_negative, {**position, **arm})
                # A3 - A3_stretched = sign3 * psi, psi of the sign of elbow_sign (0 stretched).
                bit1 = _substitute(sp.GreaterThan(self.signs[2] * elbow_sign, 0), plane)
                label = len(branches) // 2
                for r4, angles456 in self._wrist(wrist_roots, F, theta_ref[3], label):
                    q = [s * (a - o) for a, o, s in
                         zip(angles123 + angles456, self.offsets, self.signs)]
                    if r4 is wrist_roots[0]:
                        # The wrist singularity keeps q4 exactly at q_ref4.
                        q[3] = Select(_substitute(r4.singular, F), q_ref[3], q[3])
                    bit2 = sp.LessThan(q[4], 0, evaluate=False)
                    status = sum(weight * Select(bit, 1, 0)
                                 for weight, bit in ((1, bit0), (2, bit1), (4, bit2)))
                    branches.append((q, real, status))
        return branches

    def _wrist(self, roots, F, theta_ref4, label):
        """(theta4 root, (theta4, theta5, theta6)) for both wrist roots. When the two theta4
        roots differ by pi (type 2 with Z = 0), the second reuses the angles of the first:
        theta5 and theta6 change by a sign or by pi, found on the templates."""
        result = []
        reference = sp.Symbol("theta_ref4", real=True)
        mapping = {**F, reference: theta_ref4,
                   ReferenceSin(reference): ReferenceSin(theta_ref4, label),
                   ReferenceCos(reference): ReferenceCos(theta_ref4, label)}
        r5, r6 = self.wrist_middle.root(), self.wrist_last.root()
        first = None
        for r4 in roots:
            c4, s4 = _substitute(r4.cos, mapping), _substitute(r4.sin, mapping)
            trig = {**F, self.c4: c4, self.s4: s4}
            angle4 = _substitute(r4.angle, mapping)
            angles = None
            if first is not None and self.wrist_first.Z == 0:
                flip = {self.c4: -self.c4, self.s4: -self.s4}
                angles = (_related(r5.angle, _substitute(r5.angle, flip), first[0]),
                          _related(r6.angle, _substitute(r6.angle, flip), first[1]))
            if angles is None or None in angles:
                angles = (_substitute(r5.angle, trig), _substitute(r6.angle, trig))
            if first is None:
                first = angles
            result.append((r4, (angle4,) + angles))
        return result


# The UR family: axes 2, 3 and 4 parallel ------------------------------------------------------
def parallel_axes(description: Description) -> bool:
    """Whether the arm is of the UR family: six revolute joints in standard DH whose axes 2, 3
    and 4 are parallel (sin alpha2 = sin alpha3 = 0), with axis 2 not parallel to axis 1 and
    axes 5 and 6 not parallel to their predecessors (sin alpha1, sin alpha4, sin alpha5 != 0).
    The derivation checks the rest of the UR form (the wrist point's offset along axis 2 free
    of theta2..theta5: a5 = 0 or cos alpha4 = 0; a4 = 0)."""
    joints = description.joints
    if (description.convention != "standard" or len(joints) != 6
            or not all(j.revolute for j in joints)):
        return False
    alpha = [j.alpha for j in joints]
    return (sp.sin(alpha[1]) == 0 and sp.sin(alpha[2]) == 0 and sp.sin(alpha[0]) != 0
            and sp.sin(alpha[3]) != 0 and sp.sin(alpha[4]) != 0)


def _free_of(expr, symbols) -> bool:
    return not any(expr.has(s) for s in symbols)


def _row_free_of(vector, symbols, needed=None):
    """The single row of ``vector`` free of ``symbols`` (and holding ``needed``, if given)."""
    rows = [k for k in range(len(vector)) if _free_of(vector[k], symbols)
            and (needed is None or vector[k].has(needed))]
    if len(rows) != 1:
        raise NotRecognised(f"no single row free of {', '.join(map(str, symbols))}")
    return rows[0]


class ParallelAxesInverseKinematics:
    """The closed-form inverse kinematics of one UR-family arm (axes 2, 3, 4 parallel), as
    template derivations by Paul's method (Khalil and Dombre's equation types), in the order of
    Hawkins's UR5 solution:

    1. The wrist point ``P``: the origin of frame 5 (axes 5 and 6 meet there when a5 = 0), a
       constant in frame 6. Its coordinate along axis 2 in frame 1, ``(^1T_0 P)_z``, is the
       offset of the arm's plane (d2 + d3 + d4 for the UR), free of theta2..theta5: type 2 in
       theta1 (two roots: shoulder left and right).
    2. The axis of joint 6 against the axis of joint 2, ``z1 . z5``, depends on theta5 alone (the
       parallel axes do not turn z1): type 2 in theta5 (two roots: wrist up and down).
    3. The axis of joint 2 seen in frame 6: a type-3 system in theta6, whose determinant is
       sin theta5 (at the wrist singularity, axes 2, 3, 4 and 6 parallel, theta6 from q_ref).
    4. ``^1T_4 = ^1T_0 T (^4T_6)^-1``: its origin is a type-8 pair in (theta2, theta2 + theta3)
       (two roots: elbow up and down), then ``^3R_4`` a type-3 system in theta4.

    Degenerate cases, inside the kernel and without NaN: a negative discriminant (the wrist
    point within the shoulder offset of axis 1, or out of the arm's reach) gives ``valid = 0``;
    at the wrist singularity (|sin theta5| < WRIST_SINGULAR_SIN) q6 = q_ref[5] (q_ref[5] + pi on
    the second wrist root, the flip of the first), and the pose is valid if the arm reaches it
    with that q6 (the end of axis 4 then lies on a circle of radius d5 about axis 6); |sin
    theta5| comes from the components of axis 2 across axis 6, and theta6's sine and cosine are
    normalised (:func:`_unit_root`), so that both stay accurate near it. The configuration bits of each solution (``status``): 1 shoulder
    right, 2 elbow down, 4 wrist down (sin q5 < 0); kr16_models/ikine.py defines them.

    Raises :class:`NotRecognised` if the arm is not of this form.
    """

    KIND = "closed form (UR family)"
    KERNEL_DOC = (
        "Every closed-form inverse kinematics solution of an arm with axes 2, 3, 4 parallel\n"
        "(the UR family; Paul's method in the order of Hawkins's UR5 solution): the joint\n"
        "values q with base . 0T_n(q) . tool = T, 8 branches b = 4 i1 + 2 i5 + i3 (shoulder,\n"
        "wrist, elbow root). valid[b] = 0 where the branch has no solution (then solutions[b]\n"
        "is NaN and status[b] = -1). status[b]: configuration bits (1: shoulder right,\n"
        "2: elbow down, 4: wrist down, sin q5 < 0). Wrist singularity (sin q5 = 0):\n"
        "q6 = q_ref[5] (+ pi on the second wrist root). Joint limits not applied.")
    STATUS_DOC = ("configuration bits per branch (1 shoulder right, 2 elbow down, 4 wrist down; "
                  "-1: no solution)")

    def __init__(self, description: Description):
        if not parallel_axes(description):
            raise NotRecognised(f"{description.name}: axes 2, 3 and 4 are not parallel")
        self.description = description
        self.theta = joint_symbols("theta", 6)
        self.frames = tuple(dh_transform("standard", j.a, j.alpha, j.d, th)
                            for j, th in zip(description.joints, self.theta))
        # Offsets as floats: an exact pi/2 would print as M_PI, which C99 does not define.
        self.offsets = tuple(sp.Float(float(j.theta), 17) if j.theta != 0 else sp.Integer(0)
                             for j in description.joints)
        self.signs = tuple(j.sign for j in description.joints)
        t1, t2, t3, t4, t5, t6 = self.theta
        A1, A2, A3, A4, A5, A6 = self.frames
        z = sp.Matrix([0, 0, 1])

        # Step 1: the wrist point (origin of frame 5) in frame 6, and theta1.
        self.wrist_in_frame6 = _rigid_inverse(A6)[:3, 3].applyfunc(sp.simplify)
        if self.wrist_in_frame6.has(t6):
            raise NotRecognised("the origin of frame 5 moves with theta6")
        self.p = sp.Matrix(sp.symbols("px py pz", real=True))
        self.c1, self.s1 = sp.symbols("c1 s1", real=True)
        trig1 = {sp.cos(t1): self.c1, sp.sin(t1): self.s1}
        left = (_rigid_inverse(A1) * self.p.col_join(sp.Matrix([1])))[:3, 0].applyfunc(
            lambda e: sp.expand(sp.trigsimp(e)))
        right = fold_vector((A2 * A3 * A4 * A5)[:3, 3])
        k = _row_free_of(right, (t2, t3, t4, t5))
        self.shoulder = classify(left[k] - right[k], t1)
        # Shoulder side: seen from above (along -z0), facing the wrist point, the arm's plane
        # lies to the right of axis 1 when the offset h (along z1) and (P x z0) . z1 agree.
        h = right[k]
        z1 = (A1[:3, :3] * z).xreplace(trig1)
        # (P x z0) . z1: positive where the wrist point lies to the right of axis 1 along z1.
        self.facing = sp.expand(self.p[1] * z1[0] - self.p[0] * z1[1])
        if h != 0:
            side = h * self.facing
            self.shoulder_right = sp.StrictGreaterThan(sp.expand(side), 0)
        else:  # no offset: the two roots differ by pi; the second puts P behind axis 1
            front = sp.expand((self.p.T * A1[:3, 0])[0, 0]).xreplace(trig1)
            self.shoulder_right = sp.StrictLessThan(front, 0)

        # Step 2: z1 . z5 = f(theta5). Template symbols: the rotation r_ij of ^0T_6.
        self.R = matrix_symbols("r", 3, 3)
        axis6_in_6 = (A6[:3, :3].T * z).applyfunc(sp.simplify)
        if axis6_in_6.has(t6):
            raise NotRecognised("the axis of joint 6 moves with theta6")
        R15 = (A2 * A3 * A4 * A5)[:3, :3].applyfunc(fold)
        axis6_in_1 = (R15 * z).applyfunc(fold)
        known_axis6 = (A1[:3, :3].T * self.R * axis6_in_6).xreplace(trig1)
        m = _row_free_of(axis6_in_1, (t2, t3, t4), needed=t5)
        self.wrist_middle = classify(known_axis6[m] - axis6_in_1[m], t5)
        # Axis 2 seen in frame 6 (row m of ^1R_6): its component along axis 6 is cos theta5
        # when axes 4, 5 and 5, 6 are perpendicular (X = 0, Y = +-1: the UR). Then |sin theta5|
        # is its component across axis 6, accurate near theta5 = 0 where sqrt(1 - cos^2) keeps
        # only half the digits.
        axis2_in_6 = (A1[:3, :3].T * self.R)[m, :].xreplace(trig1).T
        self.sin5_squared = None
        if self.wrist_middle.X == 0 and self.wrist_middle.Y ** 2 == 1:
            across = axis2_in_6.cross(axis6_in_6)
            # A sum of squares as it stands: expanded, it would cancel where it is small.
            self.sin5_squared = sp.Add(*(e ** 2 for e in across))

        # Step 3: row m of ^1R_6 = (row m of ^1R_5) ^5R_6, a type-3 system in theta6.
        self.c5, self.s5 = sp.symbols("c5 s5", real=True)
        trig5 = {sp.cos(t5): self.c5, sp.sin(t5): self.s5}
        row_model = (R15[m, :] * A6[:3, :3]).applyfunc(
            lambda e: sp.expand(e).xreplace(trig5)).T
        if not _free_of(row_model, (t2, t3, t4)) or row_model.has(t5):
            raise NotRecognised("the axis of joint 2 in frame 6 is not a function of theta5, theta6")
        self.wrist_last = _system(row_model, axis2_in_6, t6)

        # Step 4: ^1T_4 = ^1T_0 T06 (^4T_6)^-1 (template symbols: r_ij and the origin o of ^0T_6).
        self.o = sp.Matrix(sp.symbols("ox oy oz", real=True))
        self.c6, self.s6 = sp.symbols("c6 s6", real=True)
        trig6 = {**trig5, sp.cos(t6): self.c6, sp.sin(t6): self.s6}
        T06 = self.R.row_join(self.o).col_join(sp.Matrix([[0, 0, 0, 1]]))
        T14 = (_rigid_inverse(A1) * T06 * _rigid_inverse(A5 * A6)).applyfunc(
            lambda e: sp.expand(e).xreplace({**trig1, **trig6}))
        if T14.has(t1) or T14.has(t5) or T14.has(t6):
            raise NotRecognised("^1T_4 is not a function of sines and cosines of theta1, 5, 6")
        self.T14 = T14
        origin4 = fold_vector((A2 * A3 * A4)[:3, 3])
        if any(e.has(t4) for e in origin4):
            raise NotRecognised("the origin of frame 4 moves with theta4 (a4 != 0)")
        plane = [r for r in range(3) if r != k]
        if not _free_of(origin4[k], (t2, t3)):
            raise NotRecognised("axes 2, 3 and 4 are not perpendicular to the rows of frame 1")
        self.u = sp.symbols("u_a u_b", real=True)
        self.plane = plane
        self.elbow = classify_type8(origin4[plane[0]] - self.u[0], origin4[plane[1]] - self.u[1],
                                    t2, t3)
        self.arm_trig = sp.symbols("c2 s2 c3 s3 c23 s23", real=True)
        c2, s2, c3, s3, c23, s23 = self.arm_trig
        trig23 = {sp.cos(t2 + t3): c23, sp.sin(t2 + t3): s23, sp.cos(t2): c2, sp.sin(t2): s2,
                  sp.cos(t3): c3, sp.sin(t3): s3}
        R13 = (A2 * A3)[:3, :3].applyfunc(fold).xreplace(trig23)
        if R13.has(t2) or R13.has(t3):
            raise NotRecognised("^1R_3 is not a function of theta2, theta3 sums")
        self.F = matrix_symbols("f", 3, 3)
        self.wrist_first = _system(A4[:3, :3].reshape(9, 1), (R13.T * self.F).reshape(9, 1), t4)
        # Elbow side: the turn from the shoulder-wrist line (axis 2 to axis 4: origins of
        # frames 1 and 3) to the elbow (axis 3, origin of frame 2) about z1, against the side
        # the arm faces ((P x z0) . z1): the elbow below that line for an arm reaching out in
        # front, mirrored for one reaching back over, so that the bit changes only where the
        # arm is stretched or folded, or at the shoulder singularity.
        elbow = fold_vector(A2[:3, 3]).xreplace(trig23)
        wrist = fold_vector((A2 * A3)[:3, 3]).xreplace(trig23)
        (a, b) = plane
        normal = sp.expand(wrist[a] * elbow[b] - wrist[b] * elbow[a])   # (u x v) . z1
        self.elbow_down = sp.StrictLessThan(normal * self.facing, 0)

    def _wrist_middle_roots(self) -> tuple:
        """Both roots of theta5: ``cos = Z / Y``, ``sin = +-Y |z1 x z6|`` where axes 4, 5 and
        5, 6 are perpendicular (see ``sin5_squared``), else the type-2 roots."""
        if self.sin5_squared is None:
            return self.wrist_middle.roots()
        Y, Z = self.wrist_middle.Y, self.wrist_middle.Z
        root = Sqrt(self.sin5_squared)
        return tuple(Root(e * Y * root, Y * Z, sp.atan2(e * Y * root, Y * Z), sp.true,
                          self.sin5_squared) for e in (1, -1))

    def solve(self, T: sp.Matrix, q_ref, base: sp.Matrix, tool: sp.Matrix):
        """Per branch ``b = 4 i1 + 2 i5 + i3`` (shoulder, wrist, elbow root): (q, valid,
        status) as expressions of the kernel inputs."""
        T06 = _rigid_inverse(base) * T * _rigid_inverse(tool)
        R = T06[:3, :3]
        P = T06[:3, 3] + R * self.wrist_in_frame6
        rotation = {self.R[i, j]: R[i, j] for i in range(3) for j in range(3)}
        position = dict(zip(self.p, P))
        origin = dict(zip(self.o, T06[:3, 3]))
        theta_ref = [o + s * q for o, s, q in zip(self.offsets, self.signs, q_ref)]

        reference1 = sp.Symbol("theta_ref1", real=True)
        shoulder_roots = [_compose_root(r, {**position, reference1: theta_ref[0]})
                          for r in self.shoulder.roots(reference1, SHOULDER_SINGULAR_DISTANCE)]
        wrist_roots = self._wrist_middle_roots()
        r6 = _unit_root(self.wrist_last)
        r4 = self.wrist_first.root()
        elbow_roots = self.elbow.roots()
        sign5, offset5 = self.signs[4], self.offsets[4]
        branches = []
        for r1 in shoulder_roots:
            arm = {self.c1: r1.cos, self.s1: r1.sin}
            right = _substitute(self.shoulder_right, {**position, **arm})
            for flip, r5 in enumerate(wrist_roots):
                r5 = _compose_root(r5, {**rotation, **arm})
                c5, s5 = r5.cos, r5.sin
                wrist = {**rotation, **arm, self.c5: c5, self.s5: s5}
                # Wrist singularity (sin theta5 = 0: axis 6 parallel to axes 2, 3, 4): theta6
                # from q_ref, plus pi for the second root (the wrist flip (-theta5, theta6 +
                # pi) of the first), so that q_ref's own configuration is reproduced on both;
                # labelled per branch so that the sine stays inside the ternary.
                singular = sp.StrictLessThan(s5 ** 2, sp.Float(WRIST_SINGULAR_SIN) ** 2)
                label = len(branches) // 2
                turn = -1 if flip else 1
                angle6 = Select(singular, theta_ref[5] + flip * _PI,
                                _substitute(r6.angle, wrist))
                c6 = Select(singular, turn * ReferenceCos(theta_ref[5], label),
                            _substitute(r6.cos, wrist))
                s6 = Select(singular, turn * ReferenceSin(theta_ref[5], label),
                            _substitute(r6.sin, wrist))
                q6_singular = q_ref[5] + flip * self.signs[5] * _PI
                frame = {**wrist, **origin, self.c6: c6, self.s6: s6}
                T14 = {(i, j): _substitute(self.T14[i, j], frame)
                       for i in range(3) for j in range(4)}
                plane = {self.u[0]: T14[self.plane[0], 3], self.u[1]: T14[self.plane[1], 3]}
                F = {self.F[i, j]: T14[i, j] for i in range(3) for j in range(3)}
                # sin q5 = sign5 sin(theta5 - offset5): the wrist is down where it is negative.
                sin_q5 = sign5 * (s5 * sp.cos(offset5) - c5 * sp.sin(offset5))
                down = sp.StrictLessThan(sin_q5, 0)
                angle5 = r5.angle
                for r2, r3, _ in elbow_roots:
                    c2, s2 = _substitute(r2.cos, plane), _substitute(r2.sin, plane)
                    c3, s3 = _substitute(r3.cos, plane), _substitute(r3.sin, plane)
                    trig = dict(zip(self.arm_trig, (c2, s2, c3, s3, c2 * c3 - s2 * s3,
                                                    s2 * c3 + c2 * s3)))
                    angle4 = _substitute(r4.angle, {**F, **trig})
                    angles = (r1.angle, _substitute(r2.angle, plane),
                              _substitute(r3.angle, plane), angle4, angle5, angle6)
                    q = [s * (a - o) for a, o, s in zip(angles, self.offsets, self.signs)]
                    q[5] = Select(singular, q6_singular, q[5])  # exactly q_ref6 (+ pi)
                    real = _all([r1.real, r5.real, _substitute(r3.real, plane)])
                    elbow_down = _substitute(self.elbow_down, {**trig, **position, **arm})
                    status = sum(weight * Select(bit, 1, 0)
                                 for weight, bit in ((1, right), (2, elbow_down), (4, down)))
                    branches.append((q, real, status))
        return branches


def _unit_root(system: Type3) -> Root:
    """The root of a type-3 system with its sine and cosine scaled by the norm of their
    numerators instead of the determinant: a unit vector however small the determinant, so
    that near a singularity (sin theta5 -> 0 for theta6 of the UR family) the angle and its
    sine and cosine stay consistent and what is composed from them stays a rotation."""
    det = sp.expand(system.determinant)
    s = system.Z1 * system.Y2 - system.Z2 * system.Y1
    c = system.X1 * system.Z2 - system.X2 * system.Z1
    if det.is_nonpositive and not det.is_zero:
        s, c = -s, -c
    elif not det.is_nonnegative:
        s, c = s * det, c * det
    inverse = Reciprocal(Sqrt(s ** 2 + c ** 2))
    return Root(s * inverse, c * inverse, sp.atan2(s, c), sp.true, det)


def _compose_root(root: Root, mapping) -> Root:
    return Root(*(_substitute(getattr(root, name), mapping)
                  for name in ("sin", "cos", "angle", "real", "discriminant")))


def fold_vector(v: sp.Matrix) -> sp.Matrix:
    return v.applyfunc(fold)


def _system(model: sp.Matrix, known: sp.Matrix, unknown) -> Type3:
    """The first pair of rows ``model_i(unknown) = known_i`` that forms a type-3 system."""
    for i in range(len(model)):
        for j in range(i + 1, len(model)):
            try:
                return classify_system(model[i] - known[i], model[j] - known[j], unknown)
            except NotRecognised:
                continue
    raise NotRecognised(f"no pair of equations determines {unknown}")


def _related(template, flipped, first_angle):
    """The angle of ``flipped`` from ``first_angle`` (the angle of ``template``) when their
    atan2 arguments differ only by signs: ``-a``, ``a + pi`` or ``pi - a``; else None."""
    if not (isinstance(template, sp.atan2) and isinstance(flipped, sp.atan2)):
        return None
    (y0, x0), (y1, x1) = template.args, flipped.args
    if _same(y1, -y0) and _same(x1, x0):
        return -first_angle
    if _same(y1, -y0) and _same(x1, -x0):
        return first_angle + _PI
    if _same(y1, y0) and _same(x1, -x0):
        return _PI - first_angle
    if _same(y1, y0) and _same(x1, x0):
        return first_angle
    return None


#: ``kind`` of :func:`recognise` for an arm without a closed form: the runtime uses the numeric
#: solver. A closed form's kind is its solver's ``KIND`` (``"closed form (spherical wrist)"``,
#: ``"closed form (UR family)"``), both starting with :data:`CLOSED_FORM`.
CLOSED_FORM, NUMERIC_ONLY = "closed form", "numeric only"


def recognise(description: Description):
    """Which inverse kinematics an arm gets: ``(solver, kind, reason)``.

    ``solver`` is the closed-form solver of the arm's family (:class:`InverseKinematics` for a
    spherical wrist, :class:`ParallelAxesInverseKinematics` for the UR family; ``kind`` its
    ``KIND``) or None (``kind`` :data:`NUMERIC_ONLY`: the runtime solves numerically);
    ``reason`` says why in a sentence. Never raises for a valid description: an arm the
    recogniser cannot solve, whatever the cause (a degenerate geometry such as every a = d = 0,
    an equation of no known type), gets the numeric solver, and the rest of its models are
    generated as for any arm.
    """
    if spherical_wrist(description):
        family, what = InverseKinematics, "spherical wrist"
        found = ("six revolute joints with a spherical wrist: Paul's method, decoupled at the "
                 "wrist centre, 8 branches")
    elif parallel_axes(description):
        family, what = ParallelAxesInverseKinematics, "axes 2, 3 and 4 parallel (UR family)"
        found = ("six revolute joints, axes 2, 3 and 4 parallel (UR family): Paul's method in "
                 "Hawkins's order, 8 branches")
    else:
        return None, NUMERIC_ONLY, ("not a six-joint revolute arm with a spherical wrist or with "
                                    "axes 2, 3 and 4 parallel (UR family)")
    try:
        solver = family(description)
    except NotRecognised as error:
        return None, NUMERIC_ONLY, f"{what}, but {error}"
    except (ArithmeticError, TypeError, ValueError) as error:
        # A geometry the derivation does not expect (a zero length it divides by, an equation
        # of another form): no closed form, never a failed generation.
        return None, NUMERIC_ONLY, (f"{what}, but the closed form could not be derived "
                                    f"({type(error).__name__}: {error})")
    return solver, solver.KIND, found


def closed_form_solver(description: Description):
    """The closed-form solver of the arm's family, or None (see :func:`recognise`)."""
    return recognise(description)[0]


def inverse_kinematics_kind(solver) -> str:
    """``"closed form (spherical wrist)"``, ``"closed form (UR family)"`` or ``"numeric only"``."""
    return NUMERIC_ONLY if solver is None else solver.KIND


def inverse_kinematic_kernels(models) -> list:
    """``[ikine]`` for an arm with a closed form that this solver recognises, else ``[]``
    (see :func:`recognise`; the outcome is ``models.inverse_kinematics``)."""
    solver = models.inverse_kinematics[0]
    if solver is None:
        return []
    try:
        return _ikine_kernels(models, solver)
    except (NotRecognised, ArithmeticError, TypeError, ValueError) as error:
        models.inverse_kinematics = (None, NUMERIC_ONLY, (
            f"{solver.KIND[len(CLOSED_FORM):].strip(' ()')}, but composing the closed form "
            f"failed ({type(error).__name__}: {error})"))
        return []


def _ikine_kernels(models, solver) -> list:
    n = models.description.n
    T = matrix_symbols("T")
    q_ref = joint_symbols("q_ref", n)
    base, tool = models._base(), models._tool()
    branches = solver.solve(T, q_ref, models.symbols.base, models.symbols.tool)
    solutions, valid, status = [], [], []
    for q, real, code in branches:
        # A branch without a real solution: NaN joint values (never a plausible pose) and
        # status -1 (no configuration).
        solutions += [Select(real, angle, sp.nan) for angle in q]
        valid.append(Select(real, 1, 0))
        status.append(Select(real, code, -1))
    return [Kernel("ikine", solver.KERNEL_DOC,
                   (Argument("T", transform_entries(T), (4, 4), True, "tool pose (4x4)"),
                    Argument("q_ref", q_ref, (n,), True,
                             "reference joint values for the singular branches (rad)"),
                    base, tool),
                   (Argument("solutions", tuple(solutions), (BRANCHES, n), True,
                             "joint values per branch (rad)"),
                    Argument("valid", tuple(valid), (BRANCHES,), True, "1.0 if reachable"),
                    Argument("status", tuple(status), (BRANCHES,), True,
                             solver.STATUS_DOC)))]
