"""No success on a wrong answer: the inverse kinematics refuses poses that are not rigid
transforms and references it cannot use, and what it returns as solved reproduces the pose;
identification refuses a transposed tau and too few samples; the edge cases the sweep of
tests/test_public_api_errors.py does not reach by its case list."""

import numpy as np
import pytest

from kr16_models import Robot
from kr16_models import trajectory as tr
from kr16_models.identification import base_parameters, identify
from kr16_models.ikine import (ENDLESS_REFERENCE_BOUND, IK_TOLERANCE, INACCURATE, ikine,
                               ikine_all, ikine_path)
from kr16_models.ikine_numeric import ikine_lm
from kr16_models.parameters import save
from kr16_models.validation import RIGID_TOLERANCE


@pytest.fixture(scope="module")
def kr16():
    return Robot("kr16")


@pytest.fixture(scope="module")
def arc():
    return Robot("kr16_arc_hw")  # A6 endless


def distorted(T):
    """Poses that are not rigid transforms: the rotation scaled, a reflection, a shear, a
    projective last row, a zero matrix, a rotation off by ten times the tolerance."""
    scaled, mirror, shear, projective, off = (T.copy() for _ in range(5))
    scaled[:3, :3] *= 2
    mirror[:3, :3] = mirror[:3, :3] @ np.diag([1.0, 1.0, -1.0])
    shear[0, 1] += 0.3
    projective[3, 2] = 0.1
    off[:3, :3] *= 1 + 10 * RIGID_TOLERANCE
    return {"scaled": scaled, "reflection": mirror, "shear": shear, "projective": projective,
            "zero": np.zeros((4, 4)), "slightly scaled": off}


@pytest.mark.parametrize("case", list(distorted(np.eye(4))))
def test_every_ik_function_refuses_a_non_rigid_pose(kr16, case):
    q = kr16.random_q(rng=3)
    bad = distorted(kr16.fkine(q))[case]
    batch = np.stack([kr16.fkine(q), bad])
    calls = {"ikine": lambda: ikine(kr16, bad), "ikine batch": lambda: ikine(kr16, batch),
             "ikine_all": lambda: ikine_all(kr16, bad), "Robot.ikine": lambda: kr16.ikine(bad),
             "ikine_lm": lambda: ikine_lm(kr16, bad), "Robot.ikine_lm": lambda: kr16.ikine_lm(bad),
             "ikine_path": lambda: ikine_path(kr16, batch, q)}
    for label, call in calls.items():
        with pytest.raises(ValueError, match=r"^(T|Ts): expected a rigid transform") as info:
            call()
        if "batch" in label or label == "ikine_path":
            assert "pose 1" in str(info.value), label


def test_a_rigid_pose_within_the_tolerance_is_solved(kr16):
    """A rotation off by a tenth of the tolerance (rounding of a pose read from a file) passes
    and is solved to within what it is off by."""
    q = kr16.random_q(rng=4)
    T = kr16.fkine(q)
    T[:3, :3] *= 1 + 0.1 * RIGID_TOLERANCE
    solution = kr16.ikine(T, q)
    assert solution.success
    np.testing.assert_allclose(solution.q, q, atol=1e-8)


def test_a_limited_joint_reference_more_than_a_turn_outside_is_refused(kr16):
    T = kr16.fkine(kr16.random_q(rng=5))
    for value in (1e15, -1e15, kr16.q_max[3] + 2 * np.pi + 1e-6):
        q_ref = np.zeros(6)
        q_ref[3] = value
        for call in (lambda: kr16.ikine(T, q_ref), lambda: kr16.ikine_all(T, q_ref),
                     lambda: ikine_path(kr16, T[None], q_ref)):
            with pytest.raises(ValueError, match="q_ref: joint 4 .* more than a turn outside"):
                call()
    q_ref = np.zeros(6)
    q_ref[3] = kr16.q_max[3] + 2 * np.pi - 1e-6  # within a turn: used
    assert kr16.ikine(T, q_ref).success


@pytest.mark.parametrize("turns", [-3, 0, 5, 1e5])
def test_an_endless_reference_keeps_its_turns(arc, turns):
    """A6 of the arc HW is endless: the solution is the representative nearest q_ref, and its
    FK reproduces the pose (the reference is reduced exactly before the kernel sees it)."""
    rng = np.random.default_rng(6)
    q = arc.random_q(rng=rng)
    T = arc.fkine(q)
    q_ref = q.copy()
    q_ref[5] += 2 * np.pi * turns + 0.3
    solution = arc.ikine(T, q_ref)
    assert solution.success
    assert abs(solution.q[5] - q_ref[5]) <= np.pi
    assert np.abs(arc.fkine(solution.q) - T).max() <= IK_TOLERANCE
    solutions, valid, _ = arc.ikine_all(T, q_ref)
    assert valid.any()
    assert np.all(np.abs(solutions[valid, 5] - q_ref[5]) <= np.pi)


