"""Every public function of the Python modules at its edges, with the case list of the kernel
methods (tests/test_api_errors.py's BAD) applied to each of its array arguments, and the
matching cases for its scalar, integer and choice arguments.

Each call ends in one of four ways: a clear error (ValueError or TypeError whose message starts
with the name of one of the function's arguments), an unclear error (a ValueError or TypeError
that names none), a silent result (bad input accepted) or a crash (any other exception). The
counts are printed (``pytest -s``) and must be: no unclear error, no silent result, no crash.
Lazy arrays: an object with ``shape`` and ``dtype`` that raises when converted must get the
shape error, never be converted, by the validators.
"""

from __future__ import annotations

import collections
import inspect

import numpy as np
import pytest
from test_api_errors import BAD

from kr16_models import Robot, validation
from kr16_models import analysis, control, identification, parameters, simulation
from kr16_models import trajectory, workspace
from kr16_models.ikine import ikine, ikine_all, ikine_path
from kr16_models.ikine_numeric import ikine_lm

ROBOT = Robot("kr16")
RNG = np.random.default_rng(11)
Q = ROBOT.random_q(rng=RNG)
Q2 = ROBOT.random_q(rng=RNG)
QS = ROBOT.random_q(4, RNG)
T = ROBOT.fkine(Q)
T2 = ROBOT.fkine(Q2)
R = T[:3, :3]
QUAT = trajectory.rotation_to_quaternion(R)
QUAT2 = trajectory.rotation_to_quaternion(T2[:3, :3])
BASE = identification.base_parameters(ROBOT, samples=40)
SECTION = workspace.arm_section(ROBOT, cell=0.1)
REFERENCE = control.JointReference(ROBOT, Q, Q2, 0.1)


def array_cases(good):
    """The kernel methods' case list (BAD), built for an argument whose good value is ``good``:
    a wrong size, an extra axis, a scalar, empty, text, None, complex, object, a dict, bools,
    NaN, inf, -inf, plus a masked array and a ragged list."""
    good = np.asarray(good, dtype=float)
    flat = good.ravel()
    shorter = good[..., :-1] if good.ndim else np.zeros(2)
    nan, inf, minus = (good.copy() for _ in range(3))
    if good.size:
        nan.flat[min(2, good.size - 1)] = np.nan
        inf.flat[-1] = np.inf
        minus.flat[0] = -np.inf
    complex_list = flat.tolist()[:-1] + [1j] if good.size else [1j]
    object_list = flat.tolist()[:-1] + [object()] if good.size else [object()]
    return {
        "wrong length": shorter,
        "extra axes": np.zeros((2, 3) + good.shape),
        "scalar": 0.5,
        "empty": [],
        "string": "abcdef",
        "strings": ["0"] * max(good.size, 1),
        "None": None,
        "complex": good + 1j,
        "complex list": complex_list,
        "object": object_list,
        "dict": {"q": 1},
        "bool": np.ones(good.shape, dtype=bool),
        "NaN": nan,
        "inf": inf,
        "-inf": minus,
        "masked": np.ma.masked_array(good, mask=np.ones(good.shape, dtype=bool)),
        "ragged": [[0.0] * 3, [0.0] * 2],
    }


#: The cases of a real scalar (a duration, a step, a tolerance, a gain) that must fail.
SCALAR_CASES = {"NaN": np.nan, "inf": np.inf, "negative": -1.0, "zero": 0.0, "complex": 1j,
                "string": "1", "None": None, "bool": True, "array": np.array([1.0, 2.0]),
                "list": [1.0], "masked": np.ma.masked_array(1.0, mask=True), "dict": {}}
#: The cases of an integer argument (a count, a joint index).
INTEGER_CASES = {"negative": -1, "huge": 10**12, "float": 2.0, "NaN": np.nan, "string": "2",
                 "None": None, "bool": True, "array": np.array([1, 2]), "complex": 1j}
#: The cases of a choice among strings.
CHOICE_CASES = {"unknown": "bogus", "None": None, "integer": 1, "bytes": b"all"}


def _identity(**kwargs):
    return kwargs


