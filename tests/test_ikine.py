"""Closed-form inverse kinematics against the forward kinematics, on random states within the
limits and on the degenerate cases (out of reach, joint limits, wrist and shoulder
singularities, workspace boundary), plus the choice of a solution and path following.

Every pose here comes from ``fkine`` of joint values: no hand-written KUKA numbers.
"""

import copy
import os
import pickle
import types

import numpy as np
import pytest
from scipy.optimize import brentq, minimize_scalar

from conftest import compiled_robots, cpu_has_avx2, random_rigid, wrap
from kr16_models import Robot
from kr16_models.ikine_select import LIMIT_TOLERANCE
from kr16_models.ikine import (BRANCHES, NOT_CONVERGED, OUTSIDE_LIMITS, SOLVED, SPHERICAL_WRIST,
                               UNREACHABLE, UR_FAMILY, has_closed_form, ikine, ikine_all,
                               ikine_path)

#: FK of every returned solution against the pose (absolute: m and rotation entries).
FK_ATOL = 1e-10
#: A recovered configuration against the one the pose was built from (rad), modulo 2 pi.
RECOVERY_ATOL = 1e-8
#: Random configurations per robot for the recovery test.
IK_STATES = 100_000
#: Configuration bits for the KR16 variants: the kernel's branch b has KUKA Status KR16_STATUS[b].
KR16_STATUS = [2, 6, 0, 4, 3, 7, 1, 5]
#: The robots with a spherical wrist (KUKA's Status bits, q4 from q_ref at the wrist
#: singularity); the UR family's own checks are in test_ur_ikine.py.
SPHERICAL_WRIST_ROBOTS = [name for name in compiled_robots()
                          if Robot(name).model.inverse_kinematics == SPHERICAL_WRIST]
#: The robots with a joint whose range is less than a full turn (a pose can be reachable only
#: outside the limits).
LIMITED_ROBOTS = [name for name in compiled_robots()
                  if np.any(Robot(name).q_max - Robot(name).q_min < 2 * np.pi)]


@pytest.fixture(params=SPHERICAL_WRIST_ROBOTS)
def wrist_robot(request):
    return Robot(request.param)


@pytest.fixture(params=LIMITED_ROBOTS)
def limited_robot(request):
    return Robot(request.param)


def fk_error(robot, solutions, valid, T):
    """Largest |fkine(solution) - T| over the valid branches; solutions (N, 8, n), T (N, 4, 4)."""
    index = np.nonzero(valid)
    if not len(index[0]):
        return 0.0
    poses = robot.fkine(solutions[index])
    return float(np.abs(poses - T[index[0]]).max())




def axis_points(robot, q):
    """World points on axes 2 and 3 and the wrist centre, and the direction of axis 3 times
    its sign (both conventions), from the link frames: (shoulder, elbow, wrist, axis3)."""
    frames = robot.link_frames(q)
    standard = robot.model.convention == "standard"
    axis2 = frames[..., 0 if standard else 1, :3, :]
    axis3 = frames[..., 1 if standard else 2, :3, :]
    wrist = frames[..., 3, :3, 3]
    return axis2[..., 3], axis3[..., 3], wrist, robot.model.sign[2] * axis3[..., 2]


def kuka_status(robot, q):
    """KUKA Status bits computed from the geometry of q, independently of the derivation:
    bit 0 wrist centre behind axis 1 (x < 0 in the A1 frame), bit 1 A3 at or above the
    stretched-arm angle, bit 2 A5 <= 0."""
    frames = robot.link_frames(q)
    x1 = frames[..., 0, :3, 0]                      # x axis of frame 1 (the A1 frame)
    on_axis1 = robot.base[:3, 3] if robot.model.convention == "standard" else frames[..., 0, :3, 3]
    shoulder, elbow, wrist, z3 = axis_points(robot, q)
    behind = np.sum((wrist - on_axis1) * x1, axis=-1) < 0
    u, v = elbow - shoulder, wrist - elbow
    u -= np.sum(u * z3, axis=-1, keepdims=True) * z3
    v -= np.sum(v * z3, axis=-1, keepdims=True) * z3
    elbow_angle = np.arctan2(np.sum(np.cross(u, v) * z3, axis=-1), np.sum(u * v, axis=-1))
    return behind * 1 + (elbow_angle >= 0) * 2 + (q[..., 4] <= 0) * 4


# Every solution, on random configurations -----------------------------------------------------
def test_recovers_every_configuration_and_every_solution_is_exact(robot, rng):
    q = robot.random_q(IK_STATES, rng)
    T = robot.fkine(q)
    every = robot.ikine_all(T)
    solutions, valid, configuration = every
    assert solutions.shape == (IK_STATES, BRANCHES, robot.n) and valid.shape == (IK_STATES, 8)
    # A branch is finite where it has a solution and a whole row of NaN where it has none.
    finite = np.isfinite(solutions)
    np.testing.assert_array_equal(finite.all(axis=2), finite.any(axis=2))
    np.testing.assert_array_equal(finite.all(axis=2), every.reason != UNREACHABLE)
    assert fk_error(robot, solutions, valid, T) <= FK_ATOL
    chosen = solutions[np.nonzero(valid)]
    assert np.all(robot.within_limits(chosen))
    # The original configuration is one of the solutions, modulo 2 pi.
    distance = np.abs(wrap(solutions - q[:, None, :])).max(axis=2)
    recovered = np.any(valid & (distance <= RECOVERY_ATOL), axis=1)
    assert recovered.all(), f"{(~recovered).sum()} configurations not recovered, e.g. " \
                            f"{q[~recovered][:3]}"


