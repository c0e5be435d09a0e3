"""Import a URDF robot as a description in the chain form (a second way in, beside the TOML
loader: the result is a description file that :func:`kr16_models.generator.description.load` reads).

The serial chain from a base link to a tip link becomes one ``[[joints]]`` table per moving
joint (revolute, continuous or prismatic), with the joint's ``<origin>`` and ``<axis>`` as
written; no DH conversion. Fixed joints are folded:

* between moving joints (and between the base and the first moving joint) into the origin of the
  next moving joint;
* after the last moving joint, up to the tip, into the ``[tool]`` pose;
* links attached to a moving link by fixed joints only (a flange, a sensor, ``tool0``) have
  their inertia merged into that link, as Pinocchio's URDF parser does.

Link frames are the URDF child link frames; each ``<inertial>`` (mass, inertia about the centre
of mass in the frame of its ``<origin>``) is converted to the standard parameters of the
description (``XX .. ZZ`` about the link frame origin, in the link frame, ``MX MY MZ`` = mass
times the centre of mass, ``M``). A link without ``<inertial>`` has zero inertial parameters, so
a URDF without any gives a kinematics-only robot. ``<dynamics damping friction>`` become ``Fv``
and ``Fc``, ``<limit velocity>`` the maximum speed, ``lower``/``upper`` the range; a continuous
joint is endless. URDF has no rotor inertia or gear ratio: ``Ia = 0``, ``gear_ratio = 1``.

Mimic, floating and planar joints and xacro input are refused, as is a malformed file (a joint
without parent or child, a loop, an unknown joint type, a zero axis, a number that is not
finite, a tip that is not below the base): every error is one line naming the element.
"""

from __future__ import annotations

import json
import math
import re
import xml.etree.ElementTree as ElementTree
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from kr16_models.naming import MAX_LABEL_LENGTH, robot_name_problem
from kr16_models.urdf import _rotation_rpy

#: Joint types of the URDF specification.
URDF_JOINT_TYPES = ("revolute", "continuous", "prismatic", "fixed", "floating", "planar")
#: Those a serial chain of the description can hold (besides fixed joints, which are folded).
MOVING_TYPES = ("revolute", "continuous", "prismatic")
XACRO_NAMESPACE = "http://www.ros.org/wiki/xacro"
DEFAULT_GRAVITY = (0.0, 0.0, -9.81)


class URDFError(ValueError):
    """A URDF file cannot be imported: names the file and the element at fault."""

    def __init__(self, path, element, message):
        self.path, self.element = str(path), element
        super().__init__(f"{path}: {element}: {message}")


def read_number(text: str, where: str, path) -> float:
    """One number of a URDF attribute, as written (the one place URDF numbers are read)."""
    try:
        value = float(text)
    except ValueError:
        raise URDFError(path, where, f"not a number: {text!r}") from None
    if not math.isfinite(value):
        raise URDFError(path, where, f"not a finite number: {text!r}")
    return value


def _numbers(element, attribute, count, path, where, default=None) -> tuple:
    text = element.get(attribute) if element is not None else None
    if text is None:
        if default is None:
            raise URDFError(path, where, f"missing attribute {attribute}")
        return tuple(default)
    parts = text.split()
    if len(parts) != count:
        raise URDFError(path, f"{where} {attribute}",
                        f"expected {count} numbers, got {text!r}")
    return tuple(read_number(part, f"{where} {attribute}", path) for part in parts)


# Rigid transforms (numpy) ------------------------------------------------------------------------
def rpy_matrix(rpy) -> np.ndarray:
    """R = Rz(yaw) Ry(pitch) Rx(roll), the URDF convention."""
    roll, pitch, yaw = rpy
    cr, sr, cp, sp, cy, sy = (math.cos(roll), math.sin(roll), math.cos(pitch), math.sin(pitch),
                              math.cos(yaw), math.sin(yaw))
    return np.array([[cy * cp, cy * sp * sr - sy * cr, cy * sp * cr + sy * sr],
                     [sy * cp, sy * sp * sr + cy * cr, sy * sp * cr - cy * sr],
                     [-sp, cp * sr, cp * cr]])


