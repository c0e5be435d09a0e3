"""Kernels specialised on the description's parameters and gravity (``<model>_nominal``).

They must equal the general kernels at those values, and the robot must fall back to the
general kernels as soon as its parameters, base (so gravity in frame 0) or gravity change.
"""

import json

import numpy as np
import pytest

from conftest import random_rigid
from kr16_models import Robot
from kr16_models.reference import dynamics as ref

#: Specialised against general kernel: relative to max(1, |general|). The two differ only by
#: the order in which constants were folded.
SPECIALISED_RTOL = 1e-12
#: The models whose kernels take the dynamic parameters.
DYNAMICS = {"inertia", "coriolis", "gravload", "friction", "rne", "accel", "energy"}
STATES = 2000


def states(robot, rng, count=STATES):
    q = robot.random_q(count, rng)
    qd = rng.uniform(-1, 1, q.shape) * robot.qd_max
    qdd = rng.uniform(-1, 1, q.shape) * robot.qdd_max
    return q, qd, qdd


def test_the_kr16_has_specialised_kernels():
    assert {"fkine", "jacob0", "ikine", "inertia", "coriolis", "gravload", "accel"} <= \
        set(Robot("kr16").specialised)


def test_specialised_kernels_equal_the_general_ones(robot, rng):
    """Every ``<model>_nominal`` against ``<model>`` given the description's constants, on
    random states (inputs matched by name from the kernels' layout)."""
    kernels = robot._kernels
    layout = json.loads(kernels.KERNELS)
    q, qd, qdd = states(robot, rng)
    values = {"q": q, "qd": qd, "qdd": qdd, "tau": rng.normal(size=q.shape) * 100,
              "f_ext": rng.normal(size=(len(q), 6)) * [100, 100, 100, 10, 10, 10],
              "T": robot.fkine(q).reshape(-1, 16), "q_ref": robot.random_q(len(q), rng),
              "parameters": robot.parameters.ravel(),
              "gravity": robot.base[:3, :3].T @ robot.gravity,
              "base": robot.base, "tool": robot.tool}
    names = [name for name in layout if name.endswith("_nominal")]
    assert sorted(robot.specialised) == sorted(name[:-len("_nominal")] for name in names)
    for name in names:
        general = name[:-len("_nominal")]
        expected = getattr(kernels, general)(*(values[a["name"]] for a in layout[general]["inputs"]))
        actual = getattr(kernels, name)(*(values[a["name"]] for a in layout[name]["inputs"]))
        expected = expected if isinstance(expected, tuple) else (expected,)
        actual = actual if isinstance(actual, tuple) else (actual,)
        for output, e, a in zip(layout[general]["outputs"], expected, actual):
            assert a.shape == e.shape
            if general == "ikine" and output["name"] == "solutions":
                # Branches that are not valid hold no solution; the rest agree (in (-pi, pi],
                # so compare angles modulo 2 pi: a value near +-pi may come out on either side).
                valid = expected[1].astype(bool)
                e, a = e[valid], a[valid]
                a = e + np.angle(np.exp(1j * (a - e)))
            error = np.max(np.abs(a - e)) / max(1.0, np.max(np.abs(e)))
            assert error <= SPECIALISED_RTOL, \
                f"{robot.name} {name} {output['name']}: relative error {error:.2e}"


def compiled_in(robot) -> dict:
    """{model: the constants its specialised kernel compiled in}, from the kernels' layout."""
    layout = json.loads(robot._kernels.KERNELS)
    return {name[:-len("_nominal")]:
            {a["name"] for a in layout[name[:-len("_nominal")]]["inputs"]}
            - {a["name"] for a in layout[name]["inputs"]}
            for name in layout if name.endswith("_nominal")}


def test_changed_constants_use_the_general_kernels(rng):
    robot = Robot("kr16")
    constants = compiled_in(robot)
    nominal = set(robot.specialised)
    assert nominal == set(constants)

    def without(*changed):
        return {model for model in nominal if not constants[model] & set(changed)}

    P = robot.parameters
    heavier = P.copy()
    heavier[2, :10] *= 1.3
    robot.parameters = heavier
    assert set(robot.specialised) == without("parameters")
    assert {"fkine", "jacob0", "ikine", "regressor"} <= without("parameters")
    robot.parameters = P
    assert set(robot.specialised) == nominal
    assert set(robot.with_payload(5.0, [0, 0, 0.1]).specialised) == without("parameters")
    assert set(robot.specialised) == nominal  # the copy changed, not the robot
    robot.tool = random_rigid(rng)
    assert set(robot.specialised) == without("tool")
    assert {"inertia", "coriolis", "gravload"} <= without("tool")
    assert not {"fkine", "jacob0", "jacobe", "ikine", "accel"} & without("tool")
    robot.tool = np.eye(4)
    assert set(robot.specialised) == nominal
    robot.base = random_rigid(rng)  # moves gravity in frame 0 too
    assert set(robot.specialised) == without("base", "gravity")
    robot.base = np.eye(4)
    assert set(robot.specialised) == nominal
    robot.gravity = [0, 0, -9.80665]
    assert set(robot.specialised) == without("gravity")
    assert not {"gravload", "accel", "energy"} & without("gravity")