def test_solutions_with_random_base_and_tool(robot, rng):
    robot.base = random_rigid(rng)
    robot.tool = random_rigid(rng, 0.1)
    q = robot.random_q(20_000, rng)
    T = robot.fkine(q)
    solutions, valid, _ = robot.ikine_all(T)
    assert fk_error(robot, solutions, valid, T) <= FK_ATOL
    distance = np.abs(wrap(solutions - q[:, None, :])).max(axis=2)
    assert np.any(valid & (distance <= RECOVERY_ATOL), axis=1).all()


def test_a_changed_base_or_tool_is_used_from_the_next_call(robot, rng):
    """robot.ikine and robot.ikine_all are compiled and bound to the base and tool after their
    first call; a new base or tool (or the description's again) is used from the next call,
    and the methods equal the module functions, which read the robot's frames every call."""
    q = robot.random_q(50, rng)
    for base, tool in ((random_rigid(rng), random_rigid(rng, 0.1)),
                       (random_rigid(rng), random_rigid(rng, 0.1)),
                       (robot.model.base, robot.model.tool)):
        robot.ikine(robot.fkine(q[0]), q[0])  # binds the frames of the moment
        robot.base, robot.tool = base, tool
        T = robot.fkine(q)
        for k in (0, 1):
            solution = robot.ikine(T[k], q[k])
            assert solution.success
            np.testing.assert_allclose(robot.fkine(solution.q), T[k], rtol=0, atol=FK_ATOL)
            expected = ikine(robot, T[k], q[k])
            np.testing.assert_array_equal(solution.q, expected.q)
            assert solution[1:] == expected[1:]
        batch, expected = robot.ikine(T, q), ikine(robot, T, q)
        for got, want in zip(batch, expected):
            np.testing.assert_array_equal(got, want)
        every, expected = robot.ikine_all(T, q), ikine_all(robot, T, q)
        assert type(every).__name__ == "AllSolutions"
        for got, want in zip(every, expected):
            np.testing.assert_array_equal(got, want)
        assert fk_error(robot, every.solutions, every.valid, T) <= FK_ATOL


@pytest.mark.parametrize("count", [4, 5, 16, 17, 37])
def test_batches_solved_by_the_batch_kernel_equal_pose_by_pose(robot, rng, count):
    """The solver gives a batch to the batch kernel CHUNK poses at a time (four per vector),
    and the branches of ikine_all to the batch fkine kernel for their FK check; its results
    are those of the same solver without either, pose by pose and branch by branch, bit for
    bit: one reference for all poses or one per pose, unreachable poses among them, with the
    robot's frames and with the description's compiled in."""
    from kr16_models import ikine_select
    from kr16_models.ikine import _RESULT, _limits

    robot.base = random_rigid(rng)
    robot.tool = random_rigid(rng, 0.1)
    limits = _limits(robot)
    capsules, batches = robot._kernels.CAPSULES, robot._kernels.BATCH_CAPSULES
    arrays = (limits.q_min, limits.q_max, limits.periodic, limits.weights, limits.middle)
    a5_bit = robot.model.inverse_kinematics == SPHERICAL_WRIST
    q = robot.random_q(count, rng)
    T = robot.fkine(q)
    T[1, :3, 3] += 10.0  # out of reach
    frames = (robot._base, robot._tool)
    for kernel, fkine, frame_args in (("ikine", "fkine", frames),
                                      ("ikine_nominal", "fkine_nominal", None)):
        if kernel not in capsules:
            continue
        if frame_args is None:  # the description's base and tool
            robot.base, robot.tool = robot.model.base, robot.model.tool
            T = robot.fkine(q)
            T[1, :3, 3] += 10.0
            frame_args = (robot._base, robot._tool)
        # The batch kernel with the FK check of ikine_all by the batch fkine kernel, the batch
        # kernel alone, and neither (pose by pose, branch by branch: the reference).
        solvers = [ikine_select.Solver(capsules[kernel], BRANCHES, *arrays,
                                       frames=kernel == "ikine", fkine=capsules[fkine],
                                       a5_bit=a5_bit, result=_RESULT, batch=batch,
                                       fkine_batch=fkine_batch)
                   for batch, fkine_batch in ((batches[kernel], batches[fkine]),
                                              (batches[kernel], None), (None, None))]
        for q_ref in (q + 0.1, q[0]):
            results = [(solver.nearest(T, q_ref, *frame_args), solver.all(T, q_ref, *frame_args))
                       for solver in solvers]
            for result in results[:-1]:
                for got, want in zip(sum(result, ()), sum(results[-1], ())):
                    assert np.asarray(got).tobytes() == np.asarray(want).tobytes()
            assert results[0][0][1][0] >= 0 and results[0][0][1][1] == -1
        # One pose: its branches checked by one call of the batch fkine kernel.
        one = [solver.all(T[0], q[0], *frame_args) for solver in solvers]
        for result in one[:-1]:
            for got, want in zip(result, one[-1]):
                assert got.tobytes() == want.tobytes()


