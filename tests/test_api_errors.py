"""The Robot API at its edges: bad input is rejected with ValueError or TypeError naming the
argument and what was received, odd but valid input (lists, integers, strided, Fortran-ordered
or other-dtype arrays) gives the same results as C-contiguous float64; payloads, parameter
files and identification."""

import subprocess
import sys
import textwrap
import warnings
from pathlib import Path

import numpy as np
import pytest

from kr16_models import PARAMETER_NAMES, Robot
from kr16_models.model import PARAMETERS_PER_LINK
from kr16_models.identification import base_parameters, identify
from kr16_models.parameters import save

ROOT = Path(__file__).resolve().parent.parent
N = 6
M_COL = PARAMETER_NAMES.index("M")

#: Every per-state method, with the names of its per-state arguments (as the errors name them).
METHODS = {
    "fkine": ("q",), "link_frames": ("q",), "pose_rpy": ("q",), "jacob0": ("q",),
    "jacobe": ("q",), "jacob_analytic": ("q",), "jdot_qd": ("q", "qd"),
    "inertia": ("q",), "coriolis": ("q", "qd"), "gravload": ("q",), "friction_torque": ("qd",),
    "rne": ("q", "qd", "qdd"), "accel": ("q", "qd", "tau"), "regressor": ("q", "qd", "qdd"),
    "energy": ("q", "qd"),
}
CALLS = [(method, position, name) for method, names in METHODS.items()
         for position, name in enumerate(names)]
CALL_IDS = [f"{method}-{name}" for method, _, name in CALLS]


@pytest.fixture(scope="module")
def kr16():
    return Robot("kr16")


def good_arguments(robot, method, count=None, rng=0):
    rng = np.random.default_rng(rng)
    q = robot.random_q(count, rng)
    values = {"q": q, "qd": rng.uniform(-1, 1, q.shape) * robot.qd_max,
              "qdd": rng.uniform(-1, 1, q.shape) * robot.qdd_max,
              "tau": rng.uniform(-100, 100, q.shape)}
    return [values[name] for name in METHODS[method]]


def call_with(robot, method, position, bad):
    arguments = good_arguments(robot, method)
    arguments[position] = bad
    return getattr(robot, method)(*arguments)


def expect_error(kind, function, *fragments):
    with pytest.raises(kind) as info:
        function()
    message = str(info.value)
    for fragment in fragments:
        assert fragment in message, f"{fragment!r} not in {message!r}"
    return message


# Bad per-state arguments ---------------------------------------------------------------------
BAD = {
    "length 5": (np.zeros(5), ValueError, ["(5,)", "expected shape (6,) or (N, 6)"]),
    "length 7 batch": (np.zeros((3, 7)), ValueError, ["(3, 7)"]),
    "shape (2, 3, 6)": (np.zeros((2, 3, 6)), ValueError, ["(2, 3, 6)"]),
    "scalar": (0.5, ValueError, ["expected shape (6,) or (N, 6)"]),
    "empty": ([], ValueError, ["(0,)"]),
    "string": ("abcdef", TypeError, ["str", "real numbers"]),
    "strings": (["0"] * 6, TypeError, ["list", "real numbers"]),
    "None": (None, TypeError, ["NoneType"]),
    "complex": (np.zeros(6) + 1j, TypeError, ["complex128"]),
    "complex list": ([0, 0, 0, 0, 0, 1j], TypeError, ["complex"]),
    "object": ([0, 0, 0, 0, 0, object()], TypeError, ["object"]),
    "dict": ({"q": 1}, TypeError, ["dict"]),
    "bool": (np.ones(6, dtype=bool), TypeError, ["bool"]),
    "NaN": (np.array([0, 0, np.nan, 0, 0, 0]), ValueError, ["finite", "nan", "index 2"]),
    "inf": (np.array([0, 0, 0, 0, 0, np.inf]), ValueError, ["finite", "inf", "index 5"]),
    "-inf in batch": (np.array([[0.0] * 6, [0, -np.inf, 0, 0, 0, 0]]), ValueError,
                      ["finite", "-inf", "index 7"]),
}


@pytest.mark.parametrize("case", list(BAD))
@pytest.mark.parametrize("method, position, name", CALLS, ids=CALL_IDS)
def test_bad_state_argument(kr16, method, position, name, case):
    value, kind, fragments = BAD[case]
    if case == "-inf in batch":  # the other arguments must be batches of 2 as well
        arguments = good_arguments(kr16, method, count=2)
        arguments[position] = value
        function = lambda: getattr(kr16, method)(*arguments)  # noqa: E731
    else:
        function = lambda: call_with(kr16, method, position, value)  # noqa: E731
    message = expect_error(kind, function, *fragments)
    assert message.startswith(f"{name}: "), f"argument not named first: {message!r}"


