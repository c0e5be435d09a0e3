"""RK4 in C (no torque, or sampled torques) against the same RK4 in Python (a torque function)."""

import numpy as np
import pytest

from kr16_models import Robot
from kr16_models.simulation import simulate


@pytest.mark.parametrize("name", ["kr16", "kr16_arc_hw", "puma560"])
def test_c_integration_equals_the_python_one(name, rng):
    robot = Robot(name)
    q0 = robot.random_q(rng=rng) * 0.5
    # Fast enough that Coulomb friction does not hold the arm at once (the PUMA's, Corke's
    # values per direction, about balances its gravity torques at such poses).
    qd0 = rng.uniform(-1.0, 1.0, robot.n)
    t = np.linspace(0.0, 0.4, 401)
    free_c = simulate(robot, q0, qd0, t)
    free_py = simulate(robot, q0, qd0, t, lambda time, q, qd: np.zeros(robot.n))
    # Torques linear in time: the C path's linear interpolation between samples is exact.
    a, b = rng.uniform(-50, 50, robot.n), rng.uniform(-200, 200, robot.n)
    driven_c = simulate(robot, q0, qd0, t, a + np.outer(t, b))
    driven_py = simulate(robot, q0, qd0, t, lambda time, q, qd: a + b * time)
    for c, py in ((free_c, free_py), (driven_c, driven_py)):
        assert np.ptp(c.q, axis=0).max() > 0.01  # it moved
        for field in ("q", "qd", "qdd", "tau"):
            actual, expected = getattr(c, field), getattr(py, field)
            scale = max(1.0, np.abs(expected).max())
            assert np.abs(actual - expected).max() <= 1e-10 * scale, field
    assert not np.allclose(driven_c.q, free_c.q)


def test_c_integration_uses_the_robots_parameters_and_wrench(rng):
    robot = Robot("kr16")
    t = np.linspace(0.0, 0.2, 201)
    f_ext = np.array([0.0, 0.0, -300.0, 0.0, 20.0, 0.0])
    heavy = robot.with_payload(16.0, [0.0, 0.0, 0.1])
    for other, wrench in ((heavy, None), (robot, f_ext)):
        c = simulate(other, np.zeros(6), np.zeros(6), t, f_ext=wrench)
        py = simulate(other, np.zeros(6), np.zeros(6), t, lambda time, q, qd: np.zeros(6),
                      f_ext=wrench)
        np.testing.assert_allclose(c.q, py.q, rtol=0, atol=1e-10)
    plain = simulate(robot, np.zeros(6), np.zeros(6), t)
    assert np.abs(simulate(heavy, np.zeros(6), np.zeros(6), t).q - plain.q).max() > 1e-3


def test_bad_simulation_input_is_rejected():
    robot = Robot("kr16")
    t = np.linspace(0.0, 0.1, 11)
    for kwargs, words in (({"torque": np.zeros((10, 6))}, ("torque", "11 x 6", "(10, 6)")),
                          ({"torque": np.full((11, 6), np.nan)}, ("torque", "finite")),
                          ({"f_ext": [0, 0, 1]}, ("f_ext", "6 finite")),
                          ({"f_ext": [0, 0, np.inf, 0, 0, 0]}, ("f_ext",))):
        with pytest.raises(ValueError) as error:
            simulate(robot, np.zeros(6), np.zeros(6), t, **kwargs)
        for word in words:
            assert word in str(error.value)
    with pytest.raises(ValueError, match="q0"):
        simulate(robot, [0, 0, np.nan, 0, 0, 0], np.zeros(6), t)