def test_a_subclass_keeps_its_own_ikine():
    """A Robot subclass that defines ikine keeps it after the first call (the compiled method
    set on the instance is Robot's own ikine only); a deep copy or a pickled robot makes its own
    on first use."""
    class Counting(Robot):
        calls = 0

        def ikine(self, T, q_ref=None):
            type(self).calls += 1
            return super().ikine(T, q_ref)

    robot = Counting("kr16")
    T = robot.fkine(np.zeros(6))
    for _ in range(3):
        assert robot.ikine(T, np.zeros(6)).success
    assert Counting.calls == 3
    plain = Robot("kr16")
    plain.ikine(T)
    assert "ikine" in vars(plain)
    for clone in (copy.deepcopy(plain), pickle.loads(pickle.dumps(plain))):
        assert "ikine" not in vars(clone) and clone.ikine(T).success


def test_one_pose_is_the_batch_of_one(robot, rng):
    q = robot.random_q(20, rng)
    T = robot.fkine(q)
    batch = robot.ikine_all(T, q)
    nearest = robot.ikine(T, q)
    for k in range(len(q)):
        one = robot.ikine_all(T[k], q[k])
        np.testing.assert_array_equal(one.valid, batch.valid[k])
        np.testing.assert_array_equal(one.configuration, batch.configuration[k])
        np.testing.assert_array_equal(one.solutions[one.valid], batch.solutions[k][one.valid])
        single = robot.ikine(T[k], q[k])
        assert single.success and single.status == SOLVED
        np.testing.assert_array_equal(single.q, nearest.q[k])
        assert single.configuration == nearest.configuration[k]


def test_configuration_bits_match_the_geometry(wrist_robot, rng):
    robot = wrist_robot
    q = robot.random_q(20_000, rng)
    solutions, valid, configuration = robot.ikine_all(robot.fkine(q))
    index = np.nonzero(valid)
    np.testing.assert_array_equal(configuration[index], kuka_status(robot, solutions[index]))
    if robot.name.startswith("kr16"):
        for b in range(BRANCHES):
            assert set(configuration[valid[:, b], b]) <= {KR16_STATUS[b]}


# Degenerate cases -------------------------------------------------------------------------------
def test_unreachable_poses_give_a_status_not_an_exception(robot, rng):
    q = robot.random_q(10, rng)
    T = robot.fkine(q)
    T[::2, :3, 3] *= 10.0                           # every other pose far out of reach
    raw_solutions, raw_valid, raw_status = robot._kernels.ikine(T.reshape(-1, 16), q,
                                                                 robot.base, robot.tool)
    # The kernel: a branch without a solution is NaN with Status -1, the others finite.
    none = raw_valid == 0
    assert none[::2].all()
    assert np.all(np.isnan(raw_solutions[none])) and np.all(raw_status[none] == -1)
    assert np.all(np.isfinite(raw_solutions[~none])) and np.all(raw_status[~none] >= 0)
    result = robot.ikine(T, q)
    assert list(result.success) == [False, True] * 5
    assert list(result.status) == [UNREACHABLE, SOLVED] * 5
    assert np.all(np.isnan(result.q[::2])) and np.all(result.configuration[::2] == -1)
    every = robot.ikine_all(T)
    assert not every.valid[::2].any() and np.all(np.isnan(every.solutions[::2]))
    assert np.all(every.configuration[::2] == -1) and np.all(every.reason[::2] == UNREACHABLE)
    one = robot.ikine(T[0])
    assert not one.success and one.status == UNREACHABLE and np.all(np.isnan(one.q))


def test_joint_limits_filter_the_solutions(limited_robot, rng):
    """Configurations anywhere in [-pi, pi]^n: every returned solution is within the limits,
    and a pose reachable only outside them has status OUTSIDE_LIMITS."""
    robot = limited_robot
    q = rng.uniform(-np.pi, np.pi, (20_000, robot.n))
    T = robot.fkine(q)
    solutions, valid, _ = robot.ikine_all(T)
    assert np.all(robot.within_limits(solutions[np.nonzero(valid)]))
    raw_solutions, raw_valid, _ = robot._kernels.ikine(T.reshape(-1, 16), q, robot.base,
                                                       robot.tool)
    assert raw_valid.any(axis=1).all()               # every pose is reachable ...
    outside = ~valid.any(axis=1)
    assert outside.any()                             # ... some only outside the limits
    result = robot.ikine(T[outside])
    assert not result.success.any() and np.all(result.status == OUTSIDE_LIMITS)
    one = robot.ikine(T[np.nonzero(outside)[0][0]])
    assert not one.success and one.status == OUTSIDE_LIMITS


