"""Compiled dynamic kernels against the numpy reference, Pinocchio, and the model's properties."""

import json

import numpy as np
import pytest

from conftest import FD_STEP
from kr16_models import PARAMETER_NAMES, Robot
from kr16_models.model import PARAMETERS_PER_LINK
from kr16_models.reference import dynamics as ref
from kr16_models.simulation import simulate

#: Compiled dynamics against the reference: relative to max(1, |expected|).
DYNAMICS_RTOL = 1e-10
#: States per robot for the reference comparisons (the reference is plain numpy).
DYNAMIC_STATES = 1000


def assert_relative(actual, expected, rtol=DYNAMICS_RTOL, what=""):
    scale = max(1.0, float(np.max(np.abs(expected))))
    error = float(np.max(np.abs(np.asarray(actual) - expected))) / scale
    assert error <= rtol, f"{what}: relative error {error:.3e} > {rtol:.1e}"


def states(robot, rng, count=DYNAMIC_STATES):
    q = robot.random_q(count, rng)
    qd = rng.uniform(-1, 1, q.shape) * robot.qd_max
    qdd = rng.uniform(-1, 1, q.shape) * robot.qdd_max
    return q, qd, qdd


#: Columns of the Coulomb friction magnitudes, and the first of the friction columns.
FC_POS, FC_NEG = PARAMETER_NAMES.index("Fc_pos"), PARAMETER_NAMES.index("Fc_neg")


def asymmetric_friction(robot, rng):
    """The robot's parameters with Coulomb friction that differs by direction on every joint
    (Fc_pos from 0.3 to 1.5 times the shipped value, Fc_neg independently so)."""
    p = robot.parameters
    shipped = np.maximum(p[:, FC_POS], 1.0)
    p[:, FC_POS] = shipped * rng.uniform(0.3, 1.5, robot.n)
    p[:, FC_NEG] = shipped * rng.uniform(0.3, 1.5, robot.n)
    assert np.all(np.abs(p[:, FC_POS] - p[:, FC_NEG]) > 1e-3 * shipped)
    return p


def velocities_of_both_signs_and_zero(robot, rng, count=300):
    """Rates uniform in +-qd_max, with a third of the entries exactly zero (a joint at rest)."""
    qd = rng.uniform(-1, 1, (count, robot.n)) * robot.qd_max
    qd[rng.random(qd.shape) < 1 / 3] = 0.0
    qd[0] = 0.0  # the whole arm at rest
    return qd


def test_inertia_gravity_and_rne_match_reference(robot, rng):
    q, qd, qdd = states(robot, rng)
    f_ext = rng.normal(size=(len(q), 6)) * [100, 100, 100, 10, 10, 10]
    M, Q = robot.inertia(q), robot.gravload(q)
    tau = robot.rne(q, qd, qdd, f_ext)
    Cqd = np.einsum("kij,kj->ki", robot.coriolis(q, qd), qd)
    for k in range(len(q)):
        assert_relative(M[k], ref.inertia(robot.model, q[k]), what="M")
        assert_relative(Q[k], ref.gravload(robot.model, q[k]), what="Q")
        assert_relative(Cqd[k], ref.coriolis_qd(robot.model, q[k], qd[k]), what="C qd")
        assert_relative(tau[k], ref.rne(robot.model, q[k], qd[k], qdd[k], f_ext=f_ext[k]),
                        what="rne")


@pytest.mark.parametrize("model", ["rne", "accel"])
def test_a_call_without_a_wrench_runs_the_kernel_derived_without_one(robot, rng, model):
    """f_ext left out: rne and accel run the kernels derived at f_ext = 0 (rne_no_wrench,
    accel_no_wrench, which read neither base nor tool), specialised while the robot keeps its
    constants and general once they change. Their results are those with a zero wrench
    passed, and the reference's; one state gives the row of the batch, bit for bit."""
    q, qd, qdd = states(robot, rng, 200)
    x = qdd if model == "rne" else robot.rne(q, qd, qdd)  # accelerations, or torques
    changed = Robot(robot.name)
    changed.parameters = changed.parameters * rng.uniform(0.9, 1.1, (robot.n, 1))  # per link
    changed.tool = changed.tool @ np.array([[0, -1, 0, 0.01], [1, 0, 0, 0.02], [0, 0, 1, 0.03],
                                            [0, 0, 0, 1.0]])
    layout = json.loads(robot._kernels.KERNELS)
    kernels = robot._kernels
    assert f"{model}_no_wrench" in layout
    reference = ref.rne if model == "rne" else ref.accel
    for arm in (robot, changed):
        if model in arm.specialised and f"{model}_no_wrench_nominal" in layout:
            expected = getattr(kernels, f"{model}_no_wrench_nominal")(q, qd, x)
        elif model in arm.specialised:  # no shorter kernel was emitted: zeros passed
            expected = getattr(kernels, f"{model}_nominal")(q, qd, x, np.zeros((len(q), 6)))
        else:
            expected = getattr(kernels, f"{model}_no_wrench")(q, qd, x, arm.parameters.ravel(),
                                                              arm._gravity0)
        result = getattr(arm, model)(q, qd, x)
        assert np.array_equal(result, expected)
        assert_relative(result, getattr(arm, model)(q, qd, x, np.zeros((len(q), 6))),
                        rtol=1e-12, what=f"{model} without f_ext against f_ext = 0")
        for k in range(0, len(q), 25):
            assert np.array_equal(getattr(arm, model)(q[k], qd[k], x[k]), result[k])
            assert_relative(result[k], reference(arm.model, q[k], qd[k], x[k],
                                                 parameters=arm.parameters), what=model)
    assert model not in changed.specialised