#: Flat positions in a batch of 200 states of 6 (1200 values) at which a value that is not
#: finite is placed: the first and last of the 512-value blocks that the check sums, either
#: side of their boundaries, and in the tail of fewer than 8 values after the last block.
BATCH_POSITIONS = (0, 1, 7, 8, 511, 512, 513, 1023, 1024, 1191, 1192, 1195, 1199)
#: The same in a batch of 3000 states (18000 values, more than the 16384 from which
#: _checks.pyx checks an input with the GIL released): the ends, either side of the threshold
#: and of a 512-value block, and the tail after the last block.
LARGE_BATCH_POSITIONS = (0, 511, 512, 16383, 16384, 17919, 17920, 17999)


@pytest.mark.parametrize("count, positions", [(200, BATCH_POSITIONS),
                                              (3000, LARGE_BATCH_POSITIONS)],
                         ids=["checked-with-the-gil", "checked-without-the-gil"])
@pytest.mark.parametrize("bad", [np.nan, np.inf, -np.inf, -np.nan], ids=["nan", "inf", "-inf",
                                                                          "-nan"])
def test_not_finite_found_anywhere_in_a_batch(kr16, bad, count, positions):
    """A value that is not finite is refused wherever it is in a large batch, named by its
    flat index, whatever the extreme finite values around it (the largest double, the
    smallest subnormal, -0.0), which are accepted, state by state as one at a time."""
    rng = np.random.default_rng(7)
    q = rng.uniform(-1, 1, (count, 6))
    q.flat[[2, 600, 1197]] = [np.finfo(float).max, -np.finfo(float).max, 5e-324]
    q.flat[[3, 9]] = [-0.0, -5e-324]
    assert np.array_equal(kr16.gravload(q), np.array([kr16.gravload(state) for state in q]),
                          equal_nan=True)  # extreme but finite: accepted
    for position in positions:
        bad_q = q.copy()
        bad_q.flat[position] = bad
        expect_error(ValueError, lambda: kr16.gravload(bad_q), "q: expected finite numbers",
                     f"at flat index {position}")
        expect_error(ValueError, lambda: kr16.rne(q, q, bad_q), "qdd: expected finite numbers",
                     f"at flat index {position}")


def test_scalar_is_reported_as_a_scalar(kr16):
    """q = 0.5 received: the message must say shape (), not the (1,) that
    np.ascontiguousarray makes of a 0-d array inside _checks.pyx."""
    expect_error(ValueError, lambda: kr16.fkine(0.5), "q: expected shape (6,) or (N, 6), got ()")


@pytest.mark.parametrize("method, position, name", CALLS, ids=CALL_IDS)
def test_ragged_list(kr16, method, position, name):
    """A ragged nested list is a ValueError naming the argument (rne and accel build the zero
    f_ext from np.shape(q) first, which must not pre-empt the check of q)."""
    ragged = [[0.0] * 6, [0.0] * 5]
    message = expect_error(ValueError, lambda: call_with(kr16, method, position, ragged))
    assert message.startswith(f"{name}: "), f"argument not named: {message!r}"


@pytest.mark.parametrize("method", [m for m, names in METHODS.items() if len(names) > 1])
def test_mismatched_batch_sizes(kr16, method):
    names = METHODS[method]
    arguments = good_arguments(kr16, method, count=5)
    for position in range(1, len(names)):
        wrong = list(arguments)
        wrong[position] = arguments[position][:4]
        expect_error(ValueError, lambda: getattr(kr16, method)(*wrong),
                     f"{names[position]}: expected 5 states like q, got 4 states")
        single = list(arguments)
        single[position] = arguments[position][0]
        expect_error(ValueError, lambda: getattr(kr16, method)(*single),
                     f"{names[position]}: expected 5 states like q, got one state")
    one = good_arguments(kr16, method)
    one[1] = np.stack([one[1]] * 3)
    expect_error(ValueError, lambda: getattr(kr16, method)(*one),
                 f"{names[1]}: expected one state like q, got 3 states")


def test_mismatched_f_ext(kr16):
    q, qd, qdd = good_arguments(kr16, "rne", count=5)
    expect_error(ValueError, lambda: kr16.rne(q, qd, qdd, np.zeros((4, 6))),
                 "f_ext: expected 5 states like q, got 4 states")
    expect_error(ValueError, lambda: kr16.rne(q, qd, qdd, np.zeros(5)), "f_ext:", "(5,)")
    expect_error(ValueError, lambda: kr16.accel(q, qd, qdd, np.full((5, 6), np.nan)),
                 "f_ext: expected finite numbers")


