"""The study's printed numbers (chapter III) beside this project's models.

The study simulates a KR16 in MATLAB with Corke's Robotics Toolbox and prints, in chapter III, a
few transforms, tool poses, an inverse-kinematics round trip and Jacobians, but never the DH
table of the model it used. ``kr16_study`` (``generator/descriptions/kr16_study.toml``) is that
model reconstructed from the printed numbers, in the study's own joint coordinates. This module
holds every printed number as data (``data/thesis_values.toml``) and, for each one, computes

* the same quantity on ``kr16_study`` at the pose the study used, and the difference;
* the same quantity on the real KR 16-2 (``kr16``) at the physically corresponding pose (the
  joint coordinates mapped by :func:`to_kuka`, not the same numbers), expressed in the study's
  joint and tool conventions so that only the geometry differs;

and says what no consistent model reproduces (:func:`unreproduced`) with the searches behind
that statement. :func:`report_lines` writes it all as Markdown for ``kr16-models study
kr16_study``; docs/study.md explains how the model was found.

Conventions
-----------
A KUKA axis vector of the physically corresponding pose is ``A = AXIS_SIGN * q + AXIS_OFFSET``
(:func:`to_kuka`): the study's zero pose has the forearm pointing down, which is A3 = +90 deg.
The study's tool frame is the KR 16-2's ``tool0`` turned by pi about its z axis
(:data:`TOOL_IN_TOOL0`); a Jacobian of the KR 16-2 in the study's coordinates is its own times
``diag(AXIS_SIGN)`` (``dA/dq``).
"""

from __future__ import annotations

import tomllib
from dataclasses import dataclass, replace
from importlib import resources

import numpy as np

from . import analysis, trajectory, validation
from .reference import kinematics as reference
from .robot import Robot
from .verify import rigid_transform

#: The reconstructed model of the study and the real arm it is compared with.
STUDY_ROBOT = "kr16_study"
REAL_ROBOT = "kr16"

#: Every printed value has 4 decimals: it is the true value to within half its last digit.
PRINTED_TOLERANCE = 5e-5

#: ``A = AXIS_SIGN * q + AXIS_OFFSET``: KUKA axis angles (rad) of the study's joint vector q.
AXIS_SIGN = np.array([-1.0, 1.0, 1.0, 1.0, 1.0, 1.0])
AXIS_OFFSET = np.array([0.0, 0.0, np.pi / 2, 0.0, 0.0, 0.0])

#: The study's tool frame in the KR 16-2's tool0 frame (both at the flange, z out of it).
TOOL_IN_TOOL0 = rigid_transform([0.0, 0.0, 1.0], np.pi, [0.0, 0.0, 0.0])

#: The study's joint vectors (its own coordinates, rad). ``zero`` and ``ready`` are the
#: toolbox's qz and qr; ``jacobian`` is the pose of the toolbox's Jacobian demonstration, which
#: the study's text does not name (found by :func:`fit_pose`); ``ikine`` is printed (as
#: 0 -0.7854 -0.7854 0 0.3927 0: the demonstration's -pi/4, -pi/4, pi/8).
POSES = {
    "zero": np.zeros(6),
    "ready": np.array([0.0, np.pi / 2, -np.pi / 2, 0.0, 0.0, 0.0]),
    "jacobian": np.array([0.1, 0.75, -2.25, 0.0, 0.75, 0.0]),
    "ikine": np.array([0.0, -np.pi / 4, -np.pi / 4, 0.0, np.pi / 8, 0.0]),
}

#: The toolbox's time vector 0:0.056:2 (36 samples, the last at 1.96 s); the tenth sample is
#: t = 0.504 s, a fraction 0.504 / 1.96 of the motion.
TIME = np.arange(36) * 0.056