def test_branches_outside_the_limits_keep_their_angles(wrist_robot, rng):
    """ikine_all's reason per branch: SOLVED where valid; OUTSIDE_LIMITS where the branch
    solves the pose (its angles kept, finite, with a joint beyond its limits and Status bits
    from its geometry); UNREACHABLE exactly where the kernel has no solution (NaN)."""
    robot = wrist_robot
    q = rng.uniform(-np.pi, np.pi, (20_000, robot.n))
    T = robot.fkine(q)
    every = robot.ikine_all(T, q)
    _, raw_valid, _ = robot._kernels.ikine(T.reshape(-1, 16), q, robot.base, robot.tool)
    reason = every.reason
    assert reason.shape == every.valid.shape
    np.testing.assert_array_equal(reason == SOLVED, every.valid)
    np.testing.assert_array_equal(reason == UNREACHABLE, raw_valid == 0)
    outside = np.nonzero(reason == OUTSIDE_LIMITS)
    assert len(outside[0]) > 0
    kept = every.solutions[outside]
    assert np.all(np.isfinite(kept)) and not np.any(robot.within_limits(kept))
    np.testing.assert_allclose(robot.fkine(kept), T[outside[0]], rtol=0, atol=FK_ATOL)
    np.testing.assert_array_equal(every.configuration[outside], kuka_status(robot, kept))
    # A revolute joint beyond its limits takes the value nearest the reference.
    revolute = np.array([t == "revolute" for t in robot.model.joint_types])
    beyond = ((kept < robot.q_min) | (kept > robot.q_max)) & revolute
    assert np.all(np.abs(kept - q[outside[0]])[beyond] <= np.pi + 1e-9)
    one = robot.ikine_all(T[outside[0][0]], q[outside[0][0]])
    assert one.reason[outside[1][0]] == OUTSIDE_LIMITS


def test_wrist_singularity_keeps_q4_at_the_reference(wrist_robot, rng):
    robot = wrist_robot
    q = robot.random_q(1000, rng)
    q[:, 4] = 0.0
    T = robot.fkine(q)
    q_ref = robot.random_q(1000, rng)
    solutions, valid, _ = robot.ikine_all(T, q_ref)
    assert fk_error(robot, solutions, valid, T) <= FK_ATOL
    # The branches of the original arm (A1..A3) have A5 = 0 and A4 = q_ref[3], or q_ref[3] + pi
    # (mod 2 pi) for the flipped one; A4 + A6 (or A4 - A6) is the pose's.
    # (The flipped one may be outside the A4 limits.)
    arm_error = np.abs(wrap(solutions[..., :3] - q[:, None, :3])).sum(axis=2)
    arm = valid & (arm_error < 1e-8)
    # A5 is found from (0A3)^T . A, so an error of the arm joints turns up in it at most as
    # large: near the stretched elbow (the workspace boundary) A3 is only known to ~1e-11.
    assert np.all(np.abs(solutions[..., 4][arm]) <= 1e-12 + arm_error[arm])
    offset = np.where(arm, np.abs(wrap(solutions[..., 3] - q_ref[:, None, 3])), np.nan)
    assert np.all((offset[arm] < 1e-12) | (np.abs(offset[arm] - np.pi) < 1e-12))
    assert np.all(np.any(offset < 1e-12, axis=1))
    # With the original configuration as reference, ikine returns it.
    result = robot.ikine(T, q)
    assert result.success.all()
    np.testing.assert_allclose(result.q, q, rtol=0, atol=RECOVERY_ATOL)
    np.testing.assert_allclose(result.q[:, 3], q[:, 3], rtol=0, atol=1e-12)
    same_arm = q.copy()
    same_arm[:, 3] = q_ref[:, 3]
    result = robot.ikine(T, same_arm)
    np.testing.assert_allclose(robot.fkine(result.q), T, rtol=0, atol=FK_ATOL)


def test_near_the_wrist_singularity(wrist_robot, rng):
    robot = wrist_robot
    q = robot.random_q(1000, rng)
    q[:, 4] = rng.choice([-1, 1], 1000) * 10.0 ** rng.uniform(-12, -6, 1000)
    T = robot.fkine(q)
    solutions, valid, _ = robot.ikine_all(T, q)
    assert valid.any(axis=1).all()
    assert fk_error(robot, solutions, valid, T) <= FK_ATOL


