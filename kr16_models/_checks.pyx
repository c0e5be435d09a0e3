# cython: language_level=3, boundscheck=False, wraparound=False, initializedcheck=False
"""Input validation and output allocation shared by the generated kernel wrappers.

Written once by hand and cimported by every generated ``_<robot>.pyx``: a wrapper checks each
argument once, here, then calls C with plain pointers. The result goes into a new array, or
into the caller's ``out`` once :func:`output` has checked it. Errors name the argument and say what
was received. Arrays that are not C-contiguous float64 (lists, integer arrays, strided views)
(byte-swapped or misaligned ones too) are copied into one, never rejected and never read
out of bounds.
"""

import numpy as np

cimport numpy as cnp
from cpython.object cimport PyObject
from cpython.pycapsule cimport (PyCapsule_CheckExact, PyCapsule_GetName, PyCapsule_GetPointer,
                                PyCapsule_IsValid)
from libc.math cimport isfinite

from kr16_models.naming import batch_capsule_name, capsule_name

cnp.import_array()

_NUMERIC_KINDS = frozenset("iuf")


_MASKED = np.ma.MaskedArray


cdef cnp.ndarray _as_float_array(object value, str name):
    cdef cnp.ndarray array
    if not cnp.PyArray_CheckExact(value) and isinstance(value, _MASKED):
        # The kernels read every element: a mask would be silently ignored.
        raise TypeError(f"{name}: masked arrays are not accepted (every element would be "
                        "used, the mask ignored); pass value.filled(...) or drop the masked "
                        "samples")
    if cnp.PyArray_Check(value):
        array = <cnp.ndarray> value
        if (cnp.PyArray_TYPE(array) == cnp.NPY_DOUBLE and cnp.PyArray_ISCARRAY_RO(array)
                and cnp.PyArray_ISNOTSWAPPED(array)):
            return array
    try:
        array = np.asarray(value)
    except Exception as error:  # ragged nested lists and the like
        raise ValueError(f"{name}: cannot be read as an array of numbers ({error})") from None
    if array.dtype.kind not in _NUMERIC_KINDS:
        raise TypeError(f"{name}: expected real numbers, got {type(value).__name__} "
                        f"of dtype {array.dtype}")
    # Native-endian, aligned, C-contiguous float64; a 0-d input stays 0-d for the message.
    return np.asarray(array, dtype=np.float64, order="C")


#: Values from which an input is checked for finite numbers with the GIL released: a batch's
#: check reads the whole input (about 0.5 ms for 10^5 states of 6 joints), and, with the GIL
#: held, a batch split over threads would have its chunks' checks run one after another
#: before their kernels run side by side. Below it (a few microseconds) the check keeps it.
cdef enum:
    UNLOCKED_CHECK = 16384


cdef int _check_finite(cnp.ndarray array, str name) except -1:
    cdef const double *values = <const double *> cnp.PyArray_DATA(array)
    cdef Py_ssize_t i, size = cnp.PyArray_SIZE(array)
    cdef bint finite
    if size < UNLOCKED_CHECK:
        finite = all_finite(values, size)
    else:
        with nogil:
            finite = all_finite(values, size)
    if finite:
        return 0
    for i in range(size):  # the first value that is not, for the message
        if not isfinite(values[i]):
            raise ValueError(f"{name}: expected finite numbers, got {values[i]} at flat index {i}")


cdef cnp.ndarray checked_states(object value, Py_ssize_t width, str name, Py_ssize_t *count):
    """One state (width,) or a batch (N, width) as a C-contiguous float64 array of finite
    numbers, converted where it must be, or the error that names what is wrong; ``count``
    receives -1 for one state, N for a batch. The wrappers call it through ``as_states``
    (_checks.pxd), which takes a single state that needs no conversion without a call."""
    cdef cnp.ndarray array = _as_float_array(value, name)
    cdef int nd = cnp.PyArray_NDIM(array)
    if nd == 1 and cnp.PyArray_DIM(array, 0) == width:
        count[0] = -1
    elif nd == 2 and cnp.PyArray_DIM(array, 1) == width:
        count[0] = cnp.PyArray_DIM(array, 0)
    else:
        raise ValueError(f"{name}: expected shape ({width},) or (N, {width}), "
                         f"got {np.shape(array)}")
    _check_finite(array, name)
    return array


