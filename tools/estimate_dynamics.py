"""Default dynamic parameters of the robot descriptions.

Two jobs, both reproducible from this one script:

1. **KUKA KR16 estimates.** KUKA publishes no link masses or inertias, so the default
   parameters of ``kr16``, ``kr16_mdh`` and ``kr16_arc_hw`` are *estimates* built here from the
   geometry with simple solids: aluminium castings as closed hollow boxes and hollow cylinders of
   plausible wall thickness, motors and gear units as small solid cylinders of catalogue-like
   mass at their housings. Every body is defined once in the robot's base frame at ``q = 0``
   (arm stretched forward and horizontal along +x) and then expressed in the DH frames that the
   description file itself defines, so the standard and the modified DH descriptions of the same
   arm get the same bodies. The casting masses are scaled by one factor per variant so that the
   robot (fixed foot included) weighs its catalogue mass: 235 kg (KR 16-2), 245 kg (KR 16 arc HW).
   See ``docs/dynamic-parameters.md``.

2. **PUMA 560.** Peter Corke's parameters (Robotics Toolbox for Python) converted to the same
   parameter set, for ``generator/descriptions/puma560.toml``, with two completions that leave
   every joint torque unchanged but make the set physically consistent (see
   :func:`puma_consistent`).

The output per link is Khalil and Dombre's standard parameter set, in DH frame ``j`` about its
origin (``XX = sum m (y^2 + z^2)``, ``XY = -sum m x y``, ..., ``MX = M x_com``, ..., ``M``),
plus the rotor inertia reflected to the joint ``Ia = N^2 J_motor``, the gear ratio ``N``, and
Coulomb and viscous friction at the joint: one ``Fc`` for the KR16 estimates (the same in both
directions), ``Fc_pos`` and ``Fc_neg`` for the PUMA 560 (Corke's values differ by direction).

Usage
-----
::

    python tools/estimate_dynamics.py                # print the KR16 [[links]] blocks
    python tools/estimate_dynamics.py --write        # rewrite them in the three KR16 files
    python tools/estimate_dynamics.py --puma         # print the PUMA 560 [[links]] blocks
    python tools/estimate_dynamics.py --puma --write # rewrite them in puma560.toml
    python tools/estimate_dynamics.py --puma --raw   # Corke's numbers verbatim (inconsistent)
    python tools/estimate_dynamics.py --report       # mass budget per part and link (stderr)

``--write`` replaces everything from the line ``MARKER`` to the end of each file (the marker is
appended if missing), so running it twice changes nothing.
"""

from __future__ import annotations

import argparse
import math
import re
import sys
import tomllib
from dataclasses import dataclass
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parent.parent
DESCRIPTIONS = ROOT / "generator" / "descriptions"
MARKER = "# --- links (written by tools/estimate_dynamics.py) ---"

#: Parameter names in the order they are written, with the comment of the first of each group.
FIELDS = (
    ("XX", "kg m^2, about the link frame origin, in the link frame"),
    ("XY", None), ("XZ", None), ("YY", None), ("YZ", None), ("ZZ", None),
    ("MX", "kg m"), ("MY", None), ("MZ", None),
    ("M", "kg"),
    ("Ia", "kg m^2, rotor inertia reflected to the joint (N^2 J_motor)"),
    ("gear_ratio", None),
    ("Fc", "N m, Coulomb friction"),
    ("Fv", "N m s/rad, viscous friction"),
)
#: Written instead of ``Fc`` for a link whose Coulomb friction differs by direction.
COULOMB_PER_DIRECTION = (
    ("Fc_pos", "N m, Coulomb friction while qd > 0"),
    ("Fc_neg", "N m, Coulomb friction while qd < 0"),
)

SIGNIFICANT_DIGITS = 6
EXACT_DIGITS = 15        # --puma: published values at full precision (see format_number)


# --------------------------------------------------------------------------------------------
# Description files: angles and DH frames
# --------------------------------------------------------------------------------------------

_NUMBER = r"\d+(?:\.\d*)?"
_PI_MULTIPLE = re.compile(
    rf"^\s*(?P<sign>[+-])?\s*(?:(?P<num>{_NUMBER})\s*\*\s*)?pi\s*(?:/\s*(?P<den>{_NUMBER}))?\s*$"
)


def parse_angle(value) -> float:
    """Convert a DH angle of a description file (``alpha``, ``theta``) to radians.

    Parameters
    ----------
    value : int, float or str
        A number is in radians (as the generator's loader, ``generator/description.py``, reads
        it); a string is an exact multiple of pi such as ``"pi"``, ``"-pi/2"`` or ``"3*pi/4"``.

    Returns
    -------
    float
        The angle in radians.

    Raises
    ------
    ValueError
        For any other string. Nothing is ``eval``-ed: the grammar is ``[-][n*]pi[/m]``.
    """
    if isinstance(value, bool):
        raise ValueError(f"not an angle: {value!r}")
    if isinstance(value, (int, float)):
        return float(value)
    match = _PI_MULTIPLE.match(value)
    if match is None:
        raise ValueError(f"angle {value!r}: expected a number (rad) or [-][n*]pi[/m]")
    angle = math.pi * float(match["num"] or 1.0) / float(match["den"] or 1.0)
    return -angle if match["sign"] == "-" else angle


def _rot_x(t):
    c, s = math.cos(t), math.sin(t)
    return np.array([[1.0, 0.0, 0.0], [0.0, c, -s], [0.0, s, c]])


def _rot_z(t):
    c, s = math.cos(t), math.sin(t)
    return np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])


def _homogeneous(rotation=None, translation=(0.0, 0.0, 0.0)):
    t = np.eye(4)
    if rotation is not None:
        t[:3, :3] = rotation
    t[:3, 3] = translation
    return t


