"""Reference kinematics of a serial arm, written from the textbook equations in plain numpy.

This module is the numeric reference the generated kernels are checked against: it shares no
code with ``generator/`` or ``generated/`` and favours readability over speed. Every function
takes one state (``q`` of shape ``(n,)``) and returns full float64 arrays.

Conventions (see :mod:`kr16_models.model`)
------------------------------------------
* ``q`` are the controller's axis values. Revolute joint: DH angle ``theta_i + sign_i q_i``;
  prismatic joint: DH offset ``d_i + sign_i q_i``.
* Standard DH: ``T_(i-1)_i = Rz(theta) Tz(d) Tx(a) Rx(alpha)``; joint ``i`` moves about
  ``z_(i-1)`` through ``O_(i-1)``.
* Modified DH (Khalil-Kleinfinger / Craig): ``T_(i-1)_i = Rx(alpha) Tx(a) Rz(theta) Tz(d)``;
  joint ``i`` moves about ``z_i`` through ``O_i``.
* World pose of the tool: ``base @ T_0_n(q) @ tool``; link frames: ``base @ T_0_i(q)``.
* A Jacobian ``J`` is 6 x n: rows 0-2 the linear velocity of the tool point (the origin of the
  tool frame, m/s), rows 3-5 the angular velocity (rad/s), per unit axis rate ``qd``. The sign
  of each axis is inside ``J``.

References
----------
.. [1] W. Khalil and E. Dombre, *Modeling, Identification and Control of Robots*, Hermes
   Penton, 2002, ch. 3 (geometric model), 5 (kinematic model) and 9 (dynamic model).
.. [2] J. J. Craig, *Introduction to Robotics: Mechanics and Control*, 3rd ed., Pearson, 2005,
   ch. 3, 5 and 6.
.. [3] B. Siciliano, L. Sciavicco, L. Villani and G. Oriolo, *Robotics: Modelling, Planning and
   Control*, Springer, 2009, sec. 2.4 (Euler angles), 3.1 (geometric Jacobian) and 3.6
   (analytic Jacobian).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .. import validation

#: Below this value of ``sqrt(r11^2 + r21^2)`` (= ``|cos(pitch)|``) :func:`rpy_from_rotation`
#: treats the rotation as singular (pitch = +-pi/2) and sets roll to zero.
RPY_SINGULAR_TOLERANCE = 1e-12


# --------------------------------------------------------------------------------------------
# Elementary transforms
# --------------------------------------------------------------------------------------------

def _rot_x(angle):
    c, s = np.cos(angle), np.sin(angle)
    return np.array([[1.0, 0.0, 0.0, 0.0],
                     [0.0, c, -s, 0.0],
                     [0.0, s, c, 0.0],
                     [0.0, 0.0, 0.0, 1.0]])


def _rot_z(angle):
    c, s = np.cos(angle), np.sin(angle)
    return np.array([[c, -s, 0.0, 0.0],
                     [s, c, 0.0, 0.0],
                     [0.0, 0.0, 1.0, 0.0],
                     [0.0, 0.0, 0.0, 1.0]])


def _trans(x, y, z):
    T = np.eye(4)
    T[:3, 3] = (x, y, z)
    return T


def cross(u, v):
    """Cross product of two 3-vectors (``np.cross`` is ten times slower on tiny arrays)."""
    u, v = validation.vector(u, 3, "u"), validation.vector(v, 3, "v")
    return np.array([u[1] * v[2] - u[2] * v[1],
                     u[2] * v[0] - u[0] * v[2],
                     u[0] * v[1] - u[1] * v[0]])


def dh_transform(convention, a, alpha, d, theta):
    """Homogeneous transform of one DH row.

    Parameters
    ----------
    convention : {"standard", "modified"}
        DH convention of the row.
    a, d : float
        Link length and offset (m).
    alpha, theta : float
        Link twist and joint angle (rad).

    Returns
    -------
    T : ndarray, shape (4, 4)
        ``T_(i-1)_i``, the pose of frame ``i`` in frame ``i-1``.

    Notes
    -----
    Standard (distal) DH [3]_:

    .. math:: {}^{i-1}T_i = R_z(\\theta) T_z(d) T_x(a) R_x(\\alpha)

    Modified (proximal, Khalil-Kleinfinger / Craig) DH [1]_ [2]_, with the row holding
    :math:`\\alpha_{i-1}, a_{i-1}`:

    .. math:: {}^{i-1}T_i = R_x(\\alpha) T_x(a) R_z(\\theta) T_z(d)

    Examples
    --------
    >>> T = dh_transform("standard", 1.0, 0.0, 0.5, np.pi / 2)
    >>> np.round(T[:3, 3], 12).tolist()
    [0.0, 1.0, 0.5]
    """
    convention = validation.choice(convention, "convention", ("standard", "modified"))
    a, alpha, d, theta = (validation.real(value, name) for value, name in
                          ((a, "a"), (alpha, "alpha"), (d, "d"), (theta, "theta")))
    if convention == "standard":
        return _rot_z(theta) @ _trans(0.0, 0.0, d) @ _trans(a, 0.0, 0.0) @ _rot_x(alpha)
    if convention == "modified":
        return _rot_x(alpha) @ _trans(a, 0.0, 0.0) @ _rot_z(theta) @ _trans(0.0, 0.0, d)
    raise ValueError(f"convention: expected 'standard' or 'modified', got {convention!r}")


def _check_q(model, q, name="q"):
    return np.asarray(validation.vector(q, model.n, name))


def joint_transforms(model, q):
    """The DH transforms of all rows at the axis values ``q``.

    Parameters
    ----------
    model : RobotModel
    q : ndarray, shape (n,)
        Axis values (rad or m).

    Returns
    -------
    T : ndarray, shape (n, 4, 4)
        ``T[i]`` is ``T_i_(i+1)`` (0-based), the pose of DH frame ``i+1`` in DH frame ``i``.

    Notes
    -----
    Revolute joint: :math:`\\theta = \\theta_i + s_i q_i`; prismatic joint:
    :math:`d = d_i + s_i q_i`, where :math:`s_i` is ``model.sign[i]``.
    """
    validation.model(model)
    q = _check_q(model, q)
    transforms = np.empty((model.n, 4, 4))
    if model.convention == "chain":
        for i in range(model.n):
            transforms[i] = model.origins[i] @ chain_motion(model.joint_types[i],
                                                            model.axes[i], q[i])
        return transforms
    for i in range(model.n):
        theta, d = model.theta[i], model.d[i]
        if model.joint_types[i] == "revolute":
            theta = theta + model.sign[i] * q[i]
        elif model.joint_types[i] == "prismatic":
            d = d + model.sign[i] * q[i]
        else:
            raise ValueError(f"joint_types[{i}]: unknown joint type {model.joint_types[i]!r}")
        transforms[i] = dh_transform(model.convention, model.a[i], model.alpha[i], d, theta)
    return transforms


def chain_motion(joint_type, axis, value):
    """The motion of a chain-form joint: rotation by ``value`` about the unit ``axis``
    (Rodrigues) or translation by ``value`` along it.

    Parameters
    ----------
    joint_type : {"revolute", "prismatic"}
    axis : ndarray, shape (3,)
        Unit axis in the joint frame.
    value : float
        Joint value (rad or m).

    Returns
    -------
    X : ndarray, shape (4, 4)

    Notes
    -----
    .. math:: R = \\cos q\\, I + \\sin q\\, [u]_\\times + (1 - \\cos q)\\, u u^T
    """
    joint_type = validation.choice(joint_type, "joint_type", ("revolute", "prismatic"))
    u = validation.vector(axis, 3, "axis")
    if abs(float(np.linalg.norm(u)) - 1.0) > 1e-9:
        raise ValueError(f"axis: expected a unit vector, got {u.tolist()} "
                         f"(norm {float(np.linalg.norm(u))!r})")
    value = validation.real(value, "value")
    X = np.eye(4)
    if joint_type == "prismatic":
        X[:3, 3] = value * u
        return X
    c, s = np.cos(value), np.sin(value)
    cross_matrix = np.array([[0.0, -u[2], u[1]], [u[2], 0.0, -u[0]], [-u[1], u[0], 0.0]])
    X[:3, :3] = c * np.eye(3) + s * cross_matrix + (1.0 - c) * np.outer(u, u)
    return X


def base_frames(model, q):
    """Poses of DH frames 0..n in frame 0 (the base frame of the DH chain).

    Parameters
    ----------
    model : RobotModel
    q : ndarray, shape (n,)
        Axis values (rad or m).

    Returns
    -------
    T : ndarray, shape (n + 1, 4, 4)
        ``T[i]`` is ``T_0_i``; ``T[0]`` is the identity.

    Notes
    -----
    .. math:: {}^0T_i = {}^0T_1 \\, {}^1T_2 \\cdots {}^{i-1}T_i
    """
    validation.model(model)
    frames = np.empty((model.n + 1, 4, 4))
    frames[0] = np.eye(4)
    for i, T in enumerate(joint_transforms(model, q)):
        frames[i + 1] = frames[i] @ T
    return frames


def link_frames(model, q):
    """World poses of the DH link frames 1..n (before the tool).

    Parameters
    ----------
    model : RobotModel
    q : ndarray, shape (n,)
        Axis values (rad or m).

    Returns
    -------
    T : ndarray, shape (n, 4, 4)
        ``T[i]`` is ``base @ T_0_(i+1)`` (0-based: the frame of link ``i+1``).
    """
    validation.model(model)
    return model.base @ base_frames(model, q)[1:]


def fkine(model, q):
    """World pose of the tool.

    Parameters
    ----------
    model : RobotModel
    q : ndarray, shape (n,)
        Axis values (rad or m).

    Returns
    -------
    T : ndarray, shape (4, 4)
        Pose of the tool frame in the world frame (m).

    Notes
    -----
    .. math:: T = T_{base} \\, {}^0T_n(q) \\, T_{tool}
    """
    validation.model(model)
    return model.base @ base_frames(model, q)[-1] @ model.tool


# --------------------------------------------------------------------------------------------
# Jacobians
# --------------------------------------------------------------------------------------------

def joint_axes(model, frames):
    """Axis direction and a point on the axis of every joint, from the frames ``T_0_i``.

    Parameters
    ----------
    model : RobotModel
    frames : ndarray, shape (n + 1, 4, 4)
        ``T_0_i`` for i = 0..n, as returned by :func:`base_frames`.

    Returns
    -------
    axes, points : ndarray, shape (n, 3)
        Unit axis ``z`` of the DH frame that joint ``i`` moves about, and that frame's origin,
        in the coordinates of ``frames``. Standard DH: frame ``i-1``; modified: frame ``i``;
        chain form: the joint's own axis in frame ``i``. The axis sign of the controller is
        *not* applied.
    """
    validation.model(model)
    frames = validation.array(frames, "frames", [(model.n + 1, 4, 4)])
    if model.convention == "chain":  # the joint's own axis in frame i, at O_i
        selected = frames[1:model.n + 1]
        axes = np.einsum("nij,nj->ni", selected[:, :3, :3], model.axes)
        return axes, selected[:, :3, 3].copy()
    offset = 0 if model.convention == "standard" else 1
    selected = frames[offset:offset + model.n]
    return selected[:, :3, 2].copy(), selected[:, :3, 3].copy()


def jacob0(model, q):
    """Geometric Jacobian of the tool point in the world frame.

    Parameters
    ----------
    model : RobotModel
    q : ndarray, shape (n,)
        Axis values (rad or m).

    Returns
    -------
    J : ndarray, shape (6, n)
        ``[v; omega] = J qd``: linear velocity of the tool point (m/s) and angular velocity of
        the tool (rad/s), both in world coordinates, per unit axis rate.

    Notes
    -----
    Cross-product rule [3]_ (eq. 3.30), with ``z_i``, ``p_i`` the axis and a point on the axis
    of joint ``i`` (see :func:`joint_axes`), ``p`` the tool point and ``s_i`` the axis sign:

    .. math::
        J_i = s_i \\begin{bmatrix} z_i \\times (p - p_i) \\\\ z_i \\end{bmatrix}
        \\text{ (revolute)}, \\qquad
        J_i = s_i \\begin{bmatrix} z_i \\\\ 0 \\end{bmatrix} \\text{ (prismatic)}
    """
    validation.model(model)
    frames = model.base @ base_frames(model, q)
    tool_point = (frames[-1] @ model.tool)[:3, 3]
    axes, points = joint_axes(model, frames)
    J = np.zeros((6, model.n))
    for i in range(model.n):
        if model.joint_types[i] == "revolute":
            J[:3, i] = cross(axes[i], tool_point - points[i])
            J[3:, i] = axes[i]
        else:
            J[:3, i] = axes[i]
        J[:, i] *= model.sign[i]
    return J


def jacobe(model, q):
    """Geometric Jacobian of the tool point in the tool frame.

    Parameters
    ----------
    model : RobotModel
    q : ndarray, shape (n,)
        Axis values (rad or m).

    Returns
    -------
    J : ndarray, shape (6, n)
        Linear velocity of the tool point (m/s) and angular velocity (rad/s), both expressed in
        the tool frame, per unit axis rate.

    Notes
    -----
    .. math:: J_e = \\begin{bmatrix} R^T & 0 \\\\ 0 & R^T \\end{bmatrix} J_0,

    with :math:`R` the rotation of the tool in the world frame.
    """
    validation.model(model)
    R = fkine(model, q)[:3, :3]
    J = jacob0(model, q)
    return np.vstack([R.T @ J[:3], R.T @ J[3:]])


def rpy_from_rotation(R):
    """Roll, pitch and yaw angles of a rotation matrix.

    Parameters
    ----------
    R : ndarray, shape (3, 3)
        Rotation matrix.

    Returns
    -------
    rpy : ndarray, shape (3,)
        ``(roll, pitch, yaw)`` (rad), with ``R = Rz(yaw) Ry(pitch) Rx(roll)``, i.e. rotations
        about the fixed axes x, then y, then z. ``pitch`` is in ``[-pi/2, pi/2]``, roll and yaw
        in ``(-pi, pi]``.

    Notes
    -----
    Regular case [3]_ (eq. 2.23):

    .. math::
        \\text{yaw} = \\operatorname{atan2}(r_{21}, r_{11}), \\quad
        \\text{pitch} = \\operatorname{atan2}(-r_{31}, \\sqrt{r_{11}^2 + r_{21}^2}), \\quad
        \\text{roll} = \\operatorname{atan2}(r_{32}, r_{33})

    Singular case, :math:`\\sqrt{r_{11}^2 + r_{21}^2} <` :data:`RPY_SINGULAR_TOLERANCE`
    (pitch = +-pi/2): only roll - yaw (pitch = pi/2) or roll + yaw (pitch = -pi/2) is defined.
    Roll is set to zero; then in both cases :math:`r_{12} = -\\sin(\\text{yaw})` and
    :math:`r_{22} = \\cos(\\text{yaw})`, so :math:`\\text{yaw} = \\operatorname{atan2}(-r_{12},
    r_{22})`.

    Examples
    --------
    >>> R = np.array([[0.0, -1.0, 0.0], [1.0, 0.0, 0.0], [0.0, 0.0, 1.0]])   # Rz(pi/2)
    >>> np.round(np.degrees(rpy_from_rotation(R)), 9) + 0.0
    array([ 0.,  0., 90.])
    """
    R = np.asarray(validation.rotations(R, "R", batch=False))
    cos_pitch = np.hypot(R[0, 0], R[1, 0])
    pitch = np.arctan2(-R[2, 0], cos_pitch)
    if cos_pitch < RPY_SINGULAR_TOLERANCE:
        return np.array([0.0, pitch, np.arctan2(-R[0, 1], R[1, 1])])
    return np.array([np.arctan2(R[2, 1], R[2, 2]), pitch, np.arctan2(R[1, 0], R[0, 0])])


def rpy_rate_matrix(rpy):
    """Map from roll-pitch-yaw rates to the angular velocity, ``omega = E(phi) phidot``.

    Parameters
    ----------
    rpy : ndarray, shape (3,)
        ``(roll, pitch, yaw)`` (rad), ``R = Rz(yaw) Ry(pitch) Rx(roll)``.

    Returns
    -------
    E : ndarray, shape (3, 3)
        Columns multiply ``(roll_dot, pitch_dot, yaw_dot)``; ``omega`` in the fixed frame.

    Notes
    -----
    With :math:`c_\\bullet, s_\\bullet` the cosine and sine of pitch (p) and yaw (y):

    .. math::
        \\omega = \\dot{\\text{yaw}}\\, e_z + \\dot{\\text{pitch}}\\, R_z e_y
                + \\dot{\\text{roll}}\\, R_z R_y e_x, \\qquad
        E = \\begin{bmatrix} c_y c_p & -s_y & 0 \\\\ s_y c_p & c_y & 0 \\\\ -s_p & 0 & 1
            \\end{bmatrix},

    singular (:math:`\\det E = c_p = 0`) at pitch = +-pi/2.
    """
    _, pitch, yaw = validation.vector(rpy, 3, "rpy")
    cp, sp = np.cos(pitch), np.sin(pitch)
    cy, sy = np.cos(yaw), np.sin(yaw)
    return np.array([[cy * cp, -sy, 0.0],
                     [sy * cp, cy, 0.0],
                     [-sp, 0.0, 1.0]])


def jacob_analytic(model, q):
    """Analytic Jacobian for the operational coordinates (x, y, z, roll, pitch, yaw).

    Parameters
    ----------
    model : RobotModel
    q : ndarray, shape (n,)
        Axis values (rad or m).

    Returns
    -------
    J_a : ndarray, shape (6, n)
        Rows: rates of the world position of the tool point (m/s), then of
        ``(roll, pitch, yaw)`` of the tool (rad/s) as returned by :func:`rpy_from_rotation`.

    Notes
    -----
    [3]_ (eq. 3.66), with :math:`E(\\phi)` from :func:`rpy_rate_matrix`:

    .. math:: J_a = \\begin{bmatrix} I & 0 \\\\ 0 & E(\\phi)^{-1} \\end{bmatrix} J_0

    Undefined at pitch = +-pi/2 (``E`` singular; numpy raises ``LinAlgError`` there).
    """
    validation.model(model)
    T = fkine(model, q)
    J = jacob0(model, q)
    E = rpy_rate_matrix(rpy_from_rotation(T[:3, :3]))
    return np.vstack([J[:3], np.linalg.solve(E, J[3:])])


# --------------------------------------------------------------------------------------------
# Velocity and acceleration propagation
# --------------------------------------------------------------------------------------------

@dataclass(frozen=True)
class LinkMotion:
    """Velocities and accelerations of the links, in frame 0 coordinates.

    Attributes
    ----------
    frames : ndarray, shape (n + 1, 4, 4)
        ``T_0_i`` for i = 0..n.
    axes, axis_points : ndarray, shape (n, 3)
        Axis and a point on the axis of each joint (see :func:`joint_axes`).
    omega, omega_dot : ndarray, shape (n, 3)
        Angular velocity (rad/s) and acceleration (rad/s^2) of link i+1.
    velocity, acceleration : ndarray, shape (n, 3)
        Linear velocity (m/s) and acceleration (m/s^2) of the origin of DH frame i+1.
    """

    frames: np.ndarray
    axes: np.ndarray
    axis_points: np.ndarray
    omega: np.ndarray
    omega_dot: np.ndarray
    velocity: np.ndarray
    acceleration: np.ndarray


def propagate_motion(model, q, qd, qdd, base_acceleration=(0.0, 0.0, 0.0)):
    """Outward recursion of link velocities and accelerations.

    Parameters
    ----------
    model : RobotModel
    q, qd, qdd : ndarray, shape (n,)
        Axis values (rad or m), rates (rad/s or m/s) and accelerations (rad/s^2 or m/s^2).
    base_acceleration : array_like, shape (3,)
        Linear acceleration of the origin of frame 0, in frame 0 (m/s^2). The Newton-Euler
        algorithm passes ``-g`` here to account for gravity.

    Returns
    -------
    LinkMotion
        Everything in frame 0 coordinates.

    Notes
    -----
    With :math:`z_i` the axis of joint i (:func:`joint_axes`), :math:`s_i` the axis sign,
    :math:`\\sigma_i = 1` for a revolute and 0 for a prismatic joint, and
    :math:`r_i = O_i - O_{i-1}` [1]_ (eq. 9.18-9.21), [2]_ (eq. 6.45-6.47):

    .. math::
        \\omega_i &= \\omega_{i-1} + \\sigma_i s_i \\dot q_i z_i \\\\
        \\dot\\omega_i &= \\dot\\omega_{i-1}
            + \\sigma_i (s_i \\ddot q_i z_i + \\omega_{i-1} \\times s_i \\dot q_i z_i) \\\\
        \\dot v_i &= \\dot v_{i-1} + \\dot\\omega_c \\times r_i
            + \\omega_c \\times (\\omega_c \\times r_i)
            + (1 - \\sigma_i)(2\\, \\omega_i \\times s_i \\dot q_i z_i + s_i \\ddot q_i z_i)

    where :math:`\\omega_c` is the angular velocity of the link :math:`r_i` is fixed to: link
    ``i`` in standard DH (``O_(i-1)`` lies on the axis, ``O_i`` turns with link i), link ``i-1``
    in modified DH (``O_i`` lies on the axis, so it is carried by link i-1). For a prismatic
    joint both are the same.
    """
    validation.model(model)
    q = _check_q(model, q)
    qd = _check_q(model, qd, "qd")
    qdd = _check_q(model, qdd, "qdd")
    frames = base_frames(model, q)
    axes, points = joint_axes(model, frames)
    n = model.n
    omega, omega_dot = np.zeros((n, 3)), np.zeros((n, 3))
    velocity, acceleration = np.zeros((n, 3)), np.zeros((n, 3))
    w_prev, dw_prev = np.zeros(3), np.zeros(3)
    v_prev = np.zeros(3)
    a_prev = np.asarray(validation.vector(base_acceleration, 3, "base_acceleration"))
    for i in range(n):
        z = axes[i]
        rate, accel = model.sign[i] * qd[i], model.sign[i] * qdd[i]
        r = frames[i + 1, :3, 3] - frames[i, :3, 3]
        if model.joint_types[i] == "revolute":
            w = w_prev + rate * z
            dw = dw_prev + accel * z + cross(w_prev, rate * z)
            if model.convention == "standard":
                w_c, dw_c = w, dw
            else:
                w_c, dw_c = w_prev, dw_prev
            v = v_prev + cross(w_c, r)
            a = a_prev + cross(dw_c, r) + cross(w_c, cross(w_c, r))
        else:
            w, dw = w_prev, dw_prev
            v = v_prev + cross(w, r) + rate * z
            a = (a_prev + cross(dw, r) + cross(w, cross(w, r))
                 + 2.0 * cross(w, rate * z) + accel * z)
        omega[i], omega_dot[i], velocity[i], acceleration[i] = w, dw, v, a
        w_prev, dw_prev, v_prev, a_prev = w, dw, v, a
    return LinkMotion(frames, axes, points, omega, omega_dot, velocity, acceleration)


def jdot_qd(model, q, qd):
    """The product ``Jdot(q, qd) qd`` of the world-frame Jacobian.

    Parameters
    ----------
    model : RobotModel
    q, qd : ndarray, shape (n,)
        Axis values (rad or m) and rates (rad/s or m/s).

    Returns
    -------
    jdot_qd : ndarray, shape (6,)
        Linear acceleration of the tool point (m/s^2) and angular acceleration of the tool
        (rad/s^2) in world coordinates when ``qdd = 0`` and there is no gravity.

    Notes
    -----
    Computed by :func:`propagate_motion` with ``qdd = 0``, then carried to the tool point
    :math:`p` from the origin :math:`O_n` of frame n:

    .. math::
        \\dot J \\dot q = \\begin{bmatrix}
            \\dot v_n + \\dot\\omega_n \\times (p - O_n)
            + \\omega_n \\times (\\omega_n \\times (p - O_n)) \\\\ \\dot\\omega_n
        \\end{bmatrix}_{\\ddot q = 0}

    rotated from frame 0 to the world frame with the rotation of ``base``.
    """
    validation.model(model)
    motion = propagate_motion(model, q, qd, np.zeros(model.n))
    r = (motion.frames[-1] @ model.tool)[:3, 3] - motion.frames[-1, :3, 3]
    w, dw = motion.omega[-1], motion.omega_dot[-1]
    a_tool = motion.acceleration[-1] + cross(dw, r) + cross(w, cross(w, r))
    R_base = model.base[:3, :3]
    return np.concatenate([R_base @ a_tool, R_base @ dw])