def test_bad_input_never_crashes_the_process():
    """A sweep of odd inputs in a subprocess: only ValueError or TypeError, never a crash."""
    script = textwrap.dedent("""
        import numpy as np
        from kr16_models import Robot
        r = Robot("kr16")
        methods = {"fkine": 1, "jacob0": 1, "inertia": 1, "gravload": 1, "coriolis": 2,
                   "rne": 3, "accel": 3, "regressor": 3, "energy": 2, "jdot_qd": 2}
        odd = [np.zeros((0, 6)), np.zeros((0,)), np.zeros((1, 6)), np.zeros((6, 1)),
               np.zeros((1, 1, 6)), np.zeros(10**6), b"abcdef", memoryview(b"abcdef"),
               np.ma.masked_array(np.zeros(6)), np.full(6, 1e308), np.full(6, 5e-324),
               np.zeros(6, dtype=np.float16), np.zeros(6, dtype=np.uint64),
               np.zeros((2, 6), dtype=object), [[[]]], [None] * 6, np.zeros(12)[::2],
               np.zeros((3, 12))[:, ::2], np.zeros((6, 3)).T, np.matrix(np.zeros(6))]
        unexpected = []
        for name, arity in methods.items():
            for value in odd:
                for position in range(arity):
                    arguments = [np.zeros(6)] * arity
                    arguments[position] = value
                    try:
                        getattr(r, name)(*arguments)
                    except (ValueError, TypeError):
                        pass
                    except Exception as error:
                        unexpected.append(f"{name}[{position}] {type(error).__name__}: {error}")
        print("\\n".join(unexpected))
        print("SWEEP DONE")
    """)
    result = subprocess.run([sys.executable, "-c", script], cwd=ROOT, capture_output=True,
                            text=True, timeout=300)
    assert result.returncode == 0, f"exit {result.returncode}: {result.stderr[-2000:]}"
    lines = result.stdout.strip().splitlines()
    assert lines[-1] == "SWEEP DONE"
    assert lines[:-1] == [] or lines[:-1] == [""], "\n".join(lines[:-1])


# Parameters, base, tool, gravity -------------------------------------------------------------
def physical_change(parameters, link, factor):
    """Scale every inertial parameter of one link (XX..M): stays physically consistent."""
    P = np.array(parameters, dtype=float)
    P[link, :10] *= factor
    return P


@pytest.fixture
def fresh():
    return Robot("kr16")


def test_parameters_wrong_length(fresh):
    P = fresh.parameters
    for value, shown in ((P.ravel()[:83], "(83,)"), (P[:, :13], "(6, 13)"),
                         (np.zeros((7, 14)), "(7, 14)"), ([], "(0,)")):
        expect_error(ValueError, lambda: setattr(fresh, "parameters", value), "parameters:",
                     "84 numbers", shown)
    expect_error((ValueError, TypeError), lambda: setattr(fresh, "parameters", None),
                 "parameters:")
    np.testing.assert_array_equal(fresh.parameters, P)


def test_parameters_not_numbers(fresh):
    P = fresh.parameters
    expect_error(TypeError, lambda: setattr(fresh, "parameters", "abc"), "parameters:", "str")
    expect_error(TypeError, lambda: setattr(fresh, "parameters", [["x"] * 14] * 6),
                 "parameters:")
    np.testing.assert_array_equal(fresh.parameters, P)


def test_parameters_complex_rejected(fresh):
    """Complex parameters are not silently truncated to their real part."""
    P = fresh.parameters
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        try:
            fresh.parameters = P + 1j
        except (TypeError, ValueError) as error:
            assert "parameters" in str(error)
        else:
            pytest.fail("parameters = P + 1j was accepted (imaginary part dropped; warnings: "
                        f"{[str(w.message) for w in caught]})")
    np.testing.assert_array_equal(fresh.parameters, P)


@pytest.mark.parametrize("link, column, value, fragments", [
    (2, "M", -1.0, ["link 3 M must be >= 0", "-1.0"]),
    (0, "Ia", -0.5, ["link 1 Ia must be >= 0", "-0.5"]),
    (4, "Fc_pos", -1.0, ["link 5 Fc_pos must be >= 0"]),
    (3, "Fc_neg", -0.1, ["link 4 Fc_neg must be >= 0"]),
    (1, "Fv", -2.0, ["link 2 Fv must be >= 0"]),
    (5, "ZZ", 0.005, ["link 6", "triangle inequality", "principal moments"]),
    (5, "XX", 0.0005, ["link 6", "not positive semi-definite", "principal moments"]),
    (3, "XX", np.nan, ["link 4 XX is not finite"]),
    (3, "MY", np.inf, ["link 4 MY is not finite"]),
])
def test_parameters_non_physical(fresh, link, column, value, fragments):
    P = fresh.parameters
    bad = P.copy()
    bad[link, PARAMETER_NAMES.index(column)] = value
    expect_error(ValueError, lambda: setattr(fresh, "parameters", bad), "parameters:",
                 *fragments)
    np.testing.assert_array_equal(fresh.parameters, P)


