"""Symbolic forward kinematics (MGD), Jacobians and acceleration-level kinematics.

Everything here is exact SymPy algebra on the DH rows of a :class:`~kr16_models.generator.description.
Description`; trigonometric products of parallel axes are folded into functions of angle
sums (``cos(q2 + q3)``) as each link is added, which keeps the chain in the compact form that
Khalil and Dombre print. Folding expands the products first: where the expansion would be
large (numeric twists, whose sines and cosines neither vanish nor combine), the chain is kept
as the product of the link transforms from that link on (:func:`fold_if_small`).

Conventions (see ``kr16_models/model.py``): standard DH ``T = Rz(theta) Tz(d) Tx(a) Rx(alpha)``,
modified DH ``T = Rx(alpha) Tx(a) Rz(theta) Tz(d)``; revolute ``theta = theta_i + sign_i q_i``,
prismatic ``d = d_i + sign_i q_i``. Jacobians map the axis rates ``qd`` to the tool twist
``[v; w]`` (linear velocity of the tool point, then angular velocity).
"""

from __future__ import annotations

from collections import defaultdict
from dataclasses import dataclass
from functools import cached_property

import sympy as sp
from sympy.simplify.fu import TR10i

from .description import Description
from .symbols import Symbols


def product(A: sp.Matrix, B: sp.Matrix) -> sp.Matrix:
    """``A * B``, the same matrix, without the question SymPy's product asks of every nonzero
    entry: whether zero times it is zero (``0 * oo`` is nan), which builds ``0 * entry`` and so
    asks whether the entry is finite, an assumption query through the whole expression. For the
    Jacobian of a seven-joint arm with numeric twists that was 38 s. The entries here are
    finite, and each is summed as SymPy sums it (``sdm_matmul_exraw``): the products of the
    nonzero pairs, in the order of its sparse loop, added by one ``Add``."""
    rows_b = {}
    for k in range(B.rows):
        row = {j: B[k, j] for j in range(B.cols) if B[k, j] is not sp.S.Zero}
        if row:
            rows_b[k] = row
    nonzero_b = set(rows_b)
    result = sp.zeros(A.rows, B.cols)
    for i in range(A.rows):
        row_a = {k: A[i, k] for k in range(A.cols) if A[i, k] is not sp.S.Zero}
        terms = defaultdict(list)
        for k in set(row_a) & nonzero_b:
            for j, b in rows_b[k].items():
                terms[j].append(row_a[k] * b)
        for j, products in terms.items():
            result[i, j] = sp.Add(*products)
    return result


def _times(x, y):
    """``x * y``; zero at once when either is zero (as SymPy makes it for finite factors,
    after asking the other whether it is finite: a query through the whole expression)."""
    if x is sp.S.Zero or y is sp.S.Zero:
        return sp.S.Zero
    return x * y


def cross(a: sp.Matrix, b: sp.Matrix) -> sp.Matrix:
    """The cross product of two 3-vectors as a column, ``a.cross(b)``'s entries, without
    SymPy's products by zero (:func:`_times`)."""
    return sp.Matrix([_times(a[1], b[2]) - _times(a[2], b[1]),
                      _times(a[2], b[0]) - _times(a[0], b[2]),
                      _times(a[0], b[1]) - _times(a[1], b[0])])


def fold(expr: sp.Expr) -> sp.Expr:
    """Expand, then fold products of sines and cosines into functions of angle sums.

    SymPy's ``TR10i`` pairs the terms of a sum whose coefficients agree (``a c1 c2 - a s1 s2 =
    a c12``), trying every pair: quadratic in the number of terms, each test a slow comparison
    of coefficients when they are Floats. An arm with numeric twists has many terms, each with
    its own Float (a 6R arm's tool point took 13 s). Terms whose numeric coefficients differ in
    magnitude, or whose factors other than sines and cosines differ, never pair, so the sum is
    folded group by group (:func:`_pairing_groups`), which gives the same result.
    """
    expanded = sp.expand(expr)
    if not expanded.is_Add:
        return TR10i(expanded)
    return sp.Add(*(TR10i(sp.Add(*terms)) for terms in _pairing_groups(expanded)))


