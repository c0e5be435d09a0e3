"""Workspace of the wrist point: joint-space sampling with the batch kernels, envelope sections and
the working volume.

The study fills the workspace with nested loops over A1, A2, A3 (the wrist point, intersection
of axes 4 and 5, does not depend on A4..A6); here the loops are one meshgrid and one batch call.
The data sheet's envelope is the solid swept by the arm plane turning about axis 1, so its side
section (the arm plane at A1 = 0, x-z) and the range of A1 define it; the volume follows from the
section by Pappus' theorem instead of a 3-D voxel count, which makes millimetre cells affordable.

All coordinates are in the robot's base frame (frame 0: axis 1 is its z axis).
"""

from __future__ import annotations

import copy
from dataclasses import dataclass

import numpy as np

from . import validation
from .analysis import joint_axes, wrist_point

#: Joints the wrist point depends on (A1, A2, A3).
ARM_JOINTS = (0, 1, 2)


def _ranges(robot):
    """Finite joint ranges: the limits, or [-pi, pi] for an endless joint."""
    low = np.where(np.isfinite(robot.q_min), robot.q_min, -np.pi)
    high = np.where(np.isfinite(robot.q_max), robot.q_max, np.pi)
    return low, high


def joint_grid(robot, step, joints=ARM_JOINTS, q_rest=None) -> np.ndarray:
    """Every combination of evenly spaced values of some joints, within their limits.

    Parameters
    ----------
    robot : Robot
    step : float or sequence of float
        Largest spacing (rad) per sampled joint; each range is split into equal steps no larger,
        end points included.
    joints : sequence of int
        The sampled joints (0-based), A1..A3 by default.
    q_rest : array_like, shape (n,), optional
        Values of the other joints (zero by default).

    Returns
    -------
    ndarray, shape (N, n)
        The study's nested loops ``for A1: for A2: for A3:`` flattened, the last joint fastest.
    """
    validation.robot(robot)
    low, high = _ranges(robot)
    if isinstance(joints, (str, bytes)) or not hasattr(joints, "__len__") or not len(joints):
        raise TypeError(f"joints: expected a sequence of joint indices, got {joints!r}")
    joints = [validation.integer(j, "joints", minimum=0, maximum=robot.n - 1) for j in joints]
    if len(set(joints)) != len(joints):
        raise ValueError(f"joints: expected distinct joints, got {joints}")
    steps = np.asarray(validation.array(step, "step", [(), (len(joints),)]))
    if np.any(~(steps > 0)):
        raise ValueError(f"step: expected positive angles, got {step!r}")
    steps = np.broadcast_to(steps, (len(joints),))
    rest = np.zeros(robot.n) if q_rest is None else np.asarray(
        validation.vector(q_rest, robot.n, "q_rest"))
    counts = [np.ceil((high[j] - low[j]) / h - 1e-9) + 1 for j, h in zip(joints, steps)]
    validation.result_size(float(np.prod(counts)), 8 * robot.n, "step", "the grid")
    values = [np.linspace(low[j], high[j], int(count)) for j, count in zip(joints, counts)]
    q = np.tile(rest, (int(np.prod([v.size for v in values])), 1))
    for j, column in zip(joints, np.meshgrid(*values, indexing="ij")):
        q[:, j] = column.ravel()
    return q


def _to_base(robot, points):
    """World points (..., 3) in the base frame."""
    base = robot.base
    return (points - base[:3, 3]) @ base[:3, :3]


def wrist_cloud(robot, step=np.radians(5.0)) -> np.ndarray:
    """The wrist point over a grid of A1, A2, A3 (base frame): (N, 3) (m).

    Parameters
    ----------
    step : float
        Grid spacing of each of A1..A3 (rad); 5 deg gives about 1.7e5 points for the KR16.
    """
    validation.robot(robot)
    return _to_base(robot, wrist_point(robot, joint_grid(robot, step)))


