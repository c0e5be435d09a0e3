"""Controllers on the forward dynamics: exact error dynamics, bounds under model mismatch, and the
operational-coordinate kinematics they rely on."""

import copy

import numpy as np
import pytest

from kr16_models import KR16
from kr16_models import control
from kr16_models.ikine_numeric import pose_error
from kr16_models.trajectory import ctraj, quintic

#: RK4 at these steps integrates the closed loops (omega = 20 rad/s) to ~1e-9 rad.
RK4_ATOL = 1e-7
OMEGA = 20.0
Q_START = np.radians([-30, -80, 100, 20, 50, -10])
Q_END = np.radians([40, -50, 70, -30, 70, 30])
PAYLOAD = (16.0, [0.0, 0.08, 0.12])


@pytest.fixture(scope="module")
def kr16():
    return KR16()


def frictionless(robot):
    other = copy.copy(robot)
    p = robot.parameters
    p[:, 11:] = 0.0
    other.parameters = p
    return other


def test_rpy_kinematics_match_the_analytic_jacobian(kr16, rng):
    q, qd = kr16.random_q(rng=rng), rng.normal(size=6)
    E, _, _ = control.rpy_rate_matrix(kr16.pose_rpy(q)[3:])
    B = np.eye(6)
    B[3:, 3:] = np.linalg.inv(E)
    np.testing.assert_allclose(B @ kr16.jacob0(q), kr16.jacob_analytic(q), atol=1e-12)
    h = 1e-6
    fd = (kr16.jacob_analytic(q + h * qd) - kr16.jacob_analytic(q - h * qd)) / (2 * h) @ qd
    np.testing.assert_allclose(control.jdot_qd_analytic(kr16, q, qd), fd, atol=1e-6)
    np.testing.assert_allclose(control.rpy_from_rotation(kr16.fkine(q)[:3, :3]), kr16.pose_rpy(q)[3:], atol=1e-12)



def test_rpy_from_rotation_at_pitch_90_degrees_is_pose_rpys(kr16):
    """At pitch = 90 degrees (a tool turned so that the pose is singular at q = 0, to rounding)
    rpy_from_rotation takes the kernels' branch: roll 0, and the same angles as pose_rpy."""
    robot = copy.deepcopy(kr16)
    robot.tool = np.eye(4)
    q = np.zeros(6)
    c, s = np.cos(0.3), np.sin(0.3)
    target = np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]]) @ np.array(
        [[0.0, 0.0, 1.0], [0.0, 1.0, 0.0], [-1.0, 0.0, 0.0]])  # Rz(0.3) Ry(pi/2)
    tool = np.eye(4)
    tool[:3, :3] = robot.fkine(q)[:3, :3].T @ target
    robot.tool = tool
    rpy = control.rpy_from_rotation(robot.fkine(q)[:3, :3])
    assert rpy[0] == 0.0
    np.testing.assert_allclose(rpy, robot.pose_rpy(q)[3:], atol=1e-9)
    np.testing.assert_allclose(rpy, [0.0, np.pi / 2, 0.3], atol=1e-7)

def test_line_reference_is_the_slerp_line_and_its_derivatives(kr16):
    T0, T1 = kr16.fkine(Q_START), kr16.fkine(Q_END)
    ref = control.LineReference(T0, T1, 2.0)
    for t in (0.0, 0.37, 1.0, 2.0, 2.5):
        d = ref(t)
        s = quintic(np.zeros(1), np.ones(1), 2.0, t)[0][0]
        np.testing.assert_allclose(d.T, ctraj(T0, T1, [s])[0], atol=1e-12)
    h = 1e-6
    a, b = ref(0.8 - h), ref(0.8 + h)
    np.testing.assert_allclose((b.T[:3, 3] - a.T[:3, 3]) / (2 * h), ref(0.8).twist[:3], atol=1e-6)
    omega = pose_error(b.T, a.T)[3:] / (2 * h)
    np.testing.assert_allclose(omega, ref(0.8).twist[3:], atol=1e-6)
    np.testing.assert_allclose((b.twist - a.twist) / (2 * h), ref(0.8).twist_dot, atol=1e-5)


def test_joint_laws_need_joint_values(kr16):
    line = control.LineReference(kr16.fkine(Q_START), kr16.fkine(Q_END), 1.0)
    with pytest.raises(ValueError, match="joint values"):
        control.ComputedTorque(kr16, line)


def test_damped_pinv_is_the_inverse_away_from_singularities(kr16):
    J = kr16.jacob0(Q_START)
    np.testing.assert_allclose(control.damped_pinv(J), np.linalg.inv(J), atol=1e-10)
    singular = kr16.jacob0(np.radians([0, -90, 90, 0, 0, 0]))
    J_sharp = control.damped_pinv(singular, epsilon=0.04, damping_max=0.04)
    assert np.linalg.norm(J_sharp, 2) <= 1 / (2 * 0.04) + 1e-9  # bounded at the singularity


