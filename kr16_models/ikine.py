"""Inverse kinematics: every closed-form solution, joint limits, the nearest one, paths.

For an arm with a spherical wrist, and for an arm of the UR family (axes 2, 3 and 4 parallel),
the generator emits a closed-form kernel ``ikine`` (Paul's method, ``generator/
inverse_kinematics.py``; for a spherical wrist with decoupling at the wrist centre) that
returns all eight branches of ``base . 0T_n(q) . tool = T`` at once. ``robot.model.
inverse_kinematics`` says which (``"closed form (spherical wrist)"``, ``"closed form (UR
family)"`` or ``"numeric only"``), as do the manifest and ``repr(robot)``. This module applies the joint
limits to them, moves each revolute joint by a multiple of 2 pi to the representative nearest a
reference configuration (so that the wide A4, A6 of the KR 16-2, +-350 deg, and the endless A6
of the KR 16 arc HW come back near where the arm is), and picks the solution nearest the
reference. An arm without a closed form falls back to the numeric solver
(:func:`kr16_models.ikine_numeric.ikine_lm`).

Branches and configurations: spherical wrist
--------------------------------------------
Branch ``b = 4 i1 + 2 i3 + i4`` of the kernel: ``i1`` the root of the shoulder equation (type
2 in q1), ``i3`` the root of the elbow equation (type 8), ``i4`` the root of the wrist equation
(type 2 in q4; the second root is the wrist flip: q4 + pi, q5 -> -q5, q6 + pi). Each solution
comes with its configuration as KUKA's Status bits, computed from the solution itself:

* bit 0 (1): the wrist centre has a negative x in the A1 frame (behind axis 1: KUKA's
  "overhead area"); 0 is the "basic area";
* bit 1 (2): A3 at or above the angle where the arm is stretched (wrist centre on the line
  through axes 2 and 3): the elbow-up side for a floor-mounted arm in its basic area. For
  arms whose axes 3 and 4 intersect this is A3 >= 0; the KR16 has an offset (0.035 m, arc HW:
  0.17 m), so the threshold is atan(0.035 / 0.67) = -2.99 deg (arc HW: -14.1 deg);
* bit 2 (4): A5 <= 0 (the wrist flip).

For the KR 16-2 (``kr16``, ``kr16_mdh``) and the arc HW, branches 0..7 have Status 2, 6, 0, 4
(basic area: elbow up, then down; each with A5 > 0, then its flip A5 <= 0) and 3, 7, 1, 5 (the
same in the overhead area); tests/test_ikine.py checks this and the bits against the geometry
of each solution. (For the PUMA 560, 3, 7, 1, 5, 2, 6, 0, 4: its first shoulder root is the
"overhead" one by this definition.)
Sources and uncertainty: bit 0 follows KUKA's definition (x of the wrist root point in the A1
coordinate system, quoted from the KSS expert programming manual); bits 1 and 2 follow the
KUKA-compatible STAT definition of the Siemens Sinumerik programming manual (bit 1 = 1 for
A3 >= 0 on robots whose axes 3 and 4 intersect, "the angle depends on the offset" otherwise,
which we read as the stretched-arm angle; bit 2: Siemens writes A5 < 0, KUKA's manual and this
module A5 <= 0). Check the polarity of bits 1 and 2 on a controller before using them to
command a KUKA robot.

Branches and configurations: the UR family
------------------------------------------
Branch ``b = 4 i1 + 2 i5 + i3`` (the order of Hawkins's solution and of ROS-Industrial's
ur_kinematics): ``i1`` the root of the shoulder equation (type 2 in q1), ``i5`` the root of the
wrist equation (q5 = +-acos of the angle between axes 2 and 6), ``i3`` the elbow root (type 8).
The configuration bits, computed from each solution's geometry in the robot's base frame (all
functions of sines and cosines, so the same for every 2 pi representative):

* bit 0 (1, :data:`UR_SHOULDER_RIGHT`): shoulder right. Seen from above (looking down axis 1),
  facing the wrist point (the origin of frame 5, where axes 5 and 6 meet), the plane in which
  the upper arm and the forearm move lies to the right of axis 1; 0 is shoulder left;
* bit 1 (2, :data:`UR_ELBOW_DOWN`): elbow down. For an arm reaching out in front (the wrist
  point on the side the shoulder faces), the elbow (axis 3) lies below the line from the
  shoulder (axis 2) to the wrist (axis 4), "below" along axis 1; mirrored for an arm reaching
  back over its base; 0 is elbow up. The bit changes only where the arm is stretched or folded
  (sin q3 = 0) or at the shoulder singularity, so that a branch keeps its configuration;
* bit 2 (4, :data:`UR_WRIST_DOWN`): wrist down, sin q5 < 0 (q5 in (-pi, 0) modulo 2 pi: axis 6
  tilted to the other side of the plane of axes 4 and 5); 0 is wrist up, Hawkins's
  q5 = +acos(...) root.

For the UR5 at q = 0 (arm stretched along -x0) the configuration is 0 (shoulder left; the elbow
and the wrist on their boundaries count as up); at q = (0, -90, 90, -90, -90, 0) deg (upper arm
up, forearm forward, tool down) it is 4: shoulder left, elbow up, wrist down. :data:`CONFIGURATION_BITS` names the
bits of both families; :func:`configuration_names` spells a configuration out.

Degenerate cases
----------------
* Out of reach: a branch whose discriminant is negative has no solution: it is not valid and
  its row of :func:`ikine_all` is NaN (in the C kernel too: ``solutions`` NaN, ``valid`` 0,
  ``status`` -1); no branch with a solution gives status UNREACHABLE.
* Joint limits: a branch with a joint outside its limits is not valid but keeps its angles
  in :func:`ikine_all` (``reason`` OUTSIDE_LIMITS); if branches with a solution exist but
  none is within the limits, status OUTSIDE_LIMITS.
* Shoulder singularity (wrist centre on axis 1): q1 = q_ref[0] (and q_ref[0] + pi overhead).
* Wrist singularity (q5 = 0, axes 4 and 6 aligned: only q4 + q6 is defined): q4 = q_ref[3]
  (and q_ref[3] + pi for the flipped branch). UR family: sin q5 = 0 (axis 6 parallel to axes
  2, 3 and 4: only q2 + q3 + q4 +- q6 is defined): q6 = q_ref[5], and q_ref[5] + pi on the
  second wrist root (the flip of the first).
* Workspace boundary (arm stretched or folded): the two elbow roots meet; a discriminant down
  to -1e-12 (relative) counts as zero, so that poses computed from such configurations are
  reached despite rounding.

Results
-------
:func:`ikine` and :func:`ikine_path` return an :class:`IKSolution`; for one pose its fields
are a (n,) array and scalars, for a batch (N, n) and (N,) arrays. They never raise for an
unreachable pose: ``success`` is False, ``q`` is NaN and ``status`` says why.

What a success means
--------------------
Every pose must be a rigid transform (the check of the robot's ``base`` and ``tool``: rotation
orthonormal within 1e-9, determinant +1, last row 0 0 0 1), or ValueError names it. A returned
solution (``success`` True, a ``valid`` branch) has been checked: ``fkine(q)`` reproduces the
pose within :data:`IK_TOLERANCE` (1e-9, m and per rotation entry). The reference of a limited
revolute joint must lie within a turn of its range (ValueError otherwise); that of an endless
joint is reduced exactly modulo 2 pi for the kernel and its turns added back, so the solution
is still the representative nearest it (beyond :data:`ENDLESS_REFERENCE_BOUND`, 2^20 rad, a
joint value cannot hold those turns to 1e-9: the reference then counts modulo 2 pi only).
"""

