"""Cross-checks of the numeric reference (kr16_models.reference) and the Pinocchio bridge.

Every property is checked on random states inside the joint limits (seeded) for the shipped
descriptions, plus two synthetic arms (one per DH convention) with prismatic joints, negative
axis signs, a tilted base, an offset tool and an oblique gravity, which exercise the branches the
KUKA descriptions do not.
"""

from __future__ import annotations

import math
import re
import tomllib
from pathlib import Path

import numpy as np
import pytest

from kr16_models.model import PARAMETER_NAMES, RobotModel
from kr16_models.reference import dynamics, kinematics

import pinocchio as pin  # noqa: E402  (a test dependency: CI installs it)
from kr16_models.interop.pinocchio import (  # noqa: E402  (needs pinocchio)
    TOOL_FRAME, build_pinocchio_model, pin_fkine, pin_jacob0, pin_jacobe, pin_link_frames)

# --------------------------------------------------------------------------------------------
# Tolerances and sizes, defined once
# --------------------------------------------------------------------------------------------

#: Exact algorithms against each other (FK, Jacobians, RNEA, CRBA, ABA): relative to
#: max(1, max |expected|), so absolute for poses and Jacobians (m, rad).
EXACT_TOL = 1e-12
#: Dynamics against Pinocchio (torques of hundreds of N m are summed over six links).
DYNAMICS_TOL = 1e-11
#: Central finite differences with step FD_STEP: truncation ~ h^2, round-off ~ eps / h.
FD_STEP = 1e-6
FD_TOL = 1e-8
#: The Christoffel-symbol Coriolis matrix is built from finite differences of M.
CORIOLIS_TOL = 1e-8
#: kr16.toml and kr16_mdh.toml print their parameters to 6 significant digits.
PRINTED_PARAMETERS_TOL = 1e-5
#: Energy balance along an RK4 simulation (5-point time derivative, step ENERGY_DT).
ENERGY_DT = 1e-3
ENERGY_TOL = 1e-7

N_STATES = 200
#: Fewer states where each one costs 2n inertia matrices (Christoffel symbols).
N_CHRISTOFFEL_STATES = 50
N_TRAJECTORIES = 20
SEED = 20240611

DESCRIPTIONS = Path(__file__).resolve().parents[1] / "generator" / "descriptions"
SHIPPED = ["kr16", "kr16_mdh", "kr16_arc_hw", "puma560"]
SYNTHETIC = ["synthetic_standard", "synthetic_modified"]


# --------------------------------------------------------------------------------------------
# Building RobotModel objects for the tests
# --------------------------------------------------------------------------------------------

_PI_MULTIPLE = re.compile(r"^\s*([+-]?)\s*(\d*\.?\d*)\s*\*?\s*pi\s*(?:/\s*(\d+\.?\d*))?\s*$")


def _angle(value):
    """A DH angle in radians: a number (rad) or a string like ``"-pi/2"``.

    As generator/description.py reads it (the kr16*.toml headers say "degrees unless a field name
    says otherwise", but every numeric DH angle there is 0, so both readings agree).
    """
    if isinstance(value, str):
        match = _PI_MULTIPLE.match(value)
        if not match:
            raise ValueError(f"not a multiple of pi: {value!r}")
        sign, factor, divisor = match.groups()
        result = (float(factor) if factor else 1.0) * math.pi / (float(divisor) if divisor else 1.0)
        return -result if sign == "-" else result
    return float(value)


def _pose(block):
    """4x4 pose from ``{"xyz": [...], "rpy_deg": [roll, pitch, yaw]}``, R = Rz Ry Rx."""
    roll, pitch, yaw = np.radians(block.get("rpy_deg", [0.0, 0.0, 0.0]))
    T = np.eye(4)
    T[:3, :3] = (pin.utils.rotate("z", yaw) @ pin.utils.rotate("y", pitch)
                 @ pin.utils.rotate("x", roll))
    T[:3, 3] = block.get("xyz", [0.0, 0.0, 0.0])
    return T