#: What the study shows as a figure or announces in words, without printing a number.
WITHOUT_NUMBERS = (
    ("III.4", "joint trajectory qz -> qr, velocity and acceleration of joints 2 and 3",
     "figures III.2, III.3 only"),
    ("III.5", "tool x, y, z along the trajectory and the x-z path", "figures III.4, III.5 only"),
    ("III.6", "animation, two robots, several views, teach pendant", "figures III.6 to III.9 only"),
    ("III.7", "ikine at the ready pose (the singular case)", "described, no number printed"),
    ("III.7", "ikine along a Cartesian straight line", "figures III.10, III.11 only"),
    ("III.8", "joint rates of resolved-rate control (Ji times a velocity)", "described, none printed"),
    ("III.8", "Yoshikawa's and Asada's manipulability", "named, 'not well conditioned', no value"),
    ("III.9", "rne at the zero pose, qd = 5 rad/s, qdd = 1 rad/s^2",
     "announced ('les couples communs exiges sont'), no value printed"),
    ("III.9", "torques, gravity torques and their ratio along the trajectory",
     "figures III.12 to III.14 only"),
    ("III.9", "M(1,1) along the trajectory", "figure III.15 only"),
    ("III.10", "forward dynamics: the arm falling from the zero pose", "figures III.16, III.17 only"),
)


# --------------------------------------------------------------------------------------------
# The printed values
# --------------------------------------------------------------------------------------------

@dataclass(frozen=True)
class Printed:
    """One quantity as the study prints it.

    Attributes
    ----------
    key : str
        Its name in ``data/thesis_values.toml`` (``"jacob0"``).
    section, label : str
        Where the study prints it and what it calls it.
    value : ndarray
        As printed (a printed -0.0000 is 0).
    pose : str or None
        A key of :data:`POSES` (or ``"jtraj_first"``, ``"jtraj_tenth"``); None for the
        transforms of III.3, which do not depend on a robot.
    """

    key: str
    section: str
    label: str
    value: np.ndarray
    pose: str | None


def printed_values() -> dict:
    """Every quantity the study prints in chapter III, ``{key: Printed}``, in printed order."""
    text = resources.files(__package__).joinpath("data/thesis_values.toml").read_text(encoding="utf-8")
    return {key: Printed(key, entry["section"], entry["label"], np.array(entry["value"], dtype=float),
                         entry.get("pose"))
            for key, entry in tomllib.loads(text).items()}


# --------------------------------------------------------------------------------------------
# III.3: transforms (robot independent)
# --------------------------------------------------------------------------------------------

def euler_zyz(R) -> np.ndarray:
    """ZYZ Euler angles ``(phi, theta, psi)``, ``R = Rz(phi) Ry(theta) Rz(psi)``, as the
    toolbox's ``tr2eul`` returns them (theta in [0, pi]; phi = 0 when theta is 0 or pi).

    Examples
    --------
    >>> np.round(euler_zyz(rigid_transform([0, 1, 0], 0.3, [0, 0, 0])[:3, :3]), 12) + 0.0
    array([0. , 0.3, 0. ])
    """
    R = np.asarray(validation.rotations(R, "R", batch=False))
    if abs(R[0, 2]) < 1e-12 and abs(R[1, 2]) < 1e-12:
        # theta = 0 or pi: only phi +- psi is defined; phi is set to 0.
        return np.array([0.0, np.arctan2(0.0, R[2, 2]), np.arctan2(R[1, 0], R[0, 0])])
    phi = np.arctan2(R[1, 2], R[0, 2])
    c, s = np.cos(phi), np.sin(phi)
    theta = np.arctan2(c * R[0, 2] + s * R[1, 2], R[2, 2])
    psi = np.arctan2(-s * R[0, 0] + c * R[1, 0], -s * R[0, 1] + c * R[1, 1])
    return np.array([phi, theta, psi])


def transforms() -> dict:
    """The transforms of III.3, computed with the project's rigid-transform helper.

    Returns
    -------
    dict
        Keyed as in ``data/thesis_values.toml``: 4x4 transforms, the new frame's origin (4,),
        and the orientation of the chained transform as ZYZ Euler angles and as roll, pitch,
        yaw (3,) (``R = Rz(yaw) Ry(pitch) Rx(roll)``, printed in the order roll, pitch, yaw).
    """
    none = [0.0, 0.0, 0.0]
    translation = rigid_transform([1, 0, 0], 0.0, [0.5, 0.0, 0.0])
    rot_y = rigid_transform([0, 1, 0], np.pi / 2, none)
    rot_z = rigid_transform([0, 0, 1], -np.pi / 2, none)
    chained = translation @ rot_y @ rot_z
    rot_x_half = rigid_transform([1, 0, 0], np.pi / 2, none)
    rot_z_eighth = rigid_transform([0, 0, 1], -np.pi / 8, none)
    return {
        "transl_x": translation, "roty_90": rot_y, "rotz_minus_90": rot_z, "chained": chained,
        "chained_origin": chained @ np.array([0.0, 0.0, 0.0, 1.0]),
        "chained_euler": euler_zyz(chained[:3, :3]),
        "chained_rpy": reference.rpy_from_rotation(chained[:3, :3]),
        "rotx_rotz": rot_x_half @ rot_z_eighth, "rotz_rotx": rot_z_eighth @ rot_x_half,
    }