def test_point_mass_verdict_does_not_depend_on_rounding(fresh):
    """A link that is a point mass m at c (I_O = m (|c|^2 E - c c^T), MS = m c) has I_G = 0 up
    to rounding. Whatever the rule (the docstring asks for a positive definite I_G when M > 0),
    the verdict must be the same for every m and c, not decided by the sign of a 1e-17."""
    rng = np.random.default_rng(1)
    verdicts = []
    for _ in range(200):
        m, c = rng.uniform(0.5, 5), rng.uniform(-1, 1, 3)
        I = m * (c @ c * np.eye(3) - np.outer(c, c))
        P = fresh.parameters
        P[5, :10] = [I[0, 0], I[0, 1], I[0, 2], I[1, 1], I[1, 2], I[2, 2], *(m * c), m]
        try:
            fresh.parameters = P
            verdicts.append(True)
        except ValueError:
            verdicts.append(False)
    assert len(set(verdicts)) == 1, \
        f"{sum(verdicts)} of {len(verdicts)} point-mass links accepted, the others rejected"


def test_parameters_accepted_as_flat_list(fresh):
    P = physical_change(fresh.parameters, 2, 1.1)
    fresh.parameters = P.ravel().tolist()
    np.testing.assert_array_equal(fresh.parameters, P)
    P[0, 0] = 1e9  # the robot holds a copy
    assert fresh.parameters[0, 0] != 1e9


def rotation(axis, angle):
    axis = np.asarray(axis, float) / np.linalg.norm(axis)
    K = np.array([[0, -axis[2], axis[1]], [axis[2], 0, -axis[0]], [-axis[1], axis[0], 0]])
    return np.eye(3) + np.sin(angle) * K + (1 - np.cos(angle)) * K @ K


def rigid(axis=(1, 2, 3), angle=0.7, xyz=(0.1, -0.2, 0.3)):
    T = np.eye(4)
    T[:3, :3] = rotation(axis, angle)
    T[:3, 3] = xyz
    return T


def non_rigid_transforms():
    scaled = rigid()
    scaled[:3, :3] *= 2
    shear = np.eye(4)
    shear[0, 1] = 0.3
    mirror = np.diag([1.0, 1.0, -1.0, 1.0])
    projective = np.eye(4)
    projective[3] = [0, 0, 0.1, 1]
    slightly = rigid()
    slightly[:3, :3] *= 1.01
    nan = rigid()
    nan[0, 3] = np.nan
    return {"scaled": (scaled, "rigid"), "shear": (shear, "rigid"),
            "reflection": (mirror, "rigid"), "last row": (projective, "rigid"),
            "1% scale": (slightly, "rigid"), "3x4": (np.eye(4)[:3], "(3, 4)"),
            "(16,)": (np.eye(4).ravel(), "(16,)"), "NaN": (nan, "finite"),
            "None": (None, "")}


@pytest.mark.parametrize("attribute", ["base", "tool"])
@pytest.mark.parametrize("case", list(non_rigid_transforms()))
def test_non_rigid_base_or_tool(fresh, attribute, case):
    value, fragment = non_rigid_transforms()[case]
    before = getattr(fresh, attribute)
    kind = (ValueError, TypeError) if value is None else ValueError
    expect_error(kind, lambda: setattr(fresh, attribute, value), f"{attribute}:", fragment)
    np.testing.assert_array_equal(getattr(fresh, attribute), before)


def test_bad_gravity(fresh):
    for value in ([0, 0], [0, 0, np.nan], np.zeros((3, 1))):
        expect_error(ValueError, lambda: setattr(fresh, "gravity", value), "gravity:")
    expect_error((ValueError, TypeError), lambda: setattr(fresh, "gravity", None), "gravity:")


def test_text_base_tool_gravity_name_the_attribute(fresh):
    """A string for base, tool or gravity: the error names the attribute (today numpy's bare
    "could not convert string to float" escapes from np.array(value, dtype=float))."""
    problems = []
    for attribute in ("base", "tool", "gravity"):
        try:
            setattr(fresh, attribute, "identity")
        except (TypeError, ValueError) as error:
            if not str(error).startswith(f"{attribute}:"):
                problems.append(f"{attribute}: {type(error).__name__}: {error}")
        else:
            problems.append(f"{attribute} = 'identity' accepted")
    assert not problems, "; ".join(problems)