def _random_link(rng):
    """Physically consistent parameters: a mass, a centre of mass, a rotated inertia."""
    mass = rng.uniform(2.0, 60.0)
    com = rng.uniform(-0.3, 0.3, 3)
    principal = rng.uniform(0.05, 2.0, 3)           # sums of these satisfy the triangle rule
    inertia_com = np.diag([principal[1] + principal[2], principal[0] + principal[2],
                           principal[0] + principal[1]])
    rotation, _ = np.linalg.qr(rng.normal(size=(3, 3)))
    inertia_com = rotation @ inertia_com @ rotation.T
    inertia = inertia_com + mass * ((com @ com) * np.eye(3) - np.outer(com, com))
    values = [inertia[0, 0], inertia[0, 1], inertia[0, 2], inertia[1, 1], inertia[1, 2],
              inertia[2, 2], *(mass * com), mass, rng.uniform(0.0, 3.0),
              rng.uniform(0.0, 20.0), rng.uniform(0.0, 20.0), rng.uniform(0.0, 10.0)]
    link = dict(zip(PARAMETER_NAMES, map(float, values)))
    link["gear_ratio"] = 1.0
    return link


def _joint_metadata(joint):
    revolute = joint["type"] == "revolute"
    to_si = math.radians if revolute else (lambda x: x)
    unit = "deg" if revolute else "m"
    limits = None if joint.get("endless") else joint.get(f"range_{unit}")
    return {
        "name": joint["name"], "type": joint["type"], "a": float(joint["a"]),
        "alpha": _angle(joint["alpha"]),
        "d": float(joint["d"]),
        "theta": _angle(joint["theta"]), "sign": float(joint["sign"]),
        "q_min": None if limits is None else to_si(limits[0]),
        "q_max": None if limits is None else to_si(limits[1]),
        "max_speed": to_si(joint[f"max_speed_{unit}_s"]),
        "max_accel": to_si(joint[f"max_accel_{unit}_s2"]),
    }


def description_metadata(path, rng):
    """Map a TOML description to the metadata schema of ``RobotModel.from_metadata``.

    Returns the metadata and whether the dynamic parameters came from the file (``[[links]]``)
    or were drawn at random because the file has none yet.
    """
    with open(path, "rb") as stream:
        description = tomllib.load(stream)
    joints = [_joint_metadata(joint) for joint in description["joints"]]
    links = description.get("links")
    from_file = bool(links)
    if from_file:
        # One Fc is the Coulomb friction of both directions.
        links = [{**{name: float(link.get(name, link.get("Fc", 0.0)) if name.startswith("Fc")
                            else link.get(name, 0.0)) for name in PARAMETER_NAMES},
                  "gear_ratio": float(link.get("gear_ratio", 1.0))} for link in links]
    else:
        links = [_random_link(rng) for _ in joints]
    metadata = {
        "name": description["name"], "title": description.get("title", description["name"]),
        "convention": description["convention"], "joints": joints, "links": links,
        "base": _pose(description.get("base", {})).tolist(),
        "tool": _pose(description.get("tool", {})).tolist(),
        "gravity": description.get("gravity", [0.0, 0.0, -9.81]),
        "sources": description.get("sources", {}),
    }
    return metadata, from_file


def synthetic_metadata(convention, rng):
    """A made-up 6-axis arm with two prismatic joints, mixed signs and non-trivial poses."""
    types = ["revolute", "prismatic", "revolute", "revolute", "prismatic", "revolute"]
    joints = []
    for i, joint_type in enumerate(types):
        revolute = joint_type == "revolute"
        joints.append({
            "name": f"J{i + 1}", "type": joint_type, "a": rng.uniform(-0.5, 0.5),
            "alpha": rng.uniform(-np.pi, np.pi), "d": rng.uniform(-0.5, 0.5),
            "theta": rng.uniform(-np.pi, np.pi), "sign": float(rng.choice([-1.0, 1.0])),
            "q_min": -np.pi if revolute else -0.3, "q_max": np.pi if revolute else 0.3,
            "max_speed": 3.0 if revolute else 1.0, "max_accel": 10.0 if revolute else 3.0,
        })

    def random_pose():
        T = np.eye(4)
        T[:3, :3], _ = np.linalg.qr(rng.normal(size=(3, 3)))
        if np.linalg.det(T[:3, :3]) < 0:
            T[:3, 0] *= -1.0
        T[:3, 3] = rng.uniform(-0.5, 0.5, 3)
        return T.tolist()

    gravity = rng.normal(size=3)
    return {
        "name": f"synthetic_{convention}", "title": f"synthetic arm ({convention} DH)",
        "convention": convention, "joints": joints,
        "links": [_random_link(rng) for _ in joints],
        "base": random_pose(), "tool": random_pose(),
        "gravity": (9.81 * gravity / np.linalg.norm(gravity)).tolist(), "sources": {},
    }


