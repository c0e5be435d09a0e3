"""Compare the compiled kernels of each robot with the numpy reference on random states.

Used by ``kr16-models verify``; prints the largest error of every model and returns a process
exit status (0 when every error is within its bound). Each robot is checked twice: with the
description's constants, so with the kernels specialised on them, and with another base, tool
and parameter set, so with the general kernels (the reference gets the same constants).
"""

from __future__ import annotations

from dataclasses import replace

import numpy as np

from . import validation
from .reference import dynamics as refd
from .reference import kinematics as refk
from .robot import Robot, available

#: Absolute bound for kinematics (m, rad); relative to max(1, |value|) for dynamics.
BOUNDS = {"fkine": 1e-12, "link_frames": 1e-12, "jacob0": 1e-12, "jacobe": 1e-12,
          "jdot_qd": 1e-11, "inertia": 1e-10, "gravload": 1e-10, "coriolis qd": 1e-10,
          "rne": 1e-10, "accel": 1e-9}


def _errors(robot: Robot, m, states: int, rng) -> dict:
    """Largest error per model of ``robot`` against the reference on the model ``m``."""
    q = robot.random_q(states, rng)
    qd = rng.uniform(-1, 1, q.shape) * robot.qd_max
    qdd = rng.uniform(-1, 1, q.shape) * robot.qdd_max
    compiled = {
        "fkine": robot.fkine(q), "link_frames": robot.link_frames(q), "jacob0": robot.jacob0(q),
        "jacobe": robot.jacobe(q), "jdot_qd": robot.jdot_qd(q, qd), "inertia": robot.inertia(q),
        "gravload": robot.gravload(q),
        "coriolis qd": np.einsum("kij,kj->ki", robot.coriolis(q, qd), qd),
        "rne": robot.rne(q, qd, qdd),
    }
    tau = compiled["rne"]
    compiled["accel"] = robot.accel(q, qd, tau)
    reference = {
        "fkine": lambda k: refk.fkine(m, q[k]), "link_frames": lambda k: refk.link_frames(m, q[k]),
        "jacob0": lambda k: refk.jacob0(m, q[k]), "jacobe": lambda k: refk.jacobe(m, q[k]),
        "jdot_qd": lambda k: refk.jdot_qd(m, q[k], qd[k]),
        "inertia": lambda k: refd.inertia(m, q[k]), "gravload": lambda k: refd.gravload(m, q[k]),
        "coriolis qd": lambda k: refd.coriolis_qd(m, q[k], qd[k]),
        "rne": lambda k: refd.rne(m, q[k], qd[k], qdd[k]),
        "accel": lambda k: refd.accel(m, q[k], qd[k], tau[k]),
    }
    errors = {}
    for name, values in compiled.items():
        relative = name not in ("fkine", "link_frames", "jacob0", "jacobe", "jdot_qd")
        worst = 0.0
        for k in range(states):
            expected = reference[name](k)
            scale = max(1.0, float(np.abs(expected).max())) if relative else 1.0
            worst = max(worst, float(np.abs(values[k] - expected).max()) / scale)
        errors[name] = worst
    return errors


def rigid_transform(axis, angle, translation) -> np.ndarray:
    """A rigid transform: rotation about ``axis`` by ``angle`` (Rodrigues), then translation."""
    axis = np.asarray(validation.vector(axis, 3, "axis"))
    if not np.linalg.norm(axis) > 0:
        raise ValueError("axis: expected a non-zero direction, got [0, 0, 0]")
    axis = axis / np.linalg.norm(axis)
    angle = validation.real(angle, "angle")
    translation = validation.vector(translation, 3, "translation")
    K = np.array([[0, -axis[2], axis[1]], [axis[2], 0, -axis[0]], [-axis[1], axis[0], 0]])
    T = np.eye(4)
    T[:3, :3] = np.eye(3) + np.sin(angle) * K + (1 - np.cos(angle)) * K @ K
    T[:3, 3] = translation
    return T


def with_other_constants(robot: Robot):
    """``robot`` on a tilted base with a tool and heavier links (inertial parameters x 1.2,
    rotor inertia and friction x 0.8: still physically consistent), and the model the
    reference needs for it."""
    validation.robot(robot)
    parameters = robot.parameters
    parameters[:, :10] *= 1.2
    parameters[:, 10:] *= 0.8
    robot.parameters = parameters
    robot.base = rigid_transform([1, 2, 3], 0.3, [0.1, -0.2, 0.3])
    robot.tool = rigid_transform([0, 1, 1], -0.5, [0.02, 0.0, 0.15])
    return robot, replace(robot.model, parameters=robot.parameters, base=robot.base,
                          tool=robot.tool)


def _as_described(name):
    robot = Robot(name)
    return robot, robot.model


#: Most random states :func:`verify` draws per robot (each model is compared with the numpy
#: reference state by state, some ms each: 10^6 states is a night).
MAX_STATES = 10**6


def verify(robots=None, states: int = 1000, seed: int = 0) -> int:
    """Print the largest error per model and robot; return 0 if all are within BOUNDS."""
    if robots is not None:
        validation.instance(robots, "robots", (list, tuple), "a list of robot names")
        robots = [validation.text(name, "robots") for name in robots]
    states = validation.integer(states, "states", minimum=1, maximum=MAX_STATES)
    rng = np.random.default_rng(validation.integer(seed, "seed", minimum=0))
    status = 0
    for name in robots or available():
        for label, (robot, m) in (
                ("the description's constants", _as_described(name)),
                ("another base, tool and parameters", with_other_constants(Robot(name)))):
            print(f"{name} ({robot.model.title}), {label}, {states} random states within the "
                  f"joint limits; specialised kernels: {', '.join(robot.specialised) or 'none'}")
            status |= _print_errors(_errors(robot, m, states, rng))
    return status


def _print_errors(errors: dict) -> int:
    """Print one line per model; return 1 if an error exceeds its bound."""
    status = 0
    for model, error in errors.items():
        ok = error <= BOUNDS[model]
        status |= not ok
        kind = "relative" if model in ("inertia", "gravload", "coriolis qd", "rne", "accel") \
            else "absolute"
        print(f"  {model:12s} max {kind} error {error:.2e}  (bound {BOUNDS[model]:.0e})"
              f"{'' if ok else '  EXCEEDED'}")
    return status