def transform(xyz, rpy) -> np.ndarray:
    T = np.eye(4)
    T[:3, :3] = rpy_matrix(rpy)
    T[:3, 3] = xyz
    return T


# The parsed tree ---------------------------------------------------------------------------------
@dataclass
class Inertial:
    """Mass, centre of mass and inertia about it, in a link's frame (SI units)."""

    mass: float
    com: np.ndarray
    inertia: np.ndarray  # 3x3 about the centre of mass, link-frame axes

    def moved(self, T: np.ndarray) -> "Inertial":
        """The same body seen from a frame in which this link's frame has the pose T."""
        R = T[:3, :3]
        return Inertial(self.mass, R @ self.com + T[:3, 3], R @ self.inertia @ R.T)

    def standard_parameters(self) -> np.ndarray:
        """XX XY XZ YY YZ ZZ MX MY MZ M: inertia about the frame origin (parallel axes),
        mass times the centre of mass, mass."""
        c, m = self.com, self.mass
        J = self.inertia + m * ((c @ c) * np.eye(3) - np.outer(c, c))
        return np.array([J[0, 0], J[0, 1], J[0, 2], J[1, 1], J[1, 2], J[2, 2],
                         *(m * c), m])


@dataclass
class URDFJoint:
    name: str
    type: str
    parent: str
    child: str
    xyz: tuple
    rpy: tuple
    axis: tuple
    lower: float | None
    upper: float | None
    velocity: float | None
    damping: float
    friction: float

    @property
    def origin(self) -> np.ndarray:
        return transform(self.xyz, self.rpy)


@dataclass
class URDFRobot:
    name: str
    path: str
    links: dict                      # name -> Inertial or None
    joints: dict                     # name -> URDFJoint
    parent_joint: dict = field(default_factory=dict)   # child link -> joint
    children: dict = field(default_factory=dict)       # link -> [joints]


def _element_name(tag, element) -> str:
    name = element.get("name")
    return f"<{tag} name={name!r}>" if name is not None else f"<{tag}>"


def _inertial(element, path, where) -> Inertial | None:
    inertial = element.find("inertial")
    if inertial is None:
        return None
    here = f"{where} <inertial>"
    mass_element = inertial.find("mass")
    if mass_element is None:
        raise URDFError(path, here, "missing <mass value=...>")
    (mass,) = _numbers(mass_element, "value", 1, path, f"{here} <mass>")
    if mass < 0:
        raise URDFError(path, f"{here} <mass>", f"negative mass {mass}")
    origin = inertial.find("origin")
    xyz = _numbers(origin, "xyz", 3, path, f"{here} <origin>", (0.0, 0.0, 0.0))
    rpy = _numbers(origin, "rpy", 3, path, f"{here} <origin>", (0.0, 0.0, 0.0))
    tensor = inertial.find("inertia")
    if tensor is None:
        raise URDFError(path, here, "missing <inertia ixx=... izz=...>")
    values = [_numbers(tensor, key, 1, path, f"{here} <inertia>")[0]
              for key in ("ixx", "ixy", "ixz", "iyy", "iyz", "izz")]
    ixx, ixy, ixz, iyy, iyz, izz = values
    I = np.array([[ixx, ixy, ixz], [ixy, iyy, iyz], [ixz, iyz, izz]])
    R = rpy_matrix(rpy)
    return Inertial(mass, np.array(xyz), R @ I @ R.T)