def _name_seed(name):
    """A seed per arm that does not depend on PYTHONHASHSEED."""
    return SEED + sum(ord(c) * 31 ** i for i, c in enumerate(name)) % 100_000


def load_model(name):
    """(RobotModel, parameters_from_file) for a shipped description or a synthetic arm."""
    rng = np.random.default_rng(_name_seed(name))
    if name in SYNTHETIC:
        return RobotModel.from_metadata(synthetic_metadata(name.split("_")[1], rng)), False
    path = DESCRIPTIONS / f"{name}.toml"
    assert path.exists(), f"{path.name}: no such shipped description"
    metadata, from_file = description_metadata(path, rng)
    return RobotModel.from_metadata(metadata), from_file


def random_states(model, rng, count=N_STATES):
    """q, qd, qdd of shape (count, n): q within limits (endless: +-pi), rates within maxima."""
    low = np.where(np.isfinite(model.q_min), model.q_min, -np.pi)
    high = np.where(np.isfinite(model.q_max), model.q_max, np.pi)
    q = rng.uniform(low, high, (count, model.n))
    qd = rng.uniform(-1.0, 1.0, (count, model.n)) * model.qd_max
    qdd = rng.uniform(-1.0, 1.0, (count, model.n)) * model.qdd_max
    return q, qd, qdd


def assert_close(actual, expected, tol, what=""):
    """max |actual - expected| <= tol * max(1, max |expected|)."""
    actual, expected = np.asarray(actual), np.asarray(expected)
    scale = max(1.0, float(np.max(np.abs(expected))))
    error = float(np.max(np.abs(actual - expected)))
    assert error <= tol * scale, f"{what}: max error {error:.3e} > {tol:.1e} * {scale:.3g}"


class Case:
    """One arm under test: the RobotModel, its Pinocchio twin and seeded random states."""

    def __init__(self, name):
        self.name = name
        self.model, self.parameters_from_file = load_model(name)
        self.pin_model = build_pinocchio_model(self.model)
        self.pin_data = self.pin_model.createData()
        self.rng = np.random.default_rng(_name_seed(name) + 1)
        self.q, self.qd, self.qdd = random_states(self.model, self.rng)

    def states(self, count=N_STATES):
        return zip(self.q[:count], self.qd[:count], self.qdd[:count])


@pytest.fixture(scope="module", params=SHIPPED + SYNTHETIC)
def case(request):
    return Case(request.param)


@pytest.fixture(scope="module")
def kr16_pair():
    return Case("kr16"), Case("kr16_mdh")


# --------------------------------------------------------------------------------------------
# Kinematics
# --------------------------------------------------------------------------------------------

def test_dh_transform_conventions():
    a, alpha, d, theta = 0.3, 0.7, -0.2, 1.1
    standard = kinematics.dh_transform("standard", a, alpha, d, theta)
    modified = kinematics.dh_transform("modified", a, alpha, d, theta)
    c, s = np.cos(theta), np.sin(theta)
    assert_close(standard[:3, 3], [a * c, a * s, d], EXACT_TOL, "standard origin")
    assert_close(modified[:3, 3], [a, -d * np.sin(alpha), d * np.cos(alpha)], EXACT_TOL,
                 "modified origin")
    assert_close(standard[:3, 2], [s * np.sin(alpha), -c * np.sin(alpha), np.cos(alpha)],
                 EXACT_TOL, "standard z axis")
    with pytest.raises(ValueError, match="convention"):
        kinematics.dh_transform("craig", a, alpha, d, theta)


def test_fkine_matches_pinocchio(case):
    for q, _, _ in case.states():
        assert_close(kinematics.fkine(case.model, q), pin_fkine(case.pin_model, case.pin_data, q),
                     EXACT_TOL, "fkine")


