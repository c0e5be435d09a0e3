"""Trajectory generation: joint-space quintics, synchronised trapezoidal profiles, paths through
via points, and Cartesian straight lines with SLERP orientation converted to joints.

Names follow roboticstoolbox-python where one exists: :func:`jtraj` (quintic between two joint
states), :func:`ctraj` (Cartesian straight line), :func:`trapezoidal` (the toolbox's
``trapezoidal``/``mtraj`` profile, here multi-axis and synchronised on the robot's limits).
Quaternions are (w, x, y, z), unit, with w >= 0 where a sign has to be chosen.

Every joint trajectory is returned as a :class:`JointTrajectory` of arrays sampled on a time
vector; :func:`quintic` evaluates the jtraj polynomial at arbitrary times, which is what the
controllers in :mod:`kr16_models.control` need between samples.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from . import validation
from .analysis import singularities
from .ikine import ikine_path

#: Evaluation points per segment used to find the peak speed and acceleration of a quintic.
_PEAK_SAMPLES = 257


@dataclass(frozen=True)
class JointTrajectory:
    """A joint motion sampled in time.

    Attributes
    ----------
    t : ndarray, shape (T,)
        Sample times (s).
    q, qd, qdd : ndarray, shape (T, n)
        Joint positions (rad), velocities (rad/s) and accelerations (rad/s^2).
    """

    t: np.ndarray
    q: np.ndarray
    qd: np.ndarray
    qdd: np.ndarray

    @property
    def duration(self) -> float:
        """t[-1] - t[0] (s)."""
        return float(self.t[-1] - self.t[0])


def _times(t, name="t") -> np.ndarray:
    t = np.asarray(validation.array(t, name, [(None,)]))
    if t.size < 2 or np.any(np.diff(t) <= 0):
        raise ValueError(f"{name}: expected an increasing 1-D array of at least 2 finite times, "
                         f"got shape {t.shape}")
    return t


def _vector(value, n, name) -> np.ndarray:
    return np.asarray(validation.vector(value, n, name))


def _positions(value, name) -> np.ndarray:
    """A start position: a non-empty 1-D array of finite numbers (it sets n)."""
    v = np.asarray(validation.array(value, name, [(None,)]))
    if v.size == 0:
        raise ValueError(f"{name}: expected at least one joint value, got shape {v.shape}")
    return v


def _sample_count(duration, dt, n, arrays=3) -> int:
    """Samples of a uniform grid of spacing at most ``dt`` over ``duration``, checked against
    :data:`kr16_models.validation.MAX_RESULT_BYTES` (``arrays`` (T, n) results and t)."""
    count = max(2.0, np.ceil(duration / dt - 1e-9) + 1)
    return validation.result_size(count, 8 * (arrays * n + 1), "dt",
                                  f"a {duration:.6g} s motion sampled every {dt:.3g} s")


def _uniform_times(duration, dt, n=1) -> np.ndarray:
    """At least two samples from 0 to ``duration`` inclusive, spacing at most ``dt``."""
    dt = validation.positive(dt, "dt")
    duration = validation.real(duration, "duration", minimum=0.0)
    return np.linspace(0.0, duration, _sample_count(duration, dt, n))


# Quintic polynomials (jtraj) -----------------------------------------------------------------
def quintic(q0, qf, duration, tau, qd0=None, qd1=None):
    """Quintic polynomial from ``q0`` to ``qf`` evaluated at elapsed times ``tau``.

    Parameters
    ----------
    q0, qf : array_like, shape (n,)
        Start and end positions.
    duration : float
        Motion time T > 0 (s).
    tau : array_like, shape (K,) or scalar
        Elapsed times (s), clipped to [0, T]: before the start and after the end the end state is
        returned (a rest when the end velocity is zero, as the controllers' references use it).
    qd0, qd1 : array_like, shape (n,), optional
        Start and end velocities (default zero); accelerations are zero at both ends.

    Returns
    -------
    q, qd, qdd : ndarray, shape (K, n) (or (n,) for a scalar ``tau``)

    Notes
    -----
    With s = tau / T and D = qf - q0 (roboticstoolbox-python's ``jtraj`` coefficients):

    .. math::
        q(s) = A s^5 + B s^4 + C s^3 + \\dot q_0 T s + q_0,\\quad
        A = 6D - 3(\\dot q_0 + \\dot q_1)T,\\;
        B = -15D + (8\\dot q_0 + 7\\dot q_1)T,\\;
        C = 10D - (6\\dot q_0 + 4\\dot q_1)T,

    which meets q, q' and q'' = 0 at both ends.
    """
    q0 = _positions(q0, "q0")
    n = q0.size
    qf = _vector(qf, n, "qf")
    qd0 = np.zeros(n) if qd0 is None else _vector(qd0, n, "qd0")
    qd1 = np.zeros(n) if qd1 is None else _vector(qd1, n, "qd1")
    duration = validation.positive(duration, "duration")
    tau = np.asarray(validation.array(tau, "tau", [(), (None,)]))
    validation.result_size(tau.size, 8 * 3 * n, "tau", "the evaluation")
    scalar = tau.ndim == 0
    s = np.clip(np.atleast_1d(tau) / duration, 0.0, 1.0)[:, None]
    D = qf - q0
    A = 6 * D - 3 * (qd0 + qd1) * duration
    B = -15 * D + (8 * qd0 + 7 * qd1) * duration
    C = 10 * D - (6 * qd0 + 4 * qd1) * duration
    E = qd0 * duration
    q = (((A * s + B) * s + C) * s * s + E) * s + q0
    qd = (((5 * A * s + 4 * B) * s + 3 * C) * s * s + E) / duration
    qdd = ((20 * A * s + 12 * B) * s + 6 * C) * s / duration**2
    if scalar:
        return q[0], qd[0], qdd[0]
    return q, qd, qdd


def jtraj(q0, qf, t, qd0=None, qd1=None) -> JointTrajectory:
    """Joint-space quintic trajectory over a time vector (roboticstoolbox ``jtraj``).

    Parameters
    ----------
    q0, qf : array_like, shape (n,)
        Start and end joint positions (rad).
    t : array_like, shape (T,)
        Increasing times (s); the motion starts at t[0] and ends at t[-1].
    qd0, qd1 : array_like, shape (n,), optional
        Start and end joint velocities (rad/s), zero by default.

    Returns
    -------
    JointTrajectory

    Notes
    -----
    See :func:`quintic` for the polynomial.

    Examples
    --------
    >>> traj = jtraj([0.0, 0.0], [1.0, -1.0], np.linspace(0, 2, 5))
    >>> traj.q[[0, -1]].tolist(), traj.qd[[0, -1]].tolist()
    ([[0.0, 0.0], [1.0, -1.0]], [[0.0, 0.0], [0.0, 0.0]])
    """
    t = _times(t)
    q0 = _positions(q0, "q0")
    q, qd, qdd = quintic(q0, qf, t[-1] - t[0], t - t[0], qd0, qd1)
    return JointTrajectory(t, q, qd, qdd)


# Synchronised trapezoidal profiles ------------------------------------------------------------
def trapezoidal_timing(q0, qf, qd_max, qdd_max):
    """Minimum duration and ramp time of the synchronised trapezoidal profile.

    Parameters
    ----------
    q0, qf : array_like, shape (n,)
    qd_max, qdd_max : array_like, shape (n,)
        Speed (rad/s) and acceleration (rad/s^2) limits, positive.

    Returns
    -------
    duration, ramp : float
        Total time T and acceleration (= deceleration) time t_b, in s; ``ramp == duration / 2``
        is a triangular profile. Both are 0 when q0 == qf.

    Notes
    -----
    All joints follow q_j(t) = q0_j + D_j s(t) with one normalised profile s (0 -> 1) of peak
    rate 1 / (T - t_b) and acceleration 1 / (t_b (T - t_b)), so they start, cruise, brake and
    arrive together (a straight line in joint space, as a PTP motion). The limits
    |D_j| / (T - t_b) <= v_j and |D_j| / (t_b (T - t_b)) <= a_j read, with
    c_v = max |D_j| / v_j and c_a = max |D_j| / a_j and u = T - t_b,

    .. math:: u \\ge c_v,\\quad t_b u \\ge c_a,\\quad t_b \\le u .

    T = c_a / u + u is smallest at u = sqrt(c_a); so the profile is triangular
    (T = 2 sqrt(c_a)) when sqrt(c_a) >= c_v, else it cruises: u = c_v, t_b = c_a / c_v. The
    leading joint reaches its speed or acceleration limit, the others are slowed to arrive with it.
    """
    q0 = _positions(q0, "q0")
    n = q0.size
    D = np.abs(_vector(qf, n, "qf") - q0)
    v = _limits(qd_max, n, "qd_max")
    a = _limits(qdd_max, n, "qdd_max")
    c_v = float(np.max(D / v))
    c_a = float(np.max(D / a))
    if c_a == 0.0:
        return 0.0, 0.0
    if np.sqrt(c_a) >= c_v:
        return 2 * np.sqrt(c_a), np.sqrt(c_a)
    return c_a / c_v + c_v, c_a / c_v


def _limits(value, n, name) -> np.ndarray:
    """n finite positive limits (speeds or accelerations)."""
    limit = _vector(value, n, name)
    if np.any(limit <= 0):
        j = int(np.flatnonzero(limit <= 0)[0])
        raise ValueError(f"{name}: expected positive limits, got {limit[j]} for joint {j + 1}")
    return limit


def _trapezoid_profile(tau, duration, ramp):
    """Normalised profile s, s', s'' (0 -> 1) at elapsed times tau (K,)."""
    cruise = duration - ramp
    peak = 1.0 / cruise
    accel = peak / ramp
    tau = np.clip(tau, 0.0, duration)
    rising = tau < ramp
    falling = tau > cruise
    s = np.where(rising, 0.5 * accel * tau**2,
                 np.where(falling, 1.0 - 0.5 * accel * (duration - tau) ** 2,
                          0.5 * accel * ramp**2 + peak * (tau - ramp)))
    sd = np.where(rising, accel * tau, np.where(falling, accel * (duration - tau), peak))
    sdd = np.where(rising, accel, np.where(falling, -accel, 0.0))
    return s, sd, sdd


def trapezoidal(q0, qf, qd_max, qdd_max, dt=0.01, duration=None) -> JointTrajectory:
    """Synchronised trapezoidal-velocity motion within each joint's speed and acceleration limits.

    Parameters
    ----------
    q0, qf : array_like, shape (n,)
        Start and end positions (rad).
    qd_max, qdd_max : array_like, shape (n,)
        Limits (rad/s, rad/s^2), e.g. ``robot.qd_max`` and ``robot.qdd_max``.
    dt : float
        Largest sample spacing (s).
    duration : float, optional
        Motion time (s), at least the minimum of :func:`trapezoidal_timing`; the minimum-time
        profile is uniformly slowed down to it (velocities scale by T_min/T, accelerations by
        its square, so the limits still hold). Minimum time by default.

    Returns
    -------
    JointTrajectory
        Starts at t = 0; a single sample when q0 == qf.

    Notes
    -----
    q(t) = q0 + (qf - q0) s(t), with the normalised trapezoid s of :func:`trapezoidal_timing`:
    s'' = +A on [0, t_b], 0 while cruising, -A on [T - t_b, T].
    """
    q0 = _positions(q0, "q0")
    qf = _vector(qf, q0.size, "qf")
    dt = validation.positive(dt, "dt")
    if duration is not None:
        duration = validation.positive(duration, "duration")
    minimum, ramp = trapezoidal_timing(q0, qf, qd_max, qdd_max)
    if minimum == 0.0:
        zeros = np.zeros((1, q0.size))
        return JointTrajectory(np.zeros(1), q0[None].copy(), zeros, zeros.copy())
    if duration is None:
        duration = minimum
    elif duration < minimum * (1 - 1e-12):
        raise ValueError(f"duration: {duration:.6g} s is shorter than the minimum "
                         f"{minimum:.6g} s the joint limits allow")
    ramp *= duration / minimum
    t = _uniform_times(duration, dt, q0.size)
    s, sd, sdd = _trapezoid_profile(t, duration, ramp)
    D = qf - q0
    return JointTrajectory(t, q0 + s[:, None] * D, sd[:, None] * D, sdd[:, None] * D)


# Via points ----------------------------------------------------------------------------------
def via_velocities(via, durations) -> np.ndarray:
    """Velocities at the via points: the heuristic of Craig (Introduction to Robotics, 7.3).

    Parameters
    ----------
    via : ndarray, shape (K, n)
        Positions, K >= 2.
    durations : ndarray, shape (K - 1,)
        Segment times (s).

    Returns
    -------
    ndarray, shape (K, n)
        Zero at the two ends; at an interior point, the mean of the average speeds of the two
        adjacent segments when they have the same sign, else zero (the joint reverses there,
        so it should stop rather than overshoot).
    """
    via = np.asarray(validation.array(via, "via", [(None, None)]))
    if via.shape[0] < 2:
        raise ValueError(f"via: expected at least 2 points, got shape {via.shape}")
    durations = _durations(durations, via.shape[0] - 1)
    slopes = np.diff(via, axis=0) / durations[:, None]
    velocity = np.zeros_like(via)
    before, after = slopes[:-1], slopes[1:]
    velocity[1:-1] = np.where(np.sign(before) == np.sign(after), (before + after) / 2, 0.0)
    return velocity


def _durations(value, count) -> np.ndarray:
    """``count`` finite positive segment times."""
    durations = np.asarray(validation.vector(value, count, "durations"))
    if np.any(durations <= 0):
        raise ValueError(f"durations: expected {count} positive times, got {durations.tolist()}")
    return durations


def jtraj_via(via, qd_max, qdd_max, dt=0.01, durations=None) -> JointTrajectory:
    """Multi-segment joint trajectory passing through via points, within the joint limits.

    Parameters
    ----------
    via : array_like, shape (K, n)
        The points to pass through, in order (rad), K >= 2; the motion starts and ends at rest.
    qd_max, qdd_max : array_like, shape (n,)
        Speed and acceleration limits (rad/s, rad/s^2).
    dt : float
        Largest sample spacing (s); the via points are always samples.
    durations : array_like, shape (K - 1,), optional
        Segment times (s); by default each segment gets the minimum time of a synchronised
        trapezoid between its end points (:func:`trapezoidal_timing`).

    Returns
    -------
    JointTrajectory
        Passes exactly through every via point at the segment boundaries.

    Notes
    -----
    Each segment is a :func:`quintic` whose end velocities are :func:`via_velocities` and whose
    end accelerations are zero, so q, qd and qdd are continuous. If the result would exceed a
    limit, all durations are multiplied by k = max(1, max|qd| / qd_max, sqrt(max|qdd| / qdd_max))
    (peaks found on a fine grid): a uniform time scaling q(t / k) divides velocities by k and
    accelerations by k^2, keeps the shape and passes through the same points.
    """
    via = np.asarray(validation.array(via, "via", [(None, None)]))
    if via.shape[0] < 2 or via.shape[1] < 1:
        raise ValueError(f"via: expected a (K, n) array of K >= 2 finite points, got shape {via.shape}")
    K, n = via.shape
    v = _limits(qd_max, n, "qd_max")
    a = _limits(qdd_max, n, "qdd_max")
    dt = validation.positive(dt, "dt")
    if durations is None:
        durations = [max(trapezoidal_timing(via[k], via[k + 1], v, a)[0], dt) for k in range(K - 1)]
    durations = _durations(durations, K - 1)

    def peaks(durations):
        velocity = via_velocities(via, durations)
        ratio = 1.0
        for k in range(K - 1):
            _, qd, qdd = quintic(via[k], via[k + 1], durations[k],
                                 np.linspace(0, durations[k], _PEAK_SAMPLES), velocity[k], velocity[k + 1])
            ratio = max(ratio, np.max(np.abs(qd) / v), np.sqrt(np.max(np.abs(qdd) / a)))
        return ratio

    durations = durations * peaks(durations)
    validation.result_size(float(np.sum(np.ceil(durations / dt - 1e-9) + 1)), 8 * (3 * n + 1),
                           "dt", f"{K - 1} segments sampled every {dt:.3g} s")
    velocity = via_velocities(via, durations)
    starts = np.concatenate([[0.0], np.cumsum(durations)])
    # Each segment is sampled on its own uniform grid, so the via points are samples exactly.
    pieces = []
    for k in range(K - 1):
        tau = _uniform_times(durations[k], dt)[(1 if k else 0):]
        q, qd, qdd = quintic(via[k], via[k + 1], durations[k], tau, velocity[k], velocity[k + 1])
        pieces.append((starts[k] + tau, q, qd, qdd))
    t, q, qd, qdd = (np.concatenate(part) for part in zip(*pieces))
    return JointTrajectory(t, q, qd, qdd)


# Quaternions and SLERP -----------------------------------------------------------------------
def rotation_to_quaternion(R) -> np.ndarray:
    """Unit quaternion (w, x, y, z), w >= 0, of rotation matrices: (4,) or (N, 4).

    Notes
    -----
    The products P_ij = 4 q_i q_j are linear in R (diagonal 1 + trace and 1 + 2 R_ii - trace,
    off-diagonal sums and differences of R_ij, R_ji). Reading q from the row of the largest
    diagonal entry, q_j = P_kj / sqrt(4 P_kk), divides by at least 1/2 for every rotation
    (Shepperd's method), so no rotation is ill conditioned.
    """
    R = np.asarray(validation.rotations(R, "R"))
    single = R.ndim == 2
    R = R.reshape(-1, 3, 3)
    trace = np.trace(R, axis1=1, axis2=2)
    a = R[:, 2, 1] - R[:, 1, 2]
    b = R[:, 0, 2] - R[:, 2, 0]
    c = R[:, 1, 0] - R[:, 0, 1]
    d = R[:, 0, 1] + R[:, 1, 0]
    e = R[:, 0, 2] + R[:, 2, 0]
    f = R[:, 1, 2] + R[:, 2, 1]
    P = np.stack([np.stack([1 + trace, a, b, c], axis=1),
                  np.stack([a, 1 + 2 * R[:, 0, 0] - trace, d, e], axis=1),
                  np.stack([b, d, 1 + 2 * R[:, 1, 1] - trace, f], axis=1),
                  np.stack([c, e, f, 1 + 2 * R[:, 2, 2] - trace], axis=1)], axis=1)
    pivot = np.argmax(np.diagonal(P, axis1=1, axis2=2), axis=1)
    rows = P[np.arange(R.shape[0]), pivot]
    quat = rows / (2 * np.sqrt(rows[np.arange(R.shape[0]), pivot]))[:, None]
    quat *= np.where(quat[:, :1] < 0, -1.0, 1.0)
    quat /= np.linalg.norm(quat, axis=1, keepdims=True)
    return quat[0] if single else quat


def quaternion_to_rotation(quat) -> np.ndarray:
    """Rotation matrices of quaternions (w, x, y, z) (normalised first): (3, 3) or (N, 3, 3)."""
    quat = _quaternions(quat, "quat", batch=True)
    single = quat.ndim == 1
    w, x, y, z = (quat.reshape(-1, 4) / np.linalg.norm(quat.reshape(-1, 4), axis=1, keepdims=True)).T
    R = np.stack([
        1 - 2 * (y * y + z * z), 2 * (x * y - w * z), 2 * (x * z + w * y),
        2 * (x * y + w * z), 1 - 2 * (x * x + z * z), 2 * (y * z - w * x),
        2 * (x * z - w * y), 2 * (y * z + w * x), 1 - 2 * (x * x + y * y)], axis=1).reshape(-1, 3, 3)
    return R[0] if single else R


def _quaternions(value, name, batch=False) -> np.ndarray:
    """A quaternion (4,) (or a batch (N, 4)) of finite numbers, none of them zero."""
    quat = np.asarray(validation.array(value, name, [(4,), (None, 4)] if batch else [(4,)]))
    norms = np.linalg.norm(quat.reshape(-1, 4), axis=1)
    if not np.all(norms > 0):
        raise ValueError(f"{name}: expected non-zero quaternions, got a zero one")
    return quat


def slerp(quat0, quat1, s) -> np.ndarray:
    """Spherical linear interpolation between two unit quaternions: (K, 4) for s of shape (K,).

    Notes
    -----
    .. math:: q(s) = \\frac{\\sin((1-s)\\Omega)}{\\sin\\Omega} q_0 + \\frac{\\sin(s\\Omega)}{\\sin\\Omega} q_1,
              \\quad \\cos\\Omega = q_0 \\cdot q_1

    with q1 negated first if q0 . q1 < 0 (the shorter of the two arcs: q and -q are the same
    rotation). The rotation turns about a fixed axis at a constant rate in s. Near Omega = 0 the
    normalised linear interpolation is used (it agrees to O(Omega^2)).
    """
    q0 = _quaternions(quat0, "quat0")
    q1 = _quaternions(quat1, "quat1")
    q0 = q0 / np.linalg.norm(q0)
    q1 = q1 / np.linalg.norm(q1)
    s = np.atleast_1d(np.asarray(validation.array(s, "s", [(), (None,)])))[:, None]
    cos_omega = float(q0 @ q1)
    if cos_omega < 0:
        q1, cos_omega = -q1, -cos_omega
    if cos_omega > 1 - 1e-12:
        quat = (1 - s) * q0 + s * q1
    else:
        omega = np.arccos(cos_omega)
        quat = (np.sin((1 - s) * omega) * q0 + np.sin(s * omega) * q1) / np.sin(omega)
    return quat / np.linalg.norm(quat, axis=1, keepdims=True)


def ctraj(T0, T1, s) -> np.ndarray:
    """Cartesian straight-line path between two poses (roboticstoolbox ``ctraj``).

    Parameters
    ----------
    T0, T1 : array_like, shape (4, 4)
        Start and end poses.
    s : array_like, shape (K,)
        Path parameter in [0, 1] at each sample, e.g. a quintic time law
        ``quintic([0], [1], T, t)[0][:, 0]``.

    Returns
    -------
    ndarray, shape (K, 4, 4)

    Notes
    -----
    p(s) = p0 + s (p1 - p0); R(s) from :func:`slerp` of the two orientations, so the tool
    point moves on the segment and the tool turns about one fixed axis.
    """
    T0 = np.asarray(validation.transforms(T0, "T0", batch=False))
    T1 = np.asarray(validation.transforms(T1, "T1", batch=False))
    s = np.atleast_1d(np.asarray(validation.array(s, "s", [(), (None,)])))
    validation.result_size(s.size, 8 * 16, "s", "the path")
    if np.any((s < -1e-12) | (s > 1 + 1e-12)):
        raise ValueError("s: expected path parameters in [0, 1]")
    T = np.tile(np.eye(4), (s.size, 1, 1))
    T[:, :3, 3] = T0[:3, 3] + s[:, None] * (T1[:3, 3] - T0[:3, 3])
    T[:, :3, :3] = quaternion_to_rotation(slerp(rotation_to_quaternion(T0[:3, :3]),
                                                rotation_to_quaternion(T1[:3, :3]), s))
    return T


# Cartesian paths in joint space --------------------------------------------------------------
def _solve_path(robot, T, q_start):
    """Joint solutions along poses T (K, 4, 4), keeping the branch: at each pose the solution
    nearest the previous one (closed form, or the numeric solver for an arm without one).

    Returns q (K, n) (NaN rows where a pose has no solution) and a success flag per pose.
    """
    solution = ikine_path(robot, T, q_start)
    return solution.q, solution.success


@dataclass(frozen=True)
class PathEvent:
    """A run of consecutive samples where something needs attention.

    ``kind`` is ``"speed"`` (``detail`` names the joint), ``"singularity"`` (``detail`` names
    wrist/elbow/shoulder), ``"ik"`` (no solution) or ``"branch"`` (a joint jumped by more than
    ``max_step`` between samples). ``start``/``stop`` are sample indices (inclusive), ``t0``/``t1``
    their times; ``peak`` is the largest |qd| / qd_max for speed events, else NaN.
    """

    kind: str
    detail: str
    start: int
    stop: int
    t0: float
    t1: float
    peak: float = float("nan")


@dataclass(frozen=True)
class CartesianPath(JointTrajectory):
    """A Cartesian line in joint space: the :class:`JointTrajectory` fields plus the poses and a report.

    Attributes
    ----------
    T : ndarray, shape (T, 4, 4)
        Commanded tool poses.
    ik_ok : ndarray of bool, shape (T,)
    speed_ratio : ndarray, shape (T, n)
        |qd| / qd_max at each sample (> 1 where a speed limit is exceeded).
    events : list of PathEvent
    """

    T: np.ndarray = field(default=None)
    ik_ok: np.ndarray = field(default=None)
    speed_ratio: np.ndarray = field(default=None)
    events: list = field(default_factory=list)

    def report(self) -> list:
        """One line of text per event (empty list when the path is clean)."""
        lines = []
        for e in self.events:
            extra = f", peak abs(qd)/qd_max = {e.peak:.2f}" if e.kind == "speed" else ""
            lines.append(f"{e.kind} ({e.detail}): samples {e.start}..{e.stop}, "
                         f"t = {e.t0:.3f}..{e.t1:.3f} s{extra}")
        return lines


def _runs(mask) -> list:
    """(start, stop) index pairs, inclusive, of the runs of True in a 1-D bool array."""
    edges = np.diff(np.concatenate([[0], mask.astype(np.int8), [0]]))
    return list(zip(np.flatnonzero(edges == 1), np.flatnonzero(edges == -1) - 1))


def ctraj_joints(robot, T0, T1, t, q_start, max_step=np.radians(10), **singularity_tolerances) -> CartesianPath:
    """A straight-line tool motion converted to joints, keeping the branch of ``q_start``.

    Parameters
    ----------
    robot : Robot
    T0, T1 : array_like, shape (4, 4)
        Start and end tool poses (world frame).
    t : array_like, shape (T,)
        Increasing times (s); the path parameter follows the quintic time law from 0 at t[0] to
        1 at t[-1] (at rest at both ends).
    q_start : array_like, shape (n,)
        Joint state at T0 (or close to it): it selects the branch (shoulder, elbow, wrist flip).
    max_step : float
        Largest joint change between two samples (rad) before a ``"branch"`` event is reported.
    **singularity_tolerances
        Passed to :func:`kr16_models.analysis.singularities`.

    Returns
    -------
    CartesianPath
        qd and qdd by second-order finite differences of the joint solutions.

    Notes
    -----
    Each pose is solved starting from the previous solution, so the solution stays on the
    branch it starts on; at a singularity the joint speeds needed for a constant tool speed grow
    without bound, which the ``speed`` and ``singularity`` events show.
    """
    validation.robot(robot)
    t = _times(t)
    validation.result_size(t.size, 8 * (16 + 4 * robot.n), "t", "the path")
    q_start = np.asarray(validation.vector(q_start, robot.n, "q_start"))
    max_step = validation.positive(max_step, "max_step")
    s = quintic(np.zeros(1), np.ones(1), t[-1] - t[0], t - t[0])[0][:, 0]
    T = ctraj(T0, T1, s)
    q, ok = _solve_path(robot, T, q_start)
    if t.size > 2:
        qd = np.gradient(q, t, axis=0, edge_order=2)
        qdd = np.gradient(qd, t, axis=0, edge_order=2)
    else:  # two samples: the straight difference (second order needs three)
        qd = np.gradient(q, t, axis=0)
        qdd = np.gradient(qd, t, axis=0)
    with np.errstate(invalid="ignore"):  # NaN rows where a pose has no solution
        ratio = np.abs(qd) / robot.qd_max
    events = []

    def add(kind, detail, mask, peak=None):
        for start, stop in _runs(mask):
            value = float(np.max(peak[start:stop + 1])) if peak is not None else float("nan")
            events.append(PathEvent(kind, detail, int(start), int(stop), float(t[start]), float(t[stop]), value))

    add("ik", "no solution", ~ok)
    jumps = np.concatenate([[False], np.any(np.abs(np.diff(q, axis=0)) > max_step, axis=1)])
    add("branch", "joint jump", jumps)
    for j in range(robot.n):
        add("speed", robot.model.joint_names[j], ratio[:, j] > 1, ratio[:, j])
    # Singularities of the solved samples only (an unsolved one is an "ik" event already).
    kinds = [()] * t.size
    if np.any(ok):
        for index, found in zip(np.flatnonzero(ok), singularities(robot, q[ok],
                                                                  **singularity_tolerances)):
            kinds[index] = found
    else:
        singularities(robot, q_start, **singularity_tolerances)  # still check the tolerances
    for kind in ("wrist", "elbow", "shoulder"):
        add("singularity", kind, np.array([kind in k for k in kinds]))
    return CartesianPath(t, q, qd, qdd, T=T, ik_ok=ok, speed_ratio=ratio, events=events)
