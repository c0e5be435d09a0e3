"""Checks of the arguments of the public functions, shared by every module of the package.

The compiled kernel methods of :class:`~kr16_models.robot.Robot` check their arrays in
``_checks.pyx``; every public function of the Python modules (trajectories, analysis,
identification, simulation, inverse kinematics, payloads and parameter files, control,
workspace, the numpy reference, Dask, plots, the study, the cache) checks its arguments here,
with the same rules and the same wording, so that a bad argument gets a one-line
:class:`ValueError` or :class:`TypeError` that starts with the argument's name
(``tests/test_public_api_errors.py`` sweeps them all with the kernel methods' case list):

* numbers: real (integer or floating) dtypes only; complex, object, string and bool arrays are
  a TypeError (a bool is not a joint angle), ragged nested lists a ValueError;
* masked arrays are a TypeError: the functions compute with every element, so a mask would be
  silently ignored;
* shapes are checked against what the function documents, NaN and inf are rejected;
* sizes (sample counts, grid sizes) are bounded before anything is allocated
  (:data:`MAX_RESULT_BYTES`);
* durations, time steps and tolerances must be finite and positive (or non-negative where
  documented);
* objects: a robot is a :class:`~kr16_models.robot.Robot` (its name or its model is not one), the
  reference takes a :class:`~kr16_models.model.RobotModel`; paths are str or os.PathLike, texts
  str, flags bool (a string or 0/1 would be read as true), seeds non-negative integers.

Lazy arrays (Dask and any other array-like that is not a numpy array but has ``shape`` and
``dtype``) are never computed here: their shape and dtype are checked from those attributes
and the object is returned as it is; its values are checked where they are computed (the
compiled kernels check finiteness when they read them).
"""

from __future__ import annotations

import numbers
import operator
import os
from pathlib import Path

import numpy as np

#: The dtype kinds accepted as real numbers: signed and unsigned integers, floating point.
REAL_KINDS = frozenset("iuf")

#: Largest size (bytes) of the arrays one call may allocate for its result (a trajectory's q, qd,
#: qdd, a grid of states, a stacked regressor): 2 GiB. A request above it (``dt=1e-12`` over a
#: one-second motion asks for 6 TiB) is refused before anything is allocated.
MAX_RESULT_BYTES = 2 * 1024**3

#: Tolerance (absolute, per entry of R R^T - I) of a rigid transform's rotation block, as for
#: the robot's base and tool.
RIGID_TOLERANCE = 1e-9


def is_lazy(value) -> bool:
    """Whether ``value`` is an array-like that is not a numpy array but describes itself by
    ``shape`` and ``dtype`` (a Dask array): such an object is checked without being computed."""
    return (not isinstance(value, np.ndarray) and hasattr(value, "shape")
            and hasattr(value, "dtype") and not isinstance(value, (str, bytes)))


def _kind_error(value, name, dtype) -> TypeError:
    return TypeError(f"{name}: expected real numbers, got {type(value).__name__} of dtype {dtype}")


def _shape_text(shape) -> str:
    return "(" + ", ".join("N" if size is None else str(size) for size in shape) + \
        ("," if len(shape) == 1 else "") + ")"


def _matches(shape, pattern) -> bool:
    return len(shape) == len(pattern) and all(p is None or p == s for s, p in zip(shape, pattern))