from __future__ import annotations

import json
from typing import NamedTuple

import numpy as np

from . import _compiled, validation
from .ikine_numeric import ikine_lm

ikine_select = _compiled("ikine_select")

#: A returned solution's FK reproduces its pose within this (m, and per rotation entry).
IK_TOLERANCE = ikine_select.IK_TOLERANCE
#: Beyond this (rad) an endless joint's reference counts modulo 2 pi only.
ENDLESS_REFERENCE_BOUND = ikine_select.ENDLESS_REFERENCE_BOUND

#: ``status`` of a solution: solved, pose out of reach, out of the joint limits, numeric
#: solver not converged, closed-form solutions within the limits that fail the FK check (their
#: FK misses the pose by more than IK_TOLERANCE; never returned as a success).
SOLVED, UNREACHABLE, OUTSIDE_LIMITS, NOT_CONVERGED, INACCURATE = 0, 1, 2, 3, 4
STATUS_TEXT = {SOLVED: "solved", UNREACHABLE: "pose out of reach",
               OUTSIDE_LIMITS: "pose reachable only outside the joint limits",
               NOT_CONVERGED: "numeric solver did not converge",
               INACCURATE: "no solution reproduces the pose within IK_TOLERANCE"}
#: Branches of the closed form: shoulder x elbow x wrist.
BRANCHES = 8
#: The kinds of inverse kinematics (``robot.model.inverse_kinematics``).
SPHERICAL_WRIST, UR_FAMILY, NUMERIC_ONLY = ("closed form (spherical wrist)",
                                            "closed form (UR family)", "numeric only")
