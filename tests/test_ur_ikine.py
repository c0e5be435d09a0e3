"""Closed-form inverse kinematics of the UR family (axes 2, 3 and 4 parallel) on the UR5.

Checked against the forward kinematics on random poses, against Hawkins's published UR5
solution (written here in numpy from the paper's equations, not from the generator), and the
configuration bits against the geometry of each solution (link frames of the numpy
reference). Every pose comes from forward kinematics of joint values.

Reference: K. P. Hawkins, "Analytic Inverse Kinematics for the Universal Robots UR-5/UR-10
Arms", Georgia Institute of Technology, 2013 (section 2: theta1, theta5, theta6, then theta3,
theta2, theta4).
"""

import numpy as np
import pytest

from conftest import random_rigid, wrap
from kr16_models import Robot
from kr16_models.ikine import (BRANCHES, SOLVED, UNREACHABLE, UR_ELBOW_DOWN, UR_FAMILY,
                               UR_SHOULDER_RIGHT, UR_WRIST_DOWN, configuration_names,
                               ikine_path)
from kr16_models.reference import kinematics as reference

#: FK of every returned solution against the pose (absolute: m and rotation entries).
FK_ATOL = 1e-10
#: Two solutions of the same pose are the same configuration (rad, modulo 2 pi).
SAME_ATOL = 1e-8
#: Random poses of the FK check.
POSES = 10_000
#: FK of the solutions within 1e-6 rad of the wrist singularity (sin q5 = 0): there q6 is known
#: only to about eps / |sin q5| and the residual reaches ~2e-9 (the KR16's wrist keeps FK_ATOL).
NEAR_SINGULAR_FK_ATOL = 1e-8
#: Poses compared with Hawkins's solution (a Python loop: fewer).
HAWKINS_POSES = 2000
#: Hawkins's solution divides by sin(theta5) and |P13|: poses this close to the wrist
#: singularity or to the shoulder axis are left out of the comparison (checked by FK above).
HAWKINS_MIN_SIN5 = 1e-3


@pytest.fixture
def ur5():
    return Robot("ur5")


def dh(a, alpha, d, theta):
    """Standard DH: Rz(theta) Tz(d) Tx(a) Rx(alpha), written out as in Hawkins's eq. (1)."""
    ct, st, ca, sa = np.cos(theta), np.sin(theta), np.cos(alpha), np.sin(alpha)
    return np.array([[ct, -st * ca, st * sa, a * ct],
                     [st, ct * ca, -ct * sa, a * st],
                     [0.0, sa, ca, d],
                     [0.0, 0.0, 0.0, 1.0]])


def hawkins_solutions(model, T06):
    """Every solution of Hawkins's UR5 inverse kinematics for ``T06`` (frame 6 in frame 0):
    a list of (6,) joint vectors, in the order theta1 +-, theta5 +-, theta3 +-."""
    a, d, alpha = model.a, model.d, model.alpha
    a2, a3, d4, d6 = a[1], a[2], d[3], d[5]

    def A(i, theta):
        return dh(a[i], alpha[i], d[i], theta)

    # theta1: the wrist point P05 = T06 (0, 0, -d6) lies at distance d4 from the plane of
    # the arm through axis 1.
    P05 = T06 @ np.array([0.0, 0.0, -d6, 1.0])
    psi = np.arctan2(P05[1], P05[0])
    ratio = d4 / np.hypot(P05[0], P05[1])
    if abs(ratio) > 1:
        return []
    phi = np.arccos(ratio)
    solutions = []
    for theta1 in (psi + phi + np.pi / 2, psi - phi + np.pi / 2):
        s1, c1 = np.sin(theta1), np.cos(theta1)
        # theta5: P06 seen along axis 2 gives d4 + d6 cos(theta5).
        cos5 = (T06[0, 3] * s1 - T06[1, 3] * c1 - d4) / d6
        if abs(cos5) > 1:
            continue
        for theta5 in (np.arccos(cos5), -np.arccos(cos5)):
            s5 = np.sin(theta5)
            # theta6 from the axes of frame 0 seen in frame 6 (the rows of R06).
            T60 = np.linalg.inv(T06)
            X, Y = T60[:3, 0], T60[:3, 1]
            theta6 = np.arctan2((-X[1] * s1 + Y[1] * c1) / s5, (X[0] * s1 - Y[0] * c1) / s5)
            T14 = (np.linalg.inv(A(0, theta1)) @ T06 @ np.linalg.inv(A(5, theta6))
                   @ np.linalg.inv(A(4, theta5)))
            P13 = T14 @ np.array([0.0, -d4, 0.0, 1.0]) - np.array([0.0, 0.0, 0.0, 1.0])
            reach2 = P13[:3] @ P13[:3]
            cos3 = (reach2 - a2 ** 2 - a3 ** 2) / (2 * a2 * a3)
            if abs(cos3) > 1:
                continue
            for theta3 in (np.arccos(cos3), -np.arccos(cos3)):
                theta2 = (-np.arctan2(P13[1], -P13[0])
                          + np.arcsin(a3 * np.sin(theta3) / np.sqrt(reach2)))
                T34 = np.linalg.inv(A(2, theta3)) @ np.linalg.inv(A(1, theta2)) @ T14
                theta4 = np.arctan2(T34[1, 0], T34[0, 0])
                solutions.append(np.array([theta1, theta2, theta3, theta4, theta5, theta6]))
    return solutions