def array(value, name, shapes=None, finite=True):
    """``value`` as a float64 numpy array, checked.

    Parameters
    ----------
    value : array_like
    name : str
        The argument's name, the first word of every error.
    shapes : sequence of tuples, optional
        Accepted shapes, ``None`` standing for any size (``[(6,), (None, 6)]``: one state or a
        batch); any shape if omitted.
    finite : bool
        Reject NaN and inf.

    Returns
    -------
    ndarray or the lazy array itself (see :func:`is_lazy`); never a copy of a float64 array.

    Raises
    ------
    TypeError
        Masked array; not real numbers (complex, bool, object, strings, None).
    ValueError
        Ragged input, a shape not in ``shapes``, a non-finite value.
    """
    if isinstance(value, np.ma.MaskedArray):
        raise TypeError(f"{name}: masked arrays are not accepted (every element would be used, "
                        "the mask ignored); pass value.filled(...) or drop the masked samples")
    if is_lazy(value):
        try:
            dtype = np.dtype(value.dtype)
            shape = tuple(operator.index(size) for size in value.shape)
        except TypeError:
            raise TypeError(f"{name}: {type(value).__name__} has no numeric dtype and "
                            "integer shape") from None
        if dtype.kind not in REAL_KINDS:
            raise _kind_error(value, name, dtype)
        _check_shape(shape, shapes, name)
        return value
    try:
        result = np.asarray(value)
    except (ValueError, TypeError) as error:  # ragged nested lists and the like
        raise ValueError(f"{name}: cannot be read as an array of numbers ({error})") from None
    if result.dtype.kind not in REAL_KINDS:
        raise _kind_error(value, name, result.dtype)
    result = np.asarray(result, dtype=np.float64)
    _check_shape(result.shape, shapes, name)
    if finite:
        check_finite(result, name)
    return result


def _check_shape(shape, shapes, name):
    if shapes is not None and not any(_matches(shape, pattern) for pattern in shapes):
        expected = " or ".join(_shape_text(pattern) for pattern in shapes)
        raise ValueError(f"{name}: expected shape {expected}, got {shape}")


def check_finite(values, name) -> None:
    """ValueError naming the first non-finite entry (flat index), as the kernels do (real
    numbers only: anything else is the TypeError of :func:`array`)."""
    if (not isinstance(values, np.ndarray) or isinstance(values, np.ma.MaskedArray)
            or values.dtype.kind not in REAL_KINDS):
        values = array(values, name, finite=False)
    if not np.isfinite(values).all():
        index = int(np.flatnonzero(~np.isfinite(values.ravel()))[0])
        raise ValueError(f"{name}: expected finite numbers, got {values.ravel()[index]} at "
                         f"flat index {index}")


def vector(value, size, name, finite=True):
    """Exactly ``size`` numbers, shape (size,)."""
    result = array(value, name, None, finite=False)
    if tuple(result.shape) != (size,):
        raise ValueError(f"{name}: expected {size} finite numbers, shape ({size},), got shape "
                         f"{tuple(result.shape)}")
    if finite and not is_lazy(result):
        check_finite(result, name)
    return result


def states(value, n, name, batch=True):
    """Joint values of one state (n,) or, if ``batch``, a batch (N, n)."""
    return array(value, name, [(n,), (None, n)] if batch else [(n,)])


def batch(value, n, name, count=None, first=None):
    """A batch (N, n) of states, N = ``count`` if given (``first`` names the argument that
    set it, for the message)."""
    result = array(value, name, [(None, n)])
    if count is not None and result.shape[0] != count:
        raise ValueError(f"{name}: expected shape ({count}, {n}) like {first}, got "
                         f"{tuple(result.shape)}")
    return result


def real(value, name, minimum=None, maximum=None, positive=False, finite=True) -> float:
    """A real scalar (Python or numpy number, or a 0-d array) as a float.

    ``positive``: > 0; ``minimum``/``maximum``: inclusive bounds. NaN is always rejected.
    """
    if isinstance(value, (bool, np.bool_)) or isinstance(value, np.ma.MaskedArray):
        raise TypeError(f"{name}: expected a real number, got {type(value).__name__}")
    if isinstance(value, numbers.Real):
        number = float(value)
    else:
        if is_lazy(value):
            raise TypeError(f"{name}: expected a real number, got {type(value).__name__}")
        checked = array(value, name, [()], finite=False)
        number = float(checked)
    if number != number:
        raise ValueError(f"{name}: expected a number, got nan")
    if finite and not np.isfinite(number):
        raise ValueError(f"{name}: expected a finite number, got {number}")
    if positive and not number > 0:
        raise ValueError(f"{name}: expected a positive number, got {number}")
    if minimum is not None and number < minimum:
        raise ValueError(f"{name}: expected a number >= {minimum}, got {number}")
    if maximum is not None and number > maximum:
        raise ValueError(f"{name}: expected a number <= {maximum}, got {number}")
    return number