def _pairing_groups(total: sp.Add) -> list:
    """The terms of ``total`` grouped by the magnitude of their numeric coefficient and their
    factors that are not a sine or cosine (or a power of one), in a deterministic order."""
    groups = {}
    for term in total.args:
        coefficient, rest = term.as_coeff_Mul()
        others = tuple(sorted((factor for factor in sp.Mul.make_args(rest)
                               if not factor.has(sp.sin, sp.cos)), key=sp.default_sort_key))
        groups.setdefault((abs(coefficient), others), []).append(term)
    return list(groups.values())


def rot_z(angle) -> sp.Matrix:
    c, s = sp.cos(angle), sp.sin(angle)
    return sp.Matrix([[c, -s, 0, 0], [s, c, 0, 0], [0, 0, 1, 0], [0, 0, 0, 1]])


def rot_x(angle) -> sp.Matrix:
    c, s = sp.cos(angle), sp.sin(angle)
    return sp.Matrix([[1, 0, 0, 0], [0, c, -s, 0], [0, s, c, 0], [0, 0, 0, 1]])


def translation(x=0, y=0, z=0) -> sp.Matrix:
    T = sp.eye(4)
    T[0, 3], T[1, 3], T[2, 3] = x, y, z
    return T


def dh_transform(convention: str, a, alpha, d, theta) -> sp.Matrix:
    """^{i-1}T_i of one DH row."""
    if convention == "standard":
        return rot_z(theta) * translation(z=d) * translation(x=a) * rot_x(alpha)
    return rot_x(alpha) * translation(x=a) * rot_z(theta) * translation(z=d)


def rot_y(angle) -> sp.Matrix:
    c, s = sp.cos(angle), sp.sin(angle)
    return sp.Matrix([[c, 0, s, 0], [0, 1, 0, 0], [-s, 0, c, 0], [0, 0, 0, 1]])


_ROTATIONS = (rot_x, rot_y, rot_z)


def axis_vector(joint) -> sp.Matrix:
    """The unit axis of a chain-form joint in its own frame, exact where it is +-1 or 0."""
    return sp.Matrix([sp.Integer(int(x)) if x == int(x) else sp.Float(repr(x), 17)
                      for x in joint.axis])


def joint_motion(joint, variable) -> sp.Matrix:
    """The motion of a chain-form joint: a rotation by ``variable`` about its axis (revolute)
    or a translation by ``variable`` along it (prismatic). An axis along a coordinate axis
    gives the elementary rotation (``Ry(-q)`` for the axis -y); another axis, Rodrigues'
    formula R = c I + s [u]x + (1 - c) u u^T."""
    u = axis_vector(joint)
    if joint.type == "prismatic":
        return translation(*(u * variable))
    along = [k for k in range(3) if u[k] != 0]
    if len(along) == 1:
        k = along[0]
        return _ROTATIONS[k](u[k] * variable)
    c, s = sp.cos(variable), sp.sin(variable)
    T = sp.eye(4)
    T[:3, :3] = c * sp.eye(3) + s * skew(u) + (1 - c) * (u * u.T)
    return T


def chain_transform(joint, variable) -> sp.Matrix:
    """^{i-1}T_i of a chain-form joint: its constant origin (pose in the parent link frame)
    times its motion."""
    return joint.origin.matrix() * joint_motion(joint, variable)


def skew(v) -> sp.Matrix:
    return sp.Matrix([[0, -v[2], v[1]], [v[2], 0, -v[0]], [-v[1], v[0], 0]])


#: Largest number of terms (the bound of :func:`_terms`) of an entry of a product of folded
#: factors (a link added to the chain, the tool point, a joint axis) for which the product is
#: folded (:func:`fold_if_small`). Folding pays while the expansion is short: it merges the
#: angle sums of parallel axes and drops the terms an exact twist zeroes. Past a few terms the
#: products are shorter after CSE: the KR 16-2 folds its first five links (at most 4 terms)
#: and multiplies in the sixth and the tool (fkine 272 -> 247 operations, jacob0 419 -> 388,
#: no kernel longer than with every link folded); the Panda in modified DH folds four links
#: (fkine 572 -> 309); with numeric twists it folds two, where folding all seven took
#: minutes and gave fkine 6745 operations against 755 as products.
FOLD_TERMS = 4


#: Largest ``J qd`` entry (in :func:`_terms`) whose derivative is summed over the joints; a
#: larger one is differentiated in one pass (see ``jdot_qd_from_flange``).
ONE_PASS_TERMS = 150


