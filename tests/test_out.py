"""``out=``: a kernel method of one result writes into a caller's array after checking it, and
the general path (constants at run time) is a compiled method bound to the robot's constants.

Writing into ``out`` must give exactly the bits of the allocating call, return ``out`` itself,
and refuse (with a one-line error naming ``out``, leaving it untouched) any array the kernel
could not write safely: another dtype or byte order, another shape, not C-contiguous,
read-only, or sharing memory with an input the kernel reads while it writes.
"""

import inspect
import json
import re
import types

import numpy as np
import pytest

from conftest import random_rigid
from kr16_models import Robot
from kr16_models import _checks

#: The robot methods that return one array (each a call of one kernel; accel a method around
#: its kernel, for its error messages).
METHODS = tuple(Robot._KERNEL_METHODS) + ("accel",)
#: The kernel behind each method (friction_torque's is ``friction``).
KERNEL_OF = {**Robot._KERNEL_METHODS, "accel": "accel"}
BATCH = 7


def inputs(robot, rng, count=None):
    """Random values of every per-state argument a method may take, one state or a batch."""
    q = robot.random_q(count, rng)
    return {"q": q, "qd": rng.uniform(-1, 1, q.shape) * robot.qd_max,
            "qdd": rng.uniform(-1, 1, q.shape) * robot.qdd_max,
            "tau": rng.uniform(-100, 100, q.shape),
            "f_ext": rng.normal(size=q.shape[:-1] + (6,)) * [50, 50, 50, 5, 5, 5]}


def arguments(method, values):
    """The values of ``method``'s per-state arguments, in its order (f_ext included)."""
    names = [name for name in inspect.signature(getattr(Robot, method)).parameters
             if name not in ("self", "out")]
    return [values[name] for name in names]


def general_robot(name, rng):
    """The robot with its constants moved off the description's: every model general."""
    robot = Robot(name)
    robot.parameters = robot.parameters * 1.01
    robot.tool = random_rigid(rng)
    robot.base = random_rigid(rng)
    assert robot.specialised == ()
    return robot


def same_bits(a, b):
    return a.shape == b.shape and a.dtype == b.dtype and a.tobytes() == b.tobytes()


@pytest.mark.parametrize("path", ["specialised", "general"])
@pytest.mark.parametrize("count", [None, BATCH])
def test_out_gives_the_bits_of_the_allocating_call_and_is_returned(robot, rng, path, count):
    if path == "general":
        robot = general_robot(robot.model.name, rng)
    values = inputs(robot, rng, count)
    for method in METHODS:
        args = arguments(method, values)
        expected = getattr(robot, method)(*args)
        out = np.full_like(expected, np.nan)   # every entry must be written
        result = getattr(robot, method)(*args, out=out)
        assert result is out, method
        assert same_bits(out, expected), method


def test_module_level_kernels_take_out(rng):
    """The generated wrappers themselves, general and specialised, one state and a batch."""
    robot = Robot("kr16")
    kernels = robot._kernels
    layout = json.loads(kernels.KERNELS)
    shared = {"parameters": robot.parameters.ravel(), "gravity": robot.base[:3, :3].T @ robot.gravity,
              "base": robot.base, "tool": robot.tool}
    for count in (None, BATCH):
        values = {**inputs(robot, rng, count), **shared}
        for name, kernel in layout.items():
            if len(kernel["outputs"]) != 1:
                continue
            args = [values[a["name"]] for a in kernel["inputs"]]
            expected = getattr(kernels, name)(*args)
            out = np.full_like(expected, np.nan)
            assert getattr(kernels, name)(*args, out=out) is out
            assert same_bits(out, expected), name


def test_the_general_path_is_the_compiled_kernel_bound_to_the_constants(robot, rng):
    """Each method of a robot off its description's constants is a compiled method (no Python
    function in between) equal bit for bit to the module-level general kernel given the
    robot's constants."""
    robot = general_robot(robot.model.name, rng)
    kernels = robot._kernels
    layout = json.loads(kernels.KERNELS)
    shared = {"parameters": robot.parameters.ravel(), "gravity": robot.base[:3, :3].T @ robot.gravity,
              "base": robot.base, "tool": robot.tool}
    for count in (None, BATCH):
        values = {**inputs(robot, rng, count), **shared}
        for method in METHODS:
            if method in Robot._KERNEL_METHODS:
                bound = robot.__dict__[method]
                assert not isinstance(bound, (types.FunctionType, types.MethodType)), method
                assert isinstance(bound.__self__, kernels.Bound), method
            kernel = KERNEL_OF[method]
            expected = getattr(kernels, kernel)(*(values[a["name"]]
                                                  for a in layout[kernel]["inputs"]))
            assert same_bits(getattr(robot, method)(*arguments(method, values)), expected), method


def test_the_bound_constants_are_copies(rng):
    """Changing the robot's constants rebinds; the arrays given to Bound stay its own."""
    robot = general_robot("kr16", rng)
    q = robot.random_q(None, rng)
    before = robot.gravload(q)
    parameters = robot.parameters.ravel()
    bound = robot._kernels.Bound(parameters=parameters, gravity=[0, 0, -9.81],
                                 base=np.eye(4), tool=np.eye(4))
    expected = bound.inertia(q)
    parameters[:] = 0.0
    assert same_bits(bound.inertia(q), expected)
    robot.gravity = [0, 0, -1.0]
    assert not np.allclose(robot.gravload(q), before)


# Bad out ---------------------------------------------------------------------------------------
def _views_of_one_buffer(count):
    """q (count, 6) and two (count, 4, 4) arrays in one buffer: one ends on q's last entry
    (overlap), the other starts right after q (adjacent, no overlap)."""
    size = count * 6
    buffer = np.zeros(size + 2 * count * 16)
    q = buffer[:size].reshape(count, 6)
    overlapping = buffer[size - 1:size - 1 + count * 16].reshape(count, 4, 4)
    adjacent = buffer[size:size + count * 16].reshape(count, 4, 4)
    return q, overlapping, adjacent