def wrist_on_axis1(robot, q):
    """q with A2 changed so that the wrist centre is on axis 1 (None if no A2 does it). For the
    KR16 the wrist centre stays in the plane of axis 1 and x1, so one coordinate must vanish."""
    standard = robot.model.convention == "standard"

    def along_x1(a2):
        state = q.copy()
        state[1] = a2
        frames = robot.link_frames(state)
        on_axis = robot.base[:3, 3] if standard else frames[0, :3, 3]
        return np.dot(frames[3, :3, 3] - on_axis, frames[0, :3, 0])

    grid = np.linspace(robot.q_min[1], robot.q_max[1], 400)
    values = np.array([along_x1(a) for a in grid])
    change = np.nonzero(np.sign(values[:-1]) * np.sign(values[1:]) < 0)[0]
    if not len(change):
        return None
    state = q.copy()
    state[1] = brentq(along_x1, grid[change[0]], grid[change[0] + 1], xtol=1e-16)
    return state


@pytest.mark.parametrize("name", ["kr16", "kr16_arc_hw", "kr16_mdh"])
def test_shoulder_singularity_takes_q1_from_the_reference(name, rng):
    robot = Robot(name)
    count = 0
    for _ in range(50):
        q = wrist_on_axis1(robot, robot.random_q(rng=rng))
        if q is None or not robot.within_limits(q):
            continue
        count += 1
        T = robot.fkine(q)
        q_ref = q.copy()                            # the same arm, any A1
        q_ref[0] = robot.random_q(rng=rng)[0]
        solutions, valid, _ = robot.ikine_all(T, q_ref)
        assert fk_error(robot, solutions[None], valid[None], T[None]) <= FK_ATOL
        # Every branch has A1 = q_ref[0] (front) or q_ref[0] + pi (overhead), mod 2 pi.
        offset = np.abs(wrap(solutions[valid, 0] - q_ref[0]))
        assert np.all((offset < 1e-12) | (np.abs(offset - np.pi) < 1e-12))
        result = robot.ikine(T, q_ref)
        assert result.success
        np.testing.assert_allclose(robot.fkine(result.q), T, rtol=0, atol=FK_ATOL)
        result = robot.ikine(T, q)                  # the original as reference: returned
        np.testing.assert_allclose(result.q, q, rtol=0, atol=1e-9)
    assert count >= 10


def stretched_a3(robot, q):
    """The A3 at which the wrist centre is farthest from axis 2 (arm stretched)."""
    def minus_reach(a3):
        state = q.copy()
        state[2] = a3
        shoulder, _, wrist, z3 = axis_points(robot, state)
        d = wrist - shoulder
        return -np.linalg.norm(d - np.dot(d, z3) * z3)
    return minimize_scalar(minus_reach, bounds=(robot.q_min[2], robot.q_max[2]),
                           method="bounded", options={"xatol": 1e-12}).x


def test_workspace_boundary_arm_stretched(wrist_robot, rng):
    robot = wrist_robot
    checked = 0
    while checked < 10:
        q = robot.random_q(rng=rng)
        q[2] = stretched_a3(robot, q)
        # In the basic area, the pose pushed outwards is beyond the reach of every branch.
        if not robot.within_limits(q) or kuka_status(robot, q) & 1:
            continue
        checked += 1
        T = robot.fkine(q)
        solutions, valid, _ = robot.ikine_all(T)
        assert valid.any()
        assert fk_error(robot, solutions[None], valid[None], T[None]) <= FK_ATOL
        distance = np.abs(wrap(solutions - q)).max(axis=1)
        assert np.any(valid & (distance <= 1e-6))   # the elbow angle is found to sqrt(eps)
        beyond = T.copy()
        _, _, wrist, _ = axis_points(robot, q)
        shoulder = axis_points(robot, q)[0]
        beyond[:3, 3] += 1e-6 * (wrist - shoulder) / np.linalg.norm(wrist - shoulder)
        assert not robot.ikine_all(beyond).valid.any()
        assert robot.ikine(beyond).status == UNREACHABLE


# Choosing a solution -----------------------------------------------------------------------------
def test_nearest_to_the_reference(robot, rng):
    q = robot.random_q(200, rng)
    T = robot.fkine(q)
    solutions, valid, _ = robot.ikine_all(T)
    for k in range(len(q)):
        for b in np.nonzero(valid[k])[0]:
            target = solutions[k, b]
            found = robot.ikine(T[k], target + rng.uniform(-1e-3, 1e-3, robot.n))
            np.testing.assert_allclose(found.q, target, rtol=0, atol=1e-9)


def test_wide_and_endless_joints_take_the_representative_near_the_reference(rng):
    kr16 = Robot("kr16")                            # A4, A6: -350 .. 350 deg
    q = np.radians([20.0, -70.0, 80.0, 300.0, 40.0, -320.0])
    T = kr16.fkine(q)
    near = kr16.ikine(T, q + 0.1)
    np.testing.assert_allclose(near.q, q, atol=1e-9)
    far = kr16.ikine(T, np.radians([20.0, -70.0, 80.0, -60.0, 40.0, 40.0]))
    np.testing.assert_allclose(far.q, q - np.array([0, 0, 0, 2 * np.pi, 0, -2 * np.pi]), atol=1e-9)
    arc = Robot("kr16_arc_hw")                      # A6 endless
    q = np.radians([20.0, -70.0, 80.0, 30.0, 40.0, 50.0])
    T = arc.fkine(q)
    for turns in (-3, 0, 2):
        result = arc.ikine(T, q + np.array([0, 0, 0, 0, 0, 2 * np.pi * turns + 0.5]))
        np.testing.assert_allclose(result.q, q + np.array([0, 0, 0, 0, 0, 2 * np.pi * turns]),
                                   atol=1e-9)
        assert np.allclose(arc.fkine(result.q), T, atol=FK_ATOL)


