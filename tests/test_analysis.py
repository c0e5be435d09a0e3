"""Manipulability, conditioning, singularity kinds, static and gravity torques, M_11."""

import numpy as np
import pytest

from kr16_models import KR16, Robot
from kr16_models import analysis

#: Spherical-wrist arms in the project whose arm plane contains axis 1 (the PUMA has an offset).
PLANAR_ARMS = ["kr16", "kr16_arc_hw", "kr16_mdh"]
#: Singular values below this count as zero (the Jacobian entries are O(1)).
SINGULAR_ATOL = 1e-9


@pytest.fixture(scope="module")
def kr16():
    return KR16()


def regular_states(robot, rng, count):
    """Random states at least 10 deg away from every singularity."""
    q = robot.random_q(4 * count, rng)
    keep = [k for k, kinds in enumerate(analysis.singularities(robot, q, np.radians(10), np.radians(10), 0.1))
            if not kinds]
    return q[keep[:count]]


def test_manipulability_zero_at_a_wrist_singularity_positive_elsewhere(kr16, rng):
    q = kr16.random_q(rng=rng)
    q[4] = 0.0  # A5 = 0: axes 4 and 6 aligned
    for method in ("yoshikawa", "asada", "dynamic", "invcondition"):
        assert analysis.manipulability(kr16, q, method) == pytest.approx(0.0, abs=1e-7), method
    assert analysis.singularities(kr16, q) == ("wrist",)
    # The translational rows keep full rank at a wrist singularity.
    assert analysis.manipulability(kr16, q, "yoshikawa", "trans") > 0.01
    states = regular_states(kr16, rng, 200)
    for method in ("yoshikawa", "asada", "dynamic", "invcondition"):
        assert np.all(analysis.manipulability(kr16, states, method) > 0), method


def test_measures_agree_with_their_definitions(kr16, rng):
    q = regular_states(kr16, rng, 50)
    J = kr16.jacob0(q)
    sigma = analysis.singular_values(kr16, q)
    np.testing.assert_allclose(analysis.manipulability(kr16, q), np.prod(sigma, axis=1), rtol=1e-10)
    np.testing.assert_allclose(analysis.condition_number(kr16, q), sigma[:, 0] / sigma[:, -1], rtol=1e-12)
    # Asada as Corke's toolbox computes it: eigenvalue ratio of Mx = J^-T M J^-1.
    Ji = np.linalg.inv(J)
    eig = np.linalg.eigvalsh(np.swapaxes(Ji, 1, 2) @ kr16.inertia(q) @ Ji)
    np.testing.assert_allclose(analysis.manipulability(kr16, q, "asada"), eig[:, 0] / eig[:, -1], rtol=1e-8)
    asada = analysis.manipulability(kr16, q, "asada", "trans")
    assert np.all((asada > 0) & (asada <= 1))
    with pytest.raises(ValueError, match="method"):
        analysis.manipulability(kr16, q[0], "nope")
    with pytest.raises(ValueError, match="axes"):
        analysis.manipulability(kr16, q[0], axes="xyz")


@pytest.mark.parametrize("name", PLANAR_ARMS)
def test_determinant_factorises_into_the_three_measures(name, rng):
    """|det J0| = a2 l3 rho |sin beta| |sin theta5|: each measure is one factor of det J."""
    robot = Robot(name)
    q = robot.random_q(500, rng)
    m = analysis.singularity_measures(robot, q)
    ratio = np.abs(np.linalg.det(robot.jacob0(q))) / np.abs(m.wrist * m.elbow * m.shoulder)
    dh = robot.dh_table()
    k = 2 if robot.model.convention == "standard" else 3  # row of a3 (a_(i-1) in modified DH)
    a2, l3 = 0.68, np.hypot(dh["a"][k], dh["d"][3])
    np.testing.assert_allclose(ratio, a2 * l3, rtol=1e-8)


