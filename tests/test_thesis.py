"""The study's printed numbers (chapter III) against kr16_study, and the KR 16-2 comparison.

The reference here is the study itself: the values it prints, transcribed in
kr16_models/data/thesis_values.toml. Each printed quantity is one test; a value printed with 4
decimals is reproduced when every entry is within 5e-5 of it.
"""

from dataclasses import replace

import numpy as np
import pytest

from kr16_models import Robot, thesis, trajectory
from kr16_models.reference import dynamics as reference_dynamics
from kr16_models.reference import kinematics as reference_kinematics
from kr16_models.verify import rigid_transform

PRINTED = thesis.printed_values()
ROBOT_FREE = [key for key, entry in PRINTED.items() if entry.pose is None]
ROBOT_DEPENDENT = [key for key, entry in PRINTED.items() if entry.pose is not None]
#: The KR 16-2's lengths (KR16.md), the elbow offset left out: what the fit must find.
KR16_2_LENGTHS = {"a1": 0.26, "a2": 0.68, "a3": 0.0, "a4": 0.0, "a5": 0.0, "a6": 0.0,
                  "d1": 0.675, "d2 + d3": 0.0, "d4": -0.67, "d5": 0.0, "d6": -0.158}


@pytest.fixture(scope="module")
def study():
    return thesis.Arm.study()


@pytest.fixture(scope="module")
def comparisons():
    return {c.printed.key: c for c in thesis.compare()}


def test_the_data_file_holds_printed_values():
    # Every transcribed number has at most 4 decimals, as the study prints them (the rank is an
    # integer); nothing was stored with more precision than the study gives.
    assert len(PRINTED) == 18
    for entry in PRINTED.values():
        assert np.all(np.abs(entry.value * 1e4 - np.round(entry.value * 1e4)) < 1e-6), entry.key
        assert entry.pose is None or entry.pose in thesis.POSES or entry.pose.startswith("jtraj")


@pytest.mark.parametrize("key", ROBOT_FREE)
def test_the_transforms_of_III3(key):
    printed = PRINTED[key].value
    ours = thesis.transforms()[key]
    assert ours.shape == printed.shape
    assert np.max(np.abs(ours - printed)) <= thesis.PRINTED_TOLERANCE


@pytest.mark.parametrize("key", ROBOT_DEPENDENT)
def test_kr16_study_reproduces_the_printed_quantity(study, key):
    printed = PRINTED[key].value
    ours, _ = thesis.compute(study, key)
    assert ours.shape == printed.shape
    difference = np.abs(ours - printed)
    if key == "jacob0":
        # The one entry that no model reproduces (test_the_J0_entry_that_no_model_reproduces).
        difference[thesis.J0_CONTRADICTION] = 0.0
    assert np.max(difference) <= thesis.PRINTED_TOLERANCE


def test_the_J0_entry_that_no_model_reproduces():
    # J0 = diag(R, R) Jn holds for every arm. The rotation fitted to the printed columns 1-5
    # of both Jacobians maps them onto each other to the printed precision, and predicts the
    # sixth angular column of J0 with the opposite sign of the printed J0[4,6].
    R, residual, predicted = thesis.frame_consistency()
    assert np.allclose(R @ R.T, np.eye(3), atol=1e-12) and np.linalg.det(R) == pytest.approx(1.0)
    assert residual < 4 * thesis.PRINTED_TOLERANCE
    printed = PRINTED["jacob0"].value
    assert abs(predicted[0] + printed[thesis.J0_CONTRADICTION]) < 4 * thesis.PRINTED_TOLERANCE
    assert abs(predicted[0] - printed[thesis.J0_CONTRADICTION]) > 1.0
    # That rotation is kr16_study's tool rotation at the Jacobian pose.
    tool = Robot("kr16_study").fkine(thesis.POSES["jacobian"])
    assert np.max(np.abs(R - tool[:3, :3])) < 4 * thesis.PRINTED_TOLERANCE


def test_unreproduced_lists_only_that_entry_with_what_was_tried():
    found = thesis.unreproduced(pose_starts=8)
    assert [(item.key, item.entry) for item in found] == [("jacob0", thesis.J0_CONTRADICTION)]
    item = found[0]
    assert item.printed == pytest.approx(0.6782) and item.reproduced_as == pytest.approx(-0.6782, abs=5e-5)
    assert len(item.tried) == 4


def test_the_jacobian_pose_is_found_from_the_printed_jacobians():
    expected = thesis.POSES["jacobian"]
    world = thesis.fit_pose("jacob0", mask_contradiction=True, starts=8)
    assert world.max_residual <= thesis.PRINTED_TOLERANCE
    assert np.max(np.abs(world.q - expected)) < 1e-3
    tool = thesis.fit_pose("jacobn", starts=8)    # q1 does not enter a tool-frame Jacobian
    assert np.isnan(tool.q[0]) and np.max(np.abs(tool.q[1:] - expected[1:])) < 1e-3
    # With J0[4,6] as printed, no pose fits J0 to anywhere near its printed precision.
    every = thesis.fit_pose("jacob0", mask_contradiction=False, starts=8)
    assert every.max_residual > 100 * thesis.PRINTED_TOLERANCE


