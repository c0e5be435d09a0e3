"""Robot descriptions: read a TOML file, validate every field, return frozen dataclasses.

Every error is a :class:`DescriptionError` that names the file, the field (as a dotted path,
``joints[3].range_deg``) and the value at fault, so that a user can fix the file from the
message alone. Validation happens before any derivation: a bad description never reaches the
symbolic layer and never touches ``generated/``.

The format is documented in ``docs/description-format.md``; the shipped descriptions in
``generator/descriptions/`` are complete examples.
"""

from __future__ import annotations

import hashlib
import math
import re
import tomllib
from dataclasses import dataclass
from pathlib import Path

import sympy as sp

from kr16_models.model import PARAMETER_NAMES
from kr16_models.naming import label_problem, robot_name_problem
from kr16_models.parameters import consistency_problem

from . import numbers

DESCRIPTIONS_DIR = Path(__file__).resolve().parent / "descriptions"

CONVENTIONS = ("standard", "modified", "chain")
JOINT_TYPES = ("revolute", "prismatic")
#: Joint types of the chain form: a continuous joint is a revolute joint without stops.
CHAIN_JOINT_TYPES = ("revolute", "continuous", "prismatic")
INERTIAL_NAMES = PARAMETER_NAMES[:10]  # XX .. M
#: The fields of a validated link (and of the manifest's links); a description may give ``Fc``
#: instead of ``Fc_pos`` and ``Fc_neg`` (the same Coulomb friction in both directions).
LINK_NAMES = INERTIAL_NAMES + ("Ia", "gear_ratio", "Fc_pos", "Fc_neg", "Fv")
#: Coulomb friction fields of a description's link: one value, or one per direction.
COULOMB_BOTH, COULOMB_DIRECTIONS = "Fc", ("Fc_pos", "Fc_neg")
#: Most joints a description may have: the closed-form dynamics grow with n^3 or faster (the
#: Christoffel symbols), and up to this many the generation is measured to finish in bounded
#: time (benchmarks/generation.py).
MAX_JOINTS = 8
#: Longest text of one [sources] entry.
MAX_SOURCE_LENGTH = 100_000


class DescriptionError(ValueError):
    """A robot description is invalid: names the file, the field and the value at fault."""

    def __init__(self, path, field, message, value=None):
        self.path, self.field, self.value = str(path), field, value
        shown = f" (got {value!r})" if value is not None else ""
        super().__init__(f"{path}: {field}: {message}{shown}")


@dataclass(frozen=True)
class Joint:
    """One joint and its limits (SI units: m, rad): a DH row, or in the chain form
    (``origin``, ``axis``; the DH fields are then None) the joint's constant pose in the frame
    of its parent link and its unit axis in its own frame, with ``sign`` 1."""

    name: str
    type: str
    a: sp.Expr | None
    alpha: sp.Expr | None
    d: sp.Expr | None
    theta: sp.Expr | None
    sign: int
    q_min: float | None  # None: endless joint
    q_max: float | None
    max_speed: float | None  # None: not given (kinematics and dynamics need none)
    max_accel: float | None
    origin: "Frame | None" = None  # chain form: the joint frame in the previous link frame
    axis: tuple | None = None      # chain form: the unit axis in the joint frame

    @property
    def revolute(self) -> bool:
        return self.type == "revolute"


@dataclass(frozen=True)
class Link:
    """Standard inertial parameters of one link (DH frame of the link, about its origin),
    rotor inertia reflected to the joint, gear ratio and friction.

    Friction at the joint is ``Fc_pos H(qd) - Fc_neg H(-qd) + Fv qd`` (``H(x) = 1`` for
    ``x > 0``, else 0): ``Fc_pos`` and ``Fc_neg`` are the Coulomb magnitudes for motion in the
    positive and the negative direction (equal when the description gives one ``Fc``)."""

    XX: float
    XY: float
    XZ: float
    YY: float
    YZ: float
    ZZ: float
    MX: float
    MY: float
    MZ: float
    M: float
    Ia: float
    gear_ratio: float
    Fc_pos: float
    Fc_neg: float
    Fv: float