@pytest.mark.parametrize("value", [1e15, -3e300, ENDLESS_REFERENCE_BOUND * 4])
def test_a_huge_endless_reference_counts_modulo_two_pi(arc, value):
    """Beyond the bound a joint value cannot hold the turns to IK_TOLERANCE: the reference
    counts modulo 2 pi, and success still means that the FK reproduces the pose."""
    q = arc.random_q(rng=7)
    T = arc.fkine(q)
    q_ref = q.copy()
    q_ref[5] = value
    solution = arc.ikine(T, q_ref)
    assert solution.success
    assert abs(solution.q[5]) <= 2 * np.pi
    assert np.abs(arc.fkine(solution.q) - T).max() <= IK_TOLERANCE
    batch = arc.ikine(np.stack([T, T]), np.stack([q_ref, q]))
    assert batch.success.all()
    assert np.abs(arc.fkine(batch.q) - T).max() <= IK_TOLERANCE


def test_success_means_the_pose_is_reproduced(robot, rng):
    """Over random poses and references anywhere within a turn of the ranges: every success
    and every valid branch reproduces its pose within IK_TOLERANCE."""
    count = 2000
    q = robot.random_q(count, rng)
    T = robot.fkine(q)
    low = np.where(np.isfinite(robot.q_min), robot.q_min - 6, -1e4)
    high = np.where(np.isfinite(robot.q_max), robot.q_max + 6, 1e4)
    q_ref = rng.uniform(low, high, q.shape)
    solution = robot.ikine(T, q_ref)
    assert solution.success.mean() > 0.99
    error = np.abs(robot.fkine(solution.q[solution.success]) - T[solution.success]).max()
    assert error <= IK_TOLERANCE
    solutions, valid, _ = robot.ikine_all(T, q_ref)
    index = np.nonzero(valid)
    assert np.abs(robot.fkine(solutions[index]) - T[index[0]]).max() <= IK_TOLERANCE


def test_ikine_lm_success_is_measured_on_the_returned_q(kr16):
    q = kr16.random_q(rng=8)
    T = kr16.fkine(q)
    result = ikine_lm(kr16, T, q + 0.05)
    assert result.success
    assert np.abs(kr16.fkine(result.q) - T).max() <= 1e-9
    for name, value in (("tol_position", 0.0), ("tol_rotation", np.nan), ("damping", -1.0)):
        with pytest.raises(ValueError, match=f"^{name}: "):
            ikine_lm(kr16, T, q, **{name: value})
    with pytest.raises(TypeError, match="^q0: expected real numbers"):
        ikine_lm(kr16, T, q + 0j)


# Identification -------------------------------------------------------------------------------
def test_identify_refuses_a_transposed_tau(kr16):
    rng = np.random.default_rng(9)
    q = kr16.random_q(300, rng)
    qd, qdd = rng.uniform(-1, 1, (2, 300, 6))
    tau = kr16.rne(q, qd, qdd)
    base = base_parameters(kr16)
    with pytest.raises(ValueError, match=r"^tau: expected shape \(N, 6\), got \(6, 300\)"):
        identify(kr16, q, qd, qdd, tau.T, base)
    with pytest.raises(ValueError, match=r"^tau: expected shape \(300, 6\) like q"):
        identify(kr16, q, qd, qdd, tau[:200], base)
    nan = tau.copy()
    nan[5, 2] = np.nan
    with pytest.raises(ValueError, match="^tau: expected finite numbers"):
        identify(kr16, q, qd, qdd, nan, base)
    fit = identify(kr16, q, qd, qdd, tau, base)  # noise-free: the exact base parameters
    np.testing.assert_allclose(fit.beta, base.project(kr16.parameters), rtol=1e-6, atol=1e-6)


def test_identify_refuses_a_motion_that_excites_nothing(kr16):
    q = np.tile(kr16.random_q(rng=10), (200, 1))
    zeros = np.zeros_like(q)
    with pytest.raises(ValueError, match="^q, qd, qdd: the motion does not excite"):
        identify(kr16, q, zeros, zeros, kr16.rne(q, zeros, zeros))


def test_base_parameters_need_enough_samples(kr16):
    """samples=1 used to report rank 6 (the rows) instead of the model's rank."""
    full = base_parameters(kr16).rank
    with pytest.raises(ValueError, match="^samples: expected an integer >= 14, got 1"):
        base_parameters(kr16, samples=1)
    assert base_parameters(kr16, samples=14).rank == full
    for tolerance in (-1e-8, 0.0, np.nan, 2.0):
        with pytest.raises(ValueError, match="^tolerance: "):
            base_parameters(kr16, tolerance=tolerance)


