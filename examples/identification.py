"""Identify the KR 16-2's base dynamic parameters from simulated measurements.

    python examples/identification.py

The torques are linear in the 14 standard parameters per link, tau = Y(q, qd, qdd) pi; only
the base parameters (independent combinations of them) can be identified. This example
simulates torque measurements with noise along random exciting states, fits the base
parameters by least squares and compares them with the true ones.
"""

import numpy as np

from kr16_models import KR16
from kr16_models.identification import base_parameters, identify


def main(samples: int = 400, noise_nm: float = 0.5, seed: int = 1) -> float:
    """Run the identification; return the largest error of the predicted torques (N m) on
    fresh states, relative to the torques' scale."""
    robot = KR16()
    rng = np.random.default_rng(seed)
    base = base_parameters(robot)
    print(f"{robot.name}: {robot.parameters.size} standard parameters, {base.rank} base parameters")

    # Exciting states: random positions within the limits, speeds and accelerations up to
    # half the axis limits (a real experiment uses optimised periodic trajectories).
    q = robot.random_q(samples, rng)
    qd = rng.uniform(-0.5, 0.5, q.shape) * robot.qd_max
    qdd = rng.uniform(-0.5, 0.5, q.shape) * robot.qdd_max
    tau = robot.rne(q, qd, qdd) + rng.normal(0.0, noise_nm, q.shape)

    fit = identify(robot, q, qd, qdd, tau, base)
    print("\n".join(fit.report().splitlines()[:4]))
    truth = base.project(robot.parameters.ravel())
    worst = np.argmax(np.abs(fit.beta - truth) / (fit.standard_deviation + 1e-300))
    print(f"largest error of an estimate: {abs(fit.beta[worst] - truth[worst]) / fit.standard_deviation[worst]:.1f} standard deviations")

    # The identified model predicts the torques of states it has not seen.
    q2 = robot.random_q(100, rng)
    qd2 = rng.uniform(-0.5, 0.5, q2.shape) * robot.qd_max
    qdd2 = rng.uniform(-0.5, 0.5, q2.shape) * robot.qdd_max
    predicted = base.reduce(robot.regressor(q2, qd2, qdd2)) @ fit.beta
    actual = robot.rne(q2, qd2, qdd2)
    error = float(np.abs(predicted - actual).max() / np.abs(actual).max())
    print(f"prediction error on fresh states: {error:.2e} of the largest torque")
    return error


if __name__ == "__main__":
    main()