@dataclass(frozen=True)
class Frame:
    """A constant pose given as a translation (m) and roll-pitch-yaw angles (rad),
    R = Rz(yaw) Ry(pitch) Rx(roll).

    Entries are SymPy numbers as :mod:`kr16_models.generator.numbers` reads them (exact where the text is
    exact or snaps to a multiple of 15 degrees); plain floats are read by the same rules."""

    xyz: tuple
    rpy: tuple

    def matrix(self) -> sp.Matrix:
        roll, pitch, yaw = (x if isinstance(x, sp.Basic) else numbers.angle(x)[0]
                            for x in self.rpy)
        rotation = sp.rot_axis3(-yaw) * sp.rot_axis2(-pitch) * sp.rot_axis1(-roll)
        T = sp.eye(4)
        T[:3, :3] = rotation
        for i, x in enumerate(self.xyz):
            T[i, 3] = x if isinstance(x, sp.Basic) else numbers.length(x)
        return T


@dataclass(frozen=True)
class Description:
    """A validated robot description."""

    name: str
    title: str
    convention: str
    gravity: tuple
    base: Frame
    tool: Frame
    joints: tuple
    links: tuple
    sources: tuple  # ((key, text), ...) sorted by key
    path: str
    sha256: str
    #: ((field, as written, exact value), ...): the angles snapped to a multiple of 15 degrees.
    snapped: tuple = ()

    @property
    def n(self) -> int:
        return len(self.joints)

    def gravity_in_frame0(self) -> sp.Matrix:
        """The gravity vector (given in the world frame) in frame 0: R_base^T g, exact."""
        return self.base.matrix()[:3, :3].T * sp.Matrix(self.gravity)


class _Reader:
    """Reads fields of one TOML table, recording the dotted path for error messages.

    The TOML is parsed with ``parse_float=numbers.WrittenFloat``, so that an angle is read from
    its digits as written; every angle snapped to a multiple of 15 degrees is recorded in
    ``snapped`` (shared by the readers of one file)."""

    def __init__(self, path, table, where="", snapped=None):
        self.path, self.table, self.where = path, table, where
        self.snapped = [] if snapped is None else snapped

    def error(self, key, message, value=None):
        raise DescriptionError(self.path, f"{self.where}{key}", message, value)

    def get(self, key, required=True, default=None):
        if key not in self.table:
            if required:
                self.error(key, "missing field")
            return default
        return self.table[key]

    def string(self, key, choices=None, required=True, default=None):
        value = self.get(key, required, default)
        if value is None:
            return None
        if not isinstance(value, str):
            self.error(key, "must be a string", value)
        if choices and value not in choices:
            self.error(key, f"must be one of {', '.join(choices)}", value)
        return value

    def label(self, key):
        """A single-line text (a title, a joint name): no control or format characters."""
        value = self.string(key)
        problem = label_problem(value)
        if problem:
            self.error(key, problem, value)
        return value

    def number(self, key, required=True, default=None, minimum=None, positive=False):
        value = self.get(key, required, default)
        if value is None:
            return None
        if isinstance(value, bool) or not isinstance(value, (int, float)):
            self.error(key, "must be a number", value)
        if not math.isfinite(value):
            self.error(key, "must be finite", value)
        if positive and value <= 0:
            self.error(key, "must be positive", value)
        if minimum is not None and value < minimum:
            self.error(key, f"must be >= {minimum}", value)
        return float(value)

    def vector(self, key, length, required=True, default=None):
        value = self.get(key, required, default)
        if value is None:
            return None
        if not isinstance(value, list) or len(value) != length:
            self.error(key, f"must be a list of {length} numbers", value)
        for x in value:
            if isinstance(x, bool) or not isinstance(x, (int, float)) or not math.isfinite(x):
                self.error(key, f"must be a list of {length} finite numbers", value)
        return tuple(float(x) for x in value)

    def angle(self, key, unit="rad", value=None, field=None):
        """An angle in radians (SymPy): a number, or (in radians) an exact multiple of pi as
        text; snapped to a multiple of 15 degrees by the rule of :mod:`kr16_models.generator.numbers`."""
        field = field or key
        value = self.get(key) if value is None else value
        if isinstance(value, str) and not isinstance(value, numbers.WrittenFloat):
            try:
                result, snapped = numbers.angle(value, unit)
            except numbers.NumberError as error:
                if "zero" in str(error):
                    self.error(field, "divides by zero", value)
                self.error(field, "must be a number (rad) or a multiple of pi such as "
                           "\"-pi/2\"", value)
        else:
            if isinstance(value, bool) or not isinstance(value, (int, float)):
                self.error(field, "must be a number", value)
            if not math.isfinite(value):
                self.error(field, "must be finite", value)
            result, snapped = numbers.angle(value, unit)
        if snapped:
            self.snapped.append((f"{self.where}{field}", numbers.written(value) + f" {unit}",
                                 sp.sstr(result)))
        return result

    def length(self, key):
        """A length (m), exact when written as an integer (see :func:`numbers.length`)."""
        self.number(key)  # a finite number, or the error naming the field
        return numbers.length(self.get(key))

    def sub(self, key, required=True):
        value = self.get(key, required)
        if value is None:
            return None
        if not isinstance(value, dict):
            self.error(key, "must be a table", value)
        return _Reader(self.path, value, f"{self.where}{key}.", self.snapped)

    def unknown(self, allowed):
        for key in self.table:
            if key not in allowed:
                self.error(key, "unknown field", self.table[key])