def test_elbow_singularity_from_the_dh_table(kr16, rng):
    dh = kr16.dh_table()
    q = kr16.random_q(rng=rng)
    q[4] = 0.7  # keep the wrist regular
    q[2] = (np.arctan2(dh["d"][3], dh["a"][2]) - dh["theta"][2]) / dh["sign"][2]
    assert np.degrees(q[2]) == pytest.approx(-2.99, abs=0.01)  # KR 16-2: stretched 3 deg below 0
    assert abs(analysis.singularity_measures(kr16, q).elbow) < 1e-12
    assert analysis.singular_values(kr16, q)[-1] < SINGULAR_ATOL
    assert "elbow" in analysis.singularities(kr16, q)


def test_shoulder_singularity_with_the_wrist_on_axis_1(kr16):
    """Find A2 putting the wrist point on axis 1 (bisection), then check the kind and the rank."""
    q = np.radians([0.0, 0.0, 60.0, 0.0, 40.0, 0.0])

    def radial(a2):
        q[1] = a2
        return analysis.wrist_point(kr16, q)[0]  # signed x in the arm plane at A1 = 0

    low, high = np.radians(-155), np.radians(-60)
    assert radial(low) * radial(high) < 0
    for _ in range(60):
        middle = (low + high) / 2
        low, high = (middle, high) if radial(low) * radial(middle) > 0 else (low, middle)
    radial(low)
    assert analysis.singularity_measures(kr16, q).shoulder < 1e-9
    assert analysis.singularities(kr16, q) == ("shoulder",)
    assert analysis.singular_values(kr16, q)[-1] < SINGULAR_ATOL


@pytest.mark.parametrize("name", PLANAR_ARMS)
def test_wrist_point_is_on_axes_4_5_and_6(name, rng):
    robot = Robot(name)
    q = robot.random_q(200, rng)
    w = analysis.wrist_point(robot, q)
    points, directions = analysis.joint_axes(robot, q)
    for axis in (3, 4, 5):
        distance = np.linalg.norm(np.cross(w - points[:, axis], directions[:, axis]), axis=-1)
        assert np.max(distance) < 1e-12
    if name == "kr16":
        np.testing.assert_allclose(w, robot.link_frames(q)[:, 4, :3, 3], atol=1e-14)
    np.testing.assert_allclose(analysis.wrist_point(robot, np.zeros(6)),
                               {"kr16": [1.61, 0, 0.64], "kr16_mdh": [1.61, 0, 0.64],
                                "kr16_arc_hw": [1.615, 0, 0.845]}[name], atol=1e-12)


def test_singularities_of_a_batch(kr16):
    q = np.radians([[0, -90, 90, 0, 0, 0], [20, -60, 100, 30, 45, -20]])
    assert analysis.singularities(kr16, q) == [("wrist",), ()]


def test_static_torques_balance_the_wrench(kr16, rng):
    q = kr16.random_q(20, rng)
    F = rng.normal(scale=100, size=(20, 6))
    tau = analysis.static_torques(kr16, q, F)
    zero = np.zeros((20, 6))
    np.testing.assert_allclose(tau, kr16.rne(q, zero, zero, f_ext=-F) - kr16.gravload(q), atol=1e-9)
    qd = rng.normal(size=(20, 6))
    # Virtual power: tau . qd = F . (J0 qd).
    np.testing.assert_allclose(np.sum(tau * qd, axis=1),
                               np.sum(F * np.einsum("nij,nj->ni", kr16.jacob0(q), qd), axis=1), rtol=1e-10)


def test_gravity_share_and_joint_inertia(kr16, rng):
    q, qd, qdd = kr16.random_q(30, rng), rng.normal(size=(30, 6)), rng.normal(size=(30, 6))
    share = analysis.gravity_share(kr16, q, qd, qdd)
    rest = np.einsum("nij,nj->ni", kr16.inertia(q), qdd) + np.einsum("nij,nj->ni", kr16.coriolis(q, qd), qd) \
        + kr16.friction_torque(qd)
    np.testing.assert_allclose(share.tau - share.gravity, rest, atol=1e-9)
    static = analysis.gravity_share(kr16, q, np.zeros((30, 6)), np.zeros((30, 6)))
    np.testing.assert_allclose(static.share[:, 1:3], 1.0)  # at rest A2, A3 carry gravity only
    np.testing.assert_allclose(analysis.joint_inertia(kr16, q), kr16.inertia(q)[:, 0, 0])