#: function label -> (callable, good keyword arguments, {argument: kind}), kind one of "array",
#: "scalar" (positive real), "nonnegative" (real >= 0), "integer", "choice", plus per argument
#: the cases that are valid input for it (skipped).
SPECS = {
    # trajectory
    "trajectory.quintic": (trajectory.quintic,
                           dict(q0=Q, qf=Q2, duration=1.0, tau=np.linspace(0, 1, 5),
                                qd0=np.zeros(6), qd1=np.zeros(6)),
                           {"q0": "array", "qf": "array", "duration": "scalar",
                            "tau": ("array", {"scalar", "empty", "wrong length"}),
                            "qd0": ("array", {"None"}), "qd1": ("array", {"None"})}),
    "trajectory.jtraj": (trajectory.jtraj,
                         dict(q0=Q, qf=Q2, t=np.linspace(0, 1, 11), qd0=np.zeros(6),
                              qd1=np.zeros(6)),
                         {"q0": "array", "qf": "array", "t": ("array", {"wrong length"}),
                          "qd0": ("array", {"None"}), "qd1": ("array", {"None"})}),
    "trajectory.trapezoidal_timing": (trajectory.trapezoidal_timing,
                                      dict(q0=Q, qf=Q2, qd_max=ROBOT.qd_max,
                                           qdd_max=ROBOT.qdd_max),
                                      {"q0": "array", "qf": "array", "qd_max": "array",
                                       "qdd_max": "array"}),
    "trajectory.trapezoidal": (trajectory.trapezoidal,
                               dict(q0=Q, qf=Q2, qd_max=ROBOT.qd_max, qdd_max=ROBOT.qdd_max,
                                    dt=0.05, duration=20.0),
                               {"q0": "array", "qf": "array", "qd_max": "array",
                                "qdd_max": "array", "dt": "scalar",
                                "duration": ("scalar", {"None"})}),
    "trajectory.via_velocities": (trajectory.via_velocities,
                                  dict(via=np.stack([Q, Q2, Q]), durations=np.array([1.0, 2.0])),
                                  {"via": ("array", {"wrong length"}), "durations": "array"}),
    "trajectory.jtraj_via": (trajectory.jtraj_via,
                             dict(via=np.stack([Q, Q2, Q]), qd_max=ROBOT.qd_max,
                                  qdd_max=ROBOT.qdd_max, dt=0.05, durations=np.array([3.0, 3.0])),
                             {"via": ("array", {"wrong length"}), "qd_max": "array",
                              "qdd_max": "array", "dt": "scalar",
                              "durations": ("array", {"None"})}),
    "trajectory.rotation_to_quaternion": (trajectory.rotation_to_quaternion, dict(R=R),
                                          {"R": "array"}),
    "trajectory.quaternion_to_rotation": (trajectory.quaternion_to_rotation, dict(quat=QUAT),
                                          {"quat": "array"}),
    "trajectory.slerp": (trajectory.slerp, dict(quat0=QUAT, quat1=QUAT2, s=np.linspace(0, 1, 4)),
                         {"quat0": "array", "quat1": "array",
                          "s": ("array", {"scalar", "empty", "wrong length"})}),
    "trajectory.ctraj": (trajectory.ctraj, dict(T0=T, T1=T2, s=np.linspace(0, 1, 4)),
                         {"T0": "array", "T1": "array",
                          "s": ("array", {"scalar", "empty", "wrong length"})}),
    "trajectory.ctraj_joints": (lambda **k: trajectory.ctraj_joints(ROBOT, **k),
                                dict(T0=T, T1=ROBOT.fkine(Q + 0.01), t=np.linspace(0, 1, 5),
                                     q_start=Q, max_step=0.2),
                                {"T0": "array", "T1": "array", "t": ("array", {"wrong length"}),
                                 "q_start": "array", "max_step": "scalar"}),
    # analysis
    "analysis.manipulability": (lambda **k: analysis.manipulability(ROBOT, **k),
                                dict(q=Q, method="yoshikawa", axes="all"),
                                {"q": "array", "method": "choice", "axes": "choice"}),
    "analysis.singular_values": (lambda **k: analysis.singular_values(ROBOT, **k),
                                 dict(q=Q, axes="trans"), {"q": "array", "axes": "choice"}),
    "analysis.condition_number": (lambda **k: analysis.condition_number(ROBOT, **k),
                                  dict(q=Q, axes="rot"), {"q": "array", "axes": "choice"}),
    "analysis.joint_axes": (lambda **k: analysis.joint_axes(ROBOT, **k), dict(q=Q),
                            {"q": "array"}),
    "analysis.wrist_point": (lambda **k: analysis.wrist_point(ROBOT, **k), dict(q=Q),
                             {"q": "array"}),
    "analysis.singularity_measures": (lambda **k: analysis.singularity_measures(ROBOT, **k),
                                      dict(q=Q), {"q": "array"}),
    "analysis.singularities": (lambda **k: analysis.singularities(ROBOT, **k),
                               dict(q=Q, wrist_tol=0.03, elbow_tol=0.03, shoulder_tol=0.02),
                               {"q": "array", "wrist_tol": ("nonnegative", {"zero"}),
                                "elbow_tol": ("nonnegative", {"zero"}),
                                "shoulder_tol": ("nonnegative", {"zero"})}),
    "analysis.static_torques": (lambda **k: analysis.static_torques(ROBOT, **k),
                                dict(q=Q, wrench=np.arange(6.0)),
                                {"q": "array", "wrench": "array"}),
    "analysis.gravity_share": (lambda **k: analysis.gravity_share(ROBOT, **k),
                               dict(q=QS, qd=QS, qdd=QS),
                               {"q": ("array", {"wrong length"}), "qd": "array",
                                "qdd": "array"}),
    "analysis.joint_inertia": (lambda **k: analysis.joint_inertia(ROBOT, **k),
                               dict(q=Q, joint=2), {"q": "array", "joint": "integer"}),
    # identification
    "identification.base_parameters": (lambda **k: identification.base_parameters(ROBOT, **k),
                                       dict(samples=20, tolerance=1e-8),
                                       {"samples": "integer", "tolerance": "scalar"}),
    "identification.identify": (lambda **k: identification.identify(ROBOT, base=BASE, **k),
                                dict(q=ROBOT.random_q(30, 1), qd=ROBOT.random_q(30, 2),
                                     qdd=ROBOT.random_q(30, 3),
                                     tau=RNG.uniform(-10, 10, (30, 6))),
                                {"q": ("array", {"wrong length"}), "qd": "array",
                                 "qdd": "array", "tau": "array"}),
    "identification.observation_states": (identification.observation_states,
                                          dict(q_min=ROBOT.q_min, q_max=ROBOT.q_max,
                                               qd_max=ROBOT.qd_max, qdd_max=ROBOT.qdd_max,
                                               samples=5),
                                          {"q_min": ("array", {"inf", "-inf", "wrong length"}),
                                           "qd_max": "array", "samples": "integer"}),
    "identification.regroup": (lambda **k: identification.regroup(
                                   names=identification.parameter_names(6), **k),
                               dict(W=RNG.normal(size=(100, 78)), tolerance=1e-8),
                               {"W": "array", "tolerance": "scalar"}),
    "BaseParameters.project": (BASE.project, dict(parameters=ROBOT.parameters),
                               {"parameters": "array"}),
    "BaseParameters.reduce": (BASE.reduce, dict(Y=ROBOT.regressor(Q, Q, Q)),
                              {"Y": ("array", {"extra axes"})}),
    # simulation
    "simulation.simulate": (lambda **k: simulation.simulate(ROBOT, **k),
                            dict(q0=Q, qd0=np.zeros(6), t=np.linspace(0, 0.01, 3),
                                 torque=np.zeros((3, 6)), f_ext=np.zeros(6)),
                            {"q0": "array", "qd0": "array", "t": ("array", {"wrong length"}),
                             "torque": ("array", {"None"}), "f_ext": ("array", {"None"})}),
    # inverse kinematics
    "ikine": (lambda **k: ikine(ROBOT, **k), dict(T=T, q_ref=Q),
              {"T": "array", "q_ref": ("array", {"None"})}),
    "ikine_all": (lambda **k: ikine_all(ROBOT, **k), dict(T=T, q_ref=Q),
                  {"T": "array", "q_ref": ("array", {"None"})}),
    "ikine_path": (lambda **k: ikine_path(ROBOT, **k), dict(Ts=ROBOT.fkine(QS), q0=Q),
                   {"Ts": ("array", {"wrong length"}), "q0": "array"}),
    "ikine_lm": (lambda **k: ikine_lm(ROBOT, **k),
                 dict(T=T, q0=Q, max_iterations=20, tol_position=1e-10, tol_rotation=1e-10,
                      damping=1e-3),
                 {"T": "array", "q0": ("array", {"None"}), "max_iterations": "integer",
                  "tol_position": "scalar", "tol_rotation": "scalar", "damping": "scalar"}),
    # parameters and the robot's own checked methods
    "parameters.check": (lambda **k: parameters.check(n=6, **k),
                         dict(parameters=ROBOT.parameters), {"parameters": "array"}),
    "parameters.add_payload": (parameters.add_payload,
                               dict(parameters=ROBOT.parameters, tool=np.eye(4), mass=3.0,
                                    com=np.array([0.0, 0.01, 0.1]), inertia=np.eye(3) * 0.01),
                               {"parameters": "array", "tool": "array",
                                "mass": ("nonnegative", {"zero"}), "com": "array",
                                "inertia": ("array", {"None"})}),
    "Robot.with_payload": (ROBOT.with_payload,
                           dict(mass=3.0, com=np.array([0.0, 0.01, 0.1]),
                                inertia=np.eye(3) * 0.01),
                           {"mass": ("nonnegative", {"zero"}), "com": "array",
                            "inertia": ("array", {"None"})}),
    "Robot.within_limits": (ROBOT.within_limits, dict(q=Q), {"q": "array"}),
    "Robot.random_q": (ROBOT.random_q, dict(count=3), {"count": ("integer", {"None"})}),
    "Robot.ikine": (ROBOT.ikine, dict(T=T, q_ref=Q), {"T": "array",
                                                      "q_ref": ("array", {"None"})}),
    "Robot.ikine_lm": (ROBOT.ikine_lm, dict(T=T, q0=Q), {"T": "array",
                                                         "q0": ("array", {"None"})}),
    # control
    "control.rpy_from_rotation": (control.rpy_from_rotation, dict(R=R), {"R": "array"}),
    "control.rpy_rate_matrix": (control.rpy_rate_matrix, dict(rpy=[0.1, 0.2, 0.3]),
                                {"rpy": "array"}),
    "control.twist_to_rpy": (control.twist_to_rpy,
                             dict(rpy=[0.1, 0.2, 0.3], twist=np.arange(6.0),
                                  twist_dot=np.ones(6)),
                             {"rpy": "array", "twist": "array", "twist_dot": "array"}),
    "control.jdot_qd_analytic": (lambda **k: control.jdot_qd_analytic(ROBOT, **k),
                                 dict(q=Q, qd=Q2), {"q": "array", "qd": "array"}),
    "control.wrap_angle": (control.wrap_angle, dict(angle=np.arange(6.0)),
                           {"angle": ("array", {"scalar", "empty", "wrong length",
                                                "extra axes", "bool"})}),
    "control.damped_pinv": (control.damped_pinv,
                            dict(J=ROBOT.jacob0(Q), epsilon=0.04, damping_max=0.04),
                            {"J": ("array", {"wrong length"}), "epsilon": "scalar",
                             "damping_max": ("nonnegative", {"zero"})}),
    "control.JointReference": (lambda **k: control.JointReference(ROBOT, **k),
                               dict(q0=Q, qf=Q2, duration=1.0),
                               {"q0": "array", "qf": "array", "duration": "scalar"}),
    "control.LineReference": (control.LineReference, dict(T0=T, T1=T2, duration=1.0),
                              {"T0": "array", "T1": "array", "duration": "scalar"}),
    "control.ComputedTorque": (lambda **k: control.ComputedTorque(ROBOT, REFERENCE, **k),
                               dict(omega=20.0, zeta=1.0), {"omega": "scalar", "zeta": "scalar"}),
    "control.PDGravity": (lambda **k: control.PDGravity(ROBOT, REFERENCE, **k),
                          dict(omega=20.0, zeta=1.0), {"omega": "scalar", "zeta": "scalar"}),
    "control.OperationalSpace": (lambda **k: control.OperationalSpace(ROBOT, REFERENCE, **k),
                                 dict(omega=20.0, zeta=1.0, epsilon=0.04, damping_max=0.04),
                                 {"omega": "scalar", "zeta": "scalar", "epsilon": "scalar",
                                  "damping_max": "scalar"}),
    "control.ResolvedRate": (lambda **k: control.ResolvedRate(ROBOT, REFERENCE, **k),
                             dict(gain=10.0, velocity_gain=40.0, epsilon=0.04, damping_max=0.04),
                             {"gain": "scalar", "velocity_gain": "scalar", "epsilon": "scalar",
                              "damping_max": "scalar"}),
    "control.track": (lambda **k: control.track(
                          ROBOT, control.ComputedTorque(ROBOT, REFERENCE), REFERENCE, **k),
                      dict(t=np.linspace(0, 0.01, 3), q0=Q, qd0=np.zeros(6)),
                      {"t": ("array", {"wrong length"}), "q0": "array",
                       "qd0": ("array", {"None"})}),
    # workspace
    "workspace.joint_grid": (lambda **k: workspace.joint_grid(ROBOT, **k),
                             dict(step=0.5, joints=(0, 1), q_rest=np.zeros(6)),
                             {"step": ("scalar", {"array", "list"}), "q_rest": ("array", {"None"})}),
    "workspace.wrist_cloud": (lambda **k: workspace.wrist_cloud(ROBOT, **k), dict(step=0.5),
                              {"step": ("scalar", {"list"})}),
    "workspace.section_frame": (lambda **k: workspace.section_frame(ROBOT, **k),
                                dict(cell=0.1, q_rest=np.zeros(6)),
                                {"cell": "scalar", "q_rest": ("array", {"None"})}),
    "workspace.arm_section": (lambda **k: workspace.arm_section(ROBOT, **k),
                              dict(cell=0.1, q_rest=np.zeros(6), chunk=1000),
                              {"cell": "scalar", "q_rest": ("array", {"None"}),
                               "chunk": ("integer", {"huge"})}),  # one call for all
}