@pytest.mark.parametrize("model", ["rne", "accel"])
def test_a_module_level_call_without_a_wrench_checks_base_and_tool(robot, rng, model):
    """Module level, the general rne and accel called with f_ext None run the no-wrench
    kernel, which reads neither base nor tool: both are checked all the same (an error naming
    the one at fault), and the result, written into ``out``, is the no-wrench kernel's."""
    q, qd, qdd = states(robot, rng, 1)
    q, qd, qdd = q[0], qd[0], qdd[0]
    x = qdd if model == "rne" else robot.rne(q, qd, qdd)
    kernels = robot._kernels
    function = getattr(kernels, model)
    shared = (robot.parameters.ravel(), robot._gravity0)
    expected = getattr(kernels, f"{model}_no_wrench")(q, qd, x, *shared)
    out = np.full(robot.n, np.nan)
    assert function(q, qd, x, None, *shared, robot._base, robot._tool, out=out) is out
    assert np.array_equal(out, expected)
    with pytest.raises(ValueError, match=r"^base: expected 16 numbers, got shape \(3, 3\)"):
        function(q, qd, x, None, *shared, np.eye(3), robot._tool)
    not_finite = robot._tool.copy()
    not_finite[0, 2] = np.nan
    with pytest.raises(ValueError, match="^tool: expected finite numbers"):
        function(q, qd, x, None, *shared, robot._base, not_finite)


def test_accel_matches_reference_and_inverts_rne(robot, rng):
    q, qd, qdd = states(robot, rng)
    tau = robot.rne(q, qd, qdd)
    qdd_back = robot.accel(q, qd, tau)
    assert_relative(qdd_back, qdd, rtol=1e-9, what="accel(rne(qdd))")
    for k in range(0, len(q), 10):
        assert_relative(qdd_back[k], ref.accel(robot.model, q[k], qd[k], tau[k]), rtol=1e-9,
                        what="accel")


def test_coriolis_matrix_matches_christoffel_reference(robot, rng):
    q, qd, _ = states(robot, rng, 30)
    C = robot.coriolis(q, qd)
    for k in range(len(q)):
        # The reference builds the Christoffel symbols from finite differences of M.
        assert_relative(C[k], ref.coriolis_matrix(robot.model, q[k], qd[k]), rtol=1e-7, what="C")


def test_inertia_is_symmetric_positive_definite(robot, rng):
    M = robot.inertia(robot.random_q(2000, rng))
    np.testing.assert_array_equal(M, np.transpose(M, (0, 2, 1)))
    assert np.all(np.linalg.eigvalsh(M)[:, 0] > 0)


def test_mdot_minus_2c_is_skew_symmetric(robot, rng):
    q, qd, _ = states(robot, rng, 200)
    h = FD_STEP
    Mdot = (robot.inertia(q + h * qd) - robot.inertia(q - h * qd)) / (2 * h)
    N = Mdot - 2 * robot.coriolis(q, qd)
    x = rng.normal(size=q.shape)
    quadratic = np.einsum("ki,kij,kj->k", x, N, x)
    scale = np.abs(np.einsum("ki,kij,kj->k", x, Mdot, x)).max()
    assert np.abs(quadratic).max() <= 1e-6 * scale
    # and Mdot = C + C^T, which is the same statement for every x
    C = robot.coriolis(q, qd)
    assert_relative(Mdot, C + np.transpose(C, (0, 2, 1)), rtol=1e-6, what="Mdot = C + C^T")