# --------------------------------------------------------------------------------------------
# The robot-dependent quantities, on the study's model and on the real arm
# --------------------------------------------------------------------------------------------

def to_kuka(q) -> np.ndarray:
    """KUKA axis angles (rad) of the pose the study's joint vector ``q`` describes: (..., 6)."""
    return AXIS_SIGN * np.asarray(validation.states(q, 6, "q")) + AXIS_OFFSET


def from_kuka(A) -> np.ndarray:
    """The study's joint vector of the KUKA axis angles ``A`` (rad): the inverse of :func:`to_kuka`."""
    return (np.asarray(validation.states(A, 6, "A")) - AXIS_OFFSET) / AXIS_SIGN


@dataclass(frozen=True)
class Arm:
    """A robot seen in the study's joint coordinates: ``robot`` takes ``to_robot(q)``, and a
    Jacobian column is scaled by ``d to_robot / dq`` (``column_scale``)."""

    robot: Robot
    to_robot: object
    from_robot: object
    column_scale: np.ndarray

    @classmethod
    def study(cls) -> "Arm":
        """``kr16_study``: the study's coordinates are its own."""
        return cls(Robot(STUDY_ROBOT), np.asarray, np.asarray, np.ones(6))

    @classmethod
    def real(cls) -> "Arm":
        """The KR 16-2 at the corresponding pose, with its tool frame turned to the study's."""
        robot = Robot(REAL_ROBOT)
        robot.tool = robot.tool @ TOOL_IN_TOOL0
        return cls(robot, to_kuka, from_kuka, AXIS_SIGN.copy())


#: Most random starts of :func:`fit_pose` (each a least-squares fit of a few milliseconds; the
#: study's report takes 64).
MAX_STARTS = 100_000


def pose_of(name) -> np.ndarray:
    """The study's joint vector behind a printed quantity (a key of :data:`POSES`, or
    ``"jtraj_first"`` / ``"jtraj_tenth"``, the samples 1 and 10 of the jtraj qz -> qr)."""
    if name in POSES:
        return POSES[name].copy()
    samples = {"jtraj_first": 0, "jtraj_tenth": 9}
    if name not in samples:
        raise ValueError(f"name: expected one of {sorted(POSES) + sorted(samples)}, got {name!r}")
    return trajectory.jtraj(POSES["zero"], POSES["ready"], TIME).q[samples[name]]


def compute(arm: Arm, key: str) -> tuple:
    """One printed quantity computed on ``arm``.

    Returns
    -------
    value : ndarray
        Shaped as printed.
    robot_pose : ndarray, shape (6,)
        The joint vector ``arm.robot`` was evaluated at (its own coordinates, rad).
    """
    validation.instance(arm, "arm", Arm)
    key = validation.choice(key, "key", tuple(printed_values()))
    entry = printed_values()[key]
    if entry.pose is None:
        raise ValueError(f"key: {key!r} does not depend on a robot (see transforms())")
    robot = arm.robot
    if entry.pose.startswith("jtraj"):
        # The jtraj of the mapped end points: the map is affine, so its samples are the mapped
        # samples of the study's jtraj (tests/test_thesis.py checks it).
        sample = {"jtraj_first": 0, "jtraj_tenth": 9}[entry.pose]
        q_robot = trajectory.jtraj(arm.to_robot(POSES["zero"]), arm.to_robot(POSES["ready"]), TIME).q[sample]
    else:
        q_robot = arm.to_robot(POSES[entry.pose])
    if key.startswith("fkine"):
        return robot.fkine(q_robot), q_robot
    if key == "ikine":
        # The toolbox starts its iteration at zero; the closed form takes the nearest branch.
        solution = robot.ikine(robot.fkine(q_robot), arm.to_robot(POSES["zero"]))
        return arm.from_robot(solution.q), q_robot
    J0 = robot.jacob0(q_robot) * arm.column_scale
    Jn = robot.jacobe(q_robot) * arm.column_scale
    value = {"jacob0": lambda: J0, "jacobn": lambda: Jn, "jacobn_inverse": lambda: np.linalg.inv(Jn),
             "ready_rank": lambda: np.array([float(np.linalg.matrix_rank(J0))]),
             "ready_singular_values": lambda: analysis.singular_values(robot, q_robot)}[key]()
    return value, q_robot