def test_rigid_base_and_tool_accepted(fresh):
    fresh.base = rigid().tolist()
    fresh.tool = rigid((0, 1, 0), -2.0, (0, 0, 0.2))
    q = fresh.random_q(rng=1)
    T = fresh.fkine(q)
    np.testing.assert_allclose(T[:3, :3] @ T[:3, :3].T, np.eye(3), atol=1e-12)
    np.testing.assert_allclose(fresh.link_frames(q)[0], rigid() @ Robot("kr16").link_frames(q)[0],
                               atol=1e-12)


# Valid but unusual arrays --------------------------------------------------------------------
CHECKED = ["fkine", "jacob0", "jacob_analytic", "inertia", "coriolis", "gravload", "rne",
           "accel", "regressor", "energy", "jdot_qd", "friction_torque"]


def variants(batch):
    """Ways of passing the same (N, 6) numbers; each must give identical results."""
    wide = np.zeros((batch.shape[0], 12))
    wide[:, 6:] = batch[:, ::-1]
    reversed_view = wide[:, ::-1][:, :6]          # negative column stride
    interleaved = np.zeros((batch.shape[0], 12))
    interleaved[:, ::2] = batch
    strided = interleaved[:, ::2]                 # column stride 2
    padded = np.zeros((2 * batch.shape[0], 6))
    padded[::2] = batch
    readonly = batch.copy()
    readonly.setflags(write=False)
    return {
        "list": batch.tolist(),
        "fortran": np.asfortranarray(batch),
        "reversed view": reversed_view,
        "column stride": strided,
        "row stride": padded[::2],
        "transposed copy": np.ascontiguousarray(batch.T).T,
        "read-only": readonly,
        "float32 exact": batch.astype(np.float32).astype(np.float64),
    }


@pytest.fixture(scope="module")
def states(kr16):
    rng = np.random.default_rng(3)
    q = kr16.random_q(7, rng)
    qd = rng.uniform(-1, 1, q.shape) * kr16.qd_max
    qdd = rng.uniform(-1, 1, q.shape) * kr16.qdd_max
    return {"q": q, "qd": qd, "qdd": qdd, "tau": kr16.rne(q, qd, qdd)}


def call(robot, method, values):
    return getattr(robot, method)(*[values[name] for name in METHODS[method]])


@pytest.mark.parametrize("method", CHECKED)
def test_unusual_arrays_give_identical_results(kr16, states, method):
    expected = call(kr16, method, states)
    for name in METHODS[method]:
        for label, value in variants(states[name]).items():
            if label == "float32 exact":
                continue
            np.testing.assert_array_equal(np.asarray(value), states[name])  # same numbers
            result = call(kr16, method, {**states, name: value})
            assert result.dtype == np.float64 and result.flags.c_contiguous
            np.testing.assert_array_equal(result, expected, err_msg=f"{name} as {label}")


@pytest.mark.parametrize("method", CHECKED)
def test_single_state_views(kr16, states, method):
    one = {name: value[2] for name, value in states.items()}
    expected = call(kr16, method, one)
    assert expected.shape == call(kr16, method, states).shape[1:]
    np.testing.assert_array_equal(expected, call(kr16, method, states)[2])
    for name in METHODS[method]:
        wide = np.zeros(12)
        wide[::2] = one[name]
        for label, value in {"list": one[name].tolist(), "stride 2": wide[::2],
                             "reversed": one[name][::-1].copy()[::-1],
                             "column of a batch": states[name][2:3].T[:, 0]}.items():
            result = call(kr16, method, {**one, name: value})
            np.testing.assert_array_equal(result, expected, err_msg=f"{name} as {label}")


def test_integer_and_other_dtypes(kr16):
    q = np.array([[0, 1, -1, 0, 1, 2], [1, -2, 1, 3, -1, 0]])
    expected = kr16.fkine(q.astype(float))
    for dtype in (np.int64, np.int32, np.int8, np.uint8, np.float32, np.float16):
        value = np.abs(q).astype(dtype) if dtype == np.uint8 else q.astype(dtype)
        reference = expected if dtype != np.uint8 else kr16.fkine(np.abs(q).astype(float))
        np.testing.assert_array_equal(kr16.fkine(value), reference, err_msg=str(dtype))
    np.testing.assert_array_equal(kr16.inertia(q.tolist()), kr16.inertia(q.astype(float)))
    np.testing.assert_array_equal(kr16.fkine(q[0].tolist()), expected[0])