def test_rne_decomposes_into_the_lagrange_terms(robot, rng):
    """C qd = rne(q, qd, 0) - Q - friction;  Q = rne(q, 0, 0);  rne = M qdd + C qd + Q + F."""
    q, qd, qdd = states(robot, rng)
    zero = np.zeros_like(q)
    Q, F = robot.gravload(q), robot.friction_torque(qd)
    Cqd = np.einsum("kij,kj->ki", robot.coriolis(q, qd), qd)
    assert_relative(robot.rne(q, zero, zero), Q, what="Q = rne(q, 0, 0)")
    assert_relative(robot.rne(q, qd, zero) - Q - F, Cqd, what="C qd")
    lagrange = np.einsum("kij,kj->ki", robot.inertia(q), qdd) + Cqd + Q + F
    assert_relative(robot.rne(q, qd, qdd), lagrange, what="rne = Lagrange")


def test_external_wrench_enters_through_the_jacobian(robot, rng):
    q, qd, qdd = states(robot, rng, 200)
    f = rng.normal(size=(len(q), 6)) * 50
    J = robot.jacob0(q)
    expected = robot.rne(q, qd, qdd) - np.einsum("kji,kj->ki", J, f)
    assert_relative(robot.rne(q, qd, qdd, f), expected, what="rne with f_ext")


def test_regressor_is_linear_in_the_parameters(robot, rng):
    q, qd, qdd = states(robot, rng, 500)
    Y = robot.regressor(q, qd, qdd)
    assert Y.shape == (len(q), robot.n, PARAMETERS_PER_LINK * robot.n)
    assert_relative(Y @ robot.parameters.ravel(), robot.rne(q, qd, qdd), what="Y pi")
    # and with another parameter set: the regressor does not depend on the parameters
    other = robot.parameters
    other[:, 9] *= 1.5
    other[:, :9] *= 1.5
    robot.parameters = other
    assert_relative(Y @ other.ravel(), robot.rne(q, qd, qdd), what="Y pi'")


def test_regressor_with_friction_that_differs_by_direction(robot, rng):
    """Y pi = rne with Fc_pos != Fc_neg, on rates of both signs and zero (the H(qd) and
    -H(-qd) columns), and each Coulomb column is the switch of its own direction only."""
    robot.parameters = asymmetric_friction(robot, rng)
    q, _, qdd = states(robot, rng, 300)
    qd = velocities_of_both_signs_and_zero(robot, rng, 300)
    Y = robot.regressor(q, qd, qdd)
    assert_relative(Y @ robot.parameters.ravel(), robot.rne(q, qd, qdd), what="Y pi")
    for j in range(robot.n):
        positive = Y[:, :, PARAMETERS_PER_LINK * j + FC_POS]
        negative = Y[:, :, PARAMETERS_PER_LINK * j + FC_NEG]
        expected = np.zeros_like(positive)
        expected[:, j] = qd[:, j] > 0
        np.testing.assert_array_equal(positive, expected)
        expected[:, j] = -(qd[:, j] < 0).astype(float)
        np.testing.assert_array_equal(negative, expected)


def test_friction_torque(robot, rng):
    """Fc_pos H(qd) - Fc_neg H(-qd) + Fv qd, the kernel against the reference (with the shipped
    parameters and with Coulomb friction that differs by direction), exact at rest."""
    qd = velocities_of_both_signs_and_zero(robot, rng)
    for p in (robot.parameters, asymmetric_friction(robot, rng)):
        robot.parameters = p
        F = robot.friction_torque(qd)
        for k in range(len(qd)):
            np.testing.assert_allclose(F[k], ref.friction_torque(robot.model, qd[k], p),
                                       rtol=1e-15, atol=0)
        np.testing.assert_array_equal(F[qd == 0], 0.0)
        # The Coulomb part alone: +Fc_pos moving in the positive direction, -Fc_neg in the other.
        coulomb = F - p[:, PARAMETER_NAMES.index("Fv")] * qd
        up, down = qd > 0, qd < 0
        np.testing.assert_allclose(coulomb[up], np.broadcast_to(p[:, FC_POS], qd.shape)[up],
                                   rtol=1e-12, atol=1e-12)
        np.testing.assert_allclose(coulomb[down], -np.broadcast_to(p[:, FC_NEG], qd.shape)[down],
                                   rtol=1e-12, atol=1e-12)