@dataclass(frozen=True)
class Comparison:
    """One printed quantity beside its computed values.

    Attributes
    ----------
    printed : Printed
    ours, difference : ndarray
        ``kr16_study``'s value and ``ours - printed``.
    reproduced : bool
        Every entry within :data:`PRINTED_TOLERANCE` of the printed one.
    real, real_difference : ndarray or None
        The KR 16-2's value at the corresponding pose and ``real - printed`` (None for III.3).
    real_pose_deg : ndarray or None
        KUKA axis angles of that pose (deg).
    real_within_limits : bool or None
        Whether that pose is inside the KR 16-2's joint ranges.
    """

    printed: Printed
    ours: np.ndarray
    difference: np.ndarray
    reproduced: bool
    real: np.ndarray | None = None
    real_difference: np.ndarray | None = None
    real_pose_deg: np.ndarray | None = None
    real_within_limits: bool | None = None


def compare() -> list:
    """Every printed quantity of chapter III against ``kr16_study`` and the KR 16-2: a list of
    :class:`Comparison`, in printed order."""
    robot_free = transforms()
    study, real = Arm.study(), Arm.real()
    comparisons = []
    for key, entry in printed_values().items():
        if entry.pose is None:
            ours = robot_free[key]
            comparisons.append(Comparison(entry, ours, ours - entry.value,
                                          bool(np.all(np.abs(ours - entry.value) <= PRINTED_TOLERANCE))))
            continue
        ours, _ = compute(study, key)
        theirs, A = compute(real, key)
        comparisons.append(Comparison(
            entry, ours, ours - entry.value, bool(np.all(np.abs(ours - entry.value) <= PRINTED_TOLERANCE)),
            theirs, theirs - entry.value, np.degrees(A), bool(real.robot.within_limits(A))))
    return comparisons


# --------------------------------------------------------------------------------------------
# Fits: the lengths, the unnamed Jacobian pose, and the value no model reproduces
# --------------------------------------------------------------------------------------------

def _least_squares(residual, x0, iterations=60):
    """Minimise ``|residual(x)|^2`` by Levenberg-Marquardt with a central-difference Jacobian
    (few unknowns, cheap residuals): returns ``(x, residual(x), Jacobian at x)``."""
    x = np.array(x0, dtype=float)
    r = residual(x)
    damping = 1e-3
    for _ in range(iterations):
        step = 1e-7
        J = np.column_stack([(residual(x + step * e) - residual(x - step * e)) / (2 * step)
                             for e in np.eye(x.size)])
        H, g = J.T @ J, J.T @ r
        while True:
            dx = -np.linalg.solve(H + damping * np.diag(np.diag(H) + 1e-12), g)
            r_new = residual(x + dx)
            if r_new @ r_new < r @ r:
                x, r, damping = x + dx, r_new, damping / 3
                break
            damping *= 4
            if damping > 1e8:
                return x, r, J
        if np.max(np.abs(dx)) < 1e-13:
            break
    return x, r, J


#: The entry of the printed J0 that no model reproduces (row, column; 0-based).
J0_CONTRADICTION = (3, 5)


def _mask_contradiction(key, value):
    value = np.array(value, dtype=float)
    if key == "jacob0":
        value[J0_CONTRADICTION] = np.nan
    return value


@dataclass(frozen=True)
class LengthFit:
    """The DH lengths of ``kr16_study`` fitted to the printed numbers.

    Attributes
    ----------
    names : tuple of str
        ``a1 .. a6, d1, d2 + d3, d4, d5, d6`` (m). d2 and d3 both shift the forearm along the
        parallel axes 2 and 3, so the printed numbers (like any) fix only their sum; d3 is 0.
    values : ndarray, shape (11,)
        Fitted (least squares over every printed robot-dependent entry but J0[4,6]).
    start : ndarray, shape (11,)
        Where the fit started.
    bound : ndarray, shape (11,)
        How far each length can move while every printed value stays within its rounding:
        ``5e-5 * sum_k abs(pinv(J)_ik)``, the worst case of the linearised fit.
    max_residual : float
        Largest ``abs(computed - printed)`` at the fit (m or 1).
    rank : int
        Rank of the fit's Jacobian (11: every length is fixed by the printed numbers).
    """

    names: tuple
    values: np.ndarray
    start: np.ndarray
    bound: np.ndarray
    max_residual: float
    rank: int


