"""Every public function of the package at its edges, with the case list of the kernel methods
(tests/test_api_errors.py's BAD) applied to each of its array arguments, and the matching cases
for its scalar, integer, choice, robot, path, text and object arguments.

The functions swept are found, not listed: every public function and class of every public
module of ``kr16_models`` (:func:`public_callables`), and the public methods of its classes.
Each must have an entry in :data:`SPECS` or be left out by one of the rules of
:func:`left_out` (exception classes, result records, callables without arguments, the kernel
methods that tests/test_api_errors.py sweeps), or by :data:`LEFT_OUT`, which says why. A
public function added later fails :func:`test_every_public_function_is_swept` until it is
given a specification.

Each call ends in one of four ways: a clear error (ValueError or TypeError whose message starts
with the name of one of the function's arguments; for a path argument also an OSError naming
the path), an unclear error (a ValueError or TypeError that names none, or a message of more
than one line), a silent result (bad input accepted) or a crash (any other exception). The
counts are printed (``pytest -s``) and must be: no unclear error, no silent result, no crash.
Lazy arrays: an object with ``shape`` and ``dtype`` that raises when converted must get the
shape error, never be converted, by the validators.
"""

from __future__ import annotations

import atexit
import collections
import contextlib
import dataclasses
import importlib
import inspect
import os
import pkgutil
import tempfile
from pathlib import Path

import numpy as np
import pytest
from test_api_errors import BAD, METHODS, good_arguments

import kr16_models
from kr16_models import Robot, validation
from kr16_models import analysis, build, cache, control, identification, ikine, ikine_numeric
from kr16_models import layout, model, naming, parameters, progress, simulation, study, thesis
from kr16_models import trajectory, urdf, verify, workspace
from kr16_models.reference import dynamics as refd
from kr16_models.reference import kinematics as refk

ROOT = Path(__file__).resolve().parent.parent
TMP = Path(tempfile.mkdtemp(prefix="kr16-sweep-"))
MISSING = TMP / "missing" / "nothing-here"

ROBOT = Robot("kr16")
MODEL = ROBOT.model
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
FRAME = workspace.section_frame(ROBOT, cell=0.1)
TOP = workspace.top_section(ROBOT, SECTION)
REFERENCE = control.JointReference(ROBOT, Q, Q2, 0.1)
TIMES = np.linspace(0.0, 1.0, 4)
SHARE = analysis.gravity_share(ROBOT, QS, QS, QS)
PARAMETER_FILE = TMP / "parameters.toml"
parameters.save(PARAMETER_FILE, ROBOT.parameters)
DESCRIPTION_FILE = ROOT / "tests" / "data" / "two_link.toml"
DESCRIPTION = cache.read_description(DESCRIPTION_FILE)
GENERATED = ROOT / "generated"
EXTENSION = __import__("setuptools").Extension("kr16_models._missing", [str(TMP / "missing.pyx")])
ARM = thesis.Arm.study()
CONTROLLER = control.ComputedTorque(ROBOT, REFERENCE)
RESOLVED = control.ResolvedRate(ROBOT, control.LineReference(T, T2, 0.1))
TRACKING = control.track(ROBOT, CONTROLLER, REFERENCE, np.linspace(0, 0.01, 3), Q)
SILENT = progress.Progress(enabled=False)
#: States of the arm's section plane (A1 and the wrist as the frame rests them).
PLANAR_STATES = np.tile(FRAME.q_rest, (4, 1))
PLANAR_STATES[:, 1:3] = QS[:, 1:3]
ENTRY = TMP / "entry"
ENTRY.mkdir()
(ENTRY / "entry.json").write_text("{}")


def _plots():
    import matplotlib

    matplotlib.use("Agg")
    from kr16_models import plots

    return plots


plots = _plots()
STICK_FIGURE = plots.StickFigure(plots._pyplot().figure().add_subplot(projection="3d"), ROBOT,
                                 Q)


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
#: The cases of a robot argument: its name, its model, nothing, anything else.
ROBOT_CASES = {"None": None, "name": "kr16", "model": MODEL, "object": object(), "integer": 1}
#: The cases of a RobotModel argument (the numpy reference's first argument).
MODEL_CASES = {"None": None, "robot": ROBOT, "name": "kr16", "object": object(), "dict": {}}
#: The cases of a file or folder argument.
PATH_CASES = {"None": None, "integer": 3, "list": ["x"], "missing": MISSING}
#: The cases of a text argument (a name, a title, a label).
TEXT_CASES = {"None": None, "integer": 1, "bytes": b"kr16", "list": ["kr16"]}
#: The cases of an argument that must be an object of a given class (a section, a reference,
#: a fit).
OBJECT_CASES = {"None": None, "string": "x", "integer": 1, "object": object(), "dict": {}}
#: The cases of a flag.
FLAG_CASES = {"string": "no", "None": None, "integer": 2, "array": np.array([True, False])}

KINDS = {"scalar": SCALAR_CASES, "integer": INTEGER_CASES, "choice": CHOICE_CASES,
         "nonnegative": {k: v for k, v in SCALAR_CASES.items() if k != "zero"},
         "real": {k: v for k, v in SCALAR_CASES.items() if k not in ("zero", "negative")},
         "count": {k: v for k, v in INTEGER_CASES.items() if k != "huge"},
         "robot": ROBOT_CASES, "model": MODEL_CASES, "path": PATH_CASES, "text": TEXT_CASES,
         "object": OBJECT_CASES, "flag": FLAG_CASES}


@dataclasses.dataclass(frozen=True)
class Fresh:
    """A good argument made anew for each call (a folder a call consumes, a path it writes)."""

    make: object


def fresh_folder(prefix):
    return Fresh(lambda: Path(tempfile.mkdtemp(prefix=prefix, dir=TMP)))


def fresh_path(name):
    return Fresh(lambda: Path(tempfile.mkdtemp(dir=TMP)) / name)


def _staging():
    folder = Path(tempfile.mkdtemp(prefix=".staging-", dir=TMP))
    (folder / "entry.json").write_text("{}")
    return folder


@dataclasses.dataclass
class Spec:
    """How to call one function: its good keyword arguments, the kind of each argument swept
    (a kind of :data:`KINDS` or ``"array"``, or ``(kind, cases that are valid input)``),
    whether it reports a problem by returning text instead of raising, and whether its good
    call is too costly for the baseline (a whole build: other tests run it), and the errors
    it documents beside ValueError and TypeError (a missing header is a BuildError)."""

    function: object
    good: dict
    arguments: dict
    problem: bool = False
    baseline: bool = True
    documented: tuple = ()


def S(function, good, arguments, **options):  # noqa: N802 - the table reads better short
    return Spec(function, good, arguments, **options)


def lazy_method(method, count=4):
    """The sweep of a LazyRobot method: its per-state arguments as numpy batches, the result
    computed (values are checked where they are computed)."""
    import dask

    from kr16_models import distributed

    names = METHODS[method]
    good = dict(zip(names, good_arguments(ROBOT, method, count=count)))

    def call(**arguments):
        return dask.compute(getattr(distributed.lazy(ROBOT), method)(**arguments),
                            scheduler="synchronous")

    return S(call, good, {name: ("array", {"wrong length"} if k == 0 else set())
                          for k, name in enumerate(names)})