#: Configuration bits of the UR family (module docstring).
UR_SHOULDER_RIGHT, UR_ELBOW_DOWN, UR_WRIST_DOWN = 1, 2, 4
#: Per kind of closed form, (bit, meaning when set, meaning when clear) of its configuration.
CONFIGURATION_BITS = {
    SPHERICAL_WRIST: ((1, "overhead area", "basic area"),
                      (2, "A3 at or above its stretched-arm angle", "A3 below it"),
                      (4, "A5 <= 0", "A5 > 0")),
    UR_FAMILY: ((UR_SHOULDER_RIGHT, "shoulder right", "shoulder left"),
                (UR_ELBOW_DOWN, "elbow down", "elbow up"),
                (UR_WRIST_DOWN, "wrist down", "wrist up")),
}


def configuration_names(robot, configuration) -> tuple:
    """The meaning of a configuration code of ``robot`` (an ``IKSolution.configuration`` or an
    entry of ``AllSolutions.configuration``), one phrase per bit.

    Examples
    --------
    >>> from kr16_models import Robot
    >>> configuration_names(Robot("ur5"), 3)
    ('shoulder right', 'elbow down', 'wrist up')
    """
    validation.robot(robot)
    bits = CONFIGURATION_BITS.get(robot.model.inverse_kinematics)
    if bits is None:
        raise ValueError(f"robot: {robot.name} has no closed-form configurations "
                         f"({robot.model.inverse_kinematics})")
    code = validation.integer(configuration, "configuration", 0, 7)
    return tuple(when_set if code & bit else when_clear for bit, when_set, when_clear in bits)


class IKSolution(NamedTuple):
    """The solution nearest the reference.

    Attributes
    ----------
    q : ndarray, (n,) or (N, n)
        Joint values (rad or m); NaN where not solved.
    success : bool or ndarray of bool, () or (N,)
    status : int or ndarray of int, () or (N,)
        SOLVED, UNREACHABLE, OUTSIDE_LIMITS or NOT_CONVERGED (see STATUS_TEXT).
    configuration : int or ndarray of int, () or (N,)
        Configuration bits of q, per family (module docstring: KUKA's Status bits for a
        spherical wrist, shoulder/elbow/wrist for the UR family); -1 if not solved or from the
        numeric solver.
    """

    q: np.ndarray
    success: object
    status: object
    configuration: object


#: What the compiled solver builds for ikine (ikine_select.Solver.solution): the result type
#: and its status codes.
_RESULT = (IKSolution, SOLVED, UNREACHABLE, OUTSIDE_LIMITS, INACCURATE)