def _joint(element, path) -> URDFJoint:
    where = _element_name("joint", element)
    name = element.get("name")
    if not name:
        raise URDFError(path, where, "missing attribute name")
    joint_type = element.get("type")
    if joint_type is None:
        raise URDFError(path, where, "missing attribute type")
    if joint_type not in URDF_JOINT_TYPES:
        raise URDFError(path, where, f"unknown joint type {joint_type!r} (URDF has "
                        f"{', '.join(URDF_JOINT_TYPES)})")
    if joint_type in ("floating", "planar"):
        raise URDFError(path, where, f"{joint_type} joints are not supported (a serial arm "
                        "with revolute, continuous, prismatic and fixed joints only)")
    if element.find("mimic") is not None:
        raise URDFError(path, where, "mimic joints are not supported (each joint of the "
                        "description is an independent axis)")
    links = []
    for tag in ("parent", "child"):
        link = element.find(tag)
        if link is None or not link.get("link"):
            raise URDFError(path, where, f"missing <{tag} link=...>")
        links.append(link.get("link"))
    origin = element.find("origin")
    xyz = _numbers(origin, "xyz", 3, path, f"{where} <origin>", (0.0, 0.0, 0.0))
    rpy = _numbers(origin, "rpy", 3, path, f"{where} <origin>", (0.0, 0.0, 0.0))
    axis = _numbers(element.find("axis"), "xyz", 3, path, f"{where} <axis>", (1.0, 0.0, 0.0))
    if joint_type != "fixed" and not any(axis):
        raise URDFError(path, f"{where} <axis>", "the axis is the zero vector")
    lower = upper = velocity = None
    limit = element.find("limit")
    if joint_type in ("revolute", "prismatic"):
        if limit is None or (limit.get("lower") is None and limit.get("upper") is None):
            raise URDFError(path, where, f"a {joint_type} joint needs <limit lower=... "
                            "upper=...> (a revolute joint without stops is continuous)")
        lower = _numbers(limit, "lower", 1, path, f"{where} <limit>", (0.0,))[0]
        upper = _numbers(limit, "upper", 1, path, f"{where} <limit>", (0.0,))[0]
        if lower > upper:
            raise URDFError(path, f"{where} <limit>", f"lower {lower} > upper {upper}")
    if limit is not None and limit.get("velocity") is not None:
        velocity = _numbers(limit, "velocity", 1, path, f"{where} <limit>")[0]
        if velocity <= 0:
            velocity = None  # URDF files often write 0 for "not given"
    dynamics = element.find("dynamics")
    damping = _numbers(dynamics, "damping", 1, path, f"{where} <dynamics>", (0.0,))[0]
    friction = _numbers(dynamics, "friction", 1, path, f"{where} <dynamics>", (0.0,))[0]
    for key, value in (("damping", damping), ("friction", friction)):
        if value < 0:
            raise URDFError(path, f"{where} <dynamics>", f"negative {key} {value}")
    return URDFJoint(name, joint_type, links[0], links[1], xyz, rpy, axis, lower, upper,
                     velocity, damping, friction)


def parse(path, text: bytes | str | None = None) -> URDFRobot:
    """Read a URDF file into its links and joints, checking the tree (one parent per link, every
    joint's links defined, no loop). With ``text``, that is the file's content and ``path`` only
    names it in messages (and gives the default robot name)."""
    path = Path(path)
    if text is None:
        try:
            text = path.read_bytes()
        except OSError as error:
            raise URDFError(path, "(file)", f"cannot be read: {error.strerror}") from None
    elif isinstance(text, str):
        text = text.encode("utf-8")
    if XACRO_NAMESPACE.encode() in text or b"<xacro:" in text:
        raise URDFError(path, "(file)", "is xacro, not URDF: expand it first "
                        "(`xacro robot.urdf.xacro > robot.urdf`)")
    try:
        root = ElementTree.fromstring(text)
    except ElementTree.ParseError as error:
        raise URDFError(path, "(file)", f"is not valid XML: {error}") from None
    if root.tag != "robot":
        raise URDFError(path, f"<{root.tag}>", "the root element of a URDF is <robot>")
    links = {}
    for element in root.findall("link"):
        name = element.get("name")
        if not name:
            raise URDFError(path, "<link>", "missing attribute name")
        if name in links:
            raise URDFError(path, _element_name("link", element), "duplicate link name")
        links[name] = _inertial(element, path, _element_name("link", element))
    robot = URDFRobot(root.get("name") or path.stem, str(path), links, {})
    for element in root.findall("joint"):
        joint = _joint(element, path)
        where = _element_name("joint", element)
        if joint.name in robot.joints:
            raise URDFError(path, where, "duplicate joint name")
        for role, link in (("parent", joint.parent), ("child", joint.child)):
            if link not in links:
                raise URDFError(path, f"{where} <{role} link={link!r}>", "no such <link>")
        if joint.child in robot.parent_joint:
            other = robot.parent_joint[joint.child].name
            raise URDFError(path, where, f"link {joint.child!r} already has the parent joint "
                            f"{other!r} (a link has one parent: a loop?)")
        robot.joints[joint.name] = joint
        robot.parent_joint[joint.child] = joint
        robot.children.setdefault(joint.parent, []).append(joint)
    if not links:
        raise URDFError(path, "<robot>", "no <link>")
    # A loop: following parents from any link must end at a root.
    for start in links:
        seen, link = [], start
        while link in robot.parent_joint:
            joint = robot.parent_joint[link]
            if joint.name in seen:
                cycle = " -> ".join(seen[seen.index(joint.name):] + [joint.name])
                raise URDFError(path, f"<joint name={joint.name!r}>", f"the joints form a loop "
                                f"({cycle})")
            seen.append(joint.name)
            link = joint.parent
    return robot