def test_equal_directions_are_sign_friction(robot, rng):
    """Fc_pos = Fc_neg = Fc gives Fc sign(qd) + Fv qd (the single-Fc model)."""
    p = robot.parameters
    p[:, FC_NEG] = p[:, FC_POS]
    robot.parameters = p
    qd = velocities_of_both_signs_and_zero(robot, rng)
    expected = p[:, FC_POS] * np.sign(qd) + p[:, PARAMETER_NAMES.index("Fv")] * qd
    np.testing.assert_allclose(robot.friction_torque(qd), expected, rtol=1e-15, atol=0)


def test_friction_has_no_roboticstoolbox_name(robot):
    """``friction`` in roboticstoolbox is the opposite sign: the name is not offered at all,
    so code written for it fails instead of getting the negative silently."""
    assert not hasattr(robot, "friction")
    with pytest.raises(AttributeError):
        robot.friction(np.zeros(robot.n))


@pytest.mark.parametrize("name", ["kr16", "kr16_arc_hw"])
def test_released_from_zero_pose_conserves_energy(name):
    """The study's case: released at rest from the zero pose, zero torques, no friction."""
    robot = Robot(name)
    p = robot.parameters
    p[:, FC_POS:] = 0.0  # Fc_pos, Fc_neg, Fv
    robot.parameters = p
    t = np.linspace(0.0, 1.0, 2001)
    motion = simulate(robot, np.zeros(6), np.zeros(6), t)
    E = robot.energy(motion.q, motion.qd).sum(axis=1)
    drop = np.ptp(robot.energy(motion.q, motion.qd)[:, 1])
    assert drop > 100.0  # it really fell
    assert np.abs(E - E[0]).max() <= 1e-6 * drop
    assert motion.q[-1, 1] > 0.5  # A2 swings down (positive A2 lowers the arm)


def test_energy_balance_under_torques(robot, rng):
    """dE/dt = qd^T (tau - friction) along a simulated motion driven by a torque signal.

    Viscous friction stays; Coulomb friction is switched off because its jump at qd = 0 makes
    the differential equation discontinuous, and a fixed-step integrator then loses the order
    the comparison relies on.
    """
    p = robot.parameters
    p[:, [FC_POS, FC_NEG]] = 0.0
    robot.parameters = p
    t = np.linspace(0.0, 0.5, 1001)
    # 5 N m on each joint, at most 30 rad/s^2 on a joint's own inertia (a light wrist, the
    # UR5's 2e-4 kg m^2, would otherwise spin at thousands of rad/s, past what the fixed step
    # resolves); the heavy arms (M_jj >= 0.17 kg m^2) get the full 5 N m.
    zero = np.zeros(robot.n)
    amplitude = (0.3 * np.abs(robot.gravload(zero))
                 + np.minimum(5.0, 30.0 * np.diag(robot.inertia(zero))))

    def torque(time, q, qd):
        return amplitude * np.sin(2 * np.pi * 3 * time + np.arange(robot.n))

    q0 = robot.random_q(rng=rng) * 0.5
    motion = simulate(robot, q0, np.zeros(robot.n), t, torque)
    E = robot.energy(motion.q, motion.qd).sum(axis=1)
    power = np.einsum("ki,ki->k", motion.qd, motion.tau - robot.friction_torque(motion.qd))
    dE = np.gradient(E, t)
    assert np.abs(dE - power)[5:-5].max() <= 1e-4 * np.abs(power).max()


def test_pinocchio_agrees():
    import pinocchio as pin  # a test dependency: CI installs it

    from kr16_models.interop.pinocchio import build_pinocchio_model

    rng = np.random.default_rng(3)
    for name in ("kr16", "kr16_mdh", "kr16_arc_hw"):
        robot = Robot(name)
        model = build_pinocchio_model(robot.model)
        data = model.createData()
        q, qd, qdd = states(robot, rng, 100)
        for k in range(len(q)):
            friction = robot.friction_torque(qd[k])
            assert_relative(robot.rne(q[k], qd[k], qdd[k]) - friction,
                            pin.rnea(model, data, q[k], qd[k], qdd[k]), what="rnea")
            M = pin.crba(model, data, q[k])
            M = np.triu(M) + np.triu(M, 1).T
            assert_relative(robot.inertia(q[k]), M, what="crba")
            assert_relative(robot.coriolis(q[k], qd[k]),
                            pin.computeCoriolisMatrix(model, data, q[k], qd[k]), what="C")
            assert_relative(robot.gravload(q[k]),
                            pin.computeGeneralizedGravity(model, data, q[k]), what="gravity")
            tau = robot.rne(q[k], qd[k], qdd[k])
            assert_relative(robot.accel(q[k], qd[k], tau),
                            pin.aba(model, data, q[k], qd[k], tau - friction), rtol=1e-9,
                            what="aba")