def same_configurations(first, second):
    """Every row of ``first`` matches a row of ``second`` (modulo 2 pi) and vice versa."""
    distance = np.abs(wrap(first[:, None, :] - second[None, :, :])).max(axis=2)
    return bool(np.all(distance.min(axis=1) <= SAME_ATOL)
                and np.all(distance.min(axis=0) <= SAME_ATOL))


def ur_configuration(model, q):
    """The UR configuration bits of q from the geometry of the link frames (numpy
    reference), as kr16_models.ikine defines them: 1 shoulder right, 2 elbow down,
    4 wrist down. q: (N, 6); the base is the identity."""
    frames = np.array([reference.link_frames(model, state) for state in q])  # (N, 6, 4, 4)
    z0 = np.array([0.0, 0.0, 1.0])
    axis2 = frames[:, 0, :3, 2]                     # z1: the direction of axes 2, 3, 4
    shoulder, elbow, wrist = (frames[:, i, :3, 3] for i in (0, 1, 2))  # on axes 2, 3, 4
    wrist_point = frames[:, 4, :3, 3]               # origin of frame 5 (axes 5 and 6 meet)
    offset = np.sum(wrist_point * axis2, axis=1)    # signed distance of the arm's plane
    facing_right = np.cross(wrist_point, z0)        # from axis 1 (through the origin)
    right = offset * np.sum(facing_right * axis2, axis=1) > 0

    def in_plane(v):
        return v - np.sum(v * axis2, axis=1, keepdims=True) * axis2

    to_wrist, to_elbow = in_plane(wrist - shoulder), in_plane(elbow - shoulder)
    # The turn from the shoulder-wrist line to the elbow about axis 2, against the side the
    # arm faces: for an arm reaching out in front, the elbow below the line.
    turn = np.sum(np.cross(to_wrist, to_elbow) * axis2, axis=1)
    down = turn * np.sum(facing_right * axis2, axis=1) < 0
    wrist_down = np.sin(q[:, 4]) < 0
    return right * UR_SHOULDER_RIGHT + down * UR_ELBOW_DOWN + wrist_down * UR_WRIST_DOWN


# The recogniser and what the arm reports --------------------------------------------------------
def test_the_ur5_is_recognised_as_the_ur_family(ur5):
    assert ur5.model.inverse_kinematics == UR_FAMILY
    assert "inverse kinematics: closed form (UR family)" in repr(ur5)
    assert Robot("kr16").model.inverse_kinematics == "closed form (spherical wrist)"


