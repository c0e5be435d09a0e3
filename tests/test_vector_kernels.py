"""The batch kernels' vector path: eight states per 512-bit vector (AVX-512) or four per
256-bit vector (AVX2), chosen at run time.

On an x86-64 build with libmvec and a CPU with AVX2, every ``<robot>_<model>_batch`` evaluates
the states of a vector at once (the ``_lanes8`` and ``_lanes4`` functions of the generated C,
kernel_math.h's ``kernel_v8`` and ``kernel_v4`` operations), eight where the CPU has AVX-512,
the last ``N % width`` states padded with copies of the last one. Its lane arithmetic is the
scalar kernel's operation for operation, so that:

* a batch equals a loop of single-state calls bit for bit (NaN where NaN), whatever a state's
  place in the batch: checked on 10^5 + 3 random states (the tail included) for every batch
  kernel of every compiled robot, against the single-state C kernels called in a C loop, and
  on batches whose result outgrows the caches (streamed, or asked for ahead of the stores);
* so does a batch in another interpreter started with KERNEL_MATH_LANES=1 (one state at a
  time, through the single-state kernel), and one started with KERNEL_MATH_LANES=4 (four
  states per vector on a CPU with AVX-512 too);
* the vector path and the portable path (the environment variable KERNEL_MATH_PORTABLE=1, set
  in a fresh interpreter: the scalar functions of <math.h>, one state at a time, as on a CPU
  without AVX2) differ only by libmvec's sin, cos and atan2 (within 4 ulp of the scalar
  ones), carried through each model: within :data:`PATH_RTOL` of the largest magnitude of
  the same output in the same state (a normwise relative bound, so that an entry that
  cancels to near zero, such as a structurally zero entry of a Jacobian, is measured against
  the terms it is made of, not against its own rounding), NaN and infinities in the same
  entries; the states with an input of 1e300, whose squares overflow, are left out of this
  comparison (one rounding of sin or cos decides what their overflowing terms come to).

The states include special values (+-1e300, huge angles, subnormals, a wrist at its
singularity, poses out of reach), since lanes of one vector must not influence one another
there either.
"""

from __future__ import annotations

import ctypes
import importlib
import json
import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from conftest import (C_COMPILERS, compile_c, compiled_robots, cpu_has_avx2, cpu_has_avx512,
                      glibc_with_libmvec, random_rigid)

from kr16_models import Robot

HERE = Path(__file__).resolve().parent
ROOT = HERE.parent
#: States of the batch-against-loop check: not a multiple of 4 or 8, so the tail is padded.
STATES = 100_003
#: States of the vector-against-portable check.
PATH_STATES = 20_003
#: Vector path against portable path, relative to the largest |value| of the output in the same
#: state: libmvec's 4 ulp (9e-16 relative) carried through up to a few thousand operations, a
#: L D L^T solve of M(q) (accel), and the inverse kinematics near its singularities, where a
#: solution's angles are ill-conditioned (measured on the KR16: 8e-12; every other model
#: within 1e-12). Within 1e-3 of the wrist singularity the inverse kinematics' bound is
#: multiplied by the wrist's conditioning (:func:`_wrist_conditioning`): the UR5 measured
#: 3.8e-11 at |sin q5| = 4.9e-6, 1.8e-13 once divided by it (2.3e-12 at worst elsewhere).
PATH_RTOL = 1e-11
SEED = 20261216
#: The environment variables that select the portable path, and one state at a time with the
#: vector sin, cos and atan2 (read when a robot's module loads).
PORTABLE, LANES = "KERNEL_MATH_PORTABLE", "KERNEL_MATH_LANES"


def module(robot: str):
    """The compiled module of a robot (``kr16_models._<robot>``)."""
    return importlib.import_module(f"kr16_models._{robot}")


def layout(robot: str) -> dict:
    """``{kernel: {"inputs": [...], "outputs": [...]}}`` of a robot's module."""
    return json.loads(module(robot).KERNELS)


def shoulder_singular(arm):
    """(q2, q3) that put the wrist centre on axis 1 (the inverse kinematics then takes q1 from
    q_ref), within the joint limits; None where none was found (an arm with a shoulder offset,
    or not of the KR16's kind)."""
    from test_ikine import wrist_on_axis1

    if arm.model.inverse_kinematics != "closed form (spherical wrist)":
        return None
    rng = np.random.default_rng(SEED)
    for _ in range(20):
        q = wrist_on_axis1(arm, arm.random_q(rng=rng))
        if q is None or not arm.within_limits(q):
            continue
        q_ref = q.copy()
        q_ref[0] = q[0] + 0.5
        solutions, valid, _ = arm.ikine_all(arm.fkine(q), q_ref)
        offset = np.abs(np.angle(np.exp(1j * (solutions[valid, 0] - q_ref[0]))))
        if valid.any() and np.all((offset < 1e-9) | (np.abs(offset - np.pi) < 1e-9)):
            return q[1:3]
    return None


