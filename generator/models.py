"""Assemble the kernels of one robot from its derivations.

This is the one place that decides which models are emitted, under which names and with which
argument layout; the names are the same in C, Cython, Python, the manifest and the LaTeX.
"""

from __future__ import annotations

from dataclasses import replace
from functools import cached_property

import sympy as sp
from sympy.core.parameters import distribute

from kr16_models.model import PARAMETER_NAMES, PARAMETERS_PER_LINK

from .description import LINK_NAMES, Description
from .kernel import Argument, Kernel, shared_replacer
from .dynamics import Dynamics
from .inverse_kinematics import inverse_kinematic_kernels, recognise
from .kinematics import Kinematics
from .symbols import Symbols, transform_entries


def _flat(matrix: sp.Matrix) -> tuple:
    return tuple(matrix[r, c] for r in range(matrix.rows) for c in range(matrix.cols))


def _substitution(values: dict):
    """``expr.xreplace(values)`` visiting each distinct subexpression once
    (:func:`~kr16_models.generator.kernel.shared_replacer`: the composed inverse kinematics
    shares subexpressions deeply), and without distributing a number over a sum (SymPy turns
    ``0.68*(x + y)`` into ``0.68*x + 0.68*y``, which costs operations and common factors).
    The function substitutes a sequence of expressions in one ``distribute(False)``: SymPy
    clears its whole cache each time that parameter changes, so switching it around each
    expression (the 504 entries of a regressor) threw the cache away twice per entry."""
    visit = shared_replacer(values)

    def substitute(expressions) -> tuple:
        with distribute(False):
            return tuple(visit(sp.sympify(e)) for e in expressions)

    return substitute


def _specialised_doc(doc: str, constant) -> str:
    """The doc of a derivation specialised on the description's ``constant`` inputs."""
    return doc.rstrip() + f"\nSpecialised on the description's {', '.join(constant)} (compiled in)."


def _joint_metadata(joint) -> dict:
    """One joint as the runtime reads it: its DH row, or in the chain form its origin (pose in
    the parent link frame, 4x4) and axis, with the DH fields null."""
    if joint.origin is None:
        row = {key: float(getattr(joint, key)) for key in ("a", "alpha", "d", "theta")}
    else:
        row = {key: None for key in ("a", "alpha", "d", "theta")}
        matrix = joint.origin.matrix()
        row["origin"] = [[float(x) for x in matrix.row(r)] for r in range(4)]
        row["axis"] = list(joint.axis)
    row.update({"name": joint.name, "type": joint.type, "sign": joint.sign,
                "q_min": joint.q_min, "q_max": joint.q_max,
                "max_speed": joint.max_speed, "max_accel": joint.max_accel})
    return row


#: The doc of the inertia matrix summed from the links' kinetic energies (the LaTeX document
#: names the method of the derivation emitted).
INERTIA_LAGRANGE_DOC = ("Inertia matrix M(q) from the kinetic energy (Lagrange), rotor\n"
                        "inertias Ia on the diagonal.")
#: The doc of the gravity torques derived as the Newton-Euler torques at rest (the LaTeX
#: document says so when that derivation is the one emitted).
GRAVITY_AT_REST_DOC = ("Gravity torques Q(q) = dU/dq, as the Newton-Euler torques at rest\n"
                       "(qd = qdd = 0).")