def _terms(expr) -> int:
    """An upper bound on the number of terms of ``expand(expr)``, without expanding."""
    if expr.is_Add:
        return sum(_terms(a) for a in expr.args)
    if expr.is_Mul:
        count = 1
        for a in expr.args:
            count *= _terms(a)
        return count
    if expr.is_Pow and expr.exp.is_Integer and expr.exp > 0:
        return _terms(expr.base) ** int(expr.exp)
    return 1


def fold_if_small(matrix: sp.Matrix) -> sp.Matrix:
    """``matrix`` folded entry by entry (:func:`fold`) when no entry expands to more than
    :data:`FOLD_TERMS` terms, else ``matrix`` as it is: a product of folded factors, each
    entry a short sum of products of the factors' entries, which the kernels' CSE shares."""
    if max(map(_terms, matrix), default=0) <= FOLD_TERMS:
        return matrix.applyfunc(fold)
    return matrix


#: Below this value of cos(pitch) the roll-pitch-yaw extraction takes its singular branch.
RPY_SINGULAR_COS = sp.Float("1e-12")


def rpy_rate_matrix(roll, pitch, yaw) -> sp.Matrix:
    """E(phi) with w = E(phi) [roll_dot, pitch_dot, yaw_dot] for R = Rz(yaw) Ry(pitch) Rx(roll)."""
    return sp.Matrix([
        [sp.cos(yaw) * sp.cos(pitch), -sp.sin(yaw), 0],
        [sp.sin(yaw) * sp.cos(pitch), sp.cos(yaw), 0],
        [-sp.sin(pitch), 0, 1],
    ])