def test_link_frames_match_pinocchio_and_fkine(case):
    model = case.model
    for q, _, _ in case.states():
        frames = kinematics.link_frames(model, q)
        assert frames.shape == (model.n, 4, 4)
        assert_close(frames, pin_link_frames(case.pin_model, case.pin_data, q), EXACT_TOL,
                     "link frames")
        assert_close(frames[-1] @ model.tool, kinematics.fkine(model, q), EXACT_TOL,
                     "last link frame @ tool")
        for i in range(1, model.n):
            row = kinematics.joint_transforms(model, q)[i]
            assert_close(frames[i], frames[i - 1] @ row, EXACT_TOL, "frame chain")


def test_kr16_standard_and_modified_describe_the_same_arm(kr16_pair):
    standard, modified = kr16_pair
    for q, _, _ in standard.states():
        assert_close(kinematics.fkine(standard.model, q), kinematics.fkine(modified.model, q),
                     EXACT_TOL, "tool pose")
        assert_close(kinematics.jacob0(standard.model, q), kinematics.jacob0(modified.model, q),
                     EXACT_TOL, "jacob0")
        # Joint axes: the same oriented line in the world (sign * z, and a common point).
        lines = []
        for arm in (standard.model, modified.model):
            frames = arm.base @ kinematics.base_frames(arm, q)
            axes, points = kinematics.joint_axes(arm, frames)
            lines.append((arm.sign[:, None] * axes, points))
        (axes_s, points_s), (axes_m, points_m) = lines
        assert_close(axes_s, axes_m, EXACT_TOL, "axis directions")
        assert_close(np.cross(points_s - points_m, axes_s), np.zeros_like(axes_s), EXACT_TOL,
                     "axis lines")


def test_kr16_standard_and_modified_dynamics_agree(kr16_pair):
    standard, modified = kr16_pair
    assert standard.parameters_from_file and modified.parameters_from_file, \
        "kr16.toml and kr16_mdh.toml both hold their [[links]]"
    for q, qd, qdd in standard.states():
        assert_close(dynamics.rne(modified.model, q, qd, qdd),
                     dynamics.rne(standard.model, q, qd, qdd), PRINTED_PARAMETERS_TOL,
                     "rne, kr16_mdh vs kr16")


def test_jacobians_match_pinocchio(case):
    for q, _, _ in case.states():
        assert_close(kinematics.jacob0(case.model, q),
                     pin_jacob0(case.pin_model, case.pin_data, q), EXACT_TOL, "jacob0")
        assert_close(kinematics.jacobe(case.model, q),
                     pin_jacobe(case.pin_model, case.pin_data, q), EXACT_TOL, "jacobe")


def _vee(skew):
    return 0.5 * np.array([skew[2, 1] - skew[1, 2], skew[0, 2] - skew[2, 0],
                           skew[1, 0] - skew[0, 1]])


def _fd_jacobian(model, q, frame):
    """Central differences: linear part from the tool position, angular from Rdot R^T."""
    T = kinematics.fkine(model, q)
    J = np.empty((6, model.n))
    for i in range(model.n):
        step = FD_STEP * np.eye(model.n)[i]
        T_plus, T_minus = kinematics.fkine(model, q + step), kinematics.fkine(model, q - step)
        T_dot = (T_plus - T_minus) / (2 * FD_STEP)
        J[:3, i] = T_dot[:3, 3]
        J[3:, i] = _vee(T_dot[:3, :3] @ T[:3, :3].T)
    if frame == "tool":
        R = T[:3, :3]
        J = np.vstack([R.T @ J[:3], R.T @ J[3:]])
    return J


def test_jacobians_match_finite_differences(case):
    for q, _, _ in case.states():
        assert_close(kinematics.jacob0(case.model, q), _fd_jacobian(case.model, q, "world"),
                     FD_TOL, "jacob0 vs finite differences")
        assert_close(kinematics.jacobe(case.model, q), _fd_jacobian(case.model, q, "tool"),
                     FD_TOL, "jacobe vs finite differences")


def _rotation_from_rpy(rpy):
    roll, pitch, yaw = rpy
    return pin.utils.rotate("z", yaw) @ pin.utils.rotate("y", pitch) @ pin.utils.rotate("x", roll)


def test_rpy_round_trip_and_singular_case():
    rng = np.random.default_rng(SEED)
    for _ in range(N_STATES):
        rpy = rng.uniform([-np.pi, -np.pi / 2, -np.pi], [np.pi, np.pi / 2, np.pi])
        R = _rotation_from_rpy(rpy)
        assert_close(_rotation_from_rpy(kinematics.rpy_from_rotation(R)), R, EXACT_TOL,
                     "rpy round trip")
        for pitch in (np.pi / 2, -np.pi / 2):
            R = _rotation_from_rpy([rpy[0], pitch, rpy[2]])
            extracted = kinematics.rpy_from_rotation(R)
            assert extracted[0] == 0.0
            assert_close(_rotation_from_rpy(extracted), R, 1e-10, "singular rpy")