def positive(value, name) -> float:
    """A finite number > 0 (a duration, a time step, a tolerance, a cell size)."""
    return real(value, name, positive=True)


def integer(value, name, minimum=None, maximum=None) -> int:
    """An integer (Python or numpy; not a bool, not a float even if integral) within the
    inclusive bounds."""
    if isinstance(value, (bool, np.bool_)) or not isinstance(value, (numbers.Integral,)):
        raise TypeError(f"{name}: expected an integer, got {type(value).__name__} {value!r}")
    number = int(value)
    if minimum is not None and number < minimum:
        raise ValueError(f"{name}: expected an integer >= {minimum}, got {number}")
    if maximum is not None and number > maximum:
        raise ValueError(f"{name}: expected an integer <= {maximum}, got {number}")
    return number


def choice(value, name, options) -> str:
    """One of the strings ``options``."""
    if not isinstance(value, str) or value not in options:
        raise ValueError(f"{name}: expected one of {', '.join(map(repr, options))}, got {value!r}")
    return value


def result_size(count, bytes_per_sample, name, what) -> int:
    """``count`` samples of ``bytes_per_sample`` bytes, refused above :data:`MAX_RESULT_BYTES`
    before anything is allocated. ``count`` may be a float (from a ratio like duration / dt)."""
    if isinstance(count, (bool, np.bool_)) or not isinstance(count, numbers.Real):
        raise TypeError(f"{name}: {what}: a sample count of {type(count).__name__}")
    if not np.isfinite(count) or count < 0:
        raise ValueError(f"{name}: {what} would need {count} samples")
    if isinstance(bytes_per_sample, bool) or not isinstance(bytes_per_sample, numbers.Integral) \
            or bytes_per_sample < 1:
        raise ValueError(f"{name}: {what}: a sample of {bytes_per_sample!r} bytes")
    needed = float(count) * bytes_per_sample
    if needed > MAX_RESULT_BYTES:
        raise ValueError(f"{name}: {what} would need {count:.4g} samples ({needed / 1024**3:.3g} "
                         f"GiB), more than the {MAX_RESULT_BYTES / 1024**3:.0f} GiB bound of "
                         "kr16_models.validation.MAX_RESULT_BYTES")
    return int(count)


def rotation_problem(R: np.ndarray, tolerance: float = RIGID_TOLERANCE):
    """Indices (over the leading axes) of the 3x3 blocks of ``R`` (..., 3, 3) that are not
    rotations: R R^T - I beyond ``tolerance`` (entry-wise) or det R <= 0."""
    R = array(R, "R", [(3, 3), (None, 3, 3)])
    tolerance = real(tolerance, "tolerance", minimum=0.0)
    gram = R @ np.swapaxes(R, -1, -2)
    orthonormal = np.all(np.abs(gram - np.eye(3)) <= tolerance, axis=(-2, -1))
    return ~(orthonormal & (np.linalg.det(R) > 0))


def rotations(value, name, batch=True):
    """A rotation matrix (3, 3), or a batch (N, 3, 3) if ``batch``: orthonormal within
    :data:`RIGID_TOLERANCE`, determinant +1 (no reflection)."""
    R = array(value, name, [(3, 3), (None, 3, 3)] if batch else [(3, 3)])
    if is_lazy(R):
        return R
    bad = rotation_problem(R)
    if np.any(bad):
        where = "" if R.ndim == 2 else f" (matrix {int(np.flatnonzero(bad)[0])})"
        raise ValueError(f"{name}: expected a rotation matrix (orthonormal, determinant +1){where}")
    return R