@dataclass
class Kinematics:
    """The closed-form kinematic models of one arm.

    Attributes are computed on first use and cached: ``transforms`` (^{i-1}T_i),
    ``chain`` (^0T_i), ``pose`` (world pose of the tool, with symbolic base and tool inputs).
    """

    description: Description
    symbols: Symbols

    @cached_property
    def joint_variables(self) -> tuple:
        """(theta_i, d_i) of each row as functions of the axis value q_i."""
        rows = []
        for joint, q in zip(self.description.joints, self.symbols.q):
            if joint.revolute:
                rows.append((joint.theta + joint.sign * q, joint.d))
            else:
                rows.append((joint.theta, joint.d + joint.sign * q))
        return tuple(rows)

    @cached_property
    def transforms(self) -> tuple:
        """^{i-1}T_i for i = 1..n."""
        convention = self.description.convention
        if convention == "chain":
            return tuple(chain_transform(joint, q)
                         for joint, q in zip(self.description.joints, self.symbols.q))
        return tuple(dh_transform(convention, joint.a, joint.alpha, d, theta)
                     for joint, (theta, d) in zip(self.description.joints, self.joint_variables))

    @cached_property
    def chain(self) -> tuple:
        """^0T_i for i = 1..n, folded link by link while the folds stay small
        (:func:`fold_if_small`); a link whose fold would be large and every link after it are
        multiplied in as products."""
        frames, T = [], sp.eye(4)
        for transform in self.transforms:
            T = fold_if_small(T * transform)
            frames.append(T)
        return tuple(frames)

    @cached_property
    def axes(self) -> tuple:
        """(z, o) per joint in frame 0: the unit vector of joint i's motion axis and a point on
        it (z_{i-1}, o_{i-1} in standard DH; z_i, o_i in modified DH; in the chain form the
        joint's own axis in frame i, and o_i)."""
        if self.description.convention == "chain":
            return tuple((fold_if_small(F[:3, :3] * axis_vector(joint)), F[:3, 3])
                         for joint, F in zip(self.description.joints, self.chain))
        if self.description.convention == "standard":
            frames = (sp.eye(4),) + self.chain[:-1]
        else:
            frames = self.chain
        return tuple((F[:3, 2], F[:3, 3]) for F in frames)

    def world(self, T: sp.Matrix) -> sp.Matrix:
        """Base pose times a frame-0 transform."""
        return product(self.symbols.base, T)

    @cached_property
    def pose(self) -> sp.Matrix:
        """World pose of the tool: base ^0T_n tool."""
        return product(product(self.symbols.base, self.chain[-1]), self.symbols.tool)

    @cached_property
    def tool_point(self) -> sp.Matrix:
        """Position of the tool point in frame 0."""
        T = self.chain[-1]
        return fold_if_small(T[:3, 3] + T[:3, :3] * self.symbols.tool[:3, 3])

    @cached_property
    def jacobian_frame0(self) -> sp.Matrix:
        """Geometric Jacobian of the tool point in frame 0.

        Column i: ``[dp/dq_i; sign_i z]`` for a revolute joint, ``[dp/dq_i; 0]`` for a
        prismatic one, p the tool point (:attr:`tool_point`). p depends on q_i through
        ``theta_i = theta + sign_i q_i`` or ``d_i = d + sign_i q_i``, so ``dp/dq_i`` is the
        cross-product rule's ``sign_i z x (p - o)`` (revolute) or ``sign_i z`` (prismatic);
        the derivative of the folded p is already folded, where the cross product must be
        expanded and folded again (for an arm of seven joints or numeric twists, minutes),
        and it is the shorter after CSE on every shipped arm (the KR 16-2's jacob0 388
        operations against 450 by the cross product, jdot_qd 507 against 616).
        """
        p = self.tool_point
        columns = []
        for joint, q, (z, _) in zip(self.description.joints, self.symbols.q, self.axes):
            angular = joint.sign * z if joint.revolute else sp.zeros(3, 1)
            columns.append(p.diff(q).col_join(angular))
        return sp.Matrix.hstack(*columns)

    @cached_property
    def flange_jacobian(self) -> sp.Matrix:
        """Geometric Jacobian of the origin of frame n in frame 0: the tool point's
        (:attr:`jacobian_frame0`) at a zero tool offset, the Jacobian without the tool from
        which :attr:`jacob0_from_flange` and :attr:`jacobe_from_flange` move to the tool
        point (a substitution, not a second derivation)."""
        return self.jacobian_frame0.xreplace({t: sp.Integer(0) for t in self.symbols.tool[:3, 3]})

    @cached_property
    def jacob0(self) -> sp.Matrix:
        """Geometric Jacobian in the world frame: blockdiag(R_base, R_base) J_frame0."""
        R = self.symbols.base[:3, :3]
        J = self.jacobian_frame0
        return sp.Matrix.vstack(product(R, J[:3, :]), product(R, J[3:, :]))

    @cached_property
    def jacobe(self) -> sp.Matrix:
        """Geometric Jacobian in the tool frame: blockdiag(R^T, R^T) J_frame0, R = R_0n R_tool."""
        R = product(self.chain[-1][:3, :3], self.symbols.tool[:3, :3]).T
        J = self.jacobian_frame0
        return sp.Matrix.vstack(product(R, J[:3, :]), product(R, J[3:, :]))

    @cached_property
    def jacob0_from_flange(self) -> sp.Matrix:
        """:attr:`jacob0` as the flange's Jacobian moved to the tool point, in products:
        ``v_tool = v_flange + w x (R_0n t)``, then blockdiag(R_base, R_base).

        The same function as :attr:`jacob0`, whose tool point is folded into the angle sums
        with the tool's offset ``t``: with ``t`` and the base as symbols this form keeps far
        fewer operations; with their nominal values folded in, the other may be shorter
        (:class:`~kr16_models.generator.kernel.Kernel`'s ``specialised_derivations``)."""
        J = self.flange_jacobian
        r = product(self.chain[-1][:3, :3], self.symbols.tool[:3, 3])
        linear = sp.Matrix.hstack(*[J[:3, i] + cross(J[3:, i], r) for i in range(J.cols)])
        R = self.symbols.base[:3, :3]
        return sp.Matrix.vstack(product(R, linear), product(R, J[3:, :]))

    @cached_property
    def jacobe_from_flange(self) -> sp.Matrix:
        """:attr:`jacobe` from the flange's Jacobian in frame n, in products: with
        ``(v_n, w_n) = blockdiag(R_0n^T, R_0n^T) J_flange``, ``v = v_n + w_n x t``, then
        blockdiag(R_tool^T, R_tool^T) (see :attr:`jacob0_from_flange`)."""
        J = self.flange_jacobian
        R_n = self.chain[-1][:3, :3].T
        linear, angular = product(R_n, J[:3, :]), product(R_n, J[3:, :])
        t = self.symbols.tool[:3, 3]
        linear = sp.Matrix.hstack(*[linear[:, i] + cross(angular[:, i], t)
                                    for i in range(J.cols)])
        R = self.symbols.tool[:3, :3].T
        return sp.Matrix.vstack(product(R, linear), product(R, angular))

    @cached_property
    def rpy(self) -> tuple:
        """Roll, pitch, yaw of the world tool pose, R = Rz(yaw) Ry(pitch) Rx(roll).

        Regular case: yaw = atan2(r21, r11), pitch = atan2(-r31, sqrt(r11^2 + r21^2)),
        roll = atan2(r32, r33). At pitch = +-pi/2 (sqrt(r11^2 + r21^2) < RPY_SINGULAR_COS, where
        rounding makes the regular formulas meaningless) only roll -+ yaw is defined: roll is set
        to 0 and yaw = atan2(-r12, r22).
        """
        R = self.pose[:3, :3]
        cos_pitch = self._cos_pitch
        # To simplify sqrt(x), atan2(y, x) or a Piecewise of conditions on them, SymPy asks
        # the assumptions of the whole expression (is x positive, is the condition decided):
        # 20 s for a seven-joint arm with numeric twists, which cannot be decided anyway for
        # a pose that moves (sums of products of sines and cosines), so they are built as they
        # are written. A pose that does not move is a number: then SymPy evaluates them.
        moving = not cos_pitch.is_number
        singular = sp.StrictLessThan(cos_pitch, RPY_SINGULAR_COS, evaluate=not moving)
        pitch = sp.atan2(-R[2, 0], cos_pitch, evaluate=not moving)
        yaw = sp.Piecewise((sp.atan2(-R[0, 1], R[1, 1]), singular),
                           (sp.atan2(R[1, 0], R[0, 0]), True), evaluate=not moving)
        roll = sp.Piecewise((sp.Integer(0), singular), (sp.atan2(R[2, 1], R[2, 2]), True),
                            evaluate=not moving)
        return roll, pitch, yaw

    @cached_property
    def _cos_pitch(self) -> sp.Expr:
        """cos(pitch) = sqrt(r11^2 + r21^2) of the tool's world rotation, the square root as
        written (see :attr:`rpy`) unless the pose is a number."""
        R = self.pose[:3, :3]
        squares = R[0, 0] ** 2 + R[1, 0] ** 2
        return sp.Pow(squares, sp.S.Half, evaluate=squares.is_number)

    @cached_property
    def jacob_analytic(self) -> sp.Matrix:
        """Analytic Jacobian for x = (p, roll, pitch, yaw): blockdiag(I, E(phi)^-1) jacob0.

        E^-1 is written with the entries of R (cos pitch = sqrt(r11^2 + r21^2), sin pitch = -r31,
        cos yaw = r11 / cos pitch, sin yaw = r21 / cos pitch); it is singular at pitch = +-pi/2.
        """
        return self.analytic_jacobian(self.jacob0)

    @cached_property
    def jacob_analytic_from_flange(self) -> sp.Matrix:
        """:attr:`jacob_analytic` from :attr:`jacob0_from_flange`."""
        return self.analytic_jacobian(self.jacob0_from_flange)

    def analytic_jacobian(self, J: sp.Matrix) -> sp.Matrix:
        """blockdiag(I, E(phi)^-1) J for a geometric Jacobian J in the world frame."""
        return sp.Matrix.vstack(J[:3, :], product(self._rpy_rate_inverse, J[3:, :]))

    @cached_property
    def _rpy_rate_inverse(self) -> sp.Matrix:
        """E(phi)^-1 in the entries of the tool's world rotation (see :attr:`jacob_analytic`)."""
        R = self.pose[:3, :3]
        cp = self._cos_pitch
        sp_, cy, sy = -R[2, 0], R[0, 0] / cp, R[1, 0] / cp
        # Inverse of E(phi) = [[cy cp, -sy, 0], [sy cp, cy, 0], [-sp, 0, 1]].
        return sp.Matrix([
            [cy / cp, sy / cp, 0],
            [-sy, cy, 0],
            [cy * sp_ / cp, sy * sp_ / cp, 1],
        ])

    @cached_property
    def _tool_point_rates(self) -> sp.Matrix:
        """J qd of the tool point in frame 0."""
        return product(self.jacobian_frame0, sp.Matrix(self.symbols.qd))

    @cached_property
    def jdot_qd_is_small(self) -> bool:
        """Whether the tool point's ``J qd`` is of the size the project ships (at most
        :data:`ONE_PASS_TERMS` terms per entry), so that :attr:`jdot_qd` is derived; for a
        larger one (seven joints, numeric twists) that takes minutes, and only
        :attr:`jdot_qd_from_flange` is."""
        return max(_terms(e) for e in self._tool_point_rates) <= ONE_PASS_TERMS

    @cached_property
    def jdot_qd(self) -> sp.Matrix:
        """J_dot(q, qd) qd in the world frame (tool acceleration at qdd = 0: linear
        acceleration of the tool point, then angular acceleration) as
        ``sum_k d(J qd)/dq_k qd_k`` of the tool point's ``J qd``, its tool offset folded into
        the angle sums (for an arm whose ``J qd`` is small: :attr:`jdot_qd_is_small`)."""
        derivative = self._rates_derivative(self._tool_point_rates)
        R = self.symbols.base[:3, :3]
        return sp.Matrix.vstack(product(R, derivative[:3, :]), product(R, derivative[3:, :]))

    @cached_property
    def jdot_qd_from_flange(self) -> sp.Matrix:
        """:attr:`jdot_qd` from the flange's acceleration: with
        ``(a_f, alpha) = d(J_flange qd)/dt = sum_k d(J_flange qd)/dq_k qd_k`` and
        ``w = J_w qd``, the tool point ``o_n + r``, ``r = R_0n t``, accelerates by
        ``a_f + alpha x r + w x (w x r)``; then blockdiag(R_base, R_base).

        The flange's ``J qd`` has no tool terms, so its derivative is far shorter than the tool
        point's (the KR16's general kernel: 651 operations against 1935). It is summed over the
        joints for the arms of the size the project ships; for a larger ``J qd`` (seven joints,
        numeric twists: more than :data:`ONE_PASS_TERMS` terms) taken in one pass
        (:func:`time_derivative`), the same derivative in a fraction of the time."""
        rates = product(self.flange_jacobian, sp.Matrix(self.symbols.qd))
        derivative = self._rates_derivative(rates)
        w, alpha = rates[3:, :], derivative[3:, :]
        r = product(self.chain[-1][:3, :3], self.symbols.tool[:3, 3])
        linear = derivative[:3, :] + cross(alpha, r) + cross(w, cross(w, r))
        R = self.symbols.base[:3, :3]
        return sp.Matrix.vstack(product(R, linear), product(R, alpha))

    def _rates_derivative(self, rates: sp.Matrix) -> sp.Matrix:
        """d(rates)/dt at qdd = 0 for rates = J qd: ``sum_k d(rates)/dq_k qd_k``, or for an
        entry over :data:`ONE_PASS_TERMS` terms the same derivative in one pass
        (:func:`time_derivative`)."""
        q, qd = self.symbols.q, self.symbols.qd
        if max(_terms(e) for e in rates) <= ONE_PASS_TERMS:
            derivative = sp.zeros(rates.rows, 1)
            for qk, qdk in zip(q, qd):
                derivative += rates.diff(qk) * qdk
            return derivative
        memo = {}
        return rates.applyfunc(lambda e: time_derivative(e, dict(zip(q, qd)), memo))