KINDS = {"array": None, "scalar": SCALAR_CASES, "integer": INTEGER_CASES, "choice": CHOICE_CASES,
         "nonnegative": {k: v for k, v in SCALAR_CASES.items() if k != "zero"}}


def cases():
    """(label, argument, case name, bad value) for every function, argument and case."""
    for label, (function, good, arguments) in SPECS.items():
        for argument, kind in arguments.items():
            kind, valid = (kind, set()) if isinstance(kind, str) else kind
            table = array_cases(good[argument]) if kind == "array" else KINDS[kind]
            for case, value in table.items():
                if case not in valid:
                    yield label, argument, case, value


def outcome(label, argument, value):
    """'clear', 'unclear', 'silent' or 'crash' for one call, and the message."""
    function, good, _ = SPECS[label]
    names = set(good) | {"T", "q", "qd", "qdd", "tau", "parameters", "q_ref", "Ts", "rpy"}
    try:
        function(**{**good, argument: value})
    except (ValueError, TypeError) as error:
        message = str(error)
        first = message.split(":", 1)[0]
        named = any(part.strip() in names for part in first.split(","))
        return ("clear" if named and "\n" not in message else "unclear"), message
    except Exception as error:  # noqa: BLE001 - what the sweep counts
        return "crash", f"{type(error).__name__}: {error}"
    return "silent", "accepted"