def regular(robot, q, margin=0.1):
    """Configurations at least ``margin`` (rad, m) from the wrist, elbow and shoulder
    singularities: |sin A5|, |elbow angle from stretched|, wrist centre distance from axis 1."""
    frames = robot.link_frames(q)
    axis1 = robot.base[:3, 2] if robot.model.convention == "standard" else frames[..., 0, :3, 2]
    on_axis1 = robot.base[:3, 3] if robot.model.convention == "standard" else frames[..., 0, :3, 3]
    offset = frames[..., 3, :3, 3] - on_axis1
    shoulder, elbow, wrist, z3 = axis_points(robot, q)
    u, v = elbow - shoulder, wrist - elbow
    elbow_angle = np.arctan2(np.sum(np.cross(u, v) * z3, axis=-1), np.sum(u * v, axis=-1))
    away = ((np.abs(np.sin(q[..., 4])) > margin) & (np.abs(np.sin(elbow_angle)) > margin)
            & (np.linalg.norm(np.cross(axis1, offset), axis=-1) > margin))
    if "UR family" in robot.model.inverse_kinematics:
        # The UR shoulder singularity: the origin of frame 5 at distance |d4| from axis 1 (the
        # two shoulder branches meet there), and the stretched or folded elbow (sin q3 = 0).
        p5 = frames[..., 4, :3, 3] - on_axis1
        distance = np.linalg.norm(np.cross(axis1, p5), axis=-1)
        away &= np.abs(distance - abs(robot.model.d[3])) > margin
        away &= np.abs(np.sin(q[..., 2])) > margin
    return away


def smooth_path(robot, rng, count=400):
    """q(t) = centre + amplitude sin(2 pi t + phase), 0 <= t <= 1, within the limits and away
    from the singularities (where two branches meet and the nearest one may be either)."""
    while True:
        centre = robot.random_q(rng=rng)
        amplitude = np.minimum(0.3, np.minimum(centre - robot.q_min, robot.q_max - centre))
        t = np.linspace(0, 1, count)[:, None]
        q = centre + amplitude * np.sin(2 * np.pi * t + rng.uniform(0, 2 * np.pi, robot.n))
        if regular(robot, q).all():
            return q


def test_path_keeps_its_branch(robot, rng):
    for _ in range(5):
        q = smooth_path(robot, rng)
        result = ikine_path(robot, robot.fkine(q), q[0])
        assert result.success.all()
        np.testing.assert_allclose(result.q, q, rtol=0, atol=1e-7)
        assert np.abs(np.diff(result.q, axis=0)).max() < 0.1       # no jump between poses
        assert len(set(result.configuration)) == 1                 # one branch all along


def test_path_is_pose_by_pose_from_the_last_solution(robot, rng):
    """The compiled path is its definition: each pose solved by ikine nearest the last solved
    pose's solution (the first nearest q0); an unreachable pose gets NaN and its status, and
    the path goes on from the last solution."""
    q = smooth_path(robot, rng, 60)
    T = robot.fkine(q)
    T[[10, 11, 40], :3, 3] += 100.0                  # out of reach
    start = robot.random_q(rng=rng)
    result = ikine_path(robot, T, start)
    previous = start
    for k in range(len(T)):
        expected = robot.ikine(T[k], previous)
        assert result.success[k] == expected.success
        assert result.status[k] == expected.status
        assert result.configuration[k] == expected.configuration
        np.testing.assert_array_equal(result.q[k], expected.q)
        if expected.success:
            previous = expected.q
    assert not result.success[[10, 11, 40]].any() and np.all(result.status[[10, 11, 40]] ==
                                                              UNREACHABLE)
    with pytest.raises(ValueError, match="q0"):
        ikine_path(robot, T, np.zeros((2, robot.n)))


def test_path_through_the_wrist_singularity_does_not_flip(robot, rng):
    q = np.tile(robot.random_q(rng=rng), (201, 1))
    q[:, 4] = np.linspace(0.3, -0.3, 201)            # A5 crosses 0 at the middle pose
    q[:, 3] += np.linspace(0.0, 0.2, 201)
    result = ikine_path(robot, robot.fkine(q), q[0])
    assert result.success.all()
    np.testing.assert_allclose(robot.fkine(result.q), robot.fkine(q), rtol=0, atol=FK_ATOL)
    assert np.abs(np.diff(result.q, axis=0)).max() < 0.05
    # At the singular pose A4 (UR family: q6) stays at the previous value (A6, or q4, q2, q3
    # compensate); elsewhere the path is the one the poses came from.
    regular_poses = np.abs(q[:, 4]) > 1e-9
    np.testing.assert_allclose(result.q[regular_poses], q[regular_poses], rtol=0, atol=1e-6)
    middle = np.nonzero(~regular_poses)[0]
    held = 5 if robot.model.inverse_kinematics == UR_FAMILY else 3
    np.testing.assert_allclose(result.q[middle, held], result.q[middle - 1, held], rtol=0,
                               atol=1e-12)