class Models:
    """Symbolic models of one robot and the kernels emitted from them."""

    def __init__(self, description: Description):
        self.description = description
        self.symbols = Symbols(description.n)
        self.kinematics = Kinematics(description, self.symbols)
        self.dynamics = Dynamics(self.kinematics)

    @cached_property
    def recognised(self) -> tuple:
        """(solver or None, kind, reason): what
        :func:`~kr16_models.generator.inverse_kinematics.recognise` finds for the arm, derived
        once for the kernels and the document's steps."""
        return recognise(self.description)

    @cached_property
    def inverse_kinematics(self) -> tuple:
        """(solver or None, kind, reason) of the inverse kinematics emitted: :attr:`recognised`,
        replaced if composing it fails."""
        return self.recognised

    # Inputs shared by every kernel of the same kind.
    def _q(self):
        return Argument("q", self.symbols.q, (self.description.n,), True, "joint positions (rad or m)")

    def _qd(self):
        return Argument("qd", self.symbols.qd, (self.description.n,), True,
                        "joint velocities (rad/s or m/s)")

    def _base(self):
        return Argument("base", transform_entries(self.symbols.base), (4, 4), False,
                        "world pose of frame 0 (4x4)")

    def _tool(self):
        return Argument("tool", transform_entries(self.symbols.tool), (4, 4), False,
                        "pose of the tool in frame n (4x4)")

    def kinematic_kernels(self) -> list:
        n = self.description.n
        k = self.kinematics
        q, qd, base, tool = self._q(), self._qd(), self._base(), self._tool()
        frames = sum((_flat(k.world(T)) for T in k.chain), ())

        def kernel(name, doc, inputs, output, from_flange, folded=None, both=True):
            """The model from the flange's, moved to the tool point in products; its specialised
            variant from the model with the tool point folded into the angle sums, or from
            whichever of the two is the shorter (``both``; the folded one of equals)."""
            def derivation(entries, how):
                return Kernel(name, doc + how, inputs, (replace(output, entries=_flat(entries)),))
            flange = derivation(from_flange, "\nThe flange's, moved to the tool point.")
            if folded is None:
                return flange
            folded = derivation(folded, "")
            return replace(flange, specialised_derivations=(folded, flange) if both else (folded,))

        J = Argument("J", (), (6, n), True, "jacobian")
        a = Argument("a", (), (6,), True, "linear (m/s^2) then angular (rad/s^2)")

        roll, pitch, yaw = k.rpy
        pose_xyz_rpy = tuple(k.pose[:3, 3]) + (roll, pitch, yaw)
        return [
            Kernel("fkine", "World pose of the tool: T = base . 0T_n(q) . tool.",
                   (q, base, tool), (Argument("T", _flat(k.pose), (4, 4), True, "tool pose"),)),
            Kernel("link_frames", "World poses of the DH frames 1..n: base . 0T_i(q).",
                   (q, base), (Argument("frames", frames, (n, 4, 4), True, "frame poses"),)),
            Kernel("pose_rpy",
                   "Operational coordinates x = (x, y, z, roll, pitch, yaw) of the tool,\n"
                   "R = Rz(yaw) Ry(pitch) Rx(roll); at pitch = +-pi/2 roll is set to 0.",
                   (q, base, tool), (Argument("x", pose_xyz_rpy, (6,), True, "position (m), rpy (rad)"),)),
            kernel("jacob0", "Geometric Jacobian in the world frame: [v; w] = J0(q) qd.",
                   (q, base, tool), J, k.jacob0_from_flange, k.jacob0),
            kernel("jacobe", "Geometric Jacobian in the tool frame: [v; w]_tool = Je(q) qd.",
                   (q, tool), J, k.jacobe_from_flange, k.jacobe),
            kernel("jacob_analytic",
                   "Analytic Jacobian for (x, y, z, roll, pitch, yaw) rates: blockdiag(I, E^-1) "
                   "J0;\nsingular at pitch = +-pi/2.",
                   (q, base, tool), J, k.jacob_analytic_from_flange, k.jacob_analytic),
            # The tool point's J_dot qd, folded, is derived for the arms of the size the
            # project ships only (Kinematics.jdot_qd_is_small), and is then their specialised
            # variant: on kr16_mdh the flange's own CSE, though shorter (282 operations against
            # 367), overflows differently on the portable and the vector math paths at states
            # of speeds near 1e300 (w x (w x r) cancels to a residue of either sign), which
            # tests/test_vector_kernels.py rejects. (What kr16_mdh ships is the general
            # kernel's code with the numbers put in, also 282 operations, which passes.)
            kernel("jdot_qd", "J0_dot(q, qd) qd in the world frame (tool acceleration at qdd = 0).",
                   (q, qd, base, tool), a, k.jdot_qd_from_flange,
                   k.jdot_qd if k.jdot_qd_is_small else None, both=False),
        ]

    def _qdd(self):
        return Argument("qdd", self.symbols.qdd, (self.description.n,), True,
                        "joint accelerations (rad/s^2 or m/s^2)")

    def _parameters(self):
        n = self.description.n
        return Argument("parameters", self.symbols.parameters, (PARAMETERS_PER_LINK * n,), False,
                        "dynamic parameters, per link " + " ".join(PARAMETER_NAMES))

    def _gravity(self):
        return Argument("gravity", self.symbols.gravity, (3,), False,
                        "gravity acceleration in frame 0 (m/s^2)")

    def _f_ext(self):
        return Argument("f_ext", self.dynamics.f_ext, (6,), True,
                        "wrench on the tool by the environment: force (N), moment about the "
                        "tool point (N m), world frame; None for none", optional=True)

    def dynamic_kernels(self) -> list:
        n = self.description.n
        dyn = self.dynamics
        q, qd, qdd = self._q(), self._qd(), self._qdd()
        parameters, gravity, f_ext = self._parameters(), self._gravity(), self._f_ext()
        base, tool = self._base(), self._tool()
        return [
            Kernel("inertia", "Inertia matrix M(q) by the composite rigid body algorithm, rotor\n"
                   "inertias Ia on the diagonal.", (q, parameters),
                   (Argument("M", _flat(dyn.inertia), (n, n), True, "inertia matrix"),),
                   alternatives=(Kernel(
                       "inertia", INERTIA_LAGRANGE_DOC, (q, parameters),
                       (Argument("M", _flat(dyn.inertia_lagrange), (n, n), True,
                                 "inertia matrix"),)),)),
            Kernel("coriolis", "Coriolis/centrifugal matrix C(q, qd) from the Christoffel symbols\n"
                   "of M: C_ij = sum_k 1/2 (dM_ij/dq_k + dM_ik/dq_j - dM_jk/dq_i) qd_k.",
                   (q, qd, parameters),
                   (Argument("C", _flat(dyn.coriolis), (n, n), True, "Coriolis matrix"),)),
            Kernel("gravload", "Gravity torques Q(q) = dU/dq.", (q, parameters, gravity),
                   (Argument("Q", tuple(dyn.gravity), (n,), True, "gravity torques"),),
                   alternatives=(Kernel(
                       "gravload", GRAVITY_AT_REST_DOC, (q, parameters, gravity),
                       (Argument("Q", tuple(dyn.gravity_at_rest), (n,), True,
                                 "gravity torques"),)),)),
            Kernel("friction", "Friction torques, the torque the drives supply against friction:\n"
                   "Fc_pos H(qd) - Fc_neg H(-qd) + Fv qd, H(x) = 1 for x > 0 and 0 otherwise.",
                   (qd, parameters),
                   (Argument("tau", tuple(dyn.friction), (n,), True, "friction torques"),)),
            Kernel("rne", "Inverse dynamics by recursive Newton-Euler:\n"
                   "tau = M(q) qdd + C(q, qd) qd + Q(q) + friction(qd) - J(q)^T f_ext.",
                   (q, qd, qdd, f_ext, parameters, gravity, base, tool),
                   (Argument("tau", tuple(dyn.inverse_dynamics), (n,), True, "joint torques"),),
                   left_out="rne_no_wrench"),
            Kernel("rne_no_wrench", "Inverse dynamics by recursive Newton-Euler, no wrench on the "
                   "tool:\ntau = M(q) qdd + C(q, qd) qd + Q(q) + friction(qd) (what rne computes "
                   "when f_ext is left out).", (q, qd, qdd, parameters, gravity),
                   (Argument("tau", tuple(dyn.inverse_dynamics_no_wrench), (n,), True,
                             "joint torques"),)),
            Kernel("regressor", "Regressor Y(q, qd, qdd): tau = Y pi, linear in the parameters\n"
                   "(no external wrench).", (q, qd, qdd, gravity),
                   (Argument("Y", _flat(dyn.regressor), (n, PARAMETERS_PER_LINK * n), True,
                             "regressor"),)),
            Kernel("energy", "Kinetic energy 1/2 qd^T M qd and potential energy U(q).",
                   (q, qd, parameters, gravity),
                   (Argument("E", (dyn.kinetic_energy, dyn.potential_energy), (2,), True,
                             "kinetic, potential (J)"),)),
        ]

    #: Inputs that hold the description's constants: a kernel taking any of them also gets a
    #: variant with them compiled in (``<kernel>_nominal``, taking only the state arguments).
    CONSTANT_INPUTS = ("parameters", "gravity", "base", "tool")

    def nominal_values(self) -> dict:
        """{symbol: number}: the description's dynamic parameters, its gravity in frame 0 and
        its base and tool transforms (integers exact, so that a zero removes the terms it
        multiplies and a one the product). A new dict at each call, built once."""
        return dict(self._nominal)

    @cached_property
    def _nominal_substitution(self):
        """The substitution of :meth:`nominal_values`, one for every kernel: a subexpression
        that several kernels share (the kinematics under M, C and the inverse dynamics) is
        substituted once."""
        return _substitution(self._nominal)

    @cached_property
    def _nominal(self) -> dict:
        d = self.description

        def number(x):
            # Exact integers stay exact; any other constant (a Float, or an exact sqrt(2)/2 of a
            # rotated base or tool) becomes the Float of its value.
            x = sp.sympify(x)
            if x == int(x):
                return sp.Integer(int(x))
            # An exact irrational (sqrt(2)/2 of a base or tool turned by 45 degrees, a URDF
            # flange) becomes the Float of its value.
            return sp.Float(x) if x.is_Float else sp.Float(sp.N(x, 30), 17)

        values = dict(zip(self.symbols.parameters, (number(getattr(link, name))
                                                    for link in d.links for name in PARAMETER_NAMES)))
        values.update(zip(self.symbols.gravity,
                          map(number, d.gravity_in_frame0())))
        for symbols, frame in ((self.symbols.base, d.base), (self.symbols.tool, d.tool)):
            matrix = frame.matrix()
            values.update((symbols[r, c], number(matrix[r, c])) for r in range(3) for c in range(4))
        return values

    def specialised(self, kernel: Kernel):
        """``<kernel>_nominal``: the kernel with the description's constants compiled in as
        numbers and their inputs removed (None if it takes none); the runtime calls it while a
        robot keeps those values."""
        constant = [a.name for a in kernel.inputs if a.name in self.CONSTANT_INPUTS]
        if not constant:
            return None
        substitute = self._nominal_substitution
        inputs = tuple(a for a in kernel.inputs if a.name not in constant)

        def specialise(derivation):
            outputs = tuple(replace(a, entries=substitute(a.entries)) for a in derivation.outputs)
            return Kernel(f"{kernel.name}_nominal", _specialised_doc(derivation.doc, constant),
                          inputs, outputs,
                          left_out=kernel.left_out and f"{kernel.left_out}_nominal")

        first, *others = map(specialise, kernel.specialised_derivations or kernel.derivations())
        return replace(first, alternatives=tuple(others))

    @staticmethod
    def specialised_as(specialised: Kernel, derivation: Kernel) -> Kernel:
        """``specialised`` (a kernel's specialised variant, from :meth:`specialised`) as the
        specialisation of ``derivation``, one derivation of the general kernel: its doc says
        which (the code substituted into the general kernel's straight-line code is that
        derivation's)."""
        constant = [a.name for a in derivation.inputs
                    if a.name not in {b.name for b in specialised.inputs}]
        return replace(specialised, doc=_specialised_doc(derivation.doc, constant),
                       alternatives=(), specialised_derivations=())

    @property
    def inverse_kinematics_kind(self) -> str:
        """Which inverse kinematics the arm gets: ``"closed form (spherical wrist)"``,
        ``"closed form (UR family)"`` or ``"numeric only"`` (manifest, metadata, log)."""
        return self.inverse_kinematics[1]

    def kernels(self) -> list:
        return self.kinematic_kernels() + self.dynamic_kernels() + inverse_kinematic_kernels(self)

    def metadata(self) -> dict:
        """What the runtime needs about the robot, as plain JSON data (SI units)."""
        d = self.description

        def matrix(frame):
            return [[float(x) for x in frame.matrix().row(r)] for r in range(4)]

        return {
            "name": d.name,
            "title": d.title,
            "convention": d.convention,
            "description_sha256": d.sha256,
            "gravity": list(d.gravity),
            "base": matrix(d.base),
            "tool": matrix(d.tool),
            "joints": [_joint_metadata(j) for j in d.joints],
            "links": [{name: getattr(link, name) for name in LINK_NAMES} for link in d.links],
            "sources": dict(d.sources),
            "inverse_kinematics": {"kind": self.inverse_kinematics[1],
                                   "reason": self.inverse_kinematics[2]},
            "snapped_angles": [{"field": field, "written": text, "value": value}
                               for field, text, value in d.snapped],
        }