cdef cnp.ndarray as_matrices(object value, Py_ssize_t rows, Py_ssize_t cols, str name,
                             str what, Py_ssize_t *count):
    """One (rows, cols) matrix or a batch (N, rows, cols) as a C-contiguous float64 array of
    finite numbers; ``count`` receives -1 for one matrix, N for a batch."""
    cdef cnp.ndarray array = _as_float_array(value, name)
    cdef int nd = cnp.PyArray_NDIM(array)
    if (nd == 2 and cnp.PyArray_DIM(array, 0) == rows and cnp.PyArray_DIM(array, 1) == cols):
        count[0] = -1
    elif (nd == 3 and cnp.PyArray_DIM(array, 1) == rows and cnp.PyArray_DIM(array, 2) == cols):
        count[0] = cnp.PyArray_DIM(array, 0)
    else:
        raise ValueError(f"{name}: expected a {rows}x{cols} {what} or a batch of shape "
                         f"(N, {rows}, {cols}), got shape {np.shape(array)}")
    _check_finite(array, name)
    return array


cdef cnp.ndarray as_shared(object value, Py_ssize_t size, str name):
    """``size`` finite numbers shared by a whole batch (any shape holding that many)."""
    cdef cnp.ndarray array = _as_float_array(value, name)
    if cnp.PyArray_SIZE(array) != size:
        raise ValueError(f"{name}: expected {size} numbers, got shape {np.shape(array)}")
    _check_finite(array, name)
    return array


cdef int same_count(Py_ssize_t count, Py_ssize_t expected, str name, str first) except -1:
    """Every per-state argument must hold as many states as the first one."""
    if count != expected:
        def described(c):
            return "one state" if c < 0 else f"{c} states"
        raise ValueError(f"{name}: expected {described(expected)} like {first}, "
                         f"got {described(count)}")
    return 0


# Read-only zeros shared by every single-state call that leaves an optional input out (the
# kernels only read it): no allocation on that path.
cdef cnp.ndarray _ZEROS = np.zeros(64)
_ZEROS.flags.writeable = False


cdef cnp.ndarray zero_states(Py_ssize_t count, Py_ssize_t width):
    """Zeros for an optional per-state input left out: at least (width,) for one state
    (count < 0), (count, width) for a batch."""
    cdef cnp.npy_intp shape[2]
    shape[0], shape[1] = count, width
    if count < 0:
        if width <= cnp.PyArray_SIZE(_ZEROS):
            return _ZEROS
        return cnp.PyArray_ZEROS(1, shape + 1, cnp.NPY_DOUBLE, 0)
    return cnp.PyArray_ZEROS(2, shape, cnp.NPY_DOUBLE, 0)


cdef cnp.ndarray empty_output(Py_ssize_t count, int nd, cnp.npy_intp *shape):
    """An uninitialised float64 array of ``shape`` (one state, count < 0) or (count,) + shape.

    ``shape`` must have room for nd + 1 entries: shape[0] is used for the batch size.
    """
    if count < 0:
        return cnp.PyArray_EMPTY(nd, shape + 1, cnp.NPY_DOUBLE, 0)
    shape[0] = count
    return cnp.PyArray_EMPTY(nd + 1, shape, cnp.NPY_DOUBLE, 0)