def _printed_model_residual(model, printed):
    """``computed - printed`` of every robot-dependent printed entry on a numpy model (the
    reference kinematics), J0[4,6] left out; the rank and the two zero singular values at the
    ready pose too (not smooth in the lengths)."""
    parts = []
    for key, entry in printed.items():
        if entry.pose is None or key in ("ikine", "ready_rank"):
            continue
        q = pose_of(entry.pose)
        if key.startswith("fkine"):
            value = reference.fkine(model, q)
        elif key == "ready_singular_values":
            value = np.linalg.svd(reference.jacob0(model, q), compute_uv=False)[:4]
            parts.append(value - entry.value[:4])
            continue
        else:
            Jn = reference.jacobe(model, q)
            value = {"jacob0": reference.jacob0(model, q), "jacobn": Jn,
                     "jacobn_inverse": np.linalg.inv(Jn)}[key]
        difference = (value - _mask_contradiction(key, entry.value)).ravel()
        parts.append(difference[np.isfinite(difference)])
    return np.concatenate(parts)


def fit_lengths(start=None) -> LengthFit:
    """Fit the DH lengths of ``kr16_study`` to every printed number.

    Parameters
    ----------
    start : array_like, shape (11,), optional
        ``a1 .. a6, d1, d2 + d3, d4, d5, d6`` to start from; by default the KR 16-2's with its
        elbow offset (a3 = 0.035 m), so that the fit itself has to remove it.

    Returns
    -------
    LengthFit
    """
    model = Robot(STUDY_ROBOT).model
    x0 = (np.array([0.26, 0.68, 0.035, 0.0, 0.0, 0.0, 0.675, 0.0, -0.67, 0.0, -0.158])
          if start is None else np.asarray(validation.vector(start, 11, "start")))
    printed = printed_values()

    def residual(x):
        d = np.concatenate([x[6:8], [0.0], x[8:]])
        return _printed_model_residual(replace(model, a=x[:6], d=d), printed)

    x, r, J = _least_squares(residual, x0)
    bound = PRINTED_TOLERANCE * np.abs(np.linalg.pinv(J)).sum(axis=1)
    names = tuple(f"a{i}" for i in range(1, 7)) + ("d1", "d2 + d3", "d4", "d5", "d6")
    return LengthFit(names, x, x0, bound, float(np.max(np.abs(r))), int(np.linalg.matrix_rank(J, tol=1e-8)))


@dataclass(frozen=True)
class PoseFit:
    """The joint vector of ``kr16_study`` that best reproduces one printed Jacobian."""

    key: str
    q: np.ndarray
    max_residual: float
    starts: int
    masked: bool


def fit_pose(key="jacobn", mask_contradiction=True, starts=64, seed=20261216) -> PoseFit:
    """Search the joint vector at which ``kr16_study`` gives a printed Jacobian.

    Parameters
    ----------
    key : {"jacob0", "jacobn", "jacobn_inverse"}
    mask_contradiction : bool
        Leave out J0[4,6] (only for ``"jacob0"``).
    starts : int
        Random starts, uniform in [-pi, pi]^6, plus the demonstration's pose.
    seed : int

    Returns
    -------
    PoseFit
        The start whose fit has the smallest largest residual; angles wrapped to [-pi, pi).
        A Jacobian in the tool frame does not depend on q1: its fits hold q1 at 0 and report
        it as NaN (not determined).
    """
    key = validation.choice(key, "key", ("jacob0", "jacobn", "jacobn_inverse"))
    mask_contradiction = validation.flag(mask_contradiction, "mask_contradiction")
    starts = validation.integer(starts, "starts", minimum=0, maximum=MAX_STARTS)
    seed = validation.integer(seed, "seed", minimum=0)
    robot = Robot(STUDY_ROBOT)
    target = printed_values()[key].value
    if mask_contradiction:
        target = _mask_contradiction(key, target)
    keep = np.isfinite(target)

    world = key == "jacob0"
    first = 0 if world else 1     # the unknowns: q1..q6, or q2..q6 in the tool frame

    def jacobian(q):
        if world:
            return robot.jacob0(q)
        Jn = robot.jacobe(q)
        return Jn if key == "jacobn" else np.linalg.inv(Jn)

    def residual(x):
        q = np.concatenate([np.zeros(first), x])
        return (jacobian(q) - np.where(keep, target, 0.0))[keep]

    rng = np.random.default_rng(seed)
    best = None
    for q0 in [POSES["jacobian"]] + list(rng.uniform(-np.pi, np.pi, (starts, 6))):
        try:
            x, r, _ = _least_squares(residual, q0[first:], iterations=40)
        except np.linalg.LinAlgError:      # a start at a singular pose (for the inverse)
            continue
        score = float(np.max(np.abs(r)))
        if best is None or score < best[1]:
            best = (x, score)
    q = np.concatenate([np.full(first, np.nan), (best[0] + np.pi) % (2 * np.pi) - np.pi])
    return PoseFit(key, q, best[1], starts + 1, mask_contradiction and world)