def test_rpy_rate_matrix_maps_rates_to_angular_velocity():
    rng = np.random.default_rng(SEED + 1)
    for _ in range(N_STATES):
        rpy, rates = rng.uniform(-1.5, 1.5, 3), rng.normal(size=3)
        R_dot = (_rotation_from_rpy(rpy + FD_STEP * rates)
                 - _rotation_from_rpy(rpy - FD_STEP * rates)) / (2 * FD_STEP)
        omega = _vee(R_dot @ _rotation_from_rpy(rpy).T)
        assert_close(kinematics.rpy_rate_matrix(rpy) @ rates, omega, FD_TOL, "E(phi) phidot")


def _operational(model, q):
    T = kinematics.fkine(model, q)
    return np.concatenate([T[:3, 3], kinematics.rpy_from_rotation(T[:3, :3])])


def test_analytic_jacobian_matches_finite_differences(case):
    model = case.model
    for q, _, _ in case.states():
        pitch = kinematics.rpy_from_rotation(kinematics.fkine(model, q)[:3, :3])[1]
        if abs(np.cos(pitch)) < 0.05:
            continue                              # E(phi) nearly singular
        J_fd = np.empty((6, model.n))
        for i in range(model.n):
            step = FD_STEP * np.eye(model.n)[i]
            difference = _operational(model, q + step) - _operational(model, q - step)
            difference[3:] = np.angle(np.exp(1j * difference[3:]))     # unwrap +-pi
            J_fd[:, i] = difference / (2 * FD_STEP)
        assert_close(kinematics.jacob_analytic(model, q), J_fd, 20 * FD_TOL, "analytic J")


def test_jdot_qd_matches_finite_differences_and_pinocchio(case):
    model, pin_model, data = case.model, case.pin_model, case.pin_data
    tool = pin_model.getFrameId(TOOL_FRAME)
    for q, qd, _ in case.states():
        J_dot = (kinematics.jacob0(model, q + FD_STEP * qd)
                 - kinematics.jacob0(model, q - FD_STEP * qd)) / (2 * FD_STEP)
        expected = J_dot @ qd
        actual = kinematics.jdot_qd(model, q, qd)
        assert_close(actual, expected, FD_TOL * max(1.0, float(np.abs(qd).max())), "Jdot qd")
        pin.forwardKinematics(pin_model, data, q, qd, np.zeros(model.n))
        acceleration = pin.getFrameClassicalAcceleration(
            pin_model, data, tool, pin.ReferenceFrame.LOCAL_WORLD_ALIGNED)
        assert_close(actual, acceleration.vector, EXACT_TOL, "Jdot qd vs Pinocchio")


# --------------------------------------------------------------------------------------------
# Dynamics
# --------------------------------------------------------------------------------------------

def _without_armature(case):
    parameters = case.model.parameters.copy()
    parameters[:, 10] = 0.0
    return build_pinocchio_model(case.model, parameters)


def test_rne_matches_rnea(case):
    """Pinocchio >= 3 adds the armature in rnea (checked here both ways); no friction there."""
    model, pin_model, data = case.model, case.pin_model, case.pin_data
    bare = _without_armature(case)
    bare_data = bare.createData()
    armature = model.parameters[:, 10]
    for q, qd, qdd in case.states():
        tau = dynamics.rne(model, q, qd, qdd, friction=False)
        assert_close(tau, pin.rnea(pin_model, data, q, qd, qdd), DYNAMICS_TOL, "rne vs rnea")
        assert_close(tau - armature * qdd, pin.rnea(bare, bare_data, q, qd, qdd), DYNAMICS_TOL,
                     "rne - Ia qdd vs rnea without armature")