class AllSolutions(NamedTuple):
    """Every branch of the closed form, after the joint limits.

    Attributes
    ----------
    solutions : ndarray, (8, n) or (N, 8, n)
        Joint values per branch (rad or m), each revolute joint the representative nearest the
        reference within its limits. A branch without a solution (pose out of its reach) is a
        row of NaN, never a plausible configuration. A branch that solves the pose only
        outside the joint limits keeps its angles: the joints without a value within their
        limits take the value nearest the reference (beyond a limit), the others their
        representative.
    valid : ndarray of bool, (8,) or (N, 8)
        The branch solves the pose within the joint limits.
    configuration : ndarray of int, (8,) or (N, 8)
        Configuration bits of each branch, per family (module docstring), also for a branch
        outside the limits; -1 for a branch without a solution.

    Notes
    -----
    :attr:`reason` says why each branch is not valid: SOLVED (valid), UNREACHABLE (no
    solution: NaN row) or OUTSIDE_LIMITS, the codes of :data:`STATUS_TEXT`. A branch outside
    the limits shows which joints are at fault by ``(q < q_min) | (q > q_max)``.
    """

    solutions: np.ndarray
    valid: np.ndarray
    configuration: np.ndarray

    @property
    def reason(self) -> np.ndarray:
        """Why each branch is not valid, (8,) or (N, 8) int: SOLVED, UNREACHABLE (the branch
        has no solution, its row is NaN) or OUTSIDE_LIMITS (it solves the pose with a joint
        beyond its limits)."""
        no_solution = np.isnan(self.solutions).any(axis=-1)
        return np.where(self.valid, SOLVED, np.where(no_solution, UNREACHABLE, OUTSIDE_LIMITS))


class _Limits:
    """Per-robot arrays of the selection, built once per robot object."""

    __slots__ = ("solver", "nominal", "n", "q_min", "q_max", "periodic", "weights", "middle",
                 "_kernels", "_a5_bit")

    def __init__(self, robot):
        model = robot.model
        self.n = model.n
        self.q_min = np.ascontiguousarray(model.q_min, dtype=float)
        self.q_max = np.ascontiguousarray(model.q_max, dtype=float)
        self.periodic = np.array([t == "revolute" for t in model.joint_types], dtype=np.uint8)
        # Distance weights 1 / qd_max^2: the nearest solution is about the quickest to reach
        # (weight 1 for a joint whose description gives no speed limit).
        speeds = np.where(np.isfinite(model.qd_max), model.qd_max, 1.0)
        self.weights = np.ascontiguousarray(1.0 / speeds ** 2)
        bounded = np.isfinite(self.q_min) & np.isfinite(self.q_max)
        middle = np.where(bounded, (np.where(bounded, self.q_min, 0.0)
                                    + np.where(bounded, self.q_max, 0.0)) / 2, 0.0)
        self.middle = np.ascontiguousarray(middle)
        # KUKA's A5 bit follows A5's representative; the UR family's bits are periodic.
        self._kernels, self._a5_bit = robot._kernels, model.inverse_kinematics != UR_FAMILY
        capsules = getattr(robot._kernels, "CAPSULES", {})
        self.solver = self.nominal = None
        if "ikine" in capsules:
            self.solver = self.make_solver()
            if "ikine_nominal" in capsules:  # the description's base and tool compiled in
                self.nominal = self.make_solver(frames=False)

    def make_solver(self, frames=True, check=True, batches=True):
        """A :class:`~kr16_models.ikine_select.Solver` of the robot's closed form: the kernel
        that takes the base and tool (``frames``) or ``ikine_nominal``; every returned solution
        checked with the FK of the same frames (``check``); the batch kernels of the module's
        ``BATCH_CAPSULES`` (``batches``) solving the poses of a batch four per vector and
        checking the branches of ikine_all four per vector (without them, or in a module built
        without BATCH_CAPSULES: pose by pose, branch by branch, the same results). The
        robot's solvers are ``make_solver()`` and ``make_solver(frames=False)``; the benchmark
        compares them with the others."""
        kernel, fkine = ("ikine", "fkine") if frames else ("ikine_nominal", "fkine_nominal")
        capsules = self._kernels.CAPSULES
        batch = getattr(self._kernels, "BATCH_CAPSULES", {}) if batches else {}
        layout = json.loads(self._kernels.KERNELS)["ikine"]
        branches = layout["outputs"][1]["shape"][0]  # valid: one flag per branch
        return ikine_select.Solver(
            capsules[kernel], branches, self.q_min, self.q_max, self.periodic, self.weights,
            self.middle, frames=frames, fkine=capsules[fkine] if check else None,
            a5_bit=self._a5_bit, result=_RESULT, batch=batch.get(kernel),
            fkine_batch=batch.get(fkine) if check else None)

    def for_robot(self, robot):
        """The solver for the robot's current base and tool."""
        if self.nominal is not None and "ikine" in robot._specialised:
            return self.nominal
        return self.solver