def test_kinematics_and_ikine_follow_a_changed_tool(rng):
    """With a tool set, the general kernels (and the general IK) give the tool's pose."""
    robot, plain = Robot("kr16"), Robot("kr16")
    tool = random_rigid(rng)
    robot.tool = tool
    q = robot.random_q(200, rng)
    np.testing.assert_allclose(robot.fkine(q), plain.fkine(q) @ tool, rtol=0, atol=1e-12)
    solution = robot.ikine(robot.fkine(q), q)
    assert solution.success.all()
    np.testing.assert_allclose(robot.fkine(solution.q), robot.fkine(q), rtol=0, atol=1e-10)
    robot.tool = np.eye(4)
    np.testing.assert_array_equal(robot.fkine(q), plain.fkine(q))


def test_general_kernels_with_other_parameters_match_the_reference(robot, rng):
    """The path taken once the parameters and the base differ from the description's."""
    P = robot.parameters
    P[:, :10] *= rng.uniform(0.7, 1.4, (robot.n, 1))  # per link: stays physically consistent
    P[:, 10:] *= rng.uniform(0.5, 2.0, (robot.n, 4))  # Ia, Fc_pos, Fc_neg, Fv apart
    robot.parameters = P
    robot.base = random_rigid(rng)
    assert not DYNAMICS & set(robot.specialised)
    # The reference takes gravity in the world frame of the description's base.
    g = robot.model.base[:3, :3] @ (robot.base[:3, :3].T @ robot.gravity)
    q, qd, qdd = states(robot, rng, 100)
    M, Q, tau = robot.inertia(q), robot.gravload(q), robot.rne(q, qd, qdd)
    Cqd = np.einsum("kij,kj->ki", robot.coriolis(q, qd), qd)
    qdd_back = robot.accel(q, qd, tau)
    for k in range(len(q)):
        for actual, expected in (
                (M[k], ref.inertia(robot.model, q[k], P)),
                (Q[k], ref.gravload(robot.model, q[k], P, g)),
                (Cqd[k], ref.coriolis_qd(robot.model, q[k], qd[k], P)),
                (tau[k], ref.rne(robot.model, q[k], qd[k], qdd[k], P, g))):
            scale = max(1.0, np.max(np.abs(expected)))
            assert np.max(np.abs(actual - expected)) / scale <= 1e-10
    np.testing.assert_allclose(qdd_back, qdd, rtol=0, atol=1e-8 * np.max(np.abs(qdd)))


@pytest.mark.parametrize("name", ["kr16", "kr16_arc_hw"])
def test_specialised_and_general_robot_agree_through_the_api(name, rng):
    nominal, general = Robot(name), Robot(name)
    general.parameters = general.parameters * (1 + 1e-15)  # a few ulps off: general kernels
    assert not DYNAMICS & set(general.specialised)
    q, qd, qdd = states(nominal, rng, 200)
    for method, args in (("inertia", (q,)), ("gravload", (q,)), ("coriolis", (q, qd)),
                         ("rne", (q, qd, qdd)), ("accel", (q, qd, qdd * 100))):
        expected = getattr(nominal, method)(*args)
        np.testing.assert_allclose(getattr(general, method)(*args), expected, rtol=0,
                                   atol=1e-11 * max(1.0, np.max(np.abs(expected))))
    general.parameters = nominal.parameters  # back: equal, so specialised again
    assert general.specialised == nominal.specialised
    np.testing.assert_array_equal(general.inertia(q), nominal.inertia(q))
    np.testing.assert_array_equal(general.rne(q, qd, qdd), nominal.rne(q, qd, qdd))


def test_verify_checks_the_specialised_and_the_general_kernels(capsys):
    from kr16_models.verify import verify, with_other_constants

    assert verify(["kr16"], states=20) == 0
    out = capsys.readouterr().out
    assert "the description's constants" in out and "specialised kernels: accel" in out
    assert "another base, tool and parameters" in out and "specialised kernels: none" in out
    assert out.count("max absolute error") == 2 * 5 and "EXCEEDED" not in out
    robot, model = with_other_constants(Robot("kr16"))
    assert robot.specialised == ()
    np.testing.assert_array_equal(model.tool, robot.tool)
    np.testing.assert_array_equal(model.parameters, robot.parameters)