def _distributed_specs():
    from kr16_models import distributed

    from distributed import Client, LocalCluster

    cluster = LocalCluster(n_workers=1, threads_per_worker=1, processes=False,
                           dashboard_address=None)
    client = Client(cluster)
    atexit.register(cluster.close)
    atexit.register(client.close)
    dataset = fresh_path("data.zarr")
    written = TMP / "written.zarr"
    distributed.write_dataset(ROBOT, written, 40, chunk=20, client=client)
    return {
        "distributed.LazyRobot": S(distributed.LazyRobot, dict(robot=ROBOT), {"robot": "robot"}),
        "distributed.lazy": S(distributed.lazy, dict(robot=ROBOT), {"robot": "robot"}),
        "distributed.connected": S(lambda **k: distributed.connected(**k).__enter__(),
                                   dict(client=client, scheduler=None),
                                   {"client": ("object", {"None"}),
                                    "scheduler": ("text", {"None"})}),
        "distributed.chunk_generator": S(distributed.chunk_generator, dict(seed=0, index=1),
                                         {"seed": ("integer", {"huge"}),
                                          "index": ("integer", {"huge"})}),
        "distributed.workspace_samples": S(distributed.workspace_samples,
                                           dict(robot=ROBOT, frame=FRAME, index=0, size=5,
                                                seed=0),
                                           {"robot": "robot", "frame": "object",
                                            "index": ("integer", {"huge"}), "size": "integer",
                                            "seed": ("integer", {"huge"})}),
        "distributed.workspace": S(distributed.workspace,
                                   dict(robot=ROBOT, samples=200, cell=0.1, chunk=100, seed=0,
                                        q_rest=np.zeros(6), client=client),
                                   {"robot": "robot", "samples": "integer", "cell": "scalar",
                                    "chunk": ("integer", {"huge"}), "seed": ("integer", {"huge"}),
                                    "q_rest": ("array", {"None"})}),
        "distributed.dataset_chunk": S(distributed.dataset_chunk,
                                       dict(robot=ROBOT, index=0, size=5, seed=0, noise=0.1),
                                       {"robot": "robot", "index": ("integer", {"huge"}),
                                        "size": "integer", "seed": ("integer", {"huge"}),
                                        "noise": ("nonnegative", {"zero"})}),
        "distributed.dataset_arrays": S(distributed.dataset_arrays,
                                        dict(robot=ROBOT, samples=40, chunk=20, seed=0,
                                             noise=0.1),
                                        {"robot": "robot", "samples": "integer",
                                         "chunk": ("integer", {"huge"}),
                                         "seed": ("integer", {"huge"}),
                                         "noise": ("nonnegative", {"zero"})}),
        "distributed.write_dataset": S(distributed.write_dataset,
                                       dict(robot=ROBOT, path=dataset, samples=40, chunk=20,
                                            seed=0, noise=0.0, client=client),
                                       {"robot": "robot", "path": ("path", {"missing"}),
                                        "samples": "integer", "chunk": ("integer", {"huge"}),
                                        "seed": ("integer", {"huge"}),
                                        "noise": ("nonnegative", {"zero"})}),
        "distributed.open_dataset": S(distributed.open_dataset, dict(path=written),
                                      {"path": "path"}),
        "distributed.identify": S(distributed.identify,
                                  dict(robot=ROBOT, q=ROBOT.random_q(30, 1),
                                       qd=ROBOT.random_q(30, 2), qdd=ROBOT.random_q(30, 3),
                                       tau=RNG.uniform(-10, 10, (30, 6)), base=BASE, chunk=10,
                                       client=client),
                                  {"robot": "robot", "q": ("array", {"wrong length"}),
                                   "qd": "array", "qdd": "array", "tau": "array",
                                   "base": ("object", {"None"}), "chunk": ("integer", {"huge"})}),
        "distributed.identify_dataset": S(distributed.identify_dataset,
                                          dict(path=written, robot=ROBOT, chunk=20,
                                               client=client),
                                          {"path": "path", "robot": ("robot", {"None"}),
                                           "chunk": ("integer", {"huge"})}),
        **{f"distributed.LazyRobot.{method}": lazy_method(method) for method in METHODS},
        "distributed.LazyRobot.ikine": S(
            lambda **k: __import__("dask").compute(distributed.lazy(ROBOT).ikine(**k),
                                                   scheduler="synchronous"),
            dict(T=ROBOT.fkine(QS), q_ref=QS), {"T": "array", "q_ref": ("array", {"None"})}),
        "distributed.LazyRobot.ikine_all": S(
            lambda **k: __import__("dask").compute(distributed.lazy(ROBOT).ikine_all(**k),
                                                   scheduler="synchronous"),
            dict(T=ROBOT.fkine(QS), q_ref=QS), {"T": "array", "q_ref": ("array", {"None"})}),
    }


def _reference_specs():
    """The numpy reference: the model first, then its arrays."""
    qd, qdd, tau = Q2, Q2 * 2, np.arange(6.0)
    state = {"q": Q, "qd": qd, "qdd": qdd, "tau": tau}
    optional = {"parameters": ROBOT.parameters, "gravity": np.array([0.0, 0.0, -9.81]),
                "f_ext": np.arange(6.0)}
    table = {
        "dynamics.rne": (refd.rne, ("q", "qd", "qdd"), ("parameters", "gravity", "f_ext")),
        "dynamics.friction_torques": (refd.friction_torques, ("qd",), ("parameters",)),
        "dynamics.friction_torque": (refd.friction_torque, ("qd",), ("parameters",)),
        "dynamics.inertia": (refd.inertia, ("q",), ("parameters",)),
        "dynamics.coriolis_qd": (refd.coriolis_qd, ("q", "qd"), ("parameters",)),
        "dynamics.gravload": (refd.gravload, ("q",), ("parameters", "gravity")),
        "dynamics.coriolis_matrix": (refd.coriolis_matrix, ("q", "qd"), ("parameters",)),
        "dynamics.accel": (refd.accel, ("q", "qd", "tau"), ("f_ext", "parameters")),
        "dynamics.kinetic_energy": (refd.kinetic_energy, ("q", "qd"), ("parameters",)),
        "dynamics.potential_energy": (refd.potential_energy, ("q",), ("parameters", "gravity")),
        "kinematics.joint_transforms": (refk.joint_transforms, ("q",), ()),
        "kinematics.base_frames": (refk.base_frames, ("q",), ()),
        "kinematics.link_frames": (refk.link_frames, ("q",), ()),
        "kinematics.fkine": (refk.fkine, ("q",), ()),
        "kinematics.jacob0": (refk.jacob0, ("q",), ()),
        "kinematics.jacobe": (refk.jacobe, ("q",), ()),
        "kinematics.jacob_analytic": (refk.jacob_analytic, ("q",), ()),
        "kinematics.jdot_qd": (refk.jdot_qd, ("q", "qd"), ()),
    }
    specs = {}
    for label, (function, required, options) in table.items():
        good = {"model": MODEL, **{k: state[k] for k in required},
                **{k: optional[k] for k in options}}
        arguments = {"model": "model", **{k: "array" for k in required},
                     **{k: ("array", {"None"}) for k in options}}
        specs[f"reference.{label}"] = S(function, good, arguments)
    frames = refk.base_frames(MODEL, Q)
    specs.update({
        "reference.dynamics.coriolis_matrix": S(
            refd.coriolis_matrix, dict(model=MODEL, q=Q, qd=qd, step=1e-5),
            {"model": "model", "q": "array", "qd": "array", "step": "scalar"}),
        "reference.kinematics.cross": S(refk.cross, dict(u=np.ones(3), v=np.arange(3.0)),
                                        {"u": "array", "v": "array"}),
        "reference.kinematics.chain_motion": S(
            refk.chain_motion, dict(joint_type="revolute", axis=np.array([0.0, 0.6, 0.8]),
                                    value=0.3),
            {"joint_type": "choice", "axis": "array", "value": "real"}),
        "reference.kinematics.dh_transform": S(
            refk.dh_transform, dict(convention="standard", a=0.1, alpha=0.2, d=0.3, theta=0.4),
            {"convention": "choice", "a": "real", "alpha": "real", "d": "real", "theta": "real"}),
        "reference.kinematics.joint_axes": S(refk.joint_axes, dict(model=MODEL, frames=frames),
                                             {"model": "model", "frames": "array"}),
        "reference.kinematics.rpy_from_rotation": S(refk.rpy_from_rotation, dict(R=R),
                                                    {"R": "array"}),
        "reference.kinematics.rpy_rate_matrix": S(refk.rpy_rate_matrix, dict(rpy=[0.1, 0.2, 0.3]),
                                                  {"rpy": "array"}),
        "reference.kinematics.propagate_motion": S(
            refk.propagate_motion, dict(model=MODEL, q=Q, qd=qd, qdd=qdd,
                                        base_acceleration=np.array([0.0, 0.0, 9.81])),
            {"model": "model", "q": "array", "qd": "array", "qdd": "array",
             "base_acceleration": "array"}),
    })
    return specs