def _frame(reader: _Reader, key: str) -> Frame:
    zero = (sp.Integer(0),) * 3
    table = reader.sub(key, required=False)
    if table is None:
        return Frame(zero, zero)
    table.unknown(("xyz", "rpy_deg"))
    xyz = table.get("xyz", required=False, default=[0, 0, 0])
    rpy = table.get("rpy_deg", required=False, default=[0, 0, 0])
    table.vector("xyz", 3, required=False)
    table.vector("rpy_deg", 3, required=False)
    return Frame(tuple(numbers.length(x) for x in xyz),
                 tuple(table.angle("rpy_deg", "deg", x, f"rpy_deg[{i}]") for i, x in enumerate(rpy)))


def _joint(path, index, table, snapped=None) -> Joint:
    where = f"joints[{index}]."
    if not isinstance(table, dict):
        raise DescriptionError(path, f"joints[{index}]", "must be a table", table)
    r = _Reader(path, table, where, snapped)
    joint_type = r.string("type", JOINT_TYPES)
    unit, speed_unit, accel_unit = (("deg", "deg_s", "deg_s2") if joint_type == "revolute"
                                    else ("m", "m_s", "m_s2"))
    scale = math.radians(1.0) if joint_type == "revolute" else 1.0
    r.unknown(("name", "type", "a", "alpha", "d", "theta", "sign", f"range_{unit}", "endless",
               f"max_speed_{speed_unit}", f"max_accel_{accel_unit}"))
    name = r.label("name")
    sign = r.get("sign")
    if sign not in (1, -1) or isinstance(sign, bool):
        r.error("sign", "must be 1 or -1", sign)
    endless = r.get("endless", required=False, default=False)
    if not isinstance(endless, bool):
        r.error("endless", "must be true or false", endless)
    if endless and joint_type != "revolute":
        r.error("endless", "only a revolute joint can be endless; a prismatic joint needs "
                "range_m", endless)
    if endless:
        if f"range_{unit}" in table:
            r.error(f"range_{unit}", "an endless joint has no range", table[f"range_{unit}"])
        q_min = q_max = None
    else:
        if f"range_{unit}" not in table:
            r.error(f"range_{unit}", "missing field (a revolute joint without stops says "
                    "endless = true)" if joint_type == "revolute" else
                    "missing field (a prismatic joint needs a range)")
        low, high = r.vector(f"range_{unit}", 2)
        if low > high:
            r.error(f"range_{unit}", "minimum is greater than maximum", [low, high])
        q_min, q_max = low * scale, high * scale
    return Joint(
        name=name, type=joint_type,
        a=r.length("a"), alpha=r.angle("alpha"), d=r.length("d"), theta=r.angle("theta"),
        sign=int(sign), q_min=q_min, q_max=q_max,
        max_speed=_scaled(r.number(f"max_speed_{speed_unit}", required=False, positive=True),
                          scale),
        max_accel=_scaled(r.number(f"max_accel_{accel_unit}", required=False, positive=True),
                          scale),
    )


def _scaled(value, scale):
    """An optional limit in SI units (None stays None)."""
    return None if value is None else value * scale


def _link(path, index, table) -> Link:
    if not isinstance(table, dict):
        raise DescriptionError(path, f"links[{index}]", "must be a table", table)
    r = _Reader(path, table, f"links[{index}].")
    r.unknown(("name", COULOMB_BOTH) + LINK_NAMES)
    values = {key: r.number(key) for key in INERTIAL_NAMES + ("Ia", "Fv")}
    values.update(_coulomb(r))
    for key in ("M", "Ia") + COULOMB_DIRECTIONS + ("Fv",):
        if values[key] < 0:
            r.error(key if key in table else COULOMB_BOTH, "must be >= 0", values[key])
    values["gear_ratio"] = r.number("gear_ratio", positive=True)
    problem = consistency_problem([values[key] for key in INERTIAL_NAMES])
    if problem:
        raise DescriptionError(path, f"links[{index}]", problem)
    return Link(**values)