def test_fitted_lengths_are_the_kr16_2_without_the_elbow_offset():
    fit = thesis.fit_lengths()
    assert fit.rank == len(fit.names) == 11
    assert fit.max_residual <= thesis.PRINTED_TOLERANCE * 1.01
    for name, value, bound in zip(fit.names, fit.values, fit.bound):
        assert abs(value - KR16_2_LENGTHS[name]) <= bound, name
        assert bound < 2e-4, name      # every length is pinned to a fraction of a millimetre
    # The fit started with the elbow offset and removed it: 0.035 m is far outside the bound.
    a3 = fit.names.index("a3")
    assert fit.start[a3] == 0.035 and abs(fit.values[a3]) < fit.bound[a3] < 0.035 / 100


def test_euler_zyz_rebuilds_the_rotation(rng):
    for _ in range(50):
        R = rigid_transform(rng.normal(size=3), rng.uniform(-np.pi, np.pi), [0, 0, 0])[:3, :3]
        phi, theta, psi = thesis.euler_zyz(R)
        rebuilt = (rigid_transform([0, 0, 1], phi, [0, 0, 0]) @ rigid_transform([0, 1, 0], theta, [0, 0, 0])
                   @ rigid_transform([0, 0, 1], psi, [0, 0, 0]))[:3, :3]
        assert np.allclose(rebuilt, R, atol=1e-12) and 0.0 <= theta <= np.pi
    singular = rigid_transform([0, 0, 1], 0.4, [0, 0, 0])[:3, :3]
    assert np.allclose(thesis.euler_zyz(singular), [0.0, 0.0, 0.4])


# The KR 16-2 at the corresponding pose ------------------------------------------------------

def test_the_map_to_kuka_axes_is_the_physical_pose(rng):
    # The KR 16-2 with its tool turned to the study's has the same tool orientation at
    # to_kuka(q) as kr16_study at q, and its tool point is its elbow offset (0.035 m) away.
    study_robot, real = Robot("kr16_study"), thesis.Arm.real().robot
    q = study_robot.random_q(500, rng)
    T_study, T_real = study_robot.fkine(q), real.fkine(thesis.to_kuka(q))
    assert np.max(np.abs(T_study[:, :3, :3] - T_real[:, :3, :3])) < 1e-12
    assert np.allclose(np.linalg.norm(T_study[:, :3, 3] - T_real[:, :3, 3], axis=1), 0.035, atol=1e-12)
    assert np.allclose(thesis.from_kuka(thesis.to_kuka(q)), q, atol=1e-15)


def test_the_study_zero_pose_is_kuka_a3_at_90_deg(comparisons):
    # KR16.md: the KR 16-2's flange point at KUKA (0, 0, 90, 0, 0, 0) deg is (0.905, 0, -0.153) m.
    c = comparisons["fkine_zero"]
    assert np.allclose(c.real_pose_deg, [0, 0, 90, 0, 0, 0])
    assert np.allclose(c.real[:3, 3], [0.905, 0.0, -0.153], atol=1e-12)
    kr16 = Robot("kr16")
    assert np.allclose(c.real, kr16.fkine(np.radians(c.real_pose_deg)) @ thesis.TOOL_IN_TOOL0, atol=1e-14)


@pytest.mark.parametrize("key", ROBOT_DEPENDENT)
def test_the_kr16_comparison_uses_the_corresponding_pose(comparisons, key):
    c = comparisons[key]
    q_study = thesis.pose_of(c.printed.pose)
    A = thesis.to_kuka(q_study)
    assert np.allclose(np.radians(c.real_pose_deg), A, atol=1e-12)
    kr16 = Robot("kr16")
    assert c.real_within_limits == bool(kr16.within_limits(A))
    if key.startswith("fkine"):
        assert np.allclose(c.real, kr16.fkine(A) @ thesis.TOOL_IN_TOOL0, atol=1e-12)
    elif key == "ikine":
        solution = kr16.ikine(kr16.fkine(A), thesis.to_kuka(np.zeros(6)))
        assert np.allclose(c.real, thesis.from_kuka(solution.q)) and np.allclose(c.real, q_study, atol=1e-9)
    elif key == "jacob0":
        # In the study's coordinates, dx/dq = dx/dA dA/dq: column j of kr16's J0 times AXIS_SIGN[j].
        assert np.allclose(c.real, kr16.jacob0(A) * thesis.AXIS_SIGN, atol=1e-12)
        # ... whose linear part is the derivative of kr16's tool point along q (central differences).
        h = 1e-6
        derivative = np.column_stack([
            (kr16.fkine(thesis.to_kuka(q_study + h * e))[:3, 3] - kr16.fkine(thesis.to_kuka(q_study - h * e))[:3, 3])
            / (2 * h) for e in np.eye(6)])
        assert np.allclose(c.real[:3], derivative, atol=1e-8)