def _pinocchio_specs():
    from kr16_models.interop import pinocchio as interop

    pin_model = interop.build_pinocchio_model(MODEL)
    data = pin_model.createData()
    specs = {"interop.pinocchio.build_pinocchio_model": S(
        interop.build_pinocchio_model, dict(model=MODEL, parameters=ROBOT.parameters),
        {"model": "model", "parameters": ("array", {"None"})})}
    for name in ("pin_fkine", "pin_link_frames", "pin_jacob0", "pin_jacobe"):
        specs[f"interop.pinocchio.{name}"] = S(
            getattr(interop, name), dict(pin_model=pin_model, data=data, q=Q),
            {"pin_model": "object", "data": "object", "q": "array"})
    return specs


SPECS = {
    # trajectory
    "trajectory.quintic": S(trajectory.quintic,
                            dict(q0=Q, qf=Q2, duration=1.0, tau=np.linspace(0, 1, 5),
                                 qd0=np.zeros(6), qd1=np.zeros(6)),
                            {"q0": "array", "qf": "array", "duration": "scalar",
                             "tau": ("array", {"scalar", "empty", "wrong length"}),
                             "qd0": ("array", {"None"}), "qd1": ("array", {"None"})}),
    "trajectory.jtraj": S(trajectory.jtraj,
                          dict(q0=Q, qf=Q2, t=np.linspace(0, 1, 11), qd0=np.zeros(6),
                               qd1=np.zeros(6)),
                          {"q0": "array", "qf": "array", "t": ("array", {"wrong length"}),
                           "qd0": ("array", {"None"}), "qd1": ("array", {"None"})}),
    "trajectory.trapezoidal_timing": S(trajectory.trapezoidal_timing,
                                       dict(q0=Q, qf=Q2, qd_max=ROBOT.qd_max,
                                            qdd_max=ROBOT.qdd_max),
                                       {"q0": "array", "qf": "array", "qd_max": "array",
                                        "qdd_max": "array"}),
    "trajectory.trapezoidal": S(trajectory.trapezoidal,
                                dict(q0=Q, qf=Q2, qd_max=ROBOT.qd_max, qdd_max=ROBOT.qdd_max,
                                     dt=0.05, duration=20.0),
                                {"q0": "array", "qf": "array", "qd_max": "array",
                                 "qdd_max": "array", "dt": "scalar",
                                 "duration": ("scalar", {"None"})}),
    "trajectory.via_velocities": S(trajectory.via_velocities,
                                   dict(via=np.stack([Q, Q2, Q]), durations=np.array([1.0, 2.0])),
                                   {"via": ("array", {"wrong length"}), "durations": "array"}),
    "trajectory.jtraj_via": S(trajectory.jtraj_via,
                              dict(via=np.stack([Q, Q2, Q]), qd_max=ROBOT.qd_max,
                                   qdd_max=ROBOT.qdd_max, dt=0.05, durations=np.array([3.0, 3.0])),
                              {"via": ("array", {"wrong length"}), "qd_max": "array",
                               "qdd_max": "array", "dt": "scalar",
                               "durations": ("array", {"None"})}),
    "trajectory.rotation_to_quaternion": S(trajectory.rotation_to_quaternion, dict(R=R),
                                           {"R": "array"}),
    "trajectory.quaternion_to_rotation": S(trajectory.quaternion_to_rotation, dict(quat=QUAT),
                                           {"quat": "array"}),
    "trajectory.slerp": S(trajectory.slerp, dict(quat0=QUAT, quat1=QUAT2, s=np.linspace(0, 1, 4)),
                          {"quat0": "array", "quat1": "array",
                           "s": ("array", {"scalar", "empty", "wrong length"})}),
    "trajectory.ctraj": S(trajectory.ctraj, dict(T0=T, T1=T2, s=np.linspace(0, 1, 4)),
                          {"T0": "array", "T1": "array",
                           "s": ("array", {"scalar", "empty", "wrong length"})}),
    "trajectory.ctraj_joints": S(trajectory.ctraj_joints,
                                 dict(robot=ROBOT, T0=T, T1=ROBOT.fkine(Q + 0.01),
                                      t=np.linspace(0, 1, 5), q_start=Q, max_step=0.2),
                                 {"robot": "robot", "T0": "array", "T1": "array",
                                  "t": ("array", {"wrong length"}), "q_start": "array",
                                  "max_step": "scalar"}),
    # analysis
    "analysis.manipulability": S(analysis.manipulability,
                                 dict(robot=ROBOT, q=Q, method="yoshikawa", axes="all"),
                                 {"robot": "robot", "q": "array", "method": "choice",
                                  "axes": "choice"}),
    "analysis.singular_values": S(analysis.singular_values, dict(robot=ROBOT, q=Q, axes="trans"),
                                  {"robot": "robot", "q": "array", "axes": "choice"}),
    "analysis.condition_number": S(analysis.condition_number, dict(robot=ROBOT, q=Q, axes="rot"),
                                   {"robot": "robot", "q": "array", "axes": "choice"}),
    "analysis.joint_axes": S(analysis.joint_axes, dict(robot=ROBOT, q=Q),
                             {"robot": "robot", "q": "array"}),
    "analysis.wrist_point": S(analysis.wrist_point, dict(robot=ROBOT, q=Q),
                              {"robot": "robot", "q": "array"}),
    "analysis.singularity_measures": S(analysis.singularity_measures, dict(robot=ROBOT, q=Q),
                                       {"robot": "robot", "q": "array"}),
    "analysis.singularities": S(analysis.singularities,
                                dict(robot=ROBOT, q=Q, wrist_tol=0.03, elbow_tol=0.03,
                                     shoulder_tol=0.02),
                                {"robot": "robot", "q": "array",
                                 "wrist_tol": ("nonnegative", {"zero"}),
                                 "elbow_tol": ("nonnegative", {"zero"}),
                                 "shoulder_tol": ("nonnegative", {"zero"})}),
    "analysis.static_torques": S(analysis.static_torques,
                                 dict(robot=ROBOT, q=Q, wrench=np.arange(6.0)),
                                 {"robot": "robot", "q": "array", "wrench": "array"}),
    "analysis.gravity_share": S(analysis.gravity_share, dict(robot=ROBOT, q=QS, qd=QS, qdd=QS),
                                {"robot": "robot", "q": ("array", {"wrong length"}),
                                 "qd": "array", "qdd": "array"}),
    "analysis.joint_inertia": S(analysis.joint_inertia, dict(robot=ROBOT, q=Q, joint=2),
                                {"robot": "robot", "q": "array", "joint": "integer"}),
    # identification
    "identification.parameter_names": S(identification.parameter_names, dict(n=6),
                                        {"n": "integer"}),
    "identification.base_parameters": S(identification.base_parameters,
                                        dict(robot=ROBOT, samples=20, tolerance=1e-8),
                                        {"robot": "robot", "samples": "integer",
                                         "tolerance": "scalar"}),
    "identification.identify": S(identification.identify,
                                 dict(robot=ROBOT, base=BASE, q=ROBOT.random_q(30, 1),
                                      qd=ROBOT.random_q(30, 2), qdd=ROBOT.random_q(30, 3),
                                      tau=RNG.uniform(-10, 10, (30, 6))),
                                 {"robot": "robot", "base": ("object", {"None"}),
                                  "q": ("array", {"wrong length"}), "qd": "array",
                                  "qdd": "array", "tau": "array"}),
    "identification.observation_states": S(identification.observation_states,
                                           dict(q_min=ROBOT.q_min, q_max=ROBOT.q_max,
                                                qd_max=ROBOT.qd_max, qdd_max=ROBOT.qdd_max,
                                                samples=5),
                                           {"q_min": ("array", {"inf", "-inf", "wrong length"}),
                                            "qd_max": "array", "samples": "integer"}),
    "identification.regroup": S(identification.regroup,
                                dict(W=RNG.normal(size=(100, 84)),
                                     names=identification.parameter_names(6), tolerance=1e-8),
                                {"W": "array", "tolerance": "scalar"}),
    "identification.BaseParameters.project": S(BASE.project, dict(parameters=ROBOT.parameters),
                                               {"parameters": "array"}),
    "identification.BaseParameters.reduce": S(BASE.reduce, dict(Y=ROBOT.regressor(Q, Q, Q)),
                                              {"Y": ("array", {"extra axes"})}),
    "identification.BaseParameters.regrouped": S(BASE.regrouped, dict(row=1, threshold=1e-3),
                                                 {"row": "integer",
                                                  "threshold": ("nonnegative", {"zero"})}),
    "identification.BaseParameters.describe": S(BASE.describe, dict(threshold=1e-3),
                                                {"threshold": ("nonnegative", {"zero"})}),
    # simulation
    "simulation.simulate": S(simulation.simulate,
                             dict(robot=ROBOT, q0=Q, qd0=np.zeros(6), t=np.linspace(0, 0.01, 3),
                                  torque=np.zeros((3, 6)), f_ext=np.zeros(6)),
                             {"robot": "robot", "q0": "array", "qd0": "array",
                              "t": ("array", {"wrong length"}), "torque": ("array", {"None"}),
                              "f_ext": ("array", {"None"})}),
    # inverse kinematics
    "ikine.has_closed_form": S(ikine.has_closed_form, dict(robot=ROBOT), {"robot": "robot"}),
    "ikine.configuration_names": S(ikine.configuration_names, dict(robot=ROBOT, configuration=3),
                                   {"robot": "robot", "configuration": "integer"}),
    # URDF export
    "urdf.to_urdf": S(urdf.to_urdf, dict(model=MODEL, parameters=ROBOT.parameters, base=T,
                                         tool=T2),
                      {"model": "model", "parameters": ("array", {"None"}),
                       "base": ("array", {"None"}), "tool": ("array", {"None"})}),
    "urdf.limitations": S(urdf.limitations, dict(model=MODEL, parameters=ROBOT.parameters),
                          {"model": "model", "parameters": ("array", {"None"})}),
    "ikine.ikine": S(ikine.ikine, dict(robot=ROBOT, T=T, q_ref=Q),
                     {"robot": "robot", "T": "array", "q_ref": ("array", {"None"})}),
    "ikine.ikine_all": S(ikine.ikine_all, dict(robot=ROBOT, T=T, q_ref=Q),
                         {"robot": "robot", "T": "array", "q_ref": ("array", {"None"})}),
    "ikine.ikine_path": S(ikine.ikine_path, dict(robot=ROBOT, Ts=ROBOT.fkine(QS), q0=Q),
                          {"robot": "robot", "Ts": ("array", {"wrong length"}), "q0": "array"}),
    "ikine_numeric.ikine_lm": S(ikine_numeric.ikine_lm,
                                dict(robot=ROBOT, T=T, q0=Q, max_iterations=20,
                                     tol_position=1e-10, tol_rotation=1e-10, damping=1e-3),
                                {"robot": "robot", "T": "array", "q0": ("array", {"None"}),
                                 "max_iterations": "integer", "tol_position": "scalar",
                                 "tol_rotation": "scalar", "damping": "scalar"}),
    "ikine_numeric.pose_error": S(ikine_numeric.pose_error, dict(T_target=T, T=T2),
                                  {"T_target": "array", "T": "array"}),
    # parameters
    "parameters.real_array": S(parameters.real_array, dict(value=ROBOT.parameters,
                                                           name="parameters"),
                               {"value": ("array", {"NaN", "inf", "-inf", "wrong length",
                                                    "extra axes", "scalar", "empty"})}),
    "parameters.inertia_about_com": S(parameters.inertia_about_com,
                                      dict(row=ROBOT.parameters[1]), {"row": "array"}),
    "parameters.consistency_problem": S(parameters.consistency_problem,
                                        dict(row=ROBOT.parameters[1]), {"row": "array"},
                                        problem=True),
    "parameters.check": S(parameters.check, dict(parameters=ROBOT.parameters, n=6,
                                                 name="parameters"),
                          {"parameters": "array", "n": "integer", "name": "text"}),
    "parameters.add_payload": S(parameters.add_payload,
                                dict(parameters=ROBOT.parameters, tool=np.eye(4), mass=3.0,
                                     com=np.array([0.0, 0.01, 0.1]), inertia=np.eye(3) * 0.01),
                                {"parameters": "array", "tool": "array",
                                 "mass": ("nonnegative", {"zero"}), "com": "array",
                                 "inertia": ("array", {"None"})}),
    "parameters.load": S(parameters.load, dict(path=PARAMETER_FILE, n=6),
                         {"path": "path", "n": "integer"}),
    "parameters.save": S(parameters.save, dict(path=fresh_path("p.toml"),
                                               parameters=ROBOT.parameters),
                         {"path": "path", "parameters": "array"}),
    # the robot
    "robot.Robot": S(Robot, dict(name="kr16"), {"name": "text"}),
    "robot.Robot.within_limits": S(ROBOT.within_limits, dict(q=Q), {"q": "array"}),
    "robot.Robot.random_q": S(ROBOT.random_q, dict(count=3, rng=1),
                              {"count": ("integer", {"None"}),
                               "rng": ("object", {"None", "integer"})}),
    "robot.Robot.with_payload": S(ROBOT.with_payload,
                                  dict(mass=3.0, com=np.array([0.0, 0.01, 0.1]),
                                       inertia=np.eye(3) * 0.01),
                                  {"mass": ("nonnegative", {"zero"}), "com": "array",
                                   "inertia": ("array", {"None"})}),
    "robot.Robot.load_parameters": S(Robot("kr16").load_parameters, dict(path=PARAMETER_FILE),
                                     {"path": "path"}),
    "robot.Robot.ikine": S(ROBOT.ikine, dict(T=T, q_ref=Q),
                           {"T": "array", "q_ref": ("array", {"None"})}),
    "robot.Robot.ikine_all": S(ROBOT.ikine_all, dict(T=T, q_ref=Q),
                               {"T": "array", "q_ref": ("array", {"None"})}),
    "robot.Robot.ikine_lm": S(ROBOT.ikine_lm, dict(T=T, q0=Q),
                              {"T": "array", "q0": ("array", {"None"})}),
    "robot.Robot.from_description": S(Robot.from_description,
                                      dict(path=DESCRIPTION_FILE, progress=False),
                                      {"path": "path", "progress": "flag"}, baseline=False),
    # control
    "control.rpy_from_rotation": S(control.rpy_from_rotation, dict(R=R), {"R": "array"}),
    "control.rpy_rate_matrix": S(control.rpy_rate_matrix, dict(rpy=[0.1, 0.2, 0.3]),
                                 {"rpy": "array"}),
    "control.twist_to_rpy": S(control.twist_to_rpy,
                              dict(rpy=[0.1, 0.2, 0.3], twist=np.arange(6.0),
                                   twist_dot=np.ones(6)),
                              {"rpy": "array", "twist": "array", "twist_dot": "array"}),
    "control.jdot_qd_analytic": S(control.jdot_qd_analytic, dict(robot=ROBOT, q=Q, qd=Q2),
                                  {"robot": "robot", "q": "array", "qd": "array"}),
    "control.wrap_angle": S(control.wrap_angle, dict(angle=np.arange(6.0)),
                            {"angle": ("array", {"scalar", "empty", "wrong length",
                                                 "extra axes", "bool"})}),
    "control.damped_pinv": S(control.damped_pinv,
                             dict(J=ROBOT.jacob0(Q), epsilon=0.04, damping_max=0.04),
                             {"J": ("array", {"wrong length"}), "epsilon": "scalar",
                              "damping_max": ("nonnegative", {"zero"})}),
    "control.JointReference": S(control.JointReference,
                                dict(robot=ROBOT, q0=Q, qf=Q2, duration=1.0),
                                {"robot": "robot", "q0": "array", "qf": "array",
                                 "duration": "scalar"}),
    "control.LineReference": S(control.LineReference, dict(T0=T, T1=T2, duration=1.0),
                               {"T0": "array", "T1": "array", "duration": "scalar"}),
    "control.ComputedTorque": S(control.ComputedTorque,
                                dict(model=ROBOT, reference=REFERENCE, omega=20.0, zeta=1.0),
                                {"model": "robot", "reference": "object", "omega": "scalar",
                                 "zeta": "scalar"}),
    "control.ComputedTorque.command": S(CONTROLLER.command, dict(t=0.01, q=Q, qd=Q2),
                                        {"t": ("real", {"negative"}), "q": "array",
                                         "qd": "array"}),
    "control.PDGravity": S(control.PDGravity,
                           dict(model=ROBOT, reference=REFERENCE, omega=20.0, zeta=1.0),
                           {"model": "robot", "reference": "object", "omega": "scalar",
                            "zeta": "scalar"}),
    "control.OperationalSpace": S(control.OperationalSpace,
                                  dict(model=ROBOT, reference=REFERENCE, omega=20.0, zeta=1.0,
                                       epsilon=0.04, damping_max=0.04),
                                  {"model": "robot", "reference": "object", "omega": "scalar",
                                   "zeta": "scalar", "epsilon": "scalar",
                                   "damping_max": "scalar"}),
    "control.ResolvedRate": S(control.ResolvedRate,
                              dict(model=ROBOT, reference=REFERENCE, gain=10.0,
                                   velocity_gain=40.0, epsilon=0.04, damping_max=0.04),
                              {"model": "robot", "reference": "object", "gain": "scalar",
                               "velocity_gain": "scalar", "epsilon": "scalar",
                               "damping_max": "scalar"}),
    "control.ResolvedRate.rate": S(RESOLVED.rate, dict(t=0.01, q=Q),
                                   {"t": ("real", {"negative"}), "q": "array"}),
    "control.track": S(control.track,
                       dict(plant=ROBOT, law=CONTROLLER, reference=REFERENCE,
                            t=np.linspace(0, 0.01, 3), q0=Q, qd0=np.zeros(6)),
                       {"plant": "robot", "law": "object", "reference": "object",
                        "t": ("array", {"wrong length"}), "q0": "array",
                        "qd0": ("array", {"None"})}),
    # workspace
    "workspace.joint_grid": S(workspace.joint_grid,
                              dict(robot=ROBOT, step=0.5, joints=(0, 1), q_rest=np.zeros(6)),
                              {"robot": "robot", "step": ("scalar", {"array", "list"}),
                               "q_rest": ("array", {"None"})}),
    "workspace.wrist_cloud": S(workspace.wrist_cloud, dict(robot=ROBOT, step=0.5),
                               {"robot": "robot", "step": ("scalar", {"list"})}),
    "workspace.section_frame": S(workspace.section_frame,
                                 dict(robot=ROBOT, cell=0.1, q_rest=np.zeros(6)),
                                 {"robot": "robot", "cell": "scalar",
                                  "q_rest": ("array", {"None"})}),
    "workspace.rasterise": S(workspace.rasterise,
                             dict(robot=ROBOT, frame=FRAME, states=PLANAR_STATES,
                                  occupied=FRAME.empty()),
                             {"robot": "robot", "frame": "object",
                              "states": ("array", {"wrong length"}),
                              "occupied": ("array", {"None", "bool"})}),
    "workspace.arm_section": S(workspace.arm_section,
                               dict(robot=ROBOT, cell=0.1, q_rest=np.zeros(6), chunk=1000),
                               {"robot": "robot", "cell": "scalar",
                                "q_rest": ("array", {"None"}),
                                "chunk": ("integer", {"huge"})}),  # one call for all
    "workspace.ArmSection.coarsened": S(SECTION.coarsened, {}, {}),
    "workspace.axis1_sweep": S(workspace.axis1_sweep, dict(robot=ROBOT), {"robot": "robot"}),
    "workspace.section_volume": S(workspace.section_volume, dict(section=SECTION, sweep=np.pi),
                                  {"section": "object", "sweep": "scalar"}),
    "workspace.working_volume": S(workspace.working_volume,
                                  dict(robot=ROBOT, cell=0.1, section=SECTION),
                                  {"robot": "robot", "cell": "scalar",
                                   "section": ("object", {"None"})}),
    "workspace.top_section": S(workspace.top_section, dict(robot=ROBOT, section=SECTION),
                               {"robot": "robot", "section": "object"}),
    "workspace.reach_bound": S(workspace.reach_bound, dict(robot=ROBOT), {"robot": "robot"}),
    # verify
    "verify.rigid_transform": S(verify.rigid_transform,
                                dict(axis=[0.0, 0.0, 1.0], angle=0.3, translation=[0.1, 0, 0]),
                                {"axis": "array", "angle": "real", "translation": "array"}),
    "verify.with_other_constants": S(verify.with_other_constants, dict(robot=ROBOT),
                                     {"robot": "robot"}),
    "verify.verify": S(verify.verify, dict(robots=["kr16"], states=3, seed=0),
                       {"robots": ("object", {"None"}), "states": "integer",
                        "seed": ("integer", {"huge"})}),
    # thesis
    "thesis.euler_zyz": S(thesis.euler_zyz, dict(R=R), {"R": "array"}),
    "thesis.to_kuka": S(thesis.to_kuka, dict(q=Q), {"q": ("array", {"extra axes"})}),
    "thesis.from_kuka": S(thesis.from_kuka, dict(A=Q), {"A": ("array", {"extra axes"})}),
    "thesis.pose_of": S(thesis.pose_of, dict(name="ready"), {"name": "choice"}),
    "thesis.compute": S(thesis.compute, dict(arm=ARM, key="jacob0"),
                        {"arm": "object", "key": "choice"}),
    "thesis.fit_lengths": S(thesis.fit_lengths, dict(start=None),
                            {"start": ("array", {"None"})}),
    "thesis.fit_pose": S(thesis.fit_pose,
                         dict(key="jacobn", mask_contradiction=True, starts=1, seed=0),
                         {"key": "choice", "mask_contradiction": "flag", "starts": "integer",
                          "seed": ("integer", {"huge"})}),
    "thesis.unreproduced": S(thesis.unreproduced, dict(pose_starts=1),
                             {"pose_starts": "integer"}),
    "thesis.report_lines": S(thesis.report_lines, dict(pose_starts=1),
                             {"pose_starts": "integer"}),
    "thesis.Arm.study": S(thesis.Arm.study, {}, {}),
    "thesis.Arm.real": S(thesis.Arm.real, {}, {}),
    # study
    "study.run_study": S(study.run_study,
                         dict(robot_name="kr16", folder=fresh_path("study"), quick=True,
                              progress=SILENT),
                         {"robot_name": "text", "folder": ("path", {"missing", "None"}),
                          "quick": "flag", "progress": "object"}, baseline=False),
    # progress
    "progress.Progress": S(progress.Progress,
                           dict(label="x", enabled=False, stream=None, whole_lines=False,
                                bars=None),
                           {"label": "text", "enabled": "flag",
                            "stream": ("object", {"None"}), "whole_lines": "flag",
                            "bars": ("flag", {"None"})}),
    "progress.Progress.begin": S(SILENT.begin, dict(title="x"), {"title": "text"}),
    "progress.Progress.end": S(lambda **k: (SILENT.begin("x"), SILENT.end(**k)),
                               dict(title="x"), {"title": "text"}),
    "progress.Progress.step": S(lambda **k: SILENT.step(**k).__enter__(), dict(title="x"),
                                {"title": "text"}),
    "progress.Progress.message": S(SILENT.message, dict(text="x"), {"text": "text"}),
    "progress.Progress.bar": S(SILENT.bar, dict(description="x", total=3),
                               {"description": "text", "total": ("integer", {"huge"})}),
    "progress.Progress.iterate": S(lambda **k: list(SILENT.iterate(**k)),
                                   dict(iterable=[1, 2], description="x", total=2),
                                   {"description": "text", "total": ("integer", {"None", "huge"})}),
    # the runtime model
    "model.RobotModel.from_metadata": S(model.RobotModel.from_metadata,
                                        dict(metadata=__import__("json").loads(
                                            ROBOT._kernels.METADATA)),
                                        {"metadata": "object"}),
    # validation: the validators check the value they are given (its name, the sizes and the
    # options are the calling code's constants)
    "validation.array": S(validation.array, dict(value=Q, name="q", shapes=[(6,)]),
                          {"value": "array"}),
    "validation.check_finite": S(validation.check_finite, dict(values=Q, name="q"),
                                 {"values": ("array", {"wrong length", "extra axes", "scalar",
                                                       "empty"})}),
    "validation.vector": S(validation.vector, dict(value=Q, size=6, name="q"),
                           {"value": "array"}),
    "validation.states": S(validation.states, dict(value=Q, n=6, name="q"),
                           {"value": "array"}),
    "validation.batch": S(validation.batch, dict(value=QS, n=6, name="q", count=4, first="T"),
                          {"value": ("array", {"wrong length"})}),
    "validation.real": S(validation.real, dict(value=1.0, name="x"),
                         {"value": ("scalar", {"zero", "negative", "inf"})}),
    "validation.positive": S(validation.positive, dict(value=1.0, name="x"),
                             {"value": "scalar"}),
    "validation.integer": S(validation.integer, dict(value=3, name="n", minimum=0, maximum=10),
                            {"value": "integer"}),
    "validation.choice": S(validation.choice, dict(value="a", name="x", options=("a", "b")),
                           {"value": "choice"}),
    "validation.result_size": S(validation.result_size,
                                dict(count=10.0, bytes_per_sample=48, name="dt",
                                     what="the trajectory"),
                                {"count": ("nonnegative", {"zero"}),
                                 "bytes_per_sample": "integer"}),
    "validation.rotation_problem": S(validation.rotation_problem, dict(R=R, tolerance=1e-9),
                                     {"R": ("array", {"extra axes"}),
                                      "tolerance": ("nonnegative", {"zero"})}),
    "validation.rotations": S(validation.rotations, dict(value=R, name="R"),
                              {"value": "array"}),
    "validation.transforms": S(validation.transforms, dict(value=T, name="T"),
                               {"value": "array"}),
    "validation.robot": S(validation.robot, dict(value=ROBOT), {"value": "robot"}),
    "validation.model": S(validation.model, dict(value=MODEL), {"value": "model"}),
    "validation.instance": S(validation.instance,
                             dict(value=SECTION, name="section", kind=workspace.ArmSection),
                             {"value": "object"}),
    "validation.text": S(validation.text, dict(value="A1", name="label"), {"value": "text"}),
    "validation.flag": S(validation.flag, dict(value=True, name="quick"), {"value": "flag"}),
    "validation.path": S(validation.path, dict(value=TMP, name="path"),
                         {"value": ("path", {"missing"})}),
    "validation.existing_file": S(validation.existing_file,
                                  dict(value=PARAMETER_FILE, name="path"), {"value": "path"}),
    "validation.existing_folder": S(validation.existing_folder, dict(value=TMP, name="folder"),
                                    {"value": "path"}),
    "validation.random_generator": S(validation.random_generator, dict(value=1, name="rng"),
                                     {"value": ("object", {"None", "integer"})}),
    # naming and layout
    "naming.capsule_name": S(naming.capsule_name,
                             dict(kernel="fkine", inputs=[("q", 6)], outputs=[("T", 16)],
                                  returns="void"),
                             {"kernel": "text", "inputs": "object", "outputs": "object",
                              "returns": "choice"}),
    "naming.batch_capsule_name": S(naming.batch_capsule_name,
                                   dict(kernel="fkine", inputs=[("q", 6, True)],
                                        outputs=[("T", 16)]),
                                   {"kernel": "text", "inputs": "object", "outputs": "object"}),
    "naming.module_name": S(naming.module_name, dict(robot="kr16"), {"robot": "text"}),
    "naming.robot_name_problem": S(naming.robot_name_problem, dict(name="kr16"),
                                   {"name": "text"}, problem=True),
    "naming.label_problem": S(naming.label_problem,
                              dict(text="A title", multiline=False, limit=500),
                              {"text": "text"}, problem=True),
    "layout.staging_prefix": S(layout.staging_prefix, dict(robot="kr16"), {"robot": "text"}),
    "layout.backup_name": S(layout.backup_name, dict(robot="kr16"), {"robot": "text"}),
    "layout.folder_problem": S(layout.folder_problem, dict(folder=GENERATED / "kr16"),
                               {"folder": "path"}, problem=True),
    "layout.robot_folders": S(layout.robot_folders, dict(generated=GENERATED),
                              {"generated": ("path", {"missing"})}),
    "layout.leftovers": S(layout.leftovers, dict(generated=GENERATED),
                          {"generated": ("path", {"missing"})}),
    # build and cache
    "build.package_extensions": S(build.package_extensions, dict(root=ROOT), {"root": "path"}),
    "build.read_manifest": S(build.read_manifest, dict(folder=GENERATED / "kr16"),
                             {"folder": "path"}),
    "build.robot_extension": S(build.robot_extension,
                               dict(folder=GENERATED / "kr16", module_name="kr16_models._kr16"),
                               {"folder": "path", "module_name": "text"}),
    "build.check_toolchain": S(build.check_toolchain, dict(python_include=None),
                               {"python_include": ("path", {"None"})},
                               documented=(build.BuildError,)),
    # Translating and compiling (seconds to minutes): their bad arguments are swept on an
    # Extension of a missing source, the good call is the build (tests/test_cache.py).
    "build.cythonize_all": S(build.cythonize_all,
                             dict(extensions=[EXTENSION], include_path=[ROOT],
                                  build_dir=fresh_folder("cython-"), quiet=True),
                             {"extensions": "object", "include_path": "object",
                              "build_dir": ("path", {"missing"}), "quiet": "flag"},
                             baseline=False),
    "build.compile_extension": S(build.compile_extension,
                                 dict(extension=EXTENSION, output_dir=fresh_folder("out-"),
                                      work_dir=fresh_folder("work-"), include_path=[ROOT],
                                      quiet=True),
                                 {"extension": "object", "output_dir": ("path", {"missing"}),
                                  "work_dir": ("path", {"missing"}), "include_path": "object",
                                  "quiet": "flag"}, baseline=False),
    # The URDF importer's hook: without the importer every good call is a ValueError saying so.
    "cache.description_from_urdf": S(cache.description_from_urdf,
                                     dict(urdf_text="<robot name='arm'/>", options={}),
                                     {"urdf_text": "text", "options": ("object", {"dict"})},
                                     baseline=False),
    "cache.generator": S(cache.generator, dict(module="numbers"), {"module": "text"}),
    "cache.read_description": S(cache.read_description, dict(path=DESCRIPTION_FILE),
                                {"path": "path"}),
    "cache.load_description": S(cache.load_description,
                                dict(description=DESCRIPTION, progress=False),
                                {"description": "object", "progress": "flag"},
                                baseline=False),
    "cache.load_generated": S(cache.load_generated, dict(folder=GENERATED / "kr16",
                                                         progress=False),
                              {"folder": "path", "progress": "flag"}, baseline=False),
    "cache.find_built": S(cache.find_built, dict(robot="kr16"), {"robot": "text"}),
    "cache.description_of": S(cache.description_of, dict(folder=ENTRY), {"folder": "path"}),
    "cache.entry_folder": S(cache.entry_folder, dict(module_name="_kr16_models_x"),
                            {"module_name": "text"}),
    "cache.import_entry": S(cache.import_entry, dict(module_name="_kr16"),
                            {"module_name": "text"}, baseline=False),
    "cache.publish": S(cache.publish, dict(staging=Fresh(_staging), target=fresh_path("entry")),
                       {"staging": "path", "target": "path"}),
    # plots
    "plots.save": S(plots.save, dict(figure=Fresh(lambda: plots._pyplot().figure()),
                                     path=fresh_path("figure.png"), dpi=50),
                    {"figure": "object", "path": "path", "dpi": "scalar"}),
    "plots.plot_joints": S(plots.plot_joints, dict(t=TIMES, q=QS, qd=QS, qdd=QS, tau=QS,
                                                   joints=[0, 2]),
                           {"t": ("array", {"wrong length"}), "q": ("array", {"None"}),
                            "qd": ("array", {"None"}), "qdd": ("array", {"None"}),
                            "tau": ("array", {"None"})}),
    "plots.plot_tool_path": S(plots.plot_tool_path, dict(robot=ROBOT, t=TIMES, q=QS),
                              {"robot": "robot", "t": ("array", {"wrong length"}),
                               "q": "array"}),
    "plots.StickFigure": S(lambda **k: plots.StickFigure(
                               plots._pyplot().figure().add_subplot(projection="3d"), **k),
                           dict(robot=ROBOT, q=Q, frames="tool"),
                           {"robot": "robot", "q": "array", "frames": "choice"}),
    "plots.StickFigure.update": S(STICK_FIGURE.update, dict(q=Q), {"q": "array"}),
    "plots.plot_robot": S(plots.plot_robot, dict(robot=ROBOT, q=Q, frames="all"),
                          {"robot": "robot", "q": "array", "frames": "choice"}),
    "plots.plot_views": S(plots.plot_views, dict(robot=ROBOT, q=Q),
                          {"robot": "robot", "q": "array"}),
    "plots.plot_scene": S(plots.plot_scene, dict(robots=[ROBOT, ROBOT], qs=[Q, Q2]),
                          {"robots": "object", "qs": "object"}),
    "plots.animate": S(plots.animate, dict(robot=ROBOT, q=QS, path=fresh_path("a.gif"), fps=5,
                                           max_frames=2),
                       {"robot": "robot", "q": ("array", {"wrong length"}),
                        "path": "path", "fps": "integer", "max_frames": "integer"}),
    "plots.animation_frames": S(plots.animation_frames, dict(robot=ROBOT, q=QS, max_frames=2),
                                {"robot": "robot", "q": ("array", {"wrong length"}),
                                 "max_frames": "integer"}),
    "plots.teach": S(plots.teach, dict(robot=ROBOT, q=Q),
                     {"robot": "robot", "q": ("array", {"None"})}),
    "plots.plot_workspace": S(plots.plot_workspace,
                              dict(cloud=workspace.wrist_cloud(ROBOT, 0.6), section=SECTION,
                                   top=TOP, max_points=100),
                              {"cloud": ("array", {"wrong length"}), "section": "object",
                               "top": "object", "max_points": ("integer", {"huge"})}),
    "plots.plot_measures": S(plots.plot_measures, dict(t=TIMES, measures={"a": TIMES}),
                             {"t": ("array", {"wrong length"}), "measures": "object"}),
    "plots.plot_manipulability": S(plots.plot_manipulability, dict(t=TIMES, q=QS, robot=ROBOT),
                                   {"t": ("array", {"wrong length"}), "q": "array",
                                    "robot": "robot"}),
    "plots.plot_gravity_share": S(plots.plot_gravity_share,
                                  dict(t=TIMES, share=SHARE, joints=(0, 1)),
                                  {"t": ("array", {"wrong length"}), "share": "object"}),
    "plots.plot_inertia": S(plots.plot_inertia,
                            dict(t=TIMES, m11=TIMES, q2_grid=TIMES[:3], q3_grid=TIMES,
                                 m11_grid=np.ones((3, 4))),
                            {"t": ("array", {"wrong length"}), "m11": "array",
                             "q2_grid": ("array", {"wrong length"}),
                             "q3_grid": "array", "m11_grid": "array"}),
    "plots.plot_tracking": S(plots.plot_tracking, dict(results=[TRACKING]),
                             {"results": "object"}),
    "plots.plot_singular_values": S(plots.plot_singular_values,
                                    dict(labels=["a", "b"], sigma=np.ones((2, 6))),
                                    {"labels": "object",
                                     "sigma": ("array", {"wrong length"})}),
    **_reference_specs(),
    **_pinocchio_specs(),
    **_distributed_specs(),
}