def _snap(matrix, tol=1e-12):
    """Round entries within ``tol`` of 0 or +-1 to exactly that value.

    The KR16 and PUMA frames at q = 0 are axis-aligned; snapping removes the 6e-17 left by
    cos(pi/2), which would otherwise show up as noise such as ``XY = 1.2e-17``.
    """
    m = np.array(matrix, dtype=float)
    for target in (0.0, 1.0, -1.0):
        m[np.abs(m - target) < tol] = target
    return m


def dh_transform(convention, a, alpha, d, theta):
    """Transform from DH frame ``j-1`` to frame ``j``.

    Parameters
    ----------
    convention : {"standard", "modified"}
        ``standard``: ``Rz(theta) Tz(d) Tx(a) Rx(alpha)``; ``modified`` (Khalil-Kleinfinger /
        Craig): ``Rx(alpha) Tx(a) Rz(theta) Tz(d)``, the row holding ``alpha_(j-1)``, ``a_(j-1)``.
    a, d : float
        Lengths in metres.
    alpha, theta : float
        Angles in radians (``theta`` already includes the joint value).

    Returns
    -------
    ndarray, shape (4, 4)
    """
    if convention == "standard":
        return (_homogeneous(_rot_z(theta)) @ _homogeneous(translation=(0, 0, d))
                @ _homogeneous(translation=(a, 0, 0)) @ _homogeneous(_rot_x(alpha)))
    if convention == "modified":
        return (_homogeneous(_rot_x(alpha)) @ _homogeneous(translation=(a, 0, 0))
                @ _homogeneous(_rot_z(theta)) @ _homogeneous(translation=(0, 0, d)))
    raise ValueError(f"unknown convention {convention!r}")


def load_description(path):
    """Read a description file (TOML)."""
    with open(path, "rb") as handle:
        return tomllib.load(handle)


def zero_pose_frames(description):
    """Poses of DH frames 0..n in frame 0 at ``q = 0``.

    Frame 0 is the robot's own base frame. The description's ``[base]`` pose (where the robot is
    mounted in the world) is deliberately ignored: the bodies are attached to the robot, so the
    mounting pose changes nothing in the link-frame parameters.

    Parameters
    ----------
    description : dict
        A parsed description file.

    Returns
    -------
    list of ndarray, shape (4, 4)
        ``frames[j]`` is ``^0T_j``; ``frames[0]`` is the identity.
    """
    frames = [np.eye(4)]
    for joint in description["joints"]:
        if joint.get("type", "revolute") != "revolute":
            raise ValueError("only revolute joints are expected in these descriptions")
        step = dh_transform(description["convention"], float(joint["a"]),
                            parse_angle(joint["alpha"]), float(joint["d"]),
                            parse_angle(joint["theta"]))
        frames.append(_snap(frames[-1] @ step))
    return frames


def joint_axes(description, frames):
    """Each joint axis at ``q = 0`` as (point, unit direction) in frame 0.

    In standard DH joint ``j`` turns about ``z_(j-1)``, in modified DH about ``z_j``.
    """
    offset = 0 if description["convention"] == "standard" else 1
    return [(frames[j + offset][:3, 3], frames[j + offset][:3, 2])
            for j in range(len(description["joints"]))]


def tool_transform(description):
    """Frame ``n`` to tool transform from ``[tool]`` (xyz in m, rpy in degrees, URDF order)."""
    tool = description.get("tool", {})
    roll, pitch, yaw = (math.radians(v) for v in tool.get("rpy_deg", (0.0, 0.0, 0.0)))
    ry = np.array([[math.cos(pitch), 0, math.sin(pitch)], [0, 1, 0],
                   [-math.sin(pitch), 0, math.cos(pitch)]])
    return _snap(_homogeneous(_rot_z(yaw) @ ry @ _rot_x(roll), tool.get("xyz", (0.0, 0.0, 0.0))))


# --------------------------------------------------------------------------------------------
# Rigid bodies
# --------------------------------------------------------------------------------------------

AXES = {"x": 0, "y": 1, "z": 2}
ALUMINIUM = 2700.0   # kg/m^3, cast aluminium alloy (AlSi7Mg class) for the structural castings
STEEL = 7850.0       # kg/m^3, machined steel (mounting flange, output shaft)


@dataclass(frozen=True)
class Solid:
    """Mass properties of a rigid body in frame 0.

    Attributes
    ----------
    mass : float
        kg.
    com : ndarray, shape (3,)
        Centre of mass in frame 0 (m).
    inertia : ndarray, shape (3, 3)
        Inertia tensor about the centre of mass, frame-0 axes (kg m^2).
    """

    mass: float
    com: np.ndarray
    inertia: np.ndarray

    def scaled(self, factor):
        """The same shape with ``factor`` times the density."""
        return Solid(self.mass * factor, self.com, self.inertia * factor)


def _shift(mass, offset):
    """Parallel-axis term ``m (|r|^2 E - r r^T)``."""
    r = np.asarray(offset, dtype=float)
    return mass * (r @ r * np.eye(3) - np.outer(r, r))


def combine(solids):
    """Mass properties of several solids taken as one rigid body."""
    mass = sum(s.mass for s in solids)
    com = sum(s.mass * s.com for s in solids) / mass
    inertia = sum(s.inertia + _shift(s.mass, s.com - com) for s in solids)
    return Solid(mass, com, inertia)


def box(size, center, density=None, mass=None):
    """Solid box, edges along the frame-0 axes.

    Parameters
    ----------
    size : sequence of 3 float
        Edge lengths along x, y, z (m).
    center : sequence of 3 float
        Centre in frame 0 (m).
    density, mass : float
        Give exactly one.
    """
    a, b, c = size
    if mass is None:
        mass = density * a * b * c
    inertia = mass / 12.0 * np.diag([b * b + c * c, a * a + c * c, a * a + b * b])
    return Solid(mass, np.asarray(center, dtype=float), inertia)


def hollow_box(size, wall, center, density):
    """Closed thin-walled box (a casting): the outer box less the inner one."""
    outer = box(size, center, density)
    inner = box([s - 2.0 * wall for s in size], center, density)
    return Solid(outer.mass - inner.mass, outer.com, outer.inertia - inner.inertia)