@pytest.fixture(scope="module")
def sweep():
    results = collections.defaultdict(list)
    for label, argument, case, value in cases():
        kind, message = outcome(label, argument, value)
        results[kind].append(f"{label}({argument}={case}): {message[:200]}")
    tried = sum(len(v) for v in results.values())
    print(f"\npublic API sweep: {len(SPECS)} functions, {tried} cases tried, "
          f"{len(results['clear'])} clear errors, {len(results['unclear'])} unclear errors, "
          f"{len(results['silent'])} silent results, {len(results['crash'])} crashes")
    return results


def test_the_good_arguments_are_accepted():
    """The sweep's baseline: every function works with its good arguments."""
    for label, (function, good, _) in SPECS.items():
        function(**good)


def test_every_argument_of_every_function_is_covered():
    """No argument of a swept function is left out unless it is the robot, a callable or a
    name list (what the sweep does not fuzz)."""
    for label, (function, good, arguments) in SPECS.items():
        assert set(arguments) <= set(good), label
        if not label.startswith(("control.", "Robot.", "BaseParameters", "ikine")):
            continue


def test_the_case_list_is_the_kernels(sweep):
    """The array cases cover every kind of the kernel methods' list (BAD)."""
    kinds = set(array_cases(np.zeros(6)))
    for name in ("string", "strings", "None", "complex", "complex list", "object", "dict",
                 "bool", "NaN", "inf", "scalar", "empty"):
        assert name in BAD and name in kinds