def _wrist_robot(robot, q_rest):
    """A copy of ``robot`` whose tool is the wrist point, valid while A4..A6 stay at ``q_rest``.

    With A4..A6 fixed, the wrist point is fixed in the last link, so fkine (one transform per
    state) gives it four times faster than the intersection of two axes from link_frames.
    """
    other = copy.copy(robot)
    T = robot.fkine(q_rest) @ np.linalg.inv(robot.tool)  # base . 0T_n
    tool = np.eye(4)
    tool[:3, 3] = (np.linalg.inv(T) @ np.append(wrist_point(robot, q_rest), 1.0))[:3]
    other.tool = tool
    return other


@dataclass(frozen=True)
class ArmSection:
    """Side section of the envelope: the cells of the arm plane (A1 = 0) the wrist point reaches.

    Attributes
    ----------
    x_edges, z_edges : ndarray, shape (nx + 1,), (nz + 1,)
        Cell boundaries (m); x is the horizontal coordinate in the arm plane (front > 0), z the
        height along axis 1, x_edges symmetric about the axis.
    occupied : ndarray of bool, shape (nx, nz)
    cell : float
        Cell size (m).
    """

    x_edges: np.ndarray
    z_edges: np.ndarray
    occupied: np.ndarray
    cell: float

    def coarsened(self) -> "ArmSection":
        """The same section on cells twice as large (a cell is occupied if any of its four is).

        Empty cells are added where a count is odd (one on each side of x, to keep the axis on a
        cell edge; one on top of z), so no occupied cell is dropped.
        """
        occupied, x_edges, z_edges, h = self.occupied, self.x_edges, self.z_edges, self.cell
        if (occupied.shape[0] // 2) % 2:
            occupied = np.pad(occupied, ((1, 1), (0, 0)))
            x_edges = np.concatenate([[x_edges[0] - h], x_edges, [x_edges[-1] + h]])
        if occupied.shape[1] % 2:
            occupied = np.pad(occupied, ((0, 0), (0, 1)))
            z_edges = np.append(z_edges, z_edges[-1] + h)
        nx, nz = occupied.shape
        blocks = occupied.reshape(nx // 2, 2, nz // 2, 2)
        return ArmSection(x_edges[::2], z_edges[::2], blocks.any(axis=(1, 3)), 2 * h)


@dataclass(frozen=True)
class SectionFrame:
    """Where the wrist point of the arm plane is rasterised: the cells of :class:`ArmSection`.

    Attributes
    ----------
    x_edges, z_edges : ndarray, shape (nx + 1,), (nz + 1,)
        Cell boundaries (m), as in :class:`ArmSection`.
    cell : float
        Cell size (m).
    step : float
        Joint step (rad) of A2 and A3 that puts neighbouring samples at most half a cell apart.
    q_rest : ndarray, shape (n,)
        The joints that are not sampled (A1 = 0, A4..A6).
    wrist : Robot
        A copy of the robot whose tool is the wrist point, valid while A4..A6 are ``q_rest``.
    """

    x_edges: np.ndarray
    z_edges: np.ndarray
    cell: float
    step: float
    q_rest: np.ndarray
    wrist: object

    def empty(self) -> np.ndarray:
        """No cell occupied: bool, shape (nx, nz)."""
        return np.zeros((self.x_edges.size - 1, self.z_edges.size - 1), dtype=bool)


def section_frame(robot, cell=0.01, q_rest=None) -> SectionFrame:
    """The cells and the joint step of :func:`arm_section` (see its Notes)."""
    validation.robot(robot)
    cell = validation.positive(cell, "cell")
    q_rest = np.zeros(robot.n) if q_rest is None else np.array(
        validation.vector(q_rest, robot.n, "q_rest"), dtype=float)
    q_rest[0] = 0.0
    probe = joint_grid(robot, np.radians(10.0), joints=(1, 2), q_rest=q_rest)
    points, directions = joint_axes(robot, probe)
    w = wrist_point(robot, probe)
    reach = max(np.max(np.linalg.norm(np.cross(w - points[:, k], directions[:, k]), axis=-1))
                for k in (1, 2))
    probe_base = _to_base(robot, w)
    half_width = np.ceil(1.05 * np.max(np.abs(probe_base[:, 0])) / cell) * cell
    z_low = np.floor((probe_base[:, 2].min() - 0.05 * reach) / cell) * cell
    z_high = np.ceil((probe_base[:, 2].max() + 0.05 * reach) / cell) * cell
    x_edges = np.arange(-half_width, half_width + cell / 2, cell)
    z_edges = np.arange(z_low, z_high + cell / 2, cell)
    return SectionFrame(x_edges, z_edges, cell, cell / (2 * reach), q_rest,
                        _wrist_robot(robot, q_rest))


def rasterise(robot, frame: SectionFrame, states, occupied=None) -> np.ndarray:
    """Mark the cells of ``frame`` the wrist point reaches at ``states`` (N, n), whose A1 and
    A4..A6 must be those of ``frame.q_rest``; into ``occupied`` (bool, (nx, nz)) if given.

    Every state must fall inside the frame, which spans the reach of A2 and A3 within their
    limits (ValueError otherwise, naming the first state outside).
    """
    validation.robot(robot)
    validation.instance(frame, "frame", SectionFrame)
    states = np.asarray(validation.batch(states, robot.n, "states"))
    rest = [j for j in range(robot.n) if j not in ARM_JOINTS[1:]]
    moved = np.flatnonzero(np.any(states[:, rest] != frame.q_rest[rest], axis=1))
    if moved.size:
        raise ValueError(f"states: state {int(moved[0])} has A1 or the wrist axes away from "
                         "frame.q_rest; only A2 and A3 move within a section frame")
    shape = frame.empty().shape
    if occupied is None:
        occupied = frame.empty()
    elif not (isinstance(occupied, np.ndarray) and occupied.dtype == bool
              and occupied.shape == shape) or isinstance(occupied, np.ma.MaskedArray):
        raise TypeError(f"occupied: expected the frame's bool array of shape {shape} "
                        f"(frame.empty()), got {type(occupied).__name__} of shape "
                        f"{getattr(occupied, 'shape', None)}")
    p = _to_base(robot, frame.wrist.fkine(states)[:, :3, 3])
    if np.max(np.abs(p[:, 1]), initial=0.0) > 1e-9:
        raise ValueError("robot: the wrist point leaves the plane of axis 1 at A1 = 0 "
                         "(lateral offset); arm_section needs a planar arm")
    ix = np.floor((p[:, 0] - frame.x_edges[0]) / frame.cell).astype(np.intp)
    iz = np.floor((p[:, 2] - frame.z_edges[0]) / frame.cell).astype(np.intp)
    # A negative index would wrap to the far side of the grid: every cell is checked first.
    outside = np.flatnonzero((ix < 0) | (ix >= shape[0]) | (iz < 0) | (iz >= shape[1]))
    if outside.size:
        raise ValueError(f"states: state {int(outside[0])} puts the wrist point outside the "
                         "frame (A2 or A3 beyond the limits the frame was made for)")
    occupied[ix, iz] = True
    return occupied


def arm_section(robot, cell=0.01, q_rest=None, chunk=1_000_000) -> ArmSection:
    """Rasterise the wrist point's reach in the arm plane at A1 = 0.

    Parameters
    ----------
    cell : float
        Cell size (m).
    q_rest : array_like, shape (n,), optional
        A4..A6 (and A1, which is set to 0); zero by default.
    chunk : int
        States per kernel call (bounds the memory).

    Notes
    -----
    A2 and A3 are sampled with the step dq = cell / (2 R), R the largest distance of the wrist
    point from axis 2 or 3, so neighbouring samples are at most half a cell apart and every cell
    the wrist point can reach is hit. Raises ValueError if the arm plane does not contain axis 1
    (a lateral offset would make the swept solid depend on more than this section).
    """
    validation.robot(robot)
    chunk = validation.integer(chunk, "chunk", minimum=1)
    frame = section_frame(robot, cell, q_rest)
    states = joint_grid(robot, frame.step, joints=(1, 2), q_rest=frame.q_rest)
    occupied = frame.empty()
    for start in range(0, states.shape[0], chunk):
        rasterise(robot, frame, states[start:start + chunk], occupied)
    return ArmSection(frame.x_edges, frame.z_edges, occupied, cell)


def axis1_sweep(robot) -> float:
    """Angle (rad) axis 1 can turn through, at most 2 pi (an endless A1 gives 2 pi)."""
    validation.robot(robot)
    low, high = robot.q_min[0], robot.q_max[0]
    return 2 * np.pi if not (np.isfinite(low) and np.isfinite(high)) else min(high - low, 2 * np.pi)


def section_volume(section: ArmSection, sweep: float) -> float:
    """Volume (m^3) of the solid swept by the section turning through ``sweep`` about axis 1.

    Notes
    -----
    Pappus: a cell at distance rho from the axis sweeps rho * h^2 * angle, exactly, for a
    square cell of side h. A point in front of the axis (x > 0) covers the azimuths
    [0, sweep]; one behind it (x < 0) the azimuths [pi, pi + sweep]; a radius-height cell
    reached from both sides therefore covers min(2 sweep, 2 pi), from one side
    min(sweep, 2 pi).
    """
    validation.instance(section, "section", ArmSection)
    sweep = validation.positive(sweep, "sweep")
    h = section.cell
    half = section.occupied.shape[0] // 2
    front = section.occupied[half:]
    back = section.occupied[:half][::-1]  # mirrored: row k of both is at rho = (k + 1/2) h
    rho = (np.arange(half) + 0.5) * h
    angle = np.where(front & back, min(2 * sweep, 2 * np.pi),
                     np.where(front | back, min(sweep, 2 * np.pi), 0.0))
    return float(np.sum(angle * rho[:, None]) * h * h)


@dataclass(frozen=True)
class WorkspaceVolume:
    """A working-volume estimate (m^3) with its discretisation error.

    Attributes
    ----------
    volume : float
        From the section at the fine cell size ``cell``.
    coarse : float
        From the same samples on cells of twice the size.
    error : float
        |volume - coarse|: the error estimate of ``volume``. The rasterised section over-counts
        the cells the boundary cuts, an error proportional to the cell size h (perimeter x h/2
        swept around the axis), so halving h halves it and V_h - V_(h/2) ~ the error of V_(h/2).
    extrapolated : float
        2 volume - coarse (Richardson extrapolation of that first-order error).
    cell : float
        Fine cell size (m).
    """

    volume: float
    coarse: float
    error: float
    extrapolated: float
    cell: float


def working_volume(robot, cell=0.005, section=None) -> WorkspaceVolume:
    """Volume of the wrist point's working envelope (the data sheets' figure).

    Parameters
    ----------
    cell : float
        Fine cell size (m); 5 mm takes a few seconds for the KR16.
    section : ArmSection, optional
        An already computed :func:`arm_section` (its cell size is used).
    """
    validation.robot(robot)
    cell = validation.positive(cell, "cell")
    if section is not None and not isinstance(section, ArmSection):
        raise TypeError(f"section: expected an ArmSection, got {type(section).__name__}")
    section = arm_section(robot, cell) if section is None else section
    sweep = axis1_sweep(robot)
    fine = section_volume(section, sweep)
    coarse = section_volume(section.coarsened(), sweep)
    return WorkspaceVolume(fine, coarse, abs(fine - coarse), 2 * fine - coarse, section.cell)


@dataclass(frozen=True)
class TopSection:
    """Top view of the envelope (x-y, base frame): the cells the swept solid covers seen from above.

    Attributes
    ----------
    edges : ndarray, shape (k + 1,)
        Cell boundaries (m) along x and along y.
    occupied : ndarray of bool, shape (k, k)
        [ix, iy].
    rho_min, rho_max : float
        Smallest and largest distance of the wrist point from axis 1 (m).
    """

    edges: np.ndarray
    occupied: np.ndarray
    rho_min: float
    rho_max: float


def top_section(robot, section: ArmSection) -> TopSection:
    """Project the swept envelope on the x-y plane.

    Notes
    -----
    A radius rho is covered (at some height) in front of or behind axis 1 if the side section
    has an occupied cell there; the front half-plane turns with A1 through the azimuths
    theta1(A1) = theta1_0 + s1 A1 (s1 the DH axis sign), the back one half a turn later.
    """
    validation.robot(robot)
    if not isinstance(section, ArmSection):
        raise TypeError(f"section: expected an ArmSection, got {type(section).__name__}")
    model = robot.model
    h = section.cell
    half = section.occupied.shape[0] // 2
    front = section.occupied[half:].any(axis=1)
    back = section.occupied[:half][::-1].any(axis=1)
    edges = section.x_edges
    centres = (edges[:-1] + edges[1:]) / 2
    x, y = np.meshgrid(centres, centres, indexing="ij")
    rho_index = np.minimum((np.hypot(x, y) / h).astype(np.intp), half - 1)
    inside = np.hypot(x, y) < half * h
    azimuth = np.arctan2(y, x)
    sweep = axis1_sweep(robot)
    ends = model.sign[0] * np.array([robot.q_min[0], robot.q_max[0]])  # front azimuth; 0 at A1 = 0
    start = np.min(ends) if sweep < 2 * np.pi else 0.0

    def within(angle):
        return np.mod(angle - start, 2 * np.pi) <= sweep + 1e-12

    occupied = inside & ((front[rho_index] & within(azimuth)) | (back[rho_index] & within(azimuth - np.pi)))
    reached = np.flatnonzero(front | back)
    return TopSection(edges, occupied, float(reached[0] * h), float((reached[-1] + 1) * h))


def reach_bound(robot) -> float:
    """Largest possible distance of the wrist point from axis 1 (m), from the axis geometry.

    Notes
    -----
    With a1 the common-normal length of axes 1 and 2 (foot f2 on axis 2), a2 the distance between
    the parallel axes 2 and 3, l3 the distance of the wrist point w from axis 3 and c the
    constant offset of w along axis 2 from f2, the triangle inequality gives

    .. math:: \\rho(w) \\le a_1 + \\sqrt{(a_2 + l_3)^2 + c^2},

    reached with the arm stretched horizontally. For the KR 16-2 (c = 0) this is the
    catalogue's 0.26 + 0.68 + sqrt(0.67^2 + 0.035^2) = 1.6109 m.
    """
    validation.robot(robot)
    q = np.zeros(robot.n)
    points, directions = joint_axes(robot, q)
    w = wrist_point(robot, q)
    normal = np.cross(directions[0], directions[1])
    a1 = abs((points[1] - points[0]) @ normal) / np.linalg.norm(normal)
    a2 = np.linalg.norm(np.cross(points[2] - points[1], directions[1]))
    l3 = np.linalg.norm(np.cross(w - points[2], directions[2]))
    # f2: the point of axis 2 nearest to axis 1 (common perpendicular foot).
    b = directions[0] @ directions[1]
    offset = points[1] - points[0]
    u = (b * (directions[0] @ offset) - directions[1] @ offset) / (1 - b * b)
    c = (w - (points[1] + u * directions[1])) @ directions[1]
    return float(a1 + np.hypot(a2 + l3, c))