def cylinder(axis, radius, length, center, density=None, mass=None, inner_radius=0.0):
    """Solid or hollow cylinder with its axis along a frame-0 axis.

    Parameters
    ----------
    axis : {"x", "y", "z"}
    radius, inner_radius : float
        Outer and bore radius (m); ``inner_radius = 0`` for a solid cylinder.
    length : float
        m.
    center : sequence of 3 float
        Centre in frame 0 (m).
    density, mass : float
        Give exactly one.
    """
    r2 = radius * radius + inner_radius * inner_radius
    if mass is None:
        mass = density * math.pi * (radius * radius - inner_radius * inner_radius) * length
    transverse = mass / 12.0 * (3.0 * r2 + length * length)
    moments = [transverse] * 3
    moments[AXES[axis]] = mass / 2.0 * r2
    return Solid(mass, np.asarray(center, dtype=float), np.diag(moments))


@dataclass(frozen=True)
class Part:
    """One solid of the estimate.

    Attributes
    ----------
    name : str
    link : int
        0 for the fixed foot, ``j`` for moving link ``j``.
    solid : Solid
    scaled : bool
        True for castings, whose density is scaled to reach the catalogue mass (it stands for
        ribs, bosses, covers, bearings, cabling and fasteners that the simple solids leave out);
        False for motors, gear units and steel parts, whose mass is taken as given.
    """

    name: str
    link: int
    solid: Solid
    scaled: bool


# --------------------------------------------------------------------------------------------
# KR16 geometry and parts
# --------------------------------------------------------------------------------------------

@dataclass(frozen=True)
class Kr16Variant:
    """Dimensions of one KR16 variant (m, kg), in frame 0 at ``q = 0``.

    The kinematic lengths repeat the description files; :func:`check_geometry` asserts that the
    joint axes of every description file pass where these numbers put them.
    """

    title: str
    total_mass: float          # catalogue mass, fixed foot included
    shoulder_height: float     # A2 axis above the floor (d1)
    shoulder_offset: float     # A2 axis in front of A1 (a1)
    upper_arm: float           # A2 to A3 (a2)
    elbow_rise: float          # A4 axis above the A3 axis at q = 0
    forearm: float             # A3 axis to the wrist point, along A4
    wrist_to_flange: float     # wrist point to the flange face, along A6
    tube_radius: float         # forearm tube, outer radius
    wrist_radius: float        # wrist body (A5 housing), outer radius
    bore_radius: float         # bore through the wrist (hollow wrist: the torch cable)
    flange_radius: float

    # Derived points of the zero pose.
    @property
    def x_shoulder(self):
        return self.shoulder_offset

    @property
    def x_elbow(self):
        return self.shoulder_offset + self.upper_arm

    @property
    def z_forearm(self):
        return self.shoulder_height + self.elbow_rise

    @property
    def x_wrist(self):
        return self.x_elbow + self.forearm

    @property
    def x_flange(self):
        return self.x_wrist + self.wrist_to_flange


KR16_2 = Kr16Variant(
    title="KUKA KR 16-2", total_mass=235.0,
    shoulder_height=0.675, shoulder_offset=0.26, upper_arm=0.68,
    elbow_rise=-0.035, forearm=0.67, wrist_to_flange=0.158,
    tube_radius=0.075, wrist_radius=0.06, bore_radius=0.02, flange_radius=0.04,
)

# Hollow-wrist arc-welding variant: the wrist carries the torch cable through a ~60 mm bore, so
# forearm tube and wrist are larger; its forearm sits 0.17 m above the elbow axis (ARTE geometry).
KR16_ARC_HW = Kr16Variant(
    title="KUKA KR 16 arc HW", total_mass=245.0,
    shoulder_height=0.675, shoulder_offset=0.26, upper_arm=0.68,
    elbow_rise=0.17, forearm=0.675, wrist_to_flange=0.2,
    tube_radius=0.095, wrist_radius=0.075, bore_radius=0.03, flange_radius=0.05,
)

#: Which variant each description file describes.
KR16_FILES = {"kr16.toml": KR16_2, "kr16_mdh.toml": KR16_2, "kr16_arc_hw.toml": KR16_ARC_HW}

#: Side of the single-sided link arm (-1: -y; the A2 and A3 motors sit on the other side). A
#: guess: mirroring it only flips the sign of the first moment and of the two products of
#: inertia that involve the link-frame axis lying along world y, never a mass or a moment.
SIDE = -1.0

# Drive masses (kg): servo motors with brake of the 1.5-2.5 kW class for A1-A3 and the
# 0.4-0.8 kW class for A4-A6; gear units: cycloidal/RV reducers for A1-A3, smaller reducers and
# a harmonic drive in the wrist.
MOTOR_MAIN, MOTOR_WRIST = 7.5, 3.0
GEAR_A1, GEAR_A2, GEAR_A3, GEAR_A4, GEAR_A5, GEAR_A6 = 11.0, 8.0, 6.0, 3.0, 1.2, 1.2
WRIST_SHAFTS = 1.5   # A5/A6 drive shafts running inside the forearm tube
A1_BEARING = 4.0     # steel slewing ring between foot and column
# Internal cable harness (motor and encoder cables, energy supply), lumped per link.
HARNESS = {1: 3.0, 2: 2.0, 3: 2.0}
WALL = 0.015         # m, wall of the main castings (column, link arm, arm housing)
THIN_WALL = 0.010    # m, wall of the smaller castings (forearm tube, wrist fork, wrist housing)