# Trajectories, dynamics, files --------------------------------------------------------------
def test_ctraj_joints_reports_an_unreachable_pose_as_an_ik_event(kr16):
    """The line runs out of reach (3 m in front of the robot): ik events, no exception."""
    q = np.radians([0, -90, 90, 0, 45, 0])
    T0 = kr16.fkine(q)
    T1 = T0.copy()
    T1[0, 3] += 3.0
    path = tr.ctraj_joints(kr16, T0, T1, np.linspace(0, 1, 21), q)
    assert not path.ik_ok.all() and path.ik_ok[0]
    ik = [event for event in path.events if event.kind == "ik"]
    assert ik and ik[0].stop == 20
    assert np.isnan(path.q[~path.ik_ok]).all()
    assert np.allclose(kr16.fkine(path.q[path.ik_ok]), path.T[path.ik_ok], atol=1e-9)


def test_ctraj_refuses_a_zero_pose():
    with pytest.raises(ValueError, match="^T1: expected a rigid transform"):
        tr.ctraj(np.eye(4), np.zeros((4, 4)), np.linspace(0, 1, 3))


@pytest.mark.parametrize("duration", [np.nan, -1.0, 0.0, np.inf])
def test_durations_must_be_positive_and_finite(kr16, duration):
    with pytest.raises(ValueError, match="^duration: "):
        tr.quintic(np.zeros(6), np.ones(6), duration, [0.1])
    with pytest.raises(ValueError, match="^duration: "):
        tr.trapezoidal(np.zeros(6), np.ones(6), kr16.qd_max, kr16.qdd_max, duration=duration)


def test_accel_says_what_overflowed(kr16):
    with pytest.raises(ValueError, match="^accel: the accelerations overflow") as info:
        kr16.accel(np.zeros(6), np.full(6, 1e300), np.zeros(6))
    assert "positive definite" in str(info.value) and "1e+300" in str(info.value)
    light = Robot("kr16")
    parameters = light.parameters
    parameters[:, :10] = 0  # massless arm, no rotor inertia: M(q) = 0
    parameters[:, 10] = 0
    light.parameters = parameters
    # Not an overflow: M(q) = 0 is singular, and the message says which links to fix.
    with pytest.raises(ValueError, match=r"^accel: M\(q\) is singular .*at this state") as info:
        light.accel(np.zeros(6), np.zeros(6), np.zeros(6))
    assert "overflow" not in str(info.value) and "rotor inertia" in str(info.value)


def test_within_limits_and_random_q(kr16):
    with pytest.raises(ValueError, match=r"^q: expected shape \(6,\) or \(N, 6\), got \(\)"):
        kr16.within_limits(0.0)
    with pytest.raises(ValueError, match="^count: expected an integer >= 0, got -1"):
        kr16.random_q(-1)
    with pytest.raises(TypeError, match="^count: expected an integer"):
        kr16.random_q(2.5)
    assert kr16.random_q(0).shape == (0, 6)
    assert kr16.within_limits(kr16.random_q(5, 1)).all()


def test_parameter_file_errors_name_the_file(kr16, tmp_path):
    broken = tmp_path / "broken.toml"
    broken.write_text("[[links]\nXX = 1\n")
    with pytest.raises(ValueError, match="broken.toml: not a valid TOML file"):
        kr16.load_parameters(broken)
    path = tmp_path / "text.toml"
    save(path, kr16.parameters)
    path.write_text(path.read_text().replace("Fv = ", "Fv = 'x' #", 1))
    with pytest.raises(ValueError, match=r"text.toml: links\[0\].Fv: expected a number"):
        kr16.load_parameters(path)
    with pytest.raises(TypeError, match="^path: "):
        kr16.load_parameters(3)


def test_masked_arrays_are_refused_by_the_kernels_too(kr16):
    q = np.ma.masked_array(kr16.random_q(rng=1), mask=[0, 0, 1, 0, 0, 0])
    for call in (lambda: kr16.fkine(q), lambda: kr16.rne(q, q, q), lambda: kr16.ikine(np.ma.
                 masked_array(np.eye(4))), lambda: tr.jtraj(q, q, [0.0, 1.0])):
        with pytest.raises(TypeError, match="masked arrays are not accepted"):
            call()


