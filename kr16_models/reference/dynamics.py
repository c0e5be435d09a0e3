"""Reference dynamics of a serial arm: recursive Newton-Euler and what follows from it.

Plain numpy, written from Khalil and Dombre [1]_ and Craig [2]_; it shares no code with the
generator or the generated kernels, which are checked against it. One state at a time: ``q``,
``qd``, ``qdd`` of shape ``(n,)``.

Model
-----
.. math::
    \\tau = M(q) \\ddot q + C(q, \\dot q) \\dot q + Q(q) + F_v \\dot q
            + F_c^+ H(\\dot q) - F_c^- H(-\\dot q) - J_0(q)^T f_{ext}

with ``H(x) = 1`` for ``x > 0`` and 0 otherwise (Coulomb friction of magnitude ``F_c^+`` while
a joint moves in the positive direction, ``F_c^-`` in the negative one, none at rest).

* ``M`` includes the rotor inertia ``Ia`` on its diagonal (``Ia_i qdd_i`` at axis ``i``).
* ``C`` is the Christoffel-symbol matrix (:func:`coriolis_matrix`), so ``Mdot - 2 C`` is
  skew-symmetric.
* ``Q`` is the gravity load; gravity is ``model.gravity``, a vector in the *world* frame, rotated
  into frame 0 with the rotation of ``model.base``.
* ``f_ext = (f, n)``, shape (6,), is the wrench applied *by the environment on the tool*: a force
  ``f`` (N) through the tool point (the origin of the tool frame) and a moment ``n`` (N m),
  both in world coordinates. ``J_0`` is :func:`~kr16_models.reference.kinematics.jacob0`.
* Dynamic parameters, one row per link (``model.parameters``, shape (n, 14)), in the order
  ``XX XY XZ YY YZ ZZ MX MY MZ M Ia Fc_pos Fc_neg Fv``: the inertia tensor of link ``j`` about the origin
  of DH frame ``j`` in frame ``j`` axes (``XY`` is the tensor entry ``-sum m x y``), the first
  moments ``MS = M * com`` (kg m) in frame ``j``, the mass (kg), the rotor inertia seen at the
  axis (kg m^2 or kg), the Coulomb friction magnitudes for positive and negative rates (N m or
  N, >= 0) and viscous friction (N m s/rad or N s/m).
* Sign convention: the DH variable of axis ``i`` is ``theta_i + sign_i q_i`` (or
  ``d_i + sign_i q_i``), so the torque of axis ``i`` is ``sign_i`` times the torque about the DH
  axis; rotor inertia and friction act on the axis value directly.

References
----------
.. [1] W. Khalil and E. Dombre, *Modeling, Identification and Control of Robots*, Hermes
   Penton, 2002, ch. 9 (eq. 9.5-9.25: Newton-Euler with the standard parameters).
.. [2] J. J. Craig, *Introduction to Robotics: Mechanics and Control*, 3rd ed., Pearson, 2005,
   sec. 6.5 (iterative Newton-Euler).
.. [3] M. W. Spong, S. Hutchinson and M. Vidyasagar, *Robot Modeling and Control*, Wiley,
   2006, sec. 7.3 (Christoffel symbols, skew symmetry of Mdot - 2C).
"""

from __future__ import annotations

import numpy as np

from .. import validation
from .kinematics import _check_q, cross, link_frames, propagate_motion

#: Step (rad or m) of the central finite differences of :func:`inertia` used by
#: :func:`coriolis_matrix`. Truncation error ~ h^2 / 6 |d3M/dq3|, round-off ~ eps |M| / h:
#: about 1e-10 relative for arms whose M varies on the scale of one radian.
CHRISTOFFEL_STEP = 1e-5

#: Columns of a parameter row: the ten inertial parameters XX .. M, then these.
ROTOR_INERTIA, COULOMB_POSITIVE, COULOMB_NEGATIVE, VISCOUS = 10, 11, 12, 13
COLUMNS = 14


def _parameters(model, parameters):
    if parameters is None:
        return model.parameters
    return validation.array(parameters, "parameters", [(model.n, COLUMNS)])


def _inertia_tensor(row):
    XX, XY, XZ, YY, YZ, ZZ = row[:6]
    return np.array([[XX, XY, XZ],
                     [XY, YY, YZ],
                     [XZ, YZ, ZZ]])


def _gravity_in_frame0(model, gravity):
    gravity = model.gravity if gravity is None else validation.vector(gravity, 3, "gravity")
    return model.base[:3, :3].T @ gravity