# Arms without a closed form ------------------------------------------------------------------
def without_closed_form(robot):
    """The same arm with its closed-form kernel hidden, as for an arm without a spherical wrist."""
    kernels = robot._kernels
    other = copy.copy(robot)
    other.__dict__.pop("_ikine_limits", None)
    other._kernels = types.SimpleNamespace(**{name: getattr(kernels, name) for name in dir(kernels)
                                              if name != "ikine" and not name.startswith("__")})
    other._kernels.CAPSULES = {k: v for k, v in kernels.CAPSULES.items() if k != "ikine"}
    return other


def test_arm_without_closed_form_falls_back_to_the_numeric_solver(rng):
    robot = without_closed_form(Robot("kr16"))
    assert not has_closed_form(robot) and has_closed_form(Robot("kr16"))
    q = robot.random_q(5, rng)
    T = robot.fkine(q)
    result = robot.ikine(T, q + 0.05)
    assert result.success.all() and np.all(result.configuration == -1)
    np.testing.assert_allclose(robot.fkine(result.q), T, rtol=0, atol=1e-9)
    one = robot.ikine(T[0], q[0] + 0.05)
    assert one.success and one.status == SOLVED
    # One pose starts from its reference: the flipped wrist from near the flipped wrist.
    flipped = q[0].copy()
    flipped[[3, 5]] -= np.pi * np.sign(flipped[[3, 5]])
    flipped[4] = -flipped[4]
    np.testing.assert_allclose(robot.fkine(flipped), T[0], rtol=0, atol=1e-12)
    for start in (q[0], flipped):
        np.testing.assert_allclose(robot.ikine(T[0], start + 0.01).q, start, rtol=0, atol=1e-6)
    far = T[0].copy()
    far[:3, 3] *= 10
    assert not robot.ikine(far).success
    with pytest.raises(NotImplementedError, match="no closed-form"):
        robot.ikine_all(T[0])


def test_path_without_closed_form_follows_with_the_numeric_solver(rng):
    robot = without_closed_form(Robot("kr16"))
    q = smooth_path(robot, rng, 30)                  # steps of about 0.06 rad
    T = robot.fkine(q)
    T[3, :3, 3] += 100.0                             # out of reach: the path goes on from q[2]
    result = ikine_path(robot, T, q[0] + 0.02)
    assert list(result.success) == [True] * 3 + [False] + [True] * 26
    assert result.status[3] == NOT_CONVERGED and np.all(np.isnan(result.q[3]))
    solved = result.success
    np.testing.assert_allclose(robot.fkine(result.q[solved]), T[solved], rtol=0, atol=1e-9)
    np.testing.assert_allclose(result.q[solved], q[solved], rtol=0, atol=1e-6)


# Arguments ----------------------------------------------------------------------------------------
@pytest.mark.parametrize("T, message", [(np.eye(3), r"T: expected a 4x4 transform"),
                                        (np.zeros((2, 4, 3)), r"T: expected a 4x4")])
def test_bad_pose_is_named(T, message):
    with pytest.raises(ValueError, match=message):
        ikine(Robot("kr16"), T)


def test_bad_reference_is_named():
    robot = Robot("kr16")
    with pytest.raises(ValueError, match="q_ref"):
        robot.ikine(np.eye(4), np.zeros(5))
    with pytest.raises(ValueError, match="q_ref"):
        robot.ikine_all(np.tile(np.eye(4), (3, 1, 1)), np.zeros((2, 6)))
    with pytest.raises(ValueError, match="q_ref"):
        ikine_all(robot, np.eye(4), [0, 0, 0, np.nan, 0, 0])


# The joint limits four branches per vector ---------------------------------------------------
def nearest_representative(q, ref, low, high, periodic, tolerance=LIMIT_TOLERANCE):
    """The rule of the joint limits, written from its definition: a revolute joint's value
    q + 2 pi k within [low - tol, high + tol] nearest ref (then put on the limits), a
    prismatic one q itself if within them; (value, found). Not the compiled arithmetic: a
    reference to compare with at rounding level."""
    lowest, highest = low - tolerance, high + tolerance
    if not periodic:
        return min(max(q, low), high), lowest <= q <= highest
    k_low = np.ceil((lowest - q) / (2 * np.pi)) if np.isfinite(lowest) else -np.inf
    k_high = np.floor((highest - q) / (2 * np.pi)) if np.isfinite(highest) else np.inf
    if k_low > k_high:
        return q, False
    k = min(max(np.round((ref - q) / (2 * np.pi)), k_low), k_high)
    return min(max(q + 2 * np.pi * k, low), high), True