def transforms(value, name, batch=True):
    """A rigid homogeneous transform (4, 4), or a batch (N, 4, 4) if ``batch``: finite, the
    rotation block orthonormal within :data:`RIGID_TOLERANCE` with determinant +1, the last
    row exactly 0 0 0 1. The same check as the robot's ``base`` and ``tool``."""
    T = array(value, name, [(4, 4), (None, 4, 4)] if batch else [(4, 4)])
    if is_lazy(T):
        return T
    bad = rotation_problem(T[..., :3, :3]) | np.any(T[..., 3, :] != [0, 0, 0, 1], axis=-1)
    if np.any(bad):
        if T.ndim == 2:
            shown = T.tolist()
        else:
            index = int(np.flatnonzero(bad)[0])
            shown = f"pose {index}: {T[index].tolist()}"
        raise ValueError(f"{name}: expected a rigid transform (orthonormal rotation with "
                         f"determinant +1, last row 0 0 0 1), got {shown}")
    return T


# Objects --------------------------------------------------------------------------------------


def robot(value, name="robot"):
    """A :class:`~kr16_models.robot.Robot` (a robot's name or model is not one: the error says
    how to make it)."""
    from .robot import Robot  # the Robot API needs the compiled modules: imported on use

    if not isinstance(value, Robot):
        hint = f"; make one with Robot({value!r})" if isinstance(value, str) else ""
        raise TypeError(f"{name}: expected a kr16_models Robot, got {type(value).__name__}"
                        f"{hint}")
    return value


def model(value, name="model"):
    """A :class:`~kr16_models.model.RobotModel` (a Robot's is ``robot.model``)."""
    from .model import RobotModel

    if not isinstance(value, RobotModel):
        hint = "; a Robot's model is robot.model" if hasattr(value, "model") else ""
        raise TypeError(f"{name}: expected a RobotModel, got {type(value).__name__}{hint}")
    return value


def instance(value, name, kind, what=None):
    """``value`` if it is an instance of ``kind`` (a class or a tuple of classes), else a
    TypeError naming ``what`` it should be (the class's name by default)."""
    if not isinstance(value, kind):
        if what is None:
            what = " or ".join(k.__name__ for k in (kind if isinstance(kind, tuple) else (kind,)))
        raise TypeError(f"{name}: expected {what}, got {type(value).__name__}")
    return value


def text(value, name) -> str:
    """A str."""
    if not isinstance(value, str):
        raise TypeError(f"{name}: expected a str, got {type(value).__name__} {value!r:.60}")
    return value


def flag(value, name) -> bool:
    """A bool (or numpy bool): not 0/1, not a string, which would be read as true."""
    if not isinstance(value, (bool, np.bool_)):
        raise TypeError(f"{name}: expected True or False, got {type(value).__name__} "
                        f"{value!r:.60}")
    return bool(value)


def path(value, name) -> Path:
    """A file system path (str or os.PathLike) as a Path."""
    if isinstance(value, (bytes, bytearray)) or not isinstance(value, (str, os.PathLike)):
        raise TypeError(f"{name}: expected a path (str or os.PathLike), got "
                        f"{type(value).__name__}")
    return Path(value)


def existing_file(value, name) -> Path:
    """A path that is a file."""
    result = path(value, name)
    if not result.is_file():
        raise ValueError(f"{name}: {result} is not a file" if result.exists()
                         else f"{name}: {result} does not exist")
    return result


def existing_folder(value, name) -> Path:
    """A path that is a folder."""
    result = path(value, name)
    if not result.is_dir():
        raise ValueError(f"{name}: {result} is not a folder" if result.exists()
                         else f"{name}: {result} does not exist")
    return result


def random_generator(value, name="rng") -> np.random.Generator:
    """What :func:`numpy.random.default_rng` takes: None, an integer seed (>= 0), a
    SeedSequence or a Generator."""
    if value is None or isinstance(value, (np.random.Generator, np.random.SeedSequence,
                                           np.random.BitGenerator)):
        return np.random.default_rng(value)
    return np.random.default_rng(integer(value, name, minimum=0))