def kr16_parts(v: Kr16Variant):
    """The solids of one KR16 variant, in frame 0 at ``q = 0``.

    Parameters
    ----------
    v : Kr16Variant

    Returns
    -------
    list of Part
        Unscaled: castings at the density of cast aluminium.
    """
    xs, xe, xw, xf = v.x_shoulder, v.x_elbow, v.x_wrist, v.x_flange
    zs, zf = v.shoulder_height, v.z_forearm
    y_arm = SIDE * 0.25            # plane of the link arm, beside the column and the A2 gear
    y_gear = SIDE * 0.17           # A2 and A3 gear units, between column / arm housing and link arm
    parts = []

    def add(name, link, solid, scaled):
        parts.append(Part(name, link, solid, scaled))

    # Link 0, the fixed foot: base plate and pedestal. Not part of any moving link.
    add("foot plate", 0, box((0.50, 0.50, 0.035), (0, 0, 0.0175), ALUMINIUM), True)
    add("foot pedestal", 0, cylinder("z", 0.20, 0.185, (0, 0, 0.1275), ALUMINIUM,
                                     inner_radius=0.18), True)

    # Link 1, the rotating column: turntable ring, deck, the shoulder housing up to just above
    # A2, the A2 gear boss; the A1 and A2 motors and gear units ride on it.
    add("turntable", 1, cylinder("z", 0.20, 0.12, (0, 0, 0.28), ALUMINIUM,
                                 inner_radius=0.175), True)
    add("column deck", 1, cylinder("z", 0.20, 0.025, (0, 0, 0.3525), ALUMINIUM), True)
    top = zs + 0.105
    add("column housing", 1, hollow_box((0.42, 0.26, top - 0.365), WALL,
                                        (0.13, 0, (top + 0.365) / 2), ALUMINIUM), True)
    add("A2 gear boss", 1, cylinder("y", 0.13, 0.08, (xs, y_gear, zs), ALUMINIUM,
                                    inner_radius=0.10), True)
    add("A1 gear unit", 1, cylinder("z", 0.13, 0.10, (0, 0, 0.28), mass=GEAR_A1), False)
    add("A1 bearing", 1, cylinder("z", 0.21, 0.03, (0, 0, 0.235), mass=A1_BEARING,
                                  inner_radius=0.17), False)
    add("A1 motor", 1, cylinder("z", 0.055, 0.24, (-0.15, 0, 0.50), mass=MOTOR_MAIN), False)
    add("A2 gear unit", 1, cylinder("y", 0.10, 0.08, (xs, y_gear, zs), mass=GEAR_A2), False)
    add("A2 motor", 1, cylinder("y", 0.055, 0.22, (xs, -SIDE * 0.24, zs), mass=MOTOR_MAIN),
        False)
    add("harness 1", 1, box((0.08, 0.08, 0.40), (-0.12, SIDE * 0.10, 0.50), mass=HARNESS[1]),
        False)

    # Link 2, the link arm (A2 to A3): box beam with a hub at each end.
    add("link arm beam", 2, hollow_box((v.upper_arm, 0.10, 0.20), WALL,
                                       ((xs + xe) / 2, y_arm, zs), ALUMINIUM), True)
    add("shoulder hub", 2, cylinder("y", 0.12, 0.10, (xs, y_arm, zs), ALUMINIUM,
                                    inner_radius=0.09), True)
    add("elbow hub", 2, cylinder("y", 0.10, 0.10, (xe, y_arm, zs), ALUMINIUM,
                                 inner_radius=0.075), True)
    add("harness 2", 2, box((v.upper_arm, 0.05, 0.05), ((xs + xe) / 2, y_arm, zs + 0.125),
                            mass=HARNESS[2]), False)

    # Link 3, the arm housing at the elbow: it spans the A3 axis and the A4 bearing (so it grows
    # with the elbow rise), carries the A3 motor and gear and, behind the elbow, the three wrist
    # motors, which partly counterbalance the forearm.
    z_low, z_high = min(zs, zf) - 0.09, max(zs, zf) + 0.09
    add("arm housing", 3, hollow_box((0.38, 0.22, z_high - z_low), WALL,
                                     (xe - 0.03, 0, (z_low + z_high) / 2), ALUMINIUM), True)
    add("A3 gear unit", 3, cylinder("y", 0.09, 0.07, (xe, y_gear, zs), mass=GEAR_A3),
        False)
    add("A3 motor", 3, cylinder("y", 0.05, 0.20, (xe - 0.10, -SIDE * 0.21, zs),
                                mass=MOTOR_MAIN), False)
    for name, y, dz in (("A4 motor", 0.0, 0.05), ("A5 motor", SIDE * 0.05, -0.04),
                        ("A6 motor", -SIDE * 0.05, -0.04)):
        add(name, 3, cylinder("x", 0.04, 0.16, (xe - 0.30, y, zf + dz), mass=MOTOR_WRIST),
            False)
    add("A4 gear unit", 3, cylinder("x", 0.08, 0.06, (xe + 0.13, 0, zf), mass=GEAR_A4), False)
    add("harness 3", 3, box((0.30, 0.16, 0.05), (xe - 0.10, 0, z_high + 0.025),
                            mass=HARNESS[3]), False)

    # Link 4, the forearm turning about A4: tube from the arm housing to the wrist fork.
    x0, x1 = xe + 0.16, xw - 0.09
    add("forearm tube", 4, cylinder("x", v.tube_radius, x1 - x0, ((x0 + x1) / 2, 0, zf),
                                    ALUMINIUM, inner_radius=v.tube_radius - THIN_WALL), True)
    fork = (0.14, 2 * (v.wrist_radius + 0.03), 2 * (v.wrist_radius + 0.02))
    add("wrist fork", 4, hollow_box(fork, THIN_WALL, (xw - 0.02, 0, zf), ALUMINIUM), True)
    add("A5 gear unit", 4, cylinder("y", 0.045, 0.04, (xw, SIDE * (v.wrist_radius + 0.01), zf),
                                    mass=GEAR_A5), False)
    add("A5/A6 drive shafts", 4, cylinder("x", 0.02, x1 - x0, ((x0 + x1) / 2, 0, zf),
                                          mass=WRIST_SHAFTS), False)

    # Link 5, the wrist body turning about A5: the A5 hub and the nose towards the flange.
    add("wrist body", 5, cylinder("y", v.wrist_radius, 2 * v.wrist_radius, (xw, 0, zf),
                                  ALUMINIUM, inner_radius=v.wrist_radius - 1.5 * THIN_WALL), True)
    n0, n1 = xw + 0.04, xf - 0.025
    add("wrist nose", 5, cylinder("x", v.wrist_radius, n1 - n0, ((n0 + n1) / 2, 0, zf),
                                  ALUMINIUM, inner_radius=v.wrist_radius - 1.5 * THIN_WALL), True)
    add("A6 gear unit", 5, cylinder("x", v.wrist_radius - 0.01, 0.03, (xf - 0.04, 0, zf),
                                    mass=GEAR_A6, inner_radius=v.bore_radius), False)

    # Link 6, the steel mounting flange and the A6 output shaft.
    add("mounting flange", 6, cylinder("x", v.flange_radius, 0.015, (xf - 0.0075, 0, zf), STEEL,
                                       inner_radius=v.bore_radius * 0.8), False)
    add("A6 output shaft", 6, cylinder("x", v.bore_radius + 0.015, 0.04, (xf - 0.035, 0, zf),
                                       STEEL, inner_radius=v.bore_radius * 0.8), False)
    return parts