# From the tree to the chain ---------------------------------------------------------------------
def _path_to_root(robot: URDFRobot, link: str) -> list:
    """The joints from the root down to ``link``."""
    joints = []
    while link in robot.parent_joint:
        joint = robot.parent_joint[link]
        joints.append(joint)
        link = joint.parent
    return joints[::-1]


def _default_tip(robot: URDFRobot, base: str) -> str:
    """The leaf below ``base`` with the most moving joints above it (then the most joints)."""
    def leaves(link):
        below = robot.children.get(link, [])
        if not below:
            return [link]
        return [leaf for joint in below for leaf in leaves(joint.child)]

    def rank(leaf):
        joints = _path_to_root(robot, leaf)
        return (sum(j.type in MOVING_TYPES for j in joints), len(joints))

    candidates = leaves(base)
    best = max(rank(leaf) for leaf in candidates)
    tips = sorted(leaf for leaf in candidates if rank(leaf) == best)
    if len(tips) > 1:
        raise URDFError(robot.path, "--tip", f"several tip links below {base!r} "
                        f"({', '.join(tips)}): choose one with --tip")
    return tips[0]


def chain(robot: URDFRobot, base: str | None = None, tip: str | None = None) -> list:
    """The joints from ``base`` down to ``tip`` (defaults: the root; the deepest leaf)."""
    roots = sorted(link for link in robot.links if link not in robot.parent_joint)
    if base is None:
        if len(roots) != 1:
            raise URDFError(robot.path, "<robot>", f"{len(roots)} root links "
                            f"({', '.join(roots)}): the links must form one tree, or choose "
                            "one with --base")
        base = roots[0]
    for option, link in (("--base", base), ("--tip", tip)):
        if link is not None and link not in robot.links:
            raise URDFError(robot.path, option, f"no <link name={link!r}>")
    tip = tip if tip is not None else _default_tip(robot, base)
    path = _path_to_root(robot, tip)
    parents = [j.parent for j in path]
    if base not in parents:
        raise URDFError(robot.path, "--tip", f"link {tip!r} is not below the base link "
                        f"{base!r}")
    joints = path[parents.index(base):]
    if not any(j.type in MOVING_TYPES for j in joints):
        raise URDFError(robot.path, "--tip", f"no moving joint between {base!r} and {tip!r}")
    return joints


def _rigid_subtree(robot: URDFRobot, link: str, chain_joints: set) -> list:
    """(link, pose in ``link``'s frame) of every link attached to ``link`` by fixed joints, the
    link itself first, stopping at the moving joints of the chain; a moving joint off the chain
    is an error."""
    found, stack = [], [(link, np.eye(4))]
    while stack:
        current, pose = stack.pop()
        found.append((current, pose))
        for joint in robot.children.get(current, []):
            if joint.name in chain_joints:
                continue
            if joint.type != "fixed":
                raise URDFError(robot.path, f"<joint name={joint.name!r}>",
                                f"{joint.type} joint off the chain from base to tip (import "
                                "the chain to it with --tip, or make it fixed)")
            stack.append((joint.child, pose @ joint.origin))
    return found