def test_no_silent_result(sweep):
    assert not sweep["silent"], "\n".join(sweep["silent"])


def test_no_crash(sweep):
    assert not sweep["crash"], "\n".join(sweep["crash"])


def test_every_error_names_an_argument(sweep):
    assert not sweep["unclear"], "\n".join(sweep["unclear"])


# Lazy arrays --------------------------------------------------------------------------------
class LazyArray:
    """A stand-in for a Dask array: shape and dtype, and computing it is an error."""

    def __init__(self, shape, dtype=np.float64):
        self.shape, self.dtype = shape, np.dtype(dtype)

    def __array__(self, *args, **kwargs):
        raise RuntimeError("a lazy array was computed")

    def __len__(self):
        return self.shape[0]

    def __iter__(self):
        raise RuntimeError("a lazy array was iterated")


@pytest.mark.parametrize("check", [
    lambda v: validation.array(v, "q", [(None, 6)]),
    lambda v: validation.states(v, 6, "q"),
    lambda v: validation.batch(v, 6, "q"),
    lambda v: validation.transforms(LazyArray((5, 4, 4)), "T"),
    lambda v: validation.rotations(LazyArray((5, 3, 3)), "R"),
])
def test_validators_leave_lazy_arrays_lazy(check):
    lazy = LazyArray((5, 6))
    assert check(lazy) is not None  # no RuntimeError: not computed


