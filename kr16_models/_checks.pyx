# cython: language_level=3, boundscheck=False, wraparound=False, initializedcheck=False
"""Input validation and output allocation shared by the generated kernel wrappers.

Written once by hand and cimported by every generated ``_<robot>.pyx``: a wrapper checks each
argument once, here, then calls C with plain pointers. Errors name the argument and say what
was received. Arrays that are not C-contiguous float64 (lists, integer arrays, strided views)
(byte-swapped or misaligned ones too) are copied into one, never rejected and never read
out of bounds.
"""

import numpy as np

cimport numpy as cnp
from cpython.pycapsule cimport (PyCapsule_CheckExact, PyCapsule_GetName, PyCapsule_GetPointer,
                                PyCapsule_IsValid)
from libc.math cimport isfinite

from kr16_models.naming import capsule_name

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


cdef int _check_finite(cnp.ndarray array, str name) except -1:
    cdef const double *values = <const double *> cnp.PyArray_DATA(array)
    cdef Py_ssize_t i, size = cnp.PyArray_SIZE(array)
    for i in range(size):
        if not isfinite(values[i]):
            raise ValueError(f"{name}: expected finite numbers, got {values[i]} at flat index {i}")
    return 0


cdef cnp.ndarray as_states(object value, Py_ssize_t width, str name, Py_ssize_t *count):
    """One state (width,) or a batch (N, width) as a C-contiguous float64 array.

    ``count`` receives -1 for one state, N for a batch.
    """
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


cdef void *kernel_pointer(object capsule, str kernel, list inputs, list outputs) except NULL:
    """The C function in ``capsule`` if it is the kernel ``kernel`` with exactly the signature
    ``inputs`` -> ``outputs`` (``(name, number of doubles)``, the sizes the caller will read
    and write), else ValueError: a capsule of another kernel, robot or parameter count is
    never called."""
    expected = capsule_name(kernel, inputs, outputs).encode()
    if PyCapsule_IsValid(capsule, expected):
        return PyCapsule_GetPointer(capsule, expected)
    if PyCapsule_CheckExact(capsule) and PyCapsule_GetName(capsule) != NULL:
        found = f"the capsule {(<bytes> PyCapsule_GetName(capsule)).decode(errors='replace')}"
    else:
        found = f"{type(capsule).__name__}"
    raise ValueError(f"capsule: expected the kernel {expected.decode()}, got {found}")