# Every solution, on random poses ----------------------------------------------------------------
def test_every_valid_solution_reaches_the_pose(ur5, rng):
    q = rng.uniform(-np.pi, np.pi, (POSES, 6))
    T = ur5.fkine(q)
    solutions, valid, configuration = ur5.ikine_all(T)
    assert solutions.shape == (POSES, BRANCHES, 6)
    index = np.nonzero(valid)
    # FK by the numpy reference, not the compiled kernels.
    poses = np.array([reference.fkine(ur5.model, s) for s in solutions[index]])
    assert np.abs(poses - T[index[0]]).max() <= FK_ATOL
    # The configuration the pose was made from is among the solutions, modulo 2 pi.
    distance = np.abs(wrap(solutions - q[:, None, :])).max(axis=2)
    assert np.all(np.any(valid & (distance <= SAME_ATOL), axis=1))
    # +-360 deg on every joint: no real branch is lost to the limits; away from the
    # singularities (sin q5 = 0, the arm stretched) all eight branches are real and distinct.
    raw = ur5._kernels.ikine(T.reshape(-1, 16), q, ur5.base, ur5.tool)
    np.testing.assert_array_equal(valid, raw[1] != 0)
    assert np.mean(valid.all(axis=1)) > 0.5
    # Each branch has its own configuration: the eight codes of a pose are 0..7.
    full = valid.all(axis=1)
    assert np.all(np.sort(configuration[full], axis=1) == np.arange(8))


def test_solutions_with_random_base_and_tool(ur5, rng):
    ur5.base = random_rigid(rng)
    ur5.tool = random_rigid(rng, 0.1)
    q = ur5.random_q(5000, rng)
    T = ur5.fkine(q)
    solutions, valid, _ = ur5.ikine_all(T)
    index = np.nonzero(valid)
    assert np.abs(ur5.fkine(solutions[index]) - T[index[0]]).max() <= FK_ATOL
    distance = np.abs(wrap(solutions - q[:, None, :])).max(axis=2)
    assert np.all(np.any(valid & (distance <= SAME_ATOL), axis=1))


def test_the_solutions_are_hawkins_solutions(ur5, rng):
    """The set of solutions equals the set of Hawkins's closed form, pose by pose."""
    q = rng.uniform(-np.pi, np.pi, (HAWKINS_POSES, 6))
    q = q[np.abs(np.sin(q[:, 4])) > HAWKINS_MIN_SIN5]
    T = ur5.fkine(q)
    solutions, valid, _ = ur5.ikine_all(T)
    compared = 0
    for k in range(len(q)):
        theirs = hawkins_solutions(ur5.model, T[k])
        assert theirs, "Hawkins's solution finds no configuration for a reachable pose"
        theirs = np.array(theirs)
        # The reference itself is checked: each of its solutions reaches the pose.
        for state in theirs:
            np.testing.assert_allclose(reference.fkine(ur5.model, state), T[k], atol=1e-9)
        assert same_configurations(solutions[k][valid[k]], theirs)
        compared += 1
    assert compared > 0.99 * HAWKINS_POSES


def test_configuration_bits_match_the_geometry(ur5, rng):
    q = rng.uniform(-np.pi, np.pi, (3000, 6))
    solutions, valid, configuration = ur5.ikine_all(ur5.fkine(q))
    index = np.nonzero(valid)
    np.testing.assert_array_equal(configuration[index],
                                  ur_configuration(ur5.model, solutions[index]))
    # The nearest solution carries its branch's bits.
    result = ur5.ikine(ur5.fkine(q), q)
    np.testing.assert_array_equal(result.configuration, ur_configuration(ur5.model, result.q))


def test_configuration_bits_survive_the_representative(ur5):
    """The bits are functions of sines and cosines: a joint moved by 2 pi keeps them
    (unlike KUKA's A5 <= 0 bit, which the selection recomputes)."""
    q = np.radians([30.0, -60.0, 80.0, -100.0, -70.0, 20.0])
    T = ur5.fkine(q)
    near = ur5.ikine(T, q)
    turned = ur5.ikine(T, q + np.array([0, 0, 0, 0, 2 * np.pi, 0]))
    np.testing.assert_allclose(turned.q[4], q[4] + 2 * np.pi, atol=1e-9)
    assert near.configuration == turned.configuration == ur_configuration(ur5.model, q[None])[0]
    assert configuration_names(ur5, near.configuration)[2] == "wrist down"


def test_configuration_names(ur5):
    assert configuration_names(ur5, 0) == ("shoulder left", "elbow up", "wrist up")
    assert configuration_names(ur5, 7) == ("shoulder right", "elbow down", "wrist down")
    with pytest.raises(ValueError, match="configuration: expected an integer <= 7"):
        configuration_names(ur5, 8)