#: Public callables the sweep leaves out, and why (each rule of :func:`left_out` aside).
LEFT_OUT = {
    # The compiled inner object of ikine, ikine_all and ikine_path (swept through them); its
    # capsules and arrays are checked in tests/test_capsules.py.
    "ikine_select.Solver": "internal entry point, tests/test_capsules.py",
    # The Solver bound to a robot's base and tool: Robot.ikine and Robot.ikine_all once called
    # (swept through them); its frames and result types are checked in tests/test_capsules.py.
    "ikine_select.Bound": "internal entry point, tests/test_capsules.py",
    # Always a TypeError: a path is sequential, each pose from the previous solution.
    "distributed.LazyRobot.ikine_path": "always a TypeError saying why a path is not chunked",
    # A predicate: every value is valid input to it.
    "validation.is_lazy": "a predicate of any value",
}


def qualified(name):
    return name if name.startswith("kr16_models.") else f"kr16_models.{name}"


def public_modules():
    """Every public module of the package (no part of its name starts with an underscore)."""
    modules = [kr16_models]
    for info in pkgutil.walk_packages(kr16_models.__path__, "kr16_models."):
        if not any(part.startswith("_") for part in info.name.split(".")):
            modules.append(importlib.import_module(info.name))
    return modules


def public_callables():
    """``{qualified name: object}``: every public function and class defined in a public
    module (``module.__all__`` where a module declares it, its public names otherwise), and
    the public methods (classmethods and staticmethods included) of those classes."""
    found = {}
    for module in public_modules():
        names = getattr(module, "__all__", None) or [n for n in vars(module)
                                                      if not n.startswith("_")]
        for name in names:
            value = getattr(module, name)
            if inspect.ismodule(value) or not callable(value):
                continue
            if getattr(value, "__module__", None) != module.__name__:
                continue  # imported from elsewhere: swept where it is defined
            found[f"{module.__name__}.{name}"] = value
            if inspect.isclass(value):
                for attribute, member in vars(value).items():
                    if attribute.startswith("_"):
                        continue
                    if isinstance(member, (classmethod, staticmethod)):
                        member = member.__func__
                    if inspect.isfunction(member):
                        found[f"{module.__name__}.{name}.{attribute}"] = member
    return found


