# Input validation and output allocation shared by the generated kernel wrappers (_checks.pyx).
cimport numpy as cnp
from cpython.object cimport PyObject
from libc.math cimport isfinite

cdef cnp.ndarray checked_states(object value, Py_ssize_t width, str name, Py_ssize_t *count)
cdef cnp.ndarray as_matrices(object value, Py_ssize_t rows, Py_ssize_t cols, str name,
                             str what, Py_ssize_t *count)
cdef cnp.ndarray as_shared(object value, Py_ssize_t size, str name)
cdef int same_count(Py_ssize_t count, Py_ssize_t expected, str name, str first) except -1
cdef cnp.ndarray zero_states(Py_ssize_t count, Py_ssize_t width)
cdef cnp.ndarray empty_output(Py_ssize_t count, int nd, cnp.npy_intp *shape)

cdef int out_error(object out, Py_ssize_t count, int nd, cnp.npy_intp *shape,
                   PyObject **inputs, Py_ssize_t input_count, tuple names) except -1
cdef object overflow_error(str message, tuple names, tuple arrays)


# The checks of a single-state call, inlined into each wrapper (_checks.pyx has the rest) ----


cdef extern from *:
    """
    /* Whether the `size` doubles at `values` are all finite. x - x is +0 for a finite x and
     * NaN for an infinite or NaN one, so a sum of such differences is 0 exactly when every x
     * is finite: blocks of up to 512 values are summed in eight independent sums, which the
     * compiler packs into vectors (no test and branch per value), and the first block that
     * holds a value that is not finite returns. A batch of states is checked about three times
     * faster than by a test per value. The rest (fewer than 8, as one state of 6 joints) is
     * tested value by value. The build has no -ffast-math, which would fold x - x to 0. */
    static inline int kr16_models_all_finite(const double *values, Py_ssize_t size)
    {
        Py_ssize_t i = 0;
        while (size - i >= 8) {
            Py_ssize_t blocks = (size - i) / 8;
            Py_ssize_t end = i + (blocks < 64 ? blocks : 64) * 8;
            double s0 = 0.0, s1 = 0.0, s2 = 0.0, s3 = 0.0, s4 = 0.0, s5 = 0.0, s6 = 0.0, s7 = 0.0;
            for (; i < end; i += 8) {
                s0 += values[i] - values[i];
                s1 += values[i + 1] - values[i + 1];
                s2 += values[i + 2] - values[i + 2];
                s3 += values[i + 3] - values[i + 3];
                s4 += values[i + 4] - values[i + 4];
                s5 += values[i + 5] - values[i + 5];
                s6 += values[i + 6] - values[i + 6];
                s7 += values[i + 7] - values[i + 7];
            }
            if (!(((s0 + s1) + (s2 + s3)) + ((s4 + s5) + (s6 + s7)) == 0.0))
                return 0;
        }
        for (; i < size; ++i)
            if (!isfinite(values[i]))
                return 0;
        return 1;
    }
    """
    bint kr16_models_all_finite(const double *values, Py_ssize_t size) noexcept nogil


cdef inline bint all_finite(const double *values, Py_ssize_t size) noexcept nogil:
    return kr16_models_all_finite(values, size)


cdef inline cnp.ndarray as_states(object value, Py_ssize_t width, str name, Py_ssize_t *count):
    """One state (width,) or a batch (N, width) as a C-contiguous float64 array of finite
    numbers; ``count`` receives -1 for one state, N for a batch. One state that already is such
    an array (an ndarray, not a subclass) is taken here; anything else, and every error, goes
    through :func:`checked_states`."""
    cdef cnp.ndarray array
    if cnp.PyArray_CheckExact(value):
        array = <cnp.ndarray> value
        if (cnp.PyArray_NDIM(array) == 1 and cnp.PyArray_DIM(array, 0) == width
                and cnp.PyArray_TYPE(array) == cnp.NPY_DOUBLE and cnp.PyArray_ISCARRAY_RO(array)
                and cnp.PyArray_ISNOTSWAPPED(array)
                and all_finite(<const double *> cnp.PyArray_DATA(array), width)):
            count[0] = -1
            return array
    return checked_states(value, width, name, count)


cdef inline Py_ssize_t double_bytes(cnp.ndarray array) noexcept:
    """The bytes of a float64 array, from its shape read in place (numpy's PyArray_NBYTES
    calls a function of numpy's C API for the product of the dimensions)."""
    cdef Py_ssize_t size = sizeof(double)
    cdef int i
    for i in range(cnp.PyArray_NDIM(array)):
        size *= cnp.PyArray_DIM(array, i)
    return size


cdef inline cnp.ndarray output(object out, Py_ssize_t count, int nd, cnp.npy_intp *shape,
                               PyObject **inputs, Py_ssize_t input_count, tuple names):
    """The array a kernel writes its result into: a new one (``out`` None, see
    :func:`empty_output`) or ``out`` itself once checked.

    ``out`` must be a float64 ndarray (native byte order) of exactly the result's shape,
    ``shape[1:nd + 1]`` for one state (count < 0) or ``(count,) + shape[1:nd + 1]`` for a
    batch, C-contiguous, aligned, writeable, and must not share memory with any of the
    ``input_count`` converted inputs (C-contiguous arrays, named by ``names``): the kernels
    read their inputs while they write, so an overlap would corrupt the result. The overlap
    test compares address ranges, which for C-contiguous arrays is what
    ``numpy.may_share_memory`` does. Where a check fails, :func:`out_error` says which.
    """
    if out is None:
        return empty_output(count, nd, shape)
    cdef cnp.ndarray array
    cdef cnp.npy_intp *expected = shape + 1
    cdef int expected_nd = nd
    cdef int i
    cdef bint fits = cnp.PyArray_Check(out)
    cdef char *start
    cdef char *end
    cdef char *input_start
    cdef char *input_end
    cdef cnp.ndarray source
    cdef Py_ssize_t k
    if fits:
        array = <cnp.ndarray> out
        if count >= 0:
            shape[0] = count
            expected, expected_nd = shape, nd + 1
        fits = (cnp.PyArray_TYPE(array) == cnp.NPY_DOUBLE and cnp.PyArray_ISNOTSWAPPED(array)
                and cnp.PyArray_NDIM(array) == expected_nd)
        i = 0
        while fits and i < expected_nd:
            fits = cnp.PyArray_DIM(array, i) == expected[i]
            i += 1
        fits = (fits and cnp.PyArray_IS_C_CONTIGUOUS(array) and cnp.PyArray_ISWRITEABLE(array)
                and cnp.PyArray_ISALIGNED(array))
        if fits:
            start = <char *> cnp.PyArray_DATA(array)
            end = start + double_bytes(array)
            for k in range(input_count):
                source = <cnp.ndarray> inputs[k]
                input_start = <char *> cnp.PyArray_DATA(source)
                input_end = input_start + double_bytes(source)
                if (start < end and input_start < input_end and start < input_end
                        and input_start < end):
                    fits = False
                    break
    if not fits:
        out_error(out, count, nd, shape, inputs, input_count, names)
    return array

cdef inline double *data(cnp.ndarray array) noexcept:
    return <double *> cnp.PyArray_DATA(array)
cdef void *kernel_pointer(object capsule, str kernel, list inputs, list outputs,
                          str returns=*) except NULL
cdef void *batch_kernel_pointer(object capsule, str kernel, list inputs,
                                list outputs) except NULL