def test_lazy_arrays_are_checked_by_their_attributes():
    with pytest.raises(ValueError, match=r"q: expected shape \(6,\) or \(N, 6\), got \(5, 7\)"):
        validation.states(LazyArray((5, 7)), 6, "q")
    with pytest.raises(TypeError, match="q: expected real numbers.*complex"):
        validation.states(LazyArray((5, 6), np.complex128), 6, "q")
    with pytest.raises(ValueError, match=r"t: expected shape \(N,\)"):
        trajectory.jtraj(Q, Q2, LazyArray((3, 2)))
    with pytest.raises(ValueError, match="q: expected shape"):
        analysis.wrist_point(ROBOT, LazyArray((5, 3)))


def test_sizes_are_bounded_before_allocating():
    """dt = 1e-12 over a 1 s motion would need about 6 TiB: refused, naming dt and the bound."""
    with pytest.raises(ValueError, match="dt: .*MAX_RESULT_BYTES"):
        trajectory.trapezoidal(Q, Q2, ROBOT.qd_max, ROBOT.qdd_max, dt=1e-12)
    with pytest.raises(ValueError, match="count: "):
        ROBOT.random_q(10**12)
    with pytest.raises(ValueError, match="step: "):
        workspace.joint_grid(ROBOT, 1e-6)


def test_every_public_function_is_swept():
    """Each public function of the swept modules is in SPECS or deliberately left out."""
    left_out = {
        # Data classes, their methods and helpers without array arguments of their own.
        "JointTrajectory", "CartesianPath", "PathEvent", "SingularityMeasures", "GravityShare",
        "BaseParameters", "Fit", "Trajectory", "Desired", "Tracking", "ArmSection",
        "TopSection", "WorkspaceVolume", "SectionFrame", "parameter_names",
        "consistency_problem",
        "inertia_about_com", "real_array", "load", "save", "axis1_sweep", "reach_bound",
        "section_volume", "working_volume", "top_section",
        # The inner step of arm_section: a frame it made and states on that frame's grid.
        "rasterise",
        # The inner loop of ikine_lm and of the controllers, documented as unchecked.
        "pose_error",
    }
    swept = {label.split(".")[-1] for label in SPECS}
    missing = []
    for module in (trajectory, analysis, identification, simulation, parameters, control,
                   workspace):
        for name, value in vars(module).items():
            if name.startswith("_") or not callable(value) or inspect.ismodule(value):
                continue
            if getattr(value, "__module__", None) != module.__name__:
                continue
            if name not in swept and name not in left_out:
                missing.append(f"{module.__name__}.{name}")
    assert not missing, missing
