"""Closed-form inverse geometric model (MGI) by Paul's method, decoupled at the wrist centre.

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
from .kernel import Argument, Kernel
from .kinematics import dh_transform, fold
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
    the same over four states (:class:`generator.emit_c.VectorPrinter`)."""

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
        return f"kernel_v4_sqrt({printer.vector(self.args[0])})"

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
        return f"kernel_v4_select(({x} > 0.0), {x}, kernel_v4_set1(0.0))"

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
    the whole composed expressions)."""
    conditions = [c for c in conditions if c is not sp.true]
    if not conditions:
        return sp.true
    return conditions[0] if len(conditions) == 1 else sp.And(*conditions, evaluate=False)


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
    first, second = joints[3:5] if description.convention == "standard" else joints[4:6]
    middle = joints[4]
    return (first.a == 0 and second.a == 0 and middle.d == 0
            and sp.sin(first.alpha) != 0 and sp.sin(second.alpha) != 0)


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

    def __init__(self, description: Description):
        if not spherical_wrist(description):
            raise NotRecognised(f"{description.name}: no spherical wrist")
        self.description = description
        self.n = description.n
        self.theta = joint_symbols("theta", self.n)
        conv = description.convention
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
        wrist = fold_vector((A1 * A2 * A3 * A4)[:3, 3])
        if any(e.has(t4) for e in wrist):
            raise NotRecognised("the wrist centre depends on theta4")
        W = A5 * A6
        self.wrist_in_frame6 = (-(W[:3, :3].T * W[:3, 3])).applyfunc(sp.simplify)
        if self.wrist_in_frame6.has(t5) or self.wrist_in_frame6.has(t6):
            raise NotRecognised("the wrist centre moves with theta5 or theta6")

        # Step 1: ^1T_0 P = ^1T_4 O. Template symbols: the wrist centre in frame 0.
        self.p = sp.Matrix(sp.symbols("px py pz", real=True))
        self.c1, self.s1 = sp.symbols("c1 s1", real=True)
        left = (_rigid_inverse(A1) * self.p.col_join(sp.Matrix([1])))[:3, 0].applyfunc(
            lambda e: sp.expand(sp.trigsimp(e)))
        right = fold_vector((A2 * A3 * A4)[:3, 3])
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


#: ``kind`` of :func:`recognise`: the emitted closed form, or none (the runtime's numeric solver).
CLOSED_FORM, NUMERIC_ONLY = "closed form", "numeric only"


def recognise(description: Description):
    """Which inverse kinematics an arm gets: ``(solver, kind, reason)``.

    ``solver`` is an :class:`InverseKinematics` (``kind`` :data:`CLOSED_FORM`) or None
    (:data:`NUMERIC_ONLY`: the runtime solves numerically); ``reason`` says why in a sentence.
    Never raises for a valid description: an arm the recogniser cannot solve, whatever the
    cause (a degenerate geometry such as every a = d = 0, an equation of no known type), gets
    the numeric solver, and the rest of its models are generated as for any arm.
    """
    if not spherical_wrist(description):
        return None, NUMERIC_ONLY, ("not a six-joint revolute arm whose last three axes meet "
                                    "in one point (spherical wrist)")
    try:
        solver = InverseKinematics(description)
    except NotRecognised as error:
        return None, NUMERIC_ONLY, f"spherical wrist, but {error}"
    except (ArithmeticError, TypeError, ValueError) as error:
        # A geometry the derivation does not expect (a zero length it divides by, an equation
        # of another form): no closed form, never a failed generation.
        return None, NUMERIC_ONLY, (f"spherical wrist, but the closed form could not be derived "
                                    f"({type(error).__name__}: {error})")
    return solver, CLOSED_FORM, ("six revolute joints with a spherical wrist: Paul's method, "
                                 "decoupled at the wrist centre, 8 branches")


def inverse_kinematic_kernels(models) -> list:
    """``[ikine]`` for an arm with a spherical wrist that this solver recognises, else ``[]``
    (see :func:`recognise`; the outcome is ``models.inverse_kinematics``)."""
    solver = models.inverse_kinematics[0]
    if solver is None:
        return []
    try:
        return _ikine_kernels(models, solver)
    except (NotRecognised, ArithmeticError, TypeError, ValueError) as error:
        models.inverse_kinematics = (None, NUMERIC_ONLY, (
            f"spherical wrist, but composing the closed form failed ({type(error).__name__}: "
            f"{error})"))
        return []


def _ikine_kernels(models, solver) -> list:
    description = models.description
    n = description.n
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
    doc = ("Every closed-form inverse kinematics solution (Paul's method, wrist decoupling):\n"
           "the joint values q with base . 0T_n(q) . tool = T, 8 branches b = 4 i1 + 2 i3 + i4\n"
           "(shoulder, elbow, wrist root). valid[b] = 0 where the branch has no solution (then\n"
           "solutions[b] is NaN and status[b] = -1). status[b]: KUKA Status bits (1: wrist\n"
           "centre behind axis 1, 2: A3 at or above its stretched-arm angle, 4: A5 <= 0).\n"
           "Shoulder singularity: q1 from q_ref; wrist singularity (q5 = 0): q4 = q_ref[3].\n"
           "Joint limits not applied.")
    return [Kernel("ikine", doc,
                   (Argument("T", transform_entries(T), (4, 4), True, "tool pose (4x4)"),
                    Argument("q_ref", q_ref, (n,), True,
                             "reference joint values for the singular branches (rad)"),
                    base, tool),
                   (Argument("solutions", tuple(solutions), (BRANCHES, n), True,
                             "joint values per branch (rad)"),
                    Argument("valid", tuple(valid), (BRANCHES,), True, "1.0 if reachable"),
                    Argument("status", tuple(status), (BRANCHES,), True,
                             "KUKA Status bits per branch (-1: no solution)")))]