def time_derivative(expr, rates: dict, memo: dict | None = None) -> sp.Expr:
    """``sum_k d(expr)/dq_k rates[q_k]``, the total time derivative of ``expr`` along the joint
    rates, in one walk of the expression: a sine or cosine of a sum of joint variables
    (``c23``) gives ``-s23 (qd2 + qd3)`` once, where differentiating by each q_k and summing
    rebuilds the whole expression once per joint and sums n large expressions."""
    memo = {} if memo is None else memo
    variables = set(rates)

    def walk(e):
        if e in rates:
            return rates[e]
        if not (e.free_symbols & variables):
            return sp.Integer(0)
        result = memo.get(e)
        if result is not None:
            return result
        if e.is_Add:
            result = sp.Add(*(walk(a) for a in e.args))
        elif e.is_Mul:
            args = e.args
            terms = []
            for i, a in enumerate(args):
                da = walk(a)
                if da != 0:
                    terms.append(sp.Mul(*args[:i], da, *args[i + 1:]))
            result = sp.Add(*terms)
        elif e.is_Pow and not (e.exp.free_symbols & variables):
            result = e.exp * e.base ** (e.exp - 1) * walk(e.base)
        elif isinstance(e, sp.sin):
            result = sp.cos(e.args[0]) * walk(e.args[0])
        elif isinstance(e, sp.cos):
            result = -sp.sin(e.args[0]) * walk(e.args[0])
        else:
            result = sp.Add(*(e.diff(v) * rate for v, rate in rates.items()))
        memo[e] = result
        return result

    return walk(sp.sympify(expr))