def test_computed_torque_error_follows_the_designed_dynamics(kr16):
    """Exact model, initial error e0: e(t) = e0 (1 + w t) exp(-w t), critically damped."""
    ref = control.JointReference(kr16, Q_START, Q_END, 1.0)
    e0 = np.radians([2, -1, 1.5, -3, 2, 1])
    t = np.arange(0.0, 0.6 + 1e-9, 0.002)
    run = control.track(kr16, control.ComputedTorque(kr16, ref, OMEGA), ref, t, Q_START - e0)
    expected = e0 * ((1 + OMEGA * t) * np.exp(-OMEGA * t))[:, None]
    np.testing.assert_allclose(run.joint_error, expected, atol=RK4_ATOL)


def test_computed_torque_error_bound_under_payload_mismatch(kr16):
    """e'' + Kd e' + Kp e = -eta with eta = plant qdd - v, so |e_i| <= sup|eta_i| / omega^2."""
    ref = control.JointReference(kr16, Q_START, Q_END, 1.0)
    law = control.ComputedTorque(kr16, ref, OMEGA)
    plant = kr16.with_payload(*PAYLOAD)
    t = np.arange(0.0, 1.3 + 1e-9, 0.002)
    run = control.track(plant, law, ref, t, Q_START)
    eta = run.qdd - np.array([law.command(time, q, qd) for time, q, qd in zip(t, run.q, run.qd)])
    bound = np.maximum.accumulate(np.abs(eta), axis=0) / OMEGA**2
    assert np.all(np.abs(run.joint_error) <= bound * (1 + 1e-3) + 1e-9)
    assert np.max(np.abs(run.joint_error)) > 1e-3  # the payload is felt


def test_pd_gravity_regulation_and_its_payload_offset(kr16):
    """Setpoint: converges to it; with an unmodelled payload, to Kp e = Q_plant - Q_model."""
    model = frictionless(kr16)
    ref = control.JointReference(model, Q_END, Q_END, 1.0)
    law = control.PDGravity(model, ref, OMEGA)
    t = np.arange(0.0, 2.0 + 1e-9, 0.004)
    exact = control.track(model, law, ref, t, Q_START)
    assert np.max(np.abs(exact.joint_error[-1])) < 1e-4
    plant = frictionless(kr16).with_payload(*PAYLOAD)
    loaded = control.track(plant, law, ref, t, Q_START)
    q = loaded.q[-1]
    offset = (plant.gravload(q) - model.gravload(q)) / law.kp
    np.testing.assert_allclose(loaded.joint_error[-1], offset, atol=2e-4)
    assert np.max(np.abs(offset)) > 0.01  # about a degree: why computed torque needs the load data


def test_operational_space_converges_in_operational_coordinates(kr16):
    ref = control.LineReference(kr16.fkine(Q_START), kr16.fkine(Q_END), 1.0)
    t = np.arange(0.0, 1.5 + 1e-9, 0.004)
    offset = np.radians([1, -1, 1, 2, -2, 2])
    run = control.track(kr16, control.OperationalSpace(kr16, ref, OMEGA), ref, t, Q_START + offset)
    assert run.position_error[0] > 0.01
    assert run.position_error[-1] < 1e-6 and run.orientation_error[-1] < 1e-6


def test_resolved_rate_follows_the_line_and_settles(kr16):
    ref = control.LineReference(kr16.fkine(Q_START), kr16.fkine(Q_END), 1.0)
    t = np.arange(0.0, 1.8 + 1e-9, 0.004)
    run = control.track(kr16, control.ResolvedRate(kr16, ref), ref, t, Q_START)
    assert run.position_error.max() < 0.05  # lags while moving (no acceleration feedforward)
    assert run.position_error[-1] < 1e-4 and run.orientation_error[-1] < 1e-3


def test_payload_mismatch_separates_the_laws(kr16):
    """With the same stiffness, the model-based law tracks better than PD + gravity."""
    ref = control.JointReference(kr16, Q_START, Q_END, 1.0)
    plant = kr16.with_payload(*PAYLOAD)
    t = np.arange(0.0, 1.2 + 1e-9, 0.004)
    ctc = control.track(plant, control.ComputedTorque(kr16, ref, OMEGA), ref, t, Q_START)
    pdg = control.track(plant, control.PDGravity(kr16, ref, OMEGA), ref, t, Q_START)
    assert ctc.position_error.max() < pdg.position_error.max()
    summary = ctc.summary()
    assert summary["law"] == "ComputedTorque" and summary["max position error (mm)"] > 1.0