cdef int out_error(object out, Py_ssize_t count, int nd, cnp.npy_intp *shape,
                   PyObject **inputs, Py_ssize_t input_count, tuple names) except -1:
    """Raise the error of an ``out`` that ``output`` (_checks.pxd) did not accept: the checks
    of ``output`` in its order, the first that fails named (the cheap checks first)."""
    if not cnp.PyArray_Check(out):
        raise TypeError(f"out: expected a float64 numpy array, got {type(out).__name__}")
    cdef cnp.ndarray array = <cnp.ndarray> out
    if cnp.PyArray_TYPE(array) != cnp.NPY_DOUBLE or not cnp.PyArray_ISNOTSWAPPED(array):
        raise TypeError(f"out: expected dtype float64, got {array.dtype}")
    cdef cnp.npy_intp *expected = shape + 1
    cdef int expected_nd = nd
    cdef int i
    if count >= 0:
        shape[0] = count
        expected, expected_nd = shape, nd + 1
    if cnp.PyArray_NDIM(array) != expected_nd:
        _wrong_shape(array, expected, expected_nd)
    for i in range(expected_nd):
        if cnp.PyArray_DIM(array, i) != expected[i]:
            _wrong_shape(array, expected, expected_nd)
    if not cnp.PyArray_IS_C_CONTIGUOUS(array):
        layout = "Fortran-ordered" if cnp.PyArray_IS_F_CONTIGUOUS(array) else "non-contiguous"
        raise ValueError(f"out: expected a C-contiguous array, got a {layout} one "
                         f"(strides {(<object> array).strides})")
    if not cnp.PyArray_ISWRITEABLE(array):
        raise ValueError("out: expected a writeable array, got a read-only one")
    if not cnp.PyArray_ISALIGNED(array):
        raise ValueError("out: expected an aligned array, got a misaligned one")
    cdef char *start = <char *> cnp.PyArray_DATA(array)
    cdef char *end = start + cnp.PyArray_NBYTES(array)
    cdef char *input_start
    cdef cnp.ndarray source
    cdef Py_ssize_t k
    for k in range(input_count):
        source = <cnp.ndarray> inputs[k]
        input_start = <char *> cnp.PyArray_DATA(source)
        if (start < end and cnp.PyArray_NBYTES(source) > 0 and start < input_start
                + cnp.PyArray_NBYTES(source) and input_start < end):
            raise ValueError(f"out: shares memory with the input {names[k]}; "
                             f"give a separate array")
    raise AssertionError("out_error: called on an out that passes every check")


cdef object overflow_error(str message, tuple names, tuple arrays):
    """The ValueError of a single-state call whose kernel succeeded but whose result is not
    finite: ``message``, then the largest magnitude of each per-state input."""
    largest = ", ".join(f"|{name}| {float(np.max(np.abs(array))):.3g}"
                        for name, array in zip(names, arrays))
    return ValueError(f"{message}: an input is too large for double precision (largest "
                      f"{largest})")


cdef int _wrong_shape(cnp.ndarray array, cnp.npy_intp *expected, int nd) except -1:
    shape = tuple(expected[i] for i in range(nd))
    raise ValueError(f"out: expected shape {shape}, got {np.shape(array)}")


def no_op(a, b=None, c=None, d=None, *, out=None):
    """Parse one to four arguments and ``out=`` like a kernel wrapper, and do nothing: the
    floor under the time of any compiled call from Python (benchmarks/bench.py)."""
    return out


cdef void *kernel_pointer(object capsule, str kernel, list inputs, list outputs,
                          str returns="void") except NULL:
    """The C function in ``capsule`` if it is the kernel ``kernel`` with exactly the signature
    ``inputs`` -> ``outputs`` (``(name, number of doubles)``, the sizes the caller will read
    and write) returning ``returns`` (see :func:`kr16_models.naming.capsule_name`), else
    ValueError: a capsule of another kernel, robot, parameter count or return type is never
    called."""
    return _pointer(capsule, capsule_name(kernel, inputs, outputs, returns).encode())


cdef void *batch_kernel_pointer(object capsule, str kernel, list inputs,
                                list outputs) except NULL:
    """The batch C function in ``capsule`` if it is the batch kernel ``kernel`` with exactly
    the signature ``inputs`` (``(name, number of doubles, per state)``) -> ``outputs`` (see
    :func:`kr16_models.naming.batch_capsule_name`), else ValueError, as
    :func:`kernel_pointer`."""
    return _pointer(capsule, batch_capsule_name(kernel, inputs, outputs).encode())


cdef void *_pointer(object capsule, bytes expected) except NULL:
    """The pointer in ``capsule`` if it is named ``expected``, else the ValueError of
    :func:`kernel_pointer`."""
    if PyCapsule_IsValid(capsule, expected):
        return PyCapsule_GetPointer(capsule, expected)
    if PyCapsule_CheckExact(capsule) and PyCapsule_GetName(capsule) != NULL:
        found = f"the capsule {(<bytes> PyCapsule_GetName(capsule)).decode(errors='replace')}"
    else:
        found = f"{type(capsule).__name__}"
    raise ValueError(f"capsule: expected the kernel {expected.decode()}, got {found}")