def rne(model, q, qd, qdd, parameters=None, gravity=None, f_ext=None, friction=True):
    """Inverse dynamics by the recursive Newton-Euler algorithm.

    Parameters
    ----------
    model : RobotModel
    q, qd, qdd : ndarray, shape (n,)
        Axis values (rad or m), rates (rad/s or m/s), accelerations (rad/s^2 or m/s^2).
    parameters : ndarray, shape (n, 14), optional
        Dynamic parameters; default ``model.parameters``.
    gravity : ndarray, shape (3,), optional
        Gravity acceleration in the world frame (m/s^2); default ``model.gravity``. Pass zeros
        to switch gravity off.
    f_ext : ndarray, shape (6,), optional
        Wrench ``(force, moment)`` applied by the environment on the tool at the tool point,
        in world coordinates (N, N m); default none.
    friction : bool
        Add :func:`friction_torques` (default ``True``).

    Returns
    -------
    tau : ndarray, shape (n,)
        Axis torques (N m) or forces (N).

    Notes
    -----
    Everything in frame 0 coordinates. Outward recursion by
    :func:`~kr16_models.reference.kinematics.propagate_motion`, started with the base
    acceleration :math:`\\dot v_0 = -g` so that gravity enters as an acceleration. Then, for
    link ``j`` with mass :math:`m_j`, first moments :math:`MS_j` and inertia :math:`J_j` about
    :math:`O_j` (rotated from frame j to frame 0) [1]_ (eq. 9.22-9.23):

    .. math::
        F_j &= m_j \\dot v_j + \\dot\\omega_j \\times MS_j
               + \\omega_j \\times (\\omega_j \\times MS_j) \\\\
        N_j &= J_j \\dot\\omega_j + \\omega_j \\times (J_j \\omega_j) + MS_j \\times \\dot v_j

    Inward recursion for the wrench :math:`(f_j, n_j)` exerted by link j-1 on link j at
    :math:`O_j` [1]_ (eq. 9.24), with :math:`O_{n+1}` the tool point and
    :math:`(f_{n+1}, n_{n+1}) = -f_{ext}` (the wrench the tool exerts on the environment):

    .. math::
        f_j = F_j + f_{j+1}, \\qquad n_j = N_j + n_{j+1} + (O_{j+1} - O_j) \\times f_{j+1}

    Axis torque, with :math:`p_j` the point of the joint axis :math:`z_j` (standard DH:
    :math:`O_{j-1}`, modified: :math:`O_j`) and :math:`s_j` the axis sign:

    .. math::
        \\tau_j = s_j (n_j + (O_j - p_j) \\times f_j) \\cdot z_j \\text{ (revolute)},\\quad
        \\tau_j = s_j f_j \\cdot z_j \\text{ (prismatic)};\\quad
        \\tau_j \\mathrel{+}= I_{a,j} \\ddot q_j + F_{v,j} \\dot q_j
            + F_{c,j} \\operatorname{sign}(\\dot q_j)
    """
    validation.model(model)
    parameters = _parameters(model, parameters)
    qd = _check_q(model, qd, "qd")
    qdd = _check_q(model, qdd, "qdd")
    motion = propagate_motion(model, q, qd, qdd, -_gravity_in_frame0(model, gravity))
    frames = motion.frames
    n = model.n

    R_base = model.base[:3, :3]
    if f_ext is None:
        f_next, n_next = np.zeros(3), np.zeros(3)
    else:
        f_ext = validation.vector(f_ext, 6, "f_ext")
        f_next, n_next = -(R_base.T @ f_ext[:3]), -(R_base.T @ f_ext[3:])
    origin_next = (frames[-1] @ model.tool)[:3, 3]

    tau = np.zeros(n)
    for j in reversed(range(n)):
        R = frames[j + 1, :3, :3]
        origin = frames[j + 1, :3, 3]
        J = R @ _inertia_tensor(parameters[j]) @ R.T
        MS = R @ parameters[j, 6:9]
        mass = parameters[j, 9]
        w, dw, a = motion.omega[j], motion.omega_dot[j], motion.acceleration[j]
        F = mass * a + cross(dw, MS) + cross(w, cross(w, MS))
        N = J @ dw + cross(w, J @ w) + cross(MS, a)
        f = F + f_next
        moment = N + n_next + cross(origin_next - origin, f_next)
        z = motion.axes[j]
        if model.joint_types[j] == "revolute":
            moment_at_axis = moment + cross(origin - motion.axis_points[j], f)
            tau[j] = model.sign[j] * (moment_at_axis @ z)
        else:
            tau[j] = model.sign[j] * (f @ z)
        f_next, n_next, origin_next = f, moment, origin

    tau += parameters[:, ROTOR_INERTIA] * qdd
    if friction:
        tau += friction_torques(model, qd, parameters)
    return tau