def test_float32_input_is_converted_not_reinterpreted(kr16, states):
    q32 = states["q"].astype(np.float32)
    np.testing.assert_array_equal(kr16.jacob0(q32), kr16.jacob0(q32.astype(np.float64)))


def test_non_native_byte_order(kr16, states):
    """A big-endian float64 array is the same numbers: it must be converted (today it is
    C-contiguous with type NPY_DOUBLE, so _checks.pyx passes its bytes to C unswapped)."""
    q = states["q"]
    swapped = q.astype(">f8")
    np.testing.assert_array_equal(swapped, q)
    np.testing.assert_array_equal(kr16.fkine(swapped), kr16.fkine(q),
                                  err_msg="big-endian q read as native doubles")


def test_empty_batch(kr16):
    assert kr16.fkine(np.zeros((0, 6))).shape == (0, 4, 4)
    assert kr16.rne(np.zeros((0, 6)), np.zeros((0, 6)), np.zeros((0, 6))).shape == (0, 6)
    assert kr16.accel(np.zeros((0, 6)), np.zeros((0, 6)), np.zeros((0, 6))).shape == (0, 6)


def test_inputs_are_not_modified(kr16, states):
    copies = {name: value.copy() for name, value in states.items()}
    for method in CHECKED:
        call(kr16, method, states)
    for name in states:
        np.testing.assert_array_equal(states[name], copies[name])


# Payload ------------------------------------------------------------------------------------
def test_point_payload_at_the_flange_adds_its_mass_to_link_6(fresh):
    m = 12.5
    loaded = fresh.with_payload(m, [0, 0, 0])
    P, Pl = fresh.parameters, loaded.parameters
    expected = P.copy()
    expected[5, M_COL] += m  # the KR16 tool is the flange frame: c = 0, so MS and I_O unchanged
    np.testing.assert_array_equal(Pl, expected)
    np.testing.assert_array_equal(fresh.parameters, P)  # the original is untouched


@pytest.mark.parametrize("placed", [False, True])
def test_point_payload_gravity_and_inertia(fresh, placed):
    """Q_payload - Q = -J0[:3]^T (m g) and M_payload - M = m J0[:3]^T J0[:3] for a point mass at
    the tool point, with the KR16's own tool or with a rotated, offset base and tool."""
    if placed:
        fresh.base = rigid((0.3, 1, 0.2), 0.4, (1.0, -0.5, 0.2))
        fresh.tool = rigid((1, 0, 1), 1.1, (0.05, -0.03, 0.21))
    m = 16.0
    loaded = fresh.with_payload(m, [0, 0, 0])
    c = fresh.tool[:3, 3]
    expected = fresh.parameters
    expected[5, M_COL] += m
    expected[5, 6:9] += m * c
    I_O = m * (c @ c * np.eye(3) - np.outer(c, c))
    expected[5, :6] += I_O[[0, 0, 0, 1, 1, 2], [0, 1, 2, 1, 2, 2]]
    np.testing.assert_allclose(loaded.parameters, expected, rtol=0, atol=1e-13)

    q = fresh.random_q(50, np.random.default_rng(5))
    Jv = fresh.jacob0(q)[:, :3, :]
    dQ = loaded.gravload(q) - fresh.gravload(q)
    np.testing.assert_allclose(dQ, -np.einsum("kin,i->kn", Jv, m * fresh.gravity), atol=1e-9)
    dM = loaded.inertia(q) - fresh.inertia(q)
    np.testing.assert_allclose(dM, m * np.einsum("kin,kim->knm", Jv, Jv), atol=1e-9)


def test_payload_with_inertia_and_offset(fresh):
    """A payload of inertia I_G (tool axes) centred at ``com`` (tool frame) adds
    m Jc^T Jc + Jw^T R I_G R^T Jw to M, Jc the Jacobian of the centre of mass."""
    fresh.tool = rigid((0, 1, 1), 0.6, (0.0, 0.04, 0.12))
    m, com = 8.0, np.array([0.02, -0.05, 0.15])
    A = np.array([[0.05, 0.01, 0.0], [0.01, 0.04, 0.005], [0.0, 0.005, 0.03]])
    loaded = fresh.with_payload(m, com, A)
    at_com = Robot("kr16")
    shift = np.eye(4)
    shift[:3, 3] = com
    at_com.tool = fresh.tool @ shift
    q = fresh.random_q(20, np.random.default_rng(11))
    J = at_com.jacob0(q)
    R = at_com.fkine(q)[:, :3, :3]
    I_world = R @ A @ np.transpose(R, (0, 2, 1))
    expected = m * np.einsum("kin,kim->knm", J[:, :3], J[:, :3]) + \
        np.einsum("kin,kij,kjm->knm", J[:, 3:], I_world, J[:, 3:])
    np.testing.assert_allclose(loaded.inertia(q) - fresh.inertia(q), expected, atol=1e-9)
    dQ = loaded.gravload(q) - fresh.gravload(q)
    np.testing.assert_allclose(dQ, -np.einsum("kin,i->kn", J[:, :3], m * fresh.gravity),
                               atol=1e-9)