def _parameters_of(value):
    try:
        signature = inspect.signature(value)
    except (TypeError, ValueError):
        return None
    return [p for p in signature.parameters.values()
            if p.name not in ("self", "cls") and p.kind not in (p.VAR_KEYWORD, p.VAR_POSITIONAL)]


def left_out(name, value):
    """Why a public callable is not swept (None if it must be)."""
    if qualified(name) in {qualified(k) for k in LEFT_OUT}:
        return LEFT_OUT.get(name.removeprefix("kr16_models."))
    if inspect.isclass(value) and issubclass(value, BaseException):
        return "an exception class"
    if inspect.isclass(value) and (dataclasses.is_dataclass(value) or issubclass(value, tuple)):
        return "a result record (its fields as the library sets them)"
    parameters_ = _parameters_of(value)
    if parameters_ is not None and not parameters_ and not inspect.isclass(value):
        return "takes no argument"
    owner, _, method = name.rpartition(".")
    if owner.endswith((".robot.Robot", ".robot.KR16", ".robot.KR16ArcHW")) and method in METHODS:
        return "a kernel method: tests/test_api_errors.py"
    if method in ("dh_table",) or name.endswith((".KR16", ".KR16ArcHW")):
        return "takes no argument"
    return None


def cases():
    """(label, argument, case name, bad value) for every function, argument and case."""
    for label, spec in SPECS.items():
        for argument, kind in spec.arguments.items():
            kind, valid = (kind, set()) if isinstance(kind, str) else kind
            good = spec.good.get(argument)
            table = array_cases(good if good is not None else np.zeros(11)) \
                if kind == "array" else KINDS[kind]
            for case, value in table.items():
                if case not in valid:
                    yield label, argument, case, value


