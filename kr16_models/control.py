"""Motion control simulated on the forward dynamics (RK4, :func:`kr16_models.simulation.simulate`).

Four laws, each a callable ``law(t, q, qd) -> tau`` built on a *model* robot (what the controller
believes) and a reference; the *plant* robot the simulation integrates may differ from the model
(a payload it does not know about, ``robot.with_payload(16, [0, 0.08, 0.12])``), which is how
the laws' robustness is compared:

* :class:`ComputedTorque` - joint space, exact linearisation: tau = rne(q, qd, v).
* :class:`PDGravity` - joint-space PD plus gravity compensation (Takegaki and Arimoto).
* :class:`OperationalSpace` - resolved-acceleration control in operational coordinates with the
  roll-pitch-yaw angles as orientation feedback (Luh, Walker and Paul), the law the study concludes
  on, with a damped least-squares inverse of the analytic Jacobian near singularities.
* :class:`ResolvedRate` - Whitney's resolved-rate control: joint velocities from the damped
  inverse of J0, tracked by a velocity loop.

A reference gives the desired motion at any time: :class:`JointReference` (a quintic in joint
space, with its exact Cartesian image) and :class:`LineReference` (a straight line with SLERP
orientation and a quintic time law). The laws are continuous in time: RK4 evaluates them at its
intermediate stages, so the closed loop is integrated to fourth order.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from . import validation
from .ikine_numeric import _pose_error
from .simulation import simulate
from .trajectory import quaternion_to_rotation, quintic
from .urdf import _rotation_rpy


# Orientation coordinates ---------------------------------------------------------------------
def rpy_from_rotation(R) -> np.ndarray:
    """(roll, pitch, yaw) of R = Rz(yaw) Ry(pitch) Rx(roll) as ``pose_rpy`` computes them: (3,).

    At pitch = +-pi/2 (``sqrt(r11^2 + r21^2) < 1e-12``) only roll -+ yaw is defined: roll is
    0 there and yaw = atan2(-r12, r22), as in the kernels and in URDF's convention.
    """
    R = np.asarray(validation.rotations(R, "R", batch=False))
    return np.array(_rotation_rpy(R))


def rpy_rate_matrix(rpy):
    """E(phi) with omega = E(phi) d(phi)/dt, and its partial derivatives (pitch, yaw): three (3, 3).

    Notes
    -----
    For R = Rz(psi) Ry(theta) Rx(phi), omega = Rz Ry e_x phi' + Rz e_y theta' + e_z psi', so

    .. math:: E = \\begin{pmatrix} c_\\psi c_\\theta & -s_\\psi & 0 \\\\ s_\\psi c_\\theta & c_\\psi & 0
              \\\\ -s_\\theta & 0 & 1 \\end{pmatrix},

    singular at theta = +-pi/2 (the representation singularity of the RPY angles).
    """
    _, theta, psi = validation.vector(rpy, 3, "rpy")
    ct, st, cp, sp = np.cos(theta), np.sin(theta), np.cos(psi), np.sin(psi)
    E = np.array([[cp * ct, -sp, 0.0], [sp * ct, cp, 0.0], [-st, 0.0, 1.0]])
    dE_dtheta = np.array([[-cp * st, 0.0, 0.0], [-sp * st, 0.0, 0.0], [-ct, 0.0, 0.0]])
    dE_dpsi = np.array([[-sp * ct, -cp, 0.0], [cp * ct, -sp, 0.0], [0.0, 0.0, 0.0]])
    return E, dE_dtheta, dE_dpsi


def twist_to_rpy(rpy, twist, twist_dot):
    """Operational-coordinate rates from a twist: (x_dot, x_ddot), each (6,).

    Parameters
    ----------
    rpy : (3,)
    twist, twist_dot : (6,)
        (v, omega) and its time derivative, world frame.

    Notes
    -----
    phi' = E^-1 omega and phi'' = E^-1 (omega' - E' phi') with E' = dE/dtheta theta' + dE/dpsi psi'.
    """
    twist = np.asarray(validation.vector(twist, 6, "twist"))
    twist_dot = np.asarray(validation.vector(twist_dot, 6, "twist_dot"))
    E, dE_dtheta, dE_dpsi = rpy_rate_matrix(rpy)
    if abs(np.linalg.det(E)) < 1e-12:
        raise ValueError(f"rpy: pitch {rpy[1]!r} is at the representation singularity of the "
                         "roll-pitch-yaw angles (+-pi/2)")
    rate = np.linalg.solve(E, twist[3:])
    E_dot = dE_dtheta * rate[1] + dE_dpsi * rate[2]
    accel = np.linalg.solve(E, twist_dot[3:] - E_dot @ rate)
    return np.concatenate([twist[:3], rate]), np.concatenate([twist_dot[:3], accel])


def jdot_qd_analytic(robot, q, qd, rpy=None) -> np.ndarray:
    """J_a_dot(q, qd) qd for the operational coordinates (x, y, z, roll, pitch, yaw): (6,).

    Notes
    -----
    J_a = blockdiag(I, E^-1) J0, so x_ddot = J_a qdd + J_a_dot qd with
    J_a_dot qd = blockdiag(I, E^-1) (J0_dot qd - (0, E' phi')) (:func:`twist_to_rpy` at qdd = 0).
    """
    validation.robot(robot)
    q = np.asarray(validation.vector(q, robot.n, "q"))
    qd = np.asarray(validation.vector(qd, robot.n, "qd"))
    rpy = robot.pose_rpy(q)[3:] if rpy is None else np.asarray(validation.vector(rpy, 3, "rpy"))
    twist = robot.jacob0(q) @ qd
    return twist_to_rpy(rpy, twist, robot.jdot_qd(q, qd))[1]


def wrap_angle(angle):
    """Angles wrapped to (-pi, pi]."""
    angle = np.asarray(validation.array(angle, "angle"))
    return np.pi - np.mod(np.pi - angle, 2 * np.pi)


def damped_pinv(J, epsilon=0.04, damping_max=0.04) -> np.ndarray:
    """Damped least-squares inverse J^T (J J^T + lambda^2 I)^-1, damped only near a singularity.

    Parameters
    ----------
    J : ndarray, shape (m, n)
    epsilon : float
        Smallest singular value below which damping starts (the size of the singular region).
    damping_max : float
        lambda at sigma_min = 0.

    Notes
    -----
    lambda^2 = (1 - (sigma_min / epsilon)^2) lambda_max^2 for sigma_min < epsilon, else 0
    (Nakamura and Hanafusa 1986, Chiaverini 1997): the exact inverse away from singularities,
    bounded joint rates |qd| <= |x_dot| / (2 lambda) at them, at the price of a tracking error
    along the lost direction.
    """
    J = np.asarray(validation.array(J, "J", [(None, None)]))
    epsilon = validation.positive(epsilon, "epsilon")
    damping_max = validation.real(damping_max, "damping_max", minimum=0.0)
    U, sigma, Vt = np.linalg.svd(J, full_matrices=False)
    smallest = sigma[-1]
    lam2 = (1 - (smallest / epsilon) ** 2) * damping_max**2 if smallest < epsilon else 0.0
    return (Vt.T * (sigma / (sigma**2 + lam2))) @ U.T


# References ----------------------------------------------------------------------------------
@dataclass(frozen=True)
class Desired:
    """The desired motion at one time.

    ``q, qd, qdd`` (n,) in joint space (None for a purely Cartesian reference); ``T`` (4, 4) the
    tool pose; ``twist``, ``twist_dot`` (6,) its (v, omega) and derivative, world frame.
    """

    T: np.ndarray
    twist: np.ndarray
    twist_dot: np.ndarray
    q: np.ndarray = None
    qd: np.ndarray = None
    qdd: np.ndarray = None


class JointReference:
    """A joint-space quintic from ``q0`` to ``qf`` in ``duration`` (held after), with its tool motion.

    The Cartesian image is exact: T = fkine(q_d), twist = J0 qd_d, twist_dot = J0 qdd_d + J0_dot qd_d.
    """

    def __init__(self, robot, q0, qf, duration):
        validation.robot(robot)
        self.robot = robot
        self.q0 = np.asarray(validation.vector(q0, robot.n, "q0"))
        self.qf = np.asarray(validation.vector(qf, robot.n, "qf"))
        self.duration = validation.positive(duration, "duration")

    def __call__(self, t) -> Desired:
        q, qd, qdd = quintic(self.q0, self.qf, self.duration, t)
        J = self.robot.jacob0(q)
        return Desired(self.robot.fkine(q), J @ qd, J @ qdd + self.robot.jdot_qd(q, qd), q, qd, qdd)


class LineReference:
    """A straight tool line from ``T0`` to ``T1`` in ``duration`` with SLERP orientation (held after).

    Notes
    -----
    s(t) is the quintic 0 -> 1; p = p0 + s (p1 - p0); R = exp(s theta [u]) R0 with theta u the
    world-frame rotation vector of R1 R0^T (the same curve as the SLERP of :func:`ctraj`), so
    omega = s' theta u and omega' = s'' theta u.
    """

    def __init__(self, T0, T1, duration):
        self.T0 = np.asarray(validation.transforms(T0, "T0", batch=False))
        self.T1 = np.asarray(validation.transforms(T1, "T1", batch=False))
        self.duration = validation.positive(duration, "duration")
        self.rotation = _pose_error(self.T1, self.T0)[3:]  # theta u, world frame

    def __call__(self, t) -> Desired:
        s, sd, sdd = (v[0] for v in quintic(np.zeros(1), np.ones(1), self.duration, t))
        T = np.eye(4)
        T[:3, 3] = self.T0[:3, 3] + s * (self.T1[:3, 3] - self.T0[:3, 3])
        angle = np.linalg.norm(self.rotation)
        axis = self.rotation / angle if angle > 0 else np.zeros(3)
        half = s * angle / 2
        T[:3, :3] = quaternion_to_rotation(np.concatenate([[np.cos(half)], np.sin(half) * axis])) @ self.T0[:3, :3]
        delta = self.T1[:3, 3] - self.T0[:3, 3]
        return Desired(T, np.concatenate([sd * delta, sd * self.rotation]),
                       np.concatenate([sdd * delta, sdd * self.rotation]))


# Control laws --------------------------------------------------------------------------------
def _gains(**gains) -> list:
    """Each gain a finite positive number (a zero or negative gain is no feedback)."""
    return [validation.positive(value, name) for name, value in gains.items()]


def _reference(reference):
    if not callable(reference):
        raise TypeError(f"reference: expected a callable reference(t) -> Desired, got "
                        f"{type(reference).__name__}")
    return reference


def _joint_reference(reference, law):
    """The reference, checked to give joint values (a Cartesian line does not)."""
    if _reference(reference)(0.0).q is None:
        raise ValueError(f"reference: {law} needs a reference with joint values (JointReference)")
    return reference


class ComputedTorque:
    """Computed-torque control in joint space.

    Parameters
    ----------
    model : Robot
        The controller's model of the robot.
    reference : callable ``reference(t) -> Desired`` with joint values.
    omega : float
        Natural frequency of the error dynamics (rad/s).
    zeta : float
        Damping ratio (1: critically damped, no overshoot).

    Notes
    -----
    .. math:: \\tau = \\hat M(q) v + \\hat C(q, \\dot q) \\dot q + \\hat Q(q) + \\hat F(\\dot q),\\quad
              v = \\ddot q_d + K_d \\dot e + K_p e,\\quad e = q_d - q,

    with K_p = omega^2, K_d = 2 zeta omega; the model part is one ``rne(q, qd, v)`` call. If the
    model is exact, e'' + K_d e' + K_p e = 0 for every joint. Otherwise the plant accelerates by
    v + eta with eta = M^-1 ((M_hat - M) v + h_hat - h), and e'' + K_d e' + K_p e = -eta: for
    zeta = 1 and zero initial error |e_i(t)| <= sup |eta_i| / omega^2, since the impulse response
    t exp(-omega t) is positive with integral 1 / omega^2.
    """

    def __init__(self, model, reference, omega=20.0, zeta=1.0):
        validation.robot(model, "model")
        self.model, self.reference = model, _joint_reference(reference, "ComputedTorque")
        omega, zeta = _gains(omega=omega, zeta=zeta)
        self.kp, self.kd = omega**2, 2 * zeta * omega

    def command(self, t, q, qd) -> np.ndarray:
        """The commanded acceleration v (rad/s^2)."""
        n = self.model.n
        t = validation.real(t, "t")
        q, qd = validation.vector(q, n, "q"), validation.vector(qd, n, "qd")
        d = self.reference(t)
        return d.qdd + self.kd * (d.qd - qd) + self.kp * (d.q - q)

    def __call__(self, t, q, qd):
        return self.model.rne(q, qd, self.command(t, q, qd))


class PDGravity:
    """PD control with gravity compensation.

    Parameters
    ----------
    model : Robot
    reference : callable ``reference(t) -> Desired`` with joint values.
    omega, zeta : float
        Gains per joint K_p,i = omega^2 M_ii(q_ref), K_d,i = 2 zeta omega M_ii(q_ref), M from the
        model at the reference's start: the joint-by-joint tuning a fixed-gain servo gets.

    Notes
    -----
    .. math:: \\tau = K_p (q_d - q) + K_d (\\dot q_d - \\dot q) + \\hat Q(q)

    For a constant q_d and an exact gravity model, V = qd^T M qd / 2 + e^T K_p e / 2 decreases
    (dV/dt = -qd^T (K_d + F_v) qd - |qd|^T F_c), so the arm settles at q_d (Takegaki and Arimoto,
    1981); with static friction it could stop anywhere with |e_i| <= F_c,i / K_p,i. Along a
    moving reference it lags (no inertial or Coriolis feedforward), and an unmodelled payload's
    weight leaves a steady error K_p^-1 dQ.
    """

    def __init__(self, model, reference, omega=20.0, zeta=1.0):
        validation.robot(model, "model")
        self.model, self.reference = model, _joint_reference(reference, "PDGravity")
        omega, zeta = _gains(omega=omega, zeta=zeta)
        scale = np.diag(model.inertia(reference(0.0).q))
        self.kp, self.kd = omega**2 * scale, 2 * zeta * omega * scale

    def __call__(self, t, q, qd):
        d = self.reference(t)
        return self.kp * (d.q - q) + self.kd * (d.qd - qd) + self.model.gravload(q)


class OperationalSpace:
    """Resolved-acceleration control in operational coordinates, RPY orientation feedback.

    Parameters
    ----------
    model : Robot
    reference : callable ``reference(t) -> Desired`` (pose, twist and its derivative).
    omega, zeta : float
        Error dynamics of each operational coordinate (rad/s, -).
    epsilon, damping_max : float
        :func:`damped_pinv` settings for J_a near singularities.

    Notes
    -----
    With x = (p, roll, pitch, yaw) from ``pose_rpy`` and the analytic Jacobian J_a:

    .. math::
        a = \\ddot x_d + K_d (\\dot x_d - J_a \\dot q) + K_p (x_d - x),\\quad
        \\ddot q_c = J_a^{\\#} (a - \\dot J_a \\dot q),\\quad
        \\tau = \\hat M \\ddot q_c + \\hat C \\dot q + \\hat Q + \\hat F,

    the angle differences wrapped to (-pi, pi]. With an exact model and away from singularities,
    e_x'' + K_d e_x' + K_p e_x = 0 in operational coordinates, so the tool converges on the path
    without an inverse geometric model (Khalil and Dombre, 14.4; Luh, Walker and Paul 1980).
    """

    def __init__(self, model, reference, omega=20.0, zeta=1.0, epsilon=0.04, damping_max=0.04):
        validation.robot(model, "model")
        self.model, self.reference = model, _reference(reference)
        omega, zeta, epsilon, damping_max = _gains(omega=omega, zeta=zeta, epsilon=epsilon,
                                                   damping_max=damping_max)
        self.kp, self.kd = omega**2, 2 * zeta * omega
        self.epsilon, self.damping_max = epsilon, damping_max

    def __call__(self, t, q, qd):
        d = self.reference(t)
        x = self.model.pose_rpy(q)
        rpy_d = rpy_from_rotation(d.T[:3, :3])
        xd_d, xdd_d = twist_to_rpy(rpy_d, d.twist, d.twist_dot)
        error = np.concatenate([d.T[:3, 3] - x[:3], wrap_angle(rpy_d - x[3:])])
        Ja = self.model.jacob_analytic(q)
        a = xdd_d + self.kd * (xd_d - Ja @ qd) + self.kp * error
        qdd = damped_pinv(Ja, self.epsilon, self.damping_max) @ (
            a - jdot_qd_analytic(self.model, q, qd, x[3:]))
        return self.model.rne(q, qd, qdd)


class ResolvedRate:
    """Whitney's resolved-rate control with a damped inverse, over a joint velocity loop.

    Parameters
    ----------
    model : Robot
    reference : callable ``reference(t) -> Desired``.
    gain : float
        Cartesian position/orientation gain K (1/s).
    velocity_gain : float
        Joint velocity loop gain K_v (1/s). The defaults K_v = 2 zeta omega = 40 and
        K = omega / (2 zeta) = 10 give the cascade the characteristic polynomial
        s^2 + K_v s + K_v K = s^2 + 2 zeta omega s + omega^2 of the other laws' defaults
        (omega = 20 rad/s, zeta = 1), so the laws are compared at equal stiffness.
    epsilon, damping_max : float
        :func:`damped_pinv` settings.

    Notes
    -----
    .. math::
        \\dot q_r = J_0^{\\#}(q) (V_d + K e),\\quad e = (p_d - p, \\theta u),\\quad
        \\tau = \\hat M K_v (\\dot q_r - \\dot q) + \\hat C \\dot q + \\hat Q + \\hat F,

    with theta u the rotation vector of R_d R^T (Whitney 1969). The Cartesian loop is first
    order (e' = -K e while the velocity loop keeps up); with an unmodelled load the velocity
    loop lags by M^-1 dQ / K_v and the Cartesian loop leaves a steady error of about
    J M^-1 dQ / (K_v K).
    """

    def __init__(self, model, reference, gain=10.0, velocity_gain=40.0, epsilon=0.04, damping_max=0.04):
        validation.robot(model, "model")
        self.model, self.reference = model, _reference(reference)
        gain, velocity_gain, epsilon, damping_max = _gains(
            gain=gain, velocity_gain=velocity_gain, epsilon=epsilon, damping_max=damping_max)
        self.gain, self.velocity_gain = gain, velocity_gain
        self.epsilon, self.damping_max = epsilon, damping_max

    def rate(self, t, q) -> np.ndarray:
        """The joint velocity q_r the Cartesian loop asks for (rad/s)."""
        t = validation.real(t, "t")
        q = validation.vector(q, self.model.n, "q")
        d = self.reference(t)
        error = _pose_error(d.T, self.model.fkine(q))
        return damped_pinv(self.model.jacob0(q), self.epsilon, self.damping_max) @ (d.twist + self.gain * error)

    def __call__(self, t, q, qd):
        return self.model.rne(q, qd, self.velocity_gain * (self.rate(t, q) - qd))


# Running and scoring -------------------------------------------------------------------------
@dataclass(frozen=True)
class Tracking:
    """A simulated closed-loop motion and its tracking errors.

    Attributes
    ----------
    name : str
    t : ndarray, shape (T,)
    q, qd, qdd, tau : ndarray, shape (T, n)
        Plant motion and the commanded torque.
    position_error : ndarray, shape (T,)
        |p_d - p| of the tool point (m).
    orientation_error : ndarray, shape (T,)
        Angle of R_d R^T (rad).
    joint_error : ndarray, shape (T, n), or None
        q_d - q (rad), for a reference with joint values.
    """

    name: str
    t: np.ndarray
    q: np.ndarray
    qd: np.ndarray
    qdd: np.ndarray
    tau: np.ndarray
    position_error: np.ndarray
    orientation_error: np.ndarray
    joint_error: np.ndarray = None

    def summary(self) -> dict:
        """Peak and final errors: position in mm, orientation in deg, joints in deg."""
        row = {"law": self.name,
               "max position error (mm)": 1e3 * float(np.max(self.position_error)),
               "final position error (mm)": 1e3 * float(self.position_error[-1]),
               "max orientation error (deg)": float(np.degrees(np.max(self.orientation_error)))}
        if self.joint_error is not None:
            row["max joint error (deg)"] = float(np.degrees(np.max(np.abs(self.joint_error))))
        return row


def track(plant, law, reference, t, q0, qd0=None, name=None) -> Tracking:
    """Simulate ``law`` driving ``plant`` from (q0, qd0) over ``t`` and measure how it follows ``reference``.

    Parameters
    ----------
    plant : Robot
        The robot integrated (may differ from the law's model).
    law : callable ``law(t, q, qd) -> tau``
    reference : callable ``reference(t) -> Desired``
    t : array_like, shape (T,)
        Sample times (s); the RK4 step is their spacing.
    q0, qd0 : array_like, shape (n,)
        Initial state (qd0 zero by default).
    """
    validation.robot(plant, "plant")
    if not callable(law):
        raise TypeError(f"law: expected a callable law(t, q, qd) -> tau, got "
                        f"{type(law).__name__}")
    _reference(reference)
    t = np.asarray(validation.array(t, "t", [(None,)]))
    motion = simulate(plant, q0, np.zeros(plant.n) if qd0 is None else qd0, t, torque=law)
    T = plant.fkine(motion.q)
    desired = [reference(time) for time in t]
    position = np.array([np.linalg.norm(d.T[:3, 3] - Tk[:3, 3]) for d, Tk in zip(desired, T)])
    orientation = np.array([np.linalg.norm(_pose_error(d.T, Tk)[3:]) for d, Tk in zip(desired, T)])
    joint = None
    if desired[0].q is not None:
        joint = np.array([d.q for d in desired]) - motion.q
    return Tracking(name or type(law).__name__, t, motion.q, motion.qd, motion.qdd, motion.tau,
                    position, orientation, joint)