def kernel_inputs(robot: str, kernel: str, count: int, seed: int = SEED) -> list:
    """Inputs of one kernel for ``count`` states, in its argument order, the same in every
    process for the same arguments: states within the joint limits and speed ranges, a
    random base and tool, perturbed parameters, gravity in a random direction; about one state
    in a hundred special (+-1e300, whose squares overflow, a joint angle of 1e6 rad, a
    subnormal, q5 = 0 exactly, a pose out of reach or with an entry of 1e300; the wrappers
    refuse NaN and inf)."""
    arm = Robot(robot)
    rng = np.random.default_rng([seed, sum(map(ord, robot + kernel))])
    n = arm.n
    low = np.where(np.isfinite(arm.q_min), arm.q_min, -np.pi)
    high = np.where(np.isfinite(arm.q_max), arm.q_max, np.pi)

    def joint_values(scale):
        values = rng.uniform(-scale, scale, (count, n))
        special = rng.choice(count, count // 100, replace=False)
        values[special, rng.integers(0, n, special.size)] = rng.choice(
            [1e300, -1e300, 1e6, 1e-310, 0.0], special.size)
        return values

    q = joint_values(1.0) * 0.5 * (high - low) + 0.5 * (high + low)
    wrist = rng.choice(count, count // 100, replace=False)
    q[wrist, min(4, n - 1)] = 0.0  # the wrist singularity, exactly
    values = {"q": q, "qd": joint_values(3.0), "qdd": joint_values(10.0),
              "tau": joint_values(100.0), "f_ext": joint_values(50.0),
              "q_ref": rng.uniform(low, high, (count, n)),
              "base": random_rigid(rng), "tool": random_rigid(rng),
              "parameters": arm.parameters.ravel() * rng.uniform(0.95, 1.05),
              "gravity": 9.81 * (lambda g: g / np.linalg.norm(g))(rng.normal(size=3))}
    reachable = np.clip(rng.uniform(low, high, (count, n)), -1e3, 1e3)
    # Poses at the wrist singularity (q5 = 0 exactly) and with the wrist centre on axis 1
    # (q2, q3 of the shoulder singularity where the arm has one): the inverse kinematics
    # takes its singular branches there, lane by lane in the vector path.
    reachable[rng.choice(count, count // 100, replace=False), min(4, n - 1)] = 0.0
    shoulder = shoulder_singular(arm)
    if shoulder is not None:
        reachable[np.ix_(rng.choice(count, count // 100, replace=False), [1, 2])] = shoulder
    poses = module(robot).fkine(reachable, values["base"], values["tool"]).copy()
    far = rng.choice(count, count // 50, replace=False)
    poses[far, :3, 3] *= 10.0  # out of reach
    poses[rng.choice(count, count // 200, replace=False), 0, 0] = 1e300
    values["T"] = poses
    arguments = []
    for argument in layout(robot)[kernel]["inputs"]:
        value = np.ascontiguousarray(values[argument["name"]], dtype=float)
        arguments.append(value.reshape(count, -1) if argument["batched"] else value.ravel())
    return arguments


def batch(robot: str, kernel: str, arguments) -> tuple:
    """The module's batch call, its outputs as a tuple of (N, size) arrays."""
    result = getattr(module(robot), kernel)(*arguments)
    results = result if isinstance(result, tuple) else (result,)
    return tuple(r.reshape(len(arguments[0]), -1) for r in results)


def same_bits(a, b) -> np.ndarray:
    """Entry by entry: the same 64 bits, or both NaN."""
    return (a.view(np.uint64) == b.view(np.uint64)) | (np.isnan(a) & np.isnan(b))


# A C loop over the single-state kernels ------------------------------------------------------
def _loop_source(signatures) -> str:
    """C functions ``loop_<returns>_<inputs>_<outputs>(kernel, count, pointers, strides)``
    that call a single-state kernel (through the pointer its module's CAPSULES holds) on state
    after state: what a batch must equal."""
    lines = ["#include <stddef.h>", ""]
    for returns, inputs, outputs in sorted(signatures):
        parameters = ["const double *"] * inputs + ["double *"] * outputs
        name = f"loop_{returns}_{inputs}_{outputs}"
        # A kernel's status (accel: M(q) singular) is not read: the row then holds NaN, as
        # in the batch.
        lines += [f"typedef {returns} (*{name}_kernel)({', '.join(parameters)});",
                  f"void {name}({name}_kernel function, size_t count, double **pointers, "
                  "const size_t *strides)", "{",
                  "    for (size_t k = 0; k < count; ++k)",
                  "        function(" + ", ".join(f"pointers[{i}] + k * strides[{i}]"
                                                  for i in range(inputs + outputs)) + ");",
                  "}", ""]
    return "\n".join(lines)


@pytest.fixture(scope="module")
def single_state_loop(tmp_path_factory):
    """``loop(robot, kernel, arguments)``: the outputs, as :func:`batch` returns them, of the
    single-state kernel called in a C loop."""
    signatures = {(k["returns"], len(k["inputs"]), len(k["outputs"]))
                  for robot in compiled_robots() for k in layout(robot).values()}
    folder = tmp_path_factory.mktemp("loop")
    source = folder / "loop.c"
    source.write_text(_loop_source(signatures))
    library = folder / "loop.so"
    compile_c(C_COMPILERS[0], [source], library, flags=["-shared", "-fPIC"])
    compiled = ctypes.CDLL(str(library))
    capsule_name = ctypes.pythonapi.PyCapsule_GetName
    capsule_name.restype, capsule_name.argtypes = ctypes.c_char_p, [ctypes.py_object]
    capsule_pointer = ctypes.pythonapi.PyCapsule_GetPointer
    capsule_pointer.restype = ctypes.c_void_p
    capsule_pointer.argtypes = [ctypes.py_object, ctypes.c_char_p]

    def loop(robot, kernel, arguments):
        described = layout(robot)[kernel]
        count = len(arguments[0])
        outputs = [np.full((count, int(np.prod(o["shape"]))), -7.0) for o in described["outputs"]]
        arrays = list(arguments) + outputs
        strides = [a.shape[1] if i["batched"] else 0
                   for a, i in zip(arguments, described["inputs"])]
        strides += [o.shape[1] for o in outputs]
        capsule = module(robot).CAPSULES[kernel]
        pointer = capsule_pointer(capsule, capsule_name(capsule))
        function = getattr(compiled, f"loop_{described['returns']}_{len(arguments)}_{len(outputs)}")
        function.restype = None
        function(ctypes.c_void_p(pointer), ctypes.c_size_t(count),
                 (ctypes.POINTER(ctypes.c_double) * len(arrays))(
                     *(a.ctypes.data_as(ctypes.POINTER(ctypes.c_double)) for a in arrays)),
                 (ctypes.c_size_t * len(strides))(*strides))
        return tuple(outputs)

    return loop


CASES = [(robot, kernel) for robot in compiled_robots() for kernel in layout(robot)]


def widest() -> int:
    """The states per vector the batches take here: 8 on a CPU with AVX-512, 4 with AVX2, with
    a libmvec build; 1 otherwise (also where the environment chose the portable path or one
    state at a time), 4 where it chose four."""
    if os.environ.get(PORTABLE) == "1" or os.environ.get(LANES) == "1":
        return 1
    if not (cpu_has_avx2() and glibc_with_libmvec()):
        return 1
    return 8 if cpu_has_avx512() and os.environ.get(LANES) != "4" else 4


def test_vector_path_runs_where_the_build_and_cpu_have_it():
    """The batches really take eight states per vector on an AVX-512 CPU, four on an AVX2 one,
    with a libmvec build (otherwise the other tests of this file check the portable path
    against itself)."""
    for robot in compiled_robots():
        assert module(robot).batch_lanes() == widest(), robot


@pytest.mark.parametrize("robot, kernel", CASES, ids=[f"{r}-{k}" for r, k in CASES])
def test_batch_equals_a_loop_of_single_state_calls(robot, kernel, single_state_loop):
    arguments = kernel_inputs(robot, kernel, STATES)
    batched = batch(robot, kernel, arguments)
    looped = single_state_loop(robot, kernel, arguments)
    names = [o["name"] for o in layout(robot)[kernel]["outputs"]]
    for name, ours, expected in zip(names, batched, looped):
        differ = ~same_bits(ours, expected)
        states = np.flatnonzero(differ.any(axis=1))
        assert states.size == 0, (f"{kernel}: {name} of {states.size} states differs from the "
                                  f"single-state call, first state {states[:5]} "
                                  f"(positions mod 8: {np.unique(states % 8)})")
    # A state alone and the same state inside a batch, at each place of a vector.
    for place in range(max(widest(), 4)):
        alone = [a[STATES - 1:] if a.ndim == 2 else a for a in arguments]
        inside = [np.concatenate([a[:place], a[STATES - 1:]]) if a.ndim == 2 else a
                  for a in arguments]
        for ours, expected in zip(batch(robot, kernel, inside), batch(robot, kernel, alone)):
            assert same_bits(ours[place], expected[0]).all(), (kernel, place)


#: General kernels, many sums of products each, whose batches the GNU C build below checks.
GNU_KERNELS = ("inertia", "coriolis", "rne")
#: States of that check: not a multiple of 4 or 8.
GNU_STATES = 2003


@pytest.mark.skipif(not glibc_with_libmvec(), reason="the vector path needs libmvec (glibc >= 2.35)")
@pytest.mark.parametrize("compiler", C_COMPILERS)
def test_a_gnu_c_build_with_contraction_allowed_fuses_nothing(compiler, tmp_path):
    """Built as GNU C with multiply and add allowed to fuse (-std=gnu11 -ffp-contract=fast;
    GCC's default dialect fuses them wherever the target has FMA, as the AVX-512 path's
    target has), a batch still equals its single-state calls bit for bit: kernel_math.h turns
    contraction off for the kernels (without it, every state of M differed). The KR16's
    general M, C and rne, on states of the path checks, called through ctypes."""
    folder = ROOT / "generated" / "kr16"
    library = tmp_path / "kernels.so"
    compile_c(compiler, [folder / f"{kernel}.c" for kernel in GNU_KERNELS], library, [folder],
              libmvec=True, flags=["-std=gnu11", "-ffp-contract=fast", "-O3", "-shared",
                                   "-fPIC"])
    compiled = ctypes.CDLL(str(library))
    pointer = ctypes.POINTER(ctypes.c_double)
    for kernel in GNU_KERNELS:
        described = layout("kr16")[kernel]
        arguments = kernel_inputs("kr16", kernel, GNU_STATES)
        (output,) = described["outputs"]
        size = int(np.prod(output["shape"]))
        batched = np.full((GNU_STATES, size), -7.0)
        compiled[f"kr16_{kernel}_batch"](
            ctypes.c_size_t(GNU_STATES), *(a.ctypes.data_as(pointer) for a in arguments),
            batched.ctypes.data_as(pointer))
        single = np.full((GNU_STATES, size), -7.0)
        function = compiled[f"kr16_{kernel}"]
        for k in range(GNU_STATES):
            function(*((a[k] if a.ndim == 2 else a).ctypes.data_as(pointer) for a in arguments),
                     single[k].ctypes.data_as(pointer))
        differ = ~same_bits(batched, single)
        assert not differ.any(), (f"{kernel}: {np.flatnonzero(differ.any(axis=1)).size} of "
                                  f"{GNU_STATES} states differ from the single-state calls")


#: States of a regressor batch larger than kernel_math.h's KERNEL_MATH_STREAM_BYTES (8 MiB:
#: 2081 states of a 6-joint arm), not a multiple of 4.
STREAMED_STATES = 2603


@pytest.mark.parametrize("kernel", ["regressor", "regressor_nominal"])
def test_a_batch_too_large_for_the_caches_stores_the_same_bits(kernel, single_state_loop):
    """A batch whose result outgrows the caches writes it with streaming stores where it is
    16-byte aligned, with ordinary stores where it is not (out= one double off): the same bits
    either way, the single-state loop's, the padded tail included."""
    robot = "kr16"
    arguments = kernel_inputs(robot, kernel, STREAMED_STATES)
    (expected,) = single_state_loop(robot, kernel, arguments)
    shape = (STREAMED_STATES, *layout(robot)[kernel]["outputs"][0]["shape"])
    size = expected.size
    assert size * 8 >= 8 << 20
    buffer = np.empty(size + 2)
    first = (-buffer.ctypes.data % 16) // 8  # the first 16-byte aligned double
    for offset in (first, first + 1):
        out = buffer[offset:offset + size].reshape(shape)
        out[...] = -7.0
        result = getattr(module(robot), kernel)(*arguments, out=out)
        assert result is out and (out.ctypes.data % 16 == 0) == (offset == first)
        assert same_bits(out.reshape(STREAMED_STATES, -1), expected).all(), offset
    assert same_bits(batch(robot, kernel, arguments)[0], expected).all()


#: States of a batch whose result, written through the caches, is larger than kernel_math.h's
#: KERNEL_MATH_STREAM_BYTES at 6 doubles per state (from 174763 states), so that the batch asks
#: for the result's lines ahead of its stores (kernel_prefetch_ahead); not a multiple of 8.
AHEAD_STATES = 180_005


@pytest.mark.parametrize("kernel", ["gravload", "rne_no_wrench_nominal"])
def test_a_batch_that_asks_for_its_result_ahead_stores_the_same_bits(kernel, single_state_loop):
    """A batch large enough to ask the caches for its result's lines ahead of its stores (up
    to the result's end) stores the single-state loop's bits, into an aligned out= and one a
    double off, whose last row ends the buffer."""
    robot = "kr16"
    arguments = kernel_inputs(robot, kernel, AHEAD_STATES)
    (expected,) = single_state_loop(robot, kernel, arguments)
    shape = (AHEAD_STATES, *layout(robot)[kernel]["outputs"][0]["shape"])
    size = expected.size
    assert size * 8 >= 8 << 20
    for offset in (0, 1):
        buffer = np.empty(size + offset)
        out = buffer[offset:].reshape(shape)
        out[...] = -7.0
        assert getattr(module(robot), kernel)(*arguments, out=out) is out
        assert same_bits(out.reshape(AHEAD_STATES, -1), expected).all(), offset


def _results_in_a_fresh_interpreter(robot: str, folder: Path, variable: str, value: str = "1",
                                     lanes: int = 1) -> None:
    """In a fresh interpreter with the environment variable ``variable`` set to ``value``:
    every kernel's batch on the states of the path checks, saved as
    ``<kernel>.<output>.npy`` in ``folder``; the batches there take ``lanes`` states per
    vector."""
    script = (
        "import sys, numpy as np\n"
        f"sys.path.insert(0, {str(HERE)!r})\n"
        "import test_vector_kernels as t\n"
        f"robot, folder = {robot!r}, {str(folder)!r}\n"
        f"assert t.module(robot).batch_lanes() == {lanes}, t.module(robot).batch_lanes()\n"
        "for kernel, described in t.layout(robot).items():\n"
        "    results = t.batch(robot, kernel, t.kernel_inputs(robot, kernel, t.PATH_STATES))\n"
        "    for output, result in zip(described['outputs'], results):\n"
        "        np.save(f\"{folder}/{kernel}.{output['name']}.npy\", result)\n")
    environment = {**os.environ, variable: value, "PYTHONPATH": str(ROOT)}
    result = subprocess.run([sys.executable, "-c", script], cwd=ROOT, env=environment,
                            capture_output=True, text=True)
    assert result.returncode == 0, result.stderr


@pytest.mark.parametrize("lanes", ["1", "4"])
@pytest.mark.parametrize("robot", compiled_robots())
def test_vector_path_equals_another_width_in_another_process(robot, lanes, tmp_path):
    """KERNEL_MATH_LANES=1: the batches loop over the single-state kernel (sin, cos and atan2
    still libmvec's); KERNEL_MATH_LANES=4: four states per vector, where this process takes
    eight on a CPU with AVX-512 (libmvec's eight-lane functions here, its four-lane ones
    there). In another interpreter; the results are this process's, bit for bit."""
    _results_in_a_fresh_interpreter(robot, tmp_path, LANES, lanes, min(int(lanes), widest()))
    for kernel, described in layout(robot).items():
        vector = batch(robot, kernel, kernel_inputs(robot, kernel, PATH_STATES))
        for output, ours in zip(described["outputs"], vector):
            looped = np.load(tmp_path / f"{kernel}.{output['name']}.npy")
            assert same_bits(ours, looped).all(), (kernel, output["name"])


@pytest.mark.parametrize("robot", compiled_robots())
def test_vector_path_agrees_with_the_portable_path(robot, tmp_path):
    _results_in_a_fresh_interpreter(robot, tmp_path, PORTABLE)
    for kernel, described in layout(robot).items():
        arguments = kernel_inputs(robot, kernel, PATH_STATES)
        vector = batch(robot, kernel, arguments)
        # A state with an input of 1e300, whose square overflows, has no result to compare:
        # whether an entry overflows, ends as inf or NaN, or comes out finite from two
        # overflowing terms that cancel, turns on single roundings of sin or cos (the UR5's
        # specialised rne at qd5 = 1e300: 1.8e281 in one path, -9.8e281 in the other, the
        # rest NaN in both). The batch-against-loop tests above keep those states (lanes
        # must not influence one another there either); this one compares the others.
        kept = np.ones(PATH_STATES, dtype=bool)
        for argument in arguments:
            if argument.ndim == 2:
                kept &= ~(np.abs(argument) >= 1e300).any(axis=1)
        solutions = {}
        for output, ours in zip(described["outputs"], vector):
            portable = np.load(tmp_path / f"{kernel}.{output['name']}.npy")[kept]
            ours = ours[kept]
            if kernel == "ikine" and output["name"] == "solutions":
                solutions = {"ours": ours, "portable": portable}
            if kernel == "ikine" and output["name"] == "status" and solutions:
                ours, portable = _without_undetermined_bits(ours, portable, solutions,
                                                            arguments[1][kept])
            assert np.array_equal(np.isnan(ours), np.isnan(portable)), (kernel, output["name"])
            finite = np.isfinite(portable) & np.isfinite(ours)
            assert np.array_equal(ours[~finite & ~np.isnan(ours)],
                                  portable[~finite & ~np.isnan(portable)]), (kernel, output)
            scale = np.where(finite, np.abs(portable), 0.0).max(axis=1, keepdims=True)
            error = np.abs(np.where(finite, ours, 0.0) - np.where(finite, portable, 0.0))
            relative = error / np.where(scale > 0, scale, 1.0)
            if kernel == "ikine" and output["name"] == "solutions":
                relative = relative / _wrist_conditioning(portable)
            worst = relative.max()
            assert worst <= PATH_RTOL, (f"{kernel}: {output['name']} differs by {worst:.1e} "
                                        "of the output's largest value in a state")


def _without_undetermined_bits(ours, portable, solutions, q_ref):
    """The configuration bits of both paths without those that rounding decides at the two
    singularities the inputs hold exactly (:func:`kernel_inputs`):

    - bit 4 (KUKA's A5 <= 0, the UR family's wrist down: both follow the sign of q5), on a
      branch whose q5 is within rounding of 0 in either path (|q5| at most PATH_RTOL of the
      state's largest joint value): at the wrist singularity itself (q5 = 0 exactly in the
      configuration the pose came from) the sign of the computed q5 is rounding noise, of
      either sign in either path;
    - bit 1 (KUKA's wrist centre behind axis 1), in a state where every branch takes A1 from
      q_ref (the shoulder singularity: the wrist centre on axis 1, at a distance that is
      rounding noise, whose sign that bit follows).

    Every other bit, and these bits everywhere else, stay."""
    count = ours.shape[0]
    q = {side: solutions[side].reshape(count, -1, 6) for side in ("ours", "portable")}
    scale = np.nanmax(np.abs(solutions["portable"]).reshape(count, -1), axis=1, initial=0.0)
    wrist = (np.nanmax(np.abs(np.stack([q[side][:, :, 4] for side in q])), axis=0, initial=0.0)
             <= PATH_RTOL * scale[:, None])
    offset = np.abs(np.angle(np.exp(1j * (q["portable"][:, :, 0] - q_ref[:, None, 0]))))
    from_reference = (offset <= 1e-12) | (np.abs(offset - np.pi) <= 1e-12)
    solved = np.isfinite(q["portable"][:, :, 0])
    shoulder = (np.all(from_reference | ~solved, axis=1) & solved.any(axis=1))[:, None]

    def cleared(status):
        bits = np.where(status >= 0, status, 0).astype(np.int64)
        drop = np.where(wrist, bits & 4, 0) + np.where(shoulder, bits & 1, 0)
        return np.where(status >= 0, status - drop, status)

    return cleared(ours), cleared(portable)


def _wrist_conditioning(solutions):
    """Per state (column), how much the wrist amplifies a rounding difference: the angles on
    either side of the wrist (q4 and q6) are determined to within an error divided by
    |sin q5|, so near the wrist singularity (|sin q5| -> 0) both paths' last-bit differences
    in sin/cos grow by 1 / |sin q5|. 1 away from it (|sin q5| >= 1e-3 on every branch)."""
    count = solutions.shape[0]
    q5 = solutions.reshape(count, -1, 6)[:, :, 4]
    wrist = np.nanmin(np.where(np.isfinite(q5), np.abs(np.sin(q5)), np.inf), axis=1)
    return np.maximum(1.0, 1e-3 / np.maximum(wrist, 1e-300))[:, None]