def identifier(text: str, fallback: str) -> str:
    """A lowercase identifier (letters, digits, _) made from a URDF name."""
    name = re.sub(r"[^a-z0-9_]", "_", text.lower()).strip("_")
    name = re.sub(r"_+", "_", name)
    if not name:
        return fallback
    return name if name[0].isalpha() else f"{fallback}_{name}"


@dataclass
class ChainJoint:
    name: str
    joint: URDFJoint
    origin: np.ndarray | None      # composed origin (None: the joint's own, as written)
    parameters: np.ndarray         # XX .. M of the child link, fixed links merged


@dataclass
class ImportedChain:
    name: str
    title: str
    path: str
    base: str
    tip: str
    joints: list
    tool: np.ndarray
    dropped: list                 # links whose inertia is not in any moving link (base side)


def extract(robot: URDFRobot, base: str | None = None, tip: str | None = None,
            name: str | None = None) -> ImportedChain:
    """The serial chain from ``base`` to ``tip``, fixed joints folded and inertias merged."""
    joints = chain(robot, base, tip)
    # Fixed joints of the chain are rigid like any other: only its moving joints cut the tree.
    on_chain = {j.name for j in joints if j.type != "fixed"}
    result, pending, used = [], np.eye(4), set()
    folded = False
    for joint in joints:
        if joint.type == "fixed":
            pending = pending @ joint.origin
            folded = True
            continue
        origin = pending @ joint.origin if folded else None
        pending, folded = np.eye(4), False
        parameters = np.zeros(10)
        for link, pose in _rigid_subtree(robot, joint.child, on_chain):
            inertial = robot.links[link]
            if inertial is not None:
                parameters += inertial.moved(pose).standard_parameters()
        label = identifier(joint.name, "joint")
        while label in used:
            label += "_2"
        used.add(label)
        result.append(ChainJoint(label, joint, origin, parameters))
    base_link = joints[0].parent
    # The links before the first moving joint are fixed to the world: not part of the model.
    dropped = [link for link, _ in _rigid_subtree(robot, base_link, on_chain)
               if robot.links[link] is not None and robot.links[link].mass > 0]
    # The title is data: one line of printable characters.
    title = " ".join("".join(c if c.isprintable() else " " for c in robot.name).split())
    label = identifier(name if name is not None else robot.name, "robot")
    problem = robot_name_problem(label)
    if problem:
        raise URDFError(robot.path, "--name" if name is not None else "<robot name=...>",
                        f"the robot name {label!r} {problem}: choose another with --name")
    return ImportedChain(
        name=label,
        title=title[:MAX_LABEL_LENGTH] or "robot", path=robot.path, base=base_link, tip=joints[-1].child,
        joints=result, tool=pending, dropped=dropped)


# The description text ---------------------------------------------------------------------------
def _toml_string(text: str) -> str:
    """A TOML basic string (JSON's escapes are TOML's: the text stays data)."""
    return json.dumps(text, ensure_ascii=True)


def _length(x: float) -> str:
    return repr(float(x)) if x != 0 else "0.0"


def _angle(x: float) -> str:
    """An angle in radians, as the shortest text of its double: the loader snaps it to a
    multiple of 15 degrees by the rule of :mod:`kr16_models.generator.numbers` (a URDF's ``1.5708`` by its
    digits, a composed ``1.5707963267948968`` within 1e-12 rad) and reports each snap."""
    return repr(float(x)) if x != 0 else "0.0"


def _vector(values, item=_length) -> str:
    return "[" + ", ".join(item(x) for x in values) + "]"


def _degrees(x: float) -> str:
    return repr(math.degrees(x)) if x != 0 else "0.0"