def friction_torques(model, qd, parameters=None):
    """Joint friction ``Fv qd + Fc_pos H(qd) - Fc_neg H(-qd)``, the torque the drives supply
    against it (roboticstoolbox's ``friction`` is its negative).

    Parameters
    ----------
    model : RobotModel
    qd : ndarray, shape (n,)
        Axis rates (rad/s or m/s).
    parameters : ndarray, shape (n, 14), optional
        Default ``model.parameters``.

    Returns
    -------
    tau : ndarray, shape (n,)
        Friction torques (N m or N), acting on the axis values.

    Notes
    -----
    .. math:: \\tau_f = F_v \\dot q + F_c^+ H(\\dot q) - F_c^- H(-\\dot q)

    with ``H(x) = 1`` for ``x > 0`` and 0 otherwise: ``Fc sign(qd)`` when both magnitudes are
    ``Fc``.
    """
    validation.model(model)
    parameters = _parameters(model, parameters)
    qd = _check_q(model, qd, "qd")
    moving_positive, moving_negative = qd > 0, qd < 0
    return (parameters[:, VISCOUS] * qd + parameters[:, COULOMB_POSITIVE] * moving_positive
            - parameters[:, COULOMB_NEGATIVE] * moving_negative)


#: The name of :meth:`kr16_models.Robot.friction_torque` (not roboticstoolbox's ``friction``,
#: which is the negative).
friction_torque = friction_torques


def inertia(model, q, parameters=None):
    """Joint-space inertia matrix, rotor inertia included.

    Parameters
    ----------
    model : RobotModel
    q : ndarray, shape (n,)
        Axis values (rad or m).
    parameters : ndarray, shape (n, 14), optional
        Default ``model.parameters``.

    Returns
    -------
    M : ndarray, shape (n, n)
        Symmetric positive definite (kg m^2, kg for prismatic axes).

    Notes
    -----
    Column by column from :func:`rne` with gravity, friction and velocity off (Walker and
    Orin's method 1): :math:`M e_i = \\mathrm{rne}(q, 0, e_i) - \\mathrm{rne}(q, 0, 0)`, and the
    second term is zero without gravity.
    """
    validation.model(model)
    n = model.n
    zero = np.zeros(n)
    no_gravity = np.zeros(3)
    bias = rne(model, q, zero, zero, parameters, no_gravity, friction=False)
    M = np.empty((n, n))
    for i in range(n):
        M[:, i] = rne(model, q, zero, np.eye(n)[i], parameters, no_gravity,
                      friction=False) - bias
    return M


def coriolis_qd(model, q, qd, parameters=None):
    """Coriolis and centrifugal torques ``C(q, qd) qd``.

    Parameters
    ----------
    model : RobotModel
    q, qd : ndarray, shape (n,)
        Axis values (rad or m) and rates (rad/s or m/s).
    parameters : ndarray, shape (n, 14), optional

    Returns
    -------
    tau : ndarray, shape (n,)
        (N m or N).

    Notes
    -----
    :math:`C \\dot q = \\mathrm{rne}(q, \\dot q, 0)` with gravity and friction off.
    """
    validation.model(model)
    return rne(model, q, qd, np.zeros(model.n), parameters, np.zeros(3), friction=False)


def gravload(model, q, parameters=None, gravity=None):
    """Gravity load ``Q(q)``.

    Parameters
    ----------
    model : RobotModel
    q : ndarray, shape (n,)
        Axis values (rad or m).
    parameters : ndarray, shape (n, 14), optional
    gravity : ndarray, shape (3,), optional
        World-frame gravity (m/s^2); default ``model.gravity``.

    Returns
    -------
    Q : ndarray, shape (n,)
        Torques (N m or N) that hold the arm still.

    Notes
    -----
    :math:`Q(q) = \\mathrm{rne}(q, 0, 0)` with friction off.
    """
    validation.model(model)
    zero = np.zeros(model.n)
    return rne(model, q, zero, zero, parameters, gravity, friction=False)


def coriolis_matrix(model, q, qd, parameters=None, step=CHRISTOFFEL_STEP):
    """Coriolis matrix from the Christoffel symbols of ``M``.

    Parameters
    ----------
    model : RobotModel
    q, qd : ndarray, shape (n,)
        Axis values (rad or m) and rates (rad/s or m/s).
    parameters : ndarray, shape (n, 14), optional
    step : float
        Central finite-difference step for ``dM/dq`` (default :data:`CHRISTOFFEL_STEP`).

    Returns
    -------
    C : ndarray, shape (n, n)
        With ``C qd = coriolis_qd(q, qd)`` and ``Mdot - 2 C`` skew-symmetric.

    Notes
    -----
    [3]_ (eq. 7.50-7.51), with :math:`\\partial M / \\partial q_i` by central differences
    :math:`(M(q + h e_i) - M(q - h e_i)) / 2h`:

    .. math::
        C_{kj} = \\sum_i c_{ijk} \\dot q_i, \\qquad
        c_{ijk} = \\tfrac12 \\left( \\frac{\\partial M_{kj}}{\\partial q_i}
            + \\frac{\\partial M_{ki}}{\\partial q_j}
            - \\frac{\\partial M_{ij}}{\\partial q_k} \\right)
    """
    validation.model(model)
    q = _check_q(model, q)
    qd = _check_q(model, qd, "qd")
    step = validation.positive(step, "step")
    n = model.n
    dM = np.empty((n, n, n))        # dM[i] = dM/dq_i
    for i in range(n):
        h = step * np.eye(n)[i]
        dM[i] = (inertia(model, q + h, parameters) - inertia(model, q - h, parameters)) / (2 * step)
    C = np.zeros((n, n))
    for k in range(n):
        for j in range(n):
            for i in range(n):
                christoffel = 0.5 * (dM[i, k, j] + dM[j, k, i] - dM[k, i, j])
                C[k, j] += christoffel * qd[i]
    return C


