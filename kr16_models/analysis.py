"""Kinematic and dynamic analysis: manipulability, conditioning, singularities, static and gravity
torques, and the inertia seen by a joint along a path.

Every function takes the robot and one state ``q`` (shape (n,)) or a batch (shape (N, n)) and
returns arrays whose leading shape follows ``q``. The geometric quantities (joint axes, wrist
point, singularity measures) are computed from the world poses of the DH frames, so they hold for
the standard and the modified DH conventions and for any base placement.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from . import validation

_AXES = {"all": slice(0, 6), "trans": slice(0, 3), "rot": slice(3, 6)}
_METHODS = ("yoshikawa", "asada", "dynamic", "invcondition")


def _states(robot, q, name="q"):
    """q checked: (n,) or (N, n) finite real joint values (the kernels' rule; masked arrays
    refused); a lazy array is passed on uncomputed."""
    return validation.states(q, robot.n, name)


def _jacobian(robot, q, axes):
    validation.choice(axes, "axes", sorted(_AXES))
    return robot.jacob0(_states(robot, q))[..., _AXES[axes], :]


def manipulability(robot, q, method="yoshikawa", axes="all") -> np.ndarray:
    """Manipulability measure of the tool: () or (N,).

    Parameters
    ----------
    robot : Robot
    q : array_like, shape (n,) or (N, n)
        Joint positions (rad).
    method : {"yoshikawa", "asada", "dynamic", "invcondition"}
        ``"yoshikawa"``: sqrt(det(J J^T)) (units m^3/rad^3 for ``axes="all"`` on a 6R arm:
        products of the singular values). ``"asada"``: ratio of the smallest to the largest
        eigenvalue of the Cartesian inertia, in [0, 1], 1 for an isotropic acceleration
        ellipsoid. ``"dynamic"``: Yoshikawa's dynamic manipulability sqrt(det(J M^-1 J^T)).
        ``"invcondition"``: sigma_min / sigma_max of J.
    axes : {"all", "trans", "rot"}
        Rows of the world-frame Jacobian used (v, w or both), as in roboticstoolbox.

    Returns
    -------
    ndarray
        0 where the selected rows of J lose rank, for every method (a wrist singularity leaves
        the ``"trans"`` rows full rank).

    Notes
    -----
    With J the selected rows of J0 and M the joint-space inertia:

    .. math::
        w_Y = \\sqrt{\\det J J^T}, \\qquad
        \\Lambda^{-1} = J M^{-1} J^T, \\qquad
        w_A = \\lambda_{min}(\\Lambda) / \\lambda_{max}(\\Lambda), \\qquad
        w_D = \\sqrt{\\det \\Lambda^{-1}} .

    Lambda is the inertia felt at the tool (Khatib's operational-space inertia, equal to
    J^-T M J^-1 for ``axes="all"``); for ``"trans"`` it is the inertia felt at the tool point
    with the orientation left free. Corke's toolboxes compute Asada's measure as the eigenvalue
    ratio of J^-T M J^-1 (of its translational block in the MATLAB toolbox); mixing metres and
    radians in one ratio depends on units, so prefer ``axes="trans"`` for it.

    References
    ----------
    T. Yoshikawa, "Manipulability of robotic mechanisms", IJRR 4(2), 1985; "Dynamic
    manipulability of robot manipulators", J. Robotic Systems 2(1), 1985. H. Asada, "A geometrical
    representation of manipulator dynamics and its application to arm design", ASME J. Dyn. Sys.
    Meas. Control 105(3), 1983. P. Corke, Robotics, Vision and Control, section 8.2.2.
    """
    validation.robot(robot)
    validation.choice(method, "method", _METHODS)
    J = _jacobian(robot, q, axes)
    if method == "yoshikawa":
        return np.sqrt(np.maximum(np.linalg.det(J @ np.swapaxes(J, -1, -2)), 0.0))
    if method == "invcondition":
        sigma = np.linalg.svd(J, compute_uv=False)
        return sigma[..., -1] / sigma[..., 0]
    if method in ("asada", "dynamic"):
        M = robot.inertia(q)
        Lambda_inv = J @ np.linalg.solve(M, np.swapaxes(J, -1, -2))
        if method == "dynamic":
            return np.sqrt(np.maximum(np.linalg.det(Lambda_inv), 0.0))
        # Lambda = inverse of Lambda_inv, so its eigenvalue ratio is that of Lambda_inv.
        eig = np.linalg.eigvalsh(Lambda_inv)
        return np.maximum(eig[..., 0], 0.0) / eig[..., -1]
    raise ValueError(f"method: expected 'yoshikawa', 'asada', 'dynamic' or 'invcondition', got {method!r}")


def singular_values(robot, q, axes="all") -> np.ndarray:
    """Singular values of the world-frame Jacobian, largest first: (k,) or (N, k).

    Notes
    -----
    J0 = U diag(sigma) V^T; the tool velocity ellipsoid {J qd : |qd| <= 1} has semi-axes sigma_i
    along U's columns. The linear rows are in m/rad and the angular rows in rad/rad, so with
    ``axes="all"`` the values mix units (they are those of the study's table).
    """
    validation.robot(robot)
    return np.linalg.svd(_jacobian(robot, q, axes), compute_uv=False)


def condition_number(robot, q, axes="all") -> np.ndarray:
    """sigma_max / sigma_min of the world-frame Jacobian (inf at a singularity): () or (N,)."""
    validation.robot(robot)
    sigma = singular_values(robot, q, axes)
    with np.errstate(divide="ignore"):
        return sigma[..., 0] / sigma[..., -1]


# Geometry of the axes -------------------------------------------------------------------------
def joint_axes(robot, q):
    """Points on and directions of the joint axes, world frame.

    Returns
    -------
    points, directions : ndarray, shape (n, 3) or (N, n, 3)
        Joint i turns about the line through ``points[..., i]`` along ``directions[..., i]``
        (unit vectors, the sign of the DH z axis).

    Notes
    -----
    Standard DH: axis i is z_(i-1) through the origin of frame i-1 (frame 0 is the base);
    modified DH: axis i is z_i through the origin of frame i; chain form: the joint's own axis
    in frame i, through its origin.
    """
    validation.robot(robot)
    frames = robot.link_frames(_states(robot, q))
    if robot.model.convention == "chain":
        directions = np.einsum("...nij,nj->...ni", frames[..., :3, :3], robot.model.axes)
        return frames[..., :3, 3], directions
    if robot.model.convention == "modified":
        axes_frames = frames
    else:
        base = np.broadcast_to(robot.base, frames.shape[:-3] + (1, 4, 4))
        axes_frames = np.concatenate([base, frames[..., :-1, :, :]], axis=-3)
    return axes_frames[..., :3, 3], axes_frames[..., :3, 2]


def _closest_point(p1, d1, p2, d2):
    """Midpoint of the common perpendicular of two non-parallel lines (broadcast over leading axes)."""
    w = p1 - p2
    b = np.sum(d1 * d2, axis=-1)
    d = np.sum(d1 * w, axis=-1)
    e = np.sum(d2 * w, axis=-1)
    denominator = 1 - b * b  # unit directions: |d1|^2 |d2|^2 - (d1.d2)^2
    s = (b * e - d) / denominator
    u = (e - b * d) / denominator
    return (p1 + s[..., None] * d1 + p2 + u[..., None] * d2) / 2


def wrist_point(robot, q) -> np.ndarray:
    """The intersection of axes 4 and 5 (the data sheets' reference point), world frame: (3,) or (N, 3).

    Notes
    -----
    Computed as the midpoint of the common perpendicular of the two axes, so it does not rely on
    which DH frame happens to sit there (for the KR16 in standard DH it is the origin of frames
    4 and 5, ``link_frames(q)[..., 4, :3, 3]``, because a4 = a5 = d5 = 0).
    """
    validation.robot(robot)
    points, directions = joint_axes(robot, q)
    return _closest_point(points[..., 3, :], directions[..., 3, :], points[..., 4, :], directions[..., 4, :])


@dataclass(frozen=True)
class SingularityMeasures:
    """Distances to the three singularities of a 6R arm with a spherical wrist.

    Attributes
    ----------
    wrist : ndarray, shape () or (N,)
        |sin| of the angle between axes 4 and 6 (|sin q5| for the KR16): 0 when they align.
    elbow : ndarray
        sin of the angle, seen along axis 2, between the link from axis 2 to axis 3 and the line
        from axis 3 to the wrist point: 0 when the arm is stretched or folded.
    shoulder : ndarray
        Distance of the wrist point from axis 1 (m): 0 when the wrist centre is on axis 1.
    """

    wrist: np.ndarray
    elbow: np.ndarray
    shoulder: np.ndarray


def singularity_measures(robot, q) -> SingularityMeasures:
    """The wrist, elbow and shoulder measures of :class:`SingularityMeasures`.

    Notes
    -----
    For an arm whose axes 2 and 3 are parallel, whose wrist point lies in the plane of axis 1
    and the arm, and whose axes 4, 5, 6 meet at the wrist point w, moving the reference point of
    J0 to w leaves det J unchanged and makes J block triangular, so

    .. math:: |\\det J_0| = a_2\\, l_3\\, \\rho\\, |\\sin\\beta|\\, |\\sin\\theta_5|

    with a2 the distance between axes 2 and 3, l3 the distance from axis 3 to w, rho the
    distance of w from axis 1 (shoulder), beta the elbow angle (elbow) and theta5 the angle
    between axes 4 and 6 (wrist). Each factor vanishes on one kind of singularity; none needs a
    hard-coded joint value (for the KR 16-2 the elbow is stretched at
    A3 = atan2(d4, a3) - pi/2 = -2.99 deg, from the DH table).
    """
    validation.robot(robot)
    points, directions = joint_axes(robot, q)
    w = _closest_point(points[..., 3, :], directions[..., 3, :], points[..., 4, :], directions[..., 4, :])
    wrist = np.linalg.norm(np.cross(directions[..., 3, :], directions[..., 5, :]), axis=-1)

    def across(v, axis):  # the part of v normal to a unit axis direction
        return v - np.sum(v * axis, axis=-1)[..., None] * axis

    z2 = directions[..., 1, :]
    upper = across(points[..., 2, :] - points[..., 1, :], z2)
    fore = across(w - points[..., 2, :], z2)
    elbow = np.sum(np.cross(upper, fore) * z2, axis=-1) / (
        np.linalg.norm(upper, axis=-1) * np.linalg.norm(fore, axis=-1))
    shoulder = np.linalg.norm(np.cross(w - points[..., 0, :], directions[..., 0, :]), axis=-1)
    return SingularityMeasures(wrist, elbow, shoulder)


def singularities(robot, q, wrist_tol=np.radians(2.0), elbow_tol=np.radians(2.0), shoulder_tol=0.02):
    """Name the singularities a state is at or near.

    Parameters
    ----------
    robot : Robot
    q : array_like, shape (n,) or (N, n)
    wrist_tol, elbow_tol : float
        Angles (rad) within which the wrist (axes 4 and 6 aligned) or the elbow (stretched or
        folded) counts as singular.
    shoulder_tol : float
        Distance (m) of the wrist point from axis 1 within which the shoulder counts as singular.

    Returns
    -------
    tuple of str, or list of tuples for a batch
        The kinds among ``"wrist"``, ``"elbow"``, ``"shoulder"``; empty when none.

    Examples
    --------
    >>> from kr16_models import KR16
    >>> singularities(KR16(), np.radians([0, -90, 90, 0, 0, 0]))  # home: A5 = 0
    ('wrist',)
    """
    validation.robot(robot)
    wrist_tol = validation.real(wrist_tol, "wrist_tol", minimum=0.0, maximum=np.pi / 2)
    elbow_tol = validation.real(elbow_tol, "elbow_tol", minimum=0.0, maximum=np.pi / 2)
    shoulder_tol = validation.real(shoulder_tol, "shoulder_tol", minimum=0.0)
    m = singularity_measures(robot, q)
    flags = np.stack([np.abs(m.wrist) < np.sin(wrist_tol), np.abs(m.elbow) < np.sin(elbow_tol),
                      m.shoulder < shoulder_tol], axis=-1)
    names = ("wrist", "elbow", "shoulder")
    if flags.ndim == 1:
        return tuple(name for name, flag in zip(names, flags) if flag)
    return [tuple(name for name, flag in zip(names, row) if flag) for row in flags]


# Torques ------------------------------------------------------------------------------------
def static_torques(robot, q, wrench) -> np.ndarray:
    """Joint torques that hold a wrench at the tool: (n,) or (N, n) (N m).

    Parameters
    ----------
    q : array_like, shape (n,) or (N, n)
    wrench : array_like, shape (6,) or (N, 6)
        Force (N) and moment (N m) the tool exerts on the environment, world frame, moment about
        the tool point.

    Notes
    -----
    Virtual work: tau = J0(q)^T F. Gravity is not included (add ``robot.gravload(q)``); this is
    the same as ``rne(q, 0, 0, f_ext=-F) - gravload(q)``.
    """
    validation.robot(robot)
    q = np.asarray(_states(robot, q))
    wrench = np.asarray(validation.array(wrench, "wrench", [(6,)] if q.ndim == 1 else
                                         [(6,), (q.shape[0], 6)]))
    J = robot.jacob0(q)
    return np.einsum("...ij,...i->...j", J, wrench)


@dataclass(frozen=True)
class GravityShare:
    """Gravity's part of the torque along a trajectory.

    Attributes
    ----------
    tau : ndarray, shape (T, n)
        Total inverse-dynamics torque rne(q, qd, qdd) (N m).
    gravity : ndarray, shape (T, n)
        Gravity torque Q(q) (N m).
    share : ndarray, shape (T, n)
        Q / tau where |tau| is at least 1 % of the joint's peak |tau|, NaN elsewhere (the ratio of
        the study's figure III.14, which is meaningless where tau crosses zero).
    rms_share : ndarray, shape (n,)
        rms(Q) / rms(tau) over the trajectory: one number per joint that stays defined.
    """

    tau: np.ndarray
    gravity: np.ndarray
    share: np.ndarray
    rms_share: np.ndarray


def gravity_share(robot, q, qd, qdd) -> GravityShare:
    """Split the torque along a trajectory into its gravity part and the rest.

    Parameters
    ----------
    q, qd, qdd : array_like, shape (T, n)

    Notes
    -----
    tau = M(q) qdd + C(q, qd) qd + Q(q) + friction(qd): Q is ``gravload``, tau is ``rne``.
    """
    validation.robot(robot)
    q = validation.batch(q, robot.n, "q")
    qd, qdd = (validation.batch(value, robot.n, name, q.shape[0], "q")
               for value, name in ((qd, "qd"), (qdd, "qdd")))
    tau = robot.rne(q, qd, qdd)
    gravity = robot.gravload(q)
    floor = 0.01 * np.max(np.abs(tau), axis=0)
    with np.errstate(divide="ignore", invalid="ignore"):
        share = np.where(np.abs(tau) >= floor, gravity / tau, np.nan)
        rms_share = np.sqrt(np.mean(gravity**2, axis=0) / np.mean(tau**2, axis=0))
    return GravityShare(tau, gravity, share, rms_share)


def joint_inertia(robot, q, joint=0) -> np.ndarray:
    """Diagonal entry M_jj(q) of the inertia matrix (kg m^2): () or (N,).

    Notes
    -----
    M_jj is the inertia the motor of joint j drives when the other joints are held; for j = 0
    (the study's M_11, axis A1) it changes with the reach of the arm, by a factor of several over
    the workspace, which is what makes a fixed-gain joint controller hard to tune.
    """
    validation.robot(robot)
    joint = validation.integer(joint, "joint", minimum=0, maximum=robot.n - 1)
    return robot.inertia(_states(robot, q))[..., joint, joint]