def test_bad_payload(fresh):
    expect_error(ValueError, lambda: fresh.with_payload(-1.0, [0, 0, 0]), "mass", "-1.0")
    expect_error(ValueError, lambda: fresh.with_payload(np.nan, [0, 0, 0]), "mass")
    expect_error(ValueError, lambda: fresh.with_payload(1.0, [0, 0]), "com")
    expect_error(ValueError, lambda: fresh.with_payload(1.0, [0, 0, np.inf]), "com")
    expect_error(ValueError, lambda: fresh.with_payload(1.0, [0, 0, 0], np.eye(2)), "inertia")
    expect_error(ValueError, lambda: fresh.with_payload(1.0, [0, 0, 0], [[1, 2, 0], [0, 1, 0],
                                                                         [0, 0, 1]]), "inertia")
    expect_error(ValueError, lambda: fresh.with_payload(1.0, [0, 0, 0], np.diag([1, 1, 5])),
                 "triangle inequality")


# Parameter files ----------------------------------------------------------------------------
def test_save_then_load_parameters_round_trip(fresh, tmp_path):
    rng = np.random.default_rng(9)
    P = fresh.parameters
    for link in range(N):
        P = physical_change(P, link, rng.uniform(0.7, 1.4))
    P[:, 10:] *= rng.uniform(0.5, 2, (N, 4))  # Ia, Fc_pos, Fc_neg, Fv: one factor each
    fresh.parameters = P
    path = tmp_path / "identified.toml"
    save(path, fresh.parameters)
    other = Robot("kr16")
    other.load_parameters(path)
    np.testing.assert_array_equal(other.parameters, fresh.parameters)
    # And through a payload (values with many digits).
    loaded = fresh.with_payload(3.3, [0.01, 0.02, 0.1], np.diag([0.01, 0.012, 0.015]))
    save(path, loaded.parameters)
    other.load_parameters(path)
    np.testing.assert_array_equal(other.parameters, loaded.parameters)
    q = other.random_q(5, rng)
    np.testing.assert_array_equal(other.inertia(q), loaded.inertia(q))


def test_load_parameters_errors(fresh, tmp_path):
    path = tmp_path / "p.toml"
    save(path, fresh.parameters)
    text = path.read_text()
    P = fresh.parameters
    (tmp_path / "missing.toml").write_text(text.replace("Fv = ", "Fw = ", 1))
    expect_error(ValueError, lambda: fresh.load_parameters(tmp_path / "missing.toml"),
                 "missing.toml", "links[0]", "Fv")
    (tmp_path / "five.toml").write_text(text[:text.rindex("[[links]]")])
    expect_error(ValueError, lambda: fresh.load_parameters(tmp_path / "five.toml"),
                 "five.toml", "6", "got 5")
    bad = P.copy()
    bad[2, M_COL] = -1
    save(tmp_path / "negative.toml", bad)
    expect_error(ValueError, lambda: fresh.load_parameters(tmp_path / "negative.toml"),
                 "negative.toml", "link 3 M")
    np.testing.assert_array_equal(fresh.parameters, P)


def test_parameter_file_coulomb_friction(fresh, tmp_path):
    """A parameter file gives Coulomb friction as Fc (both directions) or as Fc_pos and
    Fc_neg; one of them alone, or Fc beside one, is refused naming the link and the field."""
    path = tmp_path / "p.toml"
    save(path, fresh.parameters)
    blocks = path.read_text().split("[[links]]\n")[1:]
    first = blocks[1].splitlines()
    fc_pos = next(line for line in first if line.startswith("Fc_pos = "))
    fc_neg = next(line for line in first if line.startswith("Fc_neg = "))

    def written(link_text):
        return "".join("[[links]]\n" + (link_text if k == 1 else block)
                       for k, block in enumerate(blocks))

    one = written(blocks[1].replace(fc_neg + "\n", "").replace(fc_pos, "Fc = 7.5"))
    (tmp_path / "one.toml").write_text(one)
    fresh.load_parameters(tmp_path / "one.toml")
    columns = [PARAMETER_NAMES.index("Fc_pos"), PARAMETER_NAMES.index("Fc_neg")]
    np.testing.assert_array_equal(fresh.parameters[1, columns], [7.5, 7.5])
    before = fresh.parameters
    for name, text, fragments in (
            ("alone.toml", written(blocks[1].replace(fc_neg + "\n", "")),
             ["links[1].Fc_neg", "missing", "Fc_pos is given"]),
            ("mixed.toml", written(blocks[1] + "Fc = 2.0\n"),
             ["links[1].Fc_pos", "either Fc", "not Fc and Fc_pos"])):
        (tmp_path / name).write_text(text)
        expect_error(ValueError, lambda: fresh.load_parameters(tmp_path / name), name,
                     *fragments)
    np.testing.assert_array_equal(fresh.parameters, before)


