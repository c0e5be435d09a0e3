"""Bridge to Pinocchio: the same arm as a :class:`pinocchio.Model`.

Pinocchio is an optional dependency (PyPI package ``pin``), imported only when a function here is
called. The tests use it as an external reference for :mod:`kr16_models.reference`.

How the DH chain maps onto Pinocchio
------------------------------------
Each DH row is split around its joint motion, ``T_(i-1)_i(q_i) = B_i X_i(s_i q_i) A_i``, where
``X`` is a rotation (revolute) or a translation (prismatic) along z:

====================  ======================================  ===========================
convention, joint     before the motion ``B_i``               after the motion ``A_i``
====================  ======================================  ===========================
standard, revolute    ``Rz(theta)``                           ``Tz(d) Tx(a) Rx(alpha)``
standard, prismatic   ``Rz(theta) Tz(d)``                     ``Tx(a) Rx(alpha)``
modified, either      ``Rx(alpha) Tx(a) Rz(theta) Tz(d)``     identity
====================  ======================================  ===========================

(``Rz(theta)`` and ``Tz(d)`` commute, so a revolute joint may sit on either side of ``Tz(d)``.)

Pinocchio joint ``i`` is placed at ``A_(i-1) B_i`` in the frame of its parent joint (``A_0`` is
the ``base`` pose, in the world frame = Pinocchio's universe; a chain-form arm has
``B_i`` = its joint origin, ``A_i`` = identity and its own axis), and its axis is ``(0, 0, s_i)``
(``JointModelRevoluteUnaligned`` / ``JointModelPrismaticUnaligned``), so Pinocchio's
configuration is the axis value ``q`` itself and the joint frame rotates (or slides) about its
local z. DH frame ``i`` is then ``A_i`` in that joint frame: in modified DH the joint frame *is*
DH frame ``i``; in standard DH it is DH frame ``i-1`` turned by ``theta_i + s_i q_i``. Link
``i``'s inertia, given in DH frame ``i`` about its origin, is attached with the body placement
``A_i``. The DH frames are added as operational frames ``"link_1"``..``"link_n"``, the tool as
``"tool"`` (``A_n @ tool`` on the last joint). Gravity is ``model.gravity`` (world frame) and the
armature is ``Ia`` (Pinocchio 3 and later add it in ``rnea``, ``crba`` and ``aba``); friction is
not transferred (Pinocchio's algorithms have none).
"""

from __future__ import annotations

import numpy as np

from .. import validation
from ..model import PARAMETER_NAMES, PARAMETERS_PER_LINK

#: Name of the operational frame of the tool in the Pinocchio model.
TOOL_FRAME = "tool"


def _import_pinocchio():
    try:
        import pinocchio
    except ImportError as error:
        raise ImportError(
            "kr16_models.interop.pinocchio needs Pinocchio: install it with `pip install pin`"
        ) from error
    return pinocchio


def _split_row(pin, convention, joint_type, a, alpha, d, theta):
    """``(B, A)``: the constant transforms before and after the joint motion, as pin.SE3."""
    def rot_x(angle):
        return pin.SE3(pin.utils.rotate("x", angle), np.zeros(3))

    def rot_z(angle):
        return pin.SE3(pin.utils.rotate("z", angle), np.zeros(3))

    def trans(x, y, z):
        return pin.SE3(np.eye(3), np.array([x, y, z], dtype=float))

    if convention == "standard":
        if joint_type == "revolute":
            return rot_z(theta), trans(0, 0, d) * trans(a, 0, 0) * rot_x(alpha)
        return rot_z(theta) * trans(0, 0, d), trans(a, 0, 0) * rot_x(alpha)
    if convention == "modified":
        return rot_x(alpha) * trans(a, 0, 0) * rot_z(theta) * trans(0, 0, d), pin.SE3.Identity()
    raise ValueError(f"convention: expected 'standard' or 'modified', got {convention!r}")


def _link_inertia(pin, row):
    """pin.Inertia of one link from ``XX XY XZ YY YZ ZZ MX MY MZ M`` (about the frame origin)."""
    XX, XY, XZ, YY, YZ, ZZ, MX, MY, MZ, mass = row[:10]
    inertia_at_origin = np.array([[XX, XY, XZ], [XY, YY, YZ], [XZ, YZ, ZZ]], dtype=float)
    first_moment = np.array([MX, MY, MZ], dtype=float)
    if mass == 0.0:
        if np.any(first_moment != 0.0):
            raise ValueError("parameters: a link with zero mass must have MX = MY = MZ = 0")
        return pin.Inertia(0.0, np.zeros(3), inertia_at_origin)
    com = first_moment / mass
    # Parallel-axis theorem: I_O = I_G + m (|c|^2 1 - c c^T).
    inertia_at_com = inertia_at_origin - mass * ((com @ com) * np.eye(3) - np.outer(com, com))
    return pin.Inertia(mass, com, inertia_at_com)


