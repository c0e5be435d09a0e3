"""Kernels specialised on the description's parameters and gravity (``<model>_nominal``).

They must equal the general kernels at those values, and the robot must fall back to the
general kernels as soon as its parameters, base (so gravity in frame 0) or gravity change.
"""

import numpy as np
import pytest

from conftest import random_rigid
from kr16_models import Robot
from kr16_models.reference import dynamics as ref

#: Specialised against general kernel: relative to max(1, |general|). The two differ only by
#: the order in which constants were folded.
SPECIALISED_RTOL = 1e-12
STATES = 2000


def states(robot, rng, count=STATES):
    q = robot.random_q(count, rng)
    qd = rng.uniform(-1, 1, q.shape) * robot.qd_max
    qdd = rng.uniform(-1, 1, q.shape) * robot.qdd_max
    return q, qd, qdd


def test_the_kr16_has_specialised_kernels():
    assert {"inertia", "coriolis", "gravload"} <= set(Robot("kr16").specialised)


def test_specialised_kernels_equal_the_general_ones(robot, rng):
    kernels, P, g0 = robot._kernels, robot.parameters.ravel(), robot.base[:3, :3].T @ robot.gravity
    q, qd, qdd = states(robot, rng)
    tau = rng.normal(size=q.shape) * 100
    f_ext = rng.normal(size=(len(q), 6)) * [100, 100, 100, 10, 10, 10]
    base, tool = robot.base, robot.tool
    general = {
        "inertia": (lambda: kernels.inertia(q, P), lambda f: f(q)),
        "coriolis": (lambda: kernels.coriolis(q, qd, P), lambda f: f(q, qd)),
        "gravload": (lambda: kernels.gravload(q, P, g0), lambda f: f(q)),
        "rne": (lambda: kernels.rne(q, qd, qdd, f_ext, P, g0, base, tool),
                lambda f: f(q, qd, qdd, f_ext, base, tool)),
        "accel": (lambda: kernels.accel(q, qd, tau, f_ext, P, g0, base, tool),
                  lambda f: f(q, qd, tau, f_ext, base, tool)),
    }
    assert robot.specialised, f"{robot.name}: no specialised kernel"
    for name in robot.specialised:
        expected, call = general[name]
        expected = expected()
        actual = call(getattr(kernels, f"{name}_nominal"))
        assert actual.shape == expected.shape
        error = np.max(np.abs(actual - expected)) / max(1.0, np.max(np.abs(expected)))
        assert error <= SPECIALISED_RTOL, f"{robot.name} {name}: relative error {error:.2e}"


def test_changed_parameters_or_gravity_use_the_general_kernels(rng):
    robot = Robot("kr16")
    nominal = robot.specialised
    P = robot.parameters
    heavier = P.copy()
    heavier[2, :10] *= 1.3
    robot.parameters = heavier
    assert robot.specialised == ()
    robot.parameters = P
    assert robot.specialised == nominal
    assert robot.with_payload(5.0, [0, 0, 0.1]).specialised == ()
    assert robot.specialised == nominal  # the copy changed, not the robot
    robot.base = random_rigid(rng)
    assert robot.specialised == ()
    robot.base = np.eye(4)
    assert robot.specialised == nominal
    robot.gravity = [0, 0, -9.80665]
    assert robot.specialised == ()


def test_general_kernels_with_other_parameters_match_the_reference(robot, rng):
    """The path taken once the parameters and the base differ from the description's."""
    P = robot.parameters
    P[:, :10] *= rng.uniform(0.7, 1.4, (robot.n, 1))  # per link: stays physically consistent
    P[:, 10:] *= rng.uniform(0.5, 2.0, (robot.n, 3))
    robot.parameters = P
    robot.base = random_rigid(rng)
    assert robot.specialised == ()
    # The reference takes gravity in the world frame of the description's base.
    g = robot.model.base[:3, :3] @ (robot.base[:3, :3].T @ robot.gravity)
    q, qd, qdd = states(robot, rng, 100)
    M, Q, tau = robot.inertia(q), robot.gravload(q), robot.rne(q, qd, qdd)
    Cqd = np.einsum("kij,kj->ki", robot.coriolis(q, qd), qd)
    qdd_back = robot.accel(q, qd, tau)
    for k in range(len(q)):
        for actual, expected in (
                (M[k], ref.inertia(robot.model, q[k], P)),
                (Q[k], ref.gravload(robot.model, q[k], P, g)),
                (Cqd[k], ref.coriolis_qd(robot.model, q[k], qd[k], P)),
                (tau[k], ref.rne(robot.model, q[k], qd[k], qdd[k], P, g))):
            scale = max(1.0, np.max(np.abs(expected)))
            assert np.max(np.abs(actual - expected)) / scale <= 1e-10
    np.testing.assert_allclose(qdd_back, qdd, rtol=0, atol=1e-8 * np.max(np.abs(qdd)))


@pytest.mark.parametrize("name", ["kr16", "kr16_arc_hw"])
def test_specialised_and_general_robot_agree_through_the_api(name, rng):
    nominal, general = Robot(name), Robot(name)
    general.parameters = general.parameters * (1 + 1e-15)  # a few ulps off: general kernels
    assert general.specialised == ()
    q, qd, qdd = states(nominal, rng, 200)
    for method, args in (("inertia", (q,)), ("gravload", (q,)), ("coriolis", (q, qd)),
                         ("rne", (q, qd, qdd)), ("accel", (q, qd, qdd * 100))):
        expected = getattr(nominal, method)(*args)
        np.testing.assert_allclose(getattr(general, method)(*args), expected, rtol=0,
                                   atol=1e-11 * max(1.0, np.max(np.abs(expected))))
    general.parameters = nominal.parameters  # back: equal, so specialised again
    assert general.specialised == nominal.specialised
    np.testing.assert_array_equal(general.inertia(q), nominal.inertia(q))
    np.testing.assert_array_equal(general.rne(q, qd, qdd), nominal.rne(q, qd, qdd))
