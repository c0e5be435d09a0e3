"""Pinocchio at its best, for benchmarks/bench.py: the aligned model and the compiled C++ loop.

* :func:`aligned_model`: the robot as a Pinocchio model whose joints are Pinocchio's fastest
  types for it (``JointModelRZ`` / ``JointModelPZ``: every DH joint moves about or along its
  local z), the axis sign folded into the coordinate (Pinocchio's ``q`` is ``S q`` with
  ``S = diag(sign)``), so that results map back as ``tau = S tau_pin``, ``M = S M_pin S``,
  ``J = J_pin S``.
* :func:`loop_binary`: ``pinocchio_loop.cpp`` compiled with ``-O3 -march=native`` against the
  headers of the ``pin`` wheel (Eigen from ``cmeel-eigen``, in the ``bench`` extra), cached in
  ``build/bench/`` by a hash of the source and the command; with ``avx512=False``, also
  ``-mno-avx512f``: this CPU's instructions without AVX-512 (the loop as on an AVX2 CPU).
* :class:`PinocchioLoop`: the loop started on given states: the results of the first states
  mapped back to the robot's convention for the agreement check, then one timed loop of an
  algorithm at a time (seconds per state), for timing in turn with our batches.
"""

from __future__ import annotations

import shutil
import subprocess
import tempfile
from pathlib import Path

import numpy as np
import pinocchio as pin

from compiled import cached_binary
from kr16_models.interop.pinocchio import TOOL_FRAME, build_pinocchio_model

HERE = Path(__file__).resolve().parent
SOURCE = HERE / "pinocchio_loop.cpp"
#: The algorithms of the loop, in the order it prints and checks them.
ALGORITHMS = ("fkine", "jacob0", "jacobe", "inertia", "coriolis", "gravload", "rne", "accel")
#: Pinocchio's Boost.MPL limits, as its CMake config sets them (its joint variant needs them).
DEFINES = ["BOOST_MPL_LIMIT_LIST_SIZE=30", "BOOST_MPL_LIMIT_VECTOR_SIZE=30",
           "BOOST_MPL_CFG_NO_PREPROCESSED_HEADERS", "BOOST_FUSION_INVOKE_MAX_ARITY=12"]


def aligned_model(robot):
    """``(model, S)``: the robot as a Pinocchio model with RZ/PZ joints, and its signs (n,).

    The joint placements, inertias, armature, gravity and frames are those of
    :func:`kr16_models.interop.pinocchio.build_pinocchio_model` with the robot's current
    parameters, base and tool; only the joint type changes (``RevoluteUnaligned`` about
    ``(0, 0, s)`` is ``RZ`` at ``s q``).
    """
    model = robot.model
    unaligned = build_pinocchio_model(_with_frames(robot), robot.parameters)
    aligned = pin.Model()
    aligned.name = unaligned.name
    for j in range(1, unaligned.njoints):
        kind = (pin.JointModelRZ() if model.joint_types[j - 1] == "revolute"
                else pin.JointModelPZ())
        index = aligned.addJoint(unaligned.parents[j], kind, unaligned.jointPlacements[j],
                                 unaligned.names[j])
        aligned.appendBodyToJoint(index, unaligned.inertias[j], pin.SE3.Identity())
    for frame in unaligned.frames[1:]:
        if frame.type == pin.FrameType.OP_FRAME:
            aligned.addFrame(pin.Frame(frame.name, frame.parentJoint, frame.placement,
                                       pin.FrameType.OP_FRAME))
    aligned.armature = unaligned.armature.copy()
    aligned.gravity = unaligned.gravity
    return aligned, np.asarray(model.sign, dtype=float)


def _with_frames(robot):
    """The robot's model with its current base and tool (they may differ from the
    description's)."""
    import dataclasses

    return dataclasses.replace(robot.model, base=robot._base.copy(), tool=robot._tool.copy())


def _include_dirs() -> tuple:
    """``([include folders], library folder)`` of the cmeel prefix the ``pin`` wheel lives in."""
    prefix = Path(pin.__file__).resolve()
    while prefix.name != "cmeel.prefix":
        if prefix == prefix.parent:
            raise RuntimeError(f"pinocchio at {pin.__file__} is not from the `pin` wheel")
        prefix = prefix.parent
    return [prefix / "include", prefix / "include" / "eigen3"], prefix / "lib"