def _limits(robot) -> _Limits:
    validation.robot(robot)
    cached = robot.__dict__.get("_ikine_limits")
    if cached is None:
        cached = robot.__dict__["_ikine_limits"] = _Limits(robot)
    return cached


def _bound(robot):
    """The compiled solver of ``robot`` bound to its current base and tool
    (:class:`kr16_models.ikine_select.Bound`: ``solution(T, q_ref=None)`` as :func:`ikine`,
    ``all(T, q_ref=None)`` as :func:`ikine_all`), or None for an arm without a closed form.
    :meth:`Robot.ikine <kr16_models.robot.Robot.ikine>` calls it."""
    limits = robot.__dict__.get("_ikine_limits") or _limits(robot)
    if limits.solver is None:
        return None
    return ikine_select.Bound(limits.for_robot(robot), robot._base, robot._tool, AllSolutions)


def has_closed_form(robot) -> bool:
    """Whether the robot was generated with a closed-form ``ikine`` kernel."""
    validation.robot(robot)
    return _limits(robot).solver is not None


def _poses(T):
    """(poses as (16,) or (N, 16), count or -1 for one pose), each a rigid transform."""
    T = np.asarray(validation.transforms(T, "T"))
    if T.shape == (4, 4):
        return T.ravel(), -1
    return T.reshape(T.shape[0], 16), T.shape[0]


def _reference(limits, q_ref, count, n):
    """q_ref as a C-contiguous float64 array, (n,) for one pose and (N, n) for a batch (the
    middle of the ranges by default), a limited revolute joint's value within a turn of its
    range."""
    if q_ref is None:
        ref = limits.middle
    else:
        ref = np.ascontiguousarray(validation.states(q_ref, n, "q_ref"))
        if ref.ndim == 2 and ref.shape[0] != max(count, 1):
            raise ValueError(f"q_ref: expected {'one state' if count < 0 else f'{count} states'}"
                             f" like T, got {ref.shape[0]} states")
        limited = limits.periodic.astype(bool)
        outside = limited & ((ref < limits.q_min - 2 * np.pi) | (ref > limits.q_max + 2 * np.pi))
        if np.any(outside):
            j = int(np.flatnonzero(outside.reshape(-1, n).any(axis=0))[0])
            raise ValueError(f"q_ref: joint {j + 1} is more than a turn outside its range "
                             f"[{limits.q_min[j]!r}, {limits.q_max[j]!r}]")
    if count >= 0 and ref.shape == (n,):
        return np.ascontiguousarray(np.broadcast_to(ref, (count, n)))
    return ref


def ikine_all(robot, T, q_ref=None) -> AllSolutions:
    """Every closed-form solution of ``base . 0T_n(q) . tool = T`` within the joint limits.

    Parameters
    ----------
    robot : Robot
        An arm generated with a closed form (a spherical wrist or the UR family).
    T : array_like, (4, 4) or (N, 4, 4)
        Tool pose(s) in the world frame.
    q_ref : array_like, (n,) or (N, n), optional
        Reference configuration: each revolute joint is the representative (q + 2 pi k) nearest
        it within the limits, and the singular branches take q1 or q4 from it. Default: the
        middle of the joint ranges (0 for an endless joint).

    Returns
    -------
    AllSolutions
        ``(solutions, valid, configuration)``: (8, n), (8,), (8,) for one pose, with a leading
        N for a batch, and ``reason`` (8,) or (N, 8): SOLVED, UNREACHABLE or OUTSIDE_LIMITS per
        branch. A branch without a solution is a row of NaN (configuration -1); a branch
        outside the joint limits keeps the angles that solve the pose. Never raises for an
        unreachable pose (no valid branch).

    Raises
    ------
    NotImplementedError
        If the arm has no closed form (use :func:`ikine`, which falls back to the numeric
        solver).
    """
    try:
        limits = robot.__dict__.get("_ikine_limits") or _limits(robot)
    except AttributeError:  # not a Robot: say so (checked only then, off the fast path)
        validation.robot(robot)
        raise
    if limits.solver is None:
        raise NotImplementedError(f"robot: {robot.name} has no closed-form inverse kinematics "
                                  f"({robot.model.inverse_kinematics}); ikine() falls back to "
                                  "the numeric solver")
    return tuple.__new__(AllSolutions, limits.for_robot(robot).all(T, q_ref, robot._base,
                                                                     robot._tool))