def _resolved(arguments):
    return {k: v.make() if isinstance(v, Fresh) else v for k, v in arguments.items()}


def outcome(label, argument, value):
    """'clear', 'unclear', 'silent' or 'crash' for one call, and the message."""
    spec = SPECS[label]
    arguments = _resolved({**spec.good, argument: value})
    # An error names an argument, or the label a validator was given, or the file at fault.
    names = set(spec.good) | set(spec.arguments) | {
        "T", "q", "qd", "qdd", "tau", "parameters", "q_ref", "Ts", "rpy", "robot", "model"} | {
        v for v in arguments.values() if isinstance(v, str) and v}
    paths = [str(v) for v in arguments.values() if isinstance(v, (str, Path)) and str(v)]
    paths += [str(Path(v).parent) for v in paths]
    try:
        with contextlib.chdir(TMP):  # a default output folder lands in the sweep's own folder
            result = spec.function(**arguments)
    except (ValueError, TypeError) as error:
        message = str(error)
        first = message.split(":", 1)[0]
        named = any(part.strip() in names for part in first.split(",")) or any(
            first.startswith(path) for path in paths)
        return ("clear" if named and "\n" not in message else "unclear"), message
    except (OSError, *spec.documented) as error:
        message = str(error)
        clear = any(path in message for path in paths) and "\n" not in message
        return ("clear" if clear else "crash"), f"{type(error).__name__}: {message}"
    except Exception as error:  # noqa: BLE001 - what the sweep counts
        return "crash", f"{type(error).__name__}: {error}"
    finally:
        plots._pyplot().close("all")
    if spec.problem and isinstance(result, str) and result and "\n" not in result:
        return "clear", result
    return "silent", f"accepted, returned {type(result).__name__}"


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