def scale_castings(parts, total_mass):
    """Scale the casting densities so that all parts weigh ``total_mass``.

    Returns
    -------
    parts : list of Part
        The scaled parts.
    factor : float
        The common density factor. Asserted to stay between 0.8 and 1.4: far outside, the
        solids would not be a plausible model of the robot and should be revised instead.
    """
    fixed = sum(p.solid.mass for p in parts if not p.scaled)
    castings = sum(p.solid.mass for p in parts if p.scaled)
    factor = (total_mass - fixed) / castings
    assert 0.8 <= factor <= 1.4, f"casting scale factor {factor:.3f} implausible"
    scaled = [Part(p.name, p.link, p.solid.scaled(factor), True) if p.scaled else p
              for p in parts]
    return scaled, factor


def link_bodies(parts, n_links=6):
    """One combined Solid per moving link 1..n (index 0 of the result is the fixed foot)."""
    return [combine([p.solid for p in parts if p.link == j]) for j in range(n_links + 1)]


def check_geometry(variant, description, frames):
    """Assert that the description's joint axes and flange are where the variant's solids are.

    This ties the hand-placed solids to the DH rows of the file: a description whose zero pose
    differed from the variant (a sign, a length, a different offset) would fail here.
    """
    v = variant
    expected = [
        ((0, 0, 0), (0, 0, 1)),
        ((v.x_shoulder, 0, v.shoulder_height), (0, 1, 0)),
        ((v.x_elbow, 0, v.shoulder_height), (0, 1, 0)),
        ((v.x_elbow, 0, v.z_forearm), (1, 0, 0)),
        ((v.x_wrist, 0, v.z_forearm), (0, 1, 0)),
        ((v.x_wrist, 0, v.z_forearm), (1, 0, 0)),
    ]
    actual = joint_axes(description, frames)
    for j, ((point, direction), (p, u)) in enumerate(zip(expected, actual)):
        direction = np.asarray(direction, float)
        assert np.linalg.norm(np.cross(direction, u)) < 1e-9, f"axis {j + 1} direction"
        off = np.asarray(point, float) - p
        assert np.linalg.norm(off - (off @ u) * u) < 1e-9, f"axis {j + 1} position"
    flange = frames[-1] @ tool_transform(description)
    assert np.allclose(flange[:3, 3], (v.x_flange, 0, v.z_forearm), atol=1e-9), "flange position"
    assert np.allclose(flange[:3, 2], (1, 0, 0), atol=1e-9), "flange z must point along +x"


# --------------------------------------------------------------------------------------------
# Drives: gear ratio, rotor inertia, friction
# --------------------------------------------------------------------------------------------

@dataclass(frozen=True)
class Drive:
    """Motor-side data of one axis class (estimates).

    Attributes
    ----------
    motor_speed_rpm : float
        Maximum motor speed; the gear ratio is this over the axis' maximum speed.
    rotor_inertia : float
        Motor rotor (with brake and reducer input stage), kg m^2, motor side.
    coulomb : float
        Coulomb friction at the motor shaft (motor, brake, seals, reducer drag), N m.
    viscous : float
        Viscous friction at the motor shaft, N m s/rad.
    """

    motor_speed_rpm: float
    rotor_inertia: float
    coulomb: float
    viscous: float


MAIN_AXIS = Drive(motor_speed_rpm=4000.0, rotor_inertia=3.0e-4, coulomb=0.15, viscous=2.5e-4)
WRIST_AXIS = Drive(motor_speed_rpm=5000.0, rotor_inertia=1.0e-4, coulomb=0.05, viscous=1.2e-4)
DRIVES = (MAIN_AXIS,) * 3 + (WRIST_AXIS,) * 3


def drive_parameters(drive, max_speed_deg_s):
    """Joint-side drive parameters, referred through the gear as Corke's toolbox does.

    Parameters
    ----------
    drive : Drive
    max_speed_deg_s : float
        Axis speed limit from the description.

    Returns
    -------
    dict
        ``gear_ratio`` N = motor speed / axis speed, rounded to an integer; ``Ia = N^2 J``;
        ``Fc = N Tc_motor``; ``Fv = N^2 B_motor``.
    """
    axis_rpm = max_speed_deg_s / 6.0
    n = float(round(drive.motor_speed_rpm / axis_rpm))
    return {"Ia": n * n * drive.rotor_inertia, "gear_ratio": n,
            "Fc": n * drive.coulomb, "Fv": n * n * drive.viscous}


# --------------------------------------------------------------------------------------------
# Standard parameters and their checks
# --------------------------------------------------------------------------------------------