def description_text(imported: ImportedChain) -> str:
    """The TOML description of an imported chain."""
    source = Path(imported.path).name
    has_mass = any(j.parameters[9] > 0 for j in imported.joints)
    lines = [
        f"# Imported from the URDF file {json.dumps(source)[1:-1]} by `kr16-models import-urdf`,",
        f"# chain from link {json.dumps(imported.base)[1:-1]} to link "
        f"{json.dumps(imported.tip)[1:-1]}.",
        "# Chain form: per joint its origin in the parent link frame (xyz in m, rpy in rad,",
        "# R = Rz(yaw) Ry(pitch) Rx(roll)) and its axis; link frames are the URDF link frames.",
        "",
        f"name = {_toml_string(imported.name)}",
        f"title = {_toml_string(imported.title)}",
        'convention = "chain"',
        f"gravity = {_vector(DEFAULT_GRAVITY)}",
        "",
        "[sources]",
        "geometry = " + _toml_string(
            f"URDF {source}: joint origins and axes from link {imported.base} to link "
            f"{imported.tip}, fixed joints folded into the next origin and the tool"),
        "limits = " + _toml_string(f"URDF {source}: <limit lower upper velocity>; URDF has "
                                   "no acceleration limits"),
        "dynamics = " + _toml_string(
            f"URDF {source}: <inertial> converted to the link frames (fixed links merged), "
            "<dynamics friction damping> as Fc, Fv; URDF has no rotor inertia (Ia = 0) or "
            "gear ratio (1)" if has_mass else
            f"URDF {source} has no inertials: kinematics only (all inertial parameters zero)"),
    ]
    if imported.dropped:
        lines.append("fixed_links = " + _toml_string(
            "fixed to the base, not part of the model: " + ", ".join(imported.dropped)))
    tool_rpy = _rotation_rpy(imported.tool[:3, :3])
    lines += ["", "[tool]", f"xyz = {_vector(imported.tool[:3, 3])}",
              f"rpy_deg = {_vector(tool_rpy, _degrees)}"]
    for item in imported.joints:
        joint = item.joint
        if item.origin is None:
            xyz, rpy = joint.xyz, joint.rpy
        else:
            xyz, rpy = item.origin[:3, 3], _rotation_rpy(item.origin[:3, :3])
        revolute = joint.type != "prismatic"
        lines += ["", "[[joints]]", f"name = {_toml_string(item.name)}",
                  f'type = "{joint.type}"', f"xyz = {_vector(xyz)}",
                  f"rpy = {_vector(rpy, _angle)}", f"axis = {_vector(joint.axis)}"]
        if joint.type != "continuous":
            low, high = joint.lower, joint.upper
            if revolute:
                lines.append(f"range_deg = [{repr(math.degrees(low))}, "
                             f"{repr(math.degrees(high))}]")
            else:
                lines.append(f"range_m = [{repr(low)}, {repr(high)}]")
        if joint.velocity is not None:
            if revolute:
                lines.append(f"max_speed_deg_s = {repr(math.degrees(joint.velocity))}")
            else:
                lines.append(f"max_speed_m_s = {repr(joint.velocity)}")
    lines += ["", "# Links: the URDF child link of each joint, inertia about its frame origin."]
    names = ("XX", "XY", "XZ", "YY", "YZ", "ZZ", "MX", "MY", "MZ", "M")
    for item in imported.joints:
        lines += ["", "[[links]]", f"name = {_toml_string(identifier(item.joint.child, 'link'))}"]
        lines += [f"{key} = {_length(value)}" for key, value in zip(names, item.parameters)]
        lines += ["Ia = 0.0", "gear_ratio = 1.0", f"Fc = {_length(item.joint.friction)}",
                  f"Fv = {_length(item.joint.damping)}"]
    return "\n".join(lines) + "\n"


def import_urdf(path, base: str | None = None, tip: str | None = None,
                name: str | None = None) -> str:
    """The description (TOML text) of the chain from ``base`` to ``tip`` of a URDF file.

    Raises :class:`URDFError` (a ValueError) with one line naming the element at fault.
    """
    return description_text(extract(parse(path), base, tip, name))


def import_text(urdf_text, base: str | None = None, tip: str | None = None,
                name: str | None = None, path="robot.urdf") -> str:
    """:func:`import_urdf` of a URDF file's content (``path`` names it in messages)."""
    return description_text(extract(parse(path, urdf_text), base, tip, name))