# Identification -----------------------------------------------------------------------------
@pytest.fixture(scope="module")
def base(kr16):
    return base_parameters(kr16)


def test_regrouping_reproduces_the_torques(kr16, base):
    q, qd, qdd = good_arguments(kr16, "rne", count=200, rng=4)
    tau = kr16.rne(q, qd, qdd)
    W = base.reduce(kr16.regressor(q, qd, qdd))
    np.testing.assert_allclose(W @ base.project(kr16.parameters), tau, rtol=1e-9, atol=1e-8)
    assert base.project(kr16.parameters.ravel()).shape == (base.rank,)


def test_identification_recovers_the_base_parameters(kr16, base):
    rng = np.random.default_rng(2026)
    count, noise = 3000, 0.5
    q = kr16.random_q(count, rng)
    qd = rng.uniform(-1, 1, q.shape) * kr16.qd_max
    qdd = rng.uniform(-1, 1, q.shape) * kr16.qdd_max
    tau = kr16.rne(q, qd, qdd) + rng.normal(0, noise, q.shape)
    fit = identify(kr16, q, qd, qdd, tau, base)
    true = base.project(kr16.parameters)
    z = (fit.beta - true) / fit.standard_deviation
    worst = int(np.argmax(np.abs(z)))
    assert np.all(np.abs(z) < 5), \
        f"{base.describe()[worst]}: {fit.beta[worst]} vs {true[worst]} ({z[worst]:.1f} sd)"
    assert abs(fit.residual_rms - noise) < 0.05 * noise
    assert len(fit.report().splitlines()) == 4 + base.rank

    changed = physical_change(kr16.parameters, 2, 1.2)
    other = base.project(changed)
    assert not np.allclose(other, true, rtol=1e-6, atol=0)
    assert np.max(np.abs(other - true) / fit.standard_deviation) > 5  # detectably different


def test_identification_recovers_coulomb_friction_per_direction(base):
    """Noise-free torques of an arm whose Coulomb friction differs by direction: the fit gives
    back every Fc_pos and Fc_neg (each a base parameter of its own, regrouped with nothing)."""
    robot = Robot("kr16")
    P = robot.parameters
    fc_pos, fc_neg = PARAMETER_NAMES.index("Fc_pos"), PARAMETER_NAMES.index("Fc_neg")
    P[:, fc_pos] *= np.linspace(0.5, 1.0, N)
    P[:, fc_neg] *= np.linspace(1.6, 1.1, N)
    robot.parameters = P
    rng = np.random.default_rng(77)
    q = robot.random_q(1500, rng)
    qd = rng.uniform(-1, 1, q.shape) * robot.qd_max
    qdd = rng.uniform(-1, 1, q.shape) * robot.qdd_max
    fit = identify(robot, q, qd, qdd, robot.rne(q, qd, qdd), base)
    assert fit.relative_error < 1e-10
    for j in range(N):
        for column, stem in ((fc_pos, "Fcp"), (fc_neg, "Fcn")):
            index = PARAMETERS_PER_LINK * j + column
            assert base.names[index] == f"{stem}{j + 1}"
            row = list(base.independent).index(index)
            assert base.regrouped(row) == []
            np.testing.assert_allclose(fit.beta[row], P[j, column], rtol=1e-8)


def test_identification_needs_enough_samples(kr16, base):
    q, qd, qdd = good_arguments(kr16, "rne", count=2)
    expect_error(ValueError, lambda: identify(kr16, q, qd, qdd, kr16.rne(q, qd, qdd), base),
                 "tau:", "samples")


def test_describe_has_one_line_per_base_parameter(base):
    lines = base.describe()
    assert len(lines) == base.rank == len(base.independent)
    assert 0 < base.rank < PARAMETERS_PER_LINK * N
    heads = [line.split(" = ")[0] for line in lines]
    assert len(set(heads)) == len(heads)
    for line, index in zip(lines, base.independent):
        head, body = line.split(" = ")
        assert head.rstrip("R") == base.names[index]
        assert body.split()[0] == base.names[index]
        assert head.endswith("R") == (len(body.split()) > 1)