def test_the_jtraj_samples_map_to_each_other():
    # jtraj is affine in its end points, so the KR 16-2's jtraj between the mapped end points
    # passes through the mapped samples of the study's jtraj.
    study_q = trajectory.jtraj(thesis.POSES["zero"], thesis.POSES["ready"], thesis.TIME).q
    kuka_q = trajectory.jtraj(thesis.to_kuka(thesis.POSES["zero"]), thesis.to_kuka(thesis.POSES["ready"]),
                              thesis.TIME).q
    assert np.allclose(kuka_q, thesis.to_kuka(study_q), atol=1e-14)
    assert thesis.TIME.size == 36 and thesis.TIME[-1] == pytest.approx(1.96)
    assert np.allclose(thesis.pose_of("jtraj_tenth"), study_q[9])


def test_the_ready_pose_is_singular_twice_on_the_study_model_only(comparisons):
    # The study's ready pose is the arm stretched straight down with the wrist aligned: two
    # singularities. The KR 16-2's elbow offset moves its stretched elbow to A3 = -2.99 deg, so
    # at A3 = 0 it keeps rank 5.
    c = comparisons["ready_rank"]
    assert c.ours[0] == 4 and c.real[0] == 5


def test_kr16_study_limits_are_the_kr16_2_ranges_mapped():
    study_robot, kr16 = Robot("kr16_study"), Robot("kr16")
    ends = np.sort(np.stack([thesis.from_kuka(kr16.q_min), thesis.from_kuka(kr16.q_max)]), axis=0)
    assert np.allclose(study_robot.q_min, ends[0], atol=1e-12)
    assert np.allclose(study_robot.q_max, ends[1], atol=1e-12)
    assert np.allclose(study_robot.qd_max, kr16.qd_max) and np.allclose(study_robot.qdd_max, kr16.qdd_max)


def test_kr16_study_dynamics_are_the_kr16_2_estimates(rng):
    # The same link bodies about the same joint axes: kr16_study's rne equals the reference rne
    # of the KR 16-2 without its elbow offset at the corresponding pose, torques mapped like the
    # joint angles (tau_q = AXIS_SIGN * tau_A).
    study_robot = Robot("kr16_study")
    kr16_model = Robot("kr16").model
    flat = replace(kr16_model, a=np.where(np.arange(6) == 2, 0.0, kr16_model.a))
    for _ in range(20):
        q = study_robot.random_q(rng=rng)
        qd, qdd = rng.uniform(-2, 2, 6), rng.uniform(-5, 5, 6)
        expected = thesis.AXIS_SIGN * reference_dynamics.rne(
            flat, thesis.to_kuka(q), thesis.AXIS_SIGN * qd, thesis.AXIS_SIGN * qdd)
        assert np.allclose(study_robot.rne(q, qd, qdd), expected, rtol=1e-5, atol=1e-6)
    # ... and the kinematics of that flat KR 16-2 are kr16_study's, tool frames aside.
    q = study_robot.random_q(rng=rng)
    T_flat = reference_kinematics.fkine(flat, thesis.to_kuka(q)) @ thesis.TOOL_IN_TOOL0
    assert np.allclose(T_flat, study_robot.fkine(q), atol=1e-12)


def test_report_lines_show_every_printed_quantity():
    lines = thesis.report_lines(pose_starts=4)
    text = "\n".join(lines)
    for entry in PRINTED.values():
        assert f"### {entry.section}: {entry.label}" in text
    assert "### Not reproduced" in text and "jacob0[4,6] printed +0.6782" in text
    for section, what, _ in thesis.WITHOUT_NUMBERS:
        assert what in text


def test_the_study_of_kr16_study_reports_the_comparison(tmp_path, monkeypatch, capsys):
    # The whole study in its quick size on the study's own model: it runs, and its report (and
    # its printed output) carry the comparison with the printed numbers.
    from kr16_models import study

    monkeypatch.delenv("DISPLAY", raising=False)
    monkeypatch.delenv("WAYLAND_DISPLAY", raising=False)
    import matplotlib  # noqa: F401  (the test extra has it: a missing one fails)
    result = study.run_study("kr16_study", tmp_path, quick=True)
    report = (result.folder / "report.md").read_text()
    assert "## The study's printed numbers (chapter III)" in report
    assert report.index("## The study's printed numbers") < report.index("## Timing")
    assert "## The study's printed numbers (chapter III)" in capsys.readouterr().out