def _read_only(shape):
    array = np.zeros(shape)
    array.flags.writeable = False
    return array


#: (case, out for a result of shape (N, 4, 4), error type, message fragment).
BAD_OUTS = [
    ("float32", lambda n: np.zeros((n, 4, 4), np.float32), TypeError,
     "out: expected dtype float64, got float32"),
    ("int64", lambda n: np.zeros((n, 4, 4), np.int64), TypeError,
     "out: expected dtype float64, got int64"),
    ("big-endian", lambda n: np.zeros((n, 4, 4), ">f8"), TypeError, "out: expected dtype float64"),
    ("wrong state count", lambda n: np.zeros((n + 1, 4, 4)), ValueError,
     "out: expected shape (7, 4, 4), got (8, 4, 4)"),
    ("one-state shape", lambda n: np.zeros((4, 4)), ValueError,
     "out: expected shape (7, 4, 4), got (4, 4)"),
    ("flat", lambda n: np.zeros(n * 16), ValueError, "out: expected shape (7, 4, 4), got (112,)"),
    ("Fortran order", lambda n: np.zeros((n, 4, 4), order="F"), ValueError,
     "out: expected a C-contiguous array, got a Fortran-ordered one"),
    ("non-contiguous", lambda n: np.zeros((n, 4, 8))[:, :, ::2], ValueError,
     "out: expected a C-contiguous array, got a non-contiguous one"),
    ("read-only", lambda n: _read_only((n, 4, 4)), ValueError,
     "out: expected a writeable array, got a read-only one"),
    ("list", lambda n: np.zeros((n, 4, 4)).tolist(), TypeError,
     "out: expected a float64 numpy array, got list"),
    ("a number", lambda n: 3.0, TypeError, "out: expected a float64 numpy array, got float"),
]


@pytest.mark.parametrize("path", ["specialised", "general"])
@pytest.mark.parametrize("case, make, error, message", BAD_OUTS, ids=[c[0] for c in BAD_OUTS])
def test_a_bad_out_is_refused_with_a_named_error(rng, path, case, make, error, message):
    robot = Robot("kr16") if path == "specialised" else general_robot("kr16", rng)
    q = robot.random_q(BATCH, rng)
    out = make(BATCH)
    before = np.array(out, copy=True)
    with pytest.raises(error) as raised:
        robot.fkine(q, out=out)
    assert message in str(raised.value) and "\n" not in str(raised.value)
    np.testing.assert_array_equal(out, before)  # untouched


@pytest.mark.parametrize("path", ["specialised", "general"])
def test_one_state_shape_is_exact(rng, path):
    robot = Robot("kr16") if path == "specialised" else general_robot("kr16", rng)
    values = inputs(robot, rng)
    for out, shape in [(np.zeros((1, 6)), "(1, 6)"), (np.zeros(7), "(7,)"), (np.zeros(()), "()")]:
        with pytest.raises(ValueError, match=rf"out: expected shape \(6,\), got {re.escape(shape)}"):
            robot.rne(values["q"], values["qd"], values["qdd"], out=out)


@pytest.mark.parametrize("path", ["specialised", "general"])
def test_an_out_sharing_memory_with_an_input_is_refused(rng, path):
    robot = Robot("kr16") if path == "specialised" else general_robot("kr16", rng)
    q, overlapping, adjacent = _views_of_one_buffer(BATCH)
    q[:] = robot.random_q(BATCH, rng)
    assert np.may_share_memory(q, overlapping) and not np.may_share_memory(q, adjacent)
    with pytest.raises(ValueError, match="out: shares memory with the input q"):
        robot.fkine(q, out=overlapping)
    assert robot.fkine(q, out=adjacent) is adjacent
    assert same_bits(adjacent, robot.fkine(q.copy()))
    # The same array as input and output: gravity torques into the joint array.
    with pytest.raises(ValueError, match="out: shares memory with the input q"):
        robot.gravload(q, out=q)
    values = inputs(robot, rng, BATCH)
    for name in ("qd", "qdd", "f_ext"):
        with pytest.raises(ValueError, match=f"out: shares memory with the input {name}"):
            robot.rne(values["q"], values["qd"], values["qdd"], values["f_ext"],
                      out=values[name])
    # A converted input (a list, here) is a new array: writing over the original is safe.
    torques = robot.gravload(q.tolist(), out=np.empty((BATCH, robot.n)))
    assert same_bits(torques, robot.gravload(q))


def test_out_is_keyword_only(rng):
    robot = Robot("kr16")
    q = robot.random_q(None, rng)
    with pytest.raises(TypeError):
        robot.gravload(q, np.empty(6))


def test_no_op_parses_like_a_wrapper():
    out = np.empty(3)
    assert _checks.no_op(1) is None and _checks.no_op(1, 2, 3, 4, out=out) is out
    with pytest.raises(TypeError):
        _checks.no_op(1, 2, 3, 4, 5)


def test_a_general_robot_pickles_and_copies_with_its_bound_kernels(rng):
    """The Bound is made again from the carried constants (pickle) or shared (deepcopy)."""
    import copy
    import pickle

    robot = general_robot("kr16", rng)
    q = robot.random_q(BATCH, rng)
    for other in (pickle.loads(pickle.dumps(robot)), copy.deepcopy(robot)):
        assert other.specialised == ()
        assert isinstance(other.__dict__["inertia"].__self__, other._kernels.Bound)
        assert same_bits(other.inertia(q), robot.inertia(q))