def accel(model, q, qd, tau, f_ext=None, parameters=None):
    """Forward dynamics: the axis accelerations produced by ``tau``.

    Parameters
    ----------
    model : RobotModel
    q, qd : ndarray, shape (n,)
        Axis values (rad or m) and rates (rad/s or m/s).
    tau : ndarray, shape (n,)
        Axis torques (N m or N).
    f_ext : ndarray, shape (6,), optional
        Wrench on the tool at the tool point, world coordinates (see :func:`rne`).
    parameters : ndarray, shape (n, 14), optional

    Returns
    -------
    qdd : ndarray, shape (n,)
        (rad/s^2 or m/s^2), with gravity (``model.gravity``) and friction.

    Notes
    -----
    .. math::
        M(q) \\ddot q = \\tau - h, \\qquad h = \\mathrm{rne}(q, \\dot q, 0, f_{ext})
            = C \\dot q + Q + F_v \\dot q + F_c \\operatorname{sign}(\\dot q) - J_0^T f_{ext}
    """
    validation.model(model)
    tau = _check_q(model, tau, "tau")
    h = rne(model, q, qd, np.zeros(model.n), parameters, f_ext=f_ext)
    return np.linalg.solve(inertia(model, q, parameters), tau - h)


def kinetic_energy(model, q, qd, parameters=None):
    """Kinetic energy of the links and rotors.

    Parameters
    ----------
    model : RobotModel
    q, qd : ndarray, shape (n,)
        Axis values (rad or m) and rates (rad/s or m/s).
    parameters : ndarray, shape (n, 14), optional

    Returns
    -------
    T : float
        (J).

    Notes
    -----
    Computed from the link velocities (:func:`~kr16_models.reference.kinematics.
    propagate_motion`), not from ``M`` [1]_ (eq. 9.3):

    .. math::
        T = \\sum_j \\left( \\tfrac12 m_j v_j^2 + v_j \\cdot (\\omega_j \\times MS_j)
            + \\tfrac12 \\omega_j^T J_j \\omega_j \\right) + \\tfrac12 \\sum_j I_{a,j} \\dot q_j^2

    where :math:`v_j` is the velocity of :math:`O_j`; equal to
    :math:`\\tfrac12 \\dot q^T M \\dot q`.
    """
    validation.model(model)
    parameters = _parameters(model, parameters)
    qd = _check_q(model, qd, "qd")
    motion = propagate_motion(model, q, qd, np.zeros(model.n))
    energy = 0.5 * np.sum(parameters[:, ROTOR_INERTIA] * qd ** 2)
    for j in range(model.n):
        R = motion.frames[j + 1, :3, :3]
        J = R @ _inertia_tensor(parameters[j]) @ R.T
        MS = R @ parameters[j, 6:9]
        v, w = motion.velocity[j], motion.omega[j]
        energy += 0.5 * parameters[j, 9] * (v @ v) + v @ cross(w, MS) + 0.5 * (w @ J @ w)
    return float(energy)


def potential_energy(model, q, parameters=None, gravity=None):
    """Gravitational potential energy, zero at the world origin.

    Parameters
    ----------
    model : RobotModel
    q : ndarray, shape (n,)
        Axis values (rad or m).
    parameters : ndarray, shape (n, 14), optional
    gravity : ndarray, shape (3,), optional
        World-frame gravity (m/s^2); default ``model.gravity``.

    Returns
    -------
    U : float
        (J).

    Notes
    -----
    With :math:`T_j` the world pose of link frame j (:math:`R_j, O_j`):

    .. math:: U = -\\sum_j g \\cdot (m_j O_j + R_j MS_j)
    """
    validation.model(model)
    parameters = _parameters(model, parameters)
    gravity = model.gravity if gravity is None else validation.vector(gravity, 3, "gravity")
    energy = 0.0
    for j, T in enumerate(link_frames(model, q)):
        first_moment = parameters[j, 9] * T[:3, 3] + T[:3, :3] @ parameters[j, 6:9]
        energy -= gravity @ first_moment
    return float(energy)
