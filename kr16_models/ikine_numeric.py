"""Numeric inverse kinematics: Levenberg-Marquardt on the compiled Jacobian, with joint limits.

Serves any arm (the closed form needs a spherical wrist). The pose error is the 6-vector
e = (p* - p, theta u) with theta u the axis-angle of R* R^T, both in the world frame, so that
J0 maps joint steps to it to first order; each step solves (J^T J + lambda I) dq = J^T e and
projects q back into the joint limits.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from . import validation


@dataclass(frozen=True)
class NumericSolution:
    q: np.ndarray          # (n,) the last iterate, within the joint limits
    success: bool          # position error <= tol_position and rotation error <= tol_rotation
    iterations: int
    position_error: float  # m
    rotation_error: float  # rad


def pose_error(T_target, T) -> np.ndarray:
    """(p* - p, theta u) with R* R^T = exp(theta [u]x): the world-frame twist taking T to T*.

    Both must be rigid transforms (4, 4), checked as the robot's base and tool are.
    """
    return _pose_error(np.asarray(validation.transforms(T_target, "T_target", batch=False)),
                       np.asarray(validation.transforms(T, "T", batch=False)))


def _pose_error(T_target, T) -> np.ndarray:
    """:func:`pose_error` of two rigid transforms, unchecked: the inner loop of
    :func:`ikine_lm` and of the controllers, whose poses are checked once or come from
    ``fkine``."""
    R_err = T_target[:3, :3] @ T[:3, :3].T
    cos_theta = np.clip((np.trace(R_err) - 1) / 2, -1.0, 1.0)
    theta = np.arccos(cos_theta)
    axis = np.array([R_err[2, 1] - R_err[1, 2], R_err[0, 2] - R_err[2, 0], R_err[1, 0] - R_err[0, 1]])
    if theta < 1e-7:
        rotation = axis / 2  # theta u ~ vee(R - R^T) / 2 for small angles
    elif np.pi - theta < 1e-6:
        # Near pi: u from the diagonal of (R + I) / 2 = u u^T.
        M = (R_err + np.eye(3)) / 2
        u = M[:, int(np.argmax(np.diag(M)))]
        rotation = theta * u / np.linalg.norm(u)
    else:
        rotation = theta * axis / (2 * np.sin(theta))
    return np.concatenate([T_target[:3, 3] - T[:3, 3], rotation])


def ikine_lm(robot, T, q0=None, max_iterations=200, tol_position=1e-10, tol_rotation=1e-10,
             damping=1e-3) -> NumericSolution:
    """Solve fkine(q) = T from ``q0`` (default: the middle of the joint ranges).

    Levenberg-Marquardt with an adaptive damping: a step that reduces the error is taken and
    the damping decreased, otherwise the damping grows (robust near singularities).

    Parameters
    ----------
    robot : Robot
    T : array_like, (4, 4)
        A rigid transform (the check of the robot's ``base`` and ``tool``).
    q0 : array_like, (n,), optional
        Finite real start configuration, clipped into the joint limits.
    max_iterations : int
        At least 1.
    tol_position, tol_rotation : float
        Positive: the solution is a success when ``|p* - p| <= tol_position`` (m) and the
        rotation angle of ``R* R^T`` is at most ``tol_rotation`` (rad), both measured on
        ``fkine`` of the returned q.
    damping : float
        Positive initial damping.
    """
    validation.robot(robot)
    T = np.asarray(validation.transforms(T, "T", batch=False))
    max_iterations = validation.integer(max_iterations, "max_iterations", minimum=1,
                                        maximum=10**7)
    tol_position = validation.positive(tol_position, "tol_position")
    tol_rotation = validation.positive(tol_rotation, "tol_rotation")
    damping = validation.positive(damping, "damping")
    low = np.where(np.isfinite(robot.q_min), robot.q_min, -np.inf)
    high = np.where(np.isfinite(robot.q_max), robot.q_max, np.inf)
    if q0 is None:
        bounded = np.isfinite(low) & np.isfinite(high)
        q = np.where(bounded, (np.where(bounded, low, 0) + np.where(bounded, high, 0)) / 2, 0.0)
    else:
        q = np.clip(np.asarray(validation.vector(q0, robot.n, "q0")), low, high)
    error = _pose_error(T, robot.fkine(q))
    cost = error @ error
    lam = damping
    iteration = 0
    for iteration in range(1, max_iterations + 1):
        if np.linalg.norm(error[:3]) <= tol_position and np.linalg.norm(error[3:]) <= tol_rotation:
            break
        J = robot.jacob0(q)
        A = J.T @ J
        step = np.linalg.solve(A + lam * np.diag(np.diag(A) + 1e-9), J.T @ error)
        candidate = np.clip(q + step, low, high)
        candidate_error = _pose_error(T, robot.fkine(candidate))
        candidate_cost = candidate_error @ candidate_error
        if candidate_cost < cost:
            q, error, cost = candidate, candidate_error, candidate_cost
            lam = max(lam / 10, 1e-12)
        else:
            lam = min(lam * 10, 1e8)
    position, rotation = float(np.linalg.norm(error[:3])), float(np.linalg.norm(error[3:]))
    return NumericSolution(q, position <= tol_position and rotation <= tol_rotation, iteration,
                           position, rotation)