def standard_parameters(body, frame):
    """Khalil-Dombre standard parameters of ``body`` in the link frame ``frame``.

    Parameters
    ----------
    body : Solid
        In frame 0.
    frame : ndarray, shape (4, 4)
        ``^0T_j`` at ``q = 0``.

    Returns
    -------
    dict
        ``XX .. ZZ`` (tensor about the frame origin, frame axes; ``XY`` is the tensor entry,
        ``-sum m x y``), ``MX .. MZ`` and ``M``.
    """
    rotation, origin = frame[:3, :3], frame[:3, 3]
    com = rotation.T @ (body.com - origin)
    inertia = rotation.T @ body.inertia @ rotation + _shift(body.mass, com)
    first = body.mass * com
    return {"XX": inertia[0, 0], "XY": inertia[0, 1], "XZ": inertia[0, 2],
            "YY": inertia[1, 1], "YZ": inertia[1, 2], "ZZ": inertia[2, 2],
            "MX": first[0], "MY": first[1], "MZ": first[2], "M": body.mass}


def inertia_about_com(params):
    """Recover the inertia tensor about the COM (link-frame axes) from standard parameters."""
    p = params
    about_origin = np.array([[p["XX"], p["XY"], p["XZ"]],
                             [p["XY"], p["YY"], p["YZ"]],
                             [p["XZ"], p["YZ"], p["ZZ"]]])
    com = np.array([p["MX"], p["MY"], p["MZ"]]) / p["M"]
    return about_origin - _shift(p["M"], com)


def consistency_problems(params, name=""):
    """Physical-consistency problems of one link, as messages (empty list: consistent).

    Checks: ``M > 0``; the inertia about the COM positive definite; each principal moment at most
    the sum of the other two (triangle inequality); ``Ia``, ``Fc`` (or ``Fc_pos``, ``Fc_neg``),
    ``Fv`` not negative.
    """
    problems = []
    if not params["M"] > 0:
        return [f"{name}: mass {params['M']} not positive"]
    moments = np.linalg.eigvalsh(inertia_about_com(params))
    if not moments.min() > 0:
        problems.append(f"{name}: inertia about the COM not positive definite {moments}")
    for k in range(3):
        if moments[k] > moments.sum() - moments[k]:
            problems.append(f"{name}: principal moment {moments[k]:.6g} exceeds the sum of the "
                            f"other two (triangle inequality)")
    for key in ("Ia", "Fc", "Fc_pos", "Fc_neg", "Fv"):
        if key in params and params[key] < 0:
            problems.append(f"{name}: {key} negative")
    return problems


# --------------------------------------------------------------------------------------------
# TOML output
# --------------------------------------------------------------------------------------------

def format_number(value, exact=False):
    """Deterministic TOML float with :data:`SIGNIFICANT_DIGITS` significant digits, or with
    ``exact`` 15 (published values kept at full precision: 15 digits hold every digit of a
    product of published decimals, without the last bits of the product's rounding, so
    17.4 * 0.006 is written 0.1044, not 0.10439999999999999)."""
    if abs(value) < 1e-12:
        return "0.0"
    text = f"{value:.{EXACT_DIGITS if exact else SIGNIFICANT_DIGITS}g}"
    if not any(c in text for c in ".eEn"):
        text += ".0"          # keep it a TOML float, not an integer
    return text


def rounded(params, exact=False):
    """The parameters as they will be read back from the written text."""
    return {key: float(format_number(value, exact)) for key, value in params.items()}


def links_block(links, comment, exact=False):
    """Text of the ``[[links]]`` section, the marker line first.

    Parameters
    ----------
    links : list of dict
        One dict per link with every key of :data:`FIELDS`, or with ``Fc_pos`` and ``Fc_neg``
        (:data:`COULOMB_PER_DIRECTION`) in place of ``Fc``.
    comment : str
        Lines (without ``#``) to put under the marker.
    """
    lines = [MARKER]
    lines += [f"# {line}".rstrip() for line in comment.splitlines()]
    for j, link in enumerate(links, start=1):
        lines += ["", "[[links]]", f'name = "link{j}"']
        for key, note in FIELDS:
            fields = COULOMB_PER_DIRECTION if key == "Fc" and "Fc_pos" in link else ((key, note),)
            for name, comment in fields:
                entry = f"{name} = {format_number(link[name], exact)}"
                lines.append(f"{entry:<23} # {comment}" if comment else entry)
    return "\n".join(lines) + "\n"


def write_block(path, block):
    """Replace everything from :data:`MARKER` to the end of ``path`` with ``block``."""
    text = Path(path).read_text(encoding="utf-8")
    index = text.find(MARKER)
    head = text if index < 0 else text[:index]
    Path(path).write_text(head.rstrip("\n") + "\n\n" + block, encoding="utf-8")


# --------------------------------------------------------------------------------------------
# KR16: putting it together
# --------------------------------------------------------------------------------------------

KR16_COMMENT = """\
ESTIMATES, not KUKA data (KUKA publishes no link masses or inertias): simple solids, scaled to
{total:g} kg in all (fixed foot {foot:.1f} kg included); see docs/dynamic-parameters.md.
Regenerate with `python tools/estimate_dynamics.py --write`; replace with a parameter file or
identification."""


def kr16_links(filename):
    """Estimated parameters of the six links of one KR16 description file.

    Parameters
    ----------
    filename : str
        A key of :data:`KR16_FILES`.

    Returns
    -------
    links : list of dict
        Rounded as written; each checked for physical consistency (asserted).
    info : dict
        ``factor`` (casting scale), ``foot`` mass, ``parts`` (scaled) for the report.
    """
    variant = KR16_FILES[filename]
    description = load_description(DESCRIPTIONS / filename)
    frames = zero_pose_frames(description)
    check_geometry(variant, description, frames)

    parts, factor = scale_castings(kr16_parts(variant), variant.total_mass)
    bodies = link_bodies(parts)
    assert abs(sum(b.mass for b in bodies) - variant.total_mass) < 1e-9

    links = []
    for j, joint in enumerate(description["joints"], start=1):
        body = bodies[j]
        moments = np.linalg.eigvalsh(body.inertia)
        assert body.mass > 0 and moments.min() > 0 and 2 * moments.max() <= moments.sum()
        params = standard_parameters(body, frames[j])
        params.update(drive_parameters(DRIVES[j - 1], joint["max_speed_deg_s"]))
        params = rounded(params)
        problems = consistency_problems(params, f"{filename} link{j}")
        assert not problems, problems
        links.append(params)
    return links, {"factor": factor, "foot": bodies[0].mass, "parts": parts, "bodies": bodies}