@pytest.mark.parametrize("label", [k for k, spec in SPECS.items() if spec.baseline])
def test_the_good_arguments_are_accepted(label):
    """The sweep's baseline: every function works with its good arguments (a problem
    function finds none)."""
    spec = SPECS[label]
    try:
        with contextlib.chdir(TMP):
            result = spec.function(**_resolved(spec.good))
    finally:
        plots._pyplot().close("all")
    if spec.problem:
        assert result is None, result


def test_every_public_function_is_swept():
    """Each public callable of every public module has a specification or a reason to be
    left out; no specification names a callable that is not public."""
    found = public_callables()
    missing = [name for name, value in found.items()
               if qualified(name) not in {qualified(k) for k in SPECS}
               and left_out(name, value) is None]
    assert not missing, f"public callables without a sweep specification: {missing}"
    stale = [k for k in list(SPECS) + list(LEFT_OUT) if qualified(k) not in found]
    assert not stale, f"specifications of callables that are not public: {stale}"


def test_every_argument_of_every_function_is_covered():
    """The arguments swept are the function's own, with good values."""
    for label, spec in SPECS.items():
        assert set(spec.arguments) <= set(spec.good), label


def test_the_case_list_is_the_kernels():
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


def test_dask_arrays_stay_lazy_through_the_lazy_robot():
    """A Dask array with a wrong dtype or shape is refused by its attributes (nothing
    computed); a good one gives a lazy result."""
    da = pytest.importorskip("dask.array")
    from kr16_models import distributed

    computed = []

    def block(x):
        computed.append(len(x))
        return x

    # meta given, so that dask does not call block to find the output type
    q = da.from_array(QS, chunks=(2, 6)).map_blocks(block, meta=np.empty((0, 6)))
    with pytest.raises(TypeError, match="q: expected real numbers"):
        distributed.lazy(ROBOT).fkine(q.astype(complex))
    with pytest.raises(ValueError, match="q: expected a batch of shape"):
        distributed.lazy(ROBOT).fkine(q[:, :5])
    result = distributed.lazy(ROBOT).fkine(q)
    assert hasattr(result, "dask") and not computed