# Every success is checked: a check that cannot pass gives no success -----------------------
def _checked_against(robot, other, batched=False):
    """``robot`` whose inverse kinematics checks its solutions with ``other``'s forward
    kinematics (same signature, another arm): no solution of ``robot`` passes that check.
    ``batched``: ikine_all checks with the batch fkine kernel (and solves with the batch ikine
    kernel), as the robot's own solver does."""
    from kr16_models import ikine_select
    from kr16_models.ikine import _RESULT, _limits

    limits = _limits(robot)
    capsules, foreign = robot._kernels.CAPSULES, other._kernels.CAPSULES
    batches = robot._kernels.BATCH_CAPSULES if batched else {}
    foreign_batches = other._kernels.BATCH_CAPSULES if batched else {}
    arrays = (limits.q_min, limits.q_max, limits.periodic, limits.weights, limits.middle)
    limits.solver = ikine_select.Solver(capsules["ikine"], 8, *arrays, fkine=foreign["fkine"],
                                        result=_RESULT, batch=batches.get("ikine"),
                                        fkine_batch=foreign_batches.get("fkine"))
    if limits.nominal is not None:
        limits.nominal = ikine_select.Solver(
            capsules["ikine_nominal"], 8, *arrays, frames=False, fkine=foreign["fkine_nominal"],
            result=_RESULT, batch=batches.get("ikine_nominal"),
            fkine_batch=foreign_batches.get("fkine_nominal"))
    return robot


@pytest.mark.parametrize("batched", [False, True])
def test_a_solution_that_fails_the_fk_check_is_never_a_success(batched):
    """The closed form's solutions checked against another arm's FK: every pose reachable for
    the arm itself is reported INACCURATE, never solved, by ikine (one pose and a batch),
    ikine_path, and ikine_all (no valid branch), with the batch kernels or without."""
    robot = _checked_against(Robot("kr16"), Robot("puma560"), batched)
    q = robot.random_q(20, rng=12)
    T = robot.fkine(q)
    one = ikine(robot, T[0], q[0])
    assert not one.success and one.status == INACCURATE and np.isnan(one.q).all()
    batch = ikine(robot, T, q)
    assert not batch.success.any() and np.all(batch.status == INACCURATE)
    path = ikine_path(robot, T, q[0])
    assert not path.success.any() and np.all(path.status == INACCURATE)
    assert not ikine_all(robot, T, q).valid.any()
    # The same robot with its own FK check solves them all.
    assert Robot("kr16").ikine(T, q).success.all()


def test_the_numeric_fallback_succeeds_only_where_it_reproduces_the_pose():
    """An arm without a closed form (the kr16 with its closed form switched off) solves by
    ikine_lm: each success reproduces its pose, an unreachable pose is NOT_CONVERGED with NaN
    q, in ikine and in ikine_path alike."""
    from kr16_models.ikine import NOT_CONVERGED, _limits

    robot = Robot("kr16")
    limits = _limits(robot)
    limits.solver = limits.nominal = None
    q = robot.random_q(3, rng=13)
    q[2] = q[0] + 0.03  # a path: the third pose near the first
    T = robot.fkine(q)
    T[1, 0, 3] += 5.0  # 5 m further: out of reach
    solution = ikine(robot, T, q + 0.05)
    assert solution.success.tolist() == [True, False, True]
    assert solution.status[1] == NOT_CONVERGED and np.isnan(solution.q[1]).all()
    assert np.abs(robot.fkine(solution.q[[0, 2]]) - T[[0, 2]]).max() <= 1e-9
    path = ikine_path(robot, T, q[0] + 0.05)
    assert path.success.tolist() == [True, False, True]
    assert np.abs(robot.fkine(path.q[[0, 2]]) - T[[0, 2]]).max() <= 1e-9


def test_the_lazy_inverse_kinematics_claims_what_the_robot_checks(kr16):
    """lazy(robot).ikine computes robot.ikine chunk by chunk: the same successes, each
    reproducing its pose."""
    dask = pytest.importorskip("dask")
    import dask.array as da

    from kr16_models.distributed import lazy

    q = kr16.random_q(40, rng=14)
    T = kr16.fkine(q)
    T[7, :3, 3] += 100.0
    solution = dask.compute(*lazy(kr16).ikine(da.from_array(T, chunks=(10, 4, 4)), q),
                            scheduler="synchronous")
    expected = kr16.ikine(T, q)
    np.testing.assert_array_equal(solution[1], expected.success)
    assert not solution[1][7] and solution[1].sum() == 39
    assert np.abs(kr16.fkine(solution[0][solution[1]]) - T[solution[1]]).max() <= IK_TOLERANCE


def test_verify_reports_success_only_within_every_bound(monkeypatch, capsys):
    """verify returns 0 only when every error is within its bound: a bound below the errors,
    or an error that is NaN, makes it 1 and prints EXCEEDED."""
    from kr16_models import verify

    assert verify.verify(["kr16"], states=3) == 0
    monkeypatch.setitem(verify.BOUNDS, "fkine", 0.0)
    capsys.readouterr()
    assert verify.verify(["kr16"], states=3) == 1
    assert "EXCEEDED" in capsys.readouterr().out
    assert verify._print_errors({"fkine": np.nan}) == 1
