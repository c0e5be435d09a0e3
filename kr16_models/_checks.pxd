# Input validation and output allocation shared by the generated kernel wrappers (_checks.pyx).
cimport numpy as cnp
from cpython.object cimport PyObject

cdef cnp.ndarray as_states(object value, Py_ssize_t width, str name, Py_ssize_t *count)
cdef cnp.ndarray as_matrices(object value, Py_ssize_t rows, Py_ssize_t cols, str name,
                             str what, Py_ssize_t *count)
cdef cnp.ndarray as_shared(object value, Py_ssize_t size, str name)
cdef int same_count(Py_ssize_t count, Py_ssize_t expected, str name, str first) except -1
cdef cnp.ndarray zero_states(Py_ssize_t count, Py_ssize_t width)
cdef cnp.ndarray empty_output(Py_ssize_t count, int nd, cnp.npy_intp *shape)

cdef cnp.ndarray output(object out, Py_ssize_t count, int nd, cnp.npy_intp *shape,
                        PyObject **inputs, Py_ssize_t input_count, tuple names)

cdef inline double *data(cnp.ndarray array) noexcept:
    return <double *> cnp.PyArray_DATA(array)
cdef void *kernel_pointer(object capsule, str kernel, list inputs, list outputs) except NULL