def ikine(robot, T, q_ref=None) -> IKSolution:
    """The solution of ``base . 0T_n(q) . tool = T`` nearest ``q_ref``, within the joint limits.

    The distance is ``sum_j (q_j - q_ref_j)^2 / qd_max_j^2`` (about the squared time to move
    there). For an arm without a closed form, the numeric solver
    :func:`~kr16_models.ikine_numeric.ikine_lm` starts from ``q_ref``.

    Parameters
    ----------
    robot : Robot
    T : array_like, (4, 4) or (N, 4, 4)
        Tool pose(s) in the world frame.
    q_ref : array_like, (n,) or (N, n), optional
        Reference configuration (default: the middle of the joint ranges).

    Returns
    -------
    IKSolution
        ``(q, success, status, configuration)``. An unreachable pose is not an error:
        ``success`` False, ``q`` NaN, ``status`` UNREACHABLE or OUTSIDE_LIMITS (one pose or a
        batch alike).

    Examples
    --------
    >>> import numpy as np
    >>> from kr16_models import KR16
    >>> robot = KR16()
    >>> q = np.radians([10, -80, 100, 20, 30, 40])
    >>> solution = robot.ikine(robot.fkine(q), q_ref=np.zeros(6))
    >>> bool(solution.success), bool(np.allclose(solution.q, q)), solution.configuration
    (True, True, 2)
    """
    try:
        limits = robot.__dict__.get("_ikine_limits") or _limits(robot)
    except AttributeError:  # not a Robot: say so (checked only then, off the fast path)
        validation.robot(robot)
        raise
    if limits.solver is None:
        return _numeric(robot, T, q_ref)
    # One call into compiled code, which builds the IKSolution (one pose: what a controller
    # calls, about a microsecond in all).
    return limits.for_robot(robot).solution(T, q_ref, robot._base, robot._tool)


def _numeric(robot, T, q_ref) -> IKSolution:
    """The numeric fallback, pose by pose, from q_ref (default: the middle of the ranges)."""
    poses, count = _poses(T)
    ref = _reference(_limits(robot), q_ref, count, robot.n)
    results = [ikine_lm(robot, pose.reshape(4, 4), start)
               for pose, start in zip(poses.reshape(-1, 16), ref.reshape(-1, robot.n))]
    q = np.array([r.q if r.success else np.full(robot.n, np.nan) for r in results])
    success = np.array([r.success for r in results])
    status = np.where(success, SOLVED, NOT_CONVERGED)
    if count < 0:
        return IKSolution(q[0], bool(success[0]), int(status[0]), -1)
    return IKSolution(q, success, status, np.full(count, -1, dtype=np.int64))


def ikine_path(robot, Ts, q0) -> IKSolution:
    """Follow a path of poses keeping the branch: each pose's solution is the one nearest the
    previous solution (the first one nearest ``q0``), so the arm does not flip between
    consecutive poses of a finely sampled path.

    Parameters
    ----------
    robot : Robot
    Ts : array_like, (N, 4, 4)
        The poses, in order.
    q0 : array_like, (n,)
        The configuration before the first pose.

    Returns
    -------
    IKSolution
        Batch fields ((N, n), (N,)...). A pose without a solution gets a NaN row and the path
        continues from the last solved configuration.
    """
    validation.robot(robot)
    poses = np.asarray(validation.transforms(validation.array(Ts, "Ts", [(None, 4, 4)]), "Ts"))
    previous = np.asarray(validation.vector(q0, robot.n, "q0"))
    limits = _limits(robot)
    if limits.solver is not None:  # the closed form, the whole path in one compiled loop
        return limits.for_robot(robot).solution(poses, previous, robot._base, robot._tool,
                                                follow=True)
    count = len(poses)
    q = np.full((count, robot.n), np.nan)
    success = np.zeros(count, dtype=bool)
    status = np.empty(count, dtype=np.int64)
    configuration = np.full(count, -1, dtype=np.int64)
    for k in range(count):
        solution = ikine(robot, poses[k], previous)
        status[k], configuration[k] = solution.status, solution.configuration
        if solution.success:
            q[k], success[k], previous = solution.q, True, solution.q
    return IKSolution(q, success, status, configuration)