# Degenerate cases -------------------------------------------------------------------------------
def test_wrist_singularity_takes_q6_from_the_reference(ur5, rng):
    """At sin q5 = 0 (axis 6 parallel to axes 2, 3, 4) q6 is free: the kernel takes it from
    q_ref. The wrist's axis-4 end then lies on a circle of radius d5 about axis 6, so a pose
    near the edge of the workspace may be reachable with the original q6 and not with the
    reference's: then no branch is valid."""
    q = ur5.random_q(500, rng)
    q[:, 4] = rng.choice([0.0, np.pi], 500)
    T = ur5.fkine(q)
    q_ref = ur5.random_q(500, rng)
    solutions, valid, _ = ur5.ikine_all(T, q_ref)
    assert np.mean(valid.any(axis=1)) > 0.9
    index = np.nonzero(valid)
    assert np.abs(ur5.fkine(solutions[index]) - T[index[0]]).max() <= FK_ATOL
    # The singular branches (those of the shoulder root that makes axis 2 parallel to axis 6)
    # keep q6 at its reference, or the reference plus pi on the flipped wrist.
    singular = valid & (np.abs(np.sin(solutions[..., 4])) < 1e-6)
    assert singular.any(axis=1).mean() > 0.9
    offset = np.abs(wrap(solutions[..., 5] - q_ref[:, None, 5]))[singular]
    assert np.all((offset < 1e-12) | (np.abs(offset - np.pi) < 1e-12))
    result = ur5.ikine(T, q)                         # the original as reference: returned
    assert result.success.all()
    np.testing.assert_allclose(result.q, q, rtol=0, atol=SAME_ATOL)


def test_near_the_wrist_singularity(ur5, rng):
    q = ur5.random_q(1000, rng)
    q[:, 4] = rng.choice([-1, 1], 1000) * 10.0 ** rng.uniform(-12, -6, 1000)
    T = ur5.fkine(q)
    solutions, valid, _ = ur5.ikine_all(T, q)
    assert valid.any(axis=1).all()
    index = np.nonzero(valid)
    assert np.abs(ur5.fkine(solutions[index]) - T[index[0]]).max() <= NEAR_SINGULAR_FK_ATOL


def test_out_of_reach_is_a_status(ur5, rng):
    q = ur5.random_q(10, rng)
    T = ur5.fkine(q)
    T[::2, :3, 3] *= 10.0                            # every other pose far out of reach
    raw = ur5._kernels.ikine(T.reshape(-1, 16), q, ur5.base, ur5.tool)
    # A branch without a solution: a NaN row and status -1, never a plausible pose.
    assert np.all(np.isnan(raw[0][raw[1] == 0])) and np.all(raw[2][raw[1] == 0] == -1)
    assert np.all(np.isfinite(raw[0][raw[1] != 0]))
    result = ur5.ikine(T, q)
    assert list(result.status) == [UNREACHABLE, SOLVED] * 5
    assert np.all(np.isnan(result.q[::2])) and np.all(result.configuration[::2] == -1)
    # The wrist point within d4 of axis 1 (inside the cylinder the shoulder offset sweeps):
    # no shoulder angle reaches it.
    inside = np.eye(4)
    inside[:3, 3] = [0.02, 0.01, 0.5]
    inside[:3, :3] = np.diag([1.0, -1.0, -1.0])      # tool pointing down: P05 above it
    assert not ur5.ikine_all(inside).valid.any()
    assert ur5.ikine(inside).status == UNREACHABLE


def test_path_keeps_its_branch(ur5, rng):
    start = np.radians([10.0, -70.0, 60.0, -80.0, -60.0, 30.0])
    q = start + np.linspace(0, 1, 200)[:, None] * np.radians([40.0, 20.0, 30.0, 20.0, 30.0, 90.0])
    T = ur5.fkine(q)
    path = ikine_path(ur5, T, start)
    assert path.success.all()
    np.testing.assert_allclose(path.q, q, rtol=0, atol=SAME_ATOL)
    assert len(set(path.configuration)) == 1
