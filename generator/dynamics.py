"""Symbolic dynamic models: Lagrange (M, C, Q, energies), the composite rigid body algorithm
(M) and recursive Newton-Euler (tau, Q).

Both routes work on the standard inertial parameters of each link, expressed in its DH frame
about the frame origin (Khalil and Dombre): the tensor entries XX..ZZ, the first moments
MS = (MX, MY, MZ) = M * centre of mass, the mass M, plus the rotor inertia Ia reflected to the
joint, and Coulomb friction Fc_pos, Fc_neg (one magnitude per direction of motion) and viscous
friction Fv. All are symbols, so the emitted kernels take the parameter vector at run time and
every model is linear in it.

Velocities are propagated link by link in each link's own frame, so that every entry stays a
short product of single-joint rotations:

* ``omega_j = B_j qd`` and ``V_j = A_j qd`` (angular velocity of link j and linear velocity of
  its frame origin, in frame j) give the kinetic energy
  ``E_j = 1/2 (omega^T J_j omega + M_j V^T V + 2 MS_j . (V x omega))``, hence
  ``M = sum_j B^T J B + M_j A^T A + B^T S(MS) A - A^T S(MS) B`` (+ Ia on the diagonal); the
  same M, in about half the operations, by the composite rigid body algorithm (the inertia of
  the links a joint moves, carried down the chain), which the kernels and C use;
* ``C_ij = sum_k Gamma_ijk qd_k`` with the Christoffel symbols
  ``Gamma_ijk = 1/2 (dM_ij/dq_k + dM_ik/dq_j - dM_jk/dq_i)``, so that ``M_dot - 2C`` is
  skew-symmetric;
* ``Q = dU/dq`` with ``U = -sum_j g0 . (M_j o_j + R_0j MS_j)``;
* Newton-Euler: outward recursion of omega, omega_dot, V_dot (gravity as a base acceleration),
  link wrenches ``F = M V_dot + omega_dot x MS + omega x (omega x MS)``,
  ``N = J omega_dot + omega x J omega + MS x V_dot``, inward recursion of the transmitted
  wrench, and the joint torque as its component along the joint axis.
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import cached_property

import sympy as sp

from kr16_models.model import PARAMETER_NAMES, PARAMETERS_PER_LINK

from .kinematics import Kinematics, axis_vector, cross, product, skew

E_Z = sp.Matrix([0, 0, 1])


@dataclass
class LinkParameters:
    J: sp.Matrix      # inertia tensor about the frame origin, in the link frame
    MS: sp.Matrix     # first moments
    M: sp.Symbol
    Ia: sp.Symbol
    Fc_pos: sp.Symbol  # Coulomb friction magnitude while qd > 0
    Fc_neg: sp.Symbol  # ... while qd < 0
    Fv: sp.Symbol


def body_inertia_to_parent(R, P, J, MS, M) -> tuple:
    """A rigid body's (J, MS, M) about the origin of a frame, in its axes, as (J', MS', M) about
    the origin of the parent frame in the parent's axes, the frame being at ``P`` turned by
    ``R`` in the parent: with ``g = R MS``, ``MS' = g + M P`` and ``J' = R J R^T + M (|P|^2 I -
    P P^T) + 2 (P . g) I - P g^T - g P^T`` (``J = sum m (|r|^2 I - r r^T)`` with ``r' = P +
    R r``)."""
    g = product(R, MS)
    rotated = product(product(R, J), R.T)
    squared, along = product(P.T, P)[0], product(P.T, g)[0]
    # |P|^2 - P_a^2 is the sum of the other two squares (SymPy's sum cancels the third).
    shifted = sp.Matrix(3, 3, lambda a, b: (
        rotated[a, b] + M * ((squared if a == b else 0) - P[a] * P[b])
        + (2 * along if a == b else 0) - P[a] * g[b] - g[a] * P[b]))
    return shifted, g + M * P, M


def positive(x) -> sp.Expr:
    """H(x): 1 for x > 0, 0 otherwise (so 0 at rest), the switch of Coulomb friction."""
    return sp.Heaviside(x, 0)


class Dynamics:
    """The dynamic models of one arm, derived from its :class:`Kinematics`."""

    def __init__(self, kinematics: Kinematics):
        self.kinematics = kinematics
        self.description = kinematics.description
        self.symbols = kinematics.symbols
        self.n = self.description.n

    # Data -------------------------------------------------------------------------------
    @cached_property
    def links(self) -> tuple:
        links = []
        for j in range(1, self.n + 1):
            p = self.symbols.link_parameters(j)
            J = sp.Matrix([[p["XX"], p["XY"], p["XZ"]], [p["XY"], p["YY"], p["YZ"]],
                           [p["XZ"], p["YZ"], p["ZZ"]]])
            links.append(LinkParameters(J, sp.Matrix([p["MX"], p["MY"], p["MZ"]]), p["M"],
                                        p["Ia"], p["Fc_pos"], p["Fc_neg"], p["Fv"]))
        return tuple(links)

    def _rotation_position(self, j: int):
        """^{j-1}R_j and ^{j-1}P_j (0-based j: the transform of row j)."""
        T = self.kinematics.transforms[j]
        return T[:3, :3], T[:3, 3]

    def _axis_terms(self, j: int, rate):
        """(angular, linear) joint contributions along the joint axis (z in DH, the joint's own
        axis in the chain form): sign * rate for the joint's kind."""
        joint = self.description.joints[j]
        contribution = joint.sign * rate * self._axis(j)
        if joint.revolute:
            return contribution, sp.zeros(3, 1)
        return sp.zeros(3, 1), contribution

    def _axis(self, j: int) -> sp.Matrix:
        """The axis of joint j in its frame (0-based j): z in DH, the given axis in the chain
        form (whose joints act at O_j, as in modified DH)."""
        if self.description.convention == "chain":
            return axis_vector(self.description.joints[j])
        return E_Z

    # Lagrange ---------------------------------------------------------------------------
    @cached_property
    def link_jacobians(self) -> tuple:
        """(A_j, B_j) per link: V_j = A_j qd, omega_j = B_j qd, both in frame j (3 x n each)."""
        n = self.n
        standard = self.description.convention == "standard"
        A, B = sp.zeros(3, n), sp.zeros(3, n)
        result = []
        for j in range(n):
            R, P = self._rotation_position(j)
            unit = sp.zeros(n, 1)
            unit[j] = 1
            angular, linear = self._axis_terms(j, 1)
            A_new, B_new = sp.zeros(3, n), sp.zeros(3, n)
            for k in range(n):
                a_k, b_k = A[:, k], B[:, k]
                if standard:  # joint j turns about z_{j-1}: add it before moving to O_j
                    w = b_k + (angular if k == j else sp.zeros(3, 1))
                    v = a_k + cross(w, P) + (linear if k == j else sp.zeros(3, 1))
                    B_new[:, k], A_new[:, k] = product(R.T, w), product(R.T, v)
                else:  # modified: move to O_j, then add the joint about z_j
                    B_new[:, k] = product(R.T, b_k) + (angular if k == j else sp.zeros(3, 1))
                    A_new[:, k] = (product(R.T, a_k + cross(b_k, P))
                                   + (linear if k == j else sp.zeros(3, 1)))
            A, B = A_new, B_new
            result.append((A, B))
        return tuple(result)

    @cached_property
    def inertia(self) -> sp.Matrix:
        """M(q) by the composite rigid body algorithm, symmetric, rotor inertias on the diagonal.

        The links j..n moving with joint j form one rigid body, of inertia ``W_j = I_j +
        X_{j+1}(W_{j+1})`` in frame j (:func:`body_inertia_to_parent`). Moving joint j at unit
        rate, that body has the momentum ``F_j`` (angular about the axis frame's origin, then
        linear): ``(W u, u x MS)`` for a revolute axis u, ``(MS x u, M u)`` for a prismatic one.
        ``M_ij`` (i <= j) is that momentum carried to the frame of axis i (``n' = R n + P x R f``,
        ``f' = R f``) and projected on the axis: its angular part for a revolute joint, linear for
        a prismatic one. The same matrix as :attr:`inertia_lagrange` (Walker and Orin's method 3,
        Featherstone's CRBA), in products of the link transforms rather than sums over the
        links of their Jacobians' products: about half the operations.
        """
        n, joints = self.n, self.description.joints
        standard = self.description.convention == "standard"
        bodies = [None] * n
        for j in reversed(range(n)):
            link = self.links[j]
            body = (link.J, link.MS, link.M)
            if j + 1 < n:
                carried = body_inertia_to_parent(*self._rotation_position(j + 1), *bodies[j + 1])
                body = tuple(a + b for a, b in zip(body, carried))
            bodies[j] = body
        # The frame of axis j: frame j-1 in standard DH (the joint turns about z_{j-1}), frame j
        # otherwise (modified DH and the chain form).
        if standard:
            bodies = [body_inertia_to_parent(*self._rotation_position(j), *body)
                      for j, body in enumerate(bodies)]

        axes = [joint.sign * self._axis(j) for j, joint in enumerate(joints)]

        def projected(i, angular, linear):
            return product(axes[i].T, angular if joints[i].revolute else linear)[0]

        M = sp.zeros(n, n)
        for j in range(n):
            J, MS, mass = bodies[j]
            u = axes[j]
            angular, linear = (product(J, u), cross(u, MS)) if joints[j].revolute else \
                (cross(MS, u), mass * u)
            M[j, j] = projected(j, angular, linear) + self.links[j].Ia
            for i in reversed(range(j)):
                R, P = self._rotation_position(i if standard else i + 1)
                linear = product(R, linear)
                angular = product(R, angular) + cross(P, linear)
                M[i, j] = M[j, i] = projected(i, angular, linear)
        return M

    @cached_property
    def inertia_lagrange(self) -> sp.Matrix:
        """M(q) from the kinetic energy, summed over the links (see the module's docstring):
        the same matrix as :attr:`inertia`, symmetric, rotor inertias on the diagonal."""
        n = self.n
        M = sp.zeros(n, n)
        for (A, B), link in zip(self.link_jacobians, self.links):
            S = skew(link.MS)
            M += (product(product(B.T, link.J), B) + link.M * product(A.T, A)
                  + product(product(B.T, S), A) - product(product(A.T, S), B))
        for i, link in enumerate(self.links):
            M[i, i] += link.Ia
        # Exact symmetry: build the lower triangle from the upper one.
        return sp.Matrix(n, n, lambda i, j: M[min(i, j), max(i, j)])

    @cached_property
    def christoffel(self) -> tuple:
        """Gamma[i][j][k] = 1/2 (dM_ij/dq_k + dM_ik/dq_j - dM_jk/dq_i), symmetric in j, k."""
        n, q, M = self.n, self.symbols.q, self.inertia
        # M is symmetric: differentiate each distinct entry once.
        upper = {(i, j): [M[i, j].diff(q[k]) for k in range(n)]
                 for i in range(n) for j in range(i, n)}
        dM = [[upper[min(i, j), max(i, j)] for j in range(n)] for i in range(n)]
        return tuple(tuple(tuple((dM[i][j][k] + dM[i][k][j] - dM[j][k][i]) / 2
                                 for k in range(n)) for j in range(n)) for i in range(n))

    @cached_property
    def coriolis(self) -> sp.Matrix:
        """C(q, qd) with C_ij = sum_k Gamma_ijk qd_k."""
        n, qd, G = self.n, self.symbols.qd, self.christoffel
        return sp.Matrix(n, n, lambda i, j: sp.Add(*[G[i][j][k] * qd[k] for k in range(n)]))

    @cached_property
    def potential_energy(self) -> sp.Expr:
        """U(q) = -sum_j g0 . (M_j o_j + R_0j MS_j), g0 the gravity in frame 0."""
        g = sp.Matrix(self.symbols.gravity)
        U = 0
        for T, link in zip(self.kinematics.chain, self.links):
            U -= product(g.T, link.M * T[:3, 3] + product(T[:3, :3], link.MS))[0]
        return U

    @cached_property
    def gravity(self) -> sp.Matrix:
        """Q(q) = dU/dq."""
        return sp.Matrix([self.potential_energy.diff(qi) for qi in self.symbols.q])

    @cached_property
    def gravity_at_rest(self) -> sp.Matrix:
        """Q(q) as the Newton-Euler torques at rest (qd = qdd = 0, no wrench): the same function
        as :attr:`gravity`, in the recursion's products rather than in sums of angle terms."""
        zero = [sp.Integer(0)] * self.n
        return self.newton_euler(zero, zero, self.symbols.gravity)

    @cached_property
    def kinetic_energy(self) -> sp.Expr:
        """E = 1/2 qd^T M(q) qd (rotor inertias included)."""
        qd = sp.Matrix(self.symbols.qd)
        return product(product(qd.T, self.inertia), qd)[0] / 2

    @cached_property
    def friction(self) -> sp.Matrix:
        """Fc_pos H(qd) - Fc_neg H(-qd) + Fv qd, H(x) = 1 for x > 0 and 0 otherwise: the torque
        the drive supplies against friction (``Fc sign(qd) + Fv qd`` when
        ``Fc_pos = Fc_neg = Fc``)."""
        return sp.Matrix([link.Fc_pos * positive(v) - link.Fc_neg * positive(-v) + link.Fv * v
                          for link, v in zip(self.links, self.symbols.qd)])

    # Newton-Euler -----------------------------------------------------------------------
    def _forward(self, q_rates, accelerations, gravity) -> list:
        """Outward recursion: (omega_j, omega_dot_j, V_dot_j) of each link in its frame, the
        gravity entering as an acceleration -g of the base."""
        standard = self.description.convention == "standard"
        w, dw, dv = sp.zeros(3, 1), sp.zeros(3, 1), -sp.Matrix(gravity)
        motion = []
        for j in range(self.n):
            R, P = self._rotation_position(j)
            angular_v, linear_v = self._axis_terms(j, q_rates[j])
            angular_a, linear_a = self._axis_terms(j, accelerations[j])
            if standard:  # joint j moves about z_{j-1}, then O_j is reached along P
                w_new = w + angular_v
                dw_new = dw + angular_a + cross(w, angular_v)
                dv_new = (dv + cross(dw_new, P) + cross(w_new, cross(w_new, P))
                          + linear_a + 2 * cross(w, linear_v))
                w, dw, dv = product(R.T, w_new), product(R.T, dw_new), product(R.T, dv_new)
            else:  # modified: O_j is reached from link j-1, then joint j moves about z_j
                dv = product(R.T, dv + cross(dw, P) + cross(w, cross(w, P)))
                w_rot = product(R.T, w)
                dw = product(R.T, dw) + angular_a + cross(w_rot, angular_v)
                dv = dv + linear_a + 2 * cross(w_rot, linear_v)
                w = w_rot + angular_v
            motion.append((w, dw, dv))
        return motion

    @staticmethod
    def _link_wrench(motion, J, MS, M):
        """Newton-Euler equations of one link about its frame origin, in its frame."""
        w, dw, dv = motion
        F = M * dv + cross(dw, MS) + cross(w, cross(w, MS))
        N = product(J, dw) + cross(w, product(J, w)) + cross(MS, dv)
        return F, N

    def _backward(self, wrenches, tip=None, tool=None, first=None) -> list:
        """Inward recursion from link ``first`` (default n) down to 1: joint torques (along the
        joint axes, axis sign applied, rotor inertia and friction not included).

        ``wrenches[j]`` is (F, N) of link j; ``tip`` a wrench (force, moment about the tool
        point, frame n) applied by the environment on the tool located at ``tool``.
        """
        n = self.n
        standard = self.description.convention == "standard"
        first = n - 1 if first is None else first
        if tip is None:
            f, m, R_next, P_next = sp.zeros(3, 1), sp.zeros(3, 1), sp.eye(3), sp.zeros(3, 1)
        else:
            f, m = -sp.Matrix(tip[:3]), -sp.Matrix(tip[3:])
            R_next, P_next = sp.eye(3), sp.Matrix(tool)
        torques = [sp.Integer(0)] * n
        for j in reversed(range(first + 1)):
            F, N = wrenches[j]
            # f, m: wrench on link j by link j-1, moment about O_j, in frame j.
            f_child = product(R_next, f)
            f, m = F + f_child, N + product(R_next, m) + cross(P_next, f_child)
            R, P = self._rotation_position(j)
            joint = self.description.joints[j]
            if standard:  # joint j acts at O_{j-1} along z_{j-1}
                moment = m + cross(product(R.T, P), f)
                along = product(R, moment if joint.revolute else f)[2]
            elif self.description.convention == "chain":  # at O_j along its axis
                along = product(self._axis(j).T, m if joint.revolute else f)[0]
            else:  # joint j acts at O_j along z_j
                along = (m if joint.revolute else f)[2]
            torques[j] = joint.sign * along
            R_next, P_next = R, P
        return torques

    def newton_euler(self, q_rates, accelerations, gravity, wrench=None, tool=None) -> sp.Matrix:
        """Joint torques of the recursive Newton-Euler algorithm, rotor inertia included,
        friction not. ``wrench``: force and moment about the tool point, in frame n, applied by
        the environment on the tool located at ``tool`` (3-vector in frame n)."""
        motion = self._forward(q_rates, accelerations, gravity)
        wrenches = [self._link_wrench(mo, link.J, link.MS, link.M)
                    for mo, link in zip(motion, self.links)]
        torques = self._backward(wrenches, wrench, tool)
        return sp.Matrix([t + link.Ia * a for t, link, a in
                          zip(torques, self.links, accelerations)])

    @cached_property
    def inverse_dynamics(self) -> sp.Matrix:
        """tau = M qdd + C qd + Q + friction - J^T f_ext by Newton-Euler; f_ext in the world
        frame (force, moment about the tool point), rotated into frame n with base and tool."""
        s = self.symbols
        R_world_n = product(s.base[:3, :3], self.kinematics.chain[-1][:3, :3])
        f_world = sp.Matrix(self.f_ext[:3])
        m_world = sp.Matrix(self.f_ext[3:])
        wrench = list(product(R_world_n.T, f_world)) + list(product(R_world_n.T, m_world))
        tau = self.newton_euler(s.qd, s.qdd, s.gravity, wrench, s.tool[:3, 3])
        return tau + self.friction

    @cached_property
    def inverse_dynamics_no_wrench(self) -> sp.Matrix:
        """tau = M qdd + C qd + Q + friction by Newton-Euler, no wrench on the tool: the
        inverse dynamics at f_ext = 0, which reads neither base nor tool."""
        s = self.symbols
        return self.newton_euler(s.qd, s.qdd, s.gravity) + self.friction

    @cached_property
    def f_ext(self) -> tuple:
        return tuple(sp.Symbol(f"f{c}", real=True) for c in ("x", "y", "z")) + \
            tuple(sp.Symbol(f"m{c}", real=True) for c in ("x", "y", "z"))

    @cached_property
    def regressor(self) -> sp.Matrix:
        """Y(q, qd, qdd) with tau = Y pi (no external wrench).

        tau is linear in pi, so column k is tau for the unit parameter vector e_k: the link's
        wrench for a unit inertial parameter, carried inward through the links below it; then
        qdd_j, H(qd_j), -H(-qd_j) and qd_j for Ia_j, Fc_pos_j, Fc_neg_j and Fv_j.
        """
        s = self.symbols
        n = self.n
        motion = self._forward(s.qd, s.qdd, s.gravity)
        zero = (sp.zeros(3, 1), sp.zeros(3, 1))
        Y = sp.zeros(n, len(s.parameters))
        for j in range(n):
            for p in range(10):  # the inertial parameters XX .. M of link j
                unit = sp.zeros(10, 1)
                unit[p] = 1
                J = sp.Matrix([[unit[0], unit[1], unit[2]], [unit[1], unit[3], unit[4]],
                               [unit[2], unit[4], unit[5]]])
                wrenches = [zero] * n
                wrenches[j] = self._link_wrench(motion[j], J, unit[6:9, 0], unit[9])
                column = self._backward(wrenches, first=j)
                for i in range(j + 1):
                    Y[i, PARAMETERS_PER_LINK * j + p] = column[i]
            drive = {"Ia": s.qdd[j], "Fc_pos": positive(s.qd[j]), "Fc_neg": -positive(-s.qd[j]),
                     "Fv": s.qd[j]}
            for name, entry in drive.items():
                Y[j, PARAMETERS_PER_LINK * j + PARAMETER_NAMES.index(name)] = entry
        return Y
