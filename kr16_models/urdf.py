"""Write a robot's kinematics and inertial parameters as URDF (numpy only, no SymPy).

Every DH row is split around its joint motion as in :mod:`kr16_models.interop.pinocchio`:
``T_(i-1)_i(q_i) = B_i X_i(s_i q_i) A_i``. URDF joint ``i`` is placed at ``A_(i-1) B_i`` in the
frame of link ``i-1`` with axis ``(0, 0, s_i)``, so that the URDF joint value is the robot's axis
value ``q`` (the controller's axis sign and offset are folded into the axis and the origin). The
URDF link frame ``link_i`` is the joint frame; DH frame ``i`` is ``A_i`` in it, and the link's
inertia (given in DH frame ``i``) is moved there. A chain-form robot (a URDF import) is written
with its own origins and axes: its link frames are its URDF link frames.

The tree is ``world`` -(fixed: base pose)- ``base_link`` (frame 0) -(joint 1)- ``link_1`` ... -
``link_n`` -(fixed: A_n tool)- ``tool``. What URDF cannot hold is said in a comment at the top of
the file and by :func:`limitations`: rotor inertia (URDF has no armature), Coulomb friction
(written as ``<dynamics friction>``, which URDF defines as static friction, one value for both
directions: the mean of ``Fc_pos`` and ``Fc_neg`` where they differ), acceleration limits, and
the DH frames and their sign convention.
"""

from __future__ import annotations

import math
import xml.etree.ElementTree as ElementTree

import numpy as np

from . import validation
from .model import PARAMETER_NAMES

#: Columns of the parameters a URDF holds or says it cannot hold.
IA, FC_POS, FC_NEG, FV = (PARAMETER_NAMES.index(name)
                          for name in ("Ia", "Fc_pos", "Fc_neg", "Fv"))


def _rot_x(angle):
    c, s = math.cos(angle), math.sin(angle)
    T = np.eye(4)
    T[1:3, 1:3] = [[c, -s], [s, c]]
    return T


def _rot_z(angle):
    c, s = math.cos(angle), math.sin(angle)
    T = np.eye(4)
    T[0:2, 0:2] = [[c, -s], [s, c]]
    return T


def _trans(x, y, z):
    T = np.eye(4)
    T[:3, 3] = x, y, z
    return T


def _split_row(convention, joint_type, a, alpha, d, theta) -> tuple:
    """``(B, A)``, the constant transforms before and after the motion of one DH row (4x4)."""
    if convention == "standard":
        if joint_type == "revolute":
            return _rot_z(theta), _trans(0, 0, d) @ _trans(a, 0, 0) @ _rot_x(alpha)
        return _rot_z(theta) @ _trans(0, 0, d), _trans(a, 0, 0) @ _rot_x(alpha)
    if convention == "modified":
        return _rot_x(alpha) @ _trans(a, 0, 0) @ _rot_z(theta) @ _trans(0, 0, d), np.eye(4)
    raise ValueError(f"convention: expected 'standard', 'modified' or 'chain', got {convention!r}")


def _rotation_rpy(R) -> tuple:
    """Roll, pitch, yaw (floats) of R = Rz(yaw) Ry(pitch) Rx(roll), the URDF convention and
    the kernels' (roll = 0 at pitch = +-pi/2); the runtime's one implementation, behind
    :func:`kr16_models.control.rpy_from_rotation`, the URDF writer and the importer
    (kr16_models.generator.urdf). The numpy reference has its own."""
    cos_pitch = math.hypot(R[0, 0], R[1, 0])
    pitch = math.atan2(-R[2, 0], cos_pitch)
    if cos_pitch < 1e-12:
        return 0.0, pitch, math.atan2(-R[0, 1], R[1, 1])
    return math.atan2(R[2, 1], R[2, 2]), pitch, math.atan2(R[1, 0], R[0, 0])


def _text(values) -> str:
    return " ".join(repr(float(x)) if x != 0 else "0" for x in values)


def _origin(parent, T):
    ElementTree.SubElement(parent, "origin", xyz=_text(T[:3, 3]),
                           rpy=_text(_rotation_rpy(T[:3, :3])))


def _inertial(link, row, pose):
    """``<inertial>`` of standard parameters ``row`` (XX..M about the origin of a frame whose
    pose in the URDF link frame is ``pose``); nothing for an all-zero link."""
    if not np.any(row[:10]):
        return
    XX, XY, XZ, YY, YZ, ZZ, MX, MY, MZ, mass = row[:10]
    R, p = pose[:3, :3], pose[:3, 3]
    J = np.array([[XX, XY, XZ], [XY, YY, YZ], [XZ, YZ, ZZ]])
    com = np.array([MX, MY, MZ]) / mass if mass > 0 else np.zeros(3)
    # Parallel axes: I_G = I_O - m (|c|^2 1 - c c^T), then turned into the URDF link frame.
    at_com = R @ (J - mass * ((com @ com) * np.eye(3) - np.outer(com, com))) @ R.T
    inertial = ElementTree.SubElement(link, "inertial")
    ElementTree.SubElement(inertial, "origin", xyz=_text(R @ com + p), rpy="0 0 0")
    ElementTree.SubElement(inertial, "mass", value=_text([mass]))
    ElementTree.SubElement(inertial, "inertia", **{
        key: _text([at_com[i, j]]) for key, (i, j) in
        (("ixx", (0, 0)), ("ixy", (0, 1)), ("ixz", (0, 2)), ("iyy", (1, 1)), ("iyz", (1, 2)),
         ("izz", (2, 2)))})