@dataclass(frozen=True)
class Unreproduced:
    """A printed value that no model consistent with the other printed values reproduces."""

    key: str
    entry: tuple
    printed: float
    reproduced_as: float
    residual: float
    tried: tuple


def frame_consistency():
    """The tool rotation R that maps the printed Jn's angular columns onto the printed J0's
    (J0 = diag(R, R) Jn holds for every arm), fitted on the columns 1 to 5 (Kabsch), and what
    it predicts for J0's sixth angular column.

    Returns
    -------
    R : ndarray, shape (3, 3)
    max_residual : float
        Over the linear and angular parts of columns 1 to 5.
    predicted : ndarray, shape (3,)
        ``R @ Jn[3:, 5]``, what J0[3:, 5] must be.
    """
    printed = printed_values()
    J0, Jn = printed["jacob0"].value, printed["jacobn"].value
    columns = [0, 1, 2, 3, 4]
    source = np.hstack([Jn[:3, columns], Jn[3:, columns]])
    target = np.hstack([J0[:3, columns], J0[3:, columns]])
    U, _, Vt = np.linalg.svd(target @ source.T)
    R = U @ np.diag([1.0, 1.0, np.linalg.det(U @ Vt)]) @ Vt
    return R, float(np.max(np.abs(R @ source - target))), R @ Jn[3:, 5]


def unreproduced(pose_starts=64) -> list:
    """The printed values that no consistent model reproduces, each with what was tried."""
    validation.integer(pose_starts, "pose_starts", minimum=0, maximum=MAX_STARTS)
    found = []
    for comparison in compare():
        bad = np.argwhere(np.abs(comparison.difference) > PRINTED_TOLERANCE)
        for index in map(tuple, bad):
            tried = []
            if comparison.printed.key == "jacob0" and index == J0_CONTRADICTION:
                R, rotation_residual, predicted = frame_consistency()
                every = fit_pose("jacob0", mask_contradiction=False, starts=pose_starts)
                rest = fit_pose("jacob0", mask_contradiction=True, starts=pose_starts)
                tried = [
                    f"model-independent: J0 = diag(R, R) Jn for any arm; the R fitted to the printed "
                    f"columns 1-5 of J0 and Jn (largest residual {rotation_residual:.1e}) predicts "
                    f"J0[4,6] = {predicted[0]:+.4f}",
                    f"kr16_study at {every.starts} starting poses fitted to all 36 printed entries of "
                    f"J0: best largest residual {every.max_residual:.4f}",
                    f"without this entry, the best of the same search reproduces the other 35 "
                    f"(largest residual {rest.max_residual:.1e}) at q = "
                    f"({', '.join(f'{v:.4f}' for v in rest.q)})",
                    f"the KR 16-2 ({REAL_ROBOT}) at the corresponding pose gives "
                    f"{comparison.real[index]:+.4f}",
                ]
            else:
                tried = ["no search made for this entry"]
            found.append(Unreproduced(comparison.printed.key, tuple(int(i) for i in index),
                                      float(comparison.printed.value[index]),
                                      float(comparison.ours[index]),
                                      float(abs(comparison.difference[index])), tuple(tried)))
    return found


# --------------------------------------------------------------------------------------------
# Report
# --------------------------------------------------------------------------------------------

def _format(value) -> list:
    """Rows of text of a printed-style value (4 decimals, a -0.0000 shown as 0.0000)."""
    value = np.atleast_2d(np.asarray(value, dtype=float))
    return [" ".join(f"{(0.0 if abs(v) < 5e-5 else v):8.4f}" for v in row) for row in value]