def _coulomb(r: _Reader) -> dict:
    """``{"Fc_pos": .., "Fc_neg": ..}`` from either ``Fc`` (both directions) or both
    ``Fc_pos`` and ``Fc_neg``; anything else (a mix, or one direction alone) names the field."""
    given = [key for key in COULOMB_DIRECTIONS if key in r.table]
    if COULOMB_BOTH in r.table:
        if given:
            r.error(given[0], f"give either {COULOMB_BOTH} (both directions) or both "
                    f"{' and '.join(COULOMB_DIRECTIONS)}, not {COULOMB_BOTH} and {given[0]}",
                    r.table[given[0]])
        value = r.number(COULOMB_BOTH)
        return dict.fromkeys(COULOMB_DIRECTIONS, value)
    if len(given) == 1:
        other = [key for key in COULOMB_DIRECTIONS if key not in given][0]
        r.error(other, f"missing field ({given[0]} is given: Coulomb friction per direction "
                f"needs both {' and '.join(COULOMB_DIRECTIONS)}, or one {COULOMB_BOTH} for both)")
    if not given:
        r.error(COULOMB_BOTH, "missing field (Coulomb friction: Fc for both directions, or "
                f"{' and '.join(COULOMB_DIRECTIONS)} per direction)")
    return {key: r.number(key) for key in COULOMB_DIRECTIONS}


# The chain form -------------------------------------------------------------------------------
# Per joint: its constant pose in the frame of the parent link (``xyz``, ``rpy``: as a URDF
# <origin>), its axis in its own frame and its type; the joint moves its frame by a rotation
# about (revolute) or a translation along (prismatic) that axis. Link frames are the joint
# frames (the URDF child link frames).

def _axis(reader: _Reader, key: str) -> tuple:
    """A joint axis: three finite numbers, not all zero, returned as a unit vector (an axis
    along a coordinate axis stays exactly +-1)."""
    axis = reader.vector(key, 3)
    norm = math.sqrt(sum(x * x for x in axis))
    if norm == 0:
        reader.error(key, "must not be the zero vector", list(axis))
    if sum(x != 0 for x in axis) == 1:
        return tuple(float(math.copysign(1.0, x)) if x != 0 else 0.0 for x in axis)
    return tuple(x / norm for x in axis)


def _angles(reader: _Reader, key: str) -> tuple:
    """Three angles in radians, each a number or an exact multiple of pi as text."""
    value = reader.get(key, required=False, default=[0.0, 0.0, 0.0])
    if not isinstance(value, list) or len(value) != 3:
        reader.error(key, "must be a list of 3 angles (rad, or multiples of pi such as "
                     "\"pi/2\")", value)
    # Each angle read by the rule of kr16_models.generator.numbers, its snap recorded with the others; the
    # float of an exact multiple of 15 degrees reads back as that multiple (Frame.matrix).
    return tuple(float(reader.angle(key, "rad", x, f"{key}[{i}]")) for i, x in enumerate(value))