def _parameters(model, parameters):
    """The model, checked, and its parameters (the model's, or ``parameters`` of its shape)."""
    validation.model(model)
    if parameters is None:
        return model.parameters
    return validation.array(parameters, "parameters", [model.parameters.shape])


def limitations(model, parameters=None) -> list:
    """What a URDF of ``model`` cannot hold, one sentence each."""
    parameters = _parameters(model, parameters)
    notes = []
    if np.any(parameters[:, IA]):
        notes.append("rotor inertia Ia (URDF has no armature): "
                     + " ".join(repr(float(x)) for x in parameters[:, IA]))
    if np.any(parameters[:, [FC_POS, FC_NEG]]):
        notes.append("Coulomb friction is written as <dynamics friction>, which URDF "
                     "defines as static friction (one value for both directions)")
    differ = np.flatnonzero(parameters[:, FC_POS] != parameters[:, FC_NEG])
    if differ.size:
        notes.append("Coulomb friction per direction (Fc_pos, Fc_neg differ on joints "
                     + " ".join(str(j + 1) for j in differ) + "): their mean is written")
    if np.any(np.isfinite(model.qdd_max)):
        notes.append("acceleration limits (URDF has none): "
                     + " ".join(repr(float(x)) for x in model.qdd_max))
    if model.convention != "chain":
        notes.append(f"the {model.convention} DH frames and the axis signs: URDF joint values "
                     "are the axis values q (signs folded into the axes, offsets into the "
                     "origins), link frames are the joint frames")
    notes.append("effort limits are unknown (written as 0)")
    return notes


def to_urdf(model, parameters=None, base=None, tool=None) -> str:
    """URDF text of a robot's kinematics, limits and inertial parameters.

    Parameters
    ----------
    model : RobotModel
    parameters : ndarray, shape (n, 14), optional
        Dynamic parameters (default ``model.parameters``); Ia is not written (see
        :func:`limitations`), the mean of Fc_pos and Fc_neg and Fv become
        ``<dynamics friction damping>``.
    base, tool : ndarray, shape (4, 4), optional
        World pose of frame 0 and tool pose in frame n (default the model's).

    Returns
    -------
    str
        The URDF document; its first comment lists what URDF cannot hold.
    """
    parameters = _parameters(model, parameters)
    n = model.n
    base = model.base if base is None else validation.transforms(base, "base", batch=False)
    tool = model.tool if tool is None else validation.transforms(tool, "tool", batch=False)
    robot = ElementTree.Element("robot", name=model.name)
    robot.append(ElementTree.Comment(
        f" {model.title}, written by kr16_models. Not representable in URDF: "
        + "; ".join(limitations(model, parameters)) + ". "))
    ElementTree.SubElement(robot, "link", name="world")
    ElementTree.SubElement(robot, "link", name="base_link")
    fixed = ElementTree.SubElement(robot, "joint", name="world-base_link", type="fixed")
    _origin(fixed, base)
    ElementTree.SubElement(fixed, "parent", link="world")
    ElementTree.SubElement(fixed, "child", link="base_link")
    after_previous, parent = np.eye(4), "base_link"
    for i in range(n):
        joint_type = model.joint_types[i]
        if model.convention == "chain":
            before, after, axis = model.origins[i], np.eye(4), model.axes[i]
        else:
            before, after = _split_row(model.convention, joint_type, model.a[i],
                                      model.alpha[i], model.d[i], model.theta[i])
            axis = np.array([0.0, 0.0, float(model.sign[i])])
        child = f"link_{i + 1}"
        link = ElementTree.SubElement(robot, "link", name=child)
        _inertial(link, parameters[i], after)
        endless = not (np.isfinite(model.q_min[i]) and np.isfinite(model.q_max[i]))
        urdf_type = "continuous" if endless and joint_type == "revolute" else joint_type
        joint = ElementTree.SubElement(robot, "joint", name=model.joint_names[i],
                                       type=urdf_type)
        _origin(joint, after_previous @ before)
        ElementTree.SubElement(joint, "parent", link=parent)
        ElementTree.SubElement(joint, "child", link=child)
        ElementTree.SubElement(joint, "axis", xyz=_text(axis))
        limit = {"effort": "0"}
        if not endless:
            limit.update(lower=_text([model.q_min[i]]), upper=_text([model.q_max[i]]))
        limit["velocity"] = (_text([model.qd_max[i]]) if np.isfinite(model.qd_max[i]) else "0")
        ElementTree.SubElement(joint, "limit", **limit)
        coulomb = (parameters[i, FC_POS] + parameters[i, FC_NEG]) / 2
        ElementTree.SubElement(joint, "dynamics", damping=_text([parameters[i, FV]]),
                               friction=_text([coulomb]))
        after_previous, parent = after, child
    ElementTree.SubElement(robot, "link", name="tool")
    fixed = ElementTree.SubElement(robot, "joint", name=f"{parent}-tool", type="fixed")
    _origin(fixed, after_previous @ tool)
    ElementTree.SubElement(fixed, "parent", link=parent)
    ElementTree.SubElement(fixed, "child", link="tool")
    ElementTree.indent(robot)
    return '<?xml version="1.0"?>\n' + ElementTree.tostring(robot, encoding="unicode") + "\n"