def _side_by_side(columns) -> list:
    """Text blocks (title, rows) placed side by side."""
    widths = [max(len(title), *(len(r) for r in rows)) for title, rows in columns]
    height = max(len(rows) for _, rows in columns)
    lines = ["   ".join(title.ljust(w) for (title, _), w in zip(columns, widths))]
    for i in range(height):
        lines.append("   ".join((rows[i] if i < len(rows) else "").ljust(w)
                                for (_, rows), w in zip(columns, widths)))
    return [line.rstrip() for line in lines]


def report_lines(pose_starts=64) -> list:
    """The comparison as Markdown lines (the section ``kr16-models study kr16_study`` writes)."""
    validation.integer(pose_starts, "pose_starts", minimum=0, maximum=MAX_STARTS)
    comparisons = compare()
    lines = ["## The study's printed numbers (chapter III)", "",
             f"Every number the study prints, as printed, beside `{STUDY_ROBOT}` (the study's model "
             f"reconstructed from these numbers, its joint coordinates) and the KR 16-2 (`{REAL_ROBOT}`) "
             "at the physically corresponding pose: KUKA axes A1 = -q1, A2 = q2, A3 = q3 + 90 deg, "
             "A4..A6 = q4..q6, its tool frame turned by pi about z to the study's and its Jacobian "
             "columns times dA/dq, so that only the geometry differs (chiefly its 0.035 m elbow "
             f"offset). Reproduced: every entry within {PRINTED_TOLERANCE:g} of the printed one "
             "(4 decimals). See docs/study.md.", ""]
    rows = []
    for c in comparisons:
        real = "-" if c.real is None else f"{np.max(np.abs(c.real_difference)):.4f}"
        pose = "-" if c.real_pose_deg is None else (
            "(" + ", ".join(f"{v:.1f}" for v in c.real_pose_deg) + ")"
            + ("" if c.real_within_limits else ", outside its limits"))
        rows.append(f"| {c.printed.section} | {c.printed.label} | {np.max(np.abs(c.difference)):.1e} | "
                    f"{'yes' if c.reproduced else 'NO'} | {real} | {pose} |")
    lines += ["| section | quantity | max abs(ours - printed) | reproduced | kr16: max abs(kr16 - printed) "
              "| kr16 pose, A1..A6 (deg) |", "|---|---|---|---|---|---|"] + rows + [""]
    for c in comparisons:
        lines += [f"### {c.printed.section}: {c.printed.label}", "", "```"]
        ours = "ours" if c.real is None else f"ours ({STUDY_ROBOT})"
        columns = [("printed", _format(c.printed.value)), (ours, _format(c.ours)),
                   ("difference", _format(c.difference))]
        if c.real is not None:
            columns.append((f"{REAL_ROBOT} at the corresponding pose", _format(c.real)))
        lines += _side_by_side(columns) + ["```", ""]
    lines += ["### Not reproduced", ""]
    for item in unreproduced(pose_starts):
        lines.append(f"* {item.key}[{item.entry[0] + 1},{item.entry[1] + 1}] printed {item.printed:+.4f}, "
                     f"{STUDY_ROBOT} gives {item.reproduced_as:+.4f} (residual {item.residual:.4f}). Tried:")
        lines += [f"  * {t}" for t in item.tried]
    fit = fit_lengths()
    lines += ["", "### The lengths, fitted to the printed numbers", "",
              f"Least squares over every robot-dependent printed entry but J0[4,6], started from the "
              f"KR 16-2's lengths with its elbow offset; rank of the fit {fit.rank} of {len(fit.names)}, largest "
              f"residual {fit.max_residual:.1e} (d2 and d3 enter only as their sum). The bound is how far a length can move with every "
              "printed value still within its rounding (linearised, worst case).", "",
              "| length | start (m) | fitted (m) | bound (m) |", "|---|---|---|---|"]
    lines += [f"| {n} | {s:.4f} | {v:.5f} | {b:.1e} |" for n, s, v, b in zip(fit.names, fit.start, fit.values, fit.bound)]
    lines += ["", "### Shown as a figure or described, without a number", "",
              "| section | what | what the study gives |", "|---|---|---|"]
    lines += [f"| {s} | {what} | {given} |" for s, what, given in WITHOUT_NUMBERS]
    return lines + [""]