def test_friction_and_gravity_arguments(case):
    model = case.model
    for q, qd, qdd in case.states(20):
        with_friction = dynamics.rne(model, q, qd, qdd)
        without = dynamics.rne(model, q, qd, qdd, friction=False)
        Fc_pos, Fc_neg, Fv = model.parameters[:, 11:14].T
        expected = Fv * qd + np.where(qd > 0, Fc_pos, 0.0) - np.where(qd < 0, Fc_neg, 0.0)
        assert_close(with_friction - without, expected, EXACT_TOL, "friction")
        assert_close(dynamics.friction_torque(model, qd), expected, EXACT_TOL,
                     "friction_torque()")
        scaled = dynamics.rne(model, q, qd, qdd, gravity=2 * model.gravity, friction=False)
        assert_close(scaled - without, dynamics.gravload(model, q), DYNAMICS_TOL,
                     "gravity is linear")


def test_inertia_matches_crba_and_is_positive_definite(case):
    model, pin_model, data = case.model, case.pin_model, case.pin_data
    for q, qd, _ in case.states():
        M = dynamics.inertia(model, q)
        M_pin = pin.crba(pin_model, data, q)
        M_pin = np.triu(M_pin) + np.triu(M_pin, 1).T      # crba fills the upper triangle
        assert_close(M, M_pin, DYNAMICS_TOL, "inertia vs crba (armature included)")
        assert_close(M, M.T, EXACT_TOL, "symmetry")
        assert np.linalg.eigvalsh(M).min() > 0.0
        assert_close(0.5 * qd @ M @ qd, dynamics.kinetic_energy(model, q, qd), DYNAMICS_TOL,
                     "kinetic energy = qd^T M qd / 2")


def test_gravload_matches_pinocchio_and_potential_energy(case):
    model, pin_model, data = case.model, case.pin_model, case.pin_data
    for q, _, _ in case.states():
        Q = dynamics.gravload(model, q)
        assert_close(Q, pin.computeGeneralizedGravity(pin_model, data, q), DYNAMICS_TOL,
                     "gravload")
        gradient = [(dynamics.potential_energy(model, q + FD_STEP * e)
                     - dynamics.potential_energy(model, q - FD_STEP * e)) / (2 * FD_STEP)
                    for e in np.eye(model.n)]
        assert_close(Q, gradient, 100 * FD_TOL, "gravload = dU/dq")


def test_coriolis_matches_pinocchio(case):
    """Pinocchio's computeCoriolisMatrix coincides with the Christoffel-symbol matrix."""
    model, pin_model, data = case.model, case.pin_model, case.pin_data
    for q, qd, _ in case.states():
        C_qd = dynamics.coriolis_qd(model, q, qd)
        pin_bias = (pin.nonLinearEffects(pin_model, data, q, qd)
                    - pin.computeGeneralizedGravity(pin_model, data, q))
        assert_close(C_qd, pin_bias, DYNAMICS_TOL, "C qd vs Pinocchio")
    for q, qd, _ in case.states(N_CHRISTOFFEL_STATES):
        C = dynamics.coriolis_matrix(model, q, qd)
        C_qd = dynamics.coriolis_qd(model, q, qd)
        assert_close(C @ qd, C_qd, CORIOLIS_TOL, "Christoffel C qd vs rne")
        assert_close(C, pin.computeCoriolisMatrix(pin_model, data, q, qd), CORIOLIS_TOL,
                     "Christoffel C vs computeCoriolisMatrix")


def test_mdot_minus_2c_is_skew(case):
    model = case.model
    for q, qd, _ in case.states(N_CHRISTOFFEL_STATES):
        M_dot = (dynamics.inertia(model, q + FD_STEP * qd)
                 - dynamics.inertia(model, q - FD_STEP * qd)) / (2 * FD_STEP)
        N = M_dot - 2 * dynamics.coriolis_matrix(model, q, qd)
        x = case.rng.normal(size=model.n)
        scale = np.abs(M_dot).max() * x @ x
        assert abs(x @ N @ x) <= CORIOLIS_TOL * max(1.0, scale)
        assert_close(N, -N.T, CORIOLIS_TOL * max(1.0, float(np.abs(qd).max())), "skew")


def test_accel_matches_aba_and_inverts_rne(case):
    model, pin_model, data = case.model, case.pin_model, case.pin_data
    for q, qd, qdd in case.states():
        tau = dynamics.rne(model, q, qd, qdd)
        assert_close(dynamics.accel(model, q, qd, tau), qdd, 1e-9, "accel(rne(qdd)) = qdd")
        qdd_pin = pin.aba(pin_model, data, q, qd, tau - dynamics.friction_torque(model, qd))
        assert_close(dynamics.accel(model, q, qd, tau), qdd_pin, 1e-9, "accel vs aba")