def test_sizes_are_bounded_before_allocating():
    """dt = 1e-12 over a 1 s motion would need about 6 TiB: refused, naming dt and the bound."""
    with pytest.raises(ValueError, match="dt: .*MAX_RESULT_BYTES"):
        trajectory.trapezoidal(Q, Q2, ROBOT.qd_max, ROBOT.qdd_max, dt=1e-12)
    with pytest.raises(ValueError, match="count: "):
        ROBOT.random_q(10**12)
    with pytest.raises(ValueError, match="step: "):
        workspace.joint_grid(ROBOT, 1e-6)


def test_a_new_public_function_fails_the_sweep_until_specified(monkeypatch):
    """The enumeration sees a function added to a module: without a specification it is
    reported missing."""
    def shiny_new(robot, q):
        return q

    shiny_new.__module__ = analysis.__name__
    monkeypatch.setattr(analysis, "shiny_new", shiny_new, raising=False)
    found = public_callables()
    assert "kr16_models.analysis.shiny_new" in found
    assert left_out("kr16_models.analysis.shiny_new", shiny_new) is None


if os.environ.get("KR16_SWEEP_LIST"):  # the table of every call, for reading
    def test_print_every_case(sweep):
        for kind in ("clear", "unclear", "silent", "crash"):
            print(f"== {kind}")
            print("\n".join(sweep[kind]))