def _chain_joint(path, index, table, snapped=None) -> Joint:
    """One ``[[joints]]`` table of the chain form (``convention = "chain"``)."""
    where = f"joints[{index}]."
    if not isinstance(table, dict):
        raise DescriptionError(path, f"joints[{index}]", "must be a table", table)
    r = _Reader(path, table, where, snapped)
    joint_type = r.string("type", CHAIN_JOINT_TYPES)
    revolute = joint_type != "prismatic"
    unit, speed_unit, accel_unit = (("deg", "deg_s", "deg_s2") if revolute
                                    else ("m", "m_s", "m_s2"))
    scale = math.radians(1.0) if revolute else 1.0
    r.unknown(("name", "type", "xyz", "rpy", "axis", f"range_{unit}", "endless",
               f"max_speed_{speed_unit}", f"max_accel_{accel_unit}"))
    name = r.label("name")
    endless = r.get("endless", required=False, default=joint_type == "continuous")
    if not isinstance(endless, bool):
        r.error("endless", "must be true or false", endless)
    if joint_type == "continuous" and not endless:
        r.error("endless", "a continuous joint is endless", endless)
    if endless and not revolute:
        r.error("endless", "only a revolute joint can be endless", endless)
    if endless:
        if f"range_{unit}" in table:
            r.error(f"range_{unit}", "an endless joint has no range", table[f"range_{unit}"])
        q_min = q_max = None
    else:
        low, high = r.vector(f"range_{unit}", 2)
        if low > high:
            r.error(f"range_{unit}", "minimum is greater than maximum", [low, high])
        q_min, q_max = low * scale, high * scale
    speed = r.number(f"max_speed_{speed_unit}", required=False, positive=True)
    accel = r.number(f"max_accel_{accel_unit}", required=False, positive=True)
    origin = Frame(r.vector("xyz", 3, required=False, default=[0.0, 0.0, 0.0]),
                   _angles(r, "rpy"))
    return Joint(
        name=name, type="revolute" if revolute else "prismatic",
        a=None, alpha=None, d=None, theta=None, sign=1, q_min=q_min, q_max=q_max,
        max_speed=None if speed is None else speed * scale,
        max_accel=None if accel is None else accel * scale,
        origin=origin, axis=_axis(r, "axis"),
    )


def load(path) -> Description:
    """Read and validate a description file (a path, or a name of a shipped description)."""
    path = Path(path)
    if not path.suffix and not path.exists():
        path = DESCRIPTIONS_DIR / f"{path}.toml"
    try:
        raw = path.read_bytes()
    except OSError as error:
        raise DescriptionError(path, "(file)", f"cannot be read: {error.strerror}") from None
    try:
        data = tomllib.loads(raw.decode("utf-8"), parse_float=numbers.WrittenFloat)
    except (UnicodeDecodeError, tomllib.TOMLDecodeError) as error:
        raise DescriptionError(path, "(file)", f"is not valid TOML: {error}") from None
    r = _Reader(path, data)
    r.unknown(("name", "title", "convention", "gravity", "sources", "base", "tool", "joints",
               "links"))
    name = r.string("name")
    problem = robot_name_problem(name)
    if problem:
        r.error("name", problem, name)
    title = r.label("title")
    joints = r.get("joints")
    if not isinstance(joints, list) or not joints:
        r.error("joints", "must be a non-empty array of tables ([[joints]])", joints)
    if len(joints) > MAX_JOINTS:
        r.error("joints", f"the generator derives closed-form models of at most {MAX_JOINTS} "
                "joints in bounded time (docs/description-format.md)", len(joints))
    convention = r.string("convention", CONVENTIONS)
    read_joint = _chain_joint if convention == "chain" else _joint
    joints = tuple(read_joint(path, i, table, r.snapped) for i, table in enumerate(joints))
    names = [j.name for j in joints]
    for i, joint_name in enumerate(names):
        if names.index(joint_name) != i:
            r.error(f"joints[{i}].name", "duplicate joint name", joint_name)
    links = r.get("links")
    if not isinstance(links, list) or len(links) != len(joints):
        count = len(links) if isinstance(links, list) else links
        r.error("links", f"must hold one [[links]] table per joint ({len(joints)})", count)
    links = tuple(_link(path, i, table) for i, table in enumerate(links))
    sources = r.get("sources", required=False, default={})
    if not isinstance(sources, dict) or not all(isinstance(v, str) for v in sources.values()):
        r.error("sources", "must be a table of strings", sources)
    for key, text in sources.items():
        problem = label_problem(key)
        if problem:
            r.error("sources", f"a key {problem}", key)
        problem = label_problem(text, multiline=True, limit=MAX_SOURCE_LENGTH)
        if problem:
            r.error(f"sources.{key}", problem)
    gravity = r.vector("gravity", 3)
    base, tool = _frame(r, "base"), _frame(r, "tool")
    return Description(
        name=name,
        title=title,
        convention=convention,
        gravity=gravity,
        base=base,
        tool=tool,
        joints=joints,
        links=links,
        sources=tuple(sorted(sources.items())),
        path=str(path),
        sha256=hashlib.sha256(raw).hexdigest(),
        snapped=tuple(r.snapped),
    )


def shipped() -> list[str]:
    """Names of the descriptions shipped in generator/descriptions/, sorted."""
    return sorted(p.stem for p in DESCRIPTIONS_DIR.glob("*.toml"))