def limits_inputs(rng, branches, n):
    """One pose's kernel outputs and the limits, drawn to reach every case of the rule: values
    within and beyond the limits by a few turns, on a limit and a tolerance beyond it, exactly
    pi from the reference, ranges narrower and wider than a turn, endless and prismatic joints,
    branches the kernel did not solve (NaN rows, valid 0)."""
    low = rng.uniform(-7.0, 1.0, n)
    high = low + rng.choice([0.5, 3.0, 2 * np.pi - 1e-3, 2 * np.pi, 8.0, 13.0], n)
    endless = rng.random(n) < 0.15
    low[endless], high[endless] = -np.inf, np.inf
    periodic = (rng.random(n) < 0.85) | endless
    ref = rng.uniform(-9.0, 9.0, n)
    q = rng.uniform(-np.pi, np.pi, (branches, n)) + 2 * np.pi * rng.integers(-2, 3, (branches, n))
    finite = np.isfinite(low)
    special = rng.random((branches, n))
    on = special < 0.1
    q[on] = np.broadcast_to(np.where(finite, low, 0.0), q.shape)[on]
    beyond = (special >= 0.1) & (special < 0.15)
    q[beyond] = np.broadcast_to(np.where(finite, high + LIMIT_TOLERANCE * 0.5, 1.0), q.shape)[beyond]
    half_turn = (special >= 0.15) & (special < 0.2)
    q[half_turn] = np.broadcast_to(ref + np.pi, q.shape)[half_turn]
    valid = (rng.random(branches) < 0.7).astype(float)
    q[valid == 0.0] = np.nan
    status = rng.integers(0, 8, branches).astype(float)
    return q, valid, status, ref, low, high, periodic


def test_joint_limits_four_branches_per_vector_equal_one_at_a_time(rng):
    """The four-lane joint limits give every value, validity and status bit for bit as the
    scalar code, on every case of the rule and every number of branches and joints; the
    scalar code agrees with the rule's definition at rounding level."""
    from kr16_models import ikine_select
    if cpu_has_avx2() and os.environ.get("KERNEL_MATH_PORTABLE") != "1":
        assert ikine_select._four_lanes() and ikine_select._limits_paths(
            *limits_inputs(rng, 8, 6), True)[1] is not None
    checked = 0
    for _ in range(3000):
        branches, n = int(rng.integers(1, 9)), int(rng.integers(1, 8))
        q, valid, status, ref, low, high, periodic = limits_inputs(rng, branches, n)
        scalar, four = ikine_select._limits_paths(q, valid, status, ref, low, high, periodic,
                                                  n > 4)
        if four is not None:
            for got, expected in zip(four[:3], scalar[:3]):
                assert got.tobytes() == expected.tobytes()
            assert four[3] == scalar[3]
        solutions, flags, _, reachable = scalar
        assert reachable == int(valid.any())
        for b in np.nonzero(valid)[0]:
            found = [nearest_representative(q[b, j], ref[j], low[j], high[j], periodic[j])
                     for j in range(n)]
            assert (flags[b] != 0.0) == all(ok for _, ok in found)
            for j, (value, ok) in enumerate(found):
                if ok and abs(abs(q[b, j] - ref[j]) % (2 * np.pi) - np.pi) > 1e-6:
                    # (a value pi from the reference has two nearest representatives)
                    assert abs(solutions[b, j] - value) <= 1e-12 * max(1.0, abs(value))
                    checked += 1
        assert np.isnan(solutions[valid == 0.0]).all()
    assert checked > 10_000


def test_ikine_all_is_the_same_with_the_joint_limits_four_branches_per_vector(robot, rng):
    """Through the solver: every branch, validity and configuration of ikine_all, and the
    nearest solution of ikine, are the same bits with the four-lane joint limits as with the
    scalar ones, on poses within and beyond the limits and references a turn off."""
    from kr16_models import ikine_select
    if not ikine_select._four_lanes():
        assert not cpu_has_avx2() or os.environ.get("KERNEL_MATH_PORTABLE") == "1"
        return
    q = robot.random_q(3000, rng)
    q[::3] += rng.uniform(-0.5, 0.5, q[::3].shape)          # some beyond the limits
    T = robot.fkine(q)
    refs = q + 2 * np.pi * rng.integers(-1, 2, q.shape) + rng.normal(0.0, 0.3, q.shape)
    refs = np.clip(refs, robot.q_min - 6.0, robot.q_max + 6.0)  # within a turn of the range
    results = {}
    try:
        for four in (True, False):
            ikine_select._four_lanes(four)
            results[four] = (robot.ikine_all(T, refs), robot.ikine_all(T[7], refs[7]),
                             robot.ikine(T, refs), robot.ikine(T[7], refs[7]))
    finally:
        ikine_select._four_lanes(True)
    for got, expected in zip(results[True], results[False]):
        for a, b in zip(got, expected):
            assert np.asarray(a).tobytes() == np.asarray(b).tobytes()
    assert results[True][0].valid.any() and not results[True][0].valid.all()