def kr16_block(filename):
    links, info = kr16_links(filename)
    total = KR16_FILES[filename].total_mass
    return links_block(links, KR16_COMMENT.format(total=total, foot=info["foot"]))


def report(out=sys.stderr):
    """Print the mass budget of each variant (parts, links, scale factor)."""
    for filename in ("kr16.toml", "kr16_arc_hw.toml"):
        variant = KR16_FILES[filename]
        links, info = kr16_links(filename)
        print(f"{variant.title}: casting scale factor {info['factor']:.4f}", file=out)
        for part in info["parts"]:
            print(f"  link{part.link} {part.name:<20} {part.solid.mass:8.2f} kg"
                  f"{'  (casting, scaled)' if part.scaled else ''}", file=out)
        for j, body in enumerate(info["bodies"]):
            label = "foot (fixed)" if j == 0 else f"link{j}"
            print(f"  {label:<14} {body.mass:8.2f} kg  COM {np.round(body.com, 4)}", file=out)
        print(f"  total          {sum(b.mass for b in info['bodies']):8.2f} kg", file=out)
        for j, link in enumerate(links, start=1):
            print(f"  link{j}: N = {link['gear_ratio']:g}, Ia = {link['Ia']:.4g}, "
                  f"Fc = {link['Fc']:.4g}, Fv = {link['Fv']:.4g}", file=out)


# --------------------------------------------------------------------------------------------
# PUMA 560 (Corke)
# --------------------------------------------------------------------------------------------

#: Peter Corke's PUMA 560 link parameters, copied verbatim from the Robotics Toolbox for Python,
#: roboticstoolbox-python 1.5.0 (PyPI), roboticstoolbox/models/DH/Puma560.py, which cites
#: Corke and Armstrong-Helouvry, "A search for consensus among model parameters reported for the
#: PUMA 560 robot", ICRA 1994. Units SI. ``I`` is about the COM, axes parallel to the link
#: frame, in the toolbox's order [Ixx, Iyy, Izz, Ixy, Iyz, Ixz] (Link.I setter places Ixy, Iyz,
#: Ixz directly as the tensor's off-diagonal entries, so they are tensor entries like Khalil's
#: XY, YZ, XZ; all are zero here). ``r`` is the COM in the link frame; ``Jm`` (kg m^2), ``B``
#: (N m s/rad) and ``Tc`` = [Tc+, Tc-] (N m) are referred to the motor; ``G`` is the gear ratio.
CORKE_PUMA560 = (
    dict(m=0.0, r=(0, 0, 0), I=(0, 0.35, 0, 0, 0, 0),
         Jm=200e-6, G=-62.6111, B=1.48e-3, Tc=(0.395, -0.435)),
    dict(m=17.4, r=(-0.3638, 0.006, 0.2275), I=(0.13, 0.524, 0.539, 0, 0, 0),
         Jm=200e-6, G=107.815, B=0.817e-3, Tc=(0.126, -0.071)),
    dict(m=4.8, r=(-0.0203, -0.0141, 0.070), I=(0.066, 0.086, 0.0125, 0, 0, 0),
         Jm=200e-6, G=-53.7063, B=1.38e-3, Tc=(0.132, -0.105)),
    dict(m=0.82, r=(0, 0.019, 0), I=(1.8e-3, 1.3e-3, 1.8e-3, 0, 0, 0),
         Jm=33e-6, G=76.0364, B=71.2e-6, Tc=(11.2e-3, -16.9e-3)),
    dict(m=0.34, r=(0, 0, 0), I=(0.3e-3, 0.4e-3, 0.3e-3, 0, 0, 0),
         Jm=33e-6, G=71.923, B=82.6e-6, Tc=(9.26e-3, -14.5e-3)),
    dict(m=0.09, r=(0, 0, 0.032), I=(0.15e-3, 0.15e-3, 0.04e-3, 0, 0, 0),
         Jm=33e-6, G=76.686, B=36.7e-6, Tc=(3.96e-3, -10.5e-3)),
)


def corke_to_standard(link):
    """Convert one of Corke's link records to the parameters written here.

    ``MX..MZ = m r``; tensor about the frame origin ``I_com + m (|r|^2 E - r r^T)`` (entry-wise,
    ``XY`` the tensor entry); ``Ia = Jm G^2``; ``gear_ratio = |G|``; ``Fv = B G^2``;
    ``Fc_pos = |G| Tc+`` and ``Fc_neg = -|G| Tc-``: roboticstoolbox's ``Link.friction`` adds
    ``Tc+`` for a positive and ``Tc-`` (negative) for a negative joint velocity, scaled by
    ``-|G|`` (the torque on the joint), the negative of the torque ``Fc_pos H(qd) -
    Fc_neg H(-qd)`` the drive supplies here.
    """
    ixx, iyy, izz, ixy, iyz, ixz = link["I"]
    com_inertia = np.array([[ixx, ixy, ixz], [ixy, iyy, iyz], [ixz, iyz, izz]], dtype=float)
    m, r, g = link["m"], np.asarray(link["r"], dtype=float), link["G"]
    inertia = com_inertia + _shift(m, r)
    return {"XX": inertia[0, 0], "XY": inertia[0, 1], "XZ": inertia[0, 2],
            "YY": inertia[1, 1], "YZ": inertia[1, 2], "ZZ": inertia[2, 2],
            "MX": m * r[0], "MY": m * r[1], "MZ": m * r[2], "M": m,
            "Ia": link["Jm"] * g * g, "gear_ratio": abs(g),
            "Fc_pos": abs(g) * link["Tc"][0], "Fc_neg": -abs(g) * link["Tc"][1],
            "Fv": link["B"] * g * g}


