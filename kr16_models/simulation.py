"""Simulation of the forward dynamics: fixed-step fourth-order Runge-Kutta.

The state is (q, qd); each step evaluates the compiled forward-dynamics kernel four times. With
no torque or sampled torques the whole integration runs in C (:mod:`kr16_models._integrate`);
a torque function of the state (a control law) is called from Python at each stage.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from . import _compiled, validation

_integrate = _compiled("_integrate")


@dataclass(frozen=True)
class Trajectory:
    """A simulated motion: times (T,), and q, qd, qdd, tau of shape (T, n)."""

    t: np.ndarray
    q: np.ndarray
    qd: np.ndarray
    qdd: np.ndarray
    tau: np.ndarray


def simulate(robot, q0, qd0, t, torque=None, f_ext=None) -> Trajectory:
    """Integrate ``M qdd + C qd + Q + friction = tau + J^T f_ext`` with RK4.

    Parameters
    ----------
    robot : Robot
    q0, qd0 : array_like, shape (n,)
        Initial state (rad, rad/s).
    t : array_like, shape (T,)
        Increasing sample times (s); the step is the spacing between them.
    torque : callable ``torque(t, q, qd) -> (n,)``, or array_like (T, n), optional
        Applied joint torques (N m): a function of time and state (called at every RK4
        stage), or samples at the times ``t``, linear in between (integrated in C); zero (a
        robot left to itself, integrated in C) by default.
    f_ext : array_like, shape (6,), optional
        Constant wrench on the tool (world frame).

    Returns
    -------
    Trajectory
    """
    validation.robot(robot)
    n = robot.n
    t = np.asarray(validation.array(t, "t", [(None,)]))
    if t.size < 2 or np.any(np.diff(t) <= 0):
        raise ValueError(f"t: expected an increasing 1-D array of at least 2 times, got shape {t.shape}")
    validation.result_size(t.size, 8 * (4 * n + 1), "t", "the simulation")
    q = np.array(validation.vector(q0, n, "q0"), dtype=float)
    qd = np.array(validation.vector(qd0, n, "qd0"), dtype=float)
    wrench = np.zeros(6) if f_ext is None else np.asarray(validation.vector(f_ext, 6, "f_ext"))
    if not callable(torque):
        return _simulate_in_c(robot, q, qd, t, torque, wrench)

    def derivative(time, q, qd):
        try:
            tau = np.asarray(validation.vector(torque(time, q, qd), n, "torque"))
        except (TypeError, ValueError) as error:
            raise type(error)(f"{error} (returned by the torque function at t = {time:g} s)") \
                from None
        return qd, robot.accel(q, qd, tau, wrench), tau

    Q, QD, QDD, TAU = (np.empty((t.size, n)) for _ in range(4))
    for k, time in enumerate(t):
        _, qdd, tau = derivative(time, q, qd)
        Q[k], QD[k], QDD[k], TAU[k] = q, qd, qdd, tau
        if k == t.size - 1:
            break
        h = t[k + 1] - time
        k1q, k1v = qd, qdd
        k2q, k2v, _ = derivative(time + h / 2, q + h / 2 * k1q, qd + h / 2 * k1v)
        k3q, k3v, _ = derivative(time + h / 2, q + h / 2 * k2q, qd + h / 2 * k2v)
        k4q, k4v, _ = derivative(time + h, q + h * k3q, qd + h * k3v)
        q = q + h / 6 * (k1q + 2 * k2q + 2 * k3q + k4q)
        qd = qd + h / 6 * (k1v + 2 * k2v + 2 * k3v + k4v)
    return Trajectory(t, Q, QD, QDD, TAU)


def _simulate_in_c(robot, q, qd, t, torque, wrench) -> Trajectory:
    """RK4 in C over the kernel that takes the parameters at run time."""
    n = robot.n
    if torque is None:
        tau = np.zeros((t.size, n))
    else:
        try:
            tau = np.array(validation.array(torque, "torque", [(t.size, n)]), dtype=float)
        except ValueError as error:
            raise ValueError(f"{error} (a function or {t.size} x {n} samples, one row per "
                             "time)") from None
    Q, QD, QDD, failed = _integrate.rk4(robot._kernels.CAPSULES["accel"], q, qd, t, tau, wrench,
                                        robot._parameters, robot._gravity0, robot._base,
                                        robot._tool)
    if failed >= 0:
        raise ValueError(f"simulate: the acceleration is not finite at t = {t[failed]:g} s "
                         "(M(q) not positive definite, or the motion diverged); check the "
                         "dynamic parameters and the step")
    return Trajectory(t, Q, QD, QDD, tau)