def _pinocchio_external_forces(case, q, f_ext):
    """Tool wrench (world axes, at the tool point) as Pinocchio's per-joint local forces."""
    pin.framesForwardKinematics(case.pin_model, case.pin_data, q)
    tool_point = case.pin_data.oMf[case.pin_model.getFrameId(TOOL_FRAME)].translation
    at_world_origin = pin.Force(f_ext[:3], f_ext[3:] + np.cross(tool_point, f_ext[:3]))
    forces = [pin.Force.Zero() for _ in range(case.pin_model.njoints)]
    forces[-1] = case.pin_data.oMi[case.pin_model.njoints - 1].actInv(at_world_origin)
    return forces


def test_external_wrench(case):
    model, pin_model, data = case.model, case.pin_model, case.pin_data
    for q, qd, qdd in case.states():
        f_ext = case.rng.normal(size=6) * [100, 100, 100, 20, 20, 20]
        tau = dynamics.rne(model, q, qd, qdd, f_ext=f_ext, friction=False)
        free = dynamics.rne(model, q, qd, qdd, friction=False)
        assert_close(tau - free, -kinematics.jacob0(model, q).T @ f_ext, DYNAMICS_TOL,
                     "rne(f_ext) - rne = -J0^T f_ext")
        forces = _pinocchio_external_forces(case, q, f_ext)
        assert_close(tau, pin.rnea(pin_model, data, q, qd, qdd, forces), DYNAMICS_TOL,
                     "rne(f_ext) vs rnea(fext)")
        qdd_ext = dynamics.accel(model, q, qd, tau + dynamics.friction_torque(model, qd), f_ext=f_ext)
        assert_close(qdd_ext, qdd, 1e-9, "accel with f_ext")


def _rk4_step(model, q, qd, tau, dt):
    def f(state):
        return np.concatenate([state[model.n:],
                               dynamics.accel(model, state[:model.n], state[model.n:], tau)])
    x = np.concatenate([q, qd])
    k1 = f(x)
    k2 = f(x + dt / 2 * k1)
    k3 = f(x + dt / 2 * k2)
    k4 = f(x + dt * k3)
    x = x + dt / 6 * (k1 + 2 * k2 + 2 * k3 + k4)
    return x[:model.n], x[model.n:]


def test_energy_balance_along_a_simulated_motion(case):
    """dE/dt = qd^T (tau - friction(qd)) with E = kinetic + potential, tau constant."""
    model = case.model
    for q, _, _ in case.states(N_TRAJECTORIES):
        # Rates well away from zero, so that the Coulomb friction does not switch.
        qd = case.rng.choice([-1.0, 1.0], model.n) * case.rng.uniform(0.3, 1.0, model.n) \
            * model.qd_max
        tau = dynamics.gravload(model, q) + case.rng.normal(size=model.n) * 20.0
        states = [(q, qd)]
        for _ in range(4):
            states.append(_rk4_step(model, *states[-1], tau, ENERGY_DT))
        assert all(np.all(np.sign(s[1]) == np.sign(qd)) for s in states)
        energy = [dynamics.kinetic_energy(model, *s) + dynamics.potential_energy(model, s[0])
                  for s in states]
        energy_rate = (energy[0] - 8 * energy[1] + 8 * energy[3] - energy[4]) / (12 * ENERGY_DT)
        q_mid, qd_mid = states[2]
        power = qd_mid @ (tau - dynamics.friction_torque(model, qd_mid))
        scale = max(1.0, float(np.abs(qd_mid * tau).sum()))
        assert abs(energy_rate - power) <= ENERGY_TOL * scale


def test_bad_shapes_are_rejected():
    model = Case("kr16").model
    with pytest.raises(ValueError, match="qd"):
        dynamics.rne(model, np.zeros(6), np.zeros(5), np.zeros(6))
    with pytest.raises(ValueError, match="parameters"):
        dynamics.inertia(model, np.zeros(6), parameters=np.zeros((6, 10)))
    with pytest.raises(ValueError, match="f_ext"):
        dynamics.rne(model, np.zeros(6), np.zeros(6), np.zeros(6), f_ext=np.zeros(3))