def build_pinocchio_model(model, parameters=None):
    """Build a Pinocchio model of a :class:`~kr16_models.model.RobotModel`.

    Parameters
    ----------
    model : RobotModel
    parameters : ndarray, shape (n, 14), optional
        Dynamic parameters (``XX .. Fv``); default ``model.parameters``. ``Ia`` becomes the
        armature, friction is ignored.

    Returns
    -------
    pinocchio.Model
        ``nq = nv = n``; its configuration is the axis value ``q``. Operational frames
        ``"link_1"``..``"link_n"`` (DH frames) and ``"tool"``.

    Raises
    ------
    ImportError
        If Pinocchio is not installed.
    ValueError
        If a sign is not +-1 or a joint type is unknown.

    Notes
    -----
    See the module docstring for the placement of the joints.
    """
    validation.model(model)
    pin = _import_pinocchio()
    if parameters is None:
        parameters = model.parameters
    else:  # Pinocchio refuses a non-physical inertia with a RuntimeError: checked first
        from ..parameters import check

        parameters = check(validation.array(parameters, "parameters",
                                            [(model.n, PARAMETERS_PER_LINK)]), model.n)

    pin_model = pin.Model()
    pin_model.name = model.name
    after_previous = pin.SE3(np.asarray(model.base, dtype=float))
    parent = 0
    for i in range(model.n):
        sign, joint_type = float(model.sign[i]), model.joint_types[i]
        if abs(sign) != 1.0:
            raise ValueError(f"sign[{i}]: expected +1 or -1, got {sign}")
        axis = np.array([0.0, 0.0, sign]) if model.convention != "chain" else model.axes[i]
        if joint_type == "revolute":
            joint = pin.JointModelRevoluteUnaligned(axis)
        elif joint_type == "prismatic":
            joint = pin.JointModelPrismaticUnaligned(axis)
        else:
            raise ValueError(f"joint_types[{i}]: unknown joint type {joint_type!r}")
        if model.convention == "chain":  # the joint frame is the link frame
            before, after = pin.SE3(np.asarray(model.origins[i], dtype=float)), pin.SE3.Identity()
        else:
            before, after = _split_row(pin, model.convention, joint_type, model.a[i],
                                       model.alpha[i], model.d[i], model.theta[i])
        parent = pin_model.addJoint(parent, joint, after_previous * before, model.joint_names[i])
        pin_model.appendBodyToJoint(parent, _link_inertia(pin, parameters[i]), after)
        pin_model.addFrame(pin.Frame(f"link_{i + 1}", parent, after, pin.FrameType.OP_FRAME))
        after_previous = after

    tool = after_previous * pin.SE3(np.asarray(model.tool, dtype=float))
    pin_model.addFrame(pin.Frame(TOOL_FRAME, parent, tool, pin.FrameType.OP_FRAME))
    pin_model.armature = parameters[:, PARAMETER_NAMES.index("Ia")].astype(float)
    pin_model.gravity = pin.Motion(np.asarray(model.gravity, dtype=float), np.zeros(3))
    finite = np.isfinite(model.q_min) & np.isfinite(model.q_max)
    lower, upper = pin_model.lowerPositionLimit.copy(), pin_model.upperPositionLimit.copy()
    lower[finite], upper[finite] = model.q_min[finite], model.q_max[finite]
    pin_model.lowerPositionLimit, pin_model.upperPositionLimit = lower, upper
    pin_model.velocityLimit = np.asarray(model.qd_max, dtype=float)
    return pin_model


def _arguments(pin_model, data, q):
    """The model, its data and q (nq,), checked: Pinocchio's own errors name no argument."""
    pin = _import_pinocchio()
    validation.instance(pin_model, "pin_model", pin.Model, "a pinocchio.Model")
    validation.instance(data, "data", pin.Data, "a pinocchio.Data (pin_model.createData())")
    return pin, np.asarray(validation.vector(q, pin_model.nq, "q"))


def pin_fkine(pin_model, data, q):
    """World pose of the tool frame computed by Pinocchio.

    Parameters
    ----------
    pin_model : pinocchio.Model
        From :func:`build_pinocchio_model`.
    data : pinocchio.Data
        ``pin_model.createData()``; updated in place.
    q : ndarray, shape (n,)
        Axis values (rad or m).

    Returns
    -------
    T : ndarray, shape (4, 4)
    """
    pin, q = _arguments(pin_model, data, q)
    pin.framesForwardKinematics(pin_model, data, q)
    return data.oMf[pin_model.getFrameId(TOOL_FRAME)].homogeneous.copy()


def pin_link_frames(pin_model, data, q):
    """World poses of the DH frames 1..n computed by Pinocchio.

    Parameters
    ----------
    pin_model : pinocchio.Model
    data : pinocchio.Data
    q : ndarray, shape (n,)

    Returns
    -------
    T : ndarray, shape (n, 4, 4)
    """
    pin, q = _arguments(pin_model, data, q)
    pin.framesForwardKinematics(pin_model, data, q)
    return np.array([data.oMf[pin_model.getFrameId(f"link_{i + 1}")].homogeneous
                     for i in range(pin_model.nq)])


def pin_jacob0(pin_model, data, q):
    """World-frame Jacobian of the tool point computed by Pinocchio.

    Parameters
    ----------
    pin_model : pinocchio.Model
    data : pinocchio.Data
    q : ndarray, shape (n,)
        Axis values (rad or m).

    Returns
    -------
    J : ndarray, shape (6, n)
        ``[v; omega]`` of the tool point in world axes: Pinocchio's ``LOCAL_WORLD_ALIGNED``
        frame Jacobian of ``"tool"``.
    """
    pin, q = _arguments(pin_model, data, q)
    q = q
    return pin.computeFrameJacobian(pin_model, data, q, pin_model.getFrameId(TOOL_FRAME),
                                    pin.ReferenceFrame.LOCAL_WORLD_ALIGNED).copy()


def pin_jacobe(pin_model, data, q):
    """Tool-frame Jacobian of the tool point computed by Pinocchio (``LOCAL``).

    Parameters
    ----------
    pin_model : pinocchio.Model
    data : pinocchio.Data
    q : ndarray, shape (n,)

    Returns
    -------
    J : ndarray, shape (6, n)
    """
    pin, q = _arguments(pin_model, data, q)
    q = q
    return pin.computeFrameJacobian(pin_model, data, q, pin_model.getFrameId(TOOL_FRAME),
                                    pin.ReferenceFrame.LOCAL).copy()