def loop_binary(avx512: bool = True) -> Path:
    """The compiled loop (built once per source and command, into build/bench/); without
    AVX-512 instructions if ``avx512`` is false (``-mno-avx512f``, which leaves out every
    AVX-512 extension)."""
    compiler = shutil.which("g++") or shutil.which("c++") or shutil.which("clang++")
    if compiler is None:
        raise RuntimeError("the Pinocchio C++ loop needs a C++ compiler (g++ or clang++)")
    includes, lib = _include_dirs()
    if not (includes[1] / "Eigen").is_dir():
        raise RuntimeError("Eigen's headers are missing: pip install cmeel-eigen "
                           "(kr16-models[bench])")
    command = [compiler, "-O3", "-march=native", *([] if avx512 else ["-mno-avx512f"]),
               "-std=c++17", "-DNDEBUG",
               *[f"-D{d}" for d in DEFINES], *[f"-I{p}" for p in includes], str(SOURCE),
               f"-L{lib}", f"-Wl,-rpath,{lib}", "-lboost_serialization"]
    return cached_binary("pinocchio_loop", SOURCE, command)


def _sizes(n: int) -> dict:
    return {"fkine": (4, 4), "jacob0": (6, n), "jacobe": (6, n), "inertia": (n, n),
            "coriolis": (n, n), "gravload": (n,), "rne": (n,), "accel": (n,)}


class PinocchioLoop:
    """The compiled loop (:func:`loop_binary` with ``avx512``) running on the states (each
    (N, n)) with the robot's current constants, kept running to time one loop at a time.

    Pinocchio has no joint friction: its aba is given ``tau - friction(qd)`` so that it solves
    the same problem as ``robot.accel(q, qd, tau)``, and the check adds the friction to its
    rnea.

    Attributes
    ----------
    results : dict
        ``{algorithm: (check,) + shape}`` for the first ``check`` states, in the robot's
        convention (signs mapped back).

    Use it as a context manager, or call :meth:`close`.
    """

    def __init__(self, robot, q, qd, qdd, tau, check: int = 10, avx512: bool = True):
        model, S = aligned_model(robot)
        self.count, n = q.shape
        friction = robot.friction_torque(qd)
        folded = [S * q, S * qd, S * qdd, S * (tau - friction)]
        self._folder = tempfile.TemporaryDirectory()
        folder = Path(self._folder.name)
        model.saveToText(str(folder / "model.txt"))
        np.concatenate([np.ascontiguousarray(x, dtype=np.float64).ravel()
                        for x in folded]).tofile(folder / "states.bin")
        self._errors = open(folder / "stderr.txt", "w+")
        self._process = subprocess.Popen(
            [str(loop_binary(avx512)), str(folder / "model.txt"), str(folder / "states.bin"),
             str(self.count), str(check), str(folder / "check.bin"), TOOL_FRAME],
            stdin=subprocess.PIPE, stdout=subprocess.PIPE, stderr=self._errors, text=True)
        if self._answer() != "ready":
            self.close()
            raise RuntimeError(f"Pinocchio's C++ loop did not start: {self._stderr()}")
        values = np.fromfile(folder / "check.bin")
        self.results, offset = {}, 0
        for name in ALGORITHMS:
            shape = _sizes(n)[name]
            size = check * int(np.prod(shape))
            block = values[offset:offset + size].reshape((check,) + shape)
            offset += size
            if name in ("jacob0", "jacobe"):
                block = block * S
            elif name in ("inertia", "coriolis"):
                block = S[:, None] * block * S
            elif name in ("gravload", "accel"):
                block = S * block
            elif name == "rne":
                block = S * block + friction[:check]
            self.results[name] = block

    def _answer(self) -> str:
        return self._process.stdout.readline().strip()

    def _stderr(self) -> str:
        self._errors.seek(0)
        return self._errors.read()[-2000:] or "(nothing on its standard error)"

    def seconds_per_state(self, algorithm: str, budget: float) -> float:
        """One timed loop of ``algorithm`` (one of :data:`ALGORITHMS`): passes over the N
        states until ``budget`` seconds have gone by; the seconds per state of the fastest."""
        self._process.stdin.write(f"{algorithm} {budget!r}\n")
        self._process.stdin.flush()
        answer = self._answer()
        try:
            return float(answer)
        except ValueError:
            raise RuntimeError(f"Pinocchio's C++ loop failed on {algorithm}: "
                               f"{self._stderr()}") from None

    def close(self):
        """End the loop's process and remove its files."""
        if self._process.stdin and not self._process.stdin.closed:
            self._process.stdin.close()
        self._process.wait()
        self._process.stdout.close()
        self._errors.close()
        self._folder.cleanup()

    def __enter__(self):
        return self

    def __exit__(self, *exc_info):
        self.close()