# Corke's set is not a physically consistent set of rigid bodies: link1 has m = 0 with
# I = diag(0, 0.35, 0) (a massless link with inertia), and link3 has Iyy = 0.086 > Ixx + Izz =
# 0.0785 (triangle inequality). The description loader rejects both. Two completions make the
# set consistent WITHOUT changing any joint torque (the toolbox's rne, inertia, coriolis and
# gravload are reproduced exactly):
#
# * link1: its angular velocity is always qd1 along y1 (the joint-1 axis) and its frame origin
#   (0, 0, d1) lies on that axis, fixed in space. So only Iyy enters the dynamics; Ixx, Izz and a
#   mass placed at the origin enter nothing. We set Ixx = Izz = 0.35 and m = 1 kg at the origin.
# * links 2 and 3: a massless tensor delta (E - u u^T), u the joint-3 axis, has the same kinetic
#   energy on link 2 as on link 3, because omega3 = omega2 + qd3 u differ only along u. Moving
#   it from link 2 to link 3 (u = z2 in frame 2, u = -y3 in frame 3) changes nothing either:
#   link2 Ixx, Iyy -= delta; link3 Ixx, Izz += delta, with delta = 0.005 kg m^2 (0.00375 is the
#   least that satisfies link3's triangle inequality).
PUMA_LINK1_MASS = 1.0            # kg, at the fixed frame-1 origin: enters no joint torque
PUMA_LINK1_TRANSVERSE = 0.35     # kg m^2, Ixx = Izz of link1: enter no joint torque
PUMA_DELTA_23 = 0.005            # kg m^2, moved from link2 to link3 about the joint-3 axis


def puma_consistent(corke=CORKE_PUMA560):
    """Corke's records with the two dynamics-neutral completions described above."""
    links = [dict(link) for link in corke]
    ixx, iyy, izz, ixy, iyz, ixz = links[0]["I"]
    links[0]["I"] = (PUMA_LINK1_TRANSVERSE, iyy, PUMA_LINK1_TRANSVERSE, ixy, iyz, ixz)
    links[0]["m"] = PUMA_LINK1_MASS
    delta = PUMA_DELTA_23
    ixx, iyy, izz, ixy, iyz, ixz = links[1]["I"]
    links[1]["I"] = (ixx - delta, iyy - delta, izz, ixy, iyz, ixz)
    ixx, iyy, izz, ixy, iyz, ixz = links[2]["I"]
    links[2]["I"] = (ixx + delta, iyy, izz + delta, ixy, iyz, ixz)
    return links


PUMA_COMMENT = """\
Peter Corke's PUMA 560 parameters (roboticstoolbox-python 1.5.0, models/DH/Puma560.py; Corke and
Armstrong-Helouvry 1994), converted by `python tools/estimate_dynamics.py --puma --write`, with
two completions that change no joint torque but make every link physically consistent:
link1 Ixx = Izz = 0.35 and m = 1 kg at its fixed origin; 0.005 kg m^2 moved from link2 (Ixx, Iyy)
to link3 (Ixx, Izz) about the joint-3 axis. Values to 15 significant digits, not rounded.
See [sources] and the script."""

PUMA_RAW_COMMENT = """\
Peter Corke's PUMA 560 parameters (roboticstoolbox-python 1.5.0, models/DH/Puma560.py; Corke and
Armstrong-Helouvry 1994), converted verbatim by `python tools/estimate_dynamics.py --puma --raw`.
NOT physically consistent: link1 (m = 0, I = diag(0, 0.35, 0)) and link3 (Iyy > Ixx + Izz)."""


def puma_links(raw=False):
    """Converted PUMA 560 parameters (at full precision) and their consistency problems.

    Parameters
    ----------
    raw : bool
        True: Corke's numbers verbatim (inconsistent links 1 and 3); False: with the
        dynamics-neutral completions of :func:`puma_consistent`.
    """
    records = CORKE_PUMA560 if raw else puma_consistent()
    # Full precision: the published values, not rounded to SIGNIFICANT_DIGITS.
    links = [rounded(corke_to_standard(link), exact=True) for link in records]
    problems = [msg for j, link in enumerate(links, start=1)
                for msg in consistency_problems(link, f"puma560 link{j}")]
    return links, problems


def puma_block(raw=False):
    links, problems = puma_links(raw)
    if raw:
        for msg in problems:   # verbatim on request: warn, do not fail
            print(f"warning: {msg}", file=sys.stderr)
    else:
        assert not problems, problems
    return links_block(links, PUMA_RAW_COMMENT if raw else PUMA_COMMENT, exact=True)


# --------------------------------------------------------------------------------------------

def main(argv=None):
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--write", action="store_true",
                        help="write the blocks into the description files")
    parser.add_argument("--puma", action="store_true",
                        help="the PUMA 560 (Corke) instead of the KR16 estimates")
    parser.add_argument("--raw", action="store_true",
                        help="with --puma: Corke's numbers verbatim, without the completions")
    parser.add_argument("--report", action="store_true",
                        help="print the KR16 mass budget to stderr")
    args = parser.parse_args(argv)

    if args.report:
        report()
    if args.puma:
        targets = {"puma560.toml": puma_block(args.raw)}
    else:
        targets = {name: kr16_block(name) for name in KR16_FILES}
    for name, block in targets.items():
        if args.write:
            write_block(DESCRIPTIONS / name, block)
            print(f"wrote {DESCRIPTIONS / name}", file=sys.stderr)
        else:
            print(f"### {name}\n{block}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
